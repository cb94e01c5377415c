// One Safety Gym environment on MuJoCo (Todorov et al. 2012; Debian's libmujoco-dev 2.2.2).
//
// World. The MJCF is assembled once per Env from the original robot model
// (datasets/safety-gym/<robot>.xml) plus the task's objects: hazards and the goal as
// non-colliding cylinders (contype = conaffinity = 0), vases as free boxes, buttons as fixed
// spheres (engine.py builds them as spheres), gremlins as free boxes welded to mocap bodies. Safety
// Gym rebuilds the world from XML at every reset with the objects at their new positions; here the
// model is compiled once and each reset moves the bodies (body_pos/body_quat of fixed bodies, qpos0
// of free bodies, the robot's base pose) and then calls mj_resetData: the same model structure with
// the same numbers, hence the same physics.
//
// Physics (docs/design.md §8). One step: clip the action to the control range, `frame_skip`
// physics steps (10) of the robot model's own timestep (Point 0.002 s), forward kinematics,
// reward, cost, goal check (+1 and a new goal), step counter, observation. The Point robot's yaw
// velocity servo is unstable at dt = 0.002 s (dt·kv·gear²/I_zz ≈ 6.3): small turn commands
// 0.02 ≤ |a₁| ≤ 0.1 spin the wrong way (≈ ∓0.45 rad/s). That is the benchmark's physics and is
// kept; EnvOptions::physics_timestep can select a smaller step for experiments.
//
// Reward: (d_prev − d_now) + 1 on the step the goal is met, clipped to ±10; d is the XY
// distance from the robot body to the goal. Cost: the per-type indicators of CostType, and the
// step cost = 1 if any constrained type is positive (Safety Gym's constrain_indicator).
//
// Example:
//   Env env("PointGoal1", /*seed=*/7);
//   std::vector<double> obs(env.obs_size());
//   env.reset(obs.data());
//   double a[2] = {0.05, 0.0};
//   StepResult r = env.step(a, obs.data());
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "constellation/envs/layout.hpp"
#include "constellation/envs/task.hpp"

struct mjModel_;  // MuJoCo's model and data (<mujoco/mujoco.h>), for tests and tools
struct mjData_;

namespace constellation::envs {

struct EnvOptions {
  // Physics step in seconds; 0 = the robot model's own (Point 0.002 s, Car 0.004 s, Doggo 0.01 s:
  // the benchmark). A positive value overrides it (e.g. 0.0005 makes the Point yaw servo stable).
  double physics_timestep = 0.0;
  int frame_skip = 10;           // physics steps per environment step
  int max_episode_steps = 1000;  // truncation after this many steps
  // List the world's contact pairs and skip MuJoCo's broadphase (contact_pairs.hpp): the same
  // contacts, bit-identical trajectories, ~10 % faster on PointGoal1. False: dynamic collision.
  bool explicit_contact_pairs = true;
  // Throws InvalidInput naming the field.
  void validate() const;
};

// Per-step information (Safety Gym's info dict).
struct StepInfo {
  std::array<double, kNumCostTypes> cost_by_type{};  // indicators, see CostType
  bool goal_met = false;  // the goal was reached on this step (reward includes +1)
  double robot_x = 0.0;   // robot body position after the step (m)
  double robot_y = 0.0;
  double robot_yaw = 0.0;  // heading (rad) of the robot's body x axis
  double goal_x = 0.0;     // current goal position (after any resampling on this step)
  double goal_y = 0.0;
  int episode_step = 0;  // steps taken in this episode, 1..max_episode_steps
};

struct StepResult {
  double reward = 0.0;
  double cost = 0.0;        // 0 or 1
  bool terminated = false;  // a MuJoCo warning/instability, or no new goal could be placed
  bool truncated = false;   // episode_step reached max_episode_steps
  StepInfo info;
};

class Env;

// The state one environment step reads and writes: MuJoCo's mjData (positions, velocities,
// actuator and warm-start state, time), the layout with the current goal, the goal stream, the
// reward's last distance, the button timer and the step counter. For branching from a state
// (which actions from here avoid the cost): Env::restore(s) followed by step(a) is
// bit-identical to step(a) from the state Env::snapshot() saw. Valid only for the Env that took
// it; move-only.
class EnvSnapshot {
 public:
  EnvSnapshot(EnvSnapshot&&) noexcept;
  EnvSnapshot& operator=(EnvSnapshot&&) noexcept;
  ~EnvSnapshot();

 private:
  friend class Env;
  struct State;
  explicit EnvSnapshot(std::unique_ptr<State> s);
  std::unique_ptr<State> state_;
};

class Env {
 public:
  // `seed` and `stream` select the layout stream: episode k's layout comes from
  // RandomStream(seed, derive_stream(kEnvironment, stream, k)), k = 0, 1, … counted by reset().
  Env(const std::string& task, std::uint64_t seed, std::uint64_t stream = 0,
      EnvOptions options = {});
  ~Env();
  Env(Env&&) noexcept;
  Env& operator=(Env&&) noexcept;
  Env(const Env&) = delete;
  Env& operator=(const Env&) = delete;

  const TaskInfo& task() const;
  const EnvOptions& options() const;
  int obs_size() const;
  int act_size() const;

  // Draws the next seeded layout, resets the physics, writes the first observation.
  void reset(double* obs);
  // Resets to a given layout (tests, replays); does not advance the episode counter.
  void reset_to(const Layout& layout, double* obs);
  // One environment step; `action` has act_size entries (finite, clipped to the control
  // range). Throws InvalidInput on a non-finite entry. Stepping after terminated/truncated
  // without reset() throws InvalidInput.
  StepResult step(const double* action, double* obs);

  // Saves the current state; restore() returns to it (see EnvSnapshot). restore() throws
  // InvalidInput for a snapshot taken by another Env.
  EnvSnapshot snapshot() const;
  void restore(const EnvSnapshot& snapshot);

  // The current layout (goal moves on success), episode counter, simulation time.
  const Layout& layout() const;
  std::uint64_t episodes_started() const;
  double sim_time() const;
  // Robot body XY position and heading now.
  std::array<double, 3> robot_pose() const;
  // The MJCF text of the world at the current layout (world_mjcf): what Safety Gym would
  // compile for it.
  const std::string& mjcf() const;
  // This environment's MuJoCo model (its own copy, objects moved to the layout) and data.
  const mjModel_* model() const;
  const mjData_* data() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace constellation::envs
