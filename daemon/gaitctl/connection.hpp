#pragma once
// gaitctl's side of the socket protocol (proto/PROTOCOL.md): connect, read the VERSION banner,
// send requests with an "id", read lines. Lines are kept as the server sent them so `--format json`
// passes them through byte for byte (a JSON library would reorder keys and reprint numbers).
#include <chrono>
#include <deque>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "core/expected.hpp"

namespace gaitd::gaitctl {

using Json = nlohmann::ordered_json;

// One server object: the line as received (without '\n') and its parse.
struct ServerObject {
  std::string line;
  Json json;
  std::string cls() const { return json.value("class", std::string()); }
};

class Connection {
 public:
  // Connects to `path`, reads VERSION and checks the protocol major version.
  static Expected<Connection> open(const std::string& path);

  Connection(Connection&& other) noexcept;
  Connection& operator=(Connection&& other) noexcept;
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;
  ~Connection();

  const Json& version() const { return version_; }
  const std::string& path() const { return path_; }

  // The next object: kept ones first (received while a request waited), then from the socket.
  // Errc::kClosed when gaitd closed the connection, kTimeout when `timeout` passed.
  Expected<ServerObject> read(std::optional<std::chrono::milliseconds> timeout = std::nullopt);

  // Sends {"cmd": cmd, "id": n, …fields} and returns the reply carrying that id (an ERROR object
  // is a reply too). Objects that arrive meanwhile are kept for read().
  Expected<ServerObject> request(const std::string& cmd, Json fields = Json::object(),
                                 std::chrono::milliseconds timeout = std::chrono::seconds(10));

 private:
  Connection(int fd, std::string path) : fd_(fd), path_(std::move(path)) {}
  Expected<ServerObject> read_socket(std::optional<std::chrono::milliseconds> timeout);
  Expected<void> send_line(const std::string& line);

  int fd_ = -1;
  std::string path_;
  std::string buffer_;
  std::deque<ServerObject> kept_;
  Json version_;
  std::int64_t next_id_ = 1;
};

// Prints "gaitctl: <cmd>: <code>: <message>" for an ERROR reply and returns the exit code:
// 2 when the request was at fault (bad_arg, bad_json, unknown_cmd), else 1.
int report_error_reply(const std::string& cmd, const ServerObject& reply);
// Prints "gaitctl: <what>: <message>" and returns 1 (connection and I/O failures).
int report_failure(const std::string& what, const Error& error);

}  // namespace gaitd::gaitctl
