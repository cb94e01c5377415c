// Truncated-Gaussian samplers and the tilting estimator.
//
//   BM_Sampler/<sampler>/<d>/<mass>   draws per second (counter `draws_per_s`) and acceptance
//                                     (accepted / proposals) at d ∈ {2, 5, 10} and target mass
//                                     0.5, 1e-3, 1e-8 (the mass index: 0, 1, 2); rejection only
//                                     where its expected cost is below 1e4 proposals per draw.
//   BM_TiltingSetup/<d>/<mass>        prepare_tilting (reduction, LPs, saddle point) per region.
//   BM_TiltingTail1e20/<n>            the full tilting estimate (set-up + n proposals) at mass
//                                     1e-20 in d = 10 (equicorrelated ρ = ½ orthant, exact by
//                                     one-factor quadrature): time, reported and actual
//                                     relative error. Issue target: within 1 % in under 1 ms.
//   BM_TiltingTail1e20Qmc/<n>         the same with randomised QMC proposals (TiltingOptions::qmc):
//                                     24 random shifts of a lattice rule, n points in all; also
//                                     the fraction of estimates the reliability rule flags.
//   BM_WarmStart/<warm>/<d>           set-up of a child region (parent + one row through the
//                                     parent's saddle point), cold (0) or warm (1) started from
//                                     the parent: time and Newton iterations.
//
// Regions: N(0, Σ), Σ = ½I + ½11ᵀ, restricted to the box [t, t + 6]^d and one split row
// x_1 − x_2 ≤ ½ (m = d + 1 rows), t calibrated once per (d, mass) by bisection on the tilting
// estimate. Run: bench_samplers --benchmark_format=json (Debian's libbenchmark is a debug
// build: say so when reporting).
#include <benchmark/benchmark.h>

#include <Eigen/Dense>
#include <boost/math/quadrature/gauss_kronrod.hpp>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>
#include <string>

#include "constellation/exact2d_sampler.hpp"
#include "constellation/gibbs_sampler.hpp"
#include "constellation/normal.hpp"
#include "constellation/tilting.hpp"
#include "constellation/truncated_sampler.hpp"

using namespace constellation;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kMasses[] = {0.5, 1e-3, 1e-8};

Gaussian equicorrelated(int d) {
  return Gaussian(VectorXd::Zero(d), 0.5 * MatrixXd::Identity(d, d) + 0.5 * MatrixXd::Ones(d, d));
}

LinearConstraints split_box(int d, double t) {
  LinearConstraints c;
  c.A = MatrixXd::Zero(d + 1, d);
  c.A.topRows(d).setIdentity();
  c.A(d, 0) = 1.0;
  c.A(d, 1) = -1.0;
  c.lower = VectorXd::Constant(d + 1, t);
  c.upper = VectorXd::Constant(d + 1, t + 6.0);
  c.lower[d] = -kInf;
  c.upper[d] = 0.5;
  return c;
}

double log_mass_estimate(const Gaussian& g, const LinearConstraints& r) {
  const auto s = prepare_tilting(g, r);
  RandomStream rng(1, derive_stream(StreamPurpose::kMassEstimate, 1));
  return tilting_estimate(*s, 4000, rng).log_probability;
}

// The region of (d, mass index), calibrated once (log mass is decreasing in t on [−3, 12]).
struct Problem {
  Gaussian g;
  LinearConstraints region;
  double log_mass;
};
const Problem& problem(int d, int mass_index) {
  static std::map<std::pair<int, int>, Problem> cache;
  const auto key = std::make_pair(d, mass_index);
  if (auto it = cache.find(key); it != cache.end()) return it->second;
  const Gaussian g = equicorrelated(d);
  const double target = std::log(kMasses[mass_index]);
  double lo = -3.0, hi = 12.0;
  if (log_mass_estimate(g, split_box(d, lo)) < target)
    throw std::runtime_error("mass target above the family's maximum");
  for (int it = 0; it < 40; ++it) {
    const double mid = 0.5 * (lo + hi);
    (log_mass_estimate(g, split_box(d, mid)) > target ? lo : hi) = mid;
  }
  const LinearConstraints r = split_box(d, 0.5 * (lo + hi));
  return cache.emplace(key, Problem{g, r, log_mass_estimate(g, r)}).first->second;
}

void BM_Sampler(benchmark::State& state, const std::string& name) {
  const int d = static_cast<int>(state.range(0));
  const int mi = static_cast<int>(state.range(1));
  const Problem& p = problem(d, mi);
  const auto sampler = make_truncated_sampler(name);
  // The tilting set-up is built once per region (as a constellation node caches it).
  const std::shared_ptr<const TiltingSetup> setup = prepare_tilting(p.g, p.region);
  const int batch = name == "gibbs" ? 1000 : 100;  // Gibbs: 200 burn-in sweeps per call
  std::int64_t draws = 0, proposals = 0, accepted = 0;
  std::uint64_t call = 0;
  for (auto _ : state) {
    RandomStream rng(42, derive_stream(StreamPurpose::kTruncatedDraw, call++));
    const TruncatedDraws t = sampler->sample(p.g, p.region, batch, rng, setup.get());
    benchmark::DoNotOptimize(t.draws.data());
    draws += t.draws.cols();
    proposals += t.proposals;
    accepted += t.accepted;
    if (t.status != SampleStatus::kOk) state.SkipWithError("sampler did not finish");
  }
  state.counters["draws_per_s"] =
      benchmark::Counter(static_cast<double>(draws), benchmark::Counter::kIsRate);
  state.counters["acceptance"] =
      proposals > 0 ? static_cast<double>(accepted) / static_cast<double>(proposals) : 0.0;
  state.counters["mass"] = std::exp(p.log_mass);
}

void sampler_args(benchmark::internal::Benchmark* b, bool two_d_only, bool rejection) {
  for (int d : {2, 5, 10}) {
    if (two_d_only && d != 2) continue;
    for (int mi = 0; mi < 3; ++mi) {
      if (rejection && kMasses[mi] < 1e-4) continue;  // ≥ 1e4 proposals per draw
      b->Args({d, mi});
    }
  }
  b->ArgNames({"d", "mass"})->Unit(benchmark::kMicrosecond);
}

void BM_TiltingSetup(benchmark::State& state) {
  const Problem& p = problem(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  int iterations = 0;
  for (auto _ : state) {
    const auto s = prepare_tilting(p.g, p.region);
    benchmark::DoNotOptimize(s->psi_star);
    iterations = s->newton_iterations + s->fallback_iterations;
  }
  state.counters["newton_iterations"] = iterations;
}

// t with P(X_i ≥ t ∀ i) = 1e-20 for d = 10, ρ = ½, and the exact log-probability, by the
// one-factor integral ∫ φ(w) Φ(w − √2 t)^d dw (X_i = (W + E_i)/√2) in log space.
double one_factor_log_orthant(int d, double t) {
  auto logf = [&](double w) {
    return log_normal_pdf(w) + d * log_normal_cdf((w / std::sqrt(2.0) - t) * std::sqrt(2.0));
  };
  double wmax = 0.0, fmax = -kInf;
  for (double w = -40.0; w <= 40.0; w += 0.01)
    if (logf(w) > fmax) {
      fmax = logf(w);
      wmax = w;
    }
  const double I = boost::math::quadrature::gauss_kronrod<double, 61>::integrate(
      [&](double w) { return std::exp(logf(w) - fmax); }, wmax - 30.0, wmax + 30.0, 12, 1e-13);
  return fmax + std::log(I);
}

// The 1e-20 orthant of BM_TiltingTail1e20*: its threshold t and exact log-mass.
struct Tail1e20 {
  double t, log_exact;
};
const Tail1e20& tail_1e20() {
  static const Tail1e20 c = [] {
    double lo = 0.0, hi = 20.0;
    for (int it = 0; it < 60; ++it) {
      const double mid = 0.5 * (lo + hi);
      (one_factor_log_orthant(10, mid) > std::log(1e-20) ? lo : hi) = mid;
    }
    const double t = 0.5 * (lo + hi);
    return Tail1e20{t, one_factor_log_orthant(10, t)};
  }();
  return c;
}

void run_tail_1e20(benchmark::State& state, const TiltingEstimator& est) {
  const int d = 10;
  const double t = tail_1e20().t, log_exact = tail_1e20().log_exact;
  const Gaussian g = equicorrelated(d);
  const LinearConstraints region =
      LinearConstraints::from_box(VectorXd::Constant(d, t), VectorXd::Constant(d, kInf));
  double sum_rel = 0.0, sum_abs_err = 0.0, max_abs_err = 0.0;
  std::int64_t runs = 0, unreliable = 0, samples = 0;
  std::uint64_t call = 0;
  for (auto _ : state) {
    RandomStream rng(7, derive_stream(StreamPurpose::kMassEstimate, call++));
    const MassEstimate e = est.estimate(g, region, rng);
    const double err = std::abs(std::expm1(e.log_probability - log_exact));
    sum_rel += e.relative_error;
    sum_abs_err += err;
    max_abs_err = std::max(max_abs_err, err);
    unreliable += !e.reliable();
    samples = e.samples;
    ++runs;
  }
  state.counters["exact"] = std::exp(log_exact);
  state.counters["t"] = t;
  state.counters["samples"] = static_cast<double>(samples);
  state.counters["rel_error_reported"] = sum_rel / runs;
  state.counters["rel_error_actual_mean"] = sum_abs_err / runs;
  state.counters["rel_error_actual_max"] = max_abs_err;
  state.counters["unreliable_fraction"] = static_cast<double>(unreliable) / runs;
}

void BM_TiltingTail1e20Qmc(benchmark::State& state) {
  TiltingOptions options;
  options.qmc = true;
  run_tail_1e20(state,
                TiltingEstimator({.samples = state.range(0), .randomizations = 24}, options));
}

void BM_TiltingTail1e20(benchmark::State& state) {
  run_tail_1e20(state, TiltingEstimator({.samples = state.range(0)}));
}

void BM_WarmStart(benchmark::State& state) {
  const bool warm = state.range(0) != 0;
  const int d = static_cast<int>(state.range(1));
  const Problem& p = problem(d, 1);
  const auto parent = prepare_tilting(p.g, p.region);
  // The child adds a random row through the parent's tilted centre (it halves the parent).
  RandomStream rng(99, derive_stream(StreamPurpose::kGeneric, d));
  const VectorXd a = rng.normal_vector(d);
  const VectorXd centre = p.g.from_white(parent->interior_white_point());
  LinearConstraints child = p.region;
  const int m = child.rows();
  child.A.conservativeResize(m + 1, d);
  child.A.row(m) = a.transpose();
  child.lower.conservativeResize(m + 1);
  child.upper.conservativeResize(m + 1);
  child.lower[m] = -kInf;
  child.upper[m] = a.dot(centre);
  int iterations = 0, warm_ok = 0;
  for (auto _ : state) {
    const auto s = prepare_tilting(p.g, child, {}, warm ? parent.get() : nullptr);
    benchmark::DoNotOptimize(s->psi_star);
    iterations = s->newton_iterations + s->fallback_iterations;
    warm_ok = s->warm_started;
  }
  state.counters["newton_iterations"] = iterations;
  state.counters["warm_converged"] = warm_ok;
}

}  // namespace

BENCHMARK_CAPTURE(BM_Sampler, tilting, std::string("tilting"))
    ->Apply([](benchmark::internal::Benchmark* b) { sampler_args(b, false, false); });
BENCHMARK_CAPTURE(BM_Sampler, exact_2d, std::string("exact-2d"))
    ->Apply([](benchmark::internal::Benchmark* b) { sampler_args(b, true, false); });
BENCHMARK_CAPTURE(BM_Sampler, rejection, std::string("rejection"))
    ->Apply([](benchmark::internal::Benchmark* b) { sampler_args(b, false, true); });
BENCHMARK_CAPTURE(BM_Sampler, gibbs, std::string("gibbs"))
    ->Apply([](benchmark::internal::Benchmark* b) { sampler_args(b, false, false); });
BENCHMARK(BM_TiltingSetup)
    ->ArgsProduct({{2, 5, 10}, {0, 1, 2}})
    ->ArgNames({"d", "mass"})
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_TiltingTail1e20)
    ->Arg(250)
    ->Arg(500)
    ->Arg(1000)
    ->Arg(2000)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_TiltingTail1e20Qmc)->Arg(744)->Arg(1032)->Arg(1464)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_WarmStart)
    ->ArgsProduct({{0, 1}, {5, 10}})
    ->ArgNames({"warm", "d"})
    ->Unit(benchmark::kMicrosecond);
