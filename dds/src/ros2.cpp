#include "swarm/dds/ros2.hpp"

#include <Eigen/Geometry>

#include "swarm/core/plant.hpp"

namespace swarm::dds::ros2 {

namespace fdds = eprosima::fastdds::dds;

namespace {

WriterQos Reliable(int depth) {
  WriterQos q = fdds::DATAWRITER_QOS_DEFAULT;
  q.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  q.reliability().max_blocking_time = eprosima::fastrtps::Duration_t(0, 100'000'000);
  q.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
  q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = depth;
  q.publish_mode().kind = fdds::ASYNCHRONOUS_PUBLISH_MODE;
  return q;
}

}  // namespace

WriterQos StateWriterQos() { return Reliable(1); }
WriterQos TfWriterQos() { return Reliable(100); }

std::string AgentFrame(int agent_id) { return "agent_" + std::to_string(agent_id); }
std::string PoseTopic(int agent_id) { return "rt/swarm/agent_" + std::to_string(agent_id) + "/pose"; }
std::string OdomTopic(int agent_id) { return "rt/swarm/agent_" + std::to_string(agent_id) + "/odom"; }

msg::Time TimeOf(std::int64_t stamp_ns) {
  constexpr std::int64_t kNs = 1'000'000'000;
  std::int64_t sec = stamp_ns / kNs;
  std::int64_t nsec = stamp_ns % kNs;
  if (nsec < 0) {
    nsec += kNs;
    --sec;
  }
  msg::Time t;
  t.sec(static_cast<std::int32_t>(sec));
  t.nanosec(static_cast<std::uint32_t>(nsec));
  return t;
}

msg::Quaternion QuaternionOf(const core::Vec3& euler_rad) {
  Eigen::Quaterniond q(core::RotationZYX(euler_rad));
  q.normalize();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  msg::Quaternion m;
  m.x(q.x());
  m.y(q.y());
  m.z(q.z());
  m.w(q.w());
  return m;
}

namespace {

std_msgs::msg::dds_::Header_ HeaderOf(std::int64_t stamp_ns) {
  std_msgs::msg::dds_::Header_ h;
  h.stamp(TimeOf(stamp_ns));
  h.frame_id(std::string(kWorldFrame));
  return h;
}

geometry_msgs::msg::dds_::Pose_ PoseOf(const core::AgentSample& s) {
  geometry_msgs::msg::dds_::Pose_ p;
  p.position().x(s.p_W.x());
  p.position().y(s.p_W.y());
  p.position().z(s.p_W.z());
  p.orientation(QuaternionOf(s.euler_rad));
  return p;
}

geometry_msgs::msg::dds_::Vector3_ Vector3Of(const core::Vec3& v) {
  geometry_msgs::msg::dds_::Vector3_ m;
  m.x(v.x());
  m.y(v.y());
  m.z(v.z());
  return m;
}

}  // namespace

msg::PoseStamped ToPoseStamped(const core::AgentSample& s, std::int64_t stamp_ns) {
  msg::PoseStamped m;
  m.header(HeaderOf(stamp_ns));
  m.pose(PoseOf(s));
  return m;
}

msg::Odometry ToOdometry(const core::AgentSample& s, std::int64_t stamp_ns) {
  msg::Odometry m;
  m.header(HeaderOf(stamp_ns));
  m.child_frame_id(AgentFrame(s.agent_id));
  m.pose().pose(PoseOf(s));
  const core::Vec3 v_B = core::RotationZYX(s.euler_rad).transpose() * s.v_W;
  m.twist().twist().linear(Vector3Of(v_B));
  m.twist().twist().angular(Vector3Of(s.omega_B_rad_s));
  return m;
}

msg::TransformStamped ToTransform(const core::AgentSample& s, std::int64_t stamp_ns) {
  msg::TransformStamped m;
  m.header(HeaderOf(stamp_ns));
  m.child_frame_id(AgentFrame(s.agent_id));
  m.transform().translation(Vector3Of(s.p_W));
  m.transform().rotation(QuaternionOf(s.euler_rad));
  return m;
}

}  // namespace swarm::dds::ros2
