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

// Adds the weights of the two rest-window means, ∂D/∂a_s = to_start and ∂D/∂a_e = to_end, to the
// samples they average. c is the whole weight vector (context included), g0 the index of a[0].
void spread_levels(std::span<double> c, std::size_t g0, std::size_t n, std::size_t rest,
                   const detail::RestWindows& windows, double to_start, double to_end) {
  const double start = to_start / static_cast<double>(windows.start_count);
  const double end = to_end / static_cast<double>(windows.end_count);
  for (std::size_t i = 0; i < windows.start_count; ++i) c[i] += start;
  for (std::size_t i = g0 + n - rest; i < c.size(); ++i) c[i] += end;
}

// c: weights of every sample the estimate depends on (weight_count(): context before, the n
// segment samples, context after); g: scratch of size n.
void weights_into(Method method, std::size_t n, const EstimatorParams& p, bool blended, const RestPaddedFilter* filter,
                  std::span<double> c, std::span<double> g) {
  const double h = 1.0 / p.fs;
  const std::size_t g0 = p.rest_context.before;
  std::fill(c.begin(), c.end(), 0.0);  // context samples: only DDI and OFI read them
  const std::span<double> cs = c.subspan(g0, n);
  auto last = [n](std::size_t k) { return k == n - 1 ? 1.0 : 0.0; };  // D = d[N−1]
  auto from_g = [&](std::size_t k) { return g[k]; };
  switch (method) {
    case Method::kCms:  // d = I(I(a))
      trap_t(n, h, last, g);
      trap_t(n, h, from_g, cs);
      return;
    case Method::kLri:  // d = I(diag(1 − t/T)·I(a))
      trap_t(n, h, last, g);
      for (std::size_t k = 0; k < n; ++k) g[k] *= static_cast<double>(n - 1 - k) / static_cast<double>(n - 1);
      trap_t(n, h, from_g, cs);
      return;
    case Method::kLra: {  // v' = v − v[N−1]·t/T: the adjoint moves Σ (t/T)·g' onto v[N−1]
      trap_t(n, h, last, g);
      double moved = 0.0;
      for (std::size_t k = 0; k < n; ++k) moved += ramp(k, n) * g[k];
      g[n - 1] -= moved;
      trap_t(n, h, from_g, cs);
      return;
    }
    case Method::kMsi: {      // v = I(a) − ā·I(1), I(1)[k] = t[k], ā = I(a)[N−1]/T, d = I(v)
      trap_t(n, h, last, g);  // ∂D/∂v; also Iᵀ·e_{N−1}, the weights of I(a)[N−1]
      double through_mean = 0.0;
      for (std::size_t k = 0; k < n; ++k) through_mean += g[k] * ramp(k, n);  // g·t / T
      trap_t(n, h, from_g, cs);
      for (std::size_t k = 0; k < n; ++k) cs[k] -= through_mean * g[k];
      return;
    }
    case Method::kDdi: {
      const std::size_t rest = p.rest_window;
      const double inv_rest = 1.0 / static_cast<double>(rest);
      const detail::RestWindows windows = detail::rest_windows(n, rest, p.rest_context);
      trap_t(n, h, last, g);  // ∂D/∂v'
      double to_ve = 0.0;     // v' = v − v_e·t/T, v_e = mean of v over the segment's last window
      for (std::size_t k = 0; k < n; ++k) to_ve += ramp(k, n) * g[k];
      for (std::size_t k = n - rest; k < n; ++k) g[k] -= to_ve * inv_rest;
      trap_t(n, h, from_g, cs);         // ∂D/∂(a − drift)
      double to_as = 0.0, to_ae = 0.0;  // drift = a_s·(1 − r) + a_e·r
      for (std::size_t k = 0; k < n; ++k) {
        const double r = windows.ramp(k);
        to_as += (1.0 - r) * cs[k];
        to_ae += r * cs[k];
      }
      spread_levels(c, g0, n, rest, windows, -to_as, -to_ae);
      return;
    }
    case Method::kOfi: {
      simp_t(n, h, last, g);  // ∂D/∂v, d = S(v)
      if (blended) {
        // v = (1 − w)·vd + w·vr, vd = S(af), vr = −Rev·S·Rev·af.
        const detail::BlendCurve w(n, p.ofi_beta);
        simp_t(
            n, h, [&](std::size_t k) { return (1.0 - w(k)) * g[k]; }, cs);
        scan::simpson_adjoint(
            n, h, [&](std::size_t j) { return w(n - 1 - j) * g[n - 1 - j]; },
            [&](std::size_t m, double x) { cs[n - 1 - m] -= x; });
      } else {
        simp_t(n, h, from_g, cs);
      }
      const PaddingLevelWeights levels = rest_padded_filtfilt_adjoint_levels(*filter, cs);
      spread_levels(c, g0, n, p.rest_window, detail::rest_windows(n, p.rest_window, p.rest_context), levels.start,
                    levels.end);
      return;
    }
  }
}

// Weights are allocated per N (estimate() is bounded by its workspace instead): refuse lengths no
// segment can have rather than let a corrupted N throw std::bad_alloc.
constexpr std::size_t kMaxWeightSamples = std::size_t{1} << 24;

Expected<void> check_length(std::size_t n, const EstimatorParams& params) {
  // Each term is bounded by validate() (context ≤ 2²⁴), so the sum cannot wrap.
  if (n <= kMaxWeightSamples && weight_count(n, params) <= 2 * kMaxWeightSamples) return {};
  char text[160];
  std::snprintf(text, sizeof text, "method_weights: N = %zu (+ %zu context samples) exceeds the supported %zu samples",
                n, params.rest_context.before + params.rest_context.after, kMaxWeightSamples);
  return make_error(Errc::kOutOfRange, text);
}

// The weights of vd(T) = S(af)[N−1]: Sᵀe pulled back through the filter (c as in weights_into).
void end_velocity_into(std::size_t n, const EstimatorParams& p, const RestPaddedFilter& filter, std::span<double> c) {
  const std::size_t g0 = p.rest_context.before;
  std::fill(c.begin(), c.end(), 0.0);
  const std::span<double> cs = c.subspan(g0, n);
  simp_t(
      n, 1.0 / p.fs, [n](std::size_t k) { return k == n - 1 ? 1.0 : 0.0; }, cs);
  const PaddingLevelWeights levels = rest_padded_filtfilt_adjoint_levels(filter, cs);
  spread_levels(c, g0, n, p.rest_window, detail::rest_windows(n, p.rest_window, p.rest_context), levels.start,
                levels.end);
}

// What a weight vector is of: a method's displacement, or OFI's direct-branch end velocity.
enum class Quantity : std::uint8_t { kDisplacement, kOfiEndVelocity };

Expected<void> checked_weights(Quantity quantity, Method method, std::size_t n, const EstimatorParams& params,
                               bool blended, std::span<double> c, std::span<double> scratch) {
  if (auto ok = detail::validate(method, n, params); !ok) return ok;
  if (c.size() != weight_count(n, params)) {
    char text[160];
    std::snprintf(text, sizeof text,
                  "method_weights: output has %zu entries for N = %zu with %zu + %zu context samples", c.size(), n,
                  params.rest_context.before, params.rest_context.after);
    return make_error(Errc::kInvalidArgument, text);
  }
  RestPaddedFilter filter;
  if (method == Method::kOfi) {
    if (auto ok = detail::ensure_filter(filter, params.ofi_fc, params.fs); !ok) return ok;
  }
  if (quantity == Quantity::kOfiEndVelocity)
    end_velocity_into(n, params, filter, c);
  else
    weights_into(method, n, params, blended, &filter, c, scratch.first(n));
  return {};
}

}  // namespace

Expected<void> method_weights(Method method, std::size_t n, const EstimatorParams& params, bool ofi_blended,
                              std::span<double> c) {
  if (auto ok = detail::validate(method, n, params); !ok) return ok;
  if (auto ok = check_length(n, params); !ok) return ok;
  std::vector<double> scratch(n);
  return checked_weights(Quantity::kDisplacement, method, n, params, ofi_blended, c, scratch);
}

Expected<void> ofi_end_velocity_weights(std::size_t n, const EstimatorParams& params, std::span<double> c) {
  if (auto ok = detail::validate(Method::kOfi, n, params); !ok) return ok;
  if (auto ok = check_length(n, params); !ok) return ok;
  return checked_weights(Quantity::kOfiEndVelocity, Method::kOfi, n, params, false, c, {});
}

Vec3 ofi_closure_allowance(std::span<const double> c, const Mat3& rotation, const Vec3& sigma, const Vec3& phi) {
  Vec3 allowance;
  for (int l = 0; l < 3; ++l) {
    const double s = predicted_noise_rotated(c, rotation.row(l).transpose(), sigma, phi);
    // Unusable noise parameters (NaN): no allowance, the tolerance alone decides.
    allowance[l] = s >= 0.0 ? kOfiBlendSigmas * s : 0.0;
  }
  return allowance;
}

double predicted_noise(std::span<const double> c, double sigma, double phi) {
  if (!std::isfinite(sigma) || !(sigma >= 0.0) || !(std::abs(phi) < 1.0))
    return std::numeric_limits<double>::quiet_NaN();
  // cᵀRc/σ² = Σ_k c_k² + 2·Σ_k c_k·p_k with p_k = Σ_{j<k} φ^(k−j)·c_j = φ·(p_{k−1} + c_{k−1}).
  return sigma * std::sqrt(detail::quadratic_form(
                     c.size(), [&](std::size_t k) { return c[k]; }, phi));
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
    if (weights[l] == 0.0) continue;  // 0·NaN would be NaN
    total += weights[l] * weights[l] * sigma[l] * sigma[l] * std::max(q[i], 0.0);
  }
  return std::sqrt(total);
}

// One cached weight vector. Parameters a method does not depend on are stored as 0, so that, for
// example, every CMS lookup with the same N and fs hits whatever OFI cut-off the stream uses.
struct NoiseWeightCache::Entry {
  Quantity quantity = Quantity::kDisplacement;
  Method method = Method::kCms;
  std::size_t n = 0;  // 0: unused slot
  double fs = 0.0;
  std::size_t rest_window = 0;
  std::size_t before = 0;  // rest context counts: they set the vector's length for every method
  std::size_t after = 0;
  double ofi_fc = 0.0;
  double ofi_beta = 0.0;
  bool ofi_blended = false;
  std::uint64_t used = 0;
  std::vector<double> c;

  bool matches(const Entry& key) const {
    return n == key.n && quantity == key.quantity && method == key.method && fs == key.fs &&
           rest_window == key.rest_window && before == key.before && after == key.after && ofi_fc == key.ofi_fc &&
           ofi_beta == key.ofi_beta && ofi_blended == key.ofi_blended;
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
  key.before = params.rest_context.before;
  key.after = params.rest_context.after;
  if (method == Method::kDdi || method == Method::kOfi) key.rest_window = params.rest_window;
  if (method == Method::kOfi) {
    key.ofi_fc = params.ofi_fc;
    key.ofi_blended = ofi_blended;
    if (ofi_blended) key.ofi_beta = params.ofi_beta;
  }
  return lookup(key, params);
}

Expected<std::span<const double>> NoiseWeightCache::ofi_end_velocity(std::size_t n, const EstimatorParams& params) {
  Entry key;
  key.quantity = Quantity::kOfiEndVelocity;
  key.method = Method::kOfi;
  key.n = n;
  key.fs = params.fs;
  key.before = params.rest_context.before;
  key.after = params.rest_context.after;
  key.rest_window = params.rest_window;
  key.ofi_fc = params.ofi_fc;
  return lookup(key, params);
}

Expected<std::span<const double>> NoiseWeightCache::lookup(const Entry& key, const EstimatorParams& params) {
  const std::size_t n = key.n;
  ++tick_;
  for (Entry& e : entries_) {
    if (e.matches(key)) {
      e.used = tick_;
      return std::span<const double>(e.c);
    }
  }
  if (auto ok = detail::validate(key.method, n, params); !ok) return ok.error();
  if (auto ok = check_length(n, params); !ok) return ok.error();
  const std::size_t count = weight_count(n, params);

  Entry* slot = nullptr;
  if (entries_.size() < max_entries_) {
    slot = &entries_.emplace_back();
  } else {
    slot = &*std::min_element(entries_.begin(), entries_.end(),
                              [](const Entry& x, const Entry& y) { return x.used < y.used; });
  }
  std::vector<double> c = std::move(slot->c);  // reuse the evicted entry's storage
  c.resize(count);
  if (scratch_.size() < n) scratch_.resize(n);
  *slot = key;
  slot->used = tick_;
  auto ok = checked_weights(key.quantity, key.method, n, params, key.ofi_blended, c, scratch_);
  slot->c = std::move(c);
  if (!ok) {
    slot->n = 0;  // never match a failed computation
    return ok.error();
  }
  return std::span<const double>(slot->c);
}

}  // namespace gaitd::core
