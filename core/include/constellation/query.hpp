// A censored-sampling query (docs/design.md §1): cost network, state, Gaussian policy over
// actions, root box, cost limit C, and optionally Dalal et al.'s linear cost model.
//
// JSON form (QUERY.json):
//   {"network": "path", "state": [...] (optional: the first inputs of the network),
//    "mean": [...], "covariance": [[...]] or "std": [...],
//    "lower": [...], "upper": [...] (root box; default mean ± 3.5 std per axis),
//    "limit": C, "linear_network": "path" (optional: state → (c, g_1..g_d))}
// Relative paths are relative to the query file.
#pragma once

#include <filesystem>
#include <memory>
#include <optional>

#include "constellation/gaussian.hpp"
#include "constellation/json_util.hpp"
#include "constellation/network.hpp"
#include "constellation/polytope.hpp"

namespace constellation {

// Default root box half-width in standard deviations (the authors' code used 3.5σ).
inline constexpr double kDefaultBoxStdDevs = 3.5;

struct Query {
  // The cost network conditioned on the state: a function of the action alone (input d).
  std::shared_ptr<const Network> cost;
  // The full network and the state it was conditioned on (kept for reports).
  std::shared_ptr<const Network> full_network;
  Eigen::VectorXd state;
  Gaussian policy;  // over actions, dimension d
  Box box;          // root box I
  double limit = 0.0;
  // Dalal et al. (2018) linear model: a network from the state to (c, g_1..g_d), if given.
  std::shared_ptr<const Network> linear_network;

  int dim() const { return policy.dim(); }
  // Checks every cross-dimension constraint; throws InvalidInput naming the field.
  void validate(const std::string& where = "query") const;
};

// Builds a query from parts (validating). `state` may be empty.
Query make_query(std::shared_ptr<const Network> network, Eigen::VectorXd state, Gaussian policy,
                 std::optional<Box> box, double limit,
                 std::shared_ptr<const Network> linear_network = nullptr);

// Parses QUERY.json; messages name the file and field.
Query load_query(const std::filesystem::path& path);
Query query_from_json(const json& j, const std::filesystem::path& base_dir,
                      const std::string& where);

}  // namespace constellation
