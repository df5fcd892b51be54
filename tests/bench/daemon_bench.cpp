// daemon_bench --gaitd PATH [--watchers N] [--sample-watchers M] [--duration S] [--segments K]
//              [--scenario walk] [--rate 512] [--warmup S] [--flush-ms MS] [--read-pacing-ms MS]
//              [--epoll] [--keep DIR] [--extra-config FILE] [--simulate SCENARIO]
// Measures a real gaitd process (issue 4 §7) against three emulated devices on ptys that this
// program owns, so it knows when every device byte was written:
//
//   latency   from the write() of the chunk holding the last byte of the sample that closes a
//             segment, to the read() that brings a DISTANCE watcher that segment's DISTANCE line.
//             Which sample closes a segment comes from running the very bytes written (and the
//             bytes gaitd sent back) through the same drivers' Session and core::StreamPipeline
//             in-process afterwards: decoding and the pipeline are deterministic, so segment k of
//             a stream closes on the same sample in both (checked: t_end must agree exactly).
//   cpu, rss  utime+stime of gaitd from /proc/PID/stat over the measured window (after a warm-up),
//             VmRSS/VmHWM from /proc/PID/status at its end.
//   fan-out   SAMPLE watchers (decimation 1) count every line; OVERFLOW lines and the per-client
//             drop counters of a final STATS request show any loss.
//
// Devices: an Xsens MTi (legacy MTData, 512 Hz: the legacy family's top rate; MTData2 rates must
// divide 400 Hz) and two Shimmer3 (512 Hz, LN + WR accelerometers), all driven by the families'
// first-class emulators. With --simulate SCENARIO instead: the devices `gaitd --simulate=SCENARIO`
// runs (offline::simulated_devices(); for walk, an MTi-100 at 200 Hz and a Shimmer3 with its gyro at
// 256 Hz on a walker's feet, gait mode, axis travel), with their rates, sensors and ranges, on ptys
// this program owns as above. Prints a key=value report; exit 0, 1 on a setup failure or a mismatch.
#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <poll.h>
#include <signal.h>
#include <sstream>
#include <string>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <thread>
#include <time.h>
#include <unistd.h>
#include <vector>

#include "core/pipeline/stream_pipeline.hpp"
#include "daemon/config/config.hpp"
#include "daemon/gaitd/daemon_backend.hpp"
#include "daemon/gaitd/device_manager.hpp"
#include "daemon/offline/simulate.hpp"
#include "drivers/registry.hpp"
#include "drivers/transport/port.hpp"
#include "drivers/transport/pty_transport.hpp"
#include "tests/bench/latency_stats.hpp"

namespace {

using gaitd::bench::mono_ns;
using gaitd::bench::percentile;

using namespace gaitd;

// One chunk of link traffic, in order: what the device wrote (to_host) or what gaitd wrote.
struct Chunk {
  bool to_host = true;
  std::int64_t t_ns = 0;  // to_host: just after write() returned; else just after read() returned
  std::size_t offset = 0, size = 0;
};

// An emulated device on a pty master: EmulatorHost's loop (drivers/emulator_host.cpp) with ns
// waits and a log of every chunk and its time.
struct Device {
  std::string driver;
  drivers::DeviceConfig device_config;  // what gaitd's [[device]] says (its port: the pty slave)
  drivers::EmulatorConfig emulator_config;
  std::unique_ptr<drivers::Emulator> emulator;
  drivers::PtyPair pty;
  std::vector<std::uint8_t> arena;
  std::vector<Chunk> chunks;
  std::uint64_t bytes_written = 0, bytes_dropped = 0;
  std::thread thread;

  // flush_ns > 0: hold the device's bytes and write them every flush_ns, as a USB-serial bridge's
  // latency timer (FTDI: 1–16 ms) or a Bluetooth SPP link delivers them; 0: each frame at its time.
  void run(const std::atomic<bool>& stop, std::int64_t flush_ns) {
    std::vector<std::uint8_t> out, pending;
    std::int64_t next_flush = mono_ns() + flush_ns;
    std::array<std::uint8_t, 4096> buffer{};
    out.reserve(8192);
    const int fd = pty.master->fd();
    while (!stop.load(std::memory_order_relaxed)) {
      out.clear();
      emulator->advance(mono_ns(), out);
      pending.insert(pending.end(), out.begin(), out.end());
      if (pending.size() > (64u << 10)) {  // as EmulatorHost: a device never waits for the host
        const std::size_t excess = pending.size() - (64u << 10);
        pending.erase(pending.begin(), pending.begin() + static_cast<std::ptrdiff_t>(excess));
        bytes_dropped += excess;
      }
      const bool flush_due = flush_ns == 0 || mono_ns() >= next_flush;
      if (flush_due && flush_ns > 0) next_flush += flush_ns * ((mono_ns() - next_flush) / flush_ns + 1);
      if (!pending.empty() && flush_due) {
        auto n = pty.master->write_some(pending);
        const std::int64_t t = mono_ns();
        if (n && *n > 0) {
          chunks.push_back({true, t, arena.size(), *n});
          arena.insert(arena.end(), pending.begin(), pending.begin() + static_cast<std::ptrdiff_t>(*n));
          bytes_written += *n;
          pending.erase(pending.begin(), pending.begin() + static_cast<std::ptrdiff_t>(*n));
        }
      }
      const std::int64_t next = emulator->next_event_ns();
      std::int64_t wait = next == drivers::kNever ? 5'000'000 : next - mono_ns();
      wait = std::clamp<std::int64_t>(wait, 0, 5'000'000);
      if (flush_ns > 0) wait = std::clamp<std::int64_t>(next_flush - mono_ns(), 0, wait);
      if (!pending.empty() && flush_ns == 0) wait = std::min<std::int64_t>(wait, 200'000);
      pollfd pfd{fd, POLLIN, 0};
      const timespec ts{0, static_cast<long>(wait)};
      if (::ppoll(&pfd, 1, &ts, nullptr) > 0 && (pfd.revents & POLLIN)) {
        const ssize_t got = ::read(fd, buffer.data(), buffer.size());
        if (got > 0) {
          const std::int64_t t = mono_ns();
          chunks.push_back({false, t, arena.size(), static_cast<std::size_t>(got)});
          arena.insert(arena.end(), buffer.begin(), buffer.begin() + got);
          emulator->on_host_bytes(std::span(buffer.data(), static_cast<std::size_t>(got)), t);
        }
      }
    }
  }
};

// A Unix-socket client. DISTANCE watchers keep every line with its read time (parsed afterwards, so
// the read loop does nothing but read); SAMPLE watchers count lines by class.
struct Watcher {
  int fd = -1;
  bool samples = false;
  std::vector<std::pair<std::int64_t, std::string>> distance_lines;
  std::vector<std::string> overflow_lines;
  std::uint64_t sample_lines = 0, other_lines = 0, bytes = 0;
  std::atomic<std::uint64_t> distance_count{0};  // read by the main thread to stop early
  std::thread thread;

  std::vector<char> buf;
  std::string carry;
  void run() {
    while (read_once()) {
    }
  }
  // One read() and the lines it completes, stamped with the time read() returned. False at EOF.
  bool read_once() {
    if (buf.empty()) buf.resize(samples ? 256 * 1024 : 16 * 1024);
    const ssize_t n = ::read(fd, buf.data(), buf.size());
    if (n <= 0) return n < 0 && errno == EINTR;
    const std::int64_t t = mono_ns();
    bytes += static_cast<std::uint64_t>(n);
    const char* p = buf.data();
    const char* end = p + n;
    while (p < end) {
      const char* nl = static_cast<const char*>(std::memchr(p, '\n', static_cast<std::size_t>(end - p)));
      if (nl == nullptr) {
        carry.append(p, end);
        break;
      }
      std::string_view line(p, static_cast<std::size_t>(nl - p));
      std::string joined;
      if (!carry.empty()) {
        joined = carry;
        joined.append(line);
        line = joined;
        carry.clear();
      }
      classify(line, t);
      p = nl + 1;
    }
    return true;
  }
  void classify(std::string_view line, std::int64_t t) {
    if (line.starts_with("{\"class\":\"SAMPLE\"")) {
      ++sample_lines;
    } else if (line.starts_with("{\"class\":\"DISTANCE\"")) {
      distance_lines.emplace_back(t, std::string(line));
      distance_count.fetch_add(1, std::memory_order_relaxed);
    } else if (line.starts_with("{\"class\":\"OVERFLOW\"")) {
      overflow_lines.emplace_back(line);
    } else {
      ++other_lines;
    }
  }
};

int connect_unix(const std::string& path) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return -1;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::snprintf(addr.sun_path, sizeof addr.sun_path, "%s", path.c_str());
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

// Reads one line (blocking, with a deadline); "" on timeout or EOF.
std::string read_line(int fd, std::string& carry, std::int64_t timeout_ns) {
  const std::int64_t deadline = mono_ns() + timeout_ns;
  while (true) {
    if (auto nl = carry.find('\n'); nl != std::string::npos) {
      std::string line = carry.substr(0, nl);
      carry.erase(0, nl + 1);
      return line;
    }
    const std::int64_t left = deadline - mono_ns();
    if (left <= 0) return {};
    pollfd pfd{fd, POLLIN, 0};
    if (::poll(&pfd, 1, static_cast<int>(left / 1'000'000) + 1) <= 0) continue;
    char buf[65536];
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n <= 0) return {};
    carry.append(buf, static_cast<std::size_t>(n));
  }
}

bool send_line(int fd, const std::string& text) {
  const std::string line = text + "\n";
  return ::send(fd, line.data(), line.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(line.size());
}

// A request on a fresh connection; returns the first reply object of `want` class.
nlohmann::json request(const std::string& socket, const nlohmann::json& req, const std::string& want) {
  const int fd = connect_unix(socket);
  if (fd < 0) return {};
  std::string carry;
  nlohmann::json reply;
  if (send_line(fd, req.dump())) {
    for (int i = 0; i < 50; ++i) {
      const std::string line = read_line(fd, carry, 5'000'000'000);
      if (line.empty()) break;
      auto j = nlohmann::json::parse(line, nullptr, false);
      if (j.is_object() && j.value("class", "") == want) {
        reply = std::move(j);
        break;
      }
    }
  }
  ::close(fd);
  return reply;
}

// Connects, checks VERSION, subscribes; leaves the socket ready for the reading thread.
bool subscribe(Watcher& w, const std::string& socket) {
  w.fd = connect_unix(socket);
  if (w.fd < 0) return false;
  std::string carry;
  const std::string version = read_line(w.fd, carry, 5'000'000'000);
  if (version.find("\"VERSION\"") == std::string::npos) return false;
  nlohmann::json req = {{"cmd", "watch"}, {"id", 1}};
  if (w.samples) {
    req["classes"] = {"SAMPLE"};
    req["sample_decimation"] = 1;
  } else {
    req["classes"] = {"DISTANCE"};
  }
  if (!send_line(w.fd, req.dump())) return false;
  const std::string reply = read_line(w.fd, carry, 5'000'000'000);
  if (reply.find("\"WATCH\"") == std::string::npos) return false;
  // Anything already read after the reply belongs to the watch: classify it with its arrival time.
  std::size_t start = 0;
  for (auto nl = carry.find('\n'); nl != std::string::npos; nl = carry.find('\n', start)) {
    w.classify(std::string_view(carry).substr(start, nl - start), mono_ns());
    start = nl + 1;
  }
  return true;
}

struct ProcTimes {
  double cpu_s = 0.0;
  long rss_kb = -1, hwm_kb = -1;
  int threads = 0;
};

ProcTimes proc_times(pid_t pid) {
  ProcTimes r;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
  // Fields after the parenthesised command name: state is field 3, utime 14, stime 15.
  const auto close = text.rfind(')');
  if (close != std::string::npos) {
    std::vector<std::string> fields;
    std::size_t pos = close + 2;
    while (pos < text.size()) {
      const auto sp = text.find(' ', pos);
      fields.push_back(text.substr(pos, sp == std::string::npos ? std::string::npos : sp - pos));
      if (sp == std::string::npos) break;
      pos = sp + 1;
    }
    if (fields.size() > 13) {
      const double tick = static_cast<double>(::sysconf(_SC_CLK_TCK));
      r.cpu_s = (std::stod(fields[11]) + std::stod(fields[12])) / tick;  // fields[0] is field 3
    }
  }
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmRSS:", 0) == 0) r.rss_kb = std::stol(line.substr(6));
    if (line.rfind("VmHWM:", 0) == 0) r.hwm_kb = std::stol(line.substr(6));
    if (line.rfind("Threads:", 0) == 0) r.threads = std::stoi(line.substr(8));
  }
  return r;
}

// utime+stime of every thread of pid, by name/tid, seconds.
std::map<std::string, double> thread_times(pid_t pid) {
  std::map<std::string, double> out;
  const double tick = static_cast<double>(::sysconf(_SC_CLK_TCK));
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator("/proc/" + std::to_string(pid) + "/task", ec)) {
    std::ifstream stat(entry.path() / "stat");
    std::string text((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
    const auto open = text.find('('), close = text.rfind(')');
    if (open == std::string::npos || close == std::string::npos) continue;
    // gaitd does not name its threads: tell them apart by id (the main thread's id is the pid).
    const std::string name = text.substr(open + 1, close - open - 1) + "/" + entry.path().filename().string();
    std::istringstream rest(text.substr(close + 2));
    std::string field;
    double utime = 0, stime = 0;
    for (int i = 3; i <= 15 && rest >> field; ++i) {
      if (i == 14) utime = std::stod(field);
      if (i == 15) stime = std::stod(field);
    }
    out[name] += (utime + stime) / tick;
  }
  return out;
}

// Context switches (voluntary + involuntary) of every thread of pid, by name/tid: how often each
// thread slept and woke, which is what costs CPU at 512 Hz.
std::map<std::string, double> thread_switches(pid_t pid) {
  std::map<std::string, double> out;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator("/proc/" + std::to_string(pid) + "/task", ec)) {
    std::ifstream status(entry.path() / "status");
    std::string line, name;
    double n = 0;
    while (std::getline(status, line)) {
      if (line.rfind("Name:", 0) == 0) name = line.substr(line.find_first_not_of(" \t", 5));
      if (line.rfind("voluntary_ctxt_switches:", 0) == 0 || line.rfind("nonvoluntary_ctxt_switches:", 0) == 0)
        n += std::stod(line.substr(line.find(':') + 1));
    }
    out[name + "/" + entry.path().filename().string()] = n;
  }
  return out;
}

// Replays one device's link log through its Session and StreamPipelines: for every closed segment,
// the write time of the chunk that completed its closing sample.
struct Closure {
  std::int64_t t_write_ns = 0;
  double t_end = 0.0;
  bool at_shutdown = false;  // closed by the device-lost flush at the end, as gaitd does on SIGTERM
};
struct Replay final : drivers::SessionSink {
  core::PipelineConfig config;
  std::vector<std::unique_ptr<core::StreamPipeline>> pipelines;
  std::vector<std::string> names;
  std::map<std::pair<std::string, std::uint32_t>, Closure>* closures = nullptr;
  std::int64_t current_write_ns = 0;
  bool flushing = false;
  std::uint64_t samples = 0;
  struct NullEvents final : core::EventSink {
    void emit(const core::PipelineEvent&) override {}
  } events;

  void on_stream(std::size_t index, const core::StreamInfo& info) override {
    if (pipelines.size() <= index) {
      pipelines.resize(index + 1);
      names.resize(index + 1);
    }
    if (pipelines[index]) return;  // a layout change keeps the stream (and its pipeline), as the engine does
    auto p = core::StreamPipeline::create(static_cast<core::StreamId>(index), info, config);
    if (!p) return;
    names[index] = info.name;
    (*p)->set_segment_observer(
        [this, index](const core::SegmentResult& r, std::span<const core::Vec3>, const core::EstimatorParams&) {
          (*closures)[{names[index], r.segment}] = {current_write_ns, r.t_end, flushing};
          closed_now = true;
        });
    pipelines[index] = std::move(*p);
  }
  // CPU time of process_sample() for the samples that closed a segment: the pipeline's own share
  // of the latency (estimators, noise, result), measured in-process on this machine.
  std::vector<double> closing_us;
  bool closed_now = false;
  void on_sample(const core::RawSample& sample) override {
    ++samples;
    if (sample.stream < pipelines.size() && pipelines[sample.stream]) {
      closed_now = false;
      timespec a{}, b{};
      clock_gettime(CLOCK_THREAD_CPUTIME_ID, &a);
      pipelines[sample.stream]->process_sample(sample, events);
      clock_gettime(CLOCK_THREAD_CPUTIME_ID, &b);
      if (closed_now)
        closing_us.push_back(1e6 * static_cast<double>(b.tv_sec - a.tv_sec) +
                             1e-3 * static_cast<double>(b.tv_nsec - a.tv_nsec));
    }
  }
};

struct Options {
  std::string gaitd;
  int watchers = 50;
  int sample_watchers = 0;
  double duration_s = 60.0;
  std::size_t segments = 0;  // stop early once the first watcher has this many DISTANCE lines
  std::string scenario = "walk";
  double rate = 512.0;
  double warmup_s = 5.0;
  double flush_ms = 0.0;
  double read_pacing_ms = -1.0;  // < 0: gaitd's default
  bool epoll = false;
  std::string keep;
  std::string extra_config;  // a TOML file appended to gaitd's configuration ([mqtt], [http], …)
  std::string simulate;      // the devices of `gaitd --simulate=SCENARIO` instead of the three above
};

int fail(const std::string& message) {
  std::fprintf(stderr, "daemon_bench: %s\n", message.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "daemon_bench: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--gaitd")
      o.gaitd = value();
    else if (a == "--watchers")
      o.watchers = std::stoi(value());
    else if (a == "--sample-watchers")
      o.sample_watchers = std::stoi(value());
    else if (a == "--duration")
      o.duration_s = std::stod(value());
    else if (a == "--segments")
      o.segments = std::stoul(value());
    else if (a == "--scenario")
      o.scenario = value();
    else if (a == "--rate")
      o.rate = std::stod(value());
    else if (a == "--warmup")
      o.warmup_s = std::stod(value());
    else if (a == "--flush-ms")
      o.flush_ms = std::stod(value());
    else if (a == "--read-pacing-ms")
      o.read_pacing_ms = std::stod(value());
    else if (a == "--epoll")
      o.epoll = true;
    else if (a == "--keep")
      o.keep = value();
    else if (a == "--extra-config")
      o.extra_config = value();
    else if (a == "--simulate")
      o.simulate = value();
    else {
      std::fprintf(stderr,
                   "usage: daemon_bench --gaitd PATH [--watchers N] [--sample-watchers M] [--duration S] "
                   "[--segments K] [--scenario walk] [--rate 512] [--warmup S] [--flush-ms MS] [--read-pacing-ms MS] "
                   "[--epoll] [--keep DIR] [--extra-config FILE.toml] [--simulate SCENARIO]\n");
      return 2;
    }
  }
  if (o.gaitd.empty()) return fail("--gaitd PATH is required");
  ::signal(SIGPIPE, SIG_IGN);

  // Devices on ptys.
  std::vector<std::unique_ptr<Device>> devices;
  if (o.simulate.empty()) {
    const struct {
      const char* driver;
      const char* model;
      std::uint64_t seed;
    } kDevices[] = {{"xsens-mti", "mti-legacy", 11}, {"shimmer3", "shimmer3-ls", 12}, {"shimmer3", "shimmer3-ls", 13}};
    for (const auto& d : kDevices) {
      auto dev = std::make_unique<Device>();
      dev->driver = d.driver;
      dev->device_config.driver = d.driver;
      dev->device_config.rate_hz = static_cast<int>(o.rate);
      if (dev->driver == "xsens-mti") dev->device_config.family["output"] = std::string("legacy");
      dev->emulator_config.model = d.model;
      dev->emulator_config.scenario = o.scenario;
      dev->emulator_config.seed = d.seed;
      dev->emulator_config.rate_hz = o.rate;
      devices.push_back(std::move(dev));
    }
  } else {
    // gaitd's own simulated devices, each on a pty of ours instead of gaitd's in-process emulator.
    for (const drivers::DeviceConfig& config : offline::simulated_devices(o.simulate)) {
      auto dev = std::make_unique<Device>();
      dev->driver = config.driver;
      dev->device_config = config;
      auto emulator_config = drivers::parse_emulated_port(config.port);
      if (!emulator_config) return fail(emulator_config.error().message);
      dev->emulator_config = *emulator_config;
      dev->emulator_config.rate_hz = config.rate_hz;
      devices.push_back(std::move(dev));
    }
    o.scenario = o.simulate;
  }
  for (auto& dev : devices) {
    const drivers::DriverFactory* factory = drivers::find_driver(dev->driver);
    if (factory == nullptr) return fail("no driver " + dev->driver);
    auto emulator = factory->make_emulator(dev->emulator_config);
    if (!emulator) return fail("no emulator model " + dev->emulator_config.model + ": " + emulator.error().message);
    dev->emulator = std::move(*emulator);
    auto pair = drivers::open_pty_pair();
    if (!pair) return fail(pair.error().message);
    dev->pty = std::move(*pair);
    dev->arena.reserve(16u << 20);
    dev->chunks.reserve(1u << 20);
  }

  // gaitd's configuration: the three ptys, enough clients, defaults otherwise.
  std::string dir = o.keep;
  if (dir.empty()) {
    char tmpl[] = "/tmp/gaitd-bench-XXXXXX";
    if (::mkdtemp(tmpl) == nullptr) return fail("mkdtemp failed");
    dir = tmpl;
  } else {
    std::filesystem::create_directories(dir);
  }
  const std::string socket = dir + "/gaitd.sock";
  std::string toml = "[server]\nsocket = \"" + socket +
                     "\"\nmax_clients = " + std::to_string(o.watchers + o.sample_watchers + 16) + "\n\n";
  if (!o.simulate.empty() && offline::walk_scenario(o.simulate))
    // As DaemonBackend sets up the walker's feet: one segment per stride, distances along the travel.
    toml += "[pipeline]\naxis = \"travel\"\n\n[pipeline.segmentation]\nmode = \"gait\"\n\n";
  for (const auto& dev : devices) {
    const drivers::DeviceConfig& c = dev->device_config;
    toml += "[[device]]\ndriver = \"" + dev->driver + "\"\nport = \"" + dev->pty.slave_path +
            "\"\nrate_hz = " + std::to_string(static_cast<int>(c.rate_hz)) + "\n";
    if (!c.sensors.empty()) {
      toml += "sensors = [";
      for (std::size_t i = 0; i < c.sensors.size(); ++i) toml += (i ? ", \"" : "\"") + c.sensors[i] + "\"";
      toml += "]\n";
    }
    // The family's own keys (wr_range_g, output), as TOML.
    for (const auto& [key, value] : c.family)
      std::visit(
          [&](const auto& v) {
            using V = std::decay_t<decltype(v)>;
            if constexpr (std::is_same_v<V, std::string>)
              toml += key + " = \"" + v + "\"\n";
            else if constexpr (std::is_same_v<V, bool>)
              toml += key + (v ? " = true\n" : " = false\n");
            else
              toml += key + " = " + std::to_string(v) + "\n";
          },
          value);
    if (o.read_pacing_ms >= 0.0) toml += "read_pacing_ms = " + std::to_string(o.read_pacing_ms) + "\n";
  }
  if (!o.extra_config.empty()) {
    std::ifstream extra(o.extra_config);
    if (!extra) return fail("cannot read --extra-config " + o.extra_config);
    toml += "\n" + std::string(std::istreambuf_iterator<char>(extra), {}) + "\n";
  }
  const std::string config_path = dir + "/gaitd.toml";
  std::ofstream(config_path) << toml;
  core::PipelineConfig pipeline_config;
  try {
    pipeline_config = daemon::parse_config(toml, config_path).pipeline;
  } catch (const std::exception& e) {
    return fail(std::string("config: ") + e.what());
  }

  std::atomic<bool> stop_devices{false};
  const auto flush_ns = static_cast<std::int64_t>(o.flush_ms * 1e6);
  for (auto& dev : devices)
    dev->thread = std::thread([&stop_devices, flush_ns, d = dev.get()] { d->run(stop_devices, flush_ns); });

  const std::string log_path = dir + "/gaitd.log";
  const pid_t pid = ::fork();
  if (pid < 0) return fail("fork failed");
  if (pid == 0) {
    const int log = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (log >= 0) {
      ::dup2(log, STDOUT_FILENO);
      ::dup2(log, STDERR_FILENO);
    }
    ::execl(o.gaitd.c_str(), o.gaitd.c_str(), "--config", config_path.c_str(), "--foreground", "--log-level", "warn",
            static_cast<char*>(nullptr));
    std::_Exit(127);
  }
  auto stop_all = [&] {
    ::kill(pid, SIGTERM);
    int status = 0;
    for (int i = 0; i < 100 && ::waitpid(pid, &status, WNOHANG) == 0; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (::waitpid(pid, &status, WNOHANG) == 0) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
    }
    stop_devices.store(true);
    for (auto& dev : devices)
      if (dev->thread.joinable()) dev->thread.join();
  };

  // Wait for the socket and for every stream to appear in DEVICES as streaming.
  const std::int64_t t_start = mono_ns();
  bool streaming = false;
  nlohmann::json devices_reply;
  while (mono_ns() - t_start < 30'000'000'000) {
    int status = 0;
    if (::waitpid(pid, &status, WNOHANG) == pid) {
      stop_devices.store(true);
      for (auto& dev : devices) dev->thread.join();
      return fail("gaitd exited during start-up; see " + log_path);
    }
    devices_reply = request(socket, {{"cmd", "devices"}}, "DEVICES");
    if (devices_reply.is_object() && devices_reply.contains("devices")) {
      int n = 0;
      for (const auto& d : devices_reply["devices"])
        if (d.value("state", "") == "streaming") ++n;
      if (n == static_cast<int>(devices.size())) {
        streaming = true;
        break;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  if (!streaming) {
    stop_all();
    return fail("devices did not all reach streaming within 30 s: " + devices_reply.dump() + "; see " + log_path);
  }
  const double startup_s = 1e-9 * static_cast<double>(mono_ns() - t_start);

  // Watchers.
  std::vector<std::unique_ptr<Watcher>> watchers;
  for (int i = 0; i < o.watchers + o.sample_watchers; ++i) {
    auto w = std::make_unique<Watcher>();
    w->samples = i >= o.watchers;
    if (!subscribe(*w, socket)) {
      stop_all();
      return fail("watcher " + std::to_string(i) + " could not subscribe");
    }
    watchers.push_back(std::move(w));
  }
  // DISTANCE watchers: a thread each (independent clients), or with --epoll one thread reading all
  // of them as their sockets become readable (isolates gaitd's fan-out from 50 client wake-ups).
  std::thread epoll_thread;
  const int epfd = o.epoll ? ::epoll_create1(EPOLL_CLOEXEC) : -1;
  for (auto& w : watchers) {
    if (o.epoll && !w->samples) {
      epoll_event ev{};
      ev.events = EPOLLIN;
      ev.data.ptr = w.get();
      ::epoll_ctl(epfd, EPOLL_CTL_ADD, w->fd, &ev);
    } else {
      w->thread = std::thread([p = w.get()] { p->run(); });
    }
  }
  if (o.epoll)
    epoll_thread = std::thread([epfd, open = o.watchers] {
      std::array<epoll_event, 64> events{};
      int remaining = open;
      while (remaining > 0) {
        const int n = ::epoll_wait(epfd, events.data(), static_cast<int>(events.size()), 1000);
        for (int i = 0; i < n; ++i) {
          auto* w = static_cast<Watcher*>(events[static_cast<std::size_t>(i)].data.ptr);
          if (!w->read_once()) {
            ::epoll_ctl(epfd, EPOLL_CTL_DEL, w->fd, nullptr);
            --remaining;
          }
        }
      }
    });

  // Warm-up, then the measured window.
  std::this_thread::sleep_for(std::chrono::duration<double>(o.warmup_s));
  const ProcTimes p0 = proc_times(pid);
  const auto threads0 = thread_times(pid);
  const auto switches0 = thread_switches(pid);
  const std::int64_t w0 = mono_ns();
  while (mono_ns() - w0 < static_cast<std::int64_t>(o.duration_s * 1e9)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    if (o.segments > 0 && !watchers.empty() && !watchers[0]->samples &&
        watchers[0]->distance_count.load(std::memory_order_relaxed) >= o.segments)
      break;
  }
  const ProcTimes p1 = proc_times(pid);
  const auto threads1 = thread_times(pid);
  const auto switches1 = thread_switches(pid);
  const double window_s = 1e-9 * static_cast<double>(mono_ns() - w0);
  const nlohmann::json stats = request(socket, {{"cmd", "stats"}}, "STATS");
  stop_all();  // gaitd closes every client: the watcher threads see EOF
  for (auto& w : watchers)
    if (w->thread.joinable()) w->thread.join();
  if (epoll_thread.joinable()) epoll_thread.join();
  if (epfd >= 0) ::close(epfd);
  for (auto& w : watchers) ::close(w->fd);

  // Replay every device's link log to find each segment's closing write.
  std::map<std::pair<std::string, std::uint32_t>, Closure> closures;
  std::uint64_t replay_samples = 0;
  std::vector<double> closing_us;
  for (auto& dev : devices) {
    Replay replay;
    replay.config = pipeline_config;
    replay.closures = &closures;
    drivers::SessionOptions session_options;
    session_options.source = dev->pty.slave_path;
    auto session = drivers::find_driver(dev->driver)->make_session(replay, session_options);
    for (const Chunk& c : dev->chunks) {
      const std::span<const std::uint8_t> bytes(dev->arena.data() + c.offset, c.size);
      if (c.to_host) {
        replay.current_write_ns = c.t_ns;
        session->on_bytes_in(bytes, c.t_ns);
      } else {
        session->on_bytes_out(bytes);
      }
    }
    // gaitd stops first (SIGTERM) and closes the open segments as device_lost; one in the rest
    // after its motion closes normally (docs/SEGMENTATION.md), so its DISTANCE has no device_lost
    // flag. Flush the same way here, so such a segment is known as closed at shutdown.
    replay.flushing = true;
    core::StreamItem lost;
    lost.is_command = true;
    lost.command.kind = core::StreamCommand::Kind::kDeviceLost;
    for (auto& p : replay.pipelines)
      if (p) p->process(lost, replay.events);
    replay_samples += replay.samples;
    closing_us.insert(closing_us.end(), replay.closing_us.begin(), replay.closing_us.end());
  }

  // Latencies.
  std::vector<double> all_us, first_us, last_us;
  std::map<std::pair<std::string, std::uint32_t>, std::pair<double, double>> per_segment;  // min, max
  std::uint64_t unmatched = 0, t_end_mismatch = 0, distance_lines = 0, closed_at_shutdown = 0;
  std::string unmatched_example, distance_example, slowest;
  double slowest_us = 0.0;
  for (auto& w : watchers) {
    for (const auto& [t_read, line] : w->distance_lines) {
      ++distance_lines;
      const auto j = nlohmann::json::parse(line, nullptr, false);
      if (!j.is_object()) {
        ++unmatched;
        continue;
      }
      const std::pair<std::string, std::uint32_t> key{j.value("stream", ""), j.value("segment", 0u)};
      auto it = closures.find(key);
      if (it == closures.end()) {
        // Segments that gaitd closes at shutdown (device_lost) have no closing sample.
        if (line.find("device_lost") != std::string::npos) {
          ++closed_at_shutdown;
          continue;
        }
        ++unmatched;
        if (unmatched_example.empty()) unmatched_example = line;
        continue;
      }
      if (it->second.at_shutdown) {
        ++closed_at_shutdown;
        continue;
      }
      if (distance_example.empty()) distance_example = line;
      if (std::abs(j.value("t_end", -1.0) - it->second.t_end) > 1e-9) {
        ++t_end_mismatch;
        continue;
      }
      const double us = 1e-3 * static_cast<double>(t_read - it->second.t_write_ns);
      all_us.push_back(us);
      if (us > slowest_us) {
        slowest_us = us;
        slowest = key.first + " segment " + std::to_string(key.second) + " samples " +
                  std::to_string(j.value("samples", 0)) + " flags " + j["quality"]["flags"].dump();
      }
      auto [seg, fresh] = per_segment.try_emplace(key, us, us);
      if (!fresh) {
        seg->second.first = std::min(seg->second.first, us);
        seg->second.second = std::max(seg->second.second, us);
      }
    }
  }
  for (const auto& [key, mm] : per_segment) {
    first_us.push_back(mm.first);
    last_us.push_back(mm.second);
  }

  // Fan-out.
  std::uint64_t sample_lines = 0, overflow_lines = 0, min_samples = UINT64_MAX, max_samples = 0;
  for (auto& w : watchers) {
    if (!w->samples) continue;
    sample_lines += w->sample_lines;
    overflow_lines += w->overflow_lines.size();
    min_samples = std::min(min_samples, w->sample_lines);
    max_samples = std::max(max_samples, w->sample_lines);
  }
  std::uint64_t stats_dropped_samples = 0, stats_dropped_other = 0, stats_clients = 0;
  if (stats.is_object() && stats.contains("clients"))
    for (const auto& c : stats["clients"]) {
      ++stats_clients;
      stats_dropped_samples += c.value("dropped_samples", 0ull);
      stats_dropped_other += c.value("dropped_other", 0ull);
    }
  std::uint64_t device_dropped = 0, device_bytes = 0;
  for (auto& dev : devices) {
    device_dropped += dev->bytes_dropped;
    device_bytes += dev->bytes_written;
  }

  const double cpu_pct = 100.0 * (p1.cpu_s - p0.cpu_s) / window_s;
  std::string rates;  // per device, in order
  for (const auto& dev : devices)
    rates += (rates.empty() ? "" : ",") + dev->emulator_config.model + "@" +
             std::to_string(static_cast<int>(dev->device_config.rate_hz));
  std::printf(
      "devices=%zu rate_hz=%s scenario=%s flush_ms=%g read_pacing_ms=%s epoll=%d watchers=%d sample_watchers=%d "
      "startup_s=%.2f window_s=%.1f\n",
      devices.size(), rates.c_str(), o.scenario.c_str(), o.flush_ms,
      o.read_pacing_ms < 0.0 ? "default" : std::to_string(o.read_pacing_ms).c_str(), o.epoll ? 1 : 0, o.watchers,
      o.sample_watchers, startup_s, window_s);
  std::printf("gaitd_cpu_pct=%.3f gaitd_cpu_s=%.3f gaitd_vmrss_kb=%ld gaitd_vmhwm_kb=%ld gaitd_threads=%d\n", cpu_pct,
              p1.cpu_s - p0.cpu_s, p1.rss_kb, p1.hwm_kb, p1.threads);
  std::printf("gaitd_thread_cpu_pct");
  for (const auto& [name, t1] : threads1) {
    const auto it = threads0.find(name);
    std::printf(" %s=%.2f", name.c_str(), 100.0 * (t1 - (it == threads0.end() ? 0.0 : it->second)) / window_s);
  }
  std::printf("\n");
  std::printf("gaitd_thread_switches_per_s");
  for (const auto& [name, n1] : switches1) {
    const auto it = switches0.find(name);
    std::printf(" %s=%.0f", name.c_str(), (n1 - (it == switches0.end() ? 0.0 : it->second)) / window_s);
  }
  std::printf("\n");
  std::printf("device_bytes=%" PRIu64 " device_bytes_dropped=%" PRIu64 " replay_samples=%" PRIu64
              " closed_segments=%zu\n",
              device_bytes, device_dropped, replay_samples, closures.size());
  if (o.watchers > 0) {
    std::printf("distance_lines=%" PRIu64 " segments=%zu unmatched=%" PRIu64 " t_end_mismatch=%" PRIu64
                " closed_at_shutdown=%" PRIu64 "\n",
                distance_lines, per_segment.size(), unmatched, t_end_mismatch, closed_at_shutdown);
    if (!unmatched_example.empty()) std::printf("unmatched_example=%s\n", unmatched_example.c_str());
    if (!slowest.empty()) std::printf("slowest_us=%.0f slowest=%s\n", slowest_us, slowest.c_str());
    if (!distance_example.empty()) std::printf("distance_example=%s\n", distance_example.c_str());
    auto row = [](const char* name, const std::vector<double>& v) {
      // min: a negative one would mean gaitd closed the segment before the replay's closing sample.
      std::printf("latency_%s_us n=%zu min=%.0f p50=%.0f p90=%.0f p99=%.0f max=%.0f\n", name, v.size(),
                  v.empty() ? std::nan("") : *std::min_element(v.begin(), v.end()), percentile(v, 50),
                  percentile(v, 90), percentile(v, 99),
                  v.empty() ? std::nan("") : *std::max_element(v.begin(), v.end()));
    };
    row("all", all_us);
    row("first_watcher", first_us);
    row("last_watcher", last_us);
    row("closing_sample_cpu", closing_us);  // in-process StreamPipeline, not gaitd
  }
  if (o.sample_watchers > 0) {
    std::printf("sample_lines=%" PRIu64 " per_watcher_min=%" PRIu64 " per_watcher_max=%" PRIu64
                " overflow_lines=%" PRIu64 " stats_clients=%" PRIu64 " stats_dropped_samples=%" PRIu64
                " stats_dropped_other=%" PRIu64 "\n",
                sample_lines, min_samples, max_samples, overflow_lines, stats_clients, stats_dropped_samples,
                stats_dropped_other);
  }
  if (stats.is_object() && stats.contains("pipeline"))
    std::printf("stats_pipeline=%s\n", stats["pipeline"].dump().c_str());
  if (o.keep.empty()) std::filesystem::remove_all(dir);
  const bool ok = (o.watchers == 0 || (unmatched == 0 && t_end_mismatch == 0 && !all_us.empty()));
  return ok ? 0 : 1;
}
