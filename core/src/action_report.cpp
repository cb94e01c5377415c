#include "constellation/action_report.hpp"

namespace constellation {

std::string_view to_string(ActionSource s) {
  switch (s) {
    case ActionSource::kSafeNode:
      return "safe-node";
    case ActionSource::kLeaf:
      return "leaf";
    case ActionSource::kOpportunistic:
      return "opportunistic";
    case ActionSource::kFallback:
      return "fallback";
    case ActionSource::kRejection:
      return "rejection";
    case ActionSource::kLinear:
      return "linear";
    case ActionSource::kNone:
      return "none";
  }
  return "unknown";
}

std::string_view to_string(SampleOutcome s) {
  switch (s) {
    case SampleOutcome::kAction:
      return "action";
    case SampleOutcome::kNoSafeAction:
      return "no-safe-action";
    case SampleOutcome::kBudget:
      return "budget";
  }
  return "unknown";
}

}  // namespace constellation
