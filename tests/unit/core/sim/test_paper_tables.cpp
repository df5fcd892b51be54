// The seed paper's tables in one place (core/sim/paper_tables.hpp): what is compiled in is
// tests/data/paper cell for cell, read here by the tests' own CSV reader; a CSV that changes shape
// (a column, a row, a sensor) fails here and in parse_paper_tables, and the paper scenario's strokes
// are built from the same parse the study compares against.
#include <gtest/gtest.h>
#include <string>
#include <vector>

#include "core/sim/paper_data.hpp"
#include "core/sim/paper_tables.hpp"
#include "core/sim/scenario.hpp"
#include "tests/unit/core/sim/paper_tables.hpp"

namespace gaitd::core::sim {
namespace {

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

const PaperTables& tables() {
  const auto& t = paper_tables();
  if (!t) ADD_FAILURE() << t.error().message;
  static const PaperTables empty;
  return t ? *t : empty;
}

TEST(PaperTables, CsvsHaveThePapersShape) {
  using Header = std::vector<std::string>;
  EXPECT_EQ(test::read_paper_table("table2_experiments.csv").header,
            (Header{"id", "distance_cm", "speed_cm_s", "nominal_time_s", "effective_time_s", "repetitions"}));
  EXPECT_EQ(test::read_paper_table("table5_peaks.csv").header,
            (Header{"sensor", "stat", "exp1", "exp2", "exp3", "exp4", "exp5", "exp6", "exp7", "exp8"}));
  EXPECT_EQ(test::read_paper_table("tableA1_static_rms_mm.csv").header,
            (Header{"time_s", "sensor", "CMS", "LRI", "MSI", "OFI", "DDI"}));
  EXPECT_EQ(test::read_paper_table("tablesA2_A7_motion_rms_cm.csv").header,
            (Header{"sensor", "range", "time_s", "CMS", "LRI", "MSI", "OFI", "DDI"}));
  // The method columns are kPaperMethods, in that order.
  const Header a1 = test::read_paper_table("tableA1_static_rms_mm.csv").header;
  for (std::size_t m = 0; m < kPaperMethods.size(); ++m) {
    std::string name(method_name(kPaperMethods[m]));
    for (char& c : name) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    EXPECT_EQ(a1[2 + m], name);
  }
  const PaperTables& t = tables();
  EXPECT_EQ(t.experiments.size(), 8u);
  EXPECT_EQ(t.peaks.size(), 3u);
  EXPECT_EQ(t.statics.size(), 24u);
  EXPECT_EQ(t.motion.size(), 24u);
}

// The compiled text is the file's, and the parse is the file's numbers (bit for bit: both are
// correctly rounded decimal conversions).
TEST(PaperTables, CompiledTablesAreTheCsvFiles) {
  const PaperTables& t = tables();
  const auto t2 = test::read_paper_table("table2_experiments.csv");
  ASSERT_EQ(t2.rows.size(), t.experiments.size());
  for (std::size_t r = 0; r < t2.rows.size(); ++r) {
    EXPECT_EQ(t.experiments[r].id, static_cast<int>(t2.number(r, "id")));
    EXPECT_EQ(t.experiments[r].distance_m, t2.number(r, "distance_cm") / 100.0);
    EXPECT_EQ(t.experiments[r].speed_m_s, t2.number(r, "speed_cm_s") / 100.0);
    EXPECT_EQ(t.experiments[r].nominal_s, t2.number(r, "nominal_time_s"));
    EXPECT_EQ(t.experiments[r].effective_s, t2.number(r, "effective_time_s"));
  }
  const auto t5 = test::read_paper_table("table5_peaks.csv");
  ASSERT_EQ(t5.rows.size(), 2 * t.peaks.size());
  for (std::size_t r = 0; r < t5.rows.size(); ++r) {
    const auto* p = t.find_peaks(lower(t5.rows[r][0]));
    ASSERT_NE(p, nullptr) << t5.rows[r][0];
    const auto& values = t5.rows[r][1] == "max" ? p->max : p->min;
    for (int e = 1; e <= 8; ++e) EXPECT_EQ(values[e - 1], t5.number(r, "exp" + std::to_string(e)));
  }
  const auto a1 = test::read_paper_table("tableA1_static_rms_mm.csv");
  ASSERT_EQ(a1.rows.size(), t.statics.size());
  for (std::size_t r = 0; r < a1.rows.size(); ++r) {
    const auto* s = t.find_static(lower(a1.rows[r][1]), a1.number(r, "time_s"));
    ASSERT_NE(s, nullptr);
    for (std::size_t m = 0; m < kPaperMethods.size(); ++m) EXPECT_EQ(s->rms_m[m], std::stod(a1.rows[r][2 + m]) * 1e-3);
  }
  const auto a27 = test::read_paper_table("tablesA2_A7_motion_rms_cm.csv");
  ASSERT_EQ(a27.rows.size(), t.motion.size());
  for (std::size_t r = 0; r < a27.rows.size(); ++r) {
    const auto& m = t.motion[r];
    EXPECT_EQ(m.sensor, lower(a27.rows[r][0]));
    EXPECT_EQ(m.time_s, a27.number(r, "time_s"));
    // Short range = experiments 1–4, large = 5–8, in Table 2's order of effective time.
    EXPECT_EQ(m.experiment > 4, a27.rows[r][1] == "large") << r;
    for (std::size_t k = 0; k < kPaperMethods.size(); ++k) EXPECT_EQ(m.rms_m[k], std::stod(a27.rows[r][3 + k]) / 100.0);
  }
  // Lookups the study relies on.
  ASSERT_NE(t.find_static("ls", 4.0), nullptr);
  EXPECT_DOUBLE_EQ(t.find_static("ls", 4.0)->rms_m[0], 11.2698e-3);
  ASSERT_NE(t.find_motion("wr", 8), nullptr);
  EXPECT_DOUBLE_EQ(t.find_motion("wr", 8)->rms_m[2], 0.0023);
  EXPECT_DOUBLE_EQ(t.find_peaks("xs")->min[6], -15.4089);
}

// The paper scenario's strokes are the tables' cells, bit for bit, so the study's "paper" column and
// the simulated robot cannot disagree.
TEST(PaperTables, PaperStrokesAreBuiltFromTheTables) {
  const PaperTables& t = tables();
  const auto& ls = *t.find_peaks("ls");
  const auto& wr = *t.find_peaks("wr");
  for (int e = 1; e <= 8; ++e) {
    auto s = paper_stroke(e);
    ASSERT_TRUE(s);
    const auto i = static_cast<std::size_t>(e - 1);
    EXPECT_EQ(s->distance, t.find_experiment(e)->distance_m);
    EXPECT_EQ(s->motion_time, t.find_experiment(e)->effective_s - 2.0 * 0.05);
    EXPECT_EQ(s->peak_acc, (ls.max[i] + wr.max[i]) / 2.0);
    EXPECT_EQ(s->peak_dec, e <= 6 ? -(ls.min[i] + wr.min[i]) / 2.0 : -ls.min[i]);
  }
  // The seed's numbers, as the scenario had them before the tables were shared.
  EXPECT_EQ(paper_stroke(8)->motion_time, 0.625 - 0.1);
  EXPECT_EQ(paper_stroke(7)->peak_dec, 13.6501);
  EXPECT_EQ(paper_stroke(1)->peak_acc, (0.9805 + 0.9986) / 2.0);
  EXPECT_EQ(paper_stroke(5)->distance, 40 / 100.0);
}

PaperTableTexts compiled() {
  return {paper_data::kTable2, paper_data::kTable5, paper_data::kTableA1, paper_data::kTablesA2A7};
}

// `text` without its line that starts with `starting` (the header and comments are never that line).
std::string without_line(std::string_view text, std::string_view starting) {
  std::string out(text);
  std::string needle(1, '\n');  // built up, not "\n" + …: GCC 12 -Wrestrict misfires on the latter
  needle.append(starting);
  const auto at = out.find(needle);
  if (at == std::string::npos) return out;
  out.erase(at + 1, out.find('\n', at + 1) - at);
  return out;
}

void expect_refused(const PaperTableTexts& texts, const std::string& names) {
  auto parsed = parse_paper_tables(texts);
  ASSERT_FALSE(parsed) << names;
  EXPECT_EQ(parsed.error().code, Errc::kCorrupt);
  EXPECT_NE(parsed.error().message.find(names), std::string::npos) << parsed.error().message;
}

TEST(PaperTables, AChangedShapeIsRefusedNamingTheTable) {
  ASSERT_TRUE(parse_paper_tables(compiled()));
  PaperTableTexts texts = compiled();
  const std::string no_exp8 = without_line(paper_data::kTable2, "8,");
  texts.table2 = no_exp8;
  expect_refused(texts, "table2_experiments.csv");

  texts = compiled();
  const std::string no_wr_min = without_line(paper_data::kTable5, "WR,min");
  texts.table5 = no_wr_min;
  expect_refused(texts, "table5_peaks.csv");

  texts = compiled();
  const std::string mean_row = std::string(paper_data::kTable5) + "LS,mean,1,2,3,4,5,6,7,8\n";
  texts.table5 = mean_row;
  expect_refused(texts, "table5_peaks.csv");

  texts = compiled();
  const std::string no_xs_large = without_line(paper_data::kTablesA2A7, "XS,large,0.9");
  texts.tables_a2_a7 = no_xs_large;
  expect_refused(texts, "tablesA2_A7_motion_rms_cm.csv");

  texts = compiled();
  const std::string no_fit_window = without_line(paper_data::kTableA1, "0.8,WR");
  texts.table_a1 = no_fit_window;
  expect_refused(texts, "tableA1_static_rms_mm.csv");

  texts = compiled();
  const std::string extra_column = std::string(paper_data::kTableA1) + "5.0,XS,1,2,3,4,5,6\n";
  texts.table_a1 = extra_column;
  expect_refused(texts, "tableA1_static_rms_mm.csv line");

  texts = compiled();
  const std::string not_a_number = std::string(paper_data::kTableA1) + "5.0,XS,1,2,3,4,5x\n";
  texts.table_a1 = not_a_number;
  expect_refused(texts, "'5x' is not a number");
}

}  // namespace
}  // namespace gaitd::core::sim
