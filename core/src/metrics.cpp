#include "swarm/core/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

namespace swarm::core {

ErrorMetrics::ErrorMetrics(int id, AgentRole role, double steady_from_s) : steady_from_(steady_from_s) {
  m_.id = id;
  m_.role = role;
}

void ErrorMetrics::Add(double t, const Vec3& e, const Vec4& u, bool rotor_saturated, const Vec2& att_err) {
  const double n = e.norm();
  if (first_) {
    e0_ = e;
    first_ = false;
  }
  ++m_.samples;
  last_t_ = t;
  // MATH.md §9: settling = last time |e| >= 5 cm (10 cm).
  if (n >= 0.05) m_.settling_time_s = t;
  if (n >= 0.10) m_.settling_time_10cm_s = t;
  const double e0n = e0_.norm();
  if (e0n > 1e-9) max_overshoot_ = std::max(max_overshoot_, -e.dot(e0_) / (e0n * e0n));
  if (rotor_saturated) ++sat_n_;
  if (t >= 1.0) {
    ++after1_n_;
    if (rotor_saturated) ++sat_after1_n_;
  }
  if (t >= steady_from_) {
    if (steady_t0_ < 0.0) steady_t0_ = t;
    ++steady_n_;
    sum_sq_ += n * n;
    att_sum_sq_ += att_err.squaredNorm();
    m_.max_m = std::max(m_.max_m, n);
    if (have_prev_u_) tv_ += (u - prev_u_).cwiseAbs();
    prev_u_ = u;
    have_prev_u_ = true;
  }
}

AgentMetrics ErrorMetrics::Result() const {
  AgentMetrics r = m_;
  if (steady_n_ > 0) {
    r.rms_m = std::sqrt(sum_sq_ / static_cast<double>(steady_n_));
    r.attitude_rms_rad = std::sqrt(att_sum_sq_ / static_cast<double>(steady_n_));
  }
  const double window = last_t_ - steady_t0_;
  if (steady_t0_ >= 0.0 && window > 0.0) {
    for (int i = 0; i < 4; ++i) r.control_tv_per_s[static_cast<std::size_t>(i)] = tv_[i] / window;
  }
  r.overshoot_pct = 100.0 * max_overshoot_;
  if (m_.samples > 0) r.rotor_saturation_fraction = static_cast<double>(sat_n_) / static_cast<double>(m_.samples);
  if (after1_n_ > 0) {
    r.rotor_saturation_after_1s_fraction = static_cast<double>(sat_after1_n_) / static_cast<double>(after1_n_);
  }
  return r;
}

nlohmann::json ToJson(const AgentMetrics& m) {
  const bool leader = m.role == AgentRole::kLeader;
  nlohmann::json j;
  j["id"] = m.id;
  j["role"] = std::string(ToString(m.role));
  j[leader ? "tracking_rms_m" : "formation_rms_m"] = m.rms_m;
  j[leader ? "tracking_max_m" : "formation_max_m"] = m.max_m;
  j["settling_time_s"] = m.settling_time_s;
  j["settling_time_10cm_s"] = m.settling_time_10cm_s;
  j["overshoot_pct"] = m.overshoot_pct;
  j["rotor_saturation_fraction"] = m.rotor_saturation_fraction;
  j["rotor_saturation_after_1s_fraction"] = m.rotor_saturation_after_1s_fraction;
  j["attitude_rms_rad"] = m.attitude_rms_rad;
  j["control_tv_per_s"] = {{"u1", m.control_tv_per_s[0]},
                           {"u2", m.control_tv_per_s[1]},
                           {"u3", m.control_tv_per_s[2]},
                           {"u4", m.control_tv_per_s[3]}};
  j["samples"] = m.samples;
  if (m.min_separation_m)
    j["min_separation_m"] = std::isfinite(*m.min_separation_m) ? nlohmann::json(*m.min_separation_m) : nlohmann::json();
  if (const auto& f = m.safety_filter) {
    j["safety_filter"] = {
        {"active_s", f->active_s},
        {"geofence_s", f->geofence_s},
        {"episodes", f->episodes},
        {"infeasible_steps", f->infeasible_steps},
        {"deadlock_turns", f->deadlock_turns},
        {"max_correction_m_s2", f->max_correction_m_s2},
        {"closest_neighbor_m",
         std::isfinite(f->closest_neighbor_m) ? nlohmann::json(f->closest_neighbor_m) : nlohmann::json()},
        {"geofence_limited", f->geofence_limited}};
  }
  return j;
}

AgentMetrics::SafetyFilter SafetyFilterMetricsOf(const SafetyStats& s, double dt_s, bool geofence_limited) {
  AgentMetrics::SafetyFilter f;
  f.active_s = static_cast<double>(s.active_steps) * dt_s;
  f.geofence_s = static_cast<double>(s.geofence_steps) * dt_s;
  f.episodes = s.episodes;
  f.infeasible_steps = s.infeasible_steps;
  f.deadlock_turns = s.deadlock_turns;
  f.max_correction_m_s2 = s.max_correction_m_s2;
  f.closest_neighbor_m = s.closest_m;
  f.geofence_limited = geofence_limited;
  return f;
}

nlohmann::json ToJson(const RunMetrics& m) {
  nlohmann::json j;
  j["mission"] = m.mission;
  j["duration_s"] = m.duration_s;
  j["dt_s"] = m.dt_s;
  j["integrator"] = m.integrator;
  j["steady_from_s"] = m.steady_from_s;
  j["wall_time_s"] = m.wall_time_s;
  j["agent_steps_per_s"] = m.agent_steps_per_s;
  j["agents"] = nlohmann::json::array();
  for (const auto& a : m.agents) j["agents"].push_back(ToJson(a));
  if (m.separation) {
    const SeparationSummary& s = *m.separation;
    const bool any = std::isfinite(s.min_m);
    j["separation"] = {{"threshold_m", s.threshold_m},
                       {"min_m", any ? nlohmann::json(s.min_m) : nlohmann::json()},
                       {"pair", any ? nlohmann::json::array({s.id_a, s.id_b}) : nlohmann::json()},
                       {"t_s", s.t_s},
                       {"time_below_min_s", s.time_below_min_s}};
  }
  return j;
}

}  // namespace swarm::core
