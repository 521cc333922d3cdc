// The mission registry (SQLite): durable inserts, ids never reused, status history, paging
// and filters, recovery queries, schema version and migration refusal, tombstones of the
// retention policy, and its --retain-bytes sizes.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <filesystem>
#include <string>

#include "swarm/server/registry.hpp"
#include "swarm/server/service.hpp"

namespace swarm::server {
namespace {

namespace fs = std::filesystem;

fs::path FreshDb(const std::string& name) {
  const fs::path d = fs::path(SWARM_BINARY_DIR) / "test-server-runs" / "registry" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d / "registry.sqlite3";
}

TEST(Registry, InsertGetAndIdsInSubmissionOrder) {
  Registry r(FreshDb("insert"));
  EXPECT_EQ(r.schema_version(), Registry::kSchemaVersion);
  const MissionRecord a = r.Insert("alpha", R"({"version":1})", {0, 1, 2}, 30.0, 1000);
  const MissionRecord b = r.Insert("beta", R"({"version":1})", {0}, 5.0, 2000);
  EXPECT_EQ(a.id, "m-000001");
  EXPECT_EQ(b.id, "m-000002");
  EXPECT_EQ(a.status, MissionStatus::kPending);
  const auto got = r.Get("m-000001");
  ASSERT_TRUE(got);
  EXPECT_EQ(got->name, "alpha");
  EXPECT_EQ(got->agent_ids, (std::vector<int>{0, 1, 2}));
  EXPECT_DOUBLE_EQ(got->duration_s, 30.0);
  EXPECT_EQ(got->created_ns, 1000);
  EXPECT_EQ(got->dds_mission_id, 0u);
  EXPECT_FALSE(r.Get("m-000003"));
  EXPECT_FALSE(r.Get("nonsense"));
  // WAL mode: the write-ahead log exists next to the database.
  EXPECT_TRUE(fs::exists(r.file().string() + "-wal"));
}

TEST(Registry, StatusHistoryAndFinalMetrics) {
  Registry r(FreshDb("status"));
  const MissionRecord a = r.Insert("alpha", "{}", {0}, 10.0, 100);
  r.SetDispatched(a.id, 1234567890123ULL, 200);
  r.SetStatus(a.id, MissionStatus::kRunning, 300, "started");
  r.SetStatus(a.id, MissionStatus::kCompleted, 400, "", std::string_view(R"({"agents":[]})"));
  const auto got = r.Get(a.id);
  ASSERT_TRUE(got);
  EXPECT_EQ(got->status, MissionStatus::kCompleted);
  EXPECT_EQ(got->dds_mission_id, 1234567890123ULL);
  EXPECT_EQ(got->start_ns, 200);
  EXPECT_EQ(got->ended_ns, 400);
  EXPECT_EQ(got->metrics_json, R"({"agents":[]})");
  const auto h = r.History(a.id);
  ASSERT_EQ(h.size(), 3u);
  EXPECT_EQ(h[0].status, MissionStatus::kPending);
  EXPECT_EQ(h[1].status, MissionStatus::kRunning);
  EXPECT_EQ(h[1].reason, "started");
  EXPECT_EQ(h[2].status, MissionStatus::kCompleted);
  EXPECT_EQ(h[2].at_ns, 400);
  EXPECT_THROW(r.SetStatus("m-999999", MissionStatus::kRunning, 1, ""), RegistryError);
}

TEST(Registry, ListPagesNewestFirstAndFilters) {
  Registry r(FreshDb("list"));
  for (int i = 0; i < 25; ++i) {
    const MissionRecord m = r.Insert("m" + std::to_string(i), "{}", {0}, 1.0, i);
    if (i % 5 == 0) r.SetStatus(m.id, MissionStatus::kAborted, i, "test");
  }
  const auto p1 = r.List(std::nullopt, 10, 0);
  EXPECT_EQ(p1.total, 25);
  ASSERT_EQ(p1.items.size(), 10u);
  EXPECT_EQ(p1.items.front().id, "m-000025");
  EXPECT_EQ(p1.items.back().id, "m-000016");
  const auto p3 = r.List(std::nullopt, 10, 20);
  ASSERT_EQ(p3.items.size(), 5u);
  EXPECT_EQ(p3.items.back().id, "m-000001");
  EXPECT_TRUE(r.List(std::nullopt, 10, 100).items.empty());
  const auto aborted = r.List(MissionStatus::kAborted, 100, 0);
  EXPECT_EQ(aborted.total, 5);
  for (const auto& m : aborted.items) EXPECT_EQ(m.status, MissionStatus::kAborted);
  const auto counts = r.CountByStatus();
  EXPECT_EQ(counts.at(MissionStatus::kPending), 20);
  EXPECT_EQ(counts.at(MissionStatus::kAborted), 5);
  EXPECT_EQ(counts.at(MissionStatus::kRunning), 0);
  const auto unfinished = r.Unfinished();
  ASSERT_EQ(unfinished.size(), 20u);
  EXPECT_EQ(unfinished.front().id, "m-000002");  // oldest first
}

TEST(Registry, SurvivesReopenAndNeverReusesIds) {
  const fs::path db = FreshDb("reopen");
  {
    Registry r(db);
    r.Insert("a", "{}", {0}, 1.0, 1);
    const MissionRecord b = r.Insert("b", "{}", {0}, 1.0, 2);
    r.SetDispatched(b.id, 42, 3);
    r.SetStatus(b.id, MissionStatus::kRunning, 4, "started");
  }
  Registry r(db);
  EXPECT_EQ(r.List(std::nullopt, 10, 0).total, 2);
  const auto unfinished = r.Unfinished();
  ASSERT_EQ(unfinished.size(), 2u);
  EXPECT_EQ(unfinished[1].status, MissionStatus::kRunning);
  EXPECT_EQ(unfinished[1].dds_mission_id, 42u);
  EXPECT_EQ(r.Insert("c", "{}", {0}, 1.0, 5).id, "m-000003");
}

TEST(Registry, RefusesADatabaseOfANewerSchema) {
  const fs::path db = FreshDb("newer");
  { Registry r(db); }
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open(db.c_str(), &h), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(h, "UPDATE schema_version SET version = 99", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(h);
  try {
    Registry r(db);
    FAIL() << "opened a schema-99 database";
  } catch (const RegistryError& e) {
    EXPECT_NE(std::string(e.what()).find("newer"), std::string::npos) << e.what();
  }
}

TEST(Registry, RevisionsReplaceTheMissionAndAreListed) {
  Registry r(FreshDb("revisions"));
  const MissionRecord a = r.Insert("alpha", R"({"events":[]})", {0, 1}, 10.0, 100);
  EXPECT_EQ(a.revision, 0u);
  r.AddRevision(a.id, 1, R"({"events":[1]})", 500, R"({"at_s":3})");
  r.AddRevision(a.id, 2, R"({"events":[1,2]})", 600, R"({"at_s":6})");
  const auto got = r.Get(a.id);
  ASSERT_TRUE(got);
  EXPECT_EQ(got->revision, 2u);
  EXPECT_EQ(got->mission_json, R"({"events":[1,2]})");
  const auto revs = r.Revisions(a.id);
  ASSERT_EQ(revs.size(), 2u);
  EXPECT_EQ(revs[0].revision, 1u);
  EXPECT_EQ(revs[0].at_ns, 500);
  EXPECT_EQ(revs[1].change_json, R"({"at_s":6})");
  EXPECT_TRUE(r.Revisions("m-000099").empty());
  EXPECT_THROW(r.AddRevision("m-000099", 1, "{}", 1, "{}"), RegistryError);
}

TEST(Registry, MigratesAVersion1Database) {
  // A database as a version-1 server left it: the missions table without the revision column.
  const fs::path db = FreshDb("v1");
  {
    sqlite3* h = nullptr;
    ASSERT_EQ(sqlite3_open(db.c_str(), &h), SQLITE_OK);
    const char* v1 = R"sql(
CREATE TABLE schema_version (version INTEGER NOT NULL);
INSERT INTO schema_version(version) VALUES (1);
CREATE TABLE missions (seq INTEGER PRIMARY KEY AUTOINCREMENT, id TEXT UNIQUE, name TEXT NOT NULL,
  status TEXT NOT NULL, mission_json TEXT NOT NULL, agent_ids TEXT NOT NULL, duration_s REAL NOT NULL,
  dds_mission_id INTEGER NOT NULL DEFAULT 0, created_ns INTEGER NOT NULL, start_ns INTEGER NOT NULL DEFAULT 0,
  ended_ns INTEGER NOT NULL DEFAULT 0, reason TEXT NOT NULL DEFAULT '', metrics_json TEXT NOT NULL DEFAULT '');
CREATE INDEX missions_by_status ON missions(status, seq);
CREATE TABLE status_history (mission_seq INTEGER NOT NULL REFERENCES missions(seq), status TEXT NOT NULL,
  at_ns INTEGER NOT NULL, reason TEXT NOT NULL DEFAULT '');
CREATE INDEX history_by_mission ON status_history(mission_seq);
INSERT INTO missions(id, name, status, mission_json, agent_ids, duration_s, created_ns)
  VALUES ('m-000001', 'old', 'completed', '{}', '[0]', 5.0, 7);
)sql";
    ASSERT_EQ(sqlite3_exec(h, v1, nullptr, nullptr, nullptr), SQLITE_OK) << sqlite3_errmsg(h);
    sqlite3_close(h);
  }
  Registry r(db);
  EXPECT_EQ(r.schema_version(), Registry::kSchemaVersion);
  const auto got = r.Get("m-000001");
  ASSERT_TRUE(got);
  EXPECT_EQ(got->name, "old");
  EXPECT_EQ(got->revision, 0u);
  EXPECT_EQ(got->pruned_ns, 0);  // version 3: not a tombstone
  EXPECT_EQ(r.FinishedOldestFirst(), std::vector<std::string>{"m-000001"});
  EXPECT_TRUE(r.Revisions("m-000001").empty());
}

TEST(Registry, TombstonesOnlyFinishedMissionsAndHidesThem) {
  Registry r(FreshDb("tombstone"));
  const MissionRecord a = r.Insert("a", R"({"version":1})", {0}, 5.0, 100);
  const MissionRecord b = r.Insert("b", R"({"version":1})", {0}, 5.0, 200);
  const MissionRecord c = r.Insert("c", R"({"version":1})", {0}, 5.0, 300);
  const MissionRecord d = r.Insert("d", R"({"version":1})", {0}, 5.0, 400);
  r.SetStatus(b.id, MissionStatus::kCompleted, 500, "", R"({"m":1})");
  r.SetStatus(a.id, MissionStatus::kFailed, 600, "no agents");
  r.SetStatus(c.id, MissionStatus::kRunning, 700, "started");
  EXPECT_EQ(r.finals(), 2u);
  // The earliest finished first (b ended before a), a running or pending one never.
  EXPECT_EQ(r.FinishedOldestFirst(), (std::vector<std::string>{b.id, a.id}));
  EXPECT_EQ(r.Tombstone({b.id, c.id, d.id, "m-000099"}, 900), std::vector<std::string>{b.id});
  EXPECT_TRUE(r.Tombstone({b.id}, 901).empty());  // already one
  const auto got = r.Get(b.id);
  ASSERT_TRUE(got);
  EXPECT_EQ(got->pruned_ns, 900);
  EXPECT_EQ(got->status, MissionStatus::kCompleted);
  EXPECT_EQ(got->name, "b");
  EXPECT_EQ(got->mission_json, "");
  EXPECT_EQ(got->metrics_json, "");
  EXPECT_TRUE(r.History(b.id).empty());
  EXPECT_EQ(r.Get(c.id)->pruned_ns, 0);
  EXPECT_EQ(r.FinishedOldestFirst(), std::vector<std::string>{a.id});
  EXPECT_EQ(r.TombstoneCount(), 1);
  const Registry::Page all = r.List(std::nullopt, 50, 0);
  EXPECT_EQ(all.total, 3);
  EXPECT_EQ(all.items.size(), 3u);
  EXPECT_EQ(r.List(MissionStatus::kCompleted, 50, 0).total, 0);
  EXPECT_EQ(r.CountByStatus().at(MissionStatus::kCompleted), 0);
  EXPECT_EQ(r.CountByStatus().at(MissionStatus::kFailed), 1);
  r.Checkpoint();
}

TEST(Retention, ParsesByteSizes) {
  EXPECT_EQ(ParseByteSize("0"), 0u);
  EXPECT_EQ(ParseByteSize("1048576"), 1048576u);
  EXPECT_EQ(ParseByteSize("500M"), 500ull << 20);
  EXPECT_EQ(ParseByteSize("2G"), 2ull << 30);
  EXPECT_EQ(ParseByteSize("2g"), 2ull << 30);
  EXPECT_EQ(ParseByteSize("3KiB"), 3ull << 10);
  EXPECT_EQ(ParseByteSize("1TB"), 1ull << 40);
  EXPECT_EQ(ParseByteSize("7B"), 7u);
  for (const char* bad : {"", "M", "-5", "1.5G", "12Q", "5 M", "5MM", "99999999999999999999", "20000000000T"}) {
    EXPECT_FALSE(ParseByteSize(bad)) << bad;
  }
}

TEST(Registry, StatusNames) {
  for (const MissionStatus s : kAllMissionStatuses) EXPECT_EQ(ParseMissionStatus(ToString(s)), s);
  EXPECT_FALSE(ParseMissionStatus("flying"));
  EXPECT_FALSE(IsFinal(MissionStatus::kPending));
  EXPECT_FALSE(IsFinal(MissionStatus::kRunning));
  EXPECT_TRUE(IsFinal(MissionStatus::kInterrupted));
  EXPECT_EQ(MissionIdOf(7), "m-000007");
  EXPECT_EQ(MissionIdOf(1234567), "m-1234567");
}

}  // namespace
}  // namespace swarm::server
