#include "constellation/adaptive_quadrature.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <boost/math/quadrature/gauss.hpp>
#include <boost/math/quadrature/gauss_kronrod.hpp>
#include <cmath>
#include <limits>
#include <queue>
#include <vector>

#include "constellation/error.hpp"

namespace constellation {

std::string QuadratureOptions::validate() const {
  if (!(absolute_tolerance >= 0.0) || !std::isfinite(absolute_tolerance))
    return fmt::format("absolute_tolerance must be finite and ≥ 0, got {}", absolute_tolerance);
  if (!(relative_tolerance >= 0.0) || !std::isfinite(relative_tolerance))
    return fmt::format("relative_tolerance must be finite and ≥ 0, got {}", relative_tolerance);
  if (max_intervals < 1) return fmt::format("max_intervals must be ≥ 1, got {}", max_intervals);
  return {};
}

QuadratureResult gauss_kronrod_21(const std::function<double(double)>& f, double a, double b) {
  // Boost's tables: Kronrod abscissae x_0 = 0 < x_1 < … < x_10 on [0, 1] with weights, the
  // odd-indexed ones being the 10-point Gauss nodes (gauss<double, 10>'s weights in order).
  using Kronrod = boost::math::quadrature::gauss_kronrod<double, 21>;
  using Gauss = boost::math::quadrature::gauss<double, 10>;
  const auto& x = Kronrod::abscissa();
  const auto& wk = Kronrod::weights();
  const auto& wg = Gauss::weights();
  const double mid = 0.5 * (a + b), half = 0.5 * (b - a);
  const double f0 = f(mid);
  double kronrod = f0 * wk[0], gauss = 0.0, l1 = std::abs(f0) * wk[0];
  for (std::size_t i = 1; i < x.size(); ++i) {
    const double fp = f(mid + half * x[i]), fm = f(mid - half * x[i]);
    kronrod += (fp + fm) * wk[i];
    l1 += (std::abs(fp) + std::abs(fm)) * wk[i];
    if (i % 2 == 1) gauss += (fp + fm) * wg[i / 2];
  }
  QuadratureResult r;
  r.value = kronrod * half;
  r.l1 = l1 * std::abs(half);
  r.error = std::max(std::abs((kronrod - gauss) * half),
                     50.0 * std::numeric_limits<double>::epsilon() * r.l1);
  r.evaluations = 21;
  r.intervals = 1;
  return r;
}

QuadratureResult integrate_adaptive(const std::function<double(double)>& f,
                                    std::span<const double> breaks,
                                    const QuadratureOptions& options) {
  if (const std::string why = options.validate(); !why.empty())
    throw InvalidInput("integrate_adaptive: " + why);
  if (breaks.size() < 2)
    throw InvalidInput(
        fmt::format("integrate_adaptive: need at least two break points, got {}", breaks.size()));
  for (std::size_t i = 0; i < breaks.size(); ++i) {
    if (!std::isfinite(breaks[i]))
      throw InvalidInput(fmt::format("integrate_adaptive: break {} is {}", i, breaks[i]));
    if (i > 0 && breaks[i] < breaks[i - 1])
      throw InvalidInput(fmt::format("integrate_adaptive: breaks not sorted at {} ({} < {})", i,
                                     breaks[i], breaks[i - 1]));
  }
  struct Piece {
    double a, b;
    QuadratureResult rule;
    bool operator<(const Piece& o) const { return rule.error < o.rule.error; }
  };
  std::priority_queue<Piece> heap;
  QuadratureResult total;
  total.intervals = 0;
  auto add = [&](double a, double b) {
    Piece p{a, b, gauss_kronrod_21(f, a, b)};
    total.value += p.rule.value;
    total.error += p.rule.error;
    total.l1 += p.rule.l1;
    total.evaluations += p.rule.evaluations;
    ++total.intervals;
    heap.push(p);
  };
  for (std::size_t i = 0; i + 1 < breaks.size(); ++i)
    if (breaks[i + 1] > breaks[i]) add(breaks[i], breaks[i + 1]);
  auto met = [&] {
    return total.error <=
           std::max(options.absolute_tolerance, options.relative_tolerance * std::abs(total.value));
  };
  while (!heap.empty() && !met()) {
    if (total.intervals >= options.max_intervals) {
      total.status = QuadratureStatus::kIntervalLimit;
      break;
    }
    const Piece worst = heap.top();
    const double mid = 0.5 * (worst.a + worst.b);
    if (!(mid > worst.a && mid < worst.b)) {
      // Cannot be bisected in double: its error is rounding; keep it and stop refining it
      // (it stays counted in the total, so the stop is reported as the budget's).
      total.status = QuadratureStatus::kIntervalLimit;
      break;
    }
    heap.pop();
    total.value -= worst.rule.value;
    total.error -= worst.rule.error;
    total.l1 -= worst.rule.l1;
    --total.intervals;
    add(worst.a, mid);
    add(mid, worst.b);
  }
  // The running sums picked up rounding from the subtractions: recompute them exactly.
  double value = 0.0, error = 0.0, l1 = 0.0;
  for (; !heap.empty(); heap.pop()) {
    value += heap.top().rule.value;
    error += heap.top().rule.error;
    l1 += heap.top().rule.l1;
  }
  total.value = value;
  total.error = error;
  total.l1 = l1;
  if (total.status == QuadratureStatus::kConverged && !met())
    total.status = QuadratureStatus::kIntervalLimit;
  return total;
}

QuadratureResult integrate_adaptive(const std::function<double(double)>& f, double a, double b,
                                    const QuadratureOptions& options) {
  const double breaks[2] = {a, b};
  return integrate_adaptive(f, std::span<const double>(breaks, 2), options);
}

}  // namespace constellation
