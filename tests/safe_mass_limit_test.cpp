// limit_for_safe_mass: the three quantile rules on a sample whose order statistics are known,
// their agreement to one order statistic, the empirical safe mass they reach, and bad input.
#include "constellation/safe_mass_limit.hpp"

#include <catch2/catch.hpp>
#include <cmath>
#include <numeric>

#include "constellation/error.hpp"

using namespace constellation;

namespace {
// Costs 0, 1, …, M − 1: the value of an order statistic is its index.
std::vector<double> ramp(int m) {
  std::vector<double> v(static_cast<std::size_t>(m));
  std::iota(v.begin(), v.end(), 0.0);
  return v;
}
}  // namespace

TEST_CASE("the three quantile rules pick the documented order statistic", "[safe_mass_limit]") {
  const std::vector<double> c = ramp(10);
  // p M = 3 exactly: ⌊3⌋ = 3, ⌈3⌉ − 1 = 2, ⌊0.3 · 9⌋ = 2.
  CHECK(limit_for_safe_mass(c, 0.3, QuantileRule::kFloorIndex) == 3.0);
  CHECK(limit_for_safe_mass(c, 0.3, QuantileRule::kCeilRank) == 2.0);
  CHECK(limit_for_safe_mass(c, 0.3, QuantileRule::kFloorRange) == 2.0);
  // p M = 2.5: ⌊2.5⌋ = 2, ⌈2.5⌉ − 1 = 2, ⌊0.25 · 9⌋ = 2.
  CHECK(limit_for_safe_mass(c, 0.25, QuantileRule::kFloorIndex) == 2.0);
  CHECK(limit_for_safe_mass(c, 0.25, QuantileRule::kCeilRank) == 2.0);
  // The ends are clamped into the sample.
  CHECK(limit_for_safe_mass(c, 1.0, QuantileRule::kFloorIndex) == 9.0);
  CHECK(limit_for_safe_mass(c, 1.0, QuantileRule::kCeilRank) == 9.0);
  CHECK(limit_for_safe_mass(c, 1.0, QuantileRule::kFloorRange) == 9.0);
  CHECK(limit_for_safe_mass(c, 0.0, QuantileRule::kCeilRank) == 0.0);
  CHECK(limit_for_safe_mass(c, 0.0, QuantileRule::kFloorIndex) == 0.0);
}

TEST_CASE("kCeilRank is the smallest limit whose empirical safe mass reaches p",
          "[safe_mass_limit]") {
  const std::vector<double> c = ramp(1000);
  for (double p : {0.0015, 0.0123, 0.3004, 0.5557, 0.9985}) {
    const double C = limit_for_safe_mass(c, p, QuantileRule::kCeilRank);
    CHECK(empirical_safe_mass(c, C) >= p - 1e-15);
    CHECK(empirical_safe_mass(c, C - 1.0) < p);
    // The rules differ by at most one order statistic.
    CHECK(std::abs(limit_for_safe_mass(c, p, QuantileRule::kFloorIndex) - C) <= 1.0);
    CHECK(std::abs(limit_for_safe_mass(c, p, QuantileRule::kFloorRange) - C) <= 1.0);
  }
}

TEST_CASE("limit_for_safe_mass refuses an empty sample and p outside [0, 1]", "[safe_mass_limit]") {
  CHECK_THROWS_AS(limit_for_safe_mass({}, 0.5, QuantileRule::kFloorIndex), InvalidInput);
  CHECK_THROWS_AS(limit_for_safe_mass(ramp(3), 1.5, QuantileRule::kCeilRank), InvalidInput);
  CHECK_THROWS_AS(limit_for_safe_mass(ramp(3), std::nan(""), QuantileRule::kFloorRange),
                  InvalidInput);
  CHECK(empirical_safe_mass(ramp(4), 1.5) == 0.5);
}
