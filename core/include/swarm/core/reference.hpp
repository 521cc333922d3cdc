// The desired motion of one quadrotor at one instant: what a trajectory gives the leader
// (Trajectory::Sample, MATH.md §4), what the formation law gives a follower (§7), and what
// the position loop flies (FlightController::Update).
#pragma once

#include "swarm/core/types.hpp"

namespace swarm::core {

struct FlightReference {
  Vec3 p_W = Vec3::Zero();
  Vec3 v_W = Vec3::Zero();
  Vec3 a_W = Vec3::Zero();
  /// Reference yaw psi_ref and its derivatives: 0 on every trajectory type (the leader flies
  /// psi_d = 0, MATH.md §4). The formation frame "reference" rotates the slots by it (§7).
  double yaw_rad = 0.0;
  double yaw_rate_rad_s = 0.0;
  double yaw_accel_rad_s2 = 0.0;
};

}  // namespace swarm::core
