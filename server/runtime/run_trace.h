#pragma once

// What a repeat leaves in its run log, in the stored (JSON) form the API
// also serves: its metrics and its trace.
//
// A repeat's trace, as its run log stores it and the API serves it: one row
// every RobotLoop::Options::trace_every frames of the repeat. Stored as
// JSON text, {"format": 2, "columns": [...], "rows": [[...], ...]}, a value
// the frame did not have (no odometry, no direction, not simulated) as null.
// Traces written before the format had a name are an array of rows
// [t_s, viewframe, matches, linear_mps, angular_radps(, odom_x_m, odom_y_m,
// odom_yaw_rad)]; DecodeTrace reads both.

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "drivers/base.h"
#include "engine/common/result.h"
#include "engine/teach_repeat/repeater.h"
#include "server/runtime/navigation.h"

namespace ltnav::server::runtime {

// The run log's metrics object (db::RunLog::metrics_json, and `metrics` of
// a repeat's result in the API): one key per RepeatMetrics field, same name.
nlohmann::json RepeatMetricsJson(const RepeatMetrics& metrics);

inline constexpr int kTraceFormat = 2;

// The columns of a trace row, in order (proto/schemas/run-trace.json):
// t_s (since the repeat began, the loop's clock), sim_time_s (the
// simulator's clock, simulated robot only), mode, viewframe (the target),
// step, matches, k, n, delta_t, delta_t_smoothed, homing_azimuth_rad,
// speed_scale, drive_phase, linear_mps, angular_radps (the command),
// odom_x_m, odom_y_m, odom_yaw_rad (the base's odometry), truth_x_m,
// truth_y_m, truth_yaw_rad (the simulator's true pose, world frame).
const std::vector<std::string>& TraceColumns();

// The inputs of one row besides the repeater's telemetry.
struct TraceFrame {
  double t_s = 0.0;
  std::optional<double> sim_time_s;
  std::optional<drivers::PlanarPose> odometry;
  std::optional<drivers::PlanarPose> truth;
};
// One row: the frame and the repeater's telemetry of that frame (its
// `used` landmarks are not stored; leave it empty).
struct TraceSample {
  TraceFrame frame;
  engine::RepeatTelemetry telemetry;
};

// The stored text of `samples`, one row each.
std::string EncodeTrace(std::span<const TraceSample> samples);

// A stored trace as TraceColumns() rows (columns a trace of the older
// format lacks are null). No bytes: no rows. kFailedPrecondition naming the
// problem for bytes neither format wrote.
engine::Result<nlohmann::json> DecodeTrace(std::span<const uint8_t> bytes);

}  // namespace ltnav::server::runtime
