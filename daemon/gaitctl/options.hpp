#pragma once
// Options shared by gaitctl's client subcommands.
#include <string>
#include <vector>

#include "daemon/gaitctl/connection.hpp"

namespace CLI {
class App;
}

namespace gaitd::gaitctl {

// The global options: declared once on the top-level app and accepted before or after the
// subcommand (the subcommands fall through to it), so `gaitctl --socket P watch` and
// `gaitctl watch --socket P` are the same. Only the client subcommands read them.
struct GlobalOptions {
  std::string socket;  // --socket PATH ("" = where gaitd listens: client::default_socket_path, PROTOCOL.md FRAMING)
  std::string format;  // --format table|json ("" = table when stdout is a terminal, NDJSON otherwise)

  std::string socket_path() const;
  bool table() const;
};

// Declares --socket and --format on `app` in the group kGlobalGroup.
void add_global_options(CLI::App& app, GlobalOptions& options);
inline constexpr const char* kGlobalGroup = "Global options (before or after the command)";

// --stream GLOB (repeatable): the "streams" field of a request, absent when none was given.
void add_stream_option(CLI::App& sub, std::vector<std::string>& streams);
void put_streams(Json& fields, const std::vector<std::string>& streams);

// Writes one line to stdout and flushes (live output through pipes). False when stdout is gone.
bool print_line(const std::string& line);

}  // namespace gaitd::gaitctl
