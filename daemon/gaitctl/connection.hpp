#pragma once
// gaitctl's edge to gaitd. The socket, the framing and the VERSION check are the shipped client's
// (proto/cpp/gaitd_client.hpp, the one labs copy); this adapter turns its exceptions into the
// Expected results gaitctl's commands are written with, in one place (connection.cpp), and adds what
// only a command-line tool says (where to look when there is no daemon).
#include <chrono>
#include <string>

#include "core/expected.hpp"
#include "proto/cpp/gaitd_client.hpp"

namespace gaitd::gaitctl {

using Json = nlohmann::json;

// One server object: the line as received (without '\n'), passed through by `--format json` byte
// for byte, and its parse.
using ServerObject = client::ServerObject;

class Connection {
 public:
  // How long gaitctl waits for the VERSION banner and for each request's reply.
  static constexpr std::chrono::milliseconds kReplyTimeout{10000};

  // Connects to `path`, reads VERSION and checks the protocol major version.
  static Expected<Connection> open(const std::string& path);

  const Json& version() const { return client_.version(); }
  const std::string& path() const { return client_.path(); }

  // The next object: kept ones first (received while a request waited), then from the socket.
  // Errc::kClosed when gaitd closed the connection, kTimeout when `timeout` passed.
  Expected<ServerObject> read(std::chrono::milliseconds timeout);

  // Sends {"cmd": cmd, "id": n, …fields} and returns the reply carrying that id (an ERROR object
  // is a reply too). Objects that arrive meanwhile are kept for read().
  Expected<ServerObject> request(const std::string& cmd, Json fields = Json::object());

 private:
  explicit Connection(client::Client c) : client_(std::move(c)) {}
  client::Client client_;
};

// Prints "gaitctl: <cmd>: <code>: <message>" for an ERROR reply and returns the exit code:
// 2 when the request was at fault (bad_arg, bad_json, unknown_cmd), else 1.
int report_error_reply(const std::string& cmd, const ServerObject& reply);
// Prints "gaitctl: <what>: <message>" and returns 1 (connection and I/O failures).
int report_failure(const std::string& what, const Error& error);

}  // namespace gaitd::gaitctl
