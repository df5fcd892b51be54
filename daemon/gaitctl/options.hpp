#pragma once
// Options shared by gaitctl's client subcommands.
#include <string>
#include <vector>

#include "daemon/gaitctl/connection.hpp"

namespace CLI {
class App;
}

namespace gaitd::gaitctl {

// --socket PATH; resolved like gaitd resolves it (daemon/gaitd/socket_path.hpp).
void add_socket_option(CLI::App& sub, std::string& socket);
std::string resolve_socket(const std::string& flag);

// --format table|json; "" = table when stdout is a terminal, NDJSON otherwise.
void add_format_option(CLI::App& sub, std::string& format);
bool table_output(const std::string& format);

// --stream GLOB (repeatable): the "streams" field of a request, absent when none was given.
void add_stream_option(CLI::App& sub, std::vector<std::string>& streams);
void put_streams(Json& fields, const std::vector<std::string>& streams);

// Writes one line to stdout and flushes (live output through pipes). False when stdout is gone.
bool print_line(const std::string& line);

}  // namespace gaitd::gaitctl
