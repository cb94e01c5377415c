// studies/complexity_study.cpp: option validation, a tiny study whose records are checked field
// by field (the limit is the Monte Carlo quantile the record states, the exact tree resolves,
// the enumeration stays under the arrangement bound), and reproducibility from the seed.
#include "constellation/studies/complexity_study.hpp"

#include <catch2/catch.hpp>

#include "constellation/error.hpp"

using namespace constellation;
using namespace constellation::studies;

namespace {
ComplexityStudyOptions tiny() {
  ComplexityStudyOptions o;
  o.dims = {2};
  o.depths = {1};
  o.neurons = {4};
  o.safe_masses = {0.5};
  o.actions = 3;
  o.opportunistic = {0};
  o.enumerate_neurons = {4};
  o.quantile_draws = 4000;
  o.unit_cost_min_reps = 1;
  o.unit_cost_min_us = 1.0;
  return o;
}
}  // namespace

TEST_CASE("complexity study options name the bad option", "[complexity_study]") {
  ComplexityStudyOptions o = tiny();
  CHECK(o.validate().empty());
  o.dims = {0};
  CHECK(o.validate().rfind("--dims:", 0) == 0);
  o = tiny();
  o.safe_masses = {1.5};
  CHECK(o.validate().rfind("--safe-masses:", 0) == 0);
  CHECK_THROWS_AS(run_complexity_study(o), InvalidInput);
  o = tiny();
  o.split = "nope";
  CHECK_THROWS_AS(run_complexity_study(o), InvalidInput);
  o = tiny();
  o.law = "nope";
  CHECK(o.validate().find("--law") != std::string::npos);
  CHECK_THROWS_AS(run_complexity_study(o), InvalidInput);
}

TEST_CASE("the complexity study runs the walk under the law it is given", "[complexity_study]") {
  // bound-trials (an exact law at every tree state) in d = 3, where its per-node cost is a
  // saddle point: the records say so and every action is safe.
  ComplexityStudyOptions o = tiny();
  o.dims = {3};
  o.law = "bound-trials";
  o.run_exact = false;
  o.run_enumeration = false;
  const ComplexityStudyResult r = run_complexity_study(o);
  REQUIRE(r.walk.size() == 1);
  CHECK(r.walk[0]["law"] == "bound-trials");
  CHECK(r.walk[0]["first"]["outcome"] == "action");
  CHECK(r.walk[0]["fallbacks"] == 0);
  CHECK(o.to_json()["law"] == "bound-trials");
  CHECK(tiny().to_json()["law"] == "algorithm1");
}

TEST_CASE("a tiny complexity study: every part's records", "[complexity_study]") {
  const ComplexityStudyOptions o = tiny();
  const ComplexityStudyResult r = run_complexity_study(o);
  REQUIRE(r.enumeration.size() == 1);
  const json& e = r.enumeration[0];
  CHECK(e["status"] == "complete");
  CHECK(e["arrangement_bound"] == 11);
  CHECK(e["leaves"].get<int>() >= 1);
  CHECK(e["leaves"].get<int>() <= 11);
  REQUIRE(r.unit_costs.size() == 1);
  CHECK(r.unit_costs[0]["deeppoly_us"].get<double>() > 0.0);
  REQUIRE(r.walk.size() == 1);
  const json& w = r.walk[0];
  CHECK(w["actions"] == 3);
  CHECK(w["first"]["outcome"] == "action");
  // The limit is the ⌈p M⌉-th smallest of M costs: its Monte Carlo safe mass reaches p, by at
  // most one draw more.
  CHECK(w["mc_safe_mass"].get<double>() >= 0.5);
  CHECK(w["mc_safe_mass"].get<double>() <= 0.5 + 1.0 / 4000 + 1e-15);
  CHECK(w["log10_bound_us"].is_number());
  REQUIRE(r.exact.size() == 1);
  CHECK(r.exact[0]["resolved"] == true);
  CHECK(r.stops.empty());
  // The same seed gives the same networks, limits and counters.
  const ComplexityStudyResult again = run_complexity_study(o);
  CHECK(again.walk[0]["limit"] == w["limit"]);
  CHECK(again.walk[0]["first"]["counters"]["bound_calls"] == w["first"]["counters"]["bound_calls"]);
  CHECK(again.enumeration[0]["leaves"] == e["leaves"]);
}
