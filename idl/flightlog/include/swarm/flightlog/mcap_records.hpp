// MCAP records (https://mcap.dev/spec, format version 0): their opcodes, their fields and
// their serialization, one function per record type. Little-endian integers; a String is a
// uint32 byte count and the bytes; a Map or an Array is a uint32 byte count of its entries.
// Every record is opcode (uint8), content length (uint64), content. mcap_writer.hpp puts the
// records together into a file.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace swarm::flightlog::mcap {

/// The 8 bytes at the start and at the end of every MCAP file.
inline constexpr std::string_view kMagic{"\x89MCAP0\r\n", 8};

enum class Opcode : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

/// CRC-32 as zlib's crc32() computes it (polynomial 0xEDB88320, reflected, inverted), which
/// is the CRC the MCAP spec uses. Incremental: Crc32(b, Crc32(a)) == Crc32(a + b).
std::uint32_t Crc32(std::string_view data, std::uint32_t crc = 0);

using StringMap = std::map<std::string, std::string>;

struct HeaderRecord {
  std::string profile;  ///< "" or a well-known profile ("ros1", "ros2", ...)
  std::string library;  ///< the writer, e.g. "swarm_flightlog 0.1"
};

struct FooterRecord {
  std::uint64_t summary_start = 0;         ///< 0: no summary section
  std::uint64_t summary_offset_start = 0;  ///< 0: no summary offset section
  std::uint32_t summary_crc = 0;           ///< 0: not computed
};

struct SchemaRecord {
  std::uint16_t id = 0;  ///< 1..65535 (0 means "no schema" in a channel)
  std::string name;      ///< e.g. "foxglove.FrameTransform"
  std::string encoding;  ///< e.g. "protobuf"
  std::string data;      ///< e.g. a binary FileDescriptorSet
};

struct ChannelRecord {
  std::uint16_t id = 0;
  std::uint16_t schema_id = 0;
  std::string topic;
  std::string message_encoding;  ///< e.g. "protobuf"
  StringMap metadata;
};

/// A message's fields before its data (the data is the rest of the record).
struct MessageRecord {
  std::uint16_t channel_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time = 0;      ///< ns
  std::uint64_t publish_time = 0;  ///< ns
};

struct ChunkRecord {
  std::uint64_t message_start_time = 0;
  std::uint64_t message_end_time = 0;
  std::uint64_t uncompressed_size = 0;
  std::uint32_t uncompressed_crc = 0;
  std::string compression;  ///< "" (none), "lz4" or "zstd"
};

struct MessageIndexRecord {
  std::uint16_t channel_id = 0;
  /// (log_time, offset of the message record in the chunk's uncompressed records)
  std::vector<std::pair<std::uint64_t, std::uint64_t>> records;
};

struct ChunkIndexRecord {
  std::uint64_t message_start_time = 0;
  std::uint64_t message_end_time = 0;
  std::uint64_t chunk_start_offset = 0;                          ///< file offset of the chunk record's opcode
  std::uint64_t chunk_length = 0;                                ///< bytes of the chunk record (opcode included)
  std::map<std::uint16_t, std::uint64_t> message_index_offsets;  ///< channel -> file offset
  std::uint64_t message_index_length = 0;                        ///< bytes of the message index records after it
  std::string compression;
  std::uint64_t compressed_size = 0;
  std::uint64_t uncompressed_size = 0;
};

struct AttachmentRecord {
  std::uint64_t log_time = 0;
  std::uint64_t create_time = 0;
  std::string name;
  std::string media_type;
  std::string data;
};

struct AttachmentIndexRecord {
  std::uint64_t offset = 0;  ///< file offset of the attachment record
  std::uint64_t length = 0;  ///< bytes of the attachment record
  std::uint64_t log_time = 0;
  std::uint64_t create_time = 0;
  std::uint64_t data_size = 0;
  std::string name;
  std::string media_type;
};

struct StatisticsRecord {
  std::uint64_t message_count = 0;
  std::uint16_t schema_count = 0;
  std::uint32_t channel_count = 0;
  std::uint32_t attachment_count = 0;
  std::uint32_t metadata_count = 0;
  std::uint32_t chunk_count = 0;
  std::uint64_t message_start_time = 0;
  std::uint64_t message_end_time = 0;
  std::map<std::uint16_t, std::uint64_t> channel_message_counts;
};

struct MetadataRecord {
  std::string name;
  StringMap metadata;
};

struct MetadataIndexRecord {
  std::uint64_t offset = 0;  ///< file offset of the metadata record
  std::uint64_t length = 0;  ///< bytes of the metadata record
  std::string name;
};

struct SummaryOffsetRecord {
  Opcode group_opcode = Opcode::kSchema;
  std::uint64_t group_start = 0;   ///< file offset of the group's first record
  std::uint64_t group_length = 0;  ///< bytes of the group's records
};

struct DataEndRecord {
  std::uint32_t data_section_crc = 0;  ///< CRC of the file from the magic to this record
};

// Each appends one whole record (opcode, length, content) to out.
void Append(std::string& out, const HeaderRecord& r);
void Append(std::string& out, const FooterRecord& r);
void Append(std::string& out, const SchemaRecord& r);
void Append(std::string& out, const ChannelRecord& r);
void Append(std::string& out, const MessageRecord& r, std::string_view data);
/// The chunk record around `records` (the uncompressed records when compression is "").
void Append(std::string& out, const ChunkRecord& r, std::string_view records);
void Append(std::string& out, const MessageIndexRecord& r);
void Append(std::string& out, const ChunkIndexRecord& r);
/// Computes the record's CRC (of everything in it before the CRC field).
void Append(std::string& out, const AttachmentRecord& r);
void Append(std::string& out, const AttachmentIndexRecord& r);
void Append(std::string& out, const StatisticsRecord& r);
void Append(std::string& out, const MetadataRecord& r);
void Append(std::string& out, const MetadataIndexRecord& r);
void Append(std::string& out, const SummaryOffsetRecord& r);
void Append(std::string& out, const DataEndRecord& r);

}  // namespace swarm::flightlog::mcap
