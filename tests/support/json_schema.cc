#include "tests/support/json_schema.h"

#include <fstream>

namespace ltnav::test {
namespace {

using nlohmann::json;

bool HasType(const json& v, const std::string& type) {
  if (type == "object") return v.is_object();
  if (type == "array") return v.is_array();
  if (type == "string") return v.is_string();
  if (type == "integer") return v.is_number_integer();
  if (type == "number") return v.is_number();
  if (type == "boolean") return v.is_boolean();
  if (type == "null") return v.is_null();
  return false;
}

void Check(const json& v, const json& schema, const std::string& at,
           std::vector<std::string>& out) {
  if (schema.contains("type")) {
    const json& t = schema["type"];
    bool ok = false;
    if (t.is_string()) ok = HasType(v, t.get<std::string>());
    if (t.is_array()) {
      for (const json& one : t) ok = ok || HasType(v, one.get<std::string>());
    }
    if (!ok) {
      out.push_back(at + ": expected " + t.dump() + ", got " + v.dump());
      return;
    }
    if (v.is_null()) return;  // an allowed null has nothing more to check
  }
  if (schema.contains("$ref")) {
    Check(v, LoadSchema(schema["$ref"].get<std::string>()), at, out);
    return;
  }
  if (schema.contains("enum")) {
    bool found = false;
    for (const json& e : schema["enum"]) found = found || e == v;
    if (!found) out.push_back(at + ": " + v.dump() + " not in " + schema["enum"].dump());
  }
  if (schema.contains("const") && schema["const"] != v) {
    out.push_back(at + ": expected " + schema["const"].dump());
  }
  if (v.is_number()) {
    if (schema.contains("minimum") && v.get<double>() < schema["minimum"].get<double>()) {
      out.push_back(at + ": " + v.dump() + " below minimum");
    }
    if (schema.contains("maximum") && v.get<double>() > schema["maximum"].get<double>()) {
      out.push_back(at + ": " + v.dump() + " above maximum");
    }
  }
  if (v.is_object()) {
    for (const json& key : schema.value("required", json::array())) {
      if (!v.contains(key.get<std::string>())) {
        out.push_back(at + ": missing required " + key.dump());
      }
    }
    const json properties = schema.value("properties", json::object());
    const bool closed = schema.contains("additionalProperties") &&
                        schema["additionalProperties"] == false;
    for (const auto& [key, value] : v.items()) {
      if (properties.contains(key)) {
        Check(value, properties[key], at + "/" + key, out);
      } else if (closed) {
        out.push_back(at + ": unexpected property \"" + key + "\"");
      }
    }
  }
  if (v.is_array() && schema.contains("items")) {
    for (size_t i = 0; i < v.size(); ++i) {
      Check(v[i], schema["items"], at + "/" + std::to_string(i), out);
    }
  }
}

}  // namespace

json LoadSchema(const std::string& name) {
  std::ifstream in(std::string(LTNAV_SOURCE_DIR) + "/proto/schemas/" + name);
  return json::parse(in, nullptr, /*allow_exceptions=*/false);
}

std::vector<std::string> ValidateAgainstSchema(const json& value,
                                               const json& schema) {
  std::vector<std::string> out;
  if (schema.is_discarded()) {
    out.push_back("schema could not be read");
    return out;
  }
  Check(value, schema, "#", out);
  return out;
}

}  // namespace ltnav::test
