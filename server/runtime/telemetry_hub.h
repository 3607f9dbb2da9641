#pragma once

// Fans telemetry out from the robot loop to stream clients (server/README.md,
// Beast's chat pattern): Publish() copies the subscriber list under the lock
// and delivers outside it; each subscriber queues and returns at once, so a
// slow client never slows the loop or the other clients. A message is
// serialised once and shared by every subscriber. Thread-safe.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "engine/common/thread_annotations.h"

namespace ltnav::server::runtime {

// One serialised stream message and the topic it belongs to.
struct StreamMessage {
  std::string topic;  // "telemetry", "events", "truth", ...
  std::string json;
};

class TelemetrySubscriber {
 public:
  virtual ~TelemetrySubscriber() = default;
  // Called on the publisher's thread; must queue and return, never block.
  virtual void Deliver(const std::shared_ptr<const StreamMessage>& message) = 0;
};

class TelemetryHub {
 public:
  // `now_unix_ms` (the wall clock; default the system clock) stamps every
  // published message: Publish adds "stamp_unix_ms" to each JSON object.
  explicit TelemetryHub(std::function<int64_t()> now_unix_ms = {});
  int64_t NowUnixMillis() const { return now_unix_ms_(); }

  // The hub holds `subscriber` weakly: it is dropped once it expires.
  void Subscribe(const std::shared_ptr<TelemetrySubscriber>& subscriber);
  void Unsubscribe(const TelemetrySubscriber* subscriber);

  // Delivers to every live subscriber, the JSON object stamped with
  // "stamp_unix_ms" first (one clock for every topic and publisher). Never
  // blocks on a subscriber.
  void Publish(std::shared_ptr<const StreamMessage> message);

  size_t subscriber_count() const;
  uint64_t published() const;

 private:
  std::function<int64_t()> now_unix_ms_;
  mutable Mutex mu_;
  std::vector<std::weak_ptr<TelemetrySubscriber>> subscribers_
      LTNAV_GUARDED_BY(mu_);
  uint64_t published_ LTNAV_GUARDED_BY(mu_) = 0;
};

}  // namespace ltnav::server::runtime
