// Clock offset exchanges on swarm/timesync (docs/agents.md "Clocks"). Whoever issues a
// mission (the mission server, swarm_ctl) sets its start time on its own CLOCK_REALTIME and
// runs a TimesyncServer, which answers every request; each agent process runs one
// TimesyncClient for all of its agents, which asks at a steady rate and keeps, per issuer,
// core's ClockOffsetEstimator (four stamps, the fastest of the last exchanges).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <thread>

#include "swarm/core/clock_offset.hpp"
#include "swarm/dds/endpoint.hpp"

namespace swarm::dds {

/// The name an issuer gives its clock on swarm/mission and swarm/timesync: "PROGRAM@HOST"
/// (the host's name: every process of one machine reads the same CLOCK_REALTIME, so a
/// restarted server is the same clock).
std::string IssuerName(std::string_view program);

/// The issuer's side: answers every request with the time it arrived (t2, taken in the DDS
/// listener) and the time of the answer (t3), written from a thread of its own: a write can
/// block (a shared-memory port of a killed peer), and the listener's thread also receives
/// the agents' state samples (the server's).
class TimesyncServer {
 public:
  /// Creates its endpoints on `p` and starts answering; throws DdsError.
  TimesyncServer(Participant& p, std::string issuer);
  ~TimesyncServer();
  TimesyncServer(const TimesyncServer&) = delete;
  TimesyncServer& operator=(const TimesyncServer&) = delete;

  [[nodiscard]] const std::string& issuer() const { return issuer_; }
  [[nodiscard]] std::uint64_t answered() const { return answered_.load(); }
  /// Requests dropped because kMaxPending were waiting (a flood).
  [[nodiscard]] std::uint64_t dropped() const { return dropped_.load(); }

 private:
  void Loop();

  static constexpr std::size_t kMaxPending = 256;
  std::string issuer_;
  std::atomic<std::uint64_t> answered_{0};
  std::atomic<std::uint64_t> dropped_{0};
  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::deque<idl::TimesyncResponse> pending_;  ///< requests received, t2 set (mu_)
  std::unique_ptr<Writer<idl::TimesyncResponse>> writer_;
  std::unique_ptr<Reader<idl::TimesyncRequest>> reader_;
  std::thread thread_;
};

struct TimesyncClientOptions {
  double period_s = 1.0;       ///< steady request period
  double fast_period_s = 0.1;  ///< while an issuer that is wanted has no estimate yet
  core::ClockOffsetParams estimator{};
};

/// The agent process's side. Thread-safe: Estimate and Want are called from the control
/// thread, responses arrive on a DDS thread, requests go out from its own thread.
class TimesyncClient {
 public:
  /// Creates its endpoints on `p` and starts asking; throws DdsError.
  explicit TimesyncClient(Participant& p, TimesyncClientOptions o = {});
  ~TimesyncClient();
  TimesyncClient(const TimesyncClient&) = delete;
  TimesyncClient& operator=(const TimesyncClient&) = delete;

  /// The estimate of `issuer`'s clock (the issuer's minus this process's), or none yet.
  [[nodiscard]] std::optional<core::ClockOffsetEstimate> Estimate(const std::string& issuer) const;
  /// Asks at the fast period until `issuer` has an estimate (a mission of it arrived).
  void Want(const std::string& issuer);

  struct Stats {
    std::uint64_t requests = 0;
    std::uint64_t responses = 0;  ///< to this process
    std::uint64_t refused = 0;    ///< inconsistent or too slow (ClockOffsetEstimator)
    std::uint64_t unmatched = 0;  ///< to this process, but for no request it sent (seq, t1)
  };
  [[nodiscard]] Stats stats() const;

 private:
  void Loop();
  void OnResponse(const idl::TimesyncResponse& r, std::int64_t t4_ns);

  static constexpr std::size_t kMaxIssuers = 16;  ///< estimators kept (the newest issuers)
  static constexpr std::size_t kSentKept = 64;    ///< requests whose response is still accepted

  TimesyncClientOptions o_;
  std::uint64_t requester_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;
  bool poke_ = false;  ///< ask now (Want)
  std::uint32_t seq_ = 0;
  std::map<std::uint32_t, std::int64_t> sent_;  ///< seq -> t1 of the recent requests
  struct PerIssuer {
    core::ClockOffsetEstimator estimator;
    std::int64_t last_ns = 0;  ///< t4 of its newest response (eviction order)
  };
  std::map<std::string, PerIssuer> issuers_;
  std::set<std::string> wanted_;
  Stats stats_;
  std::unique_ptr<Writer<idl::TimesyncRequest>> writer_;
  std::unique_ptr<Reader<idl::TimesyncResponse>> reader_;
  std::thread thread_;
};

}  // namespace swarm::dds
