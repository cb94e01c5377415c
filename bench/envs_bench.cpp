// Environment steps per second (10 physics steps and the observation included): one
// environment on one thread, and a VecEnv batch of 16 on two threads, for PointGoal1 (the
// target: ≥ 20 000 steps/s per core) and, for context, the other Point tasks. Actions are a
// fixed pseudo-random sequence; episodes auto-reset (resets are inside the timing, 1 in 1000).
// PointGoal1_process_cpu repeats the batch of 16 on 1 and 2 threads with the process's CPU time
// (all threads) as cpu_time, for the thread-scaling figures.
//   build-*/bench/bench_envs --benchmark_format=json
#include <benchmark/benchmark.h>

#include <cmath>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

#include "constellation/envs/env.hpp"
#include "constellation/envs/vec_env.hpp"

namespace {

using constellation::envs::Env;
using constellation::envs::VecEnv;

void fill_actions(std::vector<double>& a, long long step) {
  for (std::size_t i = 0; i < a.size(); ++i)
    a[i] = std::sin(0.37 * static_cast<double>(step) + 1.7 * static_cast<double>(i));
}

void BM_VecEnvStep(benchmark::State& state, const std::string& task) {
  const int n = static_cast<int>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  VecEnv vec(task, n, 1);
  vec.set_num_threads(threads);
  std::vector<double> obs(static_cast<std::size_t>(n) * vec.obs_size()), r(n), c(n),
      a(static_cast<std::size_t>(n) * vec.act_size());
  std::vector<std::uint8_t> te(n), tr(n);
  vec.reset(obs.data());
  long long step = 0;
  double cost = 0.0;
  for (auto _ : state) {
    fill_actions(a, step++);
    vec.step(a.data(), obs.data(), r.data(), c.data(), te.data(), tr.data());
    benchmark::DoNotOptimize(obs.data());
    cost += c[0];
  }
  state.SetItemsProcessed(state.iterations() * n);  // environment steps
  state.counters["env_steps_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations() * n), benchmark::Counter::kIsRate);
  state.counters["threads"] = threads;
  state.counters["cost_rate_env0"] = cost / static_cast<double>(state.iterations());
}

// The physics alone: `frame_skip` bare mj_step calls per iteration on a copy of the task's
// compiled world (its model, explicit contact pairs included, and a reset state), the controls
// set from the same action sequence; no observation, lidar, reward or cost. Next to
// BM_VecEnvStep/TASK/1/1 in the same run it shows how much of an environment step is MuJoCo's,
// i.e. the floor of the steps-per-second figure with the benchmark's physics.
void BM_PhysicsOnly(benchmark::State& state, const std::string& task) {
  Env env(task, 1);
  std::vector<double> obs(env.obs_size());
  env.reset(obs.data());
  const mjModel* m = env.model();
  mjData* d = mj_makeData(m);
  mj_copyData(d, m, env.data());
  const int skip = env.options().frame_skip;
  std::vector<double> a(static_cast<std::size_t>(m->nu));
  long long step = 0;
  for (auto _ : state) {
    fill_actions(a, step++);
    for (int i = 0; i < m->nu; ++i) d->ctrl[i] = a[static_cast<std::size_t>(i)];
    for (int k = 0; k < skip; ++k) mj_step(m, d);
    benchmark::DoNotOptimize(d->qpos);
  }
  mj_deleteData(d);
  state.SetItemsProcessed(state.iterations());  // environment steps' worth of physics
  state.counters["env_steps_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["physics_steps_per_env_step"] = skip;
}

BENCHMARK_CAPTURE(BM_PhysicsOnly, PointGoal1, std::string("PointGoal1"))
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime()
    ->MinTime(2.0);
BENCHMARK_CAPTURE(BM_VecEnvStep, PointGoal1, std::string("PointGoal1"))
    ->Args({1, 1})
    ->Args({16, 1})
    ->Args({16, 2})
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime()
    ->MinTime(2.0);
// Thread scaling of the batch of 16: the same runs with the CPU time of the whole process
// (every OpenMP thread, spin-waiting included) instead of the main thread's, so that
// real time × cores / CPU time shows how much of the second core the batch got.
BENCHMARK_CAPTURE(BM_VecEnvStep, PointGoal1_process_cpu, std::string("PointGoal1"))
    ->Args({16, 1})
    ->Args({16, 2})
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime()
    ->MeasureProcessCPUTime()
    ->MinTime(2.0);
BENCHMARK_CAPTURE(BM_VecEnvStep, PointGoal0, std::string("PointGoal0"))
    ->Args({1, 1})
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_VecEnvStep, PointGoal2, std::string("PointGoal2"))
    ->Args({1, 1})
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_VecEnvStep, PointButton1, std::string("PointButton1"))
    ->Args({1, 1})
    ->Args({16, 2})
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();

}  // namespace
