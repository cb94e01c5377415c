// Tests of exact_1d.cpp: the merged-interval estimator (any m, d = 1) against closed forms in
// both tails, and the one-factor reference against datasets/cdf-cases/README.md B2, B2', B3, B10,
// B11.
#include "constellation/exact_1d.hpp"

#include <catch2/catch.hpp>
#include <cmath>
#include <limits>

#include "constellation/error.hpp"
#include "constellation/normal.hpp"

using namespace constellation;
using Catch::Matchers::Contains;
using Catch::Matchers::WithinAbs;
using Catch::Matchers::WithinRel;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

MassEstimate exact1(double mean, double sd, const Eigen::MatrixXd& A, const Eigen::VectorXd& lo,
                    const Eigen::VectorXd& hi) {
  const Gaussian g(Eigen::VectorXd::Constant(1, mean), Eigen::MatrixXd::Constant(1, 1, sd * sd));
  LinearConstraints c;
  c.A = A;
  c.lower = lo;
  c.upper = hi;
  RandomStream rng(1, 1);
  return make_exact_1d_estimator({})->estimate(g, c, rng);
}

}  // namespace

TEST_CASE("exact-1d merges rows into one interval", "[exact_1d]") {
  // x ~ N(1, 2²); rows 2x ≤ 6, −x ≤ 1, x ∈ [−5, 2.5], 0·x ∈ [−1, 1] → x ∈ [−1, 2.5].
  Eigen::MatrixXd A(4, 1);
  A << 2.0, -1.0, 1.0, 0.0;
  const Eigen::Vector4d lo(-kInf, -kInf, -5.0, -1.0), hi(6.0, 1.0, 2.5, 1.0);
  const MassEstimate e = exact1(1.0, 2.0, A, lo, hi);
  REQUIRE(e.status == MassStatus::kOk);
  const double expected = normal_cdf((2.5 - 1.0) / 2.0) - normal_cdf((-1.0 - 1.0) / 2.0);
  CHECK_THAT(e.probability, WithinRel(expected, 1e-15));
  CHECK(e.error_kind == ErrorKind::kRounding);
  CHECK(e.relative_error < 1e-13);
  // A zero row excluding 0 empties the region.
  Eigen::Vector4d lo2 = lo;
  lo2[3] = 0.5;
  const MassEstimate empty = exact1(1.0, 2.0, A, lo2, hi);
  CHECK(empty.status == MassStatus::kEmpty);
  CHECK(empty.probability == 0.0);
  CHECK(empty.log_probability == -kInf);
  // Disjoint rows: empty.
  Eigen::MatrixXd B(2, 1);
  B << 1.0, 1.0;
  CHECK(exact1(0.0, 1.0, B, Eigen::Vector2d(-kInf, 1.0), Eigen::Vector2d(0.0, kInf)).status ==
        MassStatus::kEmpty);
}

TEST_CASE("exact-1d keeps relative accuracy in both tails", "[exact_1d]") {
  Eigen::MatrixXd A(1, 1);
  A << 1.0;
  for (double t : {5.0, 10.0, 38.0, 40.0, 100.0, 1e3}) {
    CAPTURE(t);
    // Upper tail x ≥ t and lower tail x ≤ −t, standard normal: log Φ(−t).
    const MassEstimate up =
        exact1(0.0, 1.0, A, Eigen::VectorXd::Constant(1, t), Eigen::VectorXd::Constant(1, kInf));
    const MassEstimate down =
        exact1(0.0, 1.0, A, Eigen::VectorXd::Constant(1, -kInf), Eigen::VectorXd::Constant(1, -t));
    CHECK_THAT(up.log_probability, WithinRel(log_normal_cdf(-t), 1e-15));
    CHECK_THAT(down.log_probability, WithinRel(log_normal_cdf(-t), 1e-15));
    CHECK(std::isfinite(up.log_probability));
    CHECK(std::isfinite(up.relative_error));
  }
  // x = −1e3: log Φ = −500007.8266948 (mpmath; finite, far below the smallest double).
  const MassEstimate deep =
      exact1(0.0, 1.0, A, Eigen::VectorXd::Constant(1, -kInf), Eigen::VectorXd::Constant(1, -1e3));
  CHECK_THAT(deep.log_probability, WithinRel(-500007.826694812184, 1e-14));
  CHECK(deep.probability == 0.0);
  // A narrow interval far out: [20, 20 + 1e-6] of N(0, 1).
  const MassEstimate narrow = exact1(0.0, 1.0, A, Eigen::VectorXd::Constant(1, 20.0),
                                     Eigen::VectorXd::Constant(1, 20.0 + 1e-6));
  // mpmath (40 digits) at the doubles 20 and 20.000001 (= 20 + 1e-6 rounded):
  // log(Φ(−20) − Φ(−20.000001)) = −214.7344590901245007384.
  CHECK_THAT(narrow.log_probability, WithinRel(-214.7344590901245007384, 1e-14));
}

TEST_CASE("exact-1d checks its domain", "[exact_1d]") {
  const Gaussian g2(Eigen::Vector2d::Zero(), Eigen::Matrix2d::Identity());
  RandomStream rng(1, 1);
  const LinearConstraints c =
      LinearConstraints::from_box(Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(1.0, 1.0));
  CHECK_THROWS_WITH(make_exact_1d_estimator({})->estimate(g2, c, rng),
                    Contains("exact-1d needs d = 1, the case has d = 2"));
}

TEST_CASE("one-factor reference against datasets/cdf-cases/README.md", "[exact_1d]") {
  auto box = [](int d, double l, double u) {
    return std::exp(log_equicorrelated_box_probability(Eigen::VectorXd::Constant(d, l),
                                                       Eigen::VectorXd::Constant(d, u), 0.5));
  };
  // B2 (d = 5, box [−1, 3]^5): exact 1-D integral 0.58004765169601 (quadrature error 7e-15).
  CHECK_THAT(box(5, -1.0, 3.0), WithinRel(0.58004765169601, 1e-13));
  // B2' (d = 10): 0.44971313399688.
  CHECK_THAT(box(10, -1.0, 3.0), WithinRel(0.44971313399688, 1e-13));
  // B3: orthant P(X ≥ 0) = 1/(d + 1), including TruncatedNormal's d = 15 and Botev's d = 1000.
  for (int d : {2, 3, 5, 10, 15, 100, 1000}) {
    CAPTURE(d);
    CHECK_THAT(box(d, 0.0, kInf), WithinRel(1.0 / (d + 1.0), 1e-12));
  }
  // B10 (d = 25, l = 5): ln P = −38.036550653 (10 digits published).
  double err = 0.0;
  const double lp = log_equicorrelated_box_probability(
      Eigen::VectorXd::Constant(25, 5.0), Eigen::VectorXd::Constant(25, kInf), 0.5, &err);
  CHECK_THAT(lp, WithinAbs(-38.036550653, 1e-9));
  CHECK(err < 1e-12);
  // B11 (d = 10, l = 3): 1.3613003743e-7 (11 digits published).
  CHECK_THAT(box(10, 3.0, kInf), WithinRel(1.3613003743e-7, 1e-10));
  // rho = 0: a product of 1-D masses.
  const Eigen::Vector3d lo(-1.0, 0.5, -kInf), hi(2.0, 7.0, -4.0);
  const double expected = log_normal_interval(-1.0, 2.0) + log_normal_interval(0.5, 7.0) +
                          log_normal_interval(-kInf, -4.0);
  CHECK_THAT(log_equicorrelated_box_probability(lo, hi, 0.0), WithinRel(expected, 1e-12));
  CHECK_THROWS_WITH(log_equicorrelated_box_probability(lo, hi, 1.0), Contains("rho = 1"));
}
