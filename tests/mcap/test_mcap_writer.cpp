// The MCAP writer (mcap_writer.hpp) as a whole file: read back with the test-side record walk
// (mcap_test_reader.hpp), every offset and length of the indexes points at the record it
// names, the CRCs hold, the summary and its statistics count what was written.
#include <gtest/gtest.h>

#include <map>
#include <sstream>

#include "mcap_test_reader.hpp"
#include "swarm/flightlog/mcap_writer.hpp"

namespace swarm::flightlog::mcap {
namespace {

using mcaptest::BitCrc32;
using mcaptest::Fields;
using mcaptest::RawRecord;
using mcaptest::Records;

struct Written {
  std::string file;
  std::map<std::uint16_t, std::vector<std::uint64_t>> times;  // per channel, as written
};

/// Three channels on two schemas, messages over several chunks (small chunk_bytes), an
/// attachment and two metadata records.
Written WriteSample(std::size_t chunk_bytes) {
  std::ostringstream out;
  WriterOptions o;
  o.library = "test";
  o.chunk_bytes = chunk_bytes;
  Writer w(out, o);
  const std::uint16_t s1 = w.AddSchema("a.A", "protobuf", std::string("\x0a\x01x", 3));
  const std::uint16_t s2 = w.AddSchema("b.B", "protobuf", "");
  EXPECT_EQ(s1, 1);
  EXPECT_EQ(s2, 2);
  const std::uint16_t c0 = w.AddChannel(s1, "/x", "protobuf", {{"agent_id", "0"}});
  const std::uint16_t c1 = w.AddChannel(s1, "/y", "protobuf");
  const std::uint16_t c2 = w.AddChannel(s2, "/z", "protobuf");
  w.WriteAttachment({5, 6, "mission.json", "application/json", "{\"a\":1}"});
  w.WriteMetadata({"m1", {{"k", "v"}}});
  Written r;
  for (std::uint64_t i = 0; i < 100; ++i) {
    const std::uint16_t ch = i % 3 == 0 ? c0 : (i % 3 == 1 ? c1 : c2);
    const std::uint64_t t = 1000 + 10 * i;
    w.WriteMessage(ch, static_cast<std::uint32_t>(i), t, t + 1, "msg" + std::to_string(i));
    r.times[ch].push_back(t);
  }
  w.WriteMetadata({"m2", {}});
  w.Close();
  w.Close();  // idempotent
  EXPECT_THROW(w.WriteMessage(c0, 0, 0, 0, ""), std::logic_error);
  r.file = out.str();
  EXPECT_EQ(w.bytes_written(), r.file.size());
  return r;
}

TEST(McapWriter, FileLayoutIndexesAndCrcs) {
  const Written wr = WriteSample(200);
  const std::string& f = wr.file;
  ASSERT_GT(f.size(), 16u);
  ASSERT_EQ(f.substr(0, 8), std::string(kMagic));
  ASSERT_EQ(f.substr(f.size() - 8), std::string(kMagic));

  // Footer: the last record before the closing magic.
  const std::size_t footer_at = f.size() - 8 - (1 + 8 + 20);
  Fields footer(std::string_view(f).substr(footer_at + 9, 20));
  ASSERT_EQ(static_cast<unsigned char>(f[footer_at]), 0x02);
  const std::uint64_t summary_start = footer.U64(), summary_offset_start = footer.U64();
  const std::uint32_t summary_crc = footer.U32();
  EXPECT_EQ(summary_crc, BitCrc32(std::string_view(f).substr(summary_start, footer_at + 9 + 16 - summary_start)));

  // The data section: header first, data end last, its CRC of everything before it.
  const std::vector<RawRecord> data = Records(std::string_view(f).substr(8, summary_start - 8), 8);
  ASSERT_GE(data.size(), 3u);
  EXPECT_EQ(data.front().opcode, 0x01);
  ASSERT_EQ(data.back().opcode, 0x0F);
  EXPECT_EQ(Fields(data.back().content).U32(), BitCrc32(std::string_view(f).substr(0, data.back().offset)));
  std::map<std::uint64_t, const RawRecord*> at;
  for (const auto& r : data) at[r.offset] = &r;

  // Summary offsets: each group covers records of its opcode only.
  const std::vector<RawRecord> summary =
      Records(std::string_view(f).substr(summary_start, summary_offset_start - summary_start), summary_start);
  const std::vector<RawRecord> offsets =
      Records(std::string_view(f).substr(summary_offset_start, footer_at - summary_offset_start), summary_offset_start);
  std::map<int, int> group_records;
  for (const auto& o : offsets) {
    ASSERT_EQ(o.opcode, 0x0E);
    Fields g(o.content);
    const int op = g.U8();
    const std::uint64_t start = g.U64(), len = g.U64();
    for (const auto& r : Records(std::string_view(f).substr(start, len), start)) {
      EXPECT_EQ(r.opcode, op);
      ++group_records[op];
    }
  }
  EXPECT_EQ(group_records[0x03], 2);  // schemas
  EXPECT_EQ(group_records[0x04], 3);  // channels
  EXPECT_EQ(group_records[0x0B], 1);  // statistics
  EXPECT_EQ(group_records[0x0D], 2);  // metadata indexes
  EXPECT_EQ(group_records[0x0A], 1);  // attachment index
  ASSERT_GT(group_records[0x08], 1);  // several chunk indexes
  std::size_t summary_total = 0;
  for (const auto& [op, n] : group_records) summary_total += static_cast<std::size_t>(n);
  EXPECT_EQ(summary_total, summary.size());

  // Every chunk index: the chunk record at its offset, its message indexes after it, and
  // every index entry naming a message record of that channel and time in the chunk.
  std::map<std::uint16_t, std::vector<std::uint64_t>> indexed_times;
  std::uint64_t chunks = 0;
  for (const auto& s : summary) {
    if (s.opcode == 0x0B) {
      Fields st(s.content);
      EXPECT_EQ(st.U64(), 100u);  // messages
      EXPECT_EQ(st.U16(), 2u);    // schemas
      EXPECT_EQ(st.U32(), 3u);    // channels
      EXPECT_EQ(st.U32(), 1u);    // attachments
      EXPECT_EQ(st.U32(), 2u);    // metadata
      const std::uint32_t chunk_count = st.U32();
      EXPECT_EQ(chunk_count, static_cast<std::uint32_t>(group_records[0x08]));
      EXPECT_EQ(st.U64(), 1000u);
      EXPECT_EQ(st.U64(), 1990u);
      const std::string count_map = st.Str();
      Fields counts(count_map);
      std::map<std::uint16_t, std::uint64_t> per;
      while (!counts.done()) {
        const std::uint16_t ch = counts.U16();
        per[ch] = counts.U64();
      }
      EXPECT_EQ(per, (std::map<std::uint16_t, std::uint64_t>{{0, 34}, {1, 33}, {2, 33}}));
    }
    if (s.opcode != 0x08) continue;
    ++chunks;
    Fields ci(s.content);
    const std::uint64_t start_t = ci.U64(), end_t = ci.U64(), chunk_at = ci.U64(), chunk_len = ci.U64();
    const std::string offset_map = ci.Str();
    Fields mio(offset_map);
    const std::uint64_t mi_len = ci.U64();
    EXPECT_EQ(ci.Str(), "");
    const std::uint64_t compressed = ci.U64(), uncompressed = ci.U64();
    ASSERT_TRUE(at.count(chunk_at)) << chunk_at;
    const RawRecord& chunk = *at[chunk_at];
    ASSERT_EQ(chunk.opcode, 0x06);
    EXPECT_EQ(chunk.length, chunk_len);
    Fields c(chunk.content);
    EXPECT_EQ(c.U64(), start_t);
    EXPECT_EQ(c.U64(), end_t);
    EXPECT_EQ(c.U64(), uncompressed);
    const std::uint32_t crc = c.U32();
    EXPECT_EQ(c.Str(), "");
    const std::string records = c.Bytes64();
    EXPECT_EQ(records.size(), compressed);
    EXPECT_EQ(crc, BitCrc32(records));
    std::map<std::uint64_t, RawRecord> in_chunk;
    for (auto& r : Records(records)) in_chunk[r.offset] = r;
    std::uint64_t mi_total = 0;
    while (!mio.done()) {
      const std::uint16_t ch = mio.U16();
      const std::uint64_t off = mio.U64();
      ASSERT_TRUE(at.count(off));
      const RawRecord& mi = *at[off];
      ASSERT_EQ(mi.opcode, 0x07);
      EXPECT_GE(off, chunk_at + chunk_len);
      mi_total += mi.length;
      Fields m(mi.content);
      EXPECT_EQ(m.U16(), ch);
      const std::string entry_array = m.Str();
      Fields entries(entry_array);
      while (!entries.done()) {
        const std::uint64_t t = entries.U64(), rec_off = entries.U64();
        ASSERT_TRUE(in_chunk.count(rec_off)) << rec_off;
        const RawRecord& msg = in_chunk[rec_off];
        ASSERT_EQ(msg.opcode, 0x05);
        Fields mf(msg.content);
        EXPECT_EQ(mf.U16(), ch);
        mf.U32();
        EXPECT_EQ(mf.U64(), t);
        EXPECT_EQ(mf.U64(), t + 1);
        EXPECT_GE(t, start_t);
        EXPECT_LE(t, end_t);
        indexed_times[ch].push_back(t);
      }
    }
    EXPECT_EQ(mi_total, mi_len);
  }
  EXPECT_GT(chunks, 1u);
  EXPECT_EQ(indexed_times, wr.times);  // every message indexed once, in order
}

TEST(McapWriter, SchemasAndChannelsPrecedeTheirMessages) {
  const std::string f = WriteSample(std::size_t{1} << 20).file;
  std::uint64_t footer_at = f.size() - 8 - 29;
  const std::uint64_t summary_start = Fields(std::string_view(f).substr(footer_at + 9)).U64();
  const std::vector<RawRecord> data = Records(std::string_view(f).substr(8, summary_start - 8), 8);
  std::vector<int> ops;
  for (const auto& r : data) ops.push_back(r.opcode);
  // Header, 2 schemas, 3 channels, attachment, 2 metadata, one chunk and its 3 indexes, data end.
  EXPECT_EQ(ops,
            (std::vector<int>{0x01, 0x03, 0x03, 0x04, 0x04, 0x04, 0x09, 0x0C, 0x0C, 0x06, 0x07, 0x07, 0x07, 0x0F}));
}

TEST(McapWriter, EmptyFileHasAValidSummary) {
  std::ostringstream out;
  Writer w(out);
  w.Close();
  const std::string f = out.str();
  EXPECT_EQ(f.substr(0, 8), std::string(kMagic));
  EXPECT_EQ(f.substr(f.size() - 8), std::string(kMagic));
  const std::vector<RawRecord> all = Records(std::string_view(f).substr(8, f.size() - 16), 8);
  ASSERT_GE(all.size(), 4u);
  EXPECT_EQ(all.front().opcode, 0x01);
  EXPECT_EQ(all.back().opcode, 0x02);
}

TEST(McapWriter, Misuse) {
  std::ostringstream out;
  Writer w(out);
  EXPECT_THROW(w.AddChannel(3, "/x", "protobuf"), std::logic_error);  // no schema 3
  EXPECT_THROW(w.WriteMessage(0, 0, 0, 0, ""), std::logic_error);     // no channel 0
  const std::uint16_t c = w.AddChannel(0, "/raw", "json");            // schemaless is allowed
  w.WriteMessage(c, 0, 1, 1, "{}");
  w.Close();
  EXPECT_THROW(w.AddSchema("a", "b", ""), std::logic_error);
}

TEST(McapWriter, AFailingStreamThrows) {
  std::ostringstream out;
  Writer w(out);
  const std::uint16_t c = w.AddChannel(0, "/raw", "json");
  out.setstate(std::ios::badbit);
  w.WriteMessage(c, 0, 1, 1, "{}");  // buffered in the chunk
  EXPECT_THROW(w.Close(), std::runtime_error);
}

}  // namespace
}  // namespace swarm::flightlog::mcap
