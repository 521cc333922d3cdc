// core::SafetyFilter (docs/MATH.md §11): the constrained command against brute force over
// every active set, the identity when no row is active, reciprocity, the head-on tie-break
// and the geofence in closed loop on double integrators, and bad inputs.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <optional>
#include <random>
#include <vector>

#include "swarm/core/safety_filter.hpp"

namespace swarm::core {
namespace {

using Row = SafetyFilter::Row;

/// The exact minimiser of |a - a0| over the rows, by enumerating active sets of up to three
/// rows (a QP in three unknowns has its optimum on at most three active rows); nullopt if no
/// candidate is feasible.
std::optional<Vec3> BruteForce(const std::array<Row, SafetyFilter::kMaxRows>& rows, int n, const Vec3& a0) {
  auto feasible = [&](const Vec3& a) {
    for (int k = 0; k < n; ++k) {
      const Row& r = rows[static_cast<std::size_t>(k)];
      if (r.g.dot(a) > r.b + 1e-7 * (1.0 + std::abs(r.b))) return false;
    }
    return true;
  };
  std::optional<Vec3> best;
  auto consider = [&](const Vec3& a) {
    if (!a.allFinite() || !feasible(a)) return;
    if (!best || (a - a0).squaredNorm() < (*best - a0).squaredNorm()) best = a;
  };
  auto project = [&](std::initializer_list<int> ks) {
    const int m = static_cast<int>(ks.size());
    Eigen::MatrixXd G(m, 3);
    Eigen::VectorXd b(m);
    int i = 0;
    for (int k : ks) {
      G.row(i) = rows[static_cast<std::size_t>(k)].g.transpose();
      b(i) = rows[static_cast<std::size_t>(k)].b;
      ++i;
    }
    const Eigen::MatrixXd GG = G * G.transpose();
    Eigen::FullPivLU<Eigen::MatrixXd> lu(GG);
    if (lu.rank() < m) return;
    const Eigen::VectorXd mu = lu.solve(G * a0 - b);
    consider(a0 - G.transpose() * mu);
  };
  consider(a0);
  for (int i = 0; i < n; ++i) {
    project({i});
    for (int j = i + 1; j < n; ++j) {
      project({i, j});
      for (int k = j + 1; k < n; ++k) project({i, j, k});
    }
  }
  return best;
}

SafetyFilterParams NoTieBreak() {
  SafetyFilterParams p;
  p.deadlock_angle_rad = 0.0;
  return p;
}

TEST(SafetyFilter, WithoutAnActiveRowTheCommandIsUnchangedToTheBit) {
  const SafetyFilter f;
  const Vec3 a_nom(1.2345678901234567, -3.3, 0.7);  // outside the bounds' octagon too
  std::vector<NeighborState> n = {{1, Vec3(5, 0, 0), Vec3::Zero(), Vec3::Zero(), true},
                                  {2, Vec3(0, -4, 1), Vec3(0.1, 0, 0), Vec3::Zero(), false}};
  Geofence fence{true, Vec3(-20, -20, 0), Vec3(20, 20, 10), 0.2, false};
  const SafetyFilterResult r = f.Filter(Vec3(0, 0, 1), Vec3(0.5, 0, 0), Vec3::Zero(), a_nom, n, fence);
  EXPECT_FALSE(r.active);
  EXPECT_EQ(r.rows, 7);  // two pairs and five faces (no floor)
  EXPECT_EQ(r.a_W.x(), a_nom.x());
  EXPECT_EQ(r.a_W.y(), a_nom.y());
  EXPECT_EQ(r.a_W.z(), a_nom.z());
  EXPECT_EQ(r.correction_m_s2, 0.0);
}

TEST(SafetyFilter, IsTheClosestCommandThatMeetsEveryRow) {
  const SafetyFilter f(NoTieBreak());
  std::mt19937_64 rng(20261222);
  std::uniform_real_distribution<double> pos(-2.0, 2.0), vel(-2.5, 2.5), acc(-4.0, 4.0), ref(-1.0, 1.0);
  int active = 0, infeasible = 0;
  double worst = 0.0;
  int most_steps = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    const int neighbours = 1 + trial % 2;  // two- and three-agent states
    std::vector<NeighborState> n;
    for (int k = 0; k < neighbours; ++k) {
      n.push_back({k + 1, Vec3(pos(rng), pos(rng), pos(rng) * 0.5), Vec3(vel(rng), vel(rng), vel(rng) * 0.3),
                   Vec3(ref(rng), ref(rng), 0.0), trial % 3 != 0});
    }
    Geofence fence{trial % 4 == 0, Vec3(-2.5, -2.5, -2.0), Vec3(2.5, 2.5, 2.0), 0.2, trial % 8 == 0};
    const Vec3 p(pos(rng), pos(rng), pos(rng) * 0.5), v(vel(rng), vel(rng), vel(rng) * 0.3);
    const Vec3 a_ref(ref(rng), ref(rng), 0.0), a_nom(acc(rng), acc(rng), acc(rng) * 0.5);
    const SafetyFilterResult r = f.Filter(p, v, a_ref, a_nom, n, fence);
    ASSERT_TRUE(r.a_W.allFinite()) << trial;
    if (!r.active) continue;
    ++active;
    std::array<Row, SafetyFilter::kMaxRows> rows{};
    int violations = 0;
    const int count = f.BuildRows(p, v, a_ref, n, fence, rows, violations);
    const auto bf = BruteForce(rows, count, a_nom);
    if (!bf) {
      ++infeasible;
      EXPECT_TRUE(r.infeasible) << trial << ": no command meets every row, and the filter did not say so";
      continue;
    }
    ASSERT_FALSE(r.infeasible) << trial << ": feasible, but the filter braked after " << r.iterations
                               << " steps; brute force " << bf->transpose() << ", rows " << count;
    for (int k = 0; k < count; ++k) {
      const Row& row = rows[static_cast<std::size_t>(k)];
      EXPECT_LE(row.g.dot(r.a_W), row.b + 1e-6) << trial << " row " << k;
    }
    // The active-set solver is exact: the same command as brute force to rounding.
    worst = std::max(worst, (r.a_W - *bf).norm());
    EXPECT_NEAR((r.a_W - *bf).norm(), 0.0, 1e-6)
        << trial << ": filter " << r.a_W.transpose() << ", brute force " << bf->transpose();
    most_steps = std::max(most_steps, r.iterations);
  }
  std::printf(
      "%d active cases, %d of them infeasible; largest difference to brute force %.2e m/s^2, at most %d "
      "solver steps\n",
      active, infeasible, worst, most_steps);
  EXPECT_GT(active, 400);  // the sweep does exercise the solver
}

/// Two or more double integrators a = filtered(PD to the goal), 1 ms steps; returns the
/// smallest pair distance (3-D) over the run.
struct Swarm {
  SafetyFilter filter;
  Geofence fence;
  std::vector<Vec3> p, v, goal;
  bool any_turn = false, any_fence = false;
  explicit Swarm(const SafetyFilterParams& prm = {}) : filter(prm) {}
  double Run(double T) {
    double closest = 1e9;
    const double dt = 0.001;
    std::vector<NeighborState> n;
    std::vector<Vec3> a(p.size());
    for (int step = 0; step < static_cast<int>(T / dt); ++step) {
      for (std::size_t i = 0; i < p.size(); ++i) {
        n.clear();
        for (std::size_t j = 0; j < p.size(); ++j) {
          if (j != i) n.push_back({static_cast<int>(j), p[j], v[j], Vec3::Zero(), true});
        }
        Vec3 a_nom = 2.0 * (goal[i] - p[i]) - 2.5 * v[i];
        if (a_nom.head<2>().norm() > 3.0) a_nom.head<2>() *= 3.0 / a_nom.head<2>().norm();
        const SafetyFilterResult r = filter.Filter(p[i], v[i], Vec3::Zero(), a_nom, n, fence);
        a[i] = r.a_W;
        any_turn = any_turn || r.deadlock_turn;
        any_fence = any_fence || r.geofence_limited;
      }
      for (std::size_t i = 0; i < p.size(); ++i) {
        p[i] += v[i] * dt + 0.5 * a[i] * dt * dt;
        v[i] += a[i] * dt;
      }
      for (std::size_t i = 0; i < p.size(); ++i) {
        for (std::size_t j = i + 1; j < p.size(); ++j) closest = std::min(closest, (p[i] - p[j]).norm());
      }
    }
    return closest;
  }
};

TEST(SafetyFilter, AHeadOnSwapPassesWithoutDeadlockOrContact) {
  Swarm s;
  s.p = {Vec3(-3, 0, 1), Vec3(3, 0, 1)};
  s.v = {Vec3::Zero(), Vec3::Zero()};
  s.goal = {Vec3(3, 0, 1), Vec3(-3, 0, 1)};
  const double closest = s.Run(25.0);
  EXPECT_TRUE(s.any_turn) << "the symmetric conflict needs the tie-break";
  EXPECT_GE(closest, s.filter.params().min_separation_m) << "closer than the minimum separation";
  for (std::size_t i = 0; i < 2; ++i) EXPECT_LT((s.p[i] - s.goal[i]).norm(), 0.05) << "agent " << i << " deadlocked";
  // Without the tie-break the two stop facing each other.
  Swarm stuck(NoTieBreak());
  stuck.p = {Vec3(-3, 0, 1), Vec3(3, 0, 1)};
  stuck.v = {Vec3::Zero(), Vec3::Zero()};
  stuck.goal = {Vec3(3, 0, 1), Vec3(-3, 0, 1)};
  stuck.Run(25.0);
  EXPECT_GT((stuck.p[0] - stuck.goal[0]).norm(), 1.0);
}

TEST(SafetyFilter, FourAgentsCrossingThroughTheCentreKeepApart) {
  Swarm s;
  s.p = {Vec3(-3, 0, 1), Vec3(3, 0, 1), Vec3(0, -3, 1), Vec3(0, 3, 1)};
  s.v.assign(4, Vec3::Zero());
  s.goal = {Vec3(3, 0, 1), Vec3(-3, 0, 1), Vec3(0, 3, 1), Vec3(0, -3, 1)};
  const double closest = s.Run(30.0);
  EXPECT_GE(closest, s.filter.params().min_separation_m);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_LT((s.p[i] - s.goal[i]).norm(), 0.05) << "agent " << i;
}

TEST(SafetyFilter, AStackedPairKeepsTheDownwashDistance) {
  // Agent 0 descends onto agent 1's position below it: in the downwash-scaled distance
  // (dz / E) they never come closer than the minimum separation, so straight above it keeps
  // E times that.
  Swarm s;
  s.p = {Vec3(0, 0, 3), Vec3(0, 0, 1)};
  s.v.assign(2, Vec3::Zero());
  s.goal = {Vec3(0, 0, 1), Vec3(0, 0, 1)};
  const SafetyFilterParams& prm = s.filter.params();
  double closest_scaled = 1e9, dz_when_above = 1e9;
  for (int k = 0; k < 150; ++k) {
    s.Run(0.1);
    const Vec3 d = s.p[0] - s.p[1];
    closest_scaled = std::min(closest_scaled, std::hypot(d.x(), d.y(), d.z() / prm.downwash_e));
    if (std::hypot(d.x(), d.y()) < 0.1) dz_when_above = std::min(dz_when_above, std::abs(d.z()));
  }
  EXPECT_GE(closest_scaled, prm.min_separation_m);
  EXPECT_GE(dz_when_above, prm.downwash_e * prm.min_separation_m) << "straight above, closer than E D";
}

TEST(SafetyFilter, TheGeofenceStopsAnAgentBoundForASlotOutsideIt) {
  Swarm s;
  s.fence = {true, Vec3(-2, -2, 0), Vec3(2, 2, 3), 0.2, false};
  s.p = {Vec3(0, 0, 1)};
  s.v = {Vec3::Zero()};
  s.goal = {Vec3(5, 0, 1)};
  double max_x = -1e9;
  for (int k = 0; k < 100; ++k) {
    s.Run(0.1);
    max_x = std::max(max_x, s.p[0].x());
  }
  EXPECT_TRUE(s.any_fence);
  EXPECT_LE(max_x, 2.0 + 0.05) << "outside the fence";
  EXPECT_NEAR(s.p[0].x(), 2.0 - 0.2, 0.1) << "it waits at the margin";
}

TEST(SafetyFilter, ReciprocalRowsTogetherMeetThePairConstraint) {
  // Two filtered agents closing head-on: each takes half, and together they meet the whole.
  const SafetyFilter f(NoTieBreak());
  const Vec3 pi(0, 0, 1), pj(1.6, 0.2, 1), vi(1.5, 0, 0), vj(-1.5, 0, 0);
  const std::vector<NeighborState> ni = {{1, pj, vj, Vec3::Zero(), true}};
  const std::vector<NeighborState> nj = {{0, pi, vi, Vec3::Zero(), true}};
  const SafetyFilterResult ri = f.Filter(pi, vi, Vec3::Zero(), Vec3::Zero(), ni, {});
  const SafetyFilterResult rj = f.Filter(pj, vj, Vec3::Zero(), Vec3::Zero(), nj, {});
  ASSERT_TRUE(ri.active && rj.active);
  // The whole pair row: a non-cooperative neighbour makes this agent take all of it.
  const std::vector<NeighborState> alone = {{1, pj, vj, Vec3::Zero(), false}};
  std::array<Row, SafetyFilter::kMaxRows> whole{};
  int viol = 0;
  f.BuildRows(pi, vi, Vec3::Zero(), alone, {}, whole, viol);
  // Row in a_i - a_j: g^T (a_i - a_j) <= b_whole.
  EXPECT_LE(whole[0].g.dot(ri.a_W - rj.a_W), whole[0].b + 1e-6);
  EXPECT_NEAR(ri.correction_m_s2, rj.correction_m_s2, 1e-9) << "each takes half";
  const SafetyFilterResult solo = f.Filter(pi, vi, Vec3::Zero(), Vec3::Zero(), alone, {});
  EXPECT_NEAR(solo.correction_m_s2, 2.0 * ri.correction_m_s2, 1e-6) << "alone, it takes all";
}

TEST(SafetyFilter, AFormationsCommonAccelerationEngagesNothing) {
  // Two agents 1 m apart, both accelerating 3 m/s^2 towards +x, the one behind towards the one
  // ahead (as a formation's common acceleration does): not closing, so no row is active.
  const SafetyFilter f;
  const Vec3 a(3.0, 0, 0);
  const std::vector<NeighborState> n = {{1, Vec3(1, 0, 1), Vec3(0.5, 0, 0), a, true}};
  const SafetyFilterResult r = f.Filter(Vec3(0, 0, 1), Vec3(0.5, 0, 0), a, a, n, {});
  EXPECT_FALSE(r.active);
  // Split on absolute accelerations instead, the same row would hold the one behind back.
  const std::vector<NeighborState> still = {{1, Vec3(1, 0, 1), Vec3(0.5, 0, 0), Vec3::Zero(), true}};
  EXPECT_TRUE(f.Filter(Vec3(0, 0, 1), Vec3(0.5, 0, 0), Vec3::Zero(), a, still, {}).active);
}

// What the server's avoidance events name (docs/api.md): the neighbour of the binding pair row.
TEST(SafetyFilter, NamesTheNeighbourItGivesWayTo) {
  const SafetyFilter f;
  const std::vector<NeighborState> two = {{7, Vec3(1.2, 0, 1), Vec3::Zero(), Vec3::Zero(), false},
                                          {9, Vec3(0, -2.5, 1), Vec3::Zero(), Vec3::Zero(), false}};
  SafetyFilterResult r = f.Filter(Vec3(0, 0, 1), Vec3(1, 0, 0), Vec3::Zero(), Vec3(1, 0, 0), two, {});
  ASSERT_TRUE(r.active);
  EXPECT_EQ(r.neighbor_id, 7);
  // Nothing violated: no one named.
  r = f.Filter(Vec3(0, 0, 1), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), two, {});
  EXPECT_FALSE(r.active);
  EXPECT_EQ(r.neighbor_id, -1);
  // The fence alone holds it: no neighbour named.
  const Geofence fence{true, Vec3(-2, -2, 0), Vec3(2, 2, 3), 0.2, false};
  r = f.Filter(Vec3(1.7, 0, 1), Vec3(1, 0, 0), Vec3::Zero(), Vec3(1, 0, 0), {}, fence);
  ASSERT_TRUE(r.active);
  EXPECT_TRUE(r.geofence_limited);
  EXPECT_EQ(r.neighbor_id, -1);
}

TEST(SafetyFilter, BadInputsGiveNoNaNAndInfeasibleRowsBrake) {
  const SafetyFilter f;
  const double nan = std::nan("");
  // A neighbour without a finite state is left out.
  const std::vector<NeighborState> bad = {{1, Vec3(nan, 0, 0), Vec3::Zero(), Vec3::Zero(), true}};
  SafetyFilterResult r = f.Filter(Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3(1, 0, 0), bad, {});
  EXPECT_EQ(r.rows, 0);
  EXPECT_EQ(r.a_W, Vec3(1, 0, 0));
  // Its own state not finite: nothing to judge by, the command goes through.
  r = f.Filter(Vec3(nan, 0, 0), Vec3::Zero(), Vec3::Zero(), Vec3(1, 0, 0), {}, {});
  EXPECT_EQ(r.a_W, Vec3(1, 0, 0));
  // Two coincident neighbours on either side, both closing fast: no command meets both rows.
  const std::vector<NeighborState> squeeze = {{1, Vec3(0.3, 0, 0), Vec3(-3, 0, 0), Vec3::Zero(), false},
                                              {2, Vec3(-0.3, 0, 0), Vec3(3, 0, 0), Vec3::Zero(), false}};
  r = f.Filter(Vec3::Zero(), Vec3(0, 0.5, 0), Vec3::Zero(), Vec3::Zero(), squeeze, {});
  EXPECT_TRUE(r.infeasible);
  EXPECT_EQ(r.violations, 2);
  EXPECT_EQ(r.neighbor_id, 1) << "braking names the most violated pair row (the first of equals)";
  EXPECT_TRUE(r.a_W.allFinite());
  EXPECT_LT(r.a_W.y(), 0.0) << "it brakes";
  // A neighbour exactly here: apart along world x, in opposite senses for the two.
  const std::vector<NeighborState> same = {{1, Vec3(1, 1, 1), Vec3::Zero(), Vec3::Zero(), true}};
  r = f.Filter(Vec3(1, 1, 1), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), same, {});
  EXPECT_TRUE(r.a_W.allFinite());
  EXPECT_TRUE(r.active);
}

}  // namespace
}  // namespace swarm::core
