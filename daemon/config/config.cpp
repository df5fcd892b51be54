#include "daemon/config/config.hpp"

#include <algorithm>
#include <arpa/inet.h>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <toml++/toml.h>
#include <utility>

#include "daemon/config/settings.hpp"
#include "drivers/registry.hpp"
#include "drivers/transport/port.hpp"

namespace gaitd::daemon {
namespace {

constexpr std::array<std::string_view, 7> kLogLevelNames = {"trace", "debug",    "info", "warn",
                                                            "error", "critical", "off"};

std::string type_name(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::table:
      return "a table";
    case toml::node_type::array:
      return "an array";
    case toml::node_type::string:
      return "a string";
    case toml::node_type::integer:
      return "an integer";
    case toml::node_type::floating_point:
      return "a float";
    case toml::node_type::boolean:
      return "a boolean";
    case toml::node_type::date:
      return "a date";
    case toml::node_type::time:
      return "a time";
    case toml::node_type::date_time:
      return "a date-time";
    default:
      return "nothing";
  }
}

std::string join(std::span<const std::string_view> names) {
  std::string out;
  for (std::string_view n : names) {
    if (!out.empty()) out += ", ";
    out += n;
  }
  return out;
}

// Reads one TOML table: every key it knows is taken exactly once; finish() rejects the rest.
class TableReader {
 public:
  TableReader(const toml::table& table, std::string prefix, const std::string& file)
      : table_(table), prefix_(std::move(prefix)), file_(file) {}

  std::string full(std::string_view key) const {
    return prefix_.empty() ? std::string(key) : prefix_ + "." + std::string(key);
  }

  [[noreturn]] void fail(const toml::node* at, std::string_view key, const std::string& what) const {
    throw ConfigError(where(at) + full(key) + ": " + what);
  }

  std::string where(const toml::node* at) const {
    std::ostringstream s;
    s << file_;
    const toml::source_region& src = at != nullptr ? at->source() : table_.source();
    if (src.begin.line != 0) s << ':' << src.begin.line << ':' << src.begin.column;
    s << ": ";
    return s.str();
  }

  bool written(std::string_view key) const { return table_.contains(key); }

  // The keys written in the table that nothing has taken yet, in file order.
  std::vector<std::string> untaken() const {
    std::vector<std::string> keys;
    for (auto&& [k, v] : table_)
      if (std::find(known_.begin(), known_.end(), k.str()) == known_.end()) keys.emplace_back(k.str());
    return keys;
  }

  const toml::node* take(std::string_view key) {
    known_.emplace_back(key);
    return table_.get(key);
  }

  void boolean(std::string_view key, bool& out) {
    if (const toml::node* n = take(key)) {
      if (const auto* b = n->as_boolean())
        out = b->get();
      else
        fail(n, key, "must be true or false (got " + type_name(*n) + ")");
    }
  }

  template <class T>
  void integer(std::string_view key, T& out, std::int64_t lo, std::int64_t hi) {
    if (const toml::node* n = take(key)) out = static_cast<T>(integer_value(n, key, lo, hi));
  }

  std::int64_t integer_value(const toml::node* n, std::string_view key, std::int64_t lo, std::int64_t hi) const {
    const auto* i = n->as_integer();
    if (i == nullptr) fail(n, key, "must be an integer (got " + type_name(*n) + ")");
    const std::int64_t v = i->get();
    if (v < lo || v > hi)
      fail(n, key,
           "must be between " + std::to_string(lo) + " and " + std::to_string(hi) + " (got " + std::to_string(v) + ")");
    return v;
  }

  void number(std::string_view key, double& out, Range range) {
    if (const toml::node* n = take(key)) out = number_value(n, key, range);
  }

  void optional_number(std::string_view key, std::optional<double>& out, Range range) {
    if (const toml::node* n = take(key)) out = number_value(n, key, range);
  }

  double number_value(const toml::node* n, std::string_view key, Range range) const {
    double v = 0.0;
    if (const auto* f = n->as_floating_point())
      v = f->get();
    else if (const auto* i = n->as_integer())
      v = static_cast<double>(i->get());
    else
      fail(n, key, "must be a number (got " + type_name(*n) + ")");
    if (!std::isfinite(v)) fail(n, key, "must be a finite number");
    if (!range.contains(v)) {
      std::ostringstream got;
      got << v;
      fail(n, key, "must be in " + range.describe() + " (got " + got.str() + ")");
    }
    return v;
  }

  // Returns the node too, so callers can point later cross-checks at it.
  const toml::node* string(std::string_view key, std::string& out) {
    const toml::node* n = take(key);
    if (n != nullptr) out = string_value(n, key);
    return n;
  }

  std::string string_value(const toml::node* n, std::string_view key) const {
    const auto* s = n->as_string();
    if (s == nullptr) fail(n, key, "must be a string (got " + type_name(*n) + ")");
    return s->get();
  }

  template <class E, std::size_t N>
  const toml::node* choice(std::string_view key, E& out, const std::array<std::pair<std::string_view, E>, N>& choices) {
    const toml::node* n = take(key);
    if (n == nullptr) return nullptr;
    std::array<std::string_view, N> names;
    for (std::size_t i = 0; i < N; ++i) names[i] = choices[i].first;
    out = choices[choice_index(n, key, names)].second;
    return n;
  }

  // The position of the node's string among `names`.
  std::size_t choice_index(const toml::node* n, std::string_view key, std::span<const std::string_view> names) const {
    const std::string v = string_value(n, key);
    for (std::size_t i = 0; i < names.size(); ++i)
      if (names[i] == v) return i;
    fail(n, key, "must be one of " + join(names) + " (got \"" + v + "\")");
  }

  const toml::node* strings(std::string_view key, std::vector<std::string>& out) {
    const toml::node* n = take(key);
    if (n == nullptr) return nullptr;
    const auto* arr = n->as_array();
    if (arr == nullptr) fail(n, key, "must be an array of strings (got " + type_name(*n) + ")");
    out.clear();
    for (const toml::node& item : *arr) {
      const auto* s = item.as_string();
      if (s == nullptr) fail(&item, key, "must be an array of strings (an element is " + type_name(item) + ")");
      out.push_back(s->get());
    }
    return n;
  }

  const toml::table* subtable(std::string_view key) {
    const toml::node* n = take(key);
    if (n == nullptr) return nullptr;
    const auto* t = n->as_table();
    if (t == nullptr) fail(n, key, "must be a table (got " + type_name(*n) + ")");
    return t;
  }

  // Every key not taken is a typo or a key of another version: refuse it, naming it.
  void finish() const {
    for (auto&& [k, v] : table_) {
      const std::string_view name = k.str();
      if (std::find(known_.begin(), known_.end(), name) == known_.end()) {
        std::ostringstream s;
        s << file_;
        if (k.source().begin.line != 0) s << ':' << k.source().begin.line << ':' << k.source().begin.column;
        s << ": unknown key '" << full(name) << "'";
        if (!known_.empty()) {
          std::vector<std::string_view> names(known_.begin(), known_.end());
          s << " (known in " << (prefix_.empty() ? std::string("the top level") : "[" + prefix_ + "]") << ": "
            << join(names) << ")";
        }
        throw ConfigError(s.str());
      }
    }
  }

  const std::string& file() const { return file_; }

 private:
  const toml::table& table_;
  std::string prefix_;
  const std::string& file_;
  std::vector<std::string> known_;
};

std::string format_double(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

void read_server(TableReader r, ServerConfig& s) {
  if (const toml::node* n = r.string("socket", s.socket)) {
    // Relative to what? gaitd's working directory is not something a unit file or a user sees.
    if (!s.socket.empty() && s.socket.front() != '/')
      r.fail(n, "socket", "must be an absolute path (got \"" + s.socket + "\")");
  }
  if (const toml::node* n = r.take("socket_mode")) {
    // TOML has octal integers (0o660); a quoted "0660" is accepted too because that is how
    // chmod and systemd's SocketMode= spell it.
    std::int64_t mode = 0;
    if (n->as_integer() != nullptr) {
      mode = n->as_integer()->get();
    } else if (n->as_string() != nullptr) {
      const std::string text = n->as_string()->get();
      const bool octal = !text.empty() && text.size() <= 4 &&
                         std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '7'; });
      if (!octal)
        r.fail(n, "socket_mode", "must be octal permission bits like 0o660 or \"0660\" (got \"" + text + "\")");
      mode = std::stoll(text, nullptr, 8);
    } else {
      r.fail(n, "socket_mode", "must be octal permission bits like 0o660 (got " + type_name(*n) + ")");
    }
    if (mode < 0 || mode > 0777) r.fail(n, "socket_mode", "must be permission bits between 0o000 and 0o777");
    if ((mode & 0600) != 0600)
      r.fail(n, "socket_mode", "must give the owner read and write (0o600 at least), or the daemon locks itself out");
    s.socket_mode = static_cast<std::uint32_t>(mode);
  }
  r.string("socket_group", s.socket_group);
  r.boolean("tcp", s.tcp);
  if (const toml::node* n = r.string("tcp_address", s.tcp_address)) {
    // The protocol has no authentication: only loopback addresses are allowed (DESIGN.md §5).
    if (s.tcp_address != "127.0.0.1" && s.tcp_address != "::1")
      r.fail(n, "tcp_address", "must be a loopback address, \"127.0.0.1\" or \"::1\" (got \"" + s.tcp_address + "\")");
  }
  r.integer("tcp_port", s.tcp_port, 1, 65535);
  r.integer("max_clients", s.max_clients, 1, 4096);
  r.integer("client_queue_bytes", s.client_queue_bytes, 65536, std::int64_t{1} << 30);
  r.number("stuck_timeout_s", s.stuck_timeout_s, Range{0.1, 3600.0});
  r.number("request_timeout_s", s.request_timeout_s, Range{0.1, 3600.0});
  r.number("shutdown_flush_s", s.shutdown_flush_s, Range{0.0, 60.0});
  r.finish();
}

void check_file_template(TableReader& r, const toml::node* n, const std::string& file_template) {
  // The recorder expands it with proto/capture/naming (CAPTURE.md "File names"); the expansion is
  // sanitised, so a '/' could never leave the directory, but a template with one is a mistake.
  if (file_template.find('/') != std::string::npos)
    r.fail(n, "file_template", "must be a file name, without '/' (got \"" + file_template + "\")");
  if (auto ok = proto::capture::validate_template(file_template); !ok) r.fail(n, "file_template", ok.error().message);
}

void read_capture(TableReader r, CaptureConfig& c) {
  if (const toml::node* n = r.string("directory", c.directory)) {
    if (!c.directory.empty() && c.directory.front() != '/')
      r.fail(n, "directory", "must be an absolute path (got \"" + c.directory + "\")");
  }
  r.boolean("always_on", c.always_on);
  if (const toml::node* n = r.string("file_template", c.file_template)) check_file_template(r, n, c.file_template);
  r.integer("rotate_size_mib", c.rotate_size_mib, 0, std::int64_t{1} << 20);
  r.number("rotate_interval_s", c.rotate_interval_s, Range{0.0, 7.0 * 86400.0});
  if (c.rotate_interval_s != 0.0 && c.rotate_interval_s < 1.0)
    r.fail(r.take("rotate_interval_s"), "rotate_interval_s", "must be 0 (off) or at least 1 s");
  r.number("flush_interval_s", c.flush_interval_s, Range{0.01, 3600.0});
  r.finish();
}

LogLevel level_value(TableReader& r, const toml::node* n, std::string_view key) {
  const std::string v = r.string_value(n, key);
  if (auto level = parse_log_level(v)) return *level;
  r.fail(n, key, "must be one of " + join(kLogLevelNames) + " (got \"" + v + "\")");
}

void read_log(TableReader r, LogConfig& l) {
  if (const toml::node* n = r.take("level")) l.level = level_value(r, n, "level");
  r.choice("sink", l.sink,
           std::array<std::pair<std::string_view, LogSink>, 3>{
               {{"auto", LogSink::kAuto}, {"journal", LogSink::kJournal}, {"stderr", LogSink::kStderr}}});
  if (const toml::table* t = r.subtable("components")) {
    TableReader c(*t, r.full("components"), r.file());
    for (std::size_t i = 0; i < kLogComponents.size(); ++i)
      if (const toml::node* n = c.take(kLogComponents[i])) l.components[i] = level_value(c, n, kLogComponents[i]);
    c.finish();
  }
  r.finish();
}

// pipeline.methods: "all" or a list of names; a string list is the common case, "all" the default.
void read_methods(TableReader& r, core::PipelineConfig& p) {
  const toml::node* n = r.take("methods");
  if (n == nullptr) return;
  core::MethodSet set;
  bool all = false;
  auto add = [&](const toml::node* at, const std::string& name) {
    if (name == "all") {
      if (!set.empty()) r.fail(at, "methods", "\"all\" already includes every method: list it alone");
      for (core::Method m : core::kAllMethods) set.insert(m);
      all = true;
      return;
    }
    if (all) r.fail(at, "methods", "\"all\" already includes \"" + name + "\": list it alone");
    const auto m = core::parse_method(name);
    if (!m) {
      std::array<std::string_view, core::kMethodCount + 1> names;
      for (std::size_t i = 0; i < core::kMethodCount; ++i) names[i] = core::method_name(core::kAllMethods[i]);
      names[core::kMethodCount] = "all";
      r.fail(at, "methods", "unknown method \"" + name + "\" (known: " + join(names) + ")");
    }
    if (set.contains(*m)) r.fail(at, "methods", "lists \"" + name + "\" twice");
    set.insert(*m);
  };
  if (n->as_string() != nullptr) {
    add(n, n->as_string()->get());
  } else if (const auto* arr = n->as_array()) {
    for (const toml::node& item : *arr) {
      if (item.as_string() == nullptr)
        r.fail(&item, "methods", "must be \"all\" or an array of method names (an element is " + type_name(item) + ")");
      add(&item, item.as_string()->get());
    }
  } else {
    r.fail(n, "methods", "must be \"all\" or an array of method names (got " + type_name(*n) + ")");
  }
  if (set.empty()) r.fail(n, "methods", "must name at least one method");
  p.methods = set;
}

// pipeline.primary, after pipeline.methods (it must be one of them).
void read_primary(TableReader& r, core::PipelineConfig& p) {
  const toml::node* primary_node = nullptr;
  if (const toml::node* n = r.take("primary")) {
    const std::string name = r.string_value(n, "primary");
    const auto m = core::parse_method(name);
    if (!m) r.fail(n, "primary", "unknown method \"" + name + "\"");
    p.primary = *m;
    primary_node = n;
  }
  if (!p.methods.contains(p.primary))
    r.fail(primary_node != nullptr ? primary_node : r.take("methods"), "primary",
           "method \"" + std::string(core::method_name(p.primary)) + "\" is not in pipeline.methods");
}

// One setting of settings.cpp's table, with the type and range checks it declares.
void read_setting(TableReader& r, const Setting& s, core::PipelineConfig& p) {
  struct Read {
    TableReader& r;
    const Setting& s;
    core::PipelineConfig& p;
    void operator()(const NumberMember& m) const { r.number(s.key, m.of(p), s.range); }
    void operator()(const OptionalNumberMember& m) const { r.optional_number(s.key, m.of(p), s.range); }
    void operator()(const IntegerMember& m) const {
      r.integer(s.key, m.of(p), static_cast<std::int64_t>(s.range.lo), static_cast<std::int64_t>(s.range.hi));
    }
    void operator()(const ChoiceMember& m) const {
      if (const toml::node* n = r.take(s.key)) m.set(p, r.choice_index(n, s.key, s.choices));
    }
    void operator()(const MethodsMember&) const { read_methods(r, p); }
    void operator()(const PrimaryMember&) const { read_primary(r, p); }
  };
  std::visit(Read{r, s, p}, s.member);
}

// A rule between keys `a` and `b` is broken: blame `a` if the file sets it (or sets neither), else `b`.
[[noreturn]] void blame(TableReader& r, std::string_view a, const std::string& why_a, std::string_view b,
                        const std::string& why_b) {
  if (r.written(a) || !r.written(b)) r.fail(r.take(a), a, why_a);
  r.fail(r.take(b), b, why_b);
}

// The rules between two keys of one table.
void check_rules(TableReader& r, std::string_view table, const core::PipelineConfig& p) {
  if (table == "pipeline") {
    if (p.calib_min_window_s > p.calib_window_s)
      blame(r, "calib_min_window_s", "must not exceed calib_window_s (" + format_double(p.calib_window_s) + " s)",
            "calib_window_s", "must be at least calib_min_window_s (" + format_double(p.calib_min_window_s) + " s)");
  } else if (table == "pipeline.segmentation") {
    const core::SegmentationConfig& s = p.segmentation;
    if (s.window_s > s.max_segment_s)
      blame(r, "window_s", "must not exceed max_segment_s (" + format_double(s.max_segment_s) + " s)", "max_segment_s",
            "must be at least window_s (" + format_double(s.window_s) + " s)");
    if (2.0 * s.margin_s >= s.max_segment_s)
      blame(r, "margin_s",
            "twice the margin must be shorter than max_segment_s (" + format_double(s.max_segment_s) + " s)",
            "max_segment_s", "must be longer than twice margin_s (" + format_double(s.margin_s) + " s)");
    if (s.still_sigma > s.onset_sigma)
      blame(r, "still_sigma",
            "must not exceed onset_sigma (" + format_double(s.onset_sigma) + "): still would never end motion",
            "onset_sigma",
            "must be at least still_sigma (" + format_double(s.still_sigma) + "): still would never end motion");
  } else if (table == "pipeline.ofi") {
    if (!(p.ofi.fc_min < p.ofi.fc_max))
      blame(r, "fc_max", "must be greater than fc_min (" + format_double(p.ofi.fc_min) + " Hz)", "fc_min",
            "must be less than fc_max (" + format_double(p.ofi.fc_max) + " Hz)");
  }
}

void read_settings(TableReader& r, std::string_view table, core::PipelineConfig& p) {
  for (const Setting& s : pipeline_settings())
    if (s.table == table) read_setting(r, s, p);
  check_rules(r, table, p);
}

// [pipeline] and its sub-tables, as settings.cpp lists them.
void read_pipeline(TableReader r, core::PipelineConfig& p) {
  constexpr std::string_view kPrefix = "pipeline.";
  for (std::string_view table : pipeline_tables()) {
    if (table == "pipeline") {
      read_settings(r, table, p);
      continue;
    }
    const std::string_view name = table.substr(kPrefix.size());
    if (const toml::table* t = r.subtable(name)) {
      TableReader sub(*t, r.full(name), r.file());
      read_settings(sub, table, p);
      sub.finish();
    }
  }
  if (p.ddi_window_s && 2.0 * *p.ddi_window_s >= p.segmentation.max_segment_s)
    r.fail(r.take("ddi_window_s"), "ddi_window_s",
           "twice the window must be shorter than segmentation.max_segment_s (" +
               format_double(p.segmentation.max_segment_s) + " s)");
  r.finish();
}

// What two spellings of one port have in common: a path with its symlinks (/dev/serial/by-id/…)
// and redundant separators resolved, hexadecimal USB ids in one case (the serial stays as written).
std::string port_identity(const drivers::PortSpec& port, const std::string& text) {
  if (port.kind == drivers::PortSpec::Kind::kPath) {
    std::error_code ec;
    const auto resolved = std::filesystem::weakly_canonical(port.path, ec);
    return ec ? std::filesystem::path(port.path).lexically_normal().string() : resolved.string();
  }
  if (port.kind == drivers::PortSpec::Kind::kUsb) return port.usb.text();
  return text;
}

bool valid_name(std::string_view s) {
  return !s.empty() && s.size() <= 64 && std::all_of(s.begin(), s.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.';
  });
}

// A family key's value as the family sees it (registry.hpp); arrays and tables are no family's.
std::optional<drivers::ConfigValue> config_value(const toml::node& node) {
  if (const auto* b = node.as_boolean()) return b->get();
  if (const auto* i = node.as_integer()) return i->get();
  if (const auto* f = node.as_floating_point()) return f->get();
  if (const auto* t = node.as_string()) return t->get();
  return std::nullopt;
}

// "applies to driver \"shimmer3\" only", for a family key written for a family that does not take it.
std::string other_families_key(const std::vector<std::string>& families) {
  std::string names;
  for (const std::string& f : families) names += (names.empty() ? "\"" : ", \"") + f + "\"";
  return std::string("applies to driver") + (families.size() > 1 ? "s " : " ") + names + " only";
}

drivers::DeviceConfig read_device(TableReader r) {
  drivers::DeviceConfig d;
  const std::string live = drivers::driver_list(drivers::Families::kLive);
  const toml::node* driver_node = r.take("driver");
  if (driver_node == nullptr) r.fail(nullptr, "driver", "is required (one of " + live + ")");
  d.driver = r.string_value(driver_node, "driver");
  const drivers::DriverFactory* factory = drivers::find_driver(d.driver);
  if (factory == nullptr || !factory->live)
    r.fail(driver_node, "driver", "must be one of " + live + " (got \"" + d.driver + "\")");

  const toml::node* port_node = r.string("port", d.port);
  const Expected<drivers::PortSpec> port = drivers::parse_port(d.port);
  if (!port) r.fail(port_node, "port", port.error().message);
  if (const toml::node* n = r.string("name", d.name)) {
    // The name becomes the device part of stream names ("<device>/<sensor>") and of globs.
    if (!valid_name(d.name))
      r.fail(n, "name", "must be 1–64 letters, digits, '-', '_' or '.' (got \"" + d.name + "\")");
  }
  r.number("rate_hz", d.rate_hz, Range{0.0, 10000.0});
  r.number("read_pacing_ms", d.read_pacing_ms, Range{0.0, 100.0});
  if (const toml::node* n = r.strings("sensors", d.sensors)) {
    std::set<std::string> seen;
    for (const std::string& s : d.sensors) {
      if (!valid_name(s)) r.fail(n, "sensors", "sensor names are letters, digits, '-', '_' or '.' (got \"" + s + "\")");
      if (!seen.insert(s).second) r.fail(n, "sensors", "lists \"" + s + "\" twice");
    }
  }
  if (const toml::node* n = r.take("baud")) {
    static constexpr std::array<std::int64_t, 11> kBauds = {0,      9600,   19200,  38400,   57600,  115200,
                                                            230400, 460800, 921600, 2000000, 4000000};
    const std::int64_t b = r.integer_value(n, "baud", 0, 4000000);
    if (std::find(kBauds.begin(), kBauds.end(), b) == kBauds.end())
      r.fail(n, "baud",
             "must be 0 (detect) or a standard rate: 9600 … 921600, 2000000, 4000000 (got " + std::to_string(b) + ")");
    d.baud = static_cast<std::uint32_t>(b);
  }
  // The keys only some families take: this family stores and checks its own, and a key of another
  // family is named as such rather than as a typo.
  for (const drivers::FamilyKey& key : factory->keys) {
    const toml::node* n = r.take(key.key);
    if (n == nullptr) continue;
    const std::optional<drivers::ConfigValue> value = config_value(*n);
    if (!value) r.fail(n, key.key, "must be a single value (got " + type_name(*n) + ")");
    if (std::optional<std::string> why = key.store(d, *value)) r.fail(n, key.key, *why);
  }
  for (const std::string& key : r.untaken()) {
    if (std::vector<std::string> families = drivers::families_with_key(key); !families.empty())
      r.fail(r.take(key), key, other_families_key(families));
  }
  // What only the family knows (the rates its devices run at, its sensor names) and, for an
  // emulate: port, the emulator itself are checked here too: a device thread would only retry.
  if (std::optional<drivers::ConfigProblem> problem = factory->check_config(d))
    r.fail(r.take(problem->key), problem->key, problem->why);
  if (port->kind == drivers::PortSpec::Kind::kEmulate) {
    if (auto emulator = drivers::make_port_emulator(*factory, d.port); !emulator) r.fail(port_node, "port", emulator.error().message);
  }
  r.finish();
  return d;
}

bool has_control(std::string_view s) {
  return std::any_of(s.begin(), s.end(), [](char c) { return static_cast<unsigned char>(c) < 0x20 || c == 0x7f; });
}

bool is_loopback_address(const std::string& address) {
  in_addr v4{};
  if (::inet_pton(AF_INET, address.c_str(), &v4) == 1) return (ntohl(v4.s_addr) >> 24) == 127;
  return address == "::1";
}

// "mqtt://host[:port]", "mqtts://host[:port]" or "host[:port]"; host may be "[v6]".
bool parse_broker(const std::string& text, MqttConfig& m, std::string& why) {
  std::string_view rest(text);
  m.tls = false;
  if (rest.rfind("mqtts://", 0) == 0) {
    m.tls = true;
    rest.remove_prefix(8);
  } else if (rest.rfind("mqtt://", 0) == 0) {
    rest.remove_prefix(7);
  } else if (rest.find("://") != std::string_view::npos) {
    why = "must be mqtt://HOST[:PORT], mqtts://HOST[:PORT] or HOST[:PORT] (got \"" + text + "\")";
    return false;
  }
  if (!rest.empty() && rest.back() == '/') rest.remove_suffix(1);
  std::string_view host = rest;
  std::string_view port;
  if (!rest.empty() && rest.front() == '[') {
    const std::size_t close = rest.find(']');
    if (close == std::string_view::npos) {
      why = "an IPv6 address needs its closing ']' (got \"" + text + "\")";
      return false;
    }
    host = rest.substr(1, close - 1);
    if (close + 1 < rest.size()) {
      if (rest[close + 1] != ':') {
        why = "expected ':PORT' after ']' (got \"" + text + "\")";
        return false;
      }
      port = rest.substr(close + 2);
    }
  } else if (const std::size_t colon = rest.rfind(':'); colon != std::string_view::npos) {
    host = rest.substr(0, colon);
    port = rest.substr(colon + 1);
  }
  const bool host_ok = !host.empty() && host.size() <= 253 && std::all_of(host.begin(), host.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '.' || c == '_' || c == ':';
  });
  if (!host_ok) {
    why = "names no host (got \"" + text + "\")";
    return false;
  }
  m.host = std::string(host);
  m.port = m.tls ? 8883 : 1883;
  if (!port.empty() || rest.find(':') != std::string_view::npos) {
    int value = 0;
    const bool digits = !port.empty() && port.size() <= 5 &&
                        std::all_of(port.begin(), port.end(), [](char c) { return c >= '0' && c <= '9'; });
    if (digits) value = std::stoi(std::string(port));
    if (!digits || value < 1 || value > 65535) {
      why = "port must be 1–65535 (got \"" + text + "\")";
      return false;
    }
    m.port = static_cast<std::uint16_t>(value);
  }
  return true;
}

void absolute_path(TableReader& r, std::string_view key, std::string& out) {
  if (const toml::node* n = r.string(key, out); n != nullptr && !out.empty() && out.front() != '/')
    r.fail(n, key, "must be an absolute path (got \"" + out + "\")");
}

void read_mqtt(TableReader r, MqttConfig& m) {
  if (const toml::node* n = r.string("broker", m.broker); n != nullptr && !m.broker.empty()) {
    std::string why;
    if (!parse_broker(m.broker, m, why)) r.fail(n, "broker", why);
  }
  if (const toml::node* n = r.string("client_id", m.client_id)) {
    // MQTT 3.1.1 §3.1.3.1: UTF-8; brokers may refuse long ids, mosquitto takes up to 65535 bytes.
    if (m.client_id.size() > 128 || has_control(m.client_id))
      r.fail(n, "client_id", "must be at most 128 bytes without control characters");
  }
  if (const toml::node* n = r.string("topic_prefix", m.topic_prefix)) {
    // The prefix is the first levels of every topic gaitd publishes (MQTT 3.1.1 §4.7): wildcards
    // cannot be published to, and '$' topics are the broker's own.
    const std::string& p = m.topic_prefix;
    if (p.empty() || p.size() > 256 || has_control(p) || p.find_first_of("+#") != std::string::npos ||
        p.front() == '/' || p.back() == '/' || p.front() == '$' || p.find("//") != std::string::npos)
      r.fail(n, "topic_prefix",
             "must be 1–256 bytes of topic levels separated by single '/', without '+', '#', a leading '$' or "
             "a leading or trailing '/' (got \"" +
                 p + "\")");
  }
  if (const toml::node* n = r.take("classes")) {
    const auto* arr = n->as_array();
    if (arr == nullptr) r.fail(n, "classes", "must be an array of class names (got " + type_name(*n) + ")");
    proto::ClassSet set;
    for (const toml::node& item : *arr) {
      const auto* s = item.as_string();
      if (s == nullptr)
        r.fail(&item, "classes", "must be an array of class names (an element is " + type_name(item) + ")");
      const auto cls = proto::parse_class(s->get());
      if (!cls || !proto::kWatchableClasses.contains(*cls))
        r.fail(
            &item, "classes",
            "unknown class \"" + s->get() + "\" (known: DEVICE, CALIBRATION, SEGMENT, DISTANCE, SAMPLE, MARK, RECORD)");
      set.insert(*cls);
    }
    if (set.empty()) r.fail(n, "classes", "must name at least one class");
    m.classes = set;
  }
  if (const toml::table* t = r.subtable("qos")) {
    TableReader q(*t, r.full("qos"), r.file());
    for (std::size_t i = 0; i < proto::kServerClassCount; ++i) {
      const auto cls = static_cast<proto::ServerClass>(i);
      if (!proto::kWatchableClasses.contains(cls)) continue;
      std::string key(proto::class_name(cls));
      std::transform(key.begin(), key.end(), key.begin(), [](unsigned char c) { return std::tolower(c); });
      if (const toml::node* v = q.take(key)) m.qos[i] = static_cast<std::uint8_t>(q.integer_value(v, key, 0, 2));
    }
    q.finish();
  }
  r.integer("keepalive_s", m.keepalive_s, 5, 65535);
  if (const toml::node* n = r.string("username", m.username); n != nullptr && has_control(m.username))
    r.fail(n, "username", "must not contain control characters");
  absolute_path(r, "password_file", m.password_file);
  if (!m.password_file.empty() && m.username.empty())
    r.fail(r.take("password_file"), "password_file",
           "needs mqtt.username (MQTT sends a password only with a user name)");
  absolute_path(r, "ca_file", m.ca_file);
  absolute_path(r, "cert_file", m.cert_file);
  absolute_path(r, "key_file", m.key_file);
  for (std::string_view key : {"ca_file", "cert_file", "key_file"})
    if (r.written(key) && !m.tls && !m.broker.empty())
      r.fail(r.take(key), key, "applies to an mqtts:// broker only (broker = \"" + m.broker + "\")");
  if (m.cert_file.empty() != m.key_file.empty())
    r.fail(r.take(m.cert_file.empty() ? "key_file" : "cert_file"), m.cert_file.empty() ? "key_file" : "cert_file",
           "cert_file and key_file go together (a client certificate needs its key)");
  r.integer("queue_bytes", m.queue_bytes, 65536, std::int64_t{1} << 30);
  r.integer("reconnect_min_s", m.reconnect_min_s, 1, 3600);
  r.integer("reconnect_max_s", m.reconnect_max_s, 1, 3600);
  if (m.reconnect_max_s < m.reconnect_min_s)
    r.fail(r.take(r.written("reconnect_max_s") ? "reconnect_max_s" : "reconnect_min_s"),
           r.written("reconnect_max_s") ? "reconnect_max_s" : "reconnect_min_s",
           "reconnect_max_s must be at least reconnect_min_s");
  r.boolean("commands", m.commands);
  r.finish();
}

void read_http(TableReader r, HttpConfig& h) {
  const toml::node* listen = r.string("listen", h.listen);
  if (h.listen == "off") {
    h.off = true;
    h.listen.clear();
  } else if (listen != nullptr && !h.listen.empty()) {
    std::string why;
    if (!parse_listen_address(h.listen, h.address, h.port, why)) r.fail(listen, "listen", why);
  }
  r.boolean("allow_remote", h.allow_remote);
  r.integer("max_clients", h.max_clients, 1, 1024);
  r.integer("max_connections", h.max_connections, 1, 4096);
  // The page and its WebSocket have no authentication and can start recordings: the lab network
  // reaches them only when the file says so.
  if (h.enabled() && !h.allow_remote && !is_loopback_address(h.address))
    r.fail(listen, "listen",
           "\"" + h.listen +
               "\" is not a loopback address; the live view has no authentication, so set "
               "http.allow_remote = true to serve it to the network");
  r.finish();
}

std::string position(const std::string& file, const toml::node& n) {
  std::ostringstream s;
  s << file;
  if (n.source().begin.line != 0) s << ':' << n.source().begin.line << ':' << n.source().begin.column;
  return s.str();
}

}  // namespace

std::optional<LogLevel> parse_log_level(std::string_view name) {
  for (std::size_t i = 0; i < kLogLevelNames.size(); ++i)
    if (kLogLevelNames[i] == name) return static_cast<LogLevel>(i);
  if (name == "warning") return LogLevel::kWarn;
  return std::nullopt;
}

std::string_view log_level_name(LogLevel level) {
  return kLogLevelNames[static_cast<std::size_t>(level)];
}

bool parse_listen_address(std::string_view text, std::string& address, std::uint16_t& port, std::string& why) {
  const std::size_t colon = text.rfind(':');
  if (colon == std::string_view::npos || colon + 1 == text.size()) {
    why = "must be ADDRESS:PORT, e.g. \"127.0.0.1:8080\" or \"[::1]:8080\" (got \"" + std::string(text) + "\")";
    return false;
  }
  std::string host(text.substr(0, colon));
  const std::string_view digits = text.substr(colon + 1);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  if (host == "localhost") host = "127.0.0.1";
  in_addr v4{};
  in6_addr v6{};
  if (::inet_pton(AF_INET, host.c_str(), &v4) != 1 && ::inet_pton(AF_INET6, host.c_str(), &v6) != 1) {
    why = "the address must be an IP address or localhost (got \"" + std::string(text) + "\")";
    return false;
  }
  const bool numeric =
      digits.size() <= 5 && std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; });
  const int value = numeric ? std::stoi(std::string(digits)) : 0;
  if (value < 1 || value > 65535) {
    why = "the port must be 1–65535 (got \"" + std::string(text) + "\")";
    return false;
  }
  address = host;
  port = static_cast<std::uint16_t>(value);
  return true;
}

LogLevel LogConfig::level_of(std::string_view component) const {
  for (std::size_t i = 0; i < kLogComponents.size(); ++i)
    if (kLogComponents[i] == component && components[i]) return *components[i];
  return level;
}

DaemonConfig parse_config(std::string_view text, const std::string& source) {
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    std::ostringstream s;
    s << source << ':' << e.source().begin.line << ':' << e.source().begin.column << ": " << e.description();
    throw ConfigError(s.str());
  }
  DaemonConfig config;
  config.source = source;
  TableReader r(root, "", source);
  if (const toml::table* t = r.subtable("server")) read_server(TableReader(*t, "server", source), config.server);
  if (const toml::table* t = r.subtable("capture")) read_capture(TableReader(*t, "capture", source), config.capture);
  if (const toml::table* t = r.subtable("log")) read_log(TableReader(*t, "log", source), config.log);
  if (const toml::table* t = r.subtable("pipeline"))
    read_pipeline(TableReader(*t, "pipeline", source), config.pipeline);
  if (const toml::table* t = r.subtable("mqtt")) read_mqtt(TableReader(*t, "mqtt", source), config.mqtt);
  if (const toml::table* t = r.subtable("http")) read_http(TableReader(*t, "http", source), config.http);
  if (const toml::node* n = r.take("device")) {
    const auto* arr = n->as_array();
    if (arr == nullptr || !arr->is_array_of_tables())
      r.fail(n, "device", "must be written as [[device]] tables, one per device");
    std::set<std::string> names;
    std::set<std::string> ports;
    for (std::size_t i = 0; i < arr->size(); ++i) {
      const toml::table& t = *arr->get(i)->as_table();
      const std::string prefix = "device[" + std::to_string(i) + "]";
      drivers::DeviceConfig d = read_device(TableReader(t, prefix, source));
      if (!d.name.empty() && !names.insert(d.name).second)
        throw ConfigError(position(source, *t.get("name")) + ": " + prefix + ".name: \"" + d.name +
                          "\" is used by another device");
      // Two devices cannot share one serial line; "auto" and emulators may repeat.
      const drivers::PortSpec port = *drivers::parse_port(d.port);  // read_device checked it
      const bool shared = port.kind == drivers::PortSpec::Kind::kPath || port.kind == drivers::PortSpec::Kind::kUsb;
      if (shared && !ports.insert(port_identity(port, d.port)).second)
        throw ConfigError(position(source, *t.get("port")) + ": " + prefix + ".port: \"" + d.port +
                          "\" is used by another device");
      config.devices.push_back(std::move(d));
    }
  }
  r.finish();
  return config;
}

DaemonConfig load_config_file(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw ConfigFileError(path.string() + ": is a directory, not a configuration file");
  // A FIFO or a device would block the start-up or never end; a real configuration is a few kB.
  const auto status = std::filesystem::status(path, ec);
  if (!ec && std::filesystem::exists(status) && !std::filesystem::is_regular_file(status))
    throw ConfigFileError(path.string() + ": not a regular file");
  if (const auto size = std::filesystem::file_size(path, ec); !ec && size > kMaxConfigBytes)
    throw ConfigFileError(path.string() + ": " + std::to_string(size) + " bytes: larger than the " +
                          std::to_string(kMaxConfigBytes >> 20) + " MiB a configuration file may have");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigFileError(path.string() + ": cannot read configuration: " + std::strerror(errno));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw ConfigFileError(path.string() + ": read error");
  return parse_config(text.str(), path.string());
}

DaemonConfig load_config(const std::optional<std::filesystem::path>& explicit_path) {
  if (explicit_path) return load_config_file(*explicit_path);
  std::error_code ec;
  if (std::filesystem::exists(kDefaultConfigPath, ec)) return load_config_file(kDefaultConfigPath);
  return DaemonConfig{};
}

PathEnvironment PathEnvironment::current() {
  auto env = [](const char* name) {
    const char* v = std::getenv(name);
    return v != nullptr ? std::string(v) : std::string();
  };
  PathEnvironment e;
  e.state_directory = env("STATE_DIRECTORY");
  if (const auto colon = e.state_directory.find(':'); colon != std::string::npos) e.state_directory.resize(colon);
  e.xdg_state_home = env("XDG_STATE_HOME");
  e.home = env("HOME");
  return e;
}

std::string capture_directory(const CaptureConfig& capture, const PathEnvironment& env) {
  if (!capture.directory.empty()) return capture.directory;
  if (!env.state_directory.empty()) return env.state_directory + "/captures";
  if (!env.xdg_state_home.empty()) return env.xdg_state_home + "/gaitd/captures";
  if (!env.home.empty()) return env.home + "/.local/state/gaitd/captures";
  return "/var/lib/gaitd/captures";
}

}  // namespace gaitd::daemon
