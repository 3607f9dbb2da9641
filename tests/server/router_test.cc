#include "server/api/router.h"

#include <fstream>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include "engine/version.h"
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

}  // namespace
}  // namespace ltnav::server::api
