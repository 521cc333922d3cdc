// Airframe, actuator and command-limit parameters. MATH.md §1 (Table 1 kept), §2 (rotor lag),
// §3 (limits).
#pragma once

#include <cmath>

namespace swarm::core {

struct QuadrotorParams {
  double mass_kg = 3.23;
  double Ixx_kg_m2 = 0.11;
  double Iyy_kg_m2 = 0.19;
  double Izz_kg_m2 = 0.013;
  double Jtp_kg_m2 = 6e-5;     ///< rotor inertia (gyroscopic term)
  double arm_m = 0.23;         ///< l
  double c_t_N_s2 = 3.13e-5;   ///< thrust coefficient c_T
  double c_d_N_m_s2 = 7.5e-7;  ///< drag-torque coefficient c_d
  double g_m_s2 = 9.81;
  double t_act_s = 0.02;            ///< rotor first-order lag (2.28), MATH §2
  double omega_max_rad_s = 631.95;  ///< 4 c_T omega_max^2 = 50 N, MATH §2

  [[nodiscard]] double HoverRotorSpeed() const { return std::sqrt(mass_kg * g_m_s2 / (4.0 * c_t_N_s2)); }
};

/// Command limits, MATH.md §3.
struct CommandLimits {
  double u1_max_N = 50.0;
  double u23_max_N = 10.0;  ///< u2 = tau_phi / l, u3 = tau_theta / l
  double u4_max_N_m = 10.0;
  double a_xy_clip_m_s2 = 10.0;
  double tilt_max_rad = 35.0 * 3.14159265358979323846 / 180.0;
};

}  // namespace swarm::core
