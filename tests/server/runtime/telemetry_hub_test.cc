#include "server/runtime/telemetry_hub.h"

#include <gtest/gtest.h>

#include "server/runtime/bounded_queue.h"

namespace ltnav::server::runtime {
namespace {

// A subscriber with a bounded drop-oldest queue, as a stream session has.
class QueueSubscriber : public TelemetrySubscriber {
 public:
  explicit QueueSubscriber(size_t capacity) : queue(capacity) {}
  void Deliver(const std::shared_ptr<const StreamMessage>& m) override {
    queue.PushDropOldest(m);
  }
  BoundedQueue<std::shared_ptr<const StreamMessage>> queue;
};

std::shared_ptr<const StreamMessage> Message(int i) {
  return std::make_shared<const StreamMessage>(
      StreamMessage{"telemetry", "{\"i\":" + std::to_string(i) + "}"});
}

int64_t FixedUnixMillis() { return 1'700'000'000'123; }

TEST(TelemetryHub, EverySubscriberGetsTheSameSharedMessage) {
  TelemetryHub hub(FixedUnixMillis);
  auto a = std::make_shared<QueueSubscriber>(8);
  auto b = std::make_shared<QueueSubscriber>(8);
  hub.Subscribe(a);
  hub.Subscribe(b);

  hub.Publish(Message(1));

  const auto got_a = a->queue.TryPop();
  const auto got_b = b->queue.TryPop();
  ASSERT_TRUE(got_a && got_b);
  EXPECT_EQ(got_a->get(), got_b->get());  // serialised once
  EXPECT_EQ((*got_a)->json, "{\"stamp_unix_ms\":1700000000123,\"i\":1}");
}

TEST(TelemetryHub, StampsEveryObjectWithTheWallClockOnce) {
  int64_t now_ms = 5;
  TelemetryHub hub([&now_ms] { return now_ms; });
  auto a = std::make_shared<QueueSubscriber>(8);
  hub.Subscribe(a);
  hub.Publish(
      std::make_shared<const StreamMessage>(StreamMessage{"events", "{}"}));
  now_ms = 6;
  hub.Publish(std::make_shared<const StreamMessage>(StreamMessage{
      "events", "{\"stamp_unix_ms\":3,\"x\":1}"}));  // stamped already
  hub.Publish(
      std::make_shared<const StreamMessage>(StreamMessage{"raw", "not json"}));
  EXPECT_EQ((*a->queue.TryPop())->json, "{\"stamp_unix_ms\":5}");
  EXPECT_EQ((*a->queue.TryPop())->json, "{\"stamp_unix_ms\":3,\"x\":1}");
  EXPECT_EQ((*a->queue.TryPop())->json, "not json");
}

TEST(TelemetryHub, ASlowSubscriberLosesOldSamplesOnly) {
  TelemetryHub hub(FixedUnixMillis);
  auto slow = std::make_shared<QueueSubscriber>(2);
  auto fast = std::make_shared<QueueSubscriber>(100);
  hub.Subscribe(slow);
  hub.Subscribe(fast);

  for (int i = 0; i < 10; ++i) hub.Publish(Message(i));

  EXPECT_EQ(slow->queue.dropped(), 8u);
  EXPECT_EQ((*slow->queue.TryPop())->json,
            "{\"stamp_unix_ms\":1700000000123,\"i\":8}");
  EXPECT_EQ(fast->queue.size(), 10u);
  EXPECT_EQ(fast->queue.dropped(), 0u);
}

TEST(TelemetryHub, ExpiredAndUnsubscribedClientsAreDropped) {
  TelemetryHub hub;
  auto stays = std::make_shared<QueueSubscriber>(4);
  auto leaves = std::make_shared<QueueSubscriber>(4);
  hub.Subscribe(stays);
  hub.Subscribe(leaves);
  {
    auto gone = std::make_shared<QueueSubscriber>(4);
    hub.Subscribe(gone);
  }
  EXPECT_EQ(hub.subscriber_count(), 2u);

  hub.Unsubscribe(leaves.get());
  hub.Publish(Message(1));

  EXPECT_EQ(hub.subscriber_count(), 1u);
  EXPECT_EQ(stays->queue.size(), 1u);
  EXPECT_EQ(leaves->queue.size(), 0u);
  EXPECT_EQ(hub.published(), 1u);
}

}  // namespace
}  // namespace ltnav::server::runtime
