#pragma once

// The server's one route library: the SQLite file of db/, shared by the API
// handlers (io threads) and the operation workers. RouteLibrary is
// thread-compatible, so every use goes through Run(), which holds a mutex;
// a call is short (a save of 10,000 landmarks takes ~10 ms). Never call Run()
// from the robot loop thread: the loop hands its writes to a worker.
//
// It also knows which routes are in use (taught, repeated or part of a
// running mission): pruning, restoring or deleting one of them is a 409.

#include <concepts>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "db/database.h"
#include "db/route_library.h"
#include "engine/common/result.h"
#include "engine/common/thread_annotations.h"

namespace ltnav::server::runtime {

class LibraryService {
 public:
  // Opens (or creates) the file at `path`; `now_unix_ms` stamps records.
  // Run logs a crash left "running" become "aborted" (no repeat runs yet).
  // `read_only`: db::Database::OpenOptions::read_only (every write fails).
  static engine::Result<std::unique_ptr<LibraryService>> Open(
      const std::string& path, std::function<int64_t()> now_unix_ms,
      bool read_only = false);
  LibraryService(const LibraryService&) = delete;
  LibraryService& operator=(const LibraryService&) = delete;

  // Runs `f(library)` under the library's mutex and returns what it returns.
  // A failure because the disk is full or the file read-only is noted for
  // health (storage_failure()).
  template <typename F>
  auto Run(F&& f) LTNAV_EXCLUDES(mu_) {
    MutexLock lock(mu_);
    using R = decltype(f(*library_));
    if constexpr (requires(const R& r) {
                    { r.has_value() } -> std::convertible_to<bool>;
                    { r.error() } -> std::convertible_to<const engine::Error&>;
                  }) {
      R result = f(*library_);
      if (!result.has_value()) NoteFailure(result.error());
      return result;
    } else {
      return f(*library_);  // a plain value: nothing to note
    }
  }

  const db::Database::Info& info() const { return database_->info(); }
  // How many runs Open() marked aborted.
  int aborted_on_open() const { return aborted_on_open_; }

  // The last write refused because the disk is full or the library
  // read-only, within `within_ms` of now; empty when none.
  struct StorageFailure {
    std::string kind;  // "read_only" or "full"
    std::string message;
    int64_t at_unix_ms = 0;
  };
  std::optional<StorageFailure> storage_failure(int64_t within_ms) const;

  // --- Routes in use --------------------------------------------------------
  // Marks `route_id` used by `user` ("repeat", "mission 3", ...); uses nest.
  void Acquire(int64_t route_id, const std::string& user);
  void Release(int64_t route_id);
  // Who uses the route, or empty when nobody does.
  std::string UsedBy(int64_t route_id) const;
  // kFailedPrecondition (→ 409) naming the user when the route is in use.
  engine::Status CheckNotInUse(int64_t route_id,
                               const std::string& action) const;

 private:
  LibraryService(std::unique_ptr<db::Database> database,
                 std::function<int64_t()> now_unix_ms);
  void NoteFailure(const engine::Error& error);

  std::unique_ptr<db::Database> database_;
  Mutex mu_;  // the library and the connection under it: one call at a time
  std::unique_ptr<db::RouteLibrary> library_ LTNAV_PT_GUARDED_BY(mu_);
  std::function<int64_t()> now_unix_ms_;
  int aborted_on_open_ = 0;
  mutable Mutex failure_mu_;
  std::optional<StorageFailure> failure_ LTNAV_GUARDED_BY(failure_mu_);

  mutable Mutex usage_mu_;
  // id → user, count
  std::map<int64_t, std::pair<std::string, int>> usage_
      LTNAV_GUARDED_BY(usage_mu_);
};

// RAII use of a route: acquired on construction, released on destruction.
class RouteUse {
 public:
  RouteUse(LibraryService& service, int64_t route_id, const std::string& user)
      : service_(&service), route_id_(route_id) {
    service_->Acquire(route_id_, user);
  }
  ~RouteUse() {
    if (service_ != nullptr) service_->Release(route_id_);
  }
  RouteUse(RouteUse&& other) noexcept
      : service_(other.service_), route_id_(other.route_id_) {
    other.service_ = nullptr;
  }
  RouteUse& operator=(RouteUse&&) = delete;
  RouteUse(const RouteUse&) = delete;

 private:
  LibraryService* service_;
  int64_t route_id_;
};

}  // namespace ltnav::server::runtime
