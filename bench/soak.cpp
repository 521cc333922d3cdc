// Soak benchmark of the mission server (issue 32, item 2; not a ctest): a real swarm_server and
// N real agents in hosts of K (swarm_agent --ids) cycle grid missions over REST back to back
// for --duration-min, while every --kill-every-s (the first half a period in) a random host gets
// kill -9 and is restarted with the same agent ids after --kill-pause-s, and once, at --server-restart-at-min, the
// server gets kill -9 and is restarted on the same data dir and port (docs/server.md
// "Recovery"). Every --sample-every-s it samples, from /proc, the server's and each host's
// VmRSS, open fds (entries of /proc/PID/fd) and threads (Threads: of /proc/PID/status), the
// missions ended so far by final status, the state samples received (the server's
// swarm_samples_received_total, summed over its lives) and recorded (the per-agent `samples`
// of each mission's metrics: final for ended missions, live for the current one), and the data
// directory's size (a walk of the directory, not the server's metrics). Results and the
// command: docs/reliability.md "Soak".
//
// Writes into --out-dir: samples.csv (one row per sample), missions.csv (one row per mission:
// final status and reason), events.csv (kills, restarts), summary.json, soak.svg (the curves)
// and table.md (first --warmup-min vs the end, printed to stdout too); the server's data dir
// (data/) and every process's log. --server-args passes options to swarm_server (e.g.
// "--retain-bytes 2G" once retention exists).
//
//   swarm_bench_soak [--duration-min 60] [--agents 200] [--agents-per-host 50] [--kill-every-s 180]
//                    [--kill-pause-s 5] [--server-restart-at-min 30] [--sample-every-s 10]
//                    [--mission-s 30] [--warmup-min 10] [--out-dir DIR] [--server-args "..."]
//                    [--domain D] [--seed S]
// Exit codes: 0 every criterion PASS; 1 a criterion FAIL (or the server died on its own);
// 2 bad arguments; 3 the server or a host could not be started; 130 SIGINT/SIGTERM. Every
// process it started is stopped by PID on every exit path.
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cctype>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <iomanip>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>

#include "server_harness.hpp"
#include "swarm/core/mission.hpp"

namespace {

using namespace swarm::servertest;
using Clock = std::chrono::steady_clock;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

volatile sig_atomic_t g_signal = 0;
void OnSignal(int s) { g_signal = s; }

double Since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::string UtcNow(const char* fmt) {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[64];
  std::strftime(buf, sizeof buf, fmt, &tm);
  return buf;
}

/// RSS (kB), open fds and threads of a process from /proc; -1 each if it is gone.
struct ProcSample {
  long rss_kb = -1;
  long fds = -1;
  long threads = -1;
};

ProcSample SampleProc(int pid) {
  ProcSample s;
  if (pid <= 0) return s;
  const std::string base = "/proc/" + std::to_string(pid);
  std::ifstream in(base + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) s.rss_kb = std::strtol(line.c_str() + 6, nullptr, 10);
    if (line.rfind("Threads:", 0) == 0) s.threads = std::strtol(line.c_str() + 8, nullptr, 10);
  }
  std::error_code ec;
  long n = 0;
  for (fs::directory_iterator it(base + "/fd", ec), end; !ec && it != end; it.increment(ec)) ++n;
  if (!ec && s.threads >= 0) s.fds = n;
  return s;
}

/// Bytes of every regular file under `dir` (files removed during the walk are skipped).
std::uint64_t DirBytes(const fs::path& dir, std::uint64_t* files = nullptr) {
  std::uint64_t total = 0, n = 0;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, fs::directory_options::skip_permission_denied, ec), end;
       !ec && it != end; it.increment(ec)) {
    std::error_code ec2;
    if (it->is_regular_file(ec2) && !ec2) {
      const auto sz = it->file_size(ec2);
      if (!ec2) {
        total += sz;
        ++n;
      }
    }
  }
  if (files != nullptr) *files = n;
  return total;
}

/// Fast DDS shared-memory files in /dev/shm (machine-wide: other users' too): a kill -9 leaves
/// its participant's port segment and lock files behind (docs/agents.md "Restarts and shared memory").
std::uint64_t ShmFastddsFiles(std::uint64_t* bytes) {
  std::uint64_t n = 0, b = 0;
  std::error_code ec;
  for (fs::directory_iterator it("/dev/shm", ec), end; !ec && it != end; it.increment(ec)) {
    if (it->path().filename().string().rfind("fastrtps_", 0) != 0) continue;
    ++n;
    std::error_code ec2;
    const auto sz = it->file_size(ec2);
    if (!ec2) b += sz;
  }
  *bytes = b;
  return n;
}

double LoadAvg1() {
  std::ifstream in("/proc/loadavg");
  double v = 0.0;
  in >> v;
  return v;
}

/// Splits --server-args on white space; '...' and "..." group words.
std::vector<std::string> SplitArgs(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  bool have = false;
  char quote = 0;
  for (const char c : s) {
    if (quote != 0) {
      if (c == quote) {
        quote = 0;
      } else {
        cur += c;
      }
    } else if (c == '\'' || c == '"') {
      quote = c;
      have = true;
    } else if (std::isspace(static_cast<unsigned char>(c)) != 0) {
      if (have) out.push_back(cur);
      cur.clear();
      have = false;
    } else {
      cur += c;
      have = true;
    }
  }
  if (have) out.push_back(cur);
  return out;
}

/// missions/grid_200.json for `agents` agents (leader 0, followers 1..agents-1 in the grid
/// preset), `duration_s` long.
std::string GridMission(int agents, double duration_s) {
  json j = json::parse(ReadText(Src("missions/grid_200.json")));
  j["name"] = "soak-grid-" + std::to_string(agents);
  j.erase("description");
  j.erase("$schema");
  j["duration_s"] = duration_s;
  j["steady_from_s"] = duration_s / 2.0;
  j["formation"]["count"] = agents - 1;
  return j.dump();
}

/// A value of a /metrics text ("\nNAME VALUE"); NaN if absent.
double Metric(const std::string& text, const std::string& name) {
  const std::size_t p = text.find("\n" + name + " ");
  if (p == std::string::npos) return kNaN;
  return std::strtod(text.c_str() + p + name.size() + 2, nullptr);
}

/// A mission's (or an agent's) "status", "?" if the body has none (not polled yet, or not an object).
std::string StatusOf(const json& mission) {
  if (!mission.is_object() || !mission.contains("status") || !mission["status"].is_string()) return "?";
  return mission["status"].get<std::string>();
}

/// swarm_server on 127.0.0.1: first on a free port (--port 0 --port-file), after a kill -9 on
/// the same port and data dir.
class SoakServer {
 public:
  SoakServer(std::string dir, int domain, std::vector<std::string> extra)
      : dir_(std::move(dir)), domain_(domain), extra_(std::move(extra)) {}
  ~SoakServer() { proc_.reset(); }

  /// Starts it and waits until it listens; throws with the log's path if it does not.
  void Start() {
    const std::string port_file = dir_ + "/server.port";
    fs::remove(port_file);
    std::vector<std::string> argv;
    argv.push_back(ServerBin());
    argv.push_back("--port");
    argv.push_back(std::to_string(port_));
    argv.push_back("--port-file");
    argv.push_back(port_file);
    argv.push_back("--data-dir");
    argv.push_back(data_dir());
    argv.push_back("--domain");
    argv.push_back(std::to_string(domain_));
    argv.push_back("--log-level");
    argv.push_back("info");
    for (const auto& a : extra_) argv.push_back(a);
    proc_ = std::make_unique<Proc>(argv, dir_ + "/server.log");
    port_ = WaitForPortFile(*proc_, port_file, 30.0);
  }
  void Kill9() {
    proc_->Signal(SIGKILL);
    proc_->Wait(10.0);
  }
  bool Running() { return proc_ && proc_->Running(); }
  [[nodiscard]] int pid() const { return proc_ ? proc_->pid() : -1; }
  [[nodiscard]] int port() const { return port_; }
  [[nodiscard]] std::string data_dir() const { return dir_ + "/data"; }
  [[nodiscard]] std::string log() const { return dir_ + "/server.log"; }
  [[nodiscard]] std::unique_ptr<httplib::Client> Client(double timeout_s = 10.0) const {
    auto c = std::make_unique<httplib::Client>("127.0.0.1", port_);
    const auto us = static_cast<time_t>(timeout_s * 1e6);
    c->set_read_timeout(us / 1000000, us % 1000000);
    c->set_connection_timeout(2, 0);
    return c;
  }

 private:
  std::string dir_;
  int domain_;
  std::vector<std::string> extra_;
  std::unique_ptr<Proc> proc_;
  int port_ = 0;
};

/// Waits up to timeout_s until GET /api/v1/agents lists every id as alive (not lost).
bool AgentsAlive(const SoakServer& s, const std::vector<int>& ids, double timeout_s) {
  auto c = s.Client(5.0);
  const auto until = Clock::now() + std::chrono::duration<double>(timeout_s);
  do {
    const Reply r = Get(*c, "/api/v1/agents");
    if (r.status == 200 && r.body.is_object() && r.body.contains("agents")) {
      std::set<int> alive;
      for (const auto& a : r.body["agents"]) {
        if (a.is_object() && a.contains("id") && a["id"].is_number_integer() && StatusOf(a) != "lost")
          alive.insert(a["id"].get<int>());
      }
      bool all = true;
      for (const int id : ids) all = all && alive.count(id) != 0U;
      if (all) return true;
    }
    SleepS(0.5);
  } while (Clock::now() < until);
  return false;
}

/// One sample row.
struct Row {
  double t_s = 0.0;
  ProcSample server;
  std::vector<ProcSample> hosts;  // per host, -1 while down
  long host_rss_max = -1, host_fds_max = -1, host_threads_max = -1;
  long long host_rss_sum = 0;
  int hosts_up = 0;
  int server_pid = -1;
  std::map<std::string, int> ended;  // final status -> missions
  double samples_received = 0.0, samples_recorded = 0.0;
  std::uint64_t data_bytes = 0, data_files = 0, registry_bytes = 0, shm_files = 0, shm_bytes = 0;
  int host_kills = 0, server_restarts = 0;
  double load1 = 0.0;
};

/// One mission's record.
struct MissionRec {
  std::string id;
  double submitted_s = 0.0, ended_s = -1.0;
  std::string status, reason;
  double samples = 0.0, expected = 0.0;
  double log_bytes = 0.0;
  int host_outages = 0;  ///< hosts down at its submission + hosts killed while it was pending or running
  bool server_restart = false;
  bool aborted_by_bench = false;
};

double SumSamples(const json& mission) {
  double n = 0.0;
  if (!mission.contains("metrics") || !mission["metrics"].is_object()) return 0.0;
  const json& m = mission["metrics"];
  if (!m.contains("agents") || !m["agents"].is_array()) return 0.0;
  for (const auto& a : m["agents"]) {
    if (a.contains("samples") && a["samples"].is_number()) n += a["samples"].get<double>();
  }
  return n;
}

double Median(std::vector<double> v) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string Fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

// ---------------------------------------------------------------------------------------------
// The plot: one small panel per quantity, minutes on x, hand-written SVG.

struct Series {
  std::string label, color;
  std::vector<double> x, y;  // y NaN: a gap
};

struct Panel {
  std::string title, unit;
  std::vector<Series> series;
};

/// A "nice" tick step (1, 2 or 5 times a power of ten) for about `n` ticks over `span`.
double NiceStep(double span, int n) {
  if (!(span > 0.0)) return 1.0;
  const double raw = span / n;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / p;
  return (f < 1.5 ? 1.0 : f < 3.5 ? 2.0 : f < 7.5 ? 5.0 : 10.0) * p;
}

std::string TickLabel(double v, double step) {
  const int dec = step >= 1.0 ? 0 : static_cast<int>(std::ceil(-std::log10(step) - 1e-9));
  return Fmt(("%." + std::to_string(dec) + "f").c_str(), v);
}

std::string XmlEscape(const std::string& in) {
  std::string out;
  for (const char c : in) {
    if (c == '&') {
      out += "&amp;";
    } else if (c == '<') {
      out += "&lt;";
    } else if (c == '>') {
      out += "&gt;";
    } else {
      out += c;
    }
  }
  return out;
}

std::string Svg(const std::vector<Panel>& panels, double t_end_min, const std::vector<double>& kills_min,
                const std::vector<double>& restarts_min, const std::string& title) {
  const int cols = 2, pw = 440, ph = 210, ml = 60, mr = 15, mt = 40, mb = 36, top = 40;
  const int rows = static_cast<int>((panels.size() + cols - 1) / cols);
  const int W = cols * pw, H = top + rows * ph + 20;
  std::ostringstream o;
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << W << "\" height=\"" << H << "\" viewBox=\"0 0 " << W
    << " " << H << "\" font-family=\"sans-serif\" font-size=\"11\">\n";
  o << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  o << "<text x=\"" << W / 2 << "\" y=\"18\" text-anchor=\"middle\" font-size=\"13\">" << XmlEscape(title)
    << "</text>\n";
  o << "<text x=\"" << W / 2
    << "\" y=\"33\" text-anchor=\"middle\" fill=\"#555\">grey dashes: host kill -9; red "
       "dashes: server kill -9 and restart</text>\n";
  const double xstep = NiceStep(std::max(t_end_min, 0.1), 6);
  const double xmax = std::max(t_end_min, 1e-3);
  for (std::size_t k = 0; k < panels.size(); ++k) {
    const Panel& p = panels[k];
    const int ox = static_cast<int>(k % cols) * pw, oy = top + static_cast<int>(k / cols) * ph;
    const int x0 = ox + ml, x1 = ox + pw - mr, y0 = oy + ph - mb, y1 = oy + mt;
    double lo = kInf, hi = -kInf;
    for (const auto& s : p.series) {
      for (const double v : s.y) {
        if (std::isfinite(v)) {
          lo = std::min(lo, v);
          hi = std::max(hi, v);
        }
      }
    }
    if (!std::isfinite(lo)) {
      lo = 0.0;
      hi = 1.0;
    }
    // At least 10 % of the top value tall, so that noise does not look like growth.
    const double min_span = std::max(0.1 * std::fabs(hi), 1e-6);
    if (hi - lo < min_span) {
      const double mid = 0.5 * (hi + lo);
      lo = mid - min_span / 2;
      hi = mid + min_span / 2;
      if (lo < 0.0 && mid >= 0.0 && (hi + lo) >= 0.0 && lo > -min_span) {
        hi -= lo;
        lo = 0.0;
      }
    }
    const double ystep = NiceStep(hi - lo, 4);
    lo = std::floor(lo / ystep) * ystep;
    hi = std::ceil(hi / ystep) * ystep;
    if (hi <= lo) hi = lo + ystep;
    auto X = [&](double t) { return x0 + (x1 - x0) * t / xmax; };
    auto Y = [&](double v) { return y0 - (y0 - y1) * (v - lo) / (hi - lo); };
    o << "<text x=\"" << (x0 + x1) / 2 << "\" y=\"" << oy + 16 << "\" text-anchor=\"middle\" font-weight=\"bold\">"
      << p.title << "</text>\n";
    o << "<rect x=\"" << x0 << "\" y=\"" << y1 << "\" width=\"" << x1 - x0 << "\" height=\"" << y0 - y1
      << "\" fill=\"none\" stroke=\"#333\"/>\n";
    for (double t = 0.0; t <= xmax + 1e-9; t += xstep) {
      o << "<line x1=\"" << X(t) << "\" y1=\"" << y0 << "\" x2=\"" << X(t) << "\" y2=\"" << y0 + 4
        << "\" stroke=\"#333\"/><text x=\"" << X(t) << "\" y=\"" << y0 + 15 << "\" text-anchor=\"middle\">"
        << TickLabel(t, xstep) << "</text>\n";
    }
    o << "<text x=\"" << (x0 + x1) / 2 << "\" y=\"" << y0 + 28 << "\" text-anchor=\"middle\">minutes</text>\n";
    for (double v = lo; v <= hi + ystep * 1e-6; v += ystep) {
      o << "<line x1=\"" << x0 - 4 << "\" y1=\"" << Y(v) << "\" x2=\"" << x1 << "\" y2=\"" << Y(v)
        << "\" stroke=\"#ddd\"/><text x=\"" << x0 - 6 << "\" y=\"" << Y(v) + 4 << "\" text-anchor=\"end\">"
        << TickLabel(v, ystep) << "</text>\n";
    }
    o << "<text transform=\"translate(" << ox + 14 << "," << (y0 + y1) / 2 << ") rotate(-90)\" text-anchor=\"middle\">"
      << p.unit << "</text>\n";
    for (const double t : kills_min) {
      o << "<line x1=\"" << X(t) << "\" y1=\"" << y1 << "\" x2=\"" << X(t) << "\" y2=\"" << y0
        << "\" stroke=\"#aaa\" stroke-dasharray=\"3,3\"/>\n";
    }
    for (const double t : restarts_min) {
      o << "<line x1=\"" << X(t) << "\" y1=\"" << y1 << "\" x2=\"" << X(t) << "\" y2=\"" << y0
        << "\" stroke=\"#d33\" stroke-dasharray=\"5,3\"/>\n";
    }
    int legend_x = x0 + 6;
    for (const auto& s : p.series) {
      // A polyline per run of finite points (a gap while a process is down).
      std::string pts;
      auto flush = [&] {
        if (!pts.empty()) {
          o << "<polyline fill=\"none\" stroke=\"" << s.color << "\" stroke-width=\"1.5\" points=\"" << pts << "\"/>\n";
        }
        pts.clear();
      };
      for (std::size_t i = 0; i < s.x.size(); ++i) {
        if (!std::isfinite(s.y[i])) {
          flush();
          continue;
        }
        pts += Fmt("%.1f", X(s.x[i])) + "," + Fmt("%.1f", Y(s.y[i])) + " ";
      }
      flush();
      if (p.series.size() > 1) {
        o << "<line x1=\"" << legend_x << "\" y1=\"" << y1 - 8 << "\" x2=\"" << legend_x + 14 << "\" y2=\"" << y1 - 8
          << "\" stroke=\"" << s.color << "\" stroke-width=\"2\"/><text x=\"" << legend_x + 18 << "\" y=\"" << y1 - 4
          << "\">" << s.label << "</text>\n";
        legend_x += 24 + static_cast<int>(s.label.size()) * 6;
      }
    }
  }
  o << "</svg>\n";
  return o.str();
}

int Run(int argc, char** argv) {
  CLI::App app{
      "Soak benchmark of swarm_server with agent hosts, host kills and a server restart (docs/reliability.md "
      "\"Soak\")"};
  double duration_min = 60.0, kill_every_s = 180.0, kill_pause_s = 5.0, restart_at_min = 30.0, sample_every_s = 10.0,
         mission_s = 30.0, warmup_min = 10.0, server_pause_s = 2.0;
  int agents = 200, per_host = 50, domain = -1;
  unsigned seed = 0;
  std::string out_dir, server_args_text, label;
  app.add_option("--duration-min", duration_min, "how long missions are cycled (minutes)")
      ->check(CLI::Range(0.5, 10000.0))
      ->capture_default_str();
  app.add_option("--agents", agents, "agents, ids 0..N-1 (leader 0, the others in a grid)")
      ->check(CLI::Range(2, 1024))
      ->capture_default_str();
  app.add_option("--agents-per-host", per_host, "agents per swarm_agent host process")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  app.add_option("--kill-every-s", kill_every_s, "kill -9 a random host this often (0: never)")
      ->check(CLI::Range(0.0, 1e6))
      ->capture_default_str();
  app.add_option("--kill-pause-s", kill_pause_s, "restart a killed host this long after its kill")
      ->check(CLI::Range(0.0, 600.0))
      ->capture_default_str();
  app.add_option("--server-restart-at-min", restart_at_min, "kill -9 and restart the server once, then (<0: never)")
      ->capture_default_str();
  app.add_option("--server-pause-s", server_pause_s, "restart the server this long after its kill")
      ->check(CLI::Range(0.0, 600.0))
      ->capture_default_str();
  app.add_option("--sample-every-s", sample_every_s, "sample period")
      ->check(CLI::Range(1.0, 600.0))
      ->capture_default_str();
  app.add_option("--mission-s", mission_s, "duration of each mission")
      ->check(CLI::Range(5.0, 3600.0))
      ->capture_default_str();
  app.add_option("--warmup-min", warmup_min,
                 "the criteria compare the end with the minute after this (shortened to a quarter of shorter runs)")
      ->check(CLI::Range(0.0, 10000.0))
      ->capture_default_str();
  app.add_option("--out-dir", out_dir, "new or empty directory for the results (default build/bench-soak-runs/UTC)");
  app.add_option("--server-args", server_args_text,
                 "more swarm_server options, one string (e.g. \"--retain-bytes 2G\")");
  app.add_option("--domain", domain, "DDS domain id (default: a free one in 100-229)")->check(CLI::Range(0, 232));
  app.add_option("--label", label, "a note for the plot's title and the summary (e.g. \"short validation run\")");
  app.add_option("--seed", seed, "seed of the host choice (default: from the clock)");
  CLI11_PARSE(app, argc, argv);
  if (seed == 0) seed = static_cast<unsigned>(std::time(nullptr));
  const double duration_s = duration_min * 60.0;
  double warmup_s = warmup_min * 60.0;
  std::string warmup_note;
  if (warmup_s + 120.0 > duration_s) {
    warmup_s = duration_s / 4.0;
    warmup_note = "warm-up shortened to " + Fmt("%.2f", warmup_s / 60.0) + " min (a quarter of this " +
                  Fmt("%.1f", duration_min) + " min run)";
  }
  const std::vector<std::string> server_args = SplitArgs(server_args_text);
  if (out_dir.empty()) out_dir = std::string(SWARM_BINARY_DIR) + "/bench-soak-runs/" + UtcNow("%Y%m%dT%H%M%SZ");
  {
    std::error_code ec;
    if (fs::exists(out_dir) && !fs::is_empty(out_dir, ec)) {
      std::fprintf(stderr, "--out-dir %s is not empty (its data/ would be recovered); give a new one\n",
                   out_dir.c_str());
      return 2;
    }
    fs::create_directories(out_dir, ec);
    if (ec) {
      std::fprintf(stderr, "cannot create --out-dir %s: %s\n", out_dir.c_str(), ec.message().c_str());
      return 2;
    }
  }
  const std::string mission_text = GridMission(agents, mission_s);
  std::vector<int> ids;
  try {
    ids = swarm::core::ParseMissionText(mission_text).AgentIds();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "the soak mission is invalid: %s\n", e.what());
    return 2;
  }
  std::sort(ids.begin(), ids.end());
  std::vector<std::vector<int>> host_ids;
  for (std::size_t i = 0; i < ids.size(); i += static_cast<std::size_t>(per_host)) {
    std::vector<int> h;
    for (std::size_t k = i; k < std::min(ids.size(), i + static_cast<std::size_t>(per_host)); ++k) h.push_back(ids[k]);
    host_ids.push_back(h);
  }
  const std::size_t nh = host_ids.size();

  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  // Normal scheduling for the hosts on this shared 2-core machine (bench/server_load.cpp);
  // SWARM_TEST_AGENT_RT=N in the environment gives them SCHED_FIFO N.
  setenv("SWARM_TEST_AGENT_RT", "0", 0);
  if (domain < 0) domain = TestDomain(0);

  std::printf(
      "soak: %d agents in %zu hosts of <= %d, %.1f s grid missions for %.1f min, kill -9 a host every %.0f s "
      "(restarted after %.0f s), server kill -9 + restart at %.1f min, sample every %.0f s, domain %d, seed %u\n"
      "out dir %s%s%s\n",
      agents, nh, per_host, mission_s, duration_min, kill_every_s, kill_pause_s, restart_at_min, sample_every_s, domain,
      seed, out_dir.c_str(), server_args.empty() ? "" : ", server args: ", server_args_text.c_str());
  if (!warmup_note.empty()) std::printf("%s\n", warmup_note.c_str());
  std::fflush(stdout);

  int exit_code = 0;
  std::string failure;  // why the run stopped early
  std::vector<Row> rows;
  std::vector<MissionRec> missions;
  std::vector<double> kills_min, restarts_min;
  std::map<int, int> refusals;  // submission status code -> count (-1: no answer)
  json events = json::array();
  std::ofstream samples_csv(out_dir + "/samples.csv"), missions_csv(out_dir + "/missions.csv"),
      events_csv(out_dir + "/events.csv");
  {
    samples_csv << "t_s,t_min,server_pid,server_rss_kb,server_fds,server_threads,hosts_up,host_rss_kb_max,"
                   "host_rss_kb_sum,host_fds_max,host_threads_max,missions_completed,missions_completed_with_reason,"
                   "missions_failed,missions_interrupted,missions_aborted,missions_other,samples_received,"
                   "samples_recorded,data_dir_bytes,data_dir_files,registry_bytes,shm_fastrtps_files,"
                   "shm_fastrtps_bytes,host_kills,server_restarts,load1";
    for (std::size_t h = 0; h < nh; ++h) {
      const std::string k = "host" + std::to_string(host_ids[h].front());
      samples_csv << "," << k << "_rss_kb," << k << "_fds," << k << "_threads";
    }
    samples_csv << "\n";
    missions_csv << "id,submitted_s,ended_s,status,samples_recorded,samples_expected,recorded_pct,log_bytes,"
                    "host_outages_during,server_restart_during,aborted_by_bench,reason\n";
    events_csv << "t_s,event,detail\n";
  }
  auto event = [&](double t, const std::string& what, const std::string& detail) {
    events_csv << Fmt("%.1f", t) << "," << what << ",\"" << detail << "\"\n";
    events_csv.flush();
    json e;
    e["t_s"] = t;
    e["event"] = what;
    e["detail"] = detail;
    events.push_back(e);
    std::printf("  [%6.2f min] %s %s\n", t / 60.0, what.c_str(), detail.c_str());
    std::fflush(stdout);
  };

  double t_run_s = 0.0;
  double startup_s = 0.0;
  int host_kills = 0, server_restarts = 0, host_unexpected = 0;
  double server_restart_ready_s = kNaN;
  {
    SoakServer server(out_dir, domain, server_args);
    Agents hosts(out_dir, domain);
    std::vector<bool> host_up(nh, false);
    std::vector<Clock::time_point> host_restart_at(nh);
    const auto t_boot = Clock::now();
    try {
      server.Start();
      for (std::size_t h = 0; h < nh; ++h) {
        hosts.StartHost(host_ids[h]);
        host_up[h] = true;
      }
      const auto until = Clock::now() + std::chrono::seconds(240);
      bool alive = false;
      while (!alive && Clock::now() < until && g_signal == 0) {
        for (std::size_t h = 0; h < nh; ++h) {
          if (!hosts.at(host_ids[h].front()).Running())
            throw std::runtime_error("host " + std::to_string(host_ids[h].front()) + " exited at start; see " +
                                     hosts.at(host_ids[h].front()).log());
        }
        if (!server.Running()) throw std::runtime_error("swarm_server exited at start; see " + server.log());
        alive = AgentsAlive(server, ids, 2.0);
      }
      if (g_signal != 0) throw std::runtime_error("interrupted during start-up");
      if (!alive) throw std::runtime_error("the agents were not all alive in the server within 240 s; see " + out_dir);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "soak: cannot start: %s\n", e.what());
      return g_signal != 0 ? 130 : 3;
    }
    startup_s = Since(t_boot);
    std::printf("server on port %d (pid %d), %zu hosts up, all %d agents alive after %.1f s\n", server.port(),
                server.pid(), nh, agents, startup_s);
    std::fflush(stdout);

    std::mt19937 rng(seed);
    const auto t0 = Clock::now();
    auto at = [&](double s) {
      return t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
    };
    const auto t_end = at(duration_s);
    const auto t_drain_end = at(duration_s + mission_s + 90.0);
    auto next_sample = t0;
    const bool want_restart = restart_at_min >= 0.0 && restart_at_min * 60.0 < duration_s;
    // Host kills at (k + 1/2) periods, so that with round figures (a kill every 180 s, the
    // restart at 30 min) they fall between server restarts; one due within 20 s of the server's
    // restart waits until 20 s after it.
    const double restart_s = restart_at_min * 60.0;
    int kill_k = 0;
    auto kill_due = [&](int k) {
      double due = (k + 0.5) * kill_every_s;
      if (want_restart && std::fabs(due - restart_s) < 20.0) due = restart_s + 20.0;
      return at(due);
    };
    auto next_kill = kill_every_s > 0.0 ? kill_due(0) : Clock::time_point::max();
    const auto restart_at = want_restart ? at(restart_at_min * 60.0) : Clock::time_point::max();
    bool restarted = false;
    // Cumulative samples received: the counter restarts with the server.
    double received_before = 0.0, received_last = 0.0;
    int received_pid = server.pid();
    // The current mission.
    std::optional<MissionRec> cur;
    json cur_body;
    auto next_poll = t0, next_submit = t0;
    double recorded_done = 0.0;
    std::map<std::string, int> ended;
    auto client = server.Client(10.0);

    auto finish_mission = [&](const json& body, double t) {
      MissionRec m = *cur;
      m.ended_s = t;
      m.status = StatusOf(body);
      m.reason = body.contains("reason") && body["reason"].is_string() ? body["reason"].get<std::string>() : "";
      m.samples = SumSamples(body);
      if (body.contains("log") && body["log"].is_object() && body["log"].contains("bytes") &&
          body["log"]["bytes"].is_number())
        m.log_bytes = body["log"]["bytes"].get<double>();
      const std::string key = m.status == "completed" && !m.reason.empty() ? "completed_with_reason" : m.status;
      ++ended[key];
      recorded_done += m.samples;
      std::string reason = m.reason;
      for (char& c : reason) {
        if (c == '"') c = '\'';
        if (c == '\n') c = ' ';
      }
      missions_csv << m.id << "," << Fmt("%.1f", m.submitted_s) << "," << Fmt("%.1f", m.ended_s) << "," << m.status
                   << "," << Fmt("%.0f", m.samples) << "," << Fmt("%.0f", m.expected) << ","
                   << Fmt("%.2f", m.expected > 0 ? 100.0 * m.samples / m.expected : 0.0) << ","
                   << Fmt("%.0f", m.log_bytes) << "," << m.host_outages << "," << (m.server_restart ? 1 : 0) << ","
                   << (m.aborted_by_bench ? 1 : 0) << ",\"" << reason << "\"\n";
      missions_csv.flush();
      missions.push_back(m);
      cur.reset();
      cur_body = json();
    };

    auto take_sample = [&](double t) {
      Row r;
      r.t_s = t;
      r.server_pid = server.Running() ? server.pid() : -1;
      r.server = SampleProc(r.server_pid);
      r.hosts.resize(nh);
      for (std::size_t h = 0; h < nh; ++h) {
        if (!host_up[h]) continue;
        r.hosts[h] = SampleProc(hosts.at(host_ids[h].front()).pid());
        if (r.hosts[h].rss_kb < 0) continue;
        ++r.hosts_up;
        r.host_rss_max = std::max(r.host_rss_max, r.hosts[h].rss_kb);
        r.host_fds_max = std::max(r.host_fds_max, r.hosts[h].fds);
        r.host_threads_max = std::max(r.host_threads_max, r.hosts[h].threads);
        r.host_rss_sum += r.hosts[h].rss_kb;
      }
      if (r.server_pid > 0) {
        const Reply mr = ToReply(client->Get("/metrics"));
        if (mr.status == 200) {
          const double v = Metric(mr.text, "swarm_samples_received_total");
          if (std::isfinite(v)) {
            if (r.server_pid != received_pid) {
              received_before += received_last;
              received_pid = r.server_pid;
            }
            received_last = v;
          }
        }
      }
      r.samples_received = received_before + received_last;
      r.samples_recorded = recorded_done + (cur ? SumSamples(cur_body) : 0.0);
      r.ended = ended;
      r.data_bytes = DirBytes(server.data_dir(), &r.data_files);
      r.registry_bytes = 0;
      {
        std::error_code ec;
        for (const char* f : {"/registry.sqlite3", "/registry.sqlite3-wal", "/registry.sqlite3-shm"}) {
          const auto sz = fs::file_size(server.data_dir() + f, ec);
          if (!ec) r.registry_bytes += sz;
        }
      }
      r.shm_files = ShmFastddsFiles(&r.shm_bytes);
      r.host_kills = host_kills;
      r.server_restarts = server_restarts;
      r.load1 = LoadAvg1();
      auto n = [&](const char* k) { return r.ended.count(k) != 0U ? r.ended.at(k) : 0; };
      int other = 0;
      for (const auto& [k, v] : r.ended) {
        if (k != "completed" && k != "completed_with_reason" && k != "failed" && k != "interrupted" && k != "aborted")
          other += v;
      }
      samples_csv << Fmt("%.1f", t) << "," << Fmt("%.3f", t / 60.0) << "," << r.server_pid << "," << r.server.rss_kb
                  << "," << r.server.fds << "," << r.server.threads << "," << r.hosts_up << "," << r.host_rss_max << ","
                  << r.host_rss_sum << "," << r.host_fds_max << "," << r.host_threads_max << "," << n("completed")
                  << "," << n("completed_with_reason") << "," << n("failed") << "," << n("interrupted") << ","
                  << n("aborted") << "," << other << "," << Fmt("%.0f", r.samples_received) << ","
                  << Fmt("%.0f", r.samples_recorded) << "," << r.data_bytes << "," << r.data_files << ","
                  << r.registry_bytes << "," << r.shm_files << "," << r.shm_bytes << "," << r.host_kills << ","
                  << r.server_restarts << "," << Fmt("%.2f", r.load1);
      for (const auto& h : r.hosts) samples_csv << "," << h.rss_kb << "," << h.fds << "," << h.threads;
      samples_csv << "\n";
      samples_csv.flush();
      int done = 0;
      for (const auto& [k, v] : r.ended) done += v;
      std::printf(
          "[%6.2f min] server %6.1f MB %4ld fds %3ld thr | hosts %zu/%zu up, max %6.1f MB %4ld fds %3ld thr | "
          "missions %d ended (%d completed, %d with reason, %d failed, %d interrupted) | %.2f M samples recorded, "
          "%.2f M received | data %.1f MB | kills %d, restarts %d | load %.1f\n",
          t / 60.0, static_cast<double>(r.server.rss_kb) / 1024.0, r.server.fds, r.server.threads,
          static_cast<std::size_t>(r.hosts_up), nh, static_cast<double>(r.host_rss_max) / 1024.0, r.host_fds_max,
          r.host_threads_max, done, n("completed"), n("completed_with_reason"), n("failed"), n("interrupted"),
          r.samples_recorded * 1e-6, r.samples_received * 1e-6, static_cast<double>(r.data_bytes) / 1048576.0,
          host_kills, server_restarts, r.load1);
      std::fflush(stdout);
      rows.push_back(std::move(r));
    };

    const double expected_per_mission = static_cast<double>(agents) * 100.0 * mission_s;  // 100 Hz default
    for (;;) {
      if (g_signal != 0) {
        failure = std::string("interrupted by ") + (g_signal == SIGINT ? "SIGINT" : "SIGTERM");
        exit_code = 130;
        break;
      }
      const auto now = Clock::now();
      const double t = std::chrono::duration<double>(now - t0).count();
      if (now >= t_end && !cur) break;
      if (now >= t_drain_end) {
        event(t, "drain_timeout",
              "mission " + cur->id + " still " + StatusOf(cur_body) + " at the end; left unfinished");
        break;
      }
      // The server died on its own: a finding; the run stops.
      if (!server.Running()) {
        failure = "swarm_server exited on its own at t = " + Fmt("%.1f", t) + " s; see " + server.log();
        event(t, "server_died", failure);
        exit_code = 1;
        break;
      }
      // Hosts: due restarts, unexpected exits, the next kill.
      bool start_failed = false;
      for (std::size_t h = 0; h < nh; ++h) {
        const int first = host_ids[h].front();
        if (!host_up[h] && now >= host_restart_at[h]) {
          hosts.StartHost(host_ids[h]);
          host_up[h] = true;
          SleepS(0.2);
          if (!hosts.at(first).Running()) {
            failure = "host " + std::to_string(first) + " did not restart; see " + hosts.at(first).log();
            start_failed = true;
            break;
          }
          event(t, "host_restart", "host " + std::to_string(first) + " pid " + std::to_string(hosts.at(first).pid()));
        } else if (host_up[h] && !hosts.at(first).Running()) {
          ++host_unexpected;
          host_up[h] = false;
          host_restart_at[h] = now;
          event(t, "host_died", "host " + std::to_string(first) + " exited on its own; see " + hosts.at(first).log());
        }
      }
      if (start_failed) {
        event(t, "host_restart_failed", failure);
        exit_code = 3;
        break;
      }
      if (now >= next_kill && now < t_end) {
        next_kill = kill_due(++kill_k);
        std::vector<std::size_t> up;
        for (std::size_t h = 0; h < nh; ++h) {
          if (host_up[h]) up.push_back(h);
        }
        if (!up.empty()) {
          const std::size_t h = up[std::uniform_int_distribution<std::size_t>(0, up.size() - 1)(rng)];
          Proc& p = hosts.at(host_ids[h].front());
          const int pid = p.pid();
          p.Signal(SIGKILL);
          p.Wait(10.0);
          host_up[h] = false;
          host_restart_at[h] =
              now + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(kill_pause_s));
          ++host_kills;
          kills_min.push_back(t / 60.0);
          if (cur) ++cur->host_outages;
          event(t, "host_kill",
                "host " + std::to_string(host_ids[h].front()) + " pid " + std::to_string(pid) +
                    (cur ? " during " + cur->id : ""));
        }
      }
      if (!restarted && now >= restart_at) {
        restarted = true;
        const int pid = server.pid();
        server.Kill9();
        event(t, "server_kill", "pid " + std::to_string(pid) + (cur ? " during " + cur->id : ""));
        if (cur) cur->server_restart = true;
        SleepS(server_pause_s);
        bool ok = false;
        std::string why;
        for (int attempt = 0; attempt < 5 && !ok && g_signal == 0; ++attempt) {
          try {
            server.Start();
            ok = true;
          } catch (const std::exception& e) {
            why = e.what();
            SleepS(2.0);
          }
        }
        if (!ok) {
          failure = "the server did not restart on port " + std::to_string(server.port()) + ": " + why;
          event(Since(t0), "server_restart_failed", failure);
          exit_code = 3;
          break;
        }
        ++server_restarts;
        restarts_min.push_back(t / 60.0);
        // Ready: /api/v1/health answers.
        const auto ready_until = Clock::now() + std::chrono::seconds(30);
        while (Clock::now() < ready_until && Get(*client, "/api/v1/health").status != 200) SleepS(0.1);
        server_restart_ready_s = Since(t0) - t;
        event(Since(t0), "server_restart",
              "pid " + std::to_string(server.pid()) + " port " + std::to_string(server.port()) + ", answering " +
                  Fmt("%.1f", server_restart_ready_s) + " s after the kill");
      }
      // Missions: poll the current one; submit the next when it ended.
      if (cur && now >= next_poll) {
        next_poll = now + std::chrono::seconds(2);
        const Reply r = Get(*client, "/api/v1/missions/" + cur->id);
        if (r.status == 200 && r.body.is_object()) {
          cur_body = r.body;
          const std::string st = StatusOf(r.body);
          if (st != "pending" && st != "running") {
            finish_mission(r.body, t);
            next_submit = now;
          } else if (t - cur->submitted_s > mission_s + 180.0 && !cur->aborted_by_bench) {
            // Stuck: the server should have ended it long ago.
            cur->aborted_by_bench = true;
            const Reply a = PostJson(*client, "/api/v1/missions/" + cur->id + "/abort", "");
            event(t, "mission_stuck",
                  cur->id + " still " + st + " " + Fmt("%.0f", t - cur->submitted_s) +
                      " s after its submission; "
                      "aborted (" +
                      std::to_string(a.status) + ")");
          }
        }
      }
      if (!cur && now < t_end && now >= next_submit) {
        const Reply r = PostJson(*client, "/api/v1/missions", mission_text);
        if (r.status == 201 && r.body.is_object() && r.body.contains("id") && r.body["id"].is_string()) {
          MissionRec m;
          m.id = r.body["id"].get<std::string>();
          m.submitted_s = t;
          m.expected = expected_per_mission;
          for (std::size_t h = 0; h < nh; ++h) m.host_outages += host_up[h] ? 0 : 1;
          cur = m;
          next_poll = now + std::chrono::seconds(2);
        } else {
          ++refusals[r.status];
          next_submit = now + std::chrono::seconds(2);
        }
      }
      if (now >= next_sample) {
        take_sample(t);
        next_sample += std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(sample_every_s));
        if (next_sample < Clock::now()) next_sample = Clock::now();
      }
      SleepS(0.2);
    }
    t_run_s = Since(t0);
    if (exit_code != 130) take_sample(t_run_s);
    if (cur) {
      MissionRec m = *cur;
      m.status = "unfinished";
      m.reason = "still " + StatusOf(cur_body) + " when the run ended";
      missions.push_back(m);
    }
    std::printf("stopping %zu hosts and the server ...\n", nh);
    std::fflush(stdout);
    hosts.StopAll();
  }  // server stopped here

  // ------------------------------------------------------------------------------------------
  // Criteria (issue 32 item 3), the table, the plot, the summary.
  auto window = [&](double from, double to, auto get) {
    std::vector<double> v;
    for (const auto& r : rows) {
      if (r.t_s >= from && r.t_s < to) {
        const double x = get(r);
        if (std::isfinite(x) && x >= 0.0) v.push_back(x);
      }
    }
    return v;
  };
  // The windows compared: a minute (at least 3 samples), shorter in a run too short for two
  // of them after the warm-up.
  const double win_s =
      std::min(std::max(60.0, 3.0 * sample_every_s), std::max(sample_every_s, (t_run_s - warmup_s) / 3.0));
  const double ref_from = warmup_s, ref_to = warmup_s + win_s;
  const double end_from = t_run_s - win_s;
  auto ref_of = [&](auto get) { return Median(window(ref_from, ref_to, get)); };
  auto end_of = [&](auto get) { return Median(window(std::max(end_from, ref_to), 1e18, get)); };
  auto peak_after = [&](auto get) {
    const auto v = window(ref_from, 1e18, get);
    return v.empty() ? kNaN : *std::max_element(v.begin(), v.end());
  };
  auto srv_rss = [](const Row& r) { return static_cast<double>(r.server.rss_kb); };
  auto srv_fds = [](const Row& r) { return static_cast<double>(r.server.fds); };
  auto srv_thr = [](const Row& r) { return static_cast<double>(r.server.threads); };
  auto h_rss = [](const Row& r) { return static_cast<double>(r.host_rss_max); };
  auto h_fds = [](const Row& r) { return static_cast<double>(r.host_fds_max); };
  auto h_thr = [](const Row& r) { return static_cast<double>(r.host_threads_max); };
  auto data_b = [](const Row& r) { return static_cast<double>(r.data_bytes); };
  // Server RSS at the end of each of its lives (median of its last minute) after the warm-up:
  // a restart must not hide growth before it.
  double srv_end_rss = kNaN;
  {
    std::map<int, std::vector<const Row*>> lives;
    for (const auto& r : rows) {
      if (r.server_pid > 0 && r.server.rss_kb > 0) lives[r.server_pid].push_back(&r);
    }
    for (const auto& [pid, rs] : lives) {
      const double last = rs.back()->t_s;
      if (last < ref_to) continue;
      std::vector<double> v;
      for (const Row* r : rs) {
        if (r->t_s >= std::max(last - win_s, ref_to)) v.push_back(srv_rss(*r));
      }
      const double m = Median(v);
      if (std::isfinite(m)) srv_end_rss = std::isfinite(srv_end_rss) ? std::max(srv_end_rss, m) : m;
    }
  }
  struct Criterion {
    std::string name, rule;
    double ref, value;
    bool pass;
  };
  std::vector<Criterion> crit;
  const double srv_ref = ref_of(srv_rss);
  crit.push_back({"server RSS growth after the warm-up",
                  "max over the server's lives of its RSS at the end of the life (median of its last minute) <= 1.05 x "
                  "the median of the minute after the warm-up",
                  srv_ref, srv_end_rss,
                  std::isfinite(srv_ref) && std::isfinite(srv_end_rss) && srv_end_rss <= 1.05 * srv_ref});
  auto flat = [&](const std::string& name, auto get, double rel, double abs_tol, const std::string& rule) {
    const double ref = ref_of(get), peak = peak_after(get);
    const double tol = std::max(rel * ref, abs_tol);
    crit.push_back({name, rule, ref, peak, std::isfinite(ref) && std::isfinite(peak) && peak <= ref + tol});
  };
  flat("host RSS flat", h_rss, 0.05, 0.0,
       "the largest RSS of any host in any sample after the warm-up <= 1.05 x the median (over the minute after the "
       "warm-up) of the largest host RSS");
  flat("host fds flat", h_fds, 0.05, 2.0,
       "the most open fds of any host after the warm-up <= the median of the minute after the warm-up + max(5 %, 2)");
  flat("host threads flat", h_thr, 0.05, 2.0,
       "the most threads of any host after the warm-up <= the median of the minute after the warm-up + max(5 %, 2)");
  {
    int undocumented = 0;
    for (const auto& m : missions) {
      if (m.status != "completed" && m.status != "failed" && m.status != "interrupted" && m.status != "aborted")
        ++undocumented;
    }
    crit.push_back({"every mission ended in a documented state",
                    "completed, failed, interrupted or aborted (docs/api.md); none left unfinished", 0.0,
                    static_cast<double>(undocumented), undocumented == 0 && !missions.empty()});
  }
  bool all_pass = true;
  for (const auto& c : crit) all_pass = all_pass && c.pass;
  if (exit_code == 0 && !all_pass) exit_code = 1;

  std::map<std::string, int> by_status;
  double recorded_total = 0.0, expected_total = 0.0, log_total = 0.0;
  for (const auto& m : missions) {
    ++by_status[m.status == "completed" && !m.reason.empty() ? "completed (with a reason)" : m.status];
    recorded_total += m.samples;
    expected_total += m.expected;
    log_total += m.log_bytes;
  }
  // The table: the minute after the warm-up against the last minute.
  std::ostringstream md;
  auto mb = [](double kb) { return kb / 1024.0; };
  auto pct = [](double a, double b) {
    return std::isfinite(a) && std::isfinite(b) && a > 0 ? Fmt("%+.1f %%", 100.0 * (b - a) / a) : std::string("-");
  };
  md << "Medians over t = " << Fmt("%.2f", ref_from / 60.0) << "-" << Fmt("%.2f", ref_to / 60.0)
     << " min (after the warm-up) and t = " << Fmt("%.2f", std::max(end_from, ref_to) / 60.0) << "-"
     << Fmt("%.2f", t_run_s / 60.0) << " min (the end); peaks: the largest sample after the warm-up.\n\n";
  md << "| quantity | after the warm-up | end | change |\n|---|---:|---:|---:|\n";
  auto row_md = [&](const std::string& q, double a, double b, const char* f) {
    md << "| " << q << " | " << (std::isfinite(a) ? Fmt(f, a) : "-") << " | " << (std::isfinite(b) ? Fmt(f, b) : "-")
       << " | " << pct(a, b) << " |\n";
  };
  row_md("server RSS, MB", mb(ref_of(srv_rss)), mb(end_of(srv_rss)), "%.1f");
  row_md("server RSS at the end of its lives (max), MB", mb(srv_ref), mb(srv_end_rss), "%.1f");
  row_md("server open fds", ref_of(srv_fds), end_of(srv_fds), "%.0f");
  row_md("server threads", ref_of(srv_thr), end_of(srv_thr), "%.0f");
  row_md("host RSS (max over hosts), MB", mb(ref_of(h_rss)), mb(end_of(h_rss)), "%.1f");
  row_md("host RSS peak after the warm-up, MB", mb(ref_of(h_rss)), mb(peak_after(h_rss)), "%.1f");
  row_md("host open fds (max over hosts)", ref_of(h_fds), end_of(h_fds), "%.0f");
  row_md("host threads (max over hosts)", ref_of(h_thr), end_of(h_thr), "%.0f");
  row_md("data directory, MB", ref_of(data_b) / 1048576.0, end_of(data_b) / 1048576.0, "%.1f");
  md << "\n| missions by final status | count |\n|---|---:|\n";
  for (const auto& [k, v] : by_status) md << "| " << k << " | " << v << " |\n";
  md << "| (submissions refused, by HTTP status; -1: no answer) | ";
  {
    std::string s;
    for (const auto& [code, n] : refusals)
      s += (s.empty() ? "" : ", ") + std::to_string(code) + ": " + std::to_string(n);
    md << (s.empty() ? "none" : s) << " |\n";
  }
  md << "\n| criterion (issue 32 item 3) | reference | measured | result |\n|---|---:|---:|---|\n";
  for (const auto& c : crit) {
    const bool kb = c.name.find("RSS") != std::string::npos;
    md << "| " << c.name << " | " << (kb ? Fmt("%.1f MB", mb(c.ref)) : Fmt("%.0f", c.ref)) << " | "
       << (kb ? Fmt("%.1f MB", mb(c.value)) : Fmt("%.0f", c.value)) << " | " << (c.pass ? "PASS" : "FAIL") << " |\n";
  }
  std::ofstream(out_dir + "/table.md") << md.str();

  // The plot.
  std::vector<Panel> panels;
  auto series = [&](const std::string& name, const std::string& color, auto get) {
    Series s;
    s.label = name;
    s.color = color;
    for (const auto& r : rows) {
      s.x.push_back(r.t_s / 60.0);
      const double v = get(r);
      s.y.push_back(v >= 0.0 ? v : kNaN);
    }
    return s;
  };
  {
    Panel p{"server RSS", "MB", {}};
    p.series.push_back(series("server", "#1f77b4", [](const Row& r) {
      return r.server.rss_kb >= 0 ? static_cast<double>(r.server.rss_kb) / 1024.0 : -1.0;
    }));
    panels.push_back(p);
    Panel q{"host RSS (max over hosts)", "MB", {}};
    q.series.push_back(series("host max", "#ff7f0e", [](const Row& r) {
      return r.host_rss_max >= 0 ? static_cast<double>(r.host_rss_max) / 1024.0 : -1.0;
    }));
    panels.push_back(q);
    Panel f{"open fds", "fds", {}};
    f.series.push_back(series("server", "#1f77b4", srv_fds));
    f.series.push_back(series("host max", "#ff7f0e", h_fds));
    panels.push_back(f);
    Panel th{"threads", "threads", {}};
    th.series.push_back(series("server", "#1f77b4", srv_thr));
    th.series.push_back(series("host max", "#ff7f0e", h_thr));
    panels.push_back(th);
    Panel d{"data directory", "MB", {}};
    d.series.push_back(
        series("data dir", "#2ca02c", [](const Row& r) { return static_cast<double>(r.data_bytes) / 1048576.0; }));
    panels.push_back(d);
    Panel m{"missions ended (cumulative)", "missions", {}};
    auto cnt = [](const Row& r, const char* k) {
      return r.ended.count(k) != 0U ? static_cast<double>(r.ended.at(k)) : 0.0;
    };
    m.series.push_back(series("completed", "#2ca02c", [&](const Row& r) { return cnt(r, "completed"); }));
    m.series.push_back(series("with reason", "#bcbd22", [&](const Row& r) { return cnt(r, "completed_with_reason"); }));
    m.series.push_back(series("failed", "#d62728", [&](const Row& r) { return cnt(r, "failed"); }));
    m.series.push_back(series("interrupted", "#9467bd", [&](const Row& r) { return cnt(r, "interrupted"); }));
    panels.push_back(m);
  }
  const std::string title = "swarm_bench_soak " + UtcNow("%Y-%m-%d") + ": " + std::to_string(agents) + " agents in " +
                            std::to_string(nh) + " hosts, " + Fmt("%.0f", mission_s) + " s missions, " +
                            Fmt("%.1f", t_run_s / 60.0) + " min, host kill every " + Fmt("%.0f", kill_every_s) + " s" +
                            (label.empty() ? "" : " (" + label + ")");
  std::ofstream(out_dir + "/soak.svg") << Svg(panels, t_run_s / 60.0, kills_min, restarts_min, title);

  // The summary.
  json s;
  s["date_utc"] = UtcNow("%Y-%m-%dT%H:%M:%SZ");
  json params;
  params["duration_min"] = duration_min;
  params["agents"] = agents;
  params["agents_per_host"] = per_host;
  params["hosts"] = nh;
  params["kill_every_s"] = kill_every_s;
  params["kill_pause_s"] = kill_pause_s;
  params["server_restart_at_min"] = restart_at_min;
  params["sample_every_s"] = sample_every_s;
  params["mission_s"] = mission_s;
  params["warmup_min_used"] = warmup_s / 60.0;
  params["server_args"] = server_args_text;
  params["label"] = label;
  params["domain"] = domain;
  params["seed"] = seed;
  s["parameters"] = params;
  s["startup_s"] = startup_s;
  s["run_s"] = t_run_s;
  s["samples_taken"] = rows.size();
  s["host_kills"] = host_kills;
  s["host_unexpected_exits"] = host_unexpected;
  s["server_restarts"] = server_restarts;
  s["server_restart_answering_s"] =
      std::isfinite(server_restart_ready_s) ? json(server_restart_ready_s) : json(nullptr);
  json st = json::object();
  for (const auto& [k, v] : by_status) st[k] = v;
  s["missions_by_status"] = st;
  json rf = json::object();
  for (const auto& [code, n] : refusals) rf[std::to_string(code)] = n;
  s["submissions_refused"] = rf;
  s["samples_recorded_source"] =
      "sum of metrics.agents[].samples of every mission (GET /api/v1/missions/{id}, final once it ended)";
  s["samples_received_source"] = "swarm_samples_received_total of /metrics, summed over the server's lives";
  s["samples_recorded"] = recorded_total;
  s["samples_expected"] = expected_total;
  s["samples_expected_rule"] = "agents x 100 Hz x mission duration, per mission";
  s["samples_received"] = rows.empty() ? 0.0 : rows.back().samples_received;
  s["flight_log_bytes_total"] = log_total;
  s["data_dir_bytes_end"] = rows.empty() ? 0 : rows.back().data_bytes;
  s["data_dir_bytes_max"] = peak_after(data_b);
  s["shm_fastrtps_files_end"] = rows.empty() ? 0 : rows.back().shm_files;
  json cj = json::array();
  for (const auto& c : crit) {
    json x;
    x["criterion"] = c.name;
    x["rule"] = c.rule;
    x["reference"] = std::isfinite(c.ref) ? json(c.ref) : json(nullptr);
    x["measured"] = std::isfinite(c.value) ? json(c.value) : json(nullptr);
    x["pass"] = c.pass;
    cj.push_back(x);
  }
  s["criteria"] = cj;
  s["all_pass"] = all_pass;
  s["events"] = events;
  if (!failure.empty()) s["stopped_early"] = failure;
  std::ofstream(out_dir + "/summary.json") << s.dump(2) << "\n";

  std::printf("\n%s\n", md.str().c_str());
  for (const auto& c : crit) std::printf("%s: %s\n", c.pass ? "PASS" : "FAIL", c.name.c_str());
  if (!warmup_note.empty()) std::printf("(%s)\n", warmup_note.c_str());
  std::printf("results in %s (samples.csv, missions.csv, events.csv, summary.json, soak.svg, table.md)\n",
              out_dir.c_str());
  if (!failure.empty()) std::fprintf(stderr, "soak: stopped early: %s\n", failure.c_str());
  return exit_code;
}

}  // namespace

int main(int argc, char** argv) {
  // Any exception unwinds through Run's destructors, which stop every process by PID.
  try {
    return Run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "soak: %s\n", e.what());
    return 1;
  }
}
