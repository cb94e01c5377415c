#include "constellation/verify/properties.hpp"

#include <fmt/format.h>
#include <omp.h>

#include <algorithm>
#include <boost/math/distributions/students_t.hpp>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <set>

#include "constellation/censored_sampler.hpp"
#include "constellation/exact_2d.hpp"
#include "constellation/linear_constraints.hpp"
#include "constellation/lp.hpp"
#include "constellation/normal.hpp"
#include "constellation/stats.hpp"
#include "constellation/tilting.hpp"
#include "constellation/verify/ground_truth.hpp"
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

// Randomised-QMC error bars (genz: 3 × the standard error over shifts) are only claimed where
// the reported relative error is at most 10 %: beyond that the integrand is rare-event (a few
// lattice points carry the mass), the shift means are heavy-tailed and their sample variance
// under-states the error by large factors (seen at 40 % reported, 3× actual: genz.hpp, Limits).
constexpr double kMaxQmcRelativeError = 0.1;
bool outside_error_domain(const MassEstimate& m) {
  return m.error_kind == ErrorKind::kThreeSigma && m.relative_error > kMaxQmcRelativeError;
}

Draws draw_walk(WalkSampler& ws, const Network& net, const Box& box, double C, int n,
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

// What a z-test can detect (summarised by the study as power, docs/design.md §6): a relative error ε of
// the tested quantity moves the statistic by ε / relative_sd.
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

CaseRun run_case(const CaseSpec& spec, const RunContext& ctx) {
  CaseRun run;
  run.spec = spec.to_json();
  Recorder rec(run);
  const CaseBudget& B = ctx.budget;
  const Mutation mut = ctx.mutation;
  const auto t_case = Clock::now();
  try {
    const CaseProblem prob = build_problem(spec, ctx.source_dir);
    const Network& net = *prob.cost;
    const Gaussian& g = prob.policy;
    const Box& box = prob.box;
    const int d = g.dim();
    ConstellationOptions opts;
    opts.seed = spec.seed;
    opts.node_budget = B.node_budget_for(d);
    {
      // The tree's default for d ≥ 3 is "tilting"; where the estimator table does not list it,
      // the factory's own default for the dimension is used (recorded in the case file).
      const std::vector<std::string> reg = mass_estimator_names();
      if (d >= 3 && std::find(reg.begin(), reg.end(), "tilting") == reg.end())
        opts.estimator = default_mass_estimator(d);
      run.measurements["tree_estimator"] = opts.estimator.empty() ? "default" : opts.estimator;
    }
    std::unique_ptr<LinearOracle> oracle = make_linear_oracle("auto");

    // ── leaf enumeration (enumerable cases) ────────────────────────────────────────────────
    auto t0 = Clock::now();
    std::optional<Constellation> full;
    std::vector<LeafData> leaves;
    double fmin = kInf;
    if (spec.enumerable) {
      full.emplace(prob.cost, g, box, kInf, opts);
      const LeafEnumeration le = full->enumerate_leaves();
      if (le.status == ExpandStatus::kBudget) {
        full.reset();
        rec.skip(kLeafProbabilities, "enumeration", "node budget reached");
      } else {
        const std::string what = mutate_tree(*full, mut);
        if (!what.empty()) run.measurements["mutation_applied_enumeration"] = what;
        const double log_root = full->log_root_mass();
        for (const LeafInfo& li : le.leaves) {
          LeafData L;
          L.node = li.node;
          L.pattern = li.pattern;
          L.region = full->node(li.node).region;
          L.f = affine_on_pattern(net, li.pattern);
          L.mass = li.probability;
          L.mass_sd = estimate_sd(full->node(li.node).mass) / std::exp(log_root);
          L.walk_p = std::exp(walk_log_probability(*full, li.node));
          const Interval r = affine_range(*oracle, L.region, L.f.gradient, L.f.offset);
          L.fmin = r.lower;
          L.fmax = r.upper;
          fmin = std::min(fmin, r.lower);
          leaves.push_back(std::move(L));
        }
        run.measurements["leaves"] = leaves.size();
        run.measurements["enumeration_nodes"] = le.summary.nodes;
        run.measurements["lp_minimum"] = json_number(fmin);
      }
    }
    run.timing_ms["enumeration"] = ms_since(t0);

    // ── the limit ──────────────────────────────────────────────────────────────────────────
    t0 = Clock::now();
    McRequest lr;
    lr.proposals = B.limit_proposals;
    lr.keep_costs = true;
    const McResult lim = run_mc(net, g, box, lr, spec.seed, 1);
    std::vector<double> costs = lim.costs;
    std::sort(costs.begin(), costs.end());
    const auto quantile = [&](double t) {
      const std::size_t i = std::min(costs.size() - 1, static_cast<std::size_t>(t * costs.size()));
      return costs[i];
    };
    const double range = quantile(0.5) - std::min(fmin, costs.front());
    double C = quantile(0.5);
    if (spec.limit_rule == LimitRule::kBelowMinimum) {
      C = fmin - 0.02 * range - 1e-6;
    } else if (spec.limit_rule == LimitRule::kAboveMinimum) {
      C = fmin + 0.002 * range + 1e-6;
    } else if (spec.target_safe_mass >= 1e-3 || leaves.empty()) {
      C = quantile(spec.target_safe_mass);
    } else {
      // Bisection on C with the exact safe mass Σ_ℓ N(ℓ ∩ {f ≤ C})/N(I) of the leaves.
      double lo = fmin, hi = quantile(1e-2);
      const double log_target = std::log(spec.target_safe_mass);
      const double log_root = full->log_root_mass();
      for (int it = 0; it < 40; ++it) {
        const double mid = 0.5 * (lo + hi);
        double s = 0.0;
        for (std::size_t i = 0; i < leaves.size(); ++i) {
          const LeafData& L = leaves[i];
          if (L.fmin > mid) continue;
          const Polytope P = L.region.with_row(L.f.gradient, mid - L.f.offset);
          s += reference_mass(g, LinearConstraints::from_polytope(P), spec.seed, 900 + i).p;
        }
        if (std::log(s) - log_root < log_target) {
          lo = mid;
        } else {
          hi = mid;
        }
      }
      C = 0.5 * (lo + hi);
    }
    run.spec["limit"] = C;
    run.timing_ms["limit"] = ms_since(t0);

    // ── ground truth Monte Carlo ───────────────────────────────────────────────────────────
    t0 = Clock::now();
    McRequest gr;
    gr.proposals = B.mc_proposals;
    gr.limit = C;
    gr.patterns = !leaves.empty();
    gr.keep_safe = B.sampler_draws;
    gr.keep_points = B.bound_points;
    gr.thread_dependent_seed = mut == Mutation::kThreadSeed;
    const McResult mc = run_mc(net, g, box, gr, spec.seed, 2);
    run.timing_ms["ground_truth_mc"] = ms_since(t0);
    run.measurements["mc_proposals"] = mc.proposals;
    run.measurements["mc_accepted"] = mc.accepted;
    run.measurements["mc_safe"] = mc.safe;
    run.measurements["mc_seconds"] = mc.seconds;
    run.measurements["mc_draws_per_second"] = static_cast<double>(mc.proposals) / mc.seconds;
    const double safe_frac = static_cast<double>(mc.safe) / static_cast<double>(mc.accepted);
    run.measurements["mc_safe_fraction"] = safe_frac;

    // ── 1. leaf probabilities ──────────────────────────────────────────────────────────────
    if (!leaves.empty()) {
      std::vector<std::int64_t> counts;
      std::vector<double> probs, sds;
      std::int64_t matched = 0;
      double sum = 0.0, var = 0.0;
      std::int64_t walk_mismatch = 0;
      for (const LeafData& L : leaves) {
        auto it = mc.patterns.find(L.pattern);
        const std::int64_t k = it == mc.patterns.end() ? 0 : it->second;
        matched += k;
        counts.push_back(k);
        probs.push_back(L.walk_p);
        sds.push_back(L.mass_sd);
        sum += L.mass;
        var += L.mass_sd * L.mass_sd;
        const double expected = L.walk_p * static_cast<double>(mc.accepted);
        if (expected >= 100.0 && static_cast<double>(mc.accepted) - expected >= 100.0) {
          const stats::ZTest z = stats::binomial_z_test(k, mc.accepted, L.walk_p, L.mass_sd);
          const double N = static_cast<double>(mc.accepted);
          rec.test(kLeafProbabilities, "leaf_z:" + L.pattern, z.z, z.p_value,
                   {{"observed", k},
                    {"probability", L.walk_p},
                    {"sd", L.mass_sd},
                    {"power", relative_power(std::sqrt(L.walk_p * (1.0 - L.walk_p) / N +
                                                       L.mass_sd * L.mass_sd) /
                                             L.walk_p)}});
        }
      }
      const stats::ChiSquareResult chi = stats::chi_square_gof(counts, probs, sds);
      rec.test(
          kLeafProbabilities, "leaf_chi_square", chi.statistic, chi.p_value,
          {{"dof", chi.dof}, {"cells", chi.cells}, {"pooled", chi.pooled}, {"draws", mc.accepted}});
      rec.check(kLeafProbabilities, "mc_patterns_are_leaves", mc.accepted, mc.accepted - matched);
      const double tol = std::max(6.0 * std::sqrt(var), 1e-9);
      rec.check(kLeafProbabilities, "probabilities_sum_to_one", 1,
                std::abs(sum - 1.0) > tol ? 1 : 0, {{"sum", sum}, {"tolerance", tol}});
      // The walk's law over the leaves of a fully built tree is the leaf masses normalised by
      // their sum S, exactly (each node's weight is the sum of its children's): to rounding.
      // Against the root's own mass it differs by S − 1, the summed estimation error of all
      // leaves (checked above), which a leaf's own sd does not cover (case f058 of the full
      // tier: S = 1.0002, a leaf of 0.03 with sd 4e-7 was 6e-6 off).
      double worst_walk = 0.0;
      for (const LeafData& L : leaves) {
        const double expect = L.mass / sum;
        const double dev = std::abs(L.walk_p - expect) / std::max(expect, 1e-300);
        worst_walk = std::max(worst_walk, dev);
        if (dev > 1e-9) ++walk_mismatch;
      }
      rec.check(kLeafProbabilities, "walk_law_equals_leaf_masses",
                static_cast<std::int64_t>(leaves.size()), walk_mismatch,
                {{"worst_relative_deviation", worst_walk}, {"leaf_mass_sum", sum}});
    }

    // ── safe masses of the leaves: the exact law π over leaves ─────────────────────────────
    t0 = Clock::now();
    std::vector<std::string> leaf_patterns;
    std::vector<double> pi, pi_sd;
    double safe_total = 0.0;
    if (!leaves.empty()) {
      double var = 0.0;
      for (std::size_t i = 0; i < leaves.size(); ++i) {
        LeafData& L = leaves[i];
        if (L.fmin > C) continue;
        const Polytope P = L.region.with_row(L.f.gradient, C - L.f.offset);
        L.safe = reference_mass(g, LinearConstraints::from_polytope(P), spec.seed, 100 + i);
        safe_total += L.safe.p;
        var += L.safe.sd * L.safe.sd;
      }
      for (const LeafData& L : leaves) {
        leaf_patterns.push_back(L.pattern);
        pi.push_back(safe_total > 0 ? L.safe.p / safe_total : 0.0);
        pi_sd.push_back(safe_total > 0 ? L.safe.sd / safe_total : 0.0);
      }
      run.measurements["exact_safe_mass"] = safe_total / std::exp(full->log_root_mass());
    }
    run.timing_ms["leaf_safe_masses"] = ms_since(t0);

    // ── the resolved tree at C ─────────────────────────────────────────────────────────────
    t0 = Clock::now();
    Constellation resolved(prob.cost, g, box, C, opts);
    const RefineResult rr = resolved.resolve();
    const bool is_resolved = rr.status == RefineStatus::kResolved;
    run.measurements["resolve_status"] = std::string(to_string(rr.status));
    run.measurements["resolved_nodes"] = resolved.size();
    const SafeMassInterval smi = resolved.safe_mass_interval();
    run.measurements["safe_mass_interval"] = {json_number(smi.lower), json_number(smi.upper)};
    run.timing_ms["resolve"] = ms_since(t0);

    // ── 3b. completeness ───────────────────────────────────────────────────────────────────
    t0 = Clock::now();
    const Query query = make_query(prob.full_network, prob.state, g, box, C);
    {
      WalkOptions wo;
      wo.tree = opts;
      WalkSampler lazy(query, wo);
      const ActionReport r = lazy.sample(0);
      const bool none = r.outcome == SampleOutcome::kNoSafeAction;
      run.measurements["lazy_walk_outcome"] = std::string(to_string(r.outcome));
      if (!leaves.empty()) {
        const double tol = 1e-7 * (1.0 + std::abs(C));
        const bool exists = fmin<C - tol, absent = fmin> C + tol;
        rec.check(kCompleteness, "no_safe_action_iff_none_exists", 1,
                  ((none && exists) || (!none && absent) || (r.outcome == SampleOutcome::kBudget))
                      ? 1
                      : 0,
                  {{"lp_minimum", json_number(fmin)},
                   {"limit", C},
                   {"outcome", std::string(to_string(r.outcome))}});
        if (is_resolved)
          rec.check(
              kCompleteness, "dead_root_iff_none_exists", 1,
              ((resolved.root_dead() && exists) || (!resolved.root_dead() && absent)) ? 1 : 0);
        rec.check(kCompleteness, "samples_above_lp_minimum", mc.accepted,
                  mc.min_cost < fmin - 1e-7 * (1.0 + std::abs(fmin)) ? 1 : 0,
                  {{"sampled_minimum", json_number(mc.min_cost)}});
      }
      rec.check(kCompleteness, "action_when_a_draw_is_safe", 1,
                (mc.safe > 0 && r.outcome != SampleOutcome::kAction) ? 1 : 0,
                {{"mc_safe", mc.safe}});
      if (r.outcome == SampleOutcome::kAction)
        rec.check(kSoundness, "lazy_action_safe", 1,
                  (r.source != ActionSource::kFallback && net.forward(r.action)[0] > C) ? 1 : 0);
    }
    run.timing_ms["completeness"] = ms_since(t0);

    // ── 2. sampler laws ────────────────────────────────────────────────────────────────────
    t0 = Clock::now();
    const bool safe_exists = is_resolved ? !resolved.root_dead() : mc.safe > 0;
    if (safe_exists && is_resolved) {
      // Rejection samples of π: the ground-truth pass, or a dedicated one for small masses.
      Eigen::MatrixXd rej = mc.safe_draws;
      if (rej.cols() < B.sampler_draws && safe_frac > 0) {
        McRequest rq;
        rq.proposals = std::min<std::int64_t>(
            B.rejection_cap, static_cast<std::int64_t>(1.3 * B.sampler_draws / safe_frac) + 1);
        rq.limit = C;
        rq.keep_safe = B.sampler_draws;
        rej = run_mc(net, g, box, rq, spec.seed, 3).safe_draws;
      }
      const bool have_rej = rej.cols() >= B.sampler_draws / 2;
      if (!have_rej)
        rec.skip(
            kSamplerLaws, "rejection comparisons",
            fmt::format("safe mass {} too small for {} proposals", safe_frac, B.rejection_cap));
      std::vector<std::string> rej_patterns;
      for (Eigen::Index j = 0; j < rej.cols(); ++j)
        rej_patterns.push_back(net.activation_pattern(rej.col(j)));
      run.measurements["rejection_draws"] = rej.cols();

      const auto hard = [&](const std::string& label, const Draws& D) {
        rec.check(kSoundness, label + "_actions_safe", D.n, D.unsafe + D.outside,
                  {{"unsafe", D.unsafe}, {"outside_box", D.outside}});
        rec.check(kSamplerLaws, label + "_draws_delivered", B.sampler_draws,
                  B.sampler_draws - D.n + D.fallback,
                  {{"no_action", D.no_action},
                   {"budget", D.budget},
                   {"fallback", D.fallback},
                   {"sources", D.sources}});
      };
      for (const bool exact_mode : {true, false}) {
        const std::string label = exact_mode ? "exact" : "refined_walk";
        Constellation t(prob.cost, g, box, C, opts);
        t.resolve();
        const std::string what = mutate_tree(t, mut);
        if (!what.empty()) run.measurements["mutation_applied_" + label] = what;
        WalkOptions wo;
        wo.mode = exact_mode ? WalkMode::kExact : WalkMode::kWalk;
        WalkSampler ws(std::move(t), wo);
        const Draws D = draw_walk(ws, net, box, C, B.sampler_draws, exact_mode ? 0 : 1u << 20);
        hard(label, D);
        compare_samples(rec, label, D, have_rej ? &rej : nullptr, &rej_patterns, B, spec.seed,
                        exact_mode ? 11 : 12);
        if (!leaves.empty())
          leaf_law_test(rec, label + "_leaf_law_vs_exact", D, leaf_patterns, pi, pi_sd);
      }
      // The frozen, partly built walk (no opportunistic draws): the fixed-weight law q. At an
      // unexpanded frontier node t the frozen walk draws by rejection inside t, at a cost of
      // N(t)/N(t ∩ S) proposals; the freezing point doubles until that expected cost is
      // affordable (≤ kMaxFrozenProposals per draw).
      if (!leaves.empty()) {
        constexpr double kMaxFrozenProposals = 8.0;         // expected, per draw
        constexpr double kMaxFrozenNodeProposals = 1000.0;  // 1 / acceptance of any node
        bool done_frozen = false;
        for (int attempt = 0, k = B.freeze_after; attempt < 5 && !done_frozen; ++attempt, k *= 2) {
          WalkOptions wo;
          wo.tree = opts;
          wo.freeze_after_expansions = k;
          wo.root_draws = wo.frontier_draws = wo.interior_draws = 0;
          wo.max_node_proposals = 100000;
          WalkSampler fw(query, wo);
          std::uint64_t index = 1u << 22;
          for (int w = 0; w < 1000 && !fw.constellation().frozen(); ++w) fw.sample(index++);
          const Constellation& ft = fw.constellation();
          std::vector<double> q(leaves.size(), 0.0);
          double cost = 0.0, worst = 0.0;
          for (NodeId t : ft.frontier()) {
            if (ft.node(t).dead()) continue;
            const double pt = std::exp(walk_log_probability(ft, t));
            const PathConstraint pc = path_constraint(ft, net, t);
            double inside = 0.0, all = 0.0;
            std::vector<std::size_t> members;
            for (std::size_t i = 0; i < leaves.size(); ++i)
              if (compatible(pc, leaves[i].pattern)) {
                members.push_back(i);
                inside += leaves[i].safe.p;
                all += leaves[i].mass;
              }
            if (inside <= 0.0) {
              // No safe point, yet not known dead: every visit costs max_node_proposals draws
              // and a restart (max_frozen_restarts of them end the action with kBudget).
              if (ft.node(t).status == NodeStatus::kUnexpanded)
                cost += pt * static_cast<double>(wo.max_node_proposals);
              continue;
            }
            if (ft.node(t).status == NodeStatus::kUnexpanded) {
              const double per = all * std::exp(full->log_root_mass()) / inside;
              cost += pt * per;
              worst = std::max(worst, per);
            }
            for (std::size_t i : members) q[i] += pt * leaves[i].safe.p / inside;
          }
          if (cost > kMaxFrozenProposals || worst > kMaxFrozenNodeProposals) continue;
          done_frozen = true;
          const std::string what = mutate_tree(fw.constellation(), mut);
          if (!what.empty()) run.measurements["mutation_applied_frozen"] = what;
          // Under a tree mutation the reported law is recomputed from the mutated weights.
          if (!what.empty()) {
            std::fill(q.begin(), q.end(), 0.0);
            for (NodeId t : ft.frontier()) {
              if (ft.node(t).dead()) continue;
              const double pt = std::exp(walk_log_probability(ft, t));
              const PathConstraint pc = path_constraint(ft, net, t);
              double inside = 0.0;
              for (std::size_t i = 0; i < leaves.size(); ++i)
                if (compatible(pc, leaves[i].pattern)) inside += leaves[i].safe.p;
              if (inside <= 0.0) continue;
              for (std::size_t i = 0; i < leaves.size(); ++i)
                if (compatible(pc, leaves[i].pattern)) q[i] += pt * leaves[i].safe.p / inside;
            }
          }
          double tv = 0.0;
          for (std::size_t i = 0; i < leaves.size(); ++i) tv += 0.5 * std::abs(q[i] - pi[i]);
          run.measurements["frozen_after_expansions"] = k;
          run.measurements["frozen_nodes"] = ft.size();
          run.measurements["frozen_expected_proposals_per_draw"] = cost;
          run.measurements["frozen_tv_to_pi"] = tv;
          const Draws D = draw_walk(fw, net, box, C, B.sampler_draws / 2, index);
          rec.check(kSoundness, "frozen_walk_actions_safe", D.n, D.unsafe + D.outside,
                    {{"unsafe", D.unsafe}, {"outside_box", D.outside}});
          rec.check(kSamplerLaws, "frozen_walk_draws_delivered", B.sampler_draws / 2,
                    B.sampler_draws / 2 - D.n + D.fallback,
                    {{"no_action", D.no_action}, {"budget", D.budget}, {"sources", D.sources}});
          leaf_law_test(rec, "frozen_walk_leaf_law_vs_reported", D, leaf_patterns, q, pi_sd);
        }
        if (!done_frozen)
          rec.skip(kSamplerLaws, "frozen walk",
                   "rejection inside the frozen tree's unexpanded nodes too expensive");
      }
    } else if (!is_resolved) {
      rec.skip(kSamplerLaws, "exact and refined walk", "tree not resolved within the node budget");
    }
    run.timing_ms["sampler_laws"] = ms_since(t0);

    // ── 3a. soundness of the bounds ────────────────────────────────────────────────────────
    t0 = Clock::now();
    {
      const std::string what = mutate_tree(resolved, mut);
      if (!what.empty()) run.measurements["mutation_applied_resolved"] = what;
      std::vector<const Constellation*> trees = {&resolved};
      if (full) trees.push_back(&*full);
      std::int64_t pairs = 0, bad = 0;
      double worst = 0.0;
      for (const Constellation* t : trees) {
        for (Eigen::Index j = 0; j < mc.points.cols(); ++j) {
          const double f = mc.points_cost[j];
          for (NodeId u = t->locate(mc.points.col(j)); u != kNoNode; u = t->node(u).parent) {
            const Node& n = t->node(u);
            const double tol =
                1e-9 * std::max({1.0, std::abs(n.cost_lower), std::abs(n.cost_upper)});
            ++pairs;
            const double excess = std::max(n.cost_lower - f, f - n.cost_upper);
            if (excess > tol) {
              ++bad;
              worst = std::max(worst, excess);
            }
          }
        }
      }
      rec.check(kSoundness, "node_bounds_contain_sampled_outputs", pairs, bad,
                {{"worst_excess", worst}, {"points", mc.points.cols()}});
      if (full) {
        std::int64_t lbad = 0;
        for (const LeafData& L : leaves) {
          const Node& n = full->node(L.node);
          const double tol = 1e-7 * std::max({1.0, std::abs(L.fmin), std::abs(L.fmax)});
          if (L.fmin < n.cost_lower - tol || L.fmax > n.cost_upper + tol) ++lbad;
        }
        rec.check(kSoundness, "leaf_bounds_contain_lp_range",
                  static_cast<std::int64_t>(leaves.size()), lbad);
      }
      // The bounding method on the root box (decorated under shrink-bounds-1pct).
      const std::unique_ptr<Bounder> bounder = bounder_under_test(opts.bounder, mut);
      const OutputBounds ob = bound_over_box(net, box, *bounder);
      std::int64_t outside = 0;
      for (Eigen::Index j = 0; j < mc.points.cols(); ++j)
        if (mc.points_cost[j] < ob.lower[0] || mc.points_cost[j] > ob.upper[0]) ++outside;
      if (mc.min_cost < ob.lower[0]) ++outside;
      rec.check(kSoundness, "box_bounds_contain_sampled_outputs", mc.points.cols() + 1, outside,
                {{"lower", ob.lower[0]}, {"upper", ob.upper[0]}});
    }
    run.timing_ms["soundness"] = ms_since(t0);

    // ── 4. estimator accuracy ──────────────────────────────────────────────────────────────
    t0 = Clock::now();
    {
      struct Poly {
        LinearConstraints lc;
        std::string origin;
        Reference ref;
        double tree_mass = 0.0;  // the tree's own estimate: orders the polytopes (tails first)
      };
      std::vector<Poly> polys;
      for (const LeafData& L : leaves) {
        if (L.safe.p > 0.0)
          polys.push_back(
              {LinearConstraints::from_polytope(L.region.with_row(L.f.gradient, C - L.f.offset)),
               "leaf-safe-part:" + L.pattern, L.safe, L.safe.p});
        polys.push_back({LinearConstraints::from_polytope(L.region),
                         "leaf:" + L.pattern,
                         {},
                         full->node(L.node).mass.probability});
      }
      for (NodeId t : resolved.frontier()) {
        const Node& n = resolved.node(t);
        if (!n.dead() && n.mass.probability > 0.0)
          polys.push_back({LinearConstraints::from_polytope(n.region),
                           "frontier:" + resolved.path(t),
                           {},
                           n.mass.probability});
      }
      // A deterministic spread: the smallest masses first (tails), then every k-th. Ordered by
      // the tree's masses, so that references (adaptive quadrature at d = 3, 2·10⁵-sample tilting
      // above) are computed for the chosen polytopes only: a d = 3 tree of 1 000 nodes spent
      // 300 s on references of polytopes it did not test.
      std::vector<std::size_t> pick;
      if (!polys.empty()) {
        std::vector<std::pair<double, std::size_t>> by_mass;
        for (std::size_t i = 0; i < polys.size(); ++i) by_mass.emplace_back(polys[i].tree_mass, i);
        std::sort(by_mass.begin(), by_mass.end());
        const std::size_t K = std::min<std::size_t>(B.estimator_polytopes_for(d), by_mass.size());
        std::set<std::size_t> chosen;
        for (std::size_t i = 0; i < K / 2; ++i) chosen.insert(by_mass[i].second);
        for (std::size_t i = 0; chosen.size() < K && i < by_mass.size();
             i += std::max<std::size_t>(1, by_mass.size() / K))
          chosen.insert(by_mass[i].second);
        pick.assign(chosen.begin(), chosen.end());
        for (std::size_t i : pick)
          if (polys[i].ref.method.empty())
            polys[i].ref = reference_mass(g, polys[i].lc, spec.seed, 5000 + i);
      }
      std::vector<std::string> names = mass_estimator_names();
      // "tilting" is the constellation's default for d ≥ 3 even where the factory table does not
      // list it: then it is constructed directly.
      const bool tilting_registered =
          std::find(names.begin(), names.end(), "tilting") != names.end();
      if (!tilting_registered) names.push_back("tilting");
      // Randomised estimators that accept an error target (genz, mc) run at a requested 5 %
      // relative error, doubling their points up to 64× the budget: with the fixed budget alone,
      // a rare-event integrand gives shift means so heavy-tailed (a few non-zero points) that
      // their sample variance is no error bar at all, and a z-test would judge noise.
      EstimatorOptions eo;
      eo.samples = B.estimator_samples;
      eo.rel_error = 0.05;
      eo.max_samples = 64 * B.estimator_samples;
      std::map<std::string, std::pair<std::int64_t, std::int64_t>> coverage;
      std::int64_t exact_checked = 0, exact_bad = 0;
      double worst_rel = 0.0;
      for (std::size_t pi_idx = 0; pi_idx < pick.size(); ++pi_idx) {
        const Poly& P = polys[pick[pi_idx]];
        std::vector<std::pair<std::string, MassEstimate>> got;
        for (std::size_t e = 0; e < names.size(); ++e) {
          std::unique_ptr<MassEstimator> est;
          if (names[e] == "tilting" && !tilting_registered) {
            est = std::make_unique<TiltingEstimator>(eo);
            if (mut == Mutation::kTailBias)
              est = std::make_unique<TailBiasedEstimator>(std::move(est));
          } else {
            est = estimator_under_test(names[e], eo, mut);
          }
          if (!est->supports_dimension(d)) continue;
          RandomStream rng(spec.seed,
                           derive_stream(StreamPurpose::kVerify, 7000 + pick[pi_idx], e));
          got.emplace_back(names[e], est->estimate(g, P.lc, rng));
        }
        for (const auto& [name, m] : got) {
          const double sd = estimate_sd(m);
          if (P.ref.exact) {
            if (m.error_kind == ErrorKind::kRounding || sd == 0.0) {
              ++exact_checked;
              const double rel = P.ref.p > 0 ? std::abs(m.probability - P.ref.p) / P.ref.p
                                             : std::abs(m.probability);
              worst_rel = std::max(worst_rel, rel);
              if (rel > 1e-8) ++exact_bad;
              continue;
            }
            if (name == "mc" && m.probability * static_cast<double>(m.samples) < 50) continue;
            if (!std::isfinite(sd)) continue;  // e.g. genz with no point inside: no error bar
            if (outside_error_domain(m)) {
              rec.skip(kEstimatorAccuracy, fmt::format("estimator_z:{}:{}", name, P.origin),
                       fmt::format("reported relative error {:.3g} > {}: outside the stated "
                                   "domain of its error bar (genz.hpp, Limits)",
                                   m.relative_error, kMaxQmcRelativeError));
              continue;
            }
            const double sd_all = std::hypot(sd, P.ref.sd);
            const double z = (m.probability - P.ref.p) / sd_all;
            double p;
            json power = relative_power(sd_all / P.ref.p);
            if (m.error_kind == ErrorKind::kThreeSigma) {
              power["dof"] = std::max(1, eo.randomizations - 1);
              const boost::math::students_t tdist(std::max(1, eo.randomizations - 1));
              p = 2.0 * boost::math::cdf(boost::math::complement(tdist, std::abs(z)));
            } else {
              p = stats::normal_two_sided_p(z);
            }
            rec.test(kEstimatorAccuracy, fmt::format("estimator_z:{}:{}", name, P.origin), z, p,
                     {{"estimate", m.probability},
                      {"reference", P.ref.p},
                      {"sd", sd},
                      {"reference_sd", P.ref.sd},
                      {"reference_method", P.ref.method},
                      {"power", power}});
            auto& cv = coverage[name];
            ++cv.first;
            if (std::abs(z) <= 1.959963984540054) ++cv.second;
          }
        }
        if (!P.ref.exact) {
          // d ≥ 5: randomised estimators against each other.
          for (std::size_t a = 0; a < got.size(); ++a)
            for (std::size_t b2 = a + 1; b2 < got.size(); ++b2) {
              const MassEstimate &x = got[a].second, &y = got[b2].second;
              const double s = std::hypot(estimate_sd(x), estimate_sd(y));
              if (s <= 0.0 || got[a].first == "mc" || got[b2].first == "mc") continue;
              if (outside_error_domain(x) || outside_error_domain(y)) {
                rec.skip(
                    kEstimatorAccuracy,
                    fmt::format("estimators_agree:{}:{}:{}", got[a].first, got[b2].first, P.origin),
                    "a reported relative error above the stated domain of its error bar");
                continue;
              }
              const double z = (x.probability - y.probability) / s;
              rec.test(
                  kEstimatorAccuracy,
                  fmt::format("estimators_agree:{}:{}:{}", got[a].first, got[b2].first, P.origin),
                  z, stats::normal_two_sided_p(z),
                  {{"power", relative_power(s / (0.5 * (x.probability + y.probability)))}});
            }
        }
      }
      if (exact_checked > 0)
        rec.check(kEstimatorAccuracy, "exact_estimators_match_reference", exact_checked, exact_bad,
                  {{"worst_relative_error", worst_rel}});
      for (const auto& [name, cv] : coverage) {
        if (cv.first < 5) continue;
        const double p = stats::binomial_exact_p(cv.second, cv.first, 0.95);
        rec.test(kEstimatorAccuracy, "coverage_95:" + name,
                 static_cast<double>(cv.second) / static_cast<double>(cv.first), p,
                 {{"within", cv.second}, {"of", cv.first}});
      }
      run.measurements["estimator_polytopes"] = pick.size();
    }
    run.timing_ms["estimator_accuracy"] = ms_since(t0);

    // ── 5. reproducibility ─────────────────────────────────────────────────────────────────
    t0 = Clock::now();
    {
      McRequest rq;
      rq.proposals = B.repro_proposals;
      rq.limit = C;
      rq.patterns = !leaves.empty();
      rq.keep_safe = 64;
      rq.thread_dependent_seed = mut == Mutation::kThreadSeed;
      rq.threads = 1;
      const McResult one = run_mc(net, g, box, rq, spec.seed, 4);
      rq.threads = 2;
      const McResult two = run_mc(net, g, box, rq, spec.seed, 4);
      const bool same = one.patterns == two.patterns && one.safe == two.safe &&
                        one.accepted == two.accepted && one.min_cost == two.min_cost &&
                        same_matrix(one.safe_draws, two.safe_draws);
      rec.check(kReproducibility, "ground_truth_mc_1_vs_2_threads", 1, same ? 0 : 1);

      std::vector<Query> queries(4, query);
      CensoredSamplerOptions so;
      so.mode = SamplingMode::kWalk;
      so.count = 6;
      so.seed = spec.seed;
      so.node_budget = B.repro_node_budget_for(d);
      so.estimator = opts.estimator;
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
          const ActionReport &a = r1[q].actions[i], &b = r2[q].actions[i];
          ++compared;
          const bool eq = a.outcome == b.outcome && same_matrix(a.action, b.action) &&
                          a.path == b.path &&
                          (a.log_density == b.log_density ||
                           (std::isnan(a.log_density) && std::isnan(b.log_density)));
          if (!eq) ++differ;
        }
      }
      rec.check(kReproducibility, "sample_batch_1_vs_2_threads", compared, differ);
      if (mc.safe_draws.cols() >= 40) {
        const Eigen::MatrixXd X = mc.safe_draws.leftCols(20), Y = mc.safe_draws.middleCols(20, 20);
        const int saved = omp_get_max_threads();
        omp_set_num_threads(1);
        const stats::EnergyResult e1 = stats::energy_test(X, Y, 49, spec.seed, 99);
        omp_set_num_threads(2);
        const stats::EnergyResult e2 = stats::energy_test(X, Y, 49, spec.seed, 99);
        omp_set_num_threads(saved);
        rec.check(kReproducibility, "energy_test_1_vs_2_threads", 1,
                  (e1.p_value == e2.p_value && e1.statistic == e2.statistic) ? 0 : 1);
      }
    }
    run.timing_ms["reproducibility"] = ms_since(t0);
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
