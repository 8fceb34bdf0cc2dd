// Triangulation: weighted DLT, robust pairwise triangulation, the reprojection gate, refinement, subject selection
// and TTA confidence, on synthetic rigs with known truth and on real data (caliscope ChArUco corners, the Pose2Sim
// demo).
#include <gtest/gtest.h>

#include <mmc/camera/camera.hpp>
#include <mmc/core/types.hpp>
#include <mmc/io/calibration_toml.hpp>
#include <mmc/io/model_files.hpp>
#include <mmc/io/openpose_json.hpp>
#include <mmc/io/trc.hpp>
#include <mmc/costs/reprojection.hpp>
#include <mmc/triangulation/dlt.hpp>
#include <mmc/triangulation/refine.hpp>
#include <mmc/triangulation/robust.hpp>
#include <mmc/triangulation/subject_selection.hpp>
#include <mmc/triangulation/tta_confidence.hpp>

#include <ceres/ceres.h>

#include "../rig_util.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

namespace {

using mmc::Camera;
using mmc::CameraIntrinsics;
using mmc::CameraModelKind;
using mmc::CameraRig;
using namespace mmc::triangulation;
using mmc::test::distortionFor;
using mmc::test::lookAt;
using mmc::test::ringRig;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const std::string kData = std::string(MMC_SOURCE_DIR) + "/../shared/data/";

/// Random points in a 1.6 x 1.6 x 1.8 m box around the ring's centre.
std::vector<Eigen::Vector3d> randomPoints(int count, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> xy(-0.8, 0.8), z(0.1, 1.9);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < count; ++i) points.emplace_back(xy(rng), xy(rng), z(rng));
  return points;
}

/// Raw (distorted) pixels of `point` in every rig camera, with confidence `confidence`.
std::vector<Eigen::Vector3d> observe(const CameraRig& rig, const Eigen::Vector3d& point, double confidence = 1.0) {
  std::vector<Eigen::Vector3d> observations;
  for (const Camera& camera : rig) {
    Eigen::Vector2d uv;
    EXPECT_TRUE(camera.project(point, uv));
    observations.emplace_back(uv.x(), uv.y(), confidence);
  }
  return observations;
}

std::vector<ViewObservation> undistortAll(const CameraRig& rig, const std::vector<Eigen::Vector3d>& raw) {
  std::vector<ViewObservation> observations;
  for (std::size_t i = 0; i < rig.size(); ++i) {
    observations.push_back(undistortObservation(rig[i], raw[i].x(), raw[i].y(), raw[i].z()));
  }
  return observations;
}

/// The DLT by SVD of the stacked, weighted rows (the textbook form), as a reference.
Eigen::Vector3d dltBySvd(const std::vector<ProjectionMatrix>& projections, const std::vector<ViewObservation>& obs) {
  Eigen::MatrixXd A(2 * projections.size(), 4);
  for (std::size_t i = 0; i < projections.size(); ++i) {
    const ProjectionMatrix& P = projections[i];
    A.row(2 * i) = obs[i].weight * (obs[i].u * P.row(2) - P.row(0));
    A.row(2 * i + 1) = obs[i].weight * (obs[i].v * P.row(2) - P.row(1));
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  const Eigen::Vector4d x = svd.matrixV().col(3);
  return x.head<3>() / x(3);
}

double median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

double percentile(std::vector<double> values, double q) {
  std::sort(values.begin(), values.end());
  return values[static_cast<std::size_t>(q * (values.size() - 1))];
}

const CameraModelKind kAllModels[] = {CameraModelKind::BrownConrady, CameraModelKind::BrownConradyK1,
                                      CameraModelKind::Fisheye};

// --- DLT ------------------------------------------------------------------------------------------------------------

TEST(DltTriangulation, RecoversNoiseFreePointsExactlyForEveryCameraModel) {
  for (CameraModelKind kind : kAllModels) {
    const CameraRig rig = ringRig(6, kind);
    const std::vector<ProjectionMatrix> projections = projectionMatrices(rig);
    double worst = 0.0;
    for (const Eigen::Vector3d& truth : randomPoints(200, 1)) {
      const std::vector<ViewObservation> observations = undistortAll(rig, observe(rig, truth, 0.9));
      for (DltSolver solver : {DltSolver::kInverseIteration, DltSolver::kEigenSolver}) {
        DltOptions options;
        options.solver = solver;
        const TriangulatedPoint point = triangulateDlt(projections, observations, options);
        ASSERT_TRUE(point.ok()) << mmc::cameraModelName(kind);
        EXPECT_EQ(point.num_views, 6);
        worst = std::max(worst, (point.point_in_world - truth).norm());
      }
    }
    EXPECT_LT(worst, 1e-9) << mmc::cameraModelName(kind);
    RecordProperty(std::string("worst_error_m_") + mmc::cameraModelName(kind), std::to_string(worst));
  }
}

TEST(DltTriangulation, RawPixelOverloadUndistortsWithTheCameraModel) {
  const CameraRig rig = ringRig(4, CameraModelKind::BrownConrady);
  const Eigen::Vector3d truth(0.3, -0.2, 1.4);
  const TriangulatedPoint point = triangulateDlt(rig, observe(rig, truth));
  ASSERT_TRUE(point.ok());
  EXPECT_LT((point.point_in_world - truth).norm(), 1e-9);
  // Without undistortion the same pixels give a visibly wrong point: the distortion is not negligible here.
  std::vector<ViewObservation> raw_as_undistorted;
  for (const Eigen::Vector3d& o : observe(rig, truth)) raw_as_undistorted.push_back({o.x(), o.y(), o.z()});
  const TriangulatedPoint wrong = triangulateDlt(projectionMatrices(rig), raw_as_undistorted);
  EXPECT_GT((wrong.point_in_world - truth).norm(), 1e-3);
}

TEST(DltTriangulation, AgreesWithTheSvdOfTheStackedRowsOnNoisyData) {
  const CameraRig rig = ringRig(8, CameraModelKind::BrownConrady);
  const std::vector<ProjectionMatrix> projections = projectionMatrices(rig);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 3.0);
  std::uniform_real_distribution<double> confidence(0.3, 1.0);
  double worst_inverse = 0.0, worst_eigen = 0.0;
  for (const Eigen::Vector3d& truth : randomPoints(300, 2)) {
    std::vector<Eigen::Vector3d> raw = observe(rig, truth);
    for (Eigen::Vector3d& o : raw) o += Eigen::Vector3d(noise(rng), noise(rng), 0.0), o.z() = confidence(rng);
    const std::vector<ViewObservation> observations = undistortAll(rig, raw);
    const Eigen::Vector3d reference = dltBySvd(projections, observations);
    DltOptions options;
    const TriangulatedPoint inverse = triangulateDlt(projections, observations, options);
    options.solver = DltSolver::kEigenSolver;
    const TriangulatedPoint eigen = triangulateDlt(projections, observations, options);
    ASSERT_TRUE(inverse.ok() && eigen.ok());
    worst_inverse = std::max(worst_inverse, (inverse.point_in_world - reference).norm());
    worst_eigen = std::max(worst_eigen, (eigen.point_in_world - reference).norm());
  }
  EXPECT_LT(worst_inverse, 1e-9);
  EXPECT_LT(worst_eigen, 1e-9);
}

TEST(DltTriangulation, OneViewGivesNaNWithStatus) {
  const CameraRig rig = ringRig(4);
  std::vector<Eigen::Vector3d> raw = observe(rig, Eigen::Vector3d(0.1, 0.2, 1.0));
  raw[1].z() = 0.0;                // confidence 0
  raw[2] = {kNaN, kNaN, 0.0};      // missing
  raw[3].x() = kNaN;               // NaN pixel with a confidence
  const TriangulatedPoint point = triangulateDlt(rig, raw);
  EXPECT_EQ(point.status, TriangulationStatus::kTooFewViews);
  EXPECT_STREQ(statusName(point.status), "too few views");
  EXPECT_TRUE(point.point_in_world.array().isNaN().all());
  EXPECT_EQ(point.confidence, 0.0);
  EXPECT_EQ(point.num_views, 1);
  const TriangulatedPoint none = triangulateDlt(rig, std::vector<Eigen::Vector3d>(4, Eigen::Vector3d(kNaN, kNaN, 0)));
  EXPECT_EQ(none.status, TriangulationStatus::kTooFewViews);
  EXPECT_EQ(none.num_views, 0);
}

TEST(DltTriangulation, SkipsViewsBelowTheThresholdAndReportsSumW2OverSumW) {
  const CameraRig rig = ringRig(4);
  const Eigen::Vector3d truth(-0.2, 0.1, 0.8);
  std::vector<Eigen::Vector3d> raw = observe(rig, truth);
  const double weights[] = {0.9, 0.6, 0.25, 0.4};
  for (int i = 0; i < 4; ++i) raw[i].z() = weights[i];
  raw[2].x() += 300.0;  // a wrong detection with a low confidence
  DltOptions options;
  options.min_weight = 0.3;
  const TriangulatedPoint point = triangulateDlt(rig, raw, options);
  ASSERT_TRUE(point.ok());
  EXPECT_EQ(point.num_views, 3);
  EXPECT_LT((point.point_in_world - truth).norm(), 1e-9);
  EXPECT_NEAR(point.confidence, (0.81 + 0.36 + 0.16) / (0.9 + 0.6 + 0.4), 1e-15);
  options.min_weight = 0.95;
  EXPECT_EQ(triangulateDlt(rig, raw, options).status, TriangulationStatus::kTooFewViews);
}

TEST(DltTriangulation, ParallelRaysAreDegenerate) {
  // Two cameras with the same centre see a point along the same ray: no finite point is fixed.
  CameraRig rig;
  const Eigen::Vector3d center(4.0, 0.0, 1.0);
  rig.add(lookAt("a", CameraModelKind::BrownConradyK1, 0, center, Eigen::Vector3d(0, 0, 1), 1000.0));
  rig.add(lookAt("b", CameraModelKind::BrownConradyK1, 1, center, Eigen::Vector3d(0, 0.3, 1.1), 1200.0));
  const TriangulatedPoint point = triangulateDlt(rig, observe(rig, Eigen::Vector3d(0.1, 0.1, 1.0)));
  EXPECT_NE(point.status, TriangulationStatus::kOk);
  EXPECT_TRUE(point.point_in_world.array().isNaN().all());
  EXPECT_EQ(point.confidence, 0.0);
}

// --- geometric median -------------------------------------------------------------------------------------------------

double sumOfDistances(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& y) {
  double sum = 0.0;
  for (const Eigen::Vector3d& p : points) sum += (p - y).norm();
  return sum;
}

TEST(RobustGeometricMedian, SymmetricSetsAndPointsThatCoincideWithTheEstimate) {
  // The corners of a square: the centre.
  const std::vector<Eigen::Vector3d> square = {{1, 1, 0}, {-1, 1, 0}, {-1, -1, 0}, {1, -1, 0}};
  EXPECT_LT((geometricMedian(square).point - Eigen::Vector3d::Zero()).norm(), 1e-12);
  // Collinear points: the median is the middle data point, which plain Weiszfeld only approaches.
  const std::vector<Eigen::Vector3d> line = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}, {10, 0, 0}};
  const GeometricMedian on_line = geometricMedian(line);
  EXPECT_TRUE(on_line.converged);
  EXPECT_LT((on_line.point - Eigen::Vector3d(2, 0, 0)).norm(), 1e-5);
  // The start (the mean) is a data point and is the median: stop there at once.
  const std::vector<Eigen::Vector3d> star = {{0, 0, 0}, {1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}};
  const GeometricMedian at_start = geometricMedian(star);
  EXPECT_TRUE(at_start.converged);
  EXPECT_EQ(at_start.iterations, 1);
  EXPECT_EQ(at_start.point, Eigen::Vector3d::Zero());
  // The start is a data point but not the median: it must move off it (Vardi-Zhang), towards the cluster at x = 1.
  const std::vector<Eigen::Vector3d> pulled = {{0, 0, 0},   {1, 0.1, 0},  {1, -0.1, 0},
                                               {1, 0, 0.1}, {1, 0, -0.1}, {-4, 0, 0}};
  const GeometricMedian moved = geometricMedian(pulled, 1000, 1e-12);
  EXPECT_TRUE(moved.converged);
  EXPECT_GT(moved.point.x(), 0.5);
  EXPECT_LT(sumOfDistances(pulled, moved.point), sumOfDistances(pulled, Eigen::Vector3d::Zero()) - 0.1);
  for (const Eigen::Vector3d& step : {Eigen::Vector3d(1e-4, 0, 0), Eigen::Vector3d(0, 1e-4, 0),
                                      Eigen::Vector3d(0, 0, 1e-4), Eigen::Vector3d(-1e-4, 0, 0)}) {
    EXPECT_LE(sumOfDistances(pulled, moved.point), sumOfDistances(pulled, moved.point + step) + 1e-12);
  }
  // One point, and all points equal.
  EXPECT_EQ(geometricMedian({{1, 2, 3}}).point, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(geometricMedian({{1, 2, 3}, {1, 2, 3}, {1, 2, 3}}).point, Eigen::Vector3d(1, 2, 3));
  EXPECT_TRUE(geometricMedian({}).point.array().isNaN().all());
}

TEST(RobustGeometricMedian, RandomCloudsSatisfyTheOptimalityCondition) {
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.01);
  for (int trial = 0; trial < 50; ++trial) {
    std::vector<Eigen::Vector3d> points;
    for (int i = 0; i < 45; ++i) points.emplace_back(noise(rng), noise(rng), noise(rng));
    for (int i = 0; i < 8; ++i) points.emplace_back(0.5 + noise(rng), 0.3, -0.2);  // outlier pairs
    const GeometricMedian median = geometricMedian(points, 100, 1e-5);
    EXPECT_TRUE(median.converged);
    EXPECT_LT(median.point.norm(), 0.01);  // not pulled to the outliers (the mean is ~75 mm off)
    for (int axis = 0; axis < 3; ++axis) {
      Eigen::Vector3d step = Eigen::Vector3d::Zero();
      step(axis) = 1e-4;
      const double at = sumOfDistances(points, median.point);
      EXPECT_LE(at, sumOfDistances(points, median.point + step) + 1e-7);
      EXPECT_LE(at, sumOfDistances(points, median.point - step) + 1e-7);
    }
  }
}

// --- robust triangulation ---------------------------------------------------------------------------------------------

TEST(RobustTriangulation, RecoversNoiseFreePointsExactlyForEveryCameraModel) {
  for (CameraModelKind kind : kAllModels) {
    const CameraRig rig = ringRig(7, kind);
    const std::vector<ProjectionMatrix> projections = projectionMatrices(rig);
    double worst = 0.0;
    for (const Eigen::Vector3d& truth : randomPoints(200, 4)) {
      std::vector<double> weights;
      const TriangulatedPoint point =
          triangulateRobust(projections, undistortAll(rig, observe(rig, truth, 0.8)), {}, &weights);
      ASSERT_TRUE(point.ok());
      EXPECT_EQ(point.num_views, 7);
      for (double w : weights) EXPECT_NEAR(w, 1.0, 1e-12);
      EXPECT_NEAR(point.confidence, 1.0, 1e-12);  // the pipeline's confidence uses the camera weights
      worst = std::max(worst, (point.point_in_world - truth).norm());
    }
    EXPECT_LT(worst, 1e-9) << mmc::cameraModelName(kind);
  }
}

TEST(RobustTriangulation, RejectsOutlierViewsThatTheDltFollows) {
  const CameraRig rig = ringRig(10);
  const std::vector<ProjectionMatrix> projections = projectionMatrices(rig);
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<double> dlt_errors, robust_errors, clean_errors;
  double max_outlier_weight = 0.0, min_inlier_weight = 1.0;
  for (const Eigen::Vector3d& truth : randomPoints(100, 5)) {
    std::vector<Eigen::Vector3d> raw = observe(rig, truth, 0.9);
    for (Eigen::Vector3d& o : raw) o.head<2>() += Eigen::Vector2d(noise(rng), noise(rng));
    raw[2].head<2>() += Eigen::Vector2d(180.0, -120.0);  // two views detect something else, confidently
    raw[7].head<2>() += Eigen::Vector2d(-150.0, 90.0);
    const std::vector<ViewObservation> observations = undistortAll(rig, raw);
    std::vector<ViewObservation> inliers_only = observations;
    inliers_only[2].weight = inliers_only[7].weight = 0.0;
    clean_errors.push_back((triangulateDlt(projections, inliers_only).point_in_world - truth).norm());
    const TriangulatedPoint dlt = triangulateDlt(projections, observations);
    std::vector<double> weights;
    const TriangulatedPoint robust = triangulateRobust(projections, observations, {}, &weights);
    ASSERT_TRUE(dlt.ok() && robust.ok());
    dlt_errors.push_back((dlt.point_in_world - truth).norm());
    robust_errors.push_back((robust.point_in_world - truth).norm());
    max_outlier_weight = std::max({max_outlier_weight, weights[2], weights[7]});
    for (int c : {0, 1, 3, 4, 5, 6, 8, 9}) min_inlier_weight = std::min(min_inlier_weight, weights[c]);
  }
  const double dlt_median = median(dlt_errors), robust_median = median(robust_errors);
  const double clean_median = median(clean_errors);  // the DLT told which views are wrong: the noise floor
  EXPECT_GT(dlt_median, 10.0 * clean_median);      // the DLT is pulled by centimetres
  EXPECT_LT(robust_median, 1.5 * clean_median);    // the robust one stays near the noise floor
  EXPECT_LT(max_outlier_weight, 0.05);
  EXPECT_GT(min_inlier_weight, 0.9);
  RecordProperty("clean_dlt_median_error_mm", std::to_string(1e3 * clean_median));
  RecordProperty("dlt_median_error_mm", std::to_string(1e3 * dlt_median));
  RecordProperty("robust_median_error_mm", std::to_string(1e3 * robust_median));
  std::printf("outliers: clean DLT %.3f mm, DLT %.3f mm, robust %.3f mm (medians); outlier weight <= %.4f\n",
              1e3 * clean_median, 1e3 * dlt_median, 1e3 * robust_median, max_outlier_weight);
}

TEST(RobustTriangulation, BinarisesConfidenceAndNeedsTwoViews) {
  const CameraRig rig = ringRig(5);
  const std::vector<ProjectionMatrix> projections = projectionMatrices(rig);
  const Eigen::Vector3d truth(0.2, 0.3, 1.1);
  std::vector<Eigen::Vector3d> raw = observe(rig, truth);
  const double confidences[] = {0.95, 0.5, 0.3, 0.7, 0.51};
  for (int i = 0; i < 5; ++i) raw[i].z() = confidences[i];
  std::vector<double> weights;
  const TriangulatedPoint point = triangulateRobust(projections, undistortAll(rig, raw), {}, &weights);
  ASSERT_TRUE(point.ok());
  EXPECT_EQ(point.num_views, 3);  // 0.95, 0.7 and 0.51 are above 0.5; 0.5 is not
  EXPECT_EQ(weights[1], 0.0);
  EXPECT_EQ(weights[2], 0.0);
  EXPECT_LT((point.point_in_world - truth).norm(), 1e-9);
  // The pipeline's final weights are the camera weights (1 here), not confidence x weight ...
  EXPECT_NEAR(point.confidence, 1.0, 1e-12);
  // ... the product is an option.
  RobustOptions product;
  product.final_weights = RobustFinalWeights::kConfidenceTimesCameraWeight;
  const TriangulatedPoint weighted = triangulateRobust(projections, undistortAll(rig, raw), product, &weights);
  EXPECT_NEAR(weights[0], 0.95, 1e-12);
  EXPECT_NEAR(weighted.confidence, (0.95 * 0.95 + 0.7 * 0.7 + 0.51 * 0.51) / (0.95 + 0.7 + 0.51), 1e-12);

  for (int i = 1; i < 5; ++i) raw[i].z() = 0.4;
  const TriangulatedPoint one = triangulateRobust(projections, undistortAll(rig, raw), {}, &weights);
  EXPECT_EQ(one.status, TriangulationStatus::kTooFewViews);
  EXPECT_TRUE(one.point_in_world.array().isNaN().all());
  EXPECT_EQ(one.confidence, 0.0);
  for (double w : weights) EXPECT_EQ(w, 0.0);
}

TEST(RobustTriangulation, CameraWeightIsTheMedianOfItsPairWeights) {
  // With three views and one wrong, the pair points are {good, bad_a, bad_b}; check step 5 by hand.
  const CameraRig rig = ringRig(3);
  const std::vector<ProjectionMatrix> projections = projectionMatrices(rig);
  const Eigen::Vector3d truth(0.0, 0.1, 1.0);
  std::vector<Eigen::Vector3d> raw = observe(rig, truth);
  raw[2].head<2>() += Eigen::Vector2d(40.0, 25.0);
  const std::vector<ViewObservation> observations = undistortAll(rig, raw);
  std::vector<Eigen::Vector3d> pairs;
  const std::pair<int, int> pair_cameras[] = {{0, 1}, {0, 2}, {1, 2}};
  for (const auto& [a, b] : pair_cameras) {
    const std::vector<ProjectionMatrix> P = {projections[a], projections[b]};
    std::vector<ViewObservation> o = {observations[a], observations[b]};
    o[0].weight = o[1].weight = 1.0;
    pairs.push_back(triangulateDlt(P, o).point_in_world);
  }
  const Eigen::Vector3d median = geometricMedian(pairs).point;
  std::vector<double> pair_weight;
  for (const Eigen::Vector3d& p : pairs) pair_weight.push_back(std::exp(-(p - median).squaredNorm() / (0.15 * 0.15)));
  const double expected[] = {0.5 * (pair_weight[0] + pair_weight[1]), 0.5 * (pair_weight[0] + pair_weight[2]),
                             0.5 * (pair_weight[1] + pair_weight[2])};
  std::vector<double> weights;
  const TriangulatedPoint point = triangulateRobust(projections, observations, {}, &weights);
  ASSERT_TRUE(point.ok());
  // The median is only defined to its 0.01 mm tolerance, which moves a weight by up to 2 e w 1e-5 / sigma^2 ~ 1e-4.
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(weights[c], expected[c], 1e-4) << c;
  std::vector<ViewObservation> weighted = observations;
  for (int c = 0; c < 3; ++c) weighted[c].weight = weights[c];
  EXPECT_LT((point.point_in_world - triangulateDlt(projections, weighted).point_in_world).norm(), 1e-9);
  // Pair points: two inverse iterations match the converged DLT (the reference above) to nanometres for the
  // consistent pair and within the median's 0.01 mm tolerance for the pairs with the view 47 px off.
  RobustWorkspace workspace;
  triangulateRobust(projections.data(), observations.data(), 3, {}, workspace);
  for (int p = 0; p < 3; ++p) {
    const Eigen::Vector3d batched(workspace.pair_x(p), workspace.pair_y(p), workspace.pair_z(p));
    EXPECT_LT((batched - pairs[p]).norm(), p == 0 ? 1e-8 : 1e-5) << p;
  }
}

TEST(RobustTriangulation, SessionOverDetections) {
  const CameraRig rig = ringRig(6, CameraModelKind::Fisheye);
  const std::vector<Eigen::Vector3d> truth = randomPoints(3 * 5, 9);
  // Detections name the cameras in a different order from the rig.
  std::vector<std::string> cameras = {"cam3", "cam0", "cam5", "cam1", "cam4", "cam2"};
  mmc::Detections detections(3, cameras, {"a", "b", "c", "d", "e"}, 30.0);
  for (int f = 0; f < 3; ++f) {
    for (int c = 0; c < 6; ++c) {
      for (int k = 0; k < 5; ++k) {
        Eigen::Vector2d uv;
        ASSERT_TRUE(rig.camera(cameras[c]).project(truth[f * 5 + k], uv));
        detections.set(f, c, k, uv.x(), uv.y(), 0.9);
      }
    }
  }
  for (int c = 1; c < 6; ++c) detections.set(1, c, 2, kNaN, kNaN, 0.0);  // frame 1, keypoint c: one view only
  for (TriangulationMethod method : {TriangulationMethod::kDlt, TriangulationMethod::kRobust}) {
    TriangulationOptions options;
    options.method = method;
    std::vector<std::pair<int, int>> progress;
    std::vector<TriangulationStatus> statuses;
    const mmc::MarkerTrajectories markers = triangulate(
        rig, detections, options, [&](int done, int total) { progress.emplace_back(done, total); }, &statuses);
    ASSERT_EQ(markers.frames, 3);
    EXPECT_EQ(markers.marker_names, detections.keypoint_names);
    EXPECT_EQ(markers.fps, 30.0);
    EXPECT_EQ(progress, (std::vector<std::pair<int, int>>{{1, 3}, {2, 3}, {3, 3}}));
    for (int f = 0; f < 3; ++f) {
      for (int k = 0; k < 5; ++k) {
        if (f == 1 && k == 2) {
          EXPECT_TRUE(markers.point(f, k).array().isNaN().all());
          EXPECT_EQ(markers.pointConfidence(f, k), 0.0);
          EXPECT_EQ(statuses[f * 5 + k], TriangulationStatus::kTooFewViews);
          continue;
        }
        EXPECT_LT((markers.point(f, k) - truth[f * 5 + k]).norm(), 1e-9);
        EXPECT_EQ(statuses[f * 5 + k], TriangulationStatus::kOk);
        EXPECT_NEAR(markers.pointConfidence(f, k), method == TriangulationMethod::kDlt ? 0.9 : 1.0, 1e-12);
      }
    }
  }
  mmc::Detections unknown(1, {"cam0", "elsewhere"}, {"a"}, 30.0);
  try {
    triangulate(rig, unknown);
    FAIL() << "expected mmc::Error";
  } catch (const mmc::Error& error) {
    EXPECT_NE(std::string(error.what()).find("elsewhere"), std::string::npos) << error.what();
  }
}

// --- reprojection gate ------------------------------------------------------------------------------------------------

const TriangulationMethod kBothMethods[] = {TriangulationMethod::kDlt, TriangulationMethod::kRobust};

const char* methodName(TriangulationMethod method) { return method == TriangulationMethod::kDlt ? "dlt" : "robust"; }

/// The reprojection gate alone: the geometric check (max_position_sd) is off, so that points on two views of any
/// angle are kept (its own tests are TriangulationGeometricCheck.*).
TriangulationOptions gateOptions(TriangulationMethod method, double max_reprojection_error_px) {
  TriangulationOptions options;
  options.method = method;
  options.max_reprojection_error_px = max_reprojection_error_px;
  options.max_position_sd = 0.0;
  return options;
}

/// One point through FrameTriangulator (the method, then the gate) from raw detections, one per rig camera.
TriangulatedPoint triangulateOne(const CameraRig& rig, const std::vector<Eigen::Vector3d>& raw,
                                 const TriangulationOptions& options, std::vector<double>* weights = nullptr) {
  FrameTriangulator triangulator(rig, rig.names(), options);
  std::vector<double> w(rig.size(), kNaN);
  const TriangulatedPoint point = triangulator.triangulateKeypoint(undistortAll(rig, raw), 1, 0, w.data());
  if (weights) *weights = w;
  return point;
}

/// The unit direction, in camera b's raw pixels at the projection of `point`, of the epipolar line of camera a's
/// ray through `point` (the image of that ray in b).
Eigen::Vector2d epipolarDirection(const Camera& a, const Camera& b, const Eigen::Vector3d& point) {
  const Eigen::Vector3d ray = (point - a.centerInWorld()).normalized();
  Eigen::Vector2d closer, farther;
  EXPECT_TRUE(b.project(Eigen::Vector3d(point - 0.01 * ray), closer));
  EXPECT_TRUE(b.project(Eigen::Vector3d(point + 0.01 * ray), farther));
  return (farther - closer).normalized();
}

/// The gate's weights a_c from the final weights of the views (robust.hpp): 1 for each view of the DLT, the camera
/// weight for the robust method (RobustFinalWeights::kCameraWeight).
std::vector<double> gateWeights(TriangulationMethod method, std::vector<double> weights) {
  if (method == TriangulationMethod::kDlt) {
    for (double& w : weights) w = w > 0.0 ? 1.0 : 0.0;
  }
  return weights;
}

/// The weighted mean reprojection error (px) of a point in the views with a weight, by Camera::project.
double weightedReprojectionPx(const CameraRig& rig, const std::vector<Eigen::Vector3d>& raw,
                              const std::vector<double>& weights, const Eigen::Vector3d& point) {
  double sum = 0.0, sum_w = 0.0;
  for (std::size_t c = 0; c < rig.size(); ++c) {
    if (!(weights[c] > 0.0)) continue;
    Eigen::Vector2d uv;
    if (!rig[c].project(point, uv)) return std::numeric_limits<double>::infinity();
    sum += weights[c] * (uv - raw[c].head<2>()).norm();
    sum_w += weights[c];
  }
  return sum / sum_w;
}

TEST(TriangulationGate, TwoViewsWithAnOutlierAcrossTheEpipolarLineAreRejected) {
  const CameraRig rig = ringRig(10);
  std::mt19937 rng(31);
  std::uniform_int_distribution<int> camera(0, 9);
  int rejected[2] = {0, 0};
  std::vector<double> ungated_errors;
  for (const Eigen::Vector3d& truth : randomPoints(100, 32)) {
    const int a = camera(rng);
    int b = camera(rng);
    while (b == a) b = camera(rng);
    std::vector<Eigen::Vector3d> raw = observe(rig, truth, 0.9);
    for (int c = 0; c < 10; ++c) {
      if (c != a && c != b) raw[c] = {kNaN, kNaN, 0.0};
    }
    const Eigen::Vector2d along = epipolarDirection(rig[a], rig[b], truth);
    raw[b].head<2>() += 200.0 * Eigen::Vector2d(-along.y(), along.x());  // 200 px across a's epipolar line
    for (TriangulationMethod method : kBothMethods) {
      const TriangulatedPoint ungated = triangulateOne(rig, raw, gateOptions(method, 0.0));
      ASSERT_TRUE(ungated.ok());
      ungated_errors.push_back((ungated.point_in_world - truth).norm());
      std::vector<double> weights;
      const TriangulatedPoint gated = triangulateOne(rig, raw, gateOptions(method, 15.0), &weights);
      EXPECT_EQ(gated.status, TriangulationStatus::kReprojectionError) << methodName(method);
      EXPECT_TRUE(gated.point_in_world.array().isNaN().all());
      EXPECT_EQ(gated.confidence, 0.0);
      EXPECT_EQ(gated.dropped_views, 0);  // two views: nothing may be dropped
      for (double w : weights) EXPECT_EQ(w, 0.0);
      rejected[method == TriangulationMethod::kRobust] += gated.status == TriangulationStatus::kReprojectionError;
    }
  }
  EXPECT_EQ(rejected[0], 100);
  EXPECT_EQ(rejected[1], 100);
  EXPECT_GT(median(ungated_errors), 0.05);  // without the gate these points are centimetres to metres off
  std::printf("gate, 2 views, 200 px across the epipolar line: rejected %d / %d (DLT / robust); ungated error median "
              "%.0f mm, max %.0f mm\n",
              rejected[0], rejected[1], 1e3 * median(ungated_errors), 1e3 * percentile(ungated_errors, 1.0));
}

TEST(TriangulationGate, TwoViewsCannotSeeAnOutlierAlongTheEpipolarLine) {
  // The limit of any reprojection test with two views: a detection moved along the other view's epipolar line is
  // the exact image of another point on that view's ray, so it reprojects perfectly and passes at the wrong depth.
  const CameraRig rig = ringRig(4);
  const Eigen::Vector3d truth(0.1, -0.2, 1.1);
  std::vector<Eigen::Vector3d> raw = observe(rig, truth, 0.9);
  raw[2] = raw[3] = {kNaN, kNaN, 0.0};
  const Eigen::Vector3d elsewhere = truth + 0.3 * (truth - rig[0].centerInWorld()).normalized();
  Eigen::Vector2d uv;
  ASSERT_TRUE(rig[1].project(elsewhere, uv));
  raw[1].head<2>() = uv;
  const TriangulatedPoint point = triangulateOne(rig, raw, gateOptions(TriangulationMethod::kDlt, 15.0));
  ASSERT_TRUE(point.ok());
  EXPECT_LT((point.point_in_world - elsewhere).norm(), 1e-9);
}

TEST(TriangulationGeometricCheck, TwoViewsAtASmallAngleArePoorlyDetermined) {
  // Two exact views of a point 4 m away: the cameras 5 degrees apart (as seen from the point) fix it along their rays
  // to sigma_px / sqrt(lambda_min) ~ 2 px x 4 m / 1100 px / sin(5 deg) ~ 80 mm; 60 degrees apart to ~10 mm.
  const Eigen::Vector3d point(0.0, 0.0, 1.0);
  for (const auto& [degrees, expect_ok] : std::vector<std::pair<double, bool>>{{5.0, false}, {60.0, true}}) {
    CameraRig rig;
    for (int i = 0; i < 2; ++i) {
      const double a = (i == 0 ? -0.5 : 0.5) * degrees * 3.14159265358979323846 / 180.0;
      rig.add(lookAt("cam" + std::to_string(i), CameraModelKind::BrownConrady, i,
                     point + 4.0 * Eigen::Vector3d(std::cos(a), std::sin(a), 0.0), point, 1100.0));
    }
    for (TriangulationMethod method : kBothMethods) {
      TriangulationOptions options = gateOptions(method, 15.0);
      options.max_position_sd = 0.025;
      const TriangulatedPoint p = triangulateOne(rig, observe(rig, point, 0.9), options);
      EXPECT_EQ(p.ok(), expect_ok) << degrees << " deg, " << methodName(method) << ": " << statusName(p.status);
      if (!expect_ok) {
        EXPECT_EQ(p.status, TriangulationStatus::kPoorlyDetermined);
        EXPECT_FALSE(p.point_in_world.allFinite());
      }
      options.max_position_sd = 0.0;  // off: the same views give the exact point
      const TriangulatedPoint off = triangulateOne(rig, observe(rig, point, 0.9), options);
      ASSERT_TRUE(off.ok());
      EXPECT_LT((off.point_in_world - point).norm(), 1e-6);
    }
  }
}

TEST(TriangulationGate, ThreeViewsDropTheOutlierAndRecoverTheTruth) {
  // Three confident views, one of them 200 px off in a random direction, the two others exact.
  const CameraRig rig = ringRig(10);
  const std::vector<ProjectionMatrix> projections = projectionMatrices(rig);
  std::mt19937 rng(41);
  std::uniform_real_distribution<double> angle(0.0, 6.283185307179586);
  std::vector<int> cameras(10);
  for (int c = 0; c < 10; ++c) cameras[c] = c;
  for (TriangulationMethod method : kBothMethods) {
    std::vector<double> ungated_errors, gated_errors;
    int dropped = 0, outvoted = 0, wrong = 0, trials = 0;
    for (const Eigen::Vector3d& truth : randomPoints(100, 42)) {
      std::shuffle(cameras.begin(), cameras.end(), rng);
      const int bad = cameras[2];
      std::vector<Eigen::Vector3d> raw = observe(rig, truth, 0.9);
      for (int i = 3; i < 10; ++i) raw[cameras[i]] = {kNaN, kNaN, 0.0};
      const double a = angle(rng);
      raw[bad].head<2>() += 200.0 * Eigen::Vector2d(std::cos(a), std::sin(a));
      const TriangulatedPoint ungated = triangulateOne(rig, raw, gateOptions(method, 0.0));
      ASSERT_TRUE(ungated.ok());
      ungated_errors.push_back((ungated.point_in_world - truth).norm());
      std::vector<double> weights;
      const TriangulatedPoint gated = triangulateOne(rig, raw, gateOptions(method, 15.0), &weights);
      ++trials;
      ASSERT_TRUE(gated.ok()) << methodName(method) << " " << statusName(gated.status);
      gated_errors.push_back((gated.point_in_world - truth).norm());
      if (gated.dropped_views == 1) {
        // The bad view is the one dropped, and the point is the method's own from the two good views.
        ++dropped;
        EXPECT_EQ(gated.num_views, 2);
        EXPECT_EQ(weights[bad], 0.0);
        EXPECT_GT(weights[cameras[0]], 0.0);
        EXPECT_GT(weights[cameras[1]], 0.0);
        std::vector<ViewObservation> good = undistortAll(rig, raw);
        good[bad].weight = 0.0;
        const TriangulatedPoint two = method == TriangulationMethod::kDlt ? triangulateDlt(projections, good)
                                                                         : triangulateRobust(projections, good);
        EXPECT_EQ(gated.point_in_world, two.point_in_world);
        EXPECT_EQ(gated.confidence, two.confidence);
        EXPECT_LT(gated_errors.back(), 1e-9);
      } else {
        // Only the robust method passes such points without dropping a view: its weights have voted the bad view
        // out (the truth), or, when the bad view happens to lie near one good view's epipolar line, voted out the
        // other good view instead: the two views it rests on agree within the threshold, and no reprojection test
        // can tell that pair from the right one.
        EXPECT_EQ(method, TriangulationMethod::kRobust);
        EXPECT_EQ(gated.dropped_views, 0);
        EXPECT_LE(weightedReprojectionPx(rig, raw, weights, gated.point_in_world), 15.0);
        if (gated_errors.back() < 1e-9) {
          ++outvoted;
          EXPECT_LT(weights[bad], 1e-6);
        } else {
          ++wrong;
          EXPECT_GT(weights[bad], 0.1);
          EXPECT_LT(std::min(weights[cameras[0]], weights[cameras[1]]), 1e-6);
        }
      }
    }
    if (method == TriangulationMethod::kDlt) {
      EXPECT_EQ(dropped, trials);
    }
    EXPECT_LE(wrong, 2) << methodName(method);
    EXPECT_GT(median(ungated_errors), 0.05) << methodName(method);
    EXPECT_LT(median(gated_errors), 1e-9) << methodName(method);
    std::printf("gate, 3 views, one 200 px off (%s): ungated error median %.0f mm, max %.0f mm; gated: bad view "
                "dropped %d, already outvoted %d, a good view outvoted (bad view on its epipolar line) %d of %d; "
                "error median %.1e mm, max %.0f mm\n",
                methodName(method), 1e3 * median(ungated_errors), 1e3 * percentile(ungated_errors, 1.0), dropped,
                outvoted, wrong, trials, 1e3 * median(gated_errors), 1e3 * percentile(gated_errors, 1.0));
  }
}

TEST(TriangulationGate, TenViewsWithPixelNoiseDropNothing) {
  const CameraRig rig = ringRig(10);
  const int kPoints = 300;
  const std::vector<Eigen::Vector3d> truth = randomPoints(kPoints, 51);
  mmc::Detections detections(1, rig.names(), std::vector<std::string>(kPoints, "k"), 30.0);
  for (int k = 0; k < kPoints; ++k) detections.keypoint_names[k] += std::to_string(k);
  std::mt19937 rng(52);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::uniform_real_distribution<double> confidence(0.6, 1.0);
  for (int c = 0; c < 10; ++c) {
    for (int k = 0; k < kPoints; ++k) {
      Eigen::Vector2d uv;
      ASSERT_TRUE(rig[c].project(truth[k], uv));
      detections.set(0, c, k, uv.x() + noise(rng), uv.y() + noise(rng), confidence(rng));
    }
  }
  for (TriangulationMethod method : kBothMethods) {
    FrameTriangulator gated(rig, rig.names(), gateOptions(method, 15.0));
    FrameTriangulator ungated(rig, rig.names(), gateOptions(method, 0.0));
    std::vector<ViewObservation> observations;
    gated.undistortFrame(detections, 0, observations);
    std::vector<double> on_errors, off_errors;
    int dropped = 0;
    for (int k = 0; k < kPoints; ++k) {
      const TriangulatedPoint on = gated.triangulateKeypoint(observations, kPoints, k);
      const TriangulatedPoint off = ungated.triangulateKeypoint(observations, kPoints, k);
      ASSERT_TRUE(on.ok() && off.ok());
      dropped += on.dropped_views;
      EXPECT_EQ(on.num_views, 10);
      EXPECT_EQ(on.point_in_world, off.point_in_world);
      EXPECT_EQ(on.confidence, off.confidence);
      on_errors.push_back((on.point_in_world - truth[k]).norm());
      off_errors.push_back((off.point_in_world - truth[k]).norm());
    }
    EXPECT_EQ(dropped, 0) << methodName(method);
    EXPECT_EQ(median(on_errors), median(off_errors));
    EXPECT_EQ(percentile(on_errors, 1.0), percentile(off_errors, 1.0));
    EXPECT_LT(median(on_errors), 3e-3) << methodName(method);  // 1 px at 4 m and f ~ 1100 px: ~4 mm per view
    std::printf("gate, 10 views, 1 px noise (%s): %d views dropped; error median %.3f mm, max %.3f mm, gate on and "
                "off\n",
                methodName(method), dropped, 1e3 * median(on_errors), 1e3 * percentile(on_errors, 1.0));
  }
}

TEST(TriangulationGate, PointsBehindACameraAreRejectedOrLoseThatView) {
  // Two cameras side by side looking the same way (+y). Each pixel is the pinhole image of a point Q behind both
  // (made as the projection of Q mirrored through the camera's centre, which is in front): the DLT, which cannot
  // tell the sign of the depth, finds Q exactly.
  CameraRig stereo;
  stereo.add(lookAt("left", CameraModelKind::BrownConrady, 0, {-0.5, -4.0, 1.0}, {-0.5, 0.0, 1.0}, 1100.0));
  stereo.add(lookAt("right", CameraModelKind::BrownConrady, 1, {0.5, -4.0, 1.0}, {0.5, 0.0, 1.0}, 1100.0));
  const Eigen::Vector3d behind(0.1, -6.5, 1.2);
  std::vector<Eigen::Vector3d> raw;
  for (const Camera& camera : stereo) {
    Eigen::Vector2d uv;
    ASSERT_TRUE(camera.project(Eigen::Vector3d(2.0 * camera.centerInWorld() - behind), uv));
    raw.emplace_back(uv.x(), uv.y(), 0.9);
  }
  for (TriangulationMethod method : kBothMethods) {
    const TriangulatedPoint ungated = triangulateOne(stereo, raw, gateOptions(method, 0.0));
    ASSERT_TRUE(ungated.ok()) << methodName(method);
    EXPECT_LT((ungated.point_in_world - behind).norm(), 1e-6);  // today's behaviour: a point behind the cameras
    const TriangulatedPoint gated = triangulateOne(stereo, raw, gateOptions(method, 15.0));
    EXPECT_EQ(gated.status, TriangulationStatus::kBehindCamera) << methodName(method);
    EXPECT_STREQ(statusName(gated.status), "behind a camera");
    EXPECT_TRUE(gated.point_in_world.array().isNaN().all());
    EXPECT_EQ(gated.confidence, 0.0);
  }

  // A ring of four cameras sees X; a fifth, on the ring's far side, looks away from it, and its pixel is X's
  // pinhole image through the mirror, so all five views agree in the DLT (zero algebraic error). Only the
  // cheirality test finds the fifth view, and the gate drops it.
  CameraRig rig = ringRig(4);
  const Eigen::Vector3d truth(0.2, 0.1, 1.0);
  rig.add(lookAt("away", CameraModelKind::BrownConrady, 4, {0.0, -4.5, 1.4}, {0.0, -8.0, 1.4}, 1100.0));
  std::vector<Eigen::Vector3d> views;
  for (int c = 0; c < 4; ++c) {
    Eigen::Vector2d uv;
    ASSERT_TRUE(rig[c].project(truth, uv));
    views.emplace_back(uv.x(), uv.y(), 0.9);
  }
  Eigen::Vector2d mirrored;
  ASSERT_TRUE(rig[4].project(Eigen::Vector3d(2.0 * rig[4].centerInWorld() - truth), mirrored));
  views.emplace_back(mirrored.x(), mirrored.y(), 0.9);
  std::vector<const Camera*> cameras;
  for (const Camera& camera : rig) cameras.push_back(&camera);
  const std::vector<ViewObservation> observations = undistortAll(rig, views);
  const std::vector<double> unit(5, 1.0);
  const ReprojectionCheck check = checkReprojection(cameras.data(), observations.data(), unit.data(), 5, truth);
  EXPECT_TRUE(check.behind_camera);
  EXPECT_EQ(check.worst_view, 4);
  EXPECT_EQ(check.mean_error_px, std::numeric_limits<double>::infinity());
  for (TriangulationMethod method : kBothMethods) {
    const TriangulatedPoint ungated = triangulateOne(rig, views, gateOptions(method, 0.0));
    ASSERT_TRUE(ungated.ok());
    EXPECT_EQ(ungated.num_views, 5);
    EXPECT_LT((ungated.point_in_world - truth).norm(), 1e-9);
    std::vector<double> weights;
    const TriangulatedPoint gated = triangulateOne(rig, views, gateOptions(method, 15.0), &weights);
    ASSERT_TRUE(gated.ok()) << methodName(method);
    EXPECT_EQ(gated.num_views, 4);
    EXPECT_EQ(gated.dropped_views, 1);
    EXPECT_EQ(weights[4], 0.0);
    EXPECT_LT((gated.point_in_world - truth).norm(), 1e-9);
  }
}

TEST(TriangulationGate, ReprojectionErrorIsTheWeightedMeanThroughTheCameraModel) {
  for (CameraModelKind kind : kAllModels) {
    const CameraRig rig = ringRig(4, kind);
    std::vector<const Camera*> cameras;
    for (const Camera& camera : rig) cameras.push_back(&camera);
    const Eigen::Vector3d point(0.1, 0.3, 0.9);
    std::vector<Eigen::Vector3d> raw = observe(rig, point);
    const Eigen::Vector2d offsets[] = {{3.0, 4.0}, {0.0, 0.0}, {-6.0, 8.0}, {100.0, 0.0}};
    for (int c = 0; c < 4; ++c) raw[c].head<2>() += offsets[c];
    const std::vector<ViewObservation> observations = undistortAll(rig, raw);
    const double weights[] = {1.0, 0.5, 0.25, 0.0};  // the last view did not enter the solve
    const ReprojectionCheck check = checkReprojection(cameras.data(), observations.data(), weights, 4, point);
    EXPECT_FALSE(check.behind_camera);
    EXPECT_NEAR(check.mean_error_px, (1.0 * 5.0 + 0.5 * 0.0 + 0.25 * 10.0) / 1.75, 1e-9) << mmc::cameraModelName(kind);
    EXPECT_EQ(check.worst_view, 0);  // 1 x 5 px outweighs 0.25 x 10 px
  }
  // Without raw pixels there is nothing to compare with: an error, not a silent pass.
  const CameraRig rig = ringRig(3);
  std::vector<ViewObservation> observations = undistortAll(rig, observe(rig, Eigen::Vector3d(0.0, 0.0, 1.0)));
  observations[1].raw_u = kNaN;
  FrameTriangulator triangulator(rig, rig.names());
  EXPECT_THROW(triangulator.triangulateKeypoint(observations, 1, 0), mmc::Error);
  EXPECT_NO_THROW(FrameTriangulator(rig, rig.names(), gateOptions(TriangulationMethod::kRobust, 0.0))
                      .triangulateKeypoint(observations, 1, 0));
  EXPECT_THROW(FrameTriangulator(rig, rig.names(), gateOptions(TriangulationMethod::kRobust, -1.0)), mmc::Error);
  EXPECT_THROW(FrameTriangulator(rig, rig.names(), gateOptions(TriangulationMethod::kRobust, kNaN)), mmc::Error);
  EXPECT_FALSE(FrameTriangulator(rig, rig.names(),
                                 gateOptions(TriangulationMethod::kDlt, std::numeric_limits<double>::infinity()))
                   .gated());
  EXPECT_TRUE(FrameTriangulator(rig, rig.names()).gated());
  EXPECT_EQ(TriangulationOptions{}.max_reprojection_error_px, 15.0);
}

TEST(TriangulationGate, OffReproducesTheMethodsAndOnKeepsEveryPointBelowTheThreshold) {
  // A session with noise, confident outliers and occlusions (the benchmark's mix), 10 and 4 cameras.
  for (int num_cameras : {10, 4}) {
    const CameraRig rig = ringRig(num_cameras);
    const std::vector<ProjectionMatrix> projections = projectionMatrices(rig);
    const int kFrames = 4, kKeypoints = 50;
    const std::vector<Eigen::Vector3d> truth = randomPoints(kFrames * kKeypoints, 61);
    mmc::Detections detections(kFrames, rig.names(), std::vector<std::string>(kKeypoints, "k"), 30.0);
    std::mt19937 rng(62);
    std::normal_distribution<double> noise(0.0, 1.5);
    std::uniform_real_distribution<double> unit(0.0, 1.0), confidence(0.4, 1.0), offset(60.0, 200.0);
    for (int f = 0; f < kFrames; ++f) {
      for (int c = 0; c < num_cameras; ++c) {
        for (int k = 0; k < kKeypoints; ++k) {
          Eigen::Vector2d uv;
          ASSERT_TRUE(rig[c].project(truth[f * kKeypoints + k], uv));
          uv += Eigen::Vector2d(noise(rng), noise(rng));
          const double draw = unit(rng), a = 6.283185307179586 * unit(rng);
          if (draw < 0.15) uv += offset(rng) * Eigen::Vector2d(std::cos(a), std::sin(a));
          detections.set(f, c, k, uv.x(), uv.y(), draw > 0.9 ? 0.0 : confidence(rng));
        }
      }
    }
    for (TriangulationMethod method : kBothMethods) {
      std::vector<TriangulationStatus> off_statuses, on_statuses;
      const mmc::MarkerTrajectories off = triangulate(rig, detections, gateOptions(method, 0.0), {}, &off_statuses);
      const mmc::MarkerTrajectories on = triangulate(rig, detections, gateOptions(method, 15.0), {}, &on_statuses);
      FrameTriangulator checker(rig, rig.names(), gateOptions(method, 15.0));
      int rejected = 0, passed = 0;
      for (int f = 0; f < kFrames; ++f) {
        std::vector<Eigen::Vector3d> raw(num_cameras);
        std::vector<ViewObservation> frame;
        checker.undistortFrame(detections, f, frame);
        for (int k = 0; k < kKeypoints; ++k) {
          std::vector<ViewObservation> views;
          for (int c = 0; c < num_cameras; ++c) {
            raw[c] = {detections.u(f, c, k), detections.v(f, c, k), detections.confidence(f, c, k)};
            views.push_back(undistortObservation(rig[c], raw[c].x(), raw[c].y(), raw[c].z()));
          }
          // Off: exactly what the methods give on their own.
          const TriangulatedPoint direct = method == TriangulationMethod::kDlt
                                               ? triangulateDlt(projections, views)
                                               : triangulateRobust(projections, views);
          const std::size_t i = static_cast<std::size_t>(f) * kKeypoints + k;
          EXPECT_EQ(off_statuses[i], direct.status);
          if (direct.ok()) {
            EXPECT_EQ(Eigen::Vector3d(off.point(f, k)), direct.point_in_world);
            EXPECT_EQ(off.pointConfidence(f, k), direct.confidence);
          } else {
            EXPECT_TRUE(off.point(f, k).array().isNaN().all());
          }
          // On: every point kept reprojects within 15 px in the views that made it; the others are missing.
          std::vector<double> weights(num_cameras);
          const TriangulatedPoint gated = checker.triangulateKeypoint(frame, kKeypoints, k, weights.data());
          EXPECT_EQ(gated.status, on_statuses[i]);
          if (on_statuses[i] == TriangulationStatus::kOk) {
            ++passed;
            EXPECT_EQ(Eigen::Vector3d(on.point(f, k)), gated.point_in_world);
            EXPECT_LE(weightedReprojectionPx(rig, raw, gateWeights(method, weights), gated.point_in_world), 15.0);
          } else {
            EXPECT_TRUE(on.point(f, k).array().isNaN().all());
            EXPECT_EQ(on.pointConfidence(f, k), 0.0);
            rejected += on_statuses[i] == TriangulationStatus::kReprojectionError ||
                        on_statuses[i] == TriangulationStatus::kBehindCamera;
          }
        }
      }
      std::printf("gate on a session with 15 %% outliers, %d cameras (%s): %d points kept, %d rejected\n",
                  num_cameras, methodName(method), passed, rejected);
    }
  }
}

// --- refinement ------------------------------------------------------------------------------------------------------

TEST(TriangulationRefine, ConvergesToTheTruthFromAPerturbedStartForEveryCameraModel) {
  for (CameraModelKind kind : kAllModels) {
    const CameraRig rig = ringRig(5, kind);
    double worst = 0.0;
    for (const Eigen::Vector3d& truth : randomPoints(50, 12)) {
      const RefinedPoint refined =
          refinePoint(rig, observe(rig, truth, 0.7), truth + Eigen::Vector3d(0.04, -0.03, 0.05));
      ASSERT_TRUE(refined.ok());
      EXPECT_TRUE(refined.converged);
      EXPECT_EQ(refined.num_views, 5);
      EXPECT_LT(refined.rms_reprojection_px, 1e-6);
      worst = std::max(worst, (refined.point_in_world - truth).norm());
    }
    EXPECT_LT(worst, 1e-9) << mmc::cameraModelName(kind);
  }
}

TEST(TriangulationRefine, LowersTheReprojectionErrorOfTheDltAndResistsAnOutlier) {
  const CameraRig rig = ringRig(6, CameraModelKind::BrownConrady);
  const std::vector<ProjectionMatrix> projections = projectionMatrices(rig);
  std::mt19937 rng(21);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<double> dlt_rms, refined_rms, squared_error, cauchy_error, huber_error;
  for (const Eigen::Vector3d& truth : randomPoints(60, 13)) {
    std::vector<Eigen::Vector3d> raw = observe(rig, truth, 0.9);
    for (Eigen::Vector3d& o : raw) o.head<2>() += Eigen::Vector2d(noise(rng), noise(rng));
    const TriangulatedPoint dlt = triangulateDlt(projections, undistortAll(rig, raw));
    ASSERT_TRUE(dlt.ok());
    RefineOptions squared;
    squared.loss = ReprojectionLoss::kSquared;
    const RefinedPoint refined = refinePoint(rig, raw, dlt.point_in_world, squared);
    ASSERT_TRUE(refined.ok());
    double sum = 0.0;
    for (std::size_t c = 0; c < rig.size(); ++c) {
      Eigen::Vector2d uv;
      rig[c].project(dlt.point_in_world, uv);
      sum += (uv - raw[c].head<2>()).squaredNorm();
    }
    dlt_rms.push_back(std::sqrt(sum / rig.size()));
    refined_rms.push_back(refined.rms_reprojection_px);
    EXPECT_LE(refined.rms_reprojection_px, dlt_rms.back() + 1e-9);
    EXPECT_LE(refined.final_cost, refined.initial_cost);

    // One view 40 px off: the robust losses keep the point near the truth.
    raw[3].head<2>() += Eigen::Vector2d(40.0, -25.0);
    const Eigen::Vector3d start = triangulateDlt(projections, undistortAll(rig, raw)).point_in_world;
    squared_error.push_back((refinePoint(rig, raw, start, squared).point_in_world - truth).norm());
    RefineOptions cauchy;
    cauchy.loss = ReprojectionLoss::kCauchy;
    cauchy.loss_scale = 3.0;
    cauchy_error.push_back((refinePoint(rig, raw, start, cauchy).point_in_world - truth).norm());
    huber_error.push_back((refinePoint(rig, raw, start, {}).point_in_world - truth).norm());
  }
  EXPECT_LT(median(refined_rms), median(dlt_rms));
  EXPECT_LT(median(cauchy_error), 0.5 * median(squared_error));
  EXPECT_LT(median(huber_error), median(squared_error));
  std::printf("refine: RMS reprojection DLT %.4f px -> refined %.4f px (medians); with a view 47 px off, error to "
              "truth squared %.2f mm, Huber(5 px) %.2f mm, Cauchy(3 px) %.2f mm\n",
              median(dlt_rms), median(refined_rms), 1e3 * median(squared_error), 1e3 * median(huber_error),
              1e3 * median(cauchy_error));
}

TEST(TriangulationRefine, AgreesWithCeresOnTheReprojectionFunctor) {
  for (CameraModelKind kind : kAllModels) {
    const CameraRig rig = ringRig(4, kind);
    std::mt19937 rng(5);
    std::normal_distribution<double> noise(0.0, 2.0);
    const Eigen::Vector3d truth(0.2, -0.1, 1.3);
    std::vector<Eigen::Vector3d> raw = observe(rig, truth);
    const double weights[] = {0.9, 0.5, 0.8, 0.7};
    for (int c = 0; c < 4; ++c) raw[c] += Eigen::Vector3d(noise(rng), noise(rng), 0.0), raw[c].z() = weights[c];
    raw[1].head<2>() += Eigen::Vector2d(20.0, 0.0);
    const Eigen::Vector3d start = truth + Eigen::Vector3d(0.02, 0.02, -0.02);
    RefineOptions options;
    options.loss = ReprojectionLoss::kHuber;
    options.loss_scale = 4.0;
    const RefinedPoint refined = refinePoint(rig, raw, start, options);
    ASSERT_TRUE(refined.ok());

    double point[3] = {start.x(), start.y(), start.z()};
    std::vector<std::array<double, 6>> poses;
    std::vector<std::vector<double>> intrinsics;
    for (const Camera& camera : rig) {
      poses.push_back(mmc::costs::poseBlockFromIsometry(camera.cameraFromWorld()));
      intrinsics.push_back(camera.parameters());
    }
    ceres::Problem problem;
    for (int c = 0; c < 4; ++c) {
      ceres::CostFunction* cost = mmc::visitCameraModel(rig[c].kind(), [&](auto model) {
        return mmc::costs::ReprojectionError<decltype(model)>::Create(raw[c].head<2>());
      });
      problem.AddResidualBlock(cost, new ceres::ScaledLoss(new ceres::HuberLoss(4.0), raw[c].z(), ceres::TAKE_OWNERSHIP),
                               poses[c].data(), intrinsics[c].data(), point);
      problem.SetParameterBlockConstant(poses[c].data());
      problem.SetParameterBlockConstant(intrinsics[c].data());
    }
    ceres::Solver::Options solver_options;
    solver_options.function_tolerance = 1e-16;
    solver_options.gradient_tolerance = 1e-16;
    solver_options.parameter_tolerance = 1e-14;
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options, &problem, &summary);
    EXPECT_LT((refined.point_in_world - Eigen::Vector3d(point[0], point[1], point[2])).norm(), 1e-8)
        << mmc::cameraModelName(kind) << "\n" << summary.BriefReport();
    // Ceres' cost is 1/2 sum w rho; ours is sum w rho.
    EXPECT_NEAR(refined.final_cost, 2.0 * summary.final_cost, 1e-9 * refined.final_cost);
  }
}

TEST(TriangulationRefine, NeedsTwoViewsInFrontAndAFiniteStart) {
  const CameraRig rig = ringRig(4);
  const Eigen::Vector3d truth(0.0, 0.0, 1.0);
  std::vector<Eigen::Vector3d> raw = observe(rig, truth);
  raw[1].z() = 0.0;
  raw[2] = {kNaN, kNaN, 0.0};
  raw[3].z() = kNaN;
  const RefinedPoint one = refinePoint(rig, raw, truth);
  EXPECT_EQ(one.status, TriangulationStatus::kTooFewViews);
  EXPECT_EQ(one.num_views, 1);
  EXPECT_EQ(refinePoint(rig, observe(rig, truth), Eigen::Vector3d(kNaN, 0, 0)).status,
            TriangulationStatus::kDegenerate);
  // A start behind every camera (far outside the ring, on the other side of each): no view can be used.
  const Eigen::Vector3d behind = rig[0].centerInWorld() + 3.0 * (rig[0].centerInWorld() - truth);
  const RefinedPoint lost = refinePoint(rig, observe(rig, truth), behind);
  EXPECT_LT(lost.num_views, 4);
}

TEST(TriangulationRefine, RefinesWholeTrajectoriesInPlace) {
  const CameraRig rig = ringRig(5, CameraModelKind::BrownConradyK1);
  const std::vector<Eigen::Vector3d> truth = randomPoints(2 * 3, 17);
  mmc::Detections detections(2, rig.names(), {"a", "b", "c"}, 60.0);
  std::mt19937 rng(8);
  std::normal_distribution<double> noise(0.0, 1.0);
  for (int f = 0; f < 2; ++f) {
    for (int c = 0; c < 5; ++c) {
      for (int k = 0; k < 3; ++k) {
        Eigen::Vector2d uv;
        ASSERT_TRUE(rig[c].project(truth[f * 3 + k], uv));
        detections.set(f, c, k, uv.x() + noise(rng), uv.y() + noise(rng), 0.8);
      }
    }
  }
  TriangulationOptions options;
  options.method = TriangulationMethod::kDlt;
  mmc::MarkerTrajectories markers = triangulate(rig, detections, options);
  markers.point(1, 2).setConstant(kNaN);
  const mmc::MarkerTrajectories before = markers;
  std::vector<TriangulationStatus> statuses;
  int calls = 0;
  refineTrajectories(rig, detections, markers, {}, [&](int, int) { ++calls; }, &statuses);
  EXPECT_EQ(calls, 2);
  for (int f = 0; f < 2; ++f) {
    for (int k = 0; k < 3; ++k) {
      if (f == 1 && k == 2) {
        EXPECT_TRUE(markers.point(f, k).array().isNaN().all());
        EXPECT_EQ(statuses[f * 3 + k], TriangulationStatus::kTooFewViews);
        continue;
      }
      EXPECT_EQ(statuses[f * 3 + k], TriangulationStatus::kOk);
      EXPECT_GT((markers.point(f, k) - before.point(f, k)).norm(), 0.0);
      EXPECT_LT((markers.point(f, k) - truth[f * 3 + k]).norm(), 0.01);
    }
  }
}

// --- TTA confidence ----------------------------------------------------------------------------------------------

TEST(TtaConfidence, NoiseIsTheRmsDistanceToTheMean) {
  EXPECT_DOUBLE_EQ(augmentationNoise(std::vector<Eigen::Vector3d>{{0.1, 0, 0}, {-0.1, 0, 0}}), 0.1);
  EXPECT_EQ(augmentationNoise(std::vector<Eigen::Vector3d>{{1, 2, 3}}), 0.0);
  EXPECT_TRUE(std::isnan(augmentationNoise(std::vector<Eigen::Vector3d>{})));
  EXPECT_TRUE(std::isnan(augmentationNoise(std::vector<Eigen::Vector3d>{{1, 2, 3}, {kNaN, 0, 0}})));
  // Equal to the norm of the per-axis population standard deviations.
  std::mt19937 rng(4);
  std::normal_distribution<double> noise(0.0, 0.05);
  std::vector<Eigen::Vector3d> estimates;
  for (int k = 0; k < 10; ++k) estimates.emplace_back(1.0 + noise(rng), 2.0 + 2.0 * noise(rng), 3.0 + noise(rng));
  Eigen::Vector3d mean = Eigen::Vector3d::Zero(), variance = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& e : estimates) mean += e / 10.0;
  for (const Eigen::Vector3d& e : estimates) variance += (e - mean).cwiseAbs2() / 10.0;
  EXPECT_NEAR(augmentationNoise(estimates), variance.cwiseSqrt().norm(), 1e-15);
}

TEST(TtaConfidence, LogisticOfTheNoiseAsThePipeline) {
  EXPECT_DOUBLE_EQ(confidenceFromNoise(0.200), 0.5);
  EXPECT_NEAR(confidenceFromNoise(0.150), 1.0 / (1.0 + std::exp(-1.0)), 1e-15);
  EXPECT_NEAR(confidenceFromNoise(0.250), 1.0 / (1.0 + std::exp(1.0)), 1e-15);
  EXPECT_NEAR(confidenceFromNoise(0.0), 1.0 / (1.0 + std::exp(-4.0)), 1e-15);
  EXPECT_LT(confidenceFromNoise(1.0), 1e-6);
  EXPECT_EQ(confidenceFromNoise(kNaN), 0.0);
  for (double sigma = 0.0; sigma < 0.5; sigma += 0.01) {
    EXPECT_GT(confidenceFromNoise(sigma), confidenceFromNoise(sigma + 0.01));
  }
}

TEST(TtaConfidence, ScaleAlignmentAndOutsideTheImage) {
  // Poses that differ only by an overall scale (what the alignment removes) have no noise once aligned.
  AugmentedPose pose(3, 3);
  pose << 0.1, 0.2, 3.0, -0.2, 0.1, 3.2, 0.0, -0.3, 2.9;
  const std::vector<AugmentedPose> scaled = {pose, 1.05 * pose, 0.97 * pose};
  for (double sigma : poseAugmentationNoise(scaled, true)) EXPECT_LT(sigma, 1e-12);
  for (double sigma : poseAugmentationNoise(scaled, false)) EXPECT_GT(sigma, 0.01);
  // A joint whose estimates scatter by 20 cm RMS has confidence 0.5.
  std::vector<AugmentedPose> jittered(2, pose);
  jittered[0](1, 0) += 0.2;
  jittered[1](1, 0) -= 0.2;
  const std::vector<double> unaligned = poseAugmentationNoise(jittered, false);
  EXPECT_NEAR(unaligned[1], 0.2, 1e-12);
  EXPECT_EQ(unaligned[0], 0.0);
  Eigen::Matrix<double, Eigen::Dynamic, 2> uv(3, 2);
  uv << 100.0, 200.0, 640.0, 360.0, 1280.0, 10.0;  // the last is on the right border of a 1280-wide image: outside
  TtaConfidenceOptions options;
  options.scale_align = false;
  const std::vector<double> confidence = ttaKeypointConfidence(jittered, uv, 1280, 720, options);
  EXPECT_NEAR(confidence[0], confidenceFromNoise(0.0), 1e-15);
  EXPECT_NEAR(confidence[1], 0.5, 1e-12);
  EXPECT_EQ(confidence[2], 0.0);
  EXPECT_FALSE(insideImage(0.0, 10.0, 1280, 720));
  EXPECT_FALSE(insideImage(10.0, 720.0, 1280, 720));
  EXPECT_FALSE(insideImage(kNaN, 10.0, 1280, 720));
  EXPECT_TRUE(insideImage(0.5, 719.5, 1280, 720));
  EXPECT_THROW(ttaKeypointConfidence(jittered, uv.topRows(2), 1280, 720), mmc::Error);
}

// --- subject selection -------------------------------------------------------------------------------------------

/// A synthetic person: `num_keypoints` points of a body-sized cloud around `root`.
std::vector<Eigen::Vector3d> body(const Eigen::Vector3d& root, int num_keypoints, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> xy(-0.25, 0.25), z(-0.9, 0.9);
  std::vector<Eigen::Vector3d> points;
  for (int k = 0; k < num_keypoints; ++k) points.push_back(root + Eigen::Vector3d(xy(rng), xy(rng), z(rng)));
  return points;
}

mmc::PeopleDetections::Person detect(const Camera& camera, const std::vector<Eigen::Vector3d>& points,
                                     std::mt19937& rng) {
  std::normal_distribution<double> noise(0.0, 1.5);
  std::uniform_real_distribution<double> confidence(0.5, 1.0);
  mmc::PeopleDetections::Person person(points.size(), 3);
  for (std::size_t k = 0; k < points.size(); ++k) {
    Eigen::Vector2d uv;
    if (!camera.project(points[k], uv)) {
      person.row(k) << kNaN, kNaN, 0.0;
      continue;
    }
    person.row(k) << uv.x() + noise(rng), uv.y() + noise(rng), confidence(rng);
  }
  return person;
}

TEST(SubjectSelection, PicksThePersonConsistentAcrossViewsAndKeepsTheTrack) {
  const CameraRig rig = ringRig(4, CameraModelKind::BrownConrady);
  const int kFrames = 40, kKeypoints = 20;
  const std::vector<Eigen::Vector3d> shape = body(Eigen::Vector3d::Zero(), kKeypoints, 3);
  const std::vector<Eigen::Vector3d> other_shape = body(Eigen::Vector3d::Zero(), kKeypoints, 4);
  mmc::PeopleDetections people;
  people.camera_names = rig.names();
  for (int k = 0; k < kKeypoints; ++k) people.keypoint_names.push_back("k" + std::to_string(k));
  people.fps = 60.0;
  std::mt19937 rng(99);
  std::vector<std::vector<int>> subject_index(kFrames, std::vector<int>(4, -1));
  for (int f = 0; f < kFrames; ++f) {
    const Eigen::Vector3d subject_root(-0.4 + 0.02 * f, 0.1, 1.0);  // walking at 1.2 m/s
    const Eigen::Vector3d bystander_root(0.6, -0.5 - 0.01 * f, 1.0);
    std::vector<Eigen::Vector3d> subject, bystander;
    for (const Eigen::Vector3d& p : shape) subject.push_back(subject_root + p);
    for (const Eigen::Vector3d& p : other_shape) bystander.push_back(bystander_root + p);
    people.people.emplace_back(4);
    for (int c = 0; c < 4; ++c) {
      std::vector<mmc::PeopleDetections::Person>& seen = people.people[f][c];
      const bool subject_visible = !(c == 2 && f >= 10 && f < 13);  // occluded in one view for three frames
      if (subject_visible) seen.push_back(detect(rig[c], subject, rng));
      if (c < 2) seen.push_back(detect(rig[c], bystander, rng));  // a bystander seen by two views
      if (c == 0) {                                                // and a false detection in one
        mmc::PeopleDetections::Person ghost = detect(rig[c], subject, rng);
        ghost.col(0).array() += 250.0;
        seen.push_back(ghost);
      }
      // Shuffle, remembering where the subject went.
      std::vector<int> order(seen.size());
      for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
      std::shuffle(order.begin(), order.end(), rng);
      std::vector<mmc::PeopleDetections::Person> shuffled;
      for (std::size_t i = 0; i < order.size(); ++i) {
        shuffled.push_back(seen[order[i]]);
        if (subject_visible && order[i] == 0) subject_index[f][c] = static_cast<int>(i);
      }
      seen = shuffled;
    }
  }
  int calls = 0;
  const SubjectSelection selection = selectSubject(rig, people, {}, [&](int, int) { ++calls; });
  EXPECT_EQ(calls, kFrames);
  ASSERT_EQ(selection.detections.frames, kFrames);
  int tracked = 0;
  for (int f = 0; f < kFrames; ++f) {
    tracked += selection.tracked[f];
    for (int c = 0; c < 4; ++c) {
      EXPECT_EQ(selection.person(f, c), subject_index[f][c]) << "frame " << f << " camera " << c;
      if (subject_index[f][c] < 0) {
        EXPECT_TRUE(std::isnan(selection.detections.u(f, c, 0)));
        continue;
      }
      EXPECT_EQ(selection.detections.u(f, c, 3), people.people[f][c][subject_index[f][c]](3, 0));
      EXPECT_LT(selection.error_px[f * 4 + c], 5.0);
    }
  }
  EXPECT_FALSE(selection.tracked[0]);  // the first frame searches, the others follow the track
  EXPECT_EQ(tracked, kFrames - 1);
}

TEST(SubjectSelection, StaysWithTheSamePersonWhenTwoAreSeenByEveryView) {
  const CameraRig rig = ringRig(5);
  const int kFrames = 30, kKeypoints = 15;
  const std::vector<Eigen::Vector3d> shape = body(Eigen::Vector3d::Zero(), kKeypoints, 5);
  mmc::PeopleDetections people;
  people.camera_names = rig.names();
  for (int k = 0; k < kKeypoints; ++k) people.keypoint_names.push_back("k" + std::to_string(k));
  people.fps = 30.0;
  std::mt19937 rng(7);
  // Two people walk towards each other and pass 0.5 m apart; the first frame's choice must be kept.
  std::vector<std::vector<int>> first_person(kFrames, std::vector<int>(5));
  for (int f = 0; f < kFrames; ++f) {
    const Eigen::Vector3d a(-0.6 + 0.04 * f, 0.25, 1.0), b(0.6 - 0.04 * f, -0.25, 1.0);
    people.people.emplace_back(5);
    for (int c = 0; c < 5; ++c) {
      std::vector<Eigen::Vector3d> pa, pb;
      for (const Eigen::Vector3d& p : shape) pa.push_back(a + p), pb.push_back(b + p);
      const bool swap = std::uniform_int_distribution<int>(0, 1)(rng) == 1;
      people.people[f][c].push_back(detect(rig[c], swap ? pb : pa, rng));
      people.people[f][c].push_back(detect(rig[c], swap ? pa : pb, rng));
      first_person[f][c] = swap ? 1 : 0;
    }
  }
  const SubjectSelection selection = selectSubject(rig, people);
  const bool is_a = selection.person(0, 0) == first_person[0][0];
  for (int f = 0; f < kFrames; ++f) {
    for (int c = 0; c < 5; ++c) {
      EXPECT_EQ(selection.person(f, c), is_a ? first_person[f][c] : 1 - first_person[f][c]) << f << " " << c;
    }
  }
}

TEST(SubjectSelection, RejectsUnknownCamerasAndWrongKeypointCounts) {
  const CameraRig rig = ringRig(2);
  mmc::PeopleDetections people;
  people.camera_names = {"cam0", "nowhere"};
  people.keypoint_names = {"a", "b"};
  people.people.assign(1, std::vector<std::vector<mmc::PeopleDetections::Person>>(2));
  EXPECT_THROW(selectSubject(rig, people), mmc::Error);
  people.camera_names = {"cam0", "cam1"};
  people.people[0][1].push_back(mmc::PeopleDetections::Person::Zero(3, 3));
  EXPECT_THROW(selectSubject(rig, people), mmc::Error);
  people.people[0][1].clear();
  const SubjectSelection nobody = selectSubject(rig, people);
  EXPECT_EQ(nobody.person(0, 0), -1);
  EXPECT_EQ(nobody.person(0, 1), -1);
}

// --- real data: caliscope ChArUco corners ------------------------------------------------------------------------

const std::string kCaliscope = kData + "caliscope-charuco/tests/sessions/post_optimization/";

/// The rows of a CSV file with a header: column name -> index, then the values as strings.
struct Csv {
  std::map<std::string, int> columns;
  std::vector<std::vector<std::string>> rows;
  double number(std::size_t row, const std::string& column) const {
    const std::string& text = rows[row][columns.at(column)];
    return text.empty() ? kNaN : std::stod(text);
  }
};

Csv readCsv(const std::string& file) {
  std::ifstream in(file);
  EXPECT_TRUE(in) << file;
  Csv csv;
  std::string line;
  const auto split = [](std::string text) {  // caliscope writes CRLF line ends
    if (!text.empty() && text.back() == '\r') text.pop_back();
    std::vector<std::string> fields;
    std::stringstream stream(text);
    std::string field;
    while (std::getline(stream, field, ',')) fields.push_back(field);
    if (!text.empty() && text.back() == ',') fields.emplace_back();
    return fields;
  };
  if (!std::getline(in, line)) return csv;
  const std::vector<std::string> header = split(line);
  for (std::size_t i = 0; i < header.size(); ++i) csv.columns[header[i]] = static_cast<int>(i);
  while (std::getline(in, line)) {
    if (line.empty() || line == "\r") continue;
    std::vector<std::string> fields = split(line);
    fields.resize(header.size());
    csv.rows.push_back(std::move(fields));
  }
  return csv;
}

/// caliscope's 2D ChArUco corners as (sync_index, corner id) -> per-camera (u, v, 1), and each corner's position on
/// the board (m).
struct CharucoObservations {
  std::map<std::pair<int, int>, std::vector<Eigen::Vector3d>> views;
  std::map<int, Eigen::Vector3d> corner_on_board;
};

CharucoObservations readCharuco(const CameraRig& rig) {
  const Csv csv = readCsv(kCaliscope + "calibration/extrinsic/CHARUCO/xy_CHARUCO.csv");
  CharucoObservations observations;
  for (std::size_t r = 0; r < csv.rows.size(); ++r) {
    const int sync = static_cast<int>(csv.number(r, "sync_index"));
    const int corner = static_cast<int>(csv.number(r, "keypoint_id"));
    const std::size_t camera = *rig.indexOf("cam_" + csv.rows[r][csv.columns.at("cam_id")]);
    auto& views = observations.views[{sync, corner}];
    if (views.empty()) views.assign(rig.size(), Eigen::Vector3d(kNaN, kNaN, 0.0));
    views[camera] = {csv.number(r, "img_loc_x"), csv.number(r, "img_loc_y"), 1.0};
    observations.corner_on_board[corner] = {csv.number(r, "obj_loc_x"), csv.number(r, "obj_loc_y"),
                                            csv.number(r, "obj_loc_z")};
  }
  return observations;
}

TEST(TriangulationRealData, CaliscopeCharucoCornerDistancesMatchTheBoard) {
  const CameraRig rig = mmc::io::readCalibrationToml(kCaliscope + "camera_array.toml");
  ASSERT_EQ(rig.size(), 4u);
  const CharucoObservations observations = readCharuco(rig);
  EXPECT_EQ(observations.views.size(), 660u);  // xyz_CHARUCO.csv has 660 points: each seen by two cameras or more
  const std::vector<ProjectionMatrix> projections = projectionMatrices(rig);

  // caliscope's own 3D points.
  const Csv theirs = readCsv(kCaliscope + "calibration/extrinsic/CHARUCO/xyz_CHARUCO.csv");
  std::map<std::pair<int, int>, Eigen::Vector3d> caliscope_points;
  for (std::size_t r = 0; r < theirs.rows.size(); ++r) {
    caliscope_points[{static_cast<int>(theirs.number(r, "sync_index")),
                      static_cast<int>(theirs.number(r, "keypoint_id"))}] = {
        theirs.number(r, "x_coord"), theirs.number(r, "y_coord"), theirs.number(r, "z_coord")};
  }

  for (TriangulationMethod method : {TriangulationMethod::kDlt, TriangulationMethod::kRobust}) {
    std::map<int, std::vector<std::pair<int, Eigen::Vector3d>>> frames;  // sync_index -> (corner, point)
    std::vector<double> to_caliscope;
    int seen_twice = 0;
    for (const auto& [key, raw] : observations.views) {
      const std::vector<ViewObservation> views = undistortAll(rig, raw);
      const TriangulatedPoint point = method == TriangulationMethod::kDlt
                                          ? triangulateDlt(projections, views)
                                          : triangulateRobust(projections, views);
      const int num_seen = static_cast<int>(std::count_if(raw.begin(), raw.end(),
                                                          [](const Eigen::Vector3d& o) { return o.z() > 0.0; }));
      if (num_seen < 2) {
        EXPECT_EQ(point.status, TriangulationStatus::kTooFewViews);
        continue;
      }
      ++seen_twice;
      ASSERT_TRUE(point.ok());
      frames[key.first].emplace_back(key.second, point.point_in_world);
      const auto found = caliscope_points.find(key);
      if (found != caliscope_points.end()) to_caliscope.push_back((point.point_in_world - found->second).norm());
    }
    std::vector<double> distance_errors;
    for (const auto& [sync, corners] : frames) {
      for (std::size_t i = 0; i < corners.size(); ++i) {
        for (std::size_t j = i + 1; j < corners.size(); ++j) {
          const double truth = (observations.corner_on_board.at(corners[i].first) -
                                observations.corner_on_board.at(corners[j].first)).norm();
          const double measured = (corners[i].second - corners[j].second).norm();
          distance_errors.push_back(std::abs(measured - truth));
        }
      }
    }
    const char* name = method == TriangulationMethod::kDlt ? "dlt" : "robust";
    const double median_distance_error = median(distance_errors);
    const double median_to_caliscope = median(to_caliscope);
    EXPECT_EQ(seen_twice, 660) << name;
    EXPECT_EQ(to_caliscope.size(), 660u) << name;
    EXPECT_LE(median_distance_error, 1e-3) << name;
    EXPECT_LT(median_to_caliscope, 1.5e-3) << name;
    RecordProperty(std::string(name) + "_median_distance_error_mm", std::to_string(1e3 * median_distance_error));
    RecordProperty(std::string(name) + "_median_to_caliscope_mm", std::to_string(1e3 * median_to_caliscope));
    std::printf("caliscope ChArUco (%s): %zu corner pairs, median |distance error| %.3f mm (95th percentile %.3f mm); "
                "median distance to caliscope's xyz %.3f mm\n",
                name, distance_errors.size(), 1e3 * median_distance_error,
                1e3 * [&] { std::vector<double> e = distance_errors; std::sort(e.begin(), e.end());
                            return e[static_cast<std::size_t>(0.95 * (e.size() - 1))]; }(),
                1e3 * median_to_caliscope);
  }
}

// --- real data: the Pose2Sim demo -----------------------------------------------------------------------------------

const std::string kPose2SimSession = kData + "pose2sim-demo/demo_dde50b4/Pose2Sim/Demo/S00_Demo_Session/";
const std::string kPose2SimParticipant = kPose2SimSession + "S00_P00_Participant/";

/// The demo's BODY_25B detections of a trial, with the camera folders (cam1..cam4) named as the calibration's
/// cameras (cam_01..cam_04), which Pose2Sim pairs by order.
mmc::PeopleDetections pose2simPeople(const CameraRig& rig, const std::string& trial) {
  const mmc::KeypointSet body25b =
      mmc::io::readKeypointSet(std::string(MMC_SOURCE_DIR) + "/models/keypoints/body25b.toml");
  mmc::PeopleDetections people = mmc::io::readOpenPoseSession(kPose2SimParticipant + trial + "/pose", body25b, 60.0);
  EXPECT_EQ(people.camera_names, (std::vector<std::string>{"cam1", "cam2", "cam3", "cam4"}));
  people.camera_names = rig.names();
  return people;
}

/// Pose2Sim's .trc of a trial in mmc's world frame. The demo's .trc is Y-up with X_trc = Y_world, Y_trc = Z_world,
/// Z_trc = X_world (a cyclic permutation, not OpenSim's rotation), so it is read as it is and permuted here.
mmc::MarkerTrajectories pose2simTrc(const std::string& file) {
  mmc::MarkerTrajectories trc = mmc::io::readTrc(file);
  for (int f = 0; f < trc.frames; ++f) {
    for (int m = 0; m < trc.numMarkers(); ++m) {
      const Eigen::Vector3d p = trc.point(f, m);
      trc.point(f, m) = Eigen::Vector3d(p.z(), p.x(), p.y());
    }
  }
  return trc;
}

/// Pose2Sim's acceptance test of a triangulated point: the mean reprojection error (px) over the views with a
/// likelihood >= 0.3 (the detections are those the point was triangulated from).
double meanReprojectionErrorPx(const CameraRig& rig, const mmc::Detections& detections,
                               const mmc::MarkerTrajectories& markers, int frame, int keypoint) {
  double sum = 0.0;
  int count = 0;
  for (int c = 0; c < detections.numCameras(); ++c) {
    if (!(detections.confidence(frame, c, keypoint) >= 0.3)) continue;
    Eigen::Vector2d uv;
    if (!rig.camera(detections.camera_names[c]).project(Eigen::Vector3d(markers.point(frame, keypoint)), uv)) continue;
    sum += (uv - Eigen::Vector2d(detections.u(frame, c, keypoint), detections.v(frame, c, keypoint))).norm();
    ++count;
  }
  return count > 0 ? sum / count : kNaN;
}

/// Distances between our points and Pose2Sim's, marker by marker (matched by name) and frame by frame; with
/// `accept`, only the points for which accept(frame, keypoint) holds.
std::vector<double> distancesToPose2Sim(const mmc::MarkerTrajectories& ours, const mmc::MarkerTrajectories& theirs,
                                        int* missing_ours = nullptr,
                                        const std::function<bool(int, int)>& accept = {}) {
  EXPECT_EQ(ours.frames, theirs.frames);
  std::vector<double> distances;
  int missing = 0;
  for (int m = 0; m < theirs.numMarkers(); ++m) {
    const auto found = std::find(ours.marker_names.begin(), ours.marker_names.end(), theirs.marker_names[m]);
    EXPECT_NE(found, ours.marker_names.end()) << theirs.marker_names[m];
    if (found == ours.marker_names.end()) continue;
    const int k = static_cast<int>(found - ours.marker_names.begin());
    for (int f = 0; f < std::min(ours.frames, theirs.frames); ++f) {
      if (!theirs.point(f, m).allFinite()) continue;
      if (!ours.point(f, k).allFinite()) {
        ++missing;
        continue;
      }
      if (accept && !accept(f, k)) continue;
      distances.push_back((ours.point(f, k) - theirs.point(f, m)).norm());
    }
  }
  if (missing_ours) *missing_ours = missing;
  return distances;
}

TEST(TriangulationRealData, Pose2SimStaticTrialDltMatchesPose2SimTrc) {
  const CameraRig rig = mmc::io::readCalibrationToml(kPose2SimSession + "S00_Calibration/Calib_qualisys.toml");
  ASSERT_EQ(rig.size(), 4u);
  const mmc::PeopleDetections people = pose2simPeople(rig, "S00_P00_T00_StaticTrial");
  const SubjectSelection subject = selectSubject(rig, people);
  TriangulationOptions options;
  options.method = TriangulationMethod::kDlt;
  options.dlt.min_weight = 0.3;  // Pose2Sim's likelihood_threshold in this demo's Config.toml
  const mmc::MarkerTrajectories ours = triangulate(rig, subject.detections, options);
  const mmc::MarkerTrajectories theirs = pose2simTrc(
      kPose2SimParticipant + "S00_P00_T00_StaticTrial/pose-3d/S00_P00_T00_StaticTrial_0-12.trc");
  ASSERT_EQ(theirs.numMarkers(), 21);
  int missing = 0;
  const std::vector<double> distances = distancesToPose2Sim(ours, theirs, &missing);
  EXPECT_EQ(missing, 0);
  ASSERT_EQ(distances.size(), 12u * 21u);
  const double median_distance = median(distances);
  EXPECT_LE(median_distance, 0.5e-3);
  // With the reprojection gate (the default, 15 px as this demo's Config.toml) the views Pose2Sim excluded are
  // excluded here too: without it, the points Pose2Sim triangulated from fewer views were up to 68 mm off.
  EXPECT_LT(percentile(distances, 1.0), 0.5e-3);
  RecordProperty("median_to_pose2sim_mm", std::to_string(1e3 * median_distance));
  std::printf("Pose2Sim Static trial, DLT (gated) vs Pose2Sim's .trc: median %.3f mm, 90th percentile %.3f mm, max "
              "%.3f mm (%zu points)\n",
              1e3 * median_distance, 1e3 * percentile(distances, 0.9), 1e3 * percentile(distances, 1.0),
              distances.size());
}

TEST(TriangulationRealData, Pose2SimBalancingTrialPicksTheSubject) {
  const CameraRig rig = mmc::io::readCalibrationToml(kPose2SimSession + "S00_Calibration/Calib_qualisys.toml");
  const mmc::PeopleDetections people = pose2simPeople(rig, "S00_P00_T01_BalancingTrial");
  int crowded_views = 0;
  for (int f = 0; f < people.frames(); ++f) {
    for (int c = 0; c < people.numCameras(); ++c) crowded_views += people.people[f][c].size() >= 2;
  }
  EXPECT_GT(crowded_views, 0);
  const SubjectSelection subject = selectSubject(rig, people);
  TriangulationOptions options;
  options.method = TriangulationMethod::kDlt;
  options.dlt.min_weight = 0.3;
  options.max_reprojection_error_px = 0.0;  // the DLT of all views (the gate: the next test)
  const mmc::MarkerTrajectories ours = triangulate(rig, subject.detections, options);
  const mmc::MarkerTrajectories theirs = pose2simTrc(
      kPose2SimParticipant + "S00_P00_T01_BalancingTrial/pose-3d/S00_P00_T01_BalancingTrial_0-100.trc");
  int missing = 0;
  const std::vector<double> distances = distancesToPose2Sim(ours, theirs, &missing);
  // In the views with 2-3 people, the person picked is the one whose triangulation is Pose2Sim's subject: any other
  // choice would put points metres away.
  int picked_in_crowded = 0;
  for (int f = 0; f < people.frames(); ++f) {
    for (int c = 0; c < people.numCameras(); ++c) {
      if (people.people[f][c].size() >= 2) picked_in_crowded += subject.person(f, c) >= 0;
    }
  }
  // Pose2Sim keeps a point triangulated from all its views when their mean reprojection error is <= 15 px; above
  // that it drops views (camera-subset exclusion) or, with two views left, the point (then interpolates the gap).
  // Where it kept all views, the points must be the same; the others differ by design.
  const auto kept_by_pose2sim = [&](int f, int k) {
    return meanReprojectionErrorPx(rig, subject.detections, ours, f, k) <= 15.0;
  };
  const std::vector<double> same_views = distancesToPose2Sim(ours, theirs, nullptr, kept_by_pose2sim);
  const double median_distance = median(distances);
  EXPECT_EQ(picked_in_crowded, crowded_views);
  EXPECT_EQ(missing, 0);
  EXPECT_LE(median_distance, 0.5e-3);
  EXPECT_GT(same_views.size(), distances.size() / 2);
  EXPECT_LE(median(same_views), 0.5e-3);
  EXPECT_LT(percentile(same_views, 0.95), 1e-3);
  std::printf("Pose2Sim Balancing trial: %d views with 2-3 people, subject picked in %d; vs Pose2Sim's .trc: median "
              "%.3f mm over all %zu points (95th percentile %.1f mm: views Pose2Sim excluded); over the %zu points "
              "whose views Pose2Sim kept (mean reprojection <= 15 px): median %.3f mm, 95th percentile %.3f mm\n",
              crowded_views, picked_in_crowded, 1e3 * median_distance, distances.size(),
              1e3 * percentile(distances, 0.95), same_views.size(), 1e3 * median(same_views),
              1e3 * percentile(same_views, 0.95));
}


TEST(TriangulationRealData, Pose2SimBalancingTrialReprojectionGate) {
  // The gate on real detections (BODY_25B, 4 cameras, 1088 x 1920), at this demo's reproj_error_threshold_
  // triangulation of 15 px: what it removes and how the points compare with Pose2Sim's .trc, which excludes views
  // by trying camera subsets and fills the points it gives up (short gaps) by cubic interpolation.
  const CameraRig rig = mmc::io::readCalibrationToml(kPose2SimSession + "S00_Calibration/Calib_qualisys.toml");
  const SubjectSelection subject = selectSubject(rig, pose2simPeople(rig, "S00_P00_T01_BalancingTrial"));
  const mmc::Detections& detections = subject.detections;
  const mmc::MarkerTrajectories theirs = pose2simTrc(
      kPose2SimParticipant + "S00_P00_T01_BalancingTrial/pose-3d/S00_P00_T01_BalancingTrial_0-100.trc");
  const int num_keypoints = detections.numKeypoints();
  std::vector<int> theirs_index(num_keypoints, -1);
  for (int k = 0; k < num_keypoints; ++k) {
    const auto it = std::find(theirs.marker_names.begin(), theirs.marker_names.end(), detections.keypoint_names[k]);
    if (it != theirs.marker_names.end()) theirs_index[k] = static_cast<int>(it - theirs.marker_names.begin());
  }
  for (TriangulationMethod method : kBothMethods) {
    TriangulationOptions off = gateOptions(method, 0.0), on = gateOptions(method, 15.0);
    off.dlt.min_weight = on.dlt.min_weight = 0.3;  // Pose2Sim's likelihood_threshold here
    FrameTriangulator ungated(rig, detections.camera_names, off), gated(rig, detections.camera_names, on);
    mmc::MarkerTrajectories ours_off(detections.frames, detections.keypoint_names, detections.fps);
    mmc::MarkerTrajectories ours_on = ours_off;
    int triangulated = 0, corrected = 0, views_dropped = 0, rejected = 0, behind = 0;
    double worst_kept_error_px = 0.0, worst_ungated = 0.0;
    int worst_frame = -1, worst_keypoint = -1;
    TriangulatedPoint worst_gated;
    std::vector<ViewObservation> observations;
    std::vector<double> weights(detections.numCameras());
    for (int f = 0; f < detections.frames; ++f) {
      ungated.undistortFrame(detections, f, observations);
      for (int k = 0; k < num_keypoints; ++k) {
        const TriangulatedPoint a = ungated.triangulateKeypoint(observations, num_keypoints, k);
        const TriangulatedPoint b = gated.triangulateKeypoint(observations, num_keypoints, k, weights.data());
        ours_off.point(f, k) = a.point_in_world;
        ours_on.point(f, k) = b.point_in_world;
        if (!a.ok()) {
          EXPECT_EQ(b.status, a.status);
          continue;
        }
        ++triangulated;
        if (theirs_index[k] >= 0 && theirs.point(f, theirs_index[k]).allFinite()) {
          const double d = (a.point_in_world - theirs.point(f, theirs_index[k])).norm();
          if (d > worst_ungated) {
            worst_ungated = d, worst_frame = f, worst_keypoint = k;
            worst_gated = b;
          }
        }
        rejected += b.status == TriangulationStatus::kReprojectionError ||
                    b.status == TriangulationStatus::kPoorlyDetermined;
        behind += b.status == TriangulationStatus::kBehindCamera;
        if (!b.ok()) continue;
        corrected += b.dropped_views > 0;
        views_dropped += b.dropped_views;
        std::vector<Eigen::Vector3d> raw;
        for (int c = 0; c < detections.numCameras(); ++c) {
          raw.emplace_back(detections.u(f, c, k), detections.v(f, c, k), detections.confidence(f, c, k));
        }
        const double error_px = weightedReprojectionPx(rig, raw, gateWeights(method, weights), b.point_in_world);
        worst_kept_error_px = std::max(worst_kept_error_px, error_px);
      }
    }
    int missing_off = 0, missing_on = 0;
    const std::vector<double> d_off = distancesToPose2Sim(ours_off, theirs, &missing_off);
    const std::vector<double> d_on = distancesToPose2Sim(ours_on, theirs, &missing_on);
    const auto far_from_pose2sim = [](const std::vector<double>& d) {
      return std::count_if(d.begin(), d.end(), [](double x) { return x > 5e-3; });
    };
    EXPECT_LE(worst_kept_error_px, 15.0);
    EXPECT_LE(missing_on - missing_off, rejected + behind);  // some of them Pose2Sim gave up too (NaN in its .trc)
    EXPECT_GT(corrected, 0);
    EXPECT_GT(percentile(d_off, 1.0), 1.5) << methodName(method);  // metres without the gate
    if (method == TriangulationMethod::kDlt) {
      // The DLT with the gate excludes the views Pose2Sim excludes: all but a few points within a millimetre. The
      // others: Pose2Sim's exhaustive subset search kept another pair than the greedy removal (both pass), or its
      // person association had left out a camera for the frame.
      EXPECT_LT(percentile(d_on, 0.99), 1e-3);
      EXPECT_LT(far_from_pose2sim(d_on), 25);
      EXPECT_LT(percentile(d_on, 1.0), 0.3);
    } else {
      // The robust method uses other views (confidence > 0.5, unweighted) and differs from Pose2Sim's by millimetres;
      // the largest differences left are two views that agree with each other (a wrong detection along the other's
      // epipolar line, which no reprojection test sees), where Pose2Sim used views of confidence 0.3-0.5 instead.
      EXPECT_LT(percentile(d_on, 1.0), 0.3);
    }
    std::printf("Pose2Sim Balancing, gate at 15 px (%s): of %d points, %d kept after dropping %d views, %d rejected "
                "(%d behind a camera); largest mean reprojection error kept %.1f px; vs Pose2Sim's .trc: max "
                "%.0f mm ungated, %.0f mm gated; more than 5 mm off: %ld ungated, %ld gated (gated median %.3f mm, "
                "99th percentile %.3f mm)\n",
                methodName(method), triangulated, corrected, views_dropped, rejected + behind, behind,
                worst_kept_error_px, 1e3 * percentile(d_off, 1.0), 1e3 * percentile(d_on, 1.0),
                static_cast<long>(far_from_pose2sim(d_off)), static_cast<long>(far_from_pose2sim(d_on)),
                1e3 * median(d_on), 1e3 * percentile(d_on, 0.99));
    const Eigen::Vector3d worst_theirs = theirs.point(worst_frame, theirs_index[worst_keypoint]);
    const double worst_now = worst_gated.ok() ? 1e3 * (worst_gated.point_in_world - worst_theirs).norm() : kNaN;
    std::printf("  the point farthest from Pose2Sim's without the gate: %s, frame %d, %.0f mm; gated: %s, %d views "
                "dropped, %.1f mm\n",
                detections.keypoint_names[worst_keypoint].c_str(), worst_frame, 1e3 * worst_ungated,
                statusName(worst_gated.status), worst_gated.dropped_views, worst_now);
  }
}

}  // namespace
