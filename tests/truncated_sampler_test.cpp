// The truncated-sampler family (truncated_sampler.hpp): names, factory, option and input
// validation, the rejection baseline, and all exact samplers against each other and against
// exact sub-polytope masses. Thresholds: KS p > 1e-4 and |z| < 5 (false-failure probability
// below 1e-4 and 6e-7 per check).
#include "constellation/truncated_sampler.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <boost/math/quadrature/gauss_kronrod.hpp>
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>

#include "constellation/error.hpp"
#include "constellation/exact2d_sampler.hpp"
#include "constellation/gibbs_sampler.hpp"
#include "constellation/normal.hpp"
#include "constellation/tilting.hpp"
#include "constellation/verify/stats.hpp"
#include "support/slice_quadrature.hpp"

using namespace constellation;
namespace stats = constellation::verify::stats;
using constellation::test::integrate_slices;
using constellation::test::row;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Exact 2-D mass of {l ≤ A x ≤ u} under N(μ, Σ), independently of the samplers: whiten, then
// integrate φ(z1)(Φ(b(z1)) − Φ(a(z1))) over z1 with adaptive Gauss–Kronrod (rows with a zero
// z2 coefficient restrict z1). Moderate masses only (no log scaling).
double exact_mass_2d(const Gaussian& g, const LinearConstraints& region) {
  const LinearConstraints w = region.whitened(g);
  double z1lo = -12.0, z1hi = 12.0;
  for (int i = 0; i < w.rows(); ++i)
    if (w.A(i, 1) == 0.0) {
      double l = w.lower[i] / w.A(i, 0), u = w.upper[i] / w.A(i, 0);
      if (w.A(i, 0) < 0) std::swap(l, u);
      z1lo = std::max(z1lo, l);
      z1hi = std::min(z1hi, u);
    }
  auto f = [&](double z1) {
    double a = -kInf, b = kInf;
    for (int i = 0; i < w.rows(); ++i) {
      if (w.A(i, 1) == 0.0) continue;
      double l = (w.lower[i] - w.A(i, 0) * z1) / w.A(i, 1);
      double u = (w.upper[i] - w.A(i, 0) * z1) / w.A(i, 1);
      if (w.A(i, 1) < 0) std::swap(l, u);
      a = std::max(a, l);
      b = std::min(b, u);
    }
    return a < b ? normal_pdf(z1) * std::exp(log_normal_interval(a, b)) : 0.0;
  };
  if (!(z1lo < z1hi)) return 0.0;
  return integrate_slices(w, z1lo, z1hi, f);
}

}  // namespace

TEST_CASE("names, factory, options", "[sampler]") {
  CHECK(truncated_sampler_names() ==
        std::vector<std::string>{"tilting", "exact-2d", "envelope-2d", "rejection", "gibbs"});
  for (const std::string& name : truncated_sampler_names()) {
    const auto s = make_truncated_sampler(name);
    CHECK(s->name() == name);
    CHECK(s->is_exact() == (name != "gibbs"));
  }
  CHECK(make_truncated_sampler("exact-2d")->supports_dimension(2));
  CHECK_FALSE(make_truncated_sampler("exact-2d")->supports_dimension(3));
  CHECK_THROWS_WITH(
      make_truncated_sampler("hmc"),
      "unknown truncated sampler 'hmc' (known: tilting, exact-2d, envelope-2d, rejection, gibbs)");
  SamplerOptions o;
  CHECK(o.validate().empty());
  o.max_proposals = 0;
  CHECK(o.validate() == "max_proposals must be >= 1 (got 0)");
  CHECK_THROWS_WITH(make_truncated_sampler("rejection", o),
                    "sampler options: max_proposals must be >= 1 (got 0)");
  // The base class checks the options, so a sampler built without the factory checks them too.
  const std::string why = "sampler options: max_proposals must be >= 1 (got 0)";
  CHECK_THROWS_WITH(RejectionSampler(o), why);
  CHECK_THROWS_WITH(TiltingSampler(o), why);
  CHECK_THROWS_WITH(Exact2dSampler(o, Exact2dDraw::kEnvelope), why);
  CHECK_THROWS_WITH(GibbsSampler(o), why);
  o = {};
  o.gibbs_thin = 0;
  CHECK(o.validate() == "gibbs_thin must be >= 1 (got 0)");
  o = {};
  o.gibbs_burn_in = -1;
  CHECK(o.validate() == "gibbs_burn_in must be >= 0 (got -1)");
  CHECK(to_string(SampleStatus::kBudgetExhausted) == "budget-exhausted");
  CHECK(to_string(SampleStatus::kTimeLimit) == "time-limit");
}

TEST_CASE("bad input is rejected with a message naming the sampler", "[sampler]") {
  const Gaussian g(VectorXd::Zero(2), MatrixXd::Identity(2, 2));
  RandomStream rng(1, 1);
  for (const std::string& name : truncated_sampler_names()) {
    CAPTURE(name);
    const auto s = make_truncated_sampler(name);
    const LinearConstraints box =
        LinearConstraints::from_box(VectorXd::Constant(3, -1.0), VectorXd::Constant(3, 1.0));
    CHECK_THROWS_WITH(s->sample(g, box, 10, rng),
                      name + ": region has dimension 3 but the Gaussian has 2");
    const LinearConstraints ok =
        LinearConstraints::from_box(VectorXd::Constant(2, -1.0), VectorXd::Constant(2, 1.0));
    CHECK_THROWS_WITH(s->sample(g, ok, -1, rng), name + ": number of draws must be >= 0 (got -1)");
    LinearConstraints nan = ok;
    nan.upper[1] = std::numeric_limits<double>::quiet_NaN();
    CHECK_THROWS_AS(s->sample(g, nan, 10, rng), InvalidInput);
    // An empty region (lower > upper) has no draw.
    LinearConstraints empty = ok;
    empty.lower[0] = 2.0;
    const TruncatedDraws t = s->sample(g, empty, 10, rng);
    CHECK(t.status == SampleStatus::kEmpty);
    CHECK(t.draws.cols() == 0);
    CHECK(t.draws.rows() == 2);
  }
  const Gaussian g3(VectorXd::Zero(3), MatrixXd::Identity(3, 3));
  CHECK_THROWS_WITH(
      make_truncated_sampler("exact-2d")
          ->sample(g3, LinearConstraints::from_box(VectorXd::Zero(3), VectorXd::Ones(3)), 1, rng),
      "exact-2d: needs d = 1 or d = 2, the region has d = 3");
}

TEST_CASE("rejection: exact 1-D law, budget, reproducibility", "[sampler]") {
  const Gaussian g(VectorXd::Constant(1, -0.3), MatrixXd::Constant(1, 1, 2.25));
  const LinearConstraints region =
      LinearConstraints::from_box(VectorXd::Constant(1, -1.0), VectorXd::Constant(1, 0.8));
  RejectionSampler sampler;
  RandomStream rng(2, derive_stream(StreamPurpose::kTruncatedDraw, 1));
  const TruncatedDraws t = sampler.sample(g, region, 4000, rng);
  REQUIRE(t.draws.cols() == 4000);
  CHECK(t.accepted == 4000);
  const double a = (-1.0 + 0.3) / 1.5, b = (0.8 + 0.3) / 1.5;
  const double pa = normal_cdf(a), pb = normal_cdf(b);
  auto cdf = [&](double x) {
    return std::clamp((normal_cdf((x + 0.3) / 1.5) - pa) / (pb - pa), 0.0, 1.0);
  };
  CHECK(stats::ks_one_sample(row(t.draws, 0), cdf).p_value > 1e-4);
  // Proposals per draw are geometric with mean 1/mass.
  const stats::ZTest z = stats::binomial_z_test(t.accepted, t.proposals, pb - pa);
  CHECK(std::abs(z.z) < 5.0);

  SECTION("the same seed gives the same draws") {
    RandomStream again(2, derive_stream(StreamPurpose::kTruncatedDraw, 1));
    CHECK(sampler.sample(g, region, 4000, again).draws == t.draws);
  }
  SECTION("a budget too small for the mass stops with kBudgetExhausted") {
    SamplerOptions o;
    o.max_proposals = 1000;
    RejectionSampler small(o);
    const LinearConstraints far =
        LinearConstraints::from_box(VectorXd::Constant(1, 8.0), VectorXd::Constant(1, kInf));
    RandomStream r(3, 3);
    const TruncatedDraws f = small.sample(g, far, 5, r);
    CHECK(f.status == SampleStatus::kBudgetExhausted);
    CHECK(f.proposals == 1000);
    CHECK(f.draws.cols() == f.accepted);
    CHECK(f.accepted < 5);
  }
  SECTION("a deadline stops the loop with kTimeLimit; before it, nothing changes") {
    // Mass Φ̄(20) ≈ 3e-89 (white units: 29.9): the default budget of 10⁸ proposals would run
    // for seconds and accept nothing.
    const LinearConstraints far =
        LinearConstraints::from_box(VectorXd::Constant(1, 44.5), VectorXd::Constant(1, kInf));
    RandomStream r(3, 3);
    const std::int64_t t0 = sampler_clock_us();
    const TruncatedDraws f = sampler.sample(g, far, 5, r, nullptr, t0 + 20'000);
    const std::int64_t elapsed = sampler_clock_us() - t0;
    CHECK(f.status == SampleStatus::kTimeLimit);
    CHECK(f.accepted == 0);
    CHECK(f.draws.cols() == 0);
    CHECK(f.proposals % kDeadlineCheckProposals == 0);
    CHECK(elapsed < 2'000'000);  // 20 ms and one block of proposals, with room for a slow build
    // A deadline already passed: one block of proposals, then the stop.
    const TruncatedDraws late = sampler.sample(g, far, 5, r, nullptr, 1);
    CHECK(late.status == SampleStatus::kTimeLimit);
    CHECK(late.proposals == kDeadlineCheckProposals);
    // A deadline that does not pass changes no draw.
    RandomStream a(2, derive_stream(StreamPurpose::kTruncatedDraw, 1));
    const TruncatedDraws d = sampler.sample(g, region, 4000, a, nullptr, t0 + 3'600'000'000LL);
    CHECK(d.status == SampleStatus::kOk);
    CHECK(d.draws == t.draws);
  }
}

TEST_CASE("every exact sampler hits sub-polytopes with their exact 2-D masses", "[sampler]") {
  // P4 of datasets/cdf-cases/README.md: μ = (0.5, −0.3), Σ = [[2, .6], [.6, 1]], a pentagon (mass
  // 0.50957...).
  const Gaussian g((VectorXd(2) << 0.5, -0.3).finished(),
                   (MatrixXd(2, 2) << 2, 0.6, 0.6, 1).finished());
  MatrixXd A(5, 2);
  A << 1, 0, -1, 0, 0, 1, 0, -1, 1, 1;
  const LinearConstraints region{A, VectorXd::Constant(5, -kInf),
                                 (VectorXd(5) << 2, 1, 1.5, 1, 2.5).finished()};
  const double mass = exact_mass_2d(g, region);
  CHECK(mass == Approx(0.509573733565649).epsilon(1e-9));
  // Sub-polytopes: the region cut by three further half-planes.
  std::vector<std::pair<VectorXd, double>> cuts = {{(VectorXd(2) << 1, -1).finished(), 0.2},
                                                   {(VectorXd(2) << 0.3, 1).finished(), -0.1},
                                                   {(VectorXd(2) << -1, -2).finished(), 0.5}};
  std::vector<double> sub;
  for (const auto& [a, b] : cuts) {
    LinearConstraints s = region;
    s.A.conservativeResize(6, 2);
    s.A.row(5) = a.transpose();
    s.lower.conservativeResize(6);
    s.upper.conservativeResize(6);
    s.lower[5] = -kInf;
    s.upper[5] = b;
    sub.push_back(exact_mass_2d(g, s) / mass);
  }
  const int n = 20000;
  for (const std::string name : {"tilting", "exact-2d", "envelope-2d", "rejection"}) {
    CAPTURE(name);
    const auto sampler = make_truncated_sampler(name);
    RandomStream rng(5, derive_stream(StreamPurpose::kTruncatedDraw, 7));
    const TruncatedDraws t = sampler->sample(g, region, n, rng);
    REQUIRE(t.draws.cols() == n);
    for (size_t c = 0; c < cuts.size(); ++c) {
      std::int64_t k = 0;
      for (int j = 0; j < n; ++j) k += cuts[c].first.dot(t.draws.col(j)) <= cuts[c].second;
      const stats::ZTest z = stats::binomial_z_test(k, n, sub[c]);
      CAPTURE(c, sub[c], k);
      CHECK(std::abs(z.z) < 5.0);
    }
    int outside = 0;
    for (int j = 0; j < n; ++j) outside += !region.contains(t.draws.col(j), 1e-9);
    CHECK(outside == 0);
  }
}
