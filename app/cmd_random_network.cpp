// `constellation random-network --sizes 62,8,8,1 --seed S [--scale X] [--out PATH]`: a seeded
// random dense ReLU network in the JSON format of network_io.hpp. The law (He-scaled Gaussian
// weights, small Gaussian biases) is random_network()'s, documented in network.hpp. With --out
// the network goes to the file and a summary to stdout; without, the network is the "network"
// field of the printed document.
#include <fmt/format.h>

#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "command.hpp"
#include "constellation/error.hpp"
#include "constellation/network.hpp"
#include "constellation/network_io.hpp"

namespace constellation::app {
namespace {

struct RandomNetworkOptions {
  std::string sizes;
  std::uint64_t seed = 0;
  double scale = 1.0;
  std::string out;
};

std::vector<int> parse_sizes(const std::string& text) {
  const Eigen::VectorXd v = parse_csv_vector(text, "--sizes");
  std::vector<int> sizes;
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    if (v[i] != std::floor(v[i]) || v[i] < 1 || v[i] > 1e6)
      throw InvalidInput(
          fmt::format("--sizes: item {} ({}) is not a positive integer layer width", i, v[i]));
    sizes.push_back(static_cast<int>(v[i]));
  }
  if (sizes.size() < 2)
    throw InvalidInput("--sizes: need at least two widths (input and output), e.g. 2,8,1");
  return sizes;
}

int run(const RandomNetworkOptions& o) {
  const std::vector<int> sizes = parse_sizes(o.sizes);
  if (!(std::isfinite(o.scale) && o.scale > 0.0))
    throw InvalidInput(fmt::format("--scale: {} is not finite and positive", o.scale));
  const Network net = random_network(sizes, o.seed, o.scale);
  json doc = network_to_json(net);
  // Provenance inside the network file; deliberately no tool version or git sha, so that the
  // file (and its sha256 in datasets/networks/README.md) depends only on these arguments.
  doc["generator"] = {{"command", "random-network"},
                      {"sizes", sizes},
                      {"seed", o.seed},
                      {"scale", o.scale},
                      {"law",
                       "W_k(i,j) = scale*sqrt(2/n_k)*z, b_k(i) = 0.1*z, z ~ N(0,1) from "
                       "RandomStream(seed, derive_stream(kCaseGeneration, kRandomNetworkTag, k))"}};
  json report = output_envelope("random-network", 1);
  report["seed"] = o.seed;
  report["sizes"] = sizes;
  report["scale"] = o.scale;
  report["num_hidden_neurons"] = net.num_hidden_neurons();
  if (o.out.empty()) {
    report["network"] = std::move(doc);
  } else {
    write_json_file(o.out, doc);
    report["out"] = o.out;
  }
  print_json(report);
  return kExitOk;
}

const RegisterCommand kRegister{Command{
    "random-network", "write a seeded random dense ReLU network (JSON format)",
    [](CLI::App& app) -> std::function<int()> {
      auto o = std::make_shared<RandomNetworkOptions>();
      app.add_option("--sizes", o->sizes, "layer widths, input first, e.g. 62,8,8,1")->required();
      app.add_option("--seed", o->seed, "seed of the RandomStream")->required();
      app.add_option("--scale", o->scale, "multiplier of the He standard deviation sqrt(2/n_in)")
          ->capture_default_str();
      app.add_option("--out", o->out, "write the network here (default: inside the stdout JSON)");
      return [o] { return run(*o); };
    }}};

}  // namespace
}  // namespace constellation::app
