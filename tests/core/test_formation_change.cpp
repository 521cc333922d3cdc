// Formation changes (MATH.md §7 "Formation changes"): the minimum-jerk profile, the Hungarian
// assignment against brute force, the closest-approach check against dense time sampling, the
// slot schedule and the moving slot's kinematics; the closest-approach metrics (MATH.md §9).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <vector>

#include "swarm/core/formation.hpp"
#include "swarm/core/formation_change.hpp"
#include "swarm/core/rng.hpp"
#include "swarm/core/separation.hpp"

namespace swarm::core {
namespace {

SlotSpec Slot(int id, double x, double y, double dz = 0.0) {
  SlotSpec s;
  s.id = id;
  s.offset_m = Vec2(x, y);
  s.dz_m = dz;
  return s;
}

TEST(MinJerk, BoundaryConditionsAndPeaks) {
  const double T = 5.0;
  for (double t : {-1.0, 0.0}) {
    const MinJerk a = MinJerkAt(t, T);
    EXPECT_EQ(a.s, 0.0);
    EXPECT_EQ(a.ds_1_s, 0.0);
    EXPECT_EQ(a.dds_1_s2, 0.0);
  }
  for (double t : {T, T + 1.0}) {
    const MinJerk b = MinJerkAt(t, T);
    EXPECT_EQ(b.s, 1.0);
    EXPECT_EQ(b.ds_1_s, 0.0);
    EXPECT_EQ(b.dds_1_s2, 0.0);
  }
  // Position, rate and acceleration are continuous at both ends (1e-6 s inside).
  const MinJerk in0 = MinJerkAt(1e-6, T), in1 = MinJerkAt(T - 1e-6, T);
  EXPECT_NEAR(in0.s, 0.0, 1e-12);
  EXPECT_NEAR(in0.ds_1_s, 0.0, 1e-9);
  EXPECT_NEAR(in0.dds_1_s2, 0.0, 1e-5);
  EXPECT_NEAR(in1.s, 1.0, 1e-12);
  EXPECT_NEAR(in1.ds_1_s, 0.0, 1e-9);
  EXPECT_NEAR(in1.dds_1_s2, 0.0, 1e-5);
  EXPECT_NEAR(MinJerkAt(T / 2, T).s, 0.5, 1e-15);
  EXPECT_NEAR(MinJerkAt(T / 2, T).ds_1_s * T, kMinJerkPeakRate, 1e-12);
  EXPECT_NEAR(MinJerkAt(T * (3 - std::sqrt(3.0)) / 6, T).dds_1_s2 * T * T, kMinJerkPeakAccel, 1e-9);
  // The derivatives are those of s (central differences, h = 1e-5 s).
  const double h = 1e-5;
  for (double t = 0.3; t < T; t += 0.7) {
    const MinJerk m = MinJerkAt(t, T);
    EXPECT_NEAR((MinJerkAt(t + h, T).s - MinJerkAt(t - h, T).s) / (2 * h), m.ds_1_s, 1e-8) << t;
    EXPECT_NEAR((MinJerkAt(t + h, T).ds_1_s - MinJerkAt(t - h, T).ds_1_s) / (2 * h), m.dds_1_s2, 1e-8) << t;
  }
}

double CostOf(const std::vector<double>& c, std::size_t n, const std::vector<std::size_t>& col) {
  double sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) sum += c[i * n + col[i]];
  return sum;
}

TEST(Assignment, HungarianEqualsBruteForceOnRandomCases) {
  Rng rng(16);
  for (int trial = 0; trial < 300; ++trial) {
    const auto n = static_cast<std::size_t>(1 + trial % 7);
    std::vector<double> c(n * n);
    for (double& x : c) x = trial % 3 == 0 ? std::floor(rng.Uniform(0.0, 4.0)) : rng.Uniform(0.0, 50.0);  // ties too
    const std::vector<std::size_t> col = MinCostAssignment(c, n);
    std::vector<std::size_t> perm(n);
    std::iota(perm.begin(), perm.end(), 0);
    std::vector<bool> used(n, false);
    for (std::size_t j : col) {
      ASSERT_LT(j, n);
      EXPECT_FALSE(used[j]) << "not a permutation";
      used[j] = true;
    }
    double best = std::numeric_limits<double>::infinity();
    do {
      best = std::min(best, CostOf(c, n, perm));
    } while (std::next_permutation(perm.begin(), perm.end()));
    EXPECT_NEAR(CostOf(c, n, col), best, 1e-5 * static_cast<double>(n)) << "trial " << trial;  // 1e-6 quantisation
    EXPECT_EQ(MinCostAssignment(c, n), col) << "deterministic";
  }
}

TEST(Assignment, TiesGoToTheLowestIndices) {
  const std::vector<double> zero(16, 0.0);
  EXPECT_EQ(MinCostAssignment(zero, 4), (std::vector<std::size_t>{0, 1, 2, 3}));
}

TEST(Assignment, OptimalPlanMinimisesSquaredTravel) {
  // A line 1, 2 at x = 1, 2 going to x = 2, 1: "optimal" keeps both in place.
  const std::vector<SlotSpec> cur = {Slot(1, 1, 0), Slot(2, 2, 0)};
  const std::vector<SlotSpec> next = {Slot(1, 2, 0), Slot(2, 1, 0)};
  const FormationChangePlan p = PlanFormationChange(cur, next, 4.0, FormationAssign::kOptimal, 0.5, 0);
  EXPECT_EQ(p.slots[0].id, 2);
  EXPECT_EQ(p.slots[1].id, 1);
  EXPECT_FALSE(p.conflict.has_value());
  EXPECT_EQ(p.transition_s, 4.0);
}

TEST(TransitionCheck, SwapWithIdsIsAConflictAtMidTransition) {
  const std::vector<SlotSpec> cur = {Slot(1, -2, 1), Slot(2, 2, 1)};
  const std::vector<SlotSpec> swap = {Slot(1, 2, 1), Slot(2, -2, 1)};
  const FormationChangePlan p = PlanFormationChange(cur, swap, 4.0, FormationAssign::kIds, 0.5, 0);
  ASSERT_TRUE(p.conflict.has_value());
  EXPECT_EQ(p.conflict->id_a, 1);
  EXPECT_EQ(p.conflict->id_b, 2);
  EXPECT_NEAR(p.conflict->distance_m, 0.0, 1e-12);
  EXPECT_NEAR(p.conflict->t_s, 2.0, 1e-9);  // s(t) = 1/2 at t = T/2
  const FormationChangePlan o = PlanFormationChange(cur, swap, 4.0, FormationAssign::kOptimal, 0.5, 0);
  EXPECT_FALSE(o.conflict.has_value()) << "optimal keeps each in place";
}

TEST(TransitionCheck, ClosestApproachEqualsDenseSampling) {
  Rng rng(7);
  for (int trial = 0; trial < 200; ++trial) {
    const int n = 2 + trial % 4;
    std::vector<SlotSpec> cur, next;
    for (int i = 1; i <= n; ++i) {
      cur.push_back(Slot(i, rng.Uniform(-5, 5), rng.Uniform(-5, 5), rng.Uniform(-0.5, 0.5)));
      next.push_back(Slot(i, rng.Uniform(-5, 5), rng.Uniform(-5, 5), rng.Uniform(-0.5, 0.5)));
    }
    const double T = rng.Uniform(1.0, 10.0);
    const TransitionConflict c = ClosestApproach(cur, next, T, 0);
    // Dense sampling: 20001 times over [0, T], the leader at the origin.
    double best = std::numeric_limits<double>::infinity();
    double best_t = 0.0;
    for (int k = 0; k <= 20000; ++k) {
      const double t = T * k / 20000.0;
      const double s = MinJerkAt(t, T).s;
      std::vector<Vec3> p(1, Vec3::Zero());
      for (int i = 0; i < n; ++i) {
        const auto& a = cur[static_cast<std::size_t>(i)];
        const auto& b = next[static_cast<std::size_t>(i)];
        const Vec3 pa(a.offset_m.x(), a.offset_m.y(), a.dz_m), pb(b.offset_m.x(), b.offset_m.y(), b.dz_m);
        p.push_back(pa + s * (pb - pa));
      }
      for (std::size_t i = 0; i < p.size(); ++i) {
        for (std::size_t j = i + 1; j < p.size(); ++j) {
          const double d = (p[i] - p[j]).norm();
          if (d < best) {
            best = d;
            best_t = t;
          }
        }
      }
    }
    EXPECT_LE(c.distance_m, best + 1e-12) << "trial " << trial;
    // A sample is at most T/20000 from the exact time; |d_dot| <= 1.875 |dd| / T <= 30 m/s.
    EXPECT_GE(c.distance_m, best - 2e-3) << "trial " << trial;
    if (best > c.distance_m + 1e-6) continue;
    EXPECT_NEAR(c.t_s, best_t, 1e-3 * T + 1e-9) << "trial " << trial;
  }
}

TEST(TransitionCheck, DefaultTransitionKeepsTheSlotsWithinTheLimits) {
  const std::vector<SlotSpec> cur = {Slot(1, 1, 0), Slot(2, 0, 2)};
  const std::vector<SlotSpec> next = {Slot(1, 9, 0), Slot(2, 0, 3)};  // travel 8 m and 1 m
  const TransitionLimits lim{2.0, 1.0};
  const double T = ShortestTransition(cur, next, lim);
  EXPECT_NEAR(T, std::max(1.875 * 8 / 2.0, std::sqrt(kMinJerkPeakAccel * 8 / 1.0)), 1e-12);
  EXPECT_LE(kMinJerkPeakRate * 8 / T, lim.max_speed_m_s + 1e-12);
  EXPECT_LE(kMinJerkPeakAccel * 8 / (T * T), lim.max_accel_m_s2 + 1e-12);
  EXPECT_EQ(ShortestTransition(cur, cur, lim), 0.0);
}

TEST(SlotSchedule, FollowsTheEventsAndMatchesItsDerivatives) {
  Mission m;
  m.slots = {Slot(1, 2, 0, 0.5)};
  FormationEvent e;
  e.at_s = 10.0;
  e.transition_s = 4.0;
  e.slots = {Slot(1, -1, 3, 0.0)};
  m.events = {e};
  const SlotSchedule s(m, 1);
  EXPECT_EQ(s.At(5.0).offset_m, Vec3(2, 0, 0.5));
  EXPECT_EQ(s.At(5.0).rate_m_s, Vec3::Zero());
  EXPECT_EQ(s.At(20.0).offset_m, Vec3(-1, 3, 0));
  EXPECT_NEAR((s.At(12.0).offset_m - Vec3(0.5, 1.5, 0.25)).norm(), 0.0, 1e-12);
  const double h = 1e-5;
  for (double t = 10.2; t < 14.0; t += 0.5) {
    const MovingSlot a = s.At(t);
    EXPECT_LT(((s.At(t + h).offset_m - s.At(t - h).offset_m) / (2 * h) - a.rate_m_s).norm(), 1e-8) << t;
    EXPECT_LT(((s.At(t + h).rate_m_s - s.At(t - h).rate_m_s) / (2 * h) - a.accel_m_s2).norm(), 1e-8) << t;
  }
}

TEST(MovingSlot, KinematicsAreTheDerivativesOfTheSlotPosition) {
  // p_slot(t) = p_L(t) + R(psi_f(t)) lambda^d(t): leader moving with constant acceleration,
  // frame turning with constant yaw acceleration, offset on a quadratic in t.
  auto at = [](double t, SlotKinematics* k) {
    LeaderEstimate L;
    const Vec3 a(0.3, -0.2, 0.1);
    L.p_W = Vec3(1, 2, 3) + Vec3(0.5, 0.1, -0.2) * t + 0.5 * a * t * t;
    L.v_W = Vec3(0.5, 0.1, -0.2) + a * t;
    L.a_ref_W = a;
    const FrameYaw f{0.2 + 0.3 * t + 0.5 * 0.4 * t * t, 0.3 + 0.4 * t, 0.4};
    const Vec3 off = Vec3(2, -1, 0.5) + Vec3(0.7, 0.2, -0.1) * t + 0.5 * Vec3(-0.3, 0.6, 0.05) * t * t;
    const Vec3 rate = Vec3(0.7, 0.2, -0.1) + Vec3(-0.3, 0.6, 0.05) * t;
    *k = SlotKinematicsOf(L, f, off, rate, Vec3(-0.3, 0.6, 0.05));
  };
  const double t = 1.3, h = 1e-5;
  SlotKinematics k, kp, km;
  at(t, &k);
  at(t + h, &kp);
  at(t - h, &km);
  EXPECT_LT(((kp.p_W - km.p_W) / (2 * h) - k.v_W).norm(), 1e-7);
  EXPECT_LT(((kp.v_W - km.v_W) / (2 * h) - k.a_W).norm(), 1e-7);
}

TEST(Separation, ClosestPairTimeAndTimeBelowTheMinimum) {
  SeparationMetrics sep({0, 1, 2}, 0.5, 0.1);
  const std::vector<bool> alive = {true, true, true};
  for (int k = 0; k <= 10; ++k) {
    const double t = 0.1 * k;
    const std::vector<Vec3> p = {Vec3(0, 0, 0), Vec3(5, 0, 0), Vec3(5, 1.0 - 0.2 * k, 0.0)};
    sep.Add(t, p, alive);
  }
  const SeparationSummary& r = sep.Result();
  EXPECT_NEAR(r.min_m, 0.0, 1e-12);  // agents 1 and 2 meet at k = 5 and then part
  EXPECT_EQ(r.id_a, 1);
  EXPECT_EQ(r.id_b, 2);
  EXPECT_NEAR(r.t_s, 0.5, 1e-12);
  EXPECT_NEAR(r.time_below_min_s, 0.5, 1e-12);  // |y| < 0.5 for k = 3..7
  EXPECT_NEAR(r.agent_min_m[0], 5.0, 1e-12);
  EXPECT_NEAR(r.agent_min_m[1], 0.0, 1e-12);
  SeparationMetrics one({4}, 0.5, 0.1);
  one.Add(0.0, std::vector<Vec3>{Vec3::Zero()}, {true});
  EXPECT_TRUE(std::isinf(one.Result().min_m));
}

}  // namespace
}  // namespace swarm::core
