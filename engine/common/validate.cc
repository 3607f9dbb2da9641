#include "engine/common/validate.h"

#include <charconv>
#include <cmath>
#include <system_error>

namespace ltnav::engine {

std::string FormatNumber(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0.0 ? "inf" : "-inf";
  char buffer[32];
  const std::to_chars_result r =
      std::to_chars(buffer, buffer + sizeof(buffer), v);
  LTNAV_CHECK(r.ec == std::errc()) << "to_chars of a double failed";
  return std::string(buffer, r.ptr);
}

bool Range::Contains(double v) const {
  const bool above = lo_open ? v > lo : v >= lo;
  const bool below = hi_open ? v < hi : v <= hi;
  return above && below;  // false for NaN
}

std::string Range::Text() const {
  std::string text = lo_open ? "(" : "[";
  text += lo_text.empty() ? FormatNumber(lo) : std::string(lo_text);
  text += ", ";
  text += hi_text.empty() ? FormatNumber(hi) : std::string(hi_text);
  text += hi_open ? ")" : "]";
  return text;
}

std::string FieldPointer(std::string_view field) {
  std::string pointer = "/";
  for (char c : field) pointer += c == '.' ? '/' : c;
  return pointer;
}

Error Violation(std::string_view field, std::string_view rule,
                std::string_view got) {
  std::string message(field);
  message += " must be ";
  message += rule;
  message += ", got ";
  message += got;
  return InvalidArgument(std::move(message), FieldPointer(field));
}

Status RequireFinite(std::string_view field, double v) {
  return Require(std::isfinite(v), field, "finite", v);
}

Status RequirePositive(std::string_view field, double v) {
  if (Status s = RequireFinite(field, v); !s) return s;
  return Require(v > 0.0, field, "> 0", v);
}

Status RequireNonNegative(std::string_view field, double v) {
  if (Status s = RequireFinite(field, v); !s) return s;
  return Require(v >= 0.0, field, ">= 0", v);
}

Status RequireInRange(std::string_view field, double v, const Range& range) {
  return Require(range.Contains(v), field, "in " + range.Text(), v);
}

namespace internal {

Status RequireAtLeastDouble(std::string_view field, double v, double min) {
  if (Status s = RequireFinite(field, v); !s) return s;
  return Require(v >= min, field, ">= " + FormatNumber(min), v);
}

Status RequireAtLeastInteger(std::string_view field, std::intmax_t v,
                             std::intmax_t min) {
  return Require(v >= min, field, ">= " + FormatNumber(min), v);
}

Status RequireIntegerInRange(std::string_view field, std::intmax_t v,
                             std::intmax_t lo, std::intmax_t hi) {
  return Require(v >= lo && v <= hi, field,
                 "in [" + FormatNumber(lo) + ", " + FormatNumber(hi) + "]", v);
}

}  // namespace internal

Status FirstError(std::initializer_list<Status> checks) {
  for (const Status& s : checks) {
    if (!s) return s;
  }
  return OkStatus();
}

Status Nested(std::string_view parent, Status status) {
  if (status) return status;
  Error error = status.error();
  error.message = std::string(parent) + "." + error.message;
  error.pointer = FieldPointer(parent) + error.pointer;
  return error;
}

}  // namespace ltnav::engine
