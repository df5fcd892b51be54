#include "daemon/study/command.hpp"

#include "daemon/offline/report.hpp"
#include "core/sim/paper_tables.hpp"
#include "daemon/study/reproduction_report.hpp"
#include "daemon/study/static_study.hpp"
#include "daemon/study/tables.hpp"

namespace gaitd::study {

int run_reproduce(const ReproduceArgs& args, std::ostream& out, std::ostream& err) {
  auto paper = load_paper_tables();
  if (!paper) {
    err << "reproduce: " << paper.error().message << '\n';
    return 1;
  }
  if (args.fit) {
    if (auto ok = fit_profiles(*paper, args.options, out); !ok) {
      err << "reproduce: " << ok.error().message << '\n';
      return 1;
    }
    return 0;
  }
  Progress progress;
  if (!args.quiet) progress = [&err](std::string_view what) { err << "reproduce: " << what << '\n'; };
  auto result = reproduce_paper(args.options, progress);
  if (!result) {
    err << "reproduce: " << result.error().message << '\n';
    return result.error().code == Errc::kInvalidArgument ? 2 : 1;
  }
  out << markdown_tables(*result, *paper);
  if (!args.output_dir.empty())
    if (auto ok = write_tables(*result, *paper, args.output_dir); !ok) {
      err << "reproduce: " << ok.error().message << '\n';
      return 1;
    }
  if (!args.report_html.empty()) {
    if (auto ok = offline::write_report_file(args.report_html, render_reproduction_report(*result, *paper)); !ok) {
      err << "reproduce: " << ok.error().message << '\n';
      return 1;
    }
  }
  return 0;
}

}  // namespace gaitd::study
