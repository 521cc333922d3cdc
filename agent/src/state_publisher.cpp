// The publisher thread of the real-time agents (swarm/agent/state_publisher.hpp).
#include "swarm/agent/state_publisher.hpp"

#include <pthread.h>

#include <algorithm>
#include <stdexcept>
#include <utility>

#include "swarm/dds/clock.hpp"

namespace swarm::agent {

namespace {

std::size_t CheckedDepth(std::size_t depth) {
  if (depth == 0) throw std::invalid_argument("StatePublisher: state_depth must be at least 1");
  return depth;
}

}  // namespace

StatePublisher::StatePublisher(std::int64_t period_ns, std::size_t slots, std::size_t state_depth, StateSink state,
                               AnnounceSink announce, BatchSink batch)
    : period_ns_(period_ns),
      state_depth_(CheckedDepth(state_depth)),
      state_sink_(std::move(state)),
      announce_sink_(std::move(announce)),
      slots_(MakeSlots(slots, state_depth_)),
      batch_sink_(std::move(batch)),
      thread_([this] { Loop(); }) {
  work_.reserve(slots);
}

std::vector<StatePublisher::Slot> StatePublisher::MakeSlots(std::size_t slots, std::size_t depth) {
  std::vector<Slot> v(slots);
  for (Slot& s : v) s.states.resize(depth);
  return v;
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
  if (s.count == state_depth_) {  // full: the oldest waiting sample goes
    ++s.stats.state_superseded;
    s.head = (s.head + 1) % state_depth_;
    --s.count;
  }
  s.states[(s.head + s.count) % state_depth_] = st;
  ++s.count;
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

void StatePublisher::OfferBatch(const idl::HostStates& b, bool wake) {
  std::lock_guard<std::mutex> lock(mu_);
  if (batch_full_) ++batch_stats_.superseded;
  batch_ = b;
  batch_full_ = true;
  if (wake) cv_.notify_one();
}

StatePublisher::BatchStats StatePublisher::batch_stats() const {
  std::lock_guard<std::mutex> lock(mu_);
  return batch_stats_;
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
    std::size_t slot = 0;
    std::size_t states = 0;  // how many of `state` are taken
    bool has_announce = false;
    std::vector<idl::AgentState> state;
    std::vector<std::int64_t> state_ns;  // each write's duration
    std::vector<char> state_ok;          // and whether DDS took it
    idl::AgentAnnounce announce;
    std::int64_t announce_ns = 0;
  };
  std::vector<Taken> taken(slots_.size());
  for (Taken& t : taken) {
    t.state.resize(state_depth_);
    t.state_ns.resize(state_depth_);
    t.state_ok.resize(state_depth_);
  }
  std::vector<std::size_t> work;
  work.reserve(slots_.size());
  idl::HostStates batch;
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    cv_.wait(lock, [this] { return stop_ || !work_.empty() || batch_full_; });
    if (work_.empty() && !batch_full_) return;  // stopping, nothing left to write
    work.swap(work_);
    const bool has_batch = std::exchange(batch_full_, false);
    if (has_batch) batch = batch_;
    for (std::size_t k = 0; k < work.size(); ++k) {
      Slot& s = slots_[work[k]];
      Taken& t = taken[k];
      t.slot = work[k];
      t.states = s.count;
      for (std::size_t i = 0; i < s.count; ++i) t.state[i] = s.states[(s.head + i) % state_depth_];
      s.head = 0;
      s.count = 0;
      t.has_announce = std::exchange(s.announce_full, false);
      s.queued = false;
      if (t.has_announce) t.announce = s.announce;
    }
    lock.unlock();
    // The states first, oldest first: they are what followers steer by.
    for (std::size_t k = 0; k < work.size(); ++k) {
      Taken& t = taken[k];
      for (std::size_t i = 0; i < t.states; ++i) {
        const std::int64_t t0 = dds::MonoNs();
        t.state_ok[i] = state_sink_(t.slot, t.state[i]) ? 1 : 0;
        t.state_ns[i] = dds::MonoNs() - t0;
      }
    }
    const bool batch_ok = has_batch && batch_sink_ && batch_sink_(batch);
    for (std::size_t k = 0; k < work.size(); ++k) {
      Taken& t = taken[k];
      if (!t.has_announce) continue;
      const std::int64_t t0 = dds::MonoNs();
      announce_sink_(t.slot, t.announce);
      t.announce_ns = dds::MonoNs() - t0;
    }
    lock.lock();
    if (has_batch) {
      ++batch_stats_.written;
      if (!batch_ok) ++batch_stats_.failed;
    }
    for (std::size_t k = 0; k < work.size(); ++k) {
      const Taken& t = taken[k];
      Stats& st = slots_[t.slot].stats;
      for (std::size_t i = 0; i < t.states; ++i) {
        const std::int64_t ns = t.state_ns[i];
        ++st.state_written;
        if (t.state_ok[i] == 0) ++st.state_write_failed;
        if (ns > period_ns_) ++st.state_write_slow;
        st.state_write_max_ns = std::max(st.state_write_max_ns, ns);
        st.state_write_sum_ns += ns;
      }
      if (t.has_announce) {
        ++st.announce_written;
        st.announce_write_max_ns = std::max(st.announce_write_max_ns, t.announce_ns);
      }
    }
    work.clear();
  }
}

}  // namespace swarm::agent
