#include "swarm/server/recorder.hpp"

#include <spdlog/spdlog.h>

#include <system_error>

#include "swarm/server/time_util.hpp"
#include "swarm/util/atomic_file.hpp"

namespace swarm::server {

namespace fs = std::filesystem;

MissionRecorder::MissionRecorder(const fs::path& file, double flush_period_s)
    : file_(file), flush_period_ns_(static_cast<std::int64_t>(flush_period_s * 1e9)), last_flush_ns_(MonoNs()) {}

MissionRecorder::MissionRecorder(const fs::path& file, const flightlog::Header& header, double flush_period_s)
    : MissionRecorder(file, flush_period_s) {
  if (file.has_parent_path()) fs::create_directories(file.parent_path());
  writer_ = std::make_unique<flightlog::Writer>(file);
  writer_->WriteHeader(header);
  writer_->Flush();
}

std::unique_ptr<MissionRecorder> MissionRecorder::Resume(const fs::path& file, const flightlog::Header& fallback,
                                                         const std::function<void(const flightlog::Record&)>& visit,
                                                         double flush_period_s) {
  std::error_code ec;
  if (!fs::exists(file, ec)) return std::make_unique<MissionRecorder>(file, fallback, flush_period_s);
  std::unique_ptr<MissionRecorder> r(new MissionRecorder(file, flush_period_s));
  flightlog::Reader in(file);
  flightlog::Header h;
  try {
    h = in.ReadHeader();
  } catch (const flightlog::FlightLogError& e) {
    spdlog::warn("recorder: {}: unreadable header ({}); starting a new log", file.string(), e.what());
    return std::make_unique<MissionRecorder>(file, fallback, flush_period_s);
  }
  // The records read back are written to a new log that replaces the old one; the writer
  // stays open on it and the mission's next records follow.
  util::ReplaceAtomically(file, [&](const fs::path& tmp) {
    r->writer_ = std::make_unique<flightlog::Writer>(tmp);
    r->writer_->WriteHeader(h);
    flightlog::Record rec;
    try {
      while (in.Next(rec)) {
        if (rec.kind == flightlog::Record::Kind::kState) {
          const core::Vec3 e = rec.state.true_error_m.value_or(rec.state.sample.error_m);
          r->writer_->Write(rec.state.sample, &e);
        } else {
          r->writer_->WriteEvent(rec.event.t_s, rec.event.kind, rec.event.detail_json);
        }
        ++r->records_;
        if (visit) visit(rec);
      }
    } catch (const flightlog::FlightLogError& e) {
      // A corrupt message: keep what came before it (a crash mid-write only truncates).
      spdlog::warn("recorder: {}: {} at byte {}; keeping the {} records before it", file.string(), e.what(), e.offset(),
                   r->records_);
    }
    r->writer_->Flush();
  });
  return r;
}

MissionRecorder::~MissionRecorder() { Close(); }

void MissionRecorder::Fail(const std::exception& e) {
  if (error_.empty()) {
    error_ = e.what();
    spdlog::error("recorder: {}: {}; recording of this mission stops", file_.string(), error_);
  }
  if (writer_) {
    base_bytes_ = writer_->bytes_written();
    writer_.reset();
  }
}

void MissionRecorder::Write(const core::AgentSample& s, const core::Vec3& error_m) {
  if (!writer_) return;
  try {
    writer_->Write(s, &error_m);
    ++records_;
  } catch (const std::exception& e) {
    Fail(e);
  }
}

void MissionRecorder::Event(double t_s, std::string_view kind, std::string_view detail_json) {
  if (!writer_) return;
  try {
    writer_->WriteEvent(t_s, kind, detail_json);
    ++records_;
  } catch (const std::exception& e) {
    Fail(e);
  }
}

void MissionRecorder::MaybeFlush(std::int64_t mono_ns) {
  if (mono_ns - last_flush_ns_ >= flush_period_ns_) Flush();
}

void MissionRecorder::Flush() {
  last_flush_ns_ = MonoNs();
  if (!writer_) return;
  try {
    writer_->Flush();
  } catch (const std::exception& e) {
    Fail(e);
  }
}

void MissionRecorder::Close() {
  if (!writer_) return;
  try {
    writer_->Close();
    base_bytes_ = writer_->bytes_written();
  } catch (const std::exception& e) {
    Fail(e);
  }
  writer_.reset();
}

std::uint64_t MissionRecorder::bytes_written() const { return writer_ ? writer_->bytes_written() : base_bytes_; }

}  // namespace swarm::server
