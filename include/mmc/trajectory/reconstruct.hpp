// Trajectory reconstruction: 3D keypoint trajectories of a whole trial fitted to the 2D detections of every camera.
//
// The published pipeline's second finding (Cotton et al. 2023): fitting each keypoint's trajectory as a function of
// time to all the 2D detections, with a robust reprojection loss plus smoothness and skeleton-consistency terms,
// gives inverse kinematics half the pose noise of per-frame robust triangulation. Methods:
//   kRobust    per-frame robust triangulation with the reprojection gate (triangulation/robust.hpp);
//   kSpline    a uniform cubic B-spline per keypoint (trajectory/bspline.hpp; knot spacing 0.04 s), its control
//              points solved by Ceres on the robust reprojection term (costs/trajectory_reprojection.hpp), squared
//              acceleration at the knots (costs/smoothness.hpp) and, when limb_sigma is finite (off by default),
//              limb lengths against per-limb length parameters at the knots (costs/skeleton.hpp); initialised from
//              robust triangulation, filled in by a looser triangulation where it has no point; one Ceres problem
//              per group of keypoints the limb term joins (per keypoint without it);
//   kExplicit  a free 3D point per frame with the same terms at the frames (the seed's explicit baseline);
//   kImplicit  the published implicit MLP (trajectory/implicit_mlp.hpp) trained with Adam on the seed's terms
//              (trajectory/reconstruction_loss.hpp), its output bias started at the robust triangulation's mean.
// The cost (sums, no means; reprojection in px^2, the priors in units of their sigma):
//   sum_{t,j,v} w_tjv rho(|pi_v(x_j(t)) - uv_tjv|)                   w = confidence, views with w > threshold
// + 0.5 sum_{j,m} |x_j''(t_m)|^2 / sigma_a^2                          at the knots (spline) or frames (explicit)
// + 0.5 sum_{l,m} (|x_a(t_m) - x_b(t_m)| - L_l)^2 / sigma_L^2        L_l a free length per limb
// rho is quadratic to 5 px, linear to 40 px and flat beyond: views of another person or limb do not pull.
// Initialisation (spline and explicit): per frame the robust triangulation, and where it has none a triangulation
// from every view above the threshold at a quarter of the weight; per keypoint the points that agree with their
// neighbours in time (a vote, and a bound on acceleration), fitted by a spline with Huber weights, then without the
// points 15 cm off.
// Defaults and why (the synthetic world of a biased, temporally correlated detector, mmc_bench_reconstruct): see
// ReconstructionOptions; there the spline fit has median 5.0 mm, p95 13.7 mm against the detector's aim points
// (robust triangulation: 5.9 and 13.8 mm, reporting 81 % of the seen points against the spline's 99.5 %).
// Support: a point (frame t, keypoint j) is reported only when, within +-support_window of t (0.5 s), there is a
// frame at which at least two cameras saw j (confidence above 0.5), and when at least half of its confident views
// of frame t (without one: of its views) see it within max_reported_error_px (a failed fit otherwise); other points
// are NaN with confidence 0, and counted.
// Confidence of a reported point (the seed's, optimize_reconstruction.py): per-camera weights
// w_v = exp(-|e_v| / 20 px) c_v (c_v the detection's confidence), then sum w_v^2 / sum w_v; 0 where no camera saw it
// in that frame (the trajectory is interpolated there, and says so).
#pragma once

#include <mmc/camera/camera.hpp>
#include <mmc/core/error.hpp>
#include <mmc/core/keypoint_set.hpp>
#include <mmc/core/types.hpp>
#include <mmc/costs/robust_loss.hpp>
#include <mmc/costs/skeleton.hpp>
#include <mmc/costs/smoothness.hpp>
#include <mmc/costs/trajectory_reprojection.hpp>
#include <mmc/trajectory/bspline.hpp>
#include <mmc/trajectory/implicit_mlp.hpp>
#include <mmc/trajectory/reconstruction_loss.hpp>
#include <mmc/triangulation/robust.hpp>

#include <ceres/ceres.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace mmc::trajectory {

enum class ReconstructionMethod { kRobust, kSpline, kExplicit, kImplicit };

inline const char* methodName(ReconstructionMethod method) {
  switch (method) {
    case ReconstructionMethod::kRobust: return "robust";
    case ReconstructionMethod::kSpline: return "spline";
    case ReconstructionMethod::kExplicit: return "explicit";
    case ReconstructionMethod::kImplicit: return "implicit";
  }
  return "unknown";
}

struct ReconstructionOptions {
  ReconstructionMethod method = ReconstructionMethod::kSpline;
  /// Detections with a confidence above this enter the reprojection term, weighted by it. The seed uses 0.5; the
  /// default keeps the low-confidence (occluded) detections at their low weight, because they still place a point
  /// that only one confident view sees: in the synthetic world (occluded views 0.35 +- 0.12 with 3x the pixel noise)
  /// with the defaults, thresholds of 0.1 / 0.3 / 0.5 give the spline fit a p95 of 13.7 / 19.5 / 57.8 mm and a max
  /// of 0.17 / 5.0 / 8.5 m (bench, seeds 1-3).
  double confidence_threshold = 0.1;
  /// A view enters the reprojection term with the weight confidence^confidence_power (measured: 2 changes the
  /// spline's median and p95 by < 0.1 mm, 3 is worse).
  double confidence_power = 1.0;
  /// Quadratic to 5 px, linear to 40 px, flat beyond (the paper's knees are 5 and 10 px with slope 0.1 beyond): a
  /// view of another person or limb (identity swaps last ~8 frames, hundreds of px) still pulls with the paper's
  /// tail, enough to drag a point that one confident view sees along that view's ray by metres; a flat tail ignores
  /// it once the fit is near the truth, which the initialisation sees to. The knee at 40 px (not 20) keeps the pull
  /// of correct occluded views (3x the noise) on a point that drifts along a single confident ray at a trial's end.
  /// Measured (spline, bench --quick, seeds 1-3): paper's loss p95 16.0 mm, max 899 mm; flat beyond 20 px: 14.4 and
  /// 511 mm (0.05 s knots); with the defaults, flat beyond 20 / 30 / 40 / 50 / 100 px: max 557 / 556 / 108 / 278 /
  /// 278 mm at the same median and p95 (4.9, 13.5 mm); a tail slope of 0.01 or 0.03 instead: max 228, 774 mm.
  costs::RobustLoss loss = costs::RobustLoss{5.0, 40.0, 0.0};
  /// Largest knot spacing of the spline (s); the trial is divided evenly. 0.04 s: swing feet and hands accelerate at
  /// > 50 m/s^2 for ~0.1 s, which 0.1 s knots cannot follow (their median error at those frames was 29 mm, the
  /// explicit fit's 7 mm; overall p95 39 -> 16 mm at 0.05 s, 13.5 mm at 0.04 s; 1/30 s: 13.4 mm).
  double knot_spacing = 0.04;
  /// Standard deviation of the acceleration prior (m/s^2); +infinity turns the term off. Measured with 0.04 s knots
  /// (bench, seeds 1-3; p95 mm / jitter at normal 1.0 m/s, 1.4 m/s, foot drop): 15: 13.5 / 0.85, 15.9 / 0.69,
  /// 16.4 / 0.71; 25: 13.7 / 0.96, 15.7 / 0.79, 15.8 / 0.80; 40: 14.2 / 1.03, 15.9 / 0.87, 15.9 / 0.87. 25 keeps
  /// the jitter near the truth's in the faster walks without giving up p95.
  double acceleration_sigma = 25.0;
  /// Standard deviation of a limb's length about its fitted constant (m); +infinity (the default) turns the term off.
  /// At 0.02 m it is weak beside the reprojection term (a 1 cm error costs ~0.1 there, ~30 px^2 in ten views): the
  /// spline's median, p95 and max were unchanged with it (bench, 0.05 s knots; also on a truly rigid limb of the
  /// tests' scene), and the fit took 40 % longer (the limbs join keypoints into one Ceres problem).
  double limb_sigma = std::numeric_limits<double>::infinity();
  /// A point is reported when, within +- this (s), there is a frame at which >= min_support_cameras cameras saw it
  /// with a confidence above support_confidence (0.5 s: issue 9 asks for every point seen within 0.5 s).
  double support_window = 0.5;
  /// A trade-off: feet that no two cameras see confidently (walkway ends, occlusion) are not reported, and the
  /// footfalls there are lost: the aim points themselves, restricted to the points seen at 0.5, find 29 of 49
  /// footfalls (45 unrestricted). At 0.3 / 0.2 the spline reports 99.0 / 99.6 % of all points and finds 39 / 43
  /// footfalls, at a p95 of 15.4 / 15.9 mm against 13.5 (measured with sigma_a 15).
  double support_confidence = 0.5;
  /// A reported point fails (is dropped, counted unsupported) when fewer than half of its views with a confidence
  /// above support_confidence (without one: of its views above the threshold) see it within this (px) in front of
  /// the camera. A vote, not a mean: a mean over the views drops every point one swapped view sees (measured: the
  /// share of seen points reported 90 -> 99.5 %).
  double max_reported_error_px = 30.0;
  int min_support_cameras = 2;
  /// The initial spline (fitted to the robust triangulation) finally leaves out points farther than this from it (m).
  double initial_outlier_distance = 0.15;
  /// Where the robust triangulation has no point (fewer than two confident views, a poorly determined point), the
  /// initialisation takes the point of a looser one (every view above confidence_threshold, confidence x camera
  /// weight, position sd up to loose_position_sd) at this fraction of its confidence; 0 turns it off. Without it
  /// the initial spline extrapolates over such runs (trial ends, occluded hands), metres off, and the fit stays
  /// there (measured: spline max 15.7 m -> 0.9 m, mean 12.7 -> 6.8 mm).
  double loose_triangulation_weight = 0.25;
  double loose_position_sd = 0.1;
  /// Roll-off of the per-camera weights exp(-|e| / d) of the 3D confidence (px; the seed: 20).
  double confidence_distance_px = 20.0;
  /// Per problem (one per keypoint without the limb term). Measured: 5, 10 and 20 give the same median and p95
  /// within 0.1 mm.
  int max_iterations = 10;
  /// Threads for Ceres' residual evaluation and the triangulation-free parts (>= 1).
  int num_threads = 1;
  ceres::LinearSolverType linear_solver = ceres::SPARSE_NORMAL_CHOLESKY;
  /// The initialisation (and the kRobust method itself).
  triangulation::TriangulationOptions triangulation;
  /// The network and its training (kImplicit); its `threads` follow num_threads when 0.
  ImplicitMlpOptions implicit;
};

/// The three terms of the cost (see the top of this file).
struct LossTerms {
  double reprojection = 0.0;  ///< sum w rho (px^2)
  double smoothness = 0.0;
  double skeleton = 0.0;
  double total() const { return reprojection + smoothness + skeleton; }
};

struct ReconstructionResult {
  MarkerTrajectories markers;
  /// frames x keypoints: the confidence-weighted mean reprojection error (px) over the views above the threshold in
  /// that frame (NaN without views or for an unreported point), and the number of those views.
  std::vector<double> reprojection_error_px;
  std::vector<int> views;
  int reported_points = 0;    ///< finite points in `markers`
  int unsupported_points = 0; ///< points left out by the support rule (or that the robust method could not solve)
  /// Sums over the solver's problems (one per group of keypoints joined by limbs: one per keypoint without the
  /// limb term).
  LossTerms initial, final;
  int iterations = 0;         ///< the most iterations of any problem
  bool converged = false;     ///< every problem converged
  std::string solver_report;  ///< Ceres' full report of the problem with the most iterations (empty for kRobust)
  double seconds = 0.0;       ///< wall time of the whole reconstruction
};

/// Called with a stage name and progress (done, total) as the reconstruction runs.
using ReconstructionProgress = std::function<void(const std::string& stage, int done, int total)>;

namespace detail {

/// support[t * K + j]: within +-window frames of t there is a frame at which at least `min_cameras` cameras saw
/// keypoint j above the threshold (a frame it could be triangulated at).
inline std::vector<char> supportMask(const Detections& d, double threshold, int window, int min_cameras) {
  const int F = d.frames, C = d.numCameras(), K = d.numKeypoints();
  std::vector<char> support(static_cast<std::size_t>(F) * K, 0);
  std::vector<int> prefix(static_cast<std::size_t>(F) + 1);
  for (int j = 0; j < K; ++j) {
    prefix[0] = 0;
    for (int t = 0; t < F; ++t) {
      int seen = 0;
      for (int c = 0; c < C; ++c)
        seen += d.confidence(t, c, j) > threshold && std::isfinite(d.u(t, c, j)) && std::isfinite(d.v(t, c, j));
      prefix[t + 1] = prefix[t] + (seen >= min_cameras);
    }
    for (int t = 0; t < F; ++t) {
      const int lo = std::max(0, t - window), hi = std::min(F, t + window + 1);
      support[static_cast<std::size_t>(t) * K + j] = prefix[hi] > prefix[lo];
    }
  }
  return support;
}

/// The views of keypoint j at frame t above the threshold.
inline void pointViews(const Detections& d, const std::vector<const Camera*>& cameras, int t, int j, double threshold,
                       std::vector<costs::PixelObservation>& views) {
  views.clear();
  for (int c = 0; c < d.numCameras(); ++c) {
    const double conf = d.confidence(t, c, j), u = d.u(t, c, j), v = d.v(t, c, j);
    if (conf > threshold && std::isfinite(u) && std::isfinite(v) && std::isfinite(conf))
      views.push_back({cameras[c], Eigen::Vector2d(u, v), conf});
  }
}

class ProgressCallback : public ceres::IterationCallback {
 public:
  ProgressCallback(const ReconstructionProgress& progress, int max_iterations)
      : progress_(progress), max_iterations_(max_iterations) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& summary) override {
    if (progress_) progress_("fitting", summary.iteration, max_iterations_);
    return ceres::SOLVER_CONTINUE;
  }

 private:
  const ReconstructionProgress& progress_;
  int max_iterations_;
};

/// Triangulated points of keypoint j that agree with their neighbours in time. Two tests, both must pass:
/// - a vote: at least half of the finite points g within +-window frames (when there are at least four) lie within
///   d0 + v_max |t_f - t_g| of point f (d0 = 5 cm, v_max = 5 m/s, about the fastest a foot moves in swing). A wrong
///   identity or a left/right swap in a few views lasts several frames and moves the point by far more; a
///   least-squares fit would follow it;
/// - a local bound on acceleration: over the pairs of finite points g1 < f < g2 within 3 frames, the median of the
///   distance of point f to the line through them, less d0 + a_max (t_f - t_g1)(t_g2 - t_f) / 2 (a_max = 100 m/s^2,
///   above a swing foot's peak), is <= 0. A lone wrong point (two views, one of them a confident mistake) is tens
///   of cm off its neighbours and passes the vote when the keypoint is slow; this catches it.
inline std::vector<char> consistentInTime(const MarkerTrajectories& triangulated, int j, int window) {
  constexpr double kD0 = 0.05, kMaxSpeed = 5.0, kMaxAcceleration = 100.0;
  constexpr int kLocal = 3;
  const int F = triangulated.frames;
  const double dt = 1.0 / triangulated.fps;
  auto usable = [&](int f) {
    return triangulated.point(f, j).allFinite() && triangulated.pointConfidence(f, j) > 0.0;
  };
  std::vector<char> keep(F, 0);
  std::vector<double> excess;
  for (int f = 0; f < F; ++f) {
    if (!usable(f)) continue;
    const Eigen::Vector3d x = triangulated.point(f, j);
    int neighbours = 0, agreeing = 0;
    for (int g = std::max(0, f - window); g < std::min(F, f + window + 1); ++g) {
      if (g == f || !usable(g)) continue;
      ++neighbours;
      agreeing += (x - triangulated.point(g, j)).norm() <= kD0 + kMaxSpeed * std::abs(f - g) * dt;
    }
    if (neighbours >= 4 && 2 * agreeing < neighbours) continue;  // too few neighbours to outvote it: kept
    excess.clear();
    for (int g1 = std::max(0, f - kLocal); g1 < f; ++g1) {
      if (!usable(g1)) continue;
      for (int g2 = f + 1; g2 <= std::min(F - 1, f + kLocal); ++g2) {
        if (!usable(g2)) continue;
        const double s = static_cast<double>(f - g1) / (g2 - g1);
        const Eigen::Vector3d line = (1.0 - s) * triangulated.point(g1, j) + s * triangulated.point(g2, j);
        excess.push_back((x - line).norm() - kD0 - 0.5 * kMaxAcceleration * (f - g1) * (g2 - f) * dt * dt);
      }
    }
    if (!excess.empty()) {
      std::nth_element(excess.begin(), excess.begin() + excess.size() / 2, excess.end());
      if (excess[excess.size() / 2] > 0.0) continue;
    }
    keep[f] = 1;
  }
  return keep;
}

/// Robust initial spline of one keypoint from its triangulated points: the points consistentInTime(), weighted by
/// their triangulation confidence, in least squares, then two rounds of Huber weights (down-weighting points more
/// than 5 cm from the fit), then two rounds that also leave out points farther than `outlier_distance` (m).
inline bool initialSpline(const UniformCubicBSpline& spline, const MarkerTrajectories& triangulated, int j,
                          double outlier_distance, Eigen::MatrixX3d& control) {
  const int F = triangulated.frames;
  const std::vector<char> consistent = consistentInTime(triangulated, j, static_cast<int>(std::lround(0.33 * triangulated.fps)));
  std::vector<double> t(F), w(F), base(F);
  Eigen::MatrixX3d x(F, 3);
  for (int f = 0; f < F; ++f) {
    t[f] = f / triangulated.fps;
    x.row(f) = triangulated.point(f, j).transpose();
    base[f] = consistent[f] ? triangulated.pointConfidence(f, j) : 0.0;
    w[f] = base[f];
  }
  constexpr double kLambda = 1e-3, kHuber = 0.05;
  for (int round = 0; round < 5; ++round) {
    if (!fitBSpline(spline, t, x, w, kLambda, control)) return false;
    for (int f = 0; f < F; ++f) {
      if (!(base[f] > 0.0)) continue;
      const double r = (spline.evaluate(control, t[f]) - x.row(f)).norm();
      w[f] = round >= 2 && r > outlier_distance ? 0.0 : base[f] * (r > kHuber ? kHuber / r : 1.0);
    }
  }
  return true;
}

}  // namespace detail

/// Reconstructs the 3D trajectories of every keypoint of `detections` (one person, frames x cameras x keypoints)
/// seen by `rig` (cameras matched by name), with the limbs of `keypoints` for the skeleton term (its names must be
/// the detections' keypoints, in order). Throws mmc::Error for inconsistent inputs and for degenerate data: fewer
/// than two cameras, no detection above the confidence threshold, a non-positive rate, and the pre-solve checks of
/// triangulation::checkTriangulationInput() (options.triangulation.check_input).
inline ReconstructionResult reconstruct(const CameraRig& rig, const Detections& detections, const KeypointSet& keypoints,
                                        const ReconstructionOptions& options = {},
                                        const ReconstructionProgress& progress = {}) {
  const auto start_time = std::chrono::steady_clock::now();
  const int F = detections.frames, C = detections.numCameras(), K = detections.numKeypoints();
  check(detections.values.size() == static_cast<std::size_t>(F) * C * K * 3, "reconstruct",
        "detections: expected frames x cameras x keypoints x 3 values");
  check(std::isfinite(detections.fps) && detections.fps > 0.0, "reconstruct", "detections: expected a frame rate > 0, got ",
        detections.fps);
  check(F >= 1, "reconstruct", "detections: no frames");
  check(C >= 2, "reconstruct", "detections: ", C, " camera(s); at least two are needed to reconstruct in 3D");
  check(keypoints.names == detections.keypoint_names, "reconstruct", "keypoint set ", keypoints.name,
        " does not name the detections' ", K, " keypoints in their order");
  check(options.knot_spacing > 0.0 && std::isfinite(options.knot_spacing), "reconstruct", "knot spacing must be > 0 s");
  check(options.acceleration_sigma > 0.0 && options.limb_sigma > 0.0, "reconstruct",
        "acceleration_sigma and limb_sigma must be > 0 (+infinity turns a term off)");
  check(options.support_window >= 0.0 && options.min_support_cameras >= 1 && options.num_threads >= 1 &&
            options.max_iterations >= 0 && options.confidence_distance_px > 0.0,
        "reconstruct", "invalid options (support window >= 0 s, min support cameras >= 1, threads >= 1)");
  options.loss.validate("reconstruct: loss");
  std::vector<const Camera*> cameras;
  for (const std::string& name : detections.camera_names) cameras.push_back(&rig.camera(name));
  long usable = 0;
  for (int t = 0; t < F; ++t)
    for (int c = 0; c < C; ++c)
      for (int j = 0; j < K; ++j) usable += detections.confidence(t, c, j) > options.confidence_threshold;
  check(usable > 0, "reconstruct", "no detection has a confidence above ", options.confidence_threshold,
        " (all confidences zero?)");
  // The other degenerate input (NaN pixels, one camera seeing, a calibration in the wrong unit, a camera looking
  // away, left and right swapped), refused before anything is solved; the triangulations below need not repeat it.
  if (options.triangulation.check_input)
    triangulation::checkTriangulationInput(rig, detections, {"reconstruct: calibration", "reconstruct: detections"});
  triangulation::TriangulationOptions triangulation_options = options.triangulation;
  triangulation_options.check_input = false;

  ReconstructionResult result;
  if (progress) progress("triangulating", 0, F);
  triangulation::TriangulationProgress triangulation_progress;
  if (progress) triangulation_progress = [&](int done, int total) { progress("triangulating", done, total); };
  MarkerTrajectories triangulated =
      triangulation::triangulate(rig, detections, triangulation_options, triangulation_progress);
  if (options.method != ReconstructionMethod::kRobust && options.loose_triangulation_weight > 0.0) {
    triangulation::TriangulationOptions loose = triangulation_options;
    loose.robust.confidence_threshold = options.confidence_threshold;
    loose.robust.final_weights = triangulation::RobustFinalWeights::kConfidenceTimesCameraWeight;
    loose.max_position_sd = options.loose_position_sd;
    const MarkerTrajectories fallback = triangulation::triangulate(rig, detections, loose);
    for (int t = 0; t < F; ++t)
      for (int j = 0; j < K; ++j)
        if (!triangulated.point(t, j).allFinite() && fallback.point(t, j).allFinite()) {
          triangulated.point(t, j) = fallback.point(t, j);
          triangulated.pointConfidence(t, j) = options.loose_triangulation_weight * fallback.pointConfidence(t, j);
        }
  }

  std::vector<costs::PixelObservation> views;
  auto finish = [&](MarkerTrajectories markers) {
    // Statistics and the seed's 3D confidence from the reported points.
    result.reprojection_error_px.assign(static_cast<std::size_t>(F) * K, std::numeric_limits<double>::quiet_NaN());
    result.views.assign(static_cast<std::size_t>(F) * K, 0);
    result.reported_points = result.unsupported_points = 0;
    for (int t = 0; t < F; ++t) {
      for (int j = 0; j < K; ++j) {
        const std::size_t i = static_cast<std::size_t>(t) * K + j;
        detail::pointViews(detections, cameras, t, j, options.confidence_threshold, views);
        result.views[i] = static_cast<int>(views.size());
        Eigen::Vector3d x = markers.point(t, j);
        if (x.allFinite() && options.method != ReconstructionMethod::kRobust) {
          // The failed-fit check (options.max_reported_error_px): at least half of the confident views (or, without
          // one, of the views above the threshold) must see the point within the limit. A vote, not a mean: a
          // view of another person or limb (hundreds of px) must not drop a point that the others agree on.
          int confident = 0, agreeing = 0, others = 0, others_agreeing = 0;
          for (const auto& view : views) {
            Eigen::Vector2d uv;
            const bool is_confident = view.weight > options.support_confidence;
            const bool agrees = view.camera->project(x, uv) && (uv - view.uv).norm() <= options.max_reported_error_px;
            confident += is_confident;
            agreeing += is_confident && agrees;
            others += !is_confident;
            others_agreeing += !is_confident && agrees;
          }
          const bool failed = confident > 0 ? 2 * agreeing < confident
                                            : others > 0 && 2 * others_agreeing < others;
          if (failed) {
            markers.point(t, j).setConstant(std::numeric_limits<double>::quiet_NaN());
            x = markers.point(t, j);
          }
        }
        if (!x.allFinite()) {
          ++result.unsupported_points;
          markers.pointConfidence(t, j) = 0.0;
          continue;
        }
        ++result.reported_points;
        double sum_w = 0.0, sum_w2 = 0.0, sum_c = 0.0, sum_ce = 0.0;
        for (const auto& view : views) {
          Eigen::Vector2d uv;
          if (!view.camera->project(x, uv)) continue;
          const double e = (uv - view.uv).norm();
          const double w = std::exp(-e / options.confidence_distance_px) * view.weight;
          sum_w += w;
          sum_w2 += w * w;
          sum_c += view.weight;
          sum_ce += view.weight * e;
        }
        if (sum_c > 0.0) result.reprojection_error_px[i] = sum_ce / sum_c;
        if (options.method != ReconstructionMethod::kRobust) markers.pointConfidence(t, j) = sum_w > 0.0 ? sum_w2 / sum_w : 0.0;
      }
    }
    result.markers = std::move(markers);
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
    return std::move(result);
  };
  if (options.method == ReconstructionMethod::kRobust) return finish(std::move(triangulated));
  const std::vector<char> support =
      detail::supportMask(detections, options.support_confidence,
                          static_cast<int>(std::floor(options.support_window * detections.fps + 1e-9)),
                          options.min_support_cameras);
  auto supported = [&](MarkerTrajectories markers) {
    for (int t = 0; t < F; ++t)
      for (int j = 0; j < K; ++j)
        if (!support[static_cast<std::size_t>(t) * K + j]) markers.point(t, j).setConstant(std::numeric_limits<double>::quiet_NaN());
    return markers;
  };

  if (options.method == ReconstructionMethod::kImplicit) {
    const ReconstructionLoss loss(rig, detections, keypoints, options.confidence_threshold, options.loss);
    ImplicitMlpOptions mlp = options.implicit;
    if (mlp.threads == 0) mlp.threads = options.num_threads;
    ImplicitMlpTrainer<float> trainer(loss, mlp);
    trainer.initializeOutputBias(triangulated.xyz);
    const auto loss_terms = [&](const MlpLossTerms& terms) {
      LossTerms t;
      t.reprojection = terms.data;
      t.smoothness = terms.smoothness;
      t.skeleton = terms.skeleton;
      return t;
    };
    result.initial = loss_terms(trainer.evaluate(mlp.regulariser_start, false));
    const MlpTrainingReport report = trainer.train([&](const MlpStepReport& step) {
      if (progress) progress("training", static_cast<int>(step.step + 1), mlp.steps);
      return true;
    });
    result.final = loss_terms(trainer.evaluate(mlp.regulariser_start, false));
    result.iterations = static_cast<int>(report.steps);
    result.converged = report.converged;
    return finish(supported(trainer.trajectories(detections.keypoint_names, detections.fps)));
  }

  const bool spline_method = options.method == ReconstructionMethod::kSpline;
  const UniformCubicBSpline spline = UniformCubicBSpline::covering(0.0, (F - 1) / detections.fps, options.knot_spacing);
  const int B = spline_method ? spline.numControlPoints() : F;  // parameter blocks per keypoint
  std::vector<double> parameters(static_cast<std::size_t>(K) * B * 3, 0.0);
  auto block = [&](int j, int b) { return parameters.data() + (static_cast<std::size_t>(j) * B + b) * 3; };
  std::vector<char> initialised(K, 0);
  for (int j = 0; j < K; ++j) {
    Eigen::MatrixX3d control;
    if (!detail::initialSpline(spline, triangulated, j, options.initial_outlier_distance, control)) continue;
    initialised[j] = 1;
    for (int b = 0; b < B; ++b) {
      const Eigen::RowVector3d x = spline_method ? Eigen::RowVector3d(control.row(b))
                                                 : spline.evaluate(control, b / detections.fps);
      Eigen::Map<Eigen::Vector3d>(block(j, b)) = x.transpose();
    }
  }
  // Limb lengths: the median of the triangulated lengths.
  std::vector<double> limb_lengths(keypoints.limbs.size(), 0.0);
  std::vector<char> limb_used(keypoints.limbs.size(), 0);
  for (std::size_t l = 0; l < keypoints.limbs.size(); ++l) {
    const auto [a, b] = keypoints.limbs[l];
    std::vector<double> lengths;
    for (int t = 0; t < F; ++t) {
      const double d = (triangulated.point(t, a) - triangulated.point(t, b)).norm();
      if (std::isfinite(d)) lengths.push_back(d);
    }
    if (lengths.size() < 2 || !initialised[a] || !initialised[b]) continue;
    std::nth_element(lengths.begin(), lengths.begin() + lengths.size() / 2, lengths.end());
    limb_lengths[l] = lengths[lengths.size() / 2];
    limb_used[l] = 1;
  }

  // Keypoints are coupled only by the limb term: one Ceres problem per connected group of keypoints (each keypoint
  // alone without the limb term), so that each converges on its own and a linear solve never spans the others.
  std::vector<int> group_of(K);
  for (int j = 0; j < K; ++j) group_of[j] = j;
  const auto root = [&](int j) {
    while (group_of[j] != j) j = group_of[j] = group_of[group_of[j]];
    return j;
  };
  if (std::isfinite(options.limb_sigma))
    for (std::size_t l = 0; l < keypoints.limbs.size(); ++l)
      if (limb_used[l]) group_of[root(keypoints.limbs[l].first)] = root(keypoints.limbs[l].second);
  std::vector<std::vector<int>> groups;
  {
    std::vector<int> index(K, -1);
    for (int j = 0; j < K; ++j) {
      if (!initialised[j]) continue;
      const int r = root(j);
      if (index[r] < 0) {
        index[r] = static_cast<int>(groups.size());
        groups.emplace_back();
      }
      groups[index[r]].push_back(j);
    }
  }
  const double spacing = spline_method ? spline.spacing : 1.0 / detections.fps;
  std::vector<double> beta;
  result.converged = !groups.empty();
  int most_iterations = -1;
  for (std::size_t g = 0; g < groups.size(); ++g) {
    const std::vector<int>& members = groups[g];
    std::vector<char> member(K, 0);
    for (int j : members) member[j] = 1;
    ceres::Problem::Options problem_options;
    problem_options.cost_function_ownership = ceres::TAKE_OWNERSHIP;
    ceres::Problem problem(problem_options);
    std::vector<ceres::ResidualBlockId> reprojection_blocks, smoothness_blocks, skeleton_blocks;
    std::vector<double*> blocks;
    for (int t = 0; t < F; ++t) {
      std::array<double, 4> beta4;
      const int first = spline_method ? spline.basis(t / detections.fps, beta4) : t;
      if (spline_method) beta.assign(beta4.begin(), beta4.end());
      else beta.assign(1, 1.0);
      for (int j : members) {
        detail::pointViews(detections, cameras, t, j, options.confidence_threshold, views);
        blocks.clear();
        Eigen::Vector3d x0 = Eigen::Vector3d::Zero();
        for (std::size_t k = 0; k < beta.size(); ++k) {
          blocks.push_back(block(j, first + static_cast<int>(k)));
          x0 += beta[k] * Eigen::Map<const Eigen::Vector3d>(blocks.back());
        }
        // Only views whose camera has the initial point in front (see costs/trajectory_reprojection.hpp).
        views.erase(std::remove_if(views.begin(), views.end(),
                                   [&](const costs::PixelObservation& v) {
                                     Eigen::Vector2d uv;
                                     return !v.camera->project(x0, uv);
                                   }),
                    views.end());
        if (views.empty()) continue;
        if (options.confidence_power != 1.0)
          for (costs::PixelObservation& v : views) v.weight = std::pow(v.weight, options.confidence_power);
        reprojection_blocks.push_back(
            problem.AddResidualBlock(new costs::MultiViewReprojection(views, beta, options.loss), nullptr, blocks));
      }
    }
    if (std::isfinite(options.acceleration_sigma)) {
      for (int j : members) {
        for (int b = 0; b + 2 < B; ++b)
          smoothness_blocks.push_back(problem.AddResidualBlock(
              costs::AccelerationSmoothness::Create(spacing, options.acceleration_sigma), nullptr, block(j, b),
              block(j, b + 1), block(j, b + 2)));
      }
    }
    if (std::isfinite(options.limb_sigma)) {
      const int knots = spline_method ? spline.numKnots() : F;
      for (std::size_t l = 0; l < keypoints.limbs.size(); ++l) {
        const auto [a, b] = keypoints.limbs[l];
        if (!limb_used[l] || !member[a]) continue;
        for (int m = 0; m < knots; ++m) {
          if (spline_method) {
            skeleton_blocks.push_back(problem.AddResidualBlock(
                costs::SplineLimbLengthError::Create(options.limb_sigma), nullptr,
                {block(a, m), block(a, m + 1), block(a, m + 2), block(b, m), block(b, m + 1), block(b, m + 2),
                 &limb_lengths[l]}));
          } else {
            skeleton_blocks.push_back(problem.AddResidualBlock(costs::LimbLengthError::Create(options.limb_sigma),
                                                               nullptr, block(a, m), block(b, m), &limb_lengths[l]));
          }
        }
      }
    }
    if (problem.NumResidualBlocks() == 0) continue;
    auto evaluateTerms = [&]() {
      LossTerms terms;
      auto sum = [&](const std::vector<ceres::ResidualBlockId>& ids) {
        if (ids.empty()) return 0.0;
        ceres::Problem::EvaluateOptions evaluate;
        evaluate.residual_blocks = ids;
        evaluate.num_threads = options.num_threads;
        double cost = 0.0;
        problem.Evaluate(evaluate, &cost, nullptr, nullptr, nullptr);
        return cost;
      };
      terms.reprojection = sum(reprojection_blocks);
      terms.smoothness = sum(smoothness_blocks);
      terms.skeleton = sum(skeleton_blocks);
      return terms;
    };
    const LossTerms initial = evaluateTerms();
    ceres::Solver::Options solver;
    solver.linear_solver_type = options.linear_solver;
    solver.max_num_iterations = options.max_iterations;
    solver.num_threads = options.num_threads;
    solver.function_tolerance = 1e-7;
    solver.minimizer_progress_to_stdout = false;
    solver.logging_type = ceres::SILENT;
    detail::ProgressCallback callback(progress, options.max_iterations);
    if (progress) solver.callbacks.push_back(&callback);
    ceres::Solver::Summary summary;
    ceres::Solve(solver, &problem, &summary);
    check(summary.IsSolutionUsable(), "reconstruct", "the solver failed: ", summary.message);
    const LossTerms final_terms = evaluateTerms();
    result.initial.reprojection += initial.reprojection;
    result.initial.smoothness += initial.smoothness;
    result.initial.skeleton += initial.skeleton;
    result.final.reprojection += final_terms.reprojection;
    result.final.smoothness += final_terms.smoothness;
    result.final.skeleton += final_terms.skeleton;
    const int iterations = static_cast<int>(summary.iterations.size()) - 1;
    result.converged = result.converged && summary.termination_type == ceres::CONVERGENCE;
    if (iterations > most_iterations) {
      most_iterations = iterations;
      result.iterations = iterations;
      result.solver_report = summary.FullReport();
    }
  }

  MarkerTrajectories markers(F, detections.keypoint_names, detections.fps);
  for (int j = 0; j < K; ++j) {
    if (!initialised[j]) continue;
    Eigen::MatrixX3d control;
    if (spline_method) control = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(block(j, 0), B, 3);
    for (int t = 0; t < F; ++t) {
      if (!support[static_cast<std::size_t>(t) * K + j]) continue;
      markers.point(t, j) = spline_method ? Eigen::Vector3d(spline.evaluate(control, t / detections.fps).transpose())
                                          : Eigen::Vector3d(Eigen::Map<const Eigen::Vector3d>(block(j, t)));
    }
  }
  return finish(std::move(markers));
}

}  // namespace mmc::trajectory
