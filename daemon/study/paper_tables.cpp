#include "daemon/study/paper_tables.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <sstream>

namespace gaitd::study {

namespace paper_data {
extern const std::string_view kTable2;
extern const std::string_view kTable5;
extern const std::string_view kTableA1;
extern const std::string_view kTablesA2A7;
}  // namespace paper_data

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

// Rows of one embedded CSV: comments (#) and the header skipped.
Expected<std::vector<std::vector<double>>> numeric_rows(std::string_view text, std::string_view name,
                                                        std::size_t columns, std::vector<std::string>* labels,
                                                        std::size_t label_columns) {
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
      if (i < label_columns) {
        if (labels) labels->push_back(cells[i]);
        continue;
      }
      try {
        values.push_back(std::stod(cells[i]));
      } catch (const std::exception&) {
        return make_error(Errc::kCorrupt, std::string(name) + " line " + std::to_string(number) + ": '" + cells[i] +
                                              "' is not a number");
      }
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

Expected<PaperTables> load_paper_tables() {
  PaperTables t;
  {
    auto rows = numeric_rows(paper_data::kTable2, "table2_experiments.csv", 6, nullptr, 0);
    if (!rows) return rows.error();
    for (const auto& r : *rows)
      t.experiments.push_back({static_cast<int>(r[0]), r[1] / 100.0, r[2] / 100.0, r[3], r[4]});
  }
  {
    // Column 1 is the sensor name between two numeric columns: parsed here.
    std::stringstream ss{std::string(paper_data::kTableA1)};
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
      if (cells.size() != 7)
        return make_error(Errc::kCorrupt, "tableA1_static_rms_mm.csv line " + std::to_string(number) + ": 7 columns");
      PaperTables::Static s;
      try {
        s.window_s = std::stod(cells[0]);
        s.sensor = sensor_id(cells[1]);
        for (int m = 0; m < 5; ++m) s.rms_m[m] = std::stod(cells[2 + m]) * 1e-3;
      } catch (const std::exception&) {
        return make_error(Errc::kCorrupt,
                          "tableA1_static_rms_mm.csv line " + std::to_string(number) + ": not a number");
      }
      t.statics.push_back(s);
    }
  }
  {
    std::vector<std::string> labels;
    auto rows = numeric_rows(paper_data::kTablesA2A7, "tablesA2_A7_motion_rms_cm.csv", 8, &labels, 2);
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
  {
    std::vector<std::string> labels;
    auto rows = numeric_rows(paper_data::kTable5, "table5_peaks.csv", 10, &labels, 2);
    if (!rows) return rows.error();
    for (std::size_t i = 0; i < rows->size(); ++i) {
      const std::string sensor = sensor_id(labels[2 * i]);
      auto it = std::find_if(t.peaks.begin(), t.peaks.end(), [&](const auto& p) { return p.sensor == sensor; });
      if (it == t.peaks.end()) {
        t.peaks.push_back({sensor, {}, {}});
        it = t.peaks.end() - 1;
      }
      auto& target = labels[2 * i + 1] == "max" ? it->max : it->min;
      for (int e = 0; e < 8; ++e) target[e] = (*rows)[i][e];
    }
  }
  return t;
}

}  // namespace gaitd::study
