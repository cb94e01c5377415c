#include "constellation/studies/complexity_study.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <numeric>
#include <optional>
#include <string>
#include <vector>

#include "constellation/bounds.hpp"
#include "constellation/censored_sampler.hpp"
#include "constellation/constellation.hpp"
#include "constellation/error.hpp"
#include "constellation/mass_estimator.hpp"
#include "constellation/network.hpp"
#include "constellation/query.hpp"
#include "constellation/rng.hpp"
#include "constellation/safe_mass_limit.hpp"
#include "constellation/split_strategy.hpp"
#include "constellation/studies/arrangement.hpp"
#include "constellation/studies/unit_costs.hpp"
#include "constellation/walk_sampler.hpp"

namespace constellation::studies {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::uint64_t kStudyTag = 0x636f6d706c6578ULL;  // "complex": network seeds

using Clock = std::chrono::steady_clock;
double since_us(Clock::time_point t0) {
  return std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
}

std::string variant_name(int opportunistic) {
  return opportunistic < 0 ? "opportunistic" : fmt::format("opportunistic={}", opportunistic);
}

class Progress {
 public:
  explicit Progress(const std::function<void(const std::string&)>& sink)
      : sink_(sink), t0_(Clock::now()) {}
  template <class... Args>
  void line(fmt::format_string<Args...> f, Args&&... args) {
    if (!sink_) return;
    sink_(fmt::format("[study-complexity {:7.1f} s] ", since_us(t0_) * 1e-6) +
          fmt::format(f, std::forward<Args>(args)...));
  }

 private:
  const std::function<void(const std::string&)>& sink_;
  Clock::time_point t0_;
};

// --- networks and queries --------------------------------------------------------------------

struct Architecture {
  int d = 0;
  int depth = 0;
  int width = 0;
  int n = 0;  // realised hidden neurons: depth · width
  std::vector<int> sizes;
};

Architecture architecture(int d, int depth, int n_target) {
  Architecture a;
  a.d = d;
  a.depth = depth;
  a.width = std::max(1, static_cast<int>(std::lround(static_cast<double>(n_target) / depth)));
  a.n = a.width * depth;
  a.sizes.push_back(d);
  for (int l = 0; l < depth; ++l) a.sizes.push_back(a.width);
  a.sizes.push_back(1);
  return a;
}

std::uint64_t network_seed(const ComplexityStudyOptions& o, const Architecture& a, int index) {
  return derive_stream(
      StreamPurpose::kCaseGeneration, o.seed ^ kStudyTag,
      (static_cast<std::uint64_t>(a.d) << 40) ^ (static_cast<std::uint64_t>(a.depth) << 32) ^
          (static_cast<std::uint64_t>(a.n) << 8) ^ static_cast<std::uint64_t>(index));
}

Gaussian study_policy(int d) {
  return Gaussian::from_std(Eigen::VectorXd::Zero(d), Eigen::VectorXd::Ones(d));
}

Box study_box(int d) {
  return Box::validated(Eigen::VectorXd::Constant(d, -kDefaultBoxStdDevs),
                        Eigen::VectorXd::Constant(d, kDefaultBoxStdDevs));
}

ConstellationOptions tree_options(const ComplexityStudyOptions& o) {
  ConstellationOptions copt;
  copt.split = o.split;
  copt.bounder = o.bounder;
  copt.estimator = o.estimator;
  copt.seed = o.seed;
  return copt;
}

// Sorted costs f(x) of `draws` points from N(0, I_d) restricted to the box ±3.5 (independent
// coordinates, each by rejection from N(0, 1): exact in law).
std::vector<double> sorted_costs(const Network& net, int d, std::int64_t draws,
                                 std::uint64_t seed) {
  RandomStream rng(seed, derive_stream(StreamPurpose::kCaseGeneration, kStudyTag, 1));
  std::vector<double> costs;
  costs.reserve(static_cast<std::size_t>(draws));
  constexpr int kBlock = 4096;
  Eigen::MatrixXd X(d, kBlock);
  for (std::int64_t done = 0; done < draws; done += kBlock) {
    const int cols = static_cast<int>(std::min<std::int64_t>(kBlock, draws - done));
    for (int j = 0; j < cols; ++j)
      for (int i = 0; i < d; ++i) {
        double z = rng.normal();
        while (std::abs(z) > kDefaultBoxStdDevs) z = rng.normal();
        X(i, j) = z;
      }
    const Eigen::MatrixXd Y = net.forward_batch(X.leftCols(cols));
    for (int j = 0; j < cols; ++j) costs.push_back(Y(0, j));
  }
  std::sort(costs.begin(), costs.end());
  return costs;
}

// The limit C whose Monte Carlo safe mass P(f ≤ C) first reaches p: the ⌈p·M⌉-th smallest cost.
double study_limit(const std::vector<double>& sorted, double p) {
  return limit_for_safe_mass(sorted, p, QuantileRule::kCeilRank);
}

json counters_per_action(const SampleCounters& c, double k) {
  return {{"nodes_expanded", c.nodes_expanded / k},
          {"bound_calls", c.bound_calls / k},
          {"mass_calls", c.mass_calls / k},
          {"lp_calls", c.lp_calls / k},
          {"draws", c.draws / k},
          {"restarts", c.restarts / k},
          {"microseconds", c.microseconds / k}};
}

double median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

json tree_json(const ConstellationSummary& s) {
  return {{"nodes", s.nodes},
          {"leaves", s.leaves},
          {"leaf_splits", s.leaf_splits},
          {"max_depth", s.max_depth},
          {"memory_bytes", s.memory_bytes}};
}

// --- series stopping ---------------------------------------------------------------------------

// A series of records that grows n: (d, L, p, variant); the exact part uses variant 0.
struct SeriesKey {
  int d, depth;
  double p;
  int opportunistic;
  bool operator==(const SeriesKey&) const = default;
};

struct SeriesStops {
  std::vector<SeriesKey> walk, exact;
  static bool contains(const std::vector<SeriesKey>& v, const SeriesKey& k) {
    return std::find(v.begin(), v.end(), k) != v.end();
  }
  bool walk_stopped(const SeriesKey& k) const { return contains(walk, k); }
  bool exact_stopped(const SeriesKey& k) const { return contains(exact, k); }
  // Anything left to run for an architecture of (d, L)?
  bool anything_left(const ComplexityStudyOptions& o, int d, int depth) const {
    for (double p : o.safe_masses) {
      for (int k : o.opportunistic)
        if (o.run_walk && !walk_stopped({d, depth, p, k})) return true;
      if (o.run_exact && !exact_stopped({d, depth, p, 0})) return true;
    }
    return false;
  }
};

// --- one network: the records of each part ----------------------------------------------------

// What every walk or exact record of one (network, p) shares.
struct Instance {
  const ComplexityStudyOptions& o;
  const Architecture& a;
  int net_index = 0;
  double p = 0.0;
  Query query;
  json base;  // the common fields of its records
};

json base_record(const ComplexityStudyOptions& o, const Architecture& a, int net_index,
                 std::uint64_t nseed, double p, double limit, double mc_p, const UnitCosts& u) {
  return {{"d", a.d},
          {"depth", a.depth},
          {"width", a.width},
          {"n", a.n},
          {"network", net_index},
          {"network_seed", nseed},
          {"target_safe_mass", p},
          {"limit", limit},
          {"mc_safe_mass", mc_p},
          {"mc_draws", o.quantile_draws},
          {"log10_bound_deeppoly_calls", log10_pow2(a.n)},
          {"log10_bound_select_child_calls", log10_pow2(a.n - 1)},
          {"log10_bound_us",
           u.split_found ? json(log10_bound_time(a.n, u.deeppoly_us, u.select_child_us)) : json()}};
}

// Unit costs of the bound, on a tree whose limit does not matter for them.
UnitCosts unit_cost_record(const ComplexityStudyOptions& o, const Architecture& a,
                           const std::shared_ptr<const Network>& net, int net_index,
                           std::uint64_t nseed, double limit, double quantile_us,
                           ComplexityStudyResult& out) {
  const Query q = make_query(net, Eigen::VectorXd(), study_policy(a.d), std::nullopt, limit);
  const Constellation tree(q, tree_options(o));
  const UnitCosts u = measure_unit_costs(
      tree, {.min_reps = o.unit_cost_min_reps, .min_us = o.unit_cost_min_us, .seed = o.seed});
  out.unit_costs.push_back({{"d", a.d},
                            {"depth", a.depth},
                            {"width", a.width},
                            {"n", a.n},
                            {"network", net_index},
                            {"network_seed", nseed},
                            {"estimator", std::string(tree.estimator().name())},
                            {"bounder", std::string(tree.bounder().name())},
                            {"deeppoly_us", u.deeppoly_us},
                            {"select_child_us", u.split_found ? json(u.select_child_us) : json()},
                            {"select_child_rows", u.split_rows},
                            {"quantile_us", quantile_us}});
  return u;
}

// The actions of one walk variant on one tree: the first, then the amortised ones. A series
// past its stop criterion keeps the first action only.
struct WalkRun {
  std::vector<ActionReport> reports;
  std::vector<double> wall;  // µs per action (the first includes the construction)
  double construct_us = 0.0;
  bool time_limited = false, stopped_early = false;
  std::string outcome = "action";
  QueryStats stats;
};

WalkRun draw_walk_actions(const ComplexityStudyOptions& o, const Query& q, int k) {
  CensoredSamplerOptions so;
  so.mode = SamplingMode::kWalk;
  so.seed = o.seed;
  so.time_limit_ms = o.time_limit_ms;
  so.walk.tree.split = o.split;
  so.walk.tree.bounder = o.bounder;
  so.walk.tree.estimator = o.estimator;
  so.walk.tree.node_budget = o.node_budget;
  so.walk.law = walk_law_from_string(o.law, "--law");
  if (const std::string why = set_opportunistic_draws(so.walk, k); !why.empty())
    throw InvalidInput(why);
  WalkRun w;
  const auto t0 = Clock::now();
  CensoredSampler sampler(q, so, 0);
  w.construct_us = since_us(t0);
  for (int i = 0; i < o.actions; ++i) {
    const auto ta = Clock::now();
    ActionReport r = sampler.sample(static_cast<std::uint64_t>(i));
    w.wall.push_back(since_us(ta) + (i == 0 ? w.construct_us : 0.0));
    if (r.source == ActionSource::kFallback) w.time_limited = true;
    const bool action = r.outcome == SampleOutcome::kAction;
    if (!action) w.outcome = std::string(to_string(r.outcome));
    w.reports.push_back(std::move(r));
    if (!action) {
      w.stopped_early = true;
      break;
    }
    if (i == 0 && (w.time_limited || w.wall[0] > o.series_stop_ms * 1e3)) break;
  }
  w.stats = sampler.stats();
  return w;
}

json walk_record(const Instance& in, int k, const WalkRun& w) {
  const ActionReport& first = w.reports.front();
  SampleCounters later;
  std::vector<double> later_wall;
  for (std::size_t i = 1; i < w.reports.size(); ++i) {
    later += w.reports[i].counters;
    later_wall.push_back(w.wall[i]);
  }
  int fallbacks = 0;
  for (const ActionReport& r : w.reports) fallbacks += r.source == ActionSource::kFallback ? 1 : 0;
  json rec = in.base;
  rec["variant"] = variant_name(k);
  rec["opportunistic"] = k;
  rec["law"] = in.o.law;
  rec["construct_us"] = w.construct_us;
  rec["first"] = {{"outcome", std::string(to_string(first.outcome))},
                  {"source", std::string(to_string(first.source))},
                  {"path_length", first.path.size()},
                  {"wall_us", w.wall[0]},
                  {"counters", counters_json(first.counters)}};
  const double nl = static_cast<double>(later_wall.size());
  rec["amortised"] = {
      {"actions", later_wall.size()},
      {"mean_wall_us",
       nl > 0 ? json(std::accumulate(later_wall.begin(), later_wall.end(), 0.0) / nl) : json()},
      {"median_wall_us", nl > 0 ? json(median(later_wall)) : json()},
      {"counters", nl > 0 ? counters_per_action(later, nl) : json()}};
  rec["actions"] = w.reports.size();
  rec["fallbacks"] = fallbacks;
  rec["outcome"] = w.outcome;
  rec["time_limited"] = w.time_limited;
  if (w.stats.tree) {
    rec["tree"] = tree_json(*w.stats.tree);
    rec["safe_mass_interval"] = safe_mass_json(w.stats.tree->interval);
  }
  return rec;
}

// One walk variant k on one (network, p): its record, and the end of its series when the time
// limit was reached, the first action was too slow or no action came (after the last network).
void walk_series_step(const Instance& in, int k, SeriesStops& stops, ComplexityStudyResult& out,
                      Progress& progress) {
  const ComplexityStudyOptions& o = in.o;
  const Architecture& a = in.a;
  const SeriesKey key{a.d, a.depth, in.p, k};
  if (stops.walk_stopped(key)) return;
  const WalkRun w = draw_walk_actions(o, in.query, k);
  const ActionReport& first = w.reports.front();
  progress.line(
      "walk  d={:2} L={} n={:3} p={:<6g} {:<16} first {:9.1f} us ({} DeepPoly, {} "
      "mass, {} nodes, {}){}",
      a.d, a.depth, a.n, in.p, variant_name(k), w.wall[0], first.counters.bound_calls,
      first.counters.mass_calls, first.counters.nodes_expanded, to_string(first.source),
      w.time_limited ? " TIME LIMIT" : "");
  out.walk.push_back(walk_record(in, k, w));
  const bool slow = w.wall[0] > o.series_stop_ms * 1e3;
  if ((w.time_limited || slow || w.stopped_early) && in.net_index + 1 == o.networks) {
    stops.walk.push_back(key);
    out.stops.push_back(
        {{"part", "walk"},
         {"d", a.d},
         {"depth", a.depth},
         {"target_safe_mass", in.p},
         {"variant", variant_name(k)},
         {"opportunistic", k},
         {"n", a.n},
         {"reason", w.time_limited ? "time limit reached (fallback)"
                    : slow         ? fmt::format("first action over {} ms", o.series_stop_ms)
                                   : "outcome " + w.outcome}});
  }
}

// The exact (resolved) tree of one (network, p), with a node budget and a deadline; a tree
// that does not resolve ends its series.
void exact_series_step(const Instance& in, SeriesStops& stops, ComplexityStudyResult& out,
                       Progress& progress) {
  const ComplexityStudyOptions& o = in.o;
  const Architecture& a = in.a;
  const SeriesKey key{a.d, a.depth, in.p, 0};
  if (stops.exact_stopped(key)) return;
  ConstellationOptions copt = tree_options(o);
  copt.node_budget = o.exact_budget;
  const auto t0 = Clock::now();
  Constellation tree(in.query, copt);
  SampleCounters c;
  const auto deadline =
      Constellation::now_us() + static_cast<std::int64_t>(o.exact_time_limit_ms * 1e3);
  const RefineResult r = tree.resolve(&c, deadline);
  const double us = since_us(t0);
  const ConstellationSummary s = tree.summary();
  json rec = in.base;
  rec["status"] = std::string(to_string(r.status));
  rec["resolved"] = s.resolved;
  rec["wall_us"] = us;
  rec["expansions"] = r.expansions;
  rec["counters"] = counters_json(c);
  rec["tree"] = tree_json(s);
  rec["safe_mass_interval"] = safe_mass_json(s.interval);
  progress.line("exact d={:2} L={} n={:3} p={:<6g} {:<10} {:9.1f} ms, {} nodes, {} leaves", a.d,
                a.depth, a.n, in.p, to_string(r.status), us * 1e-3, s.nodes, s.leaves);
  out.exact.push_back(std::move(rec));
  if (!s.resolved) {
    stops.exact.push_back(key);
    out.stops.push_back(
        {{"part", "exact"},
         {"d", a.d},
         {"depth", a.depth},
         {"target_safe_mass", in.p},
         {"n", a.n},
         {"reason", fmt::format("{} (budget {} nodes, deadline {} ms)", to_string(r.status),
                                o.exact_budget, o.exact_time_limit_ms)}});
  }
}

// One network of an architecture: the limits from its Monte Carlo costs, its unit costs, then
// per safe mass every walk variant and the exact tree (the exact part on the first network only).
void run_network(const ComplexityStudyOptions& o, const Architecture& a, int net_index,
                 SeriesStops& stops, ComplexityStudyResult& out, Progress& progress) {
  const std::uint64_t nseed = network_seed(o, a, net_index);
  const auto net = std::make_shared<const Network>(random_network(a.sizes, nseed));
  const Gaussian g = study_policy(a.d);
  const auto tq = Clock::now();
  const std::vector<double> costs = sorted_costs(*net, a.d, o.quantile_draws, nseed);
  const double quantile_us = since_us(tq);
  const UnitCosts u =
      unit_cost_record(o, a, net, net_index, nseed, study_limit(costs, 0.5), quantile_us, out);
  for (double p : o.safe_masses) {
    const double limit = study_limit(costs, p);
    const double mc_p = empirical_safe_mass(costs, limit);
    const Instance in{o,
                      a,
                      net_index,
                      p,
                      make_query(net, Eigen::VectorXd(), g, std::nullopt, limit),
                      base_record(o, a, net_index, nseed, p, limit, mc_p, u)};
    if (o.run_walk)
      for (int k : o.opportunistic) walk_series_step(in, k, stops, out, progress);
    if (o.run_exact && net_index == 0) exact_series_step(in, stops, out, progress);
  }
}

void run_walk_and_exact(const ComplexityStudyOptions& o, ComplexityStudyResult& out,
                        Progress& progress) {
  SeriesStops stops;
  std::vector<int> neurons = o.neurons;
  std::sort(neurons.begin(), neurons.end());
  const int total = static_cast<int>(o.dims.size() * o.depths.size() * neurons.size());
  int config = 0;
  for (int d : o.dims)
    for (int depth : o.depths) {
      int last_n = -1;
      for (int n_target : neurons) {
        ++config;
        const Architecture a = architecture(d, depth, n_target);
        if (a.n == last_n) continue;  // rounding made two targets one network
        last_n = a.n;
        if (!stops.anything_left(o, d, depth)) continue;
        for (int net_index = 0; net_index < o.networks; ++net_index)
          run_network(o, a, net_index, stops, out, progress);
        progress.line("architecture {}/{} done (d={}, L={}, n={})", config, total, d, depth, a.n);
      }
    }
}

// --- enumeration -------------------------------------------------------------------------------

// Depth-first expansion of every node, as Constellation::enumerate_leaves() does, with a
// deadline besides the node budget: "complete", "deadline" or "budget".
std::string expand_everything(Constellation& tree, std::int64_t deadline) {
  std::vector<NodeId> stack = {Constellation::root()};
  while (!stack.empty()) {
    if (Constellation::now_us() > deadline) return "deadline";
    const NodeId u = stack.back();
    stack.pop_back();
    if (tree.node(u).num_children() == 0 && !tree.node(u).leaf && !tree.node(u).dead()) {
      const ExpandResult r = tree.expand(u);
      if (r.status == ExpandStatus::kBudget) return "budget";
    }
    const Node& nd = tree.node(u);
    for (int k = 1; k >= 0; --k)
      if (nd.children[static_cast<std::size_t>(k)] != kNoNode)
        stack.push_back(nd.children[static_cast<std::size_t>(k)]);
  }
  return "complete";
}

ConstellationOptions enumeration_options(const ComplexityStudyOptions& o, int d) {
  ConstellationOptions copt;
  copt.split = o.split;
  copt.bounder = o.bounder;
  copt.seed = o.seed;
  copt.node_budget = o.enumerate_budget;
  if (o.enumerate_estimator != "auto") {
    copt.estimator = o.enumerate_estimator;
  } else if (d > 2) {
    copt.estimator = "mc";
  }
  copt.estimator_options.samples = o.enumerate_samples;
  return copt;
}

// The leaves of one architecture's fully built tree (limit +∞) beside 2^n and the arrangement
// bound; false when it did not complete (larger n cannot finish either).
bool enumerate_architecture(const ComplexityStudyOptions& o, const Architecture& a,
                            ComplexityStudyResult& out, Progress& progress) {
  const std::uint64_t nseed = network_seed(o, a, 0);
  const auto net = std::make_shared<const Network>(random_network(a.sizes, nseed));
  const auto t0 = Clock::now();
  Constellation tree(net, study_policy(a.d), study_box(a.d), kInf, enumeration_options(o, a.d));
  const std::int64_t deadline =
      Constellation::now_us() + static_cast<std::int64_t>(o.enumerate_time_limit_ms * 1e3);
  const std::string status = expand_everything(tree, deadline);
  const double us = since_us(t0);
  const ConstellationSummary s = tree.summary();
  const double lb = log10_arrangement_bound(a.d, a.depth, a.width);
  const double leaves = static_cast<double>(s.leaves);
  out.enumeration.push_back(
      {{"d", a.d},
       {"depth", a.depth},
       {"width", a.width},
       {"n", a.n},
       {"network_seed", nseed},
       {"estimator", std::string(tree.estimator().name())},
       {"status", status},
       {"leaves", s.leaves},
       {"nodes", s.nodes},
       {"max_depth", s.max_depth},
       {"wall_us", us},
       {"log10_two_pow_n", log10_pow2(a.n)},
       {"two_pow_n",
        a.n < 53 ? exact_count_json(std::ldexp(1.0, a.n)) : pow10_json(log10_pow2(a.n))},
       {"log10_arrangement_bound", lb},
       {"arrangement_bound",
        lb < 15.0 ? exact_count_json(arrangement_bound(a.d, a.depth, a.width)) : pow10_json(lb)},
       {"log10_leaves", leaves > 0 ? json(std::log10(leaves)) : json()},
       {"pessimism_two_pow_n_log10",
        leaves > 0 ? json(log10_pow2(a.n) - std::log10(leaves)) : json()}});
  progress.line(
      "enum  d={:2} L={} n={:3} {:<8} {:7} leaves (2^n = 10^{:.1f}, arrangement "
      "10^{:.1f}) {:8.1f} ms",
      a.d, a.depth, a.n, status, s.leaves, log10_pow2(a.n), lb, us * 1e-3);
  if (status == "complete") return true;
  out.stops.push_back({{"part", "enumeration"},
                       {"d", a.d},
                       {"depth", a.depth},
                       {"n", a.n},
                       {"reason", fmt::format("{} (budget {} nodes, deadline {} ms)", status,
                                              o.enumerate_budget, o.enumerate_time_limit_ms)}});
  return false;
}

void run_enumeration(const ComplexityStudyOptions& o, ComplexityStudyResult& out,
                     Progress& progress) {
  std::vector<int> neurons = o.enumerate_neurons;
  std::sort(neurons.begin(), neurons.end());
  for (int d : o.dims)
    for (int depth : o.depths) {
      int last_n = -1;
      for (int n_target : neurons) {
        const Architecture a = architecture(d, depth, n_target);
        if (a.n == last_n || a.n < depth) continue;
        last_n = a.n;
        if (!enumerate_architecture(o, a, out, progress)) break;
      }
    }
}

// Fails on a bad name, and on a dimension whose tree cannot be built (estimator unavailable
// for d), before hours of work: one tiny network per d.
void check_names(const ComplexityStudyOptions& o) {
  (void)make_bounder(o.bounder);
  (void)make_split_strategy(o.split);
  if (o.enumerate_estimator != "auto") (void)make_mass_estimator(o.enumerate_estimator);
  for (int d : o.dims) {
    if (!o.run_walk && !o.run_exact) break;
    ConstellationOptions copt;
    copt.split = o.split;
    copt.bounder = o.bounder;
    copt.estimator = o.estimator;
    const auto net = std::make_shared<const Network>(random_network({d, 2, 1}, o.seed));
    const Constellation probe(
        make_query(net, Eigen::VectorXd(), study_policy(d), std::nullopt, 0.0), copt);
  }
}

}  // namespace

std::string ComplexityStudyOptions::validate() const {
  auto positive_ints = [](const std::vector<int>& v) {
    return !v.empty() && std::all_of(v.begin(), v.end(), [](int x) { return x >= 1; });
  };
  if (!positive_ints(dims)) return "--dims: need at least one dimension, each >= 1";
  if (!positive_ints(depths)) return "--depths: need at least one depth, each >= 1";
  if (!positive_ints(neurons)) return "--neurons: need at least one count, each >= 1";
  if (!positive_ints(enumerate_neurons))
    return "--enumerate-neurons: need at least one count, each >= 1";
  if (safe_masses.empty() || std::any_of(safe_masses.begin(), safe_masses.end(),
                                         [](double p) { return !(p > 0.0 && p <= 1.0); }))
    return "--safe-masses: each must be in (0, 1]";
  if (networks < 1) return fmt::format("--networks: must be >= 1 (got {})", networks);
  if (actions < 1) return fmt::format("--actions: must be >= 1 (got {})", actions);
  if (opportunistic.empty() ||
      std::any_of(opportunistic.begin(), opportunistic.end(), [](int k) { return k < -1; }))
    return "--opportunistic: each must be -1 (the walk's defaults) or >= 0";
  if (!(time_limit_ms > 0.0)) return "--time-limit-ms: must be > 0";
  if (!(series_stop_ms > 0.0)) return "--series-stop-ms: must be > 0";
  if (quantile_draws < 1000) return "--quantile-draws: must be >= 1000";
  if (node_budget < 2) return "--node-budget: must be >= 2";
  if (exact_budget < 2) return "--exact-budget: must be >= 2";
  if (!(exact_time_limit_ms > 0.0)) return "--exact-time-limit-ms: must be > 0";
  if (enumerate_budget < 2) return "--enumerate-budget: must be >= 2";
  if (!(enumerate_time_limit_ms > 0.0)) return "--enumerate-time-limit-ms: must be > 0";
  if (enumerate_samples < 1) return "--enumerate-samples: must be >= 1";
  if (unit_cost_min_reps < 1) return "--unit-cost-reps: must be >= 1";
  try {
    (void)walk_law_from_string(law, "--law");
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return {};
}

json ComplexityStudyOptions::to_json() const {
  return {{"dims", dims},
          {"depths", depths},
          {"neurons", neurons},
          {"safe_masses", safe_masses},
          {"networks", networks},
          {"actions", actions},
          {"opportunistic", opportunistic},
          {"law", law},
          {"time_limit_ms", time_limit_ms},
          {"series_stop_ms", series_stop_ms},
          {"quantile_draws", quantile_draws},
          {"node_budget", node_budget},
          {"exact_budget", exact_budget},
          {"exact_time_limit_ms", exact_time_limit_ms},
          {"enumerate_neurons", enumerate_neurons},
          {"enumerate_budget", enumerate_budget},
          {"enumerate_time_limit_ms", enumerate_time_limit_ms},
          {"enumerate_estimator", enumerate_estimator},
          {"enumerate_samples", enumerate_samples},
          {"unit_cost_min_reps", unit_cost_min_reps},
          {"unit_cost_min_us", unit_cost_min_us},
          {"split", split},
          {"bounder", bounder},
          {"estimator", estimator.empty() ? "default" : estimator},
          {"seed", seed},
          {"policy", "N(0, I_d)"},
          {"box", "mean +- 3.5 std"},
          {"walk", run_walk},
          {"exact", run_exact},
          {"enumeration", run_enumeration}};
}

ComplexityStudyResult run_complexity_study(const ComplexityStudyOptions& o) {
  if (const std::string why = o.validate(); !why.empty()) throw InvalidInput(why);
  check_names(o);
  Progress progress(o.progress);
  ComplexityStudyResult out;
  const auto t0 = Clock::now();
  if (o.run_enumeration) run_enumeration(o, out, progress);
  if (o.run_walk || o.run_exact) run_walk_and_exact(o, out, progress);
  out.wall_seconds = since_us(t0) * 1e-6;
  return out;
}

}  // namespace constellation::studies
