// The data directory on a full or read-only filesystem (issue 7 "Faults"), with real
// filesystems: the test process enters a private mount namespace (unshare(CLONE_NEWNS),
// mounts private), mounts a 2 MiB tmpfs as the server's data directory, and fills it or makes
// it read-only while a real swarm_server with real agents runs on it. The server must say so
// (log, /health "degraded" with storage "full"/"read_only", the swarm_storage_* gauges),
// refuse POST /missions with 503 and a JSON error naming the problem, keep serving reads and
// live telemetry, and corrupt nothing: once the filesystem takes writes again (and after a
// restart) the registry passes SQLite's integrity check and holds every acknowledged mission,
// with the status changes made meanwhile.
//
// Needs root (mount); otherwise exits 77, which ctest reports as skipped. Mounts live in the
// test's own namespace: they are unmounted by the fixture, and vanish with the process even if
// it is killed. Labels: faults, integration.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sched.h>
#include <sqlite3.h>
#include <sys/mount.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <set>
#include <string>
#include <vector>

#include "server_harness.hpp"

namespace swarm::servertest {
namespace {

/// A short mission of agents 0-2 (paper mission 1's formation).
std::string ShortMission(double duration_s) {
  json j = json::parse(ReadText(Src("missions/paper_mission1.json")));
  j["name"] = "storage-fault-" + std::to_string(static_cast<int>(duration_s)) + "s";
  j["duration_s"] = duration_s;
  j["steady_from_s"] = duration_s / 2;
  return j.dump();
}

/// `sql`'s first column of every row, from the registry file (read-only).
std::vector<std::string> Query(const std::string& db_file, const std::string& sql) {
  sqlite3* db = nullptr;
  std::vector<std::string> out;
  if (sqlite3_open_v2(db_file.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    sqlite3_close(db);
    return {"cannot open " + db_file};
  }
  sqlite3_stmt* st = nullptr;
  if (sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr) == SQLITE_OK) {
    while (sqlite3_step(st) == SQLITE_ROW) {
      const unsigned char* t = sqlite3_column_text(st, 0);
      out.emplace_back(t != nullptr ? reinterpret_cast<const char*>(t) : "");
    }
  } else {
    out.push_back(std::string("error: ") + sqlite3_errmsg(db));
  }
  sqlite3_finalize(st);
  sqlite3_close(db);
  return out;
}

class StorageFaults : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = TestDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    data_ = dir_ + "/data";
    fs::create_directories(data_);
    ASSERT_EQ(::mount("tmpfs", data_.c_str(), "tmpfs", 0, "size=2m,mode=0755"), 0) << std::strerror(errno);
    mounts_ = 1;
    domain_ = TestDomain(0);
  }
  void TearDown() override {
    agents_.reset();
    server_.reset();
    while (mounts_ > 0) {  // a read-only bind mount on top, then the tmpfs
      if (::umount2(data_.c_str(), MNT_DETACH) != 0) {
        ADD_FAILURE() << "umount " << data_ << ": " << std::strerror(errno);
        break;
      }
      --mounts_;
    }
    // Kept after a failure (or with SWARM_TEST_KEEP_DIRS=1) for its logs.
    const char* keep = std::getenv("SWARM_TEST_KEEP_DIRS");
    if (!HasFailure() && (keep == nullptr || std::string(keep) != "1")) fs::remove_all(dir_);
  }

  void StartSwarm(const std::vector<std::string>& server_args = {}) {
    server_ = std::make_unique<Server>(dir_, domain_, server_args);
    agents_ = std::make_unique<Agents>(dir_, domain_);
    for (int id = 0; id < 3; ++id) agents_->Start(id);
    ASSERT_TRUE(WaitAgentsAlive(*server_, {0, 1, 2}, 60.0));
  }

  json Health() {
    auto c = server_->Client();
    return Get(*c, "/api/v1/health").body;
  }
  /// Polls /health until its storage status is `want`.
  json WaitStorage(const std::string& want, double timeout_s) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    json h;
    while (std::chrono::steady_clock::now() < until) {
      h = Health();
      if (h.is_object() && h["storage"]["status"] == want) return h;
      SleepS(0.1);
    }
    return h;
  }
  std::string Metrics() {
    auto c = server_->Client();
    return Get(*c, "/metrics").text;
  }
  /// POST /missions; a 201's id is remembered as acknowledged.
  Reply Submit(const std::string& body) {
    auto c = server_->Client();
    Reply r = PostJson(*c, "/api/v1/missions", body);
    if (r.status == 201) acked_.insert(r.body["id"].get<std::string>());
    return r;
  }
  /// Reads, and the live telemetry stream, still work.
  void ExpectReadsAndTelemetry() {
    auto c = server_->Client();
    const Reply list = Get(*c, "/api/v1/missions?limit=500");
    EXPECT_EQ(list.status, 200) << list.text;
    std::set<std::string> listed;
    for (const auto& m : list.body["items"]) listed.insert(m["id"].get<std::string>());
    for (const auto& id : acked_) {
      EXPECT_TRUE(listed.count(id)) << id << " missing from the list";
      EXPECT_EQ(Get(*c, "/api/v1/missions/" + id).status, 200) << id;
    }
    EXPECT_EQ(Get(*c, "/api/v1/agents").status, 200);
    int batches = 0;
    std::size_t max_agents = 0;
    const int st = ReadSse(
        *server_, "/api/v1/telemetry",
        [&](const SseEvent& e) {
          if (e.event != "telemetry") return true;
          max_agents = std::max(max_agents, json::parse(e.data)["agents"].size());
          return ++batches < 25;
        },
        5.0);
    EXPECT_EQ(st, 200);
    EXPECT_EQ(batches, 25) << "live telemetry while the storage is down";
    EXPECT_EQ(max_agents, 3U);
  }
  /// Stops the server, checks the registry file offline, restarts it on the same directory
  /// and checks that every acknowledged mission is listed, with the given final statuses.
  void RestartAndCheckRegistry() {
    ASSERT_EQ(server_->Stop(10.0), 0);
    const std::string db = data_ + "/registry.sqlite3";
    EXPECT_EQ(Query(db, "PRAGMA integrity_check"), std::vector<std::string>{"ok"});
    const std::vector<std::string> ids = Query(db, "SELECT id FROM missions ORDER BY seq");
    for (const auto& id : acked_) EXPECT_NE(std::find(ids.begin(), ids.end(), id), ids.end()) << id;
    EXPECT_EQ(ids.size(), acked_.size()) << "a refused mission was stored";
    server_->Start("server2");
    auto c = server_->Client();
    const Reply list = Get(*c, "/api/v1/missions?limit=500");
    ASSERT_EQ(list.status, 200);
    EXPECT_EQ(list.body["total"].get<std::size_t>(), acked_.size());
    EXPECT_EQ(Health()["storage"]["status"], "ok");
  }

  /// Writes a file into the data directory until the filesystem is full.
  void Fill(const std::string& file) {
    const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ASSERT_GE(fd, 0);
    std::vector<char> block(4096, 'x');
    while (::write(fd, block.data(), block.size()) > 0) {
    }
    const int err = errno;
    ::close(fd);
    EXPECT_EQ(err, ENOSPC);
  }

  std::string dir_, data_;
  int mounts_ = 0;
  int domain_ = 0;
  std::unique_ptr<Server> server_;
  std::unique_ptr<Agents> agents_;
  std::set<std::string> acked_;
};

TEST_F(StorageFaults, AFullDataDirRefusesNewMissionsWith503KeepsServingAndLosesNothing) {
  StartSwarm();
  // A mission flies while the disk fills: its final status cannot be stored until later.
  const Reply a = Submit(ShortMission(8.0));
  ASSERT_EQ(a.status, 201) << a.text;
  const std::string a_id = a.body["id"];
  ASSERT_EQ(WaitMission(
                *server_, a_id, [](const json& m) { return m["status"] == "running"; }, 30.0)["status"],
            "running");

  // Fill the filesystem to the last byte.
  const std::string filler = data_ + "/filler";
  Fill(filler);
  json h = WaitStorage("full", 10.0);
  ASSERT_EQ(h["storage"]["status"], "full") << h.dump();
  EXPECT_EQ(h["status"], "degraded");
  EXPECT_NE(h["storage"]["message"].get<std::string>().find("the data directory " + data_ + " is full"),
            std::string::npos)
      << h.dump();
  std::string m = Metrics();
  EXPECT_NE(m.find("\nswarm_storage_ok 0\n"), std::string::npos) << m;
  EXPECT_NE(m.find("swarm_storage_state{state=\"full\"} 1"), std::string::npos);
  EXPECT_NE(ReadText(server_->log()).find("is full"), std::string::npos) << "no log line";

  for (int i = 0; i < 5; ++i) {
    const Reply r = Submit(ShortMission(2.0));
    EXPECT_EQ(r.status, 503) << r.text;
    EXPECT_EQ(r.body["error"]["code"], "storage_full") << r.text;
    EXPECT_NE(r.body["error"]["message"].get<std::string>().find("is full"), std::string::npos) << r.text;
  }
  ExpectReadsAndTelemetry();

  // Mission A ends while the disk is full: its final status waits in memory.
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (std::chrono::steady_clock::now() < until) {
    h = Health();
    if (h["active_mission"].is_null()) break;
    SleepS(0.2);
  }
  EXPECT_TRUE(h["active_mission"].is_null()) << h.dump();
  EXPECT_GE(h["storage"]["deferred_writes"].get<int>(), 1) << h.dump();
  EXPECT_EQ(h["storage"]["status"], "full");

  // Space again: the deferred status is stored, new missions are accepted.
  fs::remove(filler);
  h = WaitStorage("ok", 10.0);
  ASSERT_EQ(h["storage"]["status"], "ok") << h.dump();
  EXPECT_EQ(h["status"], "ok");
  for (int i = 0; i < 50 && Health()["storage"]["deferred_writes"] != 0; ++i) SleepS(0.1);
  EXPECT_EQ(Health()["storage"]["deferred_writes"], 0);
  {
    auto c = server_->Client();
    const Reply ra = Get(*c, "/api/v1/missions/" + a_id);
    EXPECT_EQ(ra.body["status"], "completed") << ra.text;
    EXPECT_FALSE(ra.body["metrics"].is_null());
    EXPECT_EQ(Get(*c, "/api/v1/missions/" + a_id + "/log").status, 200);
  }
  m = Metrics();
  EXPECT_NE(m.find("\nswarm_storage_ok 1\n"), std::string::npos);
  EXPECT_NE(m.find("\nswarm_storage_failures_total 1\n"), std::string::npos);
  const Reply b = Submit(ShortMission(2.0));
  EXPECT_EQ(b.status, 201) << b.text;
  ASSERT_EQ(WaitMission(
                *server_, b.body["id"], [](const json& x) { return x["status"] == "completed"; }, 40.0)["status"],
            "completed");
  EXPECT_NE(ReadText(server_->log()).find("is writable again"), std::string::npos);

  RestartAndCheckRegistry();
  auto c = server_->Client();
  EXPECT_EQ(Get(*c, "/api/v1/missions/" + a_id).body["status"], "completed");
}

TEST_F(StorageFaults, TheFailingRegistryWriteItselfIsRecognizedAsADiskFull) {
  // The probe is made to look only once an hour: what the server learns, it learns from
  // SQLite's SQLITE_FULL on the insert of the mission it is asked to store.
  StartSwarm({"--storage-probe-s", "3600"});
  Fill(data_ + "/filler");
  const Reply r = Submit(ShortMission(2.0));
  EXPECT_EQ(r.status, 503) << r.text;
  EXPECT_EQ(r.body["error"]["code"], "storage_full") << r.text;
  const std::string msg = r.body["error"]["message"];
  EXPECT_NE(msg.find("is full"), std::string::npos) << msg;
  EXPECT_NE(msg.find("storing a new mission failed"), std::string::npos) << msg;
  const json h = Health();
  EXPECT_EQ(h["storage"]["status"], "full") << h.dump();
  EXPECT_EQ(h["status"], "degraded");
  EXPECT_NE(Metrics().find("\nswarm_storage_ok 0\n"), std::string::npos);
  // The next one is refused without trying.
  EXPECT_EQ(Submit(ShortMission(2.0)).status, 503);
  ExpectReadsAndTelemetry();
  fs::remove(data_ + "/filler");
  RestartAndCheckRegistry();  // nothing stored; the restarted server probes afresh: ok
  ASSERT_TRUE(WaitAgentsAlive(*server_, {0, 1, 2}, 30.0));
  EXPECT_EQ(Submit(ShortMission(2.0)).status, 201);
}

TEST_F(StorageFaults, AReadOnlyDataDirRefusesNewMissionsWith503KeepsServingAndLosesNothing) {
  StartSwarm();
  const Reply a = Submit(ShortMission(2.0));
  ASSERT_EQ(a.status, 201) << a.text;
  ASSERT_EQ(WaitMission(
                *server_, a.body["id"], [](const json& x) { return x["status"] == "completed"; }, 40.0)["status"],
            "completed");

  // Read-only on top of the data directory: a read-only bind mount of it. (The tmpfs itself
  // cannot be remounted read-only while the server holds its files open for writing.)
  ASSERT_EQ(::mount(data_.c_str(), data_.c_str(), nullptr, MS_BIND, nullptr), 0) << std::strerror(errno);
  ++mounts_;
  ASSERT_EQ(::mount(nullptr, data_.c_str(), nullptr, MS_REMOUNT | MS_BIND | MS_RDONLY, nullptr), 0)
      << std::strerror(errno);
  json h = WaitStorage("read_only", 10.0);
  ASSERT_EQ(h["storage"]["status"], "read_only") << h.dump();
  EXPECT_EQ(h["status"], "degraded");
  EXPECT_NE(h["storage"]["message"].get<std::string>().find(data_ + " is read-only"), std::string::npos) << h.dump();
  EXPECT_NE(Metrics().find("swarm_storage_state{state=\"read_only\"} 1"), std::string::npos);
  for (int i = 0; i < 3; ++i) {
    const Reply r = Submit(ShortMission(2.0));
    EXPECT_EQ(r.status, 503) << r.text;
    EXPECT_EQ(r.body["error"]["code"], "storage_read_only") << r.text;
  }
  ExpectReadsAndTelemetry();

  ASSERT_EQ(::umount2(data_.c_str(), 0), 0) << std::strerror(errno);
  --mounts_;
  h = WaitStorage("ok", 10.0);
  ASSERT_EQ(h["storage"]["status"], "ok") << h.dump();
  const Reply b = Submit(ShortMission(2.0));
  EXPECT_EQ(b.status, 201) << b.text;
  ASSERT_EQ(WaitMission(
                *server_, b.body["id"], [](const json& x) { return x["status"] == "completed"; }, 40.0)["status"],
            "completed");

  // A server started on a read-only data directory stops with a message that says so.
  ASSERT_EQ(server_->Stop(10.0), 0);
  ASSERT_EQ(::mount(nullptr, data_.c_str(), nullptr, MS_REMOUNT | MS_RDONLY, "size=2m"), 0) << std::strerror(errno);
  {
    Proc p({Bin("mission_server/swarm_server"), "--port", "0", "--data-dir", data_, "--no-dds"},
           dir_ + "/ro-start.log");
    EXPECT_EQ(p.Wait(20.0), 1);
    const std::string log = ReadText(dir_ + "/ro-start.log");
    EXPECT_NE(log.find(data_ + " is read-only"), std::string::npos) << log;
  }
  ASSERT_EQ(::mount(nullptr, data_.c_str(), nullptr, MS_REMOUNT, "size=2m"), 0) << std::strerror(errno);
  server_->Start("server1b");
  RestartAndCheckRegistry();
}

}  // namespace
}  // namespace swarm::servertest

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  if (::geteuid() != 0) {
    std::fprintf(stderr, "SKIP: the storage fault tests mount filesystems and need root (run ctest as root)\n");
    return 77;
  }
  // A private mount namespace: nothing mounted here is seen outside, and it all goes away
  // with this process.
  if (::unshare(CLONE_NEWNS) != 0 || ::mount("none", "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0) {
    std::fprintf(stderr, "SKIP: cannot make a private mount namespace: %s\n", std::strerror(errno));
    return 77;
  }
  return RUN_ALL_TESTS();
}
