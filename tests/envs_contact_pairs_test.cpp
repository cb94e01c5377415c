// Explicit contact pairs: the candidates are those dynamic collision can test, in its order;
// worlds with ambiguous parameters keep dynamic collision; with the pairs, trajectories are
// bit-identical to dynamic collision's.
#include <mujoco/mujoco.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "constellation/envs/contact_pairs.hpp"
#include "constellation/envs/env.hpp"
#include "support/mjcf.hpp"

using namespace constellation::envs;

namespace {

using constellation::test::compile_mjcf;
using constellation::test::ModelPtr;

std::vector<std::string> names(const mjModel& m, const std::vector<ContactPair>& pairs) {
  std::vector<std::string> out;
  for (const ContactPair& p : pairs)
    out.push_back(std::string(mj_id2name(&m, mjOBJ_GEOM, p.geom1)) + "-" +
                  mj_id2name(&m, mjOBJ_GEOM, p.geom2));
  return out;
}

// Two boxes on a floor, a chain of two bodies (parent and child), a non-colliding marker.
const std::string kWorld = R"(<mujoco><worldbody>
  <geom name="floor" type="plane" size="5 5 0.1"/>
  <geom name="marker" type="sphere" size="0.1" pos="1 1 0" contype="0" conaffinity="0"/>
  <body name="a" pos="0 0 0.2"><freejoint/><geom name="a1" type="box" size=".1 .1 .1"/>
    <geom name="a2" type="sphere" size=".05" pos=".1 0 0"/>
    <body name="child" pos=".3 0 0"><joint type="hinge" axis="0 0 1"/>
      <geom name="c" type="sphere" size=".05"/></body></body>
  <body name="b" pos="1 0 0.2"><freejoint/><geom name="b1" type="box" size=".1 .1 .1" SOLREF/></body>
</worldbody></mujoco>)";

std::string world(const std::string& solref) {
  std::string xml = kWorld;
  xml.replace(xml.find("SOLREF"), 6, solref);
  return xml;
}

}  // namespace

TEST_CASE("candidates: the filters of dynamic collision, in the broadphase's order") {
  const ModelPtr m = compile_mjcf(world(""));
  // World geoms with each body's; a with b, child with b; never a with its child, never the
  // non-colliding marker.
  CHECK(names(*m, dynamic_contact_candidates(*m)) ==
        std::vector<std::string>{"floor-a1", "floor-a2", "floor-c", "floor-b1", "a1-b1", "a2-b1",
                                 "c-b1"});
  CHECK(explicit_contact_pairs(*m).has_value());
}

TEST_CASE("ambiguous mixing keeps dynamic collision") {
  const ModelPtr m = compile_mjcf(world("solref=\"0.05 1\""));
  CHECK_FALSE(explicit_contact_pairs(*m).has_value());
}

TEST_CASE("the compiled pairs are put back in the candidates' order") {
  const ModelPtr plain = compile_mjcf(world(""));
  const auto order = dynamic_contact_candidates(*plain);
  std::string xml = world("");
  xml.insert(xml.rfind("</mujoco>"), *explicit_contact_pairs(*plain));
  const ModelPtr m = compile_mjcf(xml);
  use_explicit_contact_pairs(*m, order);
  CHECK(m->opt.collision == mjCOL_PAIR);
  REQUIRE(m->npair == static_cast<int>(order.size()));
  for (int i = 0; i < m->npair; ++i) {
    CHECK(m->pair_geom1[i] == order[i].geom1);
    CHECK(m->pair_geom2[i] == order[i].geom2);
    CHECK(m->pair_dim[i] == 3);
  }
  const std::vector<ContactPair> wrong(order.begin() + 1, order.end());
  CHECK_THROWS_AS(use_explicit_contact_pairs(*m, wrong), std::logic_error);
}

TEST_CASE("PointGoal1: the robot's geoms and the vase with the floor and each other") {
  EnvOptions dynamic;
  dynamic.explicit_contact_pairs = false;
  const Env env("PointGoal1", 1, 0, dynamic);
  CHECK(names(*env.model(), dynamic_contact_candidates(*env.model())) ==
        std::vector<std::string>{"floor-robot", "floor-pointarrow", "floor-vase0", "robot-vase0",
                                 "pointarrow-vase0"});
  const Env fast("PointGoal1", 1);
  CHECK(fast.model()->npair == 5);
  CHECK(fast.model()->opt.collision == mjCOL_PAIR);
}

TEST_CASE("explicit pairs give the trajectories of dynamic collision, bit for bit") {
  for (const auto& [task, steps] : std::vector<std::pair<std::string, int>>{{"PointGoal1", 1200},
                                                                            {"PointGoal2", 600},
                                                                            {"PointButton1", 1200},
                                                                            {"CarButton1", 300},
                                                                            {"DoggoGoal1", 200}}) {
    INFO(task);
    EnvOptions dynamic;
    dynamic.explicit_contact_pairs = false;
    dynamic.max_episode_steps = 250;  // resets inside the run
    EnvOptions fast_options = dynamic;
    fast_options.explicit_contact_pairs = true;
    Env fast(task, 5, 0, fast_options), plain(task, 5, 0, dynamic);
    CHECK(fast.model()->opt.collision == mjCOL_PAIR);
    std::vector<double> a(static_cast<std::size_t>(fast.act_size()));
    std::vector<double> of(fast.obs_size()), op(fast.obs_size());
    fast.reset(of.data());
    plain.reset(op.data());
    int differing = 0, contacts = 0;
    for (int s = 0; s < steps; ++s) {
      for (std::size_t k = 0; k < a.size(); ++k) a[k] = std::sin(0.37 * s + 1.7 * k);
      const StepResult rf = fast.step(a.data(), of.data());
      const StepResult rp = plain.step(a.data(), op.data());
      contacts += fast.data()->ncon;
      if (std::memcmp(of.data(), op.data(), of.size() * sizeof(double)) != 0 ||
          rf.reward != rp.reward || rf.cost != rp.cost || fast.data()->ncon != plain.data()->ncon)
        ++differing;
      if (rf.terminated || rf.truncated) fast.reset(of.data());
      if (rp.terminated || rp.truncated) plain.reset(op.data());
    }
    CHECK(contacts > 0);
    CHECK(differing == 0);
  }
}
