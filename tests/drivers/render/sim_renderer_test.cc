#include "drivers/render/sim_renderer.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "drivers/clock.h"
#include "drivers/render/rendered_camera.h"
#include "drivers/sim/simulator.h"
#include "drivers/sim/world.h"
#include "drivers/vision_tools/vision_bench.h"
#include "engine/common/angles.h"
#include "engine/vision/front_end.h"
#include "engine/vision/matcher.h"
#include "engine/vision/ring_estimator.h"
#include "engine/vision/unwarper.h"
#include "engine/zinf/zinf_estimator.h"
#include "tests/support/source_dir.h"

namespace ltnav::drivers {
namespace {

constexpr double kColumnTolPx = 1.0;
constexpr double kYawTolRad = engine::DegToRad(0.5);

sim::World IndoorLab() {
  const std::string dir = ltnav::test::SourceDir() + "/drivers/sim/worlds";
  return sim::LoadWorldFile(sim::FindWorldFile("indoor-lab", {dir}).value())
      .value();
}

// One isotropic landmark (or none) in an empty world.
sim::World OneLandmarkWorld(const std::vector<Eigen::Vector3d>& positions) {
  sim::World w;
  w.name = "one";
  w.seed = 3;
  for (const Eigen::Vector3d& p : positions) {
    sim::WorldLandmark l;
    l.id = static_cast<int32_t>(w.landmarks.size());
    l.position_m = p;
    l.size_m = 0.1;
    w.landmarks.push_back(l);
  }
  sim::TeachPath path;
  path.name = "p";
  path.waypoints_m = {{0, 0}, {1, 0}};
  w.teach_paths.push_back(path);
  return w;
}

SimRenderer MakeRenderer(const sim::World& world, double noise = 0.0) {
  SimRendererOptions options;
  options.noise_stddev = noise;
  return SimRenderer::Create(world, sim::OmniCameraOptions{}, options).value();
}

double MeanAbsDiff(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat d;
  cv::absdiff(a, b, d);
  return cv::mean(d)[0];
}

TEST(SimRenderer, SameSeedGivesTheSameImage) {
  const sim::World world = IndoorLab();
  const SimRenderer a = MakeRenderer(world, /*noise=*/2.0);
  const SimRenderer b = MakeRenderer(world, /*noise=*/2.0);
  const PlanarPose pose{2.0, 1.5, 0.3};
  cv::Mat pa, pb, pc, ra, rb;

  a.RenderPanorama(pose, 1.0, pa, /*frame_seed=*/7);
  b.RenderPanorama(pose, 1.0, pb, /*frame_seed=*/7);
  b.RenderPanorama(pose, 1.0, pc, /*frame_seed=*/8);
  a.RenderRing(pose, 1.0, ra, 7);
  b.RenderRing(pose, 1.0, rb, 7);

  EXPECT_EQ(cv::countNonZero(pa != pb), 0);
  EXPECT_EQ(cv::countNonZero(ra != rb), 0);
  EXPECT_GT(cv::countNonZero(pa != pc), 0)
      << "the noise follows the frame seed";
}

TEST(SimRenderer, ImagesHaveThePapersSizes) {
  const sim::World world = IndoorLab();
  const SimRenderer r = MakeRenderer(world);
  cv::Mat panorama, ring;

  r.RenderPanorama({2.0, 1.5, 0.0}, 0.0, panorama);
  r.RenderRing({2.0, 1.5, 0.0}, 0.0, ring);

  EXPECT_EQ(r.panorama().core_width_px(), 720);
  EXPECT_EQ(panorama.rows, 172);
  EXPECT_EQ(panorama.cols, r.panorama().width_px());
  EXPECT_EQ(ring.cols, 474);
  EXPECT_EQ(ring.rows, 474);
  EXPECT_EQ(panorama.type(), CV_8UC1);
}

// The centre of the pixels the landmark changed, full panorama columns.
cv::Point2d ChangedCentre(const cv::Mat& with, const cv::Mat& without,
                          int overlap) {
  cv::Mat core_with =
      with(cv::Rect(overlap, 0, with.cols - 2 * overlap, with.rows));
  cv::Mat core_without =
      without(cv::Rect(overlap, 0, with.cols - 2 * overlap, with.rows));
  const cv::Rect box = cv::boundingRect(core_with != core_without);
  return {overlap + box.x + 0.5 * box.width, box.y + 0.5 * box.height};
}

TEST(SimRenderer, LandmarkAppearsAtTheColumnOfItsBearing) {
  const Eigen::Vector3d landmark(3.0, 1.0, 0.6);  // at the camera's height
  const sim::World with = OneLandmarkWorld({landmark});
  const sim::World without = OneLandmarkWorld({});
  const SimRenderer r_with = MakeRenderer(with);
  const SimRenderer r_without = MakeRenderer(without);
  const engine::Panorama& p = r_with.panorama();

  for (const double yaw : {0.0, 1.0, -2.5}) {
    const PlanarPose pose{0.0, 0.0, yaw};
    cv::Mat a, b;
    r_with.RenderPanorama(pose, 0.0, a);
    r_without.RenderPanorama(pose, 0.0, b);

    const double azimuth = engine::WrapToPi(std::atan2(1.0, 3.0) - yaw);
    const engine::PanoramaPixel expected =
        p.PixelFromBearing(engine::BearingFromAzEl(azimuth, 0.0)).value();
    const cv::Point2d centre = ChangedCentre(a, b, p.options().overlap_px);
    EXPECT_NEAR(centre.x, expected.column, kColumnTolPx) << "yaw " << yaw;
    EXPECT_NEAR(centre.y, expected.row, kColumnTolPx) << "yaw " << yaw;
  }
}

TEST(SimRenderer, PatchShrinksWithDistance) {
  const sim::World world = OneLandmarkWorld({{2.0, 0.0, 0.6}});
  const SimRenderer r = MakeRenderer(world);

  const double near_px = r.PatchSidePx(0, {0.0, 0.0, 0.0}, 0.0);
  const double far_px = r.PatchSidePx(0, {-2.0, 0.0, 0.0}, 0.0);

  EXPECT_NEAR(near_px / far_px, 2.0, 1e-9);
}

TEST(SimRenderer, RingUnwarpsBackToThePanorama) {
  const sim::World world = IndoorLab();
  const SimRenderer r = MakeRenderer(world);
  const engine::Unwarper unwarper =
      engine::Unwarper::ForRing(r.options().ring, r.panorama()).value();
  const PlanarPose pose{2.0, 1.5, 0.7};
  cv::Mat panorama, ring, unwarped;
  r.RenderPanorama(pose, 0.0, panorama);
  r.RenderRing(pose, 0.0, ring);

  ASSERT_TRUE(unwarper.Unwarp(ring, unwarped).has_value());

  // Resampled twice (panorama -> ring -> panorama) the images agree up to
  // interpolation blur.
  const double diff = MeanAbsDiff(unwarped, panorama);
  std::printf("mean |unwarped ring - panorama| = %.2f grey levels\n", diff);
  EXPECT_LT(diff, 4.0);
  cv::Mat other;
  r.RenderPanorama({2.0, 1.5, 0.7 + engine::DegToRad(10.0)}, 0.0, other);
  EXPECT_LT(diff, 0.5 * MeanAbsDiff(other, panorama))
      << "a 10° turn differs more";
}

TEST(SimRenderer, RingEstimatorFindsTheRenderedRim) {
  const sim::World world = IndoorLab();
  const SimRenderer r = MakeRenderer(world);
  cv::Mat ring;
  r.RenderRing({2.0, 1.5, 0.0}, 0.0, ring);
  engine::RingEstimateOptions no_margin;
  no_margin.margin_fraction = 0.0;

  const engine::Result<engine::RingCalibration> c =
      engine::EstimateRingCalibration(ring, no_margin);

  ASSERT_TRUE(c.has_value()) << c.error().message;
  const engine::RingCalibration& truth = r.options().ring;
  EXPECT_NEAR(c->centre_x_px, truth.centre_x_px, 1.0);
  EXPECT_NEAR(c->centre_y_px, truth.centre_y_px, 1.0);
  EXPECT_NEAR(c->outer_radius_px, truth.outer_radius_px, 2.0);
  EXPECT_NEAR(c->inner_radius_px, truth.inner_radius_px, 3.0);
}

// Z∞'s yaw between two rendered frames at one place.
double EstimatedYaw(const SimRenderer& r, bool ring,
                    const PlanarPose& reference, const PlanarPose& current) {
  engine::FrontEndOptions options;
  options.panorama = r.options().panorama;
  if (ring) options.ring = r.options().ring;
  engine::VisionFrontEnd front_end =
      engine::VisionFrontEnd::Create(options).value();
  cv::Mat image;
  auto observe = [&](const PlanarPose& pose, int repeats) {
    engine::Result<engine::Observation> o = engine::Error{};
    for (int i = 0; i < repeats; ++i) {  // lets the threshold settle
      if (ring) {
        r.RenderRing(pose, 0.0, image, 1);
      } else {
        r.RenderPanorama(pose, 0.0, image, 1);
      }
      o = front_end.Process(image, {});
    }
    return o.value();
  };
  const engine::Observation a = observe(reference, 4);
  const engine::Observation b = observe(current, 1);
  const std::vector<engine::DescriptorMatch> matches =
      engine::MatchLandmarks(a.landmarks, b.landmarks, engine::MatchOptions{});
  std::vector<engine::BearingMatch> bearings;
  for (const engine::DescriptorMatch& m : matches) {
    bearings.push_back({a.landmarks[m.reference_index].bearing_in_body,
                        b.landmarks[m.current_index].bearing_in_body});
  }
  engine::ZinfEstimator zinf(engine::ZinfEstimator::Options{}, /*seed=*/1);
  const engine::Result<engine::ZinfEstimate> e = zinf.Estimate(bearings);
  EXPECT_TRUE(e.has_value()) << e.error().message;
  if (!e) return std::nan("");
  std::printf("%zu/%zu features, %zu matches, %zu far inliers\n",
              a.landmarks.size(), b.landmarks.size(), matches.size(),
              e->far_inliers.size());
  const Eigen::Matrix3d& rot = e->reference_from_current;
  return std::atan2(rot(1, 0), rot(0, 0));
}

TEST(SimRenderer, FrontEndGivesTheYawBetweenTwoFrames) {
  const sim::World world = IndoorLab();
  const SimRenderer r = MakeRenderer(world, /*noise=*/1.5);
  const PlanarPose reference{2.5, 1.5, 0.2};

  for (const double yaw : {0.4, -1.3, 3.0}) {
    PlanarPose current = reference;
    current.yaw_rad = engine::WrapToPi(reference.yaw_rad + yaw);
    EXPECT_NEAR(engine::AngleDiff(
                    EstimatedYaw(r, /*ring=*/false, reference, current), yaw),
                0.0, kYawTolRad)
        << "panorama, yaw " << yaw;
  }
  PlanarPose current = reference;
  current.yaw_rad += 0.9;
  EXPECT_NEAR(engine::AngleDiff(
                  EstimatedYaw(r, /*ring=*/true, reference, current), 0.9),
              0.0, kYawTolRad)
      << "ring";
}

TEST(RenderedCamera, TakesTheSimulatorsFramesThroughTheFrontEnd) {
  const sim::World world = IndoorLab();
  sim::Simulator simulator(world, sim::SimulatorOptions{}, /*seed=*/3);
  std::unique_ptr<RenderedCamera> camera =
      RenderedCamera::Create(simulator, RenderedCameraOptions{}).value();

  engine::Result<engine::Observation> first =
      camera->Next(std::chrono::seconds(1));
  engine::Result<engine::Observation> second =
      camera->Next(std::chrono::seconds(1));

  ASSERT_TRUE(first.has_value()) << first.error().message;
  ASSERT_TRUE(second.has_value()) << second.error().message;
  EXPECT_EQ(second->stamp - first->stamp, simulator.frame_period());
  EXPECT_EQ(camera->last_truth().stamp, second->stamp);
  EXPECT_GT(second->landmarks.size(), 200u);
  EXPECT_EQ(camera->frames(), 2);
  EXPECT_FALSE(camera->Next(std::chrono::milliseconds(1)).has_value());
}

TEST(RenderedCamera, NoFrameWithinTheTimeoutAdvancesByItAndRendersNothing) {
  const sim::World world = IndoorLab();
  sim::Simulator simulator(world, sim::SimulatorOptions{}, /*seed=*/3);
  RenderedCameraOptions options;
  options.ring = false;
  std::unique_ptr<RenderedCamera> camera =
      RenderedCamera::Create(simulator, options).value();
  ASSERT_TRUE(camera->Next(std::chrono::seconds(1)).has_value());  // 0 s

  const engine::Result<engine::Observation> early =
      camera->Next(std::chrono::milliseconds(50));

  ASSERT_FALSE(early.has_value());
  EXPECT_EQ(early.error().code, engine::ErrorCode::kDeadlineExceeded);
  EXPECT_EQ(simulator.now().time_since_epoch(), std::chrono::milliseconds(50));
  EXPECT_EQ(camera->frames(), 1);
  const engine::Result<engine::Observation> next =
      camera->Next(std::chrono::seconds(1));
  ASSERT_TRUE(next.has_value()) << next.error().message;
  EXPECT_EQ(next->stamp.time_since_epoch(), simulator.frame_period());
}

TEST(VisionBench, RendersTheTeachPathOfAWorld) {
  VisionBenchOptions options;
  options.render_world = ltnav::test::SourceDir();
  options.render_world.append("/drivers/sim/worlds/indoor-lab.json");
  options.frames = 8;
  options.warmup_frames = 2;
  const SteadyClock clock;

  const engine::Result<VisionBenchReport> report =
      RunVisionBench(options, clock);

  ASSERT_TRUE(report.has_value()) << report.error().message;
  EXPECT_EQ(report->image_width_px, 474);
  EXPECT_EQ(report->distinct_images, 10);
  EXPECT_GT(report->median_features, 300.0);
  EXPECT_GT(report->median_matches, 150.0) << "frame to frame on the path";
  EXPECT_GT(report->fps, 0.0);
}

TEST(VisionBench, WantsExactlyOneSource) {
  VisionBenchOptions options;
  EXPECT_FALSE(options.Validate().has_value());
  options.input_dir = std::string(3, 'x');  // not a literal: g++ 12 -Wrestrict
  options.render_world = std::string(3, 'y');
  EXPECT_FALSE(options.Validate().has_value());
}

}  // namespace
}  // namespace ltnav::drivers
