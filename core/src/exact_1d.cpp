#include "constellation/exact_1d.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "constellation/adaptive_quadrature.hpp"
#include "constellation/error.hpp"
#include "constellation/golden_section.hpp"
#include "constellation/normal.hpp"

namespace constellation {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kEps = std::numeric_limits<double>::epsilon();

}  // namespace

MassEstimate Exact1dEstimator::estimate_impl(const Gaussian& g, const LinearConstraints& region,
                                             RandomStream& /*rng*/, const WarmStart* /*warm*/,
                                             std::shared_ptr<const WarmStart>* /*setup*/) const {
  MassEstimate est;
  est.error_kind = ErrorKind::kRounding;
  const WhiteRegion wr = normalized_white_region(g, region);
  if (wr.empty) {
    est.status = MassStatus::kEmpty;
    return est;
  }
  // Unit rows in one dimension are ±z: merge into [lo, hi].
  double lo = -kInf, hi = kInf;
  const LinearConstraints& w = wr.constraints;
  for (int i = 0; i < w.rows(); ++i) {
    if (w.A(i, 0) > 0.0) {
      lo = std::max(lo, w.lower[i]);
      hi = std::min(hi, w.upper[i]);
    } else {
      lo = std::max(lo, -w.upper[i]);
      hi = std::min(hi, -w.lower[i]);
    }
  }
  est.log_probability = log_normal_interval(lo, hi);
  if (est.log_probability == -kInf) {
    est.status = MassStatus::kEmpty;
    return est;
  }
  est.probability = std::exp(est.log_probability);
  // log_normal_interval is accurate to a few ulps; the rounding of a limit x (whitening and
  // normalising) moves log Φ by ~ε·x·φ(x)/Φ(x) ≈ ε·x² in a tail.
  double x2 = 1.0;
  if (std::isfinite(lo)) x2 = std::max(x2, lo * lo);
  if (std::isfinite(hi)) x2 = std::max(x2, hi * hi);
  est.relative_error = 8.0 * kEps * x2;
  est.error = est.relative_error * est.probability;
  return est;
}

std::unique_ptr<MassEstimator> make_exact_1d_estimator(const EstimatorOptions& options) {
  return std::make_unique<Exact1dEstimator>(options);
}

double log_equicorrelated_box_probability(const Eigen::VectorXd& lower,
                                          const Eigen::VectorXd& upper, double rho,
                                          double* error_estimate) {
  if (lower.size() != upper.size() || lower.size() == 0)
    throw InvalidInput(fmt::format("equicorrelated box: lower has size {}, upper has size {}",
                                   lower.size(), upper.size()));
  if (!(rho >= 0.0 && rho < 1.0))
    throw InvalidInput(fmt::format("equicorrelated box: rho = {} is not in [0, 1)", rho));
  const double a = std::sqrt(rho), s = std::sqrt(1.0 - rho);
  const Eigen::Index d = lower.size();
  for (Eigen::Index i = 0; i < d; ++i)
    if (!(lower[i] < upper[i])) return -kInf;
  auto log_f = [&](double w) {
    double v = log_normal_pdf(w);
    for (Eigen::Index i = 0; i < d; ++i)
      v += log_normal_interval((lower[i] - a * w) / s, (upper[i] - a * w) / s);
    return v;
  };
  // The log-integrand is concave in w (Prékopa): golden section for its maximum.
  const GoldenSectionResult mode = golden_section_maximum(
      log_f, -60.0, 60.0,
      {.max_iterations = 300, .width_tolerance = 1e-12, .relative_width = false});
  const double w_star = mode.x;
  const double M = mode.value;
  if (!std::isfinite(M)) return -kInf;
  // log φ alone falls by more than 800 within 40 units of the maximum.
  const double breaks[3] = {w_star - 40.0, w_star, w_star + 40.0};
  const QuadratureResult q =
      integrate_adaptive([&](double w) { return std::exp(log_f(w) - M); }, std::span(breaks),
                         {.relative_tolerance = 1e-12, .max_intervals = 2000});
  const double integral = q.value;
  if (error_estimate) *error_estimate = std::max(q.error / integral, 1e-15);
  return M + std::log(integral);
}

}  // namespace constellation
