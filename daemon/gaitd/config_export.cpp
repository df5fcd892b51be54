#include "daemon/gaitd/config_export.hpp"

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
  }
  return "motion";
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
  return out.str();
}

}  // namespace gaitd::daemon
