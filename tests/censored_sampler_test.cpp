#include "constellation/censored_sampler.hpp"

#include <omp.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include "constellation/error.hpp"
#include "constellation/network_io.hpp"
#include "constellation/verify/stats.hpp"
#include "constellation/walk_sampler.hpp"

using namespace constellation;
namespace stats = constellation::verify::stats;

namespace {

const std::string kQueries = std::string(CONSTELLATION_SOURCE_DIR) + "/datasets/queries/";
const std::string kNets = std::string(CONSTELLATION_SOURCE_DIR) + "/datasets/networks/";

Query shipped(const std::string& name) { return load_query(kQueries + name); }

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

bool same_bits(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  if (a.size() != b.size()) return false;
  for (Eigen::Index i = 0; i < a.size(); ++i)
    if (!same_bits(a[i], b[i])) return false;
  return true;
}

// Everything but wall-clock time must agree bit for bit.
bool same_report(const ActionReport& a, const ActionReport& b) {
  return a.outcome == b.outcome && a.source == b.source && same_bits(a.action, b.action) &&
         same_bits(a.cost, b.cost) && a.path == b.path &&
         same_bits(a.log_path_probability, b.log_path_probability) &&
         same_bits(a.log_density, b.log_density) &&
         a.counters.nodes_expanded == b.counters.nodes_expanded &&
         a.counters.bound_calls == b.counters.bound_calls &&
         a.counters.mass_calls == b.counters.mass_calls &&
         a.counters.lp_calls == b.counters.lp_calls && a.counters.draws == b.counters.draws &&
         a.counters.restarts == b.counters.restarts && a.rejection_draws == b.rejection_draws;
}

// Two samples of actions from the same law: a two-sample KS test per coordinate (p > 1e-6
// each: false-failure probability ≤ 2e-6 for d = 2).
void check_same_law_per_coordinate(const QueryResult& a, const QueryResult& b, int d) {
  for (int i = 0; i < d; ++i) {
    std::vector<double> xa, xb;
    for (const ActionReport& x : a.actions) xa.push_back(x.action[i]);
    for (const ActionReport& x : b.actions) xb.push_back(x.action[i]);
    const auto ks = stats::ks_two_sample(xa, xb);
    CAPTURE(i, ks.p_value);
    CHECK(ks.p_value > 1e-6);
  }
}

}  // namespace

TEST_CASE("sampling mode names round-trip, unknown names are rejected", "[censored]") {
  for (const std::string& name : sampling_mode_names())
    CHECK(to_string(sampling_mode_from_string(name)) == name);
  CHECK(sampling_mode_names().size() == 5);
  CHECK_THROWS_WITH(sampling_mode_from_string("gibbs", "--mode"), Catch::Contains("--mode") &&
                                                                      Catch::Contains("gibbs") &&
                                                                      Catch::Contains("rejection"));
}

TEST_CASE("options validate() names the invalid field", "[censored]") {
  CHECK(CensoredSamplerOptions{}.validate().empty());
  auto why = [](auto mutate) {
    CensoredSamplerOptions o;
    mutate(o);
    return o.validate();
  };
  CHECK_THAT(why([](auto& o) { o.count = 0; }), Catch::StartsWith("count:"));
  CHECK_THAT(why([](auto& o) { o.time_limit_ms = -1; }), Catch::StartsWith("time_limit_ms:"));
  CHECK_THAT(why([](auto& o) { o.time_limit_ms = std::nan(""); }),
             Catch::StartsWith("time_limit_ms:"));
  CHECK_THAT(why([](auto& o) { o.walk.tree.split = "random"; }),
             Catch::StartsWith("walk.tree.split:") && Catch::Contains("widest-bound"));
  CHECK_THAT(why([](auto& o) { o.walk.tree.estimator = "magic"; }),
             Catch::StartsWith("walk.tree.estimator:") && Catch::Contains("tilting"));
  CHECK_THAT(why([](auto& o) { o.walk.tree.bounder = "zonotope"; }),
             Catch::StartsWith("walk.tree.bounder:") && Catch::Contains("deeppoly"));
  CHECK_THAT(why([](auto& o) { o.walk.sampler = "magic"; }),
             Catch::StartsWith("walk.sampler:") && Catch::Contains("tilting"));
  CHECK_THAT(why([](auto& o) { o.walk.tree.node_budget = 0; }),
             Catch::StartsWith("walk.tree.node_budget:"));
  CHECK_THAT(why([](auto& o) { o.walk.root_draws = -1; }), Catch::StartsWith("walk.root_draws:"));
  // The walk's fields set from this struct's own (one home each) are rejected when set here.
  CHECK_THAT(why([](auto& o) { o.walk.mode = WalkMode::kExact; }), Catch::StartsWith("walk.mode:"));
  CHECK_THAT(why([](auto& o) { o.walk.tree.seed = 1; }), Catch::StartsWith("walk.tree.seed:"));
  CHECK_THAT(why([](auto& o) { o.walk.tree.query_id = 1; }),
             Catch::StartsWith("walk.tree.query_id:"));
  CHECK_THAT(why([](auto& o) { o.walk.time_limit_ms = 1.0; }),
             Catch::StartsWith("walk.time_limit_ms:"));
  CHECK_THAT(why([](auto& o) { o.threads = -1; }), Catch::StartsWith("threads:"));
  CHECK_THAT(why([](auto& o) { o.max_proposals = 0; }), Catch::StartsWith("max_proposals:"));
  const Query q = shipped("small_2x4x1.json");
  CensoredSamplerOptions bad;
  bad.walk.tree.split = "random";
  CHECK_THROWS_WITH(CensoredSampler(q, bad), Catch::Contains("split"));
  CHECK_THROWS_WITH(sample_batch(std::span<const Query>(&q, 1), bad), Catch::Contains("split"));
}

TEST_CASE("mode dispatch: each mode reports its own sources and statistics", "[censored]") {
  const Query q = shipped("small_2x4x1.json");
  CensoredSamplerOptions o;
  o.count = 40;
  o.seed = 3;
  const std::set<ActionSource> walk_sources = {ActionSource::kSafeNode, ActionSource::kLeaf,
                                               ActionSource::kOpportunistic};
  for (SamplingMode mode : {SamplingMode::kWalk, SamplingMode::kExact, SamplingMode::kRejection,
                            SamplingMode::kLinear}) {
    CAPTURE(to_string(mode));
    o.mode = mode;
    const QueryResult r = sample_query(q, o);
    REQUIRE(r.actions.size() == 40);
    CHECK(r.stats.mode == mode);
    CHECK(r.stats.outcome == SampleOutcome::kAction);
    for (const ActionReport& a : r.actions) {
      REQUIRE(a.outcome == SampleOutcome::kAction);
      REQUIRE(a.action.size() == 2);
      CHECK(a.cost == q.cost->forward(a.action)[0]);
      switch (mode) {
        case SamplingMode::kWalk:
        case SamplingMode::kExact:
          CHECK(walk_sources.count(a.source) == 1);
          break;
        case SamplingMode::kRejection:
          CHECK(a.source == ActionSource::kRejection);
          break;
        case SamplingMode::kLinear:
          CHECK(a.source == ActionSource::kLinear);
          break;
        case SamplingMode::kAuto:  // not in this loop: its sources depend on k (tested below)
          FAIL_CHECK("auto is not dispatched here");
          break;
      }
    }
    const bool tree_mode = mode == SamplingMode::kWalk || mode == SamplingMode::kExact;
    CHECK(r.stats.tree.has_value() == tree_mode);
    CHECK(r.linear.size() == (mode == SamplingMode::kLinear ? 40u : 0u));
    CHECK(r.stats.linear_source.has_value() == (mode == SamplingMode::kLinear));
    if (mode == SamplingMode::kExact) {
      CHECK(r.stats.tree->resolved);
      CHECK(r.stats.tree->interval.lower == Approx(r.stats.tree->interval.upper).epsilon(1e-9));
    }
    if (!tree_mode) CHECK(r.stats.box_sampler == "truncated-coordinates");
  }
}

TEST_CASE("rejection: every action is safe and inside the box, the fraction is reported",
          "[censored][rejection]") {
  for (const char* name : {"small_2x4x1.json", "small_2x8x8x1.json", "small_3x6x1.json",
                           "small_1x5x1.json", "small_2x6x1_correlated.json"}) {
    CAPTURE(name);
    const Query q = shipped(name);
    CensoredSamplerOptions o;
    o.mode = SamplingMode::kRejection;
    o.count = 300;
    o.seed = 5;
    const QueryResult r = sample_query(q, o);
    REQUIRE(r.actions.size() == 300);
    for (const ActionReport& a : r.actions) {
      REQUIRE(a.outcome == SampleOutcome::kAction);
      CHECK(a.cost <= q.limit);
      CHECK(q.cost->forward(a.action)[0] <= q.limit);
      CHECK(q.box.contains(a.action));
      CHECK(std::isfinite(a.log_density));
    }
    CHECK(r.stats.unsafe_actions == 0);
    CHECK(r.stats.proposals >= 300);
    CHECK(r.stats.safe_proposals == 300);
    // The shipped limits are 0.3-quantiles: p̂ = 300 / proposals is binomial-ish around 0.3;
    // |p̂ − 0.3| < 0.15 fails with probability far below 1e-6 at this size.
    const double p_hat = 300.0 / static_cast<double>(r.stats.proposals);
    CHECK(std::abs(p_hat - 0.3) < 0.15);
    // The same normaliser for every action: log_density − log N(x) is constant.
    const double z0 = r.actions[0].log_density - q.policy.log_density(r.actions[0].action);
    for (const ActionReport& a : r.actions)
      CHECK(a.log_density - q.policy.log_density(a.action) == Approx(z0).epsilon(1e-12));
  }
}

TEST_CASE("rejection: correlated covariance uses proposals from N, a far box the tilting sampler",
          "[censored][rejection]") {
  const Query q = shipped("small_2x6x1_correlated.json");
  CensoredSamplerOptions o;
  o.mode = SamplingMode::kRejection;
  CHECK(CensoredSampler(q, o).stats().box_sampler == "rejection-from-N");
  // A box two standard deviations away from the mean on one axis holds little mass.
  Eigen::Matrix2d cov;
  cov << 1.0, 0.5, 0.5, 1.0;
  auto net = std::make_shared<const Network>(load_network(kNets + "random_2x6x1_seed3.json"));
  const Box far{Eigen::Vector2d(2.0, -1.0), Eigen::Vector2d(3.0, 3.0)};
  const Query fq = make_query(net, Eigen::VectorXd(0), Gaussian(Eigen::Vector2d::Zero(), cov), far,
                              1e9);  // every action safe: the draws are N restricted to the box
  o.count = 50;
  const QueryResult r = sample_query(fq, o);
  CHECK(r.stats.box_sampler == "tilting");
  REQUIRE(r.actions.size() == 50);
  for (const ActionReport& a : r.actions) CHECK(far.contains(a.action));
}

TEST_CASE("rejection: proposal budget and time limit", "[censored][rejection]") {
  const Query q = shipped("no_safe_action.json");
  CensoredSamplerOptions o;
  o.mode = SamplingMode::kRejection;
  o.count = 5;
  o.max_proposals = 2000;
  QueryResult r = sample_query(q, o);
  // Stops at the first action without an outcome; no action is invented.
  REQUIRE(r.actions.size() == 1);
  CHECK(r.actions[0].outcome == SampleOutcome::kBudget);
  CHECK(r.actions[0].action.size() == 0);
  CHECK(r.stats.outcome == SampleOutcome::kBudget);
  CHECK(r.stats.proposals == 2000);
  // With a time limit the least-unsafe draw comes back, flagged and unsafe.
  o.max_proposals = std::numeric_limits<std::int64_t>::max();
  o.time_limit_ms = 2.0;
  o.count = 1;
  r = sample_query(q, o);
  REQUIRE(r.actions.size() == 1);
  CHECK(r.actions[0].outcome == SampleOutcome::kAction);
  CHECK(r.actions[0].source == ActionSource::kFallback);
  CHECK(r.actions[0].cost > q.limit);
  CHECK(std::isnan(r.actions[0].log_density));
  CHECK(r.stats.fallbacks == 1);
  CHECK(r.stats.unsafe_actions == 1);
}

TEST_CASE("walk and exact: no safe action is proven, not guessed", "[censored]") {
  const Query q = shipped("no_safe_action.json");
  for (SamplingMode mode : {SamplingMode::kWalk, SamplingMode::kExact}) {
    CensoredSamplerOptions o;
    o.mode = mode;
    o.count = 3;
    const QueryResult r = sample_query(q, o);
    REQUIRE(r.actions.size() == 1);
    CHECK(r.actions[0].outcome == SampleOutcome::kNoSafeAction);
    CHECK(r.stats.outcome == SampleOutcome::kNoSafeAction);
    REQUIRE(r.stats.tree);
    CHECK(r.stats.tree->root_dead);
    CHECK(r.stats.tree->interval.upper == 0.0);
  }
}

TEST_CASE("walk: every non-fallback action is safe when evaluated", "[censored]") {
  for (const char* name : {"small_2x4x4x1.json", "small_2x8x8x1.json", "point_62x8x8x1_1e-2.json",
                           "small_3x6x1.json"}) {
    CAPTURE(name);
    const Query q = shipped(name);
    CensoredSamplerOptions o;
    o.count = 100;
    o.seed = 9;
    const QueryResult r = sample_query(q, o);
    REQUIRE(r.actions.size() == 100);
    for (const ActionReport& a : r.actions) {
      REQUIRE(a.outcome == SampleOutcome::kAction);
      REQUIRE(a.source != ActionSource::kFallback);
      CHECK(q.cost->forward(a.action)[0] <= q.limit);
      CHECK(std::isfinite(a.log_density));
    }
    CHECK(r.stats.unsafe_actions == 0);
    REQUIRE(r.stats.tree);
    CHECK(r.stats.tree->interval.lower <= r.stats.tree->interval.upper);
  }
}

TEST_CASE("exact and rejection agree in law (two-sample test on the action mean)", "[censored]") {
  // Both draw from π; compare the means of 1500 actions per mode per coordinate. Under the
  // null each z is ~N(0, 1): |z| < 5 fails with probability < 6e-7 per coordinate.
  const Query q = shipped("small_2x4x4x1.json");
  CensoredSamplerOptions o;
  o.count = 1500;
  o.seed = 21;
  o.mode = SamplingMode::kExact;
  const QueryResult ex = sample_query(q, o);
  o.mode = SamplingMode::kRejection;
  const QueryResult rj = sample_query(q, o);
  REQUIRE(ex.actions.size() == 1500);
  REQUIRE(rj.actions.size() == 1500);
  for (int i = 0; i < 2; ++i) {
    double m1 = 0, m2 = 0, s1 = 0, s2 = 0;
    for (int k = 0; k < 1500; ++k) {
      m1 += ex.actions[k].action[i];
      m2 += rj.actions[k].action[i];
    }
    m1 /= 1500;
    m2 /= 1500;
    for (int k = 0; k < 1500; ++k) {
      s1 += std::pow(ex.actions[k].action[i] - m1, 2);
      s2 += std::pow(rj.actions[k].action[i] - m2, 2);
    }
    const double z = (m1 - m2) / std::sqrt(s1 / 1499 / 1500 + s2 / 1499 / 1500);
    CAPTURE(i, m1, m2, z);
    CHECK(std::abs(z) < 5.0);
  }
}

TEST_CASE("auto: exact in law whichever stage serves, the path and k are reported",
          "[censored][statistical]") {
  // k = 3 rejection draws per action at safe masses 0.3 and 0.012: both stages serve. Against
  // rejection: a two-sample KS test per coordinate (p > 1e-6: false-failure probability
  // ≤ 2e-6), and the fraction served by rejection against its binomial law.
  const Query q = shipped("small_2x4x4x1.json");
  Query low = q;
  low.limit = -4.0;  // safe mass 0.012 (resolved tree)
  for (const Query* qq : std::vector<const Query*>{&q, &low}) {
    CensoredSamplerOptions o;
    o.mode = SamplingMode::kAuto;
    o.auto_rejection_draws = 3;
    o.count = 6000;
    o.seed = 5;
    const QueryResult a = sample_query(*qq, o);
    o.mode = SamplingMode::kRejection;
    o.seed = 6;
    const QueryResult r = sample_query(*qq, o);
    REQUIRE(a.actions.size() == 6000);
    int by_rejection = 0;
    for (const ActionReport& x : a.actions) {
      REQUIRE(x.outcome == SampleOutcome::kAction);
      CHECK(x.cost <= qq->limit);
      CHECK(x.rejection_draws == 3);
      by_rejection += x.source == ActionSource::kRejection;
    }
    const double p = static_cast<double>(r.stats.safe_proposals) / r.stats.proposals;
    const double served = 1.0 - std::pow(1.0 - p, 3);
    CAPTURE(p, served, by_rejection);
    CHECK(std::abs(by_rejection - 6000 * served) <
          5.0 * std::sqrt(6000 * served * (1 - served)) + 1);
    CHECK(by_rejection > 0);
    CHECK(by_rejection < 6000);
    CHECK(a.stats.tree.has_value());
    check_same_law_per_coordinate(a, r, 2);
  }
  CensoredSamplerOptions bad;
  bad.auto_rejection_draws = -3;
  CHECK_THAT(bad.validate(), Catch::StartsWith("auto_rejection_draws"));
  // censor(): the batch API, auto by default.
  const std::vector<Query> two(2, q);
  const std::vector<QueryResult> c = censor(two);
  REQUIRE(c.size() == 2);
  CHECK(c[0].stats.mode == SamplingMode::kAuto);
  CHECK(c[0].actions[0].rejection_draws >= 0);
}

TEST_CASE("auto by counted work: both stages serve, exact in law against rejection",
          "[censored][statistical]") {
  // The default rule at safe mass 3e-4 on fresh trees (a training loop's case): the first
  // rejection stage (192 draws) fails for most actions, and then rejection and tree stages
  // alternate, so both serve (about half each), rejection also after tree stages. Against
  // rejection: a two-sample KS test per coordinate (p > 1e-6: false-failure probability
  // ≤ 2e-6), and both paths well represented.
  Query q = shipped("small_2x4x4x1.json");
  q.limit = -6.0;
  CensoredSamplerOptions o;
  o.mode = SamplingMode::kAuto;
  REQUIRE(o.auto_rejection_draws == CensoredSamplerOptions::kAutoByWork);
  o.count = 2000;
  o.seed = 15;
  const QueryResult a = sample_query_fresh(q, o);
  o.mode = SamplingMode::kRejection;
  o.seed = 16;
  const QueryResult r = sample_query(q, o);
  REQUIRE(a.actions.size() == 2000);
  int by_rejection = 0, late_rejection = 0;
  for (const ActionReport& x : a.actions) {
    REQUIRE(x.outcome == SampleOutcome::kAction);
    CHECK(x.cost <= q.limit);
    by_rejection += x.source == ActionSource::kRejection;
    // Rejection serving after a tree stage ran (past the first stage's 192 draws).
    late_rejection += x.source == ActionSource::kRejection && x.rejection_draws > 192;
    if (x.source != ActionSource::kRejection) CHECK(x.rejection_draws >= 192);
  }
  CAPTURE(by_rejection, late_rejection);
  CHECK(by_rejection > 200);
  CHECK(by_rejection < 1800);
  CHECK(late_rejection > 100);
  check_same_law_per_coordinate(a, r, 2);
}

TEST_CASE("auto's safe-mass prediction: the tail fit and the share rule", "[censored]") {
  // Exponential lower tail, costs 5 − E with E ~ Exp(1): P(cost ≤ C) = exp(−(5 − C)), the
  // fit's own model, so p̂ is within sampling error of the truth. C = −2: exp(−7) = 9.1e-4.
  RandomStream rng(7, 1);
  FailedCosts e;
  for (int i = 0; i < 4000; ++i) e.add(5.0 + std::log(rng.uniform()));
  CHECK(e.n == 4000);
  const double pe = auto_predicted_safe_mass(e, -2.0);
  CAPTURE(pe);
  CHECK(pe > 9.1e-4 / 3.0);
  CHECK(pe < 9.1e-4 * 3.0);
  // A normal tail is lighter: the fit over-predicts in the median (1e-4 for a true 1e-5 with
  // 192 costs from N(0, 1), what a first stage sees; C = −4.26) and falls 10× below the truth
  // with probability 2.9 % (a simulation of 2·10⁵ batches), so more than 8 of 50 batches below
  // 1e-6 has probability 1.3e-5.
  int under = 0;
  for (int t = 0; t < 50; ++t) {
    FailedCosts c;
    for (int i = 0; i < 192; ++i) c.add(rng.normal());
    under += auto_predicted_safe_mass(c, -4.26) < 1e-6;
  }
  CHECK(under <= 8);
  // No data, or costs that do not vary.
  CHECK(auto_predicted_safe_mass(FailedCosts{}, 0.0) == 1.0);
  FailedCosts flat;
  for (int i = 0; i < 100; ++i) flat.add(2.0);
  CHECK(auto_predicted_safe_mass(flat, 1.0) == 0.0);
  CHECK(auto_predicted_safe_mass(flat, 3.0) == 8.0 / 100.0);  // C inside the costs: k/n
  // More costs than the buffer holds: the smallest are kept (the tail fit sees them).
  FailedCosts many;
  for (int i = 1000; i >= 1; --i) many.add(static_cast<double>(i));
  many.add(std::numeric_limits<double>::infinity());  // ignored
  CHECK(many.n == 1000);
  REQUIRE(many.kept_count <= many.kept.size());
  std::vector<double> kept(many.kept.begin(), many.kept.begin() + many.kept_count);
  std::sort(kept.begin(), kept.end());
  for (std::size_t i = 0; i < FailedCosts::kTail; ++i) CHECK(kept[i] == static_cast<double>(i + 1));
  // The share: trusted at d = 2 when the predicted rejection cost dwarfs the tree's prior,
  // never at d ≥ 3.
  const AutoWorkModel m2 = auto_work_model(shipped("point_62x8x8x1_1e-4.json"));
  CHECK(auto_tree_share(m2, 1e-6) == kAutoShareTrusted);
  CHECK(auto_tree_share(m2, 0.5) == kAutoTreeShare);
  CHECK(auto_tree_share(m2, 0.0) == kAutoShareTrusted);
  const AutoWorkModel m3 = auto_work_model(shipped("small_3x6x1.json"));
  CHECK(auto_tree_share(m3, 0.0) == kAutoTreeShare);
  // The law test above ("both stages serve") runs where the prediction is trusted: on its
  // query the first stage's 192 costs predict a safe mass small enough for share 8.
  Query q = shipped("small_2x4x4x1.json");
  q.limit = -6.0;
  CensoredSamplerOptions o;
  o.mode = SamplingMode::kRejection;
  o.count = 1;
  int trusted = 0;
  for (int t = 0; t < 20; ++t) {
    FailedCosts f;
    RandomStream r(100 + t, 0);
    for (int i = 0; i < 192; ++i) {
      Eigen::VectorXd x(2);
      for (int j = 0; j < 2; ++j) {
        const double sd = std::sqrt(q.policy.covariance()(j, j));
        x[j] = q.policy.mean()[j] + sd * r.normal();
      }
      const double cost = q.cost->forward(x)[0];
      if (cost > q.limit) f.add(cost);
    }
    trusted += auto_tree_share(auto_work_model(q), auto_predicted_safe_mass(f, q.limit)) ==
               kAutoShareTrusted;
  }
  CHECK(trusted >= 15);
}

TEST_CASE("auto by counted work: bit-identical for 1 and 2 threads where the tree serves",
          "[censored][batch]") {
  // Queries where the default rule's tree stages run (small safe masses, d = 2 and d = 3):
  // the schedule is a function of counted work, so the actions, their paths and the number
  // of rejection draws are the same whatever the thread count and the timing.
  std::vector<Query> queries;
  for (const char* name : {"point_62x8x8x1_1e-2.json", "point_62x8x8x1_1e-4.json",
                           "small_2x4x4x1.json", "small_3x6x1.json"})
    queries.push_back(shipped(name));
  queries[2].limit = -6.0;
  CensoredSamplerOptions o = censor_defaults();
  o.count = 6;
  o.seed = 3;
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  const std::vector<QueryResult> one = censor(queries, o);
  omp_set_num_threads(2);
  const std::vector<QueryResult> two = censor(queries, o);
  omp_set_num_threads(saved);
  int from_tree = 0;
  for (std::size_t q = 0; q < queries.size(); ++q) {
    CAPTURE(q);
    REQUIRE(one[q].actions.size() == two[q].actions.size());
    for (std::size_t i = 0; i < one[q].actions.size(); ++i) {
      CHECK(same_report(one[q].actions[i], two[q].actions[i]));
      from_tree += one[q].actions[i].source != ActionSource::kRejection;
    }
    CHECK(one[q].stats.proposals == two[q].stats.proposals);
  }
  CHECK(from_tree > 0);
}

TEST_CASE("fresh: each action on a new tree with its own streams", "[censored]") {
  const Query q = shipped("point_62x8x8x1_1e-2.json");
  CensoredSamplerOptions o;
  o.count = 4;
  o.seed = 9;
  const QueryResult f = sample_query_fresh(q, o, 10);
  REQUIRE(f.actions.size() == 4);
  for (int i = 0; i < 4; ++i) {
    CensoredSamplerOptions one = o;
    one.count = 1;
    const QueryResult s = sample_query(q, one, 10 + static_cast<std::uint64_t>(i));
    CHECK(same_bits(s.actions[0].action, f.actions[static_cast<std::size_t>(i)].action));
  }
  CHECK(f.stats.tree.has_value());
}

TEST_CASE("linear: Dalal's projection of the policy's draw, true cost reported honestly",
          "[censored][linear]") {
  const Query q = shipped("small_2x4x1.json");
  CensoredSamplerOptions o;
  o.mode = SamplingMode::kLinear;
  o.count = 400;
  o.seed = 4;
  const QueryResult r = sample_query(q, o);
  REQUIRE(r.actions.size() == 400);
  REQUIRE(r.stats.linear_source == LinearModelSource::kTangentAtMean);
  const LinearCostModel& m = *r.stats.linear_model;
  const LinearCostModel tangent = tangent_cost_model(*q.cost, q.policy.mean(), q.limit);
  CHECK(m.G == tangent.G);
  CHECK(m.c == tangent.c);
  int projected = 0, unsafe = 0;
  for (std::size_t i = 0; i < r.actions.size(); ++i) {
    const ActionReport& a = r.actions[i];
    const LinearActionDetail& d = r.linear[i];
    CHECK(q.box.contains(d.proposed));
    // a* is the closed form applied to the proposal.
    const Projection p = project_single(d.proposed, m.G.row(0).transpose(), m.c[0], m.limit[0]);
    CHECK(same_bits(a.action, p.action));
    CHECK(d.projected == p.projected());
    CHECK(d.model_cost <= q.limit + 1e-12);
    CHECK(a.cost == q.cost->forward(a.action)[0]);
    CHECK(d.proposed_cost == q.cost->forward(d.proposed)[0]);
    CHECK(a.log_density == Approx(q.policy.log_density(d.proposed) - r.stats.log_box_mass));
    projected += d.projected;
    unsafe += a.cost > q.limit;
  }
  // The limit is the 0.3-quantile: most draws need projecting, and the tangent model of a
  // nonlinear network lets some projected actions through unsafe (the seed paper's point).
  CHECK(projected > 100);
  CHECK(unsafe > 0);
  CHECK(r.stats.unsafe_actions == unsafe);
}

TEST_CASE("linear: the query's linear network is used when given, QP option agrees for k = 1",
          "[censored][linear]") {
  const Query q = shipped("point_62x8x8x1_linear.json");
  REQUIRE(q.linear_network);
  CensoredSamplerOptions o;
  o.mode = SamplingMode::kLinear;
  o.count = 50;
  const QueryResult lm = sample_query(q, o);
  CHECK(lm.stats.linear_source == LinearModelSource::kNetwork);
  const LinearCostModel expected = network_cost_model(*q.linear_network, q.state, q.limit);
  CHECK(lm.stats.linear_model->G == expected.G);
  o.projection = ProjectionMethod::kQp;
  const QueryResult qp = sample_query(q, o);
  for (std::size_t i = 0; i < lm.actions.size(); ++i)
    CHECK((lm.actions[i].action - qp.actions[i].action).norm() <
          1e-12 * (1.0 + lm.actions[i].action.norm()));
}

TEST_CASE("linear: an affine cost network is modelled exactly, so every action is safe",
          "[censored][linear]") {
  DenseLayer L;
  L.weights = Eigen::MatrixXd(1, 2);
  L.weights << 0.8, -0.6;
  L.biases = Eigen::VectorXd::Constant(1, 0.1);
  auto net = std::make_shared<const Network>(std::vector<DenseLayer>{L});
  const Query q = make_query(net, Eigen::VectorXd(0),
                             Gaussian::from_std(Eigen::Vector2d::Zero(), Eigen::Vector2d::Ones()),
                             std::nullopt, -0.5);
  CensoredSamplerOptions o;
  o.mode = SamplingMode::kLinear;
  o.count = 200;
  const QueryResult r = sample_query(q, o);
  for (std::size_t i = 0; i < r.actions.size(); ++i) {
    CHECK(r.actions[i].cost <= q.limit + 1e-12);
    if (r.linear[i].projected) CHECK(r.actions[i].cost == Approx(q.limit).margin(1e-12));
  }
}

TEST_CASE("batch: results are bit-identical for 1 and 2 threads in every mode",
          "[censored][batch]") {
  std::vector<Query> queries;
  for (const char* name : {"small_2x4x1.json", "small_2x8x8x1.json", "point_62x8x8x1_1e-2.json",
                           "small_2x6x1_correlated.json", "small_1x5x1.json", "no_safe_action.json",
                           "point_62x8x8x1_linear.json"})
    queries.push_back(shipped(name));
  for (SamplingMode mode : {SamplingMode::kWalk, SamplingMode::kExact, SamplingMode::kRejection,
                            SamplingMode::kLinear, SamplingMode::kAuto}) {
    CAPTURE(to_string(mode));
    CensoredSamplerOptions o;
    o.mode = mode;
    // auto keeps its default rule (kAutoByWork): counted work, so that the default is
    // reproducible from the seed (the online k depends on timing).
    o.count = 12;
    o.seed = 77;
    o.max_proposals = 20000;  // the no-safe-action query ends in kBudget for rejection
    const int saved = omp_get_max_threads();
    omp_set_num_threads(1);
    const std::vector<QueryResult> one = sample_batch(queries, o);
    omp_set_num_threads(2);
    const std::vector<QueryResult> two = sample_batch(queries, o);
    o.threads = 2;
    const std::vector<QueryResult> explicit_two = sample_batch(queries, o);
    omp_set_num_threads(saved);
    REQUIRE(one.size() == queries.size());
    for (std::size_t q = 0; q < queries.size(); ++q) {
      CAPTURE(q);
      REQUIRE(one[q].actions.size() == two[q].actions.size());
      REQUIRE(one[q].actions.size() == explicit_two[q].actions.size());
      for (std::size_t i = 0; i < one[q].actions.size(); ++i) {
        CHECK(same_report(one[q].actions[i], two[q].actions[i]));
        CHECK(same_report(one[q].actions[i], explicit_two[q].actions[i]));
      }
      CHECK(one[q].stats.proposals == two[q].stats.proposals);
      CHECK(one[q].stats.query_index == q);
      if (mode == SamplingMode::kAuto)
        for (const ActionReport& r : one[q].actions)
          if (r.outcome == SampleOutcome::kAction)
            CHECK(r.rejection_draws >= (r.source == ActionSource::kRejection ? 1 : 192));
    }
    // The batch equals the queries sampled one by one with their indices.
    const QueryResult single = sample_query(queries[2], o, 2);
    for (std::size_t i = 0; i < single.actions.size(); ++i)
      CHECK(same_report(single.actions[i], one[2].actions[i]));
  }
}

TEST_CASE("batch: distinct queries get distinct streams", "[censored][batch]") {
  const Query q = shipped("small_2x4x1.json");
  const std::vector<Query> same(3, q);
  CensoredSamplerOptions o;
  o.mode = SamplingMode::kRejection;
  const std::vector<QueryResult> r = sample_batch(same, o);
  CHECK(!same_bits(r[0].actions[0].action, r[1].actions[0].action));
  CHECK(!same_bits(r[1].actions[0].action, r[2].actions[0].action));
}

TEST_CASE("batch: a bad query is reported with its index after the loop", "[censored][batch]") {
  std::vector<Query> queries(3, shipped("small_2x4x1.json"));
  queries[1].limit = std::numeric_limits<double>::quiet_NaN();
  CensoredSamplerOptions o;
  o.mode = SamplingMode::kRejection;
  CHECK_THROWS_WITH(sample_batch(queries, o),
                    Catch::StartsWith("query 1:") && Catch::Contains("limit"));
}

TEST_CASE("a persistent sampler reuses its tree across draws", "[censored]") {
  const Query q = shipped("point_62x8x8x1_1e-4.json");
  CensoredSamplerOptions o;
  REQUIRE(set_opportunistic_draws(o.walk, 0).empty());
  CensoredSampler s(q, o);
  const ActionReport first = s.sample(0);
  REQUIRE(first.outcome == SampleOutcome::kAction);
  const std::int64_t nodes_after_first = s.walk()->constellation().size();
  std::int64_t later_expansions = 0;
  for (int i = 1; i < 50; ++i) {
    const ActionReport r = s.sample(static_cast<std::uint64_t>(i));
    REQUIRE(r.outcome == SampleOutcome::kAction);
    CHECK(r.cost <= q.limit);
    later_expansions += r.counters.nodes_expanded;
  }
  CHECK(nodes_after_first > 1);
  // Later draws build far less than the first one did per draw.
  CHECK(static_cast<double>(later_expansions) / 49.0 <
        static_cast<double>(first.counters.nodes_expanded));
  CHECK(s.stats().tree->nodes == s.walk()->constellation().size());
}

TEST_CASE("JSON form of a result has the contract's fields", "[censored]") {
  const Query q = shipped("small_2x4x1.json");
  CensoredSamplerOptions o;
  o.count = 2;
  const json j = query_result_json(sample_query(q, o), q.limit);
  REQUIRE(j.at("samples").size() == 2);
  for (const char* key :
       {"action", "cost", "source", "log_density", "path", "path_probability", "nodes_expanded",
        "bound_calls", "mass_calls", "lp_calls", "draws", "microseconds", "safe", "outcome"})
    CHECK(j["samples"][0].contains(key));
  CHECK(j.at("stats").contains("safe_mass"));
  CHECK(j["stats"]["safe_mass"].contains("lower"));
  o.mode = SamplingMode::kLinear;
  const json l = query_result_json(sample_query(q, o), q.limit);
  CHECK(l["stats"]["linear_model"] == "tangent-at-mean");
  CHECK(l["samples"][0].contains("model_cost"));
  CHECK(l["samples"][0].contains("proposed_action"));
}
