#include "options.hpp"

#include <fmt/format.h>

#include <cmath>
#include <limits>

namespace constellation::python {
namespace {

std::string type_name(py::handle obj) {
  return py::str(py::type::handle_of(obj).attr("__name__")).cast<std::string>();
}

// obj.__index__() (Python and NumPy integers), rejecting bool.
py::int_ index_of(py::handle obj, const std::string& what) {
  if (py::isinstance<py::bool_>(obj) || !PyIndex_Check(obj.ptr()))
    throw py::value_error(fmt::format("{}: expected an integer, got {}", what, type_name(obj)));
  PyObject* i = PyNumber_Index(obj.ptr());
  if (!i) throw py::error_already_set();
  return py::reinterpret_steal<py::int_>(i);
}

}  // namespace

long long as_integer(py::handle obj, const std::string& what) {
  const py::int_ i = index_of(obj, what);
  const long long v = PyLong_AsLongLong(i.ptr());
  if (PyErr_Occurred()) {
    PyErr_Clear();
    throw py::value_error(fmt::format("{}: integer out of range: {}", what,
                                      py::str(py::handle(i)).cast<std::string>()));
  }
  return v;
}

std::uint64_t as_seed(py::handle obj, const std::string& what) {
  const py::int_ i = index_of(obj, what);
  const unsigned long long v = PyLong_AsUnsignedLongLong(i.ptr());
  if (PyErr_Occurred()) {
    PyErr_Clear();
    throw py::value_error(fmt::format("{}: must be an integer in [0, 2^64), got {}", what,
                                      py::str(py::handle(i)).cast<std::string>()));
  }
  return static_cast<std::uint64_t>(v);
}

std::int64_t as_nonnegative(py::handle obj, const std::string& what) {
  const long long v = as_integer(obj, what);
  if (v < 0) throw py::value_error(fmt::format("{}: must be >= 0, got {}", what, v));
  return static_cast<std::int64_t>(v);
}

double as_finite(py::handle obj, const std::string& what) {
  double v = 0.0;
  set_double(obj, what, v);
  if (obj.is_none()) throw py::value_error(fmt::format("{}: expected a number, got None", what));
  if (!std::isfinite(v)) throw py::value_error(fmt::format("{}: must be finite, got {}", what, v));
  return v;
}

void set_string(py::handle obj, const std::string& what, std::string& out) {
  if (obj.is_none()) return;
  if (!py::isinstance<py::str>(obj))
    throw py::value_error(fmt::format("{}: expected a string, got {}", what, type_name(obj)));
  out = obj.cast<std::string>();
}

void set_double(py::handle obj, const std::string& what, double& out) {
  if (obj.is_none()) return;
  if (py::isinstance<py::bool_>(obj) || py::isinstance<py::str>(obj) ||
      !(PyFloat_Check(obj.ptr()) || PyIndex_Check(obj.ptr()) || py::hasattr(obj, "__float__")))
    throw py::value_error(fmt::format("{}: expected a number, got {}", what, type_name(obj)));
  const double v = PyFloat_AsDouble(obj.ptr());
  if (PyErr_Occurred()) throw py::error_already_set();
  out = v;
}

void set_int(py::handle obj, const std::string& what, int& out) {
  if (obj.is_none()) return;
  const long long v = as_integer(obj, what);
  if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max())
    throw py::value_error(fmt::format("{}: integer out of range: {}", what, v));
  out = static_cast<int>(v);
}

void set_int64(py::handle obj, const std::string& what, std::int64_t& out) {
  if (obj.is_none()) return;
  out = as_integer(obj, what);
}

}  // namespace constellation::python
