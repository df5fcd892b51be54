#include "daemon/gaitd/app.hpp"

#include <csignal>
#include <cstdio>
#include <filesystem>
#include <system_error>
#include <unistd.h>

#include "daemon/gaitd/device_manager.hpp"
#include "daemon/gaitd/logging.hpp"
#include "daemon/gaitd/socket_path.hpp"
#include "gaitd_version.hpp"
#include "proto/capture/reader.hpp"

namespace gaitd::daemon {
namespace {

std::shared_ptr<spdlog::logger> log() {
  return component_logger("daemon");
}

// How often STATUS= is refreshed; systemctl status shows it.
constexpr std::chrono::seconds kStatusPeriod{2};

// Where `gaitd --simulate` serves the live view unless [http] says otherwise (README, scripts/demo).
constexpr const char* kDemoListen = "127.0.0.1:8080";

std::string hostname() {
  char name[256] = {};
  if (::gethostname(name, sizeof name - 1) != 0) return "localhost";
  std::string s(name);
  if (const std::size_t dot = s.find('.'); dot != std::string::npos) s.resize(dot);
  return s.empty() ? "localhost" : s;
}

}  // namespace

App::App(DaemonConfig config, RunOptions options, std::unique_ptr<Backend> backend)
    : config_(std::move(config)),
      options_(std::move(options)),
      backend_(std::move(backend)),
      notifier_(Notifier::from_environment()),
      signals_(io_, SIGTERM, SIGINT),
      watchdog_timer_(io_),
      status_timer_(io_) {
  const SocketEnvironment env = SocketEnvironment::current();
  socket_path_ = daemon_socket_path(options_.socket, config_.server.socket, env);
  const bool explicit_path = !options_.socket.empty() || !env.gaitd_socket.empty() || !config_.server.socket.empty();
  server_ = std::make_unique<Server>(io_, config_.server, socket_path_, explicit_path, backend_.get());
  if (config_.mqtt.enabled()) {
    mqtt_ = std::make_unique<MqttBridge>(io_, *server_, config_.mqtt, hostname());
  }
  HttpConfig http = config_.http;
  if (!http.enabled() && !http.off && options_.simulate) {
    std::string why;
    http.listen = kDemoListen;
    parse_listen_address(http.listen, http.address, http.port, why);
    http_implicit_ = true;
  }
  if (http.enabled()) http_ = std::make_unique<HttpServer>(io_, *server_, http);
}

App::~App() {
  http_.reset();
  mqtt_.reset();
  if (server_) server_->stop_deferred();
  if (backend_) backend_->stop();
  server_.reset();
}

int App::run() {
  log()->info("gaitd {} starting (configuration: {})", kRelease, config_.source);
  if (auto opened = server_->open(); !opened) {
    log()->critical("{}", opened.error().message);
    return 1;
  }
  if (http_) {
    if (auto opened = http_->open(); !opened) {
      if (!http_implicit_) {
        log()->critical("{}", opened.error().message);
        return 1;
      }
      // The demo must not fail because another program (or another gaitd) holds the port.
      log()->warn("{}; going on without the live view (set [http] listen to another port)", opened.error().message);
      http_.reset();
    }
    if (http_) server_->attach(*http_);
  }
  if (mqtt_) {
    if (auto started = mqtt_->start(); !started) {
      log()->critical("{}", started.error().message);
      return 1;
    }
    server_->attach(*mqtt_);  // before the backend starts: the first DEVICE objects are queued
  }
  if (backend_) {
    if (auto started = backend_->start(*server_); !started) {
      log()->critical("{}", started.error().message);
      backend_->stop();
      server_.reset();  // removes the socket file
      return startup_exit_code(started.error(), options_.replay.has_value());
    }
  }
  signals_.async_wait([this](const boost::system::error_code& ec, int signal) {
    if (!ec) shutdown(signal == SIGTERM ? "SIGTERM" : "SIGINT");
  });
  notifier_.ready(status_line());
  if (auto period = notifier_.watchdog_period()) {
    log()->debug("watchdog: pinging every {} ms", period->count() / 1000);
    notifier_.watchdog();
    schedule_watchdog();
  }
  schedule_status();
  log()->info("ready: {}", status_line());
  io_.run();
  if (backend_) {
    if (auto damaged = backend_->input_error()) {
      log()->error("stopped; the input was damaged: {}", damaged->message);
      return 3;
    }
  }
  log()->info("stopped");
  return 0;
}

void App::request_stop() {
  asio::post(io_, [this] { shutdown("stop requested"); });
}

void App::shutdown(const char* why) {
  if (stopping_) return;
  stopping_ = true;
  log()->info("stopping ({})", why);
  notifier_.stopping();
  signals_.cancel();
  status_timer_.cancel();
  // The backend goes first so its last objects are still delivered (after a record start or stop
  // in flight has finished); the watchdog keeps running until the server has flushed.
  if (http_) http_->stop();
  server_->stop_deferred();
  if (backend_) backend_->stop();
  server_->stop([this] {
    // The bridge goes last so that the objects of the backend's stop (devices lost) reach the
    // broker too.
    auto finish = [this] {
      watchdog_timer_.cancel();
      io_.stop();
    };
    if (mqtt_)
      mqtt_->stop(config_.server.shutdown_flush_s, finish);
    else
      finish();
  });
}

void App::schedule_watchdog() {
  const auto period = *notifier_.watchdog_period();
  watchdog_timer_.expires_after(period);
  watchdog_timer_.async_wait([this](const boost::system::error_code& ec) {
    if (ec) return;
    notifier_.watchdog();
    schedule_watchdog();
  });
}

void App::schedule_status() {
  status_timer_.expires_after(kStatusPeriod);
  status_timer_.async_wait([this](const boost::system::error_code& ec) {
    if (ec || stopping_) return;
    notifier_.status(status_line());
    schedule_status();
  });
}

std::string App::status_line() const {
  std::string s;
  if (backend_) {
    const BackendSummary b = backend_->summary();
    s = std::to_string(b.devices) + (b.devices == 1 ? " device" : " devices") + " (" + std::to_string(b.streaming) +
        " streaming), " + std::to_string(b.streams) + (b.streams == 1 ? " stream" : " streams");
    if (b.recording) s += ", recording";
  } else {
    s = "no devices";
  }
  const std::size_t clients = server_->clients();
  s += ", " + std::to_string(clients) + (clients == 1 ? " client" : " clients");
  if (http_) s += ", live view " + http_->url();
  return s;
}

int gaitd_main(int argc, const char* const* argv) {
  // Writes to a vanished client must fail with EPIPE, not kill the daemon.
  std::signal(SIGPIPE, SIG_IGN);
  // A capture that reaches RLIMIT_FSIZE must fail its write with EFBIG (the recorder stops and tells
  // clients, CAPTURE.md "Errors"), not kill the daemon with SIGXFSZ.
  std::signal(SIGXFSZ, SIG_IGN);
  CommandLine command_line = parse_command_line(argc, argv);
  if (const auto* exit = std::get_if<CommandLineExit>(&command_line)) {
    std::fputs(exit->out.c_str(), stdout);
    std::fputs(exit->err.c_str(), stderr);
    return exit->code;
  }
  RunOptions options = std::get<RunOptions>(std::move(command_line));

  DaemonConfig config;
  try {
    config = load_config(options.config);
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "gaitd: %s\n", e.what());
    return 2;
  } catch (const ConfigFileError& e) {
    std::fprintf(stderr, "gaitd: %s\n", e.what());
    return 3;
  }
  if (options.replay) {
    // Before anything starts; the reader refuses at once what is not a regular file (a FIFO would
    // block the open) and names the byte where a foreign or corrupt header goes wrong.
    if (auto capture = proto::capture::CaptureReader::open(*options.replay); !capture) {
      std::fprintf(stderr, "gaitd: --replay: %s\n", capture.error().message.c_str());
      return 3;
    }
  }
  if (options.record) {
    std::error_code ec;
    if (std::filesystem::exists(*options.record, ec) && !std::filesystem::is_directory(*options.record, ec)) {
      std::fprintf(stderr, "gaitd: --record: %s exists and is not a directory\n", options.record->c_str());
      return 2;
    }
  }

  init_logging(config.log, options.log_level,
               use_journal(config.log.sink, options.foreground, LogEnvironment::current()));
  try {
    auto backend = make_backend(config, options);
    if (!backend) {
      const int code = startup_exit_code(backend.error(), options.replay.has_value());
      // The reader's message names the file and the byte offset.
      log()->critical("{}{}", code == 3 ? "--replay: " : "", backend.error().message);
      return code;
    }
    App app(std::move(config), std::move(options), std::move(*backend));
    return app.run();
  } catch (const std::exception& e) {
    log()->critical("{}", e.what());
    return 1;
  }
}

}  // namespace gaitd::daemon
