// Nonlinear refinement of triangulated points: minimise the robust reprojection error through the camera model.
//
// For one point X (world, m) seen by cameras c with raw (distorted) detections uv_c and confidences w_c, minimise
//   F(X) = sum_c w_c rho(|pi_c(X) - uv_c|^2)                                                   (px^2)
// where pi_c is the camera's own projection (Camera::project: the same model as calibration, reconstruction and
// fitting) and rho a robust loss with a scale in pixels, as Ceres defines them (ceres/loss_function.h):
//   squared  rho(s) = s;
//   Huber    rho(s) = s for s <= d^2, 2 d sqrt(s) - d^2 beyond;
//   Cauchy   rho(s) = d^2 log(1 + s / d^2).
// The solver is Levenberg-Marquardt on the iteratively reweighted Gauss-Newton model (weights w_c rho'(s_c), the
// analytic Jacobian of Camera::projectWithJacobian), 3x3 and allocation-free. The DLT minimises an algebraic error in
// undistorted pixels; this minimises the geometric one in the detector's own pixels, with outliers down-weighted.
// The same cost in Ceres is mmc::costs::ReprojectionError (costs/reprojection.hpp) with the cameras held constant and
// ceres::ScaledLoss(loss, w_c) (tests check that both find the same point).
#pragma once

#include <mmc/camera/camera.hpp>
#include <mmc/core/error.hpp>
#include <mmc/core/types.hpp>
#include <mmc/triangulation/dlt.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace mmc::triangulation {

/// The robust loss of the refinement (see the top of this file).
enum class ReprojectionLoss { kSquared, kHuber, kCauchy };

struct RefineOptions {
  ReprojectionLoss loss = ReprojectionLoss::kHuber;
  /// The loss scale d (px): residuals below it count quadratically.
  double loss_scale = 5.0;
  /// Views with a confidence at or below this (or NaN) are left out.
  double min_confidence = 0.0;
  int max_iterations = 20;
  /// Stop when a step moves the point by less than this (m).
  double step_tolerance = 1e-10;
  /// Initial Levenberg-Marquardt damping, relative to the diagonal of the Gauss-Newton matrix.
  double initial_damping = 1e-4;
};

/// The refined point and how the refinement went. When status is not kOk the point is the initial one (or NaN).
struct RefinedPoint {
  Eigen::Vector3d point_in_world = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  TriangulationStatus status = TriangulationStatus::kTooFewViews;
  int num_views = 0;        ///< views in the cost (confident, and in front of their camera at the start)
  int iterations = 0;       ///< accepted and rejected steps
  bool converged = false;   ///< the last accepted step was below step_tolerance (or the gradient vanished)
  double initial_cost = 0;  ///< F at the start (px^2)
  double final_cost = 0;    ///< F at the end (px^2)
  double rms_reprojection_px = 0;  ///< sqrt(mean |pi_c(X) - uv_c|^2) over the views, unweighted, at the end

  bool ok() const { return status == TriangulationStatus::kOk; }
};

namespace detail {

/// rho(s) and rho'(s) of the loss (s = squared residual norm, px^2).
inline void robustLoss(ReprojectionLoss loss, double scale, double s, double& rho, double& d_rho) {
  switch (loss) {
    case ReprojectionLoss::kSquared:
      rho = s, d_rho = 1.0;
      return;
    case ReprojectionLoss::kHuber: {
      const double b = scale * scale;
      if (s <= b) {
        rho = s, d_rho = 1.0;
      } else {
        const double r = std::sqrt(s);
        rho = 2.0 * scale * r - b, d_rho = scale / r;
      }
      return;
    }
    case ReprojectionLoss::kCauchy: {
      const double b = scale * scale;
      rho = b * std::log1p(s / b), d_rho = 1.0 / (1.0 + s / b);
      return;
    }
  }
  rho = s, d_rho = 1.0;
}

/// One view of the refinement: its camera, detection and confidence.
struct RefineView {
  const Camera* camera;
  Eigen::Vector2d uv;
  double weight;
};

/// F(X), or +inf when X is not in front of one of the views' cameras.
inline double refineCost(const RefineView* views, int num_views, const Eigen::Vector3d& point,
                         const RefineOptions& options) {
  double cost = 0.0;
  for (int i = 0; i < num_views; ++i) {
    Eigen::Vector2d uv;
    if (!views[i].camera->project(point, uv)) return std::numeric_limits<double>::infinity();
    double rho, d_rho;
    robustLoss(options.loss, options.loss_scale, (uv - views[i].uv).squaredNorm(), rho, d_rho);
    cost += views[i].weight * rho;
  }
  return cost;
}

}  // namespace detail

/// Refines one point seen by `num_views` cameras: cameras[i] saw it at detections[i] = (u, v, confidence) in raw
/// (distorted) pixels, NaN when not seen. Starts at `initial` (e.g. the DLT or robust point). Views whose camera has
/// `initial` behind it are left out; fewer than two views gives kTooFewViews (one view does not fix the depth), a
/// non-finite start kDegenerate. Never throws.
inline RefinedPoint refinePoint(const Camera* const* cameras, const Eigen::Vector3d* detections, int num_views,
                                const Eigen::Vector3d& initial, const RefineOptions& options = {}) {
  RefinedPoint result;
  result.point_in_world = initial;
  if (!initial.allFinite()) {
    result.status = TriangulationStatus::kDegenerate;
    return result;
  }
  // The views, on the stack for the usual camera counts.
  constexpr int kStackViews = 64;
  detail::RefineView stack_views[kStackViews];
  std::vector<detail::RefineView> heap_views;
  detail::RefineView* views = stack_views;
  if (num_views > kStackViews) {
    heap_views.resize(num_views);
    views = heap_views.data();
  }
  int used = 0;
  for (int i = 0; i < num_views; ++i) {
    const Eigen::Vector3d& d = detections[i];
    if (!(d.z() > options.min_confidence) || !std::isfinite(d.z()) || !d.head<2>().allFinite()) continue;
    Eigen::Vector2d uv;
    if (!cameras[i]->project(initial, uv)) continue;
    views[used++] = {cameras[i], d.head<2>(), d.z()};
  }
  result.num_views = used;
  if (used < 2) return result;

  Eigen::Vector3d point = initial;
  double cost = detail::refineCost(views, used, point, options);
  result.initial_cost = cost;
  double damping = options.initial_damping;
  for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
    result.iterations = iteration + 1;
    // The reweighted Gauss-Newton model at `point`.
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    for (int i = 0; i < used; ++i) {
      Eigen::Vector2d uv;
      Eigen::Matrix<double, 2, 3> J;
      if (!views[i].camera->projectWithJacobian(point, uv, J)) continue;  // cannot happen: cost was finite
      const Eigen::Vector2d e = uv - views[i].uv;
      double rho, d_rho;
      detail::robustLoss(options.loss, options.loss_scale, e.squaredNorm(), rho, d_rho);
      const double w = views[i].weight * d_rho;
      H.noalias() += w * J.transpose() * J;
      g.noalias() += w * J.transpose() * e;
    }
    if (!(g.cwiseAbs().maxCoeff() > 0.0)) {  // at a stationary point (or NaN)
      result.converged = g.allFinite();
      break;
    }
    bool accepted = false;
    Eigen::Vector3d step = Eigen::Vector3d::Zero();
    for (int attempt = 0; attempt < 10 && !accepted; ++attempt) {
      Eigen::Matrix3d damped = H;
      damped.diagonal() += damping * H.diagonal().cwiseMax(1e-12 * H.trace());
      step = damped.ldlt().solve(-g);
      if (!step.allFinite()) {
        damping *= 10.0;
        continue;
      }
      const double new_cost = detail::refineCost(views, used, point + step, options);
      if (new_cost < cost) {
        point += step;
        cost = new_cost;
        damping = std::max(damping * 0.1, 1e-12);
        accepted = true;
      } else {
        damping *= 10.0;
      }
    }
    if (!accepted) {  // no decrease along the damped steps: a minimum to rounding
      result.converged = true;
      break;
    }
    if (step.norm() < options.step_tolerance) {
      result.converged = true;
      break;
    }
  }
  result.point_in_world = point;
  result.final_cost = cost;
  double sum_squared = 0.0;
  for (int i = 0; i < used; ++i) {
    Eigen::Vector2d uv;
    views[i].camera->project(point, uv);
    sum_squared += (uv - views[i].uv).squaredNorm();
  }
  result.rms_reprojection_px = std::sqrt(sum_squared / used);
  result.status = TriangulationStatus::kOk;
  return result;
}

/// refinePoint() with one (u, v, confidence) per rig camera.
inline RefinedPoint refinePoint(const CameraRig& rig, const std::vector<Eigen::Vector3d>& detections,
                                const Eigen::Vector3d& initial, const RefineOptions& options = {}) {
  check(detections.size() == rig.size(), "refinePoint", "expected one detection per camera, got ", detections.size(),
        " detections for ", rig.size(), " cameras");
  std::vector<const Camera*> cameras;
  for (const Camera& camera : rig) cameras.push_back(&camera);
  return refinePoint(cameras.data(), detections.data(), static_cast<int>(rig.size()), initial, options);
}

/// Refines every finite point of `markers` in place against the detections it was triangulated from (same frames,
/// keypoints in the same order; cameras matched to the rig by name). Points that cannot be refined (see
/// refinePoint()) keep their value. `statuses`, when given, receives frames x markers statuses (kTooFewViews for
/// points that were NaN). `progress(frames_done, frames_total)` is called after each frame.
inline void refineTrajectories(const CameraRig& rig, const Detections& detections, MarkerTrajectories& markers,
                               const RefineOptions& options = {},
                               const std::function<void(int, int)>& progress = {},
                               std::vector<TriangulationStatus>* statuses = nullptr) {
  check(markers.frames == detections.frames && markers.numMarkers() == detections.numKeypoints(),
        "refineTrajectories", "expected markers with the detections' ", detections.frames, " frames and ",
        detections.numKeypoints(), " keypoints, got ", markers.frames, " frames and ", markers.numMarkers(),
        " markers");
  std::vector<const Camera*> cameras;
  for (const std::string& name : detections.camera_names) cameras.push_back(&rig.camera(name));
  const int num_cameras = detections.numCameras();
  if (statuses) {
    statuses->assign(static_cast<std::size_t>(markers.frames) * markers.numMarkers(),
                     TriangulationStatus::kTooFewViews);
  }
  std::vector<Eigen::Vector3d> views(num_cameras);
  for (int f = 0; f < detections.frames; ++f) {
    for (int k = 0; k < detections.numKeypoints(); ++k) {
      const Eigen::Vector3d initial = markers.point(f, k);
      if (!initial.allFinite()) continue;
      for (int c = 0; c < num_cameras; ++c) {
        views[c] = {detections.u(f, c, k), detections.v(f, c, k), detections.confidence(f, c, k)};
      }
      const RefinedPoint refined = refinePoint(cameras.data(), views.data(), num_cameras, initial, options);
      if (refined.ok()) markers.point(f, k) = refined.point_in_world;
      if (statuses) (*statuses)[static_cast<std::size_t>(f) * markers.numMarkers() + k] = refined.status;
    }
    if (progress) progress(f + 1, detections.frames);
  }
}

}  // namespace mmc::triangulation
