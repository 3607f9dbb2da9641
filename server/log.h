#pragma once

// Leveled logging to stderr for the server process. Thread-safe. Not for the
// robot loop's hot path (it publishes telemetry instead).

#include <sstream>
#include <string>
#include <string_view>

#include "engine/common/result.h"

namespace ltnav::server {

enum class LogLevel { kTrace, kDebug, kInfo, kWarn, kError, kOff };

// Accepts "trace", "debug", "info", "warn", "error", "off".
engine::Result<LogLevel> ParseLogLevel(std::string_view name);
std::string_view LogLevelName(LogLevel level);

void SetLogLevel(LogLevel level);
bool LogEnabled(LogLevel level);

// Writes one line to stderr: "<UTC time> <level> <component>: <message>".
void LogLine(LogLevel level, std::string_view component,
             std::string_view message);

// Collects one message; the destructor writes it.
class LogMessage {
 public:
  LogMessage(LogLevel level, std::string_view component)
      : level_(level), component_(component) {}
  ~LogMessage() { LogLine(level_, component_, stream_.str()); }
  LogMessage(const LogMessage&) = delete;
  LogMessage& operator=(const LogMessage&) = delete;
  std::ostream& stream() { return stream_; }

 private:
  LogLevel level_;
  std::string component_;
  std::ostringstream stream_;
};

}  // namespace ltnav::server

// LTNAV_LOG(kInfo, "http") << "listening on " << url;
#define LTNAV_LOG(level, component)                                    \
  if (!::ltnav::server::LogEnabled(::ltnav::server::LogLevel::level)) { \
  } else                                                               \
    ::ltnav::server::LogMessage(::ltnav::server::LogLevel::level, (component)) \
        .stream()
