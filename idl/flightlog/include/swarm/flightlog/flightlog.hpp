// Flight log codec (idl/flightlog/flightlog.proto, format version 1): a length-delimited
// protobuf stream, one Header then Records (state samples and events). This header has no
// protobuf types in it; include "swarm/flightlog/flightlog.pb.h" only to use ToProto/FromProto.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "swarm/core/agent_sample.hpp"
#include "swarm/core/types.hpp"

namespace swarm::flightlog {

namespace pb {
class StateSample;  // generated from flightlog.proto
}

inline constexpr std::uint32_t kFormatVersion = 1;
/// Largest message a writer writes or a reader accepts (a varint size above it is corruption).
inline constexpr std::uint32_t kMaxMessageBytes = std::uint32_t{64} << 20;

/// A corrupt or unreadable log, or a failed write. `offset` is the byte offset in the file
/// of the message (or size prefix) at fault; for a failed open it is 0.
class FlightLogError : public std::runtime_error {
 public:
  FlightLogError(const std::string& message, std::uint64_t offset);
  [[nodiscard]] std::uint64_t offset() const { return offset_; }

 private:
  std::uint64_t offset_;
};

struct Header {
  std::uint32_t format_version = kFormatVersion;
  std::string mission_json;        ///< the effective mission, core::ToJson(Mission).dump()
  double dt_s = 0.0;               ///< control / integration period
  double log_period_s = 0.0;       ///< period of the state records, per agent
  std::vector<int> agent_ids;      ///< leader first, then slots in order; each in 0..65535
  std::string producer;            ///< "swarm_sim 0.1", "swarm_server 0.1", ...
  std::int64_t start_unix_ns = 0;  ///< CLOCK_REALTIME of mission time 0 [ns]; 0: unknown
};

/// Something that happened (status change, leader lost, abort, ...).
struct Event {
  double t_s = 0.0;         ///< mission time
  std::string kind;         ///< short machine-readable name, e.g. "leader_lost"
  std::string detail_json;  ///< a JSON document, may be empty
};

struct StateRecord {
  core::AgentSample sample{};
  /// Error against the true leader state (only a simulator knows it).
  std::optional<core::Vec3> true_error_m;
};

struct Record {
  enum class Kind : std::uint8_t { kState, kEvent };
  Kind kind = Kind::kState;
  StateRecord state{};  ///< valid when kind == kState
  Event event{};        ///< valid when kind == kEvent
};

/// Writes a flight log. Not thread-safe. Write errors (disk full, ...) throw FlightLogError;
/// misuse (a record before the header, a second header) throws std::logic_error; text that
/// is not UTF-8, or an agent id outside 0..65535, throws std::invalid_argument.
class Writer {
 public:
  /// Creates (truncates) the file; throws FlightLogError if it cannot be opened.
  explicit Writer(const std::filesystem::path& file);
  ~Writer();  ///< flushes and closes; never throws (call Close() to see errors)
  Writer(Writer&&) noexcept;
  Writer& operator=(Writer&&) noexcept;
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  /// Must be the first call, exactly once.
  void WriteHeader(const Header& h);
  /// One state record; true_error_m may be null (unknown).
  void Write(const core::AgentSample& s, const core::Vec3* true_error_m = nullptr);
  void WriteEvent(double t_s, std::string_view kind, std::string_view detail_json);
  /// Hands everything written so far to the OS: a crash of this process after Flush()
  /// loses nothing written before it (a partial last message is read as truncation).
  void Flush();
  /// Flushes and closes; further writes throw std::logic_error. Idempotent.
  void Close();
  /// Bytes written so far (including what is still buffered).
  [[nodiscard]] std::uint64_t bytes_written() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Reads a flight log written by Writer (or by any SerializeDelimitedToOstream producer).
class Reader {
 public:
  /// Throws FlightLogError if the file cannot be opened.
  explicit Reader(const std::filesystem::path& file);
  ~Reader();
  Reader(Reader&&) noexcept;
  Reader& operator=(Reader&&) noexcept;
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  /// Reads and returns the header (later calls return the same one). Throws FlightLogError
  /// for an empty, truncated or corrupt header or an unsupported format_version.
  const Header& ReadHeader();
  /// The next record (reads the header first if needed). Returns false at the end of the
  /// stream; a truncated final message (a crash mid-write) also ends it, with truncated()
  /// set. A corrupt message throws FlightLogError with its byte offset.
  bool Next(Record& out);
  /// True once reading stopped at a truncated final message.
  [[nodiscard]] bool truncated() const;
  /// Byte offset of the next message to read (after the end: the clean end of the data).
  [[nodiscard]] std::uint64_t offset() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// AgentSample (and the truth error, if known) -> proto StateSample. Clears `out` first.
void ToProto(const core::AgentSample& s, const core::Vec3* true_error_m, pb::StateSample& out);
/// Proto StateSample -> AgentSample; `true_error_m` (if not null) gets the truth error or
/// nullopt. Throws FlightLogError (offset 0) for a vector of the wrong length, an unknown
/// role/status or an agent id above 65535.
core::AgentSample FromProto(const pb::StateSample& in, std::optional<core::Vec3>* true_error_m = nullptr);

}  // namespace swarm::flightlog
