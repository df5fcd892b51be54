// The [pipeline] setting descriptors (daemon/config/settings.*): each one is read with its range,
// exported, and read back; the exporter's text is what captures have recorded. Linked against
// gaitd_config alone, so it also shows that the library needs nothing of the service.
#include <algorithm>
#include <cmath>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <set>
#include <sstream>
#include <string>
#include <variant>
#include <vector>

#include "daemon/config/config.hpp"
#include "daemon/config/export.hpp"
#include "daemon/config/settings.hpp"

namespace gaitd::daemon {
namespace {

using ::testing::HasSubstr;

std::string error_of(const std::string& text) {
  try {
    parse_config(text, "test.toml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

// "[pipeline.ofi]\ntol = 0.5\n" — the text that sets one setting.
std::string setting_text(const Setting& s, const std::string& value) {
  // Appended piece by piece: g++ 12 warns of a false overlap in "[" + std::string(…) (GCC bug 105329).
  std::string text = "[";
  text += s.table;
  text += "]\n";
  text += s.key;
  text += " = " + value + "\n";
  return text;
}

std::string number_text(double v) {
  std::ostringstream out;
  out.precision(17);
  out << v;
  std::string s = out.str();
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s;
}

// As the reader prints a value in its messages.
std::string message_number(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

bool is_number(const Setting& s) {
  return std::holds_alternative<NumberMember>(s.member) || std::holds_alternative<OptionalNumberMember>(s.member);
}

// What export_pipeline_toml wrote for the defaults before the descriptors existed (the hand-written
// exporter of commit f2279ba); captures store this text, so it must not change.
constexpr const char* kDefaultsAsRecorded = R"([pipeline]
methods = ["cms", "lri", "lra", "msi", "ofi", "ddi"]
primary = "msi"
axis = "z"
calib_window_s = 1.0
calib_min_window_s = 0.5
saturation_fraction = 0.02

[pipeline.segmentation]
mode = "motion"
margin_s = 0.05
max_segment_s = 8.0
window_s = 1.0
onset_sigma = 6.0
still_sigma = 4.0
end_velocity_fraction = 0.25
min_speed = 0.002
rest_sigma = 6.0
rest_before_s = 1.0
rest_after_s = 0.1
rest_block_s = 0.25

[pipeline.ofi]
fc_min = 0.01
fc_max = 5.0
grid = 64
tol = 0.01
close = 0.1
beta = 0.1
cap_factor = 0.1
closure_sigmas = 3.0
blend_sigmas = 4.0

[pipeline.still]
window_s = 0.04
gamma = 30000.0
acc_noise_floor = 0.01
gyro_noise_floor = 0.0017453292519943296

[pipeline.attitude]
source = "auto"
rest_min_s = 0.25
bias_tau_s = 60.0
drift_limit_deg = 10.0
tilt_limit_deg = 2.0
mag_norm_tolerance = 0.1
mag_dip_tolerance_deg = 5.0
mag_heading_tau_s = 30.0
gyro_saturation_fraction = 0.02
acc_bias_min_rotation_deg = 20.0
acc_bias_max = 0.5

[pipeline.gait]
min_stance_s = 0.03
max_half_stance_s = 0.25
min_swing_s = 0.04
max_stride_s = 2.5
bout_gap_s = 2.0
min_stride_m = 0.1
max_stance_speed = 1.0
stance_certain_s = 0.1
core_rate = 0.05
max_clip_s = 0.02
)";

TEST(PipelineSettings, TheDefaultsExportAsCapturesRecordThem) {
  EXPECT_EQ(export_pipeline_toml(core::PipelineConfig{}), kDefaultsAsRecorded);
}

TEST(PipelineSettings, APipelineTomlOfAnOlderCaptureStillLoads) {
  // tests/data/golden/simulate_paper_mark.gaitcap's metadata, written before the rest context,
  // attitude, still and gait settings existed: what it leaves out is the default.
  const std::string older =
      "[pipeline]\nmethods = [\"cms\", \"lri\", \"lra\", \"msi\", \"ofi\", \"ddi\"]\nprimary = \"msi\"\naxis = \"z\"\n"
      "calib_window_s = 1.0\nsaturation_fraction = 0.02\n\n[pipeline.segmentation]\nmode = \"motion\"\n"
      "margin_s = 0.05\nmax_segment_s = 8.0\nwindow_s = 1.0\nonset_sigma = 6.0\nstill_sigma = 4.0\n"
      "end_velocity_fraction = 0.25\nmin_speed = 0.002\nrest_sigma = 6.0\n\n[pipeline.ofi]\nfc_min = 0.01\n"
      "fc_max = 5.0\ngrid = 64\ntol = 0.01\nclose = 0.1\nbeta = 0.1\ncap_factor = 0.1\n";
  EXPECT_EQ(export_pipeline_toml(parse_config(older, "older capture").pipeline), kDefaultsAsRecorded);
}

TEST(PipelineSettings, TablesAndKeysAreUniqueAndEveryTableIsListed) {
  std::set<std::string> seen;
  for (const Setting& s : pipeline_settings()) {
    EXPECT_TRUE(seen.insert(std::string(s.table) + "." + std::string(s.key)).second) << s.table << "." << s.key;
    EXPECT_NE(std::find(pipeline_tables().begin(), pipeline_tables().end(), s.table), pipeline_tables().end())
        << s.table;
    EXPECT_FALSE(s.meaning.empty()) << s.key;
    if (std::holds_alternative<ChoiceMember>(s.member)) {
      EXPECT_GE(s.choices.size(), 2u) << s.key;
    }
  }
  EXPECT_EQ(seen.size(), pipeline_settings().size());
}

// A valid value other than the default: the round trip below must carry a change, not the default.
std::vector<std::string> other_values(const Setting& s) {
  if (const auto* m = std::get_if<NumberMember>(&s.member)) {
    core::PipelineConfig p;
    const double d = m->of(p);
    // Within the range, and within what the rules between keys allow at the other defaults.
    for (double v : {d * 1.25, d * 0.8, d + 0.01})
      if (v != d && s.range.contains(v)) return {number_text(v)};
  }
  if (std::holds_alternative<OptionalNumberMember>(s.member))
    return {number_text(s.range.lo + (s.range.hi - s.range.lo) / 256)};
  if (const auto* m = std::get_if<IntegerMember>(&s.member)) {
    core::PipelineConfig p;
    return {std::to_string(m->of(p) + 1)};
  }
  if (std::holds_alternative<ChoiceMember>(s.member)) {
    std::vector<std::string> all;
    for (std::string_view name : s.choices) {
      std::string quoted = "\"";
      quoted += name;
      all.push_back(quoted + "\"");
    }
    return all;
  }
  if (std::holds_alternative<MethodsMember>(s.member)) return {"[\"cms\", \"msi\"]", "\"msi\""};
  if (std::holds_alternative<PrimaryMember>(s.member)) return {"\"ddi\"", "\"cms\""};
  return {};
}

TEST(PipelineSettings, EverySettingRoundTripsThroughTheExporter) {
  for (const Setting& s : pipeline_settings()) {
    const std::vector<std::string> values = other_values(s);
    ASSERT_FALSE(values.empty()) << s.table << "." << s.key;
    for (const std::string& value : values) {
      SCOPED_TRACE(std::string(s.table) + "." + std::string(s.key) + " = " + value);
      const core::PipelineConfig written = parse_config(setting_text(s, value), "test.toml").pipeline;
      const std::optional<std::string> as_written = toml_value(s, written);
      ASSERT_TRUE(as_written.has_value());
      const std::string exported = export_pipeline_toml(written);
      const core::PipelineConfig reread = parse_config(exported, "exported").pipeline;
      EXPECT_EQ(toml_value(s, reread), as_written);
      EXPECT_EQ(export_pipeline_toml(reread), exported);
      // Each setting reaches its own member: the value read shows in this setting and in no other.
      for (const Setting& other : pipeline_settings()) {
        if (&other == &s) continue;
        if (std::holds_alternative<MethodsMember>(s.member) && std::holds_alternative<PrimaryMember>(other.member))
          continue;
        EXPECT_EQ(toml_value(other, reread), toml_value(other, core::PipelineConfig{})) << other.key;
      }
    }
  }
}

TEST(PipelineSettings, AValueOtherThanTheDefaultChangesTheExport) {
  // The round trip above would pass for a setting that reads into nothing; this one would not.
  for (const Setting& s : pipeline_settings()) {
    if (std::holds_alternative<ChoiceMember>(s.member)) continue;  // every choice, the default among them
    const std::string value = other_values(s).front();
    SCOPED_TRACE(std::string(s.table) + "." + std::string(s.key) + " = " + value);
    EXPECT_NE(export_pipeline_toml(parse_config(setting_text(s, value), "test.toml").pipeline), kDefaultsAsRecorded);
  }
}

// One step outside a bound: at an open bound the bound itself, else the next value a user would write.
double outside(double bound, double direction) {
  return bound + direction * std::max(std::abs(bound), 1e-3) * 1e-4;
}

TEST(PipelineSettings, EveryBoundIsRefusedOneStepOutsideWithItsMessage) {
  for (const Setting& s : pipeline_settings()) {
    const std::string name = std::string(s.table) + "." + std::string(s.key);
    if (is_number(s)) {
      const double below = s.range.lo_open ? s.range.lo : outside(s.range.lo, -1.0);
      const double above = s.range.hi_open ? s.range.hi : outside(s.range.hi, +1.0);
      for (double v : {below, above}) {
        SCOPED_TRACE(name + " = " + number_text(v));
        EXPECT_THAT(error_of(setting_text(s, number_text(v))),
                    HasSubstr(name + ": must be in " + s.range.describe() + " (got " + message_number(v) + ")"));
      }
      EXPECT_THAT(error_of(setting_text(s, "\"1\"")), HasSubstr(name + ": must be a number (got a string)"));
      EXPECT_THAT(error_of(setting_text(s, "nan")), HasSubstr(name + ": must be a finite number"));
    } else if (std::holds_alternative<IntegerMember>(s.member)) {
      const auto lo = static_cast<long long>(s.range.lo), hi = static_cast<long long>(s.range.hi);
      for (long long v : {lo - 1, hi + 1})
        EXPECT_THAT(error_of(setting_text(s, std::to_string(v))),
                    HasSubstr(name + ": must be between " + std::to_string(lo) + " and " + std::to_string(hi) +
                              " (got " + std::to_string(v) + ")"));
      EXPECT_THAT(error_of(setting_text(s, "2.5")), HasSubstr(name + ": must be an integer (got a float)"));
    } else if (std::holds_alternative<ChoiceMember>(s.member)) {
      std::string names;
      for (std::string_view n : s.choices) names += (names.empty() ? "" : ", ") + std::string(n);
      EXPECT_THAT(error_of(setting_text(s, "\"nope\"")),
                  HasSubstr(name + ": must be one of " + names + " (got \"nope\")"));
    }
  }
}

TEST(PipelineSettings, TheBoundsThemselvesAreTakenWhereTheyAreClosed) {
  for (const Setting& s : pipeline_settings()) {
    if (!is_number(s)) continue;
    for (auto [bound, open] : {std::pair{s.range.lo, s.range.lo_open}, std::pair{s.range.hi, s.range.hi_open}}) {
      if (open) continue;
      const std::string error = error_of(setting_text(s, number_text(bound)));
      // A bound may still break a rule with another key at its default (window_s = 120 >
      // max_segment_s); then the message is that rule's, never the range's.
      EXPECT_THAT(error, ::testing::Not(HasSubstr("must be in"))) << s.key << " = " << bound;
    }
  }
}

TEST(PipelineSettings, TheDocumentationRowsComeFromTheDescriptors) {
  const std::string ofi = settings_markdown("pipeline.ofi");
  EXPECT_THAT(ofi, HasSubstr("| key | METHODS.md | type | unit | default | allowed | meaning |"));
  EXPECT_THAT(ofi, HasSubstr("| `fc` | `ofi_fc` | float | Hz | unset | (0, 1000] |"));
  EXPECT_THAT(ofi, HasSubstr("| `grid` |  | integer |  | `64` | 2–10000 |"));
  EXPECT_THAT(ofi, HasSubstr("| `fc_max` | `ofi_fc_max` | float | Hz | `5.0` | (0, 1000], > `fc_min` |"));
  const std::string still = settings_markdown("pipeline.still");
  EXPECT_THAT(still, HasSubstr("| `gamma` | float |  | `30000.0` | (0, 10¹²] |"));
  const std::string top = settings_markdown("pipeline");
  EXPECT_THAT(top, HasSubstr("| `methods` | array of strings, or one string |  | `[\"all\"]` | `cms`, `lri`, `lra`, "
                             "`msi`, `ofi`, `ddi`, or `all` alone; no repeats |"));
  EXPECT_THAT(top, HasSubstr("| `saturation_fraction` | float |  | `0.02` | [0, 0.5) |"));
  EXPECT_THAT(top, HasSubstr("| `calib_min_window_s` | float | s | `0.5` | 0.05–60, ≤ `calib_window_s` |"));
}

}  // namespace
}  // namespace gaitd::daemon
