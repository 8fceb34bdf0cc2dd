// Keypoint confidence from test-time augmentation (TTA): how much K augmented 3D estimates of a keypoint disagree.
//
// The published pipeline runs MeTRAbs with 10 augmentations per image and turns their spread into the keypoint
// confidence that weights triangulation and reconstruction (PosePipeline, pose_pipeline/wrappers/bridging.py:
// scale_align, point_stdev, noise_to_conf; pose_pipeline/utils/keypoints.py: keypoints_filter_clipped_image):
//   1. scale alignment: each augmented pose p_k (joints x 3) is scaled by sqrt(mean_k m_k / m_k), m_k the mean of its
//      squared coordinates over joints and axes, so that poses differing only in overall scale agree;
//   2. sigma of a joint = sqrt(sum over the axes of the population variance over the K estimates) = the RMS distance
//      of the estimates to their mean (the two definitions coincide; it is also the norm of the per-axis standard
//      deviations). The pipeline works in mm; here sigma is in m;
//   3. confidence = 1 / (1 + exp((sigma - 200 mm) / 50 mm)): 0.5 at 200 mm, 0.73 at 150 mm, 0.98 at 0;
//   4. confidence = 0 for a keypoint outside the image: u <= 0, u >= width, v <= 0, v >= height, or NaN.
// A NaN estimate gives sigma NaN and confidence 0 (missing data never becomes a number here).
#pragma once

#include <mmc/core/error.hpp>

#include <Eigen/Core>

#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

namespace mmc::triangulation {

/// One augmented pose estimate: joints x 3 (m, in the estimator's camera frame).
using AugmentedPose = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

struct TtaConfidenceOptions {
  double half_confidence_noise = 0.200;  ///< sigma at which the confidence is 0.5 (m; pipeline: 200 mm)
  double sharpness = 0.050;              ///< the logistic's scale (m; pipeline: 50 mm)
  bool scale_align = true;               ///< align the augmented poses' scales first (pipeline: yes)
};

/// sigma of K estimates of one point: the RMS distance to their mean, sqrt(mean_k |x_k - mean|^2) (m). NaN for no
/// estimates or a NaN among them; 0 for one estimate.
inline double augmentationNoise(const Eigen::Vector3d* estimates, int count) {
  if (count <= 0) return std::numeric_limits<double>::quiet_NaN();
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int k = 0; k < count; ++k) mean += estimates[k];
  mean /= count;
  double sum_squared = 0.0;
  for (int k = 0; k < count; ++k) sum_squared += (estimates[k] - mean).squaredNorm();
  return std::sqrt(sum_squared / count);
}

inline double augmentationNoise(const std::vector<Eigen::Vector3d>& estimates) {
  return augmentationNoise(estimates.data(), static_cast<int>(estimates.size()));
}

/// The pipeline's scale alignment of K augmented poses (step 1 above). All poses must have the same joint count.
inline std::vector<AugmentedPose> scaleAlignPoses(const std::vector<AugmentedPose>& poses) {
  std::vector<AugmentedPose> aligned = poses;
  if (poses.empty()) return aligned;
  std::vector<double> mean_square(poses.size());
  double mean_of_mean_squares = 0.0;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    check(poses[k].rows() == poses[0].rows(), "scaleAlignPoses", "augmentation ", k, " has ", poses[k].rows(),
          " joints, augmentation 0 has ", poses[0].rows());
    mean_square[k] = poses[k].rows() > 0 ? poses[k].squaredNorm() / static_cast<double>(poses[k].size()) : 0.0;
    mean_of_mean_squares += mean_square[k];
  }
  mean_of_mean_squares /= static_cast<double>(poses.size());
  for (std::size_t k = 0; k < poses.size(); ++k) {
    if (mean_square[k] > 0.0) aligned[k] *= std::sqrt(mean_of_mean_squares / mean_square[k]);
  }
  return aligned;
}

/// sigma of every joint of K augmented poses (steps 1-2 above), one value per joint (m).
inline std::vector<double> poseAugmentationNoise(const std::vector<AugmentedPose>& poses, bool scale_align = true) {
  if (poses.empty()) return {};
  const std::vector<AugmentedPose> aligned = scale_align ? scaleAlignPoses(poses) : poses;
  const int num_joints = static_cast<int>(aligned[0].rows());
  std::vector<double> noise(num_joints);
  std::vector<Eigen::Vector3d> estimates(aligned.size());
  for (int j = 0; j < num_joints; ++j) {
    for (std::size_t k = 0; k < aligned.size(); ++k) {
      check(aligned[k].rows() == num_joints, "poseAugmentationNoise", "augmentation ", k, " has ", aligned[k].rows(),
            " joints, augmentation 0 has ", num_joints);
      estimates[k] = aligned[k].row(j).transpose();
    }
    noise[j] = augmentationNoise(estimates);
  }
  return noise;
}

/// 1 / (1 + exp((sigma - half) / sharpness)) (step 3 above); 0 for a NaN sigma.
inline double confidenceFromNoise(double sigma, const TtaConfidenceOptions& options = {}) {
  if (std::isnan(sigma)) return 0.0;
  return 1.0 / (1.0 + std::exp((sigma - options.half_confidence_noise) / options.sharpness));
}

/// Whether a pixel is inside the image as the pipeline tests it: 0 < u < width and 0 < v < height (step 4 above).
inline bool insideImage(double u, double v, int width, int height) {
  return u > 0.0 && u < width && v > 0.0 && v < height;
}

/// The TTA confidence of every joint of one detection: confidenceFromNoise() of its sigma over the K augmented
/// poses, or 0 when its 2D keypoint (joints x 2, px; e.g. the mean of the augmentations' 2D estimates) is outside a
/// width x height image.
inline std::vector<double> ttaKeypointConfidence(const std::vector<AugmentedPose>& poses,
                                                 const Eigen::Matrix<double, Eigen::Dynamic, 2>& keypoints_2d,
                                                 int width, int height, const TtaConfidenceOptions& options = {}) {
  const std::vector<double> noise = poseAugmentationNoise(poses, options.scale_align);
  check(static_cast<Eigen::Index>(noise.size()) == keypoints_2d.rows(), "ttaKeypointConfidence", "expected ",
        noise.size(), " 2D keypoints (one per joint of the poses), got ", keypoints_2d.rows());
  std::vector<double> confidence(noise.size());
  for (std::size_t j = 0; j < noise.size(); ++j) {
    const bool inside = insideImage(keypoints_2d(j, 0), keypoints_2d(j, 1), width, height);
    confidence[j] = inside ? confidenceFromNoise(noise[j], options) : 0.0;
  }
  return confidence;
}

}  // namespace mmc::triangulation
