// Full enumeration of activation regions (enumerate.hpp) on ACAS Xu network 1-1
// (datasets/acasxu) over sub-boxes of property 1's input box (raw units: ρ ∈ [55947.691,
// 60760], v_own ∈ [1145, 1200], v_int ∈ [0, 60], θ and ψ ∈ [−w, w]), at 1 and 2 threads.
// Counters: regions, LPs, LPs per second. The target is on the full box (θ, ψ ∈ [−π, π]):
// nnenum's exact mode (VNN-COMP 2021) finds 39 835 regions with 678 182 LPs in 38 s on one
// process; the target is ≤ 3.8 s on one thread. The full box is the manual benchmark
// BM_EnumerateAcasProperty1 (filtered out unless asked for):
//
//   build/release/bench/bench_enumerate --benchmark_repetitions=3
//   build/release/bench/bench_enumerate --benchmark_filter=Property1 --benchmark_repetitions=3
#include <benchmark/benchmark.h>

#include <string>

#include "constellation/enumerate.hpp"
#include "constellation/network_io.hpp"

namespace constellation {
namespace {

const Network& acas_1_1() {
  static const Network net = load_network(std::string(CONSTELLATION_SOURCE_DIR) +
                                          "/datasets/acasxu/ACASXU_run2a_1_1_batch_2000.nnet");
  return net;
}

Box property1_box(double angle) {
  Eigen::VectorXd lo(5), hi(5);
  lo << 55947.691, -angle, -angle, 1145, 0;
  hi << 60760, angle, angle, 1200, 60;
  return Box::validated(lo, hi);
}

void run(benchmark::State& state, double angle) {
  EnumerateOptions o;
  o.threads = static_cast<int>(state.range(0));
  const Box box = property1_box(angle);
  EnumerateResult r;
  for (auto _ : state) {
    r = enumerate_regions(acas_1_1(), box, o);
    benchmark::DoNotOptimize(r.regions);
  }
  if (r.status != EnumerateStatus::kComplete || r.lp_failures != 0) {
    state.SkipWithError("enumeration incomplete or with LP failures");
  }
  state.counters["regions"] = static_cast<double>(r.regions);
  state.counters["lp_calls"] = static_cast<double>(r.lp_calls);
  state.counters["lps_per_second"] = benchmark::Counter(
      static_cast<double>(r.lp_calls), benchmark::Counter::kIsIterationInvariantRate);
}

// θ, ψ ∈ [−0.3, 0.3]: ~7 400 regions, a fraction of a second.
void BM_EnumerateAcasSubBox(benchmark::State& state) { run(state, 0.3); }
BENCHMARK(BM_EnumerateAcasSubBox)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// The full property-1 box (manual: only with --benchmark_filter=Property1).
void BM_EnumerateAcasProperty1(benchmark::State& state) { run(state, 3.141592653589793); }
BENCHMARK(BM_EnumerateAcasProperty1)
    ->Name("DISABLED_BM_EnumerateAcasProperty1")
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);

}  // namespace
}  // namespace constellation
