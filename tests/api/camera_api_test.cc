// GET /api/v1/camera/panorama against the real server: the current panorama
// core as a JPEG of the unwarper's size (720 × 172 at 0.5°/px) on the
// simulator and with a replay camera; a 503 problem with camera none. Status
// says which (camera.panorama).

#include <arpa/inet.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "drivers/render/sim_renderer.h"
#include "drivers/sim/world.h"
#include "tests/support/json_schema.h"
#include "tests/support/serve_fixture.h"
#include "tests/support/source_dir.h"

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
      return JpegSize{(u8(i + 7) << 8) | u8(i + 8),
                      (u8(i + 5) << 8) | u8(i + 6)};
    }
    i += 2 + length;
  }
  return std::nullopt;
}

using nlohmann::json;

using CameraApiTest = ServeTest;

// GET /api/v1/status answers camera.panorama true, in its schema.
void ExpectStatusHasPanorama(int port) {
  const std::optional<HttpResponse> r =
      HttpRequest(kHost, port, "GET", "/api/v1/status");
  ASSERT_TRUE(r.has_value());
  ASSERT_EQ(r->status, 200) << r->body;
  const json body = json::parse(r->body);
  EXPECT_EQ(body["camera"], json({{"panorama", true}}));
  EXPECT_THAT(ValidateAgainstSchema(body, LoadSchema("status.json")),
              ::testing::IsEmpty());
}

// A 720 × 172 JPEG (the panorama core at 0.5°/px), never cached.
void ExpectPanoramaJpeg(const HttpResponse& r) {
  EXPECT_EQ(r.headers.count("content-type") ? r.headers.at("content-type") : "",
            "image/jpeg");
  EXPECT_EQ(
      r.headers.count("cache-control") ? r.headers.at("cache-control") : "",
      "no-store");
  const std::optional<JpegSize> size = JpegFrameSize(r.body);
  ASSERT_TRUE(size.has_value()) << "not a JPEG: " << r.body.size() << " bytes";
  EXPECT_EQ(size->width, 720);
  EXPECT_EQ(size->height, 172);
}

// The panorama once the first camera frame has come (a 503 until then).
std::optional<HttpResponse> AwaitPanorama(int port) {
  std::optional<HttpResponse> r;
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::seconds(10);
  do {
    r = HttpRequest(kHost, port, "GET", "/api/v1/camera/panorama");
    if (!r || r->status != 503) break;
    std::this_thread::sleep_for(milliseconds(100));
  } while (std::chrono::steady_clock::now() < deadline);
  return r;
}

TEST_F(CameraApiTest, PanoramaIsAJpegOfTheUnwarpersSize) {
  // The first camera frame gives the true pose; until then a 503.
  std::optional<HttpResponse> r;
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::seconds(10);
  do {
    r = Get("/api/v1/camera/panorama");
    ASSERT_TRUE(r.has_value());
    if (r->status == 200) break;
    EXPECT_EQ(r->status, 503) << r->body;
    std::this_thread::sleep_for(milliseconds(100));
  } while (std::chrono::steady_clock::now() < deadline);
  ASSERT_EQ(r->status, 200) << r->body;
  ExpectPanoramaJpeg(*r);
}

TEST_F(CameraApiTest, StatusSaysTheSimulatorHasAPanorama) {
  ExpectStatusHasPanorama(port_);
}

// A loopback UDP socket for `--base udp:...` to stream its commands to.
class UdpSink {
 public:
  UdpSink() : fd_(socket(AF_INET, SOCK_DGRAM, 0)) {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0) {
      socklen_t len = sizeof(a);
      getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
      port_ = ntohs(a.sin_port);
    }
  }
  ~UdpSink() { close(fd_); }
  UdpSink(const UdpSink&) = delete;
  UdpSink& operator=(const UdpSink&) = delete;
  std::string BaseSpec() const {
    return "udp:127.0.0.1:" + std::to_string(port_);
  }
  int port() const { return port_; }

 private:
  int fd_;
  int port_ = 0;
};

// A hardware base with `ltnav serve --camera replay:FOLDER`: ring images of
// the indoor-lab world rendered by the simulator's renderer (the ring is
// estimated from the first), run through the vision pipeline.
class ReplayCameraApiTest : public ServeTest {
 protected:
  std::vector<std::string> ExtraFlags() const override {
    return {"--base", udp_.BaseSpec(), "--camera",
            "replay:" + dir_.File("frames")};
  }

  void SetUp() override {
    ASSERT_GT(udp_.port(), 0);
    const std::string worlds = ltnav::test::SourceDir() + "/drivers/sim/worlds";
    const drivers::sim::World world =
        drivers::sim::LoadWorldFile(
            drivers::sim::FindWorldFile("indoor-lab", {worlds}).value())
            .value();
    const drivers::SimRenderer renderer =
        drivers::SimRenderer::Create(world, drivers::sim::OmniCameraOptions{},
                                     drivers::SimRendererOptions{})
            .value();
    std::filesystem::create_directories(dir_.File("frames"));
    for (int i = 0; i < 3; ++i) {
      cv::Mat ring;
      renderer.RenderRing({2.0 + 0.1 * i, 1.5, 0.7}, 0.0, ring);
      ASSERT_TRUE(
          cv::imwrite(dir_.File("frames/" + std::to_string(i) + ".png"), ring));
    }
    ServeTest::SetUp();
  }

  UdpSink udp_;
};

TEST_F(ReplayCameraApiTest, PanoramaIsTheVisionPipelinesLastFrame) {
  std::optional<HttpResponse> r = AwaitPanorama(port_);

  ASSERT_TRUE(r.has_value());
  ASSERT_EQ(r->status, 200) << r->body << "\nstderr:\n"
                            << ReadFile(dir_.File("stderr.log"));
  ExpectPanoramaJpeg(*r);
}

TEST_F(ReplayCameraApiTest, StatusSaysThereIsAPanorama) {
  ExpectStatusHasPanorama(port_);
}

// A hardware base with camera none: no robot loop, which health says, so
// status itself is a 503 and so is the panorama.
class NoCameraApiTest : public ServeTest {
 protected:
  std::vector<std::string> ExtraFlags() const override {
    return {"--base", udp_.BaseSpec(), "--camera", "none"};
  }
  UdpSink udp_;
};

TEST_F(NoCameraApiTest, PanoramaAndStatusAre503Problems) {
  std::optional<HttpResponse> panorama = Get("/api/v1/camera/panorama");
  std::optional<HttpResponse> status = Get("/api/v1/status");

  ASSERT_TRUE(panorama.has_value());
  EXPECT_EQ(panorama->status, 503);
  EXPECT_EQ(panorama->headers["content-type"], "application/problem+json");
  EXPECT_THAT(ValidateAgainstSchema(json::parse(panorama->body),
                                    LoadSchema("problem.json")),
              ::testing::IsEmpty());
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(status->status, 503);
  EXPECT_EQ(status->headers["content-type"], "application/problem+json");
  // The sink never reports odometry: health says the base never linked.
  std::optional<HttpResponse> health = Get("/api/v1/health");
  ASSERT_TRUE(health.has_value());
  EXPECT_EQ(health->status, 503);
  const json h = json::parse(health->body);
  EXPECT_EQ(h["robot_loop"], false);
  EXPECT_EQ(h["status"], "failing");
  ASSERT_EQ(h["reasons"].size(), 1u) << health->body;
  EXPECT_EQ(h["reasons"][0]["code"], "base_never_connected");
  EXPECT_THAT(ValidateAgainstSchema(h, LoadSchema("health.json")),
              ::testing::IsEmpty());
}

}  // namespace
}  // namespace ltnav::test
