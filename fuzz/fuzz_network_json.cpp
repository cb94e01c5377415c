// JSON network loader (load_network on a .json file, as `constellation eval/bounds` call it).
// Must hold: InvalidInput or a valid network (any other exception escapes and is a crash); a
// loaded network survives the JSON round trip unchanged and evaluates to outputs of its size.
#include <cstdint>
#include <optional>

#include "constellation/error.hpp"
#include "constellation/network_io.hpp"
#include "fuzz_support.hpp"

using namespace constellation;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::optional<Network> net = fuzz::load_network_or_reject(data, size, ".json");
  if (!net) return 0;
  FUZZ_CHECK(net->num_layers() >= 1 && net->input_size() >= 1 && net->output_size() >= 1);
  const Network back = network_from_json(network_to_json(*net), "round trip");
  FUZZ_CHECK(back.num_layers() == net->num_layers());
  for (int k = 0; k < net->num_layers(); ++k) {
    FUZZ_CHECK(back.layer(k).weights == net->layer(k).weights);
    FUZZ_CHECK(back.layer(k).biases == net->layer(k).biases);
  }
  FUZZ_CHECK(back.input_domain().has_value() == net->input_domain().has_value());
  if (net->input_size() <= 4096) {  // forward() of a huge layer is not what is under test
    const Eigen::VectorXd y = net->forward(Eigen::VectorXd::Zero(net->input_size()));
    FUZZ_CHECK(y.size() == net->output_size());
  }
  return 0;
}
