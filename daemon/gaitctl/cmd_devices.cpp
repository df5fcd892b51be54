// gaitctl devices [--socket PATH] [--format table|json]
#include <CLI/CLI.hpp>
#include <memory>

#include "daemon/gaitctl/command.hpp"
#include "daemon/gaitctl/format.hpp"
#include "daemon/gaitctl/options.hpp"

namespace gaitd::gaitctl {
namespace {

struct DevicesOptions {
  std::string socket;
  std::string format;
};

int run_devices(const DevicesOptions& o) {
  auto connection = Connection::open(resolve_socket(o.socket));
  if (!connection) return report_failure("devices", connection.error());
  auto reply = connection->request("devices");
  if (!reply) return report_failure("devices", reply.error());
  if (reply->cls() == "ERROR") return report_error_reply("devices", *reply);
  print_line(table_output(o.format) ? devices_table(reply->json) : reply->line);
  return kExitOk;
}

Run setup(CLI::App& sub) {
  auto o = std::make_shared<DevicesOptions>();
  add_socket_option(sub, o->socket);
  add_format_option(sub, o->format);
  return [o] { return run_devices(*o); };
}

}  // namespace

extern const Command kDevicesCommand;
const Command kDevicesCommand{"devices", "list the devices and their state", &setup};

}  // namespace gaitd::gaitctl
