// Tests of exact_2d.cpp: Owen's T against mpmath and Boost, polygon masses against
// datasets/cdf-cases/README.md (P1–P5b, B5, B6), geometric identities (half-planes, wedges,
// quadrants, rotations), both computation paths against each other, unbounded and degenerate
// regions, far tails beyond the smallest double, and the d = 3 slice reference (P6, P7).
#include "constellation/exact_2d.hpp"

#include <boost/math/special_functions/owens_t.hpp>
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "constellation/error.hpp"
#include "constellation/exact_1d.hpp"
#include "constellation/normal.hpp"
#include "support/helpers.hpp"

using namespace constellation;
using Catch::Matchers::Contains;
using Catch::Matchers::WithinAbs;
using Catch::Matchers::WithinRel;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
const double kPi = std::numbers::pi;

using constellation::test::upper_rows;

MassEstimate mass(const Gaussian& g, const LinearConstraints& c,
                  Exact2dPath path = Exact2dPath::kAuto) {
  RandomStream rng(1, 1);
  return Exact2dEstimator({}, path).estimate(g, c, rng);
}

const Gaussian& standard2() {
  static const Gaussian g(Eigen::Vector2d::Zero(), Eigen::Matrix2d::Identity());
  return g;
}

// The regular n-gon with inradius r, rotated by `phase`.
LinearConstraints regular_polygon(int n, double r, double phase = 0.0) {
  Eigen::MatrixXd A(n, 2);
  for (int k = 0; k < n; ++k) {
    A(k, 0) = std::cos(phase + 2.0 * kPi * k / n);
    A(k, 1) = std::sin(phase + 2.0 * kPi * k / n);
  }
  return upper_rows(A, Eigen::VectorXd::Constant(n, r));
}

LinearConstraints rotated(const LinearConstraints& c, double angle) {
  Eigen::Matrix2d R;
  R << std::cos(angle), -std::sin(angle), std::sin(angle), std::cos(angle);
  LinearConstraints out = c;
  out.A = c.A * R.transpose();  // region R·P
  return out;
}

// Rows {a₁, a₂, a₃, lower, upper} of a d = 3 region, as dumped from a verify case.
template <std::size_t M>
LinearConstraints rows_3d(const double (&r)[M][5]) {
  LinearConstraints c;
  c.A.resize(M, 3);
  c.lower.resize(M);
  c.upper.resize(M);
  for (std::size_t i = 0; i < M; ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    for (int j = 0; j < 3; ++j) c.A(k, j) = r[i][j];
    c.lower[k] = r[i][3];
    c.upper[k] = r[i][4];
  }
  return c;
}

}  // namespace

TEST_CASE("Owen's T against mpmath (30 digits)", "[exact_2d][owens_t]") {
  struct Ref {
    double h, a, t;
  };
  // T(h, a) = (1/2π) ∫₀^a exp(−h²(1+x²)/2)/(1+x²) dx by mpmath.quad; the (h, a) cover every
  // method T1–T6 of Patefield–Tandy and the a > 1 identity.
  const std::vector<Ref> refs = {
      {0.01, 0.02, 0.0031825153995226442729}, {0.05, 0.5, 0.073692404305973975211},
      {0.1, 0.9, 0.11591721752536030184},     {0.3, 0.2, 0.030016252331782207952},
      {0.5, 0.999, 0.106609049216363401},     {1.0, 0.3, 0.027728115901104101784},
      {1.5, 0.6, 0.024830636263675834018},    {2.0, 0.1, 0.0021326021114957873353},
      {2.5, 0.7, 0.0029422472027346860402},   {3.0, 0.95, 0.00067340350355852858723},
      {4.0, 0.5, 0.000015272276887931449863}, {5.0, 0.05, 2.9325505416837263626e-8},
      {6.0, 0.8, 4.9329334770270481286e-10},  {8.0, 0.3, 3.0641483569564225701e-16},
      {0.2, 5.0, 0.20401501587832290678},     {1.0, 2.0, 0.078468186993084096345},
      {3.0, 10.0, 0.00067494901581504726333}, {0.7, 1000.0, 0.12098182611153651431},
      {10.0, 1.5, 3.8099265120802635271e-24}, {0.0, 1.0, 0.125}};
  for (const Ref& r : refs) {
    CAPTURE(r.h, r.a);
    CHECK_THAT(owens_t(r.h, r.a), WithinAbs(r.t, 2e-17 + 1e-14 * r.t));
    // Symmetries: T(−h, a) = T(h, a), T(h, −a) = −T(h, a).
    CHECK(owens_t(-r.h, r.a) == owens_t(r.h, r.a));
    CHECK(owens_t(r.h, -r.a) == -owens_t(r.h, r.a));
  }
  // Closed forms: T(h, 1) = Φ(h)Φ(−h)/2, T(0, a) = atan(a)/(2π), T(h, ∞) = Φ(−|h|)/2.
  for (double h : {0.0, 0.3, 1.0, 2.7, 6.0}) {
    CHECK_THAT(owens_t(h, 1.0), WithinAbs(0.5 * normal_cdf(h) * normal_cdf(-h), 1e-17));
    CHECK_THAT(owens_t(h, kInf), WithinAbs(0.5 * normal_cdf(-h), 1e-17));
    CHECK_THAT(owens_t(h, -kInf), WithinAbs(-0.5 * normal_cdf(-h), 1e-17));
  }
  for (double a : {0.01, 0.5, 3.0, 100.0})
    CHECK_THAT(owens_t(0.0, a), WithinAbs(std::atan(a) / (2 * kPi), 6e-17));
  CHECK(owens_t(50.0, 0.5) == 0.0);
  CHECK(std::isnan(owens_t(std::numeric_limits<double>::quiet_NaN(), 1.0)));
}

TEST_CASE("Owen's T agrees with Boost.Math on a grid", "[exact_2d][owens_t]") {
  double worst = 0.0;
  for (double h = 0.0; h < 9.0; h += 0.173)
    for (double a = -4.0; a < 4.0; a += 0.0917) {
      const double ours = owens_t(h, a);
      const double boost = boost::math::owens_t(h, a);  // long-double evaluation
      worst = std::max(worst, std::abs(ours - boost));
    }
  CHECK(worst < 2e-16);
}

TEST_CASE("Owen's T: method boundaries and the Gauss-Legendre region against Boost.Math",
          "[exact_2d][owens_t]") {
  // Patefield–Tandy's h and a range limits, where the method lookup switches (each limit
  // belongs to the range below it), and a fine grid over T5's region h ∈ (1.6, 3.4],
  // a ∈ (0.36, 1) (13 Gauss–Legendre nodes through the inline exp).
  const double hs[] = {0.02, 0.06, 0.09, 0.125, 0.26, 0.4, 0.6,
                       1.6,  1.7,  2.33, 2.4,   3.36, 3.4, 4.8};
  const double as[] = {0.025, 0.09, 0.15, 0.36, 0.5, 0.9, 0.99999};
  double worst = 0.0;
  for (double h : hs)
    for (double a : as)
      for (double dh : {-1e-12, 0.0, 1e-12})
        for (double da : {-1e-12, 0.0, 1e-12}) {
          const double x = h + dh, y = a + da;
          worst = std::max(worst, std::abs(owens_t(x, y) - boost::math::owens_t(x, y)));
        }
  CHECK(worst < 2e-16);
  worst = 0.0;
  for (double h = 1.6; h <= 3.41; h += 0.0113)
    for (double a = 0.36; a < 1.0; a += 0.0071)
      worst = std::max(worst, std::abs(owens_t(h, a) - boost::math::owens_t(h, a)));
  CHECK(worst < 1e-16);
}

TEST_CASE("exact-2d: random polygons against the log-space quadrature, repeated and parallel rows",
          "[exact_2d]") {
  // The pairwise edge construction on random polygons (3–10 rows, some two-sided), checked
  // against the quadrature of cross-sections, which shares none of it.
  RandomStream rng(20261222, 3);
  auto random_rows = [&](int m) {
    LinearConstraints c;
    c.A.resize(m, 2);
    c.lower.resize(m);
    c.upper.resize(m);
    for (int i = 0; i < m; ++i) {
      const double angle = 2.0 * kPi * rng.uniform();
      c.A(i, 0) = std::cos(angle);
      c.A(i, 1) = std::sin(angle);
      c.upper[i] = 0.2 + 2.5 * rng.uniform();
      c.lower[i] = rng.uniform() < 0.3 ? -(0.2 + 2.5 * rng.uniform()) : -kInf;
    }
    return c;
  };
  int polygons = 0;
  double worst = 0.0;
  for (int k = 0; k < 300; ++k) {
    const LinearConstraints c = random_rows(3 + k % 8);
    const MassEstimate t = mass(standard2(), c, Exact2dPath::kOwensT);
    const MassEstimate q = mass(standard2(), c, Exact2dPath::kLogQuadrature);
    CAPTURE(k, t.probability, q.probability);
    REQUIRE(t.status == q.status);
    if (t.status == MassStatus::kEmpty) continue;
    ++polygons;
    worst = std::max(worst, std::abs(t.probability - q.probability));
  }
  CHECK(polygons > 200);
  CHECK(worst < 1e-14);
  // Repeated rows (the same normal with other limits, or scaled by 1 + 1e-15) and a row
  // parallel within 1e-14: the polygon of the tightest limits, whatever the order of the rows.
  worst = 0.0;
  for (int k = 0; k < 200; ++k) {
    const LinearConstraints base = random_rows(3 + k % 6);
    LinearConstraints c = base;
    const int m = base.rows();
    c.A.conservativeResize(m + 3, 2);
    c.lower.conservativeResize(m + 3);
    c.upper.conservativeResize(m + 3);
    c.A.row(m) = base.A.row(0);
    c.lower[m] = base.lower[0] - 0.1;
    c.upper[m] = base.upper[0] + 0.3;
    c.A.row(m + 1) = base.A.row(1) * (1.0 + 1e-15);
    c.lower[m + 1] = -kInf;
    c.upper[m + 1] = base.upper[1] * (1.0 + 1e-15);
    c.A(m + 2, 0) = base.A(2, 0) + 1e-14;
    c.A(m + 2, 1) = base.A(2, 1);
    c.lower[m + 2] = -kInf;
    c.upper[m + 2] = base.upper[2] + 0.5;
    // The same rows in reverse order: ties between parallel rows are broken by index.
    LinearConstraints r = c;
    r.A = c.A.colwise().reverse();
    r.lower = c.lower.reverse();
    r.upper = c.upper.reverse();
    const MassEstimate p = mass(standard2(), base, Exact2dPath::kOwensT);
    for (const LinearConstraints* v : {&c, &r}) {
      const MassEstimate e = mass(standard2(), *v, Exact2dPath::kOwensT);
      CAPTURE(k, p.probability, e.probability);
      REQUIRE(e.status == p.status);
      worst = std::max(worst, std::abs(e.probability - p.probability));
    }
  }
  CHECK(worst < 1e-14);
}

TEST_CASE("exact-2d: reference polytopes of datasets/cdf-cases/README.md", "[exact_2d]") {
  const Gaussian& g = standard2();
  Eigen::MatrixXd A(3, 2);
  // P1: x ≥ 0, y ≥ 0, x + y ≤ 1 → 2(1/8 − T(1/√2, 1)).
  A << -1, 0, 0, -1, 1, 1;
  const MassEstimate p1 = mass(g, upper_rows(A, Eigen::Vector3d(0, 0, 1)));
  CHECK_THAT(p1.probability, WithinAbs(0.0677300307008491, 2e-16));
  CHECK(p1.path == "owens-t");
  CHECK(p1.error < 1e-14);
  // P2: 45° wedge at the origin (origin on the boundary): 1/8.
  A << -1, 0, 0, -1, -1, 1;
  CHECK_THAT(mass(g, upper_rows(A, Eigen::Vector3d(0, 0, 0))).probability, WithinAbs(0.125, 1e-16));
  // P2b: a redundant third row: 1/4.
  A << -1, 0, 0, -1, -1, -1;
  CHECK_THAT(mass(g, upper_rows(A, Eigen::Vector3d(0, 0, 0))).probability, WithinAbs(0.25, 1e-16));
  // P3: regular hexagon, inradius 1 and 2: 1 − 12 T(r, 1/√3).
  CHECK_THAT(mass(g, regular_polygon(6, 1.0)).probability, WithinAbs(0.4231530446692407, 1e-15));
  CHECK_THAT(mass(g, regular_polygon(6, 2.0)).probability, WithinAbs(0.8878168857219026, 1e-15));
  // P4: correlated, shifted, m = 5.
  Eigen::Matrix2d S;
  S << 2.0, 0.6, 0.6, 1.0;
  const Gaussian g4(Eigen::Vector2d(0.5, -0.3), S);
  Eigen::MatrixXd A4(5, 2);
  A4 << 1, 0, -1, 0, 0, 1, 0, -1, 1, 1;
  Eigen::VectorXd b4(5);
  b4 << 2, 1, 1.5, 1, 2.5;
  CHECK_THAT(mass(g4, upper_rows(A4, b4)).probability, WithinAbs(0.509573733565649, 1e-14));
  // P5 and P5b: tails, full relative accuracy through the log-space path.
  A << -1, 0, 0, -1, 1, 1;
  const MassEstimate p5 = mass(g, upper_rows(A, Eigen::Vector3d(-4, -4, 9)));
  CHECK(p5.path == "log-quadrature");
  CHECK_THAT(p5.probability, WithinRel(9.437288314716792e-10, 1e-13));
  const MassEstimate p5b = mass(g, upper_rows(A, Eigen::Vector3d(-10, -10, 21)));
  CHECK(p5b.path == "log-quadrature");
  CHECK_THAT(p5b.probability, WithinRel(5.804246104641045e-47, 1e-13));
  CHECK(p5b.relative_error < 1e-9);
}

TEST_CASE("exact-2d: SciPy's and mvtnorm's 2-D boxes (B5, B6)", "[exact_2d]") {
  // B5: μ = (1, 3), Σ = [[1, 2], [2, 5]], P(X ≤ x, Y ≤ 3x − 2); 8 published decimals.
  Eigen::Matrix2d S;
  S << 1.0, 2.0, 2.0, 5.0;
  const Gaussian g(Eigen::Vector2d(1.0, 3.0), S);
  const double refs[] = {0.01262147, 0.05838989, 0.18389571, 0.40696599, 0.66470577};
  for (int i = 0; i < 5; ++i) {
    const double x = 0.5 * i;
    const LinearConstraints c = LinearConstraints::from_box(Eigen::Vector2d::Constant(-kInf),
                                                            Eigen::Vector2d(x, 3.0 * x - 2.0));
    CAPTURE(x);
    CHECK_THAT(mass(g, c).probability, WithinAbs(refs[i], 6e-9));
  }
  // B6: μ = (−5, −10), Σ = [[1, 1], [1, 2]], box [−4.048, 4.048] × [−10, −9]; mvtnorm's
  // bugfix test, error 1e-15.
  S << 1.0, 1.0, 1.0, 2.0;
  const Gaussian g6(Eigen::Vector2d(-5.0, -10.0), S);
  const LinearConstraints c6 =
      LinearConstraints::from_box(Eigen::Vector2d(-4.048, -10.0), Eigen::Vector2d(4.048, -9.0));
  CHECK_THAT(mass(g6, c6).probability, WithinAbs(0.042105545709399, 1e-14));
}

TEST_CASE("exact-2d: half-planes, quadrants, wedges and strips", "[exact_2d]") {
  const Gaussian& g = standard2();
  for (double c : {-30.0, -3.0, -0.2, 0.0, 0.7, 4.0}) {
    for (double angle : {0.0, 0.4, 2.0, -2.5}) {
      CAPTURE(c, angle);
      Eigen::MatrixXd A(1, 2);
      A << std::cos(angle), std::sin(angle);
      const MassEstimate e = mass(g, upper_rows(A, Eigen::VectorXd::Constant(1, c)));
      CHECK(e.path == "interval");
      CHECK_THAT(e.log_probability, WithinRel(log_normal_cdf(c), 1e-14));
    }
  }
  // Quadrant P(x ≤ a, y ≤ b) = Φ(a)Φ(b), rotated: exact with unbounded edges, no clipping box.
  for (double a : {-2.0, 0.5, 3.0})
    for (double b : {-1.0, 1.5}) {
      const LinearConstraints q =
          LinearConstraints::from_box(Eigen::Vector2d::Constant(-kInf), Eigen::Vector2d(a, b));
      for (double angle : {0.0, 0.3, 1.9}) {
        CAPTURE(a, b, angle);
        CHECK_THAT(mass(g, rotated(q, angle)).probability,
                   WithinAbs(normal_cdf(a) * normal_cdf(b), 2e-16 * 8));
      }
    }
  // Wedges at the origin of angle θ: θ/(2π) (origin on the boundary, sector at infinity).
  for (double theta : {0.1, 1.0, kPi / 2, 2.5, 3.0}) {
    Eigen::MatrixXd A(2, 2);
    A << 0.0, -1.0, -std::sin(theta), std::cos(theta);  // y ≥ 0 and the ray at angle θ
    CAPTURE(theta);
    CHECK_THAT(mass(g, upper_rows(A, Eigen::Vector2d::Zero())).probability,
               WithinAbs(theta / (2 * kPi), 1e-15));
  }
  // A strip far out: 30 ≤ n·z ≤ 30.5 (parallel rows: the 1-D formula).
  Eigen::MatrixXd A(2, 2);
  A << 0.6, 0.8, -0.6, -0.8;
  const MassEstimate strip = mass(g, upper_rows(A, Eigen::Vector2d(30.5, -30.0)));
  CHECK(strip.path == "interval");
  CHECK_THAT(strip.log_probability, WithinRel(log_normal_interval(30.0, 30.5), 1e-14));
  // No rows: the whole plane.
  LinearConstraints none;
  none.A.resize(0, 2);
  none.lower.resize(0);
  none.upper.resize(0);
  CHECK(mass(g, none).probability == 1.0);
}

TEST_CASE("exact-2d: rotation invariance and path agreement", "[exact_2d]") {
  const Gaussian& g = standard2();
  Eigen::MatrixXd A(3, 2);
  A << -1, 0, 0, -1, 1, 1;
  const std::vector<LinearConstraints> cases = {
      upper_rows(A, Eigen::Vector3d(0, 0, 1)), upper_rows(A, Eigen::Vector3d(1, 0.5, 0.5)),
      upper_rows(A, Eigen::Vector3d(-1, -1.5, 4)), regular_polygon(5, 0.8, 0.1),
      regular_polygon(8, 2.5, 0.3)};
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const double p = mass(g, cases[i]).probability;
    for (double angle : {0.7, 2.2, -1.3}) {
      CAPTURE(i, angle);
      CHECK_THAT(mass(g, rotated(cases[i], angle)).probability, WithinAbs(p, 1e-15));
    }
    const MassEstimate t = mass(g, cases[i], Exact2dPath::kOwensT);
    const MassEstimate q = mass(g, cases[i], Exact2dPath::kLogQuadrature);
    CAPTURE(i);
    CHECK(t.path == "owens-t");
    CHECK(q.path == "log-quadrature");
    CHECK_THAT(q.probability, WithinRel(t.probability, 1e-12));
  }
}

TEST_CASE("exact-2d: far tails stay finite and accurate in log space", "[exact_2d]") {
  // P(x ≥ t, y ≥ t) for Σ = I is Φ(−t)²; at t = 40 it is 1.3e-699.
  for (double t : {6.0, 12.0, 40.0, 100.0}) {
    CAPTURE(t);
    const LinearConstraints q =
        LinearConstraints::from_box(Eigen::Vector2d::Constant(t), Eigen::Vector2d::Constant(kInf));
    const MassEstimate e = mass(standard2(), rotated(q, 0.4));
    CHECK(e.path == "log-quadrature");
    CHECK_THAT(e.log_probability, WithinRel(2.0 * log_normal_cdf(-t), 1e-13));
  }
  // Correlated quadrant far out against the one-factor integral (ρ = ½).
  Eigen::Matrix2d S;
  S << 1.0, 0.5, 0.5, 1.0;
  const Gaussian g(Eigen::Vector2d::Zero(), S);
  for (double t : {4.0, 9.0, 25.0}) {
    CAPTURE(t);
    const LinearConstraints q =
        LinearConstraints::from_box(Eigen::Vector2d::Constant(t), Eigen::Vector2d::Constant(kInf));
    const double ref = log_equicorrelated_box_probability(Eigen::Vector2d::Constant(t),
                                                          Eigen::Vector2d::Constant(kInf), 0.5);
    CHECK_THAT(mass(g, q).log_probability, WithinRel(ref, 1e-12));
  }
  // A small triangle near the mean (legs 1e-4, mass 6e-10): the Owen's-T sum is below
  // kExact2dTailMass, so the log path takes over; the two agree to the T-sum's accuracy.
  Eigen::MatrixXd A(3, 2);
  A << -1, 0, 0, -1, 1, 1;
  const LinearConstraints small = upper_rows(A, Eigen::Vector3d(0.5, 0.5, -1.0 + 1e-4));
  const MassEstimate thin = mass(standard2(), small);
  CHECK(thin.path == "log-quadrature");
  const MassEstimate by_t = mass(standard2(), small, Exact2dPath::kOwensT);
  CHECK_THAT(thin.probability, WithinAbs(by_t.probability, by_t.error));
  // Density × area to second order.
  CHECK_THAT(thin.probability, WithinRel(std::exp(-0.25) / (2 * kPi) * 5e-9, 1e-3));
}

TEST_CASE("exact-2d: empty and measure-zero regions", "[exact_2d]") {
  const Gaussian& g = standard2();
  Eigen::MatrixXd A(2, 2);
  A << 1, 0, -1, 0;
  // x ≤ −1 and x ≥ 1.
  CHECK(mass(g, upper_rows(A, Eigen::Vector2d(-1, -1))).status == MassStatus::kEmpty);
  // x ≤ 0 and x ≥ 0: a line.
  CHECK(mass(g, upper_rows(A, Eigen::Vector2d(0, 0))).status == MassStatus::kEmpty);
  // A point: x ≥ 0, y ≥ 0, x + y ≤ 0.
  Eigen::MatrixXd B(3, 2);
  B << -1, 0, 0, -1, 1, 1;
  const MassEstimate point = mass(g, upper_rows(B, Eigen::Vector3d(0, 0, 0)));
  CHECK(point.status == MassStatus::kEmpty);
  CHECK(point.log_probability == -kInf);
  // A segment: 0 ≤ x ≤ 0, 0 ≤ y ≤ 1.
  LinearConstraints seg =
      LinearConstraints::from_box(Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(0.0, 1.0));
  CHECK(mass(g, seg).status == MassStatus::kEmpty);
  // Wrong dimension.
  const Gaussian g3(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity());
  RandomStream rng(1, 1);
  CHECK_THROWS_WITH(
      make_exact_2d_estimator({})->estimate(
          g3, LinearConstraints::from_box(Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones()), rng),
      Contains("exact-2d needs d = 2, the case has d = 3"));
}

TEST_CASE("exact_3d_by_slices: P6 and P7", "[exact_2d]") {
  // P6: simplex x ≥ 0, x₁ + x₂ + x₃ ≤ 1, Σ = I.
  Eigen::MatrixXd A(4, 3);
  A << -1, 0, 0, 0, -1, 0, 0, 0, -1, 1, 1, 1;
  const Gaussian g(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity());
  const MassEstimate p6 = exact_3d_by_slices(g, upper_rows(A, Eigen::Vector4d(0, 0, 0, 1)));
  CHECK_THAT(p6.probability, WithinRel(0.009135573425445707, 1e-12));
  // P7: cut cube, μ = (0.2, −0.1, 0.3), correlated Σ.
  Eigen::Matrix3d S;
  S << 1, .5, .2, .5, 2, -.3, .2, -.3, 1.5;
  const Gaussian g7(Eigen::Vector3d(0.2, -0.1, 0.3), S);
  LinearConstraints c;
  c.A.resize(4, 3);
  c.A << 1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 1, 1;
  c.lower = Eigen::Vector4d(-1, -1, -1, -kInf);
  c.upper = Eigen::Vector4d(1, 1, 1, 1);
  CHECK_THAT(exact_3d_by_slices(g7, c).probability, WithinRel(0.17379032942129446, 1e-12));
}

TEST_CASE("exact_3d_by_slices: a thin safe part of mass 4e-14 stays cheap and agrees with tilting",
          "[exact_2d]") {
  // The safe part of leaf 00110100 of the verify study's full-tier case f052 (d = 3), white
  // coordinates. Its segments were asked for 1e-10 of the total mass, 4e-24, far below the
  // 2-D masses' rounding noise: every segment recursed to the depth limit and the case ran for
  // more than 20 minutes. Now 210 evaluations.
  const double rows[10][5] = {
      {1, 0, 0, -3.5, 3.5},
      {-0.34569138376262099, 0.93834826540697791, 0, -3.4999999999999991, 3.5000000000000004},
      {-0.30337404808722401, 0.11543074528099845, 0.94585407436403424, -3.5000000000000009,
       3.5000000000000009},
      {-0.21911904087818082, 0.26974536201453275, 0.93766960364313534, -kInf, 0.013536931800528295},
      {0.88854215412131676, -0.34514524131694968, 0.3022707441114918, -kInf, -0.22886822918328173},
      {-0.54283926296308471, 0.010708546007977961, 0.83976833807192919, -kInf, 0.46168495157133477},
      {-0.1290576221255218, 0.96399645608495965, -0.23249723186942392, -kInf, -0.69515067060981228},
      {0.97604194901007846, 0.009900144518604527, -0.21735708157572925, -kInf,
       -0.48853097815118768},
      {0.26812050302585777, 0.08506876168201441, -0.95962216608572026, -kInf, -0.34475396574395051},
      {-0.5072741134772204, 0.10531858570130921, 0.85532506645238471, -kInf, 0.086035876135636555}};
  const LinearConstraints c = rows_3d(rows);
  const Gaussian g(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity());
  const MassEstimate e = exact_3d_by_slices(g, c);
  CAPTURE(e.probability, e.error, e.samples);
  CHECK(e.samples < 20000);
  // Tilting with 2·10⁶ samples (independent, importance sampling): 4.36487e-14 ± 1.5e-17.
  CHECK(std::abs(e.probability - 4.3648705304e-14) <= 5 * 1.51e-17);
}

TEST_CASE("exact-2d log-quadrature: a 1e-4-wide triangle costs a few rules, not 344 000 points",
          "[exact_2d]") {
  // A slice of a verify full-tier d = 3 reference (case f062) near a vertex of its polytope:
  // a triangle of mass 1.5e-9, 1.5e-4 wide in the integration variable. Boost's recursive
  // Gauss–Kronrod driver bisected both pieces to its depth limit (344 068 evaluations, 40 ms).
  const double t = -3.0919;
  const double A[4][3] = {{1, 0, 0},
                          {-0.402722, 0.915322, 0},
                          {0.414628, -0.154085, 0.896851},
                          {-0.896744, 0.071358, -0.436760}};
  const double lo[4] = {-2.32432, -1.87483, -1.71201, -0.655704};
  const double hi[4] = {2.46868, 1.27809, 2.16476, -0.249935};
  LinearConstraints s;
  s.A.resize(4, 2);
  s.lower.resize(4);
  s.upper.resize(4);
  for (int i = 0; i < 4; ++i) {
    const double n = std::hypot(A[i][0], A[i][1]);
    s.A(i, 0) = A[i][0] / n;
    s.A(i, 1) = A[i][1] / n;
    s.lower[i] = (lo[i] - A[i][2] * t) / n;
    s.upper[i] = (hi[i] - A[i][2] * t) / n;
  }
  const MassEstimate q = exact_2d_white_mass(s, Exact2dPath::kLogQuadrature);
  const MassEstimate o = exact_2d_white_mass(s, Exact2dPath::kOwensT);
  CAPTURE(q.probability, q.error, q.samples, o.probability, o.error);
  CHECK(q.samples < 2000);
  CHECK(q.probability > 1e-9);
  CHECK(std::abs(q.probability - o.probability) <= q.error + o.error);
  CHECK(q.relative_error < 1e-10);
}

TEST_CASE("exact_3d_by_slices: a leaf's safe part with thin end slices stays cheap", "[exact_2d]") {
  // From the verify full tier's case f062 (d = 3, correlated Gaussian): one of the 12
  // estimator-accuracy references of the case, which together took 40 minutes. The outer
  // integral needed 772 506 slice masses (15 s), each near-vertex slice up to 344 000
  // integrand points.
  const Eigen::Vector3d mean(-0.77744165396632381, 0.40968780146558731, -0.38367614754849266);
  Eigen::Matrix3d cov;
  cov << 1.0921208949246199, -0.23356958514428353, 0.57596481001459232, -0.23356958514428353,
      0.30800060601770052, -0.22722286207226552, 0.57596481001459232, -0.22722286207226552,
      1.7668665179394383;
  const double rows[13][5] = {
      {1, 0, 0, -3.2064590819830827, 1.8024400086569496},
      {0, 1, 0, -0.6308022992821074, 1.1189975144276907},
      {0, 0, 1, -2.6593425539060593, 2.4937961152482488},
      {-4.0957350466696152, -0.04452843418398774, -2.2516599160638102, -kInf, 0.078632879742149692},
      {-1.1939345267053738, -0.085280310736070106, -5.0409077281486265, -kInf,
       0.026017227748166012},
      {3.360175668031844, -1.7938522597112654, -1.3919893002637698, -kInf, -0.00073221444842860709},
      {-2.4896092046340659, -1.6060202559484904, -1.667879798559126, -kInf, -0.0072304148630920016},
      {0.024744653622110781, -0.38177879883699017, -4.2976192011764667, -kInf,
       -0.078738376716833272},
      {-3.6684886414722397, -0.58305130590654086, -0.087152904007851167, -kInf,
       -0.17317475113158898},
      {1.1157115918539284, -0.66692541764289415, -2.4786978517559555, -kInf,
       -0.00078952642912540484},
      {0.81351987885425037, 1.3270080777362394, -2.1305782624926319, -kInf, 0.10584895945227901},
      {1.2731958098309166, 2.2743126659588979, 0.93397598155852235, -kInf, 0.23668225810991902},
      {1.1805274063423585, -1.6660356144668302, 1.1331303607154, -kInf, -0.047441856344241369}};
  const LinearConstraints c = rows_3d(rows);
  const Gaussian g(mean, cov);
  const MassEstimate e = exact_3d_by_slices(g, c);
  CAPTURE(e.probability, e.error, e.samples);
  CHECK(e.samples < 20000);
  CHECK(e.relative_error < 1e-8);
  // Tilting with 2·10⁶ samples (seed 20261213, stream 1): 4.02195335e-8 ± 1.28e-11.
  CHECK(std::abs(e.probability - 4.0219533471504304e-08) <= 5 * 1.28e-11);
}

TEST_CASE("fuzz finding: a polygon ~1e10 sigma out under a tiny covariance (log-quadrature)",
          "[exact_2d]") {
  // fuzz_mass: σ = 2.4e-4 and 3.1e-5, the region's nearest point ~9e9 σ away, so that the
  // log-integrand is ~-4e19 and its rounding (~1e4) overflowed exp(f − M): p and log p were +∞.
  Eigen::MatrixXd A(3, 2);
  A << 1.0, -0.02790069580078125,  //
      0.0008609294891357422, 0.0,  //
      -0.0008609294891357422, -0.0;
  const Eigen::VectorXd b =
      (Eigen::VectorXd(3) << 0.003505229949951172, 14.4130859375, -6.66845703125).finished();
  const Eigen::Vector2d mean(6.66845703125, -0.00010734051465988159);
  const Eigen::Vector2d var(5.996979357547616e-08, 9.313225746154785e-10);
  const Gaussian g(mean, var.asDiagonal().toDenseMatrix());
  const MassEstimate e = mass(g, upper_rows(A, b));
  CAPTURE(e.probability, e.log_probability, e.path);
  REQUIRE(e.status == MassStatus::kOk);
  CHECK(e.probability >= 0.0);
  CHECK(e.probability <= 1.0);
  CHECK(e.error >= 0.0);
  // The nearest point is the vertex x₁ = 6.668…/8.609e-4, x₂ = (x₁ − b₀)/0.0279: log p is
  // −d²/2 up to O(log d), far inside a relative 1e-9.
  const double x1 = 6.66845703125 / 0.0008609294891357422;
  const double x2 = (x1 - 0.003505229949951172) / 0.02790069580078125;
  const double z1 = (x1 - mean[0]) / std::sqrt(var[0]), z2 = (x2 - mean[1]) / std::sqrt(var[1]);
  const double log_tail = -0.5 * (z1 * z1 + z2 * z2);
  REQUIRE(log_tail < -1e19);
  CHECK(std::abs(e.log_probability - log_tail) <= 1e-9 * std::abs(log_tail));
}
