// Gaussian masses of polytopes, P(l ≤ A x ≤ u) for x ~ N(μ, Σ), behind one interface
// (docs/design.md §4). Names (exactly; `constellation prob --list`):
//   exact-1d  d = 1, any m: rows merged into one interval, log-space Φ differences.
//   exact-2d  d = 2, any m: polygon by clipping, signed triangles with Owen's T; log-space
//             1-D quadrature of the exact conditional for far tails.
//   mc        plain Monte Carlo (the baseline); error = standard error.
//   genz      Genz separation of variables, GGE reordering, randomised lattice QMC; m > d by
//             Genz's reduction (rows grouped by last non-zero column after triangularisation),
//             d − 1 integration dimensions; error = 3 × standard error over shifts.
//   tilting   Botev (2017) minimax tilting, extended to m > d (see tilting.hpp).
//   tilting-bound  the same saddle point without sampling: the certified upper bound exp(ψ*)
//             (error kind kUpperBound); the weights of the walk's bound-trials law.
//
// Every estimate carries its log-probability (finite far below the smallest double), an error
// of a stated kind, whether that error can be trusted (`reliability`, with the reason when it
// cannot; each estimator states its rule in its header), and the work done. Estimators are
// stateless and thread-safe: randomness comes from the RandomStream passed in, so results are
// reproducible per stream.
//
// Example:
//   auto est = make_mass_estimator("genz", {.samples = 20000});
//   RandomStream rng(seed, derive_stream(StreamPurpose::kMassEstimate, node_id));
//   MassEstimate m = est->estimate(g, LinearConstraints::from_polytope(P), rng);
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "constellation/gaussian.hpp"
#include "constellation/linear_constraints.hpp"
#include "constellation/rng.hpp"
#include "constellation/warm_start.hpp"

namespace constellation {

enum class ErrorKind {
  kRounding,       // exact method: `error` bounds the floating-point/quadrature error (absolute)
  kStandardError,  // Monte Carlo: `error` is one standard error of `probability`
  kThreeSigma,     // QMC/IS: `error` is 3 standard errors over randomisations
  // A certified upper bound, not an estimate (tilting-bound): the mass lies in [0, value];
  // `error` = the value.
  kUpperBound,
};
std::string_view to_string(ErrorKind k);

enum class MassStatus {
  kOk,
  kEmpty,  // the region is empty (or measure zero): probability 0, log_probability −∞
};
std::string_view to_string(MassStatus s);

// Whether the error bar of an estimate holds (docs/design.md §4). The estimate itself may still
// be unbiased; kUnreliable says that `error` is known not to bound its actual error, so no
// caller may read it as a confidence interval. The rule is each estimator's, stated in its
// header: exact methods and certified bounds are always kOk; sampling methods are kUnreliable
// when nothing was hit, when the reported relative error exceeds kMaxTrustedRelativeError (the
// regime where the sample variance of a rare-event integrand under-states the error), or on a
// method-specific sign (genz: a heavy-tailed integrand; tilting: weights not certified).
enum class Reliability {
  kOk,
  kUnreliable,
};
std::string_view to_string(Reliability r);

// Above this reported relative error a sampled error bar is not trusted (genz's documented
// domain, measured by the verify study: 3× under-stated at a reported 40 %).
inline constexpr double kMaxTrustedRelativeError = 0.1;

struct MassEstimate {
  MassStatus status = MassStatus::kOk;
  double probability = 0.0;
  double log_probability = -std::numeric_limits<double>::infinity();
  double error = 0.0;  // absolute, of `probability`; meaning given by error_kind
  ErrorKind error_kind = ErrorKind::kRounding;
  // Relative error of the estimate (error / probability), computed in log space so that it is
  // meaningful when probability underflows.
  double relative_error = 0.0;
  // A deterministic upper bound of the probability where the method gives one (tilting:
  // exp(ψ*)), as a log; +∞ when unknown.
  double log_upper_bound = std::numeric_limits<double>::infinity();
  std::int64_t samples = 0;     // integrand evaluations / draws
  std::int64_t iterations = 0;  // solver iterations (tilting Newton, quadrature nodes)
  // Which computation path an estimator with several took (exact-2d: "owens-t", "log-quadrature"
  // or "interval"); empty when there is only one. Points to a string literal.
  std::string_view path{};
  // Whether `error` holds, and why not (a string literal; empty when kOk).
  Reliability reliability = Reliability::kOk;
  std::string_view reliability_reason{};
  bool reliable() const { return reliability == Reliability::kOk; }
  void mark_unreliable(std::string_view why) {
    reliability = Reliability::kUnreliable;
    reliability_reason = why;
  }
};

struct EstimatorOptions {
  std::int64_t samples = 20000;  // points per estimate (MC draws; QMC points over all shifts)
  int randomizations = 10;       // QMC random shifts (genz)
  // Requested accuracy (0 = none): estimators that support it (genz, mc) start with `samples`
  // points and grow them (mc doubles; genz predicts the size, genz.hpp) until
  // error ≤ max(abs_error, rel_error · probability) or
  // max_samples is reached. Without a request, exactly `samples` points are used.
  double abs_error = 0.0;
  double rel_error = 0.0;
  std::int64_t max_samples = 100'000'000;
  bool has_error_target() const { return abs_error > 0.0 || rel_error > 0.0; }
  // Names the invalid field and constraint; empty string when valid.
  std::string validate() const;
};

class MassEstimator {
 public:
  explicit MassEstimator(EstimatorOptions options);
  virtual ~MassEstimator() = default;
  virtual std::string_view name() const = 0;
  // Whether the method applies to dimension d (exact-1d: d = 1, exact-2d: d = 2).
  virtual bool supports_dimension(int d) const = 0;
  // The dimensions it applies to, for messages ("d = 2", "any d").
  virtual std::string_view dimension_domain() const { return "any d"; }
  // Whether a rank-deficient (positive semidefinite) Σ is accepted (mc and tilting).
  virtual bool supports_semidefinite() const { return false; }

  // Validates shapes (throws InvalidInput naming both sizes), the dimension ("exact-2d needs
  // d = 2, the case has d = 3") and the covariance (semidefinite only where supported),
  // short-cuts trivially empty regions, then calls estimate_impl, and fills relative_error
  // (from error and log_probability) when the implementation left it 0. `warm` may be a parent's
  // set-up; if `setup` is non-null the estimator stores its own set-up for reuse by children (or
  // leaves it null).
  MassEstimate estimate(const Gaussian& g, const LinearConstraints& region, RandomStream& rng,
                        const WarmStart* warm = nullptr,
                        std::shared_ptr<const WarmStart>* setup = nullptr) const;

  const EstimatorOptions& options() const { return options_; }

 protected:
  virtual MassEstimate estimate_impl(const Gaussian& g, const LinearConstraints& region,
                                     RandomStream& rng, const WarmStart* warm,
                                     std::shared_ptr<const WarmStart>* setup) const = 0;

 private:
  EstimatorOptions options_;
};

// Throws InvalidInput for an unknown name or invalid options.
std::unique_ptr<MassEstimator> make_mass_estimator(std::string_view name,
                                                   const EstimatorOptions& options = {});
std::vector<std::string> mass_estimator_names();

// One line per registered estimator, for `constellation prob --list`.
struct MassEstimatorInfo {
  std::string name;
  std::string description;
};
std::vector<MassEstimatorInfo> mass_estimator_descriptions();

// The default estimator for dimension d, stated once here:
//   default_mass_estimator   one mass (`prob`): exact-1d (d = 1), exact-2d (d = 2), genz.
//   default_tree_estimator   the constellation's nodes (walk, exact, mass, leaves): exact-1d,
//                            exact-2d, else tilting (its set-up warm-starts the children and
//                            the tilting sampler); under the walk's bound-trials law
//                            (`bounds` true) tilting-bound for d ≥ 3.
std::string default_mass_estimator(int d);
std::string default_tree_estimator(int d, bool bounds = false);

// One mass as `constellation prob` and Python's prob() report it. With a named estimator, its
// estimate. Without one (empty name), the default for the case (default_mass_estimator, mc for
// a semidefinite covariance); when that estimate's bar does not hold (kUnreliable), tilting's
// estimate replaces it (its weights are bounded by the certified exp(ψ*), so its bar holds in
// the far tails and m > d cases where genz's fails), `fallback_from` names the replaced
// estimator and `replaced` keeps its estimate. The tilting estimate is reported even if it is
// itself kUnreliable (it then says so). Randomness: one stream, the default estimator first.
struct ProbEstimate {
  MassEstimate estimate;
  std::string estimator;      // the estimator whose numbers `estimate` holds
  std::string fallback_from;  // empty unless a fallback happened
  MassEstimate replaced;      // the fallen-back-from estimate (meaningful with fallback_from)
};
ProbEstimate estimate_probability(const Gaussian& g, const LinearConstraints& region,
                                  std::string_view name, const EstimatorOptions& options,
                                  RandomStream& rng);

}  // namespace constellation
