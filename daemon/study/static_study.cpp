#include "daemon/study/static_study.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <map>
#include <sstream>

#include "core/sim/paper_fit.hpp"
#include "daemon/study/harness.hpp"

namespace gaitd::study {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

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

}  // namespace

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
    const std::string emu_profile = emulator_profile(options.profile);
    for (std::size_t k = 0; k < recordings; ++k) {
      std::map<std::string, std::vector<Collected>> one;
      // Recording 0 keeps the seed a single recording always had.
      const std::uint64_t seed = run_seed(options.seed, k == 0 ? 0 : 1000 + k, *family);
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

}  // namespace gaitd::study
