// Tests of the evaluation metrics on cases small enough to compute by hand, and of gait events on a synthetic walk.
#include <gtest/gtest.h>

#include <mmc/camera/camera.hpp>
#include <mmc/core/subject.hpp>
#include <mmc/core/types.hpp>
#include <mmc/kinematics.hpp>
#include <mmc/metrics/common.hpp>
#include <mmc/metrics/gait.hpp>
#include <mmc/metrics/geometric_consistency.hpp>
#include <mmc/metrics/limits.hpp>
#include <mmc/metrics/marker_error.hpp>
#include <mmc/metrics/model_markers.hpp>
#include <mmc/metrics/pose_noise.hpp>
#include <mmc/metrics/truth.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace {

using namespace mmc;
using namespace mmc::metrics;

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr double kDeg = kPi / 180.0;

// ---------------------------------------------------------------------------------------------------------------
// Quantiles, sigma_IQR, error summaries

TEST(MetricCommon, QuantileIsNumpyLinearAndSigmaIqrOfOneToNine) {
  // numpy.percentile([1..9], [25, 75]) = [3, 7] (h = 8 q = 2 and 6, on samples); sigma_IQR = 0.7413 * 4.
  const std::vector<double> x = {9, 1, 8, 2, 7, 3, 6, 4, 5};  // order must not matter
  EXPECT_DOUBLE_EQ(quantile(x, 0.25), 3.0);
  EXPECT_DOUBLE_EQ(quantile(x, 0.75), 7.0);
  EXPECT_DOUBLE_EQ(quantile(x, 0.5), 5.0);
  const Statistic s = sigmaIqr(x);
  EXPECT_TRUE(s.valid);
  EXPECT_EQ(s.count, 9u);
  EXPECT_NEAR(s.value, 2.9652, 1e-12);
  // Between samples: numpy.percentile([1, 2, 3, 4], [25, 50, 75]) = [1.75, 2.5, 3.25] (h = 0.75, 1.5, 2.25).
  const std::vector<double> y = {4, 3, 2, 1};
  EXPECT_DOUBLE_EQ(quantile(y, 0.25), 1.75);
  EXPECT_DOUBLE_EQ(quantile(y, 0.5), 2.5);
  EXPECT_DOUBLE_EQ(quantile(y, 0.75), 3.25);
  EXPECT_NEAR(sigmaIqr(y).value, 0.7413 * 1.5, 1e-15);
  // NaN samples are ignored: [1, NaN, 2, 3, 4] has the quartiles of [1, 2, 3, 4].
  EXPECT_DOUBLE_EQ(quantile({1, kNan, 2, 3, 4}, 0.25), 1.75);
  EXPECT_EQ(sigmaIqr({1, kNan, 2, 3, 4}).count, 4u);
  EXPECT_THROW(quantile(x, 1.5), Error);
}

TEST(MetricCommon, NoValidSampleGivesCountZeroNaNAndFlag) {
  const Statistic s = sigmaIqr({kNan, kNan});
  EXPECT_FALSE(s.valid);
  EXPECT_EQ(s.count, 0u);
  EXPECT_TRUE(std::isnan(s.value));
  EXPECT_TRUE(std::isnan(quantile({}, 0.5)));
  const ErrorSummary e = summarizeErrors({kNan});
  EXPECT_FALSE(e.valid);
  EXPECT_EQ(e.count, 0u);
  EXPECT_EQ(e.skipped, 1u);
  EXPECT_TRUE(std::isnan(e.mean) && std::isnan(e.rmse) && std::isnan(e.sigma_iqr) && std::isnan(e.median));
}

TEST(MetricCommon, ErrorSummaryByHand) {
  // Errors 1, -2, 3 (and a NaN): mean 2/3, mean |e| 2, median 1, rmse sqrt(14 / 3);
  // quartiles of [-2, 1, 3]: h = 0.5 -> -0.5, h = 1.5 -> 2, so sigma_IQR = 0.7413 * 2.5.
  const ErrorSummary e = summarizeErrors({1.0, kNan, -2.0, 3.0});
  EXPECT_TRUE(e.valid);
  EXPECT_EQ(e.count, 3u);
  EXPECT_EQ(e.skipped, 1u);
  EXPECT_NEAR(e.mean, 2.0 / 3.0, 1e-15);
  EXPECT_NEAR(e.mean_abs, 2.0, 1e-15);
  EXPECT_NEAR(e.median, 1.0, 1e-15);
  EXPECT_NEAR(e.rmse, std::sqrt(14.0 / 3.0), 1e-15);
  EXPECT_NEAR(e.sigma_iqr, 0.7413 * 2.5, 1e-15);
}

// ---------------------------------------------------------------------------------------------------------------
// Geometric consistency

// A pinhole camera at the origin looking along +z (camera = world frame), f = 1000 px, principal point (320, 240),
// k1 = 0: a point (x, y, 2) projects to (320 + 500 x, 240 + 500 y).
Camera pinhole(const std::string& name, const Eigen::Vector3d& translation = Eigen::Vector3d::Zero()) {
  return Camera(name, 640, 480, CameraModelKind::BrownConradyK1, {1000.0, 1000.0, 320.0, 240.0}, {0.0},
                Eigen::Matrix3d::Identity(), translation);
}

TEST(GeometricConsistency, HandCountedFractionsAtEachThreshold) {
  // The rig has a second camera first, so detections are matched to cameras by name, not position.
  const CameraRig rig({pinhole("other", Eigen::Vector3d(5.0, 0.0, 0.0)), pinhole("front")});
  // Model markers in reverse order of the keypoints: pairing is by name.
  const std::vector<std::string> keypoints = {"a", "b", "c", "d", "e", "f", "g", "h", "i", "extra"};
  const std::vector<std::string> markers = {"i", "h", "g", "f", "e", "d", "c", "b", "a"};
  MarkerTrajectories model(1, markers, 30.0);
  for (int m = 0; m < 9; ++m) {
    model.point(0, m) = Eigen::Vector3d(0.25 * m - 1.0, 0.125 * m - 0.5, 2.0);  // integer pixels
    model.pointConfidence(0, m) = 1.0;
  }
  model.point(0, 1) = Eigen::Vector3d(0.0, 0.0, -1.0);  // "h" is behind the camera
  Detections det(1, {"front"}, keypoints, 30.0);
  const Camera& camera = rig.camera("front");
  // keypoint: (pixel offset from its marker's projection, confidence)
  //   a: 0 px, 0.9    b: 7 px, 0.9    c: (9, 12) = 15 px, 0.9    d: 30 px, 0.9    e: 100 px, 0.9
  //   f: 3 px, 0.5 (lambda itself: counted)    g: 0 px, 0.4 (below lambda: not counted)
  //   h: marker behind the camera, 0.9 (a miss)    i: exactly 5 px, 0.9 (not < 5)    extra: no marker (left out)
  const std::vector<Eigen::Vector2d> offsets = {{0, 0}, {7, 0}, {9, 12}, {0, 30}, {100, 0},
                                               {0, 3}, {0, 0}, {0, 0},  {5, 0}};
  const std::vector<double> confidences = {0.9, 0.9, 0.9, 0.9, 0.9, 0.5, 0.4, 0.9, 0.9};
  for (int k = 0; k < 9; ++k) {
    const int m = 8 - k;
    Eigen::Vector2d uv(100.0, 100.0);
    if (k != 7) {
      ASSERT_TRUE(camera.project(Eigen::Vector3d(model.point(0, m)), uv));
    }
    det.set(0, 0, k, uv.x() + offsets[k].x(), uv.y() + offsets[k].y(), confidences[k]);
  }
  det.set(0, 0, 9, 320.0, 240.0, 0.9);
  const GeometricConsistency gc = geometricConsistency(rig, det, model);
  // Denominator: a b c d e f h i = 8. Within 5: a f = 2; 10: a b f i = 4; 20: + c = 5; 50: + d = 6.
  ASSERT_TRUE(gc.valid);
  EXPECT_EQ(gc.detections, 8u);
  EXPECT_EQ(gc.unprojectable, 1u);
  EXPECT_EQ(gc.keypoints_matched, 9u);
  EXPECT_EQ(gc.within, (std::vector<std::size_t>{2, 4, 5, 6}));
  EXPECT_DOUBLE_EQ(gc.at(5.0), 2.0 / 8.0);
  EXPECT_DOUBLE_EQ(gc.at(10.0), 4.0 / 8.0);
  EXPECT_DOUBLE_EQ(gc.at(20.0), 5.0 / 8.0);
  EXPECT_DOUBLE_EQ(gc.at(50.0), 6.0 / 8.0);
  EXPECT_THROW(gc.at(7.0), Error);

  // A NaN model marker is a miss too: "a" (marker index 8) becomes NaN, so within 5 drops to f alone.
  MarkerTrajectories nan_model = model;
  nan_model.point(0, 8) = Eigen::Vector3d::Constant(kNan);
  const GeometricConsistency nan_gc = geometricConsistency(rig, det, nan_model);
  EXPECT_EQ(nan_gc.detections, 8u);
  EXPECT_EQ(nan_gc.unprojectable, 2u);
  EXPECT_EQ(nan_gc.within[0], 1u);

  // An explicit map: only "extra" -> marker "a" (which projects to (820, 490), far from the detection (320, 240)).
  const GeometricConsistency mapped = geometricConsistency(rig, det, model, {{"extra", "a"}});
  EXPECT_EQ(mapped.detections, 1u);
  EXPECT_EQ(mapped.within[3], 0u);
  EXPECT_THROW(geometricConsistency(rig, det, model, {{"nope", "a"}}), Error);
}

TEST(GeometricConsistency, NoConfidentDetectionIsNaNWithFlag) {
  const CameraRig rig({pinhole("front")});
  MarkerTrajectories model(2, {"a"}, 30.0);
  Detections det(2, {"front"}, {"a"}, 30.0);  // all (NaN, NaN, 0)
  model.point(0, 0) = model.point(1, 0) = Eigen::Vector3d(0, 0, 2);
  const GeometricConsistency gc = geometricConsistency(rig, det, model);
  EXPECT_FALSE(gc.valid);
  EXPECT_EQ(gc.detections, 0u);
  for (double f : gc.fraction) EXPECT_TRUE(std::isnan(f));
  // Frames must agree.
  EXPECT_THROW(geometricConsistency(rig, Detections(3, {"front"}, {"a"}, 30.0), model), Error);
}

// ---------------------------------------------------------------------------------------------------------------
// Model markers from a motion and a subject (the two-link arm of the kinematics tests)

kinematics::Model<double> twoLinkArm() {
  using namespace mmc::kinematics;
  Model<double> m;
  m.addCoordinate({"shoulder", 0.0, -3.0, 3.0, false, true});
  m.addCoordinate({"elbow", 0.0, -3.0, 3.0, false, true});
  const int upper = m.addBody("upper", Joint<double>::revolute(Transform<double>(), Eigen::Vector3d::UnitZ(), 0));
  Transform<double> elbow_in_upper;
  elbow_in_upper.t = Eigen::Vector3d(0.3, 0.0, 0.0);
  auto elbow = Joint<double>::revolute(elbow_in_upper, Eigen::Vector3d::UnitZ(), 1);
  elbow.parent = upper;
  const int fore = m.addBody("fore", elbow);
  m.addMarker({"hand", fore, Eigen::Vector3d(0.25, 0.0, 0.0), MarkerKind::Anatomical, 1.0});
  m.addMarker({"elbow_marker", upper, Eigen::Vector3d(0.3, 0.0, 0.0), MarkerKind::Anatomical, 1.0});
  m.setScaleGroup("upper", {upper});
  m.setScaleGroup("fore", {fore});
  return m;
}

TEST(ModelMarkersMetric, MotionAndSubjectMatchedByName) {
  const auto model = twoLinkArm();
  Motion motion(2, {"elbow", "shoulder"}, 30.0);  // reversed order on purpose
  motion.at(0, 0) = kPi / 2;  // elbow 90 deg, shoulder 0: hand at (0.3, 0.25, 0)
  motion.at(0, 1) = 0.0;
  motion.at(1, 0) = kNan;     // a frame with a missing coordinate
  motion.at(1, 1) = 0.0;
  Subject subject({"fore"}, {"hand"});
  subject.group_scales.col(0) = Eigen::Vector3d(2.0, 1.0, 1.0);   // forearm twice as long along its x
  subject.marker_offsets.col(0) = Eigen::Vector3d(0.2, 0.0, 0.0);  // hand placed 0.2 m out, before scaling
  const MarkerTrajectories out = modelMarkerTrajectories(model, motion, &subject);
  ASSERT_EQ(out.marker_names, (std::vector<std::string>{"hand", "elbow_marker"}));
  // hand = elbow (0.3, 0, 0) + Rz(90 deg) (2 * 0.2, 0, 0) = (0.3, 0.4, 0).
  EXPECT_LT((out.point(0, 0) - Eigen::Vector3d(0.3, 0.4, 0.0)).norm(), 1e-15);
  EXPECT_LT((out.point(0, 1) - Eigen::Vector3d(0.3, 0.0, 0.0)).norm(), 1e-15);
  EXPECT_EQ(out.pointConfidence(0, 0), 1.0);
  EXPECT_TRUE(std::isnan(out.point(1, 0).x()));
  EXPECT_EQ(out.pointConfidence(1, 0), 0.0);
  // Without a subject: the unscaled model, hand at (0.3, 0.25, 0).
  EXPECT_LT((modelMarkerTrajectories(model, motion).point(0, 0) - Eigen::Vector3d(0.3, 0.25, 0.0)).norm(), 1e-15);
  EXPECT_THROW(modelMarkerTrajectories(model, Motion(1, {"wrist"}, 30.0)), Error);
}

// ---------------------------------------------------------------------------------------------------------------
// Marker error

TEST(MarkerErrorMetric, PerMarkerAndPooledMeansSkipNaNAndZeroConfidence) {
  MarkerTrajectories keypoints(3, {"p", "q", "r"}, 30.0);
  MarkerTrajectories model(3, {"q", "p"}, 30.0);  // "r" has no model marker
  const auto setKeypoint = [&](int f, int k, Eigen::Vector3d p, double c) {
    keypoints.point(f, k) = p;
    keypoints.pointConfidence(f, k) = c;
  };
  // frame 0: p 5 mm off (3, 4, 0), q 10 mm off
  setKeypoint(0, 0, {0, 0, 0}, 1.0);
  model.point(0, 1) = Eigen::Vector3d(0.003, 0.004, 0.0);
  setKeypoint(0, 1, {1, 1, 1}, 1.0);
  model.point(0, 0) = Eigen::Vector3d(1, 1, 1.01);
  // frame 1: p missing (NaN, confidence 0); q 20 mm off
  model.point(1, 1) = Eigen::Vector3d(0, 0, 0);
  setKeypoint(1, 1, {2, 2, 2}, 0.8);
  model.point(1, 0) = Eigen::Vector3d(2, 2.02, 2);
  // frame 2: p finite but its model marker NaN; q finite but confidence 0: both skipped
  setKeypoint(2, 0, {0, 0, 0}, 1.0);
  setKeypoint(2, 1, {0, 0, 0}, 0.0);
  model.point(2, 0) = Eigen::Vector3d(0, 0, 0);
  const MarkerError e = markerError(keypoints, model);
  ASSERT_EQ(e.keypoint_names, (std::vector<std::string>{"p", "q"}));
  // p: 5 mm over 1 point; q: (10 + 20) / 2 = 15 mm over 2; pooled (5 + 10 + 20) / 3 = 11.667 mm.
  EXPECT_NEAR(e.per_keypoint_mm[0].value, 5.0, 1e-9);
  EXPECT_EQ(e.per_keypoint_mm[0].count, 1u);
  EXPECT_NEAR(e.per_keypoint_mm[1].value, 15.0, 1e-9);
  EXPECT_EQ(e.per_keypoint_mm[1].count, 2u);
  EXPECT_NEAR(e.overall_mm.value, 35.0 / 3.0, 1e-9);
  EXPECT_EQ(e.overall_mm.count, 3u);
  EXPECT_EQ(e.skipped, 3u);

  // No valid point at all: NaN with count 0 and the flag down.
  const MarkerError none = markerError(MarkerTrajectories(3, {"p"}, 30.0), model);
  EXPECT_FALSE(none.overall_mm.valid);
  EXPECT_EQ(none.overall_mm.count, 0u);
  EXPECT_TRUE(std::isnan(none.overall_mm.value));
  EXPECT_FALSE(none.per_keypoint_mm[0].valid);
}

// ---------------------------------------------------------------------------------------------------------------
// Joint-limit violations

kinematics::Model<double> limitModel(double knee_lower_deg) {
  kinematics::Model<double> m;
  m.addCoordinate({"knee", 0.0, knee_lower_deg * kDeg, 120.0 * kDeg, false, true});
  m.addCoordinate({"hip", 0.0, -30.0 * kDeg, 30.0 * kDeg, false, true});
  m.addCoordinate({"locked", 0.0, -1.0, 1.0, true, true});
  m.addCoordinate({"free", 0.0, -INFINITY, INFINITY, false, true});
  return m;
}

Motion motionDeg(const std::vector<std::string>& names, const std::vector<std::vector<double>>& columns_deg) {
  Motion motion(static_cast<int>(columns_deg[0].size()), names, 30.0);
  for (int j = 0; j < motion.numCoordinates(); ++j)
    for (int f = 0; f < motion.frames; ++f) motion.at(f, j) = columns_deg[j][f] * kDeg;
  return motion;
}

TEST(LimitViolations, RangeDefinitionByHand) {
  const auto model = limitModel(0.0);
  // knee 0..120 deg (range 120: v50 beyond -60 / 180, v100 beyond -120 / 240); hip -30..30 (range 60: -60 / 60,
  // -90 / 90); "locked" and "free" (unbounded) are skipped whatever their values.
  const Motion motion = motionDeg({"knee", "hip", "locked", "free"},
                                  {{10, -10, -70, -130, 130, 190, 250, kNan},
                                   {0, 40, -70, 100, 10, -20, 35, 0},
                                   {500, 500, 500, 500, 500, 500, 500, 500},
                                   {1e4, 1e4, 1e4, 1e4, 1e4, 1e4, 1e4, 1e4}});
  const LimitViolations r = limitViolations(model, motion);
  // knee (7 finite): v0 = -10 -70 -130 130 190 250 (6), v50 = -70 -130 190 250 (4), v100 = -130 250 (2)
  // hip (8):         v0 = 40 -70 100 35 (4),            v50 = -70 100 (2),          v100 = 100 (1)
  EXPECT_EQ(r.coordinate_names, (std::vector<std::string>{"knee", "hip"}));
  EXPECT_EQ(r.skipped_coordinates, (std::vector<std::string>{"locked", "free"}));
  EXPECT_EQ(r.missing, 1u);
  EXPECT_EQ(r.v0.count, 15u);
  EXPECT_EQ(r.violations0, 10u);
  EXPECT_EQ(r.violations50, 6u);
  EXPECT_EQ(r.violations100, 3u);
  EXPECT_DOUBLE_EQ(r.v0.value, 10.0 / 15.0);
  EXPECT_DOUBLE_EQ(r.v50.value, 6.0 / 15.0);
  EXPECT_DOUBLE_EQ(r.v100.value, 3.0 / 15.0);
  EXPECT_DOUBLE_EQ(r.under.value, 4.0 / 15.0);  // knee -10 -70 -130, hip -70
  EXPECT_DOUBLE_EQ(r.over.value, 6.0 / 15.0);   // knee 130 190 250, hip 40 100 35
  EXPECT_DOUBLE_EQ(r.per_coordinate_v0[0].value, 6.0 / 7.0);
  EXPECT_DOUBLE_EQ(r.per_coordinate_v0[1].value, 4.0 / 8.0);

  // The seed's variant on the same motion: knee bounds [0, 180] and [0, 240], hip [-45, 45] and [-60, 60].
  // knee: v0 6, v50 = -10 -70 -130 190 250 (5), v100 = -10 -70 -130 250 (4)
  // hip:  v0 4, v50 = -70 100 (2),                v100 = -70 100 (2)
  // The NaN frame stays in the denominator, as do "locked" (no range) and "free" (infinite range, never
  // violated): 4 x 8 = 32 samples.
  const LimitViolations s = limitViolationsSeed(model, motion);
  EXPECT_EQ(s.v0.count, 32u);
  EXPECT_EQ(s.violations0, 10u);
  EXPECT_EQ(s.violations50, 7u);
  EXPECT_EQ(s.violations100, 6u);
  EXPECT_DOUBLE_EQ(s.v50.value, 7.0 / 32.0);
  EXPECT_DOUBLE_EQ(s.v100.value, 6.0 / 32.0);
  EXPECT_EQ(s.coordinate_names, (std::vector<std::string>{"knee", "hip", "free"}));
}

TEST(LimitViolations, SeedAndRangeV50DifferOnPositiveLowerBound) {
  // Knee 0..120 deg at -10 deg: outside the limits, within 50 % of the range (-60), yet the seed's 1.5 * 0 = 0
  // calls it a v50 (and v100) violation.
  {
    const Motion knee = motionDeg({"knee"}, {{-10.0}});
    const auto model = limitModel(0.0);
    const LimitViolations range = limitViolations(model, knee), seed = limitViolationsSeed(model, knee);
    EXPECT_EQ(range.v0.value, 1.0);
    EXPECT_EQ(range.v50.value, 0.0);
    EXPECT_EQ(seed.v50.value, 1.0);
    EXPECT_EQ(seed.v100.value, 1.0);
  }
  // Knee 10..120 deg at 12 deg: inside the limits (v0 = 0), but 12 < 1.5 * 10 = 15 makes it a seed v50.
  {
    const Motion knee = motionDeg({"knee"}, {{12.0}});
    const auto model = limitModel(10.0);
    const LimitViolations range = limitViolations(model, knee), seed = limitViolationsSeed(model, knee);
    EXPECT_EQ(range.v0.value, 0.0);
    EXPECT_EQ(range.v50.value, 0.0);
    EXPECT_EQ(seed.v0.value, 0.0);
    EXPECT_EQ(seed.v50.value, 1.0);
  }
  // Limits straddling 0 (hip -30..30 deg) at -50 deg: the range definition's v50 bound is -30 - 0.5 * 60 = -60,
  // the seed's 1.5 * -30 = -45, so only the seed counts it.
  {
    const Motion hip = motionDeg({"hip"}, {{-50.0}});
    const auto model = limitModel(0.0);
    EXPECT_EQ(limitViolations(model, hip).v50.value, 0.0);
    EXPECT_EQ(limitViolationsSeed(model, hip).v50.value, 1.0);
  }
}

TEST(LimitViolations, SeedBoundsAreOneAndAHalfAndTwiceTheLimits) {
  // Hip -30..30 deg: the seed's v50 bound is 45 deg and its v100 bound 60; the range definition's are 60 and 90.
  // At 44, 46, 59, 61 deg: seed v50 = 46 59 61 (3), v100 = 61 (1); range v50 = 61 (1), v100 none.
  const auto model = limitModel(0.0);
  const Motion hip = motionDeg({"hip"}, {{44.0, 46.0, 59.0, 61.0}});
  const LimitViolations seed = limitViolationsSeed(model, hip), range = limitViolations(model, hip);
  EXPECT_EQ(seed.violations50, 3u);
  EXPECT_EQ(seed.violations100, 1u);
  EXPECT_EQ(range.violations50, 1u);
  EXPECT_EQ(range.violations100, 0u);
  EXPECT_EQ(range.violations0, 4u);
}

TEST(LimitViolations, NoValidSampleIsNaNWithFlag) {
  const LimitViolations r = limitViolations(limitModel(0.0), motionDeg({"knee"}, {{kNan, kNan}}));
  EXPECT_FALSE(r.v0.valid);
  EXPECT_EQ(r.v0.count, 0u);
  EXPECT_TRUE(std::isnan(r.v0.value) && std::isnan(r.v50.value) && std::isnan(r.v100.value));
  EXPECT_EQ(r.missing, 2u);
}

// ---------------------------------------------------------------------------------------------------------------
// Pose noise

TEST(PoseNoise, UnwrapMatchesNumpy) {
  // numpy.unwrap([0, 3, -3, 0.5]) = [0, 3, 2 pi - 3, 0.5] (raw jumps 3, -6, 3.5: corrections 0, 2 pi, -2 pi);
  // a jump of exactly +pi stays +pi, -pi stays -pi.
  const auto u = unwrap({0.0, 3.0, -3.0, 0.5});
  EXPECT_DOUBLE_EQ(u[1], 3.0);
  EXPECT_NEAR(u[2], 2 * kPi - 3.0, 1e-15);
  EXPECT_DOUBLE_EQ(u[3], 0.5);  // 0.5 - (2 pi - 3) > -pi: the correction is undone
  EXPECT_DOUBLE_EQ(unwrap({0.0, kPi})[1], kPi);
  EXPECT_DOUBLE_EQ(unwrap({0.0, -kPi})[1], -kPi);
  // A NaN is stepped over: the sample after it is unwrapped relative to the one before.
  const auto n = unwrap({3.0, kNan, -3.0});
  EXPECT_TRUE(std::isnan(n[1]));
  EXPECT_NEAR(n[2], 2 * kPi - 3.0, 1e-15);
}

TEST(PoseNoise, MeanSquareAndSeedRmsByHand) {
  kinematics::Model<double> model;
  model.addCoordinate({"a", 0.0, -3.0, 3.0, false, true});
  model.addCoordinate({"b", 0.0, -4.0, 4.0, false, true});
  model.addCoordinate({"t", 0.0, -1.0, 1.0, false, false});
  model.addCoordinate({"l", 0.0, -1.0, 1.0, true, true});
  Motion motion(4, {"a", "b", "t", "l"}, 30.0);
  const std::vector<std::vector<double>> columns = {
      {0.0, 0.1, 0.3, 0.2},     // diffs 0.1 0.2 -0.1: squares sum 0.06
      {3.1, -3.1, -3.0, 3.0},   // unwrapped diffs 2 pi - 6.2, 0.1, 6 - 2 pi
      {0.0, 0.01, 0.02, 0.03},  // translation (m): diffs 0.01
      {0.0, 1.0, 0.0, 1.0}};    // locked: diffs +-1
  for (int j = 0; j < 4; ++j)
    for (int f = 0; f < 4; ++f) motion.at(f, j) = columns[j][f];
  const double d1 = 2 * kPi - 6.2, d3 = 6.0 - 2 * kPi;
  const double sum_a = 0.06, sum_b = d1 * d1 + 0.01 + d3 * d3, sum_t = 3e-4, sum_l = 3.0;
  // Ours: rotational unlocked a and b, J = 2, T - 1 = 3.
  const PoseNoise ours = poseNoise(motion, model);
  EXPECT_EQ(ours.coordinate_names, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(ours.value.count, 6u);
  EXPECT_NEAR(ours.value.value, (sum_a + sum_b) / 6.0, 1e-15);
  // With translations: J = 3.
  PoseNoiseOptions with_t;
  with_t.include_translations = true;
  EXPECT_NEAR(poseNoise(motion, model, with_t).value.value, (sum_a + sum_b + sum_t) / 9.0, 1e-15);
  // The seed: every column, sqrt(mean), J = 4.
  const PoseNoise seed = poseNoiseSeed(motion);
  EXPECT_EQ(seed.value.count, 12u);
  EXPECT_NEAR(seed.value.value, std::sqrt((sum_a + sum_b + sum_t + sum_l) / 12.0), 1e-15);
}

TEST(PoseNoise, NaNDifferencesAreLeftOutAndAllNaNIsFlagged) {
  kinematics::Model<double> model;
  model.addCoordinate({"a", 0.0, -3.0, 3.0, false, true});
  Motion motion(4, {"a"}, 30.0);
  motion.values = {0.0, kNan, 0.2, 0.3};  // only 0.2 -> 0.3 is a difference: noise 0.01
  const PoseNoise r = poseNoise(motion, model);
  EXPECT_EQ(r.value.count, 1u);
  EXPECT_EQ(r.skipped_differences, 2u);
  EXPECT_NEAR(r.value.value, 0.01, 1e-15);
  motion.values = {kNan, kNan, kNan, kNan};
  const PoseNoise none = poseNoise(motion, model);
  EXPECT_FALSE(none.value.valid);
  EXPECT_TRUE(std::isnan(none.value.value));
  EXPECT_FALSE(poseNoiseSeed(motion).value.valid);
}

// ---------------------------------------------------------------------------------------------------------------
// Against truth

TEST(TruthMetrics, JointAngleRmseWrapsAnglesAndReportsDegreesAndMm) {
  kinematics::Model<double> model;
  model.addCoordinate({"knee", 0.0, -3.0, 3.0, false, true});
  model.addCoordinate({"rz", 0.0, -4.0, 4.0, false, true});
  model.addCoordinate({"tx", 0.0, -9.0, 9.0, false, false});
  Motion truth(3, {"knee", "rz", "tx", "only_truth"}, 30.0);
  Motion estimate(3, {"tx", "knee", "rz"}, 30.0);
  const std::vector<double> knee_t = {0.0, 0.1, 0.2}, knee_e = {0.01, 0.12, 0.17};  // diffs 0.01 0.02 -0.03
  const std::vector<double> rz_t = {3.1, 0.0, 0.0}, rz_e = {-3.1, 0.0, 0.0};        // -6.2 wraps to 2 pi - 6.2
  const std::vector<double> tx_t = {1.0, 1.1, 1.2}, tx_e = {1.002, 1.1, kNan};      // 2 mm, 0, missing
  for (int f = 0; f < 3; ++f) {
    truth.at(f, 0) = knee_t[f];
    truth.at(f, 1) = rz_t[f];
    truth.at(f, 2) = tx_t[f];
    estimate.at(f, 0) = tx_e[f];
    estimate.at(f, 1) = knee_e[f];
    estimate.at(f, 2) = rz_e[f];
  }
  const JointAngleErrors e = jointAngleErrors(estimate, truth, model);
  ASSERT_EQ(e.coordinates.size(), 3u);
  const double knee_rmse = std::sqrt(14e-4 / 3.0);  // 0.0216 rad = 1.238 deg
  EXPECT_EQ(e.coordinates[0].name, "knee");
  EXPECT_NEAR(e.coordinates[0].rmse.value, knee_rmse, 1e-12);
  EXPECT_NEAR(e.coordinates[0].rmse_reported.value, knee_rmse * 180.0 / kPi, 1e-10);
  const double wrapped = 2 * kPi - 6.2;
  EXPECT_NEAR(e.coordinates[1].rmse.value, wrapped / std::sqrt(3.0), 1e-12);
  EXPECT_FALSE(e.coordinates[2].rotational);
  EXPECT_EQ(e.coordinates[2].rmse.count, 2u);
  EXPECT_NEAR(e.coordinates[2].rmse_reported.value, 1000.0 * std::sqrt(4e-6 / 2.0), 1e-9);  // 1.414 mm
  EXPECT_NEAR(e.rotational_rmse_deg.value, std::sqrt((14e-4 + wrapped * wrapped) / 6.0) * 180.0 / kPi, 1e-10);
  EXPECT_EQ(e.rotational_rmse_deg.count, 6u);
  EXPECT_NEAR(e.translational_rmse_mm.value, 1000.0 * std::sqrt(4e-6 / 2.0), 1e-9);
  EXPECT_THROW(jointAngleErrors(Motion(2, {"knee"}, 30.0), truth, model), Error);
}

TEST(TruthMetrics, MarkerRmseScaleAndOffsetErrorsByHand) {
  MarkerTrajectories truth(2, {"m2", "m1", "m3"}, 30.0), estimate(2, {"m1", "m2"}, 30.0);
  for (int f = 0; f < 2; ++f)
    for (int m = 0; m < 3; ++m) truth.point(f, m) = Eigen::Vector3d(m, f, 1.0);
  // m1: 5 mm off in frame 0, exact in frame 1; m2: 12 mm off in frame 0, NaN in frame 1.
  estimate.point(0, 0) = truth.point(0, 1) + Eigen::Vector3d(0.003, 0.004, 0.0);
  estimate.point(1, 0) = truth.point(1, 1);
  estimate.point(0, 1) = truth.point(0, 0) + Eigen::Vector3d(0.0, 0.0, 0.012);
  const MarkerPositionErrors r = markerPositionErrors(estimate, truth);
  ASSERT_EQ(r.marker_names, (std::vector<std::string>{"m2", "m1"}));
  EXPECT_NEAR(r.rmse_mm[0].value, 12.0, 1e-9);
  EXPECT_EQ(r.rmse_mm[0].count, 1u);
  EXPECT_NEAR(r.rmse_mm[1].value, std::sqrt(25.0 / 2.0), 1e-9);
  EXPECT_NEAR(r.overall_rmse_mm.value, std::sqrt((144.0 + 25.0) / 3.0), 1e-9);

  Subject true_subject({"pelvis", "femur_r"}, {"a", "b"});
  true_subject.group_scales.col(1) = Eigen::Vector3d(1.0, 1.1, 0.9);
  true_subject.marker_offsets.col(0) = Eigen::Vector3d(0.1, 0.0, 0.0);
  true_subject.marker_offsets.col(1) = Eigen::Vector3d(0.0, 0.2, 0.0);
  Subject fitted({"femur_r", "pelvis", "extra"}, {"b", "a"});
  fitted.group_scales.col(0) = Eigen::Vector3d(1.05, 1.1, 0.9 * 0.98);  // +5 %, 0, -2 %
  fitted.marker_offsets.col(0) = Eigen::Vector3d(0.0, 0.2, 0.003);      // 3 mm
  fitted.marker_offsets.col(1) = Eigen::Vector3d(0.103, 0.004, 0.0);    // 5 mm
  const SubjectErrors s = subjectErrors(fitted, true_subject);
  ASSERT_EQ(s.scale_group_names, (std::vector<std::string>{"pelvis", "femur_r"}));
  EXPECT_LT(s.scale_relative_error[0].norm(), 1e-15);
  EXPECT_NEAR(s.scale_relative_error[1].x(), 0.05, 1e-12);
  EXPECT_NEAR(s.scale_relative_error[1].z(), -0.02, 1e-12);
  EXPECT_NEAR(s.scale_mean_abs_relative_error.value, 0.07 / 6.0, 1e-12);
  EXPECT_NEAR(s.offset_error_mm[0], 5.0, 1e-9);
  EXPECT_NEAR(s.offset_error_mm[1], 3.0, 1e-9);
  EXPECT_NEAR(s.offset_mean_error_mm.value, 4.0, 1e-9);
}

// ---------------------------------------------------------------------------------------------------------------
// Gait

// A synthetic walk at constant speed (pelvis at 1.2 t m along `heading`, rad from +x): footfall i (i = 0, 1, ...)
// alternates right, left, right...; heel strike at t_i = 0.3 + 0.5 i s, toe off 0.6 s later (60 % stance, 1 s
// cycle); the heel stands still in stance at 1.2 t_i + 0.3 m along the walk (0.3 m ahead of the pelvis; step length
// 0.6 m, stride 1.2 m) and +-0.06 m to the side (step width 0.12 m). In swing the foot moves in a straight line at
// 3 m/s, faster than the pelvis, so the heel's position relative to the pelvis peaks exactly at heel strike and the
// toe's (0.2 m ahead of the heel: -0.22 m behind the pelvis at toe off) bottoms out exactly at toe off.
struct SyntheticWalk {
  double heading;
  double fps;
  double speed = 1.2, step = 0.6, width = 0.12, foot = 0.2;
  Eigen::Vector2d origin{1.0, -2.0};

  Eigen::Vector2d d() const { return {std::cos(heading), std::sin(heading)}; }
  Eigen::Vector2d n() const { return {-std::sin(heading), std::cos(heading)}; }
  static double hs(int i) { return 0.3 + 0.5 * i; }
  static Side side(int i) { return (i % 2 == 0) ? Side::Right : Side::Left; }
  Eigen::Vector2d heelOf(int i) const {
    const double along = speed * hs(i) + step / 2.0;
    const double lateral = side(i) == Side::Left ? width / 2 : -width / 2;
    return origin + along * d() + lateral * n();
  }
  Eigen::Vector3d pelvis(double t) const {
    const Eigen::Vector2d p = origin + speed * t * d();
    return {p.x(), p.y(), 0.95};
  }
  // The heel of the foot whose footfalls are i = first, first + 2, ... at time t.
  Eigen::Vector3d heel(int first, double t) const {
    int i = first - 4;
    while (hs(i + 2) <= t) i += 2;  // footfall i is the last heel strike of this foot at or before t
    const double to = hs(i) + 0.6;
    if (t <= to) return {heelOf(i).x(), heelOf(i).y(), 0.0};
    const double s = (t - to) / (hs(i + 2) - to);  // swing, 0..1
    const Eigen::Vector2d p = (1 - s) * heelOf(i) + s * heelOf(i + 2);
    return {p.x(), p.y(), 0.08 * std::sin(kPi * s)};
  }
  MarkerTrajectories markers(double duration) const {
    const int frames = static_cast<int>(std::lround(duration * fps));
    MarkerTrajectories m(frames, {"lhee", "rhee", "ltoe", "rtoe", "lpsis", "rpsis"}, fps);
    const Eigen::Vector3d toe_offset(foot * d().x(), foot * d().y(), 0.0);
    for (int f = 0; f < frames; ++f) {
      const double t = f / fps;
      m.point(f, 0) = heel(1, t);
      m.point(f, 1) = heel(0, t);
      m.point(f, 2) = heel(1, t) + toe_offset;
      m.point(f, 3) = heel(0, t) + toe_offset;
      const Eigen::Vector3d half_width(0.08 * n().x(), 0.08 * n().y(), 0.0);
      m.point(f, 4) = pelvis(t) + half_width;
      m.point(f, 5) = pelvis(t) - half_width;
      for (int k = 0; k < 6; ++k) m.pointConfidence(f, k) = 1.0;
    }
    return m;
  }
  // The walkway's record of footfalls 0..count-1.
  std::vector<Footfall> walkway(int count) const {
    std::vector<Footfall> out;
    for (int i = 0; i < count; ++i) {
      Footfall f;
      f.side = side(i);
      f.heel_strike_time = hs(i);
      f.toe_off_time = hs(i) + 0.6;
      f.heel = heelOf(i);
      out.push_back(f);
    }
    return out;
  }
};

class GaitWalk : public ::testing::TestWithParam<std::pair<double, double>> {};

TEST_P(GaitWalk, ZeniEventsFootfallsAndSpatialParameters) {
  const SyntheticWalk walk{GetParam().first, GetParam().second};
  const MarkerTrajectories markers = walk.markers(6.0);
  const GaitEvents events = detectGaitEvents(markers, GaitMarkerNames::movi87());
  const std::vector<Footfall> footfalls = footfallsFromEvents(markers, GaitMarkerNames::movi87(), events);
  // Heel strikes 0.3, 0.8, ..., 5.8 s; the last (5.8 s, left) has its toe off at 6.4 s, after the trial: 11 footfalls.
  ASSERT_EQ(footfalls.size(), 11u);
  const double half_frame = 0.5 / walk.fps;
  for (int i = 0; i < 11; ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(footfalls[i].side, SyntheticWalk::side(i));
    EXPECT_NEAR(footfalls[i].heel_strike_time, SyntheticWalk::hs(i), half_frame);
    EXPECT_NEAR(footfalls[i].toe_off_time, SyntheticWalk::hs(i) + 0.6, half_frame);
    EXPECT_LT((footfalls[i].heel - walk.heelOf(i)).norm(), 1e-9);  // the heel is still in stance
    EXPECT_LT((footfalls[i].direction - walk.d()).norm(), 1e-9);
  }
  EXPECT_EQ(events.left.heel_strikes.size(), 6u);   // 0.8 ... 5.8
  EXPECT_EQ(events.right.heel_strikes.size(), 6u);  // 0.3 ... 5.3
  const SpatialParameters p = spatialParameters(footfalls);
  EXPECT_TRUE(std::isnan(p.step_length[0]) && std::isnan(p.stride_length[1]) && std::isnan(p.step_width[0]));
  EXPECT_TRUE(std::isnan(p.step_width[10]));  // no contralateral footfall after the last
  for (int i = 1; i < 11; ++i) EXPECT_NEAR(p.step_length[i], 0.6, 1e-9) << i;
  for (int i = 2; i < 11; ++i) EXPECT_NEAR(p.stride_length[i], 1.2, 1e-9) << i;
  for (int i = 1; i < 10; ++i) EXPECT_NEAR(p.step_width[i], 0.12, 1e-9) << i;

  // Against the walkway's record of all 12 footfalls (directions from its heels).
  std::vector<Footfall> walkway = walk.walkway(12);
  setDirectionsFromHeels(walkway);
  EXPECT_LT((walkway[0].direction - walk.d()).norm(), 1e-12);
  const WalkwayComparison c = compareWithWalkway(footfalls, walkway);
  EXPECT_EQ(c.matches.size(), 11u);
  EXPECT_EQ(c.unmatched_measured, 0u);
  EXPECT_EQ(c.unmatched_reference, 1u);
  EXPECT_EQ(c.step_length_m.count, 10u);   // footfall 0 has none
  EXPECT_EQ(c.stride_length_m.count, 9u);  // nor has 1
  EXPECT_EQ(c.step_width_m.count, 9u);     // the measured 10 has none (the walkway's has)
  EXPECT_LT(c.step_length_m.mean_abs, 1e-9);
  EXPECT_LT(c.stride_length_m.mean_abs, 1e-9);
  EXPECT_LT(c.step_width_m.mean_abs, 1e-9);
  EXPECT_LT(c.heel_position_m.mean_abs, 1e-9);
  EXPECT_LT(c.heel_strike_s.mean_abs, half_frame);
  EXPECT_LT(c.step_length_m.sigma_iqr, 1e-9);
}

// Heading 45 deg (the room's diagonal) and 225 deg (walking back), at 30 and 100 fps.
INSTANTIATE_TEST_SUITE_P(HeadingsAndRates, GaitWalk,
                         ::testing::Values(std::make_pair(kPi / 4, 30.0), std::make_pair(kPi / 4, 100.0),
                                           std::make_pair(5 * kPi / 4, 30.0), std::make_pair(1.9, 60.0)));

TEST(GaitWalkway, KnownErrorsAndSigmaIqr) {
  // Five footfalls R L R L R along +x, heels at x = 0, 0.6, 1.2, 1.8, 2.4, y = -0.05 (right) / +0.05 (left).
  // The walkway saw footfall 2 10 mm further (x = 1.21) and footfall 3 12 mm further left (y = 0.062).
  std::vector<Footfall> measured, reference;
  const std::vector<double> dt = {0.01, -0.02, 0.0, 0.03, 0.02};
  for (int i = 0; i < 5; ++i) {
    Footfall f;
    f.side = i % 2 == 0 ? Side::Right : Side::Left;
    f.heel_strike_time = 0.5 * i;
    f.toe_off_time = 0.5 * i + 0.6;
    f.heel = Eigen::Vector2d(0.6 * i, i % 2 == 0 ? -0.05 : 0.05);
    f.direction = Eigen::Vector2d::UnitX();
    reference.push_back(f);
    f.heel_strike_time += dt[i];
    measured.push_back(f);
  }
  reference[2].heel.x() = 1.21;
  reference[3].heel.y() = 0.062;
  Footfall stray = measured.back();  // a left footfall the walkway did not record
  stray.side = Side::Left;
  stray.heel_strike_time = 10.0;
  measured.push_back(stray);
  const WalkwayComparison c = compareWithWalkway(measured, reference);
  ASSERT_EQ(c.matches.size(), 5u);
  EXPECT_EQ(c.unmatched_measured, 1u);
  EXPECT_EQ(c.unmatched_reference, 0u);
  // Reference steps: 0.6, 0.61, 0.59, 0.6 (footfalls 1..4); measured all 0.6: errors 0, -0.01, +0.01, 0.
  // Sorted [-0.01, 0, 0, 0.01]: Q1 = -0.0025, Q3 = 0.0025 (numpy linear), sigma_IQR = 0.7413 * 0.005.
  EXPECT_TRUE(std::isnan(c.step_length_error_m[0]));
  EXPECT_NEAR(c.step_length_error_m[2], -0.01, 1e-12);
  EXPECT_NEAR(c.step_length_error_m[3], 0.01, 1e-12);
  EXPECT_EQ(c.step_length_m.count, 4u);
  EXPECT_NEAR(c.step_length_m.mean_abs, 0.005, 1e-12);
  EXPECT_NEAR(c.step_length_m.rmse, std::sqrt(2e-4 / 4.0), 1e-12);
  EXPECT_NEAR(c.step_length_m.sigma_iqr, 0.7413 * 0.005, 1e-12);
  // Reference strides: 1.21 (2), 1.2 (3), 1.19 (4); errors -0.01, 0, +0.01.
  EXPECT_NEAR(c.stride_length_error_m[2], -0.01, 1e-12);
  EXPECT_NEAR(c.stride_length_error_m[3], 0.0, 1e-12);
  EXPECT_NEAR(c.stride_length_error_m[4], 0.01, 1e-12);
  // Widths (distance of heel i to the line through heels i-1 and i+1), measured all 0.1 m. Reference:
  //   1: heel (0.6, 0.05) to the line (0, -0.05)-(1.21, -0.05): 0.1
  //   2: heel (1.21, -0.05) to (0.6, 0.05)-(1.8, 0.062): |1.2 * -0.1 - 0.012 * 0.61| / |(1.2, 0.012)|
  //   3: heel (1.8, 0.062) to (1.21, -0.05)-(2.4, -0.05): 0.112
  const double width2 = std::abs(1.2 * -0.1 - 0.012 * 0.61) / std::hypot(1.2, 0.012);
  EXPECT_NEAR(c.step_width_error_m[1], 0.0, 1e-12);
  EXPECT_NEAR(c.step_width_error_m[2], 0.1 - width2, 1e-12);
  EXPECT_NEAR(c.step_width_error_m[3], -0.012, 1e-12);
  EXPECT_TRUE(std::isnan(c.step_width_error_m[4]));
  // Heel strike errors 0.01 -0.02 0 0.03 0.02: mean 0.008.
  EXPECT_NEAR(c.heel_strike_s.mean, 0.008, 1e-12);
  EXPECT_NEAR(c.toe_off_s.mean, 0.0, 1e-12);  // toe offs were not shifted
  // Beyond the tolerance nothing matches.
  EXPECT_EQ(compareWithWalkway(measured, reference, 0.005).matches.size(), 1u);  // only footfall 2 (dt = 0)
}

TEST(GaitWalkway, SpatialParametersUndefinedAcrossAMissedFootfall) {
  // R L R _ R L along +x (the left footfall at x = 1.8 was missed): heels at x = 0, 0.6, 1.2, 2.4, 3.0.
  // Footfall 3 (R at 2.4) follows a right footfall: no step length, no stride, and footfall 2 has no width (its
  // next footfall is of the same foot); footfall 4 (L at 3.0) has a step (0.6) but no stride (i-2 is a right foot).
  std::vector<Footfall> f;
  const std::vector<double> x = {0.0, 0.6, 1.2, 2.4, 3.0};
  const std::vector<Side> sides = {Side::Right, Side::Left, Side::Right, Side::Right, Side::Left};
  for (int i = 0; i < 5; ++i) {
    Footfall footfall;
    footfall.side = sides[i];
    footfall.heel_strike_time = 0.5 * i;
    footfall.heel = Eigen::Vector2d(x[i], sides[i] == Side::Left ? 0.05 : -0.05);
    footfall.direction = Eigen::Vector2d::UnitX();
    f.push_back(footfall);
  }
  const SpatialParameters p = spatialParameters(f);
  EXPECT_NEAR(p.step_length[2], 0.6, 1e-12);
  EXPECT_NEAR(p.stride_length[2], 1.2, 1e-12);
  EXPECT_NEAR(p.step_width[1], 0.1, 1e-12);
  EXPECT_TRUE(std::isnan(p.step_width[2]));
  EXPECT_TRUE(std::isnan(p.step_length[3]));
  EXPECT_TRUE(std::isnan(p.stride_length[3]));
  EXPECT_NEAR(p.step_length[4], 0.6, 1e-12);
  EXPECT_TRUE(std::isnan(p.stride_length[4]));
  // Unsorted footfalls are an error, not a silent mismatch.
  std::swap(f[1], f[2]);
  EXPECT_THROW(spatialParameters(f), Error);
}

TEST(GaitWalkway, SubframeHeelStrikeOfASmoothPeak) {
  // Pelvis along +x at 1 m/s; each heel 0.3 cos(2 pi (t - t_hs)) m ahead of it, peaking 0.4 frame after a frame
  // (t_hs = 0.5 + 0.4 / 30 s, + 1 s per cycle; the left foot half a cycle later). The nearest frame is 13 ms off;
  // the parabola through the peak and its neighbours finds it within a few hundredths of a frame.
  const double fps = 30.0, t_hs = 0.5 + 0.4 / fps;
  MarkerTrajectories m(90, {"lhee", "rhee", "ltoe", "rtoe", "lpsis", "rpsis"}, fps);
  for (int f = 0; f < 90; ++f) {
    const double t = f / fps;
    const double right = t + 0.3 * std::cos(2 * kPi * (t - t_hs));
    const double left = t + 0.3 * std::cos(2 * kPi * (t - t_hs - 0.5));
    m.point(f, 0) = Eigen::Vector3d(left, 0.05, 0.0);
    m.point(f, 1) = Eigen::Vector3d(right, -0.05, 0.0);
    m.point(f, 2) = Eigen::Vector3d(left + 0.2, 0.05, 0.0);
    m.point(f, 3) = Eigen::Vector3d(right + 0.2, -0.05, 0.0);
    m.point(f, 4) = Eigen::Vector3d(t, 0.1, 0.9);
    m.point(f, 5) = Eigen::Vector3d(t, -0.1, 0.9);
  }
  const GaitEvents events = detectGaitEvents(m, GaitMarkerNames::movi87());
  ASSERT_EQ(events.right.heel_strikes.size(), 3u);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(events.right.heel_strikes[k], t_hs + k, 0.05 / fps) << k;
  GaitEventOptions frame_times;
  frame_times.subframe = false;
  EXPECT_NEAR(detectGaitEvents(m, GaitMarkerNames::movi87(), frame_times).right.heel_strikes[0], 0.5, 1e-12);
}

TEST(GaitWalkway, NoDataIsFlaggedNotNumbers) {
  MarkerTrajectories empty(90, {"lhee", "rhee", "ltoe", "rtoe", "lpsis", "rpsis"}, 30.0);  // all NaN
  const std::vector<Footfall> none = detectFootfalls(empty, GaitMarkerNames::movi87());
  EXPECT_TRUE(none.empty());
  const WalkwayComparison c = compareWithWalkway(none, SyntheticWalk{0.0, 30.0}.walkway(4));
  EXPECT_TRUE(c.matches.empty());
  EXPECT_EQ(c.unmatched_reference, 4u);
  EXPECT_FALSE(c.step_length_m.valid);
  EXPECT_EQ(c.step_length_m.count, 0u);
  EXPECT_TRUE(std::isnan(c.step_length_m.sigma_iqr));
  // Standing still: no walking direction, hence no events.
  const std::vector<Eigen::Vector3d> standing(60, Eigen::Vector3d(1.0, 2.0, 0.9));
  for (const auto& d : walkingDirections(standing, 30.0, 0.5, 0.1)) EXPECT_TRUE(std::isnan(d.x()));
  EXPECT_THROW(detectFootfalls(empty, GaitMarkerNames::halpe26()), Error);  // no such markers
}

TEST(GaitWalkway, SeedProcedureTakesTheHeelOverTheWalkwayStance) {
  const SyntheticWalk walk{kPi / 4, 30.0};
  const MarkerTrajectories markers = walk.markers(6.0);
  const std::vector<Footfall> at = footfallsAtTimes(markers, GaitMarkerNames::movi87(), walk.walkway(12));
  ASSERT_EQ(at.size(), 12u);
  for (int i = 0; i < 11; ++i) EXPECT_LT((at[i].heel - walk.heelOf(i)).norm(), 1e-9) << i;
  // Footfall 11's stance (5.8..6.4 s) runs past the trial's end, but its first frames are in it.
  EXPECT_LT((at[11].heel - walk.heelOf(11)).norm(), 1e-9);
}

TEST(GaitCycles, NormalisedTo101SamplesWithMeanAndSd) {
  // signal(t) = (1 + 0.1 j) sin(2 pi (t - 0.3)) in cycle j = 0, 1, 2 (heel strikes 0.3, 1.3, 2.3, 3.3 s, on frames
  // at 100 fps): sample k of cycle j is (1 + 0.1 j) sin(2 pi k / 100), so the mean is 1.1 sin and the sample
  // standard deviation of {1, 1.1, 1.2} times sin, 0.1 |sin|.
  const double fps = 100.0;
  std::vector<double> signal(400);
  for (int f = 0; f < 400; ++f) {
    const double t = f / fps;
    const int j = std::clamp(static_cast<int>(std::floor(t - 0.3)), 0, 2);
    signal[f] = (1.0 + 0.1 * j) * std::sin(2 * kPi * (t - 0.3));
  }
  const GaitCycles g = gaitCycles(signal, fps, {0.3, 1.3, 2.3, 3.3});
  ASSERT_TRUE(g.valid && g.sd_valid);
  EXPECT_EQ(g.count, 3u);
  EXPECT_EQ(g.cycles.cols(), 101);
  for (int k = 0; k <= 100; ++k) {
    EXPECT_NEAR(g.mean[k], 1.1 * std::sin(2 * kPi * k / 100.0), 1e-9) << k;
    EXPECT_NEAR(g.sd[k], 0.1 * std::abs(std::sin(2 * kPi * k / 100.0)), 1e-9) << k;
  }
  // Heel strikes between frames: a linear signal 2 t is interpolated exactly; one cycle has no sd.
  std::vector<double> ramp(200);
  for (int f = 0; f < 200; ++f) ramp[f] = 2.0 * f / fps;
  const GaitCycles one = gaitCycles(ramp, fps, {0.305, 1.317});
  ASSERT_EQ(one.count, 1u);
  EXPECT_FALSE(one.sd_valid);
  EXPECT_TRUE(std::isnan(one.sd[50]));
  EXPECT_NEAR(one.mean[50], 2.0 * (0.305 + 0.5 * 1.012), 1e-12);
  EXPECT_NEAR(one.mean[100], 2.0 * 1.317, 1e-12);
  // A NaN inside a cycle, a cycle past the signal's end and a too-long cycle are skipped and counted.
  ramp[100] = kNan;
  GaitCycleOptions options;
  options.max_cycle_s = 1.5;
  const GaitCycles skipped = gaitCycles(ramp, fps, {0.5, 1.2, 1.6, 3.5, 5.0}, options);
  EXPECT_EQ(skipped.count, 1u);    // 1.2..1.6
  EXPECT_EQ(skipped.skipped, 3u);  // 0.5..1.2 (NaN at 1.0 s), 1.6..3.5 (too long), 3.5..5.0 (past the end)
  const GaitCycles empty = gaitCycles(ramp, fps, {0.5});
  EXPECT_FALSE(empty.valid);
  EXPECT_TRUE(std::isnan(empty.mean[0]));
}

}  // namespace
