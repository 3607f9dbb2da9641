#pragma once

// The Foxglove WebSocket protocol, v1 with JSON encoding (subprotocol
// foxglove.websocket.v1, the public Foxglove spec; proto/README.md lists
// the channels ltnav advertises), without
// Beast: the channels ltnav advertises, the server's JSON and binary
// messages, and the parser of a client's messages. The session that speaks
// it over a socket is foxglove_session.cc.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "engine/common/result.h"
#include "server/runtime/telemetry_hub.h"

namespace ltnav::server::http {

inline constexpr char kFoxgloveSubprotocol[] = "foxglove.websocket.v1";

// Channel ids: fixed, so a reconnecting client sees the same ones.
enum FoxgloveChannelId : uint32_t {
  kChannelTelemetry = 1,  // the stream's telemetry messages as they are
  kChannelStatus = 2,     // GET /api/v1/status, once a second
  kChannelEvents = 3,     // the stream's events
  kChannelTruthPose = 4,  // foxglove.PoseInFrame, frame "world" (simulator)
  kChannelOdomPose = 5,   // foxglove.PoseInFrame, frame "odom"
  kChannelPanorama = 6,   // foxglove.CompressedImage (JPEG), once a second
  kChannelTransforms =
      7,  // foxglove.FrameTransforms: world→odom (simulator), odom→base_link
  kChannelRoute =
      8,  // foxglove.SceneUpdate: the route being repeated, frame "route"
};

// Frame ids of the transforms (REP-105 names): "world" the simulator's
// world, "odom" the base's wheel-odometry origin, "base_link" the robot;
// "route" the route frame of the taught route (no transform links it to
// the others: a 3D panel shows the route with "route" as its display frame).
inline constexpr char kFrameWorld[] = "world";
inline constexpr char kFrameOdom[] = "odom";
inline constexpr char kFrameBody[] = "base_link";
inline constexpr char kFrameRoute[] = "route";

struct FoxgloveChannel {
  uint32_t id;
  const char* topic;
  const char* schema_name;
  const char* schema;  // a JSON Schema, as text
};
const std::vector<FoxgloveChannel>& FoxgloveChannels();
bool IsFoxgloveChannel(uint32_t id);

// Server → client text messages.
// `robot_name` names the server as Studio shows it ("<robot_name> (ltnav
// <version>)").
std::string FoxgloveServerInfo(const std::string& session_id,
                               const std::string& robot_name = "ltnav");
std::string FoxgloveAdvertise();
std::string FoxgloveUnadvertise();
// level 0 info, 1 warning, 2 error.
std::string FoxgloveStatus(int level, const std::string& message);

// Server → client binary Message Data: opcode 0x01, u32 subscription id,
// u64 receive time (ns since the Unix epoch), payload; little-endian.
std::string FoxgloveMessageData(uint32_t subscription_id, uint64_t timestamp_ns,
                                const std::string& payload);

// A client's text message.
struct FoxgloveClientMessage {
  enum class Op { kSubscribe, kUnsubscribe };
  Op op = Op::kSubscribe;
  std::vector<std::pair<uint32_t, uint32_t>> subscriptions;  // (id, channelId)
  std::vector<uint32_t> subscription_ids;                    // unsubscribe
};
// kInvalidArgument naming what is wrong (not JSON, unknown or unsupported
// op, a field of the wrong type or out of range). Never throws.
engine::Result<FoxgloveClientMessage> ParseFoxgloveClientMessage(
    const std::string& text);

// What a session remembers between hub messages to build its transforms
// and know which route the robot drives.
struct FoxgloveFrames {
  // The last odometry (odom_from_body: x_m, y_m, yaw_rad), from telemetry.
  std::optional<std::array<double, 3>> odom_from_body;
  // The route of the repeat under way (telemetry's route_id), if any.
  std::optional<int64_t> route_id;
};

// The channel payloads a hub message feeds: (channel id, JSON payload).
// Telemetry feeds the telemetry channel and, with odometry, the odom pose
// and the odom→base_link transform; truth feeds the world pose and, once
// odometry is known, the world→odom transform (world_from_body composed
// with the inverse of odom_from_body); events feed events. `frames` (may be
// null: no transforms) is updated. Never throws.
std::vector<std::pair<uint32_t, std::string>> FoxglovePayloads(
    const runtime::StreamMessage& message, uint64_t timestamp_ns,
    FoxgloveFrames* frames = nullptr);

// A JPEG as foxglove.CompressedImage (data base64, as the JSON encoding
// carries bytes), frame "base_link".
std::string FoxgloveCompressedImage(const std::string& jpeg,
                                    uint64_t timestamp_ns);

// A route's geometry (the GET /api/v1/routes/{id}/geometry answer) as
// foxglove.SceneUpdate in frame "route": one entity "route-<id>" with the
// path as a line strip and a sphere per positioned viewframe. nullopt for
// text that is not such an answer.
std::optional<std::string> FoxgloveRouteScene(const std::string& geometry_json,
                                              uint64_t timestamp_ns);

// Standard base64 (RFC 4648, with padding).
std::string Base64(const std::string& bytes);

}  // namespace ltnav::server::http
