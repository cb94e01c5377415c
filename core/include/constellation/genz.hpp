// genz: separation of variables with randomised lattice QMC (Genz 1992; Genz & Bretz 2009,
// "Computation of Multivariate Normal and t Probabilities", §4.1–4.2; docs/design.md §4;
// datasets/cdf-cases/README.md "Estimators", item 4), for any d and m, m > d included.
//
// Genz's reduction (qscmvnv.m's chlsrt; mvtnorm MVSORT): in white coordinates l ≤ B z ≤ u,
// z ~ N(0, I_d), rows of unit norm. For column i = 0, 1, …, a pivot row is chosen among the
// remaining ones (GGE, Gibson, Glasbey & Elston 1994: the smallest interval probability given
// the expected values of the variables already fixed), swapped into place, and a Householder
// reflection from the right zeroes its entries after column i. With y = Hᵀ z (still N(0, I))
// the rows become lower trapezoidal: every row has a last non-zero column j, and the rows that
// share it merge into one interval for y_j given y_<j, [max lower, min upper]. The
// probability is then E[Π_j (Φ(b_j(y_<j)) − Φ(a_j(y_<j)))] with y_j drawn from the
// conditional by inverse CDF: an integral over [0, 1]^{D−1}, D ≤ d the number of groups (the
// last variable is analytic), not over m − 1 dimensions as in mvtnorm.
//
// QMC: a Korobov rank-1 lattice rule in D − 1 dimensions (lattice_rule.hpp; prime sizes from
// 31 to 4.2 M points, parameters optimised offline by scripts/lattice_table.py), with the
// baker's (tent) transform when no group merges rows, and with merged rows only for D = 3
// (genz.cpp, lattice_to_w, says why and what was measured), `randomizations` independent
// uniform shifts
// from the RandomStream, and the
// smallest tabulated size ≥ samples / randomizations points per shift. (Beyond the table's 32
// dimensions, Richtmyer's Kronecker sequence {i α}, α_k = frac(√p_k), takes the lattice's
// place.) The integrand is evaluated in plain double (Φ by erfc, the draws by AS 241:
// normal_quantile_fast) while its value stays above 1e-140; a point beyond that goes through a
// log-space path (log Φ differences, Boost's inverse), and each shift's mean joins both parts
// by log-sum-exp, so masses far below the smallest double stay finite in log_probability.
// Points are evaluated 8 at a time in lockstep, so that their serial erfc → Φ⁻¹ → bounds chains
// overlap, and the first variable's interval mass (the same at every point) once per rule.
// error = 3 × the standard error over shifts (ErrorKind::kThreeSigma), at least 1e-12 relative
// (the integrand's rounding: an integrand constant over the points has no spread).
// With an error target, the rule grows until the target or max_samples is reached, each next
// size predicted from the error's measured rate in n (×2 … ×64; ×2 … ×8 with the tent, whose
// rate varies along the sizes: genz.cpp next_rule_size); the
// estimate and its error come from the shifts of the final rule alone (at the largest tabulated
// rule, further shifts are pooled). MVTDST instead combines levels by their estimated inverse
// variances, which on skewed integrands picks the level whose variance came out small by chance:
// the verify study saw 1 % errors reported as 0.03 %.
//
// Limits: the relative accuracy falls in far tails (cdf-cases P8 at d = 10), as for mvtnorm;
// intervals narrower than ~1e-8 lose relative accuracy in Φ(b) − Φ(a). On rare-event
// integrands a few lattice points carry the mass, the shift means are heavy-tailed, and their
// sample variance under-states the error (the verify study measured 3× at a reported 40 %, on
// a d = 3 leaf of mass 2e-11; P8_d12, mass 5.1e-13, was reported 4.95e-15 ± 7.0e-15); the
// estimate itself stays unbiased and converges with more points.
//
// Reliability rule (MassEstimate::reliability): the bar is kOk only when all hold —
//  * some lattice point fell inside (else: probability 0, error ∞, kUnreliable);
//  * the reported relative error (3σ) is at most kMaxTrustedRelativeError = 10 %;
//  * every shift of the final rule has at least 20 effective points, ESS = (Σf)²/Σf² over its
//    points (the far-tail sign: at default settings the cdf-cases whose bar failed had 1–12,
//    those whose bar held ≥ 32).
// A single merged interval (D = 1) is exact and kOk. `constellation prob` without --estimator
// falls back to tilting when this rule says kUnreliable (mass_estimator.hpp,
// estimate_probability).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "constellation/linear_constraints.hpp"
#include "constellation/mass_estimator.hpp"

namespace constellation {

// The triangularised, grouped constraints of Genz's reduction.
struct GenzReduction {
  int dim = 0;  // D: number of variables with constraints (integration over D − 1 dimensions)
  // Rows sorted by group; row r constrains y_{group[r]}: lower[r] ≤ y_j + coeffs.row(r)·y ≤
  // upper[r] with coeffs(r, k) = 0 for k ≥ j (the coefficient of y_j normalised to 1).
  Eigen::MatrixXd coeffs;
  Eigen::VectorXd lower, upper;
  std::vector<int> group;        // per row
  std::vector<int> group_begin;  // rows of group j: [group_begin[j], group_begin[j + 1])
  Eigen::MatrixXd rotation;      // H (d × d, orthogonal): z = H y
};

// Genz's reduction of unit-row white constraints (as from normalized_white_region).
GenzReduction genz_reduce(const LinearConstraints& white);

class GenzEstimator final : public MassEstimator {
 public:
  explicit GenzEstimator(EstimatorOptions options) : MassEstimator(options) {}
  std::string_view name() const override { return "genz"; }
  bool supports_dimension(int d) const override { return d >= 1; }

 protected:
  MassEstimate estimate_impl(const Gaussian& g, const LinearConstraints& region, RandomStream& rng,
                             const WarmStart* warm,
                             std::shared_ptr<const WarmStart>* setup) const override;
};

std::unique_ptr<MassEstimator> make_genz_estimator(const EstimatorOptions& options);

}  // namespace constellation
