// Data out of the route library against the real `ltnav serve`: a run's
// trace (JSON and CSV, both stored formats), the taught route's geometry
// (JSON and GeoJSON) and the route plot as PNG. The data dir's ltnav.db is
// written before the server starts; every JSON answer is validated against
// proto/schemas/. A trace recorded by a real repeat is checked in
// ops_api_test.cc.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "db/route_library.h"
#include "server/runtime/run_trace.h"
#include "tests/api/library_serve_fixture.h"
#include "tests/db/route_maps.h"
#include "tests/support/json_schema.h"

namespace ltnav::test {
namespace {

using nlohmann::json;
using ::testing::IsEmpty;

std::vector<uint8_t> Bytes(const std::string& text) {
  return {text.begin(), text.end()};
}

// PNG's IHDR width and height (big-endian at bytes 16..23); 0, 0 when the
// bytes are not a PNG.
std::pair<uint32_t, uint32_t> PngSize(const std::string& png) {
  if (png.size() < 24 || png.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0)
    return {0, 0};
  const auto u32 = [&](size_t at) {
    return (uint32_t{static_cast<uint8_t>(png[at])} << 24) |
           (uint32_t{static_cast<uint8_t>(png[at + 1])} << 16) |
           (uint32_t{static_cast<uint8_t>(png[at + 2])} << 8) |
           uint32_t{static_cast<uint8_t>(png[at + 3])};
  };
  return {u32(16), u32(20)};
}

class DataApiTest : public LibraryServeTest {
 protected:
  void WriteLibrary(db::RouteLibrary& library) override {
    route_ = library
                 .SaveRoute({.name = "line"},
                            TaughtMap({.seed = 1, .viewframes = 6}))
                 .value();
    // A route taught without odometry: no positions.
    engine::LtMap blind =
        engine::LtMap::Create(engine::LtMap::Options{}).value();
    for (int k = 0; k < 3; ++k) {
      ASSERT_TRUE(blind
                      .AddViewframe(
                          Concat({Tracked(90000, 8), Tracked(1 + k * 10, 60)}))
                      .has_value());
    }
    blind.FinishTeach();
    blind_ = library.SaveRoute({.name = "blind"}, blind).value();

    // A run in this build's format: a drive along +x from odometry (5, 5)
    // facing +y, so the plot has to rotate it onto the route.
    std::vector<server::runtime::TraceSample> rows;
    for (int i = 0; i < 10; ++i) {
      engine::RepeatTelemetry t;
      t.viewframe = i / 2;
      t.step = i / 2;
      t.matches = 50 + i;
      t.k = 3;
      t.n = 40;
      t.delta_t = 0.1 * i;
      t.has_direction = i % 2 == 0;
      t.homing_azimuth_rad = 0.25;
      t.command.linear_mps = 0.3;
      t.command.angular_radps = -0.1;
      rows.push_back(
          {{.t_s = 0.2 * i,
            .sim_time_s = 100.0 + 0.2 * i,
            .odometry = drivers::PlanarPose{5.0, 5.0 + 0.25 * i, 1.5707963},
            .truth = drivers::PlanarPose{0.25 * i, 0.0, 0.0}},
           t});
    }
    run_new_ =
        library
            .AddRunLog({.route_id = route_,
                        .version = 1,
                        .started_unix_ms = 1000,
                        .ended_unix_ms = 3000,
                        .outcome = "reached",
                        .trace = Bytes(server::runtime::EncodeTrace(rows))})
            .value();
    // A run stored before the columns had names: positional rows.
    run_old_ =
        library
            .AddRunLog(
                {.route_id = route_,
                 .version = 1,
                 .reverse = true,
                 .started_unix_ms = 4000,
                 .ended_unix_ms = 5000,
                 .outcome = "lost",
                 .trace = Bytes(
                     "[[0.0,5,40,0.3,0.0,1.0,2.0,0.5],[0.5,4,38,0.3,0.1]]")})
            .value();
    run_damaged_ = library
                       .AddRunLog({.route_id = route_,
                                   .version = 1,
                                   .started_unix_ms = 6000,
                                   .outcome = "aborted",
                                   .trace = Bytes("{\"format\": 99}")})
                       .value();
    run_other_ = library
                     .AddRunLog({.route_id = blind_,
                                 .version = 1,
                                 .started_unix_ms = 7000,
                                 .outcome = "reached"})
                     .value();
  }

  std::string TracePath(int64_t route, int64_t run,
                        const std::string& query = "") {
    return RoutePath(route, "/runs/" + std::to_string(run) + "/trace" + query);
  }

  int64_t route_ = 0, blind_ = 0;
  int64_t run_new_ = 0, run_old_ = 0, run_damaged_ = 0, run_other_ = 0;
};

TEST_F(DataApiTest, ATraceComesAsJsonWithEveryColumn) {
  const json trace =
      Valid(Send("GET", TracePath(route_, run_new_)), 200, "run-trace.json");
  EXPECT_EQ(trace["run_id"], run_new_);
  EXPECT_EQ(trace["outcome"], "reached");
  ASSERT_EQ(trace["samples"].size(), 10u);
  const json& s = trace["samples"][4];
  EXPECT_DOUBLE_EQ(s["t_s"].get<double>(), 0.8);
  EXPECT_DOUBLE_EQ(s["sim_time_s"].get<double>(), 100.8);
  EXPECT_EQ(s["mode"], "following");
  EXPECT_EQ(s["viewframe"], 2);
  EXPECT_EQ(s["matches"], 54);
  EXPECT_EQ(s["k"], 3);
  EXPECT_DOUBLE_EQ(s["delta_t"].get<double>(), 0.4);
  EXPECT_DOUBLE_EQ(s["homing_azimuth_rad"].get<double>(), 0.25);
  EXPECT_TRUE(
      trace["samples"][5]["homing_azimuth_rad"].is_null());  // no direction
  EXPECT_DOUBLE_EQ(s["odom_y_m"].get<double>(), 6.0);
  EXPECT_DOUBLE_EQ(s["truth_x_m"].get<double>(), 1.0);
  EXPECT_EQ(trace["columns"], json(server::runtime::TraceColumns()));
}

TEST_F(DataApiTest, ATraceComesAsCsvWithAHeaderRow) {
  const HttpResponse r =
      Send("GET", TracePath(route_, run_new_, "?format=csv"));
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.headers.at("content-type"), "text/csv; charset=utf-8");
  std::istringstream lines(r.body);
  std::string header, line;
  std::getline(lines, header);
  EXPECT_EQ(header.rfind("t_s,sim_time_s,mode,viewframe,", 0), 0u) << header;
  std::vector<std::string> rows;
  while (std::getline(lines, line)) rows.push_back(line);
  ASSERT_EQ(rows.size(), 10u);
  // Fields: t_s, sim_time_s, mode, viewframe, ... ; no direction: empty.
  EXPECT_EQ(rows[4].rfind("0.8,100.8,following,2,2,54,3,40,", 0), 0u)
      << rows[4];
  EXPECT_NE(rows[5].find(",,"), std::string::npos) << rows[5];
  const size_t columns =
      static_cast<size_t>(std::count(header.begin(), header.end(), ',')) + 1;
  EXPECT_EQ(columns, server::runtime::TraceColumns().size());
  for (const std::string& row : rows) {
    EXPECT_EQ(static_cast<size_t>(std::count(row.begin(), row.end(), ',')) + 1,
              columns)
        << row;
  }
}

TEST_F(DataApiTest, ATraceOfTheOlderFormatFillsWhatItHas) {
  const json trace =
      Valid(Send("GET", TracePath(route_, run_old_)), 200, "run-trace.json");
  ASSERT_EQ(trace["samples"].size(), 2u);
  EXPECT_TRUE(trace["reverse"].get<bool>());
  const json& first = trace["samples"][0];
  EXPECT_EQ(first["viewframe"], 5);
  EXPECT_EQ(first["matches"], 40);
  EXPECT_DOUBLE_EQ(first["odom_x_m"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(first["odom_yaw_rad"].get<double>(), 0.5);
  EXPECT_TRUE(first["mode"].is_null());
  EXPECT_TRUE(first["sim_time_s"].is_null());
  EXPECT_TRUE(
      trace["samples"][1]["odom_x_m"].is_null());  // logged without odometry
}

TEST_F(DataApiTest, BadTraceRequestsAreProblems) {
  ExpectProblem(Send("GET", TracePath(route_, run_new_, "?format=xml")), 400,
                "/format");
  ExpectProblem(Send("GET", TracePath(route_, 999)), 404);
  ExpectProblem(Send("GET", TracePath(route_, run_other_)),
                404);  // another route's run
  ExpectProblem(Send("GET", TracePath(999, run_new_)), 404);
  ExpectProblem(Send("GET", RoutePath(route_, "/runs/x/trace")), 404);
  ExpectProblem(Send("GET", TracePath(route_, run_damaged_)), 409, "",
                "failed-precondition");
  // A run without a trace (or still running) has no samples.
  EXPECT_TRUE(Valid(Send("GET", TracePath(blind_, run_other_)), 200,
                    "run-trace.json")["samples"]
                  .empty());
}

TEST_F(DataApiTest, GeometryHasEveryViewframePositionAndThePath) {
  const json g = Valid(Send("GET", RoutePath(route_, "/geometry")), 200,
                       "route-geometry.json");
  EXPECT_EQ(g["frame"], "route");
  EXPECT_EQ(g["viewframe_count"], 6);
  EXPECT_EQ(g["positioned_viewframes"], 6);
  ASSERT_EQ(g["path_m"].size(), 6u);
  EXPECT_DOUBLE_EQ(g["path_m"][5][0].get<double>(),
                   2.5);  // 0.5 m apart along x
  EXPECT_DOUBLE_EQ(g["viewframes"][3]["position_m"][0].get<double>(), 1.5);

  const HttpResponse geo =
      Send("GET", RoutePath(route_, "/geometry?format=geojson"));
  EXPECT_EQ(geo.headers.at("content-type"), "application/geo+json");
  const json fc = Valid(geo, 200, "route-geometry.geojson.json");
  ASSERT_EQ(fc["features"].size(), 7u);  // the path and 6 viewframes
  EXPECT_EQ(fc["features"][0]["geometry"]["type"], "LineString");
  EXPECT_EQ(fc["features"][0]["geometry"]["coordinates"], g["path_m"]);
  EXPECT_EQ(fc["features"][6]["properties"]["index"], 5);
  EXPECT_EQ(fc["properties"]["units"], "m");

  // Without odometry: no positions, no path, nothing to plot.
  const json blind = Valid(Send("GET", RoutePath(blind_, "/geometry")), 200,
                           "route-geometry.json");
  EXPECT_EQ(blind["positioned_viewframes"], 0);
  EXPECT_TRUE(blind["viewframes"][0]["position_m"].is_null());
  EXPECT_TRUE(blind["path_m"].empty());
  EXPECT_TRUE(Valid(Send("GET", RoutePath(blind_, "/geometry?format=geojson")),
                    200, "route-geometry.geojson.json")["features"]
                  .empty());
  ExpectProblem(Send("GET", RoutePath(blind_, "/plot.png")), 409, "",
                "no-geometry");

  ExpectProblem(Send("GET", RoutePath(route_, "/geometry?format=kml")), 400,
                "/format");
  ExpectProblem(Send("GET", RoutePath(route_, "/geometry?version=0")), 400,
                "/version");
  ExpectProblem(Send("GET", RoutePath(route_, "/geometry?version=2")), 404);
  // A positive version the library cannot hold names no version: 404, as on
  // the tree (library_api_test.cc); a number past 64 bits is no integer.
  ExpectProblem(Send("GET", RoutePath(route_, "/geometry?version=2147483648")),
                404);
  ExpectProblem(Send("GET", RoutePath(route_, "/plot.png?version=2147483648")),
                404);
  ExpectProblem(
      Send("GET", RoutePath(route_, "/geometry?version=99999999999999999999")),
      400, "/version");
  ExpectProblem(Send("GET", RoutePath(999, "/geometry")), 404);
}

TEST_F(DataApiTest, ThePlotIsAPngOfTheAskedSize) {
  const HttpResponse plot =
      Send("GET", RoutePath(route_, "/plot.png?width_px=640&height_px=480"));
  ASSERT_EQ(plot.status, 200) << plot.body;
  EXPECT_EQ(plot.headers.at("content-type"), "image/png");
  EXPECT_EQ(PngSize(plot.body), (std::pair<uint32_t, uint32_t>{640, 480}));
  // Runs drawn change the picture; none drawn is the taught route alone.
  const HttpResponse bare = Send(
      "GET", RoutePath(route_, "/plot.png?width_px=640&height_px=480&runs=0"));
  ASSERT_EQ(bare.status, 200);
  EXPECT_EQ(PngSize(bare.body), (std::pair<uint32_t, uint32_t>{640, 480}));
  EXPECT_NE(bare.body, plot.body);
  EXPECT_EQ(PngSize(Send("GET", RoutePath(route_, "/plot.png")).body),
            (std::pair<uint32_t, uint32_t>{1200, 900}));
  for (const char* bad :
       {"runs=21", "runs=-1", "width_px=100", "height_px=5000", "runs=x"}) {
    const std::string query(bad);
    std::string pointer = query.substr(0, query.find('='));
    pointer.insert(pointer.begin(), '/');
    ExpectProblem(Send("GET", RoutePath(route_, "/plot.png?" + query)), 400,
                  pointer);
  }
  ExpectProblem(Send("GET", RoutePath(999, "/plot.png")), 404);
}

}  // namespace
}  // namespace ltnav::test
