// Extrinsic calibration of a camera rig from a rigid (usually planar) board seen by several cameras: per-view board
// poses by PnP, initial camera poses along a maximum spanning tree of co-observing cameras, then a Ceres bundle
// adjustment of every camera pose and board pose with a robust loss (optionally also the intrinsics).
//
// The math core: Eigen and Ceres, no OpenCV (board detection lives in mmc/opencv/boards.hpp). Every reprojection
// uses the camera model of the rig's cameras through costs::BoardReprojectionError.
#pragma once

#include <mmc/calibration/board.hpp>
#include <mmc/camera/camera.hpp>
#include <mmc/core/error.hpp>
#include <mmc/costs/reprojection.hpp>

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

namespace mmc::calibration {

namespace detail {

/// Hartley's normalisation of 2D points: T maps them to centroid 0 and mean distance sqrt(2).
inline Eigen::Matrix3d normalizingTransform2d(const std::vector<Eigen::Vector2d>& points) {
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  for (const auto& p : points) centroid += p;
  centroid /= static_cast<double>(points.size());
  double mean_distance = 0.0;
  for (const auto& p : points) mean_distance += (p - centroid).norm();
  mean_distance /= static_cast<double>(points.size());
  const double s = mean_distance > 0.0 ? std::sqrt(2.0) / mean_distance : 1.0;
  Eigen::Matrix3d T;
  T << s, 0.0, -s * centroid.x(), 0.0, s, -s * centroid.y(), 0.0, 0.0, 1.0;
  return T;
}

/// The rotation of the polar decomposition M = R S (the nearest rotation to M in the Frobenius norm) for M with
/// det M > 0, by Newton's iteration R <- (R + R^-T) / 2 (Higham 1986, "Computing the polar decomposition"), which
/// converges quadratically; cheaper to compile than an SVD. Identity if M is singular.
inline Eigen::Matrix3d nearestRotation(const Eigen::Matrix3d& M) {
  Eigen::Matrix3d R = M;
  for (int iteration = 0; iteration < 50; ++iteration) {
    const double det = R.determinant();
    if (!(std::abs(det) > 1e-300) || !R.allFinite()) return Eigen::Matrix3d::Identity();
    const Eigen::Matrix3d next = 0.5 * (R + R.inverse().transpose());
    const double change = (next - R).cwiseAbs().maxCoeff();
    R = next;
    if (change < 1e-15) break;
  }
  return R;
}

/// The unit vector x minimising |A x| (the right singular vector of A's smallest singular value) by inverse
/// iteration on the normal matrix A^T A, shifted by 1e-12 of its trace so that an exact null space stays solvable.
/// Enough for the Hartley-normalised DLT systems here (at most 12 unknowns), and cheaper to compile than an SVD.
inline Eigen::VectorXd smallestRightSingularVector(const Eigen::MatrixXd& A) {
  Eigen::MatrixXd normal = A.transpose() * A;
  normal.diagonal().array() += 1e-12 * normal.trace() + 1e-300;
  const Eigen::LLT<Eigen::MatrixXd> llt(normal);
  Eigen::VectorXd x = Eigen::VectorXd::Ones(normal.rows()).normalized();
  for (int iteration = 0; iteration < 100; ++iteration) {
    Eigen::VectorXd next = llt.solve(x);
    next.normalize();
    if (next.dot(x) < 0.0) next = -next;
    const double change = (next - x).norm();
    x = next;
    if (change < 1e-14) break;
  }
  return x;
}

/// camera_from_plane of a plane z = 0 from normalised image coordinates: the DLT homography (Hartley-normalised)
/// H ~ [r1 r2 t] (Zhang 2000, "A flexible new technique for camera calibration", section 3.1 with K = I).
inline std::optional<Eigen::Isometry3d> poseFromHomography(const std::vector<Eigen::Vector2d>& points_in_plane,
                                                           const std::vector<Eigen::Vector2d>& normalized) {
  const int n = static_cast<int>(points_in_plane.size());
  const Eigen::Matrix3d T_plane = normalizingTransform2d(points_in_plane);
  const Eigen::Matrix3d T_image = normalizingTransform2d(normalized);
  Eigen::MatrixXd A(2 * n, 9);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d q = T_plane * points_in_plane[i].homogeneous();
    const Eigen::Vector3d x = T_image * normalized[i].homogeneous();
    A.row(2 * i) << -q.x(), -q.y(), -1.0, 0.0, 0.0, 0.0, x.x() * q.x(), x.x() * q.y(), x.x();
    A.row(2 * i + 1) << 0.0, 0.0, 0.0, -q.x(), -q.y(), -1.0, x.y() * q.x(), x.y() * q.y(), x.y();
  }
  const Eigen::VectorXd h = smallestRightSingularVector(A);
  Eigen::Matrix3d H_normalized;
  H_normalized << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8);
  const Eigen::Matrix3d H = T_image.inverse() * H_normalized * T_plane;
  const double norm = 0.5 * (H.col(0).norm() + H.col(1).norm());
  if (!(norm > 0.0) || !H.allFinite()) return std::nullopt;
  double lambda = 1.0 / norm;
  if (H(2, 2) * lambda < 0.0) lambda = -lambda;  // the plane origin in front of the camera (t_z > 0)
  Eigen::Matrix3d R;
  R.col(0) = lambda * H.col(0);
  R.col(1) = lambda * H.col(1);
  R.col(2) = R.col(0).cross(R.col(1));
  Eigen::Isometry3d camera_from_plane = Eigen::Isometry3d::Identity();
  camera_from_plane.linear() = nearestRotation(R);
  camera_from_plane.translation() = lambda * H.col(2);
  return camera_from_plane;
}

/// camera_from_object of non-coplanar points from normalised image coordinates: the DLT of P ~ [R | t]
/// (Hartley and Zisserman, "Multiple View Geometry", 2nd ed., algorithm 7.1), R projected onto SO(3).
inline std::optional<Eigen::Isometry3d> poseFromDlt(const std::vector<Eigen::Vector3d>& points,
                                                    const std::vector<Eigen::Vector2d>& normalized) {
  const int n = static_cast<int>(points.size());
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : points) centroid += p;
  centroid /= n;
  double mean_distance = 0.0;
  for (const auto& p : points) mean_distance += (p - centroid).norm();
  mean_distance /= n;
  const double s = mean_distance > 0.0 ? std::sqrt(3.0) / mean_distance : 1.0;
  Eigen::Matrix4d T_object = Eigen::Matrix4d::Identity();
  T_object.topLeftCorner<3, 3>() *= s;
  T_object.topRightCorner<3, 1>() = -s * centroid;
  const Eigen::Matrix3d T_image = normalizingTransform2d(normalized);
  Eigen::MatrixXd A(2 * n, 12);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector4d X = T_object * points[i].homogeneous();
    const Eigen::Vector3d x = T_image * normalized[i].homogeneous();
    A.row(2 * i) << X.transpose(), Eigen::RowVector4d::Zero(), -x.x() * X.transpose();
    A.row(2 * i + 1) << Eigen::RowVector4d::Zero(), X.transpose(), -x.y() * X.transpose();
  }
  const Eigen::VectorXd p = smallestRightSingularVector(A);
  Eigen::Matrix<double, 3, 4> P_normalized;
  P_normalized << p(0), p(1), p(2), p(3), p(4), p(5), p(6), p(7), p(8), p(9), p(10), p(11);
  const Eigen::Matrix<double, 3, 4> P = T_image.inverse() * P_normalized * T_object;
  const Eigen::Matrix3d M = P.leftCols<3>();
  const double det = M.determinant();
  if (!std::isfinite(det) || det == 0.0) return std::nullopt;
  const double scale = std::cbrt(det);  // sign(det) |det|^(1/3): makes det(R) > 0
  Eigen::Isometry3d camera_from_object = Eigen::Isometry3d::Identity();
  camera_from_object.linear() = nearestRotation(M / scale);
  camera_from_object.translation() = P.col(3) / scale;
  return camera_from_object;
}

/// The robust loss of the calibration problems: Huber with scale `huber_px`, or none (nullptr) when huber_px <= 0.
/// Owned by the caller; the problems are built with loss_function_ownership = DO_NOT_TAKE_OWNERSHIP.
inline std::unique_ptr<ceres::LossFunction> makeLoss(double huber_px) {
  if (huber_px > 0.0) return std::make_unique<ceres::HuberLoss>(huber_px);
  return nullptr;
}

inline ceres::Problem::Options problemOptions() {
  ceres::Problem::Options options;
  options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  return options;
}

}  // namespace detail

/// Options of estimateBoardPose().
struct BoardPoseOptions {
  int min_points = 4;             ///< fewer points than this (after undistortion): no pose
  double huber_px = 1.0;          ///< Huber loss scale (px) of the refinement; <= 0 for plain least squares
  int max_iterations = 50;        ///< of the Levenberg-Marquardt refinement
  double planarity_ratio = 1e-6;  ///< the board is planar when its thinnest extent / widest extent is below this
};

/// The pose of a board in a calibrated camera (camera_from_board) from one detection, without OpenCV: the pixels are
/// undistorted with the camera's model, a planar board gives a DLT homography (Zhang 2000), a non-planar one a DLT
/// projection matrix, and the pose is refined with Ceres on the reprojection error of the camera's model (Huber
/// loss). Only the camera's intrinsics and distortion are used. Returns nullopt when there are too few points, the
/// points are degenerate (collinear), or some point ends up behind the camera. Throws mmc::Error on an invalid
/// detection. `rms_px`, when given, receives the pose's RMS reprojection error.
inline std::optional<Eigen::Isometry3d> estimateBoardPose(const Camera& camera, const BoardDetection& detection,
                                                          const BoardPoseOptions& options = {},
                                                          double* rms_px = nullptr) {
  validateBoardDetection(detection, str("board pose in camera '", camera.name(), "'"));
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector2d> normalized;
  for (std::size_t i = 0; i < detection.size(); ++i) {
    Eigen::Vector2d xy;
    if (!camera.normalizedFromPixel(detection.pixels[i], xy)) continue;
    points.push_back(detection.points_in_board[i]);
    normalized.push_back(xy);
  }
  const int n = static_cast<int>(points.size());
  if (n < std::max(options.min_points, 4)) return std::nullopt;

  // The board's principal axes: plane_from_board = [V^T, -V^T c] with V the eigenvectors of the scatter matrix,
  // widest first (det +1); the extents are the square roots of its eigenvalues.
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : points) centroid += p;
  centroid /= n;
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& p : points) scatter += (p - centroid) * (p - centroid).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen;
  eigen.computeDirect(scatter);  // eigenvalues in increasing order
  const Eigen::Vector3d extent = eigen.eigenvalues().reverse().cwiseMax(0.0).cwiseSqrt();
  if (!(extent(1) > options.planarity_ratio * extent(0))) return std::nullopt;  // all points on a line
  std::optional<Eigen::Isometry3d> camera_from_board;
  if (extent(2) <= options.planarity_ratio * extent(0)) {
    Eigen::Matrix3d V = eigen.eigenvectors().rowwise().reverse();
    if (V.determinant() < 0.0) V.col(2) = -V.col(2);
    Eigen::Isometry3d plane_from_board = Eigen::Isometry3d::Identity();
    plane_from_board.linear() = V.transpose();
    plane_from_board.translation() = -V.transpose() * centroid;
    std::vector<Eigen::Vector2d> points_in_plane;
    for (const auto& p : points) points_in_plane.push_back((plane_from_board * p).head<2>());
    const auto camera_from_plane = detail::poseFromHomography(points_in_plane, normalized);
    if (camera_from_plane) camera_from_board = *camera_from_plane * plane_from_board;
  } else if (n >= 6) {
    camera_from_board = detail::poseFromDlt(points, normalized);
  }
  if (!camera_from_board) return std::nullopt;
  for (const auto& p : detection.points_in_board) {  // (a residual that cannot be evaluated stops Ceres at once)
    if (!((*camera_from_board * p).z() > kMinDepth)) return std::nullopt;
  }

  // Refinement: camera_from_world held at the identity, so "world" is the camera frame.
  std::array<double, costs::kPoseBlockSize> identity{};
  std::array<double, costs::kPoseBlockSize> pose = costs::poseBlockFromIsometry(*camera_from_board);
  std::vector<double> intrinsics = camera.parameters();
  const std::unique_ptr<ceres::LossFunction> loss = detail::makeLoss(options.huber_px);
  ceres::Problem problem(detail::problemOptions());
  visitCameraModel(camera.kind(), [&](auto model) {
    using Model = decltype(model);
    for (std::size_t i = 0; i < detection.size(); ++i) {
      problem.AddResidualBlock(
          costs::BoardReprojectionError<Model>::Create(detection.pixels[i], detection.points_in_board[i]), loss.get(),
          identity.data(), intrinsics.data(), pose.data());
    }
    return 0;
  });
  problem.SetParameterBlockConstant(identity.data());
  problem.SetParameterBlockConstant(intrinsics.data());
  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::DENSE_QR;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);
  const Eigen::Isometry3d refined = costs::isometryFromPoseBlock(pose.data());
  if (!summary.IsSolutionUsable() || !refined.matrix().allFinite()) return std::nullopt;
  for (const auto& p : detection.points_in_board) {
    if (!((refined * p).z() > kMinDepth)) return std::nullopt;
  }
  if (rms_px) *rms_px = boardViewRms(camera, refined, detection);
  return refined;
}

/// What extrinsic calibration reports while it runs.
struct ExtrinsicsProgress {
  std::string stage;  ///< "board poses", "initial camera poses", "bundle adjustment"
  int step = 0;       ///< views done / cameras placed / iteration
  int total = 0;      ///< of that many (0 when unknown, as for iterations)
  double cost = 0.0;  ///< bundle adjustment: the robustified cost (px^2 / 2 summed)
};

/// Options of calibrateExtrinsics().
struct ExtrinsicsOptions {
  /// Huber loss scale (px) of the bundle adjustment and of the per-view PnP: quadratic below, linear above, so a
  /// corner detected a few pixels off pulls with a bounded force. <= 0: plain least squares.
  double huber_px = 1.0;
  /// Also refine every camera's intrinsics and distortion (all of the model's parameters). Off by default: with a
  /// few board views the distortion is better estimated by intrinsic calibration.
  bool refine_intrinsics = false;
  /// Views with fewer points are not used for PnP (they still enter the bundle adjustment).
  int min_points_for_pose = 6;
  /// Views whose PnP RMS exceeds this (px) do not link cameras in the spanning tree (bad detections).
  double max_pose_rms_px = 5.0;
  int max_iterations = 200;
  /// When set: the world is the board at this frame, lying on the floor: origin at the board origin, X along the
  /// board's x axis, Z along the board's normal on the side of the cameras (up). Otherwise the world is camera 0.
  std::optional<int> floor_frame;
  int num_threads = 1;
  /// Called at each view, camera and iteration; never required.
  std::function<void(const ExtrinsicsProgress&)> progress;
};

/// An edge of the spanning tree: `child` was placed from `parent` using `shared_frames` co-observed frames.
struct CameraTreeEdge {
  int parent = 0;
  int child = 0;
  int shared_frames = 0;
};

/// Reprojection error of one camera after calibration (plain, not robustified).
struct CameraCalibrationStats {
  std::string camera;
  int views = 0;        ///< board views used
  int points = 0;       ///< board points used
  double rms_px = 0.0;  ///< root mean square pixel error
};

/// The result of calibrateExtrinsics().
struct ExtrinsicsResult {
  CameraRig rig;                                      ///< the input cameras with their calibrated camera_from_world
  std::map<int, Eigen::Isometry3d> world_from_board;  ///< board pose per frame used (in the result's world)
  std::vector<CameraCalibrationStats> cameras;        ///< per camera, in rig order
  double rms_px = 0.0;                                ///< over every point used
  std::vector<CameraTreeEdge> tree;                   ///< the spanning tree, in the order cameras were placed
  int views_used = 0;
  int views_without_pose = 0;  ///< views too small, degenerate or inconsistent for PnP (still in the adjustment)
  int points_left_out = 0;     ///< points behind a camera at the initial poses (not in the adjustment)
  bool converged = false;
  int iterations = 0;
  double initial_cost = 0.0;
  double final_cost = 0.0;
  std::string solver_report;  ///< Ceres' BriefReport()
};

namespace detail {

/// Angle (rad) between two rotations.
inline double rotationAngle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle();
}

/// The estimate that agrees with most of the others (within 2 degrees and 5 % of the mean baseline), ties broken
/// by the smallest summed disagreement: a medoid that ignores PnP outliers (e.g. a flipped oblique board).
inline Eigen::Isometry3d consensusTransform(const std::vector<Eigen::Isometry3d>& estimates) {
  double baseline = 0.0;
  for (const auto& e : estimates) baseline += e.translation().norm();
  baseline = std::max(baseline / estimates.size(), 1e-9);
  constexpr double kAngle = 2.0 * 3.14159265358979323846 / 180.0;
  std::size_t best = 0;
  int best_count = -1;
  double best_sum = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < estimates.size(); ++i) {
    int count = 0;
    double sum = 0.0;
    for (std::size_t j = 0; j < estimates.size(); ++j) {
      const double angle = rotationAngle(estimates[i].linear(), estimates[j].linear()) / kAngle;
      const double distance = (estimates[i].translation() - estimates[j].translation()).norm() / (0.05 * baseline);
      count += angle <= 1.0 && distance <= 1.0;
      sum += std::min(angle, 10.0) + std::min(distance, 10.0);
    }
    if (count > best_count || (count == best_count && sum < best_sum)) {
      best = i;
      best_count = count;
      best_sum = sum;
    }
  }
  return estimates[best];
}

class ProgressCallback : public ceres::IterationCallback {
 public:
  explicit ProgressCallback(const std::function<void(const ExtrinsicsProgress&)>& progress) : progress_(progress) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& summary) override {
    if (progress_) progress_({"bundle adjustment", summary.iteration, 0, summary.cost});
    return ceres::SOLVER_CONTINUE;
  }

 private:
  const std::function<void(const ExtrinsicsProgress&)>& progress_;
};

}  // namespace detail

/// Calibrates the extrinsics of `rig` (its cameras' names, image sizes, models and intrinsics; their extrinsics are
/// ignored) from board views:
///  1. every view with at least min_points_for_pose points gets camera_from_board by estimateBoardPose();
///  2. cameras are linked by the number of frames both saw with a good pose; a maximum spanning tree (Prim, from
///     camera 0) places each camera from its parent by the consensus of camera_from_parent over the shared frames;
///  3. each frame's board pose starts from the camera that saw most of its points;
///  4. Ceres adjusts every camera pose (camera 0 held fixed: the gauge; the board fixes the scale) and every board
///     pose, minimising the Huber-robustified pixel errors of costs::BoardReprojectionError with the rig's camera
///     models (Schur elimination of the board poses); with refine_intrinsics, the intrinsics too;
///  5. the world is moved to the floor board (floor_frame) if asked.
/// Throws mmc::Error when the rig has fewer than two cameras, a view names a camera outside the rig or repeats a
/// (camera, frame) pair, a camera has no usable view, or the cameras do not form one connected group.
inline ExtrinsicsResult calibrateExtrinsics(const CameraRig& rig, const std::vector<BoardView>& views,
                                            const ExtrinsicsOptions& options = {}) {
  const std::string where = "extrinsic calibration";
  const int num_cameras = static_cast<int>(rig.size());
  check(num_cameras >= 2, where, "expected at least two cameras, got ", num_cameras);
  check(!views.empty(), where, "expected board views, got none (was the board found in any image?)");
  std::set<std::pair<int, int>> seen;
  for (const BoardView& view : views) {
    check(view.camera >= 0 && view.camera < num_cameras, where, "a view names camera ", view.camera,
          " but the rig has ", num_cameras, " cameras");
    check(seen.insert({view.camera, view.frame}).second, where, "camera '", rig[view.camera].name(),
          "' has two views of frame ", view.frame);
    validateBoardDetection(view.board, str(where, ": camera '", rig[view.camera].name(), "' frame ", view.frame));
  }
  auto report = [&](const ExtrinsicsProgress& p) {
    if (options.progress) options.progress(p);
  };

  // 1. Board poses per view.
  ExtrinsicsResult result;
  BoardPoseOptions pose_options;
  pose_options.min_points = options.min_points_for_pose;
  pose_options.huber_px = options.huber_px;
  std::vector<std::map<int, Eigen::Isometry3d>> camera_from_board(num_cameras);  // per camera: frame -> pose
  std::vector<int> views_per_camera(num_cameras, 0);
  for (std::size_t v = 0; v < views.size(); ++v) {
    const BoardView& view = views[v];
    if (!view.board.empty()) ++views_per_camera[view.camera];
    double rms = 0.0;
    const auto pose = estimateBoardPose(rig[view.camera], view.board, pose_options, &rms);
    if (pose && rms <= options.max_pose_rms_px) {
      camera_from_board[view.camera][view.frame] = *pose;
    } else if (!view.board.empty()) {
      ++result.views_without_pose;
    }
    report({"board poses", static_cast<int>(v + 1), static_cast<int>(views.size()), 0.0});
  }
  for (int c = 0; c < num_cameras; ++c) {
    check(!camera_from_board[c].empty(), where, "camera '", rig[c].name(), "' has no usable board view (",
          views_per_camera[c], " views with points; a pose needs at least ", options.min_points_for_pose,
          " points and an RMS within ", options.max_pose_rms_px, " px)");
  }

  // 2. Maximum spanning tree over co-observation counts (Prim from camera 0).
  std::vector<std::vector<int>> shared(num_cameras, std::vector<int>(num_cameras, 0));
  for (int a = 0; a < num_cameras; ++a) {
    for (int b = a + 1; b < num_cameras; ++b) {
      for (const auto& entry : camera_from_board[a]) shared[a][b] += camera_from_board[b].count(entry.first) > 0;
      shared[b][a] = shared[a][b];
    }
  }
  std::vector<std::optional<Eigen::Isometry3d>> camera_from_world(num_cameras);
  camera_from_world[0] = Eigen::Isometry3d::Identity();
  report({"initial camera poses", 1, num_cameras, 0.0});
  for (int placed = 1; placed < num_cameras; ++placed) {
    CameraTreeEdge best;
    for (int a = 0; a < num_cameras; ++a) {
      if (!camera_from_world[a]) continue;
      for (int b = 0; b < num_cameras; ++b) {
        if (!camera_from_world[b] && shared[a][b] > best.shared_frames) best = {a, b, shared[a][b]};
      }
    }
    if (best.shared_frames == 0) {
      std::string placed_names, unplaced_names;
      for (int c = 0; c < num_cameras; ++c) {
        std::string& names = camera_from_world[c] ? placed_names : unplaced_names;
        names += (names.empty() ? "'" : ", '") + rig[c].name() + "'";
      }
      throw Error(where, str("the cameras do not form one connected group: no frame shows the board with a good pose "
                             "to both one of ",
                             placed_names, " and one of ", unplaced_names));
    }
    std::vector<Eigen::Isometry3d> child_from_parent;
    for (const auto& [frame, parent_from_board] : camera_from_board[best.parent]) {
      const auto child = camera_from_board[best.child].find(frame);
      if (child != camera_from_board[best.child].end())
        child_from_parent.push_back(child->second * parent_from_board.inverse());
    }
    camera_from_world[best.child] = detail::consensusTransform(child_from_parent) * *camera_from_world[best.parent];
    result.tree.push_back(best);
    report({"initial camera poses", placed + 1, num_cameras, 0.0});
  }

  // 3. Board pose per frame from the camera with the most points (then the smallest PnP error) in that frame.
  std::map<int, std::pair<int, Eigen::Isometry3d>> initial_board;  // frame -> (points, world_from_board)
  for (const BoardView& view : views) {
    const auto pose = camera_from_board[view.camera].find(view.frame);
    if (pose == camera_from_board[view.camera].end()) continue;
    const int points = static_cast<int>(view.board.size());
    auto it = initial_board.find(view.frame);
    if (it == initial_board.end() || points > it->second.first)
      initial_board[view.frame] = {points, camera_from_world[view.camera]->inverse() * pose->second};
  }

  // 4. Bundle adjustment.
  std::vector<std::array<double, costs::kPoseBlockSize>> camera_blocks(num_cameras);
  std::vector<std::vector<double>> intrinsics_blocks(num_cameras);
  for (int c = 0; c < num_cameras; ++c) {
    camera_blocks[c] = costs::poseBlockFromIsometry(*camera_from_world[c]);
    intrinsics_blocks[c] = rig[c].parameters();
  }
  std::map<int, std::array<double, costs::kPoseBlockSize>> board_blocks;
  for (const auto& [frame, entry] : initial_board) board_blocks[frame] = costs::poseBlockFromIsometry(entry.second);

  const std::unique_ptr<ceres::LossFunction> loss = detail::makeLoss(options.huber_px);
  ceres::Problem problem(detail::problemOptions());
  std::vector<const BoardView*> used;
  for (const BoardView& view : views) {
    auto board = board_blocks.find(view.frame);
    if (board == board_blocks.end() || view.board.empty()) continue;
    used.push_back(&view);
    const Eigen::Isometry3d camera_from_board_initial =
        *camera_from_world[view.camera] * costs::isometryFromPoseBlock(board->second.data());
    visitCameraModel(rig[view.camera].kind(), [&](auto model) {
      using Model = decltype(model);
      for (std::size_t i = 0; i < view.board.size(); ++i) {
        // A point the initial poses put behind the camera cannot be evaluated (and would stop Ceres): left out.
        if (!((camera_from_board_initial * view.board.points_in_board[i]).z() > kMinDepth)) {
          ++result.points_left_out;
          continue;
        }
        problem.AddResidualBlock(
            costs::BoardReprojectionError<Model>::Create(view.board.pixels[i], view.board.points_in_board[i]),
            loss.get(), camera_blocks[view.camera].data(), intrinsics_blocks[view.camera].data(), board->second.data());
      }
      return 0;
    });
  }
  problem.SetParameterBlockConstant(camera_blocks[0].data());
  for (int c = 0; c < num_cameras; ++c) {
    if (!options.refine_intrinsics) problem.SetParameterBlockConstant(intrinsics_blocks[c].data());
  }
  auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
  for (auto& [frame, block] : board_blocks) ordering->AddElementToGroup(block.data(), 0);
  for (int c = 0; c < num_cameras; ++c) {
    ordering->AddElementToGroup(camera_blocks[c].data(), 1);
    ordering->AddElementToGroup(intrinsics_blocks[c].data(), 1);
  }
  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::DENSE_SCHUR;
  solver_options.linear_solver_ordering = ordering;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.num_threads = std::max(1, options.num_threads);
  solver_options.logging_type = ceres::SILENT;
  detail::ProgressCallback callback(options.progress);
  solver_options.callbacks.push_back(&callback);
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);
  check(summary.IsSolutionUsable(), where, "the bundle adjustment failed: ", summary.message);
  result.converged = summary.termination_type == ceres::CONVERGENCE;
  result.iterations = static_cast<int>(summary.iterations.size());
  result.initial_cost = summary.initial_cost;
  result.final_cost = summary.final_cost;
  result.solver_report = summary.BriefReport();

  // 5. The world: camera 0, or the floor board.
  Eigen::Isometry3d world0_from_world = Eigen::Isometry3d::Identity();
  if (options.floor_frame) {
    const auto board = board_blocks.find(*options.floor_frame);
    check(board != board_blocks.end(), where, "floor frame ", *options.floor_frame,
          " has no board pose (no camera saw the board well in that frame)");
    const Eigen::Isometry3d world0_from_board = costs::isometryFromPoseBlock(board->second.data());
    Eigen::Vector3d mean_centre = Eigen::Vector3d::Zero();
    for (int c = 0; c < num_cameras; ++c)
      mean_centre += costs::isometryFromPoseBlock(camera_blocks[c].data()).inverse().translation();
    mean_centre /= num_cameras;
    world0_from_world = world0_from_board;
    const Eigen::Vector3d board_z = world0_from_board.linear().col(2);
    if (board_z.dot(mean_centre - world0_from_board.translation()) < 0.0) {
      // The board's z points away from the cameras (into the floor): turn it half a turn about its x axis.
      world0_from_world.linear() = world0_from_board.linear() * Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
    }
  }

  // The rig, board poses and residual statistics.
  std::vector<Camera> cameras;
  for (int c = 0; c < num_cameras; ++c) {
    const Eigen::Isometry3d camera_from_world_c =
        costs::isometryFromPoseBlock(camera_blocks[c].data()) * world0_from_world;
    const std::vector<double>& p = intrinsics_blocks[c];
    const Camera& input = rig[c];
    cameras.emplace_back(input.name(), input.width(), input.height(), input.kind(),
                         CameraIntrinsics{p[0], p[1], p[2], p[3]}, std::vector<double>(p.begin() + 4, p.end()),
                         camera_from_world_c.rotation(), camera_from_world_c.translation());
  }
  result.rig = CameraRig(std::move(cameras));
  for (const auto& [frame, block] : board_blocks)
    result.world_from_board[frame] = world0_from_world.inverse() * costs::isometryFromPoseBlock(block.data());
  result.cameras.resize(num_cameras);
  std::vector<double> squared(num_cameras, 0.0);
  double total_squared = 0.0;
  int total_points = 0;
  for (const BoardView* view : used) {
    const Camera& camera = result.rig[view->camera];
    const Eigen::Isometry3d world_from_board = result.world_from_board.at(view->frame);
    CameraCalibrationStats& stats = result.cameras[view->camera];
    ++stats.views;
    for (std::size_t i = 0; i < view->board.size(); ++i) {
      Eigen::Vector2d uv;
      if (!camera.project(Eigen::Vector3d(world_from_board * view->board.points_in_board[i]), uv)) continue;
      const double e2 = (uv - view->board.pixels[i]).squaredNorm();
      squared[view->camera] += e2;
      total_squared += e2;
      ++stats.points;
      ++total_points;
    }
  }
  for (int c = 0; c < num_cameras; ++c) {
    result.cameras[c].camera = rig[c].name();
    result.cameras[c].rms_px = result.cameras[c].points > 0 ? std::sqrt(squared[c] / result.cameras[c].points)
                                                            : std::numeric_limits<double>::quiet_NaN();
  }
  result.rms_px = total_points > 0 ? std::sqrt(total_squared / total_points) : std::numeric_limits<double>::quiet_NaN();
  result.views_used = static_cast<int>(used.size());
  return result;
}

}  // namespace mmc::calibration
