#include "constellation/constellation.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cassert>
#include <chrono>
#include <cmath>
#include <limits>
#include <queue>
#include <utility>

#include "constellation/error.hpp"
#include "constellation/normal.hpp"
#include "constellation/split_strategy.hpp"

namespace constellation {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Outward margin of a leaf's exact cost range (LP over the affine f): covers the oracle's
// tolerance and the rounding difference between the affine form and the layer-by-layer forward
// pass (docs/design.md §2, "sound ... floating point included").
constexpr double kLeafRangeMargin = 1e-9;

bool contains_name(const std::vector<std::string>& names, const std::string& name) {
  return std::find(names.begin(), names.end(), name) != names.end();
}

// Largest violation of P's constraints at x (≤ 0 inside), in units of each row's scale.
double violation(const Polytope& P, const Eigen::Ref<const Eigen::VectorXd>& x) {
  double v = -kInf;
  const Box& box = P.box();
  for (int i = 0; i < P.dim(); ++i) {
    v = std::max(v, x[i] - box.upper[i]);
    v = std::max(v, box.lower[i] - x[i]);
  }
  if (P.num_rows() > 0) {
    const Eigen::VectorXd r = P.A() * x - P.b();
    v = std::max(v, r.maxCoeff());
  }
  return v;
}

std::int64_t bytes_of(const Eigen::MatrixXd& M) { return static_cast<std::int64_t>(M.size()) * 8; }
std::int64_t bytes_of(const Eigen::VectorXd& v) { return static_cast<std::int64_t>(v.size()) * 8; }
std::int64_t bytes_of(const Polytope& P) {
  return bytes_of(P.A()) + bytes_of(P.b()) + bytes_of(P.box().lower) + bytes_of(P.box().upper);
}

}  // namespace

std::string_view to_string(NodeStatus s) {
  switch (s) {
    case NodeStatus::kUnexpanded:
      return "unexpanded";
    case NodeStatus::kSafe:
      return "safe";
    case NodeStatus::kUnsafe:
      return "unsafe";
    case NodeStatus::kSplit:
      return "split";
    case NodeStatus::kLeafSplit:
      return "leaf-split";
    case NodeStatus::kDead:
      return "dead";
  }
  return "unknown";
}

std::string_view to_string(NodeKind k) {
  switch (k) {
    case NodeKind::kStar:
      return "star";
    case NodeKind::kSafePart:
      return "safe-part";
    case NodeKind::kUnsafePart:
      return "unsafe-part";
  }
  return "unknown";
}

std::string_view to_string(ExpandStatus s) {
  switch (s) {
    case ExpandStatus::kExpanded:
      return "expanded";
    case ExpandStatus::kNothingToDo:
      return "nothing-to-do";
    case ExpandStatus::kBudget:
      return "budget";
    case ExpandStatus::kFrozen:
      return "frozen";
  }
  return "unknown";
}

std::string_view to_string(RefineStatus s) {
  switch (s) {
    case RefineStatus::kDone:
      return "done";
    case RefineStatus::kResolved:
      return "resolved";
    case RefineStatus::kBudget:
      return "budget";
    case RefineStatus::kFrozen:
      return "frozen";
    case RefineStatus::kTimeLimit:
      return "time-limit";
  }
  return "unknown";
}

std::string ConstellationOptions::validate() const {
  if (!contains_name(split_strategy_names(), split))
    return fmt::format("split: unknown splitting strategy '{}' (known: {})", split,
                       fmt::join(split_strategy_names(), ", "));
  if (!estimator.empty() && !contains_name(mass_estimator_names(), estimator))
    return fmt::format("estimator: unknown mass estimator '{}' (known: {})", estimator,
                       fmt::join(mass_estimator_names(), ", "));
  if (const std::string e = estimator_options.validate(); !e.empty())
    return "estimator_options: " + e;
  if (!contains_name(bounder_names(), bounder))
    return fmt::format("bounder: unknown bounding method '{}' (known: {})", bounder,
                       fmt::join(bounder_names(), ", "));
  if (!contains_name(linear_oracle_names(), oracle))
    return fmt::format("oracle: unknown linear oracle '{}' (known: {})", oracle,
                       fmt::join(linear_oracle_names(), ", "));
  if (!(tolerances.feasibility > 0.0) || !std::isfinite(tolerances.feasibility))
    return fmt::format("tolerances.feasibility: must be finite and > 0, got {}",
                       tolerances.feasibility);
  if (!(tolerances.empty_radius >= 0.0) || !std::isfinite(tolerances.empty_radius))
    return fmt::format("tolerances.empty_radius: must be finite and ≥ 0, got {}",
                       tolerances.empty_radius);
  if (node_budget < 1) return fmt::format("node_budget: must be ≥ 1, got {}", node_budget);
  if (output < 0) return fmt::format("output: must be ≥ 0, got {}", output);
  return {};
}

Constellation::Constellation(std::shared_ptr<const Network> cost, Gaussian policy, Box box,
                             double limit, ConstellationOptions options)
    : net_(std::move(cost)),
      policy_(std::move(policy)),
      box_(std::move(box)),
      limit_(limit),
      options_(std::move(options)) {
  if (const std::string e = options_.validate(); !e.empty())
    throw InvalidInput("constellation options: " + e);
  if (!net_) throw InvalidInput("constellation: no cost network");
  const int d = policy_.dim();
  if (net_->input_size() != d)
    throw InvalidInput(fmt::format(
        "constellation: the cost network takes {} inputs but the policy has dimension {}",
        net_->input_size(), d));
  if (box_.dim() != d)
    throw InvalidInput(fmt::format(
        "constellation: the root box has dimension {} but the policy has {}", box_.dim(), d));
  if (policy_.is_degenerate())
    throw InvalidInput(
        fmt::format("constellation: the covariance is singular (rank {} < {})", policy_.rank(), d));
  if (std::isnan(limit_)) throw InvalidInput("constellation: the limit is NaN");
  if (options_.output >= net_->output_size())
    throw InvalidInput(
        fmt::format("constellation options: output: {} is out of range (the "
                    "network has {} outputs)",
                    options_.output, net_->output_size()));
  const std::string est =
      options_.estimator.empty() ? default_tree_estimator(d) : options_.estimator;
  estimator_ = make_mass_estimator(est, options_.estimator_options);
  if (!estimator_->supports_dimension(d))
    throw InvalidInput(fmt::format(
        "constellation options: estimator: '{}' does not support dimension {}", est, d));
  bounder_ = make_bounder(options_.bounder);
  oracle_ = make_linear_oracle(options_.oracle);
  strategy_ = make_split_strategy(options_.split);
  init_root();
}

Constellation::Constellation(const Query& query, ConstellationOptions options)
    : Constellation(query.cost, query.policy, query.box, query.limit, std::move(options)) {}

Constellation::~Constellation() = default;
Constellation::Constellation(Constellation&&) noexcept = default;
Constellation& Constellation::operator=(Constellation&&) noexcept = default;

std::int64_t Constellation::now_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

NodeId Constellation::add_node(Node n) {
  nodes_.push_back(std::move(n));
  return static_cast<NodeId>(nodes_.size() - 1);
}

RandomStream Constellation::node_stream(NodeId id, StreamPurpose purpose) const {
  return RandomStream(options_.seed, derive_stream(purpose, options_.query_id, node(id).key));
}

MassEstimate Constellation::estimate_mass(NodeId id, const Polytope& P, const WarmStart* warm,
                                          std::shared_ptr<const WarmStart>* setup,
                                          SampleCounters& c) const {
  RandomStream rng = node_stream(id, StreamPurpose::kMassEstimate);
  ++c.mass_calls;
  return estimator_->estimate(policy_, LinearConstraints::from_polytope(P), rng, warm, setup);
}

void Constellation::init_root() {
  SampleCounters c;
  const long lp_before = oracle_->calls();
  Node root;
  root.key = derive_stream(StreamPurpose::kGeneric, 0x726f6f74ULL);  // "root"
  nodes_.reserve(64);
  add_node(std::move(root));
  const Star star = Star::root(*net_, box_).advanced_to_split(*net_);
  evaluate_star_node(0, star, nullptr, false, c);
  if (nodes_[0].mass.status == MassStatus::kEmpty || !std::isfinite(nodes_[0].mass.log_probability))
    throw InvalidInput("constellation: the root box contains no Gaussian mass");
  propagate(0);
  c.nodes_expanded = 1;
  c.lp_calls += oracle_->calls() - lp_before;
  totals_ += c;
}

// Mass, bounds and status of a newly created star node (its region is the star's polytope).
void Constellation::evaluate_star_node(NodeId id, const Star& star, const WarmStart* parent_warm,
                                       bool inherit_safe, SampleCounters& c) {
  {
    Node& n = nodes_[static_cast<std::size_t>(id)];
    n.region = star.polytope();
    n.leaf = star.is_leaf(*net_);
  }
  std::shared_ptr<const WarmStart> setup;
  MassEstimate m = estimate_mass(id, star.polytope(), parent_warm, &setup, c);
  Node& n = nodes_[static_cast<std::size_t>(id)];
  n.mass = m;
  n.warm = std::move(setup);
  if (m.status == MassStatus::kEmpty) {
    n.status = NodeStatus::kDead;  // no mass: structurally empty
    if (n.leaf) n.pattern = star.pattern();
    return;
  }
  if (n.leaf) {
    n.pattern = star.pattern();
    n.star = star;
    if (inherit_safe) n.status = NodeStatus::kSafe;
    classify_leaf(id, c);
    return;
  }
  if (inherit_safe) {
    // A subset of a safe region is safe; its bounds are the parent's (already set by caller).
    n.status = NodeStatus::kSafe;
    n.star = star;
    return;
  }
  const OutputBounds ob = bounder_->bound(*net_, star);
  ++c.bound_calls;
  c.lp_calls += ob.lp_calls;
  n.cost_lower = ob.lower[options_.output];
  n.cost_upper = ob.upper[options_.output];
  if (n.cost_upper <= limit_) {
    n.status = NodeStatus::kSafe;
    n.star = star;  // kept: leaf enumeration may expand safe stars
  } else if (n.cost_lower > limit_) {
    n.status = NodeStatus::kUnsafe;
  } else {
    n.status = NodeStatus::kUnexpanded;
    n.star = star;
  }
}

// A leaf star: f is affine on P, so its exact range (two LPs, widened outward) classifies it.
void Constellation::classify_leaf(NodeId id, SampleCounters&) {
  Node& n = nodes_[static_cast<std::size_t>(id)];
  assert(n.star && n.leaf);
  const AffineFunction f = leaf_output(*net_, *n.star, options_.output);
  const Interval r = affine_range(*oracle_, n.region, f.gradient, f.offset);
  if (!(r.lower <= r.upper)) {  // the oracle found P empty
    n.status = NodeStatus::kDead;
    n.star.reset();
    return;
  }
  const double margin = kLeafRangeMargin * (1.0 + std::max(std::abs(r.lower), std::abs(r.upper)));
  n.cost_lower = std::max(n.cost_lower, r.lower - margin);
  n.cost_upper = std::min(n.cost_upper, r.upper + margin);
  if (n.status == NodeStatus::kSafe || n.cost_upper <= limit_) {
    n.status = NodeStatus::kSafe;
    n.star.reset();
  } else if (n.cost_lower > limit_) {
    n.status = NodeStatus::kUnsafe;
    n.star.reset();
  } else {
    n.status = NodeStatus::kUnexpanded;  // mixed leaf: split by f = C when expanded
  }
}

void Constellation::set_frontier_numbers(Node& n) const {
  const double lm = n.mass.status == MassStatus::kEmpty ? -kInf : n.mass.log_probability;
  if (n.dead()) {
    n.log_weight = -kInf;
    n.log_safe_mass = -kInf;
    n.log_known_unsafe = lm;
  } else if (n.status == NodeStatus::kSafe) {
    n.log_weight = lm;
    n.log_safe_mass = lm;
    n.log_known_unsafe = -kInf;
  } else {
    n.log_weight = lm;
    n.log_safe_mass = -kInf;
    n.log_known_unsafe = -kInf;
  }
}

// Recomputes the aggregated masses of `from` and every ancestor; a node whose children are all
// dead becomes dead (structural deadness, docs/design.md §2).
void Constellation::propagate(NodeId from) {
  for (NodeId u = from; u != kNoNode; u = nodes_[static_cast<std::size_t>(u)].parent) {
    Node& n = nodes_[static_cast<std::size_t>(u)];
    if (n.num_children() == 0) {
      set_frontier_numbers(n);
      continue;
    }
    double lw = -kInf, ls = -kInf, lu = -kInf;
    bool all_dead = true;
    for (NodeId ch : n.children) {
      if (ch == kNoNode) continue;
      const Node& c = nodes_[static_cast<std::size_t>(ch)];
      lw = log_add_exp(lw, c.log_weight);
      ls = log_add_exp(ls, c.log_safe_mass);
      lu = log_add_exp(lu, c.log_known_unsafe);
      all_dead = all_dead && c.dead();
    }
    if (all_dead && !n.dead()) n.status = NodeStatus::kDead;
    n.log_weight = all_dead ? -kInf : lw;
    n.log_safe_mass = ls;
    n.log_known_unsafe = lu;
  }
}

ExpandResult Constellation::expand(NodeId id, SampleCounters* counters) {
  assert(id >= 0 && id < size());
  const Node& n = node(id);
  if (n.dead() || n.num_children() > 0) return {ExpandStatus::kNothingToDo};
  if (n.status == NodeStatus::kSafe && (n.leaf || !n.star)) return {ExpandStatus::kNothingToDo};
  if (frozen_) return {ExpandStatus::kFrozen};
  if (size() + 2 > options_.node_budget) return {ExpandStatus::kBudget};
  const std::int64_t t0 = now_us();
  const long lp_before = oracle_->calls();
  SampleCounters c;
  const bool was_dead_free = !n.dead();
  ExpandResult r = n.leaf ? split_leaf(id, c) : expand_star(id, c);
  propagate(id);
  if (was_dead_free && node(id).dead()) r.found_dead = true;
  if (r.status == ExpandStatus::kExpanded) ++expansions_;
  c.lp_calls += oracle_->calls() - lp_before;
  c.microseconds = static_cast<double>(now_us() - t0);
  totals_ += c;
  if (counters != nullptr) *counters += c;
  return r;
}

// The two children of a split of node `id` at neuron j of `layer`: each is added, bounded and
// classified; the node becomes a split node (safe nodes stay safe).
void Constellation::add_split_children(NodeId id, StepReluResult& r, int layer, int j, bool safe,
                                       SampleCounters& c, ExpandResult& result) {
  // References into nodes_ are re-fetched after each push.
  const double lo = node(id).cost_lower, hi = node(id).cost_upper;
  const std::array<std::pair<char, Star*>, 2> sides = {{{'1', &*r.active}, {'0', &*r.inactive}}};
  for (int k = 0; k < 2; ++k) {
    Node child;
    child.parent = id;
    child.branch = sides[k].first;
    child.depth = node(id).depth + 1;
    child.key = derive_stream(StreamPurpose::kGeneric, node(id).key,
                              static_cast<std::uint64_t>(sides[k].first));
    child.cost_lower = lo;  // refined by the child's own bounds unless inherited safe
    child.cost_upper = hi;
    const NodeId cid = add_node(std::move(child));
    ++c.nodes_expanded;
    nodes_[static_cast<std::size_t>(id)].children[static_cast<std::size_t>(k)] = cid;
    evaluate_star_node(cid, *sides[k].second, node(id).warm.get(), safe, c);
    if (!safe) {
      // A child's bounds are those of its own star, intersected with the parent's (both
      // sound; the intersection is never looser).
      Node& cn = nodes_[static_cast<std::size_t>(cid)];
      cn.cost_lower = std::max(cn.cost_lower, lo);
      cn.cost_upper = std::min(cn.cost_upper, hi);
      if (!cn.leaf && cn.status == NodeStatus::kUnexpanded && cn.cost_upper <= limit_) {
        cn.status = NodeStatus::kSafe;
      } else if (!cn.leaf && cn.status == NodeStatus::kUnexpanded && cn.cost_lower > limit_) {
        cn.status = NodeStatus::kUnsafe;
        cn.star.reset();
      }
    }
    set_frontier_numbers(nodes_[static_cast<std::size_t>(cid)]);
    if (node(cid).dead()) result.found_dead = true;
  }
  Node& n = nodes_[static_cast<std::size_t>(id)];
  n.status = safe ? NodeStatus::kSafe : NodeStatus::kSplit;
  n.split_layer = layer;
  n.split_neuron = j;
}

ExpandResult Constellation::expand_star(NodeId id, SampleCounters& c) {
  ExpandResult result{ExpandStatus::kExpanded};
  Star s = std::move(*nodes_[static_cast<std::size_t>(id)].star);
  nodes_[static_cast<std::size_t>(id)].star.reset();
  const bool safe = node(id).status == NodeStatus::kSafe;
  const std::uint64_t split_key =
      derive_stream(StreamPurpose::kGeneric, options_.query_id, node(id).key);
  // After neurons were fixed in place (one side only, P unchanged): a new layer's bounds, which
  // may settle the node. Returns true when the node is settled.
  const auto after_one_side = [&](int layer_before) {
    nodes_[static_cast<std::size_t>(id)].region = s.polytope();
    if (safe || s.layer() == layer_before || s.is_leaf(*net_)) return false;
    // A new layer: the suffix is shorter and the bounds usually much tighter.
    const OutputBounds ob = bounder_->bound(*net_, s);
    ++c.bound_calls;
    c.lp_calls += ob.lp_calls;
    Node& n = nodes_[static_cast<std::size_t>(id)];
    n.cost_lower = std::max(n.cost_lower, ob.lower[options_.output]);
    n.cost_upper = std::min(n.cost_upper, ob.upper[options_.output]);
    if (n.cost_upper <= limit_) {
      n.status = NodeStatus::kSafe;
      n.star = std::move(s);
      return true;
    }
    if (n.cost_lower > limit_) {
      n.status = NodeStatus::kUnsafe;
      result.found_dead = true;
      return true;
    }
    return false;
  };
  // The box ranges of the current layer's rows: P's box never changes in this loop and a fix
  // zeroes only its own (no longer open) row, so they hold until the layer advances.
  Eigen::VectorXd box_lower, box_upper;
  int ranges_layer = std::numeric_limits<int>::min();
  bool new_layer = true;
  while (true) {
    if (new_layer && !s.is_leaf(*net_)) {
      // The neurons whose sign the box settles, all at once: the same fixes, in the same
      // order, as one choose + step_relu per neuron (Star::fix_box_stable). Later fixes in
      // this layer leave the box ranges alone, so none becomes box-stable before the next.
      const int layer_before = s.layer();
      if (s.fix_box_stable(*net_, options_.tolerances) > 0) {
        if (after_one_side(layer_before)) return result;
        new_layer = s.layer() != layer_before;
        continue;
      }
    }
    new_layer = false;
    if (s.is_leaf(*net_)) {
      // Every remaining neuron was sign-stable: the node itself is a leaf.
      Node& n = nodes_[static_cast<std::size_t>(id)];
      n.region = s.polytope();
      n.leaf = true;
      n.pattern = s.pattern();
      n.star = std::move(s);
      classify_leaf(id, c);
      result.found_dead = node(id).dead();
      return result;
    }
    const SplitContext ctx{.net = *net_,
                           .star = s,
                           .policy = policy_,
                           .estimator = estimator_.get(),
                           .log_mass = node(id).mass.log_probability,
                           .seed = options_.seed,
                           .node_key = split_key,
                           .mass_calls = &c.mass_calls,
                           .box_lower = &box_lower,
                           .box_upper = &box_upper};
    if (ranges_layer != s.layer()) {
      s.box_ranges(box_lower, box_upper);
      ranges_layer = s.layer();
    }
    const int j = strategy_->choose(ctx);
    const ReluSides decided = relu_sides(s, j, *oracle_, options_.tolerances);
    if (decided.active != decided.inactive) {
      // One side only: neuron j is fixed in place, no branch (sign-stable, or the other side is
      // a sliver without mass); step_relu's only child without copying the star.
      const int layer_before = s.layer();
      s.fix_neuron(j, decided.active);
      s.advance_to_split(*net_);
      if (after_one_side(layer_before)) return result;
      new_layer = s.layer() != layer_before;
      continue;
    }
    StepReluResult r = relu_children(*net_, s, j, decided);
    if (r.active && r.inactive) {
      add_split_children(id, r, s.layer(), j, safe, c, result);
      return result;
    }
    nodes_[static_cast<std::size_t>(id)].status = NodeStatus::kDead;  // the oracle found P empty
    result.found_dead = true;
    return result;
  }
}

ExpandResult Constellation::split_leaf(NodeId id, SampleCounters& c) {
  ExpandResult result{ExpandStatus::kExpanded};
  result.leaf_split = true;
  Node& n = nodes_[static_cast<std::size_t>(id)];
  assert(n.star && n.status == NodeStatus::kUnexpanded);
  LeafSplit ls =
      split_leaf_at_limit(*net_, *n.star, limit_, *oracle_, options_.output, options_.tolerances);
  if (!ls.safe && !ls.unsafe) {
    n.status = NodeStatus::kDead;
    n.star.reset();
    result.found_dead = true;
    return result;
  }
  if (!ls.unsafe) {
    n.status = NodeStatus::kSafe;
    n.star.reset();
    return result;
  }
  if (!ls.safe) {
    n.status = NodeStatus::kUnsafe;
    n.star.reset();
    result.found_dead = true;
    return result;
  }
  const std::array<std::pair<char, Polytope*>, 2> parts = {{{'s', &*ls.safe}, {'u', &*ls.unsafe}}};
  for (int k = 0; k < 2; ++k) {
    const Node& parent = node(id);
    Node child;
    child.parent = id;
    child.branch = parts[k].first;
    child.depth = parent.depth + 1;
    child.key = derive_stream(StreamPurpose::kGeneric, parent.key,
                              static_cast<std::uint64_t>(parts[k].first));
    child.kind = k == 0 ? NodeKind::kSafePart : NodeKind::kUnsafePart;
    child.status = k == 0 ? NodeStatus::kSafe : NodeStatus::kUnsafe;
    child.leaf = true;
    child.pattern = parent.pattern;
    child.cost_lower = k == 0 ? parent.cost_lower : std::max(parent.cost_lower, limit_);
    child.cost_upper = k == 0 ? std::min(parent.cost_upper, limit_) : parent.cost_upper;
    child.region = std::move(*parts[k].second);
    const NodeId cid = add_node(std::move(child));
    ++c.nodes_expanded;
    nodes_[static_cast<std::size_t>(id)].children[static_cast<std::size_t>(k)] = cid;
    std::shared_ptr<const WarmStart> setup;
    const MassEstimate m = estimate_mass(cid, node(cid).region, node(id).warm.get(), &setup, c);
    Node& cn = nodes_[static_cast<std::size_t>(cid)];
    cn.mass = m;
    cn.warm = std::move(setup);
    if (m.status == MassStatus::kEmpty) cn.status = NodeStatus::kDead;
    set_frontier_numbers(cn);
  }
  Node& leaf = nodes_[static_cast<std::size_t>(id)];
  leaf.status = NodeStatus::kLeafSplit;
  leaf.star.reset();
  result.found_dead = true;  // the unsafe part is dead mass
  return result;
}

RefineResult Constellation::refine(std::int64_t max_expansions, SampleCounters* counters,
                                   std::int64_t deadline_us) {
  RefineResult result;
  if (frozen_) {
    result.status = RefineStatus::kFrozen;
    return result;
  }
  // Largest weight first: a frontier node's weight is its mass, fixed until it is expanded.
  using Item = std::pair<double, NodeId>;
  auto cmp = [](const Item& a, const Item& b) {
    return a.first < b.first || (a.first == b.first && a.second > b.second);
  };
  std::priority_queue<Item, std::vector<Item>, decltype(cmp)> heap(cmp);
  for (NodeId id = 0; id < static_cast<NodeId>(nodes_.size()); ++id) {
    const Node& n = node(id);
    if (n.status == NodeStatus::kUnexpanded) heap.emplace(n.log_weight, id);
  }
  while (!heap.empty()) {
    if (result.expansions >= max_expansions) return result;
    if (deadline_us > 0 && now_us() >= deadline_us) {
      result.status = RefineStatus::kTimeLimit;
      return result;
    }
    const NodeId id = heap.top().second;
    heap.pop();
    if (node(id).status != NodeStatus::kUnexpanded) continue;
    const ExpandResult r = expand(id, counters);
    if (r.status == ExpandStatus::kBudget) {
      result.status = RefineStatus::kBudget;
      return result;
    }
    if (r.status != ExpandStatus::kExpanded) continue;
    ++result.expansions;
    if (node(id).status == NodeStatus::kUnexpanded) {
      heap.emplace(node(id).log_weight, id);  // resolved in place into a mixed leaf
    }
    for (NodeId ch : node(id).children)
      if (ch != kNoNode && node(ch).status == NodeStatus::kUnexpanded)
        heap.emplace(node(ch).log_weight, ch);
  }
  result.status = RefineStatus::kResolved;
  return result;
}

RefineResult Constellation::resolve(SampleCounters* counters, std::int64_t deadline_us) {
  return refine(std::numeric_limits<std::int64_t>::max(), counters, deadline_us);
}

std::string Constellation::path(NodeId id) const {
  std::string p;
  for (NodeId u = id; u != root(); u = node(u).parent) p.push_back(node(u).branch);
  std::reverse(p.begin(), p.end());
  return p;
}

NodeId Constellation::find(std::string_view p) const {
  NodeId u = root();
  for (char ch : p) {
    const Node& n = node(u);
    NodeId next = kNoNode;
    for (NodeId c : n.children)
      if (c != kNoNode && node(c).branch == ch) next = c;
    if (next == kNoNode) return kNoNode;
    u = next;
  }
  return u;
}

NodeId Constellation::locate(const Eigen::Ref<const Eigen::VectorXd>& x) const {
  const double tol = options_.tolerances.feasibility;
  if (violation(node(root()).region, x) > tol * (1.0 + x.cwiseAbs().maxCoeff())) return kNoNode;
  NodeId u = root();
  while (node(u).num_children() > 0) {
    NodeId best = kNoNode;
    double best_v = kInf;
    for (NodeId c : node(u).children) {
      if (c == kNoNode) continue;
      const double v = violation(node(c).region, x);
      if (v <= 0.0) {
        best = c;
        break;
      }
      if (v < best_v) {
        best_v = v;
        best = c;
      }
    }
    u = best;
  }
  return u;
}

std::vector<NodeId> Constellation::frontier() const {
  std::vector<NodeId> out;
  std::vector<NodeId> stack = {root()};
  while (!stack.empty()) {
    const NodeId u = stack.back();
    stack.pop_back();
    const Node& n = node(u);
    if (n.num_children() == 0) {
      out.push_back(u);
      continue;
    }
    for (int k = 1; k >= 0; --k)
      if (n.children[static_cast<std::size_t>(k)] != kNoNode)
        stack.push_back(n.children[static_cast<std::size_t>(k)]);
  }
  return out;
}

double Constellation::log_child_probability(NodeId child) const {
  const Node& c = node(child);
  assert(c.parent != kNoNode);
  return c.log_weight - node(c.parent).log_weight;
}

double Constellation::log_path_probability(NodeId id) const {
  return node(id).log_weight - node(root()).log_weight;
}

SafeMassInterval Constellation::safe_mass_interval() const {
  SafeMassInterval s;
  const Node& r = node(root());
  const double lr = r.mass.log_probability;
  s.log_lower = r.log_safe_mass - lr;
  s.log_upper = r.log_weight - lr;
  s.lower = std::clamp(std::exp(s.log_lower), 0.0, 1.0);
  s.upper = std::clamp(std::exp(s.log_upper), 0.0, 1.0);
  double err = 0.0;
  const auto count_unreliable = [&s](const MassEstimate& m) {
    if (m.reliable()) return;
    if (s.unreliable_estimates++ == 0) s.first_unreliable_reason = m.reliability_reason;
  };
  count_unreliable(r.mass);
  for (const Node& n : nodes_)
    if (n.num_children() == 0 && !n.dead() && n.mass.status == MassStatus::kOk) {
      err += n.mass.error;
      if (&n != &r) count_unreliable(n.mass);
    }
  s.estimator_error = r.mass.probability > 0.0 ? err / r.mass.probability : err;
  return s;
}

ConstellationSummary Constellation::summary() const {
  ConstellationSummary s;
  s.nodes = size();
  s.expansions = expansions_;
  s.frozen = frozen_;
  s.root_dead = root_dead();
  s.log_root_mass = log_root_mass();
  s.interval = safe_mass_interval();
  s.totals = totals_;
  std::int64_t bytes = static_cast<std::int64_t>(nodes_.capacity() * sizeof(Node));
  for (const Node& n : nodes_) {
    if (n.num_children() == 0) {
      ++s.frontier;
      if (n.status == NodeStatus::kUnexpanded) ++s.unexpanded;
      if (n.status == NodeStatus::kSafe) ++s.safe;
      if (n.dead()) ++s.dead;
    }
    if (n.kind == NodeKind::kStar && n.leaf) ++s.leaves;
    if (n.status == NodeStatus::kLeafSplit) ++s.leaf_splits;
    s.max_depth = std::max(s.max_depth, n.depth);
    bytes += bytes_of(n.region) + static_cast<std::int64_t>(n.pattern.capacity());
    if (n.star)
      bytes += bytes_of(n.star->polytope()) + bytes_of(n.star->map_matrix()) +
               bytes_of(n.star->map_offset()) +
               2 * static_cast<std::int64_t>(n.star->pattern().capacity());
    if (n.constraints)
      bytes += bytes_of(n.constraints->A) + bytes_of(n.constraints->lower) +
               bytes_of(n.constraints->upper);
    bytes += bytes_of(n.best_unsafe_draw) + bytes_of(n.draw_cache);
  }
  s.resolved = s.unexpanded == 0;
  s.memory_bytes = bytes;
  return s;
}

LeafEnumeration Constellation::enumerate_leaves() {
  LeafEnumeration out;
  std::vector<NodeId> stack = {root()};
  const double lr = log_root_mass();
  const double root_p = node(root()).mass.probability;
  while (!stack.empty()) {
    const NodeId u = stack.back();
    stack.pop_back();
    if (node(u).num_children() == 0 && !node(u).leaf && !node(u).dead()) {
      const ExpandResult r = expand(u);
      if (r.status == ExpandStatus::kBudget || r.status == ExpandStatus::kFrozen) {
        out.status = r.status;
        break;
      }
    }
    const Node& n = node(u);
    if (n.num_children() == 0 || n.status == NodeStatus::kLeafSplit) {
      if (n.kind == NodeKind::kStar && n.leaf && n.mass.status == MassStatus::kOk) {
        LeafInfo li;
        li.node = u;
        li.pattern = n.pattern;
        li.log_probability = n.mass.log_probability - lr;
        li.probability = std::exp(li.log_probability);
        li.error = root_p > 0.0 ? n.mass.error / root_p : n.mass.error;
        li.cost_lower = n.cost_lower;
        li.cost_upper = n.cost_upper;
        out.leaves.push_back(std::move(li));
      }
      continue;
    }
    for (int k = 1; k >= 0; --k)
      if (n.children[static_cast<std::size_t>(k)] != kNoNode)
        stack.push_back(n.children[static_cast<std::size_t>(k)]);
  }
  double sum = 0.0;
  for (const LeafInfo& l : out.leaves) sum += l.probability;
  out.probability_sum = sum;
  out.summary = summary();
  return out;
}

double Constellation::evaluate(const Eigen::Ref<const Eigen::VectorXd>& x) const {
  return net_->forward(x)[options_.output];
}

const LinearConstraints& Constellation::constraints(NodeId id) {
  Node& n = nodes_[static_cast<std::size_t>(id)];
  if (!n.constraints)
    n.constraints =
        std::make_shared<const LinearConstraints>(LinearConstraints::from_polytope(n.region));
  return *n.constraints;
}

void Constellation::record_unsafe_draw(NodeId id, const Eigen::Ref<const Eigen::VectorXd>& x,
                                       double cost) {
  Node& n = nodes_[static_cast<std::size_t>(id)];
  if (!(cost < n.best_unsafe_cost)) return;
  n.best_unsafe_cost = cost;
  n.best_unsafe_draw = x;
  if (best_unsafe_node_ == kNoNode || cost < node(best_unsafe_node_).best_unsafe_cost)
    best_unsafe_node_ = id;
}

LeafEnumeration enumerate_leaves(std::shared_ptr<const Network> cost, const Gaussian& policy,
                                 const Box& box, const ConstellationOptions& options) {
  Constellation tree(std::move(cost), policy, box, kInf, options);
  return tree.enumerate_leaves();
}

}  // namespace constellation
