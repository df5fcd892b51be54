#include "daemon/study/reproduce.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "daemon/study/harness.hpp"
#include "daemon/study/motion_study.hpp"
#include "core/sim/paper_tables.hpp"
#include "daemon/study/static_study.hpp"

namespace gaitd::study {

ErrorStats ErrorStats::of(const std::vector<double>& errors) {
  ErrorStats s;
  s.n = errors.size();
  if (errors.empty()) return s;
  double sum = 0.0, sum2 = 0.0;
  for (double e : errors) {
    sum += e;
    sum2 += e * e;
  }
  const double n = static_cast<double>(errors.size());
  s.mean = sum / n;
  s.rms = std::sqrt(sum2 / n);
  s.sd = std::sqrt(std::max(0.0, sum2 / n - s.mean * s.mean));
  return s;
}

Expected<Reproduction> reproduce_paper(const ReproduceOptions& options, const Progress& progress) {
  if (options.profile != "paper-fit" && options.profile != "datasheet")
    return make_error(Errc::kInvalidArgument,
                      "--profile: expected paper-fit or datasheet (got '" + options.profile + "')");
  if (options.repetitions < 1) return make_error(Errc::kInvalidArgument, "--repetitions: must be at least 1");
  for (const auto& s : options.sensors)
    if (!find_sensor(s)) return make_error(Errc::kInvalidArgument, "--sensors: unknown sensor '" + s + "'");
  for (int e : options.experiments)
    if (e < 1 || e > 8)
      return make_error(Errc::kInvalidArgument, "--experiments: " + std::to_string(e) + " is not 1..8");
  const auto start = std::chrono::steady_clock::now();
  Reproduction result;
  result.options = options;
  if (options.run_static)
    if (auto ok = run_static(options, result, progress); !ok) return ok.error();
  if (options.run_motion)
    if (auto ok = run_motion(options, result, progress); !ok) return ok.error();
  auto paper = load_paper_tables();
  if (!paper) return paper.error();
  compute_fits(*paper, result);
  result.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace gaitd::study
