// The unit costs of the seed paper's worst-case bound (§3 "Time Complexity"),
// O(2^n · DeepPoly + 2^(n−1) · SelectChild), measured on one tree (docs/design.md §8):
//   deeppoly_us       one bounding pass from the root star (advanced to its first open neuron);
//   select_child_us   one SelectChild at the first split of the root with two children (sign-
//                     stable neurons are fixed on the way, as the tree does): the masses of both
//                     children plus the Bernoulli draw between them.
#pragma once

#include <cstdint>
#include <functional>

#include "constellation/constellation.hpp"

namespace constellation::studies {

struct UnitCostOptions {
  int min_reps = 5;        // at least this many timed calls
  double min_us = 2000.0;  // and at least this much time in all
  std::uint64_t seed = 1;  // streams of the mass estimates
};

struct UnitCosts {
  double deeppoly_us = 0.0;
  double select_child_us = 0.0;
  int split_rows = 0;        // rows of the split children whose masses were timed
  bool split_found = false;  // false: no neuron of the root splits it (select_child_us unset)
};

UnitCosts measure_unit_costs(const Constellation& tree, const UnitCostOptions& options);

// Mean wall time of one call of f in µs, after one warm-up call: at least min_reps calls and
// min_us µs in all (at most 100 000 calls).
double time_per_call_us(const std::function<void()>& f, int min_reps, double min_us);

}  // namespace constellation::studies
