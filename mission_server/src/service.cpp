#include "swarm/server/service.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "swarm/core/metrics.hpp"
#include "swarm/core/mission.hpp"
#include "swarm/dds/health_json.hpp"
#include "swarm/server/formation_metrics.hpp"
#include "swarm/server/recorder.hpp"
#include "swarm/server/telemetry_json.hpp"
#include "swarm/server/time_util.hpp"

#ifndef SWARM_VERSION
#define SWARM_VERSION "0.0.0"
#endif

namespace swarm::server {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr std::size_t kMaxInboxSamples = 200000;  // the worker is stalled: drop, count
constexpr std::int64_t kNsPerS = 1'000'000'000;
constexpr double kBatchSlack_s = 0.01;  // a batch waits this long past its window for late samples

std::int64_t Ns(double s) { return static_cast<std::int64_t>(std::llround(s * 1e9)); }
double Seconds(std::int64_t ns) { return static_cast<double>(ns) * 1e-9; }

std::string IdList(const std::vector<int>& ids) {
  std::string s;
  for (const int id : ids) s += (s.empty() ? "" : ", ") + std::to_string(id);
  return s;
}

bool InFlight(core::AgentStatus s) {
  return s == core::AgentStatus::kFlying || s == core::AgentStatus::kHovering || s == core::AgentStatus::kLanding;
}

json StatusDetail(const std::string& mission_id, MissionStatus st, const std::string& reason, std::int64_t at_ns,
                  double t_s) {
  return {{"mission_id", mission_id}, {"status", ToString(st)}, {"reason", reason}, {"at", Iso8601(at_ns)},
          {"t_s", t_s}};
}

/// core::ParseMissionText's cost grew with the square of an array's length (10^6 slots
/// would have taken many minutes; core is linear and applies the same limits since), so a
/// linear SAX pass first refuses what core would refuse anyway: arrays longer than any the
/// format allows (10000 waypoints) and documents with more JSON values than any valid
/// mission has. Syntax errors are left to core's messages.
class MissionPreScan {
 public:
  static constexpr std::size_t kMaxArray = static_cast<std::size_t>(core::kMaxWaypoints);
  static constexpr std::size_t kMaxValues = 200000;
  static constexpr std::size_t kMaxDepth = 64;  // core's nesting limit

  static void Check(std::string_view text) {
    MissionPreScan h;
    json::sax_parse(text.begin(), text.end(), &h, json::input_format_t::json, true, false);
    if (!h.error_rule_.empty()) throw ApiError(400, h.error_rule_, h.error_message_, h.error_path_);
  }

  // nlohmann SAX interface.
  bool null() { return Value(); }
  bool boolean(bool) { return Value(); }
  bool number_integer(json::number_integer_t) { return Value(); }
  bool number_unsigned(json::number_unsigned_t) { return Value(); }
  bool number_float(json::number_float_t, const json::string_t&) { return Value(); }
  bool string(json::string_t&) { return Value(); }
  bool binary(json::binary_t&) { return Value(); }
  bool start_object(std::size_t) {
    if (!Value() || TooDeep()) return false;
    stack_.push_back({false, 0, Pointer()});
    return true;
  }
  bool key(json::string_t& k) {
    key_ = k;
    return true;
  }
  bool end_object() {
    stack_.pop_back();
    return true;
  }
  bool start_array(std::size_t) {
    if (!Value() || TooDeep()) return false;
    stack_.push_back({true, 0, Pointer()});
    return true;
  }
  bool end_array() {
    stack_.pop_back();
    return true;
  }
  bool parse_error(std::size_t, const std::string&, const json::exception&) { return false; }

 private:
  struct Level {
    bool array;
    std::size_t count;
    std::string path;
  };

  std::string Pointer() const {
    if (stack_.empty()) return "";
    const Level& top = stack_.back();
    if (top.array) return top.path + "/" + std::to_string(top.count - 1);
    std::string k;
    for (const char c : key_) {
      if (c == '~') {
        k += "~0";
      } else if (c == '/') {
        k += "~1";
      } else {
        k += c;
      }
    }
    return top.path + "/" + k;
  }

  bool Value() {
    if (++values_ > kMaxValues) {
      return Fail("too_large", "", "mission (root): more than " + std::to_string(kMaxValues) +
                                       " JSON values; no valid mission has that many");
    }
    if (!stack_.empty() && stack_.back().array && ++stack_.back().count > kMaxArray) {
      const std::string& p = stack_.back().path;
      if (p == "/formation/slots" || p == "/formation/follower_ids") {
        return Fail("too_many_agents", p,
                    "mission " + p + ": more than " + std::to_string(kMaxArray) + " entries; at most " +
                        std::to_string(core::kMaxAgents) + " agents in total");
      }
      if (p == "/trajectory/waypoints") {
        return Fail("out_of_range", p,
                    "mission " + p + ": more than " + std::to_string(kMaxArray) + " waypoints (at most " +
                        std::to_string(core::kMaxWaypoints) + ")");
      }
      return Fail("too_large", p,
                  "mission " + (p.empty() ? std::string("(root)") : p) + ": an array of more than " +
                      std::to_string(kMaxArray) + " elements; no key of the format takes one");
    }
    return true;
  }

  // Each level keeps its JSON pointer, so a deep document cost O(depth^2) here: 10^4 '['
  // took 2 s, 1.1 MB of them 5.5 GB of RAM (found by swarm_http_fuzz). Core refuses nesting
  // deeper than 64 levels with its own message; stop there and leave it to core.
  bool TooDeep() const { return stack_.size() >= kMaxDepth; }

  bool Fail(std::string rule, std::string path, std::string message) {
    error_rule_ = std::move(rule);
    error_path_ = std::move(path);
    error_message_ = std::move(message);
    return false;
  }

  std::vector<Level> stack_;
  std::string key_;
  std::size_t values_ = 0;
  std::string error_rule_, error_path_, error_message_;
};

}  // namespace

struct MissionService::AgentInfo {
  int id = 0;
  std::optional<dds::AgentHealth> health;
  std::int64_t last_announce_mono = 0;
  std::int64_t last_sample_mono = 0;
  std::int64_t last_seen_real = 0;
  bool gone = false;  ///< announce instance disposed since the last sign of life
  bool watched = false;
  std::optional<core::AgentSample> latest;
  std::int64_t latest_stamp_ns = 0;
  std::uint64_t latest_dds_mission = 0;
  double latest_error_m = 0.0;  ///< |error| of the newest sample (server-measured in a mission)
  double latest_error_t_s = -1e300;
};

struct MissionService::Tracker {
  enum class Phase : std::uint8_t { kDispatched, kRunning, kRecovering };
  MissionRecord rec;
  core::Mission mission;
  dds::MissionMessage msg;
  Phase phase = Phase::kDispatched;
  std::unique_ptr<FormationMetrics> metrics;
  std::unique_ptr<MissionRecorder> recorder;
  std::shared_ptr<TelemetryStream> stream;
  std::map<int, BatchAgent> latest;             ///< per agent, newest processed sample
  std::map<int, core::AgentStatus> last_status; ///< for status_change events
  std::map<int, double> last_raw_t;             ///< newest received t_s (gap detection)
  std::uint64_t last_batch = 0;
  std::int64_t last_sample_real_ns = 0;
  std::int64_t recover_deadline_real_ns = 0;
  bool got_sample = false;
  std::vector<ProcessedSample> scratch;

  [[nodiscard]] double MissionTime(std::int64_t real_ns) const { return Seconds(real_ns - rec.start_ns); }
};

MissionService::MissionService(ServiceOptions options)
    : opt_(std::move(options)), boot_mono_ns_(MonoNs()), live_(opt_.sse_ring, opt_.sse_client_queue) {
  if (!(opt_.batch_rate_hz > 0.0 && opt_.batch_rate_hz <= 1000.0)) {
    throw std::invalid_argument("batch rate must be in (0, 1000] Hz");
  }
  std::error_code ec;
  fs::create_directories(opt_.data_dir / "logs", ec);
  probe_ = ProbeStorage(opt_.data_dir, opt_.min_free_bytes);
  probe_.since_real_ns = RealNs();
  if (ec) throw std::runtime_error("cannot create " + (opt_.data_dir / "logs").string() + ": " + ec.message());
  try {
    registry_ = std::make_unique<Registry>(opt_.data_dir / "registry.sqlite3");
  } catch (const RegistryError& e) {
    // Say what is wrong with the directory, not only what SQLite saw.
    if (!probe_.ok()) throw RegistryError(std::string(e.what()) + "; " + probe_.message, e.sqlite_code(), e.sys_errno());
    throw;
  }
  if (!probe_.ok()) {
    spdlog::error("storage: {}: new missions are refused (503) until it is writable; reads and telemetry go on",
                  probe_.message);
  }
}

MissionService::~MissionService() { Stop(); }

void MissionService::SetTransport(Transport* transport) { transport_ = transport; }

fs::path MissionService::LogPathOf(const std::string& id) const { return opt_.data_dir / "logs" / (id + ".swarmlog"); }

// ---- DDS inputs ------------------------------------------------------------------------

void MissionService::OnAnnounce(const dds::AgentHealth& h) {
  std::lock_guard<std::mutex> lock(in_.mu);
  in_.announces.push_back(h);
  in_.wake = true;
  in_.cv.notify_one();
}

void MissionService::OnAgentGone(int agent_id) {
  std::lock_guard<std::mutex> lock(in_.mu);
  in_.gone.push_back(agent_id);
  in_.wake = true;
  in_.cv.notify_one();
}

void MissionService::OnAgentHeard(int agent_id) {
  std::lock_guard<std::mutex> lock(in_.mu);
  in_.heard.push_back(agent_id);
  in_.wake = true;
  in_.cv.notify_one();
}

void MissionService::OnAnnounceRejected() { announces_rejected_.fetch_add(1, std::memory_order_relaxed); }

void MissionService::OnSample(const core::AgentSample& s, std::uint64_t dds_mission_id, std::int64_t stamp_ns) {
  samples_received_.fetch_add(1, std::memory_order_relaxed);
  std::lock_guard<std::mutex> lock(in_.mu);
  if (in_.samples.size() >= kMaxInboxSamples) {
    rejected_overflow_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  in_.samples.push_back({s, dds_mission_id, stamp_ns});
  in_.wake = true;
  in_.cv.notify_one();
}

void MissionService::OnMalformedSample() {
  samples_received_.fetch_add(1, std::memory_order_relaxed);
  rejected_malformed_.fetch_add(1, std::memory_order_relaxed);
}

void MissionService::OnQosIncompatible(std::string_view what) {
  qos_incompatible_.fetch_add(1, std::memory_order_relaxed);
  spdlog::error("incompatible QoS: {}", what);
}

// ---- lifecycle ---------------------------------------------------------------------------

void MissionService::Start() {
  if (started_) return;
  started_ = true;
  {
    std::lock_guard<std::mutex> lock(mu_);
    Recover();
  }
  next_live_mono_ns_ = MonoNs();
  worker_ = std::thread([this] { Run(); });
  probe_thread_ = std::thread([this] { ProbeLoop(); });
}

void MissionService::Stop() {
  if (!started_) return;
  stop_.store(true);
  {
    std::lock_guard<std::mutex> lock(in_.mu);
    in_.wake = true;
    in_.cv.notify_all();
  }
  if (worker_.joinable()) worker_.join();
  {
    std::lock_guard<std::mutex> lock(storage_mu_);
    probe_cv_.notify_all();
  }
  if (probe_thread_.joinable()) probe_thread_.join();
  std::lock_guard<std::mutex> lock(mu_);
  {
    // What arrived after the worker's last pass is still recorded.
    InboxBatch batch;
    {
      std::lock_guard<std::mutex> in_lock(in_.mu);
      batch.swap(in_);
    }
    try {
      ProcessInbox(batch);
    } catch (const std::exception& e) {
      spdlog::error("service stop: {}", e.what());
    }
  }
  if (active_ && active_->recorder) {
    std::vector<ProcessedSample> out;
    active_->metrics->Flush(true, out);
    for (const auto& p : out) active_->recorder->Write(p.s, p.error_m);
    active_->recorder->Close();  // the mission stays "running": a restarted server resumes it
  }
  for (auto& [id, s] : streams_) s->Close();
  live_.Close();
  if (!deferred_.empty()) {
    next_deferred_try_mono_ns_ = 0;
    ApplyDeferredLocked();
    for (const auto& [what, fn] : deferred_) spdlog::error("storage: stopping with a registry write not stored: {}", what);
  }
  started_ = false;
}

// ---- storage health ----------------------------------------------------------------------

StorageStatus MissionService::Storage() const {
  std::lock_guard<std::mutex> lock(storage_mu_);
  if (!probe_.ok() || !write_error_) return probe_;
  return *write_error_;
}

void MissionService::SetStorage(StorageStatus st, bool from_probe) {
  std::lock_guard<std::mutex> lock(storage_mu_);
  auto effective = [this] { return !probe_.ok() || !write_error_ ? probe_ : *write_error_; };
  const StorageStatus before = effective();
  const std::int64_t now = RealNs();
  if (from_probe) {
    st.since_real_ns = st.state == probe_.state ? probe_.since_real_ns : now;
    probe_ = std::move(st);
    // Nothing waits to be written and the directory takes a write again: trust it (the next
    // registry write tells otherwise).
    if (probe_.ok() && deferred_count_.load() == 0) write_error_.reset();
  } else if (st.ok()) {
    write_error_.reset();
  } else {
    st.since_real_ns = !before.ok() ? before.since_real_ns : now;
    write_error_ = std::move(st);
  }
  const StorageStatus after = effective();
  if (before.ok() && !after.ok()) {
    ++storage_failures_;
    degraded_since_real_ns_ = now;
    spdlog::error("storage: {}: new missions are refused (503) until it is writable; reads and telemetry go on",
                  after.message);
  } else if (!before.ok() && after.ok()) {
    spdlog::info("storage: the data directory {} is writable again ({} s after it failed)", opt_.data_dir.string(),
                 static_cast<long long>((now - degraded_since_real_ns_) / kNsPerS));
  } else if (!after.ok() && before.state != after.state) {
    spdlog::error("storage: {}", after.message);
  }
}

void MissionService::NoteStorageFailure(const RegistryError& e, const std::string& what) {
  StorageStatus st;
  switch (e.sqlite_code() & 0xff) {
    case 13:  // SQLITE_FULL
      st.state = StorageStatus::State::kFull;
      break;
    case 8:  // SQLITE_READONLY
      st.state = StorageStatus::State::kReadOnly;
      break;
    default:
      st.state = e.sys_errno() != 0 ? StateOfErrno(e.sys_errno()) : StorageStatus::State::kError;
  }
  const StorageStatus probe = ProbeStorage(opt_.data_dir, 0);
  st.free_bytes = probe.free_bytes;
  const std::string dir = "the data directory " + opt_.data_dir.string();
  st.message = (st.state == StorageStatus::State::kFull       ? dir + " is full"
                : st.state == StorageStatus::State::kReadOnly ? dir + " is read-only"
                                                              : dir + " cannot be written") +
               (st.free_bytes ? " (" + std::to_string(*st.free_bytes) + " bytes free)" : std::string()) + ": " + what +
               " failed: " + e.what();
  SetStorage(std::move(st), false);
}

void MissionService::ProbeLoop() {
  std::unique_lock<std::mutex> lock(storage_mu_);
  while (!stop_.load()) {
    lock.unlock();
    StorageStatus st = ProbeStorage(opt_.data_dir, opt_.min_free_bytes);
    SetStorage(std::move(st), true);
    lock.lock();
    probe_cv_.wait_for(lock, std::chrono::duration<double>(opt_.storage_probe_s), [this] { return stop_.load(); });
  }
}

void MissionService::StoreOrDefer(const std::string& what, std::function<void()> write) {
  if (deferred_.empty()) {
    try {
      write();
      return;
    } catch (const RegistryError& e) {
      if (!e.storage()) throw;
      NoteStorageFailure(e, what);
    }
  }
  spdlog::warn("storage: deferred until the data directory is writable: {}", what);
  deferred_.emplace_back(what, std::move(write));
  deferred_count_.store(deferred_.size());
}

void MissionService::ApplyDeferredLocked() {
  if (deferred_.empty()) return;
  const std::int64_t mono = MonoNs();
  if (mono < next_deferred_try_mono_ns_) return;
  next_deferred_try_mono_ns_ = mono + Ns(opt_.storage_probe_s);
  {
    std::lock_guard<std::mutex> lock(storage_mu_);
    if (!probe_.ok()) return;
  }
  std::size_t applied = 0;
  while (!deferred_.empty()) {
    try {
      deferred_.front().second();
    } catch (const RegistryError& e) {
      if (e.storage()) {
        NoteStorageFailure(e, deferred_.front().first);
        break;
      }
      spdlog::error("storage: a deferred registry write failed and is dropped: {}: {}", deferred_.front().first,
                    e.what());
    }
    deferred_.pop_front();
    ++applied;
  }
  deferred_count_.store(deferred_.size());
  if (applied > 0) spdlog::info("storage: {} deferred registry writes stored, {} left", applied, deferred_.size());
  if (deferred_.empty()) SetStorage(StorageStatus{}, false);
}

void MissionService::Recover() {
  const std::int64_t now = RealNs();
  std::vector<MissionRecord> unfinished = registry_->Unfinished();
  std::vector<MissionRecord> dispatched;
  for (auto& r : unfinished) {
    if (r.dds_mission_id != 0) {
      dispatched.push_back(r);
    } else {
      streams_[r.id] = std::make_shared<TelemetryStream>(opt_.sse_ring, opt_.sse_client_queue);
    }
  }
  // At most one mission is dispatched at a time; an older one left over is interrupted.
  for (std::size_t i = 0; i + 1 < dispatched.size(); ++i) {
    const std::string id = dispatched[i].id;
    StoreOrDefer("status interrupted of " + id, [this, id, now] {
      registry_->SetStatus(id, MissionStatus::kInterrupted, now, "server restarted; a later mission had been dispatched");
    });
  }
  if (dispatched.empty()) return;
  MissionRecord rec = dispatched.back();
  auto t = std::make_unique<Tracker>();
  try {
    t->mission = core::ParseMissionText(rec.mission_json);
  } catch (const core::MissionError& e) {
    const std::string why = std::string("stored mission unreadable: ") + e.what();
    StoreOrDefer("status interrupted of " + rec.id,
                 [this, id = rec.id, now, why] { registry_->SetStatus(id, MissionStatus::kInterrupted, now, why); });
    return;
  }
  t->rec = rec;
  t->msg.mission_id = rec.dds_mission_id;
  t->msg.start_time_ns = rec.start_ns;
  t->msg.mission = t->mission;
  last_dds_id_ = std::max(last_dds_id_, rec.dds_mission_id);
  t->metrics = std::make_unique<FormationMetrics>(t->mission);
  t->stream = std::make_shared<TelemetryStream>(opt_.sse_ring, opt_.sse_client_queue);
  flightlog::Header h;
  h.mission_json = rec.mission_json;
  h.dt_s = 0.001;
  h.log_period_s = opt_.log_period_s;
  h.agent_ids = rec.agent_ids;
  h.producer = opt_.producer + " " + SWARM_VERSION;
  Tracker* tp = t.get();
  try {
    t->recorder = MissionRecorder::Resume(
        LogPathOf(rec.id), h,
        [tp](const flightlog::Record& r) {
          if (r.kind != flightlog::Record::Kind::kState) return;
          ProcessedSample p;
          p.s = r.state.sample;
          p.error_m = r.state.true_error_m.value_or(r.state.sample.error_m);
          if (tp->metrics->Check(p.s) != SampleVerdict::kAccepted) return;
          tp->metrics->AddProcessed(p);
          BatchAgent a;
          a.s = p.s;
          a.error_m = p.error_m.norm();
          tp->latest[p.s.agent_id] = a;
          tp->last_status[p.s.agent_id] = p.s.status;
        },
        opt_.flush_period_s);
  } catch (const std::exception& e) {
    spdlog::error("recovery of {}: cannot resume its flight log: {}", rec.id, e.what());
  }
  const double t_now = Seconds(now - rec.start_ns);
  if (t_now > rec.duration_s + opt_.complete_grace_s) {
    active_ = std::move(t);
    Finish(MissionStatus::kInterrupted, "the server was down when the mission ended", now);
    return;
  }
  t->recover_deadline_real_ns = now + Ns(opt_.recover_timeout_s);
  t->last_batch = t_now > 0.0 ? static_cast<std::uint64_t>(std::floor(t_now * opt_.batch_rate_hz)) : 0;
  if (now < rec.start_ns) {
    // Not started yet: the agents may or may not hold it; the same id is harmless to repeat.
    t->phase = Tracker::Phase::kDispatched;
    if (transport_ != nullptr) transport_->PublishMission(t->msg);
  } else {
    t->phase = Tracker::Phase::kRecovering;
  }
  for (const int id : rec.agent_ids) Watch(id);
  if (t->recorder) t->recorder->Event(t_now, "server_restart", json{{"at", Iso8601(now)}}.dump());
  streams_[rec.id] = t->stream;
  spdlog::info("recovery: mission {} ({}) was {} at the restart, t = {:.1f} s; waiting up to {:.0f} s for its agents",
               rec.id, rec.name, ToString(rec.status), t_now, opt_.recover_timeout_s);
  active_ = std::move(t);
}

void MissionService::Run() {
  InboxBatch batch;
  const std::int64_t tick_ns = 5'000'000;
  while (!stop_.load()) {
    {
      std::unique_lock<std::mutex> lock(in_.mu);
      in_.cv.wait_for(lock, std::chrono::nanoseconds(tick_ns), [this] { return in_.wake; });
      in_.wake = false;
      batch.swap(in_);
    }
    try {
      std::lock_guard<std::mutex> lock(mu_);
      ProcessInbox(batch);
      ApplyDeferredLocked();
      Tick(RealNs(), MonoNs());
    } catch (const std::exception& e) {
      spdlog::error("service worker: {}", e.what());  // e.g. the registry's disk is full; keep serving
    }
    batch.clear();
  }
}

// ---- worker: inputs --------------------------------------------------------------------

void MissionService::Watch(int agent_id) {
  auto& a = agents_[agent_id];
  if (!a) {
    a = std::make_unique<AgentInfo>();
    a->id = agent_id;
  }
  if (!a->watched && transport_ != nullptr) {
    transport_->WatchAgent(agent_id);
    a->watched = true;
  }
}

void MissionService::ProcessInbox(InboxBatch& in) {
  const std::int64_t mono = MonoNs();
  const std::int64_t real = RealNs();
  for (const int id : in.heard) Watch(id);
  for (const dds::AgentHealth& h : in.announces) {
    Watch(h.agent_id);
    AgentInfo& a = *agents_[h.agent_id];
    a.health = h;
    a.last_announce_mono = mono;
    a.last_seen_real = real;
    a.gone = false;
  }
  for (const int id : in.gone) {
    auto it = agents_.find(id);
    if (it != agents_.end()) it->second->gone = true;
  }
  for (const SampleMsg& m : in.samples) HandleSample(m, mono);
}

void MissionService::HandleSample(const SampleMsg& m, std::int64_t mono_ns) {
  const core::AgentSample& s = m.s;
  Watch(s.agent_id);
  AgentInfo& a = *agents_[s.agent_id];
  a.last_sample_mono = mono_ns;
  a.last_seen_real = RealNs();
  a.gone = false;
  a.latest = s;
  a.latest_stamp_ns = m.stamp_ns;
  a.latest_dds_mission = m.dds_mission_id;
  if (s.t_s > a.latest_error_t_s || m.dds_mission_id == 0) {
    a.latest_error_m = s.error_m.allFinite() ? s.error_m.norm() : std::nan("");
  }
  if (!active_ || m.dds_mission_id == 0 || m.dds_mission_id != active_->rec.dds_mission_id) {
    if (m.dds_mission_id != 0) ++samples_other_mission_;
    return;
  }
  Tracker& t = *active_;
  const SampleVerdict v = t.metrics->Check(s);
  if (v != SampleVerdict::kAccepted) {
    ++rejected_[std::string(ToString(v))];
    return;
  }
  t.got_sample = true;
  t.last_sample_real_ns = RealNs();
  if (auto it = t.last_raw_t.find(s.agent_id); it != t.last_raw_t.end()) {
    // A gap of more than three publish periods: a deadline miss seen from the server.
    if (s.t_s - it->second > 3.0 * opt_.log_period_s + 1e-6) ++sample_gaps_;
    it->second = s.t_s;
  } else {
    t.last_raw_t.emplace(s.agent_id, s.t_s);
  }
  t.scratch.clear();
  t.metrics->Add(s, m.stamp_ns, t.scratch);
  for (const ProcessedSample& p : t.scratch) {
    const core::AgentSample& q = p.s;
    if (auto st = t.last_status.find(q.agent_id); st != t.last_status.end() && st->second != q.status) {
      if (t.recorder) {
        t.recorder->Event(q.t_s, "status_change",
                          json{{"agent_id", q.agent_id},
                               {"from", core::ToString(st->second)},
                               {"to", core::ToString(q.status)}}
                              .dump());
      }
    }
    t.last_status[q.agent_id] = q.status;
    if (t.recorder) t.recorder->Write(q, p.error_m);
    BatchAgent b;
    b.s = q;
    b.error_m = p.error_m.norm();
    b.stamp_ns = p.stamp_ns;
    t.latest[q.agent_id] = b;
    if (auto ai = agents_.find(q.agent_id); ai != agents_.end()) {
      ai->second->latest_error_m = b.error_m;
      ai->second->latest_error_t_s = q.t_s;
    }
  }
}

// ---- worker: state machine -------------------------------------------------------------

bool MissionService::AliveLocked(const AgentInfo& a, std::int64_t mono_ns) const {
  if (a.gone) return false;
  const std::int64_t timeout = Ns(opt_.agent_timeout_s);
  const bool announce_fresh = a.health && mono_ns - a.last_announce_mono <= timeout;
  const bool sample_fresh = a.latest && mono_ns - a.last_sample_mono <= std::min<std::int64_t>(timeout, kNsPerS);
  return announce_fresh || sample_fresh;
}

std::string MissionService::AgentStateLocked(const AgentInfo& a, std::int64_t mono_ns) const {
  if (!AliveLocked(a, mono_ns)) return "lost";
  core::AgentStatus st = core::AgentStatus::kIdle;
  std::uint64_t mission = 0;
  // The newer of the last sample and the last announce.
  if (a.latest && (!a.health || a.last_sample_mono >= a.last_announce_mono)) {
    st = a.latest->status;
    mission = a.latest_dds_mission;
  } else if (a.health) {
    st = a.health->status;
    mission = a.health->mission_id;
  }
  return mission != 0 && InFlight(st) ? "flying" : "idle";
}

std::vector<int> MissionService::MissingAgentsLocked(const std::vector<int>& ids, std::int64_t mono_ns) const {
  std::vector<int> missing;
  for (const int id : ids) {
    auto it = agents_.find(id);
    if (it == agents_.end() || !AliveLocked(*it->second, mono_ns)) missing.push_back(id);
  }
  return missing;
}

std::shared_ptr<TelemetryStream> MissionService::StreamLocked(const std::string& mission_id) {
  auto& s = streams_[mission_id];
  if (!s) s = std::make_shared<TelemetryStream>(opt_.sse_ring, opt_.sse_client_queue);
  return s;
}

void MissionService::PublishStatus(Tracker& t, MissionStatus st, const std::string& reason, std::int64_t real_ns) {
  const json d = StatusDetail(t.rec.id, st, reason, real_ns, t.MissionTime(real_ns));
  const std::string text = d.dump();
  if (t.recorder) t.recorder->Event(t.MissionTime(real_ns), "mission_status", text);
  if (t.stream) {
    SseEvent e;
    e.text = std::make_shared<const std::string>(SseText(0, "status", text));
    e.built_real_ns = real_ns;
    t.stream->Publish(e);
  }
}

void MissionService::DispatchNext(std::int64_t real_ns) {
  const std::int64_t mono = MonoNs();
  // A mission that cannot be recorded waits in the queue until the storage is back.
  if (!deferred_.empty() || !Storage().ok()) return;
  // The head of the queue only (not every queued mission: at 20 submissions/s the queue
  // holds thousands); one that fails is marked so and the next one is looked at.
  for (std::optional<MissionRecord> next = registry_->NextPending(); next && deferred_.empty();
       next = registry_->NextPending()) {
    const MissionRecord& rec = *next;
    core::Mission mission;
    try {
      mission = core::ParseMissionText(rec.mission_json);
    } catch (const core::MissionError& e) {
      const std::string why = std::string("stored mission unreadable: ") + e.what();
      StoreOrDefer("status failed of " + rec.id,
                   [this, id = rec.id, real_ns, why] { registry_->SetStatus(id, MissionStatus::kFailed, real_ns, why); });
      continue;
    }
    const std::vector<int> missing = MissingAgentsLocked(rec.agent_ids, mono);
    if (!missing.empty()) {
      const std::string why = "agents not available when the mission's turn came: " + IdList(missing);
      StoreOrDefer("status failed of " + rec.id,
                   [this, id = rec.id, real_ns, why] { registry_->SetStatus(id, MissionStatus::kFailed, real_ns, why); });
      if (auto it = streams_.find(rec.id); it != streams_.end()) {
        SseEvent e;
        e.text = std::make_shared<const std::string>(
            SseText(0, "status", StatusDetail(rec.id, MissionStatus::kFailed, why, real_ns, 0.0).dump()));
        it->second->Publish(e);
        it->second->Close();
        streams_.erase(it);
      }
      spdlog::warn("mission {} failed: {}", rec.id, why);
      continue;
    }
    auto t = std::make_unique<Tracker>();
    t->rec = rec;
    t->mission = mission;
    t->metrics = std::make_unique<FormationMetrics>(mission);
    t->stream = StreamLocked(rec.id);
    // The DDS mission id must differ from any earlier one the agents may still hold, also
    // across server restarts with a fresh data directory: the dispatch time in ns.
    const std::uint64_t dds_id = std::max<std::uint64_t>(static_cast<std::uint64_t>(real_ns), last_dds_id_ + 1);
    last_dds_id_ = dds_id;
    const std::int64_t start_ns = real_ns + Ns(opt_.start_delay_s);
    try {
      registry_->SetDispatched(rec.id, dds_id, start_ns);
    } catch (const RegistryError& e) {
      if (!e.storage()) throw;
      NoteStorageFailure(e, "dispatching " + rec.id);
      return;  // still pending; dispatched when the storage is back
    }
    t->rec.dds_mission_id = dds_id;
    t->rec.start_ns = start_ns;
    t->msg.mission_id = dds_id;
    t->msg.start_time_ns = start_ns;
    t->msg.mission = mission;
    flightlog::Header h;
    h.mission_json = rec.mission_json;
    h.dt_s = 0.001;
    h.log_period_s = opt_.log_period_s;
    h.agent_ids = rec.agent_ids;
    h.producer = opt_.producer + " " + SWARM_VERSION;
    try {
      t->recorder = std::make_unique<MissionRecorder>(LogPathOf(rec.id), h, opt_.flush_period_s);
    } catch (const std::exception& e) {
      spdlog::error("mission {}: cannot create its flight log: {} (flying it unrecorded)", rec.id, e.what());
    }
    t->phase = Tracker::Phase::kDispatched;
    t->last_sample_real_ns = start_ns;
    for (const int id : rec.agent_ids) Watch(id);
    PublishStatus(*t, MissionStatus::kPending, "dispatched to the agents; starts at " + Iso8601(start_ns), real_ns);
    if (transport_ != nullptr) transport_->PublishMission(t->msg);
    ++missions_started_;
    spdlog::info("mission {} ({}) dispatched as DDS mission {}, {} agents, start in {:.1f} s", rec.id, rec.name,
                 dds_id, rec.agent_ids.size(), opt_.start_delay_s);
    active_ = std::move(t);
    return;
  }
}

void MissionService::Finish(MissionStatus st, const std::string& reason, std::int64_t real_ns) {
  if (!active_) return;
  Tracker& t = *active_;
  t.scratch.clear();
  t.metrics->Flush(true, t.scratch);
  for (const ProcessedSample& p : t.scratch) {
    if (t.recorder) t.recorder->Write(p.s, p.error_m);
  }
  const double wall = std::max(0.0, std::min(Seconds(real_ns - t.rec.start_ns), t.mission.duration_s));
  const std::string metrics = core::ToJson(t.metrics->Result(wall)).dump();
  try {
    StoreOrDefer("final status " + std::string(ToString(st)) + " of " + t.rec.id,
                 [this, id = t.rec.id, st, real_ns, reason, metrics] {
                   registry_->SetStatus(id, st, real_ns, reason, metrics);
                 });
  } catch (const std::exception& e) {
    spdlog::error("mission {}: cannot store its final status {}: {}", t.rec.id, ToString(st), e.what());
  }
  PublishStatus(t, st, reason, real_ns);
  if (t.recorder) t.recorder->Close();
  if (t.stream) t.stream->Close();
  if (auto it = streams_.find(t.rec.id); it != streams_.end()) {
    dropped_clients_closed_ += it->second->dropped();
    streams_.erase(it);
  }
  spdlog::info("mission {} ({}): {}{}{}", t.rec.id, t.rec.name, ToString(st), reason.empty() ? "" : ": ", reason);
  active_.reset();
  dispatch_dirty_ = true;
}

std::vector<int> MissionService::AnnouncingFlyingLocked(const Tracker& t, std::int64_t mono_ns) const {
  std::vector<int> flying;
  for (const int id : t.rec.agent_ids) {
    auto it = agents_.find(id);
    if (it == agents_.end() || !it->second->health || !AliveLocked(*it->second, mono_ns)) continue;
    const dds::AgentHealth& h = *it->second->health;
    if (h.mission_id == t.msg.mission_id && h.status == core::AgentStatus::kFlying) flying.push_back(id);
  }
  return flying;
}

void MissionService::Tick(std::int64_t real_ns, std::int64_t mono_ns) {
  if (!active_ && (dispatch_dirty_ || mono_ns >= next_dispatch_check_mono_ns_)) {
    dispatch_dirty_ = false;
    next_dispatch_check_mono_ns_ = mono_ns + kNsPerS;
    DispatchNext(real_ns);
  }
  if (active_) {
    Tracker& t = *active_;
    const double t_now = t.MissionTime(real_ns);
    switch (t.phase) {
      case Tracker::Phase::kDispatched:
        if (real_ns >= t.rec.start_ns) {
          t.phase = Tracker::Phase::kRunning;
          t.last_sample_real_ns = std::max(t.last_sample_real_ns, real_ns);
          StoreOrDefer("status running of " + t.rec.id, [this, id = t.rec.id, real_ns] {
            registry_->SetStatus(id, MissionStatus::kRunning, real_ns, "started");
          });
          t.rec.status = MissionStatus::kRunning;
          PublishStatus(t, MissionStatus::kRunning, "started", real_ns);
        }
        break;
      case Tracker::Phase::kRecovering:
        if (t.got_sample) {
          t.phase = Tracker::Phase::kRunning;
          const std::string why = "tracking resumed after a server restart";
          StoreOrDefer("status running of " + t.rec.id, [this, id = t.rec.id, real_ns, why] {
            registry_->SetStatus(id, MissionStatus::kRunning, real_ns, why);
          });
          t.rec.status = MissionStatus::kRunning;
          PublishStatus(t, MissionStatus::kRunning, why, real_ns);
          // Serve it again on the transient-local topic for agents that join late.
          if (transport_ != nullptr) transport_->PublishMission(t.msg);
          spdlog::info("recovery: mission {} is still flown; tracking it again at t = {:.1f} s", t.rec.id, t_now);
        } else if (real_ns >= t.recover_deadline_real_ns) {
          // No state sample yet. If its agents announce that they fly it, the state readers
          // are still matching (slow discovery on a loaded host): keep waiting while they do,
          // up to the mission's end. Only a mission no agent announces is interrupted.
          const std::vector<int> flying = AnnouncingFlyingLocked(t, mono_ns);
          if (!flying.empty() && t_now < t.mission.duration_s + opt_.complete_grace_s) {
            t.recover_deadline_real_ns = real_ns + Ns(opt_.recover_timeout_s);
            std::uint64_t rejected = 0;
            for (const auto& [why, n] : rejected_) rejected += n;
            std::string ids;
            for (const int id : flying) ids += (ids.empty() ? "" : ", ") + std::to_string(id);
            spdlog::warn("recovery: mission {}: agents {} announce that they fly it but no state sample was accepted "
                         "yet ({} rejected, {} of other missions); waiting another {:.0f} s",
                         t.rec.id, ids, rejected, samples_other_mission_, opt_.recover_timeout_s);
            break;
          }
          Finish(MissionStatus::kInterrupted,
                 flying.empty() ? "server restarted and no agent was flying the mission within " +
                                      std::to_string(static_cast<int>(opt_.recover_timeout_s)) + " s"
                                : "server restarted; its agents announced the mission but no state sample arrived "
                                  "before its end",
                 real_ns);
          return;
        }
        break;
      case Tracker::Phase::kRunning: {
        const auto& prog = t.metrics->progress();
        std::vector<int> behind;
        for (const int id : t.rec.agent_ids) {
          auto it = prog.find(id);
          // The last sample an agent publishes within the mission is at duration - period.
          if (it == prog.end() || it->second < t.mission.duration_s - 2.0 * opt_.log_period_s) behind.push_back(id);
        }
        if (t_now >= t.mission.duration_s && behind.empty()) {
          // Every batch of the mission's duration goes out before the stream closes.
          EmitMissionBatches(std::max(real_ns, t.rec.start_ns + Ns(t.mission.duration_s + kBatchSlack_s)));
          Finish(MissionStatus::kCompleted, "", real_ns);
          return;
        }
        if (t_now >= t.mission.duration_s + opt_.complete_grace_s) {
          if (behind.size() == t.rec.agent_ids.size() && prog.empty()) {
            Finish(MissionStatus::kFailed, "no telemetry from any agent", real_ns);
          } else {
            Finish(MissionStatus::kCompleted, "no samples up to the end from agents " + IdList(behind), real_ns);
          }
          return;
        }
        if (Seconds(real_ns - t.last_sample_real_ns) > opt_.no_telemetry_fail_s) {
          // Live agents that announce that they fly it are not lost: the server's state
          // readers are not matched (yet, or again), e.g. a restarted server on a loaded host
          // whose endpoint discovery is slow. Wait while they announce it, up to its end.
          if (const std::vector<int> flying = AnnouncingFlyingLocked(t, mono_ns); !flying.empty()) {
            t.last_sample_real_ns = real_ns;  // re-armed: checked again in no_telemetry_fail_s
            spdlog::warn("mission {}: no state sample for {:.0f} s, but agents {} announce that they fly it; "
                         "waiting for their samples",
                         t.rec.id, opt_.no_telemetry_fail_s, IdList(flying));
            break;
          }
          Finish(MissionStatus::kFailed,
                 "no telemetry from any agent for " + std::to_string(static_cast<int>(opt_.no_telemetry_fail_s)) +
                     " s (all agents lost)",
                 real_ns);
          return;
        }
        break;
      }
    }
    // Followers waiting for a leader that fell silent.
    t.scratch.clear();
    t.metrics->Flush(false, t.scratch);
    for (const ProcessedSample& p : t.scratch) {
      if (t.recorder) t.recorder->Write(p.s, p.error_m);
      BatchAgent b;
      b.s = p.s;
      b.error_m = p.error_m.norm();
      b.stamp_ns = p.stamp_ns;
      t.latest[p.s.agent_id] = b;
    }
    if (t.phase == Tracker::Phase::kRunning) EmitMissionBatches(real_ns);
    if (t.recorder) t.recorder->MaybeFlush(mono_ns);
  }
  EmitLiveBatch(real_ns, mono_ns);
}

void MissionService::EmitMissionBatches(std::int64_t real_ns) {
  Tracker& t = *active_;
  const double period = 1.0 / opt_.batch_rate_hz;
  const double t_now = t.MissionTime(real_ns) - kBatchSlack_s;
  if (t_now < period) return;
  const auto due = static_cast<std::uint64_t>(std::floor(t_now / period + 1e-9));
  if (due <= t.last_batch) return;
  std::vector<BatchAgent> agents;
  agents.reserve(t.rec.agent_ids.size());
  for (const int id : t.rec.agent_ids) {
    auto it = t.latest.find(id);
    if (it != t.latest.end()) agents.push_back(it->second);
  }
  for (std::uint64_t k = t.last_batch + 1; k <= due; ++k) {
    const double window_end = static_cast<double>(k) * period;
    for (BatchAgent& a : agents) a.stale = window_end - a.s.t_s > opt_.stale_s;
    SseEvent e;
    e.id = k;
    e.built_real_ns = RealNs();
    e.text = std::make_shared<const std::string>(
        SseText(k, "telemetry", TelemetryBatchJson(k, window_end, t.rec.id, e.built_real_ns, agents)));
    t.stream->Publish(e);
    ++batches_;
  }
  t.last_batch = due;
}

void MissionService::EmitLiveBatch(std::int64_t real_ns, std::int64_t mono_ns) {
  const std::int64_t period_ns = Ns(1.0 / opt_.batch_rate_hz);
  if (mono_ns < next_live_mono_ns_) return;
  next_live_mono_ns_ += period_ns;
  if (mono_ns - next_live_mono_ns_ > 5 * period_ns) next_live_mono_ns_ = mono_ns + period_ns;  // stalled: resync
  std::vector<BatchAgent> agents;
  agents.reserve(agents_.size());
  for (const auto& [id, a] : agents_) {
    if (!a->latest) continue;
    BatchAgent b;
    b.s = *a->latest;
    b.error_m = a->latest_error_m;
    b.stamp_ns = a->latest_stamp_ns;
    b.stale = Seconds(mono_ns - a->last_sample_mono) > opt_.stale_s;
    agents.push_back(b);
  }
  const std::uint64_t k = ++live_seq_;
  SseEvent e;
  e.id = k;
  e.built_real_ns = real_ns;
  e.text = std::make_shared<const std::string>(SseText(
      k, "telemetry",
      TelemetryBatchJson(k, Seconds(mono_ns - boot_mono_ns_), active_ ? active_->rec.id : "", real_ns, agents)));
  live_.Publish(e);
  ++batches_;
}

// ---- API ---------------------------------------------------------------------------------

void MissionService::ThrowStorageError(const StorageStatus& st, const std::string& doing) const {
  StorageStatus s = st;
  if (s.ok()) {  // recovered in the meantime; the write itself failed
    s.state = StorageStatus::State::kError;
    s.message = "the data directory " + opt_.data_dir.string() + " cannot be written";
  }
  throw ApiError(503, StorageErrorCode(s.state),
                 "cannot " + doing + ": " + s.message +
                     ". Missions already accepted are kept; reads and telemetry go on; try again when it is writable",
                 "", json{{"storage", ToString(s.state)}});
}

json MissionService::Submit(std::string_view body) {
  core::Mission m;
  if (body.size() <= core::kMaxMissionTextBytes) MissionPreScan::Check(body);
  try {
    m = core::ParseMissionText(body);
  } catch (const core::MissionError& e) {
    throw ApiError(400, e.rule(), e.what(), e.path());
  }
  const std::vector<int> ids = m.AgentIds();
  {
    std::lock_guard<std::mutex> lock(mu_);
    const std::vector<int> missing = MissingAgentsLocked(ids, MonoNs());
    if (!missing.empty()) {
      const bool leader = std::find(missing.begin(), missing.end(), m.leader_id) != missing.end();
      throw ApiError(409, "agents_unavailable",
                     "not enough live agents for the mission: missing agent id" + std::string(missing.size() > 1 ? "s " : " ") +
                         IdList(missing) + " (no announce on swarm/announce within " +
                         std::to_string(static_cast<int>(opt_.agent_timeout_s)) + " s)",
                     leader ? "/leader/id" : "/formation", json{{"missing_ids", missing}});
    }
  }
  if (const StorageStatus st = Storage(); !st.ok()) ThrowStorageError(st, "store the mission");
  MissionRecord rec;
  try {
    rec = registry_->Insert(m.name, core::ToJson(m).dump(), ids, m.duration_s, RealNs());
  } catch (const RegistryError& e) {
    if (!e.storage()) throw ApiError(503, "storage_error", std::string("cannot store the mission: ") + e.what(), "");
    NoteStorageFailure(e, "storing a new mission");
    ThrowStorageError(Storage(), "store the mission");
  }
  std::size_t ahead = 0;
  {
    std::lock_guard<std::mutex> lock(mu_);
    StreamLocked(rec.id);
    dispatch_dirty_ = true;
    for (const auto& [id, s] : streams_) {
      if (id < rec.id) ++ahead;  // ids sort in submission order (zero-padded)
    }
  }
  {
    std::lock_guard<std::mutex> lock(in_.mu);
    in_.wake = true;
    in_.cv.notify_one();
  }
  spdlog::info("mission {} ({}) accepted: {} agents, {:.1f} s", rec.id, rec.name, ids.size(), m.duration_s);
  return {{"id", rec.id},
          {"status", "pending"},
          {"name", rec.name},
          {"agent_ids", ids},
          {"duration_s", m.duration_s},
          {"created_at", Iso8601(rec.created_ns)},
          {"queue_position", ahead},
          {"href", "/api/v1/missions/" + rec.id}};
}

json MissionService::MissionJsonLocked(const MissionRecord& r) {
  json j = {{"id", r.id},
            {"name", r.name},
            {"status", ToString(r.status)},
            {"reason", r.reason},
            {"agent_ids", r.agent_ids},
            {"duration_s", r.duration_s},
            {"created_at", Iso8601(r.created_ns)},
            {"start_at", r.start_ns != 0 ? json(Iso8601(r.start_ns)) : json(nullptr)},
            {"ended_at", r.ended_ns != 0 ? json(Iso8601(r.ended_ns)) : json(nullptr)},
            {"dds_mission_id", r.dds_mission_id != 0 ? json(std::to_string(r.dds_mission_id)) : json(nullptr)}};
  return j;
}

json MissionService::ListMissions(std::optional<MissionStatus> status, std::int64_t limit, std::int64_t offset) {
  const Registry::Page page = registry_->List(status, limit, offset);
  json items = json::array();
  std::lock_guard<std::mutex> lock(mu_);
  for (const MissionRecord& r : page.items) items.push_back(MissionJsonLocked(r));
  const std::int64_t next = offset + static_cast<std::int64_t>(page.items.size());
  return {{"items", items},
          {"total", page.total},
          {"limit", limit},
          {"offset", offset},
          {"next_offset", next < page.total ? json(next) : json(nullptr)}};
}

json MissionService::GetMission(const std::string& id) {
  const std::optional<MissionRecord> rec = registry_->Get(id);
  if (!rec) throw ApiError(404, "not_found", "no mission with id '" + id + "'", "url.id");
  json j;
  json history = json::array();
  std::string started_at;
  for (const StatusChange& c : registry_->History(id)) {
    history.push_back({{"status", ToString(c.status)}, {"at", Iso8601(c.at_ns)}, {"reason", c.reason}});
    if (c.status == MissionStatus::kRunning && started_at.empty()) started_at = Iso8601(c.at_ns);
  }
  std::lock_guard<std::mutex> lock(mu_);
  j = MissionJsonLocked(*rec);
  j["started_at"] = started_at.empty() ? json(nullptr) : json(started_at);
  j["history"] = history;
  try {
    j["mission"] = json::parse(rec->mission_json);
  } catch (const json::exception&) {
    j["mission"] = nullptr;
  }
  const bool active = active_ && active_->rec.id == id;
  if (active) {
    const double wall = std::max(0.0, std::min(Seconds(RealNs() - active_->rec.start_ns), active_->mission.duration_s));
    j["metrics"] = core::ToJson(active_->metrics->Result(wall));
    j["metrics_final"] = false;
    j["mission_time_s"] = active_->MissionTime(RealNs());
  } else if (!rec->metrics_json.empty()) {
    try {
      j["metrics"] = json::parse(rec->metrics_json);
    } catch (const json::exception&) {
      j["metrics"] = nullptr;
    }
    j["metrics_final"] = true;
  } else {
    j["metrics"] = nullptr;
    j["metrics_final"] = IsFinal(rec->status);
  }
  std::error_code ec;
  const fs::path log = LogPathOf(id);
  const bool have_log = fs::exists(log, ec);
  j["log"] = {{"available", have_log},
              {"bytes", have_log ? json(fs::file_size(log, ec)) : json(0)},
              {"href", "/api/v1/missions/" + id + "/log"},
              {"csv_href", "/api/v1/missions/" + id + "/log?format=csv"}};
  if (active && active_->recorder && !active_->recorder->error().empty()) j["log"]["error"] = active_->recorder->error();
  j["telemetry_href"] = "/api/v1/missions/" + id + "/telemetry";
  return j;
}

json MissionService::Abort(const std::string& id) {
  const std::optional<MissionRecord> rec = registry_->Get(id);
  if (!rec) throw ApiError(404, "not_found", "no mission with id '" + id + "'", "url.id");
  std::lock_guard<std::mutex> lock(mu_);
  const std::int64_t now = RealNs();
  if (active_ && active_->rec.id == id) {
    if (transport_ != nullptr) transport_->PublishCommand(dds::CommandKind::kAbort, -1);
    Finish(MissionStatus::kAborted, "aborted by request", now);
    return {{"id", id}, {"status", "aborted"}};
  }
  const std::optional<MissionRecord> cur = registry_->Get(id);  // may have finished meanwhile
  if (!cur || IsFinal(cur->status)) {
    throw ApiError(409, "not_abortable",
                   "mission '" + id + "' is already " + std::string(ToString(cur ? cur->status : rec->status)),
                   "url.id", json{{"status", ToString(cur ? cur->status : rec->status)}});
  }
  if (const StorageStatus st = Storage(); !st.ok()) ThrowStorageError(st, "abort the mission");
  try {
    registry_->SetStatus(id, MissionStatus::kAborted, now, "aborted before it started");
  } catch (const RegistryError& e) {
    if (!e.storage()) throw;
    NoteStorageFailure(e, "aborting " + id);
    ThrowStorageError(Storage(), "abort the mission");
  }
  if (auto it = streams_.find(id); it != streams_.end()) {
    SseEvent e;
    e.text = std::make_shared<const std::string>(SseText(
        0, "status", StatusDetail(id, MissionStatus::kAborted, "aborted before it started", now, 0.0).dump()));
    it->second->Publish(e);
    it->second->Close();
    streams_.erase(it);
  }
  return {{"id", id}, {"status", "aborted"}};
}

json MissionService::Agents() {
  std::lock_guard<std::mutex> lock(mu_);
  const std::int64_t mono = MonoNs();
  json out = json::array();
  for (const auto& [id, a] : agents_) {
    if (!a->health && !a->latest) continue;  // watched for a mission but never heard
    json j = {{"id", id}, {"status", AgentStateLocked(*a, mono)}};
    const std::int64_t last_mono = std::max(a->last_announce_mono, a->last_sample_mono);
    j["last_seen"] = Iso8601(a->last_seen_real);
    j["last_seen_age_s"] = Seconds(mono - last_mono);
    if (a->health) {
      const dds::AgentHealth& h = *a->health;
      j["role"] = core::ToString(h.role);
      j["host"] = h.host;
      j["pid"] = h.pid;
      j["version"] = h.version;
      j["mode"] = dds::ToString(h.mode);
      j["controller"] = h.controller;
      j["health"] = {{"agent_status", core::ToString(h.status)},
                     {"leader_id", h.leader_id},
                     {"mission_id", h.mission_id != 0 ? json(std::to_string(h.mission_id)) : json(nullptr)},
                     {"mission_name", h.mission_name},
                     {"mission_time_s", h.mission_time_s}};
      dds::AddHealthCounters(j["health"], h);
    } else {
      j["role"] = a->latest ? core::ToString(a->latest->role) : "idle";
      j["host"] = nullptr;
    }
    if (a->latest) {
      const core::AgentSample& s = *a->latest;
      j["state"] = {{"t_s", s.t_s},
                    {"agent_status", core::ToString(s.status)},
                    {"role", core::ToString(s.role)},
                    {"leader_id", s.leader_id},
                    {"p_m", {s.p_W.x(), s.p_W.y(), s.p_W.z()}},
                    {"v_m_s", {s.v_W.x(), s.v_W.y(), s.v_W.z()}},
                    {"euler_rad", {s.euler_rad.x(), s.euler_rad.y(), s.euler_rad.z()}},
                    {"error_m", std::isfinite(a->latest_error_m) ? json(a->latest_error_m) : json(nullptr)},
                    {"rotor_saturated", s.rotor_saturated},
                    {"mission_id", a->latest_dds_mission != 0 ? json(std::to_string(a->latest_dds_mission)) : json(nullptr)}};
      std::string server_mission;
      if (active_ && a->latest_dds_mission == active_->rec.dds_mission_id) server_mission = active_->rec.id;
      j["mission"] = server_mission.empty() ? json(nullptr) : json(server_mission);
    } else {
      j["state"] = nullptr;
      j["mission"] = nullptr;
    }
    out.push_back(j);
  }
  return out;
}

json MissionService::Health() {
  const int schema = registry_->schema_version();
  const auto counts = registry_->CountByStatus();
  std::lock_guard<std::mutex> lock(mu_);
  const std::int64_t mono = MonoNs();
  int alive = 0, lost = 0;
  for (const auto& [id, a] : agents_) {
    if (!a->health && !a->latest) continue;
    (AliveLocked(*a, mono) ? alive : lost)++;
  }
  std::string status = "ok";
  json j = {{"version", SWARM_VERSION},
            {"uptime_s", Seconds(mono - boot_mono_ns_)},
            {"dds",
             {{"domain_id", opt_.domain_id},
              {"transport", transport_ != nullptr},
              {"announce_binding", opt_.announce_binding},
              {"announces_rejected", announces_rejected_.load()}}},
            {"registry", {{"schema_version", schema}, {"file", registry_->file().string()}}},
            {"agents", {{"alive", alive}, {"lost", lost}}},
            {"queue", counts.at(MissionStatus::kPending)}};
  if (active_) {
    j["active_mission"] = {{"id", active_->rec.id},
                           {"name", active_->rec.name},
                           {"phase", active_->phase == Tracker::Phase::kDispatched   ? "dispatched"
                                     : active_->phase == Tracker::Phase::kRecovering ? "recovering"
                                                                                      : "running"},
                           {"mission_time_s", active_->MissionTime(RealNs())}};
    if (active_->recorder && !active_->recorder->error().empty()) {
      status = "degraded";
      j["active_mission"]["recording_error"] = active_->recorder->error();
    }
  } else {
    j["active_mission"] = nullptr;
  }
  const StorageStatus st = Storage();
  j["storage"] = {{"status", ToString(st.state)},
                  {"message", st.message},
                  {"data_dir", opt_.data_dir.string()},
                  {"free_bytes", st.free_bytes ? json(*st.free_bytes) : json(nullptr)},
                  {"min_free_bytes", opt_.min_free_bytes},
                  {"since", st.since_real_ns != 0 ? json(Iso8601(st.since_real_ns)) : json(nullptr)},
                  {"deferred_writes", deferred_.size()}};
  if (!st.ok()) status = "degraded";
  j["status"] = status;
  return j;
}

std::string MissionService::PrometheusText() {
  const auto counts = registry_->CountByStatus();
  std::ostringstream o;
  o << "# HELP swarm_missions Missions in the registry by status.\n# TYPE swarm_missions gauge\n";
  for (const auto& [st, n] : counts) o << "swarm_missions{status=\"" << ToString(st) << "\"} " << n << "\n";
  std::lock_guard<std::mutex> lock(mu_);
  const std::int64_t mono = MonoNs();
  int alive = 0, lost = 0;
  std::uint64_t deadline = 0, dds_deadline = 0, overruns = 0, leader_losses = 0;
  for (const auto& [id, a] : agents_) {
    if (!a->health && !a->latest) continue;
    (AliveLocked(*a, mono) ? alive : lost)++;
    if (a->health) {
      deadline += a->health->deadline_misses;
      dds_deadline += a->health->dds_deadline_missed;
      overruns += a->health->loop_overruns;
      leader_losses += a->health->leader_losses;
    }
  }
  o << "# HELP swarm_agents Agents seen on swarm/announce, alive or lost.\n# TYPE swarm_agents gauge\n"
    << "swarm_agents{state=\"alive\"} " << alive << "\nswarm_agents{state=\"lost\"} " << lost << "\n";
  o << "# HELP swarm_agents_alive Agents alive.\n# TYPE swarm_agents_alive gauge\nswarm_agents_alive " << alive << "\n";
  o << "# HELP swarm_agents_lost Agents lost.\n# TYPE swarm_agents_lost gauge\nswarm_agents_lost " << lost << "\n";
  o << "# HELP swarm_samples_received_total State samples received over DDS.\n"
       "# TYPE swarm_samples_received_total counter\nswarm_samples_received_total "
    << samples_received_.load() << "\n";
  std::map<std::string, std::uint64_t> rej = rejected_;
  rej["malformed"] += rejected_malformed_.load();
  rej["overflow"] += rejected_overflow_.load();
  for (const char* r : {"non_finite", "duplicate", "unknown_agent"}) rej[r] += 0;
  std::uint64_t rej_total = 0;
  o << "# HELP swarm_samples_rejected_total State samples rejected, by reason.\n"
       "# TYPE swarm_samples_rejected_total counter\n";
  for (const auto& [r, n] : rej) {
    o << "swarm_samples_rejected_total{reason=\"" << r << "\"} " << n << "\n";
    rej_total += n;
  }
  o << "# HELP swarm_announces_rejected_total Announces dropped: not from the participant that writes that "
       "agent's state topic (--announce-binding).\n"
       "# TYPE swarm_announces_rejected_total counter\nswarm_announces_rejected_total "
    << announces_rejected_.load() << "\n";
  o << "# HELP swarm_samples_other_mission_total Samples of a mission the server does not track (not recorded).\n"
       "# TYPE swarm_samples_other_mission_total counter\nswarm_samples_other_mission_total "
    << samples_other_mission_ << "\n";
  o << "# HELP swarm_deadline_misses_total Leader-deadline misses reported by the agents (announce/health).\n"
       "# TYPE swarm_deadline_misses_total counter\nswarm_deadline_misses_total "
    << deadline << "\n";
  o << "# HELP swarm_dds_deadline_missed_total Requested-deadline-missed events reported by the agents.\n"
       "# TYPE swarm_dds_deadline_missed_total counter\nswarm_dds_deadline_missed_total "
    << dds_deadline << "\n";
  o << "# HELP swarm_sample_gaps_total Gaps of more than 3 publish periods in a mission agent's samples.\n"
       "# TYPE swarm_sample_gaps_total counter\nswarm_sample_gaps_total "
    << sample_gaps_ << "\n";
  o << "# HELP swarm_agent_loop_overruns_total Loop overruns reported by the agents.\n"
       "# TYPE swarm_agent_loop_overruns_total counter\nswarm_agent_loop_overruns_total "
    << overruns << "\n";
  o << "# HELP swarm_leader_losses_total Leader losses reported by the agents.\n"
       "# TYPE swarm_leader_losses_total counter\nswarm_leader_losses_total "
    << leader_losses << "\n";
  o << "# HELP swarm_telemetry_batches_total Telemetry batches built (all streams).\n"
       "# TYPE swarm_telemetry_batches_total counter\nswarm_telemetry_batches_total "
    << batches_ << "\n";
  std::uint64_t dropped = dropped_clients_closed_ + live_.dropped();
  for (const auto& [id, s] : streams_) dropped += s->dropped();
  o << "# HELP swarm_sse_dropped_clients_total SSE clients dropped for falling behind.\n"
       "# TYPE swarm_sse_dropped_clients_total counter\nswarm_sse_dropped_clients_total "
    << dropped << "\n";
  o << "# HELP swarm_dds_qos_incompatible_total Incompatible-QoS events on the server's endpoints.\n"
       "# TYPE swarm_dds_qos_incompatible_total counter\nswarm_dds_qos_incompatible_total "
    << qos_incompatible_.load() << "\n";
  o << "# HELP swarm_missions_dispatched_total Missions handed to the agents since the server started.\n"
       "# TYPE swarm_missions_dispatched_total counter\nswarm_missions_dispatched_total "
    << missions_started_ << "\n";
  if (active_ && active_->recorder) {
    o << "# HELP swarm_flightlog_bytes Bytes written to the active mission's flight log.\n"
         "# TYPE swarm_flightlog_bytes gauge\nswarm_flightlog_bytes "
      << active_->recorder->bytes_written() << "\n";
  }
  const StorageStatus st = Storage();
  std::uint64_t failures = 0;
  {
    std::lock_guard<std::mutex> slock(storage_mu_);
    failures = storage_failures_;
  }
  o << "# HELP swarm_storage_ok 1 if the data directory takes writes (registry, flight logs), else 0.\n"
       "# TYPE swarm_storage_ok gauge\nswarm_storage_ok "
    << (st.ok() ? 1 : 0) << "\n";
  o << "# HELP swarm_storage_state The data directory's state (1 for the current one).\n# TYPE swarm_storage_state gauge\n";
  for (const auto s : {StorageStatus::State::kOk, StorageStatus::State::kFull, StorageStatus::State::kReadOnly,
                       StorageStatus::State::kError}) {
    o << "swarm_storage_state{state=\"" << ToString(s) << "\"} " << (st.state == s ? 1 : 0) << "\n";
  }
  if (st.free_bytes) {
    o << "# HELP swarm_storage_free_bytes Bytes available in the data directory's filesystem.\n"
         "# TYPE swarm_storage_free_bytes gauge\nswarm_storage_free_bytes "
      << *st.free_bytes << "\n";
  }
  o << "# HELP swarm_storage_deferred_writes Registry writes waiting for the data directory to be writable.\n"
       "# TYPE swarm_storage_deferred_writes gauge\nswarm_storage_deferred_writes "
    << deferred_.size() << "\n";
  o << "# HELP swarm_storage_failures_total Times the data directory stopped taking writes.\n"
       "# TYPE swarm_storage_failures_total counter\nswarm_storage_failures_total "
    << failures << "\n";
  (void)rej_total;
  return o.str();
}

// ---- telemetry --------------------------------------------------------------------------

MissionService::MissionTelemetry MissionService::OpenMissionTelemetry(const std::string& id,
                                                                     std::optional<std::uint64_t> last_event_id) {
  const std::optional<MissionRecord> rec = registry_->Get(id);
  if (!rec) throw ApiError(404, "not_found", "no mission with id '" + id + "'", "url.id");
  MissionTelemetry out;
  out.mission_id = id;
  std::lock_guard<std::mutex> lock(mu_);
  const std::int64_t now = RealNs();
  auto it = streams_.find(id);
  if (it != streams_.end() && !it->second->closed()) {
    out.live = it->second->Subscribe(last_event_id);
    MissionStatus st = rec->status;
    std::string reason = rec->reason;
    if (active_ && active_->rec.id == id) st = active_->rec.status;
    out.status_event = SseText(0, "status",
                               StatusDetail(id, st, reason, now, rec->start_ns != 0 ? Seconds(now - rec->start_ns) : 0.0).dump());
    return out;
  }
  // Finished (or about to be, with the stream already closed): replay the log.
  const std::optional<MissionRecord> cur = registry_->Get(id);
  const MissionRecord& r = cur ? *cur : *rec;
  out.status_event = SseText(0, "status", StatusDetail(id, r.status, r.reason, now, 0.0).dump());
  std::error_code ec;
  if (fs::exists(LogPathOf(id), ec)) out.log = LogPathOf(id);
  return out;
}

std::shared_ptr<Subscription> MissionService::OpenLiveTelemetry(std::optional<std::uint64_t> last_event_id) {
  return live_.Subscribe(last_event_id);
}

fs::path MissionService::LogFile(const std::string& id) {
  const std::optional<MissionRecord> rec = registry_->Get(id);
  if (!rec) throw ApiError(404, "not_found", "no mission with id '" + id + "'", "url.id");
  std::error_code ec;
  const fs::path p = LogPathOf(id);
  if (!fs::exists(p, ec)) {
    throw ApiError(404, "no_flight_log",
                   "mission '" + id + "' has no flight log yet (status " + std::string(ToString(rec->status)) + ")",
                   "url.id");
  }
  std::lock_guard<std::mutex> lock(mu_);
  if (active_ && active_->rec.id == id && active_->recorder) active_->recorder->Flush();
  return p;
}

}  // namespace swarm::server
