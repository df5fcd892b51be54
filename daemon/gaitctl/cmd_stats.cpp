// gaitctl stats [--socket PATH] [--format table|json]
#include <CLI/CLI.hpp>
#include <memory>

#include "daemon/gaitctl/command.hpp"
#include "daemon/gaitctl/format.hpp"
#include "daemon/gaitctl/options.hpp"

namespace gaitd::gaitctl {
namespace {

struct StatsOptions {
  std::string socket;
  std::string format;
};

int run_stats(const StatsOptions& o) {
  auto connection = Connection::open(resolve_socket(o.socket));
  if (!connection) return report_failure("stats", connection.error());
  auto reply = connection->request("stats");
  if (!reply) return report_failure("stats", reply.error());
  if (reply->cls() == "ERROR") return report_error_reply("stats", *reply);
  print_line(table_output(o.format) ? stats_table(reply->json) : reply->line);
  return kExitOk;
}

Run setup(CLI::App& sub) {
  auto o = std::make_shared<StatsOptions>();
  add_socket_option(sub, o->socket);
  add_format_option(sub, o->format);
  return [o] { return run_stats(*o); };
}

}  // namespace

extern const Command kStatsCommand;
const Command kStatsCommand{"stats", "counters: devices (frames, errors, losses), pipeline, clients", &setup};

}  // namespace gaitd::gaitctl
