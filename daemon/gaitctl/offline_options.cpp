#include "daemon/gaitctl/offline_options.hpp"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <toml++/toml.h>
#include <tuple>
#include <unistd.h>

#include "daemon/config/config.hpp"
#include "daemon/gaitctl/command.hpp"
#include "drivers/registry.hpp"

namespace gaitd::gaitctl {

int offline_exit_code(const Error& error) {
  return error.code == Errc::kUnsupported || error.code == Errc::kInvalidArgument ? kExitUsage : kExitInput;
}

void add_raw_stream_options(CLI::App& sub, RawStreamOptions& o) {
  // Every family's decode options (drivers/registry.hpp DecodeOption): a family that needs another
  // hint declares it in its factory, and the flag appears here.
  for (const drivers::DecodeFlag& f : drivers::decode_flags()) {
    std::string families;
    for (const std::string& name : f.families) families += (families.empty() ? "" : ", ") + name;
    const std::string flag(f.option->flag);
    sub.add_option_function<std::string>(
        "--" + flag, [&o, flag](const std::string& value) { o.hints[flag] = value; },
        families + ": " + std::string(f.option->help));
  }
}

Expected<drivers::SessionOptions> session_options(const RawStreamOptions& o, std::string_view driver) {
  if (auto checked = drivers::check_hints(driver, o.hints); !checked) return checked.error();
  drivers::SessionOptions s;
  s.hints = o.hints;
  return s;
}

std::optional<core::PipelineConfig> capture_pipeline(const std::string& metadata_json, const std::string& input) {
  const auto meta = nlohmann::json::parse(metadata_json, nullptr, false);
  if (!meta.is_object() || !meta.contains("config") || !meta["config"].is_object() ||
      !meta["config"].contains("pipeline_toml") || !meta["config"]["pipeline_toml"].is_string())
    return std::nullopt;
  return daemon::parse_config(meta["config"]["pipeline_toml"].get<std::string>(), input + " (metadata)").pipeline;
}

void Progress::operator()(std::uint64_t position, std::uint64_t size) const {
  if (!enabled || size == 0) return;
  const int percent = static_cast<int>(100.0 * static_cast<double>(position) / static_cast<double>(size));
  const int bars = percent / 4;
  std::fprintf(stderr, "\r[%-25.*s] %3d %%", bars, "#########################", percent);
  if (position >= size) std::fputc('\n', stderr);
  std::fflush(stderr);
}

Progress Progress::for_input(std::uint64_t size, bool no_progress) {
  return Progress{!no_progress && ::isatty(STDERR_FILENO) && size > (16u << 20)};
}

void add_csv_options(CLI::App& sub, CsvCliOptions& o) {
  sub.add_option("--csv-config", o.config, "csv: the sidecar TOML (default: FILE.csv.toml or FILE.toml if present)");
  sub.add_option("--csv-name", o.name, "csv: device name of the stream (default: the file name)");
  sub.add_option("--csv-time", o.time, "csv: column of the sample times (default: recognised, else none)");
  sub.add_option("--csv-time-unit", o.time_unit, "csv: s | ms | us | ns (default: recognised, else s)");
  sub.add_option("--csv-rate", o.rate, "csv: sampling rate, Hz (default: from the header or the times)");
  sub.add_option("--csv-acc", o.acc, "csv: accelerometer columns X,Y,Z");
  sub.add_option("--csv-acc-unit", o.acc_unit, "csv: m/s^2 | g | mg (default: recognised, else m/s^2)");
  sub.add_option("--csv-gyro", o.gyro, "csv: gyroscope columns X,Y,Z");
  sub.add_option("--csv-gyro-unit", o.gyro_unit, "csv: rad/s | deg/s (default: recognised, else rad/s)");
  sub.add_option("--csv-mag", o.mag, "csv: magnetometer columns X,Y,Z");
  sub.add_option("--csv-mag-unit", o.mag_unit, "csv: gauss | a.u.");
  sub.add_option("--csv-range", o.range_g, "csv: accelerometer full scale, ± g (for the saturation check)");
  sub.add_option("--csv-resolution", o.resolution, "csv: accelerometer resolution, m/s² per count (datasheet)");
  sub.add_option("--csv-noise-density", o.noise_density, "csv: accelerometer noise density, (m/s²)/√Hz (datasheet)");
  sub.add_option("--csv-bandwidth", o.bandwidth, "csv: accelerometer bandwidth, Hz (datasheet)");
  sub.add_option("--csv-delimiter", o.delimiter, "csv: field separator (default: a sep= line, else from the header)");
}

namespace {

Expected<std::array<std::string, 3>> three_columns(const std::string& text, const std::string& what) {
  std::array<std::string, 3> out;
  std::stringstream in(text);
  std::size_t n = 0;
  for (std::string name; std::getline(in, name, ',');) {
    if (n == 3) return make_error(Errc::kInvalidArgument, what + ": more than three columns: " + text);
    out[n++] = name;
  }
  if (n != 3) return make_error(Errc::kInvalidArgument, what + ": needs three columns X,Y,Z: " + text);
  return out;
}

// Applies the textual settings (from the sidecar, then the flags) to `out`; `what(key)` names them.
template <class Name>
Expected<void> apply_csv(const CsvCliOptions& in, offline::CsvOptions& out, Name what) {
  if (!in.name.empty()) out.name = in.name;
  if (!in.time.empty()) out.time_column = in.time;
  if (!in.time_unit.empty()) {
    out.time_per_s = offline::time_unit_per_s(in.time_unit);
    if (!out.time_per_s)
      return make_error(Errc::kInvalidArgument,
                        what("time_unit") + ": unknown unit '" + in.time_unit + "' (s, ms, us, ns)");
  }
  if (in.rate < 0.0) return make_error(Errc::kInvalidArgument, what("rate") + ": must be positive");
  if (in.rate > 0.0) out.rate_hz = in.rate;
  for (auto [text, target, key] : {std::tuple{&in.acc, &out.acc, "acc"}, std::tuple{&in.gyro, &out.gyro, "gyro"},
                                   std::tuple{&in.mag, &out.mag, "mag"}}) {
    if (text->empty()) continue;
    auto columns = three_columns(*text, what(key));
    if (!columns) return columns.error();
    *target = *columns;
  }
  if (!in.acc_unit.empty()) {
    out.acc_scale = offline::acc_unit_scale(in.acc_unit);
    if (!out.acc_scale)
      return make_error(Errc::kInvalidArgument,
                        what("acc_unit") + ": unknown unit '" + in.acc_unit + "' (m/s^2, g, mg)");
  }
  if (!in.gyro_unit.empty()) {
    out.gyro_scale = offline::gyro_unit_scale(in.gyro_unit);
    if (!out.gyro_scale)
      return make_error(Errc::kInvalidArgument,
                        what("gyro_unit") + ": unknown unit '" + in.gyro_unit + "' (rad/s, deg/s)");
  }
  if (!in.mag_unit.empty()) {
    if (in.mag_unit != "gauss" && in.mag_unit != "a.u.")
      return make_error(Errc::kInvalidArgument,
                        what("mag_unit") + ": unknown unit '" + in.mag_unit + "' (gauss, a.u.)");
    out.mag_unit = in.mag_unit;
  }
  if (in.range_g < 0.0) return make_error(Errc::kInvalidArgument, what("range") + ": must be positive");
  if (in.range_g > 0.0) out.range = in.range_g * 9.80665;
  for (auto [value, target, key] : {std::tuple{in.resolution, &out.resolution, "resolution"},
                                    std::tuple{in.noise_density, &out.noise_density, "noise_density"},
                                    std::tuple{in.bandwidth, &out.bandwidth_hz, "bandwidth"}}) {
    if (value < 0.0) return make_error(Errc::kInvalidArgument, what(key) + ": must be positive");
    if (value > 0.0) *target = value;
  }
  if (!in.delimiter.empty()) {
    const std::string d = in.delimiter == "\\t" || in.delimiter == "tab" ? "\t" : in.delimiter;
    if (d.size() != 1)
      return make_error(Errc::kInvalidArgument, what("delimiter") + ": one character: " + in.delimiter);
    out.delimiter = d[0];
  }
  return {};
}

// The sidecar's [csv] table as the same textual settings (arrays of three names for the columns).
Expected<CsvCliOptions> read_sidecar(const std::string& path) {
  toml::table root;
  try {
    root = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    const auto& where = e.source().begin;
    return make_error(Errc::kCorrupt, path + ":" + std::to_string(where.line) + ":" + std::to_string(where.column) +
                                          ": " + std::string(e.description()));
  }
  CsvCliOptions o;
  const toml::table* csv = root["csv"].as_table();
  if (csv == nullptr) return make_error(Errc::kInvalidArgument, path + ": no [csv] table");
  for (const auto& [key, node] : *csv) {
    const std::string k(key.str());
    auto text = [&](std::string& target) -> Expected<void> {
      if (!node.is_string()) return make_error(Errc::kInvalidArgument, path + ": csv." + k + ": must be a string");
      target = *node.value<std::string>();
      return {};
    };
    auto number = [&](double& target) -> Expected<void> {
      if (!node.is_number()) return make_error(Errc::kInvalidArgument, path + ": csv." + k + ": must be a number");
      target = *node.value<double>();
      return {};
    };
    auto columns = [&](std::string& target) -> Expected<void> {
      const toml::array* a = node.as_array();
      if (a == nullptr || a->size() != 3 || !a->is_homogeneous(toml::node_type::string))
        return make_error(Errc::kInvalidArgument, path + ": csv." + k + ": must be three column names");
      target =
          *(*a)[0].value<std::string>() + "," + *(*a)[1].value<std::string>() + "," + *(*a)[2].value<std::string>();
      return {};
    };
    Expected<void> r;
    if (k == "name")
      r = text(o.name);
    else if (k == "time")
      r = text(o.time);
    else if (k == "time_unit")
      r = text(o.time_unit);
    else if (k == "rate")
      r = number(o.rate);
    else if (k == "acc")
      r = columns(o.acc);
    else if (k == "acc_unit")
      r = text(o.acc_unit);
    else if (k == "gyro")
      r = columns(o.gyro);
    else if (k == "gyro_unit")
      r = text(o.gyro_unit);
    else if (k == "mag")
      r = columns(o.mag);
    else if (k == "mag_unit")
      r = text(o.mag_unit);
    else if (k == "range")
      r = number(o.range_g);
    else if (k == "resolution")
      r = number(o.resolution);
    else if (k == "noise_density")
      r = number(o.noise_density);
    else if (k == "bandwidth")
      r = number(o.bandwidth);
    else if (k == "delimiter")
      r = text(o.delimiter);
    else
      return make_error(
          Errc::kInvalidArgument,
          path + ": csv." + k +
              ": unknown key (name, time, time_unit, rate, acc, "
              "acc_unit, gyro, gyro_unit, mag, mag_unit, range, resolution, noise_density, bandwidth, delimiter)");
    if (!r) return r.error();
  }
  return o;
}

}  // namespace

Expected<offline::CsvOptions> csv_options(const CsvCliOptions& flags, const std::string& input) {
  offline::CsvOptions out;
  std::string sidecar = flags.config;
  if (sidecar.empty()) {
    std::error_code ec;
    for (std::filesystem::path p :
         {std::filesystem::path(input + ".toml"), std::filesystem::path(input).replace_extension(".toml")})
      if (p != std::filesystem::path(input) && std::filesystem::is_regular_file(p, ec)) {
        sidecar = p.string();
        break;
      }
  } else if (!std::filesystem::exists(sidecar)) {
    return make_error(Errc::kNotFound, "--csv-config: " + sidecar + ": no such file");
  }
  if (!sidecar.empty()) {
    auto read = read_sidecar(sidecar);
    if (!read) return read.error();
    if (auto applied = apply_csv(*read, out, [&](const char* key) { return sidecar + ": csv." + key; }); !applied)
      return applied.error();
  }
  if (auto applied = apply_csv(flags, out,
                               [](const char* key) {
                                 std::string flag = std::string("--csv-") + key;
                                 std::replace(flag.begin(), flag.end(), '_', '-');
                                 return flag;
                               });
      !applied)
    return applied.error();
  return out;
}

}  // namespace gaitd::gaitctl
