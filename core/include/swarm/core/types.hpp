// Fixed-size Eigen aliases used on the control path (docs/STYLE.md 7: no heap in the loop).
#pragma once

#include <Eigen/Core>

namespace swarm::core {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Vec4 = Eigen::Vector4d;
using Mat2 = Eigen::Matrix2d;
using Mat3 = Eigen::Matrix3d;

inline constexpr double kPi = 3.14159265358979323846;

/// Wraps an angle to (-pi, pi].
double WrapAngle(double a_rad);

/// sig(x)^a = |x|^a sign(x) (MATH.md preamble).
double Sig(double x, double a);

/// -1, 0 or +1.
inline double Sign(double x) { return static_cast<double>((x > 0.0) - (x < 0.0)); }

inline double Clamp(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

}  // namespace swarm::core
