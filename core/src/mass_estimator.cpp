#include "constellation/mass_estimator.hpp"

#include <fmt/format.h>

#include <cassert>
#include <cmath>
#include <limits>

#include "constellation/error.hpp"
#include "constellation/exact_1d.hpp"
#include "constellation/exact_2d.hpp"
#include "constellation/genz.hpp"
#include "constellation/monte_carlo.hpp"
#include "constellation/tilting.hpp"

namespace constellation {

std::string_view to_string(ErrorKind k) {
  switch (k) {
    case ErrorKind::kRounding:
      return "rounding";
    case ErrorKind::kStandardError:
      return "standard-error";
    case ErrorKind::kThreeSigma:
      return "three-sigma";
    case ErrorKind::kUpperBound:
      return "upper-bound";
  }
  return "unknown";
}

std::string_view to_string(MassStatus s) {
  switch (s) {
    case MassStatus::kOk:
      return "ok";
    case MassStatus::kEmpty:
      return "empty";
  }
  return "unknown";
}

std::string_view to_string(Reliability r) {
  switch (r) {
    case Reliability::kOk:
      return "ok";
    case Reliability::kUnreliable:
      return "unreliable";
  }
  return "unknown";
}

std::string EstimatorOptions::validate() const {
  if (samples < 1) return fmt::format("samples must be at least 1, got {}", samples);
  if (randomizations < 2)
    return fmt::format("randomizations must be at least 2 (a standard error needs two), got {}",
                       randomizations);
  if (!(abs_error >= 0.0) || !std::isfinite(abs_error))
    return fmt::format("abs_error must be a finite number ≥ 0, got {}", abs_error);
  if (!(rel_error >= 0.0) || !std::isfinite(rel_error))
    return fmt::format("rel_error must be a finite number ≥ 0, got {}", rel_error);
  if (has_error_target() && max_samples < samples)
    return fmt::format("max_samples ({}) must be at least samples ({}) when an error target is set",
                       max_samples, samples);
  return {};
}

MassEstimator::MassEstimator(EstimatorOptions options) : options_(options) {
  const std::string why = options_.validate();
  if (!why.empty()) throw InvalidInput(fmt::format("estimator options: {}", why));
}

MassEstimate MassEstimator::estimate(const Gaussian& g, const LinearConstraints& region,
                                     RandomStream& rng, const WarmStart* warm,
                                     std::shared_ptr<const WarmStart>* setup) const {
  region.validate("region");
  if (region.dim() != g.dim())
    throw InvalidInput(fmt::format("region has {} columns but the Gaussian has dimension {}",
                                   region.dim(), g.dim()));
  if (!supports_dimension(g.dim()))
    throw InvalidInput(
        fmt::format("{} needs {}, the case has d = {}", name(), dimension_domain(), g.dim()));
  if (g.is_degenerate() && !supports_semidefinite())
    throw InvalidInput(fmt::format(
        "{} needs a positive definite covariance; this one is only semidefinite (rank {} < d = "
        "{}); use mc",
        name(), g.rank(), g.dim()));
  if (setup) setup->reset();
  if (region.is_trivially_empty()) {
    MassEstimate e;
    e.status = MassStatus::kEmpty;
    return e;
  }
  MassEstimate e = estimate_impl(g, region, rng, warm, setup);
  if (e.status == MassStatus::kEmpty) {
    e.probability = 0.0;
    e.log_probability = -std::numeric_limits<double>::infinity();
    e.error = 0.0;
    e.relative_error = 0.0;
    e.reliability = Reliability::kOk;
    e.reliability_reason = {};
    return e;
  }
  assert(e.probability >= 0.0 && e.probability <= 1.0 + 1e-12);
  if (e.relative_error == 0.0 && e.error > 0.0) {
    e.relative_error = std::isfinite(e.log_probability)
                           ? std::exp(std::log(e.error) - e.log_probability)
                           : std::numeric_limits<double>::infinity();
  }
  // A safety net under the estimators' own rules: a bar that is not a finite number is no bar.
  if (e.reliable() && !(e.error >= 0.0 && std::isfinite(e.error)))
    e.mark_unreliable("the error is not a finite number");
  return e;
}

namespace {

struct Registration {
  std::string_view name;
  std::unique_ptr<MassEstimator> (*create)(const EstimatorOptions&);
  std::string_view description;
};

// The one place where estimators are registered (name, factory, one-line description).
const std::vector<Registration>& registry() {
  static const std::vector<Registration> table = {
      {"exact-1d", make_exact_1d_estimator,
       "d = 1: rows merged into one interval, log-space Phi differences (exact)"},
      {"exact-2d", make_exact_2d_estimator,
       "d = 2: polygon edges, signed Owen's-T triangles; log-space quadrature in far tails "
       "(exact)"},
      {"mc", make_monte_carlo_estimator,
       "plain Monte Carlo in white coordinates, any d, semidefinite covariance allowed; error = "
       "standard error"},
      {"genz", make_genz_estimator,
       "Genz separation of variables, GGE order, rows merged by last non-zero column, "
       "randomised Korobov lattice over d-1 dimensions; error = 3 sigma over shifts"},
      {"tilting", make_tilting_estimator,
       "Botev (2017) minimax tilting, extended to m > d (tilting.hpp); importance sampling with "
       "relative error, upper bound exp(psi*); error = standard error"},
      {"tilting-bound", make_tilting_bound_estimator,
       "the minimax-tilting upper bound exp(psi*) without sampling (a certified bound, not an "
       "estimate: the weights of the walk's bound-trials law)"},
  };
  return table;
}

}  // namespace

std::unique_ptr<MassEstimator> make_mass_estimator(std::string_view name,
                                                   const EstimatorOptions& options) {
  for (const Registration& r : registry())
    if (r.name == name) return r.create(options);
  std::string known;
  for (const Registration& r : registry())
    known += (known.empty() ? "" : ", ") + std::string(r.name);
  throw InvalidInput(fmt::format("unknown estimator '{}' (known: {})", name, known));
}

std::vector<std::string> mass_estimator_names() {
  std::vector<std::string> names;
  for (const Registration& r : registry()) names.emplace_back(r.name);
  return names;
}

std::vector<MassEstimatorInfo> mass_estimator_descriptions() {
  std::vector<MassEstimatorInfo> out;
  for (const Registration& r : registry())
    out.push_back({std::string(r.name), std::string(r.description)});
  return out;
}

std::string default_mass_estimator(int d) {
  if (d == 1) return "exact-1d";
  if (d == 2) return "exact-2d";
  return "genz";
}

ProbEstimate estimate_probability(const Gaussian& g, const LinearConstraints& region,
                                  std::string_view name, const EstimatorOptions& options,
                                  RandomStream& rng) {
  ProbEstimate out;
  const bool by_default = name.empty();
  out.estimator = !by_default         ? std::string(name)
                  : g.is_degenerate() ? std::string("mc")
                                      : default_mass_estimator(g.dim());
  out.estimate = make_mass_estimator(out.estimator, options)->estimate(g, region, rng);
  if (!by_default || out.estimate.reliable() || out.estimator == "tilting") return out;
  // docs/design.md §4: no default estimate leaves with a bar known not to hold.
  out.fallback_from = out.estimator;
  out.replaced = out.estimate;
  out.estimator = "tilting";
  out.estimate = make_mass_estimator("tilting", options)->estimate(g, region, rng);
  return out;
}

std::string default_tree_estimator(int d, bool bounds) {
  if (d == 1) return "exact-1d";
  if (d == 2) return "exact-2d";
  return bounds ? "tilting-bound" : "tilting";
}

}  // namespace constellation
