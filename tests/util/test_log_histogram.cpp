// util::LogHistogram against the exact percentiles of the same values (the rank rule the
// agents' stats used with every value kept: floor(q * n), clamped).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "swarm/util/log_histogram.hpp"

namespace swarm::util {
namespace {

double Exact(std::vector<std::int64_t> v, double q) {
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(
      std::min<double>(static_cast<double>(v.size() - 1), std::floor(q * static_cast<double>(v.size()))));
  return static_cast<double>(v[i]);
}

TEST(LogHistogram, QuantilesAreWithinAHundredTwentyEighthOfTheExactOnes) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> exponent(0.0, 30.0);  // 1 ns .. 1 s, log-uniform
  std::bernoulli_distribution negative(0.1);
  LogHistogram h;
  std::vector<std::int64_t> all;
  for (int i = 0; i < 200000; ++i) {
    auto v = static_cast<std::int64_t>(std::exp2(exponent(rng)));
    if (negative(rng)) v = -v;
    h.Add(v);
    all.push_back(v);
  }
  EXPECT_EQ(h.count(), all.size());
  EXPECT_EQ(h.min(), *std::min_element(all.begin(), all.end()));
  EXPECT_EQ(h.max(), *std::max_element(all.begin(), all.end()));
  for (double q : {0.0, 0.01, 0.05, 0.1, 0.25, 0.5, 0.75, 0.9, 0.99, 0.999, 1.0}) {
    const double want = Exact(all, q);
    EXPECT_LE(std::abs(h.Quantile(q) - want), std::abs(want) / 128.0 + 0.5) << "q = " << q << ", exact " << want;
  }
}

TEST(LogHistogram, SmallValuesAreExactAndTheEmptyOneIsZero) {
  LogHistogram h;
  EXPECT_EQ(h.Quantile(0.5), 0.0);
  EXPECT_EQ(h.max(), 0);
  for (std::int64_t v = 0; v < 64; ++v) h.Add(v);
  for (double q : {0.1, 0.5, 0.9})
    EXPECT_EQ(h.Quantile(q), Exact(
                                 [] {
                                   std::vector<std::int64_t> v(64);
                                   for (int i = 0; i < 64; ++i) v[static_cast<std::size_t>(i)] = i;
                                   return v;
                                 }(),
                                 q));
  // The extremes of int64 have a bucket too.
  h.Add(std::numeric_limits<std::int64_t>::max());
  h.Add(std::numeric_limits<std::int64_t>::min());
  EXPECT_EQ(h.max(), std::numeric_limits<std::int64_t>::max());
  EXPECT_EQ(h.min(), std::numeric_limits<std::int64_t>::min());
  EXPECT_EQ(h.count(), 66U);
}

}  // namespace
}  // namespace swarm::util
