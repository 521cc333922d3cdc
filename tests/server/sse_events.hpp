// SSE helpers of the server tests that watch a mission's events: the events of one name on a
// stream, read in a thread, and a Prometheus sample scraped from /metrics text.
#pragma once

#include <atomic>
#include <cmath>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "server_harness.hpp"

namespace swarm::servertest {

/// The events named `event` of one SSE stream until its `end` (or the timeout), in a thread.
class SseEventReader {
 public:
  SseEventReader(const Server& s, std::string path, std::string event, double timeout_s) {
    thread_ = std::thread([this, &s, path = std::move(path), event = std::move(event), timeout_s] {
      ReadSse(
          s, path,
          [this, &event](const SseEvent& e) {
            if (e.event == event) {
              std::lock_guard<std::mutex> lock(mu_);
              events_.push_back(json::parse(e.data));
            }
            return !stop_.load() && e.event != "end";
          },
          timeout_s);
    });
  }
  ~SseEventReader() {
    Stop();
    Join();
  }
  /// Ends the stream at its next event (the live stream has no end).
  void Stop() { stop_.store(true); }
  void Join() {
    if (thread_.joinable()) thread_.join();
  }
  std::vector<json> events() {
    std::lock_guard<std::mutex> lock(mu_);
    return events_;
  }

 private:
  std::mutex mu_;
  std::vector<json> events_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

/// The value of an unlabelled sample in Prometheus text (NAN if absent).
inline double Scrape(const std::string& text, const std::string& name) {
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(name + " ", 0) == 0) return std::stod(line.substr(name.size() + 1));
  }
  return NAN;
}

}  // namespace swarm::servertest
