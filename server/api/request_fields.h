#pragma once

// One way to read a typed field of a JSON request body. Every reader takes the
// parsed object (ParseJsonObject, json_body.h) and the field's key, and fails
// with kInvalidArgument whose pointer is "/<key>" and whose message says the
// rule and what was sent ("must be an integer in [1, 64], got 3.5"): the
// handler answers it as a 400 problem naming the field (problem.h). A field
// that is absent or null is "not given": an Optional* reader returns its
// fallback, a Require* reader "is required". Numbers of any kind go through
// RequireNumber (json_body.h).

#include <cstdint>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "engine/common/result.h"

namespace ltnav::server::api {

// An integer in [min, max]. A number with a zero fraction counts (3.0 is 3,
// as JSON Schema's "integer" has it); 3.5, 1e300, strings and booleans do not.
engine::Result<std::optional<int64_t>> OptionalInteger(
    const nlohmann::json& object, const std::string& key, int64_t min,
    int64_t max);
engine::Result<int64_t> RequireInteger(const nlohmann::json& object,
                                       const std::string& key, int64_t min,
                                       int64_t max);

// true or false.
engine::Result<bool> OptionalBool(const nlohmann::json& object,
                                  const std::string& key, bool fallback);

// A string (any, including empty; the caller checks its content).
engine::Result<std::string> RequireString(const nlohmann::json& object,
                                          const std::string& key);

// One of `choices`, exactly.
engine::Result<std::string> OptionalChoice(
    const nlohmann::json& object, const std::string& key,
    std::initializer_list<const char*> choices, const std::string& fallback);

}  // namespace ltnav::server::api
