// The pieces of the `constellation` Python module, one registration function per concept (each
// in its own source file). module.cpp calls them in this order: later ones use the classes the
// earlier ones registered (censor takes a Network).
#pragma once

#include <pybind11/pybind11.h>

namespace constellation::python {

void bind_network(pybind11::module_& m);       // network_binding.cpp: class Network
void bind_censor(pybind11::module_& m);        // censor_binding.cpp: censor(), CensorResult
void bind_linear_layer(pybind11::module_& m);  // linear_layer_binding.cpp: linear_layer()
void bind_prob(pybind11::module_& m);          // prob_binding.cpp: prob(), estimator_names()
void bind_vec_env(pybind11::module_& m);       // vec_env_binding.cpp: class VecEnv, task_names()

}  // namespace constellation::python
