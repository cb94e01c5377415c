// Botev's minimax tilting with merged intervals for m > d: see tilting.hpp for the method.
#include "constellation/tilting.hpp"

#include <fmt/format.h>
#include <glpk.h>

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <boost/math/quadrature/gauss.hpp>
#include <cassert>
#include <cmath>
#include <iterator>
#include <limits>
#include <vector>

#include "constellation/error.hpp"
#include "constellation/lattice_rule.hpp"
#include "constellation/lp.hpp"
#include "constellation/normal.hpp"

namespace constellation {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kLogSqrt2Pi = 0.91893853320467274178032973640562;  // log √(2π)
// A unit row whose residual, orthogonal to the pivots so far, is below this is a linear
// combination of them and joins the current group (Genz's reduction).
constexpr double kDependentRow = 1e-10;
// LP bounds are relaxed outward by this relative margin so that GLPK's feasibility tolerance
// (1e-7) can never make a projection bound cut into the region.
constexpr double kProjectionMargin = 1e-5;
// A region whose largest inscribed ball (in white coordinates) has a smaller radius is empty or
// of measure zero (polytope.hpp Tolerances::empty_radius).
constexpr double kEmptyRadius = 1e-9;
// Proposals with a log-weight above ψ* by more than this count as bound violations.
constexpr double kViolationSlack = 1e-9;
// Newton iterations of the bound certificate (certified_log_bound); it starts next to the
// maximiser.
constexpr int kMajorantIterations = 50;

// ── Truncated-normal moments ───────────────────────────────────────────────────────────────

struct GaussRule {
  std::array<double, 20> x;  // nodes on [0, 1]
  std::array<double, 20> w;
};

// 20-point Gauss–Legendre on [0, 1], from Boost.Math's tabulated rule on [−1, 1].
const GaussRule& gauss20() {
  static const GaussRule rule = [] {
    GaussRule r{};
    using G = boost::math::quadrature::gauss<double, 20>;
    const auto& a = G::abscissa();
    const auto& w = G::weights();
    for (int i = 0; i < 10; ++i) {
      r.x[2 * i] = 0.5 * (1.0 - a[i]);
      r.x[2 * i + 1] = 0.5 * (1.0 + a[i]);
      r.w[2 * i] = r.w[2 * i + 1] = 0.5 * w[i];
    }
    return r;
  }();
  return rule;
}

// Narrow intervals: the closed forms cancel (φ(c) − φ(d) and 1 + cα − dβ − m² lose all digits
// as d − c → 0), so integrate the density e^{−ct − t²/2} on t ∈ [0, d − c] directly; the
// exponent varies by at most 8 + 1/8 there, so 20 Gauss nodes are exact to rounding.
bool is_narrow(double c, double d) {
  const double w = d - c;
  return w <= 0.5 && w * std::max(std::abs(c), std::abs(d)) <= 8.0;
}

TruncatedMoments narrow_moments(double c, double d) {
  const GaussRule& g = gauss20();
  const double w = d - c, h = 0.5 * w;
  double i0 = 0.0, i1 = 0.0, i2 = 0.0;
  for (int i = 0; i < 20; ++i) {
    const double t = w * g.x[i];
    const double f = g.w[i] * std::exp(-c * t - 0.5 * t * t);
    i0 += f;
    i1 += f * t;
    i2 += f * (t - h) * (t - h);
  }
  i0 *= w;
  i1 *= w;
  i2 *= w;
  TruncatedMoments m;
  m.log_mass = -0.5 * c * c - kLogSqrt2Pi + std::log(i0);
  m.alpha = 1.0 / i0;  // φ(c)/Z with Z = φ(c) i0
  m.beta = std::exp(-c * w - 0.5 * w * w) / i0;
  const double et = i1 / i0;
  m.mean = c + et;
  m.mean_minus_c = et;
  m.d_minus_mean = w - et;
  m.variance = std::max(i2 / i0 - (et - h) * (et - h), 0.0);
  return m;
}

// log(Φ(d) − Φ(c)) in the proposal loop: lnNpr, or the Gauss rule on very narrow intervals
// (where the difference of two log Φ keeps only eps / (d − c) relative accuracy).
double log_tn_mass(double c, double d) {
  if (d - c < 1e-3 && is_narrow(c, d)) return narrow_moments(c, d).log_mass;
  return log_normal_interval(c, d);
}

// ── Pieces and the reduction ───────────────────────────────────────────────────────────────

struct Piece {
  Eigen::VectorXd coef;  // over y_<k
  double lower, upper;
  int row;
};
using Groups = std::vector<std::vector<Piece>>;

// Merged interval of a group given y_<k; the indices of the active pieces (−1 when infinite).
void merged_interval(const Groups& groups, int k, const double* y, double* a, double* b) {
  double lo = -kInf, hi = kInf;
  for (const Piece& p : groups[k]) {
    double shift = 0.0;
    for (int j = 0; j < k; ++j) shift += p.coef[j] * y[j];
    lo = std::max(lo, p.lower - shift);
    hi = std::min(hi, p.upper - shift);
  }
  *a = lo;
  *b = hi;
}

// Sequential truncated means (the GGE point): true when every merged interval is non-empty, in
// which case y is strictly inside the region.
bool sequential_means(const Groups& groups, Eigen::VectorXd* y) {
  const int r = static_cast<int>(groups.size());
  y->setZero(r);
  bool inside = true;
  for (int k = 0; k < r; ++k) {
    double a, b;
    merged_interval(groups, k, y->data(), &a, &b);
    if (a < b) {
      (*y)[k] = truncated_moments(a, b).mean;
      // A mean must lie strictly inside; at extreme limits rounding could put it on an end.
      if (!((*y)[k] > a && (*y)[k] < b)) inside = false;
    } else {
      (*y)[k] = std::isfinite(a) ? a : (std::isfinite(b) ? b : 0.0);
      inside = false;
    }
  }
  return inside;
}

struct Reduction {
  Groups groups;
  Eigen::MatrixXd rotation;  // r × n
  int merged = 0;
};

// Gram–Schmidt over the unit rows of B in GGE order (Botev's cholperm, generalised to m > n):
// the pivot at step k is the row with the smallest conditional interval mass given the
// truncated means of the earlier pivots; rows that become dependent join group k.
Reduction gge_reduce(const Eigen::MatrixXd& B, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                     const std::vector<char>& facet) {
  const int m = static_cast<int>(B.rows()), n = static_cast<int>(B.cols());
  const int kmax = std::min(m, n);
  Eigen::MatrixXd res = B;
  Eigen::MatrixXd R = Eigen::MatrixXd::Zero(m, kmax);
  Eigen::VectorXd res_norm(m);
  for (int i = 0; i < m; ++i) res_norm[i] = res.row(i).norm();
  std::vector<int> group(m, -1);
  std::vector<int> pivot_row;
  std::vector<Eigen::VectorXd> q;
  Eigen::VectorXd yhat = Eigen::VectorXd::Zero(kmax);
  for (int k = 0; k < kmax; ++k) {
    // Candidates: facets first (rows that are not redundant for the region), so that the
    // pivots describe the region and redundant rows are merged where they cannot bind.
    int best = -1;
    double best_lp = kInf;
    bool best_facet = false;
    for (int i = 0; i < m; ++i) {
      if (group[i] >= 0 || res_norm[i] <= kDependentRow) continue;
      const double shift = R.row(i).head(k).dot(yhat.head(k));
      const double s = res_norm[i];
      const double lp = log_normal_interval((lo[i] - shift) / s, (hi[i] - shift) / s);
      const bool f = facet[i] != 0;
      if (best < 0 || (f && !best_facet) || (f == best_facet && lp < best_lp)) {
        best = i;
        best_lp = lp;
        best_facet = f;
      }
    }
    if (best < 0) break;
    // Re-orthogonalise the pivot's residual (twice is enough, Giraud et al. 2005).
    Eigen::VectorXd v = res.row(best).transpose();
    for (int pass = 0; pass < 2; ++pass)
      for (int j = 0; j < k; ++j) {
        const double c = v.dot(q[j]);
        v -= c * q[j];
        R(best, j) += c;
      }
    const double s = v.norm();
    q.push_back(v / s);
    R(best, k) = s;
    group[best] = k;
    pivot_row.push_back(best);
    for (int i = 0; i < m; ++i) {
      if (group[i] >= 0) continue;
      const double c = res.row(i).dot(q[k]);
      R(i, k) = c;
      res.row(i) -= c * q[k].transpose();
      res_norm[i] = res.row(i).norm();
      if (res_norm[i] <= kDependentRow) group[i] = k;
    }
    // The truncated mean of the merged interval of group k at ŷ_<k.
    double a = -kInf, b = kInf;
    for (int i = 0; i < m; ++i) {
      if (group[i] != k) continue;
      const double shift = R.row(i).head(k).dot(yhat.head(k));
      double l = (lo[i] - shift) / R(i, k), u = (hi[i] - shift) / R(i, k);
      if (R(i, k) < 0) std::swap(l, u);
      a = std::max(a, l);
      b = std::min(b, u);
    }
    yhat[k] = a < b ? truncated_moments(a, b).mean
                    : (std::isfinite(a) ? a : (std::isfinite(b) ? b : 0.0));
  }
  const int r = static_cast<int>(q.size());
  Reduction out;
  out.rotation.resize(r, n);
  for (int k = 0; k < r; ++k) out.rotation.row(k) = q[k].transpose();
  out.groups.resize(r);
  out.merged = m - r;
  // Pivot first in each group, then the merged rows in index order.
  for (int k = 0; k < r; ++k) {
    std::vector<int> members{pivot_row[k]};
    for (int i = 0; i < m; ++i)
      if (group[i] == k && i != pivot_row[k]) members.push_back(i);
    for (int i : members) {
      const double diag = R(i, k);
      assert(diag != 0.0);
      Piece p;
      p.coef = R.row(i).head(k).transpose() / diag;
      p.lower = lo[i] / diag;
      p.upper = hi[i] / diag;
      if (diag < 0) std::swap(p.lower, p.upper);
      p.row = i;
      out.groups[k].push_back(std::move(p));
    }
  }
  return out;
}

// ── LPs over the pieces (GLPK) ─────────────────────────────────────────────────────────────

// A GLPK problem of the set-up, solved under the library's one rule (glpk_solve, lp.hpp): the
// primal simplex (these problems have free columns, so no slack basis is dual feasible), a
// pivot limit, scaled and exact retries; kError is counted in `failures` and decides nothing.
class GlpProblem {
 public:
  GlpProblem(int iteration_limit, int* solves, int* failures)
      : lp_(glp_create_prob()), limit_(iteration_limit), solves_(solves), failures_(failures) {}
  ~GlpProblem() { glp_delete_prob(lp_); }
  GlpProblem(const GlpProblem&) = delete;
  GlpProblem& operator=(const GlpProblem&) = delete;
  glp_prob* get() { return lp_; }
  LpStatus solve() {
    ++*solves_;
    const LpStatus status = glpk_solve(lp_, false, false, limit_);
    if (status == LpStatus::kError) ++*failures_;
    return status;
  }

 private:
  glp_prob* lp_;
  int limit_;
  int* solves_;
  int* failures_;
};

// The LP counters and limit of one set-up, passed to every LP step.
struct LpContext {
  int iteration_limit = 0;  // 0: glpk_solve's default
  int* solves;
  int* failures;
};

void set_row_bounds(glp_prob* lp, int row, double lo, double hi) {
  const bool fl = std::isfinite(lo), fh = std::isfinite(hi);
  if (fl && fh)
    glp_set_row_bnds(lp, row, lo < hi ? GLP_DB : GLP_FX, lo, hi);
  else if (fl)
    glp_set_row_bnds(lp, row, GLP_LO, lo, 0.0);
  else if (fh)
    glp_set_row_bnds(lp, row, GLP_UP, 0.0, hi);
  else
    glp_set_row_bnds(lp, row, GLP_FR, 0.0, 0.0);
}

// Adds one LP row per piece (coefficients over y, 1 at its own coordinate); returns the count.
struct Triplets {
  std::vector<int> ia{0}, ja{0};
  std::vector<double> ar{0.0};
  void add(int i, int j, double v) {
    ia.push_back(i);
    ja.push_back(j);
    ar.push_back(v);
  }
};

// min and max of every y_k over the region. False when an LP proves the region empty; a side
// whose LP failed or is unbounded stays infinite (always valid).
bool projection_bounds(const Groups& groups, Eigen::VectorXd* lo, Eigen::VectorXd* hi,
                       const LpContext& ctx) {
  const int r = static_cast<int>(groups.size());
  GlpProblem P(ctx.iteration_limit, ctx.solves, ctx.failures);
  glp_prob* lp = P.get();
  glp_add_cols(lp, r);
  for (int j = 1; j <= r; ++j) glp_set_col_bnds(lp, j, GLP_FR, 0.0, 0.0);
  Triplets t;
  int row = 0;
  for (int k = 0; k < r; ++k)
    for (const Piece& p : groups[k]) {
      ++row;
      glp_add_rows(lp, 1);
      set_row_bounds(lp, row, p.lower, p.upper);
      for (int j = 0; j < k; ++j)
        if (p.coef[j] != 0.0) t.add(row, j + 1, p.coef[j]);
      t.add(row, k + 1, 1.0);
    }
  glp_load_matrix(lp, static_cast<int>(t.ia.size()) - 1, t.ia.data(), t.ja.data(), t.ar.data());
  lo->setConstant(r, -kInf);
  hi->setConstant(r, kInf);
  for (int k = 0; k < r; ++k) {
    for (int sense = 0; sense < 2; ++sense) {
      for (int j = 1; j <= r; ++j) glp_set_obj_coef(lp, j, j == k + 1 ? 1.0 : 0.0);
      glp_set_obj_dir(lp, sense == 0 ? GLP_MIN : GLP_MAX);
      const LpStatus status = P.solve();
      if (status == LpStatus::kInfeasible) return false;
      if (status != LpStatus::kOptimal) continue;  // unbounded this way, or solver trouble
      const double v = glp_get_obj_val(lp);
      const double margin = kProjectionMargin * (1.0 + std::abs(v));
      if (sense == 0)
        (*lo)[k] = v - margin;
      else
        (*hi)[k] = v + margin;
    }
  }
  return true;
}

// A point of the region of large margin near the origin: max t s.t. every piece holds with
// margin t·‖(coef, 1)‖ (t ≤ 1), then min ‖y‖₁ keeping margin ≥ t*/2. The largest inscribed-ball
// radius t* with the point (kOptimal), a proof of emptiness (kInfeasible), or kError when the
// LP could not be solved: then nothing is known about the region.
struct InteriorPoint {
  LpStatus status = LpStatus::kError;
  double radius = 0.0;
};
InteriorPoint interior_point(const Groups& groups, Eigen::VectorXd* y, const LpContext& ctx) {
  const int r = static_cast<int>(groups.size());
  GlpProblem P(ctx.iteration_limit, ctx.solves, ctx.failures);
  glp_prob* lp = P.get();
  // Columns: y (1..r), t (r+1), s (r+2..2r+1) with s_j ≥ |y_j|.
  glp_add_cols(lp, 2 * r + 1);
  for (int j = 1; j <= r; ++j) glp_set_col_bnds(lp, j, GLP_FR, 0.0, 0.0);
  glp_set_col_bnds(lp, r + 1, GLP_DB, 0.0, 1.0);
  for (int j = r + 2; j <= 2 * r + 1; ++j) glp_set_col_bnds(lp, j, GLP_LO, 0.0, 0.0);
  Triplets t;
  int row = 0;
  auto add_piece_row = [&](int k, const Piece& p, double sign_t, double lo, double hi) {
    ++row;
    glp_add_rows(lp, 1);
    set_row_bounds(lp, row, lo, hi);
    for (int j = 0; j < k; ++j)
      if (p.coef[j] != 0.0) t.add(row, j + 1, p.coef[j]);
    t.add(row, k + 1, 1.0);
    t.add(row, r + 1, sign_t * std::sqrt(1.0 + p.coef.squaredNorm()));
  };
  for (int k = 0; k < r; ++k)
    for (const Piece& p : groups[k]) {
      if (std::isfinite(p.lower)) add_piece_row(k, p, -1.0, p.lower, kInf);
      if (std::isfinite(p.upper)) add_piece_row(k, p, +1.0, -kInf, p.upper);
    }
  for (int j = 0; j < r; ++j) {
    for (double sign : {1.0, -1.0}) {
      ++row;
      glp_add_rows(lp, 1);
      set_row_bounds(lp, row, 0.0, kInf);
      t.add(row, r + 2 + j, 1.0);
      t.add(row, j + 1, -sign);
    }
  }
  glp_load_matrix(lp, static_cast<int>(t.ia.size()) - 1, t.ia.data(), t.ja.data(), t.ar.data());
  glp_set_obj_dir(lp, GLP_MAX);
  glp_set_obj_coef(lp, r + 1, 1.0);
  InteriorPoint out;
  out.status = P.solve();
  // t ≤ 1 bounds the objective, so kUnbounded cannot be an answer: treat it as a failure.
  if (out.status == LpStatus::kUnbounded) out.status = LpStatus::kError;
  if (out.status != LpStatus::kOptimal) return out;
  out.radius = glp_get_obj_val(lp);
  if (out.radius <= kEmptyRadius) return out;
  glp_set_col_bnds(lp, r + 1, GLP_DB, 0.5 * out.radius, 1.0);
  glp_set_obj_dir(lp, GLP_MIN);
  glp_set_obj_coef(lp, r + 1, 0.0);
  for (int j = r + 2; j <= 2 * r + 1; ++j) glp_set_obj_coef(lp, j, 1.0);
  if (P.solve() != LpStatus::kOptimal) {
    // Keep the stage-1 point (also interior); re-solve it to read it back.
    glp_set_col_bnds(lp, r + 1, GLP_DB, 0.0, 1.0);
    glp_set_obj_dir(lp, GLP_MAX);
    glp_set_obj_coef(lp, r + 1, 1.0);
    for (int j = r + 2; j <= 2 * r + 1; ++j) glp_set_obj_coef(lp, j, 0.0);
    if (P.solve() != LpStatus::kOptimal) {
      out.status = LpStatus::kError;  // a positive radius was found, but no point to read
      return out;
    }
  }
  y->resize(r);
  for (int j = 0; j < r; ++j) (*y)[j] = glp_get_col_prim(lp, j + 1);
  return out;
}

// Which rows are facets: row i (one side at a time) is redundant when its extreme value over
// the region of the other rows stays within its limit (+1e-9 relative). Only used to choose
// pivots, never to drop a row, so LP tolerances cannot change the region.
std::vector<char> facet_rows(const Eigen::MatrixXd& B, const Eigen::VectorXd& lo,
                             const Eigen::VectorXd& hi, const LpContext& ctx) {
  const int m = static_cast<int>(B.rows()), n = static_cast<int>(B.cols());
  std::vector<char> facet(m, 0);
  GlpProblem P(ctx.iteration_limit, ctx.solves, ctx.failures);
  glp_prob* lp = P.get();
  glp_add_cols(lp, n);
  for (int j = 1; j <= n; ++j) glp_set_col_bnds(lp, j, GLP_FR, 0.0, 0.0);
  glp_add_rows(lp, m);
  Triplets t;
  for (int i = 0; i < m; ++i) {
    set_row_bounds(lp, i + 1, lo[i], hi[i]);
    for (int j = 0; j < n; ++j)
      if (B(i, j) != 0.0) t.add(i + 1, j + 1, B(i, j));
  }
  glp_load_matrix(lp, static_cast<int>(t.ia.size()) - 1, t.ia.data(), t.ja.data(), t.ar.data());
  for (int i = 0; i < m; ++i) {
    for (int side = 0; side < 2 && !facet[i]; ++side) {
      const double limit = side == 0 ? hi[i] : lo[i];
      if (!std::isfinite(limit)) continue;
      // Keep only the other side of row i, then push row i's value against this side.
      if (side == 0)
        set_row_bounds(lp, i + 1, lo[i], kInf);
      else
        set_row_bounds(lp, i + 1, -kInf, hi[i]);
      for (int j = 0; j < n; ++j) glp_set_obj_coef(lp, j + 1, B(i, j));
      glp_set_obj_dir(lp, side == 0 ? GLP_MAX : GLP_MIN);
      if (P.solve() != LpStatus::kOptimal) {
        facet[i] = 1;  // unbounded beyond the limit, or unknown: treat as a facet
      } else {
        const double v = glp_get_obj_val(lp);
        const double slack = 1e-9 * (1.0 + std::abs(limit));
        if (side == 0 ? v > limit + slack : v < limit - slack) facet[i] = 1;
      }
      set_row_bounds(lp, i + 1, lo[i], hi[i]);
    }
  }
  return facet;
}

// ── Saddle point ───────────────────────────────────────────────────────────────────────────

// Flattens the groups into the set-up's arrays.
void store_groups(const Groups& groups, TiltingSetup* s) {
  const int r = static_cast<int>(groups.size());
  int total = 0;
  for (const auto& g : groups) total += static_cast<int>(g.size());
  s->coef = TiltingSetup::RowMatrix::Zero(total, std::max(r, 1));
  s->lower.resize(total);
  s->upper.resize(total);
  s->group_begin.assign(r + 1, 0);
  s->piece_row.assign(total, -1);
  int p = 0;
  for (int k = 0; k < r; ++k) {
    s->group_begin[k] = p;
    for (const Piece& piece : groups[k]) {
      if (k > 0) s->coef.row(p).head(k) = piece.coef.transpose();
      s->lower[p] = piece.lower;
      s->upper[p] = piece.upper;
      s->piece_row[p] = piece.row;
      ++p;
    }
  }
  s->group_begin[r] = p;
}

// Merged interval with the active pieces (index into the set-up's arrays, −1 when infinite).
void active_interval(const TiltingSetup& s, int k, const double* y, double* a, double* b, int* ia,
                     int* ib) {
  double lo = -kInf, hi = kInf;
  int pa = -1, pb = -1;
  for (int p = s.group_begin[k]; p < s.group_begin[k + 1]; ++p) {
    const double shift =
        k > 0 ? s.coef.row(p).head(k).dot(Eigen::Map<const Eigen::VectorXd>(y, k)) : 0.0;
    const double l = s.lower[p] - shift, u = s.upper[p] - shift;
    if (l > lo) {
      lo = l;
      pa = p;
    }
    if (u < hi) {
      hi = u;
      pb = p;
    }
  }
  *a = lo;
  *b = hi;
  *ia = pa;
  *ib = pb;
}

// Solves the Newton system J Δ = −F through the Schur complement of the diagonal μμ block:
// S = H_yy − H_yμ D⁻¹ H_μy is negative semidefinite (the Hessian of φ on the manifold ∇_μψ = 0),
// so −S gets a Cholesky factorisation, with a small ridge if it is singular.
bool newton_direction(const Eigen::MatrixXd& J, const Eigen::VectorXd& F, int p,
                      Eigen::VectorXd* step) {
  const Eigen::MatrixXd Hyy = J.topLeftCorner(p, p);
  const Eigen::MatrixXd Hym = J.topRightCorner(p, p);
  const Eigen::VectorXd D = J.bottomRightCorner(p, p).diagonal();
  if ((D.array() <= 0.0).any()) return false;
  const Eigen::VectorXd Dinv = D.cwiseInverse();
  const Eigen::MatrixXd negS = -Hyy + Hym * Dinv.asDiagonal() * Hym.transpose();
  const Eigen::VectorXd Fy = F.head(p), Fm = F.tail(p);
  const Eigen::VectorXd rhs = Fy - Hym * (Dinv.cwiseProduct(Fm));  // (−S) Δy = rhs
  double ridge = 0.0;
  const double scale = std::max(1.0, negS.diagonal().cwiseAbs().maxCoeff());
  for (int attempt = 0; attempt < 8; ++attempt) {
    Eigen::LLT<Eigen::MatrixXd> llt(negS + ridge * Eigen::MatrixXd::Identity(p, p));
    if (llt.info() == Eigen::Success) {
      const Eigen::VectorXd dy = llt.solve(rhs);
      if (dy.allFinite()) {
        step->resize(2 * p);
        step->head(p) = dy;
        step->tail(p) = -Dinv.cwiseProduct(Fm + Hym.transpose() * dy);
        return step->allFinite();
      }
    }
    ridge = ridge == 0.0 ? 1e-12 * scale : ridge * 100.0;
  }
  return false;
}

bool strictly_inside(const TiltingSetup& s, const Eigen::VectorXd& y) {
  const int r = s.pivots;
  for (int k = 0; k < r; ++k) {
    double a, b;
    s.interval(k, y.data(), &a, &b);
    if (!(a < b)) return false;
    if (k < r - 1 && !(y[k] > a && y[k] < b)) return false;
  }
  return true;
}

// Newton on ∇ψ_τ = 0 with backtracking on ‖∇ψ_τ‖². Converged means ‖∇ψ_τ‖_∞ ≤ tol.
constexpr int kLineSearchHalvings = 31;  // t = 1, 1/2, …, 2⁻³⁰

bool newton_saddle(const TiltingSetup& s, int max_iterations, double tol, double tau,
                   Eigen::VectorXd* y, Eigen::VectorXd* mu, int* iterations) {
  const int p = s.pivots - 1;
  Eigen::VectorXd F, F2, step;
  Eigen::MatrixXd J, J2;
  double psi = 0.0;
  if (!tilting_psi_system(s, *y, *mu, &psi, &F, &J, tau)) return false;
  double merit = F.squaredNorm();
  for (int it = 0; it < max_iterations; ++it) {
    if (F.lpNorm<Eigen::Infinity>() <= tol) return true;
    if (!newton_direction(J, F, p, &step)) return false;
    ++*iterations;
    bool accepted = false;
    double t = 1.0;
    // Steps below 2⁻³⁰ are not tried: where Newton's direction is no descent direction of ‖F‖²
    // (a kink of the merged limits, an unconverged homotopy stage) the search used to halve to
    // ~2⁻⁴¹ and "accept" a step whose decrease was rounding, up to max_iterations times: 71 %
    // of all ψ-system evaluations of a fresh bound-trials tree on a d = 4, 32×32 network, for
    // the same unconverged result.
    for (int ls = 0; ls < kLineSearchHalvings && !accepted; ++ls, t *= 0.5) {
      const Eigen::VectorXd y2 = *y + t * step.head(p);
      const Eigen::VectorXd mu2 = *mu + t * step.tail(p);
      if (tilting_psi_system(s, y2, mu2, &psi, &F2, &J2, tau) &&
          F2.squaredNorm() <= (1.0 - 1e-4 * t) * merit) {
        *y = y2;
        *mu = mu2;
        F.swap(F2);
        J.swap(J2);
        merit = F.squaredNorm();
        accepted = true;
      }
    }
    if (!accepted) break;
  }
  return F.lpNorm<Eigen::Infinity>() <= tol;
}

// The (smoothed) merged interval of group k: exact for τ = 0, log-sum-exp limits for τ > 0.
void smoothed_interval(const TiltingSetup& s, int k, const double* y, double tau, double* a,
                       double* b) {
  s.interval(k, y, a, b);
  if (tau <= 0.0) return;
  const Eigen::Map<const Eigen::VectorXd> yk(y, k);
  double sa = 0.0, sb = 0.0;
  for (int q = s.group_begin[k]; q < s.group_begin[k + 1]; ++q) {
    const double shift = k > 0 ? s.coef.row(q).head(k).dot(yk) : 0.0;
    if (std::isfinite(s.lower[q])) sa += std::exp((s.lower[q] - shift - *a) / tau);
    if (std::isfinite(s.upper[q])) sb += std::exp((*b - (s.upper[q] - shift)) / tau);
  }
  if (std::isfinite(*a)) *a += tau * std::log(sa);
  if (std::isfinite(*b)) *b -= tau * std::log(sb);
}

// The tilt μ for which the mean of N(μ, 1) truncated to [a, b] equals y (a < y < b): a 1-D
// convex problem (d/dμ of the mean is the variance, in (0, 1]); safeguarded Newton.
double solve_tilt(double a, double b, double y) {
  auto h = [&](double mu, double* var) {
    const TruncatedMoments m = truncated_moments(a - mu, b - mu);
    *var = m.variance;
    return mu + m.mean - y;
  };
  double var = 0.0;
  const double mu0 = y;
  const double h0 = h(mu0, &var);
  if (h0 == 0.0) return mu0;
  // Bracket [lo, hi] with h(lo) ≤ 0 ≤ h(hi), by doubling steps away from y (h increases).
  double lo = mu0, hi = mu0, step = 1.0, v2 = 0.0;
  if (h0 > 0.0) {
    lo = mu0 - step;
    for (int i = 0; i < 200 && h(lo, &v2) > 0.0; ++i) {
      hi = lo;
      step *= 2.0;
      lo = mu0 - step;
    }
  } else {
    hi = mu0 + step;
    for (int i = 0; i < 200 && h(hi, &v2) < 0.0; ++i) {
      lo = hi;
      step *= 2.0;
      hi = mu0 + step;
    }
  }
  double mu = 0.5 * (lo + hi);
  double hv = 0.0;
  for (int it = 0; it < 200; ++it) {
    hv = h(mu, &var);
    if (hv < 0.0)
      lo = mu;
    else
      hi = mu;
    if (std::abs(hv) <= 1e-14 * (1.0 + std::abs(y)) || hi - lo <= 1e-15 * (1.0 + std::abs(mu)))
      break;
    double next = var > 0.0 ? mu - hv / var : 0.5 * (lo + hi);
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    mu = next;
  }
  return mu;
}

// φ_τ(y) = min_μ ψ_τ(y, μ) (−∞ outside the (smoothed) region), with the minimising μ.
bool reduced_objective(const TiltingSetup& s, const Eigen::VectorXd& y, double tau,
                       Eigen::VectorXd* mu, double* phi) {
  const int r = s.pivots, p = r - 1;
  mu->resize(p);
  for (int k = 0; k < p; ++k) {
    double a, b;
    smoothed_interval(s, k, y.data(), tau, &a, &b);
    if (!(a < y[k] && y[k] < b)) return false;
    (*mu)[k] = solve_tilt(a, b, y[k]);
  }
  double a, b;
  smoothed_interval(s, r - 1, y.data(), tau, &a, &b);
  if (!(a < b)) return false;
  return tilting_psi_system(s, y, *mu, phi, nullptr, nullptr, tau) && std::isfinite(*phi);
}

// Damped Newton ascent on the concave φ_τ from a strictly interior y.
bool ascent_saddle(const TiltingSetup& s, int max_iterations, double tol, double tau,
                   Eigen::VectorXd* y, Eigen::VectorXd* mu, int* iterations) {
  const int p = s.pivots - 1;
  double phi;
  if (!reduced_objective(s, *y, tau, mu, &phi)) return false;
  Eigen::VectorXd F, mu2;
  Eigen::MatrixXd J;
  for (int it = 0; it < max_iterations; ++it) {
    double psi;
    if (!tilting_psi_system(s, *y, *mu, &psi, &F, &J, tau)) return false;
    const Eigen::VectorXd g = F.head(p);
    if (g.lpNorm<Eigen::Infinity>() <= tol) return true;
    // Newton ascent direction (−S)⁻¹ g, S the Schur complement at μ(y) (where F_μ = 0):
    // newton_direction solves J Δ = −F, which for F = (−g, 0) gives (−S) Δy = −g.
    Eigen::VectorXd Fy_only = Eigen::VectorXd::Zero(2 * p);
    Fy_only.head(p) = -g;
    Eigen::VectorXd step;
    if (!newton_direction(J, Fy_only, p, &step)) return false;
    Eigen::VectorXd dy = -step.head(p);
    double decrement = g.dot(dy);
    if (!(decrement > 0.0)) {
      dy = g;  // S singular or rounding: steepest ascent
      decrement = g.squaredNorm();
    }
    ++*iterations;
    if (0.5 * decrement <= 1e-13 * std::max(1.0, std::abs(phi))) return true;
    bool accepted = false;
    double t = 1.0;
    for (int ls = 0; ls < 60 && !accepted; ++ls, t *= 0.5) {
      const Eigen::VectorXd y2 = *y + t * dy;
      double phi2;
      if (reduced_objective(s, y2, tau, &mu2, &phi2) && phi2 >= phi + 1e-4 * t * decrement) {
        *y = y2;
        mu->swap(mu2);
        phi = phi2;
        accepted = true;
      }
    }
    if (!accepted) return 0.5 * decrement <= 1e-9 * std::max(1.0, std::abs(phi));
  }
  return false;
}

}  // namespace

// ── Public functions ───────────────────────────────────────────────────────────────────────

std::string TiltingOptions::validate() const {
  if (max_newton_iterations < 0)
    return fmt::format("max_newton_iterations must be >= 0 (got {})", max_newton_iterations);
  if (max_fallback_iterations < 0)
    return fmt::format("max_fallback_iterations must be >= 0 (got {})", max_fallback_iterations);
  if (!(tolerance > 0.0) || !std::isfinite(tolerance))
    return fmt::format("tolerance must be a positive finite number (got {})", tolerance);
  if (lp_iteration_limit < 0)
    return fmt::format("lp_iteration_limit must be >= 0 (got {})", lp_iteration_limit);
  return {};
}

std::string_view to_string(TiltingSolve s) {
  switch (s) {
    case TiltingSolve::kTrivial:
      return "trivial";
    case TiltingSolve::kNewton:
      return "newton";
    case TiltingSolve::kSmoothed:
      return "smoothed";
    case TiltingSolve::kFallback:
      return "fallback";
    case TiltingSolve::kNotConverged:
      return "not-converged";
    case TiltingSolve::kEmpty:
      return "empty";
  }
  return "unknown";
}

TruncatedMoments truncated_moments(double c, double d) {
  assert(c < d);
  if (is_narrow(c, d)) return narrow_moments(c, d);
  TruncatedMoments m;
  m.log_mass = log_normal_interval(c, d);
  const bool fc = std::isfinite(c), fd = std::isfinite(d);
  m.alpha = fc ? std::exp(log_normal_pdf(c) - m.log_mass) : 0.0;
  m.beta = fd ? std::exp(log_normal_pdf(d) - m.log_mass) : 0.0;
  m.mean = m.alpha - m.beta;
  m.mean_minus_c = fc ? m.mean - c : kInf;
  m.d_minus_mean = fd ? d - m.mean : kInf;
  const double ca = fc ? c * m.alpha : 0.0;
  const double db = fd ? d * m.beta : 0.0;
  // Cancels only mildly here (one-sided tails: relative error ~ c² eps).
  m.variance = std::clamp(1.0 + ca - db - m.mean * m.mean, 1e-300, 1.0);
  return m;
}

bool TiltingSetup::matches(const Gaussian& g, const LinearConstraints& region) const {
  return region.A.rows() == region_A.rows() && region.A.cols() == region_A.cols() &&
         region.A == region_A && region.lower == region_lower && region.upper == region_upper &&
         g.mean().size() == mean.size() && g.mean() == mean &&
         g.cholesky().rows() == cholesky.rows() && g.cholesky().cols() == cholesky.cols() &&
         g.cholesky() == cholesky;
}

void TiltingSetup::interval(int k, const double* y, double* a, double* b) const {
  int ia, ib;
  active_interval(*this, k, y, a, b, &ia, &ib);
}

Eigen::VectorXd TiltingSetup::interior_white_point() const {
  assert(!is_empty());
  if (pivots == 0) return Eigen::VectorXd::Zero(white_dim);
  return rotation.transpose() * y_star;
}

namespace {

// One side of group k's merged interval at y: the exact max (min) of the piece limits, or its
// log-sum-exp smoothing with temperature τ, with the gradient weights and their covariance.
double merged_limit(const TiltingSetup& s, int k, const Eigen::VectorXd& y, double tau,
                    bool lower_side, std::vector<double>& val, Eigen::VectorXd& grad,
                    Eigen::MatrixXd& cov, bool* one, int* piece) {
  const int p0 = s.group_begin[k], p1 = s.group_begin[k + 1];
  const Eigen::Map<const Eigen::VectorXd> yk(y.data(), k);
  val.resize(p1 - p0);
  const Eigen::VectorXd& lim = lower_side ? s.lower : s.upper;
  const double sign = lower_side ? 1.0 : -1.0;  // soft-max of ℓ, or −soft-max of −υ
  double best = -kInf;
  int arg = -1, finite = 0;
  for (int q = p0; q < p1; ++q) {
    const double shift = k > 0 ? s.coef.row(q).head(k).dot(yk) : 0.0;
    val[q - p0] = sign * (lim[q] - shift);
    if (std::isfinite(val[q - p0])) {
      ++finite;
      if (val[q - p0] > best) {
        best = val[q - p0];
        arg = q;
      }
    }
  }
  grad.setZero(k);
  *one = true;
  *piece = arg;
  if (arg < 0) return sign * best;  // ∓∞: no finite limit on this side
  if (tau <= 0.0 || finite == 1) {
    if (k > 0) grad = s.coef.row(arg).head(k).transpose();
    return sign * best;
  }
  double sum = 0.0;
  for (int q = p0; q < p1; ++q)
    if (std::isfinite(val[q - p0])) sum += std::exp((val[q - p0] - best) / tau);
  if (k > 0) cov.setZero(k, k);
  double wmax = 0.0;
  for (int q = p0; q < p1; ++q) {
    if (!std::isfinite(val[q - p0])) continue;
    const double w = std::exp((val[q - p0] - best) / tau) / sum;
    wmax = std::max(wmax, w);
    if (k > 0 && w > 0.0) {
      const auto c = s.coef.row(q).head(k).transpose();
      grad += w * c;
      cov.noalias() += w * c * c.transpose();
    }
  }
  *one = wmax == 1.0;
  if (k > 0 && !*one) cov.noalias() -= grad * grad.transpose();
  return sign * (best + tau * std::log(sum));
}

}  // namespace

bool tilting_psi_system(const TiltingSetup& s, const Eigen::VectorXd& y, const Eigen::VectorXd& mu,
                        double* psi, Eigen::VectorXd* F, Eigen::MatrixXd* J, double smoothing) {
  const int r = s.pivots, p = r - 1;
  assert(r >= 1 && y.size() >= p && mu.size() >= p);
  const double tau = smoothing;
  if (F) F->setZero(2 * p);
  if (J) J->setZero(2 * p, 2 * p);
  double total = 0.0;
  Eigen::VectorXd ra, rb;  // −∂a/∂y_<k and −∂b/∂y_<k (the active, or soft-weighted, pieces)
  Eigen::MatrixXd cov_a, cov_b;
  std::vector<double> val;
  for (int k = 0; k < r; ++k) {
    bool one_a, one_b;
    int ia, ib;
    const double a = merged_limit(s, k, y, tau, true, val, ra, cov_a, &one_a, &ia);
    const double b = merged_limit(s, k, y, tau, false, val, rb, cov_b, &one_b, &ib);
    if (!(a < b)) {
      if (psi) *psi = -kInf;
      return false;
    }
    const double mk = k < p ? mu[k] : 0.0;
    // A tilt far beyond the limits (|μ_k| ≫ b − a, e.g. a diverging Newton iterate) rounds the
    // shifted interval to a point: no mass is representable there, as for a < b failing.
    if (!(a - mk < b - mk)) {
      if (psi) *psi = -kInf;
      return false;
    }
    const TruncatedMoments t = truncated_moments(a - mk, b - mk);
    total += t.log_mass;
    if (k < p) total += 0.5 * mk * mk - y[k] * mk;
    // One two-sided row gives both limits: use the combined (cancellation-free) forms.
    const bool same = one_a && one_b && ia == ib;
    if (F) {
      // ∂ψ/∂μ_k = μ_k − y_k + E[truncated];  ∂ψ/∂y_j = −μ_j + Σ_k (α_k Ra_kj − β_k Rb_kj).
      if (k < p) {
        (*F)[p + k] = mk - y[k] + t.mean;
        (*F)[k] -= mk;
      }
      for (int j = 0; j < k; ++j)
        (*F)[j] += same ? t.mean * ra[j] : t.alpha * ra[j] - t.beta * rb[j];
    }
    if (J) {
      // Second derivatives of Ψ(c, d) = log(Φ(d) − Φ(c)): Ψ_cc = −α(α − c), Ψ_cd = αβ,
      // Ψ_dd = −β(d + β), with α − c = (m − c) + β and d + β = (d − m) + α.
      const double psi_cc = t.alpha > 0.0 ? -t.alpha * (t.mean_minus_c + t.beta) : 0.0;
      const double psi_dd = t.beta > 0.0 ? -t.beta * (t.d_minus_mean + t.alpha) : 0.0;
      const double psi_cd = t.alpha * t.beta;
      const double am = t.alpha > 0.0 ? t.alpha * t.mean_minus_c : 0.0;
      const double bm = t.beta > 0.0 ? t.beta * t.d_minus_mean : 0.0;
      for (int j = 0; j < k; ++j) {
        for (int i = 0; i <= j; ++i) {
          double h = same ? (t.variance - 1.0) * ra[j] * ra[i]
                          : psi_cc * ra[j] * ra[i] + psi_cd * (ra[j] * rb[i] + rb[j] * ra[i]) +
                                psi_dd * rb[j] * rb[i];
          // Curvature of the smoothed limits: Ψ_a ∇²a + Ψ_b ∇²b = −(α cov_a + β cov_b)/τ.
          if (!one_a && t.alpha > 0.0) h -= t.alpha * cov_a(j, i) / tau;
          if (!one_b && t.beta > 0.0) h -= t.beta * cov_b(j, i) / tau;
          (*J)(j, i) += h;
          if (i != j) (*J)(i, j) += h;
        }
      }
      if (k < p) {
        // ∂²ψ/∂μ_k∂y_j = −δ_kj − α(m − c) Ra_kj − β(d − m) Rb_kj;  ∂²ψ/∂μ_k² = Var_k.
        for (int j = 0; j < k; ++j) {
          const double h = same ? -(am + bm) * ra[j] : -am * ra[j] - bm * rb[j];
          (*J)(j, p + k) += h;
          (*J)(p + k, j) += h;
        }
        (*J)(k, p + k) -= 1.0;
        (*J)(p + k, k) -= 1.0;
        (*J)(p + k, p + k) = t.variance;
      }
    }
  }
  if (psi) *psi = total;
  return true;
}

namespace {

// prepare_tilting's steps, in order: reduce the white region's rows, find an interior start,
// solve for the saddle point (Newton from the parent's or the cold start, else a smoothing
// homotopy), then certify the bound ψ*.

enum class Reduced { kEmpty, kTrivial, kGroups };

// The rows that constrain anything, reduced by GGE (facets preferred as pivots when rows are
// merged) and, when rows were merged, tightened by their projections: redundant, valid bounds
// that make the early intervals exact. Fills s's reduction fields and `red`.
Reduced reduce_rows(const LinearConstraints& w, const TiltingOptions& options, const LpContext& ctx,
                    TiltingSetup* s, Reduction* red) {
  // Rows with two infinite limits constrain nothing.
  std::vector<int> keep;
  for (int i = 0; i < w.rows(); ++i)
    if (std::isfinite(w.lower[i]) || std::isfinite(w.upper[i])) keep.push_back(i);
  const int m = static_cast<int>(keep.size()), n = s->white_dim;
  if (m == 0) {
    s->solve = TiltingSolve::kTrivial;
    s->pivots = 0;
    s->rotation.resize(0, n);
    s->group_begin.assign(1, 0);
    s->psi_star = 0.0;
    return Reduced::kTrivial;
  }
  Eigen::MatrixXd B(m, n);
  Eigen::VectorXd lo(m), hi(m);
  for (int i = 0; i < m; ++i) {
    B.row(i) = w.A.row(keep[i]);
    lo[i] = w.lower[keep[i]];
    hi[i] = w.upper[keep[i]];
  }

  // With more rows than white dimensions some rows are merged: prefer facets as pivots.
  std::vector<char> facet(m, 1);
  if (options.prefer_facets && m > n) facet = facet_rows(B, lo, hi, ctx);
  *red = gge_reduce(B, lo, hi, facet);
  const int r = static_cast<int>(red->groups.size());
  s->pivots = r;
  s->rotation = red->rotation;
  s->merged_rows = red->merged;

  if (options.tighten_projection && red->merged > 0) {
    Eigen::VectorXd plo, phi;
    if (!projection_bounds(red->groups, &plo, &phi, ctx)) return Reduced::kEmpty;
    for (int k = 0; k < r; ++k) {
      if (!std::isfinite(plo[k]) && !std::isfinite(phi[k])) continue;
      Piece p;
      p.coef = Eigen::VectorXd::Zero(k);
      p.lower = plo[k];
      p.upper = phi[k];
      p.row = -1;
      red->groups[k].push_back(std::move(p));
    }
  }
  store_groups(red->groups, s);
  return Reduced::kGroups;
}

// A point of the region found without LPs: up to kStartProposals untilted proposals (each y_k
// drawn from N(0, 1) on its merged interval given y_<k, from a fixed stream), the first that
// stays strictly inside. For when the interior-point LP decided nothing.
constexpr int kStartProposals = 64;
bool interior_by_proposals(const TiltingSetup& s, Eigen::VectorXd* y) {
  const int r = s.pivots;
  RandomStream rng(0x74696c74ULL, 0x7374617274ULL);  // "tilt", "start"
  y->setZero(r);
  for (int attempt = 0; attempt < kStartProposals; ++attempt) {
    bool alive = true;
    for (int k = 0; k < r && alive; ++k) {
      double a, b;
      s.interval(k, y->data(), &a, &b);
      alive = a < b;
      if (alive) (*y)[k] = sample_truncated_standard_normal(a, b, rng);
    }
    if (alive && strictly_inside(s, *y)) return true;
  }
  return false;
}

// Feasibility: the GGE point, else the LP point of largest inscribed ball, else (the LP failed,
// or its point is not strictly inside by rounding) a surviving untilted proposal. kEmpty only on
// an LP's proof (infeasible, or a radius ≤ 1e-9: measure zero); kUndecided when no LP decided
// and no proposal survived.
enum class Start { kFound, kEmpty, kUndecided };
Start interior_start(const Reduction& red, const LpContext& ctx, TiltingSetup* s,
                     Eigen::VectorXd* yhat) {
  if (sequential_means(red.groups, yhat)) return Start::kFound;
  Eigen::VectorXd ylp;
  const InteriorPoint ip = interior_point(red.groups, &ylp, ctx);
  if (ip.status == LpStatus::kInfeasible) return Start::kEmpty;
  if (ip.status == LpStatus::kOptimal) {
    if (ip.radius <= kEmptyRadius) return Start::kEmpty;
    if (strictly_inside(*s, ylp)) {
      *yhat = ylp;
      return Start::kFound;
    }
  }
  Eigen::VectorXd yp;
  if (interior_by_proposals(*s, &yp)) {
    *yhat = yp;
    return Start::kFound;
  }
  return Start::kUndecided;
}

// 1. Newton on the exact system (Botev's case: ψ smooth at the saddle), from the parent's saddle
//    point mapped through white coordinates when that start is better than the cold one, then
//    from the cold start (ŷ, 0). A converged point is a global saddle even on a kink: the active
//    pieces' function is concave with zero gradient there and bounds ψ.
bool newton_from_starts(const TiltingSetup* parent, const Eigen::VectorXd& y_cold,
                        const Eigen::VectorXd& mu_cold, const TiltingOptions& options,
                        TiltingSetup* s, Eigen::VectorXd* y, Eigen::VectorXd* mu) {
  bool solved = false;
  if (parent && !parent->is_empty() && parent->pivots >= 2 && parent->white_dim == s->white_dim) {
    const int p = static_cast<int>(y_cold.size());
    const Eigen::VectorXd z = parent->rotation.transpose() * parent->y_star;
    const Eigen::VectorXd nu = parent->rotation.transpose() * parent->mu_star;
    *y = (s->rotation * z).head(p);
    *mu = (s->rotation * nu).head(p);
    // Pull y into the region along the segment from the interior cold start.
    const Eigen::VectorXd y0 = *y;
    for (double t = 0.5; !strictly_inside(*s, *y) && t > 1e-3; t *= 0.5)
      *y = y_cold + t * (y0 - y_cold);
    double psi_w, psi_c;
    Eigen::VectorXd Fw, Fc;
    const bool ok_w =
        strictly_inside(*s, *y) && tilting_psi_system(*s, *y, *mu, &psi_w, &Fw, nullptr);
    const bool ok_c = tilting_psi_system(*s, y_cold, mu_cold, &psi_c, &Fc, nullptr);
    if (ok_w && (!ok_c || Fw.squaredNorm() < Fc.squaredNorm())) {
      solved = newton_saddle(*s, options.max_newton_iterations, options.tolerance, 0.0, y, mu,
                             &s->newton_iterations) &&
               strictly_inside(*s, *y);
      s->warm_started = solved;
    }
  }
  if (!solved) {
    *y = y_cold;
    *mu = mu_cold;
    solved = newton_saddle(*s, options.max_newton_iterations, options.tolerance, 0.0, y, mu,
                           &s->newton_iterations) &&
             strictly_inside(*s, *y);
  }
  return solved;
}

// A point (y, μ) of the saddle-point solve and the temperature τ of its stage (0: the exact
// system): a candidate tilt for the certified bound.
struct SolvePoint {
  Eigen::VectorXd y, mu;
  double tau = 0.0;
};

// 2. The saddle lies on a kink of the merged intervals (or Newton failed from its start): a
//    homotopy on ψ_τ (log-sum-exp limits, smooth and still convex–concave), τ = 10^−1 … 10^−8,
//    each stage by Newton from the previous stage's point, else by the damped ascent on φ_τ.
//    Stages are limited by rounding: ∇ψ_τ varies on the scale τ, so its tolerance is
//    max(tol, 1e-15/τ). Sets s->solve; returns the last τ reached (0 if none) and appends the
//    end point of every stage that succeeded to `stages` (the last one is (*y, *mu)).
double smoothing_homotopy(const Eigen::VectorXd& y_cold, const Eigen::VectorXd& mu_cold,
                          const TiltingOptions& options, TiltingSetup* s, Eigen::VectorXd* y,
                          Eigen::VectorXd* mu, std::vector<SolvePoint>* stages) {
  const auto p = y_cold.size();
  if (!strictly_inside(*s, *y) || !tilting_psi_system(*s, *y, *mu, nullptr, nullptr, nullptr)) {
    *y = y_cold;
    *mu = mu_cold;
  }
  double tau_final = 0.0;
  bool last_stage = false, used_ascent = false;
  for (double tau = 1e-1; tau >= 0.99e-8; tau *= 0.1) {
    const double tol = std::max(options.tolerance, 1e-15 / tau);
    Eigen::VectorXd y2 = *y, mu2 = *mu;
    bool ok = newton_saddle(*s, options.max_newton_iterations, tol, tau, &y2, &mu2,
                            &s->newton_iterations) &&
              strictly_inside(*s, y2);
    if (!ok) {
      y2 = *y;
      ok = ascent_saddle(*s, options.max_fallback_iterations, tol, tau, &y2, &mu2,
                         &s->fallback_iterations) &&
           mu2.size() == p;
      used_ascent = used_ascent || ok;
    }
    last_stage = ok;
    // A failed stage is skipped, not fatal: at large τ the smoothed region (its limits lifted by
    // up to τ log(pieces)) may not contain the start when many rows are merged, while a smaller
    // τ does (measured: tilting-bound regions of 10–15 rows at d = 3, 5 failed at τ = 0.1).
    if (!ok) continue;
    *y = y2;
    *mu = mu2;
    tau_final = tau;
    stages->push_back({y2, mu2, tau});
  }
  s->solve = !last_stage   ? TiltingSolve::kNotConverged
             : used_ascent ? TiltingSolve::kFallback
                           : TiltingSolve::kSmoothed;
  return tau_final;
}

// A set-up whose ψ majorises s's for every y and μ (docs/design.md §3.5): in each group the
// lower limits are replaced by one convex combination of them (at most their max, and
// log(Φ(b) − Φ(a)) decreases in a), the upper limits by one (at least their min), with the
// log-sum-exp weights of temperature τ at y (the active pieces for τ = 0). Its limits are affine
// in y, so its ψ is smooth and concave in y, and its domain contains s's.
TiltingSetup weighted_majorant(const TiltingSetup& s, const Eigen::VectorXd& y, double tau) {
  const int r = s.pivots;
  TiltingSetup m;
  m.pivots = r;
  m.white_dim = s.white_dim;
  m.coef = TiltingSetup::RowMatrix::Zero(2 * r, std::max(r, 1));
  m.lower = Eigen::VectorXd::Constant(2 * r, -kInf);
  m.upper = Eigen::VectorXd::Constant(2 * r, kInf);
  m.piece_row.assign(2 * r, -1);
  m.group_begin.resize(r + 1);
  for (int k = 0; k < r; ++k) {
    m.group_begin[k] = 2 * k;
    double a, b;
    int ia, ib;
    active_interval(s, k, y.data(), &a, &b, &ia, &ib);
    const Eigen::Map<const Eigen::VectorXd> yk(y.data(), k);
    double sum_a = 0.0, sum_b = 0.0;
    for (int q = s.group_begin[k]; q < s.group_begin[k + 1]; ++q) {
      const double shift = k > 0 ? s.coef.row(q).head(k).dot(yk) : 0.0;
      if (std::isfinite(s.lower[q]) && std::isfinite(a)) {
        const double w = tau > 0.0 ? std::exp((s.lower[q] - shift - a) / tau) : q == ia;
        if (w > 0.0) {
          if (!std::isfinite(m.lower[2 * k])) m.lower[2 * k] = 0.0;
          m.lower[2 * k] += w * s.lower[q];
          if (k > 0) m.coef.row(2 * k).head(k) += w * s.coef.row(q).head(k);
          sum_a += w;
        }
      }
      if (std::isfinite(s.upper[q]) && std::isfinite(b)) {
        const double w = tau > 0.0 ? std::exp((b - (s.upper[q] - shift)) / tau) : q == ib;
        if (w > 0.0) {
          if (!std::isfinite(m.upper[2 * k + 1])) m.upper[2 * k + 1] = 0.0;
          m.upper[2 * k + 1] += w * s.upper[q];
          if (k > 0) m.coef.row(2 * k + 1).head(k) += w * s.coef.row(q).head(k);
          sum_b += w;
        }
      }
    }
    if (sum_a > 0.0) {
      m.lower[2 * k] /= sum_a;
      m.coef.row(2 * k) /= sum_a;
    }
    if (sum_b > 0.0) {
      m.upper[2 * k + 1] /= sum_b;
      m.coef.row(2 * k + 1) /= sum_b;
    }
  }
  m.group_begin[r] = 2 * r;
  return m;
}

// sup_y ψ(y, μ) for fixed μ of a set-up whose ψ is smooth in y (a weighted_majorant): damped
// Newton ascent on the concave ψ(·, μ) from *y_io, stopped when the Newton decrement
// λ² = gᵀ(−H)⁻¹g falls to 1e-12 (1 + |ψ|). Then *sup = ψ + λ² (the quadratic model puts the
// supremum λ²/2 above ψ: an estimate, not a bound; linearized_bound at *y_io is the bound).
// False when no maximiser is found (e.g. ψ(·, μ) unbounded above).
bool maximize_over_y(const TiltingSetup& m, const Eigen::VectorXd& mu, Eigen::VectorXd* y_io,
                     int max_iterations, double* sup, int* iterations) {
  const int p = m.pivots - 1;
  Eigen::VectorXd& y = *y_io;  // the last accepted iterate on return, converged or not
  double psi = -kInf, psi2;
  Eigen::VectorXd F, F2;
  Eigen::MatrixXd J, J2;
  if (!tilting_psi_system(m, y, mu, &psi, &F, &J)) return false;
  for (int it = 0;; ++it) {
    const Eigen::VectorXd g = F.head(p);
    const Eigen::MatrixXd negH = -J.topLeftCorner(p, p);
    Eigen::LLT<Eigen::MatrixXd> llt(negH);
    if (llt.info() != Eigen::Success) return false;
    const Eigen::VectorXd dy = llt.solve(g);
    const double decrement = g.dot(dy);
    if (!std::isfinite(decrement) || decrement < 0.0) return false;
    if (decrement <= 1e-12 * (1.0 + std::abs(psi))) {
      *sup = psi + decrement;
      return true;
    }
    if (it == max_iterations) return false;
    ++*iterations;
    bool accepted = false;
    for (double t = 1.0; t > 1e-12 && !accepted; t *= 0.5) {
      const Eigen::VectorXd y2 = y + t * dy;
      if (tilting_psi_system(m, y2, mu, &psi2, &F2, &J2) && psi2 >= psi + 1e-4 * t * decrement) {
        y = y2;
        psi = psi2;
        F.swap(F2);
        J.swap(J2);
        accepted = true;
      }
    }
    if (!accepted) return false;
  }
}

// A box containing the first p coordinates of every proposal: y_k lies in its merged interval
// [a_k(y_<k), b_k(y_<k)], and over the box of y_<k, a_k ≥ max over its pieces of the piece's
// minimum and b_k ≤ min of the maxima (interval arithmetic, widened by a relative 1e-12 for
// rounding). Sides may be infinite.
void support_box(const TiltingSetup& s, int p, Eigen::VectorXd* lo, Eigen::VectorXd* hi) {
  lo->setConstant(p, -kInf);
  hi->setConstant(p, kInf);
  for (int k = 0; k < p; ++k) {
    for (int q = s.group_begin[k]; q < s.group_begin[k + 1]; ++q) {
      // The range [smin, smax] of the shift coef · y_<k over the box, and its magnitude.
      double smin = 0.0, smax = 0.0, mag = 0.0;
      for (int j = 0; j < k; ++j) {
        const double c = s.coef(q, j);
        if (c == 0.0) continue;
        const double u = c * (*lo)[j], v = c * (*hi)[j];
        smin += std::min(u, v);
        smax += std::max(u, v);
        mag += std::max(std::abs(u), std::abs(v));
      }
      if (std::isfinite(s.lower[q])) {
        const double a = s.lower[q] - smax;
        (*lo)[k] = std::max((*lo)[k], a - 1e-12 * (std::abs(s.lower[q]) + mag));
      }
      if (std::isfinite(s.upper[q])) {
        const double b = s.upper[q] - smin;
        (*hi)[k] = std::min((*hi)[k], b + 1e-12 * (std::abs(s.upper[q]) + mag));
      }
    }
  }
}

// The concavity certificate. m's ψ(·, μ) is concave and majorises s's, and g is its gradient at
// y (m = s: the gradient of the active pieces' ψ, which majorises ψ and touches it at y; m = a
// weighted_majorant: its own). Then ψ(y', μ) ≤ ψ_m(y, μ) + g·(y' − y) for every y', so over the
// support box [lo, hi] of the proposals sup ψ(·, μ) ≤ ψ_m(y, μ) + Σ_j max(g_j (lo_j − y_j),
// g_j (hi_j − y_j)), plus a relative 1e-12 for rounding: a bound for any y and μ, tight when
// y maximises ψ_m(·, μ). +∞ when ψ_m is not finite at y or the box is open where g points.
double linearized_bound(const TiltingSetup& m, const Eigen::VectorXd& y, const Eigen::VectorXd& mu,
                        const Eigen::VectorXd& lo, const Eigen::VectorXd& hi) {
  const int p = m.pivots - 1;
  double psi = -kInf;
  Eigen::VectorXd F;
  if (!tilting_psi_system(m, y, mu, &psi, &F, nullptr) || !std::isfinite(psi)) return kInf;
  double rise = 0.0, mag = std::abs(psi);
  for (int j = 0; j < p; ++j) {
    const double g = F[j];
    if (g == 0.0) continue;
    const double t = g > 0.0 ? g * (hi[j] - y[j]) : g * (lo[j] - y[j]);
    if (!std::isfinite(t)) return kInf;
    rise += std::max(t, 0.0);  // y may lie outside the box: never credit a negative rise
    mag += std::abs(t);
  }
  return psi + rise + 1e-12 * mag;
}

// The concavity certificate on a trust region, for directions in which the support box is
// open. D = {y + L u : ‖u‖_∞ ≤ R}, L = C⁻ᵀ with C Cᵀ = −∇²_y ψ_m (D is about R Newton units
// wide). If at the centre c of every face of D the linearisation of ψ_m (valid on the whole
// face by concavity) stays below ψ_m(y, μ), then ψ_m is below ψ_m(y, μ) on ∂D, hence outside D
// too (on the segment from y to a point y' outside D, concavity puts ψ_m(y') below the value
// where the segment leaves D), and inside D it is at most ψ_m(y, μ) + R ‖Lᵀ∇ψ_m(y)‖₁. Tries
// R = 1, 4, 0.25; +∞ when none qualifies (ψ_m not strictly concave, or sup at infinity).
double trust_region_bound(const TiltingSetup& m, const Eigen::VectorXd& y,
                          const Eigen::VectorXd& mu) {
  const int p = m.pivots - 1;
  double psi = -kInf;
  Eigen::VectorXd F;
  Eigen::MatrixXd J;
  if (p < 1 || !tilting_psi_system(m, y, mu, &psi, &F, &J) || !std::isfinite(psi)) return kInf;
  const Eigen::MatrixXd negH = -J.topLeftCorner(p, p);
  const Eigen::LLT<Eigen::MatrixXd> llt(negH);
  if (llt.info() != Eigen::Success) return kInf;
  const Eigen::MatrixXd L =
      llt.matrixU().solve(Eigen::MatrixXd::Identity(p, p));  // U⁻¹ = C⁻ᵀ, U = Cᵀ
  if (!L.allFinite()) return kInf;
  const double inner = (L.transpose() * F.head(p)).lpNorm<1>();
  Eigen::VectorXd Fc;
  for (const double R : {1.0, 4.0, 0.25}) {
    bool below = true;
    for (int j = 0; j < p && below; ++j) {
      for (const double sign : {1.0, -1.0}) {
        const Eigen::VectorXd c = y + sign * R * L.col(j);
        double psi_c = -kInf;
        if (!tilting_psi_system(m, c, mu, &psi_c, &Fc, nullptr) || !std::isfinite(psi_c)) {
          below = false;  // no linearisation at c (outside ψ_m's domain)
          break;
        }
        Eigen::VectorXd gu = L.transpose() * Fc.head(p);
        gu[j] = 0.0;
        const double face = psi_c + R * gu.lpNorm<1>();
        if (!(face + 1e-12 * (std::abs(psi_c) + R * gu.lpNorm<1>()) < psi)) {
          below = false;
          break;
        }
      }
    }
    if (below) return psi + R * inner + 1e-12 * (std::abs(psi) + R * inner);
  }
  return kInf;
}

// The tilted certificates at one point (y, μ) of a solve that did not converge on the exact
// system (see certified_log_bound): the smallest of linearized_bound at (y, μ) with the exact ψ
// and, at the end of the Newton ascent with μ fixed on a weighted majorant of ψ(·, μ) (weights
// at y, temperature τ), linearized_bound and trust_region_bound. +∞ when none applies.
double tilted_certificate(const TiltingSetup& s, const SolvePoint& point, const Eigen::VectorXd& lo,
                          const Eigen::VectorXd& hi, int* iterations) {
  double tilted = linearized_bound(s, point.y, point.mu, lo, hi);
  const TiltingSetup majorant = weighted_majorant(s, point.y, point.tau);
  Eigen::VectorXd y_end = point.y;
  double sup = kInf;
  maximize_over_y(majorant, point.mu, &y_end, kMajorantIterations, &sup, iterations);
  return std::min({tilted, linearized_bound(majorant, y_end, point.mu, lo, hi),
                   trust_region_bound(majorant, y_end, point.mu)});
}

// The certified bound ψ* ≥ sup_y ψ(y, μ*) over the proposal's support (docs/design.md §3.5),
// the tilt μ* and point y* it belongs to, and s->kkt_residual there. ψ(y, μ) at a point that is
// not the saddle point is no bound: ℓ ≤ sup_y exp ψ(y, μ) holds for every μ (Botev 2017,
// eq. (10), with μ only deciding how tight), but ψ(y, μ) equals that supremum only where y
// maximises ψ(·, μ), i.e. where ∇_y ψ = 0 (on the concave active pieces); with ∇_y ψ ≠ 0 it is
// strictly below the supremum, and may be below ℓ (a fuzz finding: KKT residual 2.7e4, ψ 3.05
// nats below log ℓ). So:
//  * after Newton on the exact system (‖∇ψ‖_∞ ≤ tolerance, 1e-10) ψ(y*, μ*) is the supremum:
//    the active pieces' ψ is concave in y, majorises ψ and is stationary at y*;
//  * otherwise (a homotopy, or no convergence) the smallest of three concavity certificates
//    (tilted_certificate), each valid whatever the solve, over the solve's points: the last one
//    and the end of every homotopy stage before it. The earlier stages matter where the solve
//    is ill-conditioned: in a far tail the tilt moves by hundreds for a step of y below 1e-4
//    (the variance of a truncated normal there is ~1/b²), so a late stage that "converged" on
//    the flat φ_τ can end on a tilt whose certificate is hundreds of nats looser than an
//    earlier stage's (a fuzz finding: 225.7 nats at τ ≤ 1e-2 against 0.05 at τ = 0.1, which
//    left the tilting sampler an acceptance of e⁻²²⁶). The last point wins ties;
//  * if the untilted certificate is smaller, the tilt is dropped: with μ = 0 every factor of the
//    weight is a probability, so ψ(y, 0) ≤ log(Φ(b₀) − Φ(a₀)) (the first group's interval,
//    independent of y).
// So ψ* bounds every proposal's log-weight up to rounding, whatever the solve. `points` is not
// empty; its last entry is the solve's final point.
double certified_log_bound(const std::vector<SolvePoint>& points, TiltingSetup* s,
                           Eigen::VectorXd* y, Eigen::VectorXd* mu) {
  const int r = s->pivots, p = r - 1;
  auto residual = [&](const SolvePoint& point, double* psi) {
    Eigen::VectorXd F;
    *psi = -kInf;
    tilting_psi_system(*s, point.y, point.mu, psi, &F, nullptr);
    return F.size() ? F.lpNorm<Eigen::Infinity>() : 0.0;
  };
  double psi = -kInf;
  const SolvePoint* best = &points.back();
  if (s->solve == TiltingSolve::kNewton) {
    s->kkt_residual = residual(*best, &psi);
    *y = best->y;
    *mu = best->mu;
    return psi;
  }
  Eigen::VectorXd lo, hi;
  support_box(*s, p, &lo, &hi);
  double tilted = kInf;
  for (auto it = points.rbegin(); it != points.rend(); ++it) {
    // A stage that ended where a later one did (it made no step) gives nothing new.
    if (it != points.rbegin() && it->y == std::prev(it)->y && it->mu == std::prev(it)->mu) continue;
    const double c = tilted_certificate(*s, *it, lo, hi, &s->newton_iterations);
    if (c < tilted) {
      tilted = c;
      best = &*it;
    }
  }
  *y = best->y;
  *mu = best->mu;
  s->kkt_residual = residual(*best, &psi);
  double a, b;
  s->interval(0, y->data(), &a, &b);
  const double untilted = log_tn_mass(a, b);
  if (tilted <= untilted) return tilted;
  // The tilted certificates are looser than the untilted one (an unconverged μ* can make them
  // astronomically loose) or infinite: drop the tilt.
  mu->setZero();
  return untilted;
}

}  // namespace

std::shared_ptr<const TiltingSetup> prepare_tilting(const Gaussian& g,
                                                    const LinearConstraints& region,
                                                    const TiltingOptions& options,
                                                    const WarmStart* warm) {
  const auto* parent = dynamic_cast<const TiltingSetup*>(warm);
  if (parent && parent->matches(g, region)) return std::make_shared<TiltingSetup>(*parent);

  auto s = std::make_shared<TiltingSetup>();
  s->region_A = region.A;
  s->region_lower = region.lower;
  s->region_upper = region.upper;
  s->mean = g.mean();
  s->cholesky = g.cholesky();
  s->white_dim = g.rank();
  s->solve = TiltingSolve::kEmpty;
  if (region.is_trivially_empty()) return s;
  const WhiteRegion white = normalized_white_region(g, region);
  if (white.empty) return s;

  Reduction red;
  const LpContext ctx{options.lp_iteration_limit, &s->lp_solves, &s->lp_failures};
  switch (reduce_rows(white.constraints, options, ctx, s.get(), &red)) {
    case Reduced::kEmpty:
      s->solve = TiltingSolve::kEmpty;
      return s;
    case Reduced::kTrivial:
      return s;
    case Reduced::kGroups:
      break;
  }
  Eigen::VectorXd yhat;
  const Start start = interior_start(red, ctx, s.get(), &yhat);
  if (start == Start::kEmpty) {
    s->solve = TiltingSolve::kEmpty;
    return s;
  }
  const int r = s->pivots;
  double a0, b0;  // group 0's interval does not depend on y
  s->interval(0, yhat.data(), &a0, &b0);
  if (!(a0 < b0)) {
    s->solve = TiltingSolve::kEmpty;  // the first coordinate's rows alone exclude everything
    return s;
  }
  if (start == Start::kUndecided && r >= 2) {
    // An LP failed and nothing found a point: emptiness stays undecided, so the region is kept
    // (never reported empty) with the untilted proposal, μ = 0, whose weights are products of
    // interval probabilities and so at most the first one: ψ* = log(Φ(b₀) − Φ(a₀)), valid for
    // any region. The tilting estimate is unbiased and marked unreliable; every sampler stays
    // exact (its proposals die where the region is empty).
    s->emptiness_undecided = true;
    s->solve = TiltingSolve::kNotConverged;
    s->y_star = yhat;
    s->mu_star = Eigen::VectorXd::Zero(r);
    s->psi_star = truncated_moments(a0, b0).log_mass;
    return s;
  }
  if (r == 1) {
    double a, b;
    s->interval(0, yhat.data(), &a, &b);
    s->y_star = yhat;
    s->mu_star = Eigen::VectorXd::Zero(1);
    s->psi_star = truncated_moments(a, b).log_mass;
    s->solve = TiltingSolve::kTrivial;
    return s;
  }

  const int p = r - 1;
  const Eigen::VectorXd y_cold = yhat.head(p), mu_cold = Eigen::VectorXd::Zero(p);
  Eigen::VectorXd y, mu;
  double tau_final = 0.0;
  std::vector<SolvePoint> points;
  if (newton_from_starts(parent, y_cold, mu_cold, options, s.get(), &y, &mu))
    s->solve = TiltingSolve::kNewton;
  else
    tau_final = smoothing_homotopy(y_cold, mu_cold, options, s.get(), &y, &mu, &points);
  if (points.empty() || points.back().y != y || points.back().mu != mu)
    points.push_back({y, mu, tau_final});
  const double psi = certified_log_bound(points, s.get(), &y, &mu);

  s->y_star.resize(r);
  s->y_star.head(p) = y;
  double a, b;  // the last coordinate at its truncated mean given the others
  s->interval(r - 1, s->y_star.data(), &a, &b);
  s->y_star[r - 1] = truncated_moments(a, b).mean;
  s->mu_star = Eigen::VectorXd::Zero(r);
  s->mu_star.head(p) = mu;
  s->psi_star = psi;
  return s;
}

double tilting_proposal(const TiltingSetup& s, RandomStream& rng, double* y, bool sample_last) {
  const int r = s.pivots;
  double logw = 0.0;
  for (int k = 0; k < r; ++k) {
    double a, b;
    s.interval(k, y, &a, &b);
    if (!(a < b)) return -kInf;
    if (k < r - 1) {
      // y_k = μ_k + Z, Z ~ N(0,1) on [a − μ_k, b − μ_k];  weight factor
      // exp(μ²/2 − y_k μ) (Φ(b − μ) − Φ(a − μ)) = exp(−μ²/2 − Zμ) (...).
      const double mk = s.mu_star[k];
      const double c = a - mk, d = b - mk;
      const double z = sample_truncated_standard_normal(c, d, rng);
      y[k] = mk + z;
      logw += -0.5 * mk * mk - z * mk + log_tn_mass(c, d);
    } else {
      logw += log_tn_mass(a, b);
      if (sample_last) y[k] = sample_truncated_standard_normal(a, b, rng);
    }
  }
  return logw;
}

namespace {

// F⁻¹(u) for N(0, 1) truncated to [c, d], from the tail away from 0 (Φ(−|x|) keeps its relative
// accuracy where Φ(|x|) rounds to 1). Also log(Φ(d) − Φ(c)) from the same two tail masses when
// they do not cancel. False when inversion is not accurate: the masses cancel to below 1e-8
// relative or underflow (the caller then draws exactly by other means).
bool truncated_normal_inverse(double c, double d, double u, double* z, double* log_mass) {
  const bool upper = c > -d;  // the interval lies mostly above 0: invert the upper tail
  const double pc = upper ? normal_cdf(-c) : normal_cdf(c);
  const double pd = upper ? normal_cdf(-d) : normal_cdf(d);
  const double mass = upper ? pc - pd : pd - pc;
  const double far = std::max(pc, pd);
  if (!(mass > 1e-8 * far) || !(far > 0.0)) return false;
  const double p = upper ? pc - u * mass : pc + u * mass;
  if (!(p > 0.0 && p < 1.0)) return false;
  const double x = upper ? -normal_quantile(p) : normal_quantile(p);
  *z = std::clamp(x, c, d);
  *log_mass = mass >= 0.5 * far ? std::log(mass) : log_tn_mass(c, d);
  return true;
}

// One proposal of tilting_proposal's law with the sampled coordinates at the quantiles u
// (r − 1 entries in (0, 1)); rng only where inversion is inaccurate.
double tilting_proposal_at(const TiltingSetup& s, const double* u, RandomStream& rng, double* y) {
  const int r = s.pivots;
  double logw = 0.0;
  for (int k = 0; k < r; ++k) {
    double a, b;
    s.interval(k, y, &a, &b);
    if (!(a < b)) return -kInf;
    if (k < r - 1) {
      const double mk = s.mu_star[k];
      const double c = a - mk, d = b - mk;
      double z, log_mass;
      if (!truncated_normal_inverse(c, d, u[k], &z, &log_mass)) {
        z = sample_truncated_standard_normal(c, d, rng);
        log_mass = log_tn_mass(c, d);
      }
      y[k] = mk + z;
      logw += -0.5 * mk * mk - z * mk + log_mass;
    } else {
      logw += log_tn_mass(a, b);
    }
  }
  return logw;
}

// The reliability rule (tilting.hpp): the weights lie in [0, U], U = exp(ψ*), so their variance
// is at most ℓ (U − ℓ) and the relative standard error at most √((U/ℓ − 1)/n): a certified bar.
void apply_tilting_reliability_rule(double psi_star, double max_log_weight, std::int64_t n,
                                    MassEstimate& e) {
  // Rounding slack of the bound (the homotopy's first-order lift is inside ψ*, ~1e-7 in log).
  constexpr double kLogSlack = 1e-6;
  if (max_log_weight > psi_star + kLogSlack) {
    e.mark_unreliable(
        "a weight exceeded the bound exp(psi*): the saddle point is not the minimax one, so "
        "neither the bound nor the variance is certified");
    return;
  }
  if (!(e.relative_error <= kMaxTrustedRelativeError)) {
    e.mark_unreliable("relative error above 10 %: too few samples for the standard error");
    return;
  }
  const double ratio = std::exp(psi_star - e.log_probability);  // U / ℓ̂ ≥ 1 up to noise
  const double worst = std::sqrt(std::max(ratio - 1.0, 0.0) / static_cast<double>(n));
  if (!(worst <= kMaxTrustedRelativeError))
    e.mark_unreliable(
        "bound exp(psi*) far above the estimate: the weights' certified worst-case relative "
        "standard error exceeds 10 %, so the sample variance is not certified");
}

}  // namespace

MassEstimate tilting_estimate(const TiltingSetup& s, std::int64_t n, RandomStream& rng) {
  MassEstimate e;
  e.error_kind = ErrorKind::kStandardError;
  e.iterations = s.newton_iterations + s.fallback_iterations;
  if (s.is_empty()) {
    e.status = MassStatus::kEmpty;
    e.probability = 0.0;
    e.log_probability = -kInf;
    e.log_upper_bound = -kInf;
    return e;
  }
  e.log_upper_bound = s.psi_star;
  if (s.pivots <= 1) {
    // One group: the mass is an interval mass, exact.
    e.log_probability = s.psi_star;
    e.probability = std::exp(s.psi_star);
    e.error = 0.0;
    e.relative_error = 0.0;
    return e;
  }
  if (n < 2) throw InvalidInput(fmt::format("tilting: samples must be >= 2 (got {})", n));
  // Welford's mean and M2 of w / exp(M), M the running maximum log-weight (rescaled when it
  // grows), so that weights far below the smallest double keep their relative accuracy.
  std::vector<double> y(s.pivots);
  double max_lw = -kInf, mean = 0.0, m2 = 0.0;
  for (std::int64_t i = 0; i < n; ++i) {
    const double lw = tilting_proposal(s, rng, y.data(), false);
    if (lw > max_lw) {
      if (std::isfinite(max_lw)) {
        const double f = std::exp(max_lw - lw);
        mean *= f;
        m2 *= f * f;
      }
      max_lw = lw;
    }
    const double x = std::isfinite(lw) ? std::exp(lw - max_lw) : 0.0;
    const double delta = x - mean;
    mean += delta / static_cast<double>(i + 1);
    m2 += delta * (x - mean);
  }
  e.samples = n;
  if (!(mean > 0.0)) {
    // Every proposal died: the estimate is 0 and its relative error unknown.
    e.probability = 0.0;
    e.log_probability = -kInf;
    e.error = 0.0;
    e.relative_error = kInf;
    e.mark_unreliable("every proposal died: a zero estimate whose error is unknown");
    return e;
  }
  const double variance = m2 / static_cast<double>(n - 1);
  e.log_probability = max_lw + std::log(mean);
  e.probability = std::exp(e.log_probability);
  e.relative_error = std::sqrt(variance / static_cast<double>(n)) / mean;
  e.error = e.relative_error * e.probability;
  apply_tilting_reliability_rule(s.psi_star, max_lw, n, e);
  return e;
}

MassEstimate tilting_estimate_qmc(const TiltingSetup& s, std::int64_t n, int shifts,
                                  RandomStream& rng) {
  if (shifts < 2)
    throw InvalidInput(fmt::format("tilting qmc: randomizations must be >= 2 (got {})", shifts));
  const int dims = s.pivots - 1;
  if (s.is_empty() || dims < 1 || dims > lattice_rule_max_dims())
    return tilting_estimate(s, n, rng);
  const LatticeRule rule = korobov_lattice_rule((n + shifts - 1) / shifts, dims);
  // The tent transform only where no group has several pieces: a merged interval's max/min
  // makes kinks, on which tent-transformed lattices gave genz rare large errors (genz.cpp).
  bool tent = true;
  for (int k = 0; k < s.pivots; ++k) tent = tent && s.group_begin[k + 1] - s.group_begin[k] == 1;
  MassEstimate e;
  e.error_kind = ErrorKind::kStandardError;
  e.iterations = s.newton_iterations + s.fallback_iterations;
  e.log_upper_bound = s.psi_star;
  std::vector<double> y(s.pivots), u(dims), lw(static_cast<std::size_t>(rule.points)),
      log_means(static_cast<std::size_t>(shifts));
  double max_lw = -kInf;
  for (int j = 0; j < shifts; ++j) {
    std::vector<double> shift(dims);
    for (double& v : shift) v = rng.uniform();
    LatticePoints points(rule, std::move(shift));
    double shift_max = -kInf;
    for (std::int64_t i = 0; i < rule.points; ++i) {
      const std::vector<double>& x = points.next();
      for (int k = 0; k < dims; ++k) {
        // A point on the cube's boundary (u = 0 or 1, probability 0 under the shift) is moved
        // inside by half an ulp so that the quantile stays finite.
        const double t = tent ? 1.0 - std::abs(2.0 * x[k] - 1.0) : x[k];
        u[k] = std::clamp(t, 0x1p-54, 1.0 - 0x1p-54);
      }
      const double w = tilting_proposal_at(s, u.data(), rng, y.data());
      lw[static_cast<std::size_t>(i)] = w;
      shift_max = std::max(shift_max, w);
    }
    double sum = 0.0;
    if (std::isfinite(shift_max))
      for (double w : lw) sum += std::exp(w - shift_max);
    log_means[static_cast<std::size_t>(j)] =
        sum > 0.0 ? shift_max + std::log(sum / static_cast<double>(rule.points)) : -kInf;
    max_lw = std::max(max_lw, shift_max);
  }
  e.samples = static_cast<std::int64_t>(shifts) * rule.points;
  // Mean and spread of the shift means, relative to the largest.
  const double top = *std::max_element(log_means.begin(), log_means.end());
  if (!std::isfinite(top)) {
    e.probability = 0.0;
    e.log_probability = -kInf;
    e.error = 0.0;
    e.relative_error = kInf;
    e.mark_unreliable("every proposal died: a zero estimate whose error is unknown");
    return e;
  }
  double mean = 0.0;
  for (double l : log_means) mean += std::exp(l - top);
  mean /= shifts;
  double m2 = 0.0;
  for (double l : log_means) m2 += (std::exp(l - top) - mean) * (std::exp(l - top) - mean);
  const double variance = m2 / (shifts - 1);
  e.log_probability = top + std::log(mean);
  e.probability = std::exp(e.log_probability);
  e.relative_error = std::sqrt(variance / shifts) / mean;
  e.error = e.relative_error * e.probability;
  apply_tilting_reliability_rule(s.psi_star, max_lw, shifts, e);
  return e;
}

// ── Estimator and sampler ──────────────────────────────────────────────────────────────────

TiltingEstimator::TiltingEstimator(EstimatorOptions options, TiltingOptions tilting)
    : MassEstimator(std::move(options)), tilting_(tilting) {
  if (const std::string why = tilting_.validate(); !why.empty())
    throw InvalidInput("tilting options: " + why);
  if (this->options().samples < 2)
    throw InvalidInput(
        fmt::format("tilting: samples must be >= 2 (got {})", this->options().samples));
  if (tilting_.qmc && this->options().randomizations < 2)
    throw InvalidInput(fmt::format("tilting qmc: randomizations must be >= 2 (got {})",
                                   this->options().randomizations));
}

MassEstimate TiltingEstimator::estimate_impl(const Gaussian& g, const LinearConstraints& region,
                                             RandomStream& rng, const WarmStart* warm,
                                             std::shared_ptr<const WarmStart>* setup) const {
  std::shared_ptr<const TiltingSetup> own;
  const auto* s = dynamic_cast<const TiltingSetup*>(warm);
  if (!(s && s->matches(g, region))) {
    own = prepare_tilting(g, region, tilting_, warm);
    s = own.get();
  }
  MassEstimate e = tilting_.qmc
                       ? tilting_estimate_qmc(*s, options().samples, options().randomizations, rng)
                       : tilting_estimate(*s, options().samples, rng);
  if (s->emptiness_undecided && e.reliable())
    e.mark_unreliable(
        "an LP of the set-up failed and no point of the region was found: untilted proposals, "
        "emptiness undecided");
  if (setup)
    *setup = own ? std::shared_ptr<const WarmStart>(own) : std::make_shared<const TiltingSetup>(*s);
  return e;
}

std::unique_ptr<MassEstimator> make_tilting_estimator(const EstimatorOptions& options) {
  return std::make_unique<TiltingEstimator>(options);
}

MassEstimate TiltingBoundEstimator::estimate_impl(const Gaussian& g,
                                                  const LinearConstraints& region,
                                                  RandomStream& /*rng*/, const WarmStart* warm,
                                                  std::shared_ptr<const WarmStart>* setup) const {
  std::shared_ptr<const TiltingSetup> own;
  const auto* s = dynamic_cast<const TiltingSetup*>(warm);
  if (!(s && s->matches(g, region))) {
    own = prepare_tilting(g, region, tilting_options(), warm);
    s = own.get();
  }
  MassEstimate e;
  e.iterations = s->newton_iterations + s->fallback_iterations;
  if (s->is_empty()) {
    e.status = MassStatus::kEmpty;
  } else {
    e.log_upper_bound = s->psi_star;
    e.log_probability = std::min(0.0, s->psi_star);
    e.probability = std::exp(e.log_probability);
    if (s->pivots <= 1) {
      e.error_kind = ErrorKind::kRounding;  // one group: the exact interval mass
    } else {
      e.error_kind = ErrorKind::kUpperBound;
      e.error = e.probability;
      e.relative_error = 1.0;
    }
  }
  if (setup)
    *setup = own ? std::shared_ptr<const WarmStart>(own) : std::make_shared<const TiltingSetup>(*s);
  return e;
}

std::unique_ptr<MassEstimator> make_tilting_bound_estimator(const EstimatorOptions& options) {
  // No LPs in the set-up: facet detection and projection tightening only raise the acceptance
  // of the tilted proposal, and at d = 12 their ~50 LPs per node cost 10× the rest of the node
  // (measured: 8.3 ms vs 0.8 ms per node on 72→64→64→1) while the trials still accept.
  TiltingOptions t;
  t.prefer_facets = false;
  t.tighten_projection = false;
  return std::make_unique<TiltingBoundEstimator>(options, t);
}

TiltingSampler::TiltingSampler(SamplerOptions options, TiltingOptions tilting)
    : TruncatedSampler(options), tilting_(tilting) {
  if (const std::string why = tilting_.validate(); !why.empty())
    throw InvalidInput("tilting options: " + why);
}

TruncatedDraws TiltingSampler::sample_impl(const Gaussian& g, const LinearConstraints& region,
                                           int n, RandomStream& rng, const WarmStart* warm,
                                           std::int64_t deadline_us) const {
  const auto* s = dynamic_cast<const TiltingSetup*>(warm);
  std::shared_ptr<const TiltingSetup> own;
  if (!(s && s->matches(g, region))) {
    own = prepare_tilting(g, region, tilting_, warm);
    s = own.get();
  }
  return sample_with(*s, g, n, rng, deadline_us);
}

TruncatedDraws TiltingSampler::sample_with(const TiltingSetup& s, const Gaussian& g, int n,
                                           RandomStream& rng, std::int64_t deadline_us) const {
  TruncatedDraws out;
  const int d = g.dim();
  if (s.is_empty()) {
    out.status = SampleStatus::kEmpty;
    out.draws.resize(d, 0);
    return out;
  }
  assert(s.white_dim == g.rank());
  const int r = s.pivots, nw = s.white_dim;
  out.draws.resize(d, n);
  std::vector<double> y(std::max(r, 1));
  Eigen::VectorXd z(nw), xi(nw);
  const double slack = kViolationSlack * std::max(1.0, std::abs(s.psi_star));
  while (out.accepted < n) {
    if (out.proposals >= options().max_proposals) {
      out.status = SampleStatus::kBudgetExhausted;
      break;
    }
    if (stop_for_deadline(out.proposals, deadline_us)) {
      out.status = SampleStatus::kTimeLimit;
      break;
    }
    ++out.proposals;
    if (r >= 2) {
      const double lw = tilting_proposal(s, rng, y.data(), false);
      if (!std::isfinite(lw)) continue;
      if (lw > s.psi_star + slack) ++out.bound_violations;
      // Accept with probability exp(ψ(Y) − ψ*) (paper Algorithm 2).
      if (std::log(rng.uniform()) > lw - s.psi_star) continue;
    }
    if (r >= 1) {
      double a, b;
      s.interval(r - 1, y.data(), &a, &b);
      y[r - 1] = sample_truncated_standard_normal(a, b, rng);
      z = s.rotation.transpose() * Eigen::Map<const Eigen::VectorXd>(y.data(), r);
    } else {
      z.setZero();
    }
    if (r < nw) {
      // Free directions: the component of an independent N(0, I) orthogonal to the pivots.
      for (int j = 0; j < nw; ++j) xi[j] = rng.normal();
      if (r > 0) xi -= s.rotation.transpose() * (s.rotation * xi);
      z += xi;
    }
    out.draws.col(out.accepted++) = s.mean + s.cholesky * z;
  }
  out.draws.conservativeResize(d, out.accepted);
  return out;
}

}  // namespace constellation
