// Small helpers that several test files share (each used to carry its own copy).
#pragma once

#include <Eigen/Core>
#include <boost/math/special_functions/gamma.hpp>
#include <cstring>
#include <initializer_list>
#include <limits>

#include "constellation/linear_constraints.hpp"

namespace constellation::test {

// A vector from a brace list: vec({1, 2.5}).
inline Eigen::VectorXd vec(std::initializer_list<double> v) {
  Eigen::VectorXd x(static_cast<Eigen::Index>(v.size()));
  Eigen::Index i = 0;
  for (double e : v) x[i++] = e;
  return x;
}

// Bit-for-bit equality (distinguishes −0 from 0 and compares NaNs by payload): the
// reproducibility tests' notion of "the same number".
inline bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// The region A x ≤ b as LinearConstraints (lower limits −∞).
inline LinearConstraints upper_rows(const Eigen::MatrixXd& A, const Eigen::VectorXd& b) {
  LinearConstraints c;
  c.A = A;
  c.upper = b;
  c.lower = Eigen::VectorXd::Constant(b.size(), -std::numeric_limits<double>::infinity());
  return c;
}

// Upper-tail probability of a chi-square statistic with df degrees of freedom.
inline double chi_square_upper_tail(double statistic, int df) {
  return boost::math::gamma_q(0.5 * df, 0.5 * statistic);
}

}  // namespace constellation::test
