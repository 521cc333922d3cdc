// Retention (docs/server.md "Retention") against a real swarm_server process, its real SQLite
// registry and real HTTP: kill -9 in the middle of pruning hundreds of missions, three times,
// leaves the registry and the flight logs consistent, and the next start finishes the prune;
// --retain-bytes bounds the data directory; bad values of the flags are refused naming them;
// no policy (the default) prunes nothing; and, with one real agent (on the DDS domain ctest allocates),
// a running or queued mission is never pruned while the finished ones around it are, each
// pruned one answering 410.
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <stdlib.h>

#include <random>
#include <set>
#include <string>
#include <vector>

#include "server_harness.hpp"

namespace swarm::servertest {
namespace {

constexpr int kMissions = 400;
constexpr std::size_t kLogBytes = 8192;

std::string IdOf(int seq) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "m-%06d", seq);
  return buf;
}

/// The data directory's registry, opened by the test (the server is not running).
class Db {
 public:
  explicit Db(const std::string& file) {
    if (sqlite3_open(file.c_str(), &h_) != SQLITE_OK) throw std::runtime_error("cannot open " + file);
    sqlite3_busy_timeout(h_, 5000);
  }
  ~Db() { sqlite3_close(h_); }
  Db(const Db&) = delete;
  Db& operator=(const Db&) = delete;
  void Exec(const std::string& sql) {
    char* err = nullptr;
    if (sqlite3_exec(h_, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
      const std::string m = err != nullptr ? err : "?";
      sqlite3_free(err);
      throw std::runtime_error("sqlite: " + m + " in " + sql.substr(0, 200));
    }
  }
  /// Rows of (text columns) of a query.
  std::vector<std::vector<std::string>> Rows(const std::string& sql) {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(h_, sql.c_str(), -1, &st, nullptr) != SQLITE_OK) {
      throw std::runtime_error(std::string("sqlite: ") + sqlite3_errmsg(h_));
    }
    std::vector<std::vector<std::string>> out;
    while (sqlite3_step(st) == SQLITE_ROW) {
      std::vector<std::string> row;
      for (int i = 0; i < sqlite3_column_count(st); ++i) {
        const unsigned char* t = sqlite3_column_text(st, i);
        row.emplace_back(t != nullptr ? reinterpret_cast<const char*>(t) : "");
      }
      out.push_back(std::move(row));
    }
    sqlite3_finalize(st);
    return out;
  }

 private:
  sqlite3* h_ = nullptr;
};

std::vector<std::string> ServerArgv(const std::string& dir, const std::vector<std::string>& extra) {
  std::vector<std::string> argv = {ServerBin(), "--port",     "0",           "--port-file", dir + "/server.port",
                                   "--no-dds",  "--data-dir", dir + "/data", "--log-level", "info"};
  argv.insert(argv.end(), extra.begin(), extra.end());
  return argv;
}

/// A data directory as a server leaves it after kMissions finished missions: the server
/// creates the registry (its current schema), then the test adds the missions (statuses of
/// every final kind, each with a history row) and a flight log of kLogBytes for each.
void Populate(const std::string& dir) {
  {
    Server s(dir, 0, {"--no-dds"});
    // Stopped right after its port file: a SIGTERM before its HTTP loop runs stops it too
    // (HttpApi::Run keeps a stop asked for before the loop; once failed with exit 137 here).
    ASSERT_EQ(s.Stop(), 0);
  }
  Db db(dir + "/data/registry.sqlite3");
  const char* statuses[] = {"completed", "aborted", "failed", "interrupted"};
  std::string sql = "BEGIN;";
  for (int seq = 1; seq <= kMissions; ++seq) {
    const std::string id = IdOf(seq);
    const std::string st = statuses[seq % 4];
    const std::string t = std::to_string(1'700'000'000'000'000'000LL + seq * 1'000'000'000LL);
    sql +=
        "INSERT INTO missions(seq, id, name, status, mission_json, agent_ids, duration_s, dds_mission_id, "
        "created_ns, start_ns, ended_ns, reason, metrics_json) VALUES (" +
        std::to_string(seq) + ", '" + id + "', 'old', '" + st + "', '{}', '[0]', 5.0, " + t + ", " + t + ", " + t +
        ", " + t + " + 500, '', '{}');";
    sql += "INSERT INTO status_history(mission_seq, status, at_ns, reason) VALUES (" + std::to_string(seq) + ", '" +
           st + "', " + t + ", '');";
  }
  sql += "COMMIT;";
  db.Exec(sql);
  const std::string block(kLogBytes, 'x');
  for (int seq = 1; seq <= kMissions; ++seq) {
    std::ofstream(dir + "/data/logs/" + IdOf(seq) + ".swarmlog", std::ios::binary) << block;
  }
}

std::set<std::string> LogIds(const std::string& dir) {
  std::set<std::string> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir + "/data/logs", ec)) {
    const std::string n = e.path().filename().string();
    if (n.size() > 9 && n.substr(n.size() - 9) == ".swarmlog") out.insert(n.substr(0, n.size() - 9));
  }
  return out;
}

struct DiskState {
  int kept = 0;        ///< rows that are not tombstones
  int tombstones = 0;  ///< pruned rows
  int half_done = 0;   ///< tombstones whose log is still there (a prune cut short)
  std::vector<std::string> problems;
};

/// What the registry and the logs directory hold, and everything inconsistent about them: a
/// row that is not a tombstone without its log, a log without a row, a tombstone that kept its
/// history or its mission.
DiskState Inspect(const std::string& dir) {
  DiskState s;
  const std::set<std::string> logs = LogIds(dir);
  Db db(dir + "/data/registry.sqlite3");
  std::set<std::string> rows;
  for (const auto& r : db.Rows("SELECT m.id, m.pruned_ns, m.mission_json, (SELECT COUNT(*) FROM status_history h "
                               "WHERE h.mission_seq = m.seq) FROM missions m")) {
    rows.insert(r[0]);
    const bool pruned = r[1] != "0";
    const bool has_log = logs.count(r[0]) > 0;
    if (pruned) {
      ++s.tombstones;
      if (has_log) ++s.half_done;
      if (r[2] != "" || r[3] != "0") s.problems.push_back(r[0] + ": a tombstone kept its mission or history");
    } else {
      ++s.kept;
      if (!has_log) s.problems.push_back(r[0] + ": not pruned, but its flight log is gone");
    }
  }
  for (const std::string& id : logs) {
    if (rows.count(id) == 0) s.problems.push_back(id + ": a flight log without a registry row");
  }
  return s;
}

std::string Metric(const std::string& text, const std::string& name) {
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(name + " ", 0) == 0) return line.substr(name.size() + 1);
  }
  return "";
}

TEST(ServerRetention, KillNineMidPruneLeavesRegistryAndLogsConsistent) {
  const std::string dir = TestDir("retention-crash-" + std::to_string(getpid()));
  Populate(dir);
  ASSERT_FALSE(HasFailure());
  const DiskState initial = Inspect(dir);
  ASSERT_EQ(initial.kept, kMissions);
  ASSERT_TRUE(initial.problems.empty()) << initial.problems.front();

  // No policy (the default): an existing directory is not pruned.
  {
    Server s(dir, 0, {"--no-dds"});
    auto c = s.Client();
    const Reply list = Get(*c, "/api/v1/missions?limit=1");
    ASSERT_EQ(list.status, 200);
    EXPECT_EQ(list.body["total"], kMissions);
    EXPECT_EQ(s.Stop(), 0);
  }
  EXPECT_EQ(LogIds(dir).size(), static_cast<std::size_t>(kMissions));

  // Three starts with --retain-missions 50, each killed -9 while it prunes (slowed to 3 ms per
  // flight log by the test hook), at a random moment after its first log is deleted.
  const int keep = 50;
  std::mt19937 rng(static_cast<unsigned>(getpid()));
  int cut_short = 0;
  for (int round = 0; round < 3; ++round) {
    const std::size_t before = LogIds(dir).size();
    ::setenv("SWARM_TEST_PRUNE_STEP_MS", "3", 1);
    Proc p(ServerArgv(dir, {"--retain-missions", std::to_string(keep)}), dir + "/server.log");
    ::unsetenv("SWARM_TEST_PRUNE_STEP_MS");
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (LogIds(dir).size() >= before && p.Running() && std::chrono::steady_clock::now() < until) SleepS(0.002);
    SleepS(std::uniform_real_distribution<double>(0.0, 0.25)(rng));
    p.Signal(SIGKILL);
    p.Wait(5.0);
    const DiskState s = Inspect(dir);
    std::printf("round %d: killed with %d kept, %d tombstones (%d with their log still there)\n", round, s.kept,
                s.tombstones, s.half_done);
    for (const std::string& problem : s.problems) ADD_FAILURE() << "round " << round << ": " << problem;
    EXPECT_EQ(s.kept + s.tombstones, kMissions);
    if (s.kept > keep || s.half_done > 0) ++cut_short;
  }
  EXPECT_GE(cut_short, 1) << "no kill landed in the middle of a prune: the test tested nothing";

  // A normal start finishes the prune: the 50 last finished are kept, every other one is a
  // tombstone without a log.
  Server s(dir, 0, {"--no-dds", "--retain-missions", std::to_string(keep)});
  const DiskState done = Inspect(dir);
  for (const std::string& problem : done.problems) ADD_FAILURE() << "after the restart: " << problem;
  EXPECT_EQ(done.kept, keep);
  EXPECT_EQ(done.half_done, 0);
  const std::set<std::string> logs = LogIds(dir);
  ASSERT_EQ(logs.size(), static_cast<std::size_t>(keep));
  EXPECT_EQ(*logs.begin(), IdOf(kMissions - keep + 1));

  auto c = s.Client();
  const Reply pruned = Get(*c, "/api/v1/missions/" + IdOf(1));
  EXPECT_EQ(pruned.status, 410) << pruned.text;
  EXPECT_EQ(pruned.body["error"]["code"], "pruned");
  EXPECT_EQ(pruned.body["error"]["path"], "url.id");
  EXPECT_TRUE(pruned.body["error"]["message"].is_string());
  EXPECT_EQ(pruned.body["error"]["status"], "aborted");  // seq 1: 1 % 4
  EXPECT_TRUE(pruned.body["error"]["pruned_at"].is_string());
  EXPECT_EQ(Get(*c, "/api/v1/missions/" + IdOf(1) + "/log").status, 410);
  EXPECT_EQ(Get(*c, "/api/v1/missions/" + IdOf(1) + "/log?format=csv").status, 410);
  EXPECT_EQ(Get(*c, "/api/v1/missions/" + IdOf(2) + "/telemetry").status, 410);
  EXPECT_EQ(PostJson(*c, "/api/v1/missions/" + IdOf(3) + "/abort", "").status, 410);
  const Reply kept = Get(*c, "/api/v1/missions/" + IdOf(kMissions));
  ASSERT_EQ(kept.status, 200) << kept.text;
  EXPECT_EQ(kept.body["log"]["available"], true);
  EXPECT_EQ(Get(*c, "/api/v1/missions/" + IdOf(kMissions) + "/log").status, 200);
  EXPECT_EQ(Get(*c, "/api/v1/missions/" + IdOf(kMissions + 1)).status, 404);
  // Listing: tombstones are left out.
  const Reply list = Get(*c, "/api/v1/missions?limit=500");
  ASSERT_EQ(list.status, 200);
  EXPECT_EQ(list.body["total"], keep);
  EXPECT_EQ(list.body["items"].size(), static_cast<std::size_t>(keep));
  const Reply metrics = Get(*c, "/metrics");
  ASSERT_EQ(metrics.status, 200);
  EXPECT_NE(Metric(metrics.text, "swarm_data_dir_bytes"), "");
  EXPECT_GT(std::stoll(Metric(metrics.text, "swarm_data_dir_bytes")), static_cast<long long>(keep * kLogBytes));
  EXPECT_NE(Metric(metrics.text, "swarm_missions_pruned_total"), "");
  // The server said what it would remove before it did, and what it removed.
  const std::string log = ReadText(dir + "/server.log");
  EXPECT_NE(log.find("is over the retention policy (--retain-missions 50): pruning"), std::string::npos);
  EXPECT_NE(log.find("retention: pruned"), std::string::npos);
}

TEST(ServerRetention, RetainBytesBoundsTheDataDirectory) {
  const std::string dir = TestDir("retention-bytes-" + std::to_string(getpid()));
  Populate(dir);
  ASSERT_FALSE(HasFailure());
  // Bad values: refused at start, naming the flag.
  for (const std::vector<std::string>& bad : {std::vector<std::string>{"--retain-bytes", "12Q"},
                                              {"--retain-bytes", "-5"},
                                              {"--retain-bytes", "M"},
                                              {"--retain-missions", "-1"},
                                              {"--retain-missions", "many"}}) {
    Proc p(ServerArgv(dir, bad), dir + "/bad.log");
    EXPECT_NE(p.Wait(10.0), 0) << bad[0] << " " << bad[1];
    const std::string out = ReadText(dir + "/bad.log");
    EXPECT_NE(out.find(bad[0]), std::string::npos) << out;
  }
  EXPECT_EQ(LogIds(dir).size(), static_cast<std::size_t>(kMissions));

  // 1M: of 400 logs of 8 KiB (3.2 MB) and the registry, the earliest finished go until the
  // directory holds at most 1 MiB.
  const std::uint64_t bound = 1u << 20;
  Server s(dir, 0, {"--no-dds", "--retain-bytes", "1M"});
  auto c = s.Client();
  const Reply metrics = Get(*c, "/metrics");
  ASSERT_EQ(metrics.status, 200);
  const std::uint64_t bytes = std::stoull(Metric(metrics.text, "swarm_data_dir_bytes"));
  EXPECT_LE(bytes, bound);
  const int pruned = std::stoi(Metric(metrics.text, "swarm_missions_pruned_total"));
  EXPECT_GT(pruned, kMissions - static_cast<int>(bound / kLogBytes));
  EXPECT_LT(pruned, kMissions);
  const DiskState d = Inspect(dir);
  for (const std::string& problem : d.problems) ADD_FAILURE() << problem;
  EXPECT_EQ(d.tombstones, pruned);
  // The earliest finished went first.
  EXPECT_EQ(Get(*c, "/api/v1/missions/" + IdOf(pruned)).status, 410);
  EXPECT_EQ(Get(*c, "/api/v1/missions/" + IdOf(pruned + 1)).status, 200);
}

/// The DDS domain ctest allocated to this test (the dds_domain resource, as for every server
/// test: docs/testing.md "What tests never share"), or a free one outside ctest.
int FreeDomain() { return TestDomain(0); }

std::string Hover(double duration_s) {
  return json{{"version", 1},
              {"name", "retention-test"},
              {"duration_s", duration_s},
              {"trajectory", {{"type", "hover"}, {"center_m", {0, 0, 1}}}}}
      .dump();
}

/// Polls until GET of the mission answers `status`.
int WaitHttpStatus(const Server& s, const std::string& id, int status, double timeout_s) {
  auto c = s.Client();
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  int last = -1;
  while (std::chrono::steady_clock::now() < until) {
    last = Get(*c, "/api/v1/missions/" + id).status;
    if (last == status) return last;
    SleepS(0.05);
  }
  return last;
}

TEST(ServerRetention, NeverPrunesARunningOrQueuedMission) {
  const std::string dir = TestDir("retention-live-" + std::to_string(getpid()));
  const int domain = FreeDomain();
  Server s(dir, domain, {"--retain-missions", "1", "--start-delay-s", "0.2"});
  Agents agents(dir, domain);
  agents.Start(0);
  ASSERT_TRUE(WaitAgentsAlive(s, {0}, 30.0)) << "agent 0 never became alive; see " << dir;
  auto c = s.Client();
  std::vector<std::string> ids;
  for (int i = 0; i < 4; ++i) {
    const Reply r = PostJson(*c, "/api/v1/missions", Hover(60.0));
    ASSERT_EQ(r.status, 201) << r.text;
    ids.push_back(r.body["id"]);
  }
  const std::string &a = ids[0], &b = ids[1], &cc = ids[2], &d = ids[3];
  const json running = WaitMission(
      s, a, [](const json& m) { return m["status"] == "running"; }, 20.0);
  ASSERT_EQ(running["status"], "running") << running.dump();

  // B and C aborted while queued: finished, the earlier (B) pruned; A runs, D waits.
  ASSERT_EQ(PostJson(*c, "/api/v1/missions/" + b + "/abort", "").status, 200);
  SleepS(0.3);
  EXPECT_EQ(Get(*c, "/api/v1/missions/" + b).status, 200);  // one finished mission: within the bound
  ASSERT_EQ(PostJson(*c, "/api/v1/missions/" + cc + "/abort", "").status, 200);
  EXPECT_EQ(WaitHttpStatus(s, b, 410, 5.0), 410);
  EXPECT_EQ(Get(*c, "/api/v1/missions/" + cc).status, 200);
  EXPECT_EQ(Get(*c, "/api/v1/missions/" + a).body["status"], "running");
  EXPECT_EQ(Get(*c, "/api/v1/missions/" + d).body["status"], "pending");

  // A aborted in flight (it has a flight log): C, finished earlier, goes.
  ASSERT_EQ(PostJson(*c, "/api/v1/missions/" + a + "/abort", "").status, 200);
  EXPECT_EQ(WaitHttpStatus(s, cc, 410, 5.0), 410);
  EXPECT_EQ(Get(*c, "/api/v1/missions/" + a + "/log").status, 200);
  EXPECT_TRUE(fs::exists(dir + "/data/logs/" + a + ".swarmlog"));

  // D runs next; aborted, A goes with its flight log.
  const json d_running = WaitMission(
      s, d, [](const json& m) { return m["status"] == "running"; }, 20.0);
  ASSERT_EQ(d_running["status"], "running") << d_running.dump();
  EXPECT_EQ(Get(*c, "/api/v1/missions/" + a).status, 200);  // D running: A is the one finished mission
  ASSERT_EQ(PostJson(*c, "/api/v1/missions/" + d + "/abort", "").status, 200);
  EXPECT_EQ(WaitHttpStatus(s, a, 410, 5.0), 410);
  // The tombstone is committed before the log is deleted and the counter counts it: wait for
  // the count.
  std::string pruned;
  for (int i = 0; i < 100 && pruned != "3"; ++i, SleepS(0.05)) {
    pruned = Metric(Get(*c, "/metrics").text, "swarm_missions_pruned_total");
  }
  EXPECT_EQ(pruned, "3");
  EXPECT_FALSE(fs::exists(dir + "/data/logs/" + a + ".swarmlog"));
  const Reply log = Get(*c, "/api/v1/missions/" + a + "/log");
  EXPECT_EQ(log.status, 410);
  EXPECT_EQ(log.body["error"]["code"], "pruned");
  EXPECT_EQ(log.body["error"]["status"], "aborted");
  EXPECT_EQ(Get(*c, "/api/v1/missions/" + d).status, 200);
  const Reply list = Get(*c, "/api/v1/missions");
  ASSERT_EQ(list.status, 200);
  EXPECT_EQ(list.body["total"], 1);
  EXPECT_EQ(Metric(Get(*c, "/metrics").text, "swarm_missions_pruned"), "3");
}

}  // namespace
}  // namespace swarm::servertest
