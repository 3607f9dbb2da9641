#include "server/runtime/run_trace.h"

#include <algorithm>
#include <string_view>

namespace ltnav::server::runtime {
namespace {

using nlohmann::json;

// Where the unnamed first format's positional values go.
constexpr std::string_view kFormat1Columns[] = {
    "t_s",           "viewframe", "matches",  "linear_mps",
    "angular_radps", "odom_x_m",  "odom_y_m", "odom_yaw_rad"};

json Optional(const std::optional<double>& v) {
  return v ? json(*v) : json(nullptr);
}

engine::Error Damaged(const std::string& why) {
  return engine::FailedPrecondition("stored trace is damaged: " + why);
}

// Row values by column name into TraceColumns() order, null where absent.
json Reorder(const std::vector<std::string>& names, const json& values) {
  const std::vector<std::string>& columns = TraceColumns();
  json row(columns.size(), nullptr);
  for (size_t i = 0; i < names.size() && i < values.size(); ++i) {
    const auto at = std::find(columns.begin(), columns.end(), names[i]);
    if (at != columns.end())
      row[static_cast<size_t>(at - columns.begin())] = values[i];
  }
  return row;
}

}  // namespace

const std::vector<std::string>& TraceColumns() {
  static const std::vector<std::string> columns = {"t_s",
                                                   "sim_time_s",
                                                   "mode",
                                                   "viewframe",
                                                   "step",
                                                   "matches",
                                                   "k",
                                                   "n",
                                                   "delta_t",
                                                   "delta_t_smoothed",
                                                   "homing_azimuth_rad",
                                                   "speed_scale",
                                                   "drive_phase",
                                                   "linear_mps",
                                                   "angular_radps",
                                                   "odom_x_m",
                                                   "odom_y_m",
                                                   "odom_yaw_rad",
                                                   "truth_x_m",
                                                   "truth_y_m",
                                                   "truth_yaw_rad"};
  return columns;
}

namespace {

// One stored row, in TraceColumns() order.
json TraceRow(const TraceFrame& f, const engine::RepeatTelemetry& t) {
  const auto pose = [](const std::optional<drivers::PlanarPose>& p,
                       double drivers::PlanarPose::*m) {
    return p ? json((*p).*m) : json(nullptr);
  };
  return json::array(
      {f.t_s,
       Optional(f.sim_time_s),
       std::string(engine::RepeatModeName(t.mode)),
       t.viewframe,
       t.step,
       t.matches,
       t.k,
       t.n,
       t.delta_t,
       t.delta_t_smoothed,
       t.has_direction ? json(t.homing_azimuth_rad) : json(nullptr),
       t.speed_scale,
       std::string(engine::DrivePhaseName(t.drive_phase)),
       t.command.linear_mps,
       t.command.angular_radps,
       pose(f.odometry, &drivers::PlanarPose::x_m),
       pose(f.odometry, &drivers::PlanarPose::y_m),
       pose(f.odometry, &drivers::PlanarPose::yaw_rad),
       pose(f.truth, &drivers::PlanarPose::x_m),
       pose(f.truth, &drivers::PlanarPose::y_m),
       pose(f.truth, &drivers::PlanarPose::yaw_rad)});
}

}  // namespace

json RepeatMetricsJson(const RepeatMetrics& m) {
  return {{"duration_s", m.duration_s},
          {"frames", m.frames},
          {"switches", m.switches},
          {"lost_frames", m.lost_frames},
          {"mean_matches", m.mean_matches},
          {"viewframes_reached", m.viewframes_reached},
          {"viewframe_count", m.viewframe_count},
          {"distance_m", m.distance_m}};
}

std::string EncodeTrace(std::span<const TraceSample> samples) {
  json rows = json::array();
  for (const TraceSample& s : samples)
    rows.push_back(TraceRow(s.frame, s.telemetry));
  return json{{"format", kTraceFormat},
              {"columns", TraceColumns()},
              {"rows", std::move(rows)}}
      .dump();
}

engine::Result<json> DecodeTrace(std::span<const uint8_t> bytes) {
  if (bytes.empty()) return json::array();
  const json stored = json::parse(bytes.begin(), bytes.end(), nullptr,
                                  /*allow_exceptions=*/false);
  if (stored.is_discarded()) return Damaged("not JSON");
  json out = json::array();
  if (stored.is_array()) {  // the first format: positional rows
    const std::vector<std::string> names(std::begin(kFormat1Columns),
                                         std::end(kFormat1Columns));
    for (const json& row : stored) {
      if (!row.is_array()) return Damaged("a row is not an array");
      out.push_back(Reorder(names, row));
    }
    return out;
  }
  if (!stored.is_object() || !stored.contains("format") ||
      !stored["format"].is_number_integer()) {
    return Damaged("neither an array of rows nor an object with a format");
  }
  if (stored["format"].get<int64_t>() != kTraceFormat) {
    return Damaged("format " + stored["format"].dump() +
                   " is not one this build reads (" +
                   std::to_string(kTraceFormat) + ")");
  }
  if (!stored.contains("columns") || !stored["columns"].is_array() ||
      !stored.contains("rows") || !stored["rows"].is_array()) {
    return Damaged("columns or rows missing");
  }
  std::vector<std::string> names;
  for (const json& c : stored["columns"]) {
    if (!c.is_string()) return Damaged("a column name is not a string");
    names.push_back(c.get<std::string>());
  }
  for (const json& row : stored["rows"]) {
    if (!row.is_array()) return Damaged("a row is not an array");
    out.push_back(Reorder(names, row));
  }
  return out;
}

}  // namespace ltnav::server::runtime
