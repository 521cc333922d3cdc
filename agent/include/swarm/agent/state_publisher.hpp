// The real-time agents' publisher thread: the control loop hands each agent's state samples
// and announce to it and never waits on a DDS write (docs/agents.md "The real-time loop").
// One thread serves every agent of a host, one slot per agent.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "swarm/idl/swarm.h"

namespace swarm::agent {

/// Per agent, a bounded queue of state samples (`state_depth` of them) and one announce slot:
/// Offer* copies the sample in under a mutex (no allocation: the queue's storage is made up
/// front and AgentState is a fixed-size type), and the publisher thread writes them, oldest
/// first. When an agent's queue is full the oldest waiting sample is dropped and counted as
/// superseded, so the newest sample is always written and nothing queues without bound; with
/// depth 1 the latest sample wins. A new announce replaces one still waiting (superseded).
/// Offers wake the thread unless told not to (a host offers all of its agents' samples, then
/// calls Wake() once). Stop() writes what is still queued, then joins.
class StatePublisher {
 public:
  /// Writes one sample of agent slot `slot`; false if DDS refused it. Publisher thread only.
  using StateSink = std::function<bool(std::size_t slot, idl::AgentState&)>;
  using AnnounceSink = std::function<bool(std::size_t slot, idl::AgentAnnounce&)>;
  /// Writes the host's neighbour batch (swarm/host_states). Publisher thread only.
  using BatchSink = std::function<bool(idl::HostStates&)>;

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
  struct BatchStats {
    std::uint64_t written = 0, superseded = 0, failed = 0;
  };

  /// `period_ns`: the publish period (a write longer than it is slow); `slots`: agents served;
  /// `state_depth` (>= 1): state samples an agent may have waiting.
  StatePublisher(std::int64_t period_ns, std::size_t slots, std::size_t state_depth, StateSink state,
                 AnnounceSink announce, BatchSink batch = {});
  ~StatePublisher();
  StatePublisher(const StatePublisher&) = delete;
  StatePublisher& operator=(const StatePublisher&) = delete;

  void OfferState(std::size_t slot, const idl::AgentState& s, bool wake = true);
  void OfferAnnounce(std::size_t slot, const idl::AgentAnnounce& a, bool wake = true);
  /// The host's batch of its agents' states, written after the states of the same wake; a new
  /// one replaces one still waiting (superseded). Copied into storage kept between offers.
  void OfferBatch(const idl::HostStates& b, bool wake = true);
  /// Wakes the thread for what was offered with wake = false.
  void Wake();
  /// Writes what the slots hold, then stops and joins the thread (idempotent).
  void Stop();
  [[nodiscard]] Stats stats(std::size_t slot) const;
  [[nodiscard]] BatchStats batch_stats() const;

 private:
  struct Slot {
    std::vector<idl::AgentState> states;  ///< a ring of state_depth_ samples
    std::size_t head = 0, count = 0;      ///< the oldest waiting sample, and how many wait
    idl::AgentAnnounce announce{};
    bool announce_full = false, queued = false;
    Stats stats;
  };
  static std::vector<Slot> MakeSlots(std::size_t slots, std::size_t depth);
  /// Marks `s` as holding something to write (once in the work list) and maybe wakes the thread.
  void Queue(std::size_t slot, Slot& s, bool wake);
  void Loop();

  const std::int64_t period_ns_;
  const std::size_t state_depth_;
  StateSink state_sink_;
  AnnounceSink announce_sink_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::vector<Slot> slots_;
  std::vector<std::size_t> work_;  ///< slots with something to write, in offer order
  BatchSink batch_sink_;
  idl::HostStates batch_{};
  bool batch_full_ = false;
  BatchStats batch_stats_{};
  bool stop_ = false;
  std::thread thread_;  // last: starts after everything above is constructed
};

}  // namespace swarm::agent
