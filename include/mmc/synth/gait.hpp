// Synthetic walking: joint angles over time from the normative gait cycle, scaled to a speed, cadence, stride length
// and step width, with impairment variants, and a pelvis placed from the planted feet so that the stance foot does
// not skate. Also the footfalls a pressure walkway (GaitRite) would record.
//
// Frames: the walk is built in a local frame (X forward, Y left, Z up, floor at z = 0) and then turned and moved
// onto a straight path in the room (world frame Z up). Units: metres, radians, seconds.
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/core/footfall.hpp>
#include <mmc/core/types.hpp>
#include <mmc/kinematics.hpp>
#include <mmc/synth/gait_cycle.hpp>
#include <mmc/synth/gait_cycle_data.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>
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

/// How the generator's solves went (see generateWalk()): each part reports whether it reached its tolerance.
struct GaitSolveReport {
  int step_iterations = 0;      ///< Newton / Broyden iterations of the step solve, over all its rounds
  int step_rounds = 0;          ///< step solves run (1 + one per clearance round that changed the circumduction)
  int walk_simulations = 0;     ///< walks simulated (every evaluation of the step residual is one or more)
  double step_residual = 0.0;   ///< m, largest |stride, width, step difference - request| after the last solve
  bool step_converged = false;  ///< step_residual below the solve's tolerance (2e-4 m)
  double landing_gap = 0.0;     ///< m, largest |swing-foot height at its planned strike| after the last closure
  bool landing_converged = false;
  int clearance_rounds = 0;     ///< rounds that raised circumduction for toe clearance
};

/// A generated walk: the model's coordinates at `fps`, the footfalls (world frame), and what was asked for and
/// what came out (measured on the walk's steady state).
struct Walk {
  Motion motion;                     ///< model coordinates (radians, metres), world frame
  std::vector<Footfall> footfalls;   ///< those whose heel strike lies within the walk, in time order
  GaitParameters requested;
  GaitParameters achieved;
  double step_length_right = 0.0;    ///< m, achieved (right heel ahead of the previous left heel)
  double step_length_left = 0.0;
  double min_toe_clearance[2] = {0.0, 0.0};  ///< m, achieved, right and left
  double heading = 0.0;              ///< rad, direction of progression in the world (about +Z from +X)
  // The generator's solved knobs (for the record).
  double amplitude_scale = 1.0;      ///< sagittal amplitude factor that gives the stride length
  double abduction_offset = 0.0;     ///< rad of hip abduction added to both hips for the step width
  double flexion_asymmetry = 0.0;    ///< rad of hip flexion added on the right, removed on the left
  double circumduction[2] = {0.0, 0.0};  ///< rad of swing-phase hip abduction added for clearance
  double landing[2] = {0.0, 0.0};        ///< rad of late-stance knee flexion added so the other foot lands
  double obliquity = 0.0;                ///< rad of constant pelvic list evening out a leg-length difference
  /// Heel strikes of the walk that had to be forced because the swing foot hovered above the floor at its latest
  /// time (the foot is then pulled down over the loading response and slides by up to a few cm). 0 in the tested
  /// range of 0.6-1.4 m/s; some subjects below 0.6 m/s.
  int forced_heel_strikes = 0;
  GaitSolveReport solve;  ///< how the solves went
};

/// Largest error (m) of a generated walk's steady-state step lengths and step width (against the requested stride,
/// asymmetry and width); generateWalk() throws mmc::Error beyond it.
inline constexpr double kMaxStepError = 0.001;

namespace detail {

inline double smoothstep(double x) {
  if (x <= 0.0) return 0.0;
  if (x >= 1.0) return 1.0;
  return x * x * (3.0 - 2.0 * x);
}
inline double fractional(double x) { return x - std::floor(x); }

/// Phase (cycles) after the nominal heel strike at which the swing heel lands. The nominal strike is the measured
/// cycle's phase 0, found by Zeni et al. 2008 (the heel's maximum lead over the pelvis); in the source walk's own
/// heel marker (markers_walk.trc, R.Heel) the heel stops moving forward and comes down 0.01-0.04 cycles after it.
inline constexpr double kContactPhase = 0.01;

/// A smooth window over the periodic phase interval [from, to] (cycles, to may exceed from + 1 is not allowed),
/// rising and falling over `ramp`: 1 inside, 0 outside.
inline double phaseWindow(double phase, double from, double to, double ramp) {
  const double length = to - from;
  const double u = fractional(phase - from + ramp);  // 0 at from - ramp
  const double x = u - ramp;                         // position relative to `from`
  if (x < -ramp || x > length + ramp) return 0.0;
  return smoothstep((x + ramp) / ramp) * smoothstep((length + ramp - x) / ramp);
}

/// Rearfoot inversion (+) / eversion (-) over the cycle (deg at phase %, heel strike at 0): slightly inverted at
/// contact, eversion of about 5 deg through loading response and midstance, inversion of about 5 deg at push-off,
/// near neutral in swing: the pattern reported for healthy adults (e.g. Cornwall and McPoil 1999, J Am Podiatr Med
/// Assoc 89; Moseley et al. 1996). A shape, not a fit to one data set; the amplitude is approximate.
inline const FourierCurve& subtalarCurve() {
  static const FourierCurve curve = [] {
    const double points[][2] = {{0, 2},   {5, -1},  {12, -4}, {20, -4.5}, {30, -3.5}, {40, -2}, {50, 1},
                                {58, 4},  {62, 5},  {70, 3},  {80, 1},    {90, 1},    {95, 1.5}};
    std::vector<double> phase, value;
    for (const auto& p : points) {
      phase.push_back(p[0] / 100.0);
      value.push_back(p[1] * kTwoPi / 360.0);
    }
    return fitFourierCurve(phase, value, 4);
  }();
  return curve;
}

/// A periodic table over the phase (cycles), evaluated with Catmull-Rom interpolation (C1).
struct PhaseTable {
  std::vector<double> values;  ///< at phases k / size()
  double evaluate(double phase) const {
    const int n = static_cast<int>(values.size());
    if (n == 0) return 0.0;
    const double x = fractional(phase) * n;
    const int i = static_cast<int>(std::floor(x)) % n;
    const double u = x - std::floor(x);
    const double p0 = values[(i + n - 1) % n], p1 = values[i], p2 = values[(i + 1) % n], p3 = values[(i + 2) % n];
    return p1 + 0.5 * u * (p2 - p0 + u * (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3 + u * (3.0 * (p1 - p2) + p3 - p0)));
  }
};

/// The share of PatternKnobs::landing over the stance side's phase (toe off at `toe_off`): rising over the 0.08
/// cycles before the other foot's planned contact (0.5 + kContactPhase) to 1 at it, so that the swing foot comes
/// down onto the floor there rather than skimming it over terminal swing, held through pre-swing and falling to 0
/// from 0.05 to 0.20 cycles after toe off, once the knee flexion of early swing has lifted the foot (taken away
/// earlier, it would push the toes back into the floor).
inline double landingProfile(double phase, double toe_off) {
  const double contact = 0.5 + kContactPhase;
  return smoothstep((phase - (contact - 0.08)) / 0.08) * (1.0 - smoothstep((phase - toe_off - 0.05) / 0.15));
}

/// Extension of the toes in swing (rad; mtp_angle is its negative: its positive sense flexes the toes, and the
/// oblique joint axis turns the toes up by 0.81 of it) at the cycle's phase `psi` (0-1) with toe off at `toe_off`:
/// 25 deg from just after toe off through early swing, where the foot is still pitched steeply down and the toe tip
/// would otherwise dip below the floor, relaxing to 10 deg by late swing and to 0 at heel strike. The measured MTP
/// joint is most extended at toe off and stays extended through swing (the long toe extensors act in swing); in
/// stance the model's toes stay in line with the foot, which rolls over the toe tip after heel off (FootGeometry).
inline double swingToeExtension(double psi, double toe_off) {
  constexpr double kPeak = 25.0 * kTwoPi / 360.0, kLate = 10.0 * kTwoPi / 360.0;
  const double rise = smoothstep((psi - toe_off) / 0.03);
  const double relax = kPeak - (kPeak - kLate) * smoothstep((psi - toe_off - 0.13) / 0.15);
  return rise * relax * (1.0 - smoothstep((psi - 0.94) / 0.06));
}

/// Knobs the generator solves for.
struct PatternKnobs {
  double amplitude = 1.0;
  double abduction = 0.0;
  double flexion_asymmetry = 0.0;
  std::array<double, 2> circumduction = {0.0, 0.0};
  /// Knee flexion (rad, with half as much ankle dorsiflexion) added to a side's stance leg in late single support
  /// (see landingProfile()), lowering the pelvis so that the other foot comes down in time (where it would otherwise
  /// hover: small steps).
  std::array<double, 2> landing = {0.0, 0.0};
  /// Constant pelvic list (rad, about world +X: positive lowers the right side) that evens out a leg-length
  /// difference at heel strike.
  double obliquity = 0.0;
  /// Hip rotation added over each side's stance (by the side's own phase) so that the planted foot keeps its
  /// heading; see stanceYawCorrection().
  std::array<PhaseTable, 2> hip_rotation_correction;
  /// Hip flexion, knee, ankle and hip adduction added to the trailing leg in double support (by the side's phase) so that its
  /// planted point stays put while the pelvis follows the leading foot; see doubleSupportCorrection().
  std::array<PhaseTable, 2> hip_flexion_correction;
  std::array<PhaseTable, 2> knee_correction;
  std::array<PhaseTable, 2> ankle_correction;
  std::array<PhaseTable, 2> hip_adduction_correction;
  /// Toe extension (rad of mtp extension, by the side's phase) over late stance; see stanceToeExtension().
  std::array<PhaseTable, 2> toe_extension;
};

/// The joint angles of the walk as a function of time (all model coordinates but the pelvis translations, which
/// the Walker places), walking along +X of the local frame. Right heel strike nominally at t = n * period.
class GaitPattern {
 public:
  GaitPattern(const kinematics::Model<double>& model, const GaitCycle& cycle, const GaitParameters& parameters,
              const GaitConfig& config, const PatternKnobs& knobs)
      : cycle_(cycle), parameters_(parameters), config_(config), knobs_(knobs), num_coordinates_(model.numCoordinates()) {
    period_ = parameters.cycleTime();
    // Phase warp (see warped()): the requested contralateral toe off, toeOffPhase() - 1/2, onto the cycle's.
    warp_knot_ = toeOffPhase() - 0.5;
    warp_value_ = cycle.toe_off_phase - 0.5;
    check(warp_knot_ > 0.0 && warp_knot_ < 0.5 && warp_value_ > 0.0 && warp_value_ < 0.5, "GaitPattern",
          "expected toe off between 50 and 100 % of the cycle, got ", toeOffPhase(), " (requested) and ",
          cycle.toe_off_phase, " (the cycle's)");
    const double d1 = warp_value_ / warp_knot_, d2 = (0.5 - warp_value_) / (0.5 - warp_knot_);
    warp_slope_ = 2.0 * d1 * d2 / (d1 + d2);
    auto find = [&](const std::string& name) {
      const int c = model.findCoordinate(name);
      check(c >= 0, "GaitPattern", "the model has no coordinate '", name, "'");
      return c;
    };
    for (int side = 0; side < 2; ++side) {
      const std::string suffix = side == 0 ? "_r" : "_l";
      Leg& leg = legs_[side];
      leg.hip_flexion = find("hip_flexion" + suffix);
      leg.hip_adduction = find("hip_adduction" + suffix);
      leg.hip_rotation = find("hip_rotation" + suffix);
      leg.knee = find("knee_angle" + suffix);
      leg.ankle = find("ankle_angle" + suffix);
      leg.subtalar = find("subtalar_angle" + suffix);
      leg.mtp = find("mtp_angle" + suffix);
      leg.arm = {find("arm_flex" + suffix), find("arm_add" + suffix), find("arm_rot" + suffix),
                 find("elbow_flex" + suffix), find("pro_sup" + suffix)};
    }
    for (const std::string& name : measuredAxialCoordinates()) axial_.push_back(find(name));
    neck_ = {find("neck_flexion"), find("neck_bending"), find("neck_rotation")};
    auto curve = [&](const std::string& name) {
      const FourierCurve* f = cycle.findRight(name);
      check(f != nullptr, "GaitPattern", "the gait cycle has no curve for '", name, "'");
      return f;
    };
    hip_flexion_ = curve("hip_flexion_r");
    hip_adduction_ = curve("hip_adduction_r");
    hip_rotation_ = curve("hip_rotation_r");
    knee_ = curve("knee_angle_r");
    ankle_ = curve("ankle_angle_r");
    arm_ = {curve("arm_flex_r"), curve("arm_add_r"), curve("arm_rot_r"), curve("elbow_flex_r"), curve("pro_sup_r")};
    knee_min_ = std::numeric_limits<double>::infinity();
    for (int i = 0; i < 1000; ++i) knee_min_ = std::min(knee_min_, knee_->evaluate(i / 1000.0));
    for (const std::string& name : measuredAxialCoordinates()) {
      const FourierCurve* f = cycle.findAxial(name);
      check(f != nullptr, "GaitPattern", "the gait cycle has no curve for '", name, "'");
      axial_curves_.push_back(f);
    }
    arm_swing_ = config.impairment == Impairment::SlowSmallSteps ? 1.0 - 0.5 * config.severity : 1.0;
  }

  double period() const { return period_; }
  /// Phase (cycles) of a side at time t: right heel strike at integers, left at half-integers (right phase - 1/2).
  double phase(Side side, double t) const { return t / period_ - (side == Side::Left ? 0.5 : 0.0); }
  /// The warped phase at which the cycle's curves are evaluated: a monotone C1 map (cubic Hermite pieces, slopes the
  /// harmonic means of the neighbouring secants, Fritsch and Carlson 1980) that keeps both heel strikes (0, 1/2) and
  /// takes the requested contralateral toe off (toeOffPhase() - 1/2) and toe off to the cycle's. Its deviation from
  /// the identity repeats every half cycle, so the two legs (half a cycle apart) stay in the cycle's phase relation
  /// with each other: double support is stretched (slow walking) or shortened for both legs alike, and the loop
  /// between the feet closes as in the measured walk.
  double warped(double phase) const {
    const double half = 0.5 * std::floor(2.0 * phase);
    const double x = phase - half;  // [0, 1/2)
    const bool first = x < warp_knot_;
    const double x0 = first ? 0.0 : warp_knot_, x1 = first ? warp_knot_ : 0.5;
    const double y0 = first ? 0.0 : warp_value_, y1 = first ? warp_value_ : 0.5;
    const double h = x1 - x0, u = (x - x0) / h, u2 = u * u, u3 = u2 * u;
    return half + (2.0 * u3 - 3.0 * u2 + 1.0) * y0 + (u3 - 2.0 * u2 + u) * h * warp_slope_ +
           (-2.0 * u3 + 3.0 * u2) * y1 + (u3 - u2) * h * warp_slope_;
  }
  /// The requested stance fraction (clamped to 0.57-0.72).
  double stanceFraction() const { return std::clamp(parameters_.stance_fraction, 0.57, 0.72); }
  /// Toe-off phase, cycles after the nominal heel strike: the foot lands kContactPhase after it and stands for the
  /// stance fraction.
  double toeOffPhase() const { return stanceFraction() + kContactPhase; }

  /// Fills q (model.numCoordinates()) at time t; pelvis translations are set to 0. `with_neck` adds the head
  /// stabilisation (not needed to place the feet).
  void coordinates(double t, double* q, bool with_neck = true) const {
    for (int c = 0; c < num_coordinates_; ++c) q[c] = 0.0;
    const double A = knobs_.amplitude, K = 1.0 + 0.5 * (knobs_.amplitude - 1.0);
    const double deg = kTwoPi / 360.0;
    const double sev = std::clamp(config_.severity, 0.0, 1.0);
    for (int side = 0; side < 2; ++side) {
      const Side s = static_cast<Side>(side);
      const double psi = warped(phase(s, t));
      const FourierBasis basis(psi, 8);
      const Leg& leg = legs_[side];
      const bool affected = s == config_.affected_side;
      // Swing of the normative cycle: toe off at cycle.toe_off_phase to heel strike at 1.
      const double swing = detail::phaseWindow(psi, cycle_.toe_off_phase + 0.02, 0.98, 0.05);
      const double sign = side == 0 ? 1.0 : -1.0;
      double hip = hip_flexion_->mean + A * (hip_flexion_->evaluate(basis) - hip_flexion_->mean) +
                   sign * knobs_.flexion_asymmetry;
      double adduction = hip_adduction_->evaluate(basis) - knobs_.abduction - knobs_.circumduction[side] * swing;
      double knee = knee_min_ + K * (knee_->evaluate(basis) - knee_min_);
      double ankle = ankle_->mean + K * (ankle_->evaluate(basis) - ankle_->mean);
      if (affected) {
        switch (config_.impairment) {
          case Impairment::FootDrop: {
            // From just after toe off through initial contact into loading response.
            const double drop = detail::phaseWindow(psi, cycle_.toe_off_phase + 0.04, 1.12, 0.05);
            ankle = (1.0 - sev * drop) * ankle + sev * drop * (-15.0 * deg);
            hip += sev * swing * 8.0 * deg;
            knee += sev * swing * 12.0 * deg;
            break;
          }
          case Impairment::StiffKnee:
            knee = knee_min_ + (1.0 - 0.6 * sev * swing) * (knee - knee_min_);
            break;
          case Impairment::HipCircumduction:
            adduction -= sev * swing * 12.0 * deg;
            break;
          default:
            break;
        }
      }
      const double own_phase = phase(s, t);
      q[leg.hip_flexion] = hip + knobs_.hip_flexion_correction[side].evaluate(own_phase);
      q[leg.hip_adduction] = adduction + knobs_.hip_adduction_correction[side].evaluate(own_phase);
      q[leg.hip_rotation] = hip_rotation_->evaluate(basis) + knobs_.hip_rotation_correction[side].evaluate(own_phase);
      const double landing = knobs_.landing[side] * landingProfile(detail::fractional(own_phase), toeOffPhase());
      q[leg.knee] = std::max(0.0, knee + landing + knobs_.knee_correction[side].evaluate(own_phase));
      q[leg.ankle] = ankle + 0.5 * landing + knobs_.ankle_correction[side].evaluate(own_phase);
      q[leg.subtalar] = subtalarCurve().evaluate(basis);
      q[leg.mtp] = -std::max({0.0, knobs_.toe_extension[side].evaluate(own_phase),
                              swingToeExtension(psi - std::floor(psi), cycle_.toe_off_phase)});
      for (int j = 0; j < 5; ++j) {
        const FourierCurve& f = *arm_[j];
        const double gain = (j == 0 ? A : 1.0) * arm_swing_;
        q[leg.arm[j]] = f.mean + gain * (f.evaluate(basis) - f.mean);
      }
    }
    // Axial: pelvis and lumbar on the right phase, warped as the legs.
    const double phi = warped(phase(Side::Right, t));
    const FourierBasis axial_basis(phi, 8);
    double trunk_deviation[3] = {0.0, 0.0, 0.0};  // about the tilt, list and rotation axes
    for (std::size_t i = 0; i < axial_.size(); ++i) {
      const FourierCurve& f = *axial_curves_[i];
      double value = f.evaluate(axial_basis);
      if (i == 2) value *= A;  // pelvis rotation grows with the step
      if (i == 1) value += knobs_.obliquity;
      q[axial_[i]] = value;
      trunk_deviation[i % 3] += value - f.mean;
    }
    // Hiking: the pelvis rises on a side in its swing (pelvis_list is about world +X: positive lowers the right
    // side), by 3 deg with circumduction as an impairment and by a quarter of the clearance circumduction.
    for (int side = 0; side < 2; ++side) {
      const Side s = static_cast<Side>(side);
      double hike = 0.25 * knobs_.circumduction[side];
      if (config_.impairment == Impairment::HipCircumduction && s == config_.affected_side) hike += sev * 3.0 * deg;
      if (hike == 0.0) continue;
      const double swing = detail::phaseWindow(warped(phase(s, t)), cycle_.toe_off_phase + 0.02, 0.98, 0.05);
      q[axial_[1]] += (s == Side::Right ? -1.0 : 1.0) * swing * hike;
    }
    if (with_neck) {
      const double k = config_.head_stabilisation;
      for (int j = 0; j < 3; ++j) q[neck_[j]] = -k * trunk_deviation[j];
    }
  }

 private:
  struct Leg {
    int hip_flexion = -1, hip_adduction = -1, hip_rotation = -1, knee = -1, ankle = -1, subtalar = -1, mtp = -1;
    std::array<int, 5> arm = {-1, -1, -1, -1, -1};
  };
  const GaitCycle& cycle_;
  GaitParameters parameters_;
  GaitConfig config_;
  PatternKnobs knobs_;
  int num_coordinates_ = 0;
  double period_ = 1.0;
  double warp_knot_ = 0.12, warp_value_ = 0.12, warp_slope_ = 1.0;
  std::array<Leg, 2> legs_;
  std::vector<int> axial_;
  std::array<int, 3> neck_ = {-1, -1, -1};
  const FourierCurve *hip_flexion_ = nullptr, *hip_adduction_ = nullptr, *hip_rotation_ = nullptr, *knee_ = nullptr,
                     *ankle_ = nullptr;
  std::array<const FourierCurve*, 5> arm_ = {};
  std::vector<const FourierCurve*> axial_curves_;
  double knee_min_ = 0.0;
  double arm_swing_ = 1.0;
};

/// Length (m, before scaling) from the metatarsophalangeal joint (the toes' origin) to the toe-tip contact point,
/// along the toes' long axis: under the pad of the hallux, which the BODY_25 / Halpe BigToe keypoint of this model
/// (0.065 m ahead of the joint) sits over.
inline constexpr double kToeTipLength = 0.06;

/// The three contact points of each foot, all on the floor in the model's default pose: the heel (under the
/// calcaneus origin) and the ball of the foot (under the metatarsophalangeal joint, the toes' origin) on the
/// calcaneus, and the toe tip (kToeTipLength ahead of the joint) on the toes. Offsets in their body's frame before
/// scaling.
struct FootGeometry {
  static constexpr int kHeel = 0, kBall = 1, kTip = 2, kPoints = 3;
  std::array<int, 2> calcn = {-1, -1};
  std::array<int, 2> toes = {-1, -1};
  std::array<std::array<Eigen::Vector3d, kPoints>, 2> offset;  ///< [side][heel, ball, tip]
  std::array<int, 2> mtp = {-1, -1};  ///< the mtp_angle coordinates
  /// Turn of the toes' long axis about the foot's transverse axis per radian of mtp_angle (the joint axis is
  /// oblique: 0.81 in the Rajagopal model).
  std::array<double, 2> toe_pitch_per_radian = {1.0, 1.0};
  /// Largest toe extension (rad): 95 % of mtp_angle's range in that sense.
  std::array<double, 2> max_toe_extension = {0.5, 0.5};

  explicit FootGeometry(const kinematics::Model<double>& model) {
    kinematics::Data<double> data(model);
    const Eigen::VectorXd q = model.defaultCoordinates();
    kinematics::forwardKinematics(model, data, q.data());
    for (int side = 0; side < 2; ++side) {
      const std::string suffix = side == 0 ? "_r" : "_l";
      calcn[side] = model.findBody("calcn" + suffix);
      toes[side] = model.findBody("toes" + suffix);
      check(calcn[side] >= 0 && toes[side] >= 0, "FootGeometry", "the model has no calcn", suffix, " or toes", suffix,
            " body");
      const auto& heel_pose = data.world_from_body[calcn[side]];
      const auto& toes_pose = data.world_from_body[toes[side]];
      Eigen::Vector3d heel = heel_pose.t, ball = toes_pose.t, tip = toes_pose.t + kToeTipLength * toes_pose.R.col(0);
      // The default pose stands on the floor z = 0 (pelvis_ty default): the lowest sole point.
      heel.z() = ball.z() = tip.z() = 0.0;
      offset[side][kHeel] = heel_pose.R.transpose() * (heel - heel_pose.t);
      offset[side][kBall] = heel_pose.R.transpose() * (ball - heel_pose.t);
      offset[side][kTip] = toes_pose.R.transpose() * (tip - toes_pose.t);
      mtp[side] = model.findCoordinate("mtp_angle" + suffix);
      const kinematics::Joint<double>& joint = model.joint(toes[side]);
      check(mtp[side] >= 0 && joint.type == kinematics::JointType::Revolute && joint.coordinate == mtp[side],
            "FootGeometry", "expected toes", suffix, " on a revolute joint driven by mtp_angle", suffix);
      toe_pitch_per_radian[side] = std::max(0.1, std::abs((joint.parent_from_joint.R * joint.axis).z()));
      const double lower = model.coordinate(mtp[side]).lower;
      max_toe_extension[side] = std::isfinite(lower) && lower < 0.0 ? -0.95 * lower : 0.5;
    }
  }
  int body(int side, int point) const { return point == kTip ? toes[side] : calcn[side]; }
  /// The contact points (world frame) after forwardKinematics() filled `data`.
  std::array<std::array<Eigen::Vector3d, kPoints>, 2> points(const kinematics::Data<double>& data) const {
    std::array<std::array<Eigen::Vector3d, kPoints>, 2> c;
    for (int side = 0; side < 2; ++side) {
      for (int k = 0; k < kPoints; ++k) {
        const int b = body(side, k);
        c[side][k] = data.world_from_body[b].R * offset[side][k].cwiseProduct(data.body_scale[b]) + data.world_from_body[b].t;
      }
    }
    return c;
  }
};
/// [side][heel, ball, tip] contact points, world frame.
using FootPoints = std::array<std::array<Eigen::Vector3d, FootGeometry::kPoints>, 2>;
/// The lowest of a foot's contact points (index).
inline int lowestPoint(const std::array<Eigen::Vector3d, FootGeometry::kPoints>& c) {
  int best = 0;
  for (int k = 1; k < FootGeometry::kPoints; ++k)
    if (c[k].z() < c[best].z()) best = k;
  return best;
}

/// The heading (yaw about +Z, rad) of each foot's calcaneus long axis at time t, for the pattern's angles.
inline std::array<double, 2> footYaw(const kinematics::Model<double>& model, kinematics::Data<double>& data,
                                     const FootGeometry& feet, const double* group_scales, const GaitPattern& pattern,
                                     double t, Eigen::VectorXd& q) {
  pattern.coordinates(t, q.data(), false);
  kinematics::forwardKinematics(model, data, q.data(), group_scales);
  std::array<double, 2> yaw;
  for (int side = 0; side < 2; ++side) {
    const Eigen::Vector3d x = data.world_from_body[feet.calcn[side]].R.col(0);
    yaw[side] = std::atan2(x.y(), x.x());
  }
  return yaw;
}

/// The hip-rotation correction that keeps a planted foot's heading constant: the measured cycle's foot turns by a
/// few degrees about the vertical during stance (a rigid model foot on curves from another body), which would spin
/// the foot about its contact point on the floor. Over each side's stance (by its phase: in from heel strike over
/// 12 % of the cycle, out from toe off over 10 %) the hip rotation is changed by (mean stance heading - heading) /
/// (d heading / d hip rotation), two fixed-point rounds on 128 phase samples.
inline std::array<PhaseTable, 2> stanceYawCorrection(const kinematics::Model<double>& model, const FootGeometry& feet,
                                                     const double* group_scales, const GaitCycle& cycle,
                                                     const GaitParameters& parameters, const GaitConfig& config,
                                                     PatternKnobs knobs) {
  constexpr int kSamples = 128;
  kinematics::Data<double> data(model);
  Eigen::VectorXd q(model.numCoordinates());
  std::array<PhaseTable, 2> correction;
  for (int side = 0; side < 2; ++side) correction[side].values.assign(kSamples, 0.0);
  for (int round = 0; round < 2; ++round) {
    knobs.hip_rotation_correction = correction;
    const GaitPattern pattern(model, cycle, parameters, config, knobs);
    const double T = pattern.period(), stance = pattern.toeOffPhase();
    PatternKnobs nudged = knobs;
    constexpr double kNudge = 0.01;
    for (int side = 0; side < 2; ++side) {
      nudged.hip_rotation_correction[side].values.assign(kSamples, 0.0);
      for (int k = 0; k < kSamples; ++k) nudged.hip_rotation_correction[side].values[k] = correction[side].values[k] + kNudge;
    }
    const GaitPattern nudged_pattern(model, cycle, parameters, config, nudged);
    for (int side = 0; side < 2; ++side) {
      std::vector<double> yaw(kSamples), gain(kSamples), weight(kSamples);
      double sum = 0.0, sum_weight = 0.0;
      for (int k = 0; k < kSamples; ++k) {
        const double phase = static_cast<double>(k) / kSamples;
        const double t = (phase + (side == 1 ? 0.5 : 0.0)) * T;
        yaw[k] = footYaw(model, data, feet, group_scales, pattern, t, q)[side];
        const double yaw_nudged = footYaw(model, data, feet, group_scales, nudged_pattern, t, q)[side];
        gain[k] = (yaw_nudged - yaw[k]) / kNudge;
        weight[k] = smoothstep(phase / 0.12) * (1.0 - smoothstep((phase - stance) / 0.10));
        if (phase >= 0.12 && phase <= stance) {
          sum += yaw[k];
          sum_weight += 1.0;
        }
      }
      const double mean = sum_weight > 0.0 ? sum / sum_weight : 0.0;
      for (int k = 0; k < kSamples; ++k) {
        const double g = std::abs(gain[k]) > 0.2 ? gain[k] : (gain[k] >= 0.0 ? 0.2 : -0.2);
        correction[side].values[k] += weight[k] * (mean - yaw[k]) / g;
      }
    }
  }
  return correction;
}

/// Early swing (cycles after toe off) over which the swing foot is kept kLiftOffMargin (m) above the floor.
inline constexpr double kLiftOffWindow = 0.12, kLiftOffMargin = 0.002;

/// Heel-rise angle (rad) of a foot after forwardKinematics(): the pitch of its calcaneus long axis below the
/// horizontal (0 standing in the default pose, > 0 with the heel up).
inline double heelRise(const kinematics::Data<double>& data, int calcn) {
  return -std::asin(std::clamp(data.world_from_body[calcn].R(2, 0), -1.0, 1.0));
}

/// Largest toe extension in stance (rad of mtp_angle; 15 deg of toe pitch with the Rajagopal model's oblique axis).
inline constexpr double kMaxStanceToeExtension = 18.0 * kTwoPi / 360.0;
/// Time after toe off (cycles) over which the toes are kept flat, then the extension is faded out.
inline constexpr double kToeExtensionHold = 0.08, kToeExtensionFade = 0.10;

/// The toe extension (rad) that keeps the toes flat on the floor for a heel rise `heel_rise` (rad) at `phase`
/// (toe off at `toe_off`): heel rise / the joint's toe pitch per radian, at most kMaxStanceToeExtension in stance,
/// rising to the joint's range over the first 0.03 cycles after toe off, and faded out after kToeExtensionHold.
inline double flatToeExtension(const FootGeometry& feet, int side, double heel_rise, double phase, double toe_off) {
  const double after = phase - toe_off;
  const double cap = kMaxStanceToeExtension +
                     (feet.max_toe_extension[side] - kMaxStanceToeExtension) * smoothstep(after / 0.03);
  const double fade = 1.0 - smoothstep((after - kToeExtensionHold) / kToeExtensionFade);
  return std::clamp(heel_rise / feet.toe_pitch_per_radian[side], 0.0, std::max(cap, 0.0)) * fade;
}

/// The toe extension over late stance and early swing that keeps the toes flat on the floor while the heel rises
/// (the foot rolls over the metatarsal heads, the ball contact point, with the metatarsophalangeal joints
/// extending), up to kMaxStanceToeExtension in stance, beyond which the foot rolls on over the toe tip; after toe
/// off the toes stay flat while the foot lifts off (flatToeExtension()), then the swing profile swingToeExtension()
/// takes over. By each side's phase from 0.2 cycles (256 samples); the double-support correction refines it from
/// the contralateral heel strike on. A rigid foot rolling over the ball instead would push the toes into the floor
/// (2-4 cm at toe off), one rolling over the toe tip from heel off would lift the pelvis in late stance.
inline std::array<PhaseTable, 2> stanceToeExtension(const kinematics::Model<double>& model, const FootGeometry& feet,
                                                    const double* group_scales, const GaitCycle& cycle,
                                                    const GaitParameters& parameters, const GaitConfig& config,
                                                    PatternKnobs knobs) {
  constexpr int kSamples = 256;
  for (int side = 0; side < 2; ++side) knobs.toe_extension[side].values.clear();
  const GaitPattern pattern(model, cycle, parameters, config, knobs);
  const double T = pattern.period(), toe_off = pattern.toeOffPhase();
  kinematics::Data<double> data(model);
  Eigen::VectorXd q(model.numCoordinates());
  std::array<PhaseTable, 2> extension;
  for (int side = 0; side < 2; ++side) {
    std::vector<double>& values = extension[side].values;
    values.assign(kSamples, 0.0);
    for (int k = 0; k < kSamples; ++k) {
      const double phase = static_cast<double>(k) / kSamples;
      if (phase < 0.2 || phase > toe_off + kToeExtensionHold + kToeExtensionFade) continue;
      pattern.coordinates((phase + (side == 1 ? 0.5 : 0.0)) * T, q.data(), false);
      kinematics::forwardKinematics(model, data, q.data(), group_scales);
      values[k] = flatToeExtension(feet, side, heelRise(data, feet.calcn[side]), phase, toe_off);
    }
  }
  return extension;
}

/// The trailing-leg correction that keeps both feet planted in double support. With the leading foot planted, the
/// trailing foot's planted point moves by how far the measured angles (from another body, with a rigid foot) fail
/// to close the loop between the two feet: a few cm forward over pre-swing. Over each side's pre-swing (by its
/// phase: from the contralateral heel strike at `contralateral_strike[side]` to toe off) its hip flexion and
/// adduction, knee and ankle angles are changed so that the vector from the leading foot's contact point to the
/// trailing foot's stays what it was at the strike (damped least squares, minimum-norm steps: the trailing leg is
/// nearly straight there, so hip and knee alone cannot lengthen it; 256 phase samples); after toe off the change
/// fades out over 10 % of the cycle.
inline void doubleSupportCorrection(const kinematics::Model<double>& model, const FootGeometry& feet,
                                    const double* group_scales, const GaitCycle& cycle,
                                    const GaitParameters& parameters, const GaitConfig& config,
                                    const std::array<double, 2>& contralateral_strike, PatternKnobs& knobs) {
  constexpr int kSamples = 256;
  kinematics::Data<double> data(model);
  Eigen::VectorXd q(model.numCoordinates());
  for (int side = 0; side < 2; ++side) {
    knobs.hip_flexion_correction[side].values.assign(kSamples, 0.0);
    knobs.knee_correction[side].values.assign(kSamples, 0.0);
    knobs.ankle_correction[side].values.assign(kSamples, 0.0);
    knobs.hip_adduction_correction[side].values.assign(kSamples, 0.0);
  }
  const GaitPattern nominal(model, cycle, parameters, config, knobs);
  const double T = nominal.period(), toe_off = nominal.toeOffPhase(), hold = 0.08, fade = 0.12;
  auto contacts = [&](const double* coordinates) {
    kinematics::forwardKinematics(model, data, coordinates, group_scales);
    return feet.points(data);
  };
  for (int side = 0; side < 2; ++side) {
    const int other = 1 - side;
    const double offset = side == 1 ? 0.5 : 0.0;
    const double a = contralateral_strike[side];
    if (!(a > 0.3 && a < toe_off)) continue;
    const std::string suffix = side == 0 ? "_r" : "_l";
    const int joints[4] = {model.findCoordinate("hip_flexion" + suffix), model.findCoordinate("knee_angle" + suffix),
                           model.findCoordinate("ankle_angle" + suffix), model.findCoordinate("hip_adduction" + suffix)};
    // Contact points at the contralateral strike: the leading foot's lowest point (where it lands), the trailing
    // foot's lower forefoot point (it rolls over the ball, then the toe tip, in pre-swing). When either foot rolls
    // onto another point, as the walker plants it, the new pair is kept where it is (on the floor).
    nominal.coordinates((a + offset) * T, q.data(), false);
    const auto c0 = contacts(q.data());
    int lead = lowestPoint(c0[other]);
    auto forefoot = [](const std::array<Eigen::Vector3d, FootGeometry::kPoints>& c) {
      return c[FootGeometry::kBall].z() <= c[FootGeometry::kTip].z() ? FootGeometry::kBall : FootGeometry::kTip;
    };
    int trail = forefoot(c0[side]);
    // Both points on the floor (as the walker plants them), the horizontal vector between them kept.
    Eigen::Vector3d target = c0[side][trail] - c0[other][lead];
    target.z() = 0.0;
    // The toe extension follows the corrected heel rise (one sample behind; see stanceToeExtension()).
    std::vector<double>& extension = knobs.toe_extension[side].values;
    if (extension.size() != static_cast<std::size_t>(kSamples)) extension.assign(kSamples, 0.0);
    double toe_extension = extension[std::min(kSamples - 1, static_cast<int>(a * kSamples))];
    Eigen::Vector4d delta = Eigen::Vector4d::Zero();  // hip flexion, knee, ankle, hip adduction
    std::array<std::vector<double>, 4> table;
    for (auto& t : table) t.assign(kSamples, 0.0);
    int last = -1;
    for (int k = 0; k < kSamples; ++k) {
      const double phase = static_cast<double>(k) / kSamples;
      if (phase <= a || phase > toe_off) continue;
      nominal.coordinates((phase + offset) * T, q.data(), false);
      q[feet.mtp[side]] = -toe_extension;
      const Eigen::VectorXd base = q;
      auto residual = [&](const Eigen::Vector4d& d) {
        for (int j = 0; j < 4; ++j) q[joints[j]] = base[joints[j]] + d[j];
        const auto c = contacts(q.data());
        return Eigen::Vector3d(c[side][trail] - c[other][lead] - target);
      };
      for (int iteration = 0; iteration < 3; ++iteration) {
        const Eigen::Vector3d r = residual(delta);
        if (r.norm() < 1e-5) break;
        constexpr double kStep = 1e-4, kDamping = 1e-4;
        Eigen::Matrix<double, 3, 4> J;
        for (int j = 0; j < 4; ++j) {
          Eigen::Vector4d d = delta;
          d[j] += kStep;
          J.col(j) = (residual(d) - r) / kStep;
        }
        const Eigen::Matrix3d JJt = J * J.transpose() + kDamping * Eigen::Matrix3d::Identity();
        delta += -J.transpose() * JJt.ldlt().solve(r);
        delta = delta.cwiseMax(-0.35).cwiseMin(0.35);
      }
      for (int j = 0; j < 4; ++j) table[j][k] = delta[j];
      last = k;
      residual(delta);  // forward kinematics at the final delta: `data` holds its contact points
      const auto c = feet.points(data);
      toe_extension = extension[k] = flatToeExtension(feet, side, heelRise(data, feet.calcn[side]), phase, toe_off);
      const int next_lead = lowestPoint(c[other]), next_trail = forefoot(c[side]);
      if (next_lead != lead || next_trail != trail) {
        lead = next_lead;
        trail = next_trail;
        target = c[side][trail] - c[other][lead];
        target.z() = 0.0;
      }
    }
    if (last < 0) continue;
    // After toe off: held while the knee flexion of early swing lifts the foot (without it the toe tip would sink
    // back into the floor), then faded out.
    // Lift-off: where the swing foot's lowest point would still come within kLiftOffMargin of the floor (the stance
    // foot's lowest point) in early swing, more knee flexion (the largest needed over early swing, in over the
    // first 0.02 cycles after toe off, out over 0.08 cycles after the last sample that needs it).
    double lift = 0.0, lift_until = toe_off;
    for (int k = last + 1; k < kSamples; ++k) {
      const double phase = static_cast<double>(k) / kSamples;
      if (phase > toe_off + std::max(hold + fade, kToeExtensionHold + kToeExtensionFade)) break;
      const double w = 1.0 - smoothstep((phase - toe_off - hold) / fade);
      for (int j = 0; j < 4; ++j) table[j][k] = w * table[j][last];
      nominal.coordinates((phase + offset) * T, q.data(), false);
      for (int j = 0; j < 4; ++j) q[joints[j]] += table[j][k];
      kinematics::forwardKinematics(model, data, q.data(), group_scales);
      extension[k] = flatToeExtension(feet, side, heelRise(data, feet.calcn[side]), phase, toe_off);
      if (phase > toe_off + kLiftOffWindow) continue;
      q[feet.mtp[side]] = -std::max(extension[k], swingToeExtension(fractional(nominal.warped(phase)),
                                                                    cycle.toe_off_phase));
      auto height = [&](double knee) {
        const double saved = q[joints[1]];
        q[joints[1]] += knee;
        const auto c = contacts(q.data());
        q[joints[1]] = saved;
        return c[side][lowestPoint(c[side])].z() - c[other][lowestPoint(c[other])].z() - kLiftOffMargin;
      };
      double knee = 0.0, h = height(knee);
      for (int iteration = 0; iteration < 4 && h < 0.0; ++iteration) {
        constexpr double kStep = 1e-3;
        const double slope = (height(knee + kStep) - h) / kStep;
        if (!(slope > 1e-3)) break;
        knee = std::min(0.5, knee - h / slope);
        h = height(knee);
      }
      if (knee > 0.0) {
        lift = std::max(lift, knee);
        lift_until = phase;
      }
    }
    if (lift > 0.0) {
      for (int k = last + 1; k < kSamples; ++k) {
        const double phase = static_cast<double>(k) / kSamples;
        if (phase > lift_until + 0.08) break;
        table[1][k] += lift * smoothstep((phase - toe_off) / 0.02) * (1.0 - smoothstep((phase - lift_until) / 0.08));
      }
    }
    knobs.hip_flexion_correction[side].values = table[0];
    knobs.knee_correction[side].values = table[1];
    knobs.ankle_correction[side].values = table[2];
    knobs.hip_adduction_correction[side].values = table[3];
  }
}

/// Height (m) above the floor of a swing foot at its planned heel strike above which the strike counts as forced.
inline constexpr double kForcedStrikeHeight = 0.005;
/// Depth (m) below the floor a swing foot must reach to land before its planned heel strike: one that only grazes
/// the floor before it (the vertical closure of generateWalk() brings its lowest point to the floor) lands then.
inline constexpr double kEarlyContactDepth = 0.002;

/// Places the pelvis over time from the planted feet and finds the gait events. Each stance foot is planted at one
/// contact point at a time (the lower of heel and ball, which gives a heel-to-toe roll); while one foot stands the
/// pelvis translation is exactly the one that keeps its contact point where it landed; in double support the
/// placement passes from the trailing to the leading foot. Heel strike is planned kContactPhase after the nominal
/// one (a foot still above the floor then is put on it; one that goes kEarlyContactDepth below the floor before
/// lands then), toe off a stance fraction after the planned strike.
class Walker {
 public:
  struct Contact {
    double start = 0.0;
    int point = 0;  ///< FootGeometry::kHeel, kBall or kTip
    Eigen::Vector3d world = Eigen::Vector3d::Zero();
  };
  struct Stance {
    double heel_strike = 0.0;
    double toe_off = std::numeric_limits<double>::infinity();
    std::vector<Contact> contacts;
    bool forced = false;  ///< the swing foot was more than kForcedStrikeHeight above the floor at its planned strike
  };

  Walker(const kinematics::Model<double>& model, const FootGeometry& feet, const double* group_scales,
         const GaitPattern& pattern, double blend)
      : model_(model), feet_(feet), group_scales_(group_scales), pattern_(pattern), blend_(blend), data_(model),
        q_(model.numCoordinates()) {}

  const GaitPattern& pattern() const { return pattern_; }
  const std::vector<Stance>& stances(Side side) const { return stances_[static_cast<int>(side)]; }

  /// Contact points [side][heel, ball, tip] at time t with the pelvis translation 0 (world = this + pelvis
  /// translation).
  FootPoints contactPoints(double t) const {
    pattern_.coordinates(t, q_.data(), false);
    kinematics::forwardKinematics(model_, data_, q_.data(), group_scales_);
    return feet_.points(data_);
  }

  /// The world pelvis translation at t (after simulate() covered t).
  Eigen::Vector3d pelvisTranslation(double t) const { return placement(t, contactPoints(t)); }

  /// Time at which simulate() starts: right midstance of the first cycle (a quarter cycle after its heel strike).
  double beginTime() const { return 0.25 * pattern_.period(); }

  /// Builds the stance timeline over [beginTime(), t_end]. It starts in right midstance: the right foot planted on
  /// its lower contact point below the pelvis (x = y = 0), the left foot in swing.
  void simulate(double t_end) {
    const double T = pattern_.period();
    const double h = T / 120.0;
    const double t_begin = beginTime();
    for (auto& s : stances_) s.clear();
    {
      const auto c = contactPoints(t_begin);
      Stance right;
      right.heel_strike = 0.0;
      right.toe_off = pattern_.toeOffPhase() * T;
      Contact contact;
      contact.start = t_begin;
      contact.point = lowestPoint(c[0]);
      contact.world = c[0][contact.point];
      contact.world.z() = 0.0;
      right.contacts.push_back(contact);
      stances_[0].push_back(right);
      in_stance_[0] = true;
      in_stance_[1] = false;
      last_toe_off_[1] = (pattern_.toeOffPhase() - 0.5) * T;
    }
    double t = t_begin;
    while (t < t_end) {
      const double t_next = std::min(t + h, t_end);
      // Scheduled events: toe off of a stance foot whose other foot stands.
      double event_time = std::numeric_limits<double>::infinity();
      int event_kind = -1, event_side = -1;
      for (int side = 0; side < 2; ++side) {
        if (!in_stance_[side] || !in_stance_[1 - side]) continue;
        const double to = stances_[side].back().toe_off;
        if (to > t && to <= t_next && to < event_time) {
          event_time = to;
          event_kind = 0;
          event_side = side;
        }
      }
      // The planned heel strike, kContactPhase after the nominal one, of a swing foot that has not reached the floor
      // before (the vertical closure of generateWalk() puts it on the floor then).
      for (int side = 0; side < 2; ++side) {
        if (in_stance_[side]) continue;
        const double planned =
            nominalHeelStrike(static_cast<Side>(side), last_toe_off_[side] + 0.2 * T) + kContactPhase * T;
        if (planned > t && planned <= t_next && planned < event_time) {
          event_time = planned;
          event_kind = 3;
          event_side = side;
        }
      }
      // Crossings: the swing foot's lowest point reaching the floor; another point of a stance foot going below its
      // planted one.
      auto crossings = [&](double time) {
        const auto c = contactPoints(time);
        const Eigen::Vector3d p = placement(time, c);
        std::array<double, 4> f;
        for (int side = 0; side < 2; ++side) {
          if (in_stance_[side]) {
            const int anchor = stances_[side].back().contacts.back().point;
            f[side] = c[side][lowestPoint(c[side])].z() - c[side][anchor].z();  // < 0: roll onto the lowest point
            f[2 + side] = 1.0;
          } else {
            f[side] = 1.0;
            f[2 + side] = heelStrikeAllowed(side, time)
                              ? c[side][lowestPoint(c[side])].z() + p.z() + kEarlyContactDepth
                              : 1.0;
          }
        }
        return f;
      };
      const auto f0 = crossings(t), f1 = crossings(t_next);
      for (int i = 0; i < 4; ++i) {
        if (!(f0[i] >= 0.0 && f1[i] < 0.0)) continue;
        double lo = t, hi = t_next;
        for (int iteration = 0; iteration < 60 && hi - lo > 1e-12; ++iteration) {
          const double mid = 0.5 * (lo + hi);
          (crossings(mid)[i] < 0.0 ? hi : lo) = mid;
        }
        if (hi < event_time) {
          event_time = hi;
          event_kind = i < 2 ? 1 : 2;
          event_side = i % 2;
        }
      }
      if (event_kind < 0) {
        t = t_next;
        continue;
      }
      applyEvent(event_kind, event_side, event_time);
      t = event_time;
    }
  }

  /// The pelvis translation for contact points `c` at time t from the stance timeline.
  Eigen::Vector3d placement(double t, const FootPoints& c) const {
    const Stance* active[2] = {nullptr, nullptr};
    for (int side = 0; side < 2; ++side) active[side] = activeStance(side, t);
    Eigen::Vector3d p[2];
    for (int side = 0; side < 2; ++side) {
      if (!active[side]) continue;
      const Contact& contact = activeContact(*active[side], t);
      p[side] = contact.world - c[side][contact.point];
    }
    if (active[0] && active[1]) {
      const int lead = active[0]->heel_strike >= active[1]->heel_strike ? 0 : 1;
      const Stance& leading = *active[lead];
      const Stance& trailing = *active[1 - lead];
      const double duration = std::max(1e-9, blend_ * (trailing.toe_off - leading.heel_strike));
      const double w = smoothstep((t - leading.heel_strike) / duration);
      return w * p[lead] + (1.0 - w) * p[1 - lead];
    }
    if (active[0]) return p[0];
    if (active[1]) return p[1];
    // Before the first or after the last stance (not reached in a simulated interval): the nearest stance.
    int best = -1;
    double best_gap = std::numeric_limits<double>::infinity();
    for (int side = 0; side < 2; ++side) {
      for (const Stance& s : stances_[side]) {
        const double gap = t < s.heel_strike ? s.heel_strike - t : (t > s.toe_off ? t - s.toe_off : 0.0);
        if (gap < best_gap) {
          best_gap = gap;
          best = side;
          active[side] = &s;
        }
      }
    }
    check(best >= 0, "Walker", "no stance simulated");
    const Contact& contact = t < active[best]->heel_strike ? active[best]->contacts.front() : active[best]->contacts.back();
    return contact.world - c[best][contact.point];
  }

 private:
  double nominalHeelStrike(Side side, double after) const {
    const double T = pattern_.period();
    const double offset = side == Side::Left ? 0.5 * T : 0.0;
    return std::ceil((after - offset) / T) * T + offset;
  }
  bool heelStrikeAllowed(int side, double t) const {
    const double T = pattern_.period();
    const double nominal = nominalHeelStrike(static_cast<Side>(side), last_toe_off_[side] + 0.2 * T);
    return t >= last_toe_off_[side] + 0.2 * T && t >= nominal - 0.2 * T;
  }
  const Stance* activeStance(int side, double t) const {
    const std::vector<Stance>& list = stances_[side];
    for (auto it = list.rbegin(); it != list.rend(); ++it) {
      if (it->heel_strike <= t && t < it->toe_off) return &*it;
      if (it->heel_strike <= t) break;
    }
    return nullptr;
  }
  static const Contact& activeContact(const Stance& stance, double t) {
    for (auto it = stance.contacts.rbegin(); it != stance.contacts.rend(); ++it)
      if (it->start <= t) return *it;
    return stance.contacts.front();
  }

  void applyEvent(int kind, int side, double t) {
    const double T = pattern_.period();
    const auto c = contactPoints(t);
    const Eigen::Vector3d p = placement(t, c);
    if (kind == 0) {  // toe off
      stances_[side].back().toe_off = t;
      in_stance_[side] = false;
      last_toe_off_[side] = t;
    } else if (kind == 1) {  // roll onto the lowest contact point, where it is now
      Stance& stance = stances_[side].back();
      Contact contact;
      contact.start = t;
      contact.point = lowestPoint(c[side]);
      contact.world = c[side][contact.point] + p;
      stance.contacts.push_back(contact);
    } else {  // heel strike (2: reached the floor, 3: planned)
      Stance stance;
      stance.heel_strike = t;
      stance.forced = kind == 3 && c[side][lowestPoint(c[side])].z() + p.z() > kForcedStrikeHeight;
      // The stance lasts the requested fraction of the cycle from the contact, also when the foot reached the floor
      // a little before its planned strike.
      stance.toe_off = t + pattern_.stanceFraction() * T;
      Contact contact;
      contact.start = t;
      contact.point = lowestPoint(c[side]);
      contact.world = c[side][contact.point] + p;
      contact.world.z() = 0.0;
      stance.contacts.push_back(contact);
      stances_[side].push_back(stance);
      in_stance_[side] = true;
      // The other foot leaves no earlier than a short double support after this contact.
      Stance& other = stances_[1 - side].back();
      if (in_stance_[1 - side]) other.toe_off = std::max(other.toe_off, t + 0.03 * T);
    }
  }

  const kinematics::Model<double>& model_;
  const FootGeometry& feet_;
  const double* group_scales_;
  const GaitPattern& pattern_;
  double blend_;
  mutable kinematics::Data<double> data_;
  mutable Eigen::VectorXd q_;
  std::array<std::vector<Stance>, 2> stances_;
  bool in_stance_[2] = {false, false};
  double last_toe_off_[2] = {0.0, 0.0};
};

/// Footfalls of a simulated walker (local frame), each with its heel and toe floor points.
inline std::vector<Footfall> footfallsOf(const Walker& walker) {
  std::vector<Footfall> result;
  for (int side = 0; side < 2; ++side) {
    for (const Walker::Stance& stance : walker.stances(static_cast<Side>(side))) {
      Footfall f;
      f.side = static_cast<Side>(side);
      f.heel_strike_time = stance.heel_strike;
      f.toe_off_time = stance.toe_off;
      f.heel_first = !stance.contacts.empty() && stance.contacts.front().point == 0;
      bool have_heel = false, have_toe = false;
      for (const Walker::Contact& c : stance.contacts) {
        if (c.point == 0 && !have_heel) {
          f.heel = c.world.head<2>();
          have_heel = true;
        }
        if (c.point == 1 && !have_toe) {
          f.toe = c.world.head<2>();
          have_toe = true;
        }
      }
      if (!have_heel || !have_toe) {
        // The point that never touched: its floor projection at its lowest during stance.
        const double end = std::isfinite(stance.toe_off) ? stance.toe_off : stance.heel_strike + 0.3;
        double lowest = std::numeric_limits<double>::infinity();
        for (int i = 0; i <= 40; ++i) {
          const double t = stance.heel_strike + (end - stance.heel_strike) * i / 40.0;
          const auto c = walker.contactPoints(t);
          const Eigen::Vector3d p = walker.placement(t, c);
          const int k = have_heel ? 1 : 0;
          const Eigen::Vector3d w = c[side][k] + p;
          if (w.z() < lowest) {
            lowest = w.z();
            (k == 0 ? f.heel : f.toe) = w.head<2>();
          }
        }
      }
      result.push_back(f);
    }
  }
  std::sort(result.begin(), result.end(),
            [](const Footfall& a, const Footfall& b) { return a.heel_strike_time < b.heel_strike_time; });
  return result;
}

/// Steady-state spatial parameters of footfalls (strides and steps whose earlier heel strike is at t >= t_from; the
/// walker's first footfall is where it was placed, not where a foot landed): the direction of progression d (the
/// mean stride vector, unit), mean stride length, mean step length per side along d (the side's heel ahead of the
/// previous contralateral heel), and the mean step width, the lateral distance between successive heels (across d).
struct StepSummary {
  double stride = 0.0, step[2] = {0.0, 0.0}, width = 0.0;
  Eigen::Vector2d direction = Eigen::Vector2d::UnitX();
  int count = 0;
};
inline StepSummary summarizeSteps(const std::vector<Footfall>& footfalls, double t_from) {
  StepSummary s;
  Eigen::Vector2d direction_sum = Eigen::Vector2d::Zero();
  double stride_sum = 0.0;
  for (std::size_t i = 2; i < footfalls.size(); ++i) {
    if (footfalls[i - 2].heel_strike_time < t_from || footfalls[i - 2].side != footfalls[i].side) continue;
    const Eigen::Vector2d d = (footfalls[i].heel - footfalls[i - 2].heel).head<2>();
    direction_sum += d;
    stride_sum += d.norm();
    ++s.count;
  }
  if (s.count == 0) return s;
  s.stride = stride_sum / s.count;
  s.direction = direction_sum.normalized();
  const Eigen::Vector2d across(-s.direction.y(), s.direction.x());
  double step_sum[2] = {0.0, 0.0}, width_sum = 0.0;
  int steps[2] = {0, 0};
  for (std::size_t i = 1; i < footfalls.size(); ++i) {
    if (footfalls[i - 1].heel_strike_time < t_from || footfalls[i - 1].side == footfalls[i].side) continue;
    const Eigen::Vector2d d = (footfalls[i].heel - footfalls[i - 1].heel).head<2>();
    const int side = static_cast<int>(footfalls[i].side);
    step_sum[side] += d.dot(s.direction);
    ++steps[side];
    width_sum += std::abs(d.dot(across));
  }
  for (int k = 0; k < 2; ++k)
    if (steps[k] > 0) s.step[k] = step_sum[k] / steps[k];
  if (steps[0] + steps[1] > 0) s.width = width_sum / (steps[0] + steps[1]);
  return s;
}

/// Minimum height of the swing foot's contact points (the toe tip, mostly) over the middle of each swing (30-70 % of
/// it, where the minimum toe clearance of walking lies: before it the toe lifts off and rises to a first maximum,
/// after it the foot comes down to land), m, per side, t >= t_from.
inline std::array<double, 2> swingClearance(const Walker& walker, double t_from) {
  std::array<double, 2> clearance = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  for (int side = 0; side < 2; ++side) {
    const auto& list = walker.stances(static_cast<Side>(side));
    for (std::size_t i = 0; i + 1 < list.size(); ++i) {
      const double a = list[i].toe_off, b = list[i + 1].heel_strike;
      if (!std::isfinite(a) || a < t_from) continue;
      for (int k = 1; k < 24; ++k) {
        const double t = a + (b - a) * (0.3 + 0.4 * k / 24.0);
        const auto c = walker.contactPoints(t);
        const Eigen::Vector3d p = walker.placement(t, c);
        clearance[side] = std::min(clearance[side], c[side][lowestPoint(c[side])].z() + p.z());
      }
    }
  }
  return clearance;
}

/// Rotation matrices in OpenSim's ground frame (Y up) for the pelvis joint: R = Rz(tilt) Rx(list) Ry(rotation).
inline Eigen::Matrix3d pelvisRotationYUp(double tilt, double list, double rotation) {
  return (Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(list, Eigen::Vector3d::UnitX()) *
          Eigen::AngleAxisd(rotation, Eigen::Vector3d::UnitY()))
      .toRotationMatrix();
}
/// The (tilt, list, rotation) of R = Rz(tilt) Rx(list) Ry(rotation).
inline Eigen::Vector3d pelvisAnglesYUp(const Eigen::Matrix3d& R) {
  const double list = std::asin(std::clamp(R(2, 1), -1.0, 1.0));
  const double tilt = std::atan2(-R(0, 1), R(1, 1));
  const double rotation = std::atan2(-R(2, 0), R(2, 2));
  return {tilt, list, rotation};
}

}  // namespace detail

/// The floor contact points of the feet that the walk plants (see detail::FootGeometry): heel (under the calcaneus
/// origin), ball (under the metatarsophalangeal joint) and toe tip of each foot, world frame (m), for coordinates q.
class FootContacts {
 public:
  explicit FootContacts(const kinematics::Model<double>& model) : model_(model), feet_(model), data_(model) {}
  /// [side][0 heel, 1 ball, 2 toe tip] for coordinates q (model.numCoordinates()) and group scales (nullptr:
  /// unscaled).
  detail::FootPoints operator()(const double* q, const double* group_scales = nullptr) {
    kinematics::forwardKinematics(model_, data_, q, group_scales);
    return feet_.points(data_);
  }

 private:
  const kinematics::Model<double>& model_;
  detail::FootGeometry feet_;
  kinematics::Data<double> data_;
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

/// Generates a walk of `duration` s sampled at `fps` along `path` for the model scaled by `group_scales`
/// (3 x model.numScaleGroups(), nullptr for unscaled) of a subject of `stature` m. The pattern's amplitude, a hip
/// abduction offset and a hip flexion asymmetry are solved (Newton, then Broyden updates) so that the steady-state
/// stride length, step width and the two step lengths (equal, or as asymmetric_steps asks) match the parameters;
/// each swing foot is brought down onto the floor at its planned strike, kContactPhase after Zeni's (more knee
/// flexion of the stance leg in late single support, and a constant pelvic list for a leg-length difference); each
/// stance lasts the requested stance fraction from its contact, and the cycle's phase is warped so that the
/// requested toe off falls on the cycle's (Zeni's) toe off; swing clearance below config.min_toe_clearance is
/// raised by swing-phase hip abduction (circumduction). Two corrections keep planted feet planted: a constant
/// heading of the stance foot (hip rotation) and the closure of the loop between the feet in double support
/// (trailing leg); the toes extend over the ball in late stance; the pelvis translation follows from the planted
/// contact points. The walk is in steady state from t = 0 (the pelvis at path.start then), heading along the path.
/// Throws mmc::Error for impossible parameters, and, naming the gait knobs, when the solved walk's steps or width
/// miss the request by more than kMaxStepError.
inline Walk generateWalk(const kinematics::Model<double>& model, const double* group_scales, double stature,
                         const GaitConfig& config, const WalkPath& path, double duration, double fps,
                         const GaitCycle& cycle = measuredGaitCycle()) {
  const std::string where = "generateWalk";
  check(duration > 0.0 && fps > 0.0, where, "expected a positive duration and fps, got ", duration, " s, ", fps, " fps");
  const GaitParameters parameters = resolveGaitParameters(config, stature);
  const detail::FootGeometry feet(model);
  const double T = parameters.cycleTime();
  const double sev = std::clamp(config.severity, 0.0, 1.0);
  double asymmetry_ratio = 1.0;  // affected step / other step
  if (config.impairment == Impairment::AsymmetricSteps) asymmetry_ratio = 1.0 - config.step_asymmetry * sev;
  const double target_difference =  // right step - left step
      parameters.stride_length * (asymmetry_ratio - 1.0) / (asymmetry_ratio + 1.0) *
      (config.affected_side == Side::Right ? 1.0 : -1.0);

  GaitSolveReport report;
  detail::PatternKnobs knobs;
  knobs.amplitude = parameters.stride_length / (cycle.speed * cycle.period) * 1.70 / stature;
  struct Measured {
    detail::StepSummary steps;
    std::array<double, 2> clearance;
  };
  // The corrections of the pattern that keep planted feet planted: the stance heading (hip rotation), then the
  // double-support loop closure (trailing leg), which starts just after the contralateral heel strike of the walk
  // without it (it cannot move that strike: it acts only after it, and fades out long before that foot lands again).
  auto withYawCorrection = [&](detail::PatternKnobs k) {
    k.hip_rotation_correction = detail::stanceYawCorrection(model, feet, group_scales, cycle, parameters, config, k);
    k.toe_extension = detail::stanceToeExtension(model, feet, group_scales, cycle, parameters, config, k);
    const detail::GaitPattern pattern(model, cycle, parameters, config, k);
    detail::Walker walker(model, feet, group_scales, pattern, config.double_support_blend);
    walker.simulate(2.3 * T);
    ++report.walk_simulations;
    std::array<double, 2> strike = {-1.0, -1.0};
    for (const Footfall& f : detail::footfallsOf(walker)) {
      if (f.heel_strike_time < 1.0 * T) continue;
      const int trailing = 1 - static_cast<int>(f.side);
      strike[trailing] = detail::fractional(f.heel_strike_time / T - (trailing == 1 ? 0.5 : 0.0)) + 1.0 / 256.0;
    }
    detail::doubleSupportCorrection(model, feet, group_scales, cycle, parameters, config, strike, k);
    return k;
  };
  // `recompute_correction` false keeps the knobs' corrections (finite differences: they change little).
  auto measure = [&](const detail::PatternKnobs& knobs_in, bool clearance, bool recompute_correction = true) {
    const detail::PatternKnobs k = recompute_correction ? withYawCorrection(knobs_in) : knobs_in;
    const detail::GaitPattern pattern(model, cycle, parameters, config, k);
    detail::Walker walker(model, feet, group_scales, pattern, config.double_support_blend);
    walker.simulate(3.3 * T);
    ++report.walk_simulations;
    Measured m;
    const std::vector<Footfall> footfalls = detail::footfallsOf(walker);
    m.steps = detail::summarizeSteps(footfalls, 1.0 * T);
    m.clearance = clearance ? detail::swingClearance(walker, 1.0 * T) : std::array<double, 2>{0.0, 0.0};
    return m;
  };
  // Vertical closure, from forward kinematics alone (the pelvis cancels): gap[side] is the lowest height of that
  // side's swing foot (its lowest contact point) above the stance foot's lowest contact point over the 0.05 cycles
  // up to kContactPhase after its nominal heel strike, where the walker puts it down (the stance foot rolling onto
  // its toe tip can lift the pelvis just before: the swing foot would then touch early and rise again). Both gaps are brought to 0 by more knee flexion of the stance leg
  // towards the end of single support (`landing`, lowering the pelvis: small steps hover; landingProfile()) and a
  // constant pelvic obliquity (list towards the short leg, as people compensate, evening out a leg-length
  // difference). Landing at the planned phase keeps the stance fraction, the knee angle at contact and the
  // heel-strike time as the cycle has them (see kContactPhase), and the step lengths smooth in the knobs.
  kinematics::Data<double> closure_data(model);
  Eigen::VectorXd closure_q(model.numCoordinates());
  // Height (m) of `side`'s swing foot above the stance foot at `phase` cycles after its nominal heel strike.
  auto swingHeight = [&](const detail::GaitPattern& pattern, int side, double phase) {
    pattern.coordinates((phase + (side == 1 ? 0.5 : 0.0)) * T, closure_q.data(), false);
    kinematics::forwardKinematics(model, closure_data, closure_q.data(), group_scales);
    const detail::FootPoints c = feet.points(closure_data);
    return c[side][detail::lowestPoint(c[side])].z() - c[1 - side][detail::lowestPoint(c[1 - side])].z();
  };
  auto landingGap = [&](const detail::PatternKnobs& k) {
    const detail::GaitPattern pattern(model, cycle, parameters, config, k);
    Eigen::Vector2d gap;
    for (int side = 0; side < 2; ++side) {
      gap[side] = std::numeric_limits<double>::infinity();
      for (int i = 0; i <= 20; ++i)
        gap[side] = std::min(gap[side], swingHeight(pattern, side, detail::kContactPhase - 0.0025 * i));
    }
    return gap;
  };
  constexpr double kMaxLanding = 0.5, kMaxObliquity = 0.09;  // rad (29 deg of knee flexion; 5 deg of list)
  auto closeVertically = [&](detail::PatternKnobs k) {
    auto gapWith = [&](double landing, double obliquity) {
      k.landing = {landing, landing};
      k.obliquity = obliquity;
      return landingGap(k);
    };
    double landing = std::clamp(k.landing[0], 0.0, kMaxLanding), obliquity = std::clamp(k.obliquity, -kMaxObliquity, kMaxObliquity);
    Eigen::Vector2d gap = gapWith(landing, obliquity);
    for (int iteration = 0; iteration < 10 && gap.cwiseAbs().maxCoeff() > 2e-5; ++iteration) {
      constexpr double kLandingStep = 0.004, kObliquityStep = 0.002;
      Eigen::Matrix2d J;
      J.col(0) = (gapWith(landing + kLandingStep, obliquity) - gap) / kLandingStep;
      J.col(1) = (gapWith(landing, obliquity + kObliquityStep) - gap) / kObliquityStep;
      Eigen::Vector2d step = J.fullPivLu().solve(-gap);
      if (!step.allFinite()) break;
      if (landing + step[0] < 0.0) {
        // Both feet land in time without it: no landing, and the obliquity evens out the two sides alone.
        const double slope = J(0, 1) - J(1, 1);
        step = Eigen::Vector2d(-landing, std::abs(slope) > 1e-9 ? -(gap[0] - gap[1] - (J(0, 0) - J(1, 0)) * landing) / slope : 0.0);
      }
      step[0] = std::clamp(step[0], -0.1, 0.1);
      step[1] = std::clamp(step[1], -0.03, 0.03);
      const double next_landing = std::clamp(landing + step[0], 0.0, kMaxLanding);
      const double next_obliquity = std::clamp(obliquity + step[1], -kMaxObliquity, kMaxObliquity);
      if (next_landing == landing && next_obliquity == obliquity) break;
      landing = next_landing;
      obliquity = next_obliquity;
      gap = gapWith(landing, obliquity);
    }
    k.landing = {landing, landing};
    k.obliquity = obliquity;
    report.landing_gap = gap.cwiseAbs().maxCoeff();
    report.landing_converged = report.landing_gap <= 2e-5;
    return k;
  };

  // The knobs with their corrections and vertical closure, which depend on each other (the landing changes the
  // trailing leg in double support; the corrections change the feet's heights at the strike): closed, corrected,
  // closed again and corrected again, so that the corrections fit the landing the walk has. (Closing once more
  // after the last correction lands the swing foot exactly at its planned strike, but the double-support
  // correction, fitted to the strike before that closure, then pushes the trailing toe tip 2 cm into the floor.)
  auto prepare = [&](const detail::PatternKnobs& k) {
    return withYawCorrection(closeVertically(withYawCorrection(closeVertically(k))));
  };

  auto residual = [&](const Measured& m) {
    return Eigen::Vector3d(m.steps.stride - parameters.stride_length, m.steps.width - parameters.step_width,
                           (m.steps.step[0] - m.steps.step[1]) - target_difference);
  };
  // The step lengths are always solved for: a subject's small left/right differences in segment lengths would
  // otherwise make a healthy walk's steps differ by a few per cent. Every evaluation prepares the knobs afresh (the
  // corrections and the vertical closure depend on the amplitude: with them frozen, the finite-difference Jacobian
  // can have the wrong sign). Newton steps with a forward-difference Jacobian, then Broyden updates of it (Broyden
  // 1965, the "good" update), limited in size and halved while they make the residual worse; a step that fails
  // falls back to a fresh Jacobian, then a wider central-difference one, then decoupled steps (levels below).
  // Converged when every residual is below kSolveTolerance; otherwise the walk is refused after the final check
  // below when it misses by more than kMaxStepError.
  constexpr double kSolveTolerance = 2e-4;  // m
  auto solve = [&]() {
    auto apply = [](detail::PatternKnobs k, const Eigen::Vector3d& dx) {
      k.amplitude = std::clamp(k.amplitude + dx[0], 0.25, 2.0);
      k.abduction = std::clamp(k.abduction + dx[1], -0.3, 0.3);
      k.flexion_asymmetry = std::clamp(k.flexion_asymmetry + dx[2], -0.5, 0.5);
      return k;
    };
    auto evaluate = [&](const detail::PatternKnobs& k) {
      const Measured m = measure(prepare(k), false, false);
      check(m.steps.count > 0, where, "the generated walk has no strides (the gait pattern does not progress)");
      return residual(m);
    };
    Eigen::Vector3d r = evaluate(knobs);
    Eigen::Matrix3d J;
    // 0: a Broyden-updated Jacobian; 1: a fresh forward-difference one; 2: central differences over 3x the steps
    // (the residual is only piecewise smooth: a contact that switches between heel and ball moves the steps by a
    // little step); 3: each knob alone on its own residual (the three are nearly decoupled). A level that fails
    // hands over to the next; when the last fails the solve stops.
    int level = 1;
    ++report.step_rounds;
    auto jacobian = [&](double scale, bool central) {
      const double steps[3] = {0.01 * scale, 0.005 * scale, 0.005 * scale};
      for (int j = 0; j < 3; ++j) {
        Eigen::Vector3d dx = Eigen::Vector3d::Zero();
        dx[j] = steps[j];
        J.col(j) = central ? Eigen::Vector3d((evaluate(apply(knobs, dx)) - evaluate(apply(knobs, -dx))) / (2.0 * steps[j]))
                           : Eigen::Vector3d((evaluate(apply(knobs, dx)) - r) / steps[j]);
      }
    };
    for (int iteration = 0; iteration < 30 && r.cwiseAbs().maxCoeff() >= kSolveTolerance; ++iteration) {
      ++report.step_iterations;
      if (level == 1) jacobian(1.0, false);
      if (level == 2) jacobian(3.0, true);
      Eigen::Vector3d dx = level < 3 ? Eigen::Vector3d(J.colPivHouseholderQr().solve(-r))
                                     : Eigen::Vector3d(-r.cwiseQuotient(J.diagonal()));
      if (!dx.allFinite()) {
        if (++level > 3) break;
        continue;
      }
      // At most 0.15 of amplitude and 0.05 rad of abduction and flexion asymmetry per step.
      dx /= std::max({std::abs(dx[0]) / 0.15, std::abs(dx[1]) / 0.05, std::abs(dx[2]) / 0.05, 1.0});
      bool improved = false;
      Eigen::Vector3d r_next;
      for (int halving = 0; halving < 5 && !improved; ++halving) {
        r_next = evaluate(apply(knobs, dx));
        if (r_next.norm() < r.norm()) {
          improved = true;
        } else {
          dx *= 0.5;
        }
      }
      if (!improved) {
        if (++level > 3) break;
        continue;
      }
      J += (r_next - r - J * dx) * dx.transpose() / dx.squaredNorm();
      knobs = apply(knobs, dx);
      r = r_next;
      level = 0;
    }
    report.step_residual = r.cwiseAbs().maxCoeff();
    report.step_converged = report.step_residual < kSolveTolerance;
  };
  solve();
  // Clearance: add circumduction on a side whose swing foot comes closer to the floor than asked (aiming 0.5 mm
  // above, as the re-solve of the steps takes a little of it back), then re-solve.
  for (int round = 0; round < 8; ++round) {
    const detail::PatternKnobs closed = prepare(knobs);
    const Measured m = measure(closed, true, false);
    bool changed = false;
    for (int side = 0; side < 2; ++side) {
      if (m.clearance[side] >= config.min_toe_clearance - 1e-4) continue;
      // Clearance grows monotonically with circumduction: bracket in steps of 0.1 rad, then bisect.
      auto clearanceWith = [&](double c) {
        detail::PatternKnobs k = closed;
        k.circumduction[side] = c;
        return measure(closeVertically(k), true, false).clearance[side] - config.min_toe_clearance - 5e-4;
      };
      double lo = knobs.circumduction[side], hi = lo;
      while (hi < 0.6) {
        hi = std::min(0.6, hi + 0.1);
        if (clearanceWith(hi) >= 0.0) break;
        lo = hi;
      }
      for (int iteration = 0; iteration < 5; ++iteration) {
        const double mid = 0.5 * (lo + hi);
        (clearanceWith(mid) >= 0.0 ? hi : lo) = mid;
      }
      knobs.circumduction[side] = hi;
      changed = true;
    }
    if (!changed) break;
    ++report.clearance_rounds;
    solve();
  }

  // The walk itself: simulated from a cycle and a half before t = 0 (steady state from the start).
  knobs = prepare(knobs);
  const detail::GaitPattern pattern(model, cycle, parameters, config, knobs);
  detail::Walker walker(model, feet, group_scales, pattern, config.double_support_blend);
  // The walk's t = 0 is two cycles and the start phase after the first nominal right heel strike (steady state).
  const double warm_up = (2.0 + detail::fractional(config.start_phase)) * T;
  walker.simulate(warm_up + duration + 0.5 * T);
  std::vector<Footfall> local = detail::footfallsOf(walker);
  const detail::StepSummary steps = detail::summarizeSteps(local, warm_up * 0.5);
  // A walk that missed its steps is an error, not a session: name the knobs so that the caller can say which.
  {
    const double step_right = 0.5 * (parameters.stride_length + target_difference);
    const double step_left = 0.5 * (parameters.stride_length - target_difference);
    const double miss = std::max({std::abs(steps.step[0] - step_right), std::abs(steps.step[1] - step_left),
                                  std::abs(steps.width - parameters.step_width)});
    if (!(steps.count > 0 && miss <= kMaxStepError)) {
      auto number = [](double x) {
        std::ostringstream out;
        out << x;  // 6 significant digits
        return out.str();
      };
      throw Error(where, str("the gait solve did not converge for [gait] speed = ", number(config.speed),
                             ", cadence = ", number(config.cadence), ", stride_length = ", number(config.stride_length),
                             ", step_width = ", number(config.step_width), ", stance_fraction = ",
                             number(config.stance_fraction), ", impairment = ", toString(config.impairment),
                             ", affected_side = ", toString(config.affected_side), ", severity = ",
                             number(config.severity), " (subject stature ", number(stature), " m): steps ",
                             number(steps.step[0]), " / ", number(steps.step[1]), " m (right / left) and width ",
                             number(steps.width), " m for ", number(step_right), " / ", number(step_left), " and ",
                             number(parameters.step_width), " m asked (step solve: ", report.step_iterations,
                             " iterations, residual ", number(report.step_residual), " m)"));
    }
  }
  const std::array<double, 2> clearance = detail::swingClearance(walker, warm_up * 0.5);

  // Local -> world: turn the progression direction onto the path and put the pelvis at path.start at t = 0.
  const double heading = path.heading();
  const double local_direction = std::atan2(steps.direction.y(), steps.direction.x());
  const Eigen::Matrix3d world_from_local =
      Eigen::AngleAxisd(heading - local_direction, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d p0 = walker.pelvisTranslation(warm_up);
  const Eigen::Vector3d start(path.start.x(), path.start.y(), 0.0);
  auto toWorld = [&](const Eigen::Vector3d& p_local) {
    const Eigen::Vector3d d = p_local - Eigen::Vector3d(p0.x(), p0.y(), 0.0);
    return Eigen::Vector3d(world_from_local * d + start);
  };
  // The model's ground frame is OpenSim's (Y up): world (x, y, z) = (tx, -tz, ty); heading about world Z is a
  // rotation about OpenSim Y.
  const Eigen::Matrix3d heading_yup =
      Eigen::AngleAxisd(heading - local_direction, Eigen::Vector3d::UnitY()).toRotationMatrix();

  std::vector<std::string> names;
  for (int c = 0; c < model.numCoordinates(); ++c) names.push_back(model.coordinate(c).name);
  const int frames = static_cast<int>(std::llround(duration * fps));
  Walk walk;
  walk.motion = Motion(frames, names, fps);
  const int tx = model.findCoordinate("pelvis_tx"), ty = model.findCoordinate("pelvis_ty"),
            tz = model.findCoordinate("pelvis_tz"), tilt = model.findCoordinate("pelvis_tilt"),
            list = model.findCoordinate("pelvis_list"), rotation = model.findCoordinate("pelvis_rotation");
  check(tx >= 0 && ty >= 0 && tz >= 0 && tilt >= 0 && list >= 0 && rotation >= 0, where,
        "the model lacks the pelvis coordinates (pelvis_tx, _ty, _tz, _tilt, _list, _rotation)");
  for (int f = 0; f < frames; ++f) {
    const double t = warm_up + f / fps;
    double* q = &walk.motion.at(f, 0);
    pattern.coordinates(t, q, true);
    const Eigen::Vector3d p_world = toWorld(walker.pelvisTranslation(t));
    q[tx] = p_world.x();
    q[ty] = p_world.z();
    q[tz] = -p_world.y();
    const Eigen::Vector3d angles =
        detail::pelvisAnglesYUp(heading_yup * detail::pelvisRotationYUp(q[tilt], q[list], q[rotation]));
    q[tilt] = angles[0];
    q[list] = angles[1];
    q[rotation] = angles[2];
  }
  for (const Footfall& f : local) {
    if (f.heel_strike_time < warm_up || f.heel_strike_time > warm_up + duration) continue;
    Footfall w = f;
    w.heel_strike_time -= warm_up;
    w.toe_off_time -= warm_up;
    w.heel = toWorld(Eigen::Vector3d(f.heel.x(), f.heel.y(), 0.0)).head<2>();
    w.toe = toWorld(Eigen::Vector3d(f.toe.x(), f.toe.y(), 0.0)).head<2>();
    walk.footfalls.push_back(w);
  }
  walk.requested = parameters;
  walk.achieved = parameters;
  walk.achieved.stride_length = steps.stride;
  walk.achieved.step_width = steps.width;
  walk.achieved.speed = steps.stride / T;
  walk.step_length_right = steps.step[0];
  walk.step_length_left = steps.step[1];
  walk.min_toe_clearance[0] = clearance[0];
  walk.min_toe_clearance[1] = clearance[1];
  walk.heading = heading;
  walk.amplitude_scale = knobs.amplitude;
  walk.abduction_offset = knobs.abduction;
  walk.flexion_asymmetry = knobs.flexion_asymmetry;
  walk.circumduction[0] = knobs.circumduction[0];
  walk.circumduction[1] = knobs.circumduction[1];
  walk.landing[0] = knobs.landing[0];
  walk.landing[1] = knobs.landing[1];
  walk.obliquity = knobs.obliquity;
  walk.solve = report;
  for (int side = 0; side < 2; ++side)
    for (const auto& stance : walker.stances(static_cast<Side>(side)))
      if (stance.forced && stance.heel_strike >= warm_up && stance.heel_strike <= warm_up + duration) ++walk.forced_heel_strikes;
  return walk;
}

}  // namespace mmc::synth
