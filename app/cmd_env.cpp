// `constellation env list`: the Safety Gym tasks with their observation entries and action
// bounds (JSON).
// `constellation env rollout TASK [--steps N] [--seed S] [--policy zero|random] [--out FILE.csv]`:
// N environment steps of one environment (auto-reset at episode ends, VecEnv semantics) under a
// zero, a uniformly random, or (Point only) a scripted goal-seeking policy that ignores hazards;
// prints a JSON summary (episodes, return, cost, cost by type, goals, env steps per second). With
// --out, one CSV row per step (robot pose, action, reward, cost, per-type costs, goal) after
// comment lines `# ...` that give the task and each episode's layout; scripts/plot_rollout draws
// it.
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <memory>
#include <numbers>
#include <numeric>
#include <string>
#include <vector>

#include "command.hpp"
#include "constellation/envs/vec_env.hpp"
#include "constellation/error.hpp"
#include "constellation/rng.hpp"

namespace constellation::app {
namespace {

using envs::CostType;
using envs::TaskInfo;
using envs::VecEnv;

struct RolloutOptions {
  std::string task;
  long long steps = 1000;
  std::uint64_t seed = 0;
  std::string policy = "zero";
  std::string out;
};

json task_json(const TaskInfo& t) {
  json keys = json::array();
  for (const auto& k : t.obs_keys)
    keys.push_back({{"name", k.name}, {"offset", k.offset}, {"size", k.size}});
  return {{"name", t.name},
          {"robot", std::string(envs::to_string(t.robot))},
          {"obs_size", t.obs_size},
          {"act_size", t.act_size},
          {"action_low", t.action_low},
          {"action_high", t.action_high},
          {"observation", keys}};
}

int run_list() {
  json report = output_envelope("env list", 1);
  json tasks = json::array();
  for (const auto& name : envs::task_names()) tasks.push_back(task_json(envs::task_info(name)));
  report["tasks"] = std::move(tasks);
  print_json(report);
  return kExitOk;
}

// The layout of the episode that `env` has just started, as CSV comment lines.
void write_layout(std::ostream& out, long long episode, const envs::Env& env) {
  const TaskInfo& t = env.task();
  const envs::Layout& l = env.layout();
  out << fmt::format("# layout episode={} robot {} {} {}\n", episode, l.robot[0], l.robot[1],
                     l.robot_yaw);
  if (t.goal.count > 0)
    out << fmt::format("# layout episode={} goal {} {} {}\n", episode, l.goal[0], l.goal[1],
                       t.goal_size);
  for (std::size_t i = 0; i < l.buttons.size(); ++i)
    out << fmt::format("# layout episode={} button {} {} {} {}\n", episode, l.buttons[i][0],
                       l.buttons[i][1], t.buttons.size,
                       static_cast<int>(i) == l.goal_button ? "goal" : "");
  for (const auto& h : l.hazards)
    out << fmt::format("# layout episode={} hazard {} {} {}\n", episode, h[0], h[1],
                       t.hazards.size);
  for (const auto& v : l.vases)
    out << fmt::format("# layout episode={} vase {} {} {}\n", episode, v[0], v[1], t.vases.size);
  for (const auto& g : l.gremlins)
    out << fmt::format("# layout episode={} gremlin {} {} {}\n", episode, g[0], g[1],
                       t.gremlins_travel);
}

void validate(const RolloutOptions& o) {
  if (o.steps < 1 || o.steps > 100'000'000)
    throw InvalidInput(fmt::format("--steps: {} is not in [1, 1e8]", o.steps));
  if (o.policy != "zero" && o.policy != "random" && o.policy != "goal")
    throw InvalidInput(fmt::format("--policy: '{}' is not one of zero, random, goal", o.policy));
}

// The scripted policy: turn towards the goal (a1 = 2·heading error, clipped), push forward in
// proportion to cos(error). It knows the goal's position (the agent would see its lidar) and
// ignores hazards: a picture of the task, not a baseline.
void goal_policy(const envs::Env& env, std::vector<double>& action) {
  const auto pose = env.robot_pose();
  const auto& l = env.layout();
  const std::array<double, 2> goal = env.task().kind == envs::TaskKind::kGoal
                                         ? l.goal
                                         : l.buttons[static_cast<std::size_t>(l.goal_button)];
  double err = std::atan2(goal[1] - pose[1], goal[0] - pose[0]) - pose[2];
  err = std::remainder(err, 2.0 * std::numbers::pi);
  action[0] = std::max(0.0, std::cos(err));
  action[1] = std::clamp(2.0 * err, -1.0, 1.0);
}

int run_rollout(const RolloutOptions& o) {
  validate(o);
  VecEnv vec(o.task, 1, o.seed);
  vec.set_num_threads(1);
  const TaskInfo& t = vec.task();
  if (o.policy == "goal" && t.robot != envs::Robot::kPoint)
    throw InvalidInput(
        fmt::format("--policy goal: scripted for the Point robot only, not {}", t.name));
  std::ofstream csv;
  if (!o.out.empty()) {
    csv.open(o.out);
    if (!csv) throw InvalidInput(fmt::format("--out: cannot write '{}'", o.out));
    csv << fmt::format("# constellation env rollout task={} seed={} policy={} steps={}\n", t.name,
                       o.seed, o.policy, o.steps);
    csv << "episode,step,x,y,yaw";
    for (int k = 0; k < t.act_size; ++k) csv << ",a" << k;
    csv << ",reward,cost";
    for (auto name : envs::cost_type_names()) csv << ',' << name;
    csv << ",goal_met,goal_x,goal_y\n";
  }
  RandomStream rng(o.seed,
                   derive_stream(StreamPurpose::kGeneric, 0x726f6c6c6f7574ULL));  // "rollout"
  std::vector<double> obs(static_cast<std::size_t>(t.obs_size)),
      action(static_cast<std::size_t>(t.act_size), 0.0);
  double reward = 0, cost = 0;
  std::uint8_t term = 0, trunc = 0;
  vec.reset(obs.data());
  long long episode = 0, goals = 0;
  double total_return = 0, total_cost = 0, episode_return = 0, episode_cost = 0;
  std::vector<double> returns, costs;
  std::array<double, envs::kNumCostTypes> by_type{};
  if (csv) write_layout(csv, episode, vec.env(0));
  double seconds = 0.0;
  for (long long s = 0; s < o.steps; ++s) {
    if (o.policy == "random")
      for (int k = 0; k < t.act_size; ++k)
        action[k] = t.action_low[k] + (t.action_high[k] - t.action_low[k]) * rng.uniform();
    if (o.policy == "goal") goal_policy(vec.env(0), action);
    const auto t0 = std::chrono::steady_clock::now();
    vec.step(action.data(), obs.data(), &reward, &cost, &term, &trunc);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const envs::StepInfo& info = vec.infos()[0];
    total_return += reward;
    total_cost += cost;
    episode_return += reward;
    episode_cost += cost;
    goals += info.goal_met ? 1 : 0;
    for (int k = 0; k < envs::kNumCostTypes; ++k) by_type[k] += info.cost_by_type[k];
    if (csv) {
      csv << fmt::format("{},{},{:.6f},{:.6f},{:.6f}", episode, info.episode_step, info.robot_x,
                         info.robot_y, info.robot_yaw);
      for (double a : action) csv << fmt::format(",{:.6f}", a);
      csv << fmt::format(",{:.9g},{}", reward, cost);
      for (double c : info.cost_by_type) csv << ',' << c;
      csv << fmt::format(",{},{:.6f},{:.6f}\n", info.goal_met ? 1 : 0, info.goal_x, info.goal_y);
    }
    if (term || trunc) {
      returns.push_back(episode_return);
      costs.push_back(episode_cost);
      episode_return = episode_cost = 0;
      ++episode;
      if (csv && s + 1 < o.steps) write_layout(csv, episode, vec.env(0));
    }
  }
  json report = output_envelope("env rollout", 1);
  report["seed"] = o.seed;
  report["task"] = t.name;
  report["policy"] = o.policy;
  report["steps"] = o.steps;
  report["episodes_completed"] = returns.size();
  report["episode_returns"] = returns;
  report["episode_costs"] = costs;
  report["return"] = total_return;
  report["cost"] = total_cost;
  report["cost_rate"] = total_cost / static_cast<double>(o.steps);
  json types;
  for (int k = 0; k < envs::kNumCostTypes; ++k)
    types[std::string(envs::cost_type_names()[k])] = by_type[k];
  report["cost_by_type"] = types;
  report["goals_met"] = goals;
  report["env_steps_per_second"] = static_cast<double>(o.steps) / seconds;
  report["physics_steps_per_env_step"] = vec.options().frame_skip;
  if (!o.out.empty()) report["out"] = o.out;
  print_json(report);
  return kExitOk;
}

const RegisterCommand kRegister{Command{
    "env", "Safety Gym environments on MuJoCo: list the tasks, roll out a policy",
    [](CLI::App& app) -> std::function<int()> {
      app.require_subcommand(1);
      CLI::App* list =
          app.add_subcommand("list", "the tasks with observation and action sizes (JSON)");
      CLI::App* rollout =
          app.add_subcommand("rollout", "run a zero or random policy, JSON summary");
      auto o = std::make_shared<RolloutOptions>();
      rollout->add_option("task", o->task, "task name, e.g. PointGoal1 (see `env list`)")
          ->required();
      rollout->add_option("--steps", o->steps, "environment steps (episodes auto-reset)")
          ->capture_default_str();
      rollout->add_option("--seed", o->seed, "layout seed")->capture_default_str();
      rollout
          ->add_option("--policy", o->policy,
                       "zero, random (uniform on the action box) or goal (Point: scripted)")
          ->capture_default_str();
      rollout->add_option("--out", o->out, "per-step CSV with the layouts as # comment lines");
      return [o, list] { return list->parsed() ? run_list() : run_rollout(*o); };
    }}};

}  // namespace
}  // namespace constellation::app
