// The panorama route's rate limit and its 503 without a camera image.

#include "server/api/camera_handlers.h"

#include <gtest/gtest.h>

#include "drivers/clock.h"

namespace ltnav::server::api {
namespace {

Request GetPanorama() {
  Request r;
  r.method = "GET";
  r.target = "/api/v1/camera/panorama";
  return r;
}

TEST(CameraRoutesTest, NoSourceIsA503Problem) {
  drivers::ManualClock clock;
  RouteTable routes;
  AddCameraRoutes(routes, clock, PanoramaSource{});
  const std::optional<Response> r = routes.Dispatch(GetPanorama());
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->status, 503);
  EXPECT_EQ(r->content_type, "application/problem+json");
}

TEST(CameraRoutesTest, NoPoseYetIsA503Problem) {
  drivers::ManualClock clock;
  RouteTable routes;
  AddCameraRoutes(routes, clock, []() -> engine::Result<drivers::EncodedImage> {
    return engine::Unavailable("no camera frame yet");
  });
  const std::optional<Response> r = routes.Dispatch(GetPanorama());
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->status, 503);
}

TEST(CameraRoutesTest, RendersAtMostOncePerInterval) {
  drivers::ManualClock clock;
  RouteTable routes;
  int renders = 0;
  AddCameraRoutes(
      routes, clock,
      [&renders]() -> engine::Result<drivers::EncodedImage> {
        ++renders;
        return drivers::EncodedImage{"image/jpeg",
                                     "frame" + std::to_string(renders), 1, 1};
      },
      std::chrono::milliseconds(500));
  EXPECT_EQ(routes.Dispatch(GetPanorama())->body, "frame1");
  clock.Advance(std::chrono::milliseconds(400));
  const std::optional<Response> cached = routes.Dispatch(GetPanorama());
  EXPECT_EQ(cached->body, "frame1");
  EXPECT_EQ(cached->content_type, "image/jpeg");
  clock.Advance(std::chrono::milliseconds(100));
  EXPECT_EQ(routes.Dispatch(GetPanorama())->body, "frame2");
  EXPECT_EQ(renders, 2);
}

}  // namespace
}  // namespace ltnav::server::api
