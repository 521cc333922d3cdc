#include "swarm/core/command_filter.hpp"

#include <algorithm>
#include <cmath>

#include "swarm/core/types.hpp"

namespace swarm::core {

CommandFilter::CommandFilter(const CommandFilterParams& p) : p_(p) {}

void CommandFilter::Reset(double y0) {
  y_ = y0;
  ydot_ = 0.0;
  yddot_ = 0.0;
}

double CommandFilter::Update(double raw, double dt_s) {
  // MATH.md §4: v_c = sign(D) min(w_f |D| / 2, sqrt(1.6 A |D|), R); y_dd = clip(2 w_f (v_c - y_d),
  // A).
  const double D = raw - y_;
  const double aD = std::abs(D);
  const double vc = Sign(D) * std::min({p_.omega_f_rad_s * aD / 2.0, std::sqrt(1.6 * p_.accel_limit_rad_s2 * aD),
                                        p_.rate_limit_rad_s});
  yddot_ = Clamp(2.0 * p_.omega_f_rad_s * (vc - ydot_), -p_.accel_limit_rad_s2, p_.accel_limit_rad_s2);
  // Semi-implicit Euler.
  ydot_ += yddot_ * dt_s;
  y_ += ydot_ * dt_s;
  return y_;
}

}  // namespace swarm::core
