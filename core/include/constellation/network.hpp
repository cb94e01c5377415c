// Dense ReLU networks (docs/design.md §1): z_{k+1} = W_k h_k + b_k, ReLU on every hidden layer, the
// last layer linear. The input is state ⊕ action; conditioning on a state folds W_0[:, state] s
// into b_0, after which the network is a function of the action alone.
//
// Example:
//   Network net = load_network("datasets/networks/random_2x8x8x1_seed1.json");
//   Network cost = net.condition_on_state(state);      // now cost.input_size() == d
//   double c = cost.forward(action)[0];
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace constellation {

struct DenseLayer {
  Eigen::MatrixXd weights;  // out × in
  Eigen::VectorXd biases;   // out
};

// Optional per-input domain of a network (the .nnet format clips inputs to [min, max]).
struct InputDomain {
  Eigen::VectorXd lower;
  Eigen::VectorXd upper;
};

class Network {
 public:
  // Validates shapes (consecutive layers chain, biases match rows, at least one layer) and
  // finiteness of every weight and bias; throws InvalidInput naming the layer and entry.
  // `where` prefixes messages (e.g. the file name).
  explicit Network(std::vector<DenseLayer> layers, std::string where = "network");

  int input_size() const;
  int output_size() const;
  int num_layers() const { return static_cast<int>(layers_.size()); }  // dense layers
  // Number of ReLU neurons (all layers but the last).
  int num_hidden_neurons() const;
  // Width of dense layer k's output.
  int layer_size(int k) const { return static_cast<int>(layers_[k].biases.size()); }
  const DenseLayer& layer(int k) const { return layers_[k]; }
  const std::vector<DenseLayer>& layers() const { return layers_; }

  // f(x). Throws InvalidInput on a size mismatch.
  Eigen::VectorXd forward(const Eigen::Ref<const Eigen::VectorXd>& x) const;
  // f applied to every column of X (input_size × n); returns output_size × n.
  Eigen::MatrixXd forward_batch(const Eigen::Ref<const Eigen::MatrixXd>& X) const;
  // Pre-activations of every hidden layer, concatenated in network order (length
  // num_hidden_neurons()), for one input.
  Eigen::VectorXd hidden_preactivations(const Eigen::Ref<const Eigen::VectorXd>& x) const;
  // One character per hidden neuron in network order: '1' if its pre-activation is > 0 at x,
  // '0' otherwise (the `leaves` pattern of the CLI).
  std::string activation_pattern(const Eigen::Ref<const Eigen::VectorXd>& x) const;

  // The network restricted to inputs (state, a): W_0's first state.size() columns times state
  // are folded into b_0. Throws InvalidInput if state.size() >= input_size().
  Network condition_on_state(const Eigen::Ref<const Eigen::VectorXd>& state) const;

  // Input domain recorded by the loader (nnet clip bounds), if any. The network itself never
  // clips: callers that honour the format's semantics clip explicitly with clip_to_domain().
  const std::optional<InputDomain>& input_domain() const { return domain_; }
  void set_input_domain(InputDomain domain);
  Eigen::VectorXd clip_to_domain(const Eigen::Ref<const Eigen::VectorXd>& x) const;

 private:
  std::vector<DenseLayer> layers_;
  std::optional<InputDomain> domain_;
  int max_width_ = 0;  // widest layer output: size of forward()'s scratch buffers
};

// A seeded random network with layer widths `sizes` (input first, at least two entries), the
// law of `constellation random-network` and of datasets/networks/: He-scaled Gaussian weights
// W_k(i, j) = scale · sqrt(2 / n_k) · z and small biases b_k(i) = 0.1 · z, z ~ N(0, 1)
// independent, drawn from RandomStream(seed, derive_stream(kCaseGeneration, kRandomNetworkTag, k))
// for layer k, weights row by row, then biases. Throws InvalidInput for sizes < 1, fewer than
// two sizes, or a scale that is not finite and positive.
inline constexpr std::uint64_t kRandomNetworkTag = 0x6e6574776f726bULL;  // "network"
Network random_network(const std::vector<int>& sizes, std::uint64_t seed, double scale = 1.0);

}  // namespace constellation
