#include "swarm/dds/convert.hpp"

#include <cmath>
#include <nlohmann/json.hpp>

namespace swarm::dds {

namespace {

// (The template parameter must not be called Eigen: clang then reads Eigen::Index as a
// dependent name, which needs `typename`, and cannot compile this file.)
template <typename V, std::size_t N>
void Put(const V& v, std::array<double, N>& out) {
  for (std::size_t i = 0; i < N; ++i) out[i] = v[static_cast<Eigen::Index>(i)];
}

template <typename V, std::size_t N>
void Get(const std::array<double, N>& in, V& v) {
  for (std::size_t i = 0; i < N; ++i) v[static_cast<Eigen::Index>(i)] = in[i];
}

}  // namespace

std::string_view ToString(Mode m) { return m == Mode::kLockstep ? "lockstep" : "realtime"; }

std::string_view ToString(ClockState s) { return kClockStateNames.at(static_cast<std::size_t>(s)); }

static_assert(static_cast<int>(ClockState::kRefused) == idl::CLOCK_REFUSED);

idl::AgentRole ToIdl(core::AgentRole r) {
  switch (r) {
    case core::AgentRole::kIdle:
      return idl::ROLE_IDLE;
    case core::AgentRole::kLeader:
      return idl::ROLE_LEADER;
    case core::AgentRole::kFollower:
      return idl::ROLE_FOLLOWER;
  }
  return idl::ROLE_IDLE;
}

std::optional<core::AgentRole> FromIdl(idl::AgentRole r) {
  switch (r) {
    case idl::ROLE_IDLE:
      return core::AgentRole::kIdle;
    case idl::ROLE_LEADER:
      return core::AgentRole::kLeader;
    case idl::ROLE_FOLLOWER:
      return core::AgentRole::kFollower;
  }
  return std::nullopt;
}

idl::AgentStatus ToIdl(core::AgentStatus s) {
  switch (s) {
    case core::AgentStatus::kIdle:
      return idl::STATUS_IDLE;
    case core::AgentStatus::kFlying:
      return idl::STATUS_FLYING;
    case core::AgentStatus::kHovering:
      return idl::STATUS_HOVERING;
    case core::AgentStatus::kLanding:
      return idl::STATUS_LANDING;
    case core::AgentStatus::kLanded:
      return idl::STATUS_LANDED;
    case core::AgentStatus::kDone:
      return idl::STATUS_DONE;
  }
  return idl::STATUS_IDLE;
}

std::optional<core::AgentStatus> FromIdl(idl::AgentStatus s) {
  switch (s) {
    case idl::STATUS_IDLE:
      return core::AgentStatus::kIdle;
    case idl::STATUS_FLYING:
      return core::AgentStatus::kFlying;
    case idl::STATUS_HOVERING:
      return core::AgentStatus::kHovering;
    case idl::STATUS_LANDING:
      return core::AgentStatus::kLanding;
    case idl::STATUS_LANDED:
      return core::AgentStatus::kLanded;
    case idl::STATUS_DONE:
      return core::AgentStatus::kDone;
  }
  return std::nullopt;
}

idl::AgentMode ToIdl(Mode m) { return m == Mode::kLockstep ? idl::MODE_LOCKSTEP : idl::MODE_REALTIME; }

std::optional<Mode> FromIdl(idl::AgentMode m) {
  switch (m) {
    case idl::MODE_REALTIME:
      return Mode::kRealtime;
    case idl::MODE_LOCKSTEP:
      return Mode::kLockstep;
  }
  return std::nullopt;
}

void ToIdl(const core::AgentSample& s, std::uint64_t mission_id, std::int64_t stamp_ns, idl::AgentState& out) {
  out.agent_id(s.agent_id);
  out.seq(s.seq);
  out.mission_id(mission_id);
  out.mission_time_s(s.t_s);
  out.stamp_ns(stamp_ns);
  out.role(ToIdl(s.role));
  out.status(ToIdl(s.status));
  out.leader_id(s.leader_id);
  Put(s.p_W, out.position_m());
  Put(s.v_W, out.velocity_m_s());
  Put(s.a_ref_W, out.accel_ref_m_s2());
  Put(s.euler_rad, out.euler_rad());
  out.yaw_rate_rad_s(s.yaw_rate_rad_s);
  Put(s.omega_B_rad_s, out.body_rate_rad_s());
  Put(s.rotor_rad_s, out.rotor_speed_rad_s());
  out.thrust_N(s.u[0]);
  out.roll_input_N(s.u[1]);
  out.pitch_input_N(s.u[2]);
  out.yaw_torque_N_m(s.u[3]);
  Put(s.euler_cmd_rad, out.euler_cmd_rad());
  out.sliding_surface(s.surface);
  Put(s.p_ref_W, out.position_ref_m());
  Put(s.error_m, out.error_m());
  out.rotor_saturated(s.rotor_saturated);
  out.command_saturated(s.u_saturated);
  out.leader_samples_rejected(s.leader_samples_rejected);
  out.avoiding(s.avoiding);
  out.safety_active(s.safety_active);
  out.geofence_limited(s.geofence_limited);
  out.safety_neighbor_id(s.safety_neighbor_id);
}

idl::AgentState ToIdl(const core::AgentSample& s, std::uint64_t mission_id, std::int64_t stamp_ns) {
  idl::AgentState out;
  ToIdl(s, mission_id, stamp_ns, out);
  return out;
}

std::optional<core::AgentSample> FromIdl(const idl::AgentState& in) {
  const auto role = FromIdl(in.role());
  const auto status = FromIdl(in.status());
  if (!role || !status || in.safety_neighbor_id() < -1 || in.safety_neighbor_id() > 65535) return std::nullopt;
  core::AgentSample s;
  s.agent_id = in.agent_id();
  s.seq = in.seq();
  s.t_s = in.mission_time_s();
  s.role = *role;
  s.status = *status;
  s.leader_id = in.leader_id();
  Get(in.position_m(), s.p_W);
  Get(in.velocity_m_s(), s.v_W);
  Get(in.accel_ref_m_s2(), s.a_ref_W);
  Get(in.euler_rad(), s.euler_rad);
  s.yaw_rate_rad_s = in.yaw_rate_rad_s();
  Get(in.body_rate_rad_s(), s.omega_B_rad_s);
  Get(in.rotor_speed_rad_s(), s.rotor_rad_s);
  s.u = core::Vec4(in.thrust_N(), in.roll_input_N(), in.pitch_input_N(), in.yaw_torque_N_m());
  Get(in.euler_cmd_rad(), s.euler_cmd_rad);
  s.surface = in.sliding_surface();
  Get(in.position_ref_m(), s.p_ref_W);
  Get(in.error_m(), s.error_m);
  s.rotor_saturated = in.rotor_saturated();
  s.u_saturated = in.command_saturated();
  s.leader_samples_rejected = in.leader_samples_rejected();
  s.avoiding = in.avoiding();
  s.safety_active = in.safety_active();
  s.geofence_limited = in.geofence_limited();
  s.safety_neighbor_id = in.safety_neighbor_id();
  return s;
}

void ToIdl(const core::AgentSample& s, idl::NeighborState& out) {
  out.agent_id(s.agent_id);
  out.mission_time_s(s.t_s);
  out.status(ToIdl(s.status));
  out.avoiding(s.avoiding);
  Put(s.p_W, out.position_m());
  Put(s.v_W, out.velocity_m_s());
  Put(s.a_ref_W, out.accel_ref_m_s2());
}

std::optional<core::AgentSample> FromIdl(const idl::NeighborState& in) {
  const auto status = FromIdl(in.status());
  if (!status) return std::nullopt;
  core::AgentSample s;
  s.agent_id = in.agent_id();
  s.t_s = in.mission_time_s();
  s.status = *status;
  s.avoiding = in.avoiding();
  Get(in.position_m(), s.p_W);
  Get(in.velocity_m_s(), s.v_W);
  Get(in.accel_ref_m_s2(), s.a_ref_W);
  const bool finite = std::isfinite(s.t_s) && s.p_W.allFinite() && s.v_W.allFinite() && s.a_ref_W.allFinite();
  return finite ? std::optional<core::AgentSample>(s) : std::nullopt;
}

idl::MissionSpec ToIdl(const MissionMessage& m) {
  idl::MissionSpec out;
  out.mission_id(m.mission_id);
  out.start_time_ns(m.start_time_ns);
  out.mission_json(core::ToJson(m.mission).dump());
  out.revision(m.revision);
  out.issuer(m.issuer);
  return out;
}

MissionMessage FromIdl(const idl::MissionSpec& in) {
  if (in.mission_id() == 0) {
    throw core::MissionError("", "missing", "mission message: mission_id must not be 0");
  }
  MissionMessage m;
  m.mission_id = in.mission_id();
  m.start_time_ns = in.start_time_ns();
  m.revision = in.revision();
  m.issuer = in.issuer();
  m.mission = core::ParseMissionText(in.mission_json());
  return m;
}

std::string_view ToString(CommandKind k) {
  switch (k) {
    case CommandKind::kAbort:
      return "abort";
    case CommandKind::kLand:
      return "land";
    case CommandKind::kHover:
      return "hover";
    case CommandKind::kPromote:
      return "promote";
  }
  return "?";
}

std::optional<CommandKind> ParseCommandKind(std::string_view s) {
  for (CommandKind k : {CommandKind::kAbort, CommandKind::kLand, CommandKind::kHover, CommandKind::kPromote}) {
    if (ToString(k) == s) return k;
  }
  return std::nullopt;
}

idl::Command ToIdl(const CommandMessage& c) {
  idl::Command out;
  out.command_id(c.command_id);
  switch (c.kind) {
    case CommandKind::kAbort:
      out.kind(idl::CMD_ABORT);
      break;
    case CommandKind::kLand:
      out.kind(idl::CMD_LAND);
      break;
    case CommandKind::kHover:
      out.kind(idl::CMD_HOVER);
      break;
    case CommandKind::kPromote:
      out.kind(idl::CMD_PROMOTE);
      break;
  }
  out.target_id(c.target_id);
  out.stamp_ns(c.stamp_ns);
  return out;
}

std::optional<CommandMessage> FromIdl(const idl::Command& in) {
  CommandMessage c;
  switch (in.kind()) {
    case idl::CMD_ABORT:
      c.kind = CommandKind::kAbort;
      break;
    case idl::CMD_LAND:
      c.kind = CommandKind::kLand;
      break;
    case idl::CMD_HOVER:
      c.kind = CommandKind::kHover;
      break;
    case idl::CMD_PROMOTE:
      c.kind = CommandKind::kPromote;
      break;
    default:
      return std::nullopt;
  }
  c.command_id = in.command_id();
  c.target_id = in.target_id();
  c.stamp_ns = in.stamp_ns();
  return c;
}

idl::AgentAnnounce ToIdl(const AgentHealth& h) {
  idl::AgentAnnounce a;
  a.agent_id(static_cast<std::uint16_t>(h.agent_id));
  a.host(h.host);
  a.pid(h.pid);
  a.version(h.version);
  a.controller(h.controller);
  a.mode(ToIdl(h.mode));
  a.role(ToIdl(h.role));
  a.status(ToIdl(h.status));
  a.leader_id(h.leader_id);
  a.mission_id(h.mission_id);
  a.mission_name(h.mission_name);
  a.mission_revision(h.mission_revision);
  a.mission_time_s(h.mission_time_s);
  a.stamp_ns(h.stamp_ns);
  a.ready(h.ready);
  a.lockstep_frame(h.lockstep_frame);
  a.steps(h.steps);
  a.loop_overruns(h.loop_overruns);
  a.deadline_misses(h.deadline_misses);
  a.dds_deadline_missed(h.dds_deadline_missed);
  a.leader_samples_received(h.leader_samples_received);
  a.leader_accepted(h.leader_accepted);
  a.leader_non_finite(h.leader_non_finite);
  a.leader_out_of_order(h.leader_out_of_order);
  a.leader_implausible(h.leader_implausible);
  a.leader_wrong_sender(h.leader_wrong_sender);
  a.leader_losses(h.leader_losses);
  a.leader_loss_cause(h.leader_loss_cause);
  a.missions_rejected(h.missions_rejected);
  a.qos_incompatible(h.qos_incompatible);
  a.last_error(h.last_error);
  a.safety_active_steps(h.safety_active_steps);
  a.safety_infeasible_steps(h.safety_infeasible_steps);
  a.safety_episodes(h.safety_episodes);
  a.safety_max_correction_m_s2(h.safety_max_correction_m_s2);
  a.safety_closest_m(h.safety_closest_m);
  a.neighbors(h.neighbors);
  a.geofence_limited(h.geofence_limited);
  a.clock_state(static_cast<idl::ClockState>(h.clock_state));
  a.clock_offset_ns(h.clock_offset_ns);
  a.clock_error_ns(h.clock_error_ns);
  return a;
}

std::optional<AgentHealth> FromIdl(const idl::AgentAnnounce& a) {
  const auto mode = FromIdl(a.mode());
  const auto role = FromIdl(a.role());
  const auto status = FromIdl(a.status());
  if (!mode || !role || !status || a.clock_state() > idl::CLOCK_REFUSED) return std::nullopt;
  AgentHealth h;
  h.agent_id = a.agent_id();
  h.host = a.host();
  h.pid = a.pid();
  h.version = a.version();
  h.controller = a.controller();
  h.mode = *mode;
  h.role = *role;
  h.status = *status;
  h.leader_id = a.leader_id();
  h.mission_id = a.mission_id();
  h.mission_name = a.mission_name();
  h.mission_revision = a.mission_revision();
  h.mission_time_s = a.mission_time_s();
  h.stamp_ns = a.stamp_ns();
  h.ready = a.ready();
  h.lockstep_frame = a.lockstep_frame();
  h.steps = a.steps();
  h.loop_overruns = a.loop_overruns();
  h.deadline_misses = a.deadline_misses();
  h.dds_deadline_missed = a.dds_deadline_missed();
  h.leader_samples_received = a.leader_samples_received();
  h.leader_accepted = a.leader_accepted();
  h.leader_non_finite = a.leader_non_finite();
  h.leader_out_of_order = a.leader_out_of_order();
  h.leader_implausible = a.leader_implausible();
  h.leader_wrong_sender = a.leader_wrong_sender();
  h.leader_losses = a.leader_losses();
  h.leader_loss_cause = a.leader_loss_cause();
  h.missions_rejected = a.missions_rejected();
  h.qos_incompatible = a.qos_incompatible();
  h.last_error = a.last_error();
  h.safety_active_steps = a.safety_active_steps();
  h.safety_infeasible_steps = a.safety_infeasible_steps();
  h.safety_episodes = a.safety_episodes();
  h.safety_max_correction_m_s2 = a.safety_max_correction_m_s2();
  h.safety_closest_m = a.safety_closest_m();
  h.neighbors = a.neighbors();
  h.geofence_limited = a.geofence_limited();
  h.clock_state = static_cast<ClockState>(a.clock_state());
  h.clock_offset_ns = a.clock_offset_ns();
  h.clock_error_ns = a.clock_error_ns();
  return h;
}

bool SameSample(const core::AgentSample& a, const core::AgentSample& b) {
  return a.agent_id == b.agent_id && a.seq == b.seq && a.t_s == b.t_s && a.role == b.role && a.status == b.status &&
         a.leader_id == b.leader_id && a.p_W == b.p_W && a.v_W == b.v_W && a.a_ref_W == b.a_ref_W &&
         a.euler_rad == b.euler_rad && a.yaw_rate_rad_s == b.yaw_rate_rad_s && a.omega_B_rad_s == b.omega_B_rad_s &&
         a.rotor_rad_s == b.rotor_rad_s && a.u == b.u && a.euler_cmd_rad == b.euler_cmd_rad && a.surface == b.surface &&
         a.p_ref_W == b.p_ref_W && a.error_m == b.error_m && a.rotor_saturated == b.rotor_saturated &&
         a.u_saturated == b.u_saturated && a.leader_samples_rejected == b.leader_samples_rejected &&
         a.avoiding == b.avoiding && a.safety_active == b.safety_active && a.geofence_limited == b.geofence_limited &&
         a.safety_neighbor_id == b.safety_neighbor_id;
}

}  // namespace swarm::dds
