// Pseudo-lidar readings and aliasing for hand-placed objects, against values worked out by hand
// from the definition (reading s = (3 − d)/3, bin ⌊θ/w⌋, α·s and (1 − α)·s to the neighbours).
#include <catch2/catch.hpp>
#include <cmath>
#include <numbers>
#include <vector>

#include "constellation/envs/lidar.hpp"

using namespace constellation::envs;
using Catch::Matchers::WithinAbs;

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kBin = 2 * kPi / 16;

struct Robot {
  double pos[3] = {0, 0, 0.1};
  double mat[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  explicit Robot(double x = 0, double y = 0, double yaw = 0) {
    pos[0] = x;
    pos[1] = y;
    const double c = std::cos(yaw), s = std::sin(yaw);
    const double m[9] = {c, -s, 0, s, c, 0, 0, 0, 1};  // body axes as columns
    std::copy(m, m + 9, mat);
  }
};

std::vector<double> read(const Robot& r, const std::vector<std::array<double, 2>>& objects,
                         bool alias = true) {
  std::vector<double> out(16, -1.0);
  pseudo_lidar(r.pos, r.mat, objects, {16, 3.0, alias}, out.data());
  return out;
}

}  // namespace

TEST_CASE("no object: all bins read 0") {
  for (double v : read(Robot(), {})) CHECK(v == 0.0);
}

TEST_CASE("an object straight ahead at 1 m: bin 0 and, by aliasing, the last bin") {
  const auto v = read(Robot(), {{1.0, 0.0}});
  CHECK_THAT(v[0], WithinAbs(2.0 / 3.0, 1e-15));
  CHECK_THAT(v[15], WithinAbs(2.0 / 3.0, 1e-15));  // α = 0: (1 − α)·s to bin −1
  CHECK(v[1] == 0.0);
  for (int b = 2; b < 15; ++b) CHECK(v[b] == 0.0);
}

TEST_CASE("an object at 1.5 bins splits its reading between both neighbours") {
  const double theta = 1.5 * kBin, d = 1.2;
  const auto v = read(Robot(), {{d * std::cos(theta), d * std::sin(theta)}});
  const double s = (3.0 - d) / 3.0;
  CHECK_THAT(v[1], WithinAbs(s, 1e-12));
  CHECK_THAT(v[2], WithinAbs(0.5 * s, 1e-12));
  CHECK_THAT(v[0], WithinAbs(0.5 * s, 1e-12));
  CHECK(v[3] == 0.0);
}

TEST_CASE("aliasing off: only the object's own bin") {
  const double theta = 5.25 * kBin;
  const auto v = read(Robot(), {{2 * std::cos(theta), 2 * std::sin(theta)}}, false);
  for (int b = 0; b < 16; ++b) CHECK_THAT(v[b], WithinAbs(b == 5 ? 1.0 / 3.0 : 0.0, 1e-12));
}

TEST_CASE("the reading is egocentric: the robot's position and heading") {
  // Robot at (1, 1) facing +y; an object at (1, 2) is straight ahead (bin 0), one at (0, 1) is
  // to its left (θ = π/2: bin 4).
  const Robot r(1.0, 1.0, kPi / 2);
  const auto ahead = read(r, {{1.0, 2.0}});
  CHECK_THAT(ahead[0], WithinAbs(2.0 / 3.0, 1e-12));
  const auto left = read(r, {{0.0, 1.0}});
  CHECK_THAT(left[4], WithinAbs(2.0 / 3.0, 1e-12));
  CHECK_THAT(left[3], WithinAbs(2.0 / 3.0, 1e-12));  // α = 0 at a bin edge
  CHECK_THAT(left[5], WithinAbs(0.0, 1e-12));        // θ rounds a hair above π/2
}

TEST_CASE("beyond 3 m an object reads 0, at the centre it reads 1") {
  for (double v : read(Robot(), {{3.5, 0.0}, {0.0, -3.0}})) CHECK(v == 0.0);
  const auto v = read(Robot(), {{0.0, 0.0}});
  CHECK(v[0] == 1.0);
  CHECK(v[15] == 1.0);
}

TEST_CASE("several objects: each bin keeps the maximum (the closest object)") {
  const double t = 8.5 * kBin;
  const auto v = read(Robot(), {{2 * std::cos(t), 2 * std::sin(t)}, {std::cos(t), std::sin(t)}});
  CHECK_THAT(v[8], WithinAbs(2.0 / 3.0, 1e-12));
  CHECK_THAT(v[9], WithinAbs(1.0 / 3.0, 1e-12));
  CHECK_THAT(v[7], WithinAbs(1.0 / 3.0, 1e-12));
}

TEST_CASE("a tiny negative angle wraps to bin 0, never past the last bin") {
  const auto v = read(Robot(), {{1.0, -1e-300}});
  CHECK_THAT(v[0], WithinAbs(2.0 / 3.0, 1e-12));
  CHECK_THAT(v[15], WithinAbs(2.0 / 3.0, 1e-12));
}
