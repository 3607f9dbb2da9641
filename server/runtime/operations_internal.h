#pragma once

// Private to server/runtime/operations*.cc: the running operation's working
// state. The operations are one class in three files: operations.cc (the
// registry, the worker, repeats and missions), operations_teach.cc (the
// teach requests and interrupted teaches) and operations_events.cc (what the
// loop's events do, one handler per kind, on the worker thread).

#include <cstdint>
#include <string>
#include <vector>

#include "server/runtime/operations.h"

namespace ltnav::server::runtime {

// The active operation's working state (Operations::active_, under its mu_).
struct Operations::Active {
  int64_t id = 0;
  OperationKind kind = OperationKind::kTeach;
  TeachParams teach;
  int64_t teach_id = 0;  // the library's checkpoint of this teach
  // Repeat and mission: the routes held in use, and the leg now driven.
  std::vector<RouteUse> uses;
  int64_t route_id = 0;
  bool reverse = false;
  int trim_levels = 0;
  int version = 0;
  int64_t leg_started_unix_ms = 0;
  // The run log of the leg now driven, written before the loop gets it
  // ("running"), ended by its kRepeatEnded; 0 when it could not be written.
  int64_t run_id = 0;
  bool loop_running = false;  // the loop has (or will get) the repeat
  bool paused = false;
  bool stop_requested = false;
  int legs_done = 0;
};

}  // namespace ltnav::server::runtime
