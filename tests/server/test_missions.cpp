// The three paper missions submitted over HTTP to a real swarm_server, flown by its real
// swarm_agent processes (one case per mission, each on its own DDS domain, TestDomain(1)), as
// specified (30 s each). Each completes, with
// metrics (computed by the server from the samples it receives, formation error against the
// actual leader) meeting the DDS agents issue's bounds: every follower's steady formation
// RMS <= 20 mm and <= 2x the in-process ideal (swarm_sim with the default delivery model).
// The recorded flight log replays through the SSE endpoint and exports to CSV with every
// agent's samples, and to MCAP that @mcap/core and protobufjs read (the same samples). A
// flight spoiled by a stall of the shared machine (the agents report a leader loss, or
// samples did not arrive) is flown again, at most twice.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <map>
#include <set>

#include "swarm/core/mission.hpp"
#include "swarm/flightlog/csv.hpp"
#include "swarm/flightlog/flightlog.hpp"
#include "swarm/flightlog/mcap_records.hpp"
#include "swarm/sim/outputs.hpp"
#include "swarm/sim/simulation.hpp"
// After Eigen (see there): httplib.h includes <resolv.h>, whose macro _res breaks Eigen.
#include "server_harness.hpp"

namespace swarm::servertest {
namespace {

double IdealRms(const core::Mission& m, int id) {
  const sim::SimResult r = sim::Simulation(m, sim::SimOptions{}).Run();
  for (const auto& a : r.metrics.agents) {
    if (a.id == id) return a.rms_m;
  }
  return NAN;
}

/// Leader losses the agents report in their health (GET /api/v1/agents), summed.
std::uint64_t LeaderLosses(const Server& s) {
  auto c = s.Client();
  const Reply r = Get(*c, "/api/v1/agents");
  std::uint64_t n = 0;
  for (const auto& a : r.body["agents"]) {
    if (a.contains("health")) n += a["health"].value("leader_losses", std::uint64_t{0});
  }
  return n;
}

/// Leader-deadline misses (a follower holding its estimate because its leader's samples
/// stopped for longer than the deadline) each agent reports in its health, by agent id.
std::map<int, std::uint64_t> DeadlineMisses(const Server& s) {
  auto c = s.Client();
  const Reply r = Get(*c, "/api/v1/agents");
  std::map<int, std::uint64_t> n;
  for (const auto& a : r.body["agents"]) {
    if (a.contains("health")) n[a["id"].get<int>()] = a["health"].value("deadline_misses", std::uint64_t{0});
  }
  return n;
}

/// The bounds of one completed flight; returns what it missed (empty: all met). `misses`:
/// each agent's deadline misses during the flight (printed); a follower out of bounds that
/// missed deadlines sets *stalled.
std::vector<std::string> CheckBounds(const json& m, const std::string& file, bool* delivery_loss,
                                     const std::map<int, std::uint64_t>& misses, bool* stalled) {
  std::vector<std::string> missed;
  if (m["status"] != "completed" || !m["metrics"].is_object()) {
    missed.push_back(file + ": not completed with metrics: " + m.dump().substr(0, 1500));
    return missed;
  }
  const core::Mission mission = core::ParseMissionText(m["mission"].dump());
  const json& metrics = m["metrics"];
  if (metrics["mission"] != mission.name) missed.push_back(file + ": metrics of another mission");
  if (metrics["agents"].size() != mission.AgentIds().size()) missed.push_back(file + ": metrics of every agent");
  for (const core::SlotSpec& slot : mission.slots) {
    json a;
    for (const auto& x : metrics["agents"]) {
      if (x["id"] == slot.id) a = x;
    }
    if (!a.is_object()) {
      missed.push_back(file + ": no metrics for agent " + std::to_string(slot.id));
      continue;
    }
    const double rms = a["formation_rms_m"].get<double>();
    const double ideal = IdealRms(mission, slot.id);
    const int samples = a["samples"].get<int>();
    const auto mi = misses.find(slot.id);
    const std::uint64_t missed_deadlines = mi != misses.end() ? mi->second : 0;
    std::printf(
        "%s agent %d: steady formation RMS %.2f mm (in-process ideal %.2f mm), %d samples, "
        "%llu leader-deadline misses\n",
        file.c_str(), slot.id, rms * 1e3, ideal * 1e3, samples, static_cast<unsigned long long>(missed_deadlines));
    std::fflush(stdout);
    const std::string who = file + " agent " + std::to_string(slot.id) + ": ";
    // Tolerances from the DDS agents issue: <= 20 mm and within 2x the in-process ideal.
    if ((!(rms <= 0.020) || !(rms <= 2.0 * ideal)) && missed_deadlines > 0) *stalled = true;
    if (!(rms <= 0.020)) missed.push_back(who + "steady formation RMS " + std::to_string(rms * 1e3) + " mm > 20 mm");
    if (!(rms <= 2.0 * ideal)) {
      missed.push_back(who + "steady formation RMS " + std::to_string(rms * 1e3) + " mm > 2x the in-process " +
                       std::to_string(ideal * 1e3) + " mm");
    }
    // 100 Hz for 30 s; best-effort delivery on a loaded machine may lose a few.
    if (samples < 2400) {
      missed.push_back(who + std::to_string(samples) + " samples < 2400");
      *delivery_loss = true;
    }
  }
  return missed;
}

// One case per mission (each its own server, agents and DDS domain), so that ctest flies the
// three side by side.
class ServerMissions : public ::testing::TestWithParam<int> {};

TEST_P(ServerMissions, ThePaperMissionCompletesWithinTheBounds) {
  const std::string file = "paper_mission" + std::to_string(GetParam()) + ".json";
  const std::string dir = TestDir("paper_mission" + std::to_string(GetParam()));
  const int domain = TestDomain(1);
  Server server(dir, domain);
  Agents agents(dir, domain);
  const std::vector<int> ids = core::ParseMissionText(ReadText(Src("missions/" + file))).AgentIds();
  for (int id : ids) agents.Start(id);
  ASSERT_TRUE(WaitAgentsAlive(server, ids, 30.0)) << "agents not alive; see " << dir;
  auto c = server.Client();

  {
    // A whole-machine stall on this shared 2-core VM can make followers declare a live
    // leader lost (docs/agents.md "Known limits"), or hold their estimate for a while (a
    // leader-deadline miss). A flight whose agents report a leader loss, whose samples did
    // not arrive, or whose follower out of bounds reports deadline misses in it, is flown
    // again, at most twice; the bounds must hold on one flight, and a miss without a reported
    // stall fails at once.
    std::string id;
    json m;
    for (int attempt = 1;; ++attempt) {
      const std::uint64_t losses_before = LeaderLosses(server);
      const std::map<int, std::uint64_t> misses_before = DeadlineMisses(server);
      const Reply r = PostJson(*c, "/api/v1/missions", ReadText(Src("missions/" + file)));
      ASSERT_EQ(r.status, 201) << r.text;
      id = r.body["id"];
      m = WaitMission(
          server, id, [](const json& j) { return j["status"] != "pending" && j["status"] != "running"; }, 120.0);
      bool delivery_loss = false, stalled = false;
      SleepS(0.6);  // the agents' next announce (0.5 s) carries their counters at the end
      std::map<int, std::uint64_t> misses = DeadlineMisses(server);
      for (auto& [aid, n] : misses) n -= std::min(n, misses_before.count(aid) ? misses_before.at(aid) : 0);
      const std::vector<std::string> missed = CheckBounds(m, file, &delivery_loss, misses, &stalled);
      if (missed.empty()) break;
      const std::uint64_t losses = LeaderLosses(server) - losses_before;
      if ((losses == 0 && !delivery_loss && !stalled) || attempt == 3) {
        for (const auto& x : missed)
          ADD_FAILURE() << x << " (attempt " << attempt << ", leader losses " << losses << ")";
        break;
      }
      std::printf("%s: bounds missed on a stalled flight (%llu leader losses reported%s%s); flying it again\n",
                  file.c_str(), static_cast<unsigned long long>(losses), delivery_loss ? ", samples lost" : "",
                  stalled ? ", the follower out of bounds held on leader-deadline misses" : "");
    }
    ASSERT_EQ(m["status"], "completed");
    EXPECT_EQ(m["metrics_final"], true);
    const core::Mission mission = core::ParseMissionText(m["mission"].dump());

    // The flight log: every agent's samples, readable by the codec swarm_sim uses.
    auto lc = server.Client(60.0);
    const Reply log = Get(*lc, "/api/v1/missions/" + id + "/log");
    ASSERT_EQ(log.status, 200);
    const std::string log_path = dir + "/" + id + ".swarmlog";
    { std::ofstream(log_path, std::ios::binary) << log.text; }
    flightlog::Reader reader(log_path);
    const flightlog::Header& h = reader.ReadHeader();
    EXPECT_EQ(h.agent_ids, mission.AgentIds());
    EXPECT_EQ(core::ParseMissionText(h.mission_json), mission);
    EXPECT_EQ(h.producer.rfind("swarm_server", 0), 0u) << h.producer;
    std::map<int, int> per_agent;
    std::set<std::string> statuses;
    flightlog::Record rec;
    while (reader.Next(rec)) {
      if (rec.kind == flightlog::Record::Kind::kState) {
        ++per_agent[rec.state.sample.agent_id];
        EXPECT_TRUE(rec.state.true_error_m.has_value());
      } else if (rec.event.kind == "mission_status") {
        statuses.insert(json::parse(rec.event.detail_json)["status"].get<std::string>());
      }
    }
    EXPECT_FALSE(reader.truncated());
    for (const int aid : mission.AgentIds()) EXPECT_GE(per_agent[aid], 2400) << "agent " << aid;
    EXPECT_TRUE(statuses.count("running") && statuses.count("completed"));

    // CSV export: flightlog's CSV of agent samples (the simulator's columns), a row per
    // recorded sample.
    const Reply csv = Get(*lc, "/api/v1/missions/" + id + "/log?format=csv");
    ASSERT_EQ(csv.status, 200);
    std::istringstream lines(csv.text);
    std::string header;
    std::getline(lines, header);
    EXPECT_EQ(header, flightlog::CsvHeader());
    std::map<int, int> csv_rows;
    std::string line;
    while (std::getline(lines, line)) {
      const auto a = line.find(','), b = line.find(',', a + 1);
      ++csv_rows[std::stoi(line.substr(a + 1, b - a - 1))];
    }
    EXPECT_EQ(csv_rows, per_agent);

    // MCAP export, read by readers we did not write (tests/mcap/check_mcap.mjs: @mcap/core,
    // protobufjs, @foxglove/schemas) and compared with the CSV export: every sample of every
    // agent, its time (the mission's start + t_s) and its values.
    const Reply mcap = Get(*lc, "/api/v1/missions/" + id + "/log?format=mcap");
    ASSERT_EQ(mcap.status, 200);
    EXPECT_EQ(mcap.text.substr(0, 8), std::string(flightlog::mcap::kMagic));
    const auto reply_header = [&](const char* name) {
      const auto it = mcap.headers.find(name);
      return it == mcap.headers.end() ? std::string("<none>") : it->second;
    };
    EXPECT_EQ(reply_header("Content-Type"), "application/x-mcap");
    EXPECT_EQ(reply_header("Content-Disposition"), "attachment; filename=\"" + id + ".mcap\"");
    EXPECT_EQ(reply_header("X-Swarm-Log-Truncated"), "false");
#ifdef SWARM_NODE_FOR_MCAP
    const std::string mcap_path = dir + "/" + id + ".mcap", csv_path = dir + "/" + id + ".csv";
    { std::ofstream(mcap_path, std::ios::binary) << mcap.text; }
    { std::ofstream(csv_path, std::ios::binary) << csv.text; }
    const std::string check = std::string(SWARM_NODE_FOR_MCAP) + " " + SWARM_SOURCE_DIR +
                              "/tests/mcap/check_mcap.mjs --web " + SWARM_SOURCE_DIR + "/web --mcap " + mcap_path +
                              " --csv " + csv_path;
    EXPECT_EQ(std::system(check.c_str()), 0) << check;
#endif

    // Replay through the same SSE endpoint, as fast as possible: every batch, in order, with
    // every agent.
    std::uint64_t last = 0;
    bool in_order = true, ended = false;
    std::set<int> seen;
    ReadSse(
        server, "/api/v1/missions/" + id + "/telemetry?speed=0",
        [&](const SseEvent& e) {
          if (e.event == "telemetry") {
            const std::uint64_t k = std::stoull(e.id);
            in_order = in_order && k == last + 1;
            last = k;
            const json d = json::parse(e.data);
            for (const auto& a : d["agents"]) seen.insert(a["id"].get<int>());
          }
          if (e.event == "end") {
            ended = true;
            return false;
          }
          return true;
        },
        60.0);
    EXPECT_TRUE(ended);
    EXPECT_TRUE(in_order);
    EXPECT_GE(last, 750u);  // 30 s at 25 Hz
    EXPECT_EQ(seen.size(), mission.AgentIds().size());
  }
  const Reply metrics = Get(*c, "/metrics");
  EXPECT_EQ(metrics.text.find("swarm_missions{status=\"completed\"} 0"), std::string::npos);
}

INSTANTIATE_TEST_SUITE_P(Paper, ServerMissions, ::testing::Values(1, 2, 3),
                         [](const ::testing::TestParamInfo<int>& i) { return "Mission" + std::to_string(i.param); });

}  // namespace
}  // namespace swarm::servertest
