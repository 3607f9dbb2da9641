#pragma once

// Expected failures as values (engine/README.md): a Result<T> holds either a T
// or an Error that says what went wrong, which value and which rule. Bugs are
// not Results: they stop the program through LTNAV_CHECK
// (engine/common/check.h).

#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>

#include "engine/common/check.h"

namespace ltnav::engine {

// Codes as Abseil advises: retry may help -> kUnavailable; the state must be
// fixed first -> kFailedPrecondition; the caller's value is wrong ->
// kInvalidArgument.
enum class ErrorCode {
  kInvalidArgument,
  kNotFound,
  kFailedPrecondition,
  kUnavailable,
  kDeadlineExceeded,
  kInternal,
};

std::string_view ErrorCodeName(ErrorCode code);

struct Error {
  ErrorCode code = ErrorCode::kInternal;
  std::string message;  // lower-case, no final period: what, which value, rule
  std::string pointer;  // JSON Pointer of the offending field, "" when none
};

inline Error InvalidArgument(std::string message, std::string pointer = {}) {
  return Error{ErrorCode::kInvalidArgument, std::move(message),
               std::move(pointer)};
}
inline Error NotFound(std::string message) {
  return Error{ErrorCode::kNotFound, std::move(message), {}};
}
inline Error FailedPrecondition(std::string message) {
  return Error{ErrorCode::kFailedPrecondition, std::move(message), {}};
}
inline Error Unavailable(std::string message) {
  return Error{ErrorCode::kUnavailable, std::move(message), {}};
}
inline Error Internal(std::string message) {
  return Error{ErrorCode::kInternal, std::move(message), {}};
}

// T or Error, with the names of std::expected (which g++ 12 lacks).
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : storage_(std::move(value)) {}      // NOLINT: implicit
  Result(Error error) : storage_(std::move(error)) {}  // NOLINT: implicit

  bool has_value() const { return storage_.index() == 0; }
  explicit operator bool() const { return has_value(); }

  T& value() & {
    LTNAV_CHECK(has_value()) << "value() of an error: " << error_message();
    return std::get<0>(storage_);
  }
  const T& value() const& {
    LTNAV_CHECK(has_value()) << "value() of an error: " << error_message();
    return std::get<0>(storage_);
  }
  T&& value() && {
    LTNAV_CHECK(has_value()) << "value() of an error: " << error_message();
    return std::get<0>(std::move(storage_));
  }
  const Error& error() const {
    LTNAV_CHECK(!has_value()) << "error() of a value";
    return std::get<1>(storage_);
  }
  T value_or(T fallback) const {
    return has_value() ? std::get<0>(storage_) : std::move(fallback);
  }

  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

 private:
  std::string error_message() const {
    return has_value() ? std::string() : std::get<1>(storage_).message;
  }
  std::variant<T, Error> storage_;
};

template <>
class [[nodiscard]] Result<void> {
 public:
  Result() = default;
  Result(Error error) : error_(std::move(error)) {}  // NOLINT: implicit

  bool has_value() const { return !error_.has_value(); }
  explicit operator bool() const { return has_value(); }
  void value() const {
    LTNAV_CHECK(has_value()) << "value() of an error: " << error_->message;
  }
  const Error& error() const {
    LTNAV_CHECK(!has_value()) << "error() of a value";
    return *error_;
  }

 private:
  std::optional<Error> error_;
};

using Status = Result<void>;

inline Status OkStatus() { return Status(); }

}  // namespace ltnav::engine
