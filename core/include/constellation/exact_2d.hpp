// exact-2d: Gaussian masses of polygons in two dimensions (docs/design.md §4;
// datasets/cdf-cases/README.md "Estimators", item 2).
//
// In white coordinates z ~ N(0, I₂) every finite limit of a unit row is a half-plane
// n·z ≤ c. The polygon is kept as its edges, each an interval [s₀, s₁] of the line
// {c n + s τ}, τ = n rotated by +90° (s = ±∞ for unbounded edges, so unbounded regions are
// handled exactly, without a clipping box). Two paths:
//
//   "owens-t"  signed triangles from the origin (Owen 1956, §2; DiDonato, Jarnagin & Hageman
//              1980). The right triangle with vertices 0, F = c n (the foot of the
//              perpendicular) and F + s τ has mass  atan(s/h)/(2π) − T(h, s/h),  h = |c|,
//              because T(h, a) = P(X > h, 0 < Y < a X) and the wedge {0 < Y < a X, X > 0}
//              has mass atan(a)/(2π). An edge contributes sign(c)·[G(h, s₁) − G(h, s₀)];
//              the atan parts sum to the winding angle of the boundary, so that
//                P = 1[0 ∈ P] − Σ_edges sign(c) [T(h, s₁/h) − T(h, s₀/h)],
//              with T(h, ±∞) = ±Φ(−h)/2 for unbounded edges. When the origin lies on the
//              boundary the atan form is used edge by edge, plus the sector at infinity.
//              Absolute error ~1e-16 per term; relative accuracy degrades for small masses.
//   "log-quadrature"  for far tails: with u the direction of the polygon's closest point and
//              w ⊥ u, P = ∫ φ(t) [Φ(r₊(t)) − Φ(r₋(t))] dt over the polygon's extent in t. The
//              log-integrand is concave (Prékopa), so its maximum M is found by golden
//              section; exp(log-integrand − M) is integrated by globally adaptive
//              Gauss–Kronrod (21 points, adaptive_quadrature.hpp) from pieces split at the
//              vertices and at the maximum. log P = M + log I
//              keeps full relative accuracy far below the smallest double (cdf-cases P5b).
//   "interval" when all edges are parallel (a strip or a half-plane): log_normal_interval.
//
// The automatic choice: log-quadrature when the polygon's distance from the mean exceeds
// kExact2dTailDistance (in white units) or the Owen's-T sum is below kExact2dTailMass.
#pragma once

#include <memory>

#include "constellation/mass_estimator.hpp"

namespace constellation {

inline constexpr double kExact2dTailDistance = 5.0;
inline constexpr double kExact2dTailMass = 1e-7;

enum class Exact2dPath { kAuto, kOwensT, kLogQuadrature };

class Exact2dEstimator final : public MassEstimator {
 public:
  explicit Exact2dEstimator(EstimatorOptions options, Exact2dPath path = Exact2dPath::kAuto)
      : MassEstimator(options), path_(path) {}
  std::string_view name() const override { return "exact-2d"; }
  bool supports_dimension(int d) const override { return d == 2; }
  std::string_view dimension_domain() const override { return "d = 2"; }

 protected:
  MassEstimate estimate_impl(const Gaussian& g, const LinearConstraints& region, RandomStream& rng,
                             const WarmStart* warm,
                             std::shared_ptr<const WarmStart>* setup) const override;

 private:
  Exact2dPath path_;
};

std::unique_ptr<MassEstimator> make_exact_2d_estimator(const EstimatorOptions& options);

// Owen's T function T(h, a) = (1/2π) ∫₀^a exp(−h²(1+x²)/2)/(1+x²) dx for any h and a,
// a = ±∞ allowed (T(h, ±∞) = ±Φ(−|h|)/2). Patefield & Tandy (2000), "Fast and accurate
// calculation of Owen's T function", J. Stat. Softw. 5(5): methods T1–T6 selected by (h, a),
// with the orders of Boost.Math's 53-bit table (boost/math/special_functions/owens_t.hpp),
// evaluated in double with std::erfc: absolute error ~1e-16, about 10× faster than Boost's
// default (which promotes double to long double).
double owens_t(double h, double a);

// Mass of the region l ≤ B z ≤ u for z ~ N(0, I₂), B with unit rows (as produced by
// normalized_white_region), through the given path (kAuto: as the estimator).
MassEstimate exact_2d_white_mass(const LinearConstraints& white, Exact2dPath path);

// Reference for d = 3 (datasets/cdf-cases/README.md P6, P7): in white coordinates, adaptive
// Gauss–Kronrod over z₃ of the exact 2-D mass of each slice, split at the z₃-coordinates of the
// polytope's vertices (where the slice changes shape), globally adaptive (adaptive_quadrature.hpp).
// Requested relative accuracy 1e-10, floored at the slices' own rounding integrated over z₃,
// ∫ φ(t) err₂(t) dt (owens-t slices: ~1e-15 absolute each; far-tail slices by log-quadrature:
// relative), which is also the floor of the reported error. Typically 100–500 slice masses
// (milliseconds); for tests, benchmarks and the verify study, not registered as an estimator.
MassEstimate exact_3d_by_slices(const Gaussian& g, const LinearConstraints& region);

}  // namespace constellation
