#pragma once

// Clang's thread-safety analysis (-Wthread-safety): which mutex guards
// which member, and which functions must (or must not) hold it, written
// where the compiler checks them instead of in comments. Under GCC, the
// build's compiler, every macro is empty and Mutex is a plain std::mutex;
// the `lint.thread_safety` test runs clang over the annotated files
// (tests/README.md, tests/lint/thread_safety_test.sh).
//
//   mutable Mutex mu_;
//   int count_ LTNAV_GUARDED_BY(mu_) = 0;
//   void Bump() LTNAV_REQUIRES(mu_);    // caller holds mu_
//   int Read() const LTNAV_EXCLUDES(mu_) { MutexLock lock(mu_); return count_;
//   }
//
// A condition variable waits through MutexLock::Wait / WaitFor (a
// std::condition_variable_any with a stop token for a std::jthread); the
// predicate reads guarded members, so it says it holds the lock:
//   lock.Wait(cv_, [&]() LTNAV_REQUIRES(mu_) { return count_ > 0; });

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <stop_token>
#include <utility>

#if defined(__clang__)
#define LTNAV_THREAD_ANNOTATION(x) __attribute__((x))
#else
#define LTNAV_THREAD_ANNOTATION(x)
#endif

#define LTNAV_CAPABILITY(x) LTNAV_THREAD_ANNOTATION(capability(x))
#define LTNAV_SCOPED_CAPABILITY LTNAV_THREAD_ANNOTATION(scoped_lockable)
#define LTNAV_GUARDED_BY(x) LTNAV_THREAD_ANNOTATION(guarded_by(x))
#define LTNAV_PT_GUARDED_BY(x) LTNAV_THREAD_ANNOTATION(pt_guarded_by(x))
#define LTNAV_REQUIRES(...) \
  LTNAV_THREAD_ANNOTATION(requires_capability(__VA_ARGS__))
#define LTNAV_EXCLUDES(...) LTNAV_THREAD_ANNOTATION(locks_excluded(__VA_ARGS__))
#define LTNAV_ACQUIRE(...) \
  LTNAV_THREAD_ANNOTATION(acquire_capability(__VA_ARGS__))
#define LTNAV_RELEASE(...) \
  LTNAV_THREAD_ANNOTATION(release_capability(__VA_ARGS__))
#define LTNAV_TRY_ACQUIRE(...) \
  LTNAV_THREAD_ANNOTATION(try_acquire_capability(__VA_ARGS__))
#define LTNAV_NO_THREAD_SAFETY_ANALYSIS \
  LTNAV_THREAD_ANNOTATION(no_thread_safety_analysis)

namespace ltnav {

// std::mutex, as a capability the analysis tracks.
class LTNAV_CAPABILITY("mutex") Mutex {
 public:
  void lock() LTNAV_ACQUIRE() { mu_.lock(); }
  void unlock() LTNAV_RELEASE() { mu_.unlock(); }
  bool try_lock() LTNAV_TRY_ACQUIRE(true) { return mu_.try_lock(); }

 private:
  friend class MutexLock;
  std::mutex mu_;
};

// Holds a Mutex for its scope (std::lock_guard); waits on a condition
// variable with the mutex held around the predicate.
class LTNAV_SCOPED_CAPABILITY MutexLock {
 public:
  explicit MutexLock(Mutex& mu) LTNAV_ACQUIRE(mu) : lock_(mu.mu_) {}
  ~MutexLock() LTNAV_RELEASE() {}
  MutexLock(const MutexLock&) = delete;
  MutexLock& operator=(const MutexLock&) = delete;

  template <class Predicate>
  void Wait(std::condition_variable& cv, Predicate ready) {
    cv.wait(lock_, ready);
  }
  // False when `timeout` passed with `ready` still false.
  template <class Rep, class Period, class Predicate>
  bool WaitFor(std::condition_variable& cv,
               std::chrono::duration<Rep, Period> timeout, Predicate ready) {
    return cv.wait_for(lock_, timeout, ready);
  }
  // As above, and returns early (`ready()`, then) once `stop` is requested.
  template <class Rep, class Period, class Predicate>
  bool WaitFor(std::condition_variable_any& cv, std::stop_token stop,
               std::chrono::duration<Rep, Period> timeout, Predicate ready) {
    return cv.wait_for(lock_, std::move(stop), timeout, ready);
  }

 private:
  std::unique_lock<std::mutex> lock_;
};

}  // namespace ltnav
