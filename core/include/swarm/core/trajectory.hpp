// Reference trajectories with analytic velocity and acceleration (no numeric differentiation).
#pragma once

#include <cstdint>
#include <string_view>
#include <vector>

#include "swarm/core/enum_names.hpp"
#include "swarm/core/reference.hpp"
#include "swarm/core/types.hpp"

namespace swarm::core {

enum class TrajectoryType : std::uint8_t {
  kSpiral,       ///< x = cx + r sin(w t), y = cy + r cos(w t), z = cz + c t  (paper mission 1)
  kSPath,        ///< x = cx + f t,        y = cy + r cos(w t), z = cz + c t  (paper missions 2, 3)
  kLine,         ///< p = start + v t
  kCircle,       ///< x = cx + r sin(w t), y = cy + r cos(w t), z = cz
  kFigureEight,  ///< x = cx + r sin(w t), y = cy + (r/2) sin(2 w t), z = cz
  kHover,        ///< p = center
  kWaypoints,    ///< timed waypoints, C2 cubic spline with zero end velocities, held after the end
};
/// The names of TrajectoryType in the mission format (docs/missions.md).
inline constexpr EnumName<TrajectoryType> kTrajectoryTypeNames[] = {{"spiral", TrajectoryType::kSpiral},
                                                                    {"s_path", TrajectoryType::kSPath},
                                                                    {"line", TrajectoryType::kLine},
                                                                    {"circle", TrajectoryType::kCircle},
                                                                    {"figure_eight", TrajectoryType::kFigureEight},
                                                                    {"hover", TrajectoryType::kHover},
                                                                    {"waypoints", TrajectoryType::kWaypoints}};

std::string_view ToString(TrajectoryType t);

struct Waypoint {
  double t_s = 0.0;
  Vec3 p_m = Vec3::Zero();
};

/// Parameters of every trajectory type; each type uses the subset documented above.
struct TrajectorySpec {
  TrajectoryType type = TrajectoryType::kSpiral;
  Vec3 center_m = Vec3::Zero();  ///< spiral/S-path/circle/figure-eight offset; hover point
  double radius_m = 3.0;         ///< spiral, S-path (y amplitude), circle, figure-eight
  double angular_rate_rad_s = 1.0;
  double climb_rate_m_s = 0.25;      ///< spiral, S-path
  double forward_rate_m_s = 0.25;    ///< S-path x rate
  Vec3 start_m = Vec3::Zero();       ///< line
  Vec3 velocity_m_s = Vec3::Zero();  ///< line
  std::vector<Waypoint> waypoints;   ///< waypoints (strictly increasing t_s, at least 2)
};

/// A trajectory's sample at one time: a flight reference (reference.hpp).
using TrajectoryPoint = FlightReference;

/// Evaluates a TrajectorySpec. Construction precomputes the spline (may allocate); Sample()
/// never allocates.
class Trajectory {
 public:
  Trajectory() = default;
  explicit Trajectory(const TrajectorySpec& spec);
  [[nodiscard]] TrajectoryPoint Sample(double t_s) const;
  [[nodiscard]] const TrajectorySpec& spec() const { return spec_; }

 private:
  TrajectorySpec spec_{};
  // Cubic spline coefficients per segment and axis: p(t) = a + b dt + c dt^2 + d dt^3.
  struct Segment {
    double t0 = 0.0;
    Vec3 a = Vec3::Zero(), b = Vec3::Zero(), c = Vec3::Zero(), d = Vec3::Zero();
  };
  std::vector<Segment> segments_;
};

}  // namespace swarm::core
