#pragma once

// One operation of the API (teach, repeat or mission) as the registry in
// operations.h keeps it: what it is, where it stands, and what it produced.
// Kinds and states are enums; their spelling in the API, the stream and the
// logs comes from the Name/Parse pairs below and nowhere else.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "engine/common/result.h"
#include "server/runtime/navigation.h"

namespace ltnav::server::runtime {

enum class OperationKind { kTeach, kRepeat, kMission };

// An operation is running, paused or has ended (succeeded, failed,
// cancelled). A mission's legs use the same states, and start pending;
// an operation is never pending (it starts running), a leg never paused.
enum class OperationState {
  kPending,
  kRunning,
  kPaused,
  kSucceeded,
  kFailed,
  kCancelled,
};

// "teach", "repeat", "mission".
std::string_view OperationKindName(OperationKind kind);
std::optional<OperationKind> ParseOperationKind(std::string_view name);
// "pending", "running", "paused", "succeeded", "failed", "cancelled".
std::string_view OperationStateName(OperationState state);
std::optional<OperationState> ParseOperationState(std::string_view name);

constexpr bool IsTerminal(OperationState state) {
  return state == OperationState::kSucceeded ||
         state == OperationState::kFailed ||
         state == OperationState::kCancelled;
}

struct OperationLeg {
  int64_t route_id = 0;
  bool reverse = false;
  OperationState state = OperationState::kPending;
  // The mission's memory budget, percent of the route's bytes: the leg
  // repeats an in-memory copy pruned by value to it (the stored route
  // stays). Once the leg ran: the bytes of the map it repeated and what
  // the followability prediction said of it.
  std::optional<double> budget_pct;
  int64_t map_bytes = 0;
  std::optional<double> predicted_success;
};

// What an operation produced; server/api spells it (proto/schemas/
// operation.json, `result`).
// A teach that succeeded: the route it saved.
struct TeachResult {
  int64_t route_id = 0;
  int viewframes = 0;
  int64_t landmarks = 0;
  int64_t bytes = 0;  // MemoryUsage::total_bytes
};
// A repeat that ran (whatever its outcome), or one leg of a mission.
struct RepeatResult {
  RepeatOutcome outcome = RepeatOutcome::kAborted;
  int64_t route_id = 0;
  std::optional<int64_t> run_id;  // none when its run log was not written
  int viewframes_reached = 0;
  int viewframe_count = 0;
  RepeatMetrics metrics;
};
// A mission: its legs' results so far, in order.
struct MissionResult {
  std::vector<RepeatResult> legs;
};
// std::monostate: nothing yet (a teach until it saved its route, a repeat
// until it ended, a mission until its first leg ended).
using OperationResult =
    std::variant<std::monostate, TeachResult, RepeatResult, MissionResult>;

struct Operation {
  int64_t id = 0;
  OperationKind kind = OperationKind::kTeach;
  OperationState state = OperationState::kRunning;
  int64_t created_unix_ms = 0;
  int64_t updated_unix_ms = 0;
  double progress = 0.0;  // 0..1
  std::string message;
  std::optional<int64_t> route_id;
  OperationResult result;
  std::optional<engine::Error> error;
  std::vector<OperationLeg> legs;  // mission only
  int leg = -1;                    // mission: the leg running
  bool terminal() const { return IsTerminal(state); }
};

}  // namespace ltnav::server::runtime
