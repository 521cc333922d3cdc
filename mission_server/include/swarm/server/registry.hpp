// The mission registry: missions, their status history and final metrics in SQLite (WAL,
// synchronous=FULL so that a committed insert, i.e. a 201, survives a crash or power loss).
// The schema is versioned (table schema_version) and migrated forward at open.
// Thread-safe: one connection behind a mutex; every statement is prepared once and reused.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace swarm::server {

enum class MissionStatus : std::uint8_t { kPending, kRunning, kCompleted, kAborted, kFailed, kInterrupted };

inline constexpr std::array<MissionStatus, 6> kAllMissionStatuses{
    MissionStatus::kPending, MissionStatus::kRunning, MissionStatus::kCompleted,
    MissionStatus::kAborted, MissionStatus::kFailed,  MissionStatus::kInterrupted};

/// "pending", "running", "completed", "aborted", "failed", "interrupted".
std::string_view ToString(MissionStatus s);
std::optional<MissionStatus> ParseMissionStatus(std::string_view s);
/// completed, aborted, failed and interrupted never change again.
bool IsFinal(MissionStatus s);

struct MissionRecord {
  std::string id;        ///< "m-000001": server-assigned, never reused
  std::int64_t seq = 0;  ///< submission order
  std::string name;      ///< the mission's name
  MissionStatus status = MissionStatus::kPending;
  std::string mission_json;    ///< the effective mission, core::ToJson(mission).dump()
  std::vector<int> agent_ids;  ///< leader first, then the slots in order
  double duration_s = 0.0;
  std::uint64_t dds_mission_id = 0;  ///< id on the DDS mission topic; 0 until dispatched
  std::int64_t created_ns = 0;       ///< CLOCK_REALTIME of the submission
  std::int64_t start_ns = 0;         ///< CLOCK_REALTIME of mission time 0; 0 until dispatched
  std::int64_t ended_ns = 0;         ///< when it reached a final status; 0 before
  std::string reason;                ///< of the last status change
  std::string metrics_json;          ///< final metrics (metrics.json schema); "" until known
  std::uint32_t revision = 0;        ///< of mission_json: 0 as submitted, +1 per formation change
  /// When the retention policy pruned it (docs/server.md "Retention"); 0: not pruned. A
  /// pruned mission is a tombstone: its id, name, status, times and reason are kept, its
  /// mission, metrics, history, revisions and flight log are gone.
  std::int64_t pruned_ns = 0;
};

/// A formation change in flight (docs/missions.md "Revisions"): the revision it made, when it
/// was accepted, and the change as the API answered it (at_s, transition_s, assign, formation,
/// assignment).
struct RevisionRecord {
  std::uint32_t revision = 0;
  std::int64_t at_ns = 0;  ///< CLOCK_REALTIME of the request
  std::string change_json;
};

struct StatusChange {
  MissionStatus status = MissionStatus::kPending;
  std::int64_t at_ns = 0;
  std::string reason;
};

/// The database cannot be opened, is of a newer schema, or a statement failed.
class RegistryError : public std::runtime_error {
 public:
  explicit RegistryError(const std::string& what, int sqlite_code = 0, int sys_errno = 0)
      : std::runtime_error(what), sqlite_code_(sqlite_code), sys_errno_(sys_errno) {}
  /// SQLite's extended result code of the failed call (0: not an SQLite error).
  [[nodiscard]] int sqlite_code() const { return sqlite_code_; }
  /// The errno of the OS call that failed inside SQLite (0: none), e.g. ENOSPC, EROFS.
  [[nodiscard]] int sys_errno() const { return sys_errno_; }
  /// The storage is the cause: the disk is full, read-only or failing (not a logic error).
  [[nodiscard]] bool storage() const;

 private:
  int sqlite_code_;
  int sys_errno_;
};

class Registry {
 public:
  static constexpr int kSchemaVersion = 3;

  /// Opens or creates the database file and migrates it to kSchemaVersion. Throws
  /// RegistryError (also for a database written by a newer server).
  explicit Registry(const std::filesystem::path& db_file);
  ~Registry();
  Registry(const Registry&) = delete;
  Registry& operator=(const Registry&) = delete;

  /// Inserts a pending mission and its first history row in one durable transaction; returns
  /// the stored record (with its new id).
  MissionRecord Insert(std::string_view name, std::string_view mission_json, const std::vector<int>& agent_ids,
                       double duration_s, std::int64_t created_ns);
  /// The mission was handed to the agents: its DDS id and start time.
  void SetDispatched(const std::string& id, std::uint64_t dds_mission_id, std::int64_t start_ns);
  /// A status change (and its history row). A final status also sets ended_ns and, if
  /// metrics_json is given, the final metrics, in the same transaction.
  void SetStatus(const std::string& id, MissionStatus s, std::int64_t at_ns, std::string_view reason,
                 std::optional<std::string_view> metrics_json = std::nullopt);

  /// A new revision of a mission: its effective mission and the change, in one transaction.
  void AddRevision(const std::string& id, std::uint32_t revision, std::string_view mission_json, std::int64_t at_ns,
                   std::string_view change_json);
  /// The mission's revisions after the first, oldest first.
  [[nodiscard]] std::vector<RevisionRecord> Revisions(const std::string& id) const;
  [[nodiscard]] std::optional<MissionRecord> Get(const std::string& id) const;
  struct Page {
    std::vector<MissionRecord> items;  ///< newest first
    std::int64_t total = 0;            ///< matching missions in all pages
  };
  /// One page, newest first; `status` filters. Tombstones (pruned missions) are not listed.
  [[nodiscard]] Page List(std::optional<MissionStatus> status, std::int64_t limit, std::int64_t offset) const;
  [[nodiscard]] std::vector<StatusChange> History(const std::string& id) const;
  /// Pending and running missions, oldest first.
  [[nodiscard]] std::vector<MissionRecord> Unfinished() const;
  /// The oldest pending mission not dispatched yet (the head of the queue), if any.
  [[nodiscard]] std::optional<MissionRecord> NextPending() const;
  /// Missions by status, tombstones not counted.
  [[nodiscard]] std::map<MissionStatus, std::int64_t> CountByStatus() const;

  // ---- retention (docs/server.md "Retention") ----
  /// The ids of the finished missions that are not tombstones, the earliest finished first
  /// (ended_ns, then submission order).
  [[nodiscard]] std::vector<std::string> FinishedOldestFirst() const;
  /// Makes tombstones of these missions in one durable transaction: pruned_ns = at_ns, their
  /// mission, metrics, history and revisions deleted. Only finished missions that are not
  /// tombstones yet are changed (a pending or running one never is); returns their ids.
  std::vector<std::string> Tombstone(const std::vector<std::string>& ids, std::int64_t at_ns);
  [[nodiscard]] std::int64_t TombstoneCount() const;
  /// Copies the write-ahead log into the database file and truncates it (best effort: a
  /// reader in the way leaves it for the next time).
  void Checkpoint();
  /// Final statuses stored since the registry was opened (SetStatus): the retention pass
  /// looks at the registry again when this changes.
  [[nodiscard]] std::uint64_t finals() const { return finals_.load(); }
  [[nodiscard]] int schema_version() const;
  [[nodiscard]] const std::filesystem::path& file() const { return file_; }

 private:
  struct Impl;
  std::filesystem::path file_;
  std::unique_ptr<Impl> impl_;
  std::atomic<std::uint64_t> finals_{0};
};

/// "m-000001" for seq 1.
std::string MissionIdOf(std::int64_t seq);

}  // namespace swarm::server
