// The constellation (seed paper §3 "Constellations", docs/design.md §1–§2): the lazily built tree
// of stars of one query — a cost network conditioned on the state, the policy's Gaussian N(μ, Σ),
// the root box I and the cost limit C. Children partition their parent's polytope, so the leaves
// partition I into the activation regions of f; the tree persists across draws for the query.
//
// Nodes live in an arena (std::vector<Node>, addressed by NodeId, never by pointer). Each node
// caches its region, its Gaussian mass (log space), sound cost bounds [c_lo, c_hi], its status,
// the aggregated frontier masses below it (weight, proven-safe, proven-unsafe), the estimator's
// warm start and its least-unsafe cached draw.
//
// Weights (docs/design.md §2). For a frontier node (no children) the weight is
//     w(s) = mass(s)   if s is safe or unresolved,   0   if s is dead;
// for an internal node w(s) = Σ_children w(child). With additive masses this is exactly
// mass(s) − known_unsafe(s), docs/design.md's definition; computing it as a sum of positive
// frontier masses instead of a difference avoids the cancellation that makes mass − known_unsafe
// meaningless when the safe mass is 1e-6 of the mass and the estimator has relative error 1e-3.
// Consequences: child probabilities w(c)/w(parent) telescope, so the probability of walking
// from the root to node t is exactly w(t)/w(root) (log_path_probability()).
// All masses are kept as logs (N(P) down to 1e-300 and far below stays finite).
//
// Deadness is structural (docs/design.md §2): a node is dead when it is unsafe (c_lo > C), empty
// (no child on either side, or an empty safe part), or all its children are dead — never because a
// mass rounds to zero. A dead root proves that no x ∈ I has f(x) ≤ C.
//
// Reproducibility: the tree's structure is a deterministic function of the node (the splitting
// strategies are deterministic), and every estimator call gets a RandomStream keyed by
// (seed, query_id, node key), where the node key hashes the path from the root. The same tree
// results whatever the order in which its nodes are visited.
//
// Memory per node (measured by Summary::memory_bytes): sizeof(Node) (≈ 400 B) plus the region's
// rows, 8·(m·(d + 1) + 2d) B with m ≤ depth + 1 rows; while a star node is unexpanded also its
// star (the map, 8·w·(d + 1) B for a layer of width w, and a copy of the region); the
// estimator's warm start (tilting: O(m·d) doubles), the cached constraints of a terminal node
// (8·(m + 2d)·(d + 2) B) and one cached draw (8·d B). The node budget (Options::node_budget)
// bounds the total; reaching it is a status (ExpandStatus::kBudget), never a crash.
//
// Example:
//   Constellation tree(query, {.split = "widest-bound"});
//   tree.refine(100);                                  // 100 expansions, largest weight first
//   SafeMassInterval s = tree.safe_mass_interval();    // P(safe) ∈ [s.lower, s.upper]
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "constellation/bounds.hpp"
#include "constellation/gaussian.hpp"
#include "constellation/linear_constraints.hpp"
#include "constellation/lp.hpp"
#include "constellation/mass_estimator.hpp"
#include "constellation/network.hpp"
#include "constellation/polytope.hpp"
#include "constellation/query.hpp"
#include "constellation/rng.hpp"
#include "constellation/sample_counters.hpp"
#include "constellation/star.hpp"

namespace constellation {

class SplitStrategy;

using NodeId = std::int32_t;
inline constexpr NodeId kNoNode = -1;

enum class NodeStatus : std::uint8_t {
  kUnexpanded,  // mixed (c_lo ≤ C < c_hi), children not built yet (a star, or a mixed leaf)
  kSafe,        // c_hi ≤ C, or inside a safe ancestor: every x in the region has f(x) ≤ C
  kUnsafe,      // c_lo > C: no x in the region is safe (dead)
  kSplit,       // mixed, split by stepReLU into two children
  kLeafSplit,   // mixed leaf, split by the hyperplane f = C into a safe and an unsafe part
  kDead,        // empty (no mass: an empty safe part), or every child dead
};
std::string_view to_string(NodeStatus s);
inline bool is_dead(NodeStatus s) { return s == NodeStatus::kUnsafe || s == NodeStatus::kDead; }

enum class NodeKind : std::uint8_t {
  kStar,        // a star of the network: the root, an interior star or a leaf (f affine)
  kSafePart,    // P ∩ {f ≤ C} of a split leaf (path character 's'); status kSafe
  kUnsafePart,  // P ∩ {f ≥ C} of a split leaf (path character 'u'); status kUnsafe
};
std::string_view to_string(NodeKind k);

struct Node {
  // --- structure
  NodeId parent = kNoNode;
  // kSplit: {active side '1', inactive side '0'}; kLeafSplit: {safe part 's', unsafe part 'u'}.
  // A side that is empty is no child (kNoNode). A safe star expanded for leaf enumeration also
  // has children (the walk never expands safe nodes).
  std::array<NodeId, 2> children = {kNoNode, kNoNode};
  char branch = 0;  // path character from the parent ('1', '0', 's', 'u'); 0 at the root
  NodeKind kind = NodeKind::kStar;
  NodeStatus status = NodeStatus::kUnexpanded;
  bool leaf = false;     // f is affine on the region (a leaf star or one of its parts)
  int depth = 0;         // number of branches from the root
  int split_layer = -1;  // kSplit: the layer and neuron (index within the layer) split here
  int split_neuron = -1;
  std::uint64_t key = 0;  // hash of the path: keys the node's random streams
  // --- geometry
  Polytope region;           // the node's input polytope (inside the root box)
  std::optional<Star> star;  // the star, kept while a kStar node is unexpanded
  std::string pattern;       // leaves: Star::pattern() (one char per hidden neuron), else empty
  // --- numbers (log masses are absolute: log N(region); relative ones subtract log N(I))
  MassEstimate mass;
  double cost_lower = -std::numeric_limits<double>::infinity();  // sound bounds of f on region
  double cost_upper = std::numeric_limits<double>::infinity();
  double log_weight = -std::numeric_limits<double>::infinity();        // log w(s), see top
  double log_safe_mass = -std::numeric_limits<double>::infinity();     // proven-safe frontier
  double log_known_unsafe = -std::numeric_limits<double>::infinity();  // proven-unsafe frontier
  std::shared_ptr<const WarmStart> warm;  // estimator set-up, reused by children and samplers
  // --- caches used by the walk
  std::shared_ptr<const LinearConstraints> constraints;  // region as l ≤ A x ≤ u (terminals)
  Eigen::VectorXd best_unsafe_draw;  // least-unsafe draw seen in this node (empty if none)
  double best_unsafe_cost = std::numeric_limits<double>::infinity();
  Eigen::MatrixXd draw_cache;  // spare iid draws from N truncated to the region (d × k)
  int draw_cache_next = 0;

  int num_children() const {
    return (children[0] != kNoNode ? 1 : 0) + (children[1] != kNoNode ? 1 : 0);
  }
  bool dead() const { return is_dead(status); }
};

struct ConstellationOptions {
  // Splitting strategy (split_strategy.hpp): "network-order", "widest-bound", "balanced-mass",
  // "balanced-halfspace".
  std::string split = "widest-bound";
  // Mass estimator (mass_estimator.hpp); empty: "exact-1d" for d = 1, "exact-2d" for d = 2,
  // "tilting" otherwise.
  std::string estimator;
  EstimatorOptions estimator_options;
  std::string bounder = "deeppoly";  // bounds.hpp
  std::string oracle = "auto";       // lp.hpp
  Tolerances tolerances;
  std::int64_t node_budget = 2'000'000;  // nodes in the arena, root included
  std::uint64_t seed = 0;
  std::uint64_t query_id = 0;
  int output = 0;  // which network output is the cost
  // Names the invalid field (and why); empty when valid. Checks names against the factories.
  std::string validate() const;
};

enum class ExpandStatus {
  kExpanded,     // the node changed: children built, or resolved in place (safe/unsafe/dead)
  kNothingToDo,  // the node is dead, already has children, or is a safe leaf
  kBudget,       // the node budget would be exceeded: nothing changed
  kFrozen,       // the tree is frozen: nothing changed
};
std::string_view to_string(ExpandStatus s);

struct ExpandResult {
  ExpandStatus status = ExpandStatus::kNothingToDo;
  // Some region became dead (unsafe child, unsafe part of a leaf, node resolved unsafe, all
  // children dead): its mass joined known_unsafe of every ancestor.
  bool found_dead = false;
  bool leaf_split = false;  // the node was a mixed leaf and was split by f = C
};

enum class RefineStatus {
  kDone,       // max_expansions reached, or nothing is left to refine
  kResolved,   // every non-dead frontier node is safe: weights are exact safe masses
  kBudget,     // the node budget stopped refinement
  kFrozen,     // the tree is frozen
  kTimeLimit,  // the deadline passed
};
std::string_view to_string(RefineStatus s);

struct RefineResult {
  RefineStatus status = RefineStatus::kDone;
  std::int64_t expansions = 0;
};

// P(policy action is safe) = N(I ∩ S)/N(I) ∈ [lower, upper] up to the mass estimator's error:
// lower = proven-safe frontier mass / N(I), upper = non-dead frontier mass / N(I) (= (N(I) −
// known unsafe)/N(I) for additive masses). Logs are unclamped; probabilities clamped to [0, 1].
struct SafeMassInterval {
  double lower = 0.0;
  double upper = 1.0;
  double log_lower = -std::numeric_limits<double>::infinity();
  double log_upper = 0.0;
  // Σ of the frontier masses' absolute errors / N(I) (their kinds as the estimator's).
  double estimator_error = 0.0;
  // The root's and the frontier's estimates whose error bar does not hold (MassEstimate::
  // reliability): estimator_error is trusted only when this is 0.
  std::int64_t unreliable_estimates = 0;
  std::string_view first_unreliable_reason{};  // the first such estimate's reason
};

struct ConstellationSummary {
  std::int64_t nodes = 0;       // arena size
  std::int64_t frontier = 0;    // nodes without children
  std::int64_t unexpanded = 0;  // frontier nodes still mixed
  std::int64_t safe = 0;        // frontier nodes proven safe (incl. safe parts)
  std::int64_t dead = 0;        // frontier nodes dead
  std::int64_t leaves = 0;      // star leaves (f affine) built so far
  std::int64_t leaf_splits = 0;
  int max_depth = 0;
  std::int64_t expansions = 0;  // successful expand() calls so far
  bool frozen = false;
  bool root_dead = false;
  bool resolved = false;       // no unexpanded node left
  double log_root_mass = 0.0;  // log N(I)
  SafeMassInterval interval;
  SampleCounters totals;          // work done by the tree so far (microseconds: time in expand())
  std::int64_t memory_bytes = 0;  // estimated heap + arena bytes (see the header comment)
};

// One leaf of the fully built tree (the `constellation leaves` subcommand).
struct LeafInfo {
  NodeId node = kNoNode;
  std::string pattern;       // one char per hidden neuron, network order: '1' active, '0' inactive
  double probability = 0.0;  // N(leaf)/N(I)
  double log_probability = -std::numeric_limits<double>::infinity();
  double error = 0.0;       // estimator error of N(leaf), relative to N(I)
  double cost_lower = 0.0;  // sound bounds of f on the leaf (LP over the affine f, widened)
  double cost_upper = 0.0;
};

struct LeafEnumeration {
  ExpandStatus status = ExpandStatus::kExpanded;  // kBudget: the budget stopped enumeration
  std::vector<LeafInfo> leaves;                   // in depth-first order ('1' side first)
  double probability_sum = 0.0;
  ConstellationSummary summary;
};

class Constellation {
 public:
  // `cost` is the network conditioned on the state (input size d = policy.dim()). Throws
  // InvalidInput on a dimension mismatch, a NaN limit, invalid options, or a box without mass.
  Constellation(std::shared_ptr<const Network> cost, Gaussian policy, Box box, double limit,
                ConstellationOptions options = {});
  Constellation(const Query& query, ConstellationOptions options = {});
  ~Constellation();
  Constellation(Constellation&&) noexcept;
  Constellation& operator=(Constellation&&) noexcept;

  // --- the query
  const Network& network() const { return *net_; }
  const std::shared_ptr<const Network>& network_ptr() const { return net_; }
  const Gaussian& policy() const { return policy_; }
  const Box& box() const { return box_; }
  double limit() const { return limit_; }
  int dim() const { return policy_.dim(); }
  const ConstellationOptions& options() const { return options_; }
  const MassEstimator& estimator() const { return *estimator_; }
  const Bounder& bounder() const { return *bounder_; }
  const SplitStrategy& split_strategy() const { return *strategy_; }

  // --- the tree
  static constexpr NodeId root() { return 0; }
  const Node& node(NodeId id) const { return nodes_[static_cast<std::size_t>(id)]; }
  std::int64_t size() const { return static_cast<std::int64_t>(nodes_.size()); }
  bool root_dead() const { return nodes_[0].dead(); }
  double log_root_mass() const { return nodes_[0].mass.log_probability; }
  // The path from the root ("" for the root), one character per branch.
  std::string path(NodeId id) const;
  // The node at `path`, kNoNode if it is not built.
  NodeId find(std::string_view path) const;
  // The deepest built node whose region contains x (x ∈ I; ties on shared faces go to the
  // first child). kNoNode if x is outside the root box by more than the tolerance.
  NodeId locate(const Eigen::Ref<const Eigen::VectorXd>& x) const;
  // Frontier nodes (no children) in depth-first order, dead ones included.
  std::vector<NodeId> frontier() const;
  // log(w(child)/w(parent)): the walk's probability of this branch with the current weights.
  double log_child_probability(NodeId child) const;
  // log(w(id)/w(root)): the probability of walking from the root to `id` (weights telescope).
  double log_path_probability(NodeId id) const;

  // --- growth
  // Expands a non-dead node without children: an unexpanded or safe star is split by stepReLU
  // (neurons chosen by the strategy; sign-stable ones are fixed in place, no branch); an
  // unexpanded leaf is split by f = C. Children get mass, bounds and status; deadness and the
  // aggregated masses propagate to the root. Counters, if given, are incremented.
  ExpandResult expand(NodeId id, SampleCounters* counters = nullptr);
  // Up to `max_expansions` expansions of unexpanded nodes, largest weight first (the order that
  // tightens the safe-mass interval fastest). A deadline (steady clock, microseconds since its
  // epoch) of 0 means none.
  RefineResult refine(std::int64_t max_expansions, SampleCounters* counters = nullptr,
                      std::int64_t deadline_us = 0);
  // Expands until no unexpanded node is left (the `exact` mode): weights are then the safe
  // masses of the nodes, up to the estimator's error. kBudget if the budget stops it.
  RefineResult resolve(SampleCounters* counters = nullptr, std::int64_t deadline_us = 0);
  // No further expansion after freeze() (expand() returns kFrozen). Used to study the law of a
  // partly built walk: it is then the fixed-weight walk of the frozen tree (walk_sampler.hpp).
  void freeze() { frozen_ = true; }
  bool frozen() const { return frozen_; }
  std::int64_t expansions() const { return expansions_; }

  // --- numbers
  SafeMassInterval safe_mass_interval() const;
  ConstellationSummary summary() const;
  // Builds every leaf by expanding every node, safe ones included, and lists them (with limit
  // +∞ these are the leaves of the tree without a cost limit). Stops at the node budget.
  LeafEnumeration enumerate_leaves();

  // --- services used by the samplers
  // f(x) (the cost output), evaluated on the network.
  double evaluate(const Eigen::Ref<const Eigen::VectorXd>& x) const;
  // The node's region as two-sided constraints (cached on the node).
  const LinearConstraints& constraints(NodeId id);
  // A stream for randomness tied to this node (estimator calls): (seed, query, node key).
  RandomStream node_stream(NodeId id, StreamPurpose purpose) const;
  // Remembers an unsafe draw (cost > C) if it is the least unsafe seen in the node or tree.
  void record_unsafe_draw(NodeId id, const Eigen::Ref<const Eigen::VectorXd>& x, double cost);
  // The least-unsafe draw recorded anywhere in the tree (kNoNode if none).
  NodeId best_unsafe_node() const { return best_unsafe_node_; }
  // Mutable node access for the samplers' caches (draw_cache). Callers must not change
  // anything that enters the tree's law (weights, masses, bounds, structure).
  Node& mutable_node(NodeId id) { return nodes_[static_cast<std::size_t>(id)]; }
  // Test seam, for verify/mutation.cpp only: full write access to a node so that the
  // verification study can break the tree's law on purpose (a scaled child weight, an ignored
  // safe part, …) and show that its statistics catch it. Never call it from a sampler.
  Node& node_for_mutation_testing(NodeId id) { return nodes_[static_cast<std::size_t>(id)]; }
  // Microseconds on the steady clock (the deadlines' clock).
  static std::int64_t now_us();

 private:
  NodeId add_node(Node n);
  void init_root();
  void evaluate_star_node(NodeId id, const Star& star, const WarmStart* parent_warm,
                          bool inherit_safe, SampleCounters& c);
  void classify_leaf(NodeId id, SampleCounters& c);
  MassEstimate estimate_mass(NodeId id, const Polytope& P, const WarmStart* warm,
                             std::shared_ptr<const WarmStart>* setup, SampleCounters& c) const;
  void set_frontier_numbers(Node& n) const;
  void propagate(NodeId from);
  ExpandResult expand_star(NodeId id, SampleCounters& c);
  void add_split_children(NodeId id, StepReluResult& r, int layer, int j, bool safe,
                          SampleCounters& c, ExpandResult& result);
  ExpandResult split_leaf(NodeId id, SampleCounters& c);

  std::shared_ptr<const Network> net_;
  Gaussian policy_;
  Box box_;
  double limit_ = 0.0;
  ConstellationOptions options_;
  std::unique_ptr<MassEstimator> estimator_;
  std::unique_ptr<Bounder> bounder_;
  std::unique_ptr<LinearOracle> oracle_;
  std::unique_ptr<SplitStrategy> strategy_;
  std::vector<Node> nodes_;
  bool frozen_ = false;
  std::int64_t expansions_ = 0;
  SampleCounters totals_;
  NodeId best_unsafe_node_ = kNoNode;
};

// The leaves of the tree of (cost, policy, box) without a cost limit (limit +∞): every leaf
// with its activation pattern, probability N(leaf)/N(I) (summing to 1 up to the estimator's
// error) and cost bounds. Options as for a Constellation.
LeafEnumeration enumerate_leaves(std::shared_ptr<const Network> cost, const Gaussian& policy,
                                 const Box& box, const ConstellationOptions& options = {});

}  // namespace constellation
