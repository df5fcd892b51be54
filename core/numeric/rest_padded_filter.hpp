#pragma once
// The zero-phase, rest-padded high-pass of OFI (METHODS.md, OFI step 1): SciPy
// filtfilt(b, a, padded, padlen=0), where `padded` extends the segment at each end by
// L = ceil(fs/fc) samples equal to the mean of that end's rest window — without building the
// padding (L reaches 51 200 at fs = 512 Hz, fc = 0.01 Hz).
//
// Why it costs O(1) per call (docs/ESTIMATORS.md has the derivation):
// - Leading padding: filtfilt starts the forward pass at zi·m_s over m_s, m_s, …; zi is the exact
//   steady state of a constant input (butterworth.cpp), so the state stays zi·m_s and the outputs
//   are 0. The forward pass therefore enters the segment in state zi·m_s.
// - Trailing padding: from the forward state s_N after the last segment sample, the deviation
//   e = s_N − zi·m_e decays as e ← A·e and is the only thing the tail outputs carry
//   (y = C·Aʲ·e). The backward pass starts at zi·(last tail output) and runs over the reversed
//   tail, so the state it enters the segment with is linear in e: r = Q·e, with
//   Q = Aᴸ·zi·C·Aᴸ⁻¹ + Σ_{i<L} Aⁱ·Bv·C·Aⁱ, a 2×2 matrix computed once per (fc, fs) by doubling
//   (O(log L)), held in the well-conditioned basis w = T·z = (z0 + z1, z1) (see the .cpp).
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "core/expected.hpp"
#include "core/numeric/butterworth.hpp"

namespace gaitd::core {

struct RestPaddedFilter {
  Biquad q;
  double fc = 0.0;               // Hz (cache key together with fs)
  double fs = 0.0;               // Hz
  std::uint64_t pad = 0;         // L = ceil(fs/fc), evaluated in double precision as SciPy users would
  // Q_w = T·Q·T⁻¹ row-major, T = [[1, 1], [0, 1]]: the backward state at the segment end is
  // T⁻¹·Q_w·T·(s_N − zi·m_e).
  std::array<double, 4> tail{};
};

// Errors: kInvalidArgument for fc outside (0, fs/2) or fs ≤ 0; kOutOfRange when fs/fc exceeds 2⁵²
// (the padding length would not be an exact integer).
Expected<RestPaddedFilter> make_rest_padded_filter(double fc, double fs);

// Zero-phase filtering of kLanes interleaved signals of n samples. x(k, l) reads the input; out has
// n·kLanes doubles (out[k·kLanes + l]). m_s, m_e: rest levels of the leading and trailing padding.
template <std::size_t kLanes, class Get>
inline void rest_padded_filtfilt(const RestPaddedFilter& f, std::size_t n, const std::array<double, kLanes>& m_s,
                                 const std::array<double, kLanes>& m_e, Get&& x, double* out) {
  const double b0 = f.q.b[0], b1 = f.q.b[1], b2 = f.q.b[2];
  const double a1 = f.q.a[1], a2 = f.q.a[2];
  const double zi0 = f.q.zi[0], zi1 = f.q.zi[1];
  std::array<double, kLanes> z0, z1;
  for (std::size_t l = 0; l < kLanes; ++l) {
    z0[l] = zi0 * m_s[l];
    z1[l] = zi1 * m_s[l];
  }
  // Forward pass, transposed direct form II as scipy.signal.lfilter.
  for (std::size_t k = 0; k < n; ++k) {
    for (std::size_t l = 0; l < kLanes; ++l) {
      const double u = x(k, l);
      const double y = b0 * u + z0[l];
      z0[l] = b1 * u + z1[l] - a1 * y;
      z1[l] = b2 * u - a2 * y;
      out[k * kLanes + l] = y;
    }
  }
  // Enter the backward pass in the state the reversed tail leaves (header comment).
  for (std::size_t l = 0; l < kLanes; ++l) {
    const double e1 = z1[l] - zi1 * m_e[l];
    const double e0 = z0[l] - zi0 * m_e[l] + e1;  // w0 = e0 + e1
    const double r0 = f.tail[0] * e0 + f.tail[1] * e1;
    const double r1 = f.tail[2] * e0 + f.tail[3] * e1;
    z0[l] = r0 - r1;
    z1[l] = r1;
  }
  for (std::size_t k = n; k-- > 0;) {
    for (std::size_t l = 0; l < kLanes; ++l) {
      const double u = out[k * kLanes + l];
      const double y = b0 * u + z0[l];
      z0[l] = b1 * u + z1[l] - a1 * y;
      z1[l] = b2 * u - a2 * y;
      out[k * kLanes + l] = y;
    }
  }
}

// Adjoint of the map a → af above, including the padding levels m_s = mean(a[0..rest)) and
// m_e = mean(a[n−rest..n)). In place: g holds ∂D/∂af on entry and ∂D/∂a on return.
void rest_padded_filtfilt_adjoint(const RestPaddedFilter& f, std::size_t rest_window, std::span<double> g);

}  // namespace gaitd::core
