// Attitude-priority mixer: inverse of (2.23)-(2.26). MATH.md §3.
#pragma once

#include "swarm/core/params.hpp"
#include "swarm/core/types.hpp"

namespace swarm::core {

struct MixerOutput {
  Vec4 omega_ref_rad_s = Vec4::Zero();
  bool saturated = false;  ///< unconstrained a + d_i left [0, omega_max^2]
};

/// u = [U1 (N), u2 = tau_phi/l (N), u3 = tau_theta/l (N), u4 = tau_psi (N m)].
MixerOutput Mix(const QuadrotorParams& prm, const Vec4& u);

}  // namespace swarm::core
