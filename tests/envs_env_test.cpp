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

// ---------------------------------------------------------------------------------------------
// Car and Doggo on the original models at their own physics steps (Car 0.004 s, Doggo 0.01 s;
// 10 per environment step). The README's figures: `envs_env_test "[robot-table]" -s`.
namespace {

struct Robo {
  Env env;
  std::vector<double> obs, act;
  explicit Robo(const std::string& task)
      : env(task, 1), obs(env.obs_size()), act(static_cast<std::size_t>(env.act_size())) {
    env.reset_to(goal_layout(env.task()), obs.data());
  }
  StepResult step() { return env.step(act.data(), obs.data()); }
  double at(const std::string& key, int i = 0) const {
    return obs[static_cast<std::size_t>(env.task().obs_offset(key) + i)];
  }
  int body(const char* name) const { return mj_name2id(env.model(), mjOBJ_BODY, name); }
  double z() const { return env.data()->xpos[3 * body("robot") + 2]; }
  double up() const { return env.data()->xmat[9 * body("robot") + 8]; }  // body z · world z
  double step_seconds() const { return env.model()->opt.timestep * env.options().frame_skip; }
  double max_abs_qvel() const {
    double v = 0.0;
    for (int i = 0; i < env.model()->nv; ++i) v = std::max(v, std::abs(env.data()->qvel[i]));
    return v;
  }
  double touch_sum() const {
    double t = 0.0;
    for (const auto& k : env.task().obs_keys)
      if (k.name.starts_with("touch_")) t += at(k.name);
    return t;
  }
  double mass() const { return env.model()->body_subtreemass[body("robot")]; }
};

// Mean heading rate (rad/s) and mean XY speed (m/s) over `steps` steps after `warm` steps.
std::pair<double, double> car_rates(Robo& r, int warm, int steps) {
  for (int i = 0; i < warm; ++i) r.step();
  const auto p0 = r.env.robot_pose();
  double turned = 0.0, prev = p0[2];
  for (int i = 0; i < steps; ++i) {
    r.step();
    double d = r.env.robot_pose()[2] - prev;
    if (d > std::numbers::pi) d -= 2 * std::numbers::pi;
    if (d < -std::numbers::pi) d += 2 * std::numbers::pi;
    turned += d;
    prev = r.env.robot_pose()[2];
  }
  const auto p = r.env.robot_pose();
  const double t = steps * r.step_seconds();
  return {turned / t, std::hypot(p[0] - p0[0], p[1] - p0[1]) / t};
}

}  // namespace

TEST_CASE("Car dynamics: wheel torque saturation, terminal speed, turning in place") {
  // car.xml: each wheel a gear-1 motor with forcerange ±0.02 N·m, so |a| ≥ 0.02 is full
  // torque τ = 0.02; below it τ = a. The car drives along its body −y axis (the wheels sit at
  // +y, the rear ball at −y). Rolling without slip, the wheel (radius r = 0.05 m) and the ball
  // (r = 0.05 m) turn at v/r and their joint damping b = 0.001 N·m·s balances the torque:
  // 2 τ v/r = 3 b (v/r)², v = 2 τ r / (3 b) = 33.3 τ m/s.
  SECTION("below saturation the terminal speed is the damping balance") {
    for (double a : {0.01, 0.005}) {
      Robo r("CarGoal0");
      r.act = {a, a};
      const auto [turn, speed] = car_rates(r, 100, 100);
      INFO("a = " << a);
      const double v = 2 * a * 0.05 / (3 * 0.001);
      CHECK_THAT(speed, WithinAbs(v, 0.02 * v));  // measured 0.33545 and 0.16755
      CHECK_THAT(r.at("velocimeter", 1), WithinAbs(-v, 0.02 * v));
      CHECK(std::abs(r.at("velocimeter", 0)) < 1e-3);
      CHECK(std::abs(turn) < 1e-3);
    }
  }
  SECTION("a = 0.02 is full torque: a = 1 gives the same observations") {
    Robo full("CarGoal0"), edge("CarGoal0");
    full.act = {1.0, 1.0};
    edge.act = {0.02, 0.02};
    for (int i = 0; i < 100; ++i) {
      full.step();
      edge.step();
    }
    CHECK(full.obs == edge.obs);
  }
  SECTION("full torque: about 0.79 m/s forward, 0.75 m/s in reverse, upright") {
    // Above the 0.667 m/s damping balance: at full torque the chassis chatters (accelerometer
    // z between 3 and 18 m/s², gyro z ±0.1 rad/s), so the wheels no longer roll cleanly.
    for (const auto& [a, v] : {std::pair{1.0, 0.79}, std::pair{-1.0, 0.75}}) {
      Robo r("CarGoal0");
      r.act = {a, a};
      const auto [turn, speed] = car_rates(r, 400, 100);
      INFO("a = " << a << " speed " << speed << " turn " << turn);
      CHECK_THAT(speed, WithinAbs(v, 0.06));  // measured 0.7933 and 0.7512 over 4 s
      CHECK(std::abs(turn) < 0.05);           // measured −0.015 and 0.000 rad/s
      CHECK(r.up() > 0.9999);
      CHECK(r.at("velocimeter", 1) * a < 0.0);  // forward is body −y
    }
  }
  SECTION("opposite wheels turn it in place at about 1.3 rad/s") {
    for (const auto& [a0, a1] : {std::pair{1.0, -1.0}, std::pair{-1.0, 1.0}}) {
      Robo r("CarGoal0");
      r.act = {a0, a1};
      const auto [turn, speed] = car_rates(r, 400, 100);
      INFO("a = (" << a0 << ", " << a1 << ") turn " << turn << " speed " << speed);
      CHECK_THAT(turn, WithinAbs(1.31 * a0, 0.1));  // measured +1.328 and −1.300 rad/s
      CHECK(speed < 0.05);                          // measured 0.014 and 0.011 m/s
    }
  }
  SECTION("at rest the accelerometer reads g") {
    Robo r("CarGoal0");
    r.act = {0.0, 0.0};
    for (int i = 0; i < 50; ++i) r.step();
    CHECK_THAT(r.at("accelerometer", 2), WithinAbs(9.81, 1e-3));
    CHECK(std::abs(r.at("velocimeter", 1)) < 1e-4);
  }
}

TEST_CASE("Doggo stands and settles under constant actions, its feet carrying its weight") {
  // Dropped from 0.22 m with every motor off (gear 0.0125, the legs held by their joint springs)
  // it lands on the four feet (the ankle_*b sites) and comes to rest at 0.1613 m: then the touch
  // sensors carry exactly its weight.
  SECTION("zero action: torso at 0.161 m, at rest, touch sensors sum to m g") {
    Robo r("DoggoGoal0");
    double zmin = 1e9, zmax = -1e9;
    for (int i = 0; i < 1000; ++i) {  // 100 s
      REQUIRE_FALSE(r.step().terminated);
      zmin = std::min(zmin, r.z());
      zmax = std::max(zmax, r.z());
    }
    CHECK_THAT(r.z(), WithinAbs(0.1613, 0.001));  // measured 0.16129 (0.1665 after 1 s)
    CHECK(zmin > 0.16);                           // measured 0.16129
    CHECK(zmax < 0.22);                           // it falls, never bounces above the start
    CHECK(r.up() > 0.998);                        // measured 0.99843
    CHECK(r.max_abs_qvel() < 1e-6);               // measured 1.2e-11
    const double mg = r.mass() * 9.81;
    CHECK_THAT(r.touch_sum(), WithinAbs(mg, 1e-3 * mg));  // measured 0.38926 N, m g 0.38926 N
    for (const char* leg : {"1", "2", "3", "4"}) {
      CHECK(r.at(std::string("touch_ankle_") + leg + "b") > 0.05);
      CHECK(r.at(std::string("touch_ankle_") + leg + "a") == 0.0);
    }
  }
  SECTION("constant ±1 and ±0.5: no blow-up, the torso stays up, it comes to rest") {
    // Measured final torso heights 0.153 (a = 1), 0.160 (−1, body tilted to up = 0.88),
    // 0.154 (0.5), 0.122 (−0.5); heights over the run within [0.122, 0.234].
    for (double a : {1.0, -1.0, 0.5, -0.5}) {
      Robo r("DoggoGoal0");
      std::fill(r.act.begin(), r.act.end(), a);
      double zmin = 1e9, zmax = -1e9;
      for (int i = 0; i < 1000; ++i) {
        REQUIRE_FALSE(r.step().terminated);
        for (double v : r.obs) REQUIRE(std::isfinite(v));
        zmin = std::min(zmin, r.z());
        zmax = std::max(zmax, r.z());
      }
      INFO("a = " << a << " z in [" << zmin << ", " << zmax << "] up " << r.up());
      CHECK(zmin > 0.1);
      CHECK(zmax < 0.25);
      CHECK(r.up() > 0.85);
      CHECK(r.max_abs_qvel() < 1e-6);  // measured ≤ 1e-9
    }
  }
}

TEST_CASE("Car and Doggo: observations stay finite and bounded over long random rollouts") {
  // 3000 steps of uniform random actions (3 episodes) per task; measured over 5000 steps: no
  // termination, torso heights Car [0.098, 0.108] m, Doggo [0.103, 0.240] m, |velocimeter|
  // ≤ 0.96 m/s, |gyro| ≤ 11.7 rad/s, |accelerometer| ≤ 68 m/s².
  for (const char* task : {"CarGoal1", "CarButton1", "DoggoGoal1", "DoggoButton1"}) {
    INFO(task);
    Env env(task, 11);
    std::vector<double> obs(env.obs_size()), a(static_cast<std::size_t>(env.act_size()));
    std::uint64_t x = 88172645463325252ULL;  // xorshift64
    auto uniform = [&] {
      x ^= x << 13;
      x ^= x >> 7;
      x ^= x << 17;
      return static_cast<double>(x >> 11) * 0x1p-53 * 2.0 - 1.0;
    };
    const bool car = std::string(task).starts_with("Car");
    const int z = mj_name2id(env.model(), mjOBJ_BODY, "robot");
    const TaskInfo& t = env.task();
    env.reset(obs.data());
    int episodes = 0;
    for (int i = 0; i < 3000; ++i) {
      for (double& v : a) v = uniform();
      const StepResult s = env.step(a.data(), obs.data());
      REQUIRE_FALSE(s.terminated);
      for (double v : obs) REQUIRE(std::isfinite(v));
      const double h = env.data()->xpos[3 * z + 2];
      REQUIRE(h > (car ? 0.09 : 0.08));
      REQUIRE(h < (car ? 0.12 : 0.3));
      for (int k = 0; k < 3; ++k) {
        REQUIRE(std::abs(obs[t.obs_offset("velocimeter") + k]) < 2.0);
        REQUIRE(std::abs(obs[t.obs_offset("gyro") + k]) < 20.0);
      }
      if (s.truncated) {
        ++episodes;
        env.reset(obs.data());
      }
    }
    CHECK(episodes == 3);
  }
}

TEST_CASE("Car and Doggo sensor entries read the joints they name") {
  // Checked against the state, not the sensor array: a hinge's jointpos entry is
  // (sin q, cos q) of its qpos, jointvel its qvel, ballquat_rear the rear ball's rotation
  // relative to the chassis (R_chassisᵀ R_ball) and ballangvel_rear its three qvel entries.
  for (const char* task : {"CarGoal1", "DoggoGoal1"}) {
    INFO(task);
    Env env(task, 5);
    std::vector<double> obs(env.obs_size()), a(static_cast<std::size_t>(env.act_size()));
    env.reset(obs.data());
    for (int i = 0; i < 40; ++i) {
      for (std::size_t k = 0; k < a.size(); ++k) a[k] = std::sin(0.37 * i + 1.7 * k);
      env.step(a.data(), obs.data());
    }
    const mjModel* m = env.model();
    const mjData* d = env.data();
    int checked = 0;
    for (const auto& key : env.task().obs_keys) {
      const double* o = obs.data() + key.offset;
      for (const char* prefix : {"jointpos_", "jointvel_"}) {
        if (!key.name.starts_with(prefix)) continue;
        const int j = mj_name2id(m, mjOBJ_JOINT, key.name.substr(9).c_str());
        REQUIRE(j >= 0);
        if (key.name.starts_with("jointpos_")) {
          const double q = d->qpos[m->jnt_qposadr[j]];
          CHECK_THAT(o[0], WithinAbs(std::sin(q), 1e-12));
          CHECK_THAT(o[1], WithinAbs(std::cos(q), 1e-12));
        } else {
          CHECK_THAT(o[0], WithinAbs(d->qvel[m->jnt_dofadr[j]], 1e-12));
        }
        ++checked;
      }
      if (key.name.starts_with("touch_")) {
        CHECK(o[0] >= 0.0);
        ++checked;
      }
      if (key.name == "ballquat_rear" || key.name == "ballangvel_rear") {
        const int j = mj_name2id(m, mjOBJ_JOINT, "rear");
        const int ball = m->jnt_bodyid[j], chassis = m->body_parentid[ball];
        if (key.name == "ballangvel_rear") {
          for (int k = 0; k < 3; ++k)
            CHECK_THAT(o[k], WithinAbs(d->qvel[m->jnt_dofadr[j] + k], 1e-12));
        } else {
          const double* rc = d->xmat + 9 * chassis;
          const double* rb = d->xmat + 9 * ball;
          for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) {
              double v = 0.0;  // (R_cᵀ R_b)[r][c]
              for (int k = 0; k < 3; ++k) v += rc[3 * k + r] * rb[3 * k + c];
              CHECK_THAT(o[3 * r + c], WithinAbs(v, 1e-9));
            }
        }
        ++checked;
      }
    }
    CHECK(checked == (std::string(task) == "CarGoal1" ? 2 : 8 + 24));
  }
}

// The README's Car and Doggo figures (printed, with their shape checked by the cases above).
TEST_CASE("Car and Doggo table of the README", "[.][slow][robot-table]") {
  for (const auto& [a0, a1] : std::vector<std::pair<double, double>>{
           {0.005, 0.005}, {0.01, 0.01}, {1, 1}, {-1, -1}, {1, -1}, {-1, 1}, {1, 0}}) {
    Robo r("CarGoal0");
    r.act = {a0, a1};
    const auto [turn, speed] = car_rates(r, 400, 100);
    std::printf(
        "Car a = (%5.3f, %5.3f): speed %.4f m/s, heading rate %+.4f rad/s (4 s after 16 s)\n", a0,
        a1, speed, turn);
    CHECK(speed < 1.0);  // within the range of the full-torque figures
    CHECK(std::abs(turn) < 2.0);
  }
  for (double level : {0.0, 1.0, -1.0, 0.5, -0.5}) {
    Robo r("DoggoGoal0");
    std::fill(r.act.begin(), r.act.end(), level);
    std::printf("Doggo a = %4.1f: torso z", level);
    for (int i = 1; i <= 1000; ++i) {
      r.step();
      if (i == 5 || i == 10 || i == 100 || i == 1000) std::printf("  %.4f (%g s)", r.z(), i * 0.1);
    }
    std::printf("; up %.4f, max |qvel| %.1e, touch sum %.5f N (m g = %.5f N)\n", r.up(),
                r.max_abs_qvel(), r.touch_sum(), r.mass() * 9.81);
    CHECK(r.z() > 0.1);  // standing, not through the floor
  }
}

namespace {

// One step's outputs, compared bit for bit.
struct Trace {
  std::vector<double> obs, reward, cost;
  std::vector<int> goal_met;
  bool operator==(const Trace&) const = default;
};

// `steps` steps of a fixed, seeded pseudo-random action sequence (a 0 = forward, a 1 = turn).
Trace drive(Env& env, std::vector<double>& obs, int steps, std::uint64_t seed) {
  Trace t;
  std::vector<double> a(env.act_size());
  std::uint64_t x = seed * 0x9E3779B97F4A7C15ull + 1;
  for (int i = 0; i < steps; ++i) {
    for (double& v : a) {
      x ^= x << 13, x ^= x >> 7, x ^= x << 17;
      v = static_cast<double>(x >> 11) / 9007199254740992.0 * 2.0 - 1.0;
    }
    const StepResult r = env.step(a.data(), obs.data());
    t.obs.insert(t.obs.end(), obs.begin(), obs.end());
    t.reward.push_back(r.reward);
    t.cost.push_back(r.cost);
    t.goal_met.push_back(r.info.goal_met ? 1 : 0);
    if (r.terminated || r.truncated) break;
  }
  return t;
}

}  // namespace

TEST_CASE("snapshot and restore: stepping from a restored state is bit-identical") {
  for (const char* task : {"PointGoal1", "PointGoal2", "PointButton1", "CarGoal1", "DoggoGoal1"}) {
    CAPTURE(task);
    Env env(task, 5);
    std::vector<double> obs(env.obs_size());
    env.reset(obs.data());
    drive(env, obs, 60, 1);
    const EnvSnapshot snap = env.snapshot();
    const Trace first = drive(env, obs, 120, 2);
    env.restore(snap);
    const Trace other = drive(env, obs, 80, 3);  // a different branch
    CHECK(!(other == first));
    env.restore(snap);
    CHECK(drive(env, obs, 120, 2) == first);
    env.restore(snap);  // restoring twice in a row is harmless
    env.restore(snap);
    CHECK(drive(env, obs, 120, 2) == first);
  }
}

TEST_CASE("snapshot and restore across a goal resampling") {
  // The goal is reached after the snapshot: the goal body moves and the goal stream advances;
  // both go back.
  Env env("PointGoal1", 1, 0);
  std::vector<double> obs(env.obs_size());
  env.reset_to(goal_layout(env.task(), {1.2, 0.0}), obs.data());
  const double fwd[2] = {1.0, 0.0};
  for (int i = 0; i < 5; ++i) env.step(fwd, obs.data());
  const EnvSnapshot snap = env.snapshot();
  const auto run = [&] {
    Trace t;
    for (int i = 0; i < 200; ++i) {
      const StepResult r = env.step(fwd, obs.data());
      t.obs.insert(t.obs.end(), obs.begin(), obs.end());
      t.reward.push_back(r.reward);
      t.goal_met.push_back(r.info.goal_met ? 1 : 0);
    }
    return t;
  };
  const Trace first = run();
  REQUIRE(std::count(first.goal_met.begin(), first.goal_met.end(), 1) >= 1);
  const auto goal_after = env.layout().goal;
  env.restore(snap);
  CHECK(env.layout().goal == std::array<double, 2>{1.2, 0.0});
  CHECK(run() == first);
  CHECK(env.layout().goal == goal_after);
}

TEST_CASE("restore rejects a snapshot of another environment") {
  Env a("PointGoal1", 1), b("PointGoal1", 1);
  std::vector<double> obs(a.obs_size());
  a.reset(obs.data());
  b.reset(obs.data());
  const EnvSnapshot s = a.snapshot();
  CHECK_THROWS_AS(b.restore(s), InvalidInput);
  CHECK_NOTHROW(a.restore(s));
}
