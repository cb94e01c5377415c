#include "constellation/walk_sampler.hpp"

#include <algorithm>
#include <boost/math/special_functions/gamma.hpp>
#include <catch2/catch.hpp>
#include <cmath>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "constellation/error.hpp"
#include "constellation/query.hpp"
#include "constellation/rng.hpp"
#include "constellation/split_strategy.hpp"
#include "constellation/tilting.hpp"

using namespace constellation;

namespace {

constexpr double kAlpha = 1e-6;  // per-test false-failure probability of each statistical check

std::shared_ptr<const Network> net_of(const std::vector<int>& sizes, std::uint64_t seed) {
  return std::make_shared<const Network>(random_network(sizes, seed));
}

Gaussian policy2() {
  Eigen::Matrix2d cov;
  cov << 1.0, 0.3, 0.3, 0.6;
  return Gaussian(Eigen::Vector2d(0.2, -0.1), cov);
}

// iid draws from N on the query's box (plain rejection).
Eigen::MatrixXd draws_on_box(const Query& q, int n, std::uint64_t seed) {
  RandomStream rng(seed, derive_stream(StreamPurpose::kVerify, 2));
  const int d = q.dim();
  Eigen::MatrixXd X(d, n);
  int k = 0;
  while (k < n) {
    const Eigen::VectorXd x = q.policy.from_white(rng.normal_vector(d));
    if (q.box.contains(x)) X.col(k++) = x;
  }
  return X;
}

// A query whose limit puts the safe mass (under N on the box) near `safe_mass`.
Query query_at(std::shared_ptr<const Network> net, const Gaussian& g, double safe_mass) {
  Query probe = make_query(net, Eigen::VectorXd(), g, std::nullopt, 0.0);
  const Eigen::MatrixXd X = draws_on_box(probe, 200000, 99);
  std::vector<double> f(static_cast<std::size_t>(X.cols()));
  for (Eigen::Index k = 0; k < X.cols(); ++k)
    f[static_cast<std::size_t>(k)] = probe.cost->forward(X.col(k))[0];
  std::sort(f.begin(), f.end());
  const double C = f[static_cast<std::size_t>(safe_mass * static_cast<double>(f.size() - 1))];
  return make_query(net, Eigen::VectorXd(), g, std::nullopt, C);
}

// Rejection ground truth: iid draws from π (N on the box, censored to f ≤ C).
Eigen::MatrixXd rejection_draws(const Query& q, int n, std::uint64_t seed) {
  RandomStream rng(seed, derive_stream(StreamPurpose::kVerify, 3));
  const int d = q.dim();
  Eigen::MatrixXd X(d, n);
  int k = 0;
  while (k < n) {
    const Eigen::VectorXd x = q.policy.from_white(rng.normal_vector(d));
    if (q.box.contains(x) && q.cost->forward(x)[0] <= q.limit) X.col(k++) = x;
  }
  return X;
}

ConstellationOptions seeded(std::uint64_t seed) {
  ConstellationOptions o;
  o.seed = seed;
  return o;
}

WalkOptions in_mode(WalkMode mode) {
  WalkOptions o;
  o.mode = mode;
  return o;
}

double chi2_pvalue(double stat, int df) {
  return df <= 0 ? 1.0 : boost::math::gamma_q(0.5 * df, 0.5 * stat);
}

// Pearson chi-square of counts against probabilities (bins with expected < 5 merged).
double chi2_test(const std::map<NodeId, double>& prob, const std::map<NodeId, int>& count, int n) {
  double stat = 0.0, small_e = 0.0, small_o = 0.0;
  int bins = 0;
  double total_p = 0.0;
  for (const auto& [id, p] : prob) total_p += p;
  for (const auto& [id, p] : prob) {
    const double e = n * p / total_p;
    const auto it = count.find(id);
    const double o = it == count.end() ? 0.0 : it->second;
    if (e < 5.0) {
      small_e += e;
      small_o += o;
      continue;
    }
    stat += (o - e) * (o - e) / e;
    ++bins;
  }
  if (small_e > 0.0) {
    stat += (small_o - small_e) * (small_o - small_e) / small_e;
    ++bins;
  }
  for (const auto& [id, c] : count)
    if (prob.count(id) == 0) return 0.0;  // a sample outside every bin: impossible law
  return chi2_pvalue(stat, bins - 1);
}

// Two-sample Kolmogorov–Smirnov p-value (asymptotic, Numerical Recipes' correction).
double ks2_pvalue(std::vector<double> a, std::vector<double> b) {
  std::sort(a.begin(), a.end());
  std::sort(b.begin(), b.end());
  const double na = static_cast<double>(a.size()), nb = static_cast<double>(b.size());
  std::size_t i = 0, j = 0;
  double D = 0.0;
  while (i < a.size() && j < b.size()) {
    const double x = std::min(a[i], b[j]);
    while (i < a.size() && a[i] <= x) ++i;
    while (j < b.size() && b[j] <= x) ++j;
    D = std::max(D, std::abs(static_cast<double>(i) / na - static_cast<double>(j) / nb));
  }
  const double ne = na * nb / (na + nb);
  const double lambda = (std::sqrt(ne) + 0.12 + 0.11 / std::sqrt(ne)) * D;
  double p = 0.0;
  for (int k = 1; k <= 200; ++k)
    p += 2.0 * ((k % 2) ? 1.0 : -1.0) * std::exp(-2.0 * k * k * lambda * lambda);
  return std::clamp(p, 0.0, 1.0);
}

// Collects `n` actions; every one must be a safe action (f ≤ C, evaluated).
Eigen::MatrixXd collect(WalkSampler& s, int n, std::uint64_t first = 0,
                        std::vector<ActionReport>* reports = nullptr) {
  const Constellation& tree = s.constellation();
  Eigen::MatrixXd X(tree.dim(), n);
  for (int k = 0; k < n; ++k) {
    ActionReport r = s.sample(first + static_cast<std::uint64_t>(k));
    REQUIRE(r.outcome == SampleOutcome::kAction);
    REQUIRE(r.source != ActionSource::kFallback);
    REQUIRE(r.cost == tree.evaluate(r.action));
    REQUIRE(r.cost <= tree.limit());
    X.col(k) = r.action;
    if (reports) reports->push_back(std::move(r));
  }
  return X;
}

// π's probabilities of the safe terminals of a resolved tree (w(t)/w(root)).
std::map<NodeId, double> terminal_law(const Constellation& resolved) {
  std::map<NodeId, double> p;
  for (NodeId t : resolved.frontier())
    if (!resolved.node(t).dead()) p[t] = std::exp(resolved.log_path_probability(t));
  return p;
}

std::map<NodeId, int> terminal_counts(const Constellation& resolved, const Eigen::MatrixXd& X) {
  std::map<NodeId, int> c;
  for (Eigen::Index k = 0; k < X.cols(); ++k) ++c[resolved.locate(X.col(k))];
  return c;
}

// Checks that the draws X have law π (given by a resolved tree) against rejection draws.
void check_law_is_pi(const Query& q, const Constellation& resolved, const Eigen::MatrixXd& X,
                     std::uint64_t seed) {
  const int n = static_cast<int>(X.cols());
  const std::map<NodeId, double> law = terminal_law(resolved);
  const double p_walk = chi2_test(law, terminal_counts(resolved, X), n);
  const Eigen::MatrixXd R = rejection_draws(q, n, seed);
  const double p_rej = chi2_test(law, terminal_counts(resolved, R), n);
  CAPTURE(law.size(), p_walk, p_rej);
  CHECK(p_walk > kAlpha);
  CHECK(p_rej > kAlpha);  // the ground truth agrees with the tree's exact probabilities
  for (int i = 0; i < q.dim(); ++i) {
    std::vector<double> a(static_cast<std::size_t>(n)), b(static_cast<std::size_t>(n));
    for (int k = 0; k < n; ++k) {
      a[static_cast<std::size_t>(k)] = X(i, k);
      b[static_cast<std::size_t>(k)] = R(i, k);
    }
    const double p_ks = ks2_pvalue(a, b);
    CAPTURE(i, p_ks);
    CHECK(p_ks > kAlpha);
  }
}

}  // namespace

TEST_CASE("mode names and option validation", "[walk]") {
  CHECK(to_string(WalkMode::kWalk) == "walk");
  CHECK(walk_mode_from_string("exact") == WalkMode::kExact);
  CHECK_THROWS_WITH(walk_mode_from_string("greedy"), Catch::Contains("greedy"));
  WalkOptions o;
  CHECK(o.validate().empty());
  o.root_draws = -1;
  CHECK_THAT(o.validate(), Catch::StartsWith("root_draws"));
  o = {};
  o.sampler = "magic";
  CHECK_THAT(o.validate(), Catch::StartsWith("sampler"));
  o = {};
  o.time_limit_ms = -1.0;
  CHECK_THAT(o.validate(), Catch::StartsWith("time_limit_ms"));
  o = {};
  o.tree.split = "none";
  CHECK_THAT(o.validate(), Catch::StartsWith("tree.split"));
  o = {};
  o.terminal_batch = 0;
  CHECK_THAT(o.validate(), Catch::StartsWith("terminal_batch"));
  const Query q = query_at(net_of({2, 4, 1}, 2), policy2(), 0.5);
  o = {};
  o.freeze_after_expansions = -2;
  CHECK_THROWS_WITH(WalkSampler(q, o), Catch::Contains("freeze_after_expansions"));
}

TEST_CASE("exact mode draws from π (per-terminal chi-square and per-coordinate KS)",
          "[walk][statistical]") {
  for (double mass : {0.3, 0.02}) {
    CAPTURE(mass);
    const Query q = query_at(net_of({2, 8, 8, 1}, 1), policy2(), mass);
    WalkOptions o;
    o.mode = WalkMode::kExact;
    o.tree.seed = 5;
    WalkSampler s(q, o);
    std::vector<ActionReport> reports;
    const Eigen::MatrixXd X = collect(s, 20000, 0, &reports);
    const Constellation& tree = s.constellation();
    REQUIRE(tree.summary().resolved);
    check_law_is_pi(q, tree, X, 7);
    // With exact weights the reported density is log π(x) = log N(x) − log N(I ∩ S).
    const double log_safe = tree.node(0).log_weight;
    for (const ActionReport& r : reports)
      REQUIRE(r.log_density == Approx(q.policy.log_density(r.action) - log_safe).margin(1e-9));
  }
}

TEST_CASE("walk with opportunistic draws and exact weights draws from π", "[walk][statistical]") {
  const Query q = query_at(net_of({2, 8, 8, 1}, 1), policy2(), 0.1);
  Constellation tree(q, seeded(3));
  REQUIRE(tree.resolve().status == RefineStatus::kResolved);
  WalkOptions o;
  o.root_draws = 2;
  o.interior_draws = 1;
  WalkSampler s(std::move(tree), o);
  std::vector<ActionReport> reports;
  const Eigen::MatrixXd X = collect(s, 20000, 0, &reports);
  int opportunistic = 0;
  for (const ActionReport& r : reports) opportunistic += r.source == ActionSource::kOpportunistic;
  CAPTURE(opportunistic);
  CHECK(opportunistic > 1000);  // the early exit is exercised, else the test is vacuous
  CHECK(opportunistic < 19000);
  check_law_is_pi(q, s.constellation(), X, 9);
}

namespace {

// The fixed-weight law of a frozen tree on the resolved terminals r of `ref` (same options, so
// the same structure): frontier node t with probability w(t)/w(root), then N truncated to
// t ∩ S, i.e. q(r) = w(t)/w(root) · N(r)/N(t ∩ S). Nodes without safe points are excluded
// (the walk's restarts skip them) and the rest renormalised. Sets `min_fraction` to the
// smallest safe fraction N(t ∩ S)/N(t) over the non-excluded frontier nodes.
std::map<NodeId, double> frozen_law(const Constellation& frozen, const Constellation& ref,
                                    double& min_fraction) {
  std::map<NodeId, double> law;
  min_fraction = 1.0;
  double total = 0.0;
  for (NodeId t : frozen.frontier()) {
    if (frozen.node(t).dead()) continue;
    const NodeId tr = ref.find(frozen.path(t));
    REQUIRE(tr != kNoNode);
    if (ref.node(tr).dead()) continue;
    min_fraction = std::min(min_fraction,
                            std::exp(ref.node(tr).log_weight - ref.node(tr).mass.log_probability));
    const double pt = std::exp(frozen.log_path_probability(t));
    const std::string ptp = frozen.path(t);
    for (NodeId r : ref.frontier()) {
      if (ref.node(r).dead() || ref.path(r).compare(0, ptp.size(), ptp) != 0) continue;
      law[r] = pt * std::exp(ref.node(r).log_weight - ref.node(tr).log_weight);
      total += law[r];
    }
  }
  for (auto& [r, p] : law) p /= total;
  return law;
}

}  // namespace

TEST_CASE("a frozen, partly built walk draws from the fixed-weight law it reports",
          "[walk][statistical]") {
  const Query q = query_at(net_of({2, 8, 8, 1}, 1), policy2(), 0.2);
  Constellation ref(q, seeded(3));
  REQUIRE(ref.resolve().status == RefineStatus::kResolved);
  // Frozen trees whose mixed frontier nodes all have safe fraction ≥ 1e-2 (a node with no safe
  // point costs max_node_proposals draws per visit; one with a tiny fraction would make its
  // exclusion random): the root alone, and the first one or two such trees after it.
  std::vector<int> sizes = {0};
  for (int e = 1; e <= 60 && sizes.size() < 3; ++e) {
    Constellation t(q, seeded(3));
    t.refine(e);
    double min_fraction;
    const std::map<NodeId, double> law = frozen_law(t, ref, min_fraction);
    bool excluded = false;
    for (NodeId f : t.frontier())
      excluded = excluded || (!t.node(f).dead() && ref.node(ref.find(t.path(f))).dead());
    if (min_fraction >= 1e-2 && !excluded) sizes.push_back(e);
  }
  REQUIRE(sizes.size() >= 2);
  double max_tv = 0.0;
  for (int expansions : sizes) {
    CAPTURE(expansions);
    Constellation frozen(q, seeded(3));
    frozen.refine(expansions);
    frozen.freeze();
    double min_fraction;
    const std::map<NodeId, double> law = frozen_law(frozen, ref, min_fraction);
    double tv = 0.0;  // distance to π, to show the test's power
    for (const auto& [r, p] : law) tv += 0.5 * std::abs(p - std::exp(ref.log_path_probability(r)));
    max_tv = std::max(max_tv, tv);
    WalkOptions o;
    o.root_draws = 0;
    o.frontier_draws = 0;
    o.interior_draws = 0;
    WalkSampler s(std::move(frozen), o);
    std::vector<ActionReport> reports;
    const int n = 20000;
    const Eigen::MatrixXd X = collect(s, n, 0, &reports);
    const double p = chi2_test(law, terminal_counts(ref, X), n);
    CAPTURE(tv, p);
    CHECK(p > kAlpha);
    // Each report's path probability is the frozen tree's w(v)/w(root).
    for (std::size_t k = 0; k < 200; ++k) {
      const ActionReport& r = reports[k];
      const NodeId v = s.constellation().find(r.path);
      REQUIRE(v != kNoNode);
      CHECK(r.log_path_probability ==
            Approx(s.constellation().log_path_probability(v)).margin(1e-12));
    }
    CHECK(s.constellation().size() == s.constellation().summary().nodes);
  }
  CAPTURE(sizes, max_tv);
  CHECK(max_tv > 0.02);  // some frozen law is visibly not π: the test can tell them apart
}

TEST_CASE("exact trials draw from π on frozen, partly built and growing trees",
          "[walk][statistical]") {
  const Query q = query_at(net_of({2, 8, 8, 1}, 1), policy2(), 0.2);
  Constellation ref(q, seeded(3));
  REQUIRE(ref.resolve().status == RefineStatus::kResolved);
  WalkOptions o;
  o.law = WalkLaw::kExactTrials;
  for (int expansions : {0, 3, 12}) {
    CAPTURE(expansions);
    Constellation frozen(q, seeded(3));
    frozen.refine(expansions);
    frozen.freeze();
    WalkSampler s(std::move(frozen), o);
    check_law_is_pi(q, ref, collect(s, 20000), 13);
  }
  // A fresh tree that grows while it samples (lazy refinement after every rejected trial).
  for (double mass : {0.2, 0.01}) {
    CAPTURE(mass);
    const Query qm = query_at(net_of({2, 8, 8, 1}, 1), policy2(), mass);
    Constellation refm(qm, seeded(3));
    refm.resolve();
    WalkSampler s(qm, o);
    std::vector<ActionReport> reports;
    check_law_is_pi(qm, refm, collect(s, 20000, 0, &reports), 15);
    std::int64_t restarts = 0;
    for (const ActionReport& r : reports) restarts += r.counters.restarts;
    CHECK(restarts > 0);
    CHECK(!s.constellation().summary().resolved);  // the law held before resolution, too
  }
  o.interior_draws = 1;
  CHECK_THAT(o.validate(), Catch::StartsWith("interior_draws"));
  CHECK(walk_law_from_string("exact-trials") == WalkLaw::kExactTrials);
  CHECK(to_string(WalkLaw::kAlgorithm1) == "algorithm1");
  CHECK_THROWS_AS(walk_law_from_string("x"), InvalidInput);
  CHECK_THROWS_WITH(walk_law_from_string("x"), Catch::StartsWith("unknown walk law 'x'"));
  CHECK_THROWS_WITH(walk_law_from_string("x", "--law"),
                    Catch::StartsWith("--law: unknown walk law 'x' (known: algorithm1, "));
}

TEST_CASE("one opportunistic count sets the three draw counts the law allows", "[walk]") {
  WalkOptions o;
  const WalkOptions defaults;
  CHECK(set_opportunistic_draws(o, -1).empty());
  CHECK(o.root_draws == defaults.root_draws);
  CHECK(o.frontier_draws == defaults.frontier_draws);
  CHECK(o.interior_draws == defaults.interior_draws);
  CHECK(set_opportunistic_draws(o, 3).empty());
  CHECK((o.root_draws == 3 && o.frontier_draws == 3 && o.interior_draws == 3));
  for (WalkLaw law : {WalkLaw::kExactTrials, WalkLaw::kBoundTrials}) {
    CAPTURE(to_string(law));
    WalkOptions t;
    t.law = law;
    CHECK(set_opportunistic_draws(t, 2).empty());
    CHECK((t.root_draws == 2 && t.frontier_draws == 2 && t.interior_draws == 0));
    CHECK(t.validate().empty());  // no interior draws under a trial law
  }
  WalkOptions bad;
  CHECK_THAT(set_opportunistic_draws(bad, -2),
             Catch::StartsWith("opportunistic: must be -1 (defaults) or >= 0 (got -2)"));
  CHECK(bad.root_draws == defaults.root_draws);  // nothing set
}

namespace {

struct BoundCase {
  std::vector<int> sizes;
  std::uint64_t seed;
  double mass;
};

Gaussian policy_d(int d) {
  if (d == 2) return policy2();
  Eigen::MatrixXd cov = Eigen::MatrixXd::Identity(d, d);
  for (int i = 0; i + 1 < d; ++i) cov(i, i + 1) = cov(i + 1, i) = 0.2;
  return Gaussian(Eigen::VectorXd::Constant(d, 0.1), cov);
}

WalkOptions bound_trials(int d, bool mutated = false) {
  WalkOptions o;
  o.law = WalkLaw::kBoundTrials;
  o.tree.seed = 3;
  o.tree.estimator = default_tree_estimator(d, true);
  o.mutation_retry_in_node = mutated;
  return o;
}

}  // namespace

TEST_CASE("bound trials draw from π in d = 2, 3, 5 on growing and frozen trees",
          "[walk][statistical]") {
  // docs/design.md §3.5. References: a resolved tree with the default estimator (exact-2d;
  // tilting with 20 000 samples, relative error ~1e-3, at d = 3, 5) and rejection draws;
  // check_law_is_pi makes a per-terminal chi-square and per-coordinate two-sample KS tests,
  // each with false-failure probability kAlpha = 1e-6 (≤ 2e-5 for the whole case).
  for (const BoundCase& c : {BoundCase{{2, 8, 8, 1}, 1, 0.05}, BoundCase{{3, 6, 6, 1}, 2, 0.05},
                             BoundCase{{5, 6, 6, 1}, 4, 0.1}}) {
    const int d = c.sizes[0];
    CAPTURE(d);
    const Query q = query_at(net_of(c.sizes, c.seed), policy_d(d), c.mass);
    Constellation ref(q, seeded(3));
    REQUIRE(ref.resolve().status == RefineStatus::kResolved);
    // A fresh tree that grows while it samples.
    WalkSampler grow(q, bound_trials(d));
    std::vector<ActionReport> reports;
    check_law_is_pi(q, ref, collect(grow, 20000, 0, &reports), 31);
    std::int64_t restarts = 0;
    for (const ActionReport& r : reports) restarts += r.counters.restarts;
    CHECK(restarts > 0);
    // No proposal above its node's certified bound exp(ψ*) (docs/design.md §3.5).
    CHECK(grow.bound_violations() == 0);
    // A frozen, partly built tree (2 expansions): the law is π there too.
    ConstellationOptions to = bound_trials(d).tree;
    Constellation frozen(q, to);
    frozen.refine(2);
    frozen.freeze();
    WalkSampler fz(std::move(frozen), bound_trials(d));
    check_law_is_pi(q, ref, collect(fz, 20000, 0), 33);
  }
}

TEST_CASE("bound trials: no proposal exceeds its node's tilting bound (d = 3, 5)",
          "[walk][tilting]") {
  // Every tilting-bound set-up of a refined tree (regions with up to ~15 rows, most of them
  // merged: the estimator solves no LP) must certify ψ* ≥ sup ψ(·, μ*): proposals from each
  // node's tilted proposal never weigh more, and the homotopy converges. Before the homotopy
  // skipped its failing first stages and the bound was certified, 5 of 20 000 proposals of the
  // bound-trials law case above exceeded their bound (by up to 0.58 in log), all from
  // unconverged saddle points.
  for (const BoundCase& c : {BoundCase{{3, 6, 6, 1}, 2, 0.05}, BoundCase{{3, 6, 6, 1}, 5, 0.05},
                             BoundCase{{3, 8, 8, 1}, 6, 0.02}, BoundCase{{5, 6, 6, 1}, 4, 0.1},
                             BoundCase{{5, 6, 6, 1}, 7, 0.05}}) {
    const int d = c.sizes[0];
    CAPTURE(d, c.seed);
    const Query q = query_at(net_of(c.sizes, c.seed), policy_d(d), c.mass);
    Constellation tree(q, bound_trials(d).tree);
    tree.refine(40);
    int setups = 0;
    std::int64_t proposals = 0, above = 0;
    for (NodeId id = 0; id < tree.size(); ++id) {
      const auto* s = dynamic_cast<const TiltingSetup*>(tree.node(id).warm.get());
      if (!s || s->is_empty() || s->pivots < 2) continue;
      ++setups;
      CHECK(s->solve != TiltingSolve::kNotConverged);
      RandomStream rng(c.seed, derive_stream(StreamPurpose::kTruncatedDraw, id));
      std::vector<double> y(s->pivots);
      for (int i = 0; i < 2000; ++i, ++proposals)
        above += tilting_proposal(*s, rng, y.data(), false) >
                 s->psi_star + 1e-9 * std::max(1.0, std::abs(s->psi_star));
    }
    CHECK(setups >= 10);
    CHECK(above == 0);
    CAPTURE(setups, proposals);
    // And the walk's own count over actions on a growing tree.
    WalkSampler grow(q, bound_trials(d));
    collect(grow, 3000, 100);
    CHECK(grow.bound_violations() == 0);
  }
}

TEST_CASE("bound trials: retrying inside a node after a rejected proposal is caught",
          "[walk][statistical]") {
  // The mutation keeps every proposal of a chosen node (node probability ∝ U_t N(t ∩ S)/N(t)
  // instead of N(t ∩ S)); here the tilting bounds' acceptance N(t)/U_t ranges over about
  // [0.87, 0.98] among the frozen tree's frontier nodes that hold π's mass (0.90 and 0.98 for
  // the two largest: a shift of ~2 % of the draws between them). Chi-square of the actions' counts
  // per frozen frontier node against π's probabilities of those nodes (sums of the resolved
  // reference tree's terminal probabilities under each node): the correct law passes at 1e-6,
  // the mutation must be rejected at 1e-6.
  const int d = 3;
  const Query q = query_at(net_of({3, 6, 6, 1}, 4), policy_d(3), 0.3);
  Constellation ref(q, seeded(3));
  REQUIRE(ref.resolve().status == RefineStatus::kResolved);
  auto frozen_sampler = [&](bool mutated) {
    Constellation t(q, bound_trials(d).tree);
    t.refine(6);
    t.freeze();
    WalkOptions o = bound_trials(d, mutated);
    o.root_draws = 0;  // every action from a tree trial (root draws would dilute the bias)
    return WalkSampler(std::move(t), o);
  };
  WalkSampler good = frozen_sampler(false);
  WalkSampler bad = frozen_sampler(true);
  // π per frozen frontier node: the frozen node on each reference terminal's path.
  const Constellation& ft = good.constellation();
  auto frozen_node_of = [&](const std::string& path) {
    for (std::size_t k = path.size() + 1; k-- > 0;)
      if (const NodeId id = ft.find(path.substr(0, k)); id != kNoNode) return id;
    return Constellation::root();
  };
  std::map<NodeId, double> law;
  for (const auto& [t, p] : terminal_law(ref)) law[frozen_node_of(ref.path(t))] += p;
  REQUIRE(law.size() >= 3);
  auto p_of = [&](WalkSampler& s) {
    const Eigen::MatrixXd X = collect(s, 40000);
    std::map<NodeId, int> count;
    for (Eigen::Index k = 0; k < X.cols(); ++k)
      ++count[frozen_node_of(ref.path(ref.locate(X.col(k))))];
    return chi2_test(law, count, static_cast<int>(X.cols()));
  };
  const double p_good = p_of(good);
  const double p_bad = p_of(bad);
  CAPTURE(law.size(), p_good, p_bad);
  CHECK(p_good > kAlpha);
  CHECK(p_bad < kAlpha);
}

TEST_CASE("bound trials: options and names", "[walk]") {
  CHECK(walk_law_from_string("bound-trials") == WalkLaw::kBoundTrials);
  CHECK(walk_law_names().size() == 3);
  WalkOptions o = bound_trials(3);
  o.interior_draws = 1;
  CHECK_THAT(o.validate(), Catch::StartsWith("interior_draws"));
  o.interior_draws = 0;
  o.tree.estimator = "genz";
  CHECK_THAT(o.validate(), Catch::StartsWith("tree.estimator"));
  CHECK(default_walk_sampler(2, WalkMode::kWalk) == "envelope-2d");
  CHECK(default_walk_sampler(2, WalkMode::kExact) == "exact-2d");
  CHECK(default_walk_sampler(5, WalkMode::kWalk) == "tilting");
}

TEST_CASE("bound trials in stages: stopping between trials changes no action", "[walk]") {
  // sample_until stopped before every other descent and resumed gives the actions (bits,
  // paths, counters) that sample() gives on an identical tree: the stops fall between
  // complete trials and leave the action's streams where they were.
  const Query q = query_at(net_of({2, 8, 8, 1}, 1), policy2(), 1e-3);
  WalkSampler whole(q, bound_trials(2)), staged(q, bound_trials(2));
  int stops = 0;
  for (std::uint64_t i = 0; i < 20; ++i) {
    const ActionReport a = whole.sample(i);
    bool flip = false;
    std::optional<ActionReport> b;
    while (!(b = staged.sample_until(i, [&](const SampleCounters&) { return flip = !flip; })))
      ++stops;
    REQUIRE(a.outcome == SampleOutcome::kAction);
    CHECK(b->outcome == a.outcome);
    CHECK(b->source == a.source);
    CHECK(b->action == a.action);
    CHECK(b->path == a.path);
    CHECK(b->counters.nodes_expanded == a.counters.nodes_expanded);
    CHECK(b->counters.draws == a.counters.draws);
    CHECK(b->counters.restarts == a.counters.restarts);
  }
  CHECK(stops > 20);
  WalkSampler lazy(q, WalkOptions{});
  CHECK_THROWS_AS(lazy.sample_until(0, [](const SampleCounters&) { return false; }), InvalidInput);
}

TEST_CASE("the lazy walk: every action is safe, reports are consistent", "[walk]") {
  const auto net = net_of({2, 8, 8, 1}, 1);
  for (double mass : {0.5, 1e-2, 1e-4}) {
    for (const std::string& split : split_strategy_names()) {
      CAPTURE(mass, split);
      const Query q = query_at(net, policy2(), mass);
      WalkOptions o;
      o.tree.split = split;
      o.tree.seed = 1;
      WalkSampler s(q, o);
      std::vector<ActionReport> reports;
      collect(s, 300, 0, &reports);
      std::int64_t restarts = 0;
      for (const ActionReport& r : reports) {
        restarts += r.counters.restarts;
        const NodeId v = s.constellation().find(r.path);
        REQUIRE(v != kNoNode);
        const Node& node = s.constellation().node(v);
        if (r.source == ActionSource::kSafeNode || r.source == ActionSource::kLeaf) {
          CHECK(node.status == NodeStatus::kSafe);
          CHECK((r.source == ActionSource::kLeaf) == (node.kind == NodeKind::kSafePart));
          // The density of the final descent's law: path probability × N(x)/N(v).
          CHECK(r.log_density == Approx(r.log_path_probability + q.policy.log_density(r.action) -
                                        node.mass.log_probability)
                                     .margin(1e-9));
        }
        CHECK(node.region.contains(r.action, Tolerances{1e-7, 1e-9}));
      }
      if (mass <= 1e-2) CHECK(restarts > 0);
      CHECK(s.totals().draws >= 300);
    }
  }
}

TEST_CASE("every split strategy gives the same law", "[walk][statistical]") {
  const Query q = query_at(net_of({2, 6, 5, 1}, 21), policy2(), 0.15);
  // π per activation pattern (from one resolved tree).
  Constellation ref(q);
  ref.resolve();
  std::map<std::string, double> law;
  for (NodeId t : ref.frontier())
    if (!ref.node(t).dead()) law[ref.node(t).pattern] += std::exp(ref.log_path_probability(t));
  std::map<std::string, NodeId> bin;  // chi2_test takes NodeId keys: number the patterns
  std::map<NodeId, double> prob;
  for (const auto& [pattern, p] : law) {
    const NodeId id = static_cast<NodeId>(bin.size());
    bin[pattern] = id;
    prob[id] = p;
  }
  for (const std::string& split : split_strategy_names()) {
    for (WalkMode mode : {WalkMode::kExact, WalkMode::kWalk}) {
      CAPTURE(split, to_string(mode));
      WalkOptions o;
      o.mode = mode;
      o.tree.split = split;
      WalkSampler s(q, o);
      if (mode == WalkMode::kWalk) s.constellation().resolve();  // exact weights, then walk
      const int n = 10000;
      const Eigen::MatrixXd X = collect(s, n);
      std::map<NodeId, int> count;
      for (int k = 0; k < n; ++k) {
        const auto it = bin.find(q.cost->activation_pattern(X.col(k)));
        ++count[it == bin.end() ? -1 : it->second];
      }
      const double p = chi2_test(prob, count, n);
      CAPTURE(p);
      CHECK(p > kAlpha);
    }
  }
}

TEST_CASE("no safe action exactly when none exists", "[walk]") {
  const auto net = net_of({2, 6, 4, 1}, 4);
  const Query probe = make_query(net, Eigen::VectorXd(), policy2(), std::nullopt, 0.0);
  const LeafEnumeration e = enumerate_leaves(probe.cost, probe.policy, probe.box);
  double fmin = std::numeric_limits<double>::infinity();
  for (const LeafInfo& l : e.leaves) fmin = std::min(fmin, l.cost_lower);
  const double scale = 1.0 + std::abs(fmin);
  for (WalkMode mode : {WalkMode::kWalk, WalkMode::kExact}) {
    CAPTURE(to_string(mode));
    const Query none =
        make_query(net, Eigen::VectorXd(), policy2(), std::nullopt, fmin - 1e-6 * scale);
    WalkSampler s(none, in_mode(mode));
    const ActionReport r = s.sample(0);
    CHECK(r.outcome == SampleOutcome::kNoSafeAction);
    CHECK(r.action.size() == 0);
    CHECK(s.constellation().root_dead());
    // Dense sampling agrees: no point of the box is safe.
    const Eigen::MatrixXd X = draws_on_box(none, 100000, 4);
    for (Eigen::Index k = 0; k < X.cols(); ++k)
      REQUIRE(none.cost->forward(X.col(k))[0] > none.limit);

    const Query tiny =
        make_query(net, Eigen::VectorXd(), policy2(), std::nullopt, fmin + 1e-4 * scale);
    WalkSampler t(tiny, in_mode(mode));
    for (std::uint64_t i = 0; i < 20; ++i) {
      const ActionReport a = t.sample(i);
      REQUIRE(a.outcome == SampleOutcome::kAction);
      CHECK(a.cost <= tiny.limit);
      CHECK(a.source != ActionSource::kFallback);
    }
    CHECK(t.constellation().safe_mass_interval().upper < 1e-3);
  }
}

TEST_CASE("a flat leaf a few ulps above the limit is unsafe: no safe action, no hang", "[walk]") {
  // f(x) = relu(x) + b is flat at b on x ≤ 0: its leaf's bounds straddle a limit a few ulps
  // below b, the leaf split finds no safe part, and the leaf itself becomes unsafe. The walk
  // used to continue at that dead node and loop forever (found by the verify study's full
  // tier, case f010, d = 1).
  const double b = 0.022465344107326122;
  Eigen::MatrixXd w1(1, 1), w2(1, 1);
  w1 << 1.0;
  w2 << 1.0;
  const auto net = std::make_shared<const Network>(std::vector<DenseLayer>{
      {w1, Eigen::VectorXd::Zero(1)}, {w2, Eigen::VectorXd::Constant(1, b)}});
  const Gaussian g =
      Gaussian::from_std(Eigen::VectorXd::Constant(1, -0.5), Eigen::VectorXd::Constant(1, 1.0));
  for (int ulps : {1, 4, 64}) {
    CAPTURE(ulps);
    const double C = b - ulps * std::numeric_limits<double>::epsilon() * b;
    for (WalkMode mode : {WalkMode::kWalk, WalkMode::kExact}) {
      WalkSampler s(make_query(net, Eigen::VectorXd(), g, std::nullopt, C), in_mode(mode));
      const ActionReport r = s.sample(0);
      CHECK(r.outcome == SampleOutcome::kNoSafeAction);
      CHECK(s.constellation().root_dead());
    }
  }
  // At the flat value itself the flat leaf is safe: an action, with f ≤ C.
  WalkSampler t(make_query(net, Eigen::VectorXd(), g, std::nullopt, b), WalkOptions{});
  const ActionReport a = t.sample(0);
  REQUIRE(a.outcome == SampleOutcome::kAction);
  CHECK(a.cost <= b);
}

TEST_CASE("time limit: the least-unsafe cached draw, flagged", "[walk]") {
  const Query q = query_at(net_of({2, 8, 8, 1}, 1), policy2(), 1e-3);
  WalkOptions o;
  o.time_limit_ms = 0.0;
  int fallbacks = 0;
  for (std::uint64_t i = 0; i < 10; ++i) {
    o.tree.query_id = i;  // a fresh tree per action, as in a training loop
    WalkSampler s(q, o);
    const ActionReport r = s.sample(0);
    REQUIRE(r.outcome == SampleOutcome::kAction);
    CHECK(r.cost == s.constellation().evaluate(r.action));
    if (r.source == ActionSource::kFallback) {
      ++fallbacks;
      CHECK(r.cost > q.limit);
      CHECK(std::isnan(r.log_density));
      // It is the least unsafe of the cached draws.
      const NodeId b = s.constellation().best_unsafe_node();
      REQUIRE(b != kNoNode);
      CHECK(r.cost == s.constellation().node(b).best_unsafe_cost);
      for (NodeId id = 0; id < s.constellation().size(); ++id)
        CHECK(s.constellation().node(id).best_unsafe_cost >= r.cost);
    } else {
      CHECK(r.cost <= q.limit);
    }
  }
  CHECK(fallbacks >= 5);  // 16 fallback draws at safe mass 1e-3 all fail with probability 0.98
  // Without a limit the same queries always give safe actions (Las Vegas).
  o.time_limit_ms.reset();
  WalkSampler s(q, o);
  for (std::uint64_t i = 0; i < 10; ++i) {
    const ActionReport r = s.sample(i);
    REQUIRE(r.outcome == SampleOutcome::kAction);
    CHECK(r.source != ActionSource::kFallback);
    CHECK(r.cost <= q.limit);
  }
}

TEST_CASE("time limit: it bounds the truncated sampler's draws in a node", "[walk]") {
  // f(x) = −x on [−12, 12] under N(0, 1), C = −9: the safe part [9, 12] has mass 1.1e-19, so
  // the walk reaches a safe node whose draws no accept–reject sampler can make (the rejection
  // sampler here; the tilting sampler with a loose bound alike, a fuzz finding). Its default
  // budget of 10⁸ proposals took seconds and ended with kBudget although the time limit was
  // 20 ms; now the draws stop at the limit and the action is the flagged fallback.
  Eigen::MatrixXd w(1, 1);
  w << -1.0;
  const auto net =
      std::make_shared<const Network>(std::vector<DenseLayer>{{w, Eigen::VectorXd::Zero(1)}});
  const Gaussian g(Eigen::VectorXd::Zero(1), Eigen::MatrixXd::Identity(1, 1));
  const Box box = Box::validated(Eigen::VectorXd::Constant(1, -12.0),
                                 Eigen::VectorXd::Constant(1, 12.0), "box");
  const Query q = make_query(net, Eigen::VectorXd(), g, box, -9.0);
  WalkOptions o;
  o.sampler = "rejection";
  o.time_limit_ms = 20.0;
  WalkSampler s(q, o);
  const ActionReport r = s.sample(0);
  REQUIRE(r.outcome == SampleOutcome::kAction);
  CHECK(r.source == ActionSource::kFallback);
  CHECK(r.cost > q.limit);
  CHECK(r.cost == s.constellation().evaluate(r.action));
  CHECK(r.counters.microseconds < 2e6);  // 20 ms, with room for a slow build
}

TEST_CASE("node budget and freezing are statuses", "[walk]") {
  const Query q = query_at(net_of({2, 8, 8, 1}, 1), policy2(), 1e-2);
  WalkOptions o;
  o.mode = WalkMode::kExact;
  o.tree.node_budget = 5;
  WalkSampler exact(q, o);
  CHECK(exact.sample(0).outcome == SampleOutcome::kBudget);
  CHECK(exact.sample(1).outcome == SampleOutcome::kBudget);

  o.mode = WalkMode::kWalk;
  o.root_draws = 0;
  o.tree.node_budget = 1;
  WalkSampler walk(q, o);
  CHECK(walk.sample(0).outcome == SampleOutcome::kBudget);

  o = {};
  o.freeze_after_expansions = 2;
  WalkSampler frozen(q, o);
  for (std::uint64_t i = 0; i < 50; ++i) {
    const ActionReport r = frozen.sample(i);
    REQUIRE(r.outcome == SampleOutcome::kAction);
    CHECK(r.cost <= q.limit);
  }
  CHECK(frozen.constellation().frozen());
  CHECK(frozen.constellation().expansions() == 2);
}

TEST_CASE("same seed, same actions, independent of the thread that runs a query", "[walk]") {
  const Query q = query_at(net_of({2, 8, 8, 1}, 1), policy2(), 0.05);
  auto run = [&](std::uint64_t seed, std::uint64_t query_id) {
    WalkOptions o;
    o.tree.seed = seed;
    o.tree.query_id = query_id;
    WalkSampler s(q, o);
    std::vector<ActionReport> out;
    for (std::uint64_t i = 0; i < 50; ++i) out.push_back(s.sample(i));
    return out;
  };
  auto same = [](const std::vector<ActionReport>& a, const std::vector<ActionReport>& b) {
    if (a.size() != b.size()) return false;
    for (std::size_t i = 0; i < a.size(); ++i)
      if (a[i].action != b[i].action || a[i].path != b[i].path || a[i].source != b[i].source ||
          a[i].log_density != b[i].log_density)
        return false;
    return true;
  };
  const auto a = run(1, 0);
  CHECK(same(a, run(1, 0)));
  CHECK(!same(a, run(2, 0)));
  CHECK(!same(a, run(1, 1)));
  // Four queries on two threads give what they give serially.
  std::vector<std::vector<ActionReport>> serial(4), parallel(4);
  for (int i = 0; i < 4; ++i)
    serial[static_cast<std::size_t>(i)] = run(3, static_cast<std::uint64_t>(i));
#pragma omp parallel for num_threads(2) schedule(dynamic, 1)
  for (int i = 0; i < 4; ++i)
    parallel[static_cast<std::size_t>(i)] = run(3, static_cast<std::uint64_t>(i));
  for (int i = 0; i < 4; ++i)
    CHECK(same(serial[static_cast<std::size_t>(i)], parallel[static_cast<std::size_t>(i)]));
}
