// The mass-estimator sweep: every registered estimator, by name
// through the factory (so estimators registered later join automatically), on
//
//   factor/d:D/m:M/depth:P   d ∈ {1, 2, 3, 5, 10, 20}, m ∈ {d, 2d, 4d}, target mass P ∈
//       {0.5, 1e-2, 1e-5, 1e-10, 1e-20}. Y ~ N(0, Σ) with equicorrelation ½, rows y_i ≥ t
//       (m = d), plus y_i ≤ t + 4 (m = 2d), plus the implied rows y_i + y_{i+1} ≥ 2t and
//       ≤ 2(t + 4) (m = 4d, cyclic); then x = M y for a random well-conditioned M, so that the
//       estimators see a general Gaussian and general rows. t is set by bisection so that the
//       exact mass (one-factor integral, exact_1d.hpp) equals P. Reference: exact.
//   random/d:D/m:M/depth:P   d ∈ {2, 3, 5}: m random rows around a point pushed out along a
//       random direction until the mass is P (d = 5: down to 1e-10). Reference: exact-2d
//       (d = 2), exact 2-D slices (d = 3), genz with 2·10⁶ points (d = 5), computed once
//       outside the timed loop.
//   exact2d_throughput_m8   256 random polygons with 8 rows: masses per second (items/s)
//       and the largest absolute difference from the independent log-quadrature path.
//
// Counters: log10_rel_error (|p/p_ref − 1| from log-probabilities, −17 when exact to double),
// log10_reported_rel_error (what the estimator claims), log10_reference, reference_exact (1/0),
// samples. Times are per estimate. Write JSON with --benchmark_out=FILE
// --benchmark_out_format=json; filter with --benchmark_filter=factor/d:10/.
#include <benchmark/benchmark.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "constellation/exact_1d.hpp"
#include "constellation/exact_2d.hpp"
#include "constellation/mass_estimator.hpp"

using namespace constellation;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kSlabWidth = 4.0;

struct BenchCase {
  bool ok = false;
  std::string why;  // when not ok
  Gaussian g;
  LinearConstraints region;
  double log_reference = 0.0;
  bool reference_exact = true;
};

// A random matrix Q·diag(s) with Q orthogonal and s ∈ [0.5, 2]: a well-conditioned map.
Eigen::MatrixXd random_map(int d, RandomStream& rng) {
  Eigen::MatrixXd G(d, d);
  for (int i = 0; i < d; ++i)
    for (int j = 0; j < d; ++j) G(i, j) = rng.normal();
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(G);
  const Eigen::MatrixXd Q = qr.householderQ();
  Eigen::VectorXd s(d);
  for (int i = 0; i < d; ++i) s[i] = 0.5 + 1.5 * rng.uniform();
  return Q * s.asDiagonal();
}

double factor_log_mass(int d, int m, double t) {
  const Eigen::VectorXd lo = Eigen::VectorXd::Constant(d, t);
  const Eigen::VectorXd hi = Eigen::VectorXd::Constant(d, m == d ? kInf : t + kSlabWidth);
  return log_equicorrelated_box_probability(lo, hi, 0.5);
}

BenchCase make_factor_case(int d, int m, double target) {
  BenchCase c;
  // log mass is decreasing in t on [−slab/2, ∞) (and on all of R for the orthant).
  double a = m == d ? -12.0 : -0.5 * kSlabWidth, b = 40.0;
  const double lt = std::log(target);
  if (factor_log_mass(d, m, a) < lt) {
    c.why = "target mass above the family's maximum";
    return c;
  }
  for (int it = 0; it < 80; ++it) {
    const double mid = 0.5 * (a + b);
    (factor_log_mass(d, m, mid) > lt ? a : b) = mid;
  }
  const double t = 0.5 * (a + b);
  // Rows in y-space.
  Eigen::MatrixXd Ay = Eigen::MatrixXd::Zero(m, d);
  Eigen::VectorXd by(m);
  int r = 0;
  for (int i = 0; i < d; ++i, ++r) {
    Ay(r, i) = -1.0;
    by[r] = -t;
  }
  if (m >= 2 * d)
    for (int i = 0; i < d; ++i, ++r) {
      Ay(r, i) = 1.0;
      by[r] = t + kSlabWidth;
    }
  if (m >= 4 * d)
    for (int i = 0; i < d; ++i) {
      const int j = (i + 1) % d;
      Ay(r, i) -= 1.0;
      Ay(r, j) -= 1.0;
      by[r++] = -2.0 * t;
      Ay(r, i) += 1.0;
      Ay(r, j) += 1.0;
      by[r++] = 2.0 * (t + kSlabWidth);
    }
  RandomStream rng(20261213, derive_stream(StreamPurpose::kCaseGeneration, 41, d * 1000 + m));
  const Eigen::MatrixXd M = random_map(d, rng);
  Eigen::MatrixXd S = Eigen::MatrixXd::Constant(d, d, 0.5);
  S.diagonal().setOnes();
  Eigen::MatrixXd Sx = M * S * M.transpose();
  Sx = 0.5 * (Sx + Sx.transpose()).eval();
  c.g = Gaussian(Eigen::VectorXd::Zero(d), Sx);
  c.region.A = Ay * M.inverse();  // a·y = a M⁻¹ x
  c.region.lower = Eigen::VectorXd::Constant(m, -kInf);
  c.region.upper = by;
  c.log_reference = factor_log_mass(d, m, t);
  c.ok = true;
  return c;
}

// Best available log-mass of a random case.
double reference_log_mass(const Gaussian& g, const LinearConstraints& region,
                          std::int64_t genz_samples, bool& exact) {
  RandomStream rng(99, derive_stream(StreamPurpose::kMassEstimate, 4242));
  exact = true;
  const int d = g.dim();
  if (d == 2) return make_mass_estimator("exact-2d")->estimate(g, region, rng).log_probability;
  if (d == 3) return exact_3d_by_slices(g, region).log_probability;
  exact = false;
  EstimatorOptions o;
  o.samples = genz_samples;
  return make_mass_estimator("genz", o)->estimate(g, region, rng).log_probability;
}

BenchCase make_random_case(int d, int m, double target) {
  BenchCase c;
  RandomStream rng(20261213, derive_stream(StreamPurpose::kCaseGeneration, 43, d * 1000 + m));
  const Eigen::MatrixXd M = random_map(d, rng);
  c.g = Gaussian(rng.normal_vector(d), M * M.transpose());
  // Rows: random unit normals in white coordinates; the point centre(s) = s·u lies inside,
  // each row at 0.3 … 2.3 white units from it. Mass decreases as s grows along u.
  Eigen::VectorXd u = rng.normal_vector(d);
  u.normalize();
  std::vector<Eigen::VectorXd> normals;
  std::vector<double> offsets;
  for (int i = 0; i < m; ++i) {
    Eigen::VectorXd n = rng.normal_vector(d);
    n.normalize();
    normals.push_back(n);
    offsets.push_back(0.3 + 2.0 * rng.uniform());
  }
  const Eigen::MatrixXd& L = c.g.cholesky();
  const Eigen::MatrixXd Linv = L.inverse();
  auto build = [&](double s) {
    LinearConstraints r;
    r.A.resize(m, d);
    r.lower = Eigen::VectorXd::Constant(m, -kInf);
    r.upper.resize(m);
    for (int i = 0; i < m; ++i) {
      // n·z ≤ n·(s u) + offset with z = L⁻¹(x − μ).
      r.A.row(i) = (normals[i].transpose() * Linv);
      r.upper[i] = s * normals[i].dot(u) + offsets[i] + r.A.row(i).dot(c.g.mean());
    }
    return r;
  };
  const double lt = std::log(target);
  bool exact = true;
  double a = -3.0, b = 30.0;
  if (reference_log_mass(c.g, build(a), 20000, exact) < lt) {
    c.why = "target mass above the family's maximum";
    return c;
  }
  for (int it = 0; it < 40; ++it) {
    const double mid = 0.5 * (a + b);
    (reference_log_mass(c.g, build(mid), 20000, exact) > lt ? a : b) = mid;
  }
  c.region = build(0.5 * (a + b));
  c.log_reference = reference_log_mass(c.g, c.region, 2'000'000, exact);
  c.reference_exact = exact;
  c.ok = std::isfinite(c.log_reference);
  if (!c.ok) c.why = "no finite reference";
  return c;
}

const BenchCase& cached_case(const std::string& family, int d, int m, double target) {
  static std::map<std::string, std::unique_ptr<BenchCase>> cache;
  const std::string key = family + "/" + std::to_string(d) + "/" + std::to_string(m) + "/" +
                          std::to_string(std::log10(target));
  auto it = cache.find(key);
  if (it == cache.end()) {
    auto c = std::make_unique<BenchCase>(family == "factor" ? make_factor_case(d, m, target)
                                                            : make_random_case(d, m, target));
    it = cache.emplace(key, std::move(c)).first;
  }
  return *it->second;
}

void run_estimator(benchmark::State& state, const std::string& family, int d, int m, double target,
                   const std::string& name) {
  const BenchCase& c = cached_case(family, d, m, target);
  if (!c.ok) {
    state.SkipWithError(c.why.c_str());
    return;
  }
  const auto est = make_mass_estimator(name);
  RandomStream rng(1, derive_stream(StreamPurpose::kMassEstimate, 5150));
  for (auto _ : state) {
    MassEstimate e = est->estimate(c.g, c.region, rng);
    benchmark::DoNotOptimize(e.log_probability);
  }
  // Accuracy from one estimate with a fixed seed, outside the timed loop.
  RandomStream rng1(1, derive_stream(StreamPurpose::kMassEstimate, 5151));
  const MassEstimate e = est->estimate(c.g, c.region, rng1);
  const double rel = std::abs(std::expm1(e.log_probability - c.log_reference));
  state.counters["log10_rel_error"] =
      std::isfinite(e.log_probability) ? std::max(-17.0, std::log10(rel)) : 0.0;
  state.counters["log10_reported_rel_error"] =
      e.relative_error > 0.0 ? std::log10(e.relative_error) : -17.0;
  state.counters["log10_reference"] = c.log_reference / std::log(10.0);
  state.counters["reference_exact"] = c.reference_exact ? 1.0 : 0.0;
  state.counters["samples"] = static_cast<double>(e.samples);
}

void exact2d_throughput(benchmark::State& state) {
  // 256 polygons: random correlated Gaussians, 8 rows each at 0.3 … 2.8 white units from a
  // random point near the mean (some two-sided: 8 rows give 8–16 half-planes).
  struct Poly {
    Gaussian g;
    LinearConstraints c;
  };
  static const std::vector<Poly> polys = [] {
    std::vector<Poly> out;
    RandomStream rng(20261213, derive_stream(StreamPurpose::kCaseGeneration, 47));
    for (int k = 0; k < 256; ++k) {
      const Eigen::MatrixXd M = random_map(2, rng);
      Gaussian g(rng.normal_vector(2), M * M.transpose());
      const Eigen::VectorXd centre = g.from_white(0.7 * rng.normal_vector(2));
      LinearConstraints c;
      c.A.resize(8, 2);
      c.lower.resize(8);
      c.upper.resize(8);
      for (int i = 0; i < 8; ++i) {
        Eigen::VectorXd a = rng.normal_vector(2);
        c.A.row(i) = a.transpose();
        const double sd = std::sqrt(a.dot(g.covariance() * a));
        c.upper[i] = a.dot(centre) + (0.3 + 2.5 * rng.uniform()) * sd;
        c.lower[i] =
            rng.uniform() < 0.25 ? a.dot(centre) - (0.3 + 2.5 * rng.uniform()) * sd : -kInf;
      }
      out.push_back({std::move(g), std::move(c)});
    }
    return out;
  }();
  const auto est = make_mass_estimator("exact-2d");
  RandomStream rng(1, 1);
  std::size_t i = 0;
  for (auto _ : state) {
    const Poly& p = polys[i++ & 255];
    benchmark::DoNotOptimize(est->estimate(p.g, p.c, rng).probability);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
  // Accuracy: the owens-t masses against the independent log-space quadrature.
  const Exact2dEstimator quad({}, Exact2dPath::kLogQuadrature);
  double worst = 0.0, owens = 0.0;
  for (const Poly& p : polys) {
    const MassEstimate a = est->estimate(p.g, p.c, rng);
    const MassEstimate b = quad.estimate(p.g, p.c, rng);
    worst = std::max(worst, std::abs(a.probability - b.probability));
    owens += a.path == "owens-t";
  }
  state.counters["max_abs_error_vs_quadrature"] = worst;
  state.counters["owens_t_fraction"] = owens / static_cast<double>(polys.size());
}

std::string depth_label(double p) {
  if (p == 0.5) return "0.5";
  return "1e" + std::to_string(static_cast<int>(std::round(std::log10(p))));
}

const int kRegistered = [] {
  const std::vector<double> depths = {0.5, 1e-2, 1e-5, 1e-10, 1e-20};
  const std::vector<std::string> names = mass_estimator_names();
  for (int d : {1, 2, 3, 5, 10, 20})
    for (int m : {d, 2 * d, 4 * d})
      for (double p : depths)
        for (const std::string& n : names) {
          if (!make_mass_estimator(n)->supports_dimension(d)) continue;
          const std::string label = "factor/d:" + std::to_string(d) + "/m:" + std::to_string(m) +
                                    "/depth:" + depth_label(p) + "/" + n;
          benchmark::RegisterBenchmark(label.c_str(), [=](benchmark::State& s) {
            run_estimator(s, "factor", d, m, p, n);
          })->Unit(benchmark::kMicrosecond);
        }
  for (int d : {2, 3, 5})
    for (int m : {d, 2 * d, 4 * d})
      for (double p : depths) {
        if (d == 5 && p < 1e-10) continue;  // no trustworthy reference (genz) that deep
        for (const std::string& n : names) {
          if (!make_mass_estimator(n)->supports_dimension(d)) continue;
          const std::string label = "random/d:" + std::to_string(d) + "/m:" + std::to_string(m) +
                                    "/depth:" + depth_label(p) + "/" + n;
          benchmark::RegisterBenchmark(label.c_str(), [=](benchmark::State& s) {
            run_estimator(s, "random", d, m, p, n);
          })->Unit(benchmark::kMicrosecond);
        }
      }
  benchmark::RegisterBenchmark("exact2d_throughput_m8", exact2d_throughput)
      ->Unit(benchmark::kNanosecond);
  return 0;
}();

}  // namespace
