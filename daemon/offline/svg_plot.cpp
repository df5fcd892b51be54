#include "daemon/offline/svg_plot.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

namespace gaitd::offline {
namespace {

std::string num(double v) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(1) << v;
  return os.str();
}

std::string tick_text(double v) {
  std::ostringstream os;
  os << std::setprecision(3) << v;
  return os.str();
}

bool usable(double v, bool log) {
  return std::isfinite(v) && (!log || v > 0.0);
}

struct Scale {
  double lo = 0.0, hi = 1.0;
  bool log = false;
  double a = 0.0, b = 1.0;  // pixel = a + b·(value or log10 value)
  double map(double v) const { return a + b * (log ? std::log10(v) : v); }
};

// "Nice" linear ticks (1, 2, 5 × 10^k) covering [lo, hi].
std::vector<double> linear_ticks(double& lo, double& hi) {
  if (!(hi > lo)) {
    const double pad = lo == 0.0 ? 1.0 : std::abs(lo) * 0.1;
    lo -= pad;
    hi += pad;
  }
  const double raw = (hi - lo) / 5.0;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double f : {1.0, 2.0, 5.0, 10.0})
    if (f * mag >= raw) {
      step = f * mag;
      break;
    }
  lo = std::floor(lo / step) * step;
  hi = std::ceil(hi / step) * step;
  std::vector<double> ticks;
  for (double t = lo; t <= hi + step * 1e-6; t += step) ticks.push_back(std::abs(t) < step * 1e-9 ? 0.0 : t);
  return ticks;
}

std::vector<double> log_ticks(double& lo, double& hi) {
  if (!(hi > lo)) {
    lo /= 2.0;
    hi *= 2.0;
  }
  lo = std::pow(10.0, std::floor(std::log10(lo)));
  hi = std::pow(10.0, std::ceil(std::log10(hi)));
  std::vector<double> ticks;
  const int decades = static_cast<int>(std::lround(std::log10(hi / lo)));
  for (double t = lo; t <= hi * 1.0001; t *= 10.0) {
    ticks.push_back(t);
    if (decades <= 2 && t * 2 < hi) ticks.push_back(t * 2);
    if (decades <= 2 && t * 5 < hi) ticks.push_back(t * 5);
  }
  std::sort(ticks.begin(), ticks.end());
  return ticks;
}

}  // namespace

const std::string& palette(std::size_t index) {
  static const std::array<std::string, 8> colours = {"#0072B2", "#D55E00", "#009E73", "#CC79A7",
                                                     "#E69F00", "#56B4E9", "#000000", "#F0E442"};
  return colours[index % colours.size()];
}

std::string xml_escape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

namespace {
// Characters, not bytes ('σ', '±' and '²' are one column each).
std::size_t text_columns(const std::string& text) {
  return static_cast<std::size_t>(
      std::count_if(text.begin(), text.end(), [](char c) { return (static_cast<unsigned char>(c) & 0xC0) != 0x80; }));
}
}  // namespace

bool SvgPlot::empty() const {
  for (const auto& s : series_)
    for (std::size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i)
      if (usable(s.x[i], x_.log) && usable(s.y[i], y_.log)) return false;
  return true;
}

std::string SvgPlot::render(int width, int height) const {
  constexpr double kLeft = 64, kRight = 12, kTop = 28, kBottom = 46;
  // The legend flows in rows under the plot (a column of six entries doubled a panel's height):
  // each entry is its symbol and its label (about 6.6 px per character at font-size 11) and a gap.
  std::vector<std::pair<double, double>> legend_at;  // per series: x, y (unused for unlabelled ones)
  double legend_h = 0.0;
  {
    double lx = kLeft, ly = height + 4.0;
    bool any = false;
    for (const auto& s : series_) {
      const double w = 44.0 + 6.6 * static_cast<double>(text_columns(s.label));
      if (!s.label.empty() && any && lx + w > width - kRight) {
        lx = kLeft;
        ly += 16.0;
      }
      legend_at.emplace_back(lx, ly);
      if (s.label.empty()) continue;
      any = true;
      lx += w;
    }
    if (any) legend_h = ly - (height + 4.0) + 16.0;
  }
  const double plot_h = height - kTop - kBottom;
  const double total_h = height + legend_h + 6;

  double xlo = std::numeric_limits<double>::infinity(), xhi = -xlo, ylo = xlo, yhi = -xlo;
  for (const auto& s : series_) {
    for (std::size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) {
      if (!usable(s.x[i], x_.log)) continue;
      auto take_y = [&](double v) {
        if (!usable(v, y_.log)) return;
        ylo = std::min(ylo, v);
        yhi = std::max(yhi, v);
      };
      if (!usable(s.y[i], y_.log) && s.lo.empty()) continue;
      xlo = std::min(xlo, s.x[i]);
      xhi = std::max(xhi, s.x[i]);
      take_y(s.y[i]);
      if (i < s.lo.size()) take_y(s.lo[i]);
      if (i < s.hi.size()) take_y(s.hi[i]);
    }
  }
  if (!std::isfinite(xlo)) {
    xlo = x_.log ? 0.1 : 0.0;
    xhi = x_.log ? 10.0 : 1.0;
    ylo = y_.log ? 0.1 : 0.0;
    yhi = y_.log ? 10.0 : 1.0;
  }
  auto xticks = x_.log ? log_ticks(xlo, xhi) : linear_ticks(xlo, xhi);
  auto yticks = y_.log ? log_ticks(ylo, yhi) : linear_ticks(ylo, yhi);
  if (equal_scale_ && !x_.log && !y_.log) {
    // Units per pixel made equal by widening the other axis about its middle; its ticks are the
    // nice ones of the wider range that fall inside it.
    const double plot_w = width - kLeft - kRight;
    const double unit = std::max((xhi - xlo) / plot_w, (yhi - ylo) / plot_h);
    auto widen = [&](double& lo, double& hi, double pixels, std::vector<double>& ticks) {
      const double mid = 0.5 * (lo + hi), half = 0.5 * unit * pixels;
      if (half <= 0.5 * (hi - lo)) return;
      lo = mid - half;
      hi = mid + half;
      double tlo = lo, thi = hi;
      ticks.clear();
      for (double t : linear_ticks(tlo, thi))
        if (t >= lo - 1e-12 && t <= hi + 1e-12) ticks.push_back(t);
    };
    widen(xlo, xhi, plot_w, xticks);
    widen(ylo, yhi, plot_h, yticks);
  }
  Scale sx, sy;
  sx.log = x_.log;
  sy.log = y_.log;
  auto f = [](const Scale& s, double v) { return s.log ? std::log10(v) : v; };
  sx.b = (width - kLeft - kRight) / (f(sx, xhi) - f(sx, xlo));
  sx.a = kLeft - sx.b * f(sx, xlo);
  sy.b = -plot_h / (f(sy, yhi) - f(sy, ylo));
  sy.a = kTop + plot_h - sy.b * f(sy, ylo);

  std::ostringstream svg;
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"plot\" width=\"" << width << "\" height=\"" << num(total_h)
      << "\" viewBox=\"0 0 " << width << ' ' << num(total_h) << "\" font-family=\"sans-serif\" font-size=\"11\">\n"
      << "<title>" << xml_escape(title_) << "</title>\n"
      << "<rect x=\"0\" y=\"0\" width=\"" << width << "\" height=\"" << num(total_h) << "\" fill=\"#ffffff\"/>\n"
      << "<text class=\"plot-title\" x=\"" << width / 2 << "\" y=\"16\" text-anchor=\"middle\" font-size=\"13\" "
      << "font-weight=\"bold\">" << xml_escape(title_) << "</text>\n";
  // Grid and ticks.
  svg << "<g class=\"axis x-axis\" stroke=\"#dddddd\">\n";
  for (double t : xticks) {
    const double px = sx.map(t);
    svg << "<line x1=\"" << num(px) << "\" y1=\"" << num(kTop) << "\" x2=\"" << num(px) << "\" y2=\""
        << num(kTop + plot_h) << "\"/>\n";
  }
  svg << "</g>\n<g class=\"axis y-axis\" stroke=\"#dddddd\">\n";
  for (double t : yticks) {
    const double py = sy.map(t);
    svg << "<line x1=\"" << num(kLeft) << "\" y1=\"" << num(py) << "\" x2=\"" << num(width - kRight) << "\" y2=\""
        << num(py) << "\"/>\n";
  }
  svg << "</g>\n<g class=\"ticks\" fill=\"#333333\">\n";
  for (double t : xticks)
    svg << "<text x=\"" << num(sx.map(t)) << "\" y=\"" << num(kTop + plot_h + 14) << "\" text-anchor=\"middle\">"
        << tick_text(t) << "</text>\n";
  for (double t : yticks)
    svg << "<text x=\"" << num(kLeft - 4) << "\" y=\"" << num(sy.map(t) + 4) << "\" text-anchor=\"end\">"
        << tick_text(t) << "</text>\n";
  svg << "</g>\n<rect x=\"" << num(kLeft) << "\" y=\"" << num(kTop) << "\" width=\"" << num(width - kLeft - kRight)
      << "\" height=\"" << num(plot_h) << "\" fill=\"none\" stroke=\"#333333\"/>\n";
  svg << "<text class=\"axis-label x-label\" x=\"" << num(kLeft + (width - kLeft - kRight) / 2) << "\" y=\""
      << num(kTop + plot_h + 32) << "\" text-anchor=\"middle\">" << xml_escape(x_.label) << "</text>\n";
  svg << "<text class=\"axis-label y-label\" transform=\"translate(14," << num(kTop + plot_h / 2)
      << ") rotate(-90)\" text-anchor=\"middle\">" << xml_escape(y_.label) << "</text>\n";

  // Series: bands first, then lines, then markers.
  svg << "<g class=\"series\">\n";
  for (const auto& s : series_) {
    if (s.lo.size() != s.x.size() || s.hi.size() != s.x.size() || s.x.empty()) continue;
    std::ostringstream d;
    bool first = true;
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!usable(s.x[i], x_.log) || !usable(s.hi[i], y_.log)) continue;
      d << (first ? 'M' : 'L') << num(sx.map(s.x[i])) << ',' << num(sy.map(s.hi[i]));
      first = false;
    }
    for (std::size_t i = s.x.size(); i-- > 0;) {
      if (!usable(s.x[i], x_.log) || !usable(s.lo[i], y_.log)) continue;
      d << 'L' << num(sx.map(s.x[i])) << ',' << num(sy.map(s.lo[i]));
    }
    if (!first)
      svg << "<path class=\"band\" d=\"" << d.str() << "Z\" fill=\"" << s.color << "\" fill-opacity=\"0.2\"/>\n";
  }
  for (const auto& s : series_) {
    const std::size_t n = std::min(s.x.size(), s.y.size());
    if (s.line) {
      std::ostringstream d;
      bool pen = false;
      for (std::size_t i = 0; i < n; ++i) {
        if (!usable(s.x[i], x_.log) || !usable(s.y[i], y_.log)) {
          pen = false;
          continue;
        }
        d << (pen ? 'L' : 'M') << num(sx.map(s.x[i])) << ',' << num(sy.map(s.y[i]));
        pen = true;
      }
      if (!d.str().empty())
        svg << "<path class=\"line\" d=\"" << d.str() << "\" fill=\"none\" stroke=\"" << s.color
            << "\" stroke-width=\"1.6\"" << (s.dash.empty() ? "" : " stroke-dasharray=\"" + s.dash + "\"") << "/>\n";
    }
    if (s.markers)
      for (std::size_t i = 0; i < n; ++i) {
        if (!usable(s.x[i], x_.log) || !usable(s.y[i], y_.log)) continue;
        svg << "<circle class=\"marker\" cx=\"" << num(sx.map(s.x[i])) << "\" cy=\"" << num(sy.map(s.y[i]))
            << "\" r=\"3.2\" fill=\"" << (s.hollow ? "#ffffff" : s.color) << "\" stroke=\"" << s.color
            << "\" stroke-width=\"1.4\"/>\n";
      }
  }
  svg << "</g>\n<g class=\"legend\">\n";
  for (std::size_t i = 0; i < series_.size(); ++i) {
    const SvgSeries& s = series_[i];
    if (s.label.empty()) continue;
    const auto [lx, ly] = legend_at[i];
    svg << "<line x1=\"" << num(lx) << "\" y1=\"" << num(ly) << "\" x2=\"" << num(lx + 22) << "\" y2=\"" << num(ly)
        << "\" stroke=\"" << s.color << "\" stroke-width=\"" << (s.line ? "1.6" : "0") << "\""
        << (s.dash.empty() ? "" : " stroke-dasharray=\"" + s.dash + "\"") << "/>\n";
    if (s.markers)
      svg << "<circle cx=\"" << num(lx + 11) << "\" cy=\"" << num(ly) << "\" r=\"3.2\" fill=\""
          << (s.hollow ? "#ffffff" : s.color) << "\" stroke=\"" << s.color << "\"/>\n";
    if (!s.lo.empty())
      svg << "<rect x=\"" << num(lx) << "\" y=\"" << num(ly - 5) << "\" width=\"22\" height=\"10\" fill=\"" << s.color
          << "\" fill-opacity=\"0.2\"/>\n";
    svg << "<text x=\"" << num(lx + 28) << "\" y=\"" << num(ly + 4) << "\">" << xml_escape(s.label) << "</text>\n";
  }
  svg << "</g>\n</svg>\n";
  return svg.str();
}

SvgSeries envelope_series(const std::string& label, const std::string& colour, double fs,
                          const std::vector<double>& mean, const std::vector<double>& sd) {
  SvgSeries s;
  s.label = label;
  s.color = colour;
  for (std::size_t k = 0; k < mean.size(); ++k) {
    s.x.push_back(static_cast<double>(k) / fs);
    s.y.push_back(mean[k]);
    s.lo.push_back(mean[k] - 2 * sd[k]);
    s.hi.push_back(mean[k] + 2 * sd[k]);
  }
  return s;
}

}  // namespace gaitd::offline
