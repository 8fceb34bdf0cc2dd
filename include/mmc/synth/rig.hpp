// The synthetic gait lab's room and camera rig: a 7.4 m x 8 m room, a walkway along its diagonal, and 10 (or 8)
// machine-vision cameras on the walls at 2-2.5 m aimed at the walkway, lenses from 4.4 mm to 12 mm, k1 distortion.
//
// World frame: origin at the room's centre on the floor, X along the 7.4 m walls, Y along the 8 m walls, Z up (m).
#pragma once

#include <mmc/camera/camera.hpp>
#include <mmc/camera/valid_projection.hpp>
#include <mmc/core/error.hpp>
#include <mmc/synth/gait.hpp>
#include <mmc/synth/random.hpp>

#include <Eigen/Core>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace mmc::synth {

/// The room: floor from (-width / 2, -depth / 2) to (width / 2, depth / 2), m.
struct RoomConfig {
  double width = 7.4;            ///< along X (m)
  double depth = 8.0;            ///< along Y (m)
  double walkway_margin = 0.4;   ///< m kept free at each end of the diagonal (pelvis path)
};

/// The walkway: the room's diagonal from the (-x, -y) corner to the (+x, +y) corner, shortened by the margin at
/// both ends (10.1 m of the 10.9 m diagonal by default).
inline WalkPath walkwayPath(const RoomConfig& room) {
  const Eigen::Vector2d a(-room.width / 2, -room.depth / 2), b(room.width / 2, room.depth / 2);
  const Eigen::Vector2d u = (b - a).normalized();
  WalkPath path;
  path.start = a + room.walkway_margin * u;
  path.end = b - room.walkway_margin * u;
  return path;
}

/// The camera hardware and layout knobs. The default sensor is 2048 x 1536 px with 3.45 um pixels (a 1/1.8" Sony
/// IMX252, as in FLIR Blackfly S BFS-PGE-31S4, the kind of GigE camera the published pipeline used), 30 fps.
/// Ranges (validate() in world.hpp) after each knob.
struct RigConfig {
  int cameras = 10;                 ///< 10, or 8 (the two wide near-end cameras left out); 1-10: the first ones
  int image_width = 2048;           ///< px, 64-16384
  int image_height = 1536;          ///< px, 64-16384
  double pixel_size = 3.45e-6;      ///< m, 0.5-20 um
  double fps = 30.0;                ///< 1-1000
  /// Radial distortion k1 (normalised coordinates) by focal length: k1 = k1_at_4mm4 * (4.4 mm / f), a barrel
  /// distortion of a few per cent at the image corners, more for wide lenses. -0.5 to 0.5.
  double k1_at_4mm4 = -0.12;
  double principal_point_sd = 8.0;  ///< px, 0-100, random offset of the principal point from the image centre
  double mount_jitter = 0.03;       ///< m, 0-0.3, random displacement of each mount and aim point
};

/// One camera's place in the room: where it hangs, where it looks, its lens.
struct CameraMount {
  std::string name;
  Eigen::Vector3d position;  ///< m, world
  Eigen::Vector3d target;    ///< m, world point on the optical axis
  double focal_length;       ///< m
};

/// The nominal layout for a room (relative to its size): two narrow (12 mm) lenses in the walkway's end corners
/// looking down its length, two 8 mm in the other corners looking across its middle, four 6 mm at the wall centres,
/// two wide 4.4 mm on the long walls near the walkway's ends. `cameras` takes the first ones: 10 is the full rig, 8
/// the variant without the two wide cameras (fewer for quick tests).
inline std::vector<CameraMount> nominalCameraMounts(const RoomConfig& room, int cameras) {
  check(cameras >= 1 && cameras <= 10, "nominalCameraMounts", "expected 1 to 10 cameras, got ", cameras);
  const double hx = room.width / 2 - 0.1, hy = room.depth / 2 - 0.1;  // mounts 10 cm from the walls
  const double sx = room.width / 7.4, sy = room.depth / 8.0;
  auto p = [](double x, double y, double z) { return Eigen::Vector3d(x, y, z); };
  std::vector<CameraMount> mounts = {
      {"cam01", p(-hx, -hy, 2.50), p(1.3 * sx, 1.4 * sy, 0.9), 12e-3},   // walkway start corner, looks down it
      {"cam02", p(hx, hy, 2.50), p(-1.3 * sx, -1.4 * sy, 0.9), 12e-3},   // walkway end corner, looks back
      {"cam03", p(hx, -hy, 2.40), p(0.0, 0.0, 0.9), 8e-3},               // side corners, across the middle
      {"cam04", p(-hx, hy, 2.40), p(0.0, 0.0, 0.9), 8e-3},
      {"cam05", p(0.0, -hy, 2.20), p(-1.5 * sx, -1.6 * sy, 0.9), 6e-3},  // wall centres
      {"cam06", p(0.0, hy, 2.20), p(2.2 * sx, 2.4 * sy, 0.9), 6e-3},
      {"cam07", p(hx, 0.0, 2.10), p(1.5 * sx, 1.6 * sy, 0.9), 6e-3},
      {"cam08", p(-hx, 0.0, 2.10), p(-2.2 * sx, -2.4 * sy, 0.9), 6e-3},
      {"cam09", p(-0.3 * room.width, -hy, 2.00), p(-2.1 * sx, -2.3 * sy, 0.9), 4.4e-3},  // wide, near the ends
      {"cam10", p(0.3 * room.width, hy, 2.00), p(2.1 * sx, 2.3 * sy, 0.9), 4.4e-3},
  };
  mounts.resize(static_cast<std::size_t>(cameras));
  return mounts;
}

/// camera_from_world rotation of a camera at `position` looking at `target` with a level horizon (camera x right,
/// y down, z forward, as OpenCV).
inline Eigen::Matrix3d lookAtRotation(const Eigen::Vector3d& position, const Eigen::Vector3d& target) {
  const Eigen::Vector3d forward = (target - position).normalized();
  Eigen::Vector3d right = forward.cross(Eigen::Vector3d::UnitZ());
  check(right.norm() > 1e-6, "lookAtRotation", "the camera looks straight up or down");
  right.normalize();
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Matrix3d R;
  R.row(0) = right.transpose();
  R.row(1) = down.transpose();
  R.row(2) = forward.transpose();
  return R;
}

/// The rig: the nominal mounts with a small random displacement of mounts and aim points (mount_jitter), the focal
/// length in pixels f / pixel_size, the principal point near the image centre, k1 by focal length, BrownConradyK1
/// cameras named cam01.. in mount order. Deterministic for a seed.
inline CameraRig makeRig(const RoomConfig& room, const RigConfig& config, std::uint64_t seed) {
  check(config.image_width > 0 && config.image_height > 0 && config.pixel_size > 0.0, "makeRig",
        "expected a positive image size and pixel size");
  CameraRig rig;
  for (const CameraMount& mount : nominalCameraMounts(room, config.cameras)) {
    Random random(streamSeed(seed, "rig/" + mount.name));
    Eigen::Vector3d position_jitter, target_jitter;
    random.normals(position_jitter.data(), 3);
    random.normals(target_jitter.data(), 3);
    const Eigen::Vector3d position = mount.position + config.mount_jitter * position_jitter;
    const Eigen::Vector3d target = mount.target + config.mount_jitter * target_jitter;
    const double f = mount.focal_length / config.pixel_size;
    CameraIntrinsics K;
    K.fx = K.fy = f;
    K.cx = (config.image_width - 1) / 2.0 + config.principal_point_sd * random.normal();
    K.cy = (config.image_height - 1) / 2.0 + config.principal_point_sd * random.normal();
    const double k1 = config.k1_at_4mm4 * 4.4e-3 / mount.focal_length;
    const Eigen::Matrix3d R = lookAtRotation(position, target);
    const Eigen::Vector3d t = -R * position;
    rig.add(Camera::fromRodrigues(mount.name, config.image_width, config.image_height, CameraModelKind::BrownConradyK1,
                                  K, {k1}, rodriguesFromRotation(R), t));
  }
  return rig;
}

/// Projects a world point with the camera's own model, only where the projection is meaningful: in front of the
/// camera, within the range where the distortion is one-to-one (a k1 < 0 model folds far-off points back into the
/// image; projectValid() in camera/valid_projection.hpp), and inside the image (with `margin` px inside its border).
/// Returns false otherwise.
inline bool projectIntoImage(const Camera& camera, const Eigen::Vector3d& p_in_world, Eigen::Vector2d& uv,
                             double margin = 0.0) {
  if (!projectValid(camera, p_in_world, uv)) return false;
  return uv.x() >= -0.5 + margin && uv.y() >= -0.5 + margin && uv.x() <= camera.width() - 0.5 - margin &&
         uv.y() <= camera.height() - 0.5 - margin;
}

}  // namespace mmc::synth
