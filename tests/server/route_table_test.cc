#include "server/api/route_table.h"

#include <gtest/gtest.h>

#include <string>
#include <utility>
#include <vector>

namespace ltnav::server::api {
namespace {

Request Make(const std::string& method, const std::string& target) {
  Request r;
  r.method = method;
  r.target = target;
  return r;
}

Handler Echo(const std::string& tag) {
  return [tag](const Request&, const PathParams& p) {
    Response r;
    r.body = tag + ":" + p.Get("id") + ":" + p.Get("version");
    return r;
  };
}

TEST(RouteTableTest, MatchesLiteralAndPlaceholderSegments) {
  RouteTable table;
  table.Add("GET", "/api/v1/routes/{id}/versions/{version}", Echo("v"));
  std::optional<Response> r =
      table.Dispatch(Make("GET", "/api/v1/routes/7/versions/2?x=1"));
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->body, "v:7:2");
  EXPECT_FALSE(
      table.Dispatch(Make("GET", "/api/v1/routes/7/versions")).has_value());
  EXPECT_FALSE(
      table.Dispatch(Make("GET", "/api/v1/routes/7/versions/2/x")).has_value());
}

TEST(RouteTableTest, LiteralSegmentWinsOverPlaceholder) {
  RouteTable table;
  table.Add("POST", "/api/v1/routes/{id}", Echo("id"));
  table.Add("POST", "/api/v1/routes/import", Echo("import"));
  EXPECT_EQ(table.Dispatch(Make("POST", "/api/v1/routes/import"))->body,
            "import::");
  EXPECT_EQ(table.Dispatch(Make("POST", "/api/v1/routes/3"))->body, "id:3:");
}

TEST(RouteTableTest, WrongMethodIs405ListingAllowedMethods) {
  RouteTable table;
  table.Add("GET", "/api/v1/routes/{id}", Echo("get"));
  table.Add("DELETE", "/api/v1/routes/{id}", Echo("delete"));
  std::optional<Response> r = table.Dispatch(Make("PUT", "/api/v1/routes/3"));
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->status, 405);
  ASSERT_EQ(r->headers.size(), 1u);
  EXPECT_EQ(r->headers[0].first, "Allow");
  EXPECT_EQ(r->headers[0].second, "DELETE, GET, HEAD");
}

TEST(RouteTableTest, GetRouteAnswersHead) {
  RouteTable table;
  table.Add("GET", "/api/v1/health", Echo("h"));
  EXPECT_EQ(table.Dispatch(Make("HEAD", "/api/v1/health"))->status, 200);
}

TEST(RouteTableTest, IdRejectsNonPositiveAndMalformed) {
  for (const char* bad : {"0", "-3", "abc", "12x", "99999999999999999999"}) {
    PathParams p;
    p.Add("id", bad);
    engine::Result<int64_t> id = p.Id("id");
    ASSERT_FALSE(id) << bad;
    EXPECT_EQ(id.error().code, engine::ErrorCode::kNotFound) << bad;
  }
  PathParams ok;
  ok.Add("id", "42");
  EXPECT_EQ(*ok.Id("id"), 42);
}

TEST(RequestTest, HeaderLookupIsCaseInsensitive) {
  Request r;
  r.headers = {{"Authorization", "Bearer x"}, {"X-Other", "1"}};
  EXPECT_EQ(r.header("authorization"), "Bearer x");
  EXPECT_EQ(r.header("missing"), "");
  r.target = "/a?b=1";
  EXPECT_EQ(r.query(), "b=1");
}

// A body the route does not read is refused before its handler runs.
TEST(RouteTableTest, ABodyOfAnotherMediaTypeIs415NamingTheOneRead) {
  RouteTable table;
  table.Add("POST", "/api/v1/teach", Echo("teach"));
  table.Add("PATCH", "/api/v1/routes/{id}", Echo("rename"));
  table.Add("POST", "/api/v1/routes/import", Echo("import"),
            BodyType::kOctetStream);
  auto send = [&](const std::string& method, const std::string& target,
                  const std::string& type, const std::string& body) {
    Request r = Make(method, target);
    r.content_type = type;
    r.body = body;
    return *table.Dispatch(r);
  };
  const Response plain = send("POST", "/api/v1/teach", "text/plain", "{}");
  EXPECT_EQ(plain.status, 415);
  EXPECT_NE(plain.body.find("/problems/unsupported-media-type"),
            std::string::npos)
      << plain.body;
  ASSERT_EQ(plain.headers.size(), 1u);
  EXPECT_EQ(plain.headers[0], (std::pair<std::string, std::string>{
                                  "Accept-Post", "application/json"}));
  EXPECT_EQ(send("POST", "/api/v1/teach", "", "{}").status, 415);
  EXPECT_EQ(
      send("PATCH", "/api/v1/routes/1", "text/plain", "{}").headers[0].first,
      "Accept-Patch");
  EXPECT_EQ(
      send("POST", "/api/v1/teach", "Application/JSON; charset=utf-8", "{}")
          .body,
      "teach::");
  EXPECT_EQ(send("POST", "/api/v1/teach", "text/plain", "").body,
            "teach::");  // no body
  EXPECT_EQ(send("POST", "/api/v1/routes/import", "", "xx").body, "import::");
  EXPECT_EQ(
      send("POST", "/api/v1/routes/import", "application/json", "{}").status,
      415);
}

TEST(RouteTableTest, ListsTheRoutesAsRegistered) {
  RouteTable table;
  table.Add("GET", "/api/v1/health", Echo("h"));
  table.Add("POST", "/api/v1/routes/{id}/prune", Echo("p"));
  const std::vector<RouteEntry> listed = table.List();
  ASSERT_EQ(listed.size(), 2u);
  EXPECT_EQ(listed[0].method, "GET");
  EXPECT_EQ(listed[0].pattern, "/api/v1/health");
  EXPECT_EQ(listed[1].pattern, "/api/v1/routes/{id}/prune");
}

}  // namespace
}  // namespace ltnav::server::api
