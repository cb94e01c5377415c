#include "constellation/studies/unit_costs.hpp"

#include <chrono>
#include <cmath>
#include <functional>

#include "constellation/bounds.hpp"
#include "constellation/linear_constraints.hpp"
#include "constellation/lp.hpp"
#include "constellation/mass_estimator.hpp"
#include "constellation/rng.hpp"
#include "constellation/split_strategy.hpp"
#include "constellation/star.hpp"

namespace constellation::studies {
namespace {

constexpr std::uint64_t kStudyTag = 0x636f6d706c6578ULL;  // "complex"
volatile double g_sink = 0.0;  // keeps the timed calls from being optimised away

double since_us(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

double time_per_call_us(const std::function<void()>& f, int min_reps, double min_us) {
  f();  // warm-up (caches, allocations)
  int reps = 0;
  const auto t0 = std::chrono::steady_clock::now();
  double elapsed = 0.0;
  while (reps < min_reps || elapsed < min_us) {
    f();
    ++reps;
    elapsed = since_us(t0);
    if (reps >= 100000) break;
  }
  return elapsed / reps;
}

UnitCosts measure_unit_costs(const Constellation& tree, const UnitCostOptions& o) {
  const Network& net = tree.network();
  UnitCosts u;
  Star s = Star::root(net, tree.box()).advanced_to_split(net);
  const Bounder& bounder = tree.bounder();
  u.deeppoly_us = time_per_call_us(
      [&] {
        const OutputBounds b = bounder.bound(net, s);
        g_sink = g_sink + b.upper[0];
      },
      o.min_reps, o.min_us);
  const auto oracle = make_linear_oracle("auto");
  const SplitStrategy& strategy = tree.split_strategy();
  for (int guard = 0; guard < net.num_hidden_neurons() && !s.is_leaf(net); ++guard) {
    const int j = strategy.choose({.net = net, .star = s, .policy = tree.policy()});
    StepReluResult r = step_relu(net, s, j, *oracle, tree.options().tolerances);
    if (r.active && r.inactive) {
      const LinearConstraints a = LinearConstraints::from_polytope(r.active->polytope());
      const LinearConstraints b = LinearConstraints::from_polytope(r.inactive->polytope());
      const MassEstimator& est = tree.estimator();
      std::uint64_t call = 0;
      u.split_rows = r.active->polytope().num_rows();
      u.select_child_us = time_per_call_us(
          [&] {
            RandomStream rng(o.seed,
                             derive_stream(StreamPurpose::kMassEstimate, kStudyTag, ++call));
            const MassEstimate ma = est.estimate(tree.policy(), a, rng);
            const MassEstimate mb = est.estimate(tree.policy(), b, rng);
            // The Bernoulli draw with p = w(active) / (w(active) + w(inactive)).
            const double p = 1.0 / (1.0 + std::exp(mb.log_probability - ma.log_probability));
            g_sink = g_sink + (rng.uniform() < p ? 1.0 : 0.0);
          },
          o.min_reps, o.min_us);
      u.split_found = true;
      break;
    }
    if (!r.active && !r.inactive) break;
    s = r.active ? std::move(*r.active) : std::move(*r.inactive);
  }
  return u;
}

}  // namespace constellation::studies
