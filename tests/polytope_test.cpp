// Box and Polytope: validation messages, membership with tolerances, row layout.
#include "constellation/polytope.hpp"

#include <rapidcheck/catch.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <limits>

#include "constellation/error.hpp"
#include "constellation/rng.hpp"
#include "support/helpers.hpp"

using namespace constellation;

namespace {

using constellation::test::vec;

Box unit_box(int d) { return Box::validated(Eigen::VectorXd::Zero(d), Eigen::VectorXd::Ones(d)); }

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

}  // namespace

TEST_CASE("Box::validated accepts a proper box", "[polytope]") {
  const Box b = Box::validated(vec({-1, 0}), vec({1, 2}));
  CHECK(b.dim() == 2);
  CHECK(b.center().isApprox(vec({0, 1})));
  CHECK(b.contains(vec({0.5, 1.5})));
  CHECK(b.contains(vec({1, 2})));  // closed
  CHECK_FALSE(b.contains(vec({1.1, 0})));
  CHECK(b.contains(vec({1.1, 0}), 0.2));
  CHECK_FALSE(b.contains(vec({0, 0, 0})));  // wrong size is not contained
  CHECK_FALSE(b.contains(vec({kNaN, 0})));
}

TEST_CASE("Box::validated names what is wrong", "[polytope]") {
  REQUIRE_THROWS_WITH(Box::validated(vec({0, 0}), vec({1})),
                      "box: lower has 2 entries but upper has 1");
  REQUIRE_THROWS_WITH(Box::validated(Eigen::VectorXd(0), Eigen::VectorXd(0)),
                      "box: dimension is 0");
  REQUIRE_THROWS_WITH(Box::validated(vec({0, -kInf}), vec({1, 1})),
                      "box: lower[1] = -inf is not finite");
  REQUIRE_THROWS_WITH(Box::validated(vec({0, 0, 0}), vec({1, 1, kNaN})),
                      "box: upper[2] = nan is not finite");
  REQUIRE_THROWS_WITH(Box::validated(vec({0, 3}), vec({1, 2}), "action box"),
                      "action box: lower[1] = 3 is not below upper[1] = 2");
  REQUIRE_THROWS_WITH(Box::validated(vec({0, 2}), vec({1, 2})),
                      "box: lower[1] = 2 is not below upper[1] = 2");
  REQUIRE_THROWS_AS(Box::validated(vec({0}), vec({kInf})), InvalidInput);
}

TEST_CASE("Polytope constructors validate the box and the rows", "[polytope]") {
  REQUIRE_THROWS_WITH(Polytope(Box{vec({0, 1}), vec({1, 0})}),
                      "polytope box: lower[1] = 1 is not below upper[1] = 0");
  Eigen::MatrixXd A(2, 3);
  A.setOnes();
  REQUIRE_THROWS_WITH(Polytope(unit_box(2), A, vec({1, 1})),
                      "polytope: A has 3 columns but the box has dimension 2");
  REQUIRE_THROWS_WITH(Polytope(unit_box(3), A, vec({1, 1, 1})),
                      "polytope: A has 2 rows but b has 3 entries");
  A(1, 2) = kNaN;
  REQUIRE_THROWS_WITH(Polytope(unit_box(3), A, vec({1, 1})),
                      "polytope: A(1, 2) = nan is not finite");
  A(1, 2) = 1.0;
  REQUIRE_THROWS_WITH(Polytope(unit_box(3), A, vec({1, kInf})),
                      "polytope: b[1] = inf is not finite");
  const Polytope P(unit_box(3), A, vec({1, 2}));
  CHECK(P.dim() == 3);
  CHECK(P.num_rows() == 2);
  const Polytope Q(unit_box(3));
  CHECK(Q.num_rows() == 0);
  CHECK(Q.A().cols() == 3);
  // An empty (0 × 0) matrix means "no rows".
  const Polytope R(unit_box(2), Eigen::MatrixXd(), Eigen::VectorXd());
  CHECK(R.num_rows() == 0);
  CHECK(R.A().cols() == 2);
}

TEST_CASE("with_row and with_box", "[polytope]") {
  const Polytope P(unit_box(2));
  const Polytope Q = P.with_row(vec({1, 1}), 1.0);
  CHECK(P.num_rows() == 0);
  REQUIRE(Q.num_rows() == 1);
  CHECK(Q.A().row(0).transpose().isApprox(vec({1, 1})));
  CHECK(Q.b()[0] == 1.0);
  const Polytope R = Q.with_row(vec({-1, 0}), -0.25);
  REQUIRE(R.num_rows() == 2);
  CHECK(R.A()(1, 0) == -1.0);
  CHECK(R.b()[1] == -0.25);
  CHECK(R.contains(vec({0.3, 0.3})));
  CHECK_FALSE(R.contains(vec({0.2, 0.3})));  // x < 0.25
  CHECK_FALSE(R.contains(vec({0.8, 0.8})));  // x + y > 1
  REQUIRE_THROWS_WITH(P.with_row(vec({1, 1, 1}), 0.0),
                      "polytope row: a has 3 entries but the polytope has dimension 2");
  REQUIRE_THROWS_AS(P.with_row(vec({kNaN, 1}), 0.0), InvalidInput);
  const Polytope S = R.with_box(Box{vec({0.5, 0}), vec({1, 1})});
  CHECK(S.num_rows() == 2);
  CHECK(S.box().lower[0] == 0.5);
  CHECK_FALSE(S.contains(vec({0.3, 0.3})));
  REQUIRE_THROWS_WITH(R.with_box(Box{vec({0}), vec({1})}),
                      "polytope: new box has dimension 1 but the polytope has 2");
  REQUIRE_THROWS_AS(R.with_box(Box{vec({0, 1}), vec({1, 1})}), InvalidInput);
}

TEST_CASE("full_A and full_b: box rows first, then A", "[polytope]") {
  Eigen::MatrixXd A(1, 2);
  A << 1, 2;
  const Polytope P(Box::validated(vec({-1, -2}), vec({3, 4})), A, vec({5}));
  const Eigen::MatrixXd F = P.full_A();
  const Eigen::VectorXd f = P.full_b();
  REQUIRE(F.rows() == 5);
  REQUIRE(f.size() == 5);
  Eigen::MatrixXd expected(5, 2);
  expected << 1, 0, 0, 1, -1, 0, 0, -1, 1, 2;
  CHECK(F == expected);
  CHECK(f == vec({3, 4, 1, 2, 5}));
}

TEST_CASE("contains agrees with full_A x <= full_b", "[polytope][property]") {
  rc::prop("membership by rows", [](std::uint64_t seed) {
    RandomStream rng(seed, 1);
    const int d = 1 + static_cast<int>(rng.bits() % 5);
    const int m = static_cast<int>(rng.bits() % 6);
    Eigen::MatrixXd A(m, d);
    Eigen::VectorXd b(m);
    for (int i = 0; i < m; ++i) {
      A.row(i) = rng.normal_vector(d).transpose();
      b[i] = rng.normal();
    }
    const Polytope P(
        Box::validated(Eigen::VectorXd::Constant(d, -1.0), Eigen::VectorXd::Constant(d, 1.0)), A,
        b);
    const Eigen::MatrixXd F = P.full_A();
    const Eigen::VectorXd f = P.full_b();
    for (int k = 0; k < 50; ++k) {
      Eigen::VectorXd x(d);
      for (int j = 0; j < d; ++j) x[j] = -1.5 + 3.0 * rng.uniform();
      const Eigen::VectorXd slack = F * x - f;
      // Away from the boundary (beyond the tolerance) the two tests agree.
      if (slack.cwiseAbs().minCoeff() < 1e-6) continue;
      RC_ASSERT(P.contains(x) == (slack.maxCoeff() <= 0.0));
    }
  });
}

TEST_CASE("contains uses the relative feasibility tolerance", "[polytope]") {
  const Polytope P = Polytope(unit_box(2)).with_row(vec({1, 0}), 100.0).with_row(vec({0, 1}), 0.5);
  Tolerances tol;
  tol.feasibility = 1e-6;
  // Row 2: |b| = 0.5 < 1, so the slack is 1e-6 absolute.
  CHECK(P.contains(vec({0.2, 0.5 + 0.9e-6}), tol));
  CHECK_FALSE(P.contains(vec({0.2, 0.5 + 1.1e-6}), tol));
  // Box: upper 1 → slack 1e-6.
  CHECK(P.contains(vec({1 + 0.9e-6, 0.2}), tol));
  CHECK_FALSE(P.contains(vec({1 + 1.1e-6, 0.2}), tol));
  CHECK_FALSE(P.contains(vec({1 + 1.1e-6, 0.2})));  // default 1e-9
  // Row 1 with |b| = 100: relative slack 1e-4, on a polytope whose box allows x up to 200.
  const Polytope Q =
      Polytope(Box::validated(vec({0, 0}), vec({200, 1}))).with_row(vec({1, 0}), 100);
  CHECK(Q.contains(vec({100 + 0.9e-4, 0.5}), tol));
  CHECK_FALSE(Q.contains(vec({100 + 1.1e-4, 0.5}), tol));
  CHECK_FALSE(Q.contains(vec({0.5})));
}
