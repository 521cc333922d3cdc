// ROS 2 topics from a real agent host (--ros2, docs/ros2.md), read by a Fast DDS participant of
// the test with the ROS 2 types: every hosted agent's pose matches its own record of the same
// mission time within 1 mm, on the issuer's clock (mission time 0 + mission time), at the
// ROS 2 rate; odometry's twist is the body-frame velocity; tf carries every hosted agent.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <set>

#include "agent_harness.hpp"
#include "swarm/core/plant.hpp"
#include "swarm/dds/ros2.hpp"

namespace swarm::test {
namespace {

namespace r2 = dds::ros2;

dds::ReaderQos Ros2ReaderQos() {
  dds::ReaderQos q = eprosima::fastdds::dds::DATAREADER_QOS_DEFAULT;
  q.reliability().kind = eprosima::fastdds::dds::RELIABLE_RELIABILITY_QOS;
  q.durability().kind = eprosima::fastdds::dds::VOLATILE_DURABILITY_QOS;
  q.history().kind = eprosima::fastdds::dds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = 100;
  return q;
}

std::int64_t StampNs(const builtin_interfaces::msg::dds_::Time_& t) {
  return static_cast<std::int64_t>(t.sec()) * 1'000'000'000 + t.nanosec();
}

TEST(AgentRos2, PoseOdomAndTfOfEveryHostedAgentMatchTheirRecords) {
  const int domain = 78;
  Swarm swarm(domain, TestDir("ros2_topics"));
  Watcher watch(domain);
  const std::string file = MissionVariant("missions/paper_mission3.json", swarm.dir(), "mission.json",
                                          {{"duration_s", "6"}, {"steady_from_s", "3"}});
  const core::Mission m = core::ParseMissionText(ReadText(file));
  const std::vector<int> ids = m.AgentIds();

  dds::ParticipantOptions po;
  po.domain_id = domain;
  po.name = "ros2_reader";
  dds::Participant p(po);
  std::mutex mu;
  std::map<int, std::vector<r2::msg::PoseStamped>> poses;
  std::map<int, std::vector<r2::msg::Odometry>> odoms;
  std::vector<r2::msg::TFMessage> tfs;
  std::vector<std::unique_ptr<dds::Reader<r2::msg::PoseStamped>>> pose_readers;
  std::vector<std::unique_ptr<dds::Reader<r2::msg::Odometry>>> odom_readers;
  for (int id : ids) {
    pose_readers.push_back(std::make_unique<dds::Reader<r2::msg::PoseStamped>>(
        p, r2::PoseTopic(id), "", Ros2ReaderQos(),
        [&, id](const r2::msg::PoseStamped& s, const eprosima::fastdds::dds::SampleInfo& info) {
          if (!info.valid_data) return;
          std::lock_guard<std::mutex> lock(mu);
          poses[id].push_back(s);
        }));
    odom_readers.push_back(std::make_unique<dds::Reader<r2::msg::Odometry>>(
        p, r2::OdomTopic(id), "", Ros2ReaderQos(),
        [&, id](const r2::msg::Odometry& s, const eprosima::fastdds::dds::SampleInfo& info) {
          if (!info.valid_data) return;
          std::lock_guard<std::mutex> lock(mu);
          odoms[id].push_back(s);
        }));
  }
  dds::Reader<r2::msg::TFMessage> tf_reader(
      p, std::string(r2::kTfTopic), "", Ros2ReaderQos(),
      [&](const r2::msg::TFMessage& s, const eprosima::fastdds::dds::SampleInfo& info) {
        if (!info.valid_data) return;
        std::lock_guard<std::mutex> lock(mu);
        tfs.push_back(s);
      });

  swarm.StartHost(ids, {"--ros2"});
  ASSERT_TRUE(watch.WaitFor([&](const auto& a) { return a.size() >= ids.size(); }, 30)) << "agents did not announce";
  const auto mid = swarm.StartMission(file, 2);
  ASSERT_TRUE(watch.WaitMissionTime(ids, m.duration_s + 0.3, 40, mid)) << "the mission did not finish";
  swarm.StopAll(5.0);

  std::lock_guard<std::mutex> lock(mu);
  std::int64_t origin = 0;  // mission time 0 on the issuer's clock, as the first pose gives it
  for (int id : ids) {
    SCOPED_TRACE("agent " + std::to_string(id));
    std::map<long, agent::RecordRow> by_ms;  // the mission's rows by mission time [ms]
    for (const auto& r : agent::ReadRecord(swarm.Record(id))) {
      if (r.mission_id == mid) by_ms[std::lround(r.s.t_s * 1e3)] = r;
    }
    ASSERT_FALSE(by_ms.empty());
    const auto& ps = poses[id];
    // 50 Hz over the mission's 6 s (and the hover before it, on the host's own clock).
    std::size_t in_mission = 0, matched = 0;
    double worst_m = 0.0;
    for (const auto& s : ps) {
      EXPECT_EQ(s.header().frame_id(), "world");
      const auto& q = s.pose().orientation();
      EXPECT_NEAR(std::sqrt(q.x() * q.x() + q.y() * q.y() + q.z() * q.z() + q.w() * q.w()), 1.0, 1e-12);
      if (origin == 0) {
        // The row of the same position: its mission time places mission time 0.
        for (const auto& [ms, r] : by_ms) {
          const auto& x = s.pose().position();
          if ((r.s.p_W - core::Vec3(x.x(), x.y(), x.z())).norm() < 1e-12 && r.s.t_s > 0.0) {
            origin = StampNs(s.header().stamp()) - std::llround(r.s.t_s * 1e9);
            break;
          }
        }
        if (origin == 0) continue;
      }
      const double t_s = static_cast<double>(StampNs(s.header().stamp()) - origin) * 1e-9;
      if (t_s < 0.0 || t_s > m.duration_s) continue;
      ++in_mission;
      const auto it = by_ms.find(std::lround(t_s * 1e3));
      if (it == by_ms.end()) continue;
      ++matched;
      const auto& x = s.pose().position();
      worst_m = std::max(worst_m, (it->second.s.p_W - core::Vec3(x.x(), x.y(), x.z())).norm());
      const r2::msg::Quaternion want = r2::QuaternionOf(it->second.s.euler_rad);
      EXPECT_NEAR(q.w(), want.w(), 1e-12);
      EXPECT_NEAR(q.z(), want.z(), 1e-12);
    }
    std::printf("agent %d: %zu poses, %zu in the mission, %zu matched a record of the same time, worst %.2e m\n", id,
                ps.size(), in_mission, matched, worst_m);
    ASSERT_NE(origin, 0) << "no pose matched a recorded sample";
    EXPECT_NEAR(static_cast<double>(in_mission), 50.0 * m.duration_s, 5.0);
    EXPECT_EQ(matched, in_mission) << "poses whose stamp is no recorded sample's mission time";
    EXPECT_LT(worst_m, 1e-3);
    // Odometry: twist in the child frame.
    ASSERT_FALSE(odoms[id].empty());
    std::size_t checked = 0;
    for (const auto& o : odoms[id]) {
      EXPECT_EQ(o.child_frame_id(), r2::AgentFrame(id));
      const double t_s = static_cast<double>(StampNs(o.header().stamp()) - origin) * 1e-9;
      const auto it = by_ms.find(std::lround(t_s * 1e3));
      if (t_s < 0.0 || it == by_ms.end()) continue;
      const auto& l = o.twist().twist().linear();
      const core::Vec3 v_W = core::RotationZYX(it->second.s.euler_rad) * core::Vec3(l.x(), l.y(), l.z());
      EXPECT_LT((v_W - it->second.s.v_W).norm(), 1e-6);
      ++checked;
    }
    EXPECT_GT(checked, 0u);
  }
  // tf: one message per ROS 2 period with every hosted agent, world -> agent_<id>.
  ASSERT_FALSE(tfs.empty());
  std::size_t full = 0;
  for (const auto& t : tfs) {
    std::set<std::string> children;
    for (const auto& x : t.transforms()) {
      EXPECT_EQ(x.header().frame_id(), "world");
      children.insert(x.child_frame_id());
    }
    if (children.size() == ids.size()) ++full;
  }
  std::printf("tf: %zu messages, %zu with all %zu agents\n", tfs.size(), full, ids.size());
  EXPECT_GE(full, static_cast<std::size_t>(40.0 * m.duration_s));
}

}  // namespace
}  // namespace swarm::test
