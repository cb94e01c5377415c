#include "constellation/censored_sampler.hpp"

#include <fmt/format.h>
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <map>
#include <mutex>

#include "constellation/error.hpp"
#include "constellation/mass_estimator.hpp"
#include "constellation/normal.hpp"
#include "constellation/truncated_sampler.hpp"
#include "constellation/walk_sampler.hpp"

namespace constellation {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

std::int64_t steady_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::string join(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

bool is_diagonal(const Eigen::MatrixXd& cov) {
  for (Eigen::Index i = 0; i < cov.rows(); ++i)
    for (Eigen::Index j = 0; j < cov.cols(); ++j)
      if (i != j && cov(i, j) != 0.0) return false;
  return true;
}

// auto mode's online costs (microseconds), per network shape, shared by every sampler of the
// process: the mean time of one rejection proposal and of one tree-served action.
struct AutoCosts {
  double rejection_us = 0.0, rejection_n = 0.0;
  double tree_us = 0.0, tree_n = 0.0;
};
std::mutex& auto_costs_mutex() {
  static std::mutex m;
  return m;
}
std::map<std::string, AutoCosts>& auto_costs() {
  static std::map<std::string, AutoCosts> c;
  return c;
}
std::string shape_key(const Query& q) {
  return fmt::format("{}:{}:{}:{}", q.dim(), q.cost->num_layers(), q.cost->num_hidden_neurons(),
                     q.cost->input_size());
}
constexpr std::int64_t kAutoMinDraws = 16, kAutoMaxDraws = 1'000'000, kAutoPriorDraws = 256;

// kAutoByWork (censored_sampler.hpp, docs/design.md §3.6): the first rejection stage (the tree
// never runs before it fails: 0.99¹⁹² ≈ 15 % of the actions at safe mass 1e-2), and the tree's
// share of the work (its counted work is kept within this multiple of the rejection proposals
// made so far, kAutoTreeShare or kAutoShareTrusted: censored_sampler.hpp).
constexpr std::int64_t kAutoFirstStage = 192;
// The work model's costs in nanoseconds (see auto_work_model): a rejection proposal (a box draw
// and a forward pass), and the tree's operations at d ≤ 2 (exact masses, the 2-D samplers) and
// at d ≥ 3 (tilting bounds, the tilted proposal).
constexpr double kAutoProposalNs0 = 62.0, kAutoProposalNsPerMac = 0.32;
struct AutoTreeCostNs {
  double node0, node_per_mac;  // a node: bounds (DeepPoly), mass, bookkeeping
  double lp0, lp_per_mac;      // an LP call (emptiness, bounds)
  double draw;                 // a draw's sampler, beyond its forward pass
  double restart;              // a trial whose tilted proposal was rejected
};
constexpr AutoTreeCostNs kAutoTreeExact{1700.0, 0.8, 1750.0, 1.1, 0.0, 0.0};
constexpr AutoTreeCostNs kAutoTreeTilting{400000.0, 0.0, 1750.0, 1.1, 5000.0, 5000.0};

// Multiply-adds of one forward pass of the network's action part.
double forward_macs(const Network& f) {
  double m = 0.0;
  for (int k = 0; k < f.num_layers(); ++k)
    m += static_cast<double>(f.layer(k).weights.rows() * f.layer(k).weights.cols());
  return m;
}

}  // namespace

// The work model of kAutoByWork: what the tree's counters cost in units of one rejection
// proposal of this query (a box draw and a forward pass), from the network's multiply-adds and
// the dimension only, so that the schedule is a function of the seed. The nanosecond figures
// are fits to the release build on the fresh-tree benchmark networks (62→8→8→1 and
// 68→64→64→1 at d = 2, 72→64→64→1 and 116→64→64→1 at d = 12; bench_censored --fresh-targets,
// mean time against mean counters, on 2 shared cores at load 7–9); only their ratios matter.
// The proposal's figures come from auto's own rejection stages, whose blocks are small.
AutoWorkModel auto_work_model(const Query& q) {
  const double F = forward_macs(*q.cost);
  const double d = q.dim();
  const double proposal_ns = kAutoProposalNs0 + kAutoProposalNsPerMac * F;
  const AutoTreeCostNs& c = d <= 2 ? kAutoTreeExact : kAutoTreeTilting;
  AutoWorkModel m;
  m.per_node = (c.node0 + c.node_per_mac * F) / proposal_ns;
  m.per_lp = (c.lp0 + c.lp_per_mac * F) / proposal_ns;
  m.per_draw = 1.0 + c.draw / proposal_ns;
  m.per_restart = c.restart / proposal_ns;
  m.first_trial = 3.0 * m.per_node + m.per_draw;
  // At d ≥ 3 no prior holds: a fresh tree needed ~10⁴ nodes at safe mass 1e-4 on the 12-action
  // networks (10–100 s), so the prediction never raises the tree's share there.
  m.typical_tree =
      d <= 2 ? static_cast<double>(q.cost->num_hidden_neurons()) * m.per_node + m.per_draw : kInf;
  return m;
}

double auto_tree_work(const AutoWorkModel& m, const SampleCounters& c) {
  return m.per_node * static_cast<double>(c.nodes_expanded) +
         m.per_lp * static_cast<double>(c.lp_calls) + m.per_draw * static_cast<double>(c.draws) +
         m.per_restart * static_cast<double>(c.restarts);
}

void FailedCosts::add(double cost) {
  if (!std::isfinite(cost)) return;
  ++n;
  if (kept_count == kept.size()) {
    std::nth_element(kept.begin(), kept.begin() + kTail, kept.end());
    kept_count = kTail;
  }
  kept[kept_count++] = cost;
}

double auto_predicted_safe_mass(const FailedCosts& c, double limit) {
  if (c.n < 16) return 1.0;
  const std::size_t m = std::min(c.kept_count, FailedCosts::kTail);
  const std::size_t k = static_cast<std::size_t>(std::min<std::int64_t>(
      std::max<std::int64_t>(8, c.n / 16), static_cast<std::int64_t>(m) - 1));
  std::array<double, 4 * FailedCosts::kTail> x = c.kept;
  std::partial_sort(x.begin(), x.begin() + static_cast<std::ptrdiff_t>(m),
                    x.begin() + static_cast<std::ptrdiff_t>(c.kept_count));
  const double xk = x[k];
  const double at_k = static_cast<double>(k) / static_cast<double>(c.n);
  if (!(limit < xk)) return at_k;
  double beta = 0.0;
  for (std::size_t i = 0; i < k; ++i) beta += xk - x[i];
  beta /= static_cast<double>(k);
  if (!(beta > 0.0)) return 0.0;  // the k smallest costs are equal and above C
  return at_k * std::exp(-(xk - limit) / beta);
}

double auto_tree_share(const AutoWorkModel& m, double p) {
  // 1/p̂ ≥ kAutoBuyFactor · typical_tree, written without dividing by a p̂ that may be 0.
  if (!std::isfinite(m.typical_tree)) return kAutoTreeShare;
  return p * kAutoBuyFactor * m.typical_tree <= 1.0 ? kAutoShareTrusted : kAutoTreeShare;
}

// ---------------------------------------------------------------------------------- names

std::string_view to_string(SamplingMode m) {
  switch (m) {
    case SamplingMode::kWalk:
      return "walk";
    case SamplingMode::kExact:
      return "exact";
    case SamplingMode::kRejection:
      return "rejection";
    case SamplingMode::kLinear:
      return "linear";
    case SamplingMode::kAuto:
      return "auto";
  }
  return "unknown";
}

std::vector<std::string> sampling_mode_names() {
  return {"walk", "exact", "rejection", "linear", "auto"};
}

SamplingMode sampling_mode_from_string(std::string_view name, const std::string& option) {
  for (SamplingMode m : {SamplingMode::kWalk, SamplingMode::kExact, SamplingMode::kRejection,
                         SamplingMode::kLinear, SamplingMode::kAuto})
    if (to_string(m) == name) return m;
  throw InvalidInput(fmt::format("{}: unknown sampling mode '{}' (known: {})", option, name,
                                 join(sampling_mode_names())));
}

std::string CensoredSamplerOptions::validate() const {
  if (count < 1) return fmt::format("count: must be at least 1 (got {})", count);
  if (!std::isfinite(time_limit_ms) || time_limit_ms < 0.0)
    return fmt::format("time_limit_ms: must be a finite number >= 0, 0 for none (got {})",
                       time_limit_ms);
  // The walk's fields that this struct's own fields set (make_walk): one home each.
  if (walk.mode != WalkMode::kWalk)
    return "walk.mode: set from mode (walk or exact), leave it at walk";
  if (walk.tree.seed != 0) return "walk.tree.seed: set from seed, leave it 0";
  if (walk.tree.query_id != 0) return "walk.tree.query_id: set from the query index, leave it 0";
  if (walk.time_limit_ms) return "walk.time_limit_ms: set from time_limit_ms, leave it empty";
  if (const std::string e = walk.validate(); !e.empty()) return "walk." + e;
  if (auto_rejection_draws < kAutoByWork)
    return fmt::format(
        "auto_rejection_draws: must be -2 (by counted work), -1 (online) or >= 0 (got {})",
        auto_rejection_draws);
  if (threads < 0) return fmt::format("threads: must be >= 0, 0 for the default (got {})", threads);
  if (max_proposals < 1)
    return fmt::format("max_proposals: must be at least 1 (got {})", max_proposals);
  return {};
}

// ---------------------------------------------------------------------------- box sampler

// Draws from N(μ, Σ) restricted to the root box I, exact in law (see the header).
struct CensoredSampler::BoxSampler {
  enum class Kind { kCoordinates, kPlain, kTilting };
  Kind kind = Kind::kPlain;
  const Gaussian* policy = nullptr;
  Box box;
  Eigen::VectorXd sd, lo, hi;  // standardised limits (kCoordinates)
  LinearConstraints constraints;
  std::unique_ptr<TruncatedSampler> tilting;
  double log_mass = 0.0;  // log N(I)

  std::string_view name() const {
    switch (kind) {
      case Kind::kCoordinates:
        return "truncated-coordinates";
      case Kind::kPlain:
        return "rejection-from-N";
      case Kind::kTilting:
        return "tilting";
    }
    return "unknown";
  }

  BoxSampler(const Query& q, const CensoredSamplerOptions& o, std::uint64_t query_index)
      : policy(&q.policy), box(q.box) {
    const int d = q.dim();
    sd = q.policy.std_devs();
    lo = (box.lower - q.policy.mean()).cwiseQuotient(sd);
    hi = (box.upper - q.policy.mean()).cwiseQuotient(sd);
    double outside = 0.0;  // Σ_i P(x_i ∉ [l_i, u_i])
    double log_product = 0.0;
    for (int i = 0; i < d; ++i) {
      const double lp = log_normal_interval(lo[i], hi[i]);
      log_product += lp;
      outside += -std::expm1(lp);
    }
    constraints = LinearConstraints::from_box(box.lower, box.upper);
    if (is_diagonal(q.policy.covariance())) {
      // Independent coordinates: N(I) is the product of the slab masses, exactly.
      kind = Kind::kCoordinates;
      log_mass = log_product;
      return;
    }
    kind = 1.0 - outside >= kMinPlainBoxMass ? Kind::kPlain : Kind::kTilting;
    if (kind == Kind::kTilting) tilting = make_truncated_sampler("tilting");
    const std::string& name = o.walk.tree.estimator;
    const auto est =
        make_mass_estimator(name.empty() ? default_tree_estimator(d) : name, EstimatorOptions{});
    RandomStream rng(o.seed, derive_stream(StreamPurpose::kMassEstimate, query_index,
                                           std::numeric_limits<std::uint64_t>::max()));
    log_mass = est->estimate(q.policy, constraints, rng).log_probability;
  }

  // n draws into the columns of X; `evaluated` counts the plain proposals made.
  void draw(RandomStream& rng, int n, Eigen::MatrixXd& X, std::int64_t& proposals) const {
    const int d = static_cast<int>(sd.size());
    X.resize(d, n);
    switch (kind) {
      case Kind::kCoordinates:
        for (int j = 0; j < n; ++j)
          for (int i = 0; i < d; ++i)
            X(i, j) =
                policy->mean()[i] + sd[i] * sample_truncated_standard_normal(lo[i], hi[i], rng);
        proposals += n;
        return;
      case Kind::kPlain: {
        for (int j = 0; j < n; ++j) {
          Eigen::VectorXd x;
          do {
            x = policy->from_white(rng.normal_vector(policy->rank()));
            ++proposals;
          } while (!box.contains(x));
          X.col(j) = x;
        }
        return;
      }
      case Kind::kTilting: {
        int filled = 0;
        while (filled < n) {
          TruncatedDraws t = tilting->sample(*policy, constraints, n - filled, rng);
          proposals += t.proposals;
          if (t.status == SampleStatus::kEmpty)
            throw InvalidInput(
                "query: lower/upper: the root box contains no mass under the policy");
          const int got = static_cast<int>(t.draws.cols());
          X.middleCols(filled, got) = t.draws;
          filled += got;
        }
        return;
      }
    }
  }
};

// ----------------------------------------------------------------------- CensoredSampler

CensoredSampler::CensoredSampler(const Query& query, const CensoredSamplerOptions& options,
                                 std::uint64_t query_index)
    : query_(query), options_(options), query_index_(query_index) {
  const std::int64_t t0 = steady_us();
  if (const std::string why = options_.validate(); !why.empty())
    throw InvalidInput("sampler options: " + why);
  query_.validate();
  switch (options_.mode) {
    case SamplingMode::kWalk:
    case SamplingMode::kExact:
      make_walk(options_);
      break;
    case SamplingMode::kAuto:
      // The tree is built only when the rejection stage fails (make_walk in sample_auto).
      box_ = std::make_unique<BoxSampler>(query_, options_, query_index_);
      break;
    case SamplingMode::kLinear:
      if (query_.linear_network) {
        linear_model_ = network_cost_model(*query_.linear_network, query_.state, query_.limit);
        linear_source_ = LinearModelSource::kNetwork;
      } else {
        linear_model_ = tangent_cost_model(*query_.cost, query_.policy.mean(), query_.limit);
        linear_source_ = LinearModelSource::kTangentAtMean;
      }
      box_ = std::make_unique<BoxSampler>(query_, options_, query_index_);
      break;
    case SamplingMode::kRejection:
      box_ = std::make_unique<BoxSampler>(query_, options_, query_index_);
      break;
  }
  construction_us_ = static_cast<double>(steady_us() - t0);
}

void CensoredSampler::make_walk(const CensoredSamplerOptions& o) {
  WalkOptions w = o.walk;
  w.mode = o.mode == SamplingMode::kExact ? WalkMode::kExact : WalkMode::kWalk;
  w.tree.seed = o.seed;
  w.tree.query_id = query_index_;
  if (o.time_limit_ms > 0.0) w.time_limit_ms = o.time_limit_ms;
  if (o.mode == SamplingMode::kAuto) {
    // An exact law; the root's draws are the rejection stage already.
    if (w.law != WalkLaw::kExactTrials) w.law = WalkLaw::kBoundTrials;
    w.root_draws = 0;
    w.frontier_draws = 0;
    w.interior_draws = 0;
  }
  walk_ = std::make_unique<WalkSampler>(query_, std::move(w));
}

CensoredSampler::~CensoredSampler() = default;
CensoredSampler::CensoredSampler(CensoredSampler&&) noexcept = default;
CensoredSampler& CensoredSampler::operator=(CensoredSampler&&) noexcept = default;

double CensoredSampler::rejection_log_normaliser() const {
  // log N(I ∩ S) estimated as log N(I) + log p̂, p̂ = safe / proposals (geometric MLE).
  if (safe_proposals_ == 0 || proposals_ == 0) return kNaN;
  return box_->log_mass + std::log(static_cast<double>(safe_proposals_)) -
         std::log(static_cast<double>(proposals_));
}

ActionReport CensoredSampler::sample(std::uint64_t draw_index, LinearActionDetail* detail) {
  ActionReport r;
  switch (options_.mode) {
    case SamplingMode::kWalk:
    case SamplingMode::kExact:
      r = walk_->sample(draw_index);
      break;
    case SamplingMode::kRejection:
      r = sample_rejection(draw_index, options_.max_proposals, StreamPurpose::kTruncatedDraw);
      break;
    case SamplingMode::kLinear:
      r = sample_linear(draw_index, detail);
      break;
    case SamplingMode::kAuto:
      r = sample_auto(draw_index);
      break;
  }
  totals_ += r.counters;
  if (r.outcome == SampleOutcome::kAction) {
    if (r.source == ActionSource::kFallback) ++fallbacks_;
    if (!(r.cost <= query_.limit)) ++unsafe_actions_;
  }
  return r;
}

ActionReport CensoredSampler::sample_auto(std::uint64_t draw_index) {
  const std::int64_t t0 = steady_us();
  if (options_.auto_rejection_draws == CensoredSamplerOptions::kAutoByWork) {
    ActionReport r = sample_auto_by_work(draw_index);
    r.counters.microseconds = static_cast<double>(steady_us() - t0);
    return r;
  }
  const std::string key = shape_key(query_);
  std::int64_t k = options_.auto_rejection_draws;
  if (k == CensoredSamplerOptions::kAutoOnline) {
    std::lock_guard<std::mutex> lock(auto_costs_mutex());
    const AutoCosts& c = auto_costs()[key];
    if (c.tree_n > 0 && c.rejection_n > 0) {
      const double ratio = 0.5 * (c.tree_us / c.tree_n) / (c.rejection_us / c.rejection_n);
      k = std::clamp<std::int64_t>(static_cast<std::int64_t>(std::ceil(ratio)), kAutoMinDraws,
                                   kAutoMaxDraws);
    } else {
      k = kAutoPriorDraws;
    }
  }
  ActionReport r;
  const std::int64_t before = proposals_;
  if (k > 0) r = sample_rejection(draw_index, k, StreamPurpose::kAutoRejection);
  const std::int64_t used = proposals_ - before;
  const std::int64_t t1 = steady_us();
  const bool served =
      k > 0 && r.outcome == SampleOutcome::kAction && r.source == ActionSource::kRejection;
  if (!served) {
    SampleCounters spent = k > 0 ? r.counters : SampleCounters{};
    if (!walk_) make_walk(options_);
    r = walk_->sample(draw_index);
    spent.microseconds = 0.0;
    r.counters += spent;
  }
  const std::int64_t t2 = steady_us();
  r.counters.microseconds = static_cast<double>(t2 - t0);
  r.rejection_draws = k;
  {
    std::lock_guard<std::mutex> lock(auto_costs_mutex());
    AutoCosts& c = auto_costs()[key];
    if (used > 0) {
      c.rejection_us += static_cast<double>(t1 - t0);
      c.rejection_n += static_cast<double>(used);
    }
    if (!served) {
      c.tree_us += static_cast<double>(t2 - t1);
      c.tree_n += 1.0;
    }
  }
  return r;
}

// kAutoByWork: rejection stages and tree stages in turn, the switch only between complete
// trials. Exact in law (docs/design.md §3.6): every rejection proposal and every tree descent
// (bound-trials or exact-trials) is one accept/reject trial whose accepted draw, given the
// trials before it and given that it is accepted, has law π; which kind of trial comes next is
// a function of the counted work of the failed trials before it (so of their outcomes and the
// seed, never of the trial about to run); summing over the index of the first accepted trial,
// the action has law π. A trial is never abandoned half-way: one cut off when its own work ran
// over a budget would be kept only when it was cheap, biasing the law toward cheap regions.
// Counted work (auto_work_model), not time, so the schedule is reproducible from the seed.
ActionReport CensoredSampler::sample_auto_by_work(std::uint64_t draw_index) {
  const AutoWorkModel m = auto_work_model(query_);
  // One stream across the rejection stages: its proposals are those of a fixed k.
  RandomStream rng(options_.seed,
                   derive_stream(StreamPurpose::kAutoRejection, query_index_, draw_index));
  SampleCounters spent;       // the rejection stages' work
  std::int64_t rejected = 0;  // rejection proposals of this action so far
  FailedCosts failed;         // their costs: the safe-mass prediction
  std::int64_t stage = kAutoFirstStage;
  double build = 0.0;  // counted work of building the tree, when this action built it
  double seen = -1.0, last_trial = m.first_trial;
  while (true) {
    const std::int64_t n = std::min(stage, options_.max_proposals - rejected);
    if (n > 0) {
      const std::int64_t before = proposals_;
      // Past the first stage the safe mass is small: full blocks from the start.
      ActionReport r = sample_rejection_with(rng, n, &failed, rejected == 0 ? 1 : 256);
      rejected += proposals_ - before;
      if (r.outcome == SampleOutcome::kAction && r.source == ActionSource::kRejection) {
        r.counters += spent;
        r.rejection_draws = rejected;
        return r;
      }
      spent += r.counters;
    }
    // The tree's share (ski rental with a prediction from the failed proposals' costs): its
    // counted work may reach share × the rejection proposals made so far (unbounded once
    // rejection has used max_proposals). A trial starts only if the work counted so far plus
    // the last trial's (the first trial's: a prior) fits in it.
    const double share = options_.auto_predict
                             ? auto_tree_share(m, auto_predicted_safe_mass(failed, query_.limit))
                             : kAutoTreeShare;
    const double allowance =
        rejected >= options_.max_proposals ? kInf : share * static_cast<double>(rejected);
    // Stages grow by a quarter of the proposals so far: geometric, and fine enough that the
    // tree's turn never lags its share by more than a quarter.
    stage = std::max(kAutoFirstStage, rejected / 4);
    if (!walk_) {
      if (m.first_trial > allowance) continue;
      make_walk(options_);
      build = auto_tree_work(m, walk_->constellation().summary().totals);
      last_trial = std::max(0.0, m.first_trial - build);
    }
    std::optional<ActionReport> t = walk_->sample_until(draw_index, [&](const SampleCounters& c) {
      const double w = build + auto_tree_work(m, c);
      if (seen >= 0.0 && w > seen) last_trial = w - seen;
      seen = w;
      return w + last_trial > allowance;
    });
    if (t) {
      spent.microseconds = 0.0;
      t->counters += spent;
      t->rejection_draws = rejected;
      return std::move(*t);
    }
  }
}

ActionReport CensoredSampler::sample_rejection(std::uint64_t draw_index, std::int64_t max_proposals,
                                               StreamPurpose purpose) {
  RandomStream rng(options_.seed, derive_stream(purpose, query_index_, draw_index));
  return sample_rejection_with(rng, max_proposals);
}

ActionReport CensoredSampler::sample_rejection_with(RandomStream& rng, std::int64_t max_proposals,
                                                    FailedCosts* failed, int first_block) {
  const std::int64_t t0 = steady_us();
  const std::int64_t deadline =
      options_.time_limit_ms > 0.0 && options_.mode == SamplingMode::kRejection
          ? t0 + static_cast<std::int64_t>(std::ceil(options_.time_limit_ms * 1000.0))
          : 0;
  const Network& f = *query_.cost;
  const double C = query_.limit;
  ActionReport r;
  r.source = ActionSource::kRejection;
  Eigen::MatrixXd X;
  std::int64_t used = 0;           // proposals of this action in sequential order
  std::int64_t box_proposals = 0;  // draws from N made by the box sampler (work)
  Eigen::VectorXd best_unsafe;
  double best_unsafe_cost = kInf;
  // Blocks grow geometrically: one forward pass when the safe mass is large, batched matrix
  // products when it is small. The accepted draw is the first safe one in sequence order.
  int block = std::clamp(first_block, 1, 256);
  while (true) {
    if (used >= max_proposals) {
      r.outcome = SampleOutcome::kBudget;
      r.source = ActionSource::kNone;
      break;
    }
    if (deadline != 0 && steady_us() >= deadline && best_unsafe.size() > 0) {
      r.outcome = SampleOutcome::kAction;
      r.source = ActionSource::kFallback;
      r.action = best_unsafe;
      r.cost = best_unsafe_cost;
      break;
    }
    const int n = static_cast<int>(std::min<std::int64_t>(block, max_proposals - used));
    box_->draw(rng, n, X, box_proposals);
    r.counters.draws += n;
    const Eigen::MatrixXd costs = f.forward_batch(X);
    int accepted = -1;
    for (int j = 0; j < n; ++j) {
      ++used;
      const double c = costs(0, j);
      if (c <= C) {
        // Re-evaluate with forward() so that the reported cost is the network's f(x).
        const double c1 = f.forward(X.col(j))[0];
        if (c1 <= C) {
          accepted = j;
          r.cost = c1;
          break;
        }
      }
      if (failed != nullptr) failed->add(c);
      if (c < best_unsafe_cost) {
        best_unsafe_cost = c;
        best_unsafe = X.col(j);
      }
    }
    if (accepted >= 0) {
      r.outcome = SampleOutcome::kAction;
      r.action = X.col(accepted);
      ++safe_proposals_;
      break;
    }
    block = std::min(2 * block, 256);
  }
  proposals_ += used;
  if (r.outcome == SampleOutcome::kAction && r.source == ActionSource::kRejection) {
    r.log_density = query_.policy.log_density(r.action) - rejection_log_normaliser();
  } else if (r.source == ActionSource::kFallback) {
    r.cost = f.forward(r.action)[0];
    r.log_density = kNaN;
  }
  r.counters.microseconds = static_cast<double>(steady_us() - t0);
  return r;
}

ActionReport CensoredSampler::sample_linear(std::uint64_t draw_index, LinearActionDetail* detail) {
  const std::int64_t t0 = steady_us();
  RandomStream rng(options_.seed,
                   derive_stream(StreamPurpose::kTruncatedDraw, query_index_, draw_index));
  Eigen::MatrixXd X;
  std::int64_t box_proposals = 0;
  box_->draw(rng, 1, X, box_proposals);
  const Eigen::VectorXd a = X.col(0);
  ++proposals_;
  const LinearCostModel& m = *linear_model_;
  // Dalal et al. 2018: a* = argmin ‖x − a‖² s.t. c + G x ≤ C (closed form, Proposition 1, or QP).
  const Projection p = project(m, a, options_.projection);
  ActionReport r;
  r.outcome = SampleOutcome::kAction;
  r.source = ActionSource::kLinear;
  r.action = p.action;
  r.cost = query_.cost->forward(p.action)[0];
  r.log_density = query_.policy.log_density(a) - box_->log_mass;
  r.counters.draws = 1;
  if (detail) {
    detail->proposed = a;
    detail->proposed_cost = query_.cost->forward(a)[0];
    detail->proposed_model_cost = m.predict(a).maxCoeff();
    detail->model_cost = m.predict(p.action).maxCoeff();
    detail->multipliers = p.multipliers;
    detail->projected = p.projected();
    detail->status = p.status;
  }
  r.counters.microseconds = static_cast<double>(steady_us() - t0);
  return r;
}

QueryStats CensoredSampler::stats() const {
  QueryStats s;
  s.mode = options_.mode;
  s.query_index = query_index_;
  s.fallbacks = fallbacks_;
  s.unsafe_actions = unsafe_actions_;
  s.totals = totals_;
  s.microseconds = construction_us_ + totals_.microseconds;
  if (walk_) s.tree = walk_->constellation().summary();
  if (box_) {
    s.proposals = proposals_;
    s.safe_proposals = safe_proposals_;
    s.log_box_mass = box_->log_mass;
    s.box_sampler = std::string(box_->name());
  }
  s.linear_source = linear_source_;
  s.linear_model = linear_model_;
  return s;
}

QueryResult sample_query(const Query& query, const CensoredSamplerOptions& options,
                         std::uint64_t query_index) {
  const std::int64_t t0 = steady_us();
  CensoredSampler sampler(query, options, query_index);
  QueryResult result;
  result.actions.reserve(static_cast<std::size_t>(options.count));
  for (int i = 0; i < options.count; ++i) {
    LinearActionDetail detail;
    result.actions.push_back(sampler.sample(
        static_cast<std::uint64_t>(i), options.mode == SamplingMode::kLinear ? &detail : nullptr));
    if (options.mode == SamplingMode::kLinear) result.linear.push_back(std::move(detail));
    if (result.actions.back().outcome != SampleOutcome::kAction) break;
  }
  result.stats = sampler.stats();
  for (const ActionReport& r : result.actions)
    if (r.outcome != SampleOutcome::kAction) result.stats.outcome = r.outcome;
  if (options.mode == SamplingMode::kRejection || options.mode == SamplingMode::kAuto) {
    // The same normaliser estimate (over all of the query's proposals) for every action.
    const double log_z = result.stats.safe_proposals > 0
                             ? result.stats.log_box_mass +
                                   std::log(static_cast<double>(result.stats.safe_proposals)) -
                                   std::log(static_cast<double>(result.stats.proposals))
                             : kNaN;
    for (ActionReport& r : result.actions)
      if (r.outcome == SampleOutcome::kAction && r.source == ActionSource::kRejection)
        r.log_density = query.policy.log_density(r.action) - log_z;
  }
  result.stats.microseconds = static_cast<double>(steady_us() - t0);
  return result;
}

QueryResult sample_query_fresh(const Query& query, const CensoredSamplerOptions& options,
                               std::uint64_t first_index) {
  const std::int64_t t0 = steady_us();
  QueryResult result;
  CensoredSamplerOptions one = options;
  one.count = 1;
  for (int i = 0; i < options.count; ++i) {
    QueryResult r = sample_query(query, one, first_index + static_cast<std::uint64_t>(i));
    // Each action's time includes its sampler's construction (the tree's root).
    r.actions[0].counters.microseconds = r.stats.microseconds;
    if (i == 0) {
      result.stats = r.stats;
    } else {
      QueryStats& s = result.stats;
      s.totals += r.stats.totals;
      s.fallbacks += r.stats.fallbacks;
      s.unsafe_actions += r.stats.unsafe_actions;
      s.proposals += r.stats.proposals;
      s.safe_proposals += r.stats.safe_proposals;
      if (r.stats.tree) s.tree = r.stats.tree;
      if (r.stats.outcome != SampleOutcome::kAction) s.outcome = r.stats.outcome;
    }
    const bool stop = r.actions.back().outcome != SampleOutcome::kAction;
    result.actions.push_back(std::move(r.actions[0]));
    if (!r.linear.empty()) result.linear.push_back(std::move(r.linear[0]));
    if (stop) break;
  }
  result.stats.query_index = first_index;
  result.stats.microseconds = static_cast<double>(steady_us() - t0);
  return result;
}

std::vector<QueryResult> censor(std::span<const Query> queries,
                                const CensoredSamplerOptions& options) {
  return sample_batch(queries, options);
}

std::vector<QueryResult> sample_batch(std::span<const Query> queries,
                                      const CensoredSamplerOptions& options) {
  if (const std::string why = options.validate(); !why.empty())
    throw InvalidInput("sampler options: " + why);
  const auto n = static_cast<std::int64_t>(queries.size());
  std::vector<QueryResult> results(queries.size());
  std::vector<std::exception_ptr> errors(queries.size());
  const int threads = options.threads > 0 ? options.threads : omp_get_max_threads();
  // One query per iteration, each on one thread: its streams are keyed by its index, so the
  // schedule and the thread count do not change any result.
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
  for (std::int64_t q = 0; q < n; ++q) {
    try {
      results[static_cast<std::size_t>(q)] = sample_query(queries[static_cast<std::size_t>(q)],
                                                          options, static_cast<std::uint64_t>(q));
    } catch (...) {
      errors[static_cast<std::size_t>(q)] = std::current_exception();
    }
  }
  for (std::size_t q = 0; q < errors.size(); ++q) {
    if (!errors[q]) continue;
    try {
      std::rethrow_exception(errors[q]);
    } catch (const InvalidInput& e) {
      throw InvalidInput(fmt::format("query {}: {}", q, e.what()));
    }
  }
  return results;
}

}  // namespace constellation

namespace constellation {

json counters_json(const SampleCounters& c) {
  return {{"nodes_expanded", c.nodes_expanded},
          {"bound_calls", c.bound_calls},
          {"mass_calls", c.mass_calls},
          {"lp_calls", c.lp_calls},
          {"draws", c.draws},
          {"restarts", c.restarts},
          {"microseconds", json_number(c.microseconds)}};
}

json action_report_json(const ActionReport& r, double limit) {
  json j = {{"outcome", std::string(to_string(r.outcome))},
            {"action", json_vector(r.action)},
            {"cost", json_number(r.cost)},
            {"safe", r.outcome == SampleOutcome::kAction && r.cost <= limit},
            {"source", std::string(to_string(r.source))},
            {"log_density", json_number(r.log_density)},
            {"path", r.path},
            {"path_probability", json_number(std::exp(r.log_path_probability))},
            {"log_path_probability", json_number(r.log_path_probability)}};
  if (r.rejection_draws >= 0) j["rejection_draws"] = r.rejection_draws;
  j.update(counters_json(r.counters));
  return j;
}

json safe_mass_json(const SafeMassInterval& s) {
  return {{"lower", json_number(s.lower)},
          {"upper", json_number(s.upper)},
          {"log_lower", json_number(s.log_lower)},
          {"log_upper", json_number(s.log_upper)},
          {"estimator_error", json_number(s.estimator_error)},
          {"reliability", s.unreliable_estimates == 0 ? "ok" : "unreliable"},
          {"reliability_reason", std::string(s.first_unreliable_reason)},
          {"unreliable_estimates", s.unreliable_estimates}};
}

json constellation_summary_json(const ConstellationSummary& s) {
  return {{"nodes", s.nodes},
          {"frontier", s.frontier},
          {"unexpanded", s.unexpanded},
          {"safe", s.safe},
          {"dead", s.dead},
          {"leaves", s.leaves},
          {"leaf_splits", s.leaf_splits},
          {"max_depth", s.max_depth},
          {"expansions", s.expansions},
          {"frozen", s.frozen},
          {"root_dead", s.root_dead},
          {"resolved", s.resolved},
          {"log_root_mass", json_number(s.log_root_mass)},
          {"memory_bytes", s.memory_bytes},
          {"work", counters_json(s.totals)}};
}

json linear_detail_json(const LinearActionDetail& d) {
  return {{"proposed_action", json_vector(d.proposed)},
          {"proposed_cost", json_number(d.proposed_cost)},
          {"proposed_model_cost", json_number(d.proposed_model_cost)},
          {"model_cost", json_number(d.model_cost)},
          {"lambda", json_vector(d.multipliers)},
          {"projected", d.projected},
          {"projection_status", std::string(to_string(d.status))}};
}

json query_result_json(const QueryResult& r, double limit) {
  json samples = json::array();
  for (std::size_t i = 0; i < r.actions.size(); ++i) {
    json a = action_report_json(r.actions[i], limit);
    if (i < r.linear.size()) a.update(linear_detail_json(r.linear[i]));
    samples.push_back(std::move(a));
  }
  const QueryStats& s = r.stats;
  json stats = {{"mode", std::string(to_string(s.mode))},
                {"query_index", s.query_index},
                {"outcome", std::string(to_string(s.outcome))},
                {"actions", r.actions.size()},
                {"fallbacks", s.fallbacks},
                {"unsafe_actions", s.unsafe_actions},
                {"limit", json_number(limit)},
                {"microseconds", json_number(s.microseconds)},
                {"totals", counters_json(s.totals)}};
  if (s.tree) {
    stats["safe_mass"] = safe_mass_json(s.tree->interval);
    stats["tree"] = constellation_summary_json(*s.tree);
  }
  if (s.mode == SamplingMode::kRejection || s.mode == SamplingMode::kLinear ||
      s.mode == SamplingMode::kAuto) {
    stats["proposals"] = s.proposals;
    stats["log_box_mass"] = json_number(s.log_box_mass);
    stats["box_sampler"] = s.box_sampler;
  }
  if (s.mode == SamplingMode::kRejection || s.mode == SamplingMode::kAuto) {
    stats["safe_proposals"] = s.safe_proposals;
    // p̂ = safe / proposals estimates P(safe | I); its binomial standard error alongside.
    const double n = static_cast<double>(s.proposals);
    const double p = n > 0 ? static_cast<double>(s.safe_proposals) / n : kNaN;
    stats["safe_fraction"] = json_number(p);
    stats["safe_fraction_standard_error"] =
        json_number(n > 0 ? std::sqrt(p * (1.0 - p) / n) : kNaN);
  }
  if (s.linear_source) stats["linear_model"] = std::string(to_string(*s.linear_source));
  if (s.linear_model) {
    stats["model"] = {{"c", json_vector(s.linear_model->c)},
                      {"g", json_matrix(s.linear_model->G)},
                      {"limit", json_vector(s.linear_model->limit)}};
  }
  return {{"samples", std::move(samples)}, {"stats", std::move(stats)}};
}

}  // namespace constellation
