#include "swarm/server/dds_bridge.hpp"

#include <spdlog/spdlog.h>

#include "swarm/dds/convert.hpp"
#include "swarm/dds/qos.hpp"
#include "swarm/server/time_util.hpp"

namespace swarm::server {

namespace fdds = eprosima::fastdds::dds;

dds::ReaderQos DdsBridge::ServerStateReaderQos() {
  dds::ReaderQos q = fdds::DATAREADER_QOS_DEFAULT;
  q.reliability().kind = fdds::BEST_EFFORT_RELIABILITY_QOS;
  q.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
  q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = 8;  // the listener takes every sample; this absorbs bursts
  return q;
}

DdsBridge::DdsBridge(const dds::ParticipantOptions& options, MissionService& sink) : sink_(sink) {
  dds::ParticipantOptions o = options;
  if (o.name.empty() || o.name == "swarm") o.name = "swarm_server";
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
  dds::EndpointEvents aev;
  aev.on_incompatible_qos = incompatible("announce reader");
  announce_reader_ = std::make_unique<dds::Reader<idl::AgentAnnounce>>(
      *participant_, std::string(dds::kAnnounceTopic), dds::kProfileAnnounceReader, dds::AnnounceReaderQos(),
      [this](const idl::AgentAnnounce& a, const fdds::SampleInfo& info) {
        if (info.valid_data) {
          std::optional<dds::AgentHealth> h = dds::FromIdl(a);
          if (!h) return;
          {
            std::lock_guard<std::mutex> lock(ids_mu_);
            announce_ids_[info.instance_handle] = h->agent_id;
          }
          sink_.OnAnnounce(*h);
        } else if (info.instance_state != fdds::ALIVE_INSTANCE_STATE) {
          int id = -1;
          {
            std::lock_guard<std::mutex> lock(ids_mu_);
            auto it = announce_ids_.find(info.instance_handle);
            if (it != announce_ids_.end()) id = it->second;
          }
          if (id >= 0) sink_.OnAgentGone(id);
        }
      },
      aev);
  spdlog::info("DDS: participant on domain {}{}{}", participant_->domain_id(),
               o.profile_file.empty() ? "" : ", profile " + o.profile_file,
               o.discovery_server.empty() ? "" : ", discovery server " + o.discovery_server);
}

DdsBridge::~DdsBridge() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    state_readers_.clear();
  }
  announce_reader_.reset();
  command_writer_.reset();
  mission_writer_.reset();
  participant_.reset();
}

void DdsBridge::PublishMission(const dds::MissionMessage& m) {
  idl::MissionSpec spec = dds::ToIdl(m);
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
