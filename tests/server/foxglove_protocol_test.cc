#include "server/http/foxglove_protocol.h"

#include <cmath>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include "engine/version.h"

namespace ltnav::server::http {
namespace {

using nlohmann::json;

uint64_t ReadLe(const std::string& s, size_t at, int bytes) {
  uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | static_cast<uint8_t>(s[at + i]);
  return v;
}

TEST(FoxgloveProtocol, MessageDataIsOpcodeSubscriptionTimestampPayloadLittleEndian) {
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
    EXPECT_FALSE(json::parse(c["schema"].get<std::string>(), nullptr, false).is_discarded());
    topics.insert(c["topic"].get<std::string>());
  }
  EXPECT_TRUE(topics.contains("/ltnav/telemetry"));
  EXPECT_TRUE(topics.contains("/ltnav/status"));
  EXPECT_TRUE(topics.contains("/ltnav/pose/truth"));
  EXPECT_EQ(json::parse(FoxgloveUnadvertise())["channelIds"].size(), topics.size());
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
  auto unsub = ParseFoxgloveClientMessage(R"({"op":"unsubscribe","subscriptionIds":[7]})");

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
      {R"({"op":"subscribe","subscriptions":[{"channelId":1}]})", "id is missing"},
      {R"({"op":"subscribe","subscriptions":[{"id":-1,"channelId":1}]})", "[0, 2^32)"},
      {R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":4294967296}]})", "[0, 2^32)"},
      {R"({"op":"subscribe","subscriptions":[{"id":1.5,"channelId":1}]})", "[0, 2^32)"},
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
      "truth", R"({"type":"truth","world_from_body":{"x_m":1.5,"y_m":-2,"yaw_rad":1.0}})"};

  const auto payloads = FoxglovePayloads(truth, 3'000'000'123ull);

  ASSERT_EQ(payloads.size(), 1u);
  EXPECT_EQ(payloads[0].first, kChannelTruthPose);
  const json pose = json::parse(payloads[0].second);
  EXPECT_EQ(pose["frame_id"], "world");
  EXPECT_EQ(pose["timestamp"]["sec"], 3);
  EXPECT_EQ(pose["timestamp"]["nsec"], 123);
  EXPECT_DOUBLE_EQ(pose["pose"]["position"]["x"].get<double>(), 1.5);
  EXPECT_DOUBLE_EQ(pose["pose"]["orientation"]["z"].get<double>(), std::sin(0.5));
  EXPECT_DOUBLE_EQ(pose["pose"]["orientation"]["w"].get<double>(), std::cos(0.5));
}

TEST(FoxgloveProtocol, TelemetryFeedsTelemetryAndOdometryPose) {
  const runtime::StreamMessage telemetry{
      "telemetry", R"({"type":"telemetry","odometry":{"x_m":0,"y_m":0,"yaw_rad":0}})"};
  const runtime::StreamMessage broken{"truth", R"({"world_from_body":{"x_m":"a"}})"};

  const auto payloads = FoxglovePayloads(telemetry, 1);

  ASSERT_EQ(payloads.size(), 2u);
  EXPECT_EQ(payloads[0].first, kChannelTelemetry);
  EXPECT_EQ(payloads[0].second, telemetry.json);
  EXPECT_EQ(payloads[1].first, kChannelOdomPose);
  EXPECT_TRUE(FoxglovePayloads(broken, 1).empty());
}

}  // namespace
}  // namespace ltnav::server::http
