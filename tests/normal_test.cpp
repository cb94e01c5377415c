// Tests of normal.cpp: log Φ against Boost.Math's long-double erfc and the Mills-ratio
// asymptotics (x = −40, −1e3, −1e10), log(Φ(b) − Φ(a)) in both tails and for narrow intervals
// against long-double references, quantile round trips, and the truncated sampler's law
// (Kolmogorov–Smirnov in every regime of Botev's trandn).
#include "constellation/normal.hpp"

#include <algorithm>
#include <boost/math/special_functions/erf.hpp>
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <vector>

#include "constellation/rng.hpp"

using namespace constellation;
using Catch::Matchers::WithinAbs;
using Catch::Matchers::WithinRel;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Φ(x) in long double (64-bit mantissa, exponent down to 1e-4951): a reference for log Φ and
// interval masses far below the smallest double.
long double cdf_ld(long double x) { return 0.5L * boost::math::erfc(-x / std::sqrt(2.0L)); }

double log_cdf_reference(double x) {
  // Upper half: log1p(−Φ(−x)) keeps the tiny log of a value near 1 accurate.
  if (x > 0) return static_cast<double>(std::log1p(-cdf_ld(-x)));
  return static_cast<double>(std::log(cdf_ld(x)));
}

// log(Φ(b) − Φ(a)) in long double, working in the tail the interval is in.
double log_interval_reference(double a, double b) {
  if (a > 0) return static_cast<double>(std::log(cdf_ld(-a) - cdf_ld(-b)));
  return static_cast<double>(std::log(cdf_ld(b) - cdf_ld(a)));
}

}  // namespace

TEST_CASE("log_normal_cdf agrees with Boost's long-double erfc", "[normal]") {
  for (double x = -150.0; x <= 8.0; x += 0.37) {
    CAPTURE(x);
    CHECK_THAT(log_normal_cdf(x), WithinRel(log_cdf_reference(x), 2e-15));
  }
  // Continuity across the switch to the asymptotic series at −30.
  CHECK_THAT(log_normal_cdf(-30.0 - 1e-12), WithinRel(log_cdf_reference(-30.0), 1e-13));
  CHECK_THAT(log_normal_cdf(-29.999999), WithinRel(log_cdf_reference(-29.999999), 2e-15));
  // Upper tail: log Φ(x) = log1p(−Φ(−x)) ≈ −Φ(−x), relative accuracy kept.
  CHECK_THAT(log_normal_cdf(10.0), WithinRel(-7.61985302416052606e-24, 1e-13));
  CHECK_THAT(log_normal_cdf(37.0), WithinRel(-5.72557122252458e-300, 1e-12));
  CHECK(log_normal_cdf(kInf) == 0.0);
  CHECK(log_normal_cdf(-kInf) == -kInf);
  CHECK(std::isnan(log_normal_cdf(std::numeric_limits<double>::quiet_NaN())));
}

TEST_CASE("log_normal_cdf far in the lower tail", "[normal]") {
  // x = −40: Φ = 3.655893540915e-350 (below the smallest double; long double holds it).
  CHECK_THAT(log_normal_cdf(-40.0), WithinRel(log_cdf_reference(-40.0), 1e-15));
  CHECK_THAT(log_normal_cdf(-40.0), WithinRel(std::log(3.655893540915e-350L), 1e-12));
  // x = −1e3: log Φ = −x²/2 − log(−x) − log √(2π) + log(1 − 1/x² + 3/x⁴ − …).
  const double x = -1e3;
  const double expected = -0.5 * x * x - std::log(-x) - 0.9189385332046727 +
                          std::log1p(-1.0 / (x * x) + 3.0 / (x * x * x * x));
  CHECK_THAT(log_normal_cdf(x), WithinRel(expected, 1e-15));
  // x = −1e10 (the header's example): ≈ −5e19, finite.
  CHECK_THAT(log_normal_cdf(-1e10), WithinRel(-5e19 - std::log(1e10) - 0.9189385332046727, 1e-15));
}

TEST_CASE("log_normal_interval has full relative accuracy in both tails", "[normal]") {
  struct Case {
    double a, b;
  };
  const std::vector<Case> cases = {{-1.0, 1.0},   {-3.0, 2.0},    {0.5, 2.5},    {5.0, 6.0},
                                   {10.0, 10.5},  {10.0, kInf},   {40.0, 41.0},  {40.0, kInf},
                                   {100.0, kInf}, {-kInf, -38.0}, {-12.0, -9.0}, {-60.0, -59.99},
                                   {-kInf, 0.0},  {-kInf, 3.0},   {-2.0, kInf},  {30.0, 30.5},
                                   {-1e-3, 5.0},  {-7.0, 1e-12},  {8.0, 9.0},    {37.5, 38.5}};
  for (const Case& c : cases) {
    CAPTURE(c.a, c.b);
    const double ref = log_interval_reference(c.a, c.b);
    CHECK_THAT(log_normal_interval(c.a, c.b), WithinRel(ref, 1e-14) || WithinAbs(ref, 1e-15));
    // Symmetry: the mass of [a, b] equals that of [−b, −a].
    CHECK_THAT(log_normal_interval(-c.b, -c.a),
               WithinRel(log_normal_interval(c.a, c.b), 1e-14) ||
                   WithinAbs(log_normal_interval(c.a, c.b), 1e-15));
  }
  CHECK(log_normal_interval(-kInf, kInf) == 0.0);
  CHECK(log_normal_interval(1.0, 1.0) == -kInf);
  CHECK(log_normal_interval(2.0, 1.0) == -kInf);
  // x = −1e3 on its own: Φ(−1e3) − Φ(−∞).
  CHECK_THAT(log_normal_interval(-kInf, -1e3), WithinRel(log_normal_cdf(-1e3), 1e-15));
  CHECK_THAT(log_normal_interval(1e3, kInf), WithinRel(log_normal_cdf(-1e3), 1e-15));
}

TEST_CASE("log_normal_interval for narrow intervals (no cancellation)", "[normal]") {
  // ∫_a^b φ = φ(m) w (1 + (m² − 1) w²/24 + (m⁴ − 6m² + 3) w⁴/1920 + …), m the centre, w the width.
  auto series = [](double m, double w) {
    const double m2 = m * m;
    return -0.5 * m2 - 0.9189385332046727 + std::log(w) +
           std::log1p((m2 - 1.0) * w * w / 24.0 +
                      (m2 * m2 - 6.0 * m2 + 3.0) * std::pow(w, 4) / 1920.0);
  };
  for (double m : {0.0, 1e-9, 0.3, -1.0, 2.5, -6.0, 12.0, 35.0, -100.0}) {
    for (double w : {1e-12, 1e-9, 1e-6, 1e-4, 1e-3}) {
      if (w * std::abs(m) > 0.1) continue;
      // The series at the interval actually represented (b − a is exact, Sterbenz).
      const double a = m - 0.5 * w, b = m + 0.5 * w;
      CAPTURE(m, w);
      CHECK_THAT(log_normal_interval(a, b), WithinRel(series(0.5 * (a + b), b - a), 4e-15));
    }
  }
}

TEST_CASE("log_add_exp and log_diff_exp", "[normal]") {
  CHECK_THAT(log_add_exp(std::log(2.0), std::log(3.0)), WithinRel(std::log(5.0), 1e-15));
  CHECK(log_add_exp(-kInf, -kInf) == -kInf);
  CHECK(log_add_exp(-kInf, 1.5) == 1.5);
  CHECK_THAT(log_add_exp(-1000.0, -1000.0), WithinRel(-1000.0 + std::log(2.0), 1e-15));
  CHECK_THAT(log_diff_exp(std::log(5.0), std::log(3.0)), WithinRel(std::log(2.0), 1e-15));
  CHECK(log_diff_exp(1.0, 1.0) == -kInf);
  CHECK(log_diff_exp(2.0, -kInf) == 2.0);
  // 1 − e^{−1e-20} = 1e-20: needs expm1, not 1 − exp.
  CHECK_THAT(log_diff_exp(0.0, -1e-20), WithinRel(std::log(1e-20), 1e-15));
  CHECK_THAT(log_diff_exp(-800.0, -800.5), WithinRel(-800.0 + std::log1p(-std::exp(-0.5)), 1e-15));
}

TEST_CASE("normal quantiles round-trip", "[normal]") {
  // Round trips through Φ(x) for x ≤ 0 (Φ(x) for x > 0 is 1 − Φ(−x), rounded near 1).
  for (double x = -37.0; x <= 0.0; x += 0.25) {
    CAPTURE(x);
    CHECK_THAT(normal_quantile(normal_cdf(x)), WithinRel(x, 1e-13) || WithinAbs(x, 1e-14));
  }
  for (double p : {0.5, 0.6, 0.9, 0.99, 0.999999, 1e-10, 1e-100}) {
    CAPTURE(p);
    CHECK_THAT(normal_cdf(normal_quantile(p)), WithinRel(p, 1e-13));
  }
  for (double x : {-1e4, -1e3, -300.0, -100.0, -40.0, -38.0, -30.0, -5.0, -1.0, 0.5, 3.0, 6.0}) {
    CAPTURE(x);
    CHECK_THAT(normal_quantile_from_log(log_normal_cdf(x)), WithinRel(x, 1e-12));
  }
  CHECK_THAT(normal_quantile(0.975), WithinRel(1.959963984540054, 1e-15));
  CHECK(normal_quantile(0.5) == 0.0);
  CHECK_THAT(normal_quantile(1e-300), WithinRel(-37.0470962993611992, 1e-14));
}

TEST_CASE("normal_quantile_fast (AS 241) against normal_quantile and 40-digit values", "[normal]") {
  // Over the whole range down to 1e-300, both tails: relative error ≤ 2e-15 (measured 1e-15).
  double worst = 0.0;
  for (double lp = -300.0; lp <= -0.302; lp += 0.01) {
    const double p = std::pow(10.0, lp);
    for (double q : {p, 1.0 - p}) {
      if (!(q < 1.0)) continue;
      const double ref = normal_quantile(q);
      worst = std::max(worst, std::abs(normal_quantile_fast(q) - ref) / std::abs(ref));
    }
  }
  for (int i = 1; i < 20000; ++i) {
    const double p = i / 20000.0;
    const double ref = normal_quantile(p);
    worst = std::max(worst, ref == 0.0 ? std::abs(normal_quantile_fast(p))
                                       : std::abs(normal_quantile_fast(p) - ref) / std::abs(ref));
  }
  CHECK(worst <= 2e-15);
  // mpmath at 60 digits (root of log Φ(x) = log p).
  CHECK_THAT(normal_quantile_fast(1e-10), WithinRel(-6.3613409024040562047, 2e-15));
  CHECK_THAT(normal_quantile_fast(1e-100), WithinRel(-21.273453560965324295, 2e-15));
  CHECK_THAT(normal_quantile_fast(0.3), WithinRel(-0.52440051270804078404, 2e-15));
  CHECK_THAT(normal_quantile_fast(0.75), WithinRel(0.67448975019608174320, 2e-15));
  CHECK_THAT(normal_quantile_fast(1e-300), WithinRel(-37.047096299361199237, 2e-15));
  CHECK(normal_quantile_fast(0.5) == 0.0);
  // Below 1e-300 it defers to normal_quantile.
  CHECK(normal_quantile_fast(1e-310) == normal_quantile(1e-310));
}

namespace {

// Kolmogorov–Smirnov distance of `xs` to the law N(0, 1) | [a, b] (CDF in log space).
double ks_distance(std::vector<double> xs, double a, double b) {
  std::sort(xs.begin(), xs.end());
  const double total = log_normal_interval(a, b);
  const double n = static_cast<double>(xs.size());
  double d = 0.0;
  for (std::size_t i = 0; i < xs.size(); ++i) {
    const double F = xs[i] <= a ? 0.0 : std::exp(log_normal_interval(a, xs[i]) - total);
    d = std::max({d, std::abs(F - static_cast<double>(i) / n),
                  std::abs(static_cast<double>(i + 1) / n - F)});
  }
  return d;
}

}  // namespace

TEST_CASE("truncated standard normal sampler: Kolmogorov-Smirnov in every regime", "[normal]") {
  // Regimes of Botev's trandn: Rayleigh tail (a > 0.66, and b < −0.66 by symmetry), normal
  // rejection (b − a > 2), inverse transform; far and narrow tails included.
  struct Case {
    double a, b;
  };
  const std::vector<Case> cases = {{0.7, kInf},   {3.0, 3.5},    {10.0, 10.01}, {40.0, kInf},
                                   {-kInf, -3.0}, {-9.0, -8.0},  {-3.0, 3.0},   {-0.5, kInf},
                                   {-1.0, 1.0},   {-0.6, -0.55}, {0.1, 0.6},    {-kInf, kInf}};
  constexpr int kN = 20000;
  // √n·D > 2.2 has probability ≈ 2e^{−2·2.2²} = 1.25e-4 under the null (Kolmogorov).
  const double threshold = 2.2 / std::sqrt(static_cast<double>(kN));
  std::uint64_t id = 0;
  for (const Case& c : cases) {
    CAPTURE(c.a, c.b);
    RandomStream rng(20261213, derive_stream(StreamPurpose::kGeneric, 900, id++));
    std::vector<double> xs(kN);
    for (double& x : xs) {
      x = sample_truncated_standard_normal(c.a, c.b, rng);
      REQUIRE(x >= c.a);
      REQUIRE(x <= c.b);
    }
    CHECK(ks_distance(xs, c.a, c.b) < threshold);
  }
}
