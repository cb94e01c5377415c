#include "constellation/bounds.hpp"

#include <fmt/format.h>

#include "constellation/deeppoly.hpp"
#include "constellation/error.hpp"

namespace constellation {
namespace {

// The methods of docs/design.md §5 "how to bound", by name.
struct NamedMethod {
  const char* name;
  DeepPolyOptions options;
};

std::vector<NamedMethod> methods() {
  DeepPolyOptions interval;
  interval.back_substitution = false;
  DeepPolyOptions deeppoly;
  DeepPolyOptions deeppoly_lp;
  deeppoly_lp.lp_output = true;
  deeppoly_lp.lp_current_layer = true;
  return {{"interval", interval}, {"deeppoly", deeppoly}, {"deeppoly-lp", deeppoly_lp}};
}

}  // namespace

std::vector<std::string> bounder_names() {
  std::vector<std::string> names;
  for (const auto& m : methods()) names.emplace_back(m.name);
  return names;
}

std::unique_ptr<Bounder> make_bounder(std::string_view name) {
  for (const auto& m : methods())
    if (name == m.name) return std::make_unique<DeepPolyBounder>(m.options);
  throw InvalidInput(
      fmt::format("bounding method '{}' is not one of {}", name, fmt::join(bounder_names(), ", ")));
}

OutputBounds bound_over_box(const Network& net, const Box& box, const Bounder& bounder) {
  if (box.dim() != net.input_size())
    throw InvalidInput(fmt::format("box has dimension {} but the network has {} inputs", box.dim(),
                                   net.input_size()));
  Box checked = Box::validated(box.lower, box.upper, "box");
  const Star root = Star::root(net, std::move(checked)).advanced_to_split(net);
  return bounder.bound(net, root);
}

}  // namespace constellation
