// One DDS participant per process (ARCHITECTURE.md "DDS"), created in a constructor that
// checks every entity and torn down in order: the Writer/Reader objects of endpoint.hpp go
// first, then ~Participant deletes publisher, subscriber, topics, participant, so that Fast
// DDS removes its shared-memory segments under /dev/shm.
#pragma once

#include <cstdint>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "swarm/dds/error.hpp"
#include "swarm/dds/qos.hpp"
#include "swarm/dds/security.hpp"
#include "swarm/idl/swarmPubSubTypes.h"

namespace swarm::dds {

/// A GUID prefix (the 12 bytes naming a participant) as "01.0f.2a...", for logs.
std::string PrefixText(const eprosima::fastrtps::rtps::GuidPrefix_t& p);
class Participant;
/// For logs: " (id 3 asked)", with the lower ids skipped because a shared-memory listener of
/// theirs is live or was killed (" (id 5 asked; ids 0-2,4 skipped: shared-memory port locked or
/// left by a killed process)"), or "" when Fast DDS chose the id. "Asked": two participants
/// that start at once may ask for the same id; Fast DDS then moves the second one's ports on.
std::string ParticipantIdText(const Participant& p);

struct ParticipantOptions {
  int domain_id = 0;
  std::string name = "swarm";
  /// Fast DDS XML profiles file; profiles named as in qos.hpp replace the code defaults.
  std::string profile_file;
  /// "HOST:PORT" of a Fast DDS Discovery Server (`fastdds discovery -i ID -l HOST -p PORT`);
  /// empty: simple (multicast) discovery or whatever the profile says.
  std::string discovery_server;
  int discovery_server_id = 0;  ///< the server's -i; gives its GUID prefix
  /// DDS Security: builtin PKI-DH authentication, Access-Permissions and AES-GCM-GMAC with
  /// these files (checked first: a bad file is a DdsError naming it). Empty: no security.
  std::optional<SecurityFiles> security;
  /// Receive buffers of a participant that reads many writers (the server: 200 agents at
  /// 100 Hz are 20,000 samples/s, and a receive thread held up on a busy CPU loses what
  /// overflows): the shared-memory listening port's queue in messages (Fast DDS's default: 512,
  /// 25 ms of that), and the UDP sockets' receive buffer in bytes (the kernel's default,
  /// net.core.rmem_default, 208 KiB here: 15 ms of it; the kernel caps the request at
  /// net.core.rmem_max). 0: Fast DDS's default. They apply only when the profile does not set
  /// the participant's transports (the builtin pair, UDPv4 and shared memory, is then made in
  /// code with these sizes).
  std::uint32_t shm_port_queue = 0;
  std::uint32_t udp_receive_buffer_bytes = 0;
};

/// Parses "HOST:PORT" (HOST a name or dotted IPv4 address) into an IPv4 address and port.
/// Throws std::invalid_argument.
std::pair<std::string, std::uint16_t> ParseHostPort(std::string_view s);

class Participant {
 public:
  explicit Participant(const ParticipantOptions& options);  ///< throws DdsError
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  /// The topic `name` of type T (registered on first use); owned by the participant.
  template <typename PubSubType>
  eprosima::fastdds::dds::Topic* GetTopic(const std::string& name);

  /// `fallback` unless the loaded XML file defines a data writer/reader profile `profile`.
  WriterQos WriterQosFor(std::string_view profile, const WriterQos& fallback) const;
  ReaderQos ReaderQosFor(std::string_view profile, const ReaderQos& fallback) const;

  /// Called (on a DDS thread: copy or enqueue only) with the name of every remote participant
  /// that is discovered (alive = true) or removed / dropped after its lease (alive = false).
  void OnParticipantChange(std::function<void(const std::string& name, bool alive)> f);
  /// DDS Security: called (on a DDS thread: copy or enqueue only) with the GUID of every remote
  /// participant whose authentication succeeded (authorized = true) or failed.
  void OnAuthentication(std::function<void(const std::string& guid, bool authorized)> f);
  [[nodiscard]] bool secure() const { return secure_; }
  /// The error text of a data writer (or reader) on `topic` that Fast DDS did not create; under
  /// DDS Security it names the identity and its permissions file (the usual reason is a topic
  /// that the permissions do not grant).
  [[nodiscard]] std::string EndpointRefused(bool writer, const std::string& topic) const;

  [[nodiscard]] eprosima::fastdds::dds::DomainParticipant* raw() const { return participant_; }
  [[nodiscard]] eprosima::fastdds::dds::Publisher* publisher() const { return publisher_; }
  [[nodiscard]] eprosima::fastdds::dds::Subscriber* subscriber() const { return subscriber_; }
  [[nodiscard]] int domain_id() const { return domain_id_; }
  /// The participant id asked of Fast DDS (-1: Fast DDS chose), and the lower ids skipped
  /// because a shared-memory listener's lock file of theirs exists (docs/agents.md "Restarts
  /// and shared memory").
  [[nodiscard]] int participant_id() const { return participant_id_; }
  [[nodiscard]] const std::vector<int>& skipped_participant_ids() const { return skipped_ids_; }

 private:
  eprosima::fastdds::dds::Topic* GetTopic(const std::string& name, eprosima::fastdds::dds::TypeSupport type);
  void Teardown();
  void InstallListener();

  class Listener : public eprosima::fastdds::dds::DomainParticipantListener {
   public:
    void on_participant_discovery(eprosima::fastdds::dds::DomainParticipant*,
                                  eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override;
#if HAVE_SECURITY
    void onParticipantAuthentication(eprosima::fastdds::dds::DomainParticipant*,
                                     eprosima::fastrtps::rtps::ParticipantAuthenticationInfo&& info) override;
#endif
    std::function<void(const std::string&, bool)> f;
    std::function<void(const std::string&, bool)> on_auth;
  };
  Listener listener_;

  int domain_id_ = 0;
  int participant_id_ = -1;
  std::vector<int> skipped_ids_;
  bool have_profiles_ = false;
  bool shm_ = true;                   ///< the shared-memory transport is in use
  bool secure_ = false;               ///< DDS Security plugins configured
  std::string security_identity_;     ///< its identity (directory name in the PKI), for errors
  std::string security_permissions_;  ///< its permissions file, for errors
  std::string profile_text_;          ///< to know which profile names the file defines
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  std::mutex mu_;
  std::map<std::string, eprosima::fastdds::dds::Topic*> topics_;
};

template <typename PubSubType>
eprosima::fastdds::dds::Topic* Participant::GetTopic(const std::string& name) {
  return GetTopic(name, eprosima::fastdds::dds::TypeSupport(new PubSubType()));
}

}  // namespace swarm::dds
