// A small MCAP writer (https://mcap.dev/spec): magic, header, then the data section with
// schemas, channels, attachments, metadata and uncompressed chunks of messages (each chunk
// followed by its message indexes), the data end record, then the summary section (schemas,
// channels, statistics, metadata, attachment and chunk indexes), the summary offsets, the
// footer and the magic again: a reader can seek to any time without scanning the file.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include "swarm/flightlog/mcap_records.hpp"

namespace swarm::flightlog::mcap {

struct WriterOptions {
  std::string profile;                             ///< the header's profile ("" for protobuf)
  std::string library = "swarm_flightlog";         ///< the header's library
  std::size_t chunk_bytes = std::size_t{1} << 20;  ///< a chunk is closed once it is this big
};

/// Writes one MCAP file to a stream. Not thread-safe. Misuse (an unknown schema or channel
/// id, a write after Close()) throws std::logic_error; a stream that fails throws
/// std::runtime_error. The stream's position when the writer is made is the file's start.
class Writer {
 public:
  Writer(std::ostream& out, WriterOptions options = {});  ///< writes the magic and header
  ~Writer() = default;  ///< does not close: a file without Close() has no summary or footer
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  /// A schema; returns its id (1, 2, ...).
  std::uint16_t AddSchema(std::string_view name, std::string_view encoding, std::string_view data);
  /// A channel of the schema (0: no schema); returns its id (0, 1, ...).
  std::uint16_t AddChannel(std::uint16_t schema_id, std::string_view topic, std::string_view message_encoding,
                           const StringMap& metadata = {});
  /// One message into the current chunk. Times are ns (log_time: when it was logged).
  void WriteMessage(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time,
                    std::uint64_t publish_time, std::string_view data);
  void WriteAttachment(const AttachmentRecord& a);
  void WriteMetadata(const MetadataRecord& m);
  /// Closes the last chunk and writes the data end, summary, summary offsets, footer and
  /// magic, then flushes the stream. Idempotent.
  void Close();

  /// Bytes written to the stream so far.
  [[nodiscard]] std::uint64_t bytes_written() const { return pos_; }

 private:
  void Emit(const std::string& bytes);  // to the stream, counted and in the data CRC
  void FlushChunk();
  void RequireOpen() const;

  std::ostream& out_;
  WriterOptions opt_;
  std::uint64_t pos_ = 0;
  std::uint32_t data_crc_ = 0;
  bool closed_ = false;

  std::vector<SchemaRecord> schemas_;
  std::vector<ChannelRecord> channels_;
  std::vector<AttachmentIndexRecord> attachment_indexes_;
  std::vector<MetadataIndexRecord> metadata_indexes_;
  std::vector<ChunkIndexRecord> chunk_indexes_;
  StatisticsRecord stats_;

  // The open chunk: its records, its time range and a message index per channel.
  std::string chunk_;
  std::uint64_t chunk_start_ = 0, chunk_end_ = 0;
  std::map<std::uint16_t, MessageIndexRecord> chunk_index_;
};

}  // namespace swarm::flightlog::mcap
