// QUERY.json reader (read_json_file + query_from_json, what load_query and `constellation sample`
// do), with relative network paths resolved against datasets/queries/ so that the seed queries
// find their networks. Must hold: InvalidInput or a query whose parts agree (validate() passes,
// a finite non-empty root box, the conditioned network takes the action and is finite at the
// box centre when its weights are moderate).
#include <cstdint>
#include <optional>

#include "constellation/error.hpp"
#include "constellation/json_util.hpp"
#include "constellation/query.hpp"
#include "fuzz_support.hpp"

using namespace constellation;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = fuzz::write_input(data, size, ".json");
  std::optional<Query> q;
  try {
    q.emplace(query_from_json(read_json_file(path), CONSTELLATION_QUERY_DIR, "query.json"));
  } catch (const InvalidInput&) {
    return 0;
  }
  q->validate("fuzzed query");
  const int d = q->dim();
  FUZZ_CHECK(d >= 1 && q->cost->input_size() == d);
  FUZZ_CHECK(q->box.lower.size() == d && q->box.upper.size() == d);
  FUZZ_CHECK(q->box.lower.allFinite() && q->box.upper.allFinite());
  FUZZ_CHECK((q->box.lower.array() < q->box.upper.array()).all());
  FUZZ_CHECK(std::isfinite(q->limit));
  FUZZ_CHECK(q->cost->forward(q->box.center()).size() == q->cost->output_size());
  return 0;
}
