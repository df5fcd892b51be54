#pragma once
// Reads the seed paper's tables (tests/data/paper/*.csv) for tests: comment lines start with '#',
// the first other line is the header.
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace gaitd::test {

struct CsvTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;

  std::size_t column(const std::string& name) const {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return i;
    throw std::runtime_error("no column " + name);
  }
  double number(std::size_t row, const std::string& name) const { return std::stod(rows.at(row).at(column(name))); }
};

inline std::string source_dir() {
  const char* dir = std::getenv("GAITD_SOURCE_DIR");
  return dir != nullptr ? dir : GAITD_TEST_SOURCE_DIR;
}

inline CsvTable read_paper_table(const std::string& file) {
  const std::string path = source_dir() + "/tests/data/paper/" + file;
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  CsvTable table;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    if (table.header.empty())
      table.header = cells;
    else
      table.rows.push_back(cells);
  }
  return table;
}

}  // namespace gaitd::test
