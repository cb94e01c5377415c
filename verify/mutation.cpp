#include "constellation/verify/mutation.hpp"

#include <fmt/format.h>

#include <cmath>
#include <limits>

#include "constellation/error.hpp"
#include "constellation/normal.hpp"

namespace constellation::verify {
namespace {

struct Entry {
  Mutation m;
  std::string_view name;
  std::string_view description;
};

constexpr Entry kTable[] = {
    {Mutation::kChildProbability, "child-probability-2pct",
     "every child weight scaled by 1.02 or 1/1.02 (hash of the node path)"},
    {Mutation::kIgnoreLeafSafePart, "ignore-leaf-safe-part",
     "the heaviest safe part of a split leaf loses its weight: never sampled"},
    {Mutation::kShrinkBounds, "shrink-bounds-1pct", "cost bounds shrunk by 1 % of their width"},
    {Mutation::kTailBias, "estimator-tail-bias-1pct",
     "mass estimators return 1.01 x their estimate below 1e-3"},
    {Mutation::kThreadSeed, "thread-dependent-seed",
     "ground-truth Monte Carlo streams depend on the OpenMP thread number"},
};

}  // namespace

std::string_view to_string(Mutation m) {
  for (const Entry& e : kTable)
    if (e.m == m) return e.name;
  return "none";
}

std::string_view mutation_description(Mutation m) {
  for (const Entry& e : kTable)
    if (e.m == m) return e.description;
  return "the system as built";
}

std::vector<std::string> mutation_names() {
  std::vector<std::string> out;
  for (const Entry& e : kTable) out.emplace_back(e.name);
  return out;
}

Mutation mutation_from_string(std::string_view name) {
  if (name == "none" || name.empty()) return Mutation::kNone;
  for (const Entry& e : kTable)
    if (e.name == name) return e.m;
  throw InvalidInput(fmt::format("--mutate: unknown mutation '{}' (known: {}, or list)", name,
                                 fmt::join(mutation_names(), ", ")));
}

TailBiasedEstimator::TailBiasedEstimator(std::unique_ptr<MassEstimator> inner)
    : MassEstimator(inner->options()), inner_(std::move(inner)) {}

MassEstimate TailBiasedEstimator::estimate_impl(const Gaussian& g, const LinearConstraints& region,
                                                RandomStream& rng, const WarmStart* warm,
                                                std::shared_ptr<const WarmStart>* setup) const {
  MassEstimate e = inner_->estimate(g, region, rng, warm, setup);
  if (e.status == MassStatus::kOk && e.probability < kTailThreshold &&
      std::isfinite(e.log_probability)) {
    e.probability *= kTailBiasFactor;
    e.log_probability += std::log(kTailBiasFactor);
  }
  return e;
}

OutputBounds ShrunkBounder::bound(const Network& net, const Star& s) const {
  OutputBounds b = inner_->bound(net, s);
  for (Eigen::Index i = 0; i < b.lower.size(); ++i) {
    if (!std::isfinite(b.lower[i]) || !std::isfinite(b.upper[i])) continue;
    const double w = b.upper[i] - b.lower[i];
    b.lower[i] += 0.5 * fraction_ * w;
    b.upper[i] -= 0.5 * fraction_ * w;
  }
  return b;
}

std::unique_ptr<MassEstimator> estimator_under_test(std::string_view name,
                                                    const EstimatorOptions& options, Mutation m) {
  std::unique_ptr<MassEstimator> e = make_mass_estimator(name, options);
  if (m == Mutation::kTailBias) return std::make_unique<TailBiasedEstimator>(std::move(e));
  return e;
}

std::unique_ptr<Bounder> bounder_under_test(std::string_view name, Mutation m) {
  std::unique_ptr<Bounder> b = make_bounder(name);
  if (m == Mutation::kShrinkBounds) return std::make_unique<ShrunkBounder>(std::move(b));
  return b;
}

std::string mutate_tree(Constellation& tree, Mutation m) {
  constexpr double kNegInf = -std::numeric_limits<double>::infinity();
  switch (m) {
    case Mutation::kChildProbability: {
      const double step = std::log(kChildProbabilityFactor);
      for (NodeId id = 1; id < tree.size(); ++id) {
        Node& n = tree.node_for_mutation_testing(id);
        if (std::isfinite(n.log_weight)) n.log_weight += (n.key >> 17) % 2 == 0 ? step : -step;
      }
      return fmt::format("{} child weights scaled by 1.02^(±1)", tree.size() - 1);
    }
    case Mutation::kIgnoreLeafSafePart: {
      NodeId best = kNoNode;
      for (NodeId id = 1; id < tree.size(); ++id) {
        const Node& n = tree.node(id);
        if (n.kind == NodeKind::kSafePart && !n.dead() && std::isfinite(n.log_weight) &&
            (best == kNoNode || n.log_weight > tree.node(best).log_weight))
          best = id;
      }
      if (best == kNoNode) return {};
      const double removed = tree.node(best).log_weight;
      // The walk compares the children's weights at each split: remove the part's weight from
      // it and from every ancestor (the split leaf's other child is its dead unsafe part, so the
      // leaf itself must lose the weight for the walk to avoid it).
      for (NodeId a = best; a != kNoNode; a = tree.node(a).parent) {
        Node& n = tree.node_for_mutation_testing(a);
        n.log_weight = a == best ? kNegInf : log_diff_exp(n.log_weight, removed);
        if (std::isnan(n.log_weight)) n.log_weight = kNegInf;
      }
      return fmt::format("safe part {} (weight {}) ignored", tree.path(best), std::exp(removed));
    }
    case Mutation::kShrinkBounds: {
      for (NodeId id = 0; id < tree.size(); ++id) {
        Node& n = tree.node_for_mutation_testing(id);
        if (!std::isfinite(n.cost_lower) || !std::isfinite(n.cost_upper)) continue;
        const double w = n.cost_upper - n.cost_lower;
        n.cost_lower += 0.5 * kShrinkFraction * w;
        n.cost_upper -= 0.5 * kShrinkFraction * w;
      }
      return fmt::format("bounds of {} nodes shrunk by 1 %", tree.size());
    }
    case Mutation::kNone:
    case Mutation::kTailBias:
    case Mutation::kThreadSeed:
      return {};
  }
  return {};
}

}  // namespace constellation::verify
