// Golden-section search for the maximum of a unimodal function on [lo, hi] (Kiefer 1953): the
// one copy used wherever a concave log-integrand's mode is needed (exact_1d.cpp's
// equicorrelated box, exact_2d.cpp's far-tail quadrature, the d ≤ 2 sampler's marginal table).
//
// Each step keeps the bracket's two interior points at the golden ratio, so one new evaluation
// shrinks it by 0.618. The search stops after max_iterations steps or once the bracket is no
// wider than width_tolerance (times 1 + |lo| when relative_width is set).
#pragma once

#include <algorithm>
#include <cmath>

namespace constellation {

struct GoldenSectionOptions {
  int max_iterations = 200;
  double width_tolerance = 1e-13;
  bool relative_width = true;  // tolerance · (1 + |lo|) instead of an absolute width
};

struct GoldenSectionResult {
  double x = 0.0;      // the better of the two final interior points
  double value = 0.0;  // f(x)
  int iterations = 0;
};

inline constexpr double kGoldenSectionRatio = 0.6180339887498949;  // (√5 − 1)/2

// Maximises f (callable double -> double) over [lo, hi]. For a unimodal f the bracket always
// contains the maximiser. f may be −∞ beyond its support on one side of the bracket; where both
// first interior points are −∞ the search cannot tell which way to go.
template <class F>
GoldenSectionResult golden_section_maximum(F&& f, double lo, double hi,
                                           const GoldenSectionOptions& options = {}) {
  constexpr double g = kGoldenSectionRatio;
  const auto wide = [&] {
    const double tol = options.relative_width ? options.width_tolerance * (1.0 + std::abs(lo))
                                              : options.width_tolerance;
    return hi - lo > tol;
  };
  double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
  double f1 = f(x1), f2 = f(x2);
  GoldenSectionResult r;
  for (; r.iterations < options.max_iterations && wide(); ++r.iterations) {
    if (f1 < f2) {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + g * (hi - lo);
      f2 = f(x2);
    } else {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - g * (hi - lo);
      f1 = f(x1);
    }
  }
  r.x = f1 > f2 ? x1 : x2;
  r.value = std::max(f1, f2);
  return r;
}

}  // namespace constellation
