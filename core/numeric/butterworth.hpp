#pragma once
// 2nd-order Butterworth high-pass by the bilinear transform (as SciPy butter(2, fc, 'highpass',
// fs=fs)) and the zero-phase, rest-padded application OFI uses (METHODS.md, OFI step 1).
#include <array>
#include <span>

#include "core/expected.hpp"

namespace gaitd::core {

struct Biquad {
  std::array<double, 3> b{};  // numerator
  std::array<double, 3> a{};  // denominator, a[0] = 1
  std::array<double, 2> zi{}; // lfilter_zi: steady state (DF-II transposed) for a unit step input
};

Expected<Biquad> butterworth_highpass(double fc, double fs);

}  // namespace gaitd::core
