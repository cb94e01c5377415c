// H-polytopes in action space (docs/design.md §1): P = {x ∈ box : A x ≤ b}, always inside a bounded
// root box. The box is kept apart from the rows because (a) every node of a constellation
// shares its root box, (b) mass estimators want box rows as two-sided limits, (c) interval and
// DeepPoly bounds concretise on a box.
//
// Geometry on polytopes (emptiness, ranges of affine functions, bounding boxes, Chebyshev
// centres) is answered by a LinearOracle (lp.hpp): GLPK's simplex in general, exact polygon
// clipping in d = 2 (polygon.hpp).
#pragma once

#include <Eigen/Core>
#include <string>

namespace constellation {

// Explicit numerical tolerances, in one place (tests name them rather than repeat literals).
struct Tolerances {
  // A point x satisfies row i when a_i x − b_i ≤ feasibility · max(1, |b_i|).
  double feasibility = 1e-9;
  // A polytope whose largest inscribed ball has radius ≤ empty_radius is treated as empty
  // (lower-dimensional pieces carry no Gaussian mass).
  double empty_radius = 1e-9;
};

// Axis-aligned box [lower, upper], bounded and non-empty.
struct Box {
  Eigen::VectorXd lower;
  Eigen::VectorXd upper;

  int dim() const { return static_cast<int>(lower.size()); }
  bool contains(const Eigen::Ref<const Eigen::VectorXd>& x, double tol = 0.0) const;
  Eigen::VectorXd center() const { return 0.5 * (lower + upper); }
  // Throws InvalidInput (prefixed by `where`) unless sizes match, every bound is finite and
  // lower_i < upper_i (naming the offending index).
  static Box validated(Eigen::VectorXd lower, Eigen::VectorXd upper,
                       const std::string& where = "box");
};

class Polytope {
 public:
  Polytope() = default;
  explicit Polytope(Box box);
  // Rows A x ≤ b in addition to the box. Throws InvalidInput on shape mismatch or non-finite
  // entries.
  Polytope(Box box, Eigen::MatrixXd A, Eigen::VectorXd b);

  int dim() const { return box_.dim(); }
  int num_rows() const { return static_cast<int>(b_.size()); }  // rows besides the box
  const Box& box() const { return box_; }
  const Eigen::MatrixXd& A() const { return A_; }
  const Eigen::VectorXd& b() const { return b_; }

  // This polytope with one more row a·x ≤ beta (a child of a split differs by one row).
  Polytope with_row(const Eigen::Ref<const Eigen::VectorXd>& a, double beta) const;
  // Replaces the box (e.g. by a tighter bounding box); rows unchanged.
  Polytope with_box(Box box) const;

  // All constraints as rows: the box as ±e_i rows first (rows 0..d−1: e_i·x ≤ upper_i, rows
  // d..2d−1: −e_i·x ≤ −lower_i), then A. (2d + m) × d.
  Eigen::MatrixXd full_A() const;
  Eigen::VectorXd full_b() const;

  bool contains(const Eigen::Ref<const Eigen::VectorXd>& x, const Tolerances& tol = {}) const;

 private:
  Box box_;
  Eigen::MatrixXd A_;
  Eigen::VectorXd b_;
};

}  // namespace constellation
