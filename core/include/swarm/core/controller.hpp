// The four sliding-mode controllers of MATH.md §5 (SMC, NTSM, ST, NTST) with switching
// sign / sat / tanh, and the full position + attitude flight controller built from them.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

#include "swarm/core/command_filter.hpp"
#include "swarm/core/enum_names.hpp"
#include "swarm/core/mixer.hpp"
#include "swarm/core/params.hpp"
#include "swarm/core/plant.hpp"
#include "swarm/core/reference.hpp"
#include "swarm/core/safety_filter.hpp"
#include "swarm/core/types.hpp"

namespace swarm::core {

enum class ControllerType : std::uint8_t { kSmc, kNtsm, kSt, kNtst };
/// The names of ControllerType in the mission format (docs/missions.md).
inline constexpr EnumName<ControllerType> kControllerTypeNames[] = {{"ntstsmc", ControllerType::kNtst},
                                                                    {"stsmc", ControllerType::kSt},
                                                                    {"ntsmc", ControllerType::kNtsm},
                                                                    {"smc", ControllerType::kSmc}};
enum class Switching : std::uint8_t { kSign, kSat, kTanh };
/// The names of Switching in the mission format (docs/missions.md).
inline constexpr EnumName<Switching> kSwitchingNames[] = {
    {"sign", Switching::kSign}, {"sat", Switching::kSat}, {"tanh", Switching::kTanh}};
enum class GainSet : std::uint8_t { kPaper, kTuned };
/// The names of GainSet in the mission format (docs/missions.md).
inline constexpr EnumName<GainSet> kGainSetNames[] = {{"paper", GainSet::kPaper}, {"tuned", GainSet::kTuned}};

std::string_view ToString(ControllerType t);
std::string_view ToString(Switching s);
std::string_view ToString(GainSet g);

/// Gains of one axis; which ones are used depends on the controller type. All are
/// acceleration-level (MATH.md §5: the reaching part sits inside b^-1).
struct AxisGains {
  double lambda = 1.5;       ///< linear surface slope (SMC, ST)                    [1/s]
  double c = 0.7;            ///< NTSM surface coefficient (NTSM, NTST)
  double gamma = 4.0 / 3.0;  ///< NTSM exponent beta/alpha, 1 < gamma < 2
  double k = 1.0;            ///< switching gain (SMC, NTSM)
  double k1 = 0.0;           ///< proportional reaching gain (SMC, NTSM) or ST k1
  double k2 = 0.0;           ///< ST integral gain
  double delta = 0.1;        ///< boundary layer width
  double w_max = 10.0;       ///< ST integrator clamp (anti-windup)
};

/// Axis order everywhere: x, y, z, phi, theta, psi.
enum Axis : int { kX = 0, kY = 1, kZ = 2, kPhi = 3, kTheta = 4, kPsi = 5 };
inline constexpr int kNumAxes = 6;

struct ControllerConfig {
  ControllerType type = ControllerType::kNtst;
  Switching switching = Switching::kSat;
  GainSet gains = GainSet::kTuned;
  double gain_scale = 1.0;  ///< sensitivity sweep multiplier (MATH.md §6)
};

/// Gains for all six axes from a gain set (MATH.md §6), scaled for the sweep.
std::array<AxisGains, kNumAxes> MakeGains(const ControllerConfig& cfg);

/// Validates gains once (docs/STYLE.md 2); throws std::invalid_argument naming the axis and gain.
void ValidateGains(ControllerType type, const std::array<AxisGains, kNumAxes>& gains);

struct AxisDebug {
  double e = 0.0;  ///< q - q_d
  double e_dot = 0.0;
  double s = 0.0;   ///< sliding surface
  double nu = 0.0;  ///< nu_eq + nu_r
  double w = 0.0;   ///< ST integrator state
  bool w_clamped = false;
};

/// One axis of a sliding-mode controller: returns nu = nu_eq + nu_r for q_ddot = nu + q_ddot_d
/// (the caller adds q_ddot_d - f and applies b^-1). MATH.md §5 table.
class AxisController {
 public:
  AxisController() = default;
  AxisController(ControllerType type, Switching sw, const AxisGains& g);
  double Update(double e, double e_dot, double dt_s);
  /// Conditional integration (MATH.md §11 "The integrators while the filter acts"): the
  /// safety filter changed this axis' command by `correction`; if the last Update's step of w
  /// pushed against it, that step is undone.
  void HoldIntegratorAgainst(double correction) {
    if ((w_ - w_before_) * correction < 0.0) {
      w_ = w_before_;
      dbg_.w = w_;
      dbg_.w_clamped = false;
    }
  }
  void Reset();
  [[nodiscard]] const AxisDebug& debug() const { return dbg_; }

 private:
  [[nodiscard]] double SwitchFn(double s) const;
  [[nodiscard]] double SigGamma(double x) const;
  [[nodiscard]] double SigTwoMinusGamma(double x) const;
  ControllerType type_ = ControllerType::kNtst;
  bool gamma_is_4_3_ = false;  ///< the default exponent: cbrt instead of pow (hot path)
  Switching sw_ = Switching::kSat;
  AxisGains g_{};
  double w_ = 0.0;
  double w_before_ = 0.0;  ///< w before the last Update (HoldIntegratorAgainst)
  AxisDebug dbg_{};
};

struct FlightCommand {
  Vec4 u = Vec4::Zero();  ///< [U1 N, u2 N, u3 N, u4 N m] after limits
  MixerOutput mix{};
  Vec3 euler_cmd_rad = Vec3::Zero();  ///< filtered phi_c, theta_c and psi_d
  Vec3 a_cmd_W = Vec3::Zero();        ///< virtual acceleration a = p_ddot_d + nu (after clips and the filter)
  bool u_saturated = false;           ///< any of u1..u4 clipped
  SafetyFilterResult safety{};        ///< the safety filter's verdict (all false without it)
};

/// What the safety filter keeps an agent from at one step (AgentCore builds it): its
/// neighbours, nearest first, and the geofence (MATH.md §11).
struct SafetyInput {
  std::span<const NeighborState> neighbors;
  Geofence fence{};
};

struct FlightDebug {
  std::array<AxisDebug, kNumAxes> axes{};
};

/// Position loop -> attitude references -> attitude loop -> mixer. MATH.md §4-5.
class FlightController {
 public:
  FlightController(const QuadrotorParams& nominal, const ControllerConfig& cfg, const CommandLimits& limits = {});
  /// Starts the command filters at the measured attitude and clears integrators.
  void Reset(const PlantVector& x);
  /// Runs the safety filter of MATH.md §11 on the position loop's virtual acceleration in every
  /// Update given a SafetyInput. The QP's bounds are this controller's own limits (they
  /// overwrite those of `p`); throws std::invalid_argument for bad parameters.
  void EnableSafetyFilter(SafetyFilterParams p);
  void DisableSafetyFilter() { filter_.reset(); }
  [[nodiscard]] const std::optional<SafetyFilter>& safety_filter() const { return filter_; }
  /// One control period (zero-order hold), x is the measured state. With `safety` (and the
  /// filter enabled) the virtual acceleration after its clips is filtered: a command that
  /// violates no safety row passes unchanged, bit for bit.
  const FlightCommand& Update(const PlantVector& x, const FlightReference& ref, double dt_s,
                              const SafetyInput* safety = nullptr);
  [[nodiscard]] const FlightDebug& debug() const { return dbg_; }
  [[nodiscard]] const FlightCommand& command() const { return cmd_; }
  [[nodiscard]] const ControllerConfig& config() const { return cfg_; }

 private:
  QuadrotorParams prm_;
  ControllerConfig cfg_;
  CommandLimits lim_;
  std::array<AxisController, kNumAxes> axis_{};
  CommandFilter phi_filter_, theta_filter_;
  std::optional<SafetyFilter> filter_;
  FlightCommand cmd_{};
  FlightDebug dbg_{};
};

}  // namespace swarm::core
