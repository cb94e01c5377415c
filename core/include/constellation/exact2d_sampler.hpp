// The "exact-2d" truncated sampler: exact iid draws from N(μ, Σ) restricted to a polytope for
// d ≤ 2, by inverse transform in white coordinates (x = μ + L z, z ~ N(0, I)):
//   1. z1 from its marginal under the truncated law, f(z1) ∝ φ(z1) (Φ(b(z1)) − Φ(a(z1))),
//      where [a(z1), b(z1)] is the slice of the region at z1 (a = max of affine functions,
//      b = min of affine functions: f is log-concave by Prékopa's theorem). Its CDF is
//      tabulated once per region in log space — scaled by the mode, split at the slice's
//      breakpoints (where the active rows change, so that f is analytic on each piece), each
//      piece integrated by adaptive 20-point Gauss–Legendre to relative 1e-14 per cell (or
//      1e-12 of the whole table, where rounding of the slice limits rules out more), with cells
//      fine enough for the 8-point rule too — and inverted per draw by safeguarded Newton on the
//      8-point partial integral of one table cell, from an exponential-model first guess.
//   2. z2 from N(0, 1) truncated to [a(z1), b(z1)] (Botev's trandn, normal.hpp).
// The marginal is cut where log f falls 70 below its maximum (concavity bounds the mass cut
// off by e^{−70} relative), so the law is exact to quadrature accuracy, also far in the tails
// (the log-space table needs no representable probability). For d = 1 (or rank Σ = 1) it is
// a single truncated normal on the merged interval.
//
// "envelope-2d" (Exact2dDraw::kEnvelope) draws z1 by accept–reject instead of the table, for
// regions that serve one or a few draws (a fresh tree per environment step): log f is concave,
// so every tangent line of it lies above it; three tangents (at the mode and at a point on
// each side where log f has fallen by about 1) give a piecewise-exponential envelope h ≥ f,
// sampled in closed form, and z1 ~ h is kept with probability f(z1)/h(z1). The law is f
// exactly, whatever the tangent points (they only set the acceptance rate, ≈ 0.8 for a
// Gaussian-like marginal); everything is in log space relative to the envelope, so far tails
// cost the same. Set-up: the slice lines, a point near the mode (golden section to 1e-4 of its
// bracket), 3–10 density evaluations: a few microseconds, against hundreds for the table. If the
// envelope cannot be built (a tangent that does not decay towards an infinite end, which concavity
// excludes up to rounding) the table is built instead.
//
// Example:
//   Exact2dSampler s;
//   TruncatedDraws x = s.sample(g, region, 1000, rng);  // 2 × 1000, iid
#pragma once

#include <Eigen/Core>
#include <vector>

#include "constellation/rng.hpp"
#include "constellation/truncated_sampler.hpp"

namespace constellation {

// How the marginal of z1 is drawn: inverse CDF from a table (set-up ~100 µs, then cheap
// draws) or accept–reject from a tangent envelope (set-up ~ a few µs).
enum class Exact2dDraw { kTable, kEnvelope };

// The marginal law of z1 for z ~ N(0, I₂) restricted to {lower ≤ B z ≤ upper} (B is m × 2).
class SliceMarginal2d {
 public:
  SliceMarginal2d(const Eigen::MatrixXd& B, const Eigen::VectorXd& lower,
                  const Eigen::VectorXd& upper, Exact2dDraw method = Exact2dDraw::kTable);

  // No mass: empty, or measure zero (a segment or a point).
  bool empty() const { return empty_; }
  Exact2dDraw method() const { return method_; }
  // log P(z ∈ region) (finite far below the smallest double). −∞ when empty; NaN under
  // kEnvelope (not integrated: the envelope needs no normaliser).
  double log_mass() const { return log_mass_; }
  // log f(z1) and its derivative (at a kink: a one-sided derivative, a supergradient of the
  // concave log f). −∞ outside the support.
  double log_density_slope(double z1, double* slope) const;
  // log of the unnormalised marginal density log(φ(z1)(Φ(b) − Φ(a))), −∞ outside the support.
  double log_density(double z1) const;
  // The slice [a(z1), b(z1)] of z2 (a ≥ b outside the support).
  void slice(double z1, double* a, double* b) const;
  // Support [lo, hi] of z1 (may be infinite) and the tabulated range (finite).
  double support_lower() const { return support_lo_; }
  double support_upper() const { return support_hi_; }
  // Marginal CDF of z1 under the truncated law, from the table (0 below, 1 above the range).
  // kTable only (NaN under kEnvelope).
  double cdf(double z1) const;
  // log ∫h of the envelope (kEnvelope, else NaN): the acceptance rate is exp(log P − this).
  double envelope_log_mass() const;
  // One exact draw of (z1, z2). Precondition: !empty().
  Eigen::Vector2d sample(RandomStream& rng) const;
  // Number of table cells (for tests and benchmarks).
  int cells() const { return static_cast<int>(knots_.size()) - 1; }

 private:
  struct Line {
    double c0, c1;  // value c0 + c1 z1
  };
  double scaled_density(double z1) const;                 // exp(log f(z1) − log f_max)
  double partial_integral(double from, double to) const;  // 20-point rule
  double quick_integral(double from, double to) const;    // 8-point rule (within one cell)
  void tabulate(double lo, double hi, const std::vector<double>& breaks);
  void build_table(double mode, const std::vector<double>& breaks);
  bool build_envelope(double mode);
  double envelope_draw(RandomStream& rng) const;  // one accepted z1 (kEnvelope)
  // One tangent piece of the envelope: log h(z) = value + slope (z − at) on [from, to].
  struct Piece {
    double from, to, at, value, slope, log_mass;
  };

  std::vector<Line> lower_lines_, upper_lines_;
  double z1_lo_, z1_hi_;  // limits from rows without a z2 coefficient
  double support_lo_ = 0.0, support_hi_ = 0.0;
  double log_max_ = 0.0;  // log f at the mode
  double log_mass_;
  bool empty_ = true;
  std::vector<double> knots_;         // table cell ends
  std::vector<double> cumulative_;    // ∫ scaled density from knots_[0] to knots_[i]
  std::vector<double> knot_density_;  // scaled density at the knots
  Exact2dDraw method_ = Exact2dDraw::kTable;
  std::vector<Piece> pieces_;       // kEnvelope
  std::vector<double> piece_cdf_;   // cumulative normalised piece masses
  double envelope_log_mass_ = 0.0;  // log ∫h
};

// "exact-2d" (kTable) and "envelope-2d" (kEnvelope): the same law, two ways of drawing z1.
class Exact2dSampler : public TruncatedSampler {
 public:
  // Throws InvalidInput naming the invalid option.
  explicit Exact2dSampler(SamplerOptions options = {}, Exact2dDraw method = Exact2dDraw::kTable);
  std::string_view name() const override {
    return method_ == Exact2dDraw::kTable ? "exact-2d" : "envelope-2d";
  }
  bool supports_dimension(int d) const override { return d >= 1 && d <= 2; }
  bool is_exact() const override { return true; }

 protected:
  // Throws InvalidInput for d > 2. proposals = accepted = number of draws.
  TruncatedDraws sample_impl(const Gaussian& g, const LinearConstraints& region, int n,
                             RandomStream& rng, const WarmStart* warm,
                             std::int64_t deadline_us) const override;

 private:
  Exact2dDraw method_;
};

}  // namespace constellation
