// gaitctl watch [--socket PATH] [--class DISTANCE,SEGMENT,...] [--stream GLOB] [--format table|json]
#include <CLI/CLI.hpp>
#include <atomic>
#include <cctype>
#include <csignal>
#include <cstdio>
#include <memory>

#include "daemon/gaitctl/command.hpp"
#include "daemon/gaitctl/format.hpp"
#include "daemon/gaitctl/options.hpp"

namespace gaitd::gaitctl {
namespace {

struct WatchOptions {
  std::string socket;
  std::vector<std::string> classes;
  std::vector<std::string> streams;
  std::string format;
};

std::atomic<bool> g_interrupted{false};

void on_interrupt(int) {
  g_interrupted = true;
}

int run_watch(const WatchOptions& o) {
  auto connection = Connection::open(resolve_socket(o.socket));
  if (!connection) return report_failure("watch", connection.error());
  Json fields = Json::object();
  if (!o.classes.empty()) {
    std::vector<std::string> upper = o.classes;
    for (auto& c : upper)
      for (char& ch : c) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
    fields["classes"] = upper;
  }
  put_streams(fields, o.streams);
  auto reply = connection->request("watch", fields);
  if (!reply) return report_failure("watch", reply.error());
  if (reply->cls() == "ERROR") return report_error_reply("watch", *reply);

  const bool table = table_output(o.format);
  if (table) {
    const Json matched = reply->json.value("matched", Json::array());
    std::fprintf(stderr, "# watching %zu stream%s on %s (Ctrl-C to stop)\n", matched.size(),
                 matched.size() == 1 ? "" : "s", connection->path().c_str());
    if (!print_line(distance_header())) return kExitOk;
  } else if (!print_line(reply->line)) {
    return kExitOk;
  }

  // Ctrl-C ends a watch normally (exit 0); reads wake up regularly to notice it.
  std::signal(SIGINT, on_interrupt);
  std::signal(SIGTERM, on_interrupt);
  bool server_stopping = false;
  while (!g_interrupted) {
    auto object = connection->read(std::chrono::milliseconds(200));
    if (!object) {
      if (object.error().code == Errc::kTimeout) continue;
      if (object.error().code == Errc::kClosed && server_stopping) {
        std::fprintf(stderr, "gaitctl: watch: gaitd stopped\n");
        return kExitOk;
      }
      return report_failure("watch", object.error());
    }
    const std::string cls = object->cls();
    if (cls == "ERROR" && object->json.value("message", std::string()).find("stopping") != std::string::npos)
      server_stopping = true;
    bool written = true;
    if (!table) {
      written = print_line(object->line);
    } else if (cls == "DISTANCE") {
      written = print_line(distance_row(object->json));
    } else if (const std::string line = event_line(object->json); !line.empty()) {
      written = print_line(line);
    }
    if (!written) return kExitOk;  // the reader went away (`| head`)
  }
  return kExitOk;
}

Run setup(CLI::App& sub) {
  auto o = std::make_shared<WatchOptions>();
  add_socket_option(sub, o->socket);
  sub.add_option("--class", o->classes,
                 "classes to receive, comma-separated: DEVICE, CALIBRATION, SEGMENT, DISTANCE, SAMPLE, MARK, RECORD "
                 "(default all but SAMPLE)")
      ->type_name("CLASS,...")
      ->delimiter(',');
  sub.add_option("--stream", o->streams, "streams to watch, a glob such as 'mti-*' (repeatable; default all)")
      ->type_name("GLOB");
  add_format_option(sub, o->format);
  return [o] { return run_watch(*o); };
}

}  // namespace

extern const Command kWatchCommand;
const Command kWatchCommand{"watch", "print live results: a table on a terminal, NDJSON otherwise", &setup};

}  // namespace gaitd::gaitctl
