// Flight-log replay as SSE batches (consecutive ids, windows in mission time, Last-Event-ID,
// truncated logs) and the recorder's resume after a crash.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "swarm/core/mission.hpp"
#include "swarm/flightlog/flightlog.hpp"
#include "swarm/server/recorder.hpp"
#include "swarm/server/replay.hpp"
#include "swarm/sim/outputs.hpp"
#include "swarm/sim/simulation.hpp"

namespace swarm::server {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

fs::path Dir(const std::string& name) {
  const fs::path d = fs::path(SWARM_BINARY_DIR) / "test-server-runs" / "replay" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

sim::SimResult ShortFlight(double duration_s) {
  const core::Mission m = core::ParseMissionText(
      R"({"version":1,"name":"replay","duration_s":)" + std::to_string(duration_s) +
      R"(,"trajectory":{"type":"circle","radius_m":1},"formation":{"preset":"triangle","count":2}})");
  return sim::Simulation(m, sim::SimOptions{}).Run();
}

struct Parsed {
  std::uint64_t id;
  json data;
  double t;
};

std::vector<Parsed> ReplayAll(const fs::path& log, std::uint64_t after = 0, bool* truncated = nullptr) {
  ReplayOptions o;
  o.after_id = after;
  o.mission_id = "m-000001";
  LogReplayer r(log, o);
  std::vector<Parsed> out;
  SseEvent e;
  double t = 0.0;
  while (r.Next(e, t)) {
    if (e.id == 0) continue;
    const std::string& text = *e.text;
    const auto d = text.find("data: ");
    out.push_back({e.id, json::parse(text.substr(d + 6)), t});
  }
  if (truncated != nullptr) *truncated = r.truncated();
  return out;
}

TEST(Replay, BatchesAreConsecutiveWindowsOfMissionTime) {
  const fs::path dir = Dir("windows");
  const sim::SimResult res = ShortFlight(4.0);
  sim::WriteFlightLogFile(res.recording, dir / "m.swarmlog", "test");
  const auto batches = ReplayAll(dir / "m.swarmlog");
  ASSERT_GE(batches.size(), 100u);  // 4 s at 25 Hz
  EXPECT_LE(batches.size(), 101u);
  for (std::size_t i = 0; i < batches.size(); ++i) {
    const Parsed& b = batches[i];
    EXPECT_EQ(b.id, i + 1);
    EXPECT_EQ(b.data["seq"], b.id);
    EXPECT_EQ(b.data["mission_id"], "m-000001");
    EXPECT_NEAR(b.data["t_s"].get<double>(), 0.04 * static_cast<double>(b.id), 1e-9);
    ASSERT_EQ(b.data["agents"].size(), 3u) << "batch " << b.id;
    EXPECT_EQ(b.data["agents"][0]["role"], "leader");
    for (const auto& a : b.data["agents"]) {
      EXPECT_LE(a["t_s"].get<double>(), b.data["t_s"].get<double>() + 1e-9);
      EXPECT_GT(a["t_s"].get<double>(), b.data["t_s"].get<double>() - 0.0400001);
      for (const char* k : {"p_m", "v_m_s", "euler_rad", "u", "p_ref_m", "surfaces"}) EXPECT_TRUE(a[k].is_array()) << k;
      EXPECT_TRUE(a["error_m"].is_number());
      EXPECT_TRUE(a["rotor_saturated"].is_boolean());
    }
  }
  const auto resumed = ReplayAll(dir / "m.swarmlog", 60);
  ASSERT_FALSE(resumed.empty());
  EXPECT_EQ(resumed.front().id, 61u);
  EXPECT_EQ(resumed.size(), batches.size() - 60);
  json a = resumed.front().data, b = batches[60].data;
  a.erase("built_ns");
  b.erase("built_ns");
  EXPECT_EQ(a, b);
}

TEST(Replay, ATruncatedLogEndsCleanly) {
  const fs::path dir = Dir("truncated");
  const sim::SimResult res = ShortFlight(2.0);
  sim::WriteFlightLogFile(res.recording, dir / "m.swarmlog", "test");
  const auto size = fs::file_size(dir / "m.swarmlog");
  fs::resize_file(dir / "m.swarmlog", size / 2 + 3);  // mid-message, as a crash leaves it
  bool truncated = false;
  const auto batches = ReplayAll(dir / "m.swarmlog", 0, &truncated);
  EXPECT_TRUE(truncated);
  EXPECT_GE(batches.size(), 15u);
  EXPECT_LE(batches.size(), 35u);
}

TEST(Recorder, ResumeKeepsEveryCompleteRecordAndAppends) {
  const fs::path dir = Dir("resume");
  const fs::path log = dir / "m.swarmlog";
  const sim::SimResult res = ShortFlight(1.0);
  flightlog::Header h;
  h.mission_json = core::ToJson(res.recording.mission).dump();
  h.dt_s = 0.001;
  h.log_period_s = 0.01;
  h.agent_ids = res.recording.agent_ids;
  h.producer = "test";
  std::size_t half = res.recording.records.size() / 2;
  {
    MissionRecorder rec(log, h, 0.5);
    for (std::size_t i = 0; i < half; ++i) rec.Write(res.recording.records[i].s, res.recording.records[i].true_error_m);
    rec.Event(0.5, "mission_status", R"({"status":"running"})");
    rec.Flush();
  }
  // A crash mid-write: a few bytes of a next message.
  {
    std::ofstream out(log, std::ios::binary | std::ios::app);
    out.write("\x85\x03\x0a\x04", 4);
  }
  std::size_t visited = 0;
  auto rec = MissionRecorder::Resume(log, h, [&](const flightlog::Record&) { ++visited; });
  EXPECT_EQ(visited, half + 1);
  for (std::size_t i = half; i < res.recording.records.size(); ++i) {
    rec->Write(res.recording.records[i].s, res.recording.records[i].true_error_m);
  }
  rec->Close();
  EXPECT_TRUE(rec->error().empty());
  flightlog::Reader r(log);
  EXPECT_EQ(r.ReadHeader().producer, "test");
  std::size_t states = 0, events = 0;
  flightlog::Record x;
  while (r.Next(x)) (x.kind == flightlog::Record::Kind::kState ? states : events)++;
  EXPECT_FALSE(r.truncated());
  EXPECT_EQ(states, res.recording.records.size());
  EXPECT_EQ(events, 1u);
  EXPECT_FALSE(fs::exists(dir / "m.swarmlog.tmp"));
}

TEST(Recorder, ResumeOfAMissingLogStartsANewOne) {
  const fs::path dir = Dir("missing");
  flightlog::Header h;
  h.mission_json = "{}";
  h.producer = "test";
  auto rec = MissionRecorder::Resume(dir / "none.swarmlog", h, {});
  rec->Event(0.0, "x", "");
  rec->Close();
  flightlog::Reader r(dir / "none.swarmlog");
  EXPECT_EQ(r.ReadHeader().producer, "test");
}

}  // namespace
}  // namespace swarm::server
