// Helpers for the multi-process agent tests: spawn/stop processes by PID, watch
// announce/health over DDS, check /dev/shm, and measure formation errors from the agents'
// CSV records against the leader's recorded truth. No gtest here: bench/ uses it too.
#pragma once

#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../common/child_process.hpp"
#include "swarm/agent/record.hpp"
#include "swarm/core/formation.hpp"
#include "swarm/core/leader_estimator.hpp"
#include "swarm/core/mission.hpp"
#include "swarm/core/mission_frame.hpp"
#include "swarm/core/trajectory.hpp"
#include "swarm/dds/convert.hpp"
#include "swarm/dds/endpoint.hpp"

namespace swarm::test {

namespace fs = std::filesystem;

inline std::string Bin(const std::string& name) { return std::string(SWARM_BINARY_DIR) + "/agent/" + name; }
inline std::string Src(const std::string& rel) { return std::string(SWARM_SOURCE_DIR) + "/" + rel; }

inline std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// A fresh directory under the build tree for one test's logs and records (kept for
/// inspection after a failure).
inline std::string TestDir(const std::string& name) {
  const fs::path d = fs::path(SWARM_BINARY_DIR) / "test-agent-runs" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d.string();
}

/// A child process, SIGKILLed by the destructor if still running (tests/common/child_process.hpp).
using Proc = testproc::Child;

/// Every /dev/shm path a process maps or holds open.
inline std::set<std::string> ShmFilesOf(int pid) {
  std::set<std::string> out;
  std::ifstream maps("/proc/" + std::to_string(pid) + "/maps");
  std::string line;
  while (std::getline(maps, line)) {
    const auto p = line.find("/dev/shm/");
    if (p != std::string::npos) {
      std::string path = line.substr(p);
      if (const auto d = path.find(" (deleted)"); d != std::string::npos) path.resize(d);
      out.insert(path);
    }
  }
  const std::string fd_dir = "/proc/" + std::to_string(pid) + "/fd";
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(fd_dir, ec)) {
    std::error_code ec2;
    const auto target = fs::read_symlink(e.path(), ec2);
    if (!ec2 && target.string().rfind("/dev/shm/", 0) == 0) out.insert(target.string());
  }
  return out;
}

/// Paths in `files` that still exist and that no running process maps or holds open.
inline std::vector<std::string> LeftoverShm(const std::set<std::string>& files) {
  std::set<std::string> in_use;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/proc", ec)) {
    const std::string name = e.path().filename().string();
    if (name.empty() || name.find_first_not_of("0123456789") != std::string::npos) continue;
    for (const auto& f : ShmFilesOf(std::stoi(name))) in_use.insert(f);
  }
  std::vector<std::string> left;
  for (const auto& f : files) {
    if (fs::exists(f) && in_use.count(f) == 0) left.push_back(f);
  }
  return left;
}

/// Announce/health of every agent on a domain, seen by a participant in the test process.
class Watcher {
 public:
  explicit Watcher(int domain, const std::string& profile = "", dds::ParticipantOptions o = {}) {
    o.domain_id = domain;
    o.name = "test_watcher";
    if (!profile.empty()) o.profile_file = profile;
    p_ = std::make_unique<dds::Participant>(o);
    r_ = std::make_unique<dds::Reader<idl::AgentAnnounce>>(
        *p_, std::string(dds::kAnnounceTopic), dds::kProfileAnnounceReader, dds::AnnounceReaderQos(),
        [this](const idl::AgentAnnounce& a, const eprosima::fastdds::dds::SampleInfo& info) {
          if (!info.valid_data) return;
          auto h = dds::FromIdl(a);
          if (!h) return;
          std::lock_guard<std::mutex> lock(mu_);
          agents_[h->agent_id] = *h;
          cv_.notify_all();
        });
  }
  ~Watcher() {
    r_.reset();
    p_.reset();
  }

  std::map<int, dds::AgentHealth> Agents() {
    std::lock_guard<std::mutex> lock(mu_);
    return agents_;
  }

  /// Polls `pred` on every announce until true or timeout.
  bool WaitFor(const std::function<bool(const std::map<int, dds::AgentHealth>&)>& pred, double timeout_s) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    std::unique_lock<std::mutex> lock(mu_);
    while (!pred(agents_)) {
      if (cv_.wait_until(lock, until) == std::cv_status::timeout && !pred(agents_)) return false;
    }
    return true;
  }

  /// Every id in `ids` announces mission `mission_id` (any mission if 0) at time >= t_s.
  bool WaitMissionTime(const std::vector<int>& ids, double t_s, double timeout_s, std::uint64_t mission_id = 0) {
    return WaitFor(
        [&](const std::map<int, dds::AgentHealth>& a) {
          for (int id : ids) {
            auto it = a.find(id);
            if (it == a.end() || it->second.mission_id == 0 || it->second.mission_time_s < t_s) return false;
            if (mission_id != 0 && it->second.mission_id != mission_id) return false;
          }
          return true;
        },
        timeout_s);
  }

  dds::Participant& participant() { return *p_; }

 private:
  std::unique_ptr<dds::Participant> p_;
  std::unique_ptr<dds::Reader<idl::AgentAnnounce>> r_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::map<int, dds::AgentHealth> agents_;
};

/// A mission file with some top-level keys replaced (e.g. on_leader_loss), written to dir.
inline std::string MissionVariant(const std::string& base_rel, const std::string& dir, const std::string& name,
                                  const std::map<std::string, std::string>& replace_json) {
  auto j = nlohmann::json::parse(ReadText(Src(base_rel)));
  for (const auto& [k, v] : replace_json) j[k] = nlohmann::json::parse(v);
  const std::string path = dir + "/" + name;
  std::ofstream(path) << j.dump(2);
  return path;
}

/// The leader's recorded state at time t, interpolated between the bracketing samples.
inline std::optional<core::LeaderEstimate> LeaderAt(const std::vector<agent::RecordRow>& L, double t) {
  if (L.empty() || t < L.front().s.t_s || t > L.back().s.t_s) return std::nullopt;
  auto it = std::lower_bound(L.begin(), L.end(), t, [](const agent::RecordRow& r, double x) { return r.s.t_s < x; });
  if (it == L.begin()) ++it;
  if (it == L.end()) return std::nullopt;
  const auto& b = it->s;
  const auto& a = std::prev(it)->s;
  if (b.t_s - a.t_s > 0.05) return std::nullopt;  // a gap (the leader was not running)
  return core::Interpolate(core::PointOf(a), core::PointOf(b), t);
}

struct ErrorSample {
  double t_s;
  double error_m;
};

/// The rows of one DDS mission in an agent's record (before it, a late or restarted agent
/// idled); none without a record.
inline std::vector<agent::RecordRow> MissionRows(const std::string& csv, std::uint64_t mission_id) {
  std::vector<agent::RecordRow> out;
  if (!std::filesystem::exists(csv)) return out;
  for (const auto& r : agent::ReadRecord(csv)) {
    if (r.mission_id == mission_id) out.push_back(r);
  }
  return out;
}

/// A follower's true formation error against the leader's recorded state, at every follower
/// sample inside the leader's record. offset/dz: the follower's slot relative to `L`.
inline std::vector<ErrorSample> FormationErrors(const std::vector<agent::RecordRow>& F,
                                                const std::vector<agent::RecordRow>& L, const core::Vec2& offset_m,
                                                double dz_m, double t_from = -1e9, double t_to = 1e9) {
  std::vector<ErrorSample> out;
  for (const auto& r : F) {
    if (r.s.t_s < t_from || r.s.t_s > t_to) continue;
    const auto e = LeaderAt(L, r.s.t_s);
    if (!e) continue;
    const core::SlotKinematics slot = core::SlotKinematicsOf(*e, offset_m, dz_m);
    out.push_back({r.s.t_s, (r.s.p_W - slot.p_W).norm()});
  }
  return out;
}

/// The same in the mission's formation frame (MATH.md §7 "The formation frame"): for the
/// `reference` frame the slot turns with the reference trajectory's yaw, not the leader's.
/// Fixed slots only (a mission without events).
inline std::vector<ErrorSample> FormationErrors(const std::vector<agent::RecordRow>& F,
                                                const std::vector<agent::RecordRow>& L, const core::Mission& m,
                                                const core::SlotSpec& slot, double t_from = -1e9, double t_to = 1e9) {
  const core::Trajectory traj(m.trajectory);
  std::vector<ErrorSample> out;
  for (const auto& r : F) {
    if (r.s.t_s < t_from || r.s.t_s > t_to) continue;
    const auto e = LeaderAt(L, r.s.t_s);
    if (!e) continue;
    const core::FrameYaw frame = core::MissionFrameYaw(m, traj, *e, r.s.t_s);
    const core::SlotKinematics k = core::SlotKinematicsOf(*e, frame, slot.offset_m, slot.dz_m);
    out.push_back({r.s.t_s, (r.s.p_W - k.p_W).norm()});
  }
  return out;
}

inline double Rms(const std::vector<ErrorSample>& e) {
  if (e.empty()) return NAN;
  double s = 0;
  for (const auto& x : e) s += x.error_m * x.error_m;
  return std::sqrt(s / static_cast<double>(e.size()));
}

inline double MaxOf(const std::vector<ErrorSample>& e) {
  double m = 0;
  for (const auto& x : e) m = std::max(m, x.error_m);
  return m;
}

inline nlohmann::json ReadJson(const std::string& path) { return nlohmann::json::parse(ReadText(path)); }

/// A set of agent processes on one domain; stops them all (SIGTERM, then SIGKILL) on exit.
class Swarm {
 public:
  Swarm(int domain, std::string dir) : domain_(domain), dir_(std::move(dir)) {}
  ~Swarm() { StopAll(1.0); }

  Proc& StartAgent(int id, const std::vector<std::string>& extra = {}) {
    agents_[id] = std::make_unique<Proc>(AgentArgv({"--id", std::to_string(id)}, Record(id), Stats(id), extra),
                                         dir_ + "/agent" + std::to_string(id) + ".log");
    return *agents_[id];
  }

  /// One swarm_agent process hosting `ids` (--ids), logging to host<first id>.log; its agents'
  /// records and stats are where Record(id) and Stats(id) say.
  Proc& StartHost(const std::vector<int>& ids, const std::vector<std::string>& extra = {}) {
    std::string list;
    for (int id : ids) list += (list.empty() ? "" : ",") + std::to_string(id);
    const std::string pattern = dir_ + "/agent{id}";
    auto p = std::make_unique<Proc>(AgentArgv({"--ids", list}, pattern + ".csv", pattern + ".json", extra),
                                    dir_ + "/host" + std::to_string(ids.front()) + ".log");
    // Known by its first agent's id (agent(), exit_codes()).
    agents_[ids.front()] = std::move(p);
    return *agents_[ids.front()];
  }

  Proc& StartCtl(const std::string& name, const std::vector<std::string>& args) {
    std::vector<std::string> argv = {Bin("swarm_ctl")};
    argv.insert(argv.end(), args.begin(), args.end());
    argv.push_back("--domain");
    argv.push_back(std::to_string(domain_));
    ctls_.push_back(std::make_unique<Proc>(argv, dir_ + "/" + name + ".log"));
    return *ctls_.back();
  }

  /// Publishes a mission with swarm_ctl (serving it until StopAll) under a fresh mission id,
  /// so that announces of earlier runs can never satisfy a wait.
  std::uint64_t StartMission(const std::string& file, double start_in_s, std::vector<std::string> extra = {}) {
    mission_id_ = static_cast<std::uint64_t>(std::chrono::system_clock::now().time_since_epoch().count()) | 1U;
    std::vector<std::string> args = {
        "mission", file, "--start-in", std::to_string(start_in_s), "--mission-id", std::to_string(mission_id_)};
    args.insert(args.end(), extra.begin(), extra.end());
    StartCtl("ctl_mission_" + std::to_string(ctls_.size()), args);
    return mission_id_;
  }
  [[nodiscard]] std::uint64_t mission_id() const { return mission_id_; }

  Proc& agent(int id) { return *agents_.at(id); }
  [[nodiscard]] std::string Record(int id) const { return dir_ + "/agent" + std::to_string(id) + ".csv"; }
  [[nodiscard]] std::string Stats(int id) const { return dir_ + "/agent" + std::to_string(id) + ".json"; }
  [[nodiscard]] const std::string& dir() const { return dir_; }
  [[nodiscard]] int domain() const { return domain_; }

  /// /dev/shm files of every running agent (call before stopping them).
  std::set<std::string> ShmFiles() {
    std::set<std::string> all;
    for (auto& [id, p] : agents_) {
      if (p->Running()) {
        for (const auto& f : ShmFilesOf(p->pid())) all.insert(f);
      }
    }
    return all;
  }

  /// SIGTERM to everyone, then waits; returns the longest time to exit [s] (or a negative
  /// value if someone had to be killed). Exit codes land in exit_codes().
  double StopAll(double timeout_s) {
    const auto t0 = std::chrono::steady_clock::now();
    for (auto& p : ctls_) p->Signal(SIGTERM);
    for (auto& [id, p] : agents_) p->Signal(SIGTERM);
    double worst = 0.0;
    for (auto& [id, p] : agents_) {
      const int rc = p->Wait(timeout_s);
      const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (rc < 0) {
        p->Signal(SIGKILL);
        p->Wait(5.0);
        worst = -1.0;
      } else if (worst >= 0.0) {
        worst = std::max(worst, dt);
      }
      if (!exit_codes_.count(id)) exit_codes_[id] = rc;
    }
    for (auto& p : ctls_) {
      if (p->Wait(timeout_s) < 0) {
        p->Signal(SIGKILL);
        p->Wait(5.0);
      }
    }
    return worst;
  }

  [[nodiscard]] const std::map<int, int>& exit_codes() const { return exit_codes_; }

 private:
  std::vector<std::string> AgentArgv(const std::vector<std::string>& who, const std::string& record,
                                     const std::string& stats, const std::vector<std::string>& extra) const {
    std::vector<std::string> argv = {Bin("swarm_agent")};
    argv.insert(argv.end(), who.begin(), who.end());
    for (const std::string& a : {std::string("--domain"), std::to_string(domain_), std::string("--record"), record,
                                 std::string("--stats"), stats}) {
      argv.push_back(a);
    }
    // Defaults the caller may override (CLI11 rejects a repeated option).
    const std::vector<std::pair<std::string, std::string>> defaults = {{"--announce-period-s", "0.2"},
                                                                       {"--rt-priority", "10"}};
    for (const auto& [flag, value] : defaults) {
      if (std::find(extra.begin(), extra.end(), flag) == extra.end()) {
        argv.push_back(flag);
        argv.push_back(value);
      }
    }
    argv.insert(argv.end(), extra.begin(), extra.end());
    return argv;
  }

  int domain_;
  std::string dir_;
  std::map<int, std::unique_ptr<Proc>> agents_;  ///< by agent id (a host: its first id)
  std::vector<std::unique_ptr<Proc>> ctls_;
  std::map<int, int> exit_codes_;
  std::uint64_t mission_id_ = 0;
};

/// Starts every agent of the mission in `file`, waits (30 s) until all announce, publishes the
/// mission to start in 1 s and waits (40 s) until every agent flies it past mission time
/// `t_s`. Returns the mission id, or 0 if a wait timed out.
inline std::uint64_t FlyMission(Swarm& swarm, Watcher& watch, const std::string& file, double t_s) {
  const core::Mission m = core::ParseMissionText(ReadText(file));
  const std::vector<int> ids = m.AgentIds();
  for (int id : ids) swarm.StartAgent(id);
  const std::size_t n = ids.size();
  if (!watch.WaitFor([n](const auto& a) { return a.size() >= n; }, 30)) return 0;
  const auto mid = swarm.StartMission(file, 1);
  return watch.WaitMissionTime(ids, t_s, 40, mid) ? mid : 0;
}

/// Removes shared-memory segments left by killed Fast DDS processes (only unused ones).
inline void CleanZombieShm(const std::string& log) {
  Proc p({"/usr/bin/fastdds", "shm", "clean"}, log);
  if (p.Wait(30.0) < 0) p.Signal(SIGKILL);
}

}  // namespace swarm::test
