// The clock offset exchange on swarm/timesync (dds/include/swarm/dds/timesync.hpp;
// docs/agents.md "Clocks") between real Fast DDS participants of one process, on DDS domain
// 74: every issuer answers every request, each client keeps an estimate per issuer and takes
// only the responses to its own requests. (Offsets between processes with different clocks:
// tests/faults/test_clock_offsets.cpp.)
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <functional>
#include <thread>

#include "swarm/dds/timesync.hpp"

namespace swarm::dds {
namespace {

constexpr int kDomain = 74;

ParticipantOptions On(const char* name) {
  ParticipantOptions o;
  o.domain_id = kDomain;
  o.name = name;
  return o;
}

bool WaitFor(const std::function<bool()>& pred, double timeout_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < until) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return pred();
}

TEST(Timesync, ClientsEstimateEveryIssuerFromTheirOwnExchanges) {
  Participant issuers(On("test_issuers"));
  Participant agents(On("test_agents"));
  const TimesyncServer a(issuers, "issuer_a@test");
  const TimesyncServer b(issuers, "issuer_b@test");
  TimesyncClient one(agents);
  TimesyncClient two(agents);
  one.Want("issuer_a@test");  // asked at the fast period until it has an estimate
  ASSERT_TRUE(WaitFor([&] { return one.Estimate("issuer_a@test") && one.Estimate("issuer_b@test"); }, 15.0))
      << "no estimate of both issuers in 15 s (requests " << one.stats().requests << ", responses "
      << one.stats().responses << ")";
  ASSERT_TRUE(WaitFor([&] { return two.Estimate("issuer_a@test").has_value(); }, 15.0));
  for (const char* issuer : {"issuer_a@test", "issuer_b@test"}) {
    const auto e = one.Estimate(issuer);
    ASSERT_TRUE(e.has_value()) << issuer;
    // One machine, one clock: the offset is within the error bound, which is small on loopback.
    EXPECT_LE(std::llabs(e->offset_ns), e->error_bound_ns + 1) << issuer;
    EXPECT_LT(e->error_bound_ns, 20'000'000) << issuer;
    EXPECT_GE(e->round_trip_ns, 0);
  }
  EXPECT_FALSE(one.Estimate("nobody@test").has_value());
  // Two issuers answer each request, and each client counts only the responses to its own.
  const auto s = one.stats();
  EXPECT_GT(s.requests, 0U);
  EXPECT_GE(s.responses, 2U);
  EXPECT_LE(s.responses, 2 * s.requests);
  EXPECT_EQ(s.unmatched, 0U);
  EXPECT_GT(a.answered() + b.answered(), s.responses);  // the other client's too
}

}  // namespace
}  // namespace swarm::dds
