// The censored-sampling front end (docs/design.md §3): one entry point for the four modes, one
// query or a batch of independent queries, the API a training loop calls once per environment
// step for a vector of environments.
//
// Modes and the law each draws from (docs/design.md §3; target π(x) ∝ N(x) 1[x ∈ I] 1[f(x) ≤ C]):
//   walk       the seed paper's Algorithm 1 on a lazily built constellation (walk_sampler.hpp):
//              exactly π once the tree is resolved, otherwise the law it reports per action.
//   exact      resolve the tree first, then walk: exactly π (node budget → kBudget).
//   rejection  draw from N on I, keep the first draw with f ≤ C: exactly π, the ground truth and
//              the baseline. A proposal budget gives outcome kBudget.
//   auto       docs/design.md §3.6, the front end a training loop should call: rejection draws
//              from N on I (from their own stream) and trials of the walk with an exact law
//              (bound-trials, or exact-trials when `walk.law` says so) on the query's tree, built
//              only when first needed. Every rejection proposal and every tree descent is one
//              complete accept/reject trial, and which kind comes next depends only on the
//              trials that failed before it, so the action's law is exactly π.
//              auto_rejection_draws chooses the rule:
//              kAutoByWork (the default): ski rental on counted work. A rejection proposal is
//              one unit; the tree's nodes, LP calls, draws and rejected tilted proposals cost
//              units given by auto_work_model (the network's multiply-adds and the dimension).
//              192 rejection proposals first; then, in turn, tree trials while the tree's work
//              plus its last trial's stays within share × the proposals made so far, and
//              rejection stages of max(192, a quarter of the proposals so far). The share is 1,
//              or 8 where the failed proposals' costs predict a safe mass small enough that the
//              tree should win (auto_tree_share below); after max_proposals
//              rejection proposals only the tree goes on. No time is measured, so a
//              seed fixes every action whatever the timing and the thread count. Measured
//              (bench_censored --fresh-targets, median first action on a fresh tree against the
//              better of rejection and bound-trials in the same run; 2 shared cores, load 5):
//              0.95–1.2× at safe mass 0.5 and 1e-2 on 62→8→8→1 and 68→64→64→1, 0.74–1.63× at
//              1e-5 where the tree wins (1.9–3.2× with share 1); at d = 12 (where the tree
//              starts only after 768 failed proposals) about rejection's cost at 0.5 and 1e-2.
//              k ≥ 0: k draws, then the tree until it serves.
//              kAutoOnline: k = ⌈½ T_tree / c_rej⌉ clamped to [16, 10⁶] from the running mean
//              wall time of a tree-served action and of one rejection proposal per network
//              shape in this process (256 until a tree action has been timed); the actions
//              then depend on timing and are not reproducible from the seed.
//              ActionReport::source says which path served (rejection, or a tree source) and
//              rejection_draws the rejection proposals made for the action (k for a fixed k).
//   linear     Dalal et al. (2018)'s linear safety layer (linear_safety_layer.hpp): draw a from N
//              on I and project it onto the model's safe half-space. NOT π: the model may be wrong
//              (the seed paper's point), so the action may be unsafe under f; each action carries
//              its true cost f(a*) and the model's prediction.
//
// Draws from N on the root box (rejection, linear): a diagonal Σ factorises, so each coordinate
// is drawn from its truncated normal (Botev's trandn, exact); otherwise plain proposals from N
// are kept when inside I, unless the box may hold little mass (Bonferroni's lower bound
// 1 − Σ_i P(x_i ∉ [l_i, u_i]) of N(I) below kMinPlainBoxMass), when the "tilting" truncated
// sampler on the box is used. All three are exact in law.
//
// log_density per mode (ActionReport::log_density):
//   walk/exact  as walk_sampler.hpp states.
//   rejection   log N(x) − log N(I) − log p̂, with p̂ = safe draws / proposals of this query so far
//               (sample_query: over all of its draws): the exact law π with its normaliser
//               N(I ∩ S)/N(I) estimated.
//   linear      log N(a) − log N(I) of the policy's draw a before projection: the projected law
//               has no density on the boundary (it is singular there), so the figure is the
//               density of the proposal, the term a policy gradient through Dalal's layer uses.
//
// Reproducibility. Query index q and draw index i key every random stream: walk and exact use
// WalkSampler's streams with query_id = q (the tree's own calls are node-keyed); rejection and
// linear use RandomStream(seed, derive_stream(kTruncatedDraw, q, i)). sample_batch() runs the
// queries on OpenMP threads with each query's work on one thread, so its results (actions,
// costs, paths, densities, counters other than microseconds) are bit-identical for any thread
// count. A time limit makes results depend on timing, by nature.
//
// Example (one PPO step over a vector of environments):
//   CensoredSamplerOptions opt{.mode = SamplingMode::kWalk, .count = 1, .seed = step};
//   std::vector<QueryResult> r = sample_batch(queries, opt);
//   Eigen::VectorXd a0 = r[0].actions[0].action;  double lp0 = r[0].actions[0].log_density;
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "constellation/action_report.hpp"
#include "constellation/constellation.hpp"
#include "constellation/json_util.hpp"
#include "constellation/linear_safety_layer.hpp"
#include "constellation/query.hpp"
#include "constellation/walk_sampler.hpp"

namespace constellation {

enum class SamplingMode { kWalk, kExact, kRejection, kLinear, kAuto };
std::string_view to_string(SamplingMode m);  // "walk", "exact", "rejection", "linear", "auto"
// Throws InvalidInput naming `option` and the known names.
SamplingMode sampling_mode_from_string(std::string_view name, const std::string& option = "mode");
std::vector<std::string> sampling_mode_names();

// Below this lower bound of N(I) (Bonferroni), non-diagonal box draws use the "tilting"
// truncated sampler instead of plain proposals from N (whose acceptance is N(I)).
inline constexpr double kMinPlainBoxMass = 0.5;

struct CensoredSamplerOptions {
  SamplingMode mode = SamplingMode::kWalk;
  int count = 1;               // actions per query
  std::uint64_t seed = 0;      // keys every random stream
  double time_limit_ms = 0.0;  // per action; 0: none (Las Vegas). walk, exact, rejection
  // The walk sampler's options (walk_sampler.hpp) for walk, exact and auto's tree stage: the one
  // home of the walk's law (WalkLaw, docs/design.md §3.5; default kAlgorithm1, the paper's), its
  // terminal-node sampler (empty: default_walk_sampler()), its opportunistic draws
  // (set_opportunistic_draws: one count for all three) and, in walk.tree, the tree's splitting
  // strategy, mass estimator (empty: default_tree_estimator(d); also N(I) for the box draws of
  // rejection, linear and auto), bounder and node budget. The front end sets walk.mode (from
  // `mode`), walk.tree.seed (`seed`), walk.tree.query_id (the query index) and
  // walk.time_limit_ms (`time_limit_ms`): validate() rejects them set here. auto: the tree stage
  // uses bound-trials unless walk.law is kExactTrials, and no opportunistic draws (the rejection
  // stage made them).
  WalkOptions walk;
  // auto: rejection draws before the tree (see the top): k ≥ 0 fixed, kAutoByDimension (the
  // default, reproducible from the seed) or kAutoOnline (from measured time, not reproducible).
  static constexpr std::int64_t kAutoOnline = -1;
  static constexpr std::int64_t kAutoByWork = -2;
  static constexpr std::int64_t kAutoByDimension = kAutoByWork;  // its former name
  std::int64_t auto_rejection_draws = kAutoByWork;
  // kAutoByWork: let the failed proposals' costs predict the safe mass and raise the tree's
  // share where it predicts the tree wins (auto_tree_share); false: the share is always
  // kAutoTreeShare (the rule without prediction, kept for comparison).
  bool auto_predict = true;
  // OpenMP threads for sample_batch; 0: the OpenMP default (omp_get_max_threads()).
  int threads = 0;
  // rejection: proposals (draws from N on I evaluated on f) per action before kBudget.
  std::int64_t max_proposals = 10'000'000;
  // linear: projection rule.
  ProjectionMethod projection = ProjectionMethod::kLargestMultiplier;
  // Names the invalid field and why ("walk.tree.split: ..." for the walk's, from
  // WalkOptions::validate()); empty when valid.
  std::string validate() const;
};

// Linear mode: what happened to one action (parallel to QueryResult::actions).
struct LinearActionDetail {
  Eigen::VectorXd proposed;          // the policy's draw a (from N on I)
  double proposed_cost = 0.0;        // f(a) on the cost network
  double proposed_model_cost = 0.0;  // c + gᵀa (largest over constraints)
  double model_cost = 0.0;           // c + gᵀa* (largest over constraints): ≤ C when projected
  Eigen::VectorXd multipliers;       // λ
  bool projected = false;
  ProjectionStatus status = ProjectionStatus::kOk;
};

struct QueryStats {
  SamplingMode mode = SamplingMode::kWalk;
  std::uint64_t query_index = 0;
  // Worst outcome among the actions: kNoSafeAction or kBudget if an action had it (sampling
  // stops at the first such action), else kAction.
  SampleOutcome outcome = SampleOutcome::kAction;
  int fallbacks = 0;          // actions with source kFallback (time limit; unsafe)
  int unsafe_actions = 0;     // actions with f(a) > C (fallbacks; linear mode when the model errs)
  SampleCounters totals;      // summed over the actions (tree work included for walk/exact)
  double microseconds = 0.0;  // wall time of the query (construction included)
  // walk, exact: the constellation after the last action.
  std::optional<ConstellationSummary> tree;
  // rejection, linear: proposals from N on I and the safe ones among them (rejection).
  std::int64_t proposals = 0;
  std::int64_t safe_proposals = 0;
  double log_box_mass = 0.0;  // log N(I) (rejection, linear)
  std::string box_sampler;    // "truncated-coordinates", "rejection-from-N", "tilting"
  // linear: the model used.
  std::optional<LinearModelSource> linear_source;
  std::optional<LinearCostModel> linear_model;
};

struct QueryResult {
  std::vector<ActionReport> actions;
  std::vector<LinearActionDetail> linear;  // linear mode only, one per action
  QueryStats stats;
};

// auto's work model (kAutoByWork): the cost of the tree's counted work in units of one
// rejection proposal of the query, a function of the network's shape and the dimension only.
struct AutoWorkModel {
  double per_node = 0.0;     // a node created (its bounds and mass)
  double per_lp = 0.0;       // an LP call
  double per_draw = 1.0;     // a draw evaluated on f (sampler and forward pass)
  double per_restart = 0.0;  // a descent ending without a draw (a rejected tilted proposal)
  double first_trial = 0.0;  // the prior for building the tree and its first trial
  // The prior for a tree that serves: a node per hidden neuron at d ≤ 2; ∞ at d ≥ 3, where no
  // prior holds (a fresh tree there may need 10⁴ nodes), so that auto_tree_share stays 1.
  double typical_tree = 0.0;
};
AutoWorkModel auto_work_model(const Query& query);
double auto_tree_work(const AutoWorkModel& model, const SampleCounters& counters);

// The costs f(x) of an action's failed rejection proposals, what kAutoByWork predicts the safe
// mass from: their number and the smallest kTail of them.
struct FailedCosts {
  static constexpr std::size_t kTail = 64;
  std::int64_t n = 0;
  // Costs appended in place (no allocation, no ordering per cost: adding must cost next to
  // nothing beside a proposal); when full, only the smallest kTail are kept. So it always holds
  // the smallest min(n, kTail) costs.
  std::array<double, 4 * kTail> kept;
  std::size_t kept_count = 0;
  void add(double cost);  // ignores a non-finite cost
};
// Predicted safe mass P(f ≤ C) from the failed proposals' costs: an exponential lower tail
// through the k-th smallest cost x_(k) (k = max(8, n/16), at most kTail − 1),
// p̂ = (k/n) exp(−(x_(k) − C)/β), β the mean of x_(k) − x_(i) over i < k; k/n when C is not
// below x_(k). Why this fit: f is piecewise linear in a Gaussian action, so its lower tail is
// Gaussian-like and lighter than the exponential one fitted, and p̂ over-predicts (only
// making auto favour rejection) rather than under-predicts. A normal fit of all the costs was
// tried and dropped: on 62→8→8→1 seed21 (bench_censored --fresh-targets) it predicted 1e-2 for
// a true 1e-5, and a heavy lower tail would make it under-predict. Measured on the six d = 2
// fresh-target networks at a true 1e-5 (192 costs, 300 subsamples each): median p̂ 3e-4 to
// 8e-4 on five, 2e-7 on 62→8→8→1 seed22; at a true 1e-2: 3e-3 to 5e-3. 1 with fewer than 16
// costs, 0 when C is below costs that do not vary.
double auto_predicted_safe_mass(const FailedCosts& failed, double limit);
// kAutoByWork's tree share (ski rental with a prediction, Purohit, Svitkina & Kumar, "Improving
// online algorithms via ML predictions", NeurIPS 2018): the tree's counted work may reach
// share × the rejection proposals made so far. Rejection is memoryless, so 1/p̂ proposals are
// still expected whatever failed before; where that is kAutoBuyFactor times a prior of the
// tree's work (one node per hidden neuron, AutoWorkModel::typical_tree) or more, the prediction
// says the tree wins and the share is kAutoShareTrusted (the action then costs about
// (1 + 1/share) × the tree's work when the tree serves, and at most (1 + share) × rejection's
// when the prediction was wrong), otherwise kAutoTreeShare (1: ski rental without prediction,
// twice the cheaper at worst).
inline constexpr double kAutoTreeShare = 1.0;
inline constexpr double kAutoShareTrusted = 8.0;
inline constexpr double kAutoBuyFactor = 2.0;
double auto_tree_share(const AutoWorkModel& model, double predicted_safe_mass);

// One query with a persistent state across its draws (the constellation for walk/exact, the
// linear model and box sampler for linear/rejection): later draws on the same query cost less.
class CensoredSampler {
 public:
  // Throws InvalidInput for invalid options (naming the field) or a query the mode cannot use.
  CensoredSampler(const Query& query, const CensoredSamplerOptions& options,
                  std::uint64_t query_index = 0);
  ~CensoredSampler();
  CensoredSampler(CensoredSampler&&) noexcept;
  CensoredSampler& operator=(CensoredSampler&&) noexcept;

  // Action `draw_index` (the key of its random streams). In linear mode `detail`, if given,
  // receives the projection's record.
  ActionReport sample(std::uint64_t draw_index, LinearActionDetail* detail = nullptr);
  QueryStats stats() const;

  const CensoredSamplerOptions& options() const { return options_; }
  const Query& query() const { return query_; }
  // The walk sampler (walk, exact), else null.
  const WalkSampler* walk() const { return walk_.get(); }
  WalkSampler* walk() { return walk_.get(); }

 private:
  struct BoxSampler;
  Eigen::VectorXd draw_in_box(RandomStream& rng, SampleCounters& c);
  ActionReport sample_rejection(std::uint64_t draw_index, std::int64_t max_proposals,
                                StreamPurpose purpose);
  // `failed`, if given, receives the costs of the proposals that were not accepted. Blocks of
  // proposals (one batched forward pass each) start at first_block and double up to 256.
  ActionReport sample_rejection_with(RandomStream& rng, std::int64_t max_proposals,
                                     FailedCosts* failed = nullptr, int first_block = 1);
  ActionReport sample_auto(std::uint64_t draw_index);
  ActionReport sample_auto_by_work(std::uint64_t draw_index);
  void make_walk(const CensoredSamplerOptions& o);
  ActionReport sample_linear(std::uint64_t draw_index, LinearActionDetail* detail);
  double rejection_log_normaliser() const;

  Query query_;
  CensoredSamplerOptions options_;
  std::uint64_t query_index_ = 0;
  std::unique_ptr<WalkSampler> walk_;
  std::unique_ptr<BoxSampler> box_;
  std::optional<LinearCostModel> linear_model_;
  std::optional<LinearModelSource> linear_source_;
  SampleCounters totals_;
  std::int64_t proposals_ = 0;
  std::int64_t safe_proposals_ = 0;
  int fallbacks_ = 0;
  int unsafe_actions_ = 0;
  double construction_us_ = 0.0;
};

// options.count actions of one query (draw indices 0..count−1); stops early at the first action
// whose outcome is not kAction (no safe action, budget), which is kept as the last report.
QueryResult sample_query(const Query& query, const CensoredSamplerOptions& options,
                         std::uint64_t query_index = 0);

// options.count actions of one query, each on a fresh sampler (a new tree) with its own
// streams: action i is action 0 of sample_query(query, options, first_index + i). What a
// training loop pays per environment step; stats sum the work and keep the last tree.
QueryResult sample_query_fresh(const Query& query, const CensoredSamplerOptions& options,
                               std::uint64_t first_index = 0);

// sample_query(queries[q], options, q) for every q, in parallel over queries with OpenMP
// (options.threads). Bit-identical for any thread count (see the top). An InvalidInput thrown
// by one query is rethrown (the lowest index first) after every thread has finished.
std::vector<QueryResult> sample_batch(std::span<const Query> queries,
                                      const CensoredSamplerOptions& options);

// The batch API a training loop calls once per environment step (one query per environment,
// `count` actions each): sample_batch with mode auto by default (exact in law, the faster of
// rejection and the tree chosen online).
inline CensoredSamplerOptions censor_defaults() {
  CensoredSamplerOptions o;
  o.mode = SamplingMode::kAuto;
  return o;
}
std::vector<QueryResult> censor(std::span<const Query> queries,
                                const CensoredSamplerOptions& options = censor_defaults());

// JSON forms used by the CLI (`sample`, `mass`) and the studies. Non-finite numbers go through
// json_number(). An action entry: action, cost, safe (cost ≤ limit), outcome, source,
// log_density, path, path_probability, log_path_probability and the counters (nodes_expanded,
// bound_calls, mass_calls, lp_calls, draws, restarts, microseconds).
json action_report_json(const ActionReport& r, double limit);
json counters_json(const SampleCounters& c);
json safe_mass_json(const SafeMassInterval& s);
json constellation_summary_json(const ConstellationSummary& s);
json linear_detail_json(const LinearActionDetail& d);
// {"samples": [...], "stats": {...}} of one query (mode-specific fields as in the README).
json query_result_json(const QueryResult& r, double limit);

}  // namespace constellation
