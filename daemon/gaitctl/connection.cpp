#include "daemon/gaitctl/connection.hpp"

#include <cerrno>
#include <cstdio>
#include <stdexcept>

#include "daemon/gaitctl/command.hpp"

namespace gaitd::gaitctl {
namespace {

// The one place the client's exceptions become gaitctl's errors. `connecting`: a failed connect
// gets the hint a user needs (no daemon, or not in its group).
template <class T, class F>
Expected<T> guarded(F&& talk, bool connecting = false) {
  try {
    return talk();
  } catch (const client::ConnectionClosed& e) {
    return make_error(Errc::kClosed, e.what());
  } catch (const client::ConnectionError& e) {
    std::string hint;
    if (connecting && (e.error_number() == ENOENT || e.error_number() == ECONNREFUSED))
      hint = " (is gaitd running? see docs/SERVICE.md)";
    if (connecting && e.error_number() == EACCES) hint = " (join group gaitd to use the system service)";
    return make_error(Errc::kIo, e.what() + hint);
  } catch (const std::invalid_argument& e) {  // a request longer than a protocol line
    return make_error(Errc::kInvalidArgument, e.what());
  }
}

}  // namespace

Expected<Connection> Connection::open(const std::string& path) {
  return guarded<Connection>([&] { return Connection(client::Client(path, kReplyTimeout)); }, true);
}

Expected<ServerObject> Connection::read(std::chrono::milliseconds timeout) {
  auto object = guarded<std::optional<ServerObject>>([&] { return client_.read_object_for(timeout); });
  if (!object) return object.error();
  if (!*object) return make_error(Errc::kTimeout, "no answer from gaitd at " + path());
  return std::move(**object);
}

Expected<ServerObject> Connection::request(const std::string& cmd, Json fields) {
  return guarded<ServerObject>([&] {
    try {
      return client_.request_object(cmd, std::move(fields));
    } catch (const client::Error& e) {
      // gaitctl's commands tell a refused request by its class and map its code to an exit code.
      return ServerObject{e.line(), e.reply()};
    }
  });
}

int report_error_reply(const std::string& cmd, const ServerObject& reply) {
  const std::string code = reply.json.value("code", std::string("error"));
  std::fprintf(stderr, "gaitctl: %s: %s: %s\n", cmd.c_str(), code.c_str(),
               reply.json.value("message", std::string()).c_str());
  return code == "bad_arg" || code == "bad_json" || code == "unknown_cmd" ? kExitUsage : kExitRuntime;
}

int report_failure(const std::string& what, const Error& error) {
  std::fprintf(stderr, "gaitctl: %s: %s\n", what.c_str(), error.message.c_str());
  return kExitRuntime;
}

}  // namespace gaitd::gaitctl
