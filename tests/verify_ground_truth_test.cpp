// Tests of the ground-truth Monte Carlo of the verification study (verify/ground_truth.cpp).
#include <catch2/catch.hpp>
#include <cmath>

#include "constellation/normal.hpp"
#include "constellation/verify/ground_truth.hpp"
#include "constellation/verify/stats.hpp"

using namespace constellation;
using namespace constellation::verify;

namespace {
const Network& net2() {
  static const Network n = random_network({2, 6, 1}, 3);
  return n;
}
}  // namespace

TEST_CASE("ground truth is bit-identical with 1 and 2 threads", "[verify]") {
  const Gaussian g = Gaussian::from_std(Eigen::Vector2d(0.2, -0.1), Eigen::Vector2d(1.0, 0.5));
  const Box box = Box::validated(Eigen::Vector2d(-2, -1), Eigen::Vector2d(2, 1));
  McRequest r;
  r.proposals = 5 * kMcBlock + 17;
  r.limit = 0.0;
  r.patterns = true;
  r.keep_safe = 300;
  r.keep_points = 100;
  r.threads = 1;
  const McResult a = run_mc(net2(), g, box, r, 5, 9);
  r.threads = 2;
  const McResult b = run_mc(net2(), g, box, r, 5, 9);
  CHECK(a.proposals == 6 * kMcBlock);
  CHECK(a.accepted == b.accepted);
  CHECK(a.safe == b.safe);
  CHECK(a.patterns == b.patterns);
  CHECK(a.safe_draws == b.safe_draws);
  CHECK(a.points == b.points);
  CHECK(a.min_cost == b.min_cost);
  std::int64_t total = 0;
  for (const auto& [p, c] : a.patterns) total += c;
  CHECK(total == a.accepted);
  CHECK(a.safe_draws.cols() == 300);
  for (Eigen::Index j = 0; j < a.safe_draws.cols(); ++j) {
    CHECK(net2().forward(a.safe_draws.col(j))[0] <= 0.0);
    CHECK(box.contains(a.safe_draws.col(j)));
  }
  // The mutation: streams that depend on the thread number differ between 1 and 2 threads.
  r.thread_dependent_seed = true;
  r.threads = 1;
  const McResult c = run_mc(net2(), g, box, r, 5, 9);
  r.threads = 2;
  const McResult d = run_mc(net2(), g, box, r, 5, 9);
  CHECK_FALSE((c.patterns == d.patterns && c.safe_draws == d.safe_draws));
}

TEST_CASE("ground truth draws follow N restricted to the box", "[verify]") {
  const Gaussian g = Gaussian::from_std(Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(1.0, 1.0));
  const Box box = Box::validated(Eigen::Vector2d(-1, -0.5), Eigen::Vector2d(1.5, 2));
  McRequest r;
  r.proposals = 40 * kMcBlock;
  r.keep_points = 2000;
  const McResult m = run_mc(net2(), g, box, r, 1, 1);
  const double pbox = (normal_cdf(1.5) - normal_cdf(-1)) * (normal_cdf(2) - normal_cdf(-0.5));
  // Binomial z-test of the acceptance rate, |z| < 5 (false-failure probability 6e-7).
  CHECK(std::abs(stats::binomial_z_test(m.accepted, m.proposals, pbox).z) < 5.0);
  // First coordinate of the kept points: KS against the truncated normal on [−1, 1.5].
  std::vector<double> x;
  for (Eigen::Index j = 0; j < m.points.cols(); ++j) x.push_back(m.points(0, j));
  const double lo = normal_cdf(-1), hi = normal_cdf(1.5);
  const stats::KsResult k =
      stats::ks_one_sample(x, [&](double t) { return (normal_cdf(t) - lo) / (hi - lo); });
  CHECK(k.p_value > 1e-4);
}
