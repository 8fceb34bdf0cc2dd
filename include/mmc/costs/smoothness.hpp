// Temporal smoothness terms of a 3D trajectory: the seed's L1 of step norms and a squared-acceleration form.
//
// Parameter blocks are 3D points (m, world frame): consecutive frames of a free trajectory, or consecutive control
// points of a uniform B-spline (whose second difference over h^2 is the curve's acceleration at the knot).
//   StepNormSmoothness (the seed's smoothness_loss in multi_camera/analysis/optimize_reconstruction.py of
//     IntelligentSensingAndRehabilitation/MultiCameraTracking: the mean over frames and keypoints of |x_{t+1} - x_t|):
//     one residual r = sqrt(w) (|d|^2 + eps^2)^(1/4), d = x_{t+1} - x_t, so that 0.5 r^2 = 0.5 w sqrt(|d|^2 + eps^2),
//     an L1 of the step norm smoothed below eps (m) so that its derivative exists at d = 0.
//   AccelerationSmoothness: three residuals (x_{t-1} - 2 x_t + x_{t+1}) / (h^2 sigma) (dimensionless), a Gaussian
//     prior of standard deviation sigma (m/s^2) on the acceleration (h the spacing, s).
// stepNormSmoothness() is the seed's term as plain math with its gradient, over a whole trajectory array.
#pragma once

#include <mmc/core/error.hpp>

#include <ceres/autodiff_cost_function.h>

#include <Eigen/Core>

#include <cmath>

namespace mmc::costs {

/// The seed's smoothness, one step: blocks x_t [3], x_{t+1} [3] (m); one residual, see the top of this file.
struct StepNormSmoothness {
  static constexpr int kNumResiduals = 1;

  /// `weight` w >= 0 (1/m), `epsilon` > 0 (m; 0.1 mm by default, far below a step of a moving keypoint at 30 fps).
  explicit StepNormSmoothness(double weight = 1.0, double epsilon = 1e-4) : sqrt_weight_(std::sqrt(weight)), epsilon_(epsilon) {
    check(std::isfinite(weight) && weight >= 0.0, "StepNormSmoothness", "expected a finite weight >= 0, got ", weight);
    check(std::isfinite(epsilon) && epsilon > 0.0, "StepNormSmoothness", "expected epsilon > 0, got ", epsilon);
  }

  template <typename T>
  bool operator()(const T* const x0, const T* const x1, T* residual) const {
    using std::sqrt;
    const T dx = x1[0] - x0[0], dy = x1[1] - x0[1], dz = x1[2] - x0[2];
    residual[0] = T(sqrt_weight_) * sqrt(sqrt(dx * dx + dy * dy + dz * dz + T(epsilon_ * epsilon_)));
    return true;
  }

  /// Factory to hide the construction of the CostFunction object from the client code.
  static ceres::CostFunction* Create(double weight = 1.0, double epsilon = 1e-4) {
    return new ceres::AutoDiffCostFunction<StepNormSmoothness, kNumResiduals, 3, 3>(new StepNormSmoothness(weight, epsilon));
  }

 private:
  double sqrt_weight_;
  double epsilon_;
};

/// Squared acceleration: blocks x_{t-1}, x_t, x_{t+1} [3] (m); residuals (x_{t-1} - 2 x_t + x_{t+1}) / (h^2 sigma).
struct AccelerationSmoothness {
  static constexpr int kNumResiduals = 3;

  /// `spacing` h (s) between the points, `sigma` (m/s^2) the acceleration's prior standard deviation.
  AccelerationSmoothness(double spacing, double sigma) : scale_(1.0 / (spacing * spacing * sigma)) {
    check(std::isfinite(spacing) && spacing > 0.0, "AccelerationSmoothness", "expected a spacing > 0 s, got ", spacing);
    check(std::isfinite(sigma) && sigma > 0.0, "AccelerationSmoothness", "expected sigma > 0 m/s^2, got ", sigma);
  }

  template <typename T>
  bool operator()(const T* const x0, const T* const x1, const T* const x2, T* residuals) const {
    for (int i = 0; i < 3; ++i) residuals[i] = T(scale_) * (x0[i] - T(2.0) * x1[i] + x2[i]);
    return true;
  }

  /// Factory to hide the construction of the CostFunction object from the client code.
  static ceres::CostFunction* Create(double spacing, double sigma) {
    return new ceres::AutoDiffCostFunction<AccelerationSmoothness, kNumResiduals, 3, 3, 3>(
        new AccelerationSmoothness(spacing, sigma));
  }

 private:
  double scale_;
};

/// The seed's smoothness over a whole trajectory: mean over frames t < F-1 and points j of |x_{t+1,j} - x_{t,j}| (m),
/// skipping steps with a non-finite end (NaN-mean, as the seed's jnp.nanmean). `points` is frames x num_points x 3,
/// row-major; `gradient` (same layout, may be null) receives d(value)/d(points) added to it. 0 without any step.
inline double stepNormSmoothness(const double* points, int frames, int num_points, double* gradient = nullptr) {
  double sum = 0.0;
  long count = 0;
  const long stride = 3L * num_points;
  for (int t = 0; t + 1 < frames; ++t) {
    for (int j = 0; j < num_points; ++j) {
      const Eigen::Map<const Eigen::Vector3d> a(points + t * stride + 3 * j), b(points + (t + 1) * stride + 3 * j);
      const Eigen::Vector3d d = b - a;
      if (!d.allFinite()) continue;
      sum += d.norm();
      ++count;
    }
  }
  if (count == 0) return 0.0;
  if (gradient) {
    for (int t = 0; t + 1 < frames; ++t) {
      for (int j = 0; j < num_points; ++j) {
        const Eigen::Map<const Eigen::Vector3d> a(points + t * stride + 3 * j), b(points + (t + 1) * stride + 3 * j);
        const Eigen::Vector3d d = b - a;
        const double n = d.norm();
        if (!d.allFinite() || n == 0.0) continue;  // subgradient 0 at a zero step
        const Eigen::Vector3d g = d / (n * static_cast<double>(count));
        Eigen::Map<Eigen::Vector3d>(gradient + t * stride + 3 * j) -= g;
        Eigen::Map<Eigen::Vector3d>(gradient + (t + 1) * stride + 3 * j) += g;
      }
    }
  }
  return sum / static_cast<double>(count);
}

}  // namespace mmc::costs
