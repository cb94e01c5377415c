#include "constellation/query.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <system_error>
#include <utility>

#include "constellation/error.hpp"
#include "constellation/network_io.hpp"
#include "constellation/normal.hpp"

namespace constellation {
namespace {

// Fields a QUERY.json may hold; anything else is a typo worth reporting (e.g. "stds").
// Keys starting with '_' and the descriptive keys are free-form annotations.
bool is_known_field(const std::string& key) {
  static const char* const kFields[] = {"network",     "state",  "mean",  "covariance",     "std",
                                        "lower",       "upper",  "limit", "linear_network", "name",
                                        "description", "comment"};
  if (!key.empty() && key.front() == '_') return true;
  return std::any_of(std::begin(kFields), std::end(kFields),
                     [&](const char* f) { return key == f; });
}

// log of an upper bound of N(I): the box lies inside each of its coordinate slabs, so N(I) is at
// most the smallest marginal slab mass; for a diagonal covariance the coordinates are
// independent and N(I) is exactly their product. Used only to reject boxes that hold no mass
// representable in double precision.
double log_box_mass_upper_bound(const Gaussian& g, const Box& box) {
  const Eigen::VectorXd sd = g.std_devs();
  const Eigen::MatrixXd& cov = g.covariance();
  const bool diagonal =
      (cov - Eigen::MatrixXd(cov.diagonal().asDiagonal())).cwiseAbs().maxCoeff() == 0.0;
  double min_log = 0.0;
  double sum_log = 0.0;
  for (int i = 0; i < g.dim(); ++i) {
    const double a = (box.lower[i] - g.mean()[i]) / sd[i];
    const double b = (box.upper[i] - g.mean()[i]) / sd[i];
    const double lp = log_normal_interval(a, b);
    min_log = std::min(min_log, lp);
    sum_log += lp;
  }
  return diagonal ? sum_log : min_log;
}

Box default_box(const Gaussian& g) {
  // docs/design.md §1: default root box μ ± 3.5σ per axis.
  const Eigen::VectorXd sd = g.std_devs();
  return Box{g.mean() - kDefaultBoxStdDevs * sd, g.mean() + kDefaultBoxStdDevs * sd};
}

// Every check that does not need the conditioned network, so that size errors are reported
// against the state and the box before conditioning is attempted.
void validate_parts(const Query& q, const std::string& where) {
  const auto& full_network = q.full_network;
  const auto& policy = q.policy;
  const auto& state = q.state;
  const auto& box = q.box;
  const auto& linear_network = q.linear_network;
  const double limit = q.limit;
  if (!full_network) throw InvalidInput(fmt::format("{}: network: missing", where));
  const int d = policy.dim();
  if (d == 0) throw InvalidInput(fmt::format("{}: mean: empty (no action dimension)", where));
  if (policy.is_degenerate())
    throw InvalidInput(
        fmt::format("{}: covariance: singular (rank {} < {})", where, policy.rank(), d));
  if (std::isnan(limit)) throw InvalidInput(fmt::format("{}: limit: is NaN", where));
  if (!std::isfinite(limit))
    throw InvalidInput(fmt::format("{}: limit: must be a finite number, got {}", where, limit));
  if (full_network->output_size() < 1)
    throw InvalidInput(fmt::format("{}: network: has no output", where));
  const int n_in = full_network->input_size();
  const int s = static_cast<int>(state.size());
  if (s + d != n_in) {
    if (s == 0)
      throw InvalidInput(fmt::format(
          "{}: state: missing, but the network takes {} inputs and the policy has {} actions "
          "(mean size), so a state of size {} is needed",
          where, n_in, d, n_in - d));
    throw InvalidInput(fmt::format(
        "{}: state: has size {}, but the network takes {} inputs and the policy has {} actions "
        "(mean size), so the state must have size {}",
        where, s, n_in, d, n_in - d));
  }
  for (int i = 0; i < s; ++i)
    if (!std::isfinite(state[i]))
      throw InvalidInput(fmt::format("{}: state[{}]: is not finite", where, i));
  // Root box.
  if (box.lower.size() != d || box.upper.size() != d)
    throw InvalidInput(
        fmt::format("{}: lower/upper: the box has sizes {} and {}, but the policy has {} actions",
                    where, box.lower.size(), box.upper.size(), d));
  for (int i = 0; i < d; ++i) {
    if (!std::isfinite(box.lower[i]))
      throw InvalidInput(fmt::format("{}: lower[{}]: is not finite", where, i));
    if (!std::isfinite(box.upper[i]))
      throw InvalidInput(fmt::format("{}: upper[{}]: is not finite", where, i));
    if (!(box.lower[i] < box.upper[i]))
      throw InvalidInput(fmt::format(
          "{}: lower/upper: the box is inverted or empty at index {}: lower[{}] = {} is not "
          "below upper[{}] = {}",
          where, i, i, box.lower[i], i, box.upper[i]));
  }
  const double log_mass_bound = log_box_mass_upper_bound(policy, box);
  if (!(log_mass_bound >= std::log(std::numeric_limits<double>::min())))
    throw InvalidInput(fmt::format(
        "{}: lower/upper: the box contains no mass under the policy (log N(box) <= {:.6g}, "
        "below the smallest positive double); move the box towards the mean or widen it",
        where, log_mass_bound));
  if (linear_network) {
    if (s == 0)
      throw InvalidInput(fmt::format(
          "{}: linear_network: needs a state (it maps the state to (c, g_1..g_d))", where));
    if (linear_network->input_size() != s)
      throw InvalidInput(
          fmt::format("{}: linear_network: takes {} inputs, but the state has size {}", where,
                      linear_network->input_size(), s));
    if (linear_network->output_size() != d + 1)
      throw InvalidInput(
          fmt::format("{}: linear_network: has {} outputs, but must have d + 1 = {} (c, g_1..g_{})",
                      where, linear_network->output_size(), d + 1, d));
  }
}

// Conditions the full network on the state (docs/design.md §1: the state folds into b_0).
void condition(Query& q) {
  q.cost = q.state.size() > 0
               ? std::make_shared<const Network>(q.full_network->condition_on_state(q.state))
               : q.full_network;
}

}  // namespace

void Query::validate(const std::string& where) const {
  validate_parts(*this, where);
  if (!cost) throw InvalidInput(fmt::format("{}: network: conditioned network missing", where));
  if (cost->input_size() != dim())
    throw InvalidInput(fmt::format("{}: network: conditioned network takes {} inputs, expected {}",
                                   where, cost->input_size(), dim()));
}

Query make_query(std::shared_ptr<const Network> network, Eigen::VectorXd state, Gaussian policy,
                 std::optional<Box> box, double limit,
                 std::shared_ptr<const Network> linear_network) {
  if (!network) throw InvalidInput("query: network: missing");
  Query q;
  q.full_network = network;
  q.state = std::move(state);
  q.policy = std::move(policy);
  q.limit = limit;
  q.linear_network = std::move(linear_network);
  q.box = box ? *box : default_box(q.policy);
  validate_parts(q, "query");
  condition(q);
  q.validate();
  return q;
}

Query query_from_json(const json& j, const std::filesystem::path& base_dir,
                      const std::string& where) {
  if (!j.is_object()) throw InvalidInput(fmt::format("{}: expected a JSON object", where));
  for (const auto& [key, value] : j.items())
    if (!is_known_field(key))
      throw InvalidInput(fmt::format(
          "{}: unknown field '{}' (known: network, state, mean, covariance, std, lower, upper, "
          "limit, linear_network)",
          where, key));

  auto resolve = [&](const std::string& field) {
    const json& v = require_field(j, field, where);
    if (!v.is_string() || v.get<std::string>().empty())
      throw InvalidInput(fmt::format("{}: {}: expected a file path string", where, field));
    std::filesystem::path p = v.get<std::string>();
    if (p.is_relative()) p = base_dir / p;
    // The non-throwing overload: a path the system cannot even look up (a component longer than
    // NAME_MAX, a fuzz finding) made exists() throw std::filesystem::filesystem_error.
    std::error_code ec;
    if (!std::filesystem::exists(p, ec)) {
      if (ec)
        throw InvalidInput(fmt::format("{}: {}: network file '{}' cannot be looked up: {}", where,
                                       field, p.string(), ec.message()));
      throw InvalidInput(
          fmt::format("{}: {}: network file '{}' does not exist", where, field, p.string()));
    }
    return p;
  };

  auto network = std::make_shared<const Network>(load_network(resolve("network")));
  std::shared_ptr<const Network> linear;
  if (j.contains("linear_network"))
    linear = std::make_shared<const Network>(load_network(resolve("linear_network")));

  Eigen::VectorXd state;
  if (j.contains("state") && !j["state"].is_null())
    state = vector_from_json(j["state"], where + ": state");

  const Eigen::VectorXd mean = vector_from_json(require_field(j, "mean", where), where + ": mean");
  const bool has_cov = j.contains("covariance");
  const bool has_std = j.contains("std");
  if (has_cov && has_std)
    throw InvalidInput(
        fmt::format("{}: covariance/std: give one of 'covariance' and 'std', not both", where));
  if (!has_cov && !has_std)
    throw InvalidInput(
        fmt::format("{}: covariance/std: missing: give 'covariance' or 'std'", where));
  Gaussian policy;
  if (has_std) {
    const Eigen::VectorXd sd = vector_from_json(j["std"], where + ": std");
    policy = Gaussian::from_std(mean, sd, where + ": std");
  } else {
    const Eigen::MatrixXd cov =
        matrix_from_json(j["covariance"], where + ": covariance", static_cast<int>(mean.size()));
    if (cov.rows() != mean.size())
      throw InvalidInput(fmt::format("{}: covariance: has {} rows, but mean has size {}", where,
                                     cov.rows(), mean.size()));
    policy = Gaussian(mean, cov, /*allow_semidefinite=*/false, where + ": covariance");
  }

  std::optional<Box> box;
  const bool has_lower = j.contains("lower");
  const bool has_upper = j.contains("upper");
  if (has_lower != has_upper)
    throw InvalidInput(fmt::format("{}: {}: missing (give both 'lower' and 'upper', or neither)",
                                   where, has_lower ? "upper" : "lower"));
  if (has_lower) {
    Box b;
    b.lower = vector_from_json(j["lower"], where + ": lower");
    b.upper = vector_from_json(j["upper"], where + ": upper");
    if (b.lower.size() != mean.size())
      throw InvalidInput(fmt::format("{}: lower: has size {}, but mean has size {}", where,
                                     b.lower.size(), mean.size()));
    if (b.upper.size() != mean.size())
      throw InvalidInput(fmt::format("{}: upper: has size {}, but mean has size {}", where,
                                     b.upper.size(), mean.size()));
    box = std::move(b);
  }

  const json& lim = require_field(j, "limit", where);
  const double limit = number_from_json(lim, where + ": limit", /*allow_nonfinite=*/true);
  if (std::isnan(limit)) throw InvalidInput(fmt::format("{}: limit: is NaN", where));

  // Cross-field checks with the file name in every message.
  Query q;
  q.full_network = network;
  q.state = std::move(state);
  q.policy = std::move(policy);
  q.limit = limit;
  q.linear_network = std::move(linear);
  q.box = box ? *box : default_box(q.policy);
  validate_parts(q, where);
  condition(q);
  q.validate(where);
  return q;
}

Query load_query(const std::filesystem::path& path) {
  const json j = read_json_file(path);
  const std::filesystem::path base =
      path.has_parent_path() ? path.parent_path() : std::filesystem::path(".");
  return query_from_json(j, base, path.string());
}

}  // namespace constellation
