#pragma once

// The rules every Options::Validate() checks, written once, with one number
// format. Each Require* returns OkStatus() or an InvalidArgument whose message
// is "<field> must be <rule>, got <value>" and whose pointer is "/<field>"
// (a '.' in the field becomes a '/': "zinf.min_matches" ->
// "/zinf/min_matches").
//
//   return FirstError({
//       RequirePositive("bearing_noise_rad", bearing_noise_rad),
//       RequireAtLeast("min_matches", min_matches, 4),
//       RequireInRange("confidence", confidence, Open(0.0, 1.0)),
//   });
//
// Floating-point rules reject NaN and ±infinity first ("must be finite, got
// inf"), so a rule never has to be written so that NaN fails. Integer rules
// take any integer type.

#include <concepts>
#include <cstdint>
#include <initializer_list>
#include <string>
#include <string_view>
#include <type_traits>

#include "engine/common/result.h"

namespace ltnav::engine {

// A number as a message shows it: the shortest text that reads back as the
// same double ("0.1", "-3e-07", "1e+06", "70000", "nan", "inf").
std::string FormatNumber(double v);
template <std::integral T>
std::string FormatNumber(T v) {
  return std::to_string(v);
}

// An interval of doubles, with how its ends print when they are not plain
// numbers (Closed(0.0, kPi).Shown("0", "π")).
struct Range {
  double lo = 0.0;
  double hi = 0.0;
  bool lo_open = false;
  bool hi_open = false;
  std::string_view lo_text;  // "" -> FormatNumber(lo)
  std::string_view hi_text;  // "" -> FormatNumber(hi)

  bool Contains(double v) const;
  std::string Text() const;  // "[0, π/2)"
  Range Shown(std::string_view lo_as, std::string_view hi_as) const {
    Range r = *this;
    r.lo_text = lo_as;
    r.hi_text = hi_as;
    return r;
  }
};
inline Range Closed(double lo, double hi) {
  return {lo, hi, false, false, {}, {}};
}
inline Range Open(double lo, double hi) { return {lo, hi, true, true, {}, {}}; }
inline Range OpenClosed(double lo, double hi) {
  return {lo, hi, true, false, {}, {}};
}
inline Range ClosedOpen(double lo, double hi) {
  return {lo, hi, false, true, {}, {}};
}

// "/a/b" for "a.b".
std::string FieldPointer(std::string_view field);

// The error for a rule that does not hold: "<field> must be <rule>, got
// <value>", pointer FieldPointer(field). For the rules below and for one-off
// rules ("> min_range_m").
Error Violation(std::string_view field, std::string_view rule,
                std::string_view got);
template <typename T>
requires std::is_arithmetic_v<T> Error Violation(std::string_view field,
                                                 std::string_view rule, T got) {
  return Violation(field, rule, std::string_view(FormatNumber(got)));
}

// OkStatus() when `holds`, else Violation(field, rule, got).
template <typename T>
Status Require(bool holds, std::string_view field, std::string_view rule,
               const T& got) {
  if (holds) return OkStatus();
  return Violation(field, rule, got);
}

Status RequireFinite(std::string_view field, double v);
Status RequirePositive(std::string_view field, double v);     // finite, > 0
Status RequireNonNegative(std::string_view field, double v);  // finite, >= 0
Status RequireInRange(std::string_view field, double v, const Range& range);

namespace internal {
Status RequireAtLeastDouble(std::string_view field, double v, double min);
Status RequireAtLeastInteger(std::string_view field, std::intmax_t v,
                             std::intmax_t min);
Status RequireIntegerInRange(std::string_view field, std::intmax_t v,
                             std::intmax_t lo, std::intmax_t hi);
}  // namespace internal

// v >= min; for a double also finite.
template <typename T>
requires std::is_arithmetic_v<T> Status
RequireAtLeast(std::string_view field, T v, std::type_identity_t<T> min) {
  if constexpr (std::is_floating_point_v<T>) {
    return internal::RequireAtLeastDouble(field, v, min);
  } else {
    return internal::RequireAtLeastInteger(field, v, min);
  }
}

// lo <= v <= hi, for integers.
template <std::integral T>
Status RequireInRange(std::string_view field, T v, std::type_identity_t<T> lo,
                      std::type_identity_t<T> hi) {
  return internal::RequireIntegerInRange(field, v, lo, hi);
}

// The first error of `checks` (all evaluated, in order), or OkStatus().
Status FirstError(std::initializer_list<Status> checks);

// A nested options struct's error as its parent reports it: "zinf." before
// the message, "/zinf" before the pointer. OkStatus() stays OkStatus().
Status Nested(std::string_view parent, Status status);

}  // namespace ltnav::engine
