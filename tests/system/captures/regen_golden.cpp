// regen_golden: rewrites tests/data/golden/*.chk from their captures (tests/data/golden/README.md).
// The only writer of golden files; the system test compares and never rewrites. Run it through the
// `regen_golden` CMake target, read the diff, and say in the commit why the output changed.
#include <cstdio>
#include <fstream>

#include "tests/system/support/golden.hpp"

int main(int argc, char** argv) {
  using namespace gaitd::system_test;
  const std::filesystem::path golden = argc > 1 ? std::filesystem::path(argv[1]) : source_dir() / "tests/data/golden";
  std::vector<std::filesystem::path> captures;
  for (const auto& e : std::filesystem::directory_iterator(golden))
    if (e.path().extension() == ".gaitcap") captures.push_back(e.path());
  std::sort(captures.begin(), captures.end());
  if (captures.empty()) {
    std::fprintf(stderr, "regen_golden: no .gaitcap in %s\n", golden.c_str());
    return 1;
  }
  const auto work = gaitd::daemon::test::unique_temp_dir("regen-golden");
  for (const auto& capture : captures) {
    const ReplayRun run = replay_capture(work / capture.stem(), capture);
    if (!run.output.finished || run.exit_code != 0) {
      std::fprintf(stderr, "regen_golden: replay of %s failed (exit %d):\n%s\n", capture.c_str(), run.exit_code,
                   run.log.c_str());
      return 1;
    }
    auto chk = capture;
    chk.replace_extension(".chk");
    std::ofstream out(chk, std::ios::trunc);
    out << golden_header(capture) << '\n';
    const auto lines = golden_lines(run.output.lines);
    for (const auto& l : lines) out << l << '\n';
    std::printf("%s: %zu objects\n", chk.c_str(), lines.size());
  }
  std::filesystem::remove_all(work);
  return 0;
}
