// What a synthetic walk is asked for: the impairments, the spatio-temporal parameters (from a speed and a stature
// by the walk ratio), the generator's knobs and the straight path in the room. Units: metres, radians, seconds.
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/core/footfall.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace mmc::synth {

// Side and Footfall are mmc's (core/footfall.hpp), shared with metrics and io; their names stay valid here. A walk's
// per-side arrays are indexed by sideIndex(): right first.
using mmc::Footfall;
using mmc::otherSide;
using mmc::Side;
using mmc::toString;

/// Impairment variants of the kind a rehabilitation hospital sees (each on `GaitConfig::affected_side`, scaled by
/// `GaitConfig::severity` in [0, 1]):
/// - foot_drop: little dorsiflexion in swing (the ankle stays plantarflexed from toe off to initial contact, which
///   becomes a flat-foot or forefoot contact), with a steppage compensation (more hip and knee flexion in swing);
/// - stiff_knee: peak swing knee flexion reduced by up to 60 %; clearance comes from circumduction (see
///   GaitConfig::min_toe_clearance);
/// - hip_circumduction: hip abduction of up to 12 deg in swing, and pelvic hiking of up to 3 deg;
/// - asymmetric_steps: the affected side's step is shorter (GaitConfig::step_asymmetry);
/// - slow_small_steps: slow walking with short steps: speed <= 0.6 m/s (unless given), the walk ratio reduced by
///   up to 30 %, step width up to 4 cm wider, arm swing halved.
enum class Impairment { None, FootDrop, StiffKnee, HipCircumduction, AsymmetricSteps, SlowSmallSteps };

inline const char* toString(Impairment impairment) {
  switch (impairment) {
    case Impairment::None: return "none";
    case Impairment::FootDrop: return "foot_drop";
    case Impairment::StiffKnee: return "stiff_knee";
    case Impairment::HipCircumduction: return "hip_circumduction";
    case Impairment::AsymmetricSteps: return "asymmetric_steps";
    case Impairment::SlowSmallSteps: return "slow_small_steps";
  }
  return "?";
}
inline Impairment impairmentFromName(const std::string& name) {
  for (Impairment i : {Impairment::None, Impairment::FootDrop, Impairment::StiffKnee, Impairment::HipCircumduction,
                       Impairment::AsymmetricSteps, Impairment::SlowSmallSteps})
    if (name == toString(i)) return i;
  throw Error("impairment", str("unknown impairment '", name,
                                "' (expected none, foot_drop, stiff_knee, hip_circumduction, asymmetric_steps or "
                                "slow_small_steps)"));
}

/// The spatio-temporal parameters of a walk.
struct GaitParameters {
  double speed = 0.0;            ///< m/s
  double cadence = 0.0;          ///< steps per minute
  double stride_length = 0.0;    ///< m (two steps)
  double step_width = 0.0;       ///< m, lateral distance between successive heels
  double stance_fraction = 0.0;  ///< stance time / gait cycle time
  double cycleTime() const { return 120.0 / cadence; }
};

/// Walk ratio (step length / cadence, m per step/min) of a 1.70 m adult. The walk ratio is nearly constant over
/// walking speeds and grows with body height (Sekiya and Nagasaki 1998, Gait & Posture 7: 0.0064 m/(steps/min) on
/// average in young adults); here it is taken proportional to stature.
inline constexpr double kWalkRatioAt170 = 0.0064;

/// Cadence and stride length for a speed (m/s) and stature (m) from the walk ratio: with v = step * cadence / 60
/// and step = WR * cadence, step = sqrt(v * 60 * WR), cadence = step / WR. The stance fraction falls from 68 % at
/// 0.4 m/s to 61 % at 1.4 m/s (linear; the range reported for healthy adults from slow to fast walking, e.g.
/// Hebenstreit et al. 2015, Gait & Posture 41). `walk_ratio_factor` scales the walk ratio (shorter steps < 1).
inline GaitParameters gaitParametersForSpeed(double speed, double stature, double step_width = 0.10,
                                             double walk_ratio_factor = 1.0) {
  check(speed > 0.0 && stature > 0.0, "gaitParametersForSpeed", "expected a positive speed and stature, got ", speed,
        " m/s, ", stature, " m");
  const double walk_ratio = kWalkRatioAt170 * stature / 1.70 * walk_ratio_factor;
  GaitParameters p;
  p.speed = speed;
  const double step = std::sqrt(speed * 60.0 * walk_ratio);
  p.cadence = step / walk_ratio;
  p.stride_length = 2.0 * step;
  p.step_width = step_width;
  p.stance_fraction = std::clamp(0.68 - 0.07 * (speed - 0.4), 0.60, 0.70);
  return p;
}

/// The knobs of the gait generator. Zero for cadence, stride length and stance fraction means "from the speed".
struct GaitConfig {
  double speed = 1.0;            ///< m/s (ignored when both cadence and stride_length are given)
  double cadence = 0.0;          ///< steps/min; 0 = from speed and stature (walk ratio)
  double stride_length = 0.0;    ///< m; 0 = from speed and stature
  double step_width = 0.10;      ///< m, heel to heel
  double stance_fraction = 0.0;  ///< 0 = from the speed
  Impairment impairment = Impairment::None;
  Side affected_side = Side::Right;
  double severity = 1.0;          ///< 0..1
  double step_asymmetry = 0.25;   ///< asymmetric_steps: affected step = (1 - step_asymmetry * severity) x other step
  double min_toe_clearance = 0.01;  ///< m; swing-phase sole clearance kept by adding circumduction when needed
  /// Fraction of double support over which the pelvis placement passes from the trailing to the leading foot.
  double double_support_blend = 0.1;
  /// Gait phase of the walk's first frame, in cycles after a right heel strike (its fractional part is used).
  double start_phase = 0.0;
  /// Fraction of the trunk's oscillation the neck cancels so the head stays level and pointed forward (head
  /// stabilisation in space during walking, Pozzo, Berthoz and Lefort 1990, Exp Brain Res 82).
  double head_stabilisation = 0.7;
};

/// A straight path in the room: the pelvis moves from `start` (at time 0) towards `end` (floor coordinates, m).
struct WalkPath {
  Eigen::Vector2d start = Eigen::Vector2d::Zero();
  Eigen::Vector2d end = Eigen::Vector2d::UnitX();
  double length() const { return (end - start).norm(); }
  double heading() const { return std::atan2(end.y() - start.y(), end.x() - start.x()); }
};

/// Resolves a config into the walk's parameters for a subject of `stature` (m): speed, cadence and stride length
/// (any two given determine the third; missing ones from the walk ratio), step width and stance fraction, with the
/// slow_small_steps impairment's changes.
inline GaitParameters resolveGaitParameters(const GaitConfig& config, double stature) {
  const std::string where = "resolveGaitParameters";
  const double sev = std::clamp(config.severity, 0.0, 1.0);
  double speed = config.speed;
  double walk_ratio_factor = 1.0, extra_width = 0.0;
  if (config.impairment == Impairment::SlowSmallSteps) {
    speed = std::min(speed, 1.0 - 0.4 * sev);
    walk_ratio_factor = 1.0 - 0.3 * sev;
    extra_width = 0.04 * sev;
  }
  check(speed > 0.0, where, "expected a positive speed, got ", speed, " m/s");
  GaitParameters p = gaitParametersForSpeed(speed, stature, config.step_width + extra_width, walk_ratio_factor);
  if (config.cadence > 0.0 && config.stride_length > 0.0) {
    p.cadence = config.cadence;
    p.stride_length = config.stride_length;
    p.speed = p.stride_length * p.cadence / 120.0;
  } else if (config.cadence > 0.0) {
    p.cadence = config.cadence;
    p.stride_length = 120.0 * p.speed / p.cadence;
  } else if (config.stride_length > 0.0) {
    p.stride_length = config.stride_length;
    p.cadence = 120.0 * p.speed / p.stride_length;
  }
  p.stance_fraction = config.stance_fraction > 0.0 ? config.stance_fraction
                                                  : std::clamp(0.68 - 0.07 * (p.speed - 0.4), 0.60, 0.70);
  check(p.cadence > 20.0 && p.cadence < 200.0, where, "cadence ", p.cadence, " steps/min is outside 20-200");
  check(p.stride_length > 0.1 && p.stride_length < 2.5, where, "stride length ", p.stride_length,
        " m is outside 0.1-2.5 m");
  check(p.stance_fraction >= 0.57 && p.stance_fraction <= 0.72, where, "stance fraction ", p.stance_fraction,
        " is outside 0.57-0.72");
  return p;
}

}  // namespace mmc::synth
