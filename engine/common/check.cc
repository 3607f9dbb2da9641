#include "engine/common/check.h"

#include <atomic>
#include <cstdio>
#include <cstdlib>

namespace ltnav::engine {
namespace {

std::atomic<CheckFailureHandler> g_handler{nullptr};

}  // namespace

CheckFailureHandler SetCheckFailureHandler(CheckFailureHandler handler) {
  return g_handler.exchange(handler);
}

namespace internal {

CheckFailure::CheckFailure(const char* file, int line, const char* condition) {
  stream_ << "check failed at " << file << ":" << line << ": " << condition
          << ": ";
}

CheckFailure::~CheckFailure() {
  const std::string message = stream_.str();
  std::fprintf(stderr, "%s\n", message.c_str());
  std::fflush(stderr);
  if (CheckFailureHandler handler = g_handler.load()) handler(message);
  std::abort();
}

}  // namespace internal
}  // namespace ltnav::engine
