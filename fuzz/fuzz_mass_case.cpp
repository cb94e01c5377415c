// Polytope CASE.json reader (load_mass_case, what `constellation prob` calls), followed by the
// default estimate for small cases. Must hold: InvalidInput or a case whose region has the
// Gaussian's dimension; for d ≤ 4 and ≤ 12 rows the estimate (mc for a semidefinite Σ, the
// `prob` default otherwise) is a probability in [0, 1] with a consistent log.
#include <cmath>
#include <cstdint>
#include <optional>

#include "constellation/error.hpp"
#include "constellation/mass_case.hpp"
#include "constellation/mass_estimator.hpp"
#include "fuzz_support.hpp"

using namespace constellation;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = fuzz::write_input(data, size, ".json");
  std::optional<MassCase> c;
  try {
    c.emplace(load_mass_case(path));
  } catch (const InvalidInput&) {
    return 0;
  }
  const int d = c->gaussian.dim();
  FUZZ_CHECK(c->region.dim() == d || c->region.rows() == 0);
  if (d < 1 || d > 4 || c->region.rows() > 12) return 0;
  const std::string name =
      c->gaussian.is_degenerate() ? std::string("mc") : default_mass_estimator(d);
  const auto est = make_mass_estimator(name, {.samples = 2000, .randomizations = 4});
  RandomStream rng(1, derive_stream(StreamPurpose::kMassEstimate));
  const MassEstimate e = est->estimate(c->gaussian, c->region, rng);
  FUZZ_CHECK(e.probability >= 0.0 && e.probability <= 1.0, std::to_string(e.probability));
  FUZZ_CHECK(!std::isnan(e.log_probability) && e.log_probability <= 1e-12);
  FUZZ_CHECK(e.status != MassStatus::kEmpty || e.probability == 0.0);
  return 0;
}
