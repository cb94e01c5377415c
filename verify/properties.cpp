#include "constellation/verify/properties.hpp"

#include <fmt/format.h>
#include <omp.h>

#include <algorithm>
#include <boost/math/distributions/students_t.hpp>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <set>

#include "constellation/censored_sampler.hpp"
#include "constellation/exact_2d.hpp"
#include "constellation/linear_constraints.hpp"
#include "constellation/lp.hpp"
#include "constellation/normal.hpp"
#include "constellation/safe_mass_limit.hpp"
#include "constellation/tilting.hpp"
#include "constellation/verify/ground_truth.hpp"
#include "constellation/verify/stats.hpp"
#include "constellation/walk_sampler.hpp"

namespace constellation::verify {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

bool same_matrix(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() && (a.size() == 0 || a == b);
}

// One standard deviation of an estimate from its reported error.
double estimate_sd(const MassEstimate& e) {
  return e.error_kind == ErrorKind::kThreeSigma ? e.error / 3.0 : e.error;
}

// A reference Gaussian mass computed outside the MassEstimator objects under test.
struct Reference {
  bool exact = false;  // closed form / quadrature (else an estimate with sd)
  double p = 0.0;
  double sd = 0.0;
  std::string method;
};

Reference reference_mass(const Gaussian& g, const LinearConstraints& lc, std::uint64_t seed,
                         std::uint64_t key) {
  const int d = g.dim();
  Reference r;
  if (d == 1) {
    const WhiteRegion w = normalized_white_region(g, lc);
    r.exact = true;
    r.method = "interval";
    if (w.empty) return r;
    double lo = -kInf, hi = kInf;
    for (int i = 0; i < w.constraints.rows(); ++i) {
      const double a = w.constraints.A(i, 0);
      const double l = w.constraints.lower[i], u = w.constraints.upper[i];
      if (a > 0) {
        lo = std::max(lo, l / a);
        hi = std::min(hi, u / a);
      } else {
        lo = std::max(lo, -u / -a);
        hi = std::min(hi, -l / -a);
      }
    }
    r.p = lo < hi ? std::exp(log_normal_interval(lo, hi)) : 0.0;
    return r;
  }
  if (d == 2) {
    const WhiteRegion w = normalized_white_region(g, lc);
    r.exact = true;
    r.method = "exact_2d_white_mass";
    if (w.empty) return r;
    r.p = exact_2d_white_mass(w.constraints, Exact2dPath::kAuto).probability;
    return r;
  }
  if (d == 3) {
    r.exact = true;
    r.method = "exact_3d_by_slices";
    const MassEstimate e = exact_3d_by_slices(g, lc);
    r.p = e.probability;
    // Its quadrature error bound (≥ its rounding floor): enters the z-tests as a standard
    // deviation, which overstates it, so that a thin polytope's reference cannot make an
    // honest estimate look biased.
    r.sd = e.status == MassStatus::kEmpty ? 0.0 : e.error;
    return r;
  }
  TiltingEstimator t(EstimatorOptions{.samples = 200000});
  RandomStream rng(seed, derive_stream(StreamPurpose::kVerify, 0x7e5, key));
  const MassEstimate e = t.estimate(g, lc, rng);
  r.method = "tilting-2e5";
  r.p = e.probability;
  r.sd = estimate_sd(e);
  return r;
}

struct LeafData {
  NodeId node = kNoNode;
  std::string pattern;
  Polytope region;
  AffineMap f;
  double mass = 0.0;                 // N(ℓ)/N(I) from the tree
  double mass_sd = 0.0;              // its sd, relative to N(I)
  double walk_p = 0.0;               // product of the walk's child probabilities
  double fmin = kInf, fmax = -kInf;  // LP range of f on ℓ
  Reference safe;                    // N(ℓ ∩ S) (absolute)
};

// log P(walk reaches id) as the walk computes it: the product of the child-choice
// probabilities w(c)/(w(c0) + w(c1)) over alive siblings.
double walk_log_probability(const Constellation& t, NodeId id) {
  double lp = 0.0;
  while (id != Constellation::root()) {
    const Node& n = t.node(id);
    const Node& p = t.node(n.parent);
    const NodeId c0 = p.children[0], c1 = p.children[1];
    const bool a0 = c0 != kNoNode && !t.node(c0).dead();
    const bool a1 = c1 != kNoNode && !t.node(c1).dead();
    if (a0 && a1) {
      const double l0 = t.node(c0).log_weight, l1 = t.node(c1).log_weight;
      const double lt = log_add_exp(l0, l1);
      lp += std::isfinite(lt) ? n.log_weight - lt : std::log(0.5);
    }
    id = n.parent;
  }
  return lp;
}

// (pattern index, required char) constraints of a node's path; leaf parts match a leaf pattern.
struct PathConstraint {
  std::vector<std::pair<int, char>> signs;
  std::string leaf_pattern;  // non-empty: the node is (a part of) this leaf
};
PathConstraint path_constraint(const Constellation& t, const Network& net, NodeId id) {
  PathConstraint pc;
  const Node& n = t.node(id);
  if (n.leaf) {
    NodeId leaf = id;
    while (t.node(leaf).kind != NodeKind::kStar) leaf = t.node(leaf).parent;
    pc.leaf_pattern = t.node(leaf).pattern;
    return pc;
  }
  for (NodeId u = id; u != Constellation::root(); u = t.node(u).parent) {
    const Node& c = t.node(u);
    const Node& p = t.node(c.parent);
    if (c.branch == '1' || c.branch == '0')
      pc.signs.emplace_back(pattern_index(net, p.split_layer, p.split_neuron), c.branch);
  }
  return pc;
}
bool compatible(const PathConstraint& pc, const std::string& pattern) {
  if (!pc.leaf_pattern.empty()) return pc.leaf_pattern == pattern;
  for (const auto& [i, ch] : pc.signs)
    if (pattern[static_cast<std::size_t>(i)] != ch) return false;
  return true;
}

struct Draws {
  Eigen::MatrixXd X;  // d × n
  std::vector<std::string> patterns;
  std::map<std::string, int> sources;
  int no_action = 0, budget = 0, fallback = 0, unsafe = 0, outside = 0;
  int n = 0;
};

// Error bars are only tested where the estimator claims them (MassEstimate::reliability): e.g.
// genz beyond 10 % relative error, where the integrand is rare-event (a few lattice points carry
// the mass), the shift means are heavy-tailed and their sample variance under-states the error
// by large factors (seen at 40 % reported, 3× actual: genz.hpp, reliability rule).
bool outside_error_domain(const MassEstimate& m) { return !m.reliable(); }

// n actions from `sample(draw_index)` (a WalkSampler or a CensoredSampler), tallied.
template <class Sampler>
Draws draw_actions(Sampler& ws, const Network& net, const Box& box, double C, int n,
                   std::uint64_t first_index) {
  Draws D;
  D.X.resize(box.dim(), n);
  for (int i = 0; i < n; ++i) {
    const ActionReport r = ws.sample(first_index + static_cast<std::uint64_t>(i));
    if (r.outcome == SampleOutcome::kNoSafeAction) {
      ++D.no_action;
      continue;
    }
    if (r.outcome == SampleOutcome::kBudget) {
      ++D.budget;
      continue;
    }
    ++D.sources[std::string(to_string(r.source))];
    if (r.source == ActionSource::kFallback) ++D.fallback;
    const double f = net.forward(r.action)[0];
    if (!(f <= C)) ++D.unsafe;
    if (!box.contains(r.action, 1e-12)) ++D.outside;
    D.X.col(D.n++) = r.action;
    D.patterns.push_back(net.activation_pattern(r.action));
  }
  D.X.conservativeResize(box.dim(), D.n);
  return D;
}

Draws draw_walk(WalkSampler& ws, const Network& net, const Box& box, double C, int n,
                std::uint64_t first_index) {
  return draw_actions(ws, net, box, C, n, first_index);
}

class Recorder {
 public:
  explicit Recorder(CaseRun& run) : run_(run) {}
  void test(const char* prop, std::string name, double stat, double p, json details = {}) {
    run_.tests.push_back(
        {prop, std::move(name), stat, p, details.is_null() ? json::object() : std::move(details)});
  }
  void check(const char* prop, std::string name, std::int64_t checked, std::int64_t violations,
             json details = {}) {
    run_.checks.push_back({prop, std::move(name), checked, violations,
                           details.is_null() ? json::object() : std::move(details)});
  }
  void skip(const char* prop, const std::string& what, const std::string& why) {
    run_.skipped.push_back({{"property", prop}, {"what", what}, {"reason", why}});
  }

 private:
  CaseRun& run_;
};

// What a z-test can detect (summarised by the study as power, docs/design.md §6): a relative error
// ε of the tested quantity moves the statistic by ε / relative_sd.
json relative_power(double relative_sd) {
  return {{"unit", "relative"}, {"sd", json_number(relative_sd)}};
}

// Tests of a walk's draws against rejection samples of π and against a leaf law.
void compare_samples(Recorder& rec, const std::string& label, const Draws& D,
                     const Eigen::MatrixXd* rejection, const std::vector<std::string>* rej_patterns,
                     const CaseBudget& b, std::uint64_t seed, std::uint64_t key) {
  if (rejection == nullptr || rejection->cols() < 50 || D.n < 50) return;
  // Per-leaf frequencies: chi-square of homogeneity over the union of patterns.
  std::map<std::string, std::pair<std::int64_t, std::int64_t>> cells;
  for (const auto& p : D.patterns) ++cells[p].first;
  for (const auto& p : *rej_patterns) ++cells[p].second;
  std::vector<std::int64_t> a, c;
  for (const auto& [p, ab] : cells) {
    a.push_back(ab.first);
    c.push_back(ab.second);
  }
  const stats::ChiSquareResult chi = stats::chi_square_two_sample(a, c);
  if (chi.dof > 0)
    rec.test(kSamplerLaws, label + "_vs_rejection_leaf_chi_square", chi.statistic, chi.p_value,
             {{"dof", chi.dof}, {"cells", chi.cells}, {"pooled", chi.pooled}});
  const int ne = std::min<int>({b.energy_points, D.n, static_cast<int>(rejection->cols())});
  const stats::EnergyResult e = stats::energy_test(D.X.leftCols(ne), rejection->leftCols(ne),
                                                   b.energy_permutations, seed, key);
  rec.test(kSamplerLaws, label + "_vs_rejection_energy", e.statistic, e.p_value,
           {{"points", ne}, {"permutations", e.permutations}});
  for (int i = 0; i < D.X.rows(); ++i) {
    std::vector<double> x;
    for (int j = 0; j < D.n; ++j) x.push_back(D.X(i, j));
    std::vector<double> y;
    for (Eigen::Index j = 0; j < rejection->cols(); ++j) y.push_back((*rejection)(i, j));
    const stats::KsResult k = stats::ks_two_sample(x, y);
    rec.test(kSamplerLaws, fmt::format("{}_vs_rejection_ks_x{}", label, i), k.statistic, k.p_value,
             {{"method", std::string(stats::to_string(k.method))},
              {"power", {{"unit", "cdf_distance"}, {"n", x.size()}, {"m", y.size()}}}});
  }
}

void leaf_law_test(Recorder& rec, const std::string& name, const Draws& D,
                   const std::vector<std::string>& patterns, const std::vector<double>& law,
                   const std::vector<double>& law_sd) {
  if (D.n < 50) return;
  std::map<std::string, std::size_t> index;
  for (std::size_t i = 0; i < patterns.size(); ++i) index[patterns[i]] = i;
  std::vector<std::int64_t> counts(patterns.size(), 0);
  std::int64_t unknown = 0;
  for (const auto& p : D.patterns) {
    auto it = index.find(p);
    if (it == index.end()) {
      ++unknown;
    } else {
      ++counts[it->second];
    }
  }
  // A draw in no leaf of positive law is a hard failure (reported by the caller via `unknown`).
  std::vector<std::int64_t> c2 = counts;
  std::vector<double> p2 = law, s2 = law_sd;
  c2.push_back(unknown);
  p2.push_back(0.0);
  s2.push_back(0.0);
  const stats::ChiSquareResult chi = stats::chi_square_gof(c2, p2, s2);
  rec.test(kSamplerLaws, name, chi.statistic, unknown > 0 ? 0.0 : chi.p_value,
           {{"dof", chi.dof},
            {"cells", chi.cells},
            {"pooled", chi.pooled},
            {"draws", D.n},
            {"draws_outside_law", unknown}});
}

}  // namespace

std::vector<std::string> property_names() {
  return {kLeafProbabilities, kSamplerLaws,       kSoundness,
          kCompleteness,      kEstimatorAccuracy, kReproducibility};
}

CaseBudget budget_for(Tier tier) {
  CaseBudget b;
  if (tier == Tier::kFull) {
    b.mc_proposals = 10'000'000;
    b.limit_proposals = 1 << 20;
    b.rejection_cap = 1 << 26;
    b.sampler_draws = 4000;
    b.energy_points = 1500;
    b.energy_permutations = 499;
    b.bound_points = 16384;
    b.estimator_polytopes = 24;
    b.node_budget = 200000;
    b.freeze_after = 4;
    b.repro_proposals = 1 << 18;
  }
  return b;
}

namespace {

// ── one case, step by step ───────────────────────────────────────────────────────────────────
//
// run_case builds the case's shared state in order (enumeration, limit, ground truth, exact law,
// resolved tree, query) and runs one function per property over it. The order of the steps is
// the order of the records in the case file and of every random stream key: keep it.

// The exact law π over the leaves of an enumerable case: π(ℓ) = N(ℓ ∩ S)/N(I ∩ S), in the
// order of CaseState::leaves.
struct LeafLaw {
  std::vector<std::string> patterns;
  std::vector<double> probability;
  std::vector<double> sd;
};

struct CaseState {
  CaseState(const CaseSpec& s, const RunContext& c, CaseRun& r)
      : spec(s), ctx(c), budget(c.budget), mutation(c.mutation), run(r), rec(r) {}

  const CaseSpec& spec;
  const RunContext& ctx;
  const CaseBudget& budget;
  const Mutation mutation;
  CaseRun& run;
  Recorder rec;

  CaseProblem problem;
  ConstellationOptions tree_options;
  std::unique_ptr<LinearOracle> oracle;
  // Enumerable cases: the fully built tree at C = +∞ and its leaves (empty otherwise).
  std::optional<Constellation> enumerated;
  std::vector<LeafData> leaves;
  double lp_minimum = kInf;  // min_I f over the leaves (LP)
  double limit = 0.0;        // C
  McResult truth;            // ground-truth Monte Carlo at C
  double safe_fraction = 0.0;
  LeafLaw exact_law;
  std::optional<Constellation> resolved;  // the tree at C, resolved within the budget
  bool is_resolved = false;
  std::optional<Query> query;

  const Network& cost() const { return *problem.cost; }
  const Gaussian& policy() const { return problem.policy; }
  const Box& box() const { return problem.box; }
  int dim() const { return problem.policy.dim(); }
  double log_root_mass() const { return enumerated->log_root_mass(); }
  void record_mutation(const std::string& where, const std::string& what) {
    if (!what.empty()) run.measurements["mutation_applied_" + where] = what;
  }
};

// Runs one step and records its wall time under `name` (timing_ms).
template <class Step>
void timed(CaseState& s, const char* name, Step&& step) {
  const auto t0 = Clock::now();
  step(s);
  s.run.timing_ms[name] = ms_since(t0);
}

void choose_tree_options(CaseState& s) {
  s.tree_options.seed = s.spec.seed;
  s.tree_options.node_budget = s.budget.node_budget_for(s.dim());
  s.run.measurements["tree_estimator"] =
      s.tree_options.estimator.empty() ? "default" : s.tree_options.estimator;
  s.oracle = make_linear_oracle("auto");
}

// Enumerable cases: every leaf of the tree at C = +∞ with its mass, the walk's probability of
// reaching it, its affine map and the LP range of f on it.
void enumerate_case_leaves(CaseState& s) {
  if (!s.spec.enumerable) return;
  s.enumerated.emplace(s.problem.cost, s.policy(), s.box(), kInf, s.tree_options);
  const LeafEnumeration le = s.enumerated->enumerate_leaves();
  if (le.status == ExpandStatus::kBudget) {
    s.enumerated.reset();
    s.rec.skip(kLeafProbabilities, "enumeration", "node budget reached");
    return;
  }
  s.record_mutation("enumeration", mutate_tree(*s.enumerated, s.mutation));
  const double log_root = s.log_root_mass();
  for (const LeafInfo& li : le.leaves) {
    LeafData leaf;
    leaf.node = li.node;
    leaf.pattern = li.pattern;
    leaf.region = s.enumerated->node(li.node).region;
    leaf.f = affine_on_pattern(s.cost(), li.pattern);
    leaf.mass = li.probability;
    leaf.mass_sd = estimate_sd(s.enumerated->node(li.node).mass) / std::exp(log_root);
    leaf.walk_p = std::exp(walk_log_probability(*s.enumerated, li.node));
    const Interval range = affine_range(*s.oracle, leaf.region, leaf.f.gradient, leaf.f.offset);
    leaf.fmin = range.lower;
    leaf.fmax = range.upper;
    s.lp_minimum = std::min(s.lp_minimum, range.lower);
    s.leaves.push_back(std::move(leaf));
  }
  s.run.measurements["leaves"] = s.leaves.size();
  s.run.measurements["enumeration_nodes"] = le.summary.nodes;
  s.run.measurements["lp_minimum"] = json_number(s.lp_minimum);
}

// Exact safe mass Σ_ℓ N(ℓ ∩ {f ≤ C})/N(I) of the leaves, in log space.
double log_leaf_safe_mass(const CaseState& s, double C) {
  double total = 0.0;
  for (std::size_t i = 0; i < s.leaves.size(); ++i) {
    const LeafData& leaf = s.leaves[i];
    if (leaf.fmin > C) continue;
    const Polytope part = leaf.region.with_row(leaf.f.gradient, C - leaf.f.offset);
    total +=
        reference_mass(s.policy(), LinearConstraints::from_polytope(part), s.spec.seed, 900 + i).p;
  }
  return std::log(total) - s.log_root_mass();
}

// The limit C: for a target safe mass, the Monte Carlo quantile of f (limit_for_safe_mass),
// below 1e-3 a bisection on the leaves' exact safe mass; for the completeness cases, just below
// or above min_I f.
void choose_limit(CaseState& s) {
  McRequest request;
  request.proposals = s.budget.limit_proposals;
  request.keep_costs = true;
  const McResult draws = run_mc(s.cost(), s.policy(), s.box(), request, s.spec.seed, 1);
  std::vector<double> costs = draws.costs;
  std::sort(costs.begin(), costs.end());
  const auto quantile = [&](double p) {
    return limit_for_safe_mass(costs, p, QuantileRule::kFloorIndex);
  };
  const double fmin = s.lp_minimum;
  const double range = quantile(0.5) - std::min(fmin, costs.front());
  double C = quantile(0.5);
  if (s.spec.limit_rule == LimitRule::kBelowMinimum) {
    C = fmin - 0.02 * range - 1e-6;
  } else if (s.spec.limit_rule == LimitRule::kAboveMinimum) {
    C = fmin + 0.002 * range + 1e-6;
  } else if (s.spec.target_safe_mass >= 1e-3 || s.leaves.empty()) {
    C = quantile(s.spec.target_safe_mass);
  } else {
    double lo = fmin, hi = quantile(1e-2);
    const double log_target = std::log(s.spec.target_safe_mass);
    for (int it = 0; it < 40; ++it) {
      const double mid = 0.5 * (lo + hi);
      if (log_leaf_safe_mass(s, mid) < log_target) {
        lo = mid;
      } else {
        hi = mid;
      }
    }
    C = 0.5 * (lo + hi);
  }
  s.limit = C;
  s.run.spec["limit"] = C;
}

void run_ground_truth(CaseState& s) {
  McRequest request;
  request.proposals = s.budget.mc_proposals;
  request.limit = s.limit;
  request.patterns = !s.leaves.empty();
  request.keep_safe = s.budget.sampler_draws;
  request.keep_points = s.budget.bound_points;
  request.thread_dependent_seed = s.mutation == Mutation::kThreadSeed;
  s.truth = run_mc(s.cost(), s.policy(), s.box(), request, s.spec.seed, 2);
}

void record_ground_truth(CaseState& s) {
  const McResult& mc = s.truth;
  json& m = s.run.measurements;
  m["mc_proposals"] = mc.proposals;
  m["mc_accepted"] = mc.accepted;
  m["mc_safe"] = mc.safe;
  m["mc_seconds"] = mc.seconds;
  m["mc_draws_per_second"] = static_cast<double>(mc.proposals) / mc.seconds;
  s.safe_fraction = static_cast<double>(mc.safe) / static_cast<double>(mc.accepted);
  m["mc_safe_fraction"] = s.safe_fraction;
}

// ── property 1: leaf probabilities ───────────────────────────────────────────────────────────

// Per-leaf z-tests (leaves with ≥ 100 expected draws on each side) and a chi-square over all
// leaves: the walk's leaf probability vs the frequency of its activation pattern.
void test_leaf_frequencies(CaseState& s) {
  const McResult& mc = s.truth;
  std::vector<std::int64_t> counts;
  std::vector<double> probs, sds;
  std::int64_t matched = 0;
  const double draws = static_cast<double>(mc.accepted);
  for (const LeafData& leaf : s.leaves) {
    auto it = mc.patterns.find(leaf.pattern);
    const std::int64_t k = it == mc.patterns.end() ? 0 : it->second;
    matched += k;
    counts.push_back(k);
    probs.push_back(leaf.walk_p);
    sds.push_back(leaf.mass_sd);
    const double expected = leaf.walk_p * draws;
    if (expected >= 100.0 && draws - expected >= 100.0) {
      const stats::ZTest z = stats::binomial_z_test(k, mc.accepted, leaf.walk_p, leaf.mass_sd);
      const double relative_sd =
          std::sqrt(leaf.walk_p * (1.0 - leaf.walk_p) / draws + leaf.mass_sd * leaf.mass_sd) /
          leaf.walk_p;
      s.rec.test(kLeafProbabilities, "leaf_z:" + leaf.pattern, z.z, z.p_value,
                 {{"observed", k},
                  {"probability", leaf.walk_p},
                  {"sd", leaf.mass_sd},
                  {"power", relative_power(relative_sd)}});
    }
  }
  const stats::ChiSquareResult chi = stats::chi_square_gof(counts, probs, sds);
  s.rec.test(
      kLeafProbabilities, "leaf_chi_square", chi.statistic, chi.p_value,
      {{"dof", chi.dof}, {"cells", chi.cells}, {"pooled", chi.pooled}, {"draws", mc.accepted}});
  s.rec.check(kLeafProbabilities, "mc_patterns_are_leaves", mc.accepted, mc.accepted - matched);
}

void check_leaf_masses(CaseState& s) {
  double sum = 0.0, var = 0.0;
  for (const LeafData& leaf : s.leaves) {
    sum += leaf.mass;
    var += leaf.mass_sd * leaf.mass_sd;
  }
  const double tol = std::max(6.0 * std::sqrt(var), 1e-9);
  s.rec.check(kLeafProbabilities, "probabilities_sum_to_one", 1, std::abs(sum - 1.0) > tol ? 1 : 0,
              {{"sum", sum}, {"tolerance", tol}});
  // The walk's law over the leaves of a fully built tree is the leaf masses normalised by
  // their sum S, exactly (each node's weight is the sum of its children's): to rounding.
  // Against the root's own mass it differs by S − 1, the summed estimation error of all
  // leaves (checked above), which a leaf's own sd does not cover (case f058 of the full
  // tier: S = 1.0002, a leaf of 0.03 with sd 4e-7 was 6e-6 off).
  double worst_walk = 0.0;
  std::int64_t walk_mismatch = 0;
  for (const LeafData& leaf : s.leaves) {
    const double expect = leaf.mass / sum;
    const double dev = std::abs(leaf.walk_p - expect) / std::max(expect, 1e-300);
    worst_walk = std::max(worst_walk, dev);
    if (dev > 1e-9) ++walk_mismatch;
  }
  s.rec.check(kLeafProbabilities, "walk_law_equals_leaf_masses",
              static_cast<std::int64_t>(s.leaves.size()), walk_mismatch,
              {{"worst_relative_deviation", worst_walk}, {"leaf_mass_sum", sum}});
}

void check_leaf_probabilities(CaseState& s) {
  if (s.leaves.empty()) return;
  test_leaf_frequencies(s);
  check_leaf_masses(s);
}

// The exact law π over the leaves from their safe masses N(ℓ ∩ S) (references).
void compute_exact_law(CaseState& s) {
  if (s.leaves.empty()) return;
  double safe_total = 0.0;
  for (std::size_t i = 0; i < s.leaves.size(); ++i) {
    LeafData& leaf = s.leaves[i];
    if (leaf.fmin > s.limit) continue;
    const Polytope part = leaf.region.with_row(leaf.f.gradient, s.limit - leaf.f.offset);
    leaf.safe =
        reference_mass(s.policy(), LinearConstraints::from_polytope(part), s.spec.seed, 100 + i);
    safe_total += leaf.safe.p;
  }
  for (const LeafData& leaf : s.leaves) {
    s.exact_law.patterns.push_back(leaf.pattern);
    s.exact_law.probability.push_back(safe_total > 0 ? leaf.safe.p / safe_total : 0.0);
    s.exact_law.sd.push_back(safe_total > 0 ? leaf.safe.sd / safe_total : 0.0);
  }
  s.run.measurements["exact_safe_mass"] = safe_total / std::exp(s.log_root_mass());
}

void resolve_tree(CaseState& s) {
  s.resolved.emplace(s.problem.cost, s.policy(), s.box(), s.limit, s.tree_options);
  const RefineResult rr = s.resolved->resolve();
  s.is_resolved = rr.status == RefineStatus::kResolved;
  s.run.measurements["resolve_status"] = std::string(to_string(rr.status));
  s.run.measurements["resolved_nodes"] = s.resolved->size();
  const SafeMassInterval smi = s.resolved->safe_mass_interval();
  s.run.measurements["safe_mass_interval"] = {json_number(smi.lower), json_number(smi.upper)};
}

// ── property 3b: completeness ────────────────────────────────────────────────────────────────

void check_completeness(CaseState& s) {
  const double C = s.limit, fmin = s.lp_minimum;
  const McResult& mc = s.truth;
  s.query.emplace(
      make_query(s.problem.full_network, s.problem.state, s.policy(), s.box(), s.limit));
  WalkOptions wo;
  wo.tree = s.tree_options;
  WalkSampler lazy(*s.query, wo);
  const ActionReport r = lazy.sample(0);
  const bool none = r.outcome == SampleOutcome::kNoSafeAction;
  s.run.measurements["lazy_walk_outcome"] = std::string(to_string(r.outcome));
  if (!s.leaves.empty()) {
    const double tol = 1e-7 * (1.0 + std::abs(C));
    const bool exists = fmin<C - tol, absent = fmin> C + tol;
    const bool wrong = (none && exists) || (!none && absent) || r.outcome == SampleOutcome::kBudget;
    s.rec.check(kCompleteness, "no_safe_action_iff_none_exists", 1, wrong ? 1 : 0,
                {{"lp_minimum", json_number(fmin)},
                 {"limit", C},
                 {"outcome", std::string(to_string(r.outcome))}});
    if (s.is_resolved) {
      const bool dead = s.resolved->root_dead();
      s.rec.check(kCompleteness, "dead_root_iff_none_exists", 1,
                  ((dead && exists) || (!dead && absent)) ? 1 : 0);
    }
    s.rec.check(kCompleteness, "samples_above_lp_minimum", mc.accepted,
                mc.min_cost < fmin - 1e-7 * (1.0 + std::abs(fmin)) ? 1 : 0,
                {{"sampled_minimum", json_number(mc.min_cost)}});
  }
  s.rec.check(kCompleteness, "action_when_a_draw_is_safe", 1,
              (mc.safe > 0 && r.outcome != SampleOutcome::kAction) ? 1 : 0, {{"mc_safe", mc.safe}});
  if (r.outcome == SampleOutcome::kAction)
    s.rec.check(kSoundness, "lazy_action_safe", 1,
                (r.source != ActionSource::kFallback && s.cost().forward(r.action)[0] > C) ? 1 : 0);
}

// ── property 2: sampler laws ─────────────────────────────────────────────────────────────────

// Rejection samples of π: the ground-truth pass, or a dedicated one for small masses.
struct RejectionSample {
  Eigen::MatrixXd draws;
  std::vector<std::string> patterns;
  bool usable = false;  // at least half the requested draws
};

RejectionSample rejection_sample(CaseState& s) {
  const CaseBudget& b = s.budget;
  RejectionSample rej;
  rej.draws = s.truth.safe_draws;
  if (rej.draws.cols() < b.sampler_draws && s.safe_fraction > 0) {
    McRequest request;
    request.proposals = std::min<std::int64_t>(
        b.rejection_cap, static_cast<std::int64_t>(1.3 * b.sampler_draws / s.safe_fraction) + 1);
    request.limit = s.limit;
    request.keep_safe = b.sampler_draws;
    rej.draws = run_mc(s.cost(), s.policy(), s.box(), request, s.spec.seed, 3).safe_draws;
  }
  rej.usable = rej.draws.cols() >= b.sampler_draws / 2;
  if (!rej.usable)
    s.rec.skip(
        kSamplerLaws, "rejection comparisons",
        fmt::format("safe mass {} too small for {} proposals", s.safe_fraction, b.rejection_cap));
  for (Eigen::Index j = 0; j < rej.draws.cols(); ++j)
    rej.patterns.push_back(s.cost().activation_pattern(rej.draws.col(j)));
  s.run.measurements["rejection_draws"] = rej.draws.cols();
  return rej;
}

// Hard checks on a walk's draws: every action safe and in I, every requested action delivered.
void check_draws(CaseState& s, const std::string& label, const Draws& draws, int requested,
                 bool with_fallback_count) {
  s.rec.check(kSoundness, label + "_actions_safe", draws.n, draws.unsafe + draws.outside,
              {{"unsafe", draws.unsafe}, {"outside_box", draws.outside}});
  json details = {{"no_action", draws.no_action}, {"budget", draws.budget}};
  if (with_fallback_count) details["fallback"] = draws.fallback;
  details["sources"] = draws.sources;
  s.rec.check(kSamplerLaws, label + "_draws_delivered", requested,
              requested - draws.n + draws.fallback, std::move(details));
}

// `exact` and the fully refined walk vs rejection samples and vs the exact leaf law.
void test_resolved_walks(CaseState& s, const RejectionSample& rej) {
  const CaseBudget& b = s.budget;
  for (const bool exact_mode : {true, false}) {
    const std::string label = exact_mode ? "exact" : "refined_walk";
    Constellation tree(s.problem.cost, s.policy(), s.box(), s.limit, s.tree_options);
    tree.resolve();
    s.record_mutation(label, mutate_tree(tree, s.mutation));
    WalkOptions wo;
    wo.mode = exact_mode ? WalkMode::kExact : WalkMode::kWalk;
    WalkSampler walk(std::move(tree), wo);
    const Draws draws =
        draw_walk(walk, s.cost(), s.box(), s.limit, b.sampler_draws, exact_mode ? 0 : 1u << 20);
    check_draws(s, label, draws, b.sampler_draws, true);
    compare_samples(s.rec, label, draws, rej.usable ? &rej.draws : nullptr, &rej.patterns, b,
                    s.spec.seed, exact_mode ? 11 : 12);
    if (!s.leaves.empty())
      leaf_law_test(s.rec, label + "_leaf_law_vs_exact", draws, s.exact_law.patterns,
                    s.exact_law.probability, s.exact_law.sd);
  }
}

// The law q(ℓ) = Σ_t P_walk(t) N(ℓ ∩ S)/N(t ∩ S) a frozen tree reports over the leaves, and
// the expected rejection cost of drawing from it.
struct FrozenLaw {
  std::vector<double> q;
  double expected_proposals = 0.0;  // per draw
  double worst_node_proposals = 0.0;
};

FrozenLaw frozen_law(const CaseState& s, const Constellation& ft, double max_node_proposals) {
  FrozenLaw law;
  law.q.assign(s.leaves.size(), 0.0);
  for (NodeId t : ft.frontier()) {
    if (ft.node(t).dead()) continue;
    const double pt = std::exp(walk_log_probability(ft, t));
    const PathConstraint pc = path_constraint(ft, s.cost(), t);
    double inside = 0.0, all = 0.0;
    std::vector<std::size_t> members;
    for (std::size_t i = 0; i < s.leaves.size(); ++i)
      if (compatible(pc, s.leaves[i].pattern)) {
        members.push_back(i);
        inside += s.leaves[i].safe.p;
        all += s.leaves[i].mass;
      }
    const bool unexpanded = ft.node(t).status == NodeStatus::kUnexpanded;
    if (inside <= 0.0) {
      // No safe point, yet not known dead: every visit costs max_node_proposals draws
      // and a restart (max_frozen_restarts of them end the action with kBudget).
      if (unexpanded) law.expected_proposals += pt * max_node_proposals;
      continue;
    }
    if (unexpanded) {
      const double per = all * std::exp(s.log_root_mass()) / inside;
      law.expected_proposals += pt * per;
      law.worst_node_proposals = std::max(law.worst_node_proposals, per);
    }
    for (std::size_t i : members) law.q[i] += pt * s.leaves[i].safe.p / inside;
  }
  return law;
}

// The frozen, partly built walk (no opportunistic draws): the fixed-weight law q. At an
// unexpanded frontier node t the frozen walk draws by rejection inside t, at a cost of
// N(t)/N(t ∩ S) proposals; the freezing point doubles until that expected cost is
// affordable (≤ kMaxFrozenProposals per draw).
void test_frozen_walk(CaseState& s) {
  constexpr double kMaxFrozenProposals = 8.0;         // expected, per draw
  constexpr double kMaxFrozenNodeProposals = 1000.0;  // 1 / acceptance of any node
  const CaseBudget& b = s.budget;
  for (int attempt = 0, k = b.freeze_after; attempt < 5; ++attempt, k *= 2) {
    WalkOptions wo;
    wo.tree = s.tree_options;
    wo.freeze_after_expansions = k;
    wo.root_draws = wo.frontier_draws = wo.interior_draws = 0;
    wo.max_node_proposals = 100000;
    WalkSampler walk(*s.query, wo);
    std::uint64_t index = 1u << 22;
    for (int w = 0; w < 1000 && !walk.constellation().frozen(); ++w) walk.sample(index++);
    const Constellation& ft = walk.constellation();
    FrozenLaw law = frozen_law(s, ft, static_cast<double>(wo.max_node_proposals));
    if (law.expected_proposals > kMaxFrozenProposals ||
        law.worst_node_proposals > kMaxFrozenNodeProposals)
      continue;
    const std::string what = mutate_tree(walk.constellation(), s.mutation);
    s.record_mutation("frozen", what);
    // Under a tree mutation the reported law is recomputed from the mutated weights.
    if (!what.empty()) law.q = frozen_law(s, ft, static_cast<double>(wo.max_node_proposals)).q;
    double tv = 0.0;
    for (std::size_t i = 0; i < s.leaves.size(); ++i)
      tv += 0.5 * std::abs(law.q[i] - s.exact_law.probability[i]);
    s.run.measurements["frozen_after_expansions"] = k;
    s.run.measurements["frozen_nodes"] = ft.size();
    s.run.measurements["frozen_expected_proposals_per_draw"] = law.expected_proposals;
    s.run.measurements["frozen_tv_to_pi"] = tv;
    const Draws draws = draw_walk(walk, s.cost(), s.box(), s.limit, b.sampler_draws / 2, index);
    check_draws(s, "frozen_walk", draws, b.sampler_draws / 2, false);
    leaf_law_test(s.rec, "frozen_walk_leaf_law_vs_reported", draws, s.exact_law.patterns, law.q,
                  s.exact_law.sd);
    return;
  }
  s.rec.skip(kSamplerLaws, "frozen walk",
             "rejection inside the frozen tree's unexpanded nodes too expensive");
}

// The exact trial laws on a fresh, growing tree (docs/design.md §3.5, §3.6): walk bound-trials
// (tilting bounds for d ≥ 3, exact masses for d ≤ 2), auto with a fixed k = 4 (so that both of
// its stages serve) and auto with its default rule (by counted work), against rejection samples
// of π and the exact leaf law.
void test_trial_laws(CaseState& s, const RejectionSample& rej) {
  const CaseBudget& b = s.budget;
  const int d = s.policy().dim();
  {
    WalkOptions wo;
    wo.tree = s.tree_options;
    wo.tree.estimator = default_tree_estimator(d, true);
    wo.law = WalkLaw::kBoundTrials;
    WalkSampler walk(*s.query, wo);
    const Draws draws = draw_walk(walk, s.cost(), s.box(), s.limit, b.sampler_draws, 1u << 21);
    check_draws(s, "bound_trials", draws, b.sampler_draws, false);
    compare_samples(s.rec, "bound_trials", draws, rej.usable ? &rej.draws : nullptr, &rej.patterns,
                    b, s.spec.seed, 14);
    if (!s.leaves.empty())
      leaf_law_test(s.rec, "bound_trials_leaf_law_vs_exact", draws, s.exact_law.patterns,
                    s.exact_law.probability, s.exact_law.sd);
  }
  // auto with k = 4, and with its default rule (rejection and tree stages by counted work).
  for (const std::int64_t k : {std::int64_t{4}, CensoredSamplerOptions::kAutoByWork}) {
    const std::string name = k >= 0 ? "auto" : "auto_by_work";
    CensoredSamplerOptions co;
    co.mode = SamplingMode::kAuto;
    co.auto_rejection_draws = k;
    co.seed = s.tree_options.seed;
    co.walk.tree.split = s.tree_options.split;
    co.walk.tree.bounder = s.tree_options.bounder;
    CensoredSampler sampler(*s.query, co, k >= 0 ? 1u << 22 : 1u << 23);
    const Draws draws = draw_actions(sampler, s.cost(), s.box(), s.limit, b.sampler_draws, 0);
    check_draws(s, name, draws, b.sampler_draws, false);
    compare_samples(s.rec, name, draws, rej.usable ? &rej.draws : nullptr, &rej.patterns, b,
                    s.spec.seed, k >= 0 ? 15 : 16);
    if (!s.leaves.empty())
      leaf_law_test(s.rec, name + "_leaf_law_vs_exact", draws, s.exact_law.patterns,
                    s.exact_law.probability, s.exact_law.sd);
  }
}

void check_sampler_laws(CaseState& s) {
  if (!s.is_resolved) {
    s.rec.skip(kSamplerLaws, "exact and refined walk", "tree not resolved within the node budget");
    return;
  }
  if (s.resolved->root_dead()) return;  // no safe action: nothing to draw
  const RejectionSample rej = rejection_sample(s);
  test_resolved_walks(s, rej);
  if (!s.leaves.empty()) test_frozen_walk(s);
  test_trial_laws(s, rej);
}

// ── property 3a: soundness of the bounds ─────────────────────────────────────────────────────

// Node bounds contain f at every kept ground-truth point, on every node of its path, in the
// resolved and the enumeration tree.
void check_node_bounds(CaseState& s) {
  const McResult& mc = s.truth;
  std::vector<const Constellation*> trees = {&*s.resolved};
  if (s.enumerated) trees.push_back(&*s.enumerated);
  std::int64_t pairs = 0, bad = 0;
  double worst = 0.0;
  for (const Constellation* t : trees) {
    for (Eigen::Index j = 0; j < mc.points.cols(); ++j) {
      const double f = mc.points_cost[j];
      for (NodeId u = t->locate(mc.points.col(j)); u != kNoNode; u = t->node(u).parent) {
        const Node& n = t->node(u);
        const double tol = 1e-9 * std::max({1.0, std::abs(n.cost_lower), std::abs(n.cost_upper)});
        ++pairs;
        const double excess = std::max(n.cost_lower - f, f - n.cost_upper);
        if (excess > tol) {
          ++bad;
          worst = std::max(worst, excess);
        }
      }
    }
  }
  s.rec.check(kSoundness, "node_bounds_contain_sampled_outputs", pairs, bad,
              {{"worst_excess", worst}, {"points", mc.points.cols()}});
}

void check_leaf_bounds(CaseState& s) {
  if (!s.enumerated) return;
  std::int64_t bad = 0;
  for (const LeafData& leaf : s.leaves) {
    const Node& n = s.enumerated->node(leaf.node);
    const double tol = 1e-7 * std::max({1.0, std::abs(leaf.fmin), std::abs(leaf.fmax)});
    if (leaf.fmin < n.cost_lower - tol || leaf.fmax > n.cost_upper + tol) ++bad;
  }
  s.rec.check(kSoundness, "leaf_bounds_contain_lp_range",
              static_cast<std::int64_t>(s.leaves.size()), bad);
}

// The bounding method on the root box (decorated under shrink-bounds-1pct).
void check_box_bounds(CaseState& s) {
  const McResult& mc = s.truth;
  const std::unique_ptr<Bounder> bounder = bounder_under_test(s.tree_options.bounder, s.mutation);
  const OutputBounds ob = bound_over_box(s.cost(), s.box(), *bounder);
  std::int64_t outside = 0;
  for (Eigen::Index j = 0; j < mc.points.cols(); ++j)
    if (mc.points_cost[j] < ob.lower[0] || mc.points_cost[j] > ob.upper[0]) ++outside;
  if (mc.min_cost < ob.lower[0]) ++outside;
  s.rec.check(kSoundness, "box_bounds_contain_sampled_outputs", mc.points.cols() + 1, outside,
              {{"lower", ob.lower[0]}, {"upper", ob.upper[0]}});
}

void check_soundness(CaseState& s) {
  s.record_mutation("resolved", mutate_tree(*s.resolved, s.mutation));
  check_node_bounds(s);
  check_leaf_bounds(s);
  check_box_bounds(s);
}

// ── property 4: estimator accuracy ───────────────────────────────────────────────────────────

struct TestPolytope {
  LinearConstraints lc;
  std::string origin;
  Reference ref;
  double tree_mass = 0.0;  // the tree's own estimate: orders the polytopes (tails first)
};

// The polytopes the constellation builds: leaves, their safe parts, the resolved frontier.
std::vector<TestPolytope> constellation_polytopes(const CaseState& s) {
  std::vector<TestPolytope> polys;
  for (const LeafData& leaf : s.leaves) {
    if (leaf.safe.p > 0.0)
      polys.push_back({LinearConstraints::from_polytope(
                           leaf.region.with_row(leaf.f.gradient, s.limit - leaf.f.offset)),
                       "leaf-safe-part:" + leaf.pattern, leaf.safe, leaf.safe.p});
    polys.push_back({LinearConstraints::from_polytope(leaf.region),
                     "leaf:" + leaf.pattern,
                     {},
                     s.enumerated->node(leaf.node).mass.probability});
  }
  for (NodeId t : s.resolved->frontier()) {
    const Node& n = s.resolved->node(t);
    if (!n.dead() && n.mass.probability > 0.0)
      polys.push_back({LinearConstraints::from_polytope(n.region),
                       "frontier:" + s.resolved->path(t),
                       {},
                       n.mass.probability});
  }
  return polys;
}

// A deterministic spread: the smallest masses first (tails), then every k-th. Ordered by the
// tree's masses, so that references (adaptive quadrature at d = 3, 2·10⁵-sample tilting above)
// are computed for the chosen polytopes only: a d = 3 tree of 1 000 nodes spent 300 s on
// references of polytopes it did not test.
std::vector<std::size_t> pick_polytopes(const CaseState& s, std::vector<TestPolytope>& polys) {
  std::vector<std::size_t> pick;
  if (polys.empty()) return pick;
  std::vector<std::pair<double, std::size_t>> by_mass;
  for (std::size_t i = 0; i < polys.size(); ++i) by_mass.emplace_back(polys[i].tree_mass, i);
  std::sort(by_mass.begin(), by_mass.end());
  const std::size_t K =
      std::min<std::size_t>(s.budget.estimator_polytopes_for(s.dim()), by_mass.size());
  std::set<std::size_t> chosen;
  for (std::size_t i = 0; i < K / 2; ++i) chosen.insert(by_mass[i].second);
  for (std::size_t i = 0; chosen.size() < K && i < by_mass.size();
       i += std::max<std::size_t>(1, by_mass.size() / K))
    chosen.insert(by_mass[i].second);
  pick.assign(chosen.begin(), chosen.end());
  for (std::size_t i : pick)
    if (polys[i].ref.method.empty())
      polys[i].ref = reference_mass(s.policy(), polys[i].lc, s.spec.seed, 5000 + i);
  return pick;
}

// Running tallies of the estimator-accuracy property over a case's polytopes.
struct AccuracyTally {
  std::map<std::string, std::pair<std::int64_t, std::int64_t>> coverage;  // tested, within
  std::int64_t exact_checked = 0, exact_bad = 0;
  double worst_relative = 0.0;
};

// One estimate against an exact reference: a rounding-exact estimator to 1e-8 relative, a
// randomised one by a z-test with its reported error (Student t for QMC's 3σ).
void test_against_reference(CaseState& s, const TestPolytope& poly, const std::string& name,
                            const MassEstimate& m, int randomizations, AccuracyTally& tally) {
  const double sd = estimate_sd(m);
  if (m.error_kind == ErrorKind::kRounding || sd == 0.0) {
    ++tally.exact_checked;
    const double rel = poly.ref.p > 0 ? std::abs(m.probability - poly.ref.p) / poly.ref.p
                                      : std::abs(m.probability);
    tally.worst_relative = std::max(tally.worst_relative, rel);
    if (rel > 1e-8) ++tally.exact_bad;
    return;
  }
  if (name == "mc" && m.probability * static_cast<double>(m.samples) < 50) return;
  if (!std::isfinite(sd)) return;  // e.g. genz with no point inside: no error bar
  const std::string test_name = fmt::format("estimator_z:{}:{}", name, poly.origin);
  if (outside_error_domain(m)) {
    s.rec.skip(kEstimatorAccuracy, test_name,
               fmt::format("reliability {} (reported relative error {:.3g}): {}",
                           to_string(m.reliability), m.relative_error, m.reliability_reason));
    return;
  }
  const double sd_all = std::hypot(sd, poly.ref.sd);
  const double z = (m.probability - poly.ref.p) / sd_all;
  double p;
  json power = relative_power(sd_all / poly.ref.p);
  if (m.error_kind == ErrorKind::kThreeSigma) {
    power["dof"] = std::max(1, randomizations - 1);
    const boost::math::students_t tdist(std::max(1, randomizations - 1));
    p = 2.0 * boost::math::cdf(boost::math::complement(tdist, std::abs(z)));
  } else {
    p = stats::normal_two_sided_p(z);
  }
  s.rec.test(kEstimatorAccuracy, test_name, z, p,
             {{"estimate", m.probability},
              {"reference", poly.ref.p},
              {"sd", sd},
              {"reference_sd", poly.ref.sd},
              {"reference_method", poly.ref.method},
              {"power", power}});
  auto& cv = tally.coverage[name];
  ++cv.first;
  if (std::abs(z) <= 1.959963984540054) ++cv.second;
}

// d ≥ 5 (no exact reference): randomised estimators against each other.
void test_estimators_agree(CaseState& s, const TestPolytope& poly,
                           const std::vector<std::pair<std::string, MassEstimate>>& got) {
  for (std::size_t a = 0; a < got.size(); ++a)
    for (std::size_t b = a + 1; b < got.size(); ++b) {
      const MassEstimate &x = got[a].second, &y = got[b].second;
      const double sd = std::hypot(estimate_sd(x), estimate_sd(y));
      if (sd <= 0.0 || got[a].first == "mc" || got[b].first == "mc") continue;
      const std::string test_name =
          fmt::format("estimators_agree:{}:{}:{}", got[a].first, got[b].first, poly.origin);
      if (outside_error_domain(x) || outside_error_domain(y)) {
        s.rec.skip(kEstimatorAccuracy, test_name,
                   "an estimate whose error bar is not claimed (reliability unreliable)");
        continue;
      }
      const double z = (x.probability - y.probability) / sd;
      s.rec.test(kEstimatorAccuracy, test_name, z, stats::normal_two_sided_p(z),
                 {{"power", relative_power(sd / (0.5 * (x.probability + y.probability)))}});
    }
}

void check_estimator_accuracy(CaseState& s) {
  std::vector<TestPolytope> polys = constellation_polytopes(s);
  const std::vector<std::size_t> pick = pick_polytopes(s, polys);
  const std::vector<std::string> names = mass_estimator_names();
  // Randomised estimators that accept an error target (genz, mc) run at a requested 5 %
  // relative error, doubling their points up to 64× the budget: with the fixed budget alone,
  // a rare-event integrand gives shift means so heavy-tailed (a few non-zero points) that
  // their sample variance is no error bar at all, and a z-test would judge noise.
  EstimatorOptions eo;
  eo.samples = s.budget.estimator_samples;
  eo.rel_error = 0.05;
  eo.max_samples = 64 * s.budget.estimator_samples;
  AccuracyTally tally;
  for (std::size_t polytope : pick) {
    const TestPolytope& poly = polys[polytope];
    std::vector<std::pair<std::string, MassEstimate>> got;
    for (std::size_t e = 0; e < names.size(); ++e) {
      const std::unique_ptr<MassEstimator> est = estimator_under_test(names[e], eo, s.mutation);
      if (!est->supports_dimension(s.dim())) continue;
      RandomStream rng(s.spec.seed, derive_stream(StreamPurpose::kVerify, 7000 + polytope, e));
      got.emplace_back(names[e], est->estimate(s.policy(), poly.lc, rng));
    }
    if (poly.ref.exact) {
      for (const auto& [name, m] : got)
        test_against_reference(s, poly, name, m, eo.randomizations, tally);
    } else {
      test_estimators_agree(s, poly, got);
    }
  }
  if (tally.exact_checked > 0)
    s.rec.check(kEstimatorAccuracy, "exact_estimators_match_reference", tally.exact_checked,
                tally.exact_bad, {{"worst_relative_error", tally.worst_relative}});
  for (const auto& [name, cv] : tally.coverage) {
    if (cv.first < 5) continue;
    const double p = stats::binomial_exact_p(cv.second, cv.first, 0.95);
    s.rec.test(kEstimatorAccuracy, "coverage_95:" + name,
               static_cast<double>(cv.second) / static_cast<double>(cv.first), p,
               {{"within", cv.second}, {"of", cv.first}});
  }
  s.run.measurements["estimator_polytopes"] = pick.size();
}

// ── property 5: reproducibility ──────────────────────────────────────────────────────────────

void check_ground_truth_threads(CaseState& s) {
  McRequest request;
  request.proposals = s.budget.repro_proposals;
  request.limit = s.limit;
  request.patterns = !s.leaves.empty();
  request.keep_safe = 64;
  request.thread_dependent_seed = s.mutation == Mutation::kThreadSeed;
  request.threads = 1;
  const McResult one = run_mc(s.cost(), s.policy(), s.box(), request, s.spec.seed, 4);
  request.threads = 2;
  const McResult two = run_mc(s.cost(), s.policy(), s.box(), request, s.spec.seed, 4);
  const bool same = one.patterns == two.patterns && one.safe == two.safe &&
                    one.accepted == two.accepted && one.min_cost == two.min_cost &&
                    same_matrix(one.safe_draws, two.safe_draws);
  s.rec.check(kReproducibility, "ground_truth_mc_1_vs_2_threads", 1, same ? 0 : 1);
}

bool same_report(const ActionReport& a, const ActionReport& b) {
  return a.outcome == b.outcome && same_matrix(a.action, b.action) && a.path == b.path &&
         (a.log_density == b.log_density ||
          (std::isnan(a.log_density) && std::isnan(b.log_density)));
}

void check_batch_threads(CaseState& s) {
  std::vector<Query> queries(4, *s.query);
  CensoredSamplerOptions so;
  so.mode = SamplingMode::kWalk;
  so.count = 6;
  so.seed = s.spec.seed;
  so.walk.tree.node_budget = s.budget.repro_node_budget_for(s.dim());
  so.walk.tree.estimator = s.tree_options.estimator;
  so.threads = 1;
  const std::vector<QueryResult> r1 = sample_batch(queries, so);
  so.threads = 2;
  const std::vector<QueryResult> r2 = sample_batch(queries, so);
  std::int64_t compared = 0, differ = 0;
  for (std::size_t q = 0; q < r1.size(); ++q) {
    if (r1[q].actions.size() != r2[q].actions.size()) {
      ++differ;
      continue;
    }
    for (std::size_t i = 0; i < r1[q].actions.size(); ++i) {
      ++compared;
      if (!same_report(r1[q].actions[i], r2[q].actions[i])) ++differ;
    }
  }
  s.rec.check(kReproducibility, "sample_batch_1_vs_2_threads", compared, differ);
}

void check_energy_test_threads(CaseState& s) {
  const McResult& mc = s.truth;
  if (mc.safe_draws.cols() < 40) return;
  const Eigen::MatrixXd X = mc.safe_draws.leftCols(20), Y = mc.safe_draws.middleCols(20, 20);
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  const stats::EnergyResult e1 = stats::energy_test(X, Y, 49, s.spec.seed, 99);
  omp_set_num_threads(2);
  const stats::EnergyResult e2 = stats::energy_test(X, Y, 49, s.spec.seed, 99);
  omp_set_num_threads(saved);
  s.rec.check(kReproducibility, "energy_test_1_vs_2_threads", 1,
              (e1.p_value == e2.p_value && e1.statistic == e2.statistic) ? 0 : 1);
}

void check_reproducibility(CaseState& s) {
  check_ground_truth_threads(s);
  check_batch_threads(s);
  check_energy_test_threads(s);
}

}  // namespace

CaseRun run_case(const CaseSpec& spec, const RunContext& ctx) {
  CaseRun run;
  run.spec = spec.to_json();
  const auto t_case = Clock::now();
  try {
    CaseState s(spec, ctx, run);
    s.problem = build_problem(spec, ctx.source_dir);
    choose_tree_options(s);
    timed(s, "enumeration", enumerate_case_leaves);
    timed(s, "limit", choose_limit);
    timed(s, "ground_truth_mc", run_ground_truth);
    record_ground_truth(s);
    check_leaf_probabilities(s);
    timed(s, "leaf_safe_masses", compute_exact_law);
    timed(s, "resolve", resolve_tree);
    timed(s, "completeness", check_completeness);
    timed(s, "sampler_laws", check_sampler_laws);
    timed(s, "soundness", check_soundness);
    timed(s, "estimator_accuracy", check_estimator_accuracy);
    timed(s, "reproducibility", check_reproducibility);
  } catch (const std::exception& e) {
    run.status = "error";
    run.message = e.what();
  }
  run.timing_ms["total"] = ms_since(t_case);
  return run;
}

json to_json(const CaseRun& r) {
  json tests = json::array(), checks = json::array();
  for (const TestRecord& t : r.tests)
    tests.push_back({{"property", t.property},
                     {"name", t.name},
                     {"statistic", json_number(t.statistic)},
                     {"p_value", json_number(t.p_value)},
                     {"details", t.details}});
  for (const CheckRecord& c : r.checks)
    checks.push_back({{"property", c.property},
                      {"name", c.name},
                      {"checked", c.checked},
                      {"violations", c.violations},
                      {"details", c.details}});
  return {{"status", r.status},   {"message", r.message},    {"case", r.spec},
          {"tests", tests},       {"checks", checks},        {"measurements", r.measurements},
          {"skipped", r.skipped}, {"timing_ms", r.timing_ms}};
}

CaseRun case_run_from_json(const json& j) {
  CaseRun r;
  r.status = j.at("status").get<std::string>();
  r.message = j.at("message").get<std::string>();
  r.spec = j.at("case");
  for (const json& t : j.at("tests"))
    r.tests.push_back({t.at("property").get<std::string>(), t.at("name").get<std::string>(),
                       number_from_json(t.at("statistic"), "statistic", true),
                       number_from_json(t.at("p_value"), "p_value", true), t.at("details")});
  for (const json& c : j.at("checks"))
    r.checks.push_back({c.at("property").get<std::string>(), c.at("name").get<std::string>(),
                        c.at("checked").get<std::int64_t>(), c.at("violations").get<std::int64_t>(),
                        c.at("details")});
  r.measurements = j.at("measurements");
  r.skipped = j.at("skipped");
  r.timing_ms = j.at("timing_ms");
  return r;
}

}  // namespace constellation::verify
