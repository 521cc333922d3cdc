// Leader state readers: one per leader id for all of a host's followers, created on the io
// thread, their samples and QoS signals handed to every hosted agent that follows that leader.
#include <pthread.h>

#include <string_view>

#include "agent_runner_impl.hpp"

namespace swarm::agent {

using core::AgentRole;
using detail::kMaxPendingLeaderSamples;

void HostedAgent::UpdateLeaderReader() {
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
  if (host_.HasLeaderReader(want)) {
    std::lock_guard<std::mutex> lock(in_.mu);
    in_.events.push_back(Info("following agent " + std::to_string(want) + " on " + dds::StateTopic(want)));
    return;
  }
  // Creating a reader sends discovery data to every participant, and Fast DDS's shared-memory
  // transport can block for up to a second on the port of one that was just killed (its
  // health check). So readers are created off the control thread; meanwhile the follower
  // holds its position (core: no leader sample yet).
  host_.WantLeaderReader(want);
}

void HostedAgent::OnLeaderSampleLocked(const idl::AgentState& st, const std::optional<AgentSample>& s,
                                       std::int64_t recv_ns, bool lockstep) {
  leader_received_total_.fetch_add(1);
  ++in_.leader_received;
  if (!s) {
    ++in_.leader_malformed;
    return;
  }
  if (st.stamp_ns() > 0) in_.latency_ns.Add(recv_ns - st.stamp_ns());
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
}

void HostedAgent::OnLeaderLiveliness(int alive) {
  if (alive == 0) liveliness_lost_mono_.store(dds::MonoNs());
  liveliness_lost_at_.store(alive == 0 ? leader_received_total_.load() : kNoLivelinessLoss);
}

void HostedAgent::OnLeaderDeadlineMissedLocked() {
  if (count_dds_deadline_.load()) ++in_.dds_deadline_missed;
}

void AgentRunner::Impl::WantLeaderReader(int agent_id) {
  std::lock_guard<std::mutex> lock(io_mu_);
  io_want_.push_back(agent_id);
  io_cv_.notify_all();
}

bool AgentRunner::Impl::HasLeaderReader(int agent_id) const {
  std::lock_guard<std::mutex> lock(io_mu_);
  return io_ready_.count(agent_id) != 0;
}

void AgentRunner::Impl::IoLoop() {
  pthread_setname_np(pthread_self(), "swarm-io");
  for (;;) {
    int want = -1;
    {
      std::unique_lock<std::mutex> lock(io_mu_);
      io_cv_.wait(lock, [this] { return io_stop_ || !io_want_.empty(); });
      if (io_stop_) return;
      want = io_want_.front();
      io_want_.pop_front();
    }
    if (leader_readers_.count(want) == 0) {
      try {
        CreateLeaderReader(want);
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(mu_);
        events_.push_back(HostedAgent::Warn("cannot subscribe to agent " + std::to_string(want) + ": " + e.what()));
        continue;
      }
    }
    std::lock_guard<std::mutex> lock(io_mu_);
    io_ready_.insert(want);
  }
}

void AgentRunner::Impl::CreateLeaderReader(int want) {
  dds::EndpointEvents ev;
  ev.on_incompatible_qos = [this, want](std::string_view policy) {
    std::lock_guard<std::mutex> lock(mu_);
    for (auto& a : agents_) {
      if (a->current_leader_.load() == want) ++a->in_.qos_incompatible;
    }
    events_.push_back(HostedAgent::Warn("incompatible QoS with the state writer of agent " + std::to_string(want) +
                                        ": policy " + std::string(policy)));
  };
  ev.on_deadline_missed = [this, want](std::uint32_t) {
    std::lock_guard<std::mutex> lock(mu_);
    for (auto& a : agents_) {
      if (a->current_leader_.load() == want) a->OnLeaderDeadlineMissedLocked();
    }
  };
  ev.on_liveliness_changed = [this, want](int alive, int /*not_alive*/) {
    for (auto& a : agents_) {
      if (a->current_leader_.load() == want) a->OnLeaderLiveliness(alive);
    }
  };
  const bool lockstep = opt_.mode == dds::Mode::kLockstep;
  const std::int64_t t0 = dds::MonoNs();
  leader_readers_[want] = std::make_unique<dds::Reader<idl::AgentState>>(
      *participant_, dds::StateTopic(want), lockstep ? dds::kProfileStateReaderLockstep : dds::kProfileStateReader,
      dds::StateReaderQos(opt_.mode, timing_),
      [this, want, lockstep](const idl::AgentState& st, const eprosima::fastdds::dds::SampleInfo& info) {
        if (!info.valid_data) return;
        const std::int64_t recv = dds::RealNs();
        const auto s = dds::FromIdl(st);  // once, for every follower of this leader
        std::lock_guard<std::mutex> lock(mu_);
        bool any = false;
        for (auto& a : agents_) {
          if (a->current_leader_.load() != want) continue;
          a->OnLeaderSampleLocked(st, s, recv, lockstep);
          any = true;
        }
        if (any) cv_.notify_all();
      },
      ev);
  const std::int64_t ms = (dds::MonoNs() - t0) / 1'000'000;
  std::lock_guard<std::mutex> lock(mu_);
  for (auto& a : agents_) {
    if (a->current_leader_.load() != want) continue;
    a->in_.events.push_back(
        HostedAgent::Info("following agent " + std::to_string(want) + " on " + dds::StateTopic(want) +
                          (ms > 5 ? " (creating the reader took " + std::to_string(ms) + " ms)" : "")));
  }
  cv_.notify_all();
}

}  // namespace swarm::agent
