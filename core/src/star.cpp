// Star sets and stepReLU (Tran et al., "Star-based reachability analysis of deep neural
// networks", FM 2019; seed paper §3 "Constellations").
#include "constellation/star.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <utility>

#include "constellation/error.hpp"

namespace constellation {

// Builds and edits stars on behalf of the free functions (the friend declared in star.hpp).
struct StarAccess {
  static Star make_root(const Network& net, Box box) {
    Star s;
    const int d = box.dim();
    s.polytope_ = Polytope(std::move(box));
    s.M_ = Eigen::MatrixXd::Identity(d, d);
    s.v_ = Eigen::VectorXd::Zero(d);
    s.layer_ = -1;
    s.pattern_.assign(static_cast<std::size_t>(net.num_hidden_neurons()), '?');
    s.pattern_offset_ = 0;
    return s;
  }

  // Through dense layer layer_+1: z = W (M x + v) + b. Inactive rows of M, v were zeroed by
  // stepReLU and active rows kept, so (M, v) already is the ReLU output on P.
  static void advance(Star& s, const Network& net) {
    assert(s.layer_ + 1 < net.num_layers());
    const int k = s.layer_ + 1;
    const DenseLayer& L = net.layer(k);
    Eigen::MatrixXd M = L.weights * s.M_;
    Eigen::VectorXd v = L.weights * s.v_ + L.biases;
    s.M_ = std::move(M);
    s.v_ = std::move(v);
    s.pattern_offset_ = s.layer_ < 0 ? 0 : s.pattern_offset_ + net.layer_size(s.layer_);
    s.layer_ = k;
    if (k < net.num_layers() - 1) {
      s.open_.assign(static_cast<std::size_t>(net.layer_size(k)), 1);
    } else {
      s.open_.clear();  // the leaf: f is affine on P
    }
  }

  static bool has_open(const Star& s) {
    return std::any_of(s.open_.begin(), s.open_.end(), [](char c) { return c != 0; });
  }

  static void advance_to_split(Star& s, const Network& net) {
    while (!s.is_leaf(net) && !has_open(s)) advance(s, net);
  }

  static void fix(Star& s, int neuron, bool active, std::optional<Polytope> P) {
    if (P) s.polytope_ = std::move(*P);
    s.open_[neuron] = 0;
    s.pattern_[static_cast<std::size_t>(s.pattern_offset_ + neuron)] = active ? '1' : '0';
    if (!active) {
      s.M_.row(neuron).setZero();
      s.v_[neuron] = 0.0;
    }
  }
};

Star Star::root(const Network& net, Box box) {
  if (box.dim() != net.input_size()) {
    throw InvalidInput(fmt::format("star root: box has dimension {} but the network has {} inputs",
                                   box.dim(), net.input_size()));
  }
  return StarAccess::make_root(net, std::move(box));
}

std::vector<int> Star::open_neurons() const {
  std::vector<int> out;
  for (int j = 0; j < static_cast<int>(open_.size()); ++j) {
    if (open_[j] != 0) out.push_back(j);
  }
  return out;
}

Star Star::advanced(const Network& net) const {
  assert(!is_leaf(net));
  assert(!StarAccess::has_open(*this));
  Star s = *this;
  StarAccess::advance(s, net);
  return s;
}

Star Star::advanced_to_split(const Network& net) const {
  Star s = *this;
  StarAccess::advance_to_split(s, net);
  return s;
}

void Star::fix_neuron(int neuron, bool active) {
  assert(is_open(neuron));
  StarAccess::fix(*this, neuron, active, std::nullopt);
}

void Star::split_neuron(int neuron, bool active) {
  assert(is_open(neuron));
  const Eigen::VectorXd m = M_.row(neuron).transpose();
  const double v = v_[neuron];
  StarAccess::fix(*this, neuron, active,
                  active ? polytope_.with_row(-m, v) : polytope_.with_row(m, -v));
}

void Star::advance_to_split(const Network& net) { StarAccess::advance_to_split(*this, net); }

int Star::fix_box_stable(const Network& net, const Tolerances& tol) {
  if (open_.empty()) return 0;
  Eigen::VectorXd lower, upper;
  box_ranges(lower, upper);
  const Box& box = polytope_.box();
  const Eigen::VectorXd mid = box.center();
  const Eigen::VectorXd half = 0.5 * (box.upper - box.lower);
  Eigen::VectorXd m(M_.cols());
  int fixed = 0;
  for (int j = 0; j < static_cast<int>(open_.size()); ++j) {
    if (open_[j] == 0 || !(lower[j] >= 0.0 || upper[j] <= 0.0)) continue;
    // step_relu's own interval and rule (the same expressions on a contiguous copy of the
    // row, so the same rounding and the same sign).
    m = M_.row(j).transpose();
    const double slack = tol.empty_radius * m.norm();
    const double centre = m.dot(mid) + v_[j];
    const double spread = m.cwiseAbs().dot(half);
    const double lo = centre - spread, hi = centre + spread;
    if (lo >= -slack) {
      StarAccess::fix(*this, j, true, std::nullopt);
    } else if (hi <= slack) {
      StarAccess::fix(*this, j, false, std::nullopt);
    } else {
      break;  // step_relu would consult the oracle: leave j to it
    }
    ++fixed;
  }
  if (fixed > 0 && !StarAccess::has_open(*this)) StarAccess::advance_to_split(*this, net);
  return fixed;
}

void Star::box_ranges(Eigen::VectorXd& lower, Eigen::VectorXd& upper) const {
  const Box& box = polytope_.box();
  const Eigen::VectorXd mid = box.center();
  const Eigen::VectorXd half = 0.5 * (box.upper - box.lower);
  const Eigen::VectorXd centre = M_ * mid + v_;
  const Eigen::VectorXd spread = M_.cwiseAbs() * half;
  lower = centre - spread;
  upper = centre + spread;
}

ReluSides relu_sides(const Star& s, int neuron, const LinearOracle& oracle, const Tolerances& tol) {
  assert(neuron >= 0 && neuron < static_cast<int>(s.map_offset().size()));
  assert(s.is_open(neuron));
  ReluSides sides;
  const Polytope& P = s.polytope();
  const Eigen::VectorXd m = s.map_matrix().row(neuron).transpose();
  const double v = s.map_offset()[neuron];
  // z_j has one sign on P when the other side lies within a slab of width empty_radius along
  // the hyperplane z_j = 0 (no ball of radius empty_radius fits: Tolerances, "treated as
  // empty"). In units of z_j the slab is empty_radius·‖m_j‖.
  const double slack = tol.empty_radius * m.norm();

  // Interval arithmetic over the box first: P ⊆ box, so a sign settled on the box is settled
  // on P, with the same rule; the oracle is asked only when the box cannot decide.
  const Box& box = P.box();
  const double centre = m.dot(box.center()) + v;
  const double spread = m.cwiseAbs().dot(0.5 * (box.upper - box.lower));
  double lower = centre - spread;
  double upper = centre + spread;
  // Without rows P is its box and the interval is already the exact range.
  if (lower < -slack && upper > slack && P.num_rows() > 0) {
    const auto [lo, hi] = oracle.minimize_maximize(P, m);
    sides.lp_calls = 2;
    if (lo.status == LpStatus::kInfeasible || hi.status == LpStatus::kInfeasible) {
      return sides;  // P itself is empty: no child
    }
    // A failed side (kError) stays undecided: both children are kept, which still partitions P.
    if (lo.status == LpStatus::kOptimal) lower = lo.value + v;
    if (hi.status == LpStatus::kOptimal) upper = hi.value + v;
  }
  if (lower >= -slack) {  // z_j ≥ 0 on P: active only, P unchanged
    sides.active = true;
  } else if (upper <= slack) {  // z_j ≤ 0 on P: inactive only, P unchanged
    sides.inactive = true;
  } else {
    sides.active = sides.inactive = true;
  }
  return sides;
}

StepReluResult step_relu(const Network& net, const Star& s, int neuron, const LinearOracle& oracle,
                         const Tolerances& tol) {
  return relu_children(net, s, neuron, relu_sides(s, neuron, oracle, tol));
}

StepReluResult relu_children(const Network& net, const Star& s, int neuron,
                             const ReluSides& sides) {
  StepReluResult result;
  result.lp_calls = sides.lp_calls;
  if (!sides.active && !sides.inactive) return result;
  const Polytope& P = s.polytope();
  if (sides.active != sides.inactive) {  // one sign on P: P unchanged
    result.sign_stable = true;
    Star child = s;
    StarAccess::fix(child, neuron, sides.active, std::nullopt);
    StarAccess::advance_to_split(child, net);
    (sides.active ? result.active : result.inactive) = std::move(child);
    return result;
  }
  const Eigen::VectorXd m = s.map_matrix().row(neuron).transpose();
  const double v = s.map_offset()[neuron];
  Star active = s;
  StarAccess::fix(active, neuron, true, P.with_row(-m, v));  // z_j ≥ 0 ⇔ −m·x ≤ v
  StarAccess::advance_to_split(active, net);
  Star inactive = s;
  StarAccess::fix(inactive, neuron, false, P.with_row(m, -v));  // z_j ≤ 0 ⇔ m·x ≤ −v
  StarAccess::advance_to_split(inactive, net);
  result.active = std::move(active);
  result.inactive = std::move(inactive);
  return result;
}

AffineFunction leaf_output(const Network& net, const Star& leaf, int output) {
  if (!leaf.is_leaf(net)) {
    throw InvalidInput(fmt::format("leaf_output: the star is at layer {}, not the last layer {}",
                                   leaf.layer(), net.num_layers() - 1));
  }
  if (output < 0 || output >= net.output_size()) {
    throw InvalidInput(fmt::format("leaf_output: output {} out of range (the network has {})",
                                   output, net.output_size()));
  }
  return {leaf.map_matrix().row(output).transpose(), leaf.map_offset()[output]};
}

LeafSplit split_leaf_at_limit(const Network& net, const Star& leaf, double limit,
                              const LinearOracle& oracle, int output, const Tolerances& tol) {
  if (!std::isfinite(limit)) {
    throw InvalidInput(fmt::format("split_leaf_at_limit: limit {} is not finite", limit));
  }
  const AffineFunction f = leaf_output(net, leaf, output);
  const Polytope& P = leaf.polytope();
  LeafSplit split;
  const auto [lo, hi] = oracle.minimize_maximize(P, f.gradient);
  split.lp_calls = 2;
  if (lo.status == LpStatus::kInfeasible || hi.status == LpStatus::kInfeasible) return split;
  // Unknown sides (kError) become ±∞: both parts are kept, each with its row.
  const double fmin = lo.status == LpStatus::kOptimal ? lo.value + f.offset
                                                      : -std::numeric_limits<double>::infinity();
  const double fmax = hi.status == LpStatus::kOptimal ? hi.value + f.offset
                                                      : std::numeric_limits<double>::infinity();
  // A part is dropped when it lies in a slab of width empty_radius along f = limit (the rule
  // of stepReLU); it keeps no row only when the LP proves the row redundant with a margin
  // above the solver's optimality tolerance, so every point of the safe part satisfies
  // f ≤ limit by construction.
  const double slack = tol.empty_radius * f.gradient.norm();
  const Box& box = P.box();
  const double spread = f.gradient.cwiseAbs().dot(box.upper - box.lower);
  const double margin = kLeafSplitMargin * (spread + std::max(1.0, std::abs(limit)));
  const bool safe = fmax <= limit || fmin < limit - slack;
  // If both parts were slivers, P itself is one around f = limit; it has unsafe points.
  const bool unsafe = fmax > limit + slack || !safe;
  if (safe) split.safe = fmax <= limit - margin ? P : P.with_row(f.gradient, limit - f.offset);
  if (unsafe) {
    split.unsafe = fmin >= limit + margin ? P : P.with_row(-f.gradient, f.offset - limit);
  }
  return split;
}

}  // namespace constellation
