#include "swarm/server/dds_bridge.hpp"

#include <spdlog/spdlog.h>

#include <fstream>

#include "swarm/dds/convert.hpp"
#include "swarm/dds/qos.hpp"
#include "swarm/server/time_util.hpp"

namespace swarm::server {

namespace fdds = eprosima::fastdds::dds;
using dds::PrefixText;

dds::ReaderQos DdsBridge::ServerStateReaderQos() {
  dds::ReaderQos q = fdds::DATAREADER_QOS_DEFAULT;
  q.reliability().kind = fdds::BEST_EFFORT_RELIABILITY_QOS;
  q.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
  q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = 8;  // the listener takes every sample; this absorbs bursts
  return q;
}

namespace {

/// The kernel's cap on a socket's receive buffer (net.core.rmem_max), or 0 if unknown.
std::uint64_t KernelReceiveBufferMax() {
  std::ifstream in("/proc/sys/net/core/rmem_max");
  std::uint64_t v = 0;
  return in >> v ? v : 0;
}

}  // namespace

DdsBridge::DdsBridge(const dds::ParticipantOptions& options, MissionService& sink, bool bind_announces)
    : sink_(sink), bind_announces_(bind_announces) {
  dds::ParticipantOptions o = options;
  if (o.name.empty() || o.name == "swarm") o.name = "swarm_server";
  // The server reads every agent's state: 20,000 samples/s at 200 agents. These buffers ride
  // out a receive thread held up for a moment on a busy CPU (docs/server.md "How a mission flies").
  if (o.shm_port_queue == 0) o.shm_port_queue = kStatePortQueue;
  if (o.udp_receive_buffer_bytes == 0) o.udp_receive_buffer_bytes = kStateUdpReceiveBuffer;
  if (const std::uint64_t cap = KernelReceiveBufferMax(); cap != 0 && cap < o.udp_receive_buffer_bytes) {
    spdlog::warn(
        "DDS: the kernel caps UDP receive buffers at {} bytes (net.core.rmem_max), below the {} the server asks "
        "for; with many agents it may lose state samples (sysctl -w net.core.rmem_max={})",
        cap, o.udp_receive_buffer_bytes, o.udp_receive_buffer_bytes);
  }
  participant_ = std::make_unique<dds::Participant>(o);
  auto incompatible = [this](const char* what) {
    return [this, what](std::string_view policy) {
      sink_.OnQosIncompatible(std::string(what) + ": policy " + std::string(policy));
    };
  };
  dds::EndpointEvents mev;
  mev.on_incompatible_qos = incompatible("mission writer");
  mission_writer_ = std::make_unique<dds::Writer<idl::MissionSpec>>(
      *participant_, std::string(dds::kMissionTopic), dds::kProfileMissionWriter, dds::MissionWriterQos(), mev);
  dds::EndpointEvents cev;
  cev.on_incompatible_qos = incompatible("command writer");
  command_writer_ = std::make_unique<dds::Writer<idl::Command>>(
      *participant_, std::string(dds::kCommandTopic), dds::kProfileCommandWriter, dds::CommandWriterQos(), cev);
  // Missions start on this server's clock; agents measure their offset to it here.
  timesync_ = std::make_unique<dds::TimesyncServer>(*participant_, dds::IssuerName("swarm_server"));
  dds::EndpointEvents aev;
  aev.on_incompatible_qos = incompatible("announce reader");
  announce_reader_ = std::make_unique<dds::Reader<idl::AgentAnnounce>>(
      *participant_, std::string(dds::kAnnounceTopic), dds::kProfileAnnounceReader, dds::AnnounceReaderQos(),
      [this](const idl::AgentAnnounce& a, const fdds::SampleInfo& info) { OnAnnounceSample(a, info); }, aev);
  spdlog::info("DDS: participant {}{} on domain {}{}{}{}", PrefixText(participant_->raw()->guid().guidPrefix),
               dds::ParticipantIdText(*participant_), participant_->domain_id(),
               o.profile_file.empty() ? "" : ", profile " + o.profile_file,
               o.discovery_server.empty() ? "" : ", discovery server " + o.discovery_server,
               bind_announces_ ? ", announces bound to state writers" : "");
}

void DdsBridge::OnAnnounceSample(const idl::AgentAnnounce& a, const fdds::SampleInfo& info) {
  const Prefix from = eprosima::fastrtps::rtps::iHandle2GUID(info.publication_handle).guidPrefix;
  if (info.valid_data) {
    std::optional<dds::AgentHealth> h = dds::FromIdl(a);
    if (!h) return;
    bool deliver = true, heard = false;
    {
      std::lock_guard<std::mutex> lock(ids_mu_);
      announce_ids_[info.instance_handle] = h->agent_id;
      if (bind_announces_ && bindings_.count(h->agent_id) == 0 && bindings_.size() >= kMaxBindings) {
        deliver = false;
        Reject(h->agent_id, from, "too many agent ids announced");
      } else if (bind_announces_) {
        Binding& b = bindings_[h->agent_id];
        if (b.writers.count(from) == 0) {
          deliver = false;
          if (!b.writers.empty()) {
            Reject(h->agent_id, from, "another participant writes its state topic");
          } else if (b.held.size() >= 4 && b.held.count(from) == 0) {
            Reject(h->agent_id, from, "too many participants announce it");
          } else {
            b.held[from] = *h;
            heard = !b.heard;
            b.heard = true;
          }
        }
      }
    }
    if (heard) sink_.OnAgentHeard(h->agent_id);
    if (deliver) sink_.OnAnnounce(*h);
  } else if (info.instance_state != fdds::ALIVE_INSTANCE_STATE) {
    int id = -1;
    {
      std::lock_guard<std::mutex> lock(ids_mu_);
      auto it = announce_ids_.find(info.instance_handle);
      if (it != announce_ids_.end()) id = it->second;
      if (id >= 0 && bind_announces_) {
        // Only the agent itself (or, once it has no state writer left, anyone) ends it.
        Binding& b = bindings_[id];
        b.held.erase(from);
        if (!b.writers.empty() && b.writers.count(from) == 0) id = -1;
      }
    }
    if (id >= 0) sink_.OnAgentGone(id);
  }
}

void DdsBridge::OnStateWriterMatched(int agent_id, const eprosima::fastrtps::rtps::GUID_t& writer, bool matched) {
  if (!bind_announces_) return;
  std::optional<dds::AgentHealth> deliver;
  {
    std::lock_guard<std::mutex> lock(ids_mu_);
    Binding& b = bindings_[agent_id];
    if (!matched) {
      b.writers.erase(writer.guidPrefix);
      return;
    }
    b.writers.insert(writer.guidPrefix);
    if (auto it = b.held.find(writer.guidPrefix); it != b.held.end()) deliver = it->second;
    b.held.clear();  // the others announce again and are rejected then
  }
  spdlog::debug("DDS: agent {} is participant {}", agent_id, PrefixText(writer.guidPrefix));
  if (deliver) sink_.OnAnnounce(*deliver);
}

void DdsBridge::Reject(int agent_id, const Prefix& from, const char* why) {
  sink_.OnAnnounceRejected();
  const std::int64_t now = MonoNs();
  if (now - last_reject_log_ns_ < 5'000'000'000) return;  // at most one line per 5 s
  last_reject_log_ns_ = now;
  spdlog::warn("DDS: announce of agent {} from participant {} rejected: {} (counted in /metrics)", agent_id,
               PrefixText(from), why);
}

DdsBridge::~DdsBridge() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    state_readers_.clear();
  }
  announce_reader_.reset();
  timesync_.reset();
  command_writer_.reset();
  mission_writer_.reset();
  participant_.reset();
}

void DdsBridge::PublishMission(const dds::MissionMessage& m) {
  idl::MissionSpec spec = dds::ToIdl(m);
  spec.issuer(timesync_->issuer());  // start_time_ns is on this server's clock
  if (!mission_writer_->Write(spec)) spdlog::error("DDS: cannot publish mission {}", m.mission_id);
}

void DdsBridge::PublishCommand(dds::CommandKind kind, int target_id) {
  dds::CommandMessage c;
  c.kind = kind;
  c.target_id = target_id;
  c.stamp_ns = RealNs();
  c.command_id = static_cast<std::uint64_t>(c.stamp_ns) + command_seq_.fetch_add(1);
  idl::Command cmd = dds::ToIdl(c);
  if (!command_writer_->Write(cmd)) spdlog::error("DDS: cannot publish command {}", dds::ToString(kind));
}

void DdsBridge::WatchAgent(int agent_id) {
  std::lock_guard<std::mutex> lock(mu_);
  if (state_readers_.count(agent_id) != 0) return;
  dds::EndpointEvents ev;
  ev.on_incompatible_qos = [this, agent_id](std::string_view policy) {
    sink_.OnQosIncompatible("state reader of agent " + std::to_string(agent_id) + ": policy " + std::string(policy));
  };
  ev.on_writer_matched = [this, agent_id](const eprosima::fastrtps::rtps::GUID_t& w, bool matched) {
    OnStateWriterMatched(agent_id, w, matched);
  };
  state_readers_[agent_id] = std::make_unique<dds::Reader<idl::AgentState>>(
      *participant_, dds::StateTopic(agent_id), kProfileServerStateReader, ServerStateReaderQos(),
      [this, agent_id](const idl::AgentState& st, const fdds::SampleInfo& info) {
        if (!info.valid_data) return;
        std::optional<core::AgentSample> s = dds::FromIdl(st);
        // Keyless per-agent topics: a sample naming another agent is not this agent's.
        if (!s || s->agent_id != agent_id) {
          sink_.OnMalformedSample();
          return;
        }
        sink_.OnSample(*s, st.mission_id(), st.stamp_ns());
      },
      ev);
  spdlog::debug("DDS: watching {}", dds::StateTopic(agent_id));
}

}  // namespace swarm::server
