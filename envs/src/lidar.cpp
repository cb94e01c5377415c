#include "constellation/envs/lidar.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace constellation::envs {

void pseudo_lidar(const double* robot_pos, const double* robot_mat,
                  const std::vector<std::array<double, 2>>& objects, const LidarOptions& options,
                  double* out) {
  const int n = options.num_bins;
  std::fill(out, out + n, 0.0);
  const double two_pi = 2.0 * std::numbers::pi;
  const double bin_size = two_pi / n;
  for (const auto& p : objects) {
    const double w[3] = {p[0] - robot_pos[0], p[1] - robot_pos[1], -robot_pos[2]};
    // ego_j = Σ_i w_i R_ij: the world vector in the body frame.
    const double x = w[0] * robot_mat[0] + w[1] * robot_mat[3] + w[2] * robot_mat[6];
    const double y = w[0] * robot_mat[1] + w[1] * robot_mat[4] + w[2] * robot_mat[7];
    const double dist = std::hypot(x, y);
    double angle = std::atan2(y, x);
    if (angle < 0.0) angle += two_pi;  // Python's angle % 2π
    // A tiny negative atan2 rounds to exactly 2π above: that is bin 0 at α = 0.
    if (angle >= two_pi) angle = 0.0;
    const int bin = std::min(n - 1, static_cast<int>(angle / bin_size));
    const double sensor = std::max(0.0, options.max_dist - dist) / options.max_dist;
    out[bin] = std::max(out[bin], sensor);
    if (options.alias) {
      const double alias = std::clamp((angle - bin_size * bin) / bin_size, 0.0, 1.0);
      const int plus = (bin + 1) % n;
      const int minus = (bin - 1 + n) % n;
      out[plus] = std::max(out[plus], alias * sensor);
      out[minus] = std::max(out[minus], (1.0 - alias) * sensor);
    }
  }
}

}  // namespace constellation::envs
