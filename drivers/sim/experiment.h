#pragma once

// The teach/repeat experiment of paper §VI on the simulator: a
// scripted operator drives a world's teach path by pure pursuit while the
// engine's Teacher learns it; then, for each trim level, a fresh robot repeats
// the pruned map with the Repeater alone, forward from the route's start or in
// reverse from its end back to the origin (the paper's outdoor homing). Ground
// truth (the simulator's robot pose) is read only to score the runs, never
// given to the Repeater: viewframe error and path error as in §VI-A.
//
// The simulation runs as fast as the CPU allows: no pacer, simulated time
// only. The camera is pluggable (CameraFactory): the default is the
// simulator's bearing camera (SimCamera); a rendered-image camera that runs
// the vision front-end can stand in for it.
//
// Frames: "world" is the world file's frame; the route frame is the body
// frame at the first teach frame (drivers/README.md). Paths are stored in the
// world frame, for plotting over the world's landmarks.

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "drivers/base.h"
#include "drivers/camera.h"
#include "drivers/clock.h"
#include "drivers/sim/change.h"
#include "drivers/sim/pure_pursuit.h"
#include "drivers/sim/simulator.h"
#include "drivers/sim/world.h"
#include "engine/common/angles.h"
#include "engine/common/result.h"
#include "engine/ltmap/lt_map.h"
#include "engine/ltmap/lt_map_value.h"
#include "engine/teach_repeat/repeater.h"
#include "engine/teach_repeat/teacher.h"

namespace ltnav::drivers::sim {

// Makes the camera of one run over `simulator`; both it and `clock` outlive
// the camera. `clock` reads the simulator's time (no wall clock: the run is
// as fast as the CPU allows), for a camera that stamps its own frames, such
// as one that renders images and runs the vision front-end. After each
// successful Next(), the simulator's robot pose must be the pose the frame
// was taken at (SimCamera: the simulator advances to the frame time and
// stops there).
using CameraFactory = std::function<std::unique_ptr<CameraSource>(
    Simulator& simulator, const Clock& clock)>;

// The default CameraFactory: the simulator's bearing camera, unpaced.
std::unique_ptr<CameraSource> MakeSimCamera(Simulator& simulator,
                                            const Clock& clock);

// Simulated time as a Clock. Reads the simulator without a lock: call Now()
// only from the thread that steps the simulator (the experiment's one
// thread), an exception to Clock's thread-safety.
class SimulatedClock final : public Clock {
 public:
  explicit SimulatedClock(const Simulator& simulator) : simulator_(simulator) {}
  engine::Timestamp Now() const override { return simulator_.now(); }

 private:
  const Simulator& simulator_;
};

struct ExperimentOptions {
  SimulatorOptions simulator;
  PurePursuitOptions operator_options;  // the scripted teach operator
  engine::TeacherOptions teacher;
  // Its `direction` is overwritten by Repeat()'s argument.
  engine::RepeaterOptions repeater;
  std::string teach_path;  // the world's teach path; "" = its first
  // Teaching that has not finished the path by then fails.
  double teach_limit_s = 900.0;
  // A repeat gives up after this many times the teach duration.
  double repeat_time_factor = 3.0;
  // A repeat ends when the Repeater is finished (goal reached, the search
  // gave up, or blocked), and also when it has not been following (lost,
  // searching) for this long.
  double stalled_limit_s = 120.0;
  // The base's stall (Odometry::stalled_since: the disc pushed against the
  // geometry or a person) goes to Repeater::Step, as the server's robot loop
  // hands it on: the Repeater backs off and ends blocked when held again
  // (RepeaterOptions::stall_timeout). false: the repeat never hears of it
  // and pushes on (`ltnav experiment --without stall`).
  bool report_stalls = true;
  // A goal the Repeater announces counts as reached only when the robot
  // truly is within this distance of the goal viewframe's recorded position
  // (a map pruned to its root gives the goal the start's landmarks, and the
  // Repeater announces it at once).
  double goal_tolerance_m = 0.5;
  CameraFactory camera;  // empty: MakeSimCamera
  // Where a repeat starts: the taught start (forward) or end (reverse)
  // moved by an offset drawn uniformly in a disc of this radius and turned
  // by a yaw drawn uniformly in ±start_yaw_rad, per run from the repeat
  // seed. A real operator never puts the robot back exactly where teaching
  // began. 0 and 0: exactly the taught pose.
  double start_offset_m = 0.3;
  double start_yaw_rad = engine::DegToRad(15.0);
  // A start where the robot's disc (RobotOptions::radius_m) comes closer
  // than this to the solid geometry of the scene the repeat finds (walls,
  // furniture as moved, trees, façades, obstacles) is drawn again: the
  // robot never starts inside anything.
  double start_clearance_m = 0.05;
  // What differs between teach and repeat and from the nominal sensor
  // (drivers/sim/change.h; ChangeFor(level) for `--change`). Default: none.
  ChangeOptions change;
  // Called after every repeat tick with the Repeater's telemetry and the
  // true pose the frame was taken at (world frame): for plots and
  // diagnostics, never read by the Repeater. Empty: not called.
  std::function<void(const engine::RepeatTelemetry&, const PlanarPose&)>
      on_repeat_tick;

  // How a map's bytes are counted for RepeatRun::memory_pct and for a
  // MapCut's budget_pct (the export format's size in `ltnav experiment`).
  // Default: the in-memory accounting, LtMap::Memory().
  engine::MapByteCost map_cost;
  // Value pruning's parameters (MapCut::method kValue): it may merge
  // viewframes by cutting up to max_level_cuts levels first, where the
  // prediction says that follows better (engine::PruneByValueMerging).
  engine::ValueOptions value;
  int max_level_cuts = 2;
  // The followability prediction of each repeat's map (RepeatRun).
  engine::FollowabilityOptions followability;

  // Names the field, the value and the rule.
  engine::Status Validate() const;
};

// Why a repeat ended (RepeatRun::end).
enum class RepeatEnd {
  kFinished,      // the Repeater finished: goal reached, gave up, blocked
  kTimeLimit,     // repeat_time_factor times the teach's time ran out
  kNotFollowing,  // not following (lost, searching) for stalled_limit_s
};
// "finished", "time_limit", "not_following".
std::string_view RepeatEndName(RepeatEnd end);

// The route frame of a run, for scoring: the true body frame at the first
// teach frame. (The Teacher's own route frame is the base's odometry frame
// at that frame; the two part as the wheels drift.)
struct RouteFrame {
  PlanarPose world_from_route;

  Eigen::Vector3d RouteFromWorld(const Eigen::Vector2d& p_in_world) const;
  Eigen::Vector2d WorldFromRoute(const Eigen::Vector3d& p_in_route) const;
};

struct TeachRun {
  engine::LtMap map;  // complete, untrimmed
  RouteFrame route;
  std::vector<Eigen::Vector2d> taught_path_in_world;  // true, every frame
  PlanarPose world_from_start;  // true pose at the first frame
  PlanarPose world_from_end;    // true pose at the last frame
  uint64_t seed = 0;
  int frames = 0;
  double sim_time_s = 0.0;
  double wall_time_s = 0.0;
  // Scoring only: the largest absolute yaw error of the Teacher's route
  // frame against the truth at any of its viewframes (the goal's included).
  double drift_deg = 0.0;
  // Scoring only: that yaw error at the last frame (the route's end).
  double end_drift_deg = 0.0;
  double path_length_m = 0.0;  // of the true taught path
  // The operator's cruise speed: the repeat's speed limit is at most this
  // (a repeat never drives faster than the teach did). 0: unknown.
  double teach_speed_mps = 0.0;
  // Contacts of the robot with the world's geometry or a person while
  // teaching (DiffDriveRobot::contacts): a teach path that is not clear.
  int collisions = 0;
  // Scoring only: where each viewframe the Teacher added was truly taken
  // (world frame), in the order added, the ones the map merged into their
  // predecessor included (each map viewframe stands for merged_count of
  // them). The map's own positions are the base's wheel odometry. Empty:
  // the map's positions are the truth (a map taught before the Teacher was
  // handed odometry).
  std::vector<Eigen::Vector2d> viewframes_in_world = {};
};

// How a repeat's map is cut from the taught one.
enum class PruneMethod {
  kLevels,  // whole lowest levels (the paper's trims)
  kValue,   // least valuable landmarks first (engine/ltmap/lt_map_value.h)
};

const char* PruneMethodName(PruneMethod method);

// options.followability with the experiment's value options and the
// Repeater's n_max and min_translation_landmarks; for one direction, or
// (nullopt: as options.followability says, both by default) for a map
// that is repeated either way.
engine::FollowabilityOptions FollowabilityFor(
    const ExperimentOptions& options,
    std::optional<engine::RepeatDirection> direction = std::nullopt);

struct MapCut {
  // With no budget: this many levels cut.
  int trim_levels = 0;
  // Otherwise: pruned until the map's bytes (ExperimentOptions::map_cost)
  // are at most this percent of the untrimmed map's, by `method` (levels:
  // as few whole levels as reach it).
  std::optional<double> budget_pct;
  PruneMethod method = PruneMethod::kValue;
};

// Scoring only: where each viewframe of `map` (the taught map of `taught`
// or one cut from it) was truly taken, world frame: the centroid of the
// taught viewframes it stands for (TeachRun::viewframes_in_world, in order,
// merged_count each). The map's positions through the route frame when
// `taught` has none or they do not add up to the map's.
std::vector<Eigen::Vector2d> TrueViewframesInWorld(const engine::LtMap& map,
                                                   const TeachRun& taught);

// The taught map cut as `cut` says. kInvalidArgument for a trim outside
// [0, height), a budget outside (0, 100], or a budget the method cannot
// reach (below the map cut to its root, or without landmarks).
engine::Result<engine::LtMap> CutMap(const TeachRun& taught, const MapCut& cut,
                                     const ExperimentOptions& options);

// One leg of a repeat: driving to one target viewframe, from the switch
// away from the one before (or the start) to the switch away from it (or
// the run's end). Scoring and diagnosis only: where a run got lost or
// switched early, and what it matched on the way.
struct RepeatLeg {
  int viewframe = 0;  // map index of the target
  // How the target was left; kNone: the run ended on this leg (the goal
  // reached counts as a switch of its reason, or kSimilarity when
  // announced without one).
  engine::SwitchReason reason = engine::SwitchReason::kNone;
  bool reached = false;  // the Repeater took it as reached (or the goal)
  // True distance from where the robot was when the target was taken as
  // reached (else at the run's end) to where it was recorded, m.
  double error_m = 0.0;
  int frames = 0;
  int lost_frames = 0;  // lost or searching on this leg
  // Means over the leg's frames: matches against the target's branch, and
  // among its translation nodes (homing and δ_t).
  double matches = 0.0;
  double local_matches = 0.0;
};

struct RepeatRun {
  int trim = 0;  // levels cut from the taught map (with no budget)
  std::optional<double> budget_pct;  // the MapCut's budget, when it had one
  PruneMethod prune_method = PruneMethod::kLevels;
  engine::RepeatDirection direction = engine::RepeatDirection::kForward;
  uint64_t seed = 0;
  // The trimmed map.
  int height = 0;
  int viewframes = 0;
  int64_t landmarks = 0;
  int64_t memory_bytes = 0;
  double memory_pct = 0.0;  // of the untrimmed map
  // engine::PredictFollowability of the map, before the run: the success
  // it predicts and the fewest effective homing landmarks of a viewframe.
  double predicted_success = 0.0;
  double min_effective_landmarks = 0.0;
  double min_branch_landmarks = 0.0;
  double predicted_time_ratio = 0.0;
  // The whole prediction, per viewframe (to calibrate it against runs).
  engine::Followability followability;
  // §VI-A: mean distance between where the robot was when it took a
  // viewframe as reached (each switch, and the goal when reached) and where
  // that viewframe was recorded (after pruning: the centroid of the merged
  // ones). NaN when no viewframe was reached: a run that went nowhere has
  // no viewframe error, and must not count as a perfect one in a mean.
  double viewframe_error_m = 0.0;
  int viewframes_reached = 0;
  // §VI-A: mean over repeat frames of the distance to the taught path.
  double path_error_m = 0.0;
  // The Repeater announced the goal and the robot is within
  // goal_tolerance_m of it.
  bool goal_reached = false;
  bool goal_announced = false;  // the Repeater's own claim
  // True distance from the final position to where the goal viewframe was
  // taken.
  double goal_error_m = 0.0;
  engine::RepeatMode final_mode = engine::RepeatMode::kFollowing;
  // Why the repeat ended: the Repeater finished (final_mode says how), or
  // the harness's limits stopped it.
  RepeatEnd end = RepeatEnd::kFinished;
  // How far along the taught path the run got: the arc length, measured
  // from where this direction starts, of the furthest taught point it
  // passed within progress_radius_m, over the path's length; in [0, 1].
  // Points are passed in order: a run cannot jump ahead to a part of the
  // path it never drove along (a route that comes back near its start).
  double progress = 0.0;
  PlanarPose world_from_start;  // the true pose the run started at
  int lost_frames = 0;          // lost or searching
  // Held stalls the Repeater reacted to (RepeaterOptions::stall_yield):
  // the times it stopped to wait, and the back-offs it began.
  int stall_yields = 0;
  int stall_back_offs = 0;
  bool searched = false;  // the search pattern ran at some point
  int frames = 0;
  double sim_time_s = 0.0;
  double wall_time_s = 0.0;
  // Of the teach this repeat used: its drift_deg, the trimmed map's
  // viewframes per metre of the taught path, and sim_time_s / the teach's.
  double teach_drift_deg = 0.0;
  double teach_end_drift_deg = 0.0;  // its end_drift_deg
  double viewframes_per_m = 0.0;
  double repeat_time_ratio = 0.0;
  // For plotting, world frame: the trimmed map's viewframes in map order,
  // their landmark counts, and the true repeat path (every frame).
  std::vector<Eigen::Vector2d> viewframes_in_world;
  std::vector<int64_t> viewframe_landmarks;
  std::vector<Eigen::Vector2d> repeat_path_in_world;
  // Every leg driven, in travel order (the last one unfinished unless the
  // goal was announced).
  std::vector<RepeatLeg> legs;
  // Contacts of the robot with the scene's geometry or a person during the
  // repeat (the base stalled or its bumper was pressed), and where each
  // began (world frame, the first frame after it); the teach's count.
  int collisions = 0;
  std::vector<Eigen::Vector2d> collisions_in_world;
  int teach_collisions = 0;
};

// Drives `world`'s teach path once and learns it. kInvalidArgument for
// invalid options or an unknown teach path; kDeadlineExceeded when the
// operator does not finish within teach_limit_s; the camera's or the
// Teacher's error otherwise.
engine::Result<TeachRun> Teach(const World& world, uint64_t seed,
                               const ExperimentOptions& options);

// Repeats `taught` (learnt on `world`) with its map cut by `trim_levels`
// levels. Forward starts at the true start pose of teaching, reverse at its
// true end pose, facing the way teaching drove, each moved by the start
// offset (start_offset_m, start_yaw_rad; drawn from `seed`). The scene is
// the world changed as options.change asks (ChangedWorld, from `seed`).
// kInvalidArgument for invalid options or trim_levels outside [0, height); the
// Repeater's error otherwise. Not reaching the goal is a result (goal_reached
// false), not an error.
engine::Result<RepeatRun> Repeat(const World& world, const TeachRun& taught,
                                 int trim_levels,
                                 engine::RepeatDirection direction,
                                 uint64_t seed,
                                 const ExperimentOptions& options);
// The same with the map cut as `cut` says (CutMap).
engine::Result<RepeatRun> Repeat(const World& world, const TeachRun& taught,
                                 const MapCut& cut,
                                 engine::RepeatDirection direction,
                                 uint64_t seed,
                                 const ExperimentOptions& options);

// The run as Repeat() reports it before it drives: the cut map's size and
// the prediction of its followability in `direction` (predicted_success
// and the fields after it, followability), with the repeat's own fields
// at their defaults (goal_reached false, frames 0). CutMap's errors.
// `seed` is only recorded.
engine::Result<RepeatRun> Predict(const TeachRun& taught, const MapCut& cut,
                                  engine::RepeatDirection direction,
                                  uint64_t seed,
                                  const ExperimentOptions& options);

// The seed of the repeats of the teach run `teach_seed` (the repeat's
// robot, camera and start offset). A bijection that scatters: no two teach
// seeds share a repeat stream, and a repeat stream is no small teach seed
// (a fixed offset such as seed + 1000 would make the repeat of seed 1 the
// teach of seed 1001).
uint64_t RepeatSeed(uint64_t teach_seed);

// Within this distance of the taught path a point counts as passed
// (RepeatRun::progress), m.
inline constexpr double kProgressRadiusM = 0.5;

// Progress along `taught` (a polyline in driving order) of the run that
// drove `driven`, forward (from taught.front()) or reverse (from
// taught.back()): RepeatRun::progress.
double PathProgress(const std::vector<Eigen::Vector2d>& taught,
                    const std::vector<Eigen::Vector2d>& driven,
                    engine::RepeatDirection direction,
                    double radius_m = kProgressRadiusM);

// The distance from `p` to the polyline `line` (non-empty), m.
double DistanceToPolyline(const Eigen::Vector2d& p,
                          const std::vector<Eigen::Vector2d>& line);

}  // namespace ltnav::drivers::sim
