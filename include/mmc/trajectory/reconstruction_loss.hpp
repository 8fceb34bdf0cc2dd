// The implicit fit's loss: the seed's reprojection, smoothness and skeleton terms over a whole trial, as a
// TrajectoryLoss (trajectory_loss.hpp) built from the cost functors of costs/.
//
// As the seed computes them (optimize_reconstruction.py of IntelligentSensingAndRehabilitation/MultiCameraTracking),
// in metres:
//   data       = mean over the detections with a finite pixel of w rho(|pi(x) - uv|)       (px^2; w = confidence
//                when above the threshold, else 0, as conf * (conf > 0.5); rho the robust loss of robust_loss.hpp)
//   smoothness = mean over frames and keypoints of |x_{t+1} - x_t|                          (m; stepNormSmoothness)
//   skeleton   = sqrt(mean over limbs of the variance over time of the limb length)       (m; limbLengthSpread)
// The seed's points are in millimetres; its regulariser weights (0.1) apply to millimetre-valued terms, i.e. 100
// on these metre-valued ones (the implicit fit's options say which it uses). The data term's gradient comes from
// MultiViewReprojection (one per frame and keypoint, a free point), the functor the spline and explicit fits solve
// with; a view whose camera the point is behind contributes nothing.
#pragma once

#include <mmc/camera/camera.hpp>
#include <mmc/core/error.hpp>
#include <mmc/core/keypoint_set.hpp>
#include <mmc/core/types.hpp>
#include <mmc/costs/robust_loss.hpp>
#include <mmc/costs/skeleton.hpp>
#include <mmc/costs/smoothness.hpp>
#include <mmc/costs/trajectory_reprojection.hpp>
#include <mmc/trajectory/trajectory_loss.hpp>

#include <Eigen/Core>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

namespace mmc::trajectory {

/// The seed's three terms over the detections of one person (see the top of this file). Keeps pointers to the rig's
/// cameras: the rig must outlive it. Evaluations are const and thread-compatible.
class ReconstructionLoss : public TrajectoryLoss {
 public:
  ReconstructionLoss(const CameraRig& rig, const Detections& detections, const KeypointSet& keypoints,
                     double confidence_threshold = 0.5, const costs::RobustLoss& loss = costs::RobustLoss::paper())
      : frames_(detections.frames), keypoints_(detections.numKeypoints()), limbs_(keypoints.limbs) {
    check(keypoints.names == detections.keypoint_names, "ReconstructionLoss", "keypoint set ", keypoints.name,
          " does not name the detections' keypoints in their order");
    std::vector<const Camera*> cameras;
    for (const std::string& name : detections.camera_names) cameras.push_back(&rig.camera(name));
    std::vector<costs::PixelObservation> views;
    long finite = 0;
    for (int t = 0; t < frames_; ++t) {
      for (int j = 0; j < keypoints_; ++j) {
        views.clear();
        for (int c = 0; c < detections.numCameras(); ++c) {
          const double u = detections.u(t, c, j), v = detections.v(t, c, j), conf = detections.confidence(t, c, j);
          if (!std::isfinite(u) || !std::isfinite(v)) continue;
          ++finite;
          if (conf > confidence_threshold && std::isfinite(conf)) views.push_back({cameras[c], {u, v}, conf});
        }
        if (views.empty()) continue;
        blocks_.push_back({t, j, std::make_unique<costs::MultiViewReprojection>(views, std::vector<double>{1.0}, loss)});
      }
    }
    check(finite > 0, "ReconstructionLoss", "the detections have no finite pixel");
    inverse_count_ = 1.0 / static_cast<double>(finite);
  }

  int frames() const override { return frames_; }
  int keypoints() const override { return keypoints_; }

  double data(const double* points, double* gradient) const override {
    double sum = 0.0;
    Eigen::VectorXd residuals;
    Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> J;
    for (const Block& b : blocks_) {
      const int rows = b.cost->num_residuals();
      residuals.resize(rows);
      J.resize(rows, 3);
      const double* x = points + (static_cast<std::size_t>(b.frame) * keypoints_ + b.keypoint) * 3;
      b.cost->evaluateAt(Eigen::Map<const Eigen::Vector3d>(x), residuals.data(), gradient ? &J : nullptr);
      sum += 0.5 * residuals.squaredNorm();
      if (gradient) {
        Eigen::Map<Eigen::Vector3d>(gradient + (static_cast<std::size_t>(b.frame) * keypoints_ + b.keypoint) * 3) +=
            inverse_count_ * (J.transpose() * residuals);
      }
    }
    return sum * inverse_count_;
  }

  double smoothness(const double* points, double* gradient) const override {
    return costs::stepNormSmoothness(points, frames_, keypoints_, gradient);
  }

  double skeleton(const double* points, double* gradient) const override {
    return costs::limbLengthSpread(points, frames_, keypoints_, limbs_, gradient);
  }

 private:
  struct Block {
    int frame, keypoint;
    std::unique_ptr<costs::MultiViewReprojection> cost;
  };
  int frames_, keypoints_;
  std::vector<std::pair<int, int>> limbs_;
  std::vector<Block> blocks_;
  double inverse_count_ = 1.0;
};

}  // namespace mmc::trajectory
