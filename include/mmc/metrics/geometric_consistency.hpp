// Geometric consistency GC_d: how many confident 2D detections the fitted model's markers reproject onto.
#pragma once

#include <mmc/camera/camera.hpp>
#include <mmc/camera/valid_projection.hpp>
#include <mmc/core/types.hpp>
#include <mmc/metrics/common.hpp>

#include <Eigen/Core>

#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

namespace mmc::metrics {

/// Options of geometricConsistency(): lambda and the thresholds d (px).
struct GeometricConsistencyOptions {
  /// lambda: a detection is counted when its confidence is >= this (the seed's `keypoint_conf >= c`; the paper says
  /// "above"; the two differ only on ties).
  double min_confidence = 0.5;
  /// d (px): a detection is consistent when |reprojection - detection| < d (strict, as the seed).
  std::vector<double> thresholds_px = {5.0, 10.0, 20.0, 50.0};
};

/// GC_d for each threshold d. `fraction[i]` = within[i] / detections.
struct GeometricConsistency {
  std::vector<double> thresholds_px;
  std::vector<std::size_t> within;  ///< per threshold: detections whose reprojected marker lies within d
  std::vector<double> fraction;     ///< per threshold; NaN when detections == 0
  std::size_t detections = 0;       ///< confident detections of keypoints that have a model marker (denominator)
  /// Of those, the ones counted as misses at every d because no reprojection exists: the model marker is NaN or
  /// not in front of the camera or beyond the fold of its distortion (projectValid() is false: such a marker is
  /// not seen where it projects), or the detection's (u, v) is not finite.
  std::size_t unprojectable = 0;
  std::size_t keypoints_matched = 0;  ///< keypoints that have a model marker
  bool valid = false;                 ///< detections > 0

  /// The fraction for threshold d (one of thresholds_px); mmc::Error if d was not computed.
  double at(double d) const {
    for (std::size_t i = 0; i < thresholds_px.size(); ++i)
      if (thresholds_px[i] == d) return fraction[i];
    throw Error("GeometricConsistency::at", str("threshold ", d, " px was not computed"));
  }
};

/// GC_d (Cotton et al. 2023): the fraction of detections with confidence >= lambda whose model marker, projected
/// with the rig, lies within d pixels. `model_markers` are the model's marker world positions per frame (metres,
/// e.g. from modelMarkerTrajectories); keypoints are paired with markers by `keypoint_to_marker`, or by equal names
/// when the map is empty (keypoints without a marker are left out of the denominator). Cameras are matched by name
/// between the detections and the rig. Detections and markers must have the same number of frames.
/// Differences from the seed (fit_quality.reprojection_quality): the seed reads GC_5 off a threshold grid
/// linspace(0, 200, 200), i.e. at 5.025 px (10.05, 20.1, 50.25); here d is exact. Misses are counted as in the seed
/// (a NaN distance compares false), and points behind a camera are misses here where the seed projects them anyway.
inline GeometricConsistency geometricConsistency(const CameraRig& rig, const Detections& detections,
                                                 const MarkerTrajectories& model_markers,
                                                 const KeypointMarkerMap& keypoint_to_marker = {},
                                                 const GeometricConsistencyOptions& options = {}) {
  const std::string where = "metrics::geometricConsistency";
  check(detections.frames == model_markers.frames, where, "the detections have ", detections.frames,
        " frames but the model markers ", model_markers.frames);
  for (double d : options.thresholds_px) check(d > 0.0, where, "thresholds must be positive, got ", d);
  const auto pairs = detail::matchNames(detections.keypoint_names, model_markers.marker_names, keypoint_to_marker,
                                        where);
  std::vector<const Camera*> cameras;
  for (const std::string& name : detections.camera_names) cameras.push_back(&rig.camera(name));

  GeometricConsistency result;
  result.thresholds_px = options.thresholds_px;
  result.within.assign(options.thresholds_px.size(), 0);
  result.keypoints_matched = pairs.size();
  for (int f = 0; f < detections.frames; ++f) {
    for (int c = 0; c < detections.numCameras(); ++c) {
      for (const auto& [k, m] : pairs) {
        if (!(detections.confidence(f, c, k) >= options.min_confidence)) continue;
        ++result.detections;
        const Eigen::Vector2d observed(detections.u(f, c, k), detections.v(f, c, k));
        const Eigen::Vector3d p_in_world = model_markers.point(f, m);
        Eigen::Vector2d uv;
        if (!observed.allFinite() || !p_in_world.allFinite() || !projectValid(*cameras[c], p_in_world, uv)) {
          ++result.unprojectable;
          continue;
        }
        const double distance = (uv - observed).norm();
        for (std::size_t i = 0; i < options.thresholds_px.size(); ++i)
          if (distance < options.thresholds_px[i]) ++result.within[i];
      }
    }
  }
  result.valid = result.detections > 0;
  for (std::size_t w : result.within)
    result.fraction.push_back(result.valid ? static_cast<double>(w) / static_cast<double>(result.detections) : kNaN);
  return result;
}

}  // namespace mmc::metrics
