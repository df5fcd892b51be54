#pragma once
// A small self-contained SVG chart for the HTML reports: linear or logarithmic axes with ticks and
// labelled units, line and marker series, shaded bands (mean ± 2σ), and a legend. Output is a
// standalone <svg> element (no scripts, no external resources).
#include <string>
#include <vector>

namespace gaitd::offline {

struct SvgSeries {
  std::string label;  // legend text ("" = not in the legend)
  std::string color = "#1f77b4";
  std::vector<double> x, y;
  bool line = true;
  bool markers = false;
  bool hollow = false;         // hollow markers (the paper's values)
  std::string dash;            // stroke-dasharray, e.g. "4 3"
  std::vector<double> lo, hi;  // if set (same size as x): a shaded band between them
};

struct SvgAxis {
  std::string label;  // with its unit, e.g. "integration time (s)"
  bool log = false;
};

class SvgPlot {
 public:
  SvgPlot(std::string title, SvgAxis x, SvgAxis y) : title_(std::move(title)), x_(std::move(x)), y_(std::move(y)) {}
  void add(SvgSeries series) { series_.push_back(std::move(series)); }
  // Linear axes with one scale (a metre as long across as up): a path seen from above keeps its
  // shape. The axis with room to spare is widened about its middle.
  void set_equal_scale(bool on) { equal_scale_ = on; }
  bool empty() const;
  // Non-finite points (and non-positive ones on a log axis) are skipped.
  std::string render(int width = 440, int height = 300) const;

 private:
  std::string title_;
  SvgAxis x_, y_;
  std::vector<SvgSeries> series_;
  bool equal_scale_ = false;
};

// Escapes text for HTML/SVG content and attributes.
std::string xml_escape(const std::string& text);

// A qualitative palette (colour-blind friendly, Okabe–Ito).
const std::string& palette(std::size_t index);

// A band of mean ± 2·sd around the mean, sampled at fs from t = 0 (the envelope plots of both reports).
SvgSeries envelope_series(const std::string& label, const std::string& colour, double fs,
                          const std::vector<double>& mean, const std::vector<double>& sd);

}  // namespace gaitd::offline
