// Helpers for the mission-server tests and benchmark: a real swarm_server process on a free
// loopback port (--port 0 --port-file) with a temporary data dir, real swarm_agent processes
// on a dedicated DDS domain, an HTTP client, and an SSE client. Every process is stopped by
// PID in every exit path (destructors). No gtest here: bench/server_sse.cpp uses it too.
// Include it after the project's headers: httplib.h pulls in <resolv.h>, whose `_res` macro
// breaks Eigen's headers included after it.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "../common/child_process.hpp"
#include "swarm/dds/clock.hpp"
// Eigen's Core before httplib.h: the <resolv.h> that httplib.h includes defines a macro `_res`,
// a parameter name in Eigen/Core's headers, so Eigen/Core must be read first (whichever headers
// the including test reads next).
#include <Eigen/Core>
// httplib.h after Eigen/Core (see above).
#include <httplib.h>

namespace swarm::servertest {

namespace fs = std::filesystem;
using nlohmann::json;

inline std::string Bin(const std::string& rel) { return std::string(SWARM_BINARY_DIR) + "/" + rel; }
/// The agent binary: $SWARM_TEST_AGENT_BIN if set (to try the server against another agent
/// build), else the build tree's.
inline std::string AgentBin() {
  const char* env = std::getenv("SWARM_TEST_AGENT_BIN");
  return env != nullptr && *env != '\0' ? std::string(env) : Bin("agent/swarm_agent");
}
/// The server binary: $SWARM_TEST_SERVER_BIN if set (e.g. a wrapper that runs it under a
/// profiler), else the build tree's.
inline std::string ServerBin() {
  const char* env = std::getenv("SWARM_TEST_SERVER_BIN");
  return env != nullptr && *env != '\0' ? std::string(env) : Bin("mission_server/swarm_server");
}
inline std::string Src(const std::string& rel) { return std::string(SWARM_SOURCE_DIR) + "/" + rel; }

inline std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

using dds::RealNs;  // swarm/dds/clock.hpp

inline void SleepS(double s) { std::this_thread::sleep_for(std::chrono::duration<double>(s)); }

/// Participants heard on a DDS domain within wait_s (-1: cannot create one there).
inline int ParticipantsOn(int domain, double wait_s) {
  namespace fdds = eprosima::fastdds::dds;
  struct Listener : fdds::DomainParticipantListener {
    std::atomic<int> n{0};
    void on_participant_discovery(fdds::DomainParticipant*,
                                  eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override {
      if (info.status == eprosima::fastrtps::rtps::ParticipantDiscoveryInfo::DISCOVERED_PARTICIPANT) ++n;
    }
  } listener;
  auto* f = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos qos = fdds::PARTICIPANT_QOS_DEFAULT;
  qos.name("swarm_test_domain_probe");
  auto* p = f->create_participant(static_cast<fdds::DomainId_t>(domain), qos, &listener, fdds::StatusMask::none());
  if (p == nullptr) return -1;
  SleepS(wait_s);
  p->set_listener(nullptr);
  f->delete_participant(p);
  return listener.n.load();
}

/// The DDS domain for one test process: domains 100-229 hold 26 groups of 5; the build
/// directory and the process id pick the group (so that parallel test runs, of one build tree
/// or of several, e.g. CI next to a developer's build, rarely share one) and `offset` (0-4)
/// the domain in it. A domain on which other participants are heard is skipped for the next
/// group. SWARM_TEST_DOMAIN_GROUP forces a group.
///
/// Under ctest (scripts/test.sh) the domain is the one ctest allocated to this test: the
/// resource `dds_domain` of tests/resources.json (domains 170-229, one test each at a time;
/// environment CTEST_RESOURCE_GROUP_0_DDS_DOMAIN = "id:N,slots:1"), so two tests of one run
/// never share a domain, whatever their processes' ids. It too is skipped if others are heard
/// on it (another build tree's run).
inline int TestDomain(int offset) {
  if (const char* r = std::getenv("CTEST_RESOURCE_GROUP_0_DDS_DOMAIN"); r != nullptr) {
    const std::string v(r);
    if (v.rfind("id:", 0) == 0) {
      const int d = std::atoi(v.c_str() + 3);
      if (d > 0 && ParticipantsOn(d, 1.0) == 0) return d;
      std::fprintf(stderr, "DDS domain %d (allocated by ctest) is in use; trying another\n", d);
    }
  }
  constexpr int kBase = 100, kGroups = 26, kWidth = 5;
  // The process id too: ctest -j runs the tests of one build in parallel, and two that probed
  // the same empty domain at the same moment would both take it.
  const int group = static_cast<int>((std::hash<std::string>{}(SWARM_BINARY_DIR) + static_cast<std::size_t>(getpid())) %
                                     static_cast<std::size_t>(kGroups));
  if (const char* g = std::getenv("SWARM_TEST_DOMAIN_GROUP"); g != nullptr && *g != '\0') {
    return kBase + (std::atoi(g) % kGroups) * kWidth + offset;
  }
  for (int i = 0; i < kGroups; ++i) {
    const int d = kBase + ((group + i) % kGroups) * kWidth + offset;
    if (ParticipantsOn(d, 1.0) == 0) return d;
    std::fprintf(stderr, "DDS domain %d is in use; trying another\n", d);
  }
  return kBase + group * kWidth + offset;
}

/// A fresh directory under the build tree (kept after a failure for inspection).
inline std::string TestDir(const std::string& name) {
  const fs::path d = fs::path(SWARM_BINARY_DIR) / "test-server-runs" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d.string();
}

/// A child process, stdout+stderr appended to a log file (a restarted server keeps its log).
/// The destructor stops it (SIGTERM, then SIGKILL after 3 s) if it still runs.
class Proc : public testproc::Child {
 public:
  Proc(const std::vector<std::string>& argv, const std::string& log_path)
      : Child(argv, log_path, {.append_log = true, .stop_grace_s = 3.0}) {}
};

/// Waits until a started swarm_server has written its port file and returns the port; throws
/// naming the log if it exits first or does not write it within `timeout_s`.
inline int WaitForPortFile(Proc& proc, const std::string& port_file, double timeout_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < until) {
    if (!proc.Running()) throw std::runtime_error("swarm_server exited at start; see " + proc.log());
    std::ifstream in(port_file);
    int p = 0;
    if (in >> p && p > 0) return p;
    SleepS(0.02);
  }
  throw std::runtime_error("swarm_server did not write its port file in " +
                           std::to_string(static_cast<int>(timeout_s)) + " s; see " + proc.log());
}

/// swarm_server on 127.0.0.1 and a free port.
class Server {
 public:
  Server(const std::string& dir, int domain, std::vector<std::string> extra = {}, const std::string& tag = "server")
      : dir_(dir), domain_(domain), extra_(std::move(extra)) {
    Start(tag);
  }
  ~Server() { proc_.reset(); }

  void Start(const std::string& tag = "server") {
    const std::string port_file = dir_ + "/" + tag + ".port";
    fs::remove(port_file);
    std::vector<std::string> argv = {ServerBin(),  "--port",       "0",        "--port-file",           port_file,
                                     "--data-dir", dir_ + "/data", "--domain", std::to_string(domain_), "--log-level",
                                     "info"};
    argv.insert(argv.end(), extra_.begin(), extra_.end());
    proc_ = std::make_unique<Proc>(argv, dir_ + "/" + tag + ".log");
    port_ = WaitForPortFile(*proc_, port_file, 20.0);
  }
  /// kill -9.
  void Kill9() {
    proc_->Signal(SIGKILL);
    proc_->Wait(5.0);
  }
  int Stop(double timeout_s = 5.0) { return proc_->Stop(timeout_s); }
  bool Running() { return proc_ && proc_->Running(); }

  [[nodiscard]] int port() const { return port_; }
  [[nodiscard]] const std::string& dir() const { return dir_; }
  [[nodiscard]] std::string log() const { return proc_ ? proc_->log() : ""; }
  [[nodiscard]] int pid() const { return proc_ ? proc_->pid() : -1; }
  [[nodiscard]] std::unique_ptr<httplib::Client> Client(double timeout_s = 10.0) const {
    auto c = std::make_unique<httplib::Client>("127.0.0.1", port_);
    const auto us = static_cast<time_t>(timeout_s * 1e6);
    c->set_read_timeout(us / 1000000, us % 1000000);
    c->set_connection_timeout(5, 0);
    return c;
  }

 private:
  std::string dir_;
  int domain_;
  std::vector<std::string> extra_;
  std::unique_ptr<Proc> proc_;
  int port_ = 0;
};

/// Agent processes on one domain; all stopped by PID on destruction.
class Agents {
 public:
  Agents(std::string dir, int domain) : dir_(std::move(dir)), domain_(domain) {}
  ~Agents() { StopAll(); }
  Proc& Start(int id, const std::vector<std::string>& extra = {}) {
    return Launch(id, {"--id", std::to_string(id)}, extra, "/agent" + std::to_string(id) + ".log");
  }
  /// One process hosting `ids` (docs/agents.md "Agent hosts"), known by its first id.
  Proc& StartHost(const std::vector<int>& ids, const std::vector<std::string>& extra = {}) {
    std::string list;
    for (int id : ids) list += (list.empty() ? "" : ",") + std::to_string(id);
    return Launch(ids.front(), {"--ids", list}, extra, "/host" + std::to_string(ids.front()) + ".log");
  }
  Proc& at(int id) { return *procs_.at(id); }
  void StopAll() {
    for (auto& [id, p] : procs_) p->Signal(SIGTERM);
    for (auto& [id, p] : procs_) p->Stop(3.0);
  }

 private:
  Proc& Launch(int key, const std::vector<std::string>& who, const std::vector<std::string>& extra,
               const std::string& log) {
    std::vector<std::string> argv = who;
    argv.insert(argv.begin(), AgentBin());
    argv.push_back("--domain");
    argv.push_back(std::to_string(domain_));
    argv.push_back("--announce-period-s");
    argv.push_back("0.5");
    // Under SCHED_FIFO, as the agent tests run them (docs/agents.md: on a loaded machine this
    // is what keeps the 30 ms deadline); SWARM_TEST_AGENT_RT=0 turns it off.
    const char* rt = std::getenv("SWARM_TEST_AGENT_RT");
    const std::string prio = rt != nullptr && *rt != '\0' ? rt : "10";
    if (prio != "0") {
      argv.push_back("--rt-priority");
      argv.push_back(prio);
    }
    argv.insert(argv.end(), extra.begin(), extra.end());
    procs_[key] = std::make_unique<Proc>(argv, dir_ + log);
    return *procs_[key];
  }

  std::string dir_;
  int domain_;
  std::map<int, std::unique_ptr<Proc>> procs_;
};

struct Reply {
  int status = -1;  ///< -1: no response (connection error)
  json body;
  std::string text;
  httplib::Headers headers;
};

inline Reply ToReply(const httplib::Result& r) {
  Reply out;
  if (!r) return out;
  out.status = r->status;
  out.text = r->body;
  out.headers = r->headers;
  try {
    out.body = json::parse(r->body);
  } catch (const json::exception&) {
    out.body = nullptr;
  }
  return out;
}

inline httplib::Headers Bearer(const std::string& token) {
  return token.empty() ? httplib::Headers{} : httplib::Headers{{"Authorization", "Bearer " + token}};
}

inline Reply Get(httplib::Client& c, const std::string& path, const httplib::Headers& h = {}) {
  return ToReply(c.Get(path, h));
}

inline Reply PostJson(httplib::Client& c, const std::string& path, const std::string& body,
                      const std::string& token = "", const std::string& content_type = "application/json") {
  return ToReply(c.Post(path, Bearer(token), body, content_type));
}

/// Polls GET /api/v1/missions/{id} until pred(body) or the timeout; returns the last body.
inline json WaitMission(const Server& s, const std::string& id, const std::function<bool(const json&)>& pred,
                        double timeout_s) {
  auto c = s.Client();
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  json last;
  while (std::chrono::steady_clock::now() < until) {
    const Reply r = Get(*c, "/api/v1/missions/" + id);
    if (r.status == 200) {
      last = r.body;
      if (pred(last)) return last;
    }
    SleepS(0.2);
  }
  return last;
}

/// Waits until GET /api/v1/agents lists every id as alive (not lost).
inline bool WaitAgentsAlive(const Server& s, const std::vector<int>& ids, double timeout_s) {
  auto c = s.Client();
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < until) {
    const Reply r = Get(*c, "/api/v1/agents");
    if (r.status == 200) {
      std::size_t ok = 0;
      for (const int id : ids) {
        for (const auto& a : r.body["agents"]) {
          if (a["id"] == id && a["status"] != "lost") ++ok;
        }
      }
      if (ok == ids.size()) return true;
    }
    SleepS(0.2);
  }
  return false;
}

/// One received SSE event.
struct SseEvent {
  std::string id;
  std::string event;
  std::string data;
  std::int64_t recv_ns = 0;
  bool comment = false;  ///< a ":" line (heartbeat)
  std::string comment_text;
};

/// Splits an SSE byte stream into events (and comment lines).
class SseParser {
 public:
  explicit SseParser(std::function<bool(const SseEvent&)> on_event) : on_event_(std::move(on_event)) {}
  /// false: the callback asked to stop.
  bool Feed(const char* data, std::size_t n) {
    buf_.append(data, n);
    const std::int64_t now = RealNs();
    std::size_t pos = 0;
    for (;;) {
      const std::size_t nl = buf_.find('\n', pos);
      if (nl == std::string::npos) break;
      std::string line = buf_.substr(pos, nl - pos);
      pos = nl + 1;
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line.empty()) {
        if (have_) {
          cur_.recv_ns = now;
          if (!on_event_(cur_)) return false;
        }
        cur_ = SseEvent{};
        have_ = false;
        continue;
      }
      if (line[0] == ':') {
        SseEvent c;
        c.comment = true;
        c.comment_text = line.substr(1);
        c.recv_ns = now;
        if (!on_event_(c)) return false;
        continue;
      }
      const std::size_t colon = line.find(':');
      const std::string field = line.substr(0, colon);
      std::string value = colon == std::string::npos ? "" : line.substr(colon + 1);
      if (!value.empty() && value[0] == ' ') value.erase(0, 1);
      have_ = true;
      if (field == "id") cur_.id = value;
      if (field == "event") cur_.event = value;
      if (field == "data") cur_.data += (cur_.data.empty() ? "" : "\n") + value;
    }
    buf_.erase(0, pos);
    return true;
  }

 private:
  std::function<bool(const SseEvent&)> on_event_;
  std::string buf_;
  SseEvent cur_;
  bool have_ = false;
};

/// Reads an SSE endpoint until on_event returns false, the stream ends, or the timeout.
/// Returns the HTTP status (-1: connection failed).
inline int ReadSse(const Server& s, const std::string& path, const std::function<bool(const SseEvent&)>& on_event,
                   double timeout_s, const httplib::Headers& headers = {}) {
  httplib::Client c("127.0.0.1", s.port());
  c.set_read_timeout(static_cast<time_t>(std::ceil(timeout_s)) + 10, 0);
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  SseParser parser([&](const SseEvent& e) {
    if (std::chrono::steady_clock::now() > until) return false;
    return on_event(e);
  });
  int status = -1;
  auto r = c.Get(
      path, headers,
      [&](const httplib::Response& res) {
        status = res.status;
        return true;
      },
      [&](const char* data, std::size_t n) {
        if (std::chrono::steady_clock::now() > until) return false;
        return parser.Feed(data, n);
      });
  (void)r;
  return status;
}

inline double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(
      std::min<double>(static_cast<double>(v.size() - 1), std::floor(p * static_cast<double>(v.size()))));
  return v[i];
}

}  // namespace swarm::servertest

namespace swarm::servertest {

/// What N concurrent SSE clients of one endpoint saw.
struct SseLoadResult {
  int clients = 0;
  int clients_in_order = 0;       ///< every batch id was the previous + 1
  std::uint64_t min_batches = 0;  ///< fewest batches any client received
  std::uint64_t max_batches = 0;
  double min_span_s = 0.0;                ///< shortest first-to-last batch time of any client
  double min_rate_hz = 0.0;               ///< lowest batches per second of any client over its span
  std::uint64_t gaps = 0;                 ///< missing batch ids, all clients
  std::vector<double> sample_latency_ms;  ///< client receive - agent publish, per agent per batch
  /// The same for entries whose sample was at most 100 ms old when the batch was built: agents
  /// that were publishing (an agent is silent before a mission's time 0, and its last sample
  /// ages in the live stream until it is shown "lost").
  std::vector<double> sample_latency_publishing_ms;
  std::vector<double> fanout_latency_ms;  ///< client receive - batch built, per batch
  int http_errors = 0;
};

/// `clients` threads read `path` for `duration_s`; latencies need the client and the agents on
/// the same host (one CLOCK_REALTIME).
inline SseLoadResult RunSseLoad(const Server& s, const std::string& path, int clients, double duration_s) {
  SseLoadResult out;
  out.clients = clients;
  std::mutex mu;
  std::vector<std::thread> threads;
  std::vector<std::uint64_t> counts(static_cast<std::size_t>(clients), 0);
  std::vector<double> spans(static_cast<std::size_t>(clients), 0.0), rates(static_cast<std::size_t>(clients), 0.0);
  for (int i = 0; i < clients; ++i) {
    threads.emplace_back([&, i] {
      std::uint64_t last = 0, n = 0, gaps = 0;
      std::int64_t first_ns = 0, last_ns = 0;
      bool ordered = true;
      std::vector<double> lat, lat_pub, fan;
      lat.reserve(static_cast<std::size_t>(duration_s * 25 * 8));
      const int st = ReadSse(
          s, path,
          [&](const SseEvent& e) {
            if (e.event != "telemetry") return true;
            const std::uint64_t k = std::stoull(e.id);
            if (last != 0 && k != last + 1) {
              ordered = false;
              if (k > last) gaps += k - last - 1;
            }
            last = k;
            ++n;
            if (first_ns == 0) first_ns = e.recv_ns;
            last_ns = e.recv_ns;
            const json d = json::parse(e.data);
            const std::int64_t built = d["built_ns"].get<std::int64_t>();
            fan.push_back(static_cast<double>(e.recv_ns - built) * 1e-6);
            for (const auto& a : d["agents"]) {
              const std::int64_t stamp = a["stamp_ns"].get<std::int64_t>();
              if (stamp > 0 && a["status"] != "lost") {
                lat.push_back(static_cast<double>(e.recv_ns - stamp) * 1e-6);
                if (built - stamp <= 100'000'000) lat_pub.push_back(static_cast<double>(e.recv_ns - stamp) * 1e-6);
              }
            }
            return true;
          },
          duration_s);
      std::lock_guard<std::mutex> lock(mu);
      if (st != 200) ++out.http_errors;
      counts[static_cast<std::size_t>(i)] = n;
      const double span = static_cast<double>(last_ns - first_ns) * 1e-9;
      spans[static_cast<std::size_t>(i)] = span;
      rates[static_cast<std::size_t>(i)] = span > 0.0 ? static_cast<double>(n - 1) / span : 0.0;
      if (ordered && n > 0) ++out.clients_in_order;
      out.gaps += gaps;
      out.sample_latency_ms.insert(out.sample_latency_ms.end(), lat.begin(), lat.end());
      out.sample_latency_publishing_ms.insert(out.sample_latency_publishing_ms.end(), lat_pub.begin(), lat_pub.end());
      out.fanout_latency_ms.insert(out.fanout_latency_ms.end(), fan.begin(), fan.end());
    });
  }
  for (auto& t : threads) t.join();
  out.min_batches = counts.empty() ? 0 : *std::min_element(counts.begin(), counts.end());
  out.max_batches = counts.empty() ? 0 : *std::max_element(counts.begin(), counts.end());
  out.min_span_s = spans.empty() ? 0.0 : *std::min_element(spans.begin(), spans.end());
  out.min_rate_hz = rates.empty() ? 0.0 : *std::min_element(rates.begin(), rates.end());
  return out;
}

}  // namespace swarm::servertest
