#include "drivers/camera/vision_camera.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <thread>
#include <vector>

#include "drivers/camera/panorama_snapshot.h"
#include "drivers/render/sim_renderer.h"
#include "drivers/sim/world.h"
#include "engine/common/angles.h"
#include "engine/vision/ring_calibration.h"
#include "tests/support/source_dir.h"
#include "tests/support/temp_dir.h"

namespace ltnav::drivers {
namespace {

using std::chrono::milliseconds;

constexpr size_t kMinLandmarks = 50;

// A 474×474 ring: textured bright disc, dark centre, dark surround.
cv::Mat SyntheticRing(uint64_t seed) {
  cv::Mat image(474, 474, CV_8UC1, cv::Scalar(15));
  cv::circle(image, {237, 237}, 220, cv::Scalar(170), cv::FILLED);
  cv::RNG rng(seed);
  for (int i = 0; i < 3000; ++i) {
    const double r = rng.uniform(70.0, 210.0), a = rng.uniform(0.0, 6.283);
    cv::circle(image,
               cv::Point(static_cast<int>(237 + r * std::cos(a)),
                         static_cast<int>(237 + r * std::sin(a))),
               rng.uniform(2, 5), cv::Scalar(rng.uniform(60, 256)), cv::FILLED);
  }
  cv::circle(image, {237, 237}, 55, cv::Scalar(10), cv::FILLED);
  return image;
}

TEST(VisionCamera, TurnsReplayedRingImagesIntoStampedObservations) {
  test::TempDir dir;
  cv::imwrite(dir.File("a.png"), SyntheticRing(1));
  cv::imwrite(dir.File("b.png"), SyntheticRing(2));
  ManualClock clock;
  auto camera =
      std::move(
          OpenVisionCamera(
              {.input = dir.path(), .rate_hz = 5.0, .paced = false}, clock))
          .value();

  const auto first = camera->Next(milliseconds(0));
  const auto second = camera->Next(milliseconds(0));
  const auto end = camera->Next(milliseconds(0));

  ASSERT_TRUE(first.has_value()) << first.error().message;
  ASSERT_TRUE(second.has_value()) << second.error().message;
  EXPECT_GE(first->landmarks.size(), kMinLandmarks);
  EXPECT_EQ(second->stamp - first->stamp, milliseconds(200));
  for (const auto& l : first->landmarks) {
    EXPECT_NEAR(l.bearing_in_body.norm(), 1.0, 1e-12);
  }
  ASSERT_FALSE(end.has_value());
  EXPECT_EQ(end.error().code, engine::ErrorCode::kUnavailable);
  EXPECT_DOUBLE_EQ(camera->rate_hz(), 5.0);
}

TEST(VisionCamera, RejectsABadCalibrationWhenOpened) {
  test::TempDir dir;
  cv::imwrite(dir.File("a.png"), SyntheticRing(1));
  ManualClock clock;

  const auto camera = OpenVisionCamera(
      {.input = dir.path(), .calibration_json = "{\"format\": \"other\"}"},
      clock);

  ASSERT_FALSE(camera.has_value());
  EXPECT_EQ(camera.error().pointer, "/format");
}

// ---- the panorama tap (LatestPanoramaJpeg, the dashboard's Camera view) ----

sim::World IndoorLab() {
  const std::string dir = ltnav::test::SourceDir() + "/drivers/sim/worlds";
  return sim::LoadWorldFile(sim::FindWorldFile("indoor-lab", {dir}).value())
      .value();
}

cv::Mat Decode(const EncodedImage& jpeg) {
  const std::vector<uchar> bytes(jpeg.bytes.begin(), jpeg.bytes.end());
  return cv::imdecode(bytes, cv::IMREAD_GRAYSCALE);
}

double MeanAbsDiff(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat d;
  cv::absdiff(a, b, d);
  return cv::mean(d)[0];
}

// indoor-lab's ring images at two headings 20° apart, as a replay folder,
// and the simulator's snapshots (the Camera view's image in the simulator)
// at the same poses.
class PanoramaTapTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const SimRenderer renderer =
        SimRenderer::Create(world_, sim::OmniCameraOptions{},
                            SimRendererOptions{})
            .value();
    calibration_json_ = engine::FormatRingCalibration(renderer.options().ring);
    const auto snapshot =
        std::move(PanoramaSnapshot::Create(world_, sim::OmniCameraOptions{}))
            .value();
    for (int i = 0; i < 2; ++i) {
      cv::Mat ring;
      renderer.RenderRing(kPoses[i], 0.0, ring);
      ASSERT_TRUE(cv::imwrite(dir_.File(std::to_string(i) + ".png"), ring));
      snapshots_[i] = Decode(snapshot->RenderJpeg(kPoses[i], 0.0).value());
    }
  }

  std::unique_ptr<VisionCameraSource> Open(bool loop = false) {
    return std::move(OpenVisionCamera({.input = dir_.path(),
                                       .loop = loop,
                                       .paced = false,
                                       .calibration_json = calibration_json_},
                                      clock_))
        .value();
  }

  static constexpr PlanarPose kPoses[2] = {
      {2.0, 1.5, 0.7}, {2.0, 1.5, 0.7 + engine::DegToRad(20.0)}};
  const sim::World world_ = IndoorLab();
  test::TempDir dir_;
  ManualClock clock_;
  std::string calibration_json_;
  cv::Mat snapshots_[2];
};

TEST_F(PanoramaTapTest, UnavailableBeforeTheFirstFrame) {
  const std::unique_ptr<VisionCameraSource> camera = Open();

  const engine::Result<EncodedImage> jpeg = camera->LatestPanoramaJpeg();

  ASSERT_FALSE(jpeg.has_value());
  EXPECT_EQ(jpeg.error().code, engine::ErrorCode::kUnavailable);
}

TEST_F(PanoramaTapTest, IsTheLastFramesPanoramaCoreLikeTheSimulatorsSnapshot) {
  const std::unique_ptr<VisionCameraSource> camera = Open();
  for (int i = 0; i < 2; ++i) {
    ASSERT_TRUE(camera->Next(milliseconds(0)).has_value());

    const engine::Result<EncodedImage> jpeg = camera->LatestPanoramaJpeg();

    ASSERT_TRUE(jpeg.has_value()) << jpeg.error().message;
    EXPECT_EQ(jpeg->content_type, "image/jpeg");
    EXPECT_EQ(jpeg->width_px, 720);
    EXPECT_EQ(jpeg->height_px, 172);
    const cv::Mat image = Decode(*jpeg);
    ASSERT_FALSE(image.empty())
        << "not a JPEG: " << jpeg->bytes.size() << " bytes";
    EXPECT_EQ(image.cols, 720);
    EXPECT_EQ(image.rows, 172);
    // The same columns as the simulator's snapshot of this frame's pose (the
    // dashboard's overlay lines up), and unlike the other frame's.
    const double same = MeanAbsDiff(image, snapshots_[i]);
    const double other = MeanAbsDiff(image, snapshots_[1 - i]);
    std::printf(
        "frame %d: mean |tap - snapshot| = %.2f grey levels, %.2f to the other "
        "pose's\n",
        i, same, other);
    EXPECT_LT(same, 6.0);
    EXPECT_LT(same, 0.5 * other);
  }
}

TEST_F(PanoramaTapTest, ReadsFromAnotherThreadWhileFramesAreProcessed) {
  const std::unique_ptr<VisionCameraSource> camera = Open(/*loop=*/true);
  std::atomic<bool> done{false};
  std::atomic<int> reads{0}, bad_reads{0};
  std::thread reader([&] {
    bool seen = false;
    while (!done.load()) {
      const engine::Result<EncodedImage> jpeg = camera->LatestPanoramaJpeg();
      if (!jpeg) {
        // Only before the first frame.
        if (seen || jpeg.error().code != engine::ErrorCode::kUnavailable)
          ++bad_reads;
        continue;
      }
      seen = true;
      const cv::Mat image = Decode(*jpeg);
      if (image.cols != 720 || image.rows != 172) ++bad_reads;
      ++reads;
    }
  });

  int frames = 0;
  while (frames < 10 || reads.load() < 20) {
    ASSERT_TRUE(camera->Next(milliseconds(0)).has_value());
    ++frames;
  }
  done = true;
  reader.join();

  EXPECT_EQ(bad_reads.load(), 0);
  std::printf("%d frames, %d reads\n", frames, reads.load());
}

}  // namespace
}  // namespace ltnav::drivers
