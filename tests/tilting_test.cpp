// Minimax tilting (tilting.hpp): moments, the analytic Jacobian, the reduction, the estimator
// against the reference cases of datasets/cdf-cases/README.md (boxes B3, B8–B11 and the m > d
// polytopes P1, P5–P9), its upper bound, unbiasedness and error honesty over seeds, warm starts,
// the fallback solver, and the exact sampler against exact laws and rejection.
//
// Statistical thresholds: estimates must lie within 5 reported standard errors (two-sided
// false-failure probability 6e-7 per check for a normal estimate); KS tests use p > 1e-4.
#include "constellation/tilting.hpp"

#include <Eigen/Dense>
#include <boost/math/quadrature/gauss_kronrod.hpp>
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <vector>

#include "constellation/error.hpp"
#include "constellation/normal.hpp"
#include "constellation/truncated_sampler.hpp"
#include "constellation/verify/stats.hpp"

using namespace constellation;
namespace stats = constellation::verify::stats;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kZ = 5.0;     // |estimate − exact| ≤ kZ standard errors
constexpr double kKsP = 1e-4;  // KS p-value threshold

MatrixXd equicorrelated(int d, double rho) {
  return (1.0 - rho) * MatrixXd::Identity(d, d) + rho * MatrixXd::Ones(d, d);
}

Gaussian standard(int d) { return Gaussian(VectorXd::Zero(d), MatrixXd::Identity(d, d)); }

LinearConstraints upper_rows(const MatrixXd& A, const VectorXd& b) {
  return LinearConstraints{A, VectorXd::Constant(A.rows(), -kInf), b};
}

// P8: x_{i+1} − x_i ≤ 0 (i < d) and −x_i ≤ 0 (all i): m = 2d − 1, exact 1/(2^d d!).
LinearConstraints p8(int d) {
  MatrixXd A = MatrixXd::Zero(2 * d - 1, d);
  int r = 0;
  for (int i = 0; i + 1 < d; ++i, ++r) {
    A(r, i + 1) = 1.0;
    A(r, i) = -1.0;
  }
  for (int i = 0; i < d; ++i, ++r) A(r, i) = -1.0;
  return upper_rows(A, VectorXd::Zero(2 * d - 1));
}

// P9: all pairwise orders x_j − x_i ≤ 0 (i < j): m = d(d − 1)/2, exact 1/d!.
LinearConstraints p9(int d) {
  const int m = d * (d - 1) / 2;
  MatrixXd A = MatrixXd::Zero(m, d);
  int r = 0;
  for (int i = 0; i < d; ++i)
    for (int j = i + 1; j < d; ++j, ++r) {
      A(r, j) = 1.0;
      A(r, i) = -1.0;
    }
  return upper_rows(A, VectorXd::Zero(m));
}

// The triangle x ≥ t, y ≥ t, x + y ≤ s (P1: t = 0, s = 1; P5: 4, 9; P5b: 10, 21).
LinearConstraints triangle(double t, double s) {
  MatrixXd A(3, 2);
  A << -1, 0, 0, -1, 1, 1;
  return upper_rows(A, (VectorXd(3) << -t, -t, s).finished());
}

double factorial(int d) {
  double f = 1.0;
  for (int i = 2; i <= d; ++i) f *= i;
  return f;
}

// log P(X_i ≥ t ∀ i), X ~ N(0, equicorrelation ρ), by the one-factor representation
// X_i = √ρ W + √(1 − ρ) E_i: ∫ φ(w) Φ((√ρ w − t)/√(1 − ρ))^d dw, integrated in log space
// (scaled by the integrand's maximum) with adaptive Gauss–Kronrod.
double one_factor_log_orthant(int d, double rho, double t) {
  const double a = std::sqrt(rho), b = std::sqrt(1.0 - rho);
  auto logf = [&](double w) { return log_normal_pdf(w) + d * log_normal_cdf((a * w - t) / b); };
  double wmax = 0.0, fmax = -kInf;
  for (double w = -50.0; w <= 50.0; w += 0.01)
    if (logf(w) > fmax) {
      fmax = logf(w);
      wmax = w;
    }
  auto f = [&](double w) { return std::exp(logf(w) - fmax); };
  const double I = boost::math::quadrature::gauss_kronrod<double, 61>::integrate(
      f, wmax - 30.0, wmax + 30.0, 12, 1e-13);
  return fmax + std::log(I);
}

struct Check {
  double ratio;      // estimate / exact
  double rel_error;  // reported
  double log_upper;  // log of the upper bound
};

Check check_against(const Gaussian& g, const LinearConstraints& region, double log_exact,
                    std::int64_t n, std::uint64_t seed) {
  auto s = prepare_tilting(g, region);
  REQUIRE_FALSE(s->is_empty());
  RandomStream rng(seed, derive_stream(StreamPurpose::kMassEstimate, seed));
  const MassEstimate e = tilting_estimate(*s, n, rng);
  const double ratio = std::exp(e.log_probability - log_exact);
  CAPTURE(n, ratio - 1.0, e.relative_error, to_string(s->solve), s->kkt_residual);
  CHECK(std::abs(ratio - 1.0) <= kZ * e.relative_error);
  // The deterministic upper bound exp(ψ*) (paper eq. (10)); 1e-12 allows for rounding only.
  CHECK(e.log_upper_bound >= log_exact - 1e-12 * std::max(1.0, std::abs(log_exact)));
  return {ratio, e.relative_error, e.log_upper_bound};
}

// Empirical CDF comparisons for the samplers.
std::vector<double> coordinate(const MatrixXd& X, int i) {
  std::vector<double> v(X.cols());
  for (Eigen::Index j = 0; j < X.cols(); ++j) v[j] = X(i, j);
  return v;
}

}  // namespace

TEST_CASE("truncated moments match quadrature, also for narrow and far-tail intervals",
          "[tilting]") {
  const std::vector<std::pair<double, double>> cases = {
      {-1.0, 1.0},    {0.3, 0.3 + 1e-7}, {-2.0, -2.0 + 1e-3}, {5.0, kInf},
      {-kInf, -30.0}, {12.0, 12.2},      {-0.4, 0.1},         {30.0, 30.0 + 1e-9},
      {-kInf, kInf},  {2.0, 2.5},        {-3.0, 7.0},         {-kInf, 0.2}};
  for (const auto& [c, d] : cases) {
    CAPTURE(c, d);
    const TruncatedMoments m = truncated_moments(c, d);
    // Reference: the density φ(x)/Z relative to its maximum, on a finite range.
    const double lo = std::isfinite(c) ? c : std::min(d, 0.0) - 40.0;
    const double hi = std::isfinite(d) ? d : std::max(c, 0.0) + 40.0;
    const double x0 = std::clamp(0.0, lo, hi);
    auto f = [&](double x) { return std::exp(-0.5 * (x * x - x0 * x0)); };
    using GK = boost::math::quadrature::gauss_kronrod<double, 61>;
    const double mid = 0.5 * (lo + hi);
    const double i0 = GK::integrate(f, lo, hi, 12, 1e-13);
    const double i1 = GK::integrate([&](double x) { return (x - mid) * f(x); }, lo, hi, 12, 1e-13);
    const double mean = mid + i1 / i0;
    const double i2 =
        GK::integrate([&](double x) { return (x - mean) * (x - mean) * f(x); }, lo, hi, 12, 1e-13);
    const double var = i2 / i0;
    const double log_mass = std::log(i0) - 0.5 * x0 * x0 - 0.91893853320467274178;
    const double width = hi - lo;
    CHECK(m.log_mass == Approx(log_mass).epsilon(1e-9).margin(1e-15));
    CHECK(std::abs(m.mean - mean) <= 1e-9 * std::max(1.0, std::abs(mean)) + 1e-7 * width);
    CHECK(m.variance == Approx(var).epsilon(1e-6));
    CHECK(m.mean > c);
    CHECK(m.mean < d);
  }
}

TEST_CASE("the analytic gradient and Jacobian of psi match finite differences", "[tilting]") {
  // A correlated box (Botev's smooth case) and a polytope with merged rows.
  MatrixXd S(4, 4);
  S << 2, 0.5, 0.3, -0.2, 0.5, 1.5, 0.1, 0.4, 0.3, 0.1, 1.2, 0.2, -0.2, 0.4, 0.2, 1.0;
  const Gaussian g4(VectorXd::Zero(4), S);
  const LinearConstraints box = LinearConstraints::from_box(
      (VectorXd(4) << -1, 0.5, -kInf, 0).finished(), (VectorXd(4) << 1, 2, 1.5, kInf).finished());
  MatrixXd A(6, 3);
  A << 1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 1, 1, 1, -1, 0.5, -0.3, 0.2, 1;
  const LinearConstraints poly{A, (VectorXd(6) << -1, -1, -1, -kInf, -2, -kInf).finished(),
                               (VectorXd(6) << 2, 2, 2, 1.5, kInf, 1.0).finished()};
  const Gaussian g3((VectorXd(3) << 0.2, -0.1, 0.3).finished(), MatrixXd::Identity(3, 3));
  for (int which = 0; which < 2; ++which) {
    auto s = which == 0 ? prepare_tilting(g4, box) : prepare_tilting(g3, poly);
    REQUIRE(s->pivots >= 2);
    const int p = s->pivots - 1;
    // Points near the saddle (inside the region), away from kinks of the merged intervals.
    RandomStream rng(7, 11);
    for (int trial = 0; trial < 5; ++trial) {
      VectorXd y = s->y_star.head(p), mu = s->mu_star.head(p);
      for (int j = 0; j < p; ++j) {
        y[j] += 0.05 * rng.normal();
        mu[j] += 0.2 * rng.normal();
      }
      double psi;
      VectorXd F;
      MatrixXd J;
      REQUIRE(tilting_psi_system(*s, y, mu, &psi, &F, &J));
      CHECK((J - J.transpose()).cwiseAbs().maxCoeff() <= 1e-12);
      const double h = 1e-6;
      for (int k = 0; k < 2 * p; ++k) {
        VectorXd yp = y, ym = y, mp = mu, mm = mu;
        if (k < p) {
          yp[k] += h;
          ym[k] -= h;
        } else {
          mp[k - p] += h;
          mm[k - p] -= h;
        }
        double psi_p, psi_m;
        VectorXd Fp, Fm;
        REQUIRE(tilting_psi_system(*s, yp, mp, &psi_p, &Fp, nullptr));
        REQUIRE(tilting_psi_system(*s, ym, mm, &psi_m, &Fm, nullptr));
        CAPTURE(which, trial, k);
        CHECK(F[k] == Approx((psi_p - psi_m) / (2 * h)).margin(1e-6));
        const VectorXd col = (Fp - Fm) / (2 * h);
        CHECK((J.col(k) - col).cwiseAbs().maxCoeff() <= 1e-5);
      }
    }
    // At the saddle the gradient vanishes and the μμ block is a variance in (0, 1].
    double psi;
    VectorXd F;
    MatrixXd J;
    REQUIRE(tilting_psi_system(*s, s->y_star.head(p), s->mu_star.head(p), &psi, &F, &J));
    CHECK(F.cwiseAbs().maxCoeff() <= 1e-9);
    CHECK(psi == Approx(s->psi_star).epsilon(1e-14));
    for (int k = 0; k < p; ++k) {
      CHECK(J(p + k, p + k) > 0.0);
      CHECK(J(p + k, p + k) <= 1.0);
    }
  }
}

TEST_CASE("the reduction: GGE pivots, merged groups, facets first, orthonormal rotation",
          "[tilting]") {
  SECTION("a box: every row a pivot, nothing merged, no LP") {
    const auto s = prepare_tilting(
        Gaussian(VectorXd::Zero(5), equicorrelated(5, 0.5)),
        LinearConstraints::from_box(VectorXd::Zero(5), VectorXd::Constant(5, kInf)));
    CHECK(s->pivots == 5);
    CHECK(s->merged_rows == 0);
    CHECK(s->lp_solves == 0);
    CHECK((s->rotation * s->rotation.transpose() - MatrixXd::Identity(5, 5)).norm() <= 1e-12);
    CHECK(s->solve == TiltingSolve::kNewton);
  }
  SECTION("P9 has rank d − 1: one free direction, the other rows merged") {
    const auto s = prepare_tilting(standard(6), p9(6));
    CHECK(s->pivots == 5);
    CHECK(s->merged_rows == 15 - 5);
    CHECK((s->rotation * s->rotation.transpose() - MatrixXd::Identity(5, 5)).norm() <= 1e-12);
    // The free direction is (1, ..., 1)/√6: orthogonal to every pivot.
    CHECK((s->rotation * VectorXd::Ones(6)).norm() <= 1e-10);
  }
  SECTION("P8: the pivots are the d facets (the redundant x_i ≥ 0, i < d, are merged)") {
    const int d = 6;
    const auto s = prepare_tilting(standard(d), p8(d));
    REQUIRE(s->pivots == d);
    std::vector<int> pivot_rows;
    for (int k = 0; k < d; ++k) pivot_rows.push_back(s->piece_row[s->group_begin[k]]);
    std::sort(pivot_rows.begin(), pivot_rows.end());
    // Rows 0..d−2 are the orderings and row 2d − 2 is x_d ≥ 0 (the white rows keep their order).
    std::vector<int> facets;
    for (int i = 0; i + 1 < d; ++i) facets.push_back(i);
    facets.push_back(2 * d - 2);
    CHECK(pivot_rows == facets);
  }
}

TEST_CASE("B3: orthant of the equicorrelated Gaussian is 1/(d + 1)", "[tilting]") {
  for (int d : {5, 15}) {
    CAPTURE(d);
    const Check c =
        check_against(Gaussian(VectorXd::Zero(d), equicorrelated(d, 0.5)),
                      LinearConstraints::from_box(VectorXd::Zero(d), VectorXd::Constant(d, kInf)),
                      -std::log(d + 1.0), 20000, 1);
    CHECK(c.rel_error <= 5e-3);
  }
}

TEST_CASE("B8: Botev's Example I within the published relative errors (d = 10, 20, 50)",
          "[tilting]") {
  // Precision ½(I + 11ᵀ), box [½, 1]^d; 25-digit values (datasets/cdf-cases/README.md B8).
  // Published relative errors: d = 10: 1e-4, 20: 3e-4, 50: 6e-4; small d are checked at the 5-sigma
  // level.
  struct Case {
    int d;
    double exact;
    std::int64_t n;
    double published;
  };
  const std::vector<Case> cases = {{2, 0.01489631388606450747510203, 20000, 1e-3},
                                   {3, 0.001077321645861562743078148, 20000, 1e-3},
                                   {5, 2.451691596984394242873498e-6, 20000, 1e-3},
                                   {10, 8.56248967736346261889415e-15, 250000, 1e-4},
                                   {20, 1.779997766416905936339532e-38, 60000, 3e-4},
                                   {50, 2.137302826361027523140585e-153, 20000, 6e-4}};
  for (const Case& c : cases) {
    CAPTURE(c.d);
    const MatrixXd precision = 0.5 * (MatrixXd::Identity(c.d, c.d) + MatrixXd::Ones(c.d, c.d));
    const Gaussian g(VectorXd::Zero(c.d), precision.inverse());
    const Check r = check_against(
        g, LinearConstraints::from_box(VectorXd::Constant(c.d, 0.5), VectorXd::Constant(c.d, 1.0)),
        std::log(c.exact), c.n, 2);
    CHECK(r.rel_error <= c.published);
  }
}

TEST_CASE("B9: Botev's Example II (banded precision, box [0, 1]^d)", "[tilting]") {
  // Printed d = 2, 3 (25 digits) and values computed for datasets/cdf-cases/README.md at d = 5, 10.
  const std::vector<std::pair<int, double>> cases = {{2, 0.09121878147964991547559589},
                                                     {3, 0.02307072735939417709903235},
                                                     {5, 1.4884605555e-3},
                                                     {10, 1.3490026225e-6}};
  for (const auto& [d, exact] : cases) {
    CAPTURE(d);
    MatrixXd Q = MatrixXd::Zero(d, d);
    for (int i = 0; i < d; ++i)
      for (int j = 0; j < d; ++j)
        if (std::abs(i - j) <= d / 2) Q(i, j) = std::pow(2.0, -std::abs(i - j));
    const Gaussian g(VectorXd::Zero(d), Q.inverse());
    // The d = 5, 10 references carry ~3e-11 and 6e-14 absolute errors
    // (datasets/cdf-cases/README.md).
    const Check r =
        check_against(g, LinearConstraints::from_box(VectorXd::Zero(d), VectorXd::Ones(d)),
                      std::log(exact), 20000, 3);
    CHECK(r.rel_error <= 2e-3);
  }
}

TEST_CASE("B10, B11: equicorrelated tails within 1% of the exact values", "[tilting]") {
  struct Case {
    int d;
    double t, exact;
  };
  for (const Case& c : {Case{25, 5.0, 3.0264669866e-17}, Case{10, 3.0, 1.3613003743e-7}}) {
    CAPTURE(c.d);
    // The reference itself, by one-factor quadrature.
    CHECK(one_factor_log_orthant(c.d, 0.5, c.t) == Approx(std::log(c.exact)).epsilon(1e-9));
    const Check r = check_against(
        Gaussian(VectorXd::Zero(c.d), equicorrelated(c.d, 0.5)),
        LinearConstraints::from_box(VectorXd::Constant(c.d, c.t), VectorXd::Constant(c.d, kInf)),
        std::log(c.exact), 100000, 4);
    CHECK(std::abs(r.ratio - 1.0) <= 0.01);
    CHECK(r.rel_error <= 2e-3);
  }
}

TEST_CASE("far tails below the smallest double stay finite and accurate in log space",
          "[tilting]") {
  // P(X_i ≥ 40 ∀ i), d = 4, ρ = ½: log-probability ≈ −2150, far below log(1e-308).
  const double log_exact = one_factor_log_orthant(4, 0.5, 40.0);
  REQUIRE(log_exact < -1000.0);
  const auto s = prepare_tilting(
      Gaussian(VectorXd::Zero(4), equicorrelated(4, 0.5)),
      LinearConstraints::from_box(VectorXd::Constant(4, 40.0), VectorXd::Constant(4, kInf)));
  RandomStream rng(5, 5);
  const MassEstimate e = tilting_estimate(*s, 20000, rng);
  CHECK(e.probability == 0.0);  // underflows, but:
  CHECK(std::isfinite(e.log_probability));
  CHECK(std::abs(std::expm1(e.log_probability - log_exact)) <= kZ * e.relative_error);
  CHECK(e.relative_error <= 1e-3);
  CHECK(e.log_upper_bound >= log_exact);
}

// Found by fuzz/fuzz_mass (corpus file fuzz/corpus/fuzz_mass/finding-tilting-collapsed-interval):
// σ = 3.05e-5 per axis and a region some 33 000 σ out. A Newton iterate of the saddle point
// tilted one coordinate so far (|μ_k| ≫ b − a) that the shifted interval [a − μ_k, b − μ_k]
// rounded to a point: builds with assertions (debug, asan, fuzz) aborted in truncated_moments.
// Truth: x1 ≥ t0 is the first row, x2 − a0 x0 ≥ 1 + a1 x1 the second (the third is 3e6 σ away),
// so P = ∫_{t ≥ t0} φ_σ(t) Φ̄((1 + a1 t) / (σ √(1 + a0²))) dt, by Gauss–Kronrod in log space
// with the asymptotic series of log Φ̄ (z ≈ 32 767; terms to z⁻⁶, exact to rounding).
namespace {

// The fuzz finding's case: d = 3, σ² = 9.3e-10 I, a region about 33 000 σ out.
constexpr double kFuzzVar = 9.313225746154785e-10;
constexpr double kFuzzA0 = 0.007872581481933594, kFuzzA1 = -0.001231551170349121;
std::shared_ptr<const TiltingSetup> fuzz_collapsed_interval_setup(
    const TiltingOptions& options = {}) {
  MatrixXd A(3, 3);
  A << -0.0, -0.04088592529296875, -0.0,  //
      kFuzzA0, kFuzzA1, -1.0,             //
      -kFuzzA0, -kFuzzA1, 1.0;
  const VectorXd b = (VectorXd(3) << -0.0024971961975097656, -1.0, 92.0546875).finished();
  const Gaussian g(VectorXd::Zero(3), kFuzzVar * MatrixXd::Identity(3, 3));
  return prepare_tilting(g, upper_rows(A, b), options);
}

// The Gauss–Kronrod ground truth of that case, log P (see above).
double fuzz_collapsed_interval_log_exact() {
  const double sigma = std::sqrt(kFuzzVar), a0 = kFuzzA0, a1 = kFuzzA1;
  const double t0 = 0.0024971961975097656 / 0.04088592529296875;
  auto log_upper_tail = [](double z) {  // log Φ̄(z), z ≫ 1
    const double r = 1.0 / (z * z);
    return -0.5 * z * z - std::log(z * std::sqrt(2.0 * M_PI)) +
           std::log1p(-r + 3.0 * r * r - 15.0 * r * r * r);
  };
  auto log_integrand = [&](double u) {  // t = t0 + σ u: φ(t0/σ + u) Φ̄(z(t)) per du
    const double t = t0 + sigma * u;
    const double z = (1.0 + a1 * t) / (sigma * std::sqrt(1.0 + a0 * a0));
    return -0.5 * (t0 / sigma + u) * (t0 / sigma + u) - 0.5 * std::log(2.0 * M_PI) +
           log_upper_tail(z);
  };
  const double L0 = log_integrand(0.0);
  const double integral = boost::math::quadrature::gauss_kronrod<double, 61>::integrate(
      [&](double u) { return std::exp(log_integrand(u) - L0); }, 0.0, 0.05, 15, 1e-13);
  return L0 + std::log(integral);
}

}  // namespace

TEST_CASE("fuzz finding: far tail with a tiny covariance where the tilt collapses an interval",
          "[tilting]") {
  const double log_exact = fuzz_collapsed_interval_log_exact();
  REQUIRE(log_exact < -5e8);

  const auto s = fuzz_collapsed_interval_setup();
  REQUIRE(s);
  RandomStream rng(3, 3);
  const MassEstimate e = tilting_estimate(*s, 2000, rng);
  CHECK(std::isfinite(e.log_probability));
  CHECK(e.reliable());
  // Within 3 of its standard errors (3.2 % at these 2 000 proposals: the tilt is the
  // unconverged μ*, whose certified bound is 1.7 nats above the truth).
  CHECK(std::abs(e.log_probability - log_exact) <= 3.0 * e.relative_error);
  CHECK(e.log_upper_bound >= log_exact);  // certified: never below the truth
}

// Finding 2 of the fuzz runs (README.md, "Hardening"): on that case the saddle-point solve does
// not converge (homotopy with the reduced ascent, KKT residual 2.7e4), and ψ at the point it
// ends on is 3.05 nats below log P: ψ(y, μ) is a bound only where y maximises ψ(·, μ). It was
// once reported as the certified bound; then replaced by the untilted bound, valid but 1.9e6
// nats loose (so the tilting sampler and the bound-trials law could never accept there). The
// concavity certificates (tilting.cpp, certified_log_bound) give a valid bound within 2 nats.
TEST_CASE("fuzz finding: tilting-bound's certificate on an unconverged saddle point", "[tilting]") {
  const double log_exact = fuzz_collapsed_interval_log_exact();
  TiltingOptions bound_options;  // the tilting-bound estimator's set-up: no LPs
  bound_options.prefer_facets = false;
  bound_options.tighten_projection = false;
  for (const TiltingOptions& options : {bound_options, TiltingOptions{}}) {
    CAPTURE(options.prefer_facets);
    const auto s = fuzz_collapsed_interval_setup(options);
    REQUIRE(s->pivots == 2);
    CHECK(s->solve == TiltingSolve::kFallback);
    CHECK(s->kkt_residual > 1e3);
    // ψ at the unconverged point is not a bound.
    double psi = 0.0;
    REQUIRE(tilting_psi_system(*s, s->y_star.head(1), s->mu_star.head(1), &psi, nullptr, nullptr));
    CHECK(psi < log_exact - 3.0);
    // The certified bound is valid and tight.
    CHECK(s->psi_star >= log_exact);
    CHECK(s->psi_star <= log_exact + 2.0);
  }
  const auto est = make_mass_estimator("tilting-bound");
  RandomStream rng(1, 1);
  const auto s = fuzz_collapsed_interval_setup(bound_options);
  const MassEstimate e =
      est->estimate(Gaussian(VectorXd::Zero(3), kFuzzVar * MatrixXd::Identity(3, 3)),
                    LinearConstraints{s->region_A, s->region_lower, s->region_upper}, rng);
  CHECK(e.error_kind == ErrorKind::kUpperBound);
  CHECK(e.log_upper_bound >= log_exact);
  CHECK(e.log_upper_bound <= log_exact + 2.0);
  // The exact sampler accepts (acceptance ℓ / exp(ψ*) ≥ e⁻²) and sees no weight above ψ*.
  TiltingSampler sampler;
  RandomStream srng(2, 2);
  const TruncatedDraws draws = sampler.sample_with(
      *s, Gaussian(VectorXd::Zero(3), kFuzzVar * MatrixXd::Identity(3, 3)), 200, srng);
  CHECK(draws.accepted == 200);
  CHECK(draws.bound_violations == 0);
}

// Finding 4 of the fuzz runs (fuzz/corpus/fuzz_censored/finding-glpk-cycling, a node of the tree
// of that input): in white coordinates the columns range over 0.18 and 1e7, and a unit row has
// entries 1, 5e-8 and 2.5e-8. GLPK's primal simplex, unscaled and without a pivot limit, cycled
// for ever in the facet LP (a "numerical instability" restart of phase II every 3 pivots), then
// in the projection and interior-point LPs. glpk_solve (lp.hpp) stops each attempt at its pivot
// limit and retries with GLPK's scaling, which solves all 14 LPs.
namespace {
struct GlpkCyclingCase {
  Gaussian g;
  LinearConstraints region;
};
GlpkCyclingCase glpk_cycling_case() {
  const VectorXd mean = (VectorXd(3) << -1.0, 1.27978515625, 0.022609710693359375).finished();
  const VectorXd sd =
      (VectorXd(3) << 1.12841796875, 0.014863014221191406, 6.0319900512695312e-05).finished();
  MatrixXd A(5, 3);
  A << 1, 0, 0,  //
      0, 1, 0,   //
      0, 0, 1,   //
      -0.0, 0.400604248046875, 501.4375, -122.39483642578125, 0.00047150680620688945,
      0.057549655437469482;
  const VectorXd lower =
      (VectorXd(5) << -1.1558837890625, 1.27978515625, -634.60239028930664, -kInf, -kInf)
          .finished();
  const VectorXd upper = (VectorXd(5) << -0.9556732177734375, 129.52978515625, 0.97695541381835938,
                          0.0033679008483886719, 111.02091949813882)
                             .finished();
  return {Gaussian::from_std(mean, sd), LinearConstraints{A, lower, upper}};
}
}  // namespace

TEST_CASE("fuzz finding: GLPK cycles on the set-up LPs of a badly scaled region", "[tilting]") {
  const GlpkCyclingCase c = glpk_cycling_case();
  const auto s = prepare_tilting(c.g, c.region);  // hung in glp_simplex before the pivot limit
  CHECK(s->lp_solves == 14);
  CHECK(s->lp_failures == 0);  // every LP solved after the scaled retry
  CHECK_FALSE(s->is_empty());
  CHECK_FALSE(s->emptiness_undecided);
  CHECK(std::isfinite(s->psi_star));
}

TEST_CASE("an LP that fails never makes a region empty", "[tilting]") {
  // Pivot limit 1: every LP of the set-up fails (kError), including the interior-point LP that
  // this region needs. Before, that failure read as an empty region (the node would be dead).
  const GlpkCyclingCase c = glpk_cycling_case();
  TiltingOptions options;
  options.lp_iteration_limit = 1;
  const auto s = prepare_tilting(c.g, c.region, options);
  CHECK(s->lp_failures == s->lp_solves);
  CHECK(s->lp_failures > 0);
  CHECK_FALSE(s->is_empty());
  CHECK(s->emptiness_undecided);
  CHECK(s->solve == TiltingSolve::kNotConverged);
  CHECK(s->mu_star.isZero());  // untilted: ψ* = the first interval's log mass bounds every weight
  CHECK(std::isfinite(s->psi_star));
  const TiltingEstimator est({.samples = 1000}, options);
  RandomStream rng(4, 4);
  const MassEstimate e = est.estimate(c.g, c.region, rng);
  CHECK(e.status == MassStatus::kOk);
  CHECK_FALSE(e.reliable());

  // Where the GGE point is inside, failed LPs only lose the facet preference and the
  // projection rows: the estimate stays right (the P5-like triangle with a redundant row).
  MatrixXd T(4, 2);
  T << -1, 0, 0, -1, 1, 1, 1, 2;
  const LinearConstraints tri = upper_rows(T, (VectorXd(4) << -4, -4, 9, 30).finished());
  const auto ok = prepare_tilting(standard(2), tri);
  const auto failed = prepare_tilting(standard(2), tri, options);
  CHECK(ok->lp_failures == 0);
  CHECK(failed->lp_failures > 0);
  CHECK(failed->solve == TiltingSolve::kNewton);
  RandomStream r1(5, 5), r2(5, 5);
  const MassEstimate e1 = tilting_estimate(*ok, 20000, r1);
  const MassEstimate e2 = tilting_estimate(*failed, 20000, r2);
  CHECK(std::abs(e1.log_probability - e2.log_probability) <=
        kZ * std::hypot(e1.relative_error, e2.relative_error));
}

// Finding 5 of the fuzz runs (fuzz/corpus/fuzz_censored/finding-walk-draw-loose-tilt, a terminal
// node of that input's tree): d = 3, standard deviations 2.9e-4, 2.2e-2 and 1.0e-4, the box cut
// by one row about 1 260 σ out. The saddle point lies on a kink (a projection row meets the cut
// row) in a far tail, where the truncated normals' variances are ~1/b² ≈ 6e-7, so the tilt moves
// by hundreds for a step of y below 1e-4. The homotopy's first stage (τ = 0.1) ended by Newton
// on a good tilt (μ = 0.42, −2.9e-8); from τ = 0.01 on the reduced ascent stopped on the flat φ_τ
// (within 0.08 nats of its maximum) at μ₀ = −404 … −278, μ₁ = 0.006, and μ₁ > 0 over a support
// that reaches 36 000 below the saddle point made the certificate 225.7 nats loose: the tilting
// sampler's acceptance was e⁻²²⁶, and the walk's draws there ran through the sampler's budget of
// 10⁸ proposals (27 s). The certificate is now the smallest over the homotopy's stages.
namespace {
struct FarTailKinkCase {
  Gaussian g;
  LinearConstraints region;
};
FarTailKinkCase far_tail_kink_case() {
  MatrixXd A(4, 3);
  A << 1, 0, 0,  //
      0, 1, 0,   //
      0, 0, 1,   //
      0.017913451418280602, -6.1913891613585292e-06, 3.1660270565225801e-06;
  const VectorXd lower = (VectorXd(4) << -64.34765625, -793.5, 109.1171875, -kInf).finished();
  const VectorXd upper = (VectorXd(4) << -63.347596883773804, -0.9730377197265625, 110.117431640625,
                          -1.1409248594331227)
                             .finished();
  const VectorXd mean = (VectorXd(3) << -63.34765625, -1.0, 110.1171875).finished();
  const VectorXd sd =
      (VectorXd(3) << 0.00028809905052185059, 0.021914482116699219, 0.00010322034358978271)
          .finished();
  return {Gaussian::from_std(mean, sd, "sd"), LinearConstraints{A, lower, upper}};
}

// log P by nested Gauss–Kronrod in white coordinates z: the cut row bounds z₀ above by
// t(z₁, z₂) ≈ −1 260 (the box's bounds on z₀, −3 471 and 0.21, are far from it: Φ(−3 471) is
// negligible), so P = ∫∫ φ(z₁) φ(z₂) Φ(t(z₁, z₂)) over the box's z₁, z₂ (40 units from the peak
// of the integrand, at z₁'s upper bound and z₂ = 0, suffice).
double far_tail_kink_log_exact() {
  const FarTailKinkCase c = far_tail_kink_case();
  const VectorXd mean = c.g.mean();
  const VectorXd sd = c.g.covariance().diagonal().cwiseSqrt();
  const VectorXd b = c.region.A.row(3).transpose().cwiseProduct(sd);
  const double t0 = c.region.upper[3] - c.region.A.row(3).dot(mean);
  auto bound = [&](int i, bool upper) {
    return ((upper ? c.region.upper[i] : c.region.lower[i]) - mean[i]) / sd[i];
  };
  const double u0 = bound(0, true), u1 = bound(1, true), l1 = bound(1, false);
  const double u2 = bound(2, true), l2 = bound(2, false);
  auto log_f = [&](double z1, double z2) {
    const double t = std::min(u0, (t0 - b[1] * z1 - b[2] * z2) / b[0]);
    return -0.5 * (z1 * z1 + z2 * z2) - std::log(2.0 * M_PI) + log_normal_cdf(t);
  };
  const double peak = log_f(u1, 0.0);
  using GK = boost::math::quadrature::gauss_kronrod<double, 61>;
  auto inner = [&](double z1) {
    return GK::integrate([&](double z2) { return std::exp(log_f(z1, z2) - peak); },
                         std::max(l2, -40.0), u2, 8, 1e-12);
  };
  return peak + std::log(GK::integrate(inner, std::max(l1, u1 - 40.0), u1, 8, 1e-12));
}
}  // namespace

TEST_CASE("fuzz finding: a far-tail kink where the homotopy's late stages end on a loose tilt",
          "[tilting]") {
  const FarTailKinkCase c = far_tail_kink_case();
  const double log_exact = far_tail_kink_log_exact();
  REQUIRE(log_exact < -7.9e5);
  REQUIRE(log_exact > -8.0e5);
  const auto s = prepare_tilting(c.g, c.region);
  CHECK(s->solve == TiltingSolve::kFallback);  // the homotopy, with the reduced ascent
  CHECK(s->psi_star >= log_exact);
  CHECK(s->psi_star <= log_exact + 1.0);  // was 225.7 nats above
  // The sampler accepts (rate ℓ / exp(ψ*) ≥ e⁻¹; it was e⁻²²⁶) and no weight exceeds ψ*.
  TiltingSampler sampler;
  RandomStream rng(7, derive_stream(StreamPurpose::kTruncatedDraw, 5));
  const TruncatedDraws t = sampler.sample_with(*s, c.g, 200, rng, sampler_clock_us() + 10'000'000);
  CHECK(t.status == SampleStatus::kOk);
  CHECK(t.accepted == 200);
  CHECK(t.bound_violations == 0);
  int outside = 0;
  for (Eigen::Index j = 0; j < t.draws.cols(); ++j) outside += !c.region.contains(t.draws.col(j));
  CHECK(outside == 0);
  // The estimate is reliable and right (with the loose bound its certified worst case failed).
  const TiltingEstimator est({.samples = 2000});
  const MassEstimate e = est.estimate(c.g, c.region, rng);
  CHECK(e.reliable());
  CHECK(std::abs(e.log_probability - log_exact) <= kZ * e.relative_error + 1e-6);
  CHECK(e.log_upper_bound == s->psi_star);
}

TEST_CASE("m > d polytopes: orderings P8, P9 and triangles, simplex, cut cube", "[tilting]") {
  struct Case {
    const char* name;
    Gaussian g;
    LinearConstraints region;
    double exact;
    double max_rel_error;  // at n = 20000
  };
  MatrixXd simplex(4, 3);
  simplex << -1, 0, 0, 0, -1, 0, 0, 0, -1, 1, 1, 1;
  MatrixXd cube = MatrixXd::Zero(7, 3);
  for (int i = 0; i < 3; ++i) {
    cube(2 * i, i) = 1.0;
    cube(2 * i + 1, i) = -1.0;
  }
  cube.row(6) << 1, 1, 1;
  MatrixXd S7(3, 3);
  S7 << 1, .5, .2, .5, 2, -.3, .2, -.3, 1.5;
  const std::vector<Case> cases = {
      {"P8 d=5", standard(5), p8(5), 1.0 / (32.0 * 120.0), 5e-3},
      {"P8 d=10", standard(10), p8(10), 1.0 / (1024.0 * factorial(10)), 5e-3},
      {"P9 d=5", standard(5), p9(5), 1.0 / factorial(5), 5e-3},
      {"P9 d=10", standard(10), p9(10), 1.0 / factorial(10), 5e-3},
      {"P1", standard(2), triangle(0, 1), 0.0677300307008491, 5e-3},
      {"P5", standard(2), triangle(4, 9), 9.437288314716792e-10, 5e-3},
      {"P5b", standard(2), triangle(10, 21), 5.804246104641045e-47, 1e-3},
      {"P6", standard(3), upper_rows(simplex, (VectorXd(4) << 0, 0, 0, 1).finished()),
       0.009135573425445707, 1e-2},
      {"P7", Gaussian((VectorXd(3) << 0.2, -0.1, 0.3).finished(), S7),
       upper_rows(cube, VectorXd::Ones(7)), 0.17379032942129446, 1e-2},
  };
  for (const Case& c : cases) {
    CAPTURE(c.name);
    const Check r = check_against(c.g, c.region, std::log(c.exact), 20000, 5);
    CHECK(r.rel_error <= c.max_rel_error);
  }
}

TEST_CASE("the estimator is unbiased and its relative error honest over seeds", "[tilting]") {
  // 200 independent estimates of n = 4000 each. Unbiased: the mean ratio is within 5 standard
  // errors of 1. Honest: the fraction of |ratio − 1| ≤ 2 relErr is 0.954 for a normal estimate;
  // with 200 seeds its standard deviation is 0.015, and [0.88, 0.995] allows 5 of them below.
  struct Case {
    const char* name;
    Gaussian g;
    LinearConstraints region;
    double exact;
  };
  const std::vector<Case> cases = {
      {"P8 d=5 (m > d)", standard(5), p8(5), 1.0 / 3840.0},
      {"P6 (m > d)", standard(3),
       upper_rows((MatrixXd(4, 3) << -1, 0, 0, 0, -1, 0, 0, 0, -1, 1, 1, 1).finished(),
                  (VectorXd(4) << 0, 0, 0, 1).finished()),
       0.009135573425445707},
      {"B11", Gaussian(VectorXd::Zero(10), equicorrelated(10, 0.5)),
       LinearConstraints::from_box(VectorXd::Constant(10, 3.0), VectorXd::Constant(10, kInf)),
       1.3613003743e-7}};
  for (const Case& c : cases) {
    CAPTURE(c.name);
    const auto s = prepare_tilting(c.g, c.region);
    const int seeds = 200;
    double sum = 0.0, sum2 = 0.0;
    int covered = 0;
    for (int k = 0; k < seeds; ++k) {
      RandomStream rng(1000 + k, derive_stream(StreamPurpose::kMassEstimate, 77));
      const MassEstimate e = tilting_estimate(*s, 4000, rng);
      const double ratio = std::exp(e.log_probability - std::log(c.exact));
      sum += ratio;
      sum2 += ratio * ratio;
      covered += std::abs(ratio - 1.0) <= 2.0 * e.relative_error;
    }
    const double mean = sum / seeds;
    const double se = std::sqrt((sum2 / seeds - mean * mean) / (seeds - 1));
    CAPTURE(mean - 1.0, se, covered);
    CHECK(std::abs(mean - 1.0) <= kZ * se);
    CHECK(covered >= 0.88 * seeds);
    CHECK(covered <= 0.995 * seeds);
  }
}

// ── Randomised QMC proposals (tilting_estimate_qmc) ───────────────────────────────────────

TEST_CASE("RQMC tilting: exact references within the reported error, reliable", "[tilting]") {
  struct Case {
    const char* name;
    Gaussian g;
    LinearConstraints region;
    double log_exact;
    double max_rel_error;  // at 24 shifts of 127 points
  };
  const MatrixXd precision = 0.5 * (MatrixXd::Identity(10, 10) + MatrixXd::Ones(10, 10));
  const std::vector<Case> cases = {
      {"B3 d=15", Gaussian(VectorXd::Zero(15), equicorrelated(15, 0.5)),
       LinearConstraints::from_box(VectorXd::Zero(15), VectorXd::Constant(15, kInf)),
       -std::log(16.0), 3e-3},
      {"B8 d=10", Gaussian(VectorXd::Zero(10), precision.inverse()),
       LinearConstraints::from_box(VectorXd::Constant(10, 0.5), VectorXd::Constant(10, 1.0)),
       std::log(8.56248967736346261889415e-15), 2e-3},
      {"B11", Gaussian(VectorXd::Zero(10), equicorrelated(10, 0.5)),
       LinearConstraints::from_box(VectorXd::Constant(10, 3.0), VectorXd::Constant(10, kInf)),
       std::log(1.3613003743e-7), 2e-3},
      {"d=10 t=6 tail", Gaussian(VectorXd::Zero(10), equicorrelated(10, 0.5)),
       LinearConstraints::from_box(VectorXd::Constant(10, 6.0), VectorXd::Constant(10, kInf)),
       one_factor_log_orthant(10, 0.5, 6.0), 2e-3},
      // Below the smallest double: the inversion works on tail masses, never on Φ near 1.
      {"d=4 t=40", Gaussian(VectorXd::Zero(4), equicorrelated(4, 0.5)),
       LinearConstraints::from_box(VectorXd::Constant(4, 40.0), VectorXd::Constant(4, kInf)),
       one_factor_log_orthant(4, 0.5, 40.0), 2e-3},
      {"P8 d=5 (m > d)", standard(5), p8(5), -std::log(3840.0), 5e-3},
      {"P9 d=5 (m > d)", standard(5), p9(5), -std::log(120.0), 5e-3},
      {"P5 (d = 2)", standard(2), triangle(4, 9), std::log(9.437288314716792e-10), 5e-3},
  };
  for (const Case& c : cases) {
    CAPTURE(c.name);
    const auto s = prepare_tilting(c.g, c.region);
    RandomStream rng(11, derive_stream(StreamPurpose::kMassEstimate, 11));
    const MassEstimate e = tilting_estimate_qmc(*s, 24 * 127, 24, rng);
    const double ratio = std::exp(e.log_probability - c.log_exact);
    CAPTURE(ratio - 1.0, e.relative_error, e.reliability_reason);
    CHECK(e.samples == 24 * 127);
    CHECK(std::isfinite(e.log_probability));
    CHECK(std::abs(ratio - 1.0) <= kZ * e.relative_error);
    CHECK(e.relative_error <= c.max_rel_error);
    // The rule with the 24 shift means as the independent replicates: ok exactly when the
    // certified worst case √((U/ℓ̂ − 1)/24) is at most 10 % (B3 and B11 have U/ℓ̂ > 1.24).
    const double worst =
        std::sqrt(std::max(std::exp(s->psi_star - e.log_probability) - 1.0, 0.0) / 24.0);
    CAPTURE(worst);
    CHECK(e.reliable() == (worst <= kMaxTrustedRelativeError));
    CHECK(e.log_upper_bound == s->psi_star);
  }
}

TEST_CASE("RQMC tilting: unbiased, honest over seeds, and more accurate than Monte Carlo",
          "[tilting]") {
  // As the Monte Carlo test above, with 24 independent shifts of 43 points (1032 proposals):
  // each estimate's error is a t-variable with 23 degrees of freedom, P(|t| ≤ 2) = 0.943.
  struct Case {
    const char* name;
    Gaussian g;
    LinearConstraints region;
    double log_exact;
  };
  const std::vector<Case> cases = {
      {"P8 d=5 (m > d)", standard(5), p8(5), -std::log(3840.0)},
      {"d=10 t=6 tail", Gaussian(VectorXd::Zero(10), equicorrelated(10, 0.5)),
       LinearConstraints::from_box(VectorXd::Constant(10, 6.0), VectorXd::Constant(10, kInf)),
       one_factor_log_orthant(10, 0.5, 6.0)}};
  for (const Case& c : cases) {
    CAPTURE(c.name);
    const auto s = prepare_tilting(c.g, c.region);
    const int seeds = 200;
    double sum = 0.0, sum2 = 0.0, qmc_abs = 0.0, mc_abs = 0.0;
    int covered = 0;
    for (int k = 0; k < seeds; ++k) {
      RandomStream rng(2000 + k, derive_stream(StreamPurpose::kMassEstimate, 78));
      const MassEstimate e = tilting_estimate_qmc(*s, 1032, 24, rng);
      REQUIRE(e.samples == 1032);
      const double ratio = std::exp(e.log_probability - c.log_exact);
      sum += ratio;
      sum2 += ratio * ratio;
      covered += std::abs(ratio - 1.0) <= 2.0 * e.relative_error;
      qmc_abs += std::abs(ratio - 1.0);
      const MassEstimate m = tilting_estimate(*s, 1032, rng);
      mc_abs += std::abs(std::expm1(m.log_probability - c.log_exact));
    }
    const double mean = sum / seeds;
    const double se = std::sqrt((sum2 / seeds - mean * mean) / (seeds - 1));
    CAPTURE(mean - 1.0, se, covered, qmc_abs / seeds, mc_abs / seeds);
    CHECK(std::abs(mean - 1.0) <= kZ * se);
    CHECK(covered >= 0.87 * seeds);
    CHECK(covered <= 0.995 * seeds);
    // Measured: 4–7× smaller mean error than plain Monte Carlo on these integrands.
    CHECK(qmc_abs < 0.5 * mc_abs);
  }
}

TEST_CASE("RQMC tilting: the reliability rule counts shifts, not points, options", "[tilting]") {
  // P8 d = 5 has U/ℓ ≈ 2: with 2 shifts the certified worst case √((U/ℓ − 1)/2) is far above
  // 10 %, whatever the points per shift, so the bar is not certified and must say so.
  const auto s = prepare_tilting(standard(5), p8(5));
  REQUIRE(std::exp(s->psi_star + std::log(3840.0)) > 1.05);
  RandomStream rng(5, derive_stream(StreamPurpose::kMassEstimate, 5));
  const MassEstimate few = tilting_estimate_qmc(*s, 2 * 4093, 2, rng);
  CHECK_FALSE(few.reliable());
  CHECK(few.reliability_reason.find("bound exp(psi*)") != std::string_view::npos);
  const MassEstimate many = tilting_estimate_qmc(*s, 64 * 127, 64, rng);
  CAPTURE(many.relative_error, many.reliability_reason);
  CHECK(many.reliable());
  CHECK_THROWS_AS(tilting_estimate_qmc(*s, 1000, 1, rng), InvalidInput);
  // The estimator's option: shifts from EstimatorOptions::randomizations.
  TiltingOptions options;
  options.qmc = true;
  const TiltingEstimator est({.samples = 1032, .randomizations = 24}, options);
  const MassEstimate e = est.estimate(standard(5), p8(5), rng);
  CHECK(e.samples == 1032);
  CHECK(std::abs(std::expm1(e.log_probability + std::log(3840.0))) <= kZ * e.relative_error);
  CHECK_THROWS_AS(TiltingEstimator({.samples = 1000, .randomizations = 1}, options), InvalidInput);
  // One group (r = 1): exact, as without QMC.
  const auto one = prepare_tilting(
      standard(2), LinearConstraints::from_box((VectorXd(2) << 1.0, -kInf).finished(),
                                               (VectorXd(2) << kInf, kInf).finished()));
  const MassEstimate exact = tilting_estimate_qmc(*one, 1000, 10, rng);
  CHECK(exact.relative_error == 0.0);
  CHECK(exact.probability == Approx(normal_cdf(-1.0)).epsilon(1e-14));
}

TEST_CASE("the fallback solver finds the same saddle point as Newton", "[tilting]") {
  const Gaussian g(VectorXd::Zero(6), equicorrelated(6, 0.5));
  for (const LinearConstraints& region :
       {LinearConstraints::from_box(VectorXd::Constant(6, 1.0), VectorXd::Constant(6, kInf)),
        p8(6)}) {
    const auto newton = prepare_tilting(g, region);
    REQUIRE(newton->solve == TiltingSolve::kNewton);
    TiltingOptions no_newton;
    no_newton.max_newton_iterations = 0;
    const auto fallback = prepare_tilting(g, region, no_newton);
    CHECK(fallback->solve == TiltingSolve::kFallback);
    CHECK(fallback->fallback_iterations > 0);
    // The fallback ends at smoothing τ = 1e-8: its ψ* is an upper bound exact up to the
    // smoothing's first-order lift (tilting.hpp), a few 1e-7 in log, and never below Newton's.
    CHECK(fallback->psi_star >= newton->psi_star - 1e-12);
    CHECK(fallback->psi_star == Approx(newton->psi_star).margin(1e-6));
    CHECK((fallback->mu_star - newton->mu_star).cwiseAbs().maxCoeff() <= 1e-5);
    CHECK(fallback->kkt_residual <= 1e-6);
  }
}

TEST_CASE("warm starts: reuse for the same region, Newton from the parent for a child",
          "[tilting]") {
  const int d = 8;
  const Gaussian g(VectorXd::Constant(d, 0.3), equicorrelated(d, 0.4));
  const LinearConstraints parent =
      LinearConstraints::from_box(VectorXd::Constant(d, 1.0), VectorXd::Constant(d, 4.0));
  const auto ps = prepare_tilting(g, parent);
  REQUIRE(ps->solve == TiltingSolve::kNewton);
  SECTION("same region: the set-up is reused as is") {
    const auto again = prepare_tilting(g, parent, {}, ps.get());
    CHECK(again->psi_star == ps->psi_star);
    CHECK(again->newton_iterations == ps->newton_iterations);
    TiltingEstimator est({.samples = 1000});
    std::shared_ptr<const WarmStart> stored;
    RandomStream r1(1, 1), r2(1, 1);
    const MassEstimate a = est.estimate(g, parent, r1, nullptr, &stored);
    REQUIRE(stored != nullptr);
    const MassEstimate b = est.estimate(g, parent, r2, stored.get());
    CHECK(a.log_probability == b.log_probability);  // same set-up, same stream
  }
  SECTION("a child (one more row): warm Newton converges to the cold solution") {
    LinearConstraints child = parent;
    child.A.conservativeResize(d + 1, d);
    child.A.row(d) = VectorXd::LinSpaced(d, 1.0, -0.5).transpose();
    child.lower.conservativeResize(d + 1);
    child.upper.conservativeResize(d + 1);
    child.lower[d] = -kInf;
    child.upper[d] = 2.0;
    const auto cold = prepare_tilting(g, child);
    const auto warm = prepare_tilting(g, child, {}, ps.get());
    CHECK(warm->warm_started);
    CHECK(warm->solve == TiltingSolve::kNewton);
    CHECK(warm->psi_star == Approx(cold->psi_star).epsilon(1e-10));
    CHECK(warm->newton_iterations <= cold->newton_iterations);
  }
}

TEST_CASE("empty and degenerate regions, semidefinite covariance, bad options", "[tilting]") {
  SECTION("empty by a combination of rows (not trivially)") {
    MatrixXd A(3, 2);
    A << -1, -1, 1, 0, 0, 1;
    const auto s =
        prepare_tilting(standard(2), upper_rows(A, (VectorXd(3) << -3, 1, 1).finished()));
    CHECK(s->is_empty());
    RandomStream rng(1, 1);
    const MassEstimate e = tilting_estimate(*s, 100, rng);
    CHECK(e.status == MassStatus::kEmpty);
    CHECK(e.log_probability == -kInf);
  }
  SECTION("a slab of zero width has no mass") {
    MatrixXd A(3, 2);
    A << 1, 1, -1, -1, 1, 0;
    const auto s = prepare_tilting(standard(2), upper_rows(A, (VectorXd(3) << 0, 0, 1).finished()));
    CHECK(s->is_empty());
  }
  SECTION("no rows: probability 1") {
    const auto s = prepare_tilting(
        standard(3),
        LinearConstraints::from_box(VectorXd::Constant(3, -kInf), VectorXd::Constant(3, kInf)));
    RandomStream rng(1, 1);
    CHECK(tilting_estimate(*s, 100, rng).log_probability == 0.0);
  }
  SECTION("rank-1 covariance in d = 2: the exact 1-D mass") {
    // x = (1, 2) w, w ~ N(0, 1): x1 + x2 ≤ 3 and x1 ≥ −1 ⇔ −1 ≤ w ≤ 1.
    const Gaussian g(VectorXd::Zero(2), (MatrixXd(2, 2) << 1, 2, 2, 4).finished(), true);
    MatrixXd A(2, 2);
    A << 1, 1, -1, 0;
    const auto s = prepare_tilting(g, upper_rows(A, (VectorXd(2) << 3, 1).finished()));
    RandomStream rng(1, 1);
    const MassEstimate e = tilting_estimate(*s, 100, rng);
    CHECK(e.log_probability == Approx(log_normal_interval(-1.0, 1.0)).epsilon(1e-13));
    CHECK(e.relative_error == 0.0);
  }
  SECTION("options") {
    TiltingOptions o;
    o.tolerance = 0.0;
    CHECK(o.validate() == "tolerance must be a positive finite number (got 0)");
    CHECK_THROWS_AS(TiltingEstimator({}, o), InvalidInput);
    CHECK_THROWS_WITH(TiltingEstimator({.samples = 1}), "tilting: samples must be >= 2 (got 1)");
  }
}

TEST_CASE("the tilting sampler: exact 1-D law, accept rate ℓ/exp(ψ*), no bound violation",
          "[tilting][sampler]") {
  SECTION("d = 1: the truncated normal (KS against Φ)") {
    const Gaussian g(VectorXd::Constant(1, 0.5), MatrixXd::Constant(1, 1, 4.0));
    MatrixXd A(2, 1);
    A << 1, -2;
    const LinearConstraints region{A, VectorXd::Constant(2, -kInf),
                                   (VectorXd(2) << 3.0, 1.0).finished()};  // −0.5 ≤ x ≤ 3
    TiltingSampler sampler;
    RandomStream rng(3, derive_stream(StreamPurpose::kTruncatedDraw, 1));
    const TruncatedDraws t = sampler.sample(g, region, 5000, rng);
    REQUIRE(t.draws.cols() == 5000);
    const double a = (-0.5 - 0.5) / 2.0, b = (3.0 - 0.5) / 2.0;
    const double za = normal_cdf(a), zb = normal_cdf(b);
    const auto ks = stats::ks_one_sample(coordinate(t.draws, 0), [&](double x) {
      return std::clamp((normal_cdf((x - 0.5) / 2.0) - za) / (zb - za), 0.0, 1.0);
    });
    CHECK(ks.p_value > kKsP);
  }
  SECTION("d = 5, P8: acceptance matches ℓ/exp(ψ*) and every draw is inside") {
    const auto s = prepare_tilting(standard(5), p8(5));
    TiltingSampler sampler;
    RandomStream rng(4, derive_stream(StreamPurpose::kTruncatedDraw, 2));
    const int n = 4000;
    const TruncatedDraws t = sampler.sample_with(*s, standard(5), n, rng);
    REQUIRE(t.status == SampleStatus::kOk);
    CHECK(t.bound_violations == 0);
    int outside = 0;
    for (int j = 0; j < n; ++j) outside += !p8(5).contains(t.draws.col(j));
    CHECK(outside == 0);
    // Accepted/proposals is binomial with p = ℓ / exp(ψ*).
    const double p = std::exp(std::log(1.0 / 3840.0) - s->psi_star);
    const stats::ZTest z = stats::binomial_z_test(t.accepted, t.proposals, p);
    CAPTURE(p, t.accepted, t.proposals);
    CHECK(std::abs(z.z) < kZ);
  }
}

TEST_CASE("the tilting sampler stops at its deadline, a looser bound only slows it",
          "[tilting][sampler]") {
  // A bound raised by 60 nats is still a valid bound (the sampler stays exact) with an
  // acceptance rate of about e⁻⁶⁰: without a deadline the default 10⁸ proposals would run for
  // tens of seconds (a fuzz finding's node, before its certificate was repaired).
  const auto s = prepare_tilting(standard(5), p8(5));
  TiltingSetup loose = *s;
  loose.psi_star += 60.0;
  TiltingSampler sampler;
  RandomStream rng(5, derive_stream(StreamPurpose::kTruncatedDraw, 3));
  const std::int64_t t0 = sampler_clock_us();
  const TruncatedDraws t = sampler.sample_with(loose, standard(5), 10, rng, t0 + 20'000);
  const std::int64_t elapsed = sampler_clock_us() - t0;
  CHECK(t.status == SampleStatus::kTimeLimit);
  CHECK(t.accepted == 0);
  CHECK(t.draws.cols() == 0);
  CHECK(t.proposals >= kDeadlineCheckProposals);
  CHECK(elapsed < 2'000'000);  // 20 ms and one block of proposals, with room for a slow build
  // Through sample() with the set-up as the warm start: the same stop.
  const LinearConstraints region = p8(5);
  const TruncatedDraws u = sampler.sample(standard(5), region, 10, rng, &loose, 1);
  CHECK(u.status == SampleStatus::kTimeLimit);
  CHECK(u.proposals == kDeadlineCheckProposals);
  // With the certified bound the same deadline is never reached, and a deadline that does not
  // pass changes no draw.
  RandomStream a(6, 6), b(6, 6);
  const TruncatedDraws x = sampler.sample_with(*s, standard(5), 200, a);
  const TruncatedDraws y = sampler.sample_with(*s, standard(5), 200, b, t0 + 3'600'000'000LL);
  CHECK(y.status == SampleStatus::kOk);
  CHECK(y.draws == x.draws);
}

TEST_CASE("the tilting sampler agrees with rejection (two-sample KS, d = 3..5)",
          "[tilting][sampler]") {
  struct Case {
    Gaussian g;
    LinearConstraints region;
  };
  MatrixXd A3(4, 3);
  A3 << 1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 1, 1;
  const std::vector<Case> cases = {
      {Gaussian((VectorXd(3) << 0.1, -0.2, 0.3).finished(), equicorrelated(3, 0.3)),
       LinearConstraints{A3, (VectorXd(4) << -1, -1, 0, -kInf).finished(),
                         (VectorXd(4) << 1, 2, kInf, 1.0).finished()}},
      {Gaussian(VectorXd::Zero(4), equicorrelated(4, -0.2)),
       LinearConstraints::from_box(VectorXd::Constant(4, 0.5), VectorXd::Constant(4, 2.0))},
      {standard(5), p8(5)}};
  int index = 0;
  for (const Case& c : cases) {
    CAPTURE(index);
    TiltingSampler tilting;
    RejectionSampler rejection;
    RandomStream r1(10 + index, derive_stream(StreamPurpose::kTruncatedDraw, 3));
    RandomStream r2(20 + index, derive_stream(StreamPurpose::kTruncatedDraw, 4));
    const TruncatedDraws a = tilting.sample(c.g, c.region, 3000, r1);
    const TruncatedDraws b = rejection.sample(c.g, c.region, 3000, r2);
    REQUIRE(a.draws.cols() == 3000);
    REQUIRE(b.draws.cols() == 3000);
    CHECK(a.bound_violations == 0);
    // Every coordinate and one projection that mixes them; Holm over the family.
    std::vector<double> p;
    for (int i = 0; i < c.g.dim(); ++i)
      p.push_back(stats::ks_two_sample(coordinate(a.draws, i), coordinate(b.draws, i)).p_value);
    const VectorXd w = VectorXd::LinSpaced(c.g.dim(), 1.0, -1.0);
    const MatrixXd pa = w.transpose() * a.draws, pb = w.transpose() * b.draws;
    p.push_back(stats::ks_two_sample(coordinate(pa, 0), coordinate(pb, 0)).p_value);
    for (double q : stats::holm_adjust(p)) CHECK(q > kKsP);
    ++index;
  }
}

TEST_CASE("the tilting sampler on a far-tail 2-D triangle matches its exact marginal",
          "[tilting][sampler]") {
  // P5b: x ≥ 10, y ≥ 10, x + y ≤ 21 (mass 5.8e-47, out of reach of rejection). The exact
  // marginal CDF of x: ∫_10^x φ(s)(Φ(21 − s) − Φ(10)) ds / mass, by Gauss–Kronrod.
  const auto region = triangle(10, 21);
  TiltingSampler sampler;
  RandomStream rng(8, derive_stream(StreamPurpose::kTruncatedDraw, 5));
  const TruncatedDraws t = sampler.sample(standard(2), region, 3000, rng);
  REQUIRE(t.draws.cols() == 3000);
  const double log_mass = std::log(5.804246104641045e-47);
  auto density = [&](double s) {
    return std::exp(log_normal_pdf(s) + log_normal_interval(10.0, 21.0 - s) - log_mass);
  };
  auto cdf = [&](double x) {
    if (x <= 10.0) return 0.0;
    if (x >= 11.0) return 1.0;
    return boost::math::quadrature::gauss_kronrod<double, 31>::integrate(density, 10.0, x, 8,
                                                                         1e-12);
  };
  CHECK(cdf(11.0 - 1e-12) == Approx(1.0).epsilon(1e-8));
  CHECK(stats::ks_one_sample(coordinate(t.draws, 0), cdf).p_value > kKsP);
  CHECK(stats::ks_one_sample(coordinate(t.draws, 1), cdf).p_value > kKsP);  // symmetric
}

TEST_CASE("ψ* is a certified bound whatever the solve: no proposal weighs more",
          "[tilting][sampler]") {
  // docs/design.md §3.5. With no Newton and no ascent iterations allowed the saddle point is
  // never solved (kNotConverged): ψ* must then come from the bound's certificate (the majorant's
  // supremum over y at the unsolved μ, or the untilted bound), never from ψ at the unsolved point.
  // Regions: P8 (d = 5, m = 9, rows merged) and a 3-D box cut by a sum (m = 4).
  MatrixXd A3(4, 3);
  A3 << 1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 1, 1;
  const LinearConstraints r3{A3, (VectorXd(4) << -1, -1, 0, -kInf).finished(),
                             (VectorXd(4) << 1, 2, kInf, 1.0).finished()};
  const Gaussian g3((VectorXd(3) << 0.1, -0.2, 0.3).finished(), equicorrelated(3, 0.3));
  struct Case {
    Gaussian g;
    LinearConstraints region;
  };
  const std::vector<Case> cases = {{standard(5), p8(5)}, {g3, r3}};
  TiltingOptions crippled;
  crippled.max_newton_iterations = 0;
  crippled.max_fallback_iterations = 0;
  int index = 0;
  for (const Case& c : cases) {
    CAPTURE(index);
    const auto solved = prepare_tilting(c.g, c.region);
    const auto unsolved = prepare_tilting(c.g, c.region, crippled);
    REQUIRE(unsolved->solve == TiltingSolve::kNotConverged);
    REQUIRE(solved->solve != TiltingSolve::kNotConverged);
    // Both bound the mass (the solved set-up's estimate, 20 000 proposals, within 5 s.e.).
    RandomStream est(7, derive_stream(StreamPurpose::kMassEstimate, index));
    const MassEstimate m = tilting_estimate(*solved, 20000, est);
    const double log_low = m.log_probability + std::log1p(-kZ * m.relative_error);
    CHECK(solved->psi_star >= log_low);
    CHECK(unsolved->psi_star >= solved->psi_star - 1e-9);
    for (const auto* s : {solved.get(), unsolved.get()}) {
      RandomStream rng(8, derive_stream(StreamPurpose::kTruncatedDraw, index));
      std::vector<double> y(s->pivots);
      double worst = -kInf;
      for (int i = 0; i < 20000; ++i)
        worst = std::max(worst, tilting_proposal(*s, rng, y.data(), false) - s->psi_star);
      CAPTURE(s->psi_star, worst);
      CHECK(worst <= 1e-9 * std::max(1.0, std::abs(s->psi_star)));
    }
    // The sampler on the unsolved set-up still accepts and reports no violation.
    TiltingSampler sampler;
    RandomStream rng(9, derive_stream(StreamPurpose::kTruncatedDraw, 10 + index));
    const TruncatedDraws t = sampler.sample_with(*unsolved, c.g, 500, rng);
    CHECK(t.draws.cols() == 500);
    CHECK(t.bound_violations == 0);
    ++index;
  }
}
