#include "drivers/plot/route_plot.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "tests/support/temp_dir.h"

namespace ltnav::drivers {
namespace {

RoutePlot ExamplePlot() {
  RoutePlot plot;
  plot.title = "example";
  plot.landmarks_m = {{0, 0}, {5, 0}, {5, 4}, {0, 4}};
  plot.taught_path_m = {{1, 1}, {4, 1}, {4, 3}};
  plot.taught_viewframes_m = {{1, 1}, {2.5, 1}, {4, 1}, {4, 3}};
  plot.series.push_back(
      {"repeat (0)", {{1, 1.1}, {4.1, 1}, {4, 2.9}}, {{1, 1}, {4, 3}}});
  plot.width_px = 640;
  plot.height_px = 480;
  return plot;
}

TEST(RoutePlot, WritesAPngOfTheRequestedSize) {
  test::TempDir dir;
  const std::string path = dir.File("plot.png");

  const engine::Status s = WriteRoutePlot(ExamplePlot(), path);

  ASSERT_TRUE(s.has_value()) << s.error().message;
  const cv::Mat image = cv::imread(path, cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.cols, 640);
  EXPECT_EQ(image.rows, 480);
  // Something was drawn in the taught path's green (BGR 40, 160, 40).
  int green = 0;
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      const cv::Vec3b p = image.at<cv::Vec3b>(y, x);
      green += p[1] > 120 && p[0] < 90 && p[2] < 90 ? 1 : 0;
    }
  }
  EXPECT_GT(green, 200);
}

TEST(RoutePlot, RejectsATinyImageAndAnEmptyPath) {
  test::TempDir dir;
  RoutePlot tiny = ExamplePlot();
  tiny.width_px = 50;
  RoutePlot empty = ExamplePlot();
  empty.taught_path_m.clear();

  const engine::Status a = WriteRoutePlot(tiny, dir.File("a.png"));
  const engine::Status b = WriteRoutePlot(empty, dir.File("b.png"));

  ASSERT_FALSE(a.has_value());
  EXPECT_EQ(a.error().code, engine::ErrorCode::kInvalidArgument);
  ASSERT_FALSE(b.has_value());
  EXPECT_EQ(b.error().code, engine::ErrorCode::kInvalidArgument);
}

TEST(RoutePlot, UnwritablePathIsUnavailable) {
  const engine::Status s =
      WriteRoutePlot(ExamplePlot(), "/nonexistent-dir/plot.png");

  ASSERT_FALSE(s.has_value());
  EXPECT_EQ(s.error().code, engine::ErrorCode::kUnavailable);
}

}  // namespace
}  // namespace ltnav::drivers
