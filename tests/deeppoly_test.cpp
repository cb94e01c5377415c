// DeepPoly and interval bounds over stars (core/src/deeppoly.cpp): the running example of
// Singh et al. (POPL 2019, Fig. 2), soundness on thousands of random networks and stars
// (sampled points, box corners evaluated in long double), the ordering interval ⊇ deeppoly ⊇
// deeppoly-lp, exactness on leaves and affine networks, and the LP dual certificate.
#include "constellation/deeppoly.hpp"

#include <rapidcheck/catch.h>

#include <Eigen/Dense>
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <vector>

#include "constellation/bounds.hpp"
#include "constellation/error.hpp"
#include "constellation/lp.hpp"
#include "constellation/network.hpp"
#include "constellation/polygon.hpp"
#include "constellation/rng.hpp"
#include "constellation/star.hpp"

namespace constellation {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// ---------------------------------------------------------------------------------------------
// Helpers: random networks, boxes, points and stars (all from RandomStream, fixed seeds).

Network make_net(std::vector<DenseLayer> layers) { return Network(std::move(layers), "test"); }

DenseLayer dense(std::initializer_list<std::initializer_list<double>> w,
                 std::initializer_list<double> b) {
  DenseLayer L{
      MatrixXd(static_cast<Eigen::Index>(w.size()), static_cast<Eigen::Index>(w.begin()->size())),
      VectorXd(static_cast<Eigen::Index>(b.size()))};
  int i = 0;
  for (const auto& row : w) {
    int j = 0;
    for (double x : row) L.weights(i, j++) = x;
    ++i;
  }
  int k = 0;
  for (double x : b) L.biases[k++] = x;
  return L;
}

// Sizes: d inputs, `depth` hidden layers of widths in [2, max_width], `outputs` outputs.
// Weights are He-scaled normals times `scale`; biases normals times bias_scale.
Network random_net(RandomStream& rng, int d, int depth, int max_width, double scale,
                   double bias_scale, int outputs = 1) {
  std::vector<DenseLayer> layers;
  int in = d;
  for (int k = 0; k <= depth; ++k) {
    const int out = k == depth
                        ? outputs
                        : 2 + static_cast<int>(rng.bits() % static_cast<unsigned>(max_width - 1));
    DenseLayer L{MatrixXd(out, in), VectorXd(out)};
    const double sd = scale * std::sqrt(2.0 / in);
    for (int i = 0; i < out; ++i)
      for (int j = 0; j < in; ++j) L.weights(i, j) = sd * rng.normal();
    for (int i = 0; i < out; ++i) L.biases[i] = bias_scale * rng.normal();
    layers.push_back(std::move(L));
    in = out;
  }
  return make_net(std::move(layers));
}

Box random_box(RandomStream& rng, int d) {
  VectorXd lo(d), hi(d);
  for (int i = 0; i < d; ++i) {
    const double c = 4.0 * rng.uniform() - 2.0;
    const double h = 0.01 + 2.0 * rng.uniform();
    lo[i] = c - h;
    hi[i] = c + h;
  }
  return Box::validated(lo, hi);
}

VectorXd uniform_in(RandomStream& rng, const Box& box) {
  VectorXd x(box.dim());
  for (int i = 0; i < box.dim(); ++i)
    x[i] = box.lower[i] + rng.uniform() * (box.upper[i] - box.lower[i]);
  return x;
}

// Every corner of the box (d ≤ 6).
std::vector<VectorXd> corners(const Box& box) {
  const int d = box.dim();
  std::vector<VectorXd> out;
  for (int mask = 0; mask < (1 << d); ++mask) {
    VectorXd x(d);
    for (int i = 0; i < d; ++i) x[i] = (mask >> i) & 1 ? box.upper[i] : box.lower[i];
    out.push_back(x);
  }
  return out;
}

// Points of P exactly (no tolerance), by rejection from P's box; `anchor` is added if in P.
std::vector<VectorXd> sample_polytope(RandomStream& rng, const Polytope& P, int wanted,
                                      int attempts, const VectorXd* anchor = nullptr) {
  Tolerances exact;
  exact.feasibility = 0.0;
  std::vector<VectorXd> out;
  if (anchor != nullptr && P.contains(*anchor, exact)) out.push_back(*anchor);
  for (int a = 0; a < attempts && static_cast<int>(out.size()) < wanted; ++a) {
    VectorXd x = uniform_in(rng, P.box());
    if (P.contains(x, exact)) out.push_back(std::move(x));
  }
  return out;
}

// A star `splits` stepReLUs below the root, always taking the child that contains `x0` (so
// that it has volume around x0 unless x0 lies on a boundary).
Star star_towards(const Network& net, const Box& box, const VectorXd& x0, int splits,
                  const LinearOracle& oracle, RandomStream& rng) {
  Star s = Star::root(net, box).advanced_to_split(net);
  for (int i = 0; i < splits && !s.is_leaf(net); ++i) {
    const std::vector<int> open = s.open_neurons();
    REQUIRE(!open.empty());
    const int j = open[rng.bits() % open.size()];
    const double z = s.map_matrix().row(j).dot(x0) + s.map_offset()[j];
    StepReluResult r = step_relu(net, s, j, oracle);
    if (z >= 0.0 && r.active)
      s = *r.active;
    else if (z < 0.0 && r.inactive)
      s = *r.inactive;
    else if (r.active)
      s = *r.active;
    else if (r.inactive)
      s = *r.inactive;
    else
      break;  // P is empty (cannot happen with x0 in P, kept for safety of the loop)
  }
  return s;
}

struct ThreeBounds {
  OutputBounds interval, deeppoly, deeppoly_lp;
};

ThreeBounds all_methods(const Network& net, const Star& s) {
  static const auto iv = make_bounder("interval");
  static const auto dp = make_bounder("deeppoly");
  static const auto lp = make_bounder("deeppoly-lp");
  return {iv->bound(net, s), dp->bound(net, s), lp->bound(net, s)};
}

// lo ≤ y ≤ hi for every output, with the violating values in the message.
bool contains(const OutputBounds& b, const VectorXd& y) {
  for (Eigen::Index i = 0; i < y.size(); ++i)
    if (!(b.lower[i] <= y[i] && y[i] <= b.upper[i])) return false;
  return true;
}

bool nested(const OutputBounds& inner, const OutputBounds& outer) {
  for (Eigen::Index i = 0; i < inner.lower.size(); ++i)
    if (inner.lower[i] < outer.lower[i] || inner.upper[i] > outer.upper[i]) return false;
  return true;
}

// f(x) in long double (64-bit mantissa), to compare bounds against values with 11 more bits.
std::vector<long double> forward_ld(const Network& net, const VectorXd& x) {
  std::vector<long double> h(x.data(), x.data() + x.size());
  for (int k = 0; k < net.num_layers(); ++k) {
    const DenseLayer& L = net.layer(k);
    std::vector<long double> z(static_cast<size_t>(L.biases.size()));
    for (Eigen::Index i = 0; i < L.weights.rows(); ++i) {
      long double acc = L.biases[i];
      for (Eigen::Index j = 0; j < L.weights.cols(); ++j)
        acc += static_cast<long double>(L.weights(i, j)) * h[static_cast<size_t>(j)];
      z[static_cast<size_t>(i)] = k + 1 < net.num_layers() ? std::max(acc, 0.0L) : acc;
    }
    h = std::move(z);
  }
  return h;
}

constexpr double kScales[] = {0.25, 1.0, 4.0};  // He scaling times these: contracting to expanding

// ---------------------------------------------------------------------------------------------
// The running example of Singh et al. 2019, Fig. 2: x1, x2 ∈ [−1, 1]; x3 = x1 + x2,
// x4 = x1 − x2; x5,6 = ReLU(x3,4); x7 = x5 + x6, x8 = x5 − x6; x9,10 = ReLU(x7,8);
// x11 = x9 + x10 + 1, x12 = x10. The paper's published DeepPoly bounds: x3, x4 ∈ [−2, 2],
// x7 ∈ [0, 3], x8 ∈ [−2, 2], x11 ∈ [1, 5.5], x12 ∈ [0, 2] (and x11 − x12 > 0 is proven).

Network paper_network(bool difference_output = false) {
  std::vector<DenseLayer> layers{dense({{1, 1}, {1, -1}}, {0, 0}),
                                 dense({{1, 1}, {1, -1}}, {0, 0})};
  if (difference_output)
    layers.push_back(dense({{1, 0}}, {1}));  // x11 − x12 = x9 + 1
  else
    layers.push_back(dense({{1, 1}, {0, 1}}, {1, 0}));
  return make_net(std::move(layers));
}

Box unit_square() {
  return Box::validated(VectorXd::Constant(2, -1.0), VectorXd::Constant(2, 1.0));
}

// Published number, reached from the outside within `slack` (bounds are widened outward).
void check_lower(double got, double published, double slack = 1e-9) {
  CHECK(got <= published);
  CHECK(got >= published - slack);
}
void check_upper(double got, double published, double slack = 1e-9) {
  CHECK(got >= published);
  CHECK(got <= published + slack);
}

TEST_CASE("DeepPoly reproduces the running example of Singh et al. 2019 (Fig. 2)", "[deeppoly]") {
  const Network net = paper_network();
  const Star root = Star::root(net, unit_square()).advanced_to_split(net);
  DeepPolyBounder dp(DeepPolyOptions{});
  LayerBoundsTrace trace;
  const OutputBounds b = dp.bound_traced(net, root, &trace);
  REQUIRE(trace.first_layer == 0);
  REQUIRE(trace.lower.size() == 3);
  // x3, x4 (the star's current layer, exact box ranges).
  check_lower(trace.lower[0][0], -2);
  check_upper(trace.upper[0][0], 2);
  check_lower(trace.lower[0][1], -2);
  check_upper(trace.upper[0][1], 2);
  // x7 ∈ [0, 3] (interval alone gives [0, 4]), x8 ∈ [−2, 2].
  check_lower(trace.lower[1][0], 0);
  check_upper(trace.upper[1][0], 3);
  check_lower(trace.lower[1][1], -2);
  check_upper(trace.upper[1][1], 2);
  // x11 ∈ [1, 5.5], x12 ∈ [0, 2].
  check_lower(b.lower[0], 1);
  check_upper(b.upper[0], 5.5);
  check_lower(b.lower[1], 0);
  check_upper(b.upper[1], 2);
  CHECK(b.lp_calls == 0);

  SECTION("interval arithmetic gives x7 ∈ [0, 4] and x11 ∈ [1, 7]") {
    const OutputBounds iv = make_bounder("interval")->bound(net, root);
    check_lower(iv.lower[0], 1);
    check_upper(iv.upper[0], 7);
    check_lower(iv.lower[1], 0);
    check_upper(iv.upper[1], 2);
  }
  SECTION("x11 − x12 > 0 is proven (the paper's property)") {
    const Network diff = paper_network(true);
    const OutputBounds d = bound_over_box(diff, unit_square(), dp);
    check_lower(d.lower[0], 1);
    CHECK(d.lower[0] > 0.0);
  }
  SECTION("deeppoly-lp equals deeppoly on the root (P is the box: no LP is needed)") {
    const OutputBounds lp = make_bounder("deeppoly-lp")->bound(net, root);
    CHECK(lp.lp_calls == 0);
    CHECK(lp.lower == b.lower);
    CHECK(lp.upper == b.upper);
  }
}

TEST_CASE("DeepPoly relaxation: the area heuristic picks λ = 1 exactly when u > −l", "[deeppoly]") {
  // h = ReLU(x) is the unstable neuron; p = ReLU(x + 10) = x + 10 is stably active on the
  // boxes used, so y = h − 0.9 p + 9 = h − 0.9 x. Its DeepPoly lower bound is min (λ − 0.9) x:
  // λ = 1 gives 0.1 l, λ = 0 gives −0.9 u (which interval arithmetic also gives).
  const Network net = make_net({dense({{1}, {1}}, {0, 10}), dense({{1, -0.9}}, {9})});
  DeepPolyBounder dp(DeepPolyOptions{});
  const auto iv = make_bounder("interval");
  SECTION("u = 3 > 1 = −l: λ = 1, lower bound 0.1 · (−1), tighter than interval's −2.7") {
    const Box box = Box::validated(VectorXd::Constant(1, -1.0), VectorXd::Constant(1, 3.0));
    check_lower(bound_over_box(net, box, dp).lower[0], -0.1);
    check_lower(bound_over_box(net, box, *iv).lower[0], -2.7);
  }
  SECTION("u = 1 < 3 = −l: λ = 0 although λ = 1 would give −0.3 here: the bound is −0.9") {
    const Box box = Box::validated(VectorXd::Constant(1, -3.0), VectorXd::Constant(1, 1.0));
    check_lower(bound_over_box(net, box, dp).lower[0], -0.9);
  }
}

// ---------------------------------------------------------------------------------------------
// Soundness and ordering on random networks.

TEST_CASE("bounds contain every sampled output over thousands of random networks (root stars)",
          "[deeppoly][soundness]") {
  RandomStream rng(20261213, derive_stream(StreamPurpose::kGeneric, 101));
  int cases = 0, unstable_cases = 0, strictly_tighter = 0;
  for (int rep = 0; rep < 3000; ++rep) {
    const int d = 1 + static_cast<int>(rng.bits() % 4);
    const int depth = 1 + static_cast<int>(rng.bits() % 3);
    const int max_width = 2 + static_cast<int>(rng.bits() % 31);
    const double scale = kScales[rep % 3];
    const double bias_scale = rep % 2 == 0 ? 0.1 : 1.0;
    const int outputs = 1 + static_cast<int>(rng.bits() % 2);
    const Network net = random_net(rng, d, depth, max_width, scale, bias_scale, outputs);
    const Box box = random_box(rng, d);
    const Star root = Star::root(net, box).advanced_to_split(net);
    const ThreeBounds b = all_methods(net, root);
    INFO("rep " << rep << " d " << d << " depth " << depth << " scale " << scale);
    REQUIRE(nested(b.deeppoly, b.interval));
    REQUIRE(nested(b.deeppoly_lp, b.deeppoly));
    if (b.deeppoly.upper[0] < b.interval.upper[0]) ++strictly_tighter;
    std::vector<VectorXd> points = corners(box);
    for (int i = 0; i < 48; ++i) points.push_back(uniform_in(rng, box));
    for (const VectorXd& x : points) {
      const VectorXd y = net.forward(x);
      INFO("x = " << x.transpose() << " f(x) = " << y.transpose() << " deeppoly ["
                  << b.deeppoly.lower.transpose() << "] [" << b.deeppoly.upper.transpose() << "]");
      REQUIRE(contains(b.interval, y));
      REQUIRE(contains(b.deeppoly, y));
      REQUIRE(contains(b.deeppoly_lp, y));
    }
    ++cases;
    if (b.deeppoly.upper[0] - b.deeppoly.lower[0] > 0) ++unstable_cases;
  }
  CHECK(cases == 3000);
  // DeepPoly must actually be tighter than interval on a good share of these networks
  // (otherwise the nesting above would be vacuous).
  CHECK(strictly_tighter > 1000);
}

TEST_CASE("bounds contain every sampled output over stars a few stepReLU splits deep",
          "[deeppoly][soundness]") {
  RandomStream rng(20261213, derive_stream(StreamPurpose::kGeneric, 102));
  const auto oracle = make_linear_oracle("auto");
  int with_rows = 0, lp_tighter = 0, points_checked = 0;
  for (int rep = 0; rep < 600; ++rep) {
    const int d = 1 + static_cast<int>(rng.bits() % 3);
    const int depth = 1 + static_cast<int>(rng.bits() % 3);
    const int max_width = 2 + static_cast<int>(rng.bits() % 15);
    const double scale = kScales[rep % 3];
    const Network net = random_net(rng, d, depth, max_width, scale, 0.3);
    const Box box = random_box(rng, d);
    const VectorXd x0 = uniform_in(rng, box);
    const int splits = 1 + static_cast<int>(rng.bits() % 6);
    const Star s = star_towards(net, box, x0, splits, *oracle, rng);
    const ThreeBounds b = all_methods(net, s);
    INFO("rep " << rep << " d " << d << " layer " << s.layer() << " rows "
                << s.polytope().num_rows());
    REQUIRE(nested(b.deeppoly, b.interval));
    REQUIRE(nested(b.deeppoly_lp, b.deeppoly));
    if (s.polytope().num_rows() > 0) ++with_rows;
    if (b.deeppoly_lp.upper[0] < b.deeppoly.upper[0] ||
        b.deeppoly_lp.lower[0] > b.deeppoly.lower[0])
      ++lp_tighter;
    const std::vector<VectorXd> points = sample_polytope(rng, s.polytope(), 40, 4000, &x0);
    for (const VectorXd& x : points) {
      const VectorXd y = net.forward(x);
      INFO("x = " << x.transpose() << " f(x) = " << y.transpose());
      REQUIRE(contains(b.interval, y));
      REQUIRE(contains(b.deeppoly, y));
      REQUIRE(contains(b.deeppoly_lp, y));
    }
    points_checked += static_cast<int>(points.size());
  }
  CHECK(with_rows > 300);
  CHECK(lp_tighter > 100);  // LP concretisation matters on stars with rows
  CHECK(points_checked > 10000);
}

TEST_CASE("bounds at the box corners hold against long-double evaluation (the margin is there)",
          "[deeppoly][rounding]") {
  // Affine networks (no hidden layer) and networks whose ReLUs are all stably active: there
  // DeepPoly is exact in real arithmetic, the extremes sit at box corners, and only the outward
  // margin keeps the double-precision bounds above the true values (compared in long double,
  // 11 more bits). The bounds must also stay tight: within 1e-10 of the magnitude.
  RandomStream rng(20261213, derive_stream(StreamPurpose::kGeneric, 103));
  const auto dp = make_bounder("deeppoly");
  const auto lp = make_bounder("deeppoly-lp");
  long double worst_gap = 0;
  for (int rep = 0; rep < 2000; ++rep) {
    const int d = 1 + static_cast<int>(rng.bits() % 5);
    const bool affine = rep % 2 == 0;
    std::vector<DenseLayer> layers;
    Box box = random_box(rng, d);
    if (affine) {
      const int out = 1 + static_cast<int>(rng.bits() % 3);
      DenseLayer L{MatrixXd(out, d), VectorXd(out)};
      for (int i = 0; i < out; ++i) {
        for (int j = 0; j < d; ++j)
          L.weights(i, j) = std::pow(10.0, 3 * rng.uniform() - 1.5) * rng.normal();
        L.biases[i] = 10.0 * rng.normal();
      }
      layers.push_back(std::move(L));
    } else {
      // Positive inputs, positive weights and biases in the hidden layer: every ReLU is active.
      box = Box::validated(box.lower.array() + 5.0, box.upper.array() + 5.0);  // lower ≥ 0.99
      const int h = 2 + static_cast<int>(rng.bits() % 8);
      DenseLayer L0{MatrixXd(h, d), VectorXd(h)};
      for (int i = 0; i < h; ++i) {
        for (int j = 0; j < d; ++j) L0.weights(i, j) = rng.uniform();
        L0.biases[i] = rng.uniform();
      }
      DenseLayer L1{MatrixXd(1, h), VectorXd(1)};
      for (int j = 0; j < h; ++j) L1.weights(0, j) = rng.normal();
      L1.biases[0] = rng.normal();
      layers.push_back(std::move(L0));
      layers.push_back(std::move(L1));
    }
    const Network net = make_net(std::move(layers));
    const OutputBounds b = bound_over_box(net, box, *dp);
    const OutputBounds bl = bound_over_box(net, box, *lp);
    for (Eigen::Index o = 0; o < b.lower.size(); ++o) {
      long double lo = std::numeric_limits<long double>::infinity();
      long double hi = -lo;
      for (const VectorXd& x : corners(box)) {
        const long double y = forward_ld(net, x)[static_cast<size_t>(o)];
        lo = std::min(lo, y);
        hi = std::max(hi, y);
      }
      INFO("rep " << rep << " output " << o);
      REQUIRE(static_cast<long double>(b.lower[o]) <= lo);
      REQUIRE(static_cast<long double>(b.upper[o]) >= hi);
      REQUIRE(static_cast<long double>(bl.lower[o]) <= lo);
      REQUIRE(static_cast<long double>(bl.upper[o]) >= hi);
      const long double scale = 1 + std::max(std::abs(lo), std::abs(hi));
      worst_gap = std::max({worst_gap, (lo - b.lower[o]) / scale, (b.upper[o] - hi) / scale});
    }
  }
  CHECK(worst_gap < 1e-9L);
}

TEST_CASE("DeepPoly is exact when every ReLU is stable, interval is not", "[deeppoly]") {
  // Hidden layer active everywhere on the box, output weights of mixed signs: back-substitution
  // composes the affine maps exactly, interval arithmetic loses the cancellation.
  const Network net = make_net({dense({{1, 2}, {2, 1}}, {1, 1}), dense({{1, -1}}, {0})});
  const Box box = Box::validated(VectorXd::Constant(2, 0.0), VectorXd::Constant(2, 1.0));
  // f = (x1 + 2 x2 + 1) − (2 x1 + x2 + 1) = x2 − x1 ∈ [−1, 1].
  const OutputBounds dp = bound_over_box(net, box, *make_bounder("deeppoly"));
  check_lower(dp.lower[0], -1.0);
  check_upper(dp.upper[0], 1.0);
  const OutputBounds iv = bound_over_box(net, box, *make_bounder("interval"));
  CHECK(iv.lower[0] < -2.9);  // [1, 4] − [1, 4] = [−3, 3]
  CHECK(iv.upper[0] > 2.9);
}

TEST_CASE("leaf stars: deeppoly-lp gives the exact range over the polytope", "[deeppoly][leaf]") {
  RandomStream rng(20261213, derive_stream(StreamPurpose::kGeneric, 104));
  const auto oracle = make_linear_oracle("auto");
  const auto lp = make_bounder("deeppoly-lp");
  const auto dp = make_bounder("deeppoly");
  int leaves = 0;
  for (int rep = 0; rep < 300; ++rep) {
    const Network net = random_net(rng, 2, 1 + static_cast<int>(rng.bits() % 2), 6, 1.0, 0.5);
    const Box box = random_box(rng, 2);
    const VectorXd x0 = uniform_in(rng, box);
    const Star leaf = star_towards(net, box, x0, 1000, *oracle, rng);
    REQUIRE(leaf.is_leaf(net));
    const AffineFunction f = leaf_output(net, leaf);
    const Polygon poly = polygon_vertices(leaf.polytope());
    if (poly.empty()) continue;
    double fmin = std::numeric_limits<double>::infinity(), fmax = -fmin;
    for (const Eigen::Vector2d& p : poly) {
      fmin = std::min(fmin, f(p));
      fmax = std::max(fmax, f(p));
    }
    const OutputBounds b = lp->bound(net, leaf);
    const double scale = 1.0 + f.gradient.cwiseAbs().sum() * 5.0 + std::abs(f.offset);
    INFO("rep " << rep << " [" << fmin << ", " << fmax << "] vs [" << b.lower[0] << ", "
                << b.upper[0] << "]");
    // Exact up to the polygon's own vertex accuracy (the oracle merges vertices closer than
    // 1e-12 of the box) and the outward margin.
    CHECK(std::abs(b.lower[0] - fmin) <= 1e-9 * scale);
    CHECK(std::abs(b.upper[0] - fmax) <= 1e-9 * scale);
    // deeppoly at a leaf is the exact range of the affine map over the box.
    const OutputBounds bb = dp->bound(net, leaf);
    double bmin = std::numeric_limits<double>::infinity(), bmax = -bmin;
    for (const VectorXd& c : corners(leaf.polytope().box())) {
      bmin = std::min(bmin, f(c));
      bmax = std::max(bmax, f(c));
    }
    CHECK(bb.lower[0] <= bmin);
    CHECK(bb.upper[0] >= bmax);
    CHECK(bmin - bb.lower[0] <= 1e-10 * scale);
    CHECK(bb.upper[0] - bmax <= 1e-10 * scale);
    for (const VectorXd& x : sample_polytope(rng, leaf.polytope(), 30, 3000, &x0)) {
      const double y = net.forward(x)[0];
      REQUIRE(b.lower[0] <= y);
      REQUIRE(y <= b.upper[0]);
    }
    ++leaves;
  }
  CHECK(leaves > 250);
}

TEST_CASE("bounds do not depend on scratch state left by other calls", "[deeppoly]") {
  // The scratch space is reused across calls of different shapes: results must be identical.
  RandomStream rng(20261213, derive_stream(StreamPurpose::kGeneric, 105));
  const Network a = random_net(rng, 2, 2, 20, 1.0, 0.1);
  const Network b = random_net(rng, 3, 3, 9, 4.0, 1.0, 2);
  const Box ba = random_box(rng, 2);
  const Box bb = random_box(rng, 3);
  const auto dp = make_bounder("deeppoly");
  const OutputBounds first = bound_over_box(a, ba, *dp);
  bound_over_box(b, bb, *dp);
  const OutputBounds again = bound_over_box(a, ba, *dp);
  CHECK(first.lower == again.lower);
  CHECK(first.upper == again.upper);
}

// ---------------------------------------------------------------------------------------------
// The LP dual certificate.

TEST_CASE("certify_minimum is a valid lower bound whatever the solver returns", "[deeppoly][lp]") {
  // P = [0, 1]² ∩ {x1 + x2 ≥ 1}; min (x1 + x2) = 1 at a degenerate vertex (a box corner on
  // the row): the box faces alone would give 0.
  const Box box = Box::validated(VectorXd::Zero(2), VectorXd::Ones(2));
  MatrixXd A(1, 2);
  A << -1, -1;
  const Polytope P(box, A, VectorXd::Constant(1, -1.0));
  const VectorXd g = VectorXd::Ones(2);
  LpResult at_vertex;
  at_vertex.status = LpStatus::kOptimal;
  at_vertex.argmin = (VectorXd(2) << 1.0, 0.0).finished();
  at_vertex.value = 1.0;
  const double rel = kBoundMargin;
  const double v = certify_minimum(P, g, 0.0, at_vertex, 0.0, rel);
  CHECK(v <= 1.0);
  CHECK(v >= 1.0 - 1e-11);

  // A solver that reports a wrong minimiser and value (here: the interior point (0.9, 0.9)
  // and value 1.8) cannot make the bound unsound: no active row, so no certificate (−∞) and
  // the caller keeps its box bound.
  LpResult wrong = at_vertex;
  wrong.argmin = (VectorXd(2) << 0.9, 0.9).finished();
  wrong.value = 1.8;
  CHECK(certify_minimum(P, g, 0.0, wrong, 0.0, rel) <= 1.0);
  // A minimiser on the row but at the wrong end for g = (1, 2) (min is 1 at (1, 0)): the
  // certificate may be loose but never above the true minimum.
  const VectorXd g2 = (VectorXd(2) << 1.0, 2.0).finished();
  LpResult off = at_vertex;
  off.argmin = (VectorXd(2) << 0.0, 1.0).finished();
  off.value = 2.0;
  CHECK(certify_minimum(P, g2, 0.0, off, 0.0, rel) <= 1.0);
  LpResult failed;
  failed.status = LpStatus::kError;
  CHECK(certify_minimum(P, g, 0.0, failed, 0.0, rel) == -std::numeric_limits<double>::infinity());
}

TEST_CASE("certified_range is sound and tight on random polytopes (polygon and GLPK)",
          "[deeppoly][lp]") {
  RandomStream rng(20261213, derive_stream(StreamPurpose::kGeneric, 106));
  const auto oracle = make_linear_oracle("auto");
  int certified = 0;
  for (int rep = 0; rep < 400; ++rep) {
    const int d = 2 + static_cast<int>(rng.bits() % 3);  // 2: polygon, 3–4: GLPK
    const Box box = random_box(rng, d);
    const VectorXd x0 = uniform_in(rng, box);
    const int m = 1 + static_cast<int>(rng.bits() % 6);
    MatrixXd A(m, d);
    VectorXd b(m);
    for (int i = 0; i < m; ++i) {
      for (int j = 0; j < d; ++j) A(i, j) = rng.normal();
      b[i] = A.row(i).dot(x0) + 0.3 * rng.uniform();  // x0 strictly inside
    }
    const Polytope P(box, A, b);
    const VectorXd g = rng.normal_vector(d);
    const double g0 = rng.normal();
    const Interval r = certified_range(*oracle, P, g, g0, 0.0, kBoundMargin);
    const auto [lo, hi] = oracle->minimize_maximize(P, g);
    REQUIRE(lo.status == LpStatus::kOptimal);
    REQUIRE(hi.status == LpStatus::kOptimal);
    const double scale =
        1.0 + g.cwiseAbs().dot(box.lower.cwiseAbs().cwiseMax(box.upper.cwiseAbs()));
    INFO("rep " << rep << " d " << d << " lp [" << lo.value + g0 << ", " << hi.value + g0
                << "] certified [" << r.lower << ", " << r.upper << "]");
    // Tight: within the solvers' tolerances of the LP optimum.
    CHECK(r.lower >= lo.value + g0 - 1e-7 * scale);
    CHECK(r.upper <= hi.value + g0 + 1e-7 * scale);
    if (r.lower > lo.value + g0 - 1e-7 * scale) ++certified;
    // Sound: every sampled point of P is inside.
    for (const VectorXd& x : sample_polytope(rng, P, 50, 2000, &x0)) {
      const double y = g.dot(x) + g0;
      REQUIRE(r.lower <= y);
      REQUIRE(y <= r.upper);
    }
  }
  CHECK(certified == 400);
}

// ---------------------------------------------------------------------------------------------
// Options, names, misuse.

TEST_CASE("DeepPolyOptions::validate names the invalid field", "[deeppoly][options]") {
  DeepPolyOptions o;
  o.back_substitution = false;
  o.lp_output = true;
  CHECK_THROWS_WITH(o.validate(), Catch::Contains("lp_output"));
  DeepPolyOptions bad;
  bad.lp_current_layer = true;
  bad.oracle = "simplex9000";
  CHECK_THROWS_WITH(bad.validate(),
                    Catch::Contains("oracle 'simplex9000'") && Catch::Contains("glpk"));
  CHECK_THROWS_AS(DeepPolyBounder(bad), InvalidInput);
  DeepPolyOptions layer_only;
  layer_only.back_substitution = false;
  layer_only.lp_current_layer = true;
  CHECK(DeepPolyBounder(layer_only).name() == "interval-lp-layer");
  DeepPolyOptions output_only;
  output_only.lp_output = true;
  CHECK(DeepPolyBounder(output_only).name() == "deeppoly-lp-output");
}

TEST_CASE("a star of another network is rejected", "[deeppoly][options]") {
  const Network a =
      make_net({dense({{1, 1}, {1, -1}, {0, 1}}, {0, 0, 0}), dense({{1, 1, 1}}, {0})});
  const Network b = paper_network();
  const Star s = Star::root(a, unit_square()).advanced_to_split(a);
  CHECK_THROWS_WITH(make_bounder("deeppoly")->bound(b, s), Catch::Contains("star map is 3x2"));
}

TEST_CASE("relative_margin grows with the network only beyond kBoundMargin's range",
          "[deeppoly][rounding]") {
  const Network small = paper_network();
  CHECK(relative_margin(small, 0, 2) == kBoundMargin);
  std::vector<DenseLayer> wide;
  wide.push_back({MatrixXd::Zero(5000, 2), VectorXd::Zero(5000)});
  wide.push_back({MatrixXd::Zero(1, 5000), VectorXd::Zero(1)});
  const Network big = make_net(std::move(wide));
  CHECK(relative_margin(big, 0, 2) > kBoundMargin);
  CHECK(relative_margin(big, 0, 2) < 1e-11);
}

// ---------------------------------------------------------------------------------------------
// Property (rapidcheck): arbitrary small networks with shrinkable weights.

TEST_CASE("property: deeppoly ⊆ interval and both contain f at arbitrary points",
          "[deeppoly][prop]") {
  rc::prop("bounds of a 2-input network contain f on the box", [] {
    const int h = *rc::gen::inRange(1, 7);
    const auto weight = rc::gen::map(rc::gen::inRange(-400, 401), [](int k) { return k / 100.0; });
    const auto w0 = *rc::gen::container<std::vector<double>>(static_cast<size_t>(3 * h), weight);
    const auto w1 = *rc::gen::container<std::vector<double>>(static_cast<size_t>(h + 1), weight);
    const double lo0 = *rc::gen::map(rc::gen::inRange(-300, 300), [](int k) { return k / 100.0; });
    const double lo1 = *rc::gen::map(rc::gen::inRange(-300, 300), [](int k) { return k / 100.0; });
    const double width = *rc::gen::map(rc::gen::inRange(1, 300), [](int k) { return k / 100.0; });
    DenseLayer L0{MatrixXd(h, 2), VectorXd(h)};
    for (int i = 0; i < h; ++i) {
      L0.weights(i, 0) = w0[static_cast<size_t>(3 * i)];
      L0.weights(i, 1) = w0[static_cast<size_t>(3 * i + 1)];
      L0.biases[i] = w0[static_cast<size_t>(3 * i + 2)];
    }
    DenseLayer L1{MatrixXd(1, h), VectorXd(1)};
    for (int j = 0; j < h; ++j) L1.weights(0, j) = w1[static_cast<size_t>(j)];
    L1.biases[0] = w1[static_cast<size_t>(h)];
    const Network net = make_net({L0, L1});
    const Box box = Box::validated((VectorXd(2) << lo0, lo1).finished(),
                                   (VectorXd(2) << lo0 + width, lo1 + width).finished());
    const OutputBounds iv = bound_over_box(net, box, *make_bounder("interval"));
    const OutputBounds dp = bound_over_box(net, box, *make_bounder("deeppoly"));
    RC_ASSERT(nested(dp, iv));
    const double t0 = *rc::gen::map(rc::gen::inRange(0, 1001), [](int k) { return k / 1000.0; });
    const double t1 = *rc::gen::map(rc::gen::inRange(0, 1001), [](int k) { return k / 1000.0; });
    const VectorXd x = (VectorXd(2) << lo0 + t0 * width, lo1 + t1 * width).finished();
    const VectorXd y = net.forward(x);
    RC_ASSERT(contains(dp, y));
    RC_ASSERT(contains(iv, y));
  });
}

}  // namespace
}  // namespace constellation
