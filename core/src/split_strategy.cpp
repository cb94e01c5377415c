#include "constellation/split_strategy.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

#include "constellation/error.hpp"
#include "constellation/linear_constraints.hpp"
#include "constellation/normal.hpp"
#include "constellation/rng.hpp"

namespace constellation {
namespace {

class NetworkOrder final : public SplitStrategy {
 public:
  std::string_view name() const override { return "network-order"; }

 protected:
  int choose_impl(const SplitContext&, const std::vector<int>& candidates, const Eigen::VectorXd&,
                  const Eigen::VectorXd&) const override {
    return candidates.front();
  }
};

class WidestBound final : public SplitStrategy {
 public:
  std::string_view name() const override { return "widest-bound"; }

 protected:
  int choose_impl(const SplitContext&, const std::vector<int>& candidates,
                  const Eigen::VectorXd& lower, const Eigen::VectorXd& upper) const override {
    int best = candidates.front();
    double best_width = -1.0;
    for (int j : candidates) {
      const double width = upper[j] - lower[j];
      if (width > best_width) {  // strict: ties keep the lowest index (deterministic)
        best_width = width;
        best = j;
      }
    }
    return best;
  }
};

// log P(z_j ≥ 0) for z_j = m·x + v with x ~ N(μ, Σ): z_j ~ N(m·μ + v, m Σ mᵀ).
double log_halfspace_mass(const Gaussian& g, const Eigen::Ref<const Eigen::VectorXd>& m, double v) {
  const double mean = m.dot(g.mean()) + v;
  const double var = m.dot(g.covariance() * m);
  if (!(var > 0.0)) return mean >= 0.0 ? 0.0 : -std::numeric_limits<double>::infinity();
  return log_normal_cdf(mean / std::sqrt(var));
}

// |log p − log(1 − p)| for a split fraction p given as log p: 0 for an even split.
double imbalance(double log_p) {
  if (!(log_p < 0.0)) return std::numeric_limits<double>::infinity();
  const double log_q = std::log1p(-std::exp(log_p));
  return std::abs(log_p - log_q);
}

class BalancedHalfspace final : public SplitStrategy {
 public:
  std::string_view name() const override { return "balanced-halfspace"; }

 protected:
  int choose_impl(const SplitContext& ctx, const std::vector<int>& candidates,
                  const Eigen::VectorXd&, const Eigen::VectorXd&) const override {
    return choose_halfspace(ctx, candidates);
  }

 public:
  static int choose_halfspace(const SplitContext& ctx, const std::vector<int>& candidates) {
    int best = candidates.front();
    double best_score = std::numeric_limits<double>::infinity();
    const Eigen::MatrixXd& M = ctx.star.map_matrix();
    const Eigen::VectorXd& v = ctx.star.map_offset();
    for (int j : candidates) {
      const double score = imbalance(log_halfspace_mass(ctx.policy, M.row(j).transpose(), v[j]));
      if (score < best_score) {
        best_score = score;
        best = j;
      }
    }
    return best;
  }
};

class BalancedMass final : public SplitStrategy {
 public:
  std::string_view name() const override { return "balanced-mass"; }

 protected:
  int choose_impl(const SplitContext& ctx, const std::vector<int>& candidates,
                  const Eigen::VectorXd&, const Eigen::VectorXd&) const override {
    if (ctx.estimator == nullptr || candidates.size() == 1)
      return BalancedHalfspace::choose_halfspace(ctx, candidates);
    const Eigen::MatrixXd& M = ctx.star.map_matrix();
    const Eigen::VectorXd& v = ctx.star.map_offset();
    int best = candidates.front();
    double best_score = std::numeric_limits<double>::infinity();
    for (int j : candidates) {
      // Active side P ∩ {z_j ≥ 0} = P ∩ {−m·x ≤ v}.
      const Polytope active = ctx.star.polytope().with_row(-M.row(j).transpose(), v[j]);
      RandomStream rng(ctx.seed, derive_stream(StreamPurpose::kMassEstimate, ctx.node_key,
                                               static_cast<std::uint64_t>(j) + 1));
      const MassEstimate m =
          ctx.estimator->estimate(ctx.policy, LinearConstraints::from_polytope(active), rng);
      if (ctx.mass_calls != nullptr) ++*ctx.mass_calls;
      const double log_p = m.status == MassStatus::kEmpty
                               ? -std::numeric_limits<double>::infinity()
                               : std::min(m.log_probability - ctx.log_mass, 0.0);
      const double score = imbalance(log_p);
      if (score < best_score) {
        best_score = score;
        best = j;
      }
    }
    return best;
  }
};

}  // namespace

int SplitStrategy::choose(const SplitContext& ctx) const {
  const std::vector<int> open = ctx.star.open_neurons();
  assert(!open.empty());
  Eigen::VectorXd own_lower, own_upper;
  if (ctx.box_lower == nullptr || ctx.box_upper == nullptr)
    ctx.star.box_ranges(own_lower, own_upper);
  const Eigen::VectorXd& lower = ctx.box_lower != nullptr ? *ctx.box_lower : own_lower;
  const Eigen::VectorXd& upper = ctx.box_upper != nullptr ? *ctx.box_upper : own_upper;
  std::vector<int> undecided;
  undecided.reserve(open.size());
  for (int j : open) {
    // One sign over the box, hence over P: fixed in place by step_relu, never a branch.
    if (lower[j] >= 0.0 || upper[j] <= 0.0) return j;
    undecided.push_back(j);
  }
  const int j = choose_impl(ctx, undecided, lower, upper);
  assert(ctx.star.is_open(j));
  return j;
}

std::vector<std::string> split_strategy_names() {
  return {"network-order", "widest-bound", "balanced-mass", "balanced-halfspace"};
}

std::unique_ptr<SplitStrategy> make_split_strategy(std::string_view name) {
  if (name == "network-order") return std::make_unique<NetworkOrder>();
  if (name == "widest-bound") return std::make_unique<WidestBound>();
  if (name == "balanced-mass") return std::make_unique<BalancedMass>();
  if (name == "balanced-halfspace") return std::make_unique<BalancedHalfspace>();
  throw InvalidInput(fmt::format("unknown splitting strategy '{}' (known: {})", name,
                                 fmt::join(split_strategy_names(), ", ")));
}

}  // namespace constellation
