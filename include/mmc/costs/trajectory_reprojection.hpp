// The robust multi-view reprojection term of a trajectory point: one keypoint at one time, seen by several cameras,
// where the point is a fixed linear combination of parameter blocks (a B-spline's control points, or one free point).
//
// Point: X = sum_k beta_k c_k, c_k [3] (m, world frame) the parameter blocks, beta_k the basis weights at that time
// (trajectory/bspline.hpp; one block with beta = 1 for a free point). For every view v that saw the keypoint with a
// confidence above the threshold, e_v = pi_v(X) - uv_v (px, Camera::project: the one camera model) and the residual
// pair is sqrt(w_v) f(|e_v|) e_v (costs/robust_loss.hpp), so that the block's cost is
//   0.5 |r|^2 = sum_v w_v rho(|e_v|),      w_v = the detector's confidence (the seed: conf * (conf > 0.5)).
// Two residuals per view. A point behind the camera of one of its views has no residual: Evaluate returns false, so
// that Ceres rejects the step (a zero residual there would invite the solver to hide a point behind a camera).
// Build the block only from views whose camera sees the initial point in front (reconstruct() does).
// MultiViewReprojection has the analytic Jacobian (d uv / d X from Camera::projectWithJacobian, times beta_k, with the
// robust scale's derivative); MultiViewReprojectionFunctor<CameraModel> is its autodiff twin over the templated
// reprojectionResidual() of costs/reprojection.hpp, for tests and for users who compose their own terms.
#pragma once

#include <mmc/camera/camera.hpp>
#include <mmc/core/error.hpp>
#include <mmc/costs/reprojection.hpp>
#include <mmc/costs/robust_loss.hpp>

#include <ceres/cost_function.h>
#include <ceres/dynamic_autodiff_cost_function.h>

#include <Eigen/Core>

#include <cmath>
#include <utility>
#include <vector>

namespace mmc::costs {

/// One camera's detection of a keypoint: the camera (must outlive the cost), the raw pixel (px, with distortion) and
/// the weight (the detector's confidence).
struct PixelObservation {
  const Camera* camera = nullptr;
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();
  double weight = 1.0;
};

namespace detail {
inline void checkTrajectoryPoint(const std::vector<PixelObservation>& views, const std::vector<double>& basis,
                                 const RobustLoss& loss, const char* where) {
  check(!views.empty(), where, "expected at least one view");
  check(!basis.empty(), where, "expected at least one basis weight");
  for (const double b : basis) check(std::isfinite(b), where, "expected finite basis weights, got ", b);
  for (const PixelObservation& v : views) {
    check(v.camera != nullptr, where, "a view has no camera");
    checkObservation(v.uv, v.weight, where);
  }
  loss.validate(where);
}
}  // namespace detail

/// Robust reprojection of X = sum_k beta_k c_k into every view (see the top of this file), analytic Jacobians.
/// Parameter blocks: basis.size() blocks of 3 (c_k, m). Residuals: 2 per view (px, robustly scaled).
class MultiViewReprojection : public ceres::CostFunction {
 public:
  MultiViewReprojection(std::vector<PixelObservation> views, std::vector<double> basis,
                        const RobustLoss& loss = RobustLoss::paper())
      : views_(std::move(views)), basis_(std::move(basis)), loss_(loss) {
    detail::checkTrajectoryPoint(views_, basis_, loss_, "MultiViewReprojection");
    set_num_residuals(2 * static_cast<int>(views_.size()));
    for (std::size_t k = 0; k < basis_.size(); ++k) mutable_parameter_block_sizes()->push_back(3);
    sqrt_weight_.reserve(views_.size());
    for (const PixelObservation& v : views_) sqrt_weight_.push_back(std::sqrt(v.weight));
  }

  /// The point X at these parameters.
  Eigen::Vector3d point(double const* const* parameters) const {
    Eigen::Vector3d x = Eigen::Vector3d::Zero();
    for (std::size_t k = 0; k < basis_.size(); ++k) x += basis_[k] * Eigen::Map<const Eigen::Vector3d>(parameters[k]);
    return x;
  }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const int rows = num_residuals();
    if (!jacobians) return evaluateAt(point(parameters), residuals, nullptr) == 0;
    Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> J_point(rows, 3);
    if (evaluateAt(point(parameters), residuals, &J_point) > 0) return false;
    for (std::size_t k = 0; k < basis_.size(); ++k) {
      if (!jacobians[k]) continue;
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(jacobians[k], rows, 3) = basis_[k] * J_point;
    }
    return true;
  }

  /// The residuals at the point X (m) and, when J_wrt_point is given, their Jacobian with respect to X (rows x 3).
  /// Views whose camera X is behind get zero residuals and Jacobian rows; returns how many there were. (Evaluate()
  /// fails for any; gradient-based callers such as the implicit fit's loss skip them.)
  int evaluateAt(const Eigen::Vector3d& x, double* residuals,
                 Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>* J_wrt_point) const {
    int behind = 0;
    for (int v = 0; v < static_cast<int>(views_.size()); ++v) {
      Eigen::Vector2d uv;
      Eigen::Matrix<double, 2, 3> J;
      double* r = residuals + 2 * v;
      if (!views_[v].camera->projectWithJacobian(x, uv, J)) {
        r[0] = r[1] = 0.0;
        if (J_wrt_point) J_wrt_point->middleRows<2>(2 * v).setZero();
        ++behind;
        continue;
      }
      const Eigen::Vector2d e = uv - views_[v].uv;
      const double norm = e.norm();
      double f, df;
      robustScaleAndDerivative(loss_, norm, f, df);
      const double s = sqrt_weight_[v];
      r[0] = s * f * e.x();
      r[1] = s * f * e.y();
      if (!J_wrt_point) continue;
      // d(f e)/dX = f J + e (df/dr) (e^T J) / r
      Eigen::Matrix<double, 2, 3> Jr = f * J;
      if (df != 0.0 && norm > 0.0) Jr += (df / norm) * e * (e.transpose() * J);
      J_wrt_point->middleRows<2>(2 * v) = s * Jr;
    }
    return behind;
  }

  const std::vector<PixelObservation>& views() const { return views_; }
  const std::vector<double>& basis() const { return basis_; }

 private:
  std::vector<PixelObservation> views_;
  std::vector<double> basis_;
  RobustLoss loss_;
  std::vector<double> sqrt_weight_;
};

/// The autodiff twin of MultiViewReprojection: the same residuals from the templated Camera::project (the one camera
/// model, evaluated on Jets), for tests and for users who compose their own terms. Use through Create().
struct MultiViewReprojectionFunctor {
  MultiViewReprojectionFunctor(std::vector<PixelObservation> views, std::vector<double> basis, const RobustLoss& loss)
      : views_(std::move(views)), basis_(std::move(basis)), loss_(loss) {
    detail::checkTrajectoryPoint(views_, basis_, loss_, "MultiViewReprojectionFunctor");
  }

  template <typename T>
  bool operator()(T const* const* parameters, T* residuals) const {
    using std::sqrt;
    Eigen::Matrix<T, 3, 1> x = Eigen::Matrix<T, 3, 1>::Zero();
    for (std::size_t k = 0; k < basis_.size(); ++k)
      x += T(basis_[k]) * Eigen::Map<const Eigen::Matrix<T, 3, 1>>(parameters[k]);
    for (std::size_t v = 0; v < views_.size(); ++v) {
      Eigen::Matrix<T, 2, 1> uv;
      T* r = residuals + 2 * v;
      if (!views_[v].camera->project(x, uv)) return false;
      const T e0 = uv.x() - T(views_[v].uv.x()), e1 = uv.y() - T(views_[v].uv.y());
      const T scale = T(std::sqrt(views_[v].weight)) * robustScale(loss_, sqrt(e0 * e0 + e1 * e1));
      r[0] = scale * e0;
      r[1] = scale * e1;
    }
    return true;
  }

  /// Factory to hide the construction of the CostFunction object from the client code.
  static ceres::CostFunction* Create(std::vector<PixelObservation> views, std::vector<double> basis,
                                     const RobustLoss& loss = RobustLoss::paper()) {
    const int num_blocks = static_cast<int>(basis.size()), num_views = static_cast<int>(views.size());
    auto* cost = new ceres::DynamicAutoDiffCostFunction<MultiViewReprojectionFunctor, 4>(
        new MultiViewReprojectionFunctor(std::move(views), std::move(basis), loss));
    for (int k = 0; k < num_blocks; ++k) cost->AddParameterBlock(3);
    cost->SetNumResiduals(2 * num_views);
    return cost;
  }

 private:
  std::vector<PixelObservation> views_;
  std::vector<double> basis_;
  RobustLoss loss_;
};

}  // namespace mmc::costs
