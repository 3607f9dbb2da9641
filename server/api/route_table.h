#pragma once

// The API's dispatch table: handlers registered by method and path pattern.
// A pattern's segments are literal or a `{name}` placeholder that matches one
// non-empty segment: "/api/v1/routes/{id}/versions/{version}". Each handler
// module adds its own routes (robot_handlers, library_handlers, ...), so the
// router stays one short file. Thread-safe after set-up: Dispatch() is const.

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "engine/common/result.h"
#include "server/api/http_types.h"

namespace ltnav::server::api {

// The values of a pattern's placeholders, by name.
class PathParams {
 public:
  void Add(std::string name, std::string value) {
    values_.emplace_back(std::move(name), std::move(value));
  }
  // The raw segment; empty when the pattern has no such placeholder.
  std::string Get(const std::string& name) const;
  // The segment as a positive decimal id; kNotFound naming the path segment
  // otherwise (a malformed id names no resource).
  engine::Result<int64_t> Id(const std::string& name) const;

 private:
  std::vector<std::pair<std::string, std::string>> values_;
};

using Handler = std::function<Response(const Request&, const PathParams&)>;

// The media type a route reads its body as. A POST, PUT or PATCH with a
// non-empty body of another Content-Type is answered 415
// (/problems/unsupported-media-type, with Accept-Post or Accept-Patch)
// before the handler runs. kOctetStream also takes a body sent without a
// Content-Type.
enum class BodyType { kJson, kOctetStream };

// One registered route, as the table lists it.
struct RouteEntry {
  std::string method;
  std::string pattern;  // as registered: "/api/v1/routes/{id}"
};

class RouteTable {
 public:
  // `method` is "GET", "POST", "PUT", "PATCH" or "DELETE"; a GET route also
  // answers HEAD. Adding the same method and pattern twice is a programming
  // error (checked).
  void Add(const std::string& method, const std::string& pattern,
           Handler handler, BodyType body = BodyType::kJson);

  // Every route, in the order added (HEAD is implied by GET, not listed).
  std::vector<RouteEntry> List() const;

  // The handler's response; a 405 problem with an Allow header when the path
  // matches a pattern but not the method; nullopt when no pattern matches.
  std::optional<Response> Dispatch(const Request& request) const;

 private:
  struct Route {
    std::string method;
    std::string pattern;
    std::vector<std::string> segments;
    Handler handler;
    BodyType body = BodyType::kJson;
  };
  // A 415 when `request` carries a body `route` does not read; else nullopt.
  static std::optional<Response> CheckMediaType(const Route& route,
                                                const Request& request);
  static bool Match(const Route& route,
                    const std::vector<std::string>& segments,
                    PathParams* params);

  std::vector<Route> routes_;
};

// "/a/b/" → {"a", "b"}; empty segments are dropped.
std::vector<std::string> SplitPath(const std::string& path);

}  // namespace ltnav::server::api
