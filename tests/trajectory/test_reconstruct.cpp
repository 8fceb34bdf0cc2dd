// Tests of trajectory reconstruction on small synthetic problems with known truth: the B-spline basis and fit, then
// reconstruct() with every method (noise-free exactness, noise reduction against per-frame triangulation, outliers,
// the support rule, the 3D confidence) and its refusals of degenerate input.
#include <gtest/gtest.h>

#include <mmc/trajectory/bspline.hpp>
#include <mmc/trajectory/reconstruct.hpp>

#include "../rig_util.hpp"

#include <cmath>
#include <random>
#include <vector>

namespace {

using namespace mmc;
using namespace mmc::trajectory;

constexpr double kPi = 3.14159265358979323846;

TEST(BSpline, BasisIsAPartitionOfUnityWithKnotValues) {
  const UniformCubicBSpline spline = UniformCubicBSpline::covering(0.0, 1.0, 0.3);
  EXPECT_EQ(spline.segments, 4);  // ceil(1 / 0.3)
  EXPECT_DOUBLE_EQ(spline.spacing, 0.25);
  EXPECT_EQ(spline.numControlPoints(), 7);
  for (double t = 0.0; t <= 1.0; t += 0.01) {
    std::array<double, 4> w;
    const int i = spline.basis(t, w);
    EXPECT_GE(i, 0);
    EXPECT_LE(i + 3, spline.numControlPoints() - 1);
    EXPECT_NEAR(w[0] + w[1] + w[2] + w[3], 1.0, 1e-15);
    for (double v : w) EXPECT_GE(v, -1e-15);
  }
  // At knot m: (c_m + 4 c_{m+1} + c_{m+2}) / 6.
  Eigen::MatrixX3d control(7, 3);
  for (int i = 0; i < 7; ++i) control.row(i) << i * i, -i, 2.0 * i + 1.0;
  const Eigen::RowVector3d at_knot2 = spline.evaluate(control, 0.5);
  EXPECT_NEAR((at_knot2 - (control.row(2) + 4.0 * control.row(3) + control.row(4)) / 6.0).norm(), 0.0, 1e-12);
  EXPECT_THROW(UniformCubicBSpline::covering(1.0, 0.0, 0.1), Error);
}

TEST(BSpline, FitReproducesACubicAndBridgesGaps) {
  const UniformCubicBSpline spline = UniformCubicBSpline::covering(0.0, 2.0, 0.1);
  std::vector<double> t, w;
  Eigen::MatrixX3d x(61, 3);
  for (int i = 0; i <= 60; ++i) {
    const double s = i / 30.0;
    t.push_back(s);
    w.push_back(i >= 20 && i < 30 ? 0.0 : 1.0);  // a 1/3 s gap
    x.row(i) << 0.5 * s * s * s - s + 1.0, 2.0 * s * s, -0.3 * s;
  }
  Eigen::MatrixX3d control;
  ASSERT_TRUE(fitBSpline(spline, t, x, w, 1e-8, control));
  double worst = 0.0;
  for (int i = 0; i <= 60; ++i) worst = std::max(worst, (spline.evaluate(control, t[i]) - x.row(i)).norm());
  EXPECT_LT(worst, 1e-6);  // cubic splines reproduce cubics, gap included
  std::vector<double> none(t.size(), 0.0);
  EXPECT_FALSE(fitBSpline(spline, t, x, none, 1e-3, control));
}

/// A small walking-like scene: three keypoints (0 and 1 a rigid 0.4 m limb, 2 a free point) on smooth paths, seen
/// by a ring of six cameras at 30 fps for 1.5 s.
struct Scene {
  CameraRig rig = test::ringRig(6);
  KeypointSet keypoints;
  MarkerTrajectories truth;
  Detections detections;

  explicit Scene(double noise_px, unsigned seed = 1) {
    keypoints.name = "test";
    keypoints.names = {"hip", "knee", "hand"};
    keypoints.limbs = {{0, 1}};
    const int frames = 45;
    truth = MarkerTrajectories(frames, keypoints.names, 30.0);
    for (int f = 0; f < frames; ++f) {
      const double t = f / 30.0;
      const Eigen::Vector3d hip(0.6 * t - 0.4, 0.05 * std::sin(2 * kPi * t), 1.0 + 0.02 * std::cos(4 * kPi * t));
      const double angle = 0.5 * std::sin(2 * kPi * t);
      truth.point(f, 0) = hip;
      truth.point(f, 1) = hip + 0.4 * Eigen::Vector3d(std::sin(angle), 0.0, -std::cos(angle));
      truth.point(f, 2) = Eigen::Vector3d(0.1 * std::cos(3 * t), 0.3 + 0.2 * std::sin(3 * t), 1.3 + 0.1 * t * t);
      for (int j = 0; j < 3; ++j) truth.pointConfidence(f, j) = 1.0;
    }
    std::vector<std::string> names;
    for (const Camera& c : rig) names.push_back(c.name());
    detections = Detections(frames, names, keypoints.names, 30.0);
    std::mt19937 rng(seed);
    std::normal_distribution<double> noise(0.0, noise_px);
    for (int f = 0; f < frames; ++f)
      for (int c = 0; c < static_cast<int>(rig.size()); ++c)
        for (int j = 0; j < 3; ++j) {
          Eigen::Vector2d uv;
          EXPECT_TRUE(rig[c].project(Eigen::Vector3d(truth.point(f, j)), uv));
          const double du = noise_px > 0.0 ? noise(rng) : 0.0, dv = noise_px > 0.0 ? noise(rng) : 0.0;
          detections.set(f, c, j, uv.x() + du, uv.y() + dv, 0.9);
        }
  }

  double rmsError(const MarkerTrajectories& m) const {
    double ss = 0.0;
    int n = 0;
    for (int f = 0; f < m.frames; ++f)
      for (int j = 0; j < m.numMarkers(); ++j) {
        if (!m.point(f, j).allFinite()) continue;
        ss += (m.point(f, j) - truth.point(f, j)).squaredNorm();
        ++n;
      }
    return n ? std::sqrt(ss / n) : NAN;
  }
};

ReconstructionOptions withMethod(ReconstructionMethod method) {
  ReconstructionOptions options;
  options.method = method;
  return options;
}

TEST(Reconstruct, NoiseFreeDetectionsGiveTheTruth) {
  const Scene scene(0.0);
  for (const ReconstructionMethod method :
       {ReconstructionMethod::kRobust, ReconstructionMethod::kSpline, ReconstructionMethod::kExplicit}) {
    const ReconstructionResult r = reconstruct(scene.rig, scene.detections, scene.keypoints, withMethod(method));
    EXPECT_EQ(r.reported_points, 45 * 3) << methodName(method);
    // The spline's own approximation error of these paths at 0.05 s knots is < 0.1 mm; the priors pull a little more.
    EXPECT_LT(scene.rmsError(r.markers), method == ReconstructionMethod::kRobust ? 1e-9 : 1e-3) << methodName(method);
    for (int f = 0; f < 45; ++f)
      for (int j = 0; j < 3; ++j) {
        EXPECT_GT(r.markers.pointConfidence(f, j), 0.85) << methodName(method);
        EXPECT_LT(r.reprojection_error_px[static_cast<std::size_t>(f) * 3 + j], 0.5) << methodName(method);
        EXPECT_EQ(r.views[static_cast<std::size_t>(f) * 3 + j], 6);
      }
  }
}

TEST(Reconstruct, TemporalFitsReduceNoiseAgainstTriangulation) {
  const Scene scene(2.0, 7);
  const double robust =
      scene.rmsError(reconstruct(scene.rig, scene.detections, scene.keypoints, withMethod(ReconstructionMethod::kRobust)).markers);
  const ReconstructionResult spline =
      reconstruct(scene.rig, scene.detections, scene.keypoints, withMethod(ReconstructionMethod::kSpline));
  const ReconstructionResult explicit_fit =
      reconstruct(scene.rig, scene.detections, scene.keypoints, withMethod(ReconstructionMethod::kExplicit));
  EXPECT_GT(robust, 1e-3);  // 2 px of noise is a few mm at 4 m
  // The defaults follow fast feet and hands (0.05 s knots, sigma_a 20 m/s^2), so they smooth this white noise less
  // than 0.1 s knots would (0.64 of robust with 0.1 s knots, sigma_a 30 and the limb term).
  EXPECT_LT(scene.rmsError(spline.markers), 0.85 * robust);  // measured 0.78
  EXPECT_LT(scene.rmsError(explicit_fit.markers), robust);
  EXPECT_LT(spline.final.total(), spline.initial.total());
  EXPECT_GT(spline.iterations, 0);
  // The limb term (off by default) is there when asked for.
  ReconstructionOptions with_limbs = withMethod(ReconstructionMethod::kSpline);
  with_limbs.limb_sigma = 0.02;
  const ReconstructionResult limbs = reconstruct(scene.rig, scene.detections, scene.keypoints, with_limbs);
  EXPECT_GT(limbs.initial.skeleton, 0.0);  // the term is there
  EXPECT_EQ(spline.initial.skeleton, 0.0);  // and off by default
}

TEST(Reconstruct, ConfidentOutliersAndSwappedViewsAreOutvoted) {
  Scene scene(1.0, 3);
  // Two of six views put keypoint 0 on keypoint 2 (another body part, > 100 px away) for 8 frames.
  for (int f = 10; f < 18; ++f)
    for (int c : {1, 4}) scene.detections.set(f, c, 0, scene.detections.u(f, c, 2), scene.detections.v(f, c, 2), 0.95);
  const ReconstructionResult spline =
      reconstruct(scene.rig, scene.detections, scene.keypoints, withMethod(ReconstructionMethod::kSpline));
  double worst = 0.0;
  for (int f = 0; f < 45; ++f) worst = std::max(worst, (spline.markers.point(f, 0) - scene.truth.point(f, 0)).norm());
  EXPECT_LT(worst, 0.01);
}

TEST(Reconstruct, PointsWithoutTwoViewsAreNotReported) {
  Scene scene(0.5);
  // Keypoint 2 is only ever seen by camera 0; keypoint 1 by one camera over frames 0-29, then by all.
  for (int f = 0; f < 45; ++f)
    for (int c = 1; c < 6; ++c) {
      scene.detections.set(f, c, 2, NAN, NAN, 0.0);
      if (f < 30) scene.detections.set(f, c, 1, scene.detections.u(f, c, 1), scene.detections.v(f, c, 1), 0.3);
    }
  ReconstructionOptions options = withMethod(ReconstructionMethod::kSpline);
  options.support_window = 0.2;  // 6 frames
  const ReconstructionResult r = reconstruct(scene.rig, scene.detections, scene.keypoints, options);
  for (int f = 0; f < 45; ++f) {
    EXPECT_FALSE(r.markers.point(f, 2).allFinite());
    EXPECT_EQ(r.markers.pointConfidence(f, 2), 0.0);
    EXPECT_EQ(r.markers.point(f, 1).allFinite(), f >= 24) << f;
    EXPECT_TRUE(r.markers.point(f, 0).allFinite());
  }
  EXPECT_EQ(r.unsupported_points, 45 + 24);
  EXPECT_EQ(r.reported_points, 45 * 3 - 45 - 24);
}

TEST(Reconstruct, RefusesDegenerateInput) {
  const Scene scene(0.0);
  // One camera.
  Detections one(scene.detections.frames, {scene.detections.camera_names[0]}, scene.keypoints.names, 30.0);
  EXPECT_THROW(reconstruct(scene.rig, one, scene.keypoints), Error);
  // Every confidence zero.
  Detections zero = scene.detections;
  for (std::size_t i = 2; i < zero.values.size(); i += 3) zero.values[i] = 0.0;
  EXPECT_THROW(reconstruct(scene.rig, zero, scene.keypoints), Error);
  // No rate.
  Detections no_rate = scene.detections;
  no_rate.fps = 0.0;
  EXPECT_THROW(reconstruct(scene.rig, no_rate, scene.keypoints), Error);
  // A keypoint set that does not name the detections' keypoints.
  KeypointSet other = scene.keypoints;
  other.names[2] = "foot";
  EXPECT_THROW(reconstruct(scene.rig, scene.detections, other), Error);
  // A camera the rig does not have.
  Detections unknown = scene.detections;
  unknown.camera_names[3] = "nope";
  EXPECT_THROW(reconstruct(scene.rig, unknown, scene.keypoints), Error);
}

}  // namespace
