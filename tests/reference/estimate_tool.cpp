// estimate_tool: samples in, per-method displacement out, for the independent reference check
// (methods_ref.py). Not installed; a test helper.
//
//   estimate_tool --fs HZ --rest-window N [--ofi-fc HZ] [--ofi-close X] [--ofi-beta X]
//                 [--context P,Q] [--ofi-allowance X | --ofi-noise-allowance]
//                 [--methods all|cms,lri,...] [--noise SIGMA,PHI]  < samples.csv
//
// stdin: one sample per line, "ax,ay,az" (m/s²); blank lines and lines starting with '#' are
// skipped. With --context P,Q the first P samples are the rest before the segment and the last Q
// the rest after it (EstimatorParams::rest_context gets their counts and means); the segment is
// the samples in between. stdout: "method,dx,dy,dz,blend_x,blend_y,blend_z,finite[,noise_x,
// noise_y,noise_z]" with every number printed round-trip exact (%.17g). --noise adds the predicted
// 1-σ error of each axis for white-to-AR(1) noise r[j] = σ²·φ^|j| in every sample read (context
// included), from the weights of the branch the estimator took. OFI's closure allowance is
// --ofi-allowance on every axis, or with --ofi-noise-allowance 4·σv(T) for the --noise model, as the
// pipeline computes it (then printed first as "ofi_allowance,ax,ay,az").
// Exit codes: 0 ok, 2 usage, 3 unreadable input (the message names the line).
#include <CLI/CLI.hpp>
#include <charconv>
#include <cstdio>
#include <exception>
#include <iostream>
#include <string>
#include <string_view>
#include <vector>

#include "core/estimate/estimators.hpp"
#include "core/estimate/noise.hpp"

namespace {

using gaitd::core::Vec3;

bool parse_double(std::string_view text, double& out) {
  while (!text.empty() && (text.front() == ' ' || text.front() == '\t')) text.remove_prefix(1);
  while (!text.empty() && (text.back() == ' ' || text.back() == '\t' || text.back() == '\r')) text.remove_suffix(1);
  if (text.empty()) return false;
  if (text.front() == '+') text.remove_prefix(1);
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), out);
  return ec == std::errc() && end == text.data() + text.size();
}

bool parse_sample(const std::string& line, Vec3& out) {
  std::string_view rest(line);
  for (int l = 0; l < 3; ++l) {
    const std::size_t comma = rest.find(',');
    const bool last = l == 2;
    if (last != (comma == std::string_view::npos)) return false;
    if (!parse_double(rest.substr(0, comma), out[l])) return false;
    if (!last) rest.remove_prefix(comma + 1);
  }
  return true;
}

}  // namespace

namespace {

int run(int argc, char** argv) {
  using namespace gaitd::core;
  CLI::App app{"Per-method displacement of one segment read from stdin (test helper)"};
  EstimatorParams params;
  std::string methods_text = "all";
  std::vector<double> noise;
  std::vector<std::size_t> context;
  double allowance = 0.0;
  bool noise_allowance = false;
  app.add_option("--fs", params.fs, "sampling rate, Hz")->required();
  app.add_option("--rest-window", params.rest_window, "samples averaged at each end (DDI, OFI padding)")->required();
  app.add_option("--ofi-fc", params.ofi_fc, "OFI high-pass cut-off, Hz");
  app.add_option("--ofi-close", params.ofi_close, "OFI blend threshold");
  app.add_option("--ofi-beta", params.ofi_beta, "OFI arctangent blend steepness");
  app.add_option("--methods", methods_text, "all or a comma-separated list");
  app.add_option("--noise", noise, "SIGMA,PHI: also print the predicted noise per axis")->delimiter(',')->expected(2);
  app.add_option("--context", context, "P,Q: the first P and last Q samples are rest context")
      ->delimiter(',')
      ->expected(2);
  auto* fixed = app.add_option("--ofi-allowance", allowance, "OFI closure allowance on every axis, m/s");
  app.add_flag("--ofi-noise-allowance", noise_allowance, "OFI closure allowance 4·σv(T) from --noise")->excludes(fixed);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }

  MethodSet methods;
  if (methods_text == "all") {
    methods = MethodSet::all();
  } else {
    std::string_view rest(methods_text);
    while (!rest.empty()) {
      const std::size_t comma = rest.find(',');
      const std::string_view name = rest.substr(0, comma);
      const auto m = parse_method(name);
      if (!m) {
        std::fprintf(stderr, "estimate_tool: --methods: unknown method '%.*s'\n", static_cast<int>(name.size()),
                     name.data());
        return 2;
      }
      methods.insert(*m);
      rest = comma == std::string_view::npos ? std::string_view{} : rest.substr(comma + 1);
    }
  }

  std::vector<Vec3> samples;
  std::string line;
  std::size_t line_number = 0;
  while (std::getline(std::cin, line)) {
    ++line_number;
    if (line.empty() || line == "\r" || line.front() == '#') continue;
    Vec3 a;
    if (!parse_sample(line, a)) {
      std::fprintf(stderr, "estimate_tool: stdin line %zu: expected 'ax,ay,az', got '%s'\n", line_number,
                   line.substr(0, 80).c_str());
      return 3;
    }
    samples.push_back(a);
  }
  if (noise_allowance && noise.size() != 2) {
    std::fprintf(stderr, "estimate_tool: --ofi-noise-allowance needs --noise\n");
    return 2;
  }
  // The rest context: counts and means, the segment without it.
  std::vector<Vec3> all = samples;
  if (context.size() == 2) {
    const std::size_t p = context[0], q = context[1];
    if (p + q >= samples.size()) {
      std::fprintf(stderr, "estimate_tool: --context %zu,%zu leaves no segment of %zu samples\n", p, q, samples.size());
      return 2;
    }
    RestContext& rc = params.rest_context;
    rc.before = p;
    rc.after = q;
    for (std::size_t i = 0; i < p; ++i) rc.before_mean += samples[i] / static_cast<double>(p);
    for (std::size_t i = samples.size() - q; i < samples.size(); ++i)
      rc.after_mean += samples[i] / static_cast<double>(q);
    samples =
        std::vector<Vec3>(all.begin() + static_cast<std::ptrdiff_t>(p), all.end() - static_cast<std::ptrdiff_t>(q));
  }
  params.ofi_allowance = Vec3::Constant(allowance);

  EstimatorWorkspace workspace(samples.size());
  NoiseWeightCache cache;
  if (noise_allowance) {
    auto cv = cache.ofi_end_velocity(samples.size(), params);
    if (!cv) {
      std::fprintf(stderr, "estimate_tool: OFI end-velocity weights: %s\n", cv.error().message.c_str());
      return 2;
    }
    params.ofi_allowance =
        ofi_closure_allowance(*cv, Mat3::Identity(), Vec3::Constant(noise[0]), Vec3::Constant(noise[1]));
    std::printf("ofi_allowance,%.17g,%.17g,%.17g\n", params.ofi_allowance.x(), params.ofi_allowance.y(),
                params.ofi_allowance.z());
  }
  for (Method m : kAllMethods) {
    if (!methods.contains(m)) continue;
    auto r = estimate(m, samples, params, workspace);
    if (!r) {
      std::fprintf(stderr, "estimate_tool: %s: %s\n", method_name(m).data(), r.error().message.c_str());
      return 2;
    }
    std::printf("%s,%.17g,%.17g,%.17g,%d,%d,%d,%d", method_name(m).data(), r->displacement.x(), r->displacement.y(),
                r->displacement.z(), r->ofi_blended[0], r->ofi_blended[1], r->ofi_blended[2], r->finite);
    if (noise.size() == 2) {
      for (int l = 0; l < 3; ++l) {
        auto c = cache.weights(m, samples.size(), params, r->ofi_blended[l]);
        if (!c) {
          std::fprintf(stderr, "estimate_tool: weights: %s\n", c.error().message.c_str());
          return 2;
        }
        std::printf(",%.17g", predicted_noise(*c, noise[0], noise[1]));
      }
    }
    std::printf("\n");
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {  // std::bad_alloc on an absurdly long input, I/O failures
    std::fprintf(stderr, "estimate_tool: %s\n", e.what());
    return 1;
  }
}
