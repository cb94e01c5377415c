// Statistical tests for the verification study (docs/design.md §6): goodness of fit of counts,
// binomial tests, one- and two-sample Kolmogorov–Smirnov, the energy distance with a permutation
// p-value, and multiple-testing corrections.
//
// Every test returns its statistic, its p-value and what the p-value was computed from
// (degrees of freedom, method), so that a verdict can be traced to its numbers. p-values are
// upper-tail probabilities of the statistic under the null hypothesis. tests/stats_test.cpp
// checks each function against SciPy 1.10.1 (the values and the script lines that produced them
// are pasted there).
//
// Example:
//   ChiSquareResult c = chi_square_gof(counts, probabilities);   // counts vs a law
//   KsResult k = ks_two_sample(walk_x, rejection_x);             // one coordinate
//   std::vector<double> q = holm_adjust(p_values);               // family-wise verdict
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string_view>
#include <vector>

#include "constellation/rng.hpp"

namespace constellation::verify::stats {

// ── Distributions ───────────────────────────────────────────────────────────────────────────
// P(χ²_dof ≥ x) = Q(dof/2, x/2), the regularised upper incomplete gamma (Boost.Math gamma_q).
// dof > 0; x ≤ 0 gives 1.
double chi_square_sf(double x, double dof);
// 2 Φ(−|z|), the two-sided normal p-value (erfc, full relative accuracy in the tail).
double normal_two_sided_p(double z);

// ── Goodness of fit of counts ───────────────────────────────────────────────────────────────
struct ChiSquareResult {
  double statistic = 0.0;
  int dof = 0;           // cells used − 1 (0: nothing to test, p-value 1)
  double p_value = 1.0;  // chi_square_sf(statistic, dof)
  int cells = 0;         // cells after pooling
  int pooled = 0;        // input cells merged into the pooled cell (expected < min_expected)
};

// Pearson's chi-square of counts (total n) against cell probabilities p_i (summing to 1 up to
// rounding; they are renormalised), X² = Σ (O_i − E_i)² / V_i with E_i = n p_i and V_i = E_i +
// (n σ_i)², where σ_i (optional, empty = 0) is the standard deviation of p_i itself (an
// estimated probability: the verify study's leaf masses). With σ = 0 this is Pearson's
// statistic, asymptotically χ²_{k−1} (k cells). With σ > 0 each term is shrunk by the extra
// variance of E_i, which keeps the statistic approximately χ²_{k−1} when the σ_i are honest
// (an approximation that ignores the correlation the multinomial constraint adds to the
// estimator noise; it errs on the conservative side). Cells with E_i < min_expected are pooled
// into one cell (Cochran's rule); if the pooled cell's expectation is still below min_expected
// it is merged into the smallest remaining cell.
ChiSquareResult chi_square_gof(const std::vector<std::int64_t>& counts,
                               const std::vector<double>& probabilities,
                               const std::vector<double>& probability_sd = {},
                               double min_expected = 5.0);

// Chi-square test of homogeneity of two count vectors over the same cells (2 × k table,
// X² = Σ_ij (O_ij − E_ij)²/E_ij, dof k − 1): do two samplers visit the cells with the same
// probabilities? Cells whose expected count in either row is < min_expected are pooled.
ChiSquareResult chi_square_two_sample(const std::vector<std::int64_t>& a,
                                      const std::vector<std::int64_t>& b,
                                      double min_expected = 5.0);

// ── Binomial tests ──────────────────────────────────────────────────────────────────────────
// Two-sided exact binomial test of k successes in n trials with success probability p, the
// p-value of scipy.stats.binomtest (the sum of the probabilities of all outcomes no more likely
// than k, with SciPy's relative tolerance 1e-7). Boost.Math binomial_distribution.
double binomial_exact_p(std::int64_t k, std::int64_t n, double p);

struct ZTest {
  double z = 0.0;
  double p_value = 1.0;  // normal_two_sided_p(z)
};
// Normal approximation with the variance of p included: z = (k − n p) / sqrt(n p (1 − p) +
// (n σ)²), σ the standard deviation of p (0 for a known p). n p (1 − p) = 0 and σ = 0 give
// z = 0 when k = n p, else ±∞.
ZTest binomial_z_test(std::int64_t k, std::int64_t n, double p, double p_sd = 0.0);

// ── Kolmogorov–Smirnov ──────────────────────────────────────────────────────────────────────
enum class KsMethod { kExact, kAsymptotic };
std::string_view to_string(KsMethod m);

struct KsResult {
  double statistic = 0.0;  // D = sup |F_n − F| (one sample) or sup |F_m − G_n| (two samples)
  double p_value = 1.0;    // P(D ≥ statistic) under the null
  KsMethod method = KsMethod::kExact;
};

// P(D_n < d) for the two-sided one-sample statistic, exactly, by Marsaglia, Tsang & Wang,
// "Evaluating Kolmogorov's distribution", J. Stat. Softw. 8(18), 2003 (the Durbin matrix
// H^n, with their exponent bookkeeping; ~13 digits; SciPy's _kolmogn_DMTW is the same method).
// Cost O(m³ log n), m = 2⌊n d⌋ + 1.
double kolmogorov_cdf_exact(int n, double d);
// Q_KS(λ) = 2 Σ_{k≥1} (−1)^{k−1} exp(−2 k² λ²), the limiting upper tail of √n D_n
// (Kolmogorov 1933), with the theta-function form 1 − (√(2π)/λ) Σ exp(−(2k−1)² π² / (8 λ²))
// for λ < 1 where the alternating series converges slowly.
double kolmogorov_sf_asymptotic(double lambda);
// P(D_n ≥ d). Exact (1 − kolmogorov_cdf_exact) when m = 2⌊n d⌋ + 1 ≤ kKsExactMaxMatrix;
// otherwise (method kAsymptotic) the asymptotic law at Stephens' corrected argument λ = (√n +
// 0.12 + 0.11/√n) d (Stephens, "Use of the Kolmogorov–Smirnov, Cramér–von Mises and related
// statistics without extensive tables", JRSS B 32, 1970; as in Numerical Recipes §14.3;
// ~1e-3 relative for n ≥ 100). In the far tail (either result < kKsExactMinTail, where 1 − cdf
// has lost its digits) twice the exact one-sided Smirnov tail (Birnbaum & Tingey 1951), which
// is exact to a relative error below the p-value itself.
inline constexpr int kKsExactMaxMatrix = 301;
inline constexpr double kKsExactMinTail = 1e-9;
KsResult ks_one_sample_sf(int n, double d);

// One-sample test of x against a continuous CDF.
KsResult ks_one_sample(std::vector<double> x, const std::function<double(double)>& cdf);
// One-sample test against U(0, 1): "are these p-values uniform?" (values outside [0, 1] are
// clamped).
KsResult ks_uniform(std::vector<double> p);

// P(D_{m,n} ≥ d) exactly for the two-sample statistic: the probability that a uniformly random
// interleaving of the two samples leaves the band |i/m − j/n| < d, by dynamic programming over
// the m × n lattice (Hodges 1957, "The significance probability of the Smirnov two-sample
// test", Ark. Mat. 3; transition probabilities instead of path counts, so nothing overflows).
// Cost O(m n).
double ks_two_sample_sf_exact(int m, int n, double d);
// Two-sample test: exact when m n ≤ kKsTwoSampleExactMaxCells, else the asymptotic law at λ =
// (√e + 0.12 + 0.11/√e) D, e = m n / (m + n) (Stephens 1970). Ties are handled (the ECDFs
// step together).
inline constexpr std::int64_t kKsTwoSampleExactMaxCells = 10'000'000;
KsResult ks_two_sample(std::vector<double> a, std::vector<double> b);

// ── Energy distance (Székely & Rizzo, "Energy statistics: a class of statistics based on
// distances", J. Stat. Plan. Inference 143, 2013) ─────────────────────────────────────────────
// The V-statistic 2 E|X − Y| − E|X − X'| − E|Y − Y'| of the empirical laws of the columns of
// X (d × m) and Y (d × n), Euclidean norm. In 1-D it equals scipy.stats.energy_distance².
double energy_distance_squared(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y);

struct EnergyResult {
  double statistic = 0.0;  // (m n / (m + n)) · energy_distance_squared, the test statistic
  double p_value = 1.0;    // (1 + #{permuted ≥ observed}) / (1 + permutations)
  int permutations = 0;
};
// Two-sample energy test with a permutation p-value (Székely & Rizzo 2004, "Testing for equal
// distributions in high dimension"). Permutation b shuffles the pooled sample with
// RandomStream(seed, derive_stream(kVerify, stream, b)) (Fisher–Yates), so the p-value is the
// same for any OpenMP thread count. Memory: the (m + n)² pooled distance matrix.
EnergyResult energy_test(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y, int permutations,
                         std::uint64_t seed, std::uint64_t stream);

// ── Multiple testing ────────────────────────────────────────────────────────────────────────
// Holm's step-down adjusted p-values (Holm, "A simple sequentially rejective multiple test
// procedure", Scand. J. Stat. 6, 1979): reject H_i at family-wise level α iff adjusted_i ≤ α.
// Same order as the input.
std::vector<double> holm_adjust(const std::vector<double>& p);
// Benjamini–Hochberg adjusted p-values (q-values; JRSS B 57, 1995): reject at false-discovery
// rate α iff adjusted_i ≤ α. Same order as the input.
std::vector<double> benjamini_hochberg_adjust(const std::vector<double>& p);

// A uniform integer in [0, n) from the stream's 64-bit words (Lemire, "Fast random integer
// generation in an interval", ACM TOMACS 29(1), 2019: multiply-shift with rejection, no modulo
// bias). n ≥ 1.
std::uint64_t uniform_index(RandomStream& rng, std::uint64_t n);

}  // namespace constellation::verify::stats
