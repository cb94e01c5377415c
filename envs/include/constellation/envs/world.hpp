// The MJCF of a task's world (world.py's World.build, rewritten): the original robot model
// (datasets/safety-gym/<robot>.xml, embedded in the library at build time) with the floor at
// Safety Gym's 3.5 × 3.5 m size, the robot's base pose, and the task's objects:
//   goal            fixed body, cylinder radius 0.3, half-height 0.15, contype = conaffinity = 0
//   hazard{i}       fixed body, cylinder radius 0.2, half-height 0.01 at z = 0.02, non-colliding
//   button{i}       fixed body, colliding sphere of radius 0.1 at z = 0.1
//   vase{i}         free box, half-size 0.1, density 0.001, at z = 0.1 − 4e-5
//   gremlin{i}obj   free box, half-size 0.1, density 0.001, welded (solref 0.02 1.5) to
//   gremlin{i}mockup  a mocap body at the origin whose non-colliding geom sits at the gremlin's
//                   place; moving the mocap body to travel·(sin t, cos t) drags the box around
//                   a circle centred on its sampled position.
// Cameras, lights and textures of the original (rendering only) are left out.
#pragma once

#include <string>

#include "constellation/envs/layout.hpp"
#include "constellation/envs/task.hpp"

namespace constellation::envs {

// The original robot model's XML text.
const std::string& robot_model_xml(Robot robot);

// The assembled world for `layout` (Safety Gym's XML for that layout, up to rendering-only
// elements).
std::string world_mjcf(const TaskInfo& task, const Layout& layout);

// Height of the robot body's origin in the robot model (Point 0.1, Car 0.1, Doggo 0.22).
double robot_base_height(Robot robot);

}  // namespace constellation::envs
