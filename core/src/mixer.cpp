#include "swarm/core/mixer.hpp"

#include <algorithm>
#include <cmath>

namespace swarm::core {

MixerOutput Mix(const QuadrotorParams& prm, const Vec4& u) {
  // Inverse of (2.23)-(2.26) with attitude priority. MATH.md §3.
  const double ct = prm.c_t_N_s2, cd = prm.c_d_N_m_s2;
  Vec4 d(-u[2] / (2.0 * ct) - u[3] / (4.0 * cd),  //
         -u[1] / (2.0 * ct) + u[3] / (4.0 * cd),  //
         u[2] / (2.0 * ct) - u[3] / (4.0 * cd),   //
         u[1] / (2.0 * ct) + u[3] / (4.0 * cd));
  double a = u[0] / (4.0 * ct);
  const double w2max = prm.omega_max_rad_s * prm.omega_max_rad_s;

  MixerOutput out;
  out.saturated = (a + d.minCoeff() < 0.0) || (a + d.maxCoeff() > w2max);

  const double spread = d.maxCoeff() - d.minCoeff();
  if (spread > w2max) d *= w2max / spread;            // torques scaled down only if infeasible at any thrust
  a = Clamp(a, -d.minCoeff(), w2max - d.maxCoeff());  // thrust is given up first
  for (int i = 0; i < 4; ++i) {
    out.omega_ref_rad_s[i] = std::sqrt(Clamp(a + d[i], 0.0, w2max));
  }
  return out;
}

}  // namespace swarm::core
