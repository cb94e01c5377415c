#include "constellation/network.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <utility>

#include "constellation/error.hpp"
#include "constellation/rng.hpp"

namespace constellation {

namespace {

// Per-thread scratch for forward(): two ping-pong buffers of the widest layer, so that the hot
// single-input path (called once per sample by the samplers) allocates only its result.
double* scratch(std::size_t n) {
  thread_local std::vector<double> buffer;
  if (buffer.size() < n) buffer.resize(n);
  return buffer.data();
}

void check_finite_matrix(const Eigen::MatrixXd& M, const std::string& where, std::size_t k,
                         const char* name) {
  for (Eigen::Index j = 0; j < M.cols(); ++j)
    for (Eigen::Index i = 0; i < M.rows(); ++i)
      if (!std::isfinite(M(i, j)))
        throw InvalidInput(fmt::format("{}: layer {}: {}({}, {}) is not finite ({})", where, k,
                                       name, i, j, M(i, j)));
}

}  // namespace

Network::Network(std::vector<DenseLayer> layers, std::string where) : layers_(std::move(layers)) {
  if (layers_.empty()) throw InvalidInput(fmt::format("{}: network has no layers", where));
  for (std::size_t k = 0; k < layers_.size(); ++k) {
    const DenseLayer& L = layers_[k];
    if (L.weights.rows() == 0 || L.weights.cols() == 0)
      throw InvalidInput(fmt::format("{}: layer {}: weights are empty ({} × {})", where, k,
                                     L.weights.rows(), L.weights.cols()));
    if (L.biases.size() != L.weights.rows())
      throw InvalidInput(fmt::format("{}: layer {}: biases have {} entries, weights have {} rows",
                                     where, k, L.biases.size(), L.weights.rows()));
    if (k > 0 && L.weights.cols() != layers_[k - 1].weights.rows())
      throw InvalidInput(
          fmt::format("{}: layer {}: weights have {} columns but layer {} has {} outputs", where, k,
                      L.weights.cols(), k - 1, layers_[k - 1].weights.rows()));
    check_finite_matrix(L.weights, where, k, "weights");
    for (Eigen::Index i = 0; i < L.biases.size(); ++i)
      if (!std::isfinite(L.biases[i]))
        throw InvalidInput(
            fmt::format("{}: layer {}: biases[{}] is not finite ({})", where, k, i, L.biases[i]));
    max_width_ = std::max(max_width_, static_cast<int>(L.weights.rows()));
  }
}

int Network::input_size() const { return static_cast<int>(layers_.front().weights.cols()); }

int Network::output_size() const { return static_cast<int>(layers_.back().weights.rows()); }

int Network::num_hidden_neurons() const {
  int n = 0;
  for (std::size_t k = 0; k + 1 < layers_.size(); ++k)
    n += static_cast<int>(layers_[k].biases.size());
  return n;
}

Eigen::VectorXd Network::forward(const Eigen::Ref<const Eigen::VectorXd>& x) const {
  if (x.size() != input_size())
    throw InvalidInput(
        fmt::format("network input has {} entries, the network takes {}", x.size(), input_size()));
  const std::size_t last = layers_.size() - 1;
  Eigen::VectorXd out(output_size());
  if (last == 0) {
    out.noalias() = layers_[0].weights * x;
    out += layers_[0].biases;
    return out;
  }
  double* buf = scratch(2 * static_cast<std::size_t>(max_width_));
  double* cur = buf;
  double* nxt = buf + max_width_;
  {
    Eigen::Map<Eigen::VectorXd> h(cur, layers_[0].biases.size());
    h.noalias() = layers_[0].weights * x;
    h = (h + layers_[0].biases).cwiseMax(0.0);
  }
  Eigen::Index width = layers_[0].biases.size();
  for (std::size_t k = 1; k < last; ++k) {
    const DenseLayer& L = layers_[k];
    Eigen::Map<const Eigen::VectorXd> in(cur, width);
    Eigen::Map<Eigen::VectorXd> h(nxt, L.biases.size());
    h.noalias() = L.weights * in;
    h = (h + L.biases).cwiseMax(0.0);
    width = L.biases.size();
    std::swap(cur, nxt);
  }
  Eigen::Map<const Eigen::VectorXd> in(cur, width);
  out.noalias() = layers_[last].weights * in;
  out += layers_[last].biases;
  return out;
}

Eigen::MatrixXd Network::forward_batch(const Eigen::Ref<const Eigen::MatrixXd>& X) const {
  if (X.rows() != input_size())
    throw InvalidInput(fmt::format("network batch input has {} rows, the network takes {}",
                                   X.rows(), input_size()));
  const std::size_t last = layers_.size() - 1;
  const Eigen::Index n = X.cols();
  Eigen::MatrixXd Y(output_size(), n);
  // Column blocks keep every intermediate in cache (measured in bench/network_bench.cpp: one
  // 68→64→64→1 product over 1024 columns ran ~4× slower per column than blocks of 64).
  constexpr Eigen::Index kBlock = 64;
  const Eigen::Index block = std::min(kBlock, n);
  Eigen::MatrixXd A(max_width_, block), B(max_width_, block);
  for (Eigen::Index c0 = 0; c0 < n; c0 += kBlock) {
    const Eigen::Index m = std::min(kBlock, n - c0);
    Eigen::Index width = input_size();
    for (std::size_t k = 0; k < layers_.size(); ++k) {
      const DenseLayer& L = layers_[k];
      const Eigen::Index rows = L.weights.rows();
      using Out = Eigen::Ref<Eigen::MatrixXd>;
      Out Z = k == last ? Out(Y.middleCols(c0, m)) : Out(B.topLeftCorner(rows, m));
      if (k == 0)
        Z.noalias() = L.weights * X.middleCols(c0, m);
      else
        Z.noalias() = L.weights * A.topLeftCorner(width, m);
      Z.colwise() += L.biases;
      if (k < last) {
        Z = Z.cwiseMax(0.0);
        A.swap(B);
      }
      width = rows;
    }
  }
  return Y;
}

Eigen::VectorXd Network::hidden_preactivations(const Eigen::Ref<const Eigen::VectorXd>& x) const {
  if (x.size() != input_size())
    throw InvalidInput(
        fmt::format("network input has {} entries, the network takes {}", x.size(), input_size()));
  Eigen::VectorXd pre(num_hidden_neurons());
  Eigen::VectorXd h = x;
  Eigen::Index offset = 0;
  for (std::size_t k = 0; k + 1 < layers_.size(); ++k) {
    const DenseLayer& L = layers_[k];
    Eigen::VectorXd z = L.weights * h + L.biases;
    pre.segment(offset, z.size()) = z;
    offset += z.size();
    h = z.cwiseMax(0.0);
  }
  assert(offset == pre.size());
  return pre;
}

std::string Network::activation_pattern(const Eigen::Ref<const Eigen::VectorXd>& x) const {
  const Eigen::VectorXd pre = hidden_preactivations(x);
  std::string pattern(static_cast<std::size_t>(pre.size()), '0');
  for (Eigen::Index i = 0; i < pre.size(); ++i)
    if (pre[i] > 0.0) pattern[static_cast<std::size_t>(i)] = '1';
  return pattern;
}

Network Network::condition_on_state(const Eigen::Ref<const Eigen::VectorXd>& state) const {
  const Eigen::Index s = state.size();
  if (s >= input_size())
    throw InvalidInput(fmt::format(
        "condition_on_state: state has {} entries, the network takes {} inputs (state + at least "
        "one action)",
        s, input_size()));
  for (Eigen::Index i = 0; i < s; ++i)
    if (!std::isfinite(state[i]))
      throw InvalidInput(fmt::format("condition_on_state: state[{}] is not finite", i));
  // docs/design.md §1: f(s, a) = W0[:, a] a + (W0[:, :s] s + b0) + ...; the state becomes a bias.
  std::vector<DenseLayer> layers = layers_;
  DenseLayer& first = layers.front();
  const Eigen::Index d = first.weights.cols() - s;
  first.biases += layers_.front().weights.leftCols(s) * state;
  first.weights = layers_.front().weights.rightCols(d).eval();
  Network conditioned(std::move(layers), "conditioned network");
  if (domain_) conditioned.set_input_domain({domain_->lower.tail(d), domain_->upper.tail(d)});
  return conditioned;
}

void Network::set_input_domain(InputDomain domain) {
  const int n = input_size();
  if (domain.lower.size() != n || domain.upper.size() != n)
    throw InvalidInput(
        fmt::format("input domain has {} lower and {} upper bounds, the network "
                    "takes {} inputs",
                    domain.lower.size(), domain.upper.size(), n));
  for (int i = 0; i < n; ++i) {
    if (std::isnan(domain.lower[i]) || std::isnan(domain.upper[i]))
      throw InvalidInput(fmt::format("input domain: bound {} is NaN", i));
    if (domain.lower[i] > domain.upper[i])
      throw InvalidInput(fmt::format("input domain: lower[{}] = {} exceeds upper[{}] = {}", i,
                                     domain.lower[i], i, domain.upper[i]));
  }
  domain_ = std::move(domain);
}

Eigen::VectorXd Network::clip_to_domain(const Eigen::Ref<const Eigen::VectorXd>& x) const {
  if (x.size() != input_size())
    throw InvalidInput(
        fmt::format("network input has {} entries, the network takes {}", x.size(), input_size()));
  if (!domain_) return x;
  return x.cwiseMax(domain_->lower).cwiseMin(domain_->upper);
}

Network random_network(const std::vector<int>& sizes, std::uint64_t seed, double scale) {
  if (sizes.size() < 2)
    throw InvalidInput(
        fmt::format("random_network: sizes has {} entries, need at least 2 (input "
                    "and output)",
                    sizes.size()));
  for (std::size_t k = 0; k < sizes.size(); ++k)
    if (sizes[k] < 1)
      throw InvalidInput(
          fmt::format("random_network: sizes[{}] = {} is not positive", k, sizes[k]));
  if (!(std::isfinite(scale) && scale > 0.0))
    throw InvalidInput(fmt::format("random_network: scale = {} is not finite and positive", scale));
  std::vector<DenseLayer> layers;
  for (std::size_t k = 0; k + 1 < sizes.size(); ++k) {
    const int in = sizes[k];
    const int out = sizes[k + 1];
    // He et al. (ICCV 2015): variance 2 / fan_in keeps ReLU activations at a constant scale, so
    // deep random networks neither vanish nor explode and have many active regions near 0.
    const double sd = scale * std::sqrt(2.0 / in);
    RandomStream rng(seed, derive_stream(StreamPurpose::kCaseGeneration, kRandomNetworkTag, k));
    DenseLayer L{Eigen::MatrixXd(out, in), Eigen::VectorXd(out)};
    for (int i = 0; i < out; ++i)
      for (int j = 0; j < in; ++j) L.weights(i, j) = sd * rng.normal();
    for (int i = 0; i < out; ++i) L.biases[i] = 0.1 * rng.normal();
    layers.push_back(std::move(L));
  }
  return Network(std::move(layers), "random_network");
}

}  // namespace constellation
