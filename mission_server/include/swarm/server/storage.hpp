// The data directory's health (docs/server.md "Storage faults"): whether the server can
// still write its registry and flight logs there. A probe looks at the directory (statvfs:
// read-only flag, free space) and writes a small file into it; a failed registry write says
// the same from the other side. While the storage is not ok the server refuses new missions
// with 503, keeps serving reads and telemetry, and defers the status changes of missions
// already accepted until the directory is writable again.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

namespace swarm::server {

struct StorageStatus {
  enum class State : std::uint8_t { kOk, kFull, kReadOnly, kError };
  State state = State::kOk;
  std::string message;                      ///< what is wrong, naming the directory; "" when ok
  std::optional<std::uint64_t> free_bytes;  ///< available to the server (statvfs f_bavail)
  std::int64_t since_real_ns = 0;           ///< when it entered this state

  [[nodiscard]] bool ok() const { return state == State::kOk; }
};

/// "ok", "full", "read_only", "error".
std::string_view ToString(StorageStatus::State s);
/// The API error code of a storage state: "storage_full", "storage_read_only", "storage_error".
std::string StorageErrorCode(StorageStatus::State s);

/// The state an errno means: ENOSPC, EDQUOT: full; EROFS: read-only; else (EACCES, EIO, ...) error.
StorageStatus::State StateOfErrno(int err);

/// One look at `dir`: statvfs (read-only mount, available space below min_free_bytes) and a
/// 4 KiB file written there and removed (.storage-probe). Never throws.
StorageStatus ProbeStorage(const std::filesystem::path& dir, std::uint64_t min_free_bytes);

}  // namespace swarm::server
