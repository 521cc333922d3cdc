#include "swarm/core/formation.hpp"

#include <cmath>

namespace swarm::core {

namespace {

Mat2 Rot2(double a) {
  Mat2 R;
  R << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
  return R;
}

}  // namespace

FrameYaw FrameYawOf(FormationFrame frame, const LeaderEstimate& L, const TrajectoryPoint& ref) {
  // MATH.md §7 "The formation frame": psi_f per frame.
  switch (frame) {
    case FormationFrame::kLeader:
      return {L.yaw_rad, L.yaw_rate_rad_s, 0.0};
    case FormationFrame::kReference:
      return {ref.yaw_rad, ref.yaw_rate_rad_s, ref.yaw_accel_rad_s2};
    case FormationFrame::kWorld:
      return {};
  }
  return {};
}

SlotKinematics SlotKinematicsOf(const LeaderEstimate& L, const FrameYaw& f, const Vec2& lam, double dz) {
  // MATH.md §7 "The formation frame": p_slot = p_L + R(psi_f) lambda^d;
  // p_slot_dot = p_L_dot + w_f R S lambda^d; p_slot_ddot = p_ddot_L,d + (w_f_dot R S - w_f^2 R) lambda^d.
  const Mat2 R = Rot2(f.yaw_rad);
  const Vec2 Rl = R * lam;
  const Vec2 RSl(-Rl.y(), Rl.x());  // R S lambda = S R lambda for planar rotations
  const double w = f.rate_rad_s;
  const double wd = f.accel_rad_s2;
  SlotKinematics k;
  k.p_W = Vec3(L.p_W.x() + Rl.x(), L.p_W.y() + Rl.y(), L.p_W.z() + dz);
  k.v_W = Vec3(L.v_W.x() + w * RSl.x(), L.v_W.y() + w * RSl.y(), L.v_W.z());
  k.a_W =
      Vec3(L.a_ref_W.x() + wd * RSl.x() - w * w * Rl.x(), L.a_ref_W.y() + wd * RSl.y() - w * w * Rl.y(), L.a_ref_W.z());
  return k;
}

SlotKinematics SlotKinematicsOf(const LeaderEstimate& L, const FrameYaw& f, const Vec3& off, const Vec3& rate,
                                const Vec3& accel) {
  // MATH.md §7 "Formation changes": with lambda^d(t), p_slot_dot gains R lambda^d_dot and
  // p_slot_ddot gains 2 w_f R S lambda^d_dot + R lambda^d_ddot; z gains dz_dot, dz_ddot.
  SlotKinematics k = SlotKinematicsOf(L, f, Vec2(off.x(), off.y()), off.z());
  const Mat2 R = Rot2(f.yaw_rad);
  const Vec2 Rr = R * rate.head<2>();
  const Vec2 Ra = R * accel.head<2>();
  const double w = f.rate_rad_s;
  k.v_W += Vec3(Rr.x(), Rr.y(), rate.z());
  k.a_W += Vec3(Ra.x() - 2.0 * w * Rr.y(), Ra.y() + 2.0 * w * Rr.x(), accel.z());
  return k;
}

SlotKinematics SlotKinematicsOf(const LeaderEstimate& L, const Vec2& lam, double dz) {
  return SlotKinematicsOf(L, FrameYawOf(FormationFrame::kLeader, L, {}), lam, dz);
}

FormationLaw::FormationLaw(FormationLawType type, const FormationGains& gains, const Vec2& offset_m, double dz_m)
    : type_(type), g_(gains), offset_(offset_m), dz_(dz_m) {}

void FormationLaw::SetSlot(const Vec2& offset_m, double dz_m) {
  offset_ = offset_m;
  dz_ = dz_m;
  rate_.setZero();
  accel_.setZero();
  initialized_ = false;  // re-slotting restarts the integral with s(0) = 0
}

void FormationLaw::MoveSlot(const Vec3& offset_m, const Vec3& rate_m_s, const Vec3& accel_m_s2) {
  offset_ = offset_m.head<2>();
  dz_ = offset_m.z();
  rate_ = rate_m_s;
  accel_ = accel_m_s2;
}

Vec3 FormationLaw::ErrorOf(const LeaderEstimate& L, const FrameYaw& f) const {
  // (7.1 fixed), (7.3) with psi_L -> psi_f (MATH.md §7 "The formation frame"):
  // lambda = R(psi_f)^T (p_v - p_L), x = [lambda^d - lambda, psi_v - psi_f].
  const double c = std::cos(f.yaw_rad), s = std::sin(f.yaw_rad);
  const double dx = p_v_.x() - L.p_W.x(), dy = p_v_.y() - L.p_W.y();
  const double lam_x = c * dx + s * dy;
  const double lam_y = -s * dx + c * dy;
  return {offset_.x() - lam_x, offset_.y() - lam_y, WrapAngle(yaw_v_ - f.yaw_rad)};
}

void FormationLaw::Reset(const Vec3& p_F_W, double yaw_F_rad, const LeaderEstimate& leader) {
  Reset(p_F_W, yaw_F_rad, leader, FrameYawOf(FormationFrame::kLeader, leader, {}));
}

void FormationLaw::Reset(const Vec3& p_F_W, double yaw_F_rad, const LeaderEstimate& leader, const FrameYaw& frame) {
  p_v_ = p_F_W.head<2>();
  yaw_v_ = yaw_F_rad;
  // int x(0) = -x(0) / k_f so that s(0) = 0 (MATH.md §7).
  integral_ = -ErrorOf(leader, frame) / g_.k_f_1_s;
  initialized_ = true;
}

FlightReference FormationLaw::Update(const LeaderEstimate& L, double dt_s) {
  return Update(L, FrameYawOf(FormationFrame::kLeader, L, {}), dt_s);
}

FlightReference FormationLaw::Update(const LeaderEstimate& L, const FrameYaw& f, double dt_s) {
  const SlotKinematics slot = SlotKinematicsOf(L, f, Vec3(offset_.x(), offset_.y(), dz_), rate_, accel_);
  slot_ = slot;
  FlightReference ref;
  if (type_ == FormationLawType::kSlot) {
    ref.p_W = slot.p_W;
    ref.v_W = slot.v_W;
    ref.a_W = slot.a_W;
    ref.yaw_rad = f.yaw_rad;
    ref.yaw_rate_rad_s = f.rate_rad_s;
    dbg_.x = ErrorOf(L, f);
    return ref;
  }

  // (7.6)-(7.17): x_dot = M + N v; v = N^-1 (-M - k_f x - L sat(s / delta_f)).
  // The frame's yaw psi_f, w_f replace psi_L, w_L throughout (MATH.md §7 "The formation frame").
  const Vec3 x = ErrorOf(L, f);
  const Vec3 s = x + g_.k_f_1_s * integral_;  // (7.12); the integral is advanced below
  integral_ += x * dt_s;
  const double cL = std::cos(f.yaw_rad), sL = std::sin(f.yaw_rad);
  const double vLx = cL * L.v_W.x() + sL * L.v_W.y();  // (7.5): R(psi_f)^T p_L_dot
  const double vLy = -sL * L.v_W.x() + cL * L.v_W.y();
  const double wL = f.rate_rad_s;
  // A moving slot adds lambda^d_dot to x_dot (MATH.md §7 "Formation changes").
  const Vec3 M(x.y() * wL + vLx - wL * offset_.y() + rate_.x(), -x.x() * wL + vLy + wL * offset_.x() + rate_.y(), -wL);
  Vec3 rhs;
  for (int i = 0; i < 3; ++i) {
    rhs[i] = -M[i] - g_.k_f_1_s * x[i] - g_.L_m_s * Clamp(s[i] / g_.delta_f, -1.0, 1.0);
  }
  const double ce = std::cos(x.z()), se = std::sin(x.z());
  const Vec3 v(-ce * rhs.x() - se * rhs.y(), se * rhs.x() - ce * rhs.y(), rhs.z());  // N^-1

  // Virtual follower kinematics (7.4) at the control rate. The reference is the state at the
  // start of the step; the update is a second-order Taylor step with p_ddot_d of MATH.md §7:
  // forward Euler alone lags the slot by dt a / (2 k_f) (~1.5 mm on the spiral at 1 kHz).
  const Vec2 pv_dot = Rot2(yaw_v_) * v.head<2>();
  const Vec2 a_xy = slot.a_W.head<2>() - g_.k_f_1_s * (pv_dot - slot.v_W.head<2>());
  ref.p_W = Vec3(p_v_.x(), p_v_.y(), slot.p_W.z());
  ref.v_W = Vec3(pv_dot.x(), pv_dot.y(), slot.v_W.z());
  ref.a_W = Vec3(a_xy.x(), a_xy.y(), slot.a_W.z());
  p_v_ += pv_dot * dt_s + 0.5 * a_xy * dt_s * dt_s;
  yaw_v_ = WrapAngle(yaw_v_ + v.z() * dt_s);
  ref.yaw_rad = yaw_v_;
  ref.yaw_rate_rad_s = v.z();
  ref.yaw_accel_rad_s2 = 0.0;
  dbg_ = {x, s, v};
  return ref;
}

}  // namespace swarm::core
