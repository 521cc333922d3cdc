// Streaming flight metrics, MATH.md §9. No allocation per sample.
#pragma once

#include <array>
#include <cstdint>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <vector>

#include "swarm/core/agent_sample.hpp"
#include "swarm/core/safety_filter.hpp"
#include "swarm/core/separation.hpp"
#include "swarm/core/types.hpp"

namespace swarm::core {

struct AgentMetrics {
  int id = 0;
  AgentRole role = AgentRole::kIdle;
  double rms_m = 0.0;            ///< steady-window RMS of |e|
  double max_m = 0.0;            ///< steady-window max of |e|
  double settling_time_s = 0.0;  ///< last time |e| >= 5 cm (0 if never)
  double settling_time_10cm_s = 0.0;
  double overshoot_pct = 0.0;                       ///< max(-e . e0_hat) / |e0|
  double rotor_saturation_fraction = 0.0;           ///< over the whole flight
  double rotor_saturation_after_1s_fraction = 0.0;  ///< for t >= 1 s
  std::array<double, 4> control_tv_per_s{};         ///< U1, u2, u3 [N/s], u4 [N m/s], steady window
  double attitude_rms_rad = 0.0;                    ///< steady-window RMS of |(phi - phi_c, theta - theta_c)|
  std::uint64_t samples = 0;
  std::optional<double> min_separation_m;  ///< nearest other agent over the flight (SeparationMetrics)
  /// What its safety filter did (MATH.md §11), when the mission turns it on.
  struct SafetyFilter {
    double active_s = 0.0;    ///< time with its command changed by the filter
    double geofence_s = 0.0;  ///< of which a geofence face held it
    std::uint32_t episodes = 0;
    std::uint32_t infeasible_steps = 0;
    std::uint32_t deadlock_turns = 0;
    double max_correction_m_s2 = 0.0;
    double closest_neighbor_m = 0.0;  ///< nearest neighbour sample it saw (inf: none)
    bool geofence_limited = false;    ///< held by the fence at its last step
  };
  std::optional<SafetyFilter> safety_filter;
};

/// The safety filter's figures of one agent's run (dt_s: its control period).
AgentMetrics::SafetyFilter SafetyFilterMetricsOf(const SafetyStats& s, double dt_s, bool geofence_limited);

class ErrorMetrics {
 public:
  /// threshold_m: the settling band (5 cm, MATH.md §9).
  explicit ErrorMetrics(int id = 0, AgentRole role = AgentRole::kIdle, double steady_from_s = 15.0);
  /// One sample: error vector e, commands u, attitude error (phi - phi_c, theta - theta_c).
  void Add(double t_s, const Vec3& e, const Vec4& u, bool rotor_saturated, const Vec2& att_err);
  [[nodiscard]] AgentMetrics Result() const;

 private:
  AgentMetrics m_{};
  double steady_from_ = 15.0;
  bool first_ = true;
  Vec3 e0_ = Vec3::Zero();
  double sum_sq_ = 0.0, att_sum_sq_ = 0.0;
  std::uint64_t steady_n_ = 0, sat_n_ = 0, after1_n_ = 0, sat_after1_n_ = 0;
  bool have_prev_u_ = false;
  Vec4 prev_u_ = Vec4::Zero();
  Vec4 tv_ = Vec4::Zero();
  double steady_t0_ = -1.0, last_t_ = 0.0;
  double max_overshoot_ = 0.0;
};

/// Whole-run metrics in the schema of metrics.json (sim and server share it).
struct RunMetrics {
  std::string mission;
  double duration_s = 0.0;
  double dt_s = 0.001;
  std::string integrator = "rk4";
  double steady_from_s = 0.0;
  double wall_time_s = 0.0;
  double agent_steps_per_s = 0.0;
  std::vector<AgentMetrics> agents;
  std::optional<SeparationSummary> separation;  ///< closest approach (SeparationMetrics)
};

nlohmann::json ToJson(const AgentMetrics& m);
nlohmann::json ToJson(const RunMetrics& m);

}  // namespace swarm::core
