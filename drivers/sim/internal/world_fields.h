#pragma once

// Private to drivers/sim: the reader of one JSON object of a world file
// (world.cc). The first error wins and is kept in `error`; later reads
// return fallbacks, so a parser reads straight through and checks once at
// the end. Every error names the field, the value and the rule, with the
// field's JSON Pointer.

#include <Eigen/Core>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "engine/common/result.h"

namespace ltnav::drivers::sim::internal {

// One generator may not expand into more points than this: a typo in a
// density must not eat the robot's memory.
inline constexpr int64_t kMaxPointsPerGenerator = 100000;

// What a number must be.
enum class Rule { kAny, kPositive, kNonNegative, kUnit };

class Fields {
 public:
  using json = nlohmann::json;

  // `object` (an error unless it is a JSON object) at `pointer`; the first
  // error of this and of every Fields sharing `error` is kept there.
  Fields(const json& object, std::string pointer,
         std::optional<engine::Error>& error);

  const std::string& pointer() const { return pointer_; }
  std::string Ptr(const std::string& key) const { return pointer_ + "/" + key; }
  bool ok() const { return !error_.has_value(); }

  // Records an error, unless there is one already.
  void Fail(std::string message, std::string pointer);

  // The value at `key`, nullptr when absent (an error if `required`).
  const json* Get(const std::string& key, bool required);
  // Without a fallback the field is required.
  double Number(const std::string& key, std::optional<double> fallback,
                Rule rule = Rule::kAny);
  // An integer in [1, kMaxPointsPerGenerator].
  int64_t Count(const std::string& key, std::optional<int64_t> fallback);
  std::string String(const std::string& key,
                     std::optional<std::string> fallback);
  bool Bool(const std::string& key, bool fallback);
  // `v` as `n` finite numbers; `name` and `pointer` for the error.
  Eigen::VectorXd Vector(const json& v, size_t n, const std::string& name,
                         const std::string& pointer);
  Eigen::Vector2d Vec2(const std::string& key,
                       std::optional<Eigen::Vector2d> fallback = {});
  Eigen::Vector3d Vec3(const std::string& key);
  // At least `min_points` [x, y] points, no point repeating the previous.
  std::vector<Eigen::Vector2d> Polyline(const std::string& key,
                                        size_t min_points);
  // An array (possibly empty unless `min_items` > 0), or nullptr.
  const json* Array(const std::string& key, bool required, size_t min_items);
  // An error for the first field nobody read.
  void Finish();

 private:
  std::string Where() const {
    return pointer_.empty() ? "the world" : pointer_;
  }

  const json& object_;
  std::string pointer_;
  std::optional<engine::Error>& error_;
  std::set<std::string> used_;
};

}  // namespace ltnav::drivers::sim::internal
