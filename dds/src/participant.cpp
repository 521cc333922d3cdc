#include "swarm/dds/participant.hpp"

#include <arpa/inet.h>
#include <fastdds/rtps/attributes/ServerAttributes.h>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>
#include <netdb.h>
#include <sys/socket.h>

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <filesystem>
#include <fstream>
#include <memory>
#include <regex>
#include <sstream>

namespace swarm::dds {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

std::pair<std::string, std::uint16_t> ParseHostPort(std::string_view s) {
  const auto colon = s.rfind(':');
  if (colon == std::string_view::npos || colon == 0 || colon + 1 >= s.size()) {
    throw std::invalid_argument("expected HOST:PORT, got '" + std::string(s) + "'");
  }
  const std::string host(s.substr(0, colon));
  const std::string_view port_text = s.substr(colon + 1);
  unsigned port = 0;
  const auto [end, ec] = std::from_chars(port_text.data(), port_text.data() + port_text.size(), port);
  if (ec != std::errc() || end != port_text.data() + port_text.size() || port == 0 || port > 65535) {
    throw std::invalid_argument("bad port in '" + std::string(s) + "'");
  }
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* res = nullptr;
  if (getaddrinfo(host.c_str(), nullptr, &hints, &res) != 0 || res == nullptr) {
    throw std::invalid_argument("cannot resolve host '" + host + "'");
  }
  char buf[INET_ADDRSTRLEN] = {};
  const auto* addr = reinterpret_cast<const sockaddr_in*>(res->ai_addr);
  inet_ntop(AF_INET, &addr->sin_addr, buf, sizeof buf);
  freeaddrinfo(res);
  return {std::string(buf), static_cast<std::uint16_t>(port)};
}

namespace {

/// The first participant id of `domain` neither of whose unicast ports (metatraffic and user,
/// which the shared-memory transport uses as its port numbers too) has the lock file of a
/// shared-memory listener under /dev/shm (fastrtps_port<N>_el), or -1 if every id up to the
/// domain's last has one.
///
/// A live participant holds that lock (Fast DDS would move on to the next port anyway). A
/// participant killed with SIGKILL leaves it behind, unlocked: Fast DDS 2.9 then lets the next
/// participant that takes the same id replace the port by a new segment of the same name, but
/// a peer that had the old one open keeps writing into it unless its shared-memory watchdog
/// saw the dead listener frozen in its wait, which it cannot see if the listener was busy at
/// the kill (SharedMemGlobal's watchdog checks waiting listeners only). Such a peer never
/// reaches the restarted participant over shared memory: no endpoint match, a restarted agent
/// that gets no mission, a restarted server that hears no agent (docs/agents.md "Restarts and
/// shared memory"). A participant that exits cleanly removes its lock file and the next one
/// reuses its segment, which its peers still have open: that id is fine.
int FreshParticipantId(int domain, const eprosima::fastrtps::rtps::PortParameters& port, std::vector<int>* skipped) {
  const auto base = static_cast<long>(port.portBase) + static_cast<long>(port.domainIDGain) * domain;
  for (int id = 0;; ++id) {
    const long meta = base + port.offsetd1 + static_cast<long>(port.participantIDGain) * id;
    const long user = base + port.offsetd3 + static_cast<long>(port.participantIDGain) * id;
    // The last id whose ports stay inside this domain's range (Fast DDS's own limit).
    if (std::max(meta, user) - base >= port.domainIDGain || user > 65535) return -1;
    std::error_code ec;
    const bool used = std::filesystem::exists("/dev/shm/fastrtps_port" + std::to_string(meta) + "_el", ec) ||
                      std::filesystem::exists("/dev/shm/fastrtps_port" + std::to_string(user) + "_el", ec);
    if (!used) return id;
    if (skipped != nullptr) skipped->push_back(id);
  }
}

bool DefinesProfile(const std::string& xml, std::string_view name) {
  const std::regex re("profile_name\\s*=\\s*[\"']" + std::string(name) + "[\"']");
  return std::regex_search(xml, re);
}

}  // namespace

std::string ParticipantIdText(const Participant& p) {
  if (p.participant_id() < 0) return "";
  std::string out = " (id " + std::to_string(p.participant_id()) + " asked";
  const std::vector<int>& skipped = p.skipped_participant_ids();
  if (!skipped.empty()) {
    out += "; ids ";
    for (std::size_t i = 0; i < skipped.size();) {
      std::size_t j = i;
      while (j + 1 < skipped.size() && skipped[j + 1] == skipped[j] + 1) ++j;
      out += (i == 0 ? "" : ",") + std::to_string(skipped[i]) + (j > i ? "-" + std::to_string(skipped[j]) : "");
      i = j + 1;
    }
    out += " skipped: shared-memory port locked or left by a killed process";
  }
  return out + ")";
}

std::string PrefixText(const eprosima::fastrtps::rtps::GuidPrefix_t& p) {
  std::string out;
  for (std::size_t i = 0; i < eprosima::fastrtps::rtps::GuidPrefix_t::size; ++i) {
    char byte[4];
    std::snprintf(byte, sizeof byte, "%s%02x", i == 0 ? "" : ".", static_cast<unsigned>(p.value[i]));
    out += byte;
  }
  return out;
}

Participant::Participant(const ParticipantOptions& o) : domain_id_(o.domain_id) {
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos qos = factory->get_default_participant_qos();
  // Code defaults: a dead participant is forgotten after 3 s (Fast DDS default: 20 s), so
  // a killed agent's announce goes away quickly. Leader loss itself is detected on the state
  // topic (deadline, liveliness), much faster.
  qos.wire_protocol().builtin.discovery_config.leaseDuration = eprosima::fastrtps::Duration_t(3, 0);
  qos.wire_protocol().builtin.discovery_config.leaseDuration_announcementperiod = eprosima::fastrtps::Duration_t(1, 0);
  if (!o.profile_file.empty()) {
    std::ifstream in(o.profile_file);
    if (!in) throw DdsError("cannot read XML profiles file '" + o.profile_file + "'");
    std::ostringstream ss;
    ss << in.rdbuf();
    profile_text_ = ss.str();
    if (factory->load_XML_profiles_file(o.profile_file) != ReturnCode_t::RETCODE_OK) {
      throw DdsError("cannot load XML profiles file '" + o.profile_file + "' (see the Fast DDS log above)");
    }
    have_profiles_ = true;
    if (DefinesProfile(profile_text_, kProfileParticipant) &&
        factory->get_participant_qos_from_profile(std::string(kProfileParticipant), qos) != ReturnCode_t::RETCODE_OK) {
      throw DdsError("bad participant profile '" + std::string(kProfileParticipant) + "' in '" + o.profile_file + "'");
    }
  }
  qos.name(o.name);
  if (o.security) {
    // Builtin plugins of Fast DDS 2.9 (docs/security.md). The files are checked first so that a
    // bad one is named here rather than in a Fast DDS log line.
    const SecurityFiles& f = *o.security;
    CheckSecurityFiles(f);
    auto uri = [](const std::string& path) { return "file://" + std::filesystem::absolute(path).string(); };
    auto& props = qos.properties().properties();
    props.emplace_back("dds.sec.auth.plugin", "builtin.PKI-DH");
    props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_ca", uri(f.identity_ca));
    props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_certificate", uri(f.identity_certificate));
    props.emplace_back("dds.sec.auth.builtin.PKI-DH.private_key", uri(f.private_key));
    props.emplace_back("dds.sec.access.plugin", "builtin.Access-Permissions");
    props.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions_ca", uri(f.permissions_ca));
    props.emplace_back("dds.sec.access.builtin.Access-Permissions.governance", uri(f.governance));
    props.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions", uri(f.permissions));
    props.emplace_back("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
    secure_ = true;
    // The identity is the directory of the certificate in a make_pki.sh PKI (agent3, host0).
    security_identity_ = std::filesystem::absolute(f.identity_certificate).parent_path().filename().string();
    security_permissions_ = f.permissions;
  }
  if (!o.discovery_server.empty()) {
    const auto [ip, port] = ParseHostPort(o.discovery_server);
    eprosima::fastdds::rtps::RemoteServerAttributes server;
    if (!eprosima::fastdds::rtps::get_server_client_default_guidPrefix(o.discovery_server_id, server.guidPrefix)) {
      throw DdsError("bad discovery server id " + std::to_string(o.discovery_server_id));
    }
    eprosima::fastrtps::rtps::Locator_t loc;
    eprosima::fastrtps::rtps::IPLocator::setIPv4(loc, ip);
    loc.port = port;
    server.metatrafficUnicastLocatorList.push_back(loc);
    auto& disc = qos.wire_protocol().builtin.discovery_config;
    disc.discoveryProtocol = eprosima::fastrtps::rtps::DiscoveryProtocol_t::CLIENT;
    disc.m_DiscoveryServers.clear();
    disc.m_DiscoveryServers.push_back(server);
  }
  if ((o.shm_port_queue > 0 || o.udp_receive_buffer_bytes > 0) && qos.transport().use_builtin_transports &&
      qos.transport().user_transports.empty()) {
    auto shm = std::make_shared<eprosima::fastdds::rtps::SharedMemTransportDescriptor>();
    if (o.shm_port_queue > 0) shm->port_queue_capacity(o.shm_port_queue);
    auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
    udp->receiveBufferSize = o.udp_receive_buffer_bytes;
    qos.transport().use_builtin_transports = false;
    qos.transport().user_transports.push_back(shm);
    qos.transport().user_transports.push_back(udp);
  }
  // Without the shared-memory transport (udp_only.xml) data-sharing is switched off too:
  // both need /dev/shm, which the profile says is not there.
  shm_ = qos.transport().use_builtin_transports;
  for (const auto& t : qos.transport().user_transports) {
    if (std::dynamic_pointer_cast<eprosima::fastdds::rtps::SharedMemTransportDescriptor>(t)) shm_ = true;
  }
  auto& wire = qos.wire_protocol();
  bool chosen = false;
  if (shm_ && wire.participant_id < 0) {
    // Not a port a killed participant left behind (FreshParticipantId). A profile's own
    // participant id is kept.
    wire.participant_id = FreshParticipantId(o.domain_id, wire.port, &skipped_ids_);
    chosen = wire.participant_id >= 0;
  }
  participant_id_ = wire.participant_id;
  participant_ = factory->create_participant(static_cast<fdds::DomainId_t>(o.domain_id), qos);
  if (participant_ == nullptr && chosen) {
    // The id was taken meanwhile by another participant of this process: let Fast DDS choose.
    wire.participant_id = -1;
    participant_id_ = -1;
    participant_ = factory->create_participant(static_cast<fdds::DomainId_t>(o.domain_id), qos);
  }
  if (participant_ == nullptr) {
    if (secure_) {
      // The files passed the checks above; what is left is a permissions document without a
      // grant for this certificate's subject, or one not valid now / for this domain.
      throw DdsError("cannot create a secure DDS participant on domain " + std::to_string(o.domain_id) +
                     " with certificate '" + o.security->identity_certificate + "' and permissions '" +
                     o.security->permissions +
                     "' (no grant for this subject, domain or date? see the Fast DDS security log above)");
    }
    throw DdsError("cannot create a DDS participant on domain " + std::to_string(o.domain_id));
  }
  publisher_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (publisher_ == nullptr || subscriber_ == nullptr) {
    Teardown();
    throw DdsError("cannot create a DDS publisher/subscriber");
  }
}

Participant::~Participant() { Teardown(); }

void Participant::Teardown() {
  if (participant_ == nullptr) return;
  // Writers and readers belong to Writer/Reader objects destroyed before this; anything
  // still contained is deleted here, in the order Fast DDS requires.
  if (publisher_ != nullptr) {
    publisher_->delete_contained_entities();
    participant_->delete_publisher(publisher_);
    publisher_ = nullptr;
  }
  if (subscriber_ != nullptr) {
    subscriber_->delete_contained_entities();
    participant_->delete_subscriber(subscriber_);
    subscriber_ = nullptr;
  }
  for (auto& [name, topic] : topics_) participant_->delete_topic(topic);
  topics_.clear();
  participant_->set_listener(nullptr);
  fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  participant_ = nullptr;
}

void Participant::Listener::on_participant_discovery(fdds::DomainParticipant*,
                                                     eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) {
  using Status = eprosima::fastrtps::rtps::ParticipantDiscoveryInfo::DISCOVERY_STATUS;
  if (!f) return;
  const std::string name = info.info.m_participantName.to_string();
  if (info.status == Status::DISCOVERED_PARTICIPANT) f(name, true);
  if (info.status == Status::REMOVED_PARTICIPANT || info.status == Status::DROPPED_PARTICIPANT) f(name, false);
}

#if HAVE_SECURITY
void Participant::Listener::onParticipantAuthentication(
    fdds::DomainParticipant*, eprosima::fastrtps::rtps::ParticipantAuthenticationInfo&& info) {
  using Status = eprosima::fastrtps::rtps::ParticipantAuthenticationInfo::AUTHENTICATION_STATUS;
  if (!on_auth) return;
  std::ostringstream guid;
  guid << info.guid;
  on_auth(guid.str(), info.status == Status::AUTHORIZED_PARTICIPANT);
}
#endif

void Participant::InstallListener() {
  // No status bubbles up here (every entity has its own listener); discovery and
  // authentication callbacks do.
  participant_->set_listener(&listener_, fdds::StatusMask::none());
}

void Participant::OnParticipantChange(std::function<void(const std::string& name, bool alive)> f) {
  participant_->set_listener(nullptr);
  listener_.f = std::move(f);
  InstallListener();
}

void Participant::OnAuthentication(std::function<void(const std::string& guid, bool authorized)> f) {
  participant_->set_listener(nullptr);
  listener_.on_auth = std::move(f);
  InstallListener();
}

std::string Participant::EndpointRefused(bool writer, const std::string& topic) const {
  std::string m = std::string("cannot create a data ") + (writer ? "writer" : "reader") + " on '" + topic + "'";
  if (!secure_) return m;
  // Under DDS Security the usual reason: the access-control plugin checked the topic against
  // this identity's signed permissions (docs/security.md "Host identities").
  return m + ": DDS Security identity '" + security_identity_ + "' may not " + (writer ? "publish" : "subscribe to") +
         " it (its permissions '" + security_permissions_ + "' grant no such topic; see the Fast DDS log above)";
}

fdds::Topic* Participant::GetTopic(const std::string& name, fdds::TypeSupport type) {
  std::lock_guard<std::mutex> lock(mu_);
  if (auto it = topics_.find(name); it != topics_.end()) return it->second;
  if (participant_->find_type(type.get_type_name()).empty() &&
      type.register_type(participant_) != ReturnCode_t::RETCODE_OK) {
    throw DdsError("cannot register type '" + type.get_type_name() + "'");
  }
  fdds::Topic* t = participant_->create_topic(name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  if (t == nullptr) throw DdsError("cannot create topic '" + name + "'");
  topics_.emplace(name, t);
  return t;
}

WriterQos Participant::WriterQosFor(std::string_view profile, const WriterQos& fallback) const {
  WriterQos q = fallback;
  if (have_profiles_ && DefinesProfile(profile_text_, profile) &&
      publisher_->get_datawriter_qos_from_profile(std::string(profile), q) != ReturnCode_t::RETCODE_OK) {
    throw DdsError("bad data_writer profile '" + std::string(profile) + "'");
  }
  if (!shm_) q.data_sharing().off();
  return q;
}

ReaderQos Participant::ReaderQosFor(std::string_view profile, const ReaderQos& fallback) const {
  ReaderQos q = fallback;
  if (have_profiles_ && DefinesProfile(profile_text_, profile) &&
      subscriber_->get_datareader_qos_from_profile(std::string(profile), q) != ReturnCode_t::RETCODE_OK) {
    throw DdsError("bad data_reader profile '" + std::string(profile) + "'");
  }
  if (!shm_) q.data_sharing().off();
  return q;
}

}  // namespace swarm::dds
