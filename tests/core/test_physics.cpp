// Physics checks of the plant, MATH.md §1-3. Tolerances: RK4 with h = 1 ms has a local error
// of O(h^5); quantities that are exact for the model are checked to ~1e-9 relative.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "swarm/core/mixer.hpp"
#include "swarm/core/plant.hpp"

namespace swarm::core {
namespace {

const QuadrotorParams kP{};
const WindParams kNoWind{.mode = WindMode::kNone};

PlantVector Integrate(PlantVector x, const Vec4& omega_ref, double T, double h, const WindParams& wp = kNoWind) {
  WindField wind(wp);
  const int n = static_cast<int>(std::lround(T / h));
  for (int i = 0; i < n; ++i) x = Rk4Step(kP, x, omega_ref, wind, i * h, h);
  return x;
}

TEST(Plant, HoverRotorSpeedMatchesMath) {
  // MATH.md §2: Omega_h = sqrt(m g / (4 c_T)) = 503.1 rad/s.
  EXPECT_NEAR(kP.HoverRotorSpeed(), 503.1, 0.05);
  // omega_max is defined by 4 c_T omega_max^2 = 50 N.
  EXPECT_NEAR(4.0 * kP.c_t_N_s2 * kP.omega_max_rad_s * kP.omega_max_rad_s, 50.0, 1e-3);
}

TEST(Plant, HoverEquilibriumHolds) {
  const PlantVector x0 = HoverState(kP, Vec3(1, 2, 3));
  const Vec4 w = Vec4::Constant(kP.HoverRotorSpeed());
  const PlantVector dx = PlantDerivative(kP, x0, w, Vec3::Zero(), kNoWind);
  EXPECT_LT(dx.cwiseAbs().maxCoeff(), 1e-12);
  const PlantVector x1 = Integrate(x0, w, 10.0, 1e-3);
  EXPECT_LT((x1 - x0).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Plant, FreeFallAtZeroThrust) {
  PlantVector x0 = HoverState(kP, Vec3(0, 0, 100));
  x0.segment<4>(idx::kRotor).setZero();
  const double T = 2.0;
  const PlantVector x1 = Integrate(x0, Vec4::Zero(), T, 1e-3);
  EXPECT_NEAR(x1[idx::kP + 2], 100.0 - 0.5 * kP.g_m_s2 * T * T, 1e-9);
  EXPECT_NEAR(x1[idx::kV + 2], -kP.g_m_s2 * T, 1e-9);
  EXPECT_NEAR(x1[idx::kP], 0.0, 1e-12);
}

TEST(Plant, PureYawTorqueGivesTauOverIzz) {
  // Rotors 2, 4 faster and 1, 3 slower by the same squared amount: no thrust change, no roll
  // or pitch torque, tau_psi = 4 c_d d (2.26).
  const double h2 = kP.HoverRotorSpeed() * kP.HoverRotorSpeed();
  const double d = 2000.0;
  PlantVector x = HoverState(kP, Vec3::Zero());
  x.segment<4>(idx::kRotor) = Vec4(std::sqrt(h2 - d), std::sqrt(h2 + d), std::sqrt(h2 - d), std::sqrt(h2 + d));
  const PlantVector dx = PlantDerivative(kP, x, x.segment<4>(idx::kRotor), Vec3::Zero(), kNoWind);
  const double tau = 4.0 * kP.c_d_N_m_s2 * d;
  EXPECT_NEAR(dx[idx::kOmega + 2], tau / kP.Izz_kg_m2, 1e-9);
  EXPECT_NEAR(dx[idx::kOmega + 0], 0.0, 1e-12);
  EXPECT_NEAR(dx[idx::kOmega + 1], 0.0, 1e-12);
  EXPECT_NEAR(dx[idx::kV + 2], 0.0, 1e-9);
}

TEST(Plant, GyroscopicCouplingSign) {
  // (2.20)-(2.21): p_dot has -J_tp q Omega / Ixx, q_dot has +J_tp p Omega / Iyy, with
  // Omega = -w1 + w2 - w3 + w4 (2.27).
  PlantVector x = HoverState(kP, Vec3::Zero());
  const double h = kP.HoverRotorSpeed();
  x.segment<4>(idx::kRotor) = Vec4(h - 10, h + 10, h - 10, h + 10);  // Omega = +40 rad/s
  const double Om = ResidualRotorSpeed(x.segment<4>(idx::kRotor));
  ASSERT_NEAR(Om, 40.0, 1e-9);
  const Vec4 rotor = x.segment<4>(idx::kRotor);
  const Vec4 wrench = RotorWrench(kP, rotor);
  x[idx::kOmega + 1] = 0.5;  // q only
  PlantVector dx = PlantDerivative(kP, x, rotor, Vec3::Zero(), kNoWind);
  EXPECT_NEAR(dx[idx::kOmega + 0], (-kP.Jtp_kg_m2 * 0.5 * Om + wrench[1]) / kP.Ixx_kg_m2, 1e-12);
  EXPECT_LT(dx[idx::kOmega + 0] - wrench[1] / kP.Ixx_kg_m2, 0.0);
  x[idx::kOmega + 1] = 0.0;
  x[idx::kOmega + 0] = 0.5;  // p only
  dx = PlantDerivative(kP, x, rotor, Vec3::Zero(), kNoWind);
  EXPECT_GT(dx[idx::kOmega + 1] - wrench[2] / kP.Iyy_kg_m2, 0.0);
  EXPECT_NEAR(dx[idx::kOmega + 1], (kP.Jtp_kg_m2 * 0.5 * Om + wrench[2]) / kP.Iyy_kg_m2, 1e-12);
}

TEST(Plant, TorqueFreeRotationConservesMomentumAndEnergy) {
  // Rotors off: no torque and Omega = 0, so I w_dot = -w x I w. The inertial angular
  // momentum R I w and the kinetic energy w.Iw/2 are invariants. Spin about the minor axis z
  // keeps theta far from the Euler singularity.
  PlantVector x = PlantVector::Zero();
  x.segment<3>(idx::kOmega) = Vec3(0.3, -0.2, 3.0);
  const Vec3 I(kP.Ixx_kg_m2, kP.Iyy_kg_m2, kP.Izz_kg_m2);
  auto momentum = [&](const PlantVector& s) {
    return Vec3(RotationZYX(s.segment<3>(idx::kEuler)) * I.cwiseProduct(s.segment<3>(idx::kOmega)));
  };
  auto energy = [&](const PlantVector& s) {
    const Vec3 w = s.segment<3>(idx::kOmega);
    return 0.5 * w.dot(I.cwiseProduct(w));
  };
  const Vec3 H0 = momentum(x);
  const double E0 = energy(x);
  const PlantVector x1 = Integrate(x, Vec4::Zero(), 5.0, 1e-4);
  EXPECT_LT((momentum(x1) - H0).norm() / H0.norm(), 1e-8);
  EXPECT_LT(std::abs(energy(x1) - E0) / E0, 1e-8);
  // The motion is not trivial: the body rates changed.
  EXPECT_GT((x1.segment<3>(idx::kOmega) - x.segment<3>(idx::kOmega)).norm(), 0.05);
}

TEST(Plant, RotorLagTimeConstant) {
  // (2.28): first-order lag, after one T_act the rotor has covered 1 - 1/e of a step.
  const double h0 = kP.HoverRotorSpeed();
  const PlantVector x0 = HoverState(kP, Vec3(0, 0, 10));
  const Vec4 ref = Vec4::Constant(h0 + 50.0);
  const PlantVector x1 = Integrate(x0, ref, kP.t_act_s, 1e-4);
  const double frac = (x1[idx::kRotor] - h0) / 50.0;
  EXPECT_NEAR(frac, 1.0 - std::exp(-1.0), 1e-9);
}

TEST(Plant, InertialFormAgreesWithBodyFrameEquations) {
  // (2.17)-(2.19) as corrected in MATH.md §2: with body velocities (u, v, w) = R^T v_W,
  //   u_dot = r v - q w + g s_theta, v_dot = p w - r u - g c_theta s_phi,
  //   w_dot = q u - p v - g c_theta c_phi + U1/m.
  // The inertial plant is differentiated numerically along its own solution.
  Rng rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    PlantVector x = HoverState(kP, Vec3::Zero());
    x.segment<3>(idx::kV) = Vec3(rng.Uniform(-3, 3), rng.Uniform(-3, 3), rng.Uniform(-3, 3));
    x.segment<3>(idx::kEuler) = Vec3(rng.Uniform(-0.5, 0.5), rng.Uniform(-0.5, 0.5), rng.Uniform(-3, 3));
    x.segment<3>(idx::kOmega) = Vec3(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1));
    for (int i = 0; i < 4; ++i) x[idx::kRotor + i] = rng.Uniform(400, 600);
    const Vec4 ref = x.segment<4>(idx::kRotor);
    WindField none(kNoWind);
    auto body_vel = [](const PlantVector& s) {
      return Vec3(RotationZYX(s.segment<3>(idx::kEuler)).transpose() * s.segment<3>(idx::kV));
    };
    const double h = 1e-5;
    const PlantVector xp = Rk4Step(kP, x, ref, none, 0.0, h);
    const PlantVector xm = Rk4Step(kP, x, ref, none, 0.0, -h);
    const Vec3 numeric = (body_vel(xp) - body_vel(xm)) / (2 * h);

    const Vec3 uvw = body_vel(x);
    const double p = x[idx::kOmega], q = x[idx::kOmega + 1], r = x[idx::kOmega + 2];
    const double phi = x[idx::kEuler], th = x[idx::kEuler + 1];
    const double U1 = RotorWrench(kP, x.segment<4>(idx::kRotor))[0];
    const double g = kP.g_m_s2;
    const Vec3 analytic(r * uvw.y() - q * uvw.z() + g * std::sin(th),
                        p * uvw.z() - r * uvw.x() - g * std::cos(th) * std::sin(phi),
                        q * uvw.x() - p * uvw.y() - g * std::cos(th) * std::cos(phi) + U1 / kP.mass_kg);
    EXPECT_LT((numeric - analytic).norm(), 1e-6) << "trial " << trial;
  }
}

TEST(Plant, RotationMatrixIsOrthonormalZyx) {
  const Vec3 e(0.3, -0.4, 2.0);
  const Mat3 R = RotationZYX(e);
  EXPECT_LT((R * R.transpose() - Mat3::Identity()).norm(), 1e-12);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  // Composition Rz Ry Rx.
  const Mat3 Rx = Eigen::AngleAxisd(e.x(), Vec3::UnitX()).toRotationMatrix();
  const Mat3 Ry = Eigen::AngleAxisd(e.y(), Vec3::UnitY()).toRotationMatrix();
  const Mat3 Rz = Eigen::AngleAxisd(e.z(), Vec3::UnitZ()).toRotationMatrix();
  EXPECT_LT((R - Rz * Ry * Rx).norm(), 1e-12);
}

TEST(Plant, DragOpposesAirRelativeVelocity) {
  // MATH.md §2: 0.55 N at 3 m/s in still air -> 0.17 m/s^2.
  WindParams wp;  // drag
  PlantVector x = HoverState(kP, Vec3::Zero());
  x[idx::kV] = 3.0;
  const PlantVector dx = PlantDerivative(kP, x, x.segment<4>(idx::kRotor), Vec3::Zero(), wp);
  EXPECT_NEAR(dx[idx::kV] * kP.mass_kg, -0.5 * 0.1225 * 9.0, 1e-9);
  EXPECT_NEAR(-dx[idx::kV], 0.17, 0.005);
}

TEST(Wind, ModesEnterWhereMathSaysTheyDo) {
  // MATH.md §2: 'velocity' adds V_w to p_dot, 'accel' adds it to v_dot, 'none' ignores it,
  // 'drag' acts through the air-relative velocity.
  const PlantVector x = HoverState(kP, Vec3::Zero());
  const Vec4 w = x.segment<4>(idx::kRotor);
  const Vec3 Vw(0.4, -0.3, 0.0);
  WindParams vel{.mode = WindMode::kVelocity}, acc{.mode = WindMode::kAccel}, none{.mode = WindMode::kNone};
  WindParams drag{.mode = WindMode::kDrag};
  PlantVector d = PlantDerivative(kP, x, w, Vw, vel);
  EXPECT_NEAR(d[idx::kP], 0.4, 1e-12);
  EXPECT_NEAR(d[idx::kV], 0.0, 1e-12);
  d = PlantDerivative(kP, x, w, Vw, acc);
  EXPECT_NEAR(d[idx::kP], 0.0, 1e-12);
  EXPECT_NEAR(d[idx::kV + 1], -0.3, 1e-12);
  d = PlantDerivative(kP, x, w, Vw, none);
  EXPECT_NEAR(d.segment<3>(idx::kV).norm(), 0.0, 1e-12);
  d = PlantDerivative(kP, x, w, Vw, drag);  // at rest in a 0.5 m/s wind: pushed downwind
  EXPECT_GT(d[idx::kV], 0.0);
  EXPECT_LT(d[idx::kV + 1], 0.0);
  EXPECT_NEAR(d[idx::kV] * kP.mass_kg, 0.5 * 0.1225 * 0.5 * 0.4, 1e-12);
}

TEST(Mixer, InvertsTheRotorMapInsideLimits) {
  const Vec4 u(33.0, 2.0, -1.5, 0.05);  // [U1, tau_phi/l, tau_theta/l, tau_psi]
  const MixerOutput m = Mix(kP, u);
  EXPECT_FALSE(m.saturated);
  const Vec4 w = RotorWrench(kP, m.omega_ref_rad_s);
  EXPECT_NEAR(w[0], u[0], 1e-9);
  EXPECT_NEAR(w[1] / kP.arm_m, u[1], 1e-9);
  EXPECT_NEAR(w[2] / kP.arm_m, u[2], 1e-9);
  EXPECT_NEAR(w[3], u[3], 1e-9);
}

TEST(Mixer, AttitudePriorityKeepsTorqueAndGivesUpThrust) {
  // At U1 = 50 N (omega_max on every rotor) no differential thrust is left; the mixer
  // keeps the roll torque and lowers the thrust (MATH.md §3).
  const Vec4 u(50.0, 5.0, 0.0, 0.0);
  const MixerOutput m = Mix(kP, u);
  EXPECT_TRUE(m.saturated);
  const Vec4 w = RotorWrench(kP, m.omega_ref_rad_s);
  EXPECT_NEAR(w[1] / kP.arm_m, 5.0, 1e-9);
  EXPECT_LT(w[0], 50.0);
  EXPECT_LE(m.omega_ref_rad_s.maxCoeff(), kP.omega_max_rad_s + 1e-9);
  EXPECT_GE(m.omega_ref_rad_s.minCoeff(), 0.0);
}

TEST(Wind, GustsAreSeededAndBounded) {
  WindParams wp;
  wp.gust_stddev_m_s = 0.3;
  wp.gust_seed = 42;
  WindField a(wp), b(wp);
  double sum_sq = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    a.Advance(1e-3);
    b.Advance(1e-3);
    ASSERT_EQ(a.Velocity(i * 1e-3), b.Velocity(i * 1e-3));
    const double g = a.Velocity(i * 1e-3).x() - 0.5 * std::sin(0.1 * i * 1e-3 - kPi);
    sum_sq += g * g;
  }
  // Stationary stddev of the OU gust; 200 s = 100 correlation times -> ~10% sampling error.
  EXPECT_NEAR(std::sqrt(sum_sq / n), 0.3, 0.08);
}

}  // namespace
}  // namespace swarm::core
