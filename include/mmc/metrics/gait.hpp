// Gait: heel-strike and toe-off events from marker kinematics, footfalls, spatial parameters as the seed defines
// them, comparison with a walkway (GaitRite-like) and gait cycles normalised to 0..100 %.
#pragma once

#include <mmc/core/footfall.hpp>
#include <mmc/core/types.hpp>
#include <mmc/metrics/common.hpp>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace mmc::metrics {

// Times are seconds from the first frame: frame f of a trajectory at rate fps is at t = f / fps. Positions are
// world metres (Z up); "on the floor" means the (x, y) of the world frame.

// Side and Footfall are mmc's (core/footfall.hpp), shared with synth and io; their names stay valid here.
using mmc::Footfall;
using mmc::otherSide;
using mmc::Side;
using mmc::toString;

/// The markers gait events are computed from. `pelvis` markers are averaged into the pelvis (sacrum) point.
struct GaitMarkerNames {
  std::string left_heel, right_heel, left_toe, right_toe;
  std::vector<std::string> pelvis;

  /// MOVI: heels, big-toe markers, and the midpoint of the PSIS markers (Zeni's sacrum).
  static GaitMarkerNames movi87() { return {"lhee", "rhee", "ltoe", "rtoe", {"lpsis", "rpsis"}}; }
  /// Halpe 26 and BODY_25B (same names): heels, big toes, and the midpoint of the hips.
  static GaitMarkerNames halpe26() { return {"LHeel", "RHeel", "LBigToe", "RBigToe", {"LHip", "RHip"}}; }
};

/// Options of detectGaitEvents() (times in s, speeds in m/s).
struct GaitEventOptions {
  /// The walking direction at frame t is the pelvis's floor displacement from t - w to t + w (w in s).
  double direction_half_window_s = 0.5;
  /// Below this pelvis speed (m/s) the direction, and so every event, is undefined (standing, turning on the spot).
  double min_speed_m_s = 0.1;
  /// An extremum must be the largest (smallest) within +- this (s); all samples in that window must be finite.
  double peak_half_window_s = 0.25;
  /// Refine each extremum's time by the parabola through it and its two neighbours (otherwise: the frame's time).
  bool subframe = true;
  /// Gaps (runs of non-finite samples) of up to this length (s) in the pelvis, heel and toe tracks are filled by
  /// linear interpolation before the event signals are formed, as gait labs fill marker gaps before detecting
  /// events; longer gaps, and gaps at the ends, stay NaN (no events near them). 0: no filling.
  double max_gap_s = 0.2;
  /// footfallsFromEvents() drops footfalls whose stance (heel strike to toe off) is shorter than this (s): walking
  /// stance lasts 0.4-1.2 s, so a shorter one is a spurious extremum (a keypoint swapped to another person for a
  /// few frames, say), not a footfall.
  double min_stance_s = 0.2;
};

/// Heel strikes and toe offs of one foot (s, ascending).
struct SideEvents {
  std::vector<double> heel_strikes;
  std::vector<double> toe_offs;
};

/// What detectGaitEvents() found: each foot's events and the signals they came from, for inspection.
struct GaitEvents {
  SideEvents left, right;
  /// Per frame, the walking direction (unit, floor plane; NaN where undefined).
  std::vector<Eigen::Vector2d> direction;
  /// Per frame, the signals whose extrema are the events (m, along `direction`; NaN where undefined).
  std::vector<double> left_heel_forward, right_heel_forward, left_toe_forward, right_toe_forward;

  const SideEvents& side(Side s) const { return s == Side::Left ? left : right; }
};

/// The walking direction per frame from a pelvis trajectory (world m): the unit floor-plane displacement of the
/// pelvis between frames t - w and t + w (clamped to the trajectory), w = half_window_s * fps frames. NaN where an
/// end is not finite or the mean speed over the window is below min_speed_m_s. Following the pelvis locally, the
/// direction is right for any heading and for walks that go out and back.
inline std::vector<Eigen::Vector2d> walkingDirections(const std::vector<Eigen::Vector3d>& pelvis, double fps,
                                                      double half_window_s, double min_speed_m_s) {
  check(fps > 0.0, "metrics::walkingDirections", "expected a positive frame rate, got ", fps);
  const int n = static_cast<int>(pelvis.size());
  const int w = std::max(1, static_cast<int>(std::lround(half_window_s * fps)));
  std::vector<Eigen::Vector2d> out(n, Eigen::Vector2d::Constant(kNaN));
  for (int t = 0; t < n; ++t) {
    const int a = std::max(0, t - w), b = std::min(n - 1, t + w);
    if (b <= a || !pelvis[a].allFinite() || !pelvis[b].allFinite()) continue;
    const Eigen::Vector2d d = (pelvis[b] - pelvis[a]).head<2>();
    const double speed = d.norm() * fps / static_cast<double>(b - a);
    if (speed >= min_speed_m_s && speed > 0.0) out[t] = d / d.norm();
  }
  return out;
}

namespace detail {

inline std::vector<Eigen::Vector3d> markerTrack(const MarkerTrajectories& markers, const std::string& name,
                                                const std::string& where) {
  const int m = findName(markers.marker_names, name);
  check(m >= 0, where, "no marker named '", name, "' in the trajectories");
  std::vector<Eigen::Vector3d> track(markers.frames);
  for (int f = 0; f < markers.frames; ++f) track[f] = markers.point(f, m);
  return track;
}

inline std::vector<Eigen::Vector3d> pelvisTrack(const MarkerTrajectories& markers, const GaitMarkerNames& names,
                                                const std::string& where) {
  check(!names.pelvis.empty(), where, "expected at least one pelvis marker name");
  std::vector<Eigen::Vector3d> pelvis(markers.frames, Eigen::Vector3d::Zero());
  for (const std::string& name : names.pelvis) {
    const auto track = markerTrack(markers, name, where);
    for (int f = 0; f < markers.frames; ++f) pelvis[f] += track[f] / static_cast<double>(names.pelvis.size());
  }
  return pelvis;
}

/// Fills runs of non-finite points of at most `max_frames` frames that have finite points on both sides, by linear
/// interpolation between those two points.
inline void fillGaps(std::vector<Eigen::Vector3d>& track, int max_frames) {
  const int n = static_cast<int>(track.size());
  int last_finite = -1;
  for (int t = 0; t < n; ++t) {
    if (!track[t].allFinite()) continue;
    const int gap = t - last_finite - 1;
    if (last_finite >= 0 && gap > 0 && gap <= max_frames) {
      for (int g = last_finite + 1; g < t; ++g) {
        const double a = static_cast<double>(g - last_finite) / static_cast<double>(t - last_finite);
        track[g] = (1.0 - a) * track[last_finite] + a * track[t];
      }
    }
    last_finite = t;
  }
}

/// (point - pelvis) . direction on the floor, per frame.
inline std::vector<double> forwardSignal(const std::vector<Eigen::Vector3d>& point,
                                         const std::vector<Eigen::Vector3d>& pelvis,
                                         const std::vector<Eigen::Vector2d>& direction) {
  std::vector<double> s(point.size(), kNaN);
  for (std::size_t t = 0; t < point.size(); ++t) {
    const double v = (point[t] - pelvis[t]).head<2>().dot(direction[t]);
    if (std::isfinite(v)) s[t] = v;
  }
  return s;
}

/// Times (s) of the maxima of sign * signal: samples that are the largest within +-w (the first of equal values),
/// with every sample of the window finite and both neighbours present, and sign * value > 0.
inline std::vector<double> extremumTimes(const std::vector<double>& signal, double sign, double fps, int w,
                                         bool subframe) {
  std::vector<double> times;
  const int n = static_cast<int>(signal.size());
  for (int t = 1; t + 1 < n; ++t) {
    const double v = sign * signal[t];
    if (!std::isfinite(v) || !(v > 0.0)) continue;
    bool is_peak = true;
    for (int s = std::max(0, t - w); s <= std::min(n - 1, t + w) && is_peak; ++s) {
      const double u = sign * signal[s];
      if (!std::isfinite(u) || (s < t && u >= v) || (s > t && u > v)) is_peak = false;
    }
    if (!is_peak) continue;
    double offset = 0.0;
    if (subframe) {
      const double a = sign * signal[t - 1], c = sign * signal[t + 1];
      const double curvature = a - 2.0 * v + c;
      if (curvature < 0.0) offset = std::clamp(0.5 * (a - c) / curvature, -0.5, 0.5);
    }
    times.push_back((t + offset) / fps);
  }
  return times;
}

/// Median (numpy's: mean of the middle two for an even count) of the finite heel x and y over frames with
/// t0 <= f / fps <= t1; NaN when there is none.
inline Eigen::Vector2d medianHeel(const std::vector<Eigen::Vector3d>& heel, double fps, double t0, double t1) {
  std::vector<double> x, y;
  const int first = std::max(0, static_cast<int>(std::ceil(t0 * fps - 1e-9)));
  const int last = std::min(static_cast<int>(heel.size()) - 1, static_cast<int>(std::floor(t1 * fps + 1e-9)));
  for (int f = first; f <= last; ++f) {
    if (!heel[f].head<2>().allFinite()) continue;
    x.push_back(heel[f].x());
    y.push_back(heel[f].y());
  }
  if (x.empty()) return Eigen::Vector2d::Constant(kNaN);
  return {quantile(x, 0.5), quantile(y, 0.5)};
}

/// Mean of the finite directions over frames in [t0, t1], normalised; NaN when there is none.
inline Eigen::Vector2d meanDirection(const std::vector<Eigen::Vector2d>& direction, double fps, double t0,
                                     double t1) {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  const int first = std::max(0, static_cast<int>(std::ceil(t0 * fps - 1e-9)));
  const int last = std::min(static_cast<int>(direction.size()) - 1, static_cast<int>(std::floor(t1 * fps + 1e-9)));
  for (int f = first; f <= last; ++f)
    if (direction[f].allFinite()) sum += direction[f];
  if (!(sum.norm() > 0.0)) return Eigen::Vector2d::Constant(kNaN);
  return sum / sum.norm();
}

}  // namespace detail

/// Heel strikes and toe offs by the coordinate-based method of Zeni, Richards and Higginson (Gait & Posture 27,
/// 2008, "Two simple methods for determining gait events during treadmill and overground walking using kinematic
/// data"): heel strike at the maxima of the heel's position relative to the pelvis (sacrum) along the walking
/// direction, toe off at the minima of the toe's. Zeni's axis is the lab's fixed anterior-posterior axis; here it is
/// the walking direction estimated from the pelvis (walkingDirections()), so any heading and out-and-back walks work.
/// Chosen over the foot-velocity algorithm because it uses positions, not velocities: no differentiation of noisy
/// markerless trajectories and no velocity thresholds to tune per subject, and it needs only the heel and toe
/// keypoints every keypoint set has. Being kinematic, its events can be a frame or so off force-plate events.
/// Extrema must also have the expected sign (heel ahead of the pelvis at heel strike, toe behind at toe off).
/// Gaps of up to options.max_gap_s are filled first; frames with a NaN marker after that give NaN signals and no
/// events near them.
inline GaitEvents detectGaitEvents(const MarkerTrajectories& markers, const GaitMarkerNames& names,
                                   const GaitEventOptions& options = {}) {
  const std::string where = "metrics::detectGaitEvents";
  check(markers.fps > 0.0, where, "the trajectories need a positive frame rate, got ", markers.fps);
  const int max_gap = static_cast<int>(std::floor(options.max_gap_s * markers.fps + 1e-9));
  auto pelvis = detail::pelvisTrack(markers, names, where);
  detail::fillGaps(pelvis, max_gap);
  GaitEvents events;
  events.direction =
      walkingDirections(pelvis, markers.fps, options.direction_half_window_s, options.min_speed_m_s);
  const auto signal = [&](const std::string& name) {
    auto track = detail::markerTrack(markers, name, where);
    detail::fillGaps(track, max_gap);
    return detail::forwardSignal(track, pelvis, events.direction);
  };
  events.left_heel_forward = signal(names.left_heel);
  events.right_heel_forward = signal(names.right_heel);
  events.left_toe_forward = signal(names.left_toe);
  events.right_toe_forward = signal(names.right_toe);
  const int w = std::max(1, static_cast<int>(std::lround(options.peak_half_window_s * markers.fps)));
  const double fps = markers.fps;
  events.left.heel_strikes = detail::extremumTimes(events.left_heel_forward, +1.0, fps, w, options.subframe);
  events.right.heel_strikes = detail::extremumTimes(events.right_heel_forward, +1.0, fps, w, options.subframe);
  events.left.toe_offs = detail::extremumTimes(events.left_toe_forward, -1.0, fps, w, options.subframe);
  events.right.toe_offs = detail::extremumTimes(events.right_toe_forward, -1.0, fps, w, options.subframe);
  return events;
}

/// Footfalls from events: each heel strike with the first toe off of the same foot after it and before that foot's
/// next heel strike (heel strikes without one are dropped). The heel position is the median heel (x, y) over the
/// stance frames, heel strike to toe off, as the seed takes it over the walkway's contact times
/// (datajoint/gaitrite_comparison.py); the direction is the mean walking direction over the stance. Footfalls with
/// a stance shorter than `min_stance_s` (s) are dropped (see GaitEventOptions::min_stance_s). Sorted by heel strike
/// time.
inline std::vector<Footfall> footfallsFromEvents(const MarkerTrajectories& markers, const GaitMarkerNames& names,
                                                 const GaitEvents& events, double min_stance_s = 0.2) {
  const std::string where = "metrics::footfallsFromEvents";
  std::vector<Footfall> footfalls;
  for (Side side : {Side::Left, Side::Right}) {
    const SideEvents& e = events.side(side);
    const auto heel = detail::markerTrack(markers, side == Side::Left ? names.left_heel : names.right_heel, where);
    for (std::size_t i = 0; i < e.heel_strikes.size(); ++i) {
      const double hs = e.heel_strikes[i];
      const double next_hs =
          i + 1 < e.heel_strikes.size() ? e.heel_strikes[i + 1] : std::numeric_limits<double>::infinity();
      const auto to = std::upper_bound(e.toe_offs.begin(), e.toe_offs.end(), hs);
      if (to == e.toe_offs.end() || !(*to < next_hs) || *to - hs < min_stance_s) continue;
      Footfall footfall;
      footfall.side = side;
      footfall.heel_strike_time = hs;
      footfall.toe_off_time = *to;
      footfall.heel = detail::medianHeel(heel, markers.fps, hs, *to);
      footfall.direction = detail::meanDirection(events.direction, markers.fps, hs, *to);
      if (footfall.heel.allFinite()) footfalls.push_back(footfall);
    }
  }
  std::sort(footfalls.begin(), footfalls.end(),
            [](const Footfall& a, const Footfall& b) { return a.heel_strike_time < b.heel_strike_time; });
  return footfalls;
}

/// detectGaitEvents() then footfallsFromEvents().
inline std::vector<Footfall> detectFootfalls(const MarkerTrajectories& markers, const GaitMarkerNames& names,
                                             const GaitEventOptions& options = {}) {
  return footfallsFromEvents(markers, names, detectGaitEvents(markers, names, options), options.min_stance_s);
}

/// The seed's procedure: the kinematic heel over another source's stance times (e.g. the walkway's). Each output
/// footfall keeps the side and times of `timing` and takes the median heel (x, y) of `markers` over that stance and
/// the walking direction from the pelvis (NaN entries where the trajectories have no finite sample then).
inline std::vector<Footfall> footfallsAtTimes(const MarkerTrajectories& markers, const GaitMarkerNames& names,
                                              const std::vector<Footfall>& timing,
                                              const GaitEventOptions& options = {}) {
  const std::string where = "metrics::footfallsAtTimes";
  check(markers.fps > 0.0, where, "the trajectories need a positive frame rate, got ", markers.fps);
  const auto pelvis = detail::pelvisTrack(markers, names, where);
  const auto direction =
      walkingDirections(pelvis, markers.fps, options.direction_half_window_s, options.min_speed_m_s);
  const auto left = detail::markerTrack(markers, names.left_heel, where);
  const auto right = detail::markerTrack(markers, names.right_heel, where);
  std::vector<Footfall> out = timing;
  for (Footfall& footfall : out) {
    footfall.heel = detail::medianHeel(footfall.side == Side::Left ? left : right, markers.fps,
                                       footfall.heel_strike_time, footfall.toe_off_time);
    footfall.direction =
        detail::meanDirection(direction, markers.fps, footfall.heel_strike_time, footfall.toe_off_time);
  }
  return out;
}

/// For a straight walkway: sets every footfall's direction to the direction of the heel lines, pointing from the
/// first footfall's heel toward the last's (by heel strike time), like a walkway's own x axis. The axis is the
/// principal axis of the heel positions after removing each foot's mean, so the left and right heel lines (parallel
/// for a straight walk) give it exactly, not tilted by the step width; with fewer than two heels of each foot, the
/// principal axis of all heels. Needs two distinct finite heels; otherwise leaves the directions NaN.
inline void setDirectionsFromHeels(std::vector<Footfall>& footfalls) {
  std::vector<const Footfall*> valid;
  for (const Footfall& f : footfalls)
    if (f.heel.allFinite()) valid.push_back(&f);
  Eigen::Vector2d direction = Eigen::Vector2d::Constant(kNaN);
  if (valid.size() >= 2) {
    const auto scatterOf = [&](bool per_side) {
      Eigen::Vector2d mean[2] = {Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
      double count[2] = {0.0, 0.0};
      for (const Footfall* f : valid) {
        const int s = per_side && f->side == Side::Right ? 1 : 0;
        mean[s] += f->heel;
        count[s] += 1.0;
      }
      for (int s = 0; s < 2; ++s)
        if (count[s] > 0.0) mean[s] /= count[s];
      Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
      for (const Footfall* f : valid) {
        const Eigen::Vector2d d = f->heel - mean[per_side && f->side == Side::Right ? 1 : 0];
        scatter += d * d.transpose();
      }
      return scatter;
    };
    Eigen::Matrix2d scatter = scatterOf(true);
    if (!(scatter.trace() > 0.0)) scatter = scatterOf(false);
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eigen(scatter);
    const auto by_time = [](const Footfall* a, const Footfall* b) { return a->heel_strike_time < b->heel_strike_time; };
    const Footfall* first = *std::min_element(valid.begin(), valid.end(), by_time);
    const Footfall* last = *std::max_element(valid.begin(), valid.end(), by_time);
    const Eigen::Vector2d progression = last->heel - first->heel;
    if (eigen.info() == Eigen::Success && scatter.trace() > 0.0 && progression.norm() > 0.0) {
      direction = eigen.eigenvectors().col(1);  // the largest eigenvalue's
      if (direction.dot(progression) < 0.0) direction = -direction;
    }
  }
  for (Footfall& f : footfalls) f.direction = direction;
}

/// Per footfall (same order as the input), NaN where undefined (m).
struct SpatialParameters {
  std::vector<double> step_length;
  std::vector<double> stride_length;
  std::vector<double> step_width;
};

/// Spatial parameters as the seed defines them (datajoint/gaitrite_comparison.py), over footfalls sorted by heel
/// strike time (mmc::Error otherwise), with heel positions as footfallsFromEvents() gives them:
/// - step length of footfall i: |(heel_i - heel_{i-1}) . d_i|, the distance along the walking direction d_i to the
///   previous contralateral heel; defined when footfall i-1 is of the other foot;
/// - stride length: |(heel_i - heel_{i-2}) . d_i|, to the previous ipsilateral heel; defined when i-2 is of the
///   same foot and i-1 of the other;
/// - step width: the distance of heel_i to the line through the contralateral heels before and after it
///   (i-1 and i+1, both of the other foot), which is what the seed computes and attributes to footfall i (a
///   walkway's "base of support"); undefined at the ends of the sequence.
/// The seed pairs each footfall with the last one of each foot seen, adjacent or not; here a missing footfall makes
/// the parameters around it undefined rather than spanning the gap.
inline SpatialParameters spatialParameters(const std::vector<Footfall>& footfalls) {
  const std::size_t n = footfalls.size();
  for (std::size_t i = 1; i < n; ++i) {
    check(!(footfalls[i].heel_strike_time < footfalls[i - 1].heel_strike_time), "metrics::spatialParameters",
          "footfalls must be sorted by heel strike time (footfall ", i, " at ", footfalls[i].heel_strike_time,
          " s comes after one at ", footfalls[i - 1].heel_strike_time, " s)");
  }
  SpatialParameters p;
  p.step_length.assign(n, kNaN);
  p.stride_length.assign(n, kNaN);
  p.step_width.assign(n, kNaN);
  const auto other = [&](std::size_t a, std::size_t b) { return footfalls[a].side != footfalls[b].side; };
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& heel = footfalls[i].heel;
    const Eigen::Vector2d& d = footfalls[i].direction;
    if (i >= 1 && other(i, i - 1)) {
      p.step_length[i] = std::abs((heel - footfalls[i - 1].heel).dot(d));
      if (i >= 2 && !other(i, i - 2)) p.stride_length[i] = std::abs((heel - footfalls[i - 2].heel).dot(d));
    }
    if (i >= 1 && i + 1 < n && other(i, i - 1) && other(i, i + 1)) {
      const Eigen::Vector2d line = footfalls[i + 1].heel - footfalls[i - 1].heel;
      const Eigen::Vector2d to_heel = heel - footfalls[i - 1].heel;
      const double length = line.norm();
      if (length > 0.0) p.step_width[i] = std::abs(line.x() * to_heel.y() - line.y() * to_heel.x()) / length;
    }
  }
  for (auto* v : {&p.step_length, &p.stride_length, &p.step_width})
    for (double& x : *v)
      if (!std::isfinite(x)) x = kNaN;
  return p;
}

/// A measured footfall paired with a reference (walkway) footfall.
struct FootfallMatch {
  std::size_t measured = 0;
  std::size_t reference = 0;
  double heel_strike_dt = kNaN;  ///< measured - reference heel strike time (s)
};

/// Measured footfalls against a walkway's. Errors are measured - reference, over the matches (m, s).
struct WalkwayComparison {
  std::vector<FootfallMatch> matches;
  std::size_t unmatched_measured = 0;
  std::size_t unmatched_reference = 0;
  SpatialParameters measured, reference;  ///< each sequence's own parameters (spatialParameters())
  /// Per match (same order as `matches`), NaN where either side's parameter is undefined.
  std::vector<double> heel_strike_error_s, toe_off_error_s, heel_position_error_m, step_length_error_m,
      stride_length_error_m, step_width_error_m;
  /// Summaries of the errors above, with sigma_IQR (heel_position: of the distances |measured - reference|).
  ErrorSummary heel_strike_s, toe_off_s, heel_position_m, step_length_m, stride_length_m, step_width_m;
};

/// Compares measured footfalls (e.g. detectFootfalls()) with a walkway's (GaitRite-like: side, heel-strike and
/// toe-off times, heel on the floor; set their directions with setDirectionsFromHeels() if the file has none). Each
/// sequence's spatial parameters are computed from its own footfalls, then footfalls are matched one to one by side
/// and nearest heel-strike time within `tolerance_s` (closest pairs first) and, when `max_heel_distance_m` is finite,
/// heels within that distance (m; needs both in one world frame). Heel positions must be in the same world
/// frame (the seed first aligns the walkway to the cameras); lengths and widths do not depend on that alignment.
/// Both sequences must be sorted by heel strike time.
inline WalkwayComparison compareWithWalkway(const std::vector<Footfall>& measured,
                                            const std::vector<Footfall>& reference, double tolerance_s = 0.25,
                                            double max_heel_distance_m = std::numeric_limits<double>::infinity()) {
  check(tolerance_s > 0.0, "metrics::compareWithWalkway", "expected a positive tolerance, got ", tolerance_s);
  WalkwayComparison c;
  c.measured = spatialParameters(measured);
  c.reference = spatialParameters(reference);
  std::vector<FootfallMatch> candidates;
  for (std::size_t i = 0; i < measured.size(); ++i) {
    for (std::size_t j = 0; j < reference.size(); ++j) {
      const double dt = measured[i].heel_strike_time - reference[j].heel_strike_time;
      const bool near = !(max_heel_distance_m < std::numeric_limits<double>::infinity()) ||
                        (measured[i].heel - reference[j].heel).norm() <= max_heel_distance_m;
      if (measured[i].side == reference[j].side && std::abs(dt) <= tolerance_s && near)
        candidates.push_back({i, j, dt});
    }
  }
  std::stable_sort(candidates.begin(), candidates.end(), [](const FootfallMatch& a, const FootfallMatch& b) {
    return std::abs(a.heel_strike_dt) < std::abs(b.heel_strike_dt);
  });
  std::vector<bool> used_measured(measured.size(), false), used_reference(reference.size(), false);
  for (const FootfallMatch& m : candidates) {
    if (used_measured[m.measured] || used_reference[m.reference]) continue;
    used_measured[m.measured] = used_reference[m.reference] = true;
    c.matches.push_back(m);
  }
  std::sort(c.matches.begin(), c.matches.end(),
            [](const FootfallMatch& a, const FootfallMatch& b) { return a.reference < b.reference; });
  c.unmatched_measured = measured.size() - c.matches.size();
  c.unmatched_reference = reference.size() - c.matches.size();
  for (const FootfallMatch& m : c.matches) {
    const Footfall& a = measured[m.measured];
    const Footfall& b = reference[m.reference];
    c.heel_strike_error_s.push_back(m.heel_strike_dt);
    c.toe_off_error_s.push_back(a.toe_off_time - b.toe_off_time);
    c.heel_position_error_m.push_back((a.heel - b.heel).norm());
    c.step_length_error_m.push_back(c.measured.step_length[m.measured] - c.reference.step_length[m.reference]);
    c.stride_length_error_m.push_back(c.measured.stride_length[m.measured] -
                                      c.reference.stride_length[m.reference]);
    c.step_width_error_m.push_back(c.measured.step_width[m.measured] - c.reference.step_width[m.reference]);
  }
  c.heel_strike_s = summarizeErrors(c.heel_strike_error_s);
  c.toe_off_s = summarizeErrors(c.toe_off_error_s);
  c.heel_position_m = summarizeErrors(c.heel_position_error_m);
  c.step_length_m = summarizeErrors(c.step_length_error_m);
  c.stride_length_m = summarizeErrors(c.stride_length_error_m);
  c.step_width_m = summarizeErrors(c.step_width_error_m);
  return c;
}

/// Options of gaitCycles().
struct GaitCycleOptions {
  /// Points per cycle, both heel strikes included. 101 (the default) puts a sample on every whole per cent, 0 %,
  /// 1 %, ..., 100 %, as gait-lab reports and normative curves are tabulated (so curves compare sample for sample
  /// and the 100 % point is the next cycle's 0 %). The published pipeline resamples to 100 points between first
  /// contacts (seedResampling(): steps of 100 / 99 %); both cover the same interval, so the mean curves differ
  /// only by where they are sampled.
  int samples = 101;
  /// Cycles longer than this (s) are left out (a missed heel strike would otherwise join two cycles); no limit by
  /// default.
  double max_cycle_s = std::numeric_limits<double>::infinity();

  /// The published pipeline's resampling: 100 points from one first contact to the next.
  static GaitCycleOptions seedResampling() {
    GaitCycleOptions o;
    o.samples = 100;
    return o;
  }
};

/// A signal over gait cycles, each normalised to `samples` points from one heel strike to the next of the same foot.
struct GaitCycles {
  Eigen::MatrixXd cycles;  ///< cycles x samples
  std::vector<std::pair<double, double>> cycle_times;  ///< (start, end) heel strikes of each cycle (s)
  std::vector<double> mean;  ///< per sample, over cycles; NaN when there is no cycle
  std::vector<double> sd;    ///< sample standard deviation (n - 1); NaN when fewer than 2 cycles
  std::size_t count = 0;     ///< cycles used
  std::size_t skipped = 0;   ///< cycles left out: a non-finite sample in the cycle, outside the signal, too long
  bool valid = false;        ///< count >= 1
  bool sd_valid = false;     ///< count >= 2
};

/// Gait cycles of `signal` (one value per frame at `fps`, e.g. a joint angle) between successive heel strikes
/// `heel_strikes` (s, ascending, one foot). Sample k of a cycle [t0, t1] is the signal linearly interpolated at
/// t0 + k / (samples - 1) (t1 - t0); a cycle needing a non-finite frame, a frame outside the signal, or longer than
/// options.max_cycle_s is skipped and counted.
inline GaitCycles gaitCycles(const std::vector<double>& signal, double fps, const std::vector<double>& heel_strikes,
                             const GaitCycleOptions& options = {}) {
  const std::string where = "metrics::gaitCycles";
  check(fps > 0.0, where, "expected a positive frame rate, got ", fps);
  check(options.samples >= 2, where, "expected at least 2 samples per cycle, got ", options.samples);
  GaitCycles g;
  const int n = static_cast<int>(signal.size());
  std::vector<std::vector<double>> rows;
  for (std::size_t i = 0; i + 1 < heel_strikes.size(); ++i) {
    const double t0 = heel_strikes[i], t1 = heel_strikes[i + 1];
    check(t1 > t0, where, "heel strikes must be ascending (", t0, " s then ", t1, " s)");
    if (t1 - t0 > options.max_cycle_s) {
      ++g.skipped;
      continue;
    }
    std::vector<double> row(options.samples);
    bool ok = true;
    for (int k = 0; k < options.samples && ok; ++k) {
      const double x = (t0 + (t1 - t0) * k / (options.samples - 1)) * fps;  // fractional frame
      const int f = static_cast<int>(std::floor(x));
      const double frac = x - f;
      if (f < 0 || f >= n || (frac > 0.0 && f + 1 >= n)) {
        ok = false;
        break;
      }
      const double a = signal[f], b = frac > 0.0 ? signal[f + 1] : a;
      row[k] = a + frac * (b - a);
      ok = std::isfinite(row[k]);
    }
    if (!ok) {
      ++g.skipped;
      continue;
    }
    rows.push_back(std::move(row));
    g.cycle_times.emplace_back(t0, t1);
  }
  g.count = rows.size();
  g.valid = g.count >= 1;
  g.sd_valid = g.count >= 2;
  g.cycles.resize(static_cast<Eigen::Index>(g.count), options.samples);
  for (std::size_t r = 0; r < rows.size(); ++r)
    for (int k = 0; k < options.samples; ++k) g.cycles(static_cast<Eigen::Index>(r), k) = rows[r][k];
  g.mean.assign(options.samples, kNaN);
  g.sd.assign(options.samples, kNaN);
  for (int k = 0; k < options.samples && g.valid; ++k) {
    const double mean = g.cycles.col(k).mean();
    g.mean[k] = mean;
    if (g.sd_valid)
      g.sd[k] = std::sqrt((g.cycles.col(k).array() - mean).square().sum() / static_cast<double>(g.count - 1));
  }
  return g;
}

/// gaitCycles() of one coordinate of a motion (its units: rad or m), by name (mmc::Error when absent).
inline GaitCycles gaitCycles(const Motion& motion, const std::string& coordinate,
                             const std::vector<double>& heel_strikes, const GaitCycleOptions& options = {}) {
  const int j = motion.find(coordinate);
  check(j >= 0, "metrics::gaitCycles", "the motion has no coordinate '", coordinate, "'");
  std::vector<double> signal(motion.frames);
  for (int f = 0; f < motion.frames; ++f) signal[f] = motion.at(f, j);
  return gaitCycles(signal, motion.fps, heel_strikes, options);
}

}  // namespace mmc::metrics
