// The agents' states as ROS 2 messages (swarm/dds/ros2.hpp, docs/ros2.md): type names as ROS 2
// puts them on the wire, the CDR bytes of a PoseStamped laid out by hand from the XCDR1 rules,
// the stamp, the quaternion and the odometry's child-frame twist against core's rotation.
#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <vector>

#include "swarm/core/plant.hpp"
#include "swarm/dds/ros2.hpp"
#include "swarm/ros2/ros2PubSubTypes.h"

namespace swarm::dds::ros2 {
namespace {

core::AgentSample Sample() {
  core::AgentSample s;
  s.agent_id = 7;
  s.p_W = core::Vec3(1.5, -2.25, 3.0);
  s.v_W = core::Vec3(0.4, -0.3, 0.2);
  s.euler_rad = core::Vec3(0.1, -0.2, 2.5);
  s.omega_B_rad_s = core::Vec3(0.01, 0.02, -0.03);
  return s;
}

TEST(Ros2Messages, TypeNamesAreRos2s) {
  EXPECT_EQ(geometry_msgs::msg::dds_::PoseStamped_PubSubType().getName(),
            std::string("geometry_msgs::msg::dds_::PoseStamped_"));
  EXPECT_EQ(nav_msgs::msg::dds_::Odometry_PubSubType().getName(), std::string("nav_msgs::msg::dds_::Odometry_"));
  EXPECT_EQ(tf2_msgs::msg::dds_::TFMessage_PubSubType().getName(), std::string("tf2_msgs::msg::dds_::TFMessage_"));
  EXPECT_EQ(std_msgs::msg::dds_::String_PubSubType().getName(), std::string("std_msgs::msg::dds_::String_"));
  EXPECT_EQ(PoseTopic(3), "rt/swarm/agent_3/pose");
  EXPECT_EQ(OdomTopic(12), "rt/swarm/agent_12/odom");
  EXPECT_EQ(AgentFrame(0), "agent_0");
}

TEST(Ros2Messages, StampSplitsNanosecondsIntoSecAndNanosec) {
  const msg::Time t = TimeOf(1'766'000'000'123'456'789);
  EXPECT_EQ(t.sec(), 1'766'000'000);
  EXPECT_EQ(t.nanosec(), 123'456'789u);
  const msg::Time n = TimeOf(-1);  // before the epoch: nanosec stays in [0, 1e9)
  EXPECT_EQ(n.sec(), -1);
  EXPECT_EQ(n.nanosec(), 999'999'999u);
}

TEST(Ros2Messages, QuaternionRotatesAsCoresZyxRotation) {
  for (const core::Vec3& e :
       {core::Vec3(0, 0, 0), core::Vec3(0.1, -0.2, 2.5), core::Vec3(-0.5, 0.4, -3.1), core::Vec3(0.0, 0.0, 3.14159)}) {
    const msg::Quaternion q = QuaternionOf(e);
    const Eigen::Quaterniond eq(q.w(), q.x(), q.y(), q.z());
    EXPECT_NEAR(eq.norm(), 1.0, 1e-15);
    EXPECT_GE(q.w(), 0.0);
    const core::Vec3 v(0.3, -1.2, 0.7);
    EXPECT_LT((eq * v - core::RotationZYX(e) * v).norm(), 1e-14) << e.transpose();
  }
}

TEST(Ros2Messages, OdometryHasItsTwistInTheChildFrame) {
  const core::AgentSample s = Sample();
  const msg::Odometry o = ToOdometry(s, 5'000'000'001);
  EXPECT_EQ(o.header().frame_id(), "world");
  EXPECT_EQ(o.child_frame_id(), "agent_7");
  EXPECT_EQ(o.header().stamp().sec(), 5);
  EXPECT_EQ(o.header().stamp().nanosec(), 1u);
  EXPECT_EQ(o.pose().pose().position().x(), 1.5);
  const auto& l = o.twist().twist().linear();
  const core::Vec3 v_W = core::RotationZYX(s.euler_rad) * core::Vec3(l.x(), l.y(), l.z());
  EXPECT_LT((v_W - s.v_W).norm(), 1e-15);
  EXPECT_EQ(o.twist().twist().angular().z(), -0.03);
  for (double c : o.pose().covariance()) EXPECT_EQ(c, 0.0);
  const msg::TransformStamped tf = ToTransform(s, 5'000'000'001);
  EXPECT_EQ(tf.child_frame_id(), "agent_7");
  EXPECT_EQ(tf.transform().translation().y(), -2.25);
  EXPECT_EQ(tf.transform().rotation().w(), o.pose().pose().orientation().w());
}

// The bytes a ROS 2 subscriber decodes: XCDR1 little endian (encapsulation 0x0001), each
// primitive aligned to its size from the start of the payload after the encapsulation.
TEST(Ros2Messages, PoseStampedSerializesAsPlainCdr) {
  const msg::PoseStamped m = ToPoseStamped(Sample(), 2'000'000'500);
  geometry_msgs::msg::dds_::PoseStamped_PubSubType type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.m_typeSize);
  ASSERT_TRUE(type.serialize(const_cast<msg::PoseStamped*>(&m), &payload));
  std::vector<unsigned char> want = {0x00, 0x01, 0x00, 0x00};
  auto put = [&](const void* p, std::size_t n) {
    while ((want.size() - 4) % n != 0) want.push_back(0);  // alignment
    const auto* b = static_cast<const unsigned char*>(p);
    want.insert(want.end(), b, b + n);
  };
  const std::int32_t sec = 2;
  const std::uint32_t nsec = 500;
  const std::uint32_t len = 6;  // "world" and its NUL
  put(&sec, 4);
  put(&nsec, 4);
  put(&len, 4);
  for (char c : std::string("world")) want.push_back(static_cast<unsigned char>(c));
  want.push_back(0);
  const auto& p = m.pose();
  for (double d : {p.position().x(), p.position().y(), p.position().z(), p.orientation().x(), p.orientation().y(),
                   p.orientation().z(), p.orientation().w()}) {
    put(&d, 8);
  }
  ASSERT_EQ(payload.length, want.size());
  EXPECT_EQ(std::memcmp(payload.data, want.data(), want.size()), 0);
}

}  // namespace
}  // namespace swarm::dds::ros2
