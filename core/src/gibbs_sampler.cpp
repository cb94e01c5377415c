// Geweke's (1991) Gibbs sampler with general linear constraints: see gibbs_sampler.hpp.
#include "constellation/gibbs_sampler.hpp"

#include <cmath>
#include <limits>

#include "constellation/error.hpp"
#include "constellation/linear_constraints.hpp"
#include "constellation/normal.hpp"

namespace constellation {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// The row values v = B z are updated incrementally and recomputed every this many sweeps, so
// rounding drift cannot accumulate.
constexpr int kRefreshSweeps = 16;

}  // namespace

GibbsSampler::GibbsSampler(SamplerOptions options, TiltingOptions tilting)
    : TruncatedSampler(options), tilting_(tilting) {
  if (const std::string why = tilting_.validate(); !why.empty())
    throw InvalidInput("tilting options: " + why);
}

TruncatedDraws GibbsSampler::sample_impl(const Gaussian& g, const LinearConstraints& region, int n,
                                         RandomStream& rng, const WarmStart* warm,
                                         std::int64_t /*deadline_us*/) const {
  TruncatedDraws out;
  const int d = g.dim();
  out.draws.resize(d, 0);
  if (region.is_trivially_empty()) {
    out.status = SampleStatus::kEmpty;
    return out;
  }
  const WhiteRegion white = normalized_white_region(g, region);
  if (white.empty) {
    out.status = SampleStatus::kEmpty;
    return out;
  }
  // A start inside the region: the tilting saddle point (also detects empty regions).
  const auto* s = dynamic_cast<const TiltingSetup*>(warm);
  std::shared_ptr<const TiltingSetup> own;
  if (!(s && s->matches(g, region))) {
    own = prepare_tilting(g, region, tilting_, warm);
    s = own.get();
  }
  if (s->is_empty()) {
    out.status = SampleStatus::kEmpty;
    return out;
  }
  const Eigen::MatrixXd& B = white.constraints.A;
  const Eigen::VectorXd& lo = white.constraints.lower;
  const Eigen::VectorXd& hi = white.constraints.upper;
  const int m = static_cast<int>(B.rows()), nw = static_cast<int>(B.cols());
  Eigen::VectorXd z = s->interior_white_point();
  Eigen::VectorXd v = B * z;

  auto sweep = [&] {
    for (int j = 0; j < nw; ++j) {
      // The interval of z_j allowed by every row given the other coordinates.
      double a = -kInf, b = kInf;
      for (int i = 0; i < m; ++i) {
        const double bij = B(i, j);
        if (bij == 0.0) continue;
        const double rest = v[i] - bij * z[j];
        double l = (lo[i] - rest) / bij, u = (hi[i] - rest) / bij;
        if (bij < 0.0) std::swap(l, u);
        a = std::max(a, l);
        b = std::min(b, u);
      }
      // An empty interval can only come from rounding at the boundary: keep z_j.
      if (!(a < b)) continue;
      const double znew = sample_truncated_standard_normal(a, b, rng);
      v += B.col(j) * (znew - z[j]);
      z[j] = znew;
    }
    ++out.proposals;
    if (out.proposals % kRefreshSweeps == 0) v.noalias() = B * z;
  };

  for (int i = 0; i < options().gibbs_burn_in; ++i) sweep();
  out.draws.resize(d, n);
  for (int k = 0; k < n; ++k) {
    for (int t = 0; t < options().gibbs_thin; ++t) sweep();
    out.draws.col(k) = g.from_white(z);
    ++out.accepted;
  }
  return out;
}

}  // namespace constellation
