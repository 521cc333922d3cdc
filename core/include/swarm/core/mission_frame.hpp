// The frame of a mission's slot offsets over mission time (MATH.md §7 "The formation frame"):
// one rule for the agents (AgentCore), the server's formation metrics and the tests.
#pragma once

#include "swarm/core/formation.hpp"
#include "swarm/core/leader_estimator.hpp"
#include "swarm/core/mission.hpp"
#include "swarm/core/trajectory.hpp"

namespace swarm::core {

/// The mission's reference trajectory `traj` (built from m.trajectory) at mission time t_s,
/// held at rest from the end (m.duration_s) on: no motion, no turning.
TrajectoryPoint MissionReferenceAt(const Mission& m, const Trajectory& traj, double t_s);

/// psi_f of the mission's formation frame (Mission::formation_frame) at mission time t_s for a
/// leader in state L: the leader's yaw, the reference trajectory's or the world's.
FrameYaw MissionFrameYaw(const Mission& m, const Trajectory& traj, const LeaderEstimate& L, double t_s);

}  // namespace swarm::core
