// The host's participant and the endpoints its agents share, fanned out to each of them;
// each hosted agent's own state writer.
#include <cmath>
#include <cstdlib>
#include <string_view>

#include "agent_runner_impl.hpp"
#include "swarm/util/process.hpp"

namespace swarm::agent {

namespace {

/// The writing participant of a sample, as a number: agents announced by one participant run
/// in one process.
std::uint64_t ProcessKey(const eprosima::fastdds::dds::InstanceHandle_t& publication) {
  return detail::ProcessKeyOf(eprosima::fastrtps::rtps::iHandle2GUID(publication).guidPrefix);
}

}  // namespace

HostedAgent::HostedAgent(Host& host, const AgentOptions& o, std::size_t slot)
    : host_(host),
      opt_(o),
      slot_(slot),
      timing_(host.timing_),
      period_ns_(host.period_ns_),
      in_{host.mu_, host.cv_},
      mono0_ns_(host.boot_mono_ns_) {
  core_.emplace(o.agent_id, o.start_m, ConfigFor(nullptr));
  if (!o.record_path.empty()) recorder_.emplace(o.record_path);
  dds::EndpointEvents wev;
  wev.on_incompatible_qos = [this](std::string_view policy) {
    std::lock_guard<std::mutex> lock(in_.mu);
    ++in_.qos_incompatible;
    in_.events.push_back(Warn("incompatible QoS on own state writer: policy " + std::string(policy)));
  };
  const bool lockstep = o.mode == dds::Mode::kLockstep;
  state_writer_ = std::make_unique<dds::Writer<idl::AgentState>>(
      *host.participant_, dds::StateTopic(o.agent_id),
      lockstep ? dds::kProfileStateWriterLockstep : dds::kProfileStateWriter, dds::StateWriterQos(o.mode, timing_),
      wev);
}

AgentRunner::Impl::Impl(const AgentOptions& o)
    : opt_(o),
      ids_(HostedIds(o)),
      period_ns_(static_cast<std::int64_t>(std::llround(1e9 / o.rate_hz))),
      boot_mono_ns_(dds::MonoNs()),
      boot_cpu_s_(util::ProcessCpuSeconds()) {
  Validate(o);
  timing_.publish_period_s = static_cast<double>(period_ns_) * 1e-9;
  timing_.deadline_periods = o.deadline_periods;
  timing_.lease_periods = o.lease_periods;

  dds::ParticipantOptions po = o.dds;
  // A one-agent process keeps the name peers know it by (swarm_agent_<id>: its loss marks the
  // agent lost at once); a host's agents are marked lost by their announce instances.
  po.name = ids_.size() == 1 ? "swarm_agent_" + std::to_string(ids_.front())
                             : "swarm_host_" + std::to_string(ids_.front()) + "_" + std::to_string(ids_.back());
  participant_ = std::make_unique<dds::Participant>(po);
  const bool lockstep = o.mode == dds::Mode::kLockstep;

  // An incompatible QoS on a shared endpoint concerns every hosted agent.
  auto incompatible = [this](const char* what) {
    return [this, what](std::string_view policy) {
      std::lock_guard<std::mutex> lock(mu_);
      for (auto& a : agents_) ++a->in_.qos_incompatible;
      events_.push_back(
          HostedAgent::Warn(std::string("incompatible QoS on ") + what + ": policy " + std::string(policy)));
    };
  };
  dds::EndpointEvents aev;
  aev.on_incompatible_qos = incompatible("announce writer");
  // One announce writer, one instance (keyed by agent id) per hosted agent.
  announce_writer_ = std::make_unique<dds::Writer<idl::AgentAnnounce>>(
      *participant_, std::string(dds::kAnnounceTopic), dds::kProfileAnnounceWriter, dds::AnnounceWriterQos(), aev);
  if (lockstep) {
    dds::EndpointEvents xev;
    xev.on_incompatible_qos = incompatible("clock ack writer");
    ack_writer_ = std::make_unique<dds::Writer<idl::ClockAck>>(
        *participant_, std::string(dds::kClockAckTopic), dds::kProfileClockAckWriter, dds::ClockAckWriterQos(), xev);
  }
  // The agents (each with its own state writer) exist before any reader: listeners iterate them.
  std::vector<std::unique_ptr<HostedAgent>> agents;
  for (std::size_t i = 0; i < ids_.size(); ++i) {
    AgentOptions ao = o;
    ao.agent_id = ids_[i];
    ao.agent_ids.clear();
    ao.record_path = PathForAgent(o.record_path, ids_[i]);
    ao.stats_path = PathForAgent(o.stats_path, ids_[i]);
    agents.push_back(std::make_unique<HostedAgent>(*this, ao, i));
  }
  {
    std::lock_guard<std::mutex> lock(mu_);  // the shared writers' listeners may be running
    agents_ = std::move(agents);
  }

  dds::EndpointEvents mev;
  mev.on_incompatible_qos = incompatible("mission reader");
  // Logged: a late joiner that never gets the mission is told apart from one whose mission
  // reader never matched a writer (docs/reliability.md "Limits of these tests").
  mev.on_writer_matched = [this](const eprosima::fastrtps::rtps::GUID_t& w, bool matched) {
    std::lock_guard<std::mutex> lock(mu_);
    events_.push_back(HostedAgent::Info(std::string(matched ? "mission reader matched the writer of participant "
                                                            : "mission reader lost the writer of participant ") +
                                        dds::PrefixText(w.guidPrefix)));
  };
  mission_reader_ = std::make_unique<dds::Reader<idl::MissionSpec>>(
      *participant_, std::string(dds::kMissionTopic), dds::kProfileMissionReader, dds::MissionReaderQos(),
      [this](const idl::MissionSpec& m, const eprosima::fastdds::dds::SampleInfo& info) {
        if (!info.valid_data) return;
        std::lock_guard<std::mutex> lock(mu_);
        for (auto& a : agents_) a->in_.mission = m;
        cv_.notify_all();
      },
      mev);
  dds::EndpointEvents cev;
  cev.on_incompatible_qos = incompatible("command reader");
  command_reader_ = std::make_unique<dds::Reader<idl::Command>>(
      *participant_, std::string(dds::kCommandTopic), dds::kProfileCommandReader, dds::CommandReaderQos(),
      [this](const idl::Command& c, const eprosima::fastdds::dds::SampleInfo& info) {
        if (!info.valid_data) return;
        std::lock_guard<std::mutex> lock(mu_);
        if (auto m = dds::FromIdl(c)) {
          for (auto& a : agents_) a->in_.commands.push_back(*m);
        } else {
          events_.push_back(HostedAgent::Warn("ignored a command with an unknown kind"));
        }
        cv_.notify_all();
      },
      cev);
  // Every agent reads the roster (swarm/announce). Besides knowing who is there, this makes
  // the first contact between two participants happen on the asynchronous announce writer:
  // Fast DDS's shared-memory transport health-checks a port on first use, which can block
  // the sending thread for up to a third of a second, and the state writer must not be it.
  dds::EndpointEvents nev;
  nev.on_incompatible_qos = incompatible("announce reader");
  announce_reader_ = std::make_unique<dds::Reader<idl::AgentAnnounce>>(
      *participant_, std::string(dds::kAnnounceTopic), dds::kProfileAnnounceReader, dds::AnnounceReaderQos(),
      [this](const idl::AgentAnnounce& a, const eprosima::fastdds::dds::SampleInfo& info) {
        std::lock_guard<std::mutex> lock(mu_);
        if (info.valid_data) {
          announce_ids_[info.instance_handle] = a.agent_id();
          const detail::Announced n{dds::MonoNs(), a.mission_id(),
                                    a.role() == idl::ROLE_LEADER && a.status() == idl::STATUS_FLYING,
                                    ProcessKey(info.publication_handle)};
          for (auto& h : agents_) {
            if (h->opt_.agent_id == a.agent_id()) continue;
            h->in_.announced[a.agent_id()] = n;
            h->in_.announces.emplace_back(a.agent_id(), n);
          }
        } else if (info.instance_state != eprosima::fastdds::dds::ALIVE_INSTANCE_STATE) {
          // The agent's writer is gone (its participant left or its lease expired): for a host,
          // every one of its agents.
          auto it = announce_ids_.find(info.instance_handle);
          if (it == announce_ids_.end()) return;
          for (auto& h : agents_) {
            if (h->opt_.agent_id == it->second) continue;
            h->in_.lost_agents.push_back(it->second);
            h->in_.announced.erase(it->second);
          }
        }
      },
      nev);
  // Other one-agent processes leaving (participant removed, or its lease expired) are marked
  // lost, so that a promotion skips them. Discovered ones are reported too: a follower that
  // has heard nothing else of its leader yet waits longer while the leader's participant is
  // alive (core's LeaderSupervisor, discovered_wait_s). A restarted agent's new participant
  // may be discovered before the killed one is dropped: counted, so that it stays discovered.
  participant_->OnParticipantChange([this](const std::string& name, bool alive) {
    constexpr std::string_view kPrefix = "swarm_agent_";
    if (name.rfind(kPrefix, 0) != 0) return;
    const int id = std::atoi(name.c_str() + kPrefix.size());
    std::lock_guard<std::mutex> lock(mu_);
    int& n = participants_alive_[id];
    n = std::max(0, n + (alive ? 1 : -1));
    for (auto& h : agents_) {
      if (h->opt_.agent_id == id) continue;
      if (!alive) h->in_.lost_agents.push_back(id);
      if (n > 0) h->in_.discovered_agents.push_back(id);
    }
    if (n == 0) participants_alive_.erase(id);
  });
  if (lockstep) {
    dds::EndpointEvents kev;
    kev.on_incompatible_qos = incompatible("clock reader");
    clock_reader_ = std::make_unique<dds::Reader<idl::ClockFrame>>(
        *participant_, std::string(dds::kClockTopic), dds::kProfileClockReader, dds::ClockReaderQos(),
        [this](const idl::ClockFrame& f, const eprosima::fastdds::dds::SampleInfo& info) {
          if (!info.valid_data) return;
          std::lock_guard<std::mutex> lock(mu_);
          for (auto& a : agents_) a->in_.clock = f;
          cv_.notify_all();
        },
        kev);
  } else {
    // The control loop hands its samples over and never waits on a write: a best-effort
    // write can block for seconds under loss (docs/reliability.md), and even the
    // asynchronous announce writer's write() takes the writer's lock that its sending
    // thread holds while a send blocks.
    if (o.ros2) {
      ros2_ = std::make_unique<Ros2Publisher>(*participant_, ids_, o.ros2_rate_hz);
      spdlog::info("{}: ROS 2 topics on at {:.0f} Hz: rt/swarm/agent_<id>/pose, .../odom, {} (docs/ros2.md)", Label(),
                   o.ros2_rate_hz, dds::ros2::kTfTopic);
    }
    publisher_ = std::make_unique<StatePublisher>(
        period_ns_, agents_.size(), static_cast<std::size_t>(o.publish_queue),
        [this](std::size_t slot, idl::AgentState& s) {
          HostedAgent& a = *agents_[slot];
          const bool ok = a.state_writer_->Write(s);
          if (!ok && a.log_write_fail_()) spdlog::warn("agent {}: state write failed", a.opt_.agent_id);
          if (ros2_) {
            if (const auto x = dds::FromIdl(s)) {
              // On the issuer's clock: mission time 0 plus the sample's mission time.
              const std::int64_t origin = a.ros2_origin_ns_.load(std::memory_order_relaxed);
              ros2_->OnState(slot, *x, origin != 0 ? origin + std::llround(x->t_s * 1e9) : s.stamp_ns());
            }
          }
          return ok;
        },
        [this](std::size_t, idl::AgentAnnounce& a) { return announce_writer_->Write(a); },
        [this](idl::HostStates& b) { return host_states_writer_ && host_states_writer_->Write(b); });
    timesync_ = std::make_unique<dds::TimesyncClient>(*participant_);
  }
  CreateNeighborExchange();
  io_thread_ = std::thread([this] { IoLoop(); });
  const std::string ids_text = ids_.size() > 1 ? " (" + std::to_string(ids_.size()) + " agents)" : "";
  spdlog::info("{} up{}: participant {}{}, domain {}, {} mode, {:.0f} Hz, deadline {:.0f} ms, lease {:.0f} ms{}{}",
               Label(), ids_text, dds::PrefixText(participant_->raw()->guid().guidPrefix),
               dds::ParticipantIdText(*participant_), o.dds.domain_id, dds::ToString(o.mode), o.rate_hz,
               timing_.deadline_s() * 1e3, timing_.lease_s() * 1e3,
               o.dds.profile_file.empty() ? "" : ", profile " + o.dds.profile_file,
               o.dds.discovery_server.empty() ? "" : ", discovery server " + o.dds.discovery_server);
}

AgentRunner::Impl::~Impl() {
  {
    std::lock_guard<std::mutex> lock(io_mu_);
    io_stop_ = true;
    io_cv_.notify_all();
  }
  if (io_thread_.joinable()) io_thread_.join();
  // The publisher thread writes through the writers: it stops (after writing what it holds)
  // before they go.
  publisher_.reset();
  ros2_.reset();  // after the publisher thread that writes through it
  // Readers first (their listeners reach the agents), then the agents with their state
  // writers, then the shared writers and the participant.
  leader_readers_.clear();
  host_states_reader_.reset();
  timesync_.reset();
  announce_reader_.reset();
  clock_reader_.reset();
  command_reader_.reset();
  mission_reader_.reset();
  agents_.clear();
  ack_writer_.reset();
  host_states_writer_.reset();
  announce_writer_.reset();
  participant_.reset();
}

void AgentRunner::Impl::LogEvents() {
  std::vector<Event> events;
  {
    std::lock_guard<std::mutex> lock(mu_);
    events.swap(events_);
  }
  for (const Event& e : events) spdlog::log(e.level, "{}: {}", Label(), e.text);
}

}  // namespace swarm::agent
