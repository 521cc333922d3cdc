#include "swarm/util/log_histogram.hpp"

#include <algorithm>
#include <bit>
#include <cmath>

namespace swarm::util {

namespace {
constexpr int kSubBits = 6;  // 64 buckets per power of two
constexpr std::uint64_t kSub = 1U << kSubBits;
}  // namespace

std::size_t LogHistogram::Index(std::uint64_t m) {
  if (m < kSub) return static_cast<std::size_t>(m);
  const int e = 63 - std::countl_zero(m);  // 2^e <= m < 2^(e+1), e >= 6
  const std::uint64_t sub = (m >> (e - kSubBits)) - kSub;
  return static_cast<std::size_t>(kSub + static_cast<std::uint64_t>(e - kSubBits) * kSub + sub);
}

double LogHistogram::Middle(std::size_t i) {
  if (i < kSub) return static_cast<double>(i);
  const std::size_t k = i - kSub;
  const int shift = static_cast<int>(k / kSub);  // e - 6
  const double lo = std::ldexp(static_cast<double>(kSub + k % kSub), shift);
  const double width = std::ldexp(1.0, shift);
  return lo + (width - 1.0) / 2.0;
}

void LogHistogram::Add(std::int64_t v) {
  std::vector<std::uint32_t>& side = v < 0 ? neg_ : pos_;
  if (side.empty()) side.assign(kBuckets, 0);
  // |INT64_MIN| does not fit an int64; as an unsigned magnitude it does.
  const std::uint64_t m = v < 0 ? ~static_cast<std::uint64_t>(v) + 1 : static_cast<std::uint64_t>(v);
  std::uint32_t& c = side[Index(m)];
  if (c < std::numeric_limits<std::uint32_t>::max()) ++c;
  ++count_;
  min_ = std::min(min_, v);
  max_ = std::max(max_, v);
}

double LogHistogram::Quantile(double q) const {
  if (count_ == 0) return 0.0;
  const auto rank = static_cast<std::uint64_t>(
      std::min(static_cast<double>(count_ - 1), std::floor(std::max(0.0, q) * static_cast<double>(count_))));
  if (rank == 0) return static_cast<double>(min_);
  if (rank == count_ - 1) return static_cast<double>(max_);
  std::uint64_t seen = 0;
  // Ascending: the negatives from the largest magnitude down, then the rest up.
  for (std::size_t i = neg_.size(); i-- > 0;) {
    seen += neg_[i];
    if (seen > rank) return -Middle(i);
  }
  for (std::size_t i = 0; i < pos_.size(); ++i) {
    seen += pos_[i];
    if (seen > rank) return Middle(i);
  }
  return static_cast<double>(max_);
}

}  // namespace swarm::util
