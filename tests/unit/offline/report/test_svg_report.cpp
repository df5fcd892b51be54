// The SVG charts and the analysis report: structure a browser needs to draw (the chromium rendering
// itself is tests/system/report; the reproduction report is tests/unit/study).
#include <gtest/gtest.h>
#include <cstdlib>

#include "daemon/offline/report.hpp"
#include "daemon/offline/svg_plot.hpp"
#include "gaitd_version.hpp"

namespace gaitd::offline {
namespace {

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

TEST(SvgPlot, DrawsAxesLabelsLinesMarkersBandsAndLegend) {
  SvgPlot plot("RMS <growth>", {"time (s)", true}, {"RMS (mm)", true});
  SvgSeries a;
  a.label = "CMS";
  a.x = {0.1, 0.2, 0.4, 0.8};
  a.y = {0.01, 0.05, 0.15, 0.46};
  a.markers = true;
  plot.add(a);
  SvgSeries band;
  band.label = "mean ± 2σ";
  band.x = {0.1, 0.2};
  band.y = {0.02, 0.03};
  band.lo = {0.01, 0.02};
  band.hi = {0.03, 0.04};
  plot.add(band);
  const std::string svg = plot.render();
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_NE(svg.find("RMS &lt;growth&gt;"), std::string::npos);  // escaped title
  EXPECT_NE(svg.find(">time (s)</text>"), std::string::npos);
  EXPECT_NE(svg.find(">RMS (mm)</text>"), std::string::npos);
  EXPECT_EQ(count(svg, "class=\"marker\""), 4u);
  EXPECT_EQ(count(svg, "class=\"band\""), 1u);
  EXPECT_EQ(count(svg, "class=\"line\""), 2u);
  EXPECT_NE(svg.find(">CMS</text>"), std::string::npos);
  // Log axis: decade ticks 0.1 and 1 on x.
  EXPECT_NE(svg.find(">0.1</text>"), std::string::npos);
  EXPECT_NE(svg.find(">1</text>"), std::string::npos);
}

TEST(SvgPlot, SkipsUnusablePointsAndSurvivesEmptyInput) {
  SvgPlot plot("empty", {"x (s)", true}, {"y (m)", false});
  EXPECT_TRUE(plot.empty());
  SvgSeries s;
  s.x = {-1.0, 0.0, NAN, 1.0};
  s.y = {1.0, 2.0, 3.0, NAN};
  s.markers = true;
  plot.add(s);
  EXPECT_TRUE(plot.empty());  // no point has a positive finite x and a finite y
  const std::string svg = plot.render();
  EXPECT_EQ(count(svg, "class=\"marker\""), 0u);
  EXPECT_EQ(svg.find("nan"), std::string::npos);
  EXPECT_EQ(svg.find("inf"), std::string::npos);
}

AnalyzedSegment analyzed(const std::string& stream, std::uint32_t n, double msi_cm, bool valid) {
  AnalyzedSegment s;
  s.stream = stream;
  s.fs = 100;
  s.result.segment = n;
  s.result.t_start = 2.0 * n;
  s.result.duration = 0.5;
  s.result.samples = 51;
  s.result.valid = valid;
  if (!valid) s.result.quality = core::kQualitySaturated;
  for (core::Method m : {core::Method::kCms, core::Method::kLra, core::Method::kMsi}) {
    auto& e = s.result.estimates[static_cast<std::size_t>(m)];
    e.present = true;
    e.distance = (m == core::Method::kCms ? 2 * msi_cm : msi_cm) / 100.0;
    e.noise = 0.001;
  }
  s.acc.assign(51, core::Vec3::Zero());
  for (auto m : {core::Method::kCms, core::Method::kLra, core::Method::kMsi})
    s.profiles[static_cast<std::size_t>(m)].assign(51, core::Vec3(0, 0, msi_cm / 100.0));
  return s;
}

TEST(Report, AnalysisReportDescribesItselfAndSummarisesEachStream) {
  std::vector<AnalyzedSegment> segments = {analyzed("dev-1/acc", 1, 4.0, true), analyzed("dev-1/acc", 2, -2.0, true),
                                           analyzed("dev-1/acc", 3, 3.0, true), analyzed("dev-1/acc", 4, 50.0, false)};
  AnalysisReportInfo info;
  info.input = "trial<1>.gaitcap";
  info.config_source = "the capture's metadata";
  info.pipeline_toml = "[pipeline]\nprimary = \"msi\"\n";
  core::StreamInfo stream;
  stream.name = "dev-1/acc";
  stream.device = "dev-1";
  stream.driver = "xsens-mti";
  stream.firmware = "2.8.1";
  stream.accel.model = "ADXL206";
  stream.accel.rate_hz = 120;
  stream.accel.range = 49.0;
  info.streams = {stream};
  info.recording_name = "subject01";
  info.recording_start = "2026-05-01T12:00:00Z";
  info.recording_host = "labpc";
  info.recording_release = "0.1.0";
  info.generated = "2026-05-02T08:00:00Z";
  info.max_profile_segments = 2;
  const std::string html = render_analysis_report(segments, info);
  for (const char* needle :
       {"trial&lt;1&gt;.gaitcap", "subject01, started 2026-05-01T12:00:00Z on labpc by gaitd 0.1.0",
        "dev-1: xsens-mti, firmware 2.8.1", "ADXL206", "<td>120</td>", "±49", "primary MSI", "axis z",
        "segmentation motion", "from the capture's metadata", "on 2026-05-02T08:00:00Z",
        "The full [pipeline] configuration", "primary = &quot;msi&quot;",
        // Only the first K segments are plotted, and the page says so.
        "The first 2 of 4 segments are drawn", "LRA is not drawn: it equals MSI",
        // The flags legend, and the invalid segment marked.
        "<code>saturated</code>", "invalid: do not use", "saturated (invalid)", "4 segments, 3 valid"})
    EXPECT_NE(html.find(needle), std::string::npos) << needle;
  EXPECT_NE(html.find("gaitd " + std::string(kRelease) + " (<code>gaitctl analyze</code>)"), std::string::npos);
  // Mean ± SD over the valid segments (4, −2, 3 cm): mean 1.667, sample SD 3.215; |d|: 3 ± 1.
  EXPECT_NE(html.find("<td class=\"l\">MSI</td><td>3</td><td>1.667 ± 3.21</td><td>3 ± 1</td>"), std::string::npos);
  EXPECT_NE(html.find("<td class=\"l\">CMS</td><td>3</td><td>3.333 ± 6.43</td><td>6 ± 2</td>"), std::string::npos);
  EXPECT_NE(html.find("LRA (= MSI)"), std::string::npos);
  // Profiles: two plots drawn, plus the distance and envelope plots; LRA in none of them.
  EXPECT_EQ(count(html, "<svg"), 4u);
  EXPECT_EQ(count(html, ">LRA</text>"), 0u);
  EXPECT_EQ(count(html, "Segment 3 at"), 0u);
  EXPECT_EQ(html.find("<script"), std::string::npos);
}

// The pixel points of every line path in `svg`, in order. (Parsed by hand: GCC 12 at -O1 with the
// sanitizers warns maybe-uninitialized inside <regex>'s iterator machinery.)
std::vector<std::vector<std::pair<double, double>>> line_paths(const std::string& svg) {
  std::vector<std::vector<std::pair<double, double>>> paths;
  const std::string open = "class=\"line\" d=\"";
  for (std::size_t at = svg.find(open); at != std::string::npos; at = svg.find(open, at)) {
    at += open.size();
    const std::size_t end = svg.find('"', at);
    const std::string d = svg.substr(at, end - at);
    std::vector<std::pair<double, double>> points;
    for (std::size_t i = d.find_first_of("ML"); i != std::string::npos; i = d.find_first_of("ML", i + 1)) {
      char* rest = nullptr;
      const double x = std::strtod(d.c_str() + i + 1, &rest);
      const double y = std::strtod(rest + 1, nullptr);  // after the comma
      points.emplace_back(x, y);
    }
    paths.push_back(std::move(points));
    at = end;
  }
  return paths;
}

TEST(SvgPlot, EqualScaleKeepsAPathsShape) {
  // A 1 m × 1 m square in a wide plot: drawn square only with one scale on both axes.
  for (bool equal : {false, true}) {
    SvgPlot plot("square", {"east (m)", false}, {"north (m)", false});
    plot.set_equal_scale(equal);
    SvgSeries square;
    square.x = {0, 1, 1, 0, 0};
    square.y = {0, 0, 1, 1, 0};
    plot.add(square);
    const auto paths = line_paths(plot.render(640, 300));
    ASSERT_EQ(paths.size(), 1u);
    const double w = paths[0][1].first - paths[0][0].first, h = paths[0][1].second - paths[0][2].second;
    if (equal)
      EXPECT_NEAR(w, h, 0.2) << "one metre as long across as up";
    else
      EXPECT_GT(w, 1.5 * h) << "the test can tell";
  }
}

AnalyzedSegment stride(std::uint32_t segment, std::uint32_t bout, std::uint32_t number, core::Vec3 vector,
                       double turn, bool valid) {
  AnalyzedSegment s;
  s.stream = "mti-1/acc";
  s.fs = 100;
  s.result.segment = segment;
  s.result.t_start = 1.0 * segment;
  s.result.duration = 1.0;
  s.result.samples = 101;
  s.result.axis = core::Axis::kTravel;
  s.result.valid = valid;
  if (!valid) s.result.quality = core::kQualityTooLong;
  s.result.attitude_tracked = true;
  s.result.turn = turn;
  s.result.travel = core::Vec3(vector.x(), vector.y(), 0).normalized();
  auto& e = s.result.estimates[static_cast<std::size_t>(core::Method::kMsi)];
  e.present = true;
  e.vector = vector;
  e.distance = std::hypot(vector.x(), vector.y());
  auto& st = s.result.stride;
  st.present = true;
  st.length = e.distance;
  st.time = 1.0;
  st.turn = turn;
  st.vertical = vector.z();
  st.clearance = 0.12;
  st.speed = st.length;
  st.bout = bout;
  st.number = number;
  return s;
}

TEST(Report, AnalysisReportShowsStridesBoutsAndTheirPaths) {
  // Bout 1: two strides north, the second turning a quarter left; bout 2: one stride west, not ended.
  std::vector<AnalyzedSegment> segments = {stride(1, 1, 1, {1.2, 0, 0.01}, -1e-5, true),
                                           stride(2, 1, 2, {1.0, 0, -0.01}, 1.5707963, true),
                                           stride(3, 2, 1, {0, 1.1, 0}, 0, true),
                                           stride(4, 2, 2, {0, 0.3, 0}, 0, false)};
  AnalysisReportInfo info;
  info.input = "walk.gaitcap";
  info.pipeline.segmentation.mode = core::SegmentationMode::kGait;
  info.pipeline.axis = core::Axis::kTravel;
  AnalyzedBout bout;
  bout.stream = "mti-1/acc";
  bout.result.bout = 1;
  bout.result.strides = 2;
  bout.result.valid_strides = 2;
  bout.result.t_start = 1;
  bout.result.t_end = 3;
  bout.result.distance = 2.2;
  bout.result.cadence = 120;
  bout.result.stride_length = 1.1;
  bout.result.stride_time = 1;
  bout.result.speed = 1.1;
  info.bouts = {bout};
  const std::string html = render_analysis_report(segments, info);
  for (const char* needle :
       {"axis travel", "segmentation gait", "<h3>Strides</h3>", "4 strides, 3 valid",
        // Lengths 1.2, 1.0, 1.1 m over the valid strides; turn 0, 90, 0°.
        "<td>3</td><td>1.1 ± 0.1</td>", "<td>30 ± 52</td>",
        "<tr><td>1</td><td>2</td><td>2</td><td>1.000</td><td>2.00</td><td>2.200</td><td>120.0</td><td>1.100</td>",
        "Bout 2 (2 strides) had not ended when the input did", "Strides seen from above, chained",
        "Strides seen from the side", "<h3>Stride table</h3>",
        "<td>2</td><td>1</td><td>2</td><td>2.000</td><td>1.000</td><td>1.000</td><td>1.000</td><td>90.0</td>",
        "too_long (invalid)"})
    EXPECT_NE(html.find(needle), std::string::npos) << needle;
  EXPECT_EQ(html.find("<td>-0.0</td>"), std::string::npos) << "a straight stride turns 0.0";
  // From above, each stride starts where the one before ended (chained end to end).
  const auto top = html.find("Strides seen from above");
  const auto paths = line_paths(html.substr(top, html.find("</svg>", top) - top));
  ASSERT_EQ(paths.size(), 4u);
  for (std::size_t i = 1; i < paths.size(); ++i) {
    EXPECT_NEAR(paths[i].front().first, paths[i - 1].back().first, 0.11) << i;
    EXPECT_NEAR(paths[i].front().second, paths[i - 1].back().second, 0.11) << i;
  }
  // East across, north up, one scale: bout 1 goes 2.2 m up, then bout 2 1.1 m left (west).
  EXPECT_LT(paths[2].back().first, paths[2].front().first);
  EXPECT_LT(paths[1].back().second, paths[1].front().second) << "north is up (smaller pixel y)";
  const double north_px = paths[0].front().second - paths[1].back().second;  // 2.2 m
  const double west_px = paths[2].front().first - paths[2].back().first;     // 1.1 m
  EXPECT_NEAR(north_px / west_px, 2.0, 0.02) << "one scale on both axes";
  // A motion-mode stream has no stride section.
  for (auto& s : segments) s.result.stride.present = false;
  EXPECT_EQ(render_analysis_report(segments, info).find("<h3>Strides</h3>"), std::string::npos);
}

}  // namespace
}  // namespace gaitd::offline
