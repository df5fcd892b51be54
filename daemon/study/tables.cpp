#include "daemon/study/tables.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "daemon/offline/html_page.hpp"

namespace gaitd::study {
namespace {

using core::Method;
using offline::format_number;

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

std::string ratio(double ours, double theirs) {
  if (!std::isfinite(ours) || !std::isfinite(theirs) || theirs == 0.0) return "–";
  return format_number(ours / theirs, 3);
}

Expected<void> write_file(const std::filesystem::path& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  if (!f) return make_error(Errc::kIo, path.string() + ": cannot open for writing");
  f << text;
  if (!f) return make_error(Errc::kIo, path.string() + ": write failed");
  return {};
}

}  // namespace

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
    md << "| " << c.sensor << " | " << format_number(c.window_s) << " | " << c.windows << " |";
    for (std::size_t m = 0; m < kPaperMethods.size(); ++m) {
      md << ' ' << format_number(c.methods[m].rms * 1e3);
      if (p) md << " / " << format_number(p->rms_m[m] * 1e3) << " (" << ratio(c.methods[m].rms, p->rms_m[m]) << ")";
      md << " |";
    }
    md << ' ' << format_number(c.model[0] * 1e3) << " | " << format_number(c.model[2] * 1e3) << " |\n";
  }
  md << "\n### Cubic fit RMS² = a·t³ on τ = 0.2–1.6 s (mm²/s³)\n\n| sensor | method | a (ours) | a (paper) | ratio | "
        "SSE (mm²) |\n|---|---|---|---|---|---|\n";
  for (const auto& f : r.fits)
    md << "| " << f.sensor << " | " << core::method_name(f.method) << " | " << format_number(f.a_mm2_s3) << " | "
       << format_number(f.paper_a_mm2_s3) << " | " << ratio(f.a_mm2_s3, f.paper_a_mm2_s3) << " | "
       << format_number(f.sse_mm2, 3) << " |\n";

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
    md << "| " << c.sensor << " | " << c.experiment << " | " << format_number(c.distance_m * 100) << " | "
       << format_number(e ? e->effective_s : c.duration_s) << " | " << c.matched << " |";
    // A method with no published estimate (OFI on saturated, invalid segments) has no error: its
    // cell says so instead of an RMS of 0 that would read as perfect.
    for (std::size_t m = 0; m < kPaperMethods.size(); ++m) {
      if (c.methods[m].n == 0)
        md << " none published (" << c.invalid << " invalid)";
      else
        md << ' ' << format_number(c.methods[m].rms * 100, 3);
      if (p)
        md << " / " << format_number(p->rms_m[m] * 100, 3)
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
        md << ' ' << format_number(c.methods[m].mean * 100, 3) << " ± " << format_number(c.methods[m].sd * 100, 3)
           << " |";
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
    md << "| " << c.sensor << " | " << c.experiment << " | " << format_number(c.peak_acc) << " | "
       << format_number(pmax) << " | " << ratio(c.peak_acc, pmax) << " | " << format_number(c.peak_dec) << " | "
       << format_number(pmin) << " | " << ratio(c.peak_dec, pmin) << " | " << format_number(c.true_peak_acc) << " | "
       << format_number(c.true_peak_dec) << " |\n";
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
        << (std::isfinite(c.model[m]) ? format_number(c.model[m], 6) : "") << ','
        << (p ? format_number(p->rms_m[m], 6) : "") << ',' << (p ? ratio(c.methods[m].rms, p->rms_m[m]) : "") << '\n';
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
        << (p ? format_number(p->rms_m[k], 6) : "") << ',' << (p ? ratio(c.methods[k].rms, p->rms_m[k]) : "") << ','
        << c.saturated << ',' << c.bandwidth << ',' << c.invalid << ',' << c.spurious << ',' << c.ofi_fc << '\n';
  }
  if (auto ok = write_file(base / "motion.csv", m.str()); !ok) return ok;
  std::ostringstream pk;
  pk << "sensor,experiment,peak_acc,peak_dec,paper_max,paper_min,true_max,true_min\n";
  for (const auto& c : r.motion) {
    const auto* p = paper.find_peaks(c.sensor);
    pk << c.sensor << ',' << c.experiment << ',' << c.peak_acc << ',' << c.peak_dec << ','
       << (p ? format_number(p->max[c.experiment - 1], 6) : "") << ','
       << (p ? format_number(p->min[c.experiment - 1], 6) : "") << ',' << c.true_peak_acc << ',' << c.true_peak_dec
       << '\n';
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

}  // namespace gaitd::study
