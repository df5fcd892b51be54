// gaitctl record start [NAME] | record stop | record status   [--socket PATH] [--format table|json]
#include <CLI/CLI.hpp>
#include <memory>

#include "daemon/gaitctl/command.hpp"
#include "daemon/gaitctl/format.hpp"
#include "daemon/gaitctl/options.hpp"

namespace gaitd::gaitctl {
namespace {

struct RecordOptions {
  std::string socket;
  std::string name;
  std::string format;
  CLI::App* start = nullptr;
  CLI::App* stop = nullptr;
  CLI::App* status = nullptr;
};

int run_record(const RecordOptions& o) {
  Json fields = Json::object();
  if (o.start->parsed()) {
    fields["action"] = "start";
    if (!o.name.empty()) fields["name"] = o.name;
  } else if (o.stop->parsed()) {
    fields["action"] = "stop";
  } else {
    fields["action"] = "status";
  }
  auto connection = Connection::open(resolve_socket(o.socket));
  if (!connection) return report_failure("record", connection.error());
  auto reply = connection->request("record", fields);
  if (!reply) return report_failure("record", reply.error());
  if (reply->cls() == "ERROR") return report_error_reply("record", *reply);
  print_line(table_output(o.format) ? record_line(reply->json) : reply->line);
  // A recording that ended on an error is a failure the caller must see.
  return reply->json.value("state", std::string()) == "failed" ? kExitRuntime : kExitOk;
}

Run setup(CLI::App& sub) {
  auto o = std::make_shared<RecordOptions>();
  sub.require_subcommand(1);
  o->start = sub.add_subcommand("start", "start recording a capture");
  o->start->add_option("NAME", o->name, "recording name, part of the capture file name");
  o->stop = sub.add_subcommand("stop", "stop the recording");
  o->status = sub.add_subcommand("status", "show the recording state");
  // The shared options are accepted before or after the action.
  for (CLI::App* app : {&sub, o->start, o->stop, o->status}) {
    if (app == &sub) continue;
    add_socket_option(*app, o->socket);
    add_format_option(*app, o->format);
  }
  return [o] { return run_record(*o); };
}

}  // namespace

extern const Command kRecordCommand;
const Command kRecordCommand{"record", "start or stop recording a capture, or show its state", &setup};

}  // namespace gaitd::gaitctl
