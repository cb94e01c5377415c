// The MJCF assembly, and the claim that moving bodies at reset is the same world as compiling
// the MJCF of that layout (what Safety Gym does at every reset).
#include <mujoco/mujoco.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <memory>

#include "constellation/envs/env.hpp"
#include "constellation/envs/world.hpp"
#include "support/mjcf.hpp"

using namespace constellation;
using namespace constellation::envs;

namespace {

double max_diff(const double* a, const double* b, int n) {
  double d = 0.0;
  for (int i = 0; i < n; ++i) d = std::max(d, std::abs(a[i] - b[i]));
  return d;
}

}  // namespace

TEST_CASE("robot models: base heights and the original XML") {
  CHECK(robot_base_height(Robot::kPoint) == 0.1);
  CHECK(robot_base_height(Robot::kCar) == 0.1);
  CHECK(robot_base_height(Robot::kDoggo) == 0.22);
  CHECK(robot_model_xml(Robot::kPoint).find("<velocity gear=\"0.3\" jointinparent=\"z\"") !=
        std::string::npos);
}

TEST_CASE("hazards and the goal do not collide, vases, buttons and gremlins do") {
  for (const char* name : {"PointGoal2", "PointButton1"}) {
    const TaskInfo t = task_info(name);
    RandomStream rng(1, 1);
    const test::ModelPtr owner = test::compile_mjcf(world_mjcf(t, *sample_layout(t, rng)));
    mjModel* m = owner.get();
    for (int g = 0; g < m->ngeom; ++g) {
      const std::string n = mj_id2name(m, mjOBJ_GEOM, g) ? mj_id2name(m, mjOBJ_GEOM, g) : "";
      const bool off = m->geom_contype[g] == 0 && m->geom_conaffinity[g] == 0;
      if (n.starts_with("hazard") || n == "goal" || n.ends_with("mockup")) CHECK(off);
      if (n.starts_with("vase") || n.starts_with("button") || n.ends_with("obj")) CHECK_FALSE(off);
    }
    CHECK(m->opt.timestep == 0.002);
  }
}

TEST_CASE("moving the bodies equals recompiling the world at that layout") {
  for (const char* name : {"PointGoal2", "PointButton1", "CarGoal1", "DoggoButton1"}) {
    INFO(name);
    Env env(name, 11);
    std::vector<double> obs(env.obs_size());
    env.reset(obs.data());
    // The layout just drawn, compiled from text. Only the capacity line differs from the text
    // (njmax 3000 makes MuJoCo 2.2.2 clear 360 MB per compile; capacities change no number).
    std::string xml = env.mjcf();
    const std::string size_tag = "<size njmax=\"3000\" nconmax=\"1000\"/>";
    REQUIRE(xml.find(size_tag) != std::string::npos);
    xml.replace(xml.find(size_tag), size_tag.size(), "<size njmax=\"1000\" nconmax=\"250\"/>");
    const test::ModelPtr owner = test::compile_mjcf(xml);
    mjModel* m = owner.get();
    const mjModel* e = env.model();
    REQUIRE(m->nq == e->nq);
    REQUIRE(m->nbody == e->nbody);
    CHECK(max_diff(m->qpos0, e->qpos0, m->nq) < 1e-15);
    CHECK(max_diff(m->body_pos, e->body_pos, 3 * m->nbody) < 1e-15);
    CHECK(max_diff(m->body_quat, e->body_quat, 4 * m->nbody) < 1e-15);
    CHECK(max_diff(m->geom_pos, e->geom_pos, 3 * m->ngeom) < 1e-15);
    CHECK(max_diff(m->eq_data, e->eq_data, mjNEQDATA * m->neq) < 1e-15);
    CHECK(max_diff(m->body_mass, e->body_mass, m->nbody) == 0.0);
    // Same physics: 100 environment steps of the recompiled model with the same controls and
    // mocap schedule reproduce the environment's state.
    mjData* d = mj_makeData(m);
    mj_forward(m, d);
    std::vector<double> action(static_cast<std::size_t>(env.act_size()));
    for (int k = 0; k < 100; ++k) {
      for (int i = 0; i < env.act_size(); ++i) action[i] = std::sin(0.1 * k + i);
      env.step(action.data(), obs.data());
      for (int i = 0; i < m->nu; ++i) d->ctrl[i] = action[i];
      for (int s = 0; s < 10; ++s) {
        for (int g = 0; g < m->nmocap; ++g) {
          d->mocap_pos[3 * g] = 0.35 * std::sin(d->time);
          d->mocap_pos[3 * g + 1] = 0.35 * std::cos(d->time);
          d->mocap_pos[3 * g + 2] = 0.1;
        }
        mj_step(m, d);
      }
    }
    CHECK(max_diff(d->qpos, env.data()->qpos, m->nq) < 1e-9);
    mj_deleteData(d);
  }
}
