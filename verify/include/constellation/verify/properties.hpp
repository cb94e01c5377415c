// The properties of the verification study (docs/design.md §6), run on one case.
//
// Every property is a set of statistical tests (a statistic and its p-value under the property;
// the study's verdict applies Holm's correction over every test of the run) and of hard checks
// (counts of violations of a deterministic statement; any violation fails the property):
//   leaf_probabilities  enumerable cases: each leaf's probability under the walk's weights (the
//                       product of its child probabilities) vs the frequency of its activation
//                       pattern among Monte Carlo draws from N on I: per-leaf z-scores with the
//                       estimator's own error (leaves with ≥ 100 expected draws), a chi-square
//                       over all leaves, the sum to 1, and no draw outside every leaf;
//   sampler_laws        exact and fully refined walk vs rejection (per-leaf chi-square of
//                       homogeneity, energy distance with a permutation p-value, per-coordinate
//                       two-sample KS); on enumerable cases also each walk's leaf frequencies vs
//                       the exact law π(ℓ) = N(ℓ ∩ S)/N(I ∩ S), and the frozen partly built walk
//                       vs the law it reports, q(ℓ) = Σ_t P_walk(t) N(ℓ ∩ S)/N(t ∩ S);
//   soundness           node bounds contain f at every sampled point of every node on its path,
//                       leaf bounds contain the exact LP range of the leaf's affine map, every
//                       returned non-fallback action has f ≤ C and lies in I;
//   completeness        "no safe action" exactly when min_I f > C (LP over the leaves), every
//                       sampled f ≥ that minimum, and an action whenever a Monte Carlo draw is
//                       safe;
//   estimator_accuracy  every mass estimator vs exact values on the polytopes the constellation
//                       builds (leaves, safe parts, frontier nodes): exact ones to 1e-8
//                       relative, randomised ones by z-tests with their reported errors, and the
//                       coverage of their error bars; d ≥ 5 pairwise between estimators;
//   reproducibility     Monte Carlo ground truth, batch sampling and the permutation test give
//                       bit-identical results with 1 and 2 OpenMP threads.
#pragma once

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "constellation/json_util.hpp"
#include "constellation/verify/case.hpp"
#include "constellation/verify/mutation.hpp"

namespace constellation::verify {

inline constexpr const char* kLeafProbabilities = "leaf_probabilities";
inline constexpr const char* kSamplerLaws = "sampler_laws";
inline constexpr const char* kSoundness = "soundness";
inline constexpr const char* kCompleteness = "completeness";
inline constexpr const char* kEstimatorAccuracy = "estimator_accuracy";
inline constexpr const char* kReproducibility = "reproducibility";
std::vector<std::string> property_names();

struct TestRecord {
  std::string property;
  std::string name;
  double statistic = 0.0;
  double p_value = 1.0;
  json details = json::object();
};

struct CheckRecord {
  std::string property;
  std::string name;
  std::int64_t checked = 0;
  std::int64_t violations = 0;
  json details = json::object();
};

// The sizes of a case's computations, by tier.
struct CaseBudget {
  std::int64_t mc_proposals = 1 << 20;  // ground-truth draws (leaf frequencies)
  std::int64_t limit_proposals = 1 << 18;
  std::int64_t rejection_cap = 1 << 23;  // proposals for rejection samples of π
  int sampler_draws = 1000;              // per sampler
  int energy_points = 600;
  int energy_permutations = 199;
  int bound_points = 4096;
  int estimator_polytopes = 8;
  std::int64_t estimator_samples = 20000;
  std::int64_t node_budget = 50000;  // at d ≤ 2; see node_budget_for
  // The tree's node budget in dimension d. A node costs one mass estimate: exact at d ≤ 2, a
  // tilting estimate of 2·10⁴ draws above (≈ 5 ms at d = 3, ≈ 20 ms at d = 5, ≈ 35 ms at
  // d = 12 on this machine), so the budget shrinks with d to bound a case's time; a tree that
  // does not resolve within it skips the exact-law checks with the reason recorded.
  std::int64_t node_budget_for(int d) const {
    return d <= 2   ? node_budget
           : d == 3 ? node_budget / 10
           : d <= 5 ? node_budget / 40
                    : node_budget / 400;
  }
  // The reproducibility check's walks (1 vs 2 threads) need identical outcomes, not resolved
  // trees: above d = 3 they get a small budget (a budget outcome compares as well as an action).
  std::int64_t repro_node_budget_for(int d) const {
    return d <= 2 ? node_budget : std::min<std::int64_t>(node_budget_for(d), 64);
  }
  // Estimator-accuracy polytopes per case: half above d = 2, where the references are adaptive
  // quadrature over slices (d = 3) or 2·10⁵-sample tilting estimates (d ≥ 5) and genz
  // integrates over d − 1 dimensions.
  std::int64_t estimator_polytopes_for(int d) const {
    return d <= 2 ? estimator_polytopes : std::max(1, estimator_polytopes / 2);
  }
  int freeze_after = 2;
  std::int64_t repro_proposals = 1 << 16;
};
CaseBudget budget_for(Tier tier);

struct RunContext {
  Tier tier = Tier::kQuick;
  std::uint64_t seed = 0;
  Mutation mutation = Mutation::kNone;
  std::filesystem::path source_dir;
  CaseBudget budget;
};

struct CaseRun {
  std::string status = "ok";  // "ok" or "error" (an exception: message)
  std::string message;
  json spec = json::object();  // the case, with the chosen limit
  std::vector<TestRecord> tests;
  std::vector<CheckRecord> checks;
  json measurements = json::object();
  json skipped = json::array();  // checks that did not apply, with the reason
  json timing_ms = json::object();
};

CaseRun run_case(const CaseSpec& spec, const RunContext& ctx);

json to_json(const CaseRun& r);
CaseRun case_run_from_json(const json& j);

}  // namespace constellation::verify
