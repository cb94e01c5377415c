// `constellation mass QUERY.json [--nodes N]`: the constellation's safe-mass interval after N
// expansions (largest weight first): P(policy action is safe) = N(I ∩ S)/N(I) ∈ [lower, upper],
// lower = proven-safe mass, upper = mass not proven unsafe (docs/design.md §2), up to the
// estimator's error. --nodes 0 gives the root's interval; a resolved tree gives lower = upper.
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

struct MassCliOptions {
  std::string query;
  std::int64_t nodes = 100;
  ConstellationOptions tree;
};

int run(const MassCliOptions& o) {
  if (o.nodes < 0) throw InvalidInput(fmt::format("--nodes: must be >= 0 (got {})", o.nodes));
  const Query q = load_query(o.query);
  if (const std::string why = o.tree.validate(); !why.empty())
    throw InvalidInput("options: " + why);
  Constellation tree(q, o.tree);
  SampleCounters work;
  const RefineResult r = tree.refine(o.nodes, &work);
  const ConstellationSummary s = tree.summary();
  json report = output_envelope("mass", 1);
  report["seed"] = o.tree.seed;
  report["query"] = o.query;
  report["limit"] = json_number(q.limit);
  report["nodes_requested"] = o.nodes;
  report["expansions"] = r.expansions;
  report["refine_status"] = std::string(to_string(r.status));
  report["no_safe_action"] = s.root_dead;
  report["safe_mass"] = safe_mass_json(s.interval);
  report["tree"] = constellation_summary_json(s);
  print_json(report);
  return kExitOk;
}

const RegisterCommand kRegister{Command{
    "mass", "interval of P(policy action is safe) from a constellation of N expansions",
    [](CLI::App& app) -> std::function<int()> {
      auto o = std::make_shared<MassCliOptions>();
      app.add_option("query", o->query, "QUERY.json")->required();
      app.add_option("--nodes", o->nodes, "expansions (largest weight first)")
          ->capture_default_str();
      app.add_option("--estimator", o->tree.estimator, "mass estimator (default by dimension)");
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
