// Tests of genz.cpp: the structure of Genz's reduction (grouping, d − 1 integration
// dimensions, equivalence), and every reference case of datasets/cdf-cases/README.md in genz's
// domain against its stated accuracy. A value passes when |estimate − reference| ≤ (5/3)·error +
// the reference's own uncertainty: error is 3σ over 10 shifts, so (5/3)·error is 5σ (false-alarm
// probability below 1e-3 per case even with the t₉ tails of 10 shifts).
#include "constellation/genz.hpp"

#include <Eigen/Dense>
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <vector>

#include "constellation/normal.hpp"
#include "support/helpers.hpp"
#include "support/slice_quadrature.hpp"

using namespace constellation;
using Catch::Matchers::WithinAbs;
using Catch::Matchers::WithinRel;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

using constellation::test::upper_rows;

MassEstimate genz(const Gaussian& g, const LinearConstraints& c, std::int64_t samples = 20000,
                  std::uint64_t seed = 20261213) {
  RandomStream rng(seed, derive_stream(StreamPurpose::kMassEstimate, 3));
  EstimatorOptions o;
  o.samples = samples;
  return make_genz_estimator(o)->estimate(g, c, rng);
}

// |p − ref| ≤ (5/3)·error + ref_error.
void check_close(const MassEstimate& e, double ref, double ref_error = 0.0) {
  CAPTURE(e.probability, ref, e.error, e.relative_error);
  REQUIRE(e.status == MassStatus::kOk);
  CHECK(std::abs(e.probability - ref) <= 5.0 / 3.0 * e.error + ref_error);
}

Eigen::MatrixXd equicorrelation(int d, double rho) {
  Eigen::MatrixXd S = Eigen::MatrixXd::Constant(d, d, rho);
  S.diagonal().setOnes();
  return S;
}

const Gaussian standard(int d) {
  return Gaussian(Eigen::VectorXd::Zero(d), Eigen::MatrixXd::Identity(d, d));
}

// x_{i+1} − x_i ≤ 0 and −x_i ≤ 0 (cdf-cases P8): 1/(2^d d!).
LinearConstraints ordering_with_signs(int d) {
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2 * d - 1, d);
  for (int i = 0; i + 1 < d; ++i) {
    A(i, i + 1) = 1.0;
    A(i, i) = -1.0;
  }
  for (int i = 0; i < d; ++i) A(d - 1 + i, i) = -1.0;
  return upper_rows(A, Eigen::VectorXd::Zero(2 * d - 1));
}

// All pairwise orders x_j − x_i ≤ 0 for i < j (cdf-cases P9): 1/d!.
LinearConstraints all_orders(int d) {
  const int m = d * (d - 1) / 2;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(m, d);
  int r = 0;
  for (int i = 0; i < d; ++i)
    for (int j = i + 1; j < d; ++j) {
      A(r, j) = 1.0;
      A(r, i) = -1.0;
      ++r;
    }
  return upper_rows(A, Eigen::VectorXd::Zero(m));
}

double factorial(int d) {
  double f = 1.0;
  for (int k = 2; k <= d; ++k) f *= k;
  return f;
}

}  // namespace

TEST_CASE("genz_reduce: box rows merge, d − 1 dimensions, equivalent constraints", "[genz]") {
  // A 3-D box given as six one-sided rows, plus a cut: m = 7 > d = 3.
  Eigen::MatrixXd B(7, 3);
  B << 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0.6, 0.0, 0.8;
  Eigen::VectorXd u(7);
  u << 1.0, 0.5, 2.0, 1.0, 0.3, 1.5, 0.9;
  LinearConstraints w = upper_rows(B, u);
  const GenzReduction red = genz_reduce(w);
  REQUIRE(red.dim == 3);  // three groups: integration over 2 dimensions, not m − 1 = 6
  REQUIRE(red.group_begin.size() == 4);
  CHECK(red.group_begin.back() == 7);
  // The two rows of each box coordinate share their last non-zero column (the reflections
  // keep a unit row's structure when it is chosen as pivot): every group has ≥ 2 rows.
  for (int j = 0; j < 3; ++j) CHECK(red.group_begin[j + 1] - red.group_begin[j] >= 2);
  // H is orthogonal.
  CHECK((red.rotation.transpose() * red.rotation - Eigen::Matrix3d::Identity()).norm() < 1e-14);
  // Equivalence: z ∈ region ⇔ y = Hᵀ z satisfies the grouped rows.
  RandomStream rng(2, 2);
  for (int t = 0; t < 500; ++t) {
    const Eigen::Vector3d z = rng.normal_vector(3);
    const Eigen::Vector3d y = red.rotation.transpose() * z;
    bool in_reduced = true;
    for (int r = 0; r < 7; ++r) {
      const int j = red.group[r];
      const double v = y[j] + red.coeffs.row(r).dot(y);
      CHECK(red.coeffs.row(r).tail(3 - j).norm() == 0.0);
      in_reduced &= v >= red.lower[r] && v <= red.upper[r];
    }
    CHECK(in_reduced == w.contains(z));
  }
  // m < d: two rows in d = 4 give two groups.
  Eigen::MatrixXd C(2, 4);
  C << 0.5, 0.5, 0.5, 0.5, 0.0, 0.6, 0.0, 0.8;
  CHECK(genz_reduce(upper_rows(C, Eigen::Vector2d(1.0, 0.0))).dim == 2);
}

TEST_CASE("genz: boxes of datasets/cdf-cases/README.md (B1–B9)", "[genz]") {
  // B1: d = 3, published correlations; TVPACK(1e-12) and Miwa 0.8279848975.
  Eigen::Matrix3d R1;
  R1 << 1, 3. / 5, 1. / 3, 3. / 5, 1, 11. / 15, 1. / 3, 11. / 15, 1;
  const Gaussian g1(Eigen::Vector3d::Zero(), R1);
  check_close(genz(g1, LinearConstraints::from_box(Eigen::Vector3d::Constant(-kInf),
                                                   Eigen::Vector3d(1, 4, 2))),
              0.8279848975, 1e-10);
  // B1o: orthant, exact (asin formula).
  check_close(genz(g1, LinearConstraints::from_box(Eigen::Vector3d::Zero(),
                                                   Eigen::Vector3d::Constant(kInf))),
              0.26876068085314925);
  // B4: SciPy's test_R_values (R mnormt values, confirmed to 2.6e-6 by scipy 1.10.1).
  Eigen::Matrix3d S4;
  S4 << 1, 2, 0, 2, 5, 0.5, 0, 0.5, 3;
  const Gaussian g4(Eigen::Vector3d(1, 3, 2), S4);
  const double b4[5][4] = {{0.0, -2.0, -0.41614684, 0.0017866215},
                           {0.5, -0.5, 1.37758256, 0.0267142892},
                           {1.0, 1.0, 1.54030231, 0.0857098761},
                           {1.5, 2.5, 0.69885638, 0.1063242573},
                           {2.0, 4.0, 1.34635638, 0.2501068509}};
  for (const auto& r : b4)
    check_close(genz(g4, LinearConstraints::from_box(Eigen::Vector3d::Constant(-kInf),
                                                     Eigen::Vector3d(r[0], r[1], r[2]))),
                r[3], 5e-6);
  // B6 (d = 2 through genz): 0.042105545709399.
  Eigen::Matrix2d S6;
  S6 << 1, 1, 1, 2;
  check_close(
      genz(Gaussian(Eigen::Vector2d(-5, -10), S6),
           LinearConstraints::from_box(Eigen::Vector2d(-4.048, -10), Eigen::Vector2d(4.048, -9))),
      0.042105545709399);
  // B7 a–c: mvtnorm's regtest-TVPACK correlation; TVPACK(1e-14) values.
  Eigen::Matrix3d R7;
  R7 << 1, .39012287958164832, -.11879248158982872, .39012287958164832, 1, .23933455463351394,
      -.11879248158982872, .23933455463351394, 1;
  const Gaussian g7(Eigen::Vector3d::Zero(), R7);
  check_close(
      genz(g7, LinearConstraints::from_box(
                   Eigen::Vector3d::Constant(-kInf),
                   Eigen::Vector3d(4.3954353539257012, 0.9170962264341237, 1.4819643030965570))),
      0.77339489144183, 1e-13);
  check_close(
      genz(g7, LinearConstraints::from_box(
                   Eigen::Vector3d(0.48156219085020552, 0.17479222173893694, 0.21838764044547326),
                   Eigen::Vector3d::Constant(kInf))),
      0.082715586017698, 1e-13);
  const Gaussian g7c(Eigen::Vector3d(12.9771576258809596, 16.2986151679399036, 0.7335442452801777),
                     R7);
  check_close(
      genz(g7c, LinearConstraints::from_box(
                    Eigen::Vector3d::Constant(-kInf),
                    Eigen::Vector3d(14.1332748713938745, 18.0879451858964515, 1.2169076520128561))),
      0.58243400598910, 1e-13);
  // B8 (Botev §5.1 Example I): precision ½(I + 11ᵀ), box [½, 1]^d; 25-digit values.
  const std::vector<std::pair<int, double>> b8 = {{2, 0.01489631388606450747510203},
                                                  {3, 0.001077321645861562743078148},
                                                  {5, 2.451691596984394242873498e-6},
                                                  {10, 8.56248967736346261889415e-15}};
  for (const auto& [d, ref] : b8) {
    CAPTURE(d);
    const Eigen::MatrixXd Q = 0.5 * (Eigen::MatrixXd::Identity(d, d) + Eigen::MatrixXd::Ones(d, d));
    const Gaussian g(Eigen::VectorXd::Zero(d), Q.inverse());
    check_close(genz(g, LinearConstraints::from_box(Eigen::VectorXd::Constant(d, 0.5),
                                                    Eigen::VectorXd::Constant(d, 1.0))),
                ref);
  }
  // B9 (Example II): precision 2^{−|i−j|} within the band |i − j| ≤ d/2, box [0, 1]^d.
  const std::vector<std::pair<int, double>> b9 = {{2, 0.09121878147964991547559589},
                                                  {3, 0.02307072735939417709903235},
                                                  {5, 1.4884605555e-3},
                                                  {10, 1.3490026225e-6}};
  for (const auto& [d, ref] : b9) {
    CAPTURE(d);
    Eigen::MatrixXd Q = Eigen::MatrixXd::Zero(d, d);
    for (int i = 0; i < d; ++i)
      for (int j = 0; j < d; ++j)
        if (2 * std::abs(i - j) <= d) Q(i, j) = std::pow(2.0, -std::abs(i - j));
    const Gaussian g(Eigen::VectorXd::Zero(d), Q.inverse());
    check_close(
        genz(g, LinearConstraints::from_box(Eigen::VectorXd::Zero(d), Eigen::VectorXd::Ones(d))),
        ref, 1e-10 * ref);
  }
}

TEST_CASE("genz: equicorrelated boxes and tails (B2, B2', B3, B10, B11)", "[genz]") {
  check_close(genz(Gaussian(Eigen::VectorXd::Zero(5), equicorrelation(5, 0.5)),
                   LinearConstraints::from_box(Eigen::VectorXd::Constant(5, -1.0),
                                               Eigen::VectorXd::Constant(5, 3.0))),
              0.58004765169601);
  check_close(genz(Gaussian(Eigen::VectorXd::Zero(10), equicorrelation(10, 0.5)),
                   LinearConstraints::from_box(Eigen::VectorXd::Constant(10, -1.0),
                                               Eigen::VectorXd::Constant(10, 3.0))),
              0.44971313399688);
  for (int d : {2, 3, 5, 8, 10}) {
    CAPTURE(d);
    check_close(genz(Gaussian(Eigen::VectorXd::Zero(d), equicorrelation(d, 0.5)),
                     LinearConstraints::from_box(Eigen::VectorXd::Zero(d),
                                                 Eigen::VectorXd::Constant(d, kInf))),
                1.0 / (d + 1));
  }
  // Tails: genz is known to lose relative accuracy here (mvtnorm −10 % on B10); its error
  // must still cover the truth.
  check_close(genz(Gaussian(Eigen::VectorXd::Zero(10), equicorrelation(10, 0.5)),
                   LinearConstraints::from_box(Eigen::VectorXd::Constant(10, 3.0),
                                               Eigen::VectorXd::Constant(10, kInf))),
              1.3613003743e-7);
  const MassEstimate b10 = genz(Gaussian(Eigen::VectorXd::Zero(25), equicorrelation(25, 0.5)),
                                LinearConstraints::from_box(Eigen::VectorXd::Constant(25, 5.0),
                                                            Eigen::VectorXd::Constant(25, kInf)));
  check_close(b10, 3.0264669866e-17);
  CHECK(std::isfinite(b10.log_probability));
}

TEST_CASE("genz: the tent transform on kink-free boxes (B3 at d = 15 within 0.1 %), honest bar",
          "[genz]") {
  // Every group has one row (a box): no merged interval, no kink, so the lattice points are
  // tent-transformed. Measured over 200 seeds at the default 20 000 points: mean actual error
  // 0.024 % (0.082 % without the tent), worst 0.09 % (0.29 %); at 2 000 points 1.6 % of 1 000
  // seeds fell outside the 3σ bar (t₉: 1.5 %).
  const Gaussian g(Eigen::VectorXd::Zero(15), equicorrelation(15, 0.5));
  const LinearConstraints box =
      LinearConstraints::from_box(Eigen::VectorXd::Zero(15), Eigen::VectorXd::Constant(15, kInf));
  const int seeds = 40;
  double sum = 0.0, worst = 0.0;
  int outside = 0;
  for (int k = 0; k < seeds; ++k) {
    const MassEstimate e = genz(g, box, 20000, 500 + k);
    REQUIRE(e.reliable());
    const double err = std::abs(e.probability * 16.0 - 1.0);
    sum += err;
    worst = std::max(worst, err);
    outside += std::abs(e.probability - 1.0 / 16.0) > e.error;
  }
  CAPTURE(sum / seeds, worst, outside);
  CHECK(sum / seeds < 5e-4);
  CHECK(worst < 1e-3);
  CHECK(outside <= 2);
}

TEST_CASE("genz: polytopes with m > d (P1–P9)", "[genz]") {
  Eigen::MatrixXd A(3, 2);
  A << -1, 0, 0, -1, 1, 1;
  check_close(genz(standard(2), upper_rows(A, Eigen::Vector3d(0, 0, 1))), 0.0677300307008491);
  check_close(genz(standard(2), upper_rows(A, Eigen::Vector3d(-4, -4, 9))), 9.437288314716792e-10);
  const MassEstimate p5b = genz(standard(2), upper_rows(A, Eigen::Vector3d(-10, -10, 21)));
  check_close(p5b, 5.804246104641045e-47);
  CHECK(p5b.relative_error < 1e-2);  // finite and meaningful below 1e-46
  Eigen::MatrixXd A2(3, 2);
  A2 << -1, 0, 0, -1, -1, 1;
  check_close(genz(standard(2), upper_rows(A2, Eigen::Vector3d::Zero())), 0.125);
  // P3: hexagon, inradius 1.
  Eigen::MatrixXd H(6, 2);
  for (int k = 0; k < 6; ++k) {
    H(k, 0) = std::cos(k * M_PI / 3);
    H(k, 1) = std::sin(k * M_PI / 3);
  }
  check_close(genz(standard(2), upper_rows(H, Eigen::VectorXd::Ones(6))), 0.4231530446692407);
  // P6: 3-D simplex.
  Eigen::MatrixXd A6(4, 3);
  A6 << -1, 0, 0, 0, -1, 0, 0, 0, -1, 1, 1, 1;
  check_close(genz(standard(3), upper_rows(A6, Eigen::Vector4d(0, 0, 0, 1))), 0.009135573425445707);
  // P7: cut cube.
  Eigen::Matrix3d S7;
  S7 << 1, .5, .2, .5, 2, -.3, .2, -.3, 1.5;
  LinearConstraints c7;
  c7.A.resize(4, 3);
  c7.A << 1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 1, 1;
  c7.lower = Eigen::Vector4d(-1, -1, -1, -kInf);
  c7.upper = Eigen::Vector4d(1, 1, 1, 1);
  check_close(genz(Gaussian(Eigen::Vector3d(0.2, -0.1, 0.3), S7), c7), 0.17379032942129446);
}

TEST_CASE("genz: ordering identities for several d (P8, P9)", "[genz]") {
  for (int d : {3, 5, 7, 10}) {
    CAPTURE(d);
    // 1/(2^d d!) with m = 2d − 1 rows (d − 1 redundant).
    check_close(genz(standard(d), ordering_with_signs(d)), 1.0 / (std::pow(2.0, d) * factorial(d)));
    // 1/d! with m = d(d − 1)/2 rows.
    check_close(genz(standard(d), all_orders(d)), 1.0 / factorial(d));
  }
}

TEST_CASE("genz: an error target is met by doubling the lattice", "[genz]") {
  Eigen::MatrixXd A(4, 3);
  A << -1, 0, 0, 0, -1, 0, 0, 0, -1, 1, 1, 1;
  RandomStream rng(7, 7);
  EstimatorOptions o;
  o.samples = 1000;
  o.rel_error = 1e-4;
  const MassEstimate e = make_genz_estimator(o)->estimate(
      standard(3), upper_rows(A, Eigen::Vector4d(0, 0, 0, 1)), rng);
  CHECK(e.relative_error <= 1e-4);
  CHECK(e.iterations > 1);
  CHECK(std::abs(e.probability - 0.009135573425445707) <= 5.0 / 3.0 * e.error);
}

TEST_CASE("genz: reproducible per stream, one dimension is exact", "[genz]") {
  // Correlated (with Σ = I a box is a product: the integrand is constant and every shift gives
  // the exact value).
  const Gaussian g(Eigen::Vector3d::Zero(), equicorrelation(3, 0.4));
  const LinearConstraints c =
      LinearConstraints::from_box(Eigen::Vector3d(-1, 0, -2), Eigen::Vector3d(1, 1, 0.5));
  CHECK(genz(g, c, 4000, 11).probability == genz(g, c, 4000, 11).probability);
  CHECK(genz(g, c, 4000, 11).probability != genz(g, c, 4000, 12).probability);
  const Gaussian id(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity());
  CHECK_THAT(genz(id, c, 4000, 11).probability,
             WithinRel((normal_cdf(1) - normal_cdf(-1)) * (normal_cdf(1) - 0.5) *
                           (normal_cdf(0.5) - normal_cdf(-2)),
                       1e-13));
  // d = 1 (any m): no integration left, the merged interval is exact.
  const Gaussian g1(Eigen::VectorXd::Constant(1, 0.5), Eigen::MatrixXd::Constant(1, 1, 4.0));
  Eigen::MatrixXd A(3, 1);
  A << 1.0, -2.0, 0.5;
  const MassEstimate e = genz(g1, upper_rows(A, Eigen::Vector3d(2.0, 3.0, 10.0)));
  CHECK(e.error_kind == ErrorKind::kRounding);
  CHECK_THAT(e.probability, WithinRel(normal_cdf(0.75) - normal_cdf(-1.0), 1e-14));
}

TEST_CASE("genz: the first variable's mass, computed once per rule, on every side", "[genz]") {
  // The pivot is the interval of smallest mass; its Φ values do not depend on the draws and are
  // computed once (Plan::first): an interval on the upper side (mirrored), one straddling 0
  // narrowly (the erf branch), and one beyond double range (every point on the log path).
  const Gaussian id(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity());
  const auto mass = [](double l, double u) { return std::exp(log_normal_interval(l, u)); };
  for (const auto& [l0, u0] :
       {std::pair{1.5, 2.5}, std::pair{-0.01, 0.02}, std::pair{40.0, 41.0}}) {
    CAPTURE(l0, u0);
    const Eigen::Vector3d lo(l0, -1.0, -kInf), hi(u0, 2.0, 0.3);
    // Σ = I: a product, the integrand is constant and the estimate exact up to rounding.
    const MassEstimate e = genz(id, LinearConstraints::from_box(lo, hi), 3000, 5);
    CHECK_THAT(e.log_probability,
               WithinRel(log_normal_interval(l0, u0) + log_normal_interval(-1.0, 2.0) +
                             log_normal_cdf(0.3),
                         1e-12));
    if (u0 < 30.0)
      CHECK_THAT(e.probability, WithinRel(mass(l0, u0) * mass(-1.0, 2.0) * normal_cdf(0.3), 1e-12));
    // Correlated: the box and its mirror image have the same mass; the first interval is drawn
    // from on the mirrored side in one of them.
    const Gaussian g(Eigen::Vector3d::Zero(), equicorrelation(3, 0.5));
    const MassEstimate a = genz(g, LinearConstraints::from_box(lo, hi), 20000, 6);
    const MassEstimate b = genz(g, LinearConstraints::from_box(-hi, -lo), 20000, 7);
    CAPTURE(a.log_probability, b.log_probability, a.relative_error, b.relative_error);
    REQUIRE(a.status == MassStatus::kOk);
    REQUIRE(b.status == MassStatus::kOk);
    CHECK(std::abs(a.log_probability - b.log_probability) <=
          5.0 / 3.0 * std::hypot(a.relative_error, b.relative_error) + 1e-12);
  }
}

namespace {

// A thin d = 2 leaf of the verify study (full tier, case f024, pattern 1001011001011111), in
// white coordinates (unit rows, z ~ N(0, I)). Mass 2.344e-4 by slice quadrature.
LinearConstraints thin_leaf() {
  Eigen::MatrixXd A(10, 2);
  A << 1, 0, -0.065168145193415142, 0.99787429711965725, -0.99972179859597354, 0.023586551507832221,
      -0.99099875441547491, 0.13387109003432113, 0.99721656040317652, -0.074559584612964594,
      -0.78547025646246948, -0.61889940718406133, 0.84898927749317721, -0.52841007437558651,
      0.9894045645931091, 0.1451847359825407, 0.85358240275509534, -0.5209578502209542,
      0.59551282857833532, -0.80334579789691452;
  LinearConstraints c;
  c.A = A;
  c.lower = Eigen::VectorXd::Constant(10, -kInf);
  c.upper.resize(10);
  c.upper << 3.5, 3.5000000000000004, -0.43197735897136286, -0.36673798518222062,
      0.46947028047058798, -0.4369117380487561, 0.04051361655424035, 0.72469517364429092,
      0.038139687720270432, -0.58038752442622277;
  c.lower[0] = -3.5;
  c.lower[1] = -3.5000000000000004;
  return c;
}

// A leaf of the verify study's quick tier (case q010, pattern 0111000111), white coordinates:
// the integrand is 0 on 98.6 % of [0, 1] and then linear with a kink. With the baker's transform
// genz reported 1.4e-8 relative at an actual 3.8e-7 here (z = −28).
LinearConstraints kinked_leaf() {
  Eigen::MatrixXd A(7, 2);
  A << 1, 0, 0, 1, 0.75216804640075186, -0.65897134230076837, 0.55610724684376811,
      -0.83111054018574704, -0.21097550742101034, 0.97749134792510928, -0.98644477251251239,
      -0.16409360372280751, -0.33250026901987328, 0.94310316037097019;
  LinearConstraints c;
  c.A = A;
  c.lower = Eigen::VectorXd::Constant(7, -kInf);
  c.lower[0] = c.lower[1] = -3.5;
  c.upper.resize(7);
  c.upper << 3.5, 3.5, 0.70349452627927567, 0.46468299332550828, -0.40578591147702997,
      0.061609345411433585, -0.50708205205063039;
  return c;
}

// ∫ φ(z₁) P(z₂ ∈ slice(z₁)) dz₁ by Gauss–Kronrod between the slice breakpoints.
double slice_reference(const LinearConstraints& W) {
  auto slice = [&](double z1) {
    double lo = -kInf, hi = kInf;
    for (int i = 0; i < W.rows(); ++i) {
      const double a1 = W.A(i, 0), a2 = W.A(i, 1);
      const double l = W.lower[i] - a1 * z1, u = W.upper[i] - a1 * z1;
      if (a2 == 0.0) {
        if (!(l <= 0.0 && 0.0 <= u)) return 0.0;
        continue;
      }
      if (a2 > 0) {
        lo = std::max(lo, l / a2);
        hi = std::min(hi, u / a2);
      } else {
        lo = std::max(lo, u / a2);
        hi = std::min(hi, l / a2);
      }
    }
    return lo < hi ? std::exp(log_normal_pdf(z1) + log_normal_interval(lo, hi)) : 0.0;
  };
  return test::integrate_slices(W, -40.0, 40.0, slice);
}

}  // namespace

TEST_CASE("genz: error bars are calibrated on thin and kinked leaves, with and without doubling",
          "[genz]") {
  // Over 10 shifts the t₉ law puts 1.5 % of estimates beyond 3σ (error = 3σ) and 8e-7 beyond
  // 12σ. Regressions this catches: the Kronecker sequence genz used before (|error| > 3σ in
  // 13 % of seeds on the thin leaf), the baker's transform (z = −28 on the kinked leaf) and
  // inverse-variance weighting of doubling levels (0.03 % reported at an actual 1 %).
  const Gaussian g = standard(2);
  const std::pair<const char*, LinearConstraints> leaves[] = {{"thin", thin_leaf()},
                                                              {"kinked", kinked_leaf()}};
  for (const auto& [name, c] : leaves) {
    const double ref = slice_reference(c);
    for (const double rel_target : {0.0, 2e-3}) {
      EstimatorOptions o;
      o.samples = 20000;
      o.rel_error = rel_target;
      const auto est = make_genz_estimator(o);
      int outside = 0;
      const int runs = 400;
      double worst = 0.0;
      for (int seed = 0; seed < runs; ++seed) {
        RandomStream rng(99, derive_stream(StreamPurpose::kMassEstimate, seed));
        const MassEstimate m = est->estimate(g, c, rng);
        worst = std::max(worst, std::abs(m.probability - ref) / (m.error / 3.0));
        if (std::abs(m.probability - ref) > m.error) ++outside;
      }
      CAPTURE(name, ref, rel_target, outside, worst);
      // Binomial(400, 0.015): mean 6, P(≥ 16) < 1e-3.
      CHECK(outside < 16);
      CHECK(worst < 12.0);
    }
  }
  CHECK_THAT(slice_reference(thin_leaf()), WithinRel(0.000234426994893, 1e-9));
  CHECK_THAT(slice_reference(kinked_leaf()), WithinRel(3.7199021954755e-05, 1e-9));
}
