// Confidence-weighted linear triangulation (DLT) of one point seen by several calibrated cameras.
//
// Which pixels: the DLT works on *undistorted pixels*, the image an ideal pinhole camera with the same K would see
// (Camera::undistortPixel(), which inverts the camera's own model), with P = K [R | t] (Camera::projectionMatrix()).
// This is what Pose2Sim (common.py, weighted_triangulation) and the published pipeline (MultiCameraTracking,
// camera.py, triangulate_point) do. Since u = fx x + cx, the pixel rows are the normalised-coordinate rows scaled by
// fx (u rows) and fy (v rows): u P3 - P1 = fx (x Pn3 - Pn1) with Pn = [R | t].
//
// Rows: for each view with weight w (the detector's confidence), w (u P3 - P1) and w (v P3 - P2) (Hartley and
// Zisserman, "Multiple View Geometry", 2nd ed., section 12.2). The homogeneous point is the right singular vector of
// the stacked rows A for the smallest singular value, i.e. the eigenvector of the 4x4 normal matrix M = A^T A for its
// smallest eigenvalue. M is accumulated view by view (no allocation); its smallest eigenvector is found by shifted
// inverse iteration with an LDL^T factorisation (DltSolver::kInverseIteration, ~25 ns) or by Eigen's
// SelfAdjointEigenSolver (DltSolver::kEigenSolver, ~800 ns); the two agree to rounding (tests).
// 3D confidence: sum w^2 / sum w over the views used (the pipeline's triangulate_point, return_confidence).
#pragma once

#include <mmc/camera/camera.hpp>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

namespace mmc::triangulation {

/// A 3x4 projection matrix P = K [R | t]: world points (m) to undistorted pixels.
using ProjectionMatrix = Eigen::Matrix<double, 3, 4>;

/// Why a point could or could not be triangulated.
enum class TriangulationStatus {
  kOk,           ///< triangulated
  kTooFewViews,  ///< fewer usable views than required (at least two)
  kDegenerate,   ///< the views do not fix a finite point (parallel rays, point at infinity, non-finite numbers)
  /// rejected by the reprojection gate (TriangulationOptions::max_reprojection_error_px): every subset of views the
  /// gate tried, down to the fewest allowed, reprojects with a mean error above the threshold (or rests on fewer
  /// than two agreeing views)
  kReprojectionError,
  /// rejected by the reprojection gate: every subset it tried puts the point behind (or in the plane of) the
  /// camera of a view it was triangulated from
  kBehindCamera,
  /// rejected by the geometric check (TriangulationOptions::max_position_sd): the views it rests on meet at too small
  /// an angle, so that its position along their rays is poorly determined
  kPoorlyDetermined,
};

/// "ok", "too few views", "degenerate", "reprojection error above the threshold", "behind a camera".
inline const char* statusName(TriangulationStatus status) {
  switch (status) {
    case TriangulationStatus::kOk: return "ok";
    case TriangulationStatus::kTooFewViews: return "too few views";
    case TriangulationStatus::kDegenerate: return "degenerate";
    case TriangulationStatus::kReprojectionError: return "reprojection error above the threshold";
    case TriangulationStatus::kBehindCamera: return "behind a camera";
    case TriangulationStatus::kPoorlyDetermined: return "poorly determined (views at a small angle)";
  }
  return "unknown";
}

/// One view of a point, ready for the DLT: an undistorted pixel (see the top of this file) and its weight (the
/// detector's confidence; NaN or <= 0 means not seen). `raw_u`, `raw_v` keep the pixel as detected (with
/// distortion), which the reprojection gate compares with Camera::project() (robust.hpp); undistortObservation()
/// fills them, and they are NaN when unknown (the DLT itself never reads them).
struct ViewObservation {
  double u = std::numeric_limits<double>::quiet_NaN();
  double v = std::numeric_limits<double>::quiet_NaN();
  double weight = 0.0;
  double raw_u = std::numeric_limits<double>::quiet_NaN();
  double raw_v = std::numeric_limits<double>::quiet_NaN();
};

/// A triangulated point in the world frame (m). When status is not kOk the point is NaN and the confidence 0.
struct TriangulatedPoint {
  Eigen::Vector3d point_in_world = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  double confidence = 0.0;  ///< sum w^2 / sum w over the views used, in [0, max w]
  int num_views = 0;        ///< views that entered the final solve (rejected by the gate: its last subset's)
  int dropped_views = 0;    ///< views the reprojection gate (robust.hpp) removed; 0 without the gate
  TriangulationStatus status = TriangulationStatus::kTooFewViews;

  bool ok() const { return status == TriangulationStatus::kOk; }
};

/// How the smallest eigenvector of the 4x4 normal matrix is computed.
enum class DltSolver {
  kInverseIteration,  ///< shifted inverse iteration, LDL^T of M + 1e-12 trace(M) I, started at (0, 0, 0, 1)
  kEigenSolver,       ///< Eigen::SelfAdjointEigenSolver<Matrix4d> (reference; ~30x slower)
};

struct DltOptions {
  /// Views whose weight is below this are skipped (as are NaN pixels and weights <= 0).
  double min_weight = 0.0;
  /// Fewer usable views than this gives kTooFewViews (values below 2 are treated as 2).
  int min_views = 2;
  DltSolver solver = DltSolver::kInverseIteration;
};

namespace detail {

/// Relative shift of the inverse iteration: M + kShift trace(M) I is positive definite even when M is singular
/// (noise-free data), and the convergence factor per iteration is (lambda_1 + shift) / (lambda_2 + shift).
inline constexpr double kInverseIterationShift = 1e-12;
/// |W| below this times |x| (the homogeneous vector, unit norm) is a point at infinity.
inline constexpr double kMinHomogeneousW = 1e-12;

/// The two DLT rows of one view, u P3 - P1 and v P3 - P2 (unweighted), as columns.
inline void dltRows(const ProjectionMatrix& P, double u, double v, Eigen::Vector4d& row_u, Eigen::Vector4d& row_v) {
  row_u = (u * P.row(2) - P.row(0)).transpose();
  row_v = (v * P.row(2) - P.row(1)).transpose();
}

/// The unweighted normal matrix of one view, row_u row_u^T + row_v row_v^T; a view of weight w adds w^2 times it.
inline Eigen::Matrix4d viewNormalMatrix(const ProjectionMatrix& P, double u, double v) {
  Eigen::Vector4d row_u, row_v;
  dltRows(P, u, v, row_u, row_v);
  return row_u * row_u.transpose() + row_v * row_v.transpose();
}

/// The eigenvector of a symmetric positive semi-definite 4x4 M for its smallest eigenvalue, by inverse iteration on
/// M + s I (s = kInverseIterationShift trace(M)) with an unpivoted LDL^T (stable for positive definite matrices),
/// started at e4 = (0, 0, 0, 1): the first iterate is the inhomogeneous least-squares solution (W fixed to 1), the
/// next ones converge to the DLT's singular vector, geometrically with the ratio (lambda_1 + s) / (lambda_2 + s)
/// (below 1e-4 for well-separated views, so two or three iterations). Stops when no component of successive unit
/// iterates differs by more than `tolerance` (at least two iterations). Returns false when M is not finite or the
/// factorisation breaks down.
inline bool smallestEigenvector(const Eigen::Matrix4d& M, Eigen::Vector4d& x, int max_iterations = 8,
                                double tolerance = 1e-12) {
  const double trace = M.trace();
  if (!(trace > 0.0) || !std::isfinite(trace)) return false;
  const double s = kInverseIterationShift * trace;
  // M + s I = L D L^T, L unit lower triangular.
  const double d0 = M(0, 0) + s;
  if (!(d0 > 0.0)) return false;
  const double i0 = 1.0 / d0;
  const double l10 = M(1, 0) * i0, l20 = M(2, 0) * i0, l30 = M(3, 0) * i0;
  const double d1 = M(1, 1) + s - l10 * l10 * d0;
  if (!(d1 > 0.0)) return false;
  const double i1 = 1.0 / d1;
  const double l21 = (M(2, 1) - l20 * l10 * d0) * i1;
  const double l31 = (M(3, 1) - l30 * l10 * d0) * i1;
  const double d2 = M(2, 2) + s - l20 * l20 * d0 - l21 * l21 * d1;
  if (!(d2 > 0.0)) return false;
  const double i2 = 1.0 / d2;
  const double l32 = (M(3, 2) - l30 * l20 * d0 - l31 * l21 * d1) * i2;
  const double d3 = M(3, 3) + s - l30 * l30 * d0 - l31 * l31 * d1 - l32 * l32 * d2;
  if (!(d3 > 0.0)) return false;
  const double i3 = 1.0 / d3;

  double x0 = 0.0, x1 = 0.0, x2 = 0.0, x3 = 1.0;
  Eigen::Vector4d previous = Eigen::Vector4d::Zero();
  for (int iteration = 0; iteration < max_iterations; ++iteration) {
    // Solve (L D L^T) x_new = x.
    const double y0 = x0 * i0;
    const double z1 = x1 - l10 * x0;
    const double y1 = z1 * i1;
    const double z2 = x2 - l20 * x0 - l21 * z1;
    const double y2 = z2 * i2;
    const double z3 = x3 - l30 * x0 - l31 * z1 - l32 * z2;
    x3 = z3 * i3;
    x2 = y2 - l32 * x3;
    x1 = y1 - l21 * x2 - l31 * x3;
    x0 = y0 - l10 * x1 - l20 * x2 - l30 * x3;
    const double norm = std::sqrt(x0 * x0 + x1 * x1 + x2 * x2 + x3 * x3);
    if (!(norm > 0.0) || !std::isfinite(norm)) return false;
    const double inv_norm = 1.0 / norm;
    x0 *= inv_norm, x1 *= inv_norm, x2 *= inv_norm, x3 *= inv_norm;
    const Eigen::Vector4d current(x0, x1, x2, x3);
    // The sign of an iterate is fixed (x_{k+1} = (M + sI)^-1 x_k keeps x_k^T x_{k+1} > 0), so no sign flip to undo.
    if (iteration >= 1 && (current - previous).cwiseAbs().maxCoeff() <= tolerance) break;
    previous = current;
  }
  x = Eigen::Vector4d(x0, x1, x2, x3);
  return true;
}

/// The same with Eigen's SelfAdjointEigenSolver (eigenvalues ascending: column 0).
inline bool smallestEigenvectorEigen(const Eigen::Matrix4d& M, Eigen::Vector4d& x) {
  if (!M.allFinite()) return false;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> solver(M);
  if (solver.info() != Eigen::Success) return false;
  x = solver.eigenvectors().col(0);
  return true;
}

/// Whether the views fix the point in every direction: the leading 3x3 block of M (the quadratic form of a point
/// displacement) must be non-singular. Its LDL^T pivots bound its smallest eigenvalue from above (each pivot is at
/// least the smallest eigenvalue, and their product is the determinant), so a pivot below kMinPivot times its trace
/// means a direction the views do not see: one ray, or several rays through one centre.
inline constexpr double kMinPivot = 1e-9;
inline bool fixesThePoint(const Eigen::Matrix4d& M) {
  const double scale = kMinPivot * (M(0, 0) + M(1, 1) + M(2, 2));
  const double d0 = M(0, 0);
  if (!(d0 > scale)) return false;
  const double l10 = M(1, 0) / d0, l20 = M(2, 0) / d0;
  const double d1 = M(1, 1) - l10 * M(1, 0);
  if (!(d1 > scale)) return false;
  const double l21 = (M(2, 1) - l20 * M(1, 0)) / d1;
  const double d2 = M(2, 2) - l20 * M(2, 0) - l21 * l21 * d1;
  return d2 > scale;
}

/// Solves the normal matrix M and writes the dehomogenised point; kDegenerate when the views do not fix the point
/// (fixesThePoint()), for a point at infinity, or a failure.
inline TriangulationStatus solveNormalMatrix(const Eigen::Matrix4d& M, DltSolver solver, Eigen::Vector3d& point) {
  if (!fixesThePoint(M)) return TriangulationStatus::kDegenerate;
  Eigen::Vector4d x;
  const bool solved = solver == DltSolver::kEigenSolver ? smallestEigenvectorEigen(M, x) : smallestEigenvector(M, x);
  if (!solved) return TriangulationStatus::kDegenerate;
  if (!(std::abs(x(3)) > kMinHomogeneousW * x.norm())) return TriangulationStatus::kDegenerate;
  point = x.head<3>() / x(3);
  return point.allFinite() ? TriangulationStatus::kOk : TriangulationStatus::kDegenerate;
}

/// Whether a view enters the DLT: finite pixel and a weight >= min_weight and > 0.
inline bool usable(const ViewObservation& observation, double min_weight) {
  return observation.weight > 0.0 && observation.weight >= min_weight && std::isfinite(observation.weight) &&
         std::isfinite(observation.u) && std::isfinite(observation.v);
}

}  // namespace detail

/// Confidence-weighted DLT of one point from `num_views` views: projections[i] is camera i's P = K [R | t] and
/// observations[i] its undistorted pixel and weight. Views with NaN pixels or a weight below options.min_weight
/// (or <= 0) are skipped; fewer than two usable views gives a NaN point, confidence 0 and kTooFewViews.
inline TriangulatedPoint triangulateDlt(const ProjectionMatrix* projections, const ViewObservation* observations,
                                        int num_views, const DltOptions& options = {}) {
  TriangulatedPoint result;
  Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
  double sum_w = 0.0, sum_w2 = 0.0;
  int used = 0;
  for (int i = 0; i < num_views; ++i) {
    const ViewObservation& observation = observations[i];
    if (!detail::usable(observation, options.min_weight)) continue;
    const double w = observation.weight;
    Eigen::Vector4d row_u, row_v;
    detail::dltRows(projections[i], observation.u, observation.v, row_u, row_v);
    row_u *= w;
    row_v *= w;
    M.noalias() += row_u * row_u.transpose();
    M.noalias() += row_v * row_v.transpose();
    sum_w += w;
    sum_w2 += w * w;
    ++used;
  }
  result.num_views = used;
  if (used < std::max(2, options.min_views)) return result;
  Eigen::Vector3d point;
  result.status = detail::solveNormalMatrix(M, options.solver, point);
  if (!result.ok()) return result;
  result.point_in_world = point;
  result.confidence = sum_w2 / sum_w;
  return result;
}

/// triangulateDlt() over vectors of equal length (one entry per camera).
inline TriangulatedPoint triangulateDlt(const std::vector<ProjectionMatrix>& projections,
                                        const std::vector<ViewObservation>& observations,
                                        const DltOptions& options = {}) {
  check(projections.size() == observations.size(), "triangulateDlt", "expected one observation per camera, got ",
        observations.size(), " observations for ", projections.size(), " cameras");
  return triangulateDlt(projections.data(), observations.data(), static_cast<int>(projections.size()), options);
}

/// The projection matrices K [R | t] of a rig, in rig order.
inline std::vector<ProjectionMatrix> projectionMatrices(const CameraRig& rig) {
  std::vector<ProjectionMatrix> projections;
  projections.reserve(rig.size());
  for (const Camera& camera : rig) projections.push_back(camera.projectionMatrix());
  return projections;
}

/// A raw (distorted) detection (u, v in px, confidence) made ready for the DLT with the camera's own model, keeping
/// (u, v) as raw_u, raw_v. A NaN pixel, a confidence that is NaN or <= 0, or an undistortion that does not converge
/// gives (NaN, NaN, 0).
inline ViewObservation undistortObservation(const Camera& camera, double u, double v, double confidence) {
  ViewObservation observation;
  if (!(confidence > 0.0) || !std::isfinite(confidence) || !std::isfinite(u) || !std::isfinite(v)) return observation;
  Eigen::Vector2d undistorted;
  if (!camera.undistortPixel(Eigen::Vector2d(u, v), undistorted)) return observation;
  observation.u = undistorted.x();
  observation.v = undistorted.y();
  observation.weight = confidence;
  observation.raw_u = u;
  observation.raw_v = v;
  return observation;
}

/// Triangulates one point from raw detections, one (u, v, confidence) per rig camera (pixels as detected, with
/// distortion): undistorts each with its camera's model, then runs the weighted DLT.
inline TriangulatedPoint triangulateDlt(const CameraRig& rig, const std::vector<Eigen::Vector3d>& uv_confidence,
                                        const DltOptions& options = {}) {
  check(uv_confidence.size() == rig.size(), "triangulateDlt", "expected one observation per camera, got ",
        uv_confidence.size(), " observations for ", rig.size(), " cameras");
  std::vector<ProjectionMatrix> projections = projectionMatrices(rig);
  std::vector<ViewObservation> observations(rig.size());
  for (std::size_t i = 0; i < rig.size(); ++i) {
    observations[i] = undistortObservation(rig[i], uv_confidence[i].x(), uv_confidence[i].y(), uv_confidence[i].z());
  }
  return triangulateDlt(projections, observations, options);
}

}  // namespace mmc::triangulation
