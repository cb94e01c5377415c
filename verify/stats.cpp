#include "constellation/verify/stats.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <boost/math/distributions/binomial.hpp>
#include <boost/math/special_functions/gamma.hpp>
#include <cassert>
#include <cmath>
#include <numbers>
#include <numeric>

namespace constellation::verify::stats {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
__extension__ using Uint128 = unsigned __int128;

double clamp01(double p) {
  if (std::isnan(p)) return 1.0;  // an undefined p-value never rejects
  return std::min(1.0, std::max(0.0, p));
}

}  // namespace

double chi_square_sf(double x, double dof) {
  assert(dof > 0.0);
  if (!(x > 0.0)) return 1.0;
  if (std::isinf(x)) return 0.0;
  return boost::math::gamma_q(0.5 * dof, 0.5 * x);
}

double normal_two_sided_p(double z) {
  if (std::isnan(z)) return 1.0;
  return std::erfc(std::abs(z) / std::numbers::sqrt2);
}

// ── chi-square ──────────────────────────────────────────────────────────────────────────────

namespace {

struct Cell {
  double observed = 0.0;
  double expected = 0.0;
  double variance = 0.0;  // of O − E under the null
};

// Pools cells with expected < min_expected (Cochran), then merges a still-small pool into the
// smallest remaining cell. Returns the cells and how many input cells were pooled.
std::vector<Cell> pool_cells(const std::vector<Cell>& cells, double min_expected, int& pooled) {
  std::vector<Cell> out;
  Cell pool;
  pooled = 0;
  for (const Cell& c : cells) {
    if (c.expected < min_expected) {
      pool.observed += c.observed;
      pool.expected += c.expected;
      pool.variance += c.variance;
      ++pooled;
    } else {
      out.push_back(c);
    }
  }
  if (pooled > 0) {
    if (pool.expected >= min_expected || out.empty()) {
      out.push_back(pool);
    } else {
      auto smallest = std::min_element(out.begin(), out.end(), [](const Cell& a, const Cell& b) {
        return a.expected < b.expected;
      });
      smallest->observed += pool.observed;
      smallest->expected += pool.expected;
      smallest->variance += pool.variance;
    }
  }
  return out;
}

}  // namespace

ChiSquareResult chi_square_gof(const std::vector<std::int64_t>& counts,
                               const std::vector<double>& probabilities,
                               const std::vector<double>& probability_sd, double min_expected) {
  assert(counts.size() == probabilities.size());
  assert(probability_sd.empty() || probability_sd.size() == counts.size());
  double n = 0.0, total_p = 0.0;
  for (std::size_t i = 0; i < counts.size(); ++i) {
    n += static_cast<double>(counts[i]);
    total_p += probabilities[i];
  }
  ChiSquareResult r;
  if (n <= 0.0 || !(total_p > 0.0)) return r;
  std::vector<Cell> cells(counts.size());
  for (std::size_t i = 0; i < counts.size(); ++i) {
    const double p = probabilities[i] / total_p;
    const double sd = probability_sd.empty() ? 0.0 : probability_sd[i] / total_p;
    cells[i] = {static_cast<double>(counts[i]), n * p, n * p + n * n * sd * sd};
  }
  const std::vector<Cell> used = pool_cells(cells, min_expected, r.pooled);
  r.cells = static_cast<int>(used.size());
  r.dof = r.cells - 1;
  if (r.dof < 1) {
    r.dof = 0;
    return r;
  }
  for (const Cell& c : used) {
    const double diff = c.observed - c.expected;
    r.statistic += c.variance > 0.0 ? diff * diff / c.variance : (diff == 0.0 ? 0.0 : kInf);
  }
  r.p_value = chi_square_sf(r.statistic, r.dof);
  return r;
}

ChiSquareResult chi_square_two_sample(const std::vector<std::int64_t>& a,
                                      const std::vector<std::int64_t>& b, double min_expected) {
  assert(a.size() == b.size());
  double na = 0.0, nb = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    na += static_cast<double>(a[i]);
    nb += static_cast<double>(b[i]);
  }
  ChiSquareResult r;
  if (na <= 0.0 || nb <= 0.0) return r;
  const double N = na + nb;
  // Pool on the smaller row's expected count, so that both rows' cells respect the rule.
  std::vector<Cell> ca, cb;
  Cell pa, pb;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double col = static_cast<double>(a[i] + b[i]);
    const double ea = col * na / N, eb = col * nb / N;
    if (std::min(ea, eb) < min_expected) {
      pa.observed += static_cast<double>(a[i]);
      pa.expected += ea;
      pb.observed += static_cast<double>(b[i]);
      pb.expected += eb;
      ++r.pooled;
    } else {
      ca.push_back({static_cast<double>(a[i]), ea, ea});
      cb.push_back({static_cast<double>(b[i]), eb, eb});
    }
  }
  if (r.pooled > 0) {
    if (std::min(pa.expected, pb.expected) >= min_expected || ca.empty()) {
      ca.push_back(pa);
      cb.push_back(pb);
    } else {
      std::size_t s = 0;
      for (std::size_t i = 1; i < ca.size(); ++i)
        if (ca[i].expected + cb[i].expected < ca[s].expected + cb[s].expected) s = i;
      ca[s].observed += pa.observed;
      ca[s].expected += pa.expected;
      cb[s].observed += pb.observed;
      cb[s].expected += pb.expected;
    }
  }
  r.cells = static_cast<int>(ca.size());
  r.dof = r.cells - 1;
  if (r.dof < 1) {
    r.dof = 0;
    return r;
  }
  for (std::size_t i = 0; i < ca.size(); ++i) {
    const double da = ca[i].observed - ca[i].expected, db = cb[i].observed - cb[i].expected;
    r.statistic += da * da / ca[i].expected + db * db / cb[i].expected;
  }
  r.p_value = chi_square_sf(r.statistic, r.dof);
  return r;
}

// ── binomial ────────────────────────────────────────────────────────────────────────────────

double binomial_exact_p(std::int64_t k, std::int64_t n, double p) {
  assert(n >= 0 && k >= 0 && k <= n && p >= 0.0 && p <= 1.0);
  if (p == 0.0) return k == 0 ? 1.0 : 0.0;
  if (p == 1.0) return k == n ? 1.0 : 0.0;
  const boost::math::binomial_distribution<double> dist(static_cast<double>(n), p);
  const auto pmf = [&](double x) { return boost::math::pdf(dist, x); };
  const auto cdf = [&](double x) { return x < 0.0 ? 0.0 : boost::math::cdf(dist, x); };
  const auto sf = [&](double x) {  // P(X > x)
    if (x < 0.0) return 1.0;
    if (x >= static_cast<double>(n)) return 0.0;
    return boost::math::cdf(boost::math::complement(dist, x));
  };
  // SciPy's implicit binary search (scipy/stats/_binomtest.py, _binary_search_for_binom_tst):
  // for a increasing on [lo, hi], the i with a(i) ≤ d < a(i + 1).
  const auto search = [](const auto& a, double d, double lo, double hi) {
    while (lo < hi) {
      const double mid = lo + std::floor((hi - lo) / 2.0);
      const double v = a(mid);
      if (v < d) {
        lo = mid + 1.0;
      } else if (v > d) {
        hi = mid - 1.0;
      } else {
        return mid;
      }
    }
    return a(lo) <= d ? lo : lo - 1.0;
  };
  const double kd = static_cast<double>(k), nd = static_cast<double>(n);
  const double d = pmf(kd);
  const double rerr = 1.0 + 1e-7;
  double pval;
  if (kd == p * nd) {
    pval = 1.0;
  } else if (kd < p * nd) {
    const double ix = search([&](double x) { return -pmf(x); }, -d * rerr, std::ceil(p * nd), nd);
    const double y = nd - ix + (d * rerr == pmf(ix) ? 1.0 : 0.0);
    pval = cdf(kd) + sf(nd - y);
  } else {
    const double ix = search(pmf, d * rerr, 0.0, std::floor(p * nd));
    const double y = ix + 1.0;
    pval = cdf(y - 1.0) + sf(kd - 1.0);
  }
  return std::min(1.0, pval);
}

ZTest binomial_z_test(std::int64_t k, std::int64_t n, double p, double p_sd) {
  const double nd = static_cast<double>(n);
  const double var = nd * p * (1.0 - p) + nd * nd * p_sd * p_sd;
  const double diff = static_cast<double>(k) - nd * p;
  ZTest t;
  if (var > 0.0) {
    t.z = diff / std::sqrt(var);
  } else {
    t.z = diff == 0.0 ? 0.0 : std::copysign(kInf, diff);
  }
  t.p_value = normal_two_sided_p(t.z);
  return t;
}

// ── Kolmogorov–Smirnov ──────────────────────────────────────────────────────────────────────

std::string_view to_string(KsMethod m) {
  switch (m) {
    case KsMethod::kExact:
      return "exact";
    case KsMethod::kAsymptotic:
      return "asymptotic";
  }
  return "unknown";
}

namespace {

// P(D_n⁺ ≥ d), the one-sided Smirnov tail, by the Smirnov–Birnbaum–Tingey sum (Birnbaum &
// Tingey, Ann. Math. Stat. 22, 1951): d Σ_{j=0}^{⌊n(1−d)⌋} C(n, j) (1 − d − j/n)^{n−j}
// (d + j/n)^{j−1}, all terms positive, summed in log space.
double smirnov_sf(int n, double d) {
  const double nd = static_cast<double>(n);
  const int jmax = static_cast<int>(std::floor(nd * (1.0 - d)));
  const double lg_n = std::lgamma(nd + 1.0);
  double top = -kInf;
  std::vector<double> logs;
  logs.reserve(static_cast<std::size_t>(jmax) + 1);
  for (int j = 0; j <= jmax; ++j) {
    const double base = 1.0 - d - j / nd;
    const double e = nd - j;
    double lt =
        lg_n - std::lgamma(j + 1.0) - std::lgamma(nd - j + 1.0) + (j - 1.0) * std::log(d + j / nd);
    if (e > 0.0) {
      if (!(base > 0.0)) continue;
      lt += e * std::log(base);
    }
    logs.push_back(lt);
    top = std::max(top, lt);
  }
  if (!std::isfinite(top)) return 0.0;
  double s = 0.0;
  for (double lt : logs) s += std::exp(lt - top);
  return std::min(1.0, d * std::exp(top) * s);
}

// V = A^n with decimal-exponent bookkeeping (MTW's mPower): V · 10^eV.
void matrix_power(const Eigen::MatrixXd& A, int eA, int n, Eigen::MatrixXd& V, int& eV) {
  if (n == 1) {
    V = A;
    eV = eA;
    return;
  }
  matrix_power(A, eA, n / 2, V, eV);
  Eigen::MatrixXd B = V * V;
  int eB = 2 * eV;
  if (n % 2 == 0) {
    V = std::move(B);
    eV = eB;
  } else {
    V = A * B;
    eV = eA + eB;
  }
  const Eigen::Index mid = V.rows() / 2;
  if (V(mid, mid) > 1e140) {
    V *= 1e-140;
    eV += 140;
  }
}

// P(D_n < d) by the Durbin matrix, without the tail shortcut.
double mtw_cdf_matrix(int n, double d) {
  const int k = static_cast<int>(n * d) + 1;
  const int m = 2 * k - 1;
  const double h = k - n * d;
  Eigen::MatrixXd H(m, m);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j) H(i, j) = (i - j + 1 < 0) ? 0.0 : 1.0;
  for (int i = 0; i < m; ++i) {
    H(i, 0) -= std::pow(h, i + 1);
    H(m - 1, i) -= std::pow(h, m - i);
  }
  H(m - 1, 0) += (2.0 * h - 1.0 > 0.0 ? std::pow(2.0 * h - 1.0, m) : 0.0);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j)
      if (i - j + 1 > 0)
        for (int g = 1; g <= i - j + 1; ++g) H(i, j) /= g;
  Eigen::MatrixXd Q;
  int eQ = 0;
  matrix_power(H, 0, n, Q, eQ);
  double s = Q(k - 1, k - 1);
  for (int i = 1; i <= n; ++i) {
    s = s * i / n;
    if (s < 1e-140) {
      s *= 1e140;
      eQ -= 140;
    }
  }
  return s * std::pow(10.0, eQ);
}

}  // namespace

double kolmogorov_cdf_exact(int n, double d) {
  assert(n >= 1);
  if (d <= 0.0) return 0.0;
  if (d >= 1.0) return 1.0;
  return std::min(1.0, std::max(0.0, mtw_cdf_matrix(n, d)));
}

double kolmogorov_sf_asymptotic(double lambda) {
  if (!(lambda > 0.0)) return 1.0;
  if (lambda < 1.0) {
    // K(λ) = (√(2π)/λ) Σ exp(−(2k − 1)² π² / (8 λ²)): converges fast for small λ.
    if (lambda < 0.1) return 1.0;
    const double c = -std::numbers::pi * std::numbers::pi / (8.0 * lambda * lambda);
    double s = 0.0;
    for (int k = 1; k < 100; ++k) {
      const double t = std::exp(c * (2.0 * k - 1.0) * (2.0 * k - 1.0));
      s += t;
      if (t < 1e-17 * s) break;
    }
    return clamp01(1.0 - std::sqrt(2.0 * std::numbers::pi) / lambda * s);
  }
  double s = 0.0;
  for (int k = 1; k < 100; ++k) {
    const double t = std::exp(-2.0 * k * k * lambda * lambda);
    s += (k % 2 == 1 ? t : -t);
    if (t < 1e-17 * std::abs(s)) break;
  }
  return clamp01(2.0 * s);
}

KsResult ks_one_sample_sf(int n, double d) {
  assert(n >= 1);
  KsResult r;
  r.statistic = d;
  if (d <= 0.0) {
    r.p_value = 1.0;
    return r;
  }
  if (d >= 1.0) {
    r.p_value = 0.0;
    return r;
  }
  const int m = 2 * static_cast<int>(n * d) + 1;
  if (m <= kKsExactMaxMatrix) {
    const double sf = 1.0 - mtw_cdf_matrix(n, d);
    if (sf >= kKsExactMinTail) {
      r.p_value = clamp01(sf);
      return r;
    }
  } else {
    const double sn = std::sqrt(static_cast<double>(n));
    const double p = kolmogorov_sf_asymptotic((sn + 0.12 + 0.11 / sn) * d);
    if (p >= kKsExactMinTail) {
      r.method = KsMethod::kAsymptotic;
      r.p_value = p;
      return r;
    }
  }
  // Far tail, where 1 − cdf has lost its digits: P(D_n ≥ d) = 2 P(D_n⁺ ≥ d) − P(both), and
  // P(both) ≤ P(D_n⁺ ≥ d)², so 2 · smirnov_sf is exact to a relative 1e-9 (exactly for d ≥ ½).
  r.p_value = clamp01(2.0 * smirnov_sf(n, d));
  return r;
}

KsResult ks_one_sample(std::vector<double> x, const std::function<double(double)>& cdf) {
  assert(!x.empty());
  std::sort(x.begin(), x.end());
  const double n = static_cast<double>(x.size());
  double D = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double F = cdf(x[i]);
    D = std::max({D, (static_cast<double>(i) + 1.0) / n - F, F - static_cast<double>(i) / n});
  }
  return ks_one_sample_sf(static_cast<int>(x.size()), D);
}

KsResult ks_uniform(std::vector<double> p) {
  for (double& v : p) v = clamp01(v);
  return ks_one_sample(std::move(p), [](double u) { return u; });
}

double ks_two_sample_sf_exact(int m, int n, double d) {
  assert(m >= 1 && n >= 1);
  if (d <= 0.0) return 1.0;
  const double t = d * static_cast<double>(m) * static_cast<double>(n);
  // The statistic is h / (m n) for an integer h; allowed cells have |i n − j m| < h.
  const double rounded = std::round(t);
  const std::int64_t h = std::abs(t - rounded) < 1e-6 * std::max(1.0, t)
                             ? static_cast<std::int64_t>(rounded)
                             : static_cast<std::int64_t>(std::ceil(t));
  const auto allowed = [&](std::int64_t i, std::int64_t j) { return std::abs(i * n - j * m) < h; };
  // p(i, j): probability that a uniformly random interleaving passes through (i, j) inside
  // the band. From (i, j) the next element is from the first sample with probability
  // (m − i)/(m + n − i − j).
  std::vector<double> row(static_cast<std::size_t>(n) + 1, 0.0);
  for (int i = 0; i <= m; ++i) {
    for (int j = 0; j <= n; ++j) {
      double v;
      if (i == 0 && j == 0) {
        v = 1.0;
      } else {
        const double rest = static_cast<double>(m + n - i - j + 1);
        const double from_up = i > 0 ? row[j] * (m - i + 1) / rest : 0.0;
        const double from_left = j > 0 ? row[j - 1] * (n - j + 1) / rest : 0.0;
        v = from_up + from_left;
      }
      row[j] = allowed(i, j) ? v : 0.0;
    }
  }
  return clamp01(1.0 - row[n]);
}

KsResult ks_two_sample(std::vector<double> a, std::vector<double> b) {
  assert(!a.empty() && !b.empty());
  std::sort(a.begin(), a.end());
  std::sort(b.begin(), b.end());
  const std::int64_t m = static_cast<std::int64_t>(a.size()),
                     n = static_cast<std::int64_t>(b.size());
  std::int64_t i = 0, j = 0, h = 0;
  while (i < m || j < n) {
    const double v = (j >= n || (i < m && a[i] <= b[j])) ? a[i] : b[j];
    while (i < m && a[i] == v) ++i;
    while (j < n && b[j] == v) ++j;
    h = std::max(h, std::abs(i * n - j * m));
  }
  KsResult r;
  r.statistic = static_cast<double>(h) / (static_cast<double>(m) * static_cast<double>(n));
  if (m * n <= kKsTwoSampleExactMaxCells) {
    r.p_value = ks_two_sample_sf_exact(static_cast<int>(m), static_cast<int>(n), r.statistic);
    r.method = KsMethod::kExact;
  } else {
    const double e = static_cast<double>(m) * static_cast<double>(n) / static_cast<double>(m + n);
    const double se = std::sqrt(e);
    r.p_value = kolmogorov_sf_asymptotic((se + 0.12 + 0.11 / se) * r.statistic);
    r.method = KsMethod::kAsymptotic;
  }
  return r;
}

// ── energy distance ─────────────────────────────────────────────────────────────────────────

namespace {

// Σ_{i<j} |z_i − z_j| split by group, from the packed upper triangle of the pooled distances.
struct PairSums {
  double xx = 0.0, yy = 0.0, total = 0.0;
};

double energy_from_sums(const PairSums& s, double m, double n) {
  const double xy = s.total - s.xx - s.yy;
  return 2.0 * xy / (m * n) - 2.0 * s.xx / (m * m) - 2.0 * s.yy / (n * n);
}

class PooledDistances {
 public:
  PooledDistances(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y)
      : N_(static_cast<int>(X.cols() + Y.cols())) {
    Eigen::MatrixXd Z(X.rows(), N_);
    Z << X, Y;
    offset_.resize(static_cast<std::size_t>(N_) + 1);
    std::size_t off = 0;
    for (int i = 0; i < N_; ++i) {
      offset_[i] = off;
      off += static_cast<std::size_t>(N_ - i - 1);
    }
    offset_[N_] = off;
    dist_.resize(off);
    row_sum_.assign(static_cast<std::size_t>(N_), 0.0);
    for (int i = 0; i < N_; ++i) {
      double s = 0.0;
      for (int j = i + 1; j < N_; ++j) {
        const double v = (Z.col(i) - Z.col(j)).norm();
        dist_[offset_[i] + (j - i - 1)] = v;
        s += v;
      }
      row_sum_[i] = s;
    }
    total_ = std::accumulate(row_sum_.begin(), row_sum_.end(), 0.0);
  }

  // in_x[i] = 1.0 for points labelled X, 0.0 for Y.
  PairSums sums(const std::vector<double>& in_x) const {
    PairSums s;
    s.total = total_;
    for (int i = 0; i < N_; ++i) {
      const double* d = dist_.data() + offset_[i];
      const double* w = in_x.data() + i + 1;
      double rx = 0.0;
      const int len = N_ - i - 1;
      for (int k = 0; k < len; ++k) rx += d[k] * w[k];
      if (in_x[i] != 0.0) {
        s.xx += rx;
      } else {
        s.yy += row_sum_[i] - rx;
      }
    }
    return s;
  }

 private:
  int N_;
  std::vector<std::size_t> offset_;
  std::vector<double> dist_;
  std::vector<double> row_sum_;
  double total_ = 0.0;
};

}  // namespace

double energy_distance_squared(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y) {
  assert(X.rows() == Y.rows() && X.cols() > 0 && Y.cols() > 0);
  const PooledDistances D(X, Y);
  std::vector<double> in_x(static_cast<std::size_t>(X.cols() + Y.cols()), 0.0);
  std::fill(in_x.begin(), in_x.begin() + X.cols(), 1.0);
  return energy_from_sums(D.sums(in_x), static_cast<double>(X.cols()),
                          static_cast<double>(Y.cols()));
}

EnergyResult energy_test(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y, int permutations,
                         std::uint64_t seed, std::uint64_t stream) {
  assert(X.rows() == Y.rows() && X.cols() > 0 && Y.cols() > 0 && permutations >= 0);
  const double m = static_cast<double>(X.cols()), n = static_cast<double>(Y.cols());
  const int N = static_cast<int>(X.cols() + Y.cols());
  const PooledDistances D(X, Y);
  std::vector<double> labels(static_cast<std::size_t>(N), 0.0);
  std::fill(labels.begin(), labels.begin() + X.cols(), 1.0);
  const double scale = m * n / (m + n);
  EnergyResult r;
  r.permutations = permutations;
  r.statistic = scale * energy_from_sums(D.sums(labels), m, n);
  std::vector<char> exceeds(static_cast<std::size_t>(permutations), 0);
#pragma omp parallel for schedule(dynamic, 4)
  for (int b = 0; b < permutations; ++b) {
    RandomStream rng(seed,
                     derive_stream(StreamPurpose::kVerify, stream, static_cast<std::uint64_t>(b)));
    std::vector<double> perm = labels;
    for (int i = N - 1; i > 0; --i) {
      const auto j = static_cast<int>(uniform_index(rng, static_cast<std::uint64_t>(i) + 1));
      std::swap(perm[i], perm[j]);
    }
    exceeds[b] = scale * energy_from_sums(D.sums(perm), m, n) >= r.statistic ? 1 : 0;
  }
  const double count = static_cast<double>(std::count(exceeds.begin(), exceeds.end(), 1));
  r.p_value = (1.0 + count) / (1.0 + permutations);
  return r;
}

// ── multiple testing ────────────────────────────────────────────────────────────────────────

std::vector<double> holm_adjust(const std::vector<double>& p) {
  const std::size_t m = p.size();
  std::vector<std::size_t> order(m);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return clamp01(p[a]) < clamp01(p[b]); });
  std::vector<double> adj(m);
  double running = 0.0;
  for (std::size_t r = 0; r < m; ++r) {
    const double v = std::min(1.0, static_cast<double>(m - r) * clamp01(p[order[r]]));
    running = std::max(running, v);
    adj[order[r]] = running;
  }
  return adj;
}

std::vector<double> benjamini_hochberg_adjust(const std::vector<double>& p) {
  const std::size_t m = p.size();
  std::vector<std::size_t> order(m);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return clamp01(p[a]) < clamp01(p[b]); });
  std::vector<double> adj(m);
  double running = 1.0;
  for (std::size_t r = m; r-- > 0;) {
    const double v =
        std::min(1.0, static_cast<double>(m) * clamp01(p[order[r]]) / static_cast<double>(r + 1));
    running = std::min(running, v);
    adj[order[r]] = running;
  }
  return adj;
}

std::uint64_t uniform_index(RandomStream& rng, std::uint64_t n) {
  assert(n >= 1);
  // Lemire 2019: the high word of bits · n is uniform on [0, n) once the low word clears the
  // rejection threshold 2^64 mod n.
  Uint128 prod = static_cast<Uint128>(rng.bits()) * n;
  auto low = static_cast<std::uint64_t>(prod);
  if (low < n) {
    const std::uint64_t threshold = (0 - n) % n;
    while (low < threshold) {
      prod = static_cast<Uint128>(rng.bits()) * n;
      low = static_cast<std::uint64_t>(prod);
    }
  }
  return static_cast<std::uint64_t>(prod >> 64);
}

}  // namespace constellation::verify::stats
