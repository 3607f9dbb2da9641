#include "server/api/library_common.h"

#include <limits>
#include <utility>

#include "server/api/library_handlers.h"

namespace ltnav::server::api::library {

using engine::Error;
using engine::LtMap;
using engine::Result;
using engine::Status;
using nlohmann::json;
using runtime::LibraryService;

namespace {

json ParametersJson(const LtMap::Options& o) {
  return {{"alive_fraction", o.alive_fraction},
          {"alive_needs_alive_parent", o.alive_needs_alive_parent},
          {"rehome_tracked", o.rehome_tracked},
          {"min_homing_landmarks", o.min_homing_landmarks},
          {"budget_bytes", o.budget_bytes}};
}

}  // namespace

json OptionalJson(const std::optional<int64_t>& v) {
  return v ? json(*v) : json(nullptr);
}

json StatisticsJson(const db::MapStatistics& s) {
  return {{"viewframes", s.viewframe_count},
          {"landmarks", s.landmark_count},
          {"nodes", s.node_count},
          {"bytes", s.map_bytes},
          {"height", s.height}};
}

json RouteJson(const db::RouteInfo& r, const std::string& used_by) {
  return {{"id", r.id},
          {"name", r.name},
          {"from_workspace_id", OptionalJson(r.from_workspace_id)},
          {"to_workspace_id", OptionalJson(r.to_workspace_id)},
          {"created_unix_ms", r.created_unix_ms},
          {"length_m", r.length_m ? json(*r.length_m) : json(nullptr)},
          {"current_version", r.current_version},
          {"complete", r.complete},
          {"in_use_by", used_by.empty() ? json(nullptr) : json(used_by)},
          {"statistics", StatisticsJson(r.statistics)},
          {"parameters", ParametersJson(r.parameters)}};
}

Result<json> RouteById(LibraryService& service, db::RouteLibrary& library,
                       int64_t id) {
  Result<db::RouteInfo> info = library.GetRoute(id);
  if (!info) return info.error();
  return RouteJson(*info, service.UsedBy(id));
}

json PositionJson(const engine::Viewframe& v) {
  if (!v.has_position) return nullptr;
  return json::array({v.position_in_route.x(), v.position_in_route.y(),
                      v.position_in_route.z()});
}

Result<std::string> RequireName(const json& object) {
  if (!object.contains("name")) {
    return engine::InvalidArgument("is required", "/name");
  }
  const json& v = object["name"];
  if (!v.is_string()) {
    return engine::InvalidArgument("must be a string, got " + v.dump(),
                                   "/name");
  }
  std::string name = v.get<std::string>();
  if (name.empty()) {
    return engine::InvalidArgument("must not be empty", "/name");
  }
  if (name.size() > kMaxNameBytes) {
    return engine::InvalidArgument(
        "must be at most " + std::to_string(kMaxNameBytes) + " bytes, got " +
            std::to_string(name.size()),
        "/name");
  }
  return name;
}

Result<json> ObjectBody(const Request& request, bool empty_ok) {
  if (empty_ok && request.body.empty()) return json::object();
  return ParseJsonObject(request);
}

Result<std::optional<int64_t>> QueryId(const Request& request,
                                       const std::string& key, bool required) {
  Result<std::optional<int64_t>> id =
      QueryInteger(request, key, 1, std::numeric_limits<int64_t>::max());
  if (id && !*id && required) {
    return engine::InvalidArgument("is required", "/" + key);
  }
  return id;
}

Result<RequestedVersion> LoadRequestedVersion(db::RouteLibrary& library,
                                              int64_t id,
                                              const Request& request) {
  Result<std::optional<int64_t>> asked =
      QueryInteger(request, "version", 1, std::numeric_limits<int64_t>::max());
  if (!asked) return asked.error();
  int version = 0;
  if (*asked) {
    if (**asked > std::numeric_limits<int>::max()) {
      // Still a 404 for an unknown route, as for any version.
      Result<db::RouteInfo> info = library.GetRoute(id);
      if (!info) return info.error();
      return engine::NotFound("route " + std::to_string(id) +
                              " has no version " + std::to_string(**asked));
    }
    version = static_cast<int>(**asked);
  } else {
    Result<db::RouteInfo> info = library.GetRoute(id);
    if (!info) return info.error();
    version = info->current_version;
  }
  Result<LtMap> map = library.LoadVersion(id, version);
  if (!map) return map.error();
  return RequestedVersion{.version = version, .map = std::move(*map)};
}

Response NoContent() {
  Response r;
  r.status = 204;
  r.content_type.clear();
  return r;
}

Response Problem(const Error& error, const std::string& type) {
  return type.empty() ? ProblemResponse(error) : ProblemResponse(error, type);
}

std::string ETagOf(int64_t version) {
  // Appended, not "\"" + ... + "\"": GCC 12 warns (-Wrestrict) on that.
  std::string tag(1, '"');
  tag.append(std::to_string(version)).push_back('"');
  return tag;
}

Response WithETag(Response response, const json& route) {
  response.headers.emplace_back(
      "ETag", ETagOf(route["current_version"].get<int64_t>()));
  return response;
}

Status CheckIfMatch(const Request& request, const db::RouteInfo& info,
                    std::string* type) {
  const std::string header = request.header("If-Match");
  if (header.empty()) return engine::OkStatus();
  const std::string want = ETagOf(info.current_version);
  std::size_t start = 0;
  while (start <= header.size()) {
    std::size_t end = header.find(',', start);
    if (end == std::string::npos) end = header.size();
    std::string tag = header.substr(start, end - start);
    while (!tag.empty() && (tag.front() == ' ' || tag.front() == '\t')) {
      tag.erase(0, 1);
    }
    while (!tag.empty() && (tag.back() == ' ' || tag.back() == '\t')) {
      tag.pop_back();
    }
    if (tag == "*" || tag == want) return engine::OkStatus();
    start = end + 1;
  }
  *type = problem_type::kPreconditionFailed;
  return engine::FailedPrecondition(
      "route " + std::to_string(info.id) + " is at version " +
      std::to_string(info.current_version) + " (ETag " + want +
      "), not the one If-Match names (" + header +
      "); someone changed it meanwhile: reload it and decide again");
}

Status CheckNotInUse(LibraryService& service, int64_t id, const char* action,
                     std::string* type) {
  Status s = service.CheckNotInUse(id, action);
  if (!s) *type = problem_type::kRouteInUse;
  return s;
}

Error WithPointer(Error error, const std::string& pointer) {
  if (error.code == engine::ErrorCode::kInvalidArgument &&
      error.pointer.empty()) {
    error.pointer = pointer;
  }
  return error;
}

db::PageQuery PageQueryOf(const PageRequest& page) {
  return db::PageQuery{.after_id = page.after_id, .limit = page.limit};
}

Page PageOf(size_t count, const std::optional<int64_t>& next_after_id) {
  return Page{.begin = 0, .end = count, .next_after_id = next_after_id};
}

}  // namespace ltnav::server::api::library
