// The linear safety layer of Dalal et al. (2018), "Safe exploration in continuous action
// spaces" (arXiv:1801.08757): the baseline the seed paper compares against (docs/design.md §3.4).
//
// Cost model. Constraint i is modelled as linear in the action, c_i(s) + g_i(s)ᵀa ≤ C_i, with
// (c, g) given by a network of the state (the query's "linear_network", d + 1 outputs
// (c, g_1..g_d)), or, without one, by the tangent of the cost network at the policy mean: the
// affine map of the activation region that contains μ (on that region f(a) = gᵀa + c exactly).
// The seed paper §4 uses the absolute form c(s) + gᵀa rather than Dalal's additive update.
//
// Projection. The safety layer maps a proposed action a to
//   a* = argmin_x ½‖x − a‖²  s.t.  c_i + g_iᵀx ≤ C_i  (i = 1..k).
// For one constraint the solution is closed form (Dalal et al. §4, Proposition 1 with k = 1):
//   λ* = max(0, (gᵀa + c − C) / gᵀg),  a* = a − λ* g.
// For several constraints, Dalal et al.'s Proposition 1 assumes at most one is active and takes
// the largest multiplier, i* = argmax_i λ_i*, a* = a − λ_{i*} g_{i*}; this can violate another
// constraint, which is reported, not hidden. The exact alternative solves the QP by the dual
// active-set method of Goldfarb & Idnani (Math. Prog. 27, 1983), specialised to the identity
// Hessian: it starts from the unconstrained minimum a, adds the most violated constraint, and
// drops constraints whose multiplier would turn negative; finite in exact arithmetic.
//
// Example:
//   LinearCostModel m = tangent_cost_model(*query.cost, query.policy.mean(), query.limit);
//   Projection p = project(m, draw, ProjectionMethod::kLargestMultiplier);
//   double predicted = m.predict(p.action)[0];  // ≤ C when p.status == kOk
#pragma once

#include <Eigen/Core>
#include <string>
#include <string_view>

#include "constellation/network.hpp"

namespace constellation {

// k linear constraints c_i + g_iᵀ a ≤ limit_i on actions in R^d.
struct LinearCostModel {
  Eigen::MatrixXd G;      // k × d, row i is g_iᵀ
  Eigen::VectorXd c;      // k
  Eigen::VectorXd limit;  // k

  int constraints() const { return static_cast<int>(c.size()); }
  int dim() const { return static_cast<int>(G.cols()); }
  // The model's predicted costs c + G a (k entries).
  Eigen::VectorXd predict(const Eigen::Ref<const Eigen::VectorXd>& a) const { return c + G * a; }
  // Throws InvalidInput (prefixed by `where`) on shape mismatch or a non-finite entry.
  void validate(const std::string& where = "linear model") const;
};

// Where the model of a query came from (reported as "linear_model" in the CLI output).
enum class LinearModelSource {
  kNetwork,        // the query's linear_network evaluated at the state
  kTangentAtMean,  // the cost network's affine map on the activation region containing μ
};
std::string_view to_string(LinearModelSource s);  // "network", "tangent-at-mean"

// (c, g) = linear_net(state), one constraint with limit C. linear_net has d + 1 outputs.
LinearCostModel network_cost_model(const Network& linear_net,
                                   const Eigen::Ref<const Eigen::VectorXd>& state, double limit);
// The tangent of output `output` of `cost` (a function of the action) at `point`: the gradient
// and value of the affine piece whose activation pattern is that of `point` (a neuron counts as
// active when its pre-activation is > 0, the convention of Network::activation_pattern).
LinearCostModel tangent_cost_model(const Network& cost,
                                   const Eigen::Ref<const Eigen::VectorXd>& point, double limit,
                                   int output = 0);

enum class ProjectionMethod {
  kLargestMultiplier,  // Dalal et al. Proposition 1 (closed form; exact for k = 1)
  kQp,                 // exact QP projection (Goldfarb–Idnani dual active set)
};
std::string_view to_string(ProjectionMethod m);  // "largest-multiplier", "qp"
// Throws InvalidInput naming the option and the known names.
ProjectionMethod projection_method_from_string(std::string_view name,
                                               const std::string& option = "projection");

enum class ProjectionStatus {
  kOk,          // `action` satisfies every constraint of the model (up to rounding), or, for
                // the largest-multiplier rule, the chosen constraint (see `max_violation`)
  kInfeasible,  // QP: the constraints have no common solution; a zero-gradient constraint that
                // is violated (no projection can satisfy it). `action` is the input draw.
};
std::string_view to_string(ProjectionStatus s);

struct Projection {
  ProjectionStatus status = ProjectionStatus::kOk;
  Eigen::VectorXd action;       // a*
  Eigen::VectorXd multipliers;  // λ_i ≥ 0, a* = a − Gᵀλ
  int active_constraint = -1;   // largest-multiplier rule: i* (−1 when no constraint binds)
  int iterations = 0;           // QP: active-set changes
  // max_i (c_i + g_iᵀa* − limit_i)⁺ under the model: > 0 only when the largest-multiplier
  // rule's one-active-constraint assumption fails (or the QP is infeasible).
  double max_violation = 0.0;
  bool projected() const { return multipliers.size() > 0 && multipliers.maxCoeff() > 0.0; }
};

// Closed form for one constraint c + gᵀx ≤ limit.
Projection project_single(const Eigen::Ref<const Eigen::VectorXd>& a,
                          const Eigen::Ref<const Eigen::VectorXd>& g, double c, double limit);
// Dalal et al. Proposition 1: the constraint with the largest multiplier.
Projection project_largest_multiplier(const LinearCostModel& model,
                                      const Eigen::Ref<const Eigen::VectorXd>& a);
// Exact Euclidean projection onto {x : c + G x ≤ limit}.
Projection project_qp(const LinearCostModel& model, const Eigen::Ref<const Eigen::VectorXd>& a);
Projection project(const LinearCostModel& model, const Eigen::Ref<const Eigen::VectorXd>& a,
                   ProjectionMethod method);

}  // namespace constellation
