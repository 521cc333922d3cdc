// Leader-follower formation law, MATH.md §7: integral SMC on a kinematic virtual follower
// ('ismc', default) or the equivalent desired-slot reference ('slot').
#pragma once

#include "swarm/core/controller.hpp"
#include "swarm/core/mission.hpp"
#include "swarm/core/trajectory.hpp"
#include "swarm/core/types.hpp"

namespace swarm::core {

/// What a follower knows of its leader at the current time (already extrapolated and, for
/// yaw and yaw rate, low-passed). MATH.md §7 "Information the followers get".
struct LeaderEstimate {
  Vec3 p_W = Vec3::Zero();
  Vec3 v_W = Vec3::Zero();
  Vec3 a_ref_W = Vec3::Zero();  ///< the leader's reference acceleration p_ddot_L,d
  double yaw_rad = 0.0;
  double yaw_rate_rad_s = 0.0;
};

struct FormationDebug {
  Vec3 x = Vec3::Zero();      ///< [e_x, e_y, e_psi] of the virtual follower (7.3)
  Vec3 s = Vec3::Zero();      ///< s = x + k_f int x (7.12)
  Vec3 v_cmd = Vec3::Zero();  ///< [v_Fx, v_Fy, omega_F] (7.17)
};

/// The yaw psi_f of the frame the slot offsets are given in, and its first two derivatives
/// (MATH.md §7 "The formation frame").
struct FrameYaw {
  double yaw_rad = 0.0;
  double rate_rad_s = 0.0;
  double accel_rad_s2 = 0.0;
};
/// psi_f = psi_L, omega_L, 0 ("leader", the paper: psi_L's second derivative is not known to the
/// followers and neglected as in p_ddot_slot of §7); psi_ref(t) and its analytic derivatives
/// from `ref`, the mission's reference trajectory at the current mission time ("reference");
/// 0 ("world").
FrameYaw FrameYawOf(FormationFrame frame, const LeaderEstimate& L, const TrajectoryPoint& ref);

/// Desired slot of a follower: p_slot = p_L + R(psi_f) lambda^d (+ dz), and its derivatives.
struct SlotKinematics {
  Vec3 p_W, v_W, a_W;
};
SlotKinematics SlotKinematicsOf(const LeaderEstimate& L, const FrameYaw& frame, const Vec2& offset_m, double dz_m);
/// The slot in the leader's frame (the paper's).
SlotKinematics SlotKinematicsOf(const LeaderEstimate& L, const Vec2& offset_m, double dz_m);
/// A moving slot (MATH.md §7 "Formation changes"): offset [lambda^d, dz] with its rate and
/// acceleration in the formation frame; p_slot gains R lambda^d_dot, 2 w_f R S lambda^d_dot and
/// R lambda^d_ddot.
SlotKinematics SlotKinematicsOf(const LeaderEstimate& L, const FrameYaw& frame, const Vec3& offset_m,
                                const Vec3& rate_m_s, const Vec3& accel_m_s2);

class FormationLaw {
 public:
  FormationLaw() = default;
  FormationLaw(FormationLawType type, const FormationGains& gains, const Vec2& offset_m, double dz_m);
  /// Starts the virtual follower at the follower's own position and yaw, with s(0) = 0.
  void Reset(const Vec3& p_F_W, double yaw_F_rad, const LeaderEstimate& leader, const FrameYaw& frame);
  /// One control period: returns the follower's position/yaw reference, slots in `frame`.
  FlightReference Update(const LeaderEstimate& leader, const FrameYaw& frame, double dt_s);
  /// The same in the leader's frame (the paper's).
  void Reset(const Vec3& p_F_W, double yaw_F_rad, const LeaderEstimate& leader);
  FlightReference Update(const LeaderEstimate& leader, double dt_s);
  void SetSlot(const Vec2& offset_m, double dz_m);
  /// Moves the slot without restarting the law (a formation transition, MATH.md §7
  /// "Formation changes"): offset [lambda^d, dz] and its rate and acceleration in the formation
  /// frame, used by the next Update.
  void MoveSlot(const Vec3& offset_m, const Vec3& rate_m_s, const Vec3& accel_m_s2);
  [[nodiscard]] const FormationDebug& debug() const { return dbg_; }
  /// The desired slot computed by the last Update (against the leader estimate).
  [[nodiscard]] const SlotKinematics& slot() const { return slot_; }
  [[nodiscard]] const Vec2& offset_m() const { return offset_; }
  [[nodiscard]] double dz_m() const { return dz_; }
  [[nodiscard]] bool initialized() const { return initialized_; }

 private:
  [[nodiscard]] Vec3 ErrorOf(const LeaderEstimate& L, const FrameYaw& f) const;
  FormationLawType type_ = FormationLawType::kIsmc;
  FormationGains g_{};
  Vec2 offset_ = Vec2::Zero();
  double dz_ = 0.0;
  Vec3 rate_ = Vec3::Zero();   ///< [lambda^d_dot, dz_dot]
  Vec3 accel_ = Vec3::Zero();  ///< [lambda^d_ddot, dz_ddot]
  Vec2 p_v_ = Vec2::Zero();    ///< virtual follower position (xy)
  double yaw_v_ = 0.0;
  Vec3 integral_ = Vec3::Zero();
  FormationDebug dbg_{};
  SlotKinematics slot_{Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
  bool initialized_ = false;
};

}  // namespace swarm::core
