// Case families of the verification study (docs/design.md §6): every case is a query — a cost
// network conditioned on a state, a Gaussian policy, a root box and a cost limit — generated
// deterministically from the study seed and the case index, so that any shard can rebuild any
// case without the others.
//
// Families: random ReLU networks (depths 1–3, widths 2–64, weight scales 0.5–2, with and
// without a state part), the shipped networks of datasets/networks/, Gaussians diagonal or
// correlated, default or shrunken root boxes, limits chosen to hit target safe masses 0.9 down
// to 1e-6 (and "completeness" limits just below / above the network's minimum over the box),
// input dimensions 1, 2, 3, 5, 12. A case is *enumerable* when all of its leaves can be built:
// those get the leaf-probability and exact-law checks.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "constellation/gaussian.hpp"
#include "constellation/json_util.hpp"
#include "constellation/network.hpp"
#include "constellation/polytope.hpp"
#include "constellation/query.hpp"

namespace constellation::verify {

enum class Tier { kQuick, kFull };
std::string_view to_string(Tier t);
Tier tier_from_string(std::string_view name);  // "quick" | "full"; InvalidInput otherwise

// How the limit C of a case is chosen.
enum class LimitRule {
  kTargetMass,    // C such that P(f(x) ≤ C | x ~ N on I) ≈ target_safe_mass
  kBelowMinimum,  // C = min_I f − margin: no safe action exists
  kAboveMinimum,  // C = min_I f + margin: a tiny safe set exists
};
std::string_view to_string(LimitRule r);

struct CaseSpec {
  int index = 0;
  std::string id;      // e.g. "q03-rand-d2-w8x8-s1.0-corr-t1e-04"
  std::string family;  // "random" | "dataset"
  // random family: layer sizes of the full network (state inputs first), weight scale, seed.
  std::vector<int> sizes;
  double weight_scale = 1.0;
  std::uint64_t network_seed = 0;
  std::string dataset;  // dataset family: path relative to the source directory
  int state_dim = 0;    // inputs of the full network that are state (conditioned away)
  int dim = 0;          // action dimension d
  bool correlated = false;
  bool shrunken_box = false;  // root box narrower than μ ± 3.5σ (N(I) < 1)
  LimitRule limit_rule = LimitRule::kTargetMass;
  double target_safe_mass = 0.5;
  bool enumerable = false;
  std::uint64_t seed = 0;  // keys every random stream of the case

  json to_json() const;
};

// The cases of a tier, in index order (shards take index % N == i).
std::vector<CaseSpec> generate_cases(Tier tier, std::uint64_t seed);

// The query of a case, before its limit is chosen: network, state, Gaussian and box.
struct CaseProblem {
  std::shared_ptr<const Network> full_network;
  std::shared_ptr<const Network> cost;  // conditioned on the state
  Eigen::VectorXd state;
  Gaussian policy;
  Box box;
};
// Builds the case's problem. `source_dir` resolves dataset paths.
CaseProblem build_problem(const CaseSpec& spec, const std::filesystem::path& source_dir);

// The network's affine map on the activation region of `pattern` (one char per hidden neuron,
// '1' active): f(x) = gradient · x + offset for output `output`, exact there.
struct AffineMap {
  Eigen::VectorXd gradient;
  double offset = 0.0;
};
AffineMap affine_on_pattern(const Network& net, const std::string& pattern, int output = 0);

// Global index of neuron `neuron` of dense layer `layer` in the pattern strings.
int pattern_index(const Network& net, int layer, int neuron);

}  // namespace constellation::verify
