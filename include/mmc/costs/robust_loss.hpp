// The robust loss on a pixel residual norm: quadratic near zero, linear beyond a knee, flatter again in the tail.
//
// Published pipeline (Cotton et al. 2023, Sec. II-C): "a Huber loss that is quadratic within 5 px, linear beyond,
// with the slope reduced again after 10 px" on |pi(X) - uv|. On the residual norm r (px):
//   rho(r) = r^2 / 2                              r <= a            (a = quadratic_px)
//          = a (r - a / 2)                        a < r <= b        (b = linear_px)
//          = a (b - a / 2) + s a (r - b)          r > b             (s = tail_slope)
// rho is C1 at a and continuous (slope a -> s a) at b. The seed's code (huber() in
// multi_camera/analysis/optimize_reconstruction.py of IntelligentSensingAndRehabilitation/MultiCameraTracking) is
// the same shape with a = 5 px and the tail starting where rho reaches a cap (100 with robust_loss=True, 10000 by
// default): b = cap / a + a / 2 = 22.5 px, s = 0.1. Both are presets of RobustLoss; the paper's (5, 10, 0.1) is the
// default: it is the published text, and its earlier knee limits what a wrong but confident detection (another limb,
// another person: tens of px) can pull.
//
// Three views of the same function, so that every solver uses one loss:
//   - plain math: RobustLoss::value / derivative (r in px);
//   - a ceres::LossFunction on the squared norm (PixelRobustLoss), for problems whose residual block is one 2D pixel
//     error: Ceres' cost 0.5 rho_c(s) with rho_c(s) = 2 rho(sqrt(s));
//   - a "square-rooted" residual for cost functions that hold several views in one block (robustScale()): the
//     pixel error e is returned as f(|e|) e with f(r) = sqrt(2 rho(r)) / r, so that 0.5 |f e|^2 = rho(|e|) exactly
//     and f = 1 in the quadratic zone (no singularity at e = 0).
#pragma once

#include <mmc/core/error.hpp>

#include <ceres/loss_function.h>

#include <cmath>
#include <string>

namespace mmc::costs {

/// Shape of the robust pixel loss (see the top of this file). All in pixels; `tail_slope` is the ratio of the
/// slope beyond linear_px to the slope a between the knees.
struct RobustLoss {
  double quadratic_px = 5.0;  ///< a: quadratic below
  double linear_px = 10.0;    ///< b: linear between a and b
  double tail_slope = 0.1;    ///< s: slope s * a beyond b

  /// The paper's loss: quadratic within 5 px, linear beyond, slope reduced to 0.1 after 10 px (the default).
  static RobustLoss paper() { return {5.0, 10.0, 0.1}; }
  /// The seed's code: Huber with delta 5 px whose value is capped at `cap` (100 with its robust_loss=True) with
  /// slope 0.1 beyond: the tail starts at cap / 5 + 2.5 px (22.5 px).
  static RobustLoss seed(double cap = 100.0) { return {5.0, cap / 5.0 + 2.5, 0.1}; }
  /// Plain least squares (no knee within any finite residual).
  static RobustLoss quadratic() { return {INFINITY, INFINITY, 1.0}; }

  /// Throws mmc::Error unless 0 < a <= b and 0 <= s <= 1.
  void validate(const std::string& where = "RobustLoss") const {
    check(quadratic_px > 0.0 && linear_px >= quadratic_px && !std::isnan(linear_px), where,
          "expected 0 < quadratic_px <= linear_px, got ", quadratic_px, " and ", linear_px);
    check(tail_slope >= 0.0 && tail_slope <= 1.0, where, "expected a tail slope in [0, 1], got ", tail_slope);
  }

  /// rho(r) (px^2), r >= 0 the residual norm.
  double value(double r) const {
    const double a = quadratic_px, b = linear_px;
    if (r <= a) return 0.5 * r * r;
    if (r <= b) return a * (r - 0.5 * a);
    return a * (b - 0.5 * a) + tail_slope * a * (r - b);
  }
  /// d rho / d r (px).
  double derivative(double r) const {
    if (r <= quadratic_px) return r;
    return r <= linear_px ? quadratic_px : tail_slope * quadratic_px;
  }
};

/// f(r) = sqrt(2 rho(r)) / r and df/dr for the square-rooted residual f(|e|) e (see the top of this file); f = 1,
/// df/dr = 0 in the quadratic zone. Templated so that autodiff twins use the same formula.
template <typename T>
T robustScale(const RobustLoss& loss, const T& r) {
  using std::sqrt;
  if (!(r > T(loss.quadratic_px))) return T(1.0);
  const double a = loss.quadratic_px, b = loss.linear_px;
  const T rho = r <= T(b) ? T(a) * (r - T(0.5 * a)) : T(a * (b - 0.5 * a)) + T(loss.tail_slope * a) * (r - T(b));
  return sqrt(T(2.0) * rho) / r;
}

/// robustScale() and its derivative with respect to r.
inline void robustScaleAndDerivative(const RobustLoss& loss, double r, double& f, double& df_dr) {
  if (!(r > loss.quadratic_px)) {
    f = 1.0;
    df_dr = 0.0;
    return;
  }
  const double g = std::sqrt(2.0 * loss.value(r));  // g = sqrt(2 rho), g' = rho' / g
  f = g / r;
  df_dr = (loss.derivative(r) / g * r - g) / (r * r);
}

/// RobustLoss as a ceres::LossFunction on the squared norm s of a residual block (one pixel error): rho_c(s) =
/// 2 rho(sqrt(s)), so that Ceres' 0.5 rho_c equals rho; rho_c'(s) = rho'(r) / r, rho_c''(s) = (rho''(r) r - rho'(r))
/// / (2 r^3). Wrap in ceres::ScaledLoss for a per-observation weight (e.g. the detector's confidence).
class PixelRobustLoss : public ceres::LossFunction {
 public:
  explicit PixelRobustLoss(const RobustLoss& loss = RobustLoss::paper()) : loss_(loss) { loss_.validate("PixelRobustLoss"); }

  void Evaluate(double s, double rho[3]) const override {
    const double a = loss_.quadratic_px;
    if (!(s > a * a)) {
      rho[0] = s;
      rho[1] = 1.0;
      rho[2] = 0.0;
      return;
    }
    const double r = std::sqrt(s);
    const double slope = loss_.derivative(r);  // rho'(r), constant beyond a
    rho[0] = 2.0 * loss_.value(r);
    rho[1] = slope / r;
    rho[2] = -slope / (2.0 * s * r);
  }

  const RobustLoss& loss() const { return loss_; }

 private:
  RobustLoss loss_;
};

}  // namespace mmc::costs
