// mc: plain Monte Carlo in white coordinates (docs/design.md §4; datasets/cdf-cases/README.md
// "Estimators", item 6), the baseline. n = options.samples draws z ~ N(0, I_r) from the
// RandomStream (r = rank of Σ, so a positive semidefinite Σ is accepted), p̂ = hits / n, error = one
// standard error sqrt(p̃(1 − p̃)/n) with p̃ = p̂ clamped to [1/n, 1 − 1/n] (so that 0 or n hits still
// report the resolution 1/n instead of a zero error). With an error target the sample is doubled
// until the standard error meets it. Relative error grows like 1/√(n p): sanity checks only.
// Reliability rule (MassEstimate::reliability): kUnreliable with no hit (the resolution 1/n is
// no bar) or a relative error above 10 % (fewer than ~100 hits, where the binomial standard
// error's normal approximation fails); kOk otherwise.
#pragma once

#include <memory>

#include "constellation/mass_estimator.hpp"

namespace constellation {

class MonteCarloEstimator final : public MassEstimator {
 public:
  explicit MonteCarloEstimator(EstimatorOptions options) : MassEstimator(options) {}
  std::string_view name() const override { return "mc"; }
  bool supports_dimension(int d) const override { return d >= 1; }
  bool supports_semidefinite() const override { return true; }

 protected:
  MassEstimate estimate_impl(const Gaussian& g, const LinearConstraints& region, RandomStream& rng,
                             const WarmStart* warm,
                             std::shared_ptr<const WarmStart>* setup) const override;
};

std::unique_ptr<MassEstimator> make_monte_carlo_estimator(const EstimatorOptions& options);

}  // namespace constellation
