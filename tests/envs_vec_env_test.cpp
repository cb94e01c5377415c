// VecEnv: bit-identical results for any thread count, same-step auto-reset with the final
// observation kept, equality with the single environments, bad input.
#include <algorithm>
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

namespace {

// A PointGoal1 batch whose environment i has a hazard 0.3 + 0.05 i m straight ahead of the
// robot, after `steps` steps of full throttle towards it.
VecEnv towards_hazard(int n, int steps) {
  VecEnv v("PointGoal1", n, 77);
  v.set_num_threads(1);
  std::vector<double> obs(static_cast<std::size_t>(n) * v.obs_size()), r(n), c(n),
      a(n * v.act_size(), 0.0);
  std::vector<std::uint8_t> te(n), tr(n);
  v.reset(obs.data());
  for (int i = 0; i < n; ++i) {
    Layout l = v.env(i).layout();
    const double ahead = 0.3 + 0.05 * i;
    l.hazards[0] = {l.robot[0] + ahead * std::cos(l.robot_yaw),
                    l.robot[1] + ahead * std::sin(l.robot_yaw)};
    v.env(i).reset_to(l, obs.data() + static_cast<std::size_t>(i) * v.obs_size());
    a[i * v.act_size()] = 1.0;
  }
  for (int s = 0; s < steps; ++s) v.step(a, obs.data(), r.data(), c.data(), te.data(), tr.data());
  return v;
}

}  // namespace

TEST_CASE("probe_costs equals stepping a twin with each candidate, and moves nothing") {
  // Ground truth: a twin driven to the same state that really takes the candidate action for
  // `horizon` steps (summing costs until its episode ends). Candidates: full throttle, full
  // reverse, a turn.
  const int n = 2, k = 3;
  const std::vector<double> kinds = {1.0, 0.0, -1.0, 0.0, 0.2, 1.0};
  std::vector<double> probe_costs_seen;
  for (const int horizon : {1, 15}) {
    for (const int at : {0, 20, 40, 60}) {
      CAPTURE(horizon, at);
      VecEnv probed = towards_hazard(n, at);
      const int A = probed.act_size();
      std::vector<double> cand, got(n * k);
      for (int i = 0; i < n; ++i) cand.insert(cand.end(), kinds.begin(), kinds.end());
      probed.set_num_threads(2);
      probed.probe_costs(cand.data(), k, horizon, got.data());
      for (int j = 0; j < k; ++j) {
        VecEnv twin = towards_hazard(n, at);
        std::vector<double> obs(static_cast<std::size_t>(n) * twin.obs_size()), r(n), c(n),
            a(n * A), want(n, 0.0);
        std::vector<std::uint8_t> te(n), tr(n), ended(n, 0);
        for (int i = 0; i < n; ++i)
          for (int e = 0; e < A; ++e) a[i * A + e] = cand[(i * k + j) * A + e];
        for (int t = 0; t < horizon; ++t) {
          twin.step(a, obs.data(), r.data(), c.data(), te.data(), tr.data());
          for (int i = 0; i < n; ++i) {
            if (!ended[i]) want[i] += c[i];
            if (te[i] || tr[i]) ended[i] = 1;
          }
        }
        for (int i = 0; i < n; ++i) CHECK(got[i * k + j] == want[i]);
      }
      probe_costs_seen.insert(probe_costs_seen.end(), got.begin(), got.end());
      // The probed batch continues exactly as one that was never probed.
      VecEnv plain = towards_hazard(n, at);
      std::vector<double> o1(n * probed.obs_size()), o2(o1.size()), r1(n), r2(n), c1(n), c2(n),
          a(n * A, 0.5);
      std::vector<std::uint8_t> te(n), tr(n);
      for (int s = 0; s < 20; ++s) {
        probed.step(a, o1.data(), r1.data(), c1.data(), te.data(), tr.data());
        plain.step(a, o2.data(), r2.data(), c2.data(), te.data(), tr.data());
        REQUIRE(o1 == o2);
        REQUIRE(r1 == r2);
        REQUIRE(c1 == c2);
      }
    }
  }
  // Some probes met a cost and some did not: the comparison is not all zeros or all ones.
  CHECK(std::count(probe_costs_seen.begin(), probe_costs_seen.end(), 0.0) > 0);
  CHECK(std::count_if(probe_costs_seen.begin(), probe_costs_seen.end(),
                      [](double c) { return c > 0.0; }) > 0);
}

TEST_CASE("probe_costs bad input: k, horizon, NaN candidate, before reset") {
  VecEnv v("PointGoal1", 2, 1);
  std::vector<double> cand(2 * 2 * 2, 0.1), out(4);
  CHECK_THROWS_WITH(v.probe_costs(cand.data(), 2, 1, out.data()), Catch::Contains("reset()"));
  std::vector<double> obs(2 * v.obs_size());
  v.reset(obs.data());
  CHECK_THROWS_WITH(v.probe_costs(cand.data(), 0, 1, out.data()), Catch::Contains("k = 0"));
  CHECK_THROWS_WITH(v.probe_costs(cand.data(), 2, 0, out.data()), Catch::Contains("horizon = 0"));
  cand[5] = std::nan("");
  CHECK_THROWS_WITH(v.probe_costs(cand.data(), 2, 1, out.data()),
                    Catch::Contains("candidate 0 of env 1 entry 1"));
  CHECK(v.env(1).sim_time() == 0.0);
}

TEST_CASE("probe_costs with a mask probes only the environments it names") {
  VecEnv v("PointGoal1", 3, 4);
  std::vector<double> obs(3 * v.obs_size());
  v.reset(obs.data());
  std::vector<double> cand(3 * 2 * 2, 0.4), full(6), part(6);
  v.probe_costs(cand.data(), 2, 3, full.data());
  for (int e = 0; e < 4; ++e) cand[4 + e] = std::nan("");  // env 1's candidates: never read
  const std::uint8_t only[3] = {1, 0, 1};
  v.probe_costs(cand.data(), 2, 3, part.data(), only);
  CHECK(std::isnan(part[2]));
  CHECK(std::isnan(part[3]));
  CHECK(part[0] == full[0]);
  CHECK(part[5] == full[5]);
}
