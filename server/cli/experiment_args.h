#pragma once

// The flags of `ltnav experiment` (server/cli/experiment_command.h): what
// they mean, how they are read and checked.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "drivers/sim/change.h"
#include "drivers/sim/experiment.h"
#include "engine/ltmap/lt_map_value.h"
#include "engine/teach_repeat/repeater.h"

namespace ltnav::server {

enum class CameraKind { kBearing, kRender };

struct ExperimentArgs {
  std::string world;
  std::vector<int> trims;  // levels cut; empty: every level of the map
  // Instead of trims: percent of the untrimmed map's exported bytes.
  std::vector<double> budgets_pct;
  drivers::sim::PruneMethod prune = drivers::sim::PruneMethod::kValue;
  bool prune_given = false;
  // Value pruning's hard floors per viewframe (engine::ValueOptions):
  // what the end node's homing values must sum to, and the valid
  // landmarks its branch keeps. Default: the engine's.
  double homing_value_floor = engine::ValueOptions{}.homing_value_floor;
  int branch_floor = engine::ValueOptions{}.branch_floor;
  // Where the homing floors exceed the budget, how far they give way to
  // value (engine::ValueOptions::floor_share). Default: the engine's.
  double floor_share = engine::ValueOptions{}.floor_share;
  bool floors_given = false;
  // Value pruning may merge viewframes by cutting up to this many whole
  // levels first, where the prediction rates that better.
  int max_level_cuts = drivers::sim::ExperimentOptions{}.max_level_cuts;
  engine::RepeatDirection direction = engine::RepeatDirection::kForward;
  int seeds = 1;
  int64_t seed_base = 1;
  CameraKind camera = CameraKind::kBearing;
  double start_offset_m = 0.3;
  double start_yaw_deg = 15.0;
  drivers::sim::ChangeLevel change = drivers::sim::ChangeLevel::kNone;
  std::vector<std::string> without;  // realism parts switched off
  // The Repeater's reaction to the base's stall (RepeaterOptions): held
  // this long it backs off, and after this many back-offs on a leg it ends
  // blocked. Default: the engine's.
  double stall_timeout_s =
      engine::ToSeconds(engine::RepeaterOptions{}.stall_timeout);
  int stall_retries = engine::RepeaterOptions{}.stall_retries;
  // Held, it first stops and waits this long (0: backs off at once), and
  // a stall the wheels slid this far along is a graze.
  double stall_yield_s =
      engine::ToSeconds(engine::RepeaterOptions{}.stall_yield);
  double stall_slide_m = engine::RepeaterOptions{}.stall_slide_m;
  // How long a simulated person who cannot pass the robot holds its
  // ground before it turns back (PeopleOptions::patience_s).
  double people_patience_s = drivers::sim::PeopleOptions{}.patience_s;
  bool json = false;
  // Teach and cut the maps, print what the prediction says of each, and
  // repeat none of them.
  bool predict_only = false;
  std::string plot;
};

// Reads the flags into `out`: nullopt to run, else the exit code (0 after
// --help, 2 on bad usage with a message on stderr naming the flag).
std::optional<int> ParseExperimentArgs(const std::vector<std::string>& args,
                                       ExperimentArgs& out);

// Switches `part` of a --change level off (--without): one of
// descriptors, relight, furniture, people, noise, mirror, tilt, latency.
void SwitchOff(const std::string& part, drivers::sim::ChangeOptions& c);

}  // namespace ltnav::server
