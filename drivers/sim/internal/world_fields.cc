#include "drivers/sim/internal/world_fields.h"

#include <cmath>

#include "engine/common/validate.h"

namespace ltnav::drivers::sim::internal {

using engine::FormatNumber;
using json = nlohmann::json;

Fields::Fields(const json& object, std::string pointer,
               std::optional<engine::Error>& error)
    : object_(object), pointer_(std::move(pointer)), error_(error) {
  if (!object_.is_object()) {
    Fail(Where() + " must be an object, got " + object_.dump(), pointer_);
  }
}

void Fields::Fail(std::string message, std::string pointer) {
  if (!error_)
    error_ = engine::InvalidArgument(std::move(message), std::move(pointer));
}

const json* Fields::Get(const std::string& key, bool required) {
  if (!ok() || !object_.is_object()) return nullptr;
  used_.insert(key);
  const auto it = object_.find(key);
  if (it == object_.end()) {
    if (required) Fail(key + " is required", Ptr(key));
    return nullptr;
  }
  return &*it;
}

double Fields::Number(const std::string& key, std::optional<double> fallback,
                      Rule rule) {
  const json* v = Get(key, !fallback.has_value());
  if (v == nullptr) return fallback.value_or(0.0);
  if (!v->is_number()) {
    Fail(key + " must be a number, got " + v->dump(), Ptr(key));
    return fallback.value_or(0.0);
  }
  const double x = v->get<double>();
  const char* broken = nullptr;
  if (rule == Rule::kPositive && !(x > 0.0)) broken = "> 0";
  if (rule == Rule::kNonNegative && !(x >= 0.0)) broken = ">= 0";
  if (rule == Rule::kUnit && !(x > 0.0 && x <= 1.0)) broken = "in (0, 1]";
  if (broken != nullptr) {
    Fail(key + " must be " + broken + ", got " + FormatNumber(x), Ptr(key));
  }
  return x;
}

int64_t Fields::Count(const std::string& key, std::optional<int64_t> fallback) {
  const json* v = Get(key, !fallback.has_value());
  if (v == nullptr) return fallback.value_or(0);
  if (!v->is_number_integer() || v->get<int64_t>() < 1 ||
      v->get<int64_t>() > kMaxPointsPerGenerator) {
    Fail(key + " must be an integer in [1, " +
             std::to_string(kMaxPointsPerGenerator) + "], got " + v->dump(),
         Ptr(key));
    return fallback.value_or(0);
  }
  return v->get<int64_t>();
}

std::string Fields::String(const std::string& key,
                           std::optional<std::string> fallback) {
  const json* v = Get(key, !fallback.has_value());
  if (v == nullptr) return fallback.value_or("");
  if (!v->is_string()) {
    Fail(key + " must be a string, got " + v->dump(), Ptr(key));
    return "";
  }
  return v->get<std::string>();
}

bool Fields::Bool(const std::string& key, bool fallback) {
  const json* v = Get(key, false);
  if (v == nullptr) return fallback;
  if (!v->is_boolean()) {
    Fail(key + " must be true or false, got " + v->dump(), Ptr(key));
    return fallback;
  }
  return v->get<bool>();
}

Eigen::VectorXd Fields::Vector(const json& v, size_t n, const std::string& name,
                               const std::string& pointer) {
  Eigen::VectorXd out = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(n));
  bool good = v.is_array() && v.size() == n;
  for (size_t i = 0; good && i < n; ++i) {
    good = v[i].is_number() && std::isfinite(v[i].get<double>());
    if (good) out[static_cast<Eigen::Index>(i)] = v[i].get<double>();
  }
  if (!good) {
    Fail(name + " must be an array of " + std::to_string(n) +
             " finite numbers, got " + v.dump(),
         pointer);
  }
  return out;
}

Eigen::Vector2d Fields::Vec2(const std::string& key,
                             std::optional<Eigen::Vector2d> fallback) {
  const json* v = Get(key, !fallback.has_value());
  if (v == nullptr) return fallback.value_or(Eigen::Vector2d::Zero());
  return Vector(*v, 2, key, Ptr(key));
}

Eigen::Vector3d Fields::Vec3(const std::string& key) {
  const json* v = Get(key, true);
  if (v == nullptr) return Eigen::Vector3d::Zero();
  return Vector(*v, 3, key, Ptr(key));
}

std::vector<Eigen::Vector2d> Fields::Polyline(const std::string& key,
                                              size_t min_points) {
  std::vector<Eigen::Vector2d> out;
  const json* v = Get(key, true);
  if (v == nullptr) return out;
  if (!v->is_array() || v->size() < min_points) {
    Fail(key + " must be an array of at least " + std::to_string(min_points) +
             " [x, y] points, got " + v->dump(),
         Ptr(key));
    return out;
  }
  for (size_t i = 0; i < v->size() && ok(); ++i) {
    const std::string p = Ptr(key) + "/" + std::to_string(i);
    out.push_back(Vector((*v)[i], 2, key + "[" + std::to_string(i) + "]", p));
    if (ok() && i > 0 && (out[i] - out[i - 1]).norm() == 0.0) {
      Fail(key + "[" + std::to_string(i) + "] repeats the previous point", p);
    }
  }
  return out;
}

const json* Fields::Array(const std::string& key, bool required,
                          size_t min_items) {
  const json* v = Get(key, required);
  if (v == nullptr) return nullptr;
  if (!v->is_array() || v->size() < min_items) {
    Fail(key + " must be an array of at least " + std::to_string(min_items) +
             " items, got " + v->dump().substr(0, 60),
         Ptr(key));
    return nullptr;
  }
  return v;
}

void Fields::Finish() {
  if (!ok() || !object_.is_object()) return;
  for (const auto& [key, value] : object_.items()) {
    if (used_.count(key) == 0) {
      Fail("unknown field '" + key + "'", Ptr(key));
      return;
    }
  }
}

}  // namespace ltnav::drivers::sim::internal
