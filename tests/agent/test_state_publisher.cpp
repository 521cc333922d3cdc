// StatePublisher: the hand-off between the real-time loop and its publisher thread (a bounded
// queue per agent, the newest sample always written, the offering thread never waits on a
// write).
#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <utility>
#include <vector>

#include "swarm/agent/state_publisher.hpp"

namespace swarm::agent {
namespace {

using namespace std::chrono_literals;

/// A sink that records what it wrote and can be held inside a write until released.
struct GatedSink {
  std::mutex mu;
  std::condition_variable cv;
  std::vector<std::uint32_t> written;
  bool hold = false;  // the next write blocks until `hold` is cleared
  bool in_write = false;

  bool Write(idl::AgentState& s) {
    std::unique_lock<std::mutex> lock(mu);
    in_write = true;
    cv.notify_all();
    cv.wait(lock, [this] { return !hold; });
    written.push_back(s.seq());
    in_write = false;
    cv.notify_all();
    return true;
  }
  void WaitInWrite() {
    std::unique_lock<std::mutex> lock(mu);
    ASSERT_TRUE(cv.wait_for(lock, 10s, [this] { return in_write; }));
  }
  void WaitWritten(std::size_t n) {
    std::unique_lock<std::mutex> lock(mu);
    ASSERT_TRUE(cv.wait_for(lock, 10s, [&] { return written.size() >= n; }));
  }
  void Release() {
    std::lock_guard<std::mutex> lock(mu);
    hold = false;
    cv.notify_all();
  }
};

idl::AgentState Sample(std::uint32_t seq) {
  idl::AgentState s;
  s.seq(seq);
  return s;
}

TEST(StatePublisher, WritesEachSampleOfferedAfterThePreviousWasWritten) {
  GatedSink sink;
  StatePublisher pub(
      10'000'000, 1, 1, [&](std::size_t, idl::AgentState& s) { return sink.Write(s); },
      [](std::size_t, idl::AgentAnnounce&) { return true; });
  for (std::uint32_t i = 1; i <= 5; ++i) {
    pub.OfferState(0, Sample(i));
    sink.WaitWritten(i);
  }
  pub.Stop();
  EXPECT_EQ(sink.written, (std::vector<std::uint32_t>{1, 2, 3, 4, 5}));
  const auto st = pub.stats(0);
  EXPECT_EQ(st.state_written, 5u);
  EXPECT_EQ(st.state_superseded, 0u);
  EXPECT_EQ(st.state_write_failed, 0u);
}

TEST(StatePublisher, ABlockedWriteNeitherBlocksTheOfferNorQueuesTheLatestWins) {
  GatedSink sink;
  sink.hold = true;
  const std::int64_t period_ns = 1'000'000;  // 1 ms: the held write is slow
  StatePublisher pub(
      period_ns, 1, 1, [&](std::size_t, idl::AgentState& s) { return sink.Write(s); },
      [](std::size_t, idl::AgentAnnounce&) { return true; });
  pub.OfferState(0, Sample(1));
  sink.WaitInWrite();
  // The publisher thread is inside write 1 and stays there: these offers return (or the test
  // hangs), and each replaces the one before.
  for (std::uint32_t i = 2; i <= 50; ++i) pub.OfferState(0, Sample(i));
  EXPECT_EQ(pub.stats(0).state_superseded, 48u);  // 2..49 replaced, 50 waits in the slot
  std::this_thread::sleep_for(5ms);
  sink.Release();
  sink.WaitWritten(2);
  pub.Stop();
  EXPECT_EQ(sink.written, (std::vector<std::uint32_t>{1, 50}));
  const auto st = pub.stats(0);
  EXPECT_EQ(st.state_written, 2u);
  EXPECT_EQ(st.state_superseded, 48u);
  EXPECT_GE(st.state_write_slow, 1u);
  EXPECT_GE(st.state_write_max_ns, 5'000'000);
}

TEST(StatePublisher, ADeeperQueueWritesEverySampleOfAShortStallAndDropsTheOldestOfALongOne) {
  GatedSink sink;
  sink.hold = true;
  StatePublisher pub(
      1'000'000, 1, 4, [&](std::size_t, idl::AgentState& s) { return sink.Write(s); },
      [](std::size_t, idl::AgentAnnounce&) { return true; });
  pub.OfferState(0, Sample(1));
  sink.WaitInWrite();
  // A stall of three periods: every sample offered meanwhile waits and is written, in order.
  for (std::uint32_t i = 2; i <= 4; ++i) pub.OfferState(0, Sample(i));
  EXPECT_EQ(pub.stats(0).state_superseded, 0u);
  sink.Release();
  sink.WaitWritten(4);
  EXPECT_EQ(sink.written, (std::vector<std::uint32_t>{1, 2, 3, 4}));
  // A long stall: the queue holds the 4 newest, the oldest go (counted), nothing blocks.
  {
    std::lock_guard<std::mutex> lock(sink.mu);
    sink.hold = true;
  }
  pub.OfferState(0, Sample(5));
  sink.WaitInWrite();
  for (std::uint32_t i = 6; i <= 20; ++i) pub.OfferState(0, Sample(i));
  EXPECT_EQ(pub.stats(0).state_superseded, 11u);  // 6..16 dropped, 17..20 wait
  sink.Release();
  sink.WaitWritten(9);
  pub.Stop();
  EXPECT_EQ(sink.written, (std::vector<std::uint32_t>{1, 2, 3, 4, 5, 17, 18, 19, 20}));
  const auto st = pub.stats(0);
  EXPECT_EQ(st.state_written, 9u);
  EXPECT_EQ(st.state_superseded, 11u);
}

TEST(StatePublisher, ADepthOfZeroIsRefused) {
  EXPECT_THROW(StatePublisher(
                   1'000'000, 1, 0, [](std::size_t, idl::AgentState&) { return true; },
                   [](std::size_t, idl::AgentAnnounce&) { return true; }),
               std::invalid_argument);
}

TEST(StatePublisher, StopWritesWhatTheSlotsHoldThenJoins) {
  GatedSink sink;
  sink.hold = true;
  std::vector<std::uint64_t> announces;
  StatePublisher pub(
      10'000'000, 1, 1, [&](std::size_t, idl::AgentState& s) { return sink.Write(s); },
      [&](std::size_t, idl::AgentAnnounce& a) {
        announces.push_back(a.steps());  // publisher thread only; read after Stop() joined it
        return false;
      });
  pub.OfferState(0, Sample(1));
  sink.WaitInWrite();
  pub.OfferState(0, Sample(2));
  idl::AgentAnnounce a;
  a.steps(7);
  pub.OfferAnnounce(0, a);
  a.steps(8);
  pub.OfferAnnounce(0, a);
  sink.Release();
  pub.Stop();
  pub.Stop();  // idempotent
  EXPECT_EQ(sink.written, (std::vector<std::uint32_t>{1, 2}));
  EXPECT_EQ(announces, (std::vector<std::uint64_t>{8}));
  const auto st = pub.stats(0);
  EXPECT_EQ(st.announce_written, 1u);
  EXPECT_EQ(st.announce_superseded, 1u);
}

TEST(StatePublisher, CountsRefusedWrites) {
  std::mutex mu;
  std::condition_variable cv;
  int calls = 0;
  StatePublisher pub(
      10'000'000, 1, 1,
      [&](std::size_t, idl::AgentState&) {
        std::lock_guard<std::mutex> lock(mu);
        ++calls;
        cv.notify_all();
        return false;
      },
      [](std::size_t, idl::AgentAnnounce&) { return true; });
  pub.OfferState(0, Sample(1));
  {
    std::unique_lock<std::mutex> lock(mu);
    ASSERT_TRUE(cv.wait_for(lock, 10s, [&] { return calls == 1; }));
  }
  pub.Stop();
  EXPECT_EQ(pub.stats(0).state_write_failed, 1u);
  EXPECT_EQ(pub.stats(0).state_written, 1u);
}

TEST(StatePublisher, OneThreadServesEverySlotAndDeferredOffersWaitForWake) {
  std::mutex mu;
  std::condition_variable cv;
  std::vector<std::pair<std::size_t, std::uint32_t>> written;
  StatePublisher pub(
      10'000'000, 3, 1,
      [&](std::size_t slot, idl::AgentState& s) {
        std::lock_guard<std::mutex> lock(mu);
        written.emplace_back(slot, s.seq());
        cv.notify_all();
        return true;
      },
      [](std::size_t, idl::AgentAnnounce&) { return true; });
  // A host offers every agent's sample without waking the thread, then wakes it once (the
  // thread may still pick offers up on its own, e.g. when it was not asleep yet).
  pub.OfferState(2, Sample(20), /*wake=*/false);
  pub.OfferState(0, Sample(1), false);
  pub.OfferState(0, Sample(2), false);  // replaces 1
  pub.OfferState(1, Sample(10), false);
  pub.Wake();
  {
    std::unique_lock<std::mutex> lock(mu);
    ASSERT_TRUE(cv.wait_for(lock, 10s, [&] { return written.size() == 3; }));
  }
  pub.Stop();
  // One write per slot in offer order, the latest sample of each (unless the thread took
  // sample 1 before 2 replaced it).
  const std::vector<std::pair<std::size_t, std::uint32_t>> all{{2, 20}, {0, 2}, {1, 10}};
  const std::vector<std::pair<std::size_t, std::uint32_t>> early{{2, 20}, {0, 1}, {0, 2}, {1, 10}};
  EXPECT_TRUE(written == all || written == early) << written.size() << " writes";
  EXPECT_EQ(pub.stats(0).state_superseded + pub.stats(0).state_written, 2u);
  EXPECT_EQ(pub.stats(1).state_written, 1u);
  EXPECT_EQ(pub.stats(2).state_written, 1u);
  EXPECT_THROW(pub.OfferState(3, Sample(1)), std::out_of_range);
}

}  // namespace
}  // namespace swarm::agent
