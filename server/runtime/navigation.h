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
  // Checkpoint every viewframe (a LoopEvent::kTeachCheckpoint with a copy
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

// From the loop thread to the operations worker (LoopEventSink).
struct LoopEvent {
  enum class Kind {
    kTeachCheckpoint,  // a viewframe was added; `map` is a copy
    kTeachFinished,    // `map` is the finished route
    kTeachFailed,      // `message` says why; nothing to save
    kTeachCancelled,
    kRepeatStarted,
    kRepeatPaused,     // by an e-stop (`message`)
    kRepeatEnded,      // `outcome`: reached, lost or aborted
  };
  Kind kind = Kind::kTeachFailed;
  int64_t operation_id = 0;
  std::shared_ptr<engine::LtMap> map;
  std::string message;
  std::string outcome;
  std::string metrics_json;          // kRepeatEnded
  std::vector<uint8_t> trace;        // kRepeatEnded: decimated telemetry, JSON
  int viewframes_reached = 0;        // kRepeatEnded
  int viewframe_count = 0;
};

// Called on the loop thread; must queue and return at once.
using LoopEventSink = std::function<void(LoopEvent)>;

}  // namespace ltnav::server::runtime
