// Draws from N(μ, Σ) truncated to a polytope {l ≤ A x ≤ u} (docs/design.md §4, last paragraph).
// Names: "tilting" (Botev's exact accept-reject with the minimax-tilting proposal),
// "exact-2d" (d ≤ 2, exact: inverse-CDF of the marginal then of the conditional), "envelope-2d"
// (the same law with the marginal drawn by accept–reject from a tangent envelope: a small
// set-up, for regions that serve few draws), "rejection"
// (draw from N, keep those inside; the baseline), "gibbs" (Gibbs with general linear
// constraints, Geweke 1991; MCMC, not iid: for comparison only).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "constellation/gaussian.hpp"
#include "constellation/linear_constraints.hpp"
#include "constellation/rng.hpp"
#include "constellation/warm_start.hpp"

namespace constellation {

enum class SampleStatus {
  kOk,
  kEmpty,            // the region has no mass: no draw
  kBudgetExhausted,  // accept-reject ran past max_proposals; `draws` has fewer columns
  kTimeLimit,        // the call's deadline passed; `draws` has fewer columns
};
std::string_view to_string(SampleStatus s);

struct TruncatedDraws {
  SampleStatus status = SampleStatus::kOk;
  Eigen::MatrixXd draws;       // d × n, one draw per column
  std::int64_t proposals = 0;  // proposals made (accept-reject) or sweeps (Gibbs)
  std::int64_t accepted = 0;
  // Accept–reject proposals whose acceptance ratio exceeded 1 (tilting: log-weight above ψ*);
  // 0 unless the sampler's bound is wrong, in which case the draws are not exact.
  std::int64_t bound_violations = 0;
};

// The clock of sample()'s deadline: std::chrono::steady_clock in microseconds since its epoch
// (the clock of Constellation::now_us()).
std::int64_t sampler_clock_us();
// The accept–reject loops (rejection, tilting) read the clock once per this many proposals.
inline constexpr std::int64_t kDeadlineCheckProposals = 128;
// Whether a sampler loop that has made `proposals` proposals stops for `deadline_us` (0: none):
// at every kDeadlineCheckProposals-th proposal, once the deadline has passed.
bool stop_for_deadline(std::int64_t proposals, std::int64_t deadline_us);

struct SamplerOptions {
  std::int64_t max_proposals = 100'000'000;  // accept-reject budget per call
  int gibbs_burn_in = 200;
  int gibbs_thin = 1;
  std::string validate() const;
};

// The interface of the samplers. Like MassEstimator (estimate / estimate_impl), the public
// entry point is non-virtual: it makes the checks every sampler needs once, so that no
// implementation can skip them, and then calls the implementation.
class TruncatedSampler {
 public:
  // Throws InvalidInput ("sampler options: ...") naming the invalid option.
  explicit TruncatedSampler(SamplerOptions options);
  virtual ~TruncatedSampler() = default;
  virtual std::string_view name() const = 0;
  virtual bool supports_dimension(int d) const = 0;
  // True if draws are iid from the truncated law (false for MCMC).
  virtual bool is_exact() const = 0;
  // n draws; `warm` may be the set-up stored by the matching mass estimator for this region.
  // `deadline_us` (sampler_clock_us(); 0: none) bounds the time of an accept–reject sampler
  // (rejection, tilting), whose work per draw is 1 / acceptance and so unbounded: past it the
  // call stops with kTimeLimit and the draws accepted so far (at least one block of
  // kDeadlineCheckProposals proposals is made). Stopping never biases a draw: accept–reject
  // draws are iid from the law whatever ends the loop, and the caller only gets fewer of them.
  // The other samplers do a bounded amount of work per draw and ignore it.
  // Throws InvalidInput (prefixed by the sampler's name) when n < 0, the region is malformed,
  // or its dimension differs from the Gaussian's; then calls sample_impl.
  TruncatedDraws sample(const Gaussian& g, const LinearConstraints& region, int n,
                        RandomStream& rng, const WarmStart* warm = nullptr,
                        std::int64_t deadline_us = 0) const;
  const SamplerOptions& options() const { return options_; }

 protected:
  // The draws, for inputs that passed sample()'s checks.
  virtual TruncatedDraws sample_impl(const Gaussian& g, const LinearConstraints& region, int n,
                                     RandomStream& rng, const WarmStart* warm,
                                     std::int64_t deadline_us) const = 0;

 private:
  SamplerOptions options_;
};

std::unique_ptr<TruncatedSampler> make_truncated_sampler(std::string_view name,
                                                         const SamplerOptions& options = {});
std::vector<std::string> truncated_sampler_names();

// "rejection": draw z ~ N(0, I), keep x = μ + L z when l ≤ A x ≤ u; stops with
// kBudgetExhausted after max_proposals proposals, kTimeLimit past the deadline. Exact; cost
// 1 / mass per draw.
class RejectionSampler : public TruncatedSampler {
 public:
  explicit RejectionSampler(SamplerOptions options = {}) : TruncatedSampler(options) {}
  std::string_view name() const override { return "rejection"; }
  bool supports_dimension(int d) const override { return d >= 1; }
  bool is_exact() const override { return true; }

 protected:
  TruncatedDraws sample_impl(const Gaussian& g, const LinearConstraints& region, int n,
                             RandomStream& rng, const WarmStart* warm,
                             std::int64_t deadline_us) const override;
};

}  // namespace constellation
