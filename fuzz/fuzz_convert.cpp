// Fuzzes the IDL <-> core conversions (dds/src/convert.cpp) with what a hostile or broken
// peer can put on the wire. The first byte picks a target; the rest is either a CDR payload
// (encapsulation header + body, as a DataReader hands it to the type's deserialize) of one of
// the generated DDS types, or raw bytes that fill a core-side struct field by field.
// Properties (any violation aborts, i.e. is a finding):
//  * the type support the agents register (detail::PubSubOf<T>::type) never throws on any
//    payload: a malformed sample is refused (deserialize returns false), nothing escapes into
//    the DDS listener thread;
//  * wire -> core accepts exactly the samples whose enum fields are in range, and for those
//    core -> wire gives back the same sample, bit for bit (NaN payloads and -0.0 included);
//  * core -> wire -> core is the identity for every core value the wire can carry;
//  * a mission message is rejected only with a MissionError naming a rule (mission_id 0:
//    "missing"), and an accepted one survives ToIdl/FromIdl unchanged.
#include <fastdds/rtps/common/SerializedPayload.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "swarm/dds/convert.hpp"
#include "swarm/dds/endpoint.hpp"

namespace {

namespace core = swarm::core;
namespace idl = swarm::idl;
namespace sd = swarm::dds;
using eprosima::fastrtps::rtps::SerializedPayload_t;

void Check(bool ok) {
  if (!ok) std::abort();
}

// Reads little-endian values off the fuzz input; zeros once it runs out.
class Bytes {
 public:
  Bytes(const std::uint8_t* d, std::size_t n) : d_(d), n_(n) {}
  template <typename T>
  T Get() {
    T v{};
    unsigned char buf[sizeof(T)] = {};
    for (std::size_t i = 0; i < sizeof(T) && pos_ < n_; ++i) buf[i] = d_[pos_++];
    std::memcpy(&v, buf, sizeof(T));
    return v;
  }
  std::string String() {
    const std::size_t len = Get<std::uint8_t>();
    std::string s;
    while (s.size() < len && pos_ < n_) s.push_back(static_cast<char>(d_[pos_++]));
    return s;
  }

 private:
  const std::uint8_t* d_;
  std::size_t n_;
  std::size_t pos_ = 0;
};

// The bytes the agents' type support writes for `value` (serialize is deterministic).
template <typename T>
std::vector<unsigned char> Wire(const T& value) {
  typename sd::detail::PubSubOf<T>::type type;
  T copy = value;
  SerializedPayload_t p(type.getSerializedSizeProvider(&copy)());
  Check(type.serialize(&copy, &p));
  return {p.data, p.data + p.length};
}

// Wire -> T through the agents' type support; false if it refuses the payload.
template <typename T>
bool FromWire(const std::uint8_t* data, std::size_t size, T& out) {
  typename sd::detail::PubSubOf<T>::type type;
  SerializedPayload_t p(static_cast<std::uint32_t>(size));
  if (size > 0) std::memcpy(p.data, data, size);
  p.length = static_cast<std::uint32_t>(size);
  return type.deserialize(&p, &out);  // must not throw (Check happens by not crashing)
}

template <typename V>
void Fill(Bytes& b, V& v) {
  for (Eigen::Index i = 0; i < v.size(); ++i) v[i] = b.Get<double>();
}

// ---- wire-side targets ---------------------------------------------------------------------

void State(const std::uint8_t* d, std::size_t n) {
  idl::AgentState in;
  if (!FromWire(d, n, in)) return;
  const auto s = sd::FromIdl(in);
  const bool valid = in.role() <= idl::ROLE_FOLLOWER && in.status() <= idl::STATUS_DONE &&
                     in.safety_neighbor_id() >= -1 && in.safety_neighbor_id() <= 65535;
  Check(s.has_value() == valid);
  if (!s) return;
  Check(Wire(sd::ToIdl(*s, in.mission_id(), in.stamp_ns())) == Wire(in));
}

void Announce(const std::uint8_t* d, std::size_t n) {
  idl::AgentAnnounce in;
  if (!FromWire(d, n, in)) return;
  const auto h = sd::FromIdl(in);
  const bool valid = in.mode() <= idl::MODE_LOCKSTEP && in.role() <= idl::ROLE_FOLLOWER &&
                     in.status() <= idl::STATUS_DONE && in.clock_state() <= idl::CLOCK_REFUSED;
  Check(h.has_value() == valid);
  if (!h) return;
  Check(Wire(sd::ToIdl(*h)) == Wire(in));
}

void Command(const std::uint8_t* d, std::size_t n) {
  idl::Command in;
  if (!FromWire(d, n, in)) return;
  const auto c = sd::FromIdl(in);
  Check(c.has_value() == (in.kind() <= idl::CMD_PROMOTE));
  if (!c) return;
  Check(Wire(sd::ToIdl(*c)) == Wire(in));
}

void Mission(const std::uint8_t* d, std::size_t n) {
  idl::MissionSpec in;
  if (!FromWire(d, n, in)) return;
  sd::MissionMessage m;
  try {
    m = sd::FromIdl(in);
  } catch (const core::MissionError& e) {
    Check(!e.rule().empty());
    if (in.mission_id() == 0) Check(e.rule() == "missing" && e.path().empty());
    return;
  }
  Check(in.mission_id() != 0);
  const sd::MissionMessage back = sd::FromIdl(sd::ToIdl(m));
  Check(back.mission_id == m.mission_id && back.start_time_ns == m.start_time_ns && back.mission == m.mission &&
        back.issuer == m.issuer);
}

// The clock types have no conversion, but agents deserialize them too.
template <typename T>
void Plain(const std::uint8_t* d, std::size_t n) {
  T in;
  if (FromWire(d, n, in)) Check(Wire(in).size() >= 4);
}

// ---- core-side targets (filled field by field) ---------------------------------------------

void Sample(Bytes& b) {
  core::AgentSample s;
  s.agent_id = b.Get<std::uint16_t>();
  s.seq = b.Get<std::uint32_t>();
  s.t_s = b.Get<double>();
  s.role = static_cast<core::AgentRole>(b.Get<std::uint8_t>() % 3);
  s.status = static_cast<core::AgentStatus>(b.Get<std::uint8_t>() % 6);
  s.leader_id = b.Get<std::int32_t>();
  Fill(b, s.p_W);
  Fill(b, s.v_W);
  Fill(b, s.a_ref_W);
  Fill(b, s.euler_rad);
  s.yaw_rate_rad_s = b.Get<double>();
  Fill(b, s.omega_B_rad_s);
  Fill(b, s.rotor_rad_s);
  Fill(b, s.u);
  Fill(b, s.euler_cmd_rad);
  for (double& x : s.surface) x = b.Get<double>();
  Fill(b, s.p_ref_W);
  Fill(b, s.error_m);
  s.rotor_saturated = (b.Get<std::uint8_t>() & 1) != 0;
  s.u_saturated = (b.Get<std::uint8_t>() & 1) != 0;
  s.leader_samples_rejected = b.Get<std::uint32_t>();
  const auto mission_id = b.Get<std::uint64_t>();
  const auto stamp_ns = b.Get<std::int64_t>();
  const idl::AgentState wire = sd::ToIdl(s, mission_id, stamp_ns);
  Check(wire.mission_id() == mission_id && wire.stamp_ns() == stamp_ns);
  const auto back = sd::FromIdl(wire);
  Check(back.has_value());
  // Bit-exact: the wire form of the round-tripped sample is the wire form of the sample.
  Check(Wire(sd::ToIdl(*back, mission_id, stamp_ns)) == Wire(wire));
  // And, where == is meaningful (no NaN), SameSample agrees.
  if (sd::SameSample(s, s)) Check(sd::SameSample(*back, s));
}

void Health(Bytes& b) {
  sd::AgentHealth h;
  h.agent_id = b.Get<std::uint16_t>();  // the wire carries 0..65535
  h.host = b.String();
  h.pid = b.Get<std::int32_t>();
  h.version = b.String();
  h.controller = b.String();
  h.mode = static_cast<sd::Mode>(b.Get<std::uint8_t>() % 2);
  h.role = static_cast<core::AgentRole>(b.Get<std::uint8_t>() % 3);
  h.status = static_cast<core::AgentStatus>(b.Get<std::uint8_t>() % 6);
  h.leader_id = b.Get<std::int32_t>();
  h.mission_id = b.Get<std::uint64_t>();
  h.mission_name = b.String();
  h.mission_revision = b.Get<std::uint32_t>();
  h.mission_time_s = b.Get<double>();
  h.stamp_ns = b.Get<std::int64_t>();
  h.ready = (b.Get<std::uint8_t>() & 1) != 0;
  h.lockstep_frame = b.Get<std::uint64_t>();
  h.steps = b.Get<std::uint64_t>();
  h.loop_overruns = b.Get<std::uint64_t>();
  h.deadline_misses = b.Get<std::uint64_t>();
  h.dds_deadline_missed = b.Get<std::uint64_t>();
  h.leader_samples_received = b.Get<std::uint64_t>();
  h.leader_accepted = b.Get<std::uint32_t>();
  h.leader_non_finite = b.Get<std::uint32_t>();
  h.leader_out_of_order = b.Get<std::uint32_t>();
  h.leader_implausible = b.Get<std::uint32_t>();
  h.leader_wrong_sender = b.Get<std::uint32_t>();
  h.leader_losses = b.Get<std::uint32_t>();
  h.leader_loss_cause = b.String();
  h.missions_rejected = b.Get<std::uint32_t>();
  h.qos_incompatible = b.Get<std::uint32_t>();
  h.last_error = b.String();
  const auto back = sd::FromIdl(sd::ToIdl(h));
  Check(back.has_value());
  Check(Wire(sd::ToIdl(*back)) == Wire(sd::ToIdl(h)));
  if (h.mission_time_s == h.mission_time_s) Check(*back == h);  // == needs a non-NaN double
}

void CommandMsg(Bytes& b) {
  sd::CommandMessage c;
  c.command_id = b.Get<std::uint64_t>();
  c.kind = static_cast<sd::CommandKind>(b.Get<std::uint8_t>() % 4);
  c.target_id = b.Get<std::int32_t>();
  c.stamp_ns = b.Get<std::int64_t>();
  const auto back = sd::FromIdl(sd::ToIdl(c));
  Check(back.has_value() && *back == c);
}

void CommandName(const std::uint8_t* d, std::size_t n) {
  const std::string s(reinterpret_cast<const char*>(d), n);
  if (const auto k = sd::ParseCommandKind(s)) Check(sd::ToString(*k) == s);
}

void Enums(Bytes& b) {
  const auto v = b.Get<std::uint32_t>();
  const auto role = sd::FromIdl(static_cast<idl::AgentRole>(v));
  Check(role.has_value() == (v <= 2));
  if (role) Check(sd::ToIdl(*role) == static_cast<idl::AgentRole>(v));
  const auto status = sd::FromIdl(static_cast<idl::AgentStatus>(v));
  Check(status.has_value() == (v <= 5));
  if (status) Check(sd::ToIdl(*status) == static_cast<idl::AgentStatus>(v));
  const auto mode = sd::FromIdl(static_cast<idl::AgentMode>(v));
  Check(mode.has_value() == (v <= 1));
  if (mode) Check(sd::ToIdl(*mode) == static_cast<idl::AgentMode>(v));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::uint8_t* d = data + 1;
  const std::size_t n = size - 1;
  Bytes b(d, n);
  switch (data[0] % 12) {
    case 0:
      State(d, n);
      break;
    case 1:
      Announce(d, n);
      break;
    case 2:
      Command(d, n);
      break;
    case 3:
      Mission(d, n);
      break;
    case 4:
      Plain<idl::ClockFrame>(d, n);
      break;
    case 5:
      Plain<idl::ClockAck>(d, n);
      break;
    case 6:
      Sample(b);
      break;
    case 7:
      Health(b);
      break;
    case 8:
      CommandMsg(b);
      break;
    case 9:
      CommandName(d, n);
      break;
    case 10:
      Enums(b);
      break;
    default:
      State(d, n);
      break;  // the hot path of every follower gets the extra share
  }
  return 0;
}
