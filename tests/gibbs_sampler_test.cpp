// The Gibbs sampler (gibbs_sampler.hpp). MCMC: draws are correlated, so checks use batch means
// (50 batches: the batch averages are nearly independent when a batch is much longer than the
// autocorrelation time), |z| < 5.
#include "constellation/gibbs_sampler.hpp"

#include <Eigen/Dense>
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>

#include "constellation/normal.hpp"

using namespace constellation;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// z-score of the sample mean of v against `expected` by batch means.
double batch_z(const std::vector<double>& v, double expected, int batches = 50) {
  const int per = static_cast<int>(v.size()) / batches;
  double sum = 0.0, sum2 = 0.0;
  for (int b = 0; b < batches; ++b) {
    double m = 0.0;
    for (int i = 0; i < per; ++i) m += v[b * per + i];
    m /= per;
    sum += m;
    sum2 += m * m;
  }
  const double mean = sum / batches;
  const double var = (sum2 / batches - mean * mean) * batches / (batches - 1);
  return (mean - expected) / std::sqrt(var / batches);
}

}  // namespace

TEST_CASE("Gibbs converges to the truncated law (moments by batch means)", "[gibbs]") {
  SECTION("d = 1: mean of the truncated normal") {
    const Gaussian g(VectorXd::Zero(1), MatrixXd::Identity(1, 1));
    GibbsSampler sampler;
    RandomStream rng(1, derive_stream(StreamPurpose::kTruncatedDraw, 1));
    const TruncatedDraws t = sampler.sample(
        g, LinearConstraints::from_box(VectorXd::Constant(1, 1.0), VectorXd::Constant(1, 2.0)),
        10000, rng);
    REQUIRE(t.draws.cols() == 10000);
    const double mean = (normal_pdf(1.0) - normal_pdf(2.0)) / (normal_cdf(2.0) - normal_cdf(1.0));
    std::vector<double> v(t.draws.data(), t.draws.data() + t.draws.size());
    CHECK(std::abs(batch_z(v, mean)) < 5.0);
  }
  SECTION("P8 (m > d): every coordinate's mean and the ordering fractions") {
    // x_1 ≥ … ≥ x_5 ≥ 0 for iid N(0, 1): the order statistics of |N(0,1)|, whose means are
    // E[X_(k)] computed here by the exact formula for half-normal order statistics.
    const int d = 5;
    MatrixXd A = MatrixXd::Zero(2 * d - 1, d);
    int r = 0;
    for (int i = 0; i + 1 < d; ++i, ++r) {
      A(r, i + 1) = 1.0;
      A(r, i) = -1.0;
    }
    for (int i = 0; i < d; ++i, ++r) A(r, i) = -1.0;
    const LinearConstraints region{A, VectorXd::Constant(2 * d - 1, -kInf),
                                   VectorXd::Zero(2 * d - 1)};
    const Gaussian g(VectorXd::Zero(d), MatrixXd::Identity(d, d));
    SamplerOptions o;
    o.gibbs_burn_in = 500;
    o.gibbs_thin = 2;
    GibbsSampler sampler(o);
    CHECK_FALSE(sampler.is_exact());
    RandomStream rng(2, derive_stream(StreamPurpose::kTruncatedDraw, 2));
    const int n = 40000;
    const TruncatedDraws t = sampler.sample(g, region, n, rng);
    REQUIRE(t.draws.cols() == n);
    CHECK(t.proposals == 500 + 2 * n);
    int outside = 0;
    for (int j = 0; j < n; ++j) outside += !region.contains(t.draws.col(j), 1e-12);
    CHECK(outside == 0);
    // E[k-th largest of d half-normals] = ∫ x · d!/((k−1)!(d−k)!) F^{d−k} (1−F)^{k−1} f dx with
    // F(x) = 2Φ(x) − 1, f = 2φ: a midpoint rule on [0, 12] with 1e5 cells (error < 1e-8).
    for (int k = 1; k <= d; ++k) {
      double binom = 1.0;
      for (int i = 1; i <= d; ++i) binom *= i;
      for (int i = 1; i < k; ++i) binom /= i;
      for (int i = 1; i <= d - k; ++i) binom /= i;
      double e = 0.0;
      const int cells = 100000;
      const double h = 12.0 / cells;
      for (int c = 0; c < cells; ++c) {
        const double x = (c + 0.5) * h;
        const double F = 2.0 * normal_cdf(x) - 1.0;
        e += x * binom * std::pow(F, d - k) * std::pow(1.0 - F, k - 1) * 2.0 * normal_pdf(x) * h;
      }
      std::vector<double> v(n);
      for (int j = 0; j < n; ++j) v[j] = t.draws(k - 1, j);
      CAPTURE(k, e);
      CHECK(std::abs(batch_z(v, e)) < 5.0);
    }
  }
  SECTION("a warm start from the tilting set-up is reused; empty regions give no draw") {
    const Gaussian g(VectorXd::Zero(2), MatrixXd::Identity(2, 2));
    MatrixXd A(3, 2);
    A << -1, -1, 1, 0, 0, 1;
    const LinearConstraints empty{A, VectorXd::Constant(3, -kInf),
                                  (VectorXd(3) << -3, 1, 1).finished()};
    GibbsSampler sampler;
    RandomStream rng(3, 3);
    CHECK(sampler.sample(g, empty, 10, rng).status == SampleStatus::kEmpty);
    const LinearConstraints box =
        LinearConstraints::from_box(VectorXd::Constant(2, 0.5), VectorXd::Constant(2, 1.0));
    const auto setup = prepare_tilting(g, box);
    RandomStream r1(4, 4), r2(4, 4);
    CHECK(sampler.sample(g, box, 100, r1, setup.get()).draws ==
          sampler.sample(g, box, 100, r2).draws);
  }
}
