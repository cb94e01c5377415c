// The truncated-Gaussian sampler family (docs/design.md §4): names, options, factory, the entry
// checks, and the rejection baseline. The other samplers live in tilting.cpp,
// exact2d_sampler.cpp and gibbs_sampler.cpp.
#include "constellation/truncated_sampler.hpp"

#include <fmt/format.h>

#include <chrono>
#include <functional>

#include "constellation/error.hpp"
#include "constellation/exact2d_sampler.hpp"
#include "constellation/gibbs_sampler.hpp"
#include "constellation/tilting.hpp"

namespace constellation {

std::string_view to_string(SampleStatus s) {
  switch (s) {
    case SampleStatus::kOk:
      return "ok";
    case SampleStatus::kEmpty:
      return "empty";
    case SampleStatus::kBudgetExhausted:
      return "budget-exhausted";
    case SampleStatus::kTimeLimit:
      return "time-limit";
  }
  return "unknown";
}

std::string SamplerOptions::validate() const {
  if (max_proposals < 1) return fmt::format("max_proposals must be >= 1 (got {})", max_proposals);
  if (gibbs_burn_in < 0) return fmt::format("gibbs_burn_in must be >= 0 (got {})", gibbs_burn_in);
  if (gibbs_thin < 1) return fmt::format("gibbs_thin must be >= 1 (got {})", gibbs_thin);
  return {};
}

TruncatedSampler::TruncatedSampler(SamplerOptions options) : options_(options) {
  if (const std::string why = options_.validate(); !why.empty())
    throw InvalidInput("sampler options: " + why);
}

std::int64_t sampler_clock_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

bool stop_for_deadline(std::int64_t proposals, std::int64_t deadline_us) {
  return deadline_us > 0 && proposals > 0 && proposals % kDeadlineCheckProposals == 0 &&
         sampler_clock_us() >= deadline_us;
}

TruncatedDraws TruncatedSampler::sample(const Gaussian& g, const LinearConstraints& region, int n,
                                        RandomStream& rng, const WarmStart* warm,
                                        std::int64_t deadline_us) const {
  const std::string_view sampler = name();
  if (n < 0)
    throw InvalidInput(fmt::format("{}: number of draws must be >= 0 (got {})", sampler, n));
  region.validate(fmt::format("{}: region", sampler));
  if (region.dim() != g.dim())
    throw InvalidInput(fmt::format("{}: region has dimension {} but the Gaussian has {}", sampler,
                                   region.dim(), g.dim()));
  return sample_impl(g, region, n, rng, warm, deadline_us);
}

TruncatedDraws RejectionSampler::sample_impl(const Gaussian& g, const LinearConstraints& region,
                                             int n, RandomStream& rng, const WarmStart* /*warm*/,
                                             std::int64_t deadline_us) const {
  TruncatedDraws out;
  const int d = g.dim();
  if (region.is_trivially_empty()) {
    out.status = SampleStatus::kEmpty;
    out.draws.resize(d, 0);
    return out;
  }
  // Test in white coordinates: x = μ + L z is inside iff l − Aμ ≤ (A L) z ≤ u − Aμ.
  const LinearConstraints w = region.whitened(g);
  const int nw = g.rank(), m = w.rows();
  out.draws.resize(d, n);
  Eigen::VectorXd z(nw), v(m);
  while (out.accepted < n) {
    if (out.proposals >= options().max_proposals) {
      out.status = SampleStatus::kBudgetExhausted;
      break;
    }
    if (stop_for_deadline(out.proposals, deadline_us)) {
      out.status = SampleStatus::kTimeLimit;
      break;
    }
    ++out.proposals;
    for (int j = 0; j < nw; ++j) z[j] = rng.normal();
    v.noalias() = w.A * z;
    bool inside = true;
    for (int i = 0; i < m && inside; ++i) inside = v[i] >= w.lower[i] && v[i] <= w.upper[i];
    if (inside) out.draws.col(out.accepted++) = g.from_white(z);
  }
  out.draws.conservativeResize(d, out.accepted);
  return out;
}

namespace {

using SamplerFactory = std::function<std::unique_ptr<TruncatedSampler>(const SamplerOptions&)>;

// The one table of samplers: adding one touches this list.
const std::vector<std::pair<std::string, SamplerFactory>>& sampler_table() {
  static const std::vector<std::pair<std::string, SamplerFactory>> table = {
      {"tilting", [](const SamplerOptions& o) { return std::make_unique<TiltingSampler>(o); }},
      {"exact-2d", [](const SamplerOptions& o) { return std::make_unique<Exact2dSampler>(o); }},
      {"envelope-2d",
       [](const SamplerOptions& o) {
         return std::make_unique<Exact2dSampler>(o, Exact2dDraw::kEnvelope);
       }},
      {"rejection", [](const SamplerOptions& o) { return std::make_unique<RejectionSampler>(o); }},
      {"gibbs", [](const SamplerOptions& o) { return std::make_unique<GibbsSampler>(o); }},
  };
  return table;
}

}  // namespace

std::unique_ptr<TruncatedSampler> make_truncated_sampler(std::string_view name,
                                                         const SamplerOptions& options) {
  if (const std::string why = options.validate(); !why.empty())
    throw InvalidInput("sampler options: " + why);
  for (const auto& [n, make] : sampler_table())
    if (n == name) return make(options);
  throw InvalidInput(fmt::format("unknown truncated sampler '{}' (known: {})", name,
                                 fmt::join(truncated_sampler_names(), ", ")));
}

std::vector<std::string> truncated_sampler_names() {
  std::vector<std::string> names;
  for (const auto& entry : sampler_table()) names.push_back(entry.first);
  return names;
}

}  // namespace constellation
