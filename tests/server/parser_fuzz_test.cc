// Deterministic fuzzing of the request parsers (nothing a client
// sends can crash the server): 10 000 random and mutated inputs each to the
// JSON body reader, the router with auth (every handler it reaches) and the
// Foxglove message parser. A crash or an exception fails the test; every
// answer must be a well-formed status. (A libFuzzer build needs clang with
// -fsanitize=fuzzer; the CI preset is gcc, so this runs instead.)

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <random>

#include "server/api/auth.h"
#include "server/api/json_body.h"
#include "server/api/router.h"
#include "server/http/foxglove_protocol.h"

namespace ltnav::server {
namespace {

constexpr int kInputs = 10000;

// Random bytes, JSON-ish tokens, and byte mutations of valid messages.
class InputGenerator {
 public:
  InputGenerator(uint32_t seed, std::vector<std::string> seeds)
      : rng_(seed), seeds_(std::move(seeds)) {}

  std::string Next() {
    switch (rng_() % 3) {
      case 0:
        return RandomBytes();
      case 1:
        return Tokens();
      default:
        return Mutated();
    }
  }

 private:
  std::string RandomBytes() {
    std::string s(rng_() % 64, '\0');
    for (char& c : s) c = static_cast<char>(rng_() & 0xFF);
    return s;
  }
  std::string Tokens() {
    static const char* kTokens[] = {"{",
                                    "}",
                                    "[",
                                    "]",
                                    ",",
                                    ":",
                                    "\"op\"",
                                    "\"subscribe\"",
                                    "\"id\"",
                                    "1e999",
                                    "-0",
                                    "NaN",
                                    "null",
                                    "true",
                                    "\"",
                                    "\\u0000",
                                    "\"linear_mps\"",
                                    "9007199254740993",
                                    "{}",
                                    "\"subscriptions\"",
                                    "\"channelId\"",
                                    "1.5",
                                    "-1"};
    std::string s;
    const int n = static_cast<int>(rng_() % 24);
    for (int i = 0; i < n; ++i) s += kTokens[rng_() % std::size(kTokens)];
    return s;
  }
  std::string Mutated() {
    std::string s = seeds_[rng_() % seeds_.size()];
    const int edits = 1 + static_cast<int>(rng_() % 4);
    for (int i = 0; i < edits && !s.empty(); ++i) {
      const size_t at = rng_() % s.size();
      switch (rng_() % 3) {
        case 0:
          s[at] = static_cast<char>(rng_() & 0xFF);
          break;
        case 1:
          s.erase(at, 1 + rng_() % 4);
          break;
        default:
          s.insert(at, s.substr(rng_() % s.size(), 1 + rng_() % 8));
      }
    }
    return s;
  }

  std::mt19937 rng_;
  std::vector<std::string> seeds_;
};

TEST(ParserFuzz, JsonBodyReaderNeverThrows) {
  InputGenerator gen(
      1, {R"({"linear_mps":0.2,"angular_radps":-0.1})", R"({"name":"a"})"});
  for (int i = 0; i < kInputs; ++i) {
    api::Request request;
    request.method = "POST";
    request.content_type = "application/json";
    request.body = gen.Next();

    ASSERT_NO_THROW({
      auto object = api::ParseJsonObject(request);
      if (object) {
        (void)api::RequireNumber(*object, "linear_mps", -1, 1);
        (void)api::RejectUnknownKeys(*object, {"linear_mps", "angular_radps"});
      }
    }) << i;
  }
}

TEST(ParserFuzz, RouterAnswersEveryRequestWithAStatus) {
  drivers::ManualClock clock;
  api::Authenticator::Options auth_options;
  auth_options.required = true;
  auth_options.token = "fuzz-token-0123456789";
  api::Authenticator auth(auth_options, clock);
  api::Router router(clock, "");
  router.set_authenticator(&auth);
  api::AddAuthRoutes(router.routes(), auth);
  InputGenerator bodies(2,
                        {R"({"linear_mps":0.2})", R"({"a":[1,2,{"b":null}]})"});
  InputGenerator targets(
      3, {"/api/v1/teleop", "/api/v1/auth/ticket", "/api/v1/health?x=1",
          "/api/v1/routes/12/versions/3", "/../etc/passwd", "/metrics"});
  std::mt19937 rng(4);
  const char* methods[] = {"GET",    "POST", "PUT",  "PATCH",
                           "DELETE", "HEAD", "BREW", ""};
  for (int i = 0; i < kInputs; ++i) {
    api::Request request;
    request.method = methods[rng() % std::size(methods)];
    request.target = targets.Next();
    request.content_type = rng() % 2 ? "application/json" : "text/plain";
    request.body = bodies.Next();
    if (rng() % 4 == 0)
      request.headers.emplace_back("Authorization", "Bearer " + bodies.Next());
    if (rng() % 8 == 0) {
      request.headers.emplace_back("Authorization",
                                   "Bearer fuzz-token-0123456789");
    }

    api::Response response;
    ASSERT_NO_THROW(response = router.Handle(request)) << i;
    ASSERT_GE(response.status, 200) << request.target;
    ASSERT_LT(response.status, 600) << request.target;
    if (response.status >= 400) {
      EXPECT_FALSE(
          nlohmann::json::parse(response.body, nullptr, false).is_discarded())
          << "problem body must be JSON: " << response.body;
    }
  }
}

TEST(ParserFuzz, FoxgloveParserAndPayloadsNeverThrow) {
  InputGenerator gen(
      5, {R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":1}]})",
          R"({"op":"unsubscribe","subscriptionIds":[1,2]})",
          R"({"world_from_body":{"x_m":1,"y_m":2,"yaw_rad":3}})",
          R"({"type":"telemetry","odometry":{"x_m":1,"y_m":2,"yaw_rad":3}})"});
  const char* topics[] = {"telemetry", "truth", "events", "control"};
  for (int i = 0; i < kInputs; ++i) {
    const std::string text = gen.Next();

    ASSERT_NO_THROW({
      (void)http::ParseFoxgloveClientMessage(text);
      (void)http::FoxglovePayloads(runtime::StreamMessage{topics[i % 4], text},
                                   1);
    }) << i;
  }
}

}  // namespace
}  // namespace ltnav::server
