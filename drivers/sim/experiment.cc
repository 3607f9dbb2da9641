#include "drivers/sim/experiment.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <numbers>
#include <optional>
#include <string>
#include <utility>

#include "drivers/sim/descriptor_model.h"
#include "drivers/sim/polygon.h"
#include "drivers/sim/random.h"
#include "drivers/sim/sim_drivers.h"
#include "drivers/teach_odometry.h"
#include "engine/common/check.h"
#include "engine/common/validate.h"

namespace ltnav::drivers::sim {
namespace {

constexpr uint64_t kRepeatSeedStream = 0x726570656174;  // "repeat"
constexpr uint64_t kStartStream = 0x7374617274;         // "start"
// A run passes taught points at most this far ahead along the path of the
// last one it passed, plus twice what it drove since (PathProgress).
constexpr double kProgressLookaheadM = 3.0;
constexpr int kStartDraws = 100;

// Longer than any frame period: SimCamera always returns a frame.
constexpr engine::Duration kFrameTimeout = std::chrono::seconds(1);

Eigen::Vector2d Xy(const PlanarPose& p) { return {p.x_m, p.y_m}; }

double WallSecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
      .count();
}

std::unique_ptr<CameraSource> MakeCamera(const ExperimentOptions& options,
                                         Simulator& simulator,
                                         const Clock& clock) {
  return options.camera ? options.camera(simulator, clock)
                        : MakeSimCamera(simulator, clock);
}

engine::Error Prefixed(const std::string& what, const engine::Error& e) {
  return engine::Error{e.code, what + ": " + e.message, e.pointer};
}

// The world and the camera with the calibrated descriptor model when
// `change` asks for it.
World Described(const World& world, const ChangeOptions& change) {
  return change.calibrated_descriptors
             ? WithDescriptorFamilies(world,
                                      CalibratedDescriptorModel().families)
             : world;
}
OmniCameraOptions Described(const OmniCameraOptions& camera,
                            const ChangeOptions& change) {
  return change.calibrated_descriptors
             ? WithDescriptorModel(camera, CalibratedDescriptorModel())
             : camera;
}

// Whether the robot's disc at `p` keeps start_clearance_m from the solid
// geometry of `world` (walls, furniture, trees, façades, obstacles).
bool Clear(const World& world, const Eigen::Vector2d& p,
           const ExperimentOptions& options) {
  const RobotOptions& robot = options.simulator.robot;
  return Clearance(world, p, std::nan(""), robot.height_m) - robot.radius_m >=
         options.start_clearance_m;
}

// The taught pose `at` moved by an offset uniform in the disc of radius
// start_offset_m and turned by a yaw uniform in ±start_yaw_rad, clear of
// the geometry.
engine::Result<PlanarPose> OffsetStart(const World& world, const PlanarPose& at,
                                       uint64_t seed,
                                       const ExperimentOptions& options) {
  if (options.start_offset_m == 0.0 && options.start_yaw_rad == 0.0) return at;
  Random random(seed, kStartStream);
  for (int draw = 0; draw < kStartDraws; ++draw) {
    const double r = options.start_offset_m * std::sqrt(random.Uniform());
    const double phi = random.Uniform(-engine::kPi, engine::kPi);
    const double yaw =
        random.Uniform(-options.start_yaw_rad, options.start_yaw_rad);
    const PlanarPose p{at.x_m + r * std::cos(phi), at.y_m + r * std::sin(phi),
                       engine::WrapToPi(at.yaw_rad + yaw)};
    if (Clear(world, {p.x_m, p.y_m}, options)) return p;
  }
  return engine::Error{engine::ErrorCode::kFailedPrecondition,
                       "no start within start_offset_m " +
                           engine::FormatNumber(options.start_offset_m) +
                           " of the taught pose keeps start_clearance_m " +
                           engine::FormatNumber(options.start_clearance_m) +
                           " between the robot and the geometry",
                       "/start_offset_m"};
}

}  // namespace

std::unique_ptr<CameraSource> MakeSimCamera(Simulator& simulator,
                                            const Clock& /*clock*/) {
  return std::make_unique<SimCamera>(simulator);
}

std::string_view RepeatEndName(RepeatEnd end) {
  switch (end) {
    case RepeatEnd::kFinished:
      return "finished";
    case RepeatEnd::kTimeLimit:
      return "time_limit";
    case RepeatEnd::kNotFollowing:
      return "not_following";
  }
  return "finished";
}

engine::Status ExperimentOptions::Validate() const {
  using engine::Closed;
  using engine::Nested;
  using engine::RequireAtLeast;
  using engine::RequireInRange;
  using engine::RequireNonNegative;
  using engine::RequirePositive;
  return engine::FirstError({
      Nested("simulator", simulator.Validate()),
      Nested("teacher", teacher.Validate()),
      Nested("repeater", repeater.Validate()),
      RequirePositive("teach_limit_s", teach_limit_s),
      RequirePositive("repeat_time_factor", repeat_time_factor),
      RequirePositive("stalled_limit_s", stalled_limit_s),
      RequirePositive("goal_tolerance_m", goal_tolerance_m),
      RequireInRange("start_offset_m", start_offset_m, Closed(0.0, 10.0)),
      RequireInRange("start_yaw_rad", start_yaw_rad,
                     Closed(0.0, engine::kPi).Shown("0", "π")),
      RequireNonNegative("start_clearance_m", start_clearance_m),
      change.Validate("/change"),
      Nested("map_cost", map_cost.Validate()),
      Nested("value", value.Validate()),
      Nested("followability", followability.Validate()),
      RequireAtLeast("max_level_cuts", max_level_cuts, 0),
  });
}

Eigen::Vector3d RouteFrame::RouteFromWorld(
    const Eigen::Vector2d& p_in_world) const {
  const double dx = p_in_world.x() - world_from_route.x_m;
  const double dy = p_in_world.y() - world_from_route.y_m;
  const double c = std::cos(world_from_route.yaw_rad);
  const double s = std::sin(world_from_route.yaw_rad);
  return {c * dx + s * dy, -s * dx + c * dy, 0.0};
}

Eigen::Vector2d RouteFrame::WorldFromRoute(
    const Eigen::Vector3d& p_in_route) const {
  const double c = std::cos(world_from_route.yaw_rad);
  const double s = std::sin(world_from_route.yaw_rad);
  return {world_from_route.x_m + c * p_in_route.x() - s * p_in_route.y(),
          world_from_route.y_m + s * p_in_route.x() + c * p_in_route.y()};
}

uint64_t RepeatSeed(uint64_t teach_seed) {
  // Mix64 is a bijection of 64-bit words, so distinct teach seeds give
  // distinct repeat seeds.
  return Mix64(teach_seed ^ kRepeatSeedStream);
}

double PathProgress(const std::vector<Eigen::Vector2d>& taught,
                    const std::vector<Eigen::Vector2d>& driven,
                    engine::RepeatDirection direction, double radius_m) {
  if (taught.size() < 2) return 0.0;
  std::vector<Eigen::Vector2d> path = taught;
  if (direction == engine::RepeatDirection::kReverse)
    std::reverse(path.begin(), path.end());
  std::vector<double> arc(path.size(), 0.0);  // arc length at each vertex
  for (size_t i = 1; i < path.size(); ++i)
    arc[i] = arc[i - 1] + (path[i] - path[i - 1]).norm();
  const double length = arc.back();
  if (!(length > 0.0)) return 0.0;
  double best = 0.0;
  size_t first = 1;  // the first segment that can still raise `best`
  // Driven since `best` last rose: a run that cuts a corner of the path
  // (a pruned map) skips at most twice what it drives across.
  double driven_since_m = 0.0;
  for (size_t k = 0; k < driven.size(); ++k) {
    const Eigen::Vector2d& p = driven[k];
    if (k > 0) driven_since_m += (p - driven[k - 1]).norm();
    while (first + 1 < path.size() && arc[first] <= best) ++first;
    const double reach = best + kProgressLookaheadM + 2.0 * driven_since_m;
    const double before = best;
    for (size_t i = first; i < path.size() && arc[i - 1] <= reach; ++i) {
      const Eigen::Vector2d a = path[i - 1];
      const double len = arc[i] - arc[i - 1];
      if (!(len > 0.0)) continue;
      const Eigen::Vector2d u = (path[i] - a) / len;
      const double along = (p - a).dot(u);
      const double across2 = (p - a).squaredNorm() - along * along;
      const double h2 = radius_m * radius_m - across2;
      if (h2 < 0.0) continue;
      // The furthest point of the segment within radius_m of p.
      const double h = std::sqrt(h2);
      if (along + h < 0.0 || along - h > len) continue;
      // Passed only when the part within radius_m begins within reach.
      if (arc[i - 1] + std::max(0.0, along - h) > reach) continue;
      best = std::max(best,
                      std::min(arc[i - 1] + std::min(len, along + h), reach));
    }
    if (best > before) driven_since_m = 0.0;
  }
  return std::clamp(best / length, 0.0, 1.0);
}

double DistanceToPolyline(const Eigen::Vector2d& p,
                          const std::vector<Eigen::Vector2d>& line) {
  LTNAV_CHECK(!line.empty()) << "empty polyline";
  double best = (p - line.front()).norm();
  for (size_t i = 1; i < line.size(); ++i) {
    const Eigen::Vector2d a = line[i - 1];
    const Eigen::Vector2d ab = line[i] - a;
    const double len2 = ab.squaredNorm();
    const double u =
        len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    best = std::min(best, (p - (a + u * ab)).norm());
  }
  return best;
}

engine::Result<TeachRun> Teach(const World& world, uint64_t seed,
                               const ExperimentOptions& options) {
  if (engine::Status s = options.Validate(); !s) return s.error();
  engine::Result<const TeachPath*> path =
      world.FindTeachPath(options.teach_path);
  if (!path) return path.error();
  const auto wall_start = std::chrono::steady_clock::now();

  // The teach's own timetable of people and sensor; the scene as the file
  // has it.
  const World scene =
      TimetabledWorld(Described(world, options.change), options.change, seed);
  SimulatorOptions simulator_options = options.simulator;
  simulator_options.camera =
      SensorFor(Described(options.simulator.camera, options.change),
                options.change, seed, seed);
  Simulator simulator(scene, simulator_options, seed);
  const SimulatedClock clock(simulator);
  std::unique_ptr<CameraSource> camera = MakeCamera(options, simulator, clock);
  SimBase base(simulator);
  PurePursuitOperator op(**path, options.operator_options);
  engine::Result<engine::Teacher> teacher =
      engine::Teacher::Create(options.teacher, seed);
  if (!teacher) return teacher.error();

  std::vector<Eigen::Vector2d> taught;
  std::vector<Eigen::Vector2d> viewframes_in_world;  // true, as added
  RouteFrame route;
  // The Teacher's route frame, as the server's robot loop sets it: the
  // base's odometry pose at the first frame that has one.
  std::optional<engine::TeachOdometry> odom_from_route;
  PlanarPose start;
  PlanarPose last;
  double drift_deg = 0.0;       // over the viewframes
  double last_drift_deg = 0.0;  // at the last frame (the goal viewframe)
  const engine::Duration limit = engine::FromSeconds(options.teach_limit_s);
  while (!op.done() && simulator.now().time_since_epoch() < limit) {
    engine::Result<engine::Observation> o = camera->Next(kFrameTimeout);
    if (!o) {
      if (o.error().code == engine::ErrorCode::kDeadlineExceeded) continue;
      return Prefixed("teach camera", o.error());
    }
    // The operator sees the robot, and the truth is kept for scoring; the
    // Teacher gets only what the server hands it: the base's wheel odometry
    // (slip, wheel-radius error) as its odometry input, and as the position
    // it stores with its viewframes, in the route frame.
    const PlanarPose pose = simulator.robot().world_from_body();
    const std::optional<engine::TeachOdometry> teach_odometry =
        ToTeachOdometry(base.ReadOdometry());
    if (taught.empty()) {
      route.world_from_route = pose;
      start = pose;
    }
    taught.push_back(Xy(pose));
    last = pose;
    std::optional<Eigen::Vector3d> position_in_route;
    if (teach_odometry) {
      if (!odom_from_route) odom_from_route = teach_odometry;
      const double c = std::cos(odom_from_route->yaw_rad);
      const double s = std::sin(odom_from_route->yaw_rad);
      const double dx = teach_odometry->x_m - odom_from_route->x_m;
      const double dy = teach_odometry->y_m - odom_from_route->y_m;
      position_in_route = Eigen::Vector3d(c * dx + s * dy, -s * dx + c * dy, 0);
    }
    engine::Result<engine::TeachStep> step =
        teacher->Observe(*o, position_in_route, teach_odometry);
    if (!step) return Prefixed("teach", step.error());
    if (step->viewframe_added) viewframes_in_world.push_back(Xy(pose));
    // Scoring only: the route frame's yaw error against the truth.
    const double yaw_error_deg =
        std::abs(std::remainder(std::atan2(step->route_from_body(1, 0),
                                           step->route_from_body(0, 0)) -
                                    (pose.yaw_rad - start.yaw_rad),
                                2.0 * std::numbers::pi)) *
        180.0 / std::numbers::pi;
    if (step->viewframe_added) drift_deg = std::max(drift_deg, yaw_error_deg);
    last_drift_deg = yaw_error_deg;
    // The operator feels a bump as the base's stall or bumper.
    const VelocityCommand command = op.Command(
        pose, simulator.now(), simulator.robot().stalled_since().has_value());
    if (engine::Status s = base.Send(command); !s)
      return Prefixed("teach base", s.error());
  }
  if (!op.done()) {
    return engine::Error{engine::ErrorCode::kDeadlineExceeded,
                         "the operator did not finish teach path '" +
                             (*path)->name + "' within teach_limit_s " +
                             engine::FormatNumber(options.teach_limit_s),
                         "/teach_limit_s"};
  }
  engine::Result<engine::LtMap> map = teacher->Finish();
  if (!map) return Prefixed("teach finish", map.error());
  // Finish adds the goal viewframe at the last frame unless that frame was
  // one.
  int taught_viewframes = 0;
  for (int k = 0; k < map->viewframe_count(); ++k)
    taught_viewframes += map->viewframe(k).merged_count;
  if (taught_viewframes == static_cast<int>(viewframes_in_world.size()) + 1)
    viewframes_in_world.push_back(Xy(last));

  TeachRun run{std::move(map).value(),
               route,
               std::move(taught),
               start,
               last,
               seed,
               0,
               engine::ToSeconds(simulator.now().time_since_epoch()),
               0.0};
  run.viewframes_in_world = std::move(viewframes_in_world);
  run.frames = static_cast<int>(run.taught_path_in_world.size());
  run.teach_speed_mps = (*path)->speed_mps;
  run.collisions = static_cast<int>(simulator.robot().contacts());
  run.wall_time_s = WallSecondsSince(wall_start);
  run.drift_deg = std::max(drift_deg, last_drift_deg);
  run.end_drift_deg = last_drift_deg;
  for (size_t i = 1; i < run.taught_path_in_world.size(); ++i) {
    run.path_length_m +=
        (run.taught_path_in_world[i] - run.taught_path_in_world[i - 1]).norm();
  }
  return run;
}

std::vector<Eigen::Vector2d> TrueViewframesInWorld(const engine::LtMap& map,
                                                   const TeachRun& taught) {
  std::vector<Eigen::Vector2d> out;
  out.reserve(map.viewframe_count());
  size_t next = 0;  // the first taught viewframe not yet accounted for
  for (int k = 0; k < map.viewframe_count(); ++k) {
    const size_t n = static_cast<size_t>(map.viewframe(k).merged_count);
    if (next + n > taught.viewframes_in_world.size()) break;
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    for (size_t i = next; i < next + n; ++i)
      sum += taught.viewframes_in_world[i];
    out.push_back(sum / static_cast<double>(n));
    next += n;
  }
  if (static_cast<int>(out.size()) == map.viewframe_count() &&
      next == taught.viewframes_in_world.size()) {
    return out;
  }
  out.clear();
  for (int k = 0; k < map.viewframe_count(); ++k)
    out.push_back(
        taught.route.WorldFromRoute(map.viewframe(k).position_in_route));
  return out;
}

engine::FollowabilityOptions FollowabilityFor(
    const ExperimentOptions& options,
    std::optional<engine::RepeatDirection> direction) {
  engine::FollowabilityOptions f = options.followability;
  f.value = options.value;
  // The Repeater this experiment runs, not the defaults'.
  f.n_max = options.repeater.n_max;
  f.min_translation_landmarks = options.repeater.min_translation_landmarks;
  if (direction) {
    f.direction = *direction == engine::RepeatDirection::kReverse
                      ? engine::FollowDirection::kReverse
                      : engine::FollowDirection::kForward;
  }
  return f;
}

const char* PruneMethodName(PruneMethod method) {
  return method == PruneMethod::kLevels ? "levels" : "value";
}

engine::Result<engine::LtMap> CutMap(const TeachRun& taught, const MapCut& cut,
                                     const ExperimentOptions& options) {
  if (engine::Status s = options.Validate(); !s) return s.error();
  engine::LtMap map = taught.map;
  if (!cut.budget_pct) {
    const int full_height = taught.map.height();
    if (cut.trim_levels < 0 || cut.trim_levels >= full_height) {
      return engine::InvalidArgument(
          "trim " + engine::FormatNumber(cut.trim_levels) + " must be in [0, " +
              engine::FormatNumber(full_height) + "), the taught map's height",
          "/trim");
    }
    if (engine::Status s = map.PruneLevels(cut.trim_levels); !s)
      return Prefixed("prune", s.error());
    return map;
  }
  const double pct = *cut.budget_pct;
  if (engine::Status s = engine::RequireInRange("budget_pct", pct,
                                                engine::OpenClosed(0.0, 100.0));
      !s) {
    return s.error();
  }
  const auto budget = static_cast<int64_t>(std::floor(
      static_cast<double>(options.map_cost.Of(taught.map)) * pct / 100.0));
  if (cut.method == PruneMethod::kLevels) {
    const engine::Status pruned = map.PruneToBudget(budget, options.map_cost);
    if (!pruned) return Prefixed("prune", pruned.error());
    return map;
  }
  const engine::Result<int> pruned = engine::PruneByValueMerging(
      map, budget, options.map_cost, FollowabilityFor(options),
      options.max_level_cuts);
  if (!pruned) return Prefixed("prune", pruned.error());
  return map;
}

engine::Result<RepeatRun> Repeat(const World& world, const TeachRun& taught,
                                 int trim_levels,
                                 engine::RepeatDirection direction,
                                 uint64_t seed,
                                 const ExperimentOptions& options) {
  return Repeat(world, taught,
                MapCut{trim_levels, std::nullopt, PruneMethod::kLevels},
                direction, seed, options);
}

namespace {

// The RepeatRun of `map` (cut from `taught` as `cut` says) before any
// repeat: what the map is, and what the prediction says of it.
RepeatRun Predicted(const engine::LtMap& map, const TeachRun& taught,
                    const MapCut& cut, engine::RepeatDirection direction,
                    uint64_t seed, const ExperimentOptions& options) {
  RepeatRun r;
  r.trim = cut.budget_pct ? 0 : cut.trim_levels;
  r.budget_pct = cut.budget_pct;
  r.prune_method = cut.budget_pct ? cut.method : PruneMethod::kLevels;
  r.direction = direction;
  r.seed = seed;
  r.height = map.height();
  r.viewframes = map.viewframe_count();
  const engine::MemoryUsage memory = map.Memory();
  r.landmarks = memory.landmark_count;
  r.memory_bytes = options.map_cost.Of(memory);
  const int64_t full_bytes = options.map_cost.Of(taught.map);
  r.memory_pct = full_bytes > 0 ? 100.0 * static_cast<double>(r.memory_bytes) /
                                      static_cast<double>(full_bytes)
                                : 0.0;
  const engine::Followability followable =
      engine::PredictFollowability(map, FollowabilityFor(options, direction));
  r.predicted_success = followable.success;
  r.predicted_time_ratio = followable.time_ratio;
  r.followability = followable;
  r.min_effective_landmarks =
      followable.effective_landmarks.empty()
          ? 0.0
          : *std::min_element(followable.effective_landmarks.begin(),
                              followable.effective_landmarks.end());
  r.min_branch_landmarks = followable.branch_landmarks.empty()
                               ? 0.0
                               : static_cast<double>(*std::min_element(
                                     followable.branch_landmarks.begin(),
                                     followable.branch_landmarks.end()));
  r.viewframes_in_world = TrueViewframesInWorld(map, taught);
  // What the teach was, whether or not the map is repeated.
  r.teach_drift_deg = taught.drift_deg;
  r.teach_end_drift_deg = taught.end_drift_deg;
  r.teach_collisions = taught.collisions;
  if (taught.path_length_m > 0.0)
    r.viewframes_per_m = r.viewframes / taught.path_length_m;
  for (int k = 0; k < map.viewframe_count(); ++k)
    r.viewframe_landmarks.push_back(map.ViewframeLandmarkCount(k));
  return r;
}

}  // namespace

engine::Result<RepeatRun> Predict(const TeachRun& taught, const MapCut& cut,
                                  engine::RepeatDirection direction,
                                  uint64_t seed,
                                  const ExperimentOptions& options) {
  engine::Result<engine::LtMap> map = CutMap(taught, cut, options);
  if (!map) return map.error();
  return Predicted(*map, taught, cut, direction, seed, options);
}

engine::Result<RepeatRun> Repeat(const World& world, const TeachRun& taught,
                                 const MapCut& cut,
                                 engine::RepeatDirection direction,
                                 uint64_t seed,
                                 const ExperimentOptions& options) {
  engine::Result<engine::LtMap> cut_map = CutMap(taught, cut, options);
  if (!cut_map) return cut_map.error();
  const engine::LtMap& map = *cut_map;
  const auto wall_start = std::chrono::steady_clock::now();
  RepeatRun r = Predicted(map, taught, cut, direction, seed, options);

  engine::RepeaterOptions repeater_options = options.repeater;
  repeater_options.direction = direction;
  // Never faster than the operator drove the route.
  if (taught.teach_speed_mps > 0.0) {
    repeater_options.max_linear_mps =
        std::min(repeater_options.max_linear_mps, taught.teach_speed_mps);
  }
  engine::Result<engine::Repeater> repeater =
      engine::Repeater::Create(map, repeater_options, seed);
  if (!repeater) return Prefixed("repeater", repeater.error());

  // A fresh robot where the run starts, facing the way teaching drove,
  // put down by hand: off the taught pose by the start offset.
  // The scene as the repeat finds it (light, furniture), its own timetable
  // of people, its own bearing noise on the robot's camera.
  World placed = TimetabledWorld(
      ChangedWorld(Described(world, options.change), options.change, seed),
      options.change, seed);
  engine::Result<PlanarPose> start = OffsetStart(
      placed,
      direction == engine::RepeatDirection::kForward ? taught.world_from_start
                                                     : taught.world_from_end,
      seed, options);
  if (!start) return start.error();
  placed.world_from_start = *start;
  r.world_from_start = *start;
  SimulatorOptions simulator_options = options.simulator;
  simulator_options.camera =
      SensorFor(Described(options.simulator.camera, options.change),
                options.change, taught.seed, seed);
  Simulator simulator(placed, simulator_options, seed);
  const SimulatedClock clock(simulator);
  std::unique_ptr<CameraSource> camera = MakeCamera(options, simulator, clock);
  SimBase base(simulator);

  // Scoring: true distances to where the viewframes were truly taken.
  const auto distance_to = [&](int viewframe, const PlanarPose& pose) {
    return (Xy(pose) - r.viewframes_in_world[viewframe]).norm();
  };
  RepeatLeg leg;
  leg.viewframe = repeater->current_viewframe();
  // Closes the current leg (its means) and starts one to `next` (< 0: none).
  const auto end_leg = [&](engine::SwitchReason reason, bool was_reached,
                           const PlanarPose& pose, int next) {
    leg.reason = reason;
    leg.reached = was_reached;
    leg.error_m = distance_to(leg.viewframe, pose);
    if (leg.frames > 0) {
      leg.matches /= leg.frames;
      leg.local_matches /= leg.frames;
    }
    r.legs.push_back(leg);
    leg = RepeatLeg{};
    leg.viewframe = next;
  };
  const auto reached = [&](int viewframe, const PlanarPose& pose) {
    r.viewframe_error_m +=
        distance_to(viewframe, pose);  // summed here, averaged below
    ++r.viewframes_reached;
  };
  double path_error_sum_m = 0.0;
  const engine::Duration limit =
      engine::FromSeconds(options.repeat_time_factor * taught.sim_time_s);
  const engine::Duration stalled_limit =
      engine::FromSeconds(options.stalled_limit_s);
  engine::Timestamp last_following = simulator.now();
  std::deque<VelocityCommand> commands;
  engine::RepeatMode last_mode = engine::RepeatMode::kFollowing;
  while (!repeater->finished() && simulator.now().time_since_epoch() < limit &&
         simulator.now() - last_following < stalled_limit) {
    engine::Result<engine::Observation> o = camera->Next(kFrameTimeout);
    if (!o) {
      if (o.error().code == engine::ErrorCode::kDeadlineExceeded) continue;
      return Prefixed("repeat camera", o.error());
    }
    const PlanarPose pose = simulator.robot().world_from_body();
    r.repeat_path_in_world.push_back(Xy(pose));
    while (r.collisions < static_cast<int>(simulator.robot().contacts())) {
      r.collisions_in_world.push_back(Xy(pose));
      ++r.collisions;
    }
    path_error_sum_m +=
        DistanceToPolyline(Xy(pose), taught.taught_path_in_world);
    const int target = repeater->current_viewframe();
    // The base's wheel odometry (slip, wheel-radius error), never the truth,
    // and its stall (the disc held at the geometry or a person), as the
    // server's robot loop hands them on.
    const engine::Result<Odometry> odometry = base.ReadOdometry();
    const std::optional<engine::Timestamp> stalled_since =
        options.report_stalls ? StalledSince(odometry, o->stamp) : std::nullopt;
    engine::Result<engine::RepeatTelemetry> t =
        repeater->Step(*o, ToTeachOdometry(odometry), stalled_since);
    if (!t) return Prefixed("repeat", t.error());
    if (options.on_repeat_tick) options.on_repeat_tick(*t, pose);
    if (t->mode == engine::RepeatMode::kFollowing) last_following = o->stamp;
    // Not lost while it waits out a stall or backs off (the stall limit
    // is for a robot that lost the route).
    if (t->mode == engine::RepeatMode::kYielding ||
        t->mode == engine::RepeatMode::kBackingOff) {
      last_following = o->stamp;
    }
    if (t->mode != last_mode) {
      if (t->mode == engine::RepeatMode::kYielding) ++r.stall_yields;
      if (t->mode == engine::RepeatMode::kBackingOff) ++r.stall_back_offs;
      last_mode = t->mode;
    }
    if (t->mode == engine::RepeatMode::kLost ||
        t->mode == engine::RepeatMode::kSearching) {
      ++r.lost_frames;
    }
    r.searched = r.searched || t->searching;
    ++leg.frames;
    leg.matches += t->matches;
    leg.local_matches += t->local_matches;
    if (t->mode == engine::RepeatMode::kLost ||
        t->mode == engine::RepeatMode::kSearching) {
      ++leg.lost_frames;
    }
    if (t->switched_from >= 0) {
      reached(t->switched_from, pose);
      end_leg(t->switch_reason, true, pose,
              t->mode == engine::RepeatMode::kGoalReached ? -1 : t->viewframe);
    }
    if (t->mode == engine::RepeatMode::kGoalReached && t->switched_from < 0) {
      reached(target, pose);
      if (leg.viewframe >= 0)
        end_leg(engine::SwitchReason::kSimilarity, true, pose, -1);
    }
    // A command reaches the wheels command_latency_frames frames after
    // the image it was computed from (0: at once).
    commands.push_back({t->command.linear_mps, t->command.angular_radps});
    if (static_cast<int>(commands.size()) >
        options.change.command_latency_frames) {
      if (engine::Status s = base.Send(commands.front()); !s)
        return Prefixed("repeat base", s.error());
      commands.pop_front();
    }
  }

  if (leg.viewframe >= 0 && (leg.frames > 0 || r.legs.empty())) {
    end_leg(engine::SwitchReason::kNone, false,
            simulator.robot().world_from_body(), -1);
  }
  while (r.collisions < static_cast<int>(simulator.robot().contacts())) {
    r.collisions_in_world.push_back(Xy(simulator.robot().world_from_body()));
    ++r.collisions;
  }
  const int goal = direction == engine::RepeatDirection::kForward
                       ? map.viewframe_count() - 1
                       : 0;
  r.goal_announced = repeater->goal_reached();
  r.final_mode = repeater->mode();
  r.end = repeater->finished() ? RepeatEnd::kFinished
          : simulator.now().time_since_epoch() >= limit
              ? RepeatEnd::kTimeLimit
              : RepeatEnd::kNotFollowing;
  r.goal_error_m = distance_to(goal, simulator.robot().world_from_body());
  r.goal_reached =
      r.goal_announced && r.goal_error_m <= options.goal_tolerance_m;
  r.frames = static_cast<int>(r.repeat_path_in_world.size());
  r.path_error_m = r.frames > 0 ? path_error_sum_m / r.frames : 0.0;
  r.viewframe_error_m = r.viewframes_reached > 0
                            ? r.viewframe_error_m / r.viewframes_reached
                            : std::nan("");
  r.progress = PathProgress(taught.taught_path_in_world, r.repeat_path_in_world,
                            direction);
  r.sim_time_s = engine::ToSeconds(simulator.now().time_since_epoch());
  if (taught.sim_time_s > 0.0)
    r.repeat_time_ratio = r.sim_time_s / taught.sim_time_s;
  r.wall_time_s = WallSecondsSince(wall_start);
  return r;
}

}  // namespace ltnav::drivers::sim
