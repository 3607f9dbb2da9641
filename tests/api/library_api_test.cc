// The library endpoints (proto/openapi.yaml, "Library") against the real
// `ltnav serve`: its data dir's ltnav.db is written with routes before the
// server starts. Every response is validated against proto/schemas/; a table
// of bad inputs checks status and problem body, with the server healthy
// after each. The 409s of routes in use are checked in-process (a route is
// only in use while a repeat runs, which this branch does not start).

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "db/route_library.h"
#include "server/api/library_handlers.h"
#include "server/api/route_table.h"
#include "server/runtime/library_service.h"
#include "tests/api/library_serve_fixture.h"
#include "tests/db/route_maps.h"
#include "tests/support/json_schema.h"

namespace ltnav::test {
namespace {

using nlohmann::json;
using ::testing::IsEmpty;

constexpr char kJson[] = "application/json";
constexpr char kOctets[] = "application/octet-stream";

class LibraryApiTest : public LibraryServeTest {
 protected:
  void WriteLibrary(db::RouteLibrary& library) override {
    dock_ = library.CreateWorkspace("dock").value();
    cell_ = library.CreateWorkspace("cell").value();
    bay_ = library.CreateWorkspace("bay").value();
    lonely_ = library.CreateWorkspace("lonely").value();
    route_a_ = library
                   .SaveRoute({.name = "dock to cell",
                               .from_workspace_id = dock_,
                               .to_workspace_id = cell_},
                              TaughtMap({.seed = 1, .viewframes = 24}))
                   .value();
    route_b_ = library
                   .SaveRoute({.name = "cell to bay",
                               .from_workspace_id = cell_,
                               .to_workspace_id = bay_},
                              TaughtMap({.seed = 2, .viewframes = 12}))
                   .value();
    ASSERT_TRUE(library
                    .AddRunLog({.route_id = route_a_,
                                .version = 1,
                                .reverse = true,
                                .trim_levels = 1,
                                .started_unix_ms = 1000,
                                .ended_unix_ms = 5000,
                                .outcome = "reached",
                                .metrics_json = R"({"path_error_m": 0.12})"})
                    .has_value());
  }

  json Routes() {
    return Valid(Send("GET", "/api/v1/routes"), 200, "routes.json");
  }

  int64_t dock_ = 0, cell_ = 0, bay_ = 0, lonely_ = 0;
  int64_t route_a_ = 0, route_b_ = 0;
};

TEST_F(LibraryApiTest, WorkspacesAreListedAndCreated) {
  const json listed =
      Valid(Send("GET", "/api/v1/workspaces"), 200, "workspaces.json");
  ASSERT_EQ(listed["workspaces"].size(), 4u);
  EXPECT_EQ(listed["workspaces"][0]["name"], "dock");

  const HttpResponse created =
      Send("POST", "/api/v1/workspaces", R"({"name": "charger"})", kJson);
  const json w = Valid(created, 201, "workspace.json");
  EXPECT_EQ(w["name"], "charger");
  EXPECT_EQ(created.headers.at("location"),
            "/api/v1/workspaces/" + std::to_string(w["id"].get<int64_t>()));
  EXPECT_EQ(Valid(Send("GET", "/api/v1/workspaces"), 200,
                  "workspaces.json")["workspaces"]
                .size(),
            5u);
  // The same name again is a conflict of its own type.
  const HttpResponse taken =
      Send("POST", "/api/v1/workspaces", R"({"name": "charger"})", kJson);
  ExpectProblem(taken, 409);
  EXPECT_EQ(json::parse(taken.body)["type"], "/problems/name-taken")
      << taken.body;
}

TEST_F(LibraryApiTest, RoutesAreListedWithStatisticsAndRenamed) {
  const json routes = Routes();
  ASSERT_EQ(routes["routes"].size(), 2u);
  const json& a = routes["routes"][0];
  EXPECT_EQ(a["id"], route_a_);
  EXPECT_EQ(a["name"], "dock to cell");
  EXPECT_EQ(a["from_workspace_id"], dock_);
  EXPECT_EQ(a["to_workspace_id"], cell_);
  EXPECT_EQ(a["current_version"], 1);
  EXPECT_TRUE(a["complete"].get<bool>());
  EXPECT_TRUE(a["in_use_by"].is_null());
  EXPECT_EQ(a["statistics"]["viewframes"], 24);
  EXPECT_NEAR(a["length_m"].get<double>(), 0.5 * 23, 1e-9);
  EXPECT_EQ(Valid(Send("GET", RoutePath(route_a_)), 200, "route.json"), a);

  const json renamed = Valid(
      Send("PATCH", RoutePath(route_a_), R"({"name": "dock → cell"})", kJson),
      200, "route.json");

  EXPECT_EQ(renamed["name"], "dock → cell");
  EXPECT_EQ(Valid(Send("GET", RoutePath(route_a_)), 200, "route.json")["name"],
            "dock → cell");
}

TEST_F(LibraryApiTest, TreeHasEverythingToDrawFigure2) {
  const json route = Valid(Send("GET", RoutePath(route_a_)), 200, "route.json");

  const json tree =
      Valid(Send("GET", RoutePath(route_a_, "/tree")), 200, "route-tree.json");

  const json& stats = route["statistics"];
  EXPECT_EQ(tree["height"], stats["height"]);
  ASSERT_EQ(tree["nodes"].size(), stats["nodes"].get<std::size_t>());
  ASSERT_EQ(tree["viewframes"].size(), stats["viewframes"].get<std::size_t>());
  ASSERT_EQ(tree["levels"].size(), stats["height"].get<std::size_t>());
  EXPECT_GE(tree["height"].get<int>(), 3);  // a real tree, not a list
  EXPECT_TRUE(tree["nodes"][0]["parent"].is_null());
  int64_t landmarks = 0;
  for (const json& n : tree["nodes"]) {
    landmarks += n["landmarks"].get<int64_t>();
    if (n["id"] == 0) continue;
    const int parent = n["parent"].get<int>();
    ASSERT_LT(parent, n["id"].get<int>());
    EXPECT_EQ(n["depth"], tree["nodes"][parent]["depth"].get<int>() + 1);
  }
  EXPECT_EQ(landmarks, stats["landmarks"].get<int64_t>());
  int64_t level_landmarks = 0;
  for (const json& l : tree["levels"])
    level_landmarks += l["landmarks"].get<int64_t>();
  EXPECT_EQ(level_landmarks, landmarks);
  for (const json& v : tree["viewframes"]) {
    const json& branch = v["branch"];
    ASSERT_FALSE(branch.empty());
    EXPECT_EQ(branch.front(), 0);
    EXPECT_EQ(branch.back(), v["node"]);
    int64_t sum = 0;
    for (const json& n : branch)
      sum += tree["nodes"][n.get<int>()]["landmarks"].get<int64_t>();
    EXPECT_EQ(sum, v["landmarks"].get<int64_t>()) << v.dump();
    ASSERT_EQ(v["position_m"].size(), 3u);
    EXPECT_NEAR(v["position_m"][0].get<double>(), 0.5 * v["index"].get<int>(),
                1e-9);
  }
}

TEST_F(LibraryApiTest, PruneDryRunThenRealThenRestore) {
  const json route = Valid(Send("GET", RoutePath(route_a_)), 200, "route.json");
  const int height = route["statistics"]["height"].get<int>();

  const json table = Valid(Send("POST", RoutePath(route_a_, "/prune"),
                                R"({"dry_run": true})", kJson),
                           200, "prune-preview.json");
  const json one = Valid(Send("POST", RoutePath(route_a_, "/prune"),
                              R"({"dry_run": true, "levels": 1})", kJson),
                         200, "prune-preview.json");
  const json budget = Valid(
      Send("POST", RoutePath(route_a_, "/prune"),
           json{{"dry_run", true},
                {"budget_bytes", table["rows"][1]["bytes"].get<int64_t>()}}
               .dump(),
           kJson),
      200, "prune-preview.json");

  EXPECT_EQ(table["homing_min_landmarks"],
            route["parameters"]["min_homing_landmarks"]);
  ASSERT_EQ(table["rows"].size(), static_cast<std::size_t>(height));
  EXPECT_EQ(table["rows"][0]["trim"], 0);
  EXPECT_DOUBLE_EQ(table["rows"][0]["memory_pct"].get<double>(), 100.0);
  EXPECT_EQ(table["rows"][0]["merged_viewframes"], 0);
  EXPECT_EQ(table["rows"][0]["bytes"], route["statistics"]["bytes"]);
  for (std::size_t i = 1; i < table["rows"].size(); ++i) {
    EXPECT_LT(table["rows"][i]["bytes"].get<int64_t>(),
              table["rows"][i - 1]["bytes"].get<int64_t>());
    EXPECT_EQ(table["rows"][i]["homing_ok"].get<bool>(),
              table["rows"][i]["min_viewframe_landmarks"].get<int64_t>() >=
                  table["homing_min_landmarks"].get<int64_t>());
    EXPECT_GE(table["rows"][i]["predicted_success"].get<double>(), 0.0);
    EXPECT_LE(table["rows"][i]["predicted_success"].get<double>(), 1.0);
    EXPECT_EQ(table["rows"][i]["followable"].get<bool>(),
              table["rows"][i]["predicted_success"].get<double>() >= 0.9);
  }
  ASSERT_EQ(one["rows"].size(), 1u);
  EXPECT_EQ(one["rows"][0], table["rows"][1]);
  ASSERT_EQ(budget["rows"].size(), 1u);
  EXPECT_LE(budget["rows"][0]["bytes"].get<int64_t>(),
            table["rows"][1]["bytes"].get<int64_t>());
  // A dry run stores nothing.
  EXPECT_EQ(Valid(Send("GET", RoutePath(route_a_, "/versions")), 200,
                  "route-versions.json")["versions"]
                .size(),
            1u);

  const HttpResponse stored =
      Send("POST", RoutePath(route_a_, "/prune"), R"({"levels": 1})", kJson);
  const json pruned = Valid(stored, 201, "prune-result.json");
  EXPECT_EQ(stored.headers.at("location"), RoutePath(route_a_, "/versions/2"));
  EXPECT_EQ(stored.headers.at("etag"), "\"2\"");
  const json version2 = Valid(Send("GET", stored.headers.at("location")), 200,
                              "route-version.json");
  EXPECT_EQ(version2["version"], 2);
  EXPECT_TRUE(version2["current"].get<bool>());

  EXPECT_EQ(pruned["version"], 2);
  EXPECT_EQ(pruned["route"]["current_version"], 2);
  EXPECT_EQ(pruned["route"]["statistics"]["bytes"], table["rows"][1]["bytes"]);
  EXPECT_EQ(pruned["route"]["statistics"]["viewframes"],
            table["rows"][1]["viewframes"]);
  const json versions = Valid(Send("GET", RoutePath(route_a_, "/versions")),
                              200, "route-versions.json");
  ASSERT_EQ(versions["versions"].size(), 2u);
  EXPECT_EQ(versions["versions"][1]["origin"], "prune levels=1");
  EXPECT_TRUE(versions["versions"][1]["current"].get<bool>());
  EXPECT_EQ(Valid(Send("GET", RoutePath(route_a_, "/tree?version=1")), 200,
                  "route-tree.json")["height"],
            height);
  EXPECT_EQ(Valid(Send("GET", RoutePath(route_a_, "/tree")), 200,
                  "route-tree.json")["height"],
            height - 1);

  const json restored =
      Valid(Send("POST", RoutePath(route_a_, "/versions/1/restore")), 200,
            "route.json");

  EXPECT_EQ(restored["current_version"], 1);
  EXPECT_EQ(restored["statistics"], route["statistics"]);
}

TEST_F(LibraryApiTest, PruneByValueIsPreviewedThenStoredAsAVersion) {
  const json route = Valid(Send("GET", RoutePath(route_a_)), 200, "route.json");
  const int64_t full = route["statistics"]["bytes"].get<int64_t>();
  const int64_t budget = full * 6 / 10;
  const std::string body =
      json{{"budget_bytes", budget}, {"method", "value"}}.dump();
  const json preview = Valid(
      Send(
          "POST", RoutePath(route_a_, "/prune"),
          json{{"budget_bytes", budget}, {"method", "value"}, {"dry_run", true}}
              .dump(),
          kJson),
      200, "prune-preview.json");
  const json by_levels = Valid(
      Send("POST", RoutePath(route_a_, "/prune"),
           json{{"budget_bytes", budget}, {"dry_run", true}}.dump(), kJson),
      200, "prune-preview.json");
  ASSERT_EQ(preview["rows"].size(), 1u);
  EXPECT_LE(preview["rows"][0]["bytes"].get<int64_t>(), budget);
  // Value pruning fills the budget closer than whole levels, and keeps at
  // least as many viewframes.
  EXPECT_GE(preview["rows"][0]["bytes"].get<int64_t>(),
            by_levels["rows"][0]["bytes"].get<int64_t>());
  EXPECT_GE(preview["rows"][0]["viewframes"].get<int64_t>(),
            by_levels["rows"][0]["viewframes"].get<int64_t>());

  const HttpResponse stored =
      Send("POST", RoutePath(route_a_, "/prune"), body, kJson);
  const json pruned = Valid(stored, 201, "prune-result.json");
  EXPECT_EQ(stored.headers.at("location"), RoutePath(route_a_, "/versions/2"));
  EXPECT_EQ(stored.headers.at("etag"), "\"2\"");
  EXPECT_EQ(pruned["route"]["statistics"]["bytes"],
            preview["rows"][0]["bytes"]);
  EXPECT_EQ(pruned["route"]["statistics"]["viewframes"],
            preview["rows"][0]["viewframes"]);
  const json versions = Valid(Send("GET", RoutePath(route_a_, "/versions")),
                              200, "route-versions.json");
  ASSERT_EQ(versions["versions"].size(), 2u);
  EXPECT_EQ(versions["versions"][1]["origin"],
            "prune value budget_bytes=" + std::to_string(budget));
  // The stored version reads back as that map, and undoes like any other.
  EXPECT_EQ(Valid(Send("GET", RoutePath(route_a_)), 200,
                  "route.json")["statistics"]["bytes"],
            preview["rows"][0]["bytes"]);
  const json restored =
      Valid(Send("POST", RoutePath(route_a_, "/versions/1/restore")), 200,
            "route.json");
  EXPECT_EQ(restored["statistics"], route["statistics"]);

  // method value needs a budget; an unknown method is named.
  ExpectProblem(Send("POST", RoutePath(route_a_, "/prune"),
                     R"({"levels": 1, "method": "value"})", kJson),
                400, "/method");
  ExpectProblem(Send("POST", RoutePath(route_a_, "/prune"),
                     R"({"budget_bytes": 100000, "method": "leaves"})", kJson),
                400, "/method");
  ExpectProblem(Send("POST", RoutePath(route_a_, "/prune"),
                     R"({"budget_bytes": 10, "method": "value"})", kJson),
                400, "/budget_bytes");
}

// Two operators: the one who previewed an older version is refused (412)
// and nothing changes; If-Match naming the current version, or none, passes.
TEST_F(LibraryApiTest, IfMatchRefusesChangesToAVersionSomeoneElseChanged) {
  const HttpResponse got = Send("GET", RoutePath(route_a_));
  Valid(got, 200, "route.json");
  ASSERT_EQ(got.headers.at("etag"), "\"1\"");
  auto send_if = [&](const std::string& method, const std::string& suffix,
                     const std::string& body, const std::string& tag) {
    std::vector<std::string> headers = {
        "Connection: close", "If-Match: " + tag,
        "Content-Length: " + std::to_string(body.size())};
    if (!body.empty()) headers.push_back(std::string("Content-Type: ") + kJson);
    std::optional<HttpResponse> r = ParseHttpResponse(
        RawExchange(kHost, port_,
                    FormatHttpRequest(method, RoutePath(route_a_, suffix),
                                      kHost, headers, body),
                    std::chrono::seconds(10)));
    EXPECT_TRUE(r.has_value());
    return r.value_or(HttpResponse{});
  };
  auto expect_stale = [&](const HttpResponse& r) {
    ExpectProblem(r, 412);
    EXPECT_EQ(json::parse(r.body)["type"], "/problems/precondition-failed")
        << r.body;
  };
  // Operator A prunes, matching the version both saw.
  const HttpResponse a = send_if("POST", "/prune", R"({"levels": 1})", "\"1\"");
  Valid(a, 201, "prune-result.json");
  EXPECT_EQ(a.headers.at("etag"), "\"2\"");
  // Operator B, still at version 1: every change is refused.
  expect_stale(send_if("POST", "/prune", R"({"levels": 1})", "\"1\""));
  expect_stale(
      send_if("POST", "/prune", R"({"levels": 1, "dry_run": true})", "\"1\""));
  expect_stale(send_if("PATCH", "", R"({"name": "b's name"})", "\"1\""));
  expect_stale(send_if("POST", "/versions/1/restore", "", "\"1\""));
  expect_stale(send_if("DELETE", "", "", "\"1\""));
  expect_stale(send_if("DELETE", "", "", "W/\"2\""));  // weak tags never match
  const json after = Valid(Send("GET", RoutePath(route_a_)), 200, "route.json");
  EXPECT_EQ(after["current_version"], 2);
  EXPECT_EQ(after["name"], "dock to cell");
  // The current tag (in a list, or "*") passes.
  const HttpResponse renamed =
      send_if("PATCH", "", R"({"name": "b's name"})", "\"7\", \"2\"");
  EXPECT_EQ(Valid(renamed, 200, "route.json")["name"], "b's name");
  EXPECT_EQ(renamed.headers.at("etag"), "\"2\"");  // a rename keeps the version
  const HttpResponse restored = send_if("POST", "/versions/1/restore", "", "*");
  EXPECT_EQ(Valid(restored, 200, "route.json")["current_version"], 1);
  EXPECT_EQ(restored.headers.at("etag"), "\"1\"");
  EXPECT_EQ(send_if("DELETE", "", "", "\"1\"").status, 204);
}

TEST_F(LibraryApiTest, ListsComeInPagesWithANextLink) {
  const HttpResponse first = Send("GET", "/api/v1/routes?limit=1");
  const json page1 = Valid(first, 200, "routes.json");
  ASSERT_EQ(page1["routes"].size(), 1u);
  EXPECT_EQ(page1["routes"][0]["id"], route_a_);
  ASSERT_TRUE(page1["next"].is_string()) << page1.dump();
  EXPECT_EQ(first.headers.at("link"),
            "<" + page1["next"].get<std::string>() + ">; rel=\"next\"");
  // A route added between the pages comes last, never twice.
  const HttpResponse third =
      Send("POST", "/api/v1/routes/import",
           Send("GET", RoutePath(route_b_, "/export")).body, kOctets);
  ASSERT_EQ(third.status, 201) << third.body;
  const json page2 =
      Valid(Send("GET", page1["next"].get<std::string>()), 200, "routes.json");
  ASSERT_EQ(page2["routes"].size(), 1u);
  EXPECT_EQ(page2["routes"][0]["id"], route_b_);
  const json page3 =
      Valid(Send("GET", page2["next"].get<std::string>()), 200, "routes.json");
  ASSERT_EQ(page3["routes"].size(), 1u);
  EXPECT_TRUE(page3["next"].is_null());
  EXPECT_EQ(
      Valid(Send("GET", "/api/v1/routes"), 200, "routes.json")["routes"].size(),
      3u);

  const json runs = Valid(Send("GET", RoutePath(route_a_, "/runs?limit=1")),
                          200, "route-runs.json");
  EXPECT_EQ(runs["runs"].size(), 1u);
  EXPECT_TRUE(runs["next"].is_null());  // one run: one page
  for (const char* bad : {"limit=0", "limit=1001", "limit=x", "limit=-1"}) {
    ExpectProblem(Send("GET", std::string("/api/v1/routes?") + bad), 400,
                  "/limit");
    ExpectProblem(Send("GET", RoutePath(route_a_, std::string("/runs?") + bad)),
                  400, "/limit");
  }
  ExpectProblem(Send("GET", "/api/v1/routes?cursor=after-x"), 400, "/cursor");
}

TEST_F(LibraryApiTest, RunsAreListed) {
  const json runs =
      Valid(Send("GET", RoutePath(route_a_, "/runs")), 200, "route-runs.json");
  ASSERT_EQ(runs["runs"].size(), 1u);
  EXPECT_EQ(runs["runs"][0]["outcome"], "reached");
  EXPECT_TRUE(runs["runs"][0]["reverse"].get<bool>());
  EXPECT_EQ(runs["runs"][0]["metrics"]["path_error_m"], 0.12);
  EXPECT_TRUE(Valid(Send("GET", RoutePath(route_b_, "/runs")), 200,
                    "route-runs.json")["runs"]
                  .empty());
}

TEST_F(LibraryApiTest, ExportedFileImportsAsAnEqualRoute) {
  const HttpResponse exported = Send("GET", RoutePath(route_b_, "/export"));
  ASSERT_EQ(exported.status, 200);
  EXPECT_EQ(exported.headers.at("content-type"), kOctets);
  EXPECT_THAT(exported.headers.at("content-disposition"),
              ::testing::StartsWith("attachment; filename="));
  ASSERT_GT(exported.body.size(), 1000u);

  const HttpResponse imported =
      Send("POST",
           "/api/v1/routes/import?from_workspace_id=" + std::to_string(bay_) +
               "&to_workspace_id=" + std::to_string(lonely_),
           exported.body, kOctets);

  const json route = Valid(imported, 201, "route.json");
  const json original =
      Valid(Send("GET", RoutePath(route_b_)), 200, "route.json");
  EXPECT_EQ(route["name"], "cell to bay");
  EXPECT_EQ(route["from_workspace_id"], bay_);
  EXPECT_EQ(route["to_workspace_id"], lonely_);
  EXPECT_EQ(route["statistics"], original["statistics"]);
  EXPECT_EQ(route["length_m"], original["length_m"]);
  EXPECT_EQ(imported.headers.at("location"),
            RoutePath(route["id"].get<int64_t>()));
  // The copy's file is the original's (same map, name, length).
  const HttpResponse again =
      Send("GET", RoutePath(route["id"].get<int64_t>(), "/export"));
  EXPECT_EQ(again.body.size(), exported.body.size());
}

TEST_F(LibraryApiTest, CorruptTruncatedOrForeignImportsStoreNothing) {
  const std::string file = Send("GET", RoutePath(route_b_, "/export")).body;
  std::string flipped = file;
  flipped[flipped.size() / 2] =
      static_cast<char>(flipped[flipped.size() / 2] ^ 0x40);
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"flipped byte", flipped},
      {"truncated", file.substr(0, file.size() - 9)},
      {"header only", file.substr(0, 20)},
      {"foreign",
       "{\"not\": \"a route file\"} padded to look long enough....."},
      {"empty", ""},
  };
  for (const auto& [what, body] : bad) {
    SCOPED_TRACE(what);
    ExpectProblem(Send("POST", "/api/v1/routes/import", body, kOctets), 400,
                  "/file");
  }
  // A good file naming a workspace that does not exist: refused too.
  ExpectProblem(Send("POST", "/api/v1/routes/import?from_workspace_id=999",
                     file, kOctets),
                400, "/from_workspace_id");
  EXPECT_EQ(Routes()["routes"].size(), 2u);
}

TEST_F(LibraryApiTest, PlanChainsRoutesForwardsAndReversed) {
  const json forward = Valid(
      Send("GET", "/api/v1/plan?from_workspace_id=" + std::to_string(dock_) +
                      "&to_workspace_id=" + std::to_string(bay_)),
      200, "plan.json");
  const json back = Valid(
      Send("GET", "/api/v1/plan?from_workspace_id=" + std::to_string(bay_) +
                      "&to_workspace_id=" + std::to_string(dock_) +
                      "&by=viewframes"),
      200, "plan.json");

  ASSERT_EQ(forward["legs"].size(), 2u);
  EXPECT_EQ(forward["legs"][0]["route_id"], route_a_);
  EXPECT_FALSE(forward["legs"][0]["reverse"].get<bool>());
  EXPECT_EQ(forward["legs"][1]["route_id"], route_b_);
  EXPECT_NEAR(forward["length_m"].get<double>(), 0.5 * 23 + 0.5 * 11, 1e-9);
  EXPECT_EQ(forward["viewframes"], 36);
  ASSERT_EQ(back["legs"].size(), 2u);
  EXPECT_EQ(back["legs"][0]["route_id"], route_b_);
  EXPECT_TRUE(back["legs"][0]["reverse"].get<bool>());
  EXPECT_TRUE(back["legs"][1]["reverse"].get<bool>());
  // No route reaches "lonely": a clear 404, not an empty plan.
  ExpectProblem(
      Send("GET", "/api/v1/plan?from_workspace_id=" + std::to_string(dock_) +
                      "&to_workspace_id=" + std::to_string(lonely_)),
      404);
}

TEST_F(LibraryApiTest, DeleteRemovesTheRoute) {
  const HttpResponse deleted = Send("DELETE", RoutePath(route_b_));

  EXPECT_EQ(deleted.status, 204);
  EXPECT_TRUE(deleted.body.empty());
  ExpectProblem(Send("GET", RoutePath(route_b_)), 404);
  ExpectProblem(Send("DELETE", RoutePath(route_b_)), 404);
  EXPECT_EQ(Routes()["routes"].size(), 1u);
}

struct BadInput {
  std::string method;
  std::string target;  // "{a}" stands for route a's id
  std::string body;
  std::string content_type;
  int status;
  std::string pointer;  // "" when the problem names no field
};

TEST_F(LibraryApiTest, BadInputsGetAProblemAndChangeNothing) {
  const std::string big(2 << 20, 'x');  // above the 1 MiB default body limit
  const std::vector<BadInput> table = {
      {"POST", "/api/v1/workspaces", "{", kJson, 400, ""},
      {"POST", "/api/v1/workspaces", R"({"name": 5})", kJson, 400, "/name"},
      {"POST", "/api/v1/workspaces", R"({"name": ""})", kJson, 400, "/name"},
      {"POST", "/api/v1/workspaces", "{}", kJson, 400, "/name"},
      {"POST", "/api/v1/workspaces", R"({"name": "x", "colour": 1})", kJson,
       400, "/colour"},
      {"POST", "/api/v1/workspaces",
       std::string(R"({"name": ")").append(300, 'n').append(R"("})"), kJson,
       400, "/name"},
      {"POST", "/api/v1/workspaces", R"({"name": "x"})", "text/plain", 415, ""},
      {"POST", "/api/v1/workspaces", "", kJson, 400, ""},
      {"PATCH", "/api/v1/routes/{a}", R"({"name": "x"})", "", 415, ""},
      {"POST", "/api/v1/workspaces", "[1, 2]", kJson, 400, ""},
      {"PATCH", "/api/v1/routes/{a}", R"({"name": null})", kJson, 400, "/name"},
      {"PATCH", "/api/v1/routes/{a}", R"({"name": ["x"]})", kJson, 400,
       "/name"},
      {"PATCH", "/api/v1/routes/999999", R"({"name": "x"})", kJson, 404, ""},
      {"GET", "/api/v1/routes/abc", "", "", 404, ""},
      {"GET", "/api/v1/routes/0", "", "", 404, ""},
      {"GET", "/api/v1/routes/-1/tree", "", "", 404, ""},
      {"GET", "/api/v1/routes/99999999999999999999", "", "", 404, ""},
      {"GET", "/api/v1/routes/{a}/tree?version=99", "", "", 404, ""},
      {"GET", "/api/v1/routes/{a}/tree?version=x", "", "", 400, "/version"},
      {"GET", "/api/v1/routes/{a}/tree?version=0", "", "", 400, "/version"},
      // Positive but past the library's int: no such version, as on geometry.
      {"GET", "/api/v1/routes/{a}/tree?version=2147483648", "", "", 404, ""},
      {"GET", "/api/v1/routes/{a}/tree?version=99999999999999999999", "", "",
       400, "/version"},
      {"GET", "/api/v1/routes/999/versions", "", "", 404, ""},
      {"GET", "/api/v1/routes/999/runs", "", "", 404, ""},
      {"GET", "/api/v1/routes/999/export", "", "", 404, ""},
      {"POST", "/api/v1/routes/{a}/prune", R"({"levels": -1})", kJson, 400,
       "/levels"},
      {"POST", "/api/v1/routes/{a}/prune", R"({"levels": 1.5})", kJson, 400,
       "/levels"},
      {"POST", "/api/v1/routes/{a}/prune", R"({"levels": "1"})", kJson, 400,
       "/levels"},
      {"POST", "/api/v1/routes/{a}/prune", R"({"levels": true})", kJson, 400,
       "/levels"},
      {"POST", "/api/v1/routes/{a}/prune", R"({"levels": 999})", kJson, 400,
       "/levels"},
      {"POST", "/api/v1/routes/{a}/prune", R"({"levels": 1e300})", kJson, 400,
       "/levels"},
      {"POST", "/api/v1/routes/{a}/prune", R"({"levels": NaN})", kJson, 400,
       ""},
      {"POST", "/api/v1/routes/{a}/prune", R"({"budget_bytes": 10})", kJson,
       400, "/budget_bytes"},
      {"POST", "/api/v1/routes/{a}/prune", R"({"budget_bytes": -5})", kJson,
       400, "/budget_bytes"},
      {"POST", "/api/v1/routes/{a}/prune",
       R"({"levels": 1, "budget_bytes": 100000})", kJson, 400, "/budget_bytes"},
      {"POST", "/api/v1/routes/{a}/prune", "{}", kJson, 400, "/levels"},
      {"POST", "/api/v1/routes/{a}/prune", R"({"levels": 0})", kJson, 400,
       "/levels"},
      {"POST", "/api/v1/routes/{a}/prune", R"({"dry_run": "yes"})", kJson, 400,
       "/dry_run"},
      {"POST", "/api/v1/routes/{a}/prune", R"({"trim": 1})", kJson, 400,
       "/trim"},
      {"POST", "/api/v1/routes/999/prune", R"({"levels": 1})", kJson, 404, ""},
      {"POST", "/api/v1/routes/{a}/versions/99/restore", "", "", 404, ""},
      {"POST", "/api/v1/routes/{a}/versions/0/restore", "", "", 404, ""},
      {"POST", "/api/v1/routes/{a}/versions/x/restore", "", "", 404, ""},
      {"POST", "/api/v1/routes/999/versions/1/restore", "", "", 404, ""},
      {"GET", "/api/v1/plan", "", "", 400, "/from_workspace_id"},
      {"GET", "/api/v1/plan?from_workspace_id=1", "", "", 400,
       "/to_workspace_id"},
      {"GET", "/api/v1/plan?from_workspace_id=abc&to_workspace_id=2", "", "",
       400, "/from_workspace_id"},
      {"GET", "/api/v1/plan?from_workspace_id=1&to_workspace_id=1", "", "", 400,
       "/to_workspace_id"},
      {"GET", "/api/v1/plan?from_workspace_id=1&to_workspace_id=3&by=fast", "",
       "", 400, "/by"},
      {"GET", "/api/v1/plan?from_workspace_id=1&to_workspace_id=999", "", "",
       404, ""},
      {"POST", "/api/v1/routes/import", R"({"name": "x"})", kJson, 415, ""},
      {"POST", "/api/v1/routes/import?to_workspace_id=-3", "xx", kOctets, 400,
       "/to_workspace_id"},
      {"POST", "/api/v1/routes/import", big, kOctets, 413, ""},
      {"POST", "/api/v1/workspaces", big, kJson, 413, ""},
      {"DELETE", "/api/v1/workspaces", "", "", 405, ""},
      {"PUT", "/api/v1/routes/{a}", R"({"name": "x"})", kJson, 405, ""},
      {"POST", "/api/v1/routes", "{}", kJson, 405, ""},
      {"POST", "/api/v1/routes/{a}/export", "", "", 405, ""},
      {"GET", "/api/v1/routes/{a}/prune", "", "", 405, ""},
      {"DELETE", "/api/v1/plan", "", "", 405, ""},
  };
  const json before = Routes();
  const json workspaces_before =
      Valid(Send("GET", "/api/v1/workspaces"), 200, "workspaces.json");
  for (const BadInput& bad : table) {
    std::string target = bad.target;
    if (const auto at = target.find("{a}"); at != std::string::npos) {
      target.replace(at, 3, std::to_string(route_a_));
    }
    SCOPED_TRACE(bad.method + " " + target + " " + bad.body.substr(0, 60));
    ExpectProblem(Send(bad.method, target, bad.body, bad.content_type),
                  bad.status, bad.pointer);
    const HttpResponse health = Send("GET", "/api/v1/health");
    ASSERT_EQ(health.status, 200) << "server unhealthy after the request";
  }
  EXPECT_EQ(Routes(), before);
  EXPECT_EQ(Valid(Send("GET", "/api/v1/workspaces"), 200, "workspaces.json"),
            workspaces_before);
}

// Every integer in a query is refused in the words of a body field, with
// its own range.
TEST_F(LibraryApiTest, QueryIntegersAreRefusedInOneWording) {
  const std::string max = std::to_string(std::numeric_limits<int64_t>::max());
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"/api/v1/plan?from_workspace_id=abc&to_workspace_id=2",
       "must be an integer in [1, " + max + "], got 'abc'"},
      {RoutePath(route_a_, "/tree?version=0"),
       "must be an integer in [1, " + max + "], got '0'"},
      {RoutePath(route_a_, "/geometry?version=1.0"),
       "must be an integer in [1, " + max + "], got '1.0'"},
      {"/api/v1/routes?limit=5000",
       "must be an integer in [1, 1000], got '5000'"},
      {RoutePath(route_a_, "/plot.png?runs=-1"),
       "must be an integer in [0, 20], got '-1'"},
  };
  for (const auto& [target, detail] : cases) {
    SCOPED_TRACE(target);
    const HttpResponse r = Send("GET", target);
    ExpectProblem(r, 400);
    const json body = json::parse(r.body, nullptr, false);
    ASSERT_TRUE(body.contains("errors")) << r.body;
    EXPECT_EQ(body["errors"][0].value("detail", ""), detail) << r.body;
  }
}

// --- Routes in use: 409 (in-process, the real handlers and library) --------

TEST(LibraryRoutesInUse, PruneRestoreAndDeleteOfARouteInUseAre409) {
  TempDir dir;
  auto service = server::runtime::LibraryService::Open(
      dir.File("ltnav.db"), [] { return int64_t{1}; });
  ASSERT_TRUE(service.has_value()) << service.error().message;
  const int64_t id = (*service)->Run([](db::RouteLibrary& l) {
    return l.SaveRoute({.name = "r"}, TaughtMap({.seed = 3})).value();
  });
  server::api::RouteTable routes;
  server::api::AddLibraryRoutes(routes, **service);
  auto call = [&](const std::string& method, const std::string& target,
                  const std::string& body = "") {
    server::api::Request request;
    request.method = method;
    request.target = target;
    request.body = body;
    request.content_type = body.empty() ? "" : kJson;
    return routes.Dispatch(request).value();
  };
  const std::string path = "/api/v1/routes/" + std::to_string(id);
  server::runtime::RouteUse use(**service, id, "repeat");

  const auto got = call("GET", path);
  const auto prune = call("POST", path + "/prune", R"({"levels": 1})");
  const auto preview = call("POST", path + "/prune", R"({"dry_run": true})");
  const auto restore = call("POST", path + "/versions/1/restore");
  const auto deleted = call("DELETE", path);
  const auto renamed = call("PATCH", path, R"({"name": "still usable"})");

  EXPECT_EQ(got.status, 200);
  EXPECT_EQ(json::parse(got.body)["in_use_by"], "repeat");
  EXPECT_THAT(
      ValidateAgainstSchema(json::parse(got.body), LoadSchema("route.json")),
      IsEmpty());
  for (const auto* r : {&prune, &restore, &deleted}) {
    EXPECT_EQ(r->status, 409) << r->body;
    EXPECT_EQ(r->content_type, "application/problem+json");
    EXPECT_NE(r->body.find("repeat"), std::string::npos) << r->body;
    EXPECT_EQ(json::parse(r->body)["type"], "/problems/route-in-use")
        << r->body;
    EXPECT_THAT(
        ValidateAgainstSchema(json::parse(r->body), LoadSchema("problem.json")),
        IsEmpty());
  }
  EXPECT_EQ(preview.status, 200) << preview.body;  // a preview changes nothing
  EXPECT_EQ(renamed.status, 200) << renamed.body;
  EXPECT_EQ((*service)->Run([&](db::RouteLibrary& l) {
    return l.ListVersions(id)->size();
  }),
            1u);
}

}  // namespace
}  // namespace ltnav::test
