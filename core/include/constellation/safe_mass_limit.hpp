// The cost limit C for a target safe mass: the one rule every study, benchmark and test uses to
// turn "a safe set of mass p" into a limit, from Monte Carlo costs f(x), x ~ N on I.
//
// The empirical p-quantile of M sorted costs has several textbook definitions, and three of
// them were in use before they met here. They give the same limit up to one order statistic
// (a relative safe-mass difference of 1/(p M)); each caller keeps the one its published numbers
// were computed with, so that no result changes:
//   kFloorIndex  sorted[min(M − 1, ⌊p M⌋)]: the verification cases (verify/properties.cpp) and
//                the censored benchmark's Monte Carlo levels;
//   kCeilRank    the ⌈p M⌉-th smallest cost (clamped to [1, M]): the smallest C whose
//                empirical safe mass P̂(f ≤ C) reaches p (the complexity study);
//   kFloorRange  sorted[⌊p (M − 1)⌋]: the constellation tests.
#pragma once

#include <vector>

namespace constellation {

enum class QuantileRule { kFloorIndex, kCeilRank, kFloorRange };

// The limit for safe mass p ∈ [0, 1] from `sorted_costs` (ascending, non-empty); InvalidInput
// for an empty sample or p outside [0, 1].
double limit_for_safe_mass(const std::vector<double>& sorted_costs, double p, QuantileRule rule);

// The empirical safe mass P̂(f ≤ limit) = #{costs ≤ limit} / M of `sorted_costs` (ascending).
double empirical_safe_mass(const std::vector<double>& sorted_costs, double limit);

}  // namespace constellation
