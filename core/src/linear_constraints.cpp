#include "constellation/linear_constraints.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

#include "constellation/error.hpp"

namespace constellation {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

LinearConstraints LinearConstraints::from_polytope(const Polytope& P) {
  // Box rows first (two-sided unit rows), then one row per inequality a·x ≤ b. Only the inline
  // accessors of Polytope are used, so this does not depend on polytope.cpp.
  const Box& box = P.box();
  const int d = box.dim();
  const int m = P.num_rows();
  LinearConstraints c;
  c.A = Eigen::MatrixXd::Zero(d + m, d);
  c.lower.resize(d + m);
  c.upper.resize(d + m);
  for (int i = 0; i < d; ++i) {
    c.A(i, i) = 1.0;
    c.lower[i] = box.lower[i];
    c.upper[i] = box.upper[i];
  }
  if (m > 0) {
    c.A.bottomRows(m) = P.A();
    c.lower.tail(m).setConstant(-kInf);
    c.upper.tail(m) = P.b();
  }
  return c;
}

LinearConstraints LinearConstraints::from_box(const Eigen::VectorXd& lower,
                                              const Eigen::VectorXd& upper) {
  if (lower.size() != upper.size())
    throw InvalidInput(
        fmt::format("box: lower has size {} but upper has size {}", lower.size(), upper.size()));
  const auto d = lower.size();
  LinearConstraints c;
  c.A = Eigen::MatrixXd::Identity(d, d);
  c.lower = lower;
  c.upper = upper;
  return c;
}

LinearConstraints LinearConstraints::from_rows_and_limits(const Eigen::MatrixXd& A,
                                                          const Eigen::VectorXd& b,
                                                          const Eigen::VectorXd& lower,
                                                          const Eigen::VectorXd& upper) {
  const Eigen::Index d = lower.size();
  int box_rows = 0;
  for (Eigen::Index i = 0; i < d; ++i) box_rows += lower[i] > -kInf || upper[i] < kInf;
  LinearConstraints c;
  c.A = Eigen::MatrixXd::Zero(A.rows() + box_rows, d);
  c.lower.resize(A.rows() + box_rows);
  c.upper.resize(A.rows() + box_rows);
  Eigen::Index r = 0;
  for (Eigen::Index i = 0; i < A.rows(); ++i, ++r) {
    c.A.row(r) = A.row(i);
    c.lower[r] = -kInf;
    c.upper[r] = b[i];
  }
  for (Eigen::Index i = 0; i < d; ++i) {
    if (!(lower[i] > -kInf || upper[i] < kInf)) continue;
    c.A(r, i) = 1.0;
    c.lower[r] = lower[i];
    c.upper[r] = upper[i];
    ++r;
  }
  return c;
}

void LinearConstraints::validate(const std::string& where) const {
  const auto m = A.rows();
  if (lower.size() != m || upper.size() != m)
    throw InvalidInput(fmt::format("{}: A has {} rows but lower has {} and upper has {} entries",
                                   where, m, lower.size(), upper.size()));
  for (Eigen::Index i = 0; i < m; ++i) {
    for (Eigen::Index j = 0; j < A.cols(); ++j)
      if (!std::isfinite(A(i, j)))
        throw InvalidInput(fmt::format("{}: A[{}][{}] = {} is not finite", where, i, j, A(i, j)));
    if (std::isnan(lower[i])) throw InvalidInput(fmt::format("{}: lower[{}] is NaN", where, i));
    if (std::isnan(upper[i])) throw InvalidInput(fmt::format("{}: upper[{}] is NaN", where, i));
  }
}

bool LinearConstraints::is_trivially_empty() const {
  for (Eigen::Index i = 0; i < lower.size(); ++i)
    if (lower[i] > upper[i]) return true;
  return false;
}

bool LinearConstraints::contains(const Eigen::Ref<const Eigen::VectorXd>& x, double tol) const {
  assert(x.size() == A.cols());
  for (Eigen::Index i = 0; i < A.rows(); ++i) {
    const double v = A.row(i).dot(x);
    if (v < lower[i] - tol || v > upper[i] + tol) return false;
  }
  return true;
}

bool LinearConstraints::is_bounded_box() const {
  // A row with a single non-zero coefficient c bounds its coordinate by [l/c, u/c] (swapped
  // when c < 0); the coordinate is bounded when both sides are finite from some such rows.
  const auto d = A.cols();
  Eigen::VectorXd lo = Eigen::VectorXd::Constant(d, -kInf);
  Eigen::VectorXd hi = Eigen::VectorXd::Constant(d, kInf);
  for (Eigen::Index i = 0; i < A.rows(); ++i) {
    Eigen::Index nonzero = -1;
    int count = 0;
    for (Eigen::Index j = 0; j < d; ++j)
      if (A(i, j) != 0.0) {
        nonzero = j;
        ++count;
      }
    if (count != 1) continue;
    const double c = A(i, nonzero);
    double a = lower[i] / c, b = upper[i] / c;
    if (c < 0) std::swap(a, b);
    lo[nonzero] = std::max(lo[nonzero], a);
    hi[nonzero] = std::min(hi[nonzero], b);
  }
  for (Eigen::Index j = 0; j < d; ++j)
    if (!std::isfinite(lo[j]) || !std::isfinite(hi[j])) return false;
  return true;
}

LinearConstraints LinearConstraints::whitened(const Gaussian& g) const {
  assert(g.dim() == dim());
  LinearConstraints w;
  w.A = A * g.cholesky();
  const Eigen::VectorXd shift = A * g.mean();
  w.lower = lower - shift;  // −∞ − finite stays −∞
  w.upper = upper - shift;
  return w;
}

WhiteRegion normalized_white_region(const Gaussian& g, const LinearConstraints& region) {
  assert(g.dim() == region.dim());
  const LinearConstraints w = region.whitened(g);
  const int m = w.rows();
  const int r = w.dim();
  WhiteRegion out;
  out.constraints.A.resize(m, r);
  out.constraints.lower.resize(m);
  out.constraints.upper.resize(m);
  // For a positive definite Σ, A_i L = 0 only if A_i = 0. For a semidefinite one, a row in the
  // null space of Σ gives A_i L of rounding size: relative 1e-12 of ‖A_i‖ ‖L‖ is far above
  // rounding and far below any genuine white coefficient of such a factor (the factor keeps
  // only eigen-directions with λ > 1e-10 λ_max, see gaussian.cpp).
  const double l_norm = g.cholesky().norm();
  int kept = 0;
  for (int i = 0; i < m; ++i) {
    const double norm = w.A.row(i).norm();
    const bool zero =
        g.is_degenerate() ? norm <= 1e-12 * region.A.row(i).norm() * l_norm : norm == 0.0;
    if (zero) {
      // The row's value is the constant a_i·μ: it either holds almost surely or never.
      if (!(w.lower[i] <= 0.0 && 0.0 <= w.upper[i])) out.empty = true;
      continue;
    }
    const double lo = w.lower[i] / norm, hi = w.upper[i] / norm;
    if (!(lo < hi)) out.empty = true;  // empty, or a hyperplane (measure zero)
    out.constraints.A.row(kept) = w.A.row(i) / norm;
    out.constraints.lower[kept] = lo;
    out.constraints.upper[kept] = hi;
    ++kept;
  }
  out.constraints.A.conservativeResize(kept, r);
  out.constraints.lower.conservativeResize(kept);
  out.constraints.upper.conservativeResize(kept);
  return out;
}

}  // namespace constellation
