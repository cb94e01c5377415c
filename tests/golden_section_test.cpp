// golden_section_maximum: the maximiser of concave functions with a known mode, one-sided and
// a −∞ side, both stopping rules, and agreement with the bracket it was given.
#include "constellation/golden_section.hpp"

#include <catch2/catch.hpp>
#include <cmath>
#include <limits>

using namespace constellation;
using Catch::Matchers::WithinAbs;

TEST_CASE("golden section finds the mode of a concave function", "[golden_section]") {
  const auto f = [](double x) { return -(x - 1.25) * (x - 1.25); };
  const GoldenSectionResult r = golden_section_maximum(f, -60.0, 60.0);
  // At the maximum f is flat to second order: x is accurate to about √ε relative.
  CHECK_THAT(r.x, WithinAbs(1.25, 1e-7));
  CHECK_THAT(r.value, WithinAbs(0.0, 1e-14));
  CHECK(r.iterations > 0);
  CHECK(r.iterations <= 200);
}

TEST_CASE("golden section: a mode at the edge of the bracket", "[golden_section]") {
  // Increasing on [0, 3]: the maximiser is hi.
  const GoldenSectionResult r =
      golden_section_maximum([](double x) { return std::log(x); }, 0.0, 3.0);
  CHECK_THAT(r.x, WithinAbs(3.0, 1e-11));
}

TEST_CASE("golden section: −∞ beyond the support on one side", "[golden_section]") {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  // log of a density supported on [2, 4] with mode 3, searched over [2.5, 40].
  const auto f = [&](double x) {
    return x <= 2.0 || x >= 4.0 ? -kInf : std::log(x - 2.0) + std::log(4.0 - x);
  };
  const GoldenSectionResult r = golden_section_maximum(f, 2.5, 40.0);
  CHECK_THAT(r.x, WithinAbs(3.0, 1e-6));
}

TEST_CASE("golden section: the stopping rules", "[golden_section]") {
  const auto f = [](double x) { return -std::abs(x - 0.3); };
  // An absolute width of 1e-3 from a bracket of width 120: ⌈log(1.2e5)/log(1/0.618)⌉ = 25 steps.
  const GoldenSectionResult coarse = golden_section_maximum(
      f, -60.0, 60.0, {.max_iterations = 300, .width_tolerance = 1e-3, .relative_width = false});
  CHECK(coarse.iterations == 25);
  CHECK_THAT(coarse.x, WithinAbs(0.3, 1e-3));
  // The iteration cap wins over the width.
  const GoldenSectionResult capped = golden_section_maximum(f, -60.0, 60.0, {.max_iterations = 5});
  CHECK(capped.iterations == 5);
}
