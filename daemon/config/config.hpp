#pragma once
// The daemon's configuration file (DESIGN.md §7, docs/CONFIGURATION.md): [server], [capture], [log],
// [pipeline] and one [[device]] table per device. Loading is strict: an unknown key, a value of the
// wrong type or out of range is a ConfigError whose message names the file, the line and the key,
// because a silently ignored typo in a lab's config costs a day of recordings.
#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "core/config.hpp"
#include "core/expected.hpp"
#include "drivers/device_config.hpp"
#include "drivers/emulator.hpp"
#include "drivers/registry.hpp"
#include "proto/capture/naming.hpp"
#include "proto/messages/classes.hpp"

namespace gaitd::daemon {

inline constexpr const char* kDefaultConfigPath = "/etc/gaitd/gaitd.toml";
inline constexpr std::uintmax_t kMaxConfigBytes = std::uintmax_t{1} << 20;  // larger is not a configuration

// A bad key or value (exit code 2). The message already names the file, line and key.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The file exists but cannot be read (exit code 3).
class ConfigFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// spdlog's level order, without pulling spdlog into every includer.
enum class LogLevel : std::uint8_t { kTrace, kDebug, kInfo, kWarn, kError, kCritical, kOff };
std::optional<LogLevel> parse_log_level(std::string_view name);
std::string_view log_level_name(LogLevel level);

// The per-component loggers (docs/CODING_STYLE.md, "Comments and tests"). Other areas fetch them
// with spdlog::get(name).
inline constexpr std::array<std::string_view, 8> kLogComponents = {"daemon", "server",   "pipeline", "capture",
                                                                   "xsens",  "shimmer3", "mqtt",     "http"};

enum class LogSink : std::uint8_t { kAuto, kJournal, kStderr };

struct ServerConfig {
  std::string socket;                     // "" = default resolution (socket_path.hpp)
  std::uint32_t socket_mode = 0660;       // permission bits of the Unix socket file
  std::string socket_group;               // "" = the daemon's primary group
  bool tcp = false;                       // loopback TCP listener, off by default (no authentication)
  std::string tcp_address = "127.0.0.1";  // "127.0.0.1" or "::1": loopback only
  std::uint16_t tcp_port = 7040;
  std::uint32_t max_clients = 64;
  std::uint64_t client_queue_bytes = 4u << 20;  // per-client send queue bound
  double stuck_timeout_s = 5.0;                 // a congested client that takes no byte this long is disconnected
  double request_timeout_s = 10.0;              // a started request line must end within this time
  double shutdown_flush_s = 1.0;                // on stop, how long queued messages may still drain
};

struct CaptureConfig {
  std::string directory;   // "" = $STATE_DIRECTORY/captures, else $XDG_STATE_HOME/gaitd/captures
  bool always_on = false;  // record every session from start-up
  // Base name of a recording's files (proto/capture/naming.hpp: {name} {start} {date} {time} {host});
  // the writer adds ".gaitcap" (".001.gaitcap", … for continuations).
  std::string file_template = std::string(proto::capture::kDefaultTemplate);
  std::uint64_t rotate_size_mib = 0;  // 0 = no size rotation
  double rotate_interval_s = 0.0;     // 0 = no time rotation
  double flush_interval_s = 1.0;      // fdatasync period; bounds what a power cut can lose
};

struct LogConfig {
  LogLevel level = LogLevel::kInfo;
  std::array<std::optional<LogLevel>, kLogComponents.size()> components{};  // overrides, by kLogComponents index
  LogSink sink = LogSink::kAuto;

  LogLevel level_of(std::string_view component) const;
};

// [mqtt] (docs/MQTT.md): the bridge to a broker, off while `broker` is empty.
struct MqttConfig {
  std::string broker;  // as written: "mqtt://host[:port]", "mqtts://host[:port]" or "host[:port]"; "" = off
  std::string host;    // from `broker`
  std::uint16_t port = 1883;
  bool tls = false;          // mqtts:// (default port 8883)
  std::string client_id;     // "" = "gaitd-<hostname>"
  std::string topic_prefix;  // "" = "gaitd/<hostname>"
  proto::ClassSet classes = proto::kDefaultWatchClasses;
  std::array<std::uint8_t, proto::kServerClassCount> qos = default_qos();  // by ServerClass
  std::uint32_t keepalive_s = 30;
  std::string username;
  std::string password_file;  // the password is its first line
  std::string ca_file;        // TLS: CA certificates (PEM); "" = the system's (/etc/ssl/certs)
  std::string cert_file;      // TLS client certificate (PEM), with key_file
  std::string key_file;
  std::uint64_t queue_bytes = 4u << 20;  // objects waiting for the broker, acknowledged or not
  std::uint32_t reconnect_min_s = 1;
  std::uint32_t reconnect_max_s = 30;
  bool commands = false;  // subscribe to <prefix>/command (mark, record, calibrate, ping)

  bool enabled() const { return !broker.empty(); }
  static std::array<std::uint8_t, proto::kServerClassCount> default_qos() {
    std::array<std::uint8_t, proto::kServerClassCount> q{};
    q.fill(1);
    q[static_cast<std::size_t>(proto::ServerClass::kSample)] = 0;
    return q;
  }
};

// [http] (docs/LIVE_VIEW.md): the live view in the browser, off while `listen` is empty.
struct HttpConfig {
  std::string listen;                 // as written: "127.0.0.1:8080", "[::1]:8080", "localhost:8080"; "" = off
  bool off = false;                   // listen = "off": not even for --simulate
  std::string address = "127.0.0.1";  // from `listen`
  std::uint16_t port = 8080;
  bool allow_remote = false;            // a non-loopback `listen` must say so: no authentication
  std::uint32_t max_clients = 16;       // live views (WebSocket sessions) at once
  std::uint32_t max_connections = 128;  // HTTP connections at once

  bool enabled() const { return !listen.empty(); }
};

// "127.0.0.1:8080" → address and port; false (with `why`) when it is not that shape.
bool parse_listen_address(std::string_view text, std::string& address, std::uint16_t& port, std::string& why);

struct DaemonConfig {
  std::string source = "(built-in defaults)";  // the file it came from, for messages
  ServerConfig server;
  CaptureConfig capture;
  LogConfig log;
  MqttConfig mqtt;
  HttpConfig http;
  core::PipelineConfig pipeline;
  std::vector<drivers::DeviceConfig> devices;
};

// Parses TOML text; `source` names it in messages. Throws ConfigError.
// An `emulate:` port is checked by building its emulator (drivers::make_port_emulator), so that no bad
// port gets to run.
DaemonConfig parse_config(std::string_view text, const std::string& source);
// Reads and parses a file. Throws ConfigFileError (unreadable) or ConfigError.
DaemonConfig load_config_file(const std::filesystem::path& path);
// The configuration gaitd runs with: `explicit_path` if given (must exist), else the default path
// if it exists, else the built-in defaults.
DaemonConfig load_config(const std::optional<std::filesystem::path>& explicit_path);

// Where captures go: [capture] directory if set, else $STATE_DIRECTORY/captures (systemd's
// StateDirectory=, first entry), else $XDG_STATE_HOME/gaitd/captures, else
// $HOME/.local/state/gaitd/captures. Environment values are passed in (tests); capture_directory()
// reads the process's.
struct PathEnvironment {
  std::string state_directory;
  std::string xdg_state_home;
  std::string home;
  static PathEnvironment current();
};
std::string capture_directory(const CaptureConfig& capture, const PathEnvironment& env);
inline std::string capture_directory(const CaptureConfig& capture) {
  return capture_directory(capture, PathEnvironment::current());
}

}  // namespace gaitd::daemon
