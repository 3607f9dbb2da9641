#include "drivers/sim/experiment.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <optional>
#include <string>
#include <utility>

#include "drivers/sim/sim_drivers.h"
#include "engine/common/check.h"

namespace ltnav::drivers::sim {
namespace {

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

}  // namespace

std::unique_ptr<CameraSource> MakeSimCamera(Simulator& simulator,
                                            const Clock& /*clock*/) {
  return std::make_unique<SimCamera>(simulator);
}

engine::Status ExperimentOptions::Validate() const {
  if (engine::Status s = simulator.Validate(); !s)
    return Prefixed("simulator", s.error());
  if (engine::Status s = teacher.Validate(); !s)
    return Prefixed("teacher", s.error());
  if (engine::Status s = repeater.Validate(); !s)
    return Prefixed("repeater", s.error());
  if (!(teach_limit_s > 0.0)) {
    return engine::InvalidArgument(
        "teach_limit_s must be > 0, got " + std::to_string(teach_limit_s),
        "/teach_limit_s");
  }
  if (!(repeat_time_factor > 0.0)) {
    return engine::InvalidArgument("repeat_time_factor must be > 0, got " +
                                       std::to_string(repeat_time_factor),
                                   "/repeat_time_factor");
  }
  if (!(goal_tolerance_m > 0.0)) {
    return engine::InvalidArgument(
        "goal_tolerance_m must be > 0, got " + std::to_string(goal_tolerance_m),
        "/goal_tolerance_m");
  }
  if (!(stalled_limit_s > 0.0)) {
    return engine::InvalidArgument(
        "stalled_limit_s must be > 0, got " + std::to_string(stalled_limit_s),
        "/stalled_limit_s");
  }
  return engine::OkStatus();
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

  Simulator simulator(world, options.simulator, seed);
  const SimulatedClock clock(simulator);
  std::unique_ptr<CameraSource> camera = MakeCamera(options, simulator, clock);
  SimBase base(simulator);
  PurePursuitOperator op(**path, options.operator_options);
  engine::Result<engine::Teacher> teacher =
      engine::Teacher::Create(options.teacher, seed);
  if (!teacher) return teacher.error();

  std::vector<Eigen::Vector2d> taught;
  RouteFrame route;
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
    // The operator sees the robot; the Teacher gets the true position only
    // to store with its viewframes for scoring, and the base's wheel
    // odometry (slip, wheel-radius error) as its odometry input.
    const PlanarPose pose = simulator.robot().world_from_body();
    engine::Result<Odometry> odometry = base.ReadOdometry();
    std::optional<engine::TeachOdometry> teach_odometry;
    if (odometry) {
      teach_odometry = engine::TeachOdometry{odometry->odom_from_body.x_m,
                                             odometry->odom_from_body.y_m,
                                             odometry->odom_from_body.yaw_rad};
    }
    if (taught.empty()) {
      route.world_from_route = pose;
      start = pose;
    }
    taught.push_back(Xy(pose));
    last = pose;
    engine::Result<engine::TeachStep> step =
        teacher->Observe(*o, route.RouteFromWorld(Xy(pose)), teach_odometry);
    if (!step) return Prefixed("teach", step.error());
    // Scoring only: the route frame's yaw error against the truth.
    const double yaw_error_deg =
        std::abs(std::remainder(
            std::atan2(step->route_from_body(1, 0), step->route_from_body(0, 0)) -
                (pose.yaw_rad - start.yaw_rad),
            2.0 * std::numbers::pi)) *
        180.0 / std::numbers::pi;
    if (step->viewframe_added)
      drift_deg = std::max(drift_deg, yaw_error_deg);
    last_drift_deg = yaw_error_deg;
    if (engine::Status s = base.Send(op.Command(pose)); !s)
      return Prefixed("teach base", s.error());
  }
  if (!op.done()) {
    return engine::Error{engine::ErrorCode::kDeadlineExceeded,
                         "the operator did not finish teach path '" +
                             (*path)->name + "' within teach_limit_s " +
                             std::to_string(options.teach_limit_s),
                         "/teach_limit_s"};
  }
  engine::Result<engine::LtMap> map = teacher->Finish();
  if (!map) return Prefixed("teach finish", map.error());

  TeachRun run{std::move(map).value(),
               route,
               std::move(taught),
               start,
               last,
               seed,
               0,
               engine::ToSeconds(simulator.now().time_since_epoch()),
               0.0};
  run.frames = static_cast<int>(run.taught_path_in_world.size());
  run.wall_time_s = WallSecondsSince(wall_start);
  run.drift_deg = std::max(drift_deg, last_drift_deg);
  for (size_t i = 1; i < run.taught_path_in_world.size(); ++i) {
    run.path_length_m +=
        (run.taught_path_in_world[i] - run.taught_path_in_world[i - 1]).norm();
  }
  return run;
}

engine::Result<RepeatRun> Repeat(const World& world, const TeachRun& taught,
                                 int trim_levels,
                                 engine::RepeatDirection direction,
                                 uint64_t seed,
                                 const ExperimentOptions& options) {
  if (engine::Status s = options.Validate(); !s) return s.error();
  const int full_height = taught.map.height();
  if (trim_levels < 0 || trim_levels >= full_height) {
    return engine::InvalidArgument(
        "trim " + std::to_string(trim_levels) + " must be in [0, " +
            std::to_string(full_height) + "), the taught map's height",
        "/trim");
  }
  const auto wall_start = std::chrono::steady_clock::now();

  engine::LtMap map = taught.map;
  if (engine::Status s = map.PruneLevels(trim_levels); !s)
    return Prefixed("prune", s.error());

  RepeatRun r;
  r.trim = trim_levels;
  r.direction = direction;
  r.seed = seed;
  r.height = map.height();
  r.viewframes = map.viewframe_count();
  const engine::MemoryUsage memory = map.Memory();
  r.landmarks = memory.landmark_count;
  r.memory_bytes = memory.total_bytes();
  const int64_t full_bytes = taught.map.Memory().total_bytes();
  r.memory_pct = full_bytes > 0 ? 100.0 * static_cast<double>(r.memory_bytes) /
                                      static_cast<double>(full_bytes)
                                : 0.0;
  for (int k = 0; k < map.viewframe_count(); ++k) {
    r.viewframes_in_world.push_back(
        taught.route.WorldFromRoute(map.viewframe(k).position_in_route));
    r.viewframe_landmarks.push_back(map.ViewframeLandmarkCount(k));
  }

  engine::RepeaterOptions repeater_options = options.repeater;
  repeater_options.direction = direction;
  engine::Result<engine::Repeater> repeater =
      engine::Repeater::Create(map, repeater_options, seed);
  if (!repeater) return Prefixed("repeater", repeater.error());

  // A fresh robot where the run starts, facing the way teaching drove.
  World placed = world;
  placed.world_from_start = direction == engine::RepeatDirection::kForward
                                ? taught.world_from_start
                                : taught.world_from_end;
  Simulator simulator(placed, options.simulator, seed);
  const SimulatedClock clock(simulator);
  std::unique_ptr<CameraSource> camera = MakeCamera(options, simulator, clock);
  SimBase base(simulator);

  const auto reached = [&](int viewframe, const PlanarPose& pose) {
    const Eigen::Vector3d at = taught.route.RouteFromWorld(Xy(pose));
    r.viewframe_error_m += (at - map.viewframe(viewframe).position_in_route)
                               .norm();  // summed here, averaged below
    ++r.viewframes_reached;
  };
  double path_error_sum_m = 0.0;
  const engine::Duration limit =
      engine::FromSeconds(options.repeat_time_factor * taught.sim_time_s);
  const engine::Duration stalled_limit =
      engine::FromSeconds(options.stalled_limit_s);
  engine::Timestamp last_following = simulator.now();
  while (!repeater->finished() && simulator.now().time_since_epoch() < limit &&
         simulator.now() - last_following < stalled_limit) {
    engine::Result<engine::Observation> o = camera->Next(kFrameTimeout);
    if (!o) {
      if (o.error().code == engine::ErrorCode::kDeadlineExceeded) continue;
      return Prefixed("repeat camera", o.error());
    }
    const PlanarPose pose = simulator.robot().world_from_body();
    r.repeat_path_in_world.push_back(Xy(pose));
    path_error_sum_m +=
        DistanceToPolyline(Xy(pose), taught.taught_path_in_world);
    const int target = repeater->current_viewframe();
    engine::Result<engine::RepeatTelemetry> t = repeater->Step(*o);
    if (!t) return Prefixed("repeat", t.error());
    if (t->mode == engine::RepeatMode::kFollowing) last_following = o->stamp;
    if (t->mode == engine::RepeatMode::kLost ||
        t->mode == engine::RepeatMode::kSearching) {
      ++r.lost_frames;
    }
    r.searched = r.searched || t->searching;
    if (t->switched_from >= 0) reached(t->switched_from, pose);
    if (t->mode == engine::RepeatMode::kGoalReached && t->switched_from < 0)
      reached(target, pose);
    if (engine::Status s =
            base.Send({t->command.linear_mps, t->command.angular_radps});
        !s) {
      return Prefixed("repeat base", s.error());
    }
  }

  const int goal = direction == engine::RepeatDirection::kForward
                       ? map.viewframe_count() - 1
                       : 0;
  r.goal_announced = repeater->goal_reached();
  r.final_mode = repeater->mode();
  r.goal_error_m =
      (taught.route.RouteFromWorld(Xy(simulator.robot().world_from_body())) -
       map.viewframe(goal).position_in_route)
          .norm();
  r.goal_reached =
      r.goal_announced && r.goal_error_m <= options.goal_tolerance_m;
  r.frames = static_cast<int>(r.repeat_path_in_world.size());
  r.path_error_m = r.frames > 0 ? path_error_sum_m / r.frames : 0.0;
  if (r.viewframes_reached > 0) r.viewframe_error_m /= r.viewframes_reached;
  r.sim_time_s = engine::ToSeconds(simulator.now().time_since_epoch());
  r.teach_drift_deg = taught.drift_deg;
  if (taught.path_length_m > 0.0)
    r.viewframes_per_m = r.viewframes / taught.path_length_m;
  if (taught.sim_time_s > 0.0) r.repeat_time_ratio = r.sim_time_s / taught.sim_time_s;
  r.wall_time_s = WallSecondsSince(wall_start);
  return r;
}

}  // namespace ltnav::drivers::sim
