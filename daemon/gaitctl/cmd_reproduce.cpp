// gaitctl reproduce --paper [--repetitions N] [--seed S] [--profile paper-fit|datasheet]
//                   [--output DIR] [--report FILE.html] [--fit-profiles] [--quiet]
// The seed paper's study through the full stack (docs/VALIDATION.md).
#include <CLI/CLI.hpp>
#include <iostream>
#include <memory>

#include "daemon/gaitctl/command.hpp"
#include "daemon/study/command.hpp"

namespace gaitd::gaitctl {
namespace {

struct ReproduceCliOptions {
  bool paper = false;
  study::ReproduceArgs args;
};

Run setup(CLI::App& sub, const GlobalOptions& /*global*/) {
  auto o = std::make_shared<ReproduceCliOptions>();
  sub.add_flag("--paper", o->paper, "reproduce the seed paper (Alvarez et al., Sensors 2018)")->required();
  sub.add_option("--repetitions", o->args.options.repetitions, "strokes per experiment and sensor (default 50)")
      ->check(CLI::Range(1, 100000));
  sub.add_option("--seed", o->args.options.seed, "simulator seed (default 1)");
  sub.add_option("--profile", o->args.options.profile, "sensor profiles: paper-fit (default) or datasheet")
      ->check(CLI::IsMember({"paper-fit", "datasheet"}));
  sub.add_option("--static-duration", o->args.options.static_duration_s,
                 "device seconds of rest per sensor for the static experiment (default 600)")
      ->check(CLI::Range(10.0, 1e6));
  sub.add_option("--static-recordings", o->args.options.static_recordings,
                 "independent recordings (each calibrated on its own) the rest is split into (default 10)")
      ->check(CLI::Range(1, 1000));
  sub.add_option("--output", o->args.output_dir, "write CSV and Markdown tables into DIR");
  sub.add_option("--report", o->args.report_html, "write the self-contained HTML report");
  sub.add_flag("--fit-profiles", o->args.fit, "fit the paper-fit profiles to Table A1 and print the parameters");
  sub.add_flag("--quiet", o->args.quiet, "no progress on stderr");
  return [o] { return study::run_reproduce(o->args, std::cout, std::cerr); };
}

}  // namespace

extern const Command kReproduceCommand;
const Command kReproduceCommand{"reproduce", "re-run the seed paper's study through the full stack", &setup};

}  // namespace gaitd::gaitctl
