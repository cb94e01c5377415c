#include "constellation/linear_safety_layer.hpp"

#include <fmt/format.h>

#include <Eigen/QR>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <vector>

#include "constellation/error.hpp"

namespace constellation {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

double max_violation(const LinearCostModel& m, const Eigen::VectorXd& x) {
  if (m.constraints() == 0) return 0.0;
  return std::max(0.0, (m.predict(x) - m.limit).maxCoeff());
}

// Violation tolerance for constraint i at x: relative to the size of its terms.
double violation_tolerance(const LinearCostModel& m, int i, const Eigen::VectorXd& x) {
  const double scale =
      std::abs(m.c[i]) + std::abs(m.limit[i]) + m.G.row(i).cwiseAbs().dot(x.cwiseAbs()) + 1e-300;
  return 64.0 * std::numeric_limits<double>::epsilon() * scale;
}

}  // namespace

void LinearCostModel::validate(const std::string& where) const {
  if (G.rows() != c.size() || limit.size() != c.size())
    throw InvalidInput(fmt::format("{}: G has {} rows, c has {} entries, limit has {}", where,
                                   G.rows(), c.size(), limit.size()));
  if (G.cols() == 0) throw InvalidInput(fmt::format("{}: G has no columns", where));
  for (Eigen::Index i = 0; i < G.rows(); ++i) {
    if (!std::isfinite(c[i])) throw InvalidInput(fmt::format("{}: c[{}] is not finite", where, i));
    if (!std::isfinite(limit[i]))
      throw InvalidInput(fmt::format("{}: limit[{}] is not finite", where, i));
    for (Eigen::Index j = 0; j < G.cols(); ++j)
      if (!std::isfinite(G(i, j)))
        throw InvalidInput(fmt::format("{}: g[{}][{}] is not finite", where, i, j));
  }
}

std::string_view to_string(LinearModelSource s) {
  switch (s) {
    case LinearModelSource::kNetwork:
      return "network";
    case LinearModelSource::kTangentAtMean:
      return "tangent-at-mean";
  }
  return "unknown";
}

std::string_view to_string(ProjectionMethod m) {
  switch (m) {
    case ProjectionMethod::kLargestMultiplier:
      return "largest-multiplier";
    case ProjectionMethod::kQp:
      return "qp";
  }
  return "unknown";
}

ProjectionMethod projection_method_from_string(std::string_view name, const std::string& option) {
  if (name == "largest-multiplier") return ProjectionMethod::kLargestMultiplier;
  if (name == "qp") return ProjectionMethod::kQp;
  throw InvalidInput(fmt::format(
      "{}: unknown projection method '{}' (known: largest-multiplier, qp)", option, name));
}

std::string_view to_string(ProjectionStatus s) {
  switch (s) {
    case ProjectionStatus::kOk:
      return "ok";
    case ProjectionStatus::kInfeasible:
      return "infeasible";
  }
  return "unknown";
}

LinearCostModel network_cost_model(const Network& linear_net,
                                   const Eigen::Ref<const Eigen::VectorXd>& state, double limit) {
  const Eigen::VectorXd out = linear_net.forward(state);
  const int d = static_cast<int>(out.size()) - 1;
  if (d < 1)
    throw InvalidInput(fmt::format("linear_network: has {} outputs, needs d + 1 >= 2", out.size()));
  LinearCostModel m;
  m.G = out.tail(d).transpose();
  m.c = out.head(1);
  m.limit = Eigen::VectorXd::Constant(1, limit);
  m.validate("linear_network output");
  return m;
}

LinearCostModel tangent_cost_model(const Network& cost,
                                   const Eigen::Ref<const Eigen::VectorXd>& point, double limit,
                                   int output) {
  if (point.size() != cost.input_size())
    throw InvalidInput(fmt::format("tangent: point has size {}, the cost network takes {} inputs",
                                   point.size(), cost.input_size()));
  if (output < 0 || output >= cost.output_size())
    throw InvalidInput(fmt::format("tangent: output {} out of range (the network has {})", output,
                                   cost.output_size()));
  // Forward pass carrying the Jacobian: on the activation region of `point`, every ReLU is the
  // identity or zero, so f is the affine map J x + (f(point) − J point) there (docs/design.md §1
  // leaf).
  Eigen::VectorXd h = point;
  Eigen::MatrixXd J = Eigen::MatrixXd::Identity(point.size(), point.size());
  for (int k = 0; k < cost.num_layers(); ++k) {
    const DenseLayer& L = cost.layer(k);
    Eigen::VectorXd z = L.weights * h + L.biases;
    J = (L.weights * J).eval();
    if (k + 1 < cost.num_layers()) {
      for (Eigen::Index i = 0; i < z.size(); ++i)
        if (!(z[i] > 0.0)) {
          z[i] = 0.0;
          J.row(i).setZero();
        }
    }
    h = std::move(z);
  }
  LinearCostModel m;
  m.G = J.row(output);
  m.c = Eigen::VectorXd::Constant(1, h[output] - J.row(output).dot(point));
  m.limit = Eigen::VectorXd::Constant(1, limit);
  m.validate("tangent model");
  return m;
}

Projection project_single(const Eigen::Ref<const Eigen::VectorXd>& a,
                          const Eigen::Ref<const Eigen::VectorXd>& g, double c, double limit) {
  assert(a.size() == g.size());
  Projection p;
  p.multipliers = Eigen::VectorXd::Zero(1);
  const double excess = g.dot(a) + c - limit;
  const double gg = g.squaredNorm();
  if (excess <= 0.0) {
    p.action = a;
    return p;
  }
  if (!(gg > 0.0)) {
    // A violated constraint with zero gradient: no action change can satisfy it.
    p.status = ProjectionStatus::kInfeasible;
    p.action = a;
    p.max_violation = excess;
    return p;
  }
  // Dalal et al. Proposition 1 (k = 1): λ* = (gᵀa + c − C)⁺ / gᵀg, a* = a − λ* g.
  const double lambda = excess / gg;
  p.multipliers[0] = lambda;
  p.active_constraint = 0;
  p.action = a - lambda * g;
  p.max_violation = std::max(0.0, g.dot(p.action) + c - limit);
  return p;
}

Projection project_largest_multiplier(const LinearCostModel& model,
                                      const Eigen::Ref<const Eigen::VectorXd>& a) {
  assert(model.dim() == a.size());
  const int k = model.constraints();
  Projection p;
  p.multipliers = Eigen::VectorXd::Zero(k);
  p.action = a;
  // λ_i* = [(g_iᵀa + c_i − C_i) / g_iᵀg_i]⁺ for every i; keep the largest (Proposition 1).
  double best = 0.0;
  for (int i = 0; i < k; ++i) {
    const double excess = model.G.row(i).dot(a) + model.c[i] - model.limit[i];
    if (excess <= 0.0) continue;
    const double gg = model.G.row(i).squaredNorm();
    if (!(gg > 0.0)) {
      p.status = ProjectionStatus::kInfeasible;
      continue;
    }
    const double lambda = excess / gg;
    if (lambda > best) {
      best = lambda;
      p.active_constraint = i;
    }
  }
  if (p.active_constraint >= 0) {
    p.multipliers[p.active_constraint] = best;
    p.action = a - best * model.G.row(p.active_constraint).transpose();
  }
  p.max_violation = max_violation(model, p.action);
  return p;
}

Projection project_qp(const LinearCostModel& model, const Eigen::Ref<const Eigen::VectorXd>& a) {
  const int k = model.constraints();
  const int d = model.dim();
  assert(a.size() == d);
  // Constraints n_jᵀx ≤ b_j with n_j = g_j, b_j = C_j − c_j. Lagrangian ½‖x − a‖² + uᵀ(N x − b):
  // x = a − Nᵀu at every iterate (dual feasibility), u ≥ 0 on the active set.
  const Eigen::VectorXd b = model.limit - model.c;
  Projection p;
  p.multipliers = Eigen::VectorXd::Zero(k);
  Eigen::VectorXd x = a;
  std::vector<int> active;
  std::vector<double> u;
  std::vector<char> is_active(static_cast<std::size_t>(k), 0);
  const double eps = std::numeric_limits<double>::epsilon();
  // Each add strictly increases the dual objective, so no active set repeats; the bound below
  // is far above what a non-degenerate problem needs and only guards against rounding loops.
  const int max_iterations = 20 * (k + d) + 100;

  auto finish = [&](ProjectionStatus status) {
    for (std::size_t i = 0; i < active.size(); ++i) p.multipliers[active[i]] = std::max(0.0, u[i]);
    p.status = status;
    p.action = status == ProjectionStatus::kOk ? x : Eigen::VectorXd(a);
    p.max_violation = max_violation(model, p.action);
    return p;
  };

  while (p.iterations < max_iterations) {
    // Step 1: the most violated inactive constraint (violation per unit gradient norm).
    int q = -1;
    double worst = 0.0;
    for (int j = 0; j < k; ++j) {
      if (is_active[j]) continue;
      const double s = model.G.row(j).dot(x) - b[j];
      if (s <= violation_tolerance(model, j, x)) continue;
      const double norm = model.G.row(j).norm();
      if (!(norm > 0.0)) return finish(ProjectionStatus::kInfeasible);
      if (s / norm > worst) {
        worst = s / norm;
        q = j;
      }
    }
    if (q < 0) return finish(ProjectionStatus::kOk);
    const Eigen::VectorXd nq = model.G.row(q).transpose();
    double uq = 0.0;
    // Step 2: move along the step directions until q is satisfied (full step) or an active
    // multiplier reaches zero (partial step: drop that constraint and repeat).
    while (true) {
      ++p.iterations;
      if (p.iterations > max_iterations) return finish(ProjectionStatus::kInfeasible);
      const int na = static_cast<int>(active.size());
      Eigen::VectorXd r(na);
      Eigen::VectorXd z = nq;
      if (na > 0) {
        Eigen::MatrixXd N(d, na);
        for (int i = 0; i < na; ++i) N.col(i) = model.G.row(active[i]).transpose();
        // N has full column rank (a constraint joins only when z ≠ 0, i.e. independent).
        r = N.colPivHouseholderQr().solve(nq);
        z = nq - N * r;
      }
      // Partial (dual) step length: the first active multiplier to reach zero.
      double t1 = kInf;
      int drop = -1;
      for (int i = 0; i < na; ++i)
        if (r[i] > eps * (1.0 + std::abs(u[i]))) {
          const double t = u[i] / r[i];
          if (t < t1) {
            t1 = t;
            drop = i;
          }
        }
      // Full (primal) step length: the step that makes constraint q tight.
      const double zz = z.dot(nq);
      const double s = nq.dot(x) - b[q];
      const double t2 = zz > 1e3 * eps * nq.squaredNorm() ? s / zz : kInf;
      const double t = std::min(t1, t2);
      if (t == kInf) return finish(ProjectionStatus::kInfeasible);  // q is inconsistent
      for (int i = 0; i < na; ++i) u[i] -= t * r[i];
      uq += t;
      if (t2 < kInf) x -= t * z;
      if (t2 <= t1) {
        active.push_back(q);
        u.push_back(uq);
        is_active[q] = 1;
        break;
      }
      is_active[active[drop]] = 0;
      active.erase(active.begin() + drop);
      u.erase(u.begin() + drop);
    }
  }
  return finish(ProjectionStatus::kInfeasible);
}

Projection project(const LinearCostModel& model, const Eigen::Ref<const Eigen::VectorXd>& a,
                   ProjectionMethod method) {
  if (a.size() != model.dim())
    throw InvalidInput(fmt::format("projection: action has size {}, the model has {} actions",
                                   a.size(), model.dim()));
  if (method == ProjectionMethod::kQp) return project_qp(model, a);
  if (model.constraints() == 1)
    return project_single(a, model.G.row(0).transpose(), model.c[0], model.limit[0]);
  return project_largest_multiplier(model, a);
}

}  // namespace constellation
