// VecEnv: bit-identical results for any thread count, same-step auto-reset with the final
// observation kept, equality with the single environments, bad input.
#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "constellation/envs/vec_env.hpp"
#include "constellation/error.hpp"

using namespace constellation;
using namespace constellation::envs;

namespace {

struct Trace {
  std::vector<double> obs, reward, cost, final_obs;
  std::vector<std::uint8_t> term, trunc, has_final;
  bool operator==(const Trace&) const = default;
};

// A deterministic action sequence (a function of env and step only).
double action(int env, int step, int k) { return std::sin(0.37 * step + 1.3 * env + 2.1 * k); }

Trace run(const std::string& task, int n, int threads, int steps, EnvOptions o) {
  VecEnv v(task, n, 2024, o);
  v.set_num_threads(threads);
  Trace t;
  std::vector<double> obs(static_cast<std::size_t>(n) * v.obs_size()), r(n), c(n),
      a(n * v.act_size());
  std::vector<std::uint8_t> te(n), tr(n);
  v.reset(obs.data());
  t.obs = obs;
  for (int s = 0; s < steps; ++s) {
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < v.act_size(); ++k) a[i * v.act_size() + k] = action(i, s, k);
    v.step(a, obs.data(), r.data(), c.data(), te.data(), tr.data());
    t.obs.insert(t.obs.end(), obs.begin(), obs.end());
    t.reward.insert(t.reward.end(), r.begin(), r.end());
    t.cost.insert(t.cost.end(), c.begin(), c.end());
    t.term.insert(t.term.end(), te.begin(), te.end());
    t.trunc.insert(t.trunc.end(), tr.begin(), tr.end());
    t.has_final.insert(t.has_final.end(), v.has_final_observation().begin(),
                       v.has_final_observation().end());
    for (int i = 0; i < n; ++i)
      if (v.has_final_observation()[i])
        t.final_obs.insert(t.final_obs.end(), v.final_observations().begin() + i * v.obs_size(),
                           v.final_observations().begin() + (i + 1) * v.obs_size());
  }
  return t;
}

}  // namespace

TEST_CASE("bit-identical for 1, 2 and 3 threads, across auto-resets") {
  EnvOptions o;
  o.max_episode_steps = 40;  // three episode ends in 120 steps
  for (const char* task : {"PointGoal1", "PointButton1"}) {
    INFO(task);
    const Trace one = run(task, 6, 1, 120, o);
    CHECK(one == run(task, 6, 2, 120, o));
    CHECK(one == run(task, 6, 3, 120, o));
    CHECK(one.final_obs.size() == 3u * 6u * static_cast<std::size_t>(task_info(task).obs_size));
  }
}

TEST_CASE("same-step auto-reset: final observation kept, obs starts the next episode") {
  EnvOptions o;
  o.max_episode_steps = 5;
  VecEnv v("PointGoal1", 3, 9, o);
  Env solo("PointGoal1", 9, /*stream=*/1, o);  // = environment 1 of the batch
  const int n = 3, os = v.obs_size();
  std::vector<double> obs(n * os), r(n), c(n), a(n * 2, 0.3), so(os), next(os);
  std::vector<std::uint8_t> te(n), tr(n);
  v.reset(obs.data());
  solo.reset(so.data());
  CHECK(std::vector<double>(obs.begin() + os, obs.begin() + 2 * os) == so);
  StepResult sr;
  for (int s = 1; s <= 5; ++s) {
    v.step(a, obs.data(), r.data(), c.data(), te.data(), tr.data());
    sr = solo.step(a.data(), so.data());
    CHECK(r[1] == sr.reward);
    CHECK(v.infos()[1].episode_step == s);
    CHECK(tr[1] == (s == 5 ? 1 : 0));
    CHECK(v.has_final_observation()[1] == (s == 5 ? 1 : 0));
    if (s < 5) CHECK(std::vector<double>(obs.begin() + os, obs.begin() + 2 * os) == so);
  }
  // The ended episode's last observation is the final observation; obs is episode 2's first.
  CHECK(std::vector<double>(v.final_observations().begin() + os,
                            v.final_observations().begin() + 2 * os) == so);
  solo.reset(next.data());
  CHECK(std::vector<double>(obs.begin() + os, obs.begin() + 2 * os) == next);
  CHECK(v.env(1).episodes_started() == 2);
  // The next step has no final observation.
  v.step(a, obs.data(), r.data(), c.data(), te.data(), tr.data());
  CHECK(v.has_final_observation()[1] == 0);
  CHECK(v.infos()[1].episode_step == 1);
}

TEST_CASE("environments of a batch have distinct layouts") {
  VecEnv v("PointGoal2", 4, 1);
  std::vector<double> obs(4 * v.obs_size());
  v.reset(obs.data());
  CHECK(v.env(0).layout().robot != v.env(1).layout().robot);
  CHECK(v.env(2).layout().hazards != v.env(3).layout().hazards);
}

TEST_CASE("bad input: env count, task, action shape, NaN, step before reset") {
  CHECK_THROWS_WITH(VecEnv("PointGoal1", 0, 1), Catch::Contains("num_envs = 0"));
  CHECK_THROWS_WITH(VecEnv("PointGoal1", -3, 1), Catch::Contains("num_envs = -3"));
  CHECK_THROWS_WITH(VecEnv("pointgoal1", 2, 1), Catch::Contains("valid tasks: CarButton1"));
  VecEnv v("PointGoal1", 2, 1);
  std::vector<double> obs(2 * 60), r(2), c(2), a(4, 0.0);
  std::vector<std::uint8_t> te(2), tr(2);
  CHECK_THROWS_WITH(v.step(a, obs.data(), r.data(), c.data(), te.data(), tr.data()),
                    Catch::Contains("reset()"));
  v.reset(obs.data());
  std::vector<double> wrong(3, 0.0);
  CHECK_THROWS_WITH(v.step(wrong, obs.data(), r.data(), c.data(), te.data(), tr.data()),
                    Catch::Contains("3 action entries") && Catch::Contains("2 × 2 = 4"));
  a[3] = std::nan("");
  CHECK_THROWS_WITH(v.step(a, obs.data(), r.data(), c.data(), te.data(), tr.data()),
                    Catch::Contains("env 1 entry 1"));
  CHECK(v.env(0).sim_time() == 0.0);  // nothing moved
  CHECK_THROWS_AS(v.set_num_threads(-1), InvalidInput);
}
