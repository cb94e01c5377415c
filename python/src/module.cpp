// The `constellation` Python module: the censored sampler, the linear safety layer, Gaussian
// masses of polytopes and the Safety Gym environments, for a PyTorch training loop. NumPy arrays
// in and out; every batch call releases the GIL while C++ works. Bad input raises ValueError (the
// project's InvalidInput is translated), never a crash.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>

#include "bindings.hpp"
#include "constellation/build_info.hpp"
#include "constellation/error.hpp"

namespace py = pybind11;

PYBIND11_MODULE(constellation, m) {
  m.doc() =
      "constellation: censored sampling of Gaussian policies under ReLU cost networks, the "
      "linear safety layer, Gaussian masses of polytopes, and Safety Gym's tasks in C++ on "
      "MuJoCo.\n\n"
      "Arrays are NumPy float64 (other numeric dtypes are converted); a C-contiguous float64 "
      "array is read in place. Batch calls release the GIL. Bad input raises ValueError naming "
      "the argument and the entry. See python/README.md.";

  // InvalidInput (bad input found by the C++ library) is a ValueError on the Python side.
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const constellation::InvalidInput& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });

  const constellation::BuildInfo& info = constellation::build_info();
  m.attr("__version__") = std::string(info.version);
  m.def(
      "build_info",
      [] {
        const constellation::BuildInfo& b = constellation::build_info();
        py::dict d;
        d["version"] = std::string(b.version);
        d["git_sha"] = std::string(b.git_sha);
        d["compiler"] = std::string(b.compiler);
        d["build_type"] = std::string(b.build_type);
        d["openmp_threads"] = constellation::tool_json()["openmp_threads"].get<int>();
        return d;
      },
      "build_info() -> dict\n\nThe version, git revision, compiler, build type and OpenMP "
      "thread count of this build (the 'tool' block of the CLI's JSON outputs).");

  constellation::python::bind_network(m);
  constellation::python::bind_censor(m);
  constellation::python::bind_linear_layer(m);
  constellation::python::bind_prob(m);
  constellation::python::bind_vec_env(m);
}
