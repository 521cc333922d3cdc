// The real-time loop: wake on the mission's grid, drain the inbox, step core up to now.
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <vector>

#include "agent_runner_impl.hpp"

namespace swarm::agent {

using core::AgentRole;
using core::AgentSample;
using core::AgentStatus;

namespace {

/// Sleeps until the absolute monotonic time, or until `stop` (signals interrupt the sleep).
void SleepUntil(std::int64_t mono_ns, const std::atomic<bool>& stop) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(mono_ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(mono_ns % 1'000'000'000);
  while (!stop.load(std::memory_order_relaxed) &&
         clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

}  // namespace

const AgentSample* HostedAgent::NextLeaderSample(double t_s, double t_target_s) {
  if (pending_.empty()) return nullptr;
  const double ts = pending_.front().s.t_s;
  // Not before its time if it lies within this wake (the follower is catching up); anything
  // beyond now or non-finite is offered at once for core's estimator to judge.
  if (ts > t_s && ts <= t_target_s) return nullptr;
  offer_ = pending_.front();
  pending_.pop_front();
  return &offer_.s;
}

void HostedAgent::StepTo(double t_target_s) {
  const AgentSample* last = nullptr;
  // At most 2 s of simulated time per wake (a few ms of CPU): a process far behind (a late
  // join, a long stall) catches up over several wakes instead of hogging a core, which
  // matters under SCHED_FIFO.
  int budget = 2000;
  while (core_->time_s() <= t_target_s + 1e-9 && budget-- > 0) {
    const double t = core_->time_s();
    const bool follower = core_->role() == AgentRole::kFollower && core_->status() == AgentStatus::kFlying;
    const AgentSample* offer = follower ? NextLeaderSample(t, t_target_s) : nullptr;
    last = &core_->Step(offer, neighbors_);
    ++steps_;
    const bool flying_follower = core_->role() == AgentRole::kFollower && core_->status() == AgentStatus::kFlying;
    count_dds_deadline_.store(flying_follower && core_->leader_estimator().has_sample(), std::memory_order_relaxed);
    if (core_->leader_losses() != losses_reported_) ReportLeaderLoss();
    if (flying_follower && core_->supervisor().waiting_on_announced_leader() && log_waiting_()) {
      spdlog::warn(
          "agent {}: no sample of leader {} {:.1f} s into the mission, but it announces itself: waiting "
          "for its state topic to match",
          opt_.agent_id, core_->leader_id(), core_->time_s());
    }
    if (flying_follower && core_->supervisor().waiting_on_discovered_leader() && log_waiting_()) {
      spdlog::warn(
          "agent {}: no sample nor announce of leader {} {:.1f} s into the mission, but its participant is "
          "alive: waiting for endpoint discovery (at most {:.0f} s past the grace)",
          opt_.agent_id, core_->leader_id(), core_->time_s(), core_->supervisor().params().discovered_wait_s);
    }
    if (current_leader_.load() != (core_->role() == AgentRole::kFollower ? core_->leader_id() : -1)) {
      UpdateLeaderReader();
    }
  }
  // Publish once caught up: a sample from the middle of a long catch-up is already history.
  if (last != nullptr && core_->time_s() > t_target_s - timing_.publish_period_s) {
    Publish(*last);
    last_ = *last;
    has_last_ = true;
  }
}

bool HostedAgent::WaitForLeaderCatchUp(double t_target_s) {
  // After a stall of the whole machine the leader wakes at the same moment and publishes its
  // caught-up sample within a millisecond or so: wait up to half a period for it.
  if (!core_->has_mission() || core_->role() != AgentRole::kFollower || core_->status() != AgentStatus::kFlying) {
    return false;
  }
  const auto until = std::chrono::steady_clock::now() + std::chrono::nanoseconds(period_ns_ / 2);
  const double fresh = t_target_s - timing_.publish_period_s;
  std::unique_lock<std::mutex> lock(in_.mu);
  in_.cv.wait_until(lock, until, [&] {
    for (const LeaderMsg& m : in_.leader) {
      if (m.s.t_s >= fresh) return true;
    }
    return false;
  });
  return true;
}

std::int64_t HostedAgent::RealtimeWake(std::int64_t due, std::int64_t now, bool& may_wait) {
  ++wakes_;
  if (now - due > period_ns_) {
    ++overruns_;
    if (log_late_()) {
      spdlog::warn("agent {}: loop overrun, woke {:.1f} ms late ({} overruns so far)", opt_.agent_id,
                   static_cast<double>(now - due) * 1e-6, overruns_);
    }
    // Let the DDS receive threads deliver what arrived while this process was stalled (once
    // per host wake: a host's agents were stalled together).
    if (may_wait && WaitForLeaderCatchUp(static_cast<double>(now - mono0_ns_) * 1e-9)) may_wait = false;
  }
  Drain();
  const std::int64_t t_drained = dds::MonoNs();
  const double t_target = static_cast<double>(now - mono0_ns_) * 1e-9;
  write_ns_ = 0;
  CollectNeighbors();
  if (t_target >= 0.0) StepTo(t_target);
  const std::int64_t t_stepped = dds::MonoNs();
  if (announce_now_ || now - last_announce_ns_ >= static_cast<std::int64_t>(opt_.announce_period_s * 1e9)) {
    Announce();
  }
  const std::int64_t t_done = dds::MonoNs();
  const std::int64_t work = t_done - now;
  work_max_ns_ = std::max(work_max_ns_, work);
  work_sum_ns_ += work;
  write_sum_ns_ += write_ns_;
  if (work > period_ns_ / 2 && log_slow_()) {
    spdlog::warn(
        "agent {}: slow loop iteration {:.1f} ms (inbox {:.1f}, steps {:.1f} incl. state hand-off {:.1f}, "
        "announce {:.1f})",
        opt_.agent_id, static_cast<double>(work) * 1e-6, static_cast<double>(t_drained - now) * 1e-6,
        static_cast<double>(t_stepped - t_drained) * 1e-6, static_cast<double>(write_ns_) * 1e-6,
        static_cast<double>(t_done - t_stepped) * 1e-6);
  }
  // Next wake: on the mission's grid (mission time 0 + phase + k periods).
  const std::int64_t base = mono0_ns_ + phase_ns_;
  const std::int64_t k = (now - base) >= 0 ? (now - base) / period_ns_ + 1 : -((base - now) / period_ns_);
  std::int64_t next = base + k * period_ns_;
  if (next <= now) next += period_ns_;
  return next;
}

int AgentRunner::Impl::RunRealtime(const std::atomic<bool>& stop) {
  // Each agent keeps its own wake grid (leaders on the period, followers half a period later);
  // the host sleeps until the earliest and wakes every agent that is due.
  std::vector<std::int64_t> next(agents_.size(), dds::MonoNs());
  while (!stop.load()) {
    SleepUntil(*std::min_element(next.begin(), next.end()), stop);
    if (stop.load()) break;
    const std::int64_t t0 = dds::MonoNs();
    ++host_wakes_;
    LogEvents();
    bool may_wait = true;
    const bool exchanging = Exchanging();
    if (exchanging) RefreshNeighbors();
    for (std::size_t i = 0; i < agents_.size(); ++i) {
      const std::int64_t now = dds::MonoNs();
      if (next[i] <= now) next[i] = agents_[i]->RealtimeWake(next[i], now, may_wait);
    }
    if (exchanging) PublishBatch();
    publisher_->Wake();  // one wake for every sample handed over in this iteration
    host_work_max_ns_ = std::max(host_work_max_ns_, dds::MonoNs() - t0);
  }
  return kExitOk;
}

}  // namespace swarm::agent
