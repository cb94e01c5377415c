// Star sets: exactness of the affine map, stepReLU partitions, sign stability, full
// enumeration against the network's own evaluation, and the final split of a leaf.
#include "constellation/star.hpp"

#include <rapidcheck/catch.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "constellation/error.hpp"
#include "constellation/rng.hpp"
#include "support/helpers.hpp"

using namespace constellation;

namespace {

using constellation::test::vec;

Box cube(int d, double lo, double hi) {
  return Box::validated(Eigen::VectorXd::Constant(d, lo), Eigen::VectorXd::Constant(d, hi));
}

// Weights N(0, 1/fan_in), biases N(0, 0.3²), from a RandomStream.
Network random_net(const std::vector<int>& sizes, std::uint64_t seed) {
  RandomStream rng(seed, derive_stream(StreamPurpose::kCaseGeneration, sizes.size()));
  std::vector<DenseLayer> layers;
  for (std::size_t k = 0; k + 1 < sizes.size(); ++k) {
    DenseLayer L;
    L.weights.resize(sizes[k + 1], sizes[k]);
    for (int i = 0; i < sizes[k + 1]; ++i) {
      for (int j = 0; j < sizes[k]; ++j) L.weights(i, j) = rng.normal() / std::sqrt(sizes[k]);
    }
    L.biases = 0.3 * rng.normal_vector(sizes[k + 1]);
    layers.push_back(std::move(L));
  }
  return Network(std::move(layers));
}

// What the star's map must give at x, computed layer by layer without the star: at layer k,
// the pre-activation z_k for open neurons and ReLU(z_k) for fixed ones; at the leaf, f(x).
Eigen::VectorXd expected_map(const Network& net, const Star& s, const Eigen::VectorXd& x) {
  if (s.layer() < 0) return x;
  Eigen::VectorXd h = x;
  for (int l = 0; l < s.layer(); ++l) {
    h = (net.layer(l).weights * h + net.layer(l).biases).cwiseMax(0.0);
  }
  Eigen::VectorXd z = net.layer(s.layer()).weights * h + net.layer(s.layer()).biases;
  if (s.is_leaf(net)) return z;
  for (int j = 0; j < z.size(); ++j) {
    if (!s.is_open(j)) z[j] = std::max(z[j], 0.0);
  }
  return z;
}

// Up to n points of P by rejection from its box.
std::vector<Eigen::VectorXd> sample_in(const Polytope& P, RandomStream& rng, int n,
                                       int tries = 20000) {
  std::vector<Eigen::VectorXd> pts;
  const Box& box = P.box();
  for (int t = 0; t < tries && static_cast<int>(pts.size()) < n; ++t) {
    Eigen::VectorXd x(box.dim());
    for (int j = 0; j < box.dim(); ++j) {
      x[j] = box.lower[j] + (box.upper[j] - box.lower[j]) * rng.uniform();
    }
    if (P.contains(x, Tolerances{0.0, 0.0})) pts.push_back(x);
  }
  return pts;
}

// Stars met along random root-to-leaf paths (a random existing child at each stepReLU).
std::vector<Star> random_path_stars(const Network& net, const Box& box, const LinearOracle& oracle,
                                    RandomStream& rng, int paths) {
  std::vector<Star> stars;
  for (int p = 0; p < paths; ++p) {
    Star s = Star::root(net, box).advanced_to_split(net);
    stars.push_back(s);
    while (!s.is_leaf(net)) {
      const std::vector<int> open = s.open_neurons();
      const int j = open[rng.bits() % open.size()];
      StepReluResult r = step_relu(net, s, j, oracle);
      if (!r.active && !r.inactive) break;
      const bool take_active = r.active && (!r.inactive || rng.uniform() < 0.5);
      s = take_active ? std::move(*r.active) : std::move(*r.inactive);
      stars.push_back(s);
    }
  }
  return stars;
}

void enumerate(const Network& net, const Star& s, const LinearOracle& oracle,
               std::vector<Star>& leaves) {
  if (s.is_leaf(net)) {
    leaves.push_back(s);
    return;
  }
  const StepReluResult r = step_relu(net, s, s.open_neurons().front(), oracle);
  if (r.active) enumerate(net, *r.active, oracle, leaves);
  if (r.inactive) enumerate(net, *r.inactive, oracle, leaves);
}

// Smallest |pre-activation| of any hidden neuron at x: points closer than this to a
// boundary are skipped where "exactly one" matters.
double margin_to_boundaries(const Network& net, const Eigen::VectorXd& x) {
  return net.hidden_preactivations(x).cwiseAbs().minCoeff();
}

}  // namespace

TEST_CASE("root and advance", "[star]") {
  const Network net = random_net({2, 3, 4, 1}, 1);
  const Star root = Star::root(net, cube(2, -1, 1));
  CHECK(root.layer() == -1);
  CHECK(root.pattern() == "???????");
  CHECK(root.open_neurons().empty());
  CHECK(root.map_matrix() == Eigen::MatrixXd::Identity(2, 2));
  CHECK(root.map_offset() == Eigen::VectorXd::Zero(2));
  CHECK_FALSE(root.is_leaf(net));
  REQUIRE_THROWS_WITH(Star::root(net, cube(3, -1, 1)),
                      "star root: box has dimension 3 but the network has 2 inputs");

  const Star s0 = root.advanced_to_split(net);
  CHECK(s0.layer() == 0);
  CHECK(s0.pattern_offset() == 0);
  CHECK(s0.open_neurons() == std::vector<int>{0, 1, 2});
  CHECK(s0.map_matrix().isApprox(net.layer(0).weights));
  CHECK(s0.map_offset().isApprox(net.layer(0).biases));
  CHECK(root.advanced(net).map_matrix() == s0.map_matrix());

  // Fix all of layer 0 (random children), then the star advances to layer 1 by itself.
  const auto oracle = make_linear_oracle("auto");
  Star s = s0;
  for (int j = 0; j < 3; ++j) {
    StepReluResult r = step_relu(net, s, j, *oracle);
    REQUIRE((r.active || r.inactive));
    s = r.active ? *r.active : *r.inactive;
  }
  CHECK(s.layer() == 1);
  CHECK(s.pattern_offset() == 3);
  CHECK(s.open_neurons() == std::vector<int>{0, 1, 2, 3});
  CHECK(s.pattern().substr(0, 3).find('?') == std::string::npos);
  CHECK(s.pattern().substr(3) == "????");

  // A linear network (one dense layer): the root advances straight to a leaf.
  const Network linear = random_net({2, 1}, 2);
  const Star leaf = Star::root(linear, cube(2, 0, 1)).advanced_to_split(linear);
  CHECK(leaf.is_leaf(linear));
  CHECK(leaf.pattern().empty());
  const AffineFunction f = leaf_output(linear, leaf);
  CHECK(f(vec({0.3, 0.7})) == Approx(linear.forward(vec({0.3, 0.7}))[0]).margin(1e-14));
  REQUIRE_THROWS_WITH(leaf_output(net, s0),
                      "leaf_output: the star is at layer 0, not the last layer 2");
  REQUIRE_THROWS_WITH(leaf_output(linear, leaf, 1),
                      "leaf_output: output 1 out of range (the network has 1)");
}

TEST_CASE("stars are exact: M x + v equals the layer values", "[star][property]") {
  rc::prop("random stars of random networks", [](std::uint64_t seed) {
    RandomStream rng(seed, 30);
    const int d = 2 + static_cast<int>(rng.bits() % 3);
    const Network net = random_net({d, 4, 3, 2}, seed);
    const auto oracle = make_linear_oracle("auto");
    const std::vector<Star> stars = random_path_stars(net, cube(d, -2, 2), *oracle, rng, 2);
    for (const Star& s : stars) {
      for (const Eigen::VectorXd& x : sample_in(s.polytope(), rng, 20)) {
        const Eigen::VectorXd got = s.map_matrix() * x + s.map_offset();
        const Eigen::VectorXd want = expected_map(net, s, x);
        RC_ASSERT((got - want).cwiseAbs().maxCoeff() <= 1e-12 * (1.0 + want.cwiseAbs().maxCoeff()));
        // Fixed neurons have the sign the pattern says.
        const Eigen::VectorXd pre = net.hidden_preactivations(x);
        for (int i = 0; i < static_cast<int>(s.pattern().size()); ++i) {
          if (s.pattern()[i] == '1') RC_ASSERT(pre[i] >= -1e-9);
          if (s.pattern()[i] == '0') RC_ASSERT(pre[i] <= 1e-9);
        }
        Eigen::VectorXd lo, hi;
        s.box_ranges(lo, hi);
        RC_ASSERT(((got - lo).array() >= -1e-12).all());
        RC_ASSERT(((hi - got).array() >= -1e-12).all());
      }
    }
  });
}

TEST_CASE("stepReLU children partition the parent", "[star][property]") {
  rc::prop("random points land in exactly one child", [](std::uint64_t seed) {
    RandomStream rng(seed, 31);
    const int d = 2 + static_cast<int>(rng.bits() % 3);
    const Network net = random_net({d, 5, 4, 1}, seed + 1000);
    const auto oracle = make_linear_oracle("auto");
    const std::vector<Star> stars = random_path_stars(net, cube(d, -2, 2), *oracle, rng, 2);
    int stable = 0, split = 0;
    for (const Star& s : stars) {
      if (s.is_leaf(net)) continue;
      for (int j : s.open_neurons()) {
        const StepReluResult r = step_relu(net, s, j, *oracle);
        RC_ASSERT((r.active || r.inactive));
        RC_ASSERT(r.lp_calls == 0 || r.lp_calls == 2);
        (r.sign_stable ? stable : split) += 1;
        if (r.sign_stable) {
          RC_ASSERT(!(r.active && r.inactive));
          const Star& child = r.active ? *r.active : *r.inactive;
          RC_ASSERT(child.polytope().num_rows() == s.polytope().num_rows());
        } else {
          RC_ASSERT((r.active && r.inactive));
          RC_ASSERT(r.active->polytope().num_rows() == s.polytope().num_rows() + 1);
          RC_ASSERT(r.inactive->polytope().num_rows() == s.polytope().num_rows() + 1);
        }
        const double row_norm = s.map_matrix().row(j).norm();
        for (const Eigen::VectorXd& x : sample_in(s.polytope(), rng, 30)) {
          const double z = s.map_matrix().row(j).dot(x) + s.map_offset()[j];
          if (std::abs(z) <= 1e-7 * (1.0 + row_norm)) continue;  // on the shared face
          const bool in_active = r.active && r.active->polytope().contains(x);
          const bool in_inactive = r.inactive && r.inactive->polytope().contains(x);
          RC_ASSERT(in_active != in_inactive);
          RC_ASSERT(in_active == (z > 0.0));
        }
      }
    }
    RC_CLASSIFY(stable > 0, "some sign-stable");
    RC_CLASSIFY(split > 0, "some split");
  });
}

TEST_CASE("sign-stable neurons give one child without a new row", "[star]") {
  // Layer 0 on [−1, 1]²: n0 = x + y, n1 = x + y + 0.5, n2 = x + 3, n3 = −x − y − 0.5,
  // n4 = 2x + 2y (the hyperplane of n0 again).
  DenseLayer l0{Eigen::MatrixXd(5, 2), vec({0, 0.5, 3, -0.5, 0})};
  l0.weights << 1, 1, 1, 1, 1, 0, -1, -1, 2, 2;
  DenseLayer l1{Eigen::MatrixXd(1, 5), vec({0.1})};
  l1.weights << 1, -1, 0.5, 2, 1;
  const Network net({l0, l1});
  for (const auto& name : linear_oracle_names()) {
    CAPTURE(name);
    const auto oracle = make_linear_oracle(name);
    const Star s0 = Star::root(net, cube(2, -1, 1)).advanced_to_split(net);

    // n2 ∈ [2, 4] on the box: decided by interval arithmetic, no LP.
    StepReluResult r = step_relu(net, s0, 2, *oracle);
    CHECK(r.sign_stable);
    CHECK(r.lp_calls == 0);
    REQUIRE(r.active);
    CHECK_FALSE(r.inactive);
    CHECK(r.active->polytope().num_rows() == 0);
    CHECK(r.active->pattern() == "??1??");

    // n0 ∈ [−2, 2] on a polytope without rows: the interval is exact, both children, no LP.
    r = step_relu(net, s0, 0, *oracle);
    CHECK_FALSE(r.sign_stable);
    CHECK(r.lp_calls == 0);
    REQUIRE(r.active);
    REQUIRE(r.inactive);
    const Star pos = *r.active;    // x + y ≥ 0
    const Star neg = *r.inactive;  // x + y ≤ 0
    CHECK(pos.polytope().A().row(0).transpose() == vec({-1, -1}));
    CHECK(pos.polytope().b()[0] == 0.0);
    CHECK(neg.polytope().A().row(0).transpose() == vec({1, 1}));
    CHECK(neg.map_matrix().row(0).isZero());
    CHECK(neg.map_offset()[0] == 0.0);
    CHECK(pos.pattern() == "1????");
    CHECK(neg.pattern() == "0????");

    // On x + y ≥ 0: n1 ≥ 0.5 although its box range is [−1.5, 2.5]: the LP proves it.
    r = step_relu(net, pos, 1, *oracle);
    CHECK(r.sign_stable);
    CHECK(r.lp_calls == 2);
    REQUIRE(r.active);
    CHECK_FALSE(r.inactive);
    CHECK(r.active->polytope().num_rows() == 1);
    // ... and n3 ≤ −0.5: inactive only, row zeroed.
    r = step_relu(net, pos, 3, *oracle);
    CHECK(r.sign_stable);
    CHECK(r.lp_calls == 2);
    REQUIRE(r.inactive);
    CHECK_FALSE(r.active);
    CHECK(r.inactive->polytope().num_rows() == 1);
    CHECK(r.inactive->map_matrix().row(3).isZero());
    CHECK(r.inactive->pattern() == "1??0?");
    // ... and n4 = 2(x + y) ≥ 0 with minimum exactly 0 on the face x + y = 0: the inactive
    // side is that segment (no area), so active only.
    r = step_relu(net, pos, 4, *oracle);
    CHECK(r.sign_stable);
    REQUIRE(r.active);
    CHECK_FALSE(r.inactive);
    r = step_relu(net, neg, 4, *oracle);
    CHECK(r.sign_stable);
    REQUIRE(r.inactive);
    CHECK_FALSE(r.active);

    // On x + y ≤ 0, n1 ∈ [−1.5, 0.5]: both children.
    r = step_relu(net, neg, 1, *oracle);
    CHECK_FALSE(r.sign_stable);
    CHECK(r.lp_calls == 2);
    CHECK((r.active && r.inactive));
  }
}

TEST_CASE("full enumeration reproduces the network", "[star]") {
  struct Case {
    std::vector<int> sizes;
    const char* oracle;
  };
  const std::vector<Case> cases = {{{2, 5, 4, 1}, "polygon"},
                                   {{2, 5, 4, 1}, "glpk"},
                                   {{3, 4, 3, 1}, "glpk"},
                                   {{4, 3, 3, 1}, "auto"}};
  for (const Case& c : cases) {
    CAPTURE(c.sizes.front(), c.oracle);
    const int d = c.sizes.front();
    const Network net = random_net(c.sizes, 7 + static_cast<std::uint64_t>(d));
    const auto oracle = make_linear_oracle(c.oracle);
    const Box box = cube(d, -2, 2);
    std::vector<Star> leaves;
    enumerate(net, Star::root(net, box).advanced_to_split(net), *oracle, leaves);
    REQUIRE(leaves.size() >= 2);
    std::set<std::string> patterns;
    for (const Star& leaf : leaves) {
      CHECK(leaf.is_leaf(net));
      CHECK(leaf.pattern().find('?') == std::string::npos);
      patterns.insert(leaf.pattern());
    }
    CHECK(patterns.size() == leaves.size());  // one leaf per activation region

    RandomStream rng(99, static_cast<std::uint64_t>(d));
    int checked = 0;
    for (int k = 0; k < 3000; ++k) {
      Eigen::VectorXd x(d);
      for (int j = 0; j < d; ++j) x[j] = -2 + 4 * rng.uniform();
      if (margin_to_boundaries(net, x) < 1e-7) continue;
      int containing = 0;
      for (const Star& leaf : leaves) {
        if (!leaf.polytope().contains(x)) continue;
        ++containing;
        CHECK(leaf.pattern() == net.activation_pattern(x));
        const double fx = net.forward(x)[0];
        CHECK(std::abs(leaf_output(net, leaf)(x) - fx) <= 1e-12 * (1 + std::abs(fx)));
      }
      CHECK(containing == 1);
      ++checked;
    }
    CHECK(checked > 2900);
  }
}

TEST_CASE("the polygon and GLPK paths build the same tree", "[star]") {
  const auto glpk = make_linear_oracle("glpk");
  const auto polygon = make_linear_oracle("polygon");
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const Network net = random_net({2, 6, 5, 1}, seed);
    const Star root = Star::root(net, cube(2, -3, 3)).advanced_to_split(net);
    std::vector<Star> a, b;
    enumerate(net, root, *glpk, a);
    enumerate(net, root, *polygon, b);
    REQUIRE(a.size() == b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      CHECK(a[i].pattern() == b[i].pattern());
      CHECK(a[i].polytope().num_rows() == b[i].polytope().num_rows());
    }
  }
}

TEST_CASE("split_leaf_at_limit separates f <= C from f >= C", "[star]") {
  for (const char* name : {"polygon", "glpk"}) {
    CAPTURE(name);
    const int d = 2;
    const Network net = random_net({d, 5, 4, 1}, 17);
    const auto oracle = make_linear_oracle(name);
    std::vector<Star> leaves;
    enumerate(net, Star::root(net, cube(d, -2, 2)).advanced_to_split(net), *oracle, leaves);
    RandomStream rng(5, 5);
    int mixed = 0;
    for (const Star& leaf : leaves) {
      const std::vector<Eigen::VectorXd> pts = sample_in(leaf.polytope(), rng, 40);
      if (pts.size() < 4) continue;
      const AffineFunction f = leaf_output(net, leaf);
      std::vector<double> values;
      for (const auto& x : pts) values.push_back(f(x));
      std::sort(values.begin(), values.end());
      const double C = values[values.size() / 2];

      const LeafSplit split = split_leaf_at_limit(net, leaf, C, *oracle);
      CHECK(split.lp_calls == 2);
      REQUIRE(split.safe);
      REQUIRE(split.unsafe);
      ++mixed;
      for (const auto& x : sample_in(leaf.polytope(), rng, 100)) {
        const double fx = f(x);
        if (std::abs(fx - C) <= 1e-7) continue;  // on the cut
        CHECK(split.safe->contains(x) == (fx < C));
        CHECK(split.unsafe->contains(x) == (fx > C));
      }
      // Every point of the parts is in the leaf: the parts only add rows.
      CHECK(split.safe->num_rows() == leaf.polytope().num_rows() + 1);
      CHECK(split.unsafe->num_rows() == leaf.polytope().num_rows() + 1);

      // A limit above the maximum: all safe, P unchanged; below the minimum: all unsafe.
      const Interval range = affine_range(*oracle, leaf.polytope(), f.gradient, f.offset);
      const LeafSplit high = split_leaf_at_limit(net, leaf, range.upper + 1.0, *oracle);
      REQUIRE(high.safe);
      CHECK_FALSE(high.unsafe);
      CHECK(high.safe->num_rows() == leaf.polytope().num_rows());
      const LeafSplit low = split_leaf_at_limit(net, leaf, range.lower - 1.0, *oracle);
      CHECK_FALSE(low.safe);
      REQUIRE(low.unsafe);
      CHECK(low.unsafe->num_rows() == leaf.polytope().num_rows());
      // A limit just at the maximum keeps the safe row (the margin), with no unsafe part.
      const LeafSplit at = split_leaf_at_limit(net, leaf, range.upper, *oracle);
      REQUIRE(at.safe);
      CHECK_FALSE(at.unsafe);
    }
    CHECK(mixed >= 3);
  }
  const Network net = random_net({2, 3, 1}, 3);
  const Star leaf = Star::root(net, cube(2, -1, 1)).advanced_to_split(net);
  const auto oracle = make_linear_oracle("auto");
  REQUIRE_THROWS_AS(split_leaf_at_limit(net, leaf, 0.0, *oracle), InvalidInput);  // not a leaf
}

TEST_CASE("star: in-place fix_neuron / split_neuron make step_relu's children", "[star]") {
  const Network net = random_net({2, 4, 3, 1}, 21);
  const auto oracle = make_linear_oracle("glpk");
  const Star s = Star::root(net, cube(2, -1.0, 1.0)).advanced_to_split(net);
  const int j = s.open_neurons().front();
  const StepReluResult r = step_relu(net, s, j, *oracle);
  for (const bool active : {true, false}) {
    const std::optional<Star>& child = active ? r.active : r.inactive;
    if (!child) continue;
    Star mine = s;
    if (r.sign_stable) {
      mine.fix_neuron(j, active);
    } else {
      mine.split_neuron(j, active);
    }
    mine.advance_to_split(net);
    CHECK(mine.pattern() == child->pattern());
    CHECK(mine.layer() == child->layer());
    CHECK(mine.map_matrix() == child->map_matrix());
    CHECK(mine.map_offset() == child->map_offset());
    CHECK(mine.polytope().A() == child->polytope().A());
    CHECK(mine.polytope().b() == child->polytope().b());
  }
}

TEST_CASE("star: fix_box_stable makes the fixes of one choose + step_relu per neuron",
          "[star][property]") {
  // The reference is the loop Constellation::expand_star ran before: the first open neuron of
  // the layer whose box range has one sign (SplitStrategy::choose returns it first), through
  // step_relu, until none is left or the layer advances. Random stars: a random path of
  // splits from the root, on boxes of several widths (many, few or no box-stable neurons).
  const auto oracle = make_linear_oracle("auto");
  int compared = 0, fixed_total = 0;
  for (const std::vector<int>& sizes :
       {std::vector<int>{2, 16, 16, 1}, std::vector<int>{3, 12, 12, 1}, {2, 6, 1}}) {
    for (std::uint64_t seed = 1; seed <= 12; ++seed) {
      const Network net = random_net(sizes, 100 + seed);
      const int d = sizes.front();
      RandomStream rng(seed, derive_stream(StreamPurpose::kCaseGeneration, 0xb0c5));
      Star s = Star::root(net, cube(d, -0.2 * static_cast<double>(seed), 0.3 * seed))
                   .advanced_to_split(net);
      for (int step = 0; step < 12 && !s.is_leaf(net); ++step) {
        // Reference: one neuron at a time.
        Star ref = s;
        int ref_fixed = 0;
        const int layer = ref.layer();
        while (!ref.is_leaf(net) && ref.layer() == layer) {
          Eigen::VectorXd lo, hi;
          ref.box_ranges(lo, hi);
          int j = -1;
          for (int k : ref.open_neurons())
            if (lo[k] >= 0.0 || hi[k] <= 0.0) {
              j = k;
              break;
            }
          if (j < 0) break;
          const StepReluResult r = step_relu(net, ref, j, *oracle);
          if (r.lp_calls > 0) break;  // a rounding tie: fix_box_stable leaves it to step_relu
          REQUIRE(r.sign_stable);
          ref = r.active ? *r.active : *r.inactive;
          ++ref_fixed;
        }
        Star mine = s;
        const int fixed = mine.fix_box_stable(net, Tolerances{});
        CHECK(fixed == ref_fixed);
        CHECK(mine.pattern() == ref.pattern());
        CHECK(mine.layer() == ref.layer());
        CHECK(mine.map_matrix() == ref.map_matrix());  // bitwise
        CHECK(mine.map_offset() == ref.map_offset());
        CHECK(mine.polytope().num_rows() == ref.polytope().num_rows());
        ++compared;
        fixed_total += fixed;
        // Move on: split a random open neuron of the reference (or stop at a leaf).
        if (ref.is_leaf(net)) break;
        const std::vector<int> open = ref.open_neurons();
        const int j = open[static_cast<std::size_t>(rng.uniform() * open.size()) % open.size()];
        const StepReluResult r = step_relu(net, ref, j, *oracle);
        if (!r.active && !r.inactive) break;
        const bool take_active = r.active && (!r.inactive || rng.uniform() < 0.5);
        s = take_active ? *r.active : *r.inactive;
      }
    }
  }
  CHECK(compared > 100);
  CHECK(fixed_total >= 20);  // the comparison did exercise batch fixes (32 when written)
}

TEST_CASE("star: relu_sides + in-place fix give step_relu's one child", "[star]") {
  // The network of "sign-stable neurons give one child without a new row": on x + y ≥ 0 the
  // LP proves n1 ≥ 0.5 and n3 ≤ −0.5; n2 is settled by the box, n4 is the sliver case.
  DenseLayer l0{Eigen::MatrixXd(5, 2), vec({0, 0.5, 3, -0.5, 0})};
  l0.weights << 1, 1, 1, 1, 1, 0, -1, -1, 2, 2;
  DenseLayer l1{Eigen::MatrixXd(1, 5), vec({0.1})};
  l1.weights << 1, -1, 0.5, 2, 1;
  const Network net({l0, l1});
  for (const auto& name : linear_oracle_names()) {
    CAPTURE(name);
    const auto oracle = make_linear_oracle(name);
    const Star s0 = Star::root(net, cube(2, -1, 1)).advanced_to_split(net);
    const Star pos = *step_relu(net, s0, 0, *oracle).active;
    int one_sided = 0, by_lp = 0;
    for (int j : pos.open_neurons()) {
      CAPTURE(j);
      const ReluSides sides = relu_sides(pos, j, *oracle);
      const StepReluResult r = step_relu(net, pos, j, *oracle);
      CHECK(sides.lp_calls == r.lp_calls);
      CHECK(sides.active == r.active.has_value());
      CHECK(sides.inactive == r.inactive.has_value());
      if (sides.active == sides.inactive) continue;
      ++one_sided;
      by_lp += sides.lp_calls > 0;
      Star mine = pos;
      mine.fix_neuron(j, sides.active);
      mine.advance_to_split(net);
      const Star& child = sides.active ? *r.active : *r.inactive;
      CHECK(mine.pattern() == child.pattern());
      CHECK(mine.layer() == child.layer());
      CHECK(mine.map_matrix() == child.map_matrix());
      CHECK(mine.map_offset() == child.map_offset());
      CHECK(mine.polytope().A() == child.polytope().A());
      CHECK(mine.polytope().b() == child.polytope().b());
    }
    CHECK(one_sided == 4);  // n1, n2, n3, n4
    CHECK(by_lp >= 2);      // n1 and n3
  }
}
