// Globally adaptive Gauss–Kronrod quadrature (21 points), as QUADPACK's QAG (Piessens, de
// Doncker-Kapenga, Überhuber & Kahaner 1983, "QUADPACK", §2.2): the interval with the largest
// error estimate is bisected until the summed error meets the tolerance or the interval budget
// is spent. The exact references (exact-1d's one-factor integral, exact-2d's log-quadrature
// path, exact_3d_by_slices) integrate through it.
//
// Why not boost::math::quadrature::gauss_kronrod<double, 21>::integrate (Boost 1.74, Debian 12):
// it compares the error of the rule on the reference interval [−1, 1], not scaled by the
// interval's half-width, with a tolerance that is, and it floors that error at 2ε|K|. On an
// interval narrower than ≈ 4ε/tol (1e-4 at tol = 1e-11) the test can never pass and the
// recursion runs to its depth limit: exact-2d spent 344 000 evaluations (40 ms) on the mass of
// a 1e-4-wide triangle, and a verify full-tier d = 3 case 40 minutes on 12 references whose
// slices end in such triangles. Its reported error is off by the same factor. Only Boost's
// table of nodes and weights is used here.
//
// Error estimate per interval: |K₂₁ − G₁₀| · (b − a)/2, floored at 50 ε times the rule applied
// to |f| (QUADPACK's rounding floor), so that rounding noise does not count as convergence
// failure forever: the budget bounds the work in any case, and `status` says which stop it was.
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <string>

namespace constellation {

struct QuadratureOptions {
  // Stop when the summed error ≤ max(absolute_tolerance, relative_tolerance · |value|).
  double absolute_tolerance = 0.0;
  double relative_tolerance = 1e-10;
  // Bisections at most this many intervals in all (each costs 42 evaluations).
  int max_intervals = 1000;

  // Empty when valid, else what is wrong ("relative_tolerance must be ≥ 0, got -1").
  std::string validate() const;
};

enum class QuadratureStatus {
  kConverged,      // the summed error meets the tolerance
  kIntervalLimit,  // max_intervals reached; value and error are still the best estimates
};

struct QuadratureResult {
  double value = 0.0;
  double error = 0.0;  // summed error estimate (absolute)
  double l1 = 0.0;     // the rule applied to |f|: ∫|f| estimate, the scale of rounding
  std::int64_t evaluations = 0;
  int intervals = 0;  // intervals of the final partition
  QuadratureStatus status = QuadratureStatus::kConverged;
};

// One 21-point Kronrod rule on [a, b] with its scaled error estimate.
QuadratureResult gauss_kronrod_21(const std::function<double(double)>& f, double a, double b);

// ∫ f over [breaks.front(), breaks.back()], the breaks (sorted, finite, at least two) being the
// initial partition: put them where f has kinks or jumps. Zero-width pieces are skipped.
// Throws InvalidInput on invalid options or breaks.
QuadratureResult integrate_adaptive(const std::function<double(double)>& f,
                                    std::span<const double> breaks,
                                    const QuadratureOptions& options = {});

// Same over a single interval [a, b].
QuadratureResult integrate_adaptive(const std::function<double(double)>& f, double a, double b,
                                    const QuadratureOptions& options = {});

}  // namespace constellation
