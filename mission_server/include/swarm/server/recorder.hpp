// Records one mission's telemetry as a flight log (swarm::flightlog, the format swarm_sim
// writes): a header with the effective mission, then every state sample the server accepted
// (with the server's formation error as the "true" error) and events (mission status, agent
// status changes). Flushed to the OS at least every flush_period_s, so a crash of the server
// loses at most that much. Not thread-safe (the service's worker owns it).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include "swarm/flightlog/flightlog.hpp"

namespace swarm::server {

class MissionRecorder {
 public:
  /// Creates (truncates) the log and writes the header. Throws flightlog::FlightLogError.
  MissionRecorder(const std::filesystem::path& file, const flightlog::Header& header, double flush_period_s = 0.5);
  /// Continues the log of a mission after a server restart: every complete record of the
  /// existing file is kept (and passed to `visit`), a message cut short by the crash is
  /// dropped, and new records go after them. A missing or unreadable file starts a new log
  /// with `fallback`. The rewrite goes through file.tmp + rename, so the old log stays intact
  /// until the new one holds everything it held.
  static std::unique_ptr<MissionRecorder> Resume(const std::filesystem::path& file, const flightlog::Header& fallback,
                                                 const std::function<void(const flightlog::Record&)>& visit,
                                                 double flush_period_s = 0.5);
  ~MissionRecorder();
  MissionRecorder(const MissionRecorder&) = delete;
  MissionRecorder& operator=(const MissionRecorder&) = delete;

  /// A write error (disk full, ...) is remembered (error()) and the recorder stops writing;
  /// it never throws, so telemetry keeps flowing to the other consumers.
  void Write(const core::AgentSample& s, const core::Vec3& error_m);
  void Event(double t_s, std::string_view kind, std::string_view detail_json);
  /// Flushes if flush_period_s has passed since the last flush (mono_ns: CLOCK_MONOTONIC).
  void MaybeFlush(std::int64_t mono_ns);
  void Flush();
  void Close();

  [[nodiscard]] const std::filesystem::path& file() const { return file_; }
  [[nodiscard]] std::uint64_t bytes_written() const;
  [[nodiscard]] std::uint64_t records() const { return records_; }
  [[nodiscard]] const std::string& error() const { return error_; }

 private:
  MissionRecorder(const std::filesystem::path& file, double flush_period_s);
  void Fail(const std::exception& e);

  std::filesystem::path file_;
  std::int64_t flush_period_ns_;
  std::int64_t last_flush_ns_ = 0;
  std::unique_ptr<flightlog::Writer> writer_;
  std::uint64_t records_ = 0;
  std::uint64_t base_bytes_ = 0;
  std::string error_;
};

}  // namespace swarm::server
