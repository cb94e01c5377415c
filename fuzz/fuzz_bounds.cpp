// A bounds call on an arbitrary small network and box (bound_over_box with each registered
// bounder, what `constellation bounds` calls). Must hold: the bounds contain f(x) at the box's
// corners, its centre and 32 uniform points of the box (bounds.hpp: sound in floating point,
// no tolerance), and lower ≤ upper.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "constellation/bounds.hpp"
#include "constellation/error.hpp"
#include "constellation/rng.hpp"
#include "fuzz_support.hpp"

using namespace constellation;

namespace {

void check_contains(const Network& net, const OutputBounds& b, const Eigen::VectorXd& x,
                    const std::string& name) {
  const Eigen::VectorXd y = net.forward(x);
  for (Eigen::Index i = 0; i < y.size(); ++i)
    if (std::isfinite(y[i]))
      FUZZ_CHECK(b.lower[i] <= y[i] && y[i] <= b.upper[i],
                 name + " output " + std::to_string(i) + ": " + std::to_string(y[i]) +
                     " outside [" + std::to_string(b.lower[i]) + ", " + std::to_string(b.upper[i]) +
                     "]");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider in(data, size);
  const int d = in.ConsumeIntegralInRange<int>(1, 3);
  const int outputs = in.ConsumeIntegralInRange<int>(1, 2);
  const std::vector<std::string> names = bounder_names();
  const std::string name = names[in.ConsumeIntegralInRange<std::size_t>(0, names.size() - 1)];
  const Network net = fuzz::small_network(in, d, outputs);
  Eigen::VectorXd lo = fuzz::moderate_vector(in, d);
  Eigen::VectorXd width = fuzz::moderate_vector(in, d).cwiseAbs();
  Box box;
  try {
    box = Box::validated(lo, lo + width, "fuzzed box");
  } catch (const InvalidInput&) {
    return 0;  // an empty or non-finite box: the documented error
  }
  const auto bounder = make_bounder(name);
  const OutputBounds b = bound_over_box(net, box, *bounder);
  FUZZ_CHECK(b.lower.size() == outputs && b.upper.size() == outputs);
  FUZZ_CHECK((b.lower.array() <= b.upper.array()).all(), name);
  check_contains(net, b, box.center(), name);
  for (int corner = 0; corner < (1 << d); ++corner) {
    Eigen::VectorXd x(d);
    for (int j = 0; j < d; ++j) x[j] = (corner >> j) & 1 ? box.upper[j] : box.lower[j];
    check_contains(net, b, x, name);
  }
  RandomStream rng(in.ConsumeIntegral<std::uint32_t>(), 0);
  for (int k = 0; k < 32; ++k) {
    Eigen::VectorXd x(d);
    for (int j = 0; j < d; ++j)
      x[j] = std::clamp(box.lower[j] + rng.uniform() * (box.upper[j] - box.lower[j]), box.lower[j],
                        box.upper[j]);
    check_contains(net, b, x, name);
  }
  return 0;
}
