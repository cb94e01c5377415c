// exact-1d: Gaussian masses of regions in one dimension (docs/design.md §4;
// datasets/cdf-cases/README.md "Estimators", item 1). In white coordinates every row is ±z ∈ [l,
// u]; the rows merge into one interval [max lower, min upper] whose mass log(Φ(b) − Φ(a)) comes
// from log_normal_interval (full relative accuracy in both tails, finite log-probability far below
// the smallest double).
//
// Also here: the one-factor reference for equicorrelated boxes (datasets/cdf-cases/README.md B2,
// B2', B3, B10, B11), an exact 1-D integral used by the tests and the benchmark sweep.
#pragma once

#include <Eigen/Core>
#include <memory>

#include "constellation/mass_estimator.hpp"

namespace constellation {

class Exact1dEstimator final : public MassEstimator {
 public:
  explicit Exact1dEstimator(EstimatorOptions options) : MassEstimator(options) {}
  std::string_view name() const override { return "exact-1d"; }
  bool supports_dimension(int d) const override { return d == 1; }
  std::string_view dimension_domain() const override { return "d = 1"; }

 protected:
  MassEstimate estimate_impl(const Gaussian& g, const LinearConstraints& region, RandomStream& rng,
                             const WarmStart* warm,
                             std::shared_ptr<const WarmStart>* setup) const override;
};

std::unique_ptr<MassEstimator> make_exact_1d_estimator(const EstimatorOptions& options);

// log P(lower_i ≤ X_i ≤ upper_i for all i) for X ~ N(0, Σ), Σ_ii = 1, Σ_ij = rho (i ≠ j),
// 0 ≤ rho < 1, limits may be ±∞. One-factor representation X_i = √ρ W + √(1 − ρ) E_i (Tong
// 1990, §8.2.5): P = ∫ φ(w) Π_i [Φ((u_i − √ρ w)/√(1−ρ)) − Φ((l_i − √ρ w)/√(1−ρ))] dw, whose
// log-integrand is concave (Prékopa); integrated by globally adaptive Gauss–Kronrod (21
// points, adaptive_quadrature.hpp) from either side of its maximum, in log space. Relative accuracy
// ≈ 1e-13. `error_estimate`, when non-null, receives the quadrature's relative error estimate.
double log_equicorrelated_box_probability(const Eigen::VectorXd& lower,
                                          const Eigen::VectorXd& upper, double rho,
                                          double* error_estimate = nullptr);

}  // namespace constellation
