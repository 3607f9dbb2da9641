#include "server/runtime/telemetry_hub.h"

#include <algorithm>

namespace ltnav::server::runtime {

void TelemetryHub::Subscribe(const std::shared_ptr<TelemetrySubscriber>& subscriber) {
  std::lock_guard<std::mutex> lock(mu_);
  subscribers_.push_back(subscriber);
}

void TelemetryHub::Unsubscribe(const TelemetrySubscriber* subscriber) {
  std::lock_guard<std::mutex> lock(mu_);
  std::erase_if(subscribers_, [subscriber](const auto& weak) {
    const auto strong = weak.lock();
    return !strong || strong.get() == subscriber;
  });
}

void TelemetryHub::Publish(std::shared_ptr<const StreamMessage> message) {
  std::vector<std::shared_ptr<TelemetrySubscriber>> live;
  {
    std::lock_guard<std::mutex> lock(mu_);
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
  std::lock_guard<std::mutex> lock(mu_);
  return static_cast<size_t>(std::count_if(
      subscribers_.begin(), subscribers_.end(),
      [](const auto& weak) { return !weak.expired(); }));
}

uint64_t TelemetryHub::published() const {
  std::lock_guard<std::mutex> lock(mu_);
  return published_;
}

}  // namespace ltnav::server::runtime
