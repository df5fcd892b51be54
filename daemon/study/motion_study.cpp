#include "daemon/study/motion_study.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include "core/estimate/estimators.hpp"
#include "daemon/study/harness.hpp"

namespace gaitd::study {
namespace {

using core::Method;

double wrap(double x, double period) {
  double r = std::fmod(x, period);
  if (r < -period / 2) r += period;
  if (r > period / 2) r -= period;
  return r;
}

}  // namespace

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
      if (auto ok = run_device(*family, sensors, "paper:exp" + std::to_string(experiment),
                               run_seed(options.seed, static_cast<std::uint64_t>(experiment), *family),
                               emulator_profile(options.profile), configs, true, duration, out);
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

}  // namespace gaitd::study
