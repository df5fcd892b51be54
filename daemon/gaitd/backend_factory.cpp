#include "daemon/config/config.hpp"
#include "daemon/gaitd/backend.hpp"
#include "daemon/gaitd/cli_options.hpp"
#include "daemon/gaitd/daemon_backend.hpp"
#include "proto/capture/reader.hpp"

namespace gaitd::daemon {

Expected<std::unique_ptr<Backend>> make_backend(const DaemonConfig& config, const RunOptions& options) {
  if (config.devices.empty() && !options.simulate && !options.replay) return std::unique_ptr<Backend>{};
  if (options.replay) {
    // Check the capture before anything starts: a foreign or corrupt file is an input error.
    auto reader = proto::capture::CaptureReader::open(*options.replay);
    if (!reader) return reader.error();
  }
  return std::unique_ptr<Backend>(std::make_unique<DaemonBackend>(config, options));
}

int startup_exit_code(const Error& error, bool replay) {
  if (!replay) return 1;
  switch (error.code) {
    case Errc::kCorrupt:
    case Errc::kNotFound:
    case Errc::kUnsupported:
    case Errc::kIo:
      return 3;
    default:
      return 1;
  }
}

}  // namespace gaitd::daemon
