// `constellation eval NET --input x1,x2,... [--state s1,...]`: the network's output at one
// input. With --state the network is first conditioned on the state (docs/design.md §1) and --input
// is the action. A network with an input domain (every .nnet file; JSON files with
// input_lower/input_upper) is evaluated at the input clipped to the domain, as the .nnet
// format defines, and the output says whether clipping changed anything.
#include <fmt/format.h>

#include <cmath>
#include <memory>
#include <string>

#include "command.hpp"
#include "constellation/error.hpp"
#include "constellation/network.hpp"
#include "constellation/network_io.hpp"

namespace constellation::app {
namespace {

struct EvalOptions {
  std::string network;
  std::string input;
  std::string state;
};

int run(const EvalOptions& o) {
  const Network net = load_network(o.network);
  const Eigen::VectorXd x = parse_csv_vector(o.input, "--input");
  Eigen::VectorXd s(0);
  if (!o.state.empty()) s = parse_csv_vector(o.state, "--state");
  if (s.size() + x.size() != net.input_size()) {
    if (s.size() == 0)
      throw InvalidInput(fmt::format("--input has {} entries, the network {} takes {} inputs",
                                     x.size(), o.network, net.input_size()));
    throw InvalidInput(fmt::format(
        "--state has {} and --input {} entries ({} in all), the network {} takes {} inputs",
        s.size(), x.size(), s.size() + x.size(), o.network, net.input_size()));
  }
  Eigen::VectorXd full(net.input_size());
  full << s, x;
  const Eigen::VectorXd used = net.clip_to_domain(full);
  Eigen::VectorXd y;
  std::string pattern;
  if (s.size() > 0) {
    const Network cond = net.condition_on_state(used.head(s.size()));
    y = cond.forward(used.tail(x.size()));
    pattern = cond.activation_pattern(used.tail(x.size()));
  } else {
    y = net.forward(used);
    pattern = net.activation_pattern(used);
  }
  // Finite inputs can still overflow a layer (1e308 times a weight above 1): JSON has no
  // infinity, and a null in "output" would be a silent wrong number.
  for (Eigen::Index i = 0; i < y.size(); ++i)
    if (!std::isfinite(y[i]))
      throw InvalidInput(fmt::format(
          "the output of {} overflows at this input (output {} is {}): inputs of this magnitude "
          "are outside what float64 can evaluate",
          o.network, i, y[i]));
  json report = output_envelope("eval", 1);
  report["network"] = o.network;
  report["input_size"] = net.input_size();
  report["output_size"] = net.output_size();
  report["input"] = json_vector(x);
  if (s.size() > 0) report["state"] = json_vector(s);
  report["output"] = json_vector(y);
  report["activation_pattern"] = pattern;
  if (net.input_domain()) {
    report["clipped"] = used != full;
    report["evaluated_at"] = json_vector(used);
  }
  print_json(report);
  return kExitOk;
}

const RegisterCommand kRegister{
    Command{"eval", "evaluate a network (.json or .nnet) at one input",
            [](CLI::App& app) -> std::function<int()> {
              auto o = std::make_shared<EvalOptions>();
              app.add_option("network", o->network, "network file (.json or .nnet)")->required();
              app.add_option("--input", o->input, "comma-separated input (the action with --state)")
                  ->required();
              app.add_option("--state", o->state, "comma-separated state to condition on first");
              return [o] { return run(*o); };
            }}};

}  // namespace
}  // namespace constellation::app
