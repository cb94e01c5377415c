// CASE.json parsing (core/src/mass_case.cpp): the region built from A/b and the box, the
// semidefinite covariance accepted, and each malformed field rejected with InvalidInput naming it.
#include "constellation/mass_case.hpp"

#include <catch2/catch.hpp>
#include <limits>
#include <string>

#include "constellation/error.hpp"

using namespace constellation;
using Catch::Matchers::Contains;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

MassCase parse(const std::string& text) { return mass_case_from_json(json::parse(text), "c.json"); }

}  // namespace

TEST_CASE("mass case: rows of A first, then one unit row per limited coordinate", "[mass_case]") {
  const MassCase c = parse(R"({"mean": [0, 1], "covariance": [[1, 0], [0, 2]],
                               "A": [[1, 1]], "b": [3], "lower": [null, -1], "upper": [2, null],
                               "name": "ignored"})");
  REQUIRE(c.gaussian.dim() == 2);
  REQUIRE(c.gaussian.covariance()(1, 1) == 2.0);
  REQUIRE(c.region.rows() == 3);
  CHECK(c.region.A.row(0) == Eigen::RowVector2d(1, 1));
  CHECK(c.region.lower[0] == -kInf);
  CHECK(c.region.upper[0] == 3.0);
  CHECK(c.region.A.row(1) == Eigen::RowVector2d(1, 0));  // x0 ≤ 2
  CHECK(c.region.lower[1] == -kInf);
  CHECK(c.region.upper[1] == 2.0);
  CHECK(c.region.A.row(2) == Eigen::RowVector2d(0, 1));  // x1 ≥ −1
  CHECK(c.region.lower[2] == -1.0);
  CHECK(c.region.upper[2] == kInf);
}

TEST_CASE("mass case: a shipped case file loads with its four rows", "[mass_case]") {
  const MassCase c = load_mass_case(CONSTELLATION_SOURCE_DIR "/datasets/cdf-cases/P1.json");
  CHECK(c.gaussian.dim() == 2);
  CHECK(c.region.rows() == 3);
  CHECK_FALSE(c.gaussian.is_degenerate());
}

TEST_CASE("mass case: a semidefinite covariance is accepted", "[mass_case]") {
  const MassCase c = parse(R"({"mean": [0, 0], "covariance": [[1, 1], [1, 1]], "upper": [0, 0]})");
  CHECK(c.gaussian.is_degenerate());
  CHECK(c.region.rows() == 2);
}

TEST_CASE("mass case: malformed fields are InvalidInput naming the field", "[mass_case]") {
  CHECK_THROWS_WITH(parse("[1, 2]"), Contains("c.json: expected a JSON object"));
  CHECK_THROWS_WITH(parse(R"({"covariance": [[1]]})"), Contains("missing field 'mean'"));
  CHECK_THROWS_WITH(parse(R"({"mean": [0]})"), Contains("missing field 'covariance'"));
  CHECK_THROWS_WITH(parse(R"({"mean": [0], "covariance": [[1]], "A": [[1]]})"),
                    Contains("'A' is given without 'b'"));
  CHECK_THROWS_WITH(parse(R"({"mean": [0, 0], "covariance": [[1, 0], [0, 1]], "A": [[1]],
                              "b": [0]})"),
                    Contains("A has 1 columns but mean has size 2"));
  CHECK_THROWS_WITH(parse(R"({"mean": [0], "covariance": [[1]], "A": [[1]], "b": [0, 1]})"),
                    Contains("b has 2 entries but A has 1 rows"));
  CHECK_THROWS_WITH(parse(R"({"mean": [0], "covariance": [[1]], "lower": [0, 0]})"),
                    Contains("lower has 2 entries but mean has size 1"));
  CHECK_THROWS_WITH(parse(R"({"mean": [0], "covariance": [[-1]]})"), Contains("c.json"));
  CHECK_THROWS_AS(parse(R"({"mean": ["x"], "covariance": [[1]]})"), InvalidInput);
  CHECK_THROWS_WITH(load_mass_case("/nonexistent/case.json"), Contains("cannot open file"));
}
