#include "swarm/server/registry.hpp"

#include <sqlite3.h>

#include <array>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <unordered_map>
#include <utility>

namespace swarm::server {

bool RegistryError::storage() const {
  switch (sqlite_code_ & 0xff) {
    case SQLITE_FULL:
    case SQLITE_READONLY:
    case SQLITE_IOERR:
    case SQLITE_CANTOPEN:
    case SQLITE_PERM:
      return true;
    default:
      return sys_errno_ != 0;
  }
}

std::string_view ToString(MissionStatus s) {
  switch (s) {
    case MissionStatus::kPending:
      return "pending";
    case MissionStatus::kRunning:
      return "running";
    case MissionStatus::kCompleted:
      return "completed";
    case MissionStatus::kAborted:
      return "aborted";
    case MissionStatus::kFailed:
      return "failed";
    case MissionStatus::kInterrupted:
      return "interrupted";
  }
  return "unknown";
}

std::optional<MissionStatus> ParseMissionStatus(std::string_view s) {
  for (const MissionStatus m : kAllMissionStatuses) {
    if (ToString(m) == s) return m;
  }
  return std::nullopt;
}

bool IsFinal(MissionStatus s) { return s != MissionStatus::kPending && s != MissionStatus::kRunning; }

std::string MissionIdOf(std::int64_t seq) {
  std::array<char, 32> buf{};
  std::snprintf(buf.data(), buf.size(), "m-%06lld", static_cast<long long>(seq));
  return buf.data();
}

namespace {

// Migration i takes the database from version i to i + 1. Never edit one that has shipped:
// append a new one and bump Registry::kSchemaVersion.
constexpr std::array<const char*, 3> kMigrations{
    R"sql(
CREATE TABLE missions (
  seq            INTEGER PRIMARY KEY AUTOINCREMENT,
  id             TEXT UNIQUE,
  name           TEXT NOT NULL,
  status         TEXT NOT NULL,
  mission_json   TEXT NOT NULL,
  agent_ids      TEXT NOT NULL,
  duration_s     REAL NOT NULL,
  dds_mission_id INTEGER NOT NULL DEFAULT 0,
  created_ns     INTEGER NOT NULL,
  start_ns       INTEGER NOT NULL DEFAULT 0,
  ended_ns       INTEGER NOT NULL DEFAULT 0,
  reason         TEXT NOT NULL DEFAULT '',
  metrics_json   TEXT NOT NULL DEFAULT ''
);
CREATE INDEX missions_by_status ON missions(status, seq);
CREATE TABLE status_history (
  mission_seq INTEGER NOT NULL REFERENCES missions(seq),
  status      TEXT NOT NULL,
  at_ns       INTEGER NOT NULL,
  reason      TEXT NOT NULL DEFAULT ''
);
CREATE INDEX history_by_mission ON status_history(mission_seq);
)sql",
    // 1 -> 2: mission revisions (formation changes in flight, docs/missions.md "Revisions").
    R"sql(
ALTER TABLE missions ADD COLUMN revision INTEGER NOT NULL DEFAULT 0;
CREATE TABLE mission_revisions (
  mission_seq INTEGER NOT NULL REFERENCES missions(seq),
  revision    INTEGER NOT NULL,
  at_ns       INTEGER NOT NULL,
  change_json TEXT NOT NULL
);
CREATE INDEX revisions_by_mission ON mission_revisions(mission_seq);
)sql",
    // 2 -> 3: retention (docs/server.md "Retention"): a pruned mission keeps its row as a
    // tombstone (pruned_ns != 0) without its history, revisions, mission and metrics.
    R"sql(
ALTER TABLE missions ADD COLUMN pruned_ns INTEGER NOT NULL DEFAULT 0;
CREATE INDEX missions_by_end ON missions(pruned_ns, ended_ns, seq);
)sql"};
static_assert(kMigrations.size() == Registry::kSchemaVersion);

constexpr const char* kColumns =
    "seq, id, name, status, mission_json, agent_ids, duration_s, dds_mission_id, created_ns, start_ns, ended_ns, "
    "reason, metrics_json, revision, pruned_ns";

constexpr const char* kFinalList = "('completed', 'aborted', 'failed', 'interrupted')";

}  // namespace

struct Registry::Impl {
  sqlite3* db = nullptr;
  mutable std::mutex mu;
  mutable std::unordered_map<std::string, sqlite3_stmt*> stmts;

  ~Impl() {
    for (auto& [sql, st] : stmts) sqlite3_finalize(st);
    if (db != nullptr) sqlite3_close_v2(db);
  }

  [[noreturn]] void Fail(const std::string& what) const {
    throw RegistryError("registry: " + what + ": " + (db != nullptr ? sqlite3_errmsg(db) : "no database"),
                        db != nullptr ? sqlite3_extended_errcode(db) : 0, db != nullptr ? sqlite3_system_errno(db) : 0);
  }

  void Exec(const char* sql) const {
    char* err = nullptr;
    const int rc = sqlite3_exec(db, sql, nullptr, nullptr, &err);
    if (rc != SQLITE_OK) {
      const std::string msg = err != nullptr ? err : "?";
      sqlite3_free(err);
      throw RegistryError(std::string("registry: ") + msg, sqlite3_extended_errcode(db), sqlite3_system_errno(db));
    }
  }

  std::string PragmaText(const char* sql) const {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db, sql, -1, &st, nullptr) != SQLITE_OK) Fail(sql);
    std::string out;
    if (sqlite3_step(st) == SQLITE_ROW && sqlite3_column_text(st, 0) != nullptr) {
      out = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
    }
    sqlite3_finalize(st);
    return out;
  }

  /// A cached prepared statement, reset and with its bindings cleared.
  class Stmt {
   public:
    Stmt(const Impl& impl, const std::string& sql) : impl_(impl) {
      auto it = impl.stmts.find(sql);
      if (it == impl.stmts.end()) {
        sqlite3_stmt* st = nullptr;
        if (sqlite3_prepare_v2(impl.db, sql.c_str(), -1, &st, nullptr) != SQLITE_OK) impl.Fail("prepare " + sql);
        it = impl.stmts.emplace(sql, st).first;
      }
      st_ = it->second;
    }
    ~Stmt() {
      sqlite3_reset(st_);
      sqlite3_clear_bindings(st_);
    }
    Stmt(const Stmt&) = delete;
    Stmt& operator=(const Stmt&) = delete;

    Stmt& Bind(int i, std::int64_t v) {
      Check(sqlite3_bind_int64(st_, i, v));
      return *this;
    }
    Stmt& Bind(int i, double v) {
      Check(sqlite3_bind_double(st_, i, v));
      return *this;
    }
    Stmt& Bind(int i, std::string_view v) {
      Check(sqlite3_bind_text(st_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
      return *this;
    }
    /// true: a row is available.
    bool Step() {
      const int rc = sqlite3_step(st_);
      if (rc == SQLITE_ROW) return true;
      if (rc == SQLITE_DONE) return false;
      impl_.Fail("step");
    }
    void Run() {
      while (Step()) {
      }
    }
    [[nodiscard]] std::int64_t Int(int col) const { return sqlite3_column_int64(st_, col); }
    [[nodiscard]] double Real(int col) const { return sqlite3_column_double(st_, col); }
    [[nodiscard]] std::string Text(int col) const {
      const unsigned char* t = sqlite3_column_text(st_, col);
      return t != nullptr ? std::string(reinterpret_cast<const char*>(t),
                                        static_cast<std::size_t>(sqlite3_column_bytes(st_, col)))
                          : std::string();
    }

   private:
    void Check(int rc) const {
      if (rc != SQLITE_OK) impl_.Fail("bind");
    }
    const Impl& impl_;
    sqlite3_stmt* st_ = nullptr;
  };

  /// BEGIN IMMEDIATE ... COMMIT, rolled back if the body throws.
  template <class F>
  void Transaction(F&& body) const {
    Exec("BEGIN IMMEDIATE");
    try {
      body();
      Exec("COMMIT");
    } catch (...) {
      sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
      throw;
    }
  }

  static MissionRecord Row(const Stmt& s) {
    MissionRecord r;
    r.seq = s.Int(0);
    r.id = s.Text(1);
    r.name = s.Text(2);
    r.status = ParseMissionStatus(s.Text(3)).value_or(MissionStatus::kFailed);
    r.mission_json = s.Text(4);
    try {
      r.agent_ids = nlohmann::json::parse(s.Text(5)).get<std::vector<int>>();
    } catch (const nlohmann::json::exception&) {
      r.agent_ids.clear();
    }
    r.duration_s = s.Real(6);
    r.dds_mission_id = static_cast<std::uint64_t>(s.Int(7));
    r.created_ns = s.Int(8);
    r.start_ns = s.Int(9);
    r.ended_ns = s.Int(10);
    r.reason = s.Text(11);
    r.metrics_json = s.Text(12);
    r.revision = static_cast<std::uint32_t>(s.Int(13));
    r.pruned_ns = s.Int(14);
    return r;
  }

  int Version() const {
    Stmt s(*this, "SELECT version FROM schema_version LIMIT 1");
    return s.Step() ? static_cast<int>(s.Int(0)) : 0;
  }

  std::int64_t SeqOf(const std::string& id) const {
    Stmt s(*this, "SELECT seq FROM missions WHERE id = ?");
    s.Bind(1, id);
    if (!s.Step()) throw RegistryError("registry: no mission " + id);
    return s.Int(0);
  }
};

Registry::Registry(const std::filesystem::path& db_file) : file_(db_file), impl_(std::make_unique<Impl>()) {
  if (db_file.has_parent_path()) std::filesystem::create_directories(db_file.parent_path());
  if (sqlite3_open_v2(db_file.c_str(), &impl_->db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX,
                      nullptr) != SQLITE_OK) {
    impl_->Fail("cannot open " + db_file.string());
  }
  sqlite3_busy_timeout(impl_->db, 5000);
  const std::string mode = impl_->PragmaText("PRAGMA journal_mode=WAL");
  if (mode != "wal") throw RegistryError("registry: cannot switch " + db_file.string() + " to WAL (got " + mode + ")");
  // FULL: every commit is fsynced, so a mission acknowledged with 201 survives a power loss.
  impl_->Exec("PRAGMA synchronous=FULL");
  impl_->Exec("PRAGMA foreign_keys=ON");
  impl_->Exec("CREATE TABLE IF NOT EXISTS schema_version (version INTEGER NOT NULL)");
  const int have = impl_->Version();
  if (have > kSchemaVersion) {
    throw RegistryError("registry: " + db_file.string() + " has schema version " + std::to_string(have) +
                        ", newer than this server's " + std::to_string(kSchemaVersion) +
                        " (written by a newer swarm_server)");
  }
  for (int v = have; v < kSchemaVersion; ++v) {
    impl_->Transaction([&] {
      impl_->Exec(kMigrations[static_cast<std::size_t>(v)]);
      impl_->Exec("DELETE FROM schema_version");
      Impl::Stmt s(*impl_, "INSERT INTO schema_version(version) VALUES (?)");
      s.Bind(1, std::int64_t{v + 1}).Run();
    });
  }
}

Registry::~Registry() = default;

MissionRecord Registry::Insert(std::string_view name, std::string_view mission_json, const std::vector<int>& agent_ids,
                               double duration_s, std::int64_t created_ns) {
  std::lock_guard<std::mutex> lock(impl_->mu);
  const std::string ids = nlohmann::json(agent_ids).dump();
  std::int64_t seq = 0;
  impl_->Transaction([&] {
    {
      Impl::Stmt s(*impl_,
                   "INSERT INTO missions(name, status, mission_json, agent_ids, duration_s, created_ns) "
                   "VALUES (?, 'pending', ?, ?, ?, ?)");
      s.Bind(1, name).Bind(2, mission_json).Bind(3, std::string_view(ids)).Bind(4, duration_s).Bind(5, created_ns);
      s.Run();
    }
    seq = sqlite3_last_insert_rowid(impl_->db);
    {
      Impl::Stmt s(*impl_, "UPDATE missions SET id = ? WHERE seq = ?");
      s.Bind(1, std::string_view(MissionIdOf(seq))).Bind(2, seq).Run();
    }
    Impl::Stmt h(*impl_, "INSERT INTO status_history(mission_seq, status, at_ns, reason) VALUES (?, 'pending', ?, ?)");
    h.Bind(1, seq).Bind(2, created_ns).Bind(3, std::string_view("submitted")).Run();
  });
  Impl::Stmt s(*impl_, std::string("SELECT ") + kColumns + " FROM missions WHERE seq = ?");
  s.Bind(1, seq);
  if (!s.Step()) throw RegistryError("registry: inserted mission vanished");
  return Impl::Row(s);
}

void Registry::SetDispatched(const std::string& id, std::uint64_t dds_mission_id, std::int64_t start_ns) {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->Transaction([&] {
    Impl::Stmt s(*impl_, "UPDATE missions SET dds_mission_id = ?, start_ns = ? WHERE id = ?");
    s.Bind(1, static_cast<std::int64_t>(dds_mission_id)).Bind(2, start_ns).Bind(3, id).Run();
    if (sqlite3_changes(impl_->db) != 1) throw RegistryError("registry: no mission " + id);
  });
}

void Registry::SetStatus(const std::string& id, MissionStatus st, std::int64_t at_ns, std::string_view reason,
                         std::optional<std::string_view> metrics_json) {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->Transaction([&] {
    const std::int64_t seq = impl_->SeqOf(id);
    {
      Impl::Stmt s(*impl_, "UPDATE missions SET status = ?, reason = ?, ended_ns = ? WHERE seq = ?");
      s.Bind(1, ToString(st)).Bind(2, reason).Bind(3, IsFinal(st) ? at_ns : std::int64_t{0}).Bind(4, seq).Run();
    }
    if (metrics_json) {
      Impl::Stmt s(*impl_, "UPDATE missions SET metrics_json = ? WHERE seq = ?");
      s.Bind(1, *metrics_json).Bind(2, seq).Run();
    }
    Impl::Stmt h(*impl_, "INSERT INTO status_history(mission_seq, status, at_ns, reason) VALUES (?, ?, ?, ?)");
    h.Bind(1, seq).Bind(2, ToString(st)).Bind(3, at_ns).Bind(4, reason).Run();
  });
  if (IsFinal(st)) finals_.fetch_add(1);
}

std::optional<MissionRecord> Registry::Get(const std::string& id) const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  Impl::Stmt s(*impl_, std::string("SELECT ") + kColumns + " FROM missions WHERE id = ?");
  s.Bind(1, id);
  if (!s.Step()) return std::nullopt;
  return Impl::Row(s);
}

Registry::Page Registry::List(std::optional<MissionStatus> status, std::int64_t limit, std::int64_t offset) const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  Page page;
  if (status) {
    {
      Impl::Stmt c(*impl_, "SELECT COUNT(*) FROM missions WHERE status = ? AND pruned_ns = 0");
      c.Bind(1, ToString(*status));
      if (c.Step()) page.total = c.Int(0);
    }
    Impl::Stmt s(*impl_, std::string("SELECT ") + kColumns +
                             " FROM missions WHERE status = ? AND pruned_ns = 0 ORDER BY seq DESC LIMIT ? OFFSET ?");
    s.Bind(1, ToString(*status)).Bind(2, limit).Bind(3, offset);
    while (s.Step()) page.items.push_back(Impl::Row(s));
  } else {
    {
      Impl::Stmt c(*impl_, "SELECT COUNT(*) FROM missions WHERE pruned_ns = 0");
      if (c.Step()) page.total = c.Int(0);
    }
    Impl::Stmt s(*impl_, std::string("SELECT ") + kColumns +
                             " FROM missions WHERE pruned_ns = 0 ORDER BY seq DESC LIMIT ? OFFSET ?");
    s.Bind(1, limit).Bind(2, offset);
    while (s.Step()) page.items.push_back(Impl::Row(s));
  }
  return page;
}

void Registry::AddRevision(const std::string& id, std::uint32_t revision, std::string_view mission_json,
                           std::int64_t at_ns, std::string_view change_json) {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->Transaction([&] {
    const std::int64_t seq = impl_->SeqOf(id);
    {
      Impl::Stmt s(*impl_, "UPDATE missions SET mission_json = ?, revision = ? WHERE seq = ?");
      s.Bind(1, mission_json).Bind(2, std::int64_t{revision}).Bind(3, seq).Run();
    }
    Impl::Stmt r(*impl_,
                 "INSERT INTO mission_revisions(mission_seq, revision, at_ns, change_json) VALUES (?, ?, ?, ?)");
    r.Bind(1, seq).Bind(2, std::int64_t{revision}).Bind(3, at_ns).Bind(4, change_json).Run();
  });
}

std::vector<RevisionRecord> Registry::Revisions(const std::string& id) const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  std::vector<RevisionRecord> out;
  Impl::Stmt s(*impl_,
               "SELECT r.revision, r.at_ns, r.change_json FROM mission_revisions r JOIN missions m ON m.seq = "
               "r.mission_seq WHERE m.id = ? ORDER BY r.rowid");
  s.Bind(1, id);
  while (s.Step()) out.push_back({static_cast<std::uint32_t>(s.Int(0)), s.Int(1), s.Text(2)});
  return out;
}

std::vector<StatusChange> Registry::History(const std::string& id) const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  std::vector<StatusChange> out;
  Impl::Stmt s(*impl_,
               "SELECT h.status, h.at_ns, h.reason FROM status_history h JOIN missions m ON m.seq = h.mission_seq "
               "WHERE m.id = ? ORDER BY h.rowid");
  s.Bind(1, id);
  while (s.Step()) {
    out.push_back({ParseMissionStatus(s.Text(0)).value_or(MissionStatus::kFailed), s.Int(1), s.Text(2)});
  }
  return out;
}

std::vector<MissionRecord> Registry::Unfinished() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  std::vector<MissionRecord> out;
  Impl::Stmt s(*impl_, std::string("SELECT ") + kColumns +
                           " FROM missions WHERE status IN ('pending', 'running') ORDER BY seq ASC");
  while (s.Step()) out.push_back(Impl::Row(s));
  return out;
}

std::optional<MissionRecord> Registry::NextPending() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  Impl::Stmt s(*impl_, std::string("SELECT ") + kColumns +
                           " FROM missions WHERE status = 'pending' AND dds_mission_id = 0 ORDER BY seq ASC LIMIT 1");
  if (!s.Step()) return std::nullopt;
  return Impl::Row(s);
}

std::map<MissionStatus, std::int64_t> Registry::CountByStatus() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  std::map<MissionStatus, std::int64_t> out;
  for (const MissionStatus m : kAllMissionStatuses) out[m] = 0;
  Impl::Stmt s(*impl_, "SELECT status, COUNT(*) FROM missions WHERE pruned_ns = 0 GROUP BY status");
  while (s.Step()) {
    if (auto st = ParseMissionStatus(s.Text(0))) out[*st] = s.Int(1);
  }
  return out;
}

std::vector<std::string> Registry::FinishedOldestFirst() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  std::vector<std::string> out;
  Impl::Stmt s(*impl_, std::string("SELECT id FROM missions WHERE pruned_ns = 0 AND status IN ") + kFinalList +
                           " ORDER BY ended_ns ASC, seq ASC");
  while (s.Step()) out.push_back(s.Text(0));
  return out;
}

std::vector<std::string> Registry::Tombstone(const std::vector<std::string>& ids, std::int64_t at_ns) {
  std::lock_guard<std::mutex> lock(impl_->mu);
  std::vector<std::string> done;
  impl_->Transaction([&] {
    done.clear();
    for (const std::string& id : ids) {
      std::int64_t seq = 0;
      {
        Impl::Stmt s(
            *impl_, std::string("SELECT seq FROM missions WHERE id = ? AND pruned_ns = 0 AND status IN ") + kFinalList);
        s.Bind(1, id);
        if (!s.Step()) continue;  // gone, already a tombstone, or not finished: never pruned
        seq = s.Int(0);
      }
      Impl::Stmt u(*impl_, "UPDATE missions SET pruned_ns = ?, mission_json = '', metrics_json = '' WHERE seq = ?");
      u.Bind(1, at_ns).Bind(2, seq).Run();
      Impl::Stmt h(*impl_, "DELETE FROM status_history WHERE mission_seq = ?");
      h.Bind(1, seq).Run();
      Impl::Stmt r(*impl_, "DELETE FROM mission_revisions WHERE mission_seq = ?");
      r.Bind(1, seq).Run();
      done.push_back(id);
    }
  });
  return done;
}

void Registry::Checkpoint() {
  std::lock_guard<std::mutex> lock(impl_->mu);
  sqlite3_wal_checkpoint_v2(impl_->db, nullptr, SQLITE_CHECKPOINT_TRUNCATE, nullptr, nullptr);
}

std::int64_t Registry::TombstoneCount() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  Impl::Stmt s(*impl_, "SELECT COUNT(*) FROM missions WHERE pruned_ns != 0");
  return s.Step() ? s.Int(0) : 0;
}

int Registry::schema_version() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->Version();
}

}  // namespace swarm::server
