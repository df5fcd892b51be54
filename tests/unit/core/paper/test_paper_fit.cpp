// The paper-fit profiles and the analytic static error model they are fitted with
// (core/sim/paper_fit.hpp): the model against a Monte Carlo of the simulator itself, and the
// committed constants against a re-run of the fit on Table A1.
#include <cmath>
#include <fstream>
#include <gtest/gtest.h>
#include <sstream>
#include <string>
#include <vector>

#include "core/estimate/estimators.hpp"
#include "core/sim/paper_fit.hpp"

namespace gaitd::core::sim {
namespace {

std::vector<StaticTarget> table_a1(const std::string& sensor) {
  const char* root = std::getenv("GAITD_SOURCE_DIR");
  std::ifstream f(std::string(root ? root : ".") + "/tests/data/paper/tableA1_static_rms_mm.csv");
  std::vector<StaticTarget> out;
  std::string line;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#' || line[0] == 't') continue;
    std::stringstream ss(line);
    std::string t, s, cms, lri, msi;
    std::getline(ss, t, ',');
    std::getline(ss, s, ',');
    std::getline(ss, cms, ',');
    std::getline(ss, lri, ',');
    std::getline(ss, msi, ',');
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (s == sensor && std::stod(t) <= 2.0) out.push_back({std::stod(t), std::stod(cms) * 1e-3, std::stod(msi) * 1e-3});
  }
  return out;
}

TEST(PaperFit, ProfilesExistForTheThreeSensorsOnly) {
  for (const char* s : {"xs", "ls", "wr"}) {
    auto p = paper_fit_profile(s);
    ASSERT_TRUE(p) << s;
    auto datasheet = sensor_profile(std::string(s) + ":noise");
    ASSERT_TRUE(datasheet);
    EXPECT_GE(p->info.noise_density, datasheet->info.noise_density) << s;  // k ≥ 1
    EXPECT_EQ(p->info.bandwidth_hz, datasheet->info.bandwidth_hz) << s;    // Table 3 kept
    EXPECT_EQ(p->info.rate_hz, datasheet->info.rate_hz) << s;
    EXPECT_EQ(p->bias_walk, 0.0) << s;
  }
  EXPECT_FALSE(paper_fit_profile("xx"));
  EXPECT_FALSE(apply_paper_fit({"ls", -1.0, 0.0, 1.0}));
  EXPECT_FALSE(apply_paper_fit({"ls", 1.0, 0.0, 0.0}));
}

TEST(PaperFit, CommittedConstantsReproduceTheFitAndHoldTwentyPercent) {
  const StaticLayout layout;  // one of the reproduction's 10 recordings of 60 s, as the fit is run
  for (const char* s : {"xs", "ls", "wr"}) {
    const auto targets = table_a1(s);
    ASSERT_EQ(targets.size(), 6u) << s;
    auto fit = fit_paper_profile(s, targets, layout);
    ASSERT_TRUE(fit) << fit.error().message;
    auto committed = paper_fit_parameters(s);
    ASSERT_TRUE(committed);
    EXPECT_NEAR(fit->parameters.noise_scale, committed->noise_scale, 0.01 * committed->noise_scale) << s;
    // Every CMS and MSI point of Table A1 with t ≤ 2 s within ±20 % (the brief's acceptance).
    auto profile = paper_fit_profile(s);
    for (const auto& t : targets) {
      auto cms = static_error_model(*profile, Method::kCms, t.window_s, layout);
      auto msi = static_error_model(*profile, Method::kMsi, t.window_s, layout);
      ASSERT_TRUE(cms && msi);
      EXPECT_NEAR(*cms / t.cms, 1.0, 0.2) << s << " CMS t=" << t.window_s;
      EXPECT_NEAR(*msi / t.msi, 1.0, 0.2) << s << " MSI t=" << t.window_s;
    }
  }
}

// Monte Carlo of exactly what the model describes: the simulator's quantised rest output, the
// calibration's 1 s mean removed from the vertical, consecutive windows after it cut as the fixed
// segmenter cuts them (round(τ·fs) intervals, so one sample more; the next window starts after it).
TEST(PaperFit, StaticModelAgreesWithMonteCarloOfTheSimulator) {
  auto scenario = Scenario::parse("static");
  ASSERT_TRUE(scenario);
  for (const char* s : {"ls", "xs"}) {
    auto profile = paper_fit_profile(s);
    ASSERT_TRUE(profile);
    const double fs = profile->info.rate_hz;
    StaticLayout layout;
    layout.duration_s = 12.0;
    const double window = 1.6;
    const std::size_t intervals = static_cast<std::size_t>(std::lround(window * fs));
    const std::size_t n = intervals + 1;
    const std::size_t n_cal = static_cast<std::size_t>(std::lround(fs));
    const std::size_t total = static_cast<std::size_t>(std::lround(layout.duration_s * fs));
    EstimatorWorkspace ws(n);
    EstimatorParams params;
    params.fs = fs;
    params.rest_window = static_cast<std::size_t>(std::lround(0.1 * static_cast<double>(intervals)));
    std::array<double, 2> sum2{};
    std::size_t count = 0;
    for (std::uint64_t seed = 1; seed <= 200; ++seed) {
      Scenario sc = *scenario;
      SensorSimulator sim(*profile, sc.repeat(), Mat3::Identity(), seed);
      std::vector<double> z(total);
      for (auto& v : z) v = sim.next().quantised.z();
      double g = 0.0;
      for (std::size_t k = 0; k < n_cal; ++k) g += z[k];
      g /= static_cast<double>(n_cal);
      std::vector<Vec3> acc(n);
      for (std::size_t start = n_cal - 1; start + n <= total; start += n) {
        for (std::size_t k = 0; k < n; ++k) acc[k] = Vec3(0.0, 0.0, z[start + k] - g);
        int i = 0;
        for (Method m : {Method::kCms, Method::kMsi}) {
          auto e = estimate(m, acc, params, ws);
          ASSERT_TRUE(e);
          sum2[i++] += e->displacement.z() * e->displacement.z();
        }
        ++count;
      }
    }
    int i = 0;
    for (Method m : {Method::kCms, Method::kMsi}) {
      const double mc = std::sqrt(sum2[i++] / static_cast<double>(count));
      auto model = static_error_model(*profile, m, window, layout);
      ASSERT_TRUE(model);
      // 200 recordings of 6 windows: the calibration mean, shared by the windows of a recording,
      // is drawn 200 times, so the RMS estimate has a standard error of about 5 %.
      EXPECT_NEAR(mc / *model, 1.0, 0.12) << s << ' ' << method_name(m) << " MC " << mc << " model " << *model;
    }
  }
}

}  // namespace
}  // namespace gaitd::core::sim
