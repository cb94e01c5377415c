// Linear oracles over polytopes: GLPK's simplex (any d) and the exact polygon (d = 2).
#include "constellation/lp.hpp"

#include <fmt/format.h>
#include <glpk.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <mutex>
#include <optional>

#include "constellation/error.hpp"
#include "constellation/polygon.hpp"

namespace constellation {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// ---------------------------------------------------------------------------------------------
// GLPK environment and thread safety.
//
// GLPK 5.0 keeps its environment (memory pools, terminal hook) in a thread-local variable when
// configured with TLS, which Debian's libglpk40 is (glp_config("TLS") == "_Thread_local"). Then
// one problem object per call per thread needs no lock. Each thread silences the terminal once
// and frees its environment at thread exit (GLPK would leak it otherwise). Without TLS the
// environment is process-wide: every GLPK call then holds one mutex and the environment is
// never freed mid-run.

bool glpk_has_tls() {
  static const bool tls = glp_config("TLS") != nullptr;
  return tls;
}

std::mutex& glpk_global_mutex() {
  static std::mutex m;
  return m;
}

struct GlpkThreadEnvironment {
  GlpkThreadEnvironment() { glp_term_out(GLP_OFF); }
  ~GlpkThreadEnvironment() { glp_free_env(); }
};

class GlpkSession {
 public:
  GlpkSession() {
    if (glpk_has_tls()) {
      thread_local GlpkThreadEnvironment environment;
      (void)environment;
    } else {
      lock_ = std::unique_lock<std::mutex>(glpk_global_mutex());
      static const int silenced = glp_term_out(GLP_OFF);
      (void)silenced;
    }
  }

 private:
  std::unique_lock<std::mutex> lock_;
};

class GlpkProblem {
 public:
  GlpkProblem() : lp_(glp_create_prob()) {}
  ~GlpkProblem() { glp_delete_prob(lp_); }
  GlpkProblem(const GlpkProblem&) = delete;
  GlpkProblem& operator=(const GlpkProblem&) = delete;
  glp_prob* get() const { return lp_; }

 private:
  glp_prob* lp_;
};

// Triplet storage for glp_load_matrix (1-based; entry 0 unused), reused per thread.
struct Triplets {
  std::vector<int> ia{0}, ja{0};
  std::vector<double> ar{0.0};
  void clear() {
    ia.resize(1);
    ja.resize(1);
    ar.resize(1);
  }
  void add(int i, int j, double v) {
    ia.push_back(i);
    ja.push_back(j);
    ar.push_back(v);
  }
  int size() const { return static_cast<int>(ia.size()) - 1; }
};

Triplets& thread_triplets() {
  thread_local Triplets t;
  t.clear();
  return t;
}

// True when a zero row 0·x ≤ b_i is violated beyond the feasibility tolerance: P is empty.
bool zero_row_violated(double b, const Tolerances& tol) {
  return b < -tol.feasibility * std::max(1.0, std::abs(b));
}

// Rows that matter to GLPK: non-zero and cutting the box. A row whose maximum over the box is
// ≤ b_i holds on the whole box and is left out (stars deep in a constellation carry many rows
// that only the box made redundant). Returns false if a zero row makes P empty.
bool select_rows(const Polytope& P, std::vector<int>& keep) {
  const Eigen::MatrixXd& A = P.A();
  const Eigen::VectorXd& b = P.b();
  const Box& box = P.box();
  const Tolerances tol;
  keep.clear();
  for (Eigen::Index i = 0; i < A.rows(); ++i) {
    double box_max = 0.0;
    bool zero = true;
    for (Eigen::Index j = 0; j < A.cols(); ++j) {
      const double a = A(i, j);
      zero = zero && a == 0.0;
      box_max += a > 0.0 ? a * box.upper[j] : a * box.lower[j];
    }
    if (zero) {
      if (zero_row_violated(b[i], tol)) return false;
      continue;
    }
    if (box_max > b[i]) keep.push_back(static_cast<int>(i));
  }
  return true;
}

// Loads the selected rows of P, each normalised to unit Euclidean norm, as GLPK rows
// a·x (+ r) ≤ b. Returns false if a zero row makes P empty. `radius_col` > 0 adds the
// Chebyshev column with coefficient 1 in every row, and the box as rows x_j ± r.
bool load_rows(glp_prob* lp, const Polytope& P, int radius_col, Triplets& t) {
  thread_local std::vector<int> keep;
  if (!select_rows(P, keep)) return false;
  const Eigen::MatrixXd& A = P.A();
  const Eigen::VectorXd& b = P.b();
  const int d = P.dim();
  const int box_rows = radius_col > 0 ? 2 * d : 0;
  const int total = box_rows + static_cast<int>(keep.size());
  if (total == 0) return true;
  int row = glp_add_rows(lp, total);
  if (radius_col > 0) {
    // Box rows of the Chebyshev LP: x_j + r ≤ upper_j and −x_j + r ≤ −lower_j.
    for (int j = 0; j < d; ++j) {
      glp_set_row_bnds(lp, row, GLP_UP, 0.0, P.box().upper[j]);
      t.add(row, j + 1, 1.0);
      t.add(row, radius_col, 1.0);
      ++row;
      glp_set_row_bnds(lp, row, GLP_UP, 0.0, -P.box().lower[j]);
      t.add(row, j + 1, -1.0);
      t.add(row, radius_col, 1.0);
      ++row;
    }
  }
  for (int i : keep) {
    const double inv = 1.0 / A.row(i).norm();  // unit rows: GLPK's tolerances become distances
    glp_set_row_bnds(lp, row, GLP_UP, 0.0, b[i] * inv);
    for (int j = 0; j < d; ++j) {
      if (A(i, j) != 0.0) t.add(row, j + 1, A(i, j) * inv);
    }
    if (radius_col > 0) t.add(row, radius_col, 1.0);
    ++row;
  }
  if (t.size() > 0) glp_load_matrix(lp, t.size(), t.ia.data(), t.ja.data(), t.ar.data());
  return true;
}

// One attempt's outcome under glpk_solve's rule (lp.hpp).
LpStatus classify(glp_prob* lp, int rc, bool boxed) {
  if (rc == GLP_ENOPFS) return LpStatus::kInfeasible;  // presolver proof (presolve is off)
  if (rc != 0) return LpStatus::kError;                // EBADB, ESING, ECOND, EFAIL, limits…
  switch (glp_get_status(lp)) {
    case GLP_OPT:
      return LpStatus::kOptimal;
    case GLP_NOFEAS:
      return LpStatus::kInfeasible;
    case GLP_UNBND:
      return boxed ? LpStatus::kError : LpStatus::kUnbounded;  // impossible when boxed
    default:  // GLP_FEAS, GLP_INFEAS, GLP_UNDEF: not final
      return LpStatus::kError;
  }
}

// Solves a boxed problem (every column bounded) from its current basis with `meth`.
LpStatus solve(glp_prob* lp, int meth = GLP_PRIMAL) {
  return glpk_solve(lp, meth == GLP_DUALP, true);
}

Eigen::VectorXd primal(glp_prob* lp, const Box& box) {
  const int d = box.dim();
  Eigen::VectorXd x(d);
  for (int j = 0; j < d; ++j) {
    // Basic columns may sit outside their bounds by GLPK's tolerance: clamp to the box.
    x[j] = std::clamp(glp_get_col_prim(lp, j + 1), box.lower[j], box.upper[j]);
  }
  return x;
}

// min c·x and (optionally) max c·x over P with one GLPK problem. The minimum runs GLPK's dual
// simplex from the initial basis (rows basic, every column non-basic at a bound): with all
// columns boxed that basis is dual feasible, so there is no phase I, and the pivots are about
// the rows active at the optimum (measured ~2.5× fewer than the primal simplex, whose phase I
// starts from a box corner violating many rows; bench_geometry BM_LpMin). The maximum restarts
// the primal simplex from the minimum's optimal basis, which is primal feasible.
void glpk_min_max(const Polytope& P, const Eigen::Ref<const Eigen::VectorXd>& c, LpResult& lo,
                  LpResult* hi) {
  const int d = P.dim();
  if (c.size() != d) {
    throw InvalidInput(
        fmt::format("linear oracle: objective has {} entries, polytope has "
                    "dimension {}",
                    c.size(), d));
  }
  if (!c.allFinite()) throw InvalidInput("linear oracle: objective is not finite");
  GlpkSession session;
  GlpkProblem problem;
  glp_prob* lp = problem.get();
  glp_set_obj_dir(lp, GLP_MIN);
  glp_add_cols(lp, d);
  const double scale = c.lpNorm<Eigen::Infinity>();
  for (int j = 0; j < d; ++j) {
    glp_set_col_bnds(lp, j + 1, GLP_DB, P.box().lower[j], P.box().upper[j]);
    glp_set_obj_coef(lp, j + 1, scale > 0.0 ? c[j] / scale : 0.0);
  }
  if (!load_rows(lp, P, 0, thread_triplets())) {
    lo = LpResult{LpStatus::kInfeasible, 0.0, {}, 0};
    if (hi) *hi = lo;
    return;
  }
  lo = LpResult{};
  lo.status = solve(lp, GLP_DUALP);
  lo.iterations = glp_get_it_cnt(lp);
  if (lo.status == LpStatus::kOptimal) {
    lo.argmin = primal(lp, P.box());
    lo.value = c.dot(lo.argmin);
  }
  if (!hi) return;
  *hi = LpResult{};
  if (lo.status == LpStatus::kInfeasible) {
    hi->status = LpStatus::kInfeasible;
    return;
  }
  if (lo.status == LpStatus::kError) glp_std_basis(lp);
  glp_set_obj_dir(lp, GLP_MAX);
  const int before = glp_get_it_cnt(lp);
  hi->status = solve(lp);
  hi->iterations = glp_get_it_cnt(lp) - before;
  if (hi->status == LpStatus::kOptimal) {
    hi->argmin = primal(lp, P.box());
    hi->value = c.dot(hi->argmin);
  }
}

class GlpkOracle final : public LinearOracle {
 public:
  std::string_view name() const override { return "glpk"; }
  LpResult minimize(const Polytope& P, const Eigen::Ref<const Eigen::VectorXd>& c) const override {
    count();
    LpResult r;
    glpk_min_max(P, c, r, nullptr);
    return r;
  }
  std::pair<LpResult, LpResult> minimize_maximize(
      const Polytope& P, const Eigen::Ref<const Eigen::VectorXd>& c) const override {
    count(2);
    std::pair<LpResult, LpResult> r;
    glpk_min_max(P, c, r.first, &r.second);
    return r;
  }
};

void require_2d(const Polytope& P) {
  if (P.dim() != 2) {
    throw InvalidInput(
        fmt::format("linear oracle 'polygon': polytope has dimension {}, needs 2", P.dim()));
  }
}

void require_objective(const Polytope& P, const Eigen::Ref<const Eigen::VectorXd>& c) {
  if (c.size() != P.dim()) {
    throw InvalidInput(
        fmt::format("linear oracle: objective has {} entries, polytope has "
                    "dimension {}",
                    c.size(), P.dim()));
  }
}

// Exact in d = 2: the minimum of a linear function over a polygon is attained at a vertex.
class PolygonOracle final : public LinearOracle {
 public:
  std::string_view name() const override { return "polygon"; }
  LpResult minimize(const Polytope& P, const Eigen::Ref<const Eigen::VectorXd>& c) const override {
    count();
    require_2d(P);
    require_objective(P, c);
    PolygonExtremes e;
    LpResult r;
    if (!polygon_extremes(P, Eigen::Vector2d(c[0], c[1]), e)) {
      r.status = LpStatus::kInfeasible;
      return r;
    }
    r.status = LpStatus::kOptimal;
    r.value = e.min;
    r.argmin = e.argmin;
    return r;
  }
  std::pair<LpResult, LpResult> minimize_maximize(
      const Polytope& P, const Eigen::Ref<const Eigen::VectorXd>& c) const override {
    count(2);
    require_2d(P);
    require_objective(P, c);
    PolygonExtremes e;
    std::pair<LpResult, LpResult> r;
    if (!polygon_extremes(P, Eigen::Vector2d(c[0], c[1]), e)) {
      r.first.status = r.second.status = LpStatus::kInfeasible;
      return r;
    }
    r.first = LpResult{LpStatus::kOptimal, e.min, e.argmin, 0};
    r.second = LpResult{LpStatus::kOptimal, e.max, e.argmax, 0};
    return r;
  }
  bool empty(const Polytope& P, const Tolerances& tol) const override {
    count();
    require_2d(P);
    const PolygonShape shape = polygon_shape(P, tol);
    if (shape.empty) return true;  // area ≤ r², so the inradius is ≤ r/√π
    // Convex planar sets: area/perimeter ≤ inradius ≤ 2·area/perimeter (the lower bound
    // integrates the perimeters of the inner parallel bodies, the upper bound sums the
    // triangles from the incentre to each edge).
    const double ratio = shape.area / shape.perimeter;
    if (ratio > tol.empty_radius) return false;
    if (2.0 * ratio <= tol.empty_radius) return true;
    const ChebyshevBall ball = chebyshev_center(P);
    if (ball.status == LpStatus::kInfeasible) return true;
    if (ball.status == LpStatus::kError) return false;
    return ball.radius <= tol.empty_radius;
  }
};

// "auto": the polygon for d = 2 (exact and ~10× faster), GLPK otherwise.
class AutoOracle final : public LinearOracle {
 public:
  std::string_view name() const override { return "auto"; }
  LpResult minimize(const Polytope& P, const Eigen::Ref<const Eigen::VectorXd>& c) const override {
    count();
    return pick(P).minimize(P, c);
  }
  std::pair<LpResult, LpResult> minimize_maximize(
      const Polytope& P, const Eigen::Ref<const Eigen::VectorXd>& c) const override {
    count(2);
    return pick(P).minimize_maximize(P, c);
  }
  bool empty(const Polytope& P, const Tolerances& tol) const override {
    count();
    return pick(P).empty(P, tol);
  }

 private:
  const LinearOracle& pick(const Polytope& P) const {
    if (P.dim() == 2) return polygon_;
    return glpk_;
  }
  PolygonOracle polygon_;
  GlpkOracle glpk_;
};

Interval box_interval(const Box& box, const Eigen::Ref<const Eigen::VectorXd>& c) {
  const Eigen::VectorXd mid = box.center();
  const Eigen::VectorXd half = 0.5 * (box.upper - box.lower);
  const double centre = c.dot(mid);
  const double spread = c.cwiseAbs().dot(half);
  return {centre - spread, centre + spread};
}

}  // namespace

std::string_view to_string(LpStatus s) {
  switch (s) {
    case LpStatus::kOptimal:
      return "optimal";
    case LpStatus::kInfeasible:
      return "infeasible";
    case LpStatus::kError:
      return "error";
    case LpStatus::kUnbounded:
      return "unbounded";
  }
  return "unknown";
}

int glpk_iteration_limit(int rows, int columns) { return std::max(10000, 50 * (rows + columns)); }

LpStatus glpk_solve(glp_prob* lp, bool dual, bool boxed, int iteration_limit) {
  // glp_scale_prob and glp_adv_basis print regardless of msg_lev: silence the terminal here too
  // (callers outside a GlpkSession, the tilting set-up's LPs, have it on).
  struct TermOff {
    int previous = glp_term_out(GLP_OFF);
    ~TermOff() { glp_term_out(previous); }
  } term_off;
  glp_smcp parm;
  glp_init_smcp(&parm);
  parm.msg_lev = GLP_MSG_OFF;
  parm.presolve = GLP_OFF;
  parm.meth = dual ? GLP_DUALP : GLP_PRIMAL;
  parm.it_lim = iteration_limit > 0
                    ? iteration_limit
                    : glpk_iteration_limit(glp_get_num_rows(lp), glp_get_num_cols(lp));
  // it_lim bounds the pivots of each call (GLPK counts from the call's start).
  LpStatus status = classify(lp, glp_simplex(lp, &parm), boxed);
  if (status != LpStatus::kError) return status;
  glp_scale_prob(lp, GLP_SF_AUTO);
  glp_adv_basis(lp, 0);
  parm.meth = boxed ? GLP_DUALP : GLP_PRIMAL;
  status = classify(lp, glp_simplex(lp, &parm), boxed);
  if (status != LpStatus::kError) return status;
  glp_std_basis(lp);
  return classify(lp, glp_exact(lp, &parm), boxed);
}

bool glpk_thread_local_environment() { return glpk_has_tls(); }

std::pair<LpResult, LpResult> LinearOracle::minimize_maximize(
    const Polytope& P, const Eigen::Ref<const Eigen::VectorXd>& c) const {
  std::pair<LpResult, LpResult> r;
  r.first = minimize(P, c);
  if (r.first.status == LpStatus::kInfeasible) {
    r.second.status = LpStatus::kInfeasible;
    count();
    return r;
  }
  const Eigen::VectorXd neg = -c;
  r.second = minimize(P, neg);
  r.second.value = -r.second.value;
  return r;
}

bool LinearOracle::empty(const Polytope& P, const Tolerances& tol) const {
  count();
  const ChebyshevBall ball = chebyshev_center(P);
  if (ball.status == LpStatus::kInfeasible) return true;
  if (ball.status == LpStatus::kError) return false;  // never empty on a solver failure
  return ball.radius <= tol.empty_radius;
}

std::unique_ptr<LinearOracle> make_linear_oracle(std::string_view name) {
  if (name == "glpk") return std::make_unique<GlpkOracle>();
  if (name == "polygon") return std::make_unique<PolygonOracle>();
  if (name == "auto") return std::make_unique<AutoOracle>();
  throw InvalidInput(fmt::format("unknown linear oracle '{}' (known: auto, glpk, polygon)", name));
}

std::vector<std::string> linear_oracle_names() { return {"auto", "glpk", "polygon"}; }

bool is_empty(const LinearOracle& oracle, const Polytope& P, const Tolerances& tol) {
  return oracle.empty(P, tol);
}

Interval affine_range(const LinearOracle& oracle, const Polytope& P,
                      const Eigen::Ref<const Eigen::VectorXd>& c, double c0) {
  const auto [lo, hi] = oracle.minimize_maximize(P, c);
  if (lo.status == LpStatus::kInfeasible || hi.status == LpStatus::kInfeasible) {
    return {kInf, -kInf};
  }
  const Interval box = box_interval(P.box(), c);
  const double lower = lo.status == LpStatus::kOptimal ? lo.value : box.lower;
  const double upper = hi.status == LpStatus::kOptimal ? hi.value : box.upper;
  return {lower + c0, upper + c0};
}

Box bounding_box(const LinearOracle& oracle, const Polytope& P) {
  Box out = P.box();
  Eigen::VectorXd e = Eigen::VectorXd::Zero(P.dim());
  for (int i = 0; i < P.dim(); ++i) {
    e.setZero();
    e[i] = 1.0;
    const auto [lo, hi] = oracle.minimize_maximize(P, e);
    if (lo.status == LpStatus::kInfeasible || hi.status == LpStatus::kInfeasible) return P.box();
    if (lo.status == LpStatus::kOptimal) out.lower[i] = std::max(out.lower[i], lo.value);
    if (hi.status == LpStatus::kOptimal) out.upper[i] = std::min(out.upper[i], hi.value);
    if (out.lower[i] > out.upper[i]) out.lower[i] = out.upper[i] = 0.5 * (lo.value + hi.value);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// LpStack: one persistent GLPK problem, rows as a stack.

struct LpStack::Impl {
  glp_prob* lp = nullptr;
};

LpStack::LpStack(const Box& box) : impl_(new Impl), box_(box), d_(box.dim()) {
  GlpkSession session;
  impl_->lp = glp_create_prob();
  glp_set_obj_dir(impl_->lp, GLP_MIN);
  glp_add_cols(impl_->lp, d_);
  set_box(box);
}

LpStack::~LpStack() {
  GlpkSession session;
  glp_delete_prob(impl_->lp);
  delete impl_;
}

void LpStack::push_row(const Eigen::Ref<const Eigen::VectorXd>& a, double beta) {
  if (a.size() != d_) {
    throw InvalidInput(fmt::format("LpStack: row has {} entries, the problem {}", a.size(), d_));
  }
  if (!a.allFinite() || !std::isfinite(beta)) throw InvalidInput("LpStack: row is not finite");
  const double norm = a.norm();
  const double inv = norm > 0.0 ? 1.0 / norm : 1.0;  // unit rows: tolerances become distances
  GlpkSession session;
  glp_prob* lp = impl_->lp;
  const int row = glp_add_rows(lp, 1);
  thread_local std::vector<int> index;
  thread_local std::vector<double> value;
  index.assign(1, 0);
  value.assign(1, 0.0);
  for (int j = 0; j < d_; ++j) {
    if (a[j] != 0.0) {
      index.push_back(j + 1);
      value.push_back(a[j] * inv);
    }
  }
  glp_set_mat_row(lp, row, static_cast<int>(index.size()) - 1, index.data(), value.data());
  glp_set_row_bnds(lp, row, GLP_UP, 0.0, beta * inv);
  row_data_.insert(row_data_.end(), a.data(), a.data() + d_);
  row_bound_.push_back(beta);
  ++rows_;
  rows_changed_ = true;
}

void LpStack::pop_to(int n) {
  assert(n >= 0 && n <= rows_);
  if (n == rows_) return;
  GlpkSession session;
  glp_prob* lp = impl_->lp;
  thread_local std::vector<int> list;
  list.assign(1, 0);
  for (int i = n + 1; i <= rows_; ++i) list.push_back(i);
  glp_del_rows(lp, rows_ - n, list.data());
  rows_ = n;
  row_data_.resize(static_cast<std::size_t>(n) * static_cast<std::size_t>(d_));
  row_bound_.resize(static_cast<std::size_t>(n));
  rows_changed_ = true;
  // Deleting a non-basic row leaves one basic variable too many: restart from the slack basis
  // (dual feasible, every column boxed).
  int basic = 0;
  for (int i = 1; i <= rows_; ++i) basic += glp_get_row_stat(lp, i) == GLP_BS;
  for (int j = 1; j <= d_; ++j) basic += glp_get_col_stat(lp, j) == GLP_BS;
  if (basic != rows_) glp_std_basis(lp);
}

void LpStack::set_box(const Box& box) {
  if (box.dim() != d_) {
    throw InvalidInput(fmt::format("LpStack: box has dimension {}, the problem {}", box.dim(), d_));
  }
  box_ = box;
  GlpkSession session;
  for (int j = 0; j < d_; ++j) {
    const double lo = box.lower[j], hi = box.upper[j];
    glp_set_col_bnds(impl_->lp, j + 1, lo < hi ? GLP_DB : GLP_FX, lo, lo < hi ? hi : lo);
  }
  rows_changed_ = true;
}

void LpStack::sync(const Polytope& P) {
  if (P.dim() != d_) {
    throw InvalidInput(
        fmt::format("LpStack: polytope has dimension {}, the problem {}", P.dim(), d_));
  }
  const Eigen::MatrixXd& A = P.A();
  const Eigen::VectorXd& b = P.b();
  int common = 0;
  while (common < rows_ && common < P.num_rows()) {
    const double* mine = row_data_.data() + static_cast<std::size_t>(common) * d_;
    bool same = row_bound_[static_cast<std::size_t>(common)] == b[common];
    for (int j = 0; j < d_ && same; ++j) same = mine[j] == A(common, j);
    if (!same) break;
    ++common;
  }
  pop_to(common);
  for (int r = common; r < P.num_rows(); ++r) push_row(A.row(r).transpose(), b[r]);
  if (box_.lower != P.box().lower || box_.upper != P.box().upper) set_box(P.box());
}

LpResult LpStack::minimize(const Eigen::Ref<const Eigen::VectorXd>& c) {
  if (c.size() != d_) {
    throw InvalidInput(
        fmt::format("LpStack: objective has {} entries, the problem {}", c.size(), d_));
  }
  if (!c.allFinite()) throw InvalidInput("LpStack: objective is not finite");
  GlpkSession session;
  glp_prob* lp = impl_->lp;
  const double scale = c.lpNorm<Eigen::Infinity>();
  for (int j = 0; j < d_; ++j) glp_set_obj_coef(lp, j + 1, scale > 0.0 ? c[j] / scale : 0.0);
  const int before = glp_get_it_cnt(lp);
  LpResult r;
  r.status = solve(lp, rows_changed_ ? GLP_DUALP : GLP_PRIMAL);
  r.iterations = glp_get_it_cnt(lp) - before;
  ++solves_;
  rows_changed_ = r.status != LpStatus::kOptimal;  // a failed solve leaves no usable basis
  if (r.status == LpStatus::kOptimal) {
    r.argmin.resize(d_);
    for (int j = 0; j < d_; ++j) {
      const double lo = glp_get_col_lb(lp, j + 1), hi = glp_get_col_ub(lp, j + 1);
      r.argmin[j] = std::clamp(glp_get_col_prim(lp, j + 1), lo, hi);
    }
    r.value = c.dot(r.argmin);
  } else if (r.status == LpStatus::kError) {
    glp_std_basis(lp);
  }
  return r;
}

ChebyshevBall chebyshev_center(const Polytope& P) {
  const int d = P.dim();
  ChebyshevBall ball;
  GlpkSession session;
  GlpkProblem problem;
  glp_prob* lp = problem.get();
  glp_set_obj_dir(lp, GLP_MAX);
  glp_add_cols(lp, d + 1);
  double half_width = kInf;
  for (int j = 0; j < d; ++j) {
    glp_set_col_bnds(lp, j + 1, GLP_DB, P.box().lower[j], P.box().upper[j]);
    half_width = std::min(half_width, 0.5 * (P.box().upper[j] - P.box().lower[j]));
  }
  const int radius_col = d + 1;
  glp_set_col_bnds(lp, radius_col, GLP_UP, 0.0, half_width);  // r free below: r < 0 ⇒ empty
  glp_set_obj_coef(lp, radius_col, 1.0);
  if (!load_rows(lp, P, radius_col, thread_triplets())) {
    ball.status = LpStatus::kInfeasible;
    return ball;
  }
  // The initial basis (r at its upper bound, rows basic) is dual feasible: dual simplex.
  ball.status = solve(lp, GLP_DUALP);
  if (ball.status == LpStatus::kOptimal) {
    ball.center = primal(lp, P.box());
    ball.radius = glp_get_col_prim(lp, radius_col);
  }
  return ball;
}

}  // namespace constellation
