// A host's ROS 2 topics (docs/ros2.md): each hosted agent's pose and odometry and the host's
// tf, written on the publisher thread from the state samples it writes anyway, so the control
// loop never waits on them. Every sample of an agent due at the ROS 2 rate (on mission time)
// becomes one PoseStamped and one Odometry; the tf message carries the newest transform of
// every hosted agent, written once per ROS 2 period.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <vector>

#include "swarm/dds/participant.hpp"
#include "swarm/dds/ros2.hpp"

namespace swarm::agent {

class Ros2Publisher {
 public:
  /// The writers of `agent_ids` (slot i is agent_ids[i]) and the tf writer; throws DdsError.
  Ros2Publisher(dds::Participant& p, const std::vector<int>& agent_ids, double rate_hz);
  ~Ros2Publisher();
  Ros2Publisher(const Ros2Publisher&) = delete;
  Ros2Publisher& operator=(const Ros2Publisher&) = delete;

  /// Publisher thread: the state sample of slot `slot` was written; `stamp_ns` is its time on
  /// the mission issuer's clock. Writes pose and odom if the sample is due, and tf if its
  /// period is over.
  void OnState(std::size_t slot, const core::AgentSample& s, std::int64_t stamp_ns);

  struct Stats {
    std::uint64_t poses = 0;   ///< PoseStamped (= Odometry) written
    std::uint64_t tf = 0;      ///< TFMessages written
    std::uint64_t failed = 0;  ///< writes Fast DDS refused
  };
  [[nodiscard]] Stats stats() const;

 private:
  struct Agent;
  double period_s_;
  std::vector<std::unique_ptr<Agent>> agents_;
  std::unique_ptr<dds::Writer<dds::ros2::msg::TFMessage>> tf_writer_;
  dds::ros2::msg::TFMessage tf_;
  std::vector<char> tf_has_;  ///< slot has a transform in tf_
  std::int64_t next_tf_stamp_ns_ = 0;
  std::atomic<std::uint64_t> poses_{0}, tf_written_{0}, failed_{0};
};

}  // namespace swarm::agent
