#include "core/sim/paper_tables.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <initializer_list>
#include <set>
#include <sstream>

#include "core/sim/paper_data.hpp"

namespace gaitd::core::sim {

namespace {

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::string cell;
  std::stringstream ss(line);
  while (std::getline(ss, cell, sep)) out.push_back(cell);
  return out;
}

// The whole cell is a finite number. from_chars: the locale's decimal separator does not apply, and
// it rounds exactly as the compiler does a literal, so a value is bit-identical to the number written.
bool parse_number(const std::string& cell, double& out) {
  const char* end = cell.data() + cell.size();
  const auto [ptr, ec] = std::from_chars(cell.data(), end, out);
  return ec == std::errc() && ptr == end && std::isfinite(out);
}

// Rows of one embedded CSV: comments (#) and the header skipped. The cells at label_columns go to
// `labels` (row by row), every other cell must be a number.
Expected<std::vector<std::vector<double>>> numeric_rows(std::string_view text, std::string_view name,
                                                        std::size_t columns, std::vector<std::string>* labels,
                                                        std::initializer_list<std::size_t> label_columns) {
  std::vector<std::vector<double>> rows;
  std::stringstream ss{std::string(text)};
  std::string line;
  bool header = true;
  int number = 0;
  while (std::getline(ss, line)) {
    ++number;
    if (line.empty() || line[0] == '#') continue;
    if (header) {
      header = false;
      continue;
    }
    auto cells = split(line, ',');
    if (cells.size() != columns)
      return make_error(Errc::kCorrupt, std::string(name) + " line " + std::to_string(number) + ": expected " +
                                            std::to_string(columns) + " columns");
    std::vector<double> values;
    for (std::size_t i = 0; i < cells.size(); ++i) {
      if (std::find(label_columns.begin(), label_columns.end(), i) != label_columns.end()) {
        if (labels) labels->push_back(cells[i]);
        continue;
      }
      double value = 0.0;
      if (!parse_number(cells[i], value))
        return make_error(Errc::kCorrupt, std::string(name) + " line " + std::to_string(number) + ": '" + cells[i] +
                                              "' is not a number");
      values.push_back(value);
    }
    rows.push_back(std::move(values));
  }
  return rows;
}

// Paper sensor names → ours (Table A1 calls LS "LN"; the CSV already says LS).
std::string sensor_id(const std::string& paper) {
  return lower(paper == "LN" ? std::string("LS") : paper);
}

// Which Table A2–A7 row an experiment is: short/large × effective time (Exp 8 is tabulated at 0.5 s).
int experiment_of(const std::string& range, double time_s) {
  const int base = range == "short" ? 0 : 4;
  if (std::abs(time_s - 4.1) < 1e-6) return base + 1;
  if (std::abs(time_s - 1.7) < 1e-6) return base + 2;
  if (std::abs(time_s - 0.9) < 1e-6) return base + 3;
  if (std::abs(time_s - 0.5) < 1e-6) return base + 4;
  return 0;
}

// The rows the scenario and the study look up: a table that lost or gained one is an error here, not
// a lookup that silently finds nothing (or a stroke built from the wrong row).
Expected<void> check_shape(const PaperTables& t, const std::set<std::string>& peak_rows) {
  auto missing = [](const std::string& what) { return make_error(Errc::kCorrupt, what); };
  if (t.experiments.size() != 8) return missing("table2_experiments.csv: expected 8 experiments");
  for (int id = 1; id <= 8; ++id)
    if (t.experiments[static_cast<std::size_t>(id - 1)].id != id)
      return missing("table2_experiments.csv: row " + std::to_string(id) + " is not experiment " + std::to_string(id));
  if (peak_rows.size() != 6 || t.peaks.size() != 3)
    return missing("table5_peaks.csv: expected a max and a min row for each of XS, LS and WR");
  if (t.motion.size() != 24) return missing("tablesA2_A7_motion_rms_cm.csv: expected 24 rows (3 sensors x 8)");
  for (const char* sensor : {"xs", "ls", "wr"}) {
    if (t.find_peaks(sensor) == nullptr) return missing(std::string("table5_peaks.csv: no rows for ") + sensor);
    for (int e = 1; e <= 8; ++e)
      if (t.find_motion(sensor, e) == nullptr)
        return missing(std::string("tablesA2_A7_motion_rms_cm.csv: no row for ") + sensor + " experiment " +
                       std::to_string(e));
    for (double window : {0.2, 0.4, 0.8, 1.6})  // the a·t³ fit's windows
      if (t.find_static(sensor, window) == nullptr)
        return missing(std::string("tableA1_static_rms_mm.csv: no row for ") + sensor + " at " +
                       std::to_string(window) + " s");
  }
  return {};
}

}  // namespace

const PaperTables::Static* PaperTables::find_static(std::string_view sensor, double window_s) const {
  for (const auto& s : statics)
    if (s.sensor == sensor && std::abs(s.window_s - window_s) < 1e-9) return &s;
  return nullptr;
}
const PaperTables::Motion* PaperTables::find_motion(std::string_view sensor, int experiment) const {
  for (const auto& m : motion)
    if (m.sensor == sensor && m.experiment == experiment) return &m;
  return nullptr;
}
const PaperTables::Experiment* PaperTables::find_experiment(int id) const {
  for (const auto& e : experiments)
    if (e.id == id) return &e;
  return nullptr;
}
const PaperTables::Peaks* PaperTables::find_peaks(std::string_view sensor) const {
  for (const auto& p : peaks)
    if (p.sensor == sensor) return &p;
  return nullptr;
}

Expected<PaperTables> parse_paper_tables(const PaperTableTexts& texts) {
  PaperTables t;
  {
    auto rows = numeric_rows(texts.table2, "table2_experiments.csv", 6, nullptr, {});
    if (!rows) return rows.error();
    for (const auto& r : *rows)
      t.experiments.push_back({static_cast<int>(r[0]), r[1] / 100.0, r[2] / 100.0, r[3], r[4]});
  }
  {
    std::vector<std::string> labels;  // column 1, the sensor, between the time and the methods
    auto rows = numeric_rows(texts.table_a1, "tableA1_static_rms_mm.csv", 7, &labels, {1});
    if (!rows) return rows.error();
    for (std::size_t i = 0; i < rows->size(); ++i) {
      const auto& r = (*rows)[i];
      PaperTables::Static s;
      s.window_s = r[0];
      s.sensor = sensor_id(labels[i]);
      for (int m = 0; m < 5; ++m) s.rms_m[m] = r[1 + m] * 1e-3;
      t.statics.push_back(s);
    }
  }
  {
    std::vector<std::string> labels;
    auto rows = numeric_rows(texts.tables_a2_a7, "tablesA2_A7_motion_rms_cm.csv", 8, &labels, {0, 1});
    if (!rows) return rows.error();
    for (std::size_t i = 0; i < rows->size(); ++i) {
      const auto& r = (*rows)[i];
      PaperTables::Motion m;
      m.sensor = sensor_id(labels[2 * i]);
      m.time_s = r[0];
      m.experiment = experiment_of(labels[2 * i + 1], r[0]);
      for (int k = 0; k < 5; ++k) m.rms_m[k] = r[1 + k] / 100.0;
      t.motion.push_back(m);
    }
  }
  std::set<std::string> peak_rows;  // "ls:max", …
  {
    std::vector<std::string> labels;
    auto rows = numeric_rows(texts.table5, "table5_peaks.csv", 10, &labels, {0, 1});
    if (!rows) return rows.error();
    for (std::size_t i = 0; i < rows->size(); ++i) {
      const std::string sensor = sensor_id(labels[2 * i]);
      auto it = std::find_if(t.peaks.begin(), t.peaks.end(), [&](const auto& p) { return p.sensor == sensor; });
      if (it == t.peaks.end()) {
        t.peaks.push_back({sensor, {}, {}});
        it = t.peaks.end() - 1;
      }
      const std::string& stat = labels[2 * i + 1];
      if (stat != "max" && stat != "min")
        return make_error(Errc::kCorrupt, "table5_peaks.csv: stat '" + stat + "' is neither max nor min");
      if (!peak_rows.insert(sensor + ":" + stat).second)
        return make_error(Errc::kCorrupt, "table5_peaks.csv: two " + stat + " rows for " + sensor);
      auto& target = stat == "max" ? it->max : it->min;
      for (int e = 0; e < 8; ++e) target[e] = (*rows)[i][e];
    }
  }
  if (auto shaped = check_shape(t, peak_rows); !shaped) return shaped.error();
  return t;
}

Expected<PaperTables> load_paper_tables() {
  return parse_paper_tables({paper_data::kTable2, paper_data::kTable5, paper_data::kTableA1, paper_data::kTablesA2A7});
}

const Expected<PaperTables>& paper_tables() {
  static const Expected<PaperTables> tables = load_paper_tables();
  return tables;
}

}  // namespace gaitd::core::sim
