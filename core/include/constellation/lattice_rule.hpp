// Rank-1 lattice rules for randomised quasi-Monte Carlo (Sloan & Joe 1994, "Lattice Methods for
// Multiple Integration"): the n points x_i = frac(i z / n + Δ), i = 0 … n − 1, of a prime n and
// a generating vector z, shifted by a uniform Δ ∈ [0, 1)^s. Every shifted rule is an unbiased
// estimate of the integral, and independent shifts give an honest standard error.
//
// Why a closed lattice and not a Kronecker sequence {i α} (Richtmyer's α_k = frac(√p_k), which
// genz used before): the shifted lattice is a randomised rule whose shifts are exchangeable,
// and in s = 1 it is the n equally spaced points. The truncated Kronecker sequence is not
// closed under the shift, and its shift-to-shift error was skewed: on a d = 2 leaf of the verify
// study its 10-shift standard error was under-stated 10–100× (|t| > 3 in 13 % of runs instead of
// 1.5 %) while the spread itself was 500× that of the lattice.
//
// The generating vectors are Korobov's, z = (1, a, a², …) mod n, with a per (n, s) from
// core/src/lattice_table.inc, computed by scripts/lattice_table.py: the a minimising the
// weighted P₂ criterion (γ_j = 1/j²), exhaustively up to n = 40 000 and over a seeded random
// sample above. Sizes: the largest prime ≤ 2^(k/2), k = 10 … 44 (31 to 4 194 301 points, a
// step of ≈ √2); dimensions 1 … lattice_rule_max_dims().
#pragma once

#include <cstdint>
#include <vector>

namespace constellation {

struct LatticeRule {
  std::int64_t points = 0;              // n (prime)
  std::vector<std::int64_t> generator;  // z_1 … z_s, each in [1, n)
  double criterion = 0.0;               // the table's P₂ (squared worst-case error)
};

// The tabulated rule in `dims` dimensions with the fewest points ≥ min_points, or the largest
// tabulated rule when min_points exceeds it. Throws std::invalid_argument when dims < 1 or
// dims > lattice_rule_max_dims().
LatticeRule korobov_lattice_rule(std::int64_t min_points, int dims);

int lattice_rule_max_dims();
std::int64_t lattice_rule_max_points();

// The weighted P₂ criterion of a rule (γ_j = 1/j², as in the table), computed directly in
// O(n s): for tests of the table.
double lattice_rule_p2(const LatticeRule& rule);

// Iterates the points of one shifted rule: x(k) of point i, with integer bookkeeping so that
// i z_k mod n is exact (no drift over millions of points).
class LatticePoints {
 public:
  LatticePoints(const LatticeRule& rule, std::vector<double> shift);
  // Advances to the next point (the first call gives point 0) and returns its coordinates.
  const std::vector<double>& next();

 private:
  const LatticeRule& rule_;
  std::vector<double> shift_;
  std::vector<std::int64_t> index_;  // i z_k mod n of the current point
  std::vector<double> x_;
  double n_;
  bool started_ = false;
};

}  // namespace constellation
