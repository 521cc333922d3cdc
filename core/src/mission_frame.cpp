#include "swarm/core/mission_frame.hpp"

#include <algorithm>

namespace swarm::core {

TrajectoryPoint MissionReferenceAt(const Mission& m, const Trajectory& traj, double t_s) {
  const double T = m.duration_s;
  TrajectoryPoint tp = traj.Sample(std::min(t_s, T));
  if (t_s >= T) {  // held at the end point: no motion, no turning
    tp.v_W.setZero();
    tp.a_W.setZero();
    tp.yaw_rate_rad_s = 0.0;
    tp.yaw_accel_rad_s2 = 0.0;
  }
  return tp;
}

FrameYaw MissionFrameYaw(const Mission& m, const Trajectory& traj, const LeaderEstimate& L, double t_s) {
  if (m.formation_frame == FormationFrame::kReference) {
    return FrameYawOf(m.formation_frame, L, MissionReferenceAt(m, traj, t_s));
  }
  return FrameYawOf(m.formation_frame, L, {});
}

}  // namespace swarm::core
