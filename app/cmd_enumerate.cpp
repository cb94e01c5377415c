// `constellation enumerate NET --lower l1,... --upper u1,... [--threads T]`: every non-empty
// activation region of the network over the box, counted without Gaussian masses
// (enumerate.hpp). The box is in the network's raw input units; a network with an input
// domain (.nnet clip bounds) computes f(clip(x)), whose regions over the box are those of f
// over the box intersected with the domain, so the box is intersected first (as in `bounds`).
//
// Output: the envelope plus {"network", "box" (the box enumerated), "clipped_to_domain" (nnet),
// "threads", "status", "regions", "lp_calls", "splits", "lp_failures", "simplex_iterations",
// "tasks", "largest_task_regions", "seconds", "cpu_seconds", "layers": [{"stars", "splits",
// "lp_calls", "fixed_by_box", "fixed_by_rows", "fixed_by_lp", "split_by_witness"} per hidden
// layer], "options": {...}}; with --patterns, "patterns".
#include <fmt/format.h>

#include <memory>
#include <string>

#include "command.hpp"
#include "constellation/enumerate.hpp"
#include "constellation/error.hpp"
#include "constellation/network.hpp"
#include "constellation/network_io.hpp"

namespace constellation::app {
namespace {

struct EnumerateCliOptions {
  std::string network;
  std::string lower;
  std::string upper;
  bool patterns = false;
  EnumerateOptions run;
};

// The box as given, validated against the network and intersected with its input domain.
Box enumeration_box(const Network& net, const EnumerateCliOptions& o, bool& clipped) {
  const Eigen::VectorXd lower = parse_csv_vector(o.lower, "--lower");
  const Eigen::VectorXd upper = parse_csv_vector(o.upper, "--upper");
  if (lower.size() != net.input_size())
    throw InvalidInput(fmt::format("--lower has {} entries, but the network {} takes {} inputs",
                                   lower.size(), o.network, net.input_size()));
  if (upper.size() != lower.size())
    throw InvalidInput(
        fmt::format("--upper has {} entries but --lower has {}", upper.size(), lower.size()));
  Box box = Box::validated(lower, upper, "--lower/--upper box");
  clipped = false;
  const auto& domain = net.input_domain();
  if (!domain) return box;
  const Eigen::VectorXd lo = box.lower.cwiseMax(domain->lower);
  const Eigen::VectorXd hi = box.upper.cwiseMin(domain->upper);
  for (Eigen::Index i = 0; i < lo.size(); ++i) {
    if (!(lo[i] < hi[i]))
      throw InvalidInput(fmt::format(
          "--lower/--upper box: coordinate {} ([{}, {}]) does not overlap the network's input "
          "domain [{}, {}] with positive width",
          i, box.lower[i], box.upper[i], domain->lower[i], domain->upper[i]));
  }
  clipped = lo != box.lower || hi != box.upper;
  return Box::validated(lo, hi, "box clipped to the input domain");
}

json layers_json(const EnumerateResult& r) {
  json layers = json::array();
  for (const EnumerateLayerCounts& c : r.layers)
    layers.push_back({{"stars", c.stars},
                      {"splits", c.splits},
                      {"lp_calls", c.lp_calls},
                      {"fixed_by_box", c.fixed_by_box},
                      {"fixed_by_rows", c.fixed_by_rows},
                      {"fixed_by_lp", c.fixed_by_lp},
                      {"split_by_witness", c.split_by_witness}});
  return layers;
}

int run(EnumerateCliOptions& o) {
  o.run.validate();
  o.run.collect_patterns = o.patterns;
  const Network net = load_network(o.network);
  bool clipped = false;
  const Box box = enumeration_box(net, o, clipped);
  const EnumerateResult r = enumerate_regions(net, box, o.run);

  json report = output_envelope("enumerate", 1);
  report["threads"] = r.threads;  // the threads this run used (tool.openmp_threads: the default)
  report["network"] = o.network;
  report["box"] = {{"lower", json_vector(box.lower)}, {"upper", json_vector(box.upper)}};
  if (net.input_domain()) report["clipped_to_domain"] = clipped;
  report["status"] = std::string(to_string(r.status));
  report["regions"] = r.regions;
  report["lp_calls"] = r.lp_calls;
  report["splits"] = r.splits;
  report["lp_failures"] = r.lp_failures;
  report["simplex_iterations"] = r.simplex_iterations;
  report["tasks"] = r.tasks;
  report["largest_task_regions"] = r.largest_task_regions;
  report["seconds"] = json_number(r.seconds);
  report["cpu_seconds"] = json_number(r.cpu_seconds);
  report["layers"] = layers_json(r);
  report["options"] = {{"threads", o.run.threads},
                       {"frontier", o.run.frontier},
                       {"max_witnesses", o.run.max_witnesses},
                       {"tighten_box", o.run.tighten_box},
                       {"row_bounds", o.run.row_bounds},
                       {"max_regions", o.run.max_regions},
                       {"empty_radius", json_number(o.run.tol.empty_radius)}};
  if (o.patterns) report["patterns"] = r.patterns;
  print_json(report);
  return kExitOk;
}

const RegisterCommand kRegister{Command{
    "enumerate", "count the activation regions of a network over a box (star sets and LPs)",
    [](CLI::App& app) -> std::function<int()> {
      auto o = std::make_shared<EnumerateCliOptions>();
      app.add_option("network", o->network, "network file (.json or .nnet)")->required();
      app.add_option("--lower", o->lower, "comma-separated lower corner of the box (raw units)")
          ->required();
      app.add_option("--upper", o->upper, "comma-separated upper corner of the box (raw units)")
          ->required();
      app.add_option("--threads", o->run.threads, "OpenMP threads (0: all)")->capture_default_str();
      app.add_option("--frontier", o->run.frontier, "breadth-first stars before the tasks")
          ->capture_default_str();
      app.add_option("--max-witnesses", o->run.max_witnesses, "witness points kept per star")
          ->capture_default_str();
      app.add_option("--max-regions", o->run.max_regions, "stop after this many regions (0: no)")
          ->capture_default_str();
      app.add_option("--empty-radius", o->run.tol.empty_radius,
                     "sliver rule, in units of the box scaled to [-1, 1]^d")
          ->capture_default_str();
      app.add_flag("--no-tighten-box{false}", o->run.tighten_box,
                   "do not propagate rows into the star's box");
      app.add_flag("--no-row-bounds{false}", o->run.row_bounds,
                   "no single-row Lagrangian bounds before an LP");
      app.add_flag("--patterns", o->patterns, "list every region's activation pattern");
      return [o] { return run(*o); };
    }}};

}  // namespace
}  // namespace constellation::app
