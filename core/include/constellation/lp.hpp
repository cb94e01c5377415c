// Linear programming over polytopes, behind one interface (docs/design.md §5, "how to decide
// emptiness"): GLPK's simplex for any d, exact polygon clipping for d = 2.
//
// "glpk": the box as column bounds, every row that cuts the box normalised to unit norm,
// presolve off, terminal output off. A minimum runs the dual simplex from the slack basis
// (dual feasible because every column is boxed: no phase I, ~2.5× fewer pivots than the primal
// simplex measured by bench_geometry); the matching maximum re-runs the primal simplex from
// the minimum's optimal basis. Every GLPK solve of the library (these oracles, LpStack and the
// minimax-tilting set-up's LPs) goes through glpk_solve below: a pivot limit, retries (GLPK
// scaling, advanced basis; then exact rational glp_exact), and kError when nothing worked.
//
// Example:
//   auto oracle = make_linear_oracle("auto");          // polygon for d = 2, GLPK otherwise
//   LpResult r = oracle->minimize(P, c);               // min c·x over P
//   if (r.status == LpStatus::kInfeasible) ...          // P is empty
//   Interval range = affine_range(*oracle, P, c, c0);  // [min, max] of c·x + c0 over P
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "constellation/polytope.hpp"

struct glp_prob;  // GLPK's problem object (glpk.h)

namespace constellation {

enum class LpStatus {
  kOptimal,     // argmin and value valid
  kInfeasible,  // the polytope is empty
  kError,       // the solver failed (numerical trouble); callers must not treat as empty
  kUnbounded,   // the objective is unbounded (only from glpk_solve on a problem not boxed)
};
std::string_view to_string(LpStatus s);

// The one rule for a GLPK simplex solve in this library. The loaded problem is solved from
// its current basis by the primal (`dual` false) or dual-primal simplex, presolve and terminal
// output off, with at most glpk_iteration_limit(rows, columns) pivots: GLPK's own default is
// unlimited, and a badly scaled problem can cycle there for ever (a fuzz finding: a white
// region whose columns range over 0.2 and 1e7, with a unit row of entries 1 and 2.5e-8, made
// the primal simplex restart its phase II after a "numerical instability" every 3 pivots; with
// GLPK's scaling all 14 LPs of that set-up solve). A failed attempt — an error code, the limit, or
// a status that is not final — is retried with GLPK's scaling (glp_scale_prob, GLP_SF_AUTO; the
// problem stays scaled for later solves) from an advanced basis, then in exact rational arithmetic
// (glp_exact) from the standard basis, each under the same limit. kInfeasible and kUnbounded
// come only from an attempt that ended normally with that status; otherwise kError, from which
// a caller may conclude nothing (not that a region is empty, nor that a bound holds).
// `boxed`: every column has finite bounds, so unboundedness is impossible (GLP_UNBND counts as
// a failure) and the first retry may use the dual-primal method (the slack basis is dual
// feasible); otherwise retries use the primal simplex. `iteration_limit` > 0 replaces the
// default limit (tests use it to force failures).
LpStatus glpk_solve(glp_prob* lp, bool dual, bool boxed, int iteration_limit = 0);
// max(10000, 50 (rows + columns)) pivots per attempt: far above what the library's LPs need
// (tens to a few hundred), and deterministic, unlike a time limit.
int glpk_iteration_limit(int rows, int columns);

struct LpResult {
  LpStatus status = LpStatus::kError;
  double value = 0.0;      // min c·x
  Eigen::VectorXd argmin;  // a minimiser
  int iterations = 0;      // simplex iterations (0 for the polygon path)
};

struct Interval {
  double lower;
  double upper;
};

// Largest ball {‖x − c‖ ≤ r} inside P (r < 0 or status kInfeasible when empty).
struct ChebyshevBall {
  LpStatus status = LpStatus::kError;
  Eigen::VectorXd center;
  double radius = -1.0;
};

// Thread safety: every method may be called concurrently (e.g. from OpenMP threads) on one
// oracle object. "glpk" builds one GLPK problem per call; GLPK 5.0 keeps its environment in
// thread-local storage when built with TLS (Debian's is: glp_config("TLS") == "_Thread_local"),
// so problems of different threads never share state. Without TLS every GLPK call is
// serialised by a process-wide mutex (glpk_thread_local_environment() tells which).
class LinearOracle {
 public:
  virtual ~LinearOracle() = default;
  virtual std::string_view name() const = 0;
  // min c·x over P. P is bounded (inside its box), so the LP is never unbounded.
  virtual LpResult minimize(const Polytope& P,
                            const Eigen::Ref<const Eigen::VectorXd>& c) const = 0;
  // {min c·x, max c·x} over P (the second result's value is the maximum, its argmin field the
  // maximiser). Counts two calls. The default solves two LPs; "glpk" re-solves the maximum
  // from the minimum's optimal basis, "polygon" clips the polygon once.
  virtual std::pair<LpResult, LpResult> minimize_maximize(
      const Polytope& P, const Eigen::Ref<const Eigen::VectorXd>& c) const;
  // The rule of is_empty() below; the default asks chebyshev_center() (one GLPK LP, counted as
  // one call); "polygon" decides from the exact polygon (see is_empty).
  virtual bool empty(const Polytope& P, const Tolerances& tol) const;
  // Counters for benchmarks and summaries: LP-style queries answered (minimize: 1,
  // minimize_maximize: 2, empty: 1), summed over all threads.
  long calls() const { return calls_.load(std::memory_order_relaxed); }

 protected:
  void count(long n = 1) const { calls_.fetch_add(n, std::memory_order_relaxed); }
  mutable std::atomic<long> calls_{0};
};

// A GLPK problem kept across solves for depth-first enumeration (enumerate.hpp): rows are
// pushed and popped like a stack (a child star is its parent plus one row), the box is the
// column bounds, and every solve warm-starts from the previous optimal basis. After a push
// the old basis stays dual feasible (the new row enters basic), so the next solve runs the
// dual simplex; after an objective change alone it stays primal feasible (primal simplex).
// A pop that leaves the basis invalid falls back to the slack basis. Rows are normalised to
// unit Euclidean norm as in the "glpk" oracle. A failed warm solve is retried like the
// oracle's (scaling, advanced basis, then exact arithmetic).
//
// Not thread-safe: one object per thread, created and destroyed on that thread (GLPK's
// environment is thread-local).
class LpStack {
 public:
  explicit LpStack(const Box& box);
  ~LpStack();
  LpStack(const LpStack&) = delete;
  LpStack& operator=(const LpStack&) = delete;

  int num_rows() const { return rows_; }
  // Appends the row a·x ≤ beta. Throws InvalidInput on a size mismatch or a non-finite entry.
  void push_row(const Eigen::Ref<const Eigen::VectorXd>& a, double beta);
  // Removes the rows after the first n (n ≤ num_rows()).
  void pop_to(int n);
  // Replaces the column bounds (e.g. by a tightened box of the same dimension).
  void set_box(const Box& box);
  // Makes the problem P: keeps the longest prefix of rows equal (bit for bit) to P's first
  // rows, pops the others, pushes P's remaining rows, and sets P's box if it differs. A
  // depth-first walk over stars (each a copy of its parent plus rows) pushes one row per step.
  void sync(const Polytope& P);
  // min c·x over {x ∈ box : rows}. The argmin is clamped to the box.
  LpResult minimize(const Eigen::Ref<const Eigen::VectorXd>& c);
  long solves() const { return solves_; }

 private:
  struct Impl;
  Impl* impl_;
  std::vector<double> row_data_;  // the rows as pushed (d values each) and their bounds
  std::vector<double> row_bound_;
  Box box_;
  int d_ = 0;
  int rows_ = 0;
  long solves_ = 0;
  bool rows_changed_ = true;
};

// True when GLPK keeps its environment thread-locally (concurrent solves need no lock).
bool glpk_thread_local_environment();

// Names: "glpk" (any d), "polygon" (d = 2 only; throws InvalidInput otherwise), "auto"
// (polygon when d = 2, else glpk). Throws InvalidInput for an unknown name.
std::unique_ptr<LinearOracle> make_linear_oracle(std::string_view name);
std::vector<std::string> linear_oracle_names();

// Derived geometry. All are exact up to the oracle's tolerance; callers needing soundness
// (bounds) add their own outward margin.
//
// is_empty: P is empty when its Chebyshev radius is ≤ tol.empty_radius (Tolerances: such a
// set carries no Gaussian mass). "glpk": the radius from chebyshev_center(). "polygon": the
// exact polygon; no polygon (area ≤ empty_radius²) is empty, otherwise the inradius r of a
// convex polygon obeys area/perimeter ≤ r ≤ 2·area/perimeter, which decides unless
// empty_radius falls in between (then chebyshev_center() decides). A solver failure (kError)
// never makes a polytope empty: is_empty then returns false (the node is kept; its mass decides).
bool is_empty(const LinearOracle& oracle, const Polytope& P, const Tolerances& tol = {});
// [min, max] of c·x + c0 over P. Precondition: P non-empty; if the oracle finds P empty the
// result is the empty interval {+∞, −∞}. If the solver fails (kError) on a side, that side
// falls back to interval arithmetic over P's box (a sound enclosure, never tighter than exact).
Interval affine_range(const LinearOracle& oracle, const Polytope& P,
                      const Eigen::Ref<const Eigen::VectorXd>& c, double c0 = 0.0);
// Tightest axis-aligned box containing P (2d LPs), intersected with P's box. Sides may
// coincide when P is lower-dimensional (the result is then not a valid Box for Polytope). A
// side whose LP fails keeps P's box bound; an empty P returns P's box unchanged.
Box bounding_box(const LinearOracle& oracle, const Polytope& P);
// The Chebyshev centre: one LP in d + 1 variables (GLPK, any d): max r subject to
// â_i·x + r ≤ b̂_i for every row normalised to ‖â_i‖ = 1, box rows included, x in the box.
// r is free, so an empty P gives kOptimal with r < 0 (how far from feasible); a zero row with
// negative right-hand side gives kInfeasible.
ChebyshevBall chebyshev_center(const Polytope& P);

}  // namespace constellation
