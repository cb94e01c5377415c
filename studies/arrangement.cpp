#include "constellation/studies/arrangement.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace constellation::studies {
namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

double log10_binomial(int n, int k) {
  if (k < 0 || k > n) return -kInf;
  return (std::lgamma(n + 1.0) - std::lgamma(k + 1.0) - std::lgamma(n - k + 1.0)) / std::log(10.0);
}

double log10_binomial_prefix(int n, int k) {
  double mx = -kInf;
  std::vector<double> terms;
  for (int j = 0; j <= std::min(n, k); ++j) {
    terms.push_back(log10_binomial(n, j));
    mx = std::max(mx, terms.back());
  }
  double s = 0.0;
  for (double t : terms) s += std::pow(10.0, t - mx);
  return mx + std::log10(s);
}

double binomial_prefix(int n, int k) {
  double sum = 0.0, c = 1.0;  // c = C(n, j)
  for (int j = 0; j <= std::min(n, k); ++j) {
    sum += c;
    c = c * (n - j) / (j + 1);
  }
  return sum;
}

double log10_arrangement_bound(int d, int depth, int width) {
  double total = 0.0;
  int k = d;
  for (int l = 0; l < depth; ++l) {
    total += log10_binomial_prefix(width, k);
    k = std::min(k, width);
  }
  return total;
}

double arrangement_bound(int d, int depth, int width) {
  double total = 1.0;
  int k = d;
  for (int l = 0; l < depth; ++l) {
    total *= binomial_prefix(width, k);
    k = std::min(k, width);
  }
  return total;
}

double log10_pow2(double e) { return e * std::log10(2.0); }

double log10_bound_time(int n, double t_dp, double t_sc) {
  return log10_pow2(n - 1) + std::log10(2.0 * t_dp + t_sc);
}

json pow10_json(double log10_value) {
  return log10_value < 300.0 ? json_number(std::pow(10.0, log10_value)) : json(nullptr);
}

json exact_count_json(double value) {
  return value < 9007199254740992.0 ? json(static_cast<std::int64_t>(value)) : json(nullptr);
}

}  // namespace constellation::studies
