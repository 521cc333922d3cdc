// Closest approach between agents over a flight (separation.hpp; MATH.md §9 "Separation").
#include "swarm/core/separation.hpp"

#include <algorithm>
#include <limits>
#include <utility>

namespace swarm::core {

SeparationMetrics::SeparationMetrics(std::vector<int> ids, double threshold_m, double dt_s)
    : ids_(std::move(ids)), dt_(dt_s) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  r_.threshold_m = threshold_m;
  r_.min_m = inf;
  r_.agent_min_m.assign(ids_.size(), inf);
}

void SeparationMetrics::Add(double t_s, std::span<const Vec3> p, const std::vector<bool>& alive) {
  const std::size_t n = std::min(ids_.size(), p.size());
  double sample_min = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < n; ++i) {
    if (!alive[i]) continue;
    for (std::size_t k = i + 1; k < n; ++k) {
      if (!alive[k]) continue;
      const double d = (p[i] - p[k]).norm();
      r_.agent_min_m[i] = std::min(r_.agent_min_m[i], d);
      r_.agent_min_m[k] = std::min(r_.agent_min_m[k], d);
      sample_min = std::min(sample_min, d);
      if (d < r_.min_m) {  // strict: the first time of the minimum is kept
        r_.min_m = d;
        r_.id_a = std::min(ids_[i], ids_[k]);
        r_.id_b = std::max(ids_[i], ids_[k]);
        r_.t_s = t_s;
      }
    }
  }
  if (sample_min < r_.threshold_m) r_.time_below_min_s += dt_;
}

}  // namespace swarm::core
