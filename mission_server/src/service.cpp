// MissionService: construction, the DDS inputs (they only enqueue), start/stop, and the
// worker thread's loop and input handling. The other jobs are in files of their own (see
// service_internal.hpp).
#include "swarm/server/service.hpp"

#include <spdlog/spdlog.h>

#include <cmath>

#include "service_internal.hpp"

namespace swarm::server {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace service_detail;

namespace {

constexpr std::size_t kMaxInboxSamples = 200000;  // the worker is stalled: drop, count

}  // namespace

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
    if (!probe_.ok())
      throw RegistryError(std::string(e.what()) + "; " + probe_.message, e.sqlite_code(), e.sys_errno());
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
  // Retention (retention.cpp): finish a prune a crash cut short, then one pass before serving.
  try {
    FinishInterruptedPrunes();
    Prune(true);
  } catch (const std::exception& e) {
    spdlog::error("retention: {}", e.what());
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
    for (const auto& [what, fn] : deferred_)
      spdlog::error("storage: stopping with a registry write not stored: {}", what);
  }
  started_ = false;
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
    // A mission reached a final status: a retention pass (outside mu_: it deletes files).
    if (RetentionOn() && registry_->finals() != prune_seen_finals_) {
      try {
        Prune(false);
      } catch (const std::exception& e) {
        spdlog::error("retention: {}", e.what());
      }
    }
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
  PublishSeparation(t, RealNs());
  t.avoidance.Add(s);
  PublishAvoidance(t, RealNs());
  for (const ProcessedSample& p : t.scratch) {
    const core::AgentSample& q = p.s;
    if (auto st = t.last_status.find(q.agent_id); st != t.last_status.end() && st->second != q.status) {
      if (t.recorder) {
        t.recorder->Event(
            q.t_s, "status_change",
            json{{"agent_id", q.agent_id}, {"from", core::ToString(st->second)}, {"to", core::ToString(q.status)}}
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

}  // namespace swarm::server
