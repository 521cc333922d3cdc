// The publisher thread of the real-time agents (swarm/dds/state_publisher.hpp).
#include "swarm/dds/state_publisher.hpp"

#include <pthread.h>

#include <algorithm>
#include <stdexcept>
#include <utility>

#include "swarm/dds/clock.hpp"

namespace swarm::dds {

StatePublisher::StatePublisher(std::int64_t period_ns, std::size_t slots, StateSink state, AnnounceSink announce)
    : period_ns_(period_ns),
      state_sink_(std::move(state)),
      announce_sink_(std::move(announce)),
      slots_(slots),
      thread_([this] { Loop(); }) {
  work_.reserve(slots);
}

StatePublisher::~StatePublisher() { Stop(); }

void StatePublisher::Queue(std::size_t slot, Slot& s, bool wake) {
  if (!s.queued) {
    s.queued = true;
    work_.push_back(slot);
  }
  if (wake) cv_.notify_one();
}

void StatePublisher::OfferState(std::size_t slot, const idl::AgentState& st, bool wake) {
  std::lock_guard<std::mutex> lock(mu_);
  Slot& s = slots_.at(slot);
  if (s.state_full) ++s.stats.state_superseded;
  s.state = st;
  s.state_full = true;
  Queue(slot, s, wake);
}

void StatePublisher::OfferAnnounce(std::size_t slot, const idl::AgentAnnounce& a, bool wake) {
  std::lock_guard<std::mutex> lock(mu_);
  Slot& s = slots_.at(slot);
  if (s.announce_full) ++s.stats.announce_superseded;
  s.announce = a;
  s.announce_full = true;
  Queue(slot, s, wake);
}

void StatePublisher::Wake() { cv_.notify_one(); }

void StatePublisher::Stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_one();
  if (thread_.joinable()) thread_.join();
}

StatePublisher::Stats StatePublisher::stats(std::size_t slot) const {
  std::lock_guard<std::mutex> lock(mu_);
  return slots_.at(slot).stats;
}

void StatePublisher::Loop() {
  pthread_setname_np(pthread_self(), "swarm-publish");  // for per-thread profiles (top -H)
  // The thread's own copies: the loop may refill a slot while a write is under way.
  struct Taken {
    std::size_t slot;
    bool has_state, has_announce;
    idl::AgentState state;
    idl::AgentAnnounce announce;
    std::int64_t state_ns = 0, announce_ns = 0;
    bool state_ok = true;
  };
  std::vector<Taken> taken(slots_.size());
  std::vector<std::size_t> work;
  work.reserve(slots_.size());
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    cv_.wait(lock, [this] { return stop_ || !work_.empty(); });
    if (work_.empty()) return;  // stopping, nothing left to write
    work.swap(work_);
    for (std::size_t k = 0; k < work.size(); ++k) {
      Slot& s = slots_[work[k]];
      Taken& t = taken[k];
      t.slot = work[k];
      t.has_state = std::exchange(s.state_full, false);
      t.has_announce = std::exchange(s.announce_full, false);
      s.queued = false;
      if (t.has_state) t.state = s.state;
      if (t.has_announce) t.announce = s.announce;
    }
    lock.unlock();
    // The states first: they are what followers steer by.
    for (std::size_t k = 0; k < work.size(); ++k) {
      Taken& t = taken[k];
      if (!t.has_state) continue;
      const std::int64_t t0 = MonoNs();
      t.state_ok = state_sink_(t.slot, t.state);
      t.state_ns = MonoNs() - t0;
    }
    for (std::size_t k = 0; k < work.size(); ++k) {
      Taken& t = taken[k];
      if (!t.has_announce) continue;
      const std::int64_t t0 = MonoNs();
      announce_sink_(t.slot, t.announce);
      t.announce_ns = MonoNs() - t0;
    }
    lock.lock();
    for (std::size_t k = 0; k < work.size(); ++k) {
      const Taken& t = taken[k];
      Stats& st = slots_[t.slot].stats;
      if (t.has_state) {
        ++st.state_written;
        if (!t.state_ok) ++st.state_write_failed;
        if (t.state_ns > period_ns_) ++st.state_write_slow;
        st.state_write_max_ns = std::max(st.state_write_max_ns, t.state_ns);
        st.state_write_sum_ns += t.state_ns;
      }
      if (t.has_announce) {
        ++st.announce_written;
        st.announce_write_max_ns = std::max(st.announce_write_max_ns, t.announce_ns);
      }
    }
    work.clear();
  }
}

}  // namespace swarm::dds
