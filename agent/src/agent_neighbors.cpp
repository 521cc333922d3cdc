// The neighbour exchange of collision avoidance (docs/agents.md "Neighbours"): while one of
// its agents flies a mission with safety.avoidance on, a host writes one swarm/host_states
// sample per wake with all of its agents' latest states, and every host keeps the others'
// latest batches; its own agents see each other directly. Each agent offers core the agents
// of its mission within reach this wake, and core picks its nearest (AgentCore::Step).
// Lockstep: a host writes one batch per frame, of the samples its agents published at the
// frame's first step, and a frame waits for every other agent's sample of the frame before
// (the one-sample delay of swarm_sim's delivery model, as for the leader's).
#include <algorithm>

#include "agent_runner_impl.hpp"

namespace swarm::agent {

namespace {

/// Beyond the mission's radius_m, how far a neighbour may come within one wake and still be
/// offered: core measures the radius at every step, the host filters once per wake.
constexpr double kReachMargin_m = 1.0;

}  // namespace

void AgentRunner::Impl::CreateNeighborExchange() {
  host_key_ = detail::ProcessKeyOf(participant_->raw()->guid().guidPrefix);
  const bool lockstep = opt_.mode == dds::Mode::kLockstep;
  try {
    host_states_writer_ = std::make_unique<dds::Writer<idl::HostStates>>(
        *participant_, std::string(dds::kHostStatesTopic), dds::kProfileHostStatesWriter,
        dds::HostStatesWriterQos(opt_.mode));
    host_states_reader_ = std::make_unique<dds::Reader<idl::HostStates>>(
        *participant_, std::string(dds::kHostStatesTopic), dds::kProfileHostStatesReader,
        dds::HostStatesReaderQos(opt_.mode),
        [this, lockstep](const idl::HostStates& b, const eprosima::fastdds::dds::SampleInfo& info) {
          std::lock_guard<std::mutex> lock(mu_);
          if (lockstep) {
            if (info.valid_data && b.host() != host_key_ && KeepBatch(b, info)) cv_.notify_all();
            return;
          }
          if (!info.valid_data) {
            // The host's writer is gone (its process left or was lost): so are its agents.
            if (info.instance_state != eprosima::fastdds::dds::ALIVE_INSTANCE_STATE) {
              if (auto it = batch_hosts_.find(info.instance_handle); it != batch_hosts_.end()) {
                remote_hosts_.erase(it->second);
                batch_hosts_.erase(it);
              }
            }
            return;
          }
          if (b.host() == host_key_) return;  // its own agents are read directly
          if (KeepBatch(b, info)) batch_hosts_[info.instance_handle] = b.host();
        });
  } catch (const dds::DdsError& e) {
    // Under DDS Security a permissions file without swarm/host_states refuses the endpoints:
    // the agents fly, but refuse missions with avoidance on (ParseOrReject).
    host_states_reader_.reset();
    host_states_writer_.reset();
    exchange_error_ = e.what();
    spdlog::warn("{}: no neighbour exchange on {} ({}): missions with collision avoidance are refused", Label(),
                 std::string(dds::kHostStatesTopic), exchange_error_);
  }
}

bool AgentRunner::Impl::KeepBatch(const idl::HostStates& b, const eprosima::fastdds::dds::SampleInfo& info) {
  ++batches_received_;
  // A batch speaks for the process that wrote it, under that process's key only.
  if (b.host() != detail::ProcessKeyOf(eprosima::fastrtps::rtps::iHandle2GUID(info.publication_handle).guidPrefix)) {
    ++batches_malformed_;
    return false;
  }
  RemoteHost& h = opt_.mode == dds::Mode::kLockstep ? lockstep_remote_[{b.mission_id(), b.seq()}][b.host()]
                                                    : remote_hosts_[b.host()];
  h.mission_id = b.mission_id();
  h.agents.clear();
  for (const idl::NeighborState& n : b.agents()) {
    if (auto s = dds::FromIdl(n)) {
      h.agents.push_back(*s);
    } else {
      ++batches_malformed_;
    }
  }
  return true;
}

bool AgentRunner::Impl::Exchanging() const {
  return host_states_writer_ && std::any_of(agents_.begin(), agents_.end(),
                                            [](const std::unique_ptr<HostedAgent>& a) { return a->FliesAvoidance(); });
}

void AgentRunner::Impl::RefreshNeighbors() {
  remote_.clear();
  std::lock_guard<std::mutex> lock(mu_);
  for (const auto& [key, h] : remote_hosts_) {
    // Only the agents of a mission this host flies: another mission's times are on another
    // clock, and its agents are not this mission's to give way to (docs/agents.md "Neighbours").
    const bool ours = std::any_of(agents_.begin(), agents_.end(), [&](const std::unique_ptr<HostedAgent>& a) {
      return a->mission_id_ == h.mission_id;
    });
    if (ours) remote_.insert(remote_.end(), h.agents.begin(), h.agents.end());
  }
}

void AgentRunner::Impl::PublishBatch() {
  batch_out_.host(host_key_);
  batch_out_.seq(batch_seq_++);
  batch_out_.stamp_ns(dds::RealNs());
  auto& out = batch_out_.agents();
  out.resize(agents_.size());
  std::size_t n = 0;
  std::uint64_t mission = 0;
  for (const auto& a : agents_) {
    if (!a->has_last_ || !a->FliesAvoidance()) continue;
    dds::ToIdl(a->last_, out[n++]);
    mission = a->mission_id_;
  }
  out.resize(n);
  batch_out_.mission_id(mission);
  if (n > 0) publisher_->OfferBatch(batch_out_, /*wake=*/false);
}

void HostedAgent::CollectNeighbors() {
  neighbors_.clear();
  if (!FliesAvoidance()) return;
  const double reach = mission_->mission.safety.avoidance.radius_m + kReachMargin_m;
  const core::Vec3 p = core_->plant_state().segment<3>(core::idx::kP);
  auto offer = [&](const AgentSample& s) {
    if (s.agent_id != opt_.agent_id && (s.p_W - p).norm() <= reach) neighbors_.push_back(&s);
  };
  for (const auto& a : host_.agents_) {
    if (a.get() != this && a->has_last_ && a->mission_id_ == mission_id_) offer(a->last_);
  }
  for (const AgentSample& s : host_.remote_) offer(s);
}

std::size_t AgentRunner::Impl::AgentsFlyingAvoidance(std::uint64_t mission_id) const {
  return static_cast<std::size_t>(
      std::count_if(agents_.begin(), agents_.end(), [mission_id](const std::unique_ptr<HostedAgent>& a) {
        return a->FliesAvoidance() && a->mission_id_ == mission_id;
      }));
}

void AgentRunner::Impl::AddLockstepSample(std::uint64_t mission_id, const core::AgentSample& s) {
  std::vector<core::AgentSample>& own = lockstep_own_[{mission_id, s.seq}];
  own.push_back(s);
  if (own.size() < AgentsFlyingAvoidance(mission_id)) return;
  // Every agent of the host ran this frame: one batch of their samples.
  batch_out_.host(host_key_);
  batch_out_.seq(s.seq);
  batch_out_.stamp_ns(dds::RealNs());
  batch_out_.mission_id(mission_id);
  auto& out = batch_out_.agents();
  out.resize(own.size());
  for (std::size_t i = 0; i < own.size(); ++i) dds::ToIdl(own[i], out[i]);
  if (!host_states_writer_->Write(batch_out_)) {
    spdlog::error("{}: cannot write the neighbour batch of step {}", Label(), s.seq);
  }
}

void AgentRunner::Impl::ForgetLockstepSteps() {
  // Per mission flown with avoidance, the earliest step a hosted agent still waits for; the
  // steps before it and other missions' steps go. No batch of a mission can come before this
  // host's agents apply it: the clock starts only once every agent is ready (has the mission).
  std::map<std::uint64_t, std::uint64_t> keep_from;
  for (const auto& a : agents_) {
    if (!a->FliesAvoidance()) continue;
    auto [it, fresh] = keep_from.emplace(a->mission_id_, a->neighbor_step_);
    if (!fresh) it->second = std::min(it->second, a->neighbor_step_);
  }
  auto stale = [&](const MissionStep& k) {
    const auto it = keep_from.find(k.first);
    return it == keep_from.end() || k.second < it->second;
  };
  std::erase_if(lockstep_own_, [&](const auto& e) { return stale(e.first); });
  std::lock_guard<std::mutex> lock(mu_);
  std::erase_if(lockstep_remote_, [&](const auto& e) { return stale(e.first); });
}

bool HostedAgent::CollectLockstepNeighbors(std::uint64_t step, std::size_t& have, std::size_t& want) {
  neighbors_.clear();
  frame_neighbors_.clear();
  want = mission_->mission.AgentIds().size();
  have = 0;
  const auto own = host_.lockstep_own_.find({mission_id_, step});
  if (own == host_.lockstep_own_.end() || own->second.size() < host_.AgentsFlyingAvoidance(mission_id_)) return false;
  frame_neighbors_ = own->second;
  {
    std::lock_guard<std::mutex> lock(in_.mu);
    if (const auto it = host_.lockstep_remote_.find({mission_id_, step}); it != host_.lockstep_remote_.end()) {
      for (const auto& [key, h] : it->second) {
        if (h.mission_id == mission_id_)
          frame_neighbors_.insert(frame_neighbors_.end(), h.agents.begin(), h.agents.end());
      }
    }
  }
  have = frame_neighbors_.size();
  if (have < want) return false;
  for (const AgentSample& s : frame_neighbors_) neighbors_.push_back(&s);
  return true;
}

}  // namespace swarm::agent
