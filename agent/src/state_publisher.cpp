// The publisher thread of the real-time agent (swarm/dds/state_publisher.hpp).
#include "swarm/dds/state_publisher.hpp"

#include <algorithm>
#include <utility>

#include "swarm/dds/clock.hpp"

namespace swarm::dds {

StatePublisher::StatePublisher(std::int64_t period_ns, StateSink state, AnnounceSink announce)
    : period_ns_(period_ns),
      state_sink_(std::move(state)),
      announce_sink_(std::move(announce)),
      thread_([this] { Loop(); }) {}

StatePublisher::~StatePublisher() { Stop(); }

template <typename T>
void StatePublisher::Offer(T& slot, bool& full, std::uint64_t& superseded, const T& sample) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (full) ++superseded;
    slot = sample;
    full = true;
  }
  cv_.notify_one();
}

void StatePublisher::OfferState(const idl::AgentState& s) {
  Offer(state_slot_, state_full_, stats_.state_superseded, s);
}
void StatePublisher::OfferAnnounce(const idl::AgentAnnounce& a) {
  Offer(announce_slot_, announce_full_, stats_.announce_superseded, a);
}

void StatePublisher::Stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_one();
  if (thread_.joinable()) thread_.join();
}

StatePublisher::Stats StatePublisher::stats() const {
  std::lock_guard<std::mutex> lock(mu_);
  return stats_;
}

void StatePublisher::Loop() {
  // The thread's own copies: the loop may refill a slot while a write is under way.
  idl::AgentState state{};
  idl::AgentAnnounce announce{};
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    cv_.wait(lock, [this] { return stop_ || state_full_ || announce_full_; });
    if (!state_full_ && !announce_full_) return;  // stopping, nothing left to write
    const bool has_state = std::exchange(state_full_, false);
    const bool has_announce = std::exchange(announce_full_, false);
    if (has_state) state = state_slot_;
    if (has_announce) announce = announce_slot_;
    lock.unlock();
    // The state first: it is what followers steer by.
    std::int64_t state_ns = 0, announce_ns = 0;
    bool state_ok = true;
    if (has_state) {
      const std::int64_t t0 = MonoNs();
      state_ok = state_sink_(state);
      state_ns = MonoNs() - t0;
    }
    if (has_announce) {
      const std::int64_t t0 = MonoNs();
      announce_sink_(announce);
      announce_ns = MonoNs() - t0;
    }
    lock.lock();
    if (has_state) {
      ++stats_.state_written;
      if (!state_ok) ++stats_.state_write_failed;
      if (state_ns > period_ns_) ++stats_.state_write_slow;
      stats_.state_write_max_ns = std::max(stats_.state_write_max_ns, state_ns);
      stats_.state_write_sum_ns += state_ns;
    }
    if (has_announce) {
      ++stats_.announce_written;
      stats_.announce_write_max_ns = std::max(stats_.announce_write_max_ns, announce_ns);
    }
  }
}

}  // namespace swarm::dds
