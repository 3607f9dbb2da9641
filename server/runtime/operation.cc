#include "server/runtime/operation.h"

#include <array>

namespace ltnav::server::runtime {
namespace {

constexpr std::array kKinds = {OperationKind::kTeach, OperationKind::kRepeat,
                               OperationKind::kMission};
constexpr std::array kStates = {
    OperationState::kPending, OperationState::kRunning,
    OperationState::kPaused,  OperationState::kSucceeded,
    OperationState::kFailed,  OperationState::kCancelled};

}  // namespace

std::string_view OperationKindName(OperationKind kind) {
  switch (kind) {
    case OperationKind::kTeach:
      return "teach";
    case OperationKind::kRepeat:
      return "repeat";
    case OperationKind::kMission:
      return "mission";
  }
  return "teach";
}

std::optional<OperationKind> ParseOperationKind(std::string_view name) {
  for (OperationKind kind : kKinds) {
    if (OperationKindName(kind) == name) return kind;
  }
  return std::nullopt;
}

std::string_view OperationStateName(OperationState state) {
  switch (state) {
    case OperationState::kPending:
      return "pending";
    case OperationState::kRunning:
      return "running";
    case OperationState::kPaused:
      return "paused";
    case OperationState::kSucceeded:
      return "succeeded";
    case OperationState::kFailed:
      return "failed";
    case OperationState::kCancelled:
      return "cancelled";
  }
  return "failed";
}

std::optional<OperationState> ParseOperationState(std::string_view name) {
  for (OperationState state : kStates) {
    if (OperationStateName(state) == name) return state;
  }
  return std::nullopt;
}

}  // namespace ltnav::server::runtime
