// class Network: a dense ReLU network (network.hpp) from NumPy weights in PyTorch's nn.Linear
// layout, or from the project's network files (network_io.hpp).
#include <fmt/format.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <filesystem>
#include <memory>
#include <vector>

#include "arrays.hpp"
#include "bindings.hpp"
#include "constellation/network.hpp"
#include "constellation/network_io.hpp"

namespace constellation::python {
namespace {

std::shared_ptr<Network> network_from_arrays(const py::sequence& weights,
                                             const py::sequence& biases) {
  if (py::isinstance<py::str>(weights) || py::isinstance<py::str>(biases))
    throw py::value_error("Network: weights and biases must be sequences of arrays");
  if (weights.size() != biases.size())
    throw py::value_error(fmt::format("Network: {} weight matrices but {} bias vectors",
                                      weights.size(), biases.size()));
  if (weights.size() == 0) throw py::value_error("Network: at least one layer is needed");
  std::vector<DenseLayer> layers;
  layers.reserve(weights.size());
  for (std::size_t k = 0; k < weights.size(); ++k) {
    const Array W =
        as_array(weights[k], fmt::format("weights[{}]", k), {{"out", kAny}, {"in", kAny}});
    const Array b = as_array(biases[k], fmt::format("biases[{}]", k), {{"out", W.shape(0)}});
    DenseLayer layer;
    layer.weights = matrix_view(W, 0, W.shape(0), W.shape(1));
    layer.biases = vector_view(b, 0, b.shape(0));
    layers.push_back(std::move(layer));
  }
  // Network's constructor checks that consecutive layers chain (InvalidInput → ValueError).
  return std::make_shared<Network>(std::move(layers), "Network");
}

// evaluate(x): x of shape (in,) → (out,), or (n, in) → (n, out).
py::array_t<double> evaluate(const Network& net, py::object x_obj) {
  const py::ssize_t in = net.input_size(), out = net.output_size();
  const Array x = as_array_any_rank(x_obj, "x", {{{"in", in}}, {{"n", kAny}, {"in", in}}});
  const bool single = x.ndim() == 1;
  const py::ssize_t n = single ? 1 : x.shape(0);
  py::array_t<double> y(single ? std::vector<py::ssize_t>{out} : std::vector<py::ssize_t>{n, out});
  {
    py::gil_scoped_release release;
    // A C-contiguous n × in array is the column-major in × n matrix forward_batch takes, and its
    // out × n result is the C-contiguous n × out array returned: no transposition.
    const Eigen::Map<const Eigen::MatrixXd> X(x.data(), in, n);
    Eigen::Map<Eigen::MatrixXd> Y(y.mutable_data(), out, n);
    Y = net.forward_batch(X);
  }
  return y;
}

py::list layer_arrays(const Network& net, bool weights) {
  py::list list;
  for (int k = 0; k < net.num_layers(); ++k) {
    const DenseLayer& l = net.layer(k);
    if (weights) {
      py::array_t<double> W({l.weights.rows(), l.weights.cols()});
      Eigen::Map<RowMajorMatrix>(W.mutable_data(), l.weights.rows(), l.weights.cols()) = l.weights;
      list.append(W);
    } else {
      py::array_t<double> b(l.biases.size());
      Eigen::Map<Eigen::VectorXd>(b.mutable_data(), l.biases.size()) = l.biases;
      list.append(b);
    }
  }
  return list;
}

}  // namespace

void bind_network(py::module_& m) {
  py::class_<Network, std::shared_ptr<Network>>(m, "Network", R"doc(
A dense ReLU network: z_{k+1} = W_k h_k + b_k, ReLU on every hidden layer, the last layer
linear. The input of a cost network is state ⊕ action (the state first).

Network(weights, biases): from lists of 2-D weight arrays [out, in] and 1-D bias arrays [out],
the layout of PyTorch's nn.Linear, so that a model's layers go straight in:

    linears = [l for l in model if isinstance(l, torch.nn.Linear)]
    net = constellation.Network([l.weight.detach().numpy() for l in linears],
                                [l.bias.detach().numpy() for l in linears])

Weights are copied into float64 (float32 tensors are converted). Shapes must chain and every
entry must be finite (ValueError otherwise).)doc")
      .def(py::init(&network_from_arrays), py::arg("weights"), py::arg("biases"),
           "Network(weights, biases): weights[k] of shape (out_k, in_k), biases[k] of shape "
           "(out_k,).")
      .def_static(
          "load",
          [](const std::filesystem::path& path) {
            return std::make_shared<Network>(load_network(path));
          },
          py::arg("path"),
          "Network.load(path) -> Network\n\nReads a network file: JSON "
          "({\"layers\": [{\"weights\", \"biases\"}, ...]}) or ACAS Xu .nnet, chosen by the "
          "extension. ValueError names the file and field or line that is wrong.")
      .def(
          "save",
          [](const Network& net, const std::filesystem::path& path) {
            save_network_json(net, path);
          },
          py::arg("path"),
          "save(path)\n\nWrites the network as the project's JSON network file (readable by "
          "Network.load and every CLI command that takes a network).")
      .def("evaluate", &evaluate, py::arg("x"),
           "evaluate(x) -> ndarray\n\nf(x) for x of shape (input_size,) -> (output_size,), or "
           "f of every row of x of shape (n, input_size) -> (n, output_size). Releases the "
           "GIL.")
      .def("__call__", &evaluate, py::arg("x"), "Same as evaluate(x).")
      .def(
          "condition_on_state",
          [](const Network& net, py::object state) {
            const Array s = as_array(state, "state", {{"s", kAny}});
            return std::make_shared<Network>(net.condition_on_state(vector_view(s, 0, s.shape(0))));
          },
          py::arg("state"),
          "condition_on_state(state) -> Network\n\nThe network of the action alone: the first "
          "len(state) inputs fixed to `state` (folded into the first layer's biases).")
      .def_property_readonly("input_size", &Network::input_size, "Number of inputs.")
      .def_property_readonly("output_size", &Network::output_size, "Number of outputs.")
      .def_property_readonly("num_layers", &Network::num_layers, "Number of dense layers.")
      .def_property_readonly("num_hidden_neurons", &Network::num_hidden_neurons,
                             "Number of ReLU neurons (every layer but the last).")
      .def_property_readonly(
          "sizes",
          [](const Network& net) {
            std::vector<int> s{net.input_size()};
            for (int k = 0; k < net.num_layers(); ++k) s.push_back(net.layer_size(k));
            return s;
          },
          "Layer widths, input first: [in, hidden_1, ..., out].")
      .def_property_readonly(
          "weights", [](const Network& net) { return layer_arrays(net, true); },
          "Copies of the weight matrices, each of shape (out_k, in_k).")
      .def_property_readonly(
          "biases", [](const Network& net) { return layer_arrays(net, false); },
          "Copies of the bias vectors, each of shape (out_k,).")
      .def("__repr__", [](const Network& net) {
        std::string s = fmt::format("Network(sizes=[{}", net.input_size());
        for (int k = 0; k < net.num_layers(); ++k) s += fmt::format(", {}", net.layer_size(k));
        return s + "])";
      });
}

}  // namespace constellation::python
