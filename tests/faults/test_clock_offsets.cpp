// Agents whose clocks disagree with the mission issuer's (issue "Correct across machines";
// docs/agents.md "Clocks"): a real swarm_server and five real swarm_agent processes (leader 0,
// followers 1-4 of a five-slot version of paper mission 1), each agent under libfaketime with a
// CLOCK_REALTIME offset of its own and its monotonic clock untouched
// (FAKETIME_DONT_FAKE_MONOTONIC=1), as on hosts without a good time service; not under
// SCHED_FIFO (libfaketime's start takes a third of a second of CPU, which the agents' FIFO
// watchdog stops, and five such starts at once starve each other). Six missions,
// the agents restarted with new offsets before each:
//   reference   every clock true;
//   offsets A   leader +250 ms; followers -250, +50, -50, 0 ms;
//   offsets C   leader +50 ms; followers -250, +250, -50, +50 ms;
//   offsets D   leader -50 ms; followers +50, -50, +250, -250 ms;
//   offsets B   leader -250 ms; followers +250, -50, +50 ms, and follower 4 at +2 s (refused);
//   leader +2 s the leader refuses its mission; its followers hold, waiting for it.
// Checked: every agent's offset as the server shows it (REST and /metrics) within 5 ms of the
// injected one; with offsets up to 250 ms every follower's steady formation RMS and the
// leader's tracking RMS within 10 mm of the reference run, as the server measures them; the
// server's per-follower RMS within 1 mm of the one computed from the agents' own records
// aligned on true time (each record's stamps minus the offset injected); +2 s refused by the
// agent (health clock_state "refused"), and the mission reported as completed with a reason
// that names that agent, not as a clean "completed".
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <regex>
#include <vector>

#include "../agent/agent_harness.hpp"
#include "../server/server_harness.hpp"

namespace swarm::faults {
namespace {

namespace at = swarm::test;
namespace st = swarm::servertest;
using nlohmann::json;

constexpr const char* kFakeTime = "/usr/lib/x86_64-linux-gnu/faketime/libfaketimeMT.so.1";
constexpr double kDuration_s = 16.0;
constexpr double kSteadyFrom_s = 9.0;

/// Five slots: paper mission 1's two and three more, 2 m from the leader.
json Mission(const std::string& name) {
  json mj = json::parse(at::ReadText(at::Src("missions/paper_mission1.json")));
  mj.erase("$schema");
  mj["name"] = name;
  mj["duration_s"] = kDuration_s;
  mj["steady_from_s"] = kSteadyFrom_s;
  mj["formation"]["slots"].push_back({{"id", 3}, {"distance_m", 2.0}, {"angle_rad", M_PI}});
  mj["formation"]["slots"].push_back({{"id", 4}, {"distance_m", 2.0}, {"angle_rad", -M_PI / 2}});
  return mj;
}

/// faketime's offset spec: "+0.250", "-0.050", "+2.000".
std::string FakeSpec(double off_s) {
  char b[32];
  std::snprintf(b, sizeof(b), "%+.3f", off_s);
  return b;
}

struct Flight {
  json mission;         ///< GET /api/v1/missions/{id} at the end
  json agents;          ///< GET /api/v1/agents during the flight
  std::string metrics;  ///< GET /metrics during the flight
  std::uint64_t dds_mission_id = 0;
  std::map<int, std::string> records;
};

class ClockOffsets : public testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists(kFakeTime)) GTEST_SKIP() << kFakeTime << " missing (Debian package faketime)";
    dir_ = st::TestDir("clock_offsets");
    domain_ = st::TestDomain(0);
    server_ = std::make_unique<st::Server>(dir_, domain_, std::vector<std::string>{"--start-delay-s", "4"});
  }

  /// Starts agents 0-4 with these offsets [s] (run `tag`), flies one mission, stops them.
  Flight Fly(const std::string& tag, const std::map<int, double>& off_s) {
    std::map<int, std::unique_ptr<st::Proc>> procs;
    Flight f;
    for (const auto& [id, off] : off_s) {
      f.records[id] = dir_ + "/" + tag + "_agent" + std::to_string(id) + ".csv";
      std::vector<std::string> argv{"/usr/bin/env",
                                    "FAKETIME=" + FakeSpec(off),
                                    "FAKETIME_DONT_FAKE_MONOTONIC=1",
                                    std::string("LD_PRELOAD=") + kFakeTime,
                                    st::AgentBin(),
                                    "--id",
                                    std::to_string(id),
                                    "--domain",
                                    std::to_string(domain_),
                                    "--announce-period-s",
                                    "0.5",
                                    "--record",
                                    f.records[id]};
      procs[id] = std::make_unique<st::Proc>(argv, dir_ + "/" + tag + "_agent" + std::to_string(id) + ".log");
    }
    std::vector<int> ids;
    for (const auto& [id, off] : off_s) ids.push_back(id);
    EXPECT_TRUE(st::WaitAgentsAlive(*server_, ids, 30.0)) << tag << ": the server does not see the agents";
    auto http = server_->Client();
    const st::Reply sub = st::PostJson(*http, "/api/v1/missions", Mission("clock-" + tag).dump());
    EXPECT_EQ(sub.status, 201) << sub.text;
    if (sub.status != 201) return f;
    const std::string mid = sub.body["id"];
    // Mid-flight: the agents and the metrics as the server shows them.
    st::WaitMission(
        *server_, mid, [](const json& m) { return m.value("mission_time_s", -1.0) >= 6.0; }, 40.0);
    f.agents = st::Get(*http, "/api/v1/agents").body;
    f.metrics = st::Get(*http, "/metrics").text;
    f.mission = st::WaitMission(
        *server_, mid,
        [](const json& m) {
          const std::string s = m["status"];
          return s != "pending" && s != "running";
        },
        kDuration_s + 40.0);
    f.dds_mission_id = std::stoull(f.mission.value("dds_mission_id", std::string("0")));
    for (auto& [id, p] : procs) p->Signal(SIGTERM);
    for (auto& [id, p] : procs) p->Stop(3.0);
    std::printf("%s: %s (%s)\n", tag.c_str(), f.mission.value("status", std::string("?")).c_str(),
                f.mission.value("reason", std::string()).c_str());
    return f;
  }

  std::string dir_;
  int domain_ = 0;
  std::unique_ptr<st::Server> server_;
};

json AgentOf(const json& agents, int id) {
  for (const auto& a : agents["agents"]) {
    if (a["id"] == id) return a;
  }
  return json();
}

/// agent id -> its RMS in the server's final metrics (formation RMS, tracking RMS for the leader).
std::map<int, double> ServerRms(const json& mission) {
  std::map<int, double> out;
  const json& m = mission["metrics"];
  if (!m.is_object()) return out;
  for (const auto& a : m["agents"]) {
    const char* key = a.contains("tracking_rms_m") ? "tracking_rms_m" : "formation_rms_m";
    if (a[key].is_number()) out[a["id"].get<int>()] = a[key].get<double>();
  }
  return out;
}

/// The rows of an agent's record re-timed onto the true clock: each row's mission time plus
/// the agent's mission-clock start on the true clock (the median of stamp - offset - t).
std::vector<agent::RecordRow> OnTrueTime(std::vector<agent::RecordRow> rows, double off_s, double true0_ref_s,
                                         double* true0_s) {
  std::vector<double> d;
  for (const auto& r : rows) d.push_back(static_cast<double>(r.stamp_ns) * 1e-9 - off_s - r.s.t_s);
  if (d.empty()) return rows;
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  *true0_s = d[d.size() / 2];
  for (auto& r : rows) r.s.t_s += *true0_s - true0_ref_s;
  return rows;
}

/// Followers' steady formation RMS from the records on the true clock; leader: tracking RMS.
std::map<int, double> RecordRms(const Flight& f, const std::map<int, double>& off_s, const core::Mission& mission) {
  std::map<int, double> out;
  double true0_leader = 0;
  const auto leader_raw = at::MissionRows(f.records.at(0), f.dds_mission_id);
  double t0 = 0;
  OnTrueTime(leader_raw, off_s.at(0), 0.0, &true0_leader);
  const auto L = OnTrueTime(leader_raw, off_s.at(0), true0_leader, &t0);
  for (const core::SlotSpec& s : mission.slots) {
    if (!f.records.count(s.id)) continue;
    double true0 = 0;
    const auto F =
        OnTrueTime(at::MissionRows(f.records.at(s.id), f.dds_mission_id), off_s.at(s.id), true0_leader, &true0);
    const auto e = at::FormationErrors(F, L, mission, s, kSteadyFrom_s, kDuration_s);
    std::printf("  agent %d: mission clock %+.2f ms from the leader's on the true clock; records RMS %.2f mm (%zu)\n",
                s.id, (true0 - true0_leader) * 1e3, at::Rms(e) * 1e3, e.size());
    if (!e.empty()) out[s.id] = at::Rms(e);
  }
  return out;
}

/// swarm_agent_clock_offset_seconds{agent="N",...} from /metrics.
std::optional<double> MetricOffset(const std::string& text, int id) {
  const std::regex re("swarm_agent_clock_offset_seconds\\{agent=\"" + std::to_string(id) + "\"[^}]*\\} (\\S+)");
  std::smatch m;
  if (!std::regex_search(text, m, re)) return std::nullopt;
  return std::stod(m[1]);
}

TEST_F(ClockOffsets, AgentsFlyOnTheIssuersTimeAndRefuseWhatTheyCannotPlace) {
  const core::Mission mission = core::ParseMissionText(Mission("clock").dump());
  const std::map<int, double> ref_off{{0, 0.0}, {1, 0.0}, {2, 0.0}, {3, 0.0}, {4, 0.0}};
  const Flight ref = Fly("reference", ref_off);
  ASSERT_EQ(ref.mission["status"], "completed") << ref.mission.dump().substr(0, 1500);
  EXPECT_EQ(ref.mission["reason"], "");
  const auto ref_rms = ServerRms(ref.mission);
  ASSERT_EQ(ref_rms.size(), 5U) << ref.mission["metrics"].dump();

  auto check_offsets = [&](const std::string& tag, const std::map<int, double>& off_s) {
    const Flight f = Fly(tag, off_s);
    for (const auto& [id, off] : off_s) {
      const json a = AgentOf(f.agents, id);
      ASSERT_TRUE(a.is_object()) << tag << ": agent " << id << " not listed";
      const json& h = a["health"];
      EXPECT_EQ(h["clock_state"], "synced") << tag << " agent " << id << ": " << h.dump();
      // The issuer's clock minus the agent's: the agent's clock runs `off` ahead.
      ASSERT_TRUE(h["clock_offset_ms"].is_number()) << h.dump();
      std::printf("%s agent %d: clock %+.0f ms, estimated offset %+.3f ms (error bound %.3f ms)\n", tag.c_str(), id,
                  off * 1e3, h["clock_offset_ms"].get<double>(), h["clock_error_ms"].get<double>());
      EXPECT_NEAR(h["clock_offset_ms"].get<double>(), -off * 1e3, 5.0) << tag << " agent " << id;
      const auto m = MetricOffset(f.metrics, id);
      ASSERT_TRUE(m.has_value()) << tag << ": no swarm_agent_clock_offset_seconds for agent " << id;
      EXPECT_NEAR(*m, -off, 0.005) << tag << " agent " << id;
    }
    EXPECT_EQ(f.mission["status"], "completed") << f.mission.dump().substr(0, 1500);
    EXPECT_EQ(f.mission["reason"], "") << tag;
    const auto rms = ServerRms(f.mission);
    for (const auto& [id, r] : ref_rms) {
      ASSERT_TRUE(rms.count(id)) << tag << ": no RMS of agent " << id;
      std::printf("%s agent %d (clock %+.0f ms): server RMS %.2f mm, reference %.2f mm\n", tag.c_str(), id,
                  off_s.at(id) * 1e3, rms.at(id) * 1e3, r * 1e3);
      EXPECT_LT(std::abs(rms.at(id) - r), 0.010) << tag << " agent " << id;
    }
    const auto rec = RecordRms(f, off_s, mission);
    for (const auto& [id, r] : rec) {
      EXPECT_NEAR(rms.at(id), r, 0.001) << tag << " agent " << id << ": the server's RMS is not the true one";
    }
  };
  check_offsets("offsets_a", {{0, 0.25}, {1, -0.25}, {2, 0.05}, {3, -0.05}, {4, 0.0}});
  check_offsets("offsets_c", {{0, 0.05}, {1, -0.25}, {2, 0.25}, {3, -0.05}, {4, 0.05}});
  check_offsets("offsets_d", {{0, -0.05}, {1, 0.05}, {2, -0.05}, {3, 0.25}, {4, -0.25}});

  // Offsets B: the leader behind, and follower 4 two seconds ahead: it refuses.
  {
    const std::map<int, double> off{{0, -0.25}, {1, 0.25}, {2, -0.05}, {3, 0.05}, {4, 2.0}};
    const Flight f = Fly("offsets_b", off);
    const json h4 = AgentOf(f.agents, 4)["health"];
    EXPECT_EQ(h4["clock_state"], "refused") << h4.dump();
    EXPECT_NEAR(h4.value("clock_offset_ms", 0.0), -2000.0, 5.0) << h4.dump();
    EXPECT_EQ(h4["agent_status"], "idle") << "it holds where it is";
    EXPECT_EQ(h4["mission_id"], f.mission["dds_mission_id"]) << "it names the mission it refuses";
    const auto m4 = MetricOffset(f.metrics, 4);
    ASSERT_TRUE(m4.has_value());
    EXPECT_NEAR(*m4, -2.0, 0.005);
    EXPECT_NE(f.metrics.find("swarm_agent_clock_offset_seconds{agent=\"4\",state=\"refused\"}"), std::string::npos);
    EXPECT_EQ(f.mission["status"], "completed");
    const std::string reason = f.mission.value("reason", std::string());
    EXPECT_NE(reason.find("agent 4 did not fly it: its clock is"), std::string::npos) << reason;
    const auto rms = ServerRms(f.mission);
    for (int id : {0, 1, 2, 3}) {
      ASSERT_TRUE(rms.count(id)) << "no RMS of agent " << id;
      std::printf("offsets_b agent %d (clock %+.0f ms): server RMS %.2f mm, reference %.2f mm\n", id, off.at(id) * 1e3,
                  rms.at(id) * 1e3, ref_rms.at(id) * 1e3);
      EXPECT_LT(std::abs(rms.at(id) - ref_rms.at(id)), 0.010) << "offsets_b agent " << id;
    }
    std::map<int, double> off4 = off;
    Flight g = f;
    g.records.erase(4);
    const auto rec = RecordRms(g, off4, mission);
    for (const auto& [id, r] : rec) EXPECT_NEAR(rms.at(id), r, 0.001) << "offsets_b agent " << id;
  }

  // The leader two seconds ahead: it refuses; its followers, which hear it announce the
  // mission, hold where they are waiting for its first sample.
  {
    const Flight f = Fly("leader_2s", {{0, 2.0}, {1, 0.0}, {2, 0.0}, {3, 0.0}, {4, 0.0}});
    const json h0 = AgentOf(f.agents, 0)["health"];
    EXPECT_EQ(h0["clock_state"], "refused") << h0.dump();
    EXPECT_NEAR(h0.value("clock_offset_ms", 0.0), -2000.0, 5.0) << h0.dump();
    EXPECT_EQ(f.mission["status"], "completed");
    const std::string reason = f.mission.value("reason", std::string());
    EXPECT_NE(reason.find("no samples up to the end from agents 0"), std::string::npos) << reason;
    EXPECT_NE(reason.find("agent 0 did not fly it: its clock is"), std::string::npos) << reason;
    for (int id : {1, 2, 3, 4}) {
      EXPECT_EQ(AgentOf(f.agents, id)["health"]["leader_losses"], 0) << "agent " << id << " gave up on a live leader";
    }
  }
}

}  // namespace
}  // namespace swarm::faults
