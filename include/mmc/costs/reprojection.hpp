// The reprojection cost functors: the pixel error of a world point, or of a point on a rigid board, seen by a camera.
//
// Shaped as Ceres' examples/snavely_reprojection_error.h, templated on a camera-model policy (camera_models.hpp), so
// calibration, triangulation and fitting use the one camera model. Parameter blocks:
//   camera_from_world [6]: angle-axis (Rodrigues vector, as OpenCV and anipose) then translation (m): x_cam = R X + t
//   intrinsics [CameraModel::kNumParams]: [fx, fy, cx, cy, distortion...] (px; the policy's layout)
//   point_in_world [3] (m)                        -- ReprojectionError
//   world_from_board [6]: angle-axis, translation -- BoardReprojectionError (the board point is a constant)
// Residuals: weight * (projected - observed), in pixels; false (no residual) when the point is not in front of the
// camera. Robust losses are applied where the problem is assembled, not here.
#pragma once

#include <mmc/camera/camera.hpp>
#include <mmc/core/error.hpp>

#include <ceres/autodiff_cost_function.h>
#include <ceres/rotation.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <cmath>

namespace mmc::costs {

/// Size of a rigid-transform parameter block: angle-axis (3) then translation (3).
inline constexpr int kPoseBlockSize = 6;

/// The [angle-axis, translation] block of a rigid transform (angle-axis as rodriguesFromRotation()).
inline std::array<double, kPoseBlockSize> poseBlockFromIsometry(const Eigen::Isometry3d& a_from_b) {
  const Eigen::Vector3d rodrigues = rodriguesFromRotation(a_from_b.rotation());
  const Eigen::Vector3d& t = a_from_b.translation();
  return {rodrigues.x(), rodrigues.y(), rodrigues.z(), t.x(), t.y(), t.z()};
}

/// The rigid transform of an [angle-axis, translation] block.
inline Eigen::Isometry3d isometryFromPoseBlock(const double* pose) {
  Eigen::Isometry3d a_from_b = Eigen::Isometry3d::Identity();
  a_from_b.linear() = rotationFromRodrigues(Eigen::Vector3d(pose[0], pose[1], pose[2]));
  a_from_b.translation() = Eigen::Vector3d(pose[3], pose[4], pose[5]);
  return a_from_b;
}

/// weight * (project(camera_from_world * point_in_world) - observed): the core both functors share.
template <typename CameraModel, typename T>
bool reprojectionResidual(const T* camera_from_world, const T* intrinsics, const T* point_in_world,
                          const double* observed_uv, double weight, T* residuals) {
  T point_in_camera[3];
  ceres::AngleAxisRotatePoint(camera_from_world, point_in_world, point_in_camera);  // Taylor branch at angle 0
  point_in_camera[0] += camera_from_world[3];
  point_in_camera[1] += camera_from_world[4];
  point_in_camera[2] += camera_from_world[5];
  T uv[2];
  if (!CameraModel::project(intrinsics, point_in_camera, uv)) return false;
  residuals[0] = T(weight) * (uv[0] - T(observed_uv[0]));
  residuals[1] = T(weight) * (uv[1] - T(observed_uv[1]));
  return true;
}

namespace detail {
inline void checkObservation(const Eigen::Vector2d& observed_uv, double weight, const char* functor) {
  check(observed_uv.allFinite(), functor, "expected a finite observed pixel, got [", observed_uv.transpose(), "]");
  check(std::isfinite(weight) && weight >= 0.0, functor, "expected a finite weight >= 0, got ", weight);
}
}  // namespace detail

/// Pixel error of a world point: blocks camera_from_world [6], intrinsics [kNumParams], point_in_world [3].
/// `weight` scales both residuals (e.g. a keypoint confidence); the constructor throws mmc::Error on a non-finite
/// pixel or a negative or non-finite weight.
template <typename CameraModel>
struct ReprojectionError {
  static constexpr int kNumResiduals = 2;
  static constexpr int kIntrinsicsSize = CameraModel::kNumParams;
  static constexpr int kPointSize = 3;

  explicit ReprojectionError(const Eigen::Vector2d& observed_uv, double weight = 1.0)
      : observed_uv_{observed_uv.x(), observed_uv.y()}, weight_(weight) {
    detail::checkObservation(observed_uv, weight, "ReprojectionError");
  }

  template <typename T>
  bool operator()(const T* const camera_from_world, const T* const intrinsics, const T* const point_in_world,
                  T* residuals) const {
    return reprojectionResidual<CameraModel>(camera_from_world, intrinsics, point_in_world, observed_uv_, weight_,
                                             residuals);
  }

  /// Factory to hide the construction of the CostFunction object from the client code.
  static ceres::CostFunction* Create(const Eigen::Vector2d& observed_uv, double weight = 1.0) {
    return new ceres::AutoDiffCostFunction<ReprojectionError, kNumResiduals, kPoseBlockSize, kIntrinsicsSize,
                                           kPointSize>(new ReprojectionError(observed_uv, weight));
  }

 private:
  double observed_uv_[2];
  double weight_;
};

/// Pixel error of a known point on a rigid board (a calibration target): blocks camera_from_world [6], intrinsics
/// [kNumParams], world_from_board [6]; point_in_world = world_from_board * point_in_board. With camera_from_world
/// held constant at the identity, world_from_board is the board's pose in the camera (PnP). Throws mmc::Error as
/// ReprojectionError, and on a non-finite board point.
template <typename CameraModel>
struct BoardReprojectionError {
  static constexpr int kNumResiduals = 2;
  static constexpr int kIntrinsicsSize = CameraModel::kNumParams;

  BoardReprojectionError(const Eigen::Vector2d& observed_uv, const Eigen::Vector3d& point_in_board,
                         double weight = 1.0)
      : observed_uv_{observed_uv.x(), observed_uv.y()},
        point_in_board_{point_in_board.x(), point_in_board.y(), point_in_board.z()},
        weight_(weight) {
    detail::checkObservation(observed_uv, weight, "BoardReprojectionError");
    check(point_in_board.allFinite(), "BoardReprojectionError", "expected a finite board point, got [",
          point_in_board.transpose(), "]");
  }

  template <typename T>
  bool operator()(const T* const camera_from_world, const T* const intrinsics, const T* const world_from_board,
                  T* residuals) const {
    const T point_in_board[3] = {T(point_in_board_[0]), T(point_in_board_[1]), T(point_in_board_[2])};
    T point_in_world[3];
    ceres::AngleAxisRotatePoint(world_from_board, point_in_board, point_in_world);
    point_in_world[0] += world_from_board[3];
    point_in_world[1] += world_from_board[4];
    point_in_world[2] += world_from_board[5];
    return reprojectionResidual<CameraModel>(camera_from_world, intrinsics, point_in_world, observed_uv_, weight_,
                                             residuals);
  }

  /// Factory to hide the construction of the CostFunction object from the client code.
  static ceres::CostFunction* Create(const Eigen::Vector2d& observed_uv, const Eigen::Vector3d& point_in_board,
                                     double weight = 1.0) {
    return new ceres::AutoDiffCostFunction<BoardReprojectionError, kNumResiduals, kPoseBlockSize, kIntrinsicsSize,
                                           kPoseBlockSize>(
        new BoardReprojectionError(observed_uv, point_in_board, weight));
  }

 private:
  double observed_uv_[2];
  double point_in_board_[3];
  double weight_;
};

}  // namespace mmc::costs
