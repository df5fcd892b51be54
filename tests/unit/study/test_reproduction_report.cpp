// The paper reproduction's outputs: the HTML report (structure a browser needs to draw; the
// chromium rendering itself is tests/system/report) and the Markdown tables.
#include <gtest/gtest.h>
#include <cctype>

#include "daemon/study/reproduction_report.hpp"
#include "daemon/study/tables.hpp"
#include "gaitd_version.hpp"

namespace gaitd::study {
namespace {

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

// Whether `text` holds an ISO-8601 UTC time 20YY-MM-DDThh:mm:ssZ (by hand, not <regex>: see line_paths).
bool has_utc_time(const std::string& text) {
  const std::string shape = "20dd-dd-ddTdd:dd:ddZ";
  for (std::size_t at = 0; at + shape.size() <= text.size(); ++at) {
    bool match = true;
    for (std::size_t k = 0; k < shape.size() && match; ++k)
      match = shape[k] == 'd' ? std::isdigit(static_cast<unsigned char>(text[at + k])) != 0 : text[at + k] == shape[k];
    if (match) return true;
  }
  return false;
}

Reproduction small_result() {
  Reproduction r;
  r.options.sensors = {"ls"};
  r.options.experiments = {7};
  for (double t : {0.2, 0.4, 0.8, 1.6}) {
    StaticCell c;
    c.sensor = "ls";
    c.window_s = t;
    c.windows = 10;
    for (std::size_t m = 0; m < 5; ++m) {
      c.methods[m] = ErrorStats::of({1e-4 * t * t, -1e-4 * t * t});
      c.model[m] = 1e-4 * t * t;
    }
    r.statics.push_back(c);
  }
  MotionCell m;
  m.sensor = "ls";
  m.experiment = 7;
  m.distance_m = 0.4;
  m.matched = 2;
  m.strokes = 2;
  m.saturated = 2;
  m.invalid = 2;
  for (auto& s : m.methods) s = ErrorStats::of({0.01, 0.012});
  m.methods[3] = ErrorStats{};  // OFI is not published on invalid (saturated) segments
  r.motion.push_back(m);
  ProfileTrace t;
  t.sensor = "ls";
  t.experiment = 7;
  t.fs = 10;
  t.distance_m = 0.4;
  t.truth = {0, 0.1, 0.3, 0.4};
  for (auto& p : t.profiles) p = {0, 0.1, 0.25, 0.41};
  r.traces.push_back(t);
  AccelEnvelope e;
  e.sensor = "ls";
  e.experiment = 7;
  e.fs = 10;
  e.mean = {0, 5, 0, -5, 0};
  e.sd = {0.1, 0.2, 0.1, 0.2, 0.1};
  e.segments = 2;
  r.envelopes.push_back(e);
  return r;
}

TEST(Report, ReproductionReportIsSelfContainedWithEveryFigureAndTable) {
  auto paper = load_paper_tables();
  ASSERT_TRUE(paper) << paper.error().message;
  const std::string html = render_reproduction_report(small_result(), *paper);
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
  for (const char* figure : {"Figure 4", "Figure 5", "Figure 7", "Figure 8", "Tables"})
    EXPECT_NE(html.find(figure), std::string::npos) << figure;
  EXPECT_EQ(count(html, "<svg"), 5u + 2u + 1u + 1u);  // 5 static methods, 2 ranges, 1 trace, 1 envelope
  EXPECT_GE(count(html, "<table>"), 3u);
  EXPECT_NE(html.find("integration time τ (s)"), std::string::npos);
  EXPECT_NE(html.find("acceleration in motion direction (m/s²)"), std::string::npos);
  // No external resources, no scripts.
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("http://www.w3.org/2000/svg"), html.find("http"));
  EXPECT_EQ(count(html, "src="), 0u);
  // The paper's LS value at 0.8 s for CMS (0.5338 mm) appears next to ours.
  EXPECT_NE(html.find("0.5338"), std::string::npos);
  // A self-describing header: the software, the emulated device and its sensor, the settings.
  EXPECT_NE(html.find("gaitd " + std::string(kRelease)), std::string::npos);
  EXPECT_NE(html.find("LS: shimmer3 emulator, stream */accel_ln at 512 Hz; sensor KXRB5-2042"), std::string::npos);
  EXPECT_NE(html.find("sensor profile <code>paper-fit</code>, seed 1"), std::string::npos);
  EXPECT_TRUE(has_utc_time(html)) << "the date";
  // Why the 40 cm errors are below the paper's, on the page.
  EXPECT_NE(html.find("Why the 40 cm errors (Experiments 5–8) are far below the paper's"), std::string::npos);
}

TEST(Report, MarkdownTablesCarryPaperValuesRatiosAndFlags) {
  auto paper = load_paper_tables();
  ASSERT_TRUE(paper);
  const std::string md = markdown_tables(small_result(), *paper);
  EXPECT_NE(md.find("| ls | 7 | 40 |"), std::string::npos);
  EXPECT_NE(md.find("| saturated | bandwidth | invalid |"), std::string::npos);
  EXPECT_NE(md.find(" 2 | 0 | 2 |\n"), std::string::npos);  // saturated, bandwidth, invalid
  // A method with no published estimate is not an RMS of 0 (which reads as perfect).
  EXPECT_NE(md.find("| none published (2 invalid) / 0.73 |"), std::string::npos) << md;
  EXPECT_EQ(md.find("| 0 / 0.73 (0) |"), std::string::npos);
  EXPECT_NE(md.find("Why the 40 cm errors"), std::string::npos);
  EXPECT_NE(md.find("15.6"), std::string::npos);  // Table 5 LS max, experiment 7
}

}  // namespace
}  // namespace gaitd::study
