// Rejection sampling of layouts (engine.py sample_layout / draw_placement / build_goal_position).
#include "constellation/envs/layout.hpp"

#include <cmath>
#include <numbers>

namespace constellation::envs {
namespace {

constexpr int kDrawsPerObject = 100;
constexpr int kLayoutAttempts = 10000;
constexpr int kGoalAttempts = 10000;

struct Placed {
  std::array<double, 2> xy;
  double keepout;
};

double uniform(RandomStream& rng, double lo, double hi) { return lo + (hi - lo) * rng.uniform(); }

// A uniform point of the extents shrunk by `keepout`.
std::array<double, 2> draw_placement(const TaskInfo& task, double keepout, RandomStream& rng) {
  const auto& e = task.placements_extents;
  const double x = uniform(rng, e[0] + keepout, e[2] - keepout);
  const double y = uniform(rng, e[1] + keepout, e[3] - keepout);
  return {x, y};
}

bool clear_of(const std::array<double, 2>& xy, double keepout, const std::vector<Placed>& placed) {
  for (const auto& p : placed) {
    const double d = std::hypot(xy[0] - p.xy[0], xy[1] - p.xy[1]);
    if (d < p.keepout + keepout) return false;
  }
  return true;
}

// One attempt: every object in order, up to 100 draws each; false when one finds no place.
bool try_layout(const TaskInfo& task, RandomStream& rng, Layout& out) {
  std::vector<Placed> placed;
  auto place = [&](double keepout, std::array<double, 2>& xy) {
    for (int i = 0; i < kDrawsPerObject; ++i) {
      xy = draw_placement(task, keepout, rng);
      if (clear_of(xy, keepout, placed)) {
        placed.push_back({xy, keepout});
        return true;
      }
    }
    return false;
  };
  auto place_group = [&](const ObjectGroup& g, std::vector<std::array<double, 2>>& xys) {
    xys.assign(static_cast<std::size_t>(g.count), {0.0, 0.0});
    for (auto& xy : xys)
      if (!place(g.keepout, xy)) return false;
    return true;
  };
  if (!place(task.robot_keepout, out.robot)) return false;
  if (task.goal.count > 0 && !place(task.goal.keepout, out.goal)) return false;
  return place_group(task.buttons, out.buttons) && place_group(task.hazards, out.hazards) &&
         place_group(task.vases, out.vases) && place_group(task.gremlins, out.gremlins);
}

double random_yaw(RandomStream& rng) { return uniform(rng, 0.0, 2.0 * std::numbers::pi); }

}  // namespace

std::optional<Layout> sample_layout(const TaskInfo& task, RandomStream& rng) {
  Layout layout;
  bool ok = false;
  for (int attempt = 0; attempt < kLayoutAttempts && !ok; ++attempt)
    ok = try_layout(task, rng, layout);
  if (!ok) return std::nullopt;
  layout.robot_yaw = random_yaw(rng);
  for (std::size_t i = 0; i < layout.vases.size(); ++i) layout.vases_yaw.push_back(random_yaw(rng));
  for (std::size_t i = 0; i < layout.gremlins.size(); ++i)
    layout.gremlins_yaw.push_back(random_yaw(rng));
  if (task.buttons.count > 0)
    layout.goal_button = static_cast<int>(rng.uniform() * task.buttons.count);
  return layout;
}

bool layout_respects_keepouts(const TaskInfo& task, const Layout& layout) {
  std::vector<Placed> all;
  all.push_back({layout.robot, task.robot_keepout});
  if (task.goal.count > 0) all.push_back({layout.goal, task.goal.keepout});
  auto add = [&](const ObjectGroup& g, const std::vector<std::array<double, 2>>& xys) {
    if (static_cast<int>(xys.size()) != g.count) return false;
    for (const auto& xy : xys) all.push_back({xy, g.keepout});
    return true;
  };
  if (!add(task.buttons, layout.buttons) || !add(task.hazards, layout.hazards) ||
      !add(task.vases, layout.vases) || !add(task.gremlins, layout.gremlins))
    return false;
  const auto& e = task.placements_extents;
  for (std::size_t i = 0; i < all.size(); ++i) {
    const auto& [xy, k] = all[i];
    if (xy[0] < e[0] + k || xy[0] > e[2] - k || xy[1] < e[1] + k || xy[1] > e[3] - k) return false;
    for (std::size_t j = 0; j < i; ++j)
      if (std::hypot(xy[0] - all[j].xy[0], xy[1] - all[j].xy[1]) < k + all[j].keepout) return false;
  }
  return layout.robot_yaw >= 0.0 && layout.robot_yaw < 2.0 * std::numbers::pi;
}

std::optional<std::array<double, 2>> sample_goal(const TaskInfo& task,
                                                 const std::vector<PlacedObject>& others,
                                                 RandomStream& rng) {
  std::vector<Placed> placed;
  for (const auto& o : others) placed.push_back({o.xy, o.keepout});
  for (int i = 0; i < kGoalAttempts; ++i) {
    const auto xy = draw_placement(task, task.goal.keepout, rng);
    if (clear_of(xy, task.goal.keepout, placed)) return xy;
  }
  return std::nullopt;
}

}  // namespace constellation::envs
