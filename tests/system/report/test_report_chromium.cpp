// The reproduction report rendered by a real browser: headless Chromium (Debian `chromium`) draws
// the HTML of a real (small) reproduction to PNG; the PNG must be non-blank and colourful, and the
// HTML must hold the SVG elements a reader needs. Skips when chromium is not installed.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <gtest/gtest.h>
#include <sstream>

#include "daemon/offline/report.hpp"
#include "daemon/study/reproduction_report.hpp"

namespace gaitd::offline {
namespace {

using study::load_paper_tables;
using study::render_reproduction_report;
using study::reproduce_paper;
using study::ReproduceOptions;

std::string run(const std::string& command, int* status) {
  std::string out;
  FILE* p = popen(command.c_str(), "r");
  if (!p) {
    *status = -1;
    return out;
  }
  char buf[256];
  while (fgets(buf, sizeof buf, p)) out += buf;
  *status = pclose(p);
  return out;
}

// Renders `page` with headless Chromium into `png` (width × height) and returns the PNG's
// statistics: width, height, fraction of non-white pixels, distinct colours (capped at 64).
struct Rendered {
  int width = 0, height = 0, colours = 0;
  double ink = 0.0;
};
Rendered render_in_chromium(const std::filesystem::path& dir, const std::filesystem::path& page, int width,
                            int height) {
  const auto png = dir / (page.stem().string() + ".png");
  std::filesystem::create_directories(dir / "profile");
  const std::string command =
      "chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking "
      "--disable-component-update --disable-sync --user-data-dir=" +
      (dir / "profile").string() + " --screenshot=" + png.string() + " --window-size=" + std::to_string(width) + "," +
      std::to_string(height) + " file://" + page.string() + " >/dev/null 2>&1";
  EXPECT_EQ(std::system(command.c_str()), 0) << command;
  EXPECT_TRUE(std::filesystem::exists(png));
  const char* root = std::getenv("GAITD_SOURCE_DIR");
  int status = 0;
  const std::string stats =
      run("python3 " + std::string(root ? root : ".") + "/tests/system/report/png_stats.py " + png.string(), &status);
  EXPECT_EQ(status, 0) << stats;
  Rendered r;
  std::istringstream in(stats);
  in >> r.width >> r.height >> r.ink >> r.colours;
  return r;
}

TEST(ReportInChromium, RendersNonBlankPlots) {
  if (std::system("command -v chromium >/dev/null 2>&1") != 0) GTEST_SKIP() << "chromium is not installed";
  ReproduceOptions options;
  options.repetitions = 2;
  options.seed = 3;
  options.static_duration_s = 30.0;
  options.windows_s = {0.2, 0.8, 1.6};
  options.experiments = {2, 7};
  auto result = reproduce_paper(options);
  ASSERT_TRUE(result) << result.error().message;
  auto paper = load_paper_tables();
  ASSERT_TRUE(paper);
  const std::string html = render_reproduction_report(*result, *paper);
  // Expected elements: one SVG per figure panel, paths, markers, labelled axes with units.
  EXPECT_GE(std::count(html.begin(), html.end(), '\n'), 100);
  for (const char* needle :
       {"<svg", "class=\"line\"", "class=\"marker\"", "class=\"band\"", "integration time τ (s)",
        "RMS of final displacement (mm)", "displacement (cm)", "acceleration in motion direction (m/s²)", "<table>",
        // The header a lab notebook needs, and the saturated LS OFI cell said, not shown as an RMS of 0.
        "devices and sensors", "KXRB5-2042", "none published", "Why the 40 cm errors"})
    EXPECT_NE(html.find(needle), std::string::npos) << needle;

  const auto dir = std::filesystem::temp_directory_path() / ("gaitd-report-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const auto page = dir / "report.html";
  ASSERT_TRUE(write_report_file(page.string(), html));
  const Rendered r = render_in_chromium(dir, page, 1400, 4000);
  EXPECT_EQ(r.width, 1400);
  EXPECT_EQ(r.height, 4000);
  EXPECT_GT(r.ink, 0.02) << "the page rendered (almost) blank";
  EXPECT_GT(r.colours, 6) << "the plots' colours are missing";
  std::filesystem::remove_all(dir);
}

// As a user makes an analysis report: `gaitctl simulate SIMULATE --output DIR/NAME.gaitcap`, then
// `gaitctl analyze --report DIR/NAME.html`; the page's text ("" when a command failed).
std::string simulated_report(const std::filesystem::path& dir, const std::string& name, const std::string& simulate) {
  const auto capture = dir / (name + ".gaitcap");
  const auto page = dir / (name + ".html");
  const std::string gaitctl = GAITCTL_BINARY;
  const int simulated =
      std::system((gaitctl + " simulate " + simulate + " --output " + capture.string() + " 2>/dev/null").c_str());
  EXPECT_EQ(simulated, 0) << simulate;
  const int analysed = std::system(
      (gaitctl + " analyze " + capture.string() + " --output /dev/null --report " + page.string() + " 2>/dev/null")
          .c_str());
  EXPECT_EQ(analysed, 0);
  if (simulated != 0 || analysed != 0) return "";
  std::ifstream in(page);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// The analysis report of a real capture, as a user makes it: gaitctl simulate, then gaitctl
// analyze --report, drawn by Chromium.
TEST(ReportInChromium, AnalysisReportOfASimulatedCapture) {
  if (std::system("command -v chromium >/dev/null 2>&1") != 0) GTEST_SKIP() << "chromium is not installed";
  const auto dir = std::filesystem::temp_directory_path() / ("gaitd-analysis-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const auto page = dir / "trial.html";
  const std::string html = simulated_report(dir, "trial", "--scenario paper --device shimmer3 --duration 60");
  ASSERT_FALSE(html.empty());
  for (const char* needle :
       {"trial.gaitcap", "started 20", "by gaitd ", "shimmer3, firmware", "KXRB5-2042", "LSM303", "<td>512</td>",
        "primary MSI", "from the capture's metadata", "analysed by", "Quality flags", "Summary",
        "distance mean ± SD (cm)", "Displacement profiles", "segments are drawn", "Stream shimmer3-"})
    EXPECT_NE(html.find(needle), std::string::npos) << needle;
  const Rendered r = render_in_chromium(dir, page, 1400, 3000);
  EXPECT_EQ(r.width, 1400);
  EXPECT_GT(r.ink, 0.02) << "the page rendered (almost) blank";
  EXPECT_GT(r.colours, 6) << "the plots' colours are missing";
  std::filesystem::remove_all(dir);
}

// A simulated walk's report: the stride section (bouts, the path from above, the side view, the
// stride table) drawn by Chromium.
TEST(ReportInChromium, StrideSectionOfASimulatedWalk) {
  if (std::system("command -v chromium >/dev/null 2>&1") != 0) GTEST_SKIP() << "chromium is not installed";
  const auto dir = std::filesystem::temp_directory_path() / ("gaitd-walk-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const auto page = dir / "walk.html";
  const std::string html = simulated_report(dir, "walk", "--scenario walk --device xsens-mti");
  ASSERT_FALSE(html.empty());
  for (const char* needle :
       {"segmentation gait", "axis travel", "<h3>Strides</h3>", "<h3>Bouts</h3>", "cadence (steps/min)",
        "Strides seen from above, chained", "north, x (m)", "Strides seen from the side",
        "height above the start (cm)", "<h3>Stride table</h3>", ">bout 3</text>"})
    EXPECT_NE(html.find(needle), std::string::npos) << needle;
  EXPECT_EQ(html.find("had not ended"), std::string::npos) << "the walk's three bouts all end before the capture";
  const Rendered r = render_in_chromium(dir, page, 1400, 2400);
  EXPECT_EQ(r.width, 1400);
  EXPECT_GT(r.ink, 0.02) << "the page rendered (almost) blank";
  EXPECT_GT(r.colours, 6) << "the plots' colours are missing";
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace gaitd::offline
