#include "server/api/route_table.h"

#include <algorithm>
#include <cctype>
#include <charconv>

#include "engine/common/check.h"
#include "server/api/problem.h"

namespace ltnav::server::api {

std::vector<std::string> SplitPath(const std::string& path) {
  std::vector<std::string> segments;
  size_t start = 0;
  while (start <= path.size()) {
    size_t end = path.find('/', start);
    if (end == std::string::npos) end = path.size();
    if (end > start) segments.push_back(path.substr(start, end - start));
    start = end + 1;
  }
  return segments;
}

std::string PathParams::Get(const std::string& name) const {
  for (const auto& [key, value] : values_) {
    if (key == name) return value;
  }
  return {};
}

engine::Result<int64_t> PathParams::Id(const std::string& name) const {
  const std::string text = Get(name);
  int64_t id = 0;
  const auto [end, ec] =
      std::from_chars(text.data(), text.data() + text.size(), id);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size() ||
      id <= 0) {
    return engine::NotFound(name + " '" + text + "' is not a known id");
  }
  return id;
}

void RouteTable::Add(const std::string& method, const std::string& pattern,
                     Handler handler, BodyType body) {
  Route route{method, pattern, SplitPath(pattern), std::move(handler), body};
  for (const Route& r : routes_) {
    LTNAV_CHECK(!(r.method == route.method && r.segments == route.segments))
        << "route added twice: " << method << " " << pattern;
  }
  routes_.push_back(std::move(route));
}

std::vector<RouteEntry> RouteTable::List() const {
  std::vector<RouteEntry> out;
  out.reserve(routes_.size());
  for (const Route& r : routes_) out.push_back({r.method, r.pattern});
  return out;
}

std::optional<Response> RouteTable::CheckMediaType(const Route& route,
                                                   const Request& request) {
  if (request.body.empty() ||
      (request.method != "POST" && request.method != "PUT" &&
       request.method != "PATCH")) {
    return std::nullopt;
  }
  // The media type without parameters, lower case: "Application/JSON;
  // charset=utf-8".
  std::string type =
      request.content_type.substr(0, request.content_type.find(';'));
  while (!type.empty() && (type.back() == ' ' || type.back() == '\t'))
    type.pop_back();
  while (!type.empty() && (type.front() == ' ' || type.front() == '\t'))
    type.erase(0, 1);
  std::transform(type.begin(), type.end(), type.begin(), [](unsigned char c) {
    return static_cast<char>(std::tolower(c));
  });
  const char* accepted = route.body == BodyType::kJson
                             ? "application/json"
                             : "application/octet-stream";
  if (type == accepted ||
      (route.body == BodyType::kOctetStream && type.empty())) {
    return std::nullopt;
  }
  Response r = ProblemResponse(
      415, problem_type::kUnsupportedMediaType, "Unsupported media type",
      request.method + " " + route.pattern + " reads " + accepted + ", got " +
          (request.content_type.empty() ? std::string("no Content-Type")
                                        : "'" + request.content_type + "'"));
  r.headers.emplace_back(
      request.method == "PATCH" ? "Accept-Patch" : "Accept-Post", accepted);
  return r;
}

bool RouteTable::Match(const Route& route,
                       const std::vector<std::string>& segments,
                       PathParams* params) {
  if (route.segments.size() != segments.size()) return false;
  PathParams found;
  for (size_t i = 0; i < segments.size(); ++i) {
    const std::string& s = route.segments[i];
    if (s.size() > 2 && s.front() == '{' && s.back() == '}') {
      found.Add(s.substr(1, s.size() - 2), segments[i]);
    } else if (s != segments[i]) {
      return false;
    }
  }
  if (params != nullptr) *params = std::move(found);
  return true;
}

std::optional<Response> RouteTable::Dispatch(const Request& request) const {
  const std::vector<std::string> segments = SplitPath(request.path());
  const std::string method = request.method == "HEAD" ? "GET" : request.method;
  // A literal segment beats a placeholder: "/routes/import" over
  // "/routes/{id}".
  const Route* best = nullptr;
  PathParams best_params;
  int best_literals = -1;
  std::vector<std::string> allowed;
  for (const Route& route : routes_) {
    PathParams params;
    if (!Match(route, segments, &params)) continue;
    const int literals = static_cast<int>(std::count_if(
        route.segments.begin(), route.segments.end(),
        [](const std::string& s) { return s.empty() || s.front() != '{'; }));
    if (route.method != method) {
      allowed.push_back(route.method);
      continue;
    }
    if (literals > best_literals) {
      best = &route;
      best_params = std::move(params);
      best_literals = literals;
    }
  }
  if (best != nullptr) {
    if (std::optional<Response> refused = CheckMediaType(*best, request))
      return refused;
    return best->handler(request, best_params);
  }
  if (allowed.empty()) return std::nullopt;
  std::sort(allowed.begin(), allowed.end());
  allowed.erase(std::unique(allowed.begin(), allowed.end()), allowed.end());
  std::string allow;
  for (const std::string& m : allowed) {
    if (!allow.empty()) allow += ", ";
    allow += m;
    if (m == "GET") allow += ", HEAD";
  }
  Response r = ProblemResponse(405, "method-not-allowed", "Method not allowed",
                               request.method + " is not allowed on " +
                                   request.path() + "; allowed: " + allow);
  r.headers.emplace_back("Allow", allow);
  return r;
}

}  // namespace ltnav::server::api
