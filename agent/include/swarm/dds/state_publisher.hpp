// The real-time agent's publisher thread: the control loop hands its newest state sample and
// announce to it and never waits on a DDS write (docs/agents.md "The real-time loop").
#pragma once

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>

#include "swarm/idl/swarm.h"

namespace swarm::dds {

/// One slot per writer, latest sample wins: Offer* copies the sample into the slot under a
/// mutex (no allocation for AgentState, a fixed-size type) and wakes the publisher thread,
/// which writes it. A sample still in its slot when the next one is offered is replaced and
/// counted as superseded; nothing queues. Stop() writes what is still in the slots, then joins.
class StatePublisher {
 public:
  /// Writes one sample; false if DDS refused it. Called on the publisher thread only.
  using StateSink = std::function<bool(idl::AgentState&)>;
  using AnnounceSink = std::function<bool(idl::AgentAnnounce&)>;

  struct Stats {
    std::uint64_t state_written = 0;       ///< state writes done (including refused ones)
    std::uint64_t state_superseded = 0;    ///< state samples replaced before they were written
    std::uint64_t state_write_failed = 0;  ///< state writes DDS refused
    std::uint64_t state_write_slow = 0;    ///< state writes that took longer than one period
    std::int64_t state_write_max_ns = 0;   ///< longest state write
    std::int64_t state_write_sum_ns = 0;
    std::uint64_t announce_written = 0;
    std::uint64_t announce_superseded = 0;
    std::int64_t announce_write_max_ns = 0;
  };

  /// `period_ns`: the publish period (a write longer than it is slow).
  StatePublisher(std::int64_t period_ns, StateSink state, AnnounceSink announce);
  ~StatePublisher();
  StatePublisher(const StatePublisher&) = delete;
  StatePublisher& operator=(const StatePublisher&) = delete;

  void OfferState(const idl::AgentState& s);
  void OfferAnnounce(const idl::AgentAnnounce& a);
  /// Writes what the slots hold, then stops and joins the thread (idempotent).
  void Stop();
  [[nodiscard]] Stats stats() const;

 private:
  /// Puts `sample` into `slot` (counting the one it replaces) and wakes the thread.
  template <typename T>
  void Offer(T& slot, bool& full, std::uint64_t& superseded, const T& sample);
  void Loop();

  const std::int64_t period_ns_;
  StateSink state_sink_;
  AnnounceSink announce_sink_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  idl::AgentState state_slot_{};
  idl::AgentAnnounce announce_slot_{};
  bool state_full_ = false, announce_full_ = false, stop_ = false;
  Stats stats_;
  std::thread thread_;  // last: starts after everything above is constructed
};

}  // namespace swarm::dds
