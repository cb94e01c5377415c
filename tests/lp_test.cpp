// Linear oracles: GLPK against the exact polygon (d = 2) and against sampling (d = 3..6);
// Chebyshev centres; emptiness of empty, thin and degenerate polytopes; thread safety.
#include "constellation/lp.hpp"

#include <rapidcheck/catch.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <vector>

#include "constellation/error.hpp"
#include "constellation/polygon.hpp"
#include "constellation/rng.hpp"
#include "support/helpers.hpp"

using namespace constellation;
using Catch::Matchers::WithinAbs;

namespace {

// LP answers are compared to exact ones up to this absolute tolerance (GLPK's primal and
// dual feasibility tolerances are 1e-7 on unit-norm rows over boxes of side ≤ 2).
constexpr double kLpTol = 1e-7;

using constellation::test::vec;

Box cube(int d, double lo, double hi) {
  return Box::validated(Eigen::VectorXd::Constant(d, lo), Eigen::VectorXd::Constant(d, hi));
}

// [-1, 1]^d cut by m random rows a·x ≤ b with b ~ N(0, 0.8²): empty or not, thin or fat.
Polytope random_polytope(RandomStream& rng, int d, int m) {
  Polytope P(cube(d, -1, 1));
  for (int i = 0; i < m; ++i) P = P.with_row(rng.normal_vector(d), 0.8 * rng.normal());
  return P;
}

Eigen::VectorXd uniform_in(RandomStream& rng, const Box& box) {
  Eigen::VectorXd x(box.dim());
  for (int j = 0; j < box.dim(); ++j) {
    x[j] = box.lower[j] + (box.upper[j] - box.lower[j]) * rng.uniform();
  }
  return x;
}

}  // namespace

TEST_CASE("oracle factory", "[lp]") {
  CHECK(linear_oracle_names() == std::vector<std::string>{"auto", "glpk", "polygon"});
  for (const auto& name : linear_oracle_names()) CHECK(make_linear_oracle(name)->name() == name);
  REQUIRE_THROWS_WITH(make_linear_oracle("clp"),
                      "unknown linear oracle 'clp' (known: auto, glpk, polygon)");
  const auto polygon = make_linear_oracle("polygon");
  const Polytope P3(cube(3, 0, 1));
  REQUIRE_THROWS_WITH(polygon->minimize(P3, vec({1, 0, 0})),
                      "linear oracle 'polygon': polytope has dimension 3, needs 2");
  const auto glpk = make_linear_oracle("glpk");
  REQUIRE_THROWS_WITH(glpk->minimize(P3, vec({1, 0})),
                      "linear oracle: objective has 2 entries, polytope has dimension 3");
  CHECK(to_string(LpStatus::kOptimal) == "optimal");
  CHECK(to_string(LpStatus::kInfeasible) == "infeasible");
  CHECK(to_string(LpStatus::kError) == "error");
}

TEST_CASE("minimum over a box and a simplex", "[lp]") {
  for (const auto& name : linear_oracle_names()) {
    CAPTURE(name);
    const auto oracle = make_linear_oracle(name);
    const Polytope B(Box::validated(vec({-1, 2}), vec({3, 5})));
    LpResult r = oracle->minimize(B, vec({1, -2}));
    REQUIRE(r.status == LpStatus::kOptimal);
    CHECK_THAT(r.value, WithinAbs(-1 - 10, 1e-12));
    CHECK(r.argmin.isApprox(vec({-1, 5})));
    // Triangle x, y ≥ 0, x + y ≤ 1 inside [-1, 2]²: min of −x − 2y is −2 at (0, 1).
    const Polytope T = Polytope(Box::validated(vec({-1, -1}), vec({2, 2})))
                           .with_row(vec({-1, 0}), 0)
                           .with_row(vec({0, -1}), 0)
                           .with_row(vec({1, 1}), 1);
    r = oracle->minimize(T, vec({-1, -2}));
    REQUIRE(r.status == LpStatus::kOptimal);
    CHECK_THAT(r.value, WithinAbs(-2, 1e-9));
    CHECK((r.argmin - vec({0, 1})).norm() < 1e-9);
    const auto [lo, hi] = oracle->minimize_maximize(T, vec({1, 1}));
    CHECK_THAT(lo.value, WithinAbs(0, 1e-9));
    CHECK_THAT(hi.value, WithinAbs(1, 1e-9));
    const Interval range = affine_range(*oracle, T, vec({1, -1}), 10.0);
    CHECK_THAT(range.lower, WithinAbs(9, 1e-9));
    CHECK_THAT(range.upper, WithinAbs(11, 1e-9));
    const Box bb = bounding_box(*oracle, T);
    CHECK((bb.lower - vec({0, 0})).norm() < 1e-9);
    CHECK((bb.upper - vec({1, 1})).norm() < 1e-9);
    // The zero objective: any feasible point, value 0.
    r = oracle->minimize(T, vec({0, 0}));
    REQUIRE(r.status == LpStatus::kOptimal);
    CHECK(r.value == 0.0);
    CHECK(T.contains(r.argmin, Tolerances{1e-7, 1e-9}));
  }
}

TEST_CASE("calls are counted", "[lp]") {
  for (const auto& name : linear_oracle_names()) {
    const auto oracle = make_linear_oracle(name);
    const Polytope P(cube(2, 0, 1));
    CHECK(oracle->calls() == 0);
    oracle->minimize(P, vec({1, 1}));
    CHECK(oracle->calls() == 1);
    oracle->minimize_maximize(P, vec({1, 1}));
    CHECK(oracle->calls() == 3);
    is_empty(*oracle, P);
    CHECK(oracle->calls() == 4);
    bounding_box(*oracle, P);
    CHECK(oracle->calls() == 8);
  }
}

TEST_CASE("GLPK equals the exact polygon on random 2-D polytopes", "[lp][property]") {
  const auto glpk = make_linear_oracle("glpk");
  const auto polygon = make_linear_oracle("polygon");
  rc::prop("min and max agree within kLpTol", [&](std::uint64_t seed) {
    RandomStream rng(seed, 10);
    const int m = static_cast<int>(rng.bits() % 8);
    const Polytope P = random_polytope(rng, 2, m);
    const Eigen::VectorXd c = rng.normal_vector(2);
    const auto [glo, ghi] = glpk->minimize_maximize(P, c);
    const auto [plo, phi] = polygon->minimize_maximize(P, c);
    RC_ASSERT(glo.status != LpStatus::kError);
    RC_ASSERT(ghi.status != LpStatus::kError);
    // Borderline polytopes (inradius within 1e-6 of 0) may legitimately differ in status.
    const ChebyshevBall ball = chebyshev_center(P);
    RC_PRE(std::abs(ball.radius) > 1e-6);
    RC_CLASSIFY(ball.radius < 0, "empty");
    RC_ASSERT(glo.status == plo.status);
    RC_ASSERT(ghi.status == phi.status);
    if (plo.status != LpStatus::kOptimal) return;
    RC_ASSERT(std::abs(glo.value - plo.value) <= kLpTol * (1 + std::abs(plo.value)));
    RC_ASSERT(std::abs(ghi.value - phi.value) <= kLpTol * (1 + std::abs(phi.value)));
    const Tolerances feasible{kLpTol, 1e-9};
    RC_ASSERT(P.contains(glo.argmin, feasible));
    RC_ASSERT(P.contains(ghi.argmin, feasible));
    RC_ASSERT(P.contains(plo.argmin, feasible));
    RC_ASSERT(std::abs(c.dot(plo.argmin) - plo.value) <= 1e-12);
    RC_ASSERT(std::abs(c.dot(ghi.argmin) - ghi.value) <= 1e-12);
  });
}

TEST_CASE("GLPK against sampling in d = 3..6", "[lp][property]") {
  const auto glpk = make_linear_oracle("glpk");
  rc::prop("no sampled point beats the LP minimum; argmin feasible", [&](std::uint64_t seed) {
    RandomStream rng(seed, 11);
    const int d = 3 + static_cast<int>(rng.bits() % 4);
    const int m = 2 * d + static_cast<int>(rng.bits() % (2 * d + 1));
    // Rows at distance ≥ 0.05 from 0: the polytope contains a ball about 0 and is non-empty.
    Polytope P(cube(d, -1, 1));
    for (int i = 0; i < m; ++i) {
      const Eigen::VectorXd a = rng.normal_vector(d).normalized();
      P = P.with_row(a, 0.05 + 0.6 * rng.uniform());
    }
    const Eigen::VectorXd c = rng.normal_vector(d);
    const auto [lo, hi] = glpk->minimize_maximize(P, c);
    RC_ASSERT(lo.status == LpStatus::kOptimal);
    RC_ASSERT(hi.status == LpStatus::kOptimal);
    const Tolerances feasible{kLpTol, 1e-9};
    RC_ASSERT(P.contains(lo.argmin, feasible));
    RC_ASSERT(P.contains(hi.argmin, feasible));
    RC_ASSERT(lo.value <= 0.0 + kLpTol);  // 0 ∈ P
    RC_ASSERT(hi.value >= 0.0 - kLpTol);
    // Uniform points of the box, each pulled towards 0 ∈ P (halving) until it lies in P:
    // P is convex, so the segment [0, x] crosses P's boundary once.
    int pulled = 0;
    for (int k = 0; k < 2000; ++k) {
      Eigen::VectorXd x = uniform_in(rng, P.box());
      while (!P.contains(x, Tolerances{0.0, 0.0})) {
        x *= 0.5;
        ++pulled;
      }
      RC_ASSERT(c.dot(x) >= lo.value - kLpTol);
      RC_ASSERT(c.dot(x) <= hi.value + kLpTol);
    }
    RC_TAG(pulled > 0);
    // The Chebyshev centre is feasible (the 0.05-ball about 0 fits) and no better than lo.
    const ChebyshevBall ball = chebyshev_center(P);
    RC_ASSERT(ball.status == LpStatus::kOptimal);
    RC_ASSERT(ball.radius >= 0.05 - kLpTol);
    RC_ASSERT(c.dot(ball.center) >= lo.value - kLpTol);
  });
}

TEST_CASE("Chebyshev centres of boxes and triangles", "[lp]") {
  SECTION("cube") {
    const ChebyshevBall ball = chebyshev_center(Polytope(cube(3, -1, 1)));
    REQUIRE(ball.status == LpStatus::kOptimal);
    CHECK_THAT(ball.radius, WithinAbs(1.0, 1e-12));
    CHECK(ball.center.norm() < 1e-12);
  }
  SECTION("rectangle: radius half the short side, centre on the long axis") {
    const ChebyshevBall ball = chebyshev_center(Polytope(Box::validated(vec({0, 0}), vec({2, 4}))));
    REQUIRE(ball.status == LpStatus::kOptimal);
    CHECK_THAT(ball.radius, WithinAbs(1.0, 1e-12));
    CHECK_THAT(ball.center[0], WithinAbs(1.0, 1e-12));
    CHECK(ball.center[1] >= 1.0 - 1e-12);
    CHECK(ball.center[1] <= 3.0 + 1e-12);
  }
  SECTION("3-4-5 right triangle: incircle radius 1 at (1, 1)") {
    // Rows scaled arbitrarily: the LP normalises them.
    const Polytope T =
        Polytope(Box::validated(vec({0, 0}), vec({4, 3}))).with_row(vec({30, 40}), 120);
    const ChebyshevBall ball = chebyshev_center(T);
    REQUIRE(ball.status == LpStatus::kOptimal);
    CHECK_THAT(ball.radius, WithinAbs(1.0, 1e-9));
    CHECK((ball.center - vec({1, 1})).norm() < 1e-9);
  }
  SECTION("isosceles right triangle in a larger box") {
    const Polytope T = Polytope(Box::validated(vec({-5, -5}), vec({5, 5})))
                           .with_row(vec({-2, 0}), 0)
                           .with_row(vec({0, -1}), 0)
                           .with_row(vec({1, 1}), 1);
    const double r = (2.0 - std::sqrt(2.0)) / 2.0;  // (a + b − c)/2
    const ChebyshevBall ball = chebyshev_center(T);
    REQUIRE(ball.status == LpStatus::kOptimal);
    CHECK_THAT(ball.radius, WithinAbs(r, 1e-9));
    CHECK((ball.center - vec({r, r})).norm() < 1e-9);
  }
  SECTION("empty polytope: negative radius") {
    const Polytope E = Polytope(cube(3, 0, 1)).with_row(vec({1, 1, 1}), -0.3);
    const ChebyshevBall ball = chebyshev_center(E);
    REQUIRE(ball.status == LpStatus::kOptimal);
    CHECK(ball.radius < 0.0);
    const Polytope Z = Polytope(cube(2, 0, 1)).with_row(vec({0, 0}), -1.0);
    CHECK(chebyshev_center(Z).status == LpStatus::kInfeasible);
  }
}

TEST_CASE("emptiness: empty, thin and degenerate polytopes", "[lp]") {
  const Polytope unit(cube(2, 0, 1));
  const Polytope empty = unit.with_row(vec({1, 0}), -1.0);      // x ≤ −1
  const Polytope face = unit.with_row(vec({1, 0}), 0.0);        // x ≤ 0: an edge
  const Polytope thin = unit.with_row(vec({1, 0}), 1e-11);      // width 1e-11
  const Polytope slab = unit.with_row(vec({1, 0}), 1e-3);       // width 1e-3
  const Polytope corner = unit.with_row(vec({1, 1}), 0.0);      // the point (0, 0)
  const Polytope zero_row = unit.with_row(vec({0, 0}), -1e-3);  // 0 ≤ −1e-3
  const Polytope zero_ok = unit.with_row(vec({0, 0}), 0.0);     // 0 ≤ 0
  for (const auto& name : linear_oracle_names()) {
    CAPTURE(name);
    const auto oracle = make_linear_oracle(name);
    CHECK(is_empty(*oracle, empty));
    CHECK(is_empty(*oracle, face));
    CHECK(is_empty(*oracle, thin));
    CHECK_FALSE(is_empty(*oracle, slab));
    CHECK(is_empty(*oracle, corner));
    CHECK(is_empty(*oracle, zero_row));
    CHECK_FALSE(is_empty(*oracle, zero_ok));
    CHECK_FALSE(is_empty(*oracle, unit));
    CHECK(oracle->minimize(empty, vec({1, 0})).status == LpStatus::kInfeasible);
    CHECK(oracle->minimize(zero_row, vec({1, 0})).status == LpStatus::kInfeasible);
    const Interval r = affine_range(*oracle, empty, vec({1, 0}));
    CHECK(r.lower == std::numeric_limits<double>::infinity());
    CHECK(r.upper == -std::numeric_limits<double>::infinity());
  }
  // In higher dimension through GLPK ("auto" = "glpk" for d ≠ 2).
  const auto oracle = make_linear_oracle("auto");
  const Polytope cube4(cube(4, 0, 1));
  CHECK(is_empty(*oracle, cube4.with_row(vec({1, 1, 1, 1}), -0.01)));
  CHECK(is_empty(*oracle, cube4.with_row(vec({1, 1, 0, 0}), 1e-12)));  // thin corner wedge
  CHECK(is_empty(*oracle, cube4.with_row(vec({-1, 0, 0, 0}), -1.0)));  // the face x₀ = 1
  CHECK_FALSE(is_empty(*oracle, cube4.with_row(vec({1, 1, 1, 1}), 0.5)));
}

TEST_CASE("the polygon's inradius bounds decide emptiness like the Chebyshev radius", "[lp]") {
  // A 1 × w rectangle has inradius w/2, area/perimeter = w/(2(1 + w)), 2·area/perimeter ≈ w.
  const double w = 1e-3;
  const Polytope R = Polytope(cube(2, 0, 1)).with_row(vec({0, 1}), w);
  const auto polygon = make_linear_oracle("polygon");
  const auto glpk = make_linear_oracle("glpk");
  for (double factor : {0.3, 0.45, 0.55, 0.75, 1.2}) {
    CAPTURE(factor);
    Tolerances tol;
    tol.empty_radius = factor * w;  // 0.3, 0.45: decided by area/perimeter; 0.55, 0.75: the LP
    const bool expected = w / 2 <= tol.empty_radius;
    CHECK(is_empty(*polygon, R, tol) == expected);
    CHECK(is_empty(*glpk, R, tol) == expected);
  }
}

TEST_CASE("GLPK is safe to call from OpenMP threads", "[lp]") {
  INFO("GLPK thread-local environment: " << glpk_thread_local_environment());
  const auto oracle = make_linear_oracle("glpk");
  constexpr int kProblems = 400;
  std::vector<Polytope> polys;
  std::vector<Eigen::VectorXd> objectives;
  RandomStream rng(21, 22);
  for (int k = 0; k < kProblems; ++k) {
    polys.push_back(random_polytope(rng, 3 + k % 4, 6 + k % 9));
    objectives.push_back(rng.normal_vector(3 + k % 4));
  }
  std::vector<LpResult> serial(kProblems), parallel(kProblems);
  std::vector<double> radius_serial(kProblems), radius_parallel(kProblems);
  for (int k = 0; k < kProblems; ++k) {
    serial[k] = oracle->minimize(polys[k], objectives[k]);
    radius_serial[k] = chebyshev_center(polys[k]).radius;
  }
#pragma omp parallel for schedule(dynamic, 3) num_threads(4)
  for (int k = 0; k < kProblems; ++k) {
    parallel[k] = oracle->minimize(polys[k], objectives[k]);
    radius_parallel[k] = chebyshev_center(polys[k]).radius;
  }
  int optimal = 0;
  for (int k = 0; k < kProblems; ++k) {
    REQUIRE(parallel[k].status == serial[k].status);
    if (serial[k].status == LpStatus::kOptimal) {
      ++optimal;
      CHECK(parallel[k].value == serial[k].value);  // same problem, same pivots: bit-identical
    }
    CHECK(radius_parallel[k] == radius_serial[k]);
  }
  CHECK(oracle->calls() == 2 * kProblems);
  CHECK(optimal > 50);
  CHECK(optimal < kProblems);  // both outcomes exercised
}

TEST_CASE("LpStack: warm-started solves equal fresh GLPK solves while rows are pushed and popped",
          "[lp]") {
  const auto fresh = make_linear_oracle("glpk");
  RandomStream rng(77, derive_stream(StreamPurpose::kCaseGeneration, 5));
  const int d = 5;
  const Box box =
      Box::validated(Eigen::VectorXd::Constant(d, -1.0), Eigen::VectorXd::Constant(d, 1.0));
  LpStack stack(box);
  Polytope P(box);
  std::vector<Polytope> history{P};
  int compared = 0;
  // Rows through random points near the centre keep P non-empty (the origin stays inside).
  for (int r = 0; r < 24; ++r) {
    const Eigen::VectorXd a = rng.normal_vector(d);
    const double beta = 0.2 + 0.3 * rng.uniform();
    stack.push_row(a, beta);
    P = P.with_row(a, beta);
    history.push_back(P);
    REQUIRE(stack.num_rows() == r + 1);
    for (int k = 0; k < 3; ++k) {
      const Eigen::VectorXd c = rng.normal_vector(d);
      const LpResult warm = stack.minimize(c);
      const LpResult cold = fresh->minimize(P, c);
      REQUIRE(warm.status == LpStatus::kOptimal);
      REQUIRE(cold.status == LpStatus::kOptimal);
      CHECK(warm.value == Approx(cold.value).margin(1e-7));
      CHECK(P.contains(warm.argmin, Tolerances{1e-7, 1e-9}));
      ++compared;
    }
  }
  // Backtrack: pop to earlier prefixes and compare again (the basis may become invalid).
  for (int n : {20, 13, 13, 7, 0}) {
    stack.pop_to(n);
    REQUIRE(stack.num_rows() == n);
    const Eigen::VectorXd c = rng.normal_vector(d);
    const LpResult warm = stack.minimize(c);
    const LpResult cold = fresh->minimize(history[static_cast<std::size_t>(n)], c);
    REQUIRE(warm.status == LpStatus::kOptimal);
    CHECK(warm.value == Approx(cold.value).margin(1e-7));
    ++compared;
  }
  CHECK(stack.solves() == compared);
  // A tighter box as column bounds, and an infeasible row.
  Box small = box;
  small.upper[0] = -0.5;
  stack.set_box(small);
  Eigen::VectorXd e0 = Eigen::VectorXd::Zero(d);
  e0[0] = 1.0;
  CHECK(stack.minimize(-e0).value == Approx(0.5).margin(1e-9));  // min −x0 = 0.5 at x0 = −0.5
  stack.push_row(-e0, -0.9);                                     // x0 ≥ 0.9: empty
  CHECK(stack.minimize(e0).status == LpStatus::kInfeasible);
  CHECK_THROWS_AS(stack.push_row(Eigen::VectorXd::Zero(3), 1.0), InvalidInput);
  CHECK_THROWS_AS(stack.minimize(Eigen::VectorXd::Zero(4)), InvalidInput);
}
