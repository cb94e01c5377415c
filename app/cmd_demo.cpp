// `constellation demo`: the README's main job until the benchmark study exists. On a shipped
// network (default: the authors' 62→8→8→1 size conditioned on a seeded state, so the action
// space is 2-D) it prints interval and DeepPoly bounds of the cost over a box, then follows a
// few stepReLU splits down the constellation and prints each child's polytope and bounds.
#include <fmt/format.h>

#include <filesystem>

#include "command.hpp"
#include "constellation/bounds.hpp"
#include "constellation/error.hpp"
#include "constellation/lp.hpp"
#include "constellation/network_io.hpp"
#include "constellation/rng.hpp"
#include "constellation/star.hpp"

namespace constellation::app {
namespace {

struct DemoArgs {
  std::string network = "datasets/networks/random_62x8x8x1_seed7.json";
  std::uint64_t seed = 1;
  int splits = 4;
  double half_width = 1.0;
};

json star_json(const Network& net, const Star& s,
               const std::vector<std::unique_ptr<Bounder>>& bounders) {
  json j;
  j["pattern"] = s.pattern();
  j["layer"] = s.layer();
  j["rows"] = s.polytope().num_rows();
  j["A"] = json_matrix(s.polytope().A());
  j["b"] = json_vector(s.polytope().b());
  for (const auto& b : bounders) {
    const OutputBounds ob = b->bound(net, s);
    j["bounds"][std::string(b->name())] = {{"lower", json_number(ob.lower[0])},
                                           {"upper", json_number(ob.upper[0])}};
  }
  return j;
}

int run(const DemoArgs& args) {
  const Network full = load_network(args.network);
  const int d = 2;
  if (full.input_size() < d)
    throw InvalidInput(fmt::format("{}: the demo needs at least {} inputs", args.network, d));
  // A seeded state for the first input_size − 2 inputs; the last two are the action.
  RandomStream rng(args.seed, derive_stream(StreamPurpose::kCaseGeneration, 0xde30));
  const Eigen::VectorXd state = rng.normal_vector(full.input_size() - d);
  const Network net = state.size() > 0 ? full.condition_on_state(state) : full;
  const Box box = Box::validated(Eigen::VectorXd::Constant(d, -args.half_width),
                                 Eigen::VectorXd::Constant(d, args.half_width), "demo box");

  std::vector<std::unique_ptr<Bounder>> bounders;
  for (const std::string& name : bounder_names()) bounders.push_back(make_bounder(name));
  auto oracle = make_linear_oracle("auto");

  json out = output_envelope("demo", 1);
  out["seed"] = args.seed;
  out["network"] = args.network;
  out["state_size"] = state.size();
  out["box"] = {{"lower", json_vector(box.lower)}, {"upper", json_vector(box.upper)}};
  for (const auto& b : bounders) {
    const OutputBounds ob = bound_over_box(net, box, *b);
    out["root_bounds"][std::string(b->name())] = {{"lower", json_vector(ob.lower)},
                                                  {"upper", json_vector(ob.upper)}};
  }
  // Follow the first open neuron, taking the active child when both exist.
  Star s = Star::root(net, box).advanced_to_split(net);
  json steps = json::array();
  for (int k = 0; k < args.splits && !s.is_leaf(net); ++k) {
    const int neuron = s.open_neurons().front();
    StepReluResult r = step_relu(net, s, neuron, *oracle);
    json step = {{"layer", s.layer()}, {"neuron", neuron}, {"sign_stable", r.sign_stable}};
    if (r.active) step["active_child"] = star_json(net, *r.active, bounders);
    if (r.inactive) step["inactive_child"] = star_json(net, *r.inactive, bounders);
    steps.push_back(step);
    s = r.active ? *r.active : *r.inactive;
  }
  out["splits"] = steps;
  print_json(out);
  return kExitOk;
}

const RegisterCommand registered{
    {"demo",
     "Demo on a shipped network: interval and DeepPoly bounds over a box, then a few stepReLU "
     "splits with each child's polytope and bounds",
     [](CLI::App& sub) {
       auto args = std::make_shared<DemoArgs>();
       sub.add_option("--network", args->network, "Network file (.json or .nnet)")
           ->capture_default_str();
       sub.add_option("--seed", args->seed, "Seed of the random state")->capture_default_str();
       sub.add_option("--splits", args->splits, "Number of stepReLU splits to follow")
           ->check(CLI::Range(0, 1000))
           ->capture_default_str();
       sub.add_option("--half-width", args->half_width, "Half-width of the action box")
           ->check(CLI::PositiveNumber)
           ->capture_default_str();
       return [args] { return run(*args); };
     }}};

}  // namespace
}  // namespace constellation::app
