// A follower's view of its leader: validates incoming samples, extrapolates the latest one by
// its age and low-passes yaw and yaw rate. MATH.md §7; ARCHITECTURE.md "Faults".
// Also the leader-state interpolation and extrapolation that every consumer of leader
// samples uses (the estimator, the server's formation metrics, the tests' error analysis),
// and the one verdict on a received sample.
#pragma once

#include <cstddef>
#include <cstdint>

#include "swarm/core/agent_sample.hpp"
#include "swarm/core/formation.hpp"

namespace swarm::core {

/// What a receiver makes of a sample: LeaderEstimator::Offer (a follower) and the mission
/// server's FormationMetrics::Check (any agent of the mission).
enum class SampleVerdict : std::uint8_t {
  kAccepted,
  kDuplicate,  ///< already seen (same time stamp): ignored, not counted
  kNonFinite,
  kOutOfOrder,
  kImplausible,  ///< out of range, from the future, or a jump no quadrotor can make
  kWrongSender,
  kUnknownAgent,  ///< from an agent the mission does not have (the server; after the others,
                  ///< so that AgentCore's counts, indexed by the estimator's verdicts, stop before it)
};
/// The verdicts a leader estimator gives (kAccepted .. kWrongSender): the size of the
/// per-verdict counts an agent keeps.
inline constexpr std::size_t kEstimatorVerdictCount = static_cast<std::size_t>(SampleVerdict::kWrongSender) + 1;

std::string_view ToString(SampleVerdict v);

/// The kinematic state a leader sample carries, at its time.
struct LeaderPoint {
  double t_s = 0.0;
  Vec3 p_W = Vec3::Zero();
  Vec3 v_W = Vec3::Zero();
  Vec3 a_ref_W = Vec3::Zero();
  double yaw_rad = 0.0;
  double yaw_rate_rad_s = 0.0;
};

LeaderPoint PointOf(const AgentSample& s);
/// The state `dt_s` after p (before it for dt_s < 0): constant reference acceleration, yaw
/// advanced by its rate.
LeaderEstimate Extrapolate(const LeaderPoint& p, double dt_s);
/// The state at t_s on the straight line from p0 to p1 (yaw the short way round); p0 itself
/// when p1 is not later than p0.
LeaderEstimate Interpolate(const LeaderPoint& p0, const LeaderPoint& p1, double t_s);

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
