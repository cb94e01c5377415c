#include "constellation/lattice_rule.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>
#include <utility>

namespace constellation {
namespace {
#include "lattice_table.inc"
}  // namespace

int lattice_rule_max_dims() { return kLatticeMaxDims; }

std::int64_t lattice_rule_max_points() { return kLatticeTable[kLatticeSizes - 1].points; }

LatticeRule korobov_lattice_rule(std::int64_t min_points, int dims) {
  if (dims < 1 || dims > kLatticeMaxDims)
    throw std::invalid_argument("korobov_lattice_rule: dims = " + std::to_string(dims) +
                                " outside [1, " + std::to_string(kLatticeMaxDims) + "]");
  int row = kLatticeSizes - 1;
  for (int r = 0; r < kLatticeSizes; ++r)
    if (kLatticeTable[r].points >= min_points) {
      row = r;
      break;
    }
  const LatticeTableRow& t = kLatticeTable[row];
  LatticeRule rule;
  rule.points = t.points;
  rule.criterion = t.criterion[dims - 1];
  const std::int64_t a = t.korobov[dims - 1];
  rule.generator.resize(static_cast<std::size_t>(dims));
  std::int64_t z = 1;
  for (int k = 0; k < dims; ++k) {
    rule.generator[static_cast<std::size_t>(k)] = z;
    z = (z * a) % t.points;  // < 2^23 · 2^23: exact in int64
  }
  return rule;
}

double lattice_rule_p2(const LatticeRule& rule) {
  const std::int64_t n = rule.points;
  const double two_pi2 = 2.0 * std::numbers::pi * std::numbers::pi;
  double sum = 0.0;
  for (std::int64_t i = 0; i < n; ++i) {
    double prod = 1.0;
    for (std::size_t k = 0; k < rule.generator.size(); ++k) {
      const double x = static_cast<double>((i * rule.generator[k]) % n) / static_cast<double>(n);
      const double gamma = 1.0 / static_cast<double>((k + 1) * (k + 1));
      prod *= 1.0 + gamma * two_pi2 * (x * x - x + 1.0 / 6.0);
    }
    sum += prod;
  }
  return sum / static_cast<double>(n) - 1.0;
}

LatticePoints::LatticePoints(const LatticeRule& rule, std::vector<double> shift)
    : rule_(rule),
      shift_(std::move(shift)),
      index_(rule.generator.size(), 0),
      x_(rule.generator.size(), 0.0),
      n_(static_cast<double>(rule.points)) {
  if (shift_.size() != rule.generator.size())
    throw std::invalid_argument("LatticePoints: shift has " + std::to_string(shift_.size()) +
                                " coordinates, the rule " + std::to_string(rule.generator.size()));
}

const std::vector<double>& LatticePoints::next() {
  const std::size_t s = index_.size();
  if (started_) {
    for (std::size_t k = 0; k < s; ++k) {
      index_[k] += rule_.generator[k];
      if (index_[k] >= rule_.points) index_[k] -= rule_.points;
    }
  }
  started_ = true;
  for (std::size_t k = 0; k < s; ++k) {
    double v = static_cast<double>(index_[k]) / n_ + shift_[k];
    if (v >= 1.0) v -= 1.0;
    x_[k] = v;
  }
  return x_;
}

}  // namespace constellation
