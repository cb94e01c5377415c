// The policy's Gaussian N(μ, Σ) over actions (docs/design.md §1), with Σ = L Lᵀ.
//
// A positive-definite Σ gets its Cholesky factor. A positive-semidefinite Σ (allowed where a
// method can use it, e.g. Monte Carlo) gets a d × r factor L of rank r < d from a pivoted
// LDLᵀ; is_degenerate() tells which. Anything else (asymmetric, indefinite, non-finite) is
// rejected by the constructor with a message saying which property fails.
#pragma once

#include <Eigen/Core>
#include <string>

namespace constellation {

class Gaussian {
 public:
  Gaussian() = default;
  // Throws InvalidInput ("covariance is not symmetric at (i, j)", "... not positive
  // semidefinite: eigenvalue λ", "mean has size ... but covariance is ...").
  // allow_semidefinite = false rejects rank-deficient Σ.
  Gaussian(Eigen::VectorXd mean, Eigen::MatrixXd covariance, bool allow_semidefinite = false,
           const std::string& where = "covariance");
  // Diagonal covariance from standard deviations (all > 0).
  static Gaussian from_std(Eigen::VectorXd mean, const Eigen::VectorXd& std,
                           const std::string& where = "std");

  int dim() const { return static_cast<int>(mean_.size()); }
  int rank() const { return static_cast<int>(L_.cols()); }
  bool is_degenerate() const { return rank() < dim(); }
  const Eigen::VectorXd& mean() const { return mean_; }
  const Eigen::MatrixXd& covariance() const { return cov_; }
  const Eigen::MatrixXd& cholesky() const { return L_; }  // d × rank, lower-triangular if PD
  Eigen::VectorXd std_devs() const { return cov_.diagonal().cwiseSqrt(); }

  // log N(x; μ, Σ); requires a non-degenerate Σ.
  double log_density(const Eigen::Ref<const Eigen::VectorXd>& x) const;
  // μ + L z for z ∈ R^rank.
  Eigen::VectorXd from_white(const Eigen::Ref<const Eigen::VectorXd>& z) const {
    return mean_ + L_ * z;
  }

 private:
  Eigen::VectorXd mean_;
  Eigen::MatrixXd cov_;
  Eigen::MatrixXd L_;
  double log_det_ = 0.0;
};

}  // namespace constellation
