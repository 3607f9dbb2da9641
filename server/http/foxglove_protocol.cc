#include "server/http/foxglove_protocol.h"

#include <array>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "engine/version.h"

namespace ltnav::server::http {
namespace {

using nlohmann::json;

constexpr char kTelemetrySchema[] =
    R"js({"title":"ltnav telemetry","type":"object",
"properties":{"type":{"type":"string"},"t_s":{"type":"number"},"mode":{"type":"string"},
"frames":{"type":"integer"},"landmarks":{"type":"integer"},"loop_rate_hz":{"type":"number"},
"heading_rad":{"type":"number"},"homing_azimuth_rad":{"type":"number"},
"commanded":{"type":"object","properties":{"linear_mps":{"type":"number"},
"angular_radps":{"type":"number"}}},
"odometry":{"type":"object","properties":{"x_m":{"type":"number"},"y_m":{"type":"number"},
"yaw_rad":{"type":"number"}}}}})js";

constexpr char kStatusSchema[] =
    R"js({"title":"ltnav status (GET /api/v1/status)",
"type":"object","properties":{"mode":{"type":"string"},"frames":{"type":"integer"},
"landmarks":{"type":"integer"},"loop_rate_hz":{"type":"number"},
"estop_latched":{"type":"boolean"}}})js";

constexpr char kEventsSchema[] = R"js({"title":"ltnav event","type":"object",
"properties":{"type":{"type":"string"},"event":{"type":"string"},"stamp":{"type":"number"}}})js";

// foxglove.PoseInFrame (foxglove-sdk schemas/jsonschema/PoseInFrame.json).
constexpr char kPoseInFrameSchema[] =
    R"js({"title":"foxglove.PoseInFrame","type":"object",
"properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer","minimum":0},
"nsec":{"type":"integer","minimum":0,"maximum":999999999}}},"frame_id":{"type":"string"},
"pose":{"type":"object","properties":{"position":{"type":"object","properties":{
"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}},
"orientation":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},
"z":{"type":"number"},"w":{"type":"number"}}}}}}})js";

// The Foxglove schemas below are the parts of foxglove-sdk's
// schemas/jsonschema files that ltnav fills; Studio picks its panels by the
// schema name.
constexpr char kCompressedImageSchema[] =
    R"js({"title":"foxglove.CompressedImage",
"type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer",
"minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}}},
"frame_id":{"type":"string"},"data":{"type":"string","contentEncoding":"base64"},
"format":{"type":"string"}}})js";

constexpr char kFrameTransformsSchema[] =
    R"js({"title":"foxglove.FrameTransforms",
"type":"object","properties":{"transforms":{"type":"array","items":{
"title":"foxglove.FrameTransform","type":"object","properties":{
"timestamp":{"type":"object","properties":{"sec":{"type":"integer","minimum":0},
"nsec":{"type":"integer","minimum":0,"maximum":999999999}}},
"parent_frame_id":{"type":"string"},"child_frame_id":{"type":"string"},
"translation":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},
"z":{"type":"number"}}},"rotation":{"type":"object","properties":{"x":{"type":"number"},
"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}}}}}}})js";

constexpr char kSceneUpdateSchema[] =
    R"js({"title":"foxglove.SceneUpdate","type":"object",
"properties":{"deletions":{"type":"array","items":{"type":"object","properties":{
"timestamp":{"type":"object"},"type":{"type":"integer"},"id":{"type":"string"}}}},
"entities":{"type":"array","items":{"title":"foxglove.SceneEntity","type":"object",
"properties":{"timestamp":{"type":"object"},"frame_id":{"type":"string"},"id":{"type":"string"},
"lifetime":{"type":"object"},"frame_locked":{"type":"boolean"},"metadata":{"type":"array"},
"arrows":{"type":"array"},"cubes":{"type":"array"},"spheres":{"type":"array"},
"cylinders":{"type":"array"},"lines":{"type":"array"},"triangles":{"type":"array"},
"texts":{"type":"array"},"models":{"type":"array"}}}}}})js";

json Time(uint64_t timestamp_ns) {
  return {{"sec", timestamp_ns / 1000000000ULL},
          {"nsec", timestamp_ns % 1000000000ULL}};
}

// A rotation by `yaw_rad` about +z (REP-103) as a quaternion.
json YawQuaternion(double yaw_rad) {
  return {{"x", 0.0},
          {"y", 0.0},
          {"z", std::sin(yaw_rad / 2)},
          {"w", std::cos(yaw_rad / 2)}};
}

json FrameTransform(const char* parent, const char* child,
                    const std::array<double, 3>& pose, uint64_t timestamp_ns) {
  return {{"timestamp", Time(timestamp_ns)},
          {"parent_frame_id", parent},
          {"child_frame_id", child},
          {"translation", {{"x", pose[0]}, {"y", pose[1]}, {"z", 0.0}}},
          {"rotation", YawQuaternion(pose[2])}};
}

// {x_m, y_m, yaw_rad} as three finite numbers, or nullopt.
std::optional<std::array<double, 3>> Planar(const json& planar) {
  if (!planar.is_object()) return std::nullopt;
  std::array<double, 3> v{};
  const char* keys[3] = {"x_m", "y_m", "yaw_rad"};
  for (int i = 0; i < 3; ++i) {
    auto it = planar.find(keys[i]);
    if (it == planar.end() || !it->is_number()) return std::nullopt;
    v[static_cast<size_t>(i)] = it->get<double>();
    if (!std::isfinite(v[static_cast<size_t>(i)])) return std::nullopt;
  }
  return v;
}

// a ∘ b⁻¹ of planar poses: world_from_odom = world_from_body ∘
// (odom_from_body)⁻¹.
std::array<double, 3> ComposeInverse(const std::array<double, 3>& a,
                                     const std::array<double, 3>& b) {
  const double yaw = a[2] - b[2];
  const double c = std::cos(yaw), s = std::sin(yaw);
  return {a[0] - (c * b[0] - s * b[1]), a[1] - (s * b[0] + c * b[1]),
          std::atan2(std::sin(yaw), std::cos(yaw))};
}

void PutLe(std::string& out, uint64_t value, int bytes) {
  for (int i = 0; i < bytes; ++i)
    out.push_back(static_cast<char>((value >> (8 * i)) & 0xFF));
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
  const json pose = {{"timestamp",
                      {{"sec", timestamp_ns / 1000000000ULL},
                       {"nsec", timestamp_ns % 1000000000ULL}}},
                     {"frame_id", frame_id},
                     {"pose",
                      {{"position", {{"x", v[0]}, {"y", v[1]}, {"z", 0.0}}},
                       // A rotation by yaw about +z (REP-103).
                       {"orientation",
                        {{"x", 0.0},
                         {"y", 0.0},
                         {"z", std::sin(v[2] / 2)},
                         {"w", std::cos(v[2] / 2)}}}}}};
  return pose.dump();
}

engine::Result<uint32_t> U32Field(const json& object, const char* key,
                                  const std::string& where) {
  auto it = object.find(key);
  if (it == object.end())
    return engine::InvalidArgument(where + "." + key + " is missing");
  if (!it->is_number_integer() || it->get<int64_t>() < 0 ||
      it->get<int64_t>() > int64_t{std::numeric_limits<uint32_t>::max()}) {
    return engine::InvalidArgument(where + "." + key +
                                   " must be an integer in [0, 2^32), got " +
                                   it->dump());
  }
  return static_cast<uint32_t>(it->get<int64_t>());
}

}  // namespace

const std::vector<FoxgloveChannel>& FoxgloveChannels() {
  static const std::vector<FoxgloveChannel> channels = {
      {kChannelTelemetry, "/ltnav/telemetry", "ltnav.Telemetry",
       kTelemetrySchema},
      {kChannelStatus, "/ltnav/status", "ltnav.Status", kStatusSchema},
      {kChannelEvents, "/ltnav/events", "ltnav.Event", kEventsSchema},
      {kChannelTruthPose, "/ltnav/pose/truth", "foxglove.PoseInFrame",
       kPoseInFrameSchema},
      {kChannelOdomPose, "/ltnav/pose/odometry", "foxglove.PoseInFrame",
       kPoseInFrameSchema},
      {kChannelPanorama, "/ltnav/camera/panorama", "foxglove.CompressedImage",
       kCompressedImageSchema},
      {kChannelTransforms, "/tf", "foxglove.FrameTransforms",
       kFrameTransformsSchema},
      {kChannelRoute, "/ltnav/route", "foxglove.SceneUpdate",
       kSceneUpdateSchema},
  };
  return channels;
}

bool IsFoxgloveChannel(uint32_t id) {
  for (const FoxgloveChannel& c : FoxgloveChannels()) {
    if (c.id == id) return true;
  }
  return false;
}

std::string FoxgloveServerInfo(const std::string& session_id,
                               const std::string& robot_name) {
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

engine::Result<FoxgloveClientMessage> ParseFoxgloveClientMessage(
    const std::string& text) {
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
      if (!s.is_object())
        return engine::InvalidArgument(where + " must be an object");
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
        return engine::InvalidArgument(
            "subscriptionIds must hold integers in [0, 2^32), got " +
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
    const runtime::StreamMessage& message, uint64_t timestamp_ns,
    FoxgloveFrames* frames) {
  std::vector<std::pair<uint32_t, std::string>> out;
  if (message.topic == "telemetry") {
    out.emplace_back(kChannelTelemetry, message.json);
    const json j =
        json::parse(message.json, nullptr, /*allow_exceptions=*/false);
    if (!j.is_object()) return out;
    if (j.contains("odometry")) {
      if (auto pose = PoseInFrame(j["odometry"], kFrameOdom, timestamp_ns)) {
        out.emplace_back(kChannelOdomPose, *std::move(pose));
      }
    }
    if (frames != nullptr) {
      frames->odom_from_body =
          j.contains("odometry") ? Planar(j["odometry"]) : std::nullopt;
      if (frames->odom_from_body) {
        out.emplace_back(
            kChannelTransforms,
            json{{"transforms", json::array({FrameTransform(
                                    kFrameOdom, kFrameBody,
                                    *frames->odom_from_body, timestamp_ns)})}}
                .dump());
      }
      // A repeat's telemetry names its route; teaching and idle do not.
      const bool repeating =
          j.value("mode", "") == "repeating" || j.value("mode", "") == "paused";
      frames->route_id =
          repeating && j.contains("route_id") &&
                  j["route_id"].is_number_integer()
              ? std::optional<int64_t>(j["route_id"].get<int64_t>())
              : std::nullopt;
    }
  } else if (message.topic == "truth") {
    const json j =
        json::parse(message.json, nullptr, /*allow_exceptions=*/false);
    if (j.is_object() && j.contains("world_from_body")) {
      if (auto pose =
              PoseInFrame(j["world_from_body"], kFrameWorld, timestamp_ns)) {
        out.emplace_back(kChannelTruthPose, *std::move(pose));
      }
      const std::optional<std::array<double, 3>> world =
          Planar(j["world_from_body"]);
      if (frames != nullptr && world && frames->odom_from_body) {
        out.emplace_back(
            kChannelTransforms,
            json{{"transforms",
                  json::array({FrameTransform(
                      kFrameWorld, kFrameOdom,
                      ComposeInverse(*world, *frames->odom_from_body),
                      timestamp_ns)})}}
                .dump());
      }
    }
  } else if (message.topic == "events") {
    out.emplace_back(kChannelEvents, message.json);
  }
  return out;
}

std::string Base64(const std::string& bytes) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const uint32_t v = (uint32_t{static_cast<uint8_t>(bytes[i])} << 16) |
                       (uint32_t{static_cast<uint8_t>(bytes[i + 1])} << 8) |
                       uint32_t{static_cast<uint8_t>(bytes[i + 2])};
    for (int k = 3; k >= 0; --k)
      out.push_back(kAlphabet[(v >> (6 * k)) & 0x3F]);
  }
  if (i < bytes.size()) {
    uint32_t v = uint32_t{static_cast<uint8_t>(bytes[i])} << 16;
    if (i + 1 < bytes.size())
      v |= uint32_t{static_cast<uint8_t>(bytes[i + 1])} << 8;
    out.push_back(kAlphabet[(v >> 18) & 0x3F]);
    out.push_back(kAlphabet[(v >> 12) & 0x3F]);
    out.push_back(i + 1 < bytes.size() ? kAlphabet[(v >> 6) & 0x3F] : '=');
    out.push_back('=');
  }
  return out;
}

std::string FoxgloveCompressedImage(const std::string& jpeg,
                                    uint64_t timestamp_ns) {
  return json{{"timestamp", Time(timestamp_ns)},
              {"frame_id", kFrameBody},
              {"data", Base64(jpeg)},
              {"format", "jpeg"}}
      .dump();
}

std::optional<std::string> FoxgloveRouteScene(const std::string& geometry_json,
                                              uint64_t timestamp_ns) {
  const json g =
      json::parse(geometry_json, nullptr, /*allow_exceptions=*/false);
  if (!g.is_object() || !g.contains("route_id") ||
      !g["route_id"].is_number_integer() || !g.contains("path_m") ||
      !g["path_m"].is_array()) {
    return std::nullopt;
  }
  const json identity = {{"position", {{"x", 0.0}, {"y", 0.0}, {"z", 0.0}}},
                         {"orientation", YawQuaternion(0.0)}};
  const json green = {{"r", 0.16}, {"g", 0.63}, {"b", 0.16}, {"a", 1.0}};
  const json blue = {{"r", 0.0}, {"g", 0.31}, {"b", 0.78}, {"a", 1.0}};
  json points = json::array();
  json spheres = json::array();
  for (const json& p : g["path_m"]) {
    if (!p.is_array() || p.size() != 3 || !p[0].is_number() ||
        !p[1].is_number() || !p[2].is_number()) {
      return std::nullopt;
    }
    const json point = {{"x", p[0]}, {"y", p[1]}, {"z", p[2]}};
    points.push_back(point);
    spheres.push_back(
        {{"pose", {{"position", point}, {"orientation", YawQuaternion(0.0)}}},
         {"size", {{"x", 0.08}, {"y", 0.08}, {"z", 0.08}}},
         {"color", blue}});
  }
  json lines = json::array();
  if (points.size() >= 2) {
    lines.push_back({{"type", 0},  // LINE_STRIP
                     {"pose", identity},
                     {"thickness", 0.03},
                     {"scale_invariant", false},
                     {"points", points},
                     {"color", green},
                     {"colors", json::array()},
                     {"indices", json::array()}});
  }
  const std::string id =
      "route-" + std::to_string(g["route_id"].get<int64_t>());
  json metadata = json::array();
  if (g.contains("name") && g["name"].is_string()) {
    metadata.push_back({{"key", "name"}, {"value", g["name"]}});
  }
  const json entity = {{"timestamp", Time(timestamp_ns)},
                       {"frame_id", kFrameRoute},
                       {"id", id},
                       {"lifetime", {{"sec", 0}, {"nsec", 0}}},
                       {"frame_locked", false},
                       {"metadata", metadata},
                       {"arrows", json::array()},
                       {"cubes", json::array()},
                       {"spheres", spheres},
                       {"cylinders", json::array()},
                       {"lines", lines},
                       {"triangles", json::array()},
                       {"texts", json::array()},
                       {"models", json::array()}};
  // One route at a time: what was shown before goes.
  return json{{"deletions", json::array({{{"timestamp", Time(timestamp_ns)},
                                          {"type", 1},  // ALL
                                          {"id", ""}}})},
              {"entities", json::array({entity})}}
      .dump();
}

}  // namespace ltnav::server::http
