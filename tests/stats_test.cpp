// Tests of the statistics library (verify/stats.cpp) against SciPy 1.10.1 (Debian 12's
// python3-scipy). Every reference value below was printed by the script quoted with it, run
// as /usr/bin/python3 with
//   import numpy as np; from scipy import stats; from scipy.spatial.distance import cdist
//   phi = 0.6180339887498949; r2 = 1.4142135623730951
//   def seq(n, a, p=1.0): return np.array([((i * a) % 1.0) ** p for i in range(1, n + 1)])
// seq() is reproduced bit for bit by seq() here (IEEE fmod and pow of the same doubles).
#include "constellation/verify/stats.hpp"

#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "constellation/rng.hpp"

namespace cs = constellation::verify::stats;
using Catch::Matchers::WithinAbs;
using Catch::Matchers::WithinRel;

namespace {

std::vector<double> seq(int n, double a, double p = 1.0) {
  std::vector<double> v;
  for (int i = 1; i <= n; ++i) v.push_back(std::pow(std::fmod(i * a, 1.0), p));
  return v;
}
constexpr double kPhi = 0.6180339887498949;
constexpr double kR2 = 1.4142135623730951;

}  // namespace

TEST_CASE("chi-square upper tail matches scipy.stats.chi2.sf", "[stats]") {
  // [stats.chi2.sf(x, k) for x, k in [(3.2,1),(10.5,7),(150.0,120),(0.01,3),(80.0,20)]]
  CHECK_THAT(cs::chi_square_sf(3.2, 1), WithinRel(0.07363827012030258, 1e-12));
  CHECK_THAT(cs::chi_square_sf(10.5, 7), WithinRel(0.1619644930794282, 1e-12));
  CHECK_THAT(cs::chi_square_sf(150.0, 120), WithinRel(0.03307348091130466, 1e-12));
  CHECK_THAT(cs::chi_square_sf(0.01, 3), WithinRel(0.9997348349413444, 1e-12));
  CHECK_THAT(cs::chi_square_sf(80.0, 20), WithinRel(3.925932226286184e-09, 1e-10));
  CHECK(cs::chi_square_sf(0.0, 4) == 1.0);
  CHECK(cs::chi_square_sf(-1.0, 4) == 1.0);
}

TEST_CASE("two-sided normal p-value", "[stats]") {
  CHECK_THAT(cs::normal_two_sided_p(1.959963984540054), WithinRel(0.05, 1e-12));
  CHECK(cs::normal_two_sided_p(0.0) == 1.0);
  // [2 * stats.norm.sf(z) for z in [1.959963984540054, 10]] = [0.05, 1.523970604832094e-23]
  CHECK_THAT(cs::normal_two_sided_p(-10.0), WithinRel(1.523970604832094e-23, 1e-12));
}

TEST_CASE("Pearson chi-square and homogeneity match scipy", "[stats]") {
  // obs = [18, 25, 31, 26]; pr = [0.2, 0.25, 0.3, 0.25]; stats.chisquare(obs, pr * obs.sum())
  const cs::ChiSquareResult r = cs::chi_square_gof({18, 25, 31, 26}, {0.2, 0.25, 0.3, 0.25});
  CHECK(r.dof == 3);
  CHECK(r.pooled == 0);
  CHECK_THAT(r.statistic, WithinRel(0.2733333333333333, 1e-12));
  CHECK_THAT(r.p_value, WithinRel(0.9649631731173733, 1e-12));
  // stats.chi2_contingency([[18, 25, 31, 26], [30, 22, 40, 28]], correction=False)
  const cs::ChiSquareResult t = cs::chi_square_two_sample({18, 25, 31, 26}, {30, 22, 40, 28});
  CHECK(t.dof == 3);
  CHECK_THAT(t.statistic, WithinRel(2.609795243750392, 1e-12));
  CHECK_THAT(t.p_value, WithinRel(0.4557749013608361, 1e-12));
}

TEST_CASE("chi-square pools small cells and inflates by the probabilities' error", "[stats]") {
  // Expected counts 50, 45, 3, 2: the last two are pooled into one cell of expectation 5.
  const cs::ChiSquareResult r =
      cs::chi_square_gof({52, 41, 4, 3}, {0.5, 0.45, 0.03, 0.02}, {}, 5.0);
  CHECK(r.pooled == 2);
  CHECK(r.cells == 3);
  CHECK(r.dof == 2);
  const double expect = 4.0 / 50 + 16.0 / 45 + 4.0 / 5;
  CHECK_THAT(r.statistic, WithinRel(expect, 1e-12));
  // A pooled cell still below 5 joins the smallest other cell: 3 + 1 expected → merged.
  const cs::ChiSquareResult q = cs::chi_square_gof({60, 36, 3, 1}, {0.6, 0.36, 0.03, 0.01});
  CHECK(q.cells == 2);
  CHECK(q.dof == 1);
  // σ of the probabilities enlarges the variance: n p + (n σ)².
  const cs::ChiSquareResult s = cs::chi_square_gof({60, 40}, {0.5, 0.5}, {0.05, 0.05});
  CHECK_THAT(s.statistic, WithinRel(2 * 100.0 / (50.0 + 25.0), 1e-12));
}

TEST_CASE("exact binomial test matches scipy.stats.binomtest", "[stats]") {
  // [stats.binomtest(k, n, p).pvalue for k, n, p in [(3,10,0.5),(7,20,0.2),(480,1000,0.5),
  //   (12,1000,0.005),(0,50,0.01),(95,100,0.9),(1001500,2000000,0.5),(3,1000,0.001)]]
  CHECK_THAT(cs::binomial_exact_p(3, 10, 0.5), WithinRel(0.34375, 1e-10));
  CHECK_THAT(cs::binomial_exact_p(7, 20, 0.2), WithinRel(0.09822172861346881, 1e-10));
  CHECK_THAT(cs::binomial_exact_p(480, 1000, 0.5), WithinRel(0.2174482932041409, 1e-10));
  CHECK_THAT(cs::binomial_exact_p(12, 1000, 0.005), WithinRel(0.005330011206256366, 1e-10));
  CHECK_THAT(cs::binomial_exact_p(0, 50, 0.01), WithinRel(1.0, 1e-12));
  CHECK_THAT(cs::binomial_exact_p(95, 100, 0.9), WithinRel(0.13014985175191435, 1e-10));
  CHECK_THAT(cs::binomial_exact_p(1001500, 2000000, 0.5), WithinRel(0.03395433726146368, 1e-8));
  CHECK_THAT(cs::binomial_exact_p(3, 1000, 0.001), WithinRel(0.080209342840201, 1e-10));
}

TEST_CASE("binomial z-test includes the variance of the probability", "[stats]") {
  const cs::ZTest t = cs::binomial_z_test(550, 1000, 0.5);
  CHECK_THAT(t.z, WithinRel(50.0 / std::sqrt(250.0), 1e-12));
  const cs::ZTest u = cs::binomial_z_test(550, 1000, 0.5, 0.01);
  CHECK_THAT(u.z, WithinRel(50.0 / std::sqrt(250.0 + 100.0), 1e-12));
  CHECK(cs::binomial_z_test(0, 1000, 0.0).z == 0.0);
  CHECK(std::isinf(cs::binomial_z_test(1, 1000, 0.0).z));
}

TEST_CASE("exact Kolmogorov distribution matches SciPy's Marsaglia-Tsang-Wang", "[stats]") {
  // from scipy.stats import _ksstats as k   (kstwo.sf itself switches to Pelz-Good for n > 140)
  // [k._kolmogn_DMTW(n, d, cdf=False) for n, d in [(10,0.3),(100,0.1),(1000,0.03),(50,0.05),
  //   (100,0.25),(2000,0.02)]]  and  stats.kstwo.sf(0.6, 5)
  CHECK_THAT(cs::ks_one_sample_sf(10, 0.3).p_value, WithinRel(0.27053557480000034, 1e-11));
  CHECK_THAT(cs::ks_one_sample_sf(100, 0.1).p_value, WithinRel(0.2526927570063894, 1e-11));
  CHECK_THAT(cs::ks_one_sample_sf(1000, 0.03).p_value, WithinRel(0.32269024641330655925, 1e-10));
  CHECK_THAT(cs::ks_one_sample_sf(50, 0.05).p_value, WithinRel(0.9990238098461883, 1e-12));
  CHECK_THAT(cs::ks_one_sample_sf(5, 0.6).p_value, WithinRel(0.03008000000000001, 1e-11));
  CHECK_THAT(cs::ks_one_sample_sf(100, 0.25).p_value, WithinRel(5.408871778578295e-06, 1e-9));
  CHECK_THAT(cs::ks_one_sample_sf(2000, 0.02).p_value, WithinRel(0.39531337200310355686, 1e-10));
  CHECK(cs::ks_one_sample_sf(2000, 0.02).method == cs::KsMethod::kExact);
  CHECK_THAT(cs::kolmogorov_cdf_exact(10, 0.3), WithinRel(1.0 - 0.27053557480000034, 1e-11));
  // Far tail, where 1 − cdf has lost its digits: twice the one-sided Smirnov tail.
  // [2 * special.smirnov(n, d) for n, d in [(100, 0.5), (1000, 0.15)]] (from scipy import
  // special) = [1.2131434371817858e-23, 4.16424802243078e-20] (= stats.kstwo.sf(d, n)).
  CHECK_THAT(cs::ks_one_sample_sf(100, 0.5).p_value, WithinRel(1.2131434371817858e-23, 1e-9));
  CHECK_THAT(cs::ks_one_sample_sf(1000, 0.15).p_value, WithinRel(4.16424802243078e-20, 1e-9));
}

TEST_CASE("asymptotic Kolmogorov law matches scipy.stats.kstwobign", "[stats]") {
  // [stats.kstwobign.sf(l) for l in [0.3, 0.6, 0.9, 1.2, 2.0]]
  CHECK_THAT(cs::kolmogorov_sf_asymptotic(0.3), WithinRel(0.9999906941986655, 1e-12));
  CHECK_THAT(cs::kolmogorov_sf_asymptotic(0.6), WithinRel(0.8642827790506042, 1e-12));
  CHECK_THAT(cs::kolmogorov_sf_asymptotic(0.9), WithinRel(0.3927307079406543, 1e-12));
  CHECK_THAT(cs::kolmogorov_sf_asymptotic(1.2), WithinRel(0.11224966667072497, 1e-12));
  CHECK_THAT(cs::kolmogorov_sf_asymptotic(2.0), WithinRel(0.0006709252557796953, 1e-12));
  // Large n takes Stephens' corrected argument: n = 50000; d = 0.006; sn = np.sqrt(n);
  // stats.kstwobign.sf((sn + 0.12 + 0.11/sn) * d) = 0.05443468187418975, and the exact
  // stats.kstwo.sf(d, n) = 0.05442749636006261.
  const cs::KsResult big = cs::ks_one_sample_sf(50000, 0.006);
  CHECK(big.method == cs::KsMethod::kAsymptotic);
  CHECK_THAT(big.p_value, WithinRel(0.05443468187418975, 1e-12));
  CHECK_THAT(big.p_value, WithinRel(0.05442749636006261, 2e-4));
}

TEST_CASE("one-sample KS test matches scipy.stats.ks_1samp", "[stats]") {
  // x = seq(200, phi, 1.3); r = stats.ks_1samp(x, stats.uniform.cdf, method='exact') gives
  // D = 0.09684582831527311 and p = 0.04385407305013733 (Pelz-Good, n > 140); the exact
  // k._kolmogn_DMTW(200, r.statistic, cdf=False) = 0.043853809351909636.
  const cs::KsResult r = cs::ks_uniform(seq(200, kPhi, 1.3));
  CHECK_THAT(r.statistic, WithinRel(0.09684582831527311, 1e-12));
  CHECK_THAT(r.p_value, WithinRel(0.043853809351909636, 1e-10));
  CHECK_THAT(r.p_value, WithinRel(0.04385407305013733, 1e-5));
}

TEST_CASE("two-sample KS test matches scipy.stats.ks_2samp", "[stats]") {
  // a = seq(60, phi); b = seq(80, r2, 1.2); stats.ks_2samp(a, b, method='exact')
  cs::KsResult r = cs::ks_two_sample(seq(60, kPhi), seq(80, kR2, 1.2));
  CHECK(r.method == cs::KsMethod::kExact);
  CHECK_THAT(r.statistic, WithinRel(0.09166666666666666, 1e-12));
  CHECK_THAT(r.p_value, WithinRel(0.9135635179359093, 1e-9));
  // a = seq(400, phi); b = seq(500, r2, 1.25); stats.ks_2samp(a, b, method='exact')
  r = cs::ks_two_sample(seq(400, kPhi), seq(500, kR2, 1.25));
  CHECK_THAT(r.statistic, WithinRel(0.0855, 1e-12));
  CHECK_THAT(r.p_value, WithinRel(0.07337031678481525, 1e-8));
  // a = seq(300, phi); b = seq(300, r2, 1.3); stats.ks_2samp(a, b, method='exact')
  r = cs::ks_two_sample(seq(300, kPhi), seq(300, kR2, 1.3));
  CHECK_THAT(r.statistic, WithinRel(0.10333333333333333, 1e-12));
  CHECK_THAT(r.p_value, WithinRel(0.0812184963146534, 1e-8));
  // a = seq(4000, phi); b = seq(3000, r2, 1.06); stats.ks_2samp(a, b, method='asymp') gives
  // D = 0.022083333333333344, p = 0.36801094107192367 (kstwo at round(e)); Stephens' form
  // stats.kstwobign.sf((se + 0.12 + 0.11/se) * D), se = sqrt(4000*3000/7000): 0.36962980853311644
  r = cs::ks_two_sample(seq(4000, kPhi), seq(3000, kR2, 1.06));
  CHECK(r.method == cs::KsMethod::kAsymptotic);
  CHECK_THAT(r.statistic, WithinRel(0.022083333333333344, 1e-12));
  CHECK_THAT(r.p_value, WithinRel(0.36962980853311644, 1e-10));
  CHECK_THAT(r.p_value, WithinRel(0.36801094107192367, 1e-2));
}

TEST_CASE("two-sample KS handles ties", "[stats]") {
  // Identical samples: D = 0, p = 1. Disjoint: D = 1.
  const std::vector<double> a = {1, 2, 2, 3, 3, 3};
  CHECK(cs::ks_two_sample(a, a).statistic == 0.0);
  CHECK(cs::ks_two_sample(a, a).p_value == 1.0);
  CHECK(cs::ks_two_sample({1, 2, 3}, {4, 5, 6}).statistic == 1.0);
  // P(D = 1) for m = n = 3 is 2 / C(6, 3) = 0.1.
  CHECK_THAT(cs::ks_two_sample({1, 2, 3}, {4, 5, 6}).p_value, WithinRel(0.1, 1e-12));
}

TEST_CASE("energy distance matches scipy and numpy", "[stats]") {
  // a = seq(50, phi); b = seq(70, r2, 1.5); stats.energy_distance(a, b) ** 2
  const auto to_row = [](const std::vector<double>& v) {
    return Eigen::Map<const Eigen::RowVectorXd>(v.data(), static_cast<Eigen::Index>(v.size()))
        .eval();
  };
  Eigen::MatrixXd a = to_row(seq(50, kPhi)), b = to_row(seq(70, kR2, 1.5));
  CHECK_THAT(cs::energy_distance_squared(a, b), WithinRel(0.022429894717645504, 1e-10));
  // X = np.stack([seq(40, phi), seq(40, r2)], 1); Y = np.stack([seq(30, r2, 1.3),
  // seq(30, phi, 0.8)], 1); 2*cdist(X,Y).mean() - cdist(X,X).mean() - cdist(Y,Y).mean()
  Eigen::MatrixXd X(2, 40), Y(2, 30);
  X.row(0) = to_row(seq(40, kPhi));
  X.row(1) = to_row(seq(40, kR2));
  Y.row(0) = to_row(seq(30, kR2, 1.3));
  Y.row(1) = to_row(seq(30, kPhi, 0.8));
  CHECK_THAT(cs::energy_distance_squared(X, Y), WithinRel(0.025091218973265605, 1e-10));
}

TEST_CASE("energy permutation test: reproducible, calibrated and powerful", "[stats]") {
  using constellation::RandomStream;
  RandomStream rng(11, 3);
  Eigen::MatrixXd X(2, 150), Y(2, 150), Z(2, 150);
  for (int i = 0; i < 150; ++i) {
    X.col(i) = rng.normal_vector(2);
    Y.col(i) = rng.normal_vector(2);
    Z.col(i) = rng.normal_vector(2) * 1.5;  // same mean, wider: the alternative
  }
  const cs::EnergyResult same = cs::energy_test(X, Y, 199, 5, 1);
  const cs::EnergyResult again = cs::energy_test(X, Y, 199, 5, 1);
  CHECK(same.p_value == again.p_value);
  CHECK(same.statistic == again.statistic);
  CHECK(same.permutations == 199);
  const cs::EnergyResult diff = cs::energy_test(X, Z, 199, 5, 2);
  // Under the alternative the observed statistic exceeds every permutation (p = 1/200); the
  // probability of that under scale 1.5 with n = 150 is ≈ 1 (power of the test, measured).
  CHECK(diff.p_value == 1.0 / 200.0);
  // Calibration: over 60 independent null pairs the p-values are uniform (KS, α = 1e-3).
  std::vector<double> ps;
  for (int rep = 0; rep < 60; ++rep) {
    RandomStream r(12, static_cast<std::uint64_t>(rep));
    Eigen::MatrixXd A(2, 40), B(2, 40);
    for (int i = 0; i < 40; ++i) {
      A.col(i) = r.normal_vector(2);
      B.col(i) = r.normal_vector(2);
    }
    ps.push_back(cs::energy_test(A, B, 99, 7, static_cast<std::uint64_t>(rep)).p_value);
  }
  CHECK(cs::ks_uniform(ps).p_value > 1e-3);
}

TEST_CASE("Holm and Benjamini-Hochberg adjustments", "[stats]") {
  // p = [0.01, 0.04, 0.03, 0.005, 0.5, 0.2] with the step-down / step-up formulas in numpy:
  // Holm  max.accumulate((m - arange(m)) * p[o]) → [0.05, 0.12, 0.12, 0.03, 0.5, 0.4]
  // BH    min.accumulate((m * p[o] / arange(1, m+1))[::-1])[::-1] → [0.03, 0.06, 0.06, 0.03,
  //       0.5, 0.24000000000000005]
  const std::vector<double> p = {0.01, 0.04, 0.03, 0.005, 0.5, 0.2};
  const std::vector<double> holm = cs::holm_adjust(p);
  const std::vector<double> bh = cs::benjamini_hochberg_adjust(p);
  const std::vector<double> holm_ref = {0.05, 0.12, 0.12, 0.03, 0.5, 0.4};
  const std::vector<double> bh_ref = {0.03, 0.06, 0.06, 0.03, 0.5, 0.24000000000000005};
  for (std::size_t i = 0; i < p.size(); ++i) {
    CHECK_THAT(holm[i], WithinRel(holm_ref[i], 1e-12));
    CHECK_THAT(bh[i], WithinRel(bh_ref[i], 1e-12));
  }
  CHECK(cs::holm_adjust({}).empty());
}

TEST_CASE("KS of uniform p-values accepts uniform and rejects skewed", "[stats]") {
  using constellation::RandomStream;
  RandomStream rng(3, 4);
  std::vector<double> u, skew;
  for (int i = 0; i < 2000; ++i) {
    const double x = rng.uniform();
    u.push_back(x);
    skew.push_back(x * x);  // P(p ≤ t) = √t: too many small p-values
  }
  // False-failure probability of the first check: 1e-4 (the p-value is uniform).
  CHECK(cs::ks_uniform(u).p_value > 1e-4);
  CHECK(cs::ks_uniform(skew).p_value < 1e-10);
}

TEST_CASE("uniform_index is unbiased and in range", "[stats]") {
  using constellation::RandomStream;
  RandomStream rng(9, 9);
  std::vector<std::int64_t> counts(7, 0);
  const int n = 70000;
  for (int i = 0; i < n; ++i) {
    const std::uint64_t k = cs::uniform_index(rng, 7);
    REQUIRE(k < 7);
    ++counts[k];
  }
  // χ² test of uniformity, α = 1e-4.
  CHECK(cs::chi_square_gof(counts, std::vector<double>(7, 1.0 / 7)).p_value > 1e-4);
  CHECK(cs::uniform_index(rng, 1) == 0);
}
