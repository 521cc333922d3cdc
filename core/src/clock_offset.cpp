// Clock offset from four-stamp exchanges (clock_offset.hpp; docs/MATH.md "Clock offsets").
#include "swarm/core/clock_offset.hpp"

#include <algorithm>
#include <stdexcept>

namespace swarm::core {

ClockOffsetEstimator::ClockOffsetEstimator(ClockOffsetParams p) : p_(p) {
  if (p_.window == 0) throw std::invalid_argument("clock offset: window must be at least 1");
  if (p_.max_round_trip_ns < 0) throw std::invalid_argument("clock offset: max_round_trip_ns must be >= 0");
}

ClockExchangeVerdict ClockOffsetEstimator::Add(const ClockExchange& e) {
  if (e.t4_ns < e.t1_ns || e.t3_ns < e.t2_ns) {
    ++refused_;
    return ClockExchangeVerdict::kInconsistent;
  }
  // Differences of stamps of one clock each: small numbers, no overflow.
  const std::int64_t round_trip = (e.t4_ns - e.t1_ns) - (e.t3_ns - e.t2_ns);
  if (round_trip < 0) {
    // The issuer took longer than the whole exchange: not one exchange.
    ++refused_;
    return ClockExchangeVerdict::kInconsistent;
  }
  if (p_.max_round_trip_ns > 0 && round_trip > p_.max_round_trip_ns) {
    ++refused_;
    return ClockExchangeVerdict::kTooSlow;
  }
  ClockOffsetEstimate x;
  const std::int64_t out = e.t2_ns - e.t1_ns;   // one way out, plus the offset
  const std::int64_t back = e.t3_ns - e.t4_ns;  // minus one way back, plus the offset
  x.offset_ns = (out + back) / 2;
  x.round_trip_ns = round_trip;
  x.error_bound_ns = (round_trip + 1) / 2;
  x.at_ns = e.t4_ns;
  kept_.push_back(x);
  while (kept_.size() > p_.window) kept_.pop_front();
  return ClockExchangeVerdict::kUsed;
}

std::optional<ClockOffsetEstimate> ClockOffsetEstimator::Estimate() const {
  if (kept_.empty()) return std::nullopt;
  // The fastest exchange; of equals, the newest.
  auto best = kept_.begin();
  for (auto it = kept_.begin(); it != kept_.end(); ++it) {
    if (it->round_trip_ns <= best->round_trip_ns) best = it;
  }
  return *best;
}

void ClockOffsetEstimator::Reset() { kept_.clear(); }

}  // namespace swarm::core
