#include "server/api/request_fields.h"

#include <cmath>

namespace ltnav::server::api {
namespace {

using nlohmann::json;

bool Given(const json& object, const std::string& key) {
  const auto it = object.find(key);
  return it != object.end() && !it->is_null();
}

std::string Pointer(const std::string& key) { return "/" + key; }

}  // namespace

engine::Result<std::optional<int64_t>> OptionalInteger(const json& object,
                                                       const std::string& key,
                                                       int64_t min,
                                                       int64_t max) {
  if (!Given(object, key)) return std::optional<int64_t>();
  const json& v = object.at(key);
  const std::string rule = "must be an integer in [" + std::to_string(min) +
                           ", " + std::to_string(max) + "], got " + v.dump();
  if (v.is_number_unsigned()) {
    const uint64_t u = v.get<uint64_t>();
    if (max < 0 || u > static_cast<uint64_t>(max) ||
        static_cast<int64_t>(u) < min) {
      return engine::InvalidArgument(rule, Pointer(key));
    }
    return std::optional<int64_t>(static_cast<int64_t>(u));
  }
  if (v.is_number_integer()) {
    const int64_t x = v.get<int64_t>();
    if (x < min || x > max) return engine::InvalidArgument(rule, Pointer(key));
    return std::optional<int64_t>(x);
  }
  if (v.is_number_float()) {
    // Compared as doubles first, so 1e300 is out of range, not undefined.
    const double d = v.get<double>();
    if (!std::isfinite(d) || std::trunc(d) != d ||
        !(d >= static_cast<double>(min) && d <= static_cast<double>(max))) {
      return engine::InvalidArgument(rule, Pointer(key));
    }
    return std::optional<int64_t>(static_cast<int64_t>(d));
  }
  return engine::InvalidArgument(rule, Pointer(key));
}

engine::Result<int64_t> RequireInteger(const json& object,
                                       const std::string& key, int64_t min,
                                       int64_t max) {
  engine::Result<std::optional<int64_t>> v =
      OptionalInteger(object, key, min, max);
  if (!v) return v.error();
  if (!*v) return engine::InvalidArgument("is required", Pointer(key));
  return **v;
}

engine::Result<bool> OptionalBool(const json& object, const std::string& key,
                                  bool fallback) {
  if (!Given(object, key)) return fallback;
  const json& v = object.at(key);
  if (!v.is_boolean()) {
    return engine::InvalidArgument("must be true or false, got " + v.dump(),
                                   Pointer(key));
  }
  return v.get<bool>();
}

engine::Result<std::string> RequireString(const json& object,
                                          const std::string& key) {
  if (!Given(object, key)) {
    return engine::InvalidArgument("is required", Pointer(key));
  }
  const json& v = object.at(key);
  if (!v.is_string()) {
    return engine::InvalidArgument("must be a string, got " + v.dump(),
                                   Pointer(key));
  }
  return v.get<std::string>();
}

engine::Result<std::string> OptionalChoice(
    const json& object, const std::string& key,
    std::initializer_list<const char*> choices, const std::string& fallback) {
  if (!Given(object, key)) return fallback;
  const json& v = object.at(key);
  std::string list;
  for (const char* c : choices) {
    if (v.is_string() && v.get<std::string>() == c) return std::string(c);
    list += (list.empty() ? "" : ", ") + std::string(c);
  }
  return engine::InvalidArgument("must be one of " + list + ", got " + v.dump(),
                                 Pointer(key));
}

}  // namespace ltnav::server::api
