#include "server/http/foxglove_protocol.h"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "engine/version.h"

namespace ltnav::server::http {
namespace {

using nlohmann::json;

uint64_t ReadLe(const std::string& s, size_t at, int bytes) {
  uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; --i)
    v = (v << 8) | static_cast<uint8_t>(s[at + i]);
  return v;
}

TEST(FoxgloveProtocol,
     MessageDataIsOpcodeSubscriptionTimestampPayloadLittleEndian) {
  const std::string frame =
      FoxgloveMessageData(0x01020304u, 0x1122334455667788ull, R"({"a":1})");

  ASSERT_EQ(frame.size(), 1u + 4 + 8 + 7);
  EXPECT_EQ(frame[0], 0x01);
  EXPECT_EQ(ReadLe(frame, 1, 4), 0x01020304u);
  EXPECT_EQ(ReadLe(frame, 5, 8), 0x1122334455667788ull);
  EXPECT_EQ(frame.substr(13), R"({"a":1})");
}

TEST(FoxgloveProtocol, AdvertiseListsJsonChannelsWithParsableSchemas) {
  const json advertise = json::parse(FoxgloveAdvertise());

  EXPECT_EQ(advertise["op"], "advertise");
  ASSERT_EQ(advertise["channels"].size(), FoxgloveChannels().size());
  std::set<std::string> topics;
  for (const json& c : advertise["channels"]) {
    EXPECT_EQ(c["encoding"], "json");
    ASSERT_TRUE(c["schema"].is_string());
    EXPECT_FALSE(json::parse(c["schema"].get<std::string>(), nullptr, false)
                     .is_discarded());
    topics.insert(c["topic"].get<std::string>());
  }
  EXPECT_TRUE(topics.contains("/ltnav/telemetry"));
  EXPECT_TRUE(topics.contains("/ltnav/status"));
  EXPECT_TRUE(topics.contains("/ltnav/pose/truth"));
  EXPECT_EQ(json::parse(FoxgloveUnadvertise())["channelIds"].size(),
            topics.size());
}

TEST(FoxgloveProtocol, ServerInfoNamesLtnavAndJsonEncoding) {
  const json info = json::parse(FoxgloveServerInfo("s1"));

  EXPECT_EQ(info["op"], "serverInfo");
  EXPECT_EQ(info["name"].get<std::string>().rfind("ltnav", 0), 0u);
  EXPECT_EQ(info["supportedEncodings"], json::array({"json"}));
  EXPECT_EQ(info["sessionId"], "s1");
}

TEST(FoxgloveProtocol, ServerInfoNamesTheRobot) {
  const json info = json::parse(FoxgloveServerInfo("s1", "pioneer-7"));

  EXPECT_EQ(info["name"], std::string("pioneer-7 (ltnav ") + kVersion + ")");
}

TEST(FoxgloveProtocol, ParsesSubscribeAndUnsubscribe) {
  auto sub = ParseFoxgloveClientMessage(
      R"({"op":"subscribe","subscriptions":[{"id":7,"channelId":1},{"id":8,"channelId":4}]})");
  auto unsub = ParseFoxgloveClientMessage(
      R"({"op":"unsubscribe","subscriptionIds":[7]})");

  ASSERT_TRUE(sub.has_value()) << sub.error().message;
  EXPECT_EQ(sub->op, FoxgloveClientMessage::Op::kSubscribe);
  ASSERT_EQ(sub->subscriptions.size(), 2u);
  EXPECT_EQ(sub->subscriptions[1], std::make_pair(8u, 4u));
  ASSERT_TRUE(unsub.has_value());
  EXPECT_EQ(unsub->subscription_ids, std::vector<uint32_t>{7});
}

TEST(FoxgloveProtocol, BadClientMessagesNameTheProblem) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"not json", "not a JSON object"},
      {"[]", "not a JSON object"},
      {R"({"op":3})", "op must be a string"},
      {R"({"op":"getParameters"})", "not supported"},
      {R"({"op":"subscribe"})", "subscriptions must be an array"},
      {R"({"op":"subscribe","subscriptions":[5]})", "must be an object"},
      {R"({"op":"subscribe","subscriptions":[{"channelId":1}]})",
       "id is missing"},
      {R"({"op":"subscribe","subscriptions":[{"id":-1,"channelId":1}]})",
       "[0, 2^32)"},
      {R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":4294967296}]})",
       "[0, 2^32)"},
      {R"({"op":"subscribe","subscriptions":[{"id":1.5,"channelId":1}]})",
       "[0, 2^32)"},
      {R"({"op":"unsubscribe","subscriptionIds":["a"]})", "integers"},
  };
  for (const auto& [text, want] : cases) {
    auto msg = ParseFoxgloveClientMessage(text);

    ASSERT_FALSE(msg.has_value()) << text;
    EXPECT_NE(msg.error().message.find(want), std::string::npos)
        << text << " -> " << msg.error().message;
  }
}

TEST(FoxgloveProtocol, TruthBecomesPoseInFrameRotatedAboutZ) {
  const runtime::StreamMessage truth{
      "truth",
      R"({"type":"truth","world_from_body":{"x_m":1.5,"y_m":-2,"yaw_rad":1.0}})"};

  const auto payloads = FoxglovePayloads(truth, 3'000'000'123ull);

  ASSERT_EQ(payloads.size(), 1u);
  EXPECT_EQ(payloads[0].first, kChannelTruthPose);
  const json pose = json::parse(payloads[0].second);
  EXPECT_EQ(pose["frame_id"], "world");
  EXPECT_EQ(pose["timestamp"]["sec"], 3);
  EXPECT_EQ(pose["timestamp"]["nsec"], 123);
  EXPECT_DOUBLE_EQ(pose["pose"]["position"]["x"].get<double>(), 1.5);
  EXPECT_DOUBLE_EQ(pose["pose"]["orientation"]["z"].get<double>(),
                   std::sin(0.5));
  EXPECT_DOUBLE_EQ(pose["pose"]["orientation"]["w"].get<double>(),
                   std::cos(0.5));
}

TEST(FoxgloveProtocol, TelemetryFeedsTelemetryAndOdometryPose) {
  const runtime::StreamMessage telemetry{
      "telemetry",
      R"({"type":"telemetry","odometry":{"x_m":0,"y_m":0,"yaw_rad":0}})"};
  const runtime::StreamMessage broken{"truth",
                                      R"({"world_from_body":{"x_m":"a"}})"};

  const auto payloads = FoxglovePayloads(telemetry, 1);

  ASSERT_EQ(payloads.size(), 2u);
  EXPECT_EQ(payloads[0].first, kChannelTelemetry);
  EXPECT_EQ(payloads[0].second, telemetry.json);
  EXPECT_EQ(payloads[1].first, kChannelOdomPose);
  EXPECT_TRUE(FoxglovePayloads(broken, 1).empty());
}

// The yaw of a transform's quaternion (a rotation about +z).
double Yaw(const json& t) {
  return 2.0 * std::atan2(t["rotation"]["z"].get<double>(),
                          t["rotation"]["w"].get<double>());
}

TEST(FoxgloveProtocol, TransformsChainWorldToOdomToBaseLink) {
  FoxgloveFrames frames;
  const runtime::StreamMessage telemetry{
      "telemetry",
      R"({"type":"telemetry","mode":"idle","odometry":{"x_m":1,"y_m":2,"yaw_rad":1.5707963267948966}})"};
  const runtime::StreamMessage truth{
      "truth",
      R"({"type":"truth","world_from_body":{"x_m":3,"y_m":4,"yaw_rad":3.0}})"};

  const auto from_telemetry = FoxglovePayloads(telemetry, 5, &frames);
  const auto from_truth = FoxglovePayloads(truth, 6, &frames);

  ASSERT_EQ(from_telemetry.size(), 3u);
  EXPECT_EQ(from_telemetry[2].first, kChannelTransforms);
  const json odom = json::parse(from_telemetry[2].second)["transforms"][0];
  EXPECT_EQ(odom["parent_frame_id"], "odom");
  EXPECT_EQ(odom["child_frame_id"], "base_link");
  EXPECT_DOUBLE_EQ(odom["translation"]["x"].get<double>(), 1.0);
  ASSERT_EQ(from_truth.size(), 2u);
  EXPECT_EQ(from_truth[1].first, kChannelTransforms);
  const json world = json::parse(from_truth[1].second)["transforms"][0];
  EXPECT_EQ(world["parent_frame_id"], "world");
  EXPECT_EQ(world["child_frame_id"], "odom");
  // world_from_odom ∘ odom_from_body is the true pose again.
  const double yaw = Yaw(world);
  const double x = world["translation"]["x"].get<double>() +
                   std::cos(yaw) * 1.0 - std::sin(yaw) * 2.0;
  const double y = world["translation"]["y"].get<double>() +
                   std::sin(yaw) * 1.0 + std::cos(yaw) * 2.0;
  EXPECT_NEAR(x, 3.0, 1e-9);
  EXPECT_NEAR(y, 4.0, 1e-9);
  EXPECT_NEAR(std::remainder(yaw + 1.5707963267948966 - 3.0, 2 * M_PI), 0.0,
              1e-9);
  // Without odometry first, truth alone gives no world→odom.
  FoxgloveFrames fresh;
  EXPECT_EQ(FoxglovePayloads(truth, 6, &fresh).size(), 1u);
  // No frames: no transforms (the old two-argument use).
  EXPECT_EQ(FoxglovePayloads(telemetry, 5).size(), 2u);
}

TEST(FoxgloveProtocol, OnlyARepeatsTelemetryNamesTheRouteToShow) {
  FoxgloveFrames frames;
  FoxglovePayloads(
      {"telemetry", R"({"type":"telemetry","mode":"repeating","route_id":7})"},
      1, &frames);
  EXPECT_EQ(frames.route_id, std::optional<int64_t>(7));
  FoxglovePayloads(
      {"telemetry",
       R"({"type":"telemetry","mode":"teaching","route_id":null})"},
      2, &frames);
  EXPECT_FALSE(frames.route_id.has_value());
}

TEST(FoxgloveProtocol, Base64IsRfc4648) {
  const std::vector<std::pair<std::string, std::string>> vectors = {
      {"", ""},
      {"f", "Zg=="},
      {"fo", "Zm8="},
      {"foo", "Zm9v"},
      {"foob", "Zm9vYg=="},
      {"fooba", "Zm9vYmE="},
      {"foobar", "Zm9vYmFy"},
      {std::string("\xff\x00\xfe", 3), "/wD+"}};
  for (const auto& [in, out] : vectors) EXPECT_EQ(Base64(in), out) << in;
}

TEST(FoxgloveProtocol, APanoramaIsACompressedJpeg) {
  const json image = json::parse(FoxgloveCompressedImage(
      std::string("\xff\xd8\xff", 3), 2'000'000'007ull));

  EXPECT_EQ(image["format"], "jpeg");
  EXPECT_EQ(image["data"], "/9j/");
  EXPECT_EQ(image["frame_id"], "base_link");
  EXPECT_EQ(image["timestamp"]["sec"], 2);
  EXPECT_EQ(image["timestamp"]["nsec"], 7);
}

TEST(FoxgloveProtocol, ARoutesGeometryBecomesOneSceneEntity) {
  const std::string geometry =
      R"({"route_id":4,"name":"dock","path_m":[[0,0,0],[0.5,0,0],[1.0,0.1,0]]})";

  const std::optional<std::string> scene = FoxgloveRouteScene(geometry, 9);

  ASSERT_TRUE(scene.has_value());
  const json s = json::parse(*scene);
  ASSERT_EQ(s["entities"].size(), 1u);
  const json& e = s["entities"][0];
  EXPECT_EQ(e["id"], "route-4");
  EXPECT_EQ(e["frame_id"], "route");
  ASSERT_EQ(e["lines"].size(), 1u);
  EXPECT_EQ(e["lines"][0]["type"], 0);  // line strip
  ASSERT_EQ(e["lines"][0]["points"].size(), 3u);
  EXPECT_DOUBLE_EQ(e["lines"][0]["points"][2]["y"].get<double>(), 0.1);
  EXPECT_EQ(e["spheres"].size(), 3u);
  EXPECT_EQ(e["metadata"][0]["value"], "dock");
  EXPECT_EQ(s["deletions"][0]["type"], 1);  // the previous route goes
  for (const char* key :
       {"arrows", "cubes", "cylinders", "triangles", "texts", "models"}) {
    EXPECT_TRUE(e[key].is_array()) << key;
  }
  EXPECT_FALSE(FoxgloveRouteScene("{}", 9).has_value());
  EXPECT_FALSE(FoxgloveRouteScene(R"({"route_id":4,"path_m":[[0,"x",0]]})", 9)
                   .has_value());
  EXPECT_FALSE(FoxgloveRouteScene("not json", 9).has_value());
}

}  // namespace
}  // namespace ltnav::server::http
