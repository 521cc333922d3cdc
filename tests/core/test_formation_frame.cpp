// The formation frame, MATH.md §7 "The formation frame": which yaw rotates the slot offsets
// ("leader", "reference", "world"), the slot's derivatives in each, and the law flying them.
#include <gtest/gtest.h>

#include <cmath>

#include "swarm/core/agent_core.hpp"
#include "swarm/core/formation.hpp"

namespace swarm::core {
namespace {

LeaderEstimate Leader(double yaw, double yaw_rate) {
  LeaderEstimate L;
  L.p_W = Vec3(1, 2, 3);
  L.v_W = Vec3(0.5, -0.25, 0.1);
  L.a_ref_W = Vec3(-0.3, 0.2, 0.05);
  L.yaw_rad = yaw;
  L.yaw_rate_rad_s = yaw_rate;
  return L;
}

TrajectoryPoint Reference(double yaw, double rate, double accel) {
  TrajectoryPoint tp;
  tp.yaw_rad = yaw;
  tp.yaw_rate_rad_s = rate;
  tp.yaw_accel_rad_s2 = accel;
  return tp;
}

void ExpectNear(const Vec3& a, const Vec3& b, const char* what) {
  EXPECT_LT((a - b).norm(), 1e-12) << what << ": " << a.transpose() << " vs " << b.transpose();
}

const Vec2 kOffset(-2.0, 1.0);

TEST(FormationFrame, YawOfEachFrame) {
  const LeaderEstimate L = Leader(0.7, 0.2);
  const TrajectoryPoint ref = Reference(-0.4, 0.3, -0.1);
  const FrameYaw leader = FrameYawOf(FormationFrame::kLeader, L, ref);
  EXPECT_EQ(leader.yaw_rad, 0.7);
  EXPECT_EQ(leader.rate_rad_s, 0.2);
  EXPECT_EQ(leader.accel_rad_s2, 0.0);
  const FrameYaw reference = FrameYawOf(FormationFrame::kReference, L, ref);
  EXPECT_EQ(reference.yaw_rad, -0.4);
  EXPECT_EQ(reference.rate_rad_s, 0.3);
  EXPECT_EQ(reference.accel_rad_s2, -0.1);
  const FrameYaw world = FrameYawOf(FormationFrame::kWorld, L, ref);
  EXPECT_EQ(world.yaw_rad, 0.0);
  EXPECT_EQ(world.rate_rad_s, 0.0);
  EXPECT_EQ(world.accel_rad_s2, 0.0);
}

TEST(FormationFrame, WorldSlotIsTheOffsetUnrotated) {
  const LeaderEstimate L = Leader(kPi / 2, 0.5);  // a turning leader: must not matter
  const SlotKinematics s = SlotKinematicsOf(L, FrameYawOf(FormationFrame::kWorld, L, Reference(1, 1, 1)), kOffset, 0.5);
  ExpectNear(s.p_W, Vec3(1 - 2, 2 + 1, 3.5), "p");
  ExpectNear(s.v_W, L.v_W, "v");
  ExpectNear(s.a_W, L.a_ref_W, "a");
}

TEST(FormationFrame, ReferenceSlotIsRotatedByTheTrajectoryYawNotTheLeaders) {
  const TrajectoryPoint ref = Reference(kPi / 2, 0.5, 0.2);  // the path's x axis is world +y
  const SlotKinematics a =
      SlotKinematicsOf(Leader(0.0, 0.0), FrameYawOf(FormationFrame::kReference, Leader(0.0, 0.0), ref), kOffset, 0.0);
  const LeaderEstimate yawed = Leader(0.3, -0.7);  // same position, other measured yaw and rate
  const SlotKinematics b = SlotKinematicsOf(yawed, FrameYawOf(FormationFrame::kReference, yawed, ref), kOffset, 0.0);
  // R(pi/2) (-2, 1) = (-1, -2).
  ExpectNear(a.p_W, Vec3(1 - 1, 2 - 2, 3), "p");
  // v = v_L + w R S lambda = v_L + 0.5 (2, -1); a = a_L + (w_dot R S - w^2 R) lambda.
  ExpectNear(a.v_W, Vec3(0.5 + 1.0, -0.25 - 0.5, 0.1), "v");
  ExpectNear(a.a_W, Vec3(-0.3 + 0.2 * 2 + 0.25 * 1, 0.2 - 0.2 * 1 + 0.25 * 2, 0.05), "a");
  EXPECT_EQ(a.p_W, b.p_W);
  EXPECT_EQ(a.v_W, b.v_W);
  EXPECT_EQ(a.a_W, b.a_W);
}

TEST(FormationFrame, LeaderSlotIsThePapersSlot) {
  const LeaderEstimate L = Leader(kPi / 2, 0.5);
  const SlotKinematics paper = SlotKinematicsOf(L, kOffset, 0.5);
  const SlotKinematics s =
      SlotKinematicsOf(L, FrameYawOf(FormationFrame::kLeader, L, Reference(1, 1, 1)), kOffset, 0.5);
  EXPECT_EQ(s.p_W, paper.p_W);
  EXPECT_EQ(s.v_W, paper.v_W);
  EXPECT_EQ(s.a_W, paper.a_W);
  ExpectNear(s.p_W, Vec3(1 - 1, 2 - 2, 3.5), "p");  // R(pi/2) (-2, 1) = (-1, -2)
  ExpectNear(s.v_W, Vec3(0.5 + 1.0, -0.25 - 0.5, 0.1), "v");
  ExpectNear(s.a_W, Vec3(-0.3 + 0.25 * 1, 0.2 + 0.25 * 2, 0.05), "a");  // -w^2 R lambda only
}

TEST(FormationFrame, SlotDerivativesMatchFiniteDifferencesWithATurningFrame) {
  // psi_f(t) = 0.3 + 0.5 t + 0.4 t^2 (psi_f_ddot != 0) and a leader on a circle: the slot's
  // velocity and acceleration of MATH.md §7 against central differences of its position.
  auto at = [](double t) {
    LeaderEstimate L;
    L.p_W = Vec3(3 * std::sin(t), 3 * std::cos(t), 0.25 * t);
    L.v_W = Vec3(3 * std::cos(t), -3 * std::sin(t), 0.25);
    L.a_ref_W = Vec3(-3 * std::sin(t), -3 * std::cos(t), 0);
    const FrameYaw f{0.3 + 0.5 * t + 0.4 * t * t, 0.5 + 0.8 * t, 0.8};
    return SlotKinematicsOf(L, f, kOffset, 0.0);
  };
  const double h = 1e-4;
  for (double t : {0.0, 0.7, 2.1}) {
    const Vec3 v_fd = (at(t + h).p_W - at(t - h).p_W) / (2 * h);
    const Vec3 a_fd = (at(t + h).v_W - at(t - h).v_W) / (2 * h);
    EXPECT_LT((v_fd - at(t).v_W).norm(), 1e-6) << "t = " << t;
    EXPECT_LT((a_fd - at(t).a_W).norm(), 1e-6) << "t = " << t;
  }
}

TEST(FormationFrame, IsmcFollowerSettlesOnTheWorldSlotWhileTheLeaderTurns) {
  // A leader hovering and spinning at 0.4 rad/s: in the world frame the slot stays put and the
  // virtual follower's yaw reference is 0; in the leader's frame the slot circles.
  FormationLaw world(FormationLawType::kIsmc, FormationGains{}, kOffset, 0.0);
  FormationLaw leader(FormationLawType::kIsmc, FormationGains{}, kOffset, 0.0);
  auto spinning = [](double t) {
    LeaderEstimate L;
    L.yaw_rad = WrapAngle(0.4 * t);
    L.yaw_rate_rad_s = 0.4;
    return L;
  };
  const double dt = 1e-3;
  const LeaderEstimate L0 = spinning(0.0);
  const FrameYaw none = FrameYawOf(FormationFrame::kWorld, L0, {});
  world.Reset(Vec3(0.5, 0.5, 0), 0.2, L0, none);
  leader.Reset(Vec3(0.5, 0.5, 0), 0.2, L0);
  FlightReference rw, rl;
  for (int k = 0; k <= 15000; ++k) {
    const LeaderEstimate L = spinning(k * dt);
    rw = world.Update(L, FrameYawOf(FormationFrame::kWorld, L, {}), dt);
    rl = leader.Update(L, dt);
  }
  EXPECT_LT((rw.p_W.head<2>() - kOffset).norm(), 1e-4);
  EXPECT_LT(std::abs(rw.yaw_rad), 1e-4);
  EXPECT_LT(rw.v_W.head<2>().norm(), 1e-4);
  const LeaderEstimate Lend = spinning(15.0);
  EXPECT_LT((rl.p_W - SlotKinematicsOf(Lend, kOffset, 0.0).p_W).head<2>().norm(), 1e-2);
  EXPECT_GT((rl.p_W.head<2>() - kOffset).norm(), 0.5);  // the leader's frame has turned 6 rad
}

TEST(FormationFrame, AgentTakesTheFrameFromItsMission) {
  Mission m;
  m.trajectory.type = TrajectoryType::kSpiral;
  SlotSpec s;
  s.id = 1;
  s.offset_m = kOffset;
  m.slots.push_back(s);
  const LeaderEstimate L = Leader(0.7, 0.2);
  AgentCore follower(1, Vec3::Zero());
  for (const FormationFrame f : {FormationFrame::kLeader, FormationFrame::kReference, FormationFrame::kWorld}) {
    m.formation_frame = f;
    follower.SetMission(m);
    const TrajectoryPoint ref = follower.ReferenceAt(2.5);
    const FrameYaw got = follower.FormationFrameAt(L, 2.5);
    const FrameYaw want = FrameYawOf(f, L, ref);
    EXPECT_EQ(got.yaw_rad, want.yaw_rad) << ToString(f);
    EXPECT_EQ(got.rate_rad_s, want.rate_rad_s) << ToString(f);
    EXPECT_EQ(got.yaw_rad, f == FormationFrame::kLeader ? 0.7 : 0.0) << ToString(f);
  }
  // The reference trajectory is the mission's (every type has psi_ref = 0, MATH.md §4) and
  // rests after the end.
  EXPECT_EQ(follower.ReferenceAt(2.5).p_W, Trajectory(m.trajectory).Sample(2.5).p_W);
  EXPECT_EQ(follower.ReferenceAt(m.duration_s + 1).v_W, Vec3::Zero());
}

}  // namespace
}  // namespace swarm::core
