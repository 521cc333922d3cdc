// A reciprocal safety filter on an agent's commanded acceleration (docs/MATH.md §11 "Keeping
// agents apart"): the acceleration closest to the nominal one that keeps a control barrier
// function of every neighbour pair and of every geofence face non-decreasing fast enough
// (Wang, Ames and Egerstedt, IEEE T-RO 2017, double integrators with bounded acceleration).
//
//   a* = argmin |a - a_nom|^2   subject to   g_k^T a <= b_k   (pairs, fence, bounds)
//
// Pure and allocation-free: at most kMaxNeighbors pair rows, six fence rows and the bound
// rows, solved exactly by a dual active-set method (Goldfarb-Idnani) with a fixed step bound and
// a fixed row order (neighbours as given, then the fence, then the bounds), so that the
// simulator and the agents compute the same bits. A nominal command that violates no pair or fence row is
// returned unchanged (the same bits), whatever the bounds.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <span>

#include "swarm/core/types.hpp"

namespace swarm::core {

struct SafetyFilterParams {
  double min_separation_m = 0.5;  ///< the mission's safety.min_separation_m
  double margin_m = 0.3;          ///< D_s = min_separation_m + margin_m (sample age, command lag)
  /// Braking authority, horizontal: under a third of the tilt authority, so that the attitude
  /// loop's lag (the filter assumes a double integrator) leaves room (MATH.md §11 "Defaults").
  double alpha_xy_m_s2 = 2.0;
  double alpha_z_m_s2 = 2.0;  ///< braking authority, vertical
  double gamma = 1.0;         ///< class-K gain of hdot >= -gamma h^3 [s/m^2]
  /// Downwash: distances are measured in diag(1, 1, 1/E) Δp, so that a pair one above the
  /// other keeps E times the horizontal distance.
  double downwash_e = 2.0;
  /// Head-on tie-break: while a pair row is active and a_nom points within this angle of the
  /// neighbour, a_nom is turned by deadlock_turn_rad about world z (world x for a nearly
  /// vertical pair), the same sense for every agent, so that symmetric conflicts resolve.
  double deadlock_angle_rad = 0.2;
  double deadlock_turn_rad = 0.35;
  /// Bounds of the QP, the controller's own limits: |a_xy| <= a_xy_max (an inscribed
  /// octagon), a_z in [a_z_min, a_z_max].
  double a_xy_max_m_s2 = 6.87;  ///< g tan(35 deg)
  double a_z_min_m_s2 = -9.0;
  double a_z_max_m_s2 = 9.0;
  int max_iterations = 100;      ///< bound on the active-set solver's steps
  double tolerance_m_s2 = 1e-6;  ///< largest violation of a row still counted as met
};

/// A neighbour as this agent knows it: its sampled state extrapolated to now.
struct NeighborState {
  int id = -1;
  Vec3 p_W = Vec3::Zero();
  Vec3 v_W = Vec3::Zero();
  Vec3 a_ref_W = Vec3::Zero();  ///< its reference acceleration (the sample carries it)
  /// It runs the filter too (flying a mission): it takes its share of the pair's constraint.
  /// Otherwise (idle, landed, hovering, lost, foreign) this agent takes all of it.
  bool cooperative = true;
};

/// An axis-aligned box every agent stays inside; `margin_m` inside its faces.
struct Geofence {
  bool enabled = false;
  Vec3 min_m = Vec3::Zero();
  Vec3 max_m = Vec3::Zero();
  double margin_m = 0.2;
  /// The floor (min_m.z) is a face only if asked: take-off and landing go through it.
  bool floor = false;
};

struct SafetyFilterResult {
  Vec3 a_W = Vec3::Zero();        ///< the filtered acceleration
  bool active = false;            ///< some pair or fence row was violated by a_nom
  bool infeasible = false;        ///< the rows could not all be met: braking instead
  bool geofence_limited = false;  ///< a fence row was active
  bool deadlock_turn = false;     ///< the head-on tie-break turned a_nom
  int rows = 0;                   ///< pair and fence rows built
  int active_rows = 0;            ///< rows with a positive multiplier at the solution
  int violations = 0;             ///< pairs already closer than D_s (counted, braked apart)
  int iterations = 0;             ///< active-set solver steps
  double correction_m_s2 = 0.0;   ///< |a* - a_nom|
  /// The neighbour it gives way to most: the active pair row with the largest multiplier (when
  /// braking: the most violated pair row); -1 when no pair row acts (the fence alone, or inactive).
  int neighbor_id = -1;
};

/// What an agent's safety filter did over its mission (AgentCore::safety_stats; health, metrics).
struct SafetyStats {
  std::uint64_t active_steps = 0;      ///< steps whose command the filter changed
  std::uint64_t geofence_steps = 0;    ///< of which a geofence face was active
  std::uint32_t infeasible_steps = 0;  ///< steps that braked: the rows could not all be met
  std::uint32_t deadlock_turns = 0;    ///< steps with the head-on tie-break
  std::uint32_t episodes = 0;          ///< times it engaged (inactive, then active)
  double max_correction_m_s2 = 0.0;    ///< the largest |a* - a_nom|
  double closest_m = INFINITY;         ///< the nearest neighbour sample seen (centre distance)
  int neighbors = 0;                   ///< neighbours constrained against at the last step
};

class SafetyFilter {
 public:
  static constexpr int kMaxNeighbors = 12;
  static constexpr int kFenceRows = 6;
  static constexpr int kBoundRows = 10;  ///< octagon + two vertical bounds
  static constexpr int kMaxRows = kMaxNeighbors + kFenceRows + kBoundRows;

  explicit SafetyFilter(const SafetyFilterParams& p = {});

  /// This agent at p, v with reference acceleration a_ref and nominal command a_nom; the first
  /// kMaxNeighbors of `neighbors` (the caller orders them: nearest first, ties by id).
  SafetyFilterResult Filter(const Vec3& p_W, const Vec3& v_W, const Vec3& a_ref_W, const Vec3& a_nom_W,
                            std::span<const NeighborState> neighbors, const Geofence& fence) const;

  [[nodiscard]] const SafetyFilterParams& params() const { return p_; }
  /// D_s: the distance (downwash-scaled) the filter keeps.
  [[nodiscard]] double keep_out_m() const { return p_.min_separation_m + p_.margin_m; }

  /// One row g^T a <= b (exposed for the tests' brute force).
  struct Row {
    Vec3 g = Vec3::Zero();
    double b = 0.0;
    bool safety = false;  ///< a pair or fence row (not a bound)
    bool fence = false;   ///< a geofence face
    int neighbor = -1;    ///< a pair row's neighbour id
  };
  /// The rows for these inputs, in solver order; returns how many. Safety rows first.
  int BuildRows(const Vec3& p_W, const Vec3& v_W, const Vec3& a_ref_W, std::span<const NeighborState> neighbors,
                const Geofence& fence, std::array<Row, kMaxRows>& rows, int& violations) const;

 private:
  [[nodiscard]] double Authority(const Vec3& unit_scaled) const;
  /// The QP over `rows` from a0 (Goldfarb-Idnani dual active set); false if the rows cannot all
  /// be met or the step bound was reached. Counts steps and active rows into `out`.
  bool Solve(const std::array<Row, kMaxRows>& rows, int n, const Vec3& a0, Vec3& a, SafetyFilterResult& out) const;
  SafetyFilterParams p_;
};

}  // namespace swarm::core
