// Figures of a synthetic walk against what a gait lab expects of one, shared by the gait tests
// (tests/synth/test_gait.cpp) and the seed-sweep table (benchmarks/bench_gait.cpp): the achieved stance fraction,
// Zeni et al. events on the subject's true MOVI heel and toe markers against the walkway's contacts, the knee at
// initial contact, the lowest marker and contact point, and the steps against the request.
#pragma once

#include <mmc/core/types.hpp>
#include <mmc/kinematics.hpp>
#include <mmc/metrics/gait.hpp>
#include <mmc/synth/gait.hpp>
#include <mmc/synth/subject.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace mmc::test {

/// What measureWalk() found. Times in s, lengths in m, angles in rad; errors are walk - request or Zeni - walkway.
struct WalkFigures {
  std::vector<double> stance_fraction_error;  ///< per complete footfall: (toe off - heel strike) / cycle - requested
  std::vector<double> heel_strike_error;      ///< per walkway heel strike inside the window: nearest Zeni strike
  std::vector<double> toe_off_error;          ///< per walkway toe off inside the window: nearest Zeni toe off
  int missed_heel_strikes = 0;                ///< walkway heel strikes with no Zeni strike within 0.25 s
  int missed_toe_offs = 0;
  std::vector<double> knee_at_contact;        ///< knee angle (flexion +) at each walkway heel strike in the walk
  double lowest_marker = std::numeric_limits<double>::infinity();  ///< lowest true marker z over the walk
  std::string lowest_marker_name;
  double lowest_contact = std::numeric_limits<double>::infinity();  ///< lowest heel / ball / toe-tip point z
  /// Over the stance frames, the largest height of the stance foot's lowest contact point (0: it stands on the
  /// floor throughout its stance).
  double stance_foot_lift = 0.0;
  double stance_foot_lift_at = 0.0;  ///< where in its stance (0 heel strike, 1 toe off) that foot was highest
  /// Largest |achieved - requested| over the walkway's steps, of the step length and the step width.
  double step_error = 0.0;
  int steps = 0;  ///< steps of the walkway (footfall after one of the other foot)
};

/// Linear interpolation of a coordinate of `motion` at time t (s), clamped to the motion.
inline double coordinateAt(const Motion& motion, int coordinate, double t) {
  const double x = std::clamp(t * motion.fps, 0.0, motion.frames - 1.0);
  const int f = std::min(static_cast<int>(std::floor(x)), motion.frames - 2);
  const double u = x - f;
  return (1.0 - u) * motion.at(f, coordinate) + u * motion.at(f + 1, coordinate);
}

/// The nearest of `times` to t, NaN when none is within `window`.
inline double nearest(const std::vector<double>& times, double t, double window) {
  double best = std::numeric_limits<double>::quiet_NaN();
  for (double s : times)
    if (std::abs(s - t) <= window && !(std::abs(best - t) <= std::abs(s - t))) best = s;
  return best;
}

/// Figures of `walk` for `subject` on `model` (the skeleton with the MOVI-87 markers; the subject drawn for it).
/// Events are compared where the Zeni windows (0.25 s peaks, 0.5 s direction) lie inside the walk: walkway events
/// at least `margin` s from either end. `config` is what the walk was generated from (its step asymmetry).
inline WalkFigures measureWalk(const synth::Walk& walk, const synth::GaitConfig& config,
                               const kinematics::Model<double>& model, const synth::SyntheticSubject& subject,
                               double margin = 0.3) {
  WalkFigures figures;
  {
    const double stride = walk.requested.stride_length;
    const double ratio = config.impairment == synth::Impairment::AsymmetricSteps
                             ? 1.0 - config.step_asymmetry * std::clamp(config.severity, 0.0, 1.0)
                             : 1.0;
    const double affected = stride * ratio / (1.0 + ratio), other = stride / (1.0 + ratio);
    const bool right = config.affected_side == synth::Side::Right;
    // Every step of the walkway (heel to the previous contralateral heel, along and across the heading).
    const Eigen::Vector2d forward(std::cos(walk.heading), std::sin(walk.heading)), across(-forward.y(), forward.x());
    for (std::size_t i = 1; i < walk.footfalls.size(); ++i) {
      const synth::Footfall &a = walk.footfalls[i - 1], &b = walk.footfalls[i];
      if (a.side == b.side) continue;
      const Eigen::Vector2d d = (b.heel - a.heel).head<2>();
      const double asked = (b.side == synth::Side::Right) == right ? affected : other;
      figures.step_error = std::max({figures.step_error, std::abs(d.dot(forward) - asked),
                                     std::abs(std::abs(d.dot(across)) - walk.requested.step_width)});
      ++figures.steps;
    }
  }
  const Motion& motion = walk.motion;
  const double duration = (motion.frames - 1) / motion.fps;
  const double T = walk.requested.cycleTime();
  const double* scales = subject.body.group_scales.data();

  // True markers and contact points per frame.
  std::vector<std::string> names;
  for (int m = 0; m < model.numMarkers(); ++m) names.push_back(model.marker(m).name);
  MarkerTrajectories markers(motion.frames, names, motion.fps);
  kinematics::Data<double> data(model);
  synth::FootContacts contacts(model);
  for (int f = 0; f < motion.frames; ++f) {
    const double* q = motion.row(f).data();
    kinematics::computeMarkers(model, data, q, scales, subject.body.marker_offsets.data());
    for (int m = 0; m < model.numMarkers(); ++m) {
      markers.point(f, m) = data.marker_positions.col(m);
      markers.pointConfidence(f, m) = 1.0;
      if (data.marker_positions(2, m) < figures.lowest_marker) {
        figures.lowest_marker = data.marker_positions(2, m);
        figures.lowest_marker_name = names[m];
      }
    }
    const auto c = contacts(q, scales);
    const double t = f / motion.fps;
    for (int side = 0; side < 2; ++side) {
      double lowest = std::numeric_limits<double>::infinity();
      for (const auto& p : c[side]) lowest = std::min(lowest, p.z());
      figures.lowest_contact = std::min(figures.lowest_contact, lowest);
      for (const synth::Footfall& footfall : walk.footfalls) {
        if (mmc::sideIndex(footfall.side) != side || t < footfall.heel_strike_time || t > footfall.toe_off_time)
          continue;
        if (lowest > figures.stance_foot_lift) {
          figures.stance_foot_lift = lowest;
          figures.stance_foot_lift_at =
              (t - footfall.heel_strike_time) / (footfall.toe_off_time - footfall.heel_strike_time);
        }
      }
    }
  }

  const metrics::GaitEvents events = metrics::detectGaitEvents(markers, metrics::GaitMarkerNames::movi87());
  const int knee[2] = {model.findCoordinate("knee_angle_r"), model.findCoordinate("knee_angle_l")};
  for (const synth::Footfall& f : walk.footfalls) {
    const metrics::SideEvents& zeni = events.side(f.side);
    if (f.heel_strike_time <= duration) {
      figures.knee_at_contact.push_back(coordinateAt(motion, knee[mmc::sideIndex(f.side)], f.heel_strike_time));
      if (std::isfinite(f.toe_off_time))
        figures.stance_fraction_error.push_back((f.toe_off_time - f.heel_strike_time) / T -
                                                walk.requested.stance_fraction);
    }
    if (f.heel_strike_time >= margin && f.heel_strike_time <= duration - margin) {
      const double s = nearest(zeni.heel_strikes, f.heel_strike_time, 0.25);
      if (std::isfinite(s))
        figures.heel_strike_error.push_back(s - f.heel_strike_time);
      else
        ++figures.missed_heel_strikes;
    }
    if (f.toe_off_time >= margin && f.toe_off_time <= duration - margin) {
      const double s = nearest(zeni.toe_offs, f.toe_off_time, 0.25);
      if (std::isfinite(s))
        figures.toe_off_error.push_back(s - f.toe_off_time);
      else
        ++figures.missed_toe_offs;
    }
  }
  return figures;
}

/// The largest absolute value of `values` (0 for none).
inline double maxAbs(const std::vector<double>& values) {
  double m = 0.0;
  for (double v : values) m = std::max(m, std::abs(v));
  return m;
}

}  // namespace mmc::test
