#include "core/numeric/rest_padded_filter.hpp"

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

namespace gaitd::core {

namespace {

using Mat2 = std::array<double, 4>;  // row-major

constexpr Mat2 kIdentity = {1.0, 0.0, 0.0, 1.0};

Mat2 mul(const Mat2& x, const Mat2& y) {
  return {x[0] * y[0] + x[1] * y[2], x[0] * y[1] + x[1] * y[3], x[2] * y[0] + x[3] * y[2], x[2] * y[1] + x[3] * y[3]};
}

Mat2 add(const Mat2& x, const Mat2& y) {
  return {x[0] + y[0], x[1] + y[1], x[2] + y[2], x[3] + y[3]};
}

Mat2 power(Mat2 base, std::uint64_t e) {
  Mat2 result = kIdentity;
  while (e > 0) {
    if (e & 1u) result = mul(result, base);
    base = mul(base, base);
    e >>= 1u;
  }
  return result;
}

// The recursion of the header in state-space form: w ← A·w + B·u, y = C·w + b0·u, C = (1, −1).
struct StateSpace {
  Mat2 a;
  double b0_in, b1_in;  // B
};

StateSpace state_space(const RestPaddedFilter& f) {
  const double b0 = f.q.b[0], a2 = f.q.a[2];
  return {{1.0 - f.delta, f.delta, -a2, a2}, -f.delta * b0, b0 * (1.0 - a2)};
}

}  // namespace

Expected<RestPaddedFilter> make_rest_padded_filter(double fc, double fs) {
  auto q = butterworth_highpass(fc, fs);
  if (!q) return q.error();
  const double ratio = fs / fc;
  // Beyond 2^52 ceil() of a double is no longer a distinct integer length.
  if (!(ratio <= 4503599627370496.0)) {
    char text[160];
    std::snprintf(text, sizeof text, "rest-padded filter: fs/fc = %.9g is too large for an exact padding length",
                  ratio);
    return make_error(Errc::kOutOfRange, text);
  }
  RestPaddedFilter f;
  f.q = *q;
  const double k = std::tan(std::numbers::pi * fc / fs);
  f.delta = 4.0 * k * k / (1.0 + std::numbers::sqrt2 * k + k * k);
  f.fc = fc;
  f.fs = fs;
  f.pad = static_cast<std::uint64_t>(std::ceil(ratio));

  // Q = Aᴸ·(zi·C)·Aᴸ⁻¹ + P_L, P_n = Σ_{i<n} Aⁱ·X·Aⁱ with X = B·C, by binary doubling:
  // P_2n = P_n + Aⁿ·P_n·Aⁿ, P_(n+1) = P_n + Aⁿ·X·Aⁿ. In z coordinates Q has entries ~3·10³ whose
  // columns cancel to ~0.5 at fc/fs = 2·10⁻⁵ and the doubling loses 10⁻⁶ of the result; in w it is
  // well conditioned (measured 10⁻¹⁰ of the filtered output against a long-double run over the
  // materialised padding at fc = 0.01 Hz, fs = 512 Hz; 5·10⁻¹⁰ at 0.001 Hz).
  const StateSpace ss = state_space(f);
  const double b0 = f.q.b[0];
  const Mat2 x = {ss.b0_in, -ss.b0_in, ss.b1_in, -ss.b1_in};
  const Mat2 zc = {0.0, 0.0, b0, -b0};  // zi = (0, b0) in w coordinates
  Mat2 p = {0.0, 0.0, 0.0, 0.0};
  Mat2 a_n = kIdentity;
  int top = 63;
  while (top > 0 && ((f.pad >> top) & 1u) == 0) --top;
  for (int bit = top; bit >= 0; --bit) {
    p = add(p, mul(mul(a_n, p), a_n));
    a_n = mul(a_n, a_n);
    if ((f.pad >> bit) & 1u) {
      p = add(p, mul(mul(a_n, x), a_n));
      a_n = mul(a_n, ss.a);
    }
  }
  f.tail = add(mul(mul(a_n, zc), power(ss.a, f.pad - 1)), p);
  return f;
}

PaddingLevelWeights rest_padded_filtfilt_adjoint_levels(const RestPaddedFilter& f, std::span<double> g) {
  const std::size_t n = g.size();
  if (n == 0) return {};
  const double b0 = f.q.b[0];
  const StateSpace ss = state_space(f);
  const Mat2& a = ss.a;
  // Backward pass (processed k = n−1 … 0): af_k = C·r + b0·yf_k, r ← A·r + B·yf_k. Its adjoint
  // runs k = 0 … n−1 carrying λ = ∂D/∂r; g[k] becomes ∂D/∂yf_k.
  double l0 = 0.0, l1 = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    const double gaf = g[k];
    g[k] = b0 * gaf + ss.b0_in * l0 + ss.b1_in * l1;
    const double n0 = gaf + a[0] * l0 + a[2] * l1;  // Cᵀ·gaf + Aᵀ·λ
    const double n1 = -gaf + a[1] * l0 + a[3] * l1;
    l0 = n0;
    l1 = n1;
  }
  // r = Q·(s − zi·m_e), zi = (0, b0).
  const double ge0 = f.tail[0] * l0 + f.tail[2] * l1;  // Qᵀ·λ
  const double ge1 = f.tail[1] * l0 + f.tail[3] * l1;
  const double g_me = -b0 * ge1;
  // Forward pass (k = 0 … n−1) from zi·m_s: its adjoint runs k = n−1 … 0 carrying μ = ∂D/∂state.
  double m0 = ge0, m1 = ge1;
  for (std::size_t k = n; k-- > 0;) {
    const double gy = g[k];
    g[k] = b0 * gy + ss.b0_in * m0 + ss.b1_in * m1;
    const double n0 = gy + a[0] * m0 + a[2] * m1;
    const double n1 = -gy + a[1] * m0 + a[3] * m1;
    m0 = n0;
    m1 = n1;
  }
  return {b0 * m1, g_me};
}

void rest_padded_filtfilt_adjoint(const RestPaddedFilter& f, std::size_t rest_window, std::span<double> g) {
  const std::size_t n = g.size();
  if (n == 0 || rest_window == 0 || rest_window > n) return;
  const PaddingLevelWeights levels = rest_padded_filtfilt_adjoint_levels(f, g);
  const double inv = 1.0 / static_cast<double>(rest_window);
  for (std::size_t k = 0; k < rest_window; ++k) g[k] += levels.start * inv;
  for (std::size_t k = n - rest_window; k < n; ++k) g[k] += levels.end * inv;
}

}  // namespace gaitd::core
