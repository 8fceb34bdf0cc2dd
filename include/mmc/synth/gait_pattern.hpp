// The joint angles of a synthetic walk as functions of time: the normative gait cycle scaled to the walk's
// parameters, its phase warped so that toe off falls where asked, the impairments, and the knobs the generator
// solves for (amplitude, abduction, flexion asymmetry, circumduction, landing, obliquity) with the corrections
// that keep planted feet planted (foot_contact.hpp computes them). Local frame: X forward, Y left, Z up.
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/core/types.hpp>
#include <mmc/kinematics.hpp>
#include <mmc/synth/gait_config.hpp>
#include <mmc/synth/gait_cycle.hpp>
#include <mmc/synth/gait_cycle_data.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace mmc::synth {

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

}  // namespace detail

}  // namespace mmc::synth
