// A flight log as MCAP (mcap_export.hpp).
#include "swarm/flightlog/mcap_export.hpp"

#include <cmath>
#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "mcap_foxglove.hpp"
#include "swarm/flightlog/flightlog.hpp"
#include "swarm/flightlog/flightlog.pb.h"
#include "swarm/flightlog/mcap_writer.hpp"

namespace swarm::flightlog {

namespace {

/// At most this many points in the leader's reference path (a longer one is decimated).
constexpr std::size_t kMaxPathPoints = 4000;

/// What the first pass learns: the first time, each agent's first role, the leader's path.
struct Overview {
  bool any = false;
  double first_t_s = 0.0;
  std::map<int, core::AgentRole> roles;
  std::vector<core::Vec3> leader_path;
};

Overview Survey(const std::filesystem::path& log) {
  Reader reader(log);
  Overview o;
  for (const int id : reader.ReadHeader().agent_ids) o.roles.emplace(id, core::AgentRole::kIdle);
  std::map<int, bool> seen;
  Record r;
  while (reader.Next(r)) {
    const double t = r.kind == Record::Kind::kState ? r.state.sample.t_s : r.event.t_s;
    if (!o.any || t < o.first_t_s) o.first_t_s = t;
    o.any = true;
    if (r.kind != Record::Kind::kState) continue;
    const core::AgentSample& s = r.state.sample;
    if (!seen[s.agent_id]) {
      seen[s.agent_id] = true;
      o.roles[s.agent_id] = s.role;
    }
    if (s.role == core::AgentRole::kLeader) o.leader_path.push_back(s.p_ref_W);
  }
  if (o.leader_path.size() > kMaxPathPoints) {
    const std::size_t stride = (o.leader_path.size() + kMaxPathPoints - 1) / kMaxPathPoints;
    std::vector<core::Vec3> kept;
    for (std::size_t i = 0; i < o.leader_path.size(); i += stride) kept.push_back(o.leader_path[i]);
    if ((o.leader_path.size() - 1) % stride != 0) kept.push_back(o.leader_path.back());
    o.leader_path = std::move(kept);
  }
  return o;
}

/// start + t_s in ns, clamped at 0 (MCAP times are unsigned).
std::uint64_t TimeNs(std::int64_t start_ns, double t_s) {
  const double rel = std::round(t_s * 1e9);
  if (!(std::abs(rel) < 9e18)) return 0;  // not a time (NaN, or beyond the year 2262)
  const std::int64_t t = start_ns + static_cast<std::int64_t>(rel);
  return t <= 0 ? 0 : static_cast<std::uint64_t>(t);
}

struct AgentChannels {
  std::uint16_t state = 0, tf = 0;
  std::uint32_t state_seq = 0, tf_seq = 0;
};

mcap::MetadataRecord HeaderMetadata(const Header& h, std::int64_t start_ns) {
  std::string ids;
  for (const int id : h.agent_ids) ids += (ids.empty() ? "" : ",") + std::to_string(id);
  return {"swarm.flightlog",
          {{"format_version", std::to_string(h.format_version)},
           {"producer", h.producer},
           {"dt_s", nlohmann::json(h.dt_s).dump()},
           {"log_period_s", nlohmann::json(h.log_period_s).dump()},
           {"agent_ids", ids},
           {"start_unix_ns", std::to_string(start_ns)}}};
}

}  // namespace

McapExportResult WriteMcap(const std::filesystem::path& log, std::ostream& out, const McapExportOptions& opt) {
  const Overview overview = Survey(log);
  Reader reader(log);
  const Header& h = reader.ReadHeader();
  const std::int64_t start_ns = opt.start_unix_ns.value_or(h.start_unix_ns);

  mcap::WriterOptions wo;
  wo.library = opt.library;
  wo.chunk_bytes = opt.chunk_bytes;
  mcap::Writer w(out, wo);
  const auto schema = [&](const google::protobuf::Descriptor& d) {
    return w.AddSchema(d.full_name(), "protobuf", detail::FileDescriptorSetOf(d));
  };
  const std::uint16_t state_schema = schema(*pb::StateSample::descriptor());
  const std::uint16_t tf_schema = schema(*foxglove::FrameTransform::descriptor());
  const std::uint16_t event_schema = schema(*pb::Event::descriptor());
  const std::uint16_t scene_schema = schema(*foxglove::SceneUpdate::descriptor());

  std::map<int, AgentChannels> agents;
  for (const int id : h.agent_ids) {
    const mcap::StringMap meta{{"agent_id", std::to_string(id)}};
    const std::string base = "/agent/" + std::to_string(id);
    AgentChannels& c = agents[id];
    c.state = w.AddChannel(state_schema, base + "/state", "protobuf", meta);
    c.tf = w.AddChannel(tf_schema, base + "/tf", "protobuf", meta);
  }
  const std::uint16_t events = w.AddChannel(event_schema, "/events", "protobuf");
  const std::uint16_t scene = w.AddChannel(scene_schema, "/scene", "protobuf");

  const std::uint64_t t0 = TimeNs(start_ns, overview.any ? overview.first_t_s : 0.0);
  w.WriteAttachment({t0, t0, "mission.json", "application/json", h.mission_json});
  w.WriteMetadata(HeaderMetadata(h, start_ns));
  for (const auto& m : opt.metadata) w.WriteMetadata(m);

  McapExportResult result;
  std::string bytes;
  if (overview.any) {
    foxglove::SceneUpdate update;
    detail::SceneOf(overview.roles, overview.leader_path, t0, update);
    update.SerializeToString(&bytes);
    w.WriteMessage(scene, 0, t0, t0, bytes);
    ++result.messages;
  }

  pb::StateSample state;
  pb::Event event;
  foxglove::FrameTransform tf;
  mcap::StringMap event_meta;
  Record r;
  std::uint32_t event_seq = 0;
  while (reader.Next(r)) {
    if (r.kind == Record::Kind::kEvent) {
      const std::uint64_t t = TimeNs(start_ns, r.event.t_s);
      event.set_t_s(r.event.t_s);
      event.set_kind(r.event.kind);
      event.set_detail_json(r.event.detail_json);
      event.SerializeToString(&bytes);
      w.WriteMessage(events, event_seq, t, t, bytes);
      char key[16];
      std::snprintf(key, sizeof key, "%06u", event_seq);
      event_meta[key] =
          nlohmann::json{{"t_s", r.event.t_s}, {"kind", r.event.kind}, {"detail_json", r.event.detail_json}}.dump();
      ++event_seq;
      ++result.events;
      ++result.messages;
      continue;
    }
    const core::AgentSample& s = r.state.sample;
    auto it = agents.find(s.agent_id);
    if (it == agents.end()) {  // an agent the header does not list: a channel of its own
      const mcap::StringMap meta{{"agent_id", std::to_string(s.agent_id)}};
      const std::string base = "/agent/" + std::to_string(s.agent_id);
      AgentChannels c;
      c.state = w.AddChannel(state_schema, base + "/state", "protobuf", meta);
      c.tf = w.AddChannel(tf_schema, base + "/tf", "protobuf", meta);
      it = agents.emplace(s.agent_id, c).first;
    }
    const std::uint64_t t = TimeNs(start_ns, s.t_s);
    const core::Vec3* truth = r.state.true_error_m ? &*r.state.true_error_m : nullptr;
    ToProto(s, truth, state);
    state.SerializeToString(&bytes);
    w.WriteMessage(it->second.state, it->second.state_seq++, t, t, bytes);
    detail::FrameTransformOf(s, t, tf);
    tf.SerializeToString(&bytes);
    w.WriteMessage(it->second.tf, it->second.tf_seq++, t, t, bytes);
    ++result.state_records;
    result.messages += 2;
  }
  result.truncated = reader.truncated();
  if (!event_meta.empty()) w.WriteMetadata({"swarm.events", std::move(event_meta)});
  w.WriteMetadata({"swarm.export",
                   {{"state_records", std::to_string(result.state_records)},
                    {"events", std::to_string(result.events)},
                    {"source_truncated", result.truncated ? "true" : "false"}}});
  w.Close();
  return result;
}

}  // namespace swarm::flightlog
