// Scalar arguments: keyword arguments that default to the C++ options' defaults (None keeps the
// C++ default, so the Python layer never restates one, e.g. the censored sampler's mode), seeds
// and counts. Each helper checks the Python type (Python and NumPy integers and floats; bool is
// not a number here) and raises ValueError naming the argument.
#pragma once

#include <pybind11/pybind11.h>

#include <cstdint>
#include <string>

namespace constellation::python {

namespace py = pybind11;

// Sets `out` from `obj` unless obj is None.
void set_string(py::handle obj, const std::string& what, std::string& out);
void set_double(py::handle obj, const std::string& what, double& out);
void set_int(py::handle obj, const std::string& what, int& out);
void set_int64(py::handle obj, const std::string& what, std::int64_t& out);

// An integer argument (Python int or NumPy integer, not bool); ValueError otherwise.
long long as_integer(py::handle obj, const std::string& what);
// A seed, 0 <= seed < 2^64.
std::uint64_t as_seed(py::handle obj, const std::string& what);
// A count >= 0.
std::int64_t as_nonnegative(py::handle obj, const std::string& what);
// A finite number (Python or NumPy float or integer).
double as_finite(py::handle obj, const std::string& what);

}  // namespace constellation::python
