// Full enumeration of the activation regions of a ReLU network over a box, without Gaussian
// masses: the star-set tree of docs/design.md §1 and §5 built to its leaves, each leaf a
// non-empty activation region on which the network is affine (the "exact" reachability mode of
// star-set verifiers: Tran et al. FM 2019; Bak, nnenum, CAV 2020 / VNN-COMP 2021).
//
// Algorithm (enumerate.cpp). The box is mapped affinely to [−1, 1]^d (folded into the first
// layer) so that the LPs are well scaled. A star (star.hpp) at hidden layer k decides each of
// its open neurons z_j = m_j·x + v_j, cheapest test first:
//   1. interval arithmetic over the star's box, which is tightened after every split by
//      propagating the star's rows (a row a·x ≤ β bounds each x_i given the others' bounds):
//      z_j ≥ −slack on the box fixes j active, z_j ≤ slack inactive (no LP);
//   2. witness points of P (LP optimisers found on the way, the box centre at the root): one
//      witness with z_j > slack and one with z_j < −slack prove both sides non-empty (no LP);
//   2b. if witnesses show one side only, the Lagrangian bound of each single row of P with the
//      box (max over λ ≥ 0 of min_box (±m_j + λa)·x ± v_j − λβ, exact at a breakpoint) may
//      prove the other side empty (no LP);
//   3. otherwise one LP for the side no witness covers (min or max of z_j over P): a value
//      beyond the slab proves the side non-empty and its optimiser becomes a witness, else j
//      is fixed to the other side.
// slack = tol.empty_radius·‖m_j‖ is the sliver rule of step_relu (star.hpp): a side lying in a
// slab of width empty_radius along z_j = 0 is treated as empty. When every open neuron of the
// layer is decided the stable ones are fixed; if some neuron is unstable the star splits on
// the first one (both children carry their half-space row and the witnesses on their side),
// else it advances through the next dense layer. A star at the output layer is a region.
//
// LPs run on one GLPK problem per depth-first task (LpStack, lp.hpp), brought to a star's
// polytope only when the star needs an LP (LpStack::sync keeps the common prefix of rows: a
// child is its parent plus one row, so descending pushes rows and backtracking pops them), and
// each solve warm-starts from the previous basis. Parallelism: the tree is first expanded breadth-first (one
// thread) until `frontier` stars are waiting; those stars are the tasks, run depth-first under
// OpenMP with dynamic scheduling. Each task starts from a fresh LP, so every count (regions,
// LPs, splits, per layer) is independent of the number of threads.
//
// Example:
//   EnumerateOptions o;
//   o.threads = 2;
//   EnumerateResult r = enumerate_regions(net, box, o);   // r.regions, r.lp_calls, r.seconds
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "constellation/network.hpp"
#include "constellation/polytope.hpp"

namespace constellation {

struct EnumerateOptions {
  // OpenMP threads; 0: omp_get_max_threads(). Counts do not depend on it (see above).
  int threads = 0;
  // Stars expanded breadth-first before the depth-first tasks start (the number of tasks, up
  // to the tree's size); part of the algorithm, so it changes LP counts, not regions.
  int frontier = 256;
  // Witness points kept per star (the oldest is dropped beyond it); ≥ 1.
  int max_witnesses = 16;
  // Tighten the star's box by propagating its rows after each split (step 1 above).
  bool tighten_box = true;
  // Before an LP, try the Lagrangian bound of each single row of P with the box (step 2b).
  bool row_bounds = true;
  // Stop after this many regions (status kBudget; counts then depend on scheduling); 0: none.
  long max_regions = 0;
  // Record every region's activation pattern (Star::pattern(): '1' active, '0' inactive per
  // hidden neuron in network order), sorted, in EnumerateResult::patterns. Costs memory.
  bool collect_patterns = false;
  // empty_radius: the sliver rule, in the units of [−1, 1]^d (the box scaled to half-width 1).
  Tolerances tol;

  // Throws InvalidInput naming the invalid field.
  void validate() const;
};

enum class EnumerateStatus {
  kComplete,  // every region of the box was enumerated
  kBudget,    // max_regions was reached first
};
std::string_view to_string(EnumerateStatus s);

// Counts of one hidden layer k.
struct EnumerateLayerCounts {
  long stars = 0;             // stars that fixed every neuron of layer k (activation patterns
                              // of layers 0..k that are non-empty in the box)
  long splits = 0;            // splits on a neuron of layer k
  long lp_calls = 0;          // LPs solved for neurons of layer k
  long fixed_by_box = 0;      // neuron decisions settled by interval arithmetic on the box
  long fixed_by_rows = 0;     // neurons proved stable by a single-row Lagrangian bound
  long fixed_by_lp = 0;       // neurons proved stable by an LP
  long split_by_witness = 0;  // neurons proved unstable by witnesses alone
};

struct EnumerateResult {
  EnumerateStatus status = EnumerateStatus::kComplete;
  long regions = 0;      // non-empty activation regions (leaves)
  long lp_calls = 0;     // LPs solved (one per min or max)
  long splits = 0;       // stars split in two
  long lp_failures = 0;  // LPs that returned an error or "infeasible" on a set with a witness:
                         // the neuron was then split without proof (0 in a clean run)
  long simplex_iterations = 0;
  int tasks = 0;  // depth-first tasks after the breadth-first frontier
  // Regions of the largest task: with T threads the wall time is at least about
  // max(total / T, largest task) of the work, so regions / largest_task_regions bounds the
  // speed-up that threads can give on this tree.
  long largest_task_regions = 0;
  int threads = 0;       // threads used
  double seconds = 0.0;  // wall time of the whole call
  // Processor time of the whole process during the call, all threads (std::clock): on a
  // shared machine a one-thread run's wall time is this plus the time spent waiting for a core.
  double cpu_seconds = 0.0;
  std::vector<EnumerateLayerCounts> layers;  // one per hidden layer
  std::vector<std::string> patterns;         // with collect_patterns, sorted
};

// Enumerates the activation regions of `net` over `box` (raw input units of the network).
// Throws InvalidInput when box.dim() differs from the network's input size or the options are
// invalid.
EnumerateResult enumerate_regions(const Network& net, const Box& box,
                                  const EnumerateOptions& options = {});

}  // namespace constellation
