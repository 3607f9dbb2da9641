#pragma once

// JSON Schema 2020-12 validation for contract tests against
// proto/schemas/*.json: ajv (npm, locked in tests/contract, installed by
// deploy/setup.sh) in one node process per test binary (json_schema.cc).
// Without node or ajv every call returns one violation saying so, so no
// contract check passes unseen.

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace ltnav::test {

// Loads proto/schemas/<name> from the source tree (SourceDir()).
nlohmann::json LoadSchema(const std::string& name);

// The list of violations ("#/uptime_s: expected number"), empty when valid.
std::vector<std::string> ValidateAgainstSchema(const nlohmann::json& value,
                                               const nlohmann::json& schema);

}  // namespace ltnav::test
