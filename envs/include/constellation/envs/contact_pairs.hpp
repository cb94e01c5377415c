// The contacts of a world as explicit pairs: a speed-up of MuJoCo's collision detection that
// keeps the contacts, and hence the physics, bit for bit.
//
// MuJoCo's default (dynamic) collision runs a broadphase every physics step: bounding boxes of
// the bodies, a sweep-and-prune axis from a 3 × 3 eigenproblem, two sorts, then the geom pairs
// of overlapping bodies that pass the filters (contype/conaffinity bitmask, not welded
// together, not parent and child). On PointGoal1 that is ~13 000 of the ~132 000 instructions
// of one physics step, for a world whose colliding geoms are fixed: the floor, the robot's
// geoms, the vases, buttons and gremlins. Every geom pair the filters can ever pass is known
// once the model is compiled, so they can be listed as MJCF <pair> elements and collision set to
// mjCOL_PAIR (a runtime option): MuJoCo then calls the same narrow-phase function on each pair,
// after its bounding-sphere test, with no broadphase.
//
// The same contacts come out in the same order with the same parameters when
//   * the pairs are tested in the broadphase's order: body pairs (b1 < b2) ascending, then the
//     geoms of b1 × the geoms of b2 in model order (the compiled model's pair arrays are
//     reordered so, as MuJoCo's compiler sorts them by body pair only);
//   * each pair carries the parameters dynamic contacts get by MuJoCo's mixing rules: condim and
//     friction are the maxima of the two geoms', and solref, solimp, margin and gap are taken
//     only when both geoms have the same (then every mixing rule gives that value);
// so the pairs are made only when every candidate pair has equal priority, solmix, solref,
// solimp, margin and gap on both geoms and every geom involved has a name (MJCF pairs name
// their geoms): all Point tasks qualify. Otherwise explicit_contact_pairs() returns nothing and
// the world keeps dynamic collision. The trajectories are checked bit for bit against dynamic
// collision (tests/envs_contact_pairs_test.cpp).
#pragma once

#include <optional>
#include <string>
#include <vector>

struct mjModel_;

namespace constellation::envs {

struct ContactPair {
  int geom1 = -1;
  int geom2 = -1;
};

// The geom pairs dynamic collision can test in `model` (its filters, without the bounding
// boxes), in the broadphase's order.
std::vector<ContactPair> dynamic_contact_candidates(const mjModel_& model);

// An MJCF <contact> element listing dynamic_contact_candidates() with their mixed parameters,
// or nullopt when the world does not qualify (see above). Insert it into the world's MJCF,
// compile, then call use_explicit_contact_pairs().
std::optional<std::string> explicit_contact_pairs(const mjModel_& model);

// On the model compiled with those pairs: puts its pairs in `order` (the candidates of the
// model without them; MuJoCo's compiler sorts pairs by body pair, unstably) and sets
// opt.collision = mjCOL_PAIR. Throws std::logic_error if a pair is missing.
void use_explicit_contact_pairs(mjModel_& model, const std::vector<ContactPair>& order);

}  // namespace constellation::envs
