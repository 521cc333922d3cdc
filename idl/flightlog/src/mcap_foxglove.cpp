// The protobuf pieces of the MCAP export (mcap_foxglove.hpp).
#include "mcap_foxglove.hpp"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>

#include <Eigen/Geometry>
#include <set>

namespace swarm::flightlog::detail {

namespace {

void AddFile(const google::protobuf::FileDescriptor& file, std::set<std::string>& seen,
             google::protobuf::FileDescriptorSet& set) {
  if (!seen.insert(file.name()).second) return;
  for (int i = 0; i < file.dependency_count(); ++i) AddFile(*file.dependency(i), seen, set);
  file.CopyTo(set.add_file());
}

void SetTimestamp(std::uint64_t t_ns, google::protobuf::Timestamp& out) {
  out.set_seconds(static_cast<std::int64_t>(t_ns / 1000000000U));
  out.set_nanos(static_cast<std::int32_t>(t_ns % 1000000000U));
}

void SetColor(core::AgentRole role, foxglove::Color& c) {
  switch (role) {
    case core::AgentRole::kLeader:  // red
      c.set_r(0.90);
      c.set_g(0.25);
      c.set_b(0.20);
      break;
    case core::AgentRole::kFollower:  // blue
      c.set_r(0.20);
      c.set_g(0.45);
      c.set_b(0.90);
      break;
    case core::AgentRole::kIdle:  // grey
      c.set_r(0.6);
      c.set_g(0.6);
      c.set_b(0.6);
      break;
  }
  c.set_a(1.0);
}

}  // namespace

std::string FileDescriptorSetOf(const google::protobuf::Descriptor& type) {
  google::protobuf::FileDescriptorSet set;
  std::set<std::string> seen;
  AddFile(*type.file(), seen, set);
  return set.SerializeAsString();
}

std::string FrameOf(int agent_id) { return "agent_" + std::to_string(agent_id); }

void FrameTransformOf(const core::AgentSample& s, std::uint64_t t_ns, foxglove::FrameTransform& out) {
  out.Clear();
  SetTimestamp(t_ns, *out.mutable_timestamp());
  out.set_parent_frame_id(kWorldFrame);
  out.set_child_frame_id(FrameOf(s.agent_id));
  out.mutable_translation()->set_x(s.p_W.x());
  out.mutable_translation()->set_y(s.p_W.y());
  out.mutable_translation()->set_z(s.p_W.z());
  const Eigen::Quaterniond q = Eigen::AngleAxisd(s.euler_rad.z(), Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(s.euler_rad.y(), Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(s.euler_rad.x(), Eigen::Vector3d::UnitX());
  out.mutable_rotation()->set_x(q.x());
  out.mutable_rotation()->set_y(q.y());
  out.mutable_rotation()->set_z(q.z());
  out.mutable_rotation()->set_w(q.w());
}

void SceneOf(const std::map<int, core::AgentRole>& roles, const std::vector<core::Vec3>& leader_path,
             std::uint64_t t_ns, foxglove::SceneUpdate& out) {
  out.Clear();
  for (const auto& [id, role] : roles) {
    foxglove::SceneEntity& e = *out.add_entities();
    SetTimestamp(t_ns, *e.mutable_timestamp());
    e.set_frame_id(FrameOf(id));
    e.set_id("agent/" + std::to_string(id));
    e.set_frame_locked(true);
    foxglove::KeyValuePair& kv = *e.add_metadata();
    kv.set_key("role");
    kv.set_value(std::string(core::ToString(role)));
    foxglove::CubePrimitive& body = *e.add_cubes();
    body.mutable_pose()->mutable_orientation()->set_w(1.0);
    body.mutable_size()->set_x(0.45);  // a quadrotor of about this span (MATH.md §1: l = 0.23 m)
    body.mutable_size()->set_y(0.45);
    body.mutable_size()->set_z(0.08);
    SetColor(role, *body.mutable_color());
    foxglove::TextPrimitive& label = *e.add_texts();
    label.mutable_pose()->mutable_position()->set_z(0.3);
    label.mutable_pose()->mutable_orientation()->set_w(1.0);
    label.set_billboard(true);
    label.set_font_size(14);
    label.set_scale_invariant(true);
    SetColor(role, *label.mutable_color());
    label.set_text(std::to_string(id) + " " + std::string(core::ToString(role)));
  }
  if (leader_path.empty()) return;
  foxglove::SceneEntity& e = *out.add_entities();
  SetTimestamp(t_ns, *e.mutable_timestamp());
  e.set_frame_id(kWorldFrame);
  e.set_id("leader/reference_path");
  foxglove::LinePrimitive& line = *e.add_lines();
  line.set_type(foxglove::LinePrimitive::LINE_STRIP);
  line.mutable_pose()->mutable_orientation()->set_w(1.0);
  line.set_thickness(0.03);
  line.mutable_color()->set_r(0.2);
  line.mutable_color()->set_g(0.8);
  line.mutable_color()->set_b(0.3);
  line.mutable_color()->set_a(1.0);
  for (const core::Vec3& p : leader_path) {
    foxglove::Point3& q = *line.add_points();
    q.set_x(p.x());
    q.set_y(p.y());
    q.set_z(p.z());
  }
}

}  // namespace swarm::flightlog::detail
