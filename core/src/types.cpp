#include "swarm/core/types.hpp"

#include <cmath>

namespace swarm::core {

double WrapAngle(double a_rad) {
  double w = std::remainder(a_rad, 2.0 * kPi);  // in [-pi, pi]
  if (w <= -kPi) w += 2.0 * kPi;
  return w;
}

double Sig(double x, double a) { return std::pow(std::abs(x), a) * Sign(x); }

}  // namespace swarm::core
