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
    case SampleVerdict::kUnknownAgent:
      return "unknown_agent";
  }
  return "?";
}

LeaderPoint PointOf(const AgentSample& s) {
  return {s.t_s, s.p_W, s.v_W, s.a_ref_W, s.euler_rad.z(), s.yaw_rate_rad_s};
}

LeaderEstimate Extrapolate(const LeaderPoint& p, double dt) {
  LeaderEstimate e;
  e.p_W = p.p_W + p.v_W * dt + 0.5 * p.a_ref_W * dt * dt;
  e.v_W = p.v_W + p.a_ref_W * dt;
  e.a_ref_W = p.a_ref_W;
  e.yaw_rad = WrapAngle(p.yaw_rad + p.yaw_rate_rad_s * dt);
  e.yaw_rate_rad_s = p.yaw_rate_rad_s;
  return e;
}

LeaderEstimate Interpolate(const LeaderPoint& p0, const LeaderPoint& p1, double t) {
  const double span = p1.t_s - p0.t_s;
  const double u = span > 0.0 ? (t - p0.t_s) / span : 0.0;
  LeaderEstimate e;
  e.p_W = p0.p_W + u * (p1.p_W - p0.p_W);
  e.v_W = p0.v_W + u * (p1.v_W - p0.v_W);
  e.a_ref_W = p0.a_ref_W + u * (p1.a_ref_W - p0.a_ref_W);
  e.yaw_rad = WrapAngle(p0.yaw_rad + u * WrapAngle(p1.yaw_rad - p0.yaw_rad));
  e.yaw_rate_rad_s = p0.yaw_rate_rad_s + u * (p1.yaw_rate_rad_s - p0.yaw_rate_rad_s);
  return e;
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
  } else if (s.t_s > t_now + p_.max_future_s || s.p_W.cwiseAbs().maxCoeff() > p_.max_abs_position_m ||
             s.v_W.norm() > p_.max_speed_m_s || s.a_ref_W.norm() > p_.max_accel_m_s2 ||
             std::abs(s.yaw_rate_rad_s) > 20.0) {
    v = SampleVerdict::kImplausible;
  } else if (has_sample_) {
    // A jump: the new position must agree with the last one extrapolated over the gap, within
    // what the vehicle's acceleration authority could change plus a fixed tolerance.
    const double dt = s.t_s - last_.t_s;
    const Vec3 pred = Extrapolate(PointOf(last_), dt).p_W;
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
  LeaderEstimate L = Extrapolate(PointOf(last_), age);
  const double yaw_meas = L.yaw_rad;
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
