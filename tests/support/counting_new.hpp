#pragma once
// Allocation counting for the "no heap allocation per sample" tests. Linking the
// `gaitd_test_counting_new` library into a test executable replaces the global operator new/delete
// of that executable (so each such test is its own binary); every thread is counted.
#include <cstdint>

namespace gaitd::test {

// operator new calls (all forms) since the program started.
std::uint64_t allocation_count();

}  // namespace gaitd::test
