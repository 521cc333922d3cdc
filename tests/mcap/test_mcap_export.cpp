// A flight log as MCAP (mcap_export.hpp): the channels, times and messages of a small log
// written with flightlog::Writer, decoded with protobuf from the schemas embedded in the file
// (a DescriptorPool built from each FileDescriptorSet alone); cut and corrupt logs.
#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>
#include <google/protobuf/dynamic_message.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "mcap_test_reader.hpp"
#include "swarm/flightlog/flightlog.hpp"
#include "swarm/flightlog/flightlog.pb.h"
#include "swarm/flightlog/foxglove/foxglove.pb.h"
#include "swarm/flightlog/mcap_export.hpp"

namespace swarm::flightlog {
namespace {

namespace fs = std::filesystem;
using mcaptest::Fields;
using mcaptest::RawRecord;
using mcaptest::Records;

struct TempDir {
  fs::path path = fs::temp_directory_path() / ("swarm_mcap_" + std::to_string(::getpid()));
  TempDir() { fs::create_directories(path); }
  ~TempDir() { fs::remove_all(path); }
};

constexpr std::int64_t kStart = 1'700'000'000'123'456'789;

/// Two agents (leader 0, follower 3), 50 ticks at 10 ms, a status event in the middle.
void WriteLog(const fs::path& file, std::int64_t start_ns = kStart) {
  Writer w(file);
  Header h;
  h.mission_json = R"({"name":"t"})";
  h.dt_s = 0.001;
  h.log_period_s = 0.01;
  h.agent_ids = {0, 3};
  h.producer = "test";
  h.start_unix_ns = start_ns;
  w.WriteHeader(h);
  for (int k = 0; k < 50; ++k) {
    for (const int id : {0, 3}) {
      core::AgentSample s;
      s.agent_id = static_cast<std::uint16_t>(id);
      s.seq = static_cast<std::uint32_t>(k);
      s.t_s = 0.01 * k;
      s.role = id == 0 ? core::AgentRole::kLeader : core::AgentRole::kFollower;
      s.status = core::AgentStatus::kFlying;
      s.p_W = {0.1 * k, static_cast<double>(id), 1.0 + 0.01 * k};
      s.euler_rad = {0.01 * k, -0.02 * k, 0.03 * k};
      s.p_ref_W = {0.1 * k, 0, 1};
      const core::Vec3 truth{0.001 * k, 0, 0};
      w.Write(s, &truth);
    }
    if (k == 25) w.WriteEvent(0.25, "status_change", R"({"agent_id":3})");
  }
  w.Close();
}

struct Message {
  std::string topic, schema;
  std::uint64_t log_time = 0;
  std::string data;
};

struct Parsed {
  std::vector<Message> messages;
  std::map<std::string, std::map<std::string, std::string>> metadata;
  std::map<std::string, std::string> attachments;  // name -> media type + " " + data
  std::map<std::string, std::string> schema_data;  // name -> FileDescriptorSet
};

std::map<std::string, std::string> StringMap(const std::string& b) {
  std::map<std::string, std::string> m;
  Fields f(b);
  while (!f.done()) {
    std::string k = f.Str();
    m[k] = f.Str();
  }
  return m;
}

/// The data section's records, chunks opened (uncompressed), in file order.
Parsed Parse(const std::string& f) {
  Parsed p;
  std::map<std::uint16_t, std::string> schema_of;  // schema id -> name
  std::map<std::uint16_t, std::pair<std::string, std::uint16_t>> channels;
  const auto visit = [&](const RawRecord& r, auto& self) -> void {
    Fields c(r.content);
    switch (r.opcode) {
      case 0x03: {
        const std::uint16_t id = c.U16();
        const std::string name = c.Str();
        c.Str();
        p.schema_data[name] = c.Str();
        schema_of[id] = name;
        break;
      }
      case 0x04: {
        const std::uint16_t id = c.U16(), schema = c.U16();
        channels[id] = {c.Str(), schema};
        break;
      }
      case 0x05: {
        const std::uint16_t ch = c.U16();
        c.U32();
        const std::uint64_t t = c.U64();
        EXPECT_EQ(c.U64(), t);  // publish time = log time
        p.messages.push_back({channels.at(ch).first, schema_of.at(channels.at(ch).second), t, c.Rest()});
        break;
      }
      case 0x06: {
        for (int i = 0; i < 3; ++i) c.U64();
        c.U32();
        c.Str();
        for (const auto& inner : Records(c.Bytes64())) self(inner, self);
        break;
      }
      case 0x09: {
        c.U64();
        c.U64();
        const std::string name = c.Str(), type = c.Str();
        p.attachments[name] = type + " " + c.Bytes64();
        break;
      }
      case 0x0C: {
        const std::string name = c.Str();
        p.metadata[name] = StringMap(c.Str());
        break;
      }
      default:
        break;
    }
  };
  const std::uint64_t summary_start = Fields(std::string_view(f).substr(f.size() - 8 - 20)).U64();
  for (const auto& r : Records(std::string_view(f).substr(8, summary_start - 8), 8)) visit(r, visit);
  return p;
}

/// Decodes data as `type` using only the schema's FileDescriptorSet; returns its text form.
std::string DecodeWithSchema(const std::string& set_bytes, const std::string& type, const std::string& data) {
  google::protobuf::FileDescriptorSet set;
  EXPECT_TRUE(set.ParseFromString(set_bytes));
  google::protobuf::DescriptorPool pool;
  for (const auto& file : set.file()) EXPECT_NE(pool.BuildFile(file), nullptr) << file.name();
  const google::protobuf::Descriptor* d = pool.FindMessageTypeByName(type);
  if (d == nullptr) return "<no type " + type + ">";
  google::protobuf::DynamicMessageFactory factory(&pool);
  std::unique_ptr<google::protobuf::Message> m(factory.GetPrototype(d)->New());
  EXPECT_TRUE(m->ParseFromString(data));
  return m->ShortDebugString();
}

std::string Export(const fs::path& log, const McapExportOptions& opt = {}, McapExportResult* result = nullptr) {
  std::ostringstream out;
  const McapExportResult r = WriteMcap(log, out, opt);
  if (result != nullptr) *result = r;
  return out.str();
}

TEST(McapExport, ChannelsTimesAndValues) {
  TempDir dir;
  const fs::path log = dir.path / "f.swarmlog";
  WriteLog(log);
  McapExportResult res;
  const Parsed p = Parse(Export(log, {}, &res));
  EXPECT_EQ(res.state_records, 100u);
  EXPECT_EQ(res.events, 1u);
  EXPECT_EQ(res.messages, 100u * 2 + 1 + 1);
  EXPECT_FALSE(res.truncated);

  std::map<std::string, int> per_topic;
  for (const auto& m : p.messages) ++per_topic[m.topic];
  EXPECT_EQ(per_topic, (std::map<std::string, int>{{"/agent/0/state", 50},
                                                   {"/agent/0/tf", 50},
                                                   {"/agent/3/state", 50},
                                                   {"/agent/3/tf", 50},
                                                   {"/events", 1},
                                                   {"/scene", 1}}));
  int k3 = 0;
  for (const auto& m : p.messages) {
    if (m.topic == "/agent/3/state") {
      pb::StateSample s;
      ASSERT_TRUE(s.ParseFromString(m.data));
      EXPECT_EQ(m.schema, "swarm.flightlog.pb.StateSample");
      EXPECT_EQ(s.agent_id(), 3u);
      EXPECT_EQ(s.seq(), static_cast<std::uint32_t>(k3));
      EXPECT_EQ(m.log_time, static_cast<std::uint64_t>(kStart + std::llround(0.01 * k3 * 1e9)));
      EXPECT_EQ(s.p_m(0), 0.1 * k3);
      ASSERT_EQ(s.true_error_m_size(), 3);
      EXPECT_EQ(s.true_error_m(0), 0.001 * k3);
      ++k3;
    }
    if (m.topic == "/agent/0/tf") {
      foxglove::FrameTransform tf;
      ASSERT_TRUE(tf.ParseFromString(m.data));
      EXPECT_EQ(m.schema, "foxglove.FrameTransform");
      EXPECT_EQ(tf.parent_frame_id(), "world");
      EXPECT_EQ(tf.child_frame_id(), "agent_0");
      EXPECT_EQ(static_cast<std::uint64_t>(tf.timestamp().seconds()) * 1000000000U +
                    static_cast<std::uint64_t>(tf.timestamp().nanos()),
                m.log_time);
      // The rotation maps body axes to world axes as R = Rz(psi) Ry(theta) Rx(phi) does.
      const double k = static_cast<double>((m.log_time - static_cast<std::uint64_t>(kStart)) / 10'000'000U);
      const double phi = 0.01 * k, theta = -0.02 * k, psi = 0.03 * k;
      const Eigen::Matrix3d r =
          (Eigen::AngleAxisd(psi, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitY()) *
           Eigen::AngleAxisd(phi, Eigen::Vector3d::UnitX()))
              .toRotationMatrix();
      const Eigen::Quaterniond q(tf.rotation().w(), tf.rotation().x(), tf.rotation().y(), tf.rotation().z());
      EXPECT_LT((q.toRotationMatrix() - r).norm(), 1e-12);
      EXPECT_EQ(tf.translation().x(), 0.1 * k);
    }
    if (m.topic == "/scene") {
      foxglove::SceneUpdate u;
      ASSERT_TRUE(u.ParseFromString(m.data));
      ASSERT_EQ(u.entities_size(), 3);  // two quadrotors and the leader's path
      EXPECT_EQ(u.entities(0).frame_id(), "agent_0");
      EXPECT_TRUE(u.entities(0).frame_locked());
      EXPECT_EQ(u.entities(2).id(), "leader/reference_path");
      ASSERT_EQ(u.entities(2).lines_size(), 1);
      EXPECT_EQ(u.entities(2).lines(0).points_size(), 50);
      EXPECT_EQ(u.entities(2).lines(0).points(49).x(), 0.1 * 49);
      EXPECT_EQ(m.log_time, static_cast<std::uint64_t>(kStart));
    }
    if (m.topic == "/events") {
      pb::Event e;
      ASSERT_TRUE(e.ParseFromString(m.data));
      EXPECT_EQ(e.kind(), "status_change");
      EXPECT_EQ(m.log_time, static_cast<std::uint64_t>(kStart + 250'000'000));
    }
  }
  EXPECT_EQ(k3, 50);
  EXPECT_EQ(p.attachments.at("mission.json"), R"(application/json {"name":"t"})");
  EXPECT_EQ(p.metadata.at("swarm.flightlog").at("start_unix_ns"), std::to_string(kStart));
  EXPECT_EQ(p.metadata.at("swarm.flightlog").at("agent_ids"), "0,3");
  EXPECT_EQ(p.metadata.at("swarm.events").size(), 1u);
  EXPECT_EQ(p.metadata.at("swarm.export").at("source_truncated"), "false");
}

TEST(McapExport, SchemasAreSelfContainedFileDescriptorSets) {
  TempDir dir;
  const fs::path log = dir.path / "f.swarmlog";
  WriteLog(log);
  const Parsed p = Parse(Export(log));
  ASSERT_EQ(p.schema_data.size(), 4u);
  for (const auto& m : p.messages) {
    const std::string text = DecodeWithSchema(p.schema_data.at(m.schema), m.schema, m.data);
    EXPECT_EQ(text.find("<no type"), std::string::npos) << text;
    if (m.topic == "/agent/0/tf") {
      EXPECT_NE(text.find("child_frame_id: \"agent_0\""), std::string::npos) << text;
    }
  }
  // FrameTransform's set carries google/protobuf/timestamp.proto, which it imports.
  google::protobuf::FileDescriptorSet set;
  ASSERT_TRUE(set.ParseFromString(p.schema_data.at("foxglove.FrameTransform")));
  std::vector<std::string> files;
  for (const auto& f : set.file()) files.push_back(f.name());
  EXPECT_EQ(files, (std::vector<std::string>{"google/protobuf/duration.proto", "google/protobuf/timestamp.proto",
                                             "foxglove/foxglove.proto"}));
}

TEST(McapExport, StartTimeOptionAndExtraMetadata) {
  TempDir dir;
  const fs::path log = dir.path / "f.swarmlog";
  WriteLog(log, 0);
  McapExportOptions o;
  o.start_unix_ns = 5'000'000'000;
  o.metadata.push_back({"swarm.mission", {{"id", "m-000001"}}});
  const Parsed p = Parse(Export(log, o));
  EXPECT_EQ(p.messages.front().log_time, 5'000'000'000u);
  EXPECT_EQ(p.metadata.at("swarm.mission").at("id"), "m-000001");
  // Without a start time, times are mission times.
  EXPECT_EQ(Parse(Export(log)).messages.back().log_time, static_cast<std::uint64_t>(std::llround(0.49 * 1e9)));
}

TEST(McapExport, CutLogEndsAtTheCutCorruptLogThrows) {
  TempDir dir;
  const fs::path log = dir.path / "f.swarmlog";
  WriteLog(log);
  std::ifstream in(log, std::ios::binary);
  std::ostringstream all;
  all << in.rdbuf();
  const std::string bytes = all.str();
  const fs::path cut = dir.path / "cut.swarmlog";
  std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  McapExportResult res;
  const Parsed p = Parse(Export(cut, {}, &res));
  EXPECT_TRUE(res.truncated);
  EXPECT_GT(res.state_records, 10u);
  EXPECT_LT(res.state_records, 100u);
  EXPECT_EQ(p.metadata.at("swarm.export").at("source_truncated"), "true");

  const fs::path text = dir.path / "text.swarmlog";
  std::ofstream(text) << "not a flight log at all, just some text\n";
  std::ostringstream sink;
  EXPECT_THROW(WriteMcap(text, sink), FlightLogError);
  EXPECT_THROW(WriteMcap(dir.path / "missing.swarmlog", sink), FlightLogError);
}

}  // namespace
}  // namespace swarm::flightlog
