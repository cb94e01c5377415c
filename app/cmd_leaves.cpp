// `constellation leaves QUERY.json [--estimator NAME]`: every leaf of the query's fully built
// constellation without a cost limit (its activation regions inside the root box), with the
// activation pattern (one character per hidden neuron in network order, '1' when the neuron's
// pre-activation is positive on the leaf), the probability N(leaf)/N(I) and sound cost bounds.
// The probabilities sum to 1 up to the estimator's error ("probability_sum").
#include <fmt/format.h>

#include <memory>
#include <string>

#include "command.hpp"
#include "constellation/censored_sampler.hpp"
#include "constellation/constellation.hpp"
#include "constellation/error.hpp"
#include "constellation/query.hpp"

namespace constellation::app {
namespace {

struct LeavesCliOptions {
  std::string query;
  ConstellationOptions tree;
};

int run(const LeavesCliOptions& o) {
  const Query q = load_query(o.query);
  if (const std::string why = o.tree.validate(); !why.empty())
    throw InvalidInput("options: " + why);
  const LeafEnumeration e = enumerate_leaves(q.cost, q.policy, q.box, o.tree);
  if (e.status == ExpandStatus::kBudget)
    throw InvalidInput(fmt::format(
        "{}: --node-budget {} was reached before every leaf was built ({} leaves so far); raise "
        "it",
        o.query, o.tree.node_budget, e.leaves.size()));
  json leaves = json::array();
  for (const LeafInfo& l : e.leaves)
    leaves.push_back({{"pattern", l.pattern},
                      {"probability", json_number(l.probability)},
                      {"log_probability", json_number(l.log_probability)},
                      {"error", json_number(l.error)},
                      {"cost_lower", json_number(l.cost_lower)},
                      {"cost_upper", json_number(l.cost_upper)}});
  json report = output_envelope("leaves", 1);
  report["seed"] = o.tree.seed;
  report["query"] = o.query;
  // ConstellationOptions: an empty estimator means exact-1d/exact-2d/tilting by dimension.
  report["estimator"] = !o.tree.estimator.empty() ? o.tree.estimator
                        : q.dim() == 1            ? "exact-1d"
                        : q.dim() == 2            ? "exact-2d"
                                                  : "tilting";
  report["hidden_neurons"] = q.cost->num_hidden_neurons();
  report["count"] = e.leaves.size();
  report["leaves"] = std::move(leaves);
  report["probability_sum"] = json_number(e.probability_sum);
  report["tree"] = constellation_summary_json(e.summary);
  print_json(report);
  return kExitOk;
}

const RegisterCommand kRegister{Command{
    "leaves", "enumerate the activation regions (leaves) of a query's box with probabilities",
    [](CLI::App& app) -> std::function<int()> {
      auto o = std::make_shared<LeavesCliOptions>();
      app.add_option("query", o->query, "QUERY.json (its limit is ignored)")->required();
      app.add_option("--estimator", o->tree.estimator,
                     "mass estimator (`constellation sample --list`; default by dimension)");
      app.add_option("--split", o->tree.split, "splitting strategy")->capture_default_str();
      app.add_option("--bounder", o->tree.bounder, "bounding method")->capture_default_str();
      app.add_option("--node-budget", o->tree.node_budget, "nodes in the tree at most")
          ->capture_default_str();
      app.add_option("--seed", o->tree.seed, "seed of the estimators' streams")
          ->capture_default_str();
      return [o] { return run(*o); };
    }}};

}  // namespace
}  // namespace constellation::app
