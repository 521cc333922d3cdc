// The closest approach of a swarm watched sample by sample (MATH.md §9 "Separation"): the
// same per-agent, per-flight and time-below results as SeparationMetrics, found with a spatial
// hash instead of every pair, plus the episodes of each pair closer than the minimum. Pure:
// the caller feeds positions (swarm_server's live monitor, mission_server/src/
// separation_watch.cpp). No allocation per sample once the first samples sized the buffers,
// except one map node per episode started.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <span>
#include <utility>
#include <vector>

#include "swarm/core/separation.hpp"
#include "swarm/core/types.hpp"

namespace swarm::core {

/// A pair's episode below the minimum starts (cleared false) or ends (cleared true).
struct SeparationEpisode {
  int id_a = -1, id_b = -1;  ///< id_a < id_b
  double distance_m = 0.0;   ///< at this sample; an end by a drop-out: the last one measured
  double t_s = 0.0;
  bool cleared = false;
};

class SeparationMonitor {
 public:
  /// An episode ends when the pair is at least threshold * (1 + kClearMargin) apart again
  /// (a pair hovering at the minimum does not start one episode per sample), or when one of
  /// the two is no longer alive.
  static constexpr double kClearMargin = 0.02;

  SeparationMonitor() = default;
  /// ids: the agents, in the order their positions are given; threshold_m > 0 (the mission's
  /// safety.min_separation_m); dt_s: the sample period.
  SeparationMonitor(std::vector<int> ids, double threshold_m, double dt_s);

  /// One sample, with SeparationMetrics::Add's contract and results (the same distances, the
  /// same pair on ties). `steps`: how many sample periods this sample stands for
  /// (time_below_min_s grows by steps * dt_s when some pair is closer than the threshold).
  /// The episodes that start or end at this sample are appended to `episodes`, if given.
  void Add(double t_s, std::span<const Vec3> p_W, const std::vector<bool>& alive,
           std::vector<SeparationEpisode>* episodes = nullptr, int steps = 1);

  [[nodiscard]] const SeparationSummary& Result() const { return r_; }
  /// The pairs in an episode now (cleared false, distance the last one measured, t_s when it
  /// started), by pair.
  [[nodiscard]] std::vector<SeparationEpisode> Active() const;
  /// Episodes started so far.
  [[nodiscard]] std::uint64_t episodes() const { return episodes_; }
  /// Distances computed by the last Add (for the tests of the cost).
  [[nodiscard]] std::size_t pairs_tested() const { return tested_; }

 private:
  std::vector<int> ids_;
  double dt_ = 0.0;
  SeparationSummary r_{};
  std::uint64_t episodes_ = 0;
  std::size_t tested_ = 0;
  struct Open {
    double distance_m = 0.0;  ///< the last one measured
    double since_s = 0.0;     ///< when it started
  };
  std::map<std::pair<std::size_t, std::size_t>, Open> active_;  ///< (i < k), by index
  // Scratch, kept between samples.
  std::vector<std::size_t> live_, next_, best_k_;
  std::vector<double> best_d_, radius_;
  std::vector<std::pair<std::size_t, std::size_t>> below_;
  std::vector<double> below_d_;
};

}  // namespace swarm::core
