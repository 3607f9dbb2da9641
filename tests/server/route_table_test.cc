#include "server/api/route_table.h"

#include <gtest/gtest.h>

#include <string>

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
  std::optional<Response> r = table.Dispatch(Make("GET", "/api/v1/routes/7/versions/2?x=1"));
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->body, "v:7:2");
  EXPECT_FALSE(table.Dispatch(Make("GET", "/api/v1/routes/7/versions")).has_value());
  EXPECT_FALSE(table.Dispatch(Make("GET", "/api/v1/routes/7/versions/2/x")).has_value());
}

TEST(RouteTableTest, LiteralSegmentWinsOverPlaceholder) {
  RouteTable table;
  table.Add("POST", "/api/v1/routes/{id}", Echo("id"));
  table.Add("POST", "/api/v1/routes/import", Echo("import"));
  EXPECT_EQ(table.Dispatch(Make("POST", "/api/v1/routes/import"))->body, "import::");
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

}  // namespace
}  // namespace ltnav::server::api
