// The bounding engine behind make_bounder() (bounds.hpp): interval arithmetic and DeepPoly
// (Singh, Gehr, Püschel, Vechev, "An abstract domain for certifying neural networks", POPL
// 2019) over the suffix of the network that starts at a star's position, optionally
// concretised on the star's polytope by LP.
//
// What is computed, for a star at layer L with map x ↦ M x + v on P (star.hpp):
//   * layer L is exact in x: its box ranges are those of M x + v over P's box; in a hidden
//     layer the open neurons get the ReLU relaxation, fixed ones are exact (their row already
//     is the post-activation value on P). At the root (L = −1) the map is the identity.
//   * every later layer k gets pre-activation bounds: interval arithmetic from layer k−1's
//     bounds, intersected (DeepPoly only) with the symbolic bounds obtained by full
//     back-substitution of z_k through every relaxed layer down to M x + v, concretised on the
//     box (Singh et al. §4: back-substitution to the input layer, not a forward pass of
//     symbolic bounds, which loses the cancellation between paths). Relaxation of an unstable
//     ReLU h = max(0, z), l < 0 < u (Singh et al. Fig. 4 / Eq. for ReLU): upper h ≤ u (z − l) /
//     (u − l); lower h ≥ λ z with λ = 1 if u > −l else 0 (the smaller-area choice); stable
//     neurons (l ≥ 0 or u ≤ 0) exact.
//   * Intersection with interval bounds at every layer makes DeepPoly never looser than
//     interval (interval arithmetic is monotone, and it is run on the intersected bounds).
//   * LP concretisation ("deeppoly-lp"): the final linear bounds, and the current layer's open
//     pre-activations (their exact range over P, which tightens the relaxations of layer L,
//     where most of the gain is), are minimised over P by a LinearOracle. An LP value is used
//     only through a dual certificate (below), so that the solver's tolerances never make a
//     bound unsound. Hidden layers after L stay box-concretised: 2 LPs per neuron of every
//     layer is the "exact LP per neuron" strategy, far more expensive. Because DeepPoly is not
//     monotone in its input bounds (λ may switch), the LP-tightened pass is intersected with
//     the plain box pass, so "deeppoly-lp" is never looser than "deeppoly".
//
// Soundness in floating point (docs/design.md §2): every concretised bound is widened outward by
//   relative_margin · magnitude + kBoundMarginAbsolute,
// where `magnitude` is the value of the same computation with every quantity replaced by its
// absolute value (for a neuron of layer k: |W_k| m_{k−1} + |b_k|, m_{k−1} the magnitudes of
// layer k−1's values including the relaxation offsets; for an LP certificate the terms listed
// at certify_minimum()). The standard bound on dot products, |fl(a·b) − a·b| ≤ γ_n |a|·|b|
// with γ_n = n u / (1 − n u), u = 2⁻⁵³ (Higham, Accuracy and Stability of Numerical
// Algorithms, 2002, §3.1), applied to every product of the back-substitution, bounds the total
// rounding error by γ_N · magnitude with N ≈ the sum of the widths of the layers crossed plus d
// plus a few operations per layer. relative_margin() returns max(kBoundMargin, 4 u (N + 16)),
// N = d + Σ (width + 4) over the layers from the star's layer to the output.
// Why a margin and not directed rounding (std::fesetround): DeepPoly's coefficients are sums
// of mixed-sign products, for which no single rounding direction gives a bound (it would need
// interval-valued coefficients, as ERAN's sound floating-point DeepPoly uses); GCC also does
// not honour the rounding mode without -frounding-math, and Eigen's kernels reorder sums.
// The margin costs one extra magnitude sweep per layer, fused with interval arithmetic.
//
// Example:
//   DeepPolyBounder dp(DeepPolyOptions{});                // "deeppoly"
//   OutputBounds b = dp.bound(net, star);                 // b.lower[0] ≤ f(x) ≤ b.upper[0]
//   LayerBoundsTrace trace;
//   dp.bound_traced(net, star, &trace);                   // plus every layer's bounds
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "constellation/bounds.hpp"
#include "constellation/lp.hpp"
#include "constellation/network.hpp"
#include "constellation/polytope.hpp"
#include "constellation/star.hpp"

namespace constellation {

// Relative outward margin (fraction of the magnitude of the computation, see above). It
// exceeds 4 u (N + 16), a factor 4 over γ_N, for N up to ~2200 neurons crossed; larger N grow
// the margin (relative_margin()).
inline constexpr double kBoundMargin = 1e-12;
// Absolute outward margin: covers gradual underflow (absolute error ≤ 2⁻¹⁰⁷⁵ per operation),
// the only rounding error that the relative margin does not.
inline constexpr double kBoundMarginAbsolute = 1e-300;
// A constraint is a candidate for the dual certificate of an LP minimum when its slack at the
// solver's argmin is below this fraction of its scale (1 + |b_i| + |a_i|·|x|). A spurious
// candidate costs no soundness (any y ≥ 0 certifies a bound) but may cost y_i · slack_i of
// tightness, so the tight tolerance is tried first and the loose one (for solvers whose
// argmin is less accurate, e.g. GLPK's 1e-7 feasibility tolerance) only when the first
// certificate falls short of the solver's value; the better of the two is kept.
inline constexpr double kCertificateActiveTolerance = 1e-9;
inline constexpr double kCertificateLooseTolerance = 1e-6;

// Relative margin for bounding the suffix of `net` after `layer` in dimension d.
double relative_margin(const Network& net, int layer, int d);

struct DeepPolyOptions {
  // False: interval arithmetic only (the "interval" method). True: DeepPoly back-substitution,
  // intersected with interval bounds.
  bool back_substitution = true;
  // Concretise the final linear bounds on the polytope by LP (needs back_substitution, or a
  // leaf star where the output is the exact affine map).
  bool lp_output = false;
  // Replace the box ranges of the current layer's open pre-activations by their range over P
  // (LP); tightens the relaxations of the current layer.
  bool lp_current_layer = false;
  // LinearOracle name (lp.hpp) used when an LP option is on.
  std::string oracle = "auto";

  // Throws InvalidInput naming the invalid field.
  void validate() const;
};

// Pre-activation bounds of every layer from the star's layer to the output, as computed by the
// main pass of a bound() call: lower[i], upper[i] belong to layer first_layer + i (entry 0: the
// ranges of the star's rows M x + v; at the root, first_layer = −1 and that is the input box).
// The last entry is the output bounds of that pass; with LP tightening of the current layer,
// bound() further intersects them with a pass on the box ranges, so its result can be tighter.
struct LayerBoundsTrace {
  int first_layer = -1;
  std::vector<Eigen::VectorXd> lower;
  std::vector<Eigen::VectorXd> upper;
};

// One class for the three methods: options pick interval / DeepPoly and the concretisation.
// bound() is safe to call concurrently on one object (scratch space is thread-local; the
// oracle is thread-safe, lp.hpp).
class DeepPolyBounder final : public Bounder {
 public:
  explicit DeepPolyBounder(DeepPolyOptions options);
  // "interval", "deeppoly", "deeppoly-lp" for the options make_bounder() uses; other
  // combinations are named after their parts (e.g. "interval-lp-layer", "deeppoly-lp-output").
  std::string_view name() const override { return name_; }
  OutputBounds bound(const Network& net, const Star& s) const override;
  // bound() that also reports every layer's bounds (trace may be null).
  OutputBounds bound_traced(const Network& net, const Star& s, LayerBoundsTrace* trace) const;
  const DeepPolyOptions& options() const { return options_; }

 private:
  DeepPolyOptions options_;
  std::string name_;
  std::unique_ptr<LinearOracle> oracle_;  // null without LP options
};

// Sound LP concretisation. From a solver's minimiser x* of g·x over P, candidate active
// constraints S (rows and box faces with small slack, see kCertificateActiveTolerance) and a
// non-negative least-squares solve give multipliers y ≥ 0 for the rows of S with
// g + A_Sᵀ y ≈ 0 up to box-face multipliers, and the bound is the Lagrangian dual value
//   L(y) = −b_S·y + g0 + Σ_j min(r_j l_j, r_j u_j),  r = g + A_Sᵀ y,
// valid for every y ≥ 0 (weak duality with the box kept explicit: Neumaier & Shcherbina, "Safe
// bounds in linear and mixed-integer linear programming", Math. Program. 99, 2004). So the
// solver's value is never trusted: its tolerances (GLPK's 1e-7, the polygon's vertex merging)
// cost tightness, not soundness. L(y) is widened by relative · (coefficient_magnitude +
// |b_S|·y + (|g| + |A_S|ᵀ y)·max(|l|, |u|) + |g0|) + kBoundMarginAbsolute, where
// coefficient_magnitude bounds the rounding error already present in (g, g0).
// Returns −∞ when the result is not kOptimal (the caller keeps its box bound).
double certify_minimum(const Polytope& P, const Eigen::Ref<const Eigen::VectorXd>& g, double g0,
                       const LpResult& solved, double coefficient_magnitude, double relative);

// [lower, upper] of g·x + g0 over P: one oracle minimize_maximize() call, both sides certified
// and intersected with the (sound, widened) box range. An empty P (kInfeasible) gives the box
// range (any enclosure is valid for an empty set).
Interval certified_range(const LinearOracle& oracle, const Polytope& P,
                         const Eigen::Ref<const Eigen::VectorXd>& g, double g0,
                         double coefficient_magnitude, double relative);

}  // namespace constellation
