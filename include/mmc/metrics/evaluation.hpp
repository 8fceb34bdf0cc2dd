// One evaluation of a reconstruction: every metric of mmc::metrics that the given inputs allow, in one report
// (what `mmc eval` prints and writes as JSON). A result is any of: a motion of a model (with the subject's scales
// and marker offsets), 3D keypoint trajectories; it is scored against the 2D detections it came from (GC_d), against
// itself (marker error, joint limits, pose noise) and, when known, against truth (a synthetic session: true motion,
// markers, subject) or a walkway file (footfalls).
#pragma once

#include <mmc/camera/camera.hpp>
#include <mmc/core/subject.hpp>
#include <mmc/core/types.hpp>
#include <mmc/kinematics/model.hpp>
#include <mmc/metrics/common.hpp>
#include <mmc/metrics/gait.hpp>
#include <mmc/metrics/geometric_consistency.hpp>
#include <mmc/metrics/limits.hpp>
#include <mmc/metrics/marker_error.hpp>
#include <mmc/metrics/model_markers.hpp>
#include <mmc/metrics/pose_noise.hpp>
#include <mmc/metrics/truth.hpp>

#include <Eigen/Core>

#include <cmath>
#include <cstddef>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace mmc::metrics {

/// What is evaluated and what it is compared with. Every pointer is optional (nullptr: absent) and must outlive
/// evaluate(); each part of the report is computed when its inputs are there, and `Evaluation::notes` says which
/// parts were left out and why. Frames are paired by index: all sequences must have the same number of frames and
/// the same rate (within 1e-6, sameFrameRate(); mmc::Error otherwise), as when the result was reconstructed from the
/// same detections.
struct EvaluationInputs {
  /// The model the motion is of, carrying the markers the keypoints correspond to (names as the keypoints, or the
  /// keypoint_to_marker map). Needed for anything about a motion or a subject.
  const kinematics::Model<double>* model = nullptr;
  // The result.
  const Motion* motion = nullptr;                 ///< model coordinates (rad, m) per frame
  const Subject* subject = nullptr;               ///< scales and marker offsets; nullptr: the unscaled model
  const MarkerTrajectories* keypoints = nullptr;  ///< reconstructed 3D keypoints (m, world frame)
  // What the result is reconstructed from.
  const CameraRig* rig = nullptr;
  const Detections* detections = nullptr;  ///< the subject's 2D keypoints per frame and camera
  // Truth and references.
  const Motion* true_motion = nullptr;
  const MarkerTrajectories* true_markers = nullptr;  ///< true marker positions (m, world)
  /// The points the detector aimed at (m, world; a synthetic session's truth/aim_points.trc): the true keypoints
  /// moved by the detector's bias, so that a reconstruction's own error is told apart from the detector's.
  const MarkerTrajectories* aim_points = nullptr;
  const Subject* true_subject = nullptr;
  /// Reference footfalls (a walkway file), sorted by heel strike, with their directions set
  /// (setDirectionsFromHeels()).
  const std::vector<Footfall>* walkway = nullptr;
  /// Keypoint -> model marker names; empty: equal names.
  KeypointMarkerMap keypoint_to_marker;
};

/// The knobs of evaluate(): each metric's own options and what the report summarises.
struct EvaluationOptions {
  GeometricConsistencyOptions geometric_consistency;
  GaitEventOptions gait_events;
  /// The gait markers; unset: MOVI's (lhee, rhee, ltoe, rtoe, PSIS) when the trajectories have them, else Halpe's /
  /// BODY_25B's (LHeel, ..., hips).
  std::optional<GaitMarkerNames> gait_markers;
  double walkway_tolerance_s = 0.25;  ///< footfall matching window (compareWithWalkway())
  /// Footfalls are matched only when their heels are within this distance (m): the walkway is taken to be in the
  /// cameras' world frame (a synthetic session's is; align a real walkway first, or set this to infinity).
  double walkway_max_heel_distance_m = 0.5;
  /// Coordinates whose gait cycles are summarised, per side: name with "_r" / "_l" appended.
  std::vector<std::string> cycle_coordinates = {"hip_flexion", "hip_adduction", "knee_angle", "ankle_angle"};
  GaitCycleOptions cycles;
  /// How many of the worst keypoints the per-keypoint summaries keep in `worst_keypoints` (the full lists are in
  /// the metric structs).
  std::size_t worst_keypoints = 5;
};

/// Distances between two sets of trajectories (mm), paired by name: per point |a - b| over points where both are
/// finite and both confidences are > 0.
struct DistanceSummary {
  ErrorSummary distance_mm;  ///< mean_abs = mean distance, rmse, median, p95_abs, max_abs (mm)
  MarkerError per_marker;    ///< mean distance and RMSE per marker (mm), as markerError()
  /// The marker error as the published pipeline reports it (nimblephysics): each marker's RMSE over its frames,
  /// then the mean over markers (per_marker.mean_marker_rmse_mm; every marker weighs the same).
  Statistic marker_rmse_mean_mm;
  std::vector<std::pair<std::string, double>> worst;  ///< the markers of largest mean distance, largest first
};

/// Gait from one source of trajectories (the result's model markers, its keypoints, or the true markers).
struct GaitEvaluation {
  std::string source;  ///< "model markers", "keypoints", "model feet", "true markers", "true body feet"
  GaitMarkerNames markers;
  GaitEvents events;
  std::vector<Footfall> footfalls;  ///< Zeni et al. 2008 events, heel = median heel over stance
  SpatialParameters parameters;     ///< per footfall (m)
  ErrorSummary step_length_m, stride_length_m, step_width_m;  ///< over footfalls: mean (as mean), sd as sigma_iqr
  /// 60 / the median step time (heel strike to the next contralateral heel strike; a missed footfall leaves a
  /// same-side pair, which is not a step, so gaps do not bias it). Step times outside 0.2-2 s (300-30 steps/min)
  /// are not steps of walking but event errors, and are left out; NaN when no step is left.
  double cadence_steps_per_min = kNaN;
  /// Against the walkway (when there is one): footfalls from the kinematic events...
  std::optional<WalkwayComparison> walkway;
  /// ...and the published pipeline's procedure: the kinematic heel over the walkway's own stance times
  /// (footfallsAtTimes()), so only positions are compared.
  std::optional<WalkwayComparison> walkway_timing;
};

/// One coordinate's gait cycles on one side, and against the truth's.
struct CycleEvaluation {
  std::string coordinate;  ///< e.g. knee_angle_r
  Side side = Side::Right;
  GaitCycles cycles;        ///< the result's, between its own heel strikes of this side (rad or m)
  /// The true motion's, between the reference heel strikes: the walkway's, else the true markers' events.
  std::optional<GaitCycles> truth;
  std::string unit = "deg";      ///< of the two figures below: "deg" for rotations, "mm" for translations
  double range_deg = kNaN;       ///< max - min of the mean cycle (`unit`)
  /// RMSE between the mean cycles (EvaluationOptions::cycles.samples each, 101 by default) of the result and the
  /// truth, both between the reference heel strikes (so it measures the angles, not the events; `unit`).
  double mean_rmse_deg = kNaN;
};

/// The report. Optional parts are present when their inputs were.
struct Evaluation {
  int frames = 0;
  double fps = 0.0;
  /// GC_d of the detections against the result: the model markers (motion) when there is a motion, else the 3D
  /// keypoints reprojected. `geometric_consistency_source` says which.
  std::optional<GeometricConsistency> geometric_consistency;
  std::string geometric_consistency_source;
  /// Marker error: keypoints vs the model markers (needs both a motion and keypoints).
  std::optional<DistanceSummary> marker_error;
  std::optional<LimitViolations> limits, limits_seed;  ///< of the result's motion (range / seed definitions)
  /// Pose noise, the headline first: the seed's RMS of frame-to-frame differences of the unwrapped coordinates
  /// (poseNoiseSeed(), comparable with the paper's 0.047), then the mean-square variant (poseNoise(), rad^2).
  std::optional<PoseNoise> pose_noise_seed, pose_noise;
  std::optional<LimitViolations> true_limits;   ///< the same of the true motion, for reference
  std::optional<PoseNoise> true_pose_noise_seed, true_pose_noise;
  std::optional<JointAngleErrors> joint_angles;  ///< motion vs true motion
  std::optional<MarkerPositionErrors> model_markers_vs_truth;  ///< the model's markers vs the true markers (RMSE)
  std::optional<DistanceSummary> model_markers_truth_distance;
  std::optional<DistanceSummary> keypoints_vs_truth;            ///< 3D keypoints vs the true markers
  /// The same against the detector's aim points (EvaluationInputs::aim_points).
  std::optional<DistanceSummary> model_markers_aim_distance, keypoints_vs_aim;
  std::optional<SubjectErrors> subject;
  std::vector<GaitEvaluation> gait;  ///< the result's (model markers or keypoints) first, then the truth's
  std::vector<CycleEvaluation> cycles;
  std::vector<std::string> notes;  ///< what was left out and why
};

namespace detail {

inline constexpr double kMinStepTime = 0.2;  // s

/// The model's markers at their model placement (not the subject's offsets) on the subject's scaled bodies.
inline MarkerTrajectories bodyPoints(const kinematics::Model<double>& model, const Motion& motion,
                                     const Subject& subject) {
  Subject placed = subject;
  for (int m = 0; m < placed.numMarkers(); ++m) {
    const int k = model.findMarker(placed.marker_names[m]);
    if (k >= 0) placed.marker_offsets.col(m) = model.marker(k).offset;
  }
  return modelMarkerTrajectories(model, motion, &placed);
}
inline constexpr double kMaxStepTime = 2.0;  // s

inline DistanceSummary distanceSummary(const MarkerTrajectories& a, const MarkerTrajectories& b,
                                       const KeypointMarkerMap& map, std::size_t worst) {
  DistanceSummary s;
  s.per_marker = markerError(a, b, map);
  const auto pairs = matchNames(a.marker_names, b.marker_names, map, "metrics::evaluate");
  std::vector<double> distances;
  for (const auto& [i, j] : pairs)
    for (int f = 0; f < a.frames; ++f) {
      const auto p = a.point(f, i);
      const auto q = b.point(f, j);
      if (p.allFinite() && q.allFinite() && a.pointConfidence(f, i) > 0.0 && b.pointConfidence(f, j) > 0.0)
        distances.push_back(1000.0 * (p - q).norm());
    }
  s.distance_mm = summarizeErrors(distances);
  s.marker_rmse_mean_mm = s.per_marker.mean_marker_rmse_mm;
  for (std::size_t k = 0; k < s.per_marker.keypoint_names.size(); ++k)
    if (s.per_marker.per_keypoint_mm[k].valid)
      s.worst.emplace_back(s.per_marker.keypoint_names[k], s.per_marker.per_keypoint_mm[k].value);
  std::stable_sort(s.worst.begin(), s.worst.end(), [](const auto& x, const auto& y) { return x.second > y.second; });
  if (s.worst.size() > worst) s.worst.resize(worst);
  return s;
}

inline bool hasMarkers(const MarkerTrajectories& m, const GaitMarkerNames& names) {
  std::vector<std::string> all = {names.left_heel, names.right_heel, names.left_toe, names.right_toe};
  all.insert(all.end(), names.pelvis.begin(), names.pelvis.end());
  for (const std::string& n : all)
    if (findName(m.marker_names, n) < 0) return false;
  return true;
}

inline std::optional<GaitMarkerNames> gaitMarkersFor(const MarkerTrajectories& m,
                                                     const std::optional<GaitMarkerNames>& given) {
  if (given) return hasMarkers(m, *given) ? given : std::nullopt;
  for (const GaitMarkerNames& names : {GaitMarkerNames::movi87(), GaitMarkerNames::halpe26()})
    if (hasMarkers(m, names)) return names;
  return std::nullopt;
}

inline ErrorSummary valuesSummary(const std::vector<double>& values) { return summarizeErrors(values); }

inline GaitEvaluation evaluateGait(const std::string& source, const MarkerTrajectories& markers,
                                   const GaitMarkerNames& names, const std::vector<Footfall>* walkway,
                                   const EvaluationOptions& options) {
  GaitEvaluation g;
  g.source = source;
  g.markers = names;
  g.events = detectGaitEvents(markers, names, options.gait_events);
  g.footfalls = footfallsFromEvents(markers, names, g.events, options.gait_events.min_stance_s);
  g.parameters = spatialParameters(g.footfalls);
  g.step_length_m = valuesSummary(g.parameters.step_length);
  g.stride_length_m = valuesSummary(g.parameters.stride_length);
  g.step_width_m = valuesSummary(g.parameters.step_width);
  std::vector<double> step_times;
  for (std::size_t i = 1; i < g.footfalls.size(); ++i) {
    const double dt = g.footfalls[i].heel_strike_time - g.footfalls[i - 1].heel_strike_time;
    if (g.footfalls[i].side != g.footfalls[i - 1].side && dt >= kMinStepTime && dt <= kMaxStepTime)
      step_times.push_back(dt);
  }
  const double step_time = quantile(step_times, 0.5);
  if (step_time > 0.0) g.cadence_steps_per_min = 60.0 / step_time;
  if (walkway) {
    g.walkway = compareWithWalkway(g.footfalls, *walkway, options.walkway_tolerance_s,
                                   options.walkway_max_heel_distance_m);
    g.walkway_timing = compareWithWalkway(footfallsAtTimes(markers, names, *walkway, options.gait_events), *walkway,
                                          options.walkway_tolerance_s, options.walkway_max_heel_distance_m);
  }
  return g;
}

inline double cycleRange(const GaitCycles& c, double unit) {
  if (!c.valid) return kNaN;
  const auto [lo, hi] = std::minmax_element(c.mean.begin(), c.mean.end());
  return unit * (*hi - *lo);
}

}  // namespace detail

/// Computes every metric the inputs allow (see EvaluationInputs). Throws mmc::Error for inputs that contradict each
/// other (different frame counts, names the model lacks, a motion without a model).
inline Evaluation evaluate(const EvaluationInputs& in, const EvaluationOptions& options) {
  const std::string where = "metrics::evaluate";
  Evaluation ev;
  // The frames and rate of the result, checked against everything else.
  const auto adopt = [&](int frames, double fps, const char* what) {
    if (ev.frames == 0 && ev.fps == 0.0) {
      ev.frames = frames;
      ev.fps = fps;
      return;
    }
    check(frames == ev.frames, where, what, ": ", frames, " frames, expected ", ev.frames, " (as the result)");
    check(sameFrameRate(fps, ev.fps), where, what, ": ", fps, " fps, expected ", ev.fps, " (as the result)");
  };
  check(in.motion || in.keypoints, where, "nothing to evaluate: expected a motion or 3D keypoints");
  if (in.motion) adopt(in.motion->frames, in.motion->fps, "the motion");
  if (in.keypoints) adopt(in.keypoints->frames, in.keypoints->fps, "the keypoints");
  if (in.detections) adopt(in.detections->frames, in.detections->fps, "the detections");
  if (in.true_motion) adopt(in.true_motion->frames, in.true_motion->fps, "the true motion");
  if (in.true_markers) adopt(in.true_markers->frames, in.true_markers->fps, "the true markers");
  if (in.aim_points) adopt(in.aim_points->frames, in.aim_points->fps, "the aim points");
  check((!in.motion && !in.true_motion && !in.subject) || in.model, where,
        "a motion or subject needs the model it is of");

  // Joint limits leave out the pelvis's pose in the room (its limits bound the capture volume, not the anatomy).
  const std::vector<std::string> base = in.model ? floatingBaseCoordinates(*in.model) : std::vector<std::string>{};
  std::optional<MarkerTrajectories> model_markers;
  if (in.motion) {
    model_markers = modelMarkerTrajectories(*in.model, *in.motion, in.subject);
    if (!in.subject) ev.notes.push_back("no subject: the model markers are the unscaled model's");
    ev.limits = limitViolations(*in.model, *in.motion, base);
    ev.limits_seed = limitViolationsSeed(*in.model, *in.motion, base);
    ev.pose_noise_seed = poseNoiseSeed(*in.motion);
    ev.pose_noise = poseNoise(*in.motion, *in.model);
  }
  if (in.true_motion) {
    ev.true_limits = limitViolations(*in.model, *in.true_motion, base);
    ev.true_pose_noise_seed = poseNoiseSeed(*in.true_motion);
    ev.true_pose_noise = poseNoise(*in.true_motion, *in.model);
  }

  // Against the detections.
  if (in.detections && in.rig) {
    const MarkerTrajectories* reprojected = model_markers ? &*model_markers : in.keypoints;
    ev.geometric_consistency_source = model_markers ? "model markers" : "keypoints";
    ev.geometric_consistency = geometricConsistency(*in.rig, *in.detections, *reprojected, in.keypoint_to_marker,
                                                    options.geometric_consistency);
    if (ev.geometric_consistency->keypoints_matched == 0)
      ev.notes.push_back("GC: no detection keypoint has a marker of the same name");
  } else {
    ev.notes.push_back("GC: needs the detections and the calibration");
  }

  if (model_markers && in.keypoints) {
    ev.marker_error = detail::distanceSummary(*in.keypoints, *model_markers, in.keypoint_to_marker,
                                              options.worst_keypoints);
  } else {
    ev.notes.push_back("marker error: needs both a motion and 3D keypoints");
  }

  // Against truth.
  if (in.motion && in.true_motion) ev.joint_angles = jointAngleErrors(*in.motion, *in.true_motion, *in.model);
  if (in.true_markers) {
    if (model_markers) {
      ev.model_markers_vs_truth = markerPositionErrors(*model_markers, *in.true_markers);
      ev.model_markers_truth_distance =
          detail::distanceSummary(*model_markers, *in.true_markers, {}, options.worst_keypoints);
    }
    if (in.keypoints)
      ev.keypoints_vs_truth =
          detail::distanceSummary(*in.keypoints, *in.true_markers, in.keypoint_to_marker, options.worst_keypoints);
  }
  if (in.aim_points) {
    if (model_markers)
      ev.model_markers_aim_distance =
          detail::distanceSummary(*in.aim_points, *model_markers, in.keypoint_to_marker, options.worst_keypoints);
    if (in.keypoints)
      ev.keypoints_vs_aim = detail::distanceSummary(*in.keypoints, *in.aim_points, {}, options.worst_keypoints);
  }
  if (in.subject && in.true_subject) ev.subject = subjectErrors(*in.subject, *in.true_subject);

  // Gait: from the result's model markers (or its keypoints), then from the true markers for reference.
  const MarkerTrajectories* gait_source = model_markers ? &*model_markers : in.keypoints;
  const std::string gait_source_name = model_markers ? "model markers" : "keypoints";
  const auto names = detail::gaitMarkersFor(*gait_source, options.gait_markers);
  if (names) {
    ev.gait.push_back(detail::evaluateGait(gait_source_name, *gait_source, *names, in.walkway, options));
  } else {
    ev.notes.push_back("gait: the " + gait_source_name + " have no heel, toe and pelvis markers");
  }
  // The fitted body's feet: the heel, toe and pelvis points where the model places those markers (scaled with the
  // subject's bodies, without the fitted marker offsets), so that a marker the fit placed 2 cm off on one foot does
  // not move the steps; and the same points on the true body for reference.
  if (model_markers && in.subject && names) {
    const MarkerTrajectories feet = detail::bodyPoints(*in.model, *in.motion, *in.subject);
    ev.gait.push_back(detail::evaluateGait("model feet", feet, *names, in.walkway, options));
  }
  if (in.true_markers) {
    if (const auto true_names = detail::gaitMarkersFor(*in.true_markers, options.gait_markers))
      ev.gait.push_back(detail::evaluateGait("true markers", *in.true_markers, *true_names, in.walkway, options));
  }
  if (in.model && in.true_motion && in.true_subject && names) {
    const MarkerTrajectories feet = detail::bodyPoints(*in.model, *in.true_motion, *in.true_subject);
    ev.gait.push_back(detail::evaluateGait("true body feet", feet, *names, in.walkway, options));
  }

  // Gait cycles of the motion, between its own heel strikes; the truth's between the walkway's (or its own events).
  if (in.motion && !ev.gait.empty() && ev.gait.front().source == "model markers") {
    const GaitEvents& events = ev.gait.front().events;
    for (const std::string& prefix : options.cycle_coordinates) {
      for (Side side : {Side::Right, Side::Left}) {
        const std::string name = prefix + (side == Side::Right ? "_r" : "_l");
        const int j = in.motion->find(name);
        const int c = in.model->findCoordinate(name);
        if (j < 0 || c < 0) continue;
        const double unit = in.model->coordinate(c).rotational ? kDegreesPerRadian : 1000.0;
        CycleEvaluation e;
        e.coordinate = name;
        e.side = side;
        e.unit = in.model->coordinate(c).rotational ? "deg" : "mm";
        e.cycles = gaitCycles(*in.motion, name, events.side(side).heel_strikes, options.cycles);
        e.range_deg = detail::cycleRange(e.cycles, unit);
        if (in.true_motion && in.true_motion->find(name) >= 0) {
          std::vector<double> strikes;
          if (in.walkway) {
            for (const Footfall& f : *in.walkway)
              if (f.side == side) strikes.push_back(f.heel_strike_time);
          } else {
            for (const GaitEvaluation& g : ev.gait)
              if (g.source == "true markers") strikes = g.events.side(side).heel_strikes;
          }
          if (!strikes.empty()) {
            // Both motions between the same heel strikes, so that event timing does not count as angle error.
            e.truth = gaitCycles(*in.true_motion, name, strikes, options.cycles);
            const GaitCycles same = gaitCycles(*in.motion, name, strikes, options.cycles);
            if (same.valid && e.truth->valid) {
              double sum = 0.0;
              for (std::size_t k = 0; k < same.mean.size(); ++k) {
                const double d = same.mean[k] - e.truth->mean[k];
                sum += d * d;
              }
              e.mean_rmse_deg = unit * std::sqrt(sum / static_cast<double>(same.mean.size()));
            }
          }
        }
        ev.cycles.push_back(std::move(e));
      }
    }
  }
  if (!in.true_motion && !in.true_markers && !in.true_subject && !in.walkway)
    ev.notes.push_back("no truth and no walkway: only the result's own consistency is reported");
  return ev;
}

/// evaluate() with the default options.
inline Evaluation evaluate(const EvaluationInputs& in) {
  static const EvaluationOptions defaults;
  return evaluate(in, defaults);
}

}  // namespace mmc::metrics
