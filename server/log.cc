#include "server/log.h"

#include <sys/stat.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>

#include "engine/common/thread_annotations.h"

namespace ltnav::server {
namespace {

std::atomic<LogLevel> g_level{LogLevel::kInfo};
// Held while a line goes to stderr, so the lines of concurrent threads never
// interleave. What it guards is the stream, which cannot carry an annotation
// itself: the log reaches it only through LockedStderr(), which requires it.
Mutex g_write_mutex;

std::FILE* LockedStderr() LTNAV_REQUIRES(g_write_mutex) { return stderr; }

constexpr std::string_view kNames[] = {"trace", "debug", "info",
                                       "warn",  "error", "off"};

// One whole line ("\n" added) to stderr, flushed.
void WriteLine(std::string line) LTNAV_EXCLUDES(g_write_mutex) {
  line.push_back('\n');
  MutexLock lock(g_write_mutex);
  std::FILE* out = LockedStderr();
  std::fwrite(line.data(), 1, line.size(), out);
  std::fflush(out);
}

// "level component: message", the level padded to 5 columns.
std::string LevelComponentMessage(LogLevel level, std::string_view component,
                                  std::string_view message) {
  std::string line(LogLevelName(level));
  if (line.size() < 5) line.resize(5, ' ');
  line += ' ';
  line += component;
  line += ": ";
  line += message;
  return line;
}

}  // namespace

engine::Result<LogLevel> ParseLogLevel(std::string_view name) {
  for (size_t i = 0; i < std::size(kNames); ++i) {
    if (kNames[i] == name) return static_cast<LogLevel>(i);
  }
  return engine::InvalidArgument(
      "log level must be one of trace, debug, info, warn, error, off, got '" +
      std::string(name) + "'");
}

std::string_view LogLevelName(LogLevel level) {
  return kNames[static_cast<size_t>(level)];
}

void SetLogLevel(LogLevel level) { g_level.store(level); }

bool LogEnabled(LogLevel level) {
  return level != LogLevel::kOff && level >= g_level.load();
}

bool JournalStreamMatches(const char* journal_stream, int fd) {
  if (journal_stream == nullptr) return false;
  unsigned long long device = 0;
  unsigned long long inode = 0;
  char end = 0;
  if (std::sscanf(journal_stream, "%llu:%llu%c", &device, &inode, &end) != 2)
    return false;
  struct stat st {};
  if (fstat(fd, &st) != 0) return false;
  return static_cast<unsigned long long>(st.st_dev) == device &&
         static_cast<unsigned long long>(st.st_ino) == inode;
}

bool StderrIsJournal() {
  static const bool journal =
      JournalStreamMatches(std::getenv("JOURNAL_STREAM"), 2);
  return journal;
}

std::string_view SyslogPrefix(LogLevel level) {
  switch (level) {
    case LogLevel::kTrace:
    case LogLevel::kDebug:
      return "<7>";
    case LogLevel::kInfo:
      return "<6>";
    case LogLevel::kWarn:
      return "<4>";
    case LogLevel::kError:
    case LogLevel::kOff:
      break;
  }
  return "<3>";
}

std::string_view JournalPrefix(LogLevel level) {
  return StderrIsJournal() ? SyslogPrefix(level) : std::string_view();
}

void LogLine(LogLevel level, std::string_view component,
             std::string_view message) {
  if (StderrIsJournal()) {
    WriteLine(std::string(SyslogPrefix(level)) +
              LevelComponentMessage(level, component, message));
    return;
  }
  const auto now = std::chrono::system_clock::now();
  const std::time_t seconds = std::chrono::system_clock::to_time_t(now);
  const int millis =
      static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(
                           now.time_since_epoch())
                           .count() %
                       1000);
  std::tm utc{};
  gmtime_r(&seconds, &utc);
  char stamp[32];
  std::strftime(stamp, sizeof(stamp), "%Y-%m-%dT%H:%M:%S", &utc);

  char millis_z[16];
  std::snprintf(millis_z, sizeof(millis_z), ".%03dZ ", millis);
  WriteLine(std::string(stamp) + millis_z +
            LevelComponentMessage(level, component, message));
}

}  // namespace ltnav::server
