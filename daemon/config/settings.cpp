#include "daemon/config/settings.hpp"

#include <array>
#include <charconv>
#include <sstream>
#include <type_traits>

namespace gaitd::daemon {
namespace {

using P = core::PipelineConfig;
using Seg = core::SegmentationConfig;
using Ofi = core::OfiConfig;
using Still = core::StillConfig;
using Att = core::AttitudeConfig;
using Gait = core::GaitConfig;

// The member a path of member pointers names: member<&P::ofi, &Ofi::tol>(p) is p.ofi.tol.
template <auto... Path, class Config>
auto& member(Config& p) {
  return (p.*....*Path);
}

template <auto... Path>
constexpr NumberMember number() {
  return {&member<Path...>};
}
template <auto... Path>
constexpr OptionalNumberMember optional_number() {
  return {&member<Path...>};
}
template <auto... Path>
constexpr IntegerMember integer() {
  return {&member<Path...>};
}
template <auto... Path>
std::size_t get_choice(const P& p) {
  return static_cast<std::size_t>(member<Path...>(p));
}
template <auto... Path>
void set_choice(P& p, std::size_t index) {
  auto& e = member<Path...>(p);
  e = static_cast<std::remove_cvref_t<decltype(e)>>(index);
}
template <auto... Path>
constexpr ChoiceMember choice() {
  return {&get_choice<Path...>, &set_choice<Path...>};
}

// (lo, hi], (lo, hi) and [lo, hi); a plain {lo, hi} is closed.
constexpr Range open_low(double lo, double hi) {
  return Range{lo, hi, true, false};
}
constexpr Range open_both(double lo, double hi) {
  return Range{lo, hi, true, true};
}
constexpr Range open_high(double lo, double hi) {
  return Range{lo, hi, false, true};
}

// In the enumerators' order (core/config.hpp): the index is the value.
constexpr std::array<std::string_view, 4> kAxes = {"x", "y", "z", "travel"};
constexpr std::array<std::string_view, 4> kModes = {"motion", "fixed", "marks", "gait"};
constexpr std::array<std::string_view, 3> kSources = {"auto", "gyro", "accelerometer"};

// The order is the exporter's, which captures have recorded since pipeline_toml exists: append new
// settings at the end of their table.
const auto kSettings = std::to_array<Setting>({
    // [pipeline]
    {.table = "pipeline",
     .key = "methods",
     .member = MethodsMember{},
     .meaning = "methods computed per segment (`\"ofi\"` = `[\"ofi\"]`)",
     .rule = "or `all` alone; no repeats"},
    {.table = "pipeline",
     .key = "primary",
     .member = PrimaryMember{},
     .meaning = "the method of `DISTANCE` `distance`",
     .rule = "one of `methods`"},
    {.table = "pipeline",
     .key = "axis",
     .member = choice<&P::axis>(),
     .choices = kAxes,
     .meaning = "global-frame axis of the distances (x = magnetic north, z = up); `travel`: the horizontal "
                "direction of each segment's own displacement (strides, strokes on a walkway)"},
    {.table = "pipeline",
     .key = "calib_window_s",
     .member = number<&P::calib_window_s>(),
     .range = {0.05, 60.0},
     .unit = "s",
     .meaning = "TRIAD rest window"},
    {.table = "pipeline",
     .key = "calib_min_window_s",
     .member = number<&P::calib_min_window_s>(),
     .range = {0.05, 60.0},
     .unit = "s",
     .meaning = "a rest this long calibrates when motion begins before `calib_window_s` (METHODS.md \"Start-up rest\")",
     .rule = "≤ `calib_window_s`"},
    {.table = "pipeline",
     .key = "ddi_window_s",
     .member = optional_number<&P::ddi_window_s>(),
     .range = open_low(0.0, 60.0),
     .unit = "s",
     .meaning = "DDI end windows; unset = `margin_s` (motion) or 10 % of the segment",
     .rule = "2× < `max_segment_s`"},
    {.table = "pipeline",
     .key = "saturation_fraction",
     .member = number<&P::saturation_fraction>(),
     .range = open_high(0.0, 0.5),
     .meaning = "a sample within this fraction of the range flags `saturated`"},

    // [pipeline.segmentation]
    {.table = "pipeline.segmentation",
     .key = "mode",
     .member = choice<&P::segmentation, &Seg::mode>(),
     .choices = kModes,
     .meaning = "segmentation mode (`gait`: one segment per stride of a foot-mounted sensor, `[pipeline.gait]`)"},
    {.table = "pipeline.segmentation",
     .key = "margin_s",
     .member = number<&P::segmentation, &Seg::margin_s>(),
     .range = {0.0, 2.0},
     .unit = "s",
     .meaning = "rest kept before onset and after the end of motion",
     .rule = "2× < `max_segment_s`"},
    {.table = "pipeline.segmentation",
     .key = "max_segment_s",
     .member = number<&P::segmentation, &Seg::max_segment_s>(),
     .range = {0.1, 120.0},
     .unit = "s",
     .meaning = "longer segments are closed and flagged `too_long`; sizes the buffers"},
    {.table = "pipeline.segmentation",
     .key = "window_s",
     .member = number<&P::segmentation, &Seg::window_s>(),
     .range = open_low(0.0, 120.0),
     .unit = "s",
     .meaning = "`fixed` mode window",
     .rule = "≤ `max_segment_s`"},
    {.table = "pipeline.segmentation",
     .key = "onset_sigma",
     .member = number<&P::segmentation, &Seg::onset_sigma>(),
     .range = open_low(0.0, 1000.0),
     .unit = "σ",
     .meaning = "motion starts when \\|a\\| exceeds this many rest σ"},
    {.table = "pipeline.segmentation",
     .key = "still_sigma",
     .member = number<&P::segmentation, &Seg::still_sigma>(),
     .range = open_low(0.0, 1000.0),
     .unit = "σ",
     .meaning = "below this many σ counts as still",
     .rule = "≤ `onset_sigma`"},
    {.table = "pipeline.segmentation",
     .key = "end_velocity_fraction",
     .member = number<&P::segmentation, &Seg::end_velocity_fraction>(),
     .range = open_both(0.0, 1.0),
     .meaning = "motion ended when \\|v\\| ≤ fraction · peak \\|v\\| and still"},
    {.table = "pipeline.segmentation",
     .key = "min_speed",
     .member = number<&P::segmentation, &Seg::min_speed>(),
     .range = {0.0, 10.0},
     .unit = "m/s",
     .meaning = "candidates whose peak speed stays below are noise"},
    {.table = "pipeline.segmentation",
     .key = "rest_sigma",
     .member = number<&P::segmentation, &Seg::rest_sigma>(),
     .range = open_low(0.0, 1000.0),
     .unit = "σ",
     .meaning = "rest-window spread limit (calibration, `not_at_rest`)"},
    {.table = "pipeline.segmentation",
     .key = "rest_before_s",
     .member = number<&P::segmentation, &Seg::rest_before_s>(),
     .range = {0.0, 10.0},
     .unit = "s",
     .meaning = "`motion` mode: at most this much of the still run before the onset is DDI's and OFI's rest context "
                "(METHODS.md \"Rest context\"); sizes the history ring"},
    {.table = "pipeline.segmentation",
     .key = "rest_after_s",
     .member = number<&P::segmentation, &Seg::rest_after_s>(),
     .range = {0.0, 2.0},
     .unit = "s",
     .meaning = "`motion` mode: this much stillness after the end is collected as rest context before the segment "
                "closes (adds as much latency)"},
    {.table = "pipeline.segmentation",
     .key = "rest_block_s",
     .member = number<&P::segmentation, &Seg::rest_block_s>(),
     .range = open_low(0.0, 10.0),
     .unit = "s",
     .meaning = "the rest before is taken in whole blocks of this length, so repeated movements share their noise "
                "weights"},

    // [pipeline.ofi]
    {.table = "pipeline.ofi",
     .key = "fc",
     .member = optional_number<&P::ofi, &Ofi::fc>(),
     .range = open_low(0.0, 1000.0),
     .unit = "Hz",
     .meaning = "fixed cut-off; unset = search on the calibration segment",
     .methods_name = "ofi_fc"},
    {.table = "pipeline.ofi",
     .key = "fc_min",
     .member = number<&P::ofi, &Ofi::fc_min>(),
     .range = open_low(0.0, 1000.0),
     .unit = "Hz",
     .meaning = "search range low end",
     .methods_name = "ofi_fc_min"},
    {.table = "pipeline.ofi",
     .key = "fc_max",
     .member = number<&P::ofi, &Ofi::fc_max>(),
     .range = open_low(0.0, 1000.0),
     .unit = "Hz",
     .meaning = "search range high end",
     .rule = "> `fc_min`",
     .methods_name = "ofi_fc_max"},
    {.table = "pipeline.ofi",
     .key = "grid",
     .member = integer<&P::ofi, &Ofi::grid>(),
     .range = {2.0, 10000.0},
     .meaning = "log-spaced candidates"},
    {.table = "pipeline.ofi",
     .key = "tol",
     .member = number<&P::ofi, &Ofi::tol>(),
     .range = open_both(0.0, 1.0),
     .meaning = "closure tolerance, \\|v(T)\\| ≤ max(tol·max\\|v\\|, closure_sigmas·σv(T))",
     .methods_name = "ofi_tol"},
    {.table = "pipeline.ofi",
     .key = "close",
     .member = number<&P::ofi, &Ofi::close>(),
     .range = open_low(0.0, 1.0),
     .meaning = "blend direct/reverse when \\|vd(T)\\| ≤ max(close·V, blend_sigmas·σv(T)), V the segment's largest "
                "max\\|vd\\| over its axes",
     .methods_name = "ofi_close"},
    {.table = "pipeline.ofi",
     .key = "beta",
     .member = number<&P::ofi, &Ofi::beta>(),
     .range = open_low(0.0, 10.0),
     .meaning = "arctangent blend steepness",
     .methods_name = "β"},
    {.table = "pipeline.ofi",
     .key = "cap_factor",
     .member = number<&P::ofi, &Ofi::cap_factor>(),
     .range = open_low(0.0, 10.0),
     .meaning = "fc ≤ cap_factor / T_cal"},
    {.table = "pipeline.ofi",
     .key = "closure_sigmas",
     .member = number<&P::ofi, &Ofi::closure_sigmas>(),
     .range = {0.0, 100.0},
     .unit = "σv(T)",
     .meaning = "the search's noise allowance: \\|v(T)\\| ≤ max(tol·max\\|v\\|, closure_sigmas·σv(T))"},
    {.table = "pipeline.ofi",
     .key = "blend_sigmas",
     .member = number<&P::ofi, &Ofi::blend_sigmas>(),
     .range = {0.0, 100.0},
     .unit = "σv(T)",
     .meaning = "the blend's noise allowance: \\|vd(T)\\| ≤ max(close·V, blend_sigmas·σv(T)), published per segment "
                "as `ofi.allowance` (`analyze --samples`)"},

    // [pipeline.still]
    {.table = "pipeline.still",
     .key = "window_s",
     .member = number<&P::still, &Still::window_s>(),
     .range = open_low(0.0, 1.0),
     .unit = "s",
     .meaning = "W, the centred window (an odd number of samples, at least 3)"},
    {.table = "pipeline.still",
     .key = "gamma",
     .member = number<&P::still, &Still::gamma>(),
     .range = open_low(0.0, 1e12),
     .meaning = "still when T < gamma"},
    {.table = "pipeline.still",
     .key = "acc_noise_floor",
     .member = number<&P::still, &Still::acc_noise_floor>(),
     .range = open_low(0.0, 100.0),
     .unit = "m/s²",
     .meaning = "floor of σa in T (the measured rest noise when higher)"},
    {.table = "pipeline.still",
     .key = "gyro_noise_floor",
     .member = number<&P::still, &Still::gyro_noise_floor>(),
     .range = open_low(0.0, 10.0),
     .unit = "rad/s",
     .meaning = "floor of σg in T (the default is 0.1 °/s)"},

    // [pipeline.attitude]
    {.table = "pipeline.attitude",
     .key = "source",
     .member = choice<&P::attitude, &Att::source>(),
     .choices = kSources,
     .meaning = "`auto`: the gyro follows the attitude when the stream has one; `accelerometer`: the seed paper's "
                "fixed orientation"},
    {.table = "pipeline.attitude",
     .key = "rest_min_s",
     .member = number<&P::attitude, &Att::rest_min_s>(),
     .range = open_low(0.0, 60.0),
     .unit = "s",
     .meaning = "a rest this long re-levels the real-time attitude and enters the gyro bias (motion mode)"},
    {.table = "pipeline.attitude",
     .key = "bias_tau_s",
     .member = number<&P::attitude, &Att::bias_tau_s>(),
     .range = open_low(0.0, 1e6),
     .unit = "s",
     .meaning = "forgetting time of the gyro bias, the mean rate over rests"},
    {.table = "pipeline.attitude",
     .key = "drift_limit_deg",
     .member = number<&P::attitude, &Att::drift_limit_deg>(),
     .range = open_low(0.0, 180.0),
     .unit = "°",
     .meaning = "an end-rest correction above this flags `attitude_drift` (not valid)"},
    {.table = "pipeline.attitude",
     .key = "tilt_limit_deg",
     .member = number<&P::attitude, &Att::tilt_limit_deg>(),
     .range = open_low(0.0, 180.0),
     .unit = "°",
     .meaning = "accelerometer only: rests tilted apart by more flag `rotated` (not valid)"},
    {.table = "pipeline.attitude",
     .key = "mag_norm_tolerance",
     .member = number<&P::attitude, &Att::mag_norm_tolerance>(),
     .range = {0.0, 10.0},
     .meaning = "the magnetometer is trusted while \\|B\\| is within this fraction of the calibration's …"},
    {.table = "pipeline.attitude",
     .key = "mag_dip_tolerance_deg",
     .member = number<&P::attitude, &Att::mag_dip_tolerance_deg>(),
     .range = {0.0, 90.0},
     .unit = "°",
     .meaning = "… and its dip within this many degrees (else `mag_disturbed`, heading carried)"},
    {.table = "pipeline.attitude",
     .key = "mag_heading_tau_s",
     .member = number<&P::attitude, &Att::mag_heading_tau_s>(),
     .range = open_low(0.0, 1e6),
     .unit = "s",
     .meaning = "time of rest over which the carried heading follows a trusted magnetometer"},
    {.table = "pipeline.attitude",
     .key = "gyro_saturation_fraction",
     .member = number<&P::attitude, &Att::gyro_saturation_fraction>(),
     .range = open_high(0.0, 0.5),
     .meaning = "a rate within this fraction of the gyro's range flags `gyro_saturated`"},
    {.table = "pipeline.attitude",
     .key = "acc_bias_min_rotation_deg",
     .member = number<&P::attitude, &Att::acc_bias_min_rotation_deg>(),
     .range = {0.0, 180.0},
     .unit = "°",
     .meaning = "rests at least this far apart in attitude measure the accelerometer bias across the rotation "
                "(0 = never)"},
    {.table = "pipeline.attitude",
     .key = "acc_bias_max",
     .member = number<&P::attitude, &Att::acc_bias_max>(),
     .range = {0.0, 100.0},
     .unit = "m/s²",
     .meaning = "a larger bias estimate is refused (a rest that was not one)"},

    // [pipeline.gait]
    {.table = "pipeline.gait",
     .key = "min_stance_s",
     .member = number<&P::gait, &Gait::min_stance_s>(),
     .range = open_low(0.0, 10.0),
     .unit = "s",
     .meaning = "a still run at least this long is a stance"},
    {.table = "pipeline.gait",
     .key = "max_half_stance_s",
     .member = number<&P::gait, &Gait::max_half_stance_s>(),
     .range = open_low(0.0, 10.0),
     .unit = "s",
     .meaning = "a stride takes at most this much of a stance at either end"},
    {.table = "pipeline.gait",
     .key = "min_swing_s",
     .member = number<&P::gait, &Gait::min_swing_s>(),
     .range = open_low(0.0, 10.0),
     .unit = "s",
     .meaning = "motion shorter than this between still samples does not end a stance"},
    {.table = "pipeline.gait",
     .key = "max_stride_s",
     .member = number<&P::gait, &Gait::max_stride_s>(),
     .range = {0.1, 120.0},
     .unit = "s",
     .meaning = "a stride longer than this (a missed stance) is flagged `too_long`"},
    {.table = "pipeline.gait",
     .key = "bout_gap_s",
     .member = number<&P::gait, &Gait::bout_gap_s>(),
     .range = open_low(0.0, 3600.0),
     .unit = "s",
     .meaning = "standing longer than this ends a bout (`BOUT`)"},
    {.table = "pipeline.gait",
     .key = "min_stride_m",
     .member = number<&P::gait, &Gait::min_stride_m>(),
     .range = {0.0, 100.0},
     .unit = "m",
     .meaning = "a \"stride\" shorter than this (a weight shift) is discarded"},
    {.table = "pipeline.gait",
     .key = "max_stance_speed",
     .member = number<&P::gait, &Gait::max_stance_speed>(),
     .range = open_low(0.0, 100.0),
     .unit = "m/s",
     .meaning = "still samples while the velocity since the last stance is faster are not a stance …"},
    {.table = "pipeline.gait",
     .key = "stance_certain_s",
     .member = number<&P::gait, &Gait::stance_certain_s>(),
     .range = {0.0, 10.0},
     .unit = "s",
     .meaning = "… unless they have been still this long"},
    {.table = "pipeline.gait",
     .key = "core_rate",
     .member = number<&P::gait, &Gait::core_rate>(),
     .range = {0.0, 100.0},
     .unit = "rad/s",
     .meaning = "a stance's core (where its middle and rest windows are taken): gyro within "
                "max(`still_sigma`·σg, this)"},
    {.table = "pipeline.gait",
     .key = "max_clip_s",
     .member = number<&P::gait, &Gait::max_clip_s>(),
     .range = {0.0, 10.0},
     .unit = "s",
     .meaning = "clipped runs no longer than this are a heel strike's impact (`impact_clipped`, informative; its "
                "lost velocity is put back at the clipped samples)"},
});

constexpr std::array<std::string_view, 6> kTables = {"pipeline",       "pipeline.segmentation", "pipeline.ofi",
                                                     "pipeline.still", "pipeline.attitude",     "pipeline.gait"};

// 10⁶ rather than 1e+06 in the documentation's ranges.
std::string document_number(double v) {
  if (std::isinf(v)) return "∞";
  if (v >= 1e6 && std::floor(v) == v) {
    const int exponent = static_cast<int>(std::lround(std::log10(v)));
    if (std::pow(10.0, exponent) == v) {
      static constexpr std::array<std::string_view, 10> kSuperscript = {"⁰", "¹", "²", "³", "⁴",
                                                                        "⁵", "⁶", "⁷", "⁸", "⁹"};
      std::string out = "10";
      for (char digit : std::to_string(exponent)) out += kSuperscript[static_cast<std::size_t>(digit - '0')];
      return out;
    }
  }
  char buf[32];
  auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, ptr);
}

// `text` between two `mark`s. Appended, not "mark" + std::string(text): g++ 12 sees a false overlap
// in the latter (-Wrestrict, GCC bug 105329).
std::string wrapped(std::string_view text, std::string_view mark) {
  std::string out(mark);
  out += text;
  out += mark;
  return out;
}

std::string code_list(std::span<const std::string_view> names) {
  std::string out;
  for (std::string_view n : names) {
    if (!out.empty()) out += ", ";
    out += wrapped(n, "`");
  }
  return out;
}

std::string_view type_of(const Setting& s) {
  struct Name {
    std::string_view operator()(const NumberMember&) const { return "float"; }
    std::string_view operator()(const OptionalNumberMember&) const { return "float"; }
    std::string_view operator()(const IntegerMember&) const { return "integer"; }
    std::string_view operator()(const ChoiceMember&) const { return "string"; }
    std::string_view operator()(const MethodsMember&) const { return "array of strings, or one string"; }
    std::string_view operator()(const PrimaryMember&) const { return "string"; }
  };
  return std::visit(Name{}, s.member);
}

std::string allowed_of(const Setting& s) {
  std::string base;
  if (std::holds_alternative<NumberMember>(s.member) || std::holds_alternative<OptionalNumberMember>(s.member) ||
      std::holds_alternative<IntegerMember>(s.member)) {
    base = s.range.document();
  } else if (std::holds_alternative<ChoiceMember>(s.member)) {
    base = code_list(s.choices);
  } else if (std::holds_alternative<MethodsMember>(s.member)) {
    std::array<std::string_view, core::kMethodCount> names;
    for (std::size_t i = 0; i < core::kMethodCount; ++i) names[i] = core::method_name(core::kAllMethods[i]);
    base = code_list(names);
  }
  if (s.rule.empty()) return base;
  return base.empty() ? std::string(s.rule) : base + ", " + std::string(s.rule);
}

std::string default_of(const Setting& s) {
  const core::PipelineConfig defaults;
  // The default list is every method, which the file spells "all".
  if (std::holds_alternative<MethodsMember>(s.member) && defaults.methods == core::MethodSet::all())
    return "`[\"all\"]`";
  const std::optional<std::string> value = toml_value(s, defaults);
  return value ? wrapped(*value, "`") : "unset";
}

}  // namespace

std::string Range::describe() const {
  std::ostringstream s;
  s << (lo_open ? '(' : '[') << lo << ", ";
  if (std::isinf(hi))
    s << "∞)";
  else
    s << hi << (hi_open ? ')' : ']');
  return s.str();
}

std::string Range::document() const {
  if (!lo_open && !hi_open && !std::isinf(hi)) return document_number(lo) + "–" + document_number(hi);
  return std::string(lo_open ? "(" : "[") + document_number(lo) + ", " + document_number(hi) +
         (hi_open || std::isinf(hi) ? ")" : "]");
}

std::span<const Setting> pipeline_settings() {
  return kSettings;
}
std::span<const std::string_view> pipeline_tables() {
  return kTables;
}

std::string toml_double(double v) {
  char buf[32];
  auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v);
  std::string s(buf, ptr);
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

std::optional<std::string> toml_value(const Setting& setting, const core::PipelineConfig& config) {
  core::PipelineConfig p = config;  // the members are reached through non-const accessors
  struct Write {
    const Setting& s;
    P& p;
    std::optional<std::string> operator()(const NumberMember& m) const { return toml_double(m.of(p)); }
    std::optional<std::string> operator()(const OptionalNumberMember& m) const {
      if (!m.of(p)) return std::nullopt;
      return toml_double(*m.of(p));
    }
    std::optional<std::string> operator()(const IntegerMember& m) const { return std::to_string(m.of(p)); }
    std::optional<std::string> operator()(const ChoiceMember& m) const { return wrapped(s.choices[m.get(p)], "\""); }
    std::optional<std::string> operator()(const MethodsMember&) const {
      std::string out = "[";
      for (core::Method m : core::kAllMethods) {
        if (!p.methods.contains(m)) continue;
        if (out.size() > 1) out += ", ";
        out += wrapped(core::method_name(m), "\"");
      }
      return out + "]";
    }
    std::optional<std::string> operator()(const PrimaryMember&) const {
      return wrapped(core::method_name(p.primary), "\"");
    }
  };
  return std::visit(Write{setting, p}, setting.member);
}

std::string settings_markdown(std::string_view table) {
  bool methods_names = false;
  for (const Setting& s : kSettings)
    if (s.table == table && !s.methods_name.empty()) methods_names = true;
  std::string out =
      methods_names
          ? "| key | METHODS.md | type | unit | default | allowed | meaning |\n|---|---|---|---|---|---|---|\n"
          : "| key | type | unit | default | allowed | meaning |\n|---|---|---|---|---|---|\n";
  for (const Setting& s : kSettings) {
    if (s.table != table) continue;
    out += "| " + wrapped(s.key, "`") + " | ";
    if (methods_names) {
      if (!s.methods_name.empty()) out += wrapped(s.methods_name, "`");
      out += " | ";
    }
    for (std::string_view cell : {type_of(s), s.unit}) {
      out += cell;
      out += " | ";
    }
    out += default_of(s);
    out += " | ";
    out += allowed_of(s);
    out += " | ";
    out += s.meaning;
    out += " |\n";
  }
  return out;
}

}  // namespace gaitd::daemon
