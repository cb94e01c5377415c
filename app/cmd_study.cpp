// `constellation study-complexity [options] [--out FILE]`: the runtime-complexity study of the
// benchmark report (reports/REPORT.md). The study itself is the library constellation::studies
// (studies/include/constellation/studies/complexity_study.hpp documents every record); this file
// binds its options to the command line and writes the JSON.
#include <fmt/format.h>

#include <iostream>
#include <memory>
#include <string>

#include "command.hpp"
#include "constellation/error.hpp"
#include "constellation/studies/complexity_study.hpp"

namespace constellation::app {
namespace {

struct StudyCli {
  studies::ComplexityStudyOptions study;
  std::string out;
  bool quiet = false;
};

int run(StudyCli& c) {
  if (!c.quiet) c.study.progress = [](const std::string& line) { std::cerr << line << '\n'; };
  const studies::ComplexityStudyResult r = studies::run_complexity_study(c.study);
  json report = output_envelope("study-complexity", 1);
  report["seed"] = c.study.seed;
  report["config"] = c.study.to_json();
  report["unit_costs"] = r.unit_costs;
  report["walk"] = r.walk;
  report["exact"] = r.exact;
  report["enumeration"] = r.enumeration;
  report["stops"] = r.stops;
  report["wall_seconds"] = r.wall_seconds;
  if (c.out.empty()) {
    print_json(report);
  } else {
    write_json_file(c.out, report);
    if (c.study.progress) c.study.progress(fmt::format("[study-complexity] wrote {}", c.out));
  }
  return kExitOk;
}

const RegisterCommand kRegister{Command{
    "study-complexity",
    "runtime complexity of the constellation against the seed paper's 2^n bound (JSON)",
    [](CLI::App& app) -> std::function<int()> {
      auto c = std::make_shared<StudyCli>();
      studies::ComplexityStudyOptions* o = &c->study;
      app.add_option("--dims", o->dims, "action dimensions d")
          ->delimiter(',')
          ->capture_default_str();
      app.add_option("--depths", o->depths, "hidden layers L")
          ->delimiter(',')
          ->capture_default_str();
      app.add_option("--neurons", o->neurons, "hidden neurons n in all (width n / L)")
          ->delimiter(',')
          ->capture_default_str();
      app.add_option("--safe-masses", o->safe_masses,
                     "target safe masses p (C = Monte Carlo p-quantile of f)")
          ->delimiter(',')
          ->capture_default_str();
      app.add_option("--networks", o->networks, "random networks per architecture")
          ->capture_default_str();
      app.add_option("--actions", o->actions, "actions per tree (first + amortised)")
          ->capture_default_str();
      app.add_option("--opportunistic", o->opportunistic,
                     "walk variants: -1 the walk's default opportunistic draws, k >= 0 k per node")
          ->delimiter(',')
          ->capture_default_str();
      app.add_option("--law", o->law,
                     "the walk's law: algorithm1 (the paper's), bound-trials or exact-trials")
          ->capture_default_str();
      app.add_option("--time-limit-ms", o->time_limit_ms, "per-action time limit of the walk")
          ->capture_default_str();
      app.add_option("--series-stop-ms", o->series_stop_ms,
                     "a first action slower than this ends its series (larger n are skipped)")
          ->capture_default_str();
      app.add_option("--quantile-draws", o->quantile_draws, "Monte Carlo draws for the limit C")
          ->capture_default_str();
      app.add_option("--node-budget", o->node_budget, "node budget of the walk's trees")
          ->capture_default_str();
      app.add_option("--exact-budget", o->exact_budget, "node budget of the exact (resolved) tree")
          ->capture_default_str();
      app.add_option("--exact-time-limit-ms", o->exact_time_limit_ms, "deadline of one resolve")
          ->capture_default_str();
      app.add_option("--enumerate-neurons", o->enumerate_neurons, "n of the leaf enumeration")
          ->delimiter(',')
          ->capture_default_str();
      app.add_option("--enumerate-budget", o->enumerate_budget, "node budget of one enumeration")
          ->capture_default_str();
      app.add_option("--enumerate-time-limit-ms", o->enumerate_time_limit_ms,
                     "deadline of one enumeration")
          ->capture_default_str();
      app.add_option("--enumerate-estimator", o->enumerate_estimator,
                     "mass estimator of the enumeration (auto: exact for d <= 2, mc above)")
          ->capture_default_str();
      app.add_option("--enumerate-samples", o->enumerate_samples, "samples of its estimator")
          ->capture_default_str();
      app.add_option("--unit-cost-reps", o->unit_cost_min_reps, "repetitions of the unit timings")
          ->capture_default_str();
      app.add_option("--split", o->split, "splitting strategy")->capture_default_str();
      app.add_option("--bounder", o->bounder, "bounding method")->capture_default_str();
      app.add_option("--estimator", o->estimator,
                     "mass estimator of the trees (default: the constellation's, by dimension)");
      app.add_option("--seed", o->seed, "seed of networks and streams")->capture_default_str();
      app.add_flag("!--no-walk", o->run_walk, "skip the walk part");
      app.add_flag("!--no-exact", o->run_exact, "skip the exact part");
      app.add_flag("!--no-enumeration", o->run_enumeration, "skip the enumeration part");
      app.add_option("--out", c->out, "write the JSON here (default: stdout)");
      app.add_flag("--quiet", c->quiet, "no progress lines on stderr");
      return [c] { return run(*c); };
    }}};

}  // namespace
}  // namespace constellation::app
