// The exact-2d sampler (exact2d_sampler.hpp): the tabulated marginal's mass against the exact
// values of datasets/cdf-cases/README.md (P1, P3, P4, P5, P5b), its CDF against independent
// quadrature, and Kolmogorov–Smirnov tests of the draws against exact marginal laws (p > 1e-4 per
// test).
#include "constellation/exact2d_sampler.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <boost/math/quadrature/gauss_kronrod.hpp>
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <numbers>

#include "constellation/linear_constraints.hpp"
#include "constellation/normal.hpp"
#include "constellation/verify/stats.hpp"
#include "support/slice_quadrature.hpp"

using namespace constellation;
namespace stats = constellation::verify::stats;
using constellation::test::integrate_slices;
using constellation::test::row;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

LinearConstraints upper_rows(const MatrixXd& A, const VectorXd& b) {
  return LinearConstraints{A, VectorXd::Constant(A.rows(), -kInf), b};
}

LinearConstraints triangle(double t, double s) {
  MatrixXd A(3, 2);
  A << -1, 0, 0, -1, 1, 1;
  return upper_rows(A, (VectorXd(3) << -t, -t, s).finished());
}

// Regular hexagon of inradius r centred at 0.
LinearConstraints hexagon(double r) {
  MatrixXd A(6, 2);
  for (int k = 0; k < 6; ++k) {
    const double t = k * std::numbers::pi / 3.0;
    A.row(k) << std::cos(t), std::sin(t);
  }
  return upper_rows(A, VectorXd::Constant(6, r));
}

}  // namespace

TEST_CASE("the slice marginal's mass equals the exact 2-D values, far tails included",
          "[exact2d]") {
  struct Case {
    const char* name;
    LinearConstraints region;
    double exact;
  };
  const std::vector<Case> cases = {
      {"P1", triangle(0, 1), 0.0677300307008491},
      {"P2", upper_rows((MatrixXd(3, 2) << -1, 0, 0, -1, -1, 1).finished(), VectorXd::Zero(3)),
       0.125},
      {"P3 r=1", hexagon(1.0), 0.4231530446692407},
      {"P3 r=2", hexagon(2.0), 0.8878168857219026},
      {"P5", triangle(4, 9), 9.437288314716792e-10},
      {"P5b", triangle(10, 21), 5.804246104641045e-47}};
  const Gaussian g(VectorXd::Zero(2), MatrixXd::Identity(2, 2));
  for (const Case& c : cases) {
    CAPTURE(c.name);
    const WhiteRegion w = normalized_white_region(g, c.region);
    const SliceMarginal2d m(w.constraints.A, w.constraints.lower, w.constraints.upper);
    REQUIRE_FALSE(m.empty());
    CHECK(m.log_mass() == Approx(std::log(c.exact)).epsilon(1e-12));
  }
  SECTION("P4: mean and covariance, five rows") {
    const Gaussian g4((VectorXd(2) << 0.5, -0.3).finished(),
                      (MatrixXd(2, 2) << 2, 0.6, 0.6, 1).finished());
    MatrixXd A(5, 2);
    A << 1, 0, -1, 0, 0, 1, 0, -1, 1, 1;
    const WhiteRegion w =
        normalized_white_region(g4, upper_rows(A, (VectorXd(5) << 2, 1, 1.5, 1, 2.5).finished()));
    const SliceMarginal2d m(w.constraints.A, w.constraints.lower, w.constraints.upper);
    CHECK(std::exp(m.log_mass()) == Approx(0.509573733565649).epsilon(1e-12));
  }
  SECTION("empty and measure-zero regions") {
    MatrixXd A(3, 2);
    A << -1, -1, 1, 0, 0, 1;
    const SliceMarginal2d e(A, VectorXd::Constant(3, -kInf), (VectorXd(3) << -3, 1, 1).finished());
    CHECK(e.empty());
    CHECK(e.log_mass() == -kInf);
    MatrixXd B(2, 2);
    B << 1, 1, -1, -1;  // x + y = 0: a line
    const SliceMarginal2d line(B, VectorXd::Constant(2, -kInf), VectorXd::Zero(2));
    CHECK(line.empty());
  }
}

// Each law test runs for both ways of drawing z1 (table, envelope). KS thresholds 1e-4: the
// false-failure probability is ≤ 1e-4 per check (3 checks × 2 methods here, 2 × 2 below).
TEST_CASE("exact-2d draws follow the exact marginal laws (KS)", "[exact2d]") {
  const Exact2dDraw method = GENERATE(Exact2dDraw::kTable, Exact2dDraw::kEnvelope);
  CAPTURE(static_cast<int>(method));
  // A correlated Gaussian on P4's pentagon: test x1, x2 and x1 − x2 against their exact CDFs,
  // computed independently by Gauss–Kronrod over the polygon slices in action coordinates.
  const VectorXd mu = (VectorXd(2) << 0.5, -0.3).finished();
  const MatrixXd S = (MatrixXd(2, 2) << 2, 0.6, 0.6, 1).finished();
  const Gaussian g(mu, S);
  MatrixXd A(5, 2);
  A << 1, 0, -1, 0, 0, 1, 0, -1, 1, 1;
  const VectorXd b = (VectorXd(5) << 2, 1, 1.5, 1, 2.5).finished();
  const LinearConstraints region = upper_rows(A, b);
  Exact2dSampler sampler({}, method);
  RandomStream rng(11, derive_stream(StreamPurpose::kTruncatedDraw, 1));
  const int n = 5000;
  const TruncatedDraws t = sampler.sample(g, region, n, rng);
  REQUIRE(t.draws.cols() == n);
  CHECK(t.proposals == n);

  // CDF of w·x: P(w·x ≤ c, x ∈ P) / P(x ∈ P) with the extra row, by 1-D slices of the white
  // law (z2 given z1), written out here without the sampler's code.
  auto mass_below = [&](const VectorXd& w, double c) {
    LinearConstraints s = region;
    if (w.size()) {
      s.A.conservativeResize(6, 2);
      s.A.row(5) = w.transpose();
      s.lower.conservativeResize(6);
      s.upper.conservativeResize(6);
      s.lower[5] = -kInf;
      s.upper[5] = c;
    }
    const LinearConstraints wh = s.whitened(g);
    auto f = [&](double z1) {
      double lo = -kInf, hi = kInf;
      for (int i = 0; i < wh.rows(); ++i) {
        const double a1 = wh.A(i, 0), a2 = wh.A(i, 1);
        if (a2 == 0.0) {
          if (a1 * z1 < wh.lower[i] || a1 * z1 > wh.upper[i]) return 0.0;
          continue;
        }
        double l = (wh.lower[i] - a1 * z1) / a2, u = (wh.upper[i] - a1 * z1) / a2;
        if (a2 < 0) std::swap(l, u);
        lo = std::max(lo, l);
        hi = std::min(hi, u);
      }
      return lo < hi ? normal_pdf(z1) * std::exp(log_normal_interval(lo, hi)) : 0.0;
    };
    return integrate_slices(wh, -10.0, 10.0, f);
  };
  const double total = mass_below(VectorXd(), 0.0);
  for (const VectorXd& w : {(VectorXd(2) << 1, 0).finished(), (VectorXd(2) << 0, 1).finished(),
                            (VectorXd(2) << 1, -1).finished()}) {
    CAPTURE(w.transpose());
    const MatrixXd proj = w.transpose() * t.draws;
    const auto ks = stats::ks_one_sample(
        row(proj, 0), [&](double c) { return std::clamp(mass_below(w, c) / total, 0.0, 1.0); });
    CHECK(ks.p_value > 1e-4);
  }
}

TEST_CASE("exact-2d: the marginal CDF matches quadrature, far-tail draws are exact", "[exact2d]") {
  // P5b (mass 5.8e-47): z1 ∈ [10, 11] with density ∝ φ(z1)(Φ(21 − z1) − Φ(10)).
  const Gaussian g(VectorXd::Zero(2), MatrixXd::Identity(2, 2));
  const WhiteRegion w = normalized_white_region(g, triangle(10, 21));
  const SliceMarginal2d m(w.constraints.A, w.constraints.lower, w.constraints.upper);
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
  for (double x : {10.0001, 10.01, 10.05, 10.1, 10.3, 10.9})
    CHECK(m.cdf(x) == Approx(cdf(x)).epsilon(1e-10));
  for (Exact2dDraw method : {Exact2dDraw::kTable, Exact2dDraw::kEnvelope}) {
    Exact2dSampler sampler({}, method);
    RandomStream rng(12, derive_stream(StreamPurpose::kTruncatedDraw, 2));
    const TruncatedDraws t = sampler.sample(g, triangle(10, 21), 4000, rng);
    REQUIRE(t.draws.cols() == 4000);
    CHECK(stats::ks_one_sample(row(t.draws, 0), cdf).p_value > 1e-4);
    CHECK(stats::ks_one_sample(row(t.draws, 1), cdf).p_value > 1e-4);
  }
}

TEST_CASE("exact-2d in d = 1 and with a rank-1 covariance", "[exact2d]") {
  Exact2dSampler sampler;
  RandomStream rng(13, derive_stream(StreamPurpose::kTruncatedDraw, 3));
  SECTION("d = 1") {
    const Gaussian g(VectorXd::Constant(1, 1.0), MatrixXd::Constant(1, 1, 0.25));
    const TruncatedDraws t = sampler.sample(
        g, LinearConstraints::from_box(VectorXd::Constant(1, 2.0), VectorXd::Constant(1, kInf)),
        3000, rng);
    REQUIRE(t.draws.cols() == 3000);
    const double p2 = normal_cdf(-2.0);
    CHECK(stats::ks_one_sample(row(t.draws, 0), [&](double x) {
            return x <= 2.0 ? 0.0 : 1.0 - normal_cdf(-(x - 1.0) / 0.5) / p2;
          }).p_value > 1e-4);
  }
  SECTION("d = 2, rank 1: draws on the line x2 = 2 x1") {
    const Gaussian g(VectorXd::Zero(2), (MatrixXd(2, 2) << 1, 2, 2, 4).finished(), true);
    MatrixXd A(2, 2);
    A << 1, 1, -1, 0;
    const TruncatedDraws t =
        sampler.sample(g, upper_rows(A, (VectorXd(2) << 3, 1).finished()), 2000, rng);
    REQUIRE(t.draws.cols() == 2000);
    CHECK((t.draws.row(1) - 2.0 * t.draws.row(0)).cwiseAbs().maxCoeff() <= 1e-12);
    const double pa = normal_cdf(-1.0), pb = normal_cdf(1.0);
    CHECK(stats::ks_one_sample(row(t.draws, 0), [&](double x) {
            return std::clamp((normal_cdf(x) - pa) / (pb - pa), 0.0, 1.0);
          }).p_value > 1e-4);
  }
}

TEST_CASE("exact-2d: far-tail tables stay small (rounding noise is not refined away)",
          "[exact2d]") {
  // In far tails log f is hundreds, so the scaled density exp(log f − log f_max) carries
  // relative rounding noise far above 1e-14; a table that insisted on 1e-14 split every cell
  // to the depth limit (2^40 cells: a hang inside the walk sampler, seen in the verify study).
  const Gaussian g(VectorXd::Zero(2), MatrixXd::Identity(2, 2));
  for (double t : {3.0, 8.0, 15.0, 25.0, 30.0, 37.0}) {
    for (double width : {1e-3, 0.3, 4.0}) {
      CAPTURE(t, width);
      const WhiteRegion w = normalized_white_region(g, triangle(t, 2.0 * t + width));
      const SliceMarginal2d m(w.constraints.A, w.constraints.lower, w.constraints.upper);
      REQUIRE(!m.empty());
      CHECK(m.cells() <= 4096);
      // The mass against the triangle's exact log mass by independent quadrature.
      auto f = [&](double s) {
        return std::exp(log_normal_pdf(s) + log_normal_interval(t, 2.0 * t + width - s) -
                        m.log_mass());
      };
      const double ratio =
          boost::math::quadrature::gauss_kronrod<double, 31>::integrate(f, t, t + width, 12, 1e-13);
      CHECK(ratio == Approx(1.0).epsilon(1e-9));
      RandomStream rng(5, derive_stream(StreamPurpose::kTruncatedDraw, 7));
      const TruncatedDraws d = Exact2dSampler().sample(g, triangle(t, 2.0 * t + width), 200, rng);
      REQUIRE(d.draws.cols() == 200);
      for (Eigen::Index j = 0; j < d.draws.cols(); ++j) {
        CHECK(d.draws(0, j) >= t);
        CHECK(d.draws(1, j) >= t);
        CHECK(d.draws(0, j) + d.draws(1, j) <= 2.0 * t + width + 1e-9);
      }
    }
  }
}

TEST_CASE("envelope-2d: exact marginal (KS against the table's CDF), tails, acceptance",
          "[exact2d]") {
  // The table's CDF (checked against quadrature above) is the reference; regions from the
  // centre to the far tail (the triangle x1, x2 ≥ t, x1 + x2 ≤ 2t + w), a thin sliver, an
  // unbounded wedge. KS at 1e-4 per region (false-failure probability ≤ 8e-4 overall).
  const Gaussian g(VectorXd::Zero(2), MatrixXd::Identity(2, 2));
  MatrixXd W(2, 2);
  W << 1, -0.3, -1, -0.5;
  const std::vector<LinearConstraints> regions = {triangle(-1.0, 1.5),
                                                  triangle(0.5, 3.0),
                                                  triangle(3.0, 6.5),
                                                  triangle(15.0, 30.2),
                                                  triangle(37.0, 74.5),
                                                  triangle(2.0, 4.001),
                                                  upper_rows(W, VectorXd::Constant(2, 0.2)),
                                                  triangle(-6.0, 20.0)};
  int k = 0;
  for (const LinearConstraints& region : regions) {
    CAPTURE(k);
    const WhiteRegion w = normalized_white_region(g, region);
    const SliceMarginal2d table(w.constraints.A, w.constraints.lower, w.constraints.upper);
    const SliceMarginal2d env(w.constraints.A, w.constraints.lower, w.constraints.upper,
                              Exact2dDraw::kEnvelope);
    REQUIRE(env.method() == Exact2dDraw::kEnvelope);  // the envelope was built
    // ∫h ≥ ∫f: acceptance ≤ 1, and high enough to be worth it (≥ 0.5 on these shapes).
    const double acceptance = std::exp(table.log_mass() - env.envelope_log_mass());
    CHECK(acceptance <= 1.0 + 1e-9);
    CHECK(acceptance >= 0.5);
    RandomStream rng(31, derive_stream(StreamPurpose::kTruncatedDraw, 40 + k));
    const TruncatedDraws t =
        Exact2dSampler({}, Exact2dDraw::kEnvelope).sample(g, region, 3000, rng);
    REQUIRE(t.draws.cols() == 3000);
    CHECK(stats::ks_one_sample(row(t.draws, 0), [&](double x) { return table.cdf(x); }).p_value >
          1e-4);
    ++k;
  }
}
