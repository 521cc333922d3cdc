#include "swarm/dds/record.hpp"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace swarm::dds {

namespace {

constexpr const char* kHeader =
    "agent_id,seq,mission_id,t_s,stamp_ns,role,status,leader_id,"
    "p_x_m,p_y_m,p_z_m,v_x_m_s,v_y_m_s,v_z_m_s,a_ref_x_m_s2,a_ref_y_m_s2,a_ref_z_m_s2,"
    "roll_rad,pitch_rad,yaw_rad,yaw_rate_rad_s,omega_x_rad_s,omega_y_rad_s,omega_z_rad_s,"
    "rotor1_rad_s,rotor2_rad_s,rotor3_rad_s,rotor4_rad_s,u1_N,u2_N,u3_N,u4_N_m,"
    "roll_cmd_rad,pitch_cmd_rad,yaw_cmd_rad,s_x,s_y,s_z,s_phi,s_theta,s_psi,"
    "p_ref_x_m,p_ref_y_m,p_ref_z_m,e_x_m,e_y_m,e_z_m,rotor_saturated,u_saturated,"
    "leader_samples_rejected";

}  // namespace

std::string RecordHeader() { return kHeader; }

SampleRecorder::SampleRecorder(const std::string& path) : f_(std::fopen(path.c_str(), "w")) {
  if (f_ == nullptr) {
    throw std::runtime_error("cannot write record '" + path + "': " + std::strerror(errno));
  }
  std::fprintf(f_, "%s\n", kHeader);
}

SampleRecorder::~SampleRecorder() {
  if (f_ != nullptr) std::fclose(f_);
}

void SampleRecorder::Flush() { std::fflush(f_); }

void SampleRecorder::Add(const core::AgentSample& s, std::uint64_t mission_id, std::int64_t stamp_ns) {
  std::fprintf(f_, "%u,%u,%llu,%.17g,%lld,%u,%u,%d", static_cast<unsigned>(s.agent_id), s.seq,
               static_cast<unsigned long long>(mission_id), s.t_s, static_cast<long long>(stamp_ns),
               static_cast<unsigned>(s.role), static_cast<unsigned>(s.status), s.leader_id);
  auto put = [this](const auto& v) {
    for (Eigen::Index i = 0; i < v.size(); ++i) std::fprintf(f_, ",%.17g", v[i]);
  };
  put(s.p_W);
  put(s.v_W);
  put(s.a_ref_W);
  put(s.euler_rad);
  std::fprintf(f_, ",%.17g", s.yaw_rate_rad_s);
  put(s.omega_B_rad_s);
  put(s.rotor_rad_s);
  put(s.u);
  put(s.euler_cmd_rad);
  for (double x : s.surface) std::fprintf(f_, ",%.17g", x);
  put(s.p_ref_W);
  put(s.error_m);
  std::fprintf(f_, ",%d,%d,%u\n", s.rotor_saturated ? 1 : 0, s.u_saturated ? 1 : 0,
               s.leader_samples_rejected);
}

std::vector<RecordRow> ReadRecord(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read record '" + path + "'");
  std::string line;
  if (!std::getline(in, line) || line != kHeader) {
    throw std::runtime_error(path + ":1: not a swarm agent record (bad header)");
  }
  std::vector<RecordRow> rows;
  std::size_t lineno = 1;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty()) continue;
    std::vector<double> v;
    v.reserve(50);
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) {
      char* end = nullptr;
      v.push_back(std::strtod(cell.c_str(), &end));
      if (end == cell.c_str()) v.back() = 0.0;
    }
    if (v.size() != 50) {
      // A truncated last line (agent killed mid-write) is dropped; anything else is an error.
      if (in.peek() == std::char_traits<char>::eof()) break;
      throw std::runtime_error(path + ":" + std::to_string(lineno) + ": expected 50 fields, got " +
                               std::to_string(v.size()));
    }
    RecordRow r;
    core::AgentSample& s = r.s;
    std::size_t i = 0;
    s.agent_id = static_cast<std::uint16_t>(v[i++]);
    s.seq = static_cast<std::uint32_t>(v[i++]);
    {
      // mission_id and stamp_ns do not fit a double exactly: re-parse them as integers.
      std::stringstream s2(line);
      std::string c;
      std::getline(s2, c, ',');
      std::getline(s2, c, ',');
      std::getline(s2, c, ',');
      r.mission_id = std::stoull(c);
      std::getline(s2, c, ',');
      std::getline(s2, c, ',');
      r.stamp_ns = std::stoll(c);
    }
    ++i;
    s.t_s = v[i++];
    ++i;
    s.role = static_cast<core::AgentRole>(static_cast<int>(v[i++]));
    s.status = static_cast<core::AgentStatus>(static_cast<int>(v[i++]));
    s.leader_id = static_cast<std::int32_t>(v[i++]);
    auto get = [&](auto& x) {
      for (Eigen::Index k = 0; k < x.size(); ++k) x[k] = v[i++];
    };
    get(s.p_W);
    get(s.v_W);
    get(s.a_ref_W);
    get(s.euler_rad);
    s.yaw_rate_rad_s = v[i++];
    get(s.omega_B_rad_s);
    get(s.rotor_rad_s);
    get(s.u);
    get(s.euler_cmd_rad);
    for (double& x : s.surface) x = v[i++];
    get(s.p_ref_W);
    get(s.error_m);
    s.rotor_saturated = v[i++] != 0.0;
    s.u_saturated = v[i++] != 0.0;
    s.leader_samples_rejected = static_cast<std::uint32_t>(v[i++]);
    rows.push_back(r);
  }
  return rows;
}

}  // namespace swarm::dds
