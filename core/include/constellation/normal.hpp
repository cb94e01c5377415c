// The univariate standard normal in log space, the building block of every mass estimator and
// truncated sampler. All functions keep full relative accuracy in both tails: log Φ(x) is
// finite for every finite x (x = −1e10 gives ≈ −5e19), and log(Φ(b) − Φ(a)) does not cancel
// when [a, b] lies far in a tail (Botev 2017, Appendix "lnNpr").
#pragma once

#include "constellation/rng.hpp"

namespace constellation {

double normal_pdf(double x);
double log_normal_pdf(double x);
// Φ(x), accurate to relative 1e-15 (via erfc) until it underflows below x ≈ −38.
double normal_cdf(double x);
// log Φ(x) for all x: log(erfc(−x/√2)/2) where that is representable, the asymptotic series
// of Mills' ratio below x = −30, log1p(−Φ(−x)) for x > 0.
double log_normal_cdf(double x);
// log(Φ(b) − Φ(a)) for a ≤ b (±∞ allowed); −∞ when a ≥ b.
double log_normal_interval(double a, double b);
// Φ⁻¹(p) for p in (0, 1) (Boost.Math erfc_inv; accurate for p down to the smallest double).
double normal_quantile(double p);
// Φ⁻¹(p) by Wichura's rational approximations (AS 241, PPND16, 1988), about half the cost of
// normal_quantile: one rational function of degree 7/7 for |p − ½| ≤ 0.425, and of √(−log
// min(p, 1 − p)) beyond. Relative error below 2e-15 against normal_quantile for p in [1e-300,
// 1 − 1e-16] (normal_test); below 1e-300 it returns normal_quantile(p). The genz integrand's
// inverse-CDF draws use it (genz.cpp states that budget); code that needs the last ulp or
// the subnormal range uses normal_quantile.
double normal_quantile_fast(double p);
// Φ⁻¹(exp(log_p)), for probabilities below the smallest double (asymptotic inversion + Newton).
double normal_quantile_from_log(double log_p);

// log(exp(a) + exp(b)) and log(exp(a) − exp(b)) (a ≥ b) without overflow; −∞ handled.
double log_add_exp(double a, double b);
double log_diff_exp(double a, double b);

// One draw of Z ~ N(0, 1) conditioned on a ≤ Z ≤ b (a < b, ±∞ allowed). Botev's trandn
// (2017): Marsaglia's Rayleigh rejection in the tails (a > 0.66 or b < −0.66), normal rejection
// for wide intervals, inverse transform otherwise. Exact in law; uses a variable number of
// uniforms from `rng`.
double sample_truncated_standard_normal(double a, double b, RandomStream& rng);

}  // namespace constellation
