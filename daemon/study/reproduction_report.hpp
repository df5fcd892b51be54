#pragma once
// `gaitctl reproduce --report`: the paper reproduction as a self-contained HTML page (inline SVG,
// inline CSS, no scripts, no external assets). How to read it: docs/REPORT.md.
#include <string>

#include "daemon/study/reproduce.hpp"

namespace gaitd::study {

// Figures 4 (static RMS vs integration time per method, with the a·t³ fits), 5 (motion RMS vs time
// per sensor, short and large range), 7 (per-segment displacement profiles of every method),
// 8 (mean acceleration ±2σ), and the tables with the paper's values and ratios.
std::string render_reproduction_report(const Reproduction& result, const PaperTables& paper);

}  // namespace gaitd::study
