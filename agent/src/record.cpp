#include "swarm/agent/record.hpp"

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace swarm::agent {

SampleRecorder::SampleRecorder(const std::string& path) : out_(path, std::ios::binary | std::ios::trunc) {
  if (!out_) {
    throw std::runtime_error("cannot write record '" + path + "': " + std::strerror(errno));
  }
  // Every row to the file's own buffer at once: a killed agent loses only what the stream
  // had not yet written (a few kB).
  csv_.emplace(out_, 0);
}

SampleRecorder::~SampleRecorder() {
  csv_.reset();  // the buffered rows to the file before it closes
}

void SampleRecorder::Flush() { csv_->Flush(); }

void SampleRecorder::Add(const core::AgentSample& s, std::uint64_t mission_id, std::int64_t stamp_ns) {
  flightlog::CsvRow r;
  r.sample = s;
  r.mission_id = mission_id;
  r.stamp_ns = stamp_ns;
  csv_->Write(r);
}

std::vector<RecordRow> ReadRecord(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read record '" + path + "'");
  std::vector<RecordRow> rows;
  for (const flightlog::CsvRow& r : flightlog::ReadCsv(in, path)) {
    rows.push_back({r.sample, r.mission_id.value_or(0), r.stamp_ns.value_or(0)});
  }
  return rows;
}

}  // namespace swarm::agent
