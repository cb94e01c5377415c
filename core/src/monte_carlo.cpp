#include "constellation/monte_carlo.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "constellation/normal.hpp"

namespace constellation {
namespace {

// Draws `n` points z ~ N(0, I_r) in blocks and counts those with l ≤ B z ≤ u.
std::int64_t count_hits(const LinearConstraints& w, std::int64_t n, RandomStream& rng) {
  constexpr int kBlock = 256;
  const int r = w.dim();
  const int m = w.rows();
  Eigen::MatrixXd Z(r, kBlock);
  Eigen::MatrixXd V(m, kBlock);
  std::int64_t hits = 0;
  for (std::int64_t done = 0; done < n; done += kBlock) {
    const int b = static_cast<int>(std::min<std::int64_t>(kBlock, n - done));
    for (int j = 0; j < b; ++j)
      for (int i = 0; i < r; ++i) Z(i, j) = rng.normal();
    V.leftCols(b).noalias() = w.A * Z.leftCols(b);
    for (int j = 0; j < b; ++j) {
      bool in = true;
      for (int i = 0; i < m && in; ++i) in = V(i, j) >= w.lower[i] && V(i, j) <= w.upper[i];
      hits += in;
    }
  }
  return hits;
}

}  // namespace

MassEstimate MonteCarloEstimator::estimate_impl(const Gaussian& g, const LinearConstraints& region,
                                                RandomStream& rng, const WarmStart* /*warm*/,
                                                std::shared_ptr<const WarmStart>* /*setup*/) const {
  MassEstimate est;
  est.error_kind = ErrorKind::kStandardError;
  const WhiteRegion wr = normalized_white_region(g, region);
  if (wr.empty) {
    est.status = MassStatus::kEmpty;
    return est;
  }
  if (wr.constraints.rows() == 0) {  // no constraint left: the whole space
    est.probability = 1.0;
    est.log_probability = 0.0;
    return est;
  }
  const EstimatorOptions& opt = options();
  std::int64_t n = 0, hits = 0, batch = opt.samples;
  for (;;) {
    hits += count_hits(wr.constraints, batch, rng);
    n += batch;
    const double p = static_cast<double>(hits) / static_cast<double>(n);
    const double floor = 1.0 / static_cast<double>(n);
    const double pt = std::clamp(p, floor, 1.0 - floor);
    est.probability = p;
    est.error = std::sqrt(pt * (1.0 - pt) / static_cast<double>(n));
    if (!opt.has_error_target() || est.error <= std::max(opt.abs_error, opt.rel_error * p) ||
        n >= opt.max_samples)
      break;
    batch = std::min(n, opt.max_samples - n);  // double the total
  }
  est.samples = n;
  est.log_probability =
      hits > 0 ? std::log(est.probability) : -std::numeric_limits<double>::infinity();
  est.relative_error =
      hits > 0 ? est.error / est.probability : std::numeric_limits<double>::infinity();
  // The reliability rule (monte_carlo.hpp): the binomial standard error is a bar only with
  // enough hits for its normal approximation.
  if (hits == 0)
    est.mark_unreliable("no draw fell inside the region: a zero estimate whose error is unknown");
  else if (!(est.relative_error <= kMaxTrustedRelativeError))
    est.mark_unreliable(
        "relative error above 10 % (fewer than ~100 hits): the binomial standard error's normal "
        "approximation does not hold");
  return est;
}

std::unique_ptr<MassEstimator> make_monte_carlo_estimator(const EstimatorOptions& options) {
  return std::make_unique<MonteCarloEstimator>(options);
}

}  // namespace constellation
