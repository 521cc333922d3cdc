// Trajectories: analytic v, a against finite differences of p; the paper's paths (MATH.md §8);
// the waypoint spline's interpolation, C2 continuity, clamped ends and hold.
#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <cstdlib>
#include <new>
#include <stdexcept>
#include <vector>

#include "swarm/core/trajectory.hpp"

// Counts heap allocations in this test binary, to check that Sample() never allocates.
namespace {
std::size_t g_allocations = 0;
}  // namespace

void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
// GCC flags free() in a replaced operator delete as mismatched with new; it is the pair above.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace swarm::core {
namespace {

// Central differences with step h: truncation error h^2/6 |p'''| (|p'''| <= r w^3 = 27 for the
// fastest spec below, i.e. 4.5e-7 at h = 1e-4) plus rounding eps |p| / h (about 1e-10 for
// |p| <= 50). 2e-6 covers both with margin and is far below any wrong-derivative error (O(1)).
constexpr double kFdStep = 1e-4;
constexpr double kFdTol = 2e-6;

void ExpectDerivativesMatchFiniteDifferences(const Trajectory& traj, double t0, double t1) {
  for (double t = t0; t <= t1; t += 0.37) {
    const TrajectoryPoint s = traj.Sample(t);
    const TrajectoryPoint sp = traj.Sample(t + kFdStep);
    const TrajectoryPoint sm = traj.Sample(t - kFdStep);
    const Vec3 v_fd = (sp.p_W - sm.p_W) / (2.0 * kFdStep);
    const Vec3 a_fd = (sp.v_W - sm.v_W) / (2.0 * kFdStep);
    EXPECT_LT((s.v_W - v_fd).cwiseAbs().maxCoeff(), kFdTol) << ToString(traj.spec().type) << " t=" << t;
    EXPECT_LT((s.a_W - a_fd).cwiseAbs().maxCoeff(), kFdTol) << ToString(traj.spec().type) << " t=" << t;
  }
}

TrajectorySpec Spec(TrajectoryType type) {
  TrajectorySpec s;
  s.type = type;
  s.center_m = Vec3(1.0, -2.0, 0.5);
  s.radius_m = 3.0;
  s.angular_rate_rad_s = 1.3;
  s.climb_rate_m_s = 0.25;
  s.forward_rate_m_s = 0.4;
  s.start_m = Vec3(-1.0, 2.0, 3.0);
  s.velocity_m_s = Vec3(0.5, -0.25, 0.1);
  return s;
}

std::vector<Waypoint> SomeWaypoints() {
  return {{0.0, Vec3(0, 0, 0)}, {2.0, Vec3(1, 0, 1)},  {3.5, Vec3(2, 2, 1)},
          {6.0, Vec3(0, 3, 2)}, {7.0, Vec3(-1, 1, 2)}, {10.0, Vec3(0, 0, 0.5)}};
}

TEST(Trajectory, ToStringNamesEveryType) {
  EXPECT_EQ(ToString(TrajectoryType::kSpiral), "spiral");
  EXPECT_EQ(ToString(TrajectoryType::kSPath), "s_path");
  EXPECT_EQ(ToString(TrajectoryType::kLine), "line");
  EXPECT_EQ(ToString(TrajectoryType::kCircle), "circle");
  EXPECT_EQ(ToString(TrajectoryType::kFigureEight), "figure_eight");
  EXPECT_EQ(ToString(TrajectoryType::kHover), "hover");
  EXPECT_EQ(ToString(TrajectoryType::kWaypoints), "waypoints");
}

TEST(Trajectory, AnalyticDerivativesMatchFiniteDifferencesForEveryType) {
  for (TrajectoryType type : {TrajectoryType::kSpiral, TrajectoryType::kSPath, TrajectoryType::kLine,
                              TrajectoryType::kCircle, TrajectoryType::kFigureEight, TrajectoryType::kHover}) {
    ExpectDerivativesMatchFiniteDifferences(Trajectory(Spec(type)), -1.0, 20.0);
  }
  TrajectorySpec w;
  w.type = TrajectoryType::kWaypoints;
  w.waypoints = SomeWaypoints();
  // The grid (step 0.37 from 0.05) never comes within kFdStep of a knot, where a' jumps.
  ExpectDerivativesMatchFiniteDifferences(Trajectory(w), 0.05, 9.9);
}

// Paper mission 1 (MATH.md §8): (3 sin t, 3 cos t, t/4). Exact formulas: tolerance is a few ulp.
TEST(Trajectory, SpiralMatchesPaper) {
  TrajectorySpec s;  // defaults are the paper's: r = 3, w = 1, c = 0.25, centre 0
  s.type = TrajectoryType::kSpiral;
  const Trajectory traj(s);
  for (double t : {0.0, 1.0, 2.5, 10.0, 29.9}) {
    const TrajectoryPoint p = traj.Sample(t);
    EXPECT_NEAR(p.p_W.x(), 3.0 * std::sin(t), 1e-12);
    EXPECT_NEAR(p.p_W.y(), 3.0 * std::cos(t), 1e-12);
    EXPECT_NEAR(p.p_W.z(), t / 4.0, 1e-12);
  }
  // The path starts at (0, 3, 0) moving at 3 m/s along +x (MATH.md §8).
  const TrajectoryPoint p0 = traj.Sample(0.0);
  EXPECT_NEAR((p0.p_W - Vec3(0, 3, 0)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((p0.v_W - Vec3(3, 0, 0.25)).norm(), 0.0, 1e-15);
}

// Paper missions 2 and 3: (t/4, 3 cos t, t/4).
TEST(Trajectory, SPathMatchesPaper) {
  TrajectorySpec s;
  s.type = TrajectoryType::kSPath;  // defaults: f = 0.25, r = 3, w = 1, c = 0.25
  const Trajectory traj(s);
  for (double t : {0.0, 1.0, 2.5, 10.0, 29.9}) {
    const TrajectoryPoint p = traj.Sample(t);
    EXPECT_NEAR(p.p_W.x(), t / 4.0, 1e-12);
    EXPECT_NEAR(p.p_W.y(), 3.0 * std::cos(t), 1e-12);
    EXPECT_NEAR(p.p_W.z(), t / 4.0, 1e-12);
    EXPECT_NEAR(p.v_W.y(), -3.0 * std::sin(t), 1e-12);
    EXPECT_NEAR(p.a_W.y(), -3.0 * std::cos(t), 1e-12);
  }
}

TEST(Trajectory, LineCircleFigureEightHoverFormulas) {
  const Trajectory line(Spec(TrajectoryType::kLine));
  EXPECT_NEAR((line.Sample(4.0).p_W - Vec3(1.0, 1.0, 3.4)).norm(), 0.0, 1e-12);
  EXPECT_EQ(line.Sample(4.0).a_W, Vec3::Zero());

  TrajectorySpec c = Spec(TrajectoryType::kCircle);
  const double quarter = kPi / 2.0 / c.angular_rate_rad_s;
  const Trajectory circle(c);
  EXPECT_NEAR((circle.Sample(quarter).p_W - (c.center_m + Vec3(3, 0, 0))).norm(), 0.0, 1e-12);
  for (double t : {0.0, 1.0, 7.0}) {  // constant radius and height
    const Vec3 d = circle.Sample(t).p_W - c.center_m;
    EXPECT_NEAR(d.head<2>().norm(), 3.0, 1e-12);
    EXPECT_NEAR(d.z(), 0.0, 1e-12);
  }

  const Trajectory eight(Spec(TrajectoryType::kFigureEight));
  const Vec3 e = eight.Sample(quarter).p_W - c.center_m;  // sin(2 w t) = sin(pi) = 0
  EXPECT_NEAR(e.x(), 3.0, 1e-12);
  EXPECT_NEAR(e.y(), 0.0, 1e-12);
  const Vec3 e8 = eight.Sample(quarter / 2.0).p_W - c.center_m;  // sin(w t) = 1/sqrt2
  EXPECT_NEAR(e8.y(), 1.5, 1e-12);

  const Trajectory hover(Spec(TrajectoryType::kHover));
  EXPECT_EQ(hover.Sample(12.0).p_W, Vec3(1.0, -2.0, 0.5));
  EXPECT_EQ(hover.Sample(12.0).v_W, Vec3::Zero());
}

TEST(Trajectory, WaypointsPassThroughEveryWaypoint) {
  TrajectorySpec s;
  s.type = TrajectoryType::kWaypoints;
  s.waypoints = SomeWaypoints();
  const Trajectory traj(s);
  for (const Waypoint& w : s.waypoints) {
    EXPECT_NEAR((traj.Sample(w.t_s).p_W - w.p_m).norm(), 0.0, 1e-12) << "t=" << w.t_s;
  }
}

// Left and right limits at each interior knot, delta = 1e-7 s away: continuous quantities
// differ by at most 2 delta |next derivative| (< 1e-5 here), a jump would be O(1).
TEST(Trajectory, WaypointsAreC2AtInteriorKnots) {
  TrajectorySpec s;
  s.type = TrajectoryType::kWaypoints;
  s.waypoints = SomeWaypoints();
  const Trajectory traj(s);
  constexpr double kDelta = 1e-7;
  constexpr double kTol = 1e-5;
  for (std::size_t i = 1; i + 1 < s.waypoints.size(); ++i) {
    const double t = s.waypoints[i].t_s;
    const TrajectoryPoint l = traj.Sample(t - kDelta);
    const TrajectoryPoint r = traj.Sample(t + kDelta);
    EXPECT_LT((l.p_W - r.p_W).norm(), kTol) << "knot " << i;
    EXPECT_LT((l.v_W - r.v_W).norm(), kTol) << "knot " << i;
    EXPECT_LT((l.a_W - r.a_W).norm(), kTol) << "knot " << i;
  }
  // Not trivially smooth: the accelerations at the knots are substantial.
  EXPECT_GT(traj.Sample(s.waypoints[2].t_s).a_W.norm(), 0.1);
}

TEST(Trajectory, WaypointsHaveZeroEndVelocityAndHoldOutside) {
  TrajectorySpec s;
  s.type = TrajectoryType::kWaypoints;
  s.waypoints = SomeWaypoints();
  s.waypoints[0].t_s = 1.0;  // starts after t = 0: held at the first point before
  const Trajectory traj(s);
  const Waypoint& first = s.waypoints.front();
  const Waypoint& last = s.waypoints.back();
  EXPECT_NEAR(traj.Sample(first.t_s).v_W.norm(), 0.0, 1e-12);
  EXPECT_NEAR(traj.Sample(last.t_s).v_W.norm(), 0.0, 1e-12);
  EXPECT_NEAR(traj.Sample(last.t_s - 1e-9).v_W.norm(), 0.0, 1e-7);
  for (double t : {-5.0, 0.0, 0.999}) {
    const TrajectoryPoint p = traj.Sample(t);
    EXPECT_EQ(p.p_W, first.p_m);
    EXPECT_EQ(p.v_W, Vec3::Zero());
    EXPECT_EQ(p.a_W, Vec3::Zero());
  }
  for (double t : {10.0 + 1e-9, 11.0, 1e6}) {
    const TrajectoryPoint p = traj.Sample(t);
    EXPECT_EQ(p.p_W, last.p_m);
    EXPECT_EQ(p.v_W, Vec3::Zero());
    EXPECT_EQ(p.a_W, Vec3::Zero());
  }
}

// A cubic with zero end slopes lies in the clamped-spline space, so the spline through its
// samples is the cubic itself (uniqueness): an exact check of the tridiagonal solve.
TEST(Trajectory, WaypointsReproduceAClampedCubicExactly) {
  auto f = [](double t) { return 3.0 * t * t - 2.0 * t * t * t; };  // f'(0) = f'(1) = 0
  TrajectorySpec s;
  s.type = TrajectoryType::kWaypoints;
  for (double t : {0.0, 0.2, 0.45, 0.6, 1.0}) s.waypoints.push_back({t, Vec3(f(t), -f(t), 2 * f(t))});
  const Trajectory traj(s);
  for (int i = 0; i <= 100; ++i) {  // both end points included: the spline covers [t0, tn]
    const double t = i / 100.0;
    const TrajectoryPoint p = traj.Sample(t);
    EXPECT_NEAR(p.p_W.x(), f(t), 1e-12);
    EXPECT_NEAR(p.v_W.x(), 6.0 * t - 6.0 * t * t, 1e-11);
    EXPECT_NEAR(p.a_W.x(), 6.0 - 12.0 * t, 1e-10);
  }
}

TEST(Trajectory, TwoWaypointsGiveASmoothStep) {
  TrajectorySpec s;
  s.type = TrajectoryType::kWaypoints;
  s.waypoints = {{0.0, Vec3(0, 0, 0)}, {4.0, Vec3(4, -2, 2)}};
  const Trajectory traj(s);
  EXPECT_NEAR((traj.Sample(2.0).p_W - Vec3(2, -1, 1)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((traj.Sample(2.0).v_W - Vec3(1.5, -0.75, 0.75)).norm(), 0.0, 1e-12);  // 1.5 mean
}

TEST(Trajectory, RejectsBadWaypoints) {
  TrajectorySpec s;
  s.type = TrajectoryType::kWaypoints;
  s.waypoints = {{0.0, Vec3::Zero()}};
  EXPECT_THROW(Trajectory{s}, std::invalid_argument);
  s.waypoints = {{0.0, Vec3::Zero()}, {0.0, Vec3::Ones()}};
  EXPECT_THROW(Trajectory{s}, std::invalid_argument);
  s.waypoints = {{0.0, Vec3::Zero()}, {std::nan(""), Vec3::Ones()}};
  EXPECT_THROW(Trajectory{s}, std::invalid_argument);
}

TEST(Trajectory, SampleDoesNotAllocate) {
  TrajectorySpec w;
  w.type = TrajectoryType::kWaypoints;
  for (int i = 0; i < 200; ++i) w.waypoints.push_back({0.5 * i, Vec3(i % 3, i % 5, 1.0)});
  std::vector<Trajectory> trajs;
  trajs.reserve(7);
  for (TrajectoryType type : {TrajectoryType::kSpiral, TrajectoryType::kSPath, TrajectoryType::kLine,
                              TrajectoryType::kCircle, TrajectoryType::kFigureEight, TrajectoryType::kHover}) {
    trajs.emplace_back(Spec(type));
  }
  trajs.emplace_back(w);
  const std::size_t before = g_allocations;
  double sink = 0.0;
  for (const Trajectory& t : trajs) {
    for (double time = -1.0; time < 110.0; time += 0.013) sink += t.Sample(time).p_W.sum();
  }
  EXPECT_EQ(g_allocations, before);
  EXPECT_TRUE(std::isfinite(sink));
}

}  // namespace
}  // namespace swarm::core
