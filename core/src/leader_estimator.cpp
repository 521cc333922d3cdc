#include "swarm/core/leader_estimator.hpp"

#include <cmath>

namespace swarm::core {

std::string_view ToString(SampleVerdict v) {
  switch (v) {
    case SampleVerdict::kAccepted:
      return "accepted";
    case SampleVerdict::kDuplicate:
      return "duplicate";
    case SampleVerdict::kNonFinite:
      return "non_finite";
    case SampleVerdict::kOutOfOrder:
      return "out_of_order";
    case SampleVerdict::kImplausible:
      return "implausible";
    case SampleVerdict::kWrongSender:
      return "wrong_sender";
  }
  return "?";
}

LeaderEstimator::LeaderEstimator(const LeaderEstimatorParams& p) : p_(p) {}

void LeaderEstimator::Reset() {
  has_sample_ = false;
  filter_init_ = false;
  last_ = {};
}

namespace {

bool AllFinite(const AgentSample& s) {
  return std::isfinite(s.t_s) && s.p_W.allFinite() && s.v_W.allFinite() && s.a_ref_W.allFinite() &&
         s.euler_rad.allFinite() && std::isfinite(s.yaw_rate_rad_s);
}

}  // namespace

SampleVerdict LeaderEstimator::Offer(const AgentSample& s, int expected_leader_id, double t_now) {
  SampleVerdict v = SampleVerdict::kAccepted;
  if (static_cast<int>(s.agent_id) != expected_leader_id) {
    v = SampleVerdict::kWrongSender;
  } else if (!AllFinite(s)) {
    v = SampleVerdict::kNonFinite;
  } else if (has_sample_ && s.t_s == last_.t_s) {
    return SampleVerdict::kDuplicate;
  } else if (has_sample_ && s.t_s < last_.t_s) {
    v = SampleVerdict::kOutOfOrder;
  } else if (s.t_s > t_now + p_.max_future_s ||
             s.p_W.cwiseAbs().maxCoeff() > p_.max_abs_position_m ||
             s.v_W.norm() > p_.max_speed_m_s || s.a_ref_W.norm() > p_.max_accel_m_s2 ||
             std::abs(s.yaw_rate_rad_s) > 20.0) {
    v = SampleVerdict::kImplausible;
  } else if (has_sample_) {
    // A jump: the new position must agree with the last one extrapolated over the gap, within
    // what the vehicle's acceleration authority could change plus a fixed tolerance.
    const double dt = s.t_s - last_.t_s;
    const Vec3 pred = last_.p_W + last_.v_W * dt + 0.5 * last_.a_ref_W * dt * dt;
    const double tol = p_.max_jump_m + 0.5 * p_.max_accel_m_s2 * dt * dt;
    if ((s.p_W - pred).norm() > tol) v = SampleVerdict::kImplausible;
  }
  if (v != SampleVerdict::kAccepted) {
    ++rejected_;
    return v;
  }
  last_ = s;
  has_sample_ = true;
  return v;
}

LeaderEstimate LeaderEstimator::Estimate(double t_now, double dt_s) {
  // Extrapolate by the sample's age with its reference acceleration (ARCHITECTURE.md "One agent
  // step, two transports").
  const double age = std::max(0.0, t_now - last_.t_s);
  LeaderEstimate L;
  L.p_W = last_.p_W + last_.v_W * age + 0.5 * last_.a_ref_W * age * age;
  L.v_W = last_.v_W + last_.a_ref_W * age;
  L.a_ref_W = last_.a_ref_W;
  const double yaw_meas = WrapAngle(last_.euler_rad.z() + last_.yaw_rate_rad_s * age);
  // First-order low-pass of yaw and yaw rate, tau = 0.1 s (MATH.md §7).
  if (!filter_init_) {
    yaw_f_ = yaw_meas;
    yaw_rate_f_ = last_.yaw_rate_rad_s;
    filter_init_ = true;
  } else {
    const double a = dt_s / (p_.yaw_filter_tau_s + dt_s);
    yaw_f_ = WrapAngle(yaw_f_ + a * WrapAngle(yaw_meas - yaw_f_));
    yaw_rate_f_ += a * (last_.yaw_rate_rad_s - yaw_rate_f_);
  }
  L.yaw_rad = yaw_f_;
  L.yaw_rate_rad_s = yaw_rate_f_;
  return L;
}

}  // namespace swarm::core
