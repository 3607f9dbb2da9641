#include "server/api/json_body.h"

#include <cmath>
#include <sstream>

namespace ltnav::server::api {

Response JsonResponse(int status, const nlohmann::json& body) {
  Response r;
  r.status = status;
  r.body = body.dump();
  r.headers.emplace_back("Cache-Control", "no-store");
  return r;
}

engine::Result<nlohmann::json> ParseJsonObject(const Request& request) {
  const std::string type = request.content_type.substr(0, request.content_type.find(';'));
  if (type != "application/json") {
    return engine::InvalidArgument(
        "content type must be application/json, got '" + request.content_type + "'");
  }
  nlohmann::json body = nlohmann::json::parse(request.body, nullptr,
                                              /*allow_exceptions=*/false);
  if (body.is_discarded()) return engine::InvalidArgument("body is not valid JSON");
  if (!body.is_object()) return engine::InvalidArgument("body must be a JSON object");
  return body;
}

engine::Result<double> RequireNumber(const nlohmann::json& object, const std::string& key,
                                     double min, double max) {
  const std::string pointer = "/" + key;
  if (!object.contains(key)) return engine::InvalidArgument("is required", pointer);
  const nlohmann::json& v = object[key];
  if (!v.is_number()) {
    return engine::InvalidArgument("must be a number, got " + v.dump(), pointer);
  }
  const double x = v.get<double>();
  if (!std::isfinite(x) || !(x >= min && x <= max)) {
    std::ostringstream s;
    s << "must be in [" << min << ", " << max << "], got " << v.dump();
    return engine::InvalidArgument(s.str(), pointer);
  }
  return x;
}

engine::Status RejectUnknownKeys(const nlohmann::json& object,
                                 std::initializer_list<const char*> allowed) {
  for (const auto& [key, value] : object.items()) {
    bool known = false;
    for (const char* a : allowed) known = known || key == a;
    if (!known) return engine::InvalidArgument("is not a known field", "/" + key);
  }
  return {};
}

}  // namespace ltnav::server::api
