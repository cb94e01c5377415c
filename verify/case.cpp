#include "constellation/verify/case.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <cmath>

#include "constellation/error.hpp"
#include "constellation/network_io.hpp"
#include "constellation/rng.hpp"

namespace constellation::verify {

std::string_view to_string(Tier t) { return t == Tier::kQuick ? "quick" : "full"; }

Tier tier_from_string(std::string_view name) {
  if (name == "quick") return Tier::kQuick;
  if (name == "full") return Tier::kFull;
  throw InvalidInput(fmt::format("--tier: unknown tier '{}' (known: quick, full)", name));
}

std::string_view to_string(LimitRule r) {
  switch (r) {
    case LimitRule::kTargetMass:
      return "target-mass";
    case LimitRule::kBelowMinimum:
      return "below-minimum";
    case LimitRule::kAboveMinimum:
      return "above-minimum";
  }
  return "unknown";
}

json CaseSpec::to_json() const {
  json j = {{"index", index},
            {"id", id},
            {"family", family},
            {"state_dim", state_dim},
            {"dim", dim},
            {"correlated", correlated},
            {"shrunken_box", shrunken_box},
            {"limit_rule", std::string(verify::to_string(limit_rule))},
            {"target_safe_mass", target_safe_mass},
            {"enumerable", enumerable},
            {"seed", seed}};
  if (family == "random") {
    j["sizes"] = sizes;
    j["weight_scale"] = weight_scale;
    j["network_seed"] = network_seed;
  } else {
    j["dataset"] = dataset;
  }
  return j;
}

namespace {

// A case of the random family: a random_network of `hidden` widths (state inputs first).
struct RandomCase {
  int d = 1;
  std::vector<int> hidden;
  int state_dim = 0;
  double scale = 1.0;  // weight scale
  bool correlated = false;
  bool shrunken_box = false;
  LimitRule rule = LimitRule::kTargetMass;
  double target = 0.5;  // target safe mass (kTargetMass only)
};

// A case of the dataset family: a shipped network of datasets/networks/.
struct DatasetCase {
  std::string file;
  int state_dim = 0;
  int d = 1;
  int neurons = 0;  // hidden neurons in all (decides enumerability)
  bool correlated = false;
  bool shrunken_box = false;
  LimitRule rule = LimitRule::kTargetMass;
  double target = 0.5;
};

// Small enough that every leaf can be built.
bool enumerable(int d, int neurons) { return (d <= 3 && neurons <= 16) || neurons <= 8; }

int total_neurons(const std::vector<int>& hidden) {
  int neurons = 0;
  for (int w : hidden) neurons += w;
  return neurons;
}

struct Builder {
  std::uint64_t seed;
  Tier tier;
  std::vector<CaseSpec> cases;

  void random(const RandomCase& r) {
    CaseSpec c;
    c.family = "random";
    c.dim = r.d;
    c.state_dim = r.state_dim;
    c.sizes = {r.state_dim + r.d};
    for (int w : r.hidden) c.sizes.push_back(w);
    c.sizes.push_back(1);
    c.weight_scale = r.scale;
    c.enumerable = enumerable(r.d, total_neurons(r.hidden));
    std::string arch;
    for (int w : r.hidden) {
      if (!arch.empty()) arch += 'x';
      arch += std::to_string(w);
    }
    finish(c,
           fmt::format("rand-d{}-w{}{}-s{}", r.d, arch, r.state_dim > 0 ? "-state" : "", r.scale),
           r.correlated, r.shrunken_box, r.rule, r.target);
  }

  void dataset(const DatasetCase& ds) {
    CaseSpec c;
    c.family = "dataset";
    c.dataset = "datasets/networks/" + ds.file;
    c.state_dim = ds.state_dim;
    c.dim = ds.d;
    c.enumerable = enumerable(ds.d, ds.neurons);
    const std::string stem = ds.file.substr(0, ds.file.find(".json"));
    finish(c, stem, ds.correlated, ds.shrunken_box, ds.rule, ds.target);
  }

  void finish(CaseSpec& c, const std::string& stem, bool corr, bool shrunk, LimitRule rule,
              double target) {
    c.index = static_cast<int>(cases.size());
    c.correlated = corr;
    c.shrunken_box = shrunk;
    c.limit_rule = rule;
    c.target_safe_mass = rule == LimitRule::kTargetMass ? target : 0.0;
    c.seed =
        derive_stream(StreamPurpose::kCaseGeneration, seed, static_cast<std::uint64_t>(c.index));
    c.network_seed = c.seed % 1000003;
    std::string limit = rule == LimitRule::kTargetMass ? fmt::format("t{:.0e}", target)
                                                       : std::string(to_string(rule));
    c.id = fmt::format("{}{:03d}-{}-{}{}-{}", tier == Tier::kQuick ? "q" : "f", c.index, stem,
                       corr ? "corr" : "diag", shrunk ? "-box" : "", limit);
    cases.push_back(c);
  }
};

void quick_cases(Builder& b) {
  using R = LimitRule;
  b.dataset({.file = "random_1x5x1_seed5.json", .d = 1, .neurons = 5, .target = 0.5});
  b.dataset({.file = "random_2x4x4x1_seed4.json",
             .d = 2,
             .neurons = 8,
             .correlated = true,
             .target = 0.1});
  b.random({.d = 2, .hidden = {8}, .target = 1e-4});
  b.random({.d = 2,
            .hidden = {6, 6},
            .scale = 2.0,
            .correlated = true,
            .shrunken_box = true,
            .target = 0.9});
  b.dataset({.file = "random_3x6x1_seed6.json", .d = 3, .neurons = 6, .target = 0.3});
  b.random({.d = 3, .hidden = {5, 5}, .state_dim = 4, .correlated = true, .target = 0.05});
  b.random({.d = 5, .hidden = {6}, .target = 0.5});
  b.random({.d = 12, .hidden = {5}, .scale = 0.5, .correlated = true, .target = 0.5});
  b.dataset({.file = "random_62x8x8x1_seed7.json",
             .state_dim = 60,
             .d = 2,
             .neurons = 16,
             .target = 0.2});
  b.random({.d = 2, .hidden = {4}, .correlated = true, .target = 1e-6});
  b.random({.d = 2, .hidden = {5, 5}, .rule = R::kBelowMinimum});
  b.random({.d = 2, .hidden = {5, 5}, .rule = R::kAboveMinimum});
  b.random({.d = 1,
            .hidden = {8, 8},
            .state_dim = 2,
            .scale = 0.5,
            .shrunken_box = true,
            .target = 1e-2});
}

void full_cases(Builder& b) {
  using R = LimitRule;
  const std::vector<double> targets = {0.9, 0.5, 0.1, 1e-2, 1e-3, 1e-4, 1e-6};
  const std::vector<double> scales = {0.5, 1.0, 2.0};
  struct Arch {
    int d;
    std::vector<int> hidden;
  };
  const std::vector<Arch> archs = {
      {1, {4}},       {1, {16}},      {1, {8, 8}},   {1, {4, 4, 4}}, {1, {64}},   {2, {2}},
      {2, {4}},       {2, {8}},       {2, {16}},     {2, {4, 4}},    {2, {8, 8}}, {2, {4, 4, 4}},
      {2, {5, 5, 5}}, {2, {32}},      {2, {16, 16}}, {2, {64, 64}},  {3, {4}},    {3, {8}},
      {3, {5, 5}},    {3, {4, 4, 4}}, {3, {16}},     {3, {32, 32}},  {5, {4}},    {5, {8}},
      {5, {4, 4}},    {5, {16}},      {5, {32}},     {12, {4}},      {12, {8}},   {12, {16}},
      {12, {32, 32}}, {12, {64, 64}},
  };
  int k = 0;
  for (const Arch& a : archs) {
    for (int rep = 0; rep < 3; ++rep, ++k) {
      const double t = targets[static_cast<std::size_t>(k * 3 + rep) % targets.size()];
      // Targets below 1e-2 on enumerable networks only (below 1e-3 the limit is bisected on
      // the leaves' exact safe masses).
      const bool small_target_ok = enumerable(a.d, total_neurons(a.hidden));
      b.random({.d = a.d,
                .hidden = a.hidden,
                .state_dim = (k % 2 == 1) ? 4 : 0,
                .scale = scales[static_cast<std::size_t>(k) % 3],
                .correlated = k % 2 == 0,
                .shrunken_box = k % 3 == 2,
                .target = small_target_ok ? t : std::max(t, 1e-2)});
    }
  }
  for (int d : {1, 2, 3, 5}) {
    b.random({.d = d, .hidden = {6}, .rule = R::kBelowMinimum});
    b.random({.d = d, .hidden = {6}, .correlated = true, .rule = R::kAboveMinimum});
    b.random({.d = d,
              .hidden = {4, 4},
              .state_dim = 2,
              .scale = 2.0,
              .correlated = true,
              .shrunken_box = true,
              .rule = R::kBelowMinimum});
    b.random({.d = d,
              .hidden = {4, 4},
              .state_dim = 2,
              .scale = 2.0,
              .shrunken_box = true,
              .rule = R::kAboveMinimum});
  }
  b.dataset({.file = "random_1x5x1_seed5.json", .d = 1, .neurons = 5, .target = 1e-6});
  b.dataset({.file = "random_2x4x1_seed2.json",
             .d = 2,
             .neurons = 4,
             .correlated = true,
             .target = 1e-4});
  b.dataset({.file = "random_2x6x1_seed3.json",
             .d = 2,
             .neurons = 6,
             .shrunken_box = true,
             .target = 0.5});
  b.dataset({.file = "random_2x4x4x1_seed4.json",
             .d = 2,
             .neurons = 8,
             .correlated = true,
             .target = 1e-2});
  b.dataset({.file = "random_2x8x8x1_seed1.json", .d = 2, .neurons = 16, .target = 0.1});
  b.dataset({.file = "random_3x6x1_seed6.json",
             .d = 3,
             .neurons = 6,
             .correlated = true,
             .target = 1e-3});
  b.dataset({.file = "random_62x8x8x1_seed7.json",
             .state_dim = 60,
             .d = 2,
             .neurons = 16,
             .correlated = true,
             .target = 0.5});
  b.dataset({.file = "random_68x64x64x1_seed8.json",
             .state_dim = 66,
             .d = 2,
             .neurons = 128,
             .target = 0.5});
  b.dataset({.file = "random_72x64x64x1_seed9.json",
             .state_dim = 60,
             .d = 12,
             .neurons = 128,
             .target = 0.5});
}

}  // namespace

std::vector<CaseSpec> generate_cases(Tier tier, std::uint64_t seed) {
  Builder b{seed, tier, {}};
  if (tier == Tier::kQuick) {
    quick_cases(b);
  } else {
    full_cases(b);
  }
  return b.cases;
}

CaseProblem build_problem(const CaseSpec& spec, const std::filesystem::path& source_dir) {
  CaseProblem p;
  if (spec.family == "random") {
    p.full_network = std::make_shared<const Network>(
        random_network(spec.sizes, spec.network_seed, spec.weight_scale));
  } else {
    p.full_network = std::make_shared<const Network>(load_network(source_dir / spec.dataset));
  }
  const int d = spec.dim;
  if (p.full_network->input_size() != spec.state_dim + d)
    throw InvalidInput(fmt::format("case {}: network has {} inputs, the case expects {} + {}",
                                   spec.id, p.full_network->input_size(), spec.state_dim, d));
  RandomStream rng(spec.seed, derive_stream(StreamPurpose::kCaseGeneration, 1, 0));
  p.state = rng.normal_vector(spec.state_dim);
  p.cost = spec.state_dim > 0
               ? std::make_shared<const Network>(p.full_network->condition_on_state(p.state))
               : p.full_network;
  Eigen::VectorXd mean(d), sd(d);
  for (int i = 0; i < d; ++i) {
    mean[i] = 0.5 * rng.normal();
    sd[i] = std::exp(std::log(0.3) + rng.uniform() * (std::log(1.5) - std::log(0.3)));
  }
  if (spec.correlated && d > 1) {
    // A random correlation matrix: normalised A Aᵀ + (d/2) I, never close to singular.
    Eigen::MatrixXd A(d, d);
    for (int i = 0; i < d; ++i)
      for (int j = 0; j < d; ++j) A(i, j) = rng.normal();
    Eigen::MatrixXd R = A * A.transpose() + 0.5 * d * Eigen::MatrixXd::Identity(d, d);
    const Eigen::VectorXd s = R.diagonal().cwiseSqrt().cwiseInverse();
    R = s.asDiagonal() * R * s.asDiagonal();
    const Eigen::MatrixXd cov = sd.asDiagonal() * R * sd.asDiagonal();
    p.policy = Gaussian(mean, 0.5 * (cov + cov.transpose()));
  } else {
    p.policy = Gaussian::from_std(mean, sd);
  }
  const Eigen::VectorXd s = p.policy.std_devs();
  Eigen::VectorXd lo(d), hi(d);
  for (int i = 0; i < d; ++i) {
    const double a = spec.shrunken_box ? 1.0 + 1.5 * rng.uniform() : kDefaultBoxStdDevs;
    const double b = spec.shrunken_box ? 1.0 + 1.5 * rng.uniform() : kDefaultBoxStdDevs;
    lo[i] = mean[i] - a * s[i];
    hi[i] = mean[i] + b * s[i];
  }
  p.box = Box::validated(lo, hi, spec.id + ": box");
  return p;
}

int pattern_index(const Network& net, int layer, int neuron) {
  int offset = 0;
  for (int k = 0; k < layer; ++k) offset += net.layer_size(k);
  return offset + neuron;
}

AffineMap affine_on_pattern(const Network& net, const std::string& pattern, int output) {
  const int d = net.input_size();
  Eigen::MatrixXd M = Eigen::MatrixXd::Identity(d, d);
  Eigen::VectorXd v = Eigen::VectorXd::Zero(d);
  int offset = 0;
  for (int k = 0; k < net.num_layers(); ++k) {
    const DenseLayer& L = net.layer(k);
    Eigen::MatrixXd M2 = L.weights * M;
    Eigen::VectorXd v2 = L.weights * v + L.biases;
    if (k + 1 < net.num_layers()) {
      for (int j = 0; j < net.layer_size(k); ++j) {
        if (pattern[static_cast<std::size_t>(offset + j)] != '1') {
          M2.row(j).setZero();
          v2[j] = 0.0;
        }
      }
      offset += net.layer_size(k);
    }
    M = std::move(M2);
    v = std::move(v2);
  }
  return {M.row(output).transpose(), v[output]};
}

}  // namespace constellation::verify
