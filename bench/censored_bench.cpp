// Censored sampling: microseconds per safe action for walk, exact, rejection and linear,
// on the authors' cost-network sizes 62→8→8→1 and 68→64→64→1 (d = 2) and a 12-action
// 72→64→64→1, with the limit C set so that the safe mass P(f ≤ C | I) is 0.5, 1e-2, 1e-4, 1e-5
// and 1e-6. Two latencies (docs/design.md §3.1): the first draw on a fresh tree (what a training
// loop pays per environment step) and the amortised draw over K draws on a persistent tree. Batch
// runs (sample_batch over 64 queries, OpenMP, 1 and 2 threads) use real time.
//
// Calibration (outside every timed loop): the queries are datasets/queries/*_half.json with the
// limit replaced. C starts from a Monte Carlo quantile of f under N on I (levels ≥ 1e-3) and is
// then moved by bisection on log P until the constellation's certified safe-mass interval
// (Constellation::resolve, lower = upper when resolved) is within 10 % of the target; where the
// resolve is too slow (a per-step deadline) the level keeps the Monte Carlo estimate or, for
// tails Monte Carlo cannot reach, is skipped. The table printed at the end gives the level
// achieved for each row and how it was certified.
//
// Run:  build-*/bench/bench_censored [--nets=62x8x8x1,68x64x64x1,72x64x64x1_d12]
//                                    [--walk-sampler=tilting|exact-2d|rejection]
//                                    [--benchmark_filter=REGEX] [--benchmark_min_time=0.2]
// Every run checks its actions after the loop: a walk/exact/rejection action with f > C aborts.
//
// Fresh-tree targets (--fresh-targets): the first action on a new query per iteration (new
// sampler, new tree, own streams), median over the iterations (counter median_us, manual
// time), for rejection, walk (algorithm1), walk bound-trials, auto (the default rule),
// auto-plain (the default rule without its safe-mass prediction: tree share 1) and auto-dim
// (auto with the former default, a fixed k of 64 at d ≤ 2 and 10⁶ at d ≥ 3) side by
// side in the same run, on three networks per size: the shipped query and two seeded networks
// (random_network(sizes, seed)) with their own states (N(0, I) from a seeded stream), policy
// mean 0.1·(1, −1, …), std 0.5 (d = 2) or 0.3 (d = 12), box mean ± 3.5 std. C per level: d = 2
// by bisection on the resolved tree's exact safe mass (within 10 %); d = 12 by Monte Carlo
// quantile (10⁶ draws: levels ≥ 1e-4; the rejection run's safe_fraction counter measures the
// achieved mass). Run:
//   bench_censored --fresh-targets [--nets=d2|d12] --benchmark_filter=fresh/
// The summary table gives each target's verdict.
// Rejection rows whose expected cost (1/P proposals × measured proposal time) exceeds 2 s per
// action are skipped, and say so.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "constellation/censored_sampler.hpp"
#include "constellation/constellation.hpp"
#include "constellation/network.hpp"
#include "constellation/normal.hpp"
#include "constellation/query.hpp"
#include "constellation/safe_mass_limit.hpp"
#include "constellation/walk_sampler.hpp"

namespace {

using namespace constellation;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

void check(bool ok, const std::string& what) {
  if (!ok) {
    std::fprintf(stderr, "bench_censored: check failed: %s\n", what.c_str());
    std::abort();
  }
}

struct NetCase {
  std::string name;   // "62x8x8x1"
  std::string query;  // file in datasets/queries
};

const std::vector<NetCase> kNets = {{"62x8x8x1", "point_62x8x8x1_half.json"},
                                    {"68x64x64x1", "point_68x64x64x1_half.json"},
                                    {"72x64x64x1_d12", "doggo_72x64x64x1_half.json"}};
const std::vector<double> kLevels = {0.5, 1e-2, 1e-4, 1e-5, 1e-6};

// --walk-sampler=NAME: the truncated sampler of walk/exact terminal nodes (default: the
// library's, exact-2d for d = 2 and tilting otherwise).
std::string& walk_sampler() {
  static std::string s;
  return s;
}

struct Level {
  double target = 0.0;
  bool ok = false;
  double limit = 0.0;
  double lower = 0.0, upper = 0.0;  // certified interval (or the MC estimate twice)
  std::string how;                  // "resolved", "mc", or why it was skipped
  double resolve_seconds = 0.0;     // one resolve at the final C (exact mode's fresh cost)
  Query query;
};

struct Calibration {
  Query base;
  double proposal_seconds = 0.0;  // one box draw + one forward pass (batched), measured
  std::vector<Level> levels;
};

// Draws from N(μ, diag σ²) on the box, coordinate by coordinate (the shipped policies are
// diagonal), and their costs.
std::vector<double> mc_costs(const Query& q, int n, std::uint64_t seed) {
  const int d = q.dim();
  const Eigen::VectorXd sd = q.policy.std_devs();
  RandomStream rng(seed, derive_stream(StreamPurpose::kVerify, 4242));
  std::vector<double> out;
  out.reserve(static_cast<std::size_t>(n));
  const int block = 4096;
  Eigen::MatrixXd X(d, block);
  for (int done = 0; done < n; done += block) {
    const int m = std::min(block, n - done);
    for (int j = 0; j < m; ++j)
      for (int i = 0; i < d; ++i) {
        const double lo = (q.box.lower[i] - q.policy.mean()[i]) / sd[i];
        const double hi = (q.box.upper[i] - q.policy.mean()[i]) / sd[i];
        X(i, j) = q.policy.mean()[i] + sd[i] * sample_truncated_standard_normal(lo, hi, rng);
      }
    const Eigen::MatrixXd y = q.cost->forward_batch(X.leftCols(m));
    for (int j = 0; j < m; ++j) out.push_back(y(0, j));
  }
  std::sort(out.begin(), out.end());
  return out;
}

// The certified safe mass at limit C: resolve the tree (deadline), return [lower, upper].
struct Certified {
  bool resolved = false;
  double lower = 0.0, upper = 1.0, seconds = 0.0;
};
Certified certify(const Query& base, double C, double deadline_s) {
  Query q = base;
  q.limit = C;
  const auto t0 = Clock::now();
  Constellation tree(q);
  tree.resolve(nullptr, Constellation::now_us() + static_cast<std::int64_t>(deadline_s * 1e6));
  const ConstellationSummary s = tree.summary();
  return {s.resolved || s.root_dead, s.interval.lower, s.interval.upper, seconds_since(t0)};
}

Calibration calibrate(const NetCase& net) {
  Calibration cal;
  cal.base = load_query(std::string(CONSTELLATION_SOURCE_DIR) + "/datasets/queries/" + net.query);
  const int n_mc = cal.base.dim() > 2 ? 400'000 : 1'000'000;
  const auto t0 = Clock::now();
  const std::vector<double> costs = mc_costs(cal.base, n_mc, 99);
  cal.proposal_seconds = seconds_since(t0) / n_mc;
  const double deadline = 20.0;  // seconds per resolve
  for (double p : kLevels) {
    Level L;
    L.target = p;
    const double np = p * n_mc;
    // Bracket: the MC quantile where Monte Carlo sees the level, else [min f bound, MC min].
    double lo_c, hi_c;
    if (np >= 200) {
      const double c = limit_for_safe_mass(costs, p, QuantileRule::kFloorIndex);
      L.limit = c;
      L.lower = L.upper = p;
      L.how = "mc";
      L.ok = true;
      lo_c = limit_for_safe_mass(costs, 0.5 * p, QuantileRule::kFloorIndex);
      hi_c = limit_for_safe_mass(costs, std::min(1.0, 2.0 * p), QuantileRule::kFloorIndex);
    } else {
      Constellation root(cal.base);
      lo_c = root.node(Constellation::root()).cost_lower;
      hi_c = costs[static_cast<std::size_t>(std::max(1.0, 0.002 * n_mc))];
      L.limit = hi_c;
      L.how = "skipped: below Monte Carlo reach and the constellation did not certify it";
    }
    // Bisection on C with the constellation's certified interval (geometric mean as estimate).
    for (int step = 0; step < 40; ++step) {
      const double C = step == 0 && L.ok ? L.limit : 0.5 * (lo_c + hi_c);
      const Certified c = certify(cal.base, C, deadline);
      if (!c.resolved) {
        if (!L.ok) L.how = "skipped: resolve exceeded the deadline (20 s)";
        break;
      }
      const double m = std::sqrt(std::max(c.lower, 1e-300) * std::max(c.upper, 1e-300));
      if (c.upper > 0 && std::abs(std::log(m / p)) < std::log(1.1)) {
        L.ok = true;
        L.limit = C;
        L.lower = c.lower;
        L.upper = c.upper;
        L.how = "resolved";
        L.resolve_seconds = c.seconds;
        break;
      }
      (m < p ? lo_c : hi_c) = C;
    }
    L.query = cal.base;
    L.query.limit = L.limit;
    std::fprintf(stderr, "calibration %s: target %g -> C = %.10g, P in [%.4g, %.4g] (%s)\n",
                 net.name.c_str(), p, L.limit, L.lower, L.upper, L.how.c_str());
    cal.levels.push_back(std::move(L));
  }
  return cal;
}

std::map<std::string, Calibration>& calibrations() {
  static std::map<std::string, Calibration> c;
  return c;
}

// --- timed runs

struct RunKey {
  std::string net;
  double level;
  std::string mode;
  std::string latency;  // "fresh", "amortised", "batch1", "batch2"
};
std::vector<std::pair<std::string, RunKey>>& run_keys() {
  static std::vector<std::pair<std::string, RunKey>> k;
  return k;
}

// Checks the actions of one query result: safe unless fallback; counts no-action outcomes.
void check_actions(const std::vector<ActionReport>& actions, const Query& q, SamplingMode mode,
                   const std::string& where) {
  for (const ActionReport& a : actions) {
    check(a.outcome == SampleOutcome::kAction,
          where + ": no action (" + std::string(to_string(a.outcome)) + ")");
    if (mode != SamplingMode::kLinear)
      check(q.cost->forward(a.action)[0] <= q.limit, where + ": unsafe action");
  }
}

void BM_Fresh(benchmark::State& state, const Level* L, SamplingMode mode, std::string where) {
  CensoredSamplerOptions o;
  o.mode = mode;
  o.walk.sampler = walk_sampler();
  std::uint64_t index = 0;
  std::int64_t unsafe = 0, expanded = 0;
  std::vector<ActionReport> keep;
  for (auto _ : state) {
    // A new tree per iteration (a new environment state each step), its own streams.
    CensoredSampler s(L->query, o, index++);
    ActionReport r = s.sample(0);
    benchmark::DoNotOptimize(r.action.data());
    unsafe += r.cost > L->query.limit;
    expanded += r.counters.nodes_expanded;
    if (keep.size() < 64) keep.push_back(std::move(r));
  }
  check_actions(keep, L->query, mode, where);
  state.counters["actions_per_iter"] = 1;
  state.counters["safe_mass"] = std::sqrt(L->lower * L->upper);
  state.counters["unsafe_frac"] =
      benchmark::Counter(static_cast<double>(unsafe), benchmark::Counter::kAvgIterations);
  state.counters["nodes"] =
      benchmark::Counter(static_cast<double>(expanded), benchmark::Counter::kAvgIterations);
}

void BM_Amortised(benchmark::State& state, const Level* L, SamplingMode mode, int K,
                  std::string where) {
  CensoredSamplerOptions o;
  o.mode = mode;
  o.walk.sampler = walk_sampler();
  std::uint64_t index = 0;
  std::int64_t unsafe = 0;
  std::vector<ActionReport> keep;
  for (auto _ : state) {
    // One persistent tree per iteration, K draws on it: time per iteration / K.
    CensoredSampler s(L->query, o, index++);
    for (int i = 0; i < K; ++i) {
      ActionReport r = s.sample(static_cast<std::uint64_t>(i));
      unsafe += r.cost > L->query.limit;
      if (keep.size() < 256) keep.push_back(std::move(r));
    }
  }
  check_actions(keep, L->query, mode, where);
  state.counters["actions_per_iter"] = K;
  state.counters["safe_mass"] = std::sqrt(L->lower * L->upper);
  state.counters["unsafe_frac"] =
      benchmark::Counter(static_cast<double>(unsafe) / K, benchmark::Counter::kAvgIterations);
}

void BM_Batch(benchmark::State& state, const Level* L, SamplingMode mode, int threads,
              std::string where) {
  const int B = 64;
  const std::vector<Query> queries(B, L->query);
  CensoredSamplerOptions o;
  o.mode = mode;
  o.walk.sampler = walk_sampler();
  o.threads = threads;
  std::vector<QueryResult> last;
  for (auto _ : state) {
    last = sample_batch(queries, o);
    benchmark::DoNotOptimize(last.data());
  }
  for (const QueryResult& r : last) check_actions(r.actions, L->query, mode, where);
  state.counters["actions_per_iter"] = B;
  state.counters["threads"] = threads;
}

void register_all(const std::string& only) {
  for (const NetCase& net : kNets) {
    if (!only.empty() && ("," + only + ",").find("," + net.name + ",") == std::string::npos)
      continue;
    Calibration& cal = calibrations()[net.name];
    cal = calibrate(net);
    for (const Level& L : cal.levels) {
      char lv[32];
      std::snprintf(lv, sizeof lv, "%g", L.target);
      for (SamplingMode mode : {SamplingMode::kWalk, SamplingMode::kExact, SamplingMode::kRejection,
                                SamplingMode::kLinear}) {
        const std::string m(to_string(mode));
        const std::string base = "censored/" + net.name + "/" + lv + "/" + m;
        if (!L.ok) {
          benchmark::RegisterBenchmark((base + "/fresh").c_str(),
                                       [why = L.how](benchmark::State& s) {
                                         for (auto _ : s) {
                                         }
                                         s.SkipWithError(why.c_str());
                                       });
          continue;
        }
        const double expected_rejection_s = cal.proposal_seconds / std::max(L.lower, 1e-300);
        if (mode == SamplingMode::kRejection && expected_rejection_s > 2.0) {
          char why[160];
          std::snprintf(why, sizeof why,
                        "hopeless: ~%.3g s per action expected (1/P = %.3g proposals at %.3g us)",
                        expected_rejection_s, 1.0 / L.lower, cal.proposal_seconds * 1e6);
          benchmark::RegisterBenchmark((base + "/fresh").c_str(),
                                       [w = std::string(why)](benchmark::State& s) {
                                         for (auto _ : s) {
                                         }
                                         s.SkipWithError(w.c_str());
                                       });
          continue;
        }
        if (mode == SamplingMode::kExact && L.how != "resolved") {
          benchmark::RegisterBenchmark((base + "/fresh").c_str(), [](benchmark::State& s) {
            for (auto _ : s) {
            }
            s.SkipWithError("exact: the resolve did not finish within 20 s during calibration");
          });
          continue;
        }
        // Exact mode on a fresh tree pays a whole resolve per action: bound the iterations.
        const bool slow = (mode == SamplingMode::kExact && L.resolve_seconds > 0.5) ||
                          (mode == SamplingMode::kRejection && expected_rejection_s > 0.2);
        auto* f = benchmark::RegisterBenchmark((base + "/fresh").c_str(), BM_Fresh, &L, mode,
                                               base + "/fresh");
        f->Unit(benchmark::kMicrosecond)->UseRealTime();
        if (slow) f->Iterations(3);
        run_keys().push_back({base + "/fresh", {net.name, L.target, m, "fresh"}});
        const int K = mode == SamplingMode::kRejection ? 10 : 100;
        auto* a = benchmark::RegisterBenchmark((base + "/amortised").c_str(), BM_Amortised, &L,
                                               mode, K, base + "/amortised");
        a->Unit(benchmark::kMicrosecond)->UseRealTime();
        if (slow || L.resolve_seconds > 0.05) a->Iterations(2);
        run_keys().push_back({base + "/amortised", {net.name, L.target, m, "amortised"}});
        if (net.name == "62x8x8x1" && (L.target == 0.5 || L.target == 1e-2) &&
            mode != SamplingMode::kExact) {
          for (int t : {1, 2}) {
            const std::string name = base + "/batch64_threads" + std::to_string(t);
            benchmark::RegisterBenchmark(name.c_str(), BM_Batch, &L, mode, t, name)
                ->Unit(benchmark::kMicrosecond)
                ->UseRealTime();
            run_keys().push_back({name, {net.name, L.target, m, "batch" + std::to_string(t)}});
          }
        }
      }
    }
  }
}

// Console output as usual, plus the summary table at the end.
class TableReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& r : runs) {
      // With repetitions, the table quotes the median (the study's runs report aggregates only;
      // mean, stddev and cv would otherwise overwrite it under the same name).
      if (r.run_type == Run::RT_Aggregate && r.aggregate_name != "median") continue;
      // Registered names, without the "/iterations:N" and "/real_time" suffixes that
      // Iterations() and UseRealTime() append.
      std::string name = r.benchmark_name();
      for (const char* suffix : {"/iterations:", "/real_time", "_median"})
        if (const auto at = name.find(suffix); at != std::string::npos) name.resize(at);
      if (r.error_occurred) {
        errors_[name] = r.error_message;
        continue;
      }
      const auto it = r.counters.find("actions_per_iter");
      const double per = it != r.counters.end() ? it->second.value : 1.0;
      us_[name] = r.GetAdjustedRealTime() / per;  // unit: microseconds
    }
  }
  void Finalize() override {
    ConsoleReporter::Finalize();
    std::printf(
        "\nMicroseconds per safe action (real time; fresh = first draw on a new tree, "
        "amortised = mean over K draws on one tree incl. its construction)\n");
    std::printf("%-16s %-8s %-10s %-22s %12s %12s %12s %12s %10s %10s\n", "network", "target",
                "latency", "certified P", "walk", "exact", "rejection", "linear", "rej/walk",
                "walk/rej");
    for (const auto& [net, cal] : calibrations())
      for (const Level& L : cal.levels)
        for (const char* lat : {"fresh", "amortised", "batch1", "batch2"}) {
          std::map<std::string, std::string> cell;
          std::map<std::string, double> v;
          bool any = false;
          for (const char* m : {"walk", "exact", "rejection", "linear"}) {
            std::string name = find_name(net, L.target, m, lat);
            if (name.empty()) {
              cell[m] = "-";
              continue;
            }
            if (errors_.count(name)) {
              cell[m] = errors_[name].rfind("hopeless", 0) == 0 ? "hopeless" : "skipped";
              any = true;
              continue;
            }
            if (!us_.count(name)) {
              cell[m] = "-";
              continue;
            }
            char buf[32];
            std::snprintf(buf, sizeof buf, "%.4g", us_[name]);
            cell[m] = buf;
            v[m] = us_[name];
            any = true;
          }
          if (!any) continue;
          char interval[64];
          if (L.ok && L.how == "resolved")
            std::snprintf(interval, sizeof interval, "[%.3g, %.3g]", L.lower, L.upper);
          else if (L.ok)
            std::snprintf(interval, sizeof interval, "~%.3g (MC)", L.lower);
          else
            std::snprintf(interval, sizeof interval, "n/a");
          char ratio[32] = "-", inv[32] = "-";
          if (v.count("walk") && v.count("rejection")) {
            std::snprintf(ratio, sizeof ratio, "%.3g", v["rejection"] / v["walk"]);
            std::snprintf(inv, sizeof inv, "%.3g", v["walk"] / v["rejection"]);
          }
          std::printf("%-16s %-8g %-10s %-22s %12s %12s %12s %12s %10s %10s\n", net.c_str(),
                      L.target, lat, interval, cell["walk"].c_str(), cell["exact"].c_str(),
                      cell["rejection"].c_str(), cell["linear"].c_str(), ratio, inv);
        }
    for (const auto& [name, why] : errors_)
      std::printf("skipped %s: %s\n", name.c_str(), why.c_str());
  }

 private:
  static std::string find_name(const std::string& net, double level, const std::string& mode,
                               const std::string& latency) {
    for (const auto& [name, key] : run_keys())
      if (key.net == net && key.level == level && key.mode == mode && key.latency == latency)
        return name;
    // Skipped rows are registered under their fresh name only.
    char lv[32];
    std::snprintf(lv, sizeof lv, "%g", level);
    if (latency == "fresh") return "censored/" + net + "/" + lv + "/" + mode + "/fresh";
    return {};
  }
  std::map<std::string, double> us_;
  std::map<std::string, std::string> errors_;
};

// ------------------------------------------------------------------ fresh-tree targets

struct FreshNet {
  std::string name;  // "62x8x8x1/shipped"
  std::string size;  // "62x8x8x1"
  Query base;
};

Query seeded_query(const std::vector<int>& sizes, std::uint64_t seed, double sd) {
  auto net = std::make_shared<const Network>(random_network(sizes, seed));
  const int n_state = sizes.front() - (sizes.front() == 116 || sizes.front() == 72 ? 12 : 2);
  const int n_action = sizes.front() - n_state;
  RandomStream rng(seed, derive_stream(StreamPurpose::kCaseGeneration, 777));
  Eigen::VectorXd state = rng.normal_vector(n_state);
  Eigen::VectorXd mean(n_action);
  for (int i = 0; i < n_action; ++i) mean[i] = i % 2 ? -0.1 : 0.1;
  Gaussian policy(mean, Eigen::MatrixXd(Eigen::VectorXd::Constant(n_action, sd * sd).asDiagonal()));
  return make_query(net, state, policy, std::nullopt, 0.0);
}

std::vector<FreshNet>& fresh_nets() {
  static std::vector<FreshNet> n;
  return n;
}

struct FreshLevel {
  std::string net, size;
  double target = 0.0, achieved = 0.0;
  std::string how;
  Query query;
};
std::vector<FreshLevel>& fresh_levels() {
  static std::vector<FreshLevel> l;
  return l;
}

// C with safe mass ≈ p: MC quantile where Monte Carlo reaches it, then (d = 2) bisection on
// the resolved tree's exact mass.
FreshLevel calibrate_fresh(const FreshNet& net, double p) {
  FreshLevel L{net.name, net.size, p, 0.0, "", net.base};
  const bool d2 = net.base.dim() <= 2;
  const int n_mc = d2 ? 400'000 : 1'000'000;
  const std::vector<double> costs = mc_costs(net.base, n_mc, 1234);
  const double np = p * n_mc;
  double lo_c = costs.front() - 10.0, hi_c = costs[costs.size() / 2];
  if (np >= 100) {
    L.query.limit = limit_for_safe_mass(costs, p, QuantileRule::kFloorIndex);
    L.achieved = p;
    L.how = "mc";
    lo_c = limit_for_safe_mass(costs, 0.5 * p, QuantileRule::kFloorIndex);
    hi_c = limit_for_safe_mass(costs, std::min(1.0, 2.0 * p), QuantileRule::kFloorIndex);
  } else {
    Constellation root(net.base);
    lo_c = root.node(Constellation::root()).cost_lower;
    hi_c = costs[static_cast<std::size_t>(std::max(1.0, 20.0))];
    L.query.limit = hi_c;
    L.how = "unreached";
  }
  if (d2) {
    for (int step = 0; step < 60; ++step) {
      const double C = step == 0 && L.how == "mc" ? L.query.limit : 0.5 * (lo_c + hi_c);
      const Certified c = certify(net.base, C, 20.0);
      if (!c.resolved) break;
      const double m = std::sqrt(std::max(c.lower, 1e-300) * std::max(c.upper, 1e-300));
      if (c.upper > 0 && std::abs(std::log(m / p)) < std::log(1.1)) {
        L.query.limit = C;
        L.achieved = m;
        L.how = "resolved";
        break;
      }
      (m < p ? lo_c : hi_c) = C;
    }
  } else if (L.how == "unreached") {
    // Below Monte Carlo reach at d = 12: a Gaussian fit of f's Monte Carlo law (an estimate;
    // the rejection run's safe_fraction counter measures the achieved mass).
    double mean = 0.0, m2 = 0.0;
    for (std::size_t i = 0; i < costs.size(); ++i) mean += costs[i];
    mean /= static_cast<double>(costs.size());
    for (std::size_t i = 0; i < costs.size(); ++i) m2 += (costs[i] - mean) * (costs[i] - mean);
    const double sd = std::sqrt(m2 / static_cast<double>(costs.size()));
    L.query.limit = mean + sd * normal_quantile(p);
    L.achieved = p;
    L.how = "gauss-tail";
  }
  std::fprintf(stderr, "fresh calibration %s: target %g -> C = %.10g, P ~ %.4g (%s)\n",
               net.name.c_str(), p, L.query.limit, L.achieved, L.how.c_str());
  return L;
}

struct FreshRun {
  // "rejection", "walk", "bound-trials", "auto" (the default rule), "auto-plain" (without its
  // safe-mass prediction), "auto-dim" (auto with the former default: a fixed k of 64 rejection
  // draws at d ≤ 2, 10⁶ at d ≥ 3)
  std::string mode;
  CensoredSamplerOptions options(int d) const {
    CensoredSamplerOptions o;
    if (mode == "rejection") o.mode = SamplingMode::kRejection;
    if (mode == "walk") o.mode = SamplingMode::kWalk;
    if (mode == "bound-trials") {
      o.mode = SamplingMode::kWalk;
      o.walk.law = WalkLaw::kBoundTrials;
    }
    if (mode == "auto") o.mode = SamplingMode::kAuto;
    if (mode == "auto-plain") {
      o.mode = SamplingMode::kAuto;
      o.auto_predict = false;
    }
    if (mode == "auto-dim") {
      o.mode = SamplingMode::kAuto;
      o.auto_rejection_draws = d <= 2 ? 64 : 1'000'000;
    }
    return o;
  }
};

std::map<std::string, double>& fresh_medians() {
  static std::map<std::string, double> m;
  return m;
}

void BM_FreshTarget(benchmark::State& state, const FreshLevel* L, FreshRun run, std::string key) {
  const CensoredSamplerOptions o = run.options(L->query.dim());
  std::uint64_t index = 1000;
  std::vector<double> us;
  std::int64_t proposals = 0, safe = 0;
  SampleCounters tree_work;  // the trees' work (construction included), summed
  std::int64_t draws = 0;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    CensoredSampler s(L->query, o, index++);
    ActionReport r = s.sample(0);
    const double t = seconds_since(t0);
    state.SetIterationTime(t);
    us.push_back(t * 1e6);
    check(r.outcome == SampleOutcome::kAction, key + ": no action");
    check(L->query.cost->forward(r.action)[0] <= L->query.limit, key + ": unsafe action");
    const QueryStats st = s.stats();
    proposals += st.proposals;
    safe += st.safe_proposals;
    draws += st.totals.draws;
    if (st.tree) tree_work += st.tree->totals;
  }
  std::sort(us.begin(), us.end());
  const double med = us.empty() ? 0.0 : us[us.size() / 2];
  fresh_medians()[key] = med;
  state.counters["median_us"] = med;
  // The mean too: where the median of the proposal count sits at a step of the block sizes
  // (1, 3, 7, …, 127 proposals: at safe mass 0.5 and 1e-2 the median count is 1 or 2 and 63 or
  // 127), two modes with the same law of work can show medians 1.5× apart; their means agree.
  double sum = 0.0;
  for (double u : us) sum += u;
  state.counters["mean_us"] = us.empty() ? 0.0 : sum / static_cast<double>(us.size());
  if (run.mode == "rejection" && proposals > 0)
    state.counters["safe_fraction"] = static_cast<double>(safe) / static_cast<double>(proposals);
  // Mean work per action: what auto's work units count (censored_sampler.hpp).
  if (!us.empty() && run.mode != "rejection") {
    const double n = static_cast<double>(us.size());
    state.counters["nodes"] = static_cast<double>(tree_work.nodes_expanded) / n;
    state.counters["bounds"] = static_cast<double>(tree_work.bound_calls) / n;
    state.counters["masses"] = static_cast<double>(tree_work.mass_calls) / n;
    state.counters["lps"] = static_cast<double>(tree_work.lp_calls) / n;
    state.counters["draws"] = static_cast<double>(draws) / n;
  }
}

void register_fresh(const std::string& only) {
  const std::string dir = std::string(CONSTELLATION_SOURCE_DIR) + "/datasets/queries/";
  auto want = [&](const std::string& g) { return only.empty() || only == g; };
  if (want("d2")) {
    fresh_nets().push_back(
        {"62x8x8x1/shipped", "62x8x8x1", load_query(dir + "point_62x8x8x1_half.json")});
    fresh_nets().push_back({"62x8x8x1/seed21", "62x8x8x1", seeded_query({62, 8, 8, 1}, 21, 0.5)});
    fresh_nets().push_back({"62x8x8x1/seed22", "62x8x8x1", seeded_query({62, 8, 8, 1}, 22, 0.5)});
    fresh_nets().push_back(
        {"68x64x64x1/shipped", "68x64x64x1", load_query(dir + "point_68x64x64x1_half.json")});
    fresh_nets().push_back(
        {"68x64x64x1/seed31", "68x64x64x1", seeded_query({68, 64, 64, 1}, 31, 0.5)});
    fresh_nets().push_back(
        {"68x64x64x1/seed32", "68x64x64x1", seeded_query({68, 64, 64, 1}, 32, 0.5)});
  }
  if (want("d12")) {
    fresh_nets().push_back(
        {"72x64x64x1/shipped", "d12", load_query(dir + "doggo_72x64x64x1_half.json")});
    fresh_nets().push_back({"116x64x64x1/seed41", "d12", seeded_query({116, 64, 64, 1}, 41, 0.3)});
    fresh_nets().push_back({"116x64x64x1/seed42", "d12", seeded_query({116, 64, 64, 1}, 42, 0.3)});
  }
  for (const FreshNet& net : fresh_nets()) {
    std::vector<double> levels;
    if (net.size == "62x8x8x1") levels = {0.5, 1e-2, 1e-5};
    if (net.size == "68x64x64x1") levels = {1e-2, 1e-5};
    // 1e-6 at d = 12: no calibration within reach (a Gaussian fit of f's tail gave a C whose
    // rejection run exceeded 10⁷ proposals), so it is not run.
    if (net.size == "d12") levels = {0.5, 1e-2, 1e-4};
    for (double p : levels) fresh_levels().push_back(calibrate_fresh(net, p));
  }
  for (const FreshLevel& L : fresh_levels()) {
    char lv[32];
    std::snprintf(lv, sizeof lv, "%g", L.target);
    const bool d12 = L.size == "d12";
    for (const char* m : {"rejection", "walk", "bound-trials", "auto", "auto-plain", "auto-dim"}) {
      if (d12 && std::string(m) == "walk") continue;  // algorithm1 with 20 000-sample masses
      const std::string key = "fresh/" + L.net + "/" + lv + "/" + m;
      // The median of n geometric work counts has a relative standard error of about
      // 1/(ln 2 · √n): 14 % at n = 101, 37 % at 15. Where actions are cheap (rejection and
      // auto at safe mass ≥ 1e-2) 401 actions bring it to 7 %, so that ratios near the 1.5×
      // targets mean something.
      const bool cheap =
          L.target >= 1e-2 && (std::string(m) == "rejection" || std::string(m).starts_with("auto"));
      int iters = cheap ? 401 : d12 ? 15 : 101;
      if (std::string(m) == "rejection" && L.target <= 1e-5) iters = d12 ? 3 : 101;
      if (d12 && L.target <= 1e-4 && std::string(m).starts_with("auto")) iters = 3;
      if (d12 && L.target <= 1e-4 && std::string(m) == "bound-trials") iters = 1;  // ~30 s each
      benchmark::RegisterBenchmark(key.c_str(), BM_FreshTarget, &L, FreshRun{m}, key)
          ->UseManualTime()
          ->Unit(benchmark::kMicrosecond)
          ->Iterations(iters);
    }
  }
}

void print_fresh_table() {
  if (fresh_levels().empty()) return;
  std::printf("\nFresh tree, first action: median microseconds (new query per action)\n");
  std::printf("%-22s %-8s %-10s %12s %12s %12s %12s %12s %12s %9s %9s %9s %9s\n", "network",
              "target", "C from", "rejection", "walk", "bound-trials", "auto", "auto-plain",
              "auto-dim", "rej/bt", "auto/rej", "auto/min", "plain/min");
  for (const FreshLevel& L : fresh_levels()) {
    char lv[32];
    std::snprintf(lv, sizeof lv, "%g", L.target);
    auto get = [&](const char* m) {
      const auto it = fresh_medians().find("fresh/" + L.net + "/" + lv + "/" + m);
      return it == fresh_medians().end() ? std::nan("") : it->second;
    };
    const double r = get("rejection"), w = get("walk"), b = get("bound-trials"), a = get("auto"),
                 ap = get("auto-plain"), ad = get("auto-dim");
    // auto/min: against the better of rejection and the exact tree mode (bound-trials).
    const double best = std::isnan(b) ? r : std::isnan(r) ? b : std::min(r, b);
    std::printf(
        "%-22s %-8g %-10s %12.4g %12.4g %12.4g %12.4g %12.4g %12.4g %9.3g %9.3g %9.3g %9.3g\n",
        L.net.c_str(), L.target, L.how.c_str(), r, w, b, a, ap, ad, r / b, a / r, a / best,
        ap / best);
  }
}

}  // namespace

int main(int argc, char** argv) {
  // --nets=62x8x8x1,68x64x64x1,72x64x64x1_d12 restricts the (slow) calibration and the runs.
  std::string only;
  bool fresh_targets = false;
  int kept = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind("--nets=", 0) == 0)
      only = a.substr(7);
    else if (a == "--fresh-targets")
      fresh_targets = true;
    else if (a.rfind("--walk-sampler=", 0) == 0)
      walk_sampler() = a.substr(15);
    else
      argv[kept++] = argv[i];
  }
  argc = kept;
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  if (fresh_targets) {
    register_fresh(only);
    benchmark::RunSpecifiedBenchmarks();
    print_fresh_table();
    benchmark::Shutdown();
    return 0;
  }
  register_all(only);
  TableReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}
