// Formation changes, MATH.md §7 "Formation changes" (formation_change.hpp).
#include "swarm/core/formation_change.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>

namespace swarm::core {

namespace {

Vec3 Offset3(const SlotSpec& s) { return {s.offset_m.x(), s.offset_m.y(), s.dz_m}; }

const SlotSpec* FindId(const std::vector<SlotSpec>& slots, int id) {
  for (const SlotSpec& s : slots) {
    if (s.id == id) return &s;
  }
  return nullptr;
}

void RequireSameIds(const std::vector<SlotSpec>& current, const std::vector<SlotSpec>& next) {
  if (current.size() != next.size()) {
    throw std::invalid_argument("the new formation has " + std::to_string(next.size()) + " slots for " +
                                std::to_string(current.size()) + " followers");
  }
  for (const SlotSpec& s : next) {
    if (FindId(current, s.id) == nullptr) {
      throw std::invalid_argument("agent " + std::to_string(s.id) + " is not a follower of the current formation");
    }
  }
}

// Time t in [0, T] at which the monotone profile reaches s_target (bisection, 60 halvings).
double TimeOfProgress(double s_target, double T) {
  if (s_target <= 0.0) return 0.0;
  if (s_target >= 1.0) return T;
  double lo = 0.0, hi = T;
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (MinJerkAt(mid, T).s < s_target ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace

MinJerk MinJerkAt(double t, double T) {
  // MATH.md §7 "Formation changes": s = 10 tau^3 - 15 tau^4 + 6 tau^5.
  if (t <= 0.0 || T <= 0.0) return {t > 0.0 ? 1.0 : 0.0, 0.0, 0.0};
  if (t >= T) return {1.0, 0.0, 0.0};
  const double u = t / T;
  const double u2 = u * u;
  return {u2 * u * (10.0 - 15.0 * u + 6.0 * u2), 30.0 * u2 * (1.0 - 2.0 * u + u2) / T,
          60.0 * u * (1.0 - 3.0 * u + 2.0 * u2) / (T * T)};
}

std::vector<std::size_t> MinCostAssignment(const std::vector<double>& cost, std::size_t n) {
  if (cost.size() != n * n) throw std::invalid_argument("MinCostAssignment: cost is not n x n");
  // Hungarian algorithm with potentials (Kuhn-Munkres, the O(n^3) shortest augmenting path
  // form), on integer costs so that no rounding of the potentials can change a tie.
  std::vector<std::int64_t> c(n * n);
  for (std::size_t k = 0; k < n * n; ++k) c[k] = std::llround(cost[k] * 1e6);
  const std::int64_t inf = std::numeric_limits<std::int64_t>::max() / 4;
  std::vector<std::int64_t> u(n + 1, 0), v(n + 1, 0);
  std::vector<std::size_t> p(n + 1, 0), way(n + 1, 0);  // p[j]: row matched to column j (1-based)
  for (std::size_t i = 1; i <= n; ++i) {
    p[0] = i;
    std::size_t j0 = 0;
    std::vector<std::int64_t> minv(n + 1, inf);
    std::vector<bool> used(n + 1, false);
    do {
      used[j0] = true;
      const std::size_t i0 = p[j0];
      std::int64_t delta = inf;
      std::size_t j1 = 0;
      for (std::size_t j = 1; j <= n; ++j) {
        if (used[j]) continue;
        const std::int64_t cur = c[(i0 - 1) * n + (j - 1)] - u[i0] - v[j];
        if (cur < minv[j]) {
          minv[j] = cur;
          way[j] = j0;
        }
        if (minv[j] < delta) {  // strict: the lowest column index wins a tie
          delta = minv[j];
          j1 = j;
        }
      }
      for (std::size_t j = 0; j <= n; ++j) {
        if (used[j]) {
          u[p[j]] += delta;
          v[j] -= delta;
        } else {
          minv[j] -= delta;
        }
      }
      j0 = j1;
    } while (p[j0] != 0);
    do {
      const std::size_t j1 = way[j0];
      p[j0] = p[j1];
      j0 = j1;
    } while (j0 != 0);
  }
  std::vector<std::size_t> col(n, 0);
  for (std::size_t j = 1; j <= n; ++j) col[p[j] - 1] = j - 1;
  return col;
}

double ShortestTransition(const std::vector<SlotSpec>& current, const std::vector<SlotSpec>& next,
                          const TransitionLimits& lim) {
  double T = 0.0;
  for (const SlotSpec& b : next) {
    const SlotSpec* a = FindId(current, b.id);
    if (a == nullptr) continue;
    const double D = (Offset3(b) - Offset3(*a)).norm();
    // Peak speed 1.875 D / T and acceleration 5.774 D / T^2 of the minimum-jerk path.
    T = std::max({T, kMinJerkPeakRate * D / lim.max_speed_m_s, std::sqrt(kMinJerkPeakAccel * D / lim.max_accel_m_s2)});
  }
  return T;
}

TransitionConflict ClosestApproach(const std::vector<SlotSpec>& current, const std::vector<SlotSpec>& next, double T,
                                   int leader_id) {
  // Agents on straight lines with the same progress s(t): the relative offset
  // d(s) = d0 + s (d1 - d0) is linear in s, so its closest approach is at
  // s* = clamp(-d0 . dd / |dd|^2, 0, 1), and t* = s^-1(s*) (s is monotone).
  struct Path {
    int id;
    Vec3 from, to;
  };
  std::vector<Path> paths;
  paths.reserve(next.size() + 1);
  if (leader_id >= 0) paths.push_back({leader_id, Vec3::Zero(), Vec3::Zero()});
  for (const SlotSpec& b : next) {
    const SlotSpec* a = FindId(current, b.id);
    paths.push_back({b.id, Offset3(a != nullptr ? *a : b), Offset3(b)});
  }
  TransitionConflict best;
  best.distance_m = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < paths.size(); ++i) {
    for (std::size_t k = i + 1; k < paths.size(); ++k) {
      const Vec3 d0 = paths[k].from - paths[i].from;
      const Vec3 dd = (paths[k].to - paths[i].to) - d0;
      const double dd2 = dd.squaredNorm();
      const double s = dd2 > 0.0 ? Clamp(-d0.dot(dd) / dd2, 0.0, 1.0) : 0.0;
      const double dist = (d0 + s * dd).norm();
      if (dist < best.distance_m) {
        best = {std::min(paths[i].id, paths[k].id), std::max(paths[i].id, paths[k].id), dist, TimeOfProgress(s, T)};
      }
    }
  }
  return best;
}

FormationChangePlan PlanFormationChange(const std::vector<SlotSpec>& current, const std::vector<SlotSpec>& next,
                                        std::optional<double> transition_s, FormationAssign assign,
                                        double min_separation_m, int leader_id, const TransitionLimits& limits) {
  FormationChangePlan plan;
  plan.slots = next;
  if (assign == FormationAssign::kIds) {
    RequireSameIds(current, next);
  } else {
    if (current.size() != next.size()) RequireSameIds(current, next);  // throws with the counts
    // MATH.md §7 "Formation changes": rows are the followers in ascending id, columns the new
    // slots in the order given; cost = squared travel distance in the formation frame.
    std::vector<SlotSpec> rows = current;
    std::sort(rows.begin(), rows.end(), [](const SlotSpec& a, const SlotSpec& b) { return a.id < b.id; });
    const std::size_t n = rows.size();
    std::vector<double> cost(n * n);
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t j = 0; j < n; ++j) cost[i * n + j] = (Offset3(next[j]) - Offset3(rows[i])).squaredNorm();
    }
    const std::vector<std::size_t> col = MinCostAssignment(cost, n);
    for (std::size_t i = 0; i < n; ++i) plan.slots[col[i]].id = rows[i].id;
  }
  plan.transition_s = transition_s ? *transition_s : ShortestTransition(current, plan.slots, limits);
  plan.closest = ClosestApproach(current, plan.slots, plan.transition_s, leader_id);
  if (plan.closest.distance_m < min_separation_m) plan.conflict = plan.closest;
  return plan;
}

SlotSchedule::SlotSchedule(const Mission& m, int agent_id) {
  if (m.SlotOf(agent_id) == nullptr) throw std::invalid_argument("agent " + std::to_string(agent_id) + " has no slot");
  Assign(m, agent_id);
}

void SlotSchedule::Assign(const Mission& m, int agent_id) {
  segments_.clear();
  initial_m_.setZero();
  const SlotSpec* s = m.SlotOf(agent_id);
  if (s == nullptr) return;
  initial_m_ = Offset3(*s);
  Vec3 last = initial_m_;
  for (const FormationEvent& e : m.events) {
    const SlotSpec* next = FindId(e.slots, agent_id);
    if (next == nullptr) continue;  // the parser guarantees every follower has one
    segments_.push_back({e.at_s, e.transition_s, last, Offset3(*next)});
    last = Offset3(*next);
  }
}

MovingSlot SlotSchedule::At(double t) const {
  MovingSlot out;
  out.offset_m = initial_m_;
  for (const Segment& g : segments_) {
    if (t < g.t0_s) break;
    // MATH.md §7 "Formation changes": lambda^d(t) = a + s(t) (b - a).
    const MinJerk mj = MinJerkAt(t - g.t0_s, g.T_s);
    const Vec3 d = g.to_m - g.from_m;
    out.offset_m = g.from_m + mj.s * d;
    out.rate_m_s = mj.ds_1_s * d;
    out.accel_m_s2 = mj.dds_1_s2 * d;
  }
  return out;
}

}  // namespace swarm::core
