#include "constellation/network_io.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <string_view>
#include <utility>
#include <vector>

#include "constellation/error.hpp"
#include "constellation/json_util.hpp"

namespace constellation {

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

// Line-oriented reader of the .nnet text: skips `//` comment lines and blank lines, remembers
// the physical line number for messages.
class NnetReader {
 public:
  explicit NnetReader(const std::filesystem::path& path) : name_(path.string()) {
    check_readable_file(path);
    in_.open(path);
    if (!in_) throw InvalidInput(fmt::format("{}: cannot open file", name_));
  }

  const std::string& name() const { return name_; }
  int line_number() const { return line_number_; }

  // The next content line split at commas into numbers (one trailing comma allowed).
  // `what` describes the line for messages ("layer 2 weights, row 7").
  std::vector<double> next_values(const std::string& what) {
    std::string line;
    for (;;) {
      if (!std::getline(in_, line))
        throw InvalidInput(fmt::format("{}: line {}: unexpected end of file, expected {}", name_,
                                       line_number_ + 1, what));
      ++line_number_;
      const std::string_view t = trim(line);
      if (t.empty() || t.starts_with("//")) continue;
      return split(t, what);
    }
  }

  // Values of the next line; exactly `count` of them.
  std::vector<double> next_values(const std::string& what, std::size_t count) {
    std::vector<double> v = next_values(what);
    if (v.size() != count)
      throw InvalidInput(fmt::format("{}: line {}: {} has {} values, expected {}", name_,
                                     line_number_, what, v.size(), count));
    return v;
  }

  // Skips the next content line unparsed (the format's unused flag line).
  void skip_line(const std::string& what) {
    std::string line;
    for (;;) {
      if (!std::getline(in_, line))
        throw InvalidInput(fmt::format("{}: line {}: unexpected end of file, expected {}", name_,
                                       line_number_ + 1, what));
      ++line_number_;
      const std::string_view t = trim(line);
      if (!t.empty() && !t.starts_with("//")) return;
    }
  }

  // After the last bias only blank and comment lines may follow.
  void expect_end() {
    std::string line;
    while (std::getline(in_, line)) {
      ++line_number_;
      const std::string_view t = trim(line);
      if (t.empty() || t.starts_with("//")) continue;
      throw InvalidInput(
          fmt::format("{}: line {}: unexpected content after the last bias", name_, line_number_));
    }
  }

 private:
  std::vector<double> split(std::string_view text, const std::string& what) const {
    std::vector<double> values;
    std::size_t start = 0;
    int index = 0;
    for (;;) {
      const std::size_t comma = text.find(',', start);
      const std::string_view item =
          trim(text.substr(start, comma == std::string_view::npos ? text.npos : comma - start));
      const bool last = comma == std::string_view::npos;
      if (last && item.empty() && index > 0) break;  // the format's trailing comma
      // from_chars rejects a leading '+', which some writers emit.
      const std::string_view digits =
          item.size() > 1 && item.front() == '+' && item[1] != '-' ? item.substr(1) : item;
      double x = 0.0;
      const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), x);
      if (item.empty() || ec != std::errc() || end != digits.data() + digits.size())
        throw InvalidInput(fmt::format("{}: line {}: {}: item {} ('{}') is not a number", name_,
                                       line_number_, what, index, item));
      if (!std::isfinite(x))
        throw InvalidInput(fmt::format("{}: line {}: {}: item {} ('{}') is not finite", name_,
                                       line_number_, what, index, item));
      values.push_back(x);
      ++index;
      if (last) break;
      start = comma + 1;
    }
    return values;
  }

  std::string name_;
  std::ifstream in_;
  int line_number_ = 0;
};

int as_size(const NnetReader& r, double v, const std::string& what) {
  if (!(v >= 1.0 && v <= 1e8) || v != std::floor(v))
    throw InvalidInput(fmt::format("{}: line {}: {} must be a positive integer, got {}", r.name(),
                                   r.line_number(), what, v));
  return static_cast<int>(v);
}

}  // namespace

Network load_nnet(const std::filesystem::path& path) {
  NnetReader r(path);
  const std::vector<double> header =
      r.next_values("header (layers, inputs, outputs, largest layer)", 4);
  const int num_layers = as_size(r, header[0], "number of layers");
  const int input_size = as_size(r, header[1], "input size");
  const int output_size = as_size(r, header[2], "output size");
  const int max_size = as_size(r, header[3], "largest layer size");

  const std::vector<double> size_values =
      r.next_values("layer sizes", static_cast<std::size_t>(num_layers) + 1);
  std::vector<int> sizes;
  for (std::size_t k = 0; k < size_values.size(); ++k)
    sizes.push_back(as_size(r, size_values[k], fmt::format("layer size {}", k)));
  if (sizes.front() != input_size || sizes.back() != output_size)
    throw InvalidInput(fmt::format(
        "{}: line {}: layer sizes start with {} and end with {}, but the header says {} inputs "
        "and {} outputs",
        r.name(), r.line_number(), sizes.front(), sizes.back(), input_size, output_size));
  if (*std::max_element(sizes.begin(), sizes.end()) != max_size)
    throw InvalidInput(fmt::format("{}: line {}: largest layer size is {}, the header says {}",
                                   r.name(), r.line_number(),
                                   *std::max_element(sizes.begin(), sizes.end()), max_size));

  r.skip_line("the unused flag line");
  const auto n = static_cast<std::size_t>(input_size);
  const std::vector<double> mins = r.next_values("input minima", n);
  const std::vector<double> maxs = r.next_values("input maxima", n);
  // Means and ranges: one per input, then the outputs' — a single value shared by all outputs
  // (as in the ACAS Xu files and the Reluplex reader) or one per output.
  auto stats = [&](const std::string& what) {
    std::vector<double> v = r.next_values(what);
    const std::size_t shared = n + 1, per_output = n + static_cast<std::size_t>(output_size);
    if (v.size() != shared && v.size() != per_output)
      throw InvalidInput(
          shared == per_output
              ? fmt::format("{}: line {}: {} has {} values, expected {}", r.name(), r.line_number(),
                            what, v.size(), shared)
              : fmt::format("{}: line {}: {} has {} values, expected {} (inputs + 1) or {} "
                            "(inputs + outputs)",
                            r.name(), r.line_number(), what, v.size(), shared, per_output));
    if (v.size() == n + 1) v.resize(n + static_cast<std::size_t>(output_size), v.back());
    return v;
  };
  const std::vector<double> means = stats("input and output means");
  const int ranges_line = r.line_number() + 1;
  const std::vector<double> ranges = stats("input and output ranges");
  for (std::size_t i = 0; i < ranges.size(); ++i)
    if (ranges[i] == 0.0)
      throw InvalidInput(fmt::format("{}: line {}: range {} is zero", r.name(), ranges_line, i));
  InputDomain domain{Eigen::Map<const Eigen::VectorXd>(mins.data(), input_size),
                     Eigen::Map<const Eigen::VectorXd>(maxs.data(), input_size)};
  for (int i = 0; i < input_size; ++i)
    if (domain.lower[i] > domain.upper[i])
      throw InvalidInput(fmt::format("{}: input {}: minimum {} exceeds maximum {}", r.name(), i,
                                     domain.lower[i], domain.upper[i]));

  std::vector<DenseLayer> layers;
  for (int k = 0; k < num_layers; ++k) {
    const int rows = sizes[static_cast<std::size_t>(k) + 1];
    const int cols = sizes[static_cast<std::size_t>(k)];
    // Rows are collected as they are read and the matrix is allocated only once they all are:
    // a header claiming absurd sizes then fails at the end of the file, not in an allocation.
    std::vector<double> weights;
    for (int i = 0; i < rows; ++i) {
      const std::vector<double> row = r.next_values(fmt::format("layer {} weights, row {}", k, i),
                                                    static_cast<std::size_t>(cols));
      weights.insert(weights.end(), row.begin(), row.end());
    }
    std::vector<double> biases;
    for (int i = 0; i < rows; ++i)
      biases.push_back(r.next_values(fmt::format("layer {} bias {}", k, i), 1)[0]);
    DenseLayer L{
        Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
            weights.data(), rows, cols),
        Eigen::Map<const Eigen::VectorXd>(biases.data(), rows)};
    layers.push_back(std::move(L));
  }
  r.expect_end();

  // Fold the format's normalisation into the affine layers (network_io.hpp): the first layer
  // sees x_n = (x − mean) / range, so W0 x_n + b0 = (W0 / range) x + (b0 − W0 (mean / range));
  // the output is y · range_out + mean_out.
  DenseLayer& first = layers.front();
  for (int j = 0; j < input_size; ++j) {
    const double inv = 1.0 / ranges[static_cast<std::size_t>(j)];
    first.biases -= first.weights.col(j) * (means[static_cast<std::size_t>(j)] * inv);
    first.weights.col(j) *= inv;
  }
  DenseLayer& out = layers.back();
  for (int i = 0; i < output_size; ++i) {
    const double range = ranges[n + static_cast<std::size_t>(i)];
    const double mean = means[n + static_cast<std::size_t>(i)];
    out.weights.row(i) *= range;
    out.biases[i] = out.biases[i] * range + mean;
  }
  Network net(std::move(layers), path.string());
  net.set_input_domain(std::move(domain));
  return net;
}

Network network_from_json(const nlohmann::json& j, const std::string& where) {
  const json& jl = require_field(j, "layers", where);
  if (!jl.is_array() || jl.empty())
    throw InvalidInput(fmt::format("{}: layers: expected a non-empty array of layers", where));
  std::vector<DenseLayer> layers;
  for (std::size_t k = 0; k < jl.size(); ++k) {
    const std::string at = fmt::format("{}: layers[{}]", where, k);
    DenseLayer L;
    L.weights = matrix_from_json(require_field(jl[k], "weights", at), at + ".weights");
    L.biases = vector_from_json(require_field(jl[k], "biases", at), at + ".biases");
    if (L.weights.rows() == 0 || L.weights.cols() == 0)
      throw InvalidInput(fmt::format("{}.weights: empty matrix", at));
    if (L.biases.size() != L.weights.rows())
      throw InvalidInput(fmt::format("{}.biases: {} entries, but weights have {} rows", at,
                                     L.biases.size(), L.weights.rows()));
    if (k > 0 && L.weights.cols() != layers.back().weights.rows())
      throw InvalidInput(fmt::format("{}.weights: {} columns, but layers[{}] has {} outputs", at,
                                     L.weights.cols(), k - 1, layers.back().weights.rows()));
    layers.push_back(std::move(L));
  }
  Network net(std::move(layers), where);
  const bool has_lower = j.contains("input_lower");
  const bool has_upper = j.contains("input_upper");
  if (has_lower != has_upper)
    throw InvalidInput(fmt::format("{}: {} given without {}", where,
                                   has_lower ? "input_lower" : "input_upper",
                                   has_lower ? "input_upper" : "input_lower"));
  if (has_lower) {
    const double inf = std::numeric_limits<double>::infinity();
    InputDomain domain{vector_from_json_with_nulls(j["input_lower"], where + ": input_lower", -inf),
                       vector_from_json_with_nulls(j["input_upper"], where + ": input_upper", inf)};
    try {
      net.set_input_domain(std::move(domain));
    } catch (const InvalidInput& e) {
      throw InvalidInput(fmt::format("{}: {}", where, e.what()));
    }
  }
  return net;
}

Network load_network_json(const std::filesystem::path& path) {
  json j;
  try {
    j = read_json_file(path);
  } catch (const json::exception& e) {
    // read_json_file converts syntax errors; nlohmann reports a number too large for a double
    // (e.g. 1e999, which would be an infinite weight) as out_of_range instead.
    throw InvalidInput(fmt::format("{}: not valid JSON: {}", path.string(), e.what()));
  }
  return network_from_json(j, path.string());
}

Network load_network(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".nnet") return load_nnet(path);
  if (ext == ".json") return load_network_json(path);
  throw InvalidInput(
      fmt::format("{}: unknown network format '{}' (expected .json or .nnet)", path.string(), ext));
}

nlohmann::json network_to_json(const Network& net) {
  json layers = json::array();
  for (const DenseLayer& L : net.layers())
    layers.push_back({{"weights", json_matrix(L.weights)}, {"biases", json_vector(L.biases)}});
  json j = {{"layers", std::move(layers)}};
  if (net.input_domain()) {
    j["input_lower"] = json_vector(net.input_domain()->lower);
    j["input_upper"] = json_vector(net.input_domain()->upper);
  }
  return j;
}

void save_network_json(const Network& net, const std::filesystem::path& path) {
  write_json_file(path, network_to_json(net));
}

}  // namespace constellation
