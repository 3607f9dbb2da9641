#pragma once

// A bounded multi-producer queue that never blocks (server/README.md): commands
// into the robot loop refuse when full (the API answers 503); telemetry to a
// slow client drops its oldest sample instead. Thread-safe.

#include <cstddef>
#include <deque>
#include <optional>
#include <utility>

#include "engine/common/check.h"
#include "engine/common/thread_annotations.h"

namespace ltnav::server::runtime {

template <typename T>
class BoundedQueue {
 public:
  explicit BoundedQueue(size_t capacity) : capacity_(capacity) {
    LTNAV_CHECK(capacity > 0) << "queue capacity 0";
  }
  BoundedQueue(const BoundedQueue&) = delete;
  BoundedQueue& operator=(const BoundedQueue&) = delete;

  // Adds `value` unless the queue is full; false when it was refused.
  bool TryPush(T value) {
    MutexLock lock(mu_);
    if (items_.size() >= capacity_) {
      ++refused_;
      return false;
    }
    items_.push_back(std::move(value));
    return true;
  }

  // Adds `value`, dropping the oldest item when full. Returns how many were
  // dropped (0 or 1).
  size_t PushDropOldest(T value) {
    MutexLock lock(mu_);
    size_t dropped = 0;
    if (items_.size() >= capacity_) {
      items_.pop_front();
      dropped = 1;
      ++dropped_;
    }
    items_.push_back(std::move(value));
    return dropped;
  }

  // The oldest item, or nullopt when empty. Never waits.
  std::optional<T> TryPop() {
    MutexLock lock(mu_);
    if (items_.empty()) return std::nullopt;
    T value = std::move(items_.front());
    items_.pop_front();
    return value;
  }

  size_t size() const {
    MutexLock lock(mu_);
    return items_.size();
  }
  size_t capacity() const { return capacity_; }
  // Totals since construction.
  uint64_t refused() const {
    MutexLock lock(mu_);
    return refused_;
  }
  uint64_t dropped() const {
    MutexLock lock(mu_);
    return dropped_;
  }

 private:
  const size_t capacity_;
  mutable Mutex mu_;
  std::deque<T> items_ LTNAV_GUARDED_BY(mu_);
  uint64_t refused_ LTNAV_GUARDED_BY(mu_) = 0;
  uint64_t dropped_ LTNAV_GUARDED_BY(mu_) = 0;
};

}  // namespace ltnav::server::runtime
