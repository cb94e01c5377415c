// `constellation bounds NET --lower l1,... --upper u1,... [--method M] [--state s1,...]`:
// sound bounds of every network output over a box (bounds.hpp, docs/design.md §2 and §5). With
// --state the network is first conditioned on the state and the box is over the action. A
// network with an input domain (.nnet clip bounds) computes f(clip(x)), so the box is first
// intersected with the domain (the same function's range). `--list` prints the method names.
//
// Output: the envelope plus {"method", "lower": [...], "upper": [...], "lp_calls", "network",
// "box": {"lower", "upper"} (the box actually bounded), "state" (with --state)}.
#include <fmt/format.h>

#include <iostream>
#include <memory>
#include <string>

#include "command.hpp"
#include "constellation/bounds.hpp"
#include "constellation/error.hpp"
#include "constellation/network.hpp"
#include "constellation/network_io.hpp"

namespace constellation::app {
namespace {

struct BoundsOptions {
  std::string network;
  std::string lower;
  std::string upper;
  std::string state;
  std::string method = "deeppoly";
  bool list = false;
};

int run(const BoundsOptions& o) {
  if (o.list) {
    print_json(json(bounder_names()));
    return kExitOk;
  }
  for (const auto& [value, what] :
       {std::pair{&o.network, "NET (the network file)"}, std::pair{&o.lower, "--lower"},
        std::pair{&o.upper, "--upper"}}) {
    if (value->empty()) {
      std::cerr << "constellation: error: bounds: " << what << " is required (or --list)\n";
      return kExitUsage;
    }
  }
  const Network loaded = load_network(o.network);
  const Eigen::VectorXd lower = parse_csv_vector(o.lower, "--lower");
  const Eigen::VectorXd upper = parse_csv_vector(o.upper, "--upper");
  Eigen::VectorXd state(0);
  if (!o.state.empty()) state = parse_csv_vector(o.state, "--state");
  if (state.size() + lower.size() != loaded.input_size()) {
    throw InvalidInput(fmt::format(
        "--lower has {} entries{}, but the network {} takes {} inputs{}", lower.size(),
        state.size() > 0 ? fmt::format(" and --state {}", state.size()) : std::string(), o.network,
        loaded.input_size(),
        state.size() > 0 ? fmt::format(" (so the box needs {})", loaded.input_size() - state.size())
                         : std::string()));
  }
  if (upper.size() != lower.size())
    throw InvalidInput(
        fmt::format("--upper has {} entries but --lower has {}", upper.size(), lower.size()));
  // Validate the box as given (names the index of an inverted or non-finite bound).
  Box box = Box::validated(lower, upper, "--lower/--upper box");

  Eigen::VectorXd used_state = state;
  bool clipped = false;
  if (const auto& domain = loaded.input_domain()) {
    const Eigen::Index s = state.size();
    if (s > 0) {
      used_state = loaded
                       .clip_to_domain(
                           (Eigen::VectorXd(loaded.input_size()) << state, box.center()).finished())
                       .head(s);
      clipped = used_state != state;
    }
    Eigen::VectorXd lo = box.lower.cwiseMax(domain->lower.tail(box.dim()));
    Eigen::VectorXd hi = box.upper.cwiseMin(domain->upper.tail(box.dim()));
    for (Eigen::Index i = 0; i < lo.size(); ++i) {
      if (!(lo[i] < hi[i]))
        throw InvalidInput(fmt::format(
            "--lower/--upper box: coordinate {} ([{}, {}]) does not overlap the network's input "
            "domain [{}, {}] with positive width",
            i, box.lower[i], box.upper[i], domain->lower[s + i], domain->upper[s + i]));
    }
    clipped = clipped || lo != box.lower || hi != box.upper;
    box = Box::validated(lo, hi, "box clipped to the input domain");
  }
  const Network net = state.size() > 0 ? loaded.condition_on_state(used_state) : loaded;
  const auto bounder = make_bounder(o.method);
  const OutputBounds b = bound_over_box(net, box, *bounder);

  json report = output_envelope("bounds", 1);
  report["network"] = o.network;
  report["method"] = std::string(bounder->name());
  report["lower"] = json_vector(b.lower);
  report["upper"] = json_vector(b.upper);
  report["lp_calls"] = b.lp_calls;
  report["box"] = {{"lower", json_vector(box.lower)}, {"upper", json_vector(box.upper)}};
  if (state.size() > 0) report["state"] = json_vector(used_state);
  if (loaded.input_domain()) report["clipped_to_domain"] = clipped;
  print_json(report);
  return kExitOk;
}

const RegisterCommand kRegister{Command{
    "bounds", "sound bounds of a network's outputs over a box (interval, DeepPoly, DeepPoly-LP)",
    [](CLI::App& app) -> std::function<int()> {
      auto o = std::make_shared<BoundsOptions>();
      app.add_option("network", o->network, "network file (.json or .nnet)");
      app.add_option("--lower", o->lower, "comma-separated lower corner of the box");
      app.add_option("--upper", o->upper, "comma-separated upper corner of the box");
      app.add_option("--state", o->state,
                     "comma-separated state to condition on first (the box is then the action's)");
      app.add_option("--method", o->method, "bounding method")
          ->check(CLI::IsMember(bounder_names()))
          ->capture_default_str();
      app.add_flag("--list", o->list, "print the method names as a JSON array and exit");
      return [o] { return run(*o); };
    }}};

}  // namespace
}  // namespace constellation::app
