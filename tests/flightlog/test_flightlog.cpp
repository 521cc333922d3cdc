// swarm::flightlog: proto conversions, Writer/Reader round trip, truncation and corruption;
// the CSV of agent samples (csv.hpp).
// Tolerances: none; every value must come back bit for bit (doubles are stored as doubles).
#include <google/protobuf/descriptor.h>
#include <google/protobuf/io/zero_copy_stream_impl.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>
#include <google/protobuf/util/delimited_message_util.h>
#include <gtest/gtest.h>
#include <stdlib.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "swarm/flightlog/csv.hpp"
#include "swarm/flightlog/flightlog.hpp"
#include "swarm/flightlog/flightlog.pb.h"
#include "temp_dir.hpp"

namespace fl = swarm::flightlog;
namespace fs = std::filesystem;
using swarm::core::AgentRole;
using swarm::core::AgentSample;
using swarm::core::AgentStatus;
using swarm::core::Vec3;

namespace {

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

template <class V>
bool SameBits(const V& a, const V& b) {
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    if (!SameBits(a[i], b[i])) return false;
  }
  return true;
}

/// Every field of `a` equals `b` bit for bit (so -0.0 and NaN payloads count).
void ExpectSameSample(const AgentSample& a, const AgentSample& b) {
  EXPECT_EQ(a.agent_id, b.agent_id);
  EXPECT_EQ(a.seq, b.seq);
  EXPECT_TRUE(SameBits(a.t_s, b.t_s));
  EXPECT_EQ(a.role, b.role);
  EXPECT_EQ(a.status, b.status);
  EXPECT_EQ(a.leader_id, b.leader_id);
  EXPECT_TRUE(SameBits(a.p_W, b.p_W));
  EXPECT_TRUE(SameBits(a.v_W, b.v_W));
  EXPECT_TRUE(SameBits(a.a_ref_W, b.a_ref_W));
  EXPECT_TRUE(SameBits(a.euler_rad, b.euler_rad));
  EXPECT_TRUE(SameBits(a.yaw_rate_rad_s, b.yaw_rate_rad_s));
  EXPECT_TRUE(SameBits(a.omega_B_rad_s, b.omega_B_rad_s));
  EXPECT_TRUE(SameBits(a.rotor_rad_s, b.rotor_rad_s));
  EXPECT_TRUE(SameBits(a.u, b.u));
  EXPECT_TRUE(SameBits(a.euler_cmd_rad, b.euler_cmd_rad));
  for (std::size_t i = 0; i < a.surface.size(); ++i) EXPECT_TRUE(SameBits(a.surface[i], b.surface[i])) << i;
  EXPECT_TRUE(SameBits(a.p_ref_W, b.p_ref_W));
  EXPECT_TRUE(SameBits(a.error_m, b.error_m));
  EXPECT_EQ(a.rotor_saturated, b.rotor_saturated);
  EXPECT_EQ(a.u_saturated, b.u_saturated);
  EXPECT_EQ(a.leader_samples_rejected, b.leader_samples_rejected);
  EXPECT_EQ(a.avoiding, b.avoiding);
  EXPECT_EQ(a.safety_active, b.safety_active);
  EXPECT_EQ(a.geofence_limited, b.geofence_limited);
  EXPECT_EQ(a.safety_neighbor_id, b.safety_neighbor_id);
}

/// A sample with every field set to a distinct, non-default value derived from k.
AgentSample MakeSample(int k) {
  const double f = 1.0 + 0.001 * k;
  AgentSample s;
  s.agent_id = static_cast<std::uint16_t>(1 + k % 7);
  s.seq = static_cast<std::uint32_t>(1000 + k);
  s.t_s = 0.01 * k + 1.0 / 3.0;
  s.role = k % 2 == 0 ? AgentRole::kFollower : AgentRole::kLeader;
  s.status = k % 3 == 0 ? AgentStatus::kHovering : AgentStatus::kDone;
  s.leader_id = -1 - k;
  s.p_W = Vec3(1.1, -2.2, 3.3) * f;
  s.v_W = Vec3(-0.4, 0.5, -0.6) * f;
  s.a_ref_W = Vec3(0.07, -0.08, 0.09) * f;
  s.euler_rad = Vec3(0.11, -0.12, 3.13) * f;
  s.yaw_rate_rad_s = -0.14 * f;
  s.omega_B_rad_s = Vec3(0.15, 0.16, -0.17) * f;
  s.rotor_rad_s = swarm::core::Vec4(401.0, 402.5, 403.25, 404.125) * f;
  s.u = swarm::core::Vec4(31.4, -0.5, 0.6, -0.07) * f;
  s.euler_cmd_rad = Vec3(0.21, -0.22, 0.23) * f;
  s.surface = {0.31 * f, -0.32 * f, 0.33 * f, -0.34 * f, 0.35 * f, -0.36 * f};
  s.p_ref_W = Vec3(1.0, -2.0, 3.0) * f;
  s.error_m = Vec3(0.1, -0.2, 0.3) * f;
  s.rotor_saturated = true;
  s.u_saturated = k % 2 == 0;
  s.leader_samples_rejected = static_cast<std::uint32_t>(7 + k);
  s.avoiding = k % 2 == 0;
  s.safety_active = k % 2 == 0;
  s.geofence_limited = k % 4 == 0;
  s.safety_neighbor_id = k % 2 == 0 ? 65535 - k : -1;
  return s;
}

fl::Header MakeHeader() {
  fl::Header h;
  h.mission_json = R"({"name":"test","d\u00e9j\u00e0":"vu"})";
  h.dt_s = 0.001;
  h.log_period_s = 0.01;
  h.agent_ids = {0, 1, 2, 65535};
  h.producer = "swarm_sim 0.1";
  return h;
}

std::string ReadAll(const fs::path& p) {
  std::string bytes(fs::file_size(p), '\0');
  std::ifstream in(p, std::ios::binary);
  in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return bytes;
}

void WriteAll(const fs::path& p, std::string_view bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

/// Byte offsets where each message starts (header first), plus the end of the file.
std::vector<std::uint64_t> MessageStarts(const fs::path& p) {
  fl::Reader r(p);
  std::vector<std::uint64_t> starts{0};
  r.ReadHeader();
  starts.push_back(r.offset());
  fl::Record rec;
  while (r.Next(rec)) starts.push_back(r.offset());
  return starts;
}

}  // namespace

TEST(FlightLogProto, RoundTripOfEveryField) {
  const AgentSample s = MakeSample(4);  // even k: every flag true
  const Vec3 te(0.01, -0.02, 0.03);
  fl::pb::StateSample msg;
  fl::ToProto(s, &te, msg);

  // Every field of the schema is set: a field added to the .proto but not to ToProto fails here.
  const auto* d = fl::pb::StateSample::descriptor();
  const auto* refl = fl::pb::StateSample::GetReflection();
  for (int i = 0; i < d->field_count(); ++i) {
    const auto* field = d->field(i);
    if (field->is_repeated()) {
      EXPECT_GT(refl->FieldSize(msg, field), 0) << field->name();
    } else {
      EXPECT_TRUE(refl->HasField(msg, field)) << field->name();
    }
  }

  fl::pb::StateSample parsed;
  ASSERT_TRUE(parsed.ParseFromString(msg.SerializeAsString()));
  std::optional<Vec3> te_back;
  const AgentSample back = fl::FromProto(parsed, &te_back);
  ExpectSameSample(s, back);
  ASSERT_TRUE(te_back.has_value());
  EXPECT_TRUE(SameBits(te, *te_back));

  // Without a true error.
  fl::ToProto(s, nullptr, msg);
  EXPECT_EQ(msg.true_error_m_size(), 0);
  ExpectSameSample(s, fl::FromProto(msg, &te_back));
  EXPECT_FALSE(te_back.has_value());
}

TEST(FlightLogProto, SpecialValuesRoundTripBitForBit) {
  AgentSample s;  // defaults: zeros, leader_id -1
  s.t_s = -0.0;
  s.p_W = Vec3(std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
               -std::numeric_limits<double>::infinity());
  s.v_W = Vec3(std::numeric_limits<double>::denorm_min(), std::numeric_limits<double>::max(), -0.0);
  s.yaw_rate_rad_s = -0.0;
  s.agent_id = 65535;
  s.seq = std::numeric_limits<std::uint32_t>::max();
  s.leader_samples_rejected = std::numeric_limits<std::uint32_t>::max();
  for (const std::int32_t leader :
       {-1, std::numeric_limits<std::int32_t>::min(), std::numeric_limits<std::int32_t>::max(), 0}) {
    s.leader_id = leader;
    fl::pb::StateSample msg, parsed;
    fl::ToProto(s, nullptr, msg);
    ASSERT_TRUE(parsed.ParseFromString(msg.SerializeAsString()));
    ExpectSameSample(s, fl::FromProto(parsed));
  }
}

TEST(FlightLogProto, FromProtoRejectsMalformedSamples) {
  fl::pb::StateSample good;
  fl::ToProto(MakeSample(1), nullptr, good);

  fl::pb::StateSample m = good;
  m.add_p_m(1.0);  // 4 values
  EXPECT_THROW(fl::FromProto(m), fl::FlightLogError);
  m = good;
  m.clear_rotor_rad_s();
  EXPECT_THROW(fl::FromProto(m), fl::FlightLogError);
  m = good;
  m.add_true_error_m(1.0);  // 1 value: neither absent nor a vector
  EXPECT_THROW(fl::FromProto(m), fl::FlightLogError);
  m = good;
  m.set_role(static_cast<fl::pb::Role>(7));
  EXPECT_THROW(fl::FromProto(m), fl::FlightLogError);
  m = good;
  m.set_status(static_cast<fl::pb::Status>(-1));
  EXPECT_THROW(fl::FromProto(m), fl::FlightLogError);
  m = good;
  m.set_agent_id(65536);
  EXPECT_THROW(fl::FromProto(m), fl::FlightLogError);
}

TEST(FlightLog, WriterReaderRoundTrip) {
  swarm::test::TempDir dir("swarm_flightlog");
  const fs::path file = dir.path() / "flight.swarmlog";
  const fl::Header h = MakeHeader();
  {
    fl::Writer w(file);
    w.WriteHeader(h);
    w.WriteEvent(0.0, "mission_start", "{}");
    for (int k = 0; k < 1000; ++k) {
      const Vec3 te(0.001 * k, -0.002 * k, 0.5);
      w.Write(MakeSample(k), k % 10 == 0 ? nullptr : &te);
    }
    w.WriteEvent(9.99, "leader_lost", R"({"agent_id":1,"policy":"hover"})");
  }  // the destructor closes

  fl::Reader r(file);
  const fl::Header& back = r.ReadHeader();
  EXPECT_EQ(back.format_version, fl::kFormatVersion);
  EXPECT_EQ(back.mission_json, h.mission_json);
  EXPECT_EQ(back.dt_s, h.dt_s);
  EXPECT_EQ(back.log_period_s, h.log_period_s);
  EXPECT_EQ(back.agent_ids, h.agent_ids);
  EXPECT_EQ(back.producer, h.producer);
  EXPECT_EQ(&r.ReadHeader(), &back);  // same header on later calls

  fl::Record rec;
  ASSERT_TRUE(r.Next(rec));
  ASSERT_EQ(rec.kind, fl::Record::Kind::kEvent);
  EXPECT_EQ(rec.event.t_s, 0.0);
  EXPECT_EQ(rec.event.kind, "mission_start");
  EXPECT_EQ(rec.event.detail_json, "{}");
  for (int k = 0; k < 1000; ++k) {
    ASSERT_TRUE(r.Next(rec)) << k;
    ASSERT_EQ(rec.kind, fl::Record::Kind::kState);
    ExpectSameSample(MakeSample(k), rec.state.sample);
    if (k % 10 == 0) {
      EXPECT_FALSE(rec.state.true_error_m.has_value());
    } else {
      ASSERT_TRUE(rec.state.true_error_m.has_value());
      EXPECT_TRUE(SameBits(*rec.state.true_error_m, Vec3(0.001 * k, -0.002 * k, 0.5)));
    }
  }
  ASSERT_TRUE(r.Next(rec));
  ASSERT_EQ(rec.kind, fl::Record::Kind::kEvent);
  EXPECT_EQ(rec.event.t_s, 9.99);
  EXPECT_EQ(rec.event.kind, "leader_lost");
  EXPECT_EQ(rec.event.detail_json, R"({"agent_id":1,"policy":"hover"})");
  EXPECT_FALSE(r.Next(rec));
  EXPECT_FALSE(r.Next(rec));
  EXPECT_FALSE(r.truncated());
  EXPECT_EQ(r.offset(), fs::file_size(file));
}

TEST(FlightLog, StreamIsProtobufDelimitedFormat) {
  swarm::test::TempDir dir("swarm_flightlog");
  const fs::path file = dir.path() / "f.swarmlog";
  {
    fl::Writer w(file);
    w.WriteHeader(MakeHeader());
    for (int k = 0; k < 20; ++k) w.Write(MakeSample(k));
    w.WriteEvent(1.0, "abort", R"({"reason":"test"})");
  }
  std::ifstream in(file, std::ios::binary);
  google::protobuf::io::IstreamInputStream zin(&in);
  fl::pb::Header h;
  bool clean_eof = false;
  ASSERT_TRUE(google::protobuf::util::ParseDelimitedFromZeroCopyStream(&h, &zin, &clean_eof));
  EXPECT_EQ(h.producer(), "swarm_sim 0.1");
  int states = 0, events = 0;
  fl::pb::Record rec;
  while (google::protobuf::util::ParseDelimitedFromZeroCopyStream(&rec, &zin, &clean_eof)) {
    states += rec.has_state() ? 1 : 0;
    events += rec.has_event() ? 1 : 0;
  }
  EXPECT_TRUE(clean_eof);
  EXPECT_EQ(states, 20);
  EXPECT_EQ(events, 1);
}

// A crash mid-write leaves a prefix of the last message: the reader returns everything
// before it and reports truncated().
void CheckTruncationAtEveryByte(bool last_is_event) {
  swarm::test::TempDir dir("swarm_flightlog");
  const fs::path full = dir.path() / "full.swarmlog";
  constexpr int kSamples = 5;
  {
    fl::Writer w(full);
    w.WriteHeader(MakeHeader());
    for (int k = 0; k < kSamples; ++k) {
      const Vec3 te(0.1, 0.2, 0.3);
      w.Write(MakeSample(k), &te);
    }
    if (last_is_event) w.WriteEvent(2.5, "status_change", R"({"agent_id":3,"from":"flying","to":"hovering"})");
  }
  const std::string bytes = ReadAll(full);
  const std::vector<std::uint64_t> starts = MessageStarts(full);
  const std::uint64_t last = starts[starts.size() - 2];
  ASSERT_EQ(starts.back(), bytes.size());
  const int before_last = last_is_event ? kSamples : kSamples - 1;

  const fs::path cut = dir.path() / "cut.swarmlog";
  for (std::uint64_t n = last; n < bytes.size(); ++n) {
    WriteAll(cut, std::string_view(bytes).substr(0, n));
    fl::Reader r(cut);
    r.ReadHeader();
    fl::Record rec;
    int read = 0;
    while (r.Next(rec)) {
      ASSERT_EQ(rec.kind, fl::Record::Kind::kState);
      ExpectSameSample(MakeSample(read), rec.state.sample);
      ++read;
    }
    EXPECT_EQ(read, before_last) << "cut at " << n;
    EXPECT_EQ(r.truncated(), n != last) << "cut at " << n;  // at a boundary the file is complete
    EXPECT_EQ(r.offset(), last);
  }
}

TEST(FlightLog, TruncatedLastStateSampleEndsCleanly) { CheckTruncationAtEveryByte(false); }
TEST(FlightLog, TruncatedLastEventEndsCleanly) { CheckTruncationAtEveryByte(true); }

TEST(FlightLog, TruncatedOrEmptyHeaderThrows) {
  swarm::test::TempDir dir("swarm_flightlog");
  const fs::path full = dir.path() / "full.swarmlog";
  {
    fl::Writer w(full);
    w.WriteHeader(MakeHeader());
  }
  const std::string bytes = ReadAll(full);
  const fs::path cut = dir.path() / "cut.swarmlog";
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    WriteAll(cut, std::string_view(bytes).substr(0, n));
    fl::Reader r(cut);
    EXPECT_THROW(r.ReadHeader(), fl::FlightLogError) << n;
  }
}

TEST(FlightLog, GarbageThrowsWithTheByteOffset) {
  swarm::test::TempDir dir("swarm_flightlog");
  const fs::path good = dir.path() / "good.swarmlog";
  {
    fl::Writer w(good);
    w.WriteHeader(MakeHeader());
    for (int k = 0; k < 3; ++k) w.Write(MakeSample(k));
  }
  const std::string bytes = ReadAll(good);
  const std::vector<std::uint64_t> starts = MessageStarts(good);  // header, 3 records, end
  ASSERT_EQ(starts.size(), 5U);
  const fs::path bad = dir.path() / "bad.swarmlog";

  auto expect_error_at = [&](const std::string& content, std::uint64_t offset, const char* what) {
    WriteAll(bad, content);
    fl::Reader r(bad);
    fl::Record rec;
    try {
      r.ReadHeader();
      while (r.Next(rec)) {
      }
      ADD_FAILURE() << what << ": no FlightLogError";
    } catch (const fl::FlightLogError& e) {
      EXPECT_EQ(e.offset(), offset) << what << ": " << e.what();
      EXPECT_NE(std::string(e.what()).find("byte offset " + std::to_string(offset)), std::string::npos) << e.what();
    }
  };

  expect_error_at(std::string(16, '\xff'), 0, "all 0xff");
  expect_error_at("just some text, not a flight log at all", 0, "text");
  expect_error_at(bytes + "\x07garbage", bytes.size(), "complete garbage record");
  expect_error_at(bytes + std::string("\xff\xff\xff\xff\x0f", 5), bytes.size(), "huge size");
  expect_error_at(bytes + std::string("\x40\x07\x07\x07", 4), bytes.size(), "cut garbage");
  std::string flipped = bytes;
  // Records are 128..16383 bytes: a 2-byte size prefix, then the oneof tag. Make that tag
  // field 15 with wire type 7 (which does not exist).
  ASSERT_GT(starts[3] - starts[2], 130U);
  flipped[starts[2] + 2] = '\x7f';
  expect_error_at(flipped, starts[2], "bad tag");
  // A record that parses but holds a 4-vector position.
  fl::pb::Record r4;
  fl::ToProto(MakeSample(0), nullptr, *r4.mutable_state());
  r4.mutable_state()->add_p_m(4.0);
  std::string extra;
  {
    google::protobuf::io::StringOutputStream sout(&extra);
    ASSERT_TRUE(google::protobuf::util::SerializeDelimitedToZeroCopyStream(r4, &sout));
  }
  expect_error_at(bytes + extra, bytes.size(), "wrong vector length");
  // An empty record (neither state nor event).
  expect_error_at(bytes + std::string(1, '\0'), bytes.size(), "empty record");
}

TEST(FlightLog, UnsupportedFormatVersionThrows) {
  swarm::test::TempDir dir("swarm_flightlog");
  const fs::path file = dir.path() / "v2.swarmlog";
  fl::Header h = MakeHeader();
  h.format_version = 2;
  {
    fl::Writer w(file);
    w.WriteHeader(h);
  }
  fl::Reader r(file);
  EXPECT_THROW(r.ReadHeader(), fl::FlightLogError);
}

TEST(FlightLog, FlushHandsDataToTheOs) {
  swarm::test::TempDir dir("swarm_flightlog");
  const fs::path file = dir.path() / "live.swarmlog";
  fl::Writer w(file);
  w.WriteHeader(MakeHeader());
  for (int k = 0; k < 10; ++k) w.Write(MakeSample(k));
  w.Flush();
  EXPECT_EQ(fs::file_size(file), w.bytes_written());
  {  // another reader sees all ten while the writer is still open
    fl::Reader r(file);
    fl::Record rec;
    int n = 0;
    while (r.Next(rec)) ++n;
    EXPECT_EQ(n, 10);
    EXPECT_FALSE(r.truncated());
  }
  w.Close();
  w.Close();  // idempotent
  EXPECT_THROW(w.Write(MakeSample(0)), std::logic_error);
}

TEST(FlightLog, WriterMisuseAndBadInput) {
  swarm::test::TempDir dir("swarm_flightlog");
  EXPECT_THROW(fl::Writer(dir.path() / "no" / "such" / "dir.swarmlog"), fl::FlightLogError);
  EXPECT_THROW(fl::Reader(dir.path() / "missing.swarmlog"), fl::FlightLogError);

  fl::Writer w(dir.path() / "x.swarmlog");
  EXPECT_THROW(w.Write(MakeSample(0)), std::logic_error);
  EXPECT_THROW(w.WriteEvent(0.0, "k", "{}"), std::logic_error);
  fl::Header bad_id = MakeHeader();
  bad_id.agent_ids.push_back(70000);
  EXPECT_THROW(w.WriteHeader(bad_id), std::invalid_argument);
  fl::Header bad_text = MakeHeader();
  bad_text.mission_json = "\xc3\x28";
  EXPECT_THROW(w.WriteHeader(bad_text), std::invalid_argument);
  w.WriteHeader(MakeHeader());
  EXPECT_THROW(w.WriteHeader(MakeHeader()), std::logic_error);
  EXPECT_THROW(w.WriteEvent(0.0, "k", "\xed\xa0\x80"), std::invalid_argument);  // a surrogate
  w.WriteEvent(0.0, "k", "\xf0\x9f\x9a\x81");                                   // U+1F681, fine

  fl::Writer moved = std::move(w);
  moved.Write(MakeSample(1));
  moved.Close();
  fl::Reader r(dir.path() / "x.swarmlog");
  fl::Record rec;
  ASSERT_TRUE(r.Next(rec));
  EXPECT_EQ(rec.event.detail_json, "\xf0\x9f\x9a\x81");
  ASSERT_TRUE(r.Next(rec));
  ExpectSameSample(MakeSample(1), rec.state.sample);
  EXPECT_FALSE(r.Next(rec));
}

// --- CSV ----------------------------------------------------------------------------------

TEST(FlightLogCsv, RoundTripIsExactWithAndWithoutOptionalCells) {
  std::ostringstream out;
  std::vector<fl::CsvRow> in;
  {
    fl::CsvWriter w(out, 0);
    for (int k = 0; k < 20; ++k) {
      fl::CsvRow r;
      r.sample = MakeSample(k);
      if (k % 2 == 0) r.true_error_m = Vec3(1e-17 * k, -0.0, 1.0 / 7.0);
      if (k % 3 == 0) {
        const std::uint64_t base = 0xfedcba9876543210ULL;
        r.mission_id = base + static_cast<unsigned>(k);
        r.stamp_ns = -1'800'000'000'000'000'001LL - k;
      }
      w.Write(r);
      in.push_back(r);
    }
  }
  const std::string text = out.str();
  EXPECT_EQ(text.substr(0, text.find('\n')), fl::CsvHeader());
  EXPECT_EQ(fl::CsvColumns().size(), 57U);
  EXPECT_EQ(fl::CsvColumns()[1], "agent_id");
  std::istringstream back_in(text);
  bool truncated = true;
  const auto back = fl::ReadCsv(back_in, "mem", &truncated);
  EXPECT_FALSE(truncated);
  ASSERT_EQ(back.size(), in.size());
  for (std::size_t i = 0; i < in.size(); ++i) {
    SCOPED_TRACE(i);
    ExpectSameSample(back[i].sample, in[i].sample);
    ASSERT_EQ(back[i].true_error_m.has_value(), in[i].true_error_m.has_value());
    if (in[i].true_error_m) {
      EXPECT_TRUE(SameBits(*back[i].true_error_m, *in[i].true_error_m));
    }
    EXPECT_EQ(back[i].mission_id, in[i].mission_id);
    EXPECT_EQ(back[i].stamp_ns, in[i].stamp_ns);
  }
  // Role and status are text.
  EXPECT_NE(text.find(",follower,hovering,"), std::string::npos);

  // A last line cut short is dropped; the rows before it stay.
  std::istringstream cut(text.substr(0, text.size() - 5));
  const auto rows = fl::ReadCsv(cut, "mem", &truncated);
  EXPECT_TRUE(truncated);
  EXPECT_EQ(rows.size(), in.size() - 1);

  // A file written before the safety filter's four columns reads with them false and -1.
  std::string old;
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    for (int k = 0; k < 4; ++k) line.erase(line.rfind(','));
    old += line + '\n';
  }
  std::istringstream old_in(old);
  const auto old_rows = fl::ReadCsv(old_in, "old.csv");
  ASSERT_EQ(old_rows.size(), in.size());
  for (std::size_t i = 0; i < in.size(); ++i) {
    SCOPED_TRACE(i);
    AgentSample want = in[i].sample;
    want.avoiding = want.safety_active = want.geofence_limited = false;
    want.safety_neighbor_id = -1;
    ExpectSameSample(old_rows[i].sample, want);
  }
}

TEST(FlightLogCsv, MalformedInputThrowsNamingTheLine) {
  std::istringstream bad_header("t_s,agent\n");
  EXPECT_THROW(fl::ReadCsv(bad_header, "x.csv"), std::runtime_error);
  std::ostringstream out;
  {
    fl::CsvWriter w(out);
    fl::CsvRow r;
    r.sample = MakeSample(1);
    w.Write(r);
  }
  std::string text = out.str();
  const std::size_t role = text.find(",leader,");
  ASSERT_NE(role, std::string::npos);
  std::string unknown = text;
  unknown.replace(role, 8, ",admiral,");
  std::istringstream in(unknown);
  try {
    fl::ReadCsv(in, "x.csv");
    ADD_FAILURE() << "no throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("x.csv:2: column role"), std::string::npos) << e.what();
  }
  std::istringstream extra(text.substr(0, text.size() - 1) + ",1\n");
  EXPECT_THROW(fl::ReadCsv(extra, "x.csv"), std::runtime_error);
}

TEST(FlightLogCsv, WriteCsvOfALogHasARowPerStateRecord) {
  swarm::test::TempDir dir("swarm_flightlog");
  const fs::path file = dir.path() / "f.swarmlog";
  {
    fl::Writer w(file);
    w.WriteHeader(MakeHeader());
    const Vec3 truth(0.5, -0.25, 0.125);
    w.Write(MakeSample(0), &truth);
    w.WriteEvent(0.5, "status_change", "{}");
    w.Write(MakeSample(1));
    w.Close();
  }
  fl::Reader r(file);
  std::ostringstream out;
  EXPECT_EQ(fl::WriteCsv(r, out), 2U);
  std::istringstream in(out.str());
  const auto rows = fl::ReadCsv(in, "log");
  ASSERT_EQ(rows.size(), 2U);
  ExpectSameSample(rows[0].sample, MakeSample(0));
  ASSERT_TRUE(rows[0].true_error_m.has_value());
  EXPECT_TRUE(SameBits(*rows[0].true_error_m, Vec3(0.5, -0.25, 0.125)));
  EXPECT_FALSE(rows[1].true_error_m.has_value());
  EXPECT_FALSE(rows[1].mission_id.has_value());
}
