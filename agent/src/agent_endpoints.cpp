// The agent's participant and endpoints, and the io thread that creates leader readers.
#include <cstdlib>
#include <string_view>

#include "agent_runner_impl.hpp"

namespace swarm::dds {

using core::AgentRole;
using detail::kMaxPendingLeaderSamples;

AgentRunner::Impl::Impl(const AgentOptions& o)
    : opt_(o),
      period_ns_(static_cast<std::int64_t>(std::llround(1e9 / o.rate_hz))),
      boot_mono_ns_(MonoNs()),
      boot_real_ns_(RealNs()),
      boot_cpu_s_(detail::CpuSeconds()) {
  Validate(o);
  timing_.publish_period_s = static_cast<double>(period_ns_) * 1e-9;
  timing_.deadline_periods = o.deadline_periods;
  timing_.lease_periods = o.lease_periods;
  mono0_ns_ = boot_mono_ns_;
  in_.latency_ns.reserve(1 << 16);
  core_.emplace(o.agent_id, o.start_m, ConfigFor(nullptr));
  if (!o.record_path.empty()) recorder_.emplace(o.record_path);

  ParticipantOptions po = o.dds;
  po.name = "swarm_agent_" + std::to_string(o.agent_id);
  participant_ = std::make_unique<Participant>(po);
  const bool lockstep = o.mode == Mode::kLockstep;

  auto incompatible = [this](const char* what) {
    return [this, what](std::string_view policy) {
      std::lock_guard<std::mutex> lock(in_.mu);
      ++in_.qos_incompatible;
      in_.events.push_back(Warn(std::string("incompatible QoS on ") + what + ": policy " + std::string(policy)));
    };
  };
  EndpointEvents wev;
  wev.on_incompatible_qos = incompatible("own state writer");
  state_writer_ = std::make_unique<Writer<idl::AgentState>>(
      *participant_, StateTopic(o.agent_id), lockstep ? kProfileStateWriterLockstep : kProfileStateWriter,
      StateWriterQos(o.mode, timing_), wev);
  EndpointEvents aev;
  aev.on_incompatible_qos = incompatible("announce writer");
  announce_writer_ = std::make_unique<Writer<idl::AgentAnnounce>>(*participant_, std::string(kAnnounceTopic),
                                                                  kProfileAnnounceWriter, AnnounceWriterQos(), aev);

  EndpointEvents mev;
  mev.on_incompatible_qos = incompatible("mission reader");
  // Logged: a late joiner that never gets the mission is told apart from one whose mission
  // reader never matched a writer (docs/reliability.md "Limits of these tests").
  mev.on_writer_matched = [this](const eprosima::fastrtps::rtps::GUID_t& w, bool matched) {
    std::lock_guard<std::mutex> lock(in_.mu);
    in_.events.push_back(Info(std::string(matched ? "mission reader matched the writer of participant "
                                                  : "mission reader lost the writer of participant ") +
                              PrefixText(w.guidPrefix)));
  };
  mission_reader_ = std::make_unique<Reader<idl::MissionSpec>>(
      *participant_, std::string(kMissionTopic), kProfileMissionReader, MissionReaderQos(),
      [this](const idl::MissionSpec& m, const eprosima::fastdds::dds::SampleInfo& info) {
        if (!info.valid_data) return;
        std::lock_guard<std::mutex> lock(in_.mu);
        in_.mission = m;
        in_.cv.notify_all();
      },
      mev);
  EndpointEvents cev;
  cev.on_incompatible_qos = incompatible("command reader");
  command_reader_ = std::make_unique<Reader<idl::Command>>(
      *participant_, std::string(kCommandTopic), kProfileCommandReader, CommandReaderQos(),
      [this](const idl::Command& c, const eprosima::fastdds::dds::SampleInfo& info) {
        if (!info.valid_data) return;
        std::lock_guard<std::mutex> lock(in_.mu);
        if (auto m = FromIdl(c)) {
          in_.commands.push_back(*m);
        } else {
          in_.events.push_back(Warn("ignored a command with an unknown kind"));
        }
        in_.cv.notify_all();
      },
      cev);
  // Every agent reads the roster (swarm/announce). Besides knowing who is there, this makes
  // the first contact between two participants happen on the asynchronous announce writer:
  // Fast DDS's shared-memory transport health-checks a port on first use, which can block
  // the sending thread for up to a third of a second, and the state writer must not be it.
  EndpointEvents nev;
  nev.on_incompatible_qos = incompatible("announce reader");
  announce_reader_ = std::make_unique<Reader<idl::AgentAnnounce>>(
      *participant_, std::string(kAnnounceTopic), kProfileAnnounceReader, AnnounceReaderQos(),
      [this](const idl::AgentAnnounce& a, const eprosima::fastdds::dds::SampleInfo& info) {
        std::lock_guard<std::mutex> lock(in_.mu);
        if (info.valid_data) {
          in_.announce_ids[info.instance_handle] = a.agent_id();
          if (a.agent_id() != opt_.agent_id) {
            const Announced n{MonoNs(), a.mission_id(),
                              a.role() == idl::ROLE_LEADER && a.status() == idl::STATUS_FLYING};
            in_.announced[a.agent_id()] = n;
            in_.announces.emplace_back(a.agent_id(), n);
          }
        } else if (info.instance_state != eprosima::fastdds::dds::ALIVE_INSTANCE_STATE) {
          // The agent's writer is gone (its participant left or its lease expired).
          auto it = in_.announce_ids.find(info.instance_handle);
          if (it != in_.announce_ids.end() && it->second != opt_.agent_id) {
            in_.lost_agents.push_back(it->second);
            in_.announced.erase(it->second);
          }
        }
      },
      nev);
  // Other agents leaving (participant removed, or its lease expired) are marked lost, so that
  // a promotion skips them.
  participant_->OnParticipantChange([this](const std::string& name, bool alive) {
    constexpr std::string_view kPrefix = "swarm_agent_";
    if (alive || name.rfind(kPrefix, 0) != 0) return;
    const int id = std::atoi(name.c_str() + kPrefix.size());
    if (id == opt_.agent_id) return;
    std::lock_guard<std::mutex> lock(in_.mu);
    in_.lost_agents.push_back(id);
  });
  if (lockstep) {
    EndpointEvents kev;
    kev.on_incompatible_qos = incompatible("clock reader");
    clock_reader_ = std::make_unique<Reader<idl::ClockFrame>>(
        *participant_, std::string(kClockTopic), kProfileClockReader, ClockReaderQos(),
        [this](const idl::ClockFrame& f, const eprosima::fastdds::dds::SampleInfo& info) {
          if (!info.valid_data) return;
          std::lock_guard<std::mutex> lock(in_.mu);
          in_.clock = f;
          in_.cv.notify_all();
        },
        kev);
    EndpointEvents xev;
    xev.on_incompatible_qos = incompatible("clock ack writer");
    ack_writer_ = std::make_unique<Writer<idl::ClockAck>>(*participant_, std::string(kClockAckTopic),
                                                          kProfileClockAckWriter, ClockAckWriterQos(), xev);
  }
  if (!lockstep) {
    // The control loop hands its samples over and never waits on a write: a best-effort
    // write can block for seconds under loss (docs/reliability.md), and even the
    // asynchronous announce writer's write() takes the writer's lock that its sending
    // thread holds while a send blocks.
    publisher_ = std::make_unique<StatePublisher>(
        period_ns_,
        [this](idl::AgentState& s) {
          const bool ok = state_writer_->Write(s);
          if (!ok && log_write_fail_()) spdlog::warn("agent {}: state write failed", opt_.agent_id);
          return ok;
        },
        [this](idl::AgentAnnounce& a) { return announce_writer_->Write(a); });
  }
  io_thread_ = std::thread([this] { IoLoop(); });
  spdlog::info("agent {} up: participant {}{}, domain {}, {} mode, {:.0f} Hz, deadline {:.0f} ms, lease {:.0f} ms{}{}",
               o.agent_id, PrefixText(participant_->raw()->guid().guidPrefix), ParticipantIdText(*participant_),
               o.dds.domain_id, ToString(o.mode), o.rate_hz, timing_.deadline_s() * 1e3, timing_.lease_s() * 1e3,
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
  // Endpoints first, then the participant (member order does the same; explicit for clarity).
  leader_readers_.clear();
  announce_reader_.reset();
  clock_reader_.reset();
  command_reader_.reset();
  mission_reader_.reset();
  ack_writer_.reset();
  announce_writer_.reset();
  state_writer_.reset();
  participant_.reset();
}

void AgentRunner::Impl::UpdateLeaderReader() {
  const int want = (core_ && core_->has_mission() && core_->role() == AgentRole::kFollower) ? core_->leader_id() : -1;
  if (want == current_leader_.load()) return;
  {
    std::lock_guard<std::mutex> lock(in_.mu);
    current_leader_.store(want);
    liveliness_lost_at_.store(kNoLivelinessLoss);
    in_.leader.clear();
    in_.lockstep_samples.clear();
  }
  pending_.clear();
  if (want < 0) return;
  // Creating a reader sends discovery data to every participant, and Fast DDS's shared-memory
  // transport can block for up to a second on the port of one that was just killed (its
  // health check). So readers are created off the control thread; meanwhile the follower
  // holds its position (core: no leader sample yet).
  std::lock_guard<std::mutex> lock(io_mu_);
  io_want_ = want;
  io_cv_.notify_all();
}

void AgentRunner::Impl::IoLoop() {
  for (;;) {
    int want = -1;
    {
      std::unique_lock<std::mutex> lock(io_mu_);
      io_cv_.wait(lock, [this] { return io_stop_ || io_want_.has_value(); });
      if (io_stop_) return;
      want = *io_want_;
      io_want_.reset();
    }
    if (leader_readers_.count(want) == 0) {
      try {
        CreateLeaderReader(want);
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(in_.mu);
        in_.events.push_back(Warn(std::string("cannot subscribe to the leader: ") + e.what()));
        continue;
      }
    }
    reader_for_.store(want);
  }
}

void AgentRunner::Impl::CreateLeaderReader(int want) {
  EndpointEvents ev;
  ev.on_incompatible_qos = [this, want](std::string_view policy) {
    std::lock_guard<std::mutex> lock(in_.mu);
    ++in_.qos_incompatible;
    in_.events.push_back(Warn("incompatible QoS with the state writer of agent " + std::to_string(want) + ": policy " +
                              std::string(policy)));
  };
  ev.on_deadline_missed = [this, want](std::uint32_t) {
    if (current_leader_.load() != want || !count_dds_deadline_.load()) return;
    std::lock_guard<std::mutex> lock(in_.mu);
    ++in_.dds_deadline_missed;
  };
  ev.on_liveliness_changed = [this, want](int alive, int /*not_alive*/) {
    if (current_leader_.load() != want) return;
    if (alive == 0) liveliness_lost_mono_.store(MonoNs());
    liveliness_lost_at_.store(alive == 0 ? leader_received_total_.load() : kNoLivelinessLoss);
  };
  const bool lockstep = opt_.mode == Mode::kLockstep;
  const std::int64_t t0 = MonoNs();
  leader_readers_[want] = std::make_unique<Reader<idl::AgentState>>(
      *participant_, StateTopic(want), lockstep ? kProfileStateReaderLockstep : kProfileStateReader,
      StateReaderQos(opt_.mode, timing_),
      [this, want, lockstep](const idl::AgentState& st, const eprosima::fastdds::dds::SampleInfo& info) {
        if (!info.valid_data || current_leader_.load() != want) return;
        const std::int64_t recv = RealNs();
        leader_received_total_.fetch_add(1);
        std::lock_guard<std::mutex> lock(in_.mu);
        ++in_.leader_received;
        auto s = FromIdl(st);
        if (!s) {
          ++in_.leader_malformed;
          return;
        }
        if (st.stamp_ns() > 0 && in_.latency_ns.size() < in_.latency_ns.capacity()) {
          in_.latency_ns.push_back(recv - st.stamp_ns());
        }
        LeaderMsg m{*s, st.mission_id(), st.stamp_ns()};
        if (lockstep) {
          in_.lockstep_samples[s->seq] = m;
        } else {
          if (in_.leader.size() >= kMaxPendingLeaderSamples) {
            in_.leader.pop_front();
            ++in_.leader_overflow;
          }
          in_.leader.push_back(m);
        }
        in_.cv.notify_all();
      },
      ev);
  const std::int64_t ms = (MonoNs() - t0) / 1'000'000;
  std::lock_guard<std::mutex> lock(in_.mu);
  in_.events.push_back(Info("following agent " + std::to_string(want) + " on " + StateTopic(want) +
                            (ms > 5 ? " (creating the reader took " + std::to_string(ms) + " ms)" : "")));
  in_.cv.notify_all();
}

}  // namespace swarm::dds
