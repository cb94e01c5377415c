// Which open neuron of a star's current layer to split next (docs/design.md §5), pluggable:
//   "network-order"       the lowest-index open neuron;
//   "widest-bound"        the neuron whose pre-activation range over the star's box (interval
//                         arithmetic, Star::box_ranges) is widest;
//   "balanced-mass"       the neuron whose split divides the node's Gaussian mass most evenly,
//                         from the mass estimator on P ∩ {z_j ≥ 0} (one mass call per candidate);
//   "balanced-halfspace"  the same criterion with the half-space mass N({z_j ≥ 0}) in closed
//                         form (Φ of the standardised offset), ignoring P: no mass call.
// Neurons whose box range has one sign are sign-stable: choose() returns such a neuron first
// (lowest index), so that it is fixed without branching, whatever the strategy; strategies rank
// only the neurons whose sign is undecided on the box. Strategies are deterministic functions of
// the star (no randomness), so a tree's structure does not depend on the order of visits. They
// change the tree's shape and hence the speed, never the law of the walk (docs/design.md §3):
// tested.
//
// Example:
//   auto s = make_split_strategy("widest-bound");
//   int j = s->choose({.net = net, .star = star, .policy = g});
//   StepReluResult r = step_relu(net, star, j, oracle);
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "constellation/gaussian.hpp"
#include "constellation/mass_estimator.hpp"
#include "constellation/network.hpp"
#include "constellation/star.hpp"

namespace constellation {

struct SplitContext {
  const Network& net;
  const Star& star;
  const Gaussian& policy;
  // Used by "balanced-mass" (may be null: it then falls back to "balanced-halfspace").
  const MassEstimator* estimator = nullptr;
  double log_mass = 0.0;               // log N(P) of the star's polytope (for "balanced-mass")
  std::uint64_t seed = 0;              // the estimator's stream for candidate j is
  std::uint64_t node_key = 0;          //   (seed, derive_stream(kMassEstimate, node_key, j + 1))
  std::int64_t* mass_calls = nullptr;  // incremented per estimator call (may be null)
  // star.box_ranges(), if the caller has them (they change only with the layer: fixing a
  // neuron zeroes its own row at most and leaves P's box alone); null: computed by choose.
  const Eigen::VectorXd* box_lower = nullptr;
  const Eigen::VectorXd* box_upper = nullptr;
};

class SplitStrategy {
 public:
  virtual ~SplitStrategy() = default;
  virtual std::string_view name() const = 0;
  // An open neuron of ctx.star's current layer (index within the layer, as step_relu takes).
  // Precondition: ctx.star has an open neuron. Box-stable neurons come first (see top).
  int choose(const SplitContext& ctx) const;

 protected:
  // Picks one of `candidates` (open, undecided on the box, ascending; never empty), given the
  // box ranges of every row of the star's map.
  virtual int choose_impl(const SplitContext& ctx, const std::vector<int>& candidates,
                          const Eigen::VectorXd& lower, const Eigen::VectorXd& upper) const = 0;
};

// Throws InvalidInput for an unknown name (the message lists the known ones).
std::unique_ptr<SplitStrategy> make_split_strategy(std::string_view name);
std::vector<std::string> split_strategy_names();

}  // namespace constellation
