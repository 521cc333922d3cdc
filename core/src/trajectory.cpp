// Reference trajectories with analytic p, v, a. MATH.md §8 (paper Table 8 paths).
#include "swarm/core/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>

namespace swarm::core {

std::string_view ToString(TrajectoryType t) { return NameOf(kTrajectoryTypeNames, t); }

namespace {

// Clamped cubic spline through (t_i, p_i) with p'(t_0) = p'(t_n) = 0, C2 at interior knots.
// Unknowns are the knot second derivatives M_i (one tridiagonal system shared by the three
// axes), solved with the Thomas algorithm; the matrix is strictly diagonally dominant.
template <typename Segment>
std::vector<Segment> BuildClampedSpline(const std::vector<Waypoint>& w) {
  const std::size_t n = w.size() - 1;  // number of segments, >= 1
  std::vector<double> h(n);
  for (std::size_t i = 0; i < n; ++i) h[i] = w[i + 1].t_s - w[i].t_s;

  // Rows: diag[i] M_i + upper[i] M_{i+1} + lower[i] M_{i-1} = rhs[i].
  std::vector<double> lower(n + 1, 0.0), diag(n + 1, 0.0), upper(n + 1, 0.0);
  std::vector<Vec3> rhs(n + 1, Vec3::Zero());
  diag[0] = 2.0 * h[0];
  upper[0] = h[0];
  rhs[0] = 6.0 * ((w[1].p_m - w[0].p_m) / h[0]);  // minus 6 p'(t0) = 0
  for (std::size_t i = 1; i < n; ++i) {
    lower[i] = h[i - 1];
    diag[i] = 2.0 * (h[i - 1] + h[i]);
    upper[i] = h[i];
    rhs[i] = 6.0 * ((w[i + 1].p_m - w[i].p_m) / h[i] - (w[i].p_m - w[i - 1].p_m) / h[i - 1]);
  }
  lower[n] = h[n - 1];
  diag[n] = 2.0 * h[n - 1];
  rhs[n] = -6.0 * ((w[n].p_m - w[n - 1].p_m) / h[n - 1]);  // 6 p'(tn) = 0

  // Forward elimination.
  for (std::size_t i = 1; i <= n; ++i) {
    const double m = lower[i] / diag[i - 1];
    diag[i] -= m * upper[i - 1];
    rhs[i] -= m * rhs[i - 1];
  }
  // Back substitution.
  std::vector<Vec3> M(n + 1, Vec3::Zero());
  M[n] = rhs[n] / diag[n];
  for (std::size_t i = n; i-- > 0;) M[i] = (rhs[i] - upper[i] * M[i + 1]) / diag[i];

  std::vector<Segment> seg(n);
  for (std::size_t i = 0; i < n; ++i) {
    seg[i].t0 = w[i].t_s;
    seg[i].a = w[i].p_m;
    seg[i].b = (w[i + 1].p_m - w[i].p_m) / h[i] - h[i] * (2.0 * M[i] + M[i + 1]) / 6.0;
    seg[i].c = M[i] / 2.0;
    seg[i].d = (M[i + 1] - M[i]) / (6.0 * h[i]);
  }
  return seg;
}

}  // namespace

Trajectory::Trajectory(const TrajectorySpec& spec) : spec_(spec) {
  if (spec_.type != TrajectoryType::kWaypoints) return;
  const auto& w = spec_.waypoints;
  if (w.size() < 2) {
    throw std::invalid_argument("waypoints trajectory needs at least 2 waypoints, got " + std::to_string(w.size()));
  }
  for (std::size_t i = 0; i < w.size(); ++i) {
    if (!std::isfinite(w[i].t_s) || !w[i].p_m.allFinite()) {
      throw std::invalid_argument("waypoint " + std::to_string(i) + " is not finite");
    }
    if (i > 0 && !(w[i].t_s > w[i - 1].t_s)) {
      throw std::invalid_argument("waypoint times must be strictly increasing (waypoint " + std::to_string(i) + ")");
    }
  }
  segments_ = BuildClampedSpline<Segment>(w);
}

TrajectoryPoint Trajectory::Sample(double t_s) const {
  const TrajectorySpec& s = spec_;
  TrajectoryPoint out;
  const double r = s.radius_m;
  const double w = s.angular_rate_rad_s;
  const double sn = std::sin(w * t_s);
  const double cs = std::cos(w * t_s);
  switch (s.type) {
    case TrajectoryType::kSpiral:  // paper mission 1: (3 sin t, 3 cos t, t/4)
      out.p_W = s.center_m + Vec3(r * sn, r * cs, s.climb_rate_m_s * t_s);
      out.v_W = Vec3(r * w * cs, -r * w * sn, s.climb_rate_m_s);
      out.a_W = Vec3(-r * w * w * sn, -r * w * w * cs, 0.0);
      break;
    case TrajectoryType::kSPath:  // paper missions 2, 3: (t/4, 3 cos t, t/4)
      out.p_W = s.center_m + Vec3(s.forward_rate_m_s * t_s, r * cs, s.climb_rate_m_s * t_s);
      out.v_W = Vec3(s.forward_rate_m_s, -r * w * sn, s.climb_rate_m_s);
      out.a_W = Vec3(0.0, -r * w * w * cs, 0.0);
      break;
    case TrajectoryType::kLine:
      out.p_W = s.start_m + s.velocity_m_s * t_s;
      out.v_W = s.velocity_m_s;
      break;
    case TrajectoryType::kCircle:
      out.p_W = s.center_m + Vec3(r * sn, r * cs, 0.0);
      out.v_W = Vec3(r * w * cs, -r * w * sn, 0.0);
      out.a_W = Vec3(-r * w * w * sn, -r * w * w * cs, 0.0);
      break;
    case TrajectoryType::kFigureEight: {
      const double s2 = std::sin(2.0 * w * t_s);
      const double c2 = std::cos(2.0 * w * t_s);
      out.p_W = s.center_m + Vec3(r * sn, 0.5 * r * s2, 0.0);
      out.v_W = Vec3(r * w * cs, r * w * c2, 0.0);
      out.a_W = Vec3(-r * w * w * sn, -2.0 * r * w * w * s2, 0.0);
      break;
    }
    case TrajectoryType::kHover:
      out.p_W = s.center_m;
      break;
    case TrajectoryType::kWaypoints: {
      if (segments_.empty()) break;  // default-constructed spec without waypoints
      const auto& wp = s.waypoints;
      // The spline covers [t_first, t_last]; outside it the end points are held (v = a = 0).
      if (t_s < wp.front().t_s) {
        out.p_W = wp.front().p_m;
        break;
      }
      if (t_s > wp.back().t_s) {
        out.p_W = wp.back().p_m;
        break;
      }
      // Last segment whose start is <= t (binary search, no allocation); t_last -> last one.
      const auto it = std::upper_bound(segments_.begin(), segments_.end(), t_s,
                                       [](double t, const Segment& g) { return t < g.t0; });
      const Segment& g = *(it - 1);
      const double dt = t_s - g.t0;
      out.p_W = g.a + dt * (g.b + dt * (g.c + dt * g.d));
      out.v_W = g.b + dt * (2.0 * g.c + dt * 3.0 * g.d);
      out.a_W = 2.0 * g.c + dt * 6.0 * g.d;
      break;
    }
  }
  return out;
}

}  // namespace swarm::core
