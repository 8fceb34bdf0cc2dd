// Camera-model policies: stateless, templated projection, distortion and undistortion (Brown-Conrady, k1-only, fisheye).
//
// Every policy works on one parameter block `params = [fx, fy, cx, cy, distortion...]` (kNumParams values) and is
// used unchanged for calibration, triangulation, reconstruction, fitting and overlays. The templated functions take
// T = double, float or ceres::Jet (math functions are called unqualified after `using std::...`, so Jets find their
// overloads); the Jacobian and undistortion functions are for double. Pixels follow OpenCV: the origin is the centre
// of the top-left pixel, u to the right, v down; camera frame x right, y down, z forward. Skew is not supported.
#pragma once

#include <cmath>

namespace mmc {

/// Points with a depth z <= kMinDepth (m) in the camera frame are on or behind the camera: never projected.
inline constexpr double kMinDepth = 1e-6;

/// Default stopping rule of the iterative undistortion: a Newton step smaller than kUndistortTolerance (normalised
/// coordinates for Brown-Conrady, radians of the ray angle for the fisheye model; ~1e-9 px at f = 1000 px), within
/// kUndistortMaxIterations steps. Newton converges quadratically, so the result is exact to rounding once it stops.
inline constexpr double kUndistortTolerance = 1e-12;
inline constexpr int kUndistortMaxIterations = 50;

namespace detail {

/// What the pinhole-based models share: the parameter layout [fx, fy, cx, cy, distortion...], the perspective
/// division (x, y) = (X / Z, Y / Z), the pixel mapping u = fx x_d + cx, v = fy y_d + cy, its Jacobians, and a Newton
/// inversion of the distortion. `Model` supplies distort() and distortWithJacobian() on normalised coordinates.
template <typename Model, int NumDistortion>
struct PinholeModel {
  static constexpr int kNumIntrinsics = 4;  ///< fx, fy, cx, cy (px)
  static constexpr int kNumDistortion = NumDistortion;
  static constexpr int kNumParams = kNumIntrinsics + kNumDistortion;

  /// Projects a point in the camera frame (m) to a pixel. Returns false, leaving uv untouched, when the point is not
  /// in front of the camera (z <= kMinDepth, or z is NaN).
  template <typename T>
  static bool project(const T* params, const T* p_in_camera, T* uv) {
    if (!(p_in_camera[2] > T(kMinDepth))) return false;
    const T xy[2] = {p_in_camera[0] / p_in_camera[2], p_in_camera[1] / p_in_camera[2]};
    T xy_distorted[2];
    Model::distort(params + kNumIntrinsics, xy, xy_distorted);
    uv[0] = params[0] * xy_distorted[0] + params[2];
    uv[1] = params[1] * xy_distorted[1] + params[3];
    return true;
  }

  /// project() with analytic Jacobians: J_uv_wrt_point is 2x3 row-major (d uv / d p_in_camera), J_uv_wrt_params is
  /// 2 x kNumParams row-major; either may be null. Returns false (nothing written) behind the camera.
  static bool projectWithJacobian(const double* params, const double* p_in_camera, double* uv, double* J_uv_wrt_point,
                                  double* J_uv_wrt_params) {
    const double z = p_in_camera[2];
    if (!(z > kMinDepth)) return false;
    const double inv_z = 1.0 / z;
    const double xy[2] = {p_in_camera[0] * inv_z, p_in_camera[1] * inv_z};
    double xy_distorted[2];
    double J_distorted_wrt_xy[4];
    double J_distorted_wrt_distortion[2 * kNumDistortion];
    Model::distortWithJacobian(params + kNumIntrinsics, xy, xy_distorted, J_distorted_wrt_xy,
                               J_uv_wrt_params ? J_distorted_wrt_distortion : nullptr);
    const double f[2] = {params[0], params[1]};
    uv[0] = f[0] * xy_distorted[0] + params[2];
    uv[1] = f[1] * xy_distorted[1] + params[3];
    if (J_uv_wrt_point) {
      // d(x, y) / d(X, Y, Z) = [[1/z, 0, -x/z], [0, 1/z, -y/z]]
      for (int row = 0; row < 2; ++row) {
        const double a = f[row] * J_distorted_wrt_xy[2 * row + 0];
        const double b = f[row] * J_distorted_wrt_xy[2 * row + 1];
        J_uv_wrt_point[3 * row + 0] = a * inv_z;
        J_uv_wrt_point[3 * row + 1] = b * inv_z;
        J_uv_wrt_point[3 * row + 2] = -(a * xy[0] + b * xy[1]) * inv_z;
      }
    }
    if (J_uv_wrt_params) {
      double* J_u = J_uv_wrt_params;
      double* J_v = J_uv_wrt_params + kNumParams;
      for (int i = 0; i < kNumParams; ++i) J_u[i] = J_v[i] = 0.0;
      J_u[0] = xy_distorted[0];  // d u / d fx
      J_u[2] = 1.0;              // d u / d cx
      J_v[1] = xy_distorted[1];  // d v / d fy
      J_v[3] = 1.0;              // d v / d cy
      for (int k = 0; k < kNumDistortion; ++k) {
        J_u[kNumIntrinsics + k] = f[0] * J_distorted_wrt_distortion[k];
        J_v[kNumIntrinsics + k] = f[1] * J_distorted_wrt_distortion[kNumDistortion + k];
      }
    }
    return true;
  }

  /// Inverts distort() by Newton's method on the 2x2 system distort(xy) = xy_distorted, starting at xy_distorted.
  /// Returns false (xy untouched) when it does not converge within max_iterations, meets a non-finite value, or
  /// leaves the region where the distortion map preserves orientation (det J <= 0: beyond the fold of a strongly
  /// negative k1, where no unique inverse exists).
  static bool undistort(const double* distortion, const double* xy_distorted, double* xy,
                        int max_iterations = kUndistortMaxIterations, double tolerance = kUndistortTolerance) {
    using std::abs;
    using std::isfinite;
    if (!isfinite(xy_distorted[0]) || !isfinite(xy_distorted[1])) return false;
    double estimate[2] = {xy_distorted[0], xy_distorted[1]};
    for (int iteration = 0; iteration < max_iterations; ++iteration) {
      double distorted[2];
      double J[4];
      Model::distortWithJacobian(distortion, estimate, distorted, J, nullptr);
      const double rx = distorted[0] - xy_distorted[0];
      const double ry = distorted[1] - xy_distorted[1];
      const double det = J[0] * J[3] - J[1] * J[2];
      if (!(det > 0.0) || !isfinite(det)) return false;
      const double step_x = (J[3] * rx - J[1] * ry) / det;
      const double step_y = (J[0] * ry - J[2] * rx) / det;
      estimate[0] -= step_x;
      estimate[1] -= step_y;
      if (!isfinite(estimate[0]) || !isfinite(estimate[1])) return false;
      if (abs(step_x) <= tolerance && abs(step_y) <= tolerance) {
        xy[0] = estimate[0];
        xy[1] = estimate[1];
        return true;
      }
    }
    return false;
  }
};

}  // namespace detail

/// OpenCV's pinhole model with Brown-Conrady distortion, params = [fx, fy, cx, cy, k1, k2, p1, p2, k3].
/// Source: OpenCV calib3d, "Camera Calibration and 3D Reconstruction" (detailed description), with k4..k6 and the
/// thin-prism and tilt terms zero: r^2 = x^2 + y^2,
///   x_d = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2),
///   y_d = y (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 y^2) + 2 p2 x y.
/// Its coefficients are OpenCV's distCoeffs (k1, k2, p1, p2, k3) in that order.
struct BrownConrady : detail::PinholeModel<BrownConrady, 5> {
  static constexpr const char* kName = "brown_conrady";

  /// distortion = [k1, k2, p1, p2, k3]; xy and xy_distorted are normalised coordinates.
  template <typename T>
  static void distort(const T* distortion, const T* xy, T* xy_distorted) {
    const T& k1 = distortion[0];
    const T& k2 = distortion[1];
    const T& p1 = distortion[2];
    const T& p2 = distortion[3];
    const T& k3 = distortion[4];
    const T& x = xy[0];
    const T& y = xy[1];
    const T x2 = x * x;
    const T y2 = y * y;
    const T xy2 = T(2) * x * y;
    const T r2 = x2 + y2;
    const T radial = T(1) + r2 * (k1 + r2 * (k2 + r2 * k3));
    xy_distorted[0] = x * radial + p1 * xy2 + p2 * (r2 + T(2) * x2);
    xy_distorted[1] = y * radial + p1 * (r2 + T(2) * y2) + p2 * xy2;
  }

  /// distort() with J_distorted_wrt_xy (2x2 row-major) and J_distorted_wrt_distortion (2x5 row-major, nullable).
  static void distortWithJacobian(const double* distortion, const double* xy, double* xy_distorted,
                                  double* J_distorted_wrt_xy, double* J_distorted_wrt_distortion) {
    const double k1 = distortion[0], k2 = distortion[1], p1 = distortion[2], p2 = distortion[3], k3 = distortion[4];
    const double x = xy[0], y = xy[1];
    const double x2 = x * x, y2 = y * y, r2 = x2 + y2, r4 = r2 * r2, r6 = r4 * r2;
    const double radial = 1.0 + k1 * r2 + k2 * r4 + k3 * r6;
    const double d_radial_d_r2 = k1 + 2.0 * k2 * r2 + 3.0 * k3 * r4;
    xy_distorted[0] = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x2);
    xy_distorted[1] = y * radial + p1 * (r2 + 2.0 * y2) + 2.0 * p2 * x * y;
    J_distorted_wrt_xy[0] = radial + 2.0 * x2 * d_radial_d_r2 + 2.0 * p1 * y + 6.0 * p2 * x;
    J_distorted_wrt_xy[1] = 2.0 * x * y * d_radial_d_r2 + 2.0 * p1 * x + 2.0 * p2 * y;
    J_distorted_wrt_xy[2] = 2.0 * x * y * d_radial_d_r2 + 2.0 * p1 * x + 2.0 * p2 * y;
    J_distorted_wrt_xy[3] = radial + 2.0 * y2 * d_radial_d_r2 + 6.0 * p1 * y + 2.0 * p2 * x;
    if (J_distorted_wrt_distortion) {
      double* J_x = J_distorted_wrt_distortion;
      double* J_y = J_distorted_wrt_distortion + kNumDistortion;
      J_x[0] = x * r2, J_x[1] = x * r4, J_x[2] = 2.0 * x * y, J_x[3] = r2 + 2.0 * x2, J_x[4] = x * r6;
      J_y[0] = y * r2, J_y[1] = y * r4, J_y[2] = r2 + 2.0 * y2, J_y[3] = 2.0 * x * y, J_y[4] = y * r6;
    }
  }
};

/// Brown-Conrady with the first radial term only, params = [fx, fy, cx, cy, k1]: the model the published pipeline
/// (Cotton et al. 2023) calibrated. x_d = x (1 + k1 r^2), y_d = y (1 + k1 r^2); OpenCV's model with k2 = p1 = p2 =
/// k3 = 0 (OpenCV calib3d, as for BrownConrady).
struct BrownConradyK1 : detail::PinholeModel<BrownConradyK1, 1> {
  static constexpr const char* kName = "brown_conrady_k1";

  /// distortion = [k1]; xy and xy_distorted are normalised coordinates.
  template <typename T>
  static void distort(const T* distortion, const T* xy, T* xy_distorted) {
    const T radial = T(1) + distortion[0] * (xy[0] * xy[0] + xy[1] * xy[1]);
    xy_distorted[0] = xy[0] * radial;
    xy_distorted[1] = xy[1] * radial;
  }

  /// distort() with J_distorted_wrt_xy (2x2 row-major) and J_distorted_wrt_distortion (2x1, nullable).
  static void distortWithJacobian(const double* distortion, const double* xy, double* xy_distorted,
                                  double* J_distorted_wrt_xy, double* J_distorted_wrt_distortion) {
    const double k1 = distortion[0];
    const double x = xy[0], y = xy[1];
    const double r2 = x * x + y * y;
    const double radial = 1.0 + k1 * r2;
    xy_distorted[0] = x * radial;
    xy_distorted[1] = y * radial;
    J_distorted_wrt_xy[0] = radial + 2.0 * k1 * x * x;
    J_distorted_wrt_xy[1] = 2.0 * k1 * x * y;
    J_distorted_wrt_xy[2] = 2.0 * k1 * x * y;
    J_distorted_wrt_xy[3] = radial + 2.0 * k1 * y * y;
    if (J_distorted_wrt_distortion) {
      J_distorted_wrt_distortion[0] = x * r2;
      J_distorted_wrt_distortion[1] = y * r2;
    }
  }
};

/// OpenCV's fisheye model (equidistant projection with a polynomial in the ray angle), params = [fx, fy, cx, cy, k1,
/// k2, k3, k4]. Source: OpenCV calib3d "Fisheye camera model" (cv::fisheye), with skew alpha = 0: for (a, b) =
/// (X / Z, Y / Z), r^2 = a^2 + b^2, theta = atan(r),
///   theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8),
///   (x_d, y_d) = (theta_d / r) (a, b).
/// Valid for rays up to 90 degrees from the optical axis (z > 0). Near the axis (r^2 < kSeriesRadius2) theta_d / r is
/// replaced by its Taylor series 1 + (k1 - 1/3) r^2 + (1/5 - k1 + k2) r^4 (error O(r^6) < 1e-18), which keeps
/// derivatives finite at r = 0, where sqrt() has none (OpenCV uses theta_d / r = 1 for r < 1e-8).
struct Fisheye : detail::PinholeModel<Fisheye, 4> {
  static constexpr const char* kName = "fisheye";
  static constexpr double kSeriesRadius2 = 1e-6;

  /// distortion = [k1, k2, k3, k4]; xy are pinhole-normalised coordinates (a, b), xy_distorted the fisheye ones.
  template <typename T>
  static void distort(const T* distortion, const T* xy, T* xy_distorted) {
    using std::atan;
    using std::sqrt;
    const T& k1 = distortion[0];
    const T& k2 = distortion[1];
    const T& k3 = distortion[2];
    const T& k4 = distortion[3];
    const T r2 = xy[0] * xy[0] + xy[1] * xy[1];
    T scale;  // theta_d / r
    if (r2 < T(kSeriesRadius2)) {
      scale = T(1) + r2 * ((k1 - T(1.0 / 3.0)) + r2 * (T(0.2) - k1 + k2));
    } else {
      const T r = sqrt(r2);
      const T theta = atan(r);
      const T theta2 = theta * theta;
      const T theta_d = theta * (T(1) + theta2 * (k1 + theta2 * (k2 + theta2 * (k3 + theta2 * k4))));
      scale = theta_d / r;
    }
    xy_distorted[0] = scale * xy[0];
    xy_distorted[1] = scale * xy[1];
  }

  /// distort() with J_distorted_wrt_xy (2x2 row-major) and J_distorted_wrt_distortion (2x4 row-major, nullable).
  static void distortWithJacobian(const double* distortion, const double* xy, double* xy_distorted,
                                  double* J_distorted_wrt_xy, double* J_distorted_wrt_distortion) {
    using std::atan;
    using std::sqrt;
    const double k1 = distortion[0], k2 = distortion[1], k3 = distortion[2], k4 = distortion[3];
    const double a = xy[0], b = xy[1];
    const double r2 = a * a + b * b;
    double scale;               // s = theta_d / r
    double d_scale_d_r2;        // ds / d(r^2)
    double d_scale_d_k[4];      // ds / dk_i = theta^(2i+1) / r
    if (r2 < kSeriesRadius2) {  // the series of distort(), differentiated as it stands
      const double c1 = k1 - 1.0 / 3.0, c2 = 0.2 - k1 + k2;
      scale = 1.0 + r2 * (c1 + r2 * c2);
      d_scale_d_r2 = c1 + 2.0 * c2 * r2;
      d_scale_d_k[0] = r2 - r2 * r2;
      d_scale_d_k[1] = r2 * r2;
      d_scale_d_k[2] = 0.0;
      d_scale_d_k[3] = 0.0;
    } else {
      const double r = sqrt(r2);
      const double theta = atan(r);
      const double t2 = theta * theta, t4 = t2 * t2, t6 = t4 * t2, t8 = t4 * t4;
      const double theta_d = theta * (1.0 + k1 * t2 + k2 * t4 + k3 * t6 + k4 * t8);
      const double d_theta_d_d_theta = 1.0 + 3.0 * k1 * t2 + 5.0 * k2 * t4 + 7.0 * k3 * t6 + 9.0 * k4 * t8;
      scale = theta_d / r;
      // ds/dr = (d theta_d / d theta * d theta / dr - s) / r, with d theta / dr = 1 / (1 + r^2); dr/d(r^2) = 1/(2r)
      d_scale_d_r2 = (d_theta_d_d_theta / (1.0 + r2) - scale) / (2.0 * r2);
      const double theta_over_r = theta / r;
      d_scale_d_k[0] = t2 * theta_over_r;
      d_scale_d_k[1] = t4 * theta_over_r;
      d_scale_d_k[2] = t6 * theta_over_r;
      d_scale_d_k[3] = t8 * theta_over_r;
    }
    xy_distorted[0] = scale * a;
    xy_distorted[1] = scale * b;
    J_distorted_wrt_xy[0] = scale + 2.0 * a * a * d_scale_d_r2;
    J_distorted_wrt_xy[1] = 2.0 * a * b * d_scale_d_r2;
    J_distorted_wrt_xy[2] = 2.0 * a * b * d_scale_d_r2;
    J_distorted_wrt_xy[3] = scale + 2.0 * b * b * d_scale_d_r2;
    if (J_distorted_wrt_distortion) {
      for (int k = 0; k < kNumDistortion; ++k) {
        J_distorted_wrt_distortion[k] = a * d_scale_d_k[k];
        J_distorted_wrt_distortion[kNumDistortion + k] = b * d_scale_d_k[k];
      }
    }
  }

  /// Inverts distort() as OpenCV's cv::fisheye::undistortPoints does: Newton's method on the ray angle, solving
  /// theta (1 + k1 theta^2 + ... + k4 theta^8) = |xy_distorted|, then (a, b) = tan(theta) / theta_d * xy_distorted.
  /// Returns false (xy untouched) when it does not converge, the polynomial is not increasing at an iterate, or the
  /// solution is not a ray in front of the camera (theta outside [0, pi/2)).
  static bool undistort(const double* distortion, const double* xy_distorted, double* xy,
                        int max_iterations = kUndistortMaxIterations, double tolerance = kUndistortTolerance) {
    using std::abs;
    using std::isfinite;
    using std::sqrt;
    using std::tan;
    const double k1 = distortion[0], k2 = distortion[1], k3 = distortion[2], k4 = distortion[3];
    if (!isfinite(xy_distorted[0]) || !isfinite(xy_distorted[1])) return false;
    const double theta_d = sqrt(xy_distorted[0] * xy_distorted[0] + xy_distorted[1] * xy_distorted[1]);
    if (theta_d == 0.0) {
      xy[0] = xy[1] = 0.0;
      return true;
    }
    double theta = theta_d;
    for (int iteration = 0; iteration < max_iterations; ++iteration) {
      const double t2 = theta * theta, t4 = t2 * t2, t6 = t4 * t2, t8 = t4 * t4;
      const double residual = theta * (1.0 + k1 * t2 + k2 * t4 + k3 * t6 + k4 * t8) - theta_d;
      const double slope = 1.0 + 3.0 * k1 * t2 + 5.0 * k2 * t4 + 7.0 * k3 * t6 + 9.0 * k4 * t8;
      if (!(slope > 0.0) || !isfinite(slope)) return false;
      const double step = residual / slope;
      theta -= step;
      if (!isfinite(theta)) return false;
      if (abs(step) <= tolerance) {
        constexpr double kHalfPi = 1.57079632679489661923;
        if (!(theta >= 0.0 && theta < kHalfPi)) return false;
        const double scale = tan(theta) / theta_d;
        xy[0] = scale * xy_distorted[0];
        xy[1] = scale * xy_distorted[1];
        return true;
      }
    }
    return false;
  }
};

}  // namespace mmc
