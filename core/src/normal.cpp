#include "constellation/normal.hpp"

#include <algorithm>
#include <boost/math/special_functions/erf.hpp>
#include <cassert>
#include <cmath>
#include <limits>
#include <numbers>

namespace constellation {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kLogSqrt2Pi = 0.91893853320467274178032973640562;  // log √(2π)

// Boost.Math's default policy evaluates double functions in long double (promote_double):
// erfc 2× and erfc_inv 5× slower, for no accuracy that the callers need (a few ulps in double).
using DoublePolicy = boost::math::policies::policy<boost::math::policies::promote_double<false>>;

// log of Mills' ratio series: Φ(x) = φ(x)/|x| · (1 − 1/x² + 3/x⁴ − 15/x⁶ + …) for x → −∞.
// For x ≤ −30 twelve terms are accurate far beyond double precision (term 12 < 1e-24).
double log_cdf_asymptotic(double x) {
  const double inv_x2 = 1.0 / (x * x);
  double term = 1.0, sum = 1.0;
  for (int k = 1; k <= 12; ++k) {
    term *= -(2.0 * k - 1.0) * inv_x2;
    sum += term;
  }
  return -0.5 * x * x - kLogSqrt2Pi - std::log(-x) + std::log(sum);
}

}  // namespace

double normal_pdf(double x) { return std::exp(log_normal_pdf(x)); }
double log_normal_pdf(double x) { return -0.5 * x * x - kLogSqrt2Pi; }

double normal_cdf(double x) {
  if (std::isnan(x)) return x;
  if (x == kInf) return 1.0;
  if (x == -kInf) return 0.0;
  const double y = -x / std::numbers::sqrt2;
  const double p = 0.5 * boost::math::erfc(y, DoublePolicy());
  if (!(y > 0.5) || p == 0.0) return p;
  // In the tail erfc turns the rounding e of y = −x/√2 (relative ε) into a relative error
  // 2y²ε of Φ (1.6e-13 at x = −38). Correct to first order: erfc(y + e) ≈ erfc(y)(1 − r e) with
  // r = −erfc'(y)/erfc(y) = (2/√π) exp(−y²)/erfc(y); e from √2 in double-double.
  constexpr double kSqrt2Lo = -9.667293313452913e-17;  // √2 − double(√2)
  const double e = -(std::fma(y, std::numbers::sqrt2, x) + y * kSqrt2Lo) / std::numbers::sqrt2;
  const double r = std::numbers::inv_sqrtpi * std::exp(-y * y) / p;
  return p * (1.0 - r * e);
}

double log_normal_cdf(double x) {
  if (std::isnan(x)) return x;
  if (x == kInf) return 0.0;
  if (x == -kInf) return -kInf;
  if (x > 0.0) return std::log1p(-normal_cdf(-x));
  if (x > -30.0) return std::log(normal_cdf(x));
  return log_cdf_asymptotic(x);
}

double log_add_exp(double a, double b) {
  if (a < b) std::swap(a, b);
  if (b == -kInf) return a;
  return a + std::log1p(std::exp(b - a));
}

double log_diff_exp(double a, double b) {
  assert(a >= b);
  if (b == -kInf) return a;
  if (a == b) return -kInf;
  // log(1 − e^x) for x = b − a < 0: log(−expm1(x)) near 0, log1p(−e^x) below −log 2 (Mächler
  // 2012, "Accurately computing log(1 − exp(−|a|))").
  const double x = b - a;
  return a + (x > -0.6931471805599453 ? std::log(-std::expm1(x)) : std::log1p(-std::exp(x)));
}

namespace {

// log ∫_a^b φ for a short interval, h (|m| + h) ≤ ¼ with m, h its centre and half-width:
// φ(m) ∫_{−h}^{h} exp(−m x − x²/2) dx by 8-point Gauss–Legendre (the integrand is entire and
// varies by at most e^{1/2}; the rule's error is below 1e-18 relative). Avoids the
// cancellation of Φ(b) − Φ(a) for narrow intervals.
double log_normal_interval_narrow(double a, double b) {
  static constexpr double x[] = {0.1834346424956498, 0.5255324099163290, 0.7966664774136267,
                                 0.9602898564975363};
  static constexpr double w[] = {0.3626837833783620, 0.3137066458778873, 0.2223810344533745,
                                 0.1012285362903763};
  const double m = 0.5 * (a + b), h = 0.5 * (b - a);
  double sum = 0.0;
  for (int i = 0; i < 4; ++i) {
    const double t = h * x[i];
    const double e = -0.5 * t * t;
    sum += w[i] * (std::exp(e - m * t) + std::exp(e + m * t));
  }
  return log_normal_pdf(m) + std::log(h * sum);
}

}  // namespace

double log_normal_interval(double a, double b) {
  if (!(a < b)) return -kInf;
  if (std::isfinite(a) && std::isfinite(b)) {
    const double h = 0.5 * (b - a);
    if (h * (std::abs(0.5 * (a + b)) + h) <= 0.25) return log_normal_interval_narrow(a, b);
  }
  if (a > 0.0) {
    // Both in the upper tail: Φ(b) − Φ(a) = Φ(−a) − Φ(−b).
    return log_diff_exp(log_normal_cdf(-a), log_normal_cdf(-b));
  }
  if (b < 0.0) return log_diff_exp(log_normal_cdf(b), log_normal_cdf(a));
  // a ≤ 0 ≤ b: 1 − Φ(a) − Φ(−b) when that is at least ½ (log1p keeps log p accurate near
  // 0); otherwise ½(erf(b/√2) + erf(−a/√2)), a sum of two non-negative terms.
  const double q = normal_cdf(a) + normal_cdf(-b);
  if (q < 0.5) return std::log1p(-q);
  return std::log(0.5 * (boost::math::erf(b / std::numbers::sqrt2, DoublePolicy()) +
                         boost::math::erf(-a / std::numbers::sqrt2, DoublePolicy())));
}

double normal_quantile(double p) {
  assert(p > 0.0 && p < 1.0);
  return -std::numbers::sqrt2 * boost::math::erfc_inv(2.0 * p, DoublePolicy());
}

double normal_quantile_fast(double p) {
  assert(p > 0.0 && p < 1.0);
  const double q = p - 0.5;
  if (std::abs(q) <= 0.425) {
    const double r = 0.180625 - q * q;
    const double num = ((((((2.5090809287301226727e3 * r + 3.3430575583588128105e4) * r +
                            6.7265770927008700853e4) *
                               r +
                           4.5921953931549871457e4) *
                              r +
                          1.3731693765509461125e4) *
                             r +
                         1.9715909503065514427e3) *
                            r +
                        1.3314166789178437745e2) *
                           r +
                       3.3871328727963666080e0;
    const double den = ((((((5.2264952788528545610e3 * r + 2.8729085735721942674e4) * r +
                            3.9307895800092710610e4) *
                               r +
                           2.1213794301586595867e4) *
                              r +
                          5.3941960214247511077e3) *
                             r +
                         6.8718700749205790830e2) *
                            r +
                        4.2313330701600911252e1) *
                           r +
                       1.0;
    return q * num / den;
  }
  const double tail = q < 0.0 ? p : 1.0 - p;  // exact for p > ½ (Sterbenz)
  if (tail < 1e-300) return normal_quantile(p);
  double r = std::sqrt(-std::log(tail));
  double x;
  if (r <= 5.0) {
    r -= 1.6;
    const double num = ((((((7.74545014278341407640e-4 * r + 2.27238449892691845833e-2) * r +
                            2.41780725177450611770e-1) *
                               r +
                           1.27045825245236838258e0) *
                              r +
                          3.64784832476320460504e0) *
                             r +
                         5.76949722146069140550e0) *
                            r +
                        4.63033784615654529590e0) *
                           r +
                       1.42343711074968357734e0;
    const double den = ((((((1.05075007164441684324e-9 * r + 5.47593808499534494600e-4) * r +
                            1.51986665636164571966e-2) *
                               r +
                           1.48103976427480074590e-1) *
                              r +
                          6.89767334985100004550e-1) *
                             r +
                         1.67638483018380384940e0) *
                            r +
                        2.05319162663775882187e0) *
                           r +
                       1.0;
    x = num / den;
  } else {
    r -= 5.0;
    const double num = ((((((2.01033439929228813265e-7 * r + 2.71155556874348757815e-5) * r +
                            1.24266094738807843860e-3) *
                               r +
                           2.65321895265761230930e-2) *
                              r +
                          2.96560571828504891230e-1) *
                             r +
                         1.78482653991729133580e0) *
                            r +
                        5.46378491116411436990e0) *
                           r +
                       6.65790464350110377720e0;
    const double den = ((((((2.04426310338993978564e-15 * r + 1.42151175831644588870e-7) * r +
                            1.84631831751005468180e-5) *
                               r +
                           7.86869131145613259100e-4) *
                              r +
                          1.48753612908506148525e-2) *
                             r +
                         1.36929880922735805310e-1) *
                            r +
                        5.99832206555887937690e-1) *
                           r +
                       1.0;
    x = num / den;
  }
  return q < 0.0 ? -x : x;
}

double normal_quantile_from_log(double log_p) {
  assert(log_p < 0.0);
  if (log_p > -700.0) {
    const double p = std::exp(log_p);
    if (p < 0.5) return normal_quantile(p);
    return -normal_quantile(-std::expm1(log_p));
  }
  // Deep lower tail: start from the leading asymptotic term and polish by Newton on log Φ.
  double x = -std::sqrt(-2.0 * log_p);
  for (int it = 0; it < 50; ++it) {
    const double f = log_normal_cdf(x) - log_p;
    // d/dx log Φ(x) = φ(x)/Φ(x) = exp(log φ − log Φ).
    const double slope = std::exp(log_normal_pdf(x) - log_normal_cdf(x));
    const double step = f / slope;
    x -= step;
    if (std::abs(step) <= 1e-15 * std::abs(x)) break;
  }
  return x;
}

namespace {

// Marsaglia (1964) Rayleigh rejection for Z | a ≤ Z ≤ b with a > 0 (Botev's ntail).
double sample_tail(double a, double b, RandomStream& rng) {
  const double c = 0.5 * a * a;
  const double f = std::expm1(c - 0.5 * b * b);  // in (−1, 0]; −1 when b = +∞
  for (;;) {
    const double x = c - std::log1p(rng.uniform() * f);
    const double v = rng.uniform();
    if (v * v * x <= c) return std::sqrt(2.0 * x);
  }
}

}  // namespace

double sample_truncated_standard_normal(double a, double b, RandomStream& rng) {
  assert(a < b);
  constexpr double kTailThreshold = 0.66;  // Botev's a0
  constexpr double kWide = 2.0;            // Botev's tol: normal rejection above this width
  if (a > kTailThreshold) return sample_tail(a, b, rng);
  if (b < -kTailThreshold) return -sample_tail(-b, -a, rng);
  if (b - a > kWide) {
    // Acceptance ≥ P(−0.66 ≤ Z ≤ 1.34) > 0.65 here.
    for (;;) {
      const double z = rng.normal();
      if (z >= a && z <= b) return z;
    }
  }
  // Inverse transform; both limits within [−2.66, 2.66], so Φ has full precision.
  const double pa = normal_cdf(a), pb = normal_cdf(b);
  double z = normal_quantile(pa + (pb - pa) * rng.uniform());
  return std::clamp(z, a, b);
}

}  // namespace constellation
