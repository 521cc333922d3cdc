// IDL <-> core conversions (docs/STYLE.md 9: free functions with round-trip tests), the
// CDR wire format of the generated types, and the CSV record. Exact equality throughout:
// conversions copy doubles, nothing may change a bit.
#include <fastdds/rtps/common/SerializedPayload.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <vector>

#include "swarm/agent/record.hpp"
#include "swarm/dds/convert.hpp"
#include "swarm/dds/endpoint.hpp"
#include "swarm/dds/health_json.hpp"
#include "swarm/dds/qos.hpp"
#include "swarm/idl/swarmPubSubTypes.h"

namespace swarm::dds {
namespace {

core::AgentSample RandomSample(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-100.0, 100.0);
  core::AgentSample s;
  s.agent_id = static_cast<std::uint16_t>(rng() % 65536);
  s.seq = static_cast<std::uint32_t>(rng());
  s.t_s = std::abs(u(rng));
  s.role = static_cast<core::AgentRole>(rng() % 3);
  s.status = static_cast<core::AgentStatus>(rng() % 6);
  s.leader_id = static_cast<std::int32_t>(rng() % 300) - 1;
  s.p_W = {u(rng), u(rng), u(rng)};
  s.v_W = {u(rng), u(rng), u(rng)};
  s.a_ref_W = {u(rng), u(rng), u(rng)};
  s.euler_rad = {u(rng), u(rng), u(rng)};
  s.yaw_rate_rad_s = u(rng);
  s.omega_B_rad_s = {u(rng), u(rng), u(rng)};
  s.rotor_rad_s = {u(rng), u(rng), u(rng), u(rng)};
  s.u = {u(rng), u(rng), u(rng), u(rng)};
  s.euler_cmd_rad = {u(rng), u(rng), u(rng)};
  for (double& x : s.surface) x = u(rng);
  s.p_ref_W = {u(rng), u(rng), u(rng)};
  s.error_m = {u(rng), u(rng), u(rng)};
  s.rotor_saturated = (rng() & 1) != 0;
  s.u_saturated = (rng() & 2) != 0;
  s.avoiding = (rng() & 4) != 0;
  s.safety_active = (rng() & 8) != 0;
  s.geofence_limited = (rng() & 16) != 0;
  s.safety_neighbor_id = static_cast<std::int32_t>(rng() % 65537) - 1;
  s.leader_samples_rejected = static_cast<std::uint32_t>(rng());
  return s;
}

/// Serializes with the generated type support and reads it back (the bytes on the wire).
template <typename PubSub, typename T>
T ThroughCdr(const T& in) {
  PubSub ts;
  const auto size = ts.getSerializedSizeProvider(const_cast<T*>(&in))();
  eprosima::fastrtps::rtps::SerializedPayload_t payload(size);
  EXPECT_TRUE(ts.serialize(const_cast<T*>(&in), &payload));
  T out;
  EXPECT_TRUE(ts.deserialize(&payload, &out));
  return out;
}

TEST(ConvertState, RoundTripIsExact) {
  std::mt19937_64 rng(42);
  for (int i = 0; i < 200; ++i) {
    const core::AgentSample s = RandomSample(rng);
    const std::uint64_t mission_id = rng();
    const auto stamp = static_cast<std::int64_t>(rng() >> 1);
    const idl::AgentState wire = ToIdl(s, mission_id, stamp);
    EXPECT_EQ(wire.mission_id(), mission_id);
    EXPECT_EQ(wire.stamp_ns(), stamp);
    const auto back = FromIdl(wire);
    ASSERT_TRUE(back.has_value());
    EXPECT_TRUE(SameSample(s, *back)) << "sample " << i;
    const auto via_cdr = FromIdl(ThroughCdr<idl::AgentStatePubSubType>(wire));
    ASSERT_TRUE(via_cdr.has_value());
    EXPECT_TRUE(SameSample(s, *via_cdr)) << "sample " << i << " through CDR";
  }
}

TEST(ConvertState, FieldsLandWhereTheirNamesSay) {
  core::AgentSample s;
  s.p_W = {1, 2, 3};
  s.v_W = {4, 5, 6};
  s.a_ref_W = {7, 8, 9};
  s.u = {10, 11, 12, 13};
  s.t_s = 2.5;
  const idl::AgentState w = ToIdl(s, 7, 0);
  EXPECT_EQ(w.position_m()[2], 3.0);
  EXPECT_EQ(w.velocity_m_s()[0], 4.0);
  EXPECT_EQ(w.accel_ref_m_s2()[1], 8.0);
  EXPECT_EQ(w.thrust_N(), 10.0);
  EXPECT_EQ(w.roll_input_N(), 11.0);
  EXPECT_EQ(w.pitch_input_N(), 12.0);
  EXPECT_EQ(w.yaw_torque_N_m(), 13.0);
  EXPECT_EQ(w.mission_time_s(), 2.5);
}

TEST(ConvertState, NonFiniteNumbersPassThroughForTheEstimatorToReject) {
  core::AgentSample s;
  s.p_W.x() = std::numeric_limits<double>::quiet_NaN();
  s.v_W.y() = std::numeric_limits<double>::infinity();
  const auto back = FromIdl(ThroughCdr<idl::AgentStatePubSubType>(ToIdl(s, 1, 0)));
  ASSERT_TRUE(back.has_value());
  EXPECT_TRUE(std::isnan(back->p_W.x()));
  EXPECT_TRUE(std::isinf(back->v_W.y()));
}

TEST(ConvertState, OutOfRangeEnumsAreRejected) {
  idl::AgentState w = ToIdl(core::AgentSample{}, 1, 0);
  w.role(static_cast<idl::AgentRole>(7));
  EXPECT_FALSE(FromIdl(w).has_value());
  w = ToIdl(core::AgentSample{}, 1, 0);
  w.status(static_cast<idl::AgentStatus>(99));
  EXPECT_FALSE(FromIdl(w).has_value());
  w = ToIdl(core::AgentSample{}, 1, 0);
  EXPECT_EQ(w.safety_neighbor_id(), -1);  // none
  w.safety_neighbor_id(-2);
  EXPECT_FALSE(FromIdl(w).has_value());
}

// A neighbour in a host batch (swarm/host_states) carries what the safety filter reads, exactly;
// an unknown status or a non-finite value is refused.
TEST(ConvertNeighbor, RoundTripsWhatTheFilterReads) {
  std::mt19937_64 rng(29);
  for (int i = 0; i < 100; ++i) {
    core::AgentSample s = RandomSample(rng);
    s.avoiding = (i % 2) == 0;
    idl::NeighborState wire;
    ToIdl(s, wire);
    const auto back = FromIdl(wire);
    ASSERT_TRUE(back.has_value());
    EXPECT_EQ(back->agent_id, s.agent_id);
    EXPECT_EQ(back->t_s, s.t_s);
    EXPECT_EQ(back->status, s.status);
    EXPECT_EQ(back->avoiding, s.avoiding);
    EXPECT_EQ(back->p_W, s.p_W);
    EXPECT_EQ(back->v_W, s.v_W);
    EXPECT_EQ(back->a_ref_W, s.a_ref_W);
  }
  idl::NeighborState wire;
  ToIdl(core::AgentSample{}, wire);
  wire.velocity_m_s()[1] = NAN;
  EXPECT_FALSE(FromIdl(wire).has_value());
  ToIdl(core::AgentSample{}, wire);
  wire.status(static_cast<idl::AgentStatus>(42));
  EXPECT_FALSE(FromIdl(wire).has_value());
}

TEST(ConvertEnums, EveryValueRoundTrips) {
  for (auto r : {core::AgentRole::kIdle, core::AgentRole::kLeader, core::AgentRole::kFollower}) {
    EXPECT_EQ(FromIdl(ToIdl(r)), r);
  }
  for (auto s : {core::AgentStatus::kIdle, core::AgentStatus::kFlying, core::AgentStatus::kHovering,
                 core::AgentStatus::kLanding, core::AgentStatus::kLanded, core::AgentStatus::kDone}) {
    EXPECT_EQ(FromIdl(ToIdl(s)), s);
  }
  for (auto m : {Mode::kRealtime, Mode::kLockstep}) EXPECT_EQ(FromIdl(ToIdl(m)), m);
}

std::string ReadText(const std::string& p) {
  std::ifstream in(p);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class ConvertMission : public ::testing::TestWithParam<const char*> {};

TEST_P(ConvertMission, RoundTripsThroughTheWire) {
  const std::string path = std::string(SWARM_SOURCE_DIR) + "/missions/" + GetParam();
  MissionMessage m;
  m.mission = core::ParseMissionText(ReadText(path));
  m.mission_id = 0x0123456789abcdefULL;
  m.start_time_ns = 1'700'000'000'123'456'789LL;
  m.revision = 3;
  m.issuer = "swarm_server@vm";
  const idl::MissionSpec wire = ToIdl(m);
  const MissionMessage back = FromIdl(ThroughCdr<idl::MissionSpecPubSubType>(wire));
  EXPECT_EQ(back.mission_id, m.mission_id);
  EXPECT_EQ(back.start_time_ns, m.start_time_ns);
  EXPECT_EQ(back.revision, 3u);
  EXPECT_EQ(back.issuer, "swarm_server@vm");
  EXPECT_TRUE(back.mission == m.mission);
}

INSTANTIATE_TEST_SUITE_P(Missions, ConvertMission,
                         ::testing::Values("paper_mission1.json", "paper_mission2.json", "paper_mission3.json",
                                           "example_ring_figure8.json", "example_waypoints.json"));

TEST(ConvertMissionErrors, InvalidDocumentIsRejectedWithItsPath) {
  auto j = nlohmann::json::parse(ReadText(std::string(SWARM_SOURCE_DIR) + "/missions/paper_mission1.json"));
  j["formation"]["slots"][1]["id"] = 1;  // duplicate of slot 0
  idl::MissionSpec spec;
  spec.mission_id(5);
  spec.mission_json(j.dump());
  try {
    (void)FromIdl(spec);
    FAIL() << "accepted a mission with a duplicate slot id";
  } catch (const core::MissionError& e) {
    EXPECT_EQ(e.path(), "/formation/slots/1/id");
    EXPECT_EQ(e.rule(), "duplicate_id");
  }
  spec.mission_json("{ not json");
  EXPECT_THROW((void)FromIdl(spec), core::MissionError);
}

TEST(ConvertMissionErrors, MissionIdZeroIsRejected) {
  MissionMessage m;
  m.mission = core::ParseMissionText(ReadText(std::string(SWARM_SOURCE_DIR) + "/missions/paper_mission1.json"));
  idl::MissionSpec spec = ToIdl(m);
  spec.mission_id(0);
  EXPECT_THROW((void)FromIdl(spec), core::MissionError);
}

TEST(ConvertCommand, RoundTripsEveryKind) {
  for (auto k : {CommandKind::kAbort, CommandKind::kLand, CommandKind::kHover, CommandKind::kPromote}) {
    CommandMessage c{123456789ULL, k, 3, -42};
    const auto back = FromIdl(ThroughCdr<idl::CommandPubSubType>(ToIdl(c)));
    ASSERT_TRUE(back.has_value());
    EXPECT_EQ(*back, c);
    EXPECT_EQ(ParseCommandKind(ToString(k)), k);
  }
  EXPECT_FALSE(ParseCommandKind("explode").has_value());
  idl::Command bad = ToIdl(CommandMessage{});
  bad.kind(static_cast<idl::CommandKind>(17));
  EXPECT_FALSE(FromIdl(bad).has_value());
}

/// The safety filter's health counters, each a different value from `base` on.
void SetSafetyCounters(AgentHealth& h, int base) {
  h.safety_active_steps = static_cast<std::uint64_t>(base);
  h.safety_infeasible_steps = static_cast<std::uint32_t>(base + 1);
  h.safety_episodes = static_cast<std::uint32_t>(base + 2);
  h.safety_max_correction_m_s2 = 1.17;
  h.safety_closest_m = 0.818;
  h.neighbors = static_cast<std::uint32_t>(base + 5);
  h.geofence_limited = true;
}

TEST(ConvertHealth, RoundTrips) {
  AgentHealth h;
  h.agent_id = 17;
  h.host = "host-a";
  h.pid = 4242;
  h.version = "0.1.0";
  h.controller = "ntstsmc/sat/tuned";
  h.mode = Mode::kLockstep;
  h.role = core::AgentRole::kFollower;
  h.status = core::AgentStatus::kLanding;
  h.leader_id = 3;
  h.mission_id = 99;
  h.mission_name = "m";
  h.mission_revision = 7;
  h.mission_time_s = 12.25;
  h.stamp_ns = 123;
  h.ready = true;
  h.lockstep_frame = 1000;
  h.steps = 1;
  h.loop_overruns = 2;
  h.deadline_misses = 3;
  h.dds_deadline_missed = 4;
  h.leader_samples_received = 5;
  h.leader_accepted = 6;
  h.leader_non_finite = 7;
  h.leader_out_of_order = 8;
  h.leader_implausible = 9;
  h.leader_wrong_sender = 10;
  h.leader_losses = 11;
  h.leader_loss_cause = "liveliness";
  h.missions_rejected = 12;
  h.qos_incompatible = 13;
  h.last_error = "mission /x: bad";
  h.clock_state = ClockState::kRefused;
  h.clock_offset_ns = -2'000'123'456;
  h.clock_error_ns = 150'000;
  SetSafetyCounters(h, 14);
  const auto back = FromIdl(ThroughCdr<idl::AgentAnnouncePubSubType>(ToIdl(h)));
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(*back, h);
  // A clock state beyond the enum is refused, as the other enums are.
  idl::AgentAnnounce bad = ToIdl(h);
  bad.clock_state(static_cast<idl::ClockState>(7));
  EXPECT_FALSE(FromIdl(bad).has_value());
}

TEST(Record, CsvRoundTripIsExact) {
  const std::string path = std::string(SWARM_BINARY_DIR) + "/test_record_roundtrip.csv";
  std::mt19937_64 rng(7);
  std::vector<core::AgentSample> in;
  {
    agent::SampleRecorder rec(path);
    for (int i = 0; i < 50; ++i) {
      in.push_back(RandomSample(rng));
      rec.Add(in.back(), 0xfedcba9876543210ULL, 1'800'000'000'000'000'001LL + i);
    }
  }
  const auto rows = agent::ReadRecord(path);
  ASSERT_EQ(rows.size(), in.size());
  for (std::size_t i = 0; i < in.size(); ++i) {
    EXPECT_TRUE(SameSample(rows[i].s, in[i])) << i;
    EXPECT_EQ(rows[i].mission_id, 0xfedcba9876543210ULL);
    EXPECT_EQ(rows[i].stamp_ns, 1'800'000'000'000'000'001LL + static_cast<std::int64_t>(i));
  }
  std::filesystem::remove(path);
}

TEST(Qos, StateReaderAndWriterAreCompatible) {
  const StateTiming t{0.01, 3, 3};
  namespace fdds = eprosima::fastdds::dds;
  const auto w = StateWriterQos(Mode::kRealtime, t);
  const auto r = StateReaderQos(Mode::kRealtime, t);
  EXPECT_EQ(w.reliability().kind, fdds::BEST_EFFORT_RELIABILITY_QOS);
  EXPECT_EQ(w.history().depth, 1);
  EXPECT_LE(w.deadline().period, r.deadline().period);  // offered <= requested
  EXPECT_EQ(w.liveliness().kind, fdds::MANUAL_BY_TOPIC_LIVELINESS_QOS);
  EXPECT_LE(w.liveliness().lease_duration, r.liveliness().lease_duration);
  EXPECT_NEAR(static_cast<double>(r.deadline().period.to_ns()) * 1e-9, 0.03, 1e-9);
  const auto wl = StateWriterQos(Mode::kLockstep, t);
  EXPECT_EQ(wl.reliability().kind, fdds::RELIABLE_RELIABILITY_QOS);
  EXPECT_EQ(wl.durability().kind, fdds::TRANSIENT_LOCAL_DURABILITY_QOS);
  EXPECT_EQ(MissionWriterQos().durability().kind, fdds::TRANSIENT_LOCAL_DURABILITY_QOS);
  EXPECT_EQ(MissionReaderQos().reliability().kind, fdds::RELIABLE_RELIABILITY_QOS);
  EXPECT_EQ(CommandWriterQos().durability().kind, fdds::VOLATILE_DURABILITY_QOS);
  EXPECT_EQ(StateTopic(12), "swarm/agent/12/state");
  // Keyed readers keep one instance per agent (Fast DDS's default allows only 10).
  EXPECT_GE(AnnounceReaderQos().resource_limits().max_instances, 256);
  EXPECT_GE(ClockAckReaderQos().resource_limits().max_instances, 256);
}

// A malformed payload from a rogue or broken peer: the type support the agents and the server
// register refuses it (the generated one throws fastcdr's BadParamException, which would end
// the process from the DDS listener thread). Seeds in fuzz/corpus/convert carry the same bytes.
template <typename T>
void ExpectRefused(std::vector<unsigned char> bytes, const char* what) {
  typename detail::PubSubOf<T>::type ts;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(bytes.size()));
  std::copy(bytes.begin(), bytes.end(), payload.data);
  payload.length = static_cast<std::uint32_t>(bytes.size());
  T out;
  bool ok = true;
  EXPECT_NO_THROW(ok = ts.deserialize(&payload, &out)) << what;
  EXPECT_FALSE(ok) << what;
}

template <typename T>
std::vector<unsigned char> Cdr(const T& in) {
  typename detail::PubSubOf<T>::type ts;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(ts.getSerializedSizeProvider(const_cast<T*>(&in))());
  EXPECT_TRUE(ts.serialize(const_cast<T*>(&in), &payload));
  return {payload.data, payload.data + payload.length};
}

TEST(Cdr, MalformedPayloadsAreRefusedNotThrown) {
  const std::vector<unsigned char> state = Cdr(ToIdl(core::AgentSample{}, 1, 0));
  // The booleans are the bytes at which the generated type throws when set to 2.
  int refused = 0;
  for (std::size_t i = 4; i < state.size(); ++i) {
    std::vector<unsigned char> bad = state;
    bad[i] = 2;
    idl::AgentStatePubSubType generated;
    eprosima::fastrtps::rtps::SerializedPayload_t p(static_cast<std::uint32_t>(bad.size()));
    std::copy(bad.begin(), bad.end(), p.data);
    p.length = static_cast<std::uint32_t>(bad.size());
    idl::AgentState out;
    bool threw = false;
    try {
      (void)generated.deserialize(&p, &out);
    } catch (const std::exception&) {
      threw = true;
    }
    if (threw) {
      ExpectRefused<idl::AgentState>(bad, "a boolean byte of 2");
      ++refused;
    }
  }
  EXPECT_EQ(refused, 5);  // rotor_saturated, command_saturated, avoiding, safety_active, geofence_limited
  std::vector<unsigned char> bad = state;
  bad[1] = 4;  // encapsulation kind
  ExpectRefused<idl::AgentState>(bad, "encapsulation kind 4");
  idl::AgentAnnounce a;
  a.host("h");
  bad = Cdr(a);
  bad[1] = 0x7f;
  ExpectRefused<idl::AgentAnnounce>(bad, "announce, encapsulation kind 0x7f");
  idl::MissionSpec m;
  m.mission_json("{}");
  bad = Cdr(m);
  bad[0] = 0xff;
  bad[1] = 0xff;
  ExpectRefused<idl::MissionSpec>(bad, "mission, encapsulation 0xffff");
  // A well-formed payload still reads.
  typename detail::PubSubOf<idl::AgentState>::type ts;
  eprosima::fastrtps::rtps::SerializedPayload_t ok(static_cast<std::uint32_t>(state.size()));
  std::copy(state.begin(), state.end(), ok.data);
  ok.length = static_cast<std::uint32_t>(state.size());
  idl::AgentState out;
  EXPECT_TRUE(ts.deserialize(&ok, &out));
}

TEST(HealthJson, EveryCounterUnderItsOwnName) {
  // Distinct values, so that a field written under another's name is seen.
  AgentHealth h;
  h.steps = 101;
  h.loop_overruns = 102;
  h.deadline_misses = 103;
  h.dds_deadline_missed = 104;
  h.leader_samples_received = 105;
  h.leader_accepted = 106;
  h.leader_non_finite = 107;
  h.leader_out_of_order = 108;
  h.leader_implausible = 109;
  h.leader_wrong_sender = 110;
  h.leader_losses = 111;
  h.leader_loss_cause = "deadline+lease";
  h.missions_rejected = 112;
  h.qos_incompatible = 113;
  h.last_error = "bad mission";
  h.clock_state = ClockState::kSynced;
  h.clock_offset_ns = -49'870'000;
  h.clock_error_ns = 125'000;
  SetSafetyCounters(h, 114);
  nlohmann::json j = {{"agent_id", 7}, {"steps", 0}};
  AddHealthCounters(j, h);
  const nlohmann::json want = {{"agent_id", 7},
                               {"steps", 101},
                               {"loop_overruns", 102},
                               {"deadline_misses", 103},
                               {"dds_deadline_missed", 104},
                               {"leader_samples_received", 105},
                               {"leader_accepted", 106},
                               {"leader_non_finite", 107},
                               {"leader_out_of_order", 108},
                               {"leader_implausible", 109},
                               {"leader_wrong_sender", 110},
                               {"leader_losses", 111},
                               {"leader_loss_cause", "deadline+lease"},
                               {"missions_rejected", 112},
                               {"qos_incompatible", 113},
                               {"last_error", "bad mission"},
                               {"safety",
                                {{"active_steps", 114},
                                 {"infeasible_steps", 115},
                                 {"episodes", 116},
                                 {"max_correction_m_s2", 1.17},
                                 {"closest_m", 0.818},
                                 {"neighbors", 119},
                                 {"geofence_limited", true}}},
                               {"clock_state", "synced"},
                               {"clock_offset_ms", -49.87},
                               {"clock_error_ms", 0.125}};
  EXPECT_EQ(j, want) << j.dump();
  // Without an estimate the offset and its error are null.
  h.clock_state = ClockState::kWaiting;
  h.clock_offset_ns = 0;
  h.clock_error_ns = -1;
  AddHealthCounters(j, h);
  EXPECT_EQ(j["clock_state"], "waiting");
  EXPECT_TRUE(j["clock_offset_ms"].is_null());
  EXPECT_TRUE(j["clock_error_ms"].is_null());
}

}  // namespace
}  // namespace swarm::dds
