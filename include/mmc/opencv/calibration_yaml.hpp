// Reading and writing camera calibrations in OpenCV's YAML (cv::FileStorage) format.
//
// Single camera, as OpenCV's calibration sample writes it (other keys, e.g. nframes, flags, avg_reprojection_error,
// are not read):
//   image_width: 640
//   image_height: 480
//   camera_matrix: !!opencv-matrix            # 3x3, [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]
//   distortion_coefficients: !!opencv-matrix  # 1xN or Nx1: N = 4 (k1 k2 p1 p2), 5 (+ k3), 8 (+ k4 k5 k6, must be 0)
//   fisheye_model: 1                          # optional: then 4 fisheye coefficients k1..k4
// It is read as one camera named after the file stem, with identity extrinsics.
//
// Rig: one top-level map per camera, named by the camera, in the order of the file:
//   cam_01:
//     image_width, image_height, camera_matrix, distortion_coefficients (as above)
//     rvec: !!opencv-matrix    # 3x1 Rodrigues vector of camera_from_world (world -> camera)
//     tvec: !!opencv-matrix    # 3x1, metres, x_cam = R X_world + t
//     model: "brown_conrady"   # optional: "brown_conrady" | "brown_conrady_k1" | "fisheye"
// Reading errors throw mmc::Error naming the file, the camera map and the key, e.g.
// "rig.yml: cam_02: camera_matrix: expected a 3x3 matrix, got 2x3". A file OpenCV cannot parse throws mmc::Error
// naming the file with OpenCV's message.
#pragma once

#include <mmc/camera/camera.hpp>
#include <mmc/core/error.hpp>
#include <mmc/io/atomic_file.hpp>

#include <opencv2/core.hpp>

#include <Eigen/Core>

#include <cmath>
#include <filesystem>
#include <limits>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

namespace mmc::io {

namespace detail {

/// Reads the keys of one camera (a camera map of a rig, or the root of a single-camera file), with messages
/// "<file>: <camera map>: <key>: ..." (no camera map part for a single-camera file).
class YamlCameraNode {
 public:
  YamlCameraNode(std::string file, std::string map_name, const cv::FileNode& node)
      : file_(std::move(file)), map_name_(std::move(map_name)), node_(node) {}

  [[noreturn]] void fail(const std::string& key, const std::string& message) const {
    std::string text;
    if (!map_name_.empty()) text += map_name_ + ": ";
    if (!key.empty()) text += key + ": ";
    throw Error(file_, text + message);
  }

  bool has(const std::string& key) const { return !node_[key].empty(); }

  cv::FileNode required(const std::string& key, const std::string& expected) const {
    const cv::FileNode node = node_[key];
    if (node.empty()) fail(key, str("missing key (expected ", expected, ")"));
    return node;
  }

  int positiveInt(const std::string& key) const {
    const cv::FileNode node = required(key, "a positive integer");
    if (!node.isInt() && !node.isReal()) fail(key, "expected a positive integer, got a non-number");
    const double value = static_cast<double>(node);
    if (!(value >= 1.0 && value <= std::numeric_limits<int>::max() && value == std::floor(value))) {
      fail(key, str("expected a positive integer, got ", value));
    }
    return static_cast<int>(value);
  }

  /// A number scalar (fallback when absent).
  double number(const std::string& key, double fallback) const {
    const cv::FileNode node = node_[key];
    if (node.empty()) return fallback;
    if (!node.isInt() && !node.isReal()) fail(key, "expected a number");
    return static_cast<double>(node);
  }

  /// A string scalar (fallback when absent).
  std::string string(const std::string& key, const std::string& fallback) const {
    const cv::FileNode node = node_[key];
    if (node.empty()) return fallback;
    if (!node.isString()) fail(key, "expected a string");
    return static_cast<std::string>(node);
  }

  /// An !!opencv-matrix as doubles (rows x cols, row-major), with every value finite.
  cv::Mat matrix(const std::string& key, const std::string& expected) const {
    const cv::FileNode node = required(key, expected);
    if (!node.isMap() || node["data"].empty()) fail(key, str("expected ", expected, " as an !!opencv-matrix"));
    cv::Mat mat;
    try {
      cv::read(node, mat, cv::Mat());
    } catch (const cv::Exception& error) {
      fail(key, str("expected ", expected, ", OpenCV cannot read the matrix: ", error.msg));
    }
    if (mat.empty() || mat.dims != 2 || mat.channels() != 1) {
      fail(key, str("expected ", expected, " as a 2-D single-channel !!opencv-matrix"));
    }
    cv::Mat values;
    mat.convertTo(values, CV_64F);
    for (int r = 0; r < values.rows; ++r) {
      for (int c = 0; c < values.cols; ++c) {
        const double value = values.at<double>(r, c);
        if (!std::isfinite(value)) {
          fail(key, str("expected finite numbers, element (", r, ", ", c, ") is ", value));
        }
      }
    }
    return values;
  }

  Eigen::Matrix3d matrix3(const std::string& key) const {
    const cv::Mat mat = matrix(key, "a 3x3 matrix");
    if (mat.rows != 3 || mat.cols != 3) fail(key, str("expected a 3x3 matrix, got ", mat.rows, "x", mat.cols));
    Eigen::Matrix3d matrix;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) matrix(r, c) = mat.at<double>(r, c);
    }
    return matrix;
  }

  /// A vector as a 1xN or Nx1 matrix, N one of `sizes`.
  std::vector<double> vector(const std::string& key, const std::vector<int>& sizes, const std::string& expected) const {
    const cv::Mat mat = matrix(key, expected);
    const int n = static_cast<int>(mat.total());
    bool size_ok = false;
    for (int size : sizes) size_ok = size_ok || n == size;
    if ((mat.rows != 1 && mat.cols != 1) || !size_ok) {
      fail(key, str("expected ", expected, ", got a ", mat.rows, "x", mat.cols, " matrix"));
    }
    std::vector<double> values(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) values[static_cast<std::size_t>(i)] = mat.at<double>(mat.rows == 1 ? 0 : i, mat.rows == 1 ? i : 0);
    return values;
  }

  Eigen::Vector3d vector3(const std::string& key, const std::string& expected) const {
    const std::vector<double> v = vector(key, {3}, expected);
    return {v[0], v[1], v[2]};
  }

  /// The model kind and its coefficients: from `model` when given, otherwise fisheye_model != 0 -> Fisheye (4
  /// values), else BrownConrady (4 values: k3 = 0; 5; or 8 with k4 = k5 = k6 = 0).
  std::pair<CameraModelKind, std::vector<double>> distortionModel() const {
    const std::string key = "distortion_coefficients";
    CameraModelKind kind = number("fisheye_model", 0.0) != 0.0 ? CameraModelKind::Fisheye : CameraModelKind::BrownConrady;
    if (has("model")) {
      try {
        kind = cameraModelKindFromName(string("model", ""));
      } catch (const Error& error) {
        fail("model", error.what());
      }
    }
    if (kind == CameraModelKind::Fisheye) {
      return {kind, vector(key, {4}, "4 fisheye coefficients (k1, k2, k3, k4) as 1x4 or 4x1")};
    }
    const std::string expected = kind == CameraModelKind::BrownConradyK1
                                     ? "1, 4, 5 or 8 coefficients (k1[, k2, p1, p2, k3, k4, k5, k6]) as 1xN or Nx1"
                                     : "4, 5 or 8 coefficients (k1, k2, p1, p2[, k3[, k4, k5, k6]]) as 1xN or Nx1";
    std::vector<double> distortion = kind == CameraModelKind::BrownConradyK1 ? vector(key, {1, 4, 5, 8}, expected)
                                                                             : vector(key, {4, 5, 8}, expected);
    static const char* const kNames[] = {"k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"};
    const std::size_t kept = kind == CameraModelKind::BrownConradyK1 ? 1 : 5;
    for (std::size_t i = kept; i < distortion.size(); ++i) {
      if (distortion[i] != 0.0) {
        fail(key, str("the ", cameraModelName(kind), " model needs ", kNames[i], " = 0 (mmc does not model it), got ",
                      distortion[i]));
      }
    }
    distortion.resize(kept, 0.0);
    return {kind, distortion};
  }

  /// Builds the camera; with_extrinsics reads rvec and tvec (rig maps), otherwise the extrinsics are the identity.
  Camera camera(const std::string& camera_name, bool with_extrinsics) const {
    const int width = positiveInt("image_width");
    const int height = positiveInt("image_height");
    const Eigen::Matrix3d K = matrix3("camera_matrix");
    auto [kind, distortion] = distortionModel();
    Eigen::Vector3d rvec = Eigen::Vector3d::Zero();
    Eigen::Vector3d tvec = Eigen::Vector3d::Zero();
    if (with_extrinsics) {
      rvec = vector3("rvec", "a 3x1 Rodrigues vector (world -> camera)");
      tvec = vector3("tvec", "a 3x1 translation (m)");
    }
    CameraIntrinsics intrinsics;
    try {
      intrinsics = CameraIntrinsics::fromMatrix(K, "");
    } catch (const Error& error) {
      fail("camera_matrix", error.what());
    }
    try {
      return Camera::fromRodrigues(camera_name, width, height, kind, intrinsics, std::move(distortion), rvec, tvec);
    } catch (const Error& error) {
      fail("", error.what());
    }
  }

 private:
  std::string file_;
  std::string map_name_;
  cv::FileNode node_;
};

/// True for the keys a single-camera file has at its root.
inline bool isSingleCameraYaml(const cv::FileNode& root) {
  return !root["camera_matrix"].empty() || !root["image_width"].empty() || !root["image_height"].empty() ||
         !root["distortion_coefficients"].empty();
}

/// True for an !!opencv-matrix map (not a camera map).
inline bool isOpencvMatrixNode(const cv::FileNode& node) {
  return node.isMap() && !node["data"].empty() && !node["dt"].empty();
}

/// A name OpenCV accepts as a YAML key: a letter or '_' first, then letters, digits, '_' or '-'.
inline bool isYamlKeyName(const std::string& name) {
  if (name.empty()) return false;
  const auto letter = [](char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_'; };
  if (!letter(name[0])) return false;
  for (char c : name) {
    if (!letter(c) && !(c >= '0' && c <= '9') && c != '-') return false;
  }
  return true;
}

inline cv::Mat yamlColumn(const double* values, int count) {
  cv::Mat mat(count, 1, CV_64F);
  for (int i = 0; i < count; ++i) mat.at<double>(i, 0) = values[i];
  return mat;
}

}  // namespace detail

/// Reads an OpenCV YAML calibration (see the top of this file): a single-camera file (image_width, camera_matrix,
/// ... at the root) gives one camera named after the file stem with identity extrinsics; otherwise every top-level
/// map is a camera named by its key, in file order. Throws mmc::Error naming the file (and camera map and key).
inline CameraRig readCalibrationYaml(const std::filesystem::path& file) {
  const std::string where = file.string();
  std::error_code ec;
  check(std::filesystem::is_regular_file(file, ec), where,
        std::filesystem::exists(file, ec) ? "cannot read: not a regular file" : "cannot read: no such file");
  try {
    cv::FileStorage storage(where, cv::FileStorage::READ);
    check(storage.isOpened(), where, "cannot read: OpenCV cannot open the file");
    const cv::FileNode root = storage.root();
    check(root.isMap(), where, "expected a YAML map at the top level");
    CameraRig rig;
    if (detail::isSingleCameraYaml(root)) {
      const std::string stem = file.stem().string();
      rig.add(detail::YamlCameraNode(where, "", root).camera(stem.empty() ? "camera" : stem, false));
      return rig;
    }
    for (cv::FileNodeIterator it = root.begin(); it != root.end(); ++it) {
      const cv::FileNode node = *it;
      if (!node.isMap() || detail::isOpencvMatrixNode(node)) continue;
      const std::string name = node.name();
      check(!rig.indexOf(name), where, name, ": camera '", name, "' is already in the rig");
      rig.add(detail::YamlCameraNode(where, name, node).camera(name, true));
    }
    check(!rig.empty(), where, "no camera found (expected image_width, image_height, camera_matrix and ",
          "distortion_coefficients at the top level, or one map per camera with these keys and rvec, tvec)");
    return rig;
  } catch (const cv::Exception& error) {
    throw Error(where, str("invalid OpenCV YAML: ", error.msg));
  }
}

/// The OpenCV YAML text of a rig: one map per camera, named by the camera, in rig order, with image_width,
/// image_height, camera_matrix (3x3), distortion_coefficients (Nx1; BrownConrady 5, BrownConradyK1 5 as
/// [k1, 0, 0, 0, 0], Fisheye 4), rvec, tvec (3x1), model and, for Fisheye, fisheye_model: 1. OpenCV writes doubles
/// with 17 significant digits ("%.16e"), so they read back exactly. Camera names must be valid YAML keys for OpenCV
/// (a letter or '_' first, then letters, digits, '_' or '-').
inline std::string calibrationYamlString(const CameraRig& rig) {
  cv::FileStorage storage(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  for (const Camera& camera : rig) {
    check(detail::isYamlKeyName(camera.name()), "calibration YAML", "camera '", camera.name(),
          "': the name is not a valid OpenCV YAML key (expected a letter or '_' first, then letters, digits, '_' or "
          "'-')");
    check(camera.name() != "camera_matrix" &&
              camera.name() != "image_width" && camera.name() != "image_height" &&
              camera.name() != "distortion_coefficients",
          "calibration YAML", "camera '", camera.name(), "': the name is reserved for a single-camera file's keys");
    cv::Mat K(3, 3, CV_64F);
    const Eigen::Matrix3d K_eigen = camera.K();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) K.at<double>(r, c) = K_eigen(r, c);
    }
    std::vector<double> distortion = camera.distortion();
    if (camera.kind() == CameraModelKind::BrownConradyK1) distortion.resize(5, 0.0);
    storage << camera.name() << "{";
    storage << "image_width" << camera.width() << "image_height" << camera.height();
    storage << "camera_matrix" << K;
    storage << "distortion_coefficients" << detail::yamlColumn(distortion.data(), static_cast<int>(distortion.size()));
    storage << "rvec" << detail::yamlColumn(camera.rodrigues().data(), 3);
    storage << "tvec" << detail::yamlColumn(camera.translation().data(), 3);
    storage << "model" << std::string(cameraModelName(camera.kind()));
    if (camera.kind() == CameraModelKind::Fisheye) storage << "fisheye_model" << 1;
    storage << "}";
  }
  return storage.releaseAndGetString();
}

/// Writes a rig as an OpenCV YAML calibration (see calibrationYamlString()) through a temporary file in the same
/// folder renamed over `file`. Throws mmc::Error naming the file.
inline void writeCalibrationYaml(const std::filesystem::path& file, const CameraRig& rig) {
  check(!rig.empty(), file.string(), "cannot write a calibration without cameras");
  std::string contents;
  try {
    contents = calibrationYamlString(rig);
  } catch (const Error& error) {
    throw Error(file.string(), error.what());
  } catch (const cv::Exception& error) {
    throw Error(file.string(), str("OpenCV cannot write the calibration: ", error.msg));
  }
  writeFileAtomically(file, contents);
}

}  // namespace mmc::io
