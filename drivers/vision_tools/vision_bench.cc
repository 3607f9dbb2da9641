#include "drivers/vision_tools/vision_bench.h"

#include <algorithm>
#include <cmath>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <utility>

#include "drivers/camera/image_source.h"
#include "drivers/render/sim_renderer.h"
#include "drivers/sim/pure_pursuit.h"
#include "drivers/sim/sim_drivers.h"
#include "drivers/sim/simulator.h"
#include "drivers/sim/world.h"
#include "engine/common/validate.h"
#include "engine/vision/front_end.h"
#include "engine/vision/matcher.h"
#include "engine/vision/ring_calibration.h"
#include "engine/vision/ring_estimator.h"
#include "engine/zinf/zinf_estimator.h"

namespace ltnav::drivers {
namespace {

using engine::Result;

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

double Ms(engine::Timestamp from, engine::Timestamp to) {
  return engine::ToSeconds(to - from) * 1e3;
}

// The square around the rim, resized to `size` px, and the calibration
// carried over to it.
struct Cropped {
  cv::Mat image;
  engine::RingCalibration ring;
};

Cropped CropToRing(const cv::Mat& image, const engine::RingCalibration& ring,
                   int size) {
  const double half = ring.outer_radius_px;
  const int x0 = static_cast<int>(std::floor(ring.centre_x_px - half));
  const int y0 = static_cast<int>(std::floor(ring.centre_y_px - half));
  const int side = static_cast<int>(std::ceil(2.0 * half));
  // The rim may leave the image (VMR): pad with black.
  cv::Mat padded;
  const int pad = side;
  cv::copyMakeBorder(image, padded, pad, pad, pad, pad, cv::BORDER_CONSTANT,
                     cv::Scalar::all(0));
  Cropped out;
  cv::resize(padded(cv::Rect(x0 + pad, y0 + pad, side, side)), out.image,
             cv::Size(size, size), 0.0, 0.0, cv::INTER_AREA);
  const double s = static_cast<double>(size) / side;
  out.ring = ring;
  out.ring.image_width_px = size;
  out.ring.image_height_px = size;
  out.ring.centre_x_px = (ring.centre_x_px - x0) * s;
  out.ring.centre_y_px = (ring.centre_y_px - y0) * s;
  out.ring.inner_radius_px = ring.inner_radius_px * s;
  out.ring.outer_radius_px = ring.outer_radius_px * s;
  return out;
}

// The ring images of options.input_dir, preloaded (the benchmark times the
// pipeline, not the disk), with their calibration in `front_end_options`.
Result<std::vector<cv::Mat>> LoadFolder(
    const VisionBenchOptions& options,
    engine::FrontEndOptions& front_end_options) {
  std::vector<cv::Mat> images;
  ManualClock replay_clock;
  Result<std::unique_ptr<ReplaySource>> source = ReplaySource::Open(
      {.path = options.input_dir, .paced = false}, replay_clock);
  if (!source) return source.error();
  for (;;) {
    Result<CameraImage> image = (*source)->Grab(engine::Duration::zero());
    if (!image) break;
    cv::Mat grey;
    if (image->image.channels() == 3) {
      cv::cvtColor(image->image, grey, cv::COLOR_BGR2GRAY);
    } else {
      grey = image->image;
    }
    images.push_back(grey);
  }
  if (images.empty()) {
    return engine::InvalidArgument("no readable image in " + options.input_dir);
  }

  if (!options.calibration_json.empty()) {
    Result<engine::RingCalibration> ring =
        engine::ParseRingCalibration(options.calibration_json);
    if (!ring) return ring.error();
    front_end_options.ring = *ring;
  } else {
    Result<engine::RingCalibration> ring =
        engine::EstimateRingCalibration(images.front());
    if (!ring) return ring.error();
    front_end_options.ring = *ring;
    if (options.ring_size_px > 0) {
      for (cv::Mat& image : images) {
        Cropped c = CropToRing(image, *ring, options.ring_size_px);
        image = c.image;
        front_end_options.ring = c.ring;
      }
    }
  }
  return images;
}

// Drives the world's first teach path (the scripted operator) and renders
// a ring image per camera frame; `ring` becomes the renderer's calibration.
Result<std::vector<cv::Mat>> RenderTeachPath(const std::string& world_file,
                                             int max_frames, const Clock& clock,
                                             engine::RingCalibration& ring,
                                             double& median_render_ms) {
  Result<sim::World> world = sim::LoadWorldFile(world_file);
  if (!world) return world.error();
  Result<const sim::TeachPath*> path = world->FindTeachPath("");
  if (!path) return path.error();
  const sim::SimulatorOptions sim_options;
  Result<SimRenderer> renderer =
      SimRenderer::Create(*world, sim_options.camera, SimRendererOptions{});
  if (!renderer) return renderer.error();
  ring = renderer->options().ring;
  sim::Simulator simulator(*world, sim_options, /*seed=*/1);
  sim::SimBase base(simulator);
  sim::PurePursuitOperator op(**path);
  std::vector<cv::Mat> images;
  std::vector<double> render_ms;
  engine::Observation ignored;
  sim::FrameTruth truth;
  while (!op.done() && static_cast<int>(images.size()) < max_frames) {
    simulator.CaptureFrame(ignored, truth);
    cv::Mat image;
    const engine::Timestamp t0 = clock.Now();
    renderer->RenderRing(truth.world_from_body,
                         engine::ToSeconds(truth.stamp.time_since_epoch()),
                         image, images.size());
    render_ms.push_back(Ms(t0, clock.Now()));
    images.push_back(std::move(image));
    if (engine::Status s = base.Send(op.Command(truth.world_from_body)); !s) {
      return s.error();
    }
  }
  median_render_ms = Median(render_ms);
  return images;
}

}  // namespace

engine::Status VisionBenchOptions::Validate() const {
  if (input_dir.empty() == render_world.empty()) {
    return engine::InvalidArgument(
        "exactly one of input_dir and render_world must be set", "/input_dir");
  }
  return engine::FirstError({
      engine::Require(ring_size_px == 0 || ring_size_px >= 64, "ring_size_px",
                      "0 or >= 64", ring_size_px),
      engine::RequireAtLeast("frames", frames, 1),
      engine::RequireAtLeast("warmup_frames", warmup_frames, 0),
  });
}

Result<VisionBenchReport> RunVisionBench(const VisionBenchOptions& options,
                                         const Clock& clock) {
  if (engine::Status s = options.Validate(); !s) return s.error();
  // One core: OpenCV's own worker threads would hide the cost per frame.
  struct OneThread {
    int before = cv::getNumThreads();
    OneThread() { cv::setNumThreads(1); }
    ~OneThread() { cv::setNumThreads(before); }
  } one_thread;
  engine::FrontEndOptions front_end_options;
  front_end_options.features.target_count = options.target_features;
  double median_render_ms = 0.0;
  std::vector<cv::Mat> images;
  if (!options.render_world.empty()) {
    engine::RingCalibration ring;
    Result<std::vector<cv::Mat>> rendered = RenderTeachPath(
        options.render_world, options.warmup_frames + options.frames, clock,
        ring, median_render_ms);
    if (!rendered) return rendered.error();
    images = std::move(rendered).value();
    if (images.empty()) {
      return engine::InvalidArgument("the teach path of " +
                                     options.render_world + " gave no frame");
    }
    front_end_options.ring = ring;
  } else {
    Result<std::vector<cv::Mat>> loaded =
        LoadFolder(options, front_end_options);
    if (!loaded) return loaded.error();
    images = std::move(loaded).value();
  }
  Result<engine::VisionFrontEnd> created =
      engine::VisionFrontEnd::Create(front_end_options);
  if (!created) return created.error();
  engine::VisionFrontEnd front_end = std::move(created).value();
  engine::ZinfEstimator zinf(engine::ZinfEstimator::Options{}, /*seed=*/1);
  const engine::MatchOptions match_options;

  std::vector<double> unwarp, detect, describe, match, estimate, total;
  std::vector<double> features, matches, far;
  engine::Observation previous;
  std::vector<engine::BearingMatch> bearings;
  const int n = options.warmup_frames + options.frames;
  for (int i = 0; i < n; ++i) {
    const cv::Mat& image = images[i % images.size()];
    const engine::Timestamp t0 = clock.Now();
    if (engine::Status s = front_end.Unwarp(image); !s) return s.error();
    const engine::Timestamp t1 = clock.Now();
    front_end.Detect();
    const engine::Timestamp t2 = clock.Now();
    front_end.Describe();
    engine::Observation current = front_end.MakeObservation(t0);
    const engine::Timestamp t3 = clock.Now();
    const std::vector<engine::DescriptorMatch> m = engine::MatchLandmarks(
        previous.landmarks, current.landmarks, match_options);
    const engine::Timestamp t4 = clock.Now();
    bearings.clear();
    for (const engine::DescriptorMatch& d : m) {
      engine::BearingMatch b;
      b.bearing_in_reference =
          previous.landmarks[d.reference_index].bearing_in_body;
      b.bearing_in_current = current.landmarks[d.current_index].bearing_in_body;
      bearings.push_back(b);
    }
    const Result<engine::ZinfEstimate> e = zinf.Estimate(bearings);
    const engine::Timestamp t5 = clock.Now();
    previous = std::move(current);
    if (i < options.warmup_frames) continue;
    unwarp.push_back(Ms(t0, t1));
    detect.push_back(Ms(t1, t2));
    describe.push_back(Ms(t2, t3));
    match.push_back(Ms(t3, t4));
    estimate.push_back(Ms(t4, t5));
    total.push_back(Ms(t0, t5));
    features.push_back(static_cast<double>(previous.landmarks.size()));
    matches.push_back(static_cast<double>(m.size()));
    far.push_back(e.has_value() ? static_cast<double>(e->far_inliers.size())
                                : 0.0);
  }

  VisionBenchReport r;
  r.frames = options.frames;
  r.image_width_px = images.front().cols;
  r.image_height_px = images.front().rows;
  r.panorama_width_px = front_end.panorama().width_px();
  r.panorama_height_px = front_end.panorama().height_px();
  r.median = {Median(unwarp), Median(detect),   Median(describe),
              Median(match),  Median(estimate), Median(total)};
  r.fps = r.median.total_ms > 0.0 ? 1e3 / r.median.total_ms : 0.0;
  r.median_features = Median(features);
  r.median_matches = Median(matches);
  r.median_far_inliers = Median(far);
  r.final_threshold = front_end.extractor().threshold();
  r.distinct_images = static_cast<int>(images.size());
  r.median_render_ms = median_render_ms;
  return r;
}

}  // namespace ltnav::drivers
