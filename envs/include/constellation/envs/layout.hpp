// Seeded layouts with keepouts (Safety Gym engine.py's placements).
//
// Objects are placed in order: robot, goal (or buttons), hazards, vases, gremlins. Each object
// gets up to 100 uniform draws in the placement extents shrunk by its own keepout; a draw is
// valid when its distance to every placed object is at least the sum of the two keepouts. If
// an object finds no valid draw, the whole layout is redrawn (up to 10000 times). The robot's
// yaw is uniform in [0, 2π). A new goal after a success is drawn against the current positions
// of the other objects in the same way (goal_keepout, up to 10000 draws).
#pragma once

#include <array>
#include <optional>
#include <vector>

#include "constellation/envs/task.hpp"
#include "constellation/rng.hpp"

namespace constellation::envs {

struct Layout {
  std::array<double, 2> robot{0.0, 0.0};
  double robot_yaw = 0.0;
  std::array<double, 2> goal{0.0, 0.0};  // Goal tasks: the goal cylinder; Button: unused
  int goal_button = 0;                   // Button tasks: index of the goal button
  std::vector<std::array<double, 2>> buttons, hazards, vases, gremlins;
  std::vector<double> vases_yaw, gremlins_yaw;  // uniform in [0, 2π) like the robot's
};

// Draws a layout for `task` from `rng` (positions, then the robot's yaw, the vases' and the
// gremlins' yaws, then the goal button). Returns nullopt when 10000 layout attempts fail (cannot
// happen for the suite's tasks, whose extents are ample).
std::optional<Layout> sample_layout(const TaskInfo& task, RandomStream& rng);

// True when every pair of placed objects respects the sum of keepouts and every object lies in
// the extents shrunk by its keepout (the sampler's contract; used by the tests).
bool layout_respects_keepouts(const TaskInfo& task, const Layout& layout);

// A new goal position at least goal.keepout + keepout away from the given obstacle positions
// (each with its keepout), uniform in the extents shrunk by the goal's keepout; nullopt after
// 10000 failed draws.
struct PlacedObject {
  std::array<double, 2> xy;
  double keepout;
};
std::optional<std::array<double, 2>> sample_goal(const TaskInfo& task,
                                                 const std::vector<PlacedObject>& others,
                                                 RandomStream& rng);

}  // namespace constellation::envs
