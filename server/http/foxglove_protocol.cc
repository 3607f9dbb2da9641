#include "server/http/foxglove_protocol.h"

#include <cmath>
#include <limits>

#include <nlohmann/json.hpp>

#include "engine/version.h"

namespace ltnav::server::http {
namespace {

using nlohmann::json;

constexpr char kTelemetrySchema[] = R"js({"title":"ltnav telemetry","type":"object",
"properties":{"type":{"type":"string"},"t_s":{"type":"number"},"mode":{"type":"string"},
"frames":{"type":"integer"},"landmarks":{"type":"integer"},"loop_rate_hz":{"type":"number"},
"heading_rad":{"type":"number"},"homing_azimuth_rad":{"type":"number"},
"commanded":{"type":"object","properties":{"linear_mps":{"type":"number"},
"angular_radps":{"type":"number"}}},
"odometry":{"type":"object","properties":{"x_m":{"type":"number"},"y_m":{"type":"number"},
"yaw_rad":{"type":"number"}}}}})js";

constexpr char kStatusSchema[] = R"js({"title":"ltnav status (GET /api/v1/status)",
"type":"object","properties":{"mode":{"type":"string"},"frames":{"type":"integer"},
"landmarks":{"type":"integer"},"loop_rate_hz":{"type":"number"},
"estop_latched":{"type":"boolean"}}})js";

constexpr char kEventsSchema[] = R"js({"title":"ltnav event","type":"object",
"properties":{"type":{"type":"string"},"event":{"type":"string"},"stamp":{"type":"number"}}})js";

// foxglove.PoseInFrame (foxglove-sdk schemas/jsonschema/PoseInFrame.json).
constexpr char kPoseInFrameSchema[] = R"js({"title":"foxglove.PoseInFrame","type":"object",
"properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer","minimum":0},
"nsec":{"type":"integer","minimum":0,"maximum":999999999}}},"frame_id":{"type":"string"},
"pose":{"type":"object","properties":{"position":{"type":"object","properties":{
"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}},
"orientation":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},
"z":{"type":"number"},"w":{"type":"number"}}}}}}})js";

void PutLe(std::string& out, uint64_t value, int bytes) {
  for (int i = 0; i < bytes; ++i) out.push_back(static_cast<char>((value >> (8 * i)) & 0xFF));
}

// A planar pose {x_m, y_m, yaw_rad} as foxglove.PoseInFrame, or nullopt
// when a field is missing or not a finite number.
std::optional<std::string> PoseInFrame(const json& planar, const char* frame_id,
                                       uint64_t timestamp_ns) {
  if (!planar.is_object()) return std::nullopt;
  double v[3];
  const char* keys[3] = {"x_m", "y_m", "yaw_rad"};
  for (int i = 0; i < 3; ++i) {
    auto it = planar.find(keys[i]);
    if (it == planar.end() || !it->is_number()) return std::nullopt;
    v[i] = it->get<double>();
    if (!std::isfinite(v[i])) return std::nullopt;
  }
  const json pose = {
      {"timestamp",
       {{"sec", timestamp_ns / 1000000000ULL}, {"nsec", timestamp_ns % 1000000000ULL}}},
      {"frame_id", frame_id},
      {"pose",
       {{"position", {{"x", v[0]}, {"y", v[1]}, {"z", 0.0}}},
        // A rotation by yaw about +z (REP-103).
        {"orientation",
         {{"x", 0.0}, {"y", 0.0}, {"z", std::sin(v[2] / 2)}, {"w", std::cos(v[2] / 2)}}}}}};
  return pose.dump();
}

engine::Result<uint32_t> U32Field(const json& object, const char* key, const std::string& where) {
  auto it = object.find(key);
  if (it == object.end()) return engine::InvalidArgument(where + "." + key + " is missing");
  if (!it->is_number_integer() || it->get<int64_t>() < 0 ||
      it->get<int64_t>() > int64_t{std::numeric_limits<uint32_t>::max()}) {
    return engine::InvalidArgument(where + "." + key + " must be an integer in [0, 2^32), got " +
                                   it->dump());
  }
  return static_cast<uint32_t>(it->get<int64_t>());
}

}  // namespace

const std::vector<FoxgloveChannel>& FoxgloveChannels() {
  static const std::vector<FoxgloveChannel> channels = {
      {kChannelTelemetry, "/ltnav/telemetry", "ltnav.Telemetry", kTelemetrySchema},
      {kChannelStatus, "/ltnav/status", "ltnav.Status", kStatusSchema},
      {kChannelEvents, "/ltnav/events", "ltnav.Event", kEventsSchema},
      {kChannelTruthPose, "/ltnav/pose/truth", "foxglove.PoseInFrame", kPoseInFrameSchema},
      {kChannelOdomPose, "/ltnav/pose/odometry", "foxglove.PoseInFrame", kPoseInFrameSchema},
  };
  return channels;
}

bool IsFoxgloveChannel(uint32_t id) {
  for (const FoxgloveChannel& c : FoxgloveChannels()) {
    if (c.id == id) return true;
  }
  return false;
}

std::string FoxgloveServerInfo(const std::string& session_id, const std::string& robot_name) {
  return json{{"op", "serverInfo"},
              {"name", robot_name + " (ltnav " + kVersion + ")"},
              {"capabilities", json::array()},
              {"supportedEncodings", json::array({"json"})},
              {"metadata", json::object()},
              {"sessionId", session_id}}
      .dump();
}

std::string FoxgloveAdvertise() {
  json channels = json::array();
  for (const FoxgloveChannel& c : FoxgloveChannels()) {
    // The schema goes as text (the protocol's "schema" is a string).
    channels.push_back({{"id", c.id},
                        {"topic", c.topic},
                        {"encoding", "json"},
                        {"schemaName", c.schema_name},
                        {"schema", json::parse(c.schema).dump()},
                        {"schemaEncoding", "jsonschema"}});
  }
  return json{{"op", "advertise"}, {"channels", channels}}.dump();
}

std::string FoxgloveUnadvertise() {
  json ids = json::array();
  for (const FoxgloveChannel& c : FoxgloveChannels()) ids.push_back(c.id);
  return json{{"op", "unadvertise"}, {"channelIds", ids}}.dump();
}

std::string FoxgloveStatus(int level, const std::string& message) {
  return json{{"op", "status"}, {"level", level}, {"message", message}}.dump();
}

std::string FoxgloveMessageData(uint32_t subscription_id, uint64_t timestamp_ns,
                                const std::string& payload) {
  std::string out;
  out.reserve(1 + 4 + 8 + payload.size());
  out.push_back(0x01);
  PutLe(out, subscription_id, 4);
  PutLe(out, timestamp_ns, 8);
  out += payload;
  return out;
}

engine::Result<FoxgloveClientMessage> ParseFoxgloveClientMessage(const std::string& text) {
  const json msg = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (msg.is_discarded() || !msg.is_object()) {
    return engine::InvalidArgument("message is not a JSON object");
  }
  auto op = msg.find("op");
  if (op == msg.end() || !op->is_string()) {
    return engine::InvalidArgument("op must be a string");
  }
  FoxgloveClientMessage out;
  if (*op == "subscribe") {
    out.op = FoxgloveClientMessage::Op::kSubscribe;
    auto subs = msg.find("subscriptions");
    if (subs == msg.end() || !subs->is_array()) {
      return engine::InvalidArgument("subscriptions must be an array");
    }
    for (size_t i = 0; i < subs->size(); ++i) {
      const json& s = (*subs)[i];
      const std::string where = "subscriptions[" + std::to_string(i) + "]";
      if (!s.is_object()) return engine::InvalidArgument(where + " must be an object");
      engine::Result<uint32_t> id = U32Field(s, "id", where);
      if (!id) return id.error();
      engine::Result<uint32_t> channel = U32Field(s, "channelId", where);
      if (!channel) return channel.error();
      out.subscriptions.emplace_back(*id, *channel);
    }
    return out;
  }
  if (*op == "unsubscribe") {
    out.op = FoxgloveClientMessage::Op::kUnsubscribe;
    auto ids = msg.find("subscriptionIds");
    if (ids == msg.end() || !ids->is_array()) {
      return engine::InvalidArgument("subscriptionIds must be an array");
    }
    for (const json& id : *ids) {
      if (!id.is_number_integer() || id.get<int64_t>() < 0 ||
          id.get<int64_t>() > int64_t{std::numeric_limits<uint32_t>::max()}) {
        return engine::InvalidArgument("subscriptionIds must hold integers in [0, 2^32), got " +
                                       id.dump());
      }
      out.subscription_ids.push_back(static_cast<uint32_t>(id.get<int64_t>()));
    }
    return out;
  }
  return engine::InvalidArgument("op " + op->dump() +
                                 " is not supported (capabilities: none)");
}

std::vector<std::pair<uint32_t, std::string>> FoxglovePayloads(
    const runtime::StreamMessage& message, uint64_t timestamp_ns) {
  std::vector<std::pair<uint32_t, std::string>> out;
  if (message.topic == "telemetry") {
    out.emplace_back(kChannelTelemetry, message.json);
    const json j = json::parse(message.json, nullptr, /*allow_exceptions=*/false);
    if (j.is_object() && j.contains("odometry")) {
      if (auto pose = PoseInFrame(j["odometry"], "odom", timestamp_ns)) {
        out.emplace_back(kChannelOdomPose, *std::move(pose));
      }
    }
  } else if (message.topic == "truth") {
    const json j = json::parse(message.json, nullptr, /*allow_exceptions=*/false);
    if (j.is_object() && j.contains("world_from_body")) {
      if (auto pose = PoseInFrame(j["world_from_body"], "world", timestamp_ns)) {
        out.emplace_back(kChannelTruthPose, *std::move(pose));
      }
    }
  } else if (message.topic == "events") {
    out.emplace_back(kChannelEvents, message.json);
  }
  return out;
}

}  // namespace ltnav::server::http
