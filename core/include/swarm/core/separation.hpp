// Closest approach between agents over a flight (MATH.md §9 "Separation"): per agent the
// nearest other agent, the overall closest pair and when, and the time spent below the
// mission's minimum separation. Pure: the caller feeds positions. No allocation per sample.
#pragma once

#include <cstddef>
#include <span>
#include <vector>

#include "swarm/core/types.hpp"

namespace swarm::core {

struct SeparationSummary {
  double threshold_m = 0.0;         ///< the mission's safety.min_separation_m
  double min_m = 0.0;               ///< closest approach of any pair over the flight (inf: < 2 agents)
  int id_a = -1, id_b = -1;         ///< the pair (id_a < id_b)
  double t_s = 0.0;                 ///< when
  double time_below_min_s = 0.0;    ///< samples with some pair closer than threshold_m, times dt
  std::vector<double> agent_min_m;  ///< per agent (in the order of the ids given), nearest other agent
};

class SeparationMetrics {
 public:
  SeparationMetrics() = default;
  /// ids: the agents, in the order their positions are given; dt_s: the sample period.
  SeparationMetrics(std::vector<int> ids, double threshold_m, double dt_s);
  /// One sample: p_W[i] is agent ids[i]'s position; agents with alive[i] false are skipped.
  void Add(double t_s, std::span<const Vec3> p_W, const std::vector<bool>& alive);
  [[nodiscard]] const SeparationSummary& Result() const { return r_; }

 private:
  std::vector<int> ids_;
  double dt_ = 0.0;
  SeparationSummary r_{};
};

}  // namespace swarm::core
