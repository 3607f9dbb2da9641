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
// When stderr is the systemd journal's stream, the line is instead
// "<N><level> <component>: <message>": N is the syslog priority journald
// files it under (see JournalPrefix), and the journal keeps the time.
void LogLine(LogLevel level, std::string_view component,
             std::string_view message);

// True when this process's stderr is a journald stream: $JOURNAL_STREAM
// ("DEVICE:INODE", set by systemd) names the file stderr is open on. A child
// whose stderr was redirected inherits the variable but not the stream, so
// the device and inode must match. Read once, on first use.
bool StderrIsJournal();
// The same test for any variable value and descriptor.
bool JournalStreamMatches(const char* journal_stream, int fd);

// "<3>" (error), "<4>" (warn), "<6>" (info), "<7>" (debug, trace): the
// priority prefix journald reads at the start of a line (sd-daemon(3)).
std::string_view SyslogPrefix(LogLevel level);
// SyslogPrefix(level) when stderr is the journal, else "": for messages
// written to stderr without LogLine ("ltnav serve: cannot listen ...").
std::string_view JournalPrefix(LogLevel level);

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
#define LTNAV_LOG(level, component)                                            \
  if (!::ltnav::server::LogEnabled(::ltnav::server::LogLevel::level)) {        \
  } else                                                                       \
    ::ltnav::server::LogMessage(::ltnav::server::LogLevel::level, (component)) \
        .stream()
