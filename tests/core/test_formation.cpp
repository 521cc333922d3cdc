// Formation law checks, MATH.md §7.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "swarm/core/formation.hpp"

namespace swarm::core {
namespace {

LeaderEstimate LeaderAt(double t) {
  // A leader on a circle with a yaw rate: exercises M's omega_L terms.
  LeaderEstimate L;
  const double w = 0.4;
  L.p_W = Vec3(3 * std::sin(t), 3 * std::cos(t), 0.25 * t);
  L.v_W = Vec3(3 * std::cos(t), -3 * std::sin(t), 0.25);
  L.a_ref_W = Vec3(-3 * std::sin(t), -3 * std::cos(t), 0);
  L.yaw_rad = WrapAngle(0.3 + w * t);
  L.yaw_rate_rad_s = w;
  return L;
}

TEST(Formation, ErrorDynamicsMatchEq76) {
  // x_dot = M(x) + N(x) v (7.6)-(7.11), with lambda from (7.1) as fixed in MATH.md §7.
  // M + N v against a numerical derivative of x = [lambda^d - R(psi_L)^T (p_F - p_L),
  // psi_F - psi_L] along the kinematics (7.4) with random states and inputs.
  Rng rng(3);
  for (int trial = 0; trial < 50; ++trial) {
    const Vec2 lam_d(rng.Uniform(-4, 4), rng.Uniform(-4, 4));
    const Vec2 pF(rng.Uniform(-5, 5), rng.Uniform(-5, 5)), pL(rng.Uniform(-5, 5), rng.Uniform(-5, 5));
    const Vec2 vL(rng.Uniform(-3, 3), rng.Uniform(-3, 3));
    const double psiF = rng.Uniform(-3, 3), psiL = rng.Uniform(-3, 3), wL = rng.Uniform(-1, 1);
    const Vec3 v(rng.Uniform(-2, 2), rng.Uniform(-2, 2), rng.Uniform(-1, 1));  // body velocity, omega_F
    auto err = [&](double h) {
      const double pl = psiL + wL * h, pf = psiF + v.z() * h;
      const Mat2 RF = Eigen::Rotation2Dd(psiF).toRotationMatrix();
      const Vec2 pFh = pF + RF * v.head<2>() * h;  // first order is enough for the derivative
      const Vec2 pLh = pL + vL * h;
      const Mat2 RL = Eigen::Rotation2Dd(pl).toRotationMatrix();
      const Vec2 lam = RL.transpose() * (pFh - pLh);
      return Vec3(lam_d.x() - lam.x(), lam_d.y() - lam.y(), pf - pl);
    };
    const double h = 1e-6;
    const Vec3 numeric = (err(h) - err(-h)) / (2 * h);
    const Vec3 x = err(0.0);
    const Vec2 vLb = Eigen::Rotation2Dd(psiL).toRotationMatrix().transpose() * vL;  // (7.5)
    const Vec3 M(x.y() * wL + vLb.x() - wL * lam_d.y(), -x.x() * wL + vLb.y() + wL * lam_d.x(), -wL);
    const double c = std::cos(x.z()), s = std::sin(x.z());
    Eigen::Matrix3d N;
    N << -c, s, 0, -s, -c, 0, 0, 0, 1;
    EXPECT_LT((numeric - (M + N * v)).norm(), 1e-6) << "trial " << trial;
  }
}

TEST(Formation, SlidingVariableStartsAtZeroAndErrorDecaysExponentially) {
  // int x(0) = -x(0)/k_f gives s(0) = 0, and with s = 0, x_dot = -k_f x: x(t) = x(0) e^(-k_f t).
  FormationGains g;
  FormationLaw law(FormationLawType::kIsmc, g, Vec2(1.0, 1.7), 0.0);
  const double dt = 1e-3;
  const Vec3 pF(-1.0, -0.5, 0.0);
  law.Reset(pF, 0.0, LeaderAt(0.0));
  law.Update(LeaderAt(0.0), dt);
  const Vec3 x0 = law.debug().x;
  EXPECT_LT(law.debug().s.norm(), 1e-3);
  for (int k = 1; k <= 3000; ++k) law.Update(LeaderAt(k * dt), dt);
  const Vec3 x3 = law.debug().x;
  const double expected = std::exp(-g.k_f_1_s * 3.0);
  EXPECT_NEAR(x3.head<2>().norm() / x0.head<2>().norm(), expected, 0.01);
  EXPECT_LT(law.debug().s.norm(), 1e-3);
}

TEST(Formation, SlotReferenceMatchesLeaderFrameOffset) {
  LeaderEstimate L;
  L.p_W = Vec3(1, 2, 3);
  L.yaw_rad = kPi / 2;  // leader faces +y: its x axis is world +y
  L.yaw_rate_rad_s = 0.5;
  const SlotKinematics s = SlotKinematicsOf(L, Vec2(2.0, 0.0), 0.5);
  EXPECT_NEAR(s.p_W.x(), 1.0, 1e-12);
  EXPECT_NEAR(s.p_W.y(), 4.0, 1e-12);
  EXPECT_NEAR(s.p_W.z(), 3.5, 1e-12);
  // Velocity of a point fixed in the rotating frame: w x r = 0.5 * (-2, 0).
  EXPECT_NEAR(s.v_W.x(), -1.0, 1e-12);
  EXPECT_NEAR(s.v_W.y(), 0.0, 1e-12);
  // Centripetal acceleration -w^2 r.
  EXPECT_NEAR(s.a_W.y(), -0.25 * 2.0, 1e-12);
}

TEST(Formation, ReferenceAccelerationIsExactOnTheSlidingManifold) {
  // MATH.md §7: p_ddot_d = p_ddot_slot - k_f (p_v_dot - p_slot_dot) is the derivative of the
  // virtual follower's velocity when s = 0, e_psi = 0 and psi_L_ddot = 0. Check against a
  // finite difference of the commanded velocity. The derivation needs omega_L = 0 too: with a
  // turning leader the neglected term is (omega_L^2 + k_f omega_L S) R x, which vanishes only
  // as x -> 0 (see docs/controllers.md). So the leader here flies the S path with fixed yaw.
  auto s_path = [](double t) {
    LeaderEstimate L;
    L.p_W = Vec3(0.25 * t, 3 * std::cos(t), 0.25 * t);
    L.v_W = Vec3(0.25, -3 * std::sin(t), 0.25);
    L.a_ref_W = Vec3(0, -3 * std::cos(t), 0);
    return L;
  };
  FormationLaw law(FormationLawType::kIsmc, FormationGains{}, Vec2(1.0, 1.7), 0.0);
  const double dt = 1e-4;
  const LeaderEstimate L0 = s_path(0.0);
  law.Reset(Vec3(L0.p_W.x() + 0.2, L0.p_W.y() + 1.2, 0.0), L0.yaw_rad, L0);
  FlightReference prev = law.Update(L0, dt);
  double worst = 0.0;
  for (int k = 1; k < 20000; ++k) {
    const FlightReference r = law.Update(s_path(k * dt), dt);
    if (k > 100) {
      const Vec3 fd = (r.v_W - prev.v_W) / dt;
      worst = std::max(worst, (fd.head<2>() - r.a_W.head<2>()).norm());
    }
    prev = r;
  }
  // O(dt) finite-difference error of a signal with jerk ~ 3 m/s^3.
  EXPECT_LT(worst, 2e-3);
}

}  // namespace
}  // namespace swarm::core
