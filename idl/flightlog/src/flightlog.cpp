#include "swarm/flightlog/flightlog.hpp"

#include <google/protobuf/descriptor.h>

#include <array>
#include <cstring>
#include <fstream>
#include <limits>
#include <utility>

#include "swarm/core/utf8.hpp"
#include "swarm/flightlog/flightlog.pb.h"

namespace swarm::flightlog {

namespace {

using google::protobuf::Descriptor;
using google::protobuf::FieldDescriptor;

// core and proto enums share their numbering; the conversions below rely on it.
static_assert(static_cast<int>(core::AgentRole::kIdle) == pb::ROLE_IDLE);
static_assert(static_cast<int>(core::AgentRole::kLeader) == pb::ROLE_LEADER);
static_assert(static_cast<int>(core::AgentRole::kFollower) == pb::ROLE_FOLLOWER);
static_assert(static_cast<int>(core::AgentStatus::kIdle) == pb::STATUS_IDLE);
static_assert(static_cast<int>(core::AgentStatus::kFlying) == pb::STATUS_FLYING);
static_assert(static_cast<int>(core::AgentStatus::kHovering) == pb::STATUS_HOVERING);
static_assert(static_cast<int>(core::AgentStatus::kLanding) == pb::STATUS_LANDING);
static_assert(static_cast<int>(core::AgentStatus::kLanded) == pb::STATUS_LANDED);
static_assert(static_cast<int>(core::AgentStatus::kDone) == pb::STATUS_DONE);

constexpr int kMaxAgentId = 65535;

/// A state sample that does not convert; callers add the context (offset).
class BadSample : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// proto3 `string` fields must hold UTF-8, or the reader's parse fails; check at write time.
void RequireUtf8(std::string_view s, const char* what) {
  if (!core::IsUtf8(s)) throw std::invalid_argument(std::string("flight log: ") + what + " is not UTF-8");
}

template <class Vec, class Field>
void PutVec(const Vec& v, Field* out) {
  out->Reserve(static_cast<int>(v.size()));
  for (Eigen::Index i = 0; i < v.size(); ++i) out->Add(v[i]);
}

template <int N, class Field>
Eigen::Matrix<double, N, 1> GetVec(const Field& f, const char* name) {
  if (f.size() != N) {
    throw BadSample(std::string("state sample field ") + name + " has " + std::to_string(f.size()) +
                    " values, expected " + std::to_string(N));
  }
  Eigen::Matrix<double, N, 1> v;
  for (int i = 0; i < N; ++i) v[i] = f.Get(i);
  return v;
}

void HeaderToProto(const Header& h, pb::Header& out) {
  RequireUtf8(h.mission_json, "mission_json");
  RequireUtf8(h.producer, "producer");
  out.Clear();
  out.set_format_version(h.format_version);
  out.set_mission_json(h.mission_json);
  out.set_dt_s(h.dt_s);
  out.set_log_period_s(h.log_period_s);
  for (const int id : h.agent_ids) {
    if (id < 0 || id > kMaxAgentId) {
      throw std::invalid_argument("flight log: agent id " + std::to_string(id) + " outside 0..65535");
    }
    out.add_agent_ids(static_cast<std::uint32_t>(id));
  }
  out.set_producer(h.producer);
  out.set_start_unix_ns(h.start_unix_ns);
}

Header HeaderFromProto(const pb::Header& in, std::uint64_t offset) {
  Header h;
  h.format_version = in.format_version();
  if (h.format_version != kFormatVersion) {
    throw FlightLogError("unsupported flight log format_version " + std::to_string(h.format_version) +
                             " (this reader knows " + std::to_string(kFormatVersion) + ")",
                         offset);
  }
  h.mission_json = in.mission_json();
  h.dt_s = in.dt_s();
  h.log_period_s = in.log_period_s();
  h.agent_ids.reserve(static_cast<std::size_t>(in.agent_ids_size()));
  for (const std::uint32_t id : in.agent_ids()) {
    if (id > kMaxAgentId) {
      throw FlightLogError("header agent id " + std::to_string(id) + " outside 0..65535", offset);
    }
    h.agent_ids.push_back(static_cast<int>(id));
  }
  h.producer = in.producer();
  h.start_unix_ns = in.start_unix_ns();
  return h;
}

// --- Telling a truncated final message from garbage -------------------------------------
// A message cut short by a crash is a prefix of a valid encoding; random bytes almost never
// are. The walk follows the schema (descriptor), so field numbers and wire types are checked.

enum class Walk { kBad, kComplete, kPartial };

Walk ReadVarint(const std::uint8_t* p, std::size_t n, std::size_t& i, std::uint64_t& v) {
  v = 0;
  for (int k = 0; k < 10; ++k) {
    if (i >= n) return Walk::kPartial;
    const std::uint8_t b = p[i++];
    v |= static_cast<std::uint64_t>(b & 0x7Fu) << (7 * k);
    if ((b & 0x80u) == 0) return Walk::kComplete;
  }
  return Walk::kBad;
}

int WireTypeOf(const FieldDescriptor& f) {
  switch (f.type()) {
    case FieldDescriptor::TYPE_DOUBLE:
    case FieldDescriptor::TYPE_FIXED64:
    case FieldDescriptor::TYPE_SFIXED64:
      return 1;
    case FieldDescriptor::TYPE_FLOAT:
    case FieldDescriptor::TYPE_FIXED32:
    case FieldDescriptor::TYPE_SFIXED32:
      return 5;
    case FieldDescriptor::TYPE_STRING:
    case FieldDescriptor::TYPE_BYTES:
    case FieldDescriptor::TYPE_MESSAGE:
      return 2;
    case FieldDescriptor::TYPE_GROUP:
      return 3;
    default:
      return 0;
  }
}

Walk WalkMessage(const std::uint8_t* p, std::size_t n, const Descriptor* d, int depth) {
  if (depth > 32) return Walk::kBad;
  std::size_t i = 0;
  while (i < n) {
    std::uint64_t tag = 0;
    if (const Walk w = ReadVarint(p, n, i, tag); w != Walk::kComplete) return w;
    const std::uint64_t number = tag >> 3;
    const int wire = static_cast<int>(tag & 7u);
    if (number == 0 || number > static_cast<std::uint64_t>(FieldDescriptor::kMaxNumber)) {
      return Walk::kBad;
    }
    const FieldDescriptor* f = d != nullptr ? d->FindFieldByNumber(static_cast<int>(number)) : nullptr;
    const int expected = f != nullptr ? WireTypeOf(*f) : wire;
    if (wire != expected && !(f != nullptr && f->is_packable() && wire == 2)) return Walk::kBad;
    std::uint64_t v = 0;
    switch (wire) {
      case 0:
        if (const Walk w = ReadVarint(p, n, i, v); w != Walk::kComplete) return w;
        break;
      case 1:
      case 5: {
        const std::size_t len = wire == 1 ? 8 : 4;
        if (n - i < len) return Walk::kPartial;
        i += len;
        break;
      }
      case 2: {
        if (const Walk w = ReadVarint(p, n, i, v); w != Walk::kComplete) return w;
        if (v > kMaxMessageBytes) return Walk::kBad;
        const bool sub = f != nullptr && f->type() == FieldDescriptor::TYPE_MESSAGE;
        const auto len = static_cast<std::size_t>(v);
        if (n - i < len) {
          if (!sub) return Walk::kPartial;
          return WalkMessage(p + i, n - i, f->message_type(), depth + 1) == Walk::kBad ? Walk::kBad : Walk::kPartial;
        }
        if (sub && WalkMessage(p + i, len, f->message_type(), depth + 1) != Walk::kComplete) {
          return Walk::kBad;
        }
        if (f != nullptr && expected != 2) {  // packed numbers
          if ((expected == 1 && len % 8 != 0) || (expected == 5 && len % 4 != 0)) return Walk::kBad;
          if (expected == 0) {
            std::size_t j = 0;
            while (j < len) {
              if (ReadVarint(p + i, len, j, v) != Walk::kComplete) return Walk::kBad;
            }
          }
        }
        i += len;
        break;
      }
      default:
        return Walk::kBad;  // groups (3, 4) are not used; 6 and 7 do not exist
    }
  }
  return Walk::kComplete;
}

std::size_t PutVarint32(std::uint32_t v, std::array<char, 5>& out) {
  std::size_t n = 0;
  while (v >= 0x80u) {
    out[n++] = static_cast<char>((v & 0x7Fu) | 0x80u);
    v >>= 7;
  }
  out[n++] = static_cast<char>(v);
  return n;
}

}  // namespace

FlightLogError::FlightLogError(const std::string& message, std::uint64_t offset)
    : std::runtime_error("flight log: " + message + " (byte offset " + std::to_string(offset) + ")"), offset_(offset) {}

// --- Conversions ------------------------------------------------------------------------

void ToProto(const core::AgentSample& s, const core::Vec3* true_error_m, pb::StateSample& out) {
  out.Clear();
  out.set_t_s(s.t_s);
  out.set_agent_id(s.agent_id);
  out.set_seq(s.seq);
  out.set_role(static_cast<pb::Role>(static_cast<int>(s.role)));
  out.set_status(static_cast<pb::Status>(static_cast<int>(s.status)));
  out.set_leader_id(s.leader_id);
  PutVec(s.p_W, out.mutable_p_m());
  PutVec(s.v_W, out.mutable_v_m_s());
  PutVec(s.a_ref_W, out.mutable_a_ref_m_s2());
  PutVec(s.euler_rad, out.mutable_euler_rad());
  out.set_yaw_rate_rad_s(s.yaw_rate_rad_s);
  PutVec(s.omega_B_rad_s, out.mutable_omega_b_rad_s());
  PutVec(s.rotor_rad_s, out.mutable_rotor_rad_s());
  out.set_u1_n(s.u[0]);
  out.set_u2_n(s.u[1]);
  out.set_u3_n(s.u[2]);
  out.set_u4_n_m(s.u[3]);
  PutVec(s.euler_cmd_rad, out.mutable_euler_cmd_rad());
  out.mutable_surfaces()->Reserve(static_cast<int>(s.surface.size()));
  for (const double x : s.surface) out.add_surfaces(x);
  PutVec(s.p_ref_W, out.mutable_p_ref_m());
  PutVec(s.error_m, out.mutable_error_m());
  if (true_error_m != nullptr) PutVec(*true_error_m, out.mutable_true_error_m());
  out.set_rotor_saturated(s.rotor_saturated);
  out.set_u_saturated(s.u_saturated);
  out.set_leader_samples_rejected(s.leader_samples_rejected);
  out.set_avoiding(s.avoiding);
  out.set_safety_active(s.safety_active);
  out.set_geofence_limited(s.geofence_limited);
  out.set_safety_neighbor(static_cast<std::uint32_t>(s.safety_neighbor_id + 1));
}

namespace {

core::AgentSample SampleFromProto(const pb::StateSample& in, std::optional<core::Vec3>* true_error_m) {
  core::AgentSample s;
  if (in.agent_id() > kMaxAgentId) {
    throw BadSample("state sample agent_id " + std::to_string(in.agent_id()) + " outside 0..65535");
  }
  if (in.role() < pb::ROLE_IDLE || in.role() > pb::ROLE_FOLLOWER) {
    throw BadSample("state sample has unknown role " + std::to_string(in.role()));
  }
  if (in.status() < pb::STATUS_IDLE || in.status() > pb::STATUS_DONE) {
    throw BadSample("state sample has unknown status " + std::to_string(in.status()));
  }
  s.t_s = in.t_s();
  s.agent_id = static_cast<std::uint16_t>(in.agent_id());
  s.seq = in.seq();
  s.role = static_cast<core::AgentRole>(in.role());
  s.status = static_cast<core::AgentStatus>(in.status());
  s.leader_id = in.leader_id();
  s.p_W = GetVec<3>(in.p_m(), "p_m");
  s.v_W = GetVec<3>(in.v_m_s(), "v_m_s");
  s.a_ref_W = GetVec<3>(in.a_ref_m_s2(), "a_ref_m_s2");
  s.euler_rad = GetVec<3>(in.euler_rad(), "euler_rad");
  s.yaw_rate_rad_s = in.yaw_rate_rad_s();
  s.omega_B_rad_s = GetVec<3>(in.omega_b_rad_s(), "omega_b_rad_s");
  s.rotor_rad_s = GetVec<4>(in.rotor_rad_s(), "rotor_rad_s");
  s.u = core::Vec4(in.u1_n(), in.u2_n(), in.u3_n(), in.u4_n_m());
  s.euler_cmd_rad = GetVec<3>(in.euler_cmd_rad(), "euler_cmd_rad");
  const Eigen::Matrix<double, 6, 1> surf = GetVec<6>(in.surfaces(), "surfaces");
  for (std::size_t i = 0; i < s.surface.size(); ++i) s.surface[i] = surf[static_cast<Eigen::Index>(i)];
  s.p_ref_W = GetVec<3>(in.p_ref_m(), "p_ref_m");
  s.error_m = GetVec<3>(in.error_m(), "error_m");
  std::optional<core::Vec3> te;
  if (in.true_error_m_size() != 0) te = GetVec<3>(in.true_error_m(), "true_error_m");
  if (true_error_m != nullptr) *true_error_m = te;
  s.rotor_saturated = in.rotor_saturated();
  s.u_saturated = in.u_saturated();
  s.leader_samples_rejected = in.leader_samples_rejected();
  if (in.safety_neighbor() > kMaxAgentId + 1U) {
    throw BadSample("state sample safety_neighbor " + std::to_string(in.safety_neighbor()) + " outside 0..65536");
  }
  s.avoiding = in.avoiding();
  s.safety_active = in.safety_active();
  s.geofence_limited = in.geofence_limited();
  s.safety_neighbor_id = static_cast<std::int32_t>(in.safety_neighbor()) - 1;
  return s;
}

}  // namespace

core::AgentSample FromProto(const pb::StateSample& in, std::optional<core::Vec3>* true_error_m) {
  try {
    return SampleFromProto(in, true_error_m);
  } catch (const BadSample& e) {
    throw FlightLogError(e.what(), 0);
  }
}

// --- Writer -----------------------------------------------------------------------------

struct Writer::Impl {
  std::filesystem::path path;
  std::ofstream out;
  bool header_written = false;
  bool closed = false;
  std::uint64_t bytes = 0;
  pb::Record record;
  std::string buf;

  void Require(bool header_needed) const {
    if (closed) throw std::logic_error("flight log writer: already closed");
    if (header_needed && !header_written) {
      throw std::logic_error("flight log writer: WriteHeader must come first");
    }
  }

  void Put(const google::protobuf::MessageLite& m) {
    const std::size_t size = m.ByteSizeLong();
    if (size > kMaxMessageBytes) {
      throw std::invalid_argument("flight log: message of " + std::to_string(size) + " bytes exceeds the limit");
    }
    std::array<char, 5> prefix{};
    const std::size_t np = PutVarint32(static_cast<std::uint32_t>(size), prefix);
    buf.clear();
    if (!m.AppendToString(&buf)) throw FlightLogError("cannot serialize a message", bytes);
    out.write(prefix.data(), static_cast<std::streamsize>(np));
    out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
    if (!out) throw FlightLogError("write failed: " + path.string(), bytes);
    bytes += np + buf.size();
  }
};

Writer::Writer(const std::filesystem::path& file) : impl_(std::make_unique<Impl>()) {
  impl_->path = file;
  impl_->out.open(file, std::ios::binary | std::ios::trunc | std::ios::out);
  if (!impl_->out) throw FlightLogError("cannot open for writing: " + file.string(), 0);
}

Writer::~Writer() {
  if (!impl_ || impl_->closed) return;
  try {
    Close();
  } catch (...) {  // a destructor must not throw; Close() reports errors to those who ask
  }
}

Writer::Writer(Writer&&) noexcept = default;
Writer& Writer::operator=(Writer&& other) noexcept {
  if (this != &other) {
    if (impl_ && !impl_->closed) {
      try {
        Close();
      } catch (...) {
      }
    }
    impl_ = std::move(other.impl_);
  }
  return *this;
}

void Writer::WriteHeader(const Header& h) {
  if (!impl_) throw std::logic_error("flight log writer: moved from");
  impl_->Require(false);
  if (impl_->header_written) throw std::logic_error("flight log writer: header written twice");
  pb::Header ph;
  HeaderToProto(h, ph);
  impl_->Put(ph);
  impl_->header_written = true;
}

void Writer::Write(const core::AgentSample& s, const core::Vec3* true_error_m) {
  if (!impl_) throw std::logic_error("flight log writer: moved from");
  impl_->Require(true);
  ToProto(s, true_error_m, *impl_->record.mutable_state());
  impl_->Put(impl_->record);
}

void Writer::WriteEvent(double t_s, std::string_view kind, std::string_view detail_json) {
  if (!impl_) throw std::logic_error("flight log writer: moved from");
  impl_->Require(true);
  RequireUtf8(kind, "event kind");
  RequireUtf8(detail_json, "event detail_json");
  pb::Event* e = impl_->record.mutable_event();
  e->set_t_s(t_s);
  e->set_kind(std::string(kind));
  e->set_detail_json(std::string(detail_json));
  impl_->Put(impl_->record);
}

void Writer::Flush() {
  if (!impl_) throw std::logic_error("flight log writer: moved from");
  impl_->Require(false);
  impl_->out.flush();
  if (!impl_->out) throw FlightLogError("flush failed: " + impl_->path.string(), impl_->bytes);
}

void Writer::Close() {
  if (!impl_ || impl_->closed) return;
  impl_->closed = true;
  impl_->out.close();
  if (!impl_->out) throw FlightLogError("close failed: " + impl_->path.string(), impl_->bytes);
}

std::uint64_t Writer::bytes_written() const { return impl_ ? impl_->bytes : 0; }

// --- Reader -----------------------------------------------------------------------------

struct Reader::Impl {
  enum class Got { kMessage, kEnd, kTruncated };

  std::filesystem::path path;
  std::ifstream in;
  std::uint64_t offset = 0;
  bool header_read = false;
  bool truncated = false;
  bool ended = false;
  Header header;
  std::string buf;
  pb::Record record;

  /// Reads one size-prefixed message into buf; `start` gets its offset.
  Got ReadRaw(const Descriptor* type, std::uint64_t& start) {
    start = offset;
    std::uint32_t size = 0;
    std::size_t np = 0;
    for (;; ++np) {
      const int c = in.get();
      if (c == std::char_traits<char>::eof()) {
        if (np == 0) return Got::kEnd;
        return Got::kTruncated;  // every prefix byte so far had its continuation bit set
      }
      const auto b = static_cast<std::uint32_t>(c);
      if (np == 4 && b > 0x0Fu) throw FlightLogError("message size prefix overflows 32 bits", start);
      size |= (b & 0x7Fu) << (7 * np);
      if ((b & 0x80u) == 0) {
        ++np;
        break;
      }
    }
    if (size > kMaxMessageBytes) {
      throw FlightLogError("message size " + std::to_string(size) + " exceeds the limit", start);
    }
    buf.resize(size);
    in.read(buf.data(), static_cast<std::streamsize>(size));
    const auto got = static_cast<std::size_t>(in.gcount());
    if (got < size) {
      const auto* p = reinterpret_cast<const std::uint8_t*>(buf.data());
      if (WalkMessage(p, got, type, 0) == Walk::kBad) {
        throw FlightLogError("corrupt message (not a " + type->name() + " prefix) at the end of " + path.string(),
                             start);
      }
      return Got::kTruncated;
    }
    offset += np + size;
    return Got::kMessage;
  }
};

Reader::Reader(const std::filesystem::path& file) : impl_(std::make_unique<Impl>()) {
  impl_->path = file;
  impl_->in.open(file, std::ios::binary | std::ios::in);
  if (!impl_->in) throw FlightLogError("cannot open for reading: " + file.string(), 0);
}

Reader::~Reader() = default;
Reader::Reader(Reader&&) noexcept = default;
Reader& Reader::operator=(Reader&&) noexcept = default;

const Header& Reader::ReadHeader() {
  if (!impl_) throw std::logic_error("flight log reader: moved from");
  Impl& r = *impl_;
  if (r.header_read) return r.header;
  std::uint64_t start = 0;
  switch (r.ReadRaw(pb::Header::descriptor(), start)) {
    case Impl::Got::kEnd:
      throw FlightLogError("empty file, no header: " + r.path.string(), start);
    case Impl::Got::kTruncated:
      throw FlightLogError("truncated header: " + r.path.string(), start);
    case Impl::Got::kMessage:
      break;
  }
  pb::Header ph;
  if (!ph.ParseFromString(r.buf)) throw FlightLogError("corrupt header: " + r.path.string(), start);
  r.header = HeaderFromProto(ph, start);
  r.header_read = true;
  return r.header;
}

bool Reader::Next(Record& out) {
  if (!impl_) throw std::logic_error("flight log reader: moved from");
  Impl& r = *impl_;
  if (!r.header_read) ReadHeader();
  if (r.ended) return false;
  std::uint64_t start = 0;
  switch (r.ReadRaw(pb::Record::descriptor(), start)) {
    case Impl::Got::kEnd:
      r.ended = true;
      return false;
    case Impl::Got::kTruncated:
      r.ended = true;
      r.truncated = true;
      return false;
    case Impl::Got::kMessage:
      break;
  }
  if (!r.record.ParseFromString(r.buf)) throw FlightLogError("corrupt record", start);
  switch (r.record.kind_case()) {
    case pb::Record::kState:
      out.kind = Record::Kind::kState;
      try {
        out.state.sample = SampleFromProto(r.record.state(), &out.state.true_error_m);
      } catch (const BadSample& e) {
        throw FlightLogError(std::string("corrupt record: ") + e.what(), start);
      }
      return true;
    case pb::Record::kEvent:
      out.kind = Record::Kind::kEvent;
      out.event.t_s = r.record.event().t_s();
      out.event.kind = r.record.event().kind();
      out.event.detail_json = r.record.event().detail_json();
      return true;
    case pb::Record::KIND_NOT_SET:
      break;
  }
  throw FlightLogError("record holds neither a state sample nor an event", start);
}

bool Reader::truncated() const { return impl_ && impl_->truncated; }

std::uint64_t Reader::offset() const { return impl_ ? impl_->offset : 0; }

}  // namespace swarm::flightlog
