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
#include <limits>
#include <memory>
#include <string>

#include "command.hpp"
#include "constellation/error.hpp"
#include "constellation/gaussian.hpp"
#include "constellation/linear_constraints.hpp"
#include "constellation/mass_estimator.hpp"

namespace constellation::app {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct ProbCliOptions {
  std::string case_file;
  std::string estimator;  // empty: the default for the case
  std::uint64_t seed = 1;
  bool list = false;
  EstimatorOptions estimator_options;
};

struct ProbCase {
  Gaussian gaussian;
  LinearConstraints region;
};

ProbCase load_case(const std::string& path) {
  const json j = read_json_file(path);
  if (!j.is_object()) throw InvalidInput(fmt::format("{}: expected a JSON object", path));
  const Eigen::VectorXd mean = vector_from_json(require_field(j, "mean", path), path + ": mean");
  const Eigen::MatrixXd cov =
      matrix_from_json(require_field(j, "covariance", path), path + ": covariance");
  const auto d = mean.size();
  // Shapes and symmetry/definiteness are checked by Gaussian ("mean has size 2 but covariance
  // is 3x3", "covariance is not symmetric at (0, 1)", "not positive semidefinite").
  Gaussian g(mean, cov, /*allow_semidefinite=*/true, path);

  const bool has_A = j.contains("A"), has_b = j.contains("b");
  if (has_A != has_b)
    throw InvalidInput(
        fmt::format("{}: '{}' is given without '{}'", path, has_A ? "A" : "b", has_A ? "b" : "A"));
  Eigen::MatrixXd A(0, d);
  Eigen::VectorXd b(0);
  if (has_A) {
    A = matrix_from_json(j["A"], path + ": A");
    b = vector_from_json(j["b"], path + ": b");
    if (A.rows() > 0 && A.cols() != d)
      throw InvalidInput(
          fmt::format("{}: A has {} columns but mean has size {}", path, A.cols(), d));
    if (b.size() != A.rows())
      throw InvalidInput(
          fmt::format("{}: b has {} entries but A has {} rows", path, b.size(), A.rows()));
    if (A.rows() == 0) A.resize(0, d);
  }
  Eigen::VectorXd lower = Eigen::VectorXd::Constant(d, -kInf);
  Eigen::VectorXd upper = Eigen::VectorXd::Constant(d, kInf);
  if (j.contains("lower")) lower = vector_from_json_with_nulls(j["lower"], path + ": lower", -kInf);
  if (j.contains("upper")) upper = vector_from_json_with_nulls(j["upper"], path + ": upper", kInf);
  if (lower.size() != d)
    throw InvalidInput(
        fmt::format("{}: lower has {} entries but mean has size {}", path, lower.size(), d));
  if (upper.size() != d)
    throw InvalidInput(
        fmt::format("{}: upper has {} entries but mean has size {}", path, upper.size(), d));
  LinearConstraints c = LinearConstraints::from_rows_and_limits(A, b, lower, upper);
  c.validate(path);
  return {std::move(g), std::move(c)};
}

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
  if (o.case_file.empty()) throw InvalidInput("prob: a CASE.json argument is required (or --list)");
  if (const std::string why = o.estimator_options.validate(); !why.empty())
    throw InvalidInput("options: " + why);
  const ProbCase pc = load_case(o.case_file);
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
