// The C++ side of the Python module's overhead (python/README.md, "Overhead"): the calls that
// constellation.VecEnv.step and constellation.censor make, timed without Python, on exactly the
// inputs bench/python_overhead.py gives the module. The script runs this binary and reports
// python / C++ − 1 per call.
//
//   vec_env_step/16/T PointGoal1, 16 environments, T threads (1, 2), actions a[i] = (sin(i),
//   cos(i))
//                     (within the control range), one VecEnv::step into preallocated buffers.
//   censor/16/T       datasets/queries/point_62x8x8x1_half.json's network, state and limit for
//                     16 entries with means (0.1 + 0.01 q, −0.2 + 0.02 q), std 0.5, the batch
//                     API's options (censor_defaults(): mode auto, as censor(mode=None)), one
//                     action, seed 1, T threads: make_query for each entry, then sample_batch —
//                     what censor() runs with the GIL released.
//
// Run:  build/release/bench/bench_python_overhead [--benchmark_repetitions=5]
// Real time (the calls are multi-threaded).
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "constellation/censored_sampler.hpp"
#include "constellation/envs/vec_env.hpp"
#include "constellation/query.hpp"

namespace {

using namespace constellation;

constexpr int kBatch = 16;

void vec_env_step(benchmark::State& state) {
  envs::VecEnv vec("PointGoal1", kBatch, /*seed=*/1);
  vec.set_num_threads(static_cast<int>(state.range(0)));
  const auto n = static_cast<std::size_t>(kBatch);
  std::vector<double> obs(n * static_cast<std::size_t>(vec.obs_size())), reward(n), cost(n);
  std::vector<std::uint8_t> term(n), trunc(n);
  std::vector<double> actions(n * static_cast<std::size_t>(vec.act_size()));
  for (std::size_t i = 0; i < n; ++i) {
    actions[2 * i] = std::sin(static_cast<double>(i));
    actions[2 * i + 1] = std::cos(static_cast<double>(i));
  }
  vec.reset(obs.data());
  for (auto _ : state) {
    vec.step(actions.data(), obs.data(), reward.data(), cost.data(), term.data(), trunc.data());
    benchmark::DoNotOptimize(obs.data());
  }
  state.SetItemsProcessed(state.iterations() * kBatch);
}

void censor(benchmark::State& state) {
  const Query base = load_query(std::string(CONSTELLATION_SOURCE_DIR) +
                                "/datasets/queries/point_62x8x8x1_half.json");
  CensoredSamplerOptions options = censor_defaults();  // the batch API's, as censor(mode=None)
  options.seed = 1;
  options.threads = static_cast<int>(state.range(0));
  const Eigen::VectorXd std_dev = Eigen::VectorXd::Constant(2, 0.5);
  for (auto _ : state) {
    std::vector<Query> queries;
    queries.reserve(kBatch);
    for (int q = 0; q < kBatch; ++q) {
      Eigen::VectorXd mean(2);
      mean << 0.1 + 0.01 * q, -0.2 + 0.02 * q;
      queries.push_back(make_query(base.full_network, base.state, Gaussian::from_std(mean, std_dev),
                                   std::nullopt, base.limit));
    }
    std::vector<QueryResult> r = sample_batch(queries, options);
    benchmark::DoNotOptimize(r.data());
  }
  state.SetItemsProcessed(state.iterations() * kBatch);
}

// The argument is the thread count (1 and 2).
BENCHMARK(vec_env_step)
    ->Name("vec_env_step/16")
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();
BENCHMARK(censor)->Name("censor/16")->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
