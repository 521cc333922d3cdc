// The MCAP writer (mcap_writer.hpp).
#include "swarm/flightlog/mcap_writer.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>
#include <utility>

namespace swarm::flightlog::mcap {

Writer::Writer(std::ostream& out, WriterOptions options) : out_(out), opt_(std::move(options)) {
  std::string head(kMagic);
  Append(head, HeaderRecord{opt_.profile, opt_.library});
  Emit(head);
}

void Writer::RequireOpen() const {
  if (closed_) throw std::logic_error("mcap: write after Close()");
}

void Writer::Emit(const std::string& bytes) {
  out_.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out_) throw std::runtime_error("mcap: write failed");
  data_crc_ = Crc32(bytes, data_crc_);
  pos_ += bytes.size();
}

std::uint16_t Writer::AddSchema(std::string_view name, std::string_view encoding, std::string_view data) {
  RequireOpen();
  if (schemas_.size() >= std::numeric_limits<std::uint16_t>::max()) throw std::logic_error("mcap: too many schemas");
  SchemaRecord s{static_cast<std::uint16_t>(schemas_.size() + 1), std::string(name), std::string(encoding),
                 std::string(data)};
  // Straight into the data section: the open chunk is still in memory, so the schema
  // precedes every message that uses it.
  std::string bytes;
  Append(bytes, s);
  Emit(bytes);
  schemas_.push_back(std::move(s));
  return schemas_.back().id;
}

std::uint16_t Writer::AddChannel(std::uint16_t schema_id, std::string_view topic, std::string_view message_encoding,
                                 const StringMap& metadata) {
  RequireOpen();
  if (schema_id > schemas_.size()) throw std::logic_error("mcap: channel of an unknown schema");
  if (channels_.size() > std::numeric_limits<std::uint16_t>::max()) throw std::logic_error("mcap: too many channels");
  ChannelRecord c{static_cast<std::uint16_t>(channels_.size()), schema_id, std::string(topic),
                  std::string(message_encoding), metadata};
  std::string bytes;
  Append(bytes, c);
  Emit(bytes);
  stats_.channel_message_counts[c.id] = 0;
  channels_.push_back(std::move(c));
  return channels_.back().id;
}

void Writer::WriteMessage(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time,
                          std::uint64_t publish_time, std::string_view data) {
  RequireOpen();
  if (channel_id >= channels_.size()) throw std::logic_error("mcap: message on an unknown channel");
  if (chunk_index_.empty()) {
    chunk_start_ = log_time;
    chunk_end_ = log_time;
  }
  chunk_start_ = std::min(chunk_start_, log_time);
  chunk_end_ = std::max(chunk_end_, log_time);
  MessageIndexRecord& index = chunk_index_[channel_id];
  index.channel_id = channel_id;
  index.records.emplace_back(log_time, chunk_.size());
  Append(chunk_, MessageRecord{channel_id, sequence, log_time, publish_time}, data);

  if (stats_.message_count == 0) {
    stats_.message_start_time = log_time;
    stats_.message_end_time = log_time;
  }
  stats_.message_start_time = std::min(stats_.message_start_time, log_time);
  stats_.message_end_time = std::max(stats_.message_end_time, log_time);
  ++stats_.message_count;
  ++stats_.channel_message_counts[channel_id];
  if (chunk_.size() >= opt_.chunk_bytes) FlushChunk();
}

void Writer::FlushChunk() {
  if (chunk_index_.empty()) return;
  ChunkIndexRecord ci;
  ci.message_start_time = chunk_start_;
  ci.message_end_time = chunk_end_;
  ci.chunk_start_offset = pos_;
  ci.compression = "";
  ci.compressed_size = chunk_.size();
  ci.uncompressed_size = chunk_.size();

  std::string bytes;
  Append(bytes, ChunkRecord{chunk_start_, chunk_end_, chunk_.size(), Crc32(chunk_), ""}, chunk_);
  ci.chunk_length = bytes.size();
  for (auto& [channel, index] : chunk_index_) {
    // Readers binary-search an index: in log-time order (stable: equal times keep their order).
    std::stable_sort(index.records.begin(), index.records.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    ci.message_index_offsets[channel] = pos_ + bytes.size();
    Append(bytes, index);
  }
  ci.message_index_length = bytes.size() - ci.chunk_length;
  Emit(bytes);
  chunk_indexes_.push_back(std::move(ci));
  ++stats_.chunk_count;
  chunk_.clear();
  chunk_index_.clear();
}

namespace {

/// Writes record r through emit, and its index (offset and length filled in) to indexes.
template <typename R, typename I, typename Emit>
void EmitIndexed(const R& r, I index, std::uint64_t offset, std::vector<I>& indexes, Emit&& emit) {
  std::string bytes;
  Append(bytes, r);
  index.offset = offset;
  index.length = bytes.size();
  emit(bytes);
  indexes.push_back(std::move(index));
}

}  // namespace

void Writer::WriteAttachment(const AttachmentRecord& a) {
  RequireOpen();
  EmitIndexed(a, AttachmentIndexRecord{0, 0, a.log_time, a.create_time, a.data.size(), a.name, a.media_type}, pos_,
              attachment_indexes_, [this](const std::string& b) { Emit(b); });
  ++stats_.attachment_count;
}

void Writer::WriteMetadata(const MetadataRecord& m) {
  RequireOpen();
  EmitIndexed(m, MetadataIndexRecord{0, 0, m.name}, pos_, metadata_indexes_, [this](const std::string& b) { Emit(b); });
  ++stats_.metadata_count;
}

void Writer::Close() {
  if (closed_) return;
  FlushChunk();
  std::string end;
  Append(end, DataEndRecord{data_crc_});
  Emit(end);

  // The summary section: one group per record type, each located by a summary offset.
  const std::uint64_t summary_start = pos_;
  std::string summary;
  std::vector<SummaryOffsetRecord> groups;
  const auto group = [&](Opcode op, const auto& records) {
    if (records.empty()) return;
    const std::uint64_t start = summary_start + summary.size();
    for (const auto& r : records) Append(summary, r);
    groups.push_back({op, start, summary_start + summary.size() - start});
  };
  group(Opcode::kSchema, schemas_);
  group(Opcode::kChannel, channels_);
  stats_.schema_count = static_cast<std::uint16_t>(schemas_.size());
  stats_.channel_count = static_cast<std::uint32_t>(channels_.size());
  group(Opcode::kStatistics, std::vector<StatisticsRecord>{stats_});
  group(Opcode::kMetadataIndex, metadata_indexes_);
  group(Opcode::kAttachmentIndex, attachment_indexes_);
  group(Opcode::kChunkIndex, chunk_indexes_);

  const std::uint64_t summary_offset_start = summary_start + summary.size();
  for (const auto& g : groups) Append(summary, g);

  // The footer's CRC covers the summary and summary offsets and the footer up to the CRC.
  FooterRecord footer{summary_start, summary_offset_start, 0};
  std::string tail;
  Append(tail, footer);
  const std::size_t crc_covered = tail.size() - sizeof(std::uint32_t);
  footer.summary_crc = Crc32(std::string_view(tail).substr(0, crc_covered), Crc32(summary));
  tail.clear();
  Append(tail, footer);
  tail.append(kMagic);
  Emit(summary + tail);
  out_.flush();
  if (!out_) throw std::runtime_error("mcap: write failed");
  closed_ = true;
}

}  // namespace swarm::flightlog::mcap
