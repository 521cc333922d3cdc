#include "swarm/server/telemetry_hub.hpp"

#include <algorithm>

namespace swarm::server {

Subscription::Pop Subscription::Next(SseEvent& out, std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mu_);
  auto ready = [this] { return dropped_ || cancelled_ || !backlog_.empty() || !queue_.empty() || closed_; };
  if (!cv_.wait_for(lock, timeout, ready)) return Pop::kTimeout;
  if (dropped_ || cancelled_) return Pop::kDropped;
  if (!backlog_.empty()) {
    out = std::move(backlog_.front());
    backlog_.pop_front();
    return Pop::kEvent;
  }
  if (!queue_.empty()) {
    out = std::move(queue_.front());
    queue_.pop_front();
    return Pop::kEvent;
  }
  return Pop::kClosed;
}

void Subscription::Cancel() {
  std::lock_guard<std::mutex> lock(mu_);
  cancelled_ = true;
  backlog_.clear();
  queue_.clear();
  cv_.notify_all();
}

bool Subscription::cancelled() const {
  std::lock_guard<std::mutex> lock(mu_);
  return cancelled_;
}

bool Subscription::Push(const SseEvent& e) {
  std::lock_guard<std::mutex> lock(mu_);
  if (cancelled_ || dropped_) return false;
  if (queue_.size() >= capacity_) {
    dropped_ = true;  // fell too far behind: end its stream rather than skip batches silently
    queue_.clear();
    backlog_.clear();
    cv_.notify_all();
    return false;
  }
  queue_.push_back(e);
  cv_.notify_all();
  return true;
}

void Subscription::Close() {
  std::lock_guard<std::mutex> lock(mu_);
  closed_ = true;
  cv_.notify_all();
}

TelemetryStream::TelemetryStream(std::size_t ring, std::size_t client_queue)
    : ring_capacity_(ring), client_queue_(std::max<std::size_t>(1, client_queue)) {}

std::shared_ptr<Subscription> TelemetryStream::Subscribe(std::optional<std::uint64_t> last_event_id) {
  auto sub = std::make_shared<Subscription>(client_queue_);
  std::lock_guard<std::mutex> lock(mu_);
  if (last_event_id) {
    for (const SseEvent& e : ring_) {
      if (e.id > *last_event_id) sub->backlog_.push_back(e);
    }
  }
  if (closed_) {
    sub->closed_ = true;
  } else {
    subs_.push_back(sub);
  }
  return sub;
}

void TelemetryStream::Publish(const SseEvent& e) {
  std::lock_guard<std::mutex> lock(mu_);
  if (closed_) return;
  ++published_;
  if (e.id != 0) {
    last_id_ = e.id;
    if (ring_capacity_ > 0) {
      ring_.push_back(e);
      while (ring_.size() > ring_capacity_) ring_.pop_front();
    }
  }
  std::size_t kept = 0;
  for (auto& s : subs_) {
    const bool was_cancelled = s->cancelled();
    if (!was_cancelled && s->Push(e)) {
      subs_[kept++] = s;
    } else if (!was_cancelled) {
      ++dropped_;
    }
  }
  subs_.resize(kept);
}

void TelemetryStream::Close() {
  std::lock_guard<std::mutex> lock(mu_);
  if (closed_) return;
  closed_ = true;
  for (auto& s : subs_) s->Close();
  subs_.clear();
}

bool TelemetryStream::closed() const {
  std::lock_guard<std::mutex> lock(mu_);
  return closed_;
}

std::size_t TelemetryStream::subscribers() const {
  std::lock_guard<std::mutex> lock(mu_);
  return subs_.size();
}

std::uint64_t TelemetryStream::dropped() const {
  std::lock_guard<std::mutex> lock(mu_);
  return dropped_;
}

std::uint64_t TelemetryStream::last_id() const {
  std::lock_guard<std::mutex> lock(mu_);
  return last_id_;
}

std::uint64_t TelemetryStream::published() const {
  std::lock_guard<std::mutex> lock(mu_);
  return published_;
}

}  // namespace swarm::server
