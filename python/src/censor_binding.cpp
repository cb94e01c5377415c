// censor(): the censored sampler (censored_sampler.hpp) over a batch of states in one call —
// one query per state, sample_batch() over them on OpenMP threads with the GIL released.
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <limits>
#include <memory>
#include <optional>
#include <string_view>
#include <vector>

#include "arrays.hpp"
#include "bindings.hpp"
#include "constellation/censored_sampler.hpp"
#include "constellation/error.hpp"
#include "constellation/query.hpp"
#include "options.hpp"

namespace constellation::python {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Names of an enum's values in declaration order (to_string answers "unknown" past the last).
template <typename Enum>
std::vector<std::string> enum_names() {
  std::vector<std::string> names;
  for (int i = 0; i < 64; ++i) {
    const std::string_view s = to_string(static_cast<Enum>(i));
    if (s == "unknown") break;
    names.emplace_back(s);
  }
  return names;
}

// The batch's inputs, checked and viewed in place (no copies of NumPy data).
struct CensorInputs {
  py::ssize_t B = 0, d = 0, s = 0;
  std::optional<Array> states;
  Array means;
  Array spread;  // stds (B × d) or covariances (B × d × d)
  bool covariance = false;
  Array limits;                       // B entries (a scalar limit is broadcast)
  std::optional<Array> lower, upper;  // d or B × d
  bool box_per_state = false;
};

CensorInputs check_inputs(const Network& net, py::handle states, py::handle means,
                          py::handle spread, py::handle limit, py::handle lower, py::handle upper) {
  CensorInputs in;
  in.means = as_array(means, "means", {{"B", kAny}, {"d", kAny}});
  in.B = in.means.shape(0);
  in.d = in.means.shape(1);
  const py::ssize_t B = in.B, d = in.d;
  in.spread = as_array_any_rank(spread, "stds_or_covariances",
                                {{{"B", B}, {"d", d}}, {{"B", B}, {"d", d}, {"d", d}}});
  in.covariance = in.spread.ndim() == 3;
  if (!states.is_none()) {
    in.states = as_array(states, "states", {{"B", B}, {"s", kAny}});
    in.s = in.states->shape(1);
  }
  if (in.s + d != net.input_size())
    throw py::value_error(fmt::format(
        "states: the network takes {} inputs and means has d = {} actions, so states must have "
        "shape (B={}, {}); got {}",
        net.input_size(), d, B, net.input_size() - d,
        in.states ? shape_string(*in.states) : std::string("None")));
  const Array lim = as_array_any_rank(limit, "limit", {{}, {{"B", B}}});
  if (lim.ndim() == 0) {
    in.limits = Array(B);
    for (py::ssize_t q = 0; q < B; ++q) in.limits.mutable_data()[q] = lim.data()[0];
  } else {
    in.limits = lim;
  }
  if (lower.is_none() != upper.is_none())
    throw py::value_error("lower/upper: give both (the root box) or neither (mean ± 3.5 std)");
  if (!lower.is_none()) {
    in.lower = as_array_any_rank(lower, "lower", {{{"d", d}}, {{"B", B}, {"d", d}}});
    in.upper = as_array_any_rank(upper, "upper", {{{"d", d}}, {{"B", B}, {"d", d}}});
    if (in.lower->ndim() != in.upper->ndim())
      throw py::value_error(fmt::format("lower/upper: shapes {} and {} differ",
                                        shape_string(*in.lower), shape_string(*in.upper)));
    in.box_per_state = in.lower->ndim() == 2;
  }
  return in;
}

// The query of batch entry q (make_query validates: box inside, covariance positive definite…).
Query make_entry(const CensorInputs& in, std::size_t q_index,
                 const std::shared_ptr<const Network>& net,
                 const std::shared_ptr<const Network>& linear) {
  const auto q = static_cast<py::ssize_t>(q_index);
  const py::ssize_t d = in.d;
  try {
    Eigen::VectorXd state;
    if (in.states) state = vector_view(*in.states, q * in.s, in.s);
    Eigen::VectorXd mean = vector_view(in.means, q * d, d);
    Gaussian policy =
        in.covariance
            ? Gaussian(std::move(mean), matrix_view(in.spread, q * d * d, d, d),
                       /*allow_semidefinite=*/false, "covariances")
            : Gaussian::from_std(std::move(mean), vector_view(in.spread, q * d, d), "stds");
    std::optional<Box> box;
    if (in.lower) {
      const py::ssize_t off = in.box_per_state ? q * d : 0;
      box = Box{vector_view(*in.lower, off, d), vector_view(*in.upper, off, d)};
    }
    return make_query(net, std::move(state), std::move(policy), std::move(box), in.limits.data()[q],
                      linear);
  } catch (const InvalidInput& e) {
    throw InvalidInput(fmt::format("censor: batch entry {}: {}", q, e.what()));
  }
}

// The keyword arguments censor() takes beyond the named ones, each with the setter of its
// CensoredSamplerOptions field (None leaves the field at the batch API's default); `law` and
// `opportunistic` set the walk options (walk.law; the draw counts, set_opportunistic_draws).
// One table, one pass over the given keywords: no per-call lookups of absent names.
struct ParsedOptions {
  CensoredSamplerOptions o = censor_defaults();  // the batch API's defaults; None leaves them
  int opportunistic = -1;                        // applied after the pass: it depends on the law
};
using Setter = void (*)(py::handle, ParsedOptions&);
struct Keyword {
  std::string_view name;
  Setter set;
};
const std::vector<Keyword>& keywords() {
  using P = ParsedOptions;
  static const std::vector<Keyword> k{
      {"mode",
       [](py::handle v, P& p) {
         std::string name;
         set_string(v, "mode", name);
         if (!v.is_none()) p.o.mode = sampling_mode_from_string(name, "mode");
       }},
      {"seed",
       [](py::handle v, P& p) {
         if (!v.is_none()) p.o.seed = as_seed(v, "seed");
       }},
      {"time_limit_ms",
       [](py::handle v, P& p) { set_double(v, "time_limit_ms", p.o.time_limit_ms); }},
      {"count", [](py::handle v, P& p) { set_int(v, "count", p.o.count); }},
      {"threads", [](py::handle v, P& p) { set_int(v, "threads", p.o.threads); }},
      {"split", [](py::handle v, P& p) { set_string(v, "split", p.o.walk.tree.split); }},
      {"estimator",
       [](py::handle v, P& p) { set_string(v, "estimator", p.o.walk.tree.estimator); }},
      {"bounder", [](py::handle v, P& p) { set_string(v, "bounder", p.o.walk.tree.bounder); }},
      {"sampler", [](py::handle v, P& p) { set_string(v, "sampler", p.o.walk.sampler); }},
      {"opportunistic", [](py::handle v, P& p) { set_int(v, "opportunistic", p.opportunistic); }},
      {"law",
       [](py::handle v, P& p) {
         std::string name;
         set_string(v, "law", name);
         if (v.is_none()) return;
         try {
           p.o.walk.law = walk_law_from_string(name, "law");
         } catch (const InvalidInput& e) {
           throw py::value_error(std::string("censor: ") + e.what());
         }
       }},
      {"node_budget",
       [](py::handle v, P& p) { set_int64(v, "node_budget", p.o.walk.tree.node_budget); }},
      {"max_proposals",
       [](py::handle v, P& p) { set_int64(v, "max_proposals", p.o.max_proposals); }},
      {"projection",
       [](py::handle v, P& p) {
         std::string name;
         set_string(v, "projection", name);
         if (!v.is_none()) p.o.projection = projection_method_from_string(name, "projection");
       }},
      {"auto_rejection_draws",
       [](py::handle v, P& p) { set_int64(v, "auto_rejection_draws", p.o.auto_rejection_draws); }}};
  return k;
}

// An options message ("walk.tree.split: ...") with the field named as its keyword ("split: ...").
std::string keyword_message(std::string why) {
  const auto colon = why.find(':');
  if (colon == std::string::npos) return why;
  if (const auto dot = why.rfind('.', colon); dot != std::string::npos) why.erase(0, dot + 1);
  return why;
}

CensoredSamplerOptions sampler_options(const py::kwargs& kw) {
  ParsedOptions p;
  const std::vector<Keyword>& known = keywords();
  for (const auto& [key, value] : kw) {
    Py_ssize_t size = 0;
    const char* text = PyUnicode_AsUTF8AndSize(key.ptr(), &size);  // kwargs keys are str
    if (text == nullptr) throw py::error_already_set();
    const std::string_view k(text, static_cast<std::size_t>(size));
    const auto it =
        std::find_if(known.begin(), known.end(), [&](const Keyword& w) { return w.name == k; });
    if (it == known.end()) {
      std::vector<std::string_view> names;
      for (const Keyword& w : known) names.push_back(w.name);
      throw py::value_error(
          fmt::format("censor: unknown keyword argument '{}' (known: lower, "
                      "upper, linear_network, {})",
                      k, fmt::join(names, ", ")));
    }
    it->set(value, p);
  }
  if (const std::string why = set_opportunistic_draws(p.o.walk, p.opportunistic); !why.empty())
    throw py::value_error("censor: " + why);
  if (const std::string why = p.o.validate(); !why.empty())
    throw py::value_error("censor: " + keyword_message(why));
  return p.o;
}

using Shape = std::vector<py::ssize_t>;
Shape per_action(py::ssize_t B, py::ssize_t K, bool squeeze) {
  return squeeze ? Shape{B} : Shape{B, K};
}

// The name lists, built once (tuples: shared by every result, immutable).
const py::tuple& source_names() {
  // Leaked on purpose: a static py::object would be released after the interpreter is gone.
  static const auto* t = new py::tuple(py::cast(enum_names<ActionSource>()));
  return *t;
}
const py::tuple& outcome_names() {
  static const auto* t = new py::tuple(py::cast(enum_names<SampleOutcome>()));
  return *t;
}

// The result dict's keys, made once (leaked, as the name tuples) rather than per call.
struct ResultKeys {
  py::str actions{"actions"}, cost{"cost"}, unsafe{"unsafe"}, source{"source"},
      source_names{"source_names"}, outcome{"outcome"}, outcome_names{"outcome_names"},
      log_density{"log_density"}, microseconds{"microseconds"}, safe_mass_lower{"safe_mass_lower"},
      safe_mass_upper{"safe_mass_upper"}, no_safe_action{"no_safe_action"},
      query_microseconds{"query_microseconds"}, mode{"mode"}, seed{"seed"};
};
const ResultKeys& result_keys() {
  static const auto* k = new ResultKeys;
  return *k;
}

// Output arrays, allocated with the GIL held and filled without it.
struct CensorOutputs {
  py::array_t<double> actions, cost, log_density, microseconds;
  py::array_t<std::int8_t> source, outcome;
  py::array_t<bool> unsafe;
  py::array_t<double> safe_lower, safe_upper, query_microseconds;
  py::array_t<bool> no_safe_action;

  // Per-action arrays are (B, K, ...) or, with `squeeze`, (B, ...): the same memory layout.
  CensorOutputs(py::ssize_t B, py::ssize_t K, py::ssize_t d, bool squeeze)
      : actions(new_array<double>(squeeze ? Shape{B, d} : Shape{B, K, d}, kNaN)),
        cost(new_array<double>(per_action(B, K, squeeze), kNaN)),
        log_density(new_array<double>(per_action(B, K, squeeze), kNaN)),
        microseconds(new_array<double>(per_action(B, K, squeeze), 0.0)),
        source(new_array<std::int8_t>(per_action(B, K, squeeze), -1)),
        outcome(new_array<std::int8_t>(per_action(B, K, squeeze), 0)),
        unsafe(new_array<bool>(per_action(B, K, squeeze), false)),
        safe_lower(new_array<double>({B}, kNaN)),
        safe_upper(new_array<double>({B}, kNaN)),
        query_microseconds(new_array<double>({B}, 0.0)),
        no_safe_action(new_array<bool>({B}, false)) {}

  // Row q from the query's result (C++ only: runs without the GIL).
  void fill(py::ssize_t q, py::ssize_t K, py::ssize_t d, const QueryResult& r, double limit) {
    const auto n = static_cast<py::ssize_t>(r.actions.size());
    for (py::ssize_t i = 0; i < K; ++i) {
      const py::ssize_t at = q * K + i;
      if (i >= n) {  // sampling stopped at an action without one: the rest share its outcome
        outcome.mutable_data()[at] = static_cast<std::int8_t>(r.stats.outcome);
        continue;
      }
      const ActionReport& a = r.actions[static_cast<std::size_t>(i)];
      outcome.mutable_data()[at] = static_cast<std::int8_t>(a.outcome);
      microseconds.mutable_data()[at] = a.counters.microseconds;
      if (a.outcome != SampleOutcome::kAction || a.action.size() != d) continue;
      Eigen::Map<Eigen::VectorXd>(actions.mutable_data() + at * d, d) = a.action;
      cost.mutable_data()[at] = a.cost;
      log_density.mutable_data()[at] = a.log_density;
      source.mutable_data()[at] = static_cast<std::int8_t>(a.source);
      unsafe.mutable_data()[at] = !(a.cost <= limit);
    }
    if (r.stats.tree) {
      safe_lower.mutable_data()[q] = r.stats.tree->interval.lower;
      safe_upper.mutable_data()[q] = r.stats.tree->interval.upper;
    }
    no_safe_action.mutable_data()[q] = r.stats.outcome == SampleOutcome::kNoSafeAction;
    query_microseconds.mutable_data()[q] = r.stats.microseconds;
  }

  py::dict to_dict(const CensoredSamplerOptions& o) {
    const ResultKeys& k = result_keys();
    py::dict d;
    d[k.actions] = actions;
    d[k.cost] = cost;
    d[k.unsafe] = unsafe;
    d[k.source] = source;
    d[k.source_names] = source_names();
    d[k.outcome] = outcome;
    d[k.outcome_names] = outcome_names();
    d[k.log_density] = log_density;
    d[k.microseconds] = microseconds;
    d[k.safe_mass_lower] = safe_lower;
    d[k.safe_mass_upper] = safe_upper;
    d[k.no_safe_action] = no_safe_action;
    d[k.query_microseconds] = query_microseconds;
    d[k.mode] = std::string(to_string(o.mode));
    d[k.seed] = o.seed;
    return d;
  }
};

py::dict censor(const std::shared_ptr<Network>& network, py::object states, py::object means,
                py::object stds_or_covariances, py::object limit, py::object lower,
                py::object upper, py::object linear_network, const py::kwargs& kw) {
  if (!network) throw py::value_error("censor: network is None");
  const CensoredSamplerOptions options = sampler_options(kw);
  const bool squeeze =
      !kw.contains("count") || py::reinterpret_borrow<py::object>(kw["count"]).is_none();
  std::shared_ptr<const Network> linear;
  if (!linear_network.is_none()) {
    if (!py::isinstance<Network>(linear_network))
      throw py::value_error("linear_network: expected a constellation.Network or None");
    linear = linear_network.cast<std::shared_ptr<Network>>();
  }
  const CensorInputs in =
      check_inputs(*network, states, means, stds_or_covariances, limit, lower, upper);
  const py::ssize_t B = in.B, K = options.count, d = in.d;
  CensorOutputs out(B, K, d, squeeze);
  {
    py::gil_scoped_release release;
    std::vector<Query> queries;
    queries.reserve(static_cast<std::size_t>(B));
    for (std::size_t q = 0; q < static_cast<std::size_t>(B); ++q)
      queries.push_back(make_entry(in, q, network, linear));
    const std::vector<QueryResult> results = sample_batch(queries, options);
    for (py::ssize_t q = 0; q < B; ++q)
      out.fill(q, K, d, results[static_cast<std::size_t>(q)], in.limits.data()[q]);
  }
  return out.to_dict(options);
}

}  // namespace

void bind_censor(py::module_& m) {
  const CensoredSamplerOptions defaults = censor_defaults();
  m.attr("source_names") = source_names();
  m.attr("outcome_names") = outcome_names();
  m.def("mode_names", &sampling_mode_names,
        "mode_names() -> list[str]\n\nThe censored sampler's modes (censor(mode=...)).");
  m.def(
      "default_mode", [] { return std::string(to_string(censor_defaults().mode)); },
      "default_mode() -> str\n\nThe mode censor() uses when mode is None: the C++ batch API's "
      "default (censor_defaults()).");
  const std::string doc = fmt::format(
      R"doc(censor(network, states, means, stds_or_covariances, limit, *, lower=None, upper=None,
       linear_network=None, mode=None, seed=None, time_limit_ms=None, count=None, threads=None,
       split=None, estimator=None, bounder=None, sampler=None, opportunistic=None, law=None,
       node_budget=None, max_proposals=None, projection=None, auto_rejection_draws=None) -> dict

The censored sampler over a batch of B states in one call: for each state q, actions from the
policy N(means[q], Σ_q) restricted to the root box and to predicted cost network(states[q], a)
<= limit[q]. The queries run in parallel (OpenMP, `threads`; 0/None = all cores) with the GIL
released; results are bit-identical for any thread count, and batch entry q with seed s equals
`constellation sample` on the same query with --seed s when q = 0 (entry q's random streams are
keyed by q).

Arguments:
  network              Network taking state ⊕ action (states first), cost = output 0.
  states               (B, s) array, or None when the network takes the action alone.
  means                (B, d) policy means.
  stds_or_covariances  (B, d) standard deviations (diagonal Σ) or (B, d, d) covariances.
  limit                the cost limit C: a number or a (B,) array.
  lower, upper         the root box: (d,) shared or (B, d) per state; None = mean ± 3.5 std.
  linear_network       Dalal et al.'s linear cost model state -> (c, g) for mode 'linear'.
  mode                 one of mode_names(); None = the C++ default (now '{}').
  seed                 keys every random stream (0 <= seed < 2^64); None = 0.
  time_limit_ms        per-action limit (0 = none); at the limit the least-unsafe draw is
                       returned with source 'fallback' (unsafe, flagged).
  count                actions per state; None = 1 and per-action arrays lose the count axis.
  split, estimator, bounder, sampler, opportunistic, law, node_budget, max_proposals,
  projection, auto_rejection_draws
                       the C++ options of the same names (CensoredSamplerOptions, its
                       walk and walk.tree; None = default);
                       `constellation sample --list` prints the accepted names.

Returns a dict of NumPy arrays (K = count; without count the K axis is dropped):
  actions (B, K, d) float64      NaN where there is no action
  cost (B, K)                    the network's cost of the action (evaluated)
  unsafe (B, K) bool             cost > limit (fallbacks; mode 'linear' when the model errs)
  source (B, K) int8             index into source_names (-1: no action)
  outcome (B, K) int8            index into outcome_names ('action', 'no-safe-action', 'budget');
                                 sampling of a state stops at its first non-action, whose
                                 outcome the remaining entries repeat
  log_density (B, K)             log-density of the action under the law the sampler used
  microseconds (B, K)            wall time of each action
  safe_mass_lower/upper (B,)     the constellation's certified interval of P(safe | box) after
                                 the state's last action (NaN for modes without a tree)
  no_safe_action (B,) bool       proven: no action in the box is safe
  query_microseconds (B,)        wall time per state, construction included
  source_names, outcome_names (tuples), mode, seed

Bad input (shapes, NaN/inf, a singular covariance, a box without mass, unknown names) raises
ValueError naming the argument and the batch entry.)doc",
      to_string(defaults.mode));
  m.def("censor", &censor, py::arg("network"), py::arg("states"), py::arg("means"),
        py::arg("stds_or_covariances"), py::arg("limit"), py::kw_only(),
        py::arg("lower") = py::none(), py::arg("upper") = py::none(),
        py::arg("linear_network") = py::none(), doc.c_str());
}

}  // namespace constellation::python
