#include "engine/teach_repeat/repeater.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <optional>
#include <utility>
#include <vector>

#include "engine/common/angles.h"
#include "engine/teach_repeat/teacher.h"
#include "tests/engine/teach_repeat/planar_world.h"

namespace ltnav::engine {
namespace {

using test::PlanarPose2;
using test::PlanarWorld;
using test::PlanarWorldOptions;

constexpr uint64_t kSeed = 5;
constexpr double kFrameS = 0.2;    // 5 Hz, paper §VI
constexpr double kGoalTolM = 0.3;  // final distance to the goal viewframe
constexpr double kPathTolM = 0.3;  // largest lateral offset on a line
constexpr double kHeadingTolRad = DegToRad(10.0);

// Teaches a straight route along +x from 0 to 10 m (route frame = world).
LtMap TeachStraightRoute(PlanarWorld& world) {
  Result<Teacher> teacher = Teacher::Create(TeacherOptions{}, kSeed);
  EXPECT_TRUE(teacher.has_value());
  double t_s = 0.0;
  for (double x = 0.0; x <= 10.0 + 1e-9; x += 0.1, t_s += kFrameS) {
    const PlanarPose2 p{x, 0.0, 0.0};
    EXPECT_TRUE(teacher->Observe(world.Observe(p, t_s), test::Position(p)));
  }
  Result<LtMap> map = teacher->Finish();
  EXPECT_TRUE(map.has_value()) << map.error().message;
  return std::move(map).value();
}

// The straight route taught from the default world, once per process: most
// tests here repeat that same teach (the same world, teacher seed and drive),
// and under the sanitizers a teach takes seconds (ctest runs each suite of
// that build in one process). `world` is the world as the teach left it, so
// a test's repeat sees the same noise as after its own teach.
struct TaughtRoute {
  PlanarWorld world;
  LtMap map;
};
const TaughtRoute& DefaultStraightRoute() {
  static const TaughtRoute route = [] {
    PlanarWorld world(PlanarWorldOptions{});
    LtMap map = TeachStraightRoute(world);
    return TaughtRoute{std::move(world), std::move(map)};
  }();
  return route;
}

Repeater NewRepeater(const LtMap& map, const RepeaterOptions& options) {
  Result<Repeater> repeater = Repeater::Create(map, options, kSeed);
  EXPECT_TRUE(repeater.has_value()) << repeater.error().message;
  return std::move(repeater).value();
}

struct RepeatRun {
  bool goal_reached = false;
  PlanarPose2 end;
  double max_abs_y_m = 0.0;
  int turn_back_switches = 0;
  int switches = 0;
};

// Closed loop: the unicycle follows the repeater's commands.
RepeatRun RepeatClosedLoop(PlanarWorld& world, const LtMap& map,
                           const RepeaterOptions& options, PlanarPose2 pose,
                           int max_ticks) {
  Repeater repeater = NewRepeater(map, options);
  RepeatRun run;
  for (int tick = 0; tick < max_ticks && !repeater.goal_reached(); ++tick) {
    Result<RepeatTelemetry> t =
        repeater.Step(world.Observe(pose, tick * kFrameS));
    EXPECT_TRUE(t.has_value()) << t.error().message;
    if (!t) break;
    run.switches += t->switch_reason != SwitchReason::kNone ? 1 : 0;
    run.turn_back_switches +=
        t->switch_reason == SwitchReason::kTurnedBack ? 1 : 0;
    test::Drive(t->command.linear_mps, t->command.angular_radps, kFrameS, pose);
    run.max_abs_y_m = std::max(run.max_abs_y_m, std::abs(pose.y_m));
  }
  run.goal_reached = repeater.goal_reached();
  run.end = pose;
  return run;
}

double DistanceTo(const PlanarPose2& p, const Eigen::Vector3d& q) {
  return std::hypot(p.x_m - q.x(), p.y_m - q.y());
}

// Stands `frames` frames at `pose` (Z∞'s "no translation" counts after
// RepeaterOptions::at_reference_frames in a row), the last at time 0;
// returns the last frame's telemetry.
Result<RepeatTelemetry> StandAt(Repeater& repeater, PlanarWorld& world,
                                const PlanarPose2& pose, int frames = 2) {
  Result<RepeatTelemetry> t = InvalidArgument("no frame");
  for (int i = frames - 1; i >= 0; --i) {
    t = repeater.Step(world.Observe(pose, -i * kFrameS));
    if (!t) break;
  }
  return t;
}

// The wheels' odometry of the unicycle: exact here, the Repeater only uses
// its changes.
TeachOdometry OdometryOf(const PlanarPose2& pose) {
  return {pose.x_m, pose.y_m, pose.yaw_rad};
}

TEST(Repeater, FollowsTheRouteForwardToTheGoal) {
  PlanarWorld world = DefaultStraightRoute().world;
  const LtMap map = DefaultStraightRoute().map;
  ASSERT_GE(map.viewframe_count(), 4);

  const RepeatRun run = RepeatClosedLoop(world, map, RepeaterOptions{},
                                         {0.0, 0.15, DegToRad(20.0)},
                                         /*max_ticks=*/600);

  EXPECT_TRUE(run.goal_reached);
  const Eigen::Vector3d goal =
      map.viewframe(map.viewframe_count() - 1).position_in_route;
  EXPECT_LT(DistanceTo(run.end, goal), kGoalTolM);
  EXPECT_LT(run.max_abs_y_m, kPathTolM);
  EXPECT_GE(run.switches, map.viewframe_count() - 1);
}

TEST(Repeater, ReachesTheGoalOfAResumedTeach) {
  PlanarWorld world(PlanarWorldOptions{});
  Result<Teacher> first = Teacher::Create(TeacherOptions{}, kSeed);
  ASSERT_TRUE(first.has_value());
  double t_s = 0.0;
  for (double x = 0.0; x <= 5.0 + 1e-9; x += 0.1, t_s += kFrameS) {
    const PlanarPose2 p{x, 0.0, 0.0};
    ASSERT_TRUE(first->Observe(world.Observe(p, t_s), test::Position(p)));
  }
  Result<LtMap> snapshot = LtMap::FromSnapshot(first->map().Snapshot());
  ASSERT_TRUE(snapshot.has_value());
  Result<Teacher> resumed =
      Teacher::Resume(TeacherOptions{}, std::move(snapshot).value(), kSeed);
  ASSERT_TRUE(resumed.has_value()) << resumed.error().message;
  for (double x = 5.0; x <= 10.0 + 1e-9; x += 0.1, t_s += kFrameS) {
    const PlanarPose2 p{x, 0.0, DegToRad(30.0)};  // restarted turned
    ASSERT_TRUE(resumed->Observe(world.Observe(p, t_s), test::Position(p)));
  }
  Result<LtMap> map = resumed->Finish();
  ASSERT_TRUE(map.has_value()) << map.error().message;

  const RepeatRun run = RepeatClosedLoop(world, *map, RepeaterOptions{},
                                         {0.0, 0.0, 0.0}, /*max_ticks=*/600);

  EXPECT_TRUE(run.goal_reached);
  const Eigen::Vector3d goal =
      map->viewframe(map->viewframe_count() - 1).position_in_route;
  EXPECT_GT(goal.x(), 9.5);
  EXPECT_LT(DistanceTo(run.end, goal), kGoalTolM);
  EXPECT_LT(run.max_abs_y_m, kPathTolM);
}

TEST(Repeater, HomesInReverseToTheOrigin) {
  PlanarWorld world = DefaultStraightRoute().world;
  const LtMap map = DefaultStraightRoute().map;
  RepeaterOptions options;
  options.direction = RepeatDirection::kReverse;

  // At the goal, still facing the way it was taught: it must turn round.
  const RepeatRun run = RepeatClosedLoop(world, map, options, {10.0, 0.0, 0.0},
                                         /*max_ticks=*/800);

  EXPECT_TRUE(run.goal_reached);
  EXPECT_LT(DistanceTo(run.end, map.viewframe(0).position_in_route), kGoalTolM);
  EXPECT_LT(run.max_abs_y_m, kPathTolM);
}

// The straight route's map with no far set at its goal viewframe: every
// landmark on the route's right (route-frame y < 0) that the goal's branch
// shares with the viewframe before it moves down into that viewframe's end
// node, and the goal's own nodes lose theirs. The goal's landmarks then all
// lie on one side, which Z∞ refuses as a far set (the §IV azimuth-gap
// guard: translation could pass for rotation), while the viewframe before
// it still holds both sides. (So a slow teach left the goal of a route in
// the lab, many viewframes a few centimetres apart.)
LtMap WithoutAFarSetAtTheGoal(const LtMap& taught) {
  LtMapSnapshot snapshot = taught.Snapshot();
  const int goal = taught.viewframe_count() - 1;
  std::vector<int32_t> goal_branch, before_branch;
  taught.BranchNodes(goal, &goal_branch);
  taught.BranchNodes(goal - 1, &before_branch);
  // A new end node for the viewframe before the goal, below its old one.
  Viewframe& before = snapshot.viewframes[goal - 1];
  const auto before_end = static_cast<int32_t>(snapshot.nodes.size());
  snapshot.nodes.push_back({before.end_node, {}, {}});
  before.end_node = before_end;
  for (const int32_t node : goal_branch) {
    const bool shared =
        std::count(before_branch.begin(), before_branch.end(), node) > 0;
    std::vector<Landmark> kept;
    for (const Landmark& l : snapshot.nodes[node].landmarks) {
      if (l.bearing_in_route().y() >= 0.0) {
        kept.push_back(l);
      } else if (shared) {
        snapshot.nodes[before_end].landmarks.push_back(l);
      }
    }
    snapshot.nodes[node].landmarks = std::move(kept);
    snapshot.nodes[node].track_ids.clear();
  }
  Result<LtMap> map = LtMap::FromSnapshot(snapshot);
  EXPECT_TRUE(map.has_value()) << map.error().message;
  return std::move(map).value();
}

// Homing from the goal of that route: the robot stands at its first target
// and Z∞ gives no rotation against it, and no earlier rotation exists to
// turn by the wheels. The rotation against the neighbouring viewframes
// (the same route frame) stands in: the robot takes the viewframe it stands
// at, leaves, and reaches the origin. Without it (0 neighbours) it never
// gets a direction, searches, and gives up where it stands.
TEST(Repeater, HomesFromAGoalWhoseViewframeHasNoFarSet) {
  PlanarWorld world = DefaultStraightRoute().world;
  const LtMap map = WithoutAFarSetAtTheGoal(DefaultStraightRoute().map);
  ASSERT_GE(map.viewframe_count(), 4);
  for (const int neighbours : {2, 0}) {
    RepeaterOptions options;
    options.direction = RepeatDirection::kReverse;
    options.neighbour_rotation_viewframes = neighbours;
    Repeater repeater = NewRepeater(map, options);
    PlanarPose2 pose{10.0, 0.0, 0.0};
    ZinfStatus first_status = ZinfStatus::kOk;
    int borrowed = 0;
    for (int tick = 0; tick < 1200 && !repeater.finished(); ++tick) {
      Result<RepeatTelemetry> t =
          repeater.Step(world.Observe(pose, tick * kFrameS), OdometryOf(pose));
      ASSERT_TRUE(t.has_value()) << t.error().message;
      if (tick == 0) first_status = t->zinf_status;
      borrowed += t->rotation_viewframe >= 0 ? 1 : 0;
      test::Drive(t->command.linear_mps, t->command.angular_radps, kFrameS,
                  pose);
    }
    if (neighbours > 0) {
      EXPECT_TRUE(repeater.goal_reached());
      EXPECT_LT(DistanceTo(pose, map.viewframe(0).position_in_route),
                kGoalTolM);
      EXPECT_GE(borrowed, 1);
    } else {
      // What the map gives without the neighbours: no rotation at the
      // start, and no way on.
      EXPECT_EQ(first_status, ZinfStatus::kNoFarSet);
      EXPECT_FALSE(repeater.goal_reached());
      EXPECT_EQ(repeater.mode(), RepeatMode::kGaveUp);
      EXPECT_EQ(borrowed, 0);
    }
  }
}

// Two frames at the viewframe (one "no translation" frame is not enough,
// RepeaterOptions::at_reference_frames) take it as reached.
TEST(Repeater, SwitchesWhenAtTheViewframe) {
  PlanarWorld world = DefaultStraightRoute().world;
  const LtMap map = DefaultStraightRoute().map;
  Repeater repeater = NewRepeater(map, RepeaterOptions{});
  const Eigen::Vector3d at = map.viewframe(0).position_in_route;

  Result<RepeatTelemetry> t = StandAt(repeater, world, {at.x(), at.y(), 0.0});

  ASSERT_TRUE(t.has_value());
  EXPECT_TRUE(t->switch_reason == SwitchReason::kSimilarity ||
              t->switch_reason == SwitchReason::kAtReference)
      << SwitchReasonName(t->switch_reason);
  EXPECT_EQ(t->switched_from, 0);
  EXPECT_EQ(repeater.current_viewframe(), 1);
}

// After the switch to viewframe 1 at the start, the robot stands past
// viewframe 1: the direction points backwards.
struct PassedViewframe {
  PlanarWorld world = DefaultStraightRoute().world;
  LtMap map = DefaultStraightRoute().map;
  PlanarPose2 past() const {
    const Eigen::Vector3d v1 = map.viewframe(1).position_in_route;
    return {v1.x() + 1.0, 0.0, 0.0};
  }
};

// The landmarks behind the Camera view (Fig. 5): the far set is seen where
// it was taught (once derotated), the near set's taught bearings are where
// the world puts them from the viewframe, and its flow points away from the
// viewframe's direction.
TEST(Repeater, ReportsTheLandmarksZinfUsed) {
  PassedViewframe scene;
  Repeater repeater = NewRepeater(scene.map, RepeaterOptions{});
  const Eigen::Vector3d v0 = scene.map.viewframe(0).position_in_route;
  ASSERT_TRUE(
      StandAt(repeater, scene.world, {v0.x(), v0.y(), 0.0}).has_value());
  ASSERT_EQ(repeater.current_viewframe(), 1);
  const Eigen::Vector3d v1 = scene.map.viewframe(1).position_in_route;
  // Before viewframe 1, off the route, turned left.
  const PlanarPose2 pose{v1.x() - 0.6, 0.25, 0.5};
  Result<RepeatTelemetry> t = repeater.Step(scene.world.Observe(pose, kFrameS));
  ASSERT_TRUE(t.has_value());

  const Eigen::Matrix3d body_from_world =
      Eigen::AngleAxisd(-pose.yaw_rad, Eigen::Vector3d::UnitZ())
          .toRotationMatrix();
  const Eigen::Vector3d here(pose.x_m, pose.y_m, 0.0);
  const Eigen::Vector3d homing = (body_from_world * (v1 - here)).normalized();
  // The world landmark seen along `bearing` from here (none: nullptr).
  const auto seen = [&](const Bearing& bearing) -> const test::PlanarLandmark* {
    for (const test::PlanarLandmark& l : scene.world.landmarks()) {
      const Eigen::Vector3d b =
          (body_from_world * (l.position_m - here)).normalized();
      if (std::acos(std::clamp(b.dot(bearing), -1.0, 1.0)) < DegToRad(0.5))
        return &l;
    }
    return nullptr;
  };
  int far = 0, near = 0, near_right = 0, near_away = 0;
  for (const UsedLandmark& u : t->used) {
    EXPECT_NEAR(u.bearing_in_body.norm(), 1.0, 1e-9);
    EXPECT_NEAR(u.taught_in_body.norm(), 1.0, 1e-9);
    const double moved = std::acos(
        std::clamp(u.bearing_in_body.dot(u.taught_in_body), -1.0, 1.0));
    if (u.far) {
      ++far;
      EXPECT_LT(moved, DegToRad(2.0));
      continue;
    }
    ++near;
    const test::PlanarLandmark* l = seen(u.bearing_in_body);
    if (l != nullptr) {
      const Eigen::Vector3d from_v1 =
          (body_from_world * (l->position_m - v1)).normalized();
      near_right += std::acos(std::clamp(from_v1.dot(u.taught_in_body), -1.0,
                                         1.0)) < DegToRad(2.0);
    }
    // Travelling towards the viewframe, a landmark moves away from it.
    near_away += homing.dot(u.taught_in_body) < homing.dot(u.bearing_in_body);
  }
  EXPECT_GE(far, 20);
  EXPECT_GE(near, 20);
  EXPECT_GE(near_right, near * 9 / 10) << near_right << " of " << near;
  EXPECT_GE(near_away, near * 9 / 10) << near_away << " of " << near;
}

TEST(Repeater, TurnBackSwitchIsBlockedUntilTheTimeout) {
  PassedViewframe scene;
  RepeaterOptions options;
  options.heading_match_rad = 0.0;  // the timeout alone
  Repeater repeater = NewRepeater(scene.map, options);
  const Eigen::Vector3d v0 = scene.map.viewframe(0).position_in_route;
  Result<RepeatTelemetry> first =
      StandAt(repeater, scene.world, {v0.x(), v0.y(), 0.0});
  ASSERT_TRUE(first.has_value());
  ASSERT_EQ(repeater.current_viewframe(), 1);

  double switched_at_s = -1.0;
  for (int tick = 1; tick <= 40 && switched_at_s < 0.0; ++tick) {
    Result<RepeatTelemetry> t =
        repeater.Step(scene.world.Observe(scene.past(), tick * kFrameS));
    ASSERT_TRUE(t.has_value());
    if (t->switch_reason != SwitchReason::kNone) {
      EXPECT_EQ(t->switch_reason, SwitchReason::kTurnedBack);
      switched_at_s = tick * kFrameS;
    } else if (t->has_direction) {
      EXPECT_GT(std::abs(t->homing_azimuth_rad), options.turn_back_rad);
    }
  }

  EXPECT_NEAR(switched_at_s, ToSeconds(options.turn_back_block), 1e-9);
  EXPECT_EQ(repeater.current_viewframe(), 2);
}

TEST(Repeater, MatchingHeadingEndsTheTurnBackBlock) {
  PassedViewframe scene;
  Repeater repeater = NewRepeater(scene.map, RepeaterOptions{});
  const Eigen::Vector3d v0 = scene.map.viewframe(0).position_in_route;
  ASSERT_TRUE(StandAt(repeater, scene.world, {v0.x(), v0.y(), 0.0}));
  // Facing viewframe 1 from before it: the heading matches.
  const Eigen::Vector3d v1 = scene.map.viewframe(1).position_in_route;
  Result<RepeatTelemetry> facing =
      repeater.Step(scene.world.Observe({v1.x() - 1.0, 0.0, 0.0}, kFrameS));
  ASSERT_TRUE(facing.has_value());
  ASSERT_TRUE(facing->has_direction);
  EXPECT_FALSE(facing->turn_back_blocked);

  SwitchReason reason = SwitchReason::kNone;
  int tick = 2;
  for (; tick < 10 && reason == SwitchReason::kNone; ++tick) {
    Result<RepeatTelemetry> t =
        repeater.Step(scene.world.Observe(scene.past(), tick * kFrameS));
    ASSERT_TRUE(t.has_value());
    reason = t->switch_reason;
  }

  EXPECT_EQ(reason, SwitchReason::kTurnedBack);
  EXPECT_LT(tick * kFrameS, ToSeconds(RepeaterOptions{}.turn_back_block));
}

TEST(Repeater, MedianDirectionHoldsAtTheSeam) {
  // Homing in reverse along -x: the route-frame directions scatter about
  // ±180°. An even window averages its two middle values; cut at the wrong
  // place that average is 0° and the robot would turn round.
  PlanarWorld world = DefaultStraightRoute().world;
  const LtMap map = DefaultStraightRoute().map;
  RepeaterOptions options;
  options.direction = RepeatDirection::kReverse;
  options.k_max = 4;
  Repeater repeater = NewRepeater(map, options);
  const int last = map.viewframe_count() - 1;
  const Eigen::Vector3d at = map.viewframe(last).position_in_route;
  ASSERT_TRUE(StandAt(repeater, world, {at.x(), at.y(), kPi}));
  ASSERT_EQ(repeater.current_viewframe(), last - 1);
  const Eigen::Vector3d next = map.viewframe(last - 1).position_in_route;
  const PlanarPose2 between{0.5 * (at.x() + next.x()), 0.0, -kPi};

  int with_direction = 0;
  for (int tick = 1; tick <= 8; ++tick) {
    Result<RepeatTelemetry> t =
        repeater.Step(world.Observe(between, tick * kFrameS));
    ASSERT_TRUE(t.has_value());
    EXPECT_EQ(t->switch_reason, SwitchReason::kNone);
    if (!t->has_direction) continue;
    ++with_direction;
    EXPECT_LT(std::abs(t->homing_azimuth_rad), kHeadingTolRad);
  }

  EXPECT_GE(with_direction, 4);
}

TEST(Repeater, StopsWhenLostAndResumesWhenTheRouteIsBack) {
  PlanarWorld world = DefaultStraightRoute().world;
  const LtMap map = DefaultStraightRoute().map;
  RepeaterOptions options;
  options.search_max_loops = 0;  // no search: stop and wait
  Repeater repeater = NewRepeater(map, options);
  const double lost_s = ToSeconds(options.lost_timeout);

  RepeatTelemetry last;
  int tick = 0;
  for (; tick * kFrameS <= lost_s + kFrameS; ++tick) {
    Observation blind;  // nothing seen
    blind.stamp = Timestamp(FromSeconds(tick * kFrameS));
    Result<RepeatTelemetry> t = repeater.Step(blind);
    ASSERT_TRUE(t.has_value());
    EXPECT_EQ(t->command.linear_mps, 0.0);
    last = *t;
  }
  EXPECT_EQ(last.mode, RepeatMode::kLost);

  const Eigen::Vector3d v1 = map.viewframe(1).position_in_route;
  Result<RepeatTelemetry> back =
      repeater.Step(world.Observe({0.5 * v1.x(), 0.0, 0.0}, tick * kFrameS));

  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->mode, RepeatMode::kFollowing);
}

Observation Blind(int tick) {
  Observation blind;  // nothing seen
  blind.stamp = Timestamp(FromSeconds(tick * kFrameS));
  return blind;
}

TEST(Repeater, SearchesWhenLostAndResumesWhenTheRouteIsBack) {
  PlanarWorld world = DefaultStraightRoute().world;
  const LtMap map = DefaultStraightRoute().map;
  Repeater repeater = NewRepeater(map, RepeaterOptions{});
  const RepeaterOptions defaults;
  const double lost_s = ToSeconds(defaults.lost_timeout);
  const double circle_s =
      2.0 * kPi * (defaults.search_width_m / 4.0) / defaults.search_speed_mps;
  int tick = 0;
  bool turned_left = false;
  bool turned_right = false;

  for (; tick * kFrameS < lost_s + 1.5 * circle_s; ++tick) {
    Result<RepeatTelemetry> t = repeater.Step(Blind(tick));
    ASSERT_TRUE(t.has_value());
    if (tick * kFrameS < lost_s - 1e-9) {
      EXPECT_EQ(t->command.linear_mps, 0.0);  // waits before searching
      EXPECT_FALSE(t->searching);
      continue;
    }
    ASSERT_EQ(t->mode, RepeatMode::kSearching);
    EXPECT_TRUE(t->searching);
    EXPECT_EQ(t->search_loop, 1);
    EXPECT_GT(t->command.linear_mps, 0.0);
    turned_left = turned_left || t->command.angular_radps > 0.0;
    turned_right = turned_right || t->command.angular_radps < 0.0;
  }
  const Eigen::Vector3d v1 = map.viewframe(1).position_in_route;
  Result<RepeatTelemetry> back =
      repeater.Step(world.Observe({0.5 * v1.x(), 0.0, 0.0}, tick * kFrameS));

  EXPECT_TRUE(turned_left);   // the lying 8: a circle to the left,
  EXPECT_TRUE(turned_right);  // then one to the right
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->mode, RepeatMode::kFollowing);
  EXPECT_TRUE(back->reacquired);
  EXPECT_FALSE(back->searching);
}

TEST(Repeater, GivesUpAndStopsAfterTheLastSearchLoop) {
  PlanarWorld world = DefaultStraightRoute().world;
  const LtMap map = DefaultStraightRoute().map;
  RepeaterOptions options;
  options.search_max_loops = 1;
  Repeater repeater = NewRepeater(map, options);
  const double loop_s = 2.0 * 2.0 * kPi * (options.search_width_m / 4.0) /
                        options.search_speed_mps;
  const double give_up_s = ToSeconds(options.lost_timeout) + loop_s;
  int tick = 0;
  for (; tick * kFrameS < give_up_s + 2 * kFrameS; ++tick) {
    ASSERT_TRUE(repeater.Step(Blind(tick)));
  }

  // Terminal: even the route in full view does not restart it.
  const Eigen::Vector3d v1 = map.viewframe(1).position_in_route;
  Result<RepeatTelemetry> after =
      repeater.Step(world.Observe({v1.x(), 0.0, 0.0}, tick * kFrameS));

  EXPECT_EQ(repeater.mode(), RepeatMode::kGaveUp);
  EXPECT_TRUE(repeater.finished());
  EXPECT_FALSE(repeater.goal_reached());
  ASSERT_TRUE(after.has_value());
  EXPECT_EQ(after->mode, RepeatMode::kGaveUp);
  EXPECT_EQ(after->command.linear_mps, 0.0);
  EXPECT_EQ(after->command.angular_radps, 0.0);
}

TEST(Repeater, StopAndGoTurnsOnTheSpotBeforeDriving) {
  PlanarWorld world = DefaultStraightRoute().world;
  const LtMap map = DefaultStraightRoute().map;
  RepeaterOptions options;
  options.drive_mode = DriveMode::kStopAndGo;
  Repeater repeater = NewRepeater(map, options);
  PlanarPose2 pose{0.0, 0.0, DegToRad(60.0)};  // facing well off the route
  bool turned_on_the_spot = false;

  for (int tick = 0; tick < 10; ++tick) {
    Result<RepeatTelemetry> t =
        repeater.Step(world.Observe(pose, tick * kFrameS));
    ASSERT_TRUE(t.has_value());
    if (t->drive_phase == DrivePhase::kTurning) {
      EXPECT_EQ(t->command.linear_mps, 0.0);
      turned_on_the_spot = turned_on_the_spot || t->command.angular_radps < 0.0;
    }
    test::Drive(t->command.linear_mps, t->command.angular_radps, kFrameS, pose);
  }

  EXPECT_TRUE(turned_on_the_spot);
}

TEST(Repeater, StopAndGoFollowsTheRouteToTheGoal) {
  PlanarWorld world = DefaultStraightRoute().world;
  const LtMap map = DefaultStraightRoute().map;
  RepeaterOptions options;
  options.drive_mode = DriveMode::kStopAndGo;

  const RepeatRun run =
      RepeatClosedLoop(world, map, options, {0.0, 0.15, DegToRad(20.0)},
                       /*max_ticks=*/1000);

  EXPECT_TRUE(run.goal_reached);
  const Eigen::Vector3d goal =
      map.viewframe(map.viewframe_count() - 1).position_in_route;
  EXPECT_LT(DistanceTo(run.end, goal), kGoalTolM);
  EXPECT_LT(run.max_abs_y_m, kPathTolM);
}

TEST(Repeater, TooDeepATrimEndsInTheSearchAndAStop) {
  PlanarWorld world = DefaultStraightRoute().world;
  LtMap map = DefaultStraightRoute().map;
  ASSERT_TRUE(map.PruneLevels(map.height() - 1));  // the endpoints only
  ASSERT_EQ(map.viewframe_count(), 2);
  Repeater repeater = NewRepeater(map, RepeaterOptions{});
  PlanarPose2 pose{0.0, 0.0, 0.0};
  bool searched = false;
  double fastest_mps = 0.0;

  for (int tick = 0; tick < 2000 && !repeater.finished(); ++tick) {
    Result<RepeatTelemetry> t =
        repeater.Step(world.Observe(pose, tick * kFrameS));
    ASSERT_TRUE(t.has_value());
    searched = searched || t->mode == RepeatMode::kSearching;
    fastest_mps = std::max(fastest_mps, std::abs(t->command.linear_mps));
    test::Drive(t->command.linear_mps, t->command.angular_radps, kFrameS, pose);
  }

  EXPECT_FALSE(repeater.goal_reached());  // never falsely, at the start
  EXPECT_EQ(repeater.mode(), RepeatMode::kGaveUp);
  EXPECT_TRUE(searched);
  EXPECT_LE(fastest_mps, RepeaterOptions{}.max_linear_mps);
}

// Frames 20..32 (2.6 s, shorter than lost_timeout) see nothing, as behind
// a person passing close by. The median window carries the robot through
// the first k_max - 1 of them either way; after that, with odometry, it
// drives on along its last direction, turned by the wheels' yaw, and still
// reaches the goal; without it stands still until the view is back.
TEST(Repeater, CoastsOnOdometryThroughAShortBlindSpell) {
  PlanarWorld world = DefaultStraightRoute().world;
  const LtMap map = DefaultStraightRoute().map;
  for (const bool with_odometry : {true, false}) {
    Repeater repeater = NewRepeater(map, RepeaterOptions{});
    PlanarPose2 pose{0.0, 0.0, 0.0};
    double blind_driven_m = 0.0;
    double blind_max_abs_y_m = 0.0;
    int coasting = 0;
    for (int tick = 0; tick < 600 && !repeater.goal_reached(); ++tick) {
      Observation o = world.Observe(pose, tick * kFrameS);
      const bool blind = tick >= 20 && tick < 33;
      if (blind) o.landmarks.clear();
      Result<RepeatTelemetry> t = repeater.Step(
          o, with_odometry ? std::optional(OdometryOf(pose)) : std::nullopt);
      ASSERT_TRUE(t.has_value()) << t.error().message;
      coasting += t->coasting ? 1 : 0;
      const PlanarPose2 before = pose;
      test::Drive(t->command.linear_mps, t->command.angular_radps, kFrameS,
                  pose);
      if (blind && tick >= 20 + RepeaterOptions{}.k_max) {
        blind_driven_m +=
            std::hypot(pose.x_m - before.x_m, pose.y_m - before.y_m);
        blind_max_abs_y_m = std::max(blind_max_abs_y_m, std::abs(pose.y_m));
      }
      EXPECT_NE(t->mode, RepeatMode::kSearching) << "tick " << tick;
    }
    EXPECT_TRUE(repeater.goal_reached()) << with_odometry;
    if (with_odometry) {
      EXPECT_GT(blind_driven_m, 0.1);
      EXPECT_LT(blind_max_abs_y_m, kPathTolM);
      EXPECT_GE(coasting, 6);
    } else {
      EXPECT_EQ(blind_driven_m, 0.0);
      EXPECT_EQ(coasting, 0);
    }
  }
}

// Pursuit: with the taught positions and the wheels' odometry, while the
// target is closer than pursuit_m the heading follows a viewframe further
// along the route (later in travel order, forward and reverse), and the
// robot still reaches the goal on the line. Without odometry it steers to
// the target, as without pursuit.
TEST(Repeater, SteersToAViewframeFurtherAlongWhileTheTargetIsClose) {
  PlanarWorld world = DefaultStraightRoute().world;
  const LtMap map = DefaultStraightRoute().map;
  for (const RepeatDirection direction :
       {RepeatDirection::kForward, RepeatDirection::kReverse}) {
    for (const bool with_odometry : {true, false}) {
      RepeaterOptions options;
      options.direction = direction;
      options.pursuit_m = 1.5;  // longer than the legs of this map
      Repeater repeater = NewRepeater(map, options);
      const bool forward = direction == RepeatDirection::kForward;
      PlanarPose2 pose{forward ? 0.0 : 10.0, 0.1, forward ? 0.0 : kPi};
      int pursued = 0;
      double max_abs_y_m = 0.0;
      for (int tick = 0; tick < 800 && !repeater.goal_reached(); ++tick) {
        Result<RepeatTelemetry> t = repeater.Step(
            world.Observe(pose, tick * kFrameS),
            with_odometry ? std::optional(OdometryOf(pose)) : std::nullopt);
        ASSERT_TRUE(t.has_value()) << t.error().message;
        if (t->pursuit_viewframe >= 0) {
          ++pursued;
          // Against the target it was chosen for (on a switch, the one
          // left).
          const int target =
              t->switched_from >= 0 ? t->switched_from : t->viewframe;
          EXPECT_TRUE(forward ? t->pursuit_viewframe > target
                              : t->pursuit_viewframe < target)
              << "tick " << tick;
        }
        test::Drive(t->command.linear_mps, t->command.angular_radps, kFrameS,
                    pose);
        max_abs_y_m = std::max(max_abs_y_m, std::abs(pose.y_m));
      }
      EXPECT_TRUE(repeater.goal_reached()) << forward << with_odometry;
      EXPECT_LT(max_abs_y_m, kPathTolM) << forward << with_odometry;
      if (with_odometry) {
        EXPECT_GT(pursued, 10) << forward;
      } else {
        EXPECT_EQ(pursued, 0) << forward;
      }
    }
  }
}

// pursuit_m 0 is off: the heading follows the target, odometry or not.
TEST(Repeater, PursuitOffSteersToTheTarget) {
  PlanarWorld world = DefaultStraightRoute().world;
  const LtMap map = DefaultStraightRoute().map;
  RepeaterOptions options;
  options.pursuit_m = 0.0;
  Repeater repeater = NewRepeater(map, options);
  PlanarPose2 pose{0.0, 0.1, 0.0};
  for (int tick = 0; tick < 800 && !repeater.goal_reached(); ++tick) {
    Result<RepeatTelemetry> t =
        repeater.Step(world.Observe(pose, tick * kFrameS), OdometryOf(pose));
    ASSERT_TRUE(t.has_value()) << t.error().message;
    EXPECT_EQ(t->pursuit_viewframe, -1) << "tick " << tick;
    test::Drive(t->command.linear_mps, t->command.angular_radps, kFrameS, pose);
  }
  EXPECT_TRUE(repeater.goal_reached());
}

// On the last goal_slow_distance_m of the route by the taught positions
// (the wheels' odometry counting down the leg) the speed falls to
// goal_slow_distance_min_fraction at the goal, whatever δ_t says: with
// δ_t's own slowing off, the robot is at a fifth of its speed limit when it
// reaches the goal, and at its full speed without the distance.
TEST(Repeater, SlowsDownOverTheRoutesLastMetresByTheTaughtPositions) {
  PlanarWorld world = DefaultStraightRoute().world;
  const LtMap map = DefaultStraightRoute().map;
  const double goal_x =
      map.viewframe(map.viewframe_count() - 1).position_in_route.x();
  for (const double distance_m : {0.8, 0.0}) {
    RepeaterOptions options;
    options.goal_slow_ratio = 0.0;  // no slowing on δ_t
    options.goal_slow_distance_m = distance_m;
    options.goal_slow_distance_min_fraction = 0.2;
    Repeater repeater = NewRepeater(map, options);
    PlanarPose2 pose{0.0, 0.0, 0.0};
    std::optional<double> speed_at_0_4_m;  // the first command within 0.4 m
    double speed_at_goal = 0.0;
    for (int tick = 0; tick < 800 && !repeater.goal_reached(); ++tick) {
      Result<RepeatTelemetry> t =
          repeater.Step(world.Observe(pose, tick * kFrameS), OdometryOf(pose));
      ASSERT_TRUE(t.has_value()) << t.error().message;
      const double left_m = goal_x - pose.x_m;
      if (!speed_at_0_4_m && left_m < 0.4) {
        speed_at_0_4_m = t->command.linear_mps;
      }
      if (std::abs(left_m) < 0.05 && t->command.linear_mps > speed_at_goal) {
        speed_at_goal = t->command.linear_mps;
      }
      test::Drive(t->command.linear_mps, t->command.angular_radps, kFrameS,
                  pose);
    }
    ASSERT_TRUE(repeater.goal_reached()) << distance_m;
    ASSERT_TRUE(speed_at_0_4_m.has_value()) << distance_m;
    const double limit = options.max_linear_mps;
    if (distance_m > 0.0) {
      // Linear in the distance left: about half the limit at 0.4 m of 0.8.
      EXPECT_LT(*speed_at_0_4_m, 0.6 * limit);
      EXPECT_LE(speed_at_goal,
                1.05 * options.goal_slow_distance_min_fraction * limit);
      EXPECT_LT(std::abs(pose.x_m - goal_x), 0.1) << "stopped at " << pose.x_m;
    } else {
      EXPECT_GT(*speed_at_0_4_m, 0.9 * limit);
    }
  }
}

// A viewframe announced before the wheels drove its leg (in the open δ_t
// says "reached" metres short of it) leaves the rest of that leg ahead:
// the distance left counts it on the next legs. Here the robot stands at
// each viewframe in turn, so each is reached, but the wheels say it never
// moved: on the goal leg the whole route is still left, not just the goal
// leg. With the wheels following the robot it is the distance truly left.
TEST(Repeater, CountsWhatTheWheelsDidNotDriveOfALegAsStillLeft) {
  PlanarWorld world = DefaultStraightRoute().world;
  const LtMap map = DefaultStraightRoute().map;
  const int goal = map.viewframe_count() - 1;
  const Eigen::Vector3d g = map.viewframe(goal).position_in_route;
  const double route_m = g.x() - map.viewframe(0).position_in_route.x();
  for (const bool wheels_move : {false, true}) {
    RepeaterOptions options;
    options.goal_slow_distance_m = 0.8;
    Repeater repeater = NewRepeater(map, options);
    double t_s = 0.0;
    std::optional<RepeatTelemetry> last;
    for (int frames = 0; repeater.current_viewframe() != goal; ++frames) {
      ASSERT_LT(frames, 40 * goal)
          << "stuck at viewframe " << repeater.current_viewframe();
      const Eigen::Vector3d at =
          map.viewframe(repeater.current_viewframe()).position_in_route;
      const PlanarPose2 pose{at.x(), at.y(), 0.0};
      Result<RepeatTelemetry> t =
          repeater.Step(world.Observe(pose, t_s),
                        OdometryOf(wheels_move ? pose : PlanarPose2{}));
      t_s += kFrameS;
      ASSERT_TRUE(t.has_value()) << t.error().message;
      last = *t;
    }
    ASSERT_TRUE(last.has_value());
    const Eigen::Vector3d before = map.viewframe(goal - 1).position_in_route;
    if (wheels_move) {
      EXPECT_NEAR(last->route_left_m, g.x() - before.x(), 0.02);
    } else {
      EXPECT_GT(last->route_left_m, route_m - 0.05)
          << "the goal leg alone is " << g.x() - before.x() << " m";
    }
  }
}

// While the wheels say more than goal_announce_left_m of the route is
// left, δ_t's minimum is not taken for the goal: the robot stands at the
// goal, which is announced when the wheels drove the route, and not when
// they say it never moved.
TEST(Repeater, AnnouncesNoGoalWhileTheWheelsSayMuchOfTheRouteIsLeft) {
  PlanarWorld world = DefaultStraightRoute().world;
  const LtMap map = DefaultStraightRoute().map;
  const int goal = map.viewframe_count() - 1;
  for (const bool wheels_move : {true, false}) {
    RepeaterOptions options;
    options.goal_slow_distance_m = 0.8;
    options.goal_announce_left_m = 0.5;
    options.arrival_settle_m = 0.0;  // it stands: settling by time alone
    Repeater repeater = NewRepeater(map, options);
    double t_s = 0.0;
    const auto stand = [&](const Eigen::Vector3d& at) {
      const PlanarPose2 pose{at.x(), at.y(), 0.0};
      ASSERT_TRUE(repeater
                      .Step(world.Observe(pose, t_s),
                            OdometryOf(wheels_move ? pose : PlanarPose2{}))
                      .has_value());
      t_s += kFrameS;
    };
    for (int frames = 0; repeater.current_viewframe() != goal; ++frames) {
      ASSERT_LT(frames, 40 * goal);
      stand(map.viewframe(repeater.current_viewframe()).position_in_route);
    }
    for (int i = 0; i < 30 && !repeater.goal_reached(); ++i) {
      stand(map.viewframe(goal).position_in_route);
    }
    EXPECT_EQ(repeater.goal_reached(), wheels_move);
    EXPECT_EQ(repeater.current_viewframe(), goal);
  }
}

// The distance slowing caps the speed: a robot that is slow already (here
// Eq. 9's n_max far above the landmarks it matches) goes to the goal as
// slowly as without it, not slower still.
TEST(Repeater, TheGoalSlowingCapsTheSpeedOfARobotThatIsSlowAlready) {
  PlanarWorld world = DefaultStraightRoute().world;
  const LtMap map = DefaultStraightRoute().map;
  const double goal_x =
      map.viewframe(map.viewframe_count() - 1).position_in_route.x();
  RepeaterOptions off;
  off.n_max = 2000;  // speed_scale about a tenth of the cap's floor
  RepeaterOptions on = off;
  on.goal_slow_distance_m = 0.8;
  on.goal_slow_distance_min_fraction = 0.5;
  Repeater slow_off = NewRepeater(map, off);
  Repeater slow_on = NewRepeater(map, on);
  const int goal = map.viewframe_count() - 1;
  double t_s = 0.0;
  // To the goal leg: both stand at each target in turn until it is reached.
  for (int frames = 0; slow_off.current_viewframe() != goal; ++frames) {
    ASSERT_LT(frames, 40 * goal);
    const Eigen::Vector3d at =
        map.viewframe(slow_off.current_viewframe()).position_in_route;
    const PlanarPose2 pose{at.x(), at.y(), 0.0};
    const Observation o = world.Observe(pose, t_s);
    t_s += kFrameS;
    ASSERT_TRUE(slow_off.Step(o, OdometryOf(pose)).has_value());
    ASSERT_TRUE(slow_on.Step(o, OdometryOf(pose)).has_value());
  }
  ASSERT_EQ(slow_on.current_viewframe(), goal);
  const double from_x = map.viewframe(goal - 1).position_in_route.x();
  int compared = 0;
  for (int tick = 0; tick < 40; ++tick) {
    // Both see the same frames along the goal leg.
    const PlanarPose2 pose{from_x + (goal_x - from_x) * tick / 40.0, 0.0, 0.0};
    const Observation o = world.Observe(pose, t_s);
    t_s += kFrameS;
    Result<RepeatTelemetry> a = slow_off.Step(o, OdometryOf(pose));
    Result<RepeatTelemetry> b = slow_on.Step(o, OdometryOf(pose));
    ASSERT_TRUE(a.has_value() && b.has_value());
    if (a->mode != RepeatMode::kFollowing || !a->has_direction ||
        b->mode != RepeatMode::kFollowing) {
      continue;
    }
    ASSERT_LT(a->speed_scale, on.goal_slow_distance_min_fraction);
    EXPECT_DOUBLE_EQ(b->speed_scale, a->speed_scale) << "tick " << tick;
    ++compared;
  }
  EXPECT_GT(compared, 5);
}

// Between teach and repeat a third of the near landmarks around the goal
// moved 0.5 m (furniture): δ_t at the goal never falls to the absolute
// goal threshold any more, but it still has a clear minimum there, and the
// goal is announced at it.
TEST(Repeater, ReachesTheGoalAfterFurnitureNearItMoved) {
  PlanarWorld world = DefaultStraightRoute().world;
  const LtMap map = DefaultStraightRoute().map;
  int moved = 0;
  for (test::PlanarLandmark& l : world.mutable_landmarks()) {
    if (l.far || l.position_m.x() < 6.0 || l.position_m.y() < 0.0) continue;
    if (moved++ % 2 != 0) continue;  // every other one on the left side
    l.position_m += Eigen::Vector3d(0.3, 0.4, 0.0);
  }
  ASSERT_GT(moved, 40);

  const RepeatRun run = RepeatClosedLoop(world, map, RepeaterOptions{},
                                         {0.0, 0.1, DegToRad(10.0)},
                                         /*max_ticks=*/600);

  EXPECT_TRUE(run.goal_reached);
  const Eigen::Vector3d goal =
      map.viewframe(map.viewframe_count() - 1).position_in_route;
  EXPECT_LT(DistanceTo(run.end, goal), 0.25)
      << "stopped at x " << run.end.x_m << ", the goal at " << goal.x();
}

// Open ground: the nearest landmarks 6–12 m to the side, a far horizon:
// the goal is announced where δ_t passed its minimum, close to the goal.
// (The early announcement the minimum rule prevents shows on
// outdoor-campus, tests/experiment: this world is not open enough for it.)
TEST(Repeater, StopsAtTheGoalInTheOpen) {
  PlanarWorldOptions open;
  open.near_count = 300;
  open.near_min_m = 6.0;
  open.near_max_m = 12.0;
  open.max_range_m = 25.0;
  open.visibility_ratio = 4.0;
  PlanarWorld world(open);
  const LtMap map = TeachStraightRoute(world);

  const RepeatRun run = RepeatClosedLoop(world, map, RepeaterOptions{},
                                         {0.0, 0.0, 0.0}, /*max_ticks=*/800);

  EXPECT_TRUE(run.goal_reached);
  const Eigen::Vector3d goal =
      map.viewframe(map.viewframe_count() - 1).position_in_route;
  EXPECT_LT(DistanceTo(run.end, goal), 0.15)
      << "stopped at x " << run.end.x_m << ", the goal at " << goal.x();
}

// The goal leg's first frame is the one most often off (one frame 5–100×
// its neighbours on the tuning worlds): here it is taken 4 m behind the
// goal and to the side, then the robot stands 0.45 m short of the goal.
// With that single frame as the leg's start, δ_t 0.45 m short was below
// 1 % of it, "near", and the goal was announced there once δ_t settled;
// the start is a median of frames, so the goal waits for the robot, and
// is announced where it truly is.
TEST(Repeater, OneOffFrameAtTheGoalLegsStartAnnouncesNoGoalShortOfIt) {
  PlanarWorld world = DefaultStraightRoute().world;
  const LtMap map = DefaultStraightRoute().map;
  Repeater repeater = NewRepeater(map, RepeaterOptions{});
  const int goal = map.viewframe_count() - 1;
  double t_s = 0.0;
  const auto step = [&](const PlanarPose2& pose) {
    Result<RepeatTelemetry> t = repeater.Step(world.Observe(pose, t_s));
    t_s += kFrameS;
    return t;
  };
  // To the goal leg: stand at each target until it is reached.
  for (int frames = 0; repeater.current_viewframe() != goal; ++frames) {
    ASSERT_LT(frames, 40 * goal)
        << "stuck at viewframe " << repeater.current_viewframe();
    const Eigen::Vector3d at =
        map.viewframe(repeater.current_viewframe()).position_in_route;
    ASSERT_TRUE(step({at.x(), at.y(), 0.0}).has_value());
    ASSERT_FALSE(repeater.goal_reached());
  }
  const Eigen::Vector3d g = map.viewframe(goal).position_in_route;

  ASSERT_TRUE(step({g.x() - 4.0, 0.6, 0.0}).has_value());  // the off frame
  for (int i = 0; i < 25; ++i) {
    Result<RepeatTelemetry> t = step({g.x() - 0.45, 0.0, 0.0});
    ASSERT_TRUE(t.has_value());
    EXPECT_FALSE(repeater.goal_reached())
        << "announced 0.45 m short of the goal, frame " << i << ", δ_t "
        << t->delta_t_smoothed << " against the leg's start "
        << t->leg_start_delta_t;
  }
  // On to the goal and standing there: announced.
  for (double x = g.x() - 0.45; x < g.x() && !repeater.goal_reached();
       x += 0.05) {
    ASSERT_TRUE(step({x, 0.0, 0.0}).has_value());
  }
  for (int i = 0; i < 25 && !repeater.goal_reached(); ++i) {
    ASSERT_TRUE(step({g.x(), g.y(), 0.0}).has_value());
  }
  EXPECT_TRUE(repeater.goal_reached());
}

// Put down 0.5 m to the side of the route's start and turned 30° away
// from it (the largest offset the Repeater is meant to hook on from): it
// homes onto the route, follows it, and reaches the goal.
TEST(Repeater, ReacquiresTheRouteFromHalfAMetreAndThirtyDegreesOff) {
  PlanarWorld world = DefaultStraightRoute().world;
  const LtMap map = DefaultStraightRoute().map;
  for (const double side : {1.0, -1.0}) {
    const RepeatRun run = RepeatClosedLoop(
        world, map, RepeaterOptions{}, {0.0, 0.5 * side, DegToRad(30.0) * side},
        /*max_ticks=*/800);

    EXPECT_TRUE(run.goal_reached) << "side " << side;
    const Eigen::Vector3d goal =
        map.viewframe(map.viewframe_count() - 1).position_in_route;
    EXPECT_LT(DistanceTo(run.end, goal), kGoalTolM) << "side " << side;
    EXPECT_LT(std::abs(run.end.y_m), 0.1) << "side " << side;
  }
}

// A wall across the route 3 m on (the robot's front stops 0.2 m short of
// it, as the simulated base's disc does, and the base reports the stall
// while its motors push into it). Without a yield (stall_yield 0): the
// Repeater stops pushing once the stall is held for stall_timeout, backs
// straight off by back_off_m, tries again, and when the wall holds it
// again ends the repeat as blocked, standing, instead of pushing on. The
// same wall gone after the back-off (a door opened, a person who stood in
// the way walked on) costs the back-off only: the goal is reached.
TEST(Repeater, WithoutAYieldBacksOffOnceAtAWallAcrossTheRouteThenEndsBlocked) {
  PlanarWorld world(PlanarWorldOptions{});
  const LtMap map = TeachStraightRoute(world);
  constexpr double kStopX = 2.8;  // the wall at 3 m, the robot's front 0.2 m
  RepeaterOptions options;
  options.stall_yield = Duration::zero();
  for (const bool wall_stays : {true, false}) {
    Repeater repeater = NewRepeater(map, options);
    PlanarPose2 pose{0.0, 0.0, 0.0};
    std::optional<Timestamp> stalled_since;
    bool wall = true;
    int backing_off = 0;
    double min_back_speed = 0.0;
    double back_off_from_x = -1.0;
    double back_off_to_x = 100.0;
    int ticks_stalled = 0;
    Result<RepeatTelemetry> t = InvalidArgument("no frame");
    for (int tick = 0; tick < 400 && !repeater.finished(); ++tick) {
      const double t_s = tick * kFrameS;
      t = repeater.Step(world.Observe(pose, t_s), OdometryOf(pose),
                        stalled_since);
      ASSERT_TRUE(t.has_value()) << t.error().message;
      if (t->mode == RepeatMode::kBackingOff) {
        if (backing_off++ == 0) back_off_from_x = pose.x_m;
        back_off_to_x = std::min(back_off_to_x, pose.x_m);
        min_back_speed = std::min(min_back_speed, t->command.linear_mps);
        if (!wall_stays) wall = false;
      }
      test::Drive(t->command.linear_mps, t->command.angular_radps, kFrameS,
                  pose);
      // The wall: the wheels' common travel stops at it, and the base
      // says so while something holds them.
      const bool pushed = wall && pose.x_m > kStopX;
      if (pushed) pose.x_m = kStopX;
      if (pushed && !stalled_since)
        stalled_since = Timestamp(FromSeconds(t_s + kFrameS));
      if (!pushed) stalled_since.reset();
      ticks_stalled += pushed ? 1 : 0;
    }
    EXPECT_GT(backing_off, 0) << wall_stays;
    EXPECT_LT(min_back_speed, 0.0) << wall_stays;
    EXPECT_NEAR(back_off_from_x - back_off_to_x, options.back_off_m, 0.1)
        << wall_stays;
    if (wall_stays) {
      EXPECT_EQ(repeater.mode(), RepeatMode::kBlocked);
      EXPECT_TRUE(repeater.finished());
      EXPECT_EQ(t->stall_back_offs, 1);
      EXPECT_EQ(t->command.linear_mps, 0.0);
      EXPECT_EQ(t->command.angular_radps, 0.0);
      // Pushed for about stall_timeout twice, not until the tick limit.
      EXPECT_LE(ticks_stalled * kFrameS,
                2.0 * ToSeconds(options.stall_timeout) + 4.0 * kFrameS);
      // Blocked stays blocked.
      Result<RepeatTelemetry> after = repeater.Step(
          world.Observe(pose, 400 * kFrameS), OdometryOf(pose), std::nullopt);
      ASSERT_TRUE(after.has_value());
      EXPECT_EQ(after->mode, RepeatMode::kBlocked);
      EXPECT_EQ(RepeatModeName(after->mode), "blocked");
    } else {
      EXPECT_TRUE(repeater.goal_reached());
    }
  }
}

// What the Repeater did at a wall across the route (see above), tick by
// tick: the modes in order (each once per run of ticks) and the longest
// stretch of each, and the fastest forward command while in a retry.
struct StallRun {
  std::vector<RepeatMode> modes;
  double yield_s = 0.0;          // the longest yield, standing
  double yield_max_mps = 0.0;    // the largest |command| while yielding
  double retry_max_mps = 0.0;    // the fastest forward command in a retry
  double back_off_m = 0.0;       // the longest back-off
  double pushed_s = 0.0;         // time the wheels pushed into the wall
  double after_retry_mps = 0.0;  // fastest forward once no retry was left
  bool goal_reached = false;
  RepeatTelemetry last;
};

// `wall_gone_yielding_s`: the wall goes once the robot has waited that
// long (a person who steps aside); `stalled_while_moving`: the base reports a
// stall from 1 s on, all the time, while the wheels turn freely (a graze it
// slides along).
StallRun RunAtAWall(const RepeaterOptions& options, double wall_gone_yielding_s,
                    bool stalled_while_moving = false) {
  PlanarWorld world(PlanarWorldOptions{});
  static const LtMap map = TeachStraightRoute(world);
  constexpr double kStopX = 2.8;
  Repeater repeater = NewRepeater(map, options);
  PlanarPose2 pose{0.0, 0.0, 0.0};
  std::optional<Timestamp> stalled_since;
  StallRun run;
  double stretch_s = 0.0;
  double back_off_from_x = 0.0;
  bool wall = !stalled_while_moving;
  for (int tick = 0; tick < 1000 && !repeater.finished(); ++tick) {
    const double t_s = tick * kFrameS;
    if (stalled_while_moving && t_s >= 1.0 && !stalled_since)
      stalled_since = Timestamp(FromSeconds(t_s));
    Result<RepeatTelemetry> t = repeater.Step(world.Observe(pose, t_s),
                                              OdometryOf(pose), stalled_since);
    EXPECT_TRUE(t.has_value()) << t.error().message;
    if (!t) return run;
    run.last = *t;
    if (run.modes.empty() || run.modes.back() != t->mode) {
      run.modes.push_back(t->mode);
      stretch_s = 0.0;
      back_off_from_x = pose.x_m;
    }
    stretch_s += kFrameS;
    if (t->mode == RepeatMode::kYielding) {
      if (stretch_s >= wall_gone_yielding_s) wall = false;
      run.yield_s = std::max(run.yield_s, stretch_s);
      run.yield_max_mps =
          std::max({run.yield_max_mps, std::abs(t->command.linear_mps),
                    std::abs(t->command.angular_radps)});
    }
    if (t->mode == RepeatMode::kBackingOff)
      run.back_off_m = std::max(run.back_off_m, back_off_from_x - pose.x_m);
    if (t->stall_retrying)
      run.retry_max_mps = std::max(run.retry_max_mps, t->command.linear_mps);
    const bool retried = std::find(run.modes.begin(), run.modes.end(),
                                   RepeatMode::kYielding) != run.modes.end();
    if (retried && !t->stall_retrying && t->mode == RepeatMode::kFollowing)
      run.after_retry_mps =
          std::max(run.after_retry_mps, t->command.linear_mps);
    test::Drive(t->command.linear_mps, t->command.angular_radps, kFrameS, pose);
    if (stalled_while_moving) continue;
    const bool pushed = wall && pose.x_m > kStopX;
    if (pushed) pose.x_m = kStopX;
    if (pushed && !stalled_since)
      stalled_since = Timestamp(FromSeconds(t_s + kFrameS));
    if (!pushed) stalled_since.reset();
    run.pushed_s += pushed ? kFrameS : 0.0;
  }
  run.goal_reached = repeater.goal_reached();
  return run;
}

// At a wall that stays (defaults): the robot first stops and waits for
// stall_yield, standing (the base reports no stall meanwhile: its motors do
// not push), then retries gently (no faster than stall_retry_mps); the
// wall holds it again, so it backs off back_off_m, retries gently once
// more, and held a third time ends the repeat blocked, standing.
TEST(Repeater, AtAWallWaitsRetriesGentlyBacksOffThenEndsBlocked) {
  const RepeaterOptions options;
  const StallRun run = RunAtAWall(options, /*wall_gone_yielding_s=*/1e9);

  const std::vector<RepeatMode> expected = {
      RepeatMode::kFollowing,  RepeatMode::kYielding,  RepeatMode::kFollowing,
      RepeatMode::kBackingOff, RepeatMode::kFollowing, RepeatMode::kBlocked};
  EXPECT_EQ(run.modes, expected);
  EXPECT_GE(run.yield_s + 1e-9, ToSeconds(options.stall_yield));
  EXPECT_LE(run.yield_s, ToSeconds(options.stall_yield) + 2.0 * kFrameS);
  EXPECT_EQ(run.yield_max_mps, 0.0);
  EXPECT_GT(run.retry_max_mps, 0.0);
  EXPECT_LE(run.retry_max_mps, options.stall_retry_mps + 1e-12);
  EXPECT_NEAR(run.back_off_m, options.back_off_m, 0.1);
  EXPECT_EQ(run.last.stall_back_offs, 1);
  EXPECT_EQ(run.last.command.linear_mps, 0.0);
  EXPECT_EQ(run.last.command.angular_radps, 0.0);
  // Pushed about stall_timeout three times, not on and on.
  EXPECT_LE(run.pushed_s, 3.0 * ToSeconds(options.stall_timeout) + 6 * kFrameS);
}

// A person who stands in the way and steps aside while the robot waits
// (the wall gone 2 s into the wait): the wait and the gentle retry are
// all it costs, no back-off; once the retry got through, the robot drives
// at its usual speed again and reaches the goal.
TEST(Repeater, APersonWhoStepsAsideWhileTheRobotWaitsCostsTheWaitOnly) {
  const RepeaterOptions options;
  const StallRun run = RunAtAWall(options, /*wall_gone_yielding_s=*/2.0);

  EXPECT_TRUE(run.goal_reached);
  EXPECT_EQ(
      std::count(run.modes.begin(), run.modes.end(), RepeatMode::kYielding), 1);
  EXPECT_EQ(
      std::count(run.modes.begin(), run.modes.end(), RepeatMode::kBackingOff),
      0);
  EXPECT_LE(run.retry_max_mps, options.stall_retry_mps + 1e-12);
  EXPECT_GT(run.after_retry_mps, 2.0 * options.stall_retry_mps);
}

// A stall the wheels slide along (the base reports it on and on while the
// robot drives: a graze along a wall, the wheels slowed, not held) is no
// held stall: the repeat goes on to the goal without a yield. Counted
// however far the wheels drove (stall_slide_m 0), the same stall stops it.
TEST(Repeater, AStallTheWheelsSlideAlongIsAGrazeThatStopsNothing) {
  RepeaterOptions options;
  const StallRun graze =
      RunAtAWall(options, 0.0, /*stalled_while_moving=*/true);
  EXPECT_TRUE(graze.goal_reached);
  EXPECT_EQ(
      std::count(graze.modes.begin(), graze.modes.end(), RepeatMode::kYielding),
      0);

  options.stall_slide_m = 0.0;
  const StallRun counted =
      RunAtAWall(options, 0.0, /*stalled_while_moving=*/true);
  EXPECT_GE(std::count(counted.modes.begin(), counted.modes.end(),
                       RepeatMode::kYielding),
            1);
}

TEST(Repeater, RejectsNonFiniteOdometry) {
  PlanarWorld world = DefaultStraightRoute().world;
  const LtMap map = DefaultStraightRoute().map;
  Repeater repeater = NewRepeater(map, RepeaterOptions{});

  Result<RepeatTelemetry> t =
      repeater.Step(world.Observe({0.0, 0.0, 0.0}, 0.0),
                    TeachOdometry{0.0, std::nan(""), 0.0});

  ASSERT_FALSE(t.has_value());
  EXPECT_EQ(t.error().pointer, "/odometry");
}

TEST(Repeater, CreateNeedsACompleteMap) {
  Result<LtMap> map = LtMap::Create(LtMap::Options{});
  ASSERT_TRUE(map.has_value());

  Result<Repeater> repeater = Repeater::Create(*map, RepeaterOptions{}, kSeed);

  ASSERT_FALSE(repeater.has_value());
  EXPECT_EQ(repeater.error().code, ErrorCode::kFailedPrecondition);
}

TEST(Repeater, TurnsOnTheSpotWhileTheHeadingErrorIsLarge) {
  PlanarWorld world = DefaultStraightRoute().world;
  const LtMap map = DefaultStraightRoute().map;
  const RepeaterOptions options;
  Repeater repeater = NewRepeater(map, options);
  PlanarPose2 pose{0.0, 0.0, DegToRad(120.0)};  // facing away from the route
  int turned_on_the_spot = 0;
  int driven = 0;
  for (int tick = 0; tick < 400 && !repeater.goal_reached(); ++tick) {
    Result<RepeatTelemetry> t =
        repeater.Step(world.Observe(pose, tick * kFrameS));
    ASSERT_TRUE(t.has_value()) << t.error().message;
    if (t->has_direction && t->switch_reason == SwitchReason::kNone) {
      if (std::abs(t->homing_azimuth_rad) >= options.stop_heading_rad) {
        EXPECT_EQ(t->command.linear_mps, 0.0)
            << "tick " << tick << ", heading error "
            << RadToDeg(t->homing_azimuth_rad) << " deg";
        turned_on_the_spot += t->command.angular_radps != 0.0 ? 1 : 0;
      } else {
        driven += t->command.linear_mps > 0.0 ? 1 : 0;
      }
    }
    test::Drive(t->command.linear_mps, t->command.angular_radps, kFrameS, pose);
  }
  EXPECT_GT(turned_on_the_spot, 0);
  EXPECT_GT(driven, 0);
  EXPECT_TRUE(repeater.goal_reached());
}

TEST(RepeaterOptions, ValidateNamesTheField) {
  RepeaterOptions options;
  options.k_max = 0;
  EXPECT_EQ(options.Validate().error().pointer, "/k_max");

  options = RepeaterOptions{};
  options.max_linear_mps = std::nan("");
  EXPECT_EQ(options.Validate().error().pointer, "/max_linear_mps");

  options = RepeaterOptions{};
  options.turn_back_rad = 4.0;
  EXPECT_EQ(options.Validate().error().pointer, "/turn_back_rad");

  options = RepeaterOptions{};
  options.stop_heading_rad = 0.0;
  EXPECT_EQ(options.Validate().error().pointer, "/stop_heading_rad");
  options = RepeaterOptions{};
  options.delta_t_trim = 0.95;
  EXPECT_EQ(options.Validate().error().pointer, "/delta_t_trim");
  options = RepeaterOptions{};
  options.passed_rise = 1.0;
  EXPECT_EQ(options.Validate().error().pointer, "/passed_rise");
  options = RepeaterOptions{};
  options.coast_speed_fraction = 0.0;
  EXPECT_EQ(options.Validate().error().pointer, "/coast_speed_fraction");
  options = RepeaterOptions{};
  options.back_off_mps = 0.0;
  EXPECT_EQ(options.Validate().error().pointer, "/back_off_mps");
  options = RepeaterOptions{};
  options.stall_retries = -1;
  EXPECT_EQ(options.Validate().error().pointer, "/stall_retries");
  options = RepeaterOptions{};
  options.stall_yield = -std::chrono::seconds(1);
  EXPECT_EQ(options.Validate().error().pointer, "/stall_yield_s");
  options = RepeaterOptions{};
  options.stall_retry_mps = 0.0;
  EXPECT_EQ(options.Validate().error().pointer, "/stall_retry_mps");
  options = RepeaterOptions{};
  options.stall_slide_m = -0.1;
  EXPECT_EQ(options.Validate().error().pointer, "/stall_slide_m");
}

// Open ground, every landmark 40–60 m to the side: standing 1.5 m short
// of a viewframe, δ_t against it is below switch_delta_t, as low as it
// gets there, and stays so. That is no arrival: the absolute threshold
// says "near" only where δ_t also fell to switch_leg_ratio of its value
// where the leg began (before, the viewframe counted as reached here
// once δ_t settled, within a second). At the viewframe it is reached.
TEST(Repeater, ReachesNoViewframeShortOfItWhereItsLandmarksAreFar) {
  PlanarWorldOptions open;
  open.near_count = 300;
  open.near_min_m = 40.0;
  open.near_max_m = 60.0;
  open.max_range_m = 100.0;
  open.visibility_ratio = 4.0;
  PlanarWorld world(open);
  const LtMap map = TeachStraightRoute(world);
  ASSERT_GE(map.viewframe_count(), 3);
  const RepeaterOptions options;
  Repeater repeater = NewRepeater(map, options);
  double t_s = 0.0;
  const auto step = [&](double x) {
    const PlanarPose2 pose{x, 0.0, 0.0};
    Result<RepeatTelemetry> t =
        repeater.Step(world.Observe(pose, t_s), OdometryOf(pose));
    t_s += kFrameS;
    return t;
  };
  const double start_x = map.viewframe(0).position_in_route.x();
  for (int i = 0; i < 10 && repeater.current_viewframe() == 0; ++i) {
    ASSERT_TRUE(step(start_x).has_value());
  }
  ASSERT_EQ(repeater.current_viewframe(), 1);
  const double x = map.viewframe(1).position_in_route.x();
  for (int i = 0; i < 25; ++i) {
    Result<RepeatTelemetry> t = step(x - 1.5);
    ASSERT_TRUE(t.has_value());
    ASSERT_LT(t->delta_t, options.switch_delta_t) << "frame " << i;
    EXPECT_EQ(repeater.current_viewframe(), 1)
        << "reached 1.5 m short, frame " << i << ", δ_t " << t->delta_t
        << " against the leg's start " << t->leg_start_delta_t;
  }
  for (int i = 0; i < 10 && repeater.current_viewframe() == 1; ++i) {
    ASSERT_TRUE(step(x).has_value());
  }
  EXPECT_EQ(repeater.current_viewframe(), 2);
}

}  // namespace
}  // namespace ltnav::engine
