// One censored draw with a time limit on an arbitrary small query (CensoredSampler, what
// `constellation sample` runs per query): a fuzzed 1–3-dimensional network, Gaussian policy,
// root box and limit C near f at the box centre, in mode walk, exact, rejection or auto, with a
// 20 ms time limit and small budgets. Must hold: no exception; an action lies in the box, its
// reported cost is f(action), and it is safe (f ≤ C) unless flagged as the time limit's fallback;
// kNoSafeAction (a proof) is contradicted by no evaluated point of the box.
#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "constellation/censored_sampler.hpp"
#include "constellation/error.hpp"
#include "fuzz_support.hpp"

using namespace constellation;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider in(data, size);
  const int d = in.ConsumeIntegralInRange<int>(1, 3);
  static const SamplingMode kModes[] = {SamplingMode::kWalk, SamplingMode::kExact,
                                        SamplingMode::kRejection, SamplingMode::kAuto};
  const SamplingMode mode = kModes[in.ConsumeIntegralInRange<int>(0, 3)];
  auto net = std::make_shared<const Network>(fuzz::small_network(in, d, 1));
  const Eigen::VectorXd mean = fuzz::moderate_vector(in, d);
  Eigen::VectorXd sd = fuzz::moderate_vector(in, d).cwiseAbs();
  const Eigen::VectorXd lo = mean - fuzz::moderate_vector(in, d).cwiseAbs();
  const Eigen::VectorXd hi = mean + fuzz::moderate_vector(in, d).cwiseAbs();
  std::optional<Query> q;
  try {
    Gaussian policy = Gaussian::from_std(mean, sd, "fuzzed std");
    Box box = Box::validated(lo, hi, "fuzzed box");
    const double limit = net->forward(box.center())[0] + fuzz::moderate(in);
    q.emplace(make_query(net, Eigen::VectorXd(0), std::move(policy), box, limit));
  } catch (const InvalidInput&) {
    return 0;  // zero std, empty box, a box without mass, a non-finite limit: documented errors
  }
  CensoredSamplerOptions o;
  o.mode = mode;
  o.seed = in.ConsumeIntegral<std::uint32_t>();
  o.time_limit_ms = 20.0;
  o.walk.tree.node_budget = 2000;
  // The tree's mass estimates are not under the time limit: at the default 20 000 points a
  // d = 3 tilting estimate per node took most of an input's time (592 ms for one corpus file under
  // ASan). 500 points keep the same code paths; no property checked here depends on the count.
  o.walk.tree.estimator_options.samples = 500;
  o.max_proposals = 20000;
  o.threads = 1;
  // auto: the rejection stage's k from the input, the CLI's default (kAutoByWork, reproducible
  // from the seed) included; kAutoOnline is left out because it depends on measured time.
  if (mode == SamplingMode::kAuto) {
    const int k = in.ConsumeIntegralInRange<int>(-1, 64);
    o.auto_rejection_draws = k < 0 ? CensoredSamplerOptions::kAutoByWork : k;
  }
  CensoredSampler sampler(*q, o);
  const ActionReport r = sampler.sample(0);
  const std::string what = std::string(to_string(mode)) + " " + std::string(to_string(r.source));
  if (r.outcome == SampleOutcome::kAction) {
    FUZZ_CHECK(r.action.size() == d, what);
    FUZZ_CHECK(q->box.contains(r.action), what);
    const double cost = q->cost->forward(r.action)[0];
    FUZZ_CHECK(cost == r.cost, what);
    if (r.source != ActionSource::kFallback)
      FUZZ_CHECK(cost <= q->limit,
                 what + " cost " + std::to_string(cost) + " > limit " + std::to_string(q->limit));
  } else if (r.outcome == SampleOutcome::kNoSafeAction) {
    RandomStream rng(o.seed, 1);
    for (int k = 0; k < 64; ++k) {
      Eigen::VectorXd x = k == 0 ? q->box.center() : Eigen::VectorXd(d);
      for (int j = 0; k > 0 && j < d; ++j)
        x[j] = q->box.lower[j] + rng.uniform() * (q->box.upper[j] - q->box.lower[j]);
      x = x.cwiseMax(q->box.lower).cwiseMin(q->box.upper);
      FUZZ_CHECK(q->cost->forward(x)[0] > q->limit, what + " no safe action, but f(x) <= C");
    }
  }
  return 0;
}
