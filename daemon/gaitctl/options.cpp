#include "daemon/gaitctl/options.hpp"

#include <CLI/CLI.hpp>
#include <cstdio>
#include <unistd.h>

#include "proto/cpp/gaitd_client.hpp"

namespace gaitd::gaitctl {

void add_global_options(CLI::App& app, GlobalOptions& o) {
  app.add_option("--socket", o.socket, "gaitd's socket (default: $GAITD_SOCKET, a user gaitd, /run/gaitd/gaitd.sock)")
      ->type_name("PATH")
      ->group(kGlobalGroup);
  app.add_option("--format", o.format,
                 "client commands: table (default on a terminal) or json (NDJSON, default otherwise)")
      ->type_name("table|json")
      ->check(CLI::IsMember({"table", "json"}).description(""))  // the type name already lists them
      ->group(kGlobalGroup);
}

std::string GlobalOptions::socket_path() const {
  return client::default_socket_path(socket);
}

bool GlobalOptions::table() const {
  if (format == "table") return true;
  if (format == "json") return false;
  return ::isatty(STDOUT_FILENO) == 1;
}

void add_stream_option(CLI::App& sub, std::vector<std::string>& streams) {
  sub.add_option("--stream", streams,
                 "streams to act on, a glob such as 'shimmer3-*/accel_ln' (repeatable; default all)")
      ->type_name("GLOB");
}

void put_streams(Json& fields, const std::vector<std::string>& streams) {
  if (!streams.empty()) fields["streams"] = streams;
}

bool print_line(const std::string& line) {
  if (std::fwrite(line.data(), 1, line.size(), stdout) != line.size()) return false;
  if (std::fputc('\n', stdout) == EOF) return false;
  return std::fflush(stdout) == 0;
}

}  // namespace gaitd::gaitctl
