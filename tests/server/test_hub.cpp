// The telemetry hub: fan-out in order, a slow client dropped without blocking the producer
// or the other clients, Last-Event-ID resume from the ring without gaps or repeats, close.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include "swarm/server/telemetry_hub.hpp"

namespace swarm::server {
namespace {

using namespace std::chrono_literals;

SseEvent Batch(std::uint64_t id) {
  SseEvent e;
  e.id = id;
  e.text = std::make_shared<const std::string>("id: " + std::to_string(id) + "\n\n");
  return e;
}

TEST(TelemetryHub, EverySubscriberGetsEveryBatchInOrder) {
  TelemetryStream s(100, 1000);
  constexpr int kSubs = 50;
  constexpr std::uint64_t kBatches = 2000;
  std::vector<std::shared_ptr<Subscription>> subs;
  for (int i = 0; i < kSubs; ++i) subs.push_back(s.Subscribe());
  std::atomic<int> ok{0};
  std::vector<std::thread> readers;
  for (auto& sub : subs) {
    readers.emplace_back([&ok, sub] {
      std::uint64_t expect = 1;
      SseEvent e;
      for (;;) {
        const auto r = sub->Next(e, 2000ms);
        if (r == Subscription::Pop::kClosed) break;
        if (r != Subscription::Pop::kEvent) return;
        if (e.id != expect) return;
        ++expect;
      }
      if (expect == kBatches + 1) ++ok;
    });
  }
  for (std::uint64_t k = 1; k <= kBatches; ++k) {
    s.Publish(Batch(k));
    if (k % 100 == 0) std::this_thread::sleep_for(1ms);  // let readers keep up (queue 1000)
  }
  s.Close();
  for (auto& t : readers) t.join();
  EXPECT_EQ(ok.load(), kSubs);
  EXPECT_EQ(s.dropped(), 0u);
}

TEST(TelemetryHub, SlowClientIsDroppedAndNeverBlocksTheProducer) {
  TelemetryStream s(10, 8);
  auto slow = s.Subscribe();  // never reads
  auto fast = s.Subscribe();
  std::vector<std::uint64_t> got;
  const auto t0 = std::chrono::steady_clock::now();
  for (std::uint64_t k = 1; k <= 100; ++k) {
    s.Publish(Batch(k));
    SseEvent e;
    ASSERT_EQ(fast->Next(e, 100ms), Subscription::Pop::kEvent);
    got.push_back(e.id);
  }
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 1s);
  SseEvent e;
  EXPECT_EQ(slow->Next(e, 10ms), Subscription::Pop::kDropped);
  EXPECT_EQ(s.dropped(), 1u);
  EXPECT_EQ(s.subscribers(), 1u);
  ASSERT_EQ(got.size(), 100u);
  for (std::size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i], i + 1);
}

TEST(TelemetryHub, LastEventIdResumesFromTheRingWithoutGapsOrRepeats) {
  TelemetryStream s(50, 100);
  for (std::uint64_t k = 1; k <= 40; ++k) s.Publish(Batch(k));
  auto sub = s.Subscribe(std::uint64_t{25});
  for (std::uint64_t k = 41; k <= 45; ++k) s.Publish(Batch(k));
  std::uint64_t expect = 26;
  SseEvent e;
  while (sub->Next(e, 10ms) == Subscription::Pop::kEvent) {
    EXPECT_EQ(e.id, expect);
    ++expect;
  }
  EXPECT_EQ(expect, 46u);
  // Beyond the ring: from the oldest kept.
  for (std::uint64_t k = 46; k <= 120; ++k) s.Publish(Batch(k));
  auto old = s.Subscribe(std::uint64_t{3});
  ASSERT_EQ(old->Next(e, 10ms), Subscription::Pop::kEvent);
  EXPECT_EQ(e.id, 71u);  // ring of 50: 71..120
  // Without Last-Event-ID: only what comes next.
  auto fresh = s.Subscribe();
  EXPECT_EQ(fresh->Next(e, 10ms), Subscription::Pop::kTimeout);
}

TEST(TelemetryHub, StatusEventsHaveNoIdAndCloseEndsAfterTheQueue) {
  TelemetryStream s(10, 10);
  auto sub = s.Subscribe();
  SseEvent st;
  st.text = std::make_shared<const std::string>("event: status\n\n");
  s.Publish(Batch(1));
  s.Publish(st);
  s.Close();
  s.Publish(Batch(2));  // ignored after close
  SseEvent e;
  ASSERT_EQ(sub->Next(e, 10ms), Subscription::Pop::kEvent);
  EXPECT_EQ(e.id, 1u);
  ASSERT_EQ(sub->Next(e, 10ms), Subscription::Pop::kEvent);
  EXPECT_EQ(e.id, 0u);
  EXPECT_EQ(sub->Next(e, 10ms), Subscription::Pop::kClosed);
  EXPECT_EQ(s.last_id(), 1u);
  // Subscribing to a closed stream: closed at once (with the ring if asked).
  auto late = s.Subscribe(std::uint64_t{0});
  ASSERT_EQ(late->Next(e, 10ms), Subscription::Pop::kEvent);
  EXPECT_EQ(late->Next(e, 10ms), Subscription::Pop::kClosed);
}

TEST(TelemetryHub, CancelledSubscriberIsForgotten) {
  TelemetryStream s(10, 10);
  auto a = s.Subscribe();
  auto b = s.Subscribe();
  a->Cancel();
  s.Publish(Batch(1));
  EXPECT_EQ(s.subscribers(), 1u);
  EXPECT_EQ(s.dropped(), 0u);  // a client that left is not a dropped one
  SseEvent e;
  EXPECT_EQ(a->Next(e, 1ms), Subscription::Pop::kDropped);
  EXPECT_EQ(b->Next(e, 1ms), Subscription::Pop::kEvent);
}

}  // namespace
}  // namespace swarm::server
