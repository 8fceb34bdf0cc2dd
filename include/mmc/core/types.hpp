// The plain array types that flow between the stages: 2D detections per camera and 3D marker trajectories.
#pragma once

#include <mmc/core/error.hpp>

#include <Eigen/Core>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace mmc {

/// 2D keypoints of one person: frames x cameras x keypoints x (u, v, confidence), pixels in OpenCV's convention
/// (origin at the centre of the top-left pixel). Missing observations are (NaN, NaN, 0). Carries its names and rate.
struct Detections {
  std::vector<std::string> camera_names;
  std::vector<std::string> keypoint_names;
  double fps = 0.0;
  int frames = 0;

  /// frames x cameras x keypoints x 3, row-major (the last index fastest): the layout of the native .npy file.
  std::vector<double> values;

  Detections() = default;
  Detections(int num_frames, std::vector<std::string> cameras, std::vector<std::string> keypoints, double rate)
      : camera_names(std::move(cameras)), keypoint_names(std::move(keypoints)), fps(rate), frames(num_frames) {
    check(num_frames >= 0, "Detections", "negative frame count ", num_frames);
    values.assign(static_cast<std::size_t>(num_frames) * numCameras() * numKeypoints() * 3, 0.0);
    for (std::size_t i = 0; i < values.size(); i += 3) values[i] = values[i + 1] = kMissing;
  }

  static constexpr double kMissing = std::numeric_limits<double>::quiet_NaN();

  int numCameras() const { return static_cast<int>(camera_names.size()); }
  int numKeypoints() const { return static_cast<int>(keypoint_names.size()); }

  std::size_t index(int frame, int camera, int keypoint) const {
    return ((static_cast<std::size_t>(frame) * numCameras() + camera) * numKeypoints() + keypoint) * 3;
  }
  double u(int f, int c, int k) const { return values[index(f, c, k)]; }
  double v(int f, int c, int k) const { return values[index(f, c, k) + 1]; }
  double confidence(int f, int c, int k) const { return values[index(f, c, k) + 2]; }
  void set(int f, int c, int k, double u_px, double v_px, double conf) {
    const std::size_t i = index(f, c, k);
    values[i] = u_px;
    values[i + 1] = v_px;
    values[i + 2] = conf;
  }
  /// The keypoints x 3 block of one frame and camera.
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>> view(int f, int c) {
    return {values.data() + index(f, c, 0), numKeypoints(), 3};
  }
  Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>> view(int f, int c) const {
    return {values.data() + index(f, c, 0), numKeypoints(), 3};
  }
};

/// Everyone a 2D pose estimator saw: per frame and camera, a list of people, each keypoints x (u, v, confidence).
/// Subject selection turns it into Detections of one person.
struct PeopleDetections {
  using Person = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
  std::vector<std::string> camera_names;
  std::vector<std::string> keypoint_names;
  double fps = 0.0;
  /// people[frame][camera] = the people detected in that image (possibly none).
  std::vector<std::vector<std::vector<Person>>> people;

  int frames() const { return static_cast<int>(people.size()); }
  int numCameras() const { return static_cast<int>(camera_names.size()); }
  int numKeypoints() const { return static_cast<int>(keypoint_names.size()); }
};

/// 3D marker (keypoint) trajectories in the world frame: frames x markers x 3 (metres, Z up) plus a per-point
/// confidence in [0, 1]. Missing points are NaN with confidence 0.
struct MarkerTrajectories {
  std::vector<std::string> marker_names;
  double fps = 0.0;
  int frames = 0;
  std::vector<double> xyz;         ///< frames x markers x 3, row-major
  std::vector<double> confidence;  ///< frames x markers

  MarkerTrajectories() = default;
  MarkerTrajectories(int num_frames, std::vector<std::string> names, double rate)
      : marker_names(std::move(names)), fps(rate), frames(num_frames) {
    check(num_frames >= 0, "MarkerTrajectories", "negative frame count ", num_frames);
    xyz.assign(static_cast<std::size_t>(num_frames) * numMarkers() * 3, std::numeric_limits<double>::quiet_NaN());
    confidence.assign(static_cast<std::size_t>(num_frames) * numMarkers(), 0.0);
  }

  int numMarkers() const { return static_cast<int>(marker_names.size()); }
  Eigen::Map<Eigen::Vector3d> point(int frame, int marker) {
    return Eigen::Map<Eigen::Vector3d>(xyz.data() + (static_cast<std::size_t>(frame) * numMarkers() + marker) * 3);
  }
  Eigen::Map<const Eigen::Vector3d> point(int frame, int marker) const {
    return Eigen::Map<const Eigen::Vector3d>(xyz.data() +
                                             (static_cast<std::size_t>(frame) * numMarkers() + marker) * 3);
  }
  double& pointConfidence(int frame, int marker) {
    return confidence[static_cast<std::size_t>(frame) * numMarkers() + marker];
  }
  double pointConfidence(int frame, int marker) const {
    return confidence[static_cast<std::size_t>(frame) * numMarkers() + marker];
  }
};

/// Joint angles over time: frames x coordinates, with the coordinate names (the model's) and the rate. Rotational
/// coordinates in radians, translations in metres (files convert at the io boundary, e.g. .mot in degrees).
struct Motion {
  std::vector<std::string> coordinate_names;
  double fps = 0.0;
  int frames = 0;
  std::vector<double> values;  ///< frames x coordinates, row-major

  Motion() = default;
  Motion(int num_frames, std::vector<std::string> names, double rate)
      : coordinate_names(std::move(names)), fps(rate), frames(num_frames) {
    check(num_frames >= 0, "Motion", "negative frame count ", num_frames);
    values.assign(static_cast<std::size_t>(num_frames) * numCoordinates(), 0.0);
  }

  int numCoordinates() const { return static_cast<int>(coordinate_names.size()); }
  double& at(int frame, int coordinate) {
    return values[static_cast<std::size_t>(frame) * numCoordinates() + coordinate];
  }
  double at(int frame, int coordinate) const {
    return values[static_cast<std::size_t>(frame) * numCoordinates() + coordinate];
  }
  /// The coordinates of one frame.
  Eigen::Map<Eigen::VectorXd> row(int frame) {
    return {values.data() + static_cast<std::size_t>(frame) * numCoordinates(), numCoordinates()};
  }
  Eigen::Map<const Eigen::VectorXd> row(int frame) const {
    return {values.data() + static_cast<std::size_t>(frame) * numCoordinates(), numCoordinates()};
  }
  /// Index of a coordinate by name, or -1.
  int find(const std::string& name) const {
    for (int i = 0; i < numCoordinates(); ++i)
      if (coordinate_names[i] == name) return i;
    return -1;
  }
};

}  // namespace mmc
