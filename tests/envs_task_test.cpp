// Task catalogue: names, observation sizes and the position of every observation entry.
#include <catch2/catch.hpp>

#include "constellation/envs/task.hpp"
#include "constellation/error.hpp"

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
