#pragma once

// LTNAV_CHECK(cond) << "context " << value;  — for bugs (broken invariants),
// always on, in every build type. On failure the message goes to stderr, the
// installed handler runs (`ltnav serve` installs one that engages the robot
// base's emergency stop: server/check_stop.h), then the process aborts.
// Expected failures are values (engine/common/result.h), never checks.

#include <sstream>
#include <string>

namespace ltnav::engine {

// Called with the failure message before abort(). Must not return control to
// the failing code; it may be called from any thread.
using CheckFailureHandler = void (*)(const std::string& message);

// Installs `handler` process-wide and returns the previous one (nullptr: none).
CheckFailureHandler SetCheckFailureHandler(CheckFailureHandler handler);

namespace internal {

// Collects the streamed message; its destructor reports and aborts.
class CheckFailure {
 public:
  CheckFailure(const char* file, int line, const char* condition);
  CheckFailure(const CheckFailure&) = delete;
  CheckFailure& operator=(const CheckFailure&) = delete;
  [[noreturn]] ~CheckFailure();

  std::ostream& stream() { return stream_; }

 private:
  std::ostringstream stream_;
};

// Lets the macro be a single expression: `void & stream` has lower
// precedence than `<<`, so the user's message binds first.
struct Voidify {
  void operator&(std::ostream&) {}
};

}  // namespace internal
}  // namespace ltnav::engine

#define LTNAV_CHECK(condition)                               \
  (condition) ? (void)0                                      \
              : ::ltnav::engine::internal::Voidify() &       \
                    ::ltnav::engine::internal::CheckFailure( \
                        __FILE__, __LINE__, #condition)      \
                        .stream()
