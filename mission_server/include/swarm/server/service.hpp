// The mission service: everything the REST API does, without HTTP. It owns the registry,
// runs missions one at a time in submission order (the DDS mission topic holds one current
// mission), records their telemetry, computes their metrics and feeds the telemetry streams.
//
// Threads: DDS listeners call the On* inputs, which only enqueue; one worker thread drains
// the queue and does everything else (state machine, recording, metrics, batching at the
// SSE rate); HTTP threads call the API methods. Lifecycle of a mission:
//   pending (queued; dispatched = published with a start time ~2 s ahead)
//   -> running (at its start time) -> completed | aborted | failed
//   and, after a server restart, interrupted if no agent is still flying it.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "swarm/core/agent_sample.hpp"
#include "swarm/dds/convert.hpp"
#include "swarm/dds/health.hpp"
#include "swarm/server/api_error.hpp"
#include "swarm/server/registry.hpp"
#include "swarm/server/storage.hpp"
#include "swarm/server/telemetry_hub.hpp"

namespace swarm::server {

struct ServiceOptions {
  std::filesystem::path data_dir = "data";  ///< registry.sqlite3 and logs/<id>.swarmlog
  double start_delay_s = 2.0;               ///< mission time 0 is this long after dispatch
  double batch_rate_hz = 25.0;              ///< SSE telemetry batches per second
  double agent_timeout_s = 3.0;             ///< an agent silent this long (announce and state) is lost
  double stale_s = 0.5;                     ///< a sample this old is shown with status "lost" in batches
  double recover_timeout_s = 5.0;           ///< after a restart: wait this long for the agents' samples
  double complete_grace_s = 3.0;            ///< after the duration: wait this long for the last samples
  double no_telemetry_fail_s = 5.0;         ///< running with no sample from any agent this long: failed
  double flush_period_s = 0.5;              ///< flight-log flush period (a crash loses at most this)
  double log_period_s = 0.01;               ///< the agents' publish period, written into the log header
  std::size_t sse_client_queue = 250;       ///< batches a client may lag before it is dropped (10 s)
  std::size_t sse_ring = 1500;              ///< batches kept for Last-Event-ID resume (60 s)
  int domain_id = 0;                        ///< reported by /health
  bool announce_binding = false;            ///< reported by /health (the DdsBridge applies it)
  std::string producer = "swarm_server";
  double storage_probe_s = 1.0;                             ///< how often the data directory is checked (storage.hpp)
  std::uint64_t min_free_bytes = std::uint64_t{256} << 10;  ///< less free space: the storage is "full"
  /// Retention (docs/server.md "Retention"): keep at most this many finished missions that are
  /// not pruned; 0: no bound on the count.
  std::int64_t retain_missions = 0;
  /// Retention: prune finished missions while the data directory holds more than this many
  /// bytes (DataDirBytes); 0: no bound on the size.
  std::uint64_t retain_bytes = 0;
};

/// "500M", "2G", "1048576": a byte count with an optional suffix K, M, G or T (powers of 1024,
/// case-insensitive, an optional trailing "B" or "iB"). nullopt: not such a count.
std::optional<std::uint64_t> ParseByteSize(std::string_view text);

/// What the service needs from the DDS side (swarm::server::DdsBridge; a fake in tests).
class Transport {
 public:
  virtual ~Transport() = default;
  /// Publishes on the mission topic (reliable, transient-local).
  virtual void PublishMission(const dds::MissionMessage& m) = 0;
  virtual void PublishCommand(dds::CommandKind kind, int target_id) = 0;
  /// Subscribes the state topic of this agent (idempotent; called from the worker thread).
  virtual void WatchAgent(int agent_id) = 0;
};

class MissionService {
 public:
  /// Opens (or creates) the registry in data_dir. Throws RegistryError.
  explicit MissionService(ServiceOptions options);
  ~MissionService();
  MissionService(const MissionService&) = delete;
  MissionService& operator=(const MissionService&) = delete;

  /// The transport must outlive Stop(). Call before Start().
  void SetTransport(Transport* transport);
  /// Recovers unfinished missions from the registry and starts the worker.
  void Start();
  /// Stops the worker; a running mission stays "running" in the registry (the agents keep
  /// flying it; a restarted server resumes it). Ends every telemetry stream. Idempotent.
  void Stop();

  // ---- DDS inputs (any thread; they only enqueue) ----
  void OnAnnounce(const dds::AgentHealth& h);
  /// The agent's announce instance is gone (its participant left).
  void OnAgentGone(int agent_id);
  /// An announce of this agent came from a participant not yet known to be it: subscribe its
  /// state topic (the announce itself is held by the bridge; DdsBridge::Binding).
  void OnAgentHeard(int agent_id);
  /// An announce was dropped by the announce binding.
  void OnAnnounceRejected();
  void OnSample(const core::AgentSample& s, std::uint64_t dds_mission_id, std::int64_t stamp_ns);
  /// A state sample that did not convert (bad enum on the wire).
  void OnMalformedSample();
  void OnQosIncompatible(std::string_view what);

  // ---- API (HTTP threads). Errors are thrown as ApiError. ----
  /// Validates and queues a mission: 201 body {"id", "status": "pending", ...}.
  nlohmann::json Submit(std::string_view body);
  nlohmann::json ListMissions(std::optional<MissionStatus> status, std::int64_t limit, std::int64_t offset);
  nlohmann::json GetMission(const std::string& id);
  nlohmann::json Abort(const std::string& id);
  /// A formation change of the running mission (its next revision, docs/api.md): 202 body
  /// {"mission_id", "revision", "at_s", "transition_s", "assign", "formation", "assignment"}.
  /// 404 unknown, 409 not running or a timing conflict, 422 an invalid change.
  nlohmann::json ChangeFormation(const std::string& id, std::string_view body);
  nlohmann::json Agents();
  nlohmann::json Health();
  /// Prometheus text of the service's metrics (the HTTP layer appends its own).
  std::string PrometheusText();

  /// Where a mission's telemetry comes from: a live stream, or (finished) its flight log.
  struct MissionTelemetry {
    std::string mission_id;
    std::shared_ptr<Subscription> live;  ///< null: replay `log`
    std::filesystem::path log;           ///< empty: nothing to replay
    std::string status_event;            ///< SSE text of the current status, sent first
  };
  MissionTelemetry OpenMissionTelemetry(const std::string& id, std::optional<std::uint64_t> last_event_id);
  /// The live stream of every agent. `first`, if given, receives the SSE text to send before
  /// the stream's events: a `separation` event for each pair of the running mission closer
  /// than its minimum now.
  std::shared_ptr<Subscription> OpenLiveTelemetry(std::optional<std::uint64_t> last_event_id,
                                                  std::string* first = nullptr);
  /// The flight log of a mission (throws ApiError 404 if none was recorded yet).
  std::filesystem::path LogFile(const std::string& id);
  [[nodiscard]] double batch_period_s() const { return 1.0 / opt_.batch_rate_hz; }
  [[nodiscard]] const ServiceOptions& options() const { return opt_; }
  [[nodiscard]] Registry& registry() { return *registry_; }
  /// The data directory's health: the last probe, or the last failed registry write.
  [[nodiscard]] StorageStatus Storage() const;
  /// Bytes of the files in the data directory (registry and flight logs), recursively.
  [[nodiscard]] std::uint64_t DataDirBytes() const;
  /// Missions pruned by the retention policy since the server started.
  [[nodiscard]] std::uint64_t pruned_total() const { return pruned_total_.load(); }

 private:
  struct Tracker;
  struct AgentInfo;
  struct SampleMsg {
    core::AgentSample s;
    std::uint64_t dds_mission_id;
    std::int64_t stamp_ns;
  };

  void Run();
  struct InboxBatch;
  void ProcessInbox(InboxBatch& in);
  void HandleSample(const SampleMsg& m, std::int64_t mono_ns);
  void Tick(std::int64_t real_ns, std::int64_t mono_ns);
  void DispatchNext(std::int64_t real_ns);
  void Recover();
  void EmitMissionBatches(std::int64_t real_ns);
  void EmitLiveBatch(std::int64_t real_ns, std::int64_t mono_ns);
  void Finish(MissionStatus st, const std::string& reason, std::int64_t real_ns);
  /// Sends and records the separation episodes the mission's metrics found since the last call.
  void PublishSeparation(Tracker& t, std::int64_t real_ns);
  /// SSE text: a `separation` event for each pair of the active mission (of this one, unless
  /// empty) in an episode now.
  std::string SeparationEventsLocked(const std::string& mission_id) const;
  /// Sends and records the avoidance events of the mission's agents since the last call.
  void PublishAvoidance(Tracker& t, std::int64_t real_ns);
  /// One event of `t` to its flight log, its stream and the live stream.
  void PublishSafetyEvent(Tracker& t, std::string_view name, double t_s, const std::string& data, std::int64_t real_ns);
  void PublishStatus(Tracker& t, MissionStatus st, const std::string& reason, std::int64_t real_ns);
  void Watch(int agent_id);
  bool AliveLocked(const AgentInfo& a, std::int64_t mono_ns) const;
  std::string AgentStateLocked(const AgentInfo& a, std::int64_t mono_ns) const;
  std::shared_ptr<TelemetryStream> StreamLocked(const std::string& mission_id);
  /// Mission agents alive that announce flying this mission (status flying, its DDS id).
  std::vector<int> AnnouncingFlyingLocked(const Tracker& t, std::int64_t mono_ns) const;
  /// Serves the mission again when a live agent of it announces an older revision than the
  /// one published a while ago (docs/server.md "Revisions").
  void ServeBehindAgentsLocked(Tracker& t, std::int64_t mono_ns);
  /// "; agent N did not fly it: its clock ..." for each agent of `t` that announces it waits
  /// for or refuses the mission for its clock (docs/agents.md "Clocks"); "" if none.
  std::string ClockNotesLocked(const Tracker& t) const;
  std::vector<int> MissingAgentsLocked(const std::vector<int>& ids, std::int64_t mono_ns) const;
  nlohmann::json MissionJsonLocked(const MissionRecord& r);
  std::filesystem::path LogPathOf(const std::string& id) const;
  /// A registry write of the worker: done now, or (the storage failing, or earlier writes
  /// still waiting) kept in order and applied when the storage is writable again.
  void StoreOrDefer(const std::string& what, std::function<void()> write);
  void ApplyDeferredLocked();
  /// A registry write failed: the storage state from its SQLite code and errno.
  void NoteStorageFailure(const RegistryError& e, const std::string& what);
  void SetStorage(StorageStatus st, bool from_probe);
  void ProbeLoop();
  [[noreturn]] void ThrowStorageError(const StorageStatus& st, const std::string& doing) const;
  // Retention (retention.cpp).
  [[nodiscard]] bool RetentionOn() const { return opt_.retain_missions > 0 || opt_.retain_bytes > 0; }
  /// Deletes the flight logs of tombstones left by a prune a crash cut short.
  void FinishInterruptedPrunes();
  /// One retention pass: the earliest finished missions become tombstones, then lose their
  /// flight logs, until both bounds hold. `at_start`: says what it will remove first.
  void Prune(bool at_start);
  /// One round of Prune; `announce`: log what it will remove before it does. Returns the
  /// missions pruned.
  std::size_t PruneRound(bool announce);
  /// A pruned mission: 410 "pruned" (docs/api.md).
  [[noreturn]] void ThrowPruned(const MissionRecord& rec) const;

  ServiceOptions opt_;
  std::unique_ptr<Registry> registry_;
  Transport* transport_ = nullptr;
  const std::int64_t boot_mono_ns_;

  // Inbox (DDS threads -> worker).
  struct InboxBatch {
    std::vector<SampleMsg> samples;
    std::vector<dds::AgentHealth> announces;
    std::vector<int> gone;
    std::vector<int> heard;  ///< OnAgentHeard
    void clear() {
      samples.clear();
      announces.clear();
      gone.clear();
      heard.clear();
    }
    void swap(InboxBatch& o) noexcept {
      samples.swap(o.samples);
      announces.swap(o.announces);
      gone.swap(o.gone);
      heard.swap(o.heard);
    }
  };
  struct Inbox : InboxBatch {
    std::mutex mu;
    std::condition_variable cv;
    bool wake = false;
  } in_;
  std::atomic<std::uint64_t> announces_rejected_{0};
  std::atomic<std::uint64_t> samples_received_{0};
  std::atomic<std::uint64_t> rejected_malformed_{0};
  std::atomic<std::uint64_t> rejected_overflow_{0};
  std::atomic<std::uint64_t> qos_incompatible_{0};

  // Worker state (mu_).
  mutable std::mutex mu_;
  std::map<int, std::unique_ptr<AgentInfo>> agents_;
  std::unique_ptr<Tracker> active_;
  std::map<std::string, std::shared_ptr<TelemetryStream>> streams_;  ///< per mission, until final
  TelemetryStream live_;
  std::uint64_t live_seq_ = 0;
  std::int64_t next_live_mono_ns_ = 0;
  bool dispatch_dirty_ = true;
  std::int64_t next_dispatch_check_mono_ns_ = 0;
  std::uint64_t last_dds_id_ = 0;
  std::map<std::string, std::uint64_t> rejected_;  ///< by reason (worker-side)
  std::uint64_t samples_other_mission_ = 0;
  std::uint64_t sample_gaps_ = 0;
  std::uint64_t batches_ = 0;
  std::uint64_t dropped_clients_closed_ = 0;  ///< of streams already closed
  std::uint64_t missions_started_ = 0;
  std::uint64_t missions_served_again_ = 0;  ///< re-publications to agents behind its revision
  std::uint64_t separation_violations_ = 0;  ///< episodes of a pair closer than the minimum
  std::uint64_t avoidance_episodes_ = 0;     ///< episodes of an agent's safety filter (all missions)

  // Storage health (storage_mu_); deferred writes (mu_, the worker's).
  mutable std::mutex storage_mu_;
  StorageStatus probe_;                       ///< the last probe
  std::optional<StorageStatus> write_error_;  ///< the last failed registry write, until writes work again
  std::uint64_t storage_failures_ = 0;        ///< times the storage stopped taking writes
  std::int64_t degraded_since_real_ns_ = 0;   ///< when it last did
  std::atomic<std::size_t> deferred_count_{0};
  std::deque<std::pair<std::string, std::function<void()>>> deferred_;
  std::int64_t next_deferred_try_mono_ns_ = 0;
  std::condition_variable probe_cv_;
  std::thread probe_thread_;

  // Retention (the worker's, and Start's before the worker runs).
  std::atomic<std::uint64_t> pruned_total_{0};
  std::uint64_t prune_seen_finals_ = 0;  ///< registry_->finals() at the last pass

  std::atomic<bool> stop_{false};
  bool started_ = false;
  std::thread worker_;
};

}  // namespace swarm::server
