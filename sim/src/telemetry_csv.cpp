// The telemetry CSV (TelemetryCsvColumns, WriteTelemetryCsv).
#include <array>
#include <charconv>
#include <cstddef>
#include <ostream>
#include <string>
#include <vector>

#include "atomic_write.hpp"
#include "swarm/core/agent_sample.hpp"
#include "swarm/sim/outputs.hpp"

namespace swarm::sim {

using namespace detail;

namespace {

// --- Number formatting (locale independent, deterministic) ------------------------------

/// Shortest text that parses back to exactly v (std::to_chars).
void AppendShortest(std::string& out, double v) {
  std::array<char, 32> buf{};
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  out.append(buf.data(), r.ptr);
}

template <class Int>
void AppendInt(std::string& out, Int v) {
  std::array<char, 24> buf{};
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  out.append(buf.data(), r.ptr);
}

// --- CSV ----------------------------------------------------------------------------------

std::vector<std::string> MakeColumns() {
  std::vector<std::string> c = {"t_s", "agent_id", "seq", "role", "status", "leader_id"};
  auto vec3 = [&](const std::string& prefix, const std::string& unit) {
    for (const char* a : {"x", "y", "z"}) c.push_back(prefix + "_" + a + "_" + unit);
  };
  vec3("p", "m");
  vec3("v", "m_s");
  vec3("a_ref", "m_s2");
  for (const char* a : {"phi_rad", "theta_rad", "psi_rad", "yaw_rate_rad_s"}) c.emplace_back(a);
  vec3("omega_b", "rad_s");
  for (int i = 1; i <= 4; ++i) c.push_back("rotor" + std::to_string(i) + "_rad_s");
  for (const char* a : {"u1_n", "u2_n", "u3_n", "u4_n_m", "phi_cmd_rad", "theta_cmd_rad",
                        "psi_cmd_rad", "s_x", "s_y", "s_z", "s_phi", "s_theta", "s_psi"}) {
    c.emplace_back(a);
  }
  vec3("p_ref", "m");
  vec3("error", "m");
  vec3("true_error", "m");
  for (const char* a : {"rotor_saturated", "u_saturated", "leader_samples_rejected"})
    c.emplace_back(a);
  return c;
}

void AppendRow(std::string& out, const TelemetryRecord& r) {
  const core::AgentSample& s = r.s;
  auto num = [&](double v) {
    out += ',';
    AppendShortest(out, v);
  };
  auto vec = [&](const auto& v) {
    for (Eigen::Index i = 0; i < v.size(); ++i) num(v[i]);
  };
  AppendShortest(out, s.t_s);
  out += ',';
  AppendInt(out, s.agent_id);
  out += ',';
  AppendInt(out, s.seq);
  out += ',';
  out += core::ToString(s.role);
  out += ',';
  out += core::ToString(s.status);
  out += ',';
  AppendInt(out, s.leader_id);
  vec(s.p_W);
  vec(s.v_W);
  vec(s.a_ref_W);
  vec(s.euler_rad);
  num(s.yaw_rate_rad_s);
  vec(s.omega_B_rad_s);
  vec(s.rotor_rad_s);
  vec(s.u);
  vec(s.euler_cmd_rad);
  for (const double x : s.surface) num(x);
  vec(s.p_ref_W);
  vec(s.error_m);
  vec(r.true_error_m);
  out += s.rotor_saturated ? ",1" : ",0";
  out += s.u_saturated ? ",1" : ",0";
  out += ',';
  AppendInt(out, s.leader_samples_rejected);
  out += '\n';
}

}  // namespace

const std::vector<std::string>& TelemetryCsvColumns() {
  static const std::vector<std::string> kColumns = MakeColumns();
  return kColumns;
}

void WriteTelemetryCsv(const FlightRecording& rec, const fs::path& file) {
  WriteAtomically(file, [&](std::ostream& out) {
    std::string buf;
    const auto& cols = TelemetryCsvColumns();
    for (std::size_t i = 0; i < cols.size(); ++i) {
      if (i != 0) buf += ',';
      buf += cols[i];
    }
    buf += '\n';
    for (const TelemetryRecord& r : rec.records) {
      AppendRow(buf, r);
      if (buf.size() > (std::size_t{1} << 20)) {
        out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
        buf.clear();
      }
    }
    out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
  });
}

}  // namespace swarm::sim
