// The "gibbs" truncated sampler: Gibbs sampling of N(μ, Σ) restricted to {l ≤ A x ≤ u} with
// general linear constraints (Geweke 1991, "Efficient simulation from the multivariate normal
// and Student-t distributions subject to linear constraints"), in white coordinates
// x = μ + L z: each sweep redraws every z_j from N(0, 1) truncated to the interval that all
// rows allow given the other coordinates (Botev's trandn, normal.hpp).
//
// MCMC: draws are correlated and only asymptotically from the truncated law (is_exact() is
// false); for comparison with the exact samplers. It needs a start inside the region: the
// minimax-tilting saddle point (tilting.hpp), reused when `warm` is that set-up. Burn-in and
// thinning come from SamplerOptions; proposals counts sweeps, accepted the draws returned.
//
// Example:
//   GibbsSampler s({.gibbs_burn_in = 500, .gibbs_thin = 2});
//   TruncatedDraws x = s.sample(g, region, 1000, rng);
#pragma once

#include "constellation/tilting.hpp"
#include "constellation/truncated_sampler.hpp"

namespace constellation {

class GibbsSampler : public TruncatedSampler {
 public:
  // Throws InvalidInput naming the invalid option.
  explicit GibbsSampler(SamplerOptions options = {}, TiltingOptions tilting = {});
  std::string_view name() const override { return "gibbs"; }
  bool supports_dimension(int d) const override { return d >= 1; }
  bool is_exact() const override { return false; }

 protected:
  TruncatedDraws sample_impl(const Gaussian& g, const LinearConstraints& region, int n,
                             RandomStream& rng, const WarmStart* warm,
                             std::int64_t deadline_us) const override;

 private:
  TiltingOptions tilting_;
};

}  // namespace constellation
