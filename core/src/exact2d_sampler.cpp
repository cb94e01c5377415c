// Exact inverse-transform sampling of a 2-D truncated Gaussian: see exact2d_sampler.hpp.
#include "constellation/exact2d_sampler.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <boost/math/quadrature/gauss.hpp>
#include <cassert>
#include <cmath>
#include <limits>

#include "constellation/error.hpp"
#include "constellation/golden_section.hpp"
#include "constellation/linear_constraints.hpp"
#include "constellation/normal.hpp"

namespace constellation {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kLogSqrt2Pi = 0.91893853320467274178032973640562;
// The marginal is tabulated where log f ≥ log f_max − kCut; by concavity the rest has relative
// mass below e^{−kCut}.
constexpr double kCut = 70.0;
constexpr double kCellTolerance = 1e-14;  // relative agreement of one cell against its halves
// Safety net on the table: far beyond what a log-concave marginal with its breakpoints needs
// (typically tens of cells); reaching it means the tolerance met rounding noise.
constexpr int kMaxCells = 1 << 14;
constexpr double kEps = std::numeric_limits<double>::epsilon();

// N-point Gauss–Legendre on [0, 1] from Boost.Math's rule on [−1, 1] (N even: no centre node).
template <int N>
struct Rule {
  std::array<double, N> x, w;
  Rule() {
    using G = boost::math::quadrature::gauss<double, N>;
    for (int i = 0; i < N / 2; ++i) {
      x[2 * i] = 0.5 * (1.0 - G::abscissa()[i]);
      x[2 * i + 1] = 0.5 * (1.0 + G::abscissa()[i]);
      w[2 * i] = w[2 * i + 1] = 0.5 * G::weights()[i];
    }
  }
};
const Rule<20>& rule20() {
  static const Rule<20> r;
  return r;
}
const Rule<8>& rule8() {
  static const Rule<8> r;
  return r;
}

}  // namespace

SliceMarginal2d::SliceMarginal2d(const Eigen::MatrixXd& B, const Eigen::VectorXd& lower,
                                 const Eigen::VectorXd& upper, Exact2dDraw method)
    : z1_lo_(-kInf), z1_hi_(kInf), log_mass_(-kInf), method_(method) {
  assert(B.cols() == 2 && lower.size() == B.rows() && upper.size() == B.rows());
  for (Eigen::Index i = 0; i < B.rows(); ++i) {
    const double b1 = B(i, 0), b2 = B(i, 1), l = lower[i], u = upper[i];
    const double norm = std::hypot(b1, b2);
    if (norm == 0.0) {
      if (!(l <= 0.0 && 0.0 <= u)) return;  // never satisfied: empty
      continue;
    }
    if (std::abs(b2) <= 1e-14 * norm) {
      // A row on z1 alone.
      double lo = l / b1, hi = u / b1;
      if (b1 < 0) std::swap(lo, hi);
      z1_lo_ = std::max(z1_lo_, lo);
      z1_hi_ = std::min(z1_hi_, hi);
      continue;
    }
    const double slope = -b1 / b2;
    const double from_l = l / b2, from_u = u / b2;
    if (b2 > 0) {
      if (std::isfinite(l)) lower_lines_.push_back({from_l, slope});
      if (std::isfinite(u)) upper_lines_.push_back({from_u, slope});
    } else {
      if (std::isfinite(u)) lower_lines_.push_back({from_u, slope});
      if (std::isfinite(l)) upper_lines_.push_back({from_l, slope});
    }
  }
  if (!(z1_lo_ < z1_hi_)) return;

  // Breakpoints of the slice: where two lower lines, two upper lines, or a lower and an upper
  // line cross. Between consecutive ones the active rows are fixed and f is analytic.
  std::vector<double> breaks;
  auto cross = [&](const Line& p, const Line& q) {
    if (p.c1 == q.c1) return;
    const double z = (q.c0 - p.c0) / (p.c1 - q.c1);
    if (std::isfinite(z) && z > z1_lo_ && z < z1_hi_) breaks.push_back(z);
  };
  for (size_t i = 0; i < lower_lines_.size(); ++i)
    for (size_t j = i + 1; j < lower_lines_.size(); ++j) cross(lower_lines_[i], lower_lines_[j]);
  for (size_t i = 0; i < upper_lines_.size(); ++i)
    for (size_t j = i + 1; j < upper_lines_.size(); ++j) cross(upper_lines_[i], upper_lines_[j]);
  for (const Line& p : lower_lines_)
    for (const Line& q : upper_lines_) cross(p, q);
  std::sort(breaks.begin(), breaks.end());
  breaks.erase(std::unique(breaks.begin(), breaks.end()), breaks.end());

  // The support: the union of the cells where a < b (an interval, by convexity; a − b is
  // affine on a cell and every zero of it is a breakpoint, so one test point per cell decides).
  std::vector<double> pts;
  pts.push_back(z1_lo_);
  pts.insert(pts.end(), breaks.begin(), breaks.end());
  pts.push_back(z1_hi_);
  double best_x = 0.0, best_lf = -kInf;
  support_lo_ = kInf;
  support_hi_ = -kInf;
  for (size_t i = 0; i + 1 < pts.size(); ++i) {
    const double p = pts[i], q = pts[i + 1];
    if (!(p < q)) continue;
    double t;
    if (std::isfinite(p) && std::isfinite(q))
      t = 0.5 * (p + q);
    else if (std::isfinite(q))
      t = std::min(0.0, q - 1.0);
    else if (std::isfinite(p))
      t = std::max(0.0, p + 1.0);
    else
      t = 0.0;
    double a, b;
    slice(t, &a, &b);
    if (!(a < b)) continue;
    support_lo_ = std::min(support_lo_, p);
    support_hi_ = std::max(support_hi_, q);
    const double lf = log_density(t);
    if (lf > best_lf) {
      best_lf = lf;
      best_x = t;
    }
  }
  if (!(support_lo_ < support_hi_) || !std::isfinite(best_lf)) return;

  // The mode of the concave log f: every point with log φ(z) < log f(best_x) is below it, so it
  // lies in |z| ≤ R; golden-section search there.
  const double R = std::sqrt(std::max(0.0, -2.0 * (best_lf + kLogSqrt2Pi)));
  double lo = std::max(support_lo_, -R - 1e-9), hi = std::min(support_hi_, R + 1e-9);
  lo = std::min(lo, best_x);
  hi = std::max(hi, best_x);
  // The table needs the mode to rounding. The envelope only needs a point near it (its
  // tangent is then nearly flat): any tangent point keeps h ≥ f, so the law is f whatever this
  // tolerance, only its acceptance rate moves. 1e-4 of the bracket takes 19 golden steps
  // instead of ~47 at 1e-9 (1 + |lo|), about half the set-up of a fresh node's sampler.
  const GoldenSectionResult peak =
      method_ == Exact2dDraw::kTable
          ? golden_section_maximum(
                [&](double t) { return log_density(t); }, lo, hi,
                {.max_iterations = 120, .width_tolerance = 1e-13, .relative_width = true})
          : golden_section_maximum([&](double t) { return log_density(t); }, lo, hi,
                                   {.max_iterations = 120,
                                    .width_tolerance = 1e-4 * (hi - lo),
                                    .relative_width = false});
  double mode = peak.x;
  double log_max = peak.value;
  if (best_lf > log_max) {
    mode = best_x;
    log_max = best_lf;
  }
  log_max_ = log_max;
  if (method_ == Exact2dDraw::kEnvelope) {
    if (build_envelope(mode)) {
      log_mass_ = std::numeric_limits<double>::quiet_NaN();
      empty_ = false;
      return;
    }
    method_ = Exact2dDraw::kTable;  // rounding broke the envelope: the table is always valid
  }
  build_table(mode, breaks);
}

void SliceMarginal2d::build_table(double mode, const std::vector<double>& breaks) {
  const double log_max = log_max_;
  // Cut points where log f = log f_max − kCut (bisection on each side of the mode).
  const double target = log_max - kCut;
  const double R2 = std::sqrt(-2.0 * (target + kLogSqrt2Pi));
  auto cut = [&](double end) {
    if (log_density(end) >= target) return end;
    double inner = mode, outer = end;
    for (int it = 0; it < 200 && std::abs(inner - outer) > 1e-14 * (1.0 + std::abs(inner)); ++it) {
      const double mid = 0.5 * (inner + outer);
      (log_density(mid) >= target ? inner : outer) = mid;
    }
    return inner;
  };
  const double t_lo = cut(std::max(support_lo_, -R2));
  const double t_hi = cut(std::min(support_hi_, R2));
  std::vector<double> inside;
  for (double b : breaks)
    if (b > t_lo && b < t_hi) inside.push_back(b);
  tabulate(t_lo, t_hi, inside);
  const double total = cumulative_.back();
  if (!(total > 0.0)) {
    knots_.clear();
    cumulative_.clear();
    return;
  }
  log_mass_ = log_max_ + std::log(total);
  empty_ = false;
}

void SliceMarginal2d::slice(double z1, double* a, double* b) const {
  double lo = -kInf, hi = kInf;
  for (const Line& l : lower_lines_) lo = std::max(lo, l.c0 + l.c1 * z1);
  for (const Line& l : upper_lines_) hi = std::min(hi, l.c0 + l.c1 * z1);
  *a = lo;
  *b = hi;
}

double SliceMarginal2d::log_density(double z1) const {
  if (!(z1 >= z1_lo_ && z1 <= z1_hi_)) return -kInf;
  double a, b;
  slice(z1, &a, &b);
  if (!(a < b)) return -kInf;
  return log_normal_pdf(z1) + log_normal_interval(a, b);
}

double SliceMarginal2d::log_density_slope(double z1, double* slope) const {
  *slope = 0.0;
  if (!(z1 >= z1_lo_ && z1 <= z1_hi_)) return -kInf;
  double a = -kInf, b = kInf, da = 0.0, db = 0.0;
  for (const Line& l : lower_lines_)
    if (const double v = l.c0 + l.c1 * z1; v > a) {
      a = v;
      da = l.c1;
    }
  for (const Line& l : upper_lines_)
    if (const double v = l.c0 + l.c1 * z1; v < b) {
      b = v;
      db = l.c1;
    }
  if (!(a < b)) return -kInf;
  const double log_z = log_normal_interval(a, b);
  // d/dz1 log(Φ(b) − Φ(a)) = (φ(b) b' − φ(a) a') / (Φ(b) − Φ(a)), ratios taken in log space.
  double d = -z1;
  if (std::isfinite(b)) d += db * std::exp(log_normal_pdf(b) - log_z);
  if (std::isfinite(a)) d -= da * std::exp(log_normal_pdf(a) - log_z);
  *slope = d;
  return log_normal_pdf(z1) + log_z;
}

bool SliceMarginal2d::build_envelope(double mode) {
  // Tangent points: the mode and, on each side with room, the point where log f has fallen by
  // between 1/4 and 1 (halving from 1: the marginal's scale is at most 1, curvature ≥ 1).
  struct Tangent {
    double at, value, slope;
  };
  std::vector<Tangent> t;
  auto tangent = [&](double z) {
    double s;
    const double v = log_density_slope(z, &s);
    if (std::isfinite(v) && std::isfinite(s)) t.push_back({z, v, s});
  };
  auto side_point = [&](double dir, double end) {
    double step = 1.0;
    if (std::isfinite(end)) step = std::min(step, 0.999 * std::abs(end - mode));
    for (int it = 0; it < 60 && step > 1e-12 * (1.0 + std::abs(mode)); ++it, step *= 0.5) {
      const double z = mode + dir * step;
      const double v = log_density(z);
      if (std::isfinite(v) && v >= log_max_ - 1.0) {
        tangent(z);
        return;
      }
    }
  };
  side_point(-1.0, support_lo_);
  tangent(mode);
  side_point(1.0, support_hi_);
  if (t.empty()) return false;
  std::sort(t.begin(), t.end(), [](const Tangent& p, const Tangent& q) { return p.at < q.at; });
  // Pieces: tangent i on [z_{i−1}, z_i], z_i where tangents i and i+1 cross (concavity: slopes
  // decrease, so the crossing lies between the points).
  pieces_.clear();
  double from = support_lo_;
  for (size_t i = 0; i < t.size(); ++i) {
    double to = support_hi_;
    if (i + 1 < t.size()) {
      const Tangent &p = t[i], &q = t[i + 1];
      const double ds = p.slope - q.slope;
      to = ds > 1e-300 ? (q.value - p.value + p.slope * p.at - q.slope * q.at) / ds
                       : 0.5 * (p.at + q.at);
      to = std::clamp(to, p.at, q.at);
    }
    if (to > from) pieces_.push_back({from, to, t[i].at, t[i].value, t[i].slope, 0.0});
    from = std::max(from, to);
  }
  // Piece masses ∫ exp(value + slope (z − at)) over [from, to], in log space from the piece's
  // highest end; an infinite end needs a slope decaying towards it.
  double top = -kInf;
  for (Piece& p : pieces_) {
    const double w = p.to - p.from;
    const double s = p.slope;
    if ((s >= 0.0 && !std::isfinite(p.to)) || (s <= 0.0 && !std::isfinite(p.from))) return false;
    const double peak_at = s > 0.0 ? p.to : p.from;
    const double peak = p.value + s * (peak_at - p.at);
    const double sw = std::abs(s) * w;
    p.log_mass =
        sw < 1e-12 ? peak + std::log(w) : peak + std::log(-std::expm1(-sw)) - std::log(std::abs(s));
    if (!std::isfinite(p.log_mass)) return false;
    top = std::max(top, p.log_mass);
  }
  if (pieces_.empty()) return false;
  piece_cdf_.resize(pieces_.size());
  double c = 0.0;
  for (size_t i = 0; i < pieces_.size(); ++i)
    piece_cdf_[i] = c += std::exp(pieces_[i].log_mass - top);
  envelope_log_mass_ = top + std::log(c);
  for (double& v : piece_cdf_) v /= c;
  return true;
}

double SliceMarginal2d::envelope_draw(RandomStream& rng) const {
  for (;;) {
    const double u = rng.uniform();
    size_t j = static_cast<size_t>(std::upper_bound(piece_cdf_.begin(), piece_cdf_.end(), u) -
                                   piece_cdf_.begin());
    j = std::min(j, pieces_.size() - 1);
    const Piece& p = pieces_[j];
    // Distance r from the piece's highest end, density ∝ exp(−|s| r) on [0, w].
    const double w = p.to - p.from, as = std::abs(p.slope), v = rng.uniform();
    const double r = as * w < 1e-12 ? v * w : -std::log1p(v * std::expm1(-as * w)) / as;
    const double z = p.slope > 0.0 ? p.to - r : p.from + r;
    if (!(z >= p.from && z <= p.to)) continue;  // rounding at an end: draw again
    const double log_h = p.value + p.slope * (z - p.at);
    const double log_f = log_density(z);
    if (std::log(rng.uniform()) <= log_f - log_h) return z;
  }
}

double SliceMarginal2d::envelope_log_mass() const {
  return method_ == Exact2dDraw::kEnvelope && !empty_ ? envelope_log_mass_
                                                      : std::numeric_limits<double>::quiet_NaN();
}

double SliceMarginal2d::scaled_density(double z1) const {
  return std::exp(log_density(z1) - log_max_);
}

double SliceMarginal2d::partial_integral(double from, double to) const {
  const Rule<20>& q = rule20();
  const double w = to - from;
  double s = 0.0;
  for (int i = 0; i < 20; ++i) s += q.w[i] * scaled_density(from + w * q.x[i]);
  return s * w;
}

double SliceMarginal2d::quick_integral(double from, double to) const {
  const Rule<8>& q = rule8();
  const double w = to - from;
  double s = 0.0;
  for (int i = 0; i < 8; ++i) s += q.w[i] * scaled_density(from + w * q.x[i]);
  return s * w;
}

void SliceMarginal2d::tabulate(double lo, double hi, const std::vector<double>& breaks) {
  knots_.assign(1, lo);
  cumulative_.assign(1, 0.0);
  knot_density_.clear();
  std::vector<double> ends = breaks;
  ends.push_back(hi);
  double start = lo;
  // Adaptive bisection: a cell is accepted when its 20-point value agrees with the sum over
  // its halves (and the 8-point rule with the 20-point one on each half) to the tolerance
  // below: relative to the cell, or absolute against the whole table.
  struct Pending {
    double a, b, value;
    int depth;
  };
  // The scaled density is exp(log f − log f_max) with log f = −z1²/2 + log(Φ(b) − Φ(a)): in
  // far tails both terms are hundreds, and their rounding (a few ulps of each) is relative noise
  // on the density that no cell size removes. Demanding 1e-14 below that noise made the
  // bisection split every cell to the depth limit (2^40 cells: a hang), so the tolerance is
  // the larger of the two.
  const double reach = std::max(std::abs(lo), std::abs(hi));
  const double rel_tol =
      std::max(kCellTolerance, 16.0 * kEps * (1.0 + std::abs(log_max_) + 0.5 * reach * reach));
  int cells = 0;
  double whole = 0.0;  // first estimate of the table's total (one 20-point rule per piece)
  {
    double from = lo;
    for (double end : ends) {
      if (end > from) whole += partial_integral(from, end);
      from = end;
    }
  }
  const double abs_per_length = 1e-12 * whole / (hi - lo);
  for (double end : ends) {
    if (!(end > start)) continue;
    std::vector<Pending> stack{{start, end, partial_integral(start, end), 0}};
    std::vector<std::pair<double, double>> accepted;  // (right end, value), in order
    while (!stack.empty()) {
      const Pending c = stack.back();
      stack.pop_back();
      const double mid = 0.5 * (c.a + c.b);
      const double left = partial_integral(c.a, mid), right = partial_integral(mid, c.b);
      const double sum = left + right;
      // Or an absolute part per unit length, 1e-12 of the whole table spread over its range:
      // near a tip of a thin region the slice width b − a is a difference of two line values
      // (absolute rounding ~1e-15), so cells there carry noise large against their own tiny
      // value, and relative tolerance alone split them to the cell cap (seen: 16k cells on a
      // 0.0025-wide triangle, 150 ms per table).
      const double tol = std::max(rel_tol * sum, abs_per_length * (c.b - c.a));
      // Accepted cells are resolved by the 20-point rule (agreement with the halves) and by the
      // 8-point rule that the per-draw inversion uses on sub-ranges of each half.
      const bool ok = std::abs(sum - c.value) <= tol &&
                      std::abs(quick_integral(c.a, mid) - left) <= tol &&
                      std::abs(quick_integral(mid, c.b) - right) <= tol;
      if (c.depth >= 40 || ok || cells >= kMaxCells) {
        ++cells;
        accepted.emplace_back(mid, left);
        accepted.emplace_back(c.b, right);
      } else {
        // Right half first so that the left one is processed (and accepted) first.
        stack.push_back({mid, c.b, right, c.depth + 1});
        stack.push_back({c.a, mid, left, c.depth + 1});
      }
    }
    for (const auto& [b, v] : accepted) {
      knots_.push_back(b);
      cumulative_.push_back(cumulative_.back() + v);
    }
    start = end;
  }
  knot_density_.resize(knots_.size());
  for (size_t i = 0; i < knots_.size(); ++i) knot_density_[i] = scaled_density(knots_[i]);
}

double SliceMarginal2d::cdf(double z1) const {
  if (method_ != Exact2dDraw::kTable) return std::numeric_limits<double>::quiet_NaN();
  if (empty_) return 0.0;
  if (z1 <= knots_.front()) return 0.0;
  if (z1 >= knots_.back()) return 1.0;
  const auto it = std::upper_bound(knots_.begin(), knots_.end(), z1);
  const size_t j = static_cast<size_t>(it - knots_.begin()) - 1;
  return (cumulative_[j] + partial_integral(knots_[j], z1)) / cumulative_.back();
}

Eigen::Vector2d SliceMarginal2d::sample(RandomStream& rng) const {
  assert(!empty_);
  if (method_ == Exact2dDraw::kEnvelope) {
    for (;;) {
      const double x = envelope_draw(rng);
      double a, b;
      slice(x, &a, &b);
      if (a < b) return {x, sample_truncated_standard_normal(a, b, rng)};
    }
  }
  const double total = cumulative_.back();
  const size_t cells = knots_.size() - 1;
  for (;;) {
    const double T = rng.uniform() * total;
    size_t j = static_cast<size_t>(std::upper_bound(cumulative_.begin(), cumulative_.end(), T) -
                                   cumulative_.begin());
    j = std::clamp<size_t>(j, 1, cells) - 1;
    const double s = knots_[j], e = knots_[j + 1];
    const double cell = cumulative_[j + 1] - cumulative_[j];
    const double target = std::clamp(T - cumulative_[j], 0.0, cell);
    // Initial guess from an exponential model of f through the cell's end densities, then
    // safeguarded Newton on G(x) = ∫_s^x f − target (G' = f > 0 inside the support).
    const double fs = knot_density_[j], fe = knot_density_[j + 1];
    const double q = cell > 0.0 ? target / cell : 0.5;
    double x = s + q * (e - s);
    if (fs > 0.0 && fe > 0.0) {
      const double kw = std::log(fe / fs);  // κ (e − s)
      if (std::abs(kw) > 1e-8) x = s + (e - s) * std::log1p(q * std::expm1(kw)) / kw;
    }
    double lo = s, hi = e;
    for (int it = 0; it < 60; ++it) {
      const double G = quick_integral(s, x) - target;
      const double f = scaled_density(x);
      if (G < 0.0)
        lo = x;
      else
        hi = x;
      if (f > 0.0) {
        const double step = G / f;
        if (std::abs(step) <= 4e-16 * (1.0 + std::abs(x))) break;  // converged at x
        const double next = x - step;
        if (next > lo && next < hi) {
          x = next;
          continue;
        }
      }
      x = 0.5 * (lo + hi);
      if (hi - lo <= 4e-16 * (1.0 + std::abs(x))) break;
    }
    double a, b;
    slice(x, &a, &b);
    if (!(a < b)) continue;  // an end of the support (measure zero): draw again
    return {x, sample_truncated_standard_normal(a, b, rng)};
  }
}

Exact2dSampler::Exact2dSampler(SamplerOptions options, Exact2dDraw method)
    : TruncatedSampler(options), method_(method) {}

TruncatedDraws Exact2dSampler::sample_impl(const Gaussian& g, const LinearConstraints& region,
                                           int n, RandomStream& rng, const WarmStart* /*warm*/,
                                           std::int64_t /*deadline_us*/) const {
  if (!supports_dimension(g.dim()))
    throw InvalidInput(
        fmt::format("{}: needs d = 1 or d = 2, the region has d = {}", name(), g.dim()));
  TruncatedDraws out;
  const int d = g.dim();
  out.draws.resize(d, 0);
  if (region.is_trivially_empty()) {
    out.status = SampleStatus::kEmpty;
    return out;
  }
  const WhiteRegion white = normalized_white_region(g, region);
  if (white.empty) {
    out.status = SampleStatus::kEmpty;
    return out;
  }
  const LinearConstraints& w = white.constraints;
  out.draws.resize(d, n);
  if (g.rank() == 1) {
    // One white coordinate: the merged interval (unit rows are ±1).
    double a = -kInf, b = kInf;
    for (int i = 0; i < w.rows(); ++i) {
      double l = w.lower[i] / w.A(i, 0), u = w.upper[i] / w.A(i, 0);
      if (w.A(i, 0) < 0) std::swap(l, u);
      a = std::max(a, l);
      b = std::min(b, u);
    }
    if (!(a < b)) {
      out.status = SampleStatus::kEmpty;
      out.draws.resize(d, 0);
      return out;
    }
    Eigen::VectorXd z(1);
    for (int i = 0; i < n; ++i) {
      z[0] = sample_truncated_standard_normal(a, b, rng);
      out.draws.col(i) = g.from_white(z);
    }
  } else {
    const SliceMarginal2d marginal(w.A, w.lower, w.upper, method_);
    if (marginal.empty()) {
      out.status = SampleStatus::kEmpty;
      out.draws.resize(d, 0);
      return out;
    }
    for (int i = 0; i < n; ++i) out.draws.col(i) = g.from_white(marginal.sample(rng));
  }
  out.proposals = out.accepted = n;
  return out;
}

}  // namespace constellation
