#include "constellation/gaussian.hpp"

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <numbers>

#include "constellation/error.hpp"

namespace constellation {

Gaussian::Gaussian(Eigen::VectorXd mean, Eigen::MatrixXd covariance, bool allow_semidefinite,
                   const std::string& where)
    : mean_(std::move(mean)), cov_(std::move(covariance)) {
  const Eigen::Index d = mean_.size();
  if (d == 0) throw InvalidInput(fmt::format("{}: mean is empty", where));
  if (cov_.rows() != d || cov_.cols() != d)
    throw InvalidInput(fmt::format("{}: mean has size {} but covariance is {}x{}", where, d,
                                   cov_.rows(), cov_.cols()));
  for (Eigen::Index i = 0; i < d; ++i) {
    if (!std::isfinite(mean_[i]))
      throw InvalidInput(fmt::format("{}: mean[{}] is not finite", where, i));
    for (Eigen::Index j = 0; j < d; ++j) {
      if (!std::isfinite(cov_(i, j)))
        throw InvalidInput(fmt::format("{}: covariance[{}][{}] is not finite", where, i, j));
      const double scale = std::max({1.0, std::abs(cov_(i, j)), std::abs(cov_(j, i))});
      if (std::abs(cov_(i, j) - cov_(j, i)) > 1e-12 * scale)
        throw InvalidInput(fmt::format("{}: covariance is not symmetric at ({}, {}): {} vs {}",
                                       where, i, j, cov_(i, j), cov_(j, i)));
    }
  }
  cov_ = 0.5 * (cov_ + cov_.transpose()).eval();
  Eigen::LLT<Eigen::MatrixXd> llt(cov_);
  if (llt.info() == Eigen::Success) {
    L_ = llt.matrixL();
    const double min_pivot = L_.diagonal().minCoeff();
    const double max_pivot = L_.diagonal().maxCoeff();
    if (min_pivot > 1e-10 * max_pivot) {
      log_det_ = 2.0 * L_.diagonal().array().log().sum();
      return;
    }
  }
  // Not numerically positive definite: classify by eigenvalues.
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(cov_);
  const Eigen::VectorXd lambda = eig.eigenvalues();
  const double tol = 1e-10 * std::max(1.0, lambda.cwiseAbs().maxCoeff());
  if (lambda.minCoeff() < -tol)
    throw InvalidInput(fmt::format("{}: covariance is not positive semidefinite (eigenvalue {})",
                                   where, lambda.minCoeff()));
  if (!allow_semidefinite)
    throw InvalidInput(fmt::format(
        "{}: covariance is singular (smallest eigenvalue {}); this method needs a positive "
        "definite covariance",
        where, lambda.minCoeff()));
  int r = 0;
  for (Eigen::Index i = 0; i < d; ++i) r += lambda[i] > tol;
  if (r == 0) throw InvalidInput(fmt::format("{}: covariance is zero", where));
  L_.resize(d, r);
  int c = 0;
  for (Eigen::Index i = 0; i < d; ++i)
    if (lambda[i] > tol) L_.col(c++) = eig.eigenvectors().col(i) * std::sqrt(lambda[i]);
  log_det_ = -std::numeric_limits<double>::infinity();
}

Gaussian Gaussian::from_std(Eigen::VectorXd mean, const Eigen::VectorXd& std,
                            const std::string& where) {
  if (std.size() != mean.size())
    throw InvalidInput(
        fmt::format("{}: has size {} but mean has size {}", where, std.size(), mean.size()));
  for (Eigen::Index i = 0; i < std.size(); ++i)
    if (!(std[i] > 0.0) || !std::isfinite(std[i]))
      throw InvalidInput(
          fmt::format("{}[{}] = {} is not a positive finite number", where, i, std[i]));
  for (Eigen::Index i = 0; i < std.size(); ++i)
    if (!std::isfinite(std[i] * std[i]) || std[i] * std[i] == 0.0)
      throw InvalidInput(
          fmt::format("{}[{}] = {}: its square (the variance) is not a positive finite double",
                      where, i, std[i]));
  return Gaussian(std::move(mean), std.array().square().matrix().asDiagonal(), false, where);
}

double Gaussian::log_density(const Eigen::Ref<const Eigen::VectorXd>& x) const {
  assert(!is_degenerate());
  const Eigen::VectorXd z = L_.triangularView<Eigen::Lower>().solve(x - mean_);
  return -0.5 * z.squaredNorm() - 0.5 * log_det_ -
         0.5 * static_cast<double>(dim()) * std::log(2.0 * std::numbers::pi);
}

}  // namespace constellation
