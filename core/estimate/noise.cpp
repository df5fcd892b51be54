#include "core/estimate/noise.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>

#include "core/estimate/detail.hpp"
#include "core/numeric/scan.hpp"

namespace gaitd::core {

namespace {

// Each method is a chain of linear maps a → … → D; its weights are the chain's transpose applied
// to 1 (D is a scalar), so every step below is the adjoint of the corresponding step of
// estimators.cpp, in reverse order. `g` is scratch of size n.

// out = Iᵀ·u (overwrite).
template <class Get>
void trap_t(std::size_t n, double h, Get&& u, std::span<double> out) {
  std::fill(out.begin(), out.end(), 0.0);
  scan::trapezoid_adjoint(n, h, u, [&](std::size_t m, double x) { out[m] += x; });
}

// out = Sᵀ·u (overwrite).
template <class Get>
void simp_t(std::size_t n, double h, Get&& u, std::span<double> out) {
  std::fill(out.begin(), out.end(), 0.0);
  scan::simpson_adjoint(n, h, u, [&](std::size_t m, double x) { out[m] += x; });
}

double ramp(std::size_t k, std::size_t n) {
  return static_cast<double>(k) / static_cast<double>(n - 1);
}

void weights_into(Method method, std::size_t n, const EstimatorParams& p, bool blended, const RestPaddedFilter* filter,
                  std::span<double> c, std::span<double> g) {
  const double h = 1.0 / p.fs;
  auto last = [n](std::size_t k) { return k == n - 1 ? 1.0 : 0.0; };  // D = d[N−1]
  auto from_g = [&](std::size_t k) { return g[k]; };
  switch (method) {
    case Method::kCms:  // d = I(I(a))
      trap_t(n, h, last, g);
      trap_t(n, h, from_g, c);
      return;
    case Method::kLri:  // d = I(diag(1 − t/T)·I(a))
      trap_t(n, h, last, g);
      for (std::size_t k = 0; k < n; ++k) g[k] *= static_cast<double>(n - 1 - k) / static_cast<double>(n - 1);
      trap_t(n, h, from_g, c);
      return;
    case Method::kLra: {  // v' = v − v[N−1]·t/T: the adjoint moves Σ (t/T)·g' onto v[N−1]
      trap_t(n, h, last, g);
      double moved = 0.0;
      for (std::size_t k = 0; k < n; ++k) moved += ramp(k, n) * g[k];
      g[n - 1] -= moved;
      trap_t(n, h, from_g, c);
      return;
    }
    case Method::kMsi: {      // v = I(a) − ā·I(1), I(1)[k] = t[k], ā = I(a)[N−1]/T, d = I(v)
      trap_t(n, h, last, g);  // ∂D/∂v; also Iᵀ·e_{N−1}, the weights of I(a)[N−1]
      double through_mean = 0.0;
      for (std::size_t k = 0; k < n; ++k) through_mean += g[k] * ramp(k, n);  // g·t / T
      trap_t(n, h, from_g, c);
      for (std::size_t k = 0; k < n; ++k) c[k] -= through_mean * g[k];
      return;
    }
    case Method::kDdi: {
      const std::size_t rest = p.rest_window;
      const double inv_rest = 1.0 / static_cast<double>(rest);
      trap_t(n, h, last, g);  // ∂D/∂v'
      double to_ve = 0.0;     // v' = v − v_e·t/T, v_e = mean of v over the last window
      for (std::size_t k = 0; k < n; ++k) to_ve += ramp(k, n) * g[k];
      for (std::size_t k = n - rest; k < n; ++k) g[k] -= to_ve * inv_rest;
      trap_t(n, h, from_g, c);          // ∂D/∂(a − drift)
      double to_as = 0.0, to_ae = 0.0;  // drift = a_s·(1 − t/T) + a_e·t/T
      for (std::size_t k = 0; k < n; ++k) {
        to_as += (1.0 - ramp(k, n)) * c[k];
        to_ae += ramp(k, n) * c[k];
      }
      for (std::size_t k = 0; k < rest; ++k) c[k] -= to_as * inv_rest;
      for (std::size_t k = n - rest; k < n; ++k) c[k] -= to_ae * inv_rest;
      return;
    }
    case Method::kOfi: {
      simp_t(n, h, last, g);  // ∂D/∂v, d = S(v)
      if (blended) {
        // v = (1 − w)·vd + w·vr, vd = S(af), vr = −Rev·S·Rev·af.
        const detail::BlendCurve w(n, p.ofi_beta);
        simp_t(
            n, h, [&](std::size_t k) { return (1.0 - w(k)) * g[k]; }, c);
        scan::simpson_adjoint(
            n, h, [&](std::size_t j) { return w(n - 1 - j) * g[n - 1 - j]; },
            [&](std::size_t m, double x) { c[n - 1 - m] -= x; });
      } else {
        simp_t(n, h, from_g, c);
      }
      rest_padded_filtfilt_adjoint(*filter, p.rest_window, c);
      return;
    }
  }
}

// Weights are allocated per N (estimate() is bounded by its workspace instead): refuse lengths no
// segment can have rather than let a corrupted N throw std::bad_alloc.
constexpr std::size_t kMaxWeightSamples = std::size_t{1} << 24;

Expected<void> check_length(std::size_t n) {
  if (n <= kMaxWeightSamples) return {};
  char text[120];
  std::snprintf(text, sizeof text, "method_weights: N = %zu exceeds the supported %zu samples", n, kMaxWeightSamples);
  return make_error(Errc::kOutOfRange, text);
}

Expected<void> checked_weights(Method method, std::size_t n, const EstimatorParams& params, bool blended,
                               std::span<double> c, std::span<double> scratch) {
  if (auto ok = detail::validate(method, n, params); !ok) return ok;
  if (c.size() != n) {
    char text[120];
    std::snprintf(text, sizeof text, "method_weights: output has %zu entries for N = %zu", c.size(), n);
    return make_error(Errc::kInvalidArgument, text);
  }
  RestPaddedFilter filter;
  if (method == Method::kOfi) {
    if (auto ok = detail::ensure_filter(filter, params.ofi_fc, params.fs); !ok) return ok;
  }
  weights_into(method, n, params, blended, &filter, c, scratch.first(n));
  return {};
}

}  // namespace

Expected<void> method_weights(Method method, std::size_t n, const EstimatorParams& params, bool ofi_blended,
                              std::span<double> c) {
  if (auto ok = check_length(n); !ok) return ok;
  std::vector<double> scratch(n);
  return checked_weights(method, n, params, ofi_blended, c, scratch);
}

double predicted_noise(std::span<const double> c, double sigma, double phi) {
  if (!std::isfinite(sigma) || !(sigma >= 0.0) || !(std::abs(phi) < 1.0))
    return std::numeric_limits<double>::quiet_NaN();
  // cᵀRc/σ² = Σ_k c_k² + 2·Σ_k c_k·p_k with p_k = Σ_{j<k} φ^(k−j)·c_j = φ·(p_{k−1} + c_{k−1}).
  double p = 0.0, q = 0.0;
  for (const double ck : c) {
    q += ck * (ck + 2.0 * p);
    p = phi * (p + ck);
  }
  return sigma * std::sqrt(std::max(q, 0.0));
}

double predicted_noise_rotated(std::span<const double> c, const Vec3& weights, const Vec3& sigma, const Vec3& phi) {
  // The three sensor axes in one pass: the recursions are independent chains, so interleaving
  // them costs little more than one (the pipeline calls this for every method of every segment).
  std::array<double, 3> f{}, p{}, q{};
  double total = 0.0;
  for (int l = 0; l < 3; ++l) {
    if (weights[l] == 0.0) continue;  // an axis that does not contribute (its σ, φ may be unset)
    if (!std::isfinite(sigma[l]) || !(sigma[l] >= 0.0) || !(std::abs(phi[l]) < 1.0))
      return std::numeric_limits<double>::quiet_NaN();
    f[static_cast<std::size_t>(l)] = phi[l];
  }
  for (const double ck : c) {
    for (std::size_t l = 0; l < 3; ++l) {
      q[l] += ck * (ck + 2.0 * p[l]);
      p[l] = f[l] * (p[l] + ck);
    }
  }
  for (int l = 0; l < 3; ++l) {
    const auto i = static_cast<std::size_t>(l);
    total += weights[l] * weights[l] * sigma[l] * sigma[l] * std::max(q[i], 0.0);
  }
  return std::sqrt(total);
}

// One cached weight vector. Parameters a method does not depend on are stored as 0, so that, for
// example, every CMS lookup with the same N and fs hits whatever OFI cut-off the stream uses.
struct NoiseWeightCache::Entry {
  Method method = Method::kCms;
  std::size_t n = 0;  // 0: unused slot
  double fs = 0.0;
  std::size_t rest_window = 0;
  double ofi_fc = 0.0;
  double ofi_beta = 0.0;
  bool ofi_blended = false;
  std::uint64_t used = 0;
  std::vector<double> c;

  bool matches(const Entry& key) const {
    return n == key.n && method == key.method && fs == key.fs && rest_window == key.rest_window &&
           ofi_fc == key.ofi_fc && ofi_beta == key.ofi_beta && ofi_blended == key.ofi_blended;
  }
};

NoiseWeightCache::NoiseWeightCache(std::size_t max_entries) : max_entries_(std::max<std::size_t>(1, max_entries)) {}
NoiseWeightCache::~NoiseWeightCache() = default;
NoiseWeightCache::NoiseWeightCache(NoiseWeightCache&&) noexcept = default;
NoiseWeightCache& NoiseWeightCache::operator=(NoiseWeightCache&&) noexcept = default;

Expected<std::span<const double>> NoiseWeightCache::weights(Method method, std::size_t n, const EstimatorParams& params,
                                                            bool ofi_blended) {
  Entry key;
  key.method = method;
  key.n = n;
  key.fs = params.fs;
  if (method == Method::kDdi || method == Method::kOfi) key.rest_window = params.rest_window;
  if (method == Method::kOfi) {
    key.ofi_fc = params.ofi_fc;
    key.ofi_blended = ofi_blended;
    if (ofi_blended) key.ofi_beta = params.ofi_beta;
  }
  ++tick_;
  for (Entry& e : entries_) {
    if (e.matches(key)) {
      e.used = tick_;
      return std::span<const double>(e.c);
    }
  }
  if (auto ok = detail::validate(method, n, params); !ok) return ok.error();
  if (auto ok = check_length(n); !ok) return ok.error();

  Entry* slot = nullptr;
  if (entries_.size() < max_entries_) {
    slot = &entries_.emplace_back();
  } else {
    slot = &*std::min_element(entries_.begin(), entries_.end(),
                              [](const Entry& x, const Entry& y) { return x.used < y.used; });
  }
  std::vector<double> c = std::move(slot->c);  // reuse the evicted entry's storage
  c.resize(n);
  if (scratch_.size() < n) scratch_.resize(n);
  *slot = key;
  slot->used = tick_;
  auto ok = checked_weights(method, n, params, ofi_blended, c, scratch_);
  slot->c = std::move(c);
  if (!ok) {
    slot->n = 0;  // never match a failed computation
    return ok.error();
  }
  return std::span<const double>(slot->c);
}

}  // namespace gaitd::core
