#include "constellation/walk_sampler.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <utility>

#include "constellation/error.hpp"
#include "constellation/normal.hpp"

namespace constellation {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Plain rejection from N gives up after this many proposals per wanted draw (expected
// 1/mass ≤ 1/plain_rejection_min_mass); the truncated sampler makes the remainder.
constexpr std::int64_t kPlainRejectionFactor = 64;
// Largest batch of in-node rejection in a frozen tree.
constexpr std::int64_t kMaxFrozenBatch = 4096;

std::string default_sampler_name(int d) { return d <= 2 ? "exact-2d" : "tilting"; }

bool inside(const Polytope& P, const Eigen::Ref<const Eigen::VectorXd>& x) {
  const Box& box = P.box();
  for (int i = 0; i < P.dim(); ++i)
    if (x[i] > box.upper[i] || x[i] < box.lower[i]) return false;
  for (int r = 0; r < P.num_rows(); ++r)
    if (P.A().row(r).dot(x) > P.b()[r]) return false;
  return true;
}

WalkOptions validated(WalkOptions o) {
  if (const std::string e = o.validate(); !e.empty()) throw InvalidInput("walk options: " + e);
  return o;
}

}  // namespace

std::string_view to_string(WalkMode m) {
  switch (m) {
    case WalkMode::kWalk:
      return "walk";
    case WalkMode::kExact:
      return "exact";
  }
  return "unknown";
}

std::string_view to_string(WalkLaw l) {
  switch (l) {
    case WalkLaw::kAlgorithm1:
      return "algorithm1";
    case WalkLaw::kExactTrials:
      return "exact-trials";
  }
  return "unknown";
}

WalkLaw walk_law_from_string(std::string_view name) {
  if (name == "algorithm1") return WalkLaw::kAlgorithm1;
  if (name == "exact-trials") return WalkLaw::kExactTrials;
  throw InvalidInput(fmt::format("unknown walk law '{}' (known: algorithm1, exact-trials)", name));
}

WalkMode walk_mode_from_string(std::string_view name) {
  if (name == "walk") return WalkMode::kWalk;
  if (name == "exact") return WalkMode::kExact;
  throw InvalidInput(fmt::format("unknown walk mode '{}' (known: walk, exact)", name));
}

std::string WalkOptions::validate() const {
  if (const std::string e = tree.validate(); !e.empty()) return "tree." + e;
  if (!sampler.empty()) {
    const std::vector<std::string> names = truncated_sampler_names();
    if (std::find(names.begin(), names.end(), sampler) == names.end())
      return fmt::format("sampler: unknown truncated sampler '{}' (known: {})", sampler,
                         fmt::join(names, ", "));
  }
  if (const std::string e = sampler_options.validate(); !e.empty()) return "sampler_options: " + e;
  if (time_limit_ms && !(*time_limit_ms >= 0.0 && std::isfinite(*time_limit_ms)))
    return fmt::format("time_limit_ms: must be finite and ≥ 0, got {}", *time_limit_ms);
  if (root_draws < 0) return fmt::format("root_draws: must be ≥ 0, got {}", root_draws);
  if (frontier_draws < 0) return fmt::format("frontier_draws: must be ≥ 0, got {}", frontier_draws);
  if (interior_draws < 0) return fmt::format("interior_draws: must be ≥ 0, got {}", interior_draws);
  if (law == WalkLaw::kExactTrials && interior_draws > 0)
    return fmt::format(
        "interior_draws: must be 0 under the exact-trials law (a draw at an interior node is not "
        "an accept/reject trial of π), got {}",
        interior_draws);
  if (!(plain_rejection_min_mass >= 0.0))
    return fmt::format("plain_rejection_min_mass: must be ≥ 0, got {}", plain_rejection_min_mass);
  if (terminal_batch < 1) return fmt::format("terminal_batch: must be ≥ 1, got {}", terminal_batch);
  if (freeze_after_expansions < -1)
    return fmt::format("freeze_after_expansions: must be ≥ −1, got {}", freeze_after_expansions);
  if (max_node_proposals < 1)
    return fmt::format("max_node_proposals: must be ≥ 1, got {}", max_node_proposals);
  if (max_frozen_restarts < 0)
    return fmt::format("max_frozen_restarts: must be ≥ 0, got {}", max_frozen_restarts);
  if (fallback_draws < 1) return fmt::format("fallback_draws: must be ≥ 1, got {}", fallback_draws);
  if (max_boundary_retries < 1)
    return fmt::format("max_boundary_retries: must be ≥ 1, got {}", max_boundary_retries);
  return {};
}

// The state of one action: its streams, counters, deadline.
struct WalkSampler::Draw {
  Draw(RandomStream w, RandomStream o, RandomStream t)
      : walk(std::move(w)), opportunistic(std::move(o)), truncated(std::move(t)) {}
  RandomStream walk;
  RandomStream opportunistic;
  RandomStream truncated;
  SampleCounters counters;
  std::int64_t start_us = 0;
  std::int64_t deadline_us = 0;  // 0: none
  bool sampler_failed = false;   // the truncated sampler ran out of its budget

  bool past_deadline() const { return deadline_us > 0 && Constellation::now_us() >= deadline_us; }
};

namespace {

// n draws from N truncated to node `id`'s region: spare draws cached on the node first, then
// plain rejection from N when the region's mass makes it cheap, else the truncated sampler
// (batches of `batch`, spares cached). All three are exact iid draws from the same law.
Eigen::MatrixXd draw_in_node(Constellation& tree, const TruncatedSampler& sampler,
                             const WalkOptions& opt, NodeId id, int n, RandomStream& rng,
                             bool& failed) {
  const int d = tree.dim();
  Eigen::MatrixXd out(d, n);
  int have = 0;
  {
    Node& node = tree.mutable_node(id);
    while (have < n && node.draw_cache_next < node.draw_cache.cols())
      out.col(have++) = node.draw_cache.col(node.draw_cache_next++);
  }
  if (have == n) return out;
  const Node& node = tree.node(id);
  const double mass = std::exp(node.mass.log_probability);
  if (mass >= opt.plain_rejection_min_mass && mass > 0.0) {
    const Gaussian& g = tree.policy();
    const std::int64_t max_proposals =
        kPlainRejectionFactor * (n - have) * static_cast<std::int64_t>(std::ceil(1.0 / mass));
    for (std::int64_t p = 0; p < max_proposals && have < n; ++p) {
      const Eigen::VectorXd x = g.from_white(rng.normal_vector(d));
      if (inside(node.region, x)) out.col(have++) = x;
    }
  }
  if (have == n) return out;
  const int want = std::max(n - have, opt.terminal_batch);
  const TruncatedDraws td =
      sampler.sample(tree.policy(), tree.constraints(id), want, rng, tree.node(id).warm.get());
  const int got = static_cast<int>(td.draws.cols());
  const int use = std::min(got, n - have);
  for (int k = 0; k < use; ++k) out.col(have++) = td.draws.col(k);
  Node& nm = tree.mutable_node(id);
  if (got > use) {
    nm.draw_cache = td.draws.rightCols(got - use);
  } else {
    nm.draw_cache.resize(d, 0);
  }
  nm.draw_cache_next = 0;
  if (have < n) {
    failed = true;
    out.conservativeResize(d, have);
  }
  return out;
}

// Puts the unused draws X[:, from:] back in front of the node's cache (iid draws from the same
// law, never looked at: reusing them later leaves every action's law unchanged).
void return_to_cache(Constellation& tree, NodeId id, const Eigen::MatrixXd& X, int from) {
  const int spare = static_cast<int>(X.cols()) - from;
  if (spare <= 0) return;
  Node& n = tree.mutable_node(id);
  const int left = static_cast<int>(n.draw_cache.cols()) - n.draw_cache_next;
  Eigen::MatrixXd cache(X.rows(), spare + left);
  cache.leftCols(spare) = X.rightCols(spare);
  if (left > 0) cache.rightCols(left) = n.draw_cache.rightCols(left);
  n.draw_cache = std::move(cache);
  n.draw_cache_next = 0;
}

}  // namespace

WalkSampler::WalkSampler(const Query& query, WalkOptions options)
    : tree_(query, validated(options).tree), options_(std::move(options)) {
  const std::string name =
      options_.sampler.empty() ? default_sampler_name(tree_.dim()) : options_.sampler;
  sampler_ = make_truncated_sampler(name, options_.sampler_options);
  if (!sampler_->supports_dimension(tree_.dim()))
    throw InvalidInput(fmt::format("walk options: sampler: '{}' does not support dimension {}",
                                   name, tree_.dim()));
}

WalkSampler::WalkSampler(Constellation tree, WalkOptions options)
    : tree_(std::move(tree)), options_(std::move(options)) {
  options_.tree = tree_.options();
  options_ = validated(std::move(options_));
  const std::string name =
      options_.sampler.empty() ? default_sampler_name(tree_.dim()) : options_.sampler;
  sampler_ = make_truncated_sampler(name, options_.sampler_options);
  if (!sampler_->supports_dimension(tree_.dim()))
    throw InvalidInput(fmt::format("walk options: sampler: '{}' does not support dimension {}",
                                   name, tree_.dim()));
}

WalkSampler::~WalkSampler() = default;
WalkSampler::WalkSampler(WalkSampler&&) noexcept = default;
WalkSampler& WalkSampler::operator=(WalkSampler&&) noexcept = default;

ActionReport WalkSampler::sample(std::uint64_t draw_index) {
  const ConstellationOptions& to = tree_.options();
  Draw D{
      RandomStream(to.seed, derive_stream(StreamPurpose::kWalk, to.query_id, draw_index)),
      RandomStream(to.seed, derive_stream(StreamPurpose::kOpportunistic, to.query_id, draw_index)),
      RandomStream(to.seed, derive_stream(StreamPurpose::kTruncatedDraw, to.query_id, draw_index))};
  D.start_us = Constellation::now_us();
  if (options_.time_limit_ms)
    D.deadline_us =
        D.start_us + static_cast<std::int64_t>(std::ceil(*options_.time_limit_ms * 1000.0));
  last_node_ = kNoNode;
  const double C = tree_.limit();
  const Gaussian& g = tree_.policy();

  ActionReport rep;
  auto finish = [&](ActionReport& r) -> ActionReport {
    D.counters.microseconds = static_cast<double>(Constellation::now_us() - D.start_us);
    r.counters = D.counters;
    totals_ += D.counters;
    return std::move(r);
  };
  auto no_action = [&](SampleOutcome outcome) {
    rep.outcome = outcome;
    rep.action.resize(0);
    return finish(rep);
  };
  auto with_action = [&](const Eigen::VectorXd& x, double cost, ActionSource src, NodeId v,
                         const std::string& path, double log_path) {
    rep.outcome = SampleOutcome::kAction;
    rep.action = x;
    rep.cost = cost;
    rep.source = src;
    rep.path = path;
    rep.log_path_probability = log_path;
    rep.log_density = log_path + g.log_density(x) - tree_.node(v).log_weight;
    last_node_ = v;
    return finish(rep);
  };
  // Time limit: the least-unsafe cached draw (docs/design.md §3, the paper's Monte Carlo variant).
  auto fallback = [&]() {
    if (tree_.best_unsafe_node() == kNoNode && !tree_.root_dead()) {
      const Eigen::MatrixXd X =
          draw_in_node(tree_, *sampler_, options_, Constellation::root(), options_.fallback_draws,
                       D.opportunistic, D.sampler_failed);
      for (Eigen::Index k = 0; k < X.cols(); ++k) {
        ++D.counters.draws;
        const double f = tree_.evaluate(X.col(k));
        if (f <= C)
          return with_action(X.col(k), f, ActionSource::kOpportunistic, Constellation::root(), "",
                             0.0);
        tree_.record_unsafe_draw(Constellation::root(), X.col(k), f);
      }
    }
    if (tree_.best_unsafe_node() == kNoNode) {
      return no_action(tree_.root_dead() ? SampleOutcome::kNoSafeAction : SampleOutcome::kBudget);
    }
    const Node& b = tree_.node(tree_.best_unsafe_node());
    rep.outcome = SampleOutcome::kAction;
    rep.action = b.best_unsafe_draw;
    rep.cost = b.best_unsafe_cost;
    rep.source = ActionSource::kFallback;
    rep.path = tree_.path(tree_.best_unsafe_node());
    rep.log_path_probability = kNaN;
    rep.log_density = kNaN;
    return finish(rep);
  };

  auto maybe_freeze = [&]() {
    if (options_.freeze_after_expansions >= 0 &&
        tree_.expansions() >= options_.freeze_after_expansions)
      tree_.freeze();
  };

  if (options_.mode == WalkMode::kExact && !exact_resolved_) {
    const RefineResult rr = tree_.resolve(&D.counters, D.deadline_us);
    switch (rr.status) {
      case RefineStatus::kResolved:
        exact_resolved_ = true;
        break;
      case RefineStatus::kTimeLimit:
        return fallback();
      case RefineStatus::kBudget:
      case RefineStatus::kFrozen:
      case RefineStatus::kDone:
        // The weights cannot be made exact: a clear status, never a silent approximation.
        return no_action(tree_.root_dead() ? SampleOutcome::kNoSafeAction : SampleOutcome::kBudget);
    }
  }
  maybe_freeze();

  const bool trials = options_.law == WalkLaw::kExactTrials;
  int frozen_restarts = 0;
  std::int64_t frozen_trials = 0;
  while (true) {  // one descent per iteration; restarts come back here
    if (tree_.root_dead()) return no_action(SampleOutcome::kNoSafeAction);
    NodeId u = Constellation::root();
    std::string path;
    double log_path = 0.0;
    bool restart = false;
    while (!restart) {
      if (D.past_deadline()) return fallback();
      const Node& n = tree_.node(u);
      assert(!n.dead());
      if (n.status == NodeStatus::kSafe) {
        // A proven-safe region: N truncated to it (the safe part of a split leaf, or a node).
        const ActionSource src =
            n.kind == NodeKind::kSafePart ? ActionSource::kLeaf : ActionSource::kSafeNode;
        for (int attempt = 0; attempt < options_.max_boundary_retries; ++attempt) {
          const Eigen::MatrixXd X =
              draw_in_node(tree_, *sampler_, options_, u, 1, D.truncated, D.sampler_failed);
          if (X.cols() == 0) return no_action(SampleOutcome::kBudget);
          ++D.counters.draws;
          const double f = tree_.evaluate(X.col(0));
          if (f <= C) return with_action(X.col(0), f, src, u, path, log_path);
          // Only within rounding of the region's boundary: redraw (measure-zero effect).
          tree_.record_unsafe_draw(u, X.col(0), f);
        }
        return no_action(SampleOutcome::kBudget);
      }
      // Opportunistic draws at a mixed node (the paper's early exit). Under exact trials only
      // the root's (each an accept/reject trial of N on I) and the frontier's one draw below.
      const bool unexpanded = n.status == NodeStatus::kUnexpanded;
      const int k =
          u == Constellation::root()
              ? options_.root_draws
              : (trials ? 0 : (unexpanded ? options_.frontier_draws : options_.interior_draws));
      if (k > 0) {
        const Eigen::MatrixXd X =
            draw_in_node(tree_, *sampler_, options_, u, k, D.opportunistic, D.sampler_failed);
        for (Eigen::Index j = 0; j < X.cols(); ++j) {
          ++D.counters.draws;
          const double f = tree_.evaluate(X.col(j));
          if (f <= C) {
            return_to_cache(tree_, u, X, static_cast<int>(j) + 1);
            return with_action(X.col(j), f, ActionSource::kOpportunistic, u, path, log_path);
          }
          tree_.record_unsafe_draw(u, X.col(j), f);
        }
      }
      const Node& m = tree_.node(u);
      if (m.num_children() > 0) {
        // Child choice ∝ w(child) (docs/design.md §2); dead children have weight 0 structurally.
        const NodeId c0 = m.children[0], c1 = m.children[1];
        const bool alive0 = c0 != kNoNode && !tree_.node(c0).dead();
        const bool alive1 = c1 != kNoNode && !tree_.node(c1).dead();
        assert(alive0 || alive1);
        NodeId next;
        double log_p;
        if (alive0 && alive1) {
          const double l0 = tree_.node(c0).log_weight, l1 = tree_.node(c1).log_weight;
          const double lt = log_add_exp(l0, l1);
          // Both weights underflowing in log space cannot happen for regions with mass; if it
          // did, the structure (both alive) still decides: an even choice.
          const double p0 = std::isfinite(lt) ? std::exp(l0 - lt) : 0.5;
          if (D.walk.uniform() < p0) {
            next = c0;
            log_p = std::isfinite(lt) ? l0 - lt : std::log(0.5);
          } else {
            next = c1;
            log_p = std::isfinite(lt) ? l1 - lt : std::log(0.5);
          }
        } else {
          next = alive0 ? c0 : c1;
          log_p = 0.0;
        }
        path.push_back(tree_.node(next).branch);
        log_path += log_p;
        u = next;
        continue;
      }
      // An unexpanded mixed node.
      if (trials) {
        // One accept/reject trial: the descent reached u with probability N(u)/w(root) and
        // draws from N truncated to u, so an accepted x has density N(x)/w(root) on S, i.e.
        // law π whatever the tree. A rejected trial refines u (unless frozen) and restarts.
        const Eigen::MatrixXd X =
            draw_in_node(tree_, *sampler_, options_, u, 1, D.truncated, D.sampler_failed);
        if (X.cols() == 0) return no_action(SampleOutcome::kBudget);
        ++D.counters.draws;
        const double f = tree_.evaluate(X.col(0));
        if (f <= C)
          return with_action(X.col(0), f, ActionSource::kOpportunistic, u, path, log_path);
        tree_.record_unsafe_draw(u, X.col(0), f);
        if (tree_.frozen()) {
          if (++frozen_trials >= options_.max_node_proposals)
            return no_action(SampleOutcome::kBudget);
        } else {
          const ExpandResult er = tree_.expand(u, &D.counters);
          if (er.status == ExpandStatus::kBudget) return no_action(SampleOutcome::kBudget);
          maybe_freeze();
        }
        ++D.counters.restarts;
        restart = true;
        continue;
      }
      if (tree_.frozen()) {
        // Frozen tree: rejection inside the node (law N truncated to u ∩ S). Batches double
        // (up to kMaxFrozenBatch) so that a small safe fraction costs few sampler calls; draws
        // left over after the first safe one go back to the node's cache.
        std::int64_t proposals = 0;
        std::int64_t batch = options_.terminal_batch;
        while (proposals < options_.max_node_proposals) {
          if (D.past_deadline()) return fallback();
          const int n_draw =
              static_cast<int>(std::min(batch, options_.max_node_proposals - proposals));
          batch = std::min<std::int64_t>(2 * batch, kMaxFrozenBatch);
          const Eigen::MatrixXd X =
              draw_in_node(tree_, *sampler_, options_, u, n_draw, D.truncated, D.sampler_failed);
          if (X.cols() == 0) return no_action(SampleOutcome::kBudget);
          for (Eigen::Index j = 0; j < X.cols(); ++j) {
            ++proposals;
            ++D.counters.draws;
            const double f = tree_.evaluate(X.col(j));
            if (f <= C) {
              return_to_cache(tree_, u, X, static_cast<int>(j) + 1);
              return with_action(X.col(j), f, ActionSource::kOpportunistic, u, path, log_path);
            }
            tree_.record_unsafe_draw(u, X.col(j), f);
          }
        }
        // No safe point found: u's safe mass may be 0 (loose bounds). Back to the root.
        if (++frozen_restarts > options_.max_frozen_restarts)
          return no_action(SampleOutcome::kBudget);
        ++D.counters.restarts;
        restart = true;
        continue;
      }
      const ExpandResult er = tree_.expand(u, &D.counters);
      if (er.status == ExpandStatus::kBudget) return no_action(SampleOutcome::kBudget);
      assert(er.status == ExpandStatus::kExpanded);
      maybe_freeze();
      // A mixed leaf whose split finds no safe part is itself unsafe: u is dead and the walk
      // must restart (continuing at a dead u looped forever: seen on a d = 1 network whose
      // flat leaf sits a few ulps above the limit).
      if (tree_.node(u).dead() ||
          (er.found_dead && (!er.leaf_split || options_.restart_after_leaf_split))) {
        // Unsafe mass discovered: the weights on the way here were too high; restart.
        ++D.counters.restarts;
        restart = true;
      }
    }
  }
}

}  // namespace constellation
