// Teach and repeat through rendered images: the experiment of
// teach_repeat_sim_test.cc (drivers/sim/experiment.h) with a RenderedCamera
// in place of the simulator's bearing camera, so the engine sees BRISK
// landmarks found in images of the simulated world (SimRenderer, 474×474
// ring images unwarped by the vision front-end), not the simulator's
// feature model. indoor-lab is taught once, then repeated forward from the
// start with the map untrimmed and with two levels cut. Ground truth scores
// the runs only.

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <utility>

#include "drivers/render/rendered_camera.h"
#include "drivers/sim/experiment.h"
#include "drivers/sim/world.h"
#include "engine/teach_repeat/repeater.h"
#include "tests/support/source_dir.h"

namespace ltnav {
namespace {

namespace sim = drivers::sim;

constexpr uint64_t kSeed = 1;
constexpr double kGoalTolM = 0.5;
constexpr double kPathErrorBoundM = 0.3;

sim::World LoadWorld(const std::string& name) {
  const std::string dir = ltnav::test::SourceDir() + "/drivers/sim/worlds";
  return sim::LoadWorldFile(sim::FindWorldFile(name, {dir}).value()).value();
}

// Wall time spent in the camera (simulation step, rendering, vision
// front-end), over all runs.
struct CameraTime {
  double seconds = 0.0;
  int frames = 0;
};

class TimedCamera final : public drivers::CameraSource {
 public:
  TimedCamera(std::unique_ptr<drivers::CameraSource> camera, CameraTime& time)
      : camera_(std::move(camera)), time_(time) {}
  engine::Result<engine::Observation> Next(engine::Duration timeout) override {
    const auto t0 = std::chrono::steady_clock::now();
    engine::Result<engine::Observation> o = camera_->Next(timeout);
    time_.seconds +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
            .count();
    time_.frames += o.has_value() ? 1 : 0;
    return o;
  }
  double rate_hz() const override { return camera_->rate_hz(); }

 private:
  std::unique_ptr<drivers::CameraSource> camera_;
  CameraTime& time_;
};

sim::ExperimentOptions RenderedOptions(CameraTime& time) {
  sim::ExperimentOptions options;
  options.camera =
      [&time](sim::Simulator& simulator,
              const drivers::Clock&) -> std::unique_ptr<drivers::CameraSource> {
    engine::Result<std::unique_ptr<drivers::RenderedCamera>> camera =
        drivers::RenderedCamera::Create(simulator,
                                        drivers::RenderedCameraOptions{});
    EXPECT_TRUE(camera.has_value()) << camera.error().message;
    if (!camera) return nullptr;
    return std::make_unique<TimedCamera>(std::move(camera).value(), time);
  };
  // The teacher keeps its defaults (engine/teach_repeat/teacher.h): held
  // tracks for max_missed_frames, no alive-fraction cut, so indoor-lab's
  // map is 9 levels deep (53 viewframes) through images, deep enough for
  // trim 2.
  //
  // Arrival thresholds for this camera. δ_t (Eq. 1) is a mean of
  // (1 − cos θ)², ~θ⁴/4 in the bearing error θ, so it feels the camera's
  // bearing noise to the fourth power. Through rendered images (BRISK
  // keypoints on a 474×474 ring, unwarped) δ_t at the viewframe itself,
  // 2–7 cm from it, is 4e-7–3e-6: above the repeater's defaults (switch
  // 3e-7, goal 3e-8, set for the simulator's bearing camera), so at many
  // viewframes arrival by similarity does not fire and the robot switches
  // only by "turned back": it passes the viewframe, turns, comes back.
  // Measured with the defaults (seed 1): before the repeater's
  // stop_heading_rad it circled single viewframes for up to 48 s at its
  // turning radius (trim 0 reached 40 of 53, the time limit); with it,
  // 3–7 s per viewframe from the route's second leg on, trim 0 reached in
  // 290 frames, trim 2 not (48 of 50, time limit). Ten times the defaults
  // put the thresholds just above this camera's noise floor (δ_t rises to
  // ~1e-5 at 9 cm; the teacher's new-viewframe threshold is 2e-5): the
  // robot switches by similarity within ~8 cm of each viewframe and repeats
  // in ~1.4× the teach time (seeds 1–4 pass). 1.5e-6/1.5e-7 was too low
  // (before stop_heading_rad: trim 0 circled again); 5e-6/5e-7 works as
  // well as these.
  options.repeater.switch_delta_t = 3e-6;
  options.repeater.goal_delta_t = 3e-7;
  return options;
}

void Print(const sim::RepeatRun& r) {
  std::printf(
      "indoor-lab rendered, trim %d: height %d, %d viewframes, %lld "
      "landmarks, %.0f%% memory; goal %s (error %.3f m), viewframe error "
      "%.3f m (%d reached), path error %.3f m, %d lost frames, %d frames in "
      "%.1f s wall (%.1f frames/s)\n",
      r.trim, r.height, r.viewframes, static_cast<long long>(r.landmarks),
      r.memory_pct, r.goal_reached ? "reached" : "NOT reached", r.goal_error_m,
      r.viewframe_error_m, r.viewframes_reached, r.path_error_m, r.lost_frames,
      r.frames, r.wall_time_s,
      r.wall_time_s > 0 ? r.frames / r.wall_time_s : 0.0);
}

TEST(TeachRepeatRendered,
     IndoorLabThroughImagesReachesTheGoalAtTrimZeroAndTwo) {
  const sim::World world = LoadWorld("indoor-lab");
  CameraTime time;
  const sim::ExperimentOptions options = RenderedOptions(time);
  engine::Result<sim::TeachRun> taught = sim::Teach(world, kSeed, options);
  ASSERT_TRUE(taught.has_value()) << taught.error().message;
  std::printf(
      "indoor-lab rendered, taught: %d frames in %.1f s wall (%.1f "
      "frames/s), height %d, %d viewframes\n",
      taught->frames, taught->wall_time_s, taught->frames / taught->wall_time_s,
      taught->map.height(), taught->map.viewframe_count());
  ASSERT_GT(taught->map.height(), 2) << "trim 2 needs a tree of height 3";

  for (const int trim : {0, 2}) {
    engine::Result<sim::RepeatRun> r =
        sim::Repeat(world, *taught, trim, engine::RepeatDirection::kForward,
                    kSeed + 1, options);
    ASSERT_TRUE(r.has_value()) << r.error().message;

    Print(*r);
    EXPECT_TRUE(r->goal_reached) << "trim " << trim;
    EXPECT_LT(r->goal_error_m, kGoalTolM) << "trim " << trim;
    EXPECT_LT(r->path_error_m, kPathErrorBoundM) << "trim " << trim;
  }
  std::printf(
      "rendered camera (render 474x474 ring + vision front-end): %d "
      "frames, %.1f frames/s wall\n",
      time.frames, time.frames / time.seconds);
}

}  // namespace
}  // namespace ltnav
