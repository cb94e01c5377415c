#include "constellation/adaptive_quadrature.hpp"

#include <catch2/catch.hpp>
#include <cmath>
#include <numbers>
#include <vector>

#include "constellation/error.hpp"

using namespace constellation;
using Catch::Matchers::Contains;
using Catch::Matchers::WithinRel;

TEST_CASE("gauss_kronrod_21: exact for polynomials of degree ≤ 31, scaled error", "[quadrature]") {
  // ∫_a^b x^31 dx with a = 0.3, b = 1.7.
  const double a = 0.3, b = 1.7;
  const QuadratureResult r = gauss_kronrod_21([](double x) { return std::pow(x, 31); }, a, b);
  const double exact = (std::pow(b, 32) - std::pow(a, 32)) / 32.0;
  CHECK_THAT(r.value, WithinRel(exact, 1e-14));
  CHECK(r.evaluations == 21);
  // The error estimate is |K21 − G10| in the interval's own scale: the same integrand on a
  // 1000× narrower interval has a 1000× smaller integral and error estimate, not the same one.
  const QuadratureResult wide = gauss_kronrod_21([](double x) { return std::exp(-x * x); }, 0, 4);
  const QuadratureResult narrow =
      gauss_kronrod_21([](double x) { return std::exp(-x * x * 1e6); }, 0, 4e-3);
  CHECK_THAT(narrow.value, WithinRel(wide.value * 1e-3, 1e-12));
  CHECK_THAT(narrow.error, WithinRel(wide.error * 1e-3, 1e-6));
}

TEST_CASE("integrate_adaptive: a narrow interval converges in one rule", "[quadrature]") {
  // Boost 1.74's recursive driver compares the unscaled error with the scaled tolerance and
  // bisects such an interval to its depth limit (2^depth × 21 evaluations).
  for (double width : {1e-2, 1e-4, 1e-6, 1e-9}) {
    CAPTURE(width);
    const double a = 2.4, b = 2.4 + width;
    const QuadratureResult r = integrate_adaptive([](double x) { return std::exp(x); }, a, b,
                                                  {.relative_tolerance = 1e-11});
    CHECK(r.status == QuadratureStatus::kConverged);
    CHECK(r.evaluations == 21);
    CHECK_THAT(r.value, WithinRel(std::exp(a) * std::expm1(b - a), 1e-13));
  }
}

TEST_CASE("integrate_adaptive: kinks and jumps converge, the error bound holds", "[quadrature]") {
  struct Case {
    const char* name;
    double (*f)(double);
    double a, b, exact;
  };
  const Case cases[] = {
      {"|x - 1/3|", [](double x) { return std::abs(x - 1.0 / 3.0); }, 0, 1, 5.0 / 18.0},
      {"sqrt(x)", [](double x) { return std::sqrt(x); }, 0, 1, 2.0 / 3.0},
      {"step at 0.3", [](double x) { return x < 0.3 ? 1.0 : 0.0; }, 0, 1, 0.3},
      {"log(x)", [](double x) { return x > 0 ? std::log(x) : 0.0; }, 0, 1, -1.0},
      {"gaussian", [](double x) { return std::exp(-0.5 * x * x); }, -40, 40,
       std::sqrt(2.0 * std::numbers::pi)},
      {"cos(50x)", [](double x) { return std::cos(50.0 * x); }, 0, 1, std::sin(50.0) / 50.0},
  };
  for (const Case& c : cases) {
    CAPTURE(c.name);
    const QuadratureResult r =
        integrate_adaptive(c.f, c.a, c.b, {.relative_tolerance = 1e-10, .max_intervals = 2000});
    CAPTURE(r.value, r.error, r.evaluations, r.intervals);
    CHECK(r.status == QuadratureStatus::kConverged);
    CHECK(std::abs(r.value - c.exact) <= r.error);
    CHECK(r.error <= 1e-10 * std::abs(r.value));
  }
}

TEST_CASE("integrate_adaptive: breaks, budget and rounding floor", "[quadrature]") {
  auto step = [](double x) { return x < 0.3 ? 1.0 : 2.0; };
  // A break at the jump: one rule per piece, exact.
  const std::vector<double> breaks{0.0, 0.3, 0.3, 1.0};  // the zero-width piece is skipped
  const QuadratureResult at_break = integrate_adaptive(step, breaks);
  CHECK(at_break.intervals == 2);
  CHECK(at_break.evaluations == 42);
  CHECK_THAT(at_break.value, WithinRel(1.7, 1e-15));
  // The budget stops the work and says so; the error still bounds the truth.
  const QuadratureResult capped =
      integrate_adaptive(step, 0.0, 1.0, {.relative_tolerance = 1e-14, .max_intervals = 5});
  CHECK(capped.status == QuadratureStatus::kIntervalLimit);
  CHECK(capped.intervals == 5);
  CHECK(std::abs(capped.value - 1.7) <= capped.error);
  // A rounding-limited request (relative 0) cannot converge, and stops at the budget.
  const QuadratureResult noisy =
      integrate_adaptive([](double x) { return std::exp(x); }, 0.0, 1.0,
                         {.relative_tolerance = 0.0, .max_intervals = 50});
  CHECK(noisy.status == QuadratureStatus::kIntervalLimit);
  CHECK(noisy.error > 0.0);
  CHECK_THAT(noisy.value, WithinRel(std::numbers::e - 1.0, 1e-15));
}

TEST_CASE("integrate_adaptive: invalid input names what is wrong", "[quadrature]") {
  auto f = [](double x) { return x; };
  CHECK_THROWS_WITH(integrate_adaptive(f, 0, 1, {.relative_tolerance = -1}),
                    Contains("relative_tolerance must be finite and ≥ 0, got -1"));
  CHECK_THROWS_WITH(integrate_adaptive(f, 0, 1, {.absolute_tolerance = std::nan("")}),
                    Contains("absolute_tolerance"));
  CHECK_THROWS_WITH(integrate_adaptive(f, 0, 1, {.max_intervals = 0}),
                    Contains("max_intervals must be ≥ 1, got 0"));
  const std::vector<double> unsorted{0.0, 1.0, 0.5};
  CHECK_THROWS_WITH(integrate_adaptive(f, unsorted), Contains("breaks not sorted at 2"));
  const std::vector<double> one{0.0};
  CHECK_THROWS_WITH(integrate_adaptive(f, one), Contains("at least two break points, got 1"));
  CHECK_THROWS_WITH(integrate_adaptive(f, 0.0, INFINITY), Contains("break 1 is inf"));
  CHECK_THROWS_AS(integrate_adaptive(f, 0.0, 1.0, {.max_intervals = -3}), InvalidInput);
}
