#pragma once
// The live view (docs/LIVE_VIEW.md): a small HTTP server on the server's own Asio thread that
// serves the page built into the binary (web/, embedded by CMake) and, at /ws, a WebSocket that
// speaks the socket protocol itself. Each WebSocket becomes a ClientSession of the Server
// (Server::add_client), so it has the same requests, classes, limits and slow-client rules as a
// socket client; only the framing differs (one WebSocket message carries one or more lines).
//
// Bounded: at most http.max_connections HTTP connections (a request must arrive within 10 s and
// fit 8 KiB of header), at most http.max_clients live views; more are refused, logged and counted
// (STATS "http"). Requests whose Host is not an address or this machine's name (DNS rebinding),
// and WebSockets opened from another origin, are refused: the page can start recordings.
#include <cstdint>
#include <memory>
#include <string>

#include "core/expected.hpp"
#include "daemon/config/config.hpp"
#include "daemon/gaitd/asio.hpp"
#include "daemon/gaitd/server.hpp"

namespace gaitd::daemon {

class HttpServer final : public ServerExtension {
 public:
  // `io` runs the server thread; `server` takes the WebSocket sessions. Both outlive this object.
  HttpServer(asio::io_context& io, Server& server, const HttpConfig& config);
  ~HttpServer() override;
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // Binds and listens; the message names http.listen and the reason (address in use, …).
  Expected<void> open();
  // Stops accepting and closes the HTTP connections; WebSocket sessions are the Server's (its
  // stop() says goodbye to them like to any client).
  void stop();
  // "http://127.0.0.1:8080/" (after open()).
  std::string url() const;

  void fill_stats(proto::StatsState& stats) const override;

  // Shared with the connections, which may outlive a stop().
  struct State;

 private:
  void accept();

  asio::io_context& io_;
  Server& server_;
  const HttpConfig config_;
  asio::ip::tcp::acceptor acceptor_;
  std::shared_ptr<State> state_;
};

}  // namespace gaitd::daemon
