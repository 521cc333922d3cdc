// MissionService: retention (docs/server.md "Retention"): the earliest finished missions are
// pruned, registry row and flight log together, while the registry holds more finished
// missions than --retain-missions or the data directory more bytes than --retain-bytes.
//
// Crash safety: a pass first makes tombstones of a batch of missions in one durable registry
// transaction (Registry::Tombstone), then deletes their flight logs. A kill between the two
// leaves tombstones whose logs still exist, never a mission that is not a tombstone without
// its log; the next start deletes those logs (FinishInterruptedPrunes) before it serves.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdlib>
#include <limits>
#include <thread>

#include "service_internal.hpp"
#include "swarm/server/service.hpp"
#include "swarm/util/atomic_file.hpp"

namespace swarm::server {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace service_detail;

namespace {

constexpr std::size_t kPruneBatch = 64;  // tombstones per registry transaction
constexpr std::string_view kLogSuffix = ".swarmlog";

/// Test hook (tests/server/test_retention.cpp): sleep this many ms before deleting each flight
/// log, so that a kill -9 lands in the middle of a pass. Unset or 0 in production.
int TestStepDelayMs() {
  const char* v = std::getenv("SWARM_TEST_PRUNE_STEP_MS");
  return v != nullptr ? std::max(0, std::atoi(v)) : 0;
}

std::uint64_t SizeOr0(const fs::path& p) {
  std::error_code ec;
  const std::uintmax_t n = fs::file_size(p, ec);
  return ec ? 0 : static_cast<std::uint64_t>(n);
}

std::string Policy(const ServiceOptions& o) {
  std::string s;
  if (o.retain_missions > 0) s += "--retain-missions " + std::to_string(o.retain_missions);
  if (o.retain_bytes > 0)
    s += (s.empty() ? "" : ", ") + std::string("--retain-bytes ") + std::to_string(o.retain_bytes);
  return s;
}

}  // namespace

std::optional<std::uint64_t> ParseByteSize(std::string_view text) {
  std::size_t i = 0;
  std::uint64_t n = 0;
  if (text.empty() || !std::isdigit(static_cast<unsigned char>(text[0]))) return std::nullopt;
  for (; i < text.size() && std::isdigit(static_cast<unsigned char>(text[i])) != 0; ++i) {
    const auto d = static_cast<std::uint64_t>(text[i] - '0');
    if (n > (std::numeric_limits<std::uint64_t>::max() - d) / 10) return std::nullopt;
    n = n * 10 + d;
  }
  std::string suffix;
  for (; i < text.size(); ++i) suffix += static_cast<char>(std::toupper(static_cast<unsigned char>(text[i])));
  int shift = 0;
  if (!suffix.empty() && suffix != "B") {
    switch (suffix[0]) {
      case 'K':
        shift = 10;
        break;
      case 'M':
        shift = 20;
        break;
      case 'G':
        shift = 30;
        break;
      case 'T':
        shift = 40;
        break;
      default:
        return std::nullopt;
    }
    const std::string rest = suffix.substr(1);
    if (!rest.empty() && rest != "B" && rest != "IB") return std::nullopt;
  }
  if (shift > 0 && n > (std::numeric_limits<std::uint64_t>::max() >> shift)) return std::nullopt;
  return n << shift;
}

std::uint64_t MissionService::DataDirBytes() const {
  std::uint64_t total = 0;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(opt_.data_dir, fs::directory_options::skip_permission_denied, ec), end;
       !ec && it != end; it.increment(ec)) {
    std::error_code fec;
    // Not the storage probe's transient 4 KiB file (storage.cpp).
    if (it->is_regular_file(fec) && it->path().filename() != ".storage-probe") total += SizeOr0(it->path());
  }
  return total;
}

void MissionService::ThrowPruned(const MissionRecord& rec) const {
  throw ApiError(410, "pruned",
                 "mission '" + rec.id + "' (" + std::string(ToString(rec.status)) + ") was pruned at " +
                     Iso8601(rec.pruned_ns) +
                     " by the server's retention policy: its flight log, history and metrics are gone",
                 "url.id", json{{"status", ToString(rec.status)}, {"pruned_at", Iso8601(rec.pruned_ns)}});
}

void MissionService::FinishInterruptedPrunes() {
  const fs::path dir = opt_.data_dir / "logs";
  std::error_code ec;
  std::size_t removed = 0;
  std::uint64_t bytes = 0;
  std::vector<fs::path> files;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) files.push_back(it->path());
  for (const fs::path& p : files) {
    const std::string name = p.filename().string();
    const std::size_t at = name.find(kLogSuffix);
    if (at == std::string::npos) continue;  // <id>.swarmlog or <id>.swarmlog.tmp
    const std::optional<MissionRecord> rec = registry_->Get(name.substr(0, at));
    if (!rec || rec->pruned_ns == 0) continue;
    const std::uint64_t n = SizeOr0(p);
    std::error_code rm_ec;
    if (fs::remove(p, rm_ec)) {
      ++removed;
      bytes += n;
    } else if (rm_ec) {
      spdlog::error("retention: cannot delete {} of pruned mission {}: {}", p.string(), rec->id, rm_ec.message());
    }
  }
  if (removed > 0) {
    spdlog::warn("retention: deleted {} flight logs ({} bytes) of missions pruned before the server stopped", removed,
                 bytes);
  }
}

void MissionService::Prune(bool at_start) {
  prune_seen_finals_ = registry_->finals();
  if (!RetentionOn()) return;
  // Rounds: the sizes are those at a round's start; the registry's own growth in a round is
  // looked at in the next (a few rounds at most: each removes whole flight logs).
  for (int round = 0; round < 4 && !stop_.load(); ++round) {
    if (PruneRound(at_start && round == 0) == 0 || opt_.retain_bytes == 0) break;
  }
}

std::size_t MissionService::PruneRound(bool announce) {
  const std::vector<std::string> finished = registry_->FinishedOldestFirst();
  const std::uint64_t dir_bytes = opt_.retain_bytes > 0 ? DataDirBytes() : 0;
  const auto keep = static_cast<std::size_t>(std::max<std::int64_t>(opt_.retain_missions, 0));
  // The earliest finished first, until both bounds hold (or no finished mission is left: a
  // running mission's log alone may exceed --retain-bytes; it is never pruned).
  std::vector<std::string> chosen;
  std::uint64_t freed = 0;
  for (const std::string& id : finished) {
    const bool over_count = keep > 0 && finished.size() - chosen.size() > keep;
    const bool over_bytes = opt_.retain_bytes > 0 && dir_bytes - std::min(freed, dir_bytes) > opt_.retain_bytes;
    if (!over_count && !over_bytes) break;
    const fs::path log = LogPathOf(id);
    freed += SizeOr0(log) + SizeOr0(util::TempPathOf(log));
    chosen.push_back(id);
  }
  if (chosen.empty()) return 0;
  const std::string range = chosen.front() + (chosen.size() > 1 ? " .. " + chosen.back() : std::string());
  if (announce) {
    spdlog::warn(
        "retention: the data directory {} ({} finished missions, {} bytes) is over the retention policy ({}): "
        "pruning {} missions ({}, the earliest finished) and {} bytes of their flight logs",
        opt_.data_dir.string(), finished.size(), opt_.retain_bytes > 0 ? dir_bytes : DataDirBytes(), Policy(opt_),
        chosen.size(), range, freed);
  }
  const int delay_ms = TestStepDelayMs();
  std::size_t pruned = 0;
  for (std::size_t b = 0; b < chosen.size() && !stop_.load(); b += kPruneBatch) {
    const auto first = chosen.begin() + static_cast<std::ptrdiff_t>(b);
    const std::vector<std::string> batch(first,
                                         first + static_cast<std::ptrdiff_t>(std::min(kPruneBatch, chosen.size() - b)));
    std::vector<std::string> done;
    try {
      done = registry_->Tombstone(batch, RealNs());
    } catch (const RegistryError& e) {
      if (e.storage()) NoteStorageFailure(e, "pruning " + batch.front());
      spdlog::error("retention: cannot prune {} missions from {}: {}; the next pass tries again", batch.size(),
                    batch.front(), e.what());
      break;
    }
    for (const std::string& id : done) {
      if (delay_ms > 0) std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
      const fs::path log = LogPathOf(id);
      std::error_code ec;
      fs::remove(log, ec);
      if (ec) spdlog::error("retention: cannot delete {}: {} (deleted at the next start)", log.string(), ec.message());
      fs::remove(util::TempPathOf(log), ec);
      ++pruned;
      pruned_total_.fetch_add(1);
    }
  }
  registry_->Checkpoint();
  spdlog::info(
      "retention: pruned {} finished missions ({}) and {} bytes of flight logs ({}); {} finished missions kept", pruned,
      range, freed, Policy(opt_), finished.size() - pruned);
  return pruned;
}

}  // namespace swarm::server
