// The CSV of agent samples (csv.hpp).
#include "swarm/flightlog/csv.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cstddef>
#include <stdexcept>
#include <system_error>

#include "swarm/flightlog/flightlog.hpp"

namespace swarm::flightlog {

namespace {

/// The safety filter's columns (docs/MATH.md §11), last; safety_neighbor_id empty for none.
constexpr std::array<const char*, 4> kSafetyColumns = {"avoiding", "safety_active", "geofence_limited",
                                                       "safety_neighbor_id"};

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
  for (const char* a : {"u1_n", "u2_n", "u3_n", "u4_n_m", "phi_cmd_rad", "theta_cmd_rad", "psi_cmd_rad", "s_x", "s_y",
                        "s_z", "s_phi", "s_theta", "s_psi"}) {
    c.emplace_back(a);
  }
  vec3("p_ref", "m");
  vec3("error", "m");
  vec3("true_error", "m");
  for (const char* a : {"rotor_saturated", "u_saturated", "leader_samples_rejected", "mission_id", "stamp_ns"}) {
    c.emplace_back(a);
  }
  for (const char* a : kSafetyColumns) c.emplace_back(a);
  return c;
}

/// The header of files written before the safety filter's columns (read as without them).
const std::string& HeaderWithoutSafety() {
  static const std::string kHeader = [] {
    const std::vector<std::string> cols = MakeColumns();
    std::string h;
    for (std::size_t i = 0; i + kSafetyColumns.size() < cols.size(); ++i) h += (h.empty() ? "" : ",") + cols[i];
    return h;
  }();
  return kHeader;
}

// --- Number formatting (locale independent, deterministic) ------------------------------

/// Shortest text that parses back to exactly v (std::to_chars).
template <class Num>
void Append(std::string& out, Num v) {
  std::array<char, 32> buf{};
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  out.append(buf.data(), r.ptr);
}

void AppendRow(std::string& out, const CsvRow& r) {
  const core::AgentSample& s = r.sample;
  auto num = [&](double v) {
    out += ',';
    Append(out, v);
  };
  auto vec = [&](const auto& v) {
    for (Eigen::Index i = 0; i < v.size(); ++i) num(v[i]);
  };
  Append(out, s.t_s);
  out += ',';
  Append(out, s.agent_id);
  out += ',';
  Append(out, s.seq);
  out += ',';
  out += core::ToString(s.role);
  out += ',';
  out += core::ToString(s.status);
  out += ',';
  Append(out, s.leader_id);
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
  if (r.true_error_m) {
    vec(*r.true_error_m);
  } else {
    out += ",,,";
  }
  out += s.rotor_saturated ? ",1" : ",0";
  out += s.u_saturated ? ",1" : ",0";
  out += ',';
  Append(out, s.leader_samples_rejected);
  out += ',';
  if (r.mission_id) Append(out, *r.mission_id);
  out += ',';
  if (r.stamp_ns) Append(out, *r.stamp_ns);
  out += s.avoiding ? ",1" : ",0";
  out += s.safety_active ? ",1" : ",0";
  out += s.geofence_limited ? ",1" : ",0";
  out += ',';
  if (s.safety_neighbor_id >= 0) Append(out, s.safety_neighbor_id);
  out += '\n';
}

// --- Parsing ------------------------------------------------------------------------------

class RowParser {
 public:
  RowParser(std::string_view line, std::string_view name, std::size_t lineno)
      : line_(line), name_(name), lineno_(lineno) {}

  /// The next cell (without its comma).
  std::string_view Cell() {
    if (pos_ > line_.size()) Fail("too few fields");
    const std::size_t end = std::min(line_.find(',', pos_), line_.size());
    const std::string_view c = line_.substr(pos_, end - pos_);
    pos_ = end + 1;
    ++column_;
    return c;
  }
  template <class Num>
  Num Number() {
    return Parse<Num>(Cell());
  }
  template <class Num>
  std::optional<Num> Optional() {
    const std::string_view c = Cell();
    if (c.empty()) return std::nullopt;
    return Parse<Num>(c);
  }
  template <class Vec>
  void Get(Vec& v) {
    for (Eigen::Index i = 0; i < v.size(); ++i) v[i] = Number<double>();
  }
  bool Flag() {
    const std::string_view c = Cell();
    if (c != "0" && c != "1") Fail("expected 0 or 1, found '" + std::string(c) + "'");
    return c == "1";
  }
  template <class Enum>
  Enum Name(int count) {
    const std::string_view c = Cell();
    for (int i = 0; i < count; ++i) {
      if (core::ToString(static_cast<Enum>(i)) == c) return static_cast<Enum>(i);
    }
    Fail("unknown name '" + std::string(c) + "'");
  }
  void End() {
    if (pos_ <= line_.size()) Fail("too many fields");
  }

  [[noreturn]] void Fail(const std::string& what) const {
    const auto& cols = CsvColumns();
    const std::string col = column_ >= 1 && column_ <= cols.size() ? cols[column_ - 1] : "?";
    throw std::runtime_error(std::string(name_) + ":" + std::to_string(lineno_) + ": column " + col + ": " + what);
  }

 private:
  template <class Num>
  Num Parse(std::string_view c) {
    Num v{};
    const auto r = std::from_chars(c.data(), c.data() + c.size(), v);
    if (r.ec != std::errc{} || r.ptr != c.data() + c.size()) {
      Fail("not a number: '" + std::string(c) + "'");
    }
    return v;
  }

  std::string_view line_;
  std::string_view name_;
  std::size_t lineno_;
  std::size_t pos_ = 0;
  std::size_t column_ = 0;
};

CsvRow ParseRow(std::string_view line, std::string_view name, std::size_t lineno, bool safety_columns) {
  RowParser p(line, name, lineno);
  CsvRow r;
  core::AgentSample& s = r.sample;
  s.t_s = p.Number<double>();
  s.agent_id = p.Number<std::uint16_t>();
  s.seq = p.Number<std::uint32_t>();
  s.role = p.Name<core::AgentRole>(static_cast<int>(core::AgentRole::kFollower) + 1);
  s.status = p.Name<core::AgentStatus>(static_cast<int>(core::AgentStatus::kDone) + 1);
  s.leader_id = p.Number<std::int32_t>();
  p.Get(s.p_W);
  p.Get(s.v_W);
  p.Get(s.a_ref_W);
  p.Get(s.euler_rad);
  s.yaw_rate_rad_s = p.Number<double>();
  p.Get(s.omega_B_rad_s);
  p.Get(s.rotor_rad_s);
  p.Get(s.u);
  p.Get(s.euler_cmd_rad);
  for (double& x : s.surface) x = p.Number<double>();
  p.Get(s.p_ref_W);
  p.Get(s.error_m);
  std::array<std::optional<double>, 3> te{};
  for (auto& x : te) x = p.Optional<double>();
  if (te[0] && te[1] && te[2]) r.true_error_m = core::Vec3(*te[0], *te[1], *te[2]);
  s.rotor_saturated = p.Flag();
  s.u_saturated = p.Flag();
  s.leader_samples_rejected = p.Number<std::uint32_t>();
  r.mission_id = p.Optional<std::uint64_t>();
  r.stamp_ns = p.Optional<std::int64_t>();
  if (safety_columns) {
    s.avoiding = p.Flag();
    s.safety_active = p.Flag();
    s.geofence_limited = p.Flag();
    const std::optional<std::int32_t> with = p.Optional<std::int32_t>();
    if (with && (*with < 0 || *with > 65535)) p.Fail("agent id outside 0..65535");
    s.safety_neighbor_id = with.value_or(-1);
  }
  p.End();
  return r;
}

}  // namespace

const std::vector<std::string>& CsvColumns() {
  static const std::vector<std::string> kColumns = MakeColumns();
  return kColumns;
}

const std::string& CsvHeader() {
  static const std::string kHeader = [] {
    std::string h;
    for (const std::string& c : CsvColumns()) h += (h.empty() ? "" : ",") + c;
    return h;
  }();
  return kHeader;
}

CsvWriter::CsvWriter(std::ostream& out, std::size_t chunk_bytes) : out_(out), chunk_bytes_(chunk_bytes) {
  buf_ = CsvHeader();
  buf_ += '\n';
}

CsvWriter::~CsvWriter() { Drain(); }

void CsvWriter::Write(const CsvRow& r) {
  AppendRow(buf_, r);
  if (buf_.size() > chunk_bytes_) Drain();
}

void CsvWriter::Flush() {
  Drain();
  out_.flush();
}

void CsvWriter::Drain() {
  out_.write(buf_.data(), static_cast<std::streamsize>(buf_.size()));
  buf_.clear();
}

std::vector<CsvRow> ReadCsv(std::istream& in, std::string_view name, bool* truncated) {
  if (truncated != nullptr) *truncated = false;
  std::string line;
  if (!std::getline(in, line) || (line != CsvHeader() && line != HeaderWithoutSafety())) {
    throw std::runtime_error(std::string(name) + ":1: not a swarm sample CSV (bad header)");
  }
  const bool safety_columns = line == CsvHeader();
  std::vector<CsvRow> rows;
  std::size_t lineno = 1;
  while (std::getline(in, line)) {
    ++lineno;
    if (in.eof()) {  // no newline after it: cut short mid-line
      if (!line.empty() && truncated != nullptr) *truncated = true;
      break;
    }
    if (line.empty()) continue;
    rows.push_back(ParseRow(line, name, lineno, safety_columns));
  }
  return rows;
}

std::uint64_t WriteCsv(Reader& log, std::ostream& out) {
  CsvWriter w(out);
  std::uint64_t n = 0;
  Record r;
  CsvRow row;
  while (log.Next(r)) {
    if (r.kind != Record::Kind::kState) continue;
    row.sample = r.state.sample;
    row.true_error_m = r.state.true_error_m;
    w.Write(row);
    ++n;
  }
  w.Flush();
  return n;
}

}  // namespace swarm::flightlog
