// The loss interface the trajectory fits train against: one trial's 3D keypoint trajectories in, value and gradient
// out (the implicit MLP of implicit_mlp.hpp calls it; the loss terms behind it live in costs/).
#pragma once

namespace mmc::trajectory {

/// A loss over a whole trial's 3D keypoint trajectories. `points` is frames x keypoints x 3 (metres, world frame,
/// row-major, as MarkerTrajectories::xyz). Each term returns its value and ADDS its gradient with respect to the
/// points into `gradient` (same layout) when gradient is not null.
class TrajectoryLoss {
 public:
  virtual ~TrajectoryLoss() = default;
  virtual int frames() const = 0;
  virtual int keypoints() const = 0;
  virtual double data(const double* points, double* gradient) const = 0;        // robust reprojection
  virtual double smoothness(const double* points, double* gradient) const = 0;  // temporal regulariser
  virtual double skeleton(const double* points, double* gradient) const = 0;    // limb-length consistency
};

}  // namespace mmc::trajectory
