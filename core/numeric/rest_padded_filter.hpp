#pragma once
// The zero-phase, rest-padded high-pass of OFI (METHODS.md, OFI step 1): SciPy
// filtfilt(b, a, padded, padlen=0), where `padded` extends the segment at each end by
// L = ceil(fs/fc) samples equal to the mean of that end's rest window — without building the
// padding (L reaches 51 200 at fs = 512 Hz, fc = 0.01 Hz). docs/ESTIMATORS.md has the derivation.
//
// Realisation. SciPy's lfilter runs the transposed direct form II, state z = (z0, z1). With both
// poles near z = 1 (fc/fs down to 2·10⁻⁵) that form is ill-conditioned: the state of a slowly
// varying input sits near (−1, 1)·b0·level and its rounding errors are amplified ~10³ (measured
// 5·10⁻¹² of the output over one segment against long double). We run the same filter in the
// coordinates w = (z0 + z1, z1):
//     y = b0·u + w0 − w1,   w0 ← w0 − δ·y,   w1 ← b0·u − a2·y,   δ = 1 + a1 + a2 = 4K²/D0,
// exact rewrites of lfilter's recursion (b1 = −2·b0, b2 = b0) in which the slow coordinate w0 is an
// accumulator with the small gain δ taken from K = tan(π·fc/fs), not from the cancellation
// 1 + a1 + a2 (measured 10⁻¹⁴). zi = (−b0, b0) becomes w = (0, b0).
//
// Why the padding costs nothing:
// - Leading padding: filtfilt starts the forward pass at zi·m_s over m_s, m_s, …; that is the
//   exact steady state (output 0, state unchanged), so the forward pass enters the segment in it.
// - Trailing padding: from the forward state s after the last segment sample, the deviation
//   e = s − zi·m_e decays as e ← A·e and is the only thing the tail outputs carry (y = C·Aʲ·e). The
//   backward pass starts at zi·(last tail output) and runs over the reversed tail, so the state it
//   enters the segment with is linear in e: r = Q·e, Q = Aᴸ·zi·C·Aᴸ⁻¹ + Σ_{i<L} Aⁱ·B·C·Aⁱ, a 2×2
//   matrix computed once per (fc, fs) by binary doubling (O(log L)).
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "core/expected.hpp"
#include "core/numeric/butterworth.hpp"

namespace gaitd::core {

struct RestPaddedFilter {
  Biquad q;
  double delta = 0.0;            // 1 + a1 + a2, from K
  double fc = 0.0;               // Hz (cache key together with fs)
  double fs = 0.0;               // Hz
  std::uint64_t pad = 0;         // L = ceil(fs/fc), evaluated in double precision as SciPy users would
  std::array<double, 4> tail{};  // Q (w coordinates), row-major
};

// Errors: kInvalidArgument for fc outside (0, fs/2) or fs ≤ 0; kOutOfRange when fs/fc exceeds 2⁵²
// (the padding length would not be an exact integer).
Expected<RestPaddedFilter> make_rest_padded_filter(double fc, double fs);

// Zero-phase filtering of kLanes interleaved signals of n samples. x(k, l) reads the input; out has
// n·kLanes doubles (out[k·kLanes + l]). m_s, m_e: rest levels of the leading and trailing padding.
template <std::size_t kLanes, class Get>
inline void rest_padded_filtfilt(const RestPaddedFilter& f, std::size_t n, const std::array<double, kLanes>& m_s,
                                 const std::array<double, kLanes>& m_e, Get&& x, double* out) {
  const double b0 = f.q.b[0], a2 = f.q.a[2], delta = f.delta;
  std::array<double, kLanes> w0{}, w1{};
  for (std::size_t l = 0; l < kLanes; ++l) {
    w0[l] = 0.0;
    w1[l] = b0 * m_s[l];
  }
  for (std::size_t k = 0; k < n; ++k) {
    for (std::size_t l = 0; l < kLanes; ++l) {
      const double u = b0 * x(k, l);
      const double y = u + w0[l] - w1[l];
      w0[l] -= delta * y;
      w1[l] = u - a2 * y;
      out[k * kLanes + l] = y;
    }
  }
  // Enter the backward pass in the state the reversed tail leaves: r = Q·(w − zi·m_e).
  for (std::size_t l = 0; l < kLanes; ++l) {
    const double e0 = w0[l], e1 = w1[l] - b0 * m_e[l];
    w0[l] = f.tail[0] * e0 + f.tail[1] * e1;
    w1[l] = f.tail[2] * e0 + f.tail[3] * e1;
  }
  for (std::size_t k = n; k-- > 0;) {
    for (std::size_t l = 0; l < kLanes; ++l) {
      const double u = b0 * out[k * kLanes + l];
      const double y = u + w0[l] - w1[l];
      w0[l] -= delta * y;
      w1[l] = u - a2 * y;
      out[k * kLanes + l] = y;
    }
  }
}

// Adjoint of the map (a, m_s, m_e) → af above. In place: g holds ∂D/∂af on entry and ∂D/∂a for
// fixed levels on return; the result is (∂D/∂m_s, ∂D/∂m_e), for the caller to spread over the
// samples the levels are averaged from.
struct PaddingLevelWeights {
  double start = 0.0;
  double end = 0.0;
};
PaddingLevelWeights rest_padded_filtfilt_adjoint_levels(const RestPaddedFilter& f, std::span<double> g);

// The same with the levels m_s = mean(a[0..rest)) and m_e = mean(a[n−rest..n)) spread back.
void rest_padded_filtfilt_adjoint(const RestPaddedFilter& f, std::size_t rest_window, std::span<double> g);

}  // namespace gaitd::core
