// GET /api/v1/camera/panorama against the real server on the simulator: the
// current panorama core as a JPEG of the unwarper's size (720 × 172 at
// 0.5°/px).

#include <chrono>
#include <optional>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "tests/support/serve_fixture.h"

namespace ltnav::test {
namespace {

struct JpegSize {
  int width = 0;
  int height = 0;
};

// The frame size from a baseline or progressive JPEG's SOF marker; nullopt
// when `bytes` is not a JPEG.
std::optional<JpegSize> JpegFrameSize(const std::string& bytes) {
  auto u8 = [&](size_t i) { return static_cast<unsigned char>(bytes[i]); };
  if (bytes.size() < 4 || u8(0) != 0xFF || u8(1) != 0xD8) return std::nullopt;
  size_t i = 2;
  while (i + 9 < bytes.size()) {
    if (u8(i) != 0xFF) return std::nullopt;
    const int marker = u8(i + 1);
    const size_t length = (u8(i + 2) << 8) | u8(i + 3);
    if (marker >= 0xC0 && marker <= 0xC3) {
      return JpegSize{(u8(i + 7) << 8) | u8(i + 8), (u8(i + 5) << 8) | u8(i + 6)};
    }
    i += 2 + length;
  }
  return std::nullopt;
}

using CameraApiTest = ServeTest;

TEST_F(CameraApiTest, PanoramaIsAJpegOfTheUnwarpersSize) {
  // The first camera frame gives the true pose; until then a 503.
  std::optional<HttpResponse> r;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  do {
    r = Get("/api/v1/camera/panorama");
    ASSERT_TRUE(r.has_value());
    if (r->status == 200) break;
    EXPECT_EQ(r->status, 503) << r->body;
    std::this_thread::sleep_for(milliseconds(100));
  } while (std::chrono::steady_clock::now() < deadline);
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(r->headers["content-type"], "image/jpeg");
  EXPECT_EQ(r->headers["cache-control"], "no-store");
  const std::optional<JpegSize> size = JpegFrameSize(r->body);
  ASSERT_TRUE(size.has_value()) << "not a JPEG: " << r->body.size() << " bytes";
  EXPECT_EQ(size->width, 720);
  EXPECT_EQ(size->height, 172);
}

}  // namespace
}  // namespace ltnav::test
