// Safety Gym's pseudo-lidar (engine.py obs_lidar_pseudo): one reading per angular bin around
// the robot, for one object type.
//
// Each object is taken into the robot's frame (ego = (p − robot_pos)ᵀ R with p at z = 0, the
// XY part), at distance d and angle θ ∈ [0, 2π). It contributes s = max(0, D − d)/D to bin
// b = ⌊θ/w⌋ (w = 2π/num_bins), and with aliasing α·s to bin b + 1 and (1 − α)·s to bin b − 1
// (cyclically), α = (θ − b·w)/w; each bin keeps the maximum over objects. Empty bins read 0,
// an object at the robot's centre reads 1 (in bin 0, and in the last bin by aliasing).
#pragma once

#include <array>
#include <vector>

namespace constellation::envs {

struct LidarOptions {
  int num_bins = 16;
  double max_dist = 3.0;  // D
  bool alias = true;
};

// Writes num_bins readings to `out`. robot_pos: world position (3); robot_mat: the body's
// rotation matrix, row-major 3×3 (MuJoCo's xmat); objects: world XY positions.
void pseudo_lidar(const double* robot_pos, const double* robot_mat,
                  const std::vector<std::array<double, 2>>& objects, const LidarOptions& options,
                  double* out);

}  // namespace constellation::envs
