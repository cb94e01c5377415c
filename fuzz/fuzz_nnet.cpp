// ACAS Xu .nnet loader (load_network on a .nnet file). Must hold: InvalidInput or a valid
// network with the format's input domain (lower ≤ upper, one entry per input); no other
// exception (std::bad_alloc from a header that announces absurd sizes included).
#include <cstdint>
#include <optional>

#include "constellation/error.hpp"
#include "constellation/network_io.hpp"
#include "fuzz_support.hpp"

using namespace constellation;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::optional<Network> net = fuzz::load_network_or_reject(data, size, ".nnet");
  if (!net) return 0;
  FUZZ_CHECK(net->num_layers() >= 1 && net->input_size() >= 1 && net->output_size() >= 1);
  FUZZ_CHECK(net->input_domain().has_value());
  const InputDomain& dom = *net->input_domain();
  FUZZ_CHECK(dom.lower.size() == net->input_size() && dom.upper.size() == net->input_size());
  FUZZ_CHECK((dom.lower.array() <= dom.upper.array()).all());
  if (net->input_size() <= 4096) {
    const Eigen::VectorXd x = net->clip_to_domain(Eigen::VectorXd::Zero(net->input_size()));
    FUZZ_CHECK(net->forward(x).size() == net->output_size());
  }
  return 0;
}
