// Rate- and acceleration-limited second-order attitude command filter. MATH.md §4.
#pragma once

namespace swarm::core {

struct CommandFilterParams {
  double omega_f_rad_s = 40.0;
  double rate_limit_rad_s = 3.0;    ///< R
  double accel_limit_rad_s2 = 8.0;  ///< A
};

class CommandFilter {
 public:
  explicit CommandFilter(const CommandFilterParams& p = {});
  /// Starts the filter at the measured value with zero rate.
  void Reset(double y0);
  /// Semi-implicit Euler update toward `raw`; returns the new filtered value.
  double Update(double raw, double dt_s);
  [[nodiscard]] double value() const { return y_; }
  [[nodiscard]] double rate() const { return ydot_; }
  [[nodiscard]] double accel() const { return yddot_; }

 private:
  CommandFilterParams p_;
  double y_ = 0.0, ydot_ = 0.0, yddot_ = 0.0;
};

}  // namespace swarm::core
