// Test support shared by exact2d_sampler_test and truncated_sampler_test: independent
// quadrature of 2-D slice marginals in white coordinates, and one coordinate of a draw matrix.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <boost/math/quadrature/gauss_kronrod.hpp>
#include <cmath>
#include <utility>
#include <vector>

#include "constellation/linear_constraints.hpp"

namespace constellation::test {

// Row i of X as a vector (one coordinate of all draws).
inline std::vector<double> row(const Eigen::MatrixXd& X, int i) {
  std::vector<double> v(X.cols());
  for (Eigen::Index j = 0; j < X.cols(); ++j) v[j] = X(i, j);
  return v;
}

// ∫ f over [lo, hi] split at the breakpoints of the slice limits of the white rows W (where
// two rows' z2-limits cross, or a z1-only row's limit, so that f is smooth on every piece),
// by Gauss–Kronrod.
template <class F>
double integrate_slices(const LinearConstraints& W, double lo, double hi, F f) {
  std::vector<double> pts{lo, hi};
  std::vector<std::pair<double, double>> lines;  // z2 = c0 + c1 z1 for every finite limit
  for (int i = 0; i < W.rows(); ++i) {
    if (W.A(i, 1) == 0.0) {  // a row on z1 alone: f jumps at its limits
      for (double lim : {W.lower[i], W.upper[i]})
        if (std::isfinite(lim) && lim / W.A(i, 0) > lo && lim / W.A(i, 0) < hi)
          pts.push_back(lim / W.A(i, 0));
      continue;
    }
    for (double lim : {W.lower[i], W.upper[i]})
      if (std::isfinite(lim)) lines.emplace_back(lim / W.A(i, 1), -W.A(i, 0) / W.A(i, 1));
  }
  for (size_t i = 0; i < lines.size(); ++i)
    for (size_t j = i + 1; j < lines.size(); ++j)
      if (lines[i].second != lines[j].second) {
        const double z = (lines[j].first - lines[i].first) / (lines[i].second - lines[j].second);
        if (z > lo && z < hi) pts.push_back(z);
      }
  std::sort(pts.begin(), pts.end());
  double total = 0.0;
  for (size_t k = 0; k + 1 < pts.size(); ++k)
    if (pts[k + 1] > pts[k])
      total += boost::math::quadrature::gauss_kronrod<double, 31>::integrate(f, pts[k], pts[k + 1],
                                                                             10, 1e-14);
  return total;
}

}  // namespace constellation::test
