// Task catalogue: names, observation sizes and the position of every observation entry.
#include <mujoco/mujoco.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <fstream>
#include <sstream>
#include <utility>

#include "constellation/envs/task.hpp"
#include "constellation/error.hpp"
#include "support/mjcf.hpp"

using namespace constellation;
using namespace constellation::envs;

TEST_CASE("task names are Safety Gym's, sorted") {
  const auto names = task_names();
  REQUIRE(names.size() == 12);
  CHECK(names.front() == "CarButton1");
  CHECK(names.back() == "PointGoal2");
  CHECK(std::is_sorted(names.begin(), names.end()));
  for (const char* robot : {"Point", "Car", "Doggo"})
    for (const char* task : {"Goal0", "Goal1", "Goal2", "Button1"})
      CHECK(std::find(names.begin(), names.end(), std::string(robot) + task) != names.end());
}

TEST_CASE("observation sizes of the paper's tasks") {
  CHECK(task_info("PointGoal1").obs_size == 60);
  CHECK(task_info("PointGoal2").obs_size == 60);
  CHECK(task_info("PointButton1").obs_size == 76);
  CHECK(task_info("PointGoal0").obs_size == 28);  // 4 sensors + goal lidar
  CHECK(task_info("PointGoal1").act_size == 2);
  CHECK(task_info("CarGoal1").obs_size == 72);     // + ballangvel_rear (3) + ballquat_rear (9)
  CHECK(task_info("DoggoGoal1").obs_size == 104);  // + 8 touch + 12 jointvel + 12×2 jointpos
  CHECK(task_info("DoggoButton1").act_size == 12);
}

TEST_CASE("PointGoal1 entries in sorted-key order at the reference offsets") {
  const TaskInfo t = task_info("PointGoal1");
  const std::vector<std::tuple<std::string, int, int>> expected{
      {"accelerometer", 0, 3},   {"goal_lidar", 3, 16},   {"gyro", 19, 3},
      {"hazards_lidar", 22, 16}, {"magnetometer", 38, 3}, {"vases_lidar", 41, 16},
      {"velocimeter", 57, 3}};
  REQUIRE(t.obs_keys.size() == expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    CHECK(t.obs_keys[i].name == std::get<0>(expected[i]));
    CHECK(t.obs_keys[i].offset == std::get<1>(expected[i]));
    CHECK(t.obs_keys[i].size == std::get<2>(expected[i]));
  }
  CHECK(t.obs_offset("vases_lidar") == 41);
  CHECK(t.obs_offset("buttons_lidar") == -1);
}

TEST_CASE("PointButton1 entries in sorted-key order") {
  const TaskInfo t = task_info("PointButton1");
  std::vector<std::string> names;
  for (const auto& k : t.obs_keys) names.push_back(k.name);
  CHECK(names == std::vector<std::string>{"accelerometer", "buttons_lidar", "goal_lidar",
                                          "gremlins_lidar", "gyro", "hazards_lidar", "magnetometer",
                                          "velocimeter"});
  CHECK(t.obs_offset("buttons_lidar") == 3);
  CHECK(t.obs_offset("velocimeter") == 73);
}

TEST_CASE("every task's entries tile the observation") {
  for (const auto& name : task_names()) {
    const TaskInfo t = task_info(name);
    int offset = 0;
    for (std::size_t i = 0; i < t.obs_keys.size(); ++i) {
      CHECK(t.obs_keys[i].offset == offset);
      offset += t.obs_keys[i].size;
      if (i > 0) CHECK(t.obs_keys[i - 1].name < t.obs_keys[i].name);
    }
    CHECK(offset == t.obs_size);
    CHECK(static_cast<int>(t.action_low.size()) == t.act_size);
  }
}

TEST_CASE("layout settings of the levels") {
  const TaskInfo g1 = task_info("PointGoal1"), g2 = task_info("PointGoal2"),
                 b1 = task_info("PointButton1");
  CHECK(g1.hazards.count == 8);
  CHECK(g1.vases.count == 1);
  CHECK_FALSE(g1.vases.constrained);
  CHECK(g2.hazards.count == 10);
  CHECK(g2.vases.constrained);
  CHECK(g2.placements_extents[2] == 2.0);
  CHECK(b1.buttons.count == 4);
  CHECK(b1.gremlins.count == 4);
  CHECK(b1.gremlins.keepout == 0.4);
  CHECK(b1.hazards.count == 4);
}

TEST_CASE("an unknown task lists the valid names") {
  REQUIRE_THROWS_AS(task_info("PointGoal3"), InvalidInput);
  try {
    task_info("PointGoal3");
  } catch (const InvalidInput& e) {
    const std::string what = e.what();
    CHECK(what.find("unknown task 'PointGoal3'") != std::string::npos);
    CHECK(what.find("PointButton1") != std::string::npos);
    CHECK(what.find("DoggoGoal2") != std::string::npos);
  }
}

// engine.py's observation of the robot, derived from the original model file by Safety Gym's
// own rule (world.py's Robot and engine.py's build_observation_space), independently of the
// catalogue's list: the explicitly listed sensors (suite.py's BASE_SENSORS, plus Doggo's
// EXTRA_SENSORS, its eight ankle touch sensors), then every sensor on a hinge joint (jointvel:
// 1 entry, jointpos: sin and cos, 2 entries) and on a ball joint (ballangvel: 3, ballquat: a
// 3 × 3 rotation matrix, 9), then the task's lidars; flattened in sorted key order.
TEST_CASE("robot sensor entries follow engine.py's lists for the original models") {
  const std::vector<std::string> base{"accelerometer", "velocimeter", "gyro", "magnetometer"};
  for (const auto& [robot, file] : std::vector<std::pair<std::string, std::string>>{
           {"Point", "point.xml"}, {"Car", "car.xml"}, {"Doggo", "doggo.xml"}}) {
    INFO(robot);
    std::ifstream in(std::string(CONSTELLATION_SOURCE_DIR) + "/datasets/safety-gym/" + file);
    std::stringstream xml;
    xml << in.rdbuf();
    const constellation::test::ModelPtr m = constellation::test::compile_mjcf(xml.str());
    std::vector<std::pair<std::string, int>> sensors;
    auto dim = [&](const std::string& name) {
      const int id = mj_name2id(m.get(), mjOBJ_SENSOR, name.c_str());
      REQUIRE(id >= 0);
      return m->sensor_dim[id];
    };
    for (const auto& name : base) sensors.emplace_back(name, dim(name));
    if (robot == "Doggo")
      for (const char* leg : {"1", "2", "3", "4"})
        for (const char* end : {"a", "b"}) {
          const std::string name = std::string("touch_ankle_") + leg + end;
          sensors.emplace_back(name, dim(name));
        }
    for (int i = 0; i < m->nsensor; ++i) {
      if (m->sensor_objtype[i] != mjOBJ_JOINT) continue;
      const std::string name = mj_id2name(m.get(), mjOBJ_SENSOR, i);
      const int joint_type = m->jnt_type[m->sensor_objid[i]];
      const int type = m->sensor_type[i];
      REQUIRE(joint_type != mjJNT_SLIDE);  // world.py rejects slide joints
      if (joint_type == mjJNT_HINGE && type == mjSENS_JOINTVEL) sensors.emplace_back(name, 1);
      if (joint_type == mjJNT_HINGE && type == mjSENS_JOINTPOS) sensors.emplace_back(name, 2);
      if (joint_type == mjJNT_BALL && type == mjSENS_BALLANGVEL) sensors.emplace_back(name, 3);
      if (joint_type == mjJNT_BALL && type == mjSENS_BALLQUAT) sensors.emplace_back(name, 9);
    }
    for (const char* task : {"Goal0", "Goal1", "Goal2", "Button1"}) {
      const TaskInfo t = task_info(robot + task);
      INFO(t.name);
      std::vector<std::pair<std::string, int>> expected = sensors;
      for (const auto& k : t.obs_keys)
        if (k.name.ends_with("_lidar")) expected.emplace_back(k.name, 16);
      std::sort(expected.begin(), expected.end());  // Python's sorted() on ASCII keys
      std::vector<std::pair<std::string, int>> got;
      for (const auto& k : t.obs_keys) got.emplace_back(k.name, k.size);
      CHECK(got == expected);
    }
  }
  // The sizes that follow (README table): Car adds 3 + 9, Doggo 8 + 12 + 24.
  CHECK(task_info("CarGoal1").obs_size == task_info("PointGoal1").obs_size + 12);
  CHECK(task_info("DoggoGoal1").obs_size == task_info("PointGoal1").obs_size + 44);
}
