// studies/arrangement.cpp: binomial prefix sums and the layer-wise arrangement bound against
// hand-computed values (Zaslavsky's count for one layer, the product for several), the log-space
// forms against the exact ones, and the JSON helpers' limits.
#include "constellation/studies/arrangement.hpp"

#include <catch2/catch.hpp>
#include <cmath>

using namespace constellation::studies;
using Catch::Matchers::WithinAbs;
using Catch::Matchers::WithinRel;

TEST_CASE("binomial prefix sums", "[arrangement]") {
  CHECK(binomial_prefix(4, 2) == 11.0);  // 1 + 4 + 6
  CHECK(binomial_prefix(3, 5) == 8.0);   // k > n: all 2^3 subsets
  CHECK(binomial_prefix(10, 0) == 1.0);
  CHECK_THAT(log10_binomial(10, 3), WithinRel(std::log10(120.0), 1e-13));
  CHECK(std::isinf(log10_binomial(3, 4)));
  CHECK_THAT(log10_binomial_prefix(4, 2), WithinRel(std::log10(11.0), 1e-13));
  // n = 512, k = 12 stays finite and matches the dominant term to within the prefix's factor.
  const double big = log10_binomial_prefix(512, 12);
  CHECK(std::isfinite(big));
  CHECK(big >= log10_binomial(512, 12));
  CHECK(big <= log10_binomial(512, 12) + std::log10(13.0));
}

TEST_CASE("arrangement bound: one layer and several", "[arrangement]") {
  // One layer of 4 neurons in d = 2: Σ_{i≤2} C(4, i) = 11 (the CLI test's value).
  CHECK(arrangement_bound(2, 1, 4) == 11.0);
  // Two layers of width 3 in d = 2: (1 + 3 + 3)² = 49; d = 4, width 2: (1 + 2 + 1)² = 16.
  CHECK(arrangement_bound(2, 2, 3) == 49.0);
  CHECK(arrangement_bound(4, 2, 2) == 16.0);
  // Never above 2^n: with d ≥ width every layer contributes 2^width.
  CHECK(arrangement_bound(8, 3, 4) == std::ldexp(1.0, 12));
  for (int d : {1, 2, 5})
    for (int depth : {1, 2, 3})
      for (int w : {1, 4, 9}) {
        CAPTURE(d, depth, w);
        CHECK_THAT(log10_arrangement_bound(d, depth, w),
                   WithinAbs(std::log10(arrangement_bound(d, depth, w)), 1e-12));
      }
}

TEST_CASE("bound as a time and the JSON helpers", "[arrangement]") {
  CHECK_THAT(log10_pow2(10), WithinRel(std::log10(1024.0), 1e-14));
  // 2^n t_dp + 2^(n−1) t_sc with n = 3, t_dp = 2, t_sc = 4: 16 + 16 = 32.
  CHECK_THAT(log10_bound_time(3, 2.0, 4.0), WithinRel(std::log10(32.0), 1e-14));
  CHECK(exact_count_json(16.0) == 16);
  CHECK(exact_count_json(std::ldexp(1.0, 60)).is_null());
  CHECK(pow10_json(400.0).is_null());
  CHECK_THAT(pow10_json(2.0).get<double>(), WithinRel(100.0, 1e-14));
}
