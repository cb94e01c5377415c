#include "constellation/genz.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <boost/math/special_functions/erf.hpp>
#include <cassert>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>

#include "constellation/lattice_rule.hpp"
#include "constellation/normal.hpp"

namespace constellation {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kInvSqrt2 = 0.5 * std::numbers::sqrt2;
constexpr double kSqrt2 = std::numbers::sqrt2;
// A row's remaining part (columns ≥ i) below this norm is zero: the row belongs to an earlier
// group. Rows have unit norm and the reflections preserve it, so this is relative.
constexpr double kZeroTail = 1e-12;
// A bound of the relative rounding error of an estimate: D − 1 ≤ 31 factors of a few ulps each
// and erfc's argument rounding (≤ 1.6e-13 relative at the −36 cut-off, interval_linear).
constexpr double kRoundingRelativeError = 1e-12;
// The reliability rule's far-tail sign (genz.hpp): fewer effective points per shift than this.
// Measured at default settings (2 039 points per shift) on datasets/cdf-cases: the cases whose
// bar failed had 1.1–12 (P8_d10/d12, B8_d20, B10, B12, P9_d10), those whose bar held ≥ 32 (B11)
// and mostly hundreds or more (B2p, B3_d15, P6, P7).
constexpr double kMinEffectivePoints = 20.0;

// Boost.Math in plain double: the default policy promotes double to long double, ~5× slower.
using FastPolicy = boost::math::policies::policy<boost::math::policies::promote_double<false>>;

// E[Z | a < Z < b] for Z ~ N(0, 1), computed in log space (finite in far tails).
double truncated_mean(double a, double b) {
  if (!(b - a > 1e-8 * (1.0 + std::abs(a) + std::abs(b)))) return 0.5 * (a + b);
  const double lp = log_normal_interval(a, b);
  const double ta = std::isinf(a) ? 0.0 : std::exp(log_normal_pdf(a) - lp);
  const double tb = std::isinf(b) ? 0.0 : std::exp(log_normal_pdf(b) - lp);
  return std::clamp(ta - tb, a, b);
}

// Maps [a, b] and the quantile w to the mirror image [−b, −a], 1 − w when a + b > 0, so that the
// interval's Φ values lie on the side nearer −∞ and carry full relative precision; true when it
// did (the draw is then mirrored back).
inline bool to_lower_side(double& a, double& b, double& w) {
  if (!(a + b > 0.0)) return false;
  const double t = a;
  a = -b;
  b = -t;
  w = 1.0 - w;
  return true;
}

// log(Φ(b) − Φ(a)) for a < b and the inverse-CDF draw y = Φ⁻¹(Φ(a) + w (Φ(b) − Φ(a))).
// Works on the side of the interval nearer −∞ (flipping when a + b > 0) so that the Φ values
// used carry full relative precision; plain double while they are representable, log space in
// the deep tail.
double interval_and_draw(double a, double b, double w, double& y) {
  const bool flip = to_lower_side(a, b, w);
  // Now a + b ≤ 0, so a < 0.
  double lp;
  if (b <= 0.0) {
    if (b > -36.0) {
      const double pa = 0.5 * std::erfc(-a * kInvSqrt2);
      const double pb = 0.5 * std::erfc(-b * kInvSqrt2);
      const double p = pb - pa;
      lp = std::log(p);
      const double q = pa + w * p;  // ≤ Φ(b) ≤ ½
      y = -kSqrt2 * boost::math::erfc_inv(2.0 * q, FastPolicy());
    } else {
      // Deep lower tail: Φ(b) is below 1e-284.
      const double la = log_normal_cdf(a), lb = log_normal_cdf(b);
      lp = log_diff_exp(lb, la);
      y = normal_quantile_from_log(log_add_exp(la, std::log(w) + lp));
    }
  } else {
    // a < 0 < b with |a| ≥ b: the mass is at least Φ(b) − ½.
    const double pa = 0.5 * std::erfc(-a * kInvSqrt2);  // Φ(a)
    const double qb = 0.5 * std::erfc(b * kInvSqrt2);   // Φ(−b)
    const double p =
        a > -2.0 ? 0.5 * (std::erf(b * kInvSqrt2) + std::erf(-a * kInvSqrt2)) : 1.0 - pa - qb;
    lp = p > 0.5 ? std::log1p(-pa - qb) : std::log(p);
    const double lower_mass = pa + w * p;          // Φ(y)
    const double upper_mass = qb + (1.0 - w) * p;  // Φ(−y)
    y = lower_mass <= upper_mass ? -kSqrt2 * boost::math::erfc_inv(2.0 * lower_mass, FastPolicy())
                                 : kSqrt2 * boost::math::erfc_inv(2.0 * upper_mass, FastPolicy());
  }
  y = std::clamp(y, a, b);
  if (flip) y = -y;
  return lp;
}

// The fast path of interval_and_draw: Φ(b) − Φ(a) in plain double, no logarithm, and the
// draw by normal_quantile_fast (AS 241) instead of Boost's erfc_inv; `y` may be null (the last
// variable, nothing to draw). Returns false where the interval lies beyond double range
// (Φ(b) < 1e-284 after the flip), and the caller takes the log path. Accuracy budget: the
// integrand's value is a product of D − 1 ≤ 31 such factors, each with a relative error of a
// few ulps where the log path has about one (erfc without normal_cdf's argument correction:
// ≤ 1.6e-13 relative at the −36 cut-off, as in interval_and_draw); the draw's relative error is
// ≤ 2e-15 (normal_test). Both are far below the ≥ 1e-9 relative errors a 3σ lattice bar ever
// reaches, and the mean stays unbiased up to that rounding.
// interval_linear in two halves: the mass (its Φ values on the side nearer −∞) and the draw,
// so that a mass that is the same at every point (the first variable's) is computed once.
struct LinearMass {
  double a = 0.0, b = 0.0;    // the interval after the flip
  double pa = 0.0, qb = 0.0;  // Φ(a) and, when a < 0 < b, Φ(−b)
  double p = 0.0;             // Φ(b) − Φ(a)
  bool flip = false, straddle = false;
};

// False where the interval lies beyond double range (Φ(b) < 1e-284 after the flip).
inline bool linear_mass(double a, double b, LinearMass& m) {
  m.flip = a + b > 0.0;  // to_lower_side
  if (m.flip) {
    const double t = a;
    a = -b;
    b = -t;
  }
  m.a = a;
  m.b = b;
  m.straddle = !(b <= 0.0);
  if (!m.straddle) {
    if (!(b > -36.0)) return false;
    m.pa = a == -kInf ? 0.0 : 0.5 * std::erfc(-a * kInvSqrt2);  // one-sided rows
    const double pb = 0.5 * std::erfc(-b * kInvSqrt2);
    m.p = pb - m.pa;
    return true;
  }
  // a < 0 < b with |a| ≥ b. 1 − Φ(a) − Φ(−b) is exact to ~1e-16 absolutely; below ¼ (a
  // narrow interval about 0) the sum of two erf keeps the relative precision.
  m.pa = a == -kInf ? 0.0 : 0.5 * std::erfc(-a * kInvSqrt2);  // Φ(a)
  m.qb = 0.5 * std::erfc(b * kInvSqrt2);                      // Φ(−b)
  m.p = 1.0 - m.pa - m.qb;
  if (m.p < 0.25) m.p = 0.5 * (std::erf(b * kInvSqrt2) + std::erf(-a * kInvSqrt2));
  return true;
}

// The inverse-CDF draw at quantile w of the interval of `m`.
inline double linear_draw(const LinearMass& m, double w) {
  if (m.flip) w = 1.0 - w;
  double draw;
  if (!m.straddle) {
    draw = normal_quantile_fast(m.pa + w * m.p);
  } else {
    const double lower_mass = m.pa + w * m.p;          // Φ(y)
    const double upper_mass = m.qb + (1.0 - w) * m.p;  // Φ(−y)
    draw = lower_mass <= upper_mass ? normal_quantile_fast(lower_mass)
                                    : -normal_quantile_fast(upper_mass);
  }
  draw = std::clamp(draw, m.a, m.b);
  return m.flip ? -draw : draw;
}

inline bool interval_linear(double a, double b, double w, double& p, double* y) {
  LinearMass m;
  if (!linear_mass(a, b, m)) return false;
  p = m.p;
  if (y != nullptr) *y = linear_draw(m, w);
  return true;
}

// Below this the integrand's value goes to the log-space pool (ShiftSums): its square still
// has full precision for the effective point count (no underflow before 1e-308).
constexpr double kLinearMin = 1e-140;

// The reduction in flat arrays for the integrand.
struct Plan {
  int D = 0, rows = 0;
  std::vector<double> coef;      // rows × D, row-major
  std::vector<double> coef_col;  // the same, column-major (D × rows), for the fast integrand
  std::vector<double> lo, hi;
  std::vector<int> begin;  // D + 1
  // The lattice points are tent-transformed (see lattice_to_w) when no group merges rows, and
  // with merged rows only in two dimensions (D = 3).
  bool tent = false;
  // The first group's interval does not depend on the draws: its mass is computed once
  // (first_linear: in double range and non-empty, else every point takes the general path).
  LinearMass first;
  bool first_linear = false;
};

Plan make_plan(const GenzReduction& red) {
  Plan p;
  p.D = red.dim;
  const int m = static_cast<int>(red.lower.size());
  p.coef.assign(static_cast<std::size_t>(m) * static_cast<std::size_t>(std::max(p.D, 1)), 0.0);
  for (int r = 0; r < m; ++r)
    for (int k = 0; k < red.group[r]; ++k)
      p.coef[static_cast<std::size_t>(r * p.D + k)] = red.coeffs(r, k);
  p.rows = m;
  p.coef_col.assign(p.coef.size(), 0.0);
  for (int r = 0; r < m; ++r)
    for (int k = 0; k < p.D; ++k)
      p.coef_col[static_cast<std::size_t>(k * m + r)] =
          p.coef[static_cast<std::size_t>(r * p.D + k)];
  p.lo.assign(red.lower.data(), red.lower.data() + m);
  p.hi.assign(red.upper.data(), red.upper.data() + m);
  p.begin = red.group_begin;
  bool merged = false;
  for (std::size_t j = 0; j + 1 < p.begin.size(); ++j)
    merged = merged || p.begin[j + 1] - p.begin[j] > 1;
  p.tent = !merged || p.D - 1 == 2;
  if (p.D >= 2) {
    double a = -kInf, b = kInf;  // as integrand_batch computes it, with every sum 0
    for (int r = p.begin[0]; r < p.begin[1]; ++r) {
      a = std::max(a, p.lo[static_cast<std::size_t>(r)] - 0.0);
      b = std::min(b, p.hi[static_cast<std::size_t>(r)] - 0.0);
    }
    p.first_linear = a < b && linear_mass(a, b, p.first) && p.first.p >= kLinearMin;
  }
  return p;
}

// The merged interval of group j given y_<j.
inline void group_interval(const Plan& p, int j, const double* y, double& a, double& b) {
  a = -kInf;
  b = kInf;
  for (int r = p.begin[j]; r < p.begin[j + 1]; ++r) {
    const double* c = &p.coef[static_cast<std::size_t>(r * p.D)];
    double s = 0.0;
    for (int k = 0; k < j; ++k) s += c[k] * y[k];
    a = std::max(a, p.lo[r] - s);
    b = std::min(b, p.hi[r] - s);
  }
}

// log of the separation-of-variables integrand at w ∈ (0, 1)^{D−1}.
double log_integrand(const Plan& p, const double* w, double* y) {
  double lw = 0.0;
  for (int j = 0; j < p.D; ++j) {
    double a, b;
    group_interval(p, j, y, a, b);
    if (!(a < b)) return -kInf;
    if (j == p.D - 1) return lw + log_normal_interval(a, b);
    lw += interval_and_draw(a, b, w[j], y[j]);
  }
  return lw;
}

// Points evaluated in lockstep by integrand_batch. One point's integrand is a serial chain
// (erfc → Φ⁻¹ → the next group's bounds → erfc …) whose latency the CPU cannot hide; the chains
// of independent points overlap when their steps are interleaved. CPU time at 10^6 points on
// P7, P8_d5 and random polytopes with d = 3 … 8 (scripts/compare_estimators' cases), relative
// to one point at a time: 0.51–0.67 with 4 points, 0.48–0.64 with 8, 0.47–0.67 with 16.
constexpr int kBatch = 8;

// Per-batch buffers: w is coordinate-major (w[k · kBatch + i] is coordinate k of point i), sum
// holds every row's partial sum Σ_{k<j} c_rk y_k per point (sum[r · kBatch + i]), updated
// column by column after each draw instead of one dot product per row.
struct BatchBuffers {
  std::vector<double> w, sum, point, y;
  explicit BatchBuffers(const Plan& p)
      : w(static_cast<std::size_t>(std::max(p.D - 1, 1) * kBatch)),
        sum(static_cast<std::size_t>(p.rows * kBatch)),
        point(static_cast<std::size_t>(std::max(p.D - 1, 1))),
        y(static_cast<std::size_t>(p.D)) {}
};

// The integrand at the first `count` points of the batch: f[i] its value in plain double when
// every factor is in double range and f ≥ kLinearMin (the common case: no log or exp per
// point), else to_log[i] (the caller takes log_integrand: far tails, masses below the smallest
// double). The same operations in the same order as one point at a time, so the values are
// bit-identical; a point that has left (outside, or bound for the log path) continues with a
// harmless interval and contributes nothing.
inline void integrand_batch(const Plan& p, int count, BatchBuffers& buf, double* f, bool* to_log) {
  const int m = p.rows;
  double* sum = buf.sum.data();
  const double* w = buf.w.data();
  std::fill(sum, sum + static_cast<std::ptrdiff_t>(m) * kBatch, 0.0);
  bool live[kBatch];
  for (int i = 0; i < kBatch; ++i) {
    f[i] = 1.0;
    to_log[i] = false;
    live[i] = i < count;
  }
  int j0 = 0;
  if (p.first_linear) {  // the first group's mass is the same at every point
    double y[kBatch];
    for (int i = 0; i < kBatch; ++i) {
      f[i] = p.first.p;
      y[i] = linear_draw(p.first, w[i]);
    }
    const double* c = p.coef_col.data();
    for (int r = p.begin[1]; r < m; ++r) {
      const double cr = c[r];
      double* sr = sum + static_cast<std::ptrdiff_t>(r) * kBatch;
      for (int i = 0; i < kBatch; ++i) sr[i] += cr * y[i];
    }
    j0 = 1;
  }
  for (int j = j0; j < p.D; ++j) {
    double a[kBatch], b[kBatch], y[kBatch];
    for (int i = 0; i < kBatch; ++i) {
      a[i] = -kInf;
      b[i] = kInf;
    }
    for (int r = p.begin[j]; r < p.begin[j + 1]; ++r) {
      const double lo = p.lo[r], hi = p.hi[r];
      const double* sr = sum + static_cast<std::ptrdiff_t>(r) * kBatch;
      for (int i = 0; i < kBatch; ++i) {
        a[i] = std::max(a[i], lo - sr[i]);
        b[i] = std::min(b[i], hi - sr[i]);
      }
    }
    const bool last = j == p.D - 1;
    for (int i = 0; i < kBatch; ++i) {
      y[i] = 0.0;
      if (!live[i]) continue;
      if (!(a[i] < b[i])) {
        f[i] = 0.0;
        live[i] = false;
        continue;
      }
      double pj;
      // The last variable has no coordinate (w holds D − 1) and no draw.
      const double wj = last ? 0.5 : w[j * kBatch + i];
      if (!interval_linear(a[i], b[i], wj, pj, last ? nullptr : &y[i])) {
        to_log[i] = true;
        live[i] = false;
        y[i] = 0.0;
        continue;
      }
      f[i] *= pj;
      if (!(f[i] >= kLinearMin)) {
        to_log[i] = true;
        live[i] = false;
        y[i] = 0.0;
      }
    }
    if (last) break;
    const double* c = &p.coef_col[static_cast<std::size_t>(j * m)];
    for (int r = p.begin[j + 1]; r < m; ++r) {
      const double cr = c[r];
      double* sr = sum + static_cast<std::ptrdiff_t>(r) * kBatch;
      for (int i = 0; i < kBatch; ++i) sr[i] += cr * y[i];
    }
  }
}

// First 100 primes: Richtmyer's generator α_k = frac(√p_k) (Genz & Bretz 2009, §4.2.2).
constexpr int kPrimes[] = {
    2,   3,   5,   7,   11,  13,  17,  19,  23,  29,  31,  37,  41,  43,  47,  53,  59,
    61,  67,  71,  73,  79,  83,  89,  97,  101, 103, 107, 109, 113, 127, 131, 137, 139,
    149, 151, 157, 163, 167, 173, 179, 181, 191, 193, 197, 199, 211, 223, 227, 229, 233,
    239, 241, 251, 257, 263, 269, 271, 277, 281, 283, 293, 307, 311, 313, 317, 331, 337,
    347, 349, 353, 359, 367, 373, 379, 383, 389, 397, 401, 409, 419, 421, 431, 433, 439,
    443, 449, 457, 461, 463, 467, 479, 487, 491, 499, 503, 509, 521, 523, 541};

double richtmyer(int k) {
  assert(k < 100);
  const double r = std::sqrt(static_cast<double>(kPrimes[k]));
  return r - std::floor(r);
}

// The lattice coordinate as the integrand's w, kept strictly inside (0, 1): the draw at w = 0
// with a = −∞ would be −∞. The baker's (tent) transform 1 − |2x − 1| (Genz's MVKBRV, mvtnorm)
// makes the integrand periodic, so that the lattice error can fall faster than 1/n
// (Plan::tent). Without merged rows the integrand is smooth and the tent helps: the d = 15
// equicorrelated orthant (B3) at 20 000 points, 200 seeds: mean error 0.024 % instead of
// 0.082 %, worst 0.09 % instead of 0.29 %. Where a group merges rows the integrand has kinks
// wherever a merged interval's active row changes, and the tent is used only for D − 1 = 2:
//  * D − 1 = 1 (d = 2 leaves): with the tent the error over shifts became a rare large bump on
//    a constant offset; on the verify study's full tier (4 336 estimates) 52 were more than 12
//    standard errors off (P(|t₉| > 12) ≈ 8e-7 each) and the 95 % intervals covered 89.7 %;
//    without it, 0 and 91.4 % (t₉: 91.8 %).
//  * D − 1 = 2: the bar stays honest (measured with the tent on every merged integrand of
//    D − 1 ≥ 2, on 28 random polytopes with d = 3 … 8, m = d + 1 … 4d, 25 seeds each at 2 000
//    and 20 000 points: |z| > 4 in 0.29 % / 0.71 % of the estimates, t₉: 0.31 %, none above 6;
//    without the tent 0.43 % / 0.57 % and a largest |z| of 8.6), and at
//    d = 3 the error target of scripts/compare_estimators is met with 1–10× fewer points on P6,
//    P7 and random_d3_m12_s1, with 1–1.4× as many on the other random d = 3 polytopes.
//  * D − 1 ≥ 3: mixed. P8_d5 and P9_d5 met 1e-5 with 6–17× fewer points, but random d = 5
//    polytopes (m = 10, 20) needed 1.2–12× more (the mirrored kinks), so the tent stays off.
// (Antithetic pairs x, 1 − x on top of the tent, as MVKRSV does, were heavier-tailed: |z| > 6
// in 0.43 % / 0.14 % of the estimates above, and needed no fewer points under that protocol.)
inline double lattice_to_w(double x) {
  constexpr double kWMin = 0x1.0p-54, kWMax = 1.0 - 0x1.0p-53;
  return std::clamp(x, kWMin, kWMax);
}

// One shift's mean of the integrand, in log space, and the effective number of points carrying
// it, ESS = (Σ f)² / Σ f² (n for a constant integrand, 1 when one point holds all the mass).
struct ShiftMean {
  double log_mean = -kInf;
  double ess = 0.0;
};

// Sums over one shift's points: values in double range in plain double (Σf, Σf²), the others
// in log space relative to their largest log M (Σ exp(v − M), Σ exp(2(v − M))).
struct ShiftSums {
  double S = 0.0, S2 = 0.0;
  double M = -kInf, T = 0.0, T2 = 0.0;
  void add_log(double v) {
    if (v == -kInf) return;
    if (v > M) {
      const double r = std::exp(M - v);
      T = T * r + 1.0;
      T2 = T2 * r * r + 1.0;
      M = v;
    } else {
      const double r = std::exp(v - M);
      T += r;
      T2 += r * r;
    }
  }
  ShiftMean mean(std::int64_t n) const {
    const double log_sum = log_add_exp(S > 0.0 ? std::log(S) : -kInf, M + std::log(T));
    if (log_sum == -kInf) return {};
    const double log_sum2 = log_add_exp(S2 > 0.0 ? std::log(S2) : -kInf, 2.0 * M + std::log(T2));
    return {log_sum - std::log(static_cast<double>(n)), std::exp(2.0 * log_sum - log_sum2)};
  }
};

// The mean of the integrand over n points x from next_point(), in log space, kBatch points at
// a time (integrand_batch); the sums take the points in their order.
template <class NextPoint>
ShiftMean log_mean_over_points(const Plan& p, std::int64_t n, NextPoint&& next_point,
                               BatchBuffers& buf) {
  const int s = p.D - 1;
  ShiftSums sums;
  double f[kBatch];
  bool to_log[kBatch];
  for (std::int64_t i0 = 0; i0 < n; i0 += kBatch) {
    const int count = static_cast<int>(std::min<std::int64_t>(kBatch, n - i0));
    for (int i = 0; i < count; ++i) {
      const std::vector<double>& x = next_point();
      for (int k = 0; k < s; ++k)
        buf.w[static_cast<std::size_t>(k * kBatch + i)] =
            lattice_to_w(p.tent ? 1.0 - std::abs(2.0 * x[static_cast<std::size_t>(k)] - 1.0)
                                : x[static_cast<std::size_t>(k)]);
    }
    for (int i = count; i < kBatch; ++i)
      for (int k = 0; k < s; ++k) buf.w[static_cast<std::size_t>(k * kBatch + i)] = 0.5;
    integrand_batch(p, count, buf, f, to_log);
    for (int i = 0; i < count; ++i) {
      if (!to_log[i]) {
        sums.S += f[i];
        sums.S2 += f[i] * f[i];
        continue;
      }
      for (int k = 0; k < s; ++k)
        buf.point[static_cast<std::size_t>(k)] = buf.w[static_cast<std::size_t>(k * kBatch + i)];
      sums.add_log(log_integrand(p, buf.point.data(), buf.y.data()));
    }
  }
  return sums.mean(n);
}

// One randomly shifted estimate with n points: the Korobov lattice rule `rule` when given
// (rule->points == n), else the Kronecker sequence {i α + Δ} with Richtmyer's α (beyond the
// table's dimensions).
ShiftMean shifted_log_mean(const Plan& p, std::int64_t n, const LatticeRule* rule,
                           RandomStream& rng, BatchBuffers& buf, const std::vector<double>& alpha) {
  const int s = p.D - 1;
  std::vector<double> shift(static_cast<std::size_t>(s));
  for (int k = 0; k < s; ++k) shift[static_cast<std::size_t>(k)] = rng.uniform();
  if (rule != nullptr) {
    LatticePoints points(*rule, std::move(shift));
    return log_mean_over_points(
        p, n, [&]() -> const std::vector<double>& { return points.next(); }, buf);
  }
  std::vector<double> x = shift;
  bool first = true;
  return log_mean_over_points(
      p, n,
      [&]() -> const std::vector<double>& {
        if (!first)
          for (int k = 0; k < s; ++k) {
            double xk = x[static_cast<std::size_t>(k)] + alpha[static_cast<std::size_t>(k)];
            if (xk >= 1.0) xk -= 1.0;
            x[static_cast<std::size_t>(k)] = xk;
          }
        first = false;
        return x;
      },
      buf);
}

// The shifts of the final rule: their mean and the variance of that mean on the common scale
// exp(scale), and the smallest effective point count of a shift.
struct LatticeRun {
  double scale = -kInf, mu = 0.0, var = 0.0;
  double min_ess = 0.0;  // min over the final shifts of ShiftMean::ess
  std::int64_t points_per_shift = 0, samples = 0;
  int shifts = 0, levels = 0;
};

// Mean and variance of the mean over the shifts, on the common scale exp(max log).
void shift_statistics(const std::vector<ShiftMean>& shifts, LatticeRun& run) {
  run.scale = -kInf;
  run.min_ess = kInf;
  for (const ShiftMean& m : shifts) {
    run.scale = std::max(run.scale, m.log_mean);
    run.min_ess = std::min(run.min_ess, m.ess);
  }
  run.mu = run.var = 0.0;
  run.shifts = static_cast<int>(shifts.size());
  if (run.scale == -kInf) return;
  // Two passes: with a lattice the shifts can agree to 1e-10 relative, where Σv² − n·mean²
  // would cancel to rounding noise (or to 0).
  const double count = static_cast<double>(shifts.size());
  double sum = 0.0;
  for (const ShiftMean& m : shifts) sum += std::exp(m.log_mean - run.scale);
  run.mu = sum / count;
  double ss = 0.0;
  for (const ShiftMean& m : shifts) {
    const double v = std::exp(m.log_mean - run.scale) - run.mu;
    ss += v * v;
  }
  run.var = ss / (count - 1.0) / count;
}

// The next rule's size when the error `err` of a rule of n points misses the target `tol`:
// n (err / tol)^(1/α) with the rate α measured on the last two rules (clamped to [½, max_rate];
// 1 before there are two), times a margin for the noise of a 10-shift error, and at least 2n.
// Predicting the size instead of doubling cuts the discarded pilot work (the estimate uses the
// final rule's shifts alone) from about the final rule's cost to a fraction of it.
//  * No tent (max_rate 1: a lattice rule's error on a non-periodic integrand falls like 1/n):
//    margin 1.2, at most 64n.
//  * With the tent (max_rate 2): the rate can exceed 1 and varies along the sizes (P6, P7 and
//    random d = 3 polytopes: 0.7–1.9 between successive rules), so a jump predicted with α = 1
//    from 127 points overshot 2–4× (P6, P7 at 1e-5). At most 8n per step keeps the measured
//    rate local, and margin 1.0 (a miss costs one step of ≤ 8×): on 12 random d = 3 polytopes
//    and P6, P7 (scripts/compare_estimators' generator, seeds other than its own), at its two
//    error targets and 4 seeds, the geometric mean of the points used fell from 127 500 to
//    107 600 and their CPU time by 31 % (margin 1.2 and at most 8n: 113 500; margin 0.8: 103 100;
//    at most 4n: worse). Without the tent, margin 0.8 and at most 8n cost 1.4× the CPU time on
//    random d = 5, m = 10 polytopes.
std::int64_t next_rule_size(std::int64_t n, double err, double tol, std::int64_t prev_n,
                            double prev_err, bool tent) {
  const double max_rate = tent ? 2.0 : 1.0;
  double alpha = 1.0;
  if (prev_n > 0 && prev_err > 0.0 && err > 0.0 && n > prev_n)
    alpha = std::clamp(std::log(prev_err / err) / std::log(static_cast<double>(n) / prev_n), 0.5,
                       max_rate);
  const double margin = tent ? 1.0 : 1.2;
  const double growth =
      std::clamp(margin * std::pow(err / tol, 1.0 / alpha), 2.0, tent ? 8.0 : 64.0);
  return static_cast<std::int64_t>(std::ceil(growth * static_cast<double>(n)));
}

// The randomised lattice rule, grown until the error target or max_samples.
LatticeRun integrate_by_lattice(const Plan& plan, const EstimatorOptions& opt, RandomStream& rng) {
  const int R = opt.randomizations;
  const int s = plan.D - 1;
  const bool lattice = s <= lattice_rule_max_dims();
  std::vector<double> alpha(static_cast<std::size_t>(s));
  BatchBuffers buf(plan);
  for (int k = 0; k < s; ++k) alpha[static_cast<std::size_t>(k)] = richtmyer(k);
  std::int64_t target = std::max<std::int64_t>(1, opt.samples / R);
  // Shift estimates of the current rule only: when the rule grows, the earlier (pilot) shifts
  // are dropped rather than combined by their estimated variances as MVTDST does. Those
  // weights favour the level whose variance happened to come out small, which on skewed
  // integrands gave a confident wrong answer (verify study: 1 % off at a reported 0.03 %).
  std::vector<ShiftMean> shifts;
  LatticeRun run;
  std::int64_t n = 0, prev_n = 0;
  double prev_err = 0.0;
  for (;;) {
    LatticeRule rule;
    std::int64_t n_level = target;
    if (lattice) {
      rule = korobov_lattice_rule(target, s);
      n_level = rule.points;
    }
    if (n_level != n) shifts.clear();  // at the largest rule, shifts accumulate instead
    n = n_level;
    for (int r = 0; r < R; ++r)
      shifts.push_back(shifted_log_mean(plan, n, lattice ? &rule : nullptr, rng, buf, alpha));
    run.samples += n * R;
    ++run.levels;
    shift_statistics(shifts, run);
    run.points_per_shift = n;
    const double err_rel = run.mu > 0.0 ? 3.0 * std::sqrt(run.var) / run.mu : kInf;
    const double p = run.mu > 0.0 ? std::exp(run.scale + std::log(run.mu)) : 0.0;
    const double tol = std::max(opt.abs_error, opt.rel_error * p);
    const bool met = err_rel * p <= opt.abs_error || err_rel <= opt.rel_error;
    if (!opt.has_error_target() || met || run.samples + 2 * n * R > opt.max_samples) break;
    const double err = err_rel * p;
    const std::int64_t next = next_rule_size(n, err, tol, prev_n, prev_err, plan.tent);
    prev_n = n;
    prev_err = err;
    // Within max_samples: the largest size that fits (at least 2n, checked above).
    target = std::min(next, (opt.max_samples - run.samples) / R);
  }
  return run;
}

// genz's reliability rule (genz.hpp): the bar is trusted only inside the documented domain.
void apply_reliability_rule(const LatticeRun& run, MassEstimate& est) {
  if (!(est.relative_error <= kMaxTrustedRelativeError)) {
    est.mark_unreliable(
        "relative error above 10 %: outside the lattice's trusted domain, where the shifts' "
        "variance under-states the error of a rare-event integrand");
    return;
  }
  if (run.min_ess < kMinEffectivePoints) {
    est.mark_unreliable(
        "far-tail regime: fewer than 20 effective lattice points carry a shift's mass, so the "
        "shifts' variance does not bound the error");
  }
}

}  // namespace

GenzReduction genz_reduce(const LinearConstraints& white) {
  const int m = white.rows();
  const int d = white.dim();
  Eigen::MatrixXd C = white.A;
  Eigen::VectorXd lo = white.lower, hi = white.upper;
  Eigen::MatrixXd H = Eigen::MatrixXd::Identity(d, d);
  Eigen::VectorXd y = Eigen::VectorXd::Zero(d);
  int npiv = 0;
  const int steps = std::min(d, m);
  for (int i = 0; i < steps; ++i) {
    // GGE: the row whose interval, given the expected values y_<i, has the smallest mass.
    int best = -1;
    double best_lp = kInf;
    for (int r = i; r < m; ++r) {
      const double ss = C.row(r).segment(i, d - i).norm();
      if (ss <= kZeroTail) continue;
      const double s = C.row(r).head(i).dot(y.head(i));
      const double lp = log_normal_interval((lo[r] - s) / ss, (hi[r] - s) / ss);
      if (best < 0 || lp < best_lp) {
        best = r;
        best_lp = lp;
      }
    }
    if (best < 0) break;
    if (best != i) {
      C.row(i).swap(C.row(best));
      std::swap(lo[i], lo[best]);
      std::swap(hi[i], hi[best]);
    }
    // Householder reflection from the right: zero C(i, i+1..d−1).
    const int n = d - i;
    if (n > 1 && C.row(i).segment(i + 1, n - 1).squaredNorm() > 0.0) {
      Eigen::VectorXd v = C.row(i).segment(i, n).transpose();
      const double alpha = -std::copysign(v.norm(), v[0]);
      v[0] -= alpha;
      const double beta = 2.0 / v.squaredNorm();
      const Eigen::VectorXd Cv = C.block(i, i, m - i, n) * v;
      C.block(i, i, m - i, n).noalias() -= beta * Cv * v.transpose();
      const Eigen::VectorXd Hv = H.rightCols(n) * v;
      H.rightCols(n).noalias() -= beta * Hv * v.transpose();
      C.row(i).segment(i + 1, n - 1).setZero();
      C(i, i) = alpha;
    }
    // Expected value of y_i under its (pivot-row) conditional interval, for later choices.
    const double c = C(i, i);
    const double s = C.row(i).head(i).dot(y.head(i));
    double a = (lo[i] - s) / c, b = (hi[i] - s) / c;
    if (c < 0) std::swap(a, b);
    y[i] = truncated_mean(a, b);
    ++npiv;
  }
  // Last non-zero column of every row, then rows sorted by it (stable), normalised so that
  // the coefficient of their own variable is 1.
  std::vector<int> last(static_cast<std::size_t>(m));
  for (int r = 0; r < m; ++r) {
    int j = std::min(r, npiv - 1);
    if (r >= npiv) {
      j = npiv - 1;
      while (j > 0 && std::abs(C(r, j)) <= kZeroTail) --j;
    }
    last[static_cast<std::size_t>(r)] = j;
  }
  std::vector<int> order(static_cast<std::size_t>(m));
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return last[static_cast<std::size_t>(a)] < last[static_cast<std::size_t>(b)];
  });
  GenzReduction red;
  red.dim = npiv;
  red.coeffs = Eigen::MatrixXd::Zero(m, d);
  red.lower.resize(m);
  red.upper.resize(m);
  red.group.resize(static_cast<std::size_t>(m));
  red.group_begin.assign(static_cast<std::size_t>(npiv) + 1, 0);
  for (int k = 0; k < m; ++k) {
    const int r = order[static_cast<std::size_t>(k)];
    const int j = last[static_cast<std::size_t>(r)];
    const double c = C(r, j);
    red.coeffs.row(k).head(j) = C.row(r).head(j) / c;
    double a = lo[r] / c, b = hi[r] / c;
    if (c < 0) std::swap(a, b);
    red.lower[k] = a;
    red.upper[k] = b;
    red.group[static_cast<std::size_t>(k)] = j;
    ++red.group_begin[static_cast<std::size_t>(j) + 1];
  }
  for (int j = 0; j < npiv; ++j)
    red.group_begin[static_cast<std::size_t>(j) + 1] +=
        red.group_begin[static_cast<std::size_t>(j)];
  red.rotation = H;
  return red;
}

MassEstimate GenzEstimator::estimate_impl(const Gaussian& g, const LinearConstraints& region,
                                          RandomStream& rng, const WarmStart* /*warm*/,
                                          std::shared_ptr<const WarmStart>* /*setup*/) const {
  MassEstimate est;
  est.error_kind = ErrorKind::kThreeSigma;
  const WhiteRegion wr = normalized_white_region(g, region);
  if (wr.empty) {
    est.status = MassStatus::kEmpty;
    return est;
  }
  const GenzReduction red = genz_reduce(wr.constraints);
  const Plan plan = make_plan(red);
  if (plan.D == 0) {  // no constraint left
    est.probability = 1.0;
    est.log_probability = 0.0;
    est.error_kind = ErrorKind::kRounding;
    return est;
  }
  if (plan.D == 1) {
    std::vector<double> y(1, 0.0);
    // Nothing to integrate: one merged interval (exact).
    double a, b;
    group_interval(plan, 0, y.data(), a, b);
    est.error_kind = ErrorKind::kRounding;
    est.log_probability = log_normal_interval(a, b);
    if (est.log_probability == -kInf) {
      est.status = MassStatus::kEmpty;
      return est;
    }
    est.probability = std::exp(est.log_probability);
    est.relative_error = 1e-14;
    est.error = est.relative_error * est.probability;
    return est;
  }
  const LatticeRun run = integrate_by_lattice(plan, options(), rng);
  est.samples = run.samples;
  est.iterations = run.levels;
  if (!(run.mu > 0.0)) {
    // No lattice point fell inside: the estimate is 0 with no information on its error.
    est.probability = 0.0;
    est.log_probability = -kInf;
    est.relative_error = kInf;
    est.error = kInf;  // not 0: a zero estimate from a rare-event integrand is not certain
    est.mark_unreliable("no lattice point inside the region: a zero estimate without error");
    return est;
  }
  est.log_probability = run.scale + std::log(run.mu);
  est.probability = std::exp(est.log_probability);
  // At least the integrand's rounding (interval_linear's budget): where every shift gives the
  // same value (a constant integrand, P2b) their spread is 0 but the value is not exact.
  est.relative_error = std::max(3.0 * std::sqrt(run.var) / run.mu, kRoundingRelativeError);
  est.error = est.relative_error * est.probability;
  apply_reliability_rule(run, est);
  return est;
}

std::unique_ptr<MassEstimator> make_genz_estimator(const EstimatorOptions& options) {
  return std::make_unique<GenzEstimator>(options);
}

}  // namespace constellation
