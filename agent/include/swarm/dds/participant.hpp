// One DDS participant per process (ARCHITECTURE.md "DDS"), created in a constructor that
// checks every entity and torn down in order: the Writer/Reader objects (data writers and
// readers) go first, then ~Participant deletes publisher, subscriber, topics, participant,
// so that Fast DDS removes its shared-memory segments under /dev/shm.
#pragma once

#include <cstdint>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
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

#include "swarm/dds/qos.hpp"
#include "swarm/idl/swarmPubSubTypes.h"

namespace swarm::dds {

/// A DDS entity could not be created or configured (bad profile, bad domain, ...).
class DdsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// DDS Security (docs/security.md): the files of one identity, as scripts/make_pki.sh lays
/// them out. Plain paths (not file:// URIs).
struct SecurityFiles {
  std::string identity_ca;           ///< CA that signs every identity certificate
  std::string identity_certificate;  ///< this participant's certificate (PEM)
  std::string private_key;           ///< its private key (PEM)
  std::string permissions_ca;        ///< CA that signs governance and permissions
  std::string governance;            ///< signed domain governance (S/MIME)
  std::string permissions;           ///< signed permissions of this identity (S/MIME)
};

/// The files of `identity` (agent<N>, server, ctl) in a directory made by scripts/make_pki.sh:
/// DIR/ca_cert.pem, DIR/governance.p7s, DIR/<identity>/{cert.pem,key.pem,permissions.p7s}.
/// Only builds the paths; the participant checks them.
SecurityFiles SecurityFilesIn(const std::string& dir, const std::string& identity);
/// The identity name of agent `id` in a make_pki.sh directory: "agent<id>".
std::string AgentIdentity(int agent_id);
/// A GUID prefix (the 12 bytes naming a participant) as "01.0f.2a...", for logs.
std::string PrefixText(const eprosima::fastrtps::rtps::GuidPrefix_t& p);
class Participant;
/// For logs: " (id 3 asked)", with the lower ids skipped because a shared-memory listener of
/// theirs is live or was killed (" (id 5 asked; ids 0-2,4 skipped: shared-memory port locked or
/// left by a killed process)"), or "" when Fast DDS chose the id. "Asked": two participants
/// that start at once may ask for the same id; Fast DDS then moves the second one's ports on.
std::string ParticipantIdText(const Participant& p);
/// Checks that every file exists and is what it should be (certificates and key parse, the key
/// belongs to the certificate, the certificate is signed by the identity CA, the documents are
/// signed by the permissions CA). Throws DdsError naming the file and what is wrong.
void CheckSecurityFiles(const SecurityFiles& f);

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

/// Status callbacks of an endpoint. They run on DDS threads: they may only copy, count or
/// enqueue (STYLE.md: listeners only enqueue).
struct EndpointEvents {
  std::function<void(int current_count)> on_matched;
  /// Readers: a remote writer matched (`matched` true) or went away; its GUID (the first 12
  /// bytes, the GUID prefix, name its participant).
  std::function<void(const eprosima::fastrtps::rtps::GUID_t& writer, bool matched)> on_writer_matched;
  std::function<void(std::string_view policy)> on_incompatible_qos;
  std::function<void(std::uint32_t total_count)> on_deadline_missed;  ///< readers
  /// Readers: number of alive / not-alive writers after a liveliness change.
  std::function<void(int alive_count, int not_alive_count)> on_liveliness_changed;
};

namespace detail {
/// A generated type support that refuses a malformed payload instead of throwing. The
/// generated deserialize() catches only fastcdr's NotEnoughMemoryException; a payload with an
/// unknown encapsulation kind or a boolean byte other than 0 and 1 throws BadParamException,
/// which would leave take_next_sample() on the DDS listener thread and end the process (found
/// by fuzz/fuzz_convert.cpp). Same type name, so it matches the generated type on the wire.
template <typename Generated>
class Checked : public Generated {
 public:
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    try {
      return Generated::deserialize(payload, data);
    } catch (const std::exception&) {  // fastcdr's exceptions derive from std::exception
      return false;
    }
  }
};
template <typename T>
struct PubSubOf;
template <>
struct PubSubOf<idl::AgentState> {
  using type = Checked<idl::AgentStatePubSubType>;
};
template <>
struct PubSubOf<idl::AgentAnnounce> {
  using type = Checked<idl::AgentAnnouncePubSubType>;
};
template <>
struct PubSubOf<idl::MissionSpec> {
  using type = Checked<idl::MissionSpecPubSubType>;
};
template <>
struct PubSubOf<idl::Command> {
  using type = Checked<idl::CommandPubSubType>;
};
template <>
struct PubSubOf<idl::ClockFrame> {
  using type = Checked<idl::ClockFramePubSubType>;
};
template <>
struct PubSubOf<idl::ClockAck> {
  using type = Checked<idl::ClockAckPubSubType>;
};
}  // namespace detail

/// A data writer of T on one topic; deleted (before the participant) by the destructor.
template <typename T>
class Writer {
 public:
  Writer(Participant& p, const std::string& topic, std::string_view profile, const WriterQos& qos,
         EndpointEvents events = {});
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  /// Publishes one sample; false if Fast DDS refused it (logged by the caller).
  bool Write(T& sample) { return writer_->write(&sample); }
  /// Matched readers.
  [[nodiscard]] int matched() const;
  /// Blocks until every matched reliable reader acknowledged, or the timeout.
  bool WaitForAcks(double timeout_s);
  [[nodiscard]] eprosima::fastdds::dds::DataWriter* raw() const { return writer_; }

 private:
  class Listener : public eprosima::fastdds::dds::DataWriterListener {
   public:
    explicit Listener(EndpointEvents ev) : ev_(std::move(ev)) {}
    void on_publication_matched(eprosima::fastdds::dds::DataWriter*,
                                const eprosima::fastdds::dds::PublicationMatchedStatus& s) override {
      if (ev_.on_matched) ev_.on_matched(s.current_count);
    }
    void on_offered_incompatible_qos(eprosima::fastdds::dds::DataWriter*,
                                     const eprosima::fastdds::dds::OfferedIncompatibleQosStatus& s) override {
      if (ev_.on_incompatible_qos) ev_.on_incompatible_qos(QosPolicyName(s.last_policy_id));
    }

   private:
    EndpointEvents ev_;
  };

  Participant& p_;
  Listener listener_;
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
};

/// A data reader of T. `on_sample` runs on a DDS thread for every sample taken (including
/// instance-state changes: check info.valid_data before using the data).
template <typename T>
class Reader {
 public:
  using OnSample = std::function<void(const T& data, const eprosima::fastdds::dds::SampleInfo& info)>;
  Reader(Participant& p, const std::string& topic, std::string_view profile, const ReaderQos& qos, OnSample on_sample,
         EndpointEvents events = {});
  ~Reader();
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  [[nodiscard]] int matched() const;
  [[nodiscard]] eprosima::fastdds::dds::DataReader* raw() const { return reader_; }

 private:
  class Listener : public eprosima::fastdds::dds::DataReaderListener {
   public:
    Listener(OnSample f, EndpointEvents ev) : f_(std::move(f)), ev_(std::move(ev)) {}
    void on_data_available(eprosima::fastdds::dds::DataReader* r) override {
      eprosima::fastdds::dds::SampleInfo info;
      while (r->take_next_sample(&buf_, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
        if (f_) f_(buf_, info);
      }
    }
    void on_subscription_matched(eprosima::fastdds::dds::DataReader*,
                                 const eprosima::fastdds::dds::SubscriptionMatchedStatus& s) override {
      if (ev_.on_writer_matched && s.current_count_change != 0) {
        eprosima::fastrtps::rtps::GUID_t g;
        eprosima::fastrtps::rtps::iHandle2GUID(g, s.last_publication_handle);
        ev_.on_writer_matched(g, s.current_count_change > 0);
      }
      if (ev_.on_matched) ev_.on_matched(s.current_count);
    }
    void on_requested_deadline_missed(eprosima::fastdds::dds::DataReader*,
                                      const eprosima::fastdds::dds::RequestedDeadlineMissedStatus& s) override {
      if (ev_.on_deadline_missed) ev_.on_deadline_missed(static_cast<std::uint32_t>(s.total_count));
    }
    void on_liveliness_changed(eprosima::fastdds::dds::DataReader*,
                               const eprosima::fastdds::dds::LivelinessChangedStatus& s) override {
      if (ev_.on_liveliness_changed) ev_.on_liveliness_changed(s.alive_count, s.not_alive_count);
    }
    void on_requested_incompatible_qos(eprosima::fastdds::dds::DataReader*,
                                       const eprosima::fastdds::dds::RequestedIncompatibleQosStatus& s) override {
      if (ev_.on_incompatible_qos) ev_.on_incompatible_qos(QosPolicyName(s.last_policy_id));
    }

   private:
    OnSample f_;
    EndpointEvents ev_;
    T buf_{};  // taken into; only touched by the one DDS thread that calls the listener
  };

  Participant& p_;
  Listener listener_;
  eprosima::fastdds::dds::DataReader* reader_ = nullptr;
};

// ---- implementation ----

template <typename T>
Writer<T>::Writer(Participant& p, const std::string& topic, std::string_view profile, const WriterQos& qos,
                  EndpointEvents events)
    : p_(p), listener_(std::move(events)) {
  auto* t = p.GetTopic<typename detail::PubSubOf<T>::type>(topic);
  writer_ = p.publisher()->create_datawriter(t, p.WriterQosFor(profile, qos), &listener_,
                                             eprosima::fastdds::dds::StatusMask::all());
  if (writer_ == nullptr) throw DdsError(p.EndpointRefused(true, topic));
}

template <typename T>
Writer<T>::~Writer() {
  writer_->set_listener(nullptr);
  p_.publisher()->delete_datawriter(writer_);
}

template <typename T>
int Writer<T>::matched() const {
  eprosima::fastdds::dds::PublicationMatchedStatus s;
  writer_->get_publication_matched_status(s);
  return s.current_count;
}

template <typename T>
bool Writer<T>::WaitForAcks(double timeout_s) {
  return writer_->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(static_cast<long double>(timeout_s))) ==
         eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
}

template <typename T>
Reader<T>::Reader(Participant& p, const std::string& topic, std::string_view profile, const ReaderQos& qos,
                  OnSample on_sample, EndpointEvents events)
    : p_(p), listener_(std::move(on_sample), std::move(events)) {
  auto* t = p.GetTopic<typename detail::PubSubOf<T>::type>(topic);
  reader_ = p.subscriber()->create_datareader(t, p.ReaderQosFor(profile, qos), &listener_,
                                              eprosima::fastdds::dds::StatusMask::all());
  if (reader_ == nullptr) throw DdsError(p.EndpointRefused(false, topic));
}

template <typename T>
Reader<T>::~Reader() {
  reader_->set_listener(nullptr);
  p_.subscriber()->delete_datareader(reader_);
}

template <typename T>
int Reader<T>::matched() const {
  eprosima::fastdds::dds::SubscriptionMatchedStatus s;
  reader_->get_subscription_matched_status(s);
  return s.current_count;
}

}  // namespace swarm::dds
