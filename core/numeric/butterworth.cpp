#include "core/numeric/butterworth.hpp"

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

namespace gaitd::core {

namespace {

std::string describe(const char* what, double fc, double fs) {
  char text[160];
  std::snprintf(text, sizeof text, "butterworth_highpass: %s (fc = %.9g Hz, fs = %.9g Hz)", what, fc, fs);
  return text;
}

}  // namespace

Expected<Biquad> butterworth_highpass(double fc, double fs) {
  if (!std::isfinite(fs) || !(fs > 0.0))
    return make_error(Errc::kInvalidArgument, describe("the sampling rate must be positive and finite", fc, fs));
  if (!std::isfinite(fc) || !(fc > 0.0) || !(fc < 0.5 * fs))
    return make_error(Errc::kInvalidArgument, describe("the cut-off must lie in (0, fs/2)", fc, fs));

  // SciPy's route (iirfilter): Wn = 2·fc/fs, pre-warp warped = 2·2·tan(π·Wn/2) with its internal
  // fs = 2, analog prototype s² + √2·s + 1 turned high-pass at `warped`, then the bilinear map
  // s = 4·(z−1)/(z+1). Both the pre-warp and the map carry the same factor 4, so the digital
  // filter depends on K = tan(π·fc/fs) only:
  //   H(z) = (1 − 2z⁻¹ + z⁻²) / D0 ÷ (1 + a1·z⁻¹ + a2·z⁻²),  D0 = 1 + √2·K + K².
  // Written this way the coefficients agree with SciPy's zpk arithmetic to rounding.
  const double k = std::tan(std::numbers::pi * fc / fs);
  const double k2 = k * k;
  const double d0 = 1.0 + std::numbers::sqrt2 * k + k2;
  Biquad q;
  q.b = {1.0 / d0, -2.0 / d0, 1.0 / d0};
  q.a = {1.0, 2.0 * (k2 - 1.0) / d0, (1.0 - std::numbers::sqrt2 * k + k2) / d0};
  // lfilter_zi: the transposed-direct-form-II state that a unit step holds at steady state. For a
  // high-pass H(1) = 0 exactly (b0 + b1 + b2 = 0 in floating point too, since b1 = −2·b0), so the
  // output y = b0 + z0 must be 0 and z1 = b2 − a2·y = b0: zi = (−b0, b0). SciPy solves the same
  // 2×2 system numerically, whose conditioning (1 + a1 + a2 = 4K²/D0) costs it up to ~1e-9 relative
  // at fc/fs = 2e-5; the closed form is the exact fixed point, so a constant input run from
  // zi·x0 yields exactly 0 and leaves the state unchanged (the OFI padding relies on it).
  q.zi = {-q.b[0], q.b[0]};
  return q;
}

}  // namespace gaitd::core
