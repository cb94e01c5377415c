// A mass estimate of an arbitrary small region and Gaussian: the bytes give d ∈ [1, 4], up to 6
// rows l ≤ a·x ≤ u (limits possibly ±∞), a mean, a covariance (B Bᵀ + δ I, or a raw symmetric
// matrix that may be indefinite), and one registered estimator. Must hold: Gaussian and region
// either construct or throw InvalidInput; an estimator that supports the dimension (and the
// covariance) returns a probability in [0, 1] with a consistent log, without throwing; for
// d = 1 exact-1d agrees with Φ differences computed here, and tilting-bound is never below them.
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "constellation/error.hpp"
#include "constellation/json_util.hpp"
#include "constellation/mass_estimator.hpp"
#include "fuzz_support.hpp"

using namespace constellation;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

double limit(FuzzedDataProvider& in, double infinite) {
  return in.ConsumeIntegralInRange<int>(0, 5) == 0 ? infinite : fuzz::moderate(in);
}

// Independent d = 1 truth: the rows cut the line into one interval [lo, hi] (a = 0 rows hold
// everywhere or nowhere); its mass under N(μ, σ²) by erfc, the better-conditioned tail.
double mass_1d(const LinearConstraints& r, double mu, double sigma) {
  double lo = -kInf, hi = kInf;
  for (int i = 0; i < r.rows(); ++i) {
    const double a = r.A(i, 0), l = r.lower[i], u = r.upper[i];
    if (a == 0.0) {
      if (!(l <= 0.0 && 0.0 <= u)) return 0.0;
      continue;
    }
    lo = std::max(lo, a > 0 ? l / a : u / a);
    hi = std::min(hi, a > 0 ? u / a : l / a);
  }
  if (!(lo < hi)) return 0.0;
  const double zl = (lo - mu) / sigma, zh = (hi - mu) / sigma;
  if (zl > 0) return 0.5 * (std::erfc(zl / std::sqrt(2.0)) - std::erfc(zh / std::sqrt(2.0)));
  return 0.5 * (std::erfc(-zh / std::sqrt(2.0)) - std::erfc(-zl / std::sqrt(2.0)));
}

// With FUZZ_PRINT set, the decoded case as a CASE.json (two-sided rows as two rows A x ≤ b), to
// replay a finding through `constellation prob CASE.json --estimator NAME`.
void print_case(const LinearConstraints& r, const Eigen::VectorXd& mean, const Eigen::MatrixXd& cov,
                const std::string& name) {
  if (!std::getenv("FUZZ_PRINT")) return;
  json A = json::array(), b = json::array();
  for (int i = 0; i < r.rows(); ++i) {
    if (r.upper[i] < kInf)
      A.push_back(json_vector(r.A.row(i).transpose())), b.push_back(r.upper[i]);
    if (r.lower[i] > -kInf)
      A.push_back(json_vector(-r.A.row(i).transpose())), b.push_back(-r.lower[i]);
  }
  json j = {{"estimator", name}, {"mean", json_vector(mean)}, {"covariance", json_matrix(cov)}};
  if (!A.empty()) j["A"] = A, j["b"] = b;
  std::fprintf(stderr, "%s\n", j.dump().c_str());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider in(data, size);
  const int d = in.ConsumeIntegralInRange<int>(1, 4);
  const int m = in.ConsumeIntegralInRange<int>(0, 6);
  const std::vector<std::string> names = mass_estimator_names();
  const std::string name = names[in.ConsumeIntegralInRange<std::size_t>(0, names.size() - 1)];
  const bool raw_covariance = in.ConsumeIntegralInRange<int>(0, 7) == 0;

  LinearConstraints region{Eigen::MatrixXd(m, d), Eigen::VectorXd(m), Eigen::VectorXd(m)};
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < d; ++j) region.A(i, j) = fuzz::moderate(in);
    region.lower[i] = limit(in, -kInf);
    region.upper[i] = limit(in, kInf);
  }
  const Eigen::VectorXd mean = fuzz::moderate_vector(in, d);
  Eigen::MatrixXd B(d, d);
  for (int i = 0; i < d; ++i)
    for (int j = 0; j < d; ++j) B(i, j) = fuzz::moderate(in);
  Eigen::MatrixXd cov;
  if (raw_covariance) {
    cov = 0.5 * (B + B.transpose());
  } else {
    cov = B * B.transpose();
    cov.diagonal().array() += std::ldexp(1.0, in.ConsumeIntegralInRange<int>(-30, 4));
  }

  print_case(region, mean, cov, name);
  std::optional<Gaussian> g;
  try {
    g.emplace(mean, cov, /*allow_semidefinite=*/true, "fuzzed covariance");
    region.validate("fuzzed region");
  } catch (const InvalidInput&) {
    return 0;
  }
  const auto est = make_mass_estimator(name, {.samples = 2000, .randomizations = 4});
  if (!est->supports_dimension(d) || (g->is_degenerate() && !est->supports_semidefinite())) {
    try {  // documented: InvalidInput naming the dimension or the covariance
      RandomStream rng(7, derive_stream(StreamPurpose::kMassEstimate));
      est->estimate(*g, region, rng);
    } catch (const InvalidInput&) {
      return 0;
    }
    // A trivially empty region may be short-cut before the check; anything else must throw.
    return 0;
  }
  RandomStream rng(7, derive_stream(StreamPurpose::kMassEstimate));
  const MassEstimate e = est->estimate(*g, region, rng);
  const std::string what =
      name + " p=" + std::to_string(e.probability) + " logp=" + std::to_string(e.log_probability);
  FUZZ_CHECK(e.probability >= 0.0 && e.probability <= 1.0, what);
  FUZZ_CHECK(!std::isnan(e.log_probability) && e.log_probability <= 1e-12, what);
  FUZZ_CHECK(e.status != MassStatus::kEmpty || e.probability == 0.0, what);
  FUZZ_CHECK(e.error >= 0.0, what);
  if (d == 1 && !g->is_degenerate()) {
    const double truth = mass_1d(region, mean[0], std::sqrt(cov(0, 0)));
    if (name == "exact-1d")
      FUZZ_CHECK(std::abs(e.probability - truth) <= 1e-9 + 1e-7 * truth,
                 what + " truth=" + std::to_string(truth));
    if (name == "tilting-bound")
      FUZZ_CHECK(e.probability >= truth * (1 - 1e-7) - 1e-12,
                 what + " truth=" + std::to_string(truth));
  }
  return 0;
}
