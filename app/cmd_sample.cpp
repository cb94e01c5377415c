// `constellation sample QUERY.json [--mode walk|exact|rejection|linear|auto] [--count K]
// [--seed S] [--fresh] [--time-limit-ms T] [--split NAME] [--estimator NAME] ...`: K actions of
// one query from the censored policy (censored_sampler.hpp), as JSON {"samples": [...],
// "stats": {...}} inside the output envelope. --fresh draws each action on a new tree with its
// own streams (sample_query_fresh: what a training loop pays per step). `--list` prints the names
// every option accepts. "No safe action" is an answer (exit 0, outcome "no-safe-action"); bad input
// exits 3 with the field named.
#include <fmt/format.h>

#include <algorithm>
#include <memory>
#include <string>

#include "command.hpp"
#include "constellation/bounds.hpp"
#include "constellation/censored_sampler.hpp"
#include "constellation/error.hpp"
#include "constellation/mass_estimator.hpp"
#include "constellation/query.hpp"
#include "constellation/split_strategy.hpp"
#include "constellation/truncated_sampler.hpp"
#include "constellation/walk_sampler.hpp"

namespace constellation::app {
namespace {

// The flags that name a value or a count for several fields are parsed into `sampler` in run():
// --mode, --projection, --law (walk.law) and --opportunistic (set_opportunistic_draws).
struct SampleCliOptions {
  std::string query;
  std::string mode = "walk";
  std::string projection = "largest-multiplier";
  std::string law = std::string(to_string(WalkOptions{}.law));
  int opportunistic = -1;
  bool list = false;
  bool fresh = false;
  CensoredSamplerOptions sampler;
};

json options_json(const SampleCliOptions& cli) {
  const CensoredSamplerOptions& o = cli.sampler;
  const ConstellationOptions& tree = o.walk.tree;
  return {{"mode", std::string(to_string(o.mode))},
          {"count", o.count},
          {"seed", o.seed},
          {"time_limit_ms", o.time_limit_ms},
          {"split", tree.split},
          {"estimator", tree.estimator.empty() ? "default" : tree.estimator},
          {"bounder", tree.bounder},
          {"sampler", o.walk.sampler.empty() ? "default" : o.walk.sampler},
          {"opportunistic", cli.opportunistic},
          {"law", std::string(to_string(o.walk.law))},
          {"node_budget", tree.node_budget},
          {"max_proposals", o.max_proposals},
          {"auto_rejection_draws", o.auto_rejection_draws},
          {"projection", std::string(to_string(o.projection))}};
}

// An options message ("walk.tree.node_budget: ...") with the field named as its flag
// ("--node-budget: ..."): every flag is named after the last part of its field's path.
std::string flag_message(std::string why) {
  const auto colon = why.find(':');
  if (colon == std::string::npos) return why;
  std::string field = why.substr(0, colon);
  if (const auto dot = field.rfind('.'); dot != std::string::npos) field.erase(0, dot + 1);
  std::replace(field.begin(), field.end(), '_', '-');
  return "--" + field + why.substr(colon);
}

int run(SampleCliOptions& o) {
  if (o.list) {
    json report = output_envelope("sample", 1);
    report["modes"] = sampling_mode_names();
    report["splits"] = split_strategy_names();
    report["estimators"] = mass_estimator_names();
    report["bounders"] = bounder_names();
    report["samplers"] = truncated_sampler_names();
    report["laws"] = walk_law_names();
    report["projections"] = {"largest-multiplier", "qp"};
    print_json(report);
    return kExitOk;
  }
  if (o.query.empty()) throw InvalidInput("sample: QUERY.json: missing (or give --list)");
  o.sampler.mode = sampling_mode_from_string(o.mode, "--mode");
  o.sampler.projection = projection_method_from_string(o.projection, "--projection");
  o.sampler.walk.law = walk_law_from_string(o.law, "--law");
  if (const std::string why = set_opportunistic_draws(o.sampler.walk, o.opportunistic);
      !why.empty())
    throw InvalidInput(flag_message(why));
  // validate() names the struct field; name the option instead.
  if (const std::string why = o.sampler.validate(); !why.empty())
    throw InvalidInput(flag_message(why));
  const Query q = load_query(o.query);
  const QueryResult r =
      o.fresh ? sample_query_fresh(q, o.sampler, 0) : sample_query(q, o.sampler, 0);
  json report = output_envelope("sample", 1);
  report["seed"] = o.sampler.seed;
  report["query"] = o.query;
  report["options"] = options_json(o);
  report["options"]["fresh"] = o.fresh;
  report.update(query_result_json(r, q.limit));
  print_json(report);
  return kExitOk;
}

const RegisterCommand kRegister{Command{
    "sample", "draw actions of a query's policy censored to predicted cost <= limit",
    [](CLI::App& app) -> std::function<int()> {
      auto o = std::make_shared<SampleCliOptions>();
      CensoredSamplerOptions& s = o->sampler;
      ConstellationOptions& tree = s.walk.tree;
      app.add_option("query", o->query, "QUERY.json (see README, \"Queries\")");
      app.add_option("--mode", o->mode, "walk | exact | rejection | linear | auto")
          ->capture_default_str();
      app.add_option("--count", s.count, "actions to draw")->capture_default_str();
      app.add_option("--seed", s.seed, "seed of every random stream")->capture_default_str();
      app.add_option("--time-limit-ms", s.time_limit_ms,
                     "per-action limit; at the limit the least-unsafe draw is returned, flagged "
                     "fallback (0: none)")
          ->capture_default_str();
      app.add_option("--split", tree.split, "splitting strategy (--list)")->capture_default_str();
      app.add_option("--estimator", tree.estimator,
                     "mass estimator (--list; default by dimension)");
      app.add_option("--bounder", tree.bounder, "bounding method (--list)")->capture_default_str();
      app.add_option("--sampler", s.walk.sampler,
                     "truncated sampler of the walk's terminal nodes (--list; default by "
                     "dimension)");
      app.add_option("--opportunistic", o->opportunistic,
                     "opportunistic draws per visited node (-1: defaults)")
          ->capture_default_str();
      app.add_option("--law", o->law,
                     "walk: algorithm1 (the paper's) | exact-trials | bound-trials (exact "
                     "censoring on any tree; --list)")
          ->capture_default_str();
      app.add_option("--node-budget", tree.node_budget, "nodes in the tree at most")
          ->capture_default_str();
      app.add_option("--max-proposals", s.max_proposals, "rejection: proposals per action")
          ->capture_default_str();
      app.add_option("--auto-rejection-draws", s.auto_rejection_draws,
                     "auto: rejection draws before the tree (-2: rejection and tree stages by "
                     "counted work, reproducible; -1: k chosen online from measured time, not "
                     "reproducible; K >= 0: K draws, then the tree)")
          ->capture_default_str();
      app.add_flag("--fresh", o->fresh,
                   "draw each of the --count actions on a new tree with its own streams");
      app.add_option("--projection", o->projection, "linear: largest-multiplier | qp")
          ->capture_default_str();
      app.add_flag("--list,--list-splits", o->list,
                   "print the names of modes, splitting strategies, estimators, bounders");
      return [o] { return run(*o); };
    }}};

}  // namespace
}  // namespace constellation::app
