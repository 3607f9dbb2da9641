// libFuzzer target: one API request through the router with auth required
// (method, target, Authorization and body from the input), and the JSON body
// reader. Every answer must be a status in [200, 600); a throw or a crash is
// a finding. Built with -DLTNAV_FUZZ=ON and clang.

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "drivers/clock.h"
#include "server/api/auth.h"
#include "server/api/json_body.h"
#include "server/api/router.h"

namespace {

using namespace ltnav::server::api;

struct World {
  World() : auth(Options(), clock), router(clock, "") {
    router.set_authenticator(&auth);
    AddAuthRoutes(router.routes(), auth);
  }
  static Authenticator::Options Options() {
    Authenticator::Options o;
    o.required = true;
    o.token = "fuzz-token-0123456789";
    return o;
  }
  ltnav::drivers::ManualClock clock;
  Authenticator auth;
  Router router;
};

// Splits the input at '\n' into method, target, authorization, body.
std::string Field(const std::string& in, size_t& at) {
  const size_t end = in.find('\n', at);
  std::string out =
      in.substr(at, end == std::string::npos ? std::string::npos : end - at);
  at = end == std::string::npos ? in.size() : end + 1;
  return out;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static World world;
  const std::string in(reinterpret_cast<const char*>(data), size);
  size_t at = 0;
  Request request;
  request.method = Field(in, at);
  request.target = Field(in, at);
  request.headers.emplace_back("Authorization", Field(in, at));
  request.content_type = "application/json";
  request.body = in.substr(at);
  const Response response = world.router.Handle(request);
  if (response.status < 200 || response.status >= 600) std::abort();
  if (auto object = ParseJsonObject(request)) {
    (void)RequireNumber(*object, "linear_mps", -1, 1);
  }
  return 0;
}
