#include "ros2_publisher.hpp"

#include <cmath>
#include <string>

namespace swarm::agent {

namespace r2 = dds::ros2;

struct Ros2Publisher::Agent {
  Agent(dds::Participant& p, int id)
      : pose(p, r2::PoseTopic(id), r2::kProfileRos2StateWriter, r2::StateWriterQos()),
        odom(p, r2::OdomTopic(id), r2::kProfileRos2StateWriter, r2::StateWriterQos()) {}
  dds::Writer<r2::msg::PoseStamped> pose;
  dds::Writer<r2::msg::Odometry> odom;
  std::int64_t last_tick = -1;  ///< the ROS 2 period (of mission time) last published
};

Ros2Publisher::Ros2Publisher(dds::Participant& p, const std::vector<int>& agent_ids, double rate_hz)
    : period_s_(1.0 / rate_hz), tf_has_(agent_ids.size(), 0) {
  for (int id : agent_ids) agents_.push_back(std::make_unique<Agent>(p, id));
  tf_writer_ = std::make_unique<dds::Writer<r2::msg::TFMessage>>(p, std::string(r2::kTfTopic), r2::kProfileRos2TfWriter,
                                                                 r2::TfWriterQos());
  tf_.transforms().resize(agent_ids.size());
}

Ros2Publisher::~Ros2Publisher() = default;

void Ros2Publisher::OnState(std::size_t slot, const core::AgentSample& s, std::int64_t stamp_ns) {
  Agent& a = *agents_.at(slot);
  // Due once per ROS 2 period of mission time (a small tolerance: t_s is a multiple of the
  // publish period, written in decimal steps).
  const auto tick = static_cast<std::int64_t>(std::floor(s.t_s / period_s_ + 1e-6));
  if (tick == a.last_tick) return;
  a.last_tick = tick;
  r2::msg::PoseStamped pose = r2::ToPoseStamped(s, stamp_ns);
  r2::msg::Odometry odom = r2::ToOdometry(s, stamp_ns);
  if (!a.pose.Write(pose)) ++failed_;
  if (!a.odom.Write(odom)) ++failed_;
  ++poses_;
  tf_.transforms()[slot] = r2::ToTransform(s, stamp_ns);
  tf_has_[slot] = 1;
  if (stamp_ns < next_tf_stamp_ns_) return;
  const auto period_ns = static_cast<std::int64_t>(std::llround(period_s_ * 1e9));
  next_tf_stamp_ns_ = stamp_ns + period_ns * 9 / 10;  // the next period's first sample writes it
  r2::msg::TFMessage out;
  out.transforms().reserve(tf_.transforms().size());
  for (std::size_t i = 0; i < tf_has_.size(); ++i) {
    if (tf_has_[i] != 0) out.transforms().push_back(tf_.transforms()[i]);
  }
  if (!tf_writer_->Write(out)) ++failed_;
  ++tf_written_;
}

Ros2Publisher::Stats Ros2Publisher::stats() const { return {poses_.load(), tf_written_.load(), failed_.load()}; }

}  // namespace swarm::agent
