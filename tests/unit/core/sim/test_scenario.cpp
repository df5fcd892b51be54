// Scenarios: parsing, the Table 2/5 stroke construction, analytic kinematics, repetition, vcom.
#include <cmath>
#include <gtest/gtest.h>

#include "core/sim/scenario.hpp"
#include "tests/unit/core/sim/paper_tables.hpp"

namespace gaitd::core::sim {
namespace {

TEST(Scenario, ParsesEveryDocumentedName) {
  for (const char* spec :
       {"static", "paper", "vcom", "walk", "paper:exp1", "paper:exp8", "strokes", "walk:shank", "paper:exp3:steel=1"}) {
    auto s = Scenario::parse(spec);
    ASSERT_TRUE(s) << spec << ": " << s.error().message;
    EXPECT_EQ(s->name(), spec);
    EXPECT_GT(s->period(), 0.0);
  }
}

TEST(Scenario, RejectsUnknownNamesWithAMessage) {
  for (const char* spec : {"", "Static", "paper:", "paper:exp", "paper:expx", "paper:exp1x", "paper:exp+1", "run"}) {
    auto s = Scenario::parse(spec);
    ASSERT_FALSE(s) << spec;
    EXPECT_EQ(s.error().code, Errc::kInvalidArgument) << spec;
    EXPECT_NE(s.error().message.find("paper:exp1"), std::string::npos) << s.error().message;
  }
  for (const char* spec : {"paper:exp0", "paper:exp9", "paper:exp100", "paper:exp-1"}) {
    auto s = Scenario::parse(spec);
    ASSERT_FALSE(s) << spec;
    EXPECT_EQ(s.error().code, Errc::kOutOfRange) << spec;
  }
}

// The strokes are the paper's: Table 2 distances and times, Table 5 LS/WR peaks (read here from the
// CSV files by the tests' own reader, not by core/sim/paper_tables.hpp).
TEST(PaperStroke, FollowsTables2And5) {
  const auto t2 = test::read_paper_table("table2_experiments.csv");
  const auto t5 = test::read_paper_table("table5_peaks.csv");
  ASSERT_EQ(t2.rows.size(), 8u);
  auto peak = [&](const std::string& sensor, const std::string& stat, int e) {
    for (std::size_t r = 0; r < t5.rows.size(); ++r)
      if (t5.rows[r][0] == sensor && t5.rows[r][1] == stat) return t5.number(r, "exp" + std::to_string(e));
    throw std::runtime_error("missing Table 5 row");
  };
  for (int e = 1; e <= 8; ++e) {
    auto s = paper_stroke(e);
    ASSERT_TRUE(s);
    const auto row = static_cast<std::size_t>(e - 1);
    EXPECT_DOUBLE_EQ(s->distance, t2.number(row, "distance_cm") / 100.0);
    EXPECT_NEAR(s->motion_time, t2.number(row, "effective_time_s") - 0.1, 1e-12);
    if (e <= 7) {
      EXPECT_NEAR(s->motion_time, t2.number(row, "nominal_time_s"), 1e-12);
    }
    EXPECT_NEAR(s->peak_acc, (peak("LS", "max", e) + peak("WR", "max", e)) / 2.0, 1e-12);
    const double dec = e <= 6 ? -(peak("LS", "min", e) + peak("WR", "min", e)) / 2.0 : -peak("LS", "min", e);
    EXPECT_NEAR(s->peak_dec, dec, 1e-12);
    // The construction: pulse lengths from the peaks, the distance from the speed.
    EXPECT_NEAR(s->t_acc, 2.0 * s->speed / s->peak_acc, 1e-15);
    EXPECT_NEAR(s->t_dec, 2.0 * s->speed / s->peak_dec, 1e-15);
    EXPECT_GT(s->t_cruise, 0.0);
    EXPECT_NEAR(s->t_acc + s->t_cruise + s->t_dec, s->motion_time, 1e-12);
    EXPECT_NEAR(s->speed * (s->motion_time - (s->t_acc + s->t_dec) / 2.0), s->distance, 1e-12);
    // Faster than the average speed, by the time the pulses take.
    EXPECT_GT(s->speed, s->distance / s->motion_time);
    // The sharper acceleration pulse is shorter: velocity is not time-symmetric (LRI < 50 %).
    EXPECT_LT(s->t_acc, s->t_dec);
  }
  EXPECT_FALSE(paper_stroke(0));
  EXPECT_FALSE(paper_stroke(9));
}

TEST(Scenario, PaperRunsExperiments1To8UpThenDown) {
  auto s = Scenario::parse("paper");
  ASSERT_TRUE(s);
  const auto& strokes = s->strokes();
  ASSERT_EQ(strokes.size(), 16u);
  EXPECT_GE(strokes.front().t_start, 2.0);  // a 1 s calibration window fits
  for (std::size_t i = 0; i < strokes.size(); ++i) {
    const Stroke& st = strokes[i];
    const PaperStroke ps = *paper_stroke(static_cast<int>(i / 2) + 1);
    EXPECT_EQ(st.experiment, static_cast<int>(i / 2) + 1);
    EXPECT_DOUBLE_EQ(st.distance, i % 2 == 0 ? ps.distance : -ps.distance);
    EXPECT_NEAR(st.t_end - st.t_start, ps.motion_time, 1e-12);
    EXPECT_DOUBLE_EQ(st.peak_acc, ps.peak_acc);
    EXPECT_DOUBLE_EQ(st.peak_dec, -ps.peak_dec);
    const double rest_after = (i + 1 < strokes.size() ? strokes[i + 1].t_start : s->period()) - st.t_end;
    EXPECT_GE(rest_after, 1.5);
  }
  EXPECT_NEAR(s->position(s->period()).z(), 0.0, 1e-12);
}

TEST(Scenario, SingleExperimentAlternatesUpAndDown) {
  for (int e = 1; e <= 8; ++e) {
    auto s = Scenario::parse("paper:exp" + std::to_string(e));
    ASSERT_TRUE(s);
    ASSERT_EQ(s->strokes().size(), 2u);
    EXPECT_GT(s->strokes()[0].distance, 0.0);
    EXPECT_DOUBLE_EQ(s->strokes()[1].distance, -s->strokes()[0].distance);
    EXPECT_GE(s->strokes()[0].t_start, 2.0);
    EXPECT_GE(s->strokes()[1].t_start - s->strokes()[0].t_end, 1.5);
    EXPECT_GE(s->period() - s->strokes()[1].t_end, 1.5);
  }
}

// Velocity and position are the exact integrals of the acceleration: compare against a fine
// numerical integration, and check that each stroke covers its distance and stops.
TEST(Scenario, StrokesIntegrateToTheirDistance) {
  for (const char* spec : {"paper", "vcom"}) {
    auto s = Scenario::parse(spec, 3);
    ASSERT_TRUE(s);
    for (const Stroke& st : s->strokes()) {
      EXPECT_NEAR(s->velocity(st.t_start).z(), 0.0, 1e-15);
      EXPECT_NEAR(s->velocity(st.t_end).z(), 0.0, 1e-12);
      EXPECT_NEAR(s->position(st.t_end).z() - s->position(st.t_start).z(), st.distance, 1e-12);
      // Trapezoid double integration of the analytic acceleration at 1 µs steps.
      const int n = static_cast<int>(std::ceil((st.t_end - st.t_start) / 1e-6));
      const double h = (st.t_end - st.t_start) / n;
      double v = 0.0, x = 0.0, a_prev = s->acceleration(st.t_start).z();
      double peak = 0.0, trough = 0.0;
      for (int k = 1; k <= n; ++k) {
        const double a = s->acceleration(st.t_start + k * h).z();
        const double v_new = v + h * (a_prev + a) / 2.0;
        x += h * (v + v_new) / 2.0;
        v = v_new;
        a_prev = a;
        peak = std::max(peak, a * (st.distance > 0 ? 1 : -1));
        trough = std::min(trough, a * (st.distance > 0 ? 1 : -1));
        if (k % 1000 == 0) {
          ASSERT_NEAR(v, s->velocity(st.t_start + k * h).z(), 1e-9);
        }
      }
      EXPECT_NEAR(v, 0.0, 1e-9);
      EXPECT_NEAR(x, st.distance, 1e-9 + 1e-8 * std::abs(st.distance));
      EXPECT_NEAR(peak, st.peak_acc, 1e-6 * st.peak_acc);
      EXPECT_NEAR(trough, st.peak_dec, 1e-6 * std::abs(st.peak_dec));
    }
  }
}

TEST(Scenario, RestsOutsideStrokes) {
  auto s = Scenario::parse("paper");
  ASSERT_TRUE(s);
  for (double t : {-1.0, 0.0, 1.0, 2.4}) {
    EXPECT_EQ(s->acceleration(t), Vec3::Zero());
    EXPECT_EQ(s->velocity(t), Vec3::Zero());
    EXPECT_EQ(s->position(t), Vec3::Zero());
  }
  // Between the up and the down stroke of Experiment 1 the stage rests 4 cm up.
  const auto& st = s->strokes();
  const double mid = (st[0].t_end + st[1].t_start) / 2.0;
  EXPECT_EQ(s->acceleration(mid).z(), 0.0);
  EXPECT_EQ(s->velocity(mid).z(), 0.0);
  EXPECT_NEAR(s->position(mid).z(), 0.04, 1e-12);
  EXPECT_TRUE(s->acceleration(std::nan("")).isZero());
  auto st_static = Scenario::parse("static");
  ASSERT_TRUE(st_static);
  EXPECT_TRUE(st_static->strokes().empty());
  EXPECT_EQ(st_static->acceleration(5.0), Vec3::Zero());
}

TEST(Scenario, RepeatWrapsAtThePeriod) {
  auto once = Scenario::parse("paper:exp6");
  ASSERT_TRUE(once);
  Scenario looped = *once;
  looped.repeat();
  EXPECT_TRUE(looped.repeats());
  EXPECT_FALSE(once->repeats());
  const Stroke& st = once->strokes()[0];
  const double t = (st.t_start + st.t_end) / 2.0;
  ASSERT_GT(std::abs(once->velocity(t).z()), 0.1);
  EXPECT_NEAR(looped.velocity(t + 3 * looped.period()).z(), once->velocity(t).z(), 1e-9);
  EXPECT_NEAR(looped.acceleration(st.t_start + 0.01 + looped.period()).z(), once->acceleration(st.t_start + 0.01).z(),
              1e-9);
  // Without repeat the scenario rests at its final position after one period.
  EXPECT_EQ(once->velocity(t + once->period()).z(), 0.0);
  EXPECT_NEAR(once->position(t + once->period()).z(), 0.0, 1e-12);
}

TEST(Scenario, VcomStepsFollowTable1AndTheSeed) {
  auto a = Scenario::parse("vcom", 1);
  auto b = Scenario::parse("vcom", 1);
  auto c = Scenario::parse("vcom", 2);
  ASSERT_TRUE(a && b && c);
  ASSERT_EQ(a->strokes().size(), b->strokes().size());
  for (std::size_t i = 0; i < a->strokes().size(); ++i) {
    EXPECT_EQ(a->strokes()[i].t_start, b->strokes()[i].t_start);
    EXPECT_EQ(a->strokes()[i].distance, b->strokes()[i].distance);
  }
  EXPECT_NE(a->period(), c->period());
  for (const auto* s : {&*a, &*c}) {
    const auto& steps = s->strokes();
    ASSERT_GE(steps.size(), 12u);
    EXPECT_GE(steps.front().t_start, 2.0);
    int bouts = 1;
    double bout_sum = 0.0;
    for (std::size_t i = 0; i < steps.size(); ++i) {
      const Stroke& st = steps[i];
      EXPECT_GE(std::abs(st.distance), 0.02);
      EXPECT_LE(std::abs(st.distance), 0.06);
      EXPECT_GE(st.t_end - st.t_start, 0.5);
      EXPECT_LE(st.t_end - st.t_start, 0.9);
      EXPECT_EQ(st.experiment, 0);
      // Smooth start and stop: zero acceleration and velocity at every step boundary.
      EXPECT_NEAR(s->acceleration(st.t_start).z(), 0.0, 1e-12);
      EXPECT_NEAR(s->acceleration(st.t_end - 1e-9).z(), 0.0, 1e-6);
      EXPECT_NEAR(s->velocity(st.t_end - 1e-9).z(), 0.0, 1e-9);
      bout_sum += st.distance;
      const double next = i + 1 < steps.size() ? steps[i + 1].t_start : s->period();
      if (next > st.t_end + 1e-9) {
        EXPECT_GE(next - st.t_end, 2.0);  // standing between bouts
        EXPECT_NEAR(bout_sum, 0.0, 1e-12);
        if (i + 1 < steps.size()) ++bouts;
      } else {
        EXPECT_NEAR(next, st.t_end, 1e-9);  // steps of a bout follow each other
      }
    }
    EXPECT_EQ(bouts, 3);
  }
}

}  // namespace
}  // namespace gaitd::core::sim
