// Reproducible random numbers that do not depend on the thread count or the schedule.
//
// A RandomStream is Philox4x64-10 (Salmon et al., SC'11; Debian's librandom123-dev) keyed by
// (seed, stream id), with a counter (index, block). Give every independent unit of work its own
// stream id (a query, a case, a sample block): its draws are then the same whichever thread runs
// it and in whatever order. Transforms to uniforms and normals are fixed formulas written here
// (never std::*_distribution, whose algorithms are implementation-defined, and never Eigen's
// Random(), which uses std::rand).
//
// Example:
//   RandomStream rng(seed, /*stream=*/query_id);
//   double u = rng.uniform();     // in (0, 1), never 0 or 1
//   double z = rng.normal();      // standard normal
#pragma once

#include <Random123/philox.h>

#include <Eigen/Core>
#include <array>
#include <cstdint>

namespace constellation {

// Stream ids used by the library for its own purposes, so that two consumers given the same
// seed never share a stream. User-level ids (query index, case index) are combined with these
// through derive_stream().
enum class StreamPurpose : std::uint64_t {
  kGeneric = 0,
  kMassEstimate = 1,    // Monte Carlo / QMC shifts inside mass estimators
  kTruncatedDraw = 2,   // truncated-Gaussian samplers
  kWalk = 3,            // child selection in the constellation walk
  kOpportunistic = 4,   // opportunistic draws at walk nodes
  kVerify = 5,          // ground-truth Monte Carlo in verify/
  kCaseGeneration = 6,  // random networks and cases
  kEnvironment = 7,     // Safety Gym layouts (envs/), one stream per (environment, episode)
  kAutoRejection = 8,   // the rejection phase of auto mode (independent of the tree's streams)
};

// A stream id from a purpose and up to two user-level indices (e.g. query, draw). Distinct
// arguments give distinct ids (a bijective mix of the three words into 64 bits is not
// possible in general; this is a strong hash, collisions are astronomically unlikely).
std::uint64_t derive_stream(StreamPurpose purpose, std::uint64_t a = 0, std::uint64_t b = 0);

class RandomStream {
 public:
  RandomStream(std::uint64_t seed, std::uint64_t stream);

  // 64 uniformly random bits.
  std::uint64_t bits();
  // Uniform in the open interval (0, 1), 53 bits of resolution: safe for log and quantiles.
  double uniform();
  // Standard normal (Box–Muller on two uniforms, the pair is cached).
  double normal();
  // A vector of independent standard normals.
  Eigen::VectorXd normal_vector(int n);
  // A child stream: deterministic function of this stream's key and `index`, independent of
  // how many numbers this stream has produced.
  RandomStream split(std::uint64_t index) const;

  std::uint64_t seed() const { return key_[0]; }
  std::uint64_t stream() const { return key_[1]; }

 private:
  using Philox = r123::Philox4x64;
  Philox::key_type key_;
  Philox::ctr_type counter_;
  Philox::ctr_type buffer_;
  int buffered_ = 0;
  double cached_normal_ = 0.0;
  bool has_cached_normal_ = false;
};

}  // namespace constellation
