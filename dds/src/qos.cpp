#include "swarm/dds/qos.hpp"

namespace swarm::dds {

namespace dds = eprosima::fastdds::dds;
using eprosima::fastrtps::Duration_t;

namespace {

Duration_t Seconds(double s) { return Duration_t(static_cast<long double>(s)); }

template <typename Qos>
void Reliable(Qos& q, bool transient_local, int depth) {
  q.reliability().kind = dds::RELIABLE_RELIABILITY_QOS;
  q.durability().kind = transient_local ? dds::TRANSIENT_LOCAL_DURABILITY_QOS : dds::VOLATILE_DURABILITY_QOS;
  q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = depth;
}

WriterQos ReliableWriter(bool transient_local, int depth) {
  WriterQos q = dds::DATAWRITER_QOS_DEFAULT;
  Reliable(q, transient_local, depth);
  // Repair losses quickly (the default heartbeat period is 3 s).
  q.reliable_writer_qos().times.heartbeatPeriod = Seconds(0.05);
  q.reliability().max_blocking_time = Seconds(0.1);
  return q;
}

ReaderQos ReliableReader(bool transient_local, int depth) {
  ReaderQos q = dds::DATAREADER_QOS_DEFAULT;
  Reliable(q, transient_local, depth);
  return q;
}

}  // namespace

std::string StateTopic(int agent_id) { return "swarm/agent/" + std::to_string(agent_id) + "/state"; }

WriterQos StateWriterQos(Mode mode, const StateTiming& t) {
  if (mode == Mode::kLockstep) return ReliableWriter(true, kLockstepStateDepth);
  WriterQos q = dds::DATAWRITER_QOS_DEFAULT;
  q.reliability().kind = dds::BEST_EFFORT_RELIABILITY_QOS;
  q.durability().kind = dds::VOLATILE_DURABILITY_QOS;
  q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = 1;
  q.deadline().period = Seconds(t.deadline_s());
  q.liveliness().kind = dds::MANUAL_BY_TOPIC_LIVELINESS_QOS;
  q.liveliness().lease_duration = Seconds(t.lease_s());
  q.liveliness().announcement_period = Seconds(t.lease_s() / 2.0);
  return q;
}

ReaderQos StateReaderQos(Mode mode, const StateTiming& t) {
  if (mode == Mode::kLockstep) return ReliableReader(true, kLockstepStateDepth);
  ReaderQos q = dds::DATAREADER_QOS_DEFAULT;
  q.reliability().kind = dds::BEST_EFFORT_RELIABILITY_QOS;
  q.durability().kind = dds::VOLATILE_DURABILITY_QOS;
  q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = 4;  // the listener takes every sample; this only absorbs bursts
  q.deadline().period = Seconds(t.deadline_s());
  q.liveliness().kind = dds::MANUAL_BY_TOPIC_LIVELINESS_QOS;
  q.liveliness().lease_duration = Seconds(t.lease_s());
  return q;
}

/// Keyed topics (announce, clock_ack) hold one instance per agent; Fast DDS's default
/// resource limits allow only 10 instances.
template <typename Qos>
void OneInstancePerAgent(Qos& q) {
  q.resource_limits().max_instances = kMaxKeyedInstances;
  q.resource_limits().max_samples_per_instance = 1;
  q.resource_limits().max_samples = kMaxKeyedInstances;
  q.resource_limits().allocated_samples = 16;
}

template <typename Qos>
Qos BestEffortVolatile(Qos q, int depth) {
  q.reliability().kind = dds::BEST_EFFORT_RELIABILITY_QOS;
  q.durability().kind = dds::VOLATILE_DURABILITY_QOS;
  q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = depth;
  return q;
}

WriterQos HostStatesWriterQos(Mode mode) {
  if (mode == Mode::kLockstep) return ReliableWriter(true, kLockstepHostStatesDepth);
  WriterQos q = BestEffortVolatile<WriterQos>(dds::DATAWRITER_QOS_DEFAULT, 1);
  // Asynchronous, as the announce writer: a large host's batch spans several datagrams (up to
  // 1024 agents of about 90 bytes), and the publisher thread does not wait on their sends.
  q.publish_mode().kind = dds::ASYNCHRONOUS_PUBLISH_MODE;
  return q;
}

ReaderQos HostStatesReaderQos(Mode mode) {
  if (mode == Mode::kLockstep) {
    ReaderQos q = ReliableReader(true, kLockstepHostStatesDepth);
    q.resource_limits().max_instances = kMaxKeyedInstances;  // one instance per host
    q.resource_limits().max_samples_per_instance = kLockstepHostStatesDepth;
    q.resource_limits().max_samples = kMaxKeyedInstances * kLockstepHostStatesDepth;
    q.resource_limits().allocated_samples = 16;
    return q;
  }
  ReaderQos q = BestEffortVolatile<ReaderQos>(dds::DATAREADER_QOS_DEFAULT, 1);
  OneInstancePerAgent(q);  // one instance per host: at most as many as agents
  return q;
}

WriterQos AnnounceWriterQos() {
  // Asynchronous: the control loop must never wait on a send (Fast DDS's shared-memory
  // transport may block on the port of a participant that was just killed).
  WriterQos q = ReliableWriter(true, 1);
  q.publish_mode().kind = dds::ASYNCHRONOUS_PUBLISH_MODE;
  OneInstancePerAgent(q);  // a host writes one instance per hosted agent
  return q;
}
ReaderQos AnnounceReaderQos() {
  ReaderQos q = ReliableReader(true, 1);
  OneInstancePerAgent(q);
  return q;
}
WriterQos MissionWriterQos() { return ReliableWriter(true, 1); }
ReaderQos MissionReaderQos() { return ReliableReader(true, 1); }
WriterQos CommandWriterQos() { return ReliableWriter(false, 32); }
ReaderQos CommandReaderQos() { return ReliableReader(false, 32); }
WriterQos ClockWriterQos() { return ReliableWriter(true, 1); }
ReaderQos ClockReaderQos() { return ReliableReader(true, 1); }
WriterQos ClockAckWriterQos() {
  WriterQos q = ReliableWriter(true, 1);
  OneInstancePerAgent(q);  // a host acks for each hosted agent
  return q;
}
ReaderQos ClockAckReaderQos() {
  ReaderQos q = ReliableReader(true, 1);
  OneInstancePerAgent(q);
  return q;
}

WriterQos TimesyncWriterQos() { return BestEffortVolatile<WriterQos>(dds::DATAWRITER_QOS_DEFAULT, 16); }
ReaderQos TimesyncReaderQos() { return BestEffortVolatile<ReaderQos>(dds::DATAREADER_QOS_DEFAULT, 16); }

std::string_view QosPolicyName(std::uint32_t id) {
  switch (id) {
    case dds::DURABILITY_QOS_POLICY_ID:
      return "durability";
    case dds::PRESENTATION_QOS_POLICY_ID:
      return "presentation";
    case dds::DEADLINE_QOS_POLICY_ID:
      return "deadline";
    case dds::LATENCYBUDGET_QOS_POLICY_ID:
      return "latency_budget";
    case dds::OWNERSHIP_QOS_POLICY_ID:
      return "ownership";
    case dds::LIVELINESS_QOS_POLICY_ID:
      return "liveliness";
    case dds::PARTITION_QOS_POLICY_ID:
      return "partition";
    case dds::RELIABILITY_QOS_POLICY_ID:
      return "reliability";
    case dds::DESTINATIONORDER_QOS_POLICY_ID:
      return "destination_order";
    case dds::HISTORY_QOS_POLICY_ID:
      return "history";
    case dds::DATAREPRESENTATION_QOS_POLICY_ID:
      return "data_representation";
    case dds::TYPECONSISTENCYENFORCEMENT_QOS_POLICY_ID:
      return "type_consistency";
    case dds::DISABLEPOSITIVEACKS_QOS_POLICY_ID:
      return "disable_positive_acks";
    default:
      return "other";
  }
}

}  // namespace swarm::dds
