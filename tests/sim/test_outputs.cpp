// sim result files: telemetry CSV, flight log file, SVG plots.
// Tolerances: none; CSV numbers and flight-log values must parse back bit for bit, and the
// plots must be byte-identical across calls.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "swarm/core/mission.hpp"
#include "swarm/flightlog/csv.hpp"
#include "swarm/flightlog/flightlog.hpp"
#include "swarm/sim/outputs.hpp"
#include "swarm/sim/simulation.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;
using swarm::core::AgentRole;
using swarm::core::AgentStatus;
using swarm::core::Vec3;
using swarm::core::Vec4;
using swarm::sim::FlightRecording;
using swarm::sim::TelemetryRecord;

namespace {

std::string ReadAll(const fs::path& p) {
  std::string bytes(fs::file_size(p), '\0');
  std::ifstream in(p, std::ios::binary);
  in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return bytes;
}

std::vector<std::string> Split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream in(s);
  while (std::getline(in, cur, sep)) out.push_back(cur);
  if (!s.empty() && s.back() == sep) out.emplace_back();
  return out;
}

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

swarm::core::Mission TestMission() {
  swarm::core::Mission m;
  m.name = "outputs-test";
  m.duration_s = 6.0;
  m.steady_from_s = 3.0;
  m.leader_id = 0;
  m.slots.push_back({1, swarm::core::Vec2(-1.5, 1.5), 0.0, std::nullopt});
  m.slots.push_back({2, swarm::core::Vec2(-1.5, -1.5), 0.0, std::nullopt});
  return m;
}

constexpr int kTicks = 3001;  // more than the 2000-point plot budget, so decimation runs

/// A synthetic recording of 3 agents: smooth paths, a status change, agent 2 lost at 5 s.
FlightRecording TestRecording() {
  FlightRecording rec;
  rec.mission = TestMission();
  rec.dt_s = 0.001;
  rec.log_period_s = 0.002;
  rec.agent_ids = {0, 1, 2};
  for (int k = 0; k < kTicks; ++k) {
    const double t = rec.log_period_s * k;
    for (const int id : rec.agent_ids) {
      if (id == 2 && t >= 5.0) continue;
      const double a = 0.1 * id;
      TelemetryRecord r;
      auto& s = r.s;
      s.agent_id = static_cast<std::uint16_t>(id);
      s.seq = static_cast<std::uint32_t>(k);
      s.t_s = t;
      s.role = id == 0 ? AgentRole::kLeader : AgentRole::kFollower;
      s.status = id == 1 && t > 4.0 ? AgentStatus::kHovering : AgentStatus::kFlying;
      s.leader_id = id == 0 ? -1 : 0;
      s.p_W = Vec3(3.0 * std::sin(t) - id, 3.0 * std::cos(t) + a, 0.25 * t + a);
      s.v_W = Vec3(3.0 * std::cos(t), -3.0 * std::sin(t), 0.25);
      s.a_ref_W = Vec3(-3.0 * std::sin(t), -3.0 * std::cos(t), 0.0);
      s.euler_rad = Vec3(0.1 * std::sin(2 * t), -0.1 * std::cos(2 * t), 0.01 * t);
      s.yaw_rate_rad_s = 0.01;
      s.omega_B_rad_s = Vec3(0.2 * std::cos(2 * t), 0.2 * std::sin(2 * t), a);
      s.rotor_rad_s = Vec4(400.0 + a, 401.0, 402.0 + std::sin(t), 403.0);
      s.u = Vec4(31.4 + std::sin(10 * t), 0.1 * std::sin(50 * t), -0.1 * std::cos(50 * t), 0.01 * a);
      s.euler_cmd_rad = s.euler_rad * 1.01;
      for (std::size_t i = 0; i < 6; ++i) s.surface[i] = std::exp(-t) * std::sin(t + static_cast<double>(i));
      s.p_ref_W = s.p_W + Vec3(0.01, -0.02, 0.03) * std::exp(-t);
      s.error_m = s.p_W - s.p_ref_W;
      s.rotor_saturated = k % 17 == 0;
      s.u_saturated = k % 23 == 0;
      s.leader_samples_rejected = static_cast<std::uint32_t>(k / 1000);
      r.true_error_m = s.error_m * 1.1 + Vec3::Constant(1e-3 * a);
      rec.records.push_back(r);
    }
  }
  return rec;
}

/// The numeric CSV fields of a record, in column order (role and status are text).
std::vector<double> NumericFields(const TelemetryRecord& r) {
  const auto& s = r.s;
  std::vector<double> v = {s.t_s, double(s.agent_id), double(s.seq), double(s.leader_id)};
  auto add = [&](const auto& x) {
    for (Eigen::Index i = 0; i < x.size(); ++i) v.push_back(x[i]);
  };
  add(s.p_W);
  add(s.v_W);
  add(s.a_ref_W);
  add(s.euler_rad);
  v.push_back(s.yaw_rate_rad_s);
  add(s.omega_B_rad_s);
  add(s.rotor_rad_s);
  add(s.u);
  add(s.euler_cmd_rad);
  for (const double x : s.surface) v.push_back(x);
  add(s.p_ref_W);
  add(s.error_m);
  add(r.true_error_m);
  v.push_back(s.rotor_saturated ? 1.0 : 0.0);
  v.push_back(s.u_saturated ? 1.0 : 0.0);
  v.push_back(double(s.leader_samples_rejected));
  return v;
}

bool NoTempFiles(const fs::path& dir) {
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.path().extension() == ".tmp") return false;
  }
  return true;
}

/// Well-formedness at the level the plots need: balanced tags, one <svg> root, quoted
/// attributes, only the five predefined entities in text.
::testing::AssertionResult WellFormedSvg(const std::string& s) {
  if (s.rfind("<svg", 0) != 0) return ::testing::AssertionFailure() << "does not start with <svg";
  if (s.size() < 7 || s.compare(s.size() - 7, 7, "</svg>\n") != 0) {
    return ::testing::AssertionFailure() << "does not end with </svg>";
  }
  std::vector<std::string> stack;
  std::size_t i = 0;
  bool root_closed = false;
  while (i < s.size()) {
    if (s[i] == '<') {
      if (root_closed) return ::testing::AssertionFailure() << "content after the root at " << i;
      std::size_t j = i + 1;
      bool in_quote = false;
      while (j < s.size() && (in_quote || s[j] != '>')) {
        if (s[j] == '"') in_quote = !in_quote;
        if (s[j] == '<') return ::testing::AssertionFailure() << "'<' inside a tag at " << j;
        ++j;
      }
      if (j >= s.size()) return ::testing::AssertionFailure() << "unterminated tag at " << i;
      const std::string tag = s.substr(i + 1, j - i - 1);
      if (tag.empty()) return ::testing::AssertionFailure() << "empty tag at " << i;
      if (tag[0] == '/') {
        if (stack.empty() || stack.back() != tag.substr(1)) {
          return ::testing::AssertionFailure() << "mismatched </" << tag.substr(1) << "> at " << i;
        }
        stack.pop_back();
        if (stack.empty()) root_closed = true;
      } else {
        const std::string name = tag.substr(0, tag.find_first_of(" \n/"));
        if (stack.empty() && name != "svg") return ::testing::AssertionFailure() << "root is " << name;
        if (tag.back() != '/') stack.push_back(name);
      }
      i = j + 1;
    } else {
      if (s[i] == '>') return ::testing::AssertionFailure() << "stray '>' at " << i;
      if (s[i] == '&') {
        bool ok = false;
        for (const char* e : {"&amp;", "&lt;", "&gt;", "&quot;", "&apos;"}) {
          ok = ok || s.compare(i, std::strlen(e), e) == 0;
        }
        if (!ok) return ::testing::AssertionFailure() << "bad entity at " << i;
      }
      ++i;
    }
  }
  if (!stack.empty()) return ::testing::AssertionFailure() << "unclosed <" << stack.back() << ">";
  return ::testing::AssertionSuccess();
}

std::size_t Count(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + what.size())) ++n;
  return n;
}

/// Number of points of every polyline.
std::vector<std::size_t> PolylinePoints(const std::string& s) {
  std::vector<std::size_t> out;
  for (std::size_t p = s.find("<polyline"); p != std::string::npos; p = s.find("<polyline", p + 1)) {
    const std::size_t a = s.find("points=\"", p) + 8;
    const std::size_t b = s.find('"', a);
    const std::string pts = s.substr(a, b - a);
    out.push_back(pts.empty() ? 0 : Count(pts, " ") + 1);
  }
  return out;
}

}  // namespace

TEST(TelemetryCsv, OneRowPerRecordThatParsesBackExactly) {
  swarm::test::TempDir dir("swarm_outputs");
  const FlightRecording rec = TestRecording();
  const fs::path file = dir.path() / "out" / "telemetry.csv";
  swarm::sim::WriteTelemetryCsv(rec, file);
  EXPECT_TRUE(NoTempFiles(dir.path()));

  const std::vector<std::string> lines = Split(ReadAll(file), '\n');
  ASSERT_EQ(lines.size(), rec.records.size() + 2);  // header, rows, "" after the final newline
  EXPECT_TRUE(lines.back().empty());
  const auto& cols = swarm::flightlog::CsvColumns();
  EXPECT_EQ(Split(lines[0], ','), cols);
  EXPECT_EQ(cols.size(), 57U);
  for (const char* c : {"t_s", "p_x_m", "v_z_m_s", "a_ref_y_m_s2", "psi_rad", "omega_b_x_rad_s", "rotor4_rad_s", "u1_n",
                        "u4_n_m", "theta_cmd_rad", "s_psi", "p_ref_z_m", "true_error_x_m", "mission_id", "stamp_ns",
                        "safety_active", "safety_neighbor_id"}) {
    EXPECT_NE(std::find(cols.begin(), cols.end(), c), cols.end()) << c;
  }

  for (std::size_t i = 0; i < rec.records.size(); ++i) {
    const TelemetryRecord& r = rec.records[i];
    const std::vector<std::string> f = Split(lines[i + 1], ',');
    ASSERT_EQ(f.size(), cols.size()) << "row " << i;
    EXPECT_EQ(f[3], swarm::core::ToString(r.s.role));
    EXPECT_EQ(f[4], swarm::core::ToString(r.s.status));
    // mission_id and stamp_ns (before the safety filter's four) belong to an agent's record:
    // empty here.
    const std::size_t n = f.size();
    EXPECT_EQ(f[n - 6], "");
    EXPECT_EQ(f[n - 5], "");
    EXPECT_EQ(f[n - 4], r.s.avoiding ? "1" : "0");
    EXPECT_EQ(f[n - 3], r.s.safety_active ? "1" : "0");
    EXPECT_EQ(f[n - 2], r.s.geofence_limited ? "1" : "0");
    EXPECT_EQ(f[n - 1], r.s.safety_neighbor_id < 0 ? "" : std::to_string(r.s.safety_neighbor_id));
    const std::vector<double> want = NumericFields(r);
    std::size_t w = 0;
    for (std::size_t c = 0; c + 6 < f.size(); ++c) {
      if (c == 3 || c == 4) continue;
      double v = 0.0;
      const auto res = std::from_chars(f[c].data(), f[c].data() + f[c].size(), v);
      ASSERT_TRUE(res.ec == std::errc{} && res.ptr == f[c].data() + f[c].size())
          << "row " << i << " column " << cols[c] << ": '" << f[c] << "'";
      ASSERT_TRUE(SameBits(v, want[w])) << "row " << i << " column " << cols[c];
      ++w;
    }
  }

  // Deterministic, and an existing file is replaced.
  const std::string first = ReadAll(file);
  swarm::sim::WriteTelemetryCsv(rec, file);
  EXPECT_EQ(ReadAll(file), first);
}

TEST(FlightLogFile, RoundTripThroughReadRecording) {
  swarm::test::TempDir dir("swarm_outputs");
  const FlightRecording rec = TestRecording();
  const fs::path file = dir.path() / "flight.swarmlog";
  swarm::sim::WriteFlightLogFile(rec, file);
  EXPECT_TRUE(NoTempFiles(dir.path()));

  bool truncated = true;
  const FlightRecording back = swarm::sim::ReadRecording(file, &truncated);
  EXPECT_FALSE(truncated);
  EXPECT_TRUE(back.mission == rec.mission);
  EXPECT_EQ(back.dt_s, rec.dt_s);
  EXPECT_EQ(back.log_period_s, rec.log_period_s);
  EXPECT_EQ(back.agent_ids, rec.agent_ids);
  ASSERT_EQ(back.records.size(), rec.records.size());
  for (std::size_t i = 0; i < rec.records.size(); ++i) {
    const auto& a = rec.records[i];
    const auto& b = back.records[i];
    ASSERT_EQ(a.s.agent_id, b.s.agent_id);
    ASSERT_EQ(a.s.seq, b.s.seq);
    ASSERT_TRUE(SameBits(a.s.t_s, b.s.t_s));
    ASSERT_EQ(a.s.status, b.s.status);
    ASSERT_EQ(NumericFields(a), NumericFields(b)) << i;  // covers every field and the truth error
  }

  // The header and the status-change event (agent 1 starts hovering after 4 s).
  swarm::flightlog::Reader r(file);
  EXPECT_EQ(r.ReadHeader().producer, "swarm_sim 0.1");
  swarm::flightlog::Record x;
  std::vector<swarm::flightlog::Event> events;
  while (r.Next(x)) {
    if (x.kind == swarm::flightlog::Record::Kind::kEvent) events.push_back(x.event);
  }
  ASSERT_EQ(events.size(), 1U);
  EXPECT_EQ(events[0].kind, "status_change");
  EXPECT_GT(events[0].t_s, 4.0);
  EXPECT_LT(events[0].t_s, 4.0 + 2 * rec.log_period_s);
  EXPECT_EQ(events[0].detail_json, R"({"agent_id":1,"from":"flying","to":"hovering"})");
}

TEST(FlightLogFile, TruncatedLogYieldsTheRecordsBeforeTheCut) {
  swarm::test::TempDir dir("swarm_outputs");
  const FlightRecording rec = TestRecording();
  const fs::path file = dir.path() / "flight.swarmlog";
  swarm::sim::WriteFlightLogFile(rec, file);
  fs::resize_file(file, fs::file_size(file) - 10);  // a crash in the middle of the last record
  bool truncated = false;
  const FlightRecording back = swarm::sim::ReadRecording(file, &truncated);
  EXPECT_TRUE(truncated);
  EXPECT_EQ(back.records.size(), rec.records.size() - 1);
}

TEST(Plots, WellFormedOnePolylinePerSeriesAndDeterministic) {
  swarm::test::TempDir dir("swarm_outputs");
  const FlightRecording rec = TestRecording();
  const std::vector<std::string> names = swarm::sim::WritePlots(rec, dir.path() / "a");
  const std::vector<std::string> again = swarm::sim::WritePlots(rec, dir.path() / "b");
  EXPECT_TRUE(NoTempFiles(dir.path()));
  const std::size_t n = rec.agent_ids.size();
  const std::vector<std::pair<std::string, std::size_t>> expected = {
      {"trajectories_3d.svg", n + 1},  // every agent and the leader reference
      {"position.svg", 3 * 2 * n},     // x, y, z: agent and its reference
      {"attitude.svg", 3 * 2 * n},     // phi, theta, psi: agent and its command
      {"formation_error.svg", n},     {"controls.svg", 4 * n}, {"surfaces.svg", 6 * n},
  };
  ASSERT_EQ(names.size(), expected.size());
  EXPECT_EQ(names, again);
  for (std::size_t i = 0; i < expected.size(); ++i) {
    SCOPED_TRACE(expected[i].first);
    EXPECT_EQ(names[i], expected[i].first);
    const std::string svg = ReadAll(dir.path() / "a" / names[i]);
    EXPECT_TRUE(WellFormedSvg(svg));
    EXPECT_EQ(Count(svg, "<polyline"), expected[i].second);
    for (const std::size_t pts : PolylinePoints(svg)) {
      EXPECT_GT(pts, 1U);
      EXPECT_LE(pts, 2000U);
    }
    EXPECT_EQ(svg, ReadAll(dir.path() / "b" / names[i]));
  }
  // Five formation snapshots in the 3-D view.
  EXPECT_EQ(Count(ReadAll(dir.path() / "a" / "trajectories_3d.svg"), "<polygon"), 5U);
}

TEST(Plots, DegenerateRecordingsStillGiveValidFiles) {
  swarm::test::TempDir dir("swarm_outputs");
  FlightRecording rec = TestRecording();
  rec.records.resize(1);  // a single sample of the leader
  rec.records[0].s.p_W = Vec3::Zero();
  rec.records[0].s.u = Vec4::Constant(std::nan(""));
  for (const std::string& name : swarm::sim::WritePlots(rec, dir.path() / "one")) {
    SCOPED_TRACE(name);
    EXPECT_TRUE(WellFormedSvg(ReadAll(dir.path() / "one" / name)));
  }
  rec.records.clear();
  for (const std::string& name : swarm::sim::WritePlots(rec, dir.path() / "none")) {
    SCOPED_TRACE(name);
    EXPECT_TRUE(WellFormedSvg(ReadAll(dir.path() / "none" / name)));
  }
}

TEST(Outputs, SimulatedFlightEndToEnd) {
  swarm::test::TempDir dir("swarm_outputs");
  swarm::core::Mission m = TestMission();
  m.duration_s = 2.0;
  m.steady_from_s = 1.0;
  swarm::sim::SimOptions opt;
  opt.log_period_s = 0.01;
  const swarm::sim::SimResult res = swarm::sim::Simulation(m, opt).Run();
  const FlightRecording& rec = res.recording;
  ASSERT_EQ(rec.records.size(), 3U * 201U);

  swarm::sim::WriteTelemetryCsv(rec, dir.path() / "telemetry.csv");
  swarm::sim::WriteFlightLogFile(rec, dir.path() / "flight.swarmlog");
  const auto names = swarm::sim::WritePlots(rec, dir.path() / "plots");
  EXPECT_EQ(Split(ReadAll(dir.path() / "telemetry.csv"), '\n').size(), rec.records.size() + 2);
  EXPECT_EQ(swarm::sim::ReadRecording(dir.path() / "flight.swarmlog").records.size(), rec.records.size());
  for (const std::string& name : names) {
    SCOPED_TRACE(name);
    EXPECT_TRUE(WellFormedSvg(ReadAll(dir.path() / "plots" / name)));
  }
}
