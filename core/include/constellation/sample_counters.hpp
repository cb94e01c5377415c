// The work counters of a censored-sampling action and of a tree (action_report.hpp,
// constellation.hpp), on their own so that a header which counts work needs no action report.
#pragma once

#include <cstdint>

namespace constellation {

// Work counters; summed over a batch by operator+=.
struct SampleCounters {
  std::int64_t nodes_expanded = 0;  // stars created in the tree
  std::int64_t bound_calls = 0;
  std::int64_t mass_calls = 0;
  std::int64_t lp_calls = 0;
  std::int64_t draws = 0;     // truncated or plain Gaussian draws evaluated
  std::int64_t restarts = 0;  // walk restarts after discovering unsafe mass
  double microseconds = 0.0;  // wall time of this action
  SampleCounters& operator+=(const SampleCounters& o) {
    nodes_expanded += o.nodes_expanded;
    bound_calls += o.bound_calls;
    mass_calls += o.mass_calls;
    lp_calls += o.lp_calls;
    draws += o.draws;
    restarts += o.restarts;
    microseconds += o.microseconds;
    return *this;
  }
};

}  // namespace constellation
