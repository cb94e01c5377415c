// Sound bounds of the network's outputs over a star (docs/design.md §2, §5), pluggable:
//   "interval"     interval arithmetic through the remaining layers, on the star's box;
//   "deeppoly"     DeepPoly (Singh et al., POPL 2019): back-substitution through the remaining
//                  suffix with the standard ReLU relaxations, concretised on the star's box, and
//                  intersected with the interval bounds (never looser than "interval");
//   "deeppoly-lp"  the same linear bounds concretised on the star's polytope by LP (tighter).
// The suffix starts at the star's position: its map gives the current layer exactly (affine
// in x), open neurons are relaxed, fixed ones are exact.
//
// Soundness in floating point: every concretised bound is widened outward by a relative
// margin (see kBoundMargin in bounds.cpp), so that no x ∈ P has f(x) outside [lower, upper];
// tests check this on sampled points over thousands of random networks.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "constellation/lp.hpp"
#include "constellation/network.hpp"
#include "constellation/star.hpp"

namespace constellation {

struct OutputBounds {
  Eigen::VectorXd lower;  // one entry per network output
  Eigen::VectorXd upper;
  int lp_calls = 0;
};

class Bounder {
 public:
  virtual ~Bounder() = default;
  virtual std::string_view name() const = 0;
  // Bounds of every output of `net` over all x in s.polytope(), starting from s's position.
  virtual OutputBounds bound(const Network& net, const Star& s) const = 0;
};

// Throws InvalidInput for an unknown name (the message lists the known ones).
std::unique_ptr<Bounder> make_bounder(std::string_view name);
std::vector<std::string> bounder_names();

// Bounds of the network's outputs over a box (the `constellation bounds` subcommand).
OutputBounds bound_over_box(const Network& net, const Box& box, const Bounder& bounder);

}  // namespace constellation
