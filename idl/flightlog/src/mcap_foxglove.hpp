// Private to swarm::flightlog: the protobuf pieces of the MCAP export (mcap_export.hpp): a
// message type's FileDescriptorSet (the schema data of MCAP's protobuf profile) and the
// Foxglove messages of a flight log.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "swarm/core/agent_sample.hpp"
#include "swarm/core/types.hpp"
#include "swarm/flightlog/foxglove/foxglove.pb.h"

namespace google::protobuf {
class Descriptor;
}

namespace swarm::flightlog::detail {

/// The binary FileDescriptorSet of the file that defines `type` and of all the files it
/// imports, dependencies first (each file once).
std::string FileDescriptorSetOf(const google::protobuf::Descriptor& type);

/// "agent_<id>": the frame of an agent, child of "world".
std::string FrameOf(int agent_id);
inline constexpr const char* kWorldFrame = "world";

/// The agent's pose in "world" at t_ns: position p_W, rotation R = Rz(psi) Ry(theta) Rx(phi).
void FrameTransformOf(const core::AgentSample& s, std::uint64_t t_ns, foxglove::FrameTransform& out);

/// The swarm's scene at t_ns: per agent a box and a label locked to its frame (coloured by
/// its role), and the leader's reference path as a line strip in "world".
void SceneOf(const std::map<int, core::AgentRole>& roles, const std::vector<core::Vec3>& leader_path,
             std::uint64_t t_ns, foxglove::SceneUpdate& out);

}  // namespace swarm::flightlog::detail
