#include "server/api/router.h"

#include <gtest/gtest.h>

#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "db/database.h"
#include "engine/version.h"
#include "server/runtime/library_service.h"
#include "tests/support/temp_dir.h"

namespace ltnav::server::api {
namespace {

class RouterTest : public ::testing::Test {
 protected:
  RouterTest() : router_(clock_, web_.path()) {
    std::ofstream(web_.File("index.html")) << "<html>ltnav</html>";
    std::ofstream(web_.File("app.js")) << "export {};";
  }

  Response Get(const std::string& target, const std::string& method = "GET") {
    Request request;
    request.method = method;
    request.target = target;
    return router_.Handle(request);
  }

  test::TempDir web_;
  drivers::ManualClock clock_;
  Router router_;
};

TEST_F(RouterTest, HealthReportsVersionAndUptime) {
  clock_.Advance(std::chrono::milliseconds(1500));

  const Response r = Get("/api/v1/health");

  ASSERT_EQ(r.status, 200);
  const nlohmann::json body = nlohmann::json::parse(r.body);
  EXPECT_EQ(body["status"], "ok");
  EXPECT_EQ(body["version"], kVersion);
  EXPECT_DOUBLE_EQ(body["uptime_s"].get<double>(), 1.5);
}

TEST_F(RouterTest, HealthIgnoresQueryString) {
  EXPECT_EQ(Get("/api/v1/health?probe=1").status, 200);
}

TEST_F(RouterTest, UnknownApiPathIsProblem404) {
  const Response r = Get("/api/v1/nothing-here");

  EXPECT_EQ(r.status, 404);
  EXPECT_EQ(r.content_type, "application/problem+json");
  EXPECT_EQ(nlohmann::json::parse(r.body)["detail"],
            "no resource at /api/v1/nothing-here");
}

TEST_F(RouterTest, WrongMethodIs405WithAllow) {
  const Response r = Get("/api/v1/health", "DELETE");

  EXPECT_EQ(r.status, 405);
  ASSERT_EQ(r.headers.size(), 1u);
  EXPECT_EQ(r.headers[0].first, "Allow");
}

TEST_F(RouterTest, RootServesIndexHtml) {
  const Response r = Get("/");

  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.content_type, "text/html; charset=utf-8");
  EXPECT_EQ(r.body, "<html>ltnav</html>");
}

TEST_F(RouterTest, JavaScriptHasItsMimeType) {
  EXPECT_EQ(Get("/app.js").content_type, "text/javascript; charset=utf-8");
}

TEST_F(RouterTest, PathTraversalIsNotServed) {
  EXPECT_EQ(Get("/../../etc/passwd").status, 404);
  EXPECT_EQ(Get("/%2e%2e/etc/passwd").status, 404);
}

TEST_F(RouterTest, MissingFileIsProblem404) {
  const Response r = Get("/nope.html");

  EXPECT_EQ(r.status, 404);
  EXPECT_EQ(r.content_type, "application/problem+json");
}

// Health tells the truth: each reason from a real source (a base's link, a
// robot loop on a camera that stalls, a library opened read-only, the data
// folder's file system), its level, and the HTTP status it maps to.

// A base whose link the test sets (the hardware seam).
class LinkBase final : public drivers::RobotBase {
 public:
  engine::Status Send(const drivers::VelocityCommand&) override { return {}; }
  engine::Result<drivers::Odometry> ReadOdometry() override {
    return engine::Unavailable("none");
  }
  void EmergencyStop() override {}
  void ReleaseEmergencyStop() override {}
  drivers::BaseHealth health() const override {
    std::lock_guard lock(mu);
    return h;
  }
  mutable std::mutex mu;
  drivers::BaseHealth h;
};

// Never delivers a frame.
class StalledCamera final : public drivers::CameraSource {
 public:
  engine::Result<engine::Observation> Next(engine::Duration) override {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    return engine::Error{
        engine::ErrorCode::kDeadlineExceeded, "no frame within 0.5 s", {}};
  }
  double rate_hz() const override { return 5.0; }
};

nlohmann::json Reasons(const Response& r) {
  return nlohmann::json::parse(r.body)["reasons"];
}

bool HasReason(const Response& r, const std::string& code,
               const std::string& level) {
  for (const nlohmann::json& reason : Reasons(r)) {
    if (reason["code"] == code && reason["level"] == level) return true;
  }
  return false;
}

TEST_F(RouterTest, HealthIsOkWithNoReasonsAndNamesTheRobot) {
  LinkBase base;
  router_.set_health(
      {.robot_name = "pioneer-7", .base = &base, .data_dir = web_.path()});

  const Response r = Get("/api/v1/health");

  EXPECT_EQ(r.status, 200);
  const nlohmann::json body = nlohmann::json::parse(r.body);
  EXPECT_EQ(body["status"], "ok");
  EXPECT_TRUE(body["reasons"].empty()) << r.body;
  EXPECT_EQ(body["robot_name"], "pioneer-7");
  EXPECT_EQ(router_.robot_name(), "pioneer-7");
}

TEST_F(RouterTest, ABaseThatCannotDriveIsFailingWith503) {
  LinkBase base;
  router_.set_health({.base = &base});
  const std::pair<drivers::BaseHealth::Link, const char*> cases[] = {
      {drivers::BaseHealth::Link::kNeverConnected, "base_never_connected"},
      {drivers::BaseHealth::Link::kDisconnected, "base_disconnected"},
      {drivers::BaseHealth::Link::kUnresponsive, "base_unresponsive"}};
  for (const auto& [link, code] : cases) {
    {
      std::lock_guard lock(base.mu);
      base.h.link = link;
      base.h.last_error = "cannot open /dev/ttyS0";
    }

    const Response r = Get("/api/v1/health");

    EXPECT_EQ(r.status, 503) << code;
    EXPECT_EQ(nlohmann::json::parse(r.body)["status"], "failing");
    EXPECT_TRUE(HasReason(r, code, "failing")) << r.body;
    EXPECT_NE(r.body.find("cannot open /dev/ttyS0"), std::string::npos)
        << r.body;
  }
}

TEST_F(RouterTest, NoCameraFrameForTwoSecondsIsFailing) {
  drivers::ManualClock clock(engine::Timestamp(std::chrono::seconds(100)));
  StalledCamera camera;
  LinkBase base;
  runtime::TelemetryHub hub;
  runtime::RobotLoop loop(camera, base, hub, clock,
                          runtime::RobotLoop::Options{});
  Router router(clock, web_.path(), &loop);
  router.set_health({.base = &base});
  loop.Start();
  while (loop.status().last_iteration == engine::Timestamp{}) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  Request request;
  request.method = "GET";
  request.target = "/api/v1/health";
  clock.Advance(std::chrono::milliseconds(1900));
  const Response early = router.Handle(request);

  clock.Advance(std::chrono::milliseconds(200));  // 2.1 s without a frame
  const Response late = router.Handle(request);
  loop.Stop();

  EXPECT_EQ(early.status, 200) << early.body;
  EXPECT_TRUE(Reasons(early).empty()) << early.body;
  EXPECT_EQ(late.status, 503);
  EXPECT_TRUE(HasReason(late, "camera_no_frame", "failing")) << late.body;
  EXPECT_NE(late.body.find("no frame within 0.5 s"), std::string::npos)
      << late.body;
}

TEST_F(RouterTest, AReadOnlyOrFullLibraryIsDegradedWith200) {
  const std::string path = web_.File("ltnav.db");
  ASSERT_TRUE(db::Database::Open(path)
                  .has_value());  // created, then reopened read-only
  auto library = runtime::LibraryService::Open(
      path, [] { return int64_t{1000}; },
      /*read_only=*/true);
  ASSERT_TRUE(library.has_value()) << library.error().message;
  router_.set_health(
      {.library = library->get(),
       .data_dir = web_.path(),
       .min_free_bytes = UINT64_MAX});  // no disk has that much free

  const Response r = Get("/api/v1/health");

  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(nlohmann::json::parse(r.body)["status"], "degraded");
  EXPECT_TRUE(HasReason(r, "library_read_only", "degraded")) << r.body;
  EXPECT_TRUE(HasReason(r, "library_full", "degraded")) << r.body;
}

TEST(LibraryServiceHealth, AWriteRefusedAsReadOnlyIsRememberedForAWhile) {
  test::TempDir dir;
  const std::string path = dir.File("ltnav.db");
  ASSERT_TRUE(db::Database::Open(path).has_value());
  std::atomic<int64_t> now_ms{1000};
  auto library = runtime::LibraryService::Open(
      path, [&] { return now_ms.load(); }, true);
  ASSERT_TRUE(library.has_value());
  EXPECT_FALSE((*library)->storage_failure(60000).has_value());

  const auto created = (*library)->Run(
      [](db::RouteLibrary& lib) { return lib.CreateWorkspace("dock"); });

  ASSERT_FALSE(created.has_value());
  const auto failure = (*library)->storage_failure(60000);
  ASSERT_TRUE(failure.has_value());
  EXPECT_EQ(failure->kind, "read_only");
  now_ms += 60001;
  EXPECT_FALSE((*library)->storage_failure(60000).has_value());
}

}  // namespace
}  // namespace ltnav::server::api
