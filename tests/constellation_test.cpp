#include "constellation/constellation.hpp"

#include <boost/math/special_functions/gamma.hpp>
#include <catch2/catch.hpp>
#include <cmath>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "constellation/error.hpp"
#include "constellation/query.hpp"
#include "constellation/rng.hpp"
#include "constellation/safe_mass_limit.hpp"
#include "support/helpers.hpp"

using namespace constellation;

namespace {

// A query on a small random network (d = 2) whose leaves can be enumerated.
struct TestCase {
  std::shared_ptr<const Network> net;
  Gaussian policy;
  Box box;
};

TestCase test_case(const std::vector<int>& sizes, std::uint64_t seed) {
  auto net = std::make_shared<const Network>(random_network(sizes, seed));
  Eigen::Vector2d mean(0.2, -0.1);
  Eigen::Matrix2d cov;
  cov << 1.0, 0.3, 0.3, 0.6;
  Gaussian g(mean, cov);
  const Eigen::Vector2d sd = cov.diagonal().cwiseSqrt();
  Box box = Box::validated(mean - 3.5 * sd, mean + 3.5 * sd);
  return {net, g, box};
}

// iid draws from N on the box (plain rejection), as columns.
Eigen::MatrixXd draws_on_box(const TestCase& t, int n, std::uint64_t seed) {
  RandomStream rng(seed, derive_stream(StreamPurpose::kVerify, 1));
  Eigen::MatrixXd X(2, n);
  int k = 0;
  while (k < n) {
    const Eigen::VectorXd x = t.policy.from_white(rng.normal_vector(2));
    if (t.box.contains(x)) X.col(k++) = x;
  }
  return X;
}

// The q-quantile of f under N on the box (Monte Carlo): a limit with safe mass ≈ q.
double cost_quantile(const TestCase& t, double q) {
  const Eigen::MatrixXd X = draws_on_box(t, 20000, 99);
  std::vector<double> f(static_cast<std::size_t>(X.cols()));
  for (Eigen::Index k = 0; k < X.cols(); ++k)
    f[static_cast<std::size_t>(k)] = t.net->forward(X.col(k))[0];
  std::sort(f.begin(), f.end());
  return limit_for_safe_mass(f, q, QuantileRule::kFloorRange);
}

}  // namespace

TEST_CASE("to_string of the tree's enums", "[constellation]") {
  CHECK(to_string(NodeStatus::kUnexpanded) == "unexpanded");
  CHECK(to_string(NodeStatus::kLeafSplit) == "leaf-split");
  CHECK(to_string(NodeStatus::kDead) == "dead");
  CHECK(to_string(NodeKind::kSafePart) == "safe-part");
  CHECK(to_string(ExpandStatus::kBudget) == "budget");
  CHECK(to_string(RefineStatus::kResolved) == "resolved");
  CHECK(is_dead(NodeStatus::kUnsafe));
  CHECK(!is_dead(NodeStatus::kSafe));
}

TEST_CASE("options are validated, naming the field", "[constellation]") {
  ConstellationOptions o;
  CHECK(o.validate().empty());
  o.split = "alphabetical";
  CHECK_THAT(o.validate(), Catch::StartsWith("split: unknown splitting strategy 'alphabetical'"));
  o = {};
  o.node_budget = 0;
  CHECK_THAT(o.validate(), Catch::StartsWith("node_budget"));
  o = {};
  o.bounder = "magic";
  CHECK_THAT(o.validate(), Catch::StartsWith("bounder"));
  o = {};
  o.estimator = "guess";
  CHECK_THAT(o.validate(), Catch::StartsWith("estimator"));
  o = {};
  o.output = -1;
  CHECK_THAT(o.validate(), Catch::StartsWith("output"));

  const TestCase t = test_case({2, 4, 1}, 3);
  ConstellationOptions bad_split;
  bad_split.split = "x";
  CHECK_THROWS_WITH(Constellation(t.net, t.policy, t.box, 0.0, bad_split),
                    Catch::Contains("split"));
  CHECK_THROWS_WITH(Constellation(t.net, t.policy, t.box, std::nan(""), {}),
                    Catch::Contains("limit is NaN"));
  const Box box3 = Box::validated(Eigen::Vector3d::Constant(-1), Eigen::Vector3d::Constant(1));
  CHECK_THROWS_AS(Constellation(t.net, t.policy, box3, 0.0, {}), InvalidInput);
  ConstellationOptions bad_output;
  bad_output.output = 3;
  CHECK_THROWS_WITH(Constellation(t.net, t.policy, t.box, 0.0, bad_output),
                    Catch::Contains("output"));
}

TEST_CASE("leaf probabilities sum to 1 and match activation-pattern frequencies",
          "[constellation][statistical]") {
  // False-failure probability: 1e-6 for the chi-square, ~1e-5 for all per-leaf |z| < 5.
  for (std::uint64_t seed : {2u, 4u}) {
    const TestCase t = test_case({2, 6, 4, 1}, seed);
    const LeafEnumeration e = enumerate_leaves(t.net, t.policy, t.box);
    CAPTURE(seed, e.leaves.size());
    REQUIRE(e.status == ExpandStatus::kExpanded);
    REQUIRE(e.leaves.size() >= 4);
    CHECK(std::abs(e.probability_sum - 1.0) < 1e-9);
    std::map<std::string, double> prob;
    for (const LeafInfo& l : e.leaves) {
      REQUIRE(l.pattern.size() == 10);
      CHECK(l.pattern.find('?') == std::string::npos);
      CHECK(prob.count(l.pattern) == 0);  // activation regions are convex: one leaf each
      prob[l.pattern] = l.probability;
      CHECK(l.cost_lower <= l.cost_upper);
      CHECK(std::abs(std::log(l.probability) - l.log_probability) < 1e-9);
    }
    const int n = 200000;
    const Eigen::MatrixXd X = draws_on_box(t, n, seed);
    std::map<std::string, int> count;
    int unmatched = 0;
    for (int k = 0; k < n; ++k) {
      const std::string p = t.net->activation_pattern(X.col(k));
      if (prob.count(p) == 0)
        ++unmatched;
      else
        ++count[p];
    }
    CHECK(unmatched == 0);
    double chi2 = 0.0;
    for (const auto& [p, pr] : prob) {
      const double expected = n * pr;
      const double obs = count[p];
      chi2 += (obs - expected) * (obs - expected) / expected;
      const double z = (obs - expected) / std::sqrt(expected * (1 - pr) + 1e-300);
      CAPTURE(p, pr, obs);
      CHECK(std::abs(z) < 5.0);
    }
    CAPTURE(chi2);
    CHECK(test::chi_square_upper_tail(chi2, static_cast<int>(prob.size()) - 1) > 1e-6);
  }
}

TEST_CASE("cost bounds contain f on every node's region", "[constellation]") {
  const TestCase t = test_case({2, 8, 8, 1}, 1);
  const double C = cost_quantile(t, 0.3);
  Constellation tree(t.net, t.policy, t.box, C);
  tree.resolve();
  const Eigen::MatrixXd X = draws_on_box(t, 20000, 5);
  for (Eigen::Index k = 0; k < X.cols(); ++k) {
    const double f = t.net->forward(X.col(k))[0];
    // Every node on x's path has bounds containing f(x).
    NodeId u = tree.locate(X.col(k));
    REQUIRE(u != kNoNode);
    for (; u != kNoNode; u = tree.node(u).parent) {
      const Node& n = tree.node(u);
      REQUIRE(n.cost_lower <= f);
      REQUIRE(f <= n.cost_upper);
    }
  }
  // The terminal of a safe point is safe, of an unsafe point dead (never mixed once resolved).
  for (Eigen::Index k = 0; k < 2000; ++k) {
    const NodeId u = tree.locate(X.col(k));
    const double f = t.net->forward(X.col(k))[0];
    const Node& n = tree.node(u);
    REQUIRE(n.status != NodeStatus::kUnexpanded);
    if (f < C - 1e-9) REQUIRE(n.status == NodeStatus::kSafe);
    if (f > C + 1e-9) REQUIRE(n.dead());
  }
}

TEST_CASE("safe-mass interval contains the Monte Carlo safe mass and tightens",
          "[constellation][statistical]") {
  const TestCase t = test_case({2, 8, 8, 1}, 1);
  for (double q : {0.05, 0.5}) {
    const double C = cost_quantile(t, q);
    const int n = 100000;
    const Eigen::MatrixXd X = draws_on_box(t, n, 17);
    int safe = 0;
    for (int k = 0; k < n; ++k) safe += t.net->forward(X.col(k))[0] <= C;
    const double p = static_cast<double>(safe) / n;
    const double se = std::sqrt(p * (1 - p) / n);
    Constellation tree(t.net, t.policy, t.box, C);
    SafeMassInterval prev = tree.safe_mass_interval();
    CHECK(prev.lower == 0.0);
    CHECK(prev.upper == Approx(1.0).margin(1e-12));
    for (int step = 0; step < 60; ++step) {
      const RefineResult r = tree.refine(1);
      const SafeMassInterval s = tree.safe_mass_interval();
      CAPTURE(q, step, s.lower, s.upper, p);
      // |z| < 5 on either side (false-failure probability < 1e-6).
      CHECK(s.lower <= p + 5 * se + 1e-12);
      CHECK(p - 5 * se - 1e-12 <= s.upper);
      CHECK(s.lower >= prev.lower - 1e-12);
      CHECK(s.upper <= prev.upper + 1e-12);
      prev = s;
      if (r.status == RefineStatus::kResolved) break;
    }
    tree.resolve();
    const SafeMassInterval s = tree.safe_mass_interval();
    CHECK(s.upper - s.lower < 1e-9);
    CHECK(std::abs(s.lower - p) < 5 * se);
    const ConstellationSummary sum = tree.summary();
    CHECK(sum.resolved);
    CHECK(sum.unexpanded == 0);
    CHECK(sum.frontier == sum.safe + sum.dead);
    CHECK(sum.memory_bytes > 0);
    CHECK(sum.totals.mass_calls >= sum.nodes);
  }
}

TEST_CASE("weights telescope and the known unsafe mass is what the weight lacks",
          "[constellation]") {
  const TestCase t = test_case({2, 8, 8, 1}, 1);
  Constellation tree(t.net, t.policy, t.box, cost_quantile(t, 0.2));
  tree.refine(25);
  for (NodeId id = 0; id < tree.size(); ++id) {
    const Node& n = tree.node(id);
    if (n.num_children() == 0) continue;
    double w = 0.0, u = 0.0;
    for (NodeId c : n.children) {
      if (c == kNoNode) continue;
      w += std::exp(tree.node(c).log_weight);
      u += std::exp(tree.node(c).log_known_unsafe);
    }
    if (n.dead()) {
      CHECK(n.log_weight == -std::numeric_limits<double>::infinity());
    } else {
      CHECK(std::exp(n.log_weight) == Approx(w).epsilon(1e-12));
    }
    CHECK(std::exp(n.log_known_unsafe) == Approx(u).epsilon(1e-12).margin(1e-300));
    // Exact-2d masses are additive: w = mass − known_unsafe to rounding.
    CHECK(std::exp(n.log_weight) + std::exp(n.log_known_unsafe) ==
          Approx(n.mass.probability).epsilon(1e-9));
  }
  for (NodeId id : tree.frontier())
    if (!tree.node(id).dead())
      CHECK(tree.log_path_probability(id) ==
            Approx(tree.node(id).log_weight - tree.node(0).log_weight));
}

TEST_CASE("a dead root is exactly the absence of a safe action", "[constellation]") {
  const TestCase t = test_case({2, 6, 4, 1}, 4);
  // The exact minimum of f over I from the enumerated leaves' LP bounds (widened by 1e-9).
  const LeafEnumeration e = enumerate_leaves(t.net, t.policy, t.box);
  double fmin = std::numeric_limits<double>::infinity();
  for (const LeafInfo& l : e.leaves) fmin = std::min(fmin, l.cost_lower);
  const double scale = 1.0 + std::abs(fmin);
  {
    Constellation below(t.net, t.policy, t.box, fmin - 1e-6 * scale);
    below.resolve();
    CHECK(below.root_dead());
    CHECK(below.safe_mass_interval().upper == 0.0);
    // Dense check: no sampled point is safe.
    const Eigen::MatrixXd X = draws_on_box(t, 50000, 3);
    for (Eigen::Index k = 0; k < X.cols(); ++k)
      REQUIRE(t.net->forward(X.col(k))[0] > below.limit());
  }
  {
    Constellation above(t.net, t.policy, t.box, fmin + 1e-6 * scale);
    above.resolve();
    CHECK(!above.root_dead());
    CHECK(above.safe_mass_interval().lower > 0.0);
  }
  {
    Constellation none(t.net, t.policy, t.box, -std::numeric_limits<double>::infinity());
    CHECK(none.root_dead());
    Constellation all(t.net, t.policy, t.box, std::numeric_limits<double>::infinity());
    CHECK(all.node(0).status == NodeStatus::kSafe);
    CHECK(all.safe_mass_interval().lower == 1.0);
  }
}

TEST_CASE("the node budget is a status, never a crash", "[constellation]") {
  const TestCase t = test_case({2, 8, 8, 1}, 1);
  ConstellationOptions o;
  o.node_budget = 7;
  Constellation tree(t.net, t.policy, t.box, cost_quantile(t, 0.3), o);
  const RefineResult r = tree.resolve();
  CHECK(r.status == RefineStatus::kBudget);
  CHECK(tree.size() <= 7);
  const LeafEnumeration e = enumerate_leaves(t.net, t.policy, t.box, o);
  CHECK(e.status == ExpandStatus::kBudget);
}

TEST_CASE("freezing stops expansion", "[constellation]") {
  const TestCase t = test_case({2, 8, 8, 1}, 1);
  Constellation tree(t.net, t.policy, t.box, cost_quantile(t, 0.3));
  tree.refine(3);
  tree.freeze();
  const std::int64_t n = tree.size();
  CHECK(tree.refine(10).status == RefineStatus::kFrozen);
  for (NodeId id : tree.frontier())
    if (tree.node(id).status == NodeStatus::kUnexpanded)
      CHECK(tree.expand(id).status == ExpandStatus::kFrozen);
  CHECK(tree.size() == n);
}

TEST_CASE("paths, find and locate agree", "[constellation]") {
  const TestCase t = test_case({2, 8, 8, 1}, 1);
  Constellation tree(t.net, t.policy, t.box, cost_quantile(t, 0.3));
  tree.resolve();
  for (NodeId id = 0; id < tree.size(); ++id) CHECK(tree.find(tree.path(id)) == id);
  CHECK(tree.find("x") == kNoNode);
  const Eigen::MatrixXd X = draws_on_box(t, 2000, 8);
  for (Eigen::Index k = 0; k < X.cols(); ++k) {
    const NodeId u = tree.locate(X.col(k));
    REQUIRE(u != kNoNode);
    CHECK(tree.node(u).num_children() == 0);
    CHECK(tree.node(u).region.contains(X.col(k), Tolerances{1e-7, 1e-9}));
  }
  CHECK(tree.locate(t.box.upper + Eigen::Vector2d::Constant(1.0)) == kNoNode);
}

TEST_CASE("the same tree results whatever the order of visits", "[constellation]") {
  // A random estimator (plain Monte Carlo) makes the check meaningful: masses are equal only if
  // each node's stream is keyed by the node, not by the order of estimator calls.
  const TestCase t = test_case({2, 6, 4, 1}, 2);
  ConstellationOptions o;
  o.estimator = "mc";
  o.estimator_options.samples = 2000;
  o.seed = 11;
  const double C = cost_quantile(t, 0.3);
  Constellation a(t.net, t.policy, t.box, C, o);
  a.resolve();
  Constellation b(t.net, t.policy, t.box, C, o);
  // Depth-first, always the inactive side first: a different order from a's largest-first.
  std::vector<NodeId> stack = {0};
  while (!stack.empty()) {
    const NodeId u = stack.back();
    stack.pop_back();
    while (b.node(u).status == NodeStatus::kUnexpanded) b.expand(u);
    for (NodeId c : b.node(u).children)
      if (c != kNoNode) stack.push_back(c);
  }
  REQUIRE(a.size() == b.size());
  for (NodeId id = 0; id < a.size(); ++id) {
    const NodeId j = b.find(a.path(id));
    REQUIRE(j != kNoNode);
    CHECK(a.node(id).mass.log_probability == b.node(j).mass.log_probability);
    CHECK(a.node(id).status == b.node(j).status);
  }
  o.seed = 12;
  Constellation c(t.net, t.policy, t.box, C, o);
  CHECK(c.node(0).mass.log_probability != a.node(0).mass.log_probability);
}

TEST_CASE("a tail query keeps its masses finite in log space", "[constellation]") {
  // The policy's mean far from the box: N(I) ≈ 1e-300 and below. Relative probabilities stay
  // exact and the interval is well defined.
  auto net = std::make_shared<const Network>(random_network({2, 6, 1}, 3));
  const Gaussian g = Gaussian::from_std(Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(1.0, 1.0));
  const Box box = Box::validated(Eigen::Vector2d(38.0, -1.0), Eigen::Vector2d(40.0, 1.0));
  const LeafEnumeration e = enumerate_leaves(net, g, box);
  REQUIRE(!e.leaves.empty());
  CHECK(e.summary.log_root_mass < -700.0);
  CHECK(std::isfinite(e.summary.log_root_mass));
  CHECK(std::abs(e.probability_sum - 1.0) < 1e-6);
}
