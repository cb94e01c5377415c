// Tests of linear_constraints.cpp: conversions from polytopes and boxes, validation messages,
// membership, whitening, and the normalised white form shared by every mass estimator.
#include "constellation/linear_constraints.hpp"

#include <rapidcheck/catch.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <limits>

#include "constellation/error.hpp"
#include "constellation/rng.hpp"

using namespace constellation;
using Catch::Matchers::Contains;
using Catch::Matchers::WithinAbs;

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}

TEST_CASE("from_polytope: box rows first, then one-sided rows", "[linear_constraints]") {
  Box box = Box::validated(Eigen::Vector2d(-1.0, -2.0), Eigen::Vector2d(3.0, 4.0));
  Eigen::MatrixXd A(1, 2);
  A << 1.0, 1.0;
  const Polytope P(box, A, Eigen::VectorXd::Constant(1, 0.5));
  const LinearConstraints c = LinearConstraints::from_polytope(P);
  REQUIRE(c.rows() == 3);
  REQUIRE(c.dim() == 2);
  CHECK(c.A.row(0) == Eigen::RowVector2d(1.0, 0.0));
  CHECK(c.A.row(1) == Eigen::RowVector2d(0.0, 1.0));
  CHECK(c.A.row(2) == Eigen::RowVector2d(1.0, 1.0));
  CHECK(c.lower == Eigen::Vector3d(-1.0, -2.0, -kInf));
  CHECK(c.upper == Eigen::Vector3d(3.0, 4.0, 0.5));
  CHECK(c.is_bounded_box());
  CHECK_FALSE(c.is_trivially_empty());
  CHECK(c.contains(Eigen::Vector2d(0.0, 0.0)));
  CHECK_FALSE(c.contains(Eigen::Vector2d(0.4, 0.4)));
  CHECK(c.contains(Eigen::Vector2d(0.26, 0.25), 0.02));
}

TEST_CASE("from_box and is_bounded_box", "[linear_constraints]") {
  const LinearConstraints c =
      LinearConstraints::from_box(Eigen::Vector2d(-kInf, 0.0), Eigen::Vector2d(1.0, 2.0));
  CHECK_FALSE(c.is_bounded_box());  // x₀ has no lower limit
  LinearConstraints d = c;
  d.A.conservativeResize(3, 2);
  d.A.row(2) << -2.0, 0.0;  // −2 x₀ ≤ 4, i.e. x₀ ≥ −2
  d.lower.conservativeResize(3);
  d.upper.conservativeResize(3);
  d.lower[2] = -kInf;
  d.upper[2] = 4.0;
  CHECK(d.is_bounded_box());
  CHECK_THROWS_WITH(LinearConstraints::from_box(Eigen::Vector2d(0, 0), Eigen::Vector3d(1, 1, 1)),
                    Contains("lower has size 2 but upper has size 3"));
}

TEST_CASE("from_rows_and_limits: rows first, then a unit row per limited coordinate",
          "[linear_constraints]") {
  Eigen::MatrixXd A(1, 3);
  A << 1.0, -1.0, 2.0;
  const Eigen::VectorXd b = Eigen::VectorXd::Constant(1, 0.5);
  const Eigen::Vector3d lower(-1.0, -kInf, -kInf), upper(kInf, kInf, 3.0);
  const LinearConstraints c = LinearConstraints::from_rows_and_limits(A, b, lower, upper);
  REQUIRE(c.rows() == 3);  // coordinate 1 has two infinite limits: no row
  CHECK(c.A.row(0) == A.row(0));
  CHECK(c.lower[0] == -kInf);
  CHECK(c.upper[0] == 0.5);
  CHECK(c.A.row(1) == Eigen::RowVector3d(1.0, 0.0, 0.0));
  CHECK((c.lower[1] == -1.0 && c.upper[1] == kInf));
  CHECK(c.A.row(2) == Eigen::RowVector3d(0.0, 0.0, 1.0));
  CHECK((c.lower[2] == -kInf && c.upper[2] == 3.0));
  CHECK(c.contains(Eigen::Vector3d(0.0, 5.0, 0.0)));
  CHECK_FALSE(c.contains(Eigen::Vector3d(1.0, 0.0, 0.0)));  // 1 > 0.5
}

TEST_CASE("validate names the offending entry", "[linear_constraints]") {
  LinearConstraints c = LinearConstraints::from_box(Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 1));
  CHECK_NOTHROW(c.validate());
  LinearConstraints bad = c;
  bad.A(1, 0) = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_WITH(bad.validate("case.json"), Contains("case.json: A[1][0]"));
  bad = c;
  bad.A(0, 1) = kInf;
  CHECK_THROWS_WITH(bad.validate(), Contains("A[0][1] = inf is not finite"));
  bad = c;
  bad.lower[1] = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_WITH(bad.validate(), Contains("lower[1] is NaN"));
  bad = c;
  bad.upper.resize(3);
  CHECK_THROWS_WITH(bad.validate(), Contains("A has 2 rows but lower has 2 and upper has 3"));
  // lower > upper is not an input error: the region is empty.
  bad = c;
  bad.lower[0] = 2.0;
  CHECK_NOTHROW(bad.validate());
  CHECK(bad.is_trivially_empty());
}

TEST_CASE("whitened: x = μ + L z", "[linear_constraints]") {
  Eigen::Matrix2d S;
  S << 4.0, 1.2, 1.2, 1.0;
  const Gaussian g(Eigen::Vector2d(1.0, -2.0), S);
  LinearConstraints c;
  c.A.resize(2, 2);
  c.A << 1.0, 2.0, -1.0, 0.5;
  c.lower = Eigen::Vector2d(-kInf, -1.0);
  c.upper = Eigen::Vector2d(3.0, kInf);
  const LinearConstraints w = c.whitened(g);
  RandomStream rng(7, 1);
  for (int t = 0; t < 50; ++t) {
    const Eigen::Vector2d z = rng.normal_vector(2);
    const Eigen::Vector2d x = g.from_white(z);
    // Same membership, same row values up to the shift.
    CHECK(c.contains(x) == w.contains(z));
    CHECK_THAT((w.A * z - (c.A * x - c.A * g.mean())).norm(), WithinAbs(0.0, 1e-12));
  }
  CHECK(w.lower[0] == -kInf);
  CHECK(w.upper[1] == kInf);
}

TEST_CASE("normalized_white_region: unit rows, zero rows, measure-zero rows",
          "[linear_constraints]") {
  Eigen::Matrix2d S;
  S << 2.0, 0.5, 0.5, 1.0;
  const Gaussian g(Eigen::Vector2d(0.5, 0.0), S);
  LinearConstraints c;
  c.A.resize(3, 2);
  c.A << 3.0, 0.0,  // a proper row
      0.0, 0.0,     // a zero row whose value 0 lies within [−1, 1]: dropped
      1.0, 1.0;
  c.lower = Eigen::Vector3d(-kInf, -1.0, -2.0);
  c.upper = Eigen::Vector3d(1.0, 1.0, 2.0);
  const WhiteRegion wr = normalized_white_region(g, c);
  REQUIRE_FALSE(wr.empty);
  REQUIRE(wr.constraints.rows() == 2);
  for (int i = 0; i < 2; ++i) CHECK_THAT(wr.constraints.A.row(i).norm(), WithinAbs(1.0, 1e-15));
  // Row 0: 3 x₀ ≤ 1 ⇔ 3 L₀₀ z₀ ≤ 1 − 1.5: the limit is the signed distance (1 − 1.5)/(3 L₀₀).
  CHECK_THAT(wr.constraints.upper[0], WithinAbs(-0.5 / (3.0 * std::sqrt(2.0)), 1e-15));

  // A zero row that excludes its constant value makes the region empty.
  LinearConstraints e = c;
  e.lower[1] = 0.5;
  CHECK(normalized_white_region(g, e).empty);
  // lower = upper on a proper row: a hyperplane, measure zero.
  LinearConstraints h = c;
  h.lower[2] = h.upper[2] = 1.0;
  CHECK(normalized_white_region(g, h).empty);
}

TEST_CASE("normalized_white_region with a semidefinite Gaussian", "[linear_constraints]") {
  // Σ = v vᵀ, v = (1, 1): x lives on the line x₀ = x₁; rows along (1, −1) are constant.
  Eigen::Matrix2d S;
  S << 1.0, 1.0, 1.0, 1.0;
  const Gaussian g(Eigen::Vector2d(0.0, 0.25), S, /*allow_semidefinite=*/true);
  REQUIRE(g.rank() == 1);
  LinearConstraints c;
  c.A.resize(2, 2);
  c.A << 1.0, -1.0,  // x₀ − x₁ = −0.25 almost surely
      1.0, 0.0;
  c.lower = Eigen::Vector2d(-0.3, -1.0);
  c.upper = Eigen::Vector2d(0.0, 1.0);
  WhiteRegion wr = normalized_white_region(g, c);
  CHECK_FALSE(wr.empty);
  REQUIRE(wr.constraints.rows() == 1);
  REQUIRE(wr.constraints.dim() == 1);
  c.upper[0] = -0.3;  // [−0.3, −0.3] excludes −0.25
  c.lower[0] = -0.4;
  wr = normalized_white_region(g, c);
  CHECK(wr.empty);
}

TEST_CASE("normalized_white_region preserves membership (property)", "[linear_constraints]") {
  rc::prop("z ∈ white region ⇔ μ + L z ∈ region", [](std::uint64_t seed) {
    RandomStream rng(seed, 11);
    const int d = 1 + static_cast<int>(rng.bits() % 4);
    const int m = 1 + static_cast<int>(rng.bits() % 6);
    Eigen::MatrixXd M(d, d);
    for (int i = 0; i < d; ++i)
      for (int j = 0; j < d; ++j) M(i, j) = rng.normal();
    const Gaussian g(rng.normal_vector(d),
                     M * M.transpose() + 0.1 * Eigen::MatrixXd::Identity(d, d));
    LinearConstraints c;
    c.A.resize(m, d);
    for (int i = 0; i < m; ++i)
      for (int j = 0; j < d; ++j) c.A(i, j) = rng.normal();
    c.lower.resize(m);
    c.upper.resize(m);
    for (int i = 0; i < m; ++i) {
      c.lower[i] = rng.uniform() < 0.3 ? -kInf : -rng.uniform() * 3.0;
      c.upper[i] = rng.uniform() < 0.3 ? kInf : rng.uniform() * 3.0;
    }
    const WhiteRegion wr = normalized_white_region(g, c);
    RC_ASSERT(!wr.empty);
    for (int t = 0; t < 20; ++t) {
      const Eigen::VectorXd z = rng.normal_vector(d);
      const Eigen::VectorXd x = g.from_white(z);
      // Points within 1e-9 of a boundary may round either way.
      bool near = false;
      for (int i = 0; i < m; ++i) {
        const double v = c.A.row(i).dot(x);
        near |= std::abs(v - c.lower[i]) < 1e-9 || std::abs(v - c.upper[i]) < 1e-9;
      }
      if (!near) RC_ASSERT(c.contains(x) == wr.constraints.contains(z));
    }
  });
}
