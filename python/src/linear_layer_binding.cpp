// linear_layer(): Dalal et al. (2018)'s safety layer (linear_safety_layer.hpp) over a batch:
// each action projected onto its state's linear cost model {a : c_i + g_iᵀa <= C_i}.
#include <fmt/format.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>
#include <vector>

#include "arrays.hpp"
#include "bindings.hpp"
#include "constellation/censored_sampler.hpp"
#include "constellation/linear_safety_layer.hpp"
#include "options.hpp"

namespace constellation::python {
namespace {

py::dict linear_layer(py::object c_obj, py::object g_obj, py::object means_obj,
                      py::object limit_obj, py::object projection) {
  ProjectionMethod method = CensoredSamplerOptions{}.projection;
  if (!projection.is_none()) {
    std::string name;
    set_string(projection, "projection", name);
    method = projection_method_from_string(name, "projection");
  }
  const Array means = as_array(means_obj, "means", {{"B", kAny}, {"d", kAny}});
  const py::ssize_t B = means.shape(0), d = means.shape(1);
  // One constraint: c (B,), g (B, d); k constraints: c (B, k), g (B, k, d).
  const Array c = as_array_any_rank(c_obj, "c", {{{"B", B}}, {{"B", B}, {"k", kAny}}});
  const py::ssize_t k = c.ndim() == 1 ? 1 : c.shape(1);
  const Array g = c.ndim() == 1 ? as_array(g_obj, "g", {{"B", B}, {"d", d}})
                                : as_array(g_obj, "g", {{"B", B}, {"k", k}, {"d", d}});
  const Array lim = as_array_any_rank(limit_obj, "limit", {{}, {{"B", B}}, {{"B", B}, {"k", k}}});
  // Entry (q, i) of the limit for any of its three shapes.
  auto limit_at = [&](py::ssize_t q, py::ssize_t i) {
    if (lim.ndim() == 0) return lim.data()[0];
    if (lim.ndim() == 1) return lim.data()[q];
    return lim.data()[q * k + i];
  };

  py::array_t<double> actions({B, d}), multipliers({B, k}), predicted({B, k}), max_violation(B);
  py::array_t<bool> projected(B);
  py::array_t<std::int8_t> status(B);
  py::array_t<int> active(B);
  {
    py::gil_scoped_release release;
    LinearCostModel model;
    model.G.resize(k, d);
    model.c.resize(k);
    model.limit.resize(k);
    for (py::ssize_t q = 0; q < B; ++q) {
      model.G = matrix_view(g, q * k * d, k, d);
      model.c = vector_view(c, q * k, k);
      for (py::ssize_t i = 0; i < k; ++i) model.limit[i] = limit_at(q, i);
      const Projection p = project(model, vector_view(means, q * d, d), method);
      Eigen::Map<Eigen::VectorXd>(actions.mutable_data() + q * d, d) = p.action;
      Eigen::Map<Eigen::VectorXd>(multipliers.mutable_data() + q * k, k) = p.multipliers;
      Eigen::Map<Eigen::VectorXd>(predicted.mutable_data() + q * k, k) = model.predict(p.action);
      max_violation.mutable_data()[q] = p.max_violation;
      projected.mutable_data()[q] = p.projected();
      status.mutable_data()[q] = static_cast<std::int8_t>(p.status);
      active.mutable_data()[q] = p.active_constraint;
    }
  }
  py::dict r;
  r["actions"] = actions;
  r["multipliers"] = multipliers;
  r["predicted_cost"] = predicted;
  r["projected"] = projected;
  r["status"] = status;
  r["status_names"] =
      std::vector<std::string>{std::string(to_string(ProjectionStatus::kOk)),
                               std::string(to_string(ProjectionStatus::kInfeasible))};
  r["active_constraint"] = active;
  r["max_violation"] = max_violation;
  r["projection"] = std::string(to_string(method));
  return r;
}

}  // namespace

void bind_linear_layer(py::module_& m) {
  m.def(
      "projection_names",
      [] {
        return std::vector<std::string>{
            std::string(to_string(ProjectionMethod::kLargestMultiplier)),
            std::string(to_string(ProjectionMethod::kQp))};
      },
      "projection_names() -> list[str]\n\nThe linear safety layer's projection rules.");
  const std::string doc =
      fmt::format(R"doc(linear_layer(c, g, means, limit, *, projection=None) -> dict

Dalal et al. (2018)'s linear safety layer over a batch of B actions: action q is projected onto
the half-spaces c[q, i] + g[q, i]·a <= limit of its state's linear cost model,
    a* = argmin ||a - means[q]||²  s.t.  c_i + g_iᵀa <= C_i,
in closed form for one constraint (λ* = max(0, (gᵀa + c − C) / gᵀg), a* = a − λ* g).

Arguments:
  c       (B,) for one constraint per state, or (B, k) for k.
  g       (B, d) with c of shape (B,), or (B, k, d).
  means   (B, d) the actions to project (the policy's means in Dalal et al.'s deterministic
          setting, or its draws).
  limit   a number, (B,) or (B, k).
  projection  'largest-multiplier' (Dalal's Proposition 1: the constraint with the largest
          multiplier; exact for k = 1) or 'qp' (exact projection); None = the C++ default
          (now '{}').

Returns a dict: actions (B, d); multipliers (B, k); predicted_cost (B, k) = c + g a*;
projected (B,) bool; status (B,) int8 into status_names ('ok', 'infeasible');
active_constraint (B,) int (-1: none binds); max_violation (B,) (> 0 only when the
largest-multiplier rule's one-active-constraint assumption fails); projection. Releases the GIL.)doc",
                  to_string(CensoredSamplerOptions{}.projection));
  m.def("linear_layer", &linear_layer, py::arg("c"), py::arg("g"), py::arg("means"),
        py::arg("limit"), py::kw_only(), py::arg("projection") = py::none(), doc.c_str());
}

}  // namespace constellation::python
