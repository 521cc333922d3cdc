// The REST API against a real swarm_server (free loopback port, temporary data dir) with one
// real agent on its own DDS domain (TestDomain(0)): more than 40 bad requests, each answered with the right 4xx
// and error code/path in the one JSON error shape, the server healthy after every one; the
// happy path of submit/get/list/abort; SSE status + heartbeat on a pending mission.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "server_harness.hpp"

namespace swarm::servertest {
namespace {

const std::string kToken = "t0ken-for-tests";

/// A small valid mission for agent 0 (a hover), with `patch` merged in (null removes a key).
std::string Hover(const json& patch = json::object(), double duration_s = 3.0) {
  json m = {{"version", 1},
            {"name", "api-test"},
            {"duration_s", duration_s},
            {"trajectory", {{"type", "hover"}, {"center_m", {0, 0, 1}}}}};
  if (patch.is_object()) m.merge_patch(patch);
  return m.dump();
}

struct BadCase {
  std::string name;
  std::string method;  ///< GET, POST, PUT, DELETE
  std::string path;
  std::string body;
  std::string content_type = "application/json";
  std::string token = kToken;
  int status;
  std::string code;
  std::string error_path;  ///< "*": not checked
  httplib::Headers headers{};
};

class ServerApi : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // Per process: ctest runs each test of the suite as its own process, maybe in parallel.
    dir_ = new std::string(TestDir("api-" + std::to_string(getpid())));
    const int domain = TestDomain(0);
    server_ = new Server(*dir_, domain, {"--token", kToken, "--heartbeat-s", "0.5", "--agent-timeout-s", "3"});
    agents_ = new Agents(*dir_, domain);
    agents_->Start(0);
    ASSERT_TRUE(WaitAgentsAlive(*server_, {0}, 30.0)) << "agent 0 never became alive; see " << *dir_;
  }
  static void TearDownTestSuite() {
    delete agents_;
    delete server_;
    delete dir_;
  }
  static std::string* dir_;
  static Server* server_;
  static Agents* agents_;
};
std::string* ServerApi::dir_ = nullptr;
Server* ServerApi::server_ = nullptr;
Agents* ServerApi::agents_ = nullptr;

Reply Send(httplib::Client& c, const BadCase& k) {
  httplib::Headers h = Bearer(k.token);
  for (const auto& kv : k.headers) h.insert(kv);
  if (k.method == "GET") return ToReply(c.Get(k.path, h));
  if (k.method == "DELETE") return ToReply(c.Delete(k.path, h));
  if (k.method == "PUT") return ToReply(c.Put(k.path, h, k.body, k.content_type));
  if (k.method == "PATCH") return ToReply(c.Patch(k.path, h, k.body, k.content_type));
  if (k.content_type.empty()) {
    // httplib sets no Content-Type for an empty content type only through the raw API.
    httplib::Request req;
    req.method = "POST";
    req.path = k.path;
    req.headers = h;
    req.body = k.body;
    req.set_header("Content-Length", std::to_string(k.body.size()));
    return ToReply(c.send(req));
  }
  return ToReply(c.Post(k.path, h, k.body, k.content_type));
}

TEST_F(ServerApi, BadRequestsGetTheRight4xxAndErrorPath) {
  auto c = server_->Client(30.0);
  const std::string M = "/api/v1/missions";
  std::string deep;
  for (int i = 0; i < 100; ++i) deep += "[";
  for (int i = 0; i < 100; ++i) deep += "]";
  // 10^6 slots, each an empty object: ~3 MB, under the 4 MiB limit: the parser counts first.
  std::string million = R"({"version":1,"duration_s":10,"trajectory":{"type":"hover"},"formation":{"slots":[)";
  for (int i = 0; i < 1000000; ++i) million += i == 0 ? "{}" : ",{}";
  million += "]}}";
  const std::string ten_mb(10u << 20, ' ');
  const std::vector<BadCase> cases = {
      // Body: JSON syntax and types.
      {"malformed JSON", "POST", M, R"({"version": 1, "duration_s": )", "application/json", kToken, 400, "invalid_json",
       ""},
      {"empty body", "POST", M, "", "application/json", kToken, 400, "invalid_json", ""},
      {"not an object", "POST", M, "[1, 2, 3]", "application/json", kToken, 400, "wrong_type", ""},
      {"NaN literal", "POST", M, R"({"version":1,"duration_s":NaN,"trajectory":{"type":"hover"}})", "application/json",
       kToken, 400, "invalid_json", "*"},
      {"huge number 1e999", "POST", M,
       Hover({{"duration_s", 1}})
           .replace(Hover({{"duration_s", 1}}).find("\"duration_s\":1"), 14, "\"duration_s\":1e999"),
       "application/json", kToken, 400, "not_finite", "/duration_s"},
      {"huge duration", "POST", M, Hover({{"duration_s", 1e12}}), "application/json", kToken, 400, "out_of_range",
       "/duration_s"},
      {"negative duration", "POST", M, Hover({{"duration_s", -5}}), "application/json", kToken, 400, "out_of_range",
       "/duration_s"},
      {"duration as string", "POST", M, Hover({{"duration_s", "30"}}), "application/json", kToken, 400, "wrong_type",
       "/duration_s"},
      {"duration as bool", "POST", M, Hover({{"duration_s", true}}), "application/json", kToken, 400, "wrong_type",
       "/duration_s"},
      {"version missing", "POST", M, Hover({{"version", nullptr}}), "application/json", kToken, 400, "missing",
       "/version"},
      {"version 2", "POST", M, Hover({{"version", 2}}), "application/json", kToken, 400, "unsupported_version",
       "/version"},
      {"version 1.5", "POST", M, Hover({{"version", 1.5}}), "application/json", kToken, 400, "*", "/version"},
      {"huge integer id", "POST", M, Hover({{"leader", {{"id", 1e30}}}}), "application/json", kToken, 400, "*",
       "/leader/id"},
      {"unknown top-level field", "POST", M, Hover({{"colour", "red"}}), "application/json", kToken, 400, "unknown_key",
       "/colour"},
      {"unknown nested field", "POST", M, Hover({{"wind", {{"speed", 3}}}}), "application/json", kToken, 400,
       "unknown_key", "/wind/speed"},
      {"key of another trajectory type", "POST", M, Hover({{"trajectory", {{"radius_m", 3}}}}), "application/json",
       kToken, 400, "unknown_key", "/trajectory/radius_m"},
      {"unknown trajectory", "POST", M, Hover({{"trajectory", {{"type", "loop_the_loop"}}}}), "application/json",
       kToken, 400, "unknown_value", "/trajectory/type"},
      {"trajectory missing", "POST", M, Hover({{"trajectory", nullptr}}), "application/json", kToken, 400, "missing",
       "/trajectory"},
      {"unknown controller", "POST", M, Hover({{"controller", {{"type", "pid"}}}}), "application/json", kToken, 400,
       "unknown_value", "/controller/type"},
      {"NaN-like out of range gain", "POST", M, Hover({{"controller", {{"gain_scale", 0}}}}), "application/json",
       kToken, 400, "out_of_range", "/controller/gain_scale"},
      {"bad name characters", "POST", M, Hover({{"name", "a/b"}}), "application/json", kToken, 400,
       "invalid_characters", "/name"},
      {"duplicate key", "POST", M, R"({"version":1,"version":1,"duration_s":3,"trajectory":{"type":"hover"}})",
       "application/json", kToken, 400, "duplicate_key", "*"},
      {"nesting too deep", "POST", M, deep, "application/json", kToken, 400, "invalid_json", "*"},
      {"duplicate slot ids", "POST", M,
       Hover({{"formation", {{"slots", {{{"id", 1}, {"offset_m", {1, 1}}}, {{"id", 1}, {"offset_m", {-1, 1}}}}}}}}),
       "application/json", kToken, 400, "duplicate_id", "/formation/slots/1/id"},
      {"slot id = leader id", "POST", M, Hover({{"formation", {{"slots", {{{"id", 0}, {"offset_m", {1, 1}}}}}}}}),
       "application/json", kToken, 400, "duplicate_id", "/formation/slots/0/id"},
      {"slots too close", "POST", M,
       Hover({{"formation", {{"slots", {{{"id", 1}, {"offset_m", {1, 1}}}, {{"id", 2}, {"offset_m", {1.1, 1}}}}}}}}),
       "application/json", kToken, 400, "slots_too_close", "*"},
      {"10^6 followers by count", "POST", M, Hover({{"formation", {{"preset", "line"}, {"count", 1000000}}}}),
       "application/json", kToken, 400, "*", "/formation/count"},
      {"10^6 slots", "POST", M, million, "application/json", kToken, 400, "too_many_agents", "/formation/slots"},
      {"preset and slots", "POST", M,
       Hover({{"formation", {{"preset", "line"}, {"count", 2}, {"slots", json::array()}}}}), "application/json", kToken,
       400, "conflicting_keys", "/formation"},
      {"10 MB body", "POST", M, ten_mb, "application/json", kToken, 413, "payload_too_large", ""},
      // Headers.
      {"no content type", "POST", M, Hover(), "", kToken, 415, "unsupported_media_type", "header.Content-Type"},
      {"text/plain", "POST", M, Hover(), "text/plain", kToken, 415, "unsupported_media_type", "header.Content-Type"},
      {"missing token", "POST", M, Hover(), "application/json", "", 401, "missing_token", "header.Authorization"},
      {"wrong token", "POST", M, Hover(), "application/json", "not-the-token", 401, "invalid_token",
       "header.Authorization"},
      {"Basic auth",
       "POST",
       M,
       Hover(),
       "application/json",
       "",
       401,
       "invalid_token",
       "header.Authorization",
       {{"Authorization", "Basic dXNlcjpwdw=="}}},
      {"abort without token", "POST", M + "/m-000001/abort", "", "application/json", "", 401, "missing_token",
       "header.Authorization"},
      // Agents.
      {"agents missing", "POST", M,
       Hover({{"formation", {{"slots", {{{"id", 77}, {"offset_m", {2, 2}}}, {{"id", 78}, {"offset_m", {-2, 2}}}}}}}}),
       "application/json", kToken, 409, "agents_unavailable", "/formation"},
      {"leader missing", "POST", M, Hover({{"leader", {{"id", 42}}}}), "application/json", kToken, 409,
       "agents_unavailable", "/leader/id"},
      // Paging and query parameters.
      {"limit 0", "GET", M + "?limit=0", "", "", kToken, 400, "invalid_parameter", "query.limit"},
      {"limit abc", "GET", M + "?limit=abc", "", "", kToken, 400, "invalid_parameter", "query.limit"},
      {"limit huge", "GET", M + "?limit=99999999999999999999", "", "", kToken, 400, "invalid_parameter", "query.limit"},
      {"limit 1.5", "GET", M + "?limit=1.5", "", "", kToken, 400, "invalid_parameter", "query.limit"},
      {"offset -1", "GET", M + "?offset=-1", "", "", kToken, 400, "invalid_parameter", "query.offset"},
      {"status bogus", "GET", M + "?status=flying", "", "", kToken, 400, "invalid_parameter", "query.status"},
      {"unknown parameter", "GET", M + "?sort=name", "", "", kToken, 400, "unknown_parameter", "query.sort"},
      {"repeated parameter", "GET", M + "?limit=1&limit=2", "", "", kToken, 400, "duplicate_parameter", "query.limit"},
      {"parameter on agents", "GET", "/api/v1/agents?x=1", "", "", kToken, 400, "unknown_parameter", "query.x"},
      // Unknown missions and paths.
      {"unknown mission", "GET", M + "/m-999999", "", "", kToken, 404, "not_found", "url.id"},
      {"malformed mission id", "GET", M + "/../../etc/passwd", "", "", kToken, 404, "*", "*"},
      {"garbage mission id", "GET", M + "/hello", "", "", kToken, 404, "not_found", "url.id"},
      {"abort unknown mission", "POST", M + "/m-999999/abort", "", "application/json", kToken, 404, "not_found",
       "url.id"},
      {"log of unknown mission", "GET", M + "/m-999999/log", "", "", kToken, 404, "not_found", "url.id"},
      {"telemetry of unknown mission", "GET", M + "/m-999999/telemetry", "", "", kToken, 404, "not_found", "url.id"},
      {"log format xml", "GET", M + "/m-999999/log?format=xml", "", "", kToken, 400, "invalid_parameter",
       "query.format"},
      {"replay speed -1", "GET", M + "/m-999999/telemetry?speed=-1", "", "", kToken, 400, "invalid_parameter",
       "query.speed"},
      {"bad Last-Event-ID",
       "GET",
       "/api/v1/telemetry",
       "",
       "",
       kToken,
       400,
       "invalid_header",
       "header.Last-Event-ID",
       {{"Last-Event-ID", "yesterday"}}},
      {"unknown endpoint", "GET", "/api/v1/missionz", "", "", kToken, 404, "not_found", "url"},
      {"unknown API version", "GET", "/api/v2/missions", "", "", kToken, 404, "not_found", "url"},
      // Wrong methods.
      {"DELETE missions", "DELETE", M, "", "", kToken, 405, "method_not_allowed", "url"},
      {"PUT a mission", "PUT", M + "/m-000001", Hover(), "application/json", kToken, 405, "method_not_allowed", "url"},
      {"PATCH a mission", "PATCH", M + "/m-000001", Hover(), "application/json", kToken, 405, "method_not_allowed",
       "url"},
      {"POST agents", "POST", "/api/v1/agents", "{}", "application/json", kToken, 405, "method_not_allowed", "url"},
      {"GET abort", "GET", M + "/m-000001/abort", "", "", kToken, 405, "method_not_allowed", "url"},
      {"POST health", "POST", "/api/v1/health", "{}", "application/json", kToken, 405, "method_not_allowed", "url"},
  };
  ASSERT_GE(cases.size(), 40u);
  int checked = 0;
  for (const BadCase& k : cases) {
    SCOPED_TRACE(k.name);
    const Reply r = Send(*c, k);
    ASSERT_NE(r.status, -1) << k.name << ": no response";
    EXPECT_EQ(r.status, k.status) << k.name << ": " << r.text.substr(0, 300);
    ASSERT_TRUE(r.body.is_object() && r.body.contains("error"))
        << k.name << ": not the error shape: " << r.text.substr(0, 300);
    const json& e = r.body["error"];
    EXPECT_TRUE(e.contains("code") && e["code"].is_string()) << k.name;
    EXPECT_TRUE(e.contains("message") && e["message"].is_string() && !e["message"].get<std::string>().empty())
        << k.name;
    EXPECT_TRUE(e.contains("path") && e["path"].is_string()) << k.name;
    if (k.code != "*") {
      EXPECT_EQ(e.value("code", ""), k.code) << k.name << ": " << e.dump();
    }
    if (k.error_path != "*") {
      EXPECT_EQ(e.value("path", "?"), k.error_path) << k.name << ": " << e.dump();
    }
    if (k.code == "agents_unavailable") {
      EXPECT_TRUE(e.contains("missing_ids")) << e.dump();
    }
    if (k.status == 401) {
      EXPECT_TRUE(r.headers.count("WWW-Authenticate")) << k.name;
    }
    if (k.status == 405) {
      EXPECT_TRUE(r.headers.count("Allow")) << k.name;
    }
    // The server stays healthy after every bad request.
    const Reply h = Get(*c, "/api/v1/health");
    ASSERT_EQ(h.status, 200) << "unhealthy after " << k.name;
    EXPECT_EQ(h.body.value("status", ""), "ok");
    ++checked;
  }
  EXPECT_GE(checked, 40);
  EXPECT_TRUE(server_->Running());
  // The 409 names exactly the missing ids.
  const Reply r = PostJson(*c, "/api/v1/missions",
                           Hover({{"formation", {{"slots", {{{"id", 77}, {"offset_m", {2, 2}}}}}}}}), kToken);
  ASSERT_EQ(r.status, 409);
  EXPECT_EQ(r.body["error"]["missing_ids"], json::array({77}));
  // Nothing was stored by any of them.
  const Reply list = Get(*c, "/api/v1/missions?status=pending");
  ASSERT_EQ(list.status, 200);
  for (const auto& m : list.body["items"]) EXPECT_NE(m["name"], "api-test") << m.dump();
}

TEST_F(ServerApi, SubmitGetListAbort) {
  auto c = server_->Client();
  const Reply sub = PostJson(*c, "/api/v1/missions", Hover({}, 20.0), kToken);
  ASSERT_EQ(sub.status, 201) << sub.text;
  const std::string id = sub.body["id"];
  EXPECT_EQ(sub.body["status"], "pending");
  EXPECT_EQ(sub.headers.find("Location")->second, "/api/v1/missions/" + id);
  const Reply got = Get(*c, "/api/v1/missions/" + id);
  ASSERT_EQ(got.status, 200);
  EXPECT_EQ(got.body["id"], id);
  EXPECT_EQ(got.body["mission"]["name"], "api-test");
  EXPECT_EQ(got.body["mission"]["steady_from_s"], 10.0);  // the effective mission: defaults filled in
  EXPECT_TRUE(got.body["history"].is_array());
  const Reply list = Get(*c, "/api/v1/missions?limit=1&offset=0");
  ASSERT_EQ(list.status, 200);
  EXPECT_EQ(list.body["items"].size(), 1u);
  EXPECT_GE(list.body["total"].get<int>(), 1);
  // It runs, then is aborted.
  const json running = WaitMission(
      *server_, id, [](const json& m) { return m["status"] == "running"; }, 15.0);
  ASSERT_EQ(running["status"], "running") << running.dump();
  const Reply ab = PostJson(*c, "/api/v1/missions/" + id + "/abort", "", kToken);
  ASSERT_EQ(ab.status, 200) << ab.text;
  EXPECT_EQ(ab.body["status"], "aborted");
  const Reply after = Get(*c, "/api/v1/missions/" + id);
  EXPECT_EQ(after.body["status"], "aborted");
  EXPECT_TRUE(after.body["metrics"].is_object());
  EXPECT_EQ(after.body["metrics_final"], true);
  // Aborting again: 409 with the current status.
  const Reply again = PostJson(*c, "/api/v1/missions/" + id + "/abort", "", kToken);
  EXPECT_EQ(again.status, 409);
  EXPECT_EQ(again.body["error"]["code"], "not_abortable");
  const Reply aborted = Get(*c, "/api/v1/missions?status=aborted");
  ASSERT_EQ(aborted.status, 200);
  EXPECT_GE(aborted.body["total"].get<int>(), 1);
  // Reads are open without a token.
  EXPECT_EQ(Get(*c, "/api/v1/agents").status, 200);
  EXPECT_EQ(Get(*c, "/api/v1/schema/mission").status, 200);
  const Reply schema = Get(*c, "/api/v1/schema/mission");
  EXPECT_EQ(schema.body["$schema"], "https://json-schema.org/draft/2020-12/schema");
  const Reply metrics = Get(*c, "/metrics");
  ASSERT_EQ(metrics.status, 200);
  for (const char* name :
       {"swarm_missions{status=\"aborted\"}", "swarm_agents_alive", "swarm_agents_lost", "swarm_samples_received_total",
        "swarm_samples_rejected_total", "swarm_deadline_misses_total", "swarm_sse_clients",
        "swarm_http_request_duration_seconds_bucket"}) {
    EXPECT_NE(metrics.text.find(name), std::string::npos) << name;
  }
  const Reply root = Get(*c, "/");
  EXPECT_EQ(root.status, 200);
}

TEST_F(ServerApi, PendingMissionStreamsStatusAndHeartbeats) {
  auto c = server_->Client();
  const Reply sub = PostJson(*c, "/api/v1/missions", Hover({}, 2.0), kToken);
  ASSERT_EQ(sub.status, 201) << sub.text;
  const std::string id = sub.body["id"];
  bool status = false, heartbeat = false, batch = false, end = false;
  std::uint64_t last_id = 0;
  bool in_order = true;
  const int st = ReadSse(
      *server_, "/api/v1/missions/" + id + "/telemetry",
      [&](const SseEvent& e) {
        if (e.comment && e.comment_text.find("heartbeat") != std::string::npos) heartbeat = true;
        if (e.event == "status") status = true;
        if (e.event == "telemetry") {
          batch = true;
          const std::uint64_t k = std::stoull(e.id);
          if (last_id != 0 && k != last_id + 1) in_order = false;
          last_id = k;
          const json d = json::parse(e.data);
          EXPECT_EQ(d["mission_id"], id);
          EXPECT_EQ(d["agents"].size(), 1u);
        }
        if (e.event == "end") {
          end = true;
          return false;
        }
        return true;
      },
      30.0);
  EXPECT_EQ(st, 200);
  EXPECT_TRUE(status);
  EXPECT_TRUE(heartbeat) << "no heartbeat while pending (--heartbeat-s 0.5, start delay 2 s)";
  EXPECT_TRUE(batch);
  EXPECT_TRUE(in_order);
  EXPECT_TRUE(end) << "the stream of a finished mission ends with event: end";
  // Now it is finished: the same endpoint replays its log, as fast as possible.
  const json m = WaitMission(
      *server_, id, [](const json& j) { return j["status"] == "completed"; }, 15.0);
  ASSERT_EQ(m["status"], "completed") << m.dump();
  std::uint64_t replayed = 0;
  bool replay_end = false;
  ReadSse(
      *server_, "/api/v1/missions/" + id + "/telemetry?speed=0",
      [&](const SseEvent& e) {
        if (e.event == "telemetry") {
          const std::uint64_t k = std::stoull(e.id);
          EXPECT_EQ(k, replayed + 1);
          replayed = k;
        }
        if (e.event == "end") {
          replay_end = true;
          return false;
        }
        return true;
      },
      20.0);
  EXPECT_TRUE(replay_end);
  EXPECT_GE(replayed, 45u);  // 2 s at 25 Hz = 50 batches (plus the tail until completion)
  // Last-Event-ID resumes the replay after that batch.
  std::uint64_t first_after = 0;
  ReadSse(*server_, "/api/v1/missions/" + id + "/telemetry?speed=0",
          [&](const SseEvent& e) {
            if (e.event == "telemetry") {
              first_after = std::stoull(e.id);
              return false;
            }
            return true;
          },
          20.0, {{"Last-Event-ID", "30"}});
  EXPECT_EQ(first_after, 31u);
}

TEST(ServerStart, RefusesANonLoopbackBindWithoutAToken) {
  const std::string dir = TestDir("bind_refused");
  Proc p(
      {Bin("mission_server/swarm_server"), "--bind", "0.0.0.0", "--port", "0", "--data-dir", dir + "/data", "--no-dds"},
      dir + "/server.log");
  EXPECT_EQ(p.Wait(20.0), 2);
  EXPECT_NE(ReadText(dir + "/server.log").find("refusing"), std::string::npos);
  // With a token it starts.
  Proc ok({Bin("mission_server/swarm_server"), "--bind", "0.0.0.0", "--port", "0", "--data-dir", dir + "/data2",
           "--no-dds", "--token", "x", "--port-file", dir + "/port"},
          dir + "/server2.log");
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (!std::filesystem::exists(dir + "/port") && std::chrono::steady_clock::now() < until && ok.Running()) {
    SleepS(0.05);
  }
  EXPECT_TRUE(std::filesystem::exists(dir + "/port"));
  EXPECT_EQ(ok.Stop(5.0), 0);
}

TEST(ServerStart, ASecondServerOnAPortInUseFailsAndNamesIt) {
  const std::string dir = TestDir("port_in_use");
  Proc first({Bin("mission_server/swarm_server"), "--port", "0", "--data-dir", dir + "/data1", "--no-dds",
              "--port-file", dir + "/port"},
             dir + "/server1.log");
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (!std::filesystem::exists(dir + "/port") && std::chrono::steady_clock::now() < until && first.Running()) {
    SleepS(0.05);
  }
  ASSERT_TRUE(std::filesystem::exists(dir + "/port"));
  const std::string text = ReadText(dir + "/port");  // written atomically
  const std::string port = text.substr(0, text.find('\n'));
  // cpp-httplib's default socket options (SO_REUSEPORT) would let this one bind too and take
  // half of the first server's connections.
  Proc second({Bin("mission_server/swarm_server"), "--port", port, "--data-dir", dir + "/data2", "--no-dds"},
              dir + "/server2.log");
  EXPECT_EQ(second.Wait(20.0), 1);
  EXPECT_NE(ReadText(dir + "/server2.log").find("cannot listen on 127.0.0.1:" + port), std::string::npos)
      << ReadText(dir + "/server2.log");
  EXPECT_TRUE(first.Running());
  EXPECT_EQ(first.Stop(5.0), 0);
}

}  // namespace
}  // namespace swarm::servertest
