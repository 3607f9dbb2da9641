#pragma once

// The fixture of the API tests that start from a written route library
// (library_api_test.cc, data_api_test.cc): the test's WriteLibrary fills the
// data dir's ltnav.db through db::RouteLibrary (clock: 1.7e12 ms, one tick a
// call) before the real `ltnav serve` starts on it; the helpers send a
// request and check an answer against proto/schemas/.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "db/database.h"
#include "db/route_library.h"
#include "tests/support/json_schema.h"
#include "tests/support/serve_fixture.h"

namespace ltnav::test {

class LibraryServeTest : public ServeTest {
 protected:
  // Writes what the test starts from. ASSERT_* in it stops the test before
  // the server starts.
  virtual void WriteLibrary(db::RouteLibrary& library) = 0;

  void SetUp() override {
    std::filesystem::create_directories(dir_.File("data"));
    {
      auto db = db::Database::Open(dir_.File("data/ltnav.db"));
      ASSERT_TRUE(db.has_value()) << db.error().message;
      int64_t clock_ms = 1'700'000'000'000;
      db::RouteLibrary library(**db, [&clock_ms] { return ++clock_ms; });
      WriteLibrary(library);
      if (HasFatalFailure()) return;
    }
    ServeTest::SetUp();
  }

  HttpResponse Send(const std::string& method, const std::string& target,
                    const std::string& body = "",
                    const std::string& content_type = "") {
    std::optional<HttpResponse> r =
        HttpRequest(kHost, port_, method, target, body, content_type);
    EXPECT_TRUE(r.has_value()) << method << " " << target << ": no answer";
    return r.value_or(HttpResponse{});
  }

  // The JSON body of an answer of `status`, checked against `schema`.
  nlohmann::json Valid(const HttpResponse& r, int status,
                       const std::string& schema) {
    EXPECT_EQ(r.status, status) << r.body;
    nlohmann::json body = nlohmann::json::parse(r.body, nullptr, false);
    EXPECT_FALSE(body.is_discarded()) << r.body;
    EXPECT_THAT(ValidateAgainstSchema(body, LoadSchema(schema)),
                ::testing::IsEmpty())
        << schema << ": " << r.body;
    return body;
  }

  // A problem+json answer of `status`, naming `pointer` and of `type`
  // ("/problems/<type>") when they are given.
  void ExpectProblem(const HttpResponse& r, int status,
                     const std::string& pointer = "",
                     const std::string& type = "") {
    EXPECT_EQ(r.status, status) << r.body;
    EXPECT_EQ(
        r.headers.count("content-type") ? r.headers.at("content-type") : "",
        "application/problem+json");
    const nlohmann::json body = nlohmann::json::parse(r.body, nullptr, false);
    ASSERT_TRUE(body.is_object()) << r.body;
    EXPECT_THAT(ValidateAgainstSchema(body, LoadSchema("problem.json")),
                ::testing::IsEmpty())
        << r.body;
    EXPECT_EQ(body.value("status", 0), status);
    if (!pointer.empty()) {
      ASSERT_TRUE(body.contains("errors")) << r.body;
      EXPECT_EQ(body["errors"][0]["pointer"], "#" + pointer) << r.body;
    }
    if (!type.empty()) {
      EXPECT_EQ(body.value("type", ""), "/problems/" + type) << r.body;
    }
  }

  // "/api/v1/routes/<id><rest>".
  static std::string RoutePath(int64_t id, const std::string& rest = "") {
    return "/api/v1/routes/" + std::to_string(id) + rest;
  }
};

}  // namespace ltnav::test
