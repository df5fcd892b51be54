// The rest-padded zero-phase filter without materialised padding equals filtfilt over the padded
// signal built for real (METHODS.md OFI step 1), and its adjoint is its transpose.
#include <algorithm>
#include <cmath>
#include <gtest/gtest.h>
#include <random>
#include <vector>

#include "core/numeric/rest_padded_filter.hpp"
#include "test_support.hpp"

namespace gaitd::core {
namespace {

std::vector<double> closed_form(const RestPaddedFilter& f, const std::vector<double>& x, std::size_t rest) {
  const std::size_t n = x.size();
  std::array<double, 1> m_s{}, m_e{};
  for (std::size_t k = 0; k < rest; ++k) m_s[0] += x[k] / static_cast<double>(rest);
  for (std::size_t k = n - rest; k < n; ++k) m_e[0] += x[k] / static_cast<double>(rest);
  std::vector<double> out(n);
  rest_padded_filtfilt<1>(
      f, n, m_s, m_e, [&](std::size_t k, std::size_t) { return x[k]; }, out.data());
  return out;
}

double max_abs(const std::vector<double>& x) {
  double m = 0.0;
  for (double v : x) m = std::max(m, std::abs(v));
  return m;
}

struct Case {
  double fc, fs;
  std::size_t n, rest;
};

const Case kCases[] = {
    {0.01, 512.0, 871, 26},   // L = 51 200: the longest padding the defaults allow
    {0.001, 512.0, 400, 20},  // L = 512 000, beyond the defaults
    {0.05, 512.0, 300, 10},  {0.5, 120.0, 61, 6}, {2.0, 100.0, 7, 2}, {20.0, 100.0, 40, 40}, {0.3, 200.0, 2, 1},
};

TEST(RestPaddedFilter, EqualsFiltfiltOverMaterialisedPadding) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal;
  for (const Case& c : kCases) {
    auto f = make_rest_padded_filter(c.fc, c.fs);
    ASSERT_TRUE(f) << f.error().message;
    EXPECT_EQ(f->pad, static_cast<std::uint64_t>(std::ceil(c.fs / c.fc)));
    // A stroke-like signal with distinct rest levels at the two ends plus noise.
    std::vector<double> x(c.n);
    for (std::size_t k = 0; k < c.n; ++k) {
      const double t = static_cast<double>(k) / static_cast<double>(c.n);
      x[k] = 0.3 + 0.7 * t + std::sin(6.0 * t) + 0.05 * normal(rng);
    }
    const std::vector<double> ref = test::padded_filtfilt(f->q, x, c.rest, c.fs, c.fc);
    const std::vector<double> got = closed_form(*f, x, c.rest);
    const double scale = max_abs(ref);
    for (std::size_t k = 0; k < c.n; ++k) ASSERT_NEAR(got[k], ref[k], 1e-9 * scale) << "fc " << c.fc << " k " << k;
  }
}

TEST(RestPaddedFilter, RemovesAConstantExactly) {
  for (const Case& c : kCases) {
    auto f = make_rest_padded_filter(c.fc, c.fs);
    ASSERT_TRUE(f);
    const std::vector<double> got = closed_form(*f, std::vector<double>(c.n, 2.5), c.rest);
    for (double v : got) EXPECT_NEAR(v, 0.0, 1e-12);
  }
}

TEST(RestPaddedFilter, LanesAreIndependent) {
  auto f = make_rest_padded_filter(0.2, 100.0);
  ASSERT_TRUE(f);
  const std::size_t n = 50, rest = 5;
  std::vector<double> x0(n), x1(n), x2(n);
  for (std::size_t k = 0; k < n; ++k) {
    x0[k] = std::sin(0.1 * static_cast<double>(k));
    x1[k] = std::cos(0.3 * static_cast<double>(k)) + 1.0;
    x2[k] = static_cast<double>(k % 7);
  }
  std::array<double, 3> m_s{}, m_e{};
  const std::vector<double>* xs[3] = {&x0, &x1, &x2};
  for (int l = 0; l < 3; ++l) {
    for (std::size_t k = 0; k < rest; ++k) m_s[l] += (*xs[l])[k] / rest;
    for (std::size_t k = n - rest; k < n; ++k) m_e[l] += (*xs[l])[k] / rest;
  }
  std::vector<double> out(3 * n);
  rest_padded_filtfilt<3>(
      *f, n, m_s, m_e, [&](std::size_t k, std::size_t l) { return (*xs[l])[k]; }, out.data());
  for (int l = 0; l < 3; ++l) {
    const std::vector<double> single = closed_form(*f, *xs[l], rest);
    for (std::size_t k = 0; k < n; ++k) EXPECT_EQ(out[3 * k + l], single[k]);
  }
}

TEST(RestPaddedFilter, AdjointIsTheTranspose) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal;
  for (const Case& c : kCases) {
    auto f = make_rest_padded_filter(c.fc, c.fs);
    ASSERT_TRUE(f);
    // Column m of the linear map, against row m of the adjoint applied to g.
    std::vector<double> g(c.n);
    for (double& v : g) v = normal(rng);
    std::vector<double> adj = g;
    rest_padded_filtfilt_adjoint(*f, c.rest, adj);
    // Each column costs a materialised long-double run; fewer columns for the longest paddings.
    const std::size_t columns = f->pad > 10000 ? 6 : 25;
    const std::size_t step = std::max<std::size_t>(1, c.n / columns);
    for (std::size_t m = 0; m < c.n; m += step) {
      std::vector<double> e(c.n, 0.0);
      e[m] = 1.0;
      const std::vector<double> col = test::padded_filtfilt(f->q, e, c.rest, c.fs, c.fc);
      double expected = 0.0;
      for (std::size_t k = 0; k < c.n; ++k) expected += col[k] * g[k];
      EXPECT_NEAR(adj[m], expected, 1e-9 * (1.0 + std::abs(expected))) << "fc " << c.fc << " m " << m;
    }
  }
}

TEST(RestPaddedFilter, RejectsCutoffsWithoutAnExactPaddingLength) {
  auto tiny = make_rest_padded_filter(1e-300, 512.0);
  ASSERT_FALSE(tiny);
  EXPECT_EQ(tiny.error().code, Errc::kOutOfRange);
  auto nyquist = make_rest_padded_filter(256.0, 512.0);
  ASSERT_FALSE(nyquist);
  EXPECT_EQ(nyquist.error().code, Errc::kInvalidArgument);
}

}  // namespace
}  // namespace gaitd::core
