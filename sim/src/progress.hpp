// A terminal progress bar for long runs: shown only on a TTY and only once a run has taken
// longer than a second, so pipes and quick runs stay clean.
#pragma once

#include <chrono>
#include <string>

namespace swarm::sim {

class ProgressBar {
 public:
  explicit ProgressBar(std::string label, bool enabled = true);
  ~ProgressBar();
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;
  void Update(double fraction);
  void Finish();

 private:
  std::string label_;
  bool enabled_;
  bool shown_ = false;
  int last_permille_ = -1;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace swarm::sim
