// A histogram of integer values (durations in ns) in fixed memory, for percentiles of a
// stream that may run for hours: exact below 64, above that 64 buckets per power of two (a
// bucket's width is at most 1/64 of its values), for values of either sign (the latency
// between two hosts' clocks may be negative).
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

namespace swarm::util {

class LogHistogram {
 public:
  void Add(std::int64_t v);
  [[nodiscard]] std::uint64_t count() const { return count_; }
  /// The exact extremes (0 when empty).
  [[nodiscard]] std::int64_t min() const { return count_ ? min_ : 0; }
  [[nodiscard]] std::int64_t max() const { return count_ ? max_ : 0; }
  /// The value of rank floor(q * count) (0-based, at most count - 1) in ascending order: the
  /// middle of its bucket, within 1/128 of the value itself; the exact max() and min() at the
  /// ends. 0 when empty.
  [[nodiscard]] double Quantile(double q) const;

  /// Buckets per sign (memory: 4 bytes each, the negative side only once one is added).
  static constexpr std::size_t kBuckets = 64 + (64 - 6) * 64;

 private:
  static std::size_t Index(std::uint64_t magnitude);
  static double Middle(std::size_t index);

  std::vector<std::uint32_t> pos_, neg_;  ///< |v| for v >= 0 and v < 0
  std::uint64_t count_ = 0;
  std::int64_t min_ = std::numeric_limits<std::int64_t>::max();
  std::int64_t max_ = std::numeric_limits<std::int64_t>::min();
};

}  // namespace swarm::util
