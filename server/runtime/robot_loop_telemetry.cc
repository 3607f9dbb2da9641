// RobotLoop: what the loop puts on the stream (server/README.md,
// proto/schemas/stream-telemetry.json): one telemetry message per
// iteration, the simulator's truth, and the loop's events. The steps of
// the loop are in robot_loop.cc.

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <utility>

#include "server/runtime/robot_loop.h"
#include "server/runtime/stream_json.h"

namespace ltnav::server::runtime {
namespace {

// The landmark bearings in one telemetry message, at most.
constexpr size_t kTelemetryBearings = 200;

// An angle for the stream: 1 mrad (0.06°) is finer than a panorama pixel.
double Mrad(double rad) { return std::round(rad * 1000.0) / 1000.0; }

// The dashboard's Camera view (Fig. 5) from Z∞'s inliers, each
// list evenly subsampled to kTelemetryBearings: "rotation_landmarks"
// [[az, el], ...] for the far set, "flow" [[az, el, daz, del], ...] for the
// near set, from the landmark's bearing to its taught one (body frame).
void AddUsedLandmarks(const std::vector<engine::UsedLandmark>& used,
                      nlohmann::json& j) {
  std::vector<const engine::UsedLandmark*> far;
  std::vector<const engine::UsedLandmark*> near;
  for (const engine::UsedLandmark& u : used) (u.far ? far : near).push_back(&u);
  const auto subsample = [](const std::vector<const engine::UsedLandmark*>& all,
                            auto&& add) {
    const size_t kept = std::min(all.size(), kTelemetryBearings);
    for (size_t i = 0; i < kept; ++i) add(*all[i * all.size() / kept]);
  };
  nlohmann::json rotation = nlohmann::json::array();
  subsample(far, [&](const engine::UsedLandmark& u) {
    const engine::AzEl a = engine::AzElFromBearing(u.bearing_in_body);
    rotation.push_back({Mrad(a.azimuth_rad), Mrad(a.elevation_rad)});
  });
  nlohmann::json flow = nlohmann::json::array();
  subsample(near, [&](const engine::UsedLandmark& u) {
    const engine::AzEl a = engine::AzElFromBearing(u.bearing_in_body);
    const engine::AzEl b = engine::AzElFromBearing(u.taught_in_body);
    flow.push_back({Mrad(a.azimuth_rad), Mrad(a.elevation_rad),
                    Mrad(engine::WrapToPi(b.azimuth_rad - a.azimuth_rad)),
                    Mrad(b.elevation_rad - a.elevation_rad)});
  });
  j["rotation_landmarks"] = std::move(rotation);
  j["flow"] = std::move(flow);
}

}  // namespace

void RobotLoop::CaptureBearings(
    const engine::Result<engine::Observation>& frame) {
  bearings_.clear();
  if (!frame.has_value() || frame->landmarks.empty()) return;
  // Evenly subsampled to keep the telemetry message bounded.
  const size_t count = frame->landmarks.size();
  const size_t kept = std::min(count, kTelemetryBearings);
  bearings_.reserve(kept);
  for (size_t i = 0; i < kept; ++i) {
    const engine::Bearing& b =
        frame->landmarks[i * count / kept].bearing_in_body;
    if (b.squaredNorm() == 0.0) continue;  // no direction (a fake camera)
    bearings_.push_back({std::atan2(b.y(), b.x()),
                         std::atan2(b.z(), std::hypot(b.x(), b.y()))});
  }
}

void RobotLoop::PublishEvent(const std::string& json) {
  // With a simulated robot, the simulator's clock of the last frame goes in
  // after the '{' (the hub adds stamp_unix_ms the same way).
  if (sim_time_s_ && !json.empty() && json.front() == '{') {
    const nlohmann::json t = *sim_time_s_;
    hub_.Publish(std::make_shared<const StreamMessage>(StreamMessage{
        "events", "{\"sim_time_s\":" + t.dump() + (json.size() > 2 ? "," : "") +
                      json.substr(1)}));
    return;
  }
  hub_.Publish(
      std::make_shared<const StreamMessage>(StreamMessage{"events", json}));
}

void RobotLoop::PublishTelemetry(engine::Timestamp now) {
  const LoopStatus s = status();
  nlohmann::json j = {{"type", "telemetry"},
                      {"t_s", engine::ToSeconds(now.time_since_epoch())},
                      {"mode", LoopModeName(s.mode)},
                      {"frames", s.frames},
                      {"landmarks", s.landmarks},
                      {"loop_rate_hz", s.loop_rate_hz},
                      {"commanded",
                       {{"linear_mps", s.commanded.linear_mps},
                        {"angular_radps", s.commanded.angular_radps}}}};
  if (s.sim_time_s) j["sim_time_s"] = *s.sim_time_s;
  if (s.odometry) {
    j["odometry"] = PoseJson(s.odometry->odom_from_body);
    j["heading_rad"] = s.odometry->odom_from_body.yaw_rad;
    j["speed_mps"] = s.odometry->linear_mps;
  }
  if (!bearings_.empty()) {
    nlohmann::json bearings = nlohmann::json::array();
    for (const engine::AzEl& b : bearings_) {
      bearings.push_back({Mrad(b.azimuth_rad), Mrad(b.elevation_rad)});
    }
    j["bearings"] = std::move(bearings);
  }
  if (s.navigation) {
    const NavigationStatus& n = *s.navigation;
    AddUsedLandmarks(n.used, j);
    j["operation_id"] = n.operation_id;
    j["route_id"] = n.teaching ? nlohmann::json() : nlohmann::json(n.route_id);
    j["viewframe"] = n.viewframe;
    j["viewframe_count"] = n.viewframe_count;
    j["delta_t"] = n.delta_t;
    j["matches"] = n.matches;
    j["memory_bytes"] = n.memory_bytes;
    if (n.repeat) {
      const engine::RepeatTelemetry& r = *n.repeat;
      j["homing_azimuth_rad"] = r.homing_azimuth_rad;
      j["homing_elevation_rad"] = r.homing_elevation_rad;
      j["k"] = r.k;
      j["n"] = r.n;
      j["speed_scale"] = r.speed_scale;
      j["turn_back_blocked"] = r.turn_back_blocked;
      j["step"] = r.step;
      j["search"] =
          r.mode == engine::RepeatMode::kLost ||
                  r.mode == engine::RepeatMode::kSearching
              ? nlohmann::json{{"active", r.searching},
                               {"phase", r.searching ? "lying_8" : "wait"},
                               {"loop", r.search_loop}}
              : nlohmann::json();
    }
  }
  hub_.Publish(std::make_shared<const StreamMessage>(
      StreamMessage{"telemetry", j.dump()}));
  if (s.truth) {
    nlohmann::json truth = {{"type", "truth"},
                            {"t_s", engine::ToSeconds(now.time_since_epoch())},
                            {"world_from_body", PoseJson(*s.truth)}};
    if (s.sim_time_s) truth["sim_time_s"] = *s.sim_time_s;
    hub_.Publish(std::make_shared<const StreamMessage>(
        StreamMessage{"truth", truth.dump()}));
  }
}

}  // namespace ltnav::server::runtime
