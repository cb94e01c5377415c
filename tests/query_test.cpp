#include "constellation/query.hpp"

#include <unistd.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "constellation/error.hpp"
#include "constellation/network_io.hpp"
#include "constellation/rng.hpp"

using namespace constellation;
namespace fs = std::filesystem;

namespace {

Network random_network(std::uint64_t seed, const std::vector<int>& sizes) {
  RandomStream rng(seed, 0);
  std::vector<DenseLayer> layers;
  for (std::size_t k = 0; k + 1 < sizes.size(); ++k) {
    DenseLayer L;
    L.weights.resize(sizes[k + 1], sizes[k]);
    for (Eigen::Index i = 0; i < L.weights.size(); ++i) L.weights.data()[i] = rng.normal();
    L.biases = rng.normal_vector(sizes[k + 1]);
    layers.push_back(std::move(L));
  }
  return Network(std::move(layers));
}

// A scratch directory with nets/cost.json (3 state + 2 action inputs), nets/linear.json
// (3 → 3 = d + 1), nets/linear_bad.json (3 → 2) and queries/ for the query files.
struct Scratch {
  fs::path root;
  Scratch() {
    root = fs::temp_directory_path() /
           ("constellation_query_test_" + std::to_string(static_cast<long>(::getpid())));
    fs::create_directories(root / "nets");
    fs::create_directories(root / "queries");
    save_network_json(random_network(1, {5, 6, 1}), root / "nets" / "cost.json");
    save_network_json(random_network(2, {2, 4, 1}), root / "nets" / "action_only.json");
    save_network_json(random_network(3, {3, 3}), root / "nets" / "linear.json");
    save_network_json(random_network(4, {3, 2}), root / "nets" / "linear_bad.json");
  }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(root, ec);
  }
  fs::path write(const std::string& name, const json& j) const {
    const fs::path p = root / "queries" / name;
    std::ofstream(p) << j.dump(2);
    return p;
  }
};

json base_query() {
  return {{"network", "../nets/cost.json"},
          {"state", {0.1, -0.2, 0.3}},
          {"mean", {0.0, 1.0}},
          {"std", {0.5, 2.0}},
          {"limit", 0.25}};
}

std::string error_of(const Scratch& s, const json& j) {
  const fs::path p = s.write("bad.json", j);
  try {
    load_query(p);
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST_CASE("a query file loads with relative paths, std and the default box", "[query]") {
  Scratch s;
  const Query q = load_query(s.write("q.json", base_query()));
  REQUIRE(q.dim() == 2);
  CHECK(q.limit == 0.25);
  CHECK(q.state.size() == 3);
  CHECK(q.cost->input_size() == 2);
  CHECK(q.full_network->input_size() == 5);
  CHECK(!q.linear_network);
  // Default root box: mean ± 3.5 std.
  CHECK(q.box.lower[0] == Approx(-1.75));
  CHECK(q.box.upper[0] == Approx(1.75));
  CHECK(q.box.lower[1] == Approx(1.0 - 7.0));
  CHECK(q.box.upper[1] == Approx(1.0 + 7.0));
  CHECK(q.policy.covariance()(1, 1) == Approx(4.0));
  // The conditioned network is f(state, ·).
  Eigen::VectorXd a(2);
  a << 0.3, -0.7;
  Eigen::VectorXd full(5);
  full << q.state, a;
  CHECK(q.cost->forward(a)[0] == Approx(q.full_network->forward(full)[0]).margin(1e-12));
}

TEST_CASE("a query with covariance, explicit box, linear network and no state", "[query]") {
  Scratch s;
  json j = base_query();
  j.erase("std");
  j["covariance"] = {{1.0, 0.3}, {0.3, 2.0}};
  j["lower"] = {-1.0, -2.0};
  j["upper"] = {1.0, 3.0};
  j["linear_network"] = "../nets/linear.json";
  const Query q = load_query(s.write("q.json", j));
  CHECK(q.policy.covariance()(0, 1) == 0.3);
  CHECK(q.box.lower[1] == -2.0);
  CHECK(q.box.upper[1] == 3.0);
  REQUIRE(q.linear_network);
  CHECK(q.linear_network->output_size() == 3);

  json no_state = {{"network", (s.root / "nets" / "action_only.json").string()},
                   {"mean", {0.0, 0.0}},
                   {"std", {1.0, 1.0}},
                   {"limit", -0.5}};
  const Query q2 = load_query(s.write("q2.json", no_state));
  CHECK(q2.state.size() == 0);
  CHECK(q2.cost->input_size() == 2);
}

TEST_CASE("bad query files: every message names the field", "[query]") {
  Scratch s;
  SECTION("limit NaN") {
    json j = base_query();
    j["limit"] = "nan";
    CHECK_THAT(error_of(s, j), Catch::Contains("limit") && Catch::Contains("NaN"));
  }
  SECTION("limit missing") {
    json j = base_query();
    j.erase("limit");
    CHECK_THAT(error_of(s, j), Catch::Contains("missing field 'limit'"));
  }
  SECTION("limit infinite") {
    json j = base_query();
    j["limit"] = "inf";
    CHECK_THAT(error_of(s, j), Catch::Contains("limit") && Catch::Contains("finite"));
  }
  SECTION("box of the wrong size") {
    json j = base_query();
    j["lower"] = {-1.0, -1.0, -1.0};
    j["upper"] = {1.0, 1.0};
    CHECK_THAT(error_of(s, j), Catch::Contains("lower") && Catch::Contains("size 3"));
  }
  SECTION("only one side of the box") {
    json j = base_query();
    j["lower"] = {-1.0, -1.0};
    CHECK_THAT(error_of(s, j), Catch::Contains("upper") && Catch::Contains("missing"));
  }
  SECTION("inverted box") {
    json j = base_query();
    j["lower"] = {-1.0, 2.0};
    j["upper"] = {1.0, 1.0};
    CHECK_THAT(error_of(s, j), Catch::Contains("lower/upper") && Catch::Contains("inverted") &&
                                   Catch::Contains("index 1"));
  }
  SECTION("box without mass") {
    json j = base_query();
    j["lower"] = {1000.0, 0.0};
    j["upper"] = {1001.0, 1.0};
    CHECK_THAT(error_of(s, j), Catch::Contains("contains no mass"));
  }
  SECTION("box without mass, correlated covariance") {
    json j = base_query();
    j.erase("std");
    j["covariance"] = {{1.0, 0.5}, {0.5, 1.0}};
    j["lower"] = {-1.0, 60.0};
    j["upper"] = {1.0, 61.0};
    CHECK_THAT(error_of(s, j), Catch::Contains("contains no mass"));
  }
  SECTION("singular covariance") {
    json j = base_query();
    j.erase("std");
    j["covariance"] = {{1.0, 1.0}, {1.0, 1.0}};
    CHECK_THAT(error_of(s, j), Catch::Contains("covariance") && Catch::Contains("singular"));
  }
  SECTION("covariance of the wrong size") {
    json j = base_query();
    j.erase("std");
    j["covariance"] = {{1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 0.0, 1.0}};
    CHECK_THAT(error_of(s, j), Catch::Contains("covariance"));
  }
  SECTION("negative std") {
    json j = base_query();
    j["std"] = {0.5, -1.0};
    CHECK_THAT(error_of(s, j), Catch::Contains("std[1]"));
  }
  SECTION("both std and covariance") {
    json j = base_query();
    j["covariance"] = {{1.0, 0.0}, {0.0, 1.0}};
    CHECK_THAT(error_of(s, j), Catch::Contains("not both"));
  }
  SECTION("neither std nor covariance") {
    json j = base_query();
    j.erase("std");
    CHECK_THAT(error_of(s, j), Catch::Contains("covariance/std") && Catch::Contains("missing"));
  }
  SECTION("state of the wrong size names both sizes") {
    json j = base_query();
    j["state"] = {0.1, 0.2};
    const std::string e = error_of(s, j);
    CHECK_THAT(e, Catch::Contains("state") && Catch::Contains("size 2") &&
                      Catch::Contains("must have size 3") && Catch::Contains("5 inputs"));
  }
  SECTION("state missing when the network needs one") {
    json j = base_query();
    j.erase("state");
    CHECK_THAT(error_of(s, j), Catch::Contains("state: missing") && Catch::Contains("size 3"));
  }
  SECTION("non-finite state entry") {
    json j = base_query();
    j["state"] = {0.1, "inf", 0.3};
    CHECK_THAT(error_of(s, j), Catch::Contains("state[1]"));
  }
  SECTION("missing network file") {
    json j = base_query();
    j["network"] = "../nets/nowhere.json";
    CHECK_THAT(error_of(s, j), Catch::Contains("network") && Catch::Contains("nowhere.json") &&
                                   Catch::Contains("does not exist"));
  }
  SECTION("a network path the system cannot look up (a fuzz finding)") {
    // A file name of 400 characters (NAME_MAX is 255): std::filesystem::exists threw
    // filesystem_error ("File name too long") instead of the loader's InvalidInput.
    json j = base_query();
    j["network"] = "../nets/" + std::string(400, 'x') + ".json";
    CHECK_THAT(error_of(s, j), Catch::Contains("network") &&
                                   Catch::Contains("cannot be looked up") &&
                                   Catch::Contains("too long"));
  }
  SECTION("network field of the wrong type") {
    json j = base_query();
    j["network"] = 3;
    CHECK_THAT(error_of(s, j), Catch::Contains("network") && Catch::Contains("path"));
  }
  SECTION("linear network with the wrong output count") {
    json j = base_query();
    j["linear_network"] = "../nets/linear_bad.json";
    CHECK_THAT(error_of(s, j), Catch::Contains("linear_network") && Catch::Contains("2 outputs") &&
                                   Catch::Contains("d + 1 = 3"));
  }
  SECTION("linear network file missing") {
    json j = base_query();
    j["linear_network"] = "../nets/none.json";
    CHECK_THAT(error_of(s, j), Catch::Contains("linear_network") && Catch::Contains("none.json"));
  }
  SECTION("unknown field") {
    json j = base_query();
    j["stds"] = {1.0, 1.0};
    CHECK_THAT(error_of(s, j), Catch::Contains("unknown field 'stds'"));
  }
  SECTION("mean missing") {
    json j = base_query();
    j.erase("mean");
    CHECK_THAT(error_of(s, j), Catch::Contains("missing field 'mean'"));
  }
  SECTION("not an object") {
    CHECK_THAT(error_of(s, json::array()), Catch::Contains("expected a JSON object"));
  }
  SECTION("messages name the file") {
    json j = base_query();
    j["limit"] = "nan";
    CHECK_THAT(error_of(s, j), Catch::Contains("bad.json"));
  }
}

TEST_CASE("missing query file and invalid JSON are reported", "[query]") {
  Scratch s;
  CHECK_THROWS_WITH(load_query(s.root / "queries" / "absent.json"),
                    Catch::Contains("absent.json") && Catch::Contains("cannot open"));
  std::ofstream(s.root / "queries" / "broken.json") << "{\"network\": ";
  CHECK_THROWS_WITH(load_query(s.root / "queries" / "broken.json"),
                    Catch::Contains("not valid JSON"));
}

TEST_CASE("make_query builds and validates a query from parts", "[query]") {
  auto net = std::make_shared<const Network>(random_network(5, {4, 5, 1}));
  Eigen::VectorXd state(2);
  state << 0.5, -0.5;
  const Gaussian g = Gaussian::from_std(Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(1.0, 1.0));
  const Query q = make_query(net, state, g, std::nullopt, 0.0);
  CHECK(q.cost->input_size() == 2);
  CHECK(q.box.upper[1] == Approx(3.5));
  CHECK_THROWS_WITH(
      make_query(net, Eigen::VectorXd::Zero(3), g, std::nullopt, 0.0),
      Catch::Contains("state") && Catch::Contains("size 3") && Catch::Contains("must have size 2"));
  CHECK_THROWS_WITH(make_query(net, state, g, std::nullopt, std::nan("")),
                    Catch::Contains("limit") && Catch::Contains("NaN"));
  Box inverted{Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(1.0, -1.0)};
  CHECK_THROWS_WITH(make_query(net, state, g, inverted, 0.0), Catch::Contains("inverted"));
  auto lin_bad = std::make_shared<const Network>(random_network(6, {2, 4}));
  CHECK_THROWS_WITH(make_query(net, state, g, std::nullopt, 0.0, lin_bad),
                    Catch::Contains("linear_network") && Catch::Contains("4 outputs"));
  auto lin_ok = std::make_shared<const Network>(random_network(7, {2, 3}));
  CHECK(make_query(net, state, g, std::nullopt, 0.0, lin_ok).linear_network);
}
