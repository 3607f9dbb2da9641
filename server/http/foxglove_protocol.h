#pragma once

// The Foxglove WebSocket protocol, v1 with JSON encoding (subprotocol
// foxglove.websocket.v1; /work/shared/reference/foxglove-ws.md), without
// Beast: the channels ltnav advertises, the server's JSON and binary
// messages, and the parser of a client's messages. The session that speaks
// it over a socket is foxglove_session.cc.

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
};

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
engine::Result<FoxgloveClientMessage> ParseFoxgloveClientMessage(const std::string& text);

// The channel payloads a hub message feeds: (channel id, JSON payload).
// Telemetry feeds the telemetry channel and, with odometry, the odom pose;
// truth feeds the world pose; events feed events. Never throws.
std::vector<std::pair<uint32_t, std::string>> FoxglovePayloads(
    const runtime::StreamMessage& message, uint64_t timestamp_ns);

}  // namespace ltnav::server::http
