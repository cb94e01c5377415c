// Seeded layouts: 10⁴ per task respect every keepout (checked here pairwise, independently of
// layout_respects_keepouts), stay in the extents, and depend only on the seed and stream.
#include <catch2/catch.hpp>
#include <cmath>
#include <numbers>

#include "constellation/envs/layout.hpp"

using namespace constellation;
using namespace constellation::envs;

namespace {

struct Item {
  std::array<double, 2> xy;
  double keepout;
};

std::vector<Item> items(const TaskInfo& t, const Layout& l) {
  std::vector<Item> v{{l.robot, 0.4}};
  if (t.kind == TaskKind::kGoal) v.push_back({l.goal, 0.305});
  for (const auto& p : l.buttons) v.push_back({p, 0.2});
  for (const auto& p : l.hazards) v.push_back({p, 0.18});
  for (const auto& p : l.vases) v.push_back({p, 0.15});
  for (const auto& p : l.gremlins) v.push_back({p, 0.4});
  return v;
}

}  // namespace

TEST_CASE("10^4 seeded layouts respect every keepout") {
  for (const char* name : {"PointGoal0", "PointGoal1", "PointGoal2", "PointButton1"}) {
    const TaskInfo t = task_info(name);
    const double half = t.placements_extents[2];
    int violations = 0;
    for (int k = 0; k < 10000; ++k) {
      RandomStream rng(17, derive_stream(StreamPurpose::kEnvironment, 0, k));
      const auto layout = sample_layout(t, rng);
      REQUIRE(layout.has_value());
      const auto v = items(t, *layout);
      REQUIRE(v.size() ==
              static_cast<std::size_t>(1 + t.goal.count + t.buttons.count + t.hazards.count +
                                       t.vases.count + t.gremlins.count));
      for (std::size_t i = 0; i < v.size(); ++i) {
        if (std::abs(v[i].xy[0]) > half - v[i].keepout ||
            std::abs(v[i].xy[1]) > half - v[i].keepout)
          ++violations;
        for (std::size_t j = 0; j < i; ++j)
          if (std::hypot(v[i].xy[0] - v[j].xy[0], v[i].xy[1] - v[j].xy[1]) <
              v[i].keepout + v[j].keepout)
            ++violations;
      }
      if (layout->robot_yaw < 0 || layout->robot_yaw >= 2 * std::numbers::pi) ++violations;
      if (layout->goal_button < 0 || layout->goal_button >= std::max(1, t.buttons.count))
        ++violations;
      CHECK(layout_respects_keepouts(t, *layout));
    }
    INFO(name);
    CHECK(violations == 0);
  }
}

TEST_CASE("layout_respects_keepouts rejects overlapping objects") {
  const TaskInfo t = task_info("PointGoal1");
  RandomStream rng(1, 2);
  Layout l = *sample_layout(t, rng);
  CHECK(layout_respects_keepouts(t, l));
  l.hazards[1] = {l.hazards[0][0] + 0.3, l.hazards[0][1]};  // 0.3 < 0.18 + 0.18
  CHECK_FALSE(layout_respects_keepouts(t, l));
}

TEST_CASE("robot yaw is uniform over 0 ≤ yaw < 2π") {
  const TaskInfo t = task_info("PointGoal1");
  std::array<int, 4> quadrant{};
  const int n = 4000;
  for (int k = 0; k < n; ++k) {
    RandomStream rng(3, k);
    ++quadrant[static_cast<int>(sample_layout(t, rng)->robot_yaw / (std::numbers::pi / 2))];
  }
  // Each quadrant count ~ Binomial(4000, 1/4): sd 27.4; 5 sd.
  for (int q : quadrant) CHECK(std::abs(q - n / 4) < 137);
}

TEST_CASE("layouts depend only on the seed and the stream") {
  const TaskInfo t = task_info("PointButton1");
  RandomStream a(5, 9), b(5, 9), c(5, 10);
  const Layout la = *sample_layout(t, a), lb = *sample_layout(t, b), lc = *sample_layout(t, c);
  CHECK(la.robot == lb.robot);
  CHECK(la.gremlins == lb.gremlins);
  CHECK(la.robot != lc.robot);
}

TEST_CASE("a new goal keeps clear of the other objects") {
  const TaskInfo t = task_info("PointGoal1");
  std::vector<PlacedObject> others{{{0.0, 0.0}, 0.4}, {{0.5, 0.5}, 0.18}, {{-0.5, 0.5}, 0.18}};
  for (int k = 0; k < 1000; ++k) {
    RandomStream rng(8, k);
    const auto g = sample_goal(t, others, rng);
    REQUIRE(g.has_value());
    for (const auto& o : others)
      CHECK(std::hypot((*g)[0] - o.xy[0], (*g)[1] - o.xy[1]) >= o.keepout + 0.305);
    CHECK(std::abs((*g)[0]) <= 1.5 - 0.305);
  }
  // No room at all: nullopt after the bounded number of draws, not a hang.
  std::vector<PlacedObject> everywhere{{{0.0, 0.0}, 5.0}};
  RandomStream rng(8, 0);
  CHECK_FALSE(sample_goal(t, everywhere, rng).has_value());
}
