// Formation changes, MATH.md §7 "Formation changes": the minimum-jerk slot path, the optimal
// assignment of followers to new slots (Hungarian algorithm), the separation check of a planned
// transition, and the per-follower slot schedule the formation law tracks. No I/O.
#pragma once

#include <cstddef>
#include <optional>
#include <vector>

#include "swarm/core/mission.hpp"
#include "swarm/core/types.hpp"

namespace swarm::core {

/// Normalised minimum-jerk profile s(t) = 10 tau^3 - 15 tau^4 + 6 tau^5, tau = t / T, and its
/// time derivatives [1/s, 1/s^2]; s = 0 before the start (t <= 0), 1 after the end (t >= T).
struct MinJerk {
  double s = 0.0;
  double ds_1_s = 0.0;
  double dds_1_s2 = 0.0;
};
MinJerk MinJerkAt(double t_s, double T_s);
/// Peaks of the profile: max ds = 1.875 / T, max |dds| = (10 / sqrt 3) / T^2.
inline constexpr double kMinJerkPeakRate = 1.875;
inline constexpr double kMinJerkPeakAccel = 5.773502691896258;

/// The part of the vehicle's authority a transition may use for the slot's motion relative to
/// the leader (the rest is left for the leader's own path and the feedback).
struct TransitionLimits {
  double max_speed_m_s = 2.0;
  double max_accel_m_s2 = 1.0;
};

/// Minimal-cost assignment (Hungarian algorithm, O(n^3)) for a square cost matrix
/// cost[i * n + j]: returns col[i], the column given to row i. Costs are compared as integers
/// (quantised to 1e-6 of their unit), rows and columns are scanned in index order, so the
/// result, ties included, depends only on the matrix: every agent computes the same one.
std::vector<std::size_t> MinCostAssignment(const std::vector<double>& cost, std::size_t n);

/// Two agents' closest approach along a planned transition.
struct TransitionConflict {
  int id_a = 0;
  int id_b = 0;
  double distance_m = 0.0;
  double t_s = 0.0;  ///< time of the closest approach, from the start of the transition
};

/// The outcome of planning a formation change.
struct FormationChangePlan {
  std::vector<SlotSpec> slots;  ///< the new slots (in the order given) with the ids assigned
  double transition_s = 0.0;
  std::optional<TransitionConflict> conflict;  ///< the closest pair, if below min_separation_m
  TransitionConflict closest;                  ///< the closest pair of the transition (always)
};

/// Shortest transition keeping every slot's speed and acceleration relative to the leader
/// within `limits` on the minimum-jerk path: max over followers of
/// max(1.875 D / v_max, sqrt(5.774 D / a_max)), D the straight-line travel (0 if none moves).
/// `next` must carry the same ids as `current`.
double ShortestTransition(const std::vector<SlotSpec>& current, const std::vector<SlotSpec>& next,
                          const TransitionLimits& limits = {});

/// Closest approach of every pair (followers, and each follower with the leader at the origin of
/// the formation frame when leader_id >= 0) on straight-line minimum-jerk paths from `current`
/// to `next` (matched by id; 3-D offsets [x, y, dz]), over a transition of T_s.
TransitionConflict ClosestApproach(const std::vector<SlotSpec>& current, const std::vector<SlotSpec>& next, double T_s,
                                   int leader_id);

/// Plans a change from `current` to `next`: assigns the followers of `current` to the slots of
/// `next` (kOptimal: minimal sum of squared travel distances in the formation frame; kIds: the
/// ids `next` names, which must be those of `current`), fills in the transition time
/// (ShortestTransition if none is given) and checks the closest approach against
/// min_separation_m. Throws std::invalid_argument if the slot counts or id sets differ.
FormationChangePlan PlanFormationChange(const std::vector<SlotSpec>& current, const std::vector<SlotSpec>& next,
                                        std::optional<double> transition_s, FormationAssign assign,
                                        double min_separation_m, int leader_id, const TransitionLimits& limits = {});

/// A follower's desired offset in the formation frame at one time, with its rates (MATH.md §7
/// "Formation changes"): the leader-frame slot lambda^d(t) and dz(t).
struct MovingSlot {
  Vec3 offset_m = Vec3::Zero();  ///< [lambda^d_x, lambda^d_y, dz]
  Vec3 rate_m_s = Vec3::Zero();
  Vec3 accel_m_s2 = Vec3::Zero();
};

/// One follower's slot over the mission: its initial slot and one segment per event.
class SlotSchedule {
 public:
  SlotSchedule() = default;
  /// Throws std::invalid_argument if agent_id has no slot in the mission.
  SlotSchedule(const Mission& m, int agent_id);
  /// The same in place: no allocation once Reserve(events) was called. agent_id < 0 (or the
  /// mission's leader): the zero slot.
  void Assign(const Mission& m, int agent_id);
  void Reserve(std::size_t events) { segments_.reserve(events); }
  /// The slot at mission time t_s (no allocation).
  [[nodiscard]] MovingSlot At(double t_s) const;
  [[nodiscard]] bool empty() const { return segments_.empty(); }

 private:
  struct Segment {
    double t0_s, T_s;
    Vec3 from_m, to_m;
  };
  Vec3 initial_m_ = Vec3::Zero();
  std::vector<Segment> segments_;
};

}  // namespace swarm::core
