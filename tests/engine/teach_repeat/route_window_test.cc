#include "engine/teach_repeat/route_window.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <optional>
#include <random>
#include <vector>

#include "engine/common/angles.h"
#include "engine/geometry/rotation.h"
#include "engine/teach_repeat/teacher.h"
#include "tests/engine/teach_repeat/planar_world.h"

namespace ltnav::engine {
namespace {

// A synthetic teach: viewframes every 25 cm along a gentle arc (2° of turn
// per viewframe) between walls 1.4-2.6 m to each side, plus far landmarks
// on a 60 m ring; a wall landmark is seen within 5 m. Bearings carry
// Gaussian noise; a share of them are wrong matches.
struct Scene {
  std::vector<WindowPose> truth;
  std::vector<Eigen::Vector3d> landmarks;
  std::vector<std::vector<WindowObservation>> seen;
};

Scene MakeScene(int poses, double noise_rad, double wrong_fraction,
                uint64_t seed) {
  std::mt19937_64 random(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, noise_rad);
  Scene scene;
  WindowPose p;
  for (int k = 0; k < poses; ++k) {
    scene.truth.push_back(p);
    const double yaw_step = DegToRad(2.0);
    p.x_m += 0.25 * std::cos(p.yaw_rad + 0.5 * yaw_step);
    p.y_m += 0.25 * std::sin(p.yaw_rad + 0.5 * yaw_step);
    p.yaw_rad += yaw_step;
  }
  // Wall landmarks beside the path: 8 per viewframe, and 30 more before
  // the start and past the end.
  auto beside = [&](const WindowPose& at, double along_lo, double along_hi,
                    int count) {
    for (int i = 0; i < count; ++i) {
      const double along = along_lo + u(random) * (along_hi - along_lo);
      const double side = i % 2 == 0 ? 1.0 : -1.0;
      const double lateral = side * (1.4 + 1.2 * u(random));
      const double c = std::cos(at.yaw_rad);
      const double s = std::sin(at.yaw_rad);
      scene.landmarks.emplace_back(at.x_m + along * c - lateral * s,
                                   at.y_m + along * s + lateral * c,
                                   -0.5 + 2.0 * u(random));
    }
  };
  for (const WindowPose& at : scene.truth) beside(at, -0.125, 0.125, 8);
  beside(scene.truth.front(), -3.0, 0.0, 30);
  beside(scene.truth.back(), 0.0, 3.0, 30);
  const int near = static_cast<int>(scene.landmarks.size());
  for (int i = 0; i < 120; ++i) {
    const double a = 2.0 * kPi * u(random);
    scene.landmarks.emplace_back(60.0 * std::cos(a), 60.0 * std::sin(a),
                                 3.0 + 10.0 * u(random));
  }
  for (const WindowPose& pose : scene.truth) {
    const Eigen::Vector3d c(pose.x_m, pose.y_m, 0.0);
    const double cy = std::cos(pose.yaw_rad);
    const double sy = std::sin(pose.yaw_rad);
    std::vector<WindowObservation> seen;
    std::vector<int> visible;
    for (int i = 0; i < static_cast<int>(scene.landmarks.size()); ++i) {
      const Eigen::Vector3d d = scene.landmarks[i] - c;
      if (i < near && d.head<2>().norm() > 5.0) continue;
      visible.push_back(i);
    }
    for (int i : visible) {
      // A wrong match: the bearing of another visible landmark.
      const int shown =
          u(random) < wrong_fraction
              ? visible[static_cast<size_t>(u(random) * visible.size()) %
                        visible.size()]
              : i;
      const Eigen::Vector3d d = scene.landmarks[shown] - c;
      Eigen::Vector3d body(cy * d.x() + sy * d.y(), -sy * d.x() + cy * d.y(),
                           d.z());
      body.normalize();
      Eigen::Vector3d n(noise(random), noise(random), noise(random));
      n -= n.dot(body) * body;
      seen.push_back({static_cast<uint64_t>(i + 1), (body + n).normalized(),
                      std::nullopt});
    }
    scene.seen.push_back(std::move(seen));
  }
  return scene;
}

double Distance(const WindowPose& a, const WindowPose& b) {
  return std::hypot(a.x_m - b.x_m, a.y_m - b.y_m);
}

// Adds the scene's pose k to `window` as the Teacher chains it: `yaw_rad`
// (the window's last estimate) turned by the true turn since pose k−1 plus
// a 0.4° link error, with the distance driven since then; pose 0 exact.
RouteWindow::Refinement AddChained(RouteWindow& window, const Scene& scene,
                                   int k, double yaw_rad) {
  const double turn =
      k == 0 ? 0.0
             : AngleDiff(scene.truth[k].yaw_rad, scene.truth[k - 1].yaw_rad);
  const double error = k == 0 ? 0.0 : DegToRad(0.4);
  return window.Add(yaw_rad + turn + error, scene.seen[k],
                    k == 0 ? std::nullopt
                           : std::optional<double>(
                                 Distance(scene.truth[k], scene.truth[k - 1])));
}

// A window of 8 poses, the first exact, the others with a yaw drift of 0.5°
// per viewframe (3.5° at the newest) and positions off by up to 3 cm.
WindowProblem DriftedWindow(const Scene& scene, bool driven) {
  std::mt19937_64 random(11);
  std::uniform_real_distribution<double> u(-0.03, 0.03);
  WindowProblem problem;
  for (size_t k = 0; k < scene.truth.size(); ++k) {
    WindowPose p = scene.truth[k];
    if (k > 0) {
      p.yaw_rad += DegToRad(0.5) * static_cast<double>(k);
      p.x_m += u(random);
      p.y_m += u(random);
    }
    problem.poses.push_back(p);
    problem.observations.push_back(scene.seen[k]);
    problem.driven_m.push_back(driven && k > 0
                                   ? std::optional<double>(Distance(
                                         scene.truth[k], scene.truth[k - 1]))
                                   : std::nullopt);
  }
  return problem;
}

double LargestYawErrorDeg(const std::vector<WindowPose>& poses,
                          const std::vector<WindowPose>& truth) {
  double worst = 0.0;
  for (size_t k = 0; k < poses.size(); ++k) {
    worst = std::max(
        worst,
        std::abs(RadToDeg(AngleDiff(poses[k].yaw_rad, truth[k].yaw_rad))));
  }
  return worst;
}

TEST(RouteWindow, RecoversAKnownYawDrift) {
  const Scene scene = MakeScene(8, DegToRad(0.3), 0.0, 1);
  for (bool driven : {true, false}) {
    const WindowProblem problem = DriftedWindow(scene, driven);
    ASSERT_GT(LargestYawErrorDeg(problem.poses, scene.truth), 3.4);
    const WindowSolution solution = SolveRouteWindow(problem, {});
    ASSERT_TRUE(solution.refined) << "driven " << driven;
    EXPECT_GT(solution.landmarks, 100);
    EXPECT_LT(solution.final_cost, solution.initial_cost);
    EXPECT_LT(LargestYawErrorDeg(solution.poses, scene.truth), 0.15)
        << "driven " << driven;
    // The fixed pose stays where it was.
    EXPECT_EQ(solution.poses[0].yaw_rad, problem.poses[0].yaw_rad);
    EXPECT_EQ(solution.poses[0].x_m, problem.poses[0].x_m);
  }
}

TEST(RouteWindow, ThirtyPercentWrongMatches) {
  const Scene scene = MakeScene(8, DegToRad(0.3), 0.3, 2);
  const WindowProblem problem = DriftedWindow(scene, true);
  const WindowSolution solution = SolveRouteWindow(problem, {});
  ASSERT_TRUE(solution.refined);
  EXPECT_LT(LargestYawErrorDeg(solution.poses, scene.truth), 0.3);
  // Roughly the wrong share of observations falls outside the loss's
  // scale (a wrong match can land near its landmark by chance).
  EXPECT_LT(solution.inlier_observations, 0.85 * solution.observations);
  EXPECT_GT(solution.inlier_observations, 0.45 * solution.observations);
}

TEST(RouteWindow, WindowWithoutSharedLandmarksLeavesThePoses) {
  Scene scene = MakeScene(6, DegToRad(0.3), 0.0, 3);
  // Every viewframe sees its own landmarks: none is seen twice.
  for (size_t k = 0; k < scene.seen.size(); ++k) {
    for (WindowObservation& o : scene.seen[k]) o.id += 100000 * k;
  }
  const WindowProblem problem = DriftedWindow(scene, true);
  const WindowSolution solution = SolveRouteWindow(problem, {});
  EXPECT_FALSE(solution.refined);
  EXPECT_EQ(solution.landmarks, 0);
  ASSERT_EQ(solution.poses.size(), problem.poses.size());
  for (size_t k = 0; k < problem.poses.size(); ++k) {
    EXPECT_EQ(solution.poses[k].x_m, problem.poses[k].x_m);
    EXPECT_EQ(solution.poses[k].y_m, problem.poses[k].y_m);
    EXPECT_EQ(solution.poses[k].yaw_rad, problem.poses[k].yaw_rad);
  }
  // So does a sliding window fed the same.
  RouteWindow window({});
  for (size_t k = 0; k < problem.poses.size(); ++k) {
    const RouteWindow::Refinement r =
        window.Add(problem.poses[k].yaw_rad, scene.seen[k], 0.25);
    EXPECT_FALSE(r.refined);
    EXPECT_EQ(r.yaw_rad, problem.poses[k].yaw_rad);
  }
}

// The Teacher's use: each viewframe arrives with the yaw chained from the
// previous one (the window's refined yaw plus the true turn plus a link
// error of 0.4° ± 0.2°, always the same way, as links through near
// landmarks err); chained alone that drifts 0.4° per viewframe. The window
// holds it, with and without the driven distances. 45 viewframes: the
// chained yaw is 15.9 deg off at the end (22 deg at 60), over five windows.
TEST(RouteWindow, SlidingWindowHoldsTheYaw) {
  constexpr int kPoses = 45;
  const Scene scene = MakeScene(kPoses, DegToRad(0.3), 0.05, 4);
  for (bool driven : {true, false}) {
    std::mt19937_64 random(5);
    std::normal_distribution<double> link_error(DegToRad(0.4), DegToRad(0.2));
    RouteWindowOptions options;
    options.viewframes = 8;  // the cost under ASan grows with the window
    RouteWindow window(options);
    double yaw = scene.truth[0].yaw_rad;
    double chained = yaw;
    double worst_deg = 0.0;
    for (int k = 0; k < kPoses; ++k) {
      const double turn = k == 0 ? 0.0
                                 : AngleDiff(scene.truth[k].yaw_rad,
                                             scene.truth[k - 1].yaw_rad);
      const double e = k == 0 ? 0.0 : link_error(random);
      chained += turn + e;
      const std::optional<double> d =
          driven && k > 0 ? std::optional<double>(
                                Distance(scene.truth[k], scene.truth[k - 1]))
                          : std::nullopt;
      const RouteWindow::Refinement r =
          window.Add(yaw + turn + e, scene.seen[k], d);
      if (k >= 2) {
        EXPECT_TRUE(r.refined) << "viewframe " << k;
      }
      yaw = r.yaw_rad;
      worst_deg =
          std::max(worst_deg,
                   std::abs(RadToDeg(AngleDiff(yaw, scene.truth[k].yaw_rad))));
    }
    const double chained_deg =
        std::abs(RadToDeg(AngleDiff(chained, scene.truth[kPoses - 1].yaw_rad)));
    EXPECT_GT(chained_deg, 15.0);
    EXPECT_LT(worst_deg, 1.5) << "driven " << driven;
    EXPECT_EQ(static_cast<int>(window.poses().size()), options.viewframes);
  }
}

// The Teacher's hook (TeacherOptions::route_window_refinement): a drive
// whose heading swings ±46° through a place with near landmarks only,
// with and without the base's odometry. The window refines the viewframes
// and the route frame holds.
TEST(RouteWindow, TeacherRouteFrameHoldsWithTheWindow) {
  test::PlanarWorldOptions world_options;
  world_options.far_count = 0;
  world_options.near_min_m = 0.8;
  world_options.near_max_m = 3.0;
  for (bool wheels : {true, false}) {
    double worst_rad[2] = {0.0, 0.0};
    int refined = 0;
    for (int on = 0; on < 2; ++on) {
      test::PlanarWorld world(world_options);
      TeacherOptions options;
      options.route_window_refinement = on == 1;
      Result<Teacher> teacher = Teacher::Create(options, 11);
      ASSERT_TRUE(teacher.has_value()) << teacher.error().message;
      for (double x = 0.0; x <= 8.0 + 1e-9; x += 0.1) {
        const test::PlanarPose2 p{x, 0.0, 0.8 * std::sin(x)};
        const std::optional<TeachOdometry> odometry =
            wheels ? std::optional<TeachOdometry>(
                         TeachOdometry{p.x_m, p.y_m, p.yaw_rad})
                   : std::nullopt;
        Result<TeachStep> step =
            teacher->Observe(world.Observe(p, 0.0), std::nullopt, odometry);
        ASSERT_TRUE(step.has_value()) << step.error().message;
        if (on == 1) refined += step->window_refined;
        if (on == 0) {
          EXPECT_FALSE(step->window_refined);
        }
        worst_rad[on] = std::max(
            worst_rad[on],
            RotationDistance(step->route_from_body,
                             RotationFromRollPitchYaw(0.0, 0.0, p.yaw_rad)));
      }
    }
    std::printf(
        "odometry %d: worst route-frame error chained %.3f deg, window %.3f "
        "deg, %d viewframes refined\n",
        wheels, RadToDeg(worst_rad[0]), RadToDeg(worst_rad[1]), refined);
    EXPECT_GT(refined, 10);
    EXPECT_LT(worst_rad[1], DegToRad(1.0));
  }
}

// The wheels' yaw prior (RouteWindowOptions::odometry_yaw_prior): a window
// of two halves that share no landmark (poses 0-2 and 3-5 each see their
// own) leaves the second half's yaw to whatever it came with; the wheels'
// turn between the viewframes ties it to the first. Without odometry
// (no turns given) the prior changes nothing.
TEST(RouteWindow, OdometryYawPriorBridgesHalvesThatShareNoLandmark) {
  Scene scene = MakeScene(6, DegToRad(0.3), 0.0, 7);
  for (size_t k = 3; k < scene.seen.size(); ++k) {
    for (WindowObservation& o : scene.seen[k]) o.id += 100000;
  }
  WindowProblem problem = DriftedWindow(scene, true);
  RouteWindowOptions vision_only;
  const WindowSolution alone = SolveRouteWindow(problem, vision_only);
  ASSERT_TRUE(alone.refined);
  RouteWindowOptions with_wheels;
  with_wheels.odometry_yaw_prior = true;
  // No turns given: exactly the vision-only solution.
  const WindowSolution no_turns = SolveRouteWindow(problem, with_wheels);
  ASSERT_EQ(no_turns.poses.size(), alone.poses.size());
  for (size_t k = 0; k < alone.poses.size(); ++k) {
    EXPECT_EQ(no_turns.poses[k].yaw_rad, alone.poses[k].yaw_rad);
    EXPECT_EQ(no_turns.poses[k].x_m, alone.poses[k].x_m);
  }
  // The wheels' turns, 0.1° off each (a small wheel error).
  problem.turned_rad.assign(problem.poses.size(), std::nullopt);
  for (size_t k = 1; k < problem.poses.size(); ++k) {
    problem.turned_rad[k] =
        AngleDiff(scene.truth[k].yaw_rad, scene.truth[k - 1].yaw_rad) +
        DegToRad(0.1);
  }
  const WindowSolution wheels = SolveRouteWindow(problem, with_wheels);
  ASSERT_TRUE(wheels.refined);
  const double alone_deg = LargestYawErrorDeg(alone.poses, scene.truth);
  const double wheels_deg = LargestYawErrorDeg(wheels.poses, scene.truth);
  std::printf(
      "largest yaw error: vision alone %.2f deg, with wheels %.2f deg\n",
      alone_deg, wheels_deg);
  EXPECT_GT(alone_deg, 1.0);
  EXPECT_LT(wheels_deg, 0.5);
  // The same window without the option: the turns are ignored.
  const WindowSolution ignored = SolveRouteWindow(problem, vision_only);
  EXPECT_EQ(ignored.poses.back().yaw_rad, alone.poses.back().yaw_rad);
}

// Re-identification inside the window (RouteWindowOptions::reidentify):
// every viewframe gives its landmarks new ids (every track broke between
// viewframes), but each landmark keeps its descriptor (a few bits flip per
// viewframe). Without re-identification the window shares nothing and
// refines nothing; with it the landmarks are found again and the chained
// yaw error (0.4° per viewframe) is held.
TEST(RouteWindow, ReidentifiesLandmarksWhoseTracksBroke) {
  constexpr int kPoses = 12;
  Scene scene = MakeScene(kPoses, DegToRad(0.3), 0.0, 8);
  std::mt19937_64 random(9);
  std::vector<Descriptor> own(scene.landmarks.size());
  for (Descriptor& d : own) {
    for (uint8_t& b : d.bytes) b = static_cast<uint8_t>(random());
  }
  std::uniform_int_distribution<int> bit(0, 511);
  for (size_t k = 0; k < scene.seen.size(); ++k) {
    for (WindowObservation& o : scene.seen[k]) {
      Descriptor d = own[o.id - 1];
      for (int i = 0; i < 10; ++i) {
        const int b = bit(random);
        d.bytes[b / 8] ^= static_cast<uint8_t>(1u << (b % 8));
      }
      o.descriptor = d;
      o.id += 100000 * (k + 1);
    }
  }
  for (bool reidentify : {false, true}) {
    RouteWindowOptions options;
    options.viewframes = 6;
    options.reidentify = reidentify;
    RouteWindow window(options);
    double yaw = scene.truth[0].yaw_rad;
    double worst_deg = 0.0;
    int refined = 0;
    int found = 0;
    for (int k = 0; k < kPoses; ++k) {
      const RouteWindow::Refinement r = AddChained(window, scene, k, yaw);
      refined += r.refined;
      found += r.reidentified;
      yaw = r.yaw_rad;
      worst_deg =
          std::max(worst_deg,
                   std::abs(RadToDeg(AngleDiff(yaw, scene.truth[k].yaw_rad))));
    }
    std::printf("reidentify %d: %d refined, %d re-identified, worst %.2f deg\n",
                reidentify, refined, found, worst_deg);
    if (reidentify) {
      EXPECT_EQ(refined, kPoses - 1);
      EXPECT_GT(found, 40 * (kPoses - 1));
      EXPECT_LT(worst_deg, 0.5);
    } else {
      EXPECT_EQ(refined, 0);
      EXPECT_EQ(found, 0);
      EXPECT_GT(worst_deg, 4.0);
    }
  }
}

// Keyframe spacing (RouteWindowOptions::keyframe_spacing_m): viewframes
// 0.25 m apart, the newest three kept as they come, older ones only 0.6 m
// or more (driven) from the next older one kept. The window of 8 then spans
// over twice the route it spans without, and still holds the chained yaw.
TEST(RouteWindow, KeyframeSpacingSpansMoreOfTheRoute) {
  constexpr int kPoses = 40;
  const Scene scene = MakeScene(kPoses, DegToRad(0.3), 0.0, 12);
  double span_m[2] = {0.0, 0.0};
  for (int spaced = 0; spaced < 2; ++spaced) {
    RouteWindowOptions options;
    options.viewframes = 8;
    options.dense_viewframes = 3;
    options.keyframe_spacing_m = spaced == 1 ? 0.6 : 0.0;
    RouteWindow window(options);
    double yaw = scene.truth[0].yaw_rad;
    double worst_deg = 0.0;
    for (int k = 0; k < kPoses; ++k) {
      const RouteWindow::Refinement r = AddChained(window, scene, k, yaw);
      yaw = r.yaw_rad;
      worst_deg =
          std::max(worst_deg,
                   std::abs(RadToDeg(AngleDiff(yaw, scene.truth[k].yaw_rad))));
    }
    const std::vector<WindowPose> poses = window.poses();
    ASSERT_EQ(static_cast<int>(poses.size()), options.viewframes);
    span_m[spaced] = Distance(poses.front(), poses.back());
    for (size_t k = 1; k < poses.size(); ++k) {
      const double gap = Distance(poses[k], poses[k - 1]);
      if (spaced == 1 && k + options.dense_viewframes < poses.size()) {
        EXPECT_GT(gap, 0.6) << "pose " << k;
      } else {
        EXPECT_LT(gap, 0.3) << "pose " << k;
      }
    }
    std::printf(
        "keyframe spacing %.1f m: window spans %.2f m, worst %.2f deg\n",
        options.keyframe_spacing_m, span_m[spaced], worst_deg);
    EXPECT_LT(worst_deg, 1.0);
  }
  EXPECT_GT(span_m[1], 2.0 * span_m[0]);
}

TEST(RouteWindow, OptionsNameTheField) {
  RouteWindowOptions options;
  EXPECT_TRUE(options.Validate().has_value());
  options.viewframes = 1;
  const Status s = options.Validate();
  ASSERT_FALSE(s.has_value());
  EXPECT_EQ(s.error().pointer, "/viewframes");
  options = {};
  options.keyframe_spacing_m = -0.1;
  EXPECT_EQ(options.Validate().error().pointer, "/keyframe_spacing_m");
  options = {};
  options.dense_viewframes = 0;
  EXPECT_EQ(options.Validate().error().pointer, "/dense_viewframes");
  options = {};
  options.cauchy_sigmas = 0.0;
  EXPECT_EQ(options.Validate().error().pointer, "/cauchy_sigmas");
  options = {};
  options.odometry_yaw_sd_scale = 0.0;
  EXPECT_EQ(options.Validate().error().pointer, "/odometry_yaw_sd_scale");
  options = {};
  options.odometry_yaw.noise_per_sqrt_m = 0.0;
  EXPECT_EQ(options.Validate().error().pointer,
            "/odometry_yaw/noise_per_sqrt_m");
}

}  // namespace
}  // namespace ltnav::engine
