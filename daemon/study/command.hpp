#pragma once
// `gaitctl reproduce --paper`: the command's arguments and its run (the tables on stdout, the files
// and the report on request, or --fit-profiles).
#include <ostream>
#include <string>

#include "daemon/study/reproduce.hpp"

namespace gaitd::study {

struct ReproduceArgs {
  ReproduceOptions options;
  std::string output_dir;   // "" = no files
  std::string report_html;  // "" = no report
  bool fit = false;         // --fit-profiles
  bool quiet = false;
};

// The command: exit codes per DESIGN.md §4 (0 ok, 1 runtime failure, 2 usage).
int run_reproduce(const ReproduceArgs& args, std::ostream& out, std::ostream& err);

}  // namespace gaitd::study
