#include "server/api/auth.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "server/api/router.h"

namespace ltnav::server::api {
namespace {

constexpr char kToken[] = "unit-test-token-0123456789";

Authenticator::Options Required() {
  Authenticator::Options o;
  o.required = true;
  o.token = kToken;
  o.ticket_ttl = std::chrono::seconds(30);
  return o;
}

Request Make(const std::string& method, const std::string& target,
             const std::string& authorization = "") {
  Request r;
  r.method = method;
  r.target = target;
  if (!authorization.empty())
    r.headers.emplace_back("authorization", authorization);
  return r;
}

std::string Header(const Response& r, const std::string& name) {
  for (const auto& [k, v] : r.headers) {
    if (k == name) return v;
  }
  return {};
}

TEST(Authenticator, BearerMatchesOnlyTheExactToken) {
  drivers::ManualClock clock;
  Authenticator auth(Required(), clock);

  EXPECT_TRUE(auth.BearerMatches(std::string("Bearer ") + kToken));
  EXPECT_FALSE(auth.BearerMatches(std::string("Bearer ") + kToken + "x"));
  EXPECT_FALSE(auth.BearerMatches(std::string("Bearer ") +
                                  std::string(kToken).substr(1)));
  EXPECT_FALSE(auth.BearerMatches(std::string("Basic ") + kToken));
  EXPECT_FALSE(auth.BearerMatches(kToken));
  EXPECT_FALSE(auth.BearerMatches(""));
}

TEST(Authenticator, NoTokenConfiguredMatchesNothing) {
  drivers::ManualClock clock;
  Authenticator auth(Authenticator::Options{}, clock);

  EXPECT_FALSE(auth.BearerMatches("Bearer "));
}

TEST(Authenticator, MutatingRequestWithoutTokenIs401ProblemWithChallenge) {
  drivers::ManualClock clock;
  Authenticator auth(Required(), clock);

  for (const char* method : {"POST", "PUT", "PATCH", "DELETE"}) {
    const std::optional<Response> r =
        auth.CheckRequest(Make(method, "/api/v1/teleop"));

    ASSERT_TRUE(r.has_value()) << method;
    EXPECT_EQ(r->status, 401);
    EXPECT_EQ(r->content_type, "application/problem+json");
    EXPECT_EQ(Header(*r, "WWW-Authenticate").rfind("Bearer", 0), 0u);
    const nlohmann::json body = nlohmann::json::parse(r->body);
    EXPECT_EQ(body["type"], "/problems/unauthorized");
    EXPECT_EQ(body["status"], 401);
  }
  EXPECT_EQ(auth.failures(), 4u);
}

TEST(Authenticator, WrongTokenIsRefusedWithoutEchoingIt) {
  drivers::ManualClock clock;
  Authenticator auth(Required(), clock);

  const auto r = auth.CheckRequest(
      Make("POST", "/api/v1/teleop", "Bearer guess-guess-guess"));

  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->status, 401);
  EXPECT_EQ(r->body.find("guess"), std::string::npos);
  EXPECT_EQ(r->body.find(kToken), std::string::npos);
}

TEST(Authenticator, ReadsAndAuthorisedWritesPass) {
  drivers::ManualClock clock;
  Authenticator auth(Required(), clock);

  EXPECT_FALSE(auth.CheckRequest(Make("GET", "/api/v1/status")).has_value());
  EXPECT_FALSE(auth.CheckRequest(Make("HEAD", "/api/v1/status")).has_value());
  EXPECT_FALSE(auth.CheckRequest(Make("POST", "/api/v1/teleop",
                                      std::string("Bearer ") + kToken))
                   .has_value());
}

TEST(Authenticator, EngagingTheEmergencyStopNeedsNoTokenReleasingDoes) {
  drivers::ManualClock clock;
  Authenticator auth(Required(), clock);

  EXPECT_FALSE(auth.CheckRequest(Make("POST", "/api/v1/estop")).has_value());
  const std::optional<Response> release =
      auth.CheckRequest(Make("POST", "/api/v1/estop/release"));
  ASSERT_TRUE(release.has_value());
  EXPECT_EQ(release->status, 401);
  EXPECT_TRUE(auth.CheckRequest(Make("DELETE", "/api/v1/estop")).has_value());
}

TEST(Authenticator, NotRequiredLetsEverythingPass) {
  drivers::ManualClock clock;
  Authenticator auth(Authenticator::Options{}, clock);

  EXPECT_FALSE(
      auth.CheckRequest(Make("DELETE", "/api/v1/routes/1")).has_value());
  EXPECT_FALSE(auth.CheckHandshake("", "").has_value());
}

TEST(Authenticator, TicketIsSingleUse) {
  drivers::ManualClock clock;
  Authenticator auth(Required(), clock);
  const std::string ticket = auth.IssueTicket();

  EXPECT_FALSE(auth.CheckHandshake("", "ticket=" + ticket).has_value());
  const auto again = auth.CheckHandshake("", "ticket=" + ticket);

  ASSERT_TRUE(again.has_value());
  EXPECT_EQ(again->status, 401);
  EXPECT_NE(again->body.find("already used"), std::string::npos) << again->body;
}

TEST(Authenticator, TicketExpiresAfterItsTtl) {
  drivers::ManualClock clock;
  Authenticator auth(Required(), clock);
  const std::string fresh = auth.IssueTicket();
  const std::string stale = auth.IssueTicket();

  clock.Advance(std::chrono::seconds(29));
  EXPECT_TRUE(auth.RedeemTicket(fresh));
  clock.Advance(std::chrono::seconds(2));

  EXPECT_FALSE(auth.RedeemTicket(stale));
}

TEST(Authenticator, TicketsAreRandomHexAndBounded) {
  drivers::ManualClock clock;
  Authenticator::Options o = Required();
  o.max_tickets = 4;
  Authenticator auth(o, clock);
  std::vector<std::string> tickets;
  for (int i = 0; i < 6; ++i) {
    tickets.push_back(auth.IssueTicket());
    clock.Advance(std::chrono::milliseconds(1));
  }

  EXPECT_EQ(tickets[0].size(), 32u);
  EXPECT_EQ(tickets[0].find_first_not_of("0123456789abcdef"),
            std::string::npos);
  EXPECT_NE(tickets[0], tickets[1]);
  EXPECT_FALSE(auth.RedeemTicket(tickets[0]));  // the oldest went
  EXPECT_TRUE(auth.RedeemTicket(tickets[5]));
}

TEST(Authenticator, HandshakeTakesTheBearerHeaderToo) {
  drivers::ManualClock clock;
  Authenticator auth(Required(), clock);

  EXPECT_FALSE(
      auth.CheckHandshake(std::string("Bearer ") + kToken, "").has_value());
  EXPECT_EQ(auth.CheckHandshake("Bearer nope-nope-nope", "").value().status,
            401);
  EXPECT_EQ(auth.CheckHandshake("", "ticket=").value().status, 401);
}

TEST(QueryValue, FindsTheNamedParameterOnly) {
  EXPECT_EQ(QueryValue("a=1&ticket=abc&b=2", "ticket"), "abc");
  EXPECT_EQ(QueryValue("ticket=abc", "ticket"), "abc");
  EXPECT_EQ(QueryValue("xticket=abc", "ticket"), "");
  EXPECT_EQ(QueryValue("ticketx=abc&ticket=d", "ticket"), "d");
  EXPECT_EQ(QueryValue("", "ticket"), "");
  EXPECT_EQ(QueryValue("ticket", "ticket"), "");
}

TEST(Authenticator, RouterRefusesBeforeDispatchAndServesTheAuthRoutes) {
  drivers::ManualClock clock;
  Authenticator auth(Required(), clock);
  Router router(clock, "");
  router.set_authenticator(&auth);
  AddAuthRoutes(router.routes(), auth);

  const Response info = router.Handle(Make("GET", "/api/v1/auth"));
  const Response refused = router.Handle(Make("POST", "/api/v1/auth/ticket"));
  const Response issued = router.Handle(
      Make("POST", "/api/v1/auth/ticket", std::string("Bearer ") + kToken));

  EXPECT_EQ(info.status, 200);
  EXPECT_EQ(nlohmann::json::parse(info.body)["required"], true);
  EXPECT_EQ(refused.status, 401);
  ASSERT_EQ(issued.status, 200);
  const nlohmann::json body = nlohmann::json::parse(issued.body);
  EXPECT_EQ(body["expires_in_s"], 30.0);
  EXPECT_TRUE(auth.RedeemTicket(body["ticket"].get<std::string>()));
}

}  // namespace
}  // namespace ltnav::server::api
