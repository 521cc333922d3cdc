// ClockOffsetEstimator (core/clock_offset.hpp): the four-stamp offset, its error bound and the
// minimum-round-trip filter, on exchanges built from a known offset and known one-way delays.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <random>
#include <stdexcept>

#include "swarm/core/clock_offset.hpp"

namespace swarm::core {
namespace {

constexpr std::int64_t kMs = 1'000'000;

/// One exchange between an agent whose clock is `offset` behind the issuer's (issuer =
/// agent + offset), sent at agent time t1, with these one-way delays and issuer hold time.
ClockExchange Exchange(std::int64_t offset, std::int64_t t1, std::int64_t out, std::int64_t hold, std::int64_t back) {
  ClockExchange e;
  e.t1_ns = t1;
  e.t2_ns = t1 + out + offset;
  e.t3_ns = e.t2_ns + hold;
  e.t4_ns = t1 + out + hold + back;
  return e;
}

TEST(ClockOffset, SymmetricDelaysGiveTheExactOffset) {
  ClockOffsetEstimator est;
  for (const std::int64_t offset : {std::int64_t{0}, 50 * kMs, -250 * kMs, 2000 * kMs}) {
    est.Reset();
    ASSERT_EQ(est.Add(Exchange(offset, std::int64_t{1'800'000'000'000'000'000}, 3 * kMs, kMs / 10, 3 * kMs)),
              ClockExchangeVerdict::kUsed);
    const auto x = est.Estimate();
    ASSERT_TRUE(x.has_value());
    EXPECT_EQ(x->offset_ns, offset);
    EXPECT_EQ(x->round_trip_ns, 6 * kMs);
    EXPECT_EQ(x->error_bound_ns, 3 * kMs);
  }
}

TEST(ClockOffset, AsymmetricDelaysStayWithinHalfTheRoundTrip) {
  // Error = (out - back) / 2, within the bound round_trip / 2 = (out + back) / 2.
  ClockOffsetEstimator est;
  est.Add(Exchange(50 * kMs, 0, 9 * kMs, 0, 1 * kMs));
  const auto x = *est.Estimate();
  EXPECT_EQ(x.offset_ns - 50 * kMs, 4 * kMs);
  EXPECT_LE(std::abs(x.offset_ns - 50 * kMs), x.error_bound_ns);
}

TEST(ClockOffset, TheFastestExchangeOfTheWindowWins) {
  ClockOffsetEstimator est(ClockOffsetParams{4, 0});
  std::mt19937_64 rng(3);
  std::uniform_int_distribution<std::int64_t> queue(0, 40 * kMs);  // queueing: one-sided noise
  const std::int64_t offset = -120 * kMs;
  for (int i = 0; i < 4; ++i) {
    const std::int64_t t1 = i * 500 * kMs;
    const std::int64_t extra_out = i == 2 ? 0 : 5 * kMs + queue(rng);
    est.Add(Exchange(offset, t1, kMs + extra_out, 0, kMs));
  }
  const auto x = *est.Estimate();
  EXPECT_EQ(x.offset_ns, offset);  // exchange 2, the only one without queueing
  EXPECT_EQ(x.round_trip_ns, 2 * kMs);
  EXPECT_EQ(x.at_ns, 1000 * kMs + 2 * kMs);
}

TEST(ClockOffset, OldExchangesLeaveTheWindow) {
  ClockOffsetEstimator est(ClockOffsetParams{2, 0});
  est.Add(Exchange(10 * kMs, 0, kMs, 0, kMs));  // fastest, but it will leave
  est.Add(Exchange(20 * kMs, kMs * 100, 3 * kMs, 0, 3 * kMs));
  est.Add(Exchange(20 * kMs, kMs * 200, 4 * kMs, 0, 4 * kMs));
  EXPECT_EQ(est.exchanges(), 2u);
  EXPECT_EQ(est.Estimate()->offset_ns, 20 * kMs);
}

TEST(ClockOffset, InconsistentAndSlowExchangesAreRefused) {
  ClockOffsetEstimator est(ClockOffsetParams{8, 100 * kMs});
  ClockExchange back_in_time = Exchange(0, 1000, kMs, 0, kMs);
  back_in_time.t4_ns = back_in_time.t1_ns - 1;
  EXPECT_EQ(est.Add(back_in_time), ClockExchangeVerdict::kInconsistent);
  ClockExchange issuer_backwards = Exchange(0, 1000, kMs, 0, kMs);
  issuer_backwards.t3_ns = issuer_backwards.t2_ns - 1;
  EXPECT_EQ(est.Add(issuer_backwards), ClockExchangeVerdict::kInconsistent);
  ClockExchange held_longer = Exchange(0, 1000, kMs, 0, kMs);
  held_longer.t3_ns = held_longer.t2_ns + 10 * kMs;  // longer than the whole exchange
  EXPECT_EQ(est.Add(held_longer), ClockExchangeVerdict::kInconsistent);
  EXPECT_EQ(est.Add(Exchange(0, 1000, 60 * kMs, 0, 60 * kMs)), ClockExchangeVerdict::kTooSlow);
  EXPECT_EQ(est.refused(), 4u);
  EXPECT_FALSE(est.Estimate().has_value());
  EXPECT_THROW(ClockOffsetEstimator(ClockOffsetParams{0, 0}), std::invalid_argument);
}

}  // namespace
}  // namespace swarm::core
