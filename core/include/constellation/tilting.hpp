// Botev's minimax tilting (Botev, "The normal law under linear restrictions: simulation and
// estimation via minimax tilting", JRSS B 79 (2017) 125–148, arXiv:1603.04166), extended to
// regions with more rows than dimensions: the "tilting" mass estimator, and the exact
// accept–reject sampler that shares its set-up (the "tilting" truncated sampler).
//
// ── The published method (m ≤ d) ────────────────────────────────────────────────────────────
// Whiten x = μ + L z, z ~ N(0, I_n), so the region is {l ≤ B z ≤ u} with B = A L. Rotate
// z by an orthogonal Q built by Gram–Schmidt on the (unit-normalised) rows of B, taken in the
// GGE order (Gibson, Glasbey & Elston 1994; Botev's cholperm): at step k the pivot is the row
// whose conditional interval, given the truncated means ŷ_<k of the earlier pivots, has the
// smallest mass. With y = Q z ~ N(0, I) the rows become lower triangular, and after scaling
// each row by its diagonal (unit diagonal, the paper's "L̃ with ones on the diagonal"),
//     y_k ∈ [a_k(y_<k), b_k(y_<k)],   a_k, b_k affine in y_<k.
// The tilted proposal draws y_k ~ N(μ_k, 1) truncated to [a_k, b_k] in turn (μ_last = 0), and
// the importance weight is exp(ψ(y, μ)) with (paper eq. (7))
//     ψ(y, μ) = Σ_k [ μ_k²/2 − y_k μ_k + log(Φ(b_k − μ_k) − Φ(a_k − μ_k)) ].
// The tilt solves min_μ max_{y ∈ C} ψ (paper §3, Theorem 2): ψ is convex in μ and concave in y,
// and the saddle point solves the 2(r − 1) equations ∇_y ψ = 0, ∇_μ ψ = 0 (paper eq. (9)),
// which we solve by Newton with the analytic Jacobian (a Schur-complement solve: the μμ block
// is the diagonal of truncated-normal variances) and a backtracking line search on ‖∇ψ‖².
// Then ℓ̂ = mean exp(ψ(Y_i, μ*)) is unbiased, log ℓ̂ is a log-mean-exp, and ℓ ≤ exp(ψ*) with
// ψ* = ψ(y*, μ*) is a deterministic upper bound (paper eq. (10)). The accept–reject sampler
// accepts a proposal with probability exp(ψ(Y, μ*) − ψ*) and is exact (paper Algorithm 2);
// its acceptance rate is ℓ / exp(ψ*).
//
// Robustness. Feasibility: the GGE point ŷ (sequential truncated means) lies strictly inside
// the region whenever every interval met on the way is non-empty; otherwise a GLPK LP finds
// the point of largest inscribed-ball radius (radius ≤ 1e-9: the region is empty or of measure
// zero). Every LP goes through glpk_solve (lp.hpp: pivot limit, scaled and exact retries), and
// one it could not solve decides nothing: a facet LP then counts the row as a facet, a
// projection bound stays infinite, and a failed interior-point LP is followed by up to 64
// untilted proposals, the first that survives being the start; if none does, the region is
// kept with emptiness undecided (TiltingSetup::emptiness_undecided: μ* = 0 and the untilted
// bound, the estimate marked unreliable), never reported empty.
// When Newton fails — no convergence, a solution outside the region, or (m > d below) a
// saddle on a kink of the merged intervals, where ψ is not differentiable — a homotopy on ψ_τ,
// whose interval limits are log-sum-exp soft-max/soft-min of the rows' limits (temperature
// τ = 10⁻¹ … 10⁻⁸; smooth, still convex in μ and concave in y, and ψ_τ ≤ ψ), solves each stage
// by Newton from the previous one (a stage that fails is skipped: at large τ the lifted limits
// of many merged rows may exclude the start), or else by the reduced concave problem
// max_y φ_τ(y), φ_τ(y) = min_μ ψ_τ(y, μ): each inner minimum is a 1-D convex problem (the
// tilted truncated mean equals y_k) solved by safeguarded Newton, the outer one damped Newton
// ascent with Armijo backtracking; φ_τ = −∞ outside the region and tends to −∞ at its boundary
// (a log-barrier), so iterates stay interior, and its maximiser is the saddle point (∇φ = ∇_y ψ
// at μ(y), by the envelope theorem). Any μ keeps the estimator unbiased.
//
// The certified bound. ℓ ≤ sup_y exp ψ(y, μ) holds for every μ (the tilt only decides how
// tight), but ψ(y, μ) itself is that supremum only where y maximises the concave ψ(·, μ), i.e.
// where ∇_y ψ = 0: at a point that is not the saddle point it is no bound (a fuzz finding: KKT
// residual 2.7e4, ψ 3.05 nats below log ℓ). After Newton on the exact system
// (‖∇ψ‖_∞ ≤ 1e-10), ψ* = ψ(y*, μ*) is the supremum: the active pieces' ψ is concave in y,
// majorises ψ and is stationary at y*. Otherwise (a homotopy, or no convergence) ψ* is the
// smallest of concavity certificates, each valid at any point and tilt: ψ_m(y, μ*) plus the
// maximum of ∇ψ_m(y)·(y' − y) over a box containing the proposals' support, with ψ_m the active
// pieces' ψ at y*, or a smooth concave majorant of ψ(·, μ*) (each group's limits replaced by one
// convex combination of its pieces' limits) at the end of a Newton ascent with μ* fixed; and,
// for supports open where the gradient points, the same over a trust region of about one Newton
// unit around that end point, used when the majorant is below its centre value on the region's
// boundary (checked by the linearisation at each face centre); these at the solve's last point
// and at the end of every homotopy stage before it, the smallest winning with its (y, μ) as
// (y*, μ*): in a far tail a late stage can end on a tilt far looser than an earlier stage's (a
// fuzz finding: 225.7 nats against 0.05). If the untilted certificate is
// smaller, μ* = 0, whose weight is a product of probabilities, and ψ* = the log mass of the
// first group's interval. So every proposal's log-weight is ≤ ψ* (up to rounding) whatever the
// solve. Iterations of all stages are counted.
//
// ── The extension to m > d (and to rank(B) < m): merged-interval tilting ────────────────────
// Options considered (datasets/cdf-cases/README.md): (a) merged-interval tilting after Genz's
// reduction; (b) tilting on d primary rows times an indicator of the others. We use (a):
//  * Reduction. The GGE Gram–Schmidt runs over all m rows; a row whose residual (its part
//    orthogonal to the pivots so far) falls below 1e-10 after pivot k joins group k: it
//    constrains y_k given y_<k, like Genz's grouping by last non-zero column (qscmvnv, mvtnorm
//    MVSORT). r = number of pivots = rank(B) ≤ min(m, n); y_{r+1..n} are free N(0, 1).
//  * Merged intervals. Each y_k is drawn from N(μ_k, 1) truncated to
//    [max_{i ∈ G_k} a_i(y_<k), min_{i ∈ G_k} b_i(y_<k)], so every row is enforced exactly when
//    its last coordinate is drawn. A proposal never leaves the region; it can only die (weight
//    0) when a merged interval is empty because earlier coordinates stepped outside the
//    region's projection. ψ keeps the same form with a_k = max of affine (convex) and
//    b_k = min of affine (concave) functions; since log(Φ(b) − Φ(a)) is jointly concave,
//    decreasing in a and increasing in b, ψ stays concave in y and convex in μ: the minimax
//    theory (upper bound, exact sampler) carries over, with ψ only piecewise smooth. Saddle
//    points on kinks are common (the max of a min of concave pieces), hence the homotopy.
//  * Projection tightening. When rows were merged, 2r LPs give the bounding box of the region
//    in y coordinates; each bound is added (relaxed outward by 1e-5(1 + |v|), so it is valid
//    despite LP tolerances) to its coordinate's group. The added rows are redundant for the
//    region (so nothing changes in law) but make the early intervals equal to the exact
//    projections, which removes most dying proposals (d = 2: no proposal ever dies).
//  * Unbiasedness. For any μ, any ordering and any valid redundant rows, the proposal density
//    g is positive on the whole region and w = φ_n 1_C / g, so E_g[w] = ℓ exactly (dead
//    proposals have w = 0 and lie outside C). The upper bound ℓ ≤ sup_{y ∈ C} exp(ψ(y, μ))
//    holds for every μ, and the accept–reject sampler stays exact.
//  * Why not (b): the indicator wastes every proposal that violates a non-primary row, and its
//    tilt is optimised for the wrong (larger) region, so the relative error grows without bound
//    as the extra rows cut deeper — exactly the constellation's case, where each child adds one
//    row that cuts its parent. In (a) the rows that cut the most become pivots (GGE), and a
//    row enters the weight through an exact conditional probability instead of an indicator.
//  * Measured (tests/tilting_test.cpp, reports/REPORT.md): orderings P8 (m = 2d − 1) and
//    P9 (m = d(d − 1)/2) at d = 5, 10 and the far-tail triangles P5/P5b are reproduced within
//    their estimated relative errors; coverage of the reported errors is checked over seeds.
//
// Reliability rule (MassEstimate::reliability). Every weight lies in [0, U], U = exp(ψ*) (the
// bound above), so Var w ≤ ℓ (U − ℓ) and the relative standard error is at most
// √((U/ℓ − 1)/n): a certified bar, not only a sample one. The estimate is kOk unless a weight
// exceeded U (the saddle point is not the minimax one), every proposal died, the reported
// relative error exceeds 10 %, or that certified worst case √((U/ℓ̂ − 1)/n) exceeds 10 %.
// tilting-bound is a certified bound (kUpperBound) and always kOk.
//
// Randomised QMC (TiltingOptions::qmc, tilting_estimate_qmc). The proposal is a deterministic
// function of r − 1 uniforms when each coordinate is drawn by inversion, so the weights can be
// averaged over a randomly shifted lattice rule instead of iid points: each shifted rule is an
// unbiased estimate and independent shifts give the standard error. On the d = 10 orthant of
// mass 1e-20 (bench_samplers BM_TiltingTail1e20*) 24 shifts of 43 points (1032 proposals) had a
// worst actual error of 0.46 % over 200 seeds where 1000 iid proposals had 2.2 %, at the same
// cost per proposal. The reliability rule then counts shifts, not points (see the function):
// with U/ℓ = 1.2 there, 24 shifts certify the bar, 16 do not.
//
// Warm starts. A child region differs from its parent by one row. The set-up (a TiltingSetup,
// also a WarmStart) keeps the saddle point; for a child with the same Gaussian, Newton starts
// from the parent's point mapped through white coordinates (z* = Q_parentᵀ y*, then
// y0 = Q_child z*, and likewise for the tilt), falling back to the cold start (ŷ, 0).
// Given the set-up of the very same region and Gaussian, nothing is recomputed.
//
// Example:
//   auto setup = prepare_tilting(g, region);
//   MassEstimate m = tilting_estimate(*setup, 10000, rng);   // or TiltingEstimator
//   TiltingSampler sampler;                                 // exact iid draws
//   TruncatedDraws x = sampler.sample(g, region, 1000, rng, setup.get());
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "constellation/gaussian.hpp"
#include "constellation/linear_constraints.hpp"
#include "constellation/mass_estimator.hpp"
#include "constellation/rng.hpp"
#include "constellation/truncated_sampler.hpp"

namespace constellation {

struct TiltingOptions {
  int max_newton_iterations = 30;     // per Newton run on the 2(r − 1) saddle-point equations
  int max_fallback_iterations = 200;  // damped Newton ascent on φ(y) = min_μ ψ(y, μ)
  double tolerance = 1e-10;           // ‖∇ψ‖_∞ at which the saddle point counts as solved
  // LP bounding box of the region in the rotated coordinates, added as redundant rows when rows
  // were merged (see the header comment).
  bool tighten_projection = true;
  // With m > n rows, choose pivots among the facets (rows not redundant for the region, one LP
  // per row side) before the redundant rows, which are then merged where they cannot bind.
  bool prefer_facets = true;
  // Pivot limit of each of the set-up's GLPK solves; 0: glpk_solve's default (lp.hpp). Tests set
  // it small to exercise the path where an LP fails.
  int lp_iteration_limit = 0;
  // Estimator only: randomised quasi-Monte Carlo instead of plain Monte Carlo proposals
  // (tilting_estimate_qmc), with EstimatorOptions::randomizations independent shifts sharing
  // EstimatorOptions::samples points.
  bool qmc = false;
  // Names the invalid field and constraint; empty string when valid.
  std::string validate() const;
};

// How the saddle point was obtained.
enum class TiltingSolve {
  kTrivial,       // r ≤ 1 (one group): nothing to solve, the mass is a 1-D interval mass
  kNewton,        // Newton on the full system converged to a point inside the region
  kSmoothed,      // the saddle is on a kink: solved by the smoothing homotopy (Newton stages)
  kFallback,      // as kSmoothed, with the reduced concave ascent in some stage
  kNotConverged,  // neither converged: μ is the best found (estimates stay unbiased; ψ* is
                  // still a certified bound, possibly a loose one)
  kEmpty,         // the region is empty or of measure zero
};
std::string_view to_string(TiltingSolve s);

// The reordered, rotated region and its minimax-tilting saddle point. Immutable once built;
// shared between the estimator (its `setup` out-parameter), the sampler and child regions.
struct TiltingSetup final : WarmStart {
  using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  // Inputs, kept to recognise the same problem (reuse) and to map to action space.
  Eigen::MatrixXd region_A;
  Eigen::VectorXd region_lower, region_upper;
  Eigen::VectorXd mean;
  Eigen::MatrixXd cholesky;  // d × n

  TiltingSolve solve = TiltingSolve::kEmpty;
  int white_dim = 0;  // n, the rank of Σ
  int pivots = 0;     // r, the rank of the whitened rows
  // y = rotation · z, rotation r × n with orthonormal rows.
  Eigen::MatrixXd rotation;
  // Constraint pieces in group order: piece p (in group k, group_begin[k] ≤ p <
  // group_begin[k+1]) requires lower[p] ≤ coef.row(p).head(k) · y_<k + y_k ≤ upper[p].
  RowMatrix coef;
  Eigen::VectorXd lower, upper;
  std::vector<int> group_begin;  // size r + 1
  std::vector<int> piece_row;    // the region row of each piece; −1 for a projection bound
  int merged_rows = 0;           // rows beyond the r pivots (m > r)

  // Saddle point (sizes r; mu[r − 1] = 0 and y[r − 1] is unused by ψ).
  Eigen::VectorXd y_star, mu_star;
  double psi_star = -std::numeric_limits<double>::infinity();  // log of the upper bound
  double kkt_residual = 0.0;                                   // ‖∇ψ(y*, μ*)‖_∞
  int newton_iterations = 0;
  int fallback_iterations = 0;
  int lp_solves = 0;
  int lp_failures = 0;  // LPs that glpk_solve could not solve (kError): they decided nothing
  // An LP failed where it had to find a point of the region and no untilted proposal found one:
  // the region is kept (not kEmpty) with μ* = 0 and the untilted bound (kNotConverged), and the
  // tilting estimate is marked unreliable.
  bool emptiness_undecided = false;
  bool warm_started = false;  // Newton converged from the warm start

  bool is_empty() const { return solve == TiltingSolve::kEmpty; }
  // Whether this set-up was built for exactly this Gaussian and region.
  bool matches(const Gaussian& g, const LinearConstraints& region) const;
  // Merged interval [a_k, b_k] of group k given y_<k (y has at least k entries).
  void interval(int k, const double* y, double* a, double* b) const;
  // A strictly interior point of the region in white coordinates (n entries): the saddle point
  // completed by the truncated mean of the last coordinate (with emptiness_undecided the
  // sequential means, not necessarily inside). Precondition: !is_empty().
  Eigen::VectorXd interior_white_point() const;
};

// Builds the set-up: whitening, GGE reduction, projection tightening, feasibility, saddle
// point. `warm` may be any WarmStart (a TiltingSetup of the same region is reused as is; one
// of a parent region gives the Newton start). Shapes must already be valid (the estimator's
// and samplers' entry points validate them). The result is never null.
std::shared_ptr<const TiltingSetup> prepare_tilting(const Gaussian& g,
                                                    const LinearConstraints& region,
                                                    const TiltingOptions& options = {},
                                                    const WarmStart* warm = nullptr);

// One tilted proposal: fills y (r entries; the last one only if `sample_last`) and returns its
// log-weight ψ(y, μ*), −∞ if the proposal died (an empty merged interval).
double tilting_proposal(const TiltingSetup& s, RandomStream& rng, double* y, bool sample_last);

// The importance-sampling estimate from n proposals (relative error = one standard error of
// the weights' mean over the mean, from log-weights; error_kind kStandardError). For r ≤ 1 the
// value is exact (error 0, no samples).
MassEstimate tilting_estimate(const TiltingSetup& s, std::int64_t n, RandomStream& rng);

// The same estimator with randomised quasi-Monte Carlo proposals: the r − 1 sampled
// coordinates are drawn by inversion, y_k = μ_k + F⁻¹(u_k) with F the N(0, 1) law truncated to
// [a_k − μ_k, b_k − μ_k], at the points u of a Korobov lattice rule (lattice_rule.hpp) with
// the fewest points ≥ ⌈n / shifts⌉, randomly shifted (once per shift) and, when no group has
// several pieces (no merged interval, hence no kink), tent-transformed (u ↦ 1 − |2u − 1|,
// which keeps each point uniform and makes the integrand periodic, Hickernell 2002; genz.cpp
// says why not on kinks). Each point is a proposal of exactly the tilted law, so every shift's mean
// is unbiased and the `shifts` independent means give the standard error (error_kind
// kStandardError, `samples` = shifts × rule size). Where inversion would lose its accuracy (an
// interval whose tail masses cancel to below 1e-8 relative, or underflow) that coordinate is drawn
// by the exact sampler from rng instead, which keeps the law. The reliability rule is
// tilting_estimate's with the shift means in place of the weights: each lies in [0, U], so the
// certified worst case is √((U/ℓ̂ − 1)/shifts). Falls back to tilting_estimate when r − 1 exceeds
// the lattice table's dimensions. Needs shifts ≥ 2.
MassEstimate tilting_estimate_qmc(const TiltingSetup& s, std::int64_t n, int shifts,
                                  RandomStream& rng);

// ψ(y, μ) for y, μ of size r − 1, with its gradient F = (∂ψ/∂y, ∂ψ/∂μ) (size 2(r − 1)) and the
// symmetric Jacobian of F (the Hessian of ψ, blocks ordered (y, μ)) when the pointers are
// non-null. smoothing = 0: the exact merged intervals (the active rows' derivatives);
// smoothing = τ > 0: ψ_τ, whose limits are the log-sum-exp soft-max (soft-min) with
// temperature τ of the pieces' limits — smooth, still convex in μ and concave in y, and within
// τ log(pieces) of the exact limits (the solver's homotopy for kinks). Returns false (and
// ψ = −∞) when some interval is empty. Exposed for tests (finite-difference checks).
bool tilting_psi_system(const TiltingSetup& s, const Eigen::VectorXd& y, const Eigen::VectorXd& mu,
                        double* psi, Eigen::VectorXd* F, Eigen::MatrixXd* J,
                        double smoothing = 0.0);

// Mean and variance of N(0, 1) truncated to [c, d], stably for narrow and far-tail intervals
// (Gauss–Legendre moments on narrow intervals, closed forms elsewhere). Exposed for tests.
struct TruncatedMoments {
  double log_mass = 0.0;  // log(Φ(d) − Φ(c))
  double alpha = 0.0;     // φ(c) / (Φ(d) − Φ(c))
  double beta = 0.0;      // φ(d) / (Φ(d) − Φ(c))
  double mean = 0.0;      // α − β
  double mean_minus_c = 0.0;
  double d_minus_mean = 0.0;
  double variance = 1.0;
};
TruncatedMoments truncated_moments(double c, double d);

// The "tilting" mass estimator: Botev's importance-sampling estimate with EstimatorOptions::
// samples proposals, its relative error and the upper bound exp(ψ*) (log_upper_bound);
// `iterations` counts Newton plus fallback iterations.
class TiltingEstimator : public MassEstimator {
 public:
  explicit TiltingEstimator(EstimatorOptions options = {}, TiltingOptions tilting = {});
  std::string_view name() const override { return "tilting"; }
  bool supports_dimension(int d) const override { return d >= 1; }
  // A semidefinite Σ is handled in its rank-dimensional white coordinates.
  bool supports_semidefinite() const override { return true; }
  const TiltingOptions& tilting_options() const { return tilting_; }

 protected:
  MassEstimate estimate_impl(const Gaussian& g, const LinearConstraints& region, RandomStream& rng,
                             const WarmStart* warm,
                             std::shared_ptr<const WarmStart>* setup) const override;

 private:
  TiltingOptions tilting_;
};

// The factory entry of the "tilting" estimator (mass_estimator.cpp's table).
std::unique_ptr<MassEstimator> make_tilting_estimator(const EstimatorOptions& options);

// The "tilting-bound" estimator: the set-up only, no sampling. log_probability =
// log_upper_bound = ψ* (error kind kUpperBound; for one group the exact interval mass, kind
// kRounding). Paired with the tilted proposal (TiltingSampler) it gives N(x)1[x ∈ t]/g(x) ≤
// exp(ψ*) for every x (docs/design.md §3.5): ψ* is certified whatever the solve (see the top).
class TiltingBoundEstimator : public TiltingEstimator {
 public:
  explicit TiltingBoundEstimator(EstimatorOptions options = {}, TiltingOptions tilting = {})
      : TiltingEstimator(std::move(options), tilting) {}
  std::string_view name() const override { return "tilting-bound"; }

 protected:
  MassEstimate estimate_impl(const Gaussian& g, const LinearConstraints& region, RandomStream& rng,
                             const WarmStart* warm,
                             std::shared_ptr<const WarmStart>* setup) const override;
};
std::unique_ptr<MassEstimator> make_tilting_bound_estimator(const EstimatorOptions& options);

// The "tilting" sampler: exact iid draws by accept–reject with the tilted proposal (accept
// with probability exp(ψ(Y, μ*) − ψ*)). `warm` may be the set-up of this region (reused) or of
// a parent (warm start); past the deadline it stops with kTimeLimit (sample()). The acceptance
// rate is ℓ / exp(ψ*), so a loose certificate makes draws slow, never wrong; a deadline bounds
// them. proposals/accepted count the accept–reject steps; a proposal whose
// log-weight exceeds ψ* by more than rounding (which would mean the bound certificate is wrong)
// is counted in TruncatedDraws::bound_violations.
class TiltingSampler : public TruncatedSampler {
 public:
  explicit TiltingSampler(SamplerOptions options = {}, TiltingOptions tilting = {});
  std::string_view name() const override { return "tilting"; }
  bool supports_dimension(int d) const override { return d >= 1; }
  bool is_exact() const override { return true; }
  // The same as sample() with an explicit set-up (which must match g and region; not checked
  // again: the walk's bound trials call it once per proposal) and the same deadline.
  TruncatedDraws sample_with(const TiltingSetup& setup, const Gaussian& g, int n, RandomStream& rng,
                             std::int64_t deadline_us = 0) const;

 protected:
  TruncatedDraws sample_impl(const Gaussian& g, const LinearConstraints& region, int n,
                             RandomStream& rng, const WarmStart* warm,
                             std::int64_t deadline_us) const override;

 private:
  TiltingOptions tilting_;
};

}  // namespace constellation
