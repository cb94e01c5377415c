#include "arrays.hpp"

#include <fmt/format.h>

#include <cmath>

namespace constellation::python {

std::string shape_string(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t k = 0; k < a.ndim(); ++k) s += (k ? ", " : "") + std::to_string(a.shape(k));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

namespace {

std::string spec_string(const std::vector<Axis>& axes) {
  std::string s = "(";
  for (std::size_t k = 0; k < axes.size(); ++k) {
    s += k ? ", " : "";
    s += axes[k].size == kAny ? std::string(axes[k].name)
                              : fmt::format("{}={}", axes[k].name, axes[k].size);
  }
  return s + (axes.size() == 1 ? ",)" : ")");
}

bool matches(const py::array& a, const std::vector<Axis>& axes) {
  if (a.ndim() != static_cast<py::ssize_t>(axes.size())) return false;
  for (std::size_t k = 0; k < axes.size(); ++k)
    if (axes[k].size != kAny && a.shape(static_cast<py::ssize_t>(k)) != axes[k].size) return false;
  return true;
}

Array convert(py::handle obj, const std::string& what) {
  if (obj.is_none()) throw py::value_error(fmt::format("{}: is None, expected an array", what));
  // Strings would be parsed by NumPy as arrays of characters; reject them explicitly.
  if (py::isinstance<py::str>(obj) || py::isinstance<py::bytes>(obj))
    throw py::value_error(fmt::format("{}: is a string, expected an array of numbers", what));
  Array a = Array::ensure(obj);
  if (!a) {
    PyErr_Clear();
    throw py::value_error(fmt::format("{}: is not an array of numbers (got {})", what,
                                      py::str(py::type::handle_of(obj)).cast<std::string>()));
  }
  return a;
}

}  // namespace

void require_finite(const Array& a, const std::string& what) {
  const double* p = a.data();
  const py::ssize_t n = a.size();  // once: size() multiplies the shape out at every call
  // Fast path, one pass: x − x is 0 for a finite x and NaN for NaN or ±inf. Four partial sums,
  // since the compiler may not reorder one floating-point sum (every NaN still propagates).
  double probe[4] = {0.0, 0.0, 0.0, 0.0};
  py::ssize_t i = 0;
  for (; i + 4 <= n; i += 4)
    for (int k = 0; k < 4; ++k) probe[k] += p[i + k] - p[i + k];
  for (; i < n; ++i) probe[0] += p[i] - p[i];
  if (probe[0] + probe[1] + probe[2] + probe[3] == 0.0) return;
  for (i = 0; i < n; ++i) {
    if (std::isfinite(p[i])) continue;
    std::string index;
    py::ssize_t rest = i;
    for (py::ssize_t k = a.ndim() - 1; k >= 0; --k) {
      index = std::to_string(rest % a.shape(k)) + (index.empty() ? "" : ", ") + index;
      rest /= a.shape(k);
    }
    const char* value = std::isnan(p[i]) ? "nan" : (p[i] > 0 ? "inf" : "-inf");
    if (a.ndim() == 0)  // a scalar: no index to name
      throw py::value_error(fmt::format("{} is {} (it must be finite)", what, value));
    throw py::value_error(
        fmt::format("{}[{}] is {} (every entry must be finite)", what, index, value));
  }
}

Array as_array(py::handle obj, const std::string& what, const std::vector<Axis>& axes,
               bool finite) {
  Array a = convert(obj, what);
  if (!matches(a, axes))
    throw py::value_error(fmt::format("{}: expected a {}-D array of shape {}, got shape {}", what,
                                      axes.size(), spec_string(axes), shape_string(a)));
  if (finite) require_finite(a, what);
  return a;
}

Array as_array_any_rank(py::handle obj, const std::string& what,
                        const std::vector<std::vector<Axis>>& specs, bool finite) {
  Array a = convert(obj, what);
  for (const auto& axes : specs) {
    if (!matches(a, axes)) continue;
    if (finite) require_finite(a, what);
    return a;
  }
  std::string accepted;
  for (std::size_t k = 0; k < specs.size(); ++k)
    accepted += (k ? (k + 1 == specs.size() ? " or " : ", ") : "") + spec_string(specs[k]);
  throw py::value_error(
      fmt::format("{}: expected shape {}, got shape {}", what, accepted, shape_string(a)));
}

}  // namespace constellation::python
