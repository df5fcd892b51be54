#include "core/estimate/estimators.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "core/estimate/detail.hpp"
#include "core/numeric/scan.hpp"

namespace gaitd::core {

void EstimatorWorkspace::reserve(std::size_t max_samples) {
  if (max_samples <= capacity_) return;
  buf_.assign(detail::kWorkspacePerSample * max_samples, 0.0);
  capacity_ = max_samples;
  blend_n_ = 0;  // the cached weights lived in the old buffer
}

namespace detail {

namespace {

Error invalid(const char* text) {
  return make_error(Errc::kInvalidArgument, text);
}

}  // namespace

Expected<void> validate(Method method, std::size_t n, const EstimatorParams& params) {
  char text[200];
  if (n < 2) {
    std::snprintf(text, sizeof text, "estimate: a segment needs at least 2 samples (got %zu)", n);
    return invalid(text);
  }
  if (!std::isfinite(params.fs) || !(params.fs > 0.0)) {
    std::snprintf(text, sizeof text, "estimate: fs must be positive and finite (got %.9g Hz)", params.fs);
    return invalid(text);
  }
  if (params.rest_window < 1 || params.rest_window > n) {
    std::snprintf(text, sizeof text, "estimate: rest_window must be in [1, N = %zu] (got %zu)", n, params.rest_window);
    return invalid(text);
  }
  constexpr std::size_t kMaxContext = std::size_t{1} << 24;
  if (params.rest_context.before > kMaxContext || params.rest_context.after > kMaxContext) {
    std::snprintf(text, sizeof text, "estimate: rest_context may hold at most %zu samples each side (got %zu, %zu)",
                  kMaxContext, params.rest_context.before, params.rest_context.after);
    return invalid(text);
  }
  if (method == Method::kOfi) {
    if (!std::isfinite(params.ofi_fc) || !(params.ofi_fc > 0.0) || !(params.ofi_fc < 0.5 * params.fs)) {
      std::snprintf(text, sizeof text, "estimate: ofi_fc must be in (0, fs/2 = %.9g) Hz (got %.9g Hz)", 0.5 * params.fs,
                    params.ofi_fc);
      return invalid(text);
    }
    if (!std::isfinite(params.ofi_beta) || !(params.ofi_beta > 0.0)) {
      std::snprintf(text, sizeof text, "estimate: ofi_beta must be positive and finite (got %.9g)", params.ofi_beta);
      return invalid(text);
    }
    if (std::isnan(params.ofi_close) || !(params.ofi_close >= 0.0)) {
      std::snprintf(text, sizeof text, "estimate: ofi_close must be ≥ 0 (got %.9g)", params.ofi_close);
      return invalid(text);
    }
    for (int l = 0; l < 3; ++l) {
      if (!(params.ofi_allowance[l] >= 0.0)) {  // also refuses NaN
        std::snprintf(text, sizeof text, "estimate: ofi_allowance must be ≥ 0 on every axis (axis %d: %.9g m/s)", l,
                      params.ofi_allowance[l]);
        return invalid(text);
      }
    }
  }
  return {};
}

Expected<void> ensure_filter(RestPaddedFilter& cache, double fc, double fs) {
  if (cache.pad != 0 && cache.fc == fc && cache.fs == fs) return {};
  auto f = make_rest_padded_filter(fc, fs);
  if (!f) return f.error();
  cache = *f;
  return {};
}

RestLevels rest_levels(std::span<const Vec3> a, std::size_t rest, const RestContext& context) {
  RestLevels m;
  const std::size_t n = a.size();
  for (std::size_t k = 0; k < rest; ++k)
    for (std::size_t l = 0; l < 3; ++l) m.start[l] += a[k].coeff(static_cast<Eigen::Index>(l));
  for (std::size_t k = n - rest; k < n; ++k)
    for (std::size_t l = 0; l < 3; ++l) m.end[l] += a[k].coeff(static_cast<Eigen::Index>(l));
  const auto p = static_cast<double>(context.before), q = static_cast<double>(context.after);
  for (std::size_t l = 0; l < 3; ++l) {
    const auto i = static_cast<Eigen::Index>(l);
    // A mean times its count: the sum of the context samples, without the samples themselves.
    if (context.before > 0) m.start[l] += p * context.before_mean[i];
    if (context.after > 0) m.end[l] += q * context.after_mean[i];
    m.start[l] /= static_cast<double>(rest) + p;
    m.end[l] /= static_cast<double>(rest) + q;
  }
  return m;
}

}  // namespace detail

namespace {

constexpr std::size_t kLanes = 3;
using Lanes = scan::LaneArray<kLanes>;

// What every method kernel sees. The input is read in place (Vec3 = three contiguous doubles), the
// three axes side by side: each cumulative sum is a serial chain, and three independent chains
// per step keep the adder pipeline full.
struct Segment {
  const Vec3* a;
  std::size_t n;
  double h;
  Vec3* profile;  // null: no profile wanted
  double at(std::size_t k, std::size_t l) const { return a[k].coeff(static_cast<Eigen::Index>(l)); }
  // k/(N−1) = t[k]/T, by division so that the last node gives exactly 1.
  double ramp(std::size_t k) const { return static_cast<double>(k) / static_cast<double>(n - 1); }
  void put(std::size_t k, std::size_t l, double d) const { profile[k].coeffRef(static_cast<Eigen::Index>(l)) = d; }
};

// Trapezoid of the input per lane: I(a)[N−1].
Lanes trapezoid_total(const Segment& s) {
  return scan::trapezoid<kLanes>(
      s.n, s.h, [&](std::size_t k, std::size_t l) { return s.at(k, l); }, [](std::size_t, std::size_t, double) {});
}

// d = I(v) with v = I(x) for x(k, l) = any per-sample transform of the input, fused in one pass;
// vmap(k, l, v) turns the velocity into the integrand of the second integral (LRI/LRA/DDI).
template <bool kProfile, class Integrand, class VelocityMap>
Lanes double_trapezoid(const Segment& s, Integrand&& x, VelocityMap&& vmap) {
  const double half = 0.5 * s.h;
  Lanes v{}, vp{}, d{};
  for (std::size_t l = 0; l < kLanes; ++l) vp[l] = vmap(0, l, 0.0);
  for (std::size_t k = 1; k < s.n; ++k) {
    for (std::size_t l = 0; l < kLanes; ++l) {
      v[l] += half * (x(k - 1, l) + x(k, l));
      const double vn = vmap(k, l, v[l]);
      d[l] += half * (vp[l] + vn);
      vp[l] = vn;
      if constexpr (kProfile) s.put(k, l, d[l]);
    }
  }
  return d;
}

template <bool kProfile>
Lanes run_cms(const Segment& s) {
  return double_trapezoid<kProfile>(
      s, [&](std::size_t k, std::size_t l) { return s.at(k, l); },
      [](std::size_t, std::size_t, double v) { return v; });
}

// LRI: v'[k] = v[k]·(1 − t[k]/T), the multiplicative reset the paper's tables imply (METHODS.md).
template <bool kProfile>
Lanes run_lri(const Segment& s) {
  const double inv = 1.0 / static_cast<double>(s.n - 1);
  return double_trapezoid<kProfile>(
      s, [&](std::size_t k, std::size_t l) { return s.at(k, l); },
      [&](std::size_t k, std::size_t, double v) { return v * (static_cast<double>(s.n - 1 - k) * inv); });
}

// LRA: v'[k] = v[k] − v[N−1]·t[k]/T. The second pass recomputes v with the same operations as the
// first, so v'[N−1] is exactly 0.
template <bool kProfile>
Lanes run_lra(const Segment& s) {
  const Lanes vt = trapezoid_total(s);
  return double_trapezoid<kProfile>(
      s, [&](std::size_t k, std::size_t l) { return s.at(k, l); },
      [&](std::size_t k, std::size_t l, double v) { return v - vt[l] * s.ramp(k); });
}

// MSI: ā = I(a)[N−1]/T (the trapezoid mean: the corrected velocity returns exactly to 0), v = I(a − ā).
template <bool kProfile>
Lanes run_msi(const Segment& s) {
  const Lanes vt = trapezoid_total(s);
  const double t_total = static_cast<double>(s.n - 1) * s.h;
  Lanes mean{};
  for (std::size_t l = 0; l < kLanes; ++l) mean[l] = vt[l] / t_total;
  return double_trapezoid<kProfile>(
      s, [&](std::size_t k, std::size_t l) { return s.at(k, l) - mean[l]; },
      [](std::size_t, std::size_t, double v) { return v; });
}

detail::RestLevels rest_levels(const Segment& s, std::size_t rest, const RestContext& context) {
  return detail::rest_levels(std::span<const Vec3>(s.a, s.n), rest, context);
}

// DDI: remove the linear acceleration drift through the two rest-window means (placed at the
// windows' centres), integrate, then remove the velocity drift v_e·t/T with v_e the mean velocity
// over the segment's final rest window.
template <bool kProfile>
Lanes run_ddi(const Segment& s, std::size_t rest, const RestContext& context, double* v_buf) {
  const detail::RestLevels levels = rest_levels(s, rest, context);
  const Lanes& a_s = levels.start;
  const Lanes& a_e = levels.end;
  const detail::RestWindows windows = detail::rest_windows(s.n, rest, context);
  auto corrected = [&](std::size_t k, std::size_t l) {
    return s.at(k, l) - (a_s[l] + (a_e[l] - a_s[l]) * windows.ramp(k));
  };
  for (std::size_t l = 0; l < kLanes; ++l) v_buf[l] = 0.0;
  scan::trapezoid<kLanes>(s.n, s.h, corrected,
                          [&](std::size_t k, std::size_t l, double v) { v_buf[k * kLanes + l] = v; });
  Lanes v_e{};
  for (std::size_t k = s.n - rest; k < s.n; ++k)
    for (std::size_t l = 0; l < kLanes; ++l) v_e[l] += v_buf[k * kLanes + l];
  for (double& x : v_e) x /= static_cast<double>(rest);
  const double half = 0.5 * s.h;
  Lanes d{}, vp{};
  for (std::size_t l = 0; l < kLanes; ++l) vp[l] = v_buf[l];
  for (std::size_t k = 1; k < s.n; ++k) {
    const double r = s.ramp(k);
    for (std::size_t l = 0; l < kLanes; ++l) {
      const double vn = v_buf[k * kLanes + l] - v_e[l] * r;
      d[l] += half * (vp[l] + vn);
      vp[l] = vn;
      if constexpr (kProfile) s.put(k, l, d[l]);
    }
  }
  return d;
}

// The arctangent blend weights for (n, β) in the workspace, computed only when the key changes.
void ensure_blend(EstimatorWorkspace& ws, std::size_t n, double beta) {
  if (ws.blend_n_ == n && ws.blend_beta_ == beta) return;
  const detail::BlendCurve curve(n, beta);
  double* w = detail::view(ws).blend;
  for (std::size_t k = 0; k < n; ++k) w[k] = curve(k);
  ws.blend_n_ = n;
  ws.blend_beta_ = beta;
}

// OFI steps 1, 3 and 4 (step 2, the cut-off, comes in through params.ofi_fc).
template <bool kProfile>
Lanes run_ofi(const Segment& s, const EstimatorParams& p, EstimatorWorkspace& ws, std::array<bool, 3>& blended) {
  const detail::WorkspaceView buf = detail::view(ws);
  double* af = buf.lanes_a;
  double* v = buf.lanes_b;
  const std::size_t n = s.n;
  const detail::RestLevels levels = rest_levels(s, p.rest_window, p.rest_context);
  rest_padded_filtfilt<kLanes>(
      ws.ofi_filter_, n, levels.start, levels.end, [&](std::size_t k, std::size_t l) { return s.at(k, l); }, af);

  // Direct integration vd = S(af) from vd[0] = 0, with max |vd| for the closure test.
  Lanes peak{};
  for (std::size_t l = 0; l < kLanes; ++l) v[l] = 0.0;
  const Lanes vd_end = scan::simpson<kLanes>(
      n, s.h, [&](std::size_t k, std::size_t l) { return af[k * kLanes + l]; },
      [&](std::size_t k, std::size_t l, double x) {
        v[k * kLanes + l] = x;
        peak[l] = std::max(peak[l], std::abs(x));
      });
  // Closure test: the velocity returned to its initial value within the tolerance or within its
  // own noise (METHODS.md OFI step 3). The tolerance is a fraction of the segment's largest velocity
  // on any axis: an axis the motion hardly uses (a horizontal stroke's vertical) would otherwise be
  // held to its own tiny velocity, take the direct branch and integrate whatever offset is left on it.
  const double speed = *std::max_element(peak.begin(), peak.end());
  bool any = false;
  for (std::size_t l = 0; l < kLanes; ++l) {
    const double allowance = p.ofi_allowance[static_cast<Eigen::Index>(l)];
    blended[l] = std::abs(vd_end[l]) <= std::max(p.ofi_close * speed, allowance);
    any = any || blended[l];
  }

  if (any) {
    ensure_blend(ws, n, p.ofi_beta);
    const double* w = buf.blend;
    // Reverse integration vr[k] = −∫_{t[k]}^{T} af: Simpson on the reversed signal, so vr[N−1] = 0.
    // Node j of the reversed signal is node N−1−j; the blend is applied as each vr[k] appears.
    for (std::size_t l = 0; l < kLanes; ++l)
      if (blended[l]) v[(n - 1) * kLanes + l] = (1.0 - w[n - 1]) * v[(n - 1) * kLanes + l];  // + w·vr, vr = 0
    scan::simpson<kLanes>(
        n, s.h, [&](std::size_t j, std::size_t l) { return af[(n - 1 - j) * kLanes + l]; },
        [&](std::size_t j, std::size_t l, double r) {
          if (!blended[l]) return;
          const std::size_t k = n - 1 - j;
          double& x = v[k * kLanes + l];
          x = (1.0 - w[k]) * x + w[k] * (-r);
        });
  }

  // d = S(v).
  return scan::simpson<kLanes>(
      n, s.h, [&](std::size_t k, std::size_t l) { return v[k * kLanes + l]; },
      [&](std::size_t k, std::size_t l, double d) {
        if constexpr (kProfile) s.put(k, l, d);
      });
}

template <bool kProfile>
Lanes run(Method method, const Segment& s, const EstimatorParams& p, EstimatorWorkspace& ws,
          std::array<bool, 3>& blended) {
  switch (method) {
    case Method::kCms:
      return run_cms<kProfile>(s);
    case Method::kLri:
      return run_lri<kProfile>(s);
    case Method::kLra:
      return run_lra<kProfile>(s);
    case Method::kMsi:
      return run_msi<kProfile>(s);
    case Method::kDdi:
      return run_ddi<kProfile>(s, p.rest_window, p.rest_context, detail::view(ws).lanes_a);
    case Method::kOfi:
      return run_ofi<kProfile>(s, p, ws, blended);
  }
  return {};
}

bool all_finite(std::span<const Vec3> acc) {
  // x·0 is 0 for finite x and NaN for ±Inf/NaN; the sum stays 0 only if every sample is finite.
  // (Each coordinate separately: x + y may overflow for finite x and y.)
  double probe = 0.0;
  for (const Vec3& a : acc) probe += a.x() * 0.0 + a.y() * 0.0 + a.z() * 0.0;
  return probe == 0.0;
}

}  // namespace

std::size_t weight_count(std::size_t n, const EstimatorParams& params) {
  return params.rest_context.before + n + params.rest_context.after;
}

void prepare_estimate(Method method, std::size_t n, const EstimatorParams& params, EstimatorWorkspace& workspace) {
  // Only what estimate() would set up itself, and only for arguments it would accept.
  if (method != Method::kOfi || n > workspace.capacity() || !detail::validate(method, n, params)) return;
  if (!detail::ensure_filter(workspace.ofi_filter_, params.ofi_fc, params.fs)) return;
  ensure_blend(workspace, n, params.ofi_beta);
}

Expected<EstimateResult> estimate(Method method, std::span<const Vec3> acc, const EstimatorParams& params,
                                  EstimatorWorkspace& workspace, std::span<Vec3> profile) {
  const std::size_t n = acc.size();
  if (auto ok = detail::validate(method, n, params); !ok) return ok.error();
  char text[160];
  if (n > workspace.capacity()) {
    std::snprintf(text, sizeof text, "estimate: segment of %zu samples exceeds the workspace capacity %zu", n,
                  workspace.capacity());
    return make_error(Errc::kInvalidArgument, text);
  }
  if (!profile.empty() && profile.size() != n) {
    std::snprintf(text, sizeof text, "estimate: profile has %zu entries for a segment of %zu samples", profile.size(),
                  n);
    return make_error(Errc::kInvalidArgument, text);
  }
  if (method == Method::kOfi) {
    if (auto ok = detail::ensure_filter(workspace.ofi_filter_, params.ofi_fc, params.fs); !ok) return ok.error();
  }

  EstimateResult result;
  constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
  const RestContext& context = params.rest_context;
  const bool context_finite = (context.before == 0 || context.before_mean.allFinite()) &&
                              (context.after == 0 || context.after_mean.allFinite());
  if (!context_finite || !all_finite(acc)) {
    result.finite = false;
    result.displacement = Vec3::Constant(kNan);
    for (Vec3& d : profile) d = Vec3::Constant(kNan);
    return result;
  }

  const Segment s{acc.data(), n, 1.0 / params.fs, profile.empty() ? nullptr : profile.data()};
  if (s.profile != nullptr) s.profile[0] = Vec3::Zero();
  const Lanes d = s.profile != nullptr ? run<true>(method, s, params, workspace, result.ofi_blended)
                                       : run<false>(method, s, params, workspace, result.ofi_blended);
  result.displacement = Vec3(d[0], d[1], d[2]);
  // Finite input can still overflow (|a| near 1e308): never report such a result as finite.
  result.finite = result.displacement.allFinite();
  if (!result.finite) result.displacement = Vec3::Constant(kNan);
  return result;
}

}  // namespace gaitd::core
