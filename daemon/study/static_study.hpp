#pragma once
// The static study (seed §4.1): long rest recordings of each sensor cut into fixed windows τ
// (Table A1 analogue) with the analytic static model next to them, the fit RMS² = a·t³ on
// τ ∈ {0.2, 0.4, 0.8, 1.6} s, and the fit of the paper-fit profiles to Table A1 (--fit-profiles).
#include <ostream>

#include "core/expected.hpp"
#include "core/sim/paper_tables.hpp"
#include "daemon/study/reproduce.hpp"

namespace gaitd::study {

// Fills result.statics (and result.profile_mismatch / notes when the emulated rest noise is not the
// profile's).
Expected<void> run_static(const ReproduceOptions& options, Reproduction& result, const Progress& progress);

// Fills result.fits from result.statics, with the same fit on Table A1 beside each.
void compute_fits(const PaperTables& paper, Reproduction& result);

// The fit of the paper-fit profiles (core/sim/paper_fit.hpp) against Table A1, on the layout the
// static study runs, printed with the constants to commit.
Expected<void> fit_profiles(const PaperTables& paper, const ReproduceOptions& options, std::ostream& out);

}  // namespace gaitd::study
