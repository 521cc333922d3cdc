// Shared by the DDS Security tests (tests/security/*.cpp, one binary): the PKI they use,
// secured arguments and participant options, a sample counter, a participant that skips the
// local access checks, and mission 1's formation checks.
#pragma once

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "../agent/agent_harness.hpp"
#include "swarm/sim/simulation.hpp"

namespace swarm::test {

namespace fdds = eprosima::fastdds::dds;

/// The PKI of these tests (make_pki.sh --agents 0-4 --host host0=0-1 --extra-ca): made once
/// by the ctest fixture (tests/security.cmake) in the build tree; made here (and removed at
/// exit) when the binary runs on its own.
class Pki {
 public:
  static const std::string& Dir() {
    static Pki pki;
    return pki.dir_;
  }
  Pki(const Pki&) = delete;
  Pki& operator=(const Pki&) = delete;

 private:
  Pki() : dir_(SWARM_SECURITY_PKI_DIR) {
    if (fs::exists(dir_ + "/extra_ca/host0/permissions.p7s")) return;  // the last file made
    owned_ = true;
    const std::string cmd =
        "bash " + Src("scripts/make_pki.sh") + " " + dir_ + " --agents 0-4 --host host0=0-1 --extra-ca >/dev/null";
    if (std::system(cmd.c_str()) != 0) throw std::runtime_error("make_pki.sh failed: " + cmd);
  }
  ~Pki() {
    if (owned_) fs::remove_all(dir_);
  }
  std::string dir_;
  bool owned_ = false;
};

inline std::vector<std::string> SecureArgs(const std::string& identity = "") {
  std::vector<std::string> a = {"--security-dir", Pki::Dir()};
  if (!identity.empty()) {
    a.push_back("--security-identity");
    a.push_back(identity);
  }
  return a;
}

inline dds::ParticipantOptions SecureOptions(const std::string& identity, const std::string& dir = Pki::Dir()) {
  dds::ParticipantOptions o;
  o.security = dds::SecurityFilesIn(dir, identity);
  return o;
}

inline core::Mission LoadMission(const std::string& path) { return core::ParseMissionText(ReadText(path)); }

inline double IdealRms(const core::Mission& m, int id) {
  sim::SimOptions o;
  o.record = false;
  for (const auto& a : sim::Simulation(m, o).Run().metrics.agents) {
    if (a.id == id) return a.rms_m;
  }
  return NAN;
}

/// The agent ids a watcher has heard from, for failure messages.
inline std::string Seen(Watcher& w) {
  std::string out = "seen:";
  for (const auto& [id, h] : w.Agents()) out += " " + std::to_string(id) + (h.mission_id != 0 ? "(mission)" : "");
  return out;
}

/// Counts the samples a reader takes.
template <typename T>
struct Counting {
  std::atomic<int> n{0};
  std::unique_ptr<dds::Reader<T>> r;
  Counting(dds::Participant& p, const std::string& topic, const dds::ReaderQos& qos) {
    r = std::make_unique<dds::Reader<T>>(p, topic, "", qos, [this](const T&, const fdds::SampleInfo& info) {
      if (info.valid_data) n.fetch_add(1);
    });
  }
};

/// A participant with `identity`'s certificate, authentication and encryption but no
/// access-control plugin (as a modified binary would run: nothing checks its permissions
/// locally) writes `n` NaN states (agent_id `agent_id`) at 100 Hz on `topic`. Returns how many
/// readers its writer ever matched (the others check its signed permissions: 0).
inline int WriteWithoutAccessControl(int domain, const std::string& identity, const std::string& topic, int agent_id,
                                     int n) {
  const auto f = dds::SecurityFilesIn(Pki::Dir(), identity);
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos qos = factory->get_default_participant_qos();
  qos.name(identity + "_no_access_control");
  auto& props = qos.properties().properties();
  props.emplace_back("dds.sec.auth.plugin", "builtin.PKI-DH");
  props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_ca", "file://" + f.identity_ca);
  props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_certificate", "file://" + f.identity_certificate);
  props.emplace_back("dds.sec.auth.builtin.PKI-DH.private_key", "file://" + f.private_key);
  props.emplace_back("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
  fdds::DomainParticipant* p = factory->create_participant(static_cast<fdds::DomainId_t>(domain), qos);
  if (p == nullptr) throw std::runtime_error("cannot create the participant without access control");
  fdds::TypeSupport type(new idl::AgentStatePubSubType());
  type.register_type(p);
  fdds::Topic* t = p->create_topic(topic, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::Publisher* pub = p->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  const dds::StateTiming timing{};  // the agents' defaults: QoS that would match theirs
  fdds::DataWriter* w = pub->create_datawriter(t, dds::StateWriterQos(dds::Mode::kRealtime, timing));
  if (w == nullptr) throw std::runtime_error("without access control the writer should be created locally");
  std::this_thread::sleep_for(std::chrono::seconds(2));
  for (int i = 0; i < n; ++i) {
    idl::AgentState st;
    st.agent_id(static_cast<std::uint16_t>(agent_id));
    st.seq(2000000 + static_cast<std::uint32_t>(i));
    st.mission_time_s(1e3);
    st.position_m()[0] = NAN;
    w->write(&st);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  fdds::PublicationMatchedStatus pm;
  w->get_publication_matched_status(pm);
  pub->delete_datawriter(w);
  p->delete_publisher(pub);
  p->delete_topic(t);
  factory->delete_participant(p);
  return pm.total_count;
}

/// Mission 1 flown by `swarm` (records and stats of every agent): each follower's steady
/// formation RMS within 2x the in-process ideal and <= 20 mm, no leader loss in flight (the
/// bounds of AgentRealtime.PaperMission1ThreeProcessesHoldTheFormation).
inline void ExpectMission1Formation(Swarm& swarm, const core::Mission& m, const char* what) {
  const auto L = agent::ReadRecord(swarm.Record(m.leader_id));
  for (const auto& slot : m.slots) {
    const auto F = agent::ReadRecord(swarm.Record(slot.id));
    const auto e = FormationErrors(F, L, slot.offset_m, slot.dz_m, m.steady_from_s, m.duration_s);
    ASSERT_GT(e.size(), 1000U) << "agent " << slot.id;
    const double rms = Rms(e), ideal = IdealRms(m, slot.id);
    const auto st = ReadJson(swarm.Stats(slot.id));
    std::printf(
        "%s agent %d: steady RMS %.2f mm (ideal %.2f mm), leader samples %llu, latency p50 %.0f us p99 %.0f us\n", what,
        slot.id, rms * 1e3, ideal * 1e3, st["leader_samples_received"].get<unsigned long long>(),
        st["latency_us"]["p50"].get<double>(), st["latency_us"]["p99"].get<double>());
    EXPECT_LE(rms, 2.0 * ideal) << "agent " << slot.id;
    EXPECT_LE(rms, 0.020) << "agent " << slot.id;
    for (const auto& ev : st["leader_loss_events"]) {
      EXPECT_GT(ev["t_s"].get<double>(), m.duration_s) << "agent " << slot.id << " lost its leader in flight";
    }
  }
}

}  // namespace swarm::test
