// The offset of an agent's clock to the clock of whoever issued its mission (the server, or
// swarm_ctl), from request/response exchanges with four time stamps, as NTP and PX4's
// timesync take it (docs/MATH.md "Clock offsets"). No I/O and no clocks: every stamp is an
// argument, in nanoseconds of the clock that took it.
//
//   t1  the agent sends its request          (agent's clock)
//   t2  the issuer receives it               (issuer's clock)
//   t3  the issuer sends its response        (issuer's clock)
//   t4  the agent receives the response      (agent's clock)
//
//   offset theta = ((t2 - t1) + (t3 - t4)) / 2   issuer's clock minus the agent's
//   round trip delta = (t4 - t1) - (t3 - t2)
//
// theta is exact when the two one-way delays are equal; otherwise its error is at most half
// the difference of the delays, so at most delta / 2. The estimator keeps the last
// `window` exchanges and reports the offset of the one with the smallest round trip (NTP's
// clock filter): queueing only ever adds delay, so the fastest exchange is the least
// asymmetric one, and its delta / 2 bounds the error of the estimate.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>

namespace swarm::core {

struct ClockOffsetParams {
  std::size_t window = 8;  ///< exchanges kept (the newest); the estimate uses the fastest of them
  /// Exchanges with a longer round trip are refused (a response that waited in a queue says
  /// little about the offset). 0: no limit.
  std::int64_t max_round_trip_ns = 200'000'000;
};

struct ClockExchange {
  std::int64_t t1_ns = 0;
  std::int64_t t2_ns = 0;
  std::int64_t t3_ns = 0;
  std::int64_t t4_ns = 0;
};

struct ClockOffsetEstimate {
  std::int64_t offset_ns = 0;       ///< issuer's clock minus the agent's
  std::int64_t round_trip_ns = 0;   ///< of the exchange it came from
  std::int64_t error_bound_ns = 0;  ///< round_trip / 2: |true offset - offset| is at most this
  std::int64_t at_ns = 0;           ///< the agent's t4 of that exchange
};

/// Why an exchange was not used.
enum class ClockExchangeVerdict : std::uint8_t {
  kUsed,
  kInconsistent,  ///< t4 before t1, or t3 before t2 (not one exchange, or a clock stepped)
  kTooSlow,       ///< round trip above max_round_trip_ns
};

class ClockOffsetEstimator {
 public:
  explicit ClockOffsetEstimator(ClockOffsetParams p = {});

  ClockExchangeVerdict Add(const ClockExchange& e);
  /// The estimate from the exchanges kept, or none before the first one.
  [[nodiscard]] std::optional<ClockOffsetEstimate> Estimate() const;
  /// Forgets every exchange (the issuer changed: another server, a restarted swarm_ctl).
  void Reset();

  [[nodiscard]] std::size_t exchanges() const { return kept_.size(); }
  [[nodiscard]] std::uint64_t refused() const { return refused_; }
  [[nodiscard]] const ClockOffsetParams& params() const { return p_; }

 private:
  ClockOffsetParams p_;
  std::deque<ClockOffsetEstimate> kept_;
  std::uint64_t refused_ = 0;
};

/// A time of the agent's clock as the issuer's clock reads it: t + offset.
inline std::int64_t ToIssuerTime(std::int64_t agent_ns, const ClockOffsetEstimate& e) { return agent_ns + e.offset_ns; }

}  // namespace swarm::core
