#pragma once

// What the robot loop needs to teach and repeat: the requests the
// operations layer hands to the loop, and the events the loop hands back.
// The loop never touches SQLite: a map to repeat is loaded (and trimmed) by
// a worker and arrives here; a taught map leaves in a LoopEvent for a worker
// to save. Plain values, shared by pointer through the bounded queue.

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "engine/ltmap/lt_map.h"
#include "engine/teach_repeat/repeater.h"
#include "engine/teach_repeat/teacher.h"

namespace ltnav::server::runtime {

struct TeachRequest {
  int64_t operation_id = 0;
  std::string name;
  engine::TeacherOptions options;  // passed Validate()
  uint64_t seed = 1;
  // Checkpoint every viewframe (a loop_event::TeachCheckpoint with a copy
  // of the map) so a crash loses at most the last one.
  bool checkpoint = true;
  // Set: continue this interrupted teach (Teacher::Resume) instead of
  // starting a new map. Viewframes added then carry no position.
  std::shared_ptr<const engine::LtMap> resume_from;
};

struct RepeatRequest {
  int64_t operation_id = 0;
  int64_t route_id = 0;
  std::string route_name;
  std::shared_ptr<const engine::LtMap> map;  // complete, trimmed already
  engine::RepeaterOptions options;           // passed Validate()
  uint64_t seed = 1;
};

// How a repeat ended. The names are how the run log and the API spell it.
enum class RepeatOutcome {
  kReached,  // the goal was reached
  kLost,     // the repeater gave up (lost for longer than its timeout)
  kAborted,  // stopped by the operator or the server
  kRefused,  // never started: the robot was busy or e-stopped
  kBlocked,  // the base stalled, backed off and stalled again: something
             // (a closed door, a wall, a person who stays) holds it
};
constexpr std::string_view RepeatOutcomeName(RepeatOutcome outcome) {
  switch (outcome) {
    case RepeatOutcome::kReached:
      return "reached";
    case RepeatOutcome::kLost:
      return "lost";
    case RepeatOutcome::kAborted:
      return "aborted";
    case RepeatOutcome::kRefused:
      return "refused";
    case RepeatOutcome::kBlocked:
      return "blocked";
  }
  return "aborted";
}

// What a repeat measured, for its run log and the operation's result.
struct RepeatMetrics {
  double duration_s = 0.0;  // on the loop's clock
  int frames = 0;           // repeat frames stepped
  int switches = 0;         // viewframe switches
  int lost_frames = 0;      // frames lost or searching
  double mean_matches = 0.0;
  int viewframes_reached = 0;
  int viewframe_count = 0;
  double distance_m = 0.0;  // by odometry
};

// What the loop hands the operations worker (LoopEventSink), one payload
// type per kind: each carries exactly what its kind has.
namespace loop_event {

// A viewframe was added; `map` is a copy of the map so far.
struct TeachCheckpoint {
  std::shared_ptr<engine::LtMap> map;
  int viewframe_count = 0;
};
// `map` is the finished route, to save.
struct TeachFinished {
  std::shared_ptr<engine::LtMap> map;
};
// Nothing to save. `server_stopped`: the loop stopped under the teach, whose
// checkpoints stay as an interrupted teach; otherwise `reason` says why.
struct TeachFailed {
  std::string reason;
  bool server_stopped = false;
};
struct TeachCancelled {};
struct RepeatStarted {};
// The loop paused a running repeat: the e-stop, or a fault (`fault` says
// which; empty for the e-stop).
struct RepeatPaused {
  bool estop = false;
  std::string fault;
};
struct RepeatEnded {
  RepeatOutcome outcome = RepeatOutcome::kAborted;
  std::string reason;          // kRefused: why the robot would not start it
  RepeatMetrics metrics;       // all zero for kRefused
  std::vector<uint8_t> trace;  // decimated telemetry, stored form (run_trace.h)
  int viewframes_reached = 0;
  int viewframe_count = 0;
};

using Payload =
    std::variant<TeachCheckpoint, TeachFinished, TeachFailed, TeachCancelled,
                 RepeatStarted, RepeatPaused, RepeatEnded>;

}  // namespace loop_event

struct LoopEvent {
  int64_t operation_id = 0;  // the operation the event is about
  loop_event::Payload payload;
};

// Called on the loop thread; must queue and return at once.
using LoopEventSink = std::function<void(LoopEvent)>;

}  // namespace ltnav::server::runtime
