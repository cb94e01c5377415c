// Tests of mass_estimator.cpp (the factory, options, the NVI checks) and of the estimators
// together: agreement of every registered estimator with every other on random polytopes
// (d = 1, 2, 3, 5; m = d … 4d) within their combined error, and the honesty of the error bars
// (coverage over many seeds, binomial tests with stated false-alarm rates).
#include "constellation/mass_estimator.hpp"

#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <limits>
#include <vector>

#include "constellation/error.hpp"
#include "constellation/exact_2d.hpp"
#include "constellation/json_util.hpp"

using namespace constellation;
using Catch::Matchers::Contains;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// A random Gaussian and a random polytope with m rows around a random interior point, so that
// the mass is moderate (about 1e-4 … 0.5). Rows: random directions; limits: at 0.3 … 2.3
// standard deviations of the row from the point (a third of them two-sided).
struct Case {
  Gaussian g;
  LinearConstraints region;
};

Case random_case(int d, int m, std::uint64_t seed) {
  RandomStream rng(seed, derive_stream(StreamPurpose::kCaseGeneration, 31,
                                       static_cast<std::uint64_t>(d * 100 + m)));
  Eigen::MatrixXd M(d, d);
  for (int i = 0; i < d; ++i)
    for (int j = 0; j < d; ++j) M(i, j) = rng.normal();
  const Eigen::MatrixXd S = M * M.transpose() / d + 0.2 * Eigen::MatrixXd::Identity(d, d);
  const Gaussian g(rng.normal_vector(d), S);
  const Eigen::VectorXd centre = g.from_white(0.5 * rng.normal_vector(d));
  LinearConstraints c;
  c.A.resize(m, d);
  c.lower.resize(m);
  c.upper.resize(m);
  for (int i = 0; i < m; ++i) {
    Eigen::VectorXd a = rng.normal_vector(d);
    a.normalize();
    c.A.row(i) = a.transpose();
    const double sd = std::sqrt(a.dot(S * a));
    const double v = a.dot(centre);
    c.upper[i] = v + (0.3 + 2.0 * rng.uniform()) * sd;
    c.lower[i] = rng.uniform() < 1.0 / 3.0 ? v - (0.3 + 2.0 * rng.uniform()) * sd : -kInf;
  }
  return {g, c};
}

// One standard error of an estimate, from its error kind.
double sigma(const MassEstimate& e) {
  switch (e.error_kind) {
    case ErrorKind::kThreeSigma:
      return e.error / 3.0;
    case ErrorKind::kStandardError:
      return e.error;
    case ErrorKind::kRounding:
      return e.error;
    case ErrorKind::kUpperBound:  // a bound, not a spread: no standard error to compare with
      return kInf;
  }
  return kInf;
}

// The exact mass where one is available (d ≤ 3), else NaN.
double exact_mass(const Case& c) {
  RandomStream rng(1, 1);
  const int d = c.g.dim();
  if (d == 1) return make_mass_estimator("exact-1d")->estimate(c.g, c.region, rng).probability;
  if (d == 2) return make_mass_estimator("exact-2d")->estimate(c.g, c.region, rng).probability;
  if (d == 3) return exact_3d_by_slices(c.g, c.region).probability;
  return std::numeric_limits<double>::quiet_NaN();
}

// A random case (d ≤ 3) whose exact mass lies in [0.02, 0.98], so that the normal
// approximation behind the coverage rates holds for mc with n ≥ 5000 (n p ≥ 100).
std::pair<Case, double> moderate_case(int d, int m, std::uint64_t seed) {
  for (std::uint64_t s = seed;; s += 7919) {
    Case c = random_case(d, m, s);
    const double p = exact_mass(c);
    if (p >= 0.02 && p <= 0.98) return {c, p};
  }
}

// A file of datasets/cdf-cases as a Gaussian and one region (box rows after the A rows).
struct DatasetCase {
  Gaussian g;
  LinearConstraints region;
  double reference = 0.0, reference_abs_error = 0.0;
};

DatasetCase load_dataset_case(const std::filesystem::path& path) {
  const std::string where = path.filename().string();
  const json j = read_json_file(path);
  const Eigen::VectorXd mean = vector_from_json(j.at("mean"), where);
  const Gaussian g(mean, matrix_from_json(j.at("covariance"), where));
  const int d = g.dim();
  LinearConstraints c;
  const Eigen::MatrixXd A =
      j.contains("A") ? matrix_from_json(j["A"], where, d) : Eigen::MatrixXd(0, d);
  const Eigen::VectorXd lo = j.contains("lower")
                                 ? vector_from_json_with_nulls(j["lower"], where, -kInf)
                                 : Eigen::VectorXd::Constant(d, -kInf);
  const Eigen::VectorXd hi = j.contains("upper")
                                 ? vector_from_json_with_nulls(j["upper"], where, kInf)
                                 : Eigen::VectorXd::Constant(d, kInf);
  c.A = Eigen::MatrixXd::Zero(A.rows() + d, d);
  c.A.topRows(A.rows()) = A;
  c.A.bottomRows(d) = Eigen::MatrixXd::Identity(d, d);
  c.lower.resize(A.rows() + d);
  c.upper.resize(A.rows() + d);
  c.lower.head(A.rows()).setConstant(-kInf);
  if (A.rows() > 0) c.upper.head(A.rows()) = vector_from_json(j["b"], where);
  c.lower.tail(d) = lo;
  c.upper.tail(d) = hi;
  return {g, c, j.at("reference").get<double>(), j.at("reference_abs_error").get<double>()};
}

}  // namespace

TEST_CASE("factory: names, descriptions, defaults, unknown names", "[mass_estimator]") {
  const auto names = mass_estimator_names();
  for (const char* n : {"exact-1d", "exact-2d", "mc", "genz"})
    CHECK(std::find(names.begin(), names.end(), n) != names.end());
  const auto infos = mass_estimator_descriptions();
  REQUIRE(infos.size() == names.size());
  for (std::size_t i = 0; i < infos.size(); ++i) {
    CHECK(infos[i].name == names[i]);
    CHECK(!infos[i].description.empty());
    CHECK(make_mass_estimator(names[i])->name() == names[i]);
  }
  CHECK(default_mass_estimator(1) == "exact-1d");
  CHECK(default_mass_estimator(2) == "exact-2d");
  CHECK(default_mass_estimator(7) == "genz");
  CHECK_THROWS_AS(make_mass_estimator("nope"), InvalidInput);
  CHECK_THROWS_WITH(make_mass_estimator("nope"),
                    Contains("unknown estimator 'nope' (known: exact-1d"));
}

TEST_CASE("EstimatorOptions::validate names the field", "[mass_estimator]") {
  CHECK(EstimatorOptions{}.validate().empty());
  EstimatorOptions o;
  o.samples = 0;
  CHECK_THAT(o.validate(), Contains("samples must be at least 1"));
  o = {};
  o.randomizations = 1;
  CHECK_THAT(o.validate(), Contains("randomizations"));
  o = {};
  o.abs_error = -1.0;
  CHECK_THAT(o.validate(), Contains("abs_error"));
  o = {};
  o.rel_error = std::numeric_limits<double>::quiet_NaN();
  CHECK_THAT(o.validate(), Contains("rel_error"));
  o = {};
  o.rel_error = 1e-3;
  o.max_samples = 10;
  CHECK_THAT(o.validate(), Contains("max_samples (10) must be at least samples (20000)"));
  CHECK_THROWS_WITH(make_mass_estimator("genz", o), Contains("estimator options: max_samples"));
}

TEST_CASE("estimate(): shape, dimension and covariance checks, empty short-cut",
          "[mass_estimator]") {
  const Gaussian g3(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity());
  RandomStream rng(1, 1);
  const LinearConstraints c2 =
      LinearConstraints::from_box(Eigen::Vector2d::Zero(), Eigen::Vector2d::Ones());
  CHECK_THROWS_WITH(make_mass_estimator("genz")->estimate(g3, c2, rng),
                    Contains("region has 2 columns but the Gaussian has dimension 3"));
  const LinearConstraints c3 =
      LinearConstraints::from_box(Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones());
  CHECK_THROWS_WITH(make_mass_estimator("exact-2d")->estimate(g3, c3, rng),
                    Contains("exact-2d needs d = 2, the case has d = 3"));
  LinearConstraints bad = c3;
  bad.upper[1] = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_WITH(make_mass_estimator("genz")->estimate(g3, bad, rng),
                    Contains("region: upper[1] is NaN"));
  Eigen::Matrix3d S = Eigen::Matrix3d::Ones();
  const Gaussian flat(Eigen::Vector3d::Zero(), S, /*allow_semidefinite=*/true);
  CHECK_THROWS_WITH(make_mass_estimator("genz")->estimate(flat, c3, rng),
                    Contains("genz needs a positive definite covariance"));
  CHECK_NOTHROW(make_mass_estimator("mc")->estimate(flat, c3, rng));
  // lower > upper: empty, with probability 0 and log-probability −∞, for every estimator.
  LinearConstraints empty = c3;
  empty.lower[0] = 2.0;
  for (const std::string& n : mass_estimator_names()) {
    const auto est = make_mass_estimator(n);
    if (!est->supports_dimension(3)) continue;
    const MassEstimate e = est->estimate(g3, empty, rng);
    CAPTURE(n);
    CHECK(e.status == MassStatus::kEmpty);
    CHECK(e.probability == 0.0);
    CHECK(e.log_probability == -kInf);
  }
  CHECK(to_string(MassStatus::kEmpty) == "empty");
  CHECK(to_string(ErrorKind::kThreeSigma) == "three-sigma");
}

TEST_CASE("dataset cases: every estimator against datasets/cdf-cases", "[mass_estimator]") {
  // Every file of datasets/cdf-cases (the cases of datasets/cdf-cases/README.md), every estimator
  // whose domain covers it: |p − reference| ≤ bound + reference_abs_error, with bound = error for
  // exact methods (rounding), 5σ for mc and genz ((5/3)·error for a 3σ error).
  const std::filesystem::path dir =
      std::filesystem::path(CONSTELLATION_SOURCE_DIR) / "datasets/cdf-cases";
  int files = 0, estimates = 0, unreliable = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".json") continue;
    ++files;
    const std::string where = entry.path().filename().string();
    const DatasetCase dc = load_dataset_case(entry.path());
    const Gaussian& g = dc.g;
    const LinearConstraints& c = dc.region;
    const int d = g.dim();
    const double ref = dc.reference;
    const double ref_error = dc.reference_abs_error;
    for (const std::string& n : mass_estimator_names()) {
      const auto est = make_mass_estimator(n);
      if (!est->supports_dimension(d)) continue;
      // genz's stated domain is d ≤ ~20 (datasets/cdf-cases/README.md, item 4): at d = 50 (B8) the
      // lattice misses the integrand's peak and the spread over shifts no longer measures the
      // error.
      if (n == "genz" && d > 20) continue;
      RandomStream rng(20261213, derive_stream(StreamPurpose::kMassEstimate, 900, files));
      const MassEstimate e = est->estimate(g, c, rng);
      const double bound = e.error_kind == ErrorKind::kThreeSigma      ? 5.0 / 3.0 * e.error
                           : e.error_kind == ErrorKind::kStandardError ? 5.0 * e.error
                                                                       : e.error;
      CAPTURE(where, n, e.probability, ref, e.error, e.relative_error, e.reliability_reason);
      CHECK(e.status == MassStatus::kOk);
      ++estimates;
      // Exact methods and the certified bound always hold; a sampled bar may say it does not.
      if (e.error_kind == ErrorKind::kRounding || e.error_kind == ErrorKind::kUpperBound)
        CHECK(e.reliable());
      if (!e.reliable()) {
        // No bar claimed: nothing to check but the reason (reliability tests below).
        CHECK(!e.reliability_reason.empty());
        ++unreliable;
        continue;
      }
      if (e.error_kind == ErrorKind::kUpperBound) {
        // tilting-bound: a certified upper bound exp(ψ*), so it must lie above the reference.
        CHECK(e.probability >= ref * (1.0 - 1e-9) - ref_error);
        continue;
      }
      CHECK(std::abs(e.probability - ref) <= bound + ref_error + 1e-300);
    }
  }
  CHECK(files >= 40);
  // The rule is not "always unreliable": most of these estimates keep their bar.
  CAPTURE(estimates, unreliable);
  CHECK(unreliable * 5 <= estimates);
}

TEST_CASE("reliability: a bar that cannot hold says so, prob falls back to tilting",
          "[mass_estimator]") {
  // P8_d12 (ordering polytope, d = 12, m = 23, mass 1/(2^12 12!) = 5.1e-13) and B12 (d = 15
  // equicorrelated orthant in the tail, 14 redundant rows, mass 1.005e-6): genz's lattice at
  // default settings misses the mass (P8_d12 was reported 4.95e-15 ± 7.0e-15) and must say so.
  for (const char* file : {"P8_d12.json", "B12.json"}) {
    const DatasetCase dc = load_dataset_case(std::filesystem::path(CONSTELLATION_SOURCE_DIR) /
                                             "datasets/cdf-cases" / file);
    CAPTURE(file, dc.reference);
    for (std::uint64_t seed : {1, 2, 3}) {
      RandomStream rng(seed, derive_stream(StreamPurpose::kMassEstimate));
      const MassEstimate e = make_mass_estimator("genz")->estimate(dc.g, dc.region, rng);
      CAPTURE(seed, e.probability, e.relative_error, e.reliability_reason);
      CHECK(e.reliability == Reliability::kUnreliable);
      CHECK(!e.reliability_reason.empty());

      RandomStream rng2(seed, derive_stream(StreamPurpose::kMassEstimate));
      const ProbEstimate pe = estimate_probability(dc.g, dc.region, "", {}, rng2);
      CHECK(pe.fallback_from == "genz");
      CHECK(pe.estimator == "tilting");
      CHECK(pe.replaced.reliability == Reliability::kUnreliable);
      CHECK(pe.estimate.reliable());
      // tilting's bar holds: within 5 standard errors of the exact value.
      CHECK(std::abs(pe.estimate.probability - dc.reference) <= 5.0 * pe.estimate.error);
      CHECK(pe.estimate.relative_error < 0.01);

      // A named estimator is reported as asked, without a fallback.
      RandomStream rng3(seed, derive_stream(StreamPurpose::kMassEstimate));
      const ProbEstimate named = estimate_probability(dc.g, dc.region, "genz", {}, rng3);
      CHECK(named.fallback_from.empty());
      CHECK(named.estimator == "genz");
      CHECK(named.estimate.reliability == Reliability::kUnreliable);
    }
  }
  // A case inside genz's domain keeps it, without a fallback (B2p: d = 10, mass 0.45).
  const DatasetCase easy = load_dataset_case(std::filesystem::path(CONSTELLATION_SOURCE_DIR) /
                                             "datasets/cdf-cases/B2p.json");
  RandomStream rng(1, derive_stream(StreamPurpose::kMassEstimate));
  const ProbEstimate pe = estimate_probability(easy.g, easy.region, "", {}, rng);
  CHECK(pe.estimator == "genz");
  CHECK(pe.fallback_from.empty());
  CHECK(pe.estimate.reliable());
  CHECK(std::abs(pe.estimate.probability - easy.reference) <= pe.estimate.error);
}

TEST_CASE("reliability: mc without hits and exact methods", "[mass_estimator]") {
  // mc on a 1e-10 tail with 1000 draws: no hit, a zero estimate whose bar says nothing.
  const Gaussian g(Eigen::Vector2d::Zero(), Eigen::Matrix2d::Identity());
  LinearConstraints c;
  c.A = Eigen::Matrix2d::Identity();
  c.lower = Eigen::Vector2d::Constant(4.5);
  c.upper = Eigen::Vector2d::Constant(kInf);
  RandomStream rng(7, 7);
  const MassEstimate mc = make_mass_estimator("mc", {.samples = 1000})->estimate(g, c, rng);
  CHECK(mc.probability == 0.0);
  CHECK(mc.reliability == Reliability::kUnreliable);
  // Fallback for the default of a semidefinite case is tilting too; here the exact method
  // holds (d = 2 default) and no fallback happens.
  const ProbEstimate pe = estimate_probability(g, c, "", {}, rng);
  CHECK(pe.estimator == "exact-2d");
  CHECK(pe.estimate.reliable());
  CHECK(pe.fallback_from.empty());
  // With 1e6 draws at mass 0.1: many hits, the bar holds.
  c.lower = Eigen::Vector2d::Constant(-0.2);
  c.upper = Eigen::Vector2d::Constant(0.2);
  const MassEstimate mc2 = make_mass_estimator("mc", {.samples = 200000})->estimate(g, c, rng);
  CHECK(mc2.reliable());
  CHECK(to_string(Reliability::kOk) == "ok");
  CHECK(to_string(Reliability::kUnreliable) == "unreliable");
}

TEST_CASE("all estimators agree on random polytopes within their combined error",
          "[mass_estimator]") {
  // For every pair (a, b): |p_a − p_b| ≤ 5 √(σ_a² + σ_b²) + 1e-12 (false alarm ≈ 6e-7 per pair
  // for Gaussian errors, below 1e-3 with the t₉ tails of 10 QMC shifts).
  EstimatorOptions o;
  o.samples = 40000;
  int compared = 0;
  for (int d : {1, 2, 3, 5}) {
    for (int m : {d, 2 * d, 4 * d}) {
      for (std::uint64_t seed = 1; seed <= 2; ++seed) {
        const Case c = random_case(d, m, seed);
        std::vector<std::pair<std::string, MassEstimate>> results;
        for (const std::string& n : mass_estimator_names()) {
          const auto est = make_mass_estimator(n, o);
          if (!est->supports_dimension(d)) continue;
          RandomStream rng(seed, derive_stream(StreamPurpose::kMassEstimate, 77, compared));
          results.emplace_back(n, est->estimate(c.g, c.region, rng));
        }
        const double exact = exact_mass(c);
        if (std::isfinite(exact)) {
          MassEstimate ref;
          ref.probability = exact;
          ref.error = 1e-12;
          results.emplace_back("reference", ref);
        }
        for (std::size_t i = 0; i < results.size(); ++i)
          for (std::size_t j = i + 1; j < results.size(); ++j) {
            const MassEstimate& a = results[i].second;
            const MassEstimate& b = results[j].second;
            CAPTURE(d, m, seed, results[i].first, results[j].first, a.probability, b.probability,
                    a.error, b.error);
            const bool a_bound = a.error_kind == ErrorKind::kUpperBound;
            const bool b_bound = b.error_kind == ErrorKind::kUpperBound;
            if (a_bound || b_bound) {
              // An upper bound (tilting-bound) is compared as one: above the other estimate, up
              // to that estimate's own error.
              if (a_bound && b_bound) continue;
              const MassEstimate& ub = a_bound ? a : b;
              const MassEstimate& other = a_bound ? b : a;
              CHECK(ub.probability >= other.probability - 5.0 * sigma(other) - 1e-12);
              ++compared;
              continue;
            }
            CHECK(std::abs(a.probability - b.probability) <=
                  5.0 * std::hypot(sigma(a), sigma(b)) + 1e-12);
            ++compared;
          }
      }
    }
  }
  CHECK(compared > 40);
}

TEST_CASE("error bars are honest: genz 3σ and mc 1σ coverage", "[mass_estimator]") {
  // Six polytopes with exact masses in [0.02, 0.98] (d = 2: exact-2d; d = 3: slices), 50
  // seeds each.
  std::vector<std::pair<Case, double>> cases;
  for (int k = 0; k < 3; ++k) {
    cases.push_back(moderate_case(2, 3 + 2 * k, 100 + k));
    cases.push_back(moderate_case(3, 3 + 3 * k, 200 + k));
  }
  const auto genz = make_mass_estimator("genz", {.samples = 5000});
  const auto mc = make_mass_estimator("mc", {.samples = 5000});
  int genz_miss = 0, mc_hit = 0, total = 0;
  for (std::size_t k = 0; k < cases.size(); ++k) {
    for (std::uint64_t seed = 0; seed < 50; ++seed) {
      RandomStream r1(seed, derive_stream(StreamPurpose::kMassEstimate, 500 + k));
      RandomStream r2(seed, derive_stream(StreamPurpose::kMassEstimate, 600 + k));
      const MassEstimate eg = genz->estimate(cases[k].first.g, cases[k].first.region, r1);
      const MassEstimate em = mc->estimate(cases[k].first.g, cases[k].first.region, r2);
      genz_miss += std::abs(eg.probability - cases[k].second) > eg.error;
      mc_hit += std::abs(em.probability - cases[k].second) <= em.error;
      ++total;
    }
  }
  // genz: with 10 shifts, 3 SE covers with probability P(|t₉| ≤ 3) = 98.5 %. Misses ~
  // Bin(300, 0.015) (mean 4.5): P(misses ≥ 16) < 1e-5. An error bar too small by 2× would give
  // ~14 % misses.
  CAPTURE(genz_miss, mc_hit, total);
  CHECK(genz_miss <= 15);
  // mc: 1 SE covers with probability 0.683 (normal approximation, n p ≥ 50 here); hits ~
  // Bin(300, 0.683): |hits/300 − 0.683| ≤ 4.4 sd (sd = 0.027) has false-alarm rate 1e-5.
  CHECK(std::abs(mc_hit / 300.0 - 0.683) <= 4.4 * std::sqrt(0.683 * 0.317 / 300.0));
}

TEST_CASE("coverage over many seeds (long)", "[.][slow][mass_estimator]") {
  // 20 polytopes × 100 seeds: genz misses ~ Bin(2000, 0.015): P(≥ 55) < 1e-5; mc hits within
  // 4.4 sd of 0.683 (sd = 0.0104).
  std::vector<std::pair<Case, double>> cases;
  for (int k = 0; k < 10; ++k) {
    cases.push_back(moderate_case(2, 2 + k, 1000 + k));
    cases.push_back(moderate_case(3, 3 + k, 2000 + k));
  }
  const auto genz = make_mass_estimator("genz", {.samples = 5000});
  const auto mc = make_mass_estimator("mc", {.samples = 20000});
  int genz_miss = 0, mc_hit = 0, total = 0;
  for (std::size_t k = 0; k < cases.size(); ++k)
    for (std::uint64_t seed = 0; seed < 100; ++seed) {
      RandomStream r1(seed, derive_stream(StreamPurpose::kMassEstimate, 700 + k));
      RandomStream r2(seed, derive_stream(StreamPurpose::kMassEstimate, 800 + k));
      const MassEstimate eg = genz->estimate(cases[k].first.g, cases[k].first.region, r1);
      const MassEstimate em = mc->estimate(cases[k].first.g, cases[k].first.region, r2);
      genz_miss += std::abs(eg.probability - cases[k].second) > eg.error;
      mc_hit += std::abs(em.probability - cases[k].second) <= em.error;
      ++total;
    }
  CAPTURE(genz_miss, mc_hit, total);
  CHECK(genz_miss <= 54);
  CHECK(std::abs(mc_hit / 2000.0 - 0.683) <= 4.4 * std::sqrt(0.683 * 0.317 / 2000.0));
}
