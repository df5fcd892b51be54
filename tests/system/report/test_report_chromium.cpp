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
#include "daemon/offline/reproduce.hpp"

namespace gaitd::offline {
namespace {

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
        "RMS of final displacement (mm)", "displacement (cm)", "acceleration in motion direction (m/s²)", "<table>"})
    EXPECT_NE(html.find(needle), std::string::npos) << needle;

  const auto dir = std::filesystem::temp_directory_path() / ("gaitd-report-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir / "profile");
  const auto page = dir / "report.html";
  const auto png = dir / "report.png";
  ASSERT_TRUE(write_report_file(page.string(), html));
  const std::string command =
      "chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking "
      "--disable-component-update --disable-sync --user-data-dir=" +
      (dir / "profile").string() + " --screenshot=" + png.string() + " --window-size=1400,4000 file://" +
      page.string() + " >/dev/null 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  ASSERT_TRUE(std::filesystem::exists(png));
  const char* root = std::getenv("GAITD_SOURCE_DIR");
  int status = 0;
  const std::string stats =
      run("python3 " + std::string(root ? root : ".") + "/tests/system/report/png_stats.py " + png.string(), &status);
  ASSERT_EQ(status, 0) << stats;
  std::istringstream in(stats);
  int w = 0, h = 0, colours = 0;
  double ink = 0.0;
  in >> w >> h >> ink >> colours;
  EXPECT_EQ(w, 1400);
  EXPECT_EQ(h, 4000);
  EXPECT_GT(ink, 0.02) << "the page rendered (almost) blank";
  EXPECT_GT(colours, 6) << "the plots' colours are missing";
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace gaitd::offline
