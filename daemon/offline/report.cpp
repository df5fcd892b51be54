#include "daemon/offline/report.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <fstream>
#include <iomanip>
#include <map>
#include <sstream>

#include "daemon/offline/html_page.hpp"
#include "daemon/offline/svg_plot.hpp"
#include "gaitd_version.hpp"

namespace gaitd::offline {

using core::Method;

namespace {

// ---- the analysis report, one function per section ----------------------------------------------

using Segments = std::vector<const AnalyzedSegment*>;

const char* axis_name(core::Axis a) {
  switch (a) {
    case core::Axis::kX: return "x";
    case core::Axis::kY: return "y";
    case core::Axis::kZ: return "z";
    case core::Axis::kTravel: return "travel";
  }
  return "?";
}

const char* mode_name(core::SegmentationMode m) {
  switch (m) {
    case core::SegmentationMode::kMotion: return "motion";
    case core::SegmentationMode::kFixed: return "fixed";
    case core::SegmentationMode::kMarks: return "marks";
    case core::SegmentationMode::kGait: return "gait";
  }
  return "?";
}

// The methods a plot draws: LRA only without MSI, since it equals MSI exactly (docs/ESTIMATORS.md)
// and its line would hide under MSI's.
bool plotted(Method m, const Segments& segs) {
  if (m != Method::kLra) return true;
  const auto msi = static_cast<std::size_t>(Method::kMsi);
  return std::none_of(segs.begin(), segs.end(),
                      [&](const AnalyzedSegment* s) { return s->result.estimates[msi].present; });
}

std::string row(const std::string& key, const std::string& value_html) {
  return "<tr><th class=\"l\">" + xml_escape(key) + "</th><td class=\"l\">" + value_html + "</td></tr>\n";
}

std::string configuration_summary(const core::PipelineConfig& p) {
  std::string methods;
  for (Method m : core::kAllMethods)
    if (p.methods.contains(m)) methods += (methods.empty() ? "" : ", ") + method_label(m);
  std::ostringstream o;
  o << "methods " << methods << "; primary " << method_label(p.primary) << "; axis " << axis_name(p.axis)
    << " (global frame, z up); segmentation " << mode_name(p.segmentation.mode);
  if (p.segmentation.mode == core::SegmentationMode::kMotion)
    o << " (onset " << format_number(p.segmentation.onset_sigma) << " σ, still " << format_number(p.segmentation.still_sigma)
      << " σ, margin " << format_number(p.segmentation.margin_s) << " s)";
  else if (p.segmentation.mode == core::SegmentationMode::kFixed)
    o << " (" << format_number(p.segmentation.window_s) << " s windows)";
  o << ", at most " << format_number(p.segmentation.max_segment_s) << " s; orientation calibration on " << format_number(p.calib_window_s)
    << " s of rest";
  return o.str();
}

std::string report_header(const std::vector<AnalyzedSegment>& segments, const AnalysisReportInfo& info) {
  std::ostringstream h;
  h << html_head("gaitd analysis: " + info.input);
  h << "<table class=\"meta\">\n" << row("input", "<code>" + xml_escape(info.input) + "</code>");
  if (!info.recording_start.empty() || !info.recording_name.empty()) {
    std::string rec = xml_escape(info.recording_name.empty() ? "(unnamed)" : info.recording_name);
    if (!info.recording_start.empty()) rec += ", started " + xml_escape(info.recording_start);
    if (!info.recording_host.empty()) rec += " on " + xml_escape(info.recording_host);
    if (!info.recording_release.empty()) rec += " by gaitd " + xml_escape(info.recording_release);
    h << row("recording", rec);
  } else {
    h << row("recording", "a raw device stream (no capture header: no recording date or host)");
  }
  std::map<std::string, std::string> devices;  // device → driver, firmware
  for (const auto& s : info.streams)
    if (!s.name.empty())
      devices[s.device] = xml_escape(s.driver) + (s.firmware.empty() ? "" : ", firmware " + xml_escape(s.firmware));
  std::string dev;
  for (const auto& [name, what] : devices) dev += (dev.empty() ? "" : "<br>") + xml_escape(name) + ": " + what;
  h << row("devices", dev.empty() ? "none decoded" : dev);
  h << row("configuration", xml_escape(configuration_summary(info.pipeline)) + "<br>from " +
                                xml_escape(info.config_source.empty() ? "the defaults" : info.config_source));
  h << row("analysed by", "gaitd " + xml_escape(kRelease) + " (<code>gaitctl analyze</code>) on " +
                              xml_escape(info.generated.empty() ? utc_now() : info.generated));
  h << row("segments", std::to_string(segments.size()) + " in " + std::to_string(info.streams.size()) + " stream" +
                           (info.streams.size() == 1 ? "" : "s") + ". Reading guide: <code>docs/REPORT.md</code>.");
  h << "</table>\n";
  // Per stream: what measured it.
  h << "<table>\n<tr><th class=\"l\">stream</th><th class=\"l\">sensor</th><th>range (m/s²)</th><th>rate (Hz)</th>"
       "<th>bandwidth (Hz)</th><th>segments</th></tr>\n";
  for (const auto& s : info.streams) {
    if (s.name.empty()) continue;
    const auto n =
        std::count_if(segments.begin(), segments.end(), [&](const AnalyzedSegment& a) { return a.stream == s.name; });
    h << "<tr><td class=\"l\">" << xml_escape(s.name) << "</td><td class=\"l\">"
      << xml_escape(s.accel.model.empty() ? "?" : s.accel.model) << "</td><td>"
      << (s.accel.range > 0 ? "±" + format_number(s.accel.range, 4) : "–") << "</td><td>" << format_number(s.accel.rate_hz, 6)
      << "</td><td>" << (s.accel.bandwidth_hz > 0 ? format_number(s.accel.bandwidth_hz, 4) : "–") << "</td><td>" << n
      << "</td></tr>\n";
  }
  h << "</table>\n";
  if (!info.pipeline_toml.empty())
    h << "<details><summary>The full [pipeline] configuration</summary><pre>" << xml_escape(info.pipeline_toml)
      << "</pre></details>\n";
  return h.str();
}

// What each quality flag means (PROTOCOL.md "DISTANCE"); the ones that make a distance invalid
// are marked.
std::string flags_legend() {
  static const std::array<const char*, core::kQualityFlagNames.size()> kMeaning = {
      "samples were lost inside the segment",
      "a sample came within the saturation margin of the sensor's range",
      "no orientation calibration (or defaults only): the axis may not be the one configured",
      "closed at max_segment_s (gait: max_stride_s) before the motion ended",
      "the start or end window was not at rest",
      "motion content beyond the sensor's bandwidth",
      "OFI's calibration velocity did not close",
      "the device was lost (or gaitd stopped) while the segment was open",
      "the attitude's end-rest correction was larger than attitude.drift_limit_deg",
      "accelerometer only: the start and end rests are tilted apart, gravity leaked into the motion",
      "gait mode without a gyro, or a gyro reading missing inside the segment",
      "a rate within 2 % of the gyro's range (or the device said it clipped)",
      "the segment began without an observed rest (stream start, a gap or a reconnect)",
      "the magnetometer disagreed with its calibration: the heading was carried by the gyro",
      "gait: only heel-strike-short clipping (at most gait.max_clip_s)"};
  std::ostringstream o;
  o << "<h2>Quality flags</h2>\n<table>\n<tr><th class=\"l\">flag</th><th class=\"l\">meaning</th><th "
       "class=\"l\">distance</th></tr>\n";
  for (std::size_t i = 0; i < core::kQualityFlagNames.size(); ++i) {
    const bool invalidating = (core::kInvalidatingFlags >> i) & 1u;
    o << "<tr><td class=\"l\"><code>" << core::kQualityFlagNames[i] << "</code></td><td class=\"l\">" << kMeaning[i]
      << "</td><td class=\"l\">" << (invalidating ? "invalid: do not use" : "kept, with the flag") << "</td></tr>\n";
  }
  o << "</table>\n";
  return o.str();
}

// "mean ± SD" (sample SD, n − 1; "–" for one value) with `digits` significant digits for the mean.
std::string mean_sd(const std::vector<double>& v, int digits = 4) {
  if (v.empty()) return "–";
  double mean = 0.0;
  for (double x : v) mean += x;
  mean /= static_cast<double>(v.size());
  double ss = 0.0;
  for (double x : v) ss += (x - mean) * (x - mean);
  const double sd = v.size() > 1 ? std::sqrt(ss / static_cast<double>(v.size() - 1)) : NAN;
  return format_number(mean, digits) + " ± " + format_number(sd, digits - 1);
}

// Per method: mean ± SD of the signed distance and of its magnitude over the valid segments, and the
// mean predicted noise.
std::string summary_section(const Segments& segs) {
  std::ostringstream o;
  const auto valid = std::count_if(segs.begin(), segs.end(), [](const AnalyzedSegment* s) { return s->result.valid; });
  o << "<h3>Summary</h3>\n<p class=\"note\">" << segs.size() << " segments, " << valid
    << " valid; the statistics are over the valid ones (SD: sample standard deviation, n − 1). The signed "
       "distance keeps the direction along the axis; |distance| averages strokes of both directions.</p>\n";
  o << "<table>\n<tr><th class=\"l\">method</th><th>n</th><th>distance mean ± SD (cm)</th><th>|distance| mean ± SD "
       "(cm)</th><th>predicted noise, mean (cm)</th></tr>\n";
  for (std::size_t m = 0; m < core::kAllMethods.size(); ++m) {
    std::vector<double> d;
    double noise = 0.0;
    for (const auto* s : segs) {
      const auto& e = s->result.estimates[m];
      if (!s->result.valid || !e.present || !e.finite) continue;
      d.push_back(e.distance * 100);
      noise += e.noise * 100;
    }
    if (d.empty()) continue;
    std::vector<double> magnitude(d.size());
    std::transform(d.begin(), d.end(), magnitude.begin(), [](double x) { return std::abs(x); });
    const Method method = core::kAllMethods[m];
    o << "<tr><td class=\"l\">" << method_label(method) << (method == Method::kLra ? " (= MSI)" : "") << "</td><td>"
      << d.size() << "</td><td>" << mean_sd(d) << "</td><td>" << mean_sd(magnitude) << "</td><td>"
      << format_number(noise / static_cast<double>(d.size()), 3) << "</td></tr>\n";
  }
  o << "</table>\n";
  std::map<std::string, std::size_t> flagged;
  for (const auto* s : segs)
    for (std::size_t i = 0; i < core::kQualityFlagNames.size(); ++i)
      if ((s->result.quality >> i) & 1u) ++flagged[core::kQualityFlagNames[i]];
  if (!flagged.empty()) {
    std::string list;
    for (const auto& [flag, n] : flagged) list += (list.empty() ? "" : ", ") + std::to_string(n) + " " + flag;
    o << "<p class=\"note\">Flagged segments: " << list << ".</p>\n";
  }
  return o.str();
}

std::string distances_plot(const Segments& segs) {
  SvgPlot distances("Distance per segment", {"segment start (s)", false}, {"distance (cm)", false});
  for (std::size_t m = 0; m < core::kAllMethods.size(); ++m) {
    if (!plotted(core::kAllMethods[m], segs)) continue;
    SvgSeries series;
    series.label = method_label(core::kAllMethods[m]);
    series.color = palette(m);
    series.line = false;
    series.markers = true;
    for (const auto* s : segs) {
      const auto& e = s->result.estimates[m];
      if (!e.present || !e.finite) continue;
      series.x.push_back(s->result.t_start);
      series.y.push_back(e.distance * 100);
    }
    if (!series.x.empty()) distances.add(std::move(series));
  }
  return distances.render(640, 300);
}

// Mean motion acceleration ±2σ along the axis over the segments, aligned on their start, over the
// length of the shortest (said in the title).
std::string envelope_plot(const Segments& with_samples) {
  if (with_samples.empty()) return "";
  const core::Axis axis = with_samples.front()->result.axis;
  std::size_t n = with_samples.front()->acc.size();
  for (const auto* s : with_samples) n = std::min(n, s->acc.size());
  std::vector<double> mean(n, 0.0), sd(n, 0.0);
  for (std::size_t k = 0; k < n; ++k) {
    double a = 0.0, a2 = 0.0;
    for (const auto* s : with_samples) {
      const double x = core::along_axis(axis, s->result.travel, s->acc[k]);
      a += x;
      a2 += x * x;
    }
    const double c = static_cast<double>(with_samples.size());
    mean[k] = a / c;
    sd[k] = std::sqrt(std::max(0.0, a2 / c - mean[k] * mean[k]));
  }
  const double fs = with_samples.front()->fs;
  SvgPlot env("Mean motion acceleration ±2σ, " + std::to_string(with_samples.size()) + " segments, first " +
                  format_number(fs > 0 ? static_cast<double>(n) / fs : 0.0, 3) + " s",
              {"time since segment start (s)", false}, {"acceleration along the axis (m/s²)", false});
  env.add(envelope_series("mean ± 2σ", palette(0), fs, mean, sd));
  return env.render(640, 300);
}

std::string profiles_section(const Segments& with_samples, std::size_t max_segments) {
  if (with_samples.empty()) return "";
  const std::size_t drawn = std::min(max_segments, with_samples.size());
  std::ostringstream o;
  o << "<h3>Displacement profiles</h3>\n<p class=\"note\">Every method's displacement d(t) along the axis over the "
       "segment; its end point is the published distance. "
    << (drawn < with_samples.size()
            ? "The first " + std::to_string(drawn) + " of " + std::to_string(with_samples.size()) +
                  " segments are drawn (all are in the table below)."
            : "All " + std::to_string(drawn) + " segments are drawn.")
    << (plotted(Method::kLra, with_samples) ? "" : " LRA is not drawn: it equals MSI.")
    << "</p>\n<div class=\"grid\">\n";
  for (std::size_t i = 0; i < drawn; ++i) {
    const auto* s = with_samples[i];
    SvgPlot plot("Segment " + std::to_string(s->result.segment) + " at " + format_number(s->result.t_start, 5) + " s",
                 {"time since segment start (s)", false}, {"displacement (cm)", false});
    for (std::size_t m = 0; m < core::kAllMethods.size(); ++m) {
      if (s->profiles[m].empty() || !plotted(core::kAllMethods[m], with_samples)) continue;
      SvgSeries series;
      series.label = method_label(core::kAllMethods[m]);
      series.color = palette(m);
      for (std::size_t k = 0; k < s->profiles[m].size(); ++k) {
        series.x.push_back(static_cast<double>(k) / s->fs);
        series.y.push_back(core::along_axis(s->result.axis, s->result.travel, s->profiles[m][k]) * 100);
      }
      plot.add(std::move(series));
    }
    if (!plot.empty()) o << plot.render(420, 280);  // three to a row
  }
  o << "</div>\n";
  return o.str();
}

std::string segment_table(const Segments& segs, const core::PipelineConfig& pipeline) {
  std::ostringstream o;
  const auto primary = static_cast<std::size_t>(pipeline.primary);
  o << "<h3>Segments</h3>\n<table>\n<tr><th>segment</th><th>t start (s)</th><th>duration (s)</th><th>samples</th>";
  for (Method m : core::kAllMethods) o << "<th>" << method_label(m) << " (cm)</th>";
  o << "<th>noise " << method_label(pipeline.primary) << " (cm)</th><th class=\"l\">flags</th></tr>\n";
  for (const auto* s : segs) {
    const auto& r = s->result;
    o << "<tr" << (r.valid ? "" : " class=\"invalid\"") << "><td>" << r.segment << "</td><td>" << format_number(r.t_start, 6)
      << "</td><td>" << format_number(r.duration, 4) << "</td><td>" << r.samples << "</td>";
    for (std::size_t m = 0; m < core::kAllMethods.size(); ++m)
      o << "<td>" << (r.estimates[m].present ? format_number(r.estimates[m].distance * 100, 4) : "–") << "</td>";
    const std::string flags = quality_flags(r.quality);
    o << "<td>" << (r.estimates[primary].present ? format_number(r.estimates[primary].noise * 100, 3) : "–")
      << "</td><td class=\"l\">" << (flags.empty() ? "ok" : xml_escape(flags)) << (r.valid ? "" : " (invalid)")
      << "</td></tr>\n";
  }
  o << "</table>\n";
  return o.str();
}

// ---- gait mode: the strides and bouts of a stream ----------------------------------------------

constexpr double kDegrees = 180.0 / 3.141592653589793;

std::string fixed(double v, int decimals) {
  if (!std::isfinite(v)) return "–";
  std::ostringstream os;
  os << std::fixed << std::setprecision(decimals) << v;
  std::string text = os.str();
  // A value that rounds to zero reads 0.0, not -0.0 (a straight stride's turn).
  if (text.front() == '-' && text.find_first_not_of("-0.") == std::string::npos) text.erase(0, 1);
  return text;
}

// Mean ± SD per stride quantity over the valid strides, then one row per bout (BOUT's values).
std::string stride_summary_section(const Segments& strides, const std::vector<const AnalyzedBout*>& bouts) {
  std::vector<double> length, time, speed, turn, vertical, clearance;
  for (const auto* s : strides) {
    if (!s->result.valid) continue;
    const core::StrideResult& st = s->result.stride;
    length.push_back(st.length);
    time.push_back(st.time);
    speed.push_back(st.speed);
    turn.push_back(st.turn * kDegrees);
    vertical.push_back(st.vertical * 100);
    clearance.push_back(st.clearance * 100);
  }
  std::ostringstream o;
  o << "<h3>Strides</h3>\n<p class=\"note\">Gait mode: one segment per stride of the foot the sensor is on, from "
       "mid-stance to mid-stance, measured on the primary method's displacement. "
    << strides.size() << " strides, " << length.size()
    << " valid; mean ± SD over the valid ones. Turn: the heading change, counter-clockwise seen from above "
       "positive; vertical: the end's height above the start; clearance: the highest point above the start.</p>\n";
  o << "<table>\n<tr><th>n</th><th>length (m)</th><th>time (s)</th><th>speed (m/s)</th><th>turn (°)</th>"
       "<th>vertical (cm)</th><th>clearance (cm)</th></tr>\n<tr><td>"
    << length.size() << "</td><td>" << mean_sd(length) << "</td><td>" << mean_sd(time) << "</td><td>"
    << mean_sd(speed) << "</td><td>" << mean_sd(turn, 3) << "</td><td>" << mean_sd(vertical, 3) << "</td><td>"
    << mean_sd(clearance, 3) << "</td></tr>\n</table>\n";
  o << "<h3>Bouts</h3>\n";
  if (!bouts.empty()) {
    o << "<p class=\"note\">A bout ends after gait.bout_gap_s of standing, when the device is lost or when the "
         "input ends. Distance: "
         "the sum of the valid strides' lengths; cadence: steps per minute, two per stride of one foot, over the "
         "bout's duration; the means are over the valid strides.</p>\n<table>\n<tr><th>bout</th><th>strides</th>"
         "<th>valid</th><th>t start (s)</th><th>duration (s)</th><th>distance (m)</th><th>cadence (steps/min)</th>"
         "<th>stride length (m)</th><th>stride time (s)</th><th>speed (m/s)</th></tr>\n";
    for (const auto* b : bouts) {
      const core::BoutResult& r = b->result;
      const bool means = r.valid_strides > 0;
      o << "<tr><td>" << r.bout << "</td><td>" << r.strides << "</td><td>" << r.valid_strides << "</td><td>"
        << fixed(r.t_start, 3) << "</td><td>" << fixed(r.t_end - r.t_start, 2) << "</td><td>" << fixed(r.distance, 3)
        << "</td><td>" << fixed(r.cadence, 1) << "</td><td>" << (means ? fixed(r.stride_length, 3) : "–")
        << "</td><td>" << (means ? fixed(r.stride_time, 3) : "–") << "</td><td>"
        << (means ? fixed(r.speed, 3) : "–") << "</td></tr>\n";
    }
    o << "</table>\n";
  }
  // Strides of a bout that had not ended when the input did: said, not summed as if it had.
  std::map<std::uint32_t, std::size_t> open;
  for (const auto* s : strides) {
    const std::uint32_t bout = s->result.stride.bout;
    if (std::none_of(bouts.begin(), bouts.end(), [&](const AnalyzedBout* b) { return b->result.bout == bout; }))
      ++open[bout];
  }
  for (const auto& [bout, n] : open)
    o << "<p class=\"note\">Bout " << bout << " (" << n
      << (n == 1 ? " stride" : " strides")
      << ") had not ended when the input did (less than gait.bout_gap_s of standing after it): it has no bout "
         "summary; its strides are in the table below.</p>\n";
  if (bouts.empty() && open.empty()) o << "<p class=\"note\">No bout ended.</p>\n";
  return o.str();
}

// One legend entry per bout, its colour as a solid line (pointless series: they draw nothing else),
// whatever its first stride's validity (invalid ones are dashed).
void add_bout_legend(SvgPlot& plot, const Segments& strides) {
  std::vector<std::uint32_t> seen;
  for (const auto* s : strides) {
    const std::uint32_t bout = s->result.stride.bout;
    if (std::find(seen.begin(), seen.end(), bout) != seen.end()) continue;
    seen.push_back(bout);
    SvgSeries entry;
    entry.label = "bout " + std::to_string(bout);
    entry.color = palette(bout > 0 ? bout - 1 : 0);
    plot.add(std::move(entry));
  }
}

// The primary's 3-D displacement profile of a stride, or only its end point when none was kept.
std::vector<core::Vec3> stride_path(const AnalyzedSegment& s) {
  const auto& r = s.result;
  const auto& profile = s.profiles[static_cast<std::size_t>(r.primary)];
  if (!profile.empty()) return profile;
  return {core::Vec3::Zero(), r.estimates[static_cast<std::size_t>(r.primary)].vector};
}

// Seen from above: the strides chained end to end in the global frame (each starts where the one
// before ended; their vectors carry their headings), so a walk with turns draws its path. East
// (−y) across, north (x) up, one scale on both, one colour per bout; a dot where each stride ends.
std::string stride_top_plot(const Segments& strides) {
  SvgPlot plot("Strides seen from above, chained", {"east, −y (m)", false}, {"north, x (m)", false});
  plot.set_equal_scale(true);
  core::Vec3 at = core::Vec3::Zero();
  add_bout_legend(plot, strides);
  SvgSeries ends;
  ends.line = false;
  ends.markers = true;
  ends.color = "#555555";
  ends.x.push_back(0.0);
  ends.y.push_back(0.0);
  for (const auto* s : strides) {
    const std::uint32_t bout = s->result.stride.bout;
    SvgSeries path;
    path.color = palette(bout > 0 ? bout - 1 : 0);
    if (!s->result.valid) path.dash = "4 3";
    const std::vector<core::Vec3> points = stride_path(*s);
    for (const core::Vec3& p : points) {
      path.x.push_back(-(at.y() + p.y()));
      path.y.push_back(at.x() + p.x());
    }
    if (!points.empty()) at += core::Vec3(points.back().x(), points.back().y(), 0.0);
    ends.x.push_back(-at.y());
    ends.y.push_back(at.x());
    plot.add(std::move(path));
  }
  ends.label = "stride ends";
  plot.add(std::move(ends));
  return plot.render(640, 480);
}

// Seen from the side: every stride's height against its distance along its own direction of travel,
// overlaid (each from 0 at its start).
std::string stride_side_plot(const Segments& strides) {
  SvgPlot plot("Strides seen from the side", {"distance along the stride (m)", false},
               {"height above the start (cm)", false});
  add_bout_legend(plot, strides);
  for (const auto* s : strides) {
    const std::uint32_t bout = s->result.stride.bout;
    SvgSeries side;
    side.color = palette(bout > 0 ? bout - 1 : 0);
    if (!s->result.valid) side.dash = "4 3";
    const core::Vec3& travel = s->result.travel;
    for (const core::Vec3& p : stride_path(*s)) {
      side.x.push_back(travel.x() * p.x() + travel.y() * p.y());
      side.y.push_back(p.z() * 100);
    }
    plot.add(std::move(side));
  }
  return plot.render(640, 300);
}

std::string stride_table(const Segments& strides) {
  std::ostringstream o;
  o << "<h3>Stride table</h3>\n<table>\n<tr><th>stride</th><th>bout</th><th>segment</th><th>t start (s)</th>"
       "<th>length (m)</th><th>time (s)</th><th>speed (m/s)</th><th>turn (°)</th><th>vertical (cm)</th>"
       "<th>clearance (cm)</th><th class=\"l\">flags</th></tr>\n";
  for (const auto* s : strides) {
    const auto& r = s->result;
    const core::StrideResult& st = r.stride;
    const std::string flags = quality_flags(r.quality);
    o << "<tr" << (r.valid ? "" : " class=\"invalid\"") << "><td>" << st.number << "</td><td>" << st.bout
      << "</td><td>" << r.segment << "</td><td>" << fixed(r.t_start, 3) << "</td><td>" << fixed(st.length, 3)
      << "</td><td>" << fixed(st.time, 3) << "</td><td>" << fixed(st.speed, 3) << "</td><td>"
      << fixed(st.turn * kDegrees, 1) << "</td><td>" << fixed(st.vertical * 100, 1) << "</td><td>"
      << fixed(st.clearance * 100, 1) << "</td><td class=\"l\">" << (flags.empty() ? "ok" : xml_escape(flags))
      << (r.valid ? "" : " (invalid)") << "</td></tr>\n";
  }
  o << "</table>\n";
  return o.str();
}

// Gait mode only: the stride summary, the bouts, the path from above and from the side, the table.
std::string stride_section(const Segments& mine, const std::vector<const AnalyzedBout*>& bouts) {
  Segments strides;
  for (const auto* s : mine)
    if (s->result.stride.present) strides.push_back(s);
  if (strides.empty()) return "";
  std::ostringstream o;
  o << stride_summary_section(strides, bouts) << "<p class=\"note\">Each stride's trajectory is the primary "
    << "method's displacement profile over the stride (global frame, gravity removed with the attitude the gyro "
       "followed); its end is the stride's vector. Dashed: invalid strides.</p>\n<div class=\"grid\">"
    << stride_top_plot(strides) << stride_side_plot(strides) << "</div>\n"
    << stride_table(strides);
  return o.str();
}

std::string stream_section(const std::string& stream, const Segments& mine, const AnalysisReportInfo& info) {
  Segments with_samples;
  for (const auto* s : mine)
    if (!s->acc.empty()) with_samples.push_back(s);
  std::vector<const AnalyzedBout*> bouts;
  for (const auto& b : info.bouts)
    if (b.stream == stream) bouts.push_back(&b);
  std::ostringstream o;
  o << "<h2>Stream " << xml_escape(stream) << "</h2>\n"
    << summary_section(mine) << stride_section(mine, bouts) << "<div class=\"grid\">" << distances_plot(mine)
    << envelope_plot(with_samples) << "</div>\n"
    << profiles_section(with_samples, info.max_profile_segments) << segment_table(mine, info.pipeline);
  return o.str();
}

}  // namespace

std::string render_analysis_report(const std::vector<AnalyzedSegment>& segments, const AnalysisReportInfo& info) {
  std::ostringstream html;
  html << report_header(segments, info) << flags_legend();
  // In the order the streams appeared (the header's table), then any the descriptions missed.
  std::vector<std::string> streams;
  for (const auto& s : info.streams)
    if (!s.name.empty()) streams.push_back(s.name);
  for (const auto& s : segments)
    if (std::find(streams.begin(), streams.end(), s.stream) == streams.end()) streams.push_back(s.stream);
  for (const auto& stream : streams) {
    Segments mine;
    for (const auto& s : segments)
      if (s.stream == stream) mine.push_back(&s);
    if (!mine.empty()) html << stream_section(stream, mine, info);
  }
  html << "</body></html>\n";
  return html.str();
}

Expected<void> write_report_file(const std::string& path, const std::string& html) {
  std::ofstream f(path, std::ios::binary);
  if (!f) return make_error(Errc::kIo, path + ": cannot open for writing");
  f << html;
  if (!f) return make_error(Errc::kIo, path + ": write failed");
  return {};
}

}  // namespace gaitd::offline
