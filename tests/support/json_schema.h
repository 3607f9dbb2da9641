#pragma once

// A small JSON Schema checker for contract tests against proto/schemas/*.json.
// Supports the subset those files use: type, required, properties,
// additionalProperties: false, enum, const, items, minimum, maximum, $ref to
// a sibling file. Unknown keywords are ignored.

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace ltnav::test {

// Loads proto/schemas/<name> from the source tree (LTNAV_SOURCE_DIR).
nlohmann::json LoadSchema(const std::string& name);

// The list of violations ("#/uptime_s: expected number"), empty when valid.
std::vector<std::string> ValidateAgainstSchema(const nlohmann::json& value,
                                               const nlohmann::json& schema);

}  // namespace ltnav::test
