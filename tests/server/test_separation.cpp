// The server's separation monitor over real DDS (docs/server.md "Separation"): a real
// swarm_server on a free loopback port and three fake agents written from this test on their
// swarm/agent/<id>/state topics (and swarm/announce), at 100 Hz, with positions chosen so
// that agents 1 and 2 come within the mission's 0.5 m twice: before and after the leader
// (agent 0) falls silent and agent 1 takes over as leader. Checked: the `separation` SSE
// events of the mission's stream and of the live stream (one per approach, then `cleared`), a
// late subscriber told of the pair too close now, /metrics during and after, the mission's
// `metrics.separation` and per agent `min_separation_m`, and the events of its replay.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "swarm/dds/convert.hpp"
#include "swarm/dds/endpoint.hpp"
#include "swarm/dds/qos.hpp"
// The harness last (httplib.h; server_harness.hpp).
#include "server_harness.hpp"
#include "sse_events.hpp"

namespace swarm::servertest {
namespace {

constexpr double kDuration_s = 8.0;
constexpr double kLeaderSilentAt_s = 4.5;  // agent 0 stops publishing; agent 1 leads

/// The gap between agents 1 and 2 (along y): 2 m, down to 0.3 m over [2, 3] s, held to 4 s,
/// back to 2 m at 5 s; then down to 0.4 m over [5.5, 6] s, held to 6.5 s, back at 7 s.
double Gap(double t) {
  const auto ramp = [](double x, double t0, double t1, double a, double b) {
    return a + (b - a) * std::clamp((x - t0) / (t1 - t0), 0.0, 1.0);
  };
  if (t < 3.0) return ramp(t, 2.0, 3.0, 2.0, 0.3);
  if (t < 4.0) return 0.3;
  if (t < 5.5) return ramp(t, 4.0, 5.0, 0.3, 2.0);
  if (t < 6.0) return ramp(t, 5.5, 6.0, 2.0, 0.4);
  if (t < 6.5) return 0.4;
  return ramp(t, 6.5, 7.0, 0.4, 2.0);
}

core::Vec3 PositionOf(int id, double t) {
  if (id == 0) return {0.0, 0.0, 1.0};
  if (id == 1) return {3.0, 0.0, 1.0};
  return {3.0, Gap(t), 1.0};
}

/// Agents 0-2 from this process: announces at 5 Hz, the mission read from swarm/mission, and
/// once it started their state samples at 100 Hz (mission time from the mission's start).
class FakeSwarm {
 public:
  explicit FakeSwarm(int domain) {
    dds::ParticipantOptions po;
    po.domain_id = domain;
    po.name = "fake_swarm";
    p_ = std::make_unique<dds::Participant>(po);
    announce_ = std::make_unique<dds::Writer<idl::AgentAnnounce>>(*p_, std::string(dds::kAnnounceTopic), "",
                                                                  dds::AnnounceWriterQos());
    mission_ = std::make_unique<dds::Reader<idl::MissionSpec>>(
        *p_, std::string(dds::kMissionTopic), "", dds::MissionReaderQos(),
        [this](const idl::MissionSpec& m, const eprosima::fastdds::dds::SampleInfo& info) {
          if (!info.valid_data) return;
          const dds::MissionMessage msg = dds::FromIdl(m);
          std::lock_guard<std::mutex> lock(mu_);
          mission_id_ = msg.mission_id;
          start_ns_ = msg.start_time_ns;
        });
    for (int id = 0; id < 3; ++id) {
      states_.push_back(std::make_unique<dds::Writer<idl::AgentState>>(
          *p_, dds::StateTopic(id), "", dds::StateWriterQos(dds::Mode::kRealtime, dds::StateTiming{})));
    }
    thread_ = std::thread([this] { Run(); });
  }
  ~FakeSwarm() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
    states_.clear();
    mission_.reset();
    announce_.reset();
    p_.reset();
  }
  FakeSwarm(const FakeSwarm&) = delete;
  FakeSwarm& operator=(const FakeSwarm&) = delete;

 private:
  // Samples on a fixed 10 ms grid of mission time, each at its time or, after a late wake on a
  // loaded machine, in a burst: the server sees every period whatever the scheduling.
  void Run() {
    std::int64_t next_announce = 0;
    std::int64_t k = 0;  // the next sample's index: t = k * 10 ms
    while (!stop_.load()) {
      std::uint64_t mid = 0;
      std::int64_t start = 0;
      {
        std::lock_guard<std::mutex> lock(mu_);
        mid = mission_id_;
        start = start_ns_;
      }
      const std::int64_t now = RealNs();
      const double t_now = mid != 0 ? static_cast<double>(now - start) * 1e-9 : -1.0;
      const bool flying = mid != 0 && t_now >= 0.0 && t_now < kDuration_s;
      if (now >= next_announce) {
        for (int id = 0; id < 3; ++id) {
          dds::AgentHealth h;
          h.agent_id = id;
          h.pid = getpid();
          h.version = "fake";
          h.mission_id = mid;
          h.status = flying ? core::AgentStatus::kFlying : core::AgentStatus::kIdle;
          h.stamp_ns = now;
          idl::AgentAnnounce msg = dds::ToIdl(h);
          announce_->Write(msg);
        }
        next_announce = now + 200'000'000;
      }
      for (; mid != 0 && start + k * 10'000'000 <= now; ++k) {
        const double t = static_cast<double>(k) * 0.01;
        if (t >= kDuration_s) break;
        for (int id = 0; id < 3; ++id) {
          if (id == 0 && t >= kLeaderSilentAt_s) continue;
          const bool promoted = t >= kLeaderSilentAt_s;
          core::AgentSample s;
          s.agent_id = static_cast<std::uint16_t>(id);
          s.seq = static_cast<std::uint32_t>(k + 1);
          s.t_s = t;
          s.role = id == 0 || (id == 1 && promoted) ? core::AgentRole::kLeader : core::AgentRole::kFollower;
          s.status = core::AgentStatus::kFlying;
          s.leader_id = s.role == core::AgentRole::kLeader ? -1 : (promoted ? 1 : 0);
          s.p_W = PositionOf(id, t);
          s.p_ref_W = s.p_W;
          s.u = core::Vec4(9.81 * 0.65, 0.0, 0.0, 0.0);
          idl::AgentState msg = dds::ToIdl(s, mid, now);
          states_[static_cast<std::size_t>(id)]->Write(msg);
        }
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }

  std::unique_ptr<dds::Participant> p_;
  std::unique_ptr<dds::Writer<idl::AgentAnnounce>> announce_;
  std::unique_ptr<dds::Reader<idl::MissionSpec>> mission_;
  std::vector<std::unique_ptr<dds::Writer<idl::AgentState>>> states_;
  std::mutex mu_;
  std::uint64_t mission_id_ = 0;
  std::int64_t start_ns_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

std::string MissionJson() {
  json m = {{"version", 1},
            {"name", "separation-test"},
            {"duration_s", kDuration_s},
            {"steady_from_s", 4.0},
            {"leader", {{"id", 0}, {"start_m", {0.0, 0.0, 1.0}}}},
            {"trajectory", {{"type", "hover"}, {"center_m", {0.0, 0.0, 1.0}}}},
            {"formation",
             {{"slots",
               {{{"id", 1}, {"distance_m", 3.0}, {"angle_rad", 0.0}},
                {{"id", 2}, {"distance_m", 3.0}, {"angle_rad", 1.0}}}}}},
            {"on_leader_loss", "promote"},
            {"safety", {{"min_separation_m", 0.5}}}};
  return m.dump();
}

void ExpectEpisode(const json& start, const json& cleared, const std::string& id, double d_min, double t_from,
                   double t_to) {
  EXPECT_EQ(start["mission_id"], id);
  EXPECT_EQ(start["a"], 1);
  EXPECT_EQ(start["b"], 2);
  EXPECT_EQ(start["limit_m"], 0.5);
  EXPECT_FALSE(start.contains("cleared")) << start.dump();
  EXPECT_LT(start["distance_m"].get<double>(), 0.5);
  EXPECT_GE(start["distance_m"].get<double>(), d_min - 1e-9);
  EXPECT_NEAR(start["t_s"].get<double>(), t_from, 0.05) << start.dump();
  EXPECT_EQ(cleared["a"], 1);
  EXPECT_EQ(cleared["b"], 2);
  EXPECT_EQ(cleared["cleared"], true);
  EXPECT_GE(cleared["distance_m"].get<double>(), 0.51);
  EXPECT_LT(cleared["distance_m"].get<double>(), 0.6);
  EXPECT_NEAR(cleared["t_s"].get<double>(), t_to, 0.05) << cleared.dump();
}

TEST(ServerSeparation, TwoAgentsCloserThanTheMinimumAreReportedOncePerApproach) {
  const int domain = TestDomain(0);
  const std::string dir = TestDir("separation");
  Server server(dir, domain, {"--start-delay-s", "1.5"});
  FakeSwarm swarm(domain);
  ASSERT_TRUE(WaitAgentsAlive(server, {0, 1, 2}, 30.0)) << server.log();
  auto c = server.Client();
  SseEventReader live(server, "/api/v1/telemetry", "separation", 60.0);
  const Reply sub = PostJson(*c, "/api/v1/missions", MissionJson());
  ASSERT_EQ(sub.status, 201) << sub.text;
  const std::string id = sub.body["id"];
  SseEventReader mine(server, "/api/v1/missions/" + id + "/telemetry", "separation", 60.0);

  // During the first approach (gap 0.3 m from 3 s to 4 s): the gauges, and a late subscriber.
  const json during = WaitMission(
      server, id, [](const json& m) { return m.value("mission_time_s", 0.0) >= 3.4; }, 30.0);
  ASSERT_EQ(during["status"], "running") << during.dump();
  const std::string prom = Get(*c, "/metrics").text;
  EXPECT_NEAR(Scrape(prom, "swarm_min_separation_m"), 0.3, 1e-6) << prom;
  EXPECT_EQ(Scrape(prom, "swarm_separation_pairs_below_min"), 1.0);
  EXPECT_EQ(Scrape(prom, "swarm_separation_violations_total"), 1.0);
  std::vector<SseEvent> first;
  ReadSse(
      server, "/api/v1/missions/" + id + "/telemetry",
      [&](const SseEvent& e) {
        if (!e.comment && !e.event.empty()) first.push_back(e);
        return first.size() < 2;
      },
      10.0);
  ASSERT_EQ(first.size(), 2u);
  EXPECT_EQ(first[0].event, "status");
  EXPECT_EQ(first[1].event, "separation");  // the pair too close now, before any batch
  const json late = json::parse(first[1].data);
  EXPECT_EQ(late["a"], 1);
  EXPECT_EQ(late["b"], 2);
  EXPECT_NEAR(late["distance_m"].get<double>(), 0.3, 1e-6);

  const json done = WaitMission(
      server, id, [](const json& m) { return m["status"] != "running" && m["status"] != "pending"; }, 40.0);
  ASSERT_EQ(done["status"], "completed") << done.dump();
  mine.Join();
  const std::vector<json> ev = mine.events();
  ASSERT_EQ(ev.size(), 4u) << json(ev).dump();
  // In below 0.5 m at 2 + 1.5/1.7 s, out at 0.51 m at 4 + 0.21/1.7 s; then 5.5 + 1.5/3.2 s
  // and 6.5 + 0.11/3.2 s (agent 1 now leading, agent 0 silent).
  ExpectEpisode(ev[0], ev[1], id, 0.3, 2.0 + 1.5 / 1.7, 4.0 + 0.21 / 1.7);
  ExpectEpisode(ev[2], ev[3], id, 0.4, 5.5 + 1.5 / 3.2, 6.5 + 0.11 / 3.2);
  // The live stream carries the same events.
  for (int k = 0; k < 100 && live.events().size() < 4; ++k) SleepS(0.1);
  live.Stop();
  live.Join();
  const std::vector<json> lev = live.events();
  ASSERT_EQ(lev.size(), 4u) << json(lev).dump();
  for (std::size_t k = 0; k < 4; ++k) EXPECT_EQ(lev[k], ev[k]);

  const json& sep = done["metrics"]["separation"];
  ASSERT_TRUE(sep.is_object()) << done["metrics"].dump();
  EXPECT_NEAR(sep["min_m"].get<double>(), 0.3, 1e-9);
  EXPECT_EQ(sep["pair"], json::array({1, 2}));
  EXPECT_NEAR(sep["t_s"].get<double>(), 3.0, 0.03);
  EXPECT_EQ(sep["threshold_m"], 0.5);
  // Below 0.5 m: (4 + 0.2/1.7) - (3 - 0.2/1.7) and (6.5 + 0.1/3.2) - (6 - 0.1/3.2) s.
  EXPECT_NEAR(sep["time_below_min_s"].get<double>(), (1.0 + 0.4 / 1.7) + (0.5 + 0.2 / 3.2), 0.05);
  for (const json& a : done["metrics"]["agents"]) {
    const int aid = a["id"];
    EXPECT_NEAR(a["min_separation_m"].get<double>(), aid == 0 ? 3.0 : 0.3, 1e-9) << a.dump();
  }
  // The finished mission's replay sends the same events again, from its flight log.
  std::vector<json> replayed;
  ReadSse(
      server, "/api/v1/missions/" + id + "/telemetry?speed=0",
      [&](const SseEvent& e) {
        if (e.event == "separation") replayed.push_back(json::parse(e.data));
        return e.event != "end";
      },
      30.0);
  EXPECT_EQ(json(replayed), json(ev));
  const std::string after = Get(*c, "/metrics").text;
  EXPECT_EQ(Scrape(after, "swarm_separation_violations_total"), 2.0);
  EXPECT_TRUE(std::isnan(Scrape(after, "swarm_min_separation_m")));  // no mission active
}

}  // namespace
}  // namespace swarm::servertest
