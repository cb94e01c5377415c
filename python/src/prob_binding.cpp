// prob(): the Gaussian mass P(lower <= x <= upper, A x <= b) for x ~ N(mean, covariance) by a
// named estimator (mass_estimator.hpp) — the computation of `constellation prob`.
#include <fmt/format.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <limits>
#include <string>

#include "arrays.hpp"
#include "bindings.hpp"
#include "constellation/gaussian.hpp"
#include "constellation/linear_constraints.hpp"
#include "constellation/mass_estimator.hpp"
#include "constellation/rng.hpp"
#include "options.hpp"

namespace constellation::python {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Rows A x <= b first, then one unit row per axis with a finite lower or upper limit: the
// region `constellation prob` builds from a CASE.json.
LinearConstraints region(py::ssize_t d, py::handle A_obj, py::handle b_obj, py::handle lower_obj,
                         py::handle upper_obj) {
  if (A_obj.is_none() != b_obj.is_none())
    throw py::value_error(fmt::format("prob: '{}' is given without '{}'",
                                      A_obj.is_none() ? "b" : "A", A_obj.is_none() ? "A" : "b"));
  Eigen::MatrixXd A(0, d);
  Eigen::VectorXd b(0);
  if (!A_obj.is_none()) {
    const Array An = as_array(A_obj, "A", {{"m", kAny}, {"d", d}});
    const Array bn = as_array(b_obj, "b", {{"m", An.shape(0)}}, /*finite=*/false);
    A = matrix_view(An, 0, An.shape(0), d);
    b = vector_view(bn, 0, bn.shape(0));
    // b may hold +inf (a row without limit), never NaN: name b, not the row's upper limit.
    for (Eigen::Index i = 0; i < b.size(); ++i)
      if (std::isnan(b[i])) throw py::value_error(fmt::format("prob: b[{}] is nan", i));
  }
  // Box limits may be ±inf (no limit) but not NaN.
  auto limits = [&](py::handle obj, const char* what, double none) {
    Eigen::VectorXd v = Eigen::VectorXd::Constant(d, none);
    if (obj.is_none()) return v;
    const Array a = as_array(obj, what, {{"d", d}}, /*finite=*/false);
    v = vector_view(a, 0, d);
    for (py::ssize_t i = 0; i < d; ++i)
      if (std::isnan(v[i])) throw py::value_error(fmt::format("{}[{}] is nan", what, i));
    return v;
  };
  const Eigen::VectorXd lower = limits(lower_obj, "lower", -kInf);
  const Eigen::VectorXd upper = limits(upper_obj, "upper", kInf);
  LinearConstraints c = LinearConstraints::from_rows_and_limits(A, b, lower, upper);
  c.validate("prob");
  return c;
}

py::dict prob(py::object mean_obj, py::object cov_obj, py::object A, py::object b, py::object lower,
              py::object upper, py::object estimator_obj, py::object seed_obj, py::object samples,
              py::object randomizations, py::object abs_error, py::object rel_error,
              py::object max_samples) {
  const Array mean = as_array(mean_obj, "mean", {{"d", kAny}});
  const py::ssize_t d = mean.shape(0);
  const Array cov = as_array(cov_obj, "covariance", {{"d", d}, {"d", d}});
  // Semidefinite Σ allowed (the estimators that cannot use it say so), as in the CLI.
  const Gaussian g(vector_view(mean, 0, d), matrix_view(cov, 0, d, d), /*allow_semidefinite=*/true,
                   "covariance");
  const LinearConstraints c = region(d, A, b, lower, upper);
  EstimatorOptions eo;
  set_int64(samples, "samples", eo.samples);
  set_int(randomizations, "randomizations", eo.randomizations);
  set_double(abs_error, "abs_error", eo.abs_error);
  set_double(rel_error, "rel_error", eo.rel_error);
  set_int64(max_samples, "max_samples", eo.max_samples);
  if (const std::string why = eo.validate(); !why.empty()) throw py::value_error("prob: " + why);
  std::string name;  // empty: the default, with its fallback (estimate_probability)
  set_string(estimator_obj, "estimator", name);
  if (!name.empty()) make_mass_estimator(name, eo);  // unknown name: ValueError listing the names
  const std::uint64_t seed = as_seed(seed_obj, "seed");
  ProbEstimate pe;
  {
    py::gil_scoped_release release;
    RandomStream rng(seed, derive_stream(StreamPurpose::kMassEstimate));
    pe = estimate_probability(g, c, name, eo, rng);
  }
  const MassEstimate& e = pe.estimate;
  py::dict r;
  r["estimator"] = pe.estimator;
  r["status"] = std::string(to_string(e.status));
  r["probability"] = e.probability;
  r["log_probability"] = e.log_probability;
  r["error"] = e.error;
  r["error_kind"] = std::string(to_string(e.error_kind));
  r["relative_error"] = e.relative_error;
  r["log_upper_bound"] = e.log_upper_bound;
  r["samples"] = e.samples;
  r["iterations"] = e.iterations;
  r["path"] = std::string(e.path);
  r["reliability"] = std::string(to_string(e.reliability));
  r["reliability_reason"] = std::string(e.reliability_reason);
  if (!pe.fallback_from.empty()) {
    const MassEstimate& f = pe.replaced;
    r["fallback_from"] = pe.fallback_from;
    py::dict fe;
    fe["probability"] = f.probability;
    fe["log_probability"] = f.log_probability;
    fe["error"] = f.error;
    fe["error_kind"] = std::string(to_string(f.error_kind));
    fe["relative_error"] = f.relative_error;
    fe["samples"] = f.samples;
    fe["reliability"] = std::string(to_string(f.reliability));
    fe["reliability_reason"] = std::string(f.reliability_reason);
    r["fallback_from_estimate"] = fe;
  }
  return r;
}

}  // namespace

void bind_prob(py::module_& m) {
  m.def("estimator_names", &mass_estimator_names,
        "estimator_names() -> list[str]\n\nThe registered mass estimators (prob(estimator=...), "
        "censor(estimator=...)).");
  m.def(
      "estimator_descriptions",
      [] {
        py::dict d;
        for (const MassEstimatorInfo& i : mass_estimator_descriptions())
          d[py::str(i.name)] = i.description;
        return d;
      },
      "estimator_descriptions() -> dict[str, str]\n\nEach estimator's one-line description.");
  m.def(
      "prob", &prob, py::arg("mean"), py::arg("covariance"), py::kw_only(),
      py::arg("A") = py::none(), py::arg("b") = py::none(), py::arg("lower") = py::none(),
      py::arg("upper") = py::none(), py::arg("estimator") = py::none(), py::arg("seed") = 1,
      py::arg("samples") = py::none(), py::arg("randomizations") = py::none(),
      py::arg("abs_error") = py::none(), py::arg("rel_error") = py::none(),
      py::arg("max_samples") = py::none(),
      R"doc(prob(mean, covariance, *, A=None, b=None, lower=None, upper=None, estimator=None, seed=1,
     samples=None, randomizations=None, abs_error=None, rel_error=None, max_samples=None) -> dict

The Gaussian mass P(x ∈ P) of one polytope P = {x : A x <= b, lower <= x <= upper} for
x ~ N(mean, covariance), by the named estimator — what `constellation prob CASE.json` computes
(same region, same random stream: equal results for equal seeds).

Arguments:
  mean (d,), covariance (d, d) (positive semidefinite; only 'mc' and 'tilting' accept a
  singular one); A (m, d) and b (m,) (b may hold +inf); lower, upper (d,) (±inf: no limit);
  estimator: one of estimator_names(), None = exact-1d (d = 1), exact-2d (d = 2), genz
  otherwise, mc for a singular covariance; seed; the EstimatorOptions samples,
  randomizations, abs_error, rel_error, max_samples (None = the C++ defaults).

Returns a dict: estimator, status ('ok' or 'empty'), probability, log_probability, error,
error_kind, relative_error, log_upper_bound, samples, iterations, path, reliability ('ok' or
'unreliable': whether the error bar holds) and reliability_reason; without an estimator, when the
default's bar does not hold, tilting's estimate with fallback_from and fallback_from_estimate.
Releases the GIL.)doc");
}

}  // namespace constellation::python
