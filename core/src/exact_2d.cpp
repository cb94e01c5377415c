#include "constellation/exact_2d.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <bit>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <vector>

#include "constellation/adaptive_quadrature.hpp"
#include "constellation/error.hpp"
#include "constellation/golden_section.hpp"
#include "constellation/normal.hpp"

namespace constellation {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kInvTwoPi = 0.5 * std::numbers::inv_pi;
constexpr double kInvSqrtTwoPi = 0.5 * std::numbers::sqrt2 * std::numbers::inv_sqrtpi;
constexpr double kInvSqrt2 = 0.5 * std::numbers::sqrt2;
constexpr double kEps = std::numeric_limits<double>::epsilon();

// ---------------------------------------------------------------------------------------------
// Owen's T: Patefield & Tandy (2000), with the method table and 53-bit orders of Boost.Math
// (owens_t.hpp, Boost Software License 1.0), evaluated in plain double.

double znorm1(double x) { return 0.5 * std::erf(x * kInvSqrt2); }   // Φ(x) − ½
double znorm2(double x) { return 0.5 * std::erfc(x * kInvSqrt2); }  // Φ(−x)

int owens_t_code(double h, double a) {
  static constexpr double hrange[] = {0.02, 0.06, 0.09, 0.125, 0.26, 0.4, 0.6,
                                      1.6,  1.7,  2.33, 2.4,   3.36, 3.4, 4.8};
  static constexpr double arange[] = {0.025, 0.09, 0.15, 0.36, 0.5, 0.9, 0.99999};
  // Patefield–Tandy's select array, 0-based (8 rows of a, 15 columns of h).
  static constexpr unsigned char select[] = {
      0, 0, 1, 12, 12, 12, 12, 12, 12, 12, 12, 15, 15, 15, 8,   //
      0, 1, 1, 2,  2,  4,  4,  13, 13, 14, 14, 15, 15, 15, 8,   //
      1, 1, 2, 2,  2,  4,  4,  14, 14, 14, 14, 15, 15, 15, 9,   //
      1, 1, 2, 4,  4,  4,  4,  6,  6,  15, 15, 15, 15, 15, 9,   //
      1, 2, 2, 4,  4,  5,  5,  7,  7,  16, 16, 16, 11, 11, 10,  //
      1, 2, 4, 4,  4,  5,  5,  7,  7,  16, 16, 16, 11, 11, 11,  //
      1, 2, 3, 3,  5,  5,  7,  7,  16, 16, 16, 16, 16, 11, 11,  //
      1, 2, 3, 3,  5,  5,  17, 17, 17, 17, 16, 16, 16, 11, 11};
  // The first range that holds the value, as a count of the (sorted) ranges below it:
  // branch-free, where the early-exit scans mispredicted on every polygon.
  int ih = 0, ia = 0;
  for (int i = 0; i < 14; ++i) ih += h > hrange[i];
  for (int i = 0; i < 7; ++i) ia += a > arange[i];
  return select[ia * 15 + ih];
}

// 1/n for n = 0 … 63 (1/0 unused): the series below multiply instead of dividing (a division
// per term was a third of a polygon's cost).
struct Reciprocals {
  double v[64];
  constexpr Reciprocals() : v() {
    v[0] = 0.0;
    for (int n = 1; n < 64; ++n) v[n] = 1.0 / n;
  }
};
constexpr Reciprocals kInv{};

double owens_t1(double h, double a, int m) {
  const double hs = -0.5 * h * h;
  double dj = std::expm1(hs);
  const double dhs = dj + 1.0;  // exp(hs), one libm call instead of two
  const double as = a * a;
  int j = 1;
  double aj = a * kInvTwoPi;
  double gj = hs * dhs;
  double val = std::atan(a) * kInvTwoPi;
  for (;;) {
    val += dj * aj * kInv.v[2 * j - 1];
    if (m <= j) break;
    ++j;
    aj *= as;
    dj = gj - dj;
    gj *= hs * kInv.v[j];
  }
  return val;
}

double owens_t2(double h, double a, int m, double ah) {
  const int maxii = m + m + 1;
  const double hs = h * h;
  const double as = -a * a;
  const double y = 1.0 / hs;
  int ii = 1;
  double val = 0.0;
  double vi = a * std::exp(-0.5 * ah * ah) * kInvSqrtTwoPi;
  double z = znorm1(ah) / h;
  for (;;) {
    val += z;
    if (maxii <= ii) {
      val *= std::exp(-0.5 * hs) * kInvSqrtTwoPi;
      break;
    }
    z = y * (vi - static_cast<double>(ii) * z);
    vi *= as;
    ii += 2;
  }
  return val;
}

double owens_t3(double h, double a, double ah) {
  static constexpr double c2[] = {
      0.99999999999999987510,     -0.99999999999988796462,     0.99999999998290743652,
      -0.99999999896282500134,    0.99999996660459362918,      -0.99999933986272476760,
      0.99999125611136965852,     -0.99991777624463387686,     0.99942835555870132569,
      -0.99697311720723000295,    0.98751448037275303682,      -0.95915857980572882813,
      0.89246305511006708555,     -0.76893425990463999675,     0.58893528468484693250,
      -0.38380345160440256652,    0.20317601701045299653,      -0.82813631607004984866E-01,
      0.24167984735759576523E-01, -0.44676566663971825242E-02, 0.39141169402373836468E-03};
  const double as = a * a;
  const double hs = h * h;
  const double y = 1.0 / hs;
  double ii = 1.0;
  double vi = a * std::exp(-0.5 * ah * ah) * kInvSqrtTwoPi;
  double zi = znorm1(ah) / h;
  double val = 0.0;
  for (int i = 0;; ++i) {
    val += zi * c2[i];
    if (i >= 20) break;
    zi = y * (ii * zi - vi);
    vi *= as;
    ii += 2.0;
  }
  return val * std::exp(-0.5 * hs) * kInvSqrtTwoPi;
}

double owens_t4(double h, double a, int m) {
  const int maxii = m + m + 1;
  const double hs = h * h;
  const double as = -a * a;
  int ii = 1;
  double ai = a * std::exp(-0.5 * hs * (1.0 - as)) * kInvTwoPi;
  double yi = 1.0;
  double val = 0.0;
  for (;;) {
    val += ai * yi;
    if (maxii <= ii) break;
    ii += 2;
    yi = (1.0 - hs * yi) * kInv.v[ii];
    ai *= as;
  }
  return val;
}

// e^x for x ∈ [−700, 0] (normal results), inline and branch-free so that owens_t5's 13 points
// vectorise: x = k ln 2 + r with |r| ≤ ln 2 / 2 (ln 2 in two parts: k·kLn2Hi is exact for
// |k| < 2^11), e^r by its Taylor polynomial of degree 13 (remainder < 4.1e-18 relative), times
// 2^k added to the exponent bits. Within 2 ulp of std::exp (tested); libm's exp was 13 calls
// of ~55 instructions each per T5 evaluation, a third of a polygon's cost.
inline double exp_nonpositive(double x) {
  constexpr double kLog2e = 1.4426950408889634074;
  constexpr double kLn2Hi = 6.93147180369123816490e-01;  // 0x3fe62e42fee00000
  constexpr double kLn2Lo = 1.90821492927058770002e-10;
  constexpr double kShift = 0x1.8p52;  // adding it rounds to an integer in the low bits
  const double t = x * kLog2e + kShift;
  const double kd = t - kShift;
  const double r = (x - kd * kLn2Hi) - kd * kLn2Lo;
  double p = 1.0 / 6227020800.0;  // 1/13!
  p = p * r + 1.0 / 479001600.0;
  p = p * r + 1.0 / 39916800.0;
  p = p * r + 1.0 / 3628800.0;
  p = p * r + 1.0 / 362880.0;
  p = p * r + 1.0 / 40320.0;
  p = p * r + 1.0 / 5040.0;
  p = p * r + 1.0 / 720.0;
  p = p * r + 1.0 / 120.0;
  p = p * r + 1.0 / 24.0;
  p = p * r + 1.0 / 6.0;
  p = p * r + 0.5;
  p = p * r + 1.0;
  p = p * r + 1.0;
  const std::int64_t k = std::bit_cast<std::int64_t>(t) - std::bit_cast<std::int64_t>(kShift);
  return std::bit_cast<double>(std::bit_cast<std::int64_t>(p) + (k << 52));
}

double owens_t5(double h, double a) {
  // Gauss–Legendre, squared abscissae and weights scaled by 1/(2π).
  static constexpr double pts[] = {
      0.35082039676451715489E-02, 0.31279042338030753740E-01, 0.85266826283219451090E-01,
      0.16245071730812277011,     0.25851196049125434828,     0.36807553840697533536,
      0.48501092905604697475,     0.60277514152618576821,     0.71477884217753226516,
      0.81475510988760098605,     0.89711029755948965867,     0.95723808085944261843,
      0.99178832974629703586};
  static constexpr double wts[] = {
      0.18831438115323502887E-01, 0.18567086243977649478E-01, 0.18042093461223385584E-01,
      0.17263829606398753364E-01, 0.16243219975989856730E-01, 0.14994592034116704829E-01,
      0.13535474469662088392E-01, 0.11886351605820165233E-01, 0.10070377242777431897E-01,
      0.81130545742299586629E-02, 0.60419009528470238773E-02, 0.38862217010742057883E-02,
      0.16793031084546090448E-02};
  const double as = a * a;
  const double hs = -0.5 * h * h;
  double val = 0.0;
  for (int i = 0; i < 13; ++i) {
    const double r = 1.0 + as * pts[i];
    val += wts[i] * exp_nonpositive(hs * r) / r;  // hs·r ∈ [−12, −1] where T5 is chosen
  }
  return val * a;
}

double owens_t6(double h, double a) {
  const double normh = znorm2(h);
  const double y = 1.0 - a;
  const double r = std::atan2(y, 1.0 + a);
  double val = 0.5 * normh * (1.0 - normh);
  if (r != 0.0) val -= r * std::exp(-0.5 * y * h * h / r) * kInvTwoPi;
  return val;
}

// h ≥ 0, 0 ≤ a ≤ 1, ah = a·h.
double owens_t_dispatch(double h, double a, double ah) {
  if (h == 0.0) return std::atan(a) * kInvTwoPi;
  if (a == 0.0) return 0.0;
  // T(h, a) ≤ Φ(−h)/2 < 1e-320 beyond: below every double we need (and keeps the series
  // from forming ∞·0).
  if (h > 38.5) return 0.0;
  if (a == 1.0) return 0.5 * znorm2(-h) * znorm2(h);
  static constexpr unsigned char ord[] = {2,  3,  4, 5, 7, 10, 12, 18, 10,
                                          20, 30, 0, 4, 7, 8,  20, 0,  0};
  static constexpr unsigned char meth[] = {1, 1, 1, 1, 1, 1, 1, 1, 2, 2, 2, 3, 4, 4, 4, 4, 5, 6};
  const int code = owens_t_code(h, a);
  const int m = ord[code];
  switch (meth[code]) {
    case 1:
      return owens_t1(h, a, m);
    case 2:
      return owens_t2(h, a, m, ah);
    case 3:
      return owens_t3(h, a, ah);
    case 4:
      return owens_t4(h, a, m);
    case 5:
      return owens_t5(h, a);
    default:
      return owens_t6(h, a);
  }
}

// T(h, a) for h ≥ 0 given Φ(−h) (`znorm2_h`, shared by the two ends of a polygon edge).
double owens_t_given(double h, double a, double znorm2_h) {
  const double fa = std::abs(a);
  double val;
  if (std::isinf(fa)) {
    val = 0.5 * znorm2_h;
  } else if (fa <= 1.0) {
    val = owens_t_dispatch(h, fa, fa * h);
  } else {
    // T(h, a) = ½[Φ(−h) + Φ(−ah)] − Φ(−h)Φ(−ah) − T(ah, 1/a) (Owen 1956, eq. 2.3), in the two
    // forms of Patefield–Tandy.
    const double ah = fa * h;
    if (h <= 0.67) {
      val = 0.25 - znorm1(h) * znorm1(ah) - owens_t_dispatch(ah, 1.0 / fa, h);
    } else {
      const double nah = znorm2(ah);
      val = 0.5 * (znorm2_h + nah) - znorm2_h * nah - owens_t_dispatch(ah, 1.0 / fa, h);
    }
  }
  return a < 0.0 ? -val : val;
}

}  // namespace

double owens_t(double h, double a) {
  if (std::isnan(h) || std::isnan(a)) return std::numeric_limits<double>::quiet_NaN();
  h = std::abs(h);
  return owens_t_given(h, a, znorm2(h));
}

namespace {

// ---------------------------------------------------------------------------------------------
// Polygons in white coordinates, kept as edges on the lines of their half-planes.

struct HalfPlane {
  double nx, ny, c;  // n·z ≤ c, ‖n‖ = 1
};

struct Edge {
  int k;          // half-plane index
  double s0, s1;  // the edge is {c n + s τ : s ∈ [s0, s1]}, τ = (−n_y, n_x); ±∞ allowed
};

// Fixed storage for the common small cases (no heap allocation on the hot path), heap beyond.
template <class T, int N>
class SmallBuffer {
 public:
  explicit SmallBuffer(int capacity) {
    if (capacity > N) {
      heap_.resize(static_cast<std::size_t>(capacity));
      data_ = heap_.data();
    } else {
      data_ = stack_;
    }
  }
  SmallBuffer(const SmallBuffer&) = delete;
  SmallBuffer& operator=(const SmallBuffer&) = delete;
  T& operator[](int i) { return data_[i]; }
  const T& operator[](int i) const { return data_[i]; }
  void push_back(const T& x) { data_[size_++] = x; }
  int size() const { return size_; }
  const T* data() const { return data_; }

 private:
  T stack_[N];
  std::vector<T> heap_;
  T* data_;
  int size_ = 0;
};

constexpr int kStack = 48;

// √(x² + y²) without glibc hypot's cost (7 % of a polygon mass); hypot only where the squares
// could overflow or underflow.
inline double norm2d(double x, double y) {
  const double m = std::max(std::abs(x), std::abs(y));
  if (m > 1e150 || (m < 1e-150 && m > 0.0)) return std::hypot(x, y);
  return std::sqrt(x * x + y * y);
}
using HalfPlanes = SmallBuffer<HalfPlane, kStack>;
using Edges = SmallBuffer<Edge, kStack>;

enum class Shape { kEmpty, kWhole, kParallel, kPolygon };
enum class Origin { kInside, kOnBoundary, kOutside };

struct PolygonInfo {
  Shape shape = Shape::kEmpty;
  Origin origin = Origin::kInside;
  bool bounded = true;
  double distance = 0.0;      // of the polygon from the origin
  double px = 0.0, py = 0.0;  // its closest point (when outside)
};

// Sines of angles below this count as parallel lines (unit normals).
constexpr double kParallel = 1e-13;

// The edges of ∩ {n_k·z ≤ c_k}: each half-plane's line restricted by all others. O(K²), one
// reciprocal per unordered pair: lines k and j meet at s_k = num_kj / den on line k and at
// s_j = −num_jk / den on line j, den = n_k × n_j (n_j·τ_k = den, n_k·τ_j = −den exactly), so
// the pair limits both lines (half the divisions of a per-line pass, which were a third of
// the polygon's time).
PolygonInfo build_polygon(const HalfPlanes& hp, Edges& edges) {
  PolygonInfo info;
  const int K = hp.size();
  if (K == 0) {
    info.shape = Shape::kWhole;
    return info;
  }
  // s·den ≤ num is an upper limit on s when den > 0 and a lower one when den < 0; masked
  // min/max instead of branches (the sign is a coin flip). Parallel pairs are left to the rare
  // pass below.
  SmallBuffer<double, kStack> lo(K), hi(K);
  SmallBuffer<unsigned char, kStack> has_parallel(K);
  for (int k = 0; k < K; ++k) {
    lo[k] = -kInf;
    hi[k] = kInf;
    has_parallel[k] = 0;
  }
  for (int k = 0; k < K; ++k) {
    const double nxk = hp[k].nx, nyk = hp[k].ny, ck = hp[k].c;
    double s0 = lo[k], s1 = hi[k];
    unsigned char par_k = has_parallel[k];
    for (int j = k + 1; j < K; ++j) {
      const double nxj = hp[j].nx, nyj = hp[j].ny, cj = hp[j].c;
      const double den = nxj * -nyk + nyj * nxk;  // n_j·τ_k
      const double dot = nxj * nxk + nyj * nyk;
      const double r = 1.0 / den;  // ±∞ where den = 0: masked out
      const double qk = (cj - ck * dot) * r;
      const double qj = -(ck - cj * dot) * r;
      const bool up = den > kParallel, down = den < -kParallel;
      s1 = std::min(s1, up ? qk : kInf);
      s0 = std::max(s0, down ? qk : -kInf);
      hi[j] = std::min(hi[j], down ? qj : kInf);
      lo[j] = std::max(lo[j], up ? qj : -kInf);
      const bool par = !up && !down;
      par_k |= par;
      has_parallel[j] |= par;
    }
    lo[k] = s0;
    hi[k] = s1;
    has_parallel[k] = par_k;
  }
  for (int k = 0; k < K; ++k) {
    const double nxk = hp[k].nx, nyk = hp[k].ny, ck = hp[k].c;
    const double tx = -nyk, ty = nxk;
    bool alive = lo[k] < hi[k];
    if (has_parallel[k]) {
      for (int j = 0; j < K && alive; ++j) {
        if (j == k) continue;
        const double den = hp[j].nx * tx + hp[j].ny * ty;
        if (std::abs(den) > kParallel) continue;
        const double dot = hp[j].nx * nxk + hp[j].ny * nyk;
        const double num = hp[j].c - ck * dot;
        if (dot < 0.0) {
          // Opposite half-planes: the strip between them has width c_j + c_k.
          if (num <= 0.0) {
            info.shape = Shape::kEmpty;
            return info;
          }
        } else if (hp[j].c < ck || (hp[j].c == ck && j < k)) {
          // A stricter (or identical, earlier) parallel half-plane. Compared by c alone, not
          // by c_j − c_k (n_j·n_k): with rounded unit normals n_j·n_k can exceed 1, and then
          // two copies of one half-plane each removed the other (both edges lost).
          alive = false;
        }
      }
    }
    if (alive) edges.push_back({k, lo[k], hi[k]});
  }
  if (edges.size() == 0) {
    info.shape = Shape::kEmpty;  // empty, or a point
    return info;
  }
  // Origin: outside if some half-plane excludes it; on the boundary if it lies on a line.
  bool on_line = false;
  info.origin = Origin::kInside;
  for (int k = 0; k < K; ++k) {
    if (hp[k].c < 0.0) info.origin = Origin::kOutside;
    if (hp[k].c == 0.0) on_line = true;
  }
  if (info.origin == Origin::kInside && on_line) info.origin = Origin::kOnBoundary;

  const HalfPlane& h0 = hp[edges[0].k];
  bool parallel = true;
  double area = 0.0, perimeter = 0.0, max_c = 0.0;
  info.distance = kInf;
  for (int e = 0; e < edges.size(); ++e) {
    const Edge& ed = edges[e];
    const HalfPlane& h = hp[ed.k];
    if (std::abs(h.nx * h0.ny - h.ny * h0.nx) > kParallel) parallel = false;
    if (!std::isfinite(ed.s0) || !std::isfinite(ed.s1)) info.bounded = false;
    area += 0.5 * h.c * (ed.s1 - ed.s0);
    perimeter += ed.s1 - ed.s0;
    max_c = std::max(max_c, std::abs(h.c));
    if (info.origin == Origin::kOutside) {
      const double s = std::clamp(0.0, ed.s0, ed.s1);
      const double dist = norm2d(h.c, s);
      if (dist < info.distance) {
        info.distance = dist;
        info.px = h.c * h.nx - s * h.ny;
        info.py = h.c * h.ny + s * h.nx;
      }
    }
  }
  if (info.origin != Origin::kOutside) info.distance = 0.0;
  if (parallel) {
    info.shape = Shape::kParallel;
    return info;
  }
  // A polygon of zero area within rounding (a segment): measure zero.
  if (info.bounded && area <= 1e-14 * perimeter * (1.0 + max_c)) {
    info.shape = Shape::kEmpty;
    return info;
  }
  info.shape = Shape::kPolygon;
  return info;
}

// T(h, s/h) with the unbounded limits T(h, ±∞) = ±Φ(−h)/2, given Φ(−h).
double t_end(double h, double s, double znorm2_h) {
  if (std::isinf(s)) return (s > 0 ? 0.5 : -0.5) * znorm2_h;
  return owens_t_given(h, s / h, znorm2_h);
}

// The Owen's-T sum; `terms` counts T evaluations.
double owens_t_mass(const HalfPlanes& hp, const Edges& edges, const PolygonInfo& info, int& terms) {
  double sum = 0.0;
  if (info.origin != Origin::kOnBoundary) {
    for (int e = 0; e < edges.size(); ++e) {
      const Edge& ed = edges[e];
      const double c = hp[ed.k].c;
      const double h = std::abs(c);
      // Φ(−h) is needed only for an unbounded end or |s/h| > 1 with h > 0.67.
      const bool need = std::isinf(ed.s0) || std::isinf(ed.s1) ||
                        (h > 0.67 && (std::abs(ed.s0) > h || std::abs(ed.s1) > h));
      const double z2 = need ? znorm2(h) : 0.0;
      const double d = t_end(h, ed.s1, z2) - t_end(h, ed.s0, z2);
      sum += c > 0.0 ? d : -d;
      terms += 2;
    }
    return (info.origin == Origin::kInside ? 1.0 : 0.0) - sum;
  }
  // Origin on the boundary: signed right triangles edge by edge (an edge through the origin
  // spans a triangle of zero area), plus the sector at infinity of an unbounded polygon.
  int in = -1, out = -1;
  for (int e = 0; e < edges.size(); ++e) {
    const Edge& ed = edges[e];
    if (ed.s0 == -kInf) in = e;
    if (ed.s1 == kInf) out = e;
    const double c = hp[ed.k].c;
    if (c == 0.0) continue;
    const double h = std::abs(c);
    const double z2 = znorm2(h);
    const double g1 = std::atan2(ed.s1, h) * kInvTwoPi - t_end(h, ed.s1, z2);
    const double g0 = std::atan2(ed.s0, h) * kInvTwoPi - t_end(h, ed.s0, z2);
    sum += c > 0.0 ? g1 - g0 : g0 - g1;
    terms += 2;
  }
  if (!info.bounded) {
    assert(in >= 0 && out >= 0);
    // Counter-clockwise angle from the outgoing ray's direction τ_out to −τ_in, in [0, π].
    const HalfPlane& hi = hp[edges[in].k];
    const HalfPlane& ho = hp[edges[out].k];
    const double ox = -ho.ny, oy = ho.nx;  // τ_out
    const double ix = hi.ny, iy = -hi.nx;  // −τ_in
    double angle = std::atan2(ox * iy - oy * ix, ox * ix + oy * iy);
    if (angle < -0.5 * std::numbers::pi) angle += 2.0 * std::numbers::pi;
    angle = std::max(angle, 0.0);
    sum += angle * kInvTwoPi;
  }
  return sum;
}

// ---------------------------------------------------------------------------------------------
// Log-space quadrature over t = u·z of φ(t) · P(r ∈ cross-section(t)), r = w·z.

struct SectionIntegrand {
  const HalfPlanes* hp;
  double ux, uy, wx, wy;
  mutable std::int64_t evaluations = 0;

  double operator()(double t) const {
    ++evaluations;
    double lo = -kInf, hi = kInf;
    for (int k = 0; k < hp->size(); ++k) {
      const HalfPlane& h = (*hp)[k];
      const double nu = h.nx * ux + h.ny * uy;
      const double nw = h.nx * wx + h.ny * wy;
      const double rhs = h.c - t * nu;
      if (nw > 0.0) {
        hi = std::min(hi, rhs / nw);
      } else if (nw < 0.0) {
        lo = std::max(lo, rhs / nw);
      } else if (rhs < 0.0) {
        return -kInf;
      }
    }
    if (!(lo < hi)) return -kInf;
    return log_normal_pdf(t) + log_normal_interval(lo, hi);
  }
};

// The polygon's extent [t_lo, t_hi] along u and the break points of the integrand in t: the
// vertices (where the cross-section changes its bounding lines) and the steep steps of nearly
// perpendicular edges.
void section_extent_and_breaks(const HalfPlanes& hp, const Edges& edges, const SectionIntegrand& f,
                               double& t_lo, double& t_hi, std::vector<double>& breaks) {
  t_lo = kInf;
  t_hi = -kInf;
  breaks.clear();
  breaks.reserve(static_cast<std::size_t>(2 * edges.size()) + 4);
  for (int e = 0; e < edges.size(); ++e) {
    const Edge& ed = edges[e];
    const HalfPlane& h = hp[ed.k];
    const double tau_u = -h.ny * f.ux + h.nx * f.uy;
    const double foot_u = h.c * (h.nx * f.ux + h.ny * f.uy);
    for (double s : {ed.s0, ed.s1}) {
      if (std::isinf(s)) {
        const double dir = s > 0 ? tau_u : -tau_u;  // t grows along the ray if dir > 0
        if (dir > 0.0) t_hi = kInf;
        if (dir < 0.0) t_lo = -kInf;
        if (dir == 0.0) {
          t_lo = std::min(t_lo, foot_u);
          t_hi = std::max(t_hi, foot_u);
        }
        continue;
      }
      const double t = foot_u + s * tau_u;
      breaks.push_back(t);
      t_lo = std::min(t_lo, t);
      t_hi = std::max(t_hi, t);
    }
    // An edge nearly perpendicular to u moves its cross-section limit r = w·z by |τ·w / τ·u|
    // per unit of t: Φ of that limit steps from 0 to 1 within a t-interval of width
    // ≈ 16 |τ·u / τ·w| with no vertex inside, which the adaptive rule's first nodes can miss
    // altogether (an error of 5e-3 on a polygon of mass 0.36). Break points where the edge
    // crosses r = 0, ±1, ±2, ±4, ±8 resolve the step.
    const double tau_w = -h.ny * f.wx + h.nx * f.wy;
    const double foot_w = h.c * (h.nx * f.wx + h.ny * f.wy);
    if (std::abs(tau_u) < 0.25 * std::abs(tau_w)) {
      for (double r : {-8.0, -4.0, -2.0, -1.0, 0.0, 1.0, 2.0, 4.0, 8.0}) {
        const double s = (r - foot_w) / tau_w;
        if (s > ed.s0 && s < ed.s1) breaks.push_back(foot_u + s * tau_u);
      }
    }
  }
}

// The sorted pieces [lo, hi] cut at the break points inside it.
std::vector<double> quadrature_pieces(double lo, double hi, const std::vector<double>& breaks) {
  std::vector<double> pts{lo, hi};
  for (double t : breaks)
    if (t > lo && t < hi) pts.push_back(t);
  std::sort(pts.begin(), pts.end());
  // Vertices computed from two different edges differ by rounding: merge break points closer
  // than 1e-10 (a piece of that width contributes below 1e-10 of the peak and would only
  // send the adaptive rule to its maximum depth on a rounding-size jump).
  std::vector<double> merged{pts.front()};
  for (std::size_t i = 1; i < pts.size(); ++i)
    if (pts[i] - merged.back() > 1e-10 * (1.0 + std::abs(pts[i]))) merged.push_back(pts[i]);
  if (merged.size() > 1)
    merged.back() = pts.back();
  else
    merged.push_back(pts.back());
  return merged;
}

MassEstimate log_quadrature_mass(const HalfPlanes& hp, const Edges& edges,
                                 const PolygonInfo& info) {
  SectionIntegrand f{&hp, 1.0, 0.0, 0.0, 1.0};
  if (info.distance > 0.0) {
    f.ux = info.px / info.distance;
    f.uy = info.py / info.distance;
    f.wx = -f.uy;
    f.wy = f.ux;
  }
  // Extent in t and the integrand's break points.
  double t_lo, t_hi;
  std::vector<double> breaks;
  section_extent_and_breaks(hp, edges, f, t_lo, t_hi, breaks);
  if (info.distance > 0.0) t_lo = std::max(t_lo, info.distance);
  // Golden-section search for the maximum of the concave log-integrand. When the origin is
  // outside, the polygon lies in t ≥ distance and φ falls by e^{-800} within 40 units of it;
  // otherwise the maximum lies within |t| ≤ 40.
  double a, b;
  if (info.distance > 0.0) {
    a = t_lo;
    b = std::min(t_hi, t_lo + 40.0);
  } else {
    a = std::max(t_lo, -40.0);
    b = std::min(t_hi, 40.0);
  }
  const GoldenSectionResult mode = golden_section_maximum(
      [&](double t) { return f(t); }, a, b,
      {.max_iterations = 200, .width_tolerance = 1e-13, .relative_width = true});
  const double t_star = mode.x;
  const double M = mode.value;
  MassEstimate est;
  est.path = "log-quadrature";
  est.error_kind = ErrorKind::kRounding;
  if (!std::isfinite(M)) {
    // No positive cross-section found: the polygon is thinner than the search could resolve.
    est.status = MassStatus::kEmpty;
    est.samples = f.evaluations;
    return est;
  }
  // Beyond |t| > T* the integrand is below φ(T*) < e^{M − 750}: negligible.
  const double t_cut = std::sqrt(2.0 * std::max(0.0, 750.0 - M - 0.9189385332046727));
  const double lo = std::max(t_lo, -t_cut), hi = std::min(t_hi, t_cut);
  breaks.push_back(t_star);
  const std::vector<double> pts = quadrature_pieces(lo, hi, breaks);
  // Adaptive Gauss–Kronrod over the pieces (adaptive_quadrature.hpp: Boost's own adaptive
  // driver ran to its depth limit on pieces narrower than ≈ 1e-4).
  const QuadratureResult q =
      integrate_adaptive([&](double t) { return std::exp(f(t) - M); }, pts,
                         {.relative_tolerance = 1e-11, .max_intervals = 400});
  const double integral = q.value, error = q.error;
  const int pieces = q.intervals;
  est.samples = f.evaluations;
  est.iterations = pieces;
  if (!(integral > 0.0)) {
    est.status = MassStatus::kEmpty;
    return est;
  }
  if (!std::isfinite(integral) || M + std::log(integral) > 0.0) {
    // Far out (|M| beyond ~1e15: a polygon ~1e10 σ away under a tiny covariance), f(t) − M is
    // rounding noise of size |M|·ε and exp() of it overflowed. log p is M to that same absolute
    // precision, far inside double's relative precision of M; p itself underflows to 0.
    est.log_probability = std::min(M, 0.0);
    est.probability = std::exp(est.log_probability);
    est.relative_error = kInf;
    est.error = est.probability;
    return est;
  }
  est.log_probability = M + std::log(integral);
  est.probability = std::exp(est.log_probability);
  est.relative_error = std::max(error / integral, 4.0 * kEps * pieces);
  est.error = est.relative_error * est.probability;
  return est;
}

// Half-planes n·z ≤ c of unit-row constraints l ≤ b·z ≤ u (d = 2).
void half_planes_from_rows(const LinearConstraints& white, HalfPlanes& hp) {
  for (int i = 0; i < white.rows(); ++i) {
    const double nx = white.A(i, 0), ny = white.A(i, 1);
    if (white.upper[i] < kInf) hp.push_back({nx, ny, white.upper[i]});
    if (white.lower[i] > -kInf) hp.push_back({-nx, -ny, -white.lower[i]});
  }
}

MassEstimate mass_of_half_planes(const HalfPlanes& hp, Exact2dPath path) {
  MassEstimate est;
  est.error_kind = ErrorKind::kRounding;
  Edges edges(hp.size());
  const PolygonInfo info = build_polygon(hp, edges);
  switch (info.shape) {
    case Shape::kEmpty:
      est.status = MassStatus::kEmpty;
      return est;
    case Shape::kWhole:
      est.probability = 1.0;
      est.log_probability = 0.0;
      est.path = "interval";
      return est;
    case Shape::kParallel: {
      const HalfPlane& h0 = hp[edges[0].k];
      double lo = -kInf, hi = kInf;
      for (int e = 0; e < edges.size(); ++e) {
        const HalfPlane& h = hp[edges[e].k];
        if (h.nx * h0.nx + h.ny * h0.ny > 0.0)
          hi = std::min(hi, h.c);
        else
          lo = std::max(lo, -h.c);
      }
      est.path = "interval";
      est.log_probability = log_normal_interval(lo, hi);
      if (est.log_probability == -kInf) {
        est.status = MassStatus::kEmpty;
        return est;
      }
      est.probability = std::exp(est.log_probability);
      est.relative_error =
          8.0 * kEps *
          (1.0 + std::max(std::isfinite(lo) ? lo * lo : 0.0, std::isfinite(hi) ? hi * hi : 0.0));
      est.error = est.relative_error * est.probability;
      return est;
    }
    case Shape::kPolygon:
      break;
  }
  const bool far = info.distance > kExact2dTailDistance;
  if (path == Exact2dPath::kLogQuadrature || (path == Exact2dPath::kAuto && far))
    return log_quadrature_mass(hp, edges, info);
  int terms = 0;
  const double p = owens_t_mass(hp, edges, info, terms);
  // Each T is accurate to ~1e-16 absolute (Patefield–Tandy); the sum adds one rounding each.
  const double abs_error = 2.0 * kEps * (2.0 + terms);
  if (path == Exact2dPath::kAuto && p < kExact2dTailMass)
    return log_quadrature_mass(hp, edges, info);
  est.path = "owens-t";
  est.samples = terms;
  est.probability = std::clamp(p, 0.0, 1.0);
  if (!(est.probability > 0.0)) {
    // Only reachable with a forced owens-t path on a far-tail polygon.
    est.log_probability = -kInf;
    est.error = abs_error;
    est.relative_error = kInf;
    return est;
  }
  est.log_probability = std::log(est.probability);
  est.error = abs_error;
  est.relative_error = abs_error / est.probability;
  return est;
}

}  // namespace

MassEstimate exact_2d_white_mass(const LinearConstraints& white, Exact2dPath path) {
  assert(white.dim() == 2);
  HalfPlanes hp(2 * white.rows());
  half_planes_from_rows(white, hp);
  return mass_of_half_planes(hp, path);
}

MassEstimate Exact2dEstimator::estimate_impl(const Gaussian& g, const LinearConstraints& region,
                                             RandomStream& /*rng*/, const WarmStart* /*warm*/,
                                             std::shared_ptr<const WarmStart>* /*setup*/) const {
  // Hot path (d = 2, a few rows): whiten and normalise straight into fixed storage instead of
  // going through normalized_white_region's matrices. Same arithmetic, same zero-row rule
  // (Σ is positive definite here, so a white row vanishes only when A_i = 0).
  const Eigen::MatrixXd& L = g.cholesky();
  const double l00 = L(0, 0), l10 = L(1, 0), l11 = L(1, 1);
  const double m0 = g.mean()[0], m1 = g.mean()[1];
  const int m = region.rows();
  HalfPlanes hp(2 * m);
  MassEstimate empty;
  empty.status = MassStatus::kEmpty;
  empty.path = "interval";
  for (int i = 0; i < m; ++i) {
    const double a0 = region.A(i, 0), a1 = region.A(i, 1);
    const double w0 = a0 * l00 + a1 * l10, w1 = a1 * l11;
    const double shift = a0 * m0 + a1 * m1;
    const double lo = region.lower[i] - shift, hi = region.upper[i] - shift;
    const double norm = norm2d(w0, w1);
    if (norm == 0.0) {
      if (!(lo <= 0.0 && 0.0 <= hi)) return empty;
      continue;
    }
    const double inv = 1.0 / norm;  // one division per row instead of four
    const double nx = w0 * inv, ny = w1 * inv;
    const double l = lo * inv, u = hi * inv;
    if (!(l < u)) return empty;
    if (u < kInf) hp.push_back({nx, ny, u});
    if (l > -kInf) hp.push_back({-nx, -ny, -l});
  }
  return mass_of_half_planes(hp, path_);
}

std::unique_ptr<MassEstimator> make_exact_2d_estimator(const EstimatorOptions& options) {
  return std::make_unique<Exact2dEstimator>(options);
}

MassEstimate exact_3d_by_slices(const Gaussian& g, const LinearConstraints& region) {
  if (g.dim() != 3 || region.dim() != 3)
    throw InvalidInput(fmt::format("exact_3d_by_slices needs d = 3, the case has d = {}", g.dim()));
  MassEstimate est;
  est.error_kind = ErrorKind::kRounding;
  est.path = "slices";
  const WhiteRegion wr = normalized_white_region(g, region);
  if (wr.empty) {
    est.status = MassStatus::kEmpty;
    return est;
  }
  const LinearConstraints& w = wr.constraints;
  const int m = w.rows();
  // Extent in t = z₃ from rows that involve z₃ only.
  double t_lo = -38.5, t_hi = 38.5;
  std::vector<int> planar;
  for (int i = 0; i < m; ++i) {
    if (std::hypot(w.A(i, 0), w.A(i, 1)) <= 1e-14) {
      double a = w.lower[i] / w.A(i, 2), b = w.upper[i] / w.A(i, 2);
      if (w.A(i, 2) < 0) std::swap(a, b);
      t_lo = std::max(t_lo, a);
      t_hi = std::min(t_hi, b);
    } else {
      planar.push_back(i);
    }
  }
  if (!(t_lo < t_hi)) {
    est.status = MassStatus::kEmpty;
    return est;
  }
  // Break points: z₃ of the polytope's vertices (triples of bounding planes).
  struct Plane {
    Eigen::Vector3d n;
    double c;
  };
  std::vector<Plane> planes;
  for (int i = 0; i < m; ++i) {
    if (w.upper[i] < kInf) planes.push_back({w.A.row(i).transpose(), w.upper[i]});
    if (w.lower[i] > -kInf) planes.push_back({-w.A.row(i).transpose(), -w.lower[i]});
  }
  std::vector<double> pts{t_lo, t_hi};
  const int np = static_cast<int>(planes.size());
  for (int i = 0; i < np; ++i)
    for (int j = i + 1; j < np; ++j)
      for (int k = j + 1; k < np; ++k) {
        Eigen::Matrix3d M;
        M.row(0) = planes[i].n.transpose();
        M.row(1) = planes[j].n.transpose();
        M.row(2) = planes[k].n.transpose();
        if (std::abs(M.determinant()) < 1e-12) continue;
        const Eigen::Vector3d v =
            M.fullPivLu().solve(Eigen::Vector3d(planes[i].c, planes[j].c, planes[k].c));
        bool inside = true;
        for (const Plane& p : planes)
          if (p.n.dot(v) > p.c + 1e-9 * (1.0 + std::abs(p.c))) inside = false;
        if (inside && v[2] > t_lo && v[2] < t_hi) pts.push_back(v[2]);
      }
  std::sort(pts.begin(), pts.end());
  LinearConstraints slice;
  slice.A.resize(static_cast<Eigen::Index>(planar.size()), 2);
  slice.lower.resize(static_cast<Eigen::Index>(planar.size()));
  slice.upper.resize(static_cast<Eigen::Index>(planar.size()));
  std::int64_t evaluations = 0;
  auto slice_mass = [&](double t) {
    ++evaluations;
    for (std::size_t r = 0; r < planar.size(); ++r) {
      const int i = planar[r];
      const double norm = std::hypot(w.A(i, 0), w.A(i, 1));
      const auto ri = static_cast<Eigen::Index>(r);
      slice.A(ri, 0) = w.A(i, 0) / norm;
      slice.A(ri, 1) = w.A(i, 1) / norm;
      slice.lower[ri] = (w.lower[i] - w.A(i, 2) * t) / norm;
      slice.upper[ri] = (w.upper[i] - w.A(i, 2) * t) / norm;
    }
    return exact_2d_white_mass(slice, Exact2dPath::kAuto);
  };
  auto integrand = [&](double t) {
    const MassEstimate s = slice_mass(t);
    return s.status == MassStatus::kEmpty ? 0.0 : normal_pdf(t) * s.probability;
  };
  // Between consecutive vertex heights the slice's combinatorics are fixed and the integrand
  // is analytic, so the vertex heights are the initial partition of a globally adaptive rule
  // (adaptive_quadrature.hpp) asked for 1e-10 of the whole mass. The slices' 2-D masses carry
  // their own rounding error (owens-t ~1e-15 absolute, log-quadrature ~1e-11 relative), which
  // no refinement removes: its integral ∫ φ(t) err₂(t) dt, by one rule per segment, is the
  // floor of the target and of the reported error. (Per-segment relative targets with Boost's
  // recursive driver reached its depth limit on thin parts: > 20 min for one 4e-14 safe part
  // of a verify full-tier leaf, 40 min for another case's 12 references.)
  double noise = 0.0;
  for (std::size_t i = 0; i + 1 < pts.size(); ++i)
    if (pts[i + 1] > pts[i])
      noise += gauss_kronrod_21(
                   [&](double t) {
                     const MassEstimate s = slice_mass(t);
                     return s.status == MassStatus::kEmpty ? 0.0 : normal_pdf(t) * s.error;
                   },
                   pts[i], pts[i + 1])
                   .value;
  noise = std::abs(noise);
  const QuadratureResult q = integrate_adaptive(
      integrand, pts,
      {.absolute_tolerance = noise, .relative_tolerance = 1e-10, .max_intervals = 500});
  const double integral = q.value, error = std::max(q.error, noise);
  est.samples = evaluations;
  if (!(integral > 0.0)) {
    est.status = MassStatus::kEmpty;
    return est;
  }
  est.probability = integral;
  est.log_probability = std::log(integral);
  est.error = error;
  est.relative_error = est.error / integral;
  return est;
}

}  // namespace constellation
