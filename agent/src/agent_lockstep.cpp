// The lockstep loop: one frame of the clock topic at a time (docs/agents.md "Lockstep").
#include <chrono>

#include "agent_runner_impl.hpp"

namespace swarm::dds {

using core::AgentRole;

bool AgentRunner::Impl::FrameDueLocked() const {
  return ready_ && in_.clock && in_.clock->mission_id() == mission_id_ && in_.clock->frame() >= frame_;
}

int AgentRunner::Impl::RunLockstep(const std::atomic<bool>& stop) {
  const auto announce_ns = static_cast<std::int64_t>(opt_.announce_period_s * 1e9);
  while (!stop.load()) {
    {
      std::unique_lock<std::mutex> lock(in_.mu);
      in_.cv.wait_for(lock, std::chrono::milliseconds(20), [this] {
        return in_.mission || !in_.commands.empty() || !in_.events.empty() || !in_.lost_agents.empty() ||
               FrameDueLocked();
      });
    }
    Drain();
    // Ready once the mission is applied and its endpoints exist: the clock may start.
    if (mission_ && !ready_ && (core_->role() != AgentRole::kFollower || reader_for_.load() == core_->leader_id())) {
      ready_ = true;
      announce_now_ = true;
    }
    if (announce_now_ || MonoNs() - last_announce_ns_ >= announce_ns) Announce();
    if (!mission_ || !ready_) continue;
    // Run every frame that is due (the clock issues them one at a time).
    for (;;) {
      std::optional<idl::ClockFrame> f;
      {
        std::lock_guard<std::mutex> lock(in_.mu);
        if (FrameDueLocked()) f = in_.clock;
      }
      if (!f) break;
      if (f->frame() > frame_) {
        spdlog::error("agent {}: the lockstep clock is at frame {}, expected {} (joined a running clock?)",
                      opt_.agent_id, f->frame(), frame_);
        return kExitLockstepTimeout;
      }
      const std::uint64_t P = f->period_steps();
      // A follower needs exactly its leader's sample from step (n-1) P (one-sample delay).
      std::optional<LeaderMsg> leader;
      if (core_->role() == AgentRole::kFollower && frame_ > 0) {
        const std::uint64_t want = (frame_ - 1) * P;
        const auto until = std::chrono::steady_clock::now() +
                           std::chrono::milliseconds(static_cast<std::int64_t>(opt_.lockstep_timeout_s * 1e3));
        std::unique_lock<std::mutex> lock(in_.mu);
        for (;;) {
          auto it = in_.lockstep_samples.find(want);
          if (it != in_.lockstep_samples.end() && it->second.mission_id == mission_id_) {
            leader = it->second;
            in_.lockstep_samples.erase(in_.lockstep_samples.begin(), std::next(it));
            break;
          }
          if (stop.load()) return kExitOk;
          if (std::chrono::steady_clock::now() > until) {
            spdlog::error("agent {}: no sample of step {} from leader {} within {:.0f} s", opt_.agent_id, want,
                          core_->leader_id(), opt_.lockstep_timeout_s);
            return kExitLockstepTimeout;
          }
          in_.cv.wait_for(lock, std::chrono::milliseconds(20));
        }
      }
      for (std::uint64_t i = 0; i < P; ++i) {
        const AgentSample* offer = (i == 0 && leader) ? &leader->s : nullptr;
        const AgentSample& s = core_->Step(offer);
        ++steps_;
        if (core_->leader_losses() != losses_reported_) ReportLeaderLoss();
        if (i == 0) Publish(s);
      }
      idl::ClockAck ack;
      ack.agent_id(static_cast<std::uint16_t>(opt_.agent_id));
      ack.mission_id(mission_id_);
      ack.frame(frame_);
      ack_writer_->Write(ack);
      ++frame_;
      if (MonoNs() - last_announce_ns_ >= announce_ns) Announce();
      if (stop.load()) break;
    }
  }
  return kExitOk;
}

}  // namespace swarm::dds
