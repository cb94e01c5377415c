// What every censored sampler returns with each action (docs/design.md §3 "Report with every
// action", README "Per-action report"), so that callers, the CLI and benchmarks read the same
// numbers.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "constellation/sample_counters.hpp"

namespace constellation {

enum class ActionSource {
  kSafeNode,       // N truncated to a node proven safe (c_hi ≤ C)
  kLeaf,           // N truncated to the safe part of a mixed leaf
  kOpportunistic,  // an opportunistic draw at a visited node that evaluated safe
  kFallback,       // time limit reached: the least-unsafe cached draw (UNSAFE, flagged)
  kRejection,      // rejection sampling from N on the root box
  kLinear,         // Dalal et al.'s linear safety layer projection
  kNone,           // no action (outcome kNoSafeAction or kBudget)
};
std::string_view to_string(ActionSource s);

enum class SampleOutcome {
  kAction,        // `action` holds a draw (check `source` for fallback)
  kNoSafeAction,  // proven: the root is dead, no x in the box has f(x) ≤ C
  kBudget,        // the node budget or the proposal budget was exhausted without an action
};
std::string_view to_string(SampleOutcome s);

struct ActionReport {
  SampleOutcome outcome = SampleOutcome::kAction;
  Eigen::VectorXd action;
  double cost = std::numeric_limits<double>::quiet_NaN();  // f(s, a) evaluated on the network
  ActionSource source = ActionSource::kSafeNode;
  // The walk's path: one character per branch taken ('1' active side, '0' inactive side,
  // 's' the safe part of a split leaf), in order from the root.
  std::string path;
  // Probability of the path under the weights used for the final walk (log).
  double log_path_probability = 0.0;
  // Log-density of the action under the law the sampler used at that moment (docs/design.md §3).
  double log_density = std::numeric_limits<double>::quiet_NaN();
  // auto mode: the rejection proposals made for this action (by counted work), or k (a fixed
  // or online k); −1 in the other modes.
  std::int64_t rejection_draws = -1;
  SampleCounters counters;
};

}  // namespace constellation
