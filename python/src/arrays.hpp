// NumPy arrays at the module's boundary: every array argument goes through these helpers, which
// convert it to a C-contiguous float64 array (without a copy when it already is one: NumPy's
// default layout, and what `tensor.detach().numpy()` gives for a float64 tensor), check its
// shape and its finiteness, and raise a Python ValueError that names the argument, the expected
// shape and the offending entry. Outputs are allocated as NumPy arrays and filled in place.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <Eigen/Core>
#include <algorithm>
#include <initializer_list>
#include <string>
#include <string_view>
#include <vector>

namespace constellation::python {

namespace py = pybind11;

// A C-contiguous float64 array; `forcecast` converts other numeric dtypes (float32, int).
using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;
using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// One expected axis: its name in messages ("B", "d") and its size (kAny: any size, recorded).
struct Axis {
  std::string_view name;  // a literal: no allocation per call
  py::ssize_t size;
};
inline constexpr py::ssize_t kAny = -1;

// `obj` as a float64 C-contiguous array with exactly axes.size() dimensions whose sizes match
// (kAny matches any size). Throws ValueError: "means: expected a 2-D array of shape (B=16, d),
// got shape (16,)", "means: is not an array of numbers". With `finite`, also rejects NaN/inf
// naming the first offending entry ("means[3, 1] is nan").
Array as_array(py::handle obj, const std::string& what, const std::vector<Axis>& axes,
               bool finite = true);

// Like as_array but accepts several ranks: returns the first spec whose rank matches
// (messages list every accepted shape).
Array as_array_any_rank(py::handle obj, const std::string& what,
                        const std::vector<std::vector<Axis>>& specs, bool finite = true);

// Throws ValueError naming the first non-finite entry of `a` (`what[i, j] is nan`).
void require_finite(const Array& a, const std::string& what);

// "(16, 2)" for messages.
std::string shape_string(const py::array& a);

// Views on array data (no copy). The array must outlive the view.
inline Eigen::Map<const Eigen::VectorXd> vector_view(const Array& a, py::ssize_t offset,
                                                     py::ssize_t size) {
  return {a.data() + offset, static_cast<Eigen::Index>(size)};
}
inline Eigen::Map<const RowMajorMatrix> matrix_view(const Array& a, py::ssize_t offset,
                                                    py::ssize_t rows, py::ssize_t cols) {
  return {a.data() + offset, static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols)};
}

// A freshly allocated C-contiguous array of the given shape (at most 3 axes), its entries
// unset: NumPy's constructor called directly, without pybind11's shape and stride vectors (half
// the cost of py::array_t<T>(shape) for the small result arrays of a batch call).
template <typename T>
py::array_t<T> new_uninitialized(std::initializer_list<py::ssize_t> shape) {
  Py_intptr_t dims[3] = {0, 0, 0};
  std::copy(shape.begin(), shape.end(), dims);
  auto& api = py::detail::npy_api::get();
  PyObject* a = api.PyArray_NewFromDescr_(api.PyArray_Type_, py::dtype::of<T>().release().ptr(),
                                          static_cast<int>(shape.size()), dims, nullptr, nullptr, 0,
                                          nullptr);  // steals the dtype; strides: C order
  if (a == nullptr) throw py::error_already_set();
  return py::reinterpret_steal<py::array_t<T>>(a);
}

// A freshly allocated C-contiguous output array of the given shape, filled with `value`.
template <typename T>
py::array_t<T> new_array(const std::vector<py::ssize_t>& shape, T value) {
  py::array_t<T> a(shape);
  std::fill_n(a.mutable_data(), a.size(), value);  // size() once: it multiplies the shape out
  return a;
}

}  // namespace constellation::python
