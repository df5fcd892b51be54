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
  return {x[0] * y[0] + x[1] * y[2], x[0] * y[1] + x[1] * y[3], x[2] * y[0] + x[3] * y[2],
          x[2] * y[1] + x[3] * y[3]};
}

Mat2 add(const Mat2& x, const Mat2& y) { return {x[0] + y[0], x[1] + y[1], x[2] + y[2], x[3] + y[3]}; }

// State-space form of lfilter's transposed direct form II: state ← A·state + Bv·u, y = C·state + b0·u.
struct StateSpace {
  Mat2 a;
  double bv0, bv1;
};

StateSpace state_space(const Biquad& q) {
  return {{-q.a[1], 1.0, -q.a[2], 0.0}, q.b[1] - q.a[1] * q.b[0], q.b[2] - q.a[2] * q.b[0]};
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
  f.fc = fc;
  f.fs = fs;
  f.pad = static_cast<std::uint64_t>(std::ceil(ratio));

  // Q = Aᴸ·zi·C·Aᴸ⁻¹ + P_L with P_n = Σ_{i<n} Aⁱ·X·Aⁱ, X = Bv·C, by binary doubling:
  // P_2n = P_n + Aⁿ·P_n·Aⁿ and P_(n+1) = P_n + Aⁿ·X·Aⁿ — all in the basis w = (z0 + z1, z1).
  // Why that basis: with both poles near z = 1 the transposed-direct-form-II state of a slowly
  // varying input sits near the direction (−1, 1)·level (zi = (−b0, b0)), so Q in z coordinates has
  // entries ~3·10³ whose columns cancel to ~0.5 (fc/fs = 2·10⁻⁵); doubling there loses 10⁻⁶ of
  // the result, more than a literal O(L) run. In w the small coordinate is carried explicitly and
  // the map is well conditioned (measured: 10⁻¹⁰ of the output at fc = 0.01 Hz, fs = 512 Hz,
  // against a long-double run over the materialised padding; 5·10⁻¹⁰ at fc = 0.001 Hz).
  // 1 + a1 + a2 = 4K²/D0 enters A_w; it is taken from K rather than from the rounded a1, a2.
  const StateSpace ss = state_space(f.q);
  const double k = std::tan(std::numbers::pi * fc / fs);
  const double d0 = 1.0 + std::numbers::sqrt2 * k + k * k;
  const double delta = 4.0 * k * k / d0;
  const Mat2 a_w = {1.0 - delta, delta, -f.q.a[2], f.q.a[2]};  // T·A·T⁻¹, T = [[1, 1], [0, 1]]
  const double bw0 = ss.bv0 + ss.bv1, bw1 = ss.bv1;            // T·Bv; C·T⁻¹ = (1, −1)
  const Mat2 x_w = {bw0, -bw0, bw1, -bw1};
  const double ziw0 = f.q.zi[0] + f.q.zi[1], ziw1 = f.q.zi[1];  // T·zi (= (0, b0))
  const Mat2 zc_w = {ziw0, -ziw0, ziw1, -ziw1};
  Mat2 p = {0.0, 0.0, 0.0, 0.0};
  Mat2 a_n = kIdentity;
  int top = 63;
  while (top > 0 && ((f.pad >> top) & 1u) == 0) --top;
  for (int bit = top; bit >= 0; --bit) {
    p = add(p, mul(mul(a_n, p), a_n));
    a_n = mul(a_n, a_n);
    if ((f.pad >> bit) & 1u) {
      p = add(p, mul(mul(a_n, x_w), a_n));
      a_n = mul(a_n, a_w);
    }
  }
  f.tail = add(mul(mul(a_n, zc_w), power(a_w, f.pad - 1)), p);
  return f;
}

void rest_padded_filtfilt_adjoint(const RestPaddedFilter& f, std::size_t rest_window, std::span<double> g) {
  const std::size_t n = g.size();
  if (n == 0 || rest_window == 0 || rest_window > n) return;
  const double b0 = f.q.b[0];
  const StateSpace ss = state_space(f.q);
  const double a1 = f.q.a[1], a2 = f.q.a[2];
  // Backward pass (processed k = n−1 … 0): af_k = C·r + b0·yf_k, r ← A·r + Bv·yf_k.
  // Its adjoint runs k = 0 … n−1 carrying λ = ∂D/∂r; g[k] becomes ∂D/∂yf_k.
  double l0 = 0.0, l1 = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    const double gaf = g[k];
    g[k] = b0 * gaf + ss.bv0 * l0 + ss.bv1 * l1;
    const double n0 = gaf - a1 * l0 - a2 * l1;  // Cᵀ·gaf + Aᵀ·λ
    l1 = l0;
    l0 = n0;
  }
  // r at the segment end = T⁻¹·Q_w·T·(s_N − zi·m_e): g_e = Tᵀ·Q_wᵀ·T⁻ᵀ·λ.
  const double lw0 = l0, lw1 = l1 - l0;                  // T⁻ᵀ·λ
  const double q0 = f.tail[0] * lw0 + f.tail[2] * lw1;   // Q_wᵀ·…
  const double q1 = f.tail[1] * lw0 + f.tail[3] * lw1;
  const double ge0 = q0, ge1 = q0 + q1;                  // Tᵀ·…
  const double g_me = -(f.q.zi[0] * ge0 + f.q.zi[1] * ge1);
  // Forward pass (k = 0 … n−1) from zi·m_s: its adjoint runs k = n−1 … 0 carrying μ = ∂D/∂state.
  double m0 = ge0, m1 = ge1;
  for (std::size_t k = n; k-- > 0;) {
    const double gy = g[k];
    g[k] = b0 * gy + ss.bv0 * m0 + ss.bv1 * m1;
    const double n0 = gy - a1 * m0 - a2 * m1;
    m1 = m0;
    m0 = n0;
  }
  const double g_ms = f.q.zi[0] * m0 + f.q.zi[1] * m1;
  const double inv = 1.0 / static_cast<double>(rest_window);
  for (std::size_t k = 0; k < rest_window; ++k) g[k] += g_ms * inv;
  for (std::size_t k = n - rest_window; k < n; ++k) g[k] += g_me * inv;
}

}  // namespace gaitd::core
