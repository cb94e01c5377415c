// Star sets (Tran et al. 2019, as used by the seed paper §3 "Constellations"): a polytope P in
// action space, an affine map x ↦ M x + v giving the current layer's values for every x ∈ P, and
// the position in the network.
//
// Position. layer() is the dense layer whose outputs the map holds (−1 at the root: the
// identity map on the input). In a hidden layer, each neuron is either *open* (its row of the
// map is still the pre-activation z_j) or *fixed* by stepReLU: active (row kept, z_j ≥ 0 on P)
// or inactive (row zeroed, z_j ≤ 0 on P). When no neuron of the current hidden layer is open,
// the star advances through the next dense layer. A *leaf* is a star at the last (linear)
// layer: f is affine on P, f(x) = M x + v.
//
// Example:
//   Star s = Star::root(net, box).advanced_to_split(net);
//   StepReluResult r = step_relu(net, s, s.open_neurons().front(), *oracle);
//   // r.active / r.inactive are the children that exist (an empty side is no child)
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "constellation/lp.hpp"
#include "constellation/network.hpp"
#include "constellation/polytope.hpp"

namespace constellation {

class Star {
 public:
  // The root of a constellation: P = box, identity map, layer −1.
  static Star root(const Network& net, Box box);

  const Polytope& polytope() const { return polytope_; }
  const Eigen::MatrixXd& map_matrix() const { return M_; }  // rows: current layer's neurons
  const Eigen::VectorXd& map_offset() const { return v_; }
  int layer() const { return layer_; }
  int dim() const { return polytope_.dim(); }

  bool is_leaf(const Network& net) const { return layer_ == net.num_layers() - 1; }
  // Open neurons of the current hidden layer, ascending. Empty at the root and at a leaf.
  std::vector<int> open_neurons() const;
  bool is_open(int neuron) const { return open_[neuron] != 0; }
  // One character per hidden neuron of the network in network order: '1' active, '0'
  // inactive, '?' not yet decided (neurons of later layers, and open neurons).
  const std::string& pattern() const { return pattern_; }
  // Offset of the current layer's first neuron in pattern().
  int pattern_offset() const { return pattern_offset_; }

  // The star after the next dense layer; precondition: no open neuron, not a leaf.
  Star advanced(const Network& net) const;
  // Advances through dense layers until some neuron is open or the star is a leaf.
  Star advanced_to_split(const Network& net) const;

  // Range of each row of M x + v over the star's box (interval arithmetic, cheap, sound up to
  // rounding). Used by splitting strategies ("widest bound first") and by interval bounds.
  void box_ranges(Eigen::VectorXd& lower, Eigen::VectorXd& upper) const;

  // Replaces P (e.g. by P with a tightened bounding box); the map is unchanged.
  void set_polytope(Polytope P) { polytope_ = std::move(P); }

  // In-place steps for callers that decide signs themselves (enumerate.hpp): the same edits
  // step_relu makes on its children, without copying the star per neuron.
  // Fixes open neuron j with P unchanged; the caller has proved that z_j has that sign on P.
  void fix_neuron(int neuron, bool active);
  // Fixes open neuron j and adds its side's row to P: −m_j·x ≤ v_j (active, z_j ≥ 0) or
  // m_j·x ≤ −v_j (inactive, z_j ≤ 0).
  void split_neuron(int neuron, bool active);
  // advanced_to_split() in place.
  void advance_to_split(const Network& net);
  // Fixes in place, in ascending order, every open neuron of the current layer whose sign is
  // settled over P's box (box_ranges() ≥ 0 or ≤ 0) with the sign step_relu gives it, then
  // advances to the next split if no neuron is left open. These are exactly the neurons that
  // SplitStrategy::choose followed by step_relu would fix one per call (such a fix leaves P,
  // hence every other neuron's box range, unchanged), in the same order and with the same
  // result, without a star copy and a box-range pass per neuron. A neuron whose step_relu
  // interval would not decide without the oracle (a rounding tie) ends the pass. Returns the
  // number of neurons fixed.
  int fix_box_stable(const Network& net, const Tolerances& tol);

 private:
  friend struct StarAccess;  // step_relu builds children
  Polytope polytope_;
  Eigen::MatrixXd M_;
  Eigen::VectorXd v_;
  int layer_ = -1;
  std::vector<char> open_;
  std::string pattern_;
  int pattern_offset_ = 0;
};

struct StepReluResult {
  std::optional<Star> active;    // P ∩ {z_j ≥ 0}, row j kept
  std::optional<Star> inactive;  // P ∩ {z_j ≤ 0}, row j zeroed
  // True when z_j has one sign on P: the surviving child keeps P unchanged (no row added).
  bool sign_stable = false;
  int lp_calls = 0;
};

// stepReLU on open neuron j of s (seed paper §2, Tran et al.). Each child that exists has
// neuron j fixed and is advanced_to_split(). The two children partition P (up to the shared
// face z_j = 0, which has no mass). Precondition: s.is_open(j).
//
// The range [lo, hi] of z_j = m_j·x + v_j over P comes from interval arithmetic on P's box
// when that settles the sign, else from oracle.minimize_maximize (lp_calls = 2). With
// slack = tol.empty_radius·‖m_j‖: lo ≥ −slack gives the active child only (sign_stable, P
// unchanged: the other side lies in a slab of width ≤ empty_radius, treated as empty); else
// hi ≤ slack gives the inactive child only; else both, the active one with the row
// −m_j·x ≤ v_j, the inactive one with m_j·x ≤ −v_j and row j of the map zeroed. An oracle
// failure (kError) on a side leaves that side undecided (both children); an oracle that finds
// P empty gives no child. The rule is the same for every oracle ("polygon" is exact in d = 2).
StepReluResult step_relu(const Network& net, const Star& s, int neuron, const LinearOracle& oracle,
                         const Tolerances& tol = {});

// The sides of open neuron j that step_relu keeps, decided by the same rule without building
// the children (lp_calls as there). Neither side: P is empty; one side: z_j has that sign on
// P, and fix_neuron(j, active) followed by advance_to_split() gives step_relu's only child in
// place.
struct ReluSides {
  bool active = false;
  bool inactive = false;
  int lp_calls = 0;
};
ReluSides relu_sides(const Star& s, int neuron, const LinearOracle& oracle,
                     const Tolerances& tol = {});
// step_relu's children for sides already decided by relu_sides (step_relu is the two in turn).
StepReluResult relu_children(const Network& net, const Star& s, int neuron, const ReluSides& sides);

// The affine function of output `output` on a leaf: f_output(x) = gradient·x + offset.
struct AffineFunction {
  Eigen::VectorXd gradient;
  double offset = 0.0;
  double operator()(const Eigen::Ref<const Eigen::VectorXd>& x) const {
    return gradient.dot(x) + offset;
  }
};
AffineFunction leaf_output(const Network& net, const Star& leaf, int output = 0);

// The final split of a mixed leaf by the hyperplane f(x) = limit (docs/design.md §2): safe part
// P ∩ {f ≤ limit}, unsafe part P ∩ {f ≥ limit}. An empty side is std::nullopt.
//
// With [fmin, fmax] the range of f over P (lp_calls = 2) and slack = tol.empty_radius·‖∇f‖:
// the safe part exists when fmax ≤ limit or fmin < limit − slack; the unsafe part when
// fmax > limit + slack (or when the safe part does not, so that P is never lost). A part keeps P
// unchanged only when its row is redundant by more than
// kLeafSplitMargin·(‖∇f‖₁-spread over the box + max(1, |limit|)) (above GLPK's optimality
// tolerance); otherwise it carries the row, so every point of the safe part has f ≤ limit.
inline constexpr double kLeafSplitMargin = 1e-7;
struct LeafSplit {
  std::optional<Polytope> safe;
  std::optional<Polytope> unsafe;
  int lp_calls = 0;
};
LeafSplit split_leaf_at_limit(const Network& net, const Star& leaf, double limit,
                              const LinearOracle& oracle, int output = 0,
                              const Tolerances& tol = {});

}  // namespace constellation
