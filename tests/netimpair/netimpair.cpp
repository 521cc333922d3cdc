// swarm_netimpair: a user-space Ethernet switch with netem-like impairment, for the fault
// tests in network namespaces. This machine's kernel has no sch_netem ("Specified qdisc kind
// is unknown"), so instead of a kernel bridge with netem on its ports, this program is the
// switch: it opens an AF_PACKET raw socket on each of the switch namespace's veth ends,
// learns source MACs, forwards unicast to the learnt port and floods broadcast, multicast and
// unknown destinations, and on every egress copy applies
//   * loss:   each copy dropped with probability --loss-pct (independent, uniform),
//   * delay:  held for --delay-ms plus a uniform jitter in [-jitter, +jitter] ms (at least 0),
//             kept in order per egress port (unlike netem, no reordering),
//   * cuts:   ports listed by `isolate` exchange nothing with any other port (a partition).
// The settings can be changed while it runs: write them to the --control file and send
// SIGHUP. Lines of the control file: `loss_pct X`, `delay_ms X`, `jitter_ms X`,
// `isolate I J ...` (0-based port indexes in --port order; an empty list heals).
// SIGTERM/SIGINT: writes --stats (JSON) and exits.
//
//   swarm_netimpair --port sw-h1 --port sw-h2 ... [--loss-pct 10] [--delay-ms 20]
//                   [--jitter-ms 5] [--seed 1] [--control FILE] [--stats FILE] [--rt-priority P]
//
// The host ends must have checksum and segmentation offload off (ethtool -K eth0 tx off tso
// off gso off): a frame taken from a veth by AF_PACKET and sent on another one is not
// completed by the kernel any more.
#include <arpa/inet.h>
#include <linux/if_packet.h>
#include <net/ethernet.h>
#include <net/if.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <fstream>
#include <map>
#include <queue>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace {

std::atomic<bool> g_stop{false};
std::atomic<bool> g_reload{false};

void OnSignal(int sig) {
  if (sig == SIGHUP) {
    g_reload.store(true);
  } else {
    g_stop.store(true);
  }
}

std::int64_t MonoNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

struct Settings {
  double loss_pct = 0.0;
  double delay_ms = 0.0;
  double jitter_ms = 0.0;
  std::set<int> isolated;
};

struct Port {
  std::string name;
  int ifindex = 0;
  int fd = -1;
  std::uint64_t rx = 0, tx = 0, lost = 0, cut = 0, send_errors = 0;
  std::int64_t last_departure_ns = 0;
};

struct Pending {
  std::int64_t departure_ns = 0;
  std::uint64_t order = 0;  // FIFO among equal departures
  int out = 0;
  std::vector<unsigned char> frame;
  bool operator>(const Pending& o) const {
    return departure_ns != o.departure_ns ? departure_ns > o.departure_ns : order > o.order;
  }
};

[[noreturn]] void Die(const std::string& what) {
  std::fprintf(stderr, "netimpair: %s: %s\n", what.c_str(), std::strerror(errno));
  std::exit(1);
}

bool ReadControl(const std::string& path, Settings& s) {
  std::ifstream in(path);
  if (!in) return false;
  Settings n = s;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string key;
    if (!(ls >> key) || key[0] == '#') continue;
    if (key == "loss_pct") {
      ls >> n.loss_pct;
    } else if (key == "delay_ms") {
      ls >> n.delay_ms;
    } else if (key == "jitter_ms") {
      ls >> n.jitter_ms;
    } else if (key == "isolate") {
      n.isolated.clear();
      int i = 0;
      while (ls >> i) n.isolated.insert(i);
    } else {
      std::fprintf(stderr, "netimpair: unknown control key '%s' ignored\n", key.c_str());
    }
  }
  s = n;
  return true;
}

std::string Describe(const Settings& s) {
  std::ostringstream o;
  o << "loss " << s.loss_pct << " %, delay " << s.delay_ms << " ms, jitter +-" << s.jitter_ms << " ms, isolated {";
  bool first = true;
  for (int i : s.isolated) {
    o << (first ? "" : ",") << i;
    first = false;
  }
  o << "}";
  return o.str();
}

void Usage() {
  std::fprintf(stderr,
               "usage: swarm_netimpair --port IF [--port IF ...] [--loss-pct P] [--delay-ms D] [--jitter-ms J]\n"
               "                       [--seed S] [--control FILE] [--stats FILE] [--rt-priority P]\n");
  std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<Port> ports;
  Settings set;
  std::uint64_t seed = 1;
  std::string control, stats;
  int rt_priority = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) Usage();
      return argv[++i];
    };
    if (a == "--port") {
      Port p;
      p.name = next();
      ports.push_back(p);
    } else if (a == "--loss-pct") {
      set.loss_pct = std::stod(next());
    } else if (a == "--delay-ms") {
      set.delay_ms = std::stod(next());
    } else if (a == "--jitter-ms") {
      set.jitter_ms = std::stod(next());
    } else if (a == "--seed") {
      seed = std::stoull(next());
    } else if (a == "--control") {
      control = next();
    } else if (a == "--stats") {
      stats = next();
    } else if (a == "--rt-priority") {
      rt_priority = std::stoi(next());
    } else {
      Usage();
    }
  }
  if (ports.size() < 2) Usage();
  if (!control.empty()) ReadControl(control, set);

  for (auto& p : ports) {
    p.ifindex = static_cast<int>(if_nametoindex(p.name.c_str()));
    if (p.ifindex == 0) Die("no interface " + p.name);
    p.fd = socket(AF_PACKET, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, htons(ETH_P_ALL));
    if (p.fd < 0) Die("socket(AF_PACKET)");
    sockaddr_ll sll{};
    sll.sll_family = AF_PACKET;
    sll.sll_protocol = htons(ETH_P_ALL);
    sll.sll_ifindex = p.ifindex;
    if (bind(p.fd, reinterpret_cast<sockaddr*>(&sll), sizeof sll) != 0) Die("bind " + p.name);
    packet_mreq mr{};
    mr.mr_ifindex = p.ifindex;
    mr.mr_type = PACKET_MR_PROMISC;
    if (setsockopt(p.fd, SOL_PACKET, PACKET_ADD_MEMBERSHIP, &mr, sizeof mr) != 0) Die("promisc " + p.name);
    const int one = 1;
    // Our own transmissions on this port are not input.
    if (setsockopt(p.fd, SOL_PACKET, PACKET_IGNORE_OUTGOING, &one, sizeof one) != 0) Die("ignore outgoing");
    const int buf = 4 << 20;
    setsockopt(p.fd, SOL_SOCKET, SO_RCVBUF, &buf, sizeof buf);
    setsockopt(p.fd, SOL_SOCKET, SO_SNDBUF, &buf, sizeof buf);
  }
  if (rt_priority > 0) {
    sched_param sp{};
    sp.sched_priority = rt_priority;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
      std::fprintf(stderr, "netimpair: SCHED_FIFO %d refused (%s); normal scheduling\n", rt_priority,
                   std::strerror(errno));
    }
  }
  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGHUP, &sa, nullptr);
  std::fprintf(stderr, "netimpair: %zu ports, %s\n", ports.size(), Describe(set).c_str());

  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::map<std::array<unsigned char, 6>, int> mac_port;
  std::priority_queue<Pending, std::vector<Pending>, std::greater<>> queue;
  std::uint64_t order = 0, queued_max = 0;
  std::vector<pollfd> pfds;
  for (const auto& p : ports) pfds.push_back({p.fd, POLLIN, 0});
  std::vector<unsigned char> buf(1 << 16);

  auto send_due = [&](std::int64_t now) {
    while (!queue.empty() && queue.top().departure_ns <= now) {
      const Pending& q = queue.top();
      Port& out = ports[static_cast<std::size_t>(q.out)];
      if (send(out.fd, q.frame.data(), q.frame.size(), 0) < 0) {
        ++out.send_errors;  // e.g. ENETDOWN while a link is down
      } else {
        ++out.tx;
      }
      queue.pop();
    }
  };

  while (!g_stop.load()) {
    if (g_reload.exchange(false) && !control.empty()) {
      if (ReadControl(control, set)) {
        std::fprintf(stderr, "netimpair: control: %s\n", Describe(set).c_str());
      } else {
        std::fprintf(stderr, "netimpair: cannot read %s\n", control.c_str());
      }
    }
    std::int64_t now = MonoNs();
    send_due(now);
    timespec to{};
    const std::int64_t wait_ns =
        queue.empty() ? 100'000'000 : std::max<std::int64_t>(0, queue.top().departure_ns - now);
    to.tv_sec = static_cast<time_t>(wait_ns / 1'000'000'000);
    to.tv_nsec = static_cast<long>(wait_ns % 1'000'000'000);
    const int n = ppoll(pfds.data(), pfds.size(), &to, nullptr);
    if (n < 0 && errno != EINTR) Die("ppoll");
    now = MonoNs();
    for (std::size_t in = 0; n > 0 && in < ports.size(); ++in) {
      if ((pfds[in].revents & (POLLIN | POLLERR)) == 0) continue;
      for (;;) {
        const ssize_t len = recv(ports[in].fd, buf.data(), buf.size(), 0);
        if (len < 0) break;  // EAGAIN, or ENETDOWN once after a link went down
        if (len < 14) continue;
        ++ports[in].rx;
        std::array<unsigned char, 6> dst{}, src{};
        std::memcpy(dst.data(), buf.data(), 6);
        std::memcpy(src.data(), buf.data() + 6, 6);
        if ((src[0] & 1U) == 0) mac_port[src] = static_cast<int>(in);
        std::vector<int> outs;
        const auto known = mac_port.find(dst);
        if ((dst[0] & 1U) == 0 && known != mac_port.end()) {
          if (known->second != static_cast<int>(in)) outs.push_back(known->second);
        } else {
          for (std::size_t o = 0; o < ports.size(); ++o) {
            if (o != in) outs.push_back(static_cast<int>(o));
          }
        }
        for (int o : outs) {
          Port& out = ports[static_cast<std::size_t>(o)];
          if (set.isolated.count(static_cast<int>(in)) || set.isolated.count(o)) {
            ++out.cut;
            continue;
          }
          if (set.loss_pct > 0.0 && u01(rng) * 100.0 < set.loss_pct) {
            ++out.lost;
            continue;
          }
          double d_ms = set.delay_ms;
          if (set.jitter_ms > 0.0) d_ms += (2.0 * u01(rng) - 1.0) * set.jitter_ms;
          std::int64_t dep = now + static_cast<std::int64_t>(std::max(0.0, d_ms) * 1e6);
          dep = std::max(dep, out.last_departure_ns);  // in order per egress port
          out.last_departure_ns = dep;
          if (dep <= now && queue.empty()) {
            if (send(out.fd, buf.data(), static_cast<std::size_t>(len), 0) < 0) {
              ++out.send_errors;
            } else {
              ++out.tx;
            }
            continue;
          }
          queue.push({dep, order++, o, std::vector<unsigned char>(buf.begin(), buf.begin() + len)});
          queued_max = std::max<std::uint64_t>(queued_max, queue.size());
        }
      }
    }
  }
  send_due(MonoNs() + 1'000'000'000'000);
  if (!stats.empty()) {
    std::ofstream o(stats);
    o << "{\"settings\": \"" << Describe(set) << "\", \"queued_max\": " << queued_max << ", \"ports\": [";
    for (std::size_t i = 0; i < ports.size(); ++i) {
      const Port& p = ports[i];
      o << (i ? ", " : "") << "{\"name\": \"" << p.name << "\", \"rx\": " << p.rx << ", \"tx\": " << p.tx
        << ", \"lost\": " << p.lost << ", \"cut\": " << p.cut << ", \"send_errors\": " << p.send_errors << "}";
    }
    o << "]}\n";
  }
  for (auto& p : ports) close(p.fd);
  std::fprintf(stderr, "netimpair: stopped\n");
  return 0;
}
