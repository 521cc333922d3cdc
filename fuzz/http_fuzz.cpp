// Black-box HTTP fuzz of a live swarm_server (issue "Fault tolerance and security", bad input).
// Starts the server on a free loopback port (--port 0 --port-file) with a fresh data dir and a
// token, then for --seconds sends random and mutated requests over raw TCP: mutations of the
// valid missions in missions/*.json, random bytes, huge and odd headers, bad Content-Length,
// chunked bodies (good and broken), path traversal, unicode and invalid percent-escapes, very
// long paths and query strings, every method, with and without the token. Checks:
//   * no response with a 5xx status (each one is printed with the request that caused it);
//   * the process stays alive, and GET /api/v1/health answers 200 every 50 requests;
//   * VmRSS (from /proc/PID/status) after the run stays within --rss-growth-mb of its value
//     after the warm-up (the first 200 requests).
// Exit 0 if every check held. Deterministic for a given --seed (timing aside).
//   swarm_http_fuzz --server build/mission_server/swarm_server --missions missions
//                   --work /tmp/httpfuzz --seconds 30 [--domain N | --no-dds] [--seed S]
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "http_fuzz_requests.hpp"

extern char** environ;

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct Options {
  std::string server;
  std::string missions = "missions";
  std::string work = "/tmp/swarm_http_fuzz";
  double seconds = 30;
  std::uint64_t seed = 1;
  int domain = -1;  // -1: --no-dds
  double rss_growth_mb = 128;
  std::string token = "fuzz-token-0123456789";
  long health_every = 50;  // requests between health checks
};

[[noreturn]] void Usage() {
  std::fprintf(stderr,
               "usage: swarm_http_fuzz --server PATH [--missions DIR] [--work DIR] [--seconds S]\n"
               "                       [--seed N] [--domain N | --no-dds] [--rss-growth-mb MB]\n"
               "                       [--health-every N]\n");
  std::exit(2);
}

Options ParseArgs(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) Usage();
      return argv[++i];
    };
    if (a == "--server") {
      o.server = next();
    } else if (a == "--missions") {
      o.missions = next();
    } else if (a == "--work") {
      o.work = next();
    } else if (a == "--seconds") {
      o.seconds = std::stod(next());
    } else if (a == "--seed") {
      o.seed = std::stoull(next());
    } else if (a == "--domain") {
      o.domain = std::stoi(next());
    } else if (a == "--no-dds") {
      o.domain = -1;
    } else if (a == "--health-every") {
      o.health_every = std::max(1L, std::stol(next()));
    } else if (a == "--rss-growth-mb") {
      o.rss_growth_mb = std::stod(next());
    } else {
      Usage();
    }
  }
  if (o.server.empty()) Usage();
  return o;
}

std::string ReadText(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// ---- the server process -----------------------------------------------------------------

constexpr const char* kSecret = "SWARM-HTTP-FUZZ-SECRET-7f3a";

class ServerProc {
 public:
  explicit ServerProc(const Options& o) {
    fs::remove_all(o.work);
    fs::create_directories(o.work);
    const std::string port_file = o.work + "/port";
    // A web dir to serve, and a secret next to it that no path may reach.
    fs::create_directories(o.work + "/web/assets");
    std::ofstream(o.work + "/web/index.html") << "<html>fuzz</html>\n";
    std::ofstream(o.work + "/web/assets/app.js") << "// fuzz\n";
    std::ofstream(o.work + "/secret.txt") << kSecret << "\n";
    std::vector<std::string> argv = {o.server,        "--port",         "0",       "--port-file", port_file,
                                     "--data-dir",    o.work + "/data", "--token", o.token,       "--web-dir",
                                     o.work + "/web", "--log-level",    "warn"};
    if (o.domain >= 0) {
      argv.insert(argv.end(), {"--domain", std::to_string(o.domain)});
    } else {
      argv.emplace_back("--no-dds");
    }
    log_ = o.work + "/server.log";
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log_.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    std::vector<char*> args;
    for (auto& s : argv) args.push_back(s.data());
    args.push_back(nullptr);
    if (posix_spawn(&pid_, args[0], &fa, nullptr, args.data(), environ) != 0) {
      std::fprintf(stderr, "http_fuzz: cannot start %s\n", o.server.c_str());
      std::exit(2);
    }
    posix_spawn_file_actions_destroy(&fa);
    const auto until = Clock::now() + std::chrono::seconds(30);
    while (Clock::now() < until) {
      if (!Alive()) {
        std::fprintf(stderr, "http_fuzz: swarm_server exited at start; see %s\n", log_.c_str());
        std::exit(2);
      }
      std::ifstream in(port_file);
      if (in >> port_ && port_ > 0) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    std::fprintf(stderr, "http_fuzz: no port file; see %s\n", log_.c_str());
    Stop();
    std::exit(2);
  }
  ~ServerProc() { Stop(); }
  ServerProc(const ServerProc&) = delete;
  ServerProc& operator=(const ServerProc&) = delete;

  bool Alive() {
    if (exited_) return false;
    int st = 0;
    if (waitpid(pid_, &st, WNOHANG) == pid_) {
      exited_ = true;
      status_ = st;
    }
    return !exited_;
  }
  std::string HowItEnded() const {
    if (WIFSIGNALED(status_)) return "killed by signal " + std::to_string(WTERMSIG(status_));
    return "exited with " + std::to_string(WEXITSTATUS(status_));
  }
  /// SIGTERM (then SIGKILL after 10 s); the exit code, 128+signal if killed.
  int Stop() {
    if (!Alive()) return WIFEXITED(status_) ? WEXITSTATUS(status_) : 128 + WTERMSIG(status_);
    ::kill(pid_, SIGTERM);
    for (int i = 0; i < 1000 && Alive(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    if (Alive()) {
      ::kill(pid_, SIGKILL);
      while (Alive()) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return WIFEXITED(status_) ? WEXITSTATUS(status_) : 128 + WTERMSIG(status_);
  }
  long RssKb() const {
    std::ifstream in("/proc/" + std::to_string(pid_) + "/status");
    std::string line;
    while (std::getline(in, line)) {
      if (line.rfind("VmRSS:", 0) == 0) return std::atol(line.c_str() + 6);
    }
    return -1;
  }
  [[nodiscard]] int port() const { return port_; }
  [[nodiscard]] const std::string& log() const { return log_; }

 private:
  pid_t pid_ = -1;
  int port_ = 0;
  bool exited_ = false;
  int status_ = 0;
  std::string log_;
};

// ---- one exchange over raw TCP ----------------------------------------------------------

struct Outcome {
  int status = -1;  // -1: the server closed or timed out without a status line
  std::string head;
  std::string body;  // the whole response, if asked for
};

// Sends `request` (optionally in small pieces) and reads until the end of the status line's
// header block, the server closing, or `timeout_ms`.
Outcome Exchange(int port, const std::string& request, int timeout_ms, bool trickle, bool whole = false,
                 bool incomplete = false) {
  Outcome out;
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return out;
  timeval tv{timeout_ms / 1000, (timeout_ms % 1000) * 1000};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  ::setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
  const int one = 1;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    ::close(fd);
    out.status = -2;  // could not connect at all
    return out;
  }
  std::size_t sent = 0;
  while (sent < request.size()) {
    const std::size_t chunk = trickle ? std::min<std::size_t>(7, request.size() - sent) : request.size() - sent;
    const ssize_t n = ::send(fd, request.data() + sent, chunk, MSG_NOSIGNAL);
    if (n <= 0) break;  // the server may close early on garbage; that is fine
    sent += static_cast<std::size_t>(n);
  }
  // An incomplete request: end it, so that a server waiting for the rest sees EOF at once
  // (only then: cpp-httplib 0.11 does not answer a complete request after the client's FIN).
  if (incomplete) ::shutdown(fd, SHUT_WR);
  std::string buf;
  char tmp[4096];
  while ((whole || buf.find("\r\n\r\n") == std::string::npos) && buf.size() < 1048576) {
    const ssize_t n = ::recv(fd, tmp, sizeof tmp, 0);
    if (n <= 0) break;
    buf.append(tmp, static_cast<std::size_t>(n));
  }
  ::close(fd);
  if (buf.rfind("HTTP/", 0) == 0) {
    const auto sp = buf.find(' ');
    if (sp != std::string::npos && sp + 4 <= buf.size()) out.status = std::atoi(buf.c_str() + sp + 1);
  }
  out.head = buf.substr(0, std::min<std::size_t>(buf.size(), 300));
  if (whole) out.body = buf;
  return out;
}

using swarm_http_fuzz::Gen;

std::string Printable(const std::string& s, std::size_t max) {
  std::string out;
  for (std::size_t i = 0; i < s.size() && out.size() < max; ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c == '\r') {
      out += "\\r";
    } else if (c == '\n') {
      out += "\\n";
    } else if (c < 0x20 || c >= 0x7f) {
      char b[8];
      std::snprintf(b, sizeof b, "\\x%02x", c);
      out += b;
    } else {
      out += static_cast<char>(c);
    }
  }
  if (s.size() > max) out += "... (" + std::to_string(s.size()) + " bytes)";
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = ParseArgs(argc, argv);
  std::vector<std::string> missions;
  if (fs::is_directory(o.missions)) {
    for (const auto& e : fs::directory_iterator(o.missions)) {
      if (e.path().extension() == ".json") missions.push_back(ReadText(e.path()));
    }
  }
  std::sort(missions.begin(), missions.end());  // directory order must not change the run
  ServerProc server(o);
  std::printf("http_fuzz: swarm_server on 127.0.0.1:%d (%s), %zu seed missions, seed %llu, %.0f s\n", server.port(),
              o.domain >= 0 ? ("DDS domain " + std::to_string(o.domain)).c_str() : "--no-dds", missions.size(),
              static_cast<unsigned long long>(o.seed), o.seconds);
  Gen gen(o.seed, missions, o.token);
  const std::string health = "GET /api/v1/health HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n";
  std::map<int, long> by_status;
  long requests = 0, iterations = 0, failures = 0, rss_start = -1, rss_peak = 0;
  std::vector<long> rss_series;  // MB, at every health check
  const auto until = Clock::now() + std::chrono::duration<double>(o.seconds);
  auto fail = [&](const std::string& what, const std::string& request) {
    ++failures;
    if (failures <= 20) {
      std::printf("FAIL: %s\n  request: %s\n", what.c_str(), Printable(request, 600).c_str());
    }
  };
  // First, fixed hostile missions (each must be refused with a 4xx, and the server must stay
  // healthy): deep nesting (the pre-scan was O(depth^2): 1.1 MB of '[' took 5.5 GB), long
  // arrays, many values, long strings, a body just over the limit.
  {
    auto post = [&](const std::string& body) {
      return "POST /api/v1/missions HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer " + o.token +
             "\r\nContent-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body;
    };
    std::string slots = R"({"version":1,"duration_s":10,"trajectory":{"type":"hover"},"formation":{"slots":[)";
    for (int i = 0; i < 100000; ++i) {
      slots += (i > 0 ? "," : "") + std::string(R"({"id":)") + std::to_string(i + 1) + R"(,"offset_m":[)" +
               std::to_string(i) + ",1]}";
    }
    slots += "]}}";
    std::string waypoints = R"({"version":1,"duration_s":10,"trajectory":{"type":"waypoints","waypoints":[)";
    for (int i = 0; i < 10001; ++i) {
      waypoints += (i > 0 ? "," : "") + std::string(R"({"t_s":)") + std::to_string(i) + R"(,"p_m":[0,0,1]})";
    }
    waypoints += "]}}";
    const std::vector<std::pair<std::string, std::string>> hostile = {
        {"1.1 MB of '['", std::string(1100000, '[')},
        {"1.1 MB of '{\"a\":'",
         [] {
           std::string t;
           while (t.size() < 1100000) t += "{\"a\":";
           return t;
         }()},
        {"100000 slots", slots},
        {"10001 waypoints", waypoints},
        {"2 M zeros", "[" +
                          [] {
                            std::string t;
                            for (int i = 0; i < 1000000; ++i) t += "0,";
                            return t;
                          }() +
                          "0]"},
        {"a 3 MB name",
         R"({"version":1,"name":")" + std::string(3000000, 'n') + R"(","duration_s":1,"trajectory":{"type":"hover"}})"},
        {"4 MiB + 1 bytes", std::string((std::size_t{4} << 20) + 1, ' ')},
    };
    for (const auto& [what, body] : hostile) {
      const auto t0 = Clock::now();
      const Outcome r = Exchange(server.port(), post(body), 30000, false);
      const double dt = std::chrono::duration<double>(Clock::now() - t0).count();
      ++requests;
      ++by_status[r.status < 0 ? r.status : r.status / 100 * 100];
      std::printf("http_fuzz: hostile mission, %s: %d in %.2f s, VmRSS %ld kB\n", what.c_str(), r.status, dt,
                  server.RssKb());
      if (r.status < 400 || r.status >= 500)
        fail("hostile mission (" + what + ") answered " + std::to_string(r.status), "");
      const Outcome h = Exchange(server.port(), health, 5000, false);
      if (h.status != 200) fail("GET /api/v1/health answered " + std::to_string(h.status) + " after " + what, "");
      if (!server.Alive()) break;
    }
  }
  while (Clock::now() < until && server.Alive()) {
    bool trickle = false, incomplete = false;
    const std::string req = gen.Request(trickle, incomplete);
    const Outcome r = Exchange(server.port(), req, 1500, trickle, false, incomplete);
    ++requests;
    ++iterations;
    ++by_status[r.status < 0 ? r.status : r.status / 100 * 100];
    if (r.status == -2) fail("cannot connect to the server", req);
    if (r.status >= 500) fail("status " + std::to_string(r.status) + ": " + Printable(r.head, 300), req);
    if (!server.Alive()) {
      fail("swarm_server " + server.HowItEnded() + " (log: " + server.log() + ")", req);
      break;
    }
    if (iterations % 10 == 0) {  // traversal: the whole response, which must not hold the secret
      const std::string probe = "GET " + gen.Traversal() + " HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n";
      const Outcome t = Exchange(server.port(), probe, 3000, false, true);
      ++requests;
      ++by_status[t.status < 0 ? t.status : t.status / 100 * 100];
      if (t.body.find(kSecret) != std::string::npos) fail("path traversal: the secret file was served", probe);
      if (t.status >= 500) fail("status " + std::to_string(t.status) + ": " + Printable(t.head, 300), probe);
    }
    if (iterations % o.health_every == 0) {
      const Outcome h = Exchange(server.port(), health, 5000, false);
      if (h.status != 200) {
        fail("GET /api/v1/health answered " + std::to_string(h.status) + " after " + std::to_string(requests) +
                 " requests",
             req);
      }
      const long rss = server.RssKb();
      rss_peak = std::max(rss_peak, rss);
      rss_series.push_back(rss / 1024);
      if (rss_start < 0 && iterations >= 200) rss_start = rss;
    }
  }
  const long rss_end = server.RssKb();
  rss_peak = std::max(rss_peak, rss_end);
  if (rss_start < 0) rss_start = rss_end;
  const Outcome h = Exchange(server.port(), health, 5000, false);
  if (server.Alive() && h.status != 200) fail("final GET /api/v1/health answered " + std::to_string(h.status), "");
  const double growth_mb = static_cast<double>(rss_end - rss_start) / 1024.0;
  if (growth_mb > o.rss_growth_mb) {
    fail("VmRSS grew by " + std::to_string(growth_mb) + " MB (bound " + std::to_string(o.rss_growth_mb) + ")", "");
  }
  std::printf("http_fuzz: %ld requests;", requests);
  for (const auto& [k, n] : by_status) {
    if (k == -1) {
      std::printf(" no-response %ld;", n);
    } else if (k == -2) {
      std::printf(" connect-failed %ld;", n);
    } else {
      std::printf(" %dxx %ld;", k / 100, n);
    }
  }
  std::printf(
      "\nhttp_fuzz: VmRSS after warm-up %ld kB, at the end %ld kB (growth %.1f MB, bound %.0f MB), peak sampled %ld "
      "kB\n",
      rss_start, rss_end, growth_mb, o.rss_growth_mb, rss_peak);
  std::printf("http_fuzz: VmRSS MB at the health checks:");
  const std::size_t step = std::max<std::size_t>(1, rss_series.size() / 12);
  for (std::size_t i = 0; i < rss_series.size(); i += step) std::printf(" %ld", rss_series[i]);
  std::printf("\n");
  const bool alive = server.Alive();
  const int rc = server.Stop();
  if (alive && rc != 0) fail("swarm_server exited with " + std::to_string(rc) + " on SIGTERM", "");
  std::printf("http_fuzz: %s (%ld failures)\n", failures == 0 ? "PASSED" : "FAILED", failures);
  return failures == 0 ? 0 : 1;
}
