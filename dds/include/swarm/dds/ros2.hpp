// The agents' states as ROS 2 messages (docs/ros2.md): topic names, frames and the
// conversions from core's sample. Free functions, tested against core's kinematics
// (tests/agent/test_ros2.cpp).
//
// Frames: core's inertial frame E (x, y horizontal, z up) is ROS's `world` (ENU, REP 103);
// an agent's body frame B (x front, y left, z up) is `agent_<id>` (FLU). No axis changes.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "swarm/core/agent_sample.hpp"
#include "swarm/dds/endpoint.hpp"
#include "swarm/dds/qos.hpp"
#include "swarm/ros2/ros2PubSubTypes.h"

namespace swarm::dds::ros2 {

namespace msg {
using Time = builtin_interfaces::msg::dds_::Time_;
using Quaternion = geometry_msgs::msg::dds_::Quaternion_;
using PoseStamped = geometry_msgs::msg::dds_::PoseStamped_;
using TransformStamped = geometry_msgs::msg::dds_::TransformStamped_;
using Odometry = nav_msgs::msg::dds_::Odometry_;
using TFMessage = tf2_msgs::msg::dds_::TFMessage_;
}  // namespace msg

inline constexpr std::string_view kWorldFrame = "world";
inline constexpr std::string_view kProfileRos2StateWriter = "ros2_state_writer";  ///< pose, odom
inline constexpr std::string_view kProfileRos2TfWriter = "ros2_tf_writer";
inline constexpr std::string_view kTfTopic = "rt/tf";

/// pose and odom: reliable (RViz2 subscribes reliable; a reliable writer also serves
/// best-effort sensor-data readers), keep-last 1, volatile, asynchronous.
WriterQos StateWriterQos();
/// tf: ROS 2's tf2_ros broadcaster's QoS: reliable, volatile, keep-last 100; asynchronous.
WriterQos TfWriterQos();

/// `agent_<id>`: the agent's body frame, child of `world`.
std::string AgentFrame(int agent_id);
/// `rt/swarm/agent_<id>/pose` (geometry_msgs/msg/PoseStamped).
std::string PoseTopic(int agent_id);
/// `rt/swarm/agent_<id>/odom` (nav_msgs/msg/Odometry).
std::string OdomTopic(int agent_id);

/// builtin_interfaces/Time of a CLOCK_REALTIME instant in ns (sec rounded down, so that
/// nanosec is in [0, 1e9)).
msg::Time TimeOf(std::int64_t stamp_ns);
/// The unit quaternion of the ZYX Euler angles (core's R = Rz(psi) Ry(theta) Rx(phi)), w >= 0.
msg::Quaternion QuaternionOf(const core::Vec3& euler_rad);

/// Pose of `s` in `world`, stamped `stamp_ns`.
msg::PoseStamped ToPoseStamped(const core::AgentSample& s, std::int64_t stamp_ns);
/// Odometry of `s`: pose in `world`, twist in the child frame `agent_<id>` as ROS expects
/// (linear: R^T v_W; angular: the body rates); covariances zero (not estimated).
msg::Odometry ToOdometry(const core::AgentSample& s, std::int64_t stamp_ns);
/// `world` -> `agent_<id>` for tf.
msg::TransformStamped ToTransform(const core::AgentSample& s, std::int64_t stamp_ns);

}  // namespace swarm::dds::ros2

namespace swarm::dds::detail {
template <>
struct PubSubOf<ros2::msg::PoseStamped> {
  using type = Checked<geometry_msgs::msg::dds_::PoseStamped_PubSubType>;
};
template <>
struct PubSubOf<ros2::msg::Odometry> {
  using type = Checked<nav_msgs::msg::dds_::Odometry_PubSubType>;
};
template <>
struct PubSubOf<ros2::msg::TFMessage> {
  using type = Checked<tf2_msgs::msg::dds_::TFMessage_PubSubType>;
};
}  // namespace swarm::dds::detail
