// The 16-state Newton-Euler quadrotor plant and its RK4 integrator. MATH.md §1-2.
// The derivative is a pure function; integration is a separate, named step (docs/STYLE.md 3).
#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "swarm/core/enum_names.hpp"
#include "swarm/core/params.hpp"
#include "swarm/core/rng.hpp"
#include "swarm/core/types.hpp"

namespace swarm::core {

/// X = [p_W (3), v_W (3), euler (phi, theta, psi), omega_B (p, q, r), rotor speeds (4)].
using PlantVector = Eigen::Matrix<double, 16, 1>;

namespace idx {
inline constexpr int kP = 0;
inline constexpr int kV = 3;
inline constexpr int kEuler = 6;
inline constexpr int kOmega = 9;
inline constexpr int kRotor = 12;
}  // namespace idx

enum class WindMode : std::uint8_t { kDrag, kVelocity, kAccel, kNone };
/// The names of WindMode in the mission format (docs/missions.md).
inline constexpr EnumName<WindMode> kWindModeNames[] = {{"drag", WindMode::kDrag},
                                                        {"velocity", WindMode::kVelocity},
                                                        {"accel", WindMode::kAccel},
                                                        {"none", WindMode::kNone}};

/// Wind field: V_w = A [sin(w t + phase), sin(w t + phase), 0] (3.3)-(3.4) plus an optional
/// seeded Ornstein-Uhlenbeck gust per horizontal axis. MATH.md §2.
struct WindParams {
  WindMode mode = WindMode::kDrag;
  double amplitude_m_s = 0.5;
  double frequency_rad_s = 0.1;
  double phase_rad = -kPi;
  double rho_cd_a_kg_m = 0.1225;  ///< rho C_d A for the quadratic drag
  double gust_stddev_m_s = 0.0;   ///< 0 disables gusts
  double gust_tau_s = 2.0;
  std::uint64_t gust_seed = 1;
};

class WindField {
 public:
  explicit WindField(const WindParams& params = {});
  /// Deterministic part of V_w at time t plus the current gust (held between Advance calls).
  [[nodiscard]] Vec3 Velocity(double t_s) const;
  /// Advances the gust process by dt (no-op without gusts).
  void Advance(double dt_s);
  [[nodiscard]] const WindParams& params() const { return params_; }

 private:
  WindParams params_;
  Rng rng_;
  Vec3 gust_W_ = Vec3::Zero();
};

/// R = Rz(psi) Ry(theta) Rx(phi), MATH.md §1 (2.5 fixed).
Mat3 RotationZYX(const Vec3& euler_rad);

/// Time derivative of the plant. omega_ref are rotor speed commands (already in
/// [0, omega_max]); wind_W is V_w at this time, applied as `wind.mode` says. MATH.md §2.
PlantVector PlantDerivative(const QuadrotorParams& prm, const PlantVector& x, const Vec4& omega_ref_rad_s,
                            const Vec3& wind_W, const WindParams& wind);

/// Rotor forces: [U1, tau_phi, tau_theta, tau_psi] and the residual speed Omega (2.23)-(2.27).
Vec4 RotorWrench(const QuadrotorParams& prm, const Vec4& rotor_rad_s);
double ResidualRotorSpeed(const Vec4& rotor_rad_s);

/// One fixed RK4 step of length h with zero-order-hold rotor commands; the wind's
/// deterministic part is evaluated at the RK stages.
PlantVector Rk4Step(const QuadrotorParams& prm, const PlantVector& x, const Vec4& omega_ref_rad_s,
                    const WindField& wind, double t_s, double h_s);

/// Hover at rest at position p (rotors at hover speed).
PlantVector HoverState(const QuadrotorParams& prm, const Vec3& p_W, double yaw_rad = 0.0);

}  // namespace swarm::core
