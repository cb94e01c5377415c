#include "constellation/safe_mass_limit.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "constellation/error.hpp"

namespace constellation {

double limit_for_safe_mass(const std::vector<double>& sorted_costs, double p, QuantileRule rule) {
  if (sorted_costs.empty()) throw InvalidInput("limit_for_safe_mass: no costs");
  if (!(p >= 0.0 && p <= 1.0))
    throw InvalidInput(fmt::format("limit_for_safe_mass: safe mass {} outside [0, 1]", p));
  const std::size_t m = sorted_costs.size();
  std::size_t index = 0;
  switch (rule) {
    case QuantileRule::kFloorIndex:
      index = std::min(m - 1, static_cast<std::size_t>(p * static_cast<double>(m)));
      break;
    case QuantileRule::kCeilRank: {
      const auto M = static_cast<std::int64_t>(m);
      const std::int64_t k = std::clamp<std::int64_t>(
          static_cast<std::int64_t>(std::ceil(p * static_cast<double>(M))), 1, M);
      index = static_cast<std::size_t>(k - 1);
      break;
    }
    case QuantileRule::kFloorRange:
      index = static_cast<std::size_t>(p * static_cast<double>(m - 1));
      break;
  }
  return sorted_costs[index];
}

double empirical_safe_mass(const std::vector<double>& sorted_costs, double limit) {
  const auto it = std::upper_bound(sorted_costs.begin(), sorted_costs.end(), limit);
  return static_cast<double>(it - sorted_costs.begin()) / static_cast<double>(sorted_costs.size());
}

}  // namespace constellation
