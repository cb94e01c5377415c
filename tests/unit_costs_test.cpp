// studies/unit_costs.cpp: the two unit costs of the seed paper's bound on a small tree, and the
// timing loop's call count.
#include "constellation/studies/unit_costs.hpp"

#include <catch2/catch.hpp>
#include <memory>

#include "constellation/network.hpp"
#include "constellation/query.hpp"

using namespace constellation;
using namespace constellation::studies;

TEST_CASE("unit costs of a small tree", "[complexity_study]") {
  const auto net = std::make_shared<const Network>(random_network({2, 6, 1}, 3));
  const Gaussian g = Gaussian::from_std(Eigen::VectorXd::Zero(2), Eigen::VectorXd::Ones(2));
  const Constellation tree(make_query(net, Eigen::VectorXd(), g, std::nullopt, 0.0));
  const UnitCosts u = measure_unit_costs(tree, {.min_reps = 2, .min_us = 1.0, .seed = 1});
  CHECK(u.deeppoly_us > 0.0);
  REQUIRE(u.split_found);  // a random 2→6→1 network splits the root
  CHECK(u.select_child_us > 0.0);
  CHECK(u.split_rows >= 1);
  int calls = 0;
  const double t = time_per_call_us([&] { ++calls; }, 3, 0.0);
  CHECK(calls == 4);  // one warm-up, then min_reps
  CHECK(t >= 0.0);
}
