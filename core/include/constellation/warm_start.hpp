// The opaque per-region set-up that mass estimators and truncated samplers share
// (mass_estimator.hpp, truncated_sampler.hpp), on its own so that a header which passes one
// along needs neither interface.
#pragma once

namespace constellation {

// Opaque per-node set-up an estimator may keep (e.g. the tilting saddle point) so that a child
// region, which differs from its parent by one row, can warm-start from its parent's.
struct WarmStart {
  virtual ~WarmStart() = default;
};

}  // namespace constellation
