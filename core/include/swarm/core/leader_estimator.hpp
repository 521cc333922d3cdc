// A follower's view of its leader: validates incoming samples, extrapolates the latest one by
// its age and low-passes yaw and yaw rate. MATH.md §7; ARCHITECTURE.md "Faults".
#pragma once

#include <cstdint>

#include "swarm/core/agent_sample.hpp"
#include "swarm/core/formation.hpp"

namespace swarm::core {

enum class SampleVerdict : std::uint8_t {
  kAccepted,
  kDuplicate,  ///< already seen (same time stamp): ignored, not counted
  kNonFinite,
  kOutOfOrder,
  kImplausible,  ///< out of range, from the future, or a jump no quadrotor can make
  kWrongSender,
};

std::string_view ToString(SampleVerdict v);

struct LeaderEstimatorParams {
  double yaw_filter_tau_s = 0.1;
  double max_speed_m_s = 30.0;
  double max_accel_m_s2 = 50.0;
  double max_abs_position_m = 1e4;
  double max_jump_m = 0.5;    ///< allowed deviation from the extrapolated last sample
  double max_future_s = 1.0;  ///< tolerated clock skew
};

class LeaderEstimator {
 public:
  explicit LeaderEstimator(const LeaderEstimatorParams& p = {});
  void Reset();
  /// Offers a received sample; t_now is the receiver's mission time.
  SampleVerdict Offer(const AgentSample& s, int expected_leader_id, double t_now_s);
  /// Extrapolated, filtered estimate at t_now (advance the yaw filter by dt).
  LeaderEstimate Estimate(double t_now_s, double dt_s);
  [[nodiscard]] bool has_sample() const { return has_sample_; }
  [[nodiscard]] double age_s(double t_now_s) const { return t_now_s - last_.t_s; }
  [[nodiscard]] std::uint32_t rejected() const { return rejected_; }
  [[nodiscard]] const AgentSample& last() const { return last_; }

 private:
  LeaderEstimatorParams p_;
  AgentSample last_{};
  bool has_sample_ = false;
  bool filter_init_ = false;
  double yaw_f_ = 0.0, yaw_rate_f_ = 0.0;
  std::uint32_t rejected_ = 0;
};

}  // namespace swarm::core
