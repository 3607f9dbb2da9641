#include "server/runtime/library_service.h"

#include "server/log.h"

namespace ltnav::server::runtime {

engine::Result<std::unique_ptr<LibraryService>> LibraryService::Open(
    const std::string& path, std::function<int64_t()> now_unix_ms,
    bool read_only) {
  engine::Result<std::unique_ptr<db::Database>> database =
      db::Database::Open(path, {.read_only = read_only});
  if (!database) return database.error();
  std::unique_ptr<LibraryService> service(
      new LibraryService(std::move(*database), std::move(now_unix_ms)));
  if (!read_only) {
    // Nothing runs yet: a run still "running" is one a crash cut short.
    const engine::Result<int> aborted = service->Run(
        [](db::RouteLibrary& lib) { return lib.AbortRunningRunLogs(); });
    if (aborted) {
      service->aborted_on_open_ = *aborted;
      if (*aborted > 0) {
        LTNAV_LOG(kWarn, "db")
            << *aborted
            << " run(s) were cut short by the server stopping "
               "unexpectedly; logged aborted";
      }
    } else {
      LTNAV_LOG(kWarn, "db") << aborted.error().message;
    }
  }
  return service;
}

LibraryService::LibraryService(std::unique_ptr<db::Database> database,
                               std::function<int64_t()> now_unix_ms)
    : database_(std::move(database)),
      library_(std::make_unique<db::RouteLibrary>(*database_, now_unix_ms)),
      now_unix_ms_(std::move(now_unix_ms)) {}

void LibraryService::NoteFailure(const engine::Error& error) {
  // db/ words these failures so (kFailedPrecondition, "read-only", "full").
  if (error.code != engine::ErrorCode::kFailedPrecondition) return;
  std::string kind;
  if (error.message.find("read-only") != std::string::npos) {
    kind = "read_only";
  } else if (error.message.find("is full") != std::string::npos) {
    kind = "full";
  } else {
    return;
  }
  MutexLock lock(failure_mu_);
  failure_ = StorageFailure{kind, error.message, now_unix_ms_()};
}

std::optional<LibraryService::StorageFailure> LibraryService::storage_failure(
    int64_t within_ms) const {
  MutexLock lock(failure_mu_);
  if (!failure_ || now_unix_ms_() - failure_->at_unix_ms > within_ms)
    return std::nullopt;
  return failure_;
}

void LibraryService::Acquire(int64_t route_id, const std::string& user) {
  MutexLock lock(usage_mu_);
  auto& [who, count] = usage_[route_id];
  if (count == 0) who = user;
  ++count;
}

void LibraryService::Release(int64_t route_id) {
  MutexLock lock(usage_mu_);
  auto it = usage_.find(route_id);
  if (it == usage_.end()) return;
  if (--it->second.second <= 0) usage_.erase(it);
}

std::string LibraryService::UsedBy(int64_t route_id) const {
  MutexLock lock(usage_mu_);
  auto it = usage_.find(route_id);
  return it == usage_.end() ? std::string() : it->second.first;
}

engine::Status LibraryService::CheckNotInUse(int64_t route_id,
                                             const std::string& action) const {
  const std::string user = UsedBy(route_id);
  if (user.empty()) return engine::OkStatus();
  return engine::FailedPrecondition("cannot " + action + " route " +
                                    std::to_string(route_id) +
                                    ": it is in use by " + user);
}

}  // namespace ltnav::server::runtime
