#include "drivers/base_spec.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace ltnav::drivers {
namespace {

using ::testing::HasSubstr;

TEST(BaseSpec, ParsesEachKind) {
  EXPECT_EQ(ParseBaseSpec("sim")->kind, BaseSpec::Kind::kSim);

  const auto p2os = ParseBaseSpec("p2os:/dev/ttyS0");
  ASSERT_TRUE(p2os.has_value());
  EXPECT_EQ(p2os->kind, BaseSpec::Kind::kP2os);
  EXPECT_EQ(p2os->device, "/dev/ttyS0");

  const auto udp = ParseBaseSpec("udp:192.0.2.10:9000");
  ASSERT_TRUE(udp.has_value());
  EXPECT_EQ(udp->host, "192.0.2.10");
  EXPECT_EQ(udp->port, 9000);

  const auto v6 = ParseBaseSpec("udp:[::1]:9000");
  ASSERT_TRUE(v6.has_value());
  EXPECT_EQ(v6->host, "::1");
  EXPECT_EQ(v6->ToString(), "udp:[::1]:9000");
}

TEST(BaseSpec, RefusalsNameTheRuleAndTheValue) {
  for (const auto& [text, why] :
       std::vector<std::pair<std::string, std::string>>{
           {"pioneer", "unknown kind"},
           {"p2os:ttyS0", "absolute path"},
           {"udp:robot.local:9000", "IP address"},
           {"udp:192.0.2.1", "missing :PORT"},
           {"udp:192.0.2.1:x9", "PORT must be a number"},
           {"udp:192.0.2.1:70000", "[1, 65535]"}}) {
    const auto spec = ParseBaseSpec(text);
    ASSERT_FALSE(spec.has_value()) << text;
    EXPECT_THAT(spec.error().message, HasSubstr(why)) << text;
    EXPECT_THAT(spec.error().message, HasSubstr("'" + text + "'"));
    EXPECT_EQ(spec.error().pointer, "/base");
  }
}

}  // namespace
}  // namespace ltnav::drivers

#include "drivers/camera_spec.h"

namespace ltnav::drivers {
namespace {

TEST(CameraSpec, ParsesEachKindAndNamesTheRule) {
  EXPECT_EQ(ParseCameraSpec("sim")->kind, CameraSpec::Kind::kSim);
  EXPECT_EQ(ParseCameraSpec("none")->kind, CameraSpec::Kind::kNone);
  EXPECT_EQ(ParseCameraSpec("render")->kind, CameraSpec::Kind::kRender);
  const auto replay = ParseCameraSpec("replay:/data/run1");
  ASSERT_TRUE(replay.has_value());
  EXPECT_EQ(replay->kind, CameraSpec::Kind::kReplay);
  EXPECT_EQ(replay->input, "/data/run1");
  EXPECT_EQ(ParseCameraSpec("capture:0")->input, "0");

  for (const char* bad : {"webcam", "replay:", "capture:"}) {
    const auto spec = ParseCameraSpec(bad);
    ASSERT_FALSE(spec.has_value()) << bad;
    EXPECT_THAT(spec.error().message,
                HasSubstr("sim, render, none, replay:PATH or capture:DEVICE"));
    EXPECT_EQ(spec.error().pointer, "/camera");
  }
}

}  // namespace
}  // namespace ltnav::drivers
