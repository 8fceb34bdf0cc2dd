// Synthetic walking: generateWalk() solves the knobs of a gait pattern so that a walk reaches its requested steps
// and width, lands its swing feet on the floor at the planned strikes and clears the floor in swing, then samples it
// on a straight path in the room with the footfalls a pressure walkway (GaitRite) would record. Its parts, one job
// each: gait_config.hpp (what is asked), gait_pattern.hpp (the joint angles over time), foot_contact.hpp (the feet's
// contact points and the corrections that keep a planted foot planted), walker.hpp (the pelvis from the planted
// feet, the events, the steps measured); GaitSolveReport says how the solves went.
//
// Frames: the walk is built in a local frame (X forward, Y left, Z up, floor at z = 0) and then turned and moved
// onto a straight path in the room (world frame Z up). Units: metres, radians, seconds.
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/core/footfall.hpp>
#include <mmc/core/types.hpp>
#include <mmc/kinematics.hpp>
#include <mmc/synth/foot_contact.hpp>
#include <mmc/synth/gait_config.hpp>
#include <mmc/synth/gait_cycle.hpp>
#include <mmc/synth/gait_cycle_data.hpp>
#include <mmc/synth/gait_pattern.hpp>
#include <mmc/synth/walker.hpp>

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

namespace detail {

/// The solves of generateWalk(), one job each, on one walk request (model, scales, config, cycle, parameters):
/// corrected() adds the corrections that keep planted feet planted, closeVertically() lands each swing foot at its
/// planned strike, solveSteps() finds the amplitude, abduction and flexion asymmetry that give the requested stride,
/// width and step difference, raiseClearance() adds circumduction where a swing foot comes too close to the floor.
/// Each records in `report` how far it got.
class WalkSolver {
 public:
  struct Measured {
    StepSummary steps;
    std::array<double, 2> clearance;
  };
  static constexpr double kMaxLanding = 0.5, kMaxObliquity = 0.09;  ///< rad (29 deg of knee flexion; 5 deg of list)
  static constexpr double kSolveTolerance = 2e-4;                   ///< m, of every step residual

  WalkSolver(const kinematics::Model<double>& model, const double* group_scales, double stature,
             const GaitConfig& config, const GaitCycle& cycle)
      : model(model), group_scales(group_scales), config(config), cycle(cycle),
        parameters(resolveGaitParameters(config, stature)), feet(model), T(parameters.cycleTime()),
        closure_data(model), closure_q(model.numCoordinates()) {
    const double sev = std::clamp(config.severity, 0.0, 1.0);
    double asymmetry_ratio = 1.0;  // affected step / other step
    if (config.impairment == Impairment::AsymmetricSteps) asymmetry_ratio = 1.0 - config.step_asymmetry * sev;
    target_difference = parameters.stride_length * (asymmetry_ratio - 1.0) / (asymmetry_ratio + 1.0) *
                        (config.affected_side == Side::Right ? 1.0 : -1.0);
    initial.amplitude = parameters.stride_length / (cycle.speed * cycle.period) * 1.70 / stature;
  }

  const kinematics::Model<double>& model;
  const double* group_scales;
  const GaitConfig& config;
  const GaitCycle& cycle;
  const GaitParameters parameters;
  const FootGeometry feet;
  const double T;                   ///< s, cycle time
  double target_difference = 0.0;   ///< m, right step - left step asked
  PatternKnobs initial;             ///< the knobs the solve starts from (amplitude from the stride length)
  GaitSolveReport report;
  const std::string where = "generateWalk";

  // The corrections of the pattern that keep planted feet planted: the stance heading (hip rotation), then the
  // double-support loop closure (trailing leg), which starts just after the contralateral heel strike of the walk
  // without it (it cannot move that strike: it acts only after it, and fades out long before that foot lands again).
  PatternKnobs corrected(PatternKnobs k) {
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
  }
  // `recompute_correction` false keeps the knobs' corrections (finite differences: they change little).
  Measured measure(const PatternKnobs& knobs_in, bool clearance, bool recompute_correction = true) {
    const detail::PatternKnobs k = recompute_correction ? corrected(knobs_in) : knobs_in;
    const detail::GaitPattern pattern(model, cycle, parameters, config, k);
    detail::Walker walker(model, feet, group_scales, pattern, config.double_support_blend);
    walker.simulate(3.3 * T);
    ++report.walk_simulations;
    Measured m;
    const std::vector<Footfall> footfalls = detail::footfallsOf(walker);
    m.steps = detail::summarizeSteps(footfalls, 1.0 * T);
    m.clearance = clearance ? detail::swingClearance(walker, 1.0 * T) : std::array<double, 2>{0.0, 0.0};
    return m;
  }
  // Vertical closure, from forward kinematics alone (the pelvis cancels): gap[side] is the lowest height of that
  // side's swing foot (its lowest contact point) above the stance foot's lowest contact point over the 0.05 cycles
  // up to kContactPhase after its nominal heel strike, where the walker puts it down (the stance foot rolling onto
  // its toe tip can lift the pelvis just before: the swing foot would then touch early and rise again). Both gaps are brought to 0 by more knee flexion of the stance leg
  // towards the end of single support (`landing`, lowering the pelvis: small steps hover; landingProfile()) and a
  // constant pelvic obliquity (list towards the short leg, as people compensate, evening out a leg-length
  // difference). Landing at the planned phase keeps the stance fraction, the knee angle at contact and the
  // heel-strike time as the cycle has them (see kContactPhase), and the step lengths smooth in the knobs.
  // Height (m) of `side`'s swing foot above the stance foot at `phase` cycles after its nominal heel strike.
  double swingHeight(const GaitPattern& pattern, int side, double phase) {
    pattern.coordinates((phase + (side == 1 ? 0.5 : 0.0)) * T, closure_q.data(), false);
    kinematics::forwardKinematics(model, closure_data, closure_q.data(), group_scales);
    const detail::FootPoints c = feet.points(closure_data);
    return c[side][detail::lowestPoint(c[side])].z() - c[1 - side][detail::lowestPoint(c[1 - side])].z();
  }
  Eigen::Vector2d landingGap(const PatternKnobs& k) {
    const detail::GaitPattern pattern(model, cycle, parameters, config, k);
    Eigen::Vector2d gap;
    for (int side = 0; side < 2; ++side) {
      gap[side] = std::numeric_limits<double>::infinity();
      for (int i = 0; i <= 20; ++i)
        gap[side] = std::min(gap[side], swingHeight(pattern, side, detail::kContactPhase - 0.0025 * i));
    }
    return gap;
  }
  PatternKnobs closeVertically(PatternKnobs k) {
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
  }

  // The knobs with their corrections and vertical closure, which depend on each other (the landing changes the
  // trailing leg in double support; the corrections change the feet's heights at the strike): closed, corrected,
  // closed again and corrected again, so that the corrections fit the landing the walk has. (Closing once more
  // after the last correction lands the swing foot exactly at its planned strike, but the double-support
  // correction, fitted to the strike before that closure, then pushes the trailing toe tip 2 cm into the floor.)
  PatternKnobs prepare(const PatternKnobs& k) {
    return corrected(closeVertically(corrected(closeVertically(k))));
  }

  Eigen::Vector3d residual(const Measured& m) const {
    return Eigen::Vector3d(m.steps.stride - parameters.stride_length, m.steps.width - parameters.step_width,
                           (m.steps.step[0] - m.steps.step[1]) - target_difference);
  }
  // The step lengths are always solved for: a subject's small left/right differences in segment lengths would
  // otherwise make a healthy walk's steps differ by a few per cent. Every evaluation prepares the knobs afresh (the
  // corrections and the vertical closure depend on the amplitude: with them frozen, the finite-difference Jacobian
  // can have the wrong sign). Newton steps with a forward-difference Jacobian, then Broyden updates of it (Broyden
  // 1965, the "good" update), limited in size and halved while they make the residual worse; a step that fails
  // falls back to a fresh Jacobian, then a wider central-difference one, then decoupled steps (levels below).
  // Converged when every residual is below kSolveTolerance; otherwise the walk is refused after the final check
  // below when it misses by more than kMaxStepError.
  void solveSteps(PatternKnobs& knobs) {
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
  }
  // Clearance: add circumduction on a side whose swing foot comes closer to the floor than asked (aiming 0.5 mm
  // above, as the re-solve of the steps takes a little of it back), then re-solve.
  void raiseClearance(PatternKnobs& knobs) {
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
      solveSteps(knobs);
    }
  }

 private:
  kinematics::Data<double> closure_data;
  Eigen::VectorXd closure_q;
};

}  // namespace detail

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
  const double T = parameters.cycleTime();
  detail::WalkSolver solver(model, group_scales, stature, config, cycle);
  detail::PatternKnobs knobs = solver.initial;
  solver.solveSteps(knobs);
  solver.raiseClearance(knobs);
  GaitSolveReport& report = solver.report;
  const detail::FootGeometry& feet = solver.feet;
  const double target_difference = solver.target_difference;

  // The walk itself: simulated from a cycle and a half before t = 0 (steady state from the start).
  knobs = solver.prepare(knobs);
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
