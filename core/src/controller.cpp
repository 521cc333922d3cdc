#include "swarm/core/controller.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace swarm::core {

std::string_view ToString(ControllerType t) { return NameOf(kControllerTypeNames, t); }

std::string_view ToString(Switching s) { return NameOf(kSwitchingNames, s); }

std::string_view ToString(GainSet g) { return NameOf(kGainSetNames, g); }

namespace {

bool IsSuperTwisting(ControllerType t) { return t == ControllerType::kSt || t == ControllerType::kNtst; }
bool IsTerminal(ControllerType t) { return t == ControllerType::kNtsm || t == ControllerType::kNtst; }

}  // namespace

std::array<AxisGains, kNumAxes> MakeGains(const ControllerConfig& cfg) {
  // MATH.md §6. Surface slopes are shared by both sets.
  constexpr double kLambdaPos = 1.5, kLambdaAtt = 5.0, kCPos = 0.7, kCAtt = 0.2;
  constexpr double kT2Pos[3] = {0.9, 2.2, 1.5}, kT2Att[3] = {3.4, 0.9, 0.98};
  constexpr double kT6Pos[3] = {21.0, 17.0, 21.0}, kT6Att = 11.0;
  constexpr double kT7Pos[3] = {22.0, 16.02, 21.0}, kT7Att[3] = {0.9, 1.1, 1.52};
  const bool paper = cfg.gains == GainSet::kPaper;

  std::array<AxisGains, kNumAxes> g{};
  for (int i = 0; i < kNumAxes; ++i) {
    const bool pos = i < 3;
    const int j = pos ? i : i - 3;
    AxisGains& a = g[static_cast<std::size_t>(i)];
    a.lambda = pos ? kLambdaPos : kLambdaAtt;
    a.c = pos ? kCPos : kCAtt;
    a.gamma = 4.0 / 3.0;
    a.w_max = pos ? 10.0 : 100.0;  // ST anti-windup clamp, MATH.md §5
    a.delta = 0.1;
    switch (cfg.type) {
      case ControllerType::kSmc:
        a.k = pos ? kT2Pos[j] : kT2Att[j];
        a.k1 = paper ? 0.0 : (pos ? 1.5 : 5.0);
        a.delta = paper ? 0.1 : 0.5;
        break;
      case ControllerType::kNtsm:
        if (paper) {
          a.k = pos ? kT6Pos[j] : kT6Att;
          a.k1 = 0.0;
          a.delta = 0.1;
        } else {
          a.k = pos ? kT2Pos[j] : kT6Att;
          a.k1 = pos ? 2.25 : 25.0;
          a.delta = pos ? 1.0 : 0.1;
        }
        break;
      case ControllerType::kSt:
      case ControllerType::kNtst:
        if (pos && !paper) {
          a.k1 = 1.5;
          a.k2 = 1.1;
        } else {
          a.k1 = a.k2 = pos ? kT7Pos[j] : kT7Att[j];  // Sec. 6: k1 = k2 = k
        }
        break;
    }
    // Sensitivity sweep (Tables 3-8): scale k, or k1 and k2 for super-twisting.
    if (IsSuperTwisting(cfg.type)) {
      a.k1 *= cfg.gain_scale;
      a.k2 *= cfg.gain_scale;
    } else {
      a.k *= cfg.gain_scale;
    }
  }
  return g;
}

void ValidateGains(ControllerType type, const std::array<AxisGains, kNumAxes>& gains) {
  static constexpr const char* kAxisNames[kNumAxes] = {"x", "y", "z", "phi", "theta", "psi"};
  for (int i = 0; i < kNumAxes; ++i) {
    const AxisGains& a = gains[static_cast<std::size_t>(i)];
    auto fail = [&](const char* what) {
      throw std::invalid_argument(std::string("controller gains, axis ") + kAxisNames[i] + ": " + what);
    };
    for (double v : {a.lambda, a.c, a.gamma, a.k, a.k1, a.k2, a.delta, a.w_max}) {
      if (!std::isfinite(v)) fail("non-finite gain");
    }
    if (a.delta <= 0.0) fail("boundary layer delta must be > 0");
    if (IsTerminal(type)) {
      if (a.c <= 0.0) fail("NTSM c must be > 0");
      if (!(a.gamma > 1.0 && a.gamma < 2.0)) fail("NTSM gamma must be in (1, 2)");
    } else if (a.lambda <= 0.0) {
      fail("surface slope lambda must be > 0");
    }
    if (IsSuperTwisting(type)) {
      if (a.k1 <= 0.0 || a.k2 <= 0.0) fail("super-twisting k1 and k2 must be > 0");
      if (a.w_max <= 0.0) fail("super-twisting w_max must be > 0");
    } else {
      if (a.k < 0.0 || a.k1 < 0.0) fail("k and k1 must be >= 0");
    }
  }
}

AxisController::AxisController(ControllerType type, Switching sw, const AxisGains& g)
    : type_(type), gamma_is_4_3_(std::abs(g.gamma - 4.0 / 3.0) < 1e-15), sw_(sw), g_(g) {}

// sig(x)^gamma and sig(x)^(2 - gamma); for gamma = 4/3 these are x |x|^(1/3) and
// sign(x) |x|^(2/3), computed with cbrt (about 3x cheaper than pow).
double AxisController::SigGamma(double x) const {
  if (gamma_is_4_3_) return x * std::cbrt(std::abs(x));
  return Sig(x, g_.gamma);
}

double AxisController::SigTwoMinusGamma(double x) const {
  if (gamma_is_4_3_) {
    const double c = std::cbrt(x);
    return c * std::abs(c);
  }
  return Sig(x, 2.0 - g_.gamma);
}

void AxisController::Reset() {
  w_ = 0.0;
  dbg_ = {};
}

double AxisController::SwitchFn(double s) const {
  // MATH.md §5: sign, sat(s/delta) ((3.33) fixed), tanh(s/delta) ((3.34) kept).
  switch (sw_) {
    case Switching::kSign:
      return Sign(s);
    case Switching::kSat:
      return Clamp(s / g_.delta, -1.0, 1.0);
    case Switching::kTanh:
      return std::tanh(s / g_.delta);
  }
  return 0.0;
}

double AxisController::Update(double e, double e_dot, double dt_s) {
  w_before_ = w_;
  double s = 0.0, nu_eq = 0.0;
  if (IsTerminal(type_)) {
    // NTSM surface (4.1 fixed): s = e + c sig(e_dot)^gamma; nonsingular nu_eq uses 2 - gamma > 0.
    s = e + g_.c * SigGamma(e_dot);
    nu_eq = -SigTwoMinusGamma(e_dot) / (g_.c * g_.gamma);
  } else {
    // Linear surface (3.5): s = e_dot + lambda e.
    s = e_dot + g_.lambda * e;
    nu_eq = -g_.lambda * e_dot;
  }

  double nu_r = 0.0;
  bool clamped = false;
  if (IsSuperTwisting(type_)) {
    // (5.7)-(5.8) with rho = 1/2, integrator clamp; boundary-layer variant for sat/tanh.
    const double sw = SwitchFn(s);
    w_ += -g_.k2 * sw * dt_s;  // semi-implicit Euler: the new w is used now
    if (std::abs(w_) > g_.w_max) {
      w_ = Clamp(w_, -g_.w_max, g_.w_max);
      clamped = true;
    }
    double root = 0.0;
    switch (sw_) {
      case Switching::kSign:
        root = Sign(s) * std::sqrt(std::abs(s));
        break;
      case Switching::kSat:
        root = std::abs(s) < g_.delta ? std::sqrt(g_.delta) * (s / g_.delta) : Sign(s) * std::sqrt(std::abs(s));
        break;
      case Switching::kTanh:
        root = std::sqrt(std::abs(s)) * std::tanh(s / g_.delta);
        break;
    }
    nu_r = -g_.k1 * root + w_;
  } else {
    // (3.16)/(3.18): -k1 s - k psi(s).
    nu_r = -g_.k1 * s - g_.k * SwitchFn(s);
  }
  dbg_ = {e, e_dot, s, nu_eq + nu_r, w_, clamped};
  return nu_eq + nu_r;
}

FlightController::FlightController(const QuadrotorParams& nominal, const ControllerConfig& cfg,
                                   const CommandLimits& limits)
    : prm_(nominal), cfg_(cfg), lim_(limits) {
  const auto gains = MakeGains(cfg);
  ValidateGains(cfg.type, gains);
  for (std::size_t i = 0; i < axis_.size(); ++i) axis_[i] = AxisController(cfg.type, cfg.switching, gains[i]);
}

void FlightController::EnableSafetyFilter(SafetyFilterParams p) {
  // The QP's bounds are the position loop's own: |a_xy| <= g tan(tilt_max) and U1 in
  // [0, u1_max] at level attitude, a_z in [-g, u1_max / m - g].
  p.a_xy_max_m_s2 = prm_.g_m_s2 * std::tan(lim_.tilt_max_rad);
  p.a_z_min_m_s2 = -prm_.g_m_s2;
  p.a_z_max_m_s2 = lim_.u1_max_N / prm_.mass_kg - prm_.g_m_s2;
  filter_.emplace(p);
}

void FlightController::Reset(const PlantVector& x) {
  for (auto& a : axis_) a.Reset();
  phi_filter_.Reset(x[idx::kEuler + 0]);
  theta_filter_.Reset(x[idx::kEuler + 1]);
  cmd_ = {};
  dbg_ = {};
}

const FlightCommand& FlightController::Update(const PlantVector& x, const FlightReference& ref, double dt_s,
                                              const SafetyInput* safety) {
  const Vec3 p = x.segment<3>(idx::kP);
  const Vec3 v = x.segment<3>(idx::kV);
  const Vec3 eul = x.segment<3>(idx::kEuler);
  const Vec3 w = x.segment<3>(idx::kOmega);
  const Vec4 rotor = x.segment<4>(idx::kRotor);
  const double g = prm_.g_m_s2, m = prm_.mass_kg;

  // --- Position loop, MATH.md §4-5: a = p_ddot_d + nu per axis (f_x = f_y = 0, f_z = -g).
  Vec3 a;
  for (int i = 0; i < 3; ++i) {
    const double nu = axis_[static_cast<std::size_t>(i)].Update(p[i] - ref.p_W[i], v[i] - ref.v_W[i], dt_s);
    a[i] = ref.a_W[i] + nu;
  }
  bool sat = false;
  // u_x, u_y read as horizontal accelerations: clip to +-10, then |a_xy| <= g tan(35 deg).
  for (int i = 0; i < 2; ++i) {
    if (std::abs(a[i]) > lim_.a_xy_clip_m_s2) {
      a[i] = Clamp(a[i], -lim_.a_xy_clip_m_s2, lim_.a_xy_clip_m_s2);
      sat = true;
    }
  }
  const double axy_max = g * std::tan(lim_.tilt_max_rad);
  const double axy = std::hypot(a.x(), a.y());
  if (axy > axy_max) {
    a.x() *= axy_max / axy;
    a.y() *= axy_max / axy;
    sat = true;
  }
  // The safety filter (MATH.md §11), on the clipped command. Where it holds the command back,
  // the tracking error is the filter's doing: an integrator step that pushes against its
  // correction is undone (integrating that error would wind w up towards w_max, which lies
  // above the tilt authority, so the clamp does not stop it).
  cmd_.safety = {};
  if (filter_ && safety != nullptr) {
    cmd_.safety = filter_->Filter(p, v, ref.a_W, a, safety->neighbors, safety->fence);
    if (cmd_.safety.active) {
      for (int i = 0; i < 3; ++i) axis_[static_cast<std::size_t>(i)].HoldIntegratorAgainst(cmd_.safety.a_W[i] - a[i]);
      a = cmd_.safety.a_W;
    }
  }

  const double cf = std::cos(eul.x()), sf = std::sin(eul.x());
  const double ct = std::cos(eul.y()), st = std::sin(eul.y());
  // (3.32) fixed: U1 = m (g + a_z) / max(c_phi c_theta, 0.5), clipped to [0, 50].
  double U1 = m * (g + a.z()) / std::max(cf * ct, 0.5);
  if (U1 < 0.0 || U1 > lim_.u1_max_N) {
    U1 = Clamp(U1, 0.0, lim_.u1_max_N);
    sat = true;
  }
  // (3.30)-(3.31), then the exact extraction of phi_d, theta_d for R e3 U1 / m = [a_x, a_y, .].
  const double U1_div = std::max(U1, 1e-3);
  const double ux = m * a.x() / U1_div, uy = m * a.y() / U1_div;
  const double psi = eul.z();
  const double cpsi = std::cos(psi), spsi = std::sin(psi);
  const double s_max = std::sin(lim_.tilt_max_rad);
  const double phi_d = std::asin(Clamp(ux * spsi - uy * cpsi, -s_max, s_max));
  const double theta_d = std::asin(Clamp((ux * cpsi + uy * spsi) / std::cos(phi_d), -s_max, s_max));

  // Command filter, MATH.md §4: smooth phi_c, phi_c_dot, phi_c_ddot.
  phi_filter_.Update(phi_d, dt_s);
  theta_filter_.Update(theta_d, dt_s);

  // --- Attitude loop, MATH.md §5: u = b^-1 (q_ddot_d - f + nu), measured Euler rates.
  const double tt = st / ct;
  const Vec3 ed(w.x() + sf * tt * w.y() + cf * tt * w.z(), cf * w.y() - sf * w.z(), (sf * w.y() + cf * w.z()) / ct);
  const double Om = ResidualRotorSpeed(rotor);
  const double Ixx = prm_.Ixx_kg_m2, Iyy = prm_.Iyy_kg_m2, Izz = prm_.Izz_kg_m2;
  const double Jtp = prm_.Jtp_kg_m2, l = prm_.arm_m;
  const double f_phi = (Iyy - Izz) / Ixx * ed.y() * ed.z() - Jtp / Ixx * ed.y() * Om;
  const double f_theta = (Izz - Ixx) / Iyy * ed.x() * ed.z() + Jtp / Iyy * ed.x() * Om;
  const double f_psi = (Ixx - Iyy) / Izz * ed.x() * ed.y();

  const double nu_phi = axis_[kPhi].Update(eul.x() - phi_filter_.value(), ed.x() - phi_filter_.rate(), dt_s);
  const double nu_theta = axis_[kTheta].Update(eul.y() - theta_filter_.value(), ed.y() - theta_filter_.rate(), dt_s);
  const double nu_psi = axis_[kPsi].Update(WrapAngle(eul.z() - ref.yaw_rad), ed.z() - ref.yaw_rate_rad_s, dt_s);

  Vec4 u(U1, Ixx / l * (phi_filter_.accel() - f_phi + nu_phi), Iyy / l * (theta_filter_.accel() - f_theta + nu_theta),
         Izz * (ref.yaw_accel_rad_s2 - f_psi + nu_psi));
  for (int i = 1; i < 4; ++i) {
    const double lim = i < 3 ? lim_.u23_max_N : lim_.u4_max_N_m;
    if (std::abs(u[i]) > lim) {
      u[i] = Clamp(u[i], -lim, lim);
      sat = true;
    }
  }

  cmd_.u = u;
  cmd_.a_cmd_W = a;
  cmd_.euler_cmd_rad = Vec3(phi_filter_.value(), theta_filter_.value(), ref.yaw_rad);
  cmd_.u_saturated = sat;
  // u2, u3 are tau / l (MATH.md §3), which is what the mixer takes.
  cmd_.mix = Mix(prm_, u);
  for (std::size_t i = 0; i < axis_.size(); ++i) dbg_.axes[i] = axis_[i].debug();
  return cmd_;
}

}  // namespace swarm::core
