#include "daemon/study/reproduction_report.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <sstream>

#include "daemon/offline/html_page.hpp"
#include "daemon/offline/svg_plot.hpp"
#include "daemon/study/harness.hpp"
#include "daemon/study/tables.hpp"
#include "gaitd_version.hpp"

namespace gaitd::study {
namespace {

using core::Method;
using offline::envelope_series;
using offline::format_number;
using offline::html_head;
using offline::method_label;
using offline::palette;
using offline::SvgPlot;
using offline::SvgSeries;
using offline::utc_now;
using offline::xml_escape;

std::string upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

const std::vector<std::string> kSensorOrder = {"xs", "ls", "wr"};

std::size_t sensor_colour(const std::string& s) {
  for (std::size_t i = 0; i < kSensorOrder.size(); ++i)
    if (kSensorOrder[i] == s) return i;
  return 3;
}

// Figure 4: static RMS (mm) vs window (s), log–log, per method; ours (filled, solid a·t³ fit),
// paper (hollow), the analytic model (dashed).
std::string figure4(const Reproduction& r, const PaperTables& paper) {
  std::ostringstream out;
  out << "<div class=\"grid\">\n";
  for (std::size_t m = 0; m < kPaperMethods.size(); ++m) {
    SvgPlot plot("Static " + method_label(kPaperMethods[m]), {"integration time τ (s)", true},
                 {"RMS of final displacement (mm)", true});
    for (const auto& sensor : r.options.sensors) {
      SvgSeries ours, theirs, model, fit;
      ours.label = upper(sensor) + " simulated";
      ours.color = palette(sensor_colour(sensor));
      ours.line = false;
      ours.markers = true;
      theirs = ours;
      theirs.label = upper(sensor) + " paper";
      theirs.hollow = true;
      model.label = upper(sensor) + " noise model";
      model.color = ours.color;
      model.dash = "4 3";
      for (const auto& c : r.statics) {
        if (c.sensor != sensor) continue;
        ours.x.push_back(c.window_s);
        ours.y.push_back(c.methods[m].n ? c.methods[m].rms * 1e3 : NAN);
        model.x.push_back(c.window_s);
        model.y.push_back(c.model[m] * 1e3);
        if (const auto* p = paper.find_static(sensor, c.window_s)) {
          theirs.x.push_back(c.window_s);
          theirs.y.push_back(p->rms_m[m] * 1e3);
        }
      }
      for (const auto& f : r.fits)
        if (f.sensor == sensor && f.method == kPaperMethods[m])
          for (double t = 0.1; t <= 4.0001; t *= 1.1) {
            fit.x.push_back(t);
            fit.y.push_back(std::sqrt(f.a_mm2_s3 * t * t * t));
          }
      fit.color = ours.color;
      fit.label = fit.x.empty() ? "" : upper(sensor) + " fit RMS²=a·t³";
      plot.add(std::move(fit));
      if (kPaperMethods[m] != Method::kOfi) plot.add(std::move(model));
      plot.add(std::move(theirs));
      plot.add(std::move(ours));
    }
    out << plot.render(420, 300);  // three to a row
  }
  out << "</div>\n";
  return out.str();
}

// Figure 5: motion RMS (cm) vs effective integration time, MSI/OFI/DDI, per sensor × range.
std::string figure5(const Reproduction& r, const PaperTables& paper) {
  std::ostringstream out;
  out << "<div class=\"grid\">\n";
  for (const auto& sensor : r.options.sensors) {
    for (int range = 0; range < 2; ++range) {
      SvgPlot plot(upper(sensor) + (range == 0 ? " short range (4 cm)" : " large range (40 cm)"),
                   {"effective integration time (s)", false}, {"RMS error (cm)", false});
      std::size_t colour = 0;
      for (Method method : {Method::kMsi, Method::kOfi, Method::kDdi}) {  // as the paper's Figure 5
        const auto slot = static_cast<std::size_t>(std::find(kPaperMethods.begin(), kPaperMethods.end(), method) -
                                                   kPaperMethods.begin());
        SvgSeries ours, theirs;
        ours.label = method_label(method) + " simulated";
        ours.color = palette(colour + 1);
        ours.markers = true;
        theirs.label = method_label(method) + " paper";
        theirs.color = ours.color;
        theirs.markers = true;
        theirs.hollow = true;
        theirs.dash = "4 3";
        std::vector<std::pair<double, std::pair<double, double>>> points;
        for (const auto& c : r.motion) {
          if (c.sensor != sensor || (c.experiment > 4) != (range == 1)) continue;
          const auto* e = paper.find_experiment(c.experiment);
          const auto* p = paper.find_motion(sensor, c.experiment);
          const double t = e ? e->effective_s : c.duration_s;
          points.push_back({t, {c.methods[slot].n ? c.methods[slot].rms * 100 : NAN, p ? p->rms_m[slot] * 100 : NAN}});
        }
        std::sort(points.begin(), points.end());
        for (const auto& [t, v] : points) {
          ours.x.push_back(t);
          ours.y.push_back(v.first);
          theirs.x.push_back(t);
          theirs.y.push_back(v.second);
        }
        plot.add(std::move(theirs));
        plot.add(std::move(ours));
        ++colour;
      }
      out << plot.render(420, 300);  // three to a row
    }
  }
  out << "</div>\n";
  return out.str();
}

// Figure 7: displacement profiles of every method for the first traced segments.
std::string figure7(const std::vector<ProfileTrace>& traces, std::size_t per_cell) {
  std::ostringstream out;
  out << "<div class=\"grid\">\n";
  std::map<std::pair<std::string, int>, std::size_t> shown;
  for (const auto& t : traces) {
    auto& n = shown[{t.sensor, t.experiment}];
    if (n++ >= per_cell) continue;
    SvgPlot plot(upper(t.sensor) + " experiment " + std::to_string(t.experiment) + ", stroke " +
                     format_number(t.distance_m * 100, 3) + " cm",
                 {"time since segment start (s)", false}, {"displacement (cm)", false});
    SvgSeries truth;
    truth.label = "ground truth";
    truth.color = "#000000";
    truth.dash = "2 2";
    for (std::size_t k = 0; k < t.truth.size(); ++k) {
      truth.x.push_back(static_cast<double>(k) / t.fs);
      truth.y.push_back(t.truth[k] * 100);
    }
    plot.add(std::move(truth));
    for (std::size_t m = 0; m < kPaperMethods.size(); ++m) {
      if (t.profiles[m].empty()) continue;
      SvgSeries s;
      s.label = method_label(kPaperMethods[m]);
      s.color = palette(m);
      for (std::size_t k = 0; k < t.profiles[m].size(); ++k) {
        s.x.push_back(static_cast<double>(k) / t.fs);
        s.y.push_back(t.profiles[m][k] * 100);
      }
      plot.add(std::move(s));
    }
    out << plot.render(420, 300);  // three to a row
  }
  out << "</div>\n";
  return out.str();
}

// Figure 8: mean acceleration in the motion direction ±2σ, per experiment, all sensors overlaid.
std::string figure8(const Reproduction& r) {
  std::ostringstream out;
  out << "<div class=\"grid\">\n";
  for (int experiment : r.options.experiments) {
    SvgPlot plot("Experiment " + std::to_string(experiment) + ": mean acceleration ±2σ",
                 {"time since segment start (s)", false}, {"acceleration in motion direction (m/s²)", false});
    bool any = false;
    for (const auto& e : r.envelopes) {
      if (e.experiment != experiment) continue;
      plot.add(envelope_series(upper(e.sensor) + " (" + std::to_string(e.segments) + " strokes)",
                               palette(sensor_colour(e.sensor)), e.fs, e.mean, e.sd));
      any = true;
    }
    if (any) out << plot.render(420, 280);
  }
  out << "</div>\n";
  return out.str();
}

// Markdown tables → HTML: the Markdown is the single source of the table content.
std::string markdown_to_html_tables(const std::string& md) {
  std::ostringstream out;
  std::istringstream in(md);
  std::string line;
  bool in_table = false, header = false;
  auto cells = [](const std::string& row) {
    std::vector<std::string> c;
    std::string cur;
    for (std::size_t i = 1; i < row.size(); ++i) {
      if (row[i] == '|') {
        c.push_back(cur);
        cur.clear();
      } else {
        cur += row[i];
      }
    }
    for (auto& x : c) {
      while (!x.empty() && x.front() == ' ') x.erase(x.begin());
      while (!x.empty() && x.back() == ' ') x.pop_back();
    }
    return c;
  };
  auto inline_md = [](const std::string& text) {
    std::string s = xml_escape(text), o;
    bool code = false, em = false;
    for (char c : s) {
      if (c == '`') {
        o += code ? "</code>" : "<code>";
        code = !code;
      } else if (c == '*') {
        o += em ? "</em>" : "<em>";
        em = !em;
      } else {
        o += c;
      }
    }
    if (code) o += "</code>";
    if (em) o += "</em>";
    return o;
  };
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] == '|') {
      if (line.rfind("|---", 0) == 0) continue;
      if (!in_table) {
        out << "<table>\n";
        in_table = true;
        header = true;
      }
      out << "<tr>";
      bool first = true;
      for (const auto& c : cells(line)) {
        out << (header ? "<th" : "<td") << (first ? " class=\"l\"" : "") << '>' << inline_md(c)
            << (header ? "</th>" : "</td>");
        first = false;
      }
      out << "</tr>\n";
      header = false;
      continue;
    }
    if (in_table) {
      out << "</table>\n";
      in_table = false;
    }
    if (line.rfind("### ", 0) == 0)
      out << "<h3>" << inline_md(line.substr(4)) << "</h3>\n";
    else if (line.rfind("## ", 0) == 0)
      out << "<h3>" << inline_md(line.substr(3)) << "</h3>\n";
    else if (line.rfind("- ", 0) == 0)
      out << "<p class=\"note\">• " << inline_md(line.substr(2)) << "</p>\n";
    else if (!line.empty())
      out << "<p class=\"note\">" << inline_md(line) << "</p>\n";
  }
  if (in_table) out << "</table>\n";
  return out.str();
}

// The header: what was run, on what (emulated) devices and sensors, with which settings, by which
// software, when; there is no input file (the simulator is the source).
std::string reproduction_header(const Reproduction& r) {
  std::ostringstream h;
  auto row = [&h](const std::string& key, const std::string& html) {
    h << "<tr><th class=\"l\">" << xml_escape(key) << "</th><td class=\"l\">" << html << "</td></tr>\n";
  };
  h << "<table class=\"meta\">\n";
  row("study",
      "Alvarez, Álvarez &amp; López, <em>Accelerometry-Based Distance Estimation for Ambulatory Human Motion "
      "Analysis</em>, Sensors 2018: static tests (§4.1) and Table 2's eight motion experiments (§4.2)");
  row("input",
      "none: simulated motion (core/sim) through emulated devices, real drivers in simulated time, "
      "calibration (TRIAD), segmentation and the estimators; the paper's values from its Tables 2, 5, "
      "A1–A7 (tests/data/paper)");
  std::string devices;
  for (const auto& d : describe_sensors(r.options)) {
    devices += (devices.empty() ? "" : "<br>") + upper(d.id) + ": " + xml_escape(d.driver) + " emulator" +
               (d.emulator_model.empty() ? "" : " <code>" + xml_escape(d.emulator_model) + "</code>") + ", stream *" +
               xml_escape(d.stream) + " at " + format_number(d.rate_hz) + " Hz; sensor " + xml_escape(d.sensor.model) +
               ", ±" + format_number(d.sensor.range, 3) + " m/s², bandwidth " +
               format_number(d.sensor.bandwidth_hz, 3) + " Hz, noise " +
               format_number(d.sensor.noise_density / 9.80665 * 1e6, 3) + " µg/√Hz";
  }
  row("devices and sensors", devices);
  std::string experiments;
  for (int e : r.options.experiments) experiments += (experiments.empty() ? "" : ", ") + std::to_string(e);
  row("configuration", "sensor profile <code>" + xml_escape(r.options.profile) + "</code>, seed " +
                           std::to_string(r.options.seed) + ", " + std::to_string(r.options.repetitions) +
                           " strokes per experiment and sensor (experiments " + experiments +
                           "); static: " + format_number(r.options.static_duration_s) + " s of rest per sensor in " +
                           std::to_string(r.options.static_recordings) + " independently calibrated recordings");
  row("software", "gaitd " + xml_escape(kRelease) + " (<code>gaitctl reproduce --paper</code>), " + utc_now() + ", " +
                      format_number(r.wall_seconds, 3) + " s wall time");
  row("reading guide",
      "docs/REPORT.md; the differences from the paper and why: docs/VALIDATION.md. RMS is the "
      "ordinary root mean square (the paper's Eq. 3 has a misplaced 1/M).");
  h << "</table>\n";
  return h.str();
}

}  // namespace

std::string render_reproduction_report(const Reproduction& r, const PaperTables& paper) {
  std::ostringstream html;
  html << html_head("gaitd: reproduction of Alvarez, Álvarez & López (2018), accelerometry-based distance estimation");
  html << reproduction_header(r);
  if (!r.statics.empty()) {
    html << "<h2>Figure 4 analogue: static error growth</h2>\n<p class=\"note\">Filled markers: simulated; hollow: "
            "Table A1; solid line: RMS² = a·t³ fitted on τ = 0.2–1.6 s; dashed: the analytic noise model "
            "(core/sim/paper_fit.hpp).</p>\n"
         << figure4(r, paper);
  }
  if (!r.motion.empty()) {
    html << "<h2>Figure 5 analogue: motion error vs integration time</h2>\n<p class=\"note\">Filled: simulated; "
            "hollow/dashed: Tables A2–A7. Experiments 1–4 (4 cm) left, 5–8 (40 cm) right.</p>\n<p class=\"note\">"
         << xml_escape(kLargeRangeNote) << "</p>\n"
         << figure5(r, paper);
    html << "<h2>Figure 7 analogue: displacement profiles per segment</h2>\n<p class=\"note\">Every method's "
            "displacement d(t) over the segment, with the simulator's ground truth (dashed black).</p>\n"
         << figure7(r.traces, 1);
    html << "<h2>Figure 8 analogue: mean acceleration profiles ±2σ</h2>\n<p class=\"note\">Motion-direction "
            "acceleration averaged over the strokes, aligned on the segment start; band = ±2 standard "
            "deviations.</p>\n"
         << figure8(r);
  }
  html << "<h2>Tables</h2>\n" << markdown_to_html_tables(markdown_tables(r, paper));
  html << "</body></html>\n";
  return html.str();
}

}  // namespace gaitd::study
