// mmc::Camera (one calibrated camera: image size, intrinsics, distortion, camera_from_world) and mmc::CameraRig.
#pragma once

#include <mmc/camera/camera_models.hpp>
#include <mmc/core/error.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <cmath>
#include <cstddef>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace mmc {

/// Which camera-model policy a Camera uses (see camera_models.hpp).
enum class CameraModelKind { BrownConrady, BrownConradyK1, Fisheye };

/// Calls f(Policy{}) with the policy of `kind` (BrownConrady, BrownConradyK1 or Fisheye) and returns its result:
/// the one place where a run-time model kind becomes a compile-time policy.
template <typename F>
decltype(auto) visitCameraModel(CameraModelKind kind, F&& f) {
  switch (kind) {
    case CameraModelKind::BrownConrady: return f(BrownConrady{});
    case CameraModelKind::BrownConradyK1: return f(BrownConradyK1{});
    case CameraModelKind::Fisheye: return f(Fisheye{});
  }
  throw Error("visitCameraModel", str("unknown camera model kind ", static_cast<int>(kind)));
}

/// The policy's kName ("brown_conrady", "brown_conrady_k1", "fisheye").
inline const char* cameraModelName(CameraModelKind kind) {
  return visitCameraModel(kind, [](auto model) { return decltype(model)::kName; });
}

/// How many distortion coefficients the model has (5, 1, 4).
inline int cameraModelNumDistortion(CameraModelKind kind) {
  return visitCameraModel(kind, [](auto model) { return decltype(model)::kNumDistortion; });
}

/// The kind named `name` (a policy's kName); throws mmc::Error for an unknown name.
inline CameraModelKind cameraModelKindFromName(const std::string& name) {
  for (CameraModelKind kind :
       {CameraModelKind::BrownConrady, CameraModelKind::BrownConradyK1, CameraModelKind::Fisheye}) {
    if (name == cameraModelName(kind)) return kind;
  }
  throw Error("camera model", str("unknown camera model '", name, "' (expected brown_conrady, brown_conrady_k1 or fisheye)"));
}

/// The largest kNumParams of the policies (BrownConrady: 9).
inline constexpr int kMaxCameraParams = BrownConrady::kNumParams;

/// The rotation matrix of a Rodrigues (angle-axis) vector: angle = |r|, axis = r / |r|, as cv::Rodrigues.
inline Eigen::Matrix3d rotationFromRodrigues(const Eigen::Vector3d& rodrigues) {
  const double angle = rodrigues.norm();
  if (angle < 1e-300) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, rodrigues / angle).toRotationMatrix();
}

/// The Rodrigues vector (angle in [0, pi] times axis) of a rotation matrix, as cv::Rodrigues.
inline Eigen::Vector3d rodriguesFromRotation(const Eigen::Matrix3d& rotation) {
  const Eigen::AngleAxisd angle_axis(rotation);
  return angle_axis.angle() * angle_axis.axis();
}

/// Pinhole intrinsics in pixels: fx, fy (focal lengths), cx, cy (principal point, OpenCV pixel convention).
/// Skew is not supported: K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]].
struct CameraIntrinsics {
  double fx = 0.0;
  double fy = 0.0;
  double cx = 0.0;
  double cy = 0.0;

  Eigen::Matrix3d matrix() const {
    Eigen::Matrix3d K;
    K << fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0;
    return K;
  }

  /// Reads fx, fy, cx, cy from a 3x3 K; throws mmc::Error (prefixed with `where`) if K has skew or is not of the
  /// form [[fx, 0, cx], [0, fy, cy], [0, 0, 1]].
  static CameraIntrinsics fromMatrix(const Eigen::Matrix3d& K, const std::string& where) {
    check(K.allFinite(), where, "intrinsic matrix: expected finite numbers, got a NaN or infinity");
    check(K(0, 1) == 0.0, where, "intrinsic matrix: skew is not supported (expected K[0][1] = 0, got ", K(0, 1), ")");
    check(K(1, 0) == 0.0 && K(2, 0) == 0.0 && K(2, 1) == 0.0 && K(2, 2) == 1.0, where,
          "intrinsic matrix: expected [[fx, 0, cx], [0, fy, cy], [0, 0, 1]], got rows [", K(1, 0), ", ", K(1, 1), ", ",
          K(1, 2), "] and [", K(2, 0), ", ", K(2, 1), ", ", K(2, 2), "] as the second and third");
    return {K(0, 0), K(1, 1), K(0, 2), K(1, 2)};
  }
};

/// One calibrated camera. Immutable and validated at construction (mmc::Error naming the camera and what was
/// expected). The model maps x_cam = R X_world + t (camera_from_world, metres), then the policy of `kind()` maps
/// x_cam to a pixel; the same policies are used by triangulation, reconstruction and fitting.
class Camera {
 public:
  /// Rotation tolerance: |R^T R - I| (max entry) must not exceed this (the messages say 1e-6), and det R > 0.
  /// Loose enough for matrices written with 7 significant digits, tight enough to catch a wrong matrix.
  static constexpr double kRotationTolerance = 1e-6;

  /// A camera from a camera_from_world rotation matrix and translation (m). `distortion` must have
  /// cameraModelNumDistortion(kind) values (BrownConrady: k1 k2 p1 p2 k3; BrownConradyK1: k1; Fisheye: k1..k4).
  Camera(std::string name, int width, int height, CameraModelKind kind, const CameraIntrinsics& intrinsics,
         std::vector<double> distortion, const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation)
      : Camera(std::move(name), width, height, kind, intrinsics, std::move(distortion), rotation, translation,
               std::nullopt) {}

  /// A camera whose camera_from_world rotation is a Rodrigues vector (as OpenCV and anipose store it). The vector is
  /// kept as given, so writing the camera back reproduces it bit for bit.
  static Camera fromRodrigues(std::string name, int width, int height, CameraModelKind kind,
                              const CameraIntrinsics& intrinsics, std::vector<double> distortion,
                              const Eigen::Vector3d& rodrigues, const Eigen::Vector3d& translation) {
    check(rodrigues.allFinite(), str("camera '", name, "'"), "rotation (Rodrigues vector): expected finite numbers, got [",
          rodrigues.transpose(), "]");
    return Camera(std::move(name), width, height, kind, intrinsics, std::move(distortion),
                  rotationFromRodrigues(rodrigues), translation, rodrigues);
  }

  const std::string& name() const { return name_; }
  int width() const { return width_; }    ///< image width (px)
  int height() const { return height_; }  ///< image height (px)
  CameraModelKind kind() const { return kind_; }
  const CameraIntrinsics& intrinsics() const { return intrinsics_; }
  Eigen::Matrix3d K() const { return intrinsics_.matrix(); }
  const std::vector<double>& distortion() const { return distortion_; }
  const Eigen::Matrix3d& rotation() const { return rotation_; }        ///< R of camera_from_world
  const Eigen::Vector3d& translation() const { return translation_; }  ///< t of camera_from_world (m)
  const Eigen::Vector3d& rodrigues() const { return rodrigues_; }      ///< R as a Rodrigues vector
  Eigen::Isometry3d cameraFromWorld() const {
    Eigen::Isometry3d camera_from_world = Eigen::Isometry3d::Identity();
    camera_from_world.linear() = rotation_;
    camera_from_world.translation() = translation_;
    return camera_from_world;
  }
  /// The optical centre in the world frame, -R^T t (m).
  Eigen::Vector3d centerInWorld() const { return -rotation_.transpose() * translation_; }

  /// The policy's parameter block [fx, fy, cx, cy, distortion...] (kNumParams values).
  std::vector<double> parameters() const {
    std::vector<double> params = {intrinsics_.fx, intrinsics_.fy, intrinsics_.cx, intrinsics_.cy};
    params.insert(params.end(), distortion_.begin(), distortion_.end());
    return params;
  }

  /// The 3x4 matrix K [R | t] for the DLT. It maps world points to undistorted pixels (undistortPixel()).
  Eigen::Matrix<double, 3, 4> projectionMatrix() const {
    Eigen::Matrix<double, 3, 4> Rt;
    Rt << rotation_, translation_;
    return intrinsics_.matrix() * Rt;
  }

  /// Projects a world point (m) to a pixel; false (uv untouched) when the point is not in front of the camera.
  /// T may be double, float or ceres::Jet (for derivatives with respect to the point).
  template <typename T>
  bool project(const Eigen::Matrix<T, 3, 1>& p_in_world, Eigen::Matrix<T, 2, 1>& uv) const {
    const Eigen::Matrix<T, 3, 1> p_in_camera =
        rotation_.template cast<T>() * p_in_world + translation_.template cast<T>();
    std::array<T, kMaxCameraParams> params;
    fillParameters(params.data());
    return visitCameraModel(kind_, [&](auto model) {
      return decltype(model)::project(params.data(), p_in_camera.data(), uv.data());
    });
  }

  /// project() with the analytic Jacobian d uv / d p_in_world (2x3).
  bool projectWithJacobian(const Eigen::Vector3d& p_in_world, Eigen::Vector2d& uv,
                           Eigen::Matrix<double, 2, 3>& J_uv_wrt_point_in_world) const {
    const Eigen::Vector3d p_in_camera = rotation_ * p_in_world + translation_;
    std::array<double, kMaxCameraParams> params;
    fillParameters(params.data());
    Eigen::Matrix<double, 2, 3, Eigen::RowMajor> J_uv_wrt_point_in_camera;
    const bool ok = visitCameraModel(kind_, [&](auto model) {
      return decltype(model)::projectWithJacobian(params.data(), p_in_camera.data(), uv.data(),
                                                  J_uv_wrt_point_in_camera.data(), nullptr);
    });
    if (ok) J_uv_wrt_point_in_world = J_uv_wrt_point_in_camera * rotation_;
    return ok;
  }

  /// Normalised (undistorted) coordinates (x, y) = (X / Z, Y / Z) of the ray through a pixel. False (xy untouched)
  /// when the undistortion does not converge (see the policy's undistort()).
  bool normalizedFromPixel(const Eigen::Vector2d& uv, Eigen::Vector2d& xy) const {
    const double xy_distorted[2] = {(uv.x() - intrinsics_.cx) / intrinsics_.fx,
                                    (uv.y() - intrinsics_.cy) / intrinsics_.fy};
    return visitCameraModel(kind_, [&](auto model) {
      return decltype(model)::undistort(distortion_.data(), xy_distorted, xy.data());
    });
  }

  /// The pixel an ideal pinhole camera with the same K would see (as cv::undistortPoints with P = K): the input of
  /// the DLT with projectionMatrix(). False (uv_undistorted untouched) when the undistortion does not converge.
  bool undistortPixel(const Eigen::Vector2d& uv, Eigen::Vector2d& uv_undistorted) const {
    Eigen::Vector2d xy;
    if (!normalizedFromPixel(uv, xy)) return false;
    uv_undistorted = {intrinsics_.fx * xy.x() + intrinsics_.cx, intrinsics_.fy * xy.y() + intrinsics_.cy};
    return true;
  }

 private:
  Camera(std::string name, int width, int height, CameraModelKind kind, const CameraIntrinsics& intrinsics,
         std::vector<double> distortion, const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation,
         const std::optional<Eigen::Vector3d>& rodrigues)
      : name_(std::move(name)),
        width_(width),
        height_(height),
        kind_(kind),
        intrinsics_(intrinsics),
        distortion_(std::move(distortion)),
        rotation_(rotation),
        translation_(translation) {
    validate();
    rodrigues_ = rodrigues ? *rodrigues : rodriguesFromRotation(rotation_);
  }

  void validate() const {
    const std::string where = str("camera '", name_, "'");
    check(!name_.empty(), "camera", "expected a non-empty name");
    check(width_ > 0 && height_ > 0, where, "image size: expected positive width and height, got ", width_, " x ",
          height_);
    const CameraIntrinsics& k = intrinsics_;
    check(std::isfinite(k.fx) && std::isfinite(k.fy) && std::isfinite(k.cx) && std::isfinite(k.cy), where,
          "intrinsics: expected finite fx, fy, cx, cy, got ", k.fx, ", ", k.fy, ", ", k.cx, ", ", k.cy);
    check(k.fx > 0.0 && k.fy > 0.0, where, "intrinsics: expected positive focal lengths, got fx = ", k.fx,
          ", fy = ", k.fy);
    const int expected = cameraModelNumDistortion(kind_);
    check(static_cast<int>(distortion_.size()) == expected, where, "distortion: the ", cameraModelName(kind_),
          " model expects ", expected, " coefficients, got ", distortion_.size());
    for (std::size_t i = 0; i < distortion_.size(); ++i) {
      check(std::isfinite(distortion_[i]), where, "distortion: coefficient ", i, " is ", distortion_[i],
            " (expected a finite number)");
    }
    check(rotation_.allFinite(), where, "rotation: expected finite numbers, got a NaN or infinity");
    const double orthonormality_error =
        (rotation_.transpose() * rotation_ - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    check(orthonormality_error <= kRotationTolerance, where,
          "rotation: expected an orthonormal matrix (max |R^T R - I| <= 1e-6), got max |R^T R - I| = ",
          orthonormality_error);
    check(rotation_.determinant() > 0.0, where, "rotation: expected a proper rotation (det R = +1), got det R = ",
          rotation_.determinant());
    check(translation_.allFinite(), where, "translation: expected finite numbers, got [", translation_.transpose(),
          "]");
  }

  template <typename T>
  void fillParameters(T* params) const {
    params[0] = T(intrinsics_.fx);
    params[1] = T(intrinsics_.fy);
    params[2] = T(intrinsics_.cx);
    params[3] = T(intrinsics_.cy);
    for (std::size_t i = 0; i < distortion_.size(); ++i) params[4 + i] = T(distortion_[i]);
  }

  std::string name_;
  int width_;
  int height_;
  CameraModelKind kind_;
  CameraIntrinsics intrinsics_;
  std::vector<double> distortion_;
  Eigen::Matrix3d rotation_;
  Eigen::Vector3d translation_;
  Eigen::Vector3d rodrigues_;
};

/// The cameras of a session, in order, with unique names.
class CameraRig {
 public:
  CameraRig() = default;
  /// Throws mmc::Error if two cameras share a name.
  explicit CameraRig(std::vector<Camera> cameras) {
    for (Camera& camera : cameras) add(std::move(camera));
  }

  /// Appends a camera; throws mmc::Error if its name is already in the rig.
  void add(Camera camera) {
    check(!indexOf(camera.name()), "camera rig", "camera '", camera.name(), "' is already in the rig");
    cameras_.push_back(std::move(camera));
  }

  std::size_t size() const { return cameras_.size(); }
  bool empty() const { return cameras_.empty(); }
  const Camera& operator[](std::size_t index) const { return cameras_[index]; }
  const std::vector<Camera>& cameras() const { return cameras_; }
  std::vector<Camera>::const_iterator begin() const { return cameras_.begin(); }
  std::vector<Camera>::const_iterator end() const { return cameras_.end(); }

  std::vector<std::string> names() const {
    std::vector<std::string> names;
    for (const Camera& camera : cameras_) names.push_back(camera.name());
    return names;
  }

  /// The index of the camera named `name`, if any.
  std::optional<std::size_t> indexOf(const std::string& name) const {
    for (std::size_t i = 0; i < cameras_.size(); ++i) {
      if (cameras_[i].name() == name) return i;
    }
    return std::nullopt;
  }

  /// The camera named `name`; throws mmc::Error naming it and the cameras the rig has.
  const Camera& camera(const std::string& name) const {
    const std::optional<std::size_t> index = indexOf(name);
    if (!index) {
      std::string known;
      for (const Camera& camera : cameras_) known += (known.empty() ? "'" : ", '") + camera.name() + "'";
      throw Error("camera rig", str("no camera named '", name, "' (the rig has ", known.empty() ? "no cameras" : known,
                                    ")"));
    }
    return cameras_[*index];
  }

 private:
  std::vector<Camera> cameras_;
};

}  // namespace mmc
