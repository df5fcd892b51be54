#include "daemon/config/export.hpp"

#include <charconv>
#include <sstream>

#include "proto/messages/encode.hpp"

namespace gaitd::daemon {
namespace {

// Shortest round-trip form, always a TOML float (a bare "8" would be an integer).
std::string toml_double(double v) {
  char buf[32];
  auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v);
  std::string s(buf, ptr);
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

const char* mode_name(core::SegmentationMode m) {
  switch (m) {
    case core::SegmentationMode::kMotion:
      return "motion";
    case core::SegmentationMode::kFixed:
      return "fixed";
    case core::SegmentationMode::kMarks:
      return "marks";
    case core::SegmentationMode::kGait:
      return "gait";
  }
  return "motion";
}

const char* source_name(core::AttitudeSource s) {
  switch (s) {
    case core::AttitudeSource::kAuto:
      return "auto";
    case core::AttitudeSource::kGyro:
      return "gyro";
    case core::AttitudeSource::kAccelerometer:
      return "accelerometer";
  }
  return "auto";
}

}  // namespace

std::string export_pipeline_toml(const core::PipelineConfig& p) {
  std::ostringstream out;
  out << "[pipeline]\nmethods = [";
  bool first = true;
  for (core::Method m : core::kAllMethods) {
    if (!p.methods.contains(m)) continue;
    out << (first ? "" : ", ") << '"' << core::method_name(m) << '"';
    first = false;
  }
  out << "]\n";
  out << "primary = \"" << core::method_name(p.primary) << "\"\n";
  out << "axis = \"" << proto::axis_name(p.axis) << "\"\n";
  out << "calib_window_s = " << toml_double(p.calib_window_s) << '\n';
  out << "calib_min_window_s = " << toml_double(p.calib_min_window_s) << '\n';
  if (p.ddi_window_s) out << "ddi_window_s = " << toml_double(*p.ddi_window_s) << '\n';
  out << "saturation_fraction = " << toml_double(p.saturation_fraction) << '\n';
  const core::SegmentationConfig& s = p.segmentation;
  out << "\n[pipeline.segmentation]\n";
  out << "mode = \"" << mode_name(s.mode) << "\"\n";
  out << "margin_s = " << toml_double(s.margin_s) << '\n';
  out << "max_segment_s = " << toml_double(s.max_segment_s) << '\n';
  out << "window_s = " << toml_double(s.window_s) << '\n';
  out << "onset_sigma = " << toml_double(s.onset_sigma) << '\n';
  out << "still_sigma = " << toml_double(s.still_sigma) << '\n';
  out << "end_velocity_fraction = " << toml_double(s.end_velocity_fraction) << '\n';
  out << "min_speed = " << toml_double(s.min_speed) << '\n';
  out << "rest_sigma = " << toml_double(s.rest_sigma) << '\n';
  out << "rest_before_s = " << toml_double(s.rest_before_s) << '\n';
  out << "rest_after_s = " << toml_double(s.rest_after_s) << '\n';
  out << "rest_block_s = " << toml_double(s.rest_block_s) << '\n';
  const core::OfiConfig& o = p.ofi;
  out << "\n[pipeline.ofi]\n";
  if (o.fc) out << "fc = " << toml_double(*o.fc) << '\n';
  out << "fc_min = " << toml_double(o.fc_min) << '\n';
  out << "fc_max = " << toml_double(o.fc_max) << '\n';
  out << "grid = " << o.grid << '\n';
  out << "tol = " << toml_double(o.tol) << '\n';
  out << "close = " << toml_double(o.close) << '\n';
  out << "beta = " << toml_double(o.beta) << '\n';
  out << "cap_factor = " << toml_double(o.cap_factor) << '\n';
  out << "closure_sigmas = " << toml_double(o.closure_sigmas) << '\n';
  out << "blend_sigmas = " << toml_double(o.blend_sigmas) << '\n';
  const core::StillConfig& st = p.still;
  out << "\n[pipeline.still]\n";
  out << "window_s = " << toml_double(st.window_s) << '\n';
  out << "gamma = " << toml_double(st.gamma) << '\n';
  out << "acc_noise_floor = " << toml_double(st.acc_noise_floor) << '\n';
  out << "gyro_noise_floor = " << toml_double(st.gyro_noise_floor) << '\n';
  const core::AttitudeConfig& a = p.attitude;
  out << "\n[pipeline.attitude]\n";
  out << "source = \"" << source_name(a.source) << "\"\n";
  out << "rest_min_s = " << toml_double(a.rest_min_s) << '\n';
  out << "bias_tau_s = " << toml_double(a.bias_tau_s) << '\n';
  out << "drift_limit_deg = " << toml_double(a.drift_limit_deg) << '\n';
  out << "tilt_limit_deg = " << toml_double(a.tilt_limit_deg) << '\n';
  out << "mag_norm_tolerance = " << toml_double(a.mag_norm_tolerance) << '\n';
  out << "mag_dip_tolerance_deg = " << toml_double(a.mag_dip_tolerance_deg) << '\n';
  out << "mag_heading_tau_s = " << toml_double(a.mag_heading_tau_s) << '\n';
  out << "gyro_saturation_fraction = " << toml_double(a.gyro_saturation_fraction) << '\n';
  out << "acc_bias_min_rotation_deg = " << toml_double(a.acc_bias_min_rotation_deg) << '\n';
  out << "acc_bias_max = " << toml_double(a.acc_bias_max) << '\n';
  const core::GaitConfig& g = p.gait;
  out << "\n[pipeline.gait]\n";
  out << "min_stance_s = " << toml_double(g.min_stance_s) << '\n';
  out << "max_half_stance_s = " << toml_double(g.max_half_stance_s) << '\n';
  out << "min_swing_s = " << toml_double(g.min_swing_s) << '\n';
  out << "max_stride_s = " << toml_double(g.max_stride_s) << '\n';
  out << "bout_gap_s = " << toml_double(g.bout_gap_s) << '\n';
  out << "min_stride_m = " << toml_double(g.min_stride_m) << '\n';
  out << "max_stance_speed = " << toml_double(g.max_stance_speed) << '\n';
  out << "stance_certain_s = " << toml_double(g.stance_certain_s) << '\n';
  out << "core_rate = " << toml_double(g.core_rate) << '\n';
  out << "max_clip_s = " << toml_double(g.max_clip_s) << '\n';
  return out.str();
}

}  // namespace gaitd::daemon
