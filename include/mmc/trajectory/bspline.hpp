// Uniform cubic B-spline trajectories: the basis, evaluation, and a least-squares fit to sampled points.
//
// A spline over [t0, t0 + S h] (S segments of knot spacing h, s) has S + 3 control points c_0 .. c_{S+2}. At time t,
// u = (t - t0) / h, segment i = clamp(floor(u), 0, S - 1), s = u - i (in [0, 1], beyond it outside the span):
//   x(t) = B0(s) c_i + B1(s) c_{i+1} + B2(s) c_{i+2} + B3(s) c_{i+3},
//   B0 = (1 - s)^3 / 6, B1 = (3 s^3 - 6 s^2 + 4) / 6, B2 = (-3 s^3 + 3 s^2 + 3 s + 1) / 6, B3 = s^3 / 6
// (de Boor 1978; the uniform matrix form of Qin 2000). At knot m (t0 + m h): x = (c_m + 4 c_{m+1} + c_{m+2}) / 6 and
// x'' = (c_m - 2 c_{m+1} + c_{m+2}) / h^2, which the smoothness and skeleton terms use (costs/).
#pragma once

#include <mmc/core/error.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

namespace mmc::trajectory {

/// The knot layout of a uniform cubic B-spline: start time, spacing and number of segments.
struct UniformCubicBSpline {
  double start = 0.0;    ///< t0 (s)
  double spacing = 0.1;  ///< h (s)
  int segments = 1;      ///< S >= 1

  /// The spline whose span [start, start + S h] covers [t_begin, t_end] with a spacing of at most `max_spacing`
  /// (the span is divided evenly, so the spacing is (t_end - t_begin) / ceil((t_end - t_begin) / max_spacing)).
  static UniformCubicBSpline covering(double t_begin, double t_end, double max_spacing) {
    check(std::isfinite(t_begin) && std::isfinite(t_end) && t_end >= t_begin, "UniformCubicBSpline",
          "expected a finite time span, got [", t_begin, ", ", t_end, "]");
    check(std::isfinite(max_spacing) && max_spacing > 0.0, "UniformCubicBSpline", "expected a knot spacing > 0 s, got ",
          max_spacing);
    UniformCubicBSpline spline;
    spline.start = t_begin;
    const double span = t_end - t_begin;
    spline.segments = std::max(1, static_cast<int>(std::ceil(span / max_spacing - 1e-9)));
    spline.spacing = span > 0.0 ? span / spline.segments : max_spacing;
    return spline;
  }

  int numControlPoints() const { return segments + 3; }
  int numKnots() const { return segments + 1; }

  /// The first control point (i) and the four basis weights of time t.
  int basis(double t, std::array<double, 4>& weights) const {
    const double u = (t - start) / spacing;
    const int i = std::clamp(static_cast<int>(std::floor(u)), 0, segments - 1);
    const double s = u - i, s2 = s * s, s3 = s2 * s, r = 1.0 - s;
    weights = {r * r * r / 6.0, (3.0 * s3 - 6.0 * s2 + 4.0) / 6.0, (-3.0 * s3 + 3.0 * s2 + 3.0 * s + 1.0) / 6.0,
               s3 / 6.0};
    return i;
  }

  /// x(t) of control points `control` (numControlPoints() x D, one row a control point).
  template <typename Derived>
  Eigen::Matrix<typename Derived::Scalar, 1, Derived::ColsAtCompileTime> evaluate(const Eigen::MatrixBase<Derived>& control,
                                                                                   double t) const {
    std::array<double, 4> w;
    const int i = basis(t, w);
    return w[0] * control.row(i) + w[1] * control.row(i + 1) + w[2] * control.row(i + 2) + w[3] * control.row(i + 3);
  }
};

/// Control points (numControlPoints() x 3) of the spline that fits the points `x` (n x 3, m) at times `t` (n, s)
/// with weights `w` (n, >= 0) in least squares, regularised by lambda * sum |c_m - 2 c_{m+1} + c_{m+2}|^2 (which also
/// bridges spans without samples and fixes control points no sample touches; lambda > 0). Rows of x that are not
/// finite, and zero weights, are ignored. Returns false when no sample has a positive weight. The normal matrix is
/// banded (a sample touches four consecutive control points): solved by a banded Cholesky factorisation, O(n).
inline bool fitBSpline(const UniformCubicBSpline& spline, const std::vector<double>& t, const Eigen::MatrixX3d& x,
                       const std::vector<double>& w, double lambda, Eigen::MatrixX3d& control) {
  constexpr int kBand = 3;  // A(i, j) = 0 for |i - j| > 3
  const int n = spline.numControlPoints();
  // band(i, d) = A(i, i - d), d = 0..3 (the lower band, row-major).
  Eigen::Matrix<double, Eigen::Dynamic, kBand + 1, Eigen::RowMajor> band =
      Eigen::Matrix<double, Eigen::Dynamic, kBand + 1, Eigen::RowMajor>::Zero(n, kBand + 1);
  Eigen::MatrixX3d b = Eigen::MatrixX3d::Zero(n, 3);
  int used = 0;
  for (std::size_t s = 0; s < t.size(); ++s) {
    if (!(w[s] > 0.0) || !x.row(static_cast<Eigen::Index>(s)).allFinite()) continue;
    std::array<double, 4> beta;
    const int i = spline.basis(t[s], beta);
    for (int a = 0; a < 4; ++a) {
      for (int c = 0; c <= a; ++c) band(i + a, a - c) += w[s] * beta[a] * beta[c];
      b.row(i + a) += w[s] * beta[a] * x.row(static_cast<Eigen::Index>(s));
    }
    ++used;
  }
  if (used == 0) return false;
  const double d[3] = {1.0, -2.0, 1.0};
  for (int m = 0; m + 2 < n; ++m)
    for (int a = 0; a < 3; ++a)
      for (int c = 0; c <= a; ++c) band(m + a, a - c) += lambda * d[a] * d[c];
  // A tiny ridge keeps a lone sample (rank 1, with the second differences' null space of lines) solvable; far below
  // lambda, so that it does not pull control points that only the regulariser fixes (gaps) towards 0.
  band.col(0).array() += 1e-13 * std::max(1.0, band.col(0).maxCoeff());
  // In-place banded Cholesky A = L L^T: band(i, d) becomes L(i, i - d).
  for (int j = 0; j < n; ++j) {
    for (int i = j; i <= std::min(n - 1, j + kBand); ++i) {
      double sum = band(i, i - j);
      for (int k = std::max(0, i - kBand); k < j; ++k) sum -= band(i, i - k) * band(j, j - k);
      if (i == j) {
        if (!(sum > 0.0)) return false;
        band(j, 0) = std::sqrt(sum);
      } else {
        band(i, i - j) = sum / band(j, 0);
      }
    }
  }
  // L y = b, then L^T c = y.
  control.resize(n, 3);
  for (int i = 0; i < n; ++i) {
    Eigen::RowVector3d sum = b.row(i);
    for (int k = std::max(0, i - kBand); k < i; ++k) sum -= band(i, i - k) * control.row(k);
    control.row(i) = sum / band(i, 0);
  }
  for (int i = n - 1; i >= 0; --i) {
    Eigen::RowVector3d sum = control.row(i);
    for (int k = i + 1; k <= std::min(n - 1, i + kBand); ++k) sum -= band(k, k - i) * control.row(k);
    control.row(i) = sum / band(i, 0);
  }
  return control.allFinite();
}

}  // namespace mmc::trajectory
