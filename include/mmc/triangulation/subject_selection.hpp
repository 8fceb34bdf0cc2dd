// Subject selection: when a 2D pose estimator sees several people, pick in every view the person who is the subject.
//
// Per frame, the subject is the person whose detections in the different views agree in 3D:
//   1. Tracking. When the subject was found in the previous frame, its triangulated skeleton (moved on at constant
//      velocity when the frame before was found too) is the reference: in each
//      view the person whose keypoints lie closest to the reference's reprojection (median over keypoints, px) is
//      picked if that median is below max_reprojection_error_px, or below max_relative_error of the person's size in
//      the image (bounding-box diagonal), whichever is larger. Two agreeing views or more keep the track; people
//      move a few millimetres between frames, so this keeps the choice stable and makes switching to a bystander
//      cost a full reprojection error.
//   2. Search, when there is no track (first frame, subject lost): every pair of views and every pair of people in
//      them is triangulated (confidence-weighted DLT per keypoint) into a candidate skeleton; each candidate is scored
//      by the views that have a person agreeing with it (as in 1). The candidate with the most agreeing views wins,
//      then the lowest mean error. While the subject was seen within max_lost_frames, candidates whose root (the
//      coordinate-wise median of the skeleton's keypoints) is farther from the last root than max_root_speed allows
//      (plus root_tolerance) are not taken, so that the track does not jump to a bystander.
//   3. The subject's skeleton is re-triangulated from the picked views (the next frame's reference).
// Errors are measured on undistorted pixels (the DLT's, see dlt.hpp). Cost: tracking O(C P K) per frame; search
// O(C^2 P^2 K (1 + C P)), only on frames without a track. Pose2Sim's personAssociation solves the same problem by
// trying every combination of one person per camera (O(P^C)); a cross-view residual against a pair triangulation is
// the same criterion without the combinatorics.
#pragma once

#include <mmc/camera/camera.hpp>
#include <mmc/core/error.hpp>
#include <mmc/core/types.hpp>
#include <mmc/triangulation/dlt.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace mmc::triangulation {

struct SubjectSelectionOptions {
  /// Keypoints with a lower confidence take no part in triangulating or scoring (Pose2Sim's default: 0.3).
  double confidence_threshold = 0.3;
  /// A person agrees with a reference skeleton when the median reprojection error over their common keypoints is
  /// below this (px; Pose2Sim's association threshold: 20 px) ...
  double max_reprojection_error_px = 20.0;
  /// ... or below this fraction of the person's size in the image (the diagonal of the bounding box of their
  /// confident keypoints), so that a near, large person in a high-resolution view (where a 2D detector's errors
  /// are larger in pixels) is not rejected. Another person a body width away is still several times farther.
  double max_relative_error = 0.05;
  /// Keypoints a person and a reference need in common to be compared.
  int min_common_keypoints = 4;
  /// How fast the subject's root may move (m/s) when re-acquired after a gap (uses the detections' fps; 30 fps is
  /// assumed when it is not set).
  double max_root_speed = 3.0;
  /// Slack on that distance (m): the root of a two-view candidate, from fewer keypoints, is not the full skeleton's.
  double root_tolerance = 0.3;
  /// After this many frames without the subject, any candidate may start a new track.
  int max_lost_frames = 60;
};

/// The subject's detections and which person was picked in each view.
struct SubjectSelection {
  /// frames x cameras x keypoints of the subject (the raw detections of the picked person; NaN, 0 where none).
  Detections detections;
  /// frames x cameras: index of the picked person in PeopleDetections::people[frame][camera], -1 for none.
  std::vector<int> person_index;
  /// frames x cameras: the picked person's median reprojection error against the subject's skeleton triangulated
  /// from the picked views (px), NaN for none.
  std::vector<double> error_px;
  /// frames: whether the frame kept the previous frame's track (true) or searched (false); false without a subject.
  std::vector<char> tracked;

  int person(int frame, int camera) const {
    return person_index[static_cast<std::size_t>(frame) * detections.numCameras() + camera];
  }
};

namespace detail {

/// One person's keypoints in one view, undistorted for the DLT (weight 0 below the confidence threshold), and the
/// diagonal of their bounding box (px).
struct UndistortedPerson {
  std::vector<ViewObservation> keypoints;
  double extent = 0.0;

  const ViewObservation& operator[](std::size_t k) const { return keypoints[k]; }
};

/// The undistorted pixel of a world point for P = K [R | t]; false when it is not in front of the camera.
inline bool projectUndistorted(const ProjectionMatrix& P, const Eigen::Vector3d& point, Eigen::Vector2d& uv) {
  const Eigen::Vector3d h = P.leftCols<3>() * point + P.col(3);
  if (!(h.z() > kMinDepth)) return false;
  uv = h.head<2>() / h.z();
  return true;
}

/// Median reprojection error (px) of a person against a skeleton, over the keypoints both have; +inf when fewer
/// than `min_common` are shared. `scratch` holds the errors.
inline double personError(const ProjectionMatrix& P, const std::vector<Eigen::Vector3d>& skeleton,
                          const UndistortedPerson& person, int min_common, std::vector<double>& scratch) {
  scratch.clear();
  for (std::size_t k = 0; k < skeleton.size(); ++k) {
    if (!(person[k].weight > 0.0) || !skeleton[k].allFinite()) continue;
    Eigen::Vector2d uv;
    if (!projectUndistorted(P, skeleton[k], uv)) continue;
    scratch.push_back(std::hypot(uv.x() - person[k].u, uv.y() - person[k].v));
  }
  if (static_cast<int>(scratch.size()) < std::max(1, min_common)) return std::numeric_limits<double>::infinity();
  const std::size_t middle = scratch.size() / 2;
  std::nth_element(scratch.begin(), scratch.begin() + middle, scratch.end());
  double median = scratch[middle];
  if (scratch.size() % 2 == 0) median = 0.5 * (median + *std::max_element(scratch.begin(), scratch.begin() + middle));
  return median;
}

/// The coordinate-wise median of a skeleton's finite keypoints (NaN when it has none).
inline Eigen::Vector3d skeletonRoot(const std::vector<Eigen::Vector3d>& skeleton) {
  Eigen::Vector3d root = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  std::vector<double> values;
  for (int axis = 0; axis < 3; ++axis) {
    values.clear();
    for (const Eigen::Vector3d& p : skeleton) {
      if (p.allFinite()) values.push_back(p(axis));
    }
    if (values.empty()) return root;
    const std::size_t middle = values.size() / 2;
    std::nth_element(values.begin(), values.begin() + middle, values.end());
    root(axis) = values[middle];
  }
  return root;
}

}  // namespace detail

/// Picks the subject in every frame and view of `people` (see the top of this file). Cameras are matched to the rig
/// by name (mmc::Error for a camera missing from the rig, or people with the wrong keypoint count).
/// `progress(frames_done, frames_total)` is called after each frame.
inline SubjectSelection selectSubject(const CameraRig& rig, const PeopleDetections& people,
                                      const SubjectSelectionOptions& options = {},
                                      const std::function<void(int, int)>& progress = {}) {
  const int num_frames = people.frames();
  const int num_cameras = people.numCameras();
  const int num_keypoints = people.numKeypoints();
  std::vector<const Camera*> cameras;
  std::vector<ProjectionMatrix> projections;
  for (const std::string& name : people.camera_names) {
    cameras.push_back(&rig.camera(name));
    projections.push_back(cameras.back()->projectionMatrix());
  }
  SubjectSelection selection;
  selection.detections = Detections(num_frames, people.camera_names, people.keypoint_names, people.fps);
  selection.person_index.assign(static_cast<std::size_t>(num_frames) * num_cameras, -1);
  selection.error_px.assign(static_cast<std::size_t>(num_frames) * num_cameras,
                            std::numeric_limits<double>::quiet_NaN());
  selection.tracked.assign(num_frames, 0);
  const double fps = people.fps > 0.0 ? people.fps : 30.0;
  const double inf = std::numeric_limits<double>::infinity();

  std::vector<Eigen::Vector3d> reference;           // the previous frame's skeleton (empty: no track)
  std::vector<Eigen::Vector3d> previous_reference;  // the one before, when both frames were tracked or found
  Eigen::Vector3d last_root = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  int frames_since_seen = std::numeric_limits<int>::max() / 2;
  std::vector<double> scratch;
  DltOptions dlt_options;
  dlt_options.min_weight = options.confidence_threshold;

  for (int f = 0; f < num_frames; ++f) {
    check(static_cast<int>(people.people[f].size()) == num_cameras, "selectSubject", "frame ", f, ": expected ",
          num_cameras, " cameras, got ", people.people[f].size());
    // Undistort everyone.
    std::vector<std::vector<detail::UndistortedPerson>> seen(num_cameras);
    for (int c = 0; c < num_cameras; ++c) {
      for (const PeopleDetections::Person& person : people.people[f][c]) {
        check(person.rows() == num_keypoints, "selectSubject", "frame ", f, ", camera '", people.camera_names[c],
              "': a person has ", person.rows(), " keypoints, expected ", num_keypoints);
        detail::UndistortedPerson undistorted;
        undistorted.keypoints.resize(num_keypoints);
        Eigen::Vector2d low = Eigen::Vector2d::Constant(inf), high = Eigen::Vector2d::Constant(-inf);
        for (int k = 0; k < num_keypoints; ++k) {
          const double confidence = person(k, 2);
          if (!(confidence >= options.confidence_threshold)) continue;
          ViewObservation& observation = undistorted.keypoints[k];
          observation = undistortObservation(*cameras[c], person(k, 0), person(k, 1), confidence);
          if (!(observation.weight > 0.0)) continue;
          low = low.cwiseMin(Eigen::Vector2d(observation.u, observation.v));
          high = high.cwiseMax(Eigen::Vector2d(observation.u, observation.v));
        }
        if ((high - low).allFinite()) undistorted.extent = (high - low).norm();
        seen[c].push_back(std::move(undistorted));
      }
    }
    // The best person of each view against a skeleton; returns the number of agreeing views and their mean error.
    std::vector<int> picked(num_cameras);
    std::vector<double> picked_error(num_cameras);
    const auto assign = [&](const std::vector<Eigen::Vector3d>& skeleton, std::vector<int>& pick,
                            std::vector<double>& error, double& mean_error) {
      int agreeing = 0;
      double sum = 0.0;
      for (int c = 0; c < num_cameras; ++c) {
        pick[c] = -1;
        error[c] = inf;
        for (std::size_t p = 0; p < seen[c].size(); ++p) {
          const double e =
              detail::personError(projections[c], skeleton, seen[c][p], options.min_common_keypoints, scratch);
          if (e < error[c]) error[c] = e, pick[c] = static_cast<int>(p);
        }
        const double threshold =
            pick[c] < 0 ? 0.0
                        : std::max(options.max_reprojection_error_px, options.max_relative_error * seen[c][pick[c]].extent);
        if (pick[c] >= 0 && error[c] < threshold) {
          ++agreeing;
          sum += error[c];
        } else {
          pick[c] = -1;
        }
      }
      mean_error = agreeing > 0 ? sum / agreeing : inf;
      return agreeing;
    };
    // A skeleton from the given person (or -1) in each view.
    const auto triangulateSkeleton = [&](const std::vector<int>& pick) {
      std::vector<Eigen::Vector3d> skeleton(num_keypoints,
                                            Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()));
      std::vector<ViewObservation> views(num_cameras);
      for (int k = 0; k < num_keypoints; ++k) {
        for (int c = 0; c < num_cameras; ++c) views[c] = pick[c] >= 0 ? seen[c][pick[c]][k] : ViewObservation{};
        const TriangulatedPoint point = triangulateDlt(projections.data(), views.data(), num_cameras, dlt_options);
        if (point.ok()) skeleton[k] = point.point_in_world;
      }
      return skeleton;
    };

    bool found = false;
    double mean_error = inf;
    if (!reference.empty() && frames_since_seen == 1) {  // 1. tracking, from a constant-velocity prediction
      std::vector<Eigen::Vector3d> predicted = reference;
      if (previous_reference.size() == reference.size()) {
        for (std::size_t k = 0; k < predicted.size(); ++k) {
          const Eigen::Vector3d extrapolated = 2.0 * reference[k] - previous_reference[k];
          if (extrapolated.allFinite()) predicted[k] = extrapolated;
        }
      }
      found = assign(predicted, picked, picked_error, mean_error) >= 2;
      selection.tracked[f] = found;
    }
    if (!found) {  // 2. search
      const double max_jump = options.max_root_speed * frames_since_seen / fps + options.root_tolerance;
      const bool gated = last_root.allFinite() && frames_since_seen <= options.max_lost_frames;
      int best_agreeing = 1;
      double best_error = inf;
      std::vector<int> pick(num_cameras), pair(num_cameras, -1);
      std::vector<double> error(num_cameras);
      for (int a = 0; a < num_cameras; ++a) {
        for (int b = a + 1; b < num_cameras; ++b) {
          for (std::size_t i = 0; i < seen[a].size(); ++i) {
            for (std::size_t j = 0; j < seen[b].size(); ++j) {
              std::fill(pair.begin(), pair.end(), -1);
              pair[a] = static_cast<int>(i);
              pair[b] = static_cast<int>(j);
              const std::vector<Eigen::Vector3d> candidate = triangulateSkeleton(pair);
              if (gated) {
                const Eigen::Vector3d root = detail::skeletonRoot(candidate);
                if (!root.allFinite() || (root - last_root).norm() > max_jump) continue;
              }
              double candidate_error;
              const int agreeing = assign(candidate, pick, error, candidate_error);
              if (agreeing > best_agreeing || (agreeing == best_agreeing && candidate_error < best_error)) {
                best_agreeing = agreeing;
                best_error = candidate_error;
                picked = pick;
                picked_error = error;
                found = true;
              }
            }
          }
        }
      }
    }

    if (found) {
      // 3. The subject's skeleton from the picked views, and each view's error against it.
      previous_reference = frames_since_seen == 1 ? reference : std::vector<Eigen::Vector3d>{};
      reference = triangulateSkeleton(picked);
      for (int c = 0; c < num_cameras; ++c) {
        if (picked[c] >= 0) {
          picked_error[c] = detail::personError(projections[c], reference, seen[c][picked[c]],
                                                options.min_common_keypoints, scratch);
        }
      }
      const Eigen::Vector3d root = detail::skeletonRoot(reference);
      if (root.allFinite()) last_root = root;
      frames_since_seen = 1;
      for (int c = 0; c < num_cameras; ++c) {
        if (picked[c] < 0) continue;
        const std::size_t index = static_cast<std::size_t>(f) * num_cameras + c;
        selection.person_index[index] = picked[c];
        selection.error_px[index] = picked_error[c];
        const PeopleDetections::Person& person = people.people[f][c][picked[c]];
        for (int k = 0; k < num_keypoints; ++k) {
          selection.detections.set(f, c, k, person(k, 0), person(k, 1), person(k, 2));
        }
      }
    } else {
      reference.clear();
      previous_reference.clear();
      ++frames_since_seen;
    }
    if (progress) progress(f + 1, num_frames);
  }
  return selection;
}

}  // namespace mmc::triangulation
