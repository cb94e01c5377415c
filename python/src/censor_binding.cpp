// censor(): the censored sampler (censored_sampler.hpp) over a batch of states in one call —
// one query per state, sample_batch() over them on OpenMP threads with the GIL released.
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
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
  std::vector<double> limits;         // B entries (a scalar limit is broadcast)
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
  if (PyFloat_CheckExact(limit.ptr())) {  // the common case: no NumPy array to make
    const double v = PyFloat_AS_DOUBLE(limit.ptr());
    if (!std::isfinite(v))
      throw py::value_error(fmt::format("limit is {} (it must be finite)",
                                        std::isnan(v) ? "nan" : (v > 0 ? "inf" : "-inf")));
    in.limits.assign(static_cast<std::size_t>(B), v);
  } else {
    const Array lim = as_array_any_rank(limit, "limit", {{}, {{"B", B}}});
    const double* p = lim.data();
    if (lim.ndim() == 0)
      in.limits.assign(static_cast<std::size_t>(B), p[0]);
    else
      in.limits.assign(p, p + B);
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
    return make_query(net, std::move(state), std::move(policy), std::move(box), in.limits[q_index],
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

// What the keyword arguments ask for: the sampler's options, whether the count axis is kept,
// and the caller's output arrays (`out`, or None).
struct CallOptions {
  ParsedOptions parsed;  // the batch API's defaults; None leaves them
  bool squeeze = true;   // count not given: per-action arrays lose the count axis
  py::handle out;        // borrowed from kwargs; null or None: allocate the outputs
};

// The arguments of censor() by name, then the options. censor() is bound as (*args, **kwargs)
// and reads them here in one pass: pybind11's dispatcher would look every named argument up in
// the keyword dict by a freshly made string at every call (8 lookups, and a copy of the dict
// when one is found), a tenth of the Python layer's cost on a batch of 16.
constexpr std::array<std::string_view, 8> kNamed{
    "network", "states", "means", "stds_or_covariances",
    "limit",   "lower",  "upper", "linear_network"};
constexpr std::size_t kPositional = 5;  // the rest are keyword-only
struct CallArgs {
  std::array<py::handle, kNamed.size()> named{};  // borrowed; null: not given
  CallOptions options;
  py::handle get(std::size_t i) const { return named[i] ? named[i] : py::handle(Py_None); }
};

CallArgs parse_call(const py::args& args, const py::kwargs& kw) {
  CallArgs c;
  if (args.size() > kPositional)
    throw py::type_error(
        fmt::format("censor() takes {} positional arguments but {} were given (lower, upper, "
                    "linear_network and the options are keyword-only)",
                    kPositional, args.size()));
  for (std::size_t i = 0; i < args.size(); ++i) c.named[i] = args[i];
  CallOptions& o = c.options;
  const std::vector<Keyword>& known = keywords();
  for (const auto& [key, value] : kw) {
    Py_ssize_t size = 0;
    const char* text = PyUnicode_AsUTF8AndSize(key.ptr(), &size);  // kwargs keys are str
    if (text == nullptr) throw py::error_already_set();
    const std::string_view k(text, static_cast<std::size_t>(size));
    if (const auto at = std::find(kNamed.begin(), kNamed.end(), k); at != kNamed.end()) {
      py::handle& slot = c.named[static_cast<std::size_t>(at - kNamed.begin())];
      if (slot) throw py::type_error(fmt::format("censor() got multiple values for '{}'", k));
      slot = value;
      continue;
    }
    if (k == "out") {
      o.out = value;
      continue;
    }
    const auto it =
        std::find_if(known.begin(), known.end(), [&](const Keyword& w) { return w.name == k; });
    if (it == known.end()) {
      std::vector<std::string_view> names;
      for (const Keyword& w : known) names.push_back(w.name);
      throw py::value_error(
          fmt::format("censor: unknown keyword argument '{}' (known: lower, "
                      "upper, linear_network, {}, out)",
                      k, fmt::join(names, ", ")));
    }
    it->set(value, o.parsed);
    if (k == "count" && !value.is_none()) o.squeeze = false;
  }
  for (std::size_t i = 0; i < kPositional; ++i)
    if (!c.named[i])
      throw py::type_error(fmt::format("censor() missing required argument '{}'", kNamed[i]));
  CensoredSamplerOptions& options = o.parsed.o;
  if (const std::string why = set_opportunistic_draws(options.walk, o.parsed.opportunistic);
      !why.empty())
    throw py::value_error("censor: " + why);
  if (const std::string why = options.validate(); !why.empty())
    throw py::value_error("censor: " + keyword_message(why));
  return c;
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

// The mode's name as a Python string, one per mode, made once (leaked, as the name tuples).
py::handle mode_name(SamplingMode mode) {
  static const auto* names = [] {
    auto* v = new std::vector<py::str>;
    for (const std::string& name : enum_names<SamplingMode>()) v->emplace_back(name);
    return v;
  }();
  return (*names)[static_cast<std::size_t>(mode)];
}

// One output array: the Python object and its data, written without the GIL.
template <typename T>
struct Output {
  // A py::object, not a py::array_t: array_t's default constructor makes an empty NumPy array.
  py::object array;
  T* data = nullptr;

  // A new C-contiguous array (its entries are set by CensorOutputs::reset).
  void allocate(std::initializer_list<py::ssize_t> shape) {
    py::array_t<T> a = new_uninitialized<T>(shape);
    data = a.mutable_data();
    array = std::move(a);
  }
  // The caller's array out[key]: exactly this dtype and shape, C-contiguous, aligned, writeable.
  void borrow(py::handle out, const py::str& key, const char* dtype, const Shape& shape) {
    PyObject* v = PyDict_GetItemWithError(out.ptr(), key.ptr());  // borrowed
    if (v == nullptr) {
      if (PyErr_Occurred()) throw py::error_already_set();
      throw py::value_error(
          fmt::format("out: has no entry '{}' (pass the dict an earlier censor() call returned)",
                      std::string(key)));
    }
    const py::handle h(v);
    const auto wrong = [&](std::string_view why) {
      return py::value_error(
          fmt::format("out['{}']: {}; expected a C-contiguous writeable {} "
                      "array of shape {}",
                      std::string(key), why, dtype, shape_text(shape)));
    };
    if (!py::array_t<T>::check_(h)) throw wrong("not an array of this dtype");
    auto a = py::reinterpret_borrow<py::array_t<T>>(h);
    if (a.ndim() != static_cast<py::ssize_t>(shape.size()) ||
        !std::equal(shape.begin(), shape.end(), a.shape()))
      throw wrong("shape " + shape_string(a));
    if (!(a.flags() & py::array::c_style) || !a.writeable() ||
        reinterpret_cast<std::uintptr_t>(a.data()) % alignof(T) != 0)
      throw wrong("not C-contiguous, aligned and writeable");
    data = a.mutable_data();
    array = std::move(a);
  }
  static std::string shape_text(const Shape& shape) {
    std::string s = "(";
    for (std::size_t k = 0; k < shape.size(); ++k) s += (k ? ", " : "") + std::to_string(shape[k]);
    return s + (shape.size() == 1 ? ",)" : ")");
  }
};

// The result's arrays: new ones, or the caller's (`out`), checked with the GIL held; reset to
// "no result" and filled without it, after the queries were built (so an output array that
// is also an input is read before it is written).
struct CensorOutputs {
  Output<double> actions, cost, log_density, microseconds;
  Output<std::int8_t> source, outcome;
  Output<bool> unsafe;
  Output<double> safe_lower, safe_upper, query_microseconds;
  Output<bool> no_safe_action;
  py::ssize_t B, K, d;

  // Per-action arrays are (B, K, ...) or, with `squeeze`, (B, ...): the same memory layout.
  CensorOutputs(py::ssize_t B_, py::ssize_t K_, py::ssize_t d_, bool squeeze, py::handle out)
      : B(B_), K(K_), d(d_) {
    if (out.is_none()) {
      if (squeeze) {
        actions.allocate({B, d});
        for (Output<double>* o : {&cost, &log_density, &microseconds}) o->allocate({B});
        source.allocate({B});
        outcome.allocate({B});
        unsafe.allocate({B});
      } else {
        actions.allocate({B, K, d});
        for (Output<double>* o : {&cost, &log_density, &microseconds}) o->allocate({B, K});
        source.allocate({B, K});
        outcome.allocate({B, K});
        unsafe.allocate({B, K});
      }
      for (Output<double>* o : {&safe_lower, &safe_upper, &query_microseconds}) o->allocate({B});
      no_safe_action.allocate({B});
      return;
    }
    const Shape act = squeeze ? Shape{B, d} : Shape{B, K, d};
    const Shape per = per_action(B, K, squeeze);
    const Shape state{B};
    if (!PyDict_Check(out.ptr()))
      throw py::value_error(
          "out: expected a dict of output arrays (the result of an earlier censor() call) or None");
    const ResultKeys& k = result_keys();
    actions.borrow(out, k.actions, "float64", act);
    cost.borrow(out, k.cost, "float64", per);
    log_density.borrow(out, k.log_density, "float64", per);
    microseconds.borrow(out, k.microseconds, "float64", per);
    source.borrow(out, k.source, "int8", per);
    outcome.borrow(out, k.outcome, "int8", per);
    unsafe.borrow(out, k.unsafe, "bool", per);
    safe_lower.borrow(out, k.safe_mass_lower, "float64", state);
    safe_upper.borrow(out, k.safe_mass_upper, "float64", state);
    query_microseconds.borrow(out, k.query_microseconds, "float64", state);
    no_safe_action.borrow(out, k.no_safe_action, "bool", state);
  }

  // Every entry to "no result" (C++ only: runs without the GIL).
  void reset() {
    const std::size_t n = static_cast<std::size_t>(B * K), b = static_cast<std::size_t>(B);
    std::fill_n(actions.data, n * static_cast<std::size_t>(d), kNaN);
    std::fill_n(cost.data, n, kNaN);
    std::fill_n(log_density.data, n, kNaN);
    std::fill_n(microseconds.data, n, 0.0);
    std::fill_n(source.data, n, std::int8_t{-1});
    std::fill_n(outcome.data, n, std::int8_t{0});
    std::fill_n(unsafe.data, n, false);
    std::fill_n(safe_lower.data, b, kNaN);
    std::fill_n(safe_upper.data, b, kNaN);
    std::fill_n(query_microseconds.data, b, 0.0);
    std::fill_n(no_safe_action.data, b, false);
  }

  // Row q from the query's result (C++ only: runs without the GIL).
  void fill(py::ssize_t q, const QueryResult& r, double limit) {
    const auto n = static_cast<py::ssize_t>(r.actions.size());
    for (py::ssize_t i = 0; i < K; ++i) {
      const py::ssize_t at = q * K + i;
      if (i >= n) {  // sampling stopped at an action without one: the rest share its outcome
        outcome.data[at] = static_cast<std::int8_t>(r.stats.outcome);
        continue;
      }
      const ActionReport& a = r.actions[static_cast<std::size_t>(i)];
      outcome.data[at] = static_cast<std::int8_t>(a.outcome);
      microseconds.data[at] = a.counters.microseconds;
      if (a.outcome != SampleOutcome::kAction || a.action.size() != d) continue;
      Eigen::Map<Eigen::VectorXd>(actions.data + at * d, d) = a.action;
      cost.data[at] = a.cost;
      log_density.data[at] = a.log_density;
      source.data[at] = static_cast<std::int8_t>(a.source);
      unsafe.data[at] = !(a.cost <= limit);
    }
    if (r.stats.tree) {
      safe_lower.data[q] = r.stats.tree->interval.lower;
      safe_upper.data[q] = r.stats.tree->interval.upper;
    }
    no_safe_action.data[q] = r.stats.outcome == SampleOutcome::kNoSafeAction;
    query_microseconds.data[q] = r.stats.microseconds;
  }

  // The result: every key set in `d` (a new dict, or the caller's `out`).
  py::dict to_dict(py::dict d, const CensoredSamplerOptions& o) {
    const ResultKeys& k = result_keys();
    const auto set = [&](const py::str& key, py::handle value) {  // no generic __setitem__
      if (PyDict_SetItem(d.ptr(), key.ptr(), value.ptr()) != 0) throw py::error_already_set();
    };
    set(k.actions, actions.array);
    set(k.cost, cost.array);
    set(k.unsafe, unsafe.array);
    set(k.source, source.array);
    set(k.source_names, source_names());
    set(k.outcome, outcome.array);
    set(k.outcome_names, outcome_names());
    set(k.log_density, log_density.array);
    set(k.microseconds, microseconds.array);
    set(k.safe_mass_lower, safe_lower.array);
    set(k.safe_mass_upper, safe_upper.array);
    set(k.no_safe_action, no_safe_action.array);
    set(k.query_microseconds, query_microseconds.array);
    set(k.mode, mode_name(o.mode));
    set(k.seed, py::int_(o.seed));
    return d;
  }
};

py::dict censor(const py::args& args, const py::kwargs& kw) {
  const CallArgs call = parse_call(args, kw);
  const CensoredSamplerOptions& options = call.options.parsed.o;
  const py::handle network_arg = call.get(0);
  if (network_arg.is_none()) throw py::value_error("censor: network is None");
  if (!py::isinstance<Network>(network_arg))
    throw py::type_error(
        fmt::format("censor(): network: expected a constellation.Network, got {}",
                    py::str(py::type::handle_of(network_arg)).cast<std::string>()));
  const auto network = network_arg.cast<std::shared_ptr<Network>>();
  std::shared_ptr<const Network> linear;
  if (const py::handle linear_network = call.get(7); !linear_network.is_none()) {
    if (!py::isinstance<Network>(linear_network))
      throw py::value_error("linear_network: expected a constellation.Network or None");
    linear = linear_network.cast<std::shared_ptr<Network>>();
  }
  const CensorInputs in = check_inputs(*network, call.get(1), call.get(2), call.get(3), call.get(4),
                                       call.get(5), call.get(6));
  const py::ssize_t B = in.B;
  const py::handle out = call.options.out ? call.options.out : py::handle(Py_None);
  CensorOutputs outputs(B, options.count, in.d, call.options.squeeze, out);
  {
    py::gil_scoped_release release;
    std::vector<Query> queries;
    queries.reserve(static_cast<std::size_t>(B));
    for (std::size_t q = 0; q < static_cast<std::size_t>(B); ++q)
      queries.push_back(make_entry(in, q, network, linear));
    outputs.reset();
    const std::vector<QueryResult> results = sample_batch(queries, options);
    for (py::ssize_t q = 0; q < B; ++q)
      outputs.fill(q, results[static_cast<std::size_t>(q)], in.limits[static_cast<std::size_t>(q)]);
  }
  return outputs.to_dict(out.is_none() ? py::dict() : py::reinterpret_borrow<py::dict>(out),
                         options);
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
       node_budget=None, max_proposals=None, projection=None, auto_rejection_draws=None,
       out=None) -> dict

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
  out                  None, or the dict an earlier call with the same B, d and count returned:
                       the results are written into its arrays (no new arrays) and that dict
                       is returned, every entry set as without `out`. Each array must have
                       the dtype and shape below, be C-contiguous and writeable.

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
  // The docstring's first line is the signature (pybind11's would read censor(*args, **kwargs)).
  py::options no_signature;
  no_signature.disable_function_signatures();
  m.def("censor", &censor, doc.c_str());
}

}  // namespace constellation::python
