#include "swarm/core/plant.hpp"

#include <cmath>

namespace swarm::core {

WindField::WindField(const WindParams& params) : params_(params), rng_(params.gust_seed) {}

Vec3 WindField::Velocity(double t_s) const {
  if (params_.mode == WindMode::kNone) return Vec3::Zero();
  // (3.3)-(3.4), (7.19)-(7.20): V_w = A [sin(w t + phase), sin(w t + phase), 0].
  const double s = params_.amplitude_m_s * std::sin(params_.frequency_rad_s * t_s + params_.phase_rad);
  return Vec3(s, s, 0.0) + gust_W_;
}

void WindField::Advance(double dt_s) {
  if (params_.gust_stddev_m_s <= 0.0 || params_.mode == WindMode::kNone) return;
  // Exact discretisation of an Ornstein-Uhlenbeck process with stationary stddev sigma.
  const double phi = std::exp(-dt_s / params_.gust_tau_s);
  const double q = params_.gust_stddev_m_s * std::sqrt(1.0 - phi * phi);
  gust_W_.x() = phi * gust_W_.x() + q * rng_.Normal();
  gust_W_.y() = phi * gust_W_.y() + q * rng_.Normal();
}

Mat3 RotationZYX(const Vec3& e) {
  // MATH.md §1, (2.5) fixed.
  const double cf = std::cos(e.x()), sf = std::sin(e.x());
  const double ct = std::cos(e.y()), st = std::sin(e.y());
  const double cp = std::cos(e.z()), sp = std::sin(e.z());
  Mat3 R;
  R << cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf,  //
      sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf,   //
      -st, ct * sf, ct * cf;
  return R;
}

Vec4 RotorWrench(const QuadrotorParams& prm, const Vec4& w) {
  // (2.23)-(2.26), kept.
  const Vec4 w2 = w.cwiseProduct(w);
  return {prm.c_t_N_s2 * w2.sum(),                     //
          prm.arm_m * prm.c_t_N_s2 * (w2[3] - w2[1]),  //
          prm.arm_m * prm.c_t_N_s2 * (w2[2] - w2[0]),  //
          prm.c_d_N_m_s2 * (-w2[0] + w2[1] - w2[2] + w2[3])};
}

double ResidualRotorSpeed(const Vec4& w) { return -w[0] + w[1] - w[2] + w[3]; }  // (2.27)

PlantVector PlantDerivative(const QuadrotorParams& prm, const PlantVector& x, const Vec4& omega_ref, const Vec3& wind_W,
                            const WindParams& wind) {
  const Vec3 v = x.segment<3>(idx::kV);
  const Vec3 e = x.segment<3>(idx::kEuler);
  const Vec3 w = x.segment<3>(idx::kOmega);
  const Vec4 rotor = x.segment<4>(idx::kRotor);

  const Vec4 wrench = RotorWrench(prm, rotor);
  const double Om = ResidualRotorSpeed(rotor);

  // Translation, inertial form: m v_dot = R e3 U1 - m g e3 + F_aero. MATH.md §2.
  const double cf = std::cos(e.x()), sf = std::sin(e.x());
  const double ct = std::cos(e.y()), st = std::sin(e.y());
  const double cp = std::cos(e.z()), sp = std::sin(e.z());
  const Vec3 Re3(cp * st * cf + sp * sf, sp * st * cf - cp * sf, ct * cf);
  Vec3 acc = Re3 * (wrench[0] / prm.mass_kg);
  acc.z() -= prm.g_m_s2;
  Vec3 p_dot = v;
  switch (wind.mode) {
    case WindMode::kDrag: {
      // F_aero = -1/2 rho C_d A |v - V_w| (v - V_w)
      const Vec3 v_rel = v - wind_W;
      acc -= (0.5 * wind.rho_cd_a_kg_m / prm.mass_kg) * v_rel.norm() * v_rel;
      break;
    }
    case WindMode::kVelocity:
      p_dot += wind_W;
      break;
    case WindMode::kAccel:
      acc += wind_W;
      break;
    case WindMode::kNone:
      break;
  }

  // Euler kinematics, (2.6) fixed: (3,2) entry is +s_phi / c_theta.
  const double tt = st / ct;
  const Vec3 e_dot(w.x() + sf * tt * w.y() + cf * tt * w.z(),  //
                   cf * w.y() - sf * w.z(),                    //
                   (sf * w.y() + cf * w.z()) / ct);

  // Body rates, (2.20)-(2.22) kept: I w_dot = -w x I w - J_tp Om (w x e3) + tau.
  const double p = w.x(), q = w.y(), r = w.z();
  const Vec3 w_dot(((prm.Iyy_kg_m2 - prm.Izz_kg_m2) * q * r - prm.Jtp_kg_m2 * q * Om + wrench[1]) / prm.Ixx_kg_m2,
                   ((prm.Izz_kg_m2 - prm.Ixx_kg_m2) * r * p + prm.Jtp_kg_m2 * p * Om + wrench[2]) / prm.Iyy_kg_m2,
                   ((prm.Ixx_kg_m2 - prm.Iyy_kg_m2) * p * q + wrench[3]) / prm.Izz_kg_m2);

  PlantVector dx;
  dx.segment<3>(idx::kP) = p_dot;
  dx.segment<3>(idx::kV) = acc;
  dx.segment<3>(idx::kEuler) = e_dot;
  dx.segment<3>(idx::kOmega) = w_dot;
  // Rotor lag (2.28) kept.
  dx.segment<4>(idx::kRotor) = (omega_ref - rotor) / prm.t_act_s;
  return dx;
}

PlantVector Rk4Step(const QuadrotorParams& prm, const PlantVector& x, const Vec4& omega_ref, const WindField& wind,
                    double t_s, double h_s) {
  const WindParams& wp = wind.params();
  const Vec3 w0 = wind.Velocity(t_s);
  const Vec3 wm = wind.Velocity(t_s + 0.5 * h_s);
  const Vec3 w1 = wind.Velocity(t_s + h_s);
  const PlantVector k1 = PlantDerivative(prm, x, omega_ref, w0, wp);
  const PlantVector k2 = PlantDerivative(prm, x + (0.5 * h_s) * k1, omega_ref, wm, wp);
  const PlantVector k3 = PlantDerivative(prm, x + (0.5 * h_s) * k2, omega_ref, wm, wp);
  const PlantVector k4 = PlantDerivative(prm, x + h_s * k3, omega_ref, w1, wp);
  return x + (h_s / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

PlantVector HoverState(const QuadrotorParams& prm, const Vec3& p_W, double yaw_rad) {
  PlantVector x = PlantVector::Zero();
  x.segment<3>(idx::kP) = p_W;
  x[idx::kEuler + 2] = yaw_rad;
  x.segment<4>(idx::kRotor).setConstant(prm.HoverRotorSpeed());
  return x;
}

}  // namespace swarm::core
