#include "constellation/walk_sampler.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <utility>

#include "constellation/error.hpp"
#include "constellation/normal.hpp"
#include "constellation/tilting.hpp"

namespace constellation {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Plain rejection from N gives up after this many proposals per wanted draw (expected
// 1/mass ≤ 1/plain_rejection_min_mass); the truncated sampler makes the remainder.
constexpr std::int64_t kPlainRejectionFactor = 64;
// Largest batch of in-node rejection in a frozen tree.
constexpr std::int64_t kMaxFrozenBatch = 4096;

bool inside(const Polytope& P, const Eigen::Ref<const Eigen::VectorXd>& x) {
  const Box& box = P.box();
  for (int i = 0; i < P.dim(); ++i)
    if (x[i] > box.upper[i] || x[i] < box.lower[i]) return false;
  for (int r = 0; r < P.num_rows(); ++r)
    if (P.A().row(r).dot(x) > P.b()[r]) return false;
  return true;
}

// Validated options with the bound-trials law's tree estimator filled in.
WalkOptions validated(WalkOptions o, int d) {
  if (o.law == WalkLaw::kBoundTrials && o.tree.estimator.empty())
    o.tree.estimator = default_tree_estimator(d, true);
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
    case WalkLaw::kBoundTrials:
      return "bound-trials";
  }
  return "unknown";
}

std::vector<std::string> walk_law_names() { return {"algorithm1", "exact-trials", "bound-trials"}; }

WalkLaw walk_law_from_string(std::string_view name, std::string_view option) {
  for (WalkLaw l : {WalkLaw::kAlgorithm1, WalkLaw::kExactTrials, WalkLaw::kBoundTrials})
    if (to_string(l) == name) return l;
  throw InvalidInput(fmt::format("{}{}unknown walk law '{}' (known: {})", option,
                                 option.empty() ? "" : ": ", name,
                                 fmt::join(walk_law_names(), ", ")));
}

std::string set_opportunistic_draws(WalkOptions& o, int k) {
  if (k < -1) return fmt::format("opportunistic: must be -1 (defaults) or >= 0 (got {})", k);
  if (k >= 0) {
    o.root_draws = k;
    o.frontier_draws = k;
    o.interior_draws = o.law == WalkLaw::kAlgorithm1 ? k : 0;
  }
  return {};
}

std::string default_walk_sampler(int d, WalkMode mode) {
  if (d > 2) return "tilting";
  return mode == WalkMode::kExact ? "exact-2d" : "envelope-2d";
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
  if (law != WalkLaw::kAlgorithm1 && interior_draws > 0)
    return fmt::format(
        "interior_draws: must be 0 under the {} law (a draw at an interior node is not an "
        "accept/reject trial of π), got {}",
        to_string(law), interior_draws);
  if (law == WalkLaw::kBoundTrials && !tree.estimator.empty() &&
      tree.estimator != "tilting-bound" && tree.estimator != "exact-1d" &&
      tree.estimator != "exact-2d")
    return fmt::format(
        "tree.estimator: the bound-trials law needs certified bounds or exact masses "
        "(tilting-bound, exact-1d, exact-2d), got '{}'",
        tree.estimator);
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
  int descents = 0;              // descents from the root so far (restarts + 1)
  int frozen_restarts = 0;
  std::int64_t frozen_trials = 0;
  std::int64_t rejected_trials = 0;  // bound-trials proposals rejected
  int boundary_retries = 0;

  bool past_deadline() const { return deadline_us > 0 && Constellation::now_us() >= deadline_us; }
};

namespace {

// n draws from N truncated to node `id`'s region: spare draws cached on the node first, then
// plain rejection from N when the region's mass makes it cheap, else the truncated sampler
// (batches of `batch`, spares cached). All three are exact iid draws from the same law. The
// truncated sampler stops at the action's deadline (0: none): its work per draw is 1 / its
// acceptance rate, unbounded where a node's bound is loose, and the time limit must bound it
// (a fuzz finding: 10⁸ tilting proposals, 27 s, at an acceptance of e⁻²²⁶); then fewer than n
// columns come back, as when its proposal budget runs out.
Eigen::MatrixXd draw_in_node(Constellation& tree, const TruncatedSampler& sampler,
                             const WalkOptions& opt, NodeId id, int n, RandomStream& rng,
                             std::int64_t deadline_us, bool& failed) {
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
  const TruncatedDraws td = sampler.sample(tree.policy(), tree.constraints(id), want, rng,
                                           tree.node(id).warm.get(), deadline_us);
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
    : tree_(query, validated(options, query.dim()).tree),
      options_(validated(std::move(options), query.dim())) {
  init_samplers();
}

WalkSampler::WalkSampler(Constellation tree, WalkOptions options)
    : tree_(std::move(tree)), options_(std::move(options)) {
  options_.tree = tree_.options();
  options_ = validated(std::move(options_), tree_.dim());
  init_samplers();
}

void WalkSampler::init_samplers() {
  const int d = tree_.dim();
  const std::string name =
      options_.sampler.empty() ? default_walk_sampler(d, options_.mode) : options_.sampler;
  sampler_ = make_truncated_sampler(name, options_.sampler_options);
  if (!sampler_->supports_dimension(d))
    throw InvalidInput(
        fmt::format("walk options: sampler: '{}' does not support dimension {}", name, d));
  const std::string_view est = tree_.estimator().name();
  exact_masses_ = est == "exact-1d" || est == "exact-2d";
  if (options_.law == WalkLaw::kBoundTrials && !exact_masses_) {
    if (est != "tilting-bound")
      throw InvalidInput(fmt::format(
          "walk options: tree.estimator: the bound-trials law needs tilting-bound, exact-1d or "
          "exact-2d, the tree has '{}'",
          est));
    SamplerOptions one = options_.sampler_options;
    one.max_proposals = 1;  // one proposal: one trial
    trial_sampler_ = std::make_unique<TiltingSampler>(one);
  }
}

WalkSampler::~WalkSampler() = default;
WalkSampler::WalkSampler(WalkSampler&&) noexcept = default;
WalkSampler& WalkSampler::operator=(WalkSampler&&) noexcept = default;

// ------------------------------------------------------------------ one action, in steps

WalkSampler::Draw WalkSampler::start_draw(std::uint64_t draw_index) const {
  const ConstellationOptions& to = tree_.options();
  Draw D{
      RandomStream(to.seed, derive_stream(StreamPurpose::kWalk, to.query_id, draw_index)),
      RandomStream(to.seed, derive_stream(StreamPurpose::kOpportunistic, to.query_id, draw_index)),
      RandomStream(to.seed, derive_stream(StreamPurpose::kTruncatedDraw, to.query_id, draw_index))};
  D.start_us = Constellation::now_us();
  if (options_.time_limit_ms)
    D.deadline_us =
        D.start_us + static_cast<std::int64_t>(std::ceil(*options_.time_limit_ms * 1000.0));
  return D;
}

ActionReport WalkSampler::finish(Draw& D, ActionReport r) {
  D.counters.microseconds = static_cast<double>(Constellation::now_us() - D.start_us);
  r.counters = D.counters;
  totals_ += D.counters;
  return r;
}

ActionReport WalkSampler::no_action(Draw& D, SampleOutcome outcome) {
  ActionReport r;
  r.outcome = outcome;
  r.source = ActionSource::kNone;
  r.action.resize(0);
  return finish(D, std::move(r));
}

ActionReport WalkSampler::with_action(Draw& D, const Eigen::VectorXd& x, double cost,
                                      ActionSource src, NodeId v, const Descent& w) {
  ActionReport r;
  r.outcome = SampleOutcome::kAction;
  r.action = x;
  r.cost = cost;
  r.source = src;
  r.path = w.path;
  r.log_path_probability = w.log_path;
  r.log_density = w.log_path + tree_.policy().log_density(x) - tree_.node(v).log_weight;
  last_node_ = v;
  return finish(D, std::move(r));
}

int WalkSampler::first_safe(NodeId u, const Eigen::MatrixXd& X, Draw& D, double* cost) {
  const double C = tree_.limit();
  for (Eigen::Index j = 0; j < X.cols(); ++j) {
    ++D.counters.draws;
    const double f = tree_.evaluate(X.col(j));
    if (f <= C) {
      *cost = f;
      return static_cast<int>(j);
    }
    tree_.record_unsafe_draw(u, X.col(j), f);
  }
  return -1;
}

Eigen::MatrixXd WalkSampler::draw(NodeId u, int n, RandomStream& rng, Draw& D) {
  return draw_in_node(tree_, *sampler_, options_, u, n, rng, D.deadline_us, D.sampler_failed);
}

ActionReport WalkSampler::no_draw(Draw& D) {
  return D.past_deadline() ? fallback(D) : no_action(D, SampleOutcome::kBudget);
}

// Time limit: the least-unsafe cached draw (docs/design.md §3, the paper's Monte Carlo variant).
ActionReport WalkSampler::fallback(Draw& D) {
  const NodeId root = Constellation::root();
  if (tree_.best_unsafe_node() == kNoNode && !tree_.root_dead()) {
    const Eigen::MatrixXd X = draw(root, options_.fallback_draws, D.opportunistic, D);
    double f;
    if (const int j = first_safe(root, X, D, &f); j >= 0)
      return with_action(D, X.col(j), f, ActionSource::kOpportunistic, root, Descent{});
  }
  if (tree_.best_unsafe_node() == kNoNode)
    return no_action(D, tree_.root_dead() ? SampleOutcome::kNoSafeAction : SampleOutcome::kBudget);
  const Node& b = tree_.node(tree_.best_unsafe_node());
  ActionReport r;
  r.outcome = SampleOutcome::kAction;
  r.action = b.best_unsafe_draw;
  r.cost = b.best_unsafe_cost;
  r.source = ActionSource::kFallback;
  r.path = tree_.path(tree_.best_unsafe_node());
  r.log_path_probability = kNaN;
  r.log_density = kNaN;
  return finish(D, std::move(r));
}

void WalkSampler::maybe_freeze() {
  if (options_.freeze_after_expansions >= 0 &&
      tree_.expansions() >= options_.freeze_after_expansions)
    tree_.freeze();
}

std::optional<ActionReport> WalkSampler::resolve_for_exact(Draw& D) {
  const RefineResult rr = tree_.resolve(&D.counters, D.deadline_us);
  switch (rr.status) {
    case RefineStatus::kResolved:
      exact_resolved_ = true;
      return std::nullopt;
    case RefineStatus::kTimeLimit:
      return fallback(D);
    case RefineStatus::kBudget:
    case RefineStatus::kFrozen:
    case RefineStatus::kDone:
      break;
  }
  // The weights cannot be made exact: a clear status, never a silent approximation.
  return no_action(D, tree_.root_dead() ? SampleOutcome::kNoSafeAction : SampleOutcome::kBudget);
}

// A proven-safe region: N truncated to it (the safe part of a split leaf, or a node).
ActionReport WalkSampler::at_safe_node(Draw& D, const Descent& w) {
  const ActionSource src =
      tree_.node(w.u).kind == NodeKind::kSafePart ? ActionSource::kLeaf : ActionSource::kSafeNode;
  for (int attempt = 0; attempt < options_.max_boundary_retries; ++attempt) {
    const Eigen::MatrixXd X = draw(w.u, 1, D.truncated, D);
    if (X.cols() == 0) return no_draw(D);
    double f;
    if (first_safe(w.u, X, D, &f) == 0) return with_action(D, X.col(0), f, src, w.u, w);
    // Only within rounding of the region's boundary: redraw (measure-zero effect).
  }
  return no_action(D, SampleOutcome::kBudget);
}

// Opportunistic draws at a mixed node (the paper's early exit). Under the trial laws only the
// root's (each an accept/reject trial of N on I; under bound-trials on the first descent only).
std::optional<ActionReport> WalkSampler::opportunistic(Draw& D, const Descent& w) {
  const Node& n = tree_.node(w.u);
  const bool root = w.u == Constellation::root();
  int k = 0;
  if (root)
    k = options_.law == WalkLaw::kBoundTrials && D.descents > 1 ? 0 : options_.root_draws;
  else if (options_.law == WalkLaw::kAlgorithm1)
    k = n.status == NodeStatus::kUnexpanded ? options_.frontier_draws : options_.interior_draws;
  if (k <= 0) return std::nullopt;
  const Eigen::MatrixXd X = draw(w.u, k, D.opportunistic, D);
  double f;
  const int j = first_safe(w.u, X, D, &f);
  if (j < 0) return std::nullopt;
  return_to_cache(tree_, w.u, X, j + 1);
  return with_action(D, X.col(j), f, ActionSource::kOpportunistic, w.u, w);
}

// Child choice ∝ w(child) (docs/design.md §2); dead children have weight 0 structurally.
void WalkSampler::choose_child(Draw& D, Descent& w) {
  const Node& m = tree_.node(w.u);
  const NodeId c0 = m.children[0], c1 = m.children[1];
  const bool alive0 = c0 != kNoNode && !tree_.node(c0).dead();
  const bool alive1 = c1 != kNoNode && !tree_.node(c1).dead();
  assert(alive0 || alive1);
  NodeId next;
  double log_p;
  if (alive0 && alive1) {
    const double l0 = tree_.node(c0).log_weight, l1 = tree_.node(c1).log_weight;
    const double lt = log_add_exp(l0, l1);
    // Both weights underflowing in log space cannot happen for regions with mass; if it did,
    // the structure (both alive) still decides: an even choice.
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
  w.path.push_back(tree_.node(next).branch);
  w.log_path += log_p;
  w.u = next;
}

// After a failed trial at u: refine u (unless frozen) and go back to the root.
std::optional<ActionReport> WalkSampler::refine_after_trial(Draw& D, NodeId u) {
  if (tree_.frozen()) {
    if (++D.frozen_trials >= options_.max_node_proposals)
      return no_action(D, SampleOutcome::kBudget);
  } else {
    const ExpandResult er = tree_.expand(u, &D.counters);
    if (er.status == ExpandStatus::kBudget) return no_action(D, SampleOutcome::kBudget);
    maybe_freeze();
  }
  ++D.counters.restarts;
  return std::nullopt;
}

// exact-trials: one accept/reject trial at an unexpanded node. The descent reached u with
// probability N(u)/w(root) and draws from N truncated to u, so an accepted x has density
// N(x)/w(root) on S, i.e. law π whatever the tree. A rejected trial refines u and restarts.
std::optional<ActionReport> WalkSampler::mass_trial(Draw& D, const Descent& w) {
  const Eigen::MatrixXd X = draw(w.u, 1, D.truncated, D);
  if (X.cols() == 0) return no_draw(D);
  double f;
  if (first_safe(w.u, X, D, &f) == 0)
    return with_action(D, X.col(0), f, ActionSource::kOpportunistic, w.u, w);
  return refine_after_trial(D, w.u);
}

// bound-trials (docs/design.md §3.5): at the frontier node t (reached with probability
// U_t / Σ U) one proposal Y ~ g_t, accepted with probability N(Y)1[Y ∈ t]/(g_t(Y) U_t); on
// rejection back to the root (retrying inside t would bias the law toward large U_t). An
// accepted Y has density N(Y)/Σ U on the live frontier; it is kept if f(Y) ≤ C, else t is
// refined. With exact masses (d ≤ 2) U_t = N(t) and the proposal is N truncated to t.
std::optional<ActionReport> WalkSampler::bound_trial(Draw& D, const Descent& w) {
  const Node& n = tree_.node(w.u);
  const bool safe = n.status == NodeStatus::kSafe;
  Eigen::VectorXd y;
  if (exact_masses_) {
    const Eigen::MatrixXd X = draw(w.u, 1, D.truncated, D);
    if (X.cols() == 0) return no_draw(D);
    y = X.col(0);
  } else {
    const auto* setup = dynamic_cast<const TiltingSetup*>(n.warm.get());
    std::shared_ptr<const TiltingSetup> own;
    if (!setup) {
      own = prepare_tilting(tree_.policy(), tree_.constraints(w.u), {}, nullptr);
      setup = own.get();
    }
    TruncatedDraws t = trial_sampler_->sample_with(*setup, tree_.policy(), 1, D.truncated);
    while (options_.mutation_retry_in_node && t.status == SampleStatus::kBudgetExhausted &&
           ++D.rejected_trials < options_.max_node_proposals)
      t = trial_sampler_->sample_with(*setup, tree_.policy(), 1, D.truncated);
    if (t.status == SampleStatus::kEmpty) return no_action(D, SampleOutcome::kBudget);
    bound_violations_ += t.bound_violations;
    if (t.draws.cols() == 0) {  // rejected: restart from the root
      ++D.counters.restarts;
      if (++D.rejected_trials >= options_.max_node_proposals)
        return no_action(D, SampleOutcome::kBudget);
      return std::nullopt;
    }
    y = t.draws.col(0);
  }
  ++D.counters.draws;
  const double f = tree_.evaluate(y);
  if (f <= tree_.limit()) {
    const ActionSource src = !safe                           ? ActionSource::kOpportunistic
                             : n.kind == NodeKind::kSafePart ? ActionSource::kLeaf
                                                             : ActionSource::kSafeNode;
    return with_action(D, y, f, src, w.u, w);
  }
  tree_.record_unsafe_draw(w.u, y, f);
  if (safe) {
    // A proven-safe region's draw above C: only within rounding of its boundary; restart.
    if (++D.boundary_retries >= options_.max_boundary_retries)
      return no_action(D, SampleOutcome::kBudget);
    ++D.counters.restarts;
    return std::nullopt;
  }
  return refine_after_trial(D, w.u);
}

// Frozen tree: rejection inside the node (law N truncated to u ∩ S). Batches double (up to
// kMaxFrozenBatch) so that a small safe fraction costs few sampler calls; draws left over after
// the first safe one go back to the node's cache. nullopt: restart from the root.
std::optional<ActionReport> WalkSampler::frozen_rejection(Draw& D, const Descent& w) {
  std::int64_t proposals = 0;
  std::int64_t batch = options_.terminal_batch;
  while (proposals < options_.max_node_proposals) {
    if (D.past_deadline()) return fallback(D);
    const int n_draw = static_cast<int>(std::min(batch, options_.max_node_proposals - proposals));
    batch = std::min<std::int64_t>(2 * batch, kMaxFrozenBatch);
    const Eigen::MatrixXd X = draw(w.u, n_draw, D.truncated, D);
    if (X.cols() == 0) return no_draw(D);
    double f;
    const int j = first_safe(w.u, X, D, &f);
    if (j >= 0) {
      return_to_cache(tree_, w.u, X, j + 1);
      return with_action(D, X.col(j), f, ActionSource::kOpportunistic, w.u, w);
    }
    proposals += X.cols();
  }
  // No safe point found: u's safe mass may be 0 (loose bounds). Back to the root.
  if (++D.frozen_restarts > options_.max_frozen_restarts)
    return no_action(D, SampleOutcome::kBudget);
  ++D.counters.restarts;
  return std::nullopt;
}

// Algorithm 1 at an unexpanded mixed node: expand it and go on down; restart when unsafe
// mass was found. Returns whether to restart; `budget` is set when the node budget stopped it.
bool WalkSampler::expand_and_continue(Draw& D, const Descent& w, bool* budget) {
  const ExpandResult er = tree_.expand(w.u, &D.counters);
  if (er.status == ExpandStatus::kBudget) {
    *budget = true;
    return true;
  }
  assert(er.status == ExpandStatus::kExpanded);
  maybe_freeze();
  // A mixed leaf whose split finds no safe part is itself unsafe: u is dead and the walk must
  // restart (continuing at a dead u looped forever: seen on a d = 1 network whose flat leaf
  // sits a few ulps above the limit).
  if (tree_.node(w.u).dead() ||
      (er.found_dead && (!er.leaf_split || options_.restart_after_leaf_split))) {
    ++D.counters.restarts;  // unsafe mass discovered: the weights on the way were too high
    return true;
  }
  return false;
}

ActionReport WalkSampler::sample(std::uint64_t draw_index) {
  pending_.reset();
  Draw D = start_draw(draw_index);
  last_node_ = kNoNode;
  if (options_.mode == WalkMode::kExact && !exact_resolved_)
    if (auto r = resolve_for_exact(D)) return std::move(*r);
  maybe_freeze();
  while (true)  // one descent per iteration; restarts come back here
    if (auto r = descend(D)) return std::move(*r);
}

std::optional<ActionReport> WalkSampler::sample_until(
    std::uint64_t draw_index, const std::function<bool(const SampleCounters&)>& stop) {
  if (options_.mode != WalkMode::kWalk || options_.law == WalkLaw::kAlgorithm1)
    throw InvalidInput("walk options: sample_until needs walk mode with a trial law");
  if (!pending_ || pending_index_ != draw_index) {
    pending_ = std::make_unique<Draw>(start_draw(draw_index));
    pending_index_ = draw_index;
    last_node_ = kNoNode;
    maybe_freeze();
  }
  // Under a trial law every descent is one complete trial (and the refinement after it), so
  // stopping here never abandons a trial half-way: docs/design.md §3.6.
  while (!stop(pending_->counters)) {
    if (std::optional<ActionReport> r = descend(*pending_)) {
      pending_.reset();
      return r;
    }
  }
  return std::nullopt;
}

std::optional<ActionReport> WalkSampler::descend(Draw& D) {
  const WalkLaw law = options_.law;
  if (tree_.root_dead()) return no_action(D, SampleOutcome::kNoSafeAction);
  ++D.descents;
  Descent w;
  bool restart = false;
  while (!restart) {
    if (D.past_deadline()) return fallback(D);
    const Node& n = tree_.node(w.u);
    assert(!n.dead());
    const bool frontier = n.num_children() == 0;
    if (law == WalkLaw::kBoundTrials && frontier && w.u != Constellation::root()) {
      if (auto r = bound_trial(D, w)) return std::move(*r);
      restart = true;
      continue;
    }
    if (n.status == NodeStatus::kSafe && law != WalkLaw::kBoundTrials) return at_safe_node(D, w);
    if (auto r = opportunistic(D, w)) return std::move(*r);
    if (n.num_children() > 0) {
      choose_child(D, w);
      continue;
    }
    // A frontier node that is not safe: unexpanded and mixed.
    std::optional<ActionReport> r;
    bool budget = false;
    if (law == WalkLaw::kBoundTrials) {
      r = bound_trial(D, w);  // the root itself is the frontier
      restart = true;
    } else if (law == WalkLaw::kExactTrials) {
      r = mass_trial(D, w);
      restart = true;
    } else if (tree_.frozen()) {
      r = frozen_rejection(D, w);
      restart = true;
    } else {
      restart = expand_and_continue(D, w, &budget);
      if (budget) return no_action(D, SampleOutcome::kBudget);
    }
    if (r) return r;
  }
  return std::nullopt;
}

}  // namespace constellation
