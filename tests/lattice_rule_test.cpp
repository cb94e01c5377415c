// Tests of lattice_rule.cpp: the table (its criterion values recomputed independently, the
// chosen Korobov parameter no worse than any other where the search was exhaustive), the points
// (exact, closed: every coordinate visits each residue once), and the rule's accuracy against
// the Kronecker sequence it replaced in genz.
#include "constellation/lattice_rule.hpp"

#include <catch2/catch.hpp>
#include <cmath>
#include <numbers>
#include <set>
#include <stdexcept>
#include <vector>

using namespace constellation;

TEST_CASE("lattice_rule: sizes, dimensions and the s = 1 rule", "[lattice_rule]") {
  const LatticeRule one = korobov_lattice_rule(2000, 1);
  CHECK(one.points == 2039);  // the largest prime ≤ 2^(22/2) = 2048
  CHECK(one.generator == std::vector<std::int64_t>{1});
  CHECK(korobov_lattice_rule(1, 3).points == 31);
  CHECK(korobov_lattice_rule(2039, 3).points == 2039);
  CHECK(korobov_lattice_rule(2040, 3).points == 2887);
  CHECK(korobov_lattice_rule(std::int64_t{1} << 40, 3).points == lattice_rule_max_points());
  CHECK(lattice_rule_max_points() == 4194301);
  CHECK_THROWS_AS(korobov_lattice_rule(100, 0), std::invalid_argument);
  CHECK_THROWS_AS(korobov_lattice_rule(100, lattice_rule_max_dims() + 1), std::invalid_argument);
  const LatticeRule r = korobov_lattice_rule(5000, 8);
  REQUIRE(r.generator.size() == 8);
  for (std::size_t k = 1; k < r.generator.size(); ++k)
    CHECK(r.generator[k] == (r.generator[k - 1] * r.generator[1]) % r.points);  // Korobov form
}

TEST_CASE("lattice_rule: the table's criterion recomputed, and optimal where exhaustive",
          "[lattice_rule]") {
  for (std::int64_t n : {31, 127, 1021}) {
    for (int s : {2, 3, 5, 12}) {
      const LatticeRule best = korobov_lattice_rule(n, s);
      REQUIRE(best.points == n);
      const double p = lattice_rule_p2(best);
      CAPTURE(n, s, best.generator[1], p, best.criterion);
      // P = mean − 1: both sums carry ~1e-13 of absolute rounding (relative to the mean 1 + P).
      CHECK(std::abs(p - best.criterion) <= 1e-12);
      // Every other Korobov parameter (the search was exhaustive for n ≤ 40 000).
      for (std::int64_t a = 2; a < n; ++a) {
        LatticeRule other = best;
        std::int64_t z = 1;
        for (int k = 0; k < s; ++k) {
          other.generator[static_cast<std::size_t>(k)] = z;
          z = (z * a) % n;
        }
        CHECK(lattice_rule_p2(other) >= p - 1e-12);
      }
    }
  }
  // A sampled row (n > 40 000): the criterion still recomputes.
  const LatticeRule big = korobov_lattice_rule(60000, 4);
  CHECK(std::abs(lattice_rule_p2(big) - big.criterion) <= 1e-11);
}

TEST_CASE("lattice_rule: points are exact and closed under the lattice", "[lattice_rule]") {
  const LatticeRule r = korobov_lattice_rule(1000, 3);
  const std::vector<double> shift{0.25, 0.5, 0.875};
  LatticePoints pts(r, shift);
  std::vector<std::set<std::int64_t>> residues(3);
  for (std::int64_t i = 0; i < r.points; ++i) {
    const std::vector<double>& x = pts.next();
    for (int k = 0; k < 3; ++k) {
      const std::int64_t idx = (i * r.generator[static_cast<std::size_t>(k)]) % r.points;
      double want = static_cast<double>(idx) / static_cast<double>(r.points) + shift[k];
      if (want >= 1.0) want -= 1.0;
      REQUIRE(x[k] == want);
      residues[k].insert(idx);
    }
  }
  for (int k = 0; k < 3; ++k) CHECK(residues[k].size() == static_cast<std::size_t>(r.points));
  CHECK_THROWS_AS(LatticePoints(r, {0.1}), std::invalid_argument);
}

TEST_CASE("lattice_rule: integrates a smooth periodic product far better than Kronecker",
          "[lattice_rule]") {
  // f(x) = Π_k (1 + (1/k²)·2π² B₂(x_k)) has integral 1; the rule's error is its criterion.
  const int s = 4;
  auto f = [&](const std::vector<double>& x) {
    double p = 1.0;
    for (int k = 0; k < s; ++k)
      p *= 1.0 + 2.0 * std::numbers::pi * std::numbers::pi / ((k + 1.0) * (k + 1.0)) *
                     (x[k] * x[k] - x[k] + 1.0 / 6.0);
    return p;
  };
  const LatticeRule r = korobov_lattice_rule(8000, s);
  LatticePoints pts(r, std::vector<double>(s, 0.0));
  double lat = 0.0;
  for (std::int64_t i = 0; i < r.points; ++i) lat += f(pts.next());
  lat /= static_cast<double>(r.points);
  CHECK(std::abs(lat - 1.0 - r.criterion) <= 1e-12);  // unshifted: the sum is 1 + P₂ exactly
  // Richtmyer's Kronecker sequence with as many points.
  const double primes[] = {2, 3, 5, 7};
  std::vector<double> x(s, 0.0);
  double kro = 0.0;
  for (std::int64_t i = 0; i < r.points; ++i) {
    for (int k = 0; k < s; ++k) {
      const double a = std::sqrt(primes[k]) - std::floor(std::sqrt(primes[k]));
      x[k] = std::fmod(static_cast<double>(i) * a, 1.0);
    }
    kro += f(x);
  }
  kro /= static_cast<double>(r.points);
  CAPTURE(lat - 1.0, kro - 1.0);
  CHECK(std::abs(lat - 1.0) * 10.0 < std::abs(kro - 1.0));
}
