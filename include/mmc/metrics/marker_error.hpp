// Marker error: the distance between reconstructed 3D keypoints and the fitted model's markers, as the paper's mean
// distance and as the published pipeline's code reports it (per-marker RMSE, then the mean over markers).
#pragma once

#include <mmc/core/types.hpp>
#include <mmc/metrics/common.hpp>

#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

namespace mmc::metrics {

/// Mean Euclidean distance (mm) per keypoint and over all points.
struct MarkerError {
  std::vector<std::string> keypoint_names;  ///< the keypoints that have a model marker, in keypoint order
  std::vector<Statistic> per_keypoint_mm;   ///< mean distance (mm) of each, with its point count
  std::vector<Statistic> per_keypoint_rmse_mm;  ///< sqrt(mean distance^2) (mm) of each, with its point count
  /// Mean over all valid (frame, keypoint) points pooled, so keypoints seen in more frames weigh more (not the
  /// mean of per_keypoint_mm).
  Statistic overall_mm;
  /// The seed's marker error (nimblephysics' per-marker RMSE, then the mean over the markers that have a point):
  /// every marker weighs the same, however many frames it is seen in. count = markers averaged.
  Statistic mean_marker_rmse_mm;
  std::size_t skipped = 0;  ///< points left out: keypoint or model marker NaN, or keypoint confidence <= 0
};

/// Marker error (Cotton et al. 2023): mean |keypoint - model marker| in mm, where `keypoints` are 3D keypoint
/// trajectories (m) and `model_markers` the model's markers (m, e.g. modelMarkerTrajectories), paired by
/// `keypoint_to_marker` or by equal names when the map is empty. A point counts when both positions are finite and
/// the keypoint's confidence is > 0 (the model markers' confidence is ignored). Frame counts must match.
inline MarkerError markerError(const MarkerTrajectories& keypoints, const MarkerTrajectories& model_markers,
                               const KeypointMarkerMap& keypoint_to_marker = {}) {
  const std::string where = "metrics::markerError";
  check(keypoints.frames == model_markers.frames, where, "the keypoints have ", keypoints.frames,
        " frames but the model markers ", model_markers.frames);
  const auto pairs = detail::matchNames(keypoints.marker_names, model_markers.marker_names, keypoint_to_marker,
                                        where);
  MarkerError result;
  double total = 0.0, rmse_sum = 0.0;
  std::size_t total_count = 0, rmse_count = 0;
  for (const auto& [k, m] : pairs) {
    double sum = 0.0, sum_sq = 0.0;
    std::size_t count = 0;
    for (int f = 0; f < keypoints.frames; ++f) {
      const auto p = keypoints.point(f, k);
      const auto model = model_markers.point(f, m);
      if (!p.allFinite() || !model.allFinite() || !(keypoints.pointConfidence(f, k) > 0.0)) {
        ++result.skipped;
        continue;
      }
      const double d = 1000.0 * (p - model).norm();
      sum += d;
      sum_sq += d * d;
      ++count;
    }
    result.keypoint_names.push_back(keypoints.marker_names[k]);
    result.per_keypoint_mm.push_back(Statistic::of(count ? sum / static_cast<double>(count) : kNaN, count));
    const double rmse = count ? std::sqrt(sum_sq / static_cast<double>(count)) : kNaN;
    result.per_keypoint_rmse_mm.push_back(Statistic::of(rmse, count));
    if (count) {
      rmse_sum += rmse;
      ++rmse_count;
    }
    total += sum;
    total_count += count;
  }
  result.overall_mm = Statistic::of(total_count ? total / static_cast<double>(total_count) : kNaN, total_count);
  result.mean_marker_rmse_mm = Statistic::of(rmse_count ? rmse_sum / static_cast<double>(rmse_count) : kNaN, rmse_count);
  return result;
}

}  // namespace mmc::metrics
