// Robust triangulation by agreement of camera pairs (Roy et al. 2022), and whole-session triangulation of Detections.
//
// The method of S. K. Roy, L. Citraro, S. Honari, P. Fua, "On Triangulation as a Form of Self-Supervision for 3D
// Human Pose Estimation" (3DV 2022, arXiv:2203.15865), as the published pipeline implements it (Cotton et al. 2023;
// MultiCameraTracking, multi_camera/analysis/camera.py, robust_triangulate_points):
//   1. confidences are binarised: a view is used when its confidence is > 0.5 (and its pixel is finite);
//   2. every pair of used views is triangulated with the DLT (both weights 1);
//   3. the geometric median of the pair points is found by Weiszfeld's algorithm (at most 100 iterations, stop when
//      the estimate moves less than 0.01 mm; started at the mean);
//   4. each pair gets the weight exp(-e^2 / sigma^2), e its distance to the median, sigma = 150 mm;
//   5. each camera gets the median of the weights of its pairs (NumPy's nanmedian: the mean of the two middle values
//      for an even count), 0 when it has none;
//   6. the point is the weighted DLT of all views with these weights. The pipeline *replaces* the detector confidence
//      by the camera weight (robust_points = points2d.at[..., -1].set(robust_weights)); it does not multiply them.
//      RobustFinalWeights::kConfidenceTimesCameraWeight offers the product. The 3D confidence is sum w^2 / sum w of
//      the final weights.
// Differences from the pipeline's code, all deliberate: it enumerates the pairs of the first 8 cameras only (a
// hard-coded range(1, 8)); here every pair of the C cameras is used. Its Weiszfeld step divides by d + 1e-9 mm;
// here a point that coincides with the estimate is handled exactly (Vardi and Zhang 2000). It works in mm; here m
// (the DLT's unit-norm constraint makes its noisy solution depend on the unit, at second order in the noise).
// The cost is O(C^2) pair solves and O(C^2) per Weiszfeld iteration: no camera subsets are enumerated. (The
// per-camera medians use a rank selection, O(C^2) per camera, up to 33 cameras, where it beats nth_element.)
// Measured (mmc_bench_triangulation): 87 keypoints from 10 cameras in ~0.3 ms per frame on one core (~7 % more
// with the reprojection gate below).
//
// Whole frames (FrameTriangulator, triangulate()) add a reprojection gate after either method, as Pose2Sim does
// (triangulation.py, reproj_error_threshold_triangulation: while the mean reprojection error is above the threshold,
// remove cameras) and for the same reason: a point that only two or three views see confidently, one of them wrong,
// gets through both methods far from the truth (a pair is its own median). The gate reprojects the point into the
// views it was triangulated from with the camera's own model (Camera::project, so the error is in the detector's
// pixels), and while the mean error
//   e(X) = sum_c a_c |pi_c(X) - uv_c| / sum_c a_c      (px, over the views with a final weight w_c > 0)
// is above TriangulationOptions::max_reprojection_error_px, or X is behind the camera of one of these views (an
// infinite error), it drops one view and triangulates again with the same method, as long as the method's minimum
// number of views remains. If no subset passes, the point is missing (NaN, confidence 0) with kReprojectionError or
// kBehindCamera. The mean (not the maximum) is Pose2Sim's criterion. a_c is the view's weight beyond the detector's
// confidence: w_c / confidence = 1 for the DLT, which makes e Pose2Sim's plain mean over the views it used (the
// confidences have already weighted the solve); the camera weight for the robust method, so that the views it has
// already outvoted (weight near 0) neither fail a point nor are dropped. A point must also rest on at least two
// views with a_c >= exp(-1) (for the robust method: views whose pairs lie within about sigma of the median),
// because a point whose weight sits on one view reprojects into that view perfectly, whatever the others say (three
// views, one wrong: the median can land next to a pair with the wrong view and leave one view nearly all the weight).
// Which view: the one without which the rest reprojects best. Each view the method uses is left out in turn of the
// DLT with the method's input weights (the DLT: the confidences; the robust method: 1, as in its pair step), and
// the view whose removal gives the smallest plain mean error is dropped: Pose2Sim's choice among the subsets one
// view smaller, made greedily, one view at a time (Pose2Sim tries every subset of each size, exponential in the
// number of wrong views). Not the view with the largest residual: a least-squares point spreads a wrong view's error
// onto the others (tests: three views, a good one with the largest residual). Not by the final weights either: for
// a point that fails they are suspect (three views, one wrong: the robust median can land on a wrong pair and give a
// good view a weight near 0, so that no subset weighted by them would bring it back).
// A point that passes the gate must also be well determined (TriangulationOptions::max_position_sd): the views it
// rests on can agree to a pixel and still meet at so small an angle that its position along their rays is uncertain
// by centimetres (two cameras on the same side of the room, 7 degrees apart: ~55 mm at 2 px). Such a point is
// dropped with kPoorlyDetermined rather than reported with full confidence.
// Cost: C projections for every point; for a point that fails, per dropped view C 4x4 solves, C to C^2
// projections (each subset's error sum stops once it exceeds the best, and the views are taken worst first) and one
// solve of the method.
#pragma once

#include <mmc/camera/camera.hpp>
#include <mmc/camera/valid_projection.hpp>
#include <mmc/core/error.hpp>
#include <mmc/core/types.hpp>
#include <mmc/triangulation/dlt.hpp>
#include <mmc/triangulation/input_checks.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace mmc::triangulation {

/// Which weights the final DLT of the robust triangulation uses.
enum class RobustFinalWeights {
  kCameraWeight,                 ///< the camera weights alone (the pipeline)
  kConfidenceTimesCameraWeight,  ///< detector confidence x camera weight
};

struct RobustOptions {
  /// Views with a confidence above this are used, with weight 1, in the pair triangulations (pipeline: 0.5).
  double confidence_threshold = 0.5;
  /// Roll-off of the pair weight exp(-e^2 / sigma^2) (m; pipeline: 150 mm).
  double sigma = 0.150;
  /// Weiszfeld's algorithm: at most this many iterations (pipeline: 100) ...
  int max_median_iterations = 100;
  /// ... stopping when the estimate moves by less than this (m; pipeline: 0.01 mm).
  double median_tolerance = 1e-5;
  RobustFinalWeights final_weights = RobustFinalWeights::kCameraWeight;
  DltSolver solver = DltSolver::kInverseIteration;
};

/// The geometric median of a point set (the point minimising the sum of Euclidean distances) and how it was found.
struct GeometricMedian {
  Eigen::Vector3d point = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  int iterations = 0;
  bool converged = false;  ///< the last step was below the tolerance, or the estimate is provably the median
};

/// Distances below this (m) count as "the estimate coincides with a data point" in Weiszfeld's algorithm.
inline constexpr double kCoincidentDistance = 1e-12;

/// Scratch space of the robust triangulation, reused across points so that the hot path does not allocate (it grows
/// to the largest camera count seen, then stays).
class RobustWorkspace {
 public:
  /// Makes room for `num_cameras` cameras.
  void reserve(int num_cameras) {
    if (num_cameras <= capacity_) return;
    capacity_ = num_cameras;
    const int max_pairs = num_cameras * (num_cameras - 1) / 2;
    cameras.resize(num_cameras);
    normal.resize(num_cameras);
    pair_x.resize(max_pairs);
    pair_y.resize(max_pairs);
    pair_z.resize(max_pairs);
    scratch.resize(max_pairs);
    pair_a.resize(max_pairs);
    pair_b.resize(max_pairs);
    pair_error.resize(static_cast<std::size_t>(num_cameras) * num_cameras);
    camera_errors.resize(num_cameras);
    weights.resize(num_cameras);
  }

  std::vector<int> cameras;              ///< indices of the used views
  std::vector<Eigen::Matrix4d> normal;   ///< unweighted normal matrix of each used view
  Eigen::ArrayXd pair_x, pair_y, pair_z;  ///< pair points (structure of arrays, for vectorised Weiszfeld steps)
  Eigen::ArrayXd scratch;                 ///< distances and inverse distances of a Weiszfeld step
  std::vector<int> pair_a, pair_b;        ///< the used-view indices of each pair
  std::vector<double> pair_error;         ///< used x used matrix of pair distances to the median (NaN: no pair)
  std::vector<double> camera_errors;      ///< one camera's pair distances, for its median
  std::vector<double> weights;            ///< final weight of each view

 private:
  int capacity_ = 0;
};

namespace detail {

/// Weiszfeld's algorithm on n points given as coordinate arrays, with the modification of Y. Vardi and C.-H. Zhang,
/// "The multivariate L1-median and associated data depth", PNAS 97 (2000), for an estimate that coincides with a
/// data point: with eta points at the estimate y, T the Weiszfeld point of the others and r = |sum (x_i - y) / d_i|
/// over the others, y is the median when r <= eta, else y <- (1 - eta / r) T + (eta / r) y. `scratch` holds n values.
inline GeometricMedian geometricMedian(const Eigen::Ref<const Eigen::ArrayXd>& x, const Eigen::Ref<const Eigen::ArrayXd>& y,
                                       const Eigen::Ref<const Eigen::ArrayXd>& z, Eigen::Ref<Eigen::ArrayXd> scratch,
                                       int max_iterations, double tolerance) {
  GeometricMedian result;
  const Eigen::Index n = x.size();
  if (n == 0) return result;
  Eigen::Vector3d estimate(x.mean(), y.mean(), z.mean());
  result.point = estimate;
  if (n == 1) {
    result.converged = true;
    return result;
  }
  for (int iteration = 0; iteration < max_iterations; ++iteration) {
    result.iterations = iteration + 1;
    scratch = ((x - estimate.x()).square() + (y - estimate.y()).square() + (z - estimate.z()).square()).sqrt();
    int coincident = 0;
    if (scratch.minCoeff() <= kCoincidentDistance) {
      coincident = static_cast<int>((scratch <= kCoincidentDistance).count());
      scratch = (scratch <= kCoincidentDistance).select(Eigen::ArrayXd::Zero(n), scratch.inverse());
    } else {
      scratch = scratch.inverse();
    }
    const double sum_w = scratch.sum();
    if (!(sum_w > 0.0)) {  // every point sits on the estimate
      result.converged = true;
      return result;
    }
    const Eigen::Vector3d weighted((scratch * x).sum(), (scratch * y).sum(), (scratch * z).sum());
    const Eigen::Vector3d weiszfeld = weighted / sum_w;
    Eigen::Vector3d next = weiszfeld;
    if (coincident > 0) {
      const double r = (weighted - sum_w * estimate).norm();  // |sum over the others of (x_i - y) / d_i|
      if (r <= coincident) {  // the subgradient condition: y is the median
        result.converged = true;
        return result;
      }
      const double gamma = coincident / r;
      next = (1.0 - gamma) * weiszfeld + gamma * estimate;
    }
    const double step = (next - estimate).norm();
    estimate = next;
    result.point = estimate;
    if (!(step >= tolerance)) {  // also stops on NaN
      result.converged = step < tolerance;
      return result;
    }
  }
  return result;
}

/// Pairs are solved in blocks of this many, in a loop the compiler vectorises.
inline constexpr int kPairBlock = 4;

/// The DLT of kPairBlock two-view problems at once, from the 10 distinct entries m[e][lane] of each normal matrix
/// (order 00 10 20 30 11 21 31 22 32 33): the LDL^T of dlt.hpp's smallestEigenvector() and exactly two inverse
/// iterations from e4. The first gives the inhomogeneous solution (W = 1), up to ~0.1 mm from the DLT's singular
/// vector; the second multiplies that distance by lambda_1 / lambda_2: nanometres for a consistent pair, a few
/// micrometres for a pair with a view ~50 px off (tests), which moves that pair's weight by ~1e-5, below the ~1e-4
/// that the median's own 0.01 mm tolerance allows. (A third iteration costs 10 % of the frame.) Then the same
/// degeneracy tests as solveNormalMatrix() (fixesThePoint() on the shifted pivots, a finite W). The lane loop has no
/// branches so that it vectorises (2 lanes with SSE2, 4 with AVX).
inline void solvePairBlock(const double (&m)[10][kPairBlock], double (&x)[kPairBlock], double (&y)[kPairBlock],
                           double (&z)[kPairBlock], bool (&ok)[kPairBlock]) {
  double margin_d0[kPairBlock], margin_d1[kPairBlock], margin_d2[kPairBlock], margin_d3[kPairBlock];
  double margin_w[kPairBlock];
  for (int l = 0; l < kPairBlock; ++l) {
    const double m00 = m[0][l], m10 = m[1][l], m20 = m[2][l], m30 = m[3][l], m11 = m[4][l];
    const double m21 = m[5][l], m31 = m[6][l], m22 = m[7][l], m32 = m[8][l], m33 = m[9][l];
    const double trace3 = m00 + m11 + m22;
    const double s = kInverseIterationShift * (trace3 + m33);
    const double d0 = m00 + s, i0 = 1.0 / d0;
    const double l10 = m10 * i0, l20 = m20 * i0, l30 = m30 * i0;
    const double d1 = m11 + s - l10 * m10, i1 = 1.0 / d1;
    const double l21 = (m21 - l20 * m10) * i1, l31 = (m31 - l30 * m10) * i1;
    const double d2 = m22 + s - l20 * m20 - l21 * l21 * d1, i2 = 1.0 / d2;
    const double l32 = (m32 - l30 * m20 - l31 * l21 * d1) * i2;
    const double d3 = m33 + s - l30 * m30 - l31 * l31 * d1 - l32 * l32 * d2, i3 = 1.0 / d3;
    // Iteration 1 from e4 = (0, 0, 0, 1).
    double h3 = i3;
    double h2 = -l32 * h3;
    double h1 = -l21 * h2 - l31 * h3;
    double h0 = -l10 * h1 - l20 * h2 - l30 * h3;
    // Iteration 2. No normalisation: an iteration multiplies the norm by at most 1 / s = 1e12 / trace, and the trace
    // of a pair with unit weights is ~ f^2 (1e6 px^2).
    const double y0 = h0 * i0;
    const double z1 = h1 - l10 * h0;
    const double y1 = z1 * i1;
    const double z2 = h2 - l20 * h0 - l21 * z1;
    const double y2 = z2 * i2;
    const double z3 = h3 - l30 * h0 - l31 * z1 - l32 * z2;
    h3 = z3 * i3;
    h2 = y2 - l32 * h3;
    h1 = y1 - l21 * h2 - l31 * h3;
    h0 = y0 - l10 * h1 - l20 * h2 - l30 * h3;
    const double norm2 = h0 * h0 + h1 * h1 + h2 * h2 + h3 * h3;
    const double pivot_floor = kMinPivot * trace3;
    // Margins, tested after the loop: comparisons inside it keep GCC from vectorising it.
    margin_d0[l] = d0 - pivot_floor;
    margin_d1[l] = d1 - pivot_floor;
    margin_d2[l] = d2 - pivot_floor;
    margin_d3[l] = d3;
    margin_w[l] = h3 * h3 - kMinHomogeneousW * kMinHomogeneousW * norm2;
    const double inv_w = 1.0 / h3;
    x[l] = h0 * inv_w;
    y[l] = h1 * inv_w;
    z[l] = h2 * inv_w;
  }
  for (int l = 0; l < kPairBlock; ++l) {
    ok[l] = margin_d0[l] > 0.0 && margin_d1[l] > 0.0 && margin_d2[l] > 0.0 && margin_d3[l] > 0.0 && margin_w[l] > 0.0;
  }
}

/// NumPy's median of values[0, n) (may reorder them): the middle value, or the mean of the two middle ones. The
/// caller passes f = the map applied to each value before averaging (a pair weight from a distance), which is
/// monotone, so only the middle values need it.
template <typename Map>
double medianOf(double* values, int n, Map f) {
  const int middle = n / 2;
  if (n <= 32) {
    // A camera's pairs, up to 33 cameras: select by rank (the sorted position, ties broken by index), branch-free.
    // It is O(n^2) per camera, but at these sizes faster than nth_element, whose branches the random order
    // mispredicts (measured: 2x at 10 cameras, 10 % at 32). Above, nth_element keeps the weights O(C^2).
    double lower = 0.0, upper = 0.0;
    for (int i = 0; i < n; ++i) {
      const double value = values[i];
      int rank = 0;
      for (int j = 0; j < n; ++j) rank += (values[j] < value) | ((values[j] == value) & (j < i));
      lower = rank == middle - 1 ? value : lower;
      upper = rank == middle ? value : upper;
    }
    return n % 2 == 1 ? f(upper) : 0.5 * (f(lower) + f(upper));
  }
  std::nth_element(values, values + middle, values + n);
  const double upper = values[middle];
  if (n % 2 == 1) return f(upper);
  const double lower = *std::max_element(values, values + middle);
  return 0.5 * (f(lower) + f(upper));
}

}  // namespace detail

/// The geometric median of `points` by Weiszfeld's algorithm started at their mean (see detail::geometricMedian).
inline GeometricMedian geometricMedian(const std::vector<Eigen::Vector3d>& points, int max_iterations = 100,
                                       double tolerance = 1e-5) {
  const Eigen::Index n = static_cast<Eigen::Index>(points.size());
  Eigen::ArrayXd x(n), y(n), z(n), scratch(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    x(i) = points[i].x();
    y(i) = points[i].y();
    z(i) = points[i].z();
  }
  return detail::geometricMedian(x, y, z, scratch, max_iterations, tolerance);
}

/// Robust triangulation of one point (see the top of this file). projections[i] and observations[i] (undistorted
/// pixel, detector confidence) are camera i's; `camera_weights`, when given, receives the num_views final weights
/// (0 for views not used). Fewer than two views above the threshold, or fewer than two with a weight > 0, gives a
/// NaN point, confidence 0 and kTooFewViews.
inline TriangulatedPoint triangulateRobust(const ProjectionMatrix* projections, const ViewObservation* observations,
                                           int num_views, const RobustOptions& options, RobustWorkspace& workspace,
                                           double* camera_weights = nullptr) {
  TriangulatedPoint result;
  workspace.reserve(num_views);
  if (camera_weights) std::fill(camera_weights, camera_weights + num_views, 0.0);

  // 1. The used views and their unweighted normal matrices.
  int used = 0;
  for (int i = 0; i < num_views; ++i) {
    const ViewObservation& observation = observations[i];
    if (!(observation.weight > options.confidence_threshold) || !std::isfinite(observation.u) ||
        !std::isfinite(observation.v)) {
      continue;
    }
    workspace.cameras[used] = i;
    workspace.normal[used] = detail::viewNormalMatrix(projections[i], observation.u, observation.v);
    ++used;
  }
  if (used < 2) return result;

  // 2. Every pair (DltSolver::kInverseIteration: two inverse iterations in vectorised blocks, see
  //    detail::solvePairBlock(); kEigenSolver: the converged solution of each).
  int num_pairs = 0;
  if (options.solver == DltSolver::kEigenSolver) {
    for (int a = 0; a < used; ++a) {
      for (int b = a + 1; b < used; ++b) {
        Eigen::Vector3d point;
        const Eigen::Matrix4d M = workspace.normal[a] + workspace.normal[b];
        if (detail::solveNormalMatrix(M, options.solver, point) != TriangulationStatus::kOk) continue;
        workspace.pair_x(num_pairs) = point.x();
        workspace.pair_y(num_pairs) = point.y();
        workspace.pair_z(num_pairs) = point.z();
        workspace.pair_a[num_pairs] = a;
        workspace.pair_b[num_pairs] = b;
        ++num_pairs;
      }
    }
  } else {
    constexpr int kBlock = detail::kPairBlock;
    constexpr int kRow[10] = {0, 1, 2, 3, 1, 2, 3, 2, 3, 3}, kCol[10] = {0, 0, 0, 0, 1, 1, 1, 2, 2, 3};
    double m[10][kBlock], x[kBlock], y[kBlock], z[kBlock];
    bool ok[kBlock];
    int block_a[kBlock], block_b[kBlock];
    int lanes = 0;
    const auto flush = [&]() {
      for (int l = lanes; l < kBlock; ++l) {  // pad with a copy of lane 0, ignored below
        for (int e = 0; e < 10; ++e) m[e][l] = m[e][0];
      }
      detail::solvePairBlock(m, x, y, z, ok);
      for (int l = 0; l < lanes; ++l) {
        if (!ok[l]) continue;
        workspace.pair_x(num_pairs) = x[l];
        workspace.pair_y(num_pairs) = y[l];
        workspace.pair_z(num_pairs) = z[l];
        workspace.pair_a[num_pairs] = block_a[l];
        workspace.pair_b[num_pairs] = block_b[l];
        ++num_pairs;
      }
      lanes = 0;
    };
    for (int a = 0; a < used; ++a) {
      const Eigen::Matrix4d& Na = workspace.normal[a];
      for (int b = a + 1; b < used; ++b) {
        const Eigen::Matrix4d& Nb = workspace.normal[b];
        for (int e = 0; e < 10; ++e) m[e][lanes] = Na(kRow[e], kCol[e]) + Nb(kRow[e], kCol[e]);
        block_a[lanes] = a;
        block_b[lanes] = b;
        if (++lanes == kBlock) flush();
      }
    }
    if (lanes > 0) flush();
  }
  if (num_pairs == 0) {
    result.status = TriangulationStatus::kDegenerate;
    return result;
  }

  // 3. Their geometric median.
  const GeometricMedian median =
      detail::geometricMedian(workspace.pair_x.head(num_pairs), workspace.pair_y.head(num_pairs),
                              workspace.pair_z.head(num_pairs), workspace.scratch.head(num_pairs),
                              options.max_median_iterations, options.median_tolerance);
  if (!median.point.allFinite()) {
    result.status = TriangulationStatus::kDegenerate;
    return result;
  }

  // 4-5. Pair distances to the median; each camera's weight is the median of exp(-e^2 / sigma^2) over its pairs.
  std::fill(workspace.pair_error.begin(), workspace.pair_error.begin() + static_cast<std::size_t>(used) * used,
            std::numeric_limits<double>::quiet_NaN());
  for (int p = 0; p < num_pairs; ++p) {
    const double e = std::sqrt((workspace.pair_x(p) - median.point.x()) * (workspace.pair_x(p) - median.point.x()) +
                               (workspace.pair_y(p) - median.point.y()) * (workspace.pair_y(p) - median.point.y()) +
                               (workspace.pair_z(p) - median.point.z()) * (workspace.pair_z(p) - median.point.z()));
    workspace.pair_error[workspace.pair_a[p] * used + workspace.pair_b[p]] = e;
    workspace.pair_error[workspace.pair_b[p] * used + workspace.pair_a[p]] = e;
  }
  const double inv_sigma2 = 1.0 / (options.sigma * options.sigma);
  const auto pair_weight = [inv_sigma2](double e) { return std::exp(-e * e * inv_sigma2); };

  // 6. The weighted DLT.
  Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
  double sum_w = 0.0, sum_w2 = 0.0;
  int weighted_views = 0;
  for (int a = 0; a < used; ++a) {
    int count = 0;
    const double* row = workspace.pair_error.data() + static_cast<std::size_t>(a) * used;
    for (int b = 0; b < used; ++b) {
      if (std::isfinite(row[b])) workspace.camera_errors[count++] = row[b];
    }
    double w = count > 0 ? detail::medianOf(workspace.camera_errors.data(), count, pair_weight) : 0.0;
    const int camera = workspace.cameras[a];
    if (options.final_weights == RobustFinalWeights::kConfidenceTimesCameraWeight) w *= observations[camera].weight;
    if (camera_weights) camera_weights[camera] = w;
    if (!(w > 0.0)) continue;
    M += (w * w) * workspace.normal[a];
    sum_w += w;
    sum_w2 += w * w;
    ++weighted_views;
  }
  result.num_views = weighted_views;
  if (weighted_views < 2) return result;
  Eigen::Vector3d point;
  result.status = detail::solveNormalMatrix(M, options.solver, point);
  if (!result.ok()) return result;
  result.point_in_world = point;
  result.confidence = sum_w2 / sum_w;
  return result;
}

/// triangulateRobust() over vectors of equal length (one entry per camera), with its own workspace.
inline TriangulatedPoint triangulateRobust(const std::vector<ProjectionMatrix>& projections,
                                           const std::vector<ViewObservation>& observations,
                                           const RobustOptions& options = {},
                                           std::vector<double>* camera_weights = nullptr) {
  check(projections.size() == observations.size(), "triangulateRobust", "expected one observation per camera, got ",
        observations.size(), " observations for ", projections.size(), " cameras");
  RobustWorkspace workspace;
  if (camera_weights) camera_weights->assign(projections.size(), 0.0);
  return triangulateRobust(projections.data(), observations.data(), static_cast<int>(projections.size()), options,
                           workspace, camera_weights ? camera_weights->data() : nullptr);
}

// --- whole frames and sessions ------------------------------------------------------------------------------------

enum class TriangulationMethod {
  kDlt,     ///< confidence-weighted DLT of all views (dlt.hpp)
  kRobust,  ///< pairwise agreement, then weighted DLT (this file)
};

struct TriangulationOptions {
  TriangulationMethod method = TriangulationMethod::kRobust;
  DltOptions dlt;
  RobustOptions robust;
  /// The reprojection gate (see the top of this file): the largest mean reprojection error (px, in the detector's
  /// pixels) a point may have; 0 or +infinity turns the gate (and its behind-the-camera test) off.
  /// 15 px is Pose2Sim's default reproj_error_threshold_triangulation. For 2048 x 1536 images (the synthetic rig:
  /// 3.45 um pixels, 4.4-12 mm lenses, f ~ 1300-3500 px) it is 1-7 cm at a subject 3-6 m away: 4-8 times the mean
  /// error of a correct point with 2-3 px of detector noise, and below the error a wrong confident view leaves (a
  /// limb's or another person's keypoint, tens to hundreds of px). It is in pixels: scale it with the resolution.
  double max_reprojection_error_px = 15.0;
  /// The geometric check (with the gate): a point that passes the gate is dropped (kPoorlyDetermined) when the
  /// largest standard deviation of its position, sigma_px / sqrt(lambda_min(sum_c a_c J_c^T J_c)) with J_c = d uv /
  /// d X of the views it rests on (a_c their weights, as the gate's), exceeds max_position_sd (m). Two views whose rays
  /// meet at 7 degrees, 5 m from 1500 px cameras, give ~55 mm along the rays at 2 px; three well-spread views ~5 mm.
  /// 0 or +infinity turns the check off.
  double max_position_sd = 0.025;
  /// The detector's pixel noise assumed by the geometric check (px).
  double pixel_sigma_px = 2.0;
  /// triangulate() refuses degenerate input before it solves (checkTriangulationInput(), input_checks.hpp: NaN
  /// pixels, all confidences 0, one camera, a calibration in the wrong unit, a camera looking away, left and right
  /// swapped). Off only for callers that have checked already (reconstruct()) or test the solver on such data.
  bool check_input = true;
};

/// The reprojection gate's least weight a_c (the camera weight, for the robust method) for a view to count as one
/// the point rests on: exp(-1), the weight of pairs whose point lies sigma from the median (see the top of this file).
inline constexpr double kMinSupportingCameraWeight = 0.36787944117144233;

/// How a triangulated point X reprojects into the views it was triangulated from (the reprojection gate).
struct ReprojectionCheck {
  /// sum a_c |pi_c(X) - uv_c| / sum a_c (px) over the views with a weight a_c > 0, pi_c = Camera::project and uv_c
  /// the raw detection; +infinity when X is behind one of their cameras, NaN without such views.
  double mean_error_px = std::numeric_limits<double>::quiet_NaN();
  /// The view with the largest a_c |pi_c(X) - uv_c|, or the heaviest view with X behind its camera; -1 for none.
  /// (The gate drops it only when leaving out any one view gives no finite error; see the top of this file.)
  int worst_view = -1;
  bool behind_camera = false;  ///< X is not in front of the camera of a view with a_c > 0
};

namespace detail {

/// |pi(X) - uv| (px) of one view: Camera::project of the point against the raw detection (raw_u, raw_v); +infinity
/// when X is not in front of the camera or beyond the fold of its distortion (projectValid(): not seen where it
/// projects; counted as behind the camera). Throws mmc::Error for a view without a raw pixel.
inline double reprojectionError(const Camera& camera, const ViewObservation& observation, int view,
                                const Eigen::Vector3d& point_in_world) {
  if (!std::isfinite(observation.raw_u) || !std::isfinite(observation.raw_v)) {
    throw Error("triangulate", str("reprojection gate: view ", view, " has a weight but no raw pixel (make "
                                   "observations with undistortObservation(), or set max_reprojection_error_px to 0)"));
  }
  Eigen::Vector2d uv;
  if (!projectValid(camera, point_in_world, uv)) return std::numeric_limits<double>::infinity();
  const double du = uv.x() - observation.raw_u, dv = uv.y() - observation.raw_v;
  return std::sqrt(du * du + dv * dv);
}

}  // namespace detail

/// The reprojection check of `point_in_world` in `num_views` views: cameras[c] saw it at observations[c].raw_u,
/// raw_v (raw pixels, as undistortObservation() keeps them), and weights[c] is the view's weight a_c in the mean
/// (views with a weight <= 0 or NaN are not checked). `view_errors`, when given, receives |pi_c(X) - uv_c| of each
/// checked view (+infinity behind its camera; the others untouched). Throws mmc::Error for a weighted view without a
/// raw pixel.
inline ReprojectionCheck checkReprojection(const Camera* const* cameras, const ViewObservation* observations,
                                           const double* weights, int num_views, const Eigen::Vector3d& point_in_world,
                                           double* view_errors = nullptr) {
  ReprojectionCheck result;
  double sum_w = 0.0, sum_we = 0.0, worst = -1.0, worst_behind_weight = -1.0;
  for (int c = 0; c < num_views; ++c) {
    const double w = weights[c];
    if (!(w > 0.0)) continue;
    const double error = detail::reprojectionError(*cameras[c], observations[c], c, point_in_world);
    if (view_errors) view_errors[c] = error;
    if (error == std::numeric_limits<double>::infinity()) {
      result.behind_camera = true;
      if (w > worst_behind_weight) {
        worst_behind_weight = w;
        result.worst_view = c;
      }
      continue;
    }
    sum_w += w;
    sum_we += w * error;
    if (!result.behind_camera && w * error > worst) {
      worst = w * error;
      result.worst_view = c;
    }
  }
  if (result.behind_camera) {
    result.mean_error_px = std::numeric_limits<double>::infinity();
  } else if (sum_w > 0.0) {
    result.mean_error_px = sum_we / sum_w;
  }
  return result;
}

/// Called as progress(frames_done, frames_total) after each frame of a session.
using TriangulationProgress = std::function<void(int, int)>;

/// Triangulates the keypoints of whole frames of Detections with one rig: each detection is undistorted with its
/// camera's own model, then each keypoint is triangulated with the chosen method and passed through the reprojection
/// gate (see the top of this file). Holds the projection matrices and the scratch space, so that a frame does not
/// allocate. Keeps pointers to the rig's cameras: the rig must outlive it. Not thread-safe; use one per thread.
class FrameTriangulator {
 public:
  /// `camera_names` are the Detections' cameras, in their order; each must be in the rig (mmc::Error otherwise).
  FrameTriangulator(const CameraRig& rig, const std::vector<std::string>& camera_names,
                    const TriangulationOptions& options = {})
      : options_(options) {
    check(!camera_names.empty(), "triangulate", "the detections have no cameras");
    for (const std::string& name : camera_names) {
      const Camera& camera = rig.camera(name);
      cameras_.push_back(&camera);
      projections_.push_back(camera.projectionMatrix());
    }
    check(options_.robust.sigma > 0.0, "triangulate", "robust sigma must be positive, got ", options_.robust.sigma);
    check(options_.max_reprojection_error_px >= 0.0, "triangulate",
          "max_reprojection_error_px must be >= 0 (0 or infinity: no gate), got ", options_.max_reprojection_error_px);
    workspace_.reserve(numCameras());
    point_observations_.resize(cameras_.size());
    view_weights_.resize(cameras_.size());
    error_weights_.resize(cameras_.size());
    view_errors_.resize(cameras_.size());
    order_.resize(cameras_.size());
    view_normals_.resize(cameras_.size());
  }

  int numCameras() const { return static_cast<int>(cameras_.size()); }
  const std::vector<ProjectionMatrix>& projections() const { return projections_; }

  /// Undistorts the detections of one frame into `observations` (cameras x keypoints, camera-major). Detections the
  /// method will not use (confidence below its threshold) are left missing, (NaN, NaN, 0), without undistorting.
  void undistortFrame(const Detections& detections, int frame, std::vector<ViewObservation>& observations) const {
    const int num_keypoints = detections.numKeypoints();
    observations.resize(static_cast<std::size_t>(numCameras()) * num_keypoints);
    for (int c = 0; c < numCameras(); ++c) {
      const double* values = detections.values.data() + detections.index(frame, c, 0);
      ViewObservation* out = observations.data() + static_cast<std::size_t>(c) * num_keypoints;
      for (int k = 0; k < num_keypoints; ++k) {
        out[k] = usable(values[3 * k + 2])
                     ? undistortObservation(*cameras_[c], values[3 * k], values[3 * k + 1], values[3 * k + 2])
                     : ViewObservation{};
      }
    }
  }

  /// Whether the method uses a detection of this confidence (DLT: >= min_weight and > 0; robust: > threshold).
  bool usable(double confidence) const {
    if (options_.method == TriangulationMethod::kDlt) return confidence > 0.0 && confidence >= options_.dlt.min_weight;
    return confidence > options_.robust.confidence_threshold;
  }

  /// Whether the reprojection gate is on (max_reprojection_error_px finite and > 0).
  bool gated() const {
    return options_.max_reprojection_error_px > 0.0 && std::isfinite(options_.max_reprojection_error_px);
  }

  /// Triangulates one keypoint of an undistorted frame (see undistortFrame()) and applies the reprojection gate;
  /// `camera_weights` (optional, one per camera) receives the final weight of each view (0 for the views the gate
  /// dropped, all 0 for a point it rejected). The observations must keep their raw pixels when the gate is on.
  TriangulatedPoint triangulateKeypoint(const std::vector<ViewObservation>& frame_observations, int num_keypoints,
                                        int keypoint, double* camera_weights = nullptr) {
    for (int c = 0; c < numCameras(); ++c) {
      point_observations_[c] = frame_observations[static_cast<std::size_t>(c) * num_keypoints + keypoint];
    }
    TriangulatedPoint point = solvePoint();
    if (point.ok() && gated()) point = gate(point);
    if (camera_weights) std::copy(view_weights_.begin(), view_weights_.end(), camera_weights);
    return point;
  }

  /// Triangulates every keypoint of detections' frame `frame` into frame `out_frame` of `markers` (which must have the
  /// detections' keypoint count). `statuses`, when given, receives one status per keypoint.
  void triangulateFrame(const Detections& detections, int frame, MarkerTrajectories& markers, int out_frame,
                        TriangulationStatus* statuses = nullptr) {
    const int num_keypoints = detections.numKeypoints();
    undistortFrame(detections, frame, frame_observations_);
    for (int k = 0; k < num_keypoints; ++k) {
      const TriangulatedPoint point = triangulateKeypoint(frame_observations_, num_keypoints, k);
      markers.point(out_frame, k) = point.point_in_world;
      markers.pointConfidence(out_frame, k) = point.confidence;
      if (statuses) statuses[k] = point.status;
    }
  }

 private:
  /// The chosen method on point_observations_; the final weights go to view_weights_.
  TriangulatedPoint solvePoint() {
    if (options_.method == TriangulationMethod::kDlt) {
      const TriangulatedPoint point =
          triangulateDlt(projections_.data(), point_observations_.data(), numCameras(), options_.dlt);
      for (int c = 0; c < numCameras(); ++c) {
        const ViewObservation& o = point_observations_[c];
        view_weights_[c] = detail::usable(o, options_.dlt.min_weight) && point.ok() ? o.weight : 0.0;
      }
      return point;
    }
    return triangulateRobust(projections_.data(), point_observations_.data(), numCameras(), options_.robust,
                             workspace_, view_weights_.data());
  }

  /// The reprojection gate on a triangulated point (see the top of this file): drops views of point_observations_
  /// one at a time and solves again until the point passes or the method's minimum number of views is reached.
  TriangulatedPoint gate(TriangulatedPoint point) {
    const int min_views = options_.method == TriangulationMethod::kDlt ? std::max(2, options_.dlt.min_views) : 2;
    int dropped = 0;
    TriangulationStatus reason = TriangulationStatus::kReprojectionError;
    while (true) {
      int supporting = 0;
      for (int c = 0; c < numCameras(); ++c) {
        const double input = inputWeight(point_observations_[c]);
        error_weights_[c] = view_weights_[c] > 0.0 && input > 0.0 ? view_weights_[c] / input : 0.0;
        supporting += error_weights_[c] >= kMinSupportingCameraWeight;
      }
      const ReprojectionCheck reprojection =
          checkReprojection(cameras_.data(), point_observations_.data(), error_weights_.data(), numCameras(),
                            point.point_in_world, view_errors_.data());
      if (!reprojection.behind_camera && reprojection.mean_error_px <= options_.max_reprojection_error_px &&
          supporting >= min_views) {
        point.dropped_views = dropped;
        if (!wellDetermined(point.point_in_world)) {
          reason = TriangulationStatus::kPoorlyDetermined;
          break;
        }
        return point;
      }
      reason = reprojection.behind_camera ? TriangulationStatus::kBehindCamera
                                          : TriangulationStatus::kReprojectionError;
      if (point.num_views <= min_views) break;
      const int drop = viewToDrop(point.point_in_world, reprojection.worst_view);
      if (drop < 0) break;
      point_observations_[drop].weight = 0.0;
      ++dropped;
      const TriangulatedPoint retried = solvePoint();
      if (!retried.ok()) break;  // the subset does not fix a point: the gate's reason stands
      point = retried;
    }
    TriangulatedPoint rejected;
    rejected.status = reason;
    rejected.num_views = point.num_views;
    rejected.dropped_views = dropped;
    std::fill(view_weights_.begin(), view_weights_.end(), 0.0);
    return rejected;
  }

  /// The geometric check (TriangulationOptions::max_position_sd) of a point that passed the gate, with the gate's
  /// weights error_weights_.
  bool wellDetermined(const Eigen::Vector3d& point_in_world) const {
    const double limit = options_.max_position_sd;
    if (!(limit > 0.0) || !std::isfinite(limit)) return true;
    Eigen::Matrix3d information = Eigen::Matrix3d::Zero();
    for (int c = 0; c < numCameras(); ++c) {
      if (!(error_weights_[c] > 0.0)) continue;
      Eigen::Vector2d uv;
      Eigen::Matrix<double, 2, 3> J;
      if (!cameras_[c]->projectWithJacobian(point_in_world, uv, J)) return false;
      information += error_weights_[c] * J.transpose() * J;
    }
    const double smallest = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(information, Eigen::EigenvaluesOnly).eigenvalues()(0);
    return smallest > 0.0 && options_.pixel_sigma_px / std::sqrt(smallest) <= limit;
  }

  /// The weight a view of point_observations_ would have in the final DLT if its camera weight were 1: the DLT's
  /// confidence; for a view the robust method uses, 1 (or its confidence with kConfidenceTimesCameraWeight). 0 for
  /// a view the method does not use (or that the gate dropped).
  double inputWeight(const ViewObservation& o) const {
    if (options_.method == TriangulationMethod::kDlt) {
      return detail::usable(o, options_.dlt.min_weight) ? o.weight : 0.0;
    }
    if (!(o.weight > options_.robust.confidence_threshold) || !std::isfinite(o.u) || !std::isfinite(o.v)) return 0.0;
    return options_.robust.final_weights == RobustFinalWeights::kConfidenceTimesCameraWeight ? o.weight : 1.0;
  }

  /// The view of point_observations_ without which the others reproject best (see the top of this file): each view
  /// the method uses is left out in turn of the DLT with the input weights (the normal matrix of all minus its own;
  /// two inverse iterations), and the others' plain mean error compared; `fallback` when no subset gives a finite
  /// error. The views are taken in decreasing order of their error at `point_in_world` (view_errors_ from the
  /// gate's check; the views it did not check are projected here), as candidates and within each candidate's sum,
  /// which stops once the sum exceeds the best so far: the likely culprit comes first, and a subset that keeps it is
  /// abandoned after a projection or two.
  int viewToDrop(const Eigen::Vector3d& point_in_world, int fallback) {
    int m = 0;
    Eigen::Matrix4d total = Eigen::Matrix4d::Zero();
    for (int c = 0; c < numCameras(); ++c) {
      const ViewObservation& o = point_observations_[c];
      const double w = inputWeight(o);
      if (!(w > 0.0)) continue;
      view_normals_[c] = (w * w) * detail::viewNormalMatrix(projections_[c], o.u, o.v);
      total += view_normals_[c];
      if (!(error_weights_[c] > 0.0)) view_errors_[c] = detail::reprojectionError(*cameras_[c], o, c, point_in_world);
      order_[m++] = c;
    }
    std::sort(order_.begin(), order_.begin() + m, [&](int a, int b) { return view_errors_[a] > view_errors_[b]; });
    int best = fallback;
    double best_sum = std::numeric_limits<double>::infinity();
    for (int i = 0; i < m; ++i) {
      const int drop = order_[i];
      // The subset's point only chooses the view (the method then solves without it), so the total minus one view
      // (rounding ~1e-16 of the total) and two inverse iterations (see detail::solvePairBlock()) are enough.
      const Eigen::Matrix4d M = total - view_normals_[drop];
      Eigen::Vector4d x;
      if (!detail::fixesThePoint(M) || !detail::smallestEigenvector(M, x, 2) ||
          !(std::abs(x(3)) > detail::kMinHomogeneousW * x.norm())) {
        continue;
      }
      const Eigen::Vector3d point = x.head<3>() / x(3);
      double sum = 0.0;  // over the m - 1 views kept: comparing sums compares their means
      for (int j = 0; j < m && !(sum > best_sum); ++j) {
        const int c = order_[j];
        if (j != i) sum += detail::reprojectionError(*cameras_[c], point_observations_[c], c, point);
      }
      if (sum < best_sum) {
        best_sum = sum;
        best = drop;
      }
    }
    return best;
  }

  TriangulationOptions options_;
  std::vector<const Camera*> cameras_;
  std::vector<ProjectionMatrix> projections_;
  RobustWorkspace workspace_;
  std::vector<ViewObservation> frame_observations_;
  std::vector<ViewObservation> point_observations_;
  std::vector<double> view_weights_;           ///< final weights of the last solve
  std::vector<double> error_weights_;          ///< a_c of the last solve (see the top of this file)
  std::vector<double> view_errors_;            ///< |pi_c(X) - uv_c| at the point that failed the gate
  std::vector<int> order_;                     ///< the views viewToDrop() considers, worst first
  std::vector<Eigen::Matrix4d> view_normals_;  ///< w^2 x the normal matrix of each view, w its input weight
};

/// Triangulates a whole session: frames x keypoints of 3D points (world frame, m) with their confidences, named as
/// the detections' keypoints, at their rate, through the reprojection gate (options.max_reprojection_error_px).
/// Points that cannot be triangulated or that the gate rejects are NaN with confidence 0; their reason is in
/// `statuses` (frames x keypoints, row-major) when given. Detections' cameras are matched to the rig by
/// name (mmc::Error for a camera missing from the rig). `progress` is called after each frame. Degenerate input is
/// refused first (options.check_input; input_checks.hpp).
inline MarkerTrajectories triangulate(const CameraRig& rig, const Detections& detections,
                                      const TriangulationOptions& options = {},
                                      const TriangulationProgress& progress = {},
                                      std::vector<TriangulationStatus>* statuses = nullptr) {
  check(detections.values.size() ==
            static_cast<std::size_t>(detections.frames) * detections.numCameras() * detections.numKeypoints() * 3,
        "triangulate", "detections: expected frames x cameras x keypoints x 3 = ", detections.frames, " x ",
        detections.numCameras(), " x ", detections.numKeypoints(), " x 3 values, got ", detections.values.size());
  if (options.check_input) checkTriangulationInput(rig, detections, {"triangulate: calibration", "triangulate: detections"});
  FrameTriangulator triangulator(rig, detections.camera_names, options);
  MarkerTrajectories markers(detections.frames, detections.keypoint_names, detections.fps);
  if (statuses) {
    statuses->assign(static_cast<std::size_t>(detections.frames) * detections.numKeypoints(),
                     TriangulationStatus::kTooFewViews);
  }
  for (int f = 0; f < detections.frames; ++f) {
    triangulator.triangulateFrame(detections, f, markers, f,
                                  statuses ? statuses->data() + static_cast<std::size_t>(f) * detections.numKeypoints()
                                           : nullptr);
    if (progress) progress(f + 1, detections.frames);
  }
  return markers;
}

}  // namespace mmc::triangulation
