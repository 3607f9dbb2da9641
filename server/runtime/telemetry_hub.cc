#include "server/runtime/telemetry_hub.h"

#include <algorithm>
#include <chrono>
#include <utility>

namespace ltnav::server::runtime {

TelemetryHub::TelemetryHub(std::function<int64_t()> now_unix_ms)
    : now_unix_ms_(std::move(now_unix_ms)) {
  if (!now_unix_ms_) {
    now_unix_ms_ = [] {
      return static_cast<int64_t>(
          std::chrono::duration_cast<std::chrono::milliseconds>(
              std::chrono::system_clock::now().time_since_epoch())
              .count());
    };
  }
}

void TelemetryHub::Subscribe(
    const std::shared_ptr<TelemetrySubscriber>& subscriber) {
  MutexLock lock(mu_);
  subscribers_.push_back(subscriber);
}

void TelemetryHub::Unsubscribe(const TelemetrySubscriber* subscriber) {
  MutexLock lock(mu_);
  std::erase_if(subscribers_, [subscriber](const auto& weak) {
    const auto strong = weak.lock();
    return !strong || strong.get() == subscriber;
  });
}

void TelemetryHub::Publish(std::shared_ptr<const StreamMessage> message) {
  // A serialised object gets its stamp spliced in after the '{' (no re-parse).
  if (!message->json.empty() && message->json.front() == '{' &&
      message->json.compare(1, 16, "\"stamp_unix_ms\":") != 0) {
    const std::string rest = message->json.substr(1);
    message = std::make_shared<const StreamMessage>(StreamMessage{
        message->topic, "{\"stamp_unix_ms\":" + std::to_string(now_unix_ms_()) +
                            (rest.empty() || rest.front() == '}' ? "" : ",") +
                            rest});
  }
  std::vector<std::shared_ptr<TelemetrySubscriber>> live;
  {
    MutexLock lock(mu_);
    ++published_;
    live.reserve(subscribers_.size());
    std::erase_if(subscribers_, [&live](const auto& weak) {
      auto strong = weak.lock();
      if (!strong) return true;
      live.push_back(std::move(strong));
      return false;
    });
  }
  for (const auto& subscriber : live) subscriber->Deliver(message);
}

size_t TelemetryHub::subscriber_count() const {
  MutexLock lock(mu_);
  return static_cast<size_t>(
      std::count_if(subscribers_.begin(), subscribers_.end(),
                    [](const auto& weak) { return !weak.expired(); }));
}

uint64_t TelemetryHub::published() const {
  MutexLock lock(mu_);
  return published_;
}

}  // namespace ltnav::server::runtime
