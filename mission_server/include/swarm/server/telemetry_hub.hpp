// Fan-out of telemetry to Server-Sent-Events clients. A stream (one per mission, plus the
// live stream of all agents) is fed by the service's worker; every batch is serialized once
// and shared by all subscribers. Each subscriber has a bounded queue: a client that falls
// that far behind is dropped (its stream ends), so a slow client never blocks the producer
// or the other clients. A ring of recent batches lets a reconnecting client resume after
// its Last-Event-ID.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace swarm::server {

/// One SSE event, already in wire format ("id: 7\nevent: telemetry\ndata: {...}\n\n").
struct SseEvent {
  std::uint64_t id = 0;  ///< batch sequence number; 0 for events without an id (status)
  std::shared_ptr<const std::string> text;
  std::int64_t built_real_ns = 0;  ///< when the batch was built (latency accounting)
};

class Subscription {
 public:
  enum class Pop : std::uint8_t { kEvent, kTimeout, kClosed, kDropped };

  explicit Subscription(std::size_t capacity) : capacity_(capacity) {}
  /// Waits up to `timeout` for the next event. kClosed once the stream ended and every
  /// queued event was taken; kDropped if this subscriber fell behind by `capacity` events.
  Pop Next(SseEvent& out, std::chrono::milliseconds timeout);
  /// Ends this subscription (the client went away); the stream forgets it at its next push.
  void Cancel();
  [[nodiscard]] bool cancelled() const;

 private:
  friend class TelemetryStream;
  /// false: queue full, the subscriber is now dropped.
  bool Push(const SseEvent& e);
  void Close();

  const std::size_t capacity_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<SseEvent> backlog_;  ///< replayed from the ring at subscribe time (not bounded)
  std::deque<SseEvent> queue_;    ///< live events (bounded)
  bool closed_ = false;
  bool dropped_ = false;
  bool cancelled_ = false;
};

class TelemetryStream {
 public:
  /// ring: batches kept for Last-Event-ID; client_queue: events a client may lag behind.
  TelemetryStream(std::size_t ring, std::size_t client_queue);

  /// A new subscriber. With last_event_id, it first gets the ring's batches after that id
  /// (in order), then the live ones, with no gap and no repeat in between.
  std::shared_ptr<Subscription> Subscribe(std::optional<std::uint64_t> last_event_id = std::nullopt);
  /// A batch (id > 0, kept in the ring) or an id-less event (status), to every subscriber.
  void Publish(const SseEvent& e);
  /// The stream is over (mission finished): subscribers get what is queued, then kClosed.
  void Close();

  [[nodiscard]] bool closed() const;
  [[nodiscard]] std::size_t subscribers() const;
  [[nodiscard]] std::uint64_t dropped() const;
  [[nodiscard]] std::uint64_t last_id() const;
  [[nodiscard]] std::uint64_t published() const;

 private:
  const std::size_t ring_capacity_;
  const std::size_t client_queue_;
  mutable std::mutex mu_;
  std::deque<SseEvent> ring_;
  std::vector<std::shared_ptr<Subscription>> subs_;
  bool closed_ = false;
  std::uint64_t dropped_ = 0;
  std::uint64_t last_id_ = 0;
  std::uint64_t published_ = 0;
};

}  // namespace swarm::server
