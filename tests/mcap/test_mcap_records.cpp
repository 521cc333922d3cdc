// The MCAP records one by one (mcap_records.hpp): each serialization equals the bytes the
// spec (https://mcap.dev/spec) lays down, built here field by field with a test-side encoder.
#include <gtest/gtest.h>

#include "mcap_test_reader.hpp"
#include "swarm/flightlog/mcap_records.hpp"

namespace swarm::flightlog::mcap {
namespace {

using mcaptest::BitCrc32;
using mcaptest::Bytes;

template <typename R>
std::string Bytes1(const R& r) {
  std::string out;
  Append(out, r);
  return out;
}

TEST(McapRecords, Crc32IsZlibsAndIncremental) {
  EXPECT_EQ(Crc32("123456789"), 0xCBF43926U);  // the CRC-32 check value
  EXPECT_EQ(Crc32(""), 0U);
  EXPECT_EQ(Crc32("6789", Crc32("12345")), Crc32("123456789"));
  std::string all;
  for (int i = 0; i < 1000; ++i) all.push_back(static_cast<char>(i * 37));
  EXPECT_EQ(Crc32(all), BitCrc32(all));
}

TEST(McapRecords, MagicIsTheSpecs) {
  EXPECT_EQ(kMagic, std::string_view("\x89"
                                     "MCAP0\r\n",
                                     8));
}

TEST(McapRecords, Header) {
  EXPECT_EQ(Bytes1(HeaderRecord{"prof", "lib"}), Bytes().Str("prof").Str("lib").Record(0x01));
  // The length is the content's: 4 + 4 + 4 + 3 bytes, as uint64 little-endian after 0x01.
  EXPECT_EQ(Bytes1(HeaderRecord{"prof", "lib"}).substr(0, 9), std::string("\x01\x0f\0\0\0\0\0\0\0", 9));
}

TEST(McapRecords, Footer) {
  EXPECT_EQ(Bytes1(FooterRecord{0x0102030405060708ULL, 77, 0xDEADBEEFU}),
            Bytes().U64(0x0102030405060708ULL).U64(77).U32(0xDEADBEEFU).Record(0x02));
}

TEST(McapRecords, Schema) {
  const std::string data("\0\x01\x02", 3);
  EXPECT_EQ(Bytes1(SchemaRecord{7, "pkg.Msg", "protobuf", data}),
            Bytes().U16(7).Str("pkg.Msg").Str("protobuf").Str(data).Record(0x03));
}

TEST(McapRecords, ChannelWithMetadataMap) {
  const ChannelRecord c{3, 7, "/agent/1/state", "protobuf", {{"b", "2"}, {"a", "1"}}};
  // The map: its byte length, then the entries (in key order here).
  const std::string entries = Bytes().Str("a").Str("1").Str("b").Str("2").str();
  EXPECT_EQ(Bytes1(c), Bytes().U16(3).U16(7).Str("/agent/1/state").Str("protobuf").Str(entries).Record(0x04));
  EXPECT_EQ(Bytes1(ChannelRecord{0, 0, "/t", "json", {}}),
            Bytes().U16(0).U16(0).Str("/t").Str("json").U32(0).Record(0x04));
}

TEST(McapRecords, MessageDataIsTheRestOfTheRecord) {
  std::string out;
  Append(out, MessageRecord{5, 9, 1000, 999}, "payload");
  EXPECT_EQ(out, Bytes().U16(5).U32(9).U64(1000).U64(999).Raw("payload").Record(0x05));
}

TEST(McapRecords, ChunkRecordsHaveAUint64Length) {
  std::string out;
  Append(out, ChunkRecord{10, 20, 6, 0xABCDU, ""}, "abcdef");
  EXPECT_EQ(out, Bytes().U64(10).U64(20).U64(6).U32(0xABCDU).Str("").U64(6).Raw("abcdef").Record(0x06));
}

TEST(McapRecords, MessageIndexIsAnArrayOfPairs) {
  const MessageIndexRecord m{4, {{100, 0}, {200, 31}}};
  EXPECT_EQ(Bytes1(m), Bytes().U16(4).U32(32).U64(100).U64(0).U64(200).U64(31).Record(0x07));
  EXPECT_EQ(Bytes1(MessageIndexRecord{4, {}}), Bytes().U16(4).U32(0).Record(0x07));
}

TEST(McapRecords, ChunkIndex) {
  ChunkIndexRecord c;
  c.message_start_time = 1;
  c.message_end_time = 2;
  c.chunk_start_offset = 3;
  c.chunk_length = 4;
  c.message_index_offsets = {{1, 50}, {0, 40}};
  c.message_index_length = 5;
  c.compression = "";
  c.compressed_size = 6;
  c.uncompressed_size = 7;
  EXPECT_EQ(
      Bytes1(c),
      Bytes().U64(1).U64(2).U64(3).U64(4).U32(20).U16(0).U64(40).U16(1).U64(50).U64(5).Str("").U64(6).U64(7).Record(
          0x08));
}

TEST(McapRecords, AttachmentEndsWithTheCrcOfItsFields) {
  const AttachmentRecord a{11, 12, "mission.json", "application/json", "{}"};
  Bytes fields;
  fields.U64(11).U64(12).Str("mission.json").Str("application/json").U64(2).Raw("{}");
  EXPECT_EQ(Bytes1(a), Bytes().Raw(fields.str()).U32(BitCrc32(fields.str())).Record(0x09));
}

TEST(McapRecords, AttachmentIndex) {
  EXPECT_EQ(Bytes1(AttachmentIndexRecord{1, 2, 3, 4, 5, "n", "m"}),
            Bytes().U64(1).U64(2).U64(3).U64(4).U64(5).Str("n").Str("m").Record(0x0A));
}

TEST(McapRecords, Statistics) {
  StatisticsRecord s;
  s.message_count = 10;
  s.schema_count = 2;
  s.channel_count = 3;
  s.attachment_count = 1;
  s.metadata_count = 4;
  s.chunk_count = 5;
  s.message_start_time = 100;
  s.message_end_time = 200;
  s.channel_message_counts = {{0, 6}, {2, 4}};
  EXPECT_EQ(
      Bytes1(s),
      Bytes().U64(10).U16(2).U32(3).U32(1).U32(4).U32(5).U64(100).U64(200).U32(20).U16(0).U64(6).U16(2).U64(4).Record(
          0x0B));
}

TEST(McapRecords, MetadataAndItsIndex) {
  const std::string entries = Bytes().Str("k").Str("v").str();
  EXPECT_EQ(Bytes1(MetadataRecord{"swarm.mission", {{"k", "v"}}}),
            Bytes().Str("swarm.mission").Str(entries).Record(0x0C));
  EXPECT_EQ(Bytes1(MetadataIndexRecord{8, 9, "swarm.mission"}),
            Bytes().U64(8).U64(9).Str("swarm.mission").Record(0x0D));
}

TEST(McapRecords, SummaryOffsetAndDataEnd) {
  EXPECT_EQ(Bytes1(SummaryOffsetRecord{Opcode::kChunkIndex, 1000, 64}),
            Bytes().U8(0x08).U64(1000).U64(64).Record(0x0E));
  EXPECT_EQ(Bytes1(DataEndRecord{0x12345678U}), Bytes().U32(0x12345678U).Record(0x0F));
}

}  // namespace
}  // namespace swarm::flightlog::mcap
