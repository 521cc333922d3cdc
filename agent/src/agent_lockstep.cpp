// The lockstep loop: one frame of the clock topic at a time (docs/agents.md "Lockstep"). A
// host runs the frame of every agent whose inputs are there, and waits for the others'.
#include <chrono>
#include <string>

#include "agent_runner_impl.hpp"

namespace swarm::agent {

using core::AgentRole;

bool HostedAgent::FrameDueLocked() const {
  return ready_ && in_.clock && in_.clock->mission_id() == mission_id_ && in_.clock->frame() >= frame_;
}

bool HostedAgent::LockstepWakeLocked() const {
  return in_.mission || !in_.commands.empty() || !in_.events.empty() || !in_.lost_agents.empty() || FrameDueLocked();
}

void HostedAgent::LockstepPoll() {
  Drain();
  // Ready once the mission is applied and its endpoints exist: the clock may start.
  if (mission_ && !ready_ && (core_->role() != AgentRole::kFollower || host_.HasLeaderReader(core_->leader_id()))) {
    ready_ = true;
    announce_now_ = true;
  }
  if (announce_now_ || dds::MonoNs() - last_announce_ns_ >= static_cast<std::int64_t>(opt_.announce_period_s * 1e9)) {
    Announce();
  }
}

HostedAgent::Frame HostedAgent::LockstepFrame(std::int64_t& waiting_since_ns) {
  if (!mission_ || !ready_) return Frame::kIdle;
  std::optional<idl::ClockFrame> f;
  {
    std::lock_guard<std::mutex> lock(in_.mu);
    if (FrameDueLocked()) f = in_.clock;
  }
  if (!f) return Frame::kIdle;
  if (f->frame() > frame_) {
    spdlog::error("agent {}: the lockstep clock is at frame {}, expected {} (joined a running clock?)", opt_.agent_id,
                  f->frame(), frame_);
    return Frame::kFailed;
  }
  const std::uint64_t P = f->period_steps();
  // Waits for an input, up to the lockstep timeout.
  auto wait = [&](const std::string& what) {
    const std::int64_t now = dds::MonoNs();
    if (waiting_since_ns == 0) waiting_since_ns = now;
    if (static_cast<double>(now - waiting_since_ns) * 1e-9 > opt_.lockstep_timeout_s) {
      spdlog::error("agent {}: {} within {:.0f} s", opt_.agent_id, what, opt_.lockstep_timeout_s);
      return Frame::kFailed;
    }
    return Frame::kWaiting;
  };
  // With collision avoidance, every agent's sample from step (n-1) P (as the leader's).
  const bool avoid = FliesAvoidance();
  neighbors_.clear();
  if (avoid && frame_ > 0) {
    std::size_t have = 0, want = 0;
    if (!CollectLockstepNeighbors((frame_ - 1) * P, have, want)) {
      return wait("only " + std::to_string(have) + " of the " + std::to_string(want) + " agents' samples of step " +
                  std::to_string((frame_ - 1) * P) + " (collision avoidance)");
    }
  }
  // A follower needs exactly its leader's sample from step (n-1) P (one-sample delay).
  std::optional<LeaderMsg> leader;
  if (core_->role() == AgentRole::kFollower && frame_ > 0) {
    const std::uint64_t want = (frame_ - 1) * P;
    {
      std::lock_guard<std::mutex> lock(in_.mu);
      auto it = in_.lockstep_samples.find(want);
      if (it != in_.lockstep_samples.end() && it->second.mission_id == mission_id_) {
        leader = it->second;
        in_.lockstep_samples.erase(in_.lockstep_samples.begin(), std::next(it));
      }
    }
    if (!leader) {
      return wait("no sample of step " + std::to_string(want) + " from leader " + std::to_string(core_->leader_id()));
    }
  }
  waiting_since_ns = 0;
  for (std::uint64_t i = 0; i < P; ++i) {
    const AgentSample* offer = (i == 0 && leader) ? &leader->s : nullptr;
    const AgentSample& s = core_->Step(offer, neighbors_);
    ++steps_;
    if (core_->leader_losses() != losses_reported_) ReportLeaderLoss();
    if (i == 0) {
      Publish(s);
      if (avoid) host_.AddLockstepSample(mission_id_, s);
    }
  }
  neighbor_step_ = frame_ * P;
  idl::ClockAck ack;
  ack.agent_id(static_cast<std::uint16_t>(opt_.agent_id));
  ack.mission_id(mission_id_);
  ack.frame(frame_);
  host_.ack_writer_->Write(ack);
  ++frame_;
  if (dds::MonoNs() - last_announce_ns_ >= static_cast<std::int64_t>(opt_.announce_period_s * 1e9)) Announce();
  return Frame::kRan;
}

int AgentRunner::Impl::RunLockstep(const std::atomic<bool>& stop) {
  using Frame = HostedAgent::Frame;
  std::vector<std::int64_t> waiting_since(agents_.size(), 0);
  while (!stop.load()) {
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait_for(lock, std::chrono::milliseconds(20), [this] {
        if (!events_.empty()) return true;
        for (const auto& a : agents_) {
          if (a->LockstepWakeLocked()) return true;
        }
        return false;
      });
    }
    LogEvents();
    for (auto& a : agents_) a->LockstepPoll();
    // Run every frame that is due (the clock issues them one at a time); a follower whose
    // leader's sample has not arrived yet waits while the others run.
    for (;;) {
      bool ran = false, waiting = false;
      for (std::size_t i = 0; i < agents_.size(); ++i) {
        switch (agents_[i]->LockstepFrame(waiting_since[i])) {
          case Frame::kFailed:
            return kExitLockstepTimeout;
          case Frame::kRan:
            ran = true;
            break;
          case Frame::kWaiting:
            waiting = true;
            break;
          case Frame::kIdle:
            break;
        }
      }
      if (stop.load()) return kExitOk;
      ForgetLockstepSteps();
      if (ran) continue;
      if (!waiting) break;
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait_for(lock, std::chrono::milliseconds(20));
    }
  }
  return kExitOk;
}

}  // namespace swarm::agent
