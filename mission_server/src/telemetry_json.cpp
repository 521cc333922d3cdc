#include "swarm/server/telemetry_json.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>

namespace swarm::server {

namespace {

void Num(std::string& out, double v) {
  if (!std::isfinite(v)) {
    out += "null";
    return;
  }
  std::array<char, 32> buf{};
  // 8 significant digits: 0.1 mm at 1 km, and small errors keep their own precision.
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v, std::chars_format::general, 8);
  out.append(buf.data(), r.ptr);
}

template <class Int>
void Int64(std::string& out, Int v) {
  std::array<char, 24> buf{};
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  out.append(buf.data(), r.ptr);
}

template <class Vec>
void Arr(std::string& out, const Vec& v, int n) {
  out += '[';
  for (int i = 0; i < n; ++i) {
    if (i != 0) out += ',';
    if constexpr (
        requires {
          v.size();
          typename Vec::size_type;
        } &&
        !requires { v.rows(); }) {
      Num(out, v[static_cast<typename Vec::size_type>(i)]);
    } else {
      Num(out, v[i]);
    }
  }
  out += ']';
}

void Str(std::string& out, std::string_view s) {
  out += '"';
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      std::array<char, 8> buf{};
      std::snprintf(buf.data(), buf.size(), "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(c)));
      out += buf.data();
    } else {
      out += c;
    }
  }
  out += '"';
}

}  // namespace

std::string TelemetryBatchJson(std::uint64_t seq, double t_s, std::string_view mission_id, std::int64_t built_real_ns,
                               const std::vector<BatchAgent>& agents) {
  std::string out;
  out.reserve(96 + agents.size() * 640);
  out += "{\"seq\":";
  Int64(out, seq);
  out += ",\"t_s\":";
  Num(out, t_s);
  out += ",\"mission_id\":";
  if (mission_id.empty()) {
    out += "null";
  } else {
    Str(out, mission_id);
  }
  out += ",\"built_ns\":";
  Int64(out, built_real_ns);
  out += ",\"agents\":[";
  bool first = true;
  for (const BatchAgent& a : agents) {
    const core::AgentSample& s = a.s;
    if (!first) out += ',';
    first = false;
    out += "{\"id\":";
    Int64(out, static_cast<int>(s.agent_id));
    out += ",\"role\":";
    Str(out, core::ToString(s.role));
    out += ",\"status\":";
    Str(out, a.stale ? std::string_view("lost") : core::ToString(s.status));
    out += ",\"leader_id\":";
    Int64(out, s.leader_id);
    out += ",\"t_s\":";
    Num(out, s.t_s);
    out += ",\"seq\":";
    Int64(out, s.seq);
    out += ",\"p_m\":";
    Arr(out, s.p_W, 3);
    out += ",\"v_m_s\":";
    Arr(out, s.v_W, 3);
    out += ",\"euler_rad\":";
    Arr(out, s.euler_rad, 3);
    out += ",\"euler_cmd_rad\":";
    Arr(out, s.euler_cmd_rad, 3);
    out += ",\"u\":";
    Arr(out, s.u, 4);
    out += ",\"rotor_rad_s\":";
    Arr(out, s.rotor_rad_s, 4);
    out += ",\"p_ref_m\":";
    Arr(out, s.p_ref_W, 3);
    out += ",\"error_m\":";
    Num(out, a.error_m);
    out += ",\"rotor_saturated\":";
    out += s.rotor_saturated ? "true" : "false";
    out += ",\"u_saturated\":";
    out += s.u_saturated ? "true" : "false";
    out += ",\"safety_active\":";
    out += s.safety_active ? "true" : "false";
    out += ",\"geofence_limited\":";
    out += s.geofence_limited ? "true" : "false";
    out += ",\"surfaces\":";
    Arr(out, s.surface, 6);
    out += ",\"stamp_ns\":";
    Int64(out, a.stamp_ns);
    out += '}';
  }
  out += "]}";
  return out;
}

std::string SseText(std::uint64_t id, std::string_view event, std::string_view data) {
  std::string out;
  out.reserve(data.size() + 48);
  if (id != 0) {
    out += "id: ";
    Int64(out, id);
    out += '\n';
  }
  out += "event: ";
  out += event;
  out += "\ndata: ";
  out += data;
  out += "\n\n";
  return out;
}

}  // namespace swarm::server
