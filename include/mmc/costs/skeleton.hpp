// Skeleton-consistency terms: limb lengths (distances between keypoint pairs of the keypoint set's `limbs`) that
// stay constant over time.
//   LimbLengthError: least squares against a per-limb length parameter, r = (|a - b| - L) / sigma; blocks a [3],
//     b [3] (m), L [1] (m). For a uniform cubic B-spline, SplineLimbLengthError evaluates a and b at a knot from
//     their three control points, x(t_i) = (c_{i-1} + 4 c_i + c_{i+1}) / 6.
//   limbLengthSpread(): the seed's global form, sqrt(mean over limbs of the variance over time of the limb length)
//     (m), as plain math with its gradient (the implicit fit's regulariser).
// A limb of surface keypoints is not rigid (a virtual hip joint to a knee changes length with hip flexion by several
// cm in the Rajagopal model): sigma, or the weight of the spread, sets how much that is allowed.
#pragma once

#include <mmc/core/error.hpp>

#include <ceres/autodiff_cost_function.h>

#include <Eigen/Core>

#include <cmath>
#include <utility>
#include <vector>

namespace mmc::costs {

namespace detail {
template <typename T>
T limbLength(const T* a, const T* b) {
  using std::sqrt;
  const T dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
  // Coincident points: the length's derivative does not exist; a tiny floor keeps Jets finite.
  return sqrt(dx * dx + dy * dy + dz * dz + T(1e-18));
}
inline void checkSigma(double sigma, const char* where) {
  check(std::isfinite(sigma) && sigma > 0.0, where, "expected sigma > 0 m, got ", sigma);
}
}  // namespace detail

/// (|a - b| - L) / sigma: blocks a [3], b [3], L [1] (m).
struct LimbLengthError {
  static constexpr int kNumResiduals = 1;
  explicit LimbLengthError(double sigma) : inverse_sigma_(1.0 / sigma) { detail::checkSigma(sigma, "LimbLengthError"); }

  template <typename T>
  bool operator()(const T* const a, const T* const b, const T* const length, T* residual) const {
    residual[0] = T(inverse_sigma_) * (detail::limbLength(a, b) - length[0]);
    return true;
  }

  /// Factory to hide the construction of the CostFunction object from the client code.
  static ceres::CostFunction* Create(double sigma) {
    return new ceres::AutoDiffCostFunction<LimbLengthError, kNumResiduals, 3, 3, 1>(new LimbLengthError(sigma));
  }

 private:
  double inverse_sigma_;
};

/// LimbLengthError at a knot of uniform cubic B-splines: blocks a_{i-1}, a_i, a_{i+1}, b_{i-1}, b_i, b_{i+1} [3]
/// (control points, m), L [1] (m).
struct SplineLimbLengthError {
  static constexpr int kNumResiduals = 1;
  explicit SplineLimbLengthError(double sigma) : inverse_sigma_(1.0 / sigma) {
    detail::checkSigma(sigma, "SplineLimbLengthError");
  }

  template <typename T>
  bool operator()(const T* const a0, const T* const a1, const T* const a2, const T* const b0, const T* const b1,
                  const T* const b2, const T* const length, T* residual) const {
    T a[3], b[3];
    for (int i = 0; i < 3; ++i) {
      a[i] = (a0[i] + T(4.0) * a1[i] + a2[i]) / T(6.0);
      b[i] = (b0[i] + T(4.0) * b1[i] + b2[i]) / T(6.0);
    }
    residual[0] = T(inverse_sigma_) * (detail::limbLength(a, b) - length[0]);
    return true;
  }

  /// Factory to hide the construction of the CostFunction object from the client code.
  static ceres::CostFunction* Create(double sigma) {
    return new ceres::AutoDiffCostFunction<SplineLimbLengthError, kNumResiduals, 3, 3, 3, 3, 3, 3, 1>(
        new SplineLimbLengthError(sigma));
  }

 private:
  double inverse_sigma_;
};

/// The seed's skeleton consistency: S = sqrt(mean over limbs l of var_t(|x_{t,a_l} - x_{t,b_l}|)) (m), the variance
/// over the frames where both ends are finite (population variance; limbs with fewer than two such frames are left
/// out). `points` is frames x num_points x 3, row-major; `gradient` (same layout, may be null) receives dS/d(points)
/// added to it (0 where S = 0). 0 without any limb.
inline double limbLengthSpread(const double* points, int frames, int num_points,
                               const std::vector<std::pair<int, int>>& limbs, double* gradient = nullptr) {
  const long stride = 3L * num_points;
  auto at = [&](int t, int j) { return Eigen::Map<const Eigen::Vector3d>(points + t * stride + 3 * j); };
  std::vector<double> mean(limbs.size(), 0.0), variance(limbs.size(), 0.0);
  std::vector<int> count(limbs.size(), 0);
  int used = 0;
  double total = 0.0;
  for (std::size_t l = 0; l < limbs.size(); ++l) {
    const auto [a, b] = limbs[l];
    check(a >= 0 && b >= 0 && a < num_points && b < num_points, "limbLengthSpread", "limb ", l, " (", a, ", ", b,
          ") is outside the ", num_points, " points");
    double sum = 0.0;
    for (int t = 0; t < frames; ++t) {
      const Eigen::Vector3d d = at(t, a) - at(t, b);
      if (!d.allFinite()) continue;
      sum += d.norm();
      ++count[l];
    }
    if (count[l] < 2) continue;
    mean[l] = sum / count[l];
    double ss = 0.0;
    for (int t = 0; t < frames; ++t) {
      const Eigen::Vector3d d = at(t, a) - at(t, b);
      if (d.allFinite()) ss += (d.norm() - mean[l]) * (d.norm() - mean[l]);
    }
    variance[l] = ss / count[l];
    total += variance[l];
    ++used;
  }
  if (used == 0) return 0.0;
  const double spread = std::sqrt(total / used);
  if (gradient && spread > 0.0) {
    // dS/dlen_l(t) = (1 / (2 S)) (1 / used) 2 (len - mean_l) / n_l; dlen/da = (a - b) / |a - b|.
    for (std::size_t l = 0; l < limbs.size(); ++l) {
      if (count[l] < 2) continue;
      const auto [a, b] = limbs[l];
      const double scale = 1.0 / (spread * used * count[l]);
      for (int t = 0; t < frames; ++t) {
        const Eigen::Vector3d d = at(t, a) - at(t, b);
        const double n = d.norm();
        if (!d.allFinite() || n == 0.0) continue;
        const Eigen::Vector3d g = scale * (n - mean[l]) * d / n;
        Eigen::Map<Eigen::Vector3d>(gradient + t * stride + 3 * a) += g;
        Eigen::Map<Eigen::Vector3d>(gradient + t * stride + 3 * b) -= g;
      }
    }
  }
  return spread;
}

}  // namespace mmc::costs
