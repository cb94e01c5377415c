// Enumeration of activation regions by star sets with warm-started LPs (enumerate.hpp).
#include "constellation/enumerate.hpp"

#include <fmt/format.h>
#include <omp.h>

#include <algorithm>
#include <atomic>
#include <cassert>
#include <chrono>
#include <cmath>
#include <ctime>
#include <deque>
#include <exception>
#include <limits>
#include <utility>

#include "constellation/error.hpp"
#include "constellation/lp.hpp"
#include "constellation/star.hpp"

namespace constellation {
namespace {

// A star waiting to be expanded, with points known to lie in its polytope (columns).
struct Node {
  Star star;
  Eigen::MatrixXd witnesses;
};

// Counters of one task, merged in task order.
struct Tally {
  long regions = 0;
  long lp_failures = 0;
  long iterations = 0;
  std::vector<EnumerateLayerCounts> layers;
  std::vector<std::string> patterns;

  explicit Tally(int hidden_layers) : layers(static_cast<std::size_t>(hidden_layers)) {}
  void merge(Tally& other) {
    regions += other.regions;
    lp_failures += other.lp_failures;
    iterations += other.iterations;
    for (std::size_t k = 0; k < layers.size(); ++k) {
      EnumerateLayerCounts& a = layers[k];
      const EnumerateLayerCounts& b = other.layers[k];
      a.stars += b.stars;
      a.splits += b.splits;
      a.lp_calls += b.lp_calls;
      a.fixed_by_box += b.fixed_by_box;
      a.fixed_by_lp += b.fixed_by_lp;
      a.split_by_witness += b.split_by_witness;
      a.fixed_by_rows += b.fixed_by_rows;
    }
    patterns.insert(patterns.end(), std::make_move_iterator(other.patterns.begin()),
                    std::make_move_iterator(other.patterns.end()));
  }
};

// The network on u ∈ [−1, 1]^d with x = centre + half ⊙ u folded into the first layer.
Network on_unit_cube(const Network& net, const Box& box) {
  std::vector<DenseLayer> layers = net.layers();
  const Eigen::VectorXd centre = box.center();
  const Eigen::VectorXd half = 0.5 * (box.upper - box.lower);
  DenseLayer& first = layers.front();
  first.biases += first.weights * centre;
  first.weights = first.weights * half.asDiagonal();
  return Network(std::move(layers), "enumerate: scaled network");
}

// Interval propagation of P's rows into its box: a·x ≤ β gives, for a_i > 0,
// x_i ≤ (β − Σ_{j≠i} min(a_j l_j, a_j u_j)) / a_i (and the mirror for a_i < 0). Sound: each new
// bound holds for every x ∈ P; it is widened by a relative 1e-12 of the width against
// rounding, and a coordinate whose bounds would cross keeps its old ones.
void tighten_box(Star& s) {
  const Polytope& P = s.polytope();
  Box box = P.box();
  bool changed = false;
  for (int r = 0; r < P.num_rows(); ++r) {
    const auto a = P.A().row(r);
    const double beta = P.b()[r];
    double min_sum = 0.0;
    for (int j = 0; j < P.dim(); ++j) min_sum += std::min(a[j] * box.lower[j], a[j] * box.upper[j]);
    for (int i = 0; i < P.dim(); ++i) {
      if (a[i] == 0.0) continue;
      const double rest = min_sum - std::min(a[i] * box.lower[i], a[i] * box.upper[i]);
      const double limit = (beta - rest) / a[i];
      const double margin = 1e-12 * (box.upper[i] - box.lower[i]);
      if (a[i] > 0.0 && limit + margin < box.upper[i] && limit + margin > box.lower[i]) {
        box.upper[i] = limit + margin;
        changed = true;
      } else if (a[i] < 0.0 && limit - margin > box.lower[i] && limit - margin < box.upper[i]) {
        box.lower[i] = limit - margin;
        changed = true;
      }
    }
  }
  if (changed) s.set_polytope(P.with_box(std::move(box)));
}

// A lower bound of g·x + g0 over P from one row a·x ≤ β at a time (Lagrangian relaxation with
// the box kept: for every λ ≥ 0, min_box (g + λa)·x + g0 − λβ bounds the minimum over P). The
// bound is concave piecewise linear in λ, so its maximum sits at λ = 0 or at a breakpoint
// λ = −g_i/a_i > 0, where a coefficient changes sign. Widened by a relative 1e-12 of the
// magnitude of the sum against rounding. Returns the best bound over the rows.
double row_lagrangian_bound(const Polytope& P, const Eigen::Ref<const Eigen::VectorXd>& g,
                            double g0) {
  const Box& box = P.box();
  const int d = P.dim();
  auto value = [&](const auto& a, double beta, double lambda) {
    double sum = g0 - lambda * beta, magnitude = std::abs(g0) + lambda * std::abs(beta);
    for (int i = 0; i < d; ++i) {
      const double c = g[i] + lambda * a[i];
      sum += std::min(c * box.lower[i], c * box.upper[i]);
      magnitude += std::abs(c) * std::max(std::abs(box.lower[i]), std::abs(box.upper[i]));
    }
    return sum - 1e-12 * magnitude;
  };
  double best = -std::numeric_limits<double>::infinity();
  for (int r = 0; r < P.num_rows(); ++r) {
    const auto a = P.A().row(r);
    const double beta = P.b()[r];
    for (int i = 0; i < d; ++i) {
      if (a[i] == 0.0) continue;
      const double lambda = -g[i] / a[i];
      if (lambda > 0.0 && std::isfinite(lambda)) best = std::max(best, value(a, beta, lambda));
    }
  }
  return best;
}

void add_witness(Eigen::MatrixXd& W, const Eigen::VectorXd& x, int max_witnesses) {
  if (W.cols() >= max_witnesses) {  // drop the oldest
    W.leftCols(W.cols() - 1) = W.rightCols(W.cols() - 1).eval();
    W.col(W.cols() - 1) = x;
  } else {
    W.conservativeResize(Eigen::NoChange, W.cols() + 1);
    W.col(W.cols() - 1) = x;
  }
}

class Expander {
 public:
  Expander(const Network& net, const EnumerateOptions& o) : net_(net), o_(o) {}

  // Expands `node` until it splits (children appended to `out`, active first) or is a leaf.
  // The LP is brought to the star's polytope only before its first LP (LpStack::sync).
  void expand(Node& node, LpStack& lp, Tally& tally, std::vector<Node>& out) const {
    Star& s = node.star;
    while (!s.is_leaf(net_)) {
      const int split = decide_layer(node, lp, tally);
      if (split < 0) {
        tally.layers[static_cast<std::size_t>(s.layer())].stars += 1;
        s.advance_to_split(net_);
        continue;
      }
      split_children(node, split, tally, out);
      return;
    }
    tally.regions += 1;
    if (o_.collect_patterns) tally.patterns.push_back(s.pattern());
  }

 private:
  // Decides every open neuron of the star's layer (steps 1–3 of enumerate.hpp), fixes the
  // stable ones and returns the first unstable neuron, or −1 when none is.
  int decide_layer(Node& node, LpStack& lp, Tally& tally) const {
    Star& s = node.star;
    EnumerateLayerCounts& counts = tally.layers[static_cast<std::size_t>(s.layer())];
    Eigen::VectorXd lower, upper;
    s.box_ranges(lower, upper);
    const Eigen::MatrixXd& M = s.map_matrix();
    const Eigen::VectorXd& v = s.map_offset();
    int first_unstable = -1;
    for (int j : s.open_neurons()) {
      const double slack = o_.tol.empty_radius * M.row(j).norm();
      if (lower[j] >= -slack || upper[j] <= slack) {
        s.fix_neuron(j, lower[j] >= -slack);
        counts.fixed_by_box += 1;
        continue;
      }
      bool positive = false, negative = false;
      for (Eigen::Index k = 0; k < node.witnesses.cols(); ++k) {
        const double z = M.row(j).dot(node.witnesses.col(k)) + v[j];
        positive = positive || z > slack;
        negative = negative || z < -slack;
      }
      if (positive && negative) counts.split_by_witness += 1;
      if (o_.row_bounds && positive != negative) {  // one side open: try the rows before an LP
        const Eigen::VectorXd g = positive ? Eigen::VectorXd(M.row(j).transpose())
                                           : Eigen::VectorXd(-M.row(j).transpose());
        if (row_lagrangian_bound(s.polytope(), g, positive ? v[j] : -v[j]) >= -slack) {
          s.fix_neuron(j, positive);
          counts.fixed_by_rows += 1;
          continue;
        }
      }
      if (!negative && !side_reached(node, lp, tally, j, -1.0, slack, counts)) {
        s.fix_neuron(j, true);
        counts.fixed_by_lp += 1;
        continue;
      }
      if (!positive && !side_reached(node, lp, tally, j, 1.0, slack, counts)) {
        s.fix_neuron(j, false);
        counts.fixed_by_lp += 1;
        continue;
      }
      if (first_unstable < 0) first_unstable = j;
    }
    return first_unstable;
  }

  // One LP: does sign·z_j exceed slack somewhere on P? (sign −1: min z_j < −slack.) The
  // optimiser becomes a witness when it does. A failed LP cannot prove stability: the side is
  // reported reached (the split keeps both children) and counted.
  bool side_reached(Node& node, LpStack& lp, Tally& tally, int j, double sign, double slack,
                    EnumerateLayerCounts& counts) const {
    const Eigen::VectorXd c = -sign * node.star.map_matrix().row(j).transpose();
    lp.sync(node.star.polytope());  // no-op when already in sync (a few comparisons)
    const LpResult r = lp.minimize(c);
    counts.lp_calls += 1;
    tally.iterations += r.iterations;
    if (r.status != LpStatus::kOptimal) {
      tally.lp_failures += 1;
      return r.status == LpStatus::kError;
    }
    // min of −sign·m·x is −max of sign·m·x: the side's extreme value of sign·z_j.
    const double extreme = -r.value + sign * node.star.map_offset()[j];
    if (extreme <= slack) return false;
    add_witness(node.witnesses, r.argmin, o_.max_witnesses);
    return true;
  }

  void split_children(Node& node, int j, Tally& tally, std::vector<Node>& out) const {
    Star& s = node.star;
    tally.layers[static_cast<std::size_t>(s.layer())].splits += 1;
    const Eigen::VectorXd m = s.map_matrix().row(j).transpose();
    const Eigen::VectorXd z = (node.witnesses.transpose() * m).array() + s.map_offset()[j];
    const double tol = o_.tol.feasibility * std::max(1.0, std::abs(s.map_offset()[j]));
    for (const bool active : {true, false}) {
      Node child{s, Eigen::MatrixXd(s.dim(), 0)};
      for (Eigen::Index k = 0; k < z.size(); ++k) {
        if (active ? z[k] >= -tol : z[k] <= tol)
          add_witness(child.witnesses, node.witnesses.col(k), o_.max_witnesses);
      }
      child.star.split_neuron(j, active);
      if (o_.tighten_box) tighten_box(child.star);
      out.push_back(std::move(child));
    }
  }

  const Network& net_;
  const EnumerateOptions& o_;
};

// Stops every task once `max_regions` regions are found (shared across threads).
struct Budget {
  long max_regions = 0;  // 0: none
  std::atomic<long> regions{0};
  std::atomic<bool> stop{false};
  void add(long found) {
    if (max_regions == 0 || found == 0) return;
    if (regions.fetch_add(found) + found >= max_regions) stop = true;
  }
};

// Breadth-first from the root until `frontier` stars wait (or the tree is done).
std::deque<Node> expand_frontier(const Expander& expander, Node root, int frontier, Tally& tally,
                                 Budget& budget) {
  std::deque<Node> queue;
  queue.push_back(std::move(root));
  LpStack lp(queue.front().star.polytope().box());
  std::vector<Node> children;
  while (!queue.empty() && static_cast<int>(queue.size()) < frontier && !budget.stop) {
    Node node = std::move(queue.front());
    queue.pop_front();
    children.clear();
    const long before = tally.regions;
    expander.expand(node, lp, tally, children);
    budget.add(tally.regions - before);
    for (Node& c : children) queue.push_back(std::move(c));
  }
  return queue;
}

// One depth-first task on its own LP.
void run_task(const Expander& expander, Node root, Tally& tally, Budget& budget) {
  LpStack lp(root.star.polytope().box());
  std::vector<Node> stack;
  stack.push_back(std::move(root));
  std::vector<Node> children;
  while (!stack.empty() && !budget.stop.load(std::memory_order_relaxed)) {
    Node node = std::move(stack.back());
    stack.pop_back();
    children.clear();
    const long before = tally.regions;
    expander.expand(node, lp, tally, children);
    budget.add(tally.regions - before);
    // The active child is expanded first: push the inactive one below it.
    for (auto it = children.rbegin(); it != children.rend(); ++it) stack.push_back(std::move(*it));
  }
}

}  // namespace

void EnumerateOptions::validate() const {
  if (threads < 0) throw InvalidInput(fmt::format("enumerate: threads = {} is negative", threads));
  if (frontier < 1)
    throw InvalidInput(fmt::format("enumerate: frontier = {} is below 1", frontier));
  if (max_witnesses < 1)
    throw InvalidInput(fmt::format("enumerate: max_witnesses = {} is below 1", max_witnesses));
  if (max_regions < 0)
    throw InvalidInput(fmt::format("enumerate: max_regions = {} is negative", max_regions));
  if (!(tol.empty_radius >= 0.0) || !std::isfinite(tol.empty_radius))
    throw InvalidInput(
        fmt::format("enumerate: tol.empty_radius = {} is not finite and >= 0", tol.empty_radius));
  if (!(tol.feasibility >= 0.0) || !std::isfinite(tol.feasibility))
    throw InvalidInput(
        fmt::format("enumerate: tol.feasibility = {} is not finite and >= 0", tol.feasibility));
}

std::string_view to_string(EnumerateStatus s) {
  switch (s) {
    case EnumerateStatus::kComplete:
      return "complete";
    case EnumerateStatus::kBudget:
      return "budget";
  }
  return "unknown";
}

EnumerateResult enumerate_regions(const Network& net, const Box& box,
                                  const EnumerateOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const std::clock_t cpu_start = std::clock();
  options.validate();
  if (box.dim() != net.input_size()) {
    throw InvalidInput(fmt::format("enumerate: box has dimension {} but the network has {} inputs",
                                   box.dim(), net.input_size()));
  }
  const Box checked = Box::validated(box.lower, box.upper, "enumerate: box");
  const Network scaled = on_unit_cube(net, checked);
  const int d = checked.dim();
  const Box cube{Eigen::VectorXd::Constant(d, -1.0), Eigen::VectorXd::Constant(d, 1.0)};
  const int hidden = net.num_layers() - 1;

  EnumerateResult result;
  result.threads = options.threads > 0 ? options.threads : omp_get_max_threads();
  const Expander expander(scaled, options);
  Node root{Star::root(scaled, cube).advanced_to_split(scaled), Eigen::MatrixXd::Zero(d, 1)};
  Tally total(hidden);
  Budget budget;
  budget.max_regions = options.max_regions;
  std::deque<Node> frontier =
      expand_frontier(expander, std::move(root), options.frontier, total, budget);
  result.tasks = static_cast<int>(frontier.size());

  std::vector<Node> tasks(std::make_move_iterator(frontier.begin()),
                          std::make_move_iterator(frontier.end()));
  std::vector<Tally> tallies(tasks.size(), Tally(hidden));
  std::exception_ptr failure;
  const long n = static_cast<long>(tasks.size());
#pragma omp parallel for schedule(dynamic, 1) num_threads(result.threads)
  for (long t = 0; t < n; ++t) {
    const auto i = static_cast<std::size_t>(t);
    try {
      run_task(expander, std::move(tasks[i]), tallies[i], budget);
    } catch (...) {
#pragma omp critical(constellation_enumerate_failure)
      if (!failure) failure = std::current_exception();
      budget.stop = true;
    }
  }
  if (failure) std::rethrow_exception(failure);
  for (Tally& t : tallies) {
    result.largest_task_regions = std::max(result.largest_task_regions, t.regions);
    total.merge(t);
  }

  result.status =
      budget.stop.load() && !failure ? EnumerateStatus::kBudget : EnumerateStatus::kComplete;
  result.regions = total.regions;
  result.lp_failures = total.lp_failures;
  result.simplex_iterations = total.iterations;
  result.layers = std::move(total.layers);
  for (const EnumerateLayerCounts& c : result.layers) {
    result.lp_calls += c.lp_calls;
    result.splits += c.splits;
  }
  result.patterns = std::move(total.patterns);
  std::sort(result.patterns.begin(), result.patterns.end());
  result.cpu_seconds = static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC;
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace constellation
