#include "server/runtime/library_service.h"

namespace ltnav::server::runtime {

engine::Result<std::unique_ptr<LibraryService>> LibraryService::Open(
    const std::string& path, std::function<int64_t()> now_unix_ms) {
  engine::Result<std::unique_ptr<db::Database>> database = db::Database::Open(path);
  if (!database) return database.error();
  return std::unique_ptr<LibraryService>(
      new LibraryService(std::move(*database), std::move(now_unix_ms)));
}

LibraryService::LibraryService(std::unique_ptr<db::Database> database,
                               std::function<int64_t()> now_unix_ms)
    : database_(std::move(database)),
      library_(std::make_unique<db::RouteLibrary>(*database_, std::move(now_unix_ms))) {}

void LibraryService::Acquire(int64_t route_id, const std::string& user) {
  std::lock_guard lock(usage_mu_);
  auto& [who, count] = usage_[route_id];
  if (count == 0) who = user;
  ++count;
}

void LibraryService::Release(int64_t route_id) {
  std::lock_guard lock(usage_mu_);
  auto it = usage_.find(route_id);
  if (it == usage_.end()) return;
  if (--it->second.second <= 0) usage_.erase(it);
}

std::string LibraryService::UsedBy(int64_t route_id) const {
  std::lock_guard lock(usage_mu_);
  auto it = usage_.find(route_id);
  return it == usage_.end() ? std::string() : it->second.first;
}

engine::Status LibraryService::CheckNotInUse(int64_t route_id,
                                             const std::string& action) const {
  const std::string user = UsedBy(route_id);
  if (user.empty()) return engine::OkStatus();
  return engine::FailedPrecondition("cannot " + action + " route " +
                                    std::to_string(route_id) + ": it is in use by " + user);
}

}  // namespace ltnav::server::runtime
