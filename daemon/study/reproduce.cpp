#include "daemon/study/reproduce.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <map>
#include <memory>
#include <sstream>

#include "core/pipeline/stream_pipeline.hpp"
#include "core/sim/paper_fit.hpp"
#include "core/sim/scenario.hpp"
#include "daemon/offline/report.hpp"
#include "daemon/study/reproduction_report.hpp"
#include "drivers/registry.hpp"
#include "drivers/transport/emulated_transport.hpp"

namespace gaitd::study {

namespace paper_data {
extern const std::string_view kTable2;
extern const std::string_view kTable5;
extern const std::string_view kTableA1;
extern const std::string_view kTablesA2A7;
}  // namespace paper_data

namespace {

using core::Method;

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::string cell;
  std::stringstream ss(line);
  while (std::getline(ss, cell, sep)) out.push_back(cell);
  return out;
}

// Rows of one embedded CSV: comments (#) and the header skipped.
Expected<std::vector<std::vector<double>>> numeric_rows(std::string_view text, std::string_view name,
                                                        std::size_t columns, std::vector<std::string>* labels,
                                                        std::size_t label_columns) {
  std::vector<std::vector<double>> rows;
  std::stringstream ss{std::string(text)};
  std::string line;
  bool header = true;
  int number = 0;
  while (std::getline(ss, line)) {
    ++number;
    if (line.empty() || line[0] == '#') continue;
    if (header) {
      header = false;
      continue;
    }
    auto cells = split(line, ',');
    if (cells.size() != columns)
      return make_error(Errc::kCorrupt, std::string(name) + " line " + std::to_string(number) + ": expected " +
                                            std::to_string(columns) + " columns");
    std::vector<double> values;
    for (std::size_t i = 0; i < cells.size(); ++i) {
      if (i < label_columns) {
        if (labels) labels->push_back(cells[i]);
        continue;
      }
      try {
        values.push_back(std::stod(cells[i]));
      } catch (const std::exception&) {
        return make_error(Errc::kCorrupt, std::string(name) + " line " + std::to_string(number) + ": '" + cells[i] +
                                              "' is not a number");
      }
    }
    rows.push_back(std::move(values));
  }
  return rows;
}

// Paper sensor names → ours (Table A1 calls LS "LN"; the CSV already says LS).
std::string sensor_id(const std::string& paper) {
  return lower(paper == "LN" ? std::string("LS") : paper);
}

// Which Table A2–A7 row an experiment is: short/large × effective time (Exp 8 is tabulated at 0.5 s).
int experiment_of(const std::string& range, double time_s) {
  const int base = range == "short" ? 0 : 4;
  if (std::abs(time_s - 4.1) < 1e-6) return base + 1;
  if (std::abs(time_s - 1.7) < 1e-6) return base + 2;
  if (std::abs(time_s - 0.9) < 1e-6) return base + 3;
  if (std::abs(time_s - 0.5) < 1e-6) return base + 4;
  return 0;
}

// ---------------------------------------------------------------------------------------------
// One emulated device through the full stack.

struct SensorSpec {
  std::string id;      // "xs", "ls", "wr"
  std::string driver;  // registry name
  std::string model;   // emulator model
  std::string stream;  // stream name suffix
  double rate_hz = 0.0;
};

// XS = legacy MTi (the paper's MTi-G generation) at 120 Hz; LS and WR = the two accelerometers of
// one Shimmer3 at 512 Hz (the paper recorded them simultaneously, §3).
const std::array<SensorSpec, 3> kSensors = {{
    {"xs", "xsens-mti", "mti-legacy", "/acc", 120.0},
    {"ls", "shimmer3", "", "/accel_ln", 512.0},
    {"wr", "shimmer3", "", "/accel_wr", 512.0},
}};

const SensorSpec* find_sensor(std::string_view id) {
  for (const auto& s : kSensors)
    if (s.id == id) return &s;
  return nullptr;
}

// What one pipeline produced.
struct Collected {
  std::vector<core::SegmentResult> results;
  std::vector<std::vector<double>> acc;  // axis acceleration per result (motion runs only)
  std::vector<core::EstimatorParams> params;
  std::vector<core::CalibrationResult> calibrations;
};

class CollectSink final : public core::EventSink {
 public:
  explicit CollectSink(Collected& out) : out_(out) {}
  void emit(const core::PipelineEvent& event) override {
    if (const auto* r = std::get_if<core::SegmentResult>(&event)) out_.results.push_back(*r);
    if (const auto* c = std::get_if<core::CalibrationResult>(&event)) out_.calibrations.push_back(*c);
  }

 private:
  Collected& out_;
};

struct Tap {
  std::string sensor;
  std::size_t config = 0;  // index into the run's pipeline configurations
  std::unique_ptr<core::StreamPipeline> pipeline;
  std::unique_ptr<CollectSink> sink;
  Collected* out = nullptr;
};

// Session sink: creates the pipelines of the streams we measure and feeds them every sample.
class RunSink final : public drivers::SessionSink {
 public:
  RunSink(std::vector<std::string> sensors, const std::vector<core::PipelineConfig>& configs, bool keep_acc,
          double until, std::atomic<bool>& stop, std::map<std::string, std::vector<Collected>>& out)
      : sensors_(std::move(sensors)), configs_(configs), keep_acc_(keep_acc), until_(until), stop_(stop), out_(out) {}

  void on_stream(std::size_t index, const core::StreamInfo& info) override {
    for (const auto& id : sensors_) {
      const SensorSpec* spec = find_sensor(id);
      const std::string& name = info.name;
      if (name.size() < spec->stream.size() ||
          name.compare(name.size() - spec->stream.size(), spec->stream.size(), spec->stream) != 0)
        continue;
      auto& slots = out_[id];
      slots.resize(configs_.size());
      auto& taps = taps_[index];
      taps.clear();
      for (std::size_t c = 0; c < configs_.size(); ++c) {
        auto pipeline = core::StreamPipeline::create(static_cast<core::StreamId>(index), info, configs_[c]);
        if (!pipeline) {
          error_ = pipeline.error();
          stop_.store(true);
          return;
        }
        Tap tap;
        tap.sensor = id;
        tap.config = c;
        tap.out = &slots[c];
        tap.sink = std::make_unique<CollectSink>(slots[c]);
        tap.pipeline = std::move(*pipeline);
        if (keep_acc_) {
          Collected* out = tap.out;
          const int axis = static_cast<int>(configs_[c].axis);
          tap.pipeline->set_segment_observer([out, axis](const core::SegmentResult&, std::span<const core::Vec3> acc,
                                                         const core::EstimatorParams& params) {
            std::vector<double> z(acc.size());
            for (std::size_t k = 0; k < acc.size(); ++k) z[k] = acc[k][axis];
            out->acc.push_back(std::move(z));
            out->params.push_back(params);
          });
        }
        taps.push_back(std::move(tap));
      }
    }
  }
  void on_sample(const core::RawSample& sample) override {
    if (sample.t >= until_) stop_.store(true);
    auto it = taps_.find(sample.stream);
    if (it == taps_.end()) return;
    for (auto& tap : it->second) tap.pipeline->process_sample(sample, *tap.sink);
  }
  const Error& error() const { return error_; }

 private:
  std::vector<std::string> sensors_;
  const std::vector<core::PipelineConfig>& configs_;
  bool keep_acc_;
  double until_;
  std::atomic<bool>& stop_;
  std::map<std::string, std::vector<Collected>>& out_;
  std::map<std::size_t, std::vector<Tap>> taps_;
  Error error_;
};

// Runs one device of `family` (all `sensors` must share its driver) for `duration_s` of device time.
Expected<void> run_device(const SensorSpec& family, const std::vector<std::string>& sensors,
                          const std::string& scenario, std::uint64_t seed, const std::string& profile,
                          const std::vector<core::PipelineConfig>& configs, bool keep_acc, double duration_s,
                          std::map<std::string, std::vector<Collected>>& out) {
  const drivers::DriverFactory* factory = drivers::find_driver(family.driver);
  if (factory == nullptr) return make_error(Errc::kUnsupported, "driver '" + family.driver + "' is not built in");
  drivers::EmulatorConfig emulator;
  emulator.model = family.model;
  emulator.scenario = scenario;
  emulator.seed = seed;
  emulator.repeat = true;
  emulator.profile = profile;
  emulator.rate_hz = family.rate_hz;
  auto made = factory->make_emulator(emulator);
  if (!made)
    return make_error(Errc::kUnsupported, family.driver + ": no emulator for model '" + family.model +
                                              "' with profile '" + profile + "': " + made.error().message);
  auto device = std::move(*made);
  drivers::DeviceConfig config;
  config.driver = family.driver;
  config.port = "emulate:" + scenario;
  config.rate_hz = family.rate_hz;
  if (family.driver == "shimmer3") config.wr_range_g = 8.0;  // Table 3: WR at ±8 g

  core::ManualClock clock(0);
  drivers::EmulatedTransport link(std::move(device), clock, "emulate:" + scenario);
  std::atomic<bool> stop{false};
  RunSink sink(sensors, configs, keep_acc, duration_s, stop, out);
  auto driver = factory->make_driver(config, sink, clock);
  if (auto started = driver->start(link); !started)
    return make_error(started.error().code, family.driver + " handshake: " + started.error().message);
  auto streamed = driver->stream(link, stop);
  if (!sink.error().message.empty()) return sink.error();
  if (!streamed && !stop.load())
    return make_error(streamed.error().code, family.driver + " stream: " + streamed.error().message);
  driver->halt(link);
  for (const auto& id : sensors)
    if (out.find(id) == out.end())
      return make_error(Errc::kProtocol,
                        family.driver + ": the device published no '" + find_sensor(id)->stream + "' stream");
  return {};
}

std::uint64_t mix_seed(std::uint64_t seed, std::uint64_t a, std::uint64_t b) {
  // splitmix64 of the combination: independent streams per experiment and device.
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ull * (a * 131 + b + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// Groups requested sensors by device family (LS and WR share one Shimmer3).
std::vector<std::pair<const SensorSpec*, std::vector<std::string>>> devices_for(const std::vector<std::string>& ids) {
  std::vector<std::pair<const SensorSpec*, std::vector<std::string>>> out;
  for (const auto& id : ids) {
    const SensorSpec* s = find_sensor(id);
    auto it = std::find_if(out.begin(), out.end(), [&](const auto& d) { return d.first->driver == s->driver; });
    if (it == out.end())
      out.push_back({s, {id}});
    else
      it->second.push_back(id);
  }
  return out;
}

Expected<core::sim::SensorProfile> profile_for(const std::string& sensor, const std::string& profile) {
  if (profile == "paper-fit") return core::sim::paper_fit_profile(sensor);
  return core::sim::sensor_profile(sensor + ":noise");
}

// ---------------------------------------------------------------------------------------------
// Static experiment (§4.1).

Expected<void> run_static(const ReproduceOptions& options, Reproduction& result, const Progress& progress) {
  std::vector<core::PipelineConfig> configs;
  for (double w : options.windows_s) {
    core::PipelineConfig c;
    c.segmentation.mode = core::SegmentationMode::kFixed;
    c.segmentation.window_s = w;
    c.segmentation.max_segment_s = std::max(c.segmentation.max_segment_s, w + 1.0);
    // Rest has no "calibration segment with known equal initial and final velocities" for the OFI
    // search (it would settle on the gentlest filter, OFI ≈ CMS); the static experiment uses the
    // search's cap for the window, 0.1/τ (METHODS.md OFI step 2), documented in VALIDATION.md.
    c.ofi.fc = c.ofi.cap_factor / w;
    configs.push_back(c);
  }
  // The rest is split into independent recordings, each with its own power-up and orientation
  // calibration: the calibration's residual bias is frozen for a whole recording, so one recording's
  // CMS at long windows is a single draw of it, while the profile fit and the model are expectations.
  const std::size_t recordings = std::max<std::size_t>(1, options.static_recordings);
  core::sim::StaticLayout layout;
  layout.duration_s = options.static_duration_s / static_cast<double>(recordings);
  for (const auto& [family, sensors] : devices_for(options.sensors)) {
    if (progress)
      progress("static: " + family->driver + " (" + std::to_string(recordings) + " × " +
               std::to_string(layout.duration_s) + " s)");
    std::map<std::string, std::vector<Collected>> out;
    const std::string emu_profile = options.profile == "datasheet" ? "noise" : options.profile;
    for (std::size_t k = 0; k < recordings; ++k) {
      std::map<std::string, std::vector<Collected>> one;
      // Recording 0 keeps the seed a single recording always had.
      const std::uint64_t seed = mix_seed(options.seed, k == 0 ? 0 : 1000 + k, family == &kSensors[0] ? 0 : 1);
      if (auto ok = run_device(*family, sensors, "static", seed, emu_profile, configs, false, layout.duration_s, one);
          !ok)
        return ok;
      for (auto& [id, per_config] : one) {
        auto& into = out[id];
        into.resize(per_config.size());
        for (std::size_t w = 0; w < per_config.size(); ++w) {
          auto& from = per_config[w];
          into[w].results.insert(into[w].results.end(), from.results.begin(), from.results.end());
          into[w].calibrations.insert(into[w].calibrations.end(), from.calibrations.begin(), from.calibrations.end());
        }
      }
    }
    for (const auto& id : sensors) {
      auto profile = profile_for(id, options.profile);
      if (!profile) return profile.error();
      // Did the emulator run the requested profile? Compare the calibration's measured vertical rest
      // noise with the profile's white + quantisation level.
      const auto& cals = out[id][0].calibrations;
      for (const auto& c : cals) {
        if (c.kind != core::CalibrationKind::kOrientation || !c.ok) continue;
        const double q = profile->info.resolution;
        const double expected = std::sqrt(std::pow(profile->info.datasheet_sigma(), 2) + q * q / 12.0);
        const double measured = c.sigma.z();
        if (std::abs(measured / expected - 1.0) > 0.12) {
          std::ostringstream note;
          note << id << ": measured rest noise " << std::setprecision(3) << measured * 100 << " cm/s² but profile '"
               << options.profile << "' has " << expected * 100
               << " cm/s²: the emulator did not apply EmulatorConfig::profile";
          result.profile_mismatch.push_back(id);
          result.notes.push_back(note.str());
        }
        break;
      }
      for (std::size_t w = 0; w < options.windows_s.size(); ++w) {
        StaticCell cell;
        cell.sensor = id;
        cell.window_s = options.windows_s[w];
        std::array<std::vector<double>, 5> errors;
        for (const auto& r : out[id][w].results) {
          for (std::size_t m = 0; m < kPaperMethods.size(); ++m) {
            const auto& e = r.estimates[static_cast<std::size_t>(kPaperMethods[m])];
            if (e.present && e.finite) errors[m].push_back(e.distance);
          }
          ++cell.windows;
        }
        for (std::size_t m = 0; m < kPaperMethods.size(); ++m) {
          cell.methods[m] = ErrorStats::of(errors[m]);
          auto model = core::sim::static_error_model(*profile, kPaperMethods[m], cell.window_s, layout);
          cell.model[m] = model ? *model : kNan;
        }
        result.statics.push_back(cell);
      }
    }
  }
  return {};
}

double fit_cubic(const std::vector<std::pair<double, double>>& points, double* sse) {
  // Least squares of RMS² = a·t³: a = Σ y·t³ / Σ t⁶ with y = RMS² (mm²).
  double num = 0.0, den = 0.0;
  for (auto [t, rms] : points) {
    num += rms * rms * t * t * t;
    den += std::pow(t, 6);
  }
  const double a = den > 0.0 ? num / den : 0.0;
  if (sse) {
    *sse = 0.0;
    for (auto [t, rms] : points) *sse += std::pow(rms - std::sqrt(a * t * t * t), 2);
  }
  return a;
}

void compute_fits(const PaperTables& paper, Reproduction& result) {
  constexpr std::array<double, 4> kCentral = {0.2, 0.4, 0.8, 1.6};
  for (const auto& sensor : result.options.sensors) {
    for (std::size_t m = 0; m < kPaperMethods.size(); ++m) {
      std::vector<std::pair<double, double>> ours, theirs;
      for (double t : kCentral) {
        for (const auto& c : result.statics)
          if (c.sensor == sensor && std::abs(c.window_s - t) < 1e-9 && c.methods[m].n > 0)
            ours.push_back({t, c.methods[m].rms * 1e3});
        if (const auto* p = paper.find_static(sensor, t)) theirs.push_back({t, p->rms_m[m] * 1e3});
      }
      if (ours.size() < 2) continue;
      CubicFit fit;
      fit.sensor = sensor;
      fit.method = kPaperMethods[m];
      fit.a_mm2_s3 = fit_cubic(ours, &fit.sse_mm2);
      fit.paper_a_mm2_s3 = fit_cubic(theirs, nullptr);
      result.fits.push_back(fit);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Motion experiments (§4.2).

double wrap(double x, double period) {
  double r = std::fmod(x, period);
  if (r < -period / 2) r += period;
  if (r > period / 2) r -= period;
  return r;
}

struct Match {
  std::size_t segment = 0;
  std::size_t stroke = 0;  // index in scenario.strokes()
  long cycle = 0;
};

// Stream time and scenario time differ by the emulator's start-up; find the offset δ that lines the
// segment onsets up with the ground-truth onsets (each repeats with the scenario period), then match
// each segment to one stroke instance (k, cycle).
std::vector<Match> match_segments(const std::vector<core::SegmentResult>& results, const core::sim::Scenario& scenario,
                                  double margin, std::size_t* spurious, double* delta_out) {
  const auto& strokes = scenario.strokes();
  const double period = scenario.period();
  constexpr double kTolerance = 0.15;  // s, onset agreement (segmentation is within ±0.05 s)
  double best_delta = 0.0;
  std::size_t best_count = 0;
  for (const auto& r0 : results) {
    for (const auto& s0 : strokes) {
      const double delta = wrap(r0.t_start + margin - s0.t_start, period);
      std::size_t count = 0;
      for (const auto& r : results)
        for (const auto& s : strokes)
          if (std::abs(wrap(r.t_start + margin - s.t_start - delta, period)) < kTolerance) {
            ++count;
            break;
          }
      if (count > best_count) {
        best_count = count;
        best_delta = delta;
      }
    }
  }
  *delta_out = best_delta;
  std::vector<Match> matches;
  std::map<std::pair<std::size_t, long>, bool> used;
  *spurious = 0;
  for (std::size_t i = 0; i < results.size(); ++i) {
    const double onset = results[i].t_start + margin - best_delta;
    bool found = false;
    for (std::size_t k = 0; k < strokes.size() && !found; ++k) {
      const double residual = wrap(onset - strokes[k].t_start, period);
      if (std::abs(residual) >= kTolerance) continue;
      const long cycle = std::lround((onset - strokes[k].t_start - residual) / period);
      if (used[{k, cycle}]) break;
      used[{k, cycle}] = true;
      matches.push_back({i, k, cycle});
      found = true;
    }
    if (!found) ++*spurious;
  }
  return matches;
}

Expected<void> run_motion(const ReproduceOptions& options, Reproduction& result, const Progress& progress) {
  core::PipelineConfig config;  // defaults: motion segmentation, 0.05 s margins, OFI search
  const std::vector<core::PipelineConfig> configs = {config};
  core::EstimatorWorkspace workspace;
  for (int experiment : options.experiments) {
    auto scenario = core::sim::Scenario::parse("paper:exp" + std::to_string(experiment));
    if (!scenario) return scenario.error();
    scenario->repeat();
    const auto strokes_per_period = scenario->strokes().size();
    const long periods =
        (options.repetitions + static_cast<long>(strokes_per_period) - 1) / static_cast<long>(strokes_per_period);
    // Calibration needs the lead rest; one extra period covers the emulator's start-up offset.
    const double duration = static_cast<double>(periods + 1) * scenario->period() + 1.0;
    for (const auto& [family, sensors] : devices_for(options.sensors)) {
      if (progress) progress("motion: experiment " + std::to_string(experiment) + ", " + family->driver);
      std::map<std::string, std::vector<Collected>> out;
      const std::string emu_profile = options.profile == "datasheet" ? "noise" : options.profile;
      if (auto ok =
              run_device(*family, sensors, "paper:exp" + std::to_string(experiment),
                         mix_seed(options.seed, static_cast<std::uint64_t>(experiment), family == &kSensors[0] ? 0 : 1),
                         emu_profile, configs, true, duration, out);
          !ok)
        return ok;
      for (const auto& id : sensors) {
        const Collected& got = out[id][0];
        MotionCell cell;
        cell.sensor = id;
        cell.experiment = experiment;
        for (const auto& c : got.calibrations)
          if (c.kind == core::CalibrationKind::kOfi) cell.ofi_fc = c.ofi_fc;
        double delta = 0.0;
        auto matches = match_segments(got.results, *scenario, config.segmentation.margin_s, &cell.spurious, &delta);
        // The first `repetitions` stroke instances in time order.
        std::sort(matches.begin(), matches.end(), [](const Match& a, const Match& b) { return a.segment < b.segment; });
        if (matches.size() > static_cast<std::size_t>(options.repetitions))
          matches.resize(static_cast<std::size_t>(options.repetitions));
        cell.strokes = static_cast<std::size_t>(options.repetitions);
        cell.matched = matches.size();
        std::array<std::vector<double>, 5> errors;
        std::vector<std::vector<double>> aligned;
        double peak_sum = 0.0, dec_sum = 0.0, duration_sum = 0.0;
        std::size_t traces = 0;
        for (const auto& m : matches) {
          const auto& r = got.results[m.segment];
          const auto& stroke = scenario->strokes()[m.stroke];
          const double sign = stroke.distance >= 0.0 ? 1.0 : -1.0;
          cell.distance_m = std::abs(stroke.distance);
          cell.true_peak_acc = stroke.peak_acc;
          cell.true_peak_dec = stroke.peak_dec;
          for (std::size_t k = 0; k < kPaperMethods.size(); ++k) {
            const auto& e = r.estimates[static_cast<std::size_t>(kPaperMethods[k])];
            if (e.present && e.finite) errors[k].push_back(sign * e.distance - std::abs(stroke.distance));
          }
          if (r.quality & core::kQualitySaturated) ++cell.saturated;
          if (r.quality & core::kQualityBandwidth) ++cell.bandwidth;
          if (!r.valid) ++cell.invalid;
          peak_sum += sign > 0 ? r.peak_acc : -r.min_acc;
          dec_sum += sign > 0 ? r.min_acc : -r.peak_acc;
          duration_sum += r.duration;
          const auto& acc = got.acc[m.segment];
          std::vector<double> directed(acc.size());
          for (std::size_t k = 0; k < acc.size(); ++k) directed[k] = sign * acc[k];
          aligned.push_back(directed);
          if (traces < options.traces_per_cell) {
            ++traces;
            ProfileTrace trace;
            trace.sensor = id;
            trace.experiment = experiment;
            trace.fs = got.params[m.segment].fs;
            trace.distance_m = stroke.distance;
            trace.acc = acc;
            const std::size_t n = acc.size();
            std::vector<core::Vec3> acc3(n, core::Vec3::Zero()), profile(n);
            for (std::size_t k = 0; k < n; ++k) acc3[k].z() = acc[k];
            workspace.reserve(n);
            // Truth relative to the segment start: the scenario's closed-form position.
            double scenario_start = r.t_start - delta;
            while (scenario_start < 0.0) scenario_start += scenario->period();
            const double z0 = scenario->position(scenario_start).z();
            trace.truth.resize(n);
            for (std::size_t k = 0; k < n; ++k)
              trace.truth[k] = scenario->position(scenario_start + static_cast<double>(k) / trace.fs).z() - z0;
            for (std::size_t k = 0; k < kPaperMethods.size(); ++k) {
              core::EstimatorParams params = got.params[m.segment];
              const auto& e = r.estimates[static_cast<std::size_t>(kPaperMethods[k])];
              if (kPaperMethods[k] == Method::kOfi) {
                if (!e.present) continue;
                params.ofi_fc = e.ofi_fc;
              }
              if (auto ok = core::estimate(kPaperMethods[k], acc3, params, workspace, profile); ok) {
                trace.profiles[k].resize(n);
                for (std::size_t j = 0; j < n; ++j) trace.profiles[k][j] = profile[j].z();
              }
            }
            result.traces.push_back(std::move(trace));
          }
        }
        if (!matches.empty()) {
          const double count = static_cast<double>(matches.size());
          cell.peak_acc = peak_sum / count;
          cell.peak_dec = dec_sum / count;
          cell.duration_s = duration_sum / count;
        }
        for (std::size_t k = 0; k < kPaperMethods.size(); ++k) cell.methods[k] = ErrorStats::of(errors[k]);
        if (cell.matched < cell.strokes)
          result.notes.push_back(id + " experiment " + std::to_string(experiment) + ": " +
                                 std::to_string(cell.strokes - cell.matched) + " of " + std::to_string(cell.strokes) +
                                 " strokes had no matching segment");
        if (cell.spurious > 0)
          result.notes.push_back(id + " experiment " + std::to_string(experiment) + ": " +
                                 std::to_string(cell.spurious) + " segments matched no stroke");
        // Figure 8 envelope: mean ± SD per sample since segment start, over the shortest length.
        if (!aligned.empty()) {
          AccelEnvelope env;
          env.sensor = id;
          env.experiment = experiment;
          env.fs = got.params[matches.front().segment].fs;
          env.segments = aligned.size();
          std::size_t n = aligned.front().size();
          for (const auto& a : aligned) n = std::min(n, a.size());
          env.mean.assign(n, 0.0);
          env.sd.assign(n, 0.0);
          for (std::size_t k = 0; k < n; ++k) {
            double s = 0.0, s2 = 0.0;
            for (const auto& a : aligned) {
              s += a[k];
              s2 += a[k] * a[k];
            }
            const double c = static_cast<double>(aligned.size());
            env.mean[k] = s / c;
            env.sd[k] = std::sqrt(std::max(0.0, s2 / c - env.mean[k] * env.mean[k]));
          }
          result.envelopes.push_back(std::move(env));
        }
        result.motion.push_back(cell);
      }
    }
  }
  return {};
}

std::string fmt(double v, int precision = 4) {
  if (!std::isfinite(v)) return "–";
  std::ostringstream os;
  os << std::setprecision(precision) << v;
  return os.str();
}

std::string ratio(double ours, double theirs) {
  if (!std::isfinite(ours) || !std::isfinite(theirs) || theirs == 0.0) return "–";
  return fmt(ours / theirs, 3);
}

Expected<void> write_file(const std::filesystem::path& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  if (!f) return make_error(Errc::kIo, path.string() + ": cannot open for writing");
  f << text;
  if (!f) return make_error(Errc::kIo, path.string() + ": write failed");
  return {};
}

}  // namespace

// ---------------------------------------------------------------------------------------------

ErrorStats ErrorStats::of(const std::vector<double>& errors) {
  ErrorStats s;
  s.n = errors.size();
  if (errors.empty()) return s;
  double sum = 0.0, sum2 = 0.0;
  for (double e : errors) {
    sum += e;
    sum2 += e * e;
  }
  const double n = static_cast<double>(errors.size());
  s.mean = sum / n;
  s.rms = std::sqrt(sum2 / n);
  s.sd = std::sqrt(std::max(0.0, sum2 / n - s.mean * s.mean));
  return s;
}

const PaperTables::Static* PaperTables::find_static(std::string_view sensor, double window_s) const {
  for (const auto& s : statics)
    if (s.sensor == sensor && std::abs(s.window_s - window_s) < 1e-9) return &s;
  return nullptr;
}
const PaperTables::Motion* PaperTables::find_motion(std::string_view sensor, int experiment) const {
  for (const auto& m : motion)
    if (m.sensor == sensor && m.experiment == experiment) return &m;
  return nullptr;
}
const PaperTables::Experiment* PaperTables::find_experiment(int id) const {
  for (const auto& e : experiments)
    if (e.id == id) return &e;
  return nullptr;
}
const PaperTables::Peaks* PaperTables::find_peaks(std::string_view sensor) const {
  for (const auto& p : peaks)
    if (p.sensor == sensor) return &p;
  return nullptr;
}

Expected<PaperTables> load_paper_tables() {
  PaperTables t;
  {
    auto rows = numeric_rows(paper_data::kTable2, "table2_experiments.csv", 6, nullptr, 0);
    if (!rows) return rows.error();
    for (const auto& r : *rows)
      t.experiments.push_back({static_cast<int>(r[0]), r[1] / 100.0, r[2] / 100.0, r[3], r[4]});
  }
  {
    // Column 1 is the sensor name between two numeric columns: parsed here.
    std::stringstream ss{std::string(paper_data::kTableA1)};
    std::string line;
    bool header = true;
    int number = 0;
    while (std::getline(ss, line)) {
      ++number;
      if (line.empty() || line[0] == '#') continue;
      if (header) {
        header = false;
        continue;
      }
      auto cells = split(line, ',');
      if (cells.size() != 7)
        return make_error(Errc::kCorrupt, "tableA1_static_rms_mm.csv line " + std::to_string(number) + ": 7 columns");
      PaperTables::Static s;
      try {
        s.window_s = std::stod(cells[0]);
        s.sensor = sensor_id(cells[1]);
        for (int m = 0; m < 5; ++m) s.rms_m[m] = std::stod(cells[2 + m]) * 1e-3;
      } catch (const std::exception&) {
        return make_error(Errc::kCorrupt,
                          "tableA1_static_rms_mm.csv line " + std::to_string(number) + ": not a number");
      }
      t.statics.push_back(s);
    }
  }
  {
    std::vector<std::string> labels;
    auto rows = numeric_rows(paper_data::kTablesA2A7, "tablesA2_A7_motion_rms_cm.csv", 8, &labels, 2);
    if (!rows) return rows.error();
    for (std::size_t i = 0; i < rows->size(); ++i) {
      const auto& r = (*rows)[i];
      PaperTables::Motion m;
      m.sensor = sensor_id(labels[2 * i]);
      m.time_s = r[0];
      m.experiment = experiment_of(labels[2 * i + 1], r[0]);
      for (int k = 0; k < 5; ++k) m.rms_m[k] = r[1 + k] / 100.0;
      t.motion.push_back(m);
    }
  }
  {
    std::vector<std::string> labels;
    auto rows = numeric_rows(paper_data::kTable5, "table5_peaks.csv", 10, &labels, 2);
    if (!rows) return rows.error();
    for (std::size_t i = 0; i < rows->size(); ++i) {
      const std::string sensor = sensor_id(labels[2 * i]);
      auto it = std::find_if(t.peaks.begin(), t.peaks.end(), [&](const auto& p) { return p.sensor == sensor; });
      if (it == t.peaks.end()) {
        t.peaks.push_back({sensor, {}, {}});
        it = t.peaks.end() - 1;
      }
      auto& target = labels[2 * i + 1] == "max" ? it->max : it->min;
      for (int e = 0; e < 8; ++e) target[e] = (*rows)[i][e];
    }
  }
  return t;
}

Expected<Reproduction> reproduce_paper(const ReproduceOptions& options, const Progress& progress) {
  if (options.profile != "paper-fit" && options.profile != "datasheet")
    return make_error(Errc::kInvalidArgument,
                      "--profile: expected paper-fit or datasheet (got '" + options.profile + "')");
  if (options.repetitions < 1) return make_error(Errc::kInvalidArgument, "--repetitions: must be at least 1");
  for (const auto& s : options.sensors)
    if (!find_sensor(s)) return make_error(Errc::kInvalidArgument, "--sensors: unknown sensor '" + s + "'");
  for (int e : options.experiments)
    if (e < 1 || e > 8)
      return make_error(Errc::kInvalidArgument, "--experiments: " + std::to_string(e) + " is not 1..8");
  const auto start = std::chrono::steady_clock::now();
  Reproduction result;
  result.options = options;
  if (options.run_static)
    if (auto ok = run_static(options, result, progress); !ok) return ok.error();
  if (options.run_motion)
    if (auto ok = run_motion(options, result, progress); !ok) return ok.error();
  auto paper = load_paper_tables();
  if (!paper) return paper.error();
  compute_fits(*paper, result);
  result.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

std::vector<SensorDescription> describe_sensors(const ReproduceOptions& options) {
  std::vector<SensorDescription> out;
  for (const auto& id : options.sensors) {
    const SensorSpec* spec = find_sensor(id);
    if (spec == nullptr) continue;
    SensorDescription d{spec->id, spec->driver, spec->model, spec->stream, spec->rate_hz, {}};
    if (auto profile = profile_for(id, options.profile)) d.sensor = profile->info;
    out.push_back(std::move(d));
  }
  return out;
}

const char* const kLargeRangeNote =
    "Why the 40 cm errors (Experiments 5–8) are far below the paper's: the simulated robot is perfectly "
    "repeatable and rigid, with no vibration, misalignment or scale error, and the simulated sensors have no "
    "motion-dependent errors; the paper's errors on long strokes are dominated by those, not by sensor noise, "
    "which is all the simulation has. On the 4 cm strokes (Experiments 1–4) noise dominates and the two agree "
    "far better (docs/VALIDATION.md, \"What does not match\").";

std::string markdown_tables(const Reproduction& r, const PaperTables& paper) {
  std::ostringstream md;
  md << "## Static errors (Table A1 analogue), RMS of the final displacement, mm\n\n"
     << "Profile `" << r.options.profile << "`, " << r.options.static_duration_s << " s of rest per device in "
     << r.options.static_recordings
     << " independently calibrated recordings, fixed windows. *ours / paper (ratio)*; *model* = the analytic noise "
        "model.\n\n"
     << "| sensor | τ (s) | windows |";
  for (Method m : kPaperMethods) md << ' ' << core::method_name(m) << " |";
  md << " CMS model | MSI model |\n|---|---|---|";
  for (std::size_t i = 0; i < kPaperMethods.size() + 2; ++i) md << "---|";
  md << '\n';
  for (const auto& c : r.statics) {
    const auto* p = paper.find_static(c.sensor, c.window_s);
    md << "| " << c.sensor << " | " << fmt(c.window_s) << " | " << c.windows << " |";
    for (std::size_t m = 0; m < kPaperMethods.size(); ++m) {
      md << ' ' << fmt(c.methods[m].rms * 1e3);
      if (p) md << " / " << fmt(p->rms_m[m] * 1e3) << " (" << ratio(c.methods[m].rms, p->rms_m[m]) << ")";
      md << " |";
    }
    md << ' ' << fmt(c.model[0] * 1e3) << " | " << fmt(c.model[2] * 1e3) << " |\n";
  }
  md << "\n### Cubic fit RMS² = a·t³ on τ = 0.2–1.6 s (mm²/s³)\n\n| sensor | method | a (ours) | a (paper) | ratio | "
        "SSE (mm²) |\n|---|---|---|---|---|---|\n";
  for (const auto& f : r.fits)
    md << "| " << f.sensor << " | " << core::method_name(f.method) << " | " << fmt(f.a_mm2_s3) << " | "
       << fmt(f.paper_a_mm2_s3) << " | " << ratio(f.a_mm2_s3, f.paper_a_mm2_s3) << " | " << fmt(f.sse_mm2, 3) << " |\n";

  md << "\n## Motion errors (Tables A2–A7 analogue), RMS, cm\n\n"
     << r.options.repetitions << " strokes per experiment and sensor; error e = sign(D)·D̂ − |D|. "
     << "Cells: RMS ours / paper (ratio). The mean ± SD of the same errors (RMS² = mean² + SD²) and the flag "
        "counts follow in the next table.\n\n"
     << "| sensor | exp | D (cm) | T (s) | n |";
  for (Method m : kPaperMethods) md << ' ' << core::method_name(m) << " |";
  md << "\n|---|---|---|---|---|";
  for (std::size_t i = 0; i < kPaperMethods.size(); ++i) md << "---|";
  md << '\n';
  for (const auto& c : r.motion) {
    const auto* p = paper.find_motion(c.sensor, c.experiment);
    const auto* e = paper.find_experiment(c.experiment);
    md << "| " << c.sensor << " | " << c.experiment << " | " << fmt(c.distance_m * 100) << " | "
       << fmt(e ? e->effective_s : c.duration_s) << " | " << c.matched << " |";
    // A method with no published estimate (OFI on saturated, invalid segments) has no error: its
    // cell says so instead of an RMS of 0 that would read as perfect.
    for (std::size_t m = 0; m < kPaperMethods.size(); ++m) {
      if (c.methods[m].n == 0)
        md << " none published (" << c.invalid << " invalid)";
      else
        md << ' ' << fmt(c.methods[m].rms * 100, 3);
      if (p)
        md << " / " << fmt(p->rms_m[m] * 100, 3)
           << (c.methods[m].n ? " (" + ratio(c.methods[m].rms, p->rms_m[m]) + ")" : std::string());
      md << " |";
    }
    md << '\n';
  }
  md << "\n### Motion errors, mean ± SD of ours, cm, and flagged segments\n\n| sensor | exp |";
  for (Method m : kPaperMethods) md << ' ' << core::method_name(m) << " |";
  md << " saturated | bandwidth | invalid |\n|---|---|";
  for (std::size_t i = 0; i < kPaperMethods.size() + 3; ++i) md << "---|";
  md << '\n';
  for (const auto& c : r.motion) {
    md << "| " << c.sensor << " | " << c.experiment << " |";
    for (std::size_t m = 0; m < kPaperMethods.size(); ++m) {
      if (c.methods[m].n == 0)
        md << " – |";
      else
        md << ' ' << fmt(c.methods[m].mean * 100, 3) << " ± " << fmt(c.methods[m].sd * 100, 3) << " |";
    }
    md << ' ' << c.saturated << " | " << c.bandwidth << " | " << c.invalid << " |\n";
  }
  md << "\n"
     << kLargeRangeNote
     << " The last three columns count the segments flagged `saturated`, `bandwidth` and invalid (`valid:false`); an "
        "invalid segment's "
        "OFI is not published, hence \"none published\" where every segment was invalid.\n";
  md << "\n## Peak accelerations in the motion direction (Table 5 analogue), m/s²\n\n"
     << "| sensor | exp | max ours | max paper | ratio | min ours | min paper | ratio | true max | true min |\n"
     << "|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& c : r.motion) {
    const auto* p = paper.find_peaks(c.sensor);
    const double pmax = p ? p->max[c.experiment - 1] : kNan, pmin = p ? p->min[c.experiment - 1] : kNan;
    md << "| " << c.sensor << " | " << c.experiment << " | " << fmt(c.peak_acc) << " | " << fmt(pmax) << " | "
       << ratio(c.peak_acc, pmax) << " | " << fmt(c.peak_dec) << " | " << fmt(pmin) << " | " << ratio(c.peak_dec, pmin)
       << " | " << fmt(c.true_peak_acc) << " | " << fmt(c.true_peak_dec) << " |\n";
  }
  if (!r.notes.empty()) {
    md << "\n## Notes\n\n";
    for (const auto& n : r.notes) md << "- " << n << '\n';
  }
  return md.str();
}

Expected<void> write_tables(const Reproduction& r, const PaperTables& paper, const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return make_error(Errc::kIo, dir + ": " + ec.message());
  const std::filesystem::path base(dir);
  std::ostringstream s;
  s << "sensor,window_s,windows,method,rms_m,mean_m,sd_m,model_m,paper_rms_m,ratio\n";
  for (const auto& c : r.statics) {
    const auto* p = paper.find_static(c.sensor, c.window_s);
    for (std::size_t m = 0; m < kPaperMethods.size(); ++m)
      s << c.sensor << ',' << c.window_s << ',' << c.windows << ',' << core::method_name(kPaperMethods[m]) << ','
        << c.methods[m].rms << ',' << c.methods[m].mean << ',' << c.methods[m].sd << ','
        << (std::isfinite(c.model[m]) ? fmt(c.model[m], 6) : "") << ',' << (p ? fmt(p->rms_m[m], 6) : "") << ','
        << (p ? ratio(c.methods[m].rms, p->rms_m[m]) : "") << '\n';
  }
  if (auto ok = write_file(base / "static.csv", s.str()); !ok) return ok;
  std::ostringstream m;
  m << "sensor,experiment,distance_m,method,n,rms_m,mean_m,sd_m,paper_rms_m,ratio,saturated,bandwidth,invalid,"
       "spurious,ofi_fc_hz\n";
  for (const auto& c : r.motion) {
    const auto* p = paper.find_motion(c.sensor, c.experiment);
    for (std::size_t k = 0; k < kPaperMethods.size(); ++k)
      m << c.sensor << ',' << c.experiment << ',' << c.distance_m << ',' << core::method_name(kPaperMethods[k]) << ','
        << c.methods[k].n << ',' << c.methods[k].rms << ',' << c.methods[k].mean << ',' << c.methods[k].sd << ','
        << (p ? fmt(p->rms_m[k], 6) : "") << ',' << (p ? ratio(c.methods[k].rms, p->rms_m[k]) : "") << ','
        << c.saturated << ',' << c.bandwidth << ',' << c.invalid << ',' << c.spurious << ',' << c.ofi_fc << '\n';
  }
  if (auto ok = write_file(base / "motion.csv", m.str()); !ok) return ok;
  std::ostringstream pk;
  pk << "sensor,experiment,peak_acc,peak_dec,paper_max,paper_min,true_max,true_min\n";
  for (const auto& c : r.motion) {
    const auto* p = paper.find_peaks(c.sensor);
    pk << c.sensor << ',' << c.experiment << ',' << c.peak_acc << ',' << c.peak_dec << ','
       << (p ? fmt(p->max[c.experiment - 1], 6) : "") << ',' << (p ? fmt(p->min[c.experiment - 1], 6) : "") << ','
       << c.true_peak_acc << ',' << c.true_peak_dec << '\n';
  }
  if (auto ok = write_file(base / "peaks.csv", pk.str()); !ok) return ok;
  std::ostringstream f;
  f << "sensor,method,a_mm2_s3,sse_mm2,paper_a_mm2_s3\n";
  for (const auto& x : r.fits)
    f << x.sensor << ',' << core::method_name(x.method) << ',' << x.a_mm2_s3 << ',' << x.sse_mm2 << ','
      << x.paper_a_mm2_s3 << '\n';
  if (auto ok = write_file(base / "fits.csv", f.str()); !ok) return ok;
  return write_file(base / "tables.md", "# gaitd reproduction of the seed paper\n\n" + markdown_tables(r, paper));
}

Expected<void> fit_profiles(const PaperTables& paper, const ReproduceOptions& options, std::ostream& out) {
  // The layout the static experiment runs: its rest split into independently calibrated recordings.
  core::sim::StaticLayout layout;
  layout.duration_s =
      options.static_duration_s / static_cast<double>(std::max<std::size_t>(1, options.static_recordings));
  out << "# paper-fit: (k, sigma_b, tau_b) per sensor against Table A1 CMS and MSI, t <= 2 s\n"
      << "# layout: calibration " << layout.calib_window_s << " s, recording " << layout.duration_s << " s\n";
  for (std::string sensor : {"xs", "ls", "wr"}) {
    std::vector<core::sim::StaticTarget> targets;
    for (const auto& s : paper.statics)
      if (s.sensor == sensor && s.window_s <= 2.0 + 1e-9) targets.push_back({s.window_s, s.rms_m[0], s.rms_m[2]});
    auto fit = core::sim::fit_paper_profile(sensor, targets, layout);
    if (!fit) return fit.error();
    out << std::setprecision(5) << "{\"" << sensor << "\", " << fit->parameters.noise_scale << ", "
        << fit->parameters.bias_instability << ", " << fit->parameters.bias_tau_s << "},  // cost " << fit->cost
        << ", worst model/paper " << fit->worst_ratio << ", " << fit->evaluations << " evaluations\n";
    for (std::size_t i = 0; i < fit->targets.size(); ++i)
      out << "#   t = " << fit->targets[i].window_s << " s: CMS " << fit->model[i][0] * 1e3 << " / "
          << fit->targets[i].cms * 1e3 << " mm, MSI " << fit->model[i][1] * 1e3 << " / " << fit->targets[i].msi * 1e3
          << " mm\n";
  }
  return {};
}

int run_reproduce(const ReproduceArgs& args, std::ostream& out, std::ostream& err) {
  auto paper = load_paper_tables();
  if (!paper) {
    err << "reproduce: " << paper.error().message << '\n';
    return 1;
  }
  if (args.fit) {
    if (auto ok = fit_profiles(*paper, args.options, out); !ok) {
      err << "reproduce: " << ok.error().message << '\n';
      return 1;
    }
    return 0;
  }
  Progress progress;
  if (!args.quiet) progress = [&err](std::string_view what) { err << "reproduce: " << what << '\n'; };
  auto result = reproduce_paper(args.options, progress);
  if (!result) {
    err << "reproduce: " << result.error().message << '\n';
    return result.error().code == Errc::kInvalidArgument ? 2 : 1;
  }
  out << markdown_tables(*result, *paper);
  if (!args.output_dir.empty())
    if (auto ok = write_tables(*result, *paper, args.output_dir); !ok) {
      err << "reproduce: " << ok.error().message << '\n';
      return 1;
    }
  if (!args.report_html.empty()) {
    if (auto ok = offline::write_report_file(args.report_html, render_reproduction_report(*result, *paper)); !ok) {
      err << "reproduce: " << ok.error().message << '\n';
      return 1;
    }
  }
  return 0;
}

}  // namespace gaitd::study
