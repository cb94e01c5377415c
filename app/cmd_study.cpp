// `constellation study-complexity [options] [--out FILE]`: the runtime-complexity study of the
// benchmark report (reports/REPORT.md). For seeded random ReLU networks with d action inputs, depth L
// hidden layers and n hidden neurons in all, it measures, as JSON:
//
//   unit_costs   the two terms of the seed paper's worst-case bound (§3 "Time Complexity"),
//                O(2^n · DeepPoly + 2^(n−1) · SelectChild): the wall time of one DeepPoly pass
//                from the root star, and of one SelectChild (the masses of both children of the
//                root's first split, plus the Bernoulli draw);
//   walk         per safe mass p (C = the Monte Carlo p-quantile of f under N on I): the work of
//                the first action on a fresh tree (what a training loop pays when every step
//                brings a new state) and the mean work of the next K − 1 actions on the same,
//                persistent tree (amortised), as counters (DeepPoly calls, mass calls, LP calls,
//                nodes, draws) and wall time, beside the bound's 2^n and 2^(n−1) call counts;
//                with the paper's opportunistic draws and without them (the pure tree walk);
//   exact        the size of the tree that resolves every mixed region (mode `exact`), with a
//                node budget and a deadline: where it stops is reported, not hidden;
//   enumeration  the number of leaves (activation regions inside I) of the fully built tree
//                (limit +∞), beside 2^n and the hyperplane-arrangement bound: Σ_{i≤d} C(n, i)
//                for one hidden layer (Zaslavsky 1975: n hyperplanes cut R^d into at most that
//                many regions), and for L layers the layer-wise product Π_l Σ_{j≤k_l} C(n_l, j)
//                with k_l = min(d, n_1, …, n_{l−1}) (each region of the first l − 1 layers is
//                cut by n_l hyperplanes of an affine image of dimension ≤ k_l; Montúfar et al.
//                2014, Serra et al. 2018 give this and tighter forms).
//
// Networks: random_network({d, w, …, w, 1}, seed) (network.hpp: He-scaled Gaussian weights),
// w = max(1, round(n / L)), so the realised n = L·w is reported. Policy N(0, I_d), root box
// ±3.5σ (the default). Seeds derive from --seed, d, L, n and the network index, so a record is
// reproducible alone. Every series (d, L, p, variant) stops growing n once an action reaches
// the time limit (a flagged fallback) or a first action exceeds --series-stop-ms; the stop is a
// record of its own ("stops"), so the report can say where measurement ended.
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <memory>
#include <numeric>
#include <optional>
#include <string>
#include <vector>

#include "command.hpp"
#include "constellation/bounds.hpp"
#include "constellation/censored_sampler.hpp"
#include "constellation/constellation.hpp"
#include "constellation/error.hpp"
#include "constellation/lp.hpp"
#include "constellation/mass_estimator.hpp"
#include "constellation/network.hpp"
#include "constellation/query.hpp"
#include "constellation/rng.hpp"
#include "constellation/split_strategy.hpp"
#include "constellation/star.hpp"
#include "constellation/walk_sampler.hpp"

namespace constellation::app {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::uint64_t kStudyTag = 0x636f6d706c6578ULL;  // "complex": network seeds

using Clock = std::chrono::steady_clock;
double since_us(Clock::time_point t0) {
  return std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
}

struct StudyOptions {
  std::vector<int> dims = {2, 4, 8, 12};
  std::vector<int> depths = {1, 2, 3};
  std::vector<int> neurons = {4, 8, 16, 32, 64, 128, 256, 512};
  std::vector<double> safe_masses = {0.5, 1e-2, 1e-4};
  int networks = 1;  // independent networks per (d, L, n)
  int actions = 8;   // actions per tree: the first on a fresh tree, then K − 1 amortised
  std::vector<int> opportunistic = {-1, 0};  // −1: the walk's defaults; 0: none
  double time_limit_ms = 500.0;              // per action (the paper's Monte Carlo variant)
  double series_stop_ms = 2000.0;            // a first action slower than this ends the series
  std::int64_t quantile_draws = 100000;      // Monte Carlo draws for the limit C
  std::int64_t node_budget = 2'000'000;      // walk trees
  bool run_walk = true;
  // exact (resolve)
  bool run_exact = true;
  std::int64_t exact_budget = 20000;
  double exact_time_limit_ms = 3000.0;
  // enumeration
  bool run_enumeration = true;
  std::vector<int> enumerate_neurons = {2, 4, 6, 8, 10, 12, 16, 20, 24, 32, 48, 64, 96, 128};
  std::int64_t enumerate_budget = 20000;
  double enumerate_time_limit_ms = 3000.0;
  // Masses do not change the leaves (emptiness is decided by LP): in d > 2 plain Monte Carlo
  // with few samples keeps enumeration cheap; d ≤ 2 uses the exact estimators.
  std::string enumerate_estimator = "auto";
  std::int64_t enumerate_samples = 256;
  int unit_cost_min_reps = 5;
  double unit_cost_min_us = 2000.0;
  std::string split = "widest-bound";
  std::string bounder = "deeppoly";
  std::string estimator;  // the trees' mass estimator; empty: the constellation's default
  std::uint64_t seed = 1;
  std::string out;
  bool quiet = false;

  std::string validate() const {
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
    return {};
  }
};

json options_json(const StudyOptions& o) {
  return {{"dims", o.dims},
          {"depths", o.depths},
          {"neurons", o.neurons},
          {"safe_masses", o.safe_masses},
          {"networks", o.networks},
          {"actions", o.actions},
          {"opportunistic", o.opportunistic},
          {"time_limit_ms", o.time_limit_ms},
          {"series_stop_ms", o.series_stop_ms},
          {"quantile_draws", o.quantile_draws},
          {"node_budget", o.node_budget},
          {"exact_budget", o.exact_budget},
          {"exact_time_limit_ms", o.exact_time_limit_ms},
          {"enumerate_neurons", o.enumerate_neurons},
          {"enumerate_budget", o.enumerate_budget},
          {"enumerate_time_limit_ms", o.enumerate_time_limit_ms},
          {"enumerate_estimator", o.enumerate_estimator},
          {"enumerate_samples", o.enumerate_samples},
          {"unit_cost_min_reps", o.unit_cost_min_reps},
          {"unit_cost_min_us", o.unit_cost_min_us},
          {"split", o.split},
          {"bounder", o.bounder},
          {"estimator", o.estimator.empty() ? "default" : o.estimator},
          {"seed", o.seed},
          {"policy", "N(0, I_d)"},
          {"box", "mean +- 3.5 std"},
          {"walk", o.run_walk},
          {"exact", o.run_exact},
          {"enumeration", o.run_enumeration}};
}

std::string variant_name(int opportunistic) {
  return opportunistic < 0 ? "opportunistic" : fmt::format("opportunistic={}", opportunistic);
}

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

std::uint64_t network_seed(const StudyOptions& o, const Architecture& a, int index) {
  return derive_stream(
      StreamPurpose::kCaseGeneration, o.seed ^ kStudyTag,
      (static_cast<std::uint64_t>(a.d) << 40) ^ (static_cast<std::uint64_t>(a.depth) << 32) ^
          (static_cast<std::uint64_t>(a.n) << 8) ^ static_cast<std::uint64_t>(index));
}

Gaussian study_policy(int d) {
  return Gaussian::from_std(Eigen::VectorXd::Zero(d), Eigen::VectorXd::Ones(d));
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

// The limit C whose Monte Carlo safe mass P(f ≤ C) is closest to p: the ⌈p·M⌉-th smallest cost.
double quantile_limit(const std::vector<double>& sorted, double p) {
  const auto M = static_cast<std::int64_t>(sorted.size());
  const std::int64_t k = std::clamp<std::int64_t>(
      static_cast<std::int64_t>(std::ceil(p * static_cast<double>(M))), 1, M);
  return sorted[static_cast<std::size_t>(k - 1)];
}

double mc_safe_fraction(const std::vector<double>& sorted, double limit) {
  const auto it = std::upper_bound(sorted.begin(), sorted.end(), limit);
  return static_cast<double>(it - sorted.begin()) / static_cast<double>(sorted.size());
}

// --- bounds of the seed paper and of arrangement theory ---------------------------------------

double log10_binomial(int n, int k) {
  if (k < 0 || k > n) return -kInf;
  return (std::lgamma(n + 1.0) - std::lgamma(k + 1.0) - std::lgamma(n - k + 1.0)) / std::log(10.0);
}

// log10 Σ_{j ≤ k} C(n, j), summed in log space (stable for n = 512, k = 12).
double log10_binomial_prefix(int n, int k) {
  double mx = -kInf;
  std::vector<double> terms;
  for (int j = 0; j <= std::min(n, k); ++j) {
    terms.push_back(log10_binomial(n, j));
    mx = std::max(mx, terms.back());
  }
  double s = 0.0;
  for (double t : terms) s += std::pow(10.0, t - mx);
  return mx + std::log10(s);
}

// log10 of Π_l Σ_{j ≤ k_l} C(n_l, j), k_l = min(d, n_1, …, n_{l−1}) (see the top).
double log10_arrangement_bound(const Architecture& a) {
  double total = 0.0;
  int k = a.d;
  for (int l = 0; l < a.depth; ++l) {
    total += log10_binomial_prefix(a.width, k);
    k = std::min(k, a.width);
  }
  return total;
}

double log10_pow2(double e) { return e * std::log10(2.0); }

// log10(2^n · t_dp + 2^(n−1) · t_sc) in the unit of t (the paper's bound as a time).
double log10_bound_time(int n, double t_dp, double t_sc) {
  return log10_pow2(n - 1) + std::log10(2.0 * t_dp + t_sc);
}

json pow10_json(double log10_value) {
  return log10_value < 300.0 ? json_number(std::pow(10.0, log10_value)) : json(nullptr);
}

// The same bounds as exact integers while they fit in 53 bits (null beyond): C(n, j) by the
// multiplicative formula, exact in double while the values stay below 2^53.
json exact_count_json(double value) {
  return value < 9007199254740992.0 ? json(static_cast<std::int64_t>(value)) : json(nullptr);
}

double binomial_prefix(int n, int k) {
  double sum = 0.0, c = 1.0;  // c = C(n, j)
  for (int j = 0; j <= std::min(n, k); ++j) {
    sum += c;
    c = c * (n - j) / (j + 1);
  }
  return sum;
}

double arrangement_bound(const Architecture& a) {
  double total = 1.0;
  int k = a.d;
  for (int l = 0; l < a.depth; ++l) {
    total *= binomial_prefix(a.width, k);
    k = std::min(k, a.width);
  }
  return total;
}

// --- unit costs --------------------------------------------------------------------------------

template <class F>
double time_per_call_us(F&& f, int min_reps, double min_us) {
  f();  // warm-up (caches, allocations)
  int reps = 0;
  const auto t0 = Clock::now();
  double elapsed = 0.0;
  while (reps < min_reps || elapsed < min_us) {
    f();
    ++reps;
    elapsed = since_us(t0);
    if (reps >= 100000) break;
  }
  return elapsed / reps;
}

volatile double g_sink = 0.0;

struct UnitCosts {
  double deeppoly_us = 0.0;
  double select_child_us = 0.0;
  int split_rows = 0;  // rows of the split children whose masses were timed
  bool split_found = false;
};

// DeepPoly from the root star (advanced to its first open neuron), and SelectChild at the first
// split of the root that has two children (sign-stable neurons are fixed on the way, as the
// tree does).
UnitCosts unit_costs(const Constellation& tree, const StudyOptions& o) {
  const Network& net = tree.network();
  UnitCosts u;
  Star s = Star::root(net, tree.box()).advanced_to_split(net);
  const Bounder& bounder = tree.bounder();
  u.deeppoly_us = time_per_call_us(
      [&] {
        const OutputBounds b = bounder.bound(net, s);
        g_sink = g_sink + b.upper[0];
      },
      o.unit_cost_min_reps, o.unit_cost_min_us);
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
          o.unit_cost_min_reps, o.unit_cost_min_us);
      u.split_found = true;
      break;
    }
    if (!r.active && !r.inactive) break;
    s = r.active ? std::move(*r.active) : std::move(*r.inactive);
  }
  return u;
}

// --- progress ----------------------------------------------------------------------------------

class Progress {
 public:
  explicit Progress(bool quiet) : quiet_(quiet), t0_(Clock::now()) {}
  template <class... Args>
  void line(fmt::format_string<Args...> f, Args&&... args) {
    if (quiet_) return;
    std::cerr << fmt::format("[study-complexity {:7.1f} s] ", since_us(t0_) * 1e-6)
              << fmt::format(f, std::forward<Args>(args)...) << '\n';
  }

 private:
  bool quiet_;
  Clock::time_point t0_;
};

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

// --- the three parts ----------------------------------------------------------------------------

struct SeriesKey {
  int d, depth;
  double p;
  int opportunistic;
  bool operator==(const SeriesKey&) const = default;
};

void run_walk_and_exact(const StudyOptions& o, json& out, Progress& progress) {
  json& unit = out["unit_costs"];
  json& walk = out["walk"];
  json& exact = out["exact"];
  json& stops = out["stops"];
  std::vector<SeriesKey> stopped;
  std::vector<SeriesKey> exact_stopped;
  auto is_stopped = [](const std::vector<SeriesKey>& v, const SeriesKey& k) {
    return std::find(v.begin(), v.end(), k) != v.end();
  };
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
        // Anything left to run for this architecture?
        bool walk_left = false, exact_left = false;
        for (double p : o.safe_masses) {
          for (int k : o.opportunistic)
            walk_left = walk_left || (o.run_walk && !is_stopped(stopped, {d, depth, p, k}));
          exact_left = exact_left || (o.run_exact && !is_stopped(exact_stopped, {d, depth, p, 0}));
        }
        if (!walk_left && !exact_left) continue;
        for (int net_index = 0; net_index < o.networks; ++net_index) {
          const std::uint64_t nseed = network_seed(o, a, net_index);
          const auto net = std::make_shared<const Network>(random_network(a.sizes, nseed));
          const Gaussian g = study_policy(d);
          const auto tq = Clock::now();
          const std::vector<double> costs = sorted_costs(*net, d, o.quantile_draws, nseed);
          const double quantile_us = since_us(tq);
          // Unit costs of the bound, on a tree whose limit does not matter for them.
          UnitCosts u;
          {
            const Query q =
                make_query(net, Eigen::VectorXd(), g, std::nullopt, quantile_limit(costs, 0.5));
            ConstellationOptions copt;
            copt.split = o.split;
            copt.bounder = o.bounder;
            copt.estimator = o.estimator;
            copt.seed = o.seed;
            const Constellation tree(q, copt);
            u = unit_costs(tree, o);
            unit.push_back({{"d", d},
                            {"depth", depth},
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
          }
          for (double p : o.safe_masses) {
            const double limit = quantile_limit(costs, p);
            const double mc_p = mc_safe_fraction(costs, limit);
            const Query q = make_query(net, Eigen::VectorXd(), g, std::nullopt, limit);
            json base = {
                {"d", d},
                {"depth", depth},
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
                 u.split_found ? json(log10_bound_time(a.n, u.deeppoly_us, u.select_child_us))
                               : json()}};
            if (o.run_walk)
              for (int k : o.opportunistic) {
                const SeriesKey key{d, depth, p, k};
                if (is_stopped(stopped, key)) continue;
                CensoredSamplerOptions so;
                so.mode = SamplingMode::kWalk;
                so.seed = o.seed;
                so.split = o.split;
                so.bounder = o.bounder;
                so.estimator = o.estimator;
                so.opportunistic = k;
                so.node_budget = o.node_budget;
                so.time_limit_ms = o.time_limit_ms;
                const auto t0 = Clock::now();
                CensoredSampler sampler(q, so, 0);
                const double construct_us = since_us(t0);
                std::vector<ActionReport> reports;
                std::vector<double> wall;
                bool time_limited = false, stopped_early = false;
                std::string outcome = "action";
                for (int i = 0; i < o.actions; ++i) {
                  const auto ta = Clock::now();
                  ActionReport r = sampler.sample(static_cast<std::uint64_t>(i));
                  wall.push_back(since_us(ta) + (i == 0 ? construct_us : 0.0));
                  if (r.source == ActionSource::kFallback) time_limited = true;
                  const bool action = r.outcome == SampleOutcome::kAction;
                  if (!action) outcome = std::string(to_string(r.outcome));
                  reports.push_back(std::move(r));
                  if (!action) {
                    stopped_early = true;
                    break;
                  }
                  // A series past its stop criterion: keep the first action only.
                  if (i == 0 && (time_limited || wall[0] > o.series_stop_ms * 1e3)) break;
                }
                const ActionReport& first = reports.front();
                SampleCounters later;
                std::vector<double> later_wall;
                for (std::size_t i = 1; i < reports.size(); ++i) {
                  later += reports[i].counters;
                  later_wall.push_back(wall[i]);
                }
                int fallbacks = 0;
                for (const ActionReport& r : reports)
                  fallbacks += r.source == ActionSource::kFallback ? 1 : 0;
                const QueryStats st = sampler.stats();
                json rec = base;
                rec["variant"] = variant_name(k);
                rec["opportunistic"] = k;
                rec["construct_us"] = construct_us;
                rec["first"] = {{"outcome", std::string(to_string(first.outcome))},
                                {"source", std::string(to_string(first.source))},
                                {"path_length", first.path.size()},
                                {"wall_us", wall[0]},
                                {"counters", counters_json(first.counters)}};
                const double nl = static_cast<double>(later_wall.size());
                rec["amortised"] = {
                    {"actions", later_wall.size()},
                    {"mean_wall_us",
                     nl > 0 ? json(std::accumulate(later_wall.begin(), later_wall.end(), 0.0) / nl)
                            : json()},
                    {"median_wall_us", nl > 0 ? json(median(later_wall)) : json()},
                    {"counters", nl > 0 ? counters_per_action(later, nl) : json()}};
                rec["actions"] = reports.size();
                rec["fallbacks"] = fallbacks;
                rec["outcome"] = outcome;
                rec["time_limited"] = time_limited;
                if (st.tree) {
                  rec["tree"] = {{"nodes", st.tree->nodes},
                                 {"leaves", st.tree->leaves},
                                 {"leaf_splits", st.tree->leaf_splits},
                                 {"max_depth", st.tree->max_depth},
                                 {"memory_bytes", st.tree->memory_bytes}};
                  rec["safe_mass_interval"] = safe_mass_json(st.tree->interval);
                }
                progress.line(
                    "walk  d={:2} L={} n={:3} p={:<6g} {:<16} first {:9.1f} us ({} DeepPoly, {} "
                    "mass, {} nodes, {}){}",
                    d, depth, a.n, p, variant_name(k), wall[0], first.counters.bound_calls,
                    first.counters.mass_calls, first.counters.nodes_expanded,
                    to_string(first.source), time_limited ? " TIME LIMIT" : "");
                walk.push_back(std::move(rec));
                const bool slow = wall[0] > o.series_stop_ms * 1e3;
                if ((time_limited || slow || stopped_early) && net_index + 1 == o.networks) {
                  stopped.push_back(key);
                  stops.push_back(
                      {{"part", "walk"},
                       {"d", d},
                       {"depth", depth},
                       {"target_safe_mass", p},
                       {"variant", variant_name(k)},
                       {"opportunistic", k},
                       {"n", a.n},
                       {"reason", time_limited ? "time limit reached (fallback)"
                                  : slow ? fmt::format("first action over {} ms", o.series_stop_ms)
                                         : "outcome " + outcome}});
                }
              }
            if (o.run_exact && net_index == 0) {
              const SeriesKey key{d, depth, p, 0};
              if (is_stopped(exact_stopped, key)) continue;
              ConstellationOptions copt;
              copt.split = o.split;
              copt.bounder = o.bounder;
              copt.estimator = o.estimator;
              copt.seed = o.seed;
              copt.node_budget = o.exact_budget;
              const auto t0 = Clock::now();
              Constellation tree(q, copt);
              SampleCounters c;
              const auto deadline =
                  Constellation::now_us() + static_cast<std::int64_t>(o.exact_time_limit_ms * 1e3);
              const RefineResult r = tree.resolve(&c, deadline);
              const double us = since_us(t0);
              const ConstellationSummary s = tree.summary();
              json rec = base;
              rec["status"] = std::string(to_string(r.status));
              rec["resolved"] = s.resolved;
              rec["wall_us"] = us;
              rec["expansions"] = r.expansions;
              rec["counters"] = counters_json(c);
              rec["tree"] = {{"nodes", s.nodes},
                             {"leaves", s.leaves},
                             {"leaf_splits", s.leaf_splits},
                             {"max_depth", s.max_depth},
                             {"memory_bytes", s.memory_bytes}};
              rec["safe_mass_interval"] = safe_mass_json(s.interval);
              progress.line(
                  "exact d={:2} L={} n={:3} p={:<6g} {:<10} {:9.1f} ms, {} nodes, {} leaves", d,
                  depth, a.n, p, to_string(r.status), us * 1e-3, s.nodes, s.leaves);
              exact.push_back(std::move(rec));
              if (!s.resolved) {
                exact_stopped.push_back(key);
                stops.push_back({{"part", "exact"},
                                 {"d", d},
                                 {"depth", depth},
                                 {"target_safe_mass", p},
                                 {"n", a.n},
                                 {"reason", fmt::format("{} (budget {} nodes, deadline {} ms)",
                                                        to_string(r.status), o.exact_budget,
                                                        o.exact_time_limit_ms)}});
              }
            }
          }
        }
        progress.line("architecture {}/{} done (d={}, L={}, n={})", config, total, d, depth, a.n);
      }
    }
}

// Full enumeration (limit +∞): depth-first expansion of every node, as
// Constellation::enumerate_leaves() does, with a deadline besides the node budget.
void run_enumeration(const StudyOptions& o, json& out, Progress& progress) {
  json& en = out["enumeration"];
  json& stops = out["stops"];
  std::vector<int> neurons = o.enumerate_neurons;
  std::sort(neurons.begin(), neurons.end());
  for (int d : o.dims)
    for (int depth : o.depths) {
      int last_n = -1;
      for (int n_target : neurons) {
        const Architecture a = architecture(d, depth, n_target);
        if (a.n == last_n || a.n < depth) continue;
        last_n = a.n;
        const std::uint64_t nseed = network_seed(o, a, 0);
        const auto net = std::make_shared<const Network>(random_network(a.sizes, nseed));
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
        const auto t0 = Clock::now();
        Constellation tree(net, study_policy(d),
                           Box::validated(Eigen::VectorXd::Constant(d, -kDefaultBoxStdDevs),
                                          Eigen::VectorXd::Constant(d, kDefaultBoxStdDevs)),
                           kInf, copt);
        const std::int64_t deadline =
            Constellation::now_us() + static_cast<std::int64_t>(o.enumerate_time_limit_ms * 1e3);
        std::string status = "complete";
        std::vector<NodeId> stack = {Constellation::root()};
        while (!stack.empty()) {
          if (Constellation::now_us() > deadline) {
            status = "deadline";
            break;
          }
          const NodeId u = stack.back();
          stack.pop_back();
          if (tree.node(u).num_children() == 0 && !tree.node(u).leaf && !tree.node(u).dead()) {
            const ExpandResult r = tree.expand(u);
            if (r.status == ExpandStatus::kBudget) {
              status = "budget";
              break;
            }
          }
          const Node& nd = tree.node(u);
          for (int k = 1; k >= 0; --k)
            if (nd.children[static_cast<std::size_t>(k)] != kNoNode)
              stack.push_back(nd.children[static_cast<std::size_t>(k)]);
        }
        const double us = since_us(t0);
        const ConstellationSummary s = tree.summary();
        const double lb = log10_arrangement_bound(a);
        const double leaves = static_cast<double>(s.leaves);
        en.push_back({{"d", d},
                      {"depth", depth},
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
                      {"two_pow_n", a.n < 53 ? exact_count_json(std::ldexp(1.0, a.n))
                                             : pow10_json(log10_pow2(a.n))},
                      {"log10_arrangement_bound", lb},
                      {"arrangement_bound",
                       lb < 15.0 ? exact_count_json(arrangement_bound(a)) : pow10_json(lb)},
                      {"log10_leaves", leaves > 0 ? json(std::log10(leaves)) : json()},
                      {"pessimism_two_pow_n_log10",
                       leaves > 0 ? json(log10_pow2(a.n) - std::log10(leaves)) : json()}});
        progress.line(
            "enum  d={:2} L={} n={:3} {:<8} {:7} leaves (2^n = 10^{:.1f}, arrangement "
            "10^{:.1f}) {:8.1f} ms",
            d, depth, a.n, status, s.leaves, log10_pow2(a.n), lb, us * 1e-3);
        if (status != "complete") {
          stops.push_back({{"part", "enumeration"},
                           {"d", d},
                           {"depth", depth},
                           {"n", a.n},
                           {"reason", fmt::format("{} (budget {} nodes, deadline {} ms)", status,
                                                  o.enumerate_budget, o.enumerate_time_limit_ms)}});
          break;  // larger n cannot finish either
        }
      }
    }
}

int run(const StudyOptions& o) {
  if (const std::string why = o.validate(); !why.empty()) throw InvalidInput(why);
  // Fail on a bad name before any work.
  (void)make_bounder(o.bounder);
  (void)make_split_strategy(o.split);
  if (o.enumerate_estimator != "auto") (void)make_mass_estimator(o.enumerate_estimator);
  // Every dimension's tree must be constructible (estimator available for d) before hours of
  // work: one tiny network per d.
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
  Progress progress(o.quiet);
  json report = output_envelope("study-complexity", 1);
  report["seed"] = o.seed;
  report["config"] = options_json(o);
  report["unit_costs"] = json::array();
  report["walk"] = json::array();
  report["exact"] = json::array();
  report["enumeration"] = json::array();
  report["stops"] = json::array();
  const auto t0 = Clock::now();
  if (o.run_enumeration) run_enumeration(o, report, progress);
  if (o.run_walk || o.run_exact) run_walk_and_exact(o, report, progress);
  report["wall_seconds"] = since_us(t0) * 1e-6;
  if (o.out.empty()) {
    print_json(report);
  } else {
    write_json_file(o.out, report);
    progress.line("wrote {}", o.out);
  }
  return kExitOk;
}

const RegisterCommand kRegister{Command{
    "study-complexity",
    "runtime complexity of the constellation against the seed paper's 2^n bound (JSON)",
    [](CLI::App& app) -> std::function<int()> {
      auto o = std::make_shared<StudyOptions>();
      app.add_option("--dims", o->dims, "action dimensions d")
          ->delimiter(',')
          ->capture_default_str();
      app.add_option("--depths", o->depths, "hidden layers L")
          ->delimiter(',')
          ->capture_default_str();
      app.add_option("--neurons", o->neurons, "hidden neurons n in all (width n / L)")
          ->delimiter(',')
          ->capture_default_str();
      app.add_option("--safe-masses", o->safe_masses,
                     "target safe masses p (C = Monte Carlo p-quantile of f)")
          ->delimiter(',')
          ->capture_default_str();
      app.add_option("--networks", o->networks, "random networks per architecture")
          ->capture_default_str();
      app.add_option("--actions", o->actions, "actions per tree (first + amortised)")
          ->capture_default_str();
      app.add_option("--opportunistic", o->opportunistic,
                     "walk variants: -1 the walk's default opportunistic draws, k >= 0 k per node")
          ->delimiter(',')
          ->capture_default_str();
      app.add_option("--time-limit-ms", o->time_limit_ms, "per-action time limit of the walk")
          ->capture_default_str();
      app.add_option("--series-stop-ms", o->series_stop_ms,
                     "a first action slower than this ends its series (larger n are skipped)")
          ->capture_default_str();
      app.add_option("--quantile-draws", o->quantile_draws, "Monte Carlo draws for the limit C")
          ->capture_default_str();
      app.add_option("--node-budget", o->node_budget, "node budget of the walk's trees")
          ->capture_default_str();
      app.add_option("--exact-budget", o->exact_budget, "node budget of the exact (resolved) tree")
          ->capture_default_str();
      app.add_option("--exact-time-limit-ms", o->exact_time_limit_ms, "deadline of one resolve")
          ->capture_default_str();
      app.add_option("--enumerate-neurons", o->enumerate_neurons, "n of the leaf enumeration")
          ->delimiter(',')
          ->capture_default_str();
      app.add_option("--enumerate-budget", o->enumerate_budget, "node budget of one enumeration")
          ->capture_default_str();
      app.add_option("--enumerate-time-limit-ms", o->enumerate_time_limit_ms,
                     "deadline of one enumeration")
          ->capture_default_str();
      app.add_option("--enumerate-estimator", o->enumerate_estimator,
                     "mass estimator of the enumeration (auto: exact for d <= 2, mc above)")
          ->capture_default_str();
      app.add_option("--enumerate-samples", o->enumerate_samples, "samples of its estimator")
          ->capture_default_str();
      app.add_option("--unit-cost-reps", o->unit_cost_min_reps, "repetitions of the unit timings")
          ->capture_default_str();
      app.add_option("--split", o->split, "splitting strategy")->capture_default_str();
      app.add_option("--bounder", o->bounder, "bounding method")->capture_default_str();
      app.add_option("--estimator", o->estimator,
                     "mass estimator of the trees (default: the constellation's, by dimension)");
      app.add_option("--seed", o->seed, "seed of networks and streams")->capture_default_str();
      app.add_flag("!--no-walk", o->run_walk, "skip the walk part");
      app.add_flag("!--no-exact", o->run_exact, "skip the exact part");
      app.add_flag("!--no-enumeration", o->run_enumeration, "skip the enumeration part");
      app.add_option("--out", o->out, "write the JSON here (default: stdout)");
      app.add_flag("--quiet", o->quiet, "no progress lines on stderr");
      return [o] { return run(*o); };
    }}};

}  // namespace
}  // namespace constellation::app
