// MCAP record serialization (mcap_records.hpp).
#include "swarm/flightlog/mcap_records.hpp"

#include <array>
#include <cstddef>
#include <stdexcept>

namespace swarm::flightlog::mcap {

namespace {

constexpr std::array<std::uint32_t, 256> MakeCrcTable() {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1U) != 0 ? 0xEDB88320U ^ (c >> 1) : c >> 1;
    t[i] = c;
  }
  return t;
}

constexpr std::array<std::uint32_t, 256> kCrcTable = MakeCrcTable();

template <typename T>
void Put(std::string& out, T v) {
  for (std::size_t i = 0; i < sizeof(T); ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFFU));
}

std::uint32_t Size32(std::size_t n) {
  if (n > 0xFFFFFFFFU) throw std::length_error("mcap: a string, map or array above 4 GiB");
  return static_cast<std::uint32_t>(n);
}

void PutString(std::string& out, std::string_view s) {
  Put(out, Size32(s.size()));
  out.append(s);
}

void PutStringMap(std::string& out, const StringMap& m) {
  std::string entries;
  for (const auto& [k, v] : m) {
    PutString(entries, k);
    PutString(entries, v);
  }
  PutString(out, entries);
}

void PutU16U64Map(std::string& out, const std::map<std::uint16_t, std::uint64_t>& m) {
  Put(out, Size32(m.size() * (2 + 8)));
  for (const auto& [k, v] : m) {
    Put(out, k);
    Put(out, v);
  }
}

/// Opcode and the content length, then the content.
void PutRecord(std::string& out, Opcode op, std::string_view content) {
  out.push_back(static_cast<char>(op));
  Put(out, static_cast<std::uint64_t>(content.size()));
  out.append(content);
}

}  // namespace

std::uint32_t Crc32(std::string_view data, std::uint32_t crc) {
  crc = ~crc;
  for (const char ch : data) crc = kCrcTable[(crc ^ static_cast<unsigned char>(ch)) & 0xFFU] ^ (crc >> 8);
  return ~crc;
}

void Append(std::string& out, const HeaderRecord& r) {
  std::string c;
  PutString(c, r.profile);
  PutString(c, r.library);
  PutRecord(out, Opcode::kHeader, c);
}

void Append(std::string& out, const FooterRecord& r) {
  std::string c;
  Put(c, r.summary_start);
  Put(c, r.summary_offset_start);
  Put(c, r.summary_crc);
  PutRecord(out, Opcode::kFooter, c);
}

void Append(std::string& out, const SchemaRecord& r) {
  std::string c;
  Put(c, r.id);
  PutString(c, r.name);
  PutString(c, r.encoding);
  PutString(c, r.data);  // Bytes with a uint32 length, like a String
  PutRecord(out, Opcode::kSchema, c);
}

void Append(std::string& out, const ChannelRecord& r) {
  std::string c;
  Put(c, r.id);
  Put(c, r.schema_id);
  PutString(c, r.topic);
  PutString(c, r.message_encoding);
  PutStringMap(c, r.metadata);
  PutRecord(out, Opcode::kChannel, c);
}

void Append(std::string& out, const MessageRecord& r, std::string_view data) {
  std::string c;
  c.reserve(2 + 4 + 8 + 8 + data.size());
  Put(c, r.channel_id);
  Put(c, r.sequence);
  Put(c, r.log_time);
  Put(c, r.publish_time);
  c.append(data);
  PutRecord(out, Opcode::kMessage, c);
}

void Append(std::string& out, const ChunkRecord& r, std::string_view records) {
  std::string c;
  c.reserve(8 * 3 + 4 + 4 + r.compression.size() + 8 + records.size());
  Put(c, r.message_start_time);
  Put(c, r.message_end_time);
  Put(c, r.uncompressed_size);
  Put(c, r.uncompressed_crc);
  PutString(c, r.compression);
  Put(c, static_cast<std::uint64_t>(records.size()));  // Bytes with a uint64 length
  c.append(records);
  PutRecord(out, Opcode::kChunk, c);
}

void Append(std::string& out, const MessageIndexRecord& r) {
  std::string c;
  Put(c, r.channel_id);
  Put(c, Size32(r.records.size() * 16));
  for (const auto& [time, offset] : r.records) {
    Put(c, time);
    Put(c, offset);
  }
  PutRecord(out, Opcode::kMessageIndex, c);
}

void Append(std::string& out, const ChunkIndexRecord& r) {
  std::string c;
  Put(c, r.message_start_time);
  Put(c, r.message_end_time);
  Put(c, r.chunk_start_offset);
  Put(c, r.chunk_length);
  PutU16U64Map(c, r.message_index_offsets);
  Put(c, r.message_index_length);
  PutString(c, r.compression);
  Put(c, r.compressed_size);
  Put(c, r.uncompressed_size);
  PutRecord(out, Opcode::kChunkIndex, c);
}

void Append(std::string& out, const AttachmentRecord& r) {
  std::string c;
  Put(c, r.log_time);
  Put(c, r.create_time);
  PutString(c, r.name);
  PutString(c, r.media_type);
  Put(c, static_cast<std::uint64_t>(r.data.size()));  // Bytes with a uint64 length
  c.append(r.data);
  Put(c, Crc32(c));
  PutRecord(out, Opcode::kAttachment, c);
}

void Append(std::string& out, const AttachmentIndexRecord& r) {
  std::string c;
  Put(c, r.offset);
  Put(c, r.length);
  Put(c, r.log_time);
  Put(c, r.create_time);
  Put(c, r.data_size);
  PutString(c, r.name);
  PutString(c, r.media_type);
  PutRecord(out, Opcode::kAttachmentIndex, c);
}

void Append(std::string& out, const StatisticsRecord& r) {
  std::string c;
  Put(c, r.message_count);
  Put(c, r.schema_count);
  Put(c, r.channel_count);
  Put(c, r.attachment_count);
  Put(c, r.metadata_count);
  Put(c, r.chunk_count);
  Put(c, r.message_start_time);
  Put(c, r.message_end_time);
  PutU16U64Map(c, r.channel_message_counts);
  PutRecord(out, Opcode::kStatistics, c);
}

void Append(std::string& out, const MetadataRecord& r) {
  std::string c;
  PutString(c, r.name);
  PutStringMap(c, r.metadata);
  PutRecord(out, Opcode::kMetadata, c);
}

void Append(std::string& out, const MetadataIndexRecord& r) {
  std::string c;
  Put(c, r.offset);
  Put(c, r.length);
  PutString(c, r.name);
  PutRecord(out, Opcode::kMetadataIndex, c);
}

void Append(std::string& out, const SummaryOffsetRecord& r) {
  std::string c;
  Put(c, static_cast<std::uint8_t>(r.group_opcode));
  Put(c, r.group_start);
  Put(c, r.group_length);
  PutRecord(out, Opcode::kSummaryOffset, c);
}

void Append(std::string& out, const DataEndRecord& r) {
  std::string c;
  Put(c, r.data_section_crc);
  PutRecord(out, Opcode::kDataEnd, c);
}

}  // namespace swarm::flightlog::mcap
