// `constellation prob CASE.json [--estimator NAME] [--samples N] [--seed S]`: the Gaussian
// mass P(x ∈ region) for x ~ N(mean, covariance) (docs/design.md §4). CASE.json holds "mean",
// "covariance", and the region as "A", "b" (A x ≤ b) and/or a box "lower", "upper" (null =
// ±infinity); other fields (name, reference, source) are ignored. `--list` prints the
// registered estimators. The default estimator is exact-1d for d = 1, exact-2d for d = 2, genz
// otherwise, and mc for a semidefinite covariance. Every output says whether its error bar holds
// ("reliability": "ok" | "unreliable", with "reliability_reason"); when the default's does not,
// tilting's estimate is reported instead, with "fallback_from" and "fallback_from_estimate"
// (estimate_probability in mass_estimator.hpp).
#include <fmt/format.h>

#include <chrono>
#include <ctime>
#include <iostream>
#include <limits>
#include <memory>
#include <string>

#include "command.hpp"
#include "constellation/error.hpp"
#include "constellation/gaussian.hpp"
#include "constellation/mass_case.hpp"
#include "constellation/mass_estimator.hpp"

namespace constellation::app {
namespace {

struct ProbCliOptions {
  std::string case_file;
  std::string estimator;  // empty: the default for the case
  std::uint64_t seed = 1;
  bool list = false;
  EstimatorOptions estimator_options;
};

int run(const ProbCliOptions& o) {
  if (o.list) {
    json report = output_envelope("prob", 1);
    json list = json::array();
    for (const MassEstimatorInfo& info : mass_estimator_descriptions())
      list.push_back({{"name", info.name}, {"description", info.description}});
    report["estimators"] = list;
    print_json(report);
    return kExitOk;
  }
  if (o.case_file.empty()) {
    std::cerr << "constellation: error: prob: a CASE.json argument is required (or --list)\n";
    return kExitUsage;
  }
  if (const std::string why = o.estimator_options.validate(); !why.empty())
    throw InvalidInput("options: " + why);
  const MassCase pc = load_mass_case(o.case_file);
  const int d = pc.gaussian.dim();
  if (!o.estimator.empty()) make_mass_estimator(o.estimator, o.estimator_options);  // name check
  RandomStream rng(o.seed, derive_stream(StreamPurpose::kMassEstimate));
  const auto t0 = std::chrono::steady_clock::now();
  const std::clock_t c0 = std::clock();
  const ProbEstimate pe =
      estimate_probability(pc.gaussian, pc.region, o.estimator, o.estimator_options, rng);
  const MassEstimate& e = pe.estimate;
  const std::string& name = pe.estimator;
  const double cpu_seconds = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  json report = output_envelope("prob", 1);
  report["case"] = o.case_file;
  report["seed"] = o.seed;
  report["estimator"] = name;
  report["dimension"] = d;
  report["rows"] = pc.region.rows();
  report["status"] = std::string(to_string(e.status));
  report["probability"] = json_number(e.probability);
  report["log_probability"] = json_number(e.log_probability);
  report["error"] = json_number(e.error);
  report["error_kind"] = std::string(to_string(e.error_kind));
  report["relative_error"] = json_number(e.relative_error);
  report["log_upper_bound"] = json_number(e.log_upper_bound);
  report["samples"] = e.samples;
  report["iterations"] = e.iterations;
  if (!e.path.empty()) report["path"] = std::string(e.path);
  report["reliability"] = std::string(to_string(e.reliability));
  report["reliability_reason"] = std::string(e.reliability_reason);
  if (!pe.fallback_from.empty()) {
    const MassEstimate& r = pe.replaced;
    report["fallback_from"] = pe.fallback_from;
    report["fallback_from_estimate"] = {{"probability", json_number(r.probability)},
                                        {"log_probability", json_number(r.log_probability)},
                                        {"error", json_number(r.error)},
                                        {"error_kind", std::string(to_string(r.error_kind))},
                                        {"relative_error", json_number(r.relative_error)},
                                        {"samples", r.samples},
                                        {"reliability", std::string(to_string(r.reliability))},
                                        {"reliability_reason", std::string(r.reliability_reason)}};
  }
  report["time_seconds"] = seconds;     // wall clock of the estimate alone
  report["cpu_seconds"] = cpu_seconds;  // process CPU time of the estimate (robust to load)
  const EstimatorOptions& eo = o.estimator_options;
  report["options"] = {{"samples", eo.samples},
                       {"randomizations", eo.randomizations},
                       {"abs_error", eo.abs_error},
                       {"rel_error", eo.rel_error},
                       {"max_samples", eo.max_samples}};
  print_json(report);
  return kExitOk;
}

const RegisterCommand kRegister{Command{
    "prob", "Gaussian mass of a polytope or box (CASE.json) by a chosen estimator",
    [](CLI::App& app) -> std::function<int()> {
      auto o = std::make_shared<ProbCliOptions>();
      app.add_option("case", o->case_file,
                     "CASE.json: mean, covariance, and A/b and/or lower/upper (null = infinity)");
      app.add_option("--estimator", o->estimator,
                     "estimator name (see --list); default exact-1d/exact-2d/genz by dimension");
      app.add_option("--samples", o->estimator_options.samples,
                     "points per estimate (MC draws, QMC points over all shifts)")
          ->capture_default_str();
      app.add_option("--randomizations", o->estimator_options.randomizations,
                     "QMC random shifts (genz)")
          ->capture_default_str();
      app.add_option("--abs-error", o->estimator_options.abs_error,
                     "requested absolute error: double the points until met (genz, mc)")
          ->capture_default_str();
      app.add_option("--rel-error", o->estimator_options.rel_error,
                     "requested relative error (genz, mc)")
          ->capture_default_str();
      app.add_option("--max-samples", o->estimator_options.max_samples,
                     "cap on points with a requested error")
          ->capture_default_str();
      app.add_option("--seed", o->seed, "random seed")->capture_default_str();
      app.add_flag("--list", o->list, "list the estimators (JSON) and exit");
      return [o] { return run(*o); };
    }}};

}  // namespace
}  // namespace constellation::app
