#include "swarm/dds/agent_runner.hpp"

#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <stdexcept>
#include <thread>
#include <vector>

#include "swarm/core/agent_core.hpp"
#include "swarm/dds/clock.hpp"
#include "swarm/dds/convert.hpp"
#include "swarm/dds/health_json.hpp"
#include "swarm/dds/record.hpp"

#ifndef SWARM_VERSION
#define SWARM_VERSION "0.0.0"
#endif

namespace swarm::dds {

namespace {

using core::AgentRole;
using core::AgentSample;
using core::AgentStatus;

/// Sleeps until the absolute monotonic time, or until `stop` (signals interrupt the sleep).
void SleepUntil(std::int64_t mono_ns, const std::atomic<bool>& stop) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(mono_ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(mono_ns % 1'000'000'000);
  while (!stop.load(std::memory_order_relaxed) &&
         clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

double CpuSeconds() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  auto s = [](const timeval& tv) { return static_cast<double>(tv.tv_sec) + static_cast<double>(tv.tv_usec) * 1e-6; };
  return s(ru.ru_utime) + s(ru.ru_stime);
}

std::string HostName() {
  char buf[256] = {};
  if (gethostname(buf, sizeof buf - 1) != 0) return "?";
  return buf;
}

/// Log at most once per period per limiter (STYLE.md: logging rate-limited in the loop).
class RateLimit {
 public:
  explicit RateLimit(double period_s) : period_ns_(static_cast<std::int64_t>(period_s * 1e9)) {}
  bool operator()() {
    const std::int64_t now = MonoNs();
    if (now - last_ns_ < period_ns_) {
      ++suppressed_;
      return false;
    }
    last_ns_ = now;
    suppressed_ = 0;
    return true;
  }
  [[nodiscard]] std::uint64_t suppressed() const { return suppressed_; }

 private:
  std::int64_t period_ns_;
  std::int64_t last_ns_ = std::numeric_limits<std::int64_t>::min() / 2;
  std::uint64_t suppressed_ = 0;
};

/// What an agent's announce tells a peer's leader supervision.
struct Announced {
  std::int64_t mono_ns = 0;  ///< when it was received
  std::uint64_t mission_id = 0;
  bool leads = false;  ///< role leader, status flying
};

struct LeaderMsg {
  AgentSample s{};
  std::uint64_t mission_id = 0;
  std::int64_t stamp_ns = 0;
};

constexpr std::size_t kMaxPendingLeaderSamples = 64;

}  // namespace

void Validate(const AgentOptions& o) {
  auto bad = [](const std::string& m) { throw std::invalid_argument(m); };
  if (o.agent_id < 0 || o.agent_id >= core::kMaxAgents * 256) bad("--id must be in [0, 65535]");
  if (!std::isfinite(o.rate_hz) || o.rate_hz < 1.0 || o.rate_hz > 1000.0) bad("--rate-hz must be in [1, 1000]");
  if (o.deadline_periods < 1 || o.deadline_periods > 100) bad("--deadline-periods must be in [1, 100]");
  if (o.lease_periods < 1 || o.lease_periods > 100) bad("--lease-periods must be in [1, 100]");
  if (!o.start_m.allFinite()) bad("--start-m must be finite");
  if (o.dds.domain_id < 0 || o.dds.domain_id > 232) bad("--domain must be in [0, 232]");
}

struct AgentRunner::Impl {
  explicit Impl(const AgentOptions& o);
  ~Impl();

  int Run(const std::atomic<bool>& stop);
  int RunRealtime(const std::atomic<bool>& stop);
  int RunLockstep(const std::atomic<bool>& stop);

  // Inbox handling (control thread).
  void Drain();
  void ApplyMission(const idl::MissionSpec& spec);
  void ApplyCommand(const CommandMessage& c);
  void UpdateLeaderReader();
  void IoLoop();
  void CreateLeaderReader(int agent_id);  // io thread
  void ReportLeaderLoss();
  [[nodiscard]] double MissionTime(std::int64_t mono_ns) const {
    return static_cast<double>(mono_ns - mono0_ns_) * 1e-9;
  }
  [[nodiscard]] std::uint64_t DeadlineMisses() const {
    return deadline_misses_before_ + core_->leader_stale_episodes();
  }
  // Real-time stepping.
  void StepTo(double t_target_s);
  const AgentSample* NextLeaderSample(double t_s, double t_target_s);
  void Publish(const AgentSample& s);
  void WaitForLeaderCatchUp(double t_target_s);
  bool FrameDueLocked() const;  // in_.mu held
  void Announce();
  AgentHealth Health() const;
  void WriteStats();
  core::AgentConfig ConfigFor(const core::Mission* m) const;

  AgentOptions opt_;
  StateTiming timing_;
  std::int64_t period_ns_;
  std::int64_t boot_mono_ns_;
  std::int64_t boot_real_ns_;
  double boot_cpu_s_;

  // ---- inbox: written by DDS listener threads, read by the control thread ----
  /// Something a DDS thread saw, logged by the control thread.
  struct Event {
    spdlog::level::level_enum level;
    std::string text;
  };
  static Event Info(std::string t) { return {spdlog::level::info, std::move(t)}; }
  static Event Warn(std::string t) { return {spdlog::level::warn, std::move(t)}; }
  struct Inbox {
    std::mutex mu;
    std::condition_variable cv;
    std::optional<idl::MissionSpec> mission;
    std::deque<CommandMessage> commands;
    std::deque<LeaderMsg> leader;
    std::map<std::uint64_t, LeaderMsg> lockstep_samples;  // by seq (lockstep mode)
    std::optional<idl::ClockFrame> clock;
    std::uint64_t leader_received = 0;
    std::uint64_t leader_malformed = 0;
    std::uint64_t leader_overflow = 0;
    std::uint32_t dds_deadline_missed = 0;
    std::vector<int> lost_agents;
    std::map<eprosima::fastrtps::rtps::InstanceHandle_t, int> announce_ids;
    /// Other agents' newest announce (replayed to the core of a new mission) and the announces
    /// received since the last Drain (forwarded to core: AgentCore::OnAgentAnnounced).
    std::map<int, Announced> announced;
    std::vector<std::pair<int, Announced>> announces;
    std::uint32_t qos_incompatible = 0;
    std::vector<Event> events;  ///< logged by the loop thread
    std::vector<std::int64_t> latency_ns;
  } in_;
  std::atomic<int> current_leader_{-1};  // the leader whose samples the listeners keep
  /// Liveliness of the leader's state topic: the count of leader samples received when the
  /// last writer lost liveliness, or kNoLivelinessLoss. A sample received after that event
  /// proves life again (the "regained" event can lag behind the data).
  static constexpr std::uint64_t kNoLivelinessLoss = ~std::uint64_t{0};
  std::atomic<std::uint64_t> liveliness_lost_at_{kNoLivelinessLoss};
  std::atomic<std::int64_t> liveliness_lost_mono_{0};  ///< when it was lost
  std::atomic<std::uint64_t> leader_received_total_{0};

  // ---- control-thread state ----
  std::optional<core::AgentCore> core_;
  std::optional<MissionMessage> mission_;
  std::uint64_t mission_id_ = 0;
  std::int64_t mono0_ns_ = 0;          ///< monotonic time of mission time 0 (idle: boot)
  std::int64_t phase_ns_ = 0;          ///< wake offset (followers wake half a period after the leader)
  std::uint32_t losses_reported_ = 0;  ///< core's committed leader losses already reported
  int yield_reported_ = -1;            ///< core's yielded_to() already reported
  std::deque<LeaderMsg> pending_;      // leader samples not offered yet, arrival order
  std::set<std::pair<std::uint64_t, int>> reported_lost_;  // (mission, agent) marked lost
  LeaderMsg offer_{};
  bool announce_now_ = true;
  bool ready_ = false;
  std::uint64_t frame_ = 0;  // next lockstep frame
  std::int64_t last_announce_ns_ = 0;
  std::optional<SampleRecorder> recorder_;
  idl::AgentState out_state_{};

  // Health.
  std::uint64_t steps_ = 0, wakes_ = 0, overruns_ = 0;
  std::uint64_t deadline_misses_before_ = 0;  ///< holds of earlier missions (core counts this one's)
  std::uint64_t leader_received_ = 0, leader_malformed_ = 0, leader_other_mission_ = 0;
  std::uint32_t dds_deadline_missed_ = 0;
  std::uint32_t leader_losses_ = 0, missions_rejected_ = 0, qos_incompatible_ = 0;
  std::string leader_loss_cause_, last_error_;
  nlohmann::json loss_events_ = nlohmann::json::array();
  std::uint64_t verdicts_total_[6] = {};  // of earlier missions (core resets its counts)
  std::atomic<bool> count_dds_deadline_{false};
  RateLimit log_other_mission_{5.0}, log_late_{5.0}, log_write_fail_{5.0}, log_slow_{5.0}, log_waiting_{5.0};
  std::int64_t write_ns_ = 0;     ///< time spent in the state write this wake
  std::int64_t work_max_ns_ = 0;  ///< longest loop iteration (wake to sleep)
  std::int64_t work_sum_ns_ = 0, write_sum_ns_ = 0;

  // ---- DDS (declared last: destroyed first, participant after its endpoints) ----
  std::unique_ptr<Participant> participant_;
  std::unique_ptr<Writer<idl::AgentState>> state_writer_;
  std::unique_ptr<Writer<idl::AgentAnnounce>> announce_writer_;
  std::unique_ptr<Writer<idl::ClockAck>> ack_writer_;
  std::unique_ptr<Reader<idl::MissionSpec>> mission_reader_;
  std::unique_ptr<Reader<idl::AgentAnnounce>> announce_reader_;
  std::unique_ptr<Reader<idl::Command>> command_reader_;
  std::unique_ptr<Reader<idl::ClockFrame>> clock_reader_;
  /// Leader state readers by agent id. Kept until shutdown (a promotion adds one) so that no
  /// listener is deleted while it may run; listeners drop samples of a non-current leader.
  std::map<int, std::unique_ptr<Reader<idl::AgentState>>> leader_readers_;  // io thread only

  // ---- the io thread: creates leader readers (may block, see UpdateLeaderReader) ----
  std::mutex io_mu_;
  std::condition_variable io_cv_;
  std::optional<int> io_want_;
  bool io_stop_ = false;
  std::atomic<int> reader_for_{-1};  ///< the leader id whose reader exists (lockstep readiness)
  std::thread io_thread_;
};

AgentRunner::Impl::Impl(const AgentOptions& o)
    : opt_(o),
      period_ns_(static_cast<std::int64_t>(std::llround(1e9 / o.rate_hz))),
      boot_mono_ns_(MonoNs()),
      boot_real_ns_(RealNs()),
      boot_cpu_s_(CpuSeconds()) {
  Validate(o);
  timing_.publish_period_s = static_cast<double>(period_ns_) * 1e-9;
  timing_.deadline_periods = o.deadline_periods;
  timing_.lease_periods = o.lease_periods;
  mono0_ns_ = boot_mono_ns_;
  in_.latency_ns.reserve(1 << 16);
  core_.emplace(o.agent_id, o.start_m, ConfigFor(nullptr));
  if (!o.record_path.empty()) recorder_.emplace(o.record_path);

  ParticipantOptions po = o.dds;
  po.name = "swarm_agent_" + std::to_string(o.agent_id);
  participant_ = std::make_unique<Participant>(po);
  const bool lockstep = o.mode == Mode::kLockstep;

  auto incompatible = [this](const char* what) {
    return [this, what](std::string_view policy) {
      std::lock_guard<std::mutex> lock(in_.mu);
      ++in_.qos_incompatible;
      in_.events.push_back(Warn(std::string("incompatible QoS on ") + what + ": policy " + std::string(policy)));
    };
  };
  EndpointEvents wev;
  wev.on_incompatible_qos = incompatible("own state writer");
  state_writer_ = std::make_unique<Writer<idl::AgentState>>(
      *participant_, StateTopic(o.agent_id), lockstep ? kProfileStateWriterLockstep : kProfileStateWriter,
      StateWriterQos(o.mode, timing_), wev);
  EndpointEvents aev;
  aev.on_incompatible_qos = incompatible("announce writer");
  announce_writer_ = std::make_unique<Writer<idl::AgentAnnounce>>(*participant_, std::string(kAnnounceTopic),
                                                                  kProfileAnnounceWriter, AnnounceWriterQos(), aev);

  EndpointEvents mev;
  mev.on_incompatible_qos = incompatible("mission reader");
  // Logged: a late joiner that never gets the mission is told apart from one whose mission
  // reader never matched a writer (docs/reliability.md "Limits of these tests").
  mev.on_writer_matched = [this](const eprosima::fastrtps::rtps::GUID_t& w, bool matched) {
    std::lock_guard<std::mutex> lock(in_.mu);
    in_.events.push_back(Info(std::string(matched ? "mission reader matched the writer of participant "
                                                  : "mission reader lost the writer of participant ") +
                              PrefixText(w.guidPrefix)));
  };
  mission_reader_ = std::make_unique<Reader<idl::MissionSpec>>(
      *participant_, std::string(kMissionTopic), kProfileMissionReader, MissionReaderQos(),
      [this](const idl::MissionSpec& m, const eprosima::fastdds::dds::SampleInfo& info) {
        if (!info.valid_data) return;
        std::lock_guard<std::mutex> lock(in_.mu);
        in_.mission = m;
        in_.cv.notify_all();
      },
      mev);
  EndpointEvents cev;
  cev.on_incompatible_qos = incompatible("command reader");
  command_reader_ = std::make_unique<Reader<idl::Command>>(
      *participant_, std::string(kCommandTopic), kProfileCommandReader, CommandReaderQos(),
      [this](const idl::Command& c, const eprosima::fastdds::dds::SampleInfo& info) {
        if (!info.valid_data) return;
        std::lock_guard<std::mutex> lock(in_.mu);
        if (auto m = FromIdl(c)) {
          in_.commands.push_back(*m);
        } else {
          in_.events.push_back(Warn("ignored a command with an unknown kind"));
        }
        in_.cv.notify_all();
      },
      cev);
  // Every agent reads the roster (swarm/announce). Besides knowing who is there, this makes
  // the first contact between two participants happen on the asynchronous announce writer:
  // Fast DDS's shared-memory transport health-checks a port on first use, which can block
  // the sending thread for up to a third of a second, and the state writer must not be it.
  EndpointEvents nev;
  nev.on_incompatible_qos = incompatible("announce reader");
  announce_reader_ = std::make_unique<Reader<idl::AgentAnnounce>>(
      *participant_, std::string(kAnnounceTopic), kProfileAnnounceReader, AnnounceReaderQos(),
      [this](const idl::AgentAnnounce& a, const eprosima::fastdds::dds::SampleInfo& info) {
        std::lock_guard<std::mutex> lock(in_.mu);
        if (info.valid_data) {
          in_.announce_ids[info.instance_handle] = a.agent_id();
          if (a.agent_id() != opt_.agent_id) {
            const Announced n{MonoNs(), a.mission_id(),
                              a.role() == idl::ROLE_LEADER && a.status() == idl::STATUS_FLYING};
            in_.announced[a.agent_id()] = n;
            in_.announces.emplace_back(a.agent_id(), n);
          }
        } else if (info.instance_state != eprosima::fastdds::dds::ALIVE_INSTANCE_STATE) {
          // The agent's writer is gone (its participant left or its lease expired).
          auto it = in_.announce_ids.find(info.instance_handle);
          if (it != in_.announce_ids.end() && it->second != opt_.agent_id) {
            in_.lost_agents.push_back(it->second);
            in_.announced.erase(it->second);
          }
        }
      },
      nev);
  // Other agents leaving (participant removed, or its lease expired) are marked lost, so that
  // a promotion skips them.
  participant_->OnParticipantChange([this](const std::string& name, bool alive) {
    constexpr std::string_view kPrefix = "swarm_agent_";
    if (alive || name.rfind(kPrefix, 0) != 0) return;
    const int id = std::atoi(name.c_str() + kPrefix.size());
    if (id == opt_.agent_id) return;
    std::lock_guard<std::mutex> lock(in_.mu);
    in_.lost_agents.push_back(id);
  });
  if (lockstep) {
    EndpointEvents kev;
    kev.on_incompatible_qos = incompatible("clock reader");
    clock_reader_ = std::make_unique<Reader<idl::ClockFrame>>(
        *participant_, std::string(kClockTopic), kProfileClockReader, ClockReaderQos(),
        [this](const idl::ClockFrame& f, const eprosima::fastdds::dds::SampleInfo& info) {
          if (!info.valid_data) return;
          std::lock_guard<std::mutex> lock(in_.mu);
          in_.clock = f;
          in_.cv.notify_all();
        },
        kev);
    EndpointEvents xev;
    xev.on_incompatible_qos = incompatible("clock ack writer");
    ack_writer_ = std::make_unique<Writer<idl::ClockAck>>(*participant_, std::string(kClockAckTopic),
                                                          kProfileClockAckWriter, ClockAckWriterQos(), xev);
  }
  io_thread_ = std::thread([this] { IoLoop(); });
  spdlog::info("agent {} up: participant {}{}, domain {}, {} mode, {:.0f} Hz, deadline {:.0f} ms, lease {:.0f} ms{}{}",
               o.agent_id, PrefixText(participant_->raw()->guid().guidPrefix), ParticipantIdText(*participant_),
               o.dds.domain_id, ToString(o.mode), o.rate_hz, timing_.deadline_s() * 1e3, timing_.lease_s() * 1e3,
               o.dds.profile_file.empty() ? "" : ", profile " + o.dds.profile_file,
               o.dds.discovery_server.empty() ? "" : ", discovery server " + o.dds.discovery_server);
}

AgentRunner::Impl::~Impl() {
  {
    std::lock_guard<std::mutex> lock(io_mu_);
    io_stop_ = true;
    io_cv_.notify_all();
  }
  if (io_thread_.joinable()) io_thread_.join();
  // Endpoints first, then the participant (member order does the same; explicit for clarity).
  leader_readers_.clear();
  announce_reader_.reset();
  clock_reader_.reset();
  command_reader_.reset();
  mission_reader_.reset();
  ack_writer_.reset();
  announce_writer_.reset();
  state_writer_.reset();
  participant_.reset();
}

core::AgentConfig AgentRunner::Impl::ConfigFor(const core::Mission* /*m*/) const {
  core::AgentConfig cfg;  // lockstep: exactly the in-process sim's defaults
  if (opt_.mode == Mode::kRealtime) {
    // core's LeaderSupervisor owns the rule (docs/agents.md "Leader loss"); it gets the state
    // topic's deadline and lease (the QoS the readers request) and this runner's signals.
    cfg.supervision.deadline_s = timing_.deadline_s();
    cfg.supervision.lease_s = timing_.lease_s();
    cfg.supervision.first_sample_grace_s = opt_.first_sample_grace_s;
    cfg.supervision.publish_period_s = timing_.publish_period_s;
  }
  return cfg;
}

void AgentRunner::Impl::UpdateLeaderReader() {
  const int want = (core_ && core_->has_mission() && core_->role() == AgentRole::kFollower) ? core_->leader_id() : -1;
  if (want == current_leader_.load()) return;
  {
    std::lock_guard<std::mutex> lock(in_.mu);
    current_leader_.store(want);
    liveliness_lost_at_.store(kNoLivelinessLoss);
    in_.leader.clear();
    in_.lockstep_samples.clear();
  }
  pending_.clear();
  if (want < 0) return;
  // Creating a reader sends discovery data to every participant, and Fast DDS's shared-memory
  // transport can block for up to a second on the port of one that was just killed (its
  // health check). So readers are created off the control thread; meanwhile the follower
  // holds its position (core: no leader sample yet).
  std::lock_guard<std::mutex> lock(io_mu_);
  io_want_ = want;
  io_cv_.notify_all();
}

void AgentRunner::Impl::IoLoop() {
  for (;;) {
    int want = -1;
    {
      std::unique_lock<std::mutex> lock(io_mu_);
      io_cv_.wait(lock, [this] { return io_stop_ || io_want_.has_value(); });
      if (io_stop_) return;
      want = *io_want_;
      io_want_.reset();
    }
    if (leader_readers_.count(want) == 0) {
      try {
        CreateLeaderReader(want);
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(in_.mu);
        in_.events.push_back(Warn(std::string("cannot subscribe to the leader: ") + e.what()));
        continue;
      }
    }
    reader_for_.store(want);
  }
}

void AgentRunner::Impl::CreateLeaderReader(int want) {
  EndpointEvents ev;
  ev.on_incompatible_qos = [this, want](std::string_view policy) {
    std::lock_guard<std::mutex> lock(in_.mu);
    ++in_.qos_incompatible;
    in_.events.push_back(Warn("incompatible QoS with the state writer of agent " + std::to_string(want) + ": policy " +
                              std::string(policy)));
  };
  ev.on_deadline_missed = [this, want](std::uint32_t) {
    if (current_leader_.load() != want || !count_dds_deadline_.load()) return;
    std::lock_guard<std::mutex> lock(in_.mu);
    ++in_.dds_deadline_missed;
  };
  ev.on_liveliness_changed = [this, want](int alive, int /*not_alive*/) {
    if (current_leader_.load() != want) return;
    if (alive == 0) liveliness_lost_mono_.store(MonoNs());
    liveliness_lost_at_.store(alive == 0 ? leader_received_total_.load() : kNoLivelinessLoss);
  };
  const bool lockstep = opt_.mode == Mode::kLockstep;
  const std::int64_t t0 = MonoNs();
  leader_readers_[want] = std::make_unique<Reader<idl::AgentState>>(
      *participant_, StateTopic(want), lockstep ? kProfileStateReaderLockstep : kProfileStateReader,
      StateReaderQos(opt_.mode, timing_),
      [this, want, lockstep](const idl::AgentState& st, const eprosima::fastdds::dds::SampleInfo& info) {
        if (!info.valid_data || current_leader_.load() != want) return;
        const std::int64_t recv = RealNs();
        leader_received_total_.fetch_add(1);
        std::lock_guard<std::mutex> lock(in_.mu);
        ++in_.leader_received;
        auto s = FromIdl(st);
        if (!s) {
          ++in_.leader_malformed;
          return;
        }
        if (st.stamp_ns() > 0 && in_.latency_ns.size() < in_.latency_ns.capacity()) {
          in_.latency_ns.push_back(recv - st.stamp_ns());
        }
        LeaderMsg m{*s, st.mission_id(), st.stamp_ns()};
        if (lockstep) {
          in_.lockstep_samples[s->seq] = m;
        } else {
          if (in_.leader.size() >= kMaxPendingLeaderSamples) {
            in_.leader.pop_front();
            ++in_.leader_overflow;
          }
          in_.leader.push_back(m);
        }
        in_.cv.notify_all();
      },
      ev);
  const std::int64_t ms = (MonoNs() - t0) / 1'000'000;
  std::lock_guard<std::mutex> lock(in_.mu);
  in_.events.push_back(Info("following agent " + std::to_string(want) + " on " + StateTopic(want) +
                            (ms > 5 ? " (creating the reader took " + std::to_string(ms) + " ms)" : "")));
  in_.cv.notify_all();
}

void AgentRunner::Impl::Drain() {
  std::optional<idl::MissionSpec> mission;
  std::deque<CommandMessage> commands;
  std::vector<int> lost;
  std::vector<Event> events;
  std::vector<std::pair<int, Announced>> announces;
  {
    std::lock_guard<std::mutex> lock(in_.mu);
    announces.swap(in_.announces);
    mission.swap(in_.mission);
    commands.swap(in_.commands);
    lost.swap(in_.lost_agents);
    events.swap(in_.events);
    leader_received_ = in_.leader_received;
    leader_malformed_ = in_.leader_malformed;
    dds_deadline_missed_ = in_.dds_deadline_missed;
    qos_incompatible_ = in_.qos_incompatible;
    while (!in_.leader.empty()) {
      LeaderMsg& m = in_.leader.front();
      if (m.mission_id == mission_id_ && mission_id_ != 0) {
        if (pending_.size() >= kMaxPendingLeaderSamples) pending_.pop_front();
        pending_.push_back(m);
        // Received: proves the leader alive, also before core's step reaches its time.
        if (opt_.mode == Mode::kRealtime)
          core_->OnLeaderSampleReceived(current_leader_.load(), m.s.t_s, MissionTime(MonoNs()));
      } else {
        ++leader_other_mission_;
      }
      in_.leader.pop_front();
    }
  }
  for (const Event& e : events) spdlog::log(e.level, "agent {}: {}", opt_.agent_id, e.text);
  if (mission) ApplyMission(*mission);
  for (const CommandMessage& c : commands) ApplyCommand(c);
  for (int id : lost) {
    if (core_ && core_->has_mission() && reported_lost_.insert({mission_id_, id}).second) {
      spdlog::warn("agent {}: agent {} left (its participant is gone)", opt_.agent_id, id);
      core_->MarkAgentLost(id);
    }
  }
  // The transport's signals for core's leader supervision (docs/agents.md "Leader loss").
  for (const auto& [id, a] : announces) core_->OnAgentAnnounced(id, a.mission_id, a.leads, MissionTime(a.mono_ns));
  if (opt_.mode == Mode::kRealtime && current_leader_.load() >= 0) {
    // Liveliness of the leader's state topic, lost with no sample received since.
    const std::uint64_t lost_at = liveliness_lost_at_.load();
    if (lost_at == kNoLivelinessLoss) {
      core_->OnLeaderLivelinessRegained(current_leader_.load());
    } else if (lost_at == leader_received_total_.load()) {
      core_->OnLeaderLivelinessLost(current_leader_.load(), MissionTime(liveliness_lost_mono_.load()));
    }
  }
  if (core_->yielded_to() >= 0 && core_->yielded_to() != yield_reported_) {
    yield_reported_ = core_->yielded_to();
    spdlog::warn("agent {}: agent {} already leads mission {} (promoted while this agent was gone): hovering",
                 opt_.agent_id, yield_reported_, mission_id_);
    announce_now_ = true;
  }
}

void AgentRunner::Impl::ApplyMission(const idl::MissionSpec& spec) {
  if (spec.mission_id() == mission_id_ && mission_id_ != 0) return;
  MissionMessage m;
  try {
    m = FromIdl(spec);
  } catch (const core::MissionError& e) {
    ++missions_rejected_;
    last_error_ = e.what();
    announce_now_ = true;
    spdlog::error("agent {}: rejected mission {} (path '{}', rule {}): {}; keeping the current one", opt_.agent_id,
                  spec.mission_id(), e.path(), e.rule(), e.what());
    return;
  }
  const auto ids = m.mission.AgentIds();
  if (std::find(ids.begin(), ids.end(), opt_.agent_id) == ids.end()) {
    spdlog::info("agent {}: not in mission '{}' ({}); idle", opt_.agent_id, m.mission.name, m.mission_id);
    if (core_->has_mission()) core_->ClearMission();
    mission_.reset();
    mission_id_ = 0;
    announce_now_ = true;
    UpdateLeaderReader();
    return;
  }
  for (std::size_t i = 0; i < 6; ++i) verdicts_total_[i] += core_->verdict_counts()[i];
  deadline_misses_before_ += core_->leader_stale_episodes();
  const std::int64_t now_mono = MonoNs();
  mono0_ns_ = now_mono + (m.start_time_ns - RealNs());
  const double t_now = MissionTime(now_mono);
  core_.emplace(opt_.agent_id, m.mission.StartOf(opt_.agent_id), ConfigFor(&m.mission));
  // A real-time agent joins at the mission time it is now: a late joiner awaits its leader
  // from then, and a late leader yields to one promoted meanwhile (core's LeaderSupervisor).
  core_->SetMission(m.mission, /*place_at_start=*/true,
                    {m.mission_id, opt_.mode == Mode::kRealtime ? std::max(0.0, t_now) : 0.0});
  losses_reported_ = 0;
  yield_reported_ = -1;
  {
    std::lock_guard<std::mutex> lock(in_.mu);
    for (const auto& [id, a] : in_.announced)
      core_->OnAgentAnnounced(id, a.mission_id, a.leads, MissionTime(a.mono_ns));
  }
  mission_id_ = m.mission_id;
  phase_ns_ = core_->role() == AgentRole::kFollower ? period_ns_ / 2 : 0;
  frame_ = 0;
  ready_ = false;
  mission_ = std::move(m);
  announce_now_ = true;
  spdlog::info("agent {}: mission '{}' ({}) as {}{}, start {}", opt_.agent_id, mission_->mission.name, mission_id_,
               core::ToString(core_->role()),
               core_->role() == AgentRole::kFollower ? " of agent " + std::to_string(core_->leader_id()) : "",
               opt_.mode == Mode::kLockstep ? std::string("on the lockstep clock")
                                            : (t_now < 0 ? "in " : "") + std::to_string(std::abs(t_now)) +
                                                  (t_now < 0 ? " s" : " s ago (late join)"));
  current_leader_.store(-2);  // force a reader update (and clear queued samples)
  UpdateLeaderReader();
}

void AgentRunner::Impl::ApplyCommand(const CommandMessage& c) {
  if (c.kind == CommandKind::kPromote) {
    if (!core_->has_mission()) return;
    spdlog::warn("agent {}: command promote: agent {} leads", opt_.agent_id, c.target_id);
    core_->PromoteLeader(c.target_id);
    UpdateLeaderReader();
    announce_now_ = true;
    return;
  }
  if (c.target_id != -1 && c.target_id != opt_.agent_id) return;
  spdlog::warn("agent {}: command {}", opt_.agent_id, ToString(c.kind));
  if (c.kind == CommandKind::kLand) {
    core_->CommandLand();
  } else {
    core_->CommandHover();  // abort and hover: hold where it is
  }
  announce_now_ = true;
}

void AgentRunner::Impl::ReportLeaderLoss() {
  // core's LeaderSupervisor committed a loss at this step (and applied the policy).
  losses_reported_ = core_->leader_losses();
  const core::LeaderLossEvent& e = core_->leader_loss();
  const std::string cause(core::ToString(e.cause));
  ++leader_losses_;
  leader_loss_cause_ = cause;
  nlohmann::json ev = {{"t_s", e.t_s},
                       {"hold_t_s", e.hold_t_s},
                       {"cause", cause},
                       {"lost_leader", e.lost_leader},
                       {"last_leader_sample_t_s", e.last_sample_t_s},
                       {"status", core::ToString(core_->status())},
                       {"new_leader", core_->role() == AgentRole::kLeader ? opt_.agent_id : core_->leader_id()}};
  loss_events_.push_back(ev);
  spdlog::warn("agent {}: leader {} lost ({}) at t={:.3f} s, last sample t={:.3f} s: now {} {}", opt_.agent_id,
               e.lost_leader, cause, e.t_s, e.last_sample_t_s, core::ToString(core_->role()),
               core::ToString(core_->status()));
  announce_now_ = true;
}

const AgentSample* AgentRunner::Impl::NextLeaderSample(double t_s, double t_target_s) {
  if (pending_.empty()) return nullptr;
  const double ts = pending_.front().s.t_s;
  // Not before its time if it lies within this wake (the follower is catching up); anything
  // beyond now or non-finite is offered at once for core's estimator to judge.
  if (ts > t_s && ts <= t_target_s) return nullptr;
  offer_ = pending_.front();
  pending_.pop_front();
  return &offer_.s;
}

void AgentRunner::Impl::StepTo(double t_target_s) {
  const AgentSample* last = nullptr;
  // At most 2 s of simulated time per wake (a few ms of CPU): a process far behind (a late
  // join, a long stall) catches up over several wakes instead of hogging a core, which
  // matters under SCHED_FIFO.
  int budget = 2000;
  while (core_->time_s() <= t_target_s + 1e-9 && budget-- > 0) {
    const double t = core_->time_s();
    const bool follower = core_->role() == AgentRole::kFollower && core_->status() == AgentStatus::kFlying;
    const AgentSample* offer = follower ? NextLeaderSample(t, t_target_s) : nullptr;
    last = &core_->Step(offer);
    ++steps_;
    const bool flying_follower = core_->role() == AgentRole::kFollower && core_->status() == AgentStatus::kFlying;
    count_dds_deadline_.store(flying_follower && core_->leader_estimator().has_sample(), std::memory_order_relaxed);
    if (core_->leader_losses() != losses_reported_) ReportLeaderLoss();
    if (flying_follower && core_->supervisor().waiting_on_announced_leader() && log_waiting_()) {
      spdlog::warn(
          "agent {}: no sample of leader {} {:.1f} s into the mission, but it announces itself: waiting "
          "for its state topic to match",
          opt_.agent_id, core_->leader_id(), core_->time_s());
    }
    if (current_leader_.load() != (core_->role() == AgentRole::kFollower ? core_->leader_id() : -1)) {
      UpdateLeaderReader();
    }
  }
  // Publish once caught up: a sample from the middle of a long catch-up is already history.
  if (last != nullptr && core_->time_s() > t_target_s - timing_.publish_period_s) Publish(*last);
}

void AgentRunner::Impl::WaitForLeaderCatchUp(double t_target_s) {
  // After a stall of the whole machine the leader wakes at the same moment and publishes its
  // caught-up sample within a millisecond or so: wait up to half a period for it.
  if (!core_->has_mission() || core_->role() != AgentRole::kFollower || core_->status() != AgentStatus::kFlying) return;
  const auto until = std::chrono::steady_clock::now() + std::chrono::nanoseconds(period_ns_ / 2);
  const double fresh = t_target_s - timing_.publish_period_s;
  std::unique_lock<std::mutex> lock(in_.mu);
  in_.cv.wait_until(lock, until, [&] {
    for (const LeaderMsg& m : in_.leader) {
      if (m.s.t_s >= fresh) return true;
    }
    return false;
  });
}

void AgentRunner::Impl::Publish(const AgentSample& s) {
  const std::int64_t stamp = RealNs();
  ToIdl(s, mission_id_, stamp, out_state_);
  const std::int64_t t0 = MonoNs();
  if (!state_writer_->Write(out_state_) && log_write_fail_()) {
    spdlog::warn("agent {}: state write failed", opt_.agent_id);
  }
  write_ns_ += MonoNs() - t0;
  if (recorder_) recorder_->Add(s, mission_id_, stamp);
}

AgentHealth AgentRunner::Impl::Health() const {
  AgentHealth h;
  h.agent_id = opt_.agent_id;
  h.host = HostName();
  h.pid = static_cast<int>(getpid());
  h.version = SWARM_VERSION;
  if (mission_) {
    const auto& c = mission_->mission.controller;
    h.controller = std::string(core::ToString(c.type)) + "/" + std::string(core::ToString(c.switching)) + "/" +
                   std::string(core::ToString(c.gains));
    h.mission_name = mission_->mission.name;
  }
  h.mode = opt_.mode;
  h.role = core_->role();
  h.status = core_->status();
  h.leader_id = core_->role() == AgentRole::kFollower ? core_->leader_id() : -1;
  h.mission_id = mission_id_;
  h.mission_time_s =
      opt_.mode == Mode::kRealtime && mission_ ? static_cast<double>(MonoNs() - mono0_ns_) * 1e-9 : core_->time_s();
  h.stamp_ns = RealNs();
  h.ready = ready_;
  h.lockstep_frame = frame_;
  h.steps = steps_;
  h.loop_overruns = overruns_;
  h.deadline_misses = DeadlineMisses();
  h.dds_deadline_missed = dds_deadline_missed_;
  h.leader_samples_received = leader_received_;
  const auto& v = core_->verdict_counts();
  auto total = [&](core::SampleVerdict x) {
    const auto i = static_cast<std::size_t>(x);
    return static_cast<std::uint32_t>(verdicts_total_[i] + v[i]);
  };
  h.leader_accepted = total(core::SampleVerdict::kAccepted);
  h.leader_non_finite = total(core::SampleVerdict::kNonFinite);
  h.leader_out_of_order = total(core::SampleVerdict::kOutOfOrder);
  h.leader_implausible = total(core::SampleVerdict::kImplausible);
  h.leader_wrong_sender = total(core::SampleVerdict::kWrongSender);
  h.leader_losses = leader_losses_;
  h.leader_loss_cause = leader_loss_cause_;
  h.missions_rejected = missions_rejected_;
  h.qos_incompatible = qos_incompatible_;
  h.last_error = last_error_;
  return h;
}

void AgentRunner::Impl::Announce() {
  idl::AgentAnnounce a = ToIdl(Health());
  announce_writer_->Write(a);
  last_announce_ns_ = MonoNs();
  announce_now_ = false;
  if (recorder_) recorder_->Flush();
}

void AgentRunner::Impl::WriteStats() {
  if (opt_.stats_path.empty()) return;
  const AgentHealth h = Health();
  std::vector<std::int64_t> lat;
  {
    std::lock_guard<std::mutex> lock(in_.mu);
    lat = in_.latency_ns;
  }
  std::sort(lat.begin(), lat.end());
  auto pct = [&](double p) -> double {
    if (lat.empty()) return 0.0;
    const auto i = static_cast<std::size_t>(
        std::min<double>(static_cast<double>(lat.size() - 1), std::floor(p * static_cast<double>(lat.size()))));
    return static_cast<double>(lat[i]) * 1e-3;
  };
  const double wall = static_cast<double>(MonoNs() - boot_mono_ns_) * 1e-9;
  nlohmann::json j = {
      {"agent_id", h.agent_id},
      {"mode", ToString(h.mode)},
      {"role", core::ToString(h.role)},
      {"status", core::ToString(h.status)},
      {"leader_id", h.leader_id},
      {"mission_id", h.mission_id},
      {"mission_time_s", h.mission_time_s},
      {"wall_s", wall},
      {"cpu_s", CpuSeconds() - boot_cpu_s_},
      {"wakes", wakes_},
      {"loop_work_max_ms", static_cast<double>(work_max_ns_) * 1e-6},
      {"loop_work_mean_us", wakes_ ? static_cast<double>(work_sum_ns_) * 1e-3 / static_cast<double>(wakes_) : 0.0},
      {"state_write_mean_us", wakes_ ? static_cast<double>(write_sum_ns_) * 1e-3 / static_cast<double>(wakes_) : 0.0},
      {"leader_samples_malformed", leader_malformed_},
      {"leader_samples_other_mission", leader_other_mission_},
      {"leader_loss_events", loss_events_},
      {"lockstep_frames", h.lockstep_frame},
      {"latency_us",
       {{"samples", lat.size()},
        {"p50", pct(0.5)},
        {"p90", pct(0.9)},
        {"p99", pct(0.99)},
        {"max", lat.empty() ? 0.0 : static_cast<double>(lat.back()) * 1e-3}}},
  };
  AddHealthCounters(j, h);
  std::ofstream out(opt_.stats_path);
  out << j.dump(2) << "\n";
  if (!out) spdlog::error("agent {}: cannot write stats '{}'", opt_.agent_id, opt_.stats_path);
}

int AgentRunner::Impl::Run(const std::atomic<bool>& stop) {
  const int rc = opt_.mode == Mode::kLockstep ? RunLockstep(stop) : RunRealtime(stop);
  spdlog::info("agent {}: stopping after {} steps ({} overruns, {} deadline misses, {} leader losses)", opt_.agent_id,
               steps_, overruns_, DeadlineMisses(), leader_losses_);
  // Tell watchers we are gone before the participant disappears.
  WriteStats();
  return rc;
}

int AgentRunner::Impl::RunRealtime(const std::atomic<bool>& stop) {
  std::int64_t next = MonoNs();
  while (!stop.load()) {
    SleepUntil(next, stop);
    if (stop.load()) break;
    std::int64_t now = MonoNs();
    ++wakes_;
    if (now - next > period_ns_) {
      ++overruns_;
      if (log_late_()) {
        spdlog::warn("agent {}: loop overrun, woke {:.1f} ms late ({} overruns so far)", opt_.agent_id,
                     static_cast<double>(now - next) * 1e-6, overruns_);
      }
      // Let the DDS receive threads deliver what arrived while this process was stalled.
      WaitForLeaderCatchUp(static_cast<double>(now - mono0_ns_) * 1e-9);
    }
    Drain();
    const std::int64_t t_drained = MonoNs();
    const double t_target = static_cast<double>(now - mono0_ns_) * 1e-9;
    write_ns_ = 0;
    if (t_target >= 0.0) StepTo(t_target);
    const std::int64_t t_stepped = MonoNs();
    if (announce_now_ || now - last_announce_ns_ >= static_cast<std::int64_t>(opt_.announce_period_s * 1e9)) {
      Announce();
    }
    const std::int64_t t_done = MonoNs();
    const std::int64_t work = t_done - now;
    work_max_ns_ = std::max(work_max_ns_, work);
    work_sum_ns_ += work;
    write_sum_ns_ += write_ns_;
    if (work > period_ns_ / 2 && log_slow_()) {
      spdlog::warn(
          "agent {}: slow loop iteration {:.1f} ms (inbox {:.1f}, steps {:.1f} incl. state write {:.1f}, "
          "announce {:.1f})",
          opt_.agent_id, static_cast<double>(work) * 1e-6, static_cast<double>(t_drained - now) * 1e-6,
          static_cast<double>(t_stepped - t_drained) * 1e-6, static_cast<double>(write_ns_) * 1e-6,
          static_cast<double>(t_done - t_stepped) * 1e-6);
    }
    // Next wake: on the mission's grid (mission time 0 + phase + k periods).
    const std::int64_t base = mono0_ns_ + phase_ns_;
    const std::int64_t k = (now - base) >= 0 ? (now - base) / period_ns_ + 1 : -((base - now) / period_ns_);
    next = base + k * period_ns_;
    if (next <= now) next += period_ns_;
  }
  return kExitOk;
}

bool AgentRunner::Impl::FrameDueLocked() const {
  return ready_ && in_.clock && in_.clock->mission_id() == mission_id_ && in_.clock->frame() >= frame_;
}

int AgentRunner::Impl::RunLockstep(const std::atomic<bool>& stop) {
  const auto announce_ns = static_cast<std::int64_t>(opt_.announce_period_s * 1e9);
  while (!stop.load()) {
    {
      std::unique_lock<std::mutex> lock(in_.mu);
      in_.cv.wait_for(lock, std::chrono::milliseconds(20), [this] {
        return in_.mission || !in_.commands.empty() || !in_.events.empty() || !in_.lost_agents.empty() ||
               FrameDueLocked();
      });
    }
    Drain();
    // Ready once the mission is applied and its endpoints exist: the clock may start.
    if (mission_ && !ready_ && (core_->role() != AgentRole::kFollower || reader_for_.load() == core_->leader_id())) {
      ready_ = true;
      announce_now_ = true;
    }
    if (announce_now_ || MonoNs() - last_announce_ns_ >= announce_ns) Announce();
    if (!mission_ || !ready_) continue;
    // Run every frame that is due (the clock issues them one at a time).
    for (;;) {
      std::optional<idl::ClockFrame> f;
      {
        std::lock_guard<std::mutex> lock(in_.mu);
        if (FrameDueLocked()) f = in_.clock;
      }
      if (!f) break;
      if (f->frame() > frame_) {
        spdlog::error("agent {}: the lockstep clock is at frame {}, expected {} (joined a running clock?)",
                      opt_.agent_id, f->frame(), frame_);
        return kExitLockstepTimeout;
      }
      const std::uint64_t P = f->period_steps();
      // A follower needs exactly its leader's sample from step (n-1) P (one-sample delay).
      std::optional<LeaderMsg> leader;
      if (core_->role() == AgentRole::kFollower && frame_ > 0) {
        const std::uint64_t want = (frame_ - 1) * P;
        const auto until = std::chrono::steady_clock::now() +
                           std::chrono::milliseconds(static_cast<std::int64_t>(opt_.lockstep_timeout_s * 1e3));
        std::unique_lock<std::mutex> lock(in_.mu);
        for (;;) {
          auto it = in_.lockstep_samples.find(want);
          if (it != in_.lockstep_samples.end() && it->second.mission_id == mission_id_) {
            leader = it->second;
            in_.lockstep_samples.erase(in_.lockstep_samples.begin(), std::next(it));
            break;
          }
          if (stop.load()) return kExitOk;
          if (std::chrono::steady_clock::now() > until) {
            spdlog::error("agent {}: no sample of step {} from leader {} within {:.0f} s", opt_.agent_id, want,
                          core_->leader_id(), opt_.lockstep_timeout_s);
            return kExitLockstepTimeout;
          }
          in_.cv.wait_for(lock, std::chrono::milliseconds(20));
        }
      }
      for (std::uint64_t i = 0; i < P; ++i) {
        const AgentSample* offer = (i == 0 && leader) ? &leader->s : nullptr;
        const AgentSample& s = core_->Step(offer);
        ++steps_;
        if (core_->leader_losses() != losses_reported_) ReportLeaderLoss();
        if (i == 0) Publish(s);
      }
      idl::ClockAck ack;
      ack.agent_id(static_cast<std::uint16_t>(opt_.agent_id));
      ack.mission_id(mission_id_);
      ack.frame(frame_);
      ack_writer_->Write(ack);
      ++frame_;
      if (MonoNs() - last_announce_ns_ >= announce_ns) Announce();
      if (stop.load()) break;
    }
  }
  return kExitOk;
}

AgentRunner::AgentRunner(const AgentOptions& options) : impl_(std::make_unique<Impl>(options)) {}
AgentRunner::~AgentRunner() = default;
int AgentRunner::Run(const std::atomic<bool>& stop) { return impl_->Run(stop); }

}  // namespace swarm::dds
