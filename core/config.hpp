#pragma once
// The [pipeline] configuration: every METHODS.md parameter, with its documented default.
// The daemon's TOML loader fills this; capture metadata and `gaitctl analyze` echo it.
#include <optional>

#include "core/estimate/method.hpp"

namespace gaitd::core {

enum class SegmentationMode : std::uint8_t { kMotion, kFixed, kMarks };
enum class Axis : std::uint8_t { kX, kY, kZ };  // global frame: x = magnetic north, z = up

struct OfiConfig {
  std::optional<double> fc;   // fixed cut-off (Hz); unset = search on the calibration segment
  double fc_min = 0.01;       // Hz
  double fc_max = 5.0;        // Hz
  int grid = 64;              // log-spaced candidates in [fc_min, fc_max]
  double tol = 0.01;          // |v(T)| ≤ max(tol·max|v|, 3·σv(T))
  double close = 0.1;         // blend direct/reverse when |vd(T)| ≤ close·max|vd|
  double beta = 0.1;          // arctangent blend steepness (Zok et al.)
  double cap_factor = 0.1;    // fc ≤ cap_factor / T_cal
};

struct SegmentationConfig {
  SegmentationMode mode = SegmentationMode::kMotion;
  double margin_s = 0.05;         // rest kept before onset and after the end of motion
  double max_segment_s = 8.0;     // longer segments are closed and flagged too_long
  double window_s = 1.0;          // fixed mode: window length
  // motion mode: thresholds are multiples of the measured rest noise σ (see segment/segmenter.hpp)
  double onset_sigma = 6.0;       // |a| above onset_sigma·σ starts motion
  double still_sigma = 4.0;       // |a| below still_sigma·σ counts as still
  double end_velocity_fraction = 0.25;  // motion ended when |v| ≤ fraction·peak |v| and still
  double min_speed = 0.002;       // m/s; candidate segments whose peak speed stays below are noise
  double rest_sigma = 6.0;        // rest windows (calibration, not_at_rest) spread limit, in σ
};

struct PipelineConfig {
  MethodSet methods = MethodSet::all();
  Method primary = Method::kMsi;
  Axis axis = Axis::kZ;
  SegmentationConfig segmentation;
  double calib_window_s = 1.0;          // TRIAD rest window
  std::optional<double> ddi_window_s;   // unset: margin_s (motion) or 10 % of the segment
  OfiConfig ofi;
  double saturation_fraction = 0.02;    // |a| within 2 % of range → saturated
};

}  // namespace gaitd::core
