// MissionService: the data directory's health (probes, failed registry writes), the
// registry writes deferred while it fails, and the API's 503 for it.
#include <spdlog/spdlog.h>

#include "service_internal.hpp"
#include "swarm/server/service.hpp"

namespace swarm::server {

using nlohmann::json;
using namespace service_detail;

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

}  // namespace swarm::server
