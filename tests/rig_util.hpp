// Synthetic camera rigs for tests: cameras looking at a point, and a ring of them around a capture volume.
#pragma once

#include <mmc/camera/camera.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>
#include <string>
#include <vector>

namespace mmc::test {

/// Distortion coefficients of camera `index` of a test rig (a few percent apart per camera).
inline std::vector<double> distortionFor(CameraModelKind kind, int index) {
  const double jitter = 1.0 + 0.1 * index;
  switch (kind) {
    case CameraModelKind::BrownConrady: return {-0.28 * jitter, 0.09, 0.0012, -0.0007, -0.015};
    case CameraModelKind::BrownConradyK1: return {-0.22 * jitter};
    case CameraModelKind::Fisheye: return {0.05 * jitter, -0.012, 0.003, -0.0006};
  }
  return {};
}

/// A camera at `center_in_world` looking at `target` (Z-up world; image y points down, towards -Z).
inline Camera lookAt(const std::string& name, CameraModelKind kind, int index, const Eigen::Vector3d& center_in_world,
              const Eigen::Vector3d& target, double focal) {
  const Eigen::Vector3d z = (target - center_in_world).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d camera_from_world_rotation;
  camera_from_world_rotation << x.transpose(), y.transpose(), z.transpose();
  const Eigen::Vector3d translation = -camera_from_world_rotation * center_in_world;
  const CameraIntrinsics intrinsics{focal, focal * 1.002, 960.0 + 7.0 * index, 540.0 - 5.0 * index};
  return Camera(name, 1920, 1080, kind, intrinsics, distortionFor(kind, index), camera_from_world_rotation,
                translation);
}

/// `num_cameras` cameras on a ring of radius 4 m around (0, 0, 1), at heights 1.2-2.6 m.
inline CameraRig ringRig(int num_cameras, CameraModelKind kind = CameraModelKind::BrownConrady) {
  CameraRig rig;
  const double kPi = 3.14159265358979323846;
  for (int i = 0; i < num_cameras; ++i) {
    const double angle = 2.0 * kPi * i / num_cameras + 0.1;
    const Eigen::Vector3d center(4.0 * std::cos(angle), 4.0 * std::sin(angle), 1.2 + 1.4 * ((i * 7) % 5) / 4.0);
    rig.add(lookAt("cam" + std::to_string(i), kind, i, center, Eigen::Vector3d(0.0, 0.0, 1.0), 1100.0 + 20.0 * i));
  }
  return rig;
}

}  // namespace mmc::test
