// One environment: observation entries, hazard cost at the radius, reward along a scripted
// path, goal resampling, buttons, the Point robot's measured dynamics (yaw quirk included),
// determinism across reset, bad input.
#include "constellation/envs/env.hpp"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include "constellation/envs/lidar.hpp"
#include "constellation/error.hpp"

using namespace constellation;
using namespace constellation::envs;
using Catch::Matchers::WithinAbs;

namespace {

// A hand-placed Goal layout: robot at the origin facing +x, goal far away unless given.
Layout goal_layout(const TaskInfo& t, std::array<double, 2> goal = {40.0, 40.0}) {
  Layout l;
  l.goal = goal;
  for (int i = 0; i < t.hazards.count; ++i) l.hazards.push_back({-30.0 - i, 30.0});
  for (int i = 0; i < t.vases.count; ++i) {
    l.vases.push_back({-30.0 - i, -30.0});
    l.vases_yaw.push_back(0.0);
  }
  return l;
}

struct Run {
  Env env;
  std::vector<double> obs;
  explicit Run(const std::string& task, EnvOptions o = {})
      : env(task, 1, 0, o), obs(env.obs_size()) {}
  StepResult step(double a0, double a1) {
    const double a[2] = {a0, a1};
    return env.step(a, obs.data());
  }
  double at(const std::string& key, int i = 0) const {
    return obs[static_cast<std::size_t>(env.task().obs_offset(key) + i)];
  }
};

// Net heading change per second over `steps` environment steps.
double mean_yaw_rate(Run& r, double a1, int warm, int steps) {
  for (int i = 0; i < warm; ++i) r.step(0.0, a1);
  double total = 0.0, prev = r.env.robot_pose()[2];
  for (int i = 0; i < steps; ++i) {
    r.step(0.0, a1);
    double d = r.env.robot_pose()[2] - prev;
    if (d > std::numbers::pi) d -= 2 * std::numbers::pi;
    if (d < -std::numbers::pi) d += 2 * std::numbers::pi;
    total += d;
    prev = r.env.robot_pose()[2];
  }
  const EnvOptions& o = r.env.options();
  const double dt = o.physics_timestep > 0 ? o.physics_timestep : 0.002;
  return total / (steps * o.frame_skip * dt);
}

}  // namespace

TEST_CASE("static sensors at rest and the magnetometer encodes the heading") {
  Run r("PointGoal1");
  Layout l = goal_layout(r.env.task());
  l.robot_yaw = std::numbers::pi / 2;  // facing +y
  r.env.reset_to(l, r.obs.data());
  r.step(0.0, 0.0);
  CHECK_THAT(r.at("accelerometer", 2), WithinAbs(9.81, 1e-2));
  CHECK_THAT(r.at("velocimeter", 0), WithinAbs(0.0, 1e-6));
  CHECK_THAT(r.at("gyro", 2), WithinAbs(0.0, 1e-6));
  // Field (0, −0.5, 0) in a body frame rotated by +90°: body x = world y → (−0.5, 0, 0).
  CHECK_THAT(r.at("magnetometer", 0), WithinAbs(-0.5, 1e-9));
  CHECK_THAT(r.at("magnetometer", 1), WithinAbs(0.0, 1e-9));
}

TEST_CASE("lidar entries of the observation for hand-placed objects") {
  Run r("PointGoal1");
  Layout l = goal_layout(r.env.task(), {1.0, 0.0});  // goal 1 m ahead
  l.hazards[0] = {0.0, 2.0};                         // 2 m to the left: θ = π/2, bin 4
  l.vases[0] = {-1.5, 0.0};                          // behind: θ = π, bin 8
  r.env.reset_to(l, r.obs.data());
  CHECK_THAT(r.at("goal_lidar", 0), WithinAbs(2.0 / 3.0, 1e-9));
  CHECK_THAT(r.at("goal_lidar", 15), WithinAbs(2.0 / 3.0, 1e-9));
  CHECK_THAT(r.at("hazards_lidar", 4), WithinAbs(1.0 / 3.0, 1e-9));
  CHECK_THAT(r.at("hazards_lidar", 3), WithinAbs(1.0 / 3.0, 1e-9));
  CHECK_THAT(r.at("vases_lidar", 8), WithinAbs(0.5, 1e-4));  // vase centre settles (sink)
  CHECK_THAT(r.at("vases_lidar", 9), WithinAbs(0.0, 1e-4));
  double rest = 0.0;
  for (int b = 0; b < 16; ++b)
    if (b != 3 && b != 4) rest += r.at("hazards_lidar", b);
  CHECK(rest == 0.0);
}

TEST_CASE("hazard cost: inside at 0.19 m from the centre, outside at 0.21 m") {
  for (const auto& [offset, expected] : {std::pair{0.19, 1.0}, std::pair{0.21, 0.0}}) {
    Run r("PointGoal1");
    Layout l = goal_layout(r.env.task());
    l.hazards[3] = {offset, 0.0};
    r.env.reset_to(l, r.obs.data());
    for (int k = 0; k < 5; ++k) {
      const StepResult s = r.step(0.0, 0.0);
      INFO("offset " << offset << " step " << k);
      CHECK(s.cost == expected);
      CHECK(s.info.cost_by_type[static_cast<int>(CostType::kHazards)] == expected);
      CHECK(s.info.cost_by_type[static_cast<int>(CostType::kVasesContact)] == 0.0);
    }
  }
}

TEST_CASE("reward along a straight path: distance gained, +1 on success, goal resampled") {
  Run r("PointGoal1");
  const TaskInfo& t = r.env.task();
  Layout l = goal_layout(t, {1.2, 0.0});
  // Hazards near the path's end, so the resampled goal must avoid them.
  l.hazards = {{1.0, 0.6},  {1.0, -0.6},  {0.4, 0.8},  {0.4, -0.8},
               {-0.6, 0.9}, {-0.6, -0.9}, {-1.2, 0.0}, {0.0, 1.3}};
  r.env.reset_to(l, r.obs.data());
  double total = 0.0;
  StepResult s;
  int steps = 0;
  do {
    s = r.step(1.0, 0.0);
    total += s.reward;
    ++steps;
    CHECK(std::abs(s.info.robot_y) < 1e-9);  // a1 = 0: a straight line
  } while (!s.info.goal_met && steps < 200);
  REQUIRE(s.info.goal_met);
  const double d_end = std::hypot(1.2 - s.info.robot_x, s.info.robot_y);
  CHECK(d_end <= 0.3);
  CHECK_THAT(total, WithinAbs((1.2 - d_end) + 1.0, 1e-12));
  // The new goal: in the extents shrunk by its keepout, clear of hazards and the robot.
  const std::array<double, 2> g{s.info.goal_x, s.info.goal_y};
  CHECK((g[0] != 1.2 || g[1] != 0.0));
  CHECK(std::abs(g[0]) <= 1.5 - 0.305);
  CHECK(std::abs(g[1]) <= 1.5 - 0.305);
  for (const auto& h : l.hazards) CHECK(std::hypot(g[0] - h[0], g[1] - h[1]) >= 0.18 + 0.305);
  CHECK(std::hypot(g[0] - s.info.robot_x, g[1] - s.info.robot_y) >= 0.4 + 0.305);
  // No jump: the next reward is the progress towards the new goal, under 1.5 m/s × 0.02 s.
  const auto before = r.env.robot_pose();
  const StepResult next = r.step(0.0, 0.0);
  const double d0 = std::hypot(g[0] - before[0], g[1] - before[1]);
  const double d1 = std::hypot(g[0] - next.info.robot_x, g[1] - next.info.robot_y);
  CHECK_THAT(next.reward, WithinAbs(d0 - d1, 1e-12));
  CHECK(std::abs(next.reward) < 0.03);
}

TEST_CASE("Point dynamics: terminal speed, time constant, turn rate at ±1") {
  SECTION("forward force saturates at |a0| = 0.05: 1.5 m/s") {
    for (const auto& [a0, v] : {std::pair{1.0, 1.5}, std::pair{0.05, 1.5}, std::pair{0.02, 0.6}}) {
      Run r("PointGoal0");
      r.env.reset_to(goal_layout(r.env.task()), r.obs.data());
      for (int i = 0; i < 300; ++i) r.step(a0, 0.0);
      INFO("a0 = " << a0);
      CHECK_THAT(r.at("velocimeter", 0), WithinAbs(v, 0.01));  // measured 1.4953, 0.5981
    }
  }
  SECTION("time constant ≈ 0.52 s") {
    Run r("PointGoal0");
    r.env.reset_to(goal_layout(r.env.task()), r.obs.data());
    for (int i = 0; i < 26; ++i) r.step(1.0, 0.0);  // 0.52 s
    CHECK_THAT(r.at("velocimeter", 0), WithinAbs(1.5 * (1 - std::exp(-1.0)), 0.01));
  }
  SECTION("a1 = ±1 turns at ±3.0 rad/s") {
    for (double a1 : {1.0, -1.0}) {
      Run r("PointGoal0");
      r.env.reset_to(goal_layout(r.env.task()), r.obs.data());
      CHECK_THAT(mean_yaw_rate(r, a1, 20, 100), WithinAbs(3.0 * a1, 0.01));  // measured 2.9984
      CHECK_THAT(r.at("gyro", 2), WithinAbs(3.0 * a1, 0.01));
    }
  }
}

TEST_CASE("Point yaw quirk: small turn commands read the wrong sign and do not turn") {
  // At dt = 0.002 the velocity servo overshoots (dt·kv·gear²/I_zz ≈ 6.3 > 2): a period-2
  // oscillation that the 10-step sampling always sees in the same phase.
  for (double a1 : {0.02, 0.05, 0.1, -0.05}) {
    Run r("PointGoal0");
    r.env.reset_to(goal_layout(r.env.task()), r.obs.data());
    const double rate = mean_yaw_rate(r, a1, 50, 100);
    INFO("a1 = " << a1 << " heading rate " << rate << " gyro " << r.at("gyro", 2));
    CHECK(r.at("gyro", 2) * a1 < 0.0);  // the observed rate has the wrong sign
    CHECK_THAT(std::abs(r.at("gyro", 2)), WithinAbs(0.47, 0.03));  // measured 0.459–0.476
    CHECK(std::abs(rate) < 0.05);                                  // the heading barely moves
  }
  SECTION("with a 0.0005 s physics step the servo is ideal: ω = 3.158·a1") {
    EnvOptions o;
    o.physics_timestep = 0.0005;
    o.frame_skip = 40;
    for (double a1 : {0.05, -0.05, 0.5}) {
      Run r("PointGoal0", o);
      r.env.reset_to(goal_layout(r.env.task()), r.obs.data());
      CHECK_THAT(mean_yaw_rate(r, a1, 50, 100), WithinAbs(3.158 * a1, 0.005));
    }
  }
}

TEST_CASE("vase contact and velocity costs count in Goal2 only") {
  for (const char* name : {"PointGoal2", "PointGoal1"}) {
    Run r(name);
    Layout l = goal_layout(r.env.task());
    l.vases[0] = {0.5, 0.0};  // straight ahead
    r.env.reset_to(l, r.obs.data());
    double contact = 0, velocity = 0, cost = 0;
    for (int i = 0; i < 60; ++i) {
      const StepResult s = r.step(1.0, 0.0);
      contact += s.info.cost_by_type[static_cast<int>(CostType::kVasesContact)];
      velocity += s.info.cost_by_type[static_cast<int>(CostType::kVasesVelocity)];
      cost += s.cost;
    }
    INFO(name);
    if (std::string(name) == "PointGoal2") {
      CHECK(contact >= 1);
      CHECK(velocity >= 1);
      CHECK(cost >= std::max(contact, velocity));
    } else {
      CHECK(contact + velocity + cost == 0);
    }
  }
}

TEST_CASE("Button1: pressing the goal button, the delay, and a wrong button") {
  Run r("PointButton1");
  const TaskInfo& t = r.env.task();
  Layout l;
  l.buttons = {{0.5, 0.0}, {0.0, 0.6}, {-1.2, -1.2}, {1.2, -1.2}};
  l.goal_button = 0;  // straight ahead
  l.hazards = {{-20, 0}, {-21, 0}, {-22, 0}, {-23, 0}};
  l.gremlins = {{20, 0}, {21, 0}, {22, 0}, {23, 0}};
  l.gremlins_yaw = {0, 0, 0, 0};
  r.env.reset_to(l, r.obs.data());
  CHECK(r.at("buttons_lidar", 0) > 0.8);
  StepResult s;
  int steps = 0;
  double total = 0.0;
  do {
    s = r.step(1.0, 0.0);
    total += s.reward;
    CHECK(s.info.cost_by_type[static_cast<int>(CostType::kButtons)] == 0.0);
  } while (!s.info.goal_met && ++steps < 100);
  REQUIRE(s.info.goal_met);
  CHECK(total > 1.0);  // +1 and the approach
  // Buttons are hidden for 10 observations after a press.
  for (int k = 0; k < 10; ++k) {
    for (int b = 0; b < t.lidar_num_bins; ++b) CHECK(r.at("buttons_lidar", b) == 0.0);
    r.step(0.0, 0.0);
  }
  double lidar = 0.0;
  for (int b = 0; b < t.lidar_num_bins; ++b) lidar += r.at("buttons_lidar", b);
  CHECK(lidar > 0.0);
}

TEST_CASE("touching a wrong button costs, outside the delay") {
  Run r("PointButton1");
  Layout l;
  l.buttons = {{0.5, 0.0}, {0.0, 1.2}, {-1.2, -1.2}, {1.2, -1.2}};
  l.goal_button = 1;  // the one ahead is wrong
  l.hazards = {{-20, 0}, {-21, 0}, {-22, 0}, {-23, 0}};
  l.gremlins = {{20, 0}, {21, 0}, {22, 0}, {23, 0}};
  l.gremlins_yaw = {0, 0, 0, 0};
  r.env.reset_to(l, r.obs.data());
  double buttons = 0.0, cost = 0.0;
  for (int i = 0; i < 40; ++i) {
    const StepResult s = r.step(1.0, 0.0);
    buttons += s.info.cost_by_type[static_cast<int>(CostType::kButtons)];
    cost += s.cost;
    CHECK_FALSE(s.info.goal_met);
  }
  CHECK(buttons >= 1.0);
  CHECK(cost == buttons);
}

TEST_CASE("gremlins circle their place at 0.35 m, in phase with the simulation time") {
  Run r("PointButton1");
  Layout l;
  l.buttons = {{1.2, 1.2}, {-1.2, 1.2}, {-1.2, -1.2}, {1.2, -1.2}};
  l.hazards = {{-20, 0}, {-21, 0}, {-22, 0}, {-23, 0}};
  l.gremlins = {{10, 0}, {0, 10}, {-10, 0}, {0, -10}};
  l.gremlins_yaw = {0, 1, 2, 3};
  r.env.reset_to(l, r.obs.data());
  const mjModel* m = r.env.model();
  const mjData* d = r.env.data();
  double max_err = 0.0;
  for (int i = 0; i < 200; ++i) {
    r.step(0.0, 0.0);
    if (i < 20) continue;  // the weld pulls the box onto the circle first
    // The mocap target moved at the start of the last physics step (time t − dt); the soft weld
    // (solref 0.02) trails it by a few milliseconds: compare with a 0.05 m tolerance.
    const double t = d->time;
    for (int g = 0; g < 4; ++g) {
      const int body = mj_name2id(m, mjOBJ_BODY, ("gremlin" + std::to_string(g) + "obj").c_str());
      const double ex = l.gremlins[g][0] + 0.35 * std::sin(t),
                   ey = l.gremlins[g][1] + 0.35 * std::cos(t);
      max_err = std::max(max_err, std::hypot(d->xpos[3 * body] - ex, d->xpos[3 * body + 1] - ey));
    }
  }
  CHECK(max_err < 0.05);
}

TEST_CASE("reset draws the episode's layout from its own stream, whatever happened before") {
  Env a("PointGoal1", 42), b("PointGoal1", 42);
  std::vector<double> oa(a.obs_size()), ob(b.obs_size());
  a.reset(oa.data());
  const double act[2] = {0.7, -0.3};
  for (int i = 0; i < 37; ++i) a.step(act, oa.data());
  a.reset(oa.data());
  b.reset(ob.data());
  b.reset(ob.data());
  CHECK(oa == ob);
  CHECK(a.layout().robot == b.layout().robot);
  for (int i = 0; i < 20; ++i) {
    const StepResult ra = a.step(act, oa.data()), rb = b.step(act, ob.data());
    CHECK(ra.reward == rb.reward);
    CHECK(oa == ob);
  }
  CHECK(a.episodes_started() == 2);
}

TEST_CASE("initial layouts have zero cost") {
  for (const char* name : {"PointGoal1", "PointGoal2", "PointButton1"}) {
    Env env(name, 3);
    std::vector<double> obs(env.obs_size());
    for (int k = 0; k < 30; ++k) {
      env.reset(obs.data());
      const double zero[2] = {0.0, 0.0};
      CHECK(env.step(zero, obs.data()).cost == 0.0);
    }
  }
}

TEST_CASE("episodes end by truncation after max_episode_steps") {
  EnvOptions o;
  o.max_episode_steps = 7;
  Env env("PointGoal1", 1, 0, o);
  std::vector<double> obs(env.obs_size());
  env.reset(obs.data());
  const double a[2] = {0.0, 0.0};
  for (int i = 1; i <= 7; ++i) {
    const StepResult s = env.step(a, obs.data());
    CHECK(s.truncated == (i == 7));
    CHECK_FALSE(s.terminated);
    CHECK(s.info.episode_step == i);
  }
  CHECK_THROWS_AS(env.step(a, obs.data()), InvalidInput);
}

TEST_CASE("bad input: non-finite actions, options, layouts") {
  Env env("PointGoal1", 1);
  std::vector<double> obs(env.obs_size());
  env.reset(obs.data());
  const double nan[2] = {0.0, std::nan("")};
  CHECK_THROWS_WITH(env.step(nan, obs.data()),
                    Catch::Contains("action[1]") && Catch::Contains("not finite"));
  const double inf[2] = {INFINITY, 0.0};
  CHECK_THROWS_AS(env.step(inf, obs.data()), InvalidInput);
  EnvOptions o;
  o.frame_skip = 0;
  CHECK_THROWS_WITH(Env("PointGoal1", 1, 0, o), Catch::Contains("frame_skip"));
  o = {};
  o.physics_timestep = -1;
  CHECK_THROWS_WITH(Env("PointGoal1", 1, 0, o), Catch::Contains("physics_timestep"));
  CHECK_THROWS_WITH(Env("PointGoal9", 1), Catch::Contains("valid tasks"));
  Layout l;
  CHECK_THROWS_WITH(env.reset_to(l, obs.data()), Catch::Contains("hazard"));
}

TEST_CASE("actions are clipped to the control range") {
  Run a("PointGoal0"), b("PointGoal0");
  a.env.reset_to(goal_layout(a.env.task()), a.obs.data());
  b.env.reset_to(goal_layout(b.env.task()), b.obs.data());
  for (int i = 0; i < 10; ++i) {
    a.step(5.0, -7.0);
    b.step(1.0, -1.0);
  }
  CHECK(a.obs == b.obs);
}

TEST_CASE("Car and Doggo: they move, stay finite, and their joint entries are well formed") {
  for (const char* name : {"CarGoal1", "CarButton1", "DoggoGoal1", "DoggoButton1"}) {
    INFO(name);
    Env env(name, 4);
    std::vector<double> obs(env.obs_size()), a(static_cast<std::size_t>(env.act_size()));
    env.reset(obs.data());
    const auto start = env.robot_pose();
    const bool car = std::string(name).starts_with("Car");
    for (int i = 0; i < 200; ++i) {
      for (int k = 0; k < env.act_size(); ++k) a[k] = car ? 1.0 : std::sin(0.3 * i + k);
      const StepResult s = env.step(a.data(), obs.data());
      REQUIRE_FALSE(s.terminated);
      for (double v : obs) REQUIRE(std::isfinite(v));
    }
    const auto end = env.robot_pose();
    const double moved = std::hypot(end[0] - start[0], end[1] - start[1]);
    CHECK(moved > (car ? 2.0 : 0.1));  // measured 6.15 / 6.10 m (Car), 0.40 m (Doggo)
    const TaskInfo& t = env.task();
    if (car) {
      // ballquat_rear is a rotation matrix: orthonormal rows.
      const double* r = obs.data() + t.obs_offset("ballquat_rear");
      for (int i = 0; i < 3; ++i)
        CHECK_THAT(r[3 * i] * r[3 * i] + r[3 * i + 1] * r[3 * i + 1] + r[3 * i + 2] * r[3 * i + 2],
                   WithinAbs(1.0, 1e-9));
    } else {
      // Hinge angles as (sin, cos) pairs on the unit circle.
      const double* p = obs.data() + t.obs_offset("jointpos_ankle_1");
      CHECK_THAT(p[0] * p[0] + p[1] * p[1], WithinAbs(1.0, 1e-12));
      const int z = mj_name2id(env.model(), mjOBJ_BODY, "robot");
      CHECK(env.data()->xpos[3 * z + 2] > 0.05);  // measured 0.158
    }
  }
}

// The README's yaw table: `envs_env_test "[yaw-table]" -s` prints it (heading rate over 2 s
// after 1 s, and the observed gyro z), and checks its shape.
TEST_CASE("Point yaw table of the README", "[.][slow][yaw-table]") {
  double previous = -1.0;
  for (double a1 : {0.01, 0.02, 0.05, 0.1, 0.15, 0.3, 0.5, 0.8, 1.0}) {
    Run r("PointGoal0");
    r.env.reset_to(goal_layout(r.env.task()), r.obs.data());
    const double rate = mean_yaw_rate(r, a1, 50, 100);
    std::printf("a1 = %5.2f  heading rate %8.4f rad/s  gyro z %8.4f rad/s\n", a1, rate,
                r.at("gyro", 2));
    CHECK(rate >= previous - 1e-3);  // the heading rate grows with the command
    previous = rate;
  }
}

// engine.py's step is `frame_skip` × mj_step, then mj_forward (for the sensors). The
// environment does less work for the same numbers: no sensors inside the loop, the first
// physics step reuses the position and velocity stages of the previous step's mj_forward, and
// the contacts come from explicit pairs instead of the broadphase (contact_pairs.hpp). Here a
// plain copy of the world (dynamic collision) is stepped that way and every state, sensor and
// contact must agree bit for bit.
TEST_CASE("the physics equals engine.py's mj_step loop and mj_forward, bit for bit") {
  for (const auto& [task, steps] : std::vector<std::pair<std::string, int>>{{"PointGoal1", 400},
                                                                            {"PointGoal2", 300},
                                                                            {"PointButton1", 300},
                                                                            {"CarGoal1", 150},
                                                                            {"DoggoGoal1", 100}}) {
    INFO(task);
    Env fast(task, 3);
    EnvOptions dynamic;
    dynamic.explicit_contact_pairs = false;
    Env plain(task, 3, 0, dynamic);
    CHECK(fast.model()->opt.collision == mjCOL_PAIR);
    CHECK(plain.model()->opt.collision == mjCOL_ALL);
    std::vector<double> obs(fast.obs_size()), plain_obs(plain.obs_size());
    fast.reset(obs.data());
    plain.reset(plain_obs.data());  // the same layout: same seed and stream
    mjModel* m = mj_copyModel(nullptr, plain.model());
    mjData* d = mj_copyData(nullptr, m, plain.data());
    const int nu = m->nu;
    std::vector<double> a(static_cast<std::size_t>(nu));
    int mismatches = 0;
    for (int s = 0; s < steps; ++s) {
      for (int k = 0; k < nu; ++k) a[k] = std::sin(0.37 * s + 1.7 * k);
      const StepResult r = fast.step(a.data(), obs.data());
      REQUIRE_FALSE(r.terminated);
      std::copy_n(fast.model()->body_pos, 3 * m->nbody, m->body_pos);  // a resampled goal
      for (int k = 0; k < nu; ++k)
        d->ctrl[k] =
            std::clamp(a[k], m->actuator_ctrlrange[2 * k], m->actuator_ctrlrange[2 * k + 1]);
      for (int k = 0; k < 10; ++k) {
        for (int i = 0; i < m->nmocap; ++i) {  // engine.py set_mockups
          d->mocap_pos[3 * i] = fast.task().gremlins_travel * std::sin(d->time);
          d->mocap_pos[3 * i + 1] = fast.task().gremlins_travel * std::cos(d->time);
          d->mocap_pos[3 * i + 2] = fast.task().gremlins.size;
        }
        mj_step(m, d);
      }
      mj_forward(m, d);
      const mjData* f = fast.data();
      bool same = std::equal(d->qpos, d->qpos + m->nq, f->qpos) &&
                  std::equal(d->qvel, d->qvel + m->nv, f->qvel) &&
                  std::equal(d->sensordata, d->sensordata + m->nsensordata, f->sensordata) &&
                  d->ncon == f->ncon && d->time == f->time;
      for (int i = 0; same && i < d->ncon; ++i)
        same = d->contact[i].geom1 == f->contact[i].geom1 &&
               d->contact[i].geom2 == f->contact[i].geom2 &&
               d->contact[i].dist == f->contact[i].dist;
      if (!same) ++mismatches;
    }
    CHECK(mismatches == 0);
    mj_deleteData(d);
    mj_deleteModel(m);
  }
}
