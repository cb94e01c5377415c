#include "constellation/network_io.hpp"

#include <unistd.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "constellation/error.hpp"
#include "constellation/rng.hpp"
#include "support/helpers.hpp"

using namespace constellation;
namespace fs = std::filesystem;

namespace {

const fs::path kSource = CONSTELLATION_SOURCE_DIR;
const fs::path kAcas = kSource / "datasets" / "acasxu";

// A scratch directory for the bad-input files, removed at the end of the run.
struct TempDir {
  fs::path dir;
  TempDir() {
    dir =
        fs::temp_directory_path() / ("constellation_network_io_test_" + std::to_string(::getpid()));
    fs::create_directories(dir);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
  fs::path write(const std::string& name, const std::string& text) const {
    const fs::path p = dir / name;
    std::ofstream(p) << text;
    return p;
  }
};

const TempDir& temp() {
  static TempDir t;
  return t;
}

// ---- An independent .nnet evaluator: plain loops over the text, no library code. ----------
struct PlainNnet {
  std::vector<int> sizes;
  std::vector<double> mins, maxs, means, ranges;
  std::vector<std::vector<std::vector<double>>> W;  // W[k][i][j]
  std::vector<std::vector<double>> b;

  explicit PlainNnet(const fs::path& path) {
    std::ifstream in(path);
    REQUIRE(in);
    std::vector<std::vector<double>> lines;
    std::string line;
    while (std::getline(in, line)) {
      if (line.rfind("//", 0) == 0) continue;
      std::vector<double> values;
      std::stringstream ss(line);
      std::string item;
      while (std::getline(ss, item, ','))
        if (item.find_first_not_of(" \t\r") != std::string::npos) values.push_back(std::stod(item));
      if (!values.empty()) lines.push_back(values);
    }
    std::size_t at = 0;
    const int num_layers = static_cast<int>(lines[at++][0]);
    for (double s : lines[at++]) sizes.push_back(static_cast<int>(s));
    REQUIRE(static_cast<int>(sizes.size()) == num_layers + 1);
    ++at;  // flag
    mins = lines[at++];
    maxs = lines[at++];
    means = lines[at++];
    ranges = lines[at++];
    for (int k = 0; k < num_layers; ++k) {
      std::vector<std::vector<double>> Wk;
      for (int i = 0; i < sizes[k + 1]; ++i) Wk.push_back(lines[at++]);
      std::vector<double> bk;
      for (int i = 0; i < sizes[k + 1]; ++i) bk.push_back(lines[at++][0]);
      W.push_back(Wk);
      b.push_back(bk);
    }
    REQUIRE(at == lines.size());
  }

  // The format's semantics, step by step: clip, normalise, layers, de-normalise.
  std::vector<double> eval(const std::vector<double>& x) const {
    const std::size_t n = x.size();
    std::vector<double> h(n);
    for (std::size_t i = 0; i < n; ++i) {
      double v = x[i];
      if (v < mins[i]) v = mins[i];
      if (v > maxs[i]) v = maxs[i];
      h[i] = (v - means[i]) / ranges[i];
    }
    for (std::size_t k = 0; k < W.size(); ++k) {
      std::vector<double> z(W[k].size());
      for (std::size_t i = 0; i < W[k].size(); ++i) {
        double s = b[k][i];
        for (std::size_t j = 0; j < h.size(); ++j) s += W[k][i][j] * h[j];
        z[i] = (k + 1 < W.size() && s < 0.0) ? 0.0 : s;
      }
      h = z;
    }
    for (double& v : h) v = v * ranges[n] + means[n];  // one output mean/range in these files
    return h;
  }
};

// Bitwise equality of doubles (distinguishes -0 from 0).
using constellation::test::same_bits;

void require_bit_identical(const Network& a, const Network& b) {
  REQUIRE(a.num_layers() == b.num_layers());
  for (int k = 0; k < a.num_layers(); ++k) {
    const DenseLayer& la = a.layer(k);
    const DenseLayer& lb = b.layer(k);
    REQUIRE(la.weights.rows() == lb.weights.rows());
    REQUIRE(la.weights.cols() == lb.weights.cols());
    for (Eigen::Index i = 0; i < la.weights.size(); ++i)
      REQUIRE(same_bits(la.weights.data()[i], lb.weights.data()[i]));
    for (Eigen::Index i = 0; i < la.biases.size(); ++i)
      REQUIRE(same_bits(la.biases[i], lb.biases[i]));
  }
  REQUIRE(a.input_domain().has_value() == b.input_domain().has_value());
  if (a.input_domain()) {
    for (int i = 0; i < a.input_size(); ++i) {
      REQUIRE(same_bits(a.input_domain()->lower[i], b.input_domain()->lower[i]));
      REQUIRE(same_bits(a.input_domain()->upper[i], b.input_domain()->upper[i]));
    }
  }
}

// A tiny valid .nnet: 2 → 2 → 1 with mean/range normalisation, used to break one line at a time.
std::vector<std::string> tiny_nnet_lines() {
  return {"// tiny test network",
          "2,2,1,2,",
          "2,2,1,",
          "0,",
          "-1.0,-2.0,",
          "1.0,2.0,",
          "0.5,1.0,10.0,",
          "2.0,4.0,3.0,",
          "1.0,-1.0,",
          "0.5,0.25,",
          "0.0,",
          "1.0,",
          "2.0,-1.0,",
          "0.5,"};
}

std::string join(const std::vector<std::string>& lines) {
  std::string s;
  for (const auto& l : lines) s += l + "\n";
  return s;
}

}  // namespace

TEST_CASE("tiny nnet: normalisation folded exactly as hand-computed", "[network_io]") {
  const Network net = load_nnet(temp().write("tiny.nnet", join(tiny_nnet_lines())));
  REQUIRE(net.input_size() == 2);
  REQUIRE(net.output_size() == 1);
  REQUIRE(net.input_domain().has_value());
  CHECK(net.input_domain()->lower == Eigen::Vector2d(-1.0, -2.0));
  CHECK(net.input_domain()->upper == Eigen::Vector2d(1.0, 2.0));
  // x = (1, 2): x_n = ((1 − 0.5)/2, (2 − 1)/4) = (0.25, 0.25); z0 = (0 + 0, 1 + 0.1875) → h0 =
  // (0, 1.1875); y_n = 2·0 − 1.1875 + 0.5 = −0.6875; y = −0.6875·3 + 10 = 7.9375.
  CHECK(net.forward(Eigen::Vector2d(1.0, 2.0))[0] == Approx(7.9375).epsilon(1e-15));
  // Outside the domain the Network is the unclipped affine extension; clip_to_domain gives the
  // format's value.
  const Eigen::Vector2d far(5.0, 9.0);
  CHECK(net.clip_to_domain(far) == Eigen::Vector2d(1.0, 2.0));
  CHECK(net.forward(net.clip_to_domain(far))[0] == Approx(7.9375).epsilon(1e-15));
}

TEST_CASE("ACAS Xu networks equal an independent evaluation of the .nnet text", "[network_io]") {
  for (const char* name : {"ACASXU_run2a_1_1_batch_2000.nnet", "ACASXU_run2a_2_1_batch_2000.nnet",
                           "ACASXU_run2a_3_3_batch_2000.nnet"}) {
    INFO(name);
    const fs::path path = kAcas / name;
    const Network net = load_network(path);
    const PlainNnet plain(path);
    REQUIRE(net.input_size() == 5);
    REQUIRE(net.output_size() == 5);
    REQUIRE(net.num_layers() == 7);
    REQUIRE(net.num_hidden_neurons() == 300);
    REQUIRE(net.input_domain().has_value());
    RandomStream rng(2024, derive_stream(StreamPurpose::kGeneric, 1));
    for (int t = 0; t < 500; ++t) {
      // Uniform over [min − 10% span, max + 10% span]: about 1 in 3 points is clipped somewhere.
      std::vector<double> x(5);
      Eigen::VectorXd xe(5);
      for (int i = 0; i < 5; ++i) {
        const double lo = plain.mins[i], hi = plain.maxs[i], span = hi - lo;
        x[i] = lo - 0.1 * span + 1.2 * span * rng.uniform();
        xe[i] = x[i];
      }
      const std::vector<double> expected = plain.eval(x);
      const Eigen::VectorXd got = net.forward(net.clip_to_domain(xe));
      for (int i = 0; i < 5; ++i)
        REQUIRE(std::abs(got[i] - expected[i]) <= 1e-9 * std::max(1.0, std::abs(expected[i])));
    }
  }
}

TEST_CASE("JSON round trip is bit-exact", "[network_io]") {
  RandomStream rng(7, derive_stream(StreamPurpose::kGeneric, 2));
  std::vector<DenseLayer> layers;
  const std::vector<int> sizes = {3, 5, 4, 2};
  for (std::size_t k = 0; k + 1 < sizes.size(); ++k) {
    DenseLayer L{Eigen::MatrixXd(sizes[k + 1], sizes[k]), Eigen::VectorXd(sizes[k + 1])};
    for (Eigen::Index i = 0; i < L.weights.size(); ++i)
      L.weights.data()[i] = rng.normal() * std::pow(10.0, 20.0 * rng.uniform() - 10.0);
    for (Eigen::Index i = 0; i < L.biases.size(); ++i) L.biases[i] = rng.normal() / 3.0;
    layers.push_back(std::move(L));
  }
  layers[0].weights(0, 0) = -0.0;
  layers[0].weights(1, 0) = std::numeric_limits<double>::denorm_min();
  layers[0].weights(2, 0) = std::numeric_limits<double>::max();
  Network net(std::move(layers), "rt");
  const double inf = std::numeric_limits<double>::infinity();
  net.set_input_domain({Eigen::Vector3d(-inf, -1.0 / 3.0, 0.1), Eigen::Vector3d(2.0, inf, 0.7)});

  SECTION("in memory via text") {
    const Network back = network_from_json(nlohmann::json::parse(network_to_json(net).dump()), "x");
    require_bit_identical(net, back);
  }
  SECTION("through a file") {
    const fs::path p = temp().dir / "roundtrip.json";
    save_network_json(net, p);
    require_bit_identical(net, load_network(p));
  }
  SECTION("an nnet network through JSON") {
    const Network acas = load_nnet(kAcas / "ACASXU_run2a_1_1_batch_2000.nnet");
    const fs::path p = temp().dir / "acas.json";
    save_network_json(acas, p);
    require_bit_identical(acas, load_network_json(p));
  }
}

TEST_CASE("shipped JSON networks load", "[network_io]") {
  int count = 0;
  for (const auto& entry : fs::directory_iterator(kSource / "datasets" / "networks")) {
    if (entry.path().extension() != ".json") continue;
    INFO(entry.path().string());
    const Network net = load_network(entry.path());
    CHECK(net.output_size() == 1);
    CHECK(std::isfinite(net.forward(Eigen::VectorXd::Zero(net.input_size()))[0]));
    ++count;
  }
  CHECK(count >= 9);
}

TEST_CASE("bad JSON networks are rejected naming the file and field", "[network_io]") {
  const auto& t = temp();
  REQUIRE_THROWS_AS(load_network(t.dir / "missing.json"), InvalidInput);
  REQUIRE_THROWS_WITH(load_network(t.dir / "missing.json"), Catch::Contains("cannot open file"));
  REQUIRE_THROWS_WITH(load_network(t.write("net.onnx", "x")),
                      Catch::Contains("unknown network format '.onnx'"));

  const std::string ok_l1 = R"({"weights":[[1,2],[3,4]],"biases":[0,0]})";
  auto write = [&](const std::string& name, const std::string& body) {
    return t.write(name, body);
  };
  REQUIRE_THROWS_WITH(load_network(write("syntax.json", R"({"layers":[{"weights":[[1.2.3]]}]})")),
                      Catch::Contains("not valid JSON"));
  REQUIRE_THROWS_WITH(load_network(write("nolayers.json", R"({"layer":[]})")),
                      Catch::EndsWith("nolayers.json: missing field 'layers'"));
  REQUIRE_THROWS_WITH(load_network(write("empty.json", R"({"layers":[]})")),
                      Catch::Contains("empty.json: layers: expected a non-empty array"));
  REQUIRE_THROWS_WITH(
      load_network(
          write("ragged.json", R"({"layers":[)" + ok_l1 +
                                   R"(,{"weights":[[1,2],[3,4],[5,6],[7]],"biases":[0,0,0,0]}]})")),
      Catch::Contains("ragged.json: layers[1].weights[3]: ragged matrix: row has 1 entries, row 0 "
                      "has 2"));
  REQUIRE_THROWS_WITH(
      load_network(write("string.json", R"({"layers":[{"weights":[[1,"a"]],"biases":[0]}]})")),
      Catch::Contains("string.json: layers[0].weights[0][1]: expected a number"));
  REQUIRE_THROWS_WITH(
      load_network(write("nan.json", R"({"layers":[{"weights":[[1,"nan"]],"biases":[0]}]})")),
      Catch::Contains("nan.json: layers[0].weights[0][1]: expected a number"));
  REQUIRE_THROWS_WITH(
      load_network(write("inf.json", R"({"layers":[{"weights":[[1,2]],"biases":[1e999]}]})")),
      Catch::Contains("inf.json: not valid JSON") && Catch::Contains("number overflow"));
  REQUIRE_THROWS_WITH(
      load_network(write("bias.json", R"({"layers":[{"weights":[[1,2]],"biases":[0,1]}]})")),
      Catch::Contains("bias.json: layers[0].biases: 2 entries, but weights have 1 rows"));
  REQUIRE_THROWS_WITH(
      load_network(write("chain.json",
                         R"({"layers":[)" + ok_l1 + R"(,{"weights":[[1,2,3]],"biases":[0]}]})")),
      Catch::Contains("chain.json: layers[1].weights: 3 columns, but layers[0] has 2 outputs"));
  REQUIRE_THROWS_WITH(load_network(write("nobias.json", R"({"layers":[{"weights":[[1]]}]})")),
                      Catch::Contains("nobias.json: layers[0]: missing field 'biases'"));
  REQUIRE_THROWS_WITH(load_network(write("ew.json", R"({"layers":[{"weights":[],"biases":[]}]})")),
                      Catch::Contains("ew.json: layers[0].weights: empty matrix"));
  REQUIRE_THROWS_WITH(
      load_network(write("dom1.json", R"({"layers":[)" + ok_l1 + R"(],"input_lower":[0,0]})")),
      Catch::Contains("dom1.json: input_lower given without input_upper"));
  REQUIRE_THROWS_WITH(
      load_network(write("dom2.json", R"({"layers":[)" + ok_l1 +
                                          R"(],"input_lower":[0,0,0],"input_upper":[1,1,1]})")),
      Catch::Contains("dom2.json: input domain has 3 lower and 3 upper bounds, the network takes "
                      "2 inputs"));

  // A loaded network checks the input size of every evaluation.
  const Network net = load_network(write("good.json", R"({"layers":[)" + ok_l1 + "]}"));
  REQUIRE_THROWS_WITH(net.forward(Eigen::Vector3d(1, 2, 3)),
                      Catch::Contains("input has 3 entries, the network takes 2"));
}

TEST_CASE("bad nnet files are rejected naming the file and line", "[network_io]") {
  const auto& t = temp();
  REQUIRE_THROWS_WITH(load_network(t.dir / "missing.nnet"),
                      Catch::EndsWith("missing.nnet: cannot open file"));

  // Replace line `index` (0-based, so physical line index + 1) of the tiny network.
  auto broken = [&](std::size_t index, const std::string& replacement) {
    std::vector<std::string> lines = tiny_nnet_lines();
    lines[index] = replacement;
    return load_nnet(t.write("broken.nnet", join(lines)));
  };
  REQUIRE_THROWS_WITH(broken(9, "0.5,"),
                      Catch::Contains("broken.nnet: line 10: layer 0 weights, row 1 has 1 values, "
                                      "expected 2"));
  REQUIRE_THROWS_WITH(broken(12, "2.0,-1.0,7.0"),
                      Catch::Contains("line 13: layer 1 weights, row 0 has 3 values, expected 2"));
  REQUIRE_THROWS_WITH(broken(8, "1.0,-1.x,"),
                      Catch::Contains("line 9: layer 0 weights, row 0: item 1 ('-1.x') is not a "
                                      "number"));
  REQUIRE_THROWS_WITH(broken(8, "1.0,,2.0"), Catch::Contains("line 9: layer 0 weights, row 0: "
                                                             "item 1 ('') is not a number"));
  REQUIRE_THROWS_WITH(broken(10, "nan,"),
                      Catch::Contains("line 11: layer 0 bias 0: item 0 ('nan') is not finite"));
  REQUIRE_THROWS_WITH(broken(11, "inf,"),
                      Catch::Contains("line 12: layer 0 bias 1: item 0 ('inf') is not finite"));
  REQUIRE_THROWS_WITH(broken(1, "2,2,1,"),
                      Catch::Contains("line 2: header (layers, inputs, outputs, largest layer) has "
                                      "3 values, expected 4"));
  REQUIRE_THROWS_WITH(broken(1, "2,2.5,1,2,"),
                      Catch::Contains("line 2: input size must be a positive integer, got 2.5"));
  REQUIRE_THROWS_WITH(broken(2, "2,2,2,1,"),
                      Catch::Contains("line 3: layer sizes has 4 values, expected 3"));
  REQUIRE_THROWS_WITH(broken(2, "3,2,1,"),
                      Catch::Contains("line 3: layer sizes start with 3 and end with 1, but the "
                                      "header says 2 inputs and 1 outputs"));
  REQUIRE_THROWS_WITH(broken(4, "-1.0,"),
                      Catch::Contains("line 5: input minima has 1 values, expected 2"));
  REQUIRE_THROWS_WITH(broken(6, "0.5,1.0,"),
                      Catch::Contains("line 7: input and output means has 2 values, expected 3"));
  REQUIRE_THROWS_WITH(broken(7, "2.0,0.0,3.0,"), Catch::Contains("line 8: range 1 is zero"));
  REQUIRE_THROWS_WITH(broken(4, "-1.0,3.0,"),
                      Catch::Contains("input 1: minimum 3 exceeds maximum 2"));

  std::vector<std::string> lines = tiny_nnet_lines();
  lines.pop_back();
  REQUIRE_THROWS_WITH(load_nnet(t.write("short.nnet", join(lines))),
                      Catch::Contains("short.nnet: line 14: unexpected end of file, expected "
                                      "layer 1 bias 0"));
  lines = tiny_nnet_lines();
  lines.push_back("");
  lines.push_back("1.0,");
  REQUIRE_THROWS_WITH(
      load_nnet(t.write("long.nnet", join(lines))),
      Catch::Contains("long.nnet: line 16: unexpected content after the last bias"));
  // Blank lines, CRLF line ends, missing trailing commas and any flag line are accepted.
  lines = tiny_nnet_lines();
  lines.insert(lines.begin() + 3, "");
  for (auto& l : lines) l += "\r";
  lines[5] = "-1.0,-2.0\r";
  lines[4] = "unused flag, not parsed\r";
  const Network ok = load_nnet(t.write("crlf.nnet", join(lines)));
  CHECK(ok.forward(Eigen::Vector2d(1.0, 2.0))[0] == Approx(7.9375).epsilon(1e-15));
}
