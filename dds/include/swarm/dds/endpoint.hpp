// Data writers and readers of one participant (participant.hpp): typed, checked on creation
// (a refused endpoint is a DdsError naming the topic), deleted before the participant.
#pragma once

#include <cstdint>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <functional>
#include <string>
#include <string_view>

#include "swarm/dds/participant.hpp"
#include "swarm/idl/swarmPubSubTypes.h"

namespace swarm::dds {

/// Status callbacks of an endpoint. They run on DDS threads: they may only copy, count or
/// enqueue (docs/STYLE.md 15).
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
template <>
struct PubSubOf<idl::HostStates> {
  using type = Checked<idl::HostStatesPubSubType>;
};
template <>
struct PubSubOf<idl::TimesyncRequest> {
  using type = Checked<idl::TimesyncRequestPubSubType>;
};
template <>
struct PubSubOf<idl::TimesyncResponse> {
  using type = Checked<idl::TimesyncResponsePubSubType>;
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
