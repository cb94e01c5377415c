// Two-sided linear constraints l ≤ A x ≤ u (limits may be ±∞), the form in which mass
// estimators and truncated samplers take a region. Box rows become unit rows with both limits;
// a polytope row a·x ≤ b becomes −∞ ≤ a·x ≤ b.
#pragma once

#include <Eigen/Core>
#include <string>

#include "constellation/gaussian.hpp"
#include "constellation/polytope.hpp"

namespace constellation {

struct LinearConstraints {
  Eigen::MatrixXd A;      // m × d
  Eigen::VectorXd lower;  // m, may hold −∞
  Eigen::VectorXd upper;  // m, may hold +∞

  int dim() const { return static_cast<int>(A.cols()); }
  int rows() const { return static_cast<int>(A.rows()); }

  static LinearConstraints from_polytope(const Polytope& P);
  // Box rows only (lower/upper may be infinite).
  static LinearConstraints from_box(const Eigen::VectorXd& lower, const Eigen::VectorXd& upper);
  // The rows A x ≤ b (as −∞ ≤ a·x ≤ b) followed by one unit row per coordinate with a finite
  // lower or upper limit (a coordinate with two infinite limits adds no row): the region of a
  // `prob` CASE.json and of the Python module's prob(). Sizes are the caller's to check.
  static LinearConstraints from_rows_and_limits(const Eigen::MatrixXd& A, const Eigen::VectorXd& b,
                                                const Eigen::VectorXd& lower,
                                                const Eigen::VectorXd& upper);
  // Throws InvalidInput if shapes disagree, A or a limit is NaN, A has an infinite entry, or
  // some lower_i > upper_i (which is reported as empty by estimators, not as an error:
  // validate() only rejects NaN and shape problems; see is_trivially_empty()).
  void validate(const std::string& where = "region") const;
  bool is_trivially_empty() const;  // some lower_i > upper_i
  bool contains(const Eigen::Ref<const Eigen::VectorXd>& x, double tol = 0.0) const;
  bool is_bounded_box() const;  // every coordinate has finite limits from unit rows

  // In white coordinates of g: x = μ + L z gives l − Aμ ≤ (A L) z ≤ u − Aμ.
  LinearConstraints whitened(const Gaussian& g) const;
};

// The common preprocessing of every mass estimator (docs/design.md §4, datasets/cdf-cases/README.md
// "Common preprocessing"): the region in white coordinates of g (z ∈ R^rank, z ~ N(0, I)), each row
// scaled to unit Euclidean norm, so that a limit is the signed distance of its hyperplane from
// the mean. Rows whose white part vanishes (A_i = 0, or A_i in the null space of a
// semidefinite Σ) are dropped after checking that their fixed value a_i·μ lies within limits.
struct WhiteRegion {
  LinearConstraints constraints;  // rows × rank, unit-norm rows
  // The region has no Gaussian mass: a dropped row excludes a_i·μ, or some row has
  // lower_i ≥ upper_i (empty, or a hyperplane of measure zero).
  bool empty = false;
};
WhiteRegion normalized_white_region(const Gaussian& g, const LinearConstraints& region);

}  // namespace constellation
