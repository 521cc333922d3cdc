#include "swarm/dds/participant.hpp"

#include <netdb.h>
#include <arpa/inet.h>
#include <sys/socket.h>

#include <charconv>
#include <fstream>
#include <regex>
#include <sstream>

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/rtps/attributes/ServerAttributes.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>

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

bool DefinesProfile(const std::string& xml, std::string_view name) {
  const std::regex re("profile_name\\s*=\\s*[\"']" + std::string(name) + "[\"']");
  return std::regex_search(xml, re);
}

}  // namespace

Participant::Participant(const ParticipantOptions& o) : domain_id_(o.domain_id) {
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos qos = factory->get_default_participant_qos();
  // Code defaults: a dead participant is forgotten after 3 s (Fast DDS default: 20 s), so
  // a killed agent's announce goes away quickly. Leader loss itself is detected on the state
  // topic (deadline, liveliness), much faster.
  qos.wire_protocol().builtin.discovery_config.leaseDuration = eprosima::fastrtps::Duration_t(3, 0);
  qos.wire_protocol().builtin.discovery_config.leaseDuration_announcementperiod =
      eprosima::fastrtps::Duration_t(1, 0);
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
        factory->get_participant_qos_from_profile(std::string(kProfileParticipant), qos) !=
            ReturnCode_t::RETCODE_OK) {
      throw DdsError("bad participant profile '" + std::string(kProfileParticipant) + "' in '" +
                     o.profile_file + "'");
    }
  }
  qos.name(o.name);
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
  // Without the shared-memory transport (udp_only.xml) data-sharing is switched off too:
  // both need /dev/shm, which the profile says is not there.
  shm_ = qos.transport().use_builtin_transports;
  for (const auto& t : qos.transport().user_transports) {
    if (std::dynamic_pointer_cast<eprosima::fastdds::rtps::SharedMemTransportDescriptor>(t)) shm_ = true;
  }
  participant_ = factory->create_participant(static_cast<fdds::DomainId_t>(o.domain_id), qos);
  if (participant_ == nullptr) {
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

void Participant::OnParticipantChange(std::function<void(const std::string& name, bool alive)> f) {
  participant_->set_listener(nullptr);
  listener_.f = std::move(f);
  // No status bubbles up here (every entity has its own listener); discovery callbacks do.
  participant_->set_listener(&listener_, fdds::StatusMask::none());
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
