// Censored sampling on a constellation (seed paper §3 "Censored Sampling with Constellations"
// and Algorithm 1; docs/design.md §3.1–§3.2): draws actions x from the policy N(μ, Σ) restricted to
// the root box I and censored to S = {x : f(x) ≤ C}. Target: π(x) ∝ N(x) 1[x ∈ I] 1[f(x) ≤ C].
//
// Modes.
//   walk   From the root: at a safe node draw x ~ N truncated to it; at a split choose a child
//          with probability w(child)/w(node) (constellation.hpp); at an unexpanded node expand
//          it; at a mixed leaf split it by f = C (its unsafe part's mass joins known_unsafe of
//          every ancestor) and draw from N truncated to the safe part. When an expansion
//          discovers dead mass (an unsafe child, a node resolved unsafe, a subtree with all
//          children dead) the walk restarts from the root with the corrected weights.
//          Opportunistic draws (the paper's early exit, §3 "Time Complexity"): at a visited mixed
//          node draw k from N truncated to it, evaluate f, return the first safe one; unsafe
//          ones are kept (least unsafe first) for the time-limit fallback.
//   exact  Resolve the whole tree first (every mixed region refined until safe, unsafe or split
//          leaf; Constellation::resolve), so that weights are the safe masses, then walk. The
//          node budget stops it with outcome kBudget, never with a silent approximation.
//   Freezing (walk mode, freeze_after_expansions ≥ 0, or a frozen tree passed in): no further
//          expansion; an unexpanded node reached by the walk is sampled by rejection inside it
//          (draws from N truncated to the node until one is safe), source kOpportunistic. A node
//          where max_node_proposals draws find no safe point (its safe mass may be 0: bounds
//          are loose) sends the walk back to the root (a restart), at most max_frozen_restarts
//          times per action (then kBudget).
//
// Laws (what ActionReport::log_density reports). Let v be the node the action was drawn in and
// log_path_probability = Σ log(w(child)/w(parent)) over the branches of the final descent, with
// the weights at the moment each branch was chosen (= log(w(v)/w(root)), weights telescope).
//   log_density = log_path_probability + log N(x; μ, Σ) − log w(v).
//   * kSafeNode, kLeaf: w(v) = N(v), so this is exactly the density of the final descent's law
//     (fixed-weight walk to v, then N truncated to v).
//   * kOpportunistic: the draw's law given that the walk stopped at v is N truncated to v ∩ S,
//     whose normaliser N(v ∩ S) is unknown; w(v) ≥ N(v ∩ S) stands in for it, so the figure is
//     a lower bound of that density. When the weights are exact (exact mode, a resolved tree)
//     w(v) = N(v ∩ S) and the figure is exact: it equals log π(x) = log N(x) − log N(I ∩ S),
//     which is then also the law of the whole walk, with or without opportunistic draws.
//   * kFallback: NaN (the least-unsafe selection has no density).
//   * Under WalkLaw::kExactTrials and kBoundTrials the action's law is π; the figure (for a
//     trial at a frontier node: log N(x) − log w(root)) is ≤ log π(x) (w(root) ≥ N(I ∩ S)),
//     with equality once resolved with exact masses.
// A frozen walk without opportunistic draws has the fixed-weight law
//   q(x) = Σ_t [w(t)/w(root)] · N(x) 1[x ∈ t ∩ S] / N(t ∩ S)   over frontier nodes t,
// computable from the frozen tree and exact safe masses (tests do that on enumerable networks);
// frontier nodes with N(t ∩ S) = 0 are excluded by the restarts (q is then renormalised over
// the others), exactly so for nodes whose safe fraction is ≫ 1/max_node_proposals.
//
// Time limit (the paper's Monte Carlo variant; 200 ms in its experiments): when the limit
// passes, the least-unsafe cached draw of the tree is returned, flagged kFallback (if no draw
// was ever cached, fallback_draws draws from N on I are evaluated first). The truncated
// sampler's accept–reject draws in a node stop at the limit too (TruncatedSampler::sample's
// deadline): with a loose bound they could otherwise run for seconds. The tree's mass
// estimates and expansions are not interrupted (each is bounded work). Without a limit the
// walk is Las Vegas: it halts, returns a safe action whenever one exists, and reports
// kNoSafeAction only when the root is dead.
//
// Reproducibility: action `draw_index` uses the streams (seed, derive_stream(purpose,
// query_id, draw_index)) for purposes kWalk, kOpportunistic and kTruncatedDraw; the tree's own
// estimator calls use node-keyed streams (constellation.hpp). A sequence of draw indices on a
// query gives the same actions whatever the thread that runs it.
//
// Example:
//   WalkSampler walk(query, {.mode = WalkMode::kWalk, .tree = {.seed = 7}});
//   ActionReport r = walk.sample(0);   // r.action, r.cost ≤ C unless r.source == kFallback
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "constellation/action_report.hpp"
#include "constellation/constellation.hpp"
#include "constellation/query.hpp"
#include "constellation/truncated_sampler.hpp"

namespace constellation {

class TiltingSampler;

enum class WalkMode { kWalk, kExact };
std::string_view to_string(WalkMode m);
// "walk" or "exact"; throws InvalidInput naming the value otherwise.
WalkMode walk_mode_from_string(std::string_view name);

// What the walk does at an unexpanded mixed node (walk mode).
enum class WalkLaw {
  // The paper's Algorithm 1 as docs/design.md §3.1 states it (the default): expand the node and go
  // on
  // down (restart only when dead mass is found; a mixed leaf's safe part is sampled without
  // restarting). Biased toward regions whose safe mass is over-estimated until the tree is
  // resolved.
  kAlgorithm1,
  // Every descent is one accept/reject trial: at the unexpanded frontier node t reached (with
  // probability N(t)/w(root)) draw one x from N truncated to t; if f(x) ≤ C return it, else
  // expand t and restart. An accepted x has density N(x)/w(root) on S, so each trial's accepted
  // law is π whatever the tree, and so is the action's: exact censoring at every tree state
  // (up to the estimator's non-additivity; exact with exact-1d/exact-2d). Root draws are
  // trials too; interior draws are not (validate() rejects them); leaf splits restart.
  kExactTrials,
  // Exact trials with bound weights (docs/design.md §3.5): every frontier node t (unexpanded or
  // safe) weighs U_t, a certified upper bound of N(t) with a proposal g_t such that
  // N(x)1[x ∈ t]/g_t(x) ≤ U_t (minimax tilting: U_t = exp(ψ*_t), the tree's estimator
  // "tilting-bound"; with exact masses, d ≤ 2, U_t = N(t) and g_t = N truncated to t). A
  // descent reaches t with probability U_t / Σ U, proposes Y ~ g_t and accepts it with
  // probability N(Y)1[Y ∈ t]/(g_t(Y) U_t); a rejection restarts from the root. An accepted Y
  // is N restricted to the live frontier, exactly; it is returned if f(Y) ≤ C, else t is
  // expanded (children warm-started from t's saddle point) and the walk restarts. The action's
  // law is π at every tree state, in every dimension, with no estimated mass anywhere. Root
  // draws (root_draws, exact trials of N on I) are made on the first descent of each action
  // only; interior draws are not trials (validate() rejects them).
  kBoundTrials,
};
std::string_view to_string(WalkLaw l);
// "algorithm1", "exact-trials" or "bound-trials"; throws InvalidInput otherwise (its message
// prefixed by "OPTION: " when `option` is given, e.g. the command-line flag).
WalkLaw walk_law_from_string(std::string_view name, std::string_view option = {});
std::vector<std::string> walk_law_names();

struct WalkOptions {
  WalkMode mode = WalkMode::kWalk;
  WalkLaw law = WalkLaw::kAlgorithm1;
  ConstellationOptions tree;  // splitting, estimator, bounder, budget, seed, query id
  // Truncated-Gaussian sampler (truncated_sampler.hpp); empty: default_walk_sampler().
  std::string sampler;
  SamplerOptions sampler_options;
  std::optional<double> time_limit_ms;  // per action; none: Las Vegas
  // Opportunistic draws: at the root at the start of every descent, at an unexpanded mixed node
  // before expanding it, and at an already expanded mixed node.
  int root_draws = 8;
  int frontier_draws = 1;
  int interior_draws = 0;
  // A draw from N truncated to a region of Gaussian mass N(region) ≥ this is made by plain
  // rejection from N (acceptance rate N(region), exact in law); smaller regions use the sampler.
  double plain_rejection_min_mass = 0.1;
  // Draws made per call of the truncated sampler at a terminal node; the spares are cached on
  // the node for later actions (iid, so the law is unchanged).
  int terminal_batch = 8;
  // Restart from the root after splitting a mixed leaf (docs/design.md §3.1 samples the safe part
  // without restarting: false).
  bool restart_after_leaf_split = false;
  // Freeze the tree after this many expansions (−1: never).
  std::int64_t freeze_after_expansions = -1;
  // Proposal budget of rejection inside an unexpanded node of a frozen tree (kBudget past it).
  std::int64_t max_node_proposals = 1'000'000;
  int max_frozen_restarts = 16;
  int fallback_draws = 16;
  // A draw in a proven-safe region whose evaluated f exceeds C (only possible within rounding
  // of a boundary) is redrawn, at most this many times, then the action is kBudget.
  int max_boundary_retries = 64;
  // Test seam, never set in production: under bound-trials, retry a rejected proposal inside
  // its node instead of restarting from the root. This biases the law toward nodes whose
  // bound is loose (the node is chosen ∝ U_t but kept with probability 1 instead of N(t)/U_t);
  // the law tests must catch it (tests/walk_sampler_test.cpp).
  bool mutation_retry_in_node = false;
  // Names the invalid field; empty when valid.
  std::string validate() const;
};

// The seed paper's one count of opportunistic draws (`constellation sample --opportunistic`,
// Python's censor(opportunistic=)): k ≥ 0 sets root_draws and frontier_draws to k, and
// interior_draws to k under kAlgorithm1 (the trial laws make none at interior nodes); −1 keeps
// the defaults. Reads o.law, so set the law first. Names the invalid count (k < −1, nothing
// set); empty when applied.
std::string set_opportunistic_draws(WalkOptions& o, int k);

// The truncated sampler used when WalkOptions::sampler is empty: for d ≤ 2 "envelope-2d" in
// walk mode (a region serves few draws: small set-up) and "exact-2d" in exact mode (the
// resolved tree's regions serve many draws: the table amortises); "tilting" for d ≥ 3.
std::string default_walk_sampler(int d, WalkMode mode);

class WalkSampler {
 public:
  // Builds the constellation of `query` with options.tree. Throws InvalidInput (options,
  // query).
  WalkSampler(const Query& query, WalkOptions options);
  // Adopts a constellation (e.g. refined and frozen by a test); options.tree is ignored.
  WalkSampler(Constellation tree, WalkOptions options);
  ~WalkSampler();
  WalkSampler(WalkSampler&&) noexcept;
  WalkSampler& operator=(WalkSampler&&) noexcept;

  // One action. outcome kNoSafeAction when the root is (or becomes) dead, kBudget when the node
  // budget (exact mode, or an expansion the walk needs) or a sampler budget stops it.
  ActionReport sample(std::uint64_t draw_index);
  // Action `draw_index` in stages (walk mode under exact-trials or bound-trials; InvalidInput
  // otherwise): runs descents, each one complete trial with the refinement after it, until the
  // action is served (returned, as sample() would) or stop(counters of this action so far) is
  // true before a trial (nullopt). A later call with the same draw_index resumes the same
  // action, its streams and counters where they stopped; a call with another index, or
  // sample(), abandons it. With a stop that never fires this is sample(draw_index).
  std::optional<ActionReport> sample_until(std::uint64_t draw_index,
                                           const std::function<bool(const SampleCounters&)>& stop);

  const Constellation& constellation() const { return tree_; }
  Constellation& constellation() { return tree_; }
  const WalkOptions& options() const { return options_; }
  const TruncatedSampler& truncated_sampler() const { return *sampler_; }
  // The node the last action was drawn in (kNoNode after a fallback or no action).
  NodeId last_node() const { return last_node_; }
  // Work summed over every action so far.
  const SampleCounters& totals() const { return totals_; }
  // bound-trials: proposals whose weight exceeded their node's bound exp(ψ*) (0 unless the
  // bound's certificate is wrong; then those draws are not exact).
  std::int64_t bound_violations() const { return bound_violations_; }

 private:
  struct Draw;
  struct Descent {  // the position of the current descent
    NodeId u = Constellation::root();
    std::string path;
    double log_path = 0.0;
  };
  void init_samplers();
  // One descent from the root: the action, or nullopt for a restart.
  std::optional<ActionReport> descend(Draw& D);
  Draw start_draw(std::uint64_t draw_index) const;
  ActionReport finish(Draw& D, ActionReport r);
  ActionReport no_action(Draw& D, SampleOutcome outcome);
  ActionReport with_action(Draw& D, const Eigen::VectorXd& x, double cost, ActionSource src,
                           NodeId v, const Descent& w);
  // The one "evaluate draws, keep the first safe" loop: index of the first column of X with
  // f ≤ C (its cost in *cost), every unsafe one before it recorded at u; −1 if none.
  int first_safe(NodeId u, const Eigen::MatrixXd& X, Draw& D, double* cost);
  // n draws from N truncated to u (fewer when the truncated sampler's budget or the time limit
  // stopped it).
  Eigen::MatrixXd draw(NodeId u, int n, RandomStream& rng, Draw& D);
  ActionReport fallback(Draw& D);
  // draw() returned nothing: the fallback when the time limit stopped it, else kBudget.
  ActionReport no_draw(Draw& D);
  void maybe_freeze();
  std::optional<ActionReport> resolve_for_exact(Draw& D);
  ActionReport at_safe_node(Draw& D, const Descent& w);
  std::optional<ActionReport> opportunistic(Draw& D, const Descent& w);
  void choose_child(Draw& D, Descent& w);
  std::optional<ActionReport> refine_after_trial(Draw& D, NodeId u);
  std::optional<ActionReport> mass_trial(Draw& D, const Descent& w);
  std::optional<ActionReport> bound_trial(Draw& D, const Descent& w);
  std::optional<ActionReport> frozen_rejection(Draw& D, const Descent& w);
  bool expand_and_continue(Draw& D, const Descent& w, bool* budget);

  Constellation tree_;
  WalkOptions options_;
  std::unique_ptr<TruncatedSampler> sampler_;
  // bound-trials with bound weights: the tilting sampler limited to one proposal (one trial).
  std::unique_ptr<TiltingSampler> trial_sampler_;
  bool exact_masses_ = false;  // the tree's estimator is exact-1d/exact-2d
  NodeId last_node_ = kNoNode;
  SampleCounters totals_;
  std::int64_t bound_violations_ = 0;
  bool exact_resolved_ = false;
  std::unique_ptr<Draw> pending_;  // sample_until's unfinished action
  std::uint64_t pending_index_ = 0;
};

}  // namespace constellation
