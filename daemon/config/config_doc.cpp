// gaitd_config_doc: docs/CONFIGURATION.md's [pipeline] key tables from the setting descriptors
// (settings.cpp), so the document cannot drift from the loader. The prose around the tables stays
// hand-written; each generated table follows a marker line
//     <!-- generated: [pipeline.ofi] from daemon/config/settings.cpp -->
//   gaitd_config_doc --check FILE   exit 1, naming each table that differs (ctest test_config_doc)
//   gaitd_config_doc --write FILE   rewrite those tables in place (build target config_doc)
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <set>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "daemon/config/settings.hpp"

namespace {

using gaitd::daemon::pipeline_tables;
using gaitd::daemon::settings_markdown;

struct Result {
  std::string text;                   // the document with every marked table regenerated
  std::vector<std::string> problems;  // tables that differ, markers that are missing or unknown
};

// The table a marker line names ("<!-- generated: [TABLE] from daemon/config/settings.cpp -->"), or "".
// (Plain string tests: GCC 12's <regex> trips -Wmaybe-uninitialized in the sanitizer builds.)
std::string marked_table(std::string_view line) {
  constexpr std::string_view kHead = "<!-- generated: [", kTail = "] from daemon/config/settings.cpp -->";
  if (!line.starts_with(kHead) || !line.ends_with(kTail) || line.size() <= kHead.size() + kTail.size()) return {};
  const std::string_view table = line.substr(kHead.size(), line.size() - kHead.size() - kTail.size());
  const bool plain =
      std::all_of(table.begin(), table.end(), [](char c) { return (c >= 'a' && c <= 'z') || c == '_' || c == '.'; });
  return plain ? std::string(table) : std::string();
}

Result regenerate(const std::string& document) {
  Result result;
  std::set<std::string> marked;
  std::istringstream in(document);
  std::string line;
  std::vector<std::string> lines;
  while (std::getline(in, line)) lines.push_back(line);
  for (std::size_t i = 0; i < lines.size(); ++i) {
    result.text += lines[i] + "\n";
    const std::string table = marked_table(lines[i]);
    if (table.empty()) continue;
    std::string committed;
    while (i + 1 < lines.size() && lines[i + 1].starts_with("|")) committed += lines[++i] + "\n";
    const bool known = std::find(pipeline_tables().begin(), pipeline_tables().end(), table) != pipeline_tables().end();
    if (!known) {
      result.problems.push_back("a marker names [" + table + "], which settings.cpp does not have");
      result.text += committed;
      continue;
    }
    if (!marked.insert(table).second) result.problems.push_back("[" + table + "] is marked twice");
    const std::string generated = settings_markdown(table);
    if (committed != generated)
      result.problems.push_back("the [" + table + "] table differs from settings.cpp; it should read:\n" + generated);
    result.text += generated;
  }
  for (std::string_view table : pipeline_tables())
    if (!marked.contains(std::string(table)))
      result.problems.push_back("no marker for [" + std::string(table) + "] (a table of settings.cpp)");
  return result;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string mode = argc == 3 ? argv[1] : "";
  if (mode != "--check" && mode != "--write") {
    std::fprintf(stderr, "usage: gaitd_config_doc --check|--write CONFIGURATION.md\n");
    return 2;
  }
  const std::string path = argv[2];
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::fprintf(stderr, "gaitd_config_doc: cannot read %s\n", path.c_str());
    return 2;
  }
  std::ostringstream text;
  text << in.rdbuf();
  const Result result = regenerate(text.str());
  if (mode == "--write") {
    if (result.text != text.str()) {
      std::ofstream out(path, std::ios::binary | std::ios::trunc);
      out << result.text;
      if (!out) {
        std::fprintf(stderr, "gaitd_config_doc: cannot write %s\n", path.c_str());
        return 2;
      }
    }
    // Regenerated tables are fixed now; missing or unknown markers need a person.
    int left = 0;
    for (const std::string& p : result.problems)
      if (p.find("differs") == std::string::npos) {
        std::cerr << path << ": " << p << "\n";
        ++left;
      }
    return left == 0 ? 0 : 1;
  }
  for (const std::string& p : result.problems) std::cerr << path << ": " << p << "\n";
  if (!result.problems.empty()) std::cerr << "Regenerate with: cmake --build --preset release --target config_doc\n";
  return result.problems.empty() ? 0 : 1;
}
