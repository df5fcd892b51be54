#include "daemon/gaitd/backend.hpp"
#include "daemon/gaitd/cli_options.hpp"
#include "daemon/gaitd/config.hpp"

namespace gaitd::daemon {

// The device manager, pipeline host, recorder and replay source plug in here (the lead's area);
// until they are part of the build, a run that asks for devices fails loudly at start-up instead of
// serving nothing.
Expected<std::unique_ptr<Backend>> make_backend(const DaemonConfig& config, const RunOptions& options) {
  if (config.devices.empty() && !options.simulate && !options.replay) return std::unique_ptr<Backend>{};
  std::string what = options.replay ? "--replay" : options.simulate ? "--simulate" : "[[device]] in " + config.source;
  return make_error(Errc::kUnsupported,
                    what + " needs the device manager and pipeline host, which this build does not contain");
}

}  // namespace gaitd::daemon
