// The runtime-complexity study of the benchmark report (reports/REPORT.md, docs/design.md §8;
// run by `constellation study-complexity`). For seeded random ReLU networks with d action
// inputs, L hidden layers and n hidden neurons in all, it measures, as JSON records:
//
//   unit_costs   the two terms of the seed paper's worst-case bound (unit_costs.hpp);
//   walk         per safe mass p (C = the Monte Carlo p-quantile of f under N on I,
//                limit_for_safe_mass with QuantileRule::kCeilRank): the work of the first action
//                on a fresh tree (what a training loop pays when every step brings a new state)
//                and the mean work of the next K − 1 actions on the same, persistent tree
//                (amortised), as counters (DeepPoly calls, mass calls, LP calls, nodes, draws)
//                and wall time, beside the bound's 2^n and 2^(n−1) call counts; with the paper's
//                opportunistic draws and without them (the pure tree walk);
//   exact        the size of the tree that resolves every mixed region (mode `exact`), with a
//                node budget and a deadline: where it stops is reported, not hidden;
//   enumeration  the number of leaves (activation regions inside I) of the fully built tree
//                (limit +∞), beside 2^n and the hyperplane-arrangement bound (arrangement.hpp).
//
// Networks: random_network({d, w, …, w, 1}, seed) (network.hpp: He-scaled Gaussian weights),
// w = max(1, round(n / L)), so the realised n = L·w is reported. Policy N(0, I_d), root box
// ±3.5σ (the default). Seeds derive from the study seed, d, L, n and the network index, so a
// record is reproducible alone. Every series (d, L, p, variant) stops growing n once an action
// reaches the time limit (a flagged fallback) or a first action exceeds series_stop_ms; the stop
// is a record of its own ("stops"), so the report can say where measurement ended.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "constellation/json_util.hpp"

namespace constellation::studies {

struct ComplexityStudyOptions {
  std::vector<int> dims = {2, 4, 8, 12};
  std::vector<int> depths = {1, 2, 3};
  std::vector<int> neurons = {4, 8, 16, 32, 64, 128, 256, 512};
  std::vector<double> safe_masses = {0.5, 1e-2, 1e-4};
  int networks = 1;  // independent networks per (d, L, n)
  int actions = 8;   // actions per tree: the first on a fresh tree, then K − 1 amortised
  std::vector<int> opportunistic = {-1, 0};  // −1: the walk's defaults; 0: none
  // The walk's law (walk_sampler.hpp, WalkLaw): "algorithm1" (the seed paper's, weights from
  // the tree's mass estimates) or an exact law at every tree state ("bound-trials",
  // "exact-trials"); bound-trials needs a saddle point per node instead of a 20 000-sample
  // tilting mass, which is what auto's tree runs.
  std::string law = "algorithm1";
  double time_limit_ms = 500.0;          // per action (the paper's Monte Carlo variant)
  double series_stop_ms = 2000.0;        // a first action slower than this ends the series
  std::int64_t quantile_draws = 100000;  // Monte Carlo draws for the limit C
  std::int64_t node_budget = 2'000'000;  // walk trees
  bool run_walk = true;
  // exact (resolve)
  bool run_exact = true;
  std::int64_t exact_budget = 20000;
  double exact_time_limit_ms = 3000.0;
  // enumeration
  bool run_enumeration = true;
  std::vector<int> enumerate_neurons = {2, 4, 6, 8, 10, 12, 16, 20, 24, 32, 48, 64, 96, 128};
  std::int64_t enumerate_budget = 20000;
  double enumerate_time_limit_ms = 3000.0;
  // Masses do not change the leaves (emptiness is decided by LP): in d > 2 plain Monte Carlo
  // with few samples keeps enumeration cheap; d ≤ 2 uses the exact estimators.
  std::string enumerate_estimator = "auto";
  std::int64_t enumerate_samples = 256;
  int unit_cost_min_reps = 5;
  double unit_cost_min_us = 2000.0;
  std::string split = "widest-bound";
  std::string bounder = "deeppoly";
  std::string estimator;  // the trees' mass estimator; empty: the constellation's default
  std::uint64_t seed = 1;
  // Progress lines ("[study-complexity   12.3 s] …"), none when empty.
  std::function<void(const std::string&)> progress;

  // Empty when valid, else the message naming the command-line option.
  std::string validate() const;
  // The options as the report's "config" record.
  json to_json() const;
};

struct ComplexityStudyResult {
  json unit_costs = json::array();
  json walk = json::array();
  json exact = json::array();
  json enumeration = json::array();
  json stops = json::array();  // where a series stopped growing n, and why
  double wall_seconds = 0.0;
};

// Runs the parts the options enable (enumeration first, then walk and exact). InvalidInput for
// invalid options or names (split, bounder, estimator), before any measurement.
ComplexityStudyResult run_complexity_study(const ComplexityStudyOptions& options);

}  // namespace constellation::studies
