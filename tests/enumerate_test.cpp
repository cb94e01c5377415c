// Region enumeration (enumerate.hpp) against independent ground truths: every activation
// pattern of a small network tried one by one (its region is an H-polytope; d = 2 by exact
// polygon clipping, d = 3 and 5 by the Chebyshev-centre LP), and dense sampling of activation
// patterns on ACAS Xu 1-1 (a lower bound: every sampled pattern must be enumerated). Plus
// thread-count independence, the budget status and bad input.
#include "constellation/enumerate.hpp"

#include <catch2/catch.hpp>
#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "constellation/error.hpp"
#include "constellation/lp.hpp"
#include "constellation/network_io.hpp"
#include "constellation/polygon.hpp"
#include "constellation/rng.hpp"

using namespace constellation;

namespace {

Box cube(int d) {
  return Box::validated(Eigen::VectorXd::Constant(d, -1.0), Eigen::VectorXd::Constant(d, 1.0));
}

// The region of pattern `bits` (bit i: hidden neuron i in network order active) over `box`:
// z_i ≥ 0 for active neurons, z_i ≤ 0 for inactive ones, the map built layer by layer with
// the pattern's ReLUs. Independent of Star: plain matrix algebra.
Polytope pattern_region(const Network& net, const Box& box, unsigned bits) {
  const int d = net.input_size();
  Eigen::MatrixXd M = Eigen::MatrixXd::Identity(d, d);
  Eigen::VectorXd v = Eigen::VectorXd::Zero(d);
  std::vector<Eigen::VectorXd> rows;
  std::vector<double> rhs;
  int neuron = 0;
  for (int k = 0; k + 1 < net.num_layers(); ++k) {
    Eigen::MatrixXd Z = net.layer(k).weights * M;
    Eigen::VectorXd z = net.layer(k).weights * v + net.layer(k).biases;
    for (int i = 0; i < Z.rows(); ++i, ++neuron) {
      if ((bits >> neuron) & 1U) {
        rows.push_back(-Z.row(i).transpose());  // −z_i ≤ 0
        rhs.push_back(z[i]);
      } else {
        rows.push_back(Z.row(i).transpose());  // z_i ≤ 0
        rhs.push_back(-z[i]);
        Z.row(i).setZero();
        z[i] = 0.0;
      }
    }
    M = Z;
    v = z;
  }
  Eigen::MatrixXd A(static_cast<Eigen::Index>(rows.size()), d);
  Eigen::VectorXd b(static_cast<Eigen::Index>(rows.size()));
  for (std::size_t r = 0; r < rows.size(); ++r) {
    A.row(static_cast<Eigen::Index>(r)) = rows[r].transpose();
    b[static_cast<Eigen::Index>(r)] = rhs[r];
  }
  return Polytope(box, A, b);
}

std::string pattern_string(unsigned bits, int n) {
  std::string s(static_cast<std::size_t>(n), '0');
  for (int i = 0; i < n; ++i) {
    if ((bits >> i) & 1U) s[static_cast<std::size_t>(i)] = '1';
  }
  return s;
}

// Every pattern whose region has inradius > `radius` (from the Chebyshev LP, or for d = 2
// the exact polygon's area/perimeter ≥ inradius/2).
struct Truth {
  std::set<std::string> thick;     // inradius clearly above the sliver rule
  std::set<std::string> nonempty;  // any non-empty region
};

Truth brute_force(const Network& net, const Box& box) {
  const int n = net.num_hidden_neurons();
  REQUIRE(n <= 16);
  Truth t;
  for (unsigned bits = 0; bits < (1U << n); ++bits) {
    const Polytope P = pattern_region(net, box, bits);
    double lower_radius = -1.0, upper_radius = -1.0;
    if (net.input_size() == 2) {
      const PolygonShape shape = polygon_shape(P, Tolerances{0.0, 0.0});
      if (!shape.empty) {
        lower_radius = shape.area / shape.perimeter;
        upper_radius = 2.0 * lower_radius;
      }
    } else {
      const ChebyshevBall ball = chebyshev_center(P);
      REQUIRE(ball.status != LpStatus::kError);
      if (ball.status == LpStatus::kOptimal) lower_radius = upper_radius = ball.radius;
    }
    if (lower_radius > 1e-6) t.thick.insert(pattern_string(bits, n));
    if (upper_radius > 0.0) t.nonempty.insert(pattern_string(bits, n));
  }
  return t;
}

void check_against_brute_force(const Network& net, const Box& box) {
  EnumerateOptions o;
  o.collect_patterns = true;
  o.threads = 1;
  const EnumerateResult r = enumerate_regions(net, box, o);
  REQUIRE(r.status == EnumerateStatus::kComplete);
  REQUIRE(r.lp_failures == 0);
  REQUIRE(r.regions == static_cast<long>(r.patterns.size()));
  const std::set<std::string> found(r.patterns.begin(), r.patterns.end());
  REQUIRE(found.size() == r.patterns.size());  // no region twice
  const Truth t = brute_force(net, box);
  INFO("regions " << r.regions << ", thick " << t.thick.size() << ", non-empty "
                  << t.nonempty.size());
  for (const std::string& p : t.thick) CHECK(found.count(p) == 1);     // none missed
  for (const std::string& p : found) CHECK(t.nonempty.count(p) == 1);  // none empty
  // These cases have no region near the sliver rule: all three counts agree.
  CHECK(t.thick.size() == found.size());
  CHECK(t.nonempty.size() == found.size());
  // A region of a binary tree of splits: regions = splits + 1.
  CHECK(r.regions == r.splits + 1);
}

std::string acas_path() {
  return std::string(CONSTELLATION_SOURCE_DIR) +
         "/datasets/acasxu/ACASXU_run2a_1_1_batch_2000.nnet";
}

// A sub-box of ACAS Xu property 1 (raw units), small enough for a unit test.
Box acas_sub_box() {
  Eigen::VectorXd lo(5), hi(5);
  lo << 55947.691, -0.1, -0.1, 1145, 0;
  hi << 60760, 0.1, 0.1, 1200, 60;
  return Box::validated(lo, hi);
}

}  // namespace

TEST_CASE("enumerate: d = 2 regions equal exact polygon brute force over every pattern",
          "[enumerate]") {
  for (std::uint64_t seed : {1, 2, 3, 4}) {
    INFO("seed " << seed);
    check_against_brute_force(random_network({2, 6, 6, 1}, seed), cube(2));
  }
  // A box that is not [−1, 1]²: the scaling to the unit cube must not change the regions.
  Eigen::VectorXd lo(2), hi(2);
  lo << -3.0, 0.5;
  hi << 2.0, 0.75;
  check_against_brute_force(random_network({2, 8, 4, 1}, 7), Box::validated(lo, hi));
}

TEST_CASE("enumerate: d = 3 and d = 5 regions equal Chebyshev-LP brute force", "[enumerate]") {
  check_against_brute_force(random_network({3, 6, 6, 1}, 11), cube(3));
  check_against_brute_force(random_network({5, 6, 5, 2}, 12), cube(5));
  check_against_brute_force(load_network(std::string(CONSTELLATION_SOURCE_DIR) +
                                         "/datasets/networks/random_3x6x1_seed6.json"),
                            cube(3));
}

TEST_CASE("enumerate: ACAS Xu 1-1, every densely sampled pattern is enumerated", "[enumerate]") {
  const Network net = load_network(acas_path());
  const Box box = acas_sub_box();
  EnumerateOptions o;
  o.collect_patterns = true;
  const EnumerateResult r = enumerate_regions(net, box, o);
  REQUIRE(r.status == EnumerateStatus::kComplete);
  REQUIRE(r.lp_failures == 0);
  const std::set<std::string> found(r.patterns.begin(), r.patterns.end());
  RandomStream rng(2026, derive_stream(StreamPurpose::kCaseGeneration, 13));
  std::set<std::string> sampled;
  Eigen::VectorXd x(5);
  for (int i = 0; i < 20000; ++i) {
    for (int j = 0; j < 5; ++j) x[j] = box.lower[j] + (box.upper[j] - box.lower[j]) * rng.uniform();
    sampled.insert(net.activation_pattern(x));
  }
  INFO("regions " << r.regions << ", sampled patterns " << sampled.size());
  CHECK(sampled.size() > 100);
  for (const std::string& p : sampled) CHECK(found.count(p) == 1);
  CHECK(r.regions == r.splits + 1);
  CHECK(r.layers.size() == 6);
  CHECK(r.layers.back().stars == r.regions);
}

TEST_CASE("enumerate: counts do not depend on the thread count", "[enumerate]") {
  const Network net = load_network(acas_path());
  EnumerateOptions o;
  o.collect_patterns = true;
  o.frontier = 32;
  o.threads = 1;
  const EnumerateResult one = enumerate_regions(net, acas_sub_box(), o);
  o.threads = 2;
  const EnumerateResult two = enumerate_regions(net, acas_sub_box(), o);
  o.threads = 3;
  const EnumerateResult three = enumerate_regions(net, acas_sub_box(), o);
  for (const EnumerateResult* r : {&two, &three}) {
    CHECK(r->regions == one.regions);
    CHECK(r->lp_calls == one.lp_calls);
    CHECK(r->splits == one.splits);
    CHECK(r->simplex_iterations == one.simplex_iterations);
    CHECK(r->tasks == one.tasks);
    CHECK(r->patterns == one.patterns);
    for (std::size_t k = 0; k < one.layers.size(); ++k) {
      CHECK(r->layers[k].stars == one.layers[k].stars);
      CHECK(r->layers[k].lp_calls == one.layers[k].lp_calls);
    }
  }
  CHECK(two.threads == 2);
  // The prefilters change the work, not the regions.
  o.threads = 1;
  o.tighten_box = false;
  o.max_witnesses = 1;
  o.frontier = 1;
  const EnumerateResult plain = enumerate_regions(net, acas_sub_box(), o);
  CHECK(plain.patterns == one.patterns);
  CHECK(plain.lp_calls > one.lp_calls);
}

TEST_CASE("enumerate: a region budget stops with status budget", "[enumerate]") {
  EnumerateOptions o;
  o.max_regions = 5;
  o.threads = 1;
  const EnumerateResult r = enumerate_regions(random_network({2, 8, 8, 1}, 3), cube(2), o);
  CHECK(r.status == EnumerateStatus::kBudget);
  CHECK(r.regions >= 5);
  CHECK(to_string(r.status) == "budget");
  o.max_regions = 0;
  const EnumerateResult all = enumerate_regions(random_network({2, 8, 8, 1}, 3), cube(2), o);
  CHECK(all.status == EnumerateStatus::kComplete);
  CHECK(all.regions > r.regions);
}

TEST_CASE("enumerate: bad options and boxes are rejected with the field named", "[enumerate]") {
  const Network net = random_network({2, 4, 1}, 1);
  EnumerateOptions o;
  o.threads = -1;
  CHECK_THROWS_WITH(o.validate(), Catch::Contains("threads = -1"));
  o = {};
  o.frontier = 0;
  CHECK_THROWS_WITH(enumerate_regions(net, cube(2), o), Catch::Contains("frontier = 0"));
  o = {};
  o.max_witnesses = 0;
  CHECK_THROWS_WITH(o.validate(), Catch::Contains("max_witnesses"));
  o = {};
  o.max_regions = -2;
  CHECK_THROWS_WITH(o.validate(), Catch::Contains("max_regions"));
  o = {};
  o.tol.empty_radius = std::nan("");
  CHECK_THROWS_WITH(o.validate(), Catch::Contains("empty_radius"));
  CHECK_THROWS_WITH(enumerate_regions(net, cube(3)),
                    Catch::Contains("box has dimension 3 but the network has 2 inputs"));
  Box flat{Eigen::VectorXd::Zero(2), Eigen::VectorXd::Zero(2)};
  CHECK_THROWS_AS(enumerate_regions(net, flat), InvalidInput);
}
