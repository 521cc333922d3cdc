// No heap allocation inside AgentCore::Step (docs/STYLE.md 7). Global operator new is
// replaced in this test binary and counts while armed.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "spiral_pair.hpp"
#include "swarm/core/agent_core.hpp"

// The replaced operators pair malloc with free by design.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

namespace {
std::atomic<bool> g_armed{false};
std::atomic<long> g_allocs{0};
}  // namespace

void* operator new(std::size_t n) {
  if (g_armed.load(std::memory_order_relaxed)) g_allocs.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace swarm::core {
namespace {

Mission TwoAgentMission() {
  Mission m = fixtures::SpiralPairMission("alloc");
  m.wind.gust_stddev_m_s = 0.2;  // exercise the gust RNG too
  return m;
}

TEST(Allocation, CountingWorks) {
  g_allocs = 0;
  g_armed = true;
  auto* p = new int(3);
  g_armed = false;
  delete p;
  EXPECT_EQ(g_allocs.load(), 1);
}

TEST(Allocation, AgentStepDoesNotAllocate) {
  const Mission m = TwoAgentMission();
  AgentCore leader(0, Vec3::Zero()), follower(1, Vec3::Zero());
  leader.SetMission(m);
  follower.SetMission(m);
  AgentSample last_leader = leader.Step(nullptr);
  follower.Step(nullptr);
  g_allocs = 0;
  g_armed = true;
  for (int k = 0; k < 20000; ++k) {
    const AgentSample& s = leader.Step(nullptr);
    follower.Step(&last_leader);
    last_leader = s;
  }
  // Leader loss and promotion are outside the step's steady path but must not allocate either
  // when they happen inside Step (timeout): stop feeding the follower.
  for (int k = 0; k < 500; ++k) follower.Step(nullptr);
  g_armed = false;
  EXPECT_EQ(g_allocs.load(), 0);
  EXPECT_EQ(follower.status(), AgentStatus::kHovering);  // default policy: hover
}

}  // namespace
}  // namespace swarm::core
