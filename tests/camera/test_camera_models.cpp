// Camera models and Camera against OpenCV (projection, undistortion, Rodrigues), autodiff and finite differences.
#include <gtest/gtest.h>

#include <mmc/camera/camera.hpp>
#include <mmc/camera/camera_models.hpp>

#include <ceres/jet.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

using Jet3 = ceres::Jet<double, 3>;

// Every templated function compiles for double, float and ceres::Jet, whether or not a test calls it.
#define MMC_INSTANTIATE_MODEL(Model, N)                                                                    \
  template struct mmc::detail::PinholeModel<mmc::Model, N>;                                                \
  template bool mmc::detail::PinholeModel<mmc::Model, N>::project<double>(const double*, const double*,   \
                                                                          double*);                        \
  template bool mmc::detail::PinholeModel<mmc::Model, N>::project<float>(const float*, const float*,      \
                                                                         float*);                          \
  template bool mmc::detail::PinholeModel<mmc::Model, N>::project<Jet3>(const Jet3*, const Jet3*, Jet3*); \
  template void mmc::Model::distort<double>(const double*, const double*, double*);                       \
  template void mmc::Model::distort<float>(const float*, const float*, float*);                           \
  template void mmc::Model::distort<Jet3>(const Jet3*, const Jet3*, Jet3*);
MMC_INSTANTIATE_MODEL(BrownConrady, 5)
MMC_INSTANTIATE_MODEL(BrownConradyK1, 1)
MMC_INSTANTIATE_MODEL(Fisheye, 4)
#undef MMC_INSTANTIATE_MODEL
template bool mmc::Camera::project<double>(const Eigen::Matrix<double, 3, 1>&, Eigen::Matrix<double, 2, 1>&) const;
template bool mmc::Camera::project<float>(const Eigen::Matrix<float, 3, 1>&, Eigen::Matrix<float, 2, 1>&) const;
template bool mmc::Camera::project<Jet3>(const Eigen::Matrix<Jet3, 3, 1>&, Eigen::Matrix<Jet3, 2, 1>&) const;

namespace {

using mmc::BrownConrady;
using mmc::BrownConradyK1;
using mmc::Fisheye;

double uniform(std::mt19937& rng, double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }

/// Random intrinsics [fx, fy, cx, cy] of a plausible camera.
std::array<double, 4> randomIntrinsics(std::mt19937& rng) {
  const double fx = uniform(rng, 400.0, 2000.0);
  return {fx, fx * uniform(rng, 0.95, 1.05), uniform(rng, 300.0, 1000.0), uniform(rng, 200.0, 800.0)};
}

/// Random Brown-Conrady coefficients [k1, k2, p1, p2, k3] (k3 = 0 unless with_k3).
std::vector<double> randomBrownConrady(std::mt19937& rng, bool with_k3) {
  return {uniform(rng, -0.4, 0.4), uniform(rng, -0.2, 0.2), uniform(rng, -0.01, 0.01), uniform(rng, -0.01, 0.01),
          with_k3 ? uniform(rng, -0.1, 0.1) : 0.0};
}

std::vector<double> randomFisheye(std::mt19937& rng) {
  return {uniform(rng, -0.1, 0.1), uniform(rng, -0.05, 0.05), uniform(rng, -0.01, 0.01), uniform(rng, -0.01, 0.01)};
}

template <typename Model>
std::vector<double> parameterBlock(const std::array<double, 4>& intrinsics, const std::vector<double>& distortion) {
  std::vector<double> params(intrinsics.begin(), intrinsics.end());
  params.insert(params.end(), distortion.begin(), distortion.end());
  EXPECT_EQ(static_cast<int>(params.size()), Model::kNumParams);
  return params;
}

cv::Matx33d cvK(const std::array<double, 4>& k) { return {k[0], 0.0, k[2], 0.0, k[1], k[3], 0.0, 0.0, 1.0}; }

/// A point in front of the camera whose ray makes an angle theta with the optical axis, at depth z.
cv::Point3d pointAtAngle(std::mt19937& rng, double max_theta) {
  const double theta = uniform(rng, 0.0, max_theta);
  const double phi = uniform(rng, -M_PI, M_PI);
  const double z = uniform(rng, 0.3, 8.0);
  return {std::tan(theta) * std::cos(phi) * z, std::tan(theta) * std::sin(phi) * z, z};
}

/// A point whose normalised coordinates lie in [-extent, extent]^2.
cv::Point3d pointInField(std::mt19937& rng, double extent) {
  const double z = uniform(rng, 0.3, 8.0);
  return {uniform(rng, -extent, extent) * z, uniform(rng, -extent, extent) * z, z};
}

constexpr int kCoefficientSets = 40;
constexpr int kPointsPerSet = 50;  // 2000 points per test

// --- projection against cv::projectPoints / cv::fisheye::projectPoints --------------------------------------------

template <typename Model>
double maxProjectionDifferenceVsOpenCV(std::mt19937& rng, const std::vector<double>& distortion,
                                       const std::vector<double>& cv_distortion) {
  const std::array<double, 4> intrinsics = randomIntrinsics(rng);
  const std::vector<double> params = parameterBlock<Model>(intrinsics, distortion);
  std::vector<cv::Point3d> points;
  for (int i = 0; i < kPointsPerSet; ++i) points.push_back(pointInField(rng, 0.8));
  std::vector<cv::Point2d> expected;
  cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cvK(intrinsics), cv_distortion, expected);
  double max_difference = 0.0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const double p[3] = {points[i].x, points[i].y, points[i].z};
    double uv[2] = {0.0, 0.0};
    EXPECT_TRUE(Model::project(params.data(), p, uv));
    max_difference = std::max({max_difference, std::abs(uv[0] - expected[i].x), std::abs(uv[1] - expected[i].y)});
  }
  return max_difference;
}

TEST(BrownConrady, ProjectMatchesOpenCVWithK3) {
  std::mt19937 rng(1);
  double max_difference = 0.0;
  for (int set = 0; set < kCoefficientSets; ++set) {
    const std::vector<double> d = randomBrownConrady(rng, true);
    max_difference = std::max(max_difference, maxProjectionDifferenceVsOpenCV<BrownConrady>(rng, d, d));
  }
  std::printf("[ measured ] Brown-Conrady (k3) project vs cv::projectPoints: max %.3g px\n", max_difference);
  EXPECT_LT(max_difference, 1e-6);
}

TEST(BrownConrady, ProjectMatchesOpenCVWithFourCoefficients) {
  std::mt19937 rng(2);
  double max_difference = 0.0;
  for (int set = 0; set < kCoefficientSets; ++set) {
    const std::vector<double> d = randomBrownConrady(rng, false);
    const std::vector<double> cv_d(d.begin(), d.begin() + 4);  // OpenCV's 4-coefficient form (k3 = 0)
    max_difference = std::max(max_difference, maxProjectionDifferenceVsOpenCV<BrownConrady>(rng, d, cv_d));
  }
  std::printf("[ measured ] Brown-Conrady (4 coefficients) project vs cv::projectPoints: max %.3g px\n",
              max_difference);
  EXPECT_LT(max_difference, 1e-6);
}

TEST(BrownConradyK1, ProjectMatchesOpenCV) {
  std::mt19937 rng(3);
  double max_difference = 0.0;
  for (int set = 0; set < kCoefficientSets; ++set) {
    const double k1 = uniform(rng, -0.4, 0.4);
    max_difference = std::max(max_difference,
                              maxProjectionDifferenceVsOpenCV<BrownConradyK1>(rng, {k1}, {k1, 0.0, 0.0, 0.0}));
  }
  std::printf("[ measured ] Brown-Conrady k1 project vs cv::projectPoints: max %.3g px\n", max_difference);
  EXPECT_LT(max_difference, 1e-6);
}

TEST(Fisheye, ProjectMatchesOpenCV) {
  std::mt19937 rng(4);
  double max_difference = 0.0;
  for (int set = 0; set < kCoefficientSets; ++set) {
    const std::array<double, 4> intrinsics = randomIntrinsics(rng);
    const std::vector<double> d = randomFisheye(rng);
    const std::vector<double> params = parameterBlock<Fisheye>(intrinsics, d);
    std::vector<cv::Point3d> points;
    for (int i = 0; i < kPointsPerSet; ++i) points.push_back(pointAtAngle(rng, 1.45));  // up to 83 degrees
    points.push_back({0.0, 0.0, 2.0});                                                  // on the axis
    points.push_back({1e-9, -2e-9, 1.0});                                               // next to it
    std::vector<cv::Point2d> expected;
    cv::fisheye::projectPoints(points, expected, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cvK(intrinsics),
                               cv::Vec4d(d[0], d[1], d[2], d[3]));
    for (std::size_t i = 0; i < points.size(); ++i) {
      const double p[3] = {points[i].x, points[i].y, points[i].z};
      double uv[2] = {0.0, 0.0};
      EXPECT_TRUE(Fisheye::project(params.data(), p, uv));
      max_difference = std::max({max_difference, std::abs(uv[0] - expected[i].x), std::abs(uv[1] - expected[i].y)});
    }
  }
  std::printf("[ measured ] fisheye project vs cv::fisheye::projectPoints: max %.3g px\n", max_difference);
  EXPECT_LT(max_difference, 1e-6);
}

// --- undistortion against cv::undistortPoints / cv::fisheye::undistortPoints and the ground truth ------------------

// cv::undistortPoints' default stops after 5 fixed-point iterations (its documentation says so), which is not
// converged for strong distortion (up to 11 px off on these coefficients); we give it 200 iterations (TermCriteria
// COUNT) so that the comparison is about accuracy. Ours is Newton's method, stopping at a step below 1e-12 (at most
// 50 iterations).
TEST(BrownConrady, UndistortMatchesOpenCVAndGroundTruth) {
  std::mt19937 rng(5);
  double max_vs_opencv = 0.0;
  double max_vs_truth = 0.0;
  int points_tested = 0;
  for (int set = 0; set < kCoefficientSets; ++set) {
    const std::array<double, 4> k = randomIntrinsics(rng);
    const std::vector<double> d = randomBrownConrady(rng, true);
    std::vector<cv::Point2d> distorted_pixels;
    std::vector<std::array<double, 2>> truth;
    for (int i = 0; i < kPointsPerSet; ++i) {
      const double xy[2] = {uniform(rng, -0.5, 0.5), uniform(rng, -0.5, 0.5)};
      double xy_distorted[2];
      BrownConrady::distort(d.data(), xy, xy_distorted);
      distorted_pixels.push_back({k[0] * xy_distorted[0] + k[2], k[1] * xy_distorted[1] + k[3]});
      truth.push_back({k[0] * xy[0] + k[2], k[1] * xy[1] + k[3]});
    }
    std::vector<cv::Point2d> opencv;
    cv::undistortPoints(distorted_pixels, opencv, cvK(k), d, cv::noArray(), cvK(k),
                        cv::TermCriteria(cv::TermCriteria::COUNT, 200, 0.0));
    for (std::size_t i = 0; i < distorted_pixels.size(); ++i) {
      const double xy_distorted[2] = {(distorted_pixels[i].x - k[2]) / k[0], (distorted_pixels[i].y - k[3]) / k[1]};
      double xy[2];
      ASSERT_TRUE(BrownConrady::undistort(d.data(), xy_distorted, xy));
      const double u = k[0] * xy[0] + k[2], v = k[1] * xy[1] + k[3];
      max_vs_opencv = std::max({max_vs_opencv, std::abs(u - opencv[i].x), std::abs(v - opencv[i].y)});
      max_vs_truth = std::max({max_vs_truth, std::abs(u - truth[i][0]), std::abs(v - truth[i][1])});
      ++points_tested;
    }
  }
  std::printf("[ measured ] Brown-Conrady undistort (%d points): vs cv::undistortPoints max %.3g px, vs truth %.3g px\n",
              points_tested, max_vs_opencv, max_vs_truth);
  EXPECT_LT(max_vs_opencv, 1e-6);
  EXPECT_LT(max_vs_truth, 1e-9);
}

TEST(BrownConradyK1, UndistortRecoversGroundTruth) {
  std::mt19937 rng(6);
  double max_vs_truth = 0.0;
  for (int i = 0; i < 2000; ++i) {
    const double k1[1] = {uniform(rng, -0.2, 0.4)};
    const double xy[2] = {uniform(rng, -0.6, 0.6), uniform(rng, -0.6, 0.6)};
    double xy_distorted[2], back[2];
    BrownConradyK1::distort(k1, xy, xy_distorted);
    ASSERT_TRUE(BrownConradyK1::undistort(k1, xy_distorted, back));
    max_vs_truth = std::max({max_vs_truth, std::abs(back[0] - xy[0]), std::abs(back[1] - xy[1])});
  }
  EXPECT_LT(max_vs_truth, 1e-13);
}

// cv::fisheye::undistortPoints' default criteria (10 Newton iterations or a step below 1e-8) converge fully here.
TEST(Fisheye, UndistortMatchesOpenCVAndGroundTruth) {
  std::mt19937 rng(7);
  double max_vs_opencv = 0.0;
  double max_vs_truth = 0.0;
  for (int set = 0; set < kCoefficientSets; ++set) {
    const std::array<double, 4> k = randomIntrinsics(rng);
    const std::vector<double> d = randomFisheye(rng);
    std::vector<cv::Point2d> distorted_pixels;
    std::vector<std::array<double, 2>> truth;
    for (int i = 0; i < kPointsPerSet; ++i) {
      const cv::Point3d p = pointAtAngle(rng, 1.0);
      const double xy[2] = {p.x / p.z, p.y / p.z};
      double xy_distorted[2];
      Fisheye::distort(d.data(), xy, xy_distorted);
      distorted_pixels.push_back({k[0] * xy_distorted[0] + k[2], k[1] * xy_distorted[1] + k[3]});
      truth.push_back({k[0] * xy[0] + k[2], k[1] * xy[1] + k[3]});
    }
    std::vector<cv::Point2d> opencv;
    cv::fisheye::undistortPoints(distorted_pixels, opencv, cvK(k), cv::Vec4d(d[0], d[1], d[2], d[3]), cv::noArray(),
                                 cvK(k));
    for (std::size_t i = 0; i < distorted_pixels.size(); ++i) {
      const double xy_distorted[2] = {(distorted_pixels[i].x - k[2]) / k[0], (distorted_pixels[i].y - k[3]) / k[1]};
      double xy[2];
      ASSERT_TRUE(Fisheye::undistort(d.data(), xy_distorted, xy));
      const double u = k[0] * xy[0] + k[2], v = k[1] * xy[1] + k[3];
      max_vs_opencv = std::max({max_vs_opencv, std::abs(u - opencv[i].x), std::abs(v - opencv[i].y)});
      max_vs_truth = std::max({max_vs_truth, std::abs(u - truth[i][0]), std::abs(v - truth[i][1])});
    }
  }
  std::printf("[ measured ] fisheye undistort: vs cv::fisheye::undistortPoints max %.3g px, vs truth %.3g px\n",
              max_vs_opencv, max_vs_truth);
  EXPECT_LT(max_vs_opencv, 1e-6);
  EXPECT_LT(max_vs_truth, 1e-9);
}

TEST(Undistort, ReportsNonConvergence) {
  // Barrel distortion k1 = -0.5 folds over at r^2 = 1/(3 * 0.5): no point distorts beyond r_d = 0.544.
  const double brown[5] = {-0.5, 0.0, 0.0, 0.0, 0.0};
  const double beyond_fold[2] = {0.6, 0.0};
  double xy[2] = {7.0, 7.0};
  EXPECT_FALSE(BrownConrady::undistort(brown, beyond_fold, xy));
  EXPECT_EQ(xy[0], 7.0);
  const double nan_point[2] = {std::numeric_limits<double>::quiet_NaN(), 0.0};
  EXPECT_FALSE(BrownConrady::undistort(brown, nan_point, xy));
  const double inside[2] = {0.3, 0.1};
  EXPECT_FALSE(BrownConrady::undistort(brown, inside, xy, /*max_iterations=*/1));  // too few iterations
  EXPECT_TRUE(BrownConrady::undistort(brown, inside, xy));
  // Fisheye with k1 = -0.3: theta_d(theta) peaks below 0.6 on [0, pi/2).
  const double fisheye[4] = {-0.3, 0.0, 0.0, 0.0};
  const double far_out[2] = {0.0, 1.2};
  EXPECT_FALSE(Fisheye::undistort(fisheye, far_out, xy));
  const double centre[2] = {0.0, 0.0};
  EXPECT_TRUE(Fisheye::undistort(fisheye, centre, xy));
  EXPECT_EQ(xy[0], 0.0);
  EXPECT_EQ(xy[1], 0.0);
}

// --- behind the camera ---------------------------------------------------------------------------------------------

template <typename Model>
void expectNotProjectedBehindCamera() {
  std::vector<double> params(Model::kNumParams, 0.01);
  params[0] = params[1] = 1000.0;
  params[2] = params[3] = 500.0;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (double z : {0.0, -1e-12, -1.0, -100.0, 0.5 * mmc::kMinDepth, nan}) {
    const double p[3] = {0.1, -0.2, z};
    double uv[2] = {-7.0, -7.0};
    double J_point[6], J_params[2 * Model::kNumParams];
    EXPECT_FALSE(Model::project(params.data(), p, uv)) << Model::kName << " z = " << z;
    EXPECT_FALSE(Model::projectWithJacobian(params.data(), p, uv, J_point, J_params)) << Model::kName;
    EXPECT_EQ(uv[0], -7.0);
    EXPECT_EQ(uv[1], -7.0);
    std::vector<Jet3> params_jet(params.begin(), params.end());
    const Jet3 p_jet[3] = {Jet3(0.1, 0), Jet3(-0.2, 1), Jet3(z, 2)};
    Jet3 uv_jet[2];
    EXPECT_FALSE(Model::project(params_jet.data(), p_jet, uv_jet));
  }
  const double in_front[3] = {0.1, -0.2, 2.0 * mmc::kMinDepth};
  double uv[2] = {0.0, 0.0};
  EXPECT_TRUE(Model::project(params.data(), in_front, uv));
}

TEST(CameraModels, BehindTheCameraIsReportedNotProjected) {
  expectNotProjectedBehindCamera<BrownConrady>();
  expectNotProjectedBehindCamera<BrownConradyK1>();
  expectNotProjectedBehindCamera<Fisheye>();
}

// --- Jacobians: analytic against ceres::Jet autodiff and central finite differences -------------------------------

/// |a - b| / max(|b|, 1): relative for entries above 1, absolute below.
double relativeError(double a, double b) { return std::abs(a - b) / std::max(std::abs(b), 1.0); }

struct JacobianErrors {
  double vs_jet = 0.0;
  double vs_finite_differences = 0.0;
};

/// Compares the analytic Jacobians at (params, p) with Jet<double, 3> autodiff (the point in one pass, the
/// parameters three at a time) and with central differences.
template <typename Model>
JacobianErrors compareJacobians(const std::vector<double>& params, const std::array<double, 3>& p) {
  constexpr int n = Model::kNumParams;
  JacobianErrors errors;
  double uv[2], J_point[6], J_params[2 * n];
  EXPECT_TRUE(Model::projectWithJacobian(params.data(), p.data(), uv, J_point, J_params));
  double uv_plain[2] = {0.0, 0.0};
  EXPECT_TRUE(Model::project(params.data(), p.data(), uv_plain));
  EXPECT_NEAR(uv[0], uv_plain[0], 1e-9);
  EXPECT_NEAR(uv[1], uv_plain[1], 1e-9);

  // Autodiff with respect to the point.
  {
    std::vector<Jet3> params_jet(params.begin(), params.end());
    const Jet3 p_jet[3] = {Jet3(p[0], 0), Jet3(p[1], 1), Jet3(p[2], 2)};
    Jet3 uv_jet[2];
    EXPECT_TRUE(Model::project(params_jet.data(), p_jet, uv_jet));
    for (int r = 0; r < 2; ++r) {
      EXPECT_NEAR(uv_jet[r].a, uv_plain[r], 1e-9);  // Jet division multiplies by the reciprocal
      for (int c = 0; c < 3; ++c) errors.vs_jet = std::max(errors.vs_jet, relativeError(J_point[3 * r + c], uv_jet[r].v[c]));
    }
  }
  // Autodiff with respect to the parameters, three at a time (one Jet size for the whole test).
  for (int first = 0; first < n; first += 3) {
    std::vector<Jet3> params_jet(params.begin(), params.end());
    for (int k = 0; k < 3 && first + k < n; ++k) params_jet[first + k].v[k] = 1.0;
    const Jet3 p_jet[3] = {Jet3(p[0]), Jet3(p[1]), Jet3(p[2])};
    Jet3 uv_jet[2];
    EXPECT_TRUE(Model::project(params_jet.data(), p_jet, uv_jet));
    for (int r = 0; r < 2; ++r) {
      for (int k = 0; k < 3 && first + k < n; ++k) {
        errors.vs_jet = std::max(errors.vs_jet, relativeError(J_params[n * r + first + k], uv_jet[r].v[k]));
      }
    }
  }
  // Central differences, step 1e-6 relative.
  auto central = [](auto&& f, std::vector<double> x, int i, double* derivative) {
    const double h = 1e-6 * std::max(1.0, std::abs(x[i]));
    const double x0 = x[i];
    double plus[2] = {0.0, 0.0}, minus[2] = {0.0, 0.0};
    x[i] = x0 + h;
    f(x, plus);
    x[i] = x0 - h;
    f(x, minus);
    for (int r = 0; r < 2; ++r) derivative[r] = (plus[r] - minus[r]) / (2.0 * h);
  };
  for (int c = 0; c < 3; ++c) {
    double derivative[2];
    central([&](const std::vector<double>& point, double* out) { Model::project(params.data(), point.data(), out); },
            std::vector<double>(p.begin(), p.end()), c, derivative);
    for (int r = 0; r < 2; ++r) {
      errors.vs_finite_differences =
          std::max(errors.vs_finite_differences, relativeError(J_point[3 * r + c], derivative[r]));
    }
  }
  for (int k = 0; k < n; ++k) {
    double derivative[2];
    central([&](const std::vector<double>& x, double* out) { Model::project(x.data(), p.data(), out); }, params, k,
            derivative);
    for (int r = 0; r < 2; ++r) {
      errors.vs_finite_differences =
          std::max(errors.vs_finite_differences, relativeError(J_params[n * r + k], derivative[r]));
    }
  }
  return errors;
}

template <typename Model>
void checkJacobians(std::mt19937& rng, const char* label, std::vector<double> (*distortion)(std::mt19937&),
                    double max_theta) {
  JacobianErrors worst;
  for (int trial = 0; trial < 300; ++trial) {
    const std::vector<double> params = parameterBlock<Model>(randomIntrinsics(rng), distortion(rng));
    const cv::Point3d p = pointAtAngle(rng, max_theta);
    const JacobianErrors errors = compareJacobians<Model>(params, {p.x, p.y, p.z});
    worst.vs_jet = std::max(worst.vs_jet, errors.vs_jet);
    worst.vs_finite_differences = std::max(worst.vs_finite_differences, errors.vs_finite_differences);
  }
  std::printf("[ measured ] %s Jacobians: max relative error vs Jet %.3g, vs central differences %.3g\n", label,
              worst.vs_jet, worst.vs_finite_differences);
  EXPECT_LT(worst.vs_jet, 1e-9) << label;
  EXPECT_LT(worst.vs_finite_differences, 1e-6) << label;
}

TEST(BrownConrady, AnalyticJacobiansMatchAutodiffAndFiniteDifferences) {
  std::mt19937 rng(8);
  checkJacobians<BrownConrady>(
      rng, "Brown-Conrady", [](std::mt19937& g) { return randomBrownConrady(g, true); }, 0.7);
}

TEST(BrownConradyK1, AnalyticJacobiansMatchAutodiffAndFiniteDifferences) {
  std::mt19937 rng(9);
  checkJacobians<BrownConradyK1>(
      rng, "Brown-Conrady k1", [](std::mt19937& g) { return std::vector<double>{uniform(g, -0.4, 0.4)}; }, 0.7);
}

TEST(Fisheye, AnalyticJacobiansMatchAutodiffAndFiniteDifferences) {
  std::mt19937 rng(10);
  checkJacobians<Fisheye>(rng, "fisheye", randomFisheye, 1.45);
}

TEST(Fisheye, JacobiansAreFiniteAndCorrectOnAndNearTheOpticalAxis) {
  const std::vector<double> params = {800.0, 810.0, 640.0, 360.0, 0.05, -0.02, 0.004, -0.001};
  double worst_vs_jet = 0.0;
  // r^2 = 0, inside the series branch, at its edge, and just outside it.
  for (double r : {0.0, 1e-9, 1e-5, 0.999e-3, 1.001e-3, 3e-3}) {
    const std::array<double, 3> p = {0.6 * r * 2.0, -0.8 * r * 2.0, 2.0};
    double uv[2], J_point[6], J_params[16];
    ASSERT_TRUE(Fisheye::projectWithJacobian(params.data(), p.data(), uv, J_point, J_params));
    for (double value : J_point) EXPECT_TRUE(std::isfinite(value));
    for (double value : J_params) EXPECT_TRUE(std::isfinite(value));
    const JacobianErrors errors = compareJacobians<Fisheye>(params, p);
    worst_vs_jet = std::max(worst_vs_jet, errors.vs_jet);
    EXPECT_LT(errors.vs_jet, 1e-9) << "r = " << r;
    EXPECT_LT(errors.vs_finite_differences, 1e-6) << "r = " << r;
  }
  std::printf("[ measured ] fisheye Jacobians near the axis: max relative error vs Jet %.3g\n", worst_vs_jet);
}

TEST(CameraModels, FloatProjectionAgreesWithDouble) {
  std::mt19937 rng(11);
  for (int i = 0; i < 100; ++i) {
    const std::array<double, 4> k = randomIntrinsics(rng);
    const std::vector<double> params = parameterBlock<BrownConrady>(k, randomBrownConrady(rng, true));
    const std::vector<float> params_f(params.begin(), params.end());
    const cv::Point3d p = pointInField(rng, 0.8);
    const double pd[3] = {p.x, p.y, p.z};
    const float pf[3] = {float(p.x), float(p.y), float(p.z)};
    double uv[2] = {0.0, 0.0};
    float uv_f[2];
    ASSERT_TRUE(BrownConrady::project(params.data(), pd, uv));
    ASSERT_TRUE(BrownConrady::project(params_f.data(), pf, uv_f));
    EXPECT_NEAR(uv_f[0], uv[0], 1e-2);
    EXPECT_NEAR(uv_f[1], uv[1], 1e-2);
  }
}

// --- Rodrigues vectors against cv::Rodrigues ----------------------------------------------------------------------

TEST(Rodrigues, MatchesOpenCVBothWays) {
  std::mt19937 rng(12);
  double max_matrix = 0.0, max_vector = 0.0, max_vector_vs_cv = 0.0;
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d axis = Eigen::Vector3d(uniform(rng, -1, 1), uniform(rng, -1, 1), uniform(rng, -1, 1))
                                     .normalized();
    const double angle = i < 10 ? std::pow(10.0, -i - 3) : uniform(rng, 1e-3, M_PI - 1e-3);
    const Eigen::Vector3d r = angle * axis;
    cv::Matx33d R_cv;
    cv::Rodrigues(cv::Vec3d(r.x(), r.y(), r.z()), R_cv);
    const Eigen::Matrix3d R = mmc::rotationFromRodrigues(r);
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) max_matrix = std::max(max_matrix, std::abs(R(a, b) - R_cv(a, b)));
    }
    cv::Vec3d r_cv;
    cv::Rodrigues(R_cv, r_cv);
    const Eigen::Vector3d r_back = mmc::rodriguesFromRotation(R);
    max_vector = std::max(max_vector, (r_back - r).cwiseAbs().maxCoeff());
    // cv::Rodrigues returns 0 for rotations below ~2e-5 rad; compare with it above that.
    if (angle >= 1e-3) {
      for (int a = 0; a < 3; ++a) max_vector_vs_cv = std::max(max_vector_vs_cv, std::abs(r_back[a] - r_cv[a]));
    }
  }
  std::printf("[ measured ] Rodrigues: matrix vs cv::Rodrigues %.3g, vector vs truth %.3g, vs cv::Rodrigues %.3g\n",
              max_matrix, max_vector, max_vector_vs_cv);
  EXPECT_LT(max_matrix, 1e-15);
  EXPECT_LT(max_vector, 1e-12);
  EXPECT_LT(max_vector_vs_cv, 1e-12);
  EXPECT_EQ(mmc::rotationFromRodrigues(Eigen::Vector3d::Zero()), Eigen::Matrix3d::Identity());
  EXPECT_EQ(mmc::rodriguesFromRotation(Eigen::Matrix3d::Identity()), Eigen::Vector3d::Zero());
}

// --- mmc::Camera and mmc::CameraRig -------------------------------------------------------------------------------

mmc::Camera randomCamera(std::mt19937& rng, mmc::CameraModelKind kind, const std::string& name) {
  const std::array<double, 4> k = randomIntrinsics(rng);
  std::vector<double> distortion;
  switch (kind) {
    case mmc::CameraModelKind::BrownConrady: distortion = randomBrownConrady(rng, true); break;
    case mmc::CameraModelKind::BrownConradyK1: distortion = {uniform(rng, -0.3, 0.3)}; break;
    case mmc::CameraModelKind::Fisheye: distortion = randomFisheye(rng); break;
  }
  const Eigen::Vector3d rodrigues(uniform(rng, -2, 2), uniform(rng, -2, 2), uniform(rng, -2, 2));
  const Eigen::Vector3d translation(uniform(rng, -1, 1), uniform(rng, -1, 1), uniform(rng, 3, 5));
  return mmc::Camera::fromRodrigues(name, 1280, 720, kind, {k[0], k[1], k[2], k[3]}, distortion, rodrigues,
                                    translation);
}

TEST(Camera, ProjectMatchesOpenCVWithExtrinsics) {
  std::mt19937 rng(13);
  double max_brown = 0.0, max_fisheye = 0.0;
  for (int set = 0; set < 20; ++set) {
    for (mmc::CameraModelKind kind : {mmc::CameraModelKind::BrownConrady, mmc::CameraModelKind::Fisheye}) {
      const mmc::Camera camera = randomCamera(rng, kind, "cam");
      std::vector<cv::Point3d> points;
      for (int i = 0; i < kPointsPerSet; ++i) {
        const cv::Point3d p_cam = pointAtAngle(rng, 0.6);
        const Eigen::Vector3d p_world =
            camera.rotation().transpose() * (Eigen::Vector3d(p_cam.x, p_cam.y, p_cam.z) - camera.translation());
        points.push_back({p_world.x(), p_world.y(), p_world.z()});
      }
      const cv::Vec3d rvec(camera.rodrigues().x(), camera.rodrigues().y(), camera.rodrigues().z());
      const cv::Vec3d tvec(camera.translation().x(), camera.translation().y(), camera.translation().z());
      const auto& d = camera.distortion();
      const std::array<double, 4> k = {camera.intrinsics().fx, camera.intrinsics().fy, camera.intrinsics().cx,
                                       camera.intrinsics().cy};
      std::vector<cv::Point2d> expected;
      if (kind == mmc::CameraModelKind::Fisheye) {
        cv::fisheye::projectPoints(points, expected, rvec, tvec, cvK(k), cv::Vec4d(d[0], d[1], d[2], d[3]));
      } else {
        cv::projectPoints(points, rvec, tvec, cvK(k), d, expected);
      }
      double& worst = kind == mmc::CameraModelKind::Fisheye ? max_fisheye : max_brown;
      for (std::size_t i = 0; i < points.size(); ++i) {
        Eigen::Vector2d uv;
        ASSERT_TRUE(camera.project(Eigen::Vector3d(points[i].x, points[i].y, points[i].z), uv));
        worst = std::max({worst, std::abs(uv.x() - expected[i].x), std::abs(uv.y() - expected[i].y)});
      }
    }
  }
  std::printf("[ measured ] Camera::project vs OpenCV with extrinsics: Brown-Conrady %.3g px, fisheye %.3g px\n",
              max_brown, max_fisheye);
  EXPECT_LT(max_brown, 1e-6);
  EXPECT_LT(max_fisheye, 1e-6);
}

TEST(Camera, ProjectionMatrixMapsWorldPointsToUndistortedPixels) {
  std::mt19937 rng(14);
  for (mmc::CameraModelKind kind :
       {mmc::CameraModelKind::BrownConrady, mmc::CameraModelKind::BrownConradyK1, mmc::CameraModelKind::Fisheye}) {
    const mmc::Camera camera = randomCamera(rng, kind, "cam");
    double worst = 0.0;
    for (int i = 0; i < 200; ++i) {
      const cv::Point3d p_cam = pointInField(rng, 0.4);
      const Eigen::Vector3d p_world =
          camera.rotation().transpose() * (Eigen::Vector3d(p_cam.x, p_cam.y, p_cam.z) - camera.translation());
      Eigen::Vector2d uv, uv_undistorted;
      ASSERT_TRUE(camera.project(p_world, uv));
      ASSERT_TRUE(camera.undistortPixel(uv, uv_undistorted));
      const Eigen::Vector3d h = camera.projectionMatrix() * p_world.homogeneous();
      worst = std::max(worst, (h.hnormalized() - uv_undistorted).cwiseAbs().maxCoeff());
      Eigen::Vector2d xy;
      ASSERT_TRUE(camera.normalizedFromPixel(uv, xy));
      EXPECT_NEAR(xy.x(), p_cam.x / p_cam.z, 1e-12);
      EXPECT_NEAR(xy.y(), p_cam.y / p_cam.z, 1e-12);
    }
    EXPECT_LT(worst, 1e-8) << mmc::cameraModelName(kind);
  }
}

TEST(Camera, WorldJacobianMatchesAutodiff) {
  std::mt19937 rng(15);
  for (mmc::CameraModelKind kind :
       {mmc::CameraModelKind::BrownConrady, mmc::CameraModelKind::BrownConradyK1, mmc::CameraModelKind::Fisheye}) {
    const mmc::Camera camera = randomCamera(rng, kind, "cam");
    for (int i = 0; i < 50; ++i) {
      const cv::Point3d p_cam = pointInField(rng, 0.5);
      const Eigen::Vector3d p_world =
          camera.rotation().transpose() * (Eigen::Vector3d(p_cam.x, p_cam.y, p_cam.z) - camera.translation());
      Eigen::Vector2d uv;
      Eigen::Matrix<double, 2, 3> J;
      ASSERT_TRUE(camera.projectWithJacobian(p_world, uv, J));
      const Eigen::Matrix<Jet3, 3, 1> p_jet(Jet3(p_world.x(), 0), Jet3(p_world.y(), 1), Jet3(p_world.z(), 2));
      Eigen::Matrix<Jet3, 2, 1> uv_jet;
      ASSERT_TRUE(camera.project(p_jet, uv_jet));
      for (int r = 0; r < 2; ++r) {
        EXPECT_NEAR(uv_jet[r].a, uv[r], 1e-9);
        for (int c = 0; c < 3; ++c) EXPECT_LT(relativeError(J(r, c), uv_jet[r].v[c]), 1e-9);
      }
    }
    const Eigen::Vector3d behind = camera.centerInWorld() - camera.rotation().row(2).transpose();
    Eigen::Vector2d uv(-1.0, -1.0);
    EXPECT_FALSE(camera.project(behind, uv));
    EXPECT_EQ(uv, Eigen::Vector2d(-1.0, -1.0));
  }
}

/// Runs `make` and expects an mmc::Error whose message contains each of `fragments`.
template <typename F>
void expectError(F&& make, const std::vector<std::string>& fragments) {
  try {
    make();
    ADD_FAILURE() << "expected mmc::Error containing '" << fragments.front() << "'";
  } catch (const mmc::Error& error) {
    for (const std::string& fragment : fragments) {
      EXPECT_NE(std::string(error.what()).find(fragment), std::string::npos)
          << "message: " << error.what() << "\nexpected to contain: " << fragment;
    }
  }
}

TEST(Camera, ValidationNamesTheCameraAndWhatWasExpected) {
  using mmc::Camera;
  using mmc::CameraModelKind;
  const mmc::CameraIntrinsics k{1000.0, 1000.0, 640.0, 360.0};
  const std::vector<double> five(5, 0.0);
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  const Eigen::Vector3d t(0, 0, 1);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NO_THROW(Camera("ok", 1280, 720, CameraModelKind::BrownConrady, k, five, I, t));
  expectError([&] { Camera("left", 1280, 720, CameraModelKind::BrownConrady, k, {0.0, 0.0, 0.0, 0.0}, I, t); },
              {"camera 'left'", "brown_conrady", "expects 5 coefficients, got 4"});
  expectError([&] { Camera("left", 1280, 720, CameraModelKind::Fisheye, k, five, I, t); },
              {"camera 'left'", "fisheye", "expects 4 coefficients, got 5"});
  expectError([&] { Camera("left", 1280, 720, CameraModelKind::BrownConradyK1, k, five, I, t); },
              {"camera 'left'", "expects 1 coefficients, got 5"});
  expectError([&] { Camera("left", 1280, 720, CameraModelKind::BrownConrady, {-5.0, 1000.0, 640.0, 360.0}, five, I, t); },
              {"camera 'left'", "positive focal lengths", "fx = -5"});
  expectError([&] { Camera("left", 1280, 720, CameraModelKind::BrownConrady, {1000.0, 0.0, 640.0, 360.0}, five, I, t); },
              {"camera 'left'", "positive focal lengths"});
  expectError([&] { Camera("left", 1280, 720, CameraModelKind::BrownConrady, {1000.0, nan, 640.0, 360.0}, five, I, t); },
              {"camera 'left'", "finite"});
  Eigen::Matrix3d not_orthonormal = I;
  not_orthonormal(0, 1) = 0.1;
  expectError([&] { Camera("left", 1280, 720, CameraModelKind::BrownConrady, k, five, not_orthonormal, t); },
              {"camera 'left'", "rotation", "orthonormal"});
  expectError([&] { Camera("left", 1280, 720, CameraModelKind::BrownConrady, k, five, -I, t); },
              {"camera 'left'", "det R"});
  Eigen::Matrix3d with_nan = I;
  with_nan(2, 2) = nan;
  expectError([&] { Camera("left", 1280, 720, CameraModelKind::BrownConrady, k, five, with_nan, t); },
              {"camera 'left'", "rotation", "NaN"});
  expectError([&] { Camera("left", 1280, 720, CameraModelKind::BrownConrady, k, five, I, Eigen::Vector3d(0, nan, 0)); },
              {"camera 'left'", "translation"});
  expectError([&] { Camera("left", 1280, 720, CameraModelKind::BrownConrady, k, {0.1, nan, 0, 0, 0}, I, t); },
              {"camera 'left'", "coefficient 1"});
  expectError([&] { Camera("left", 0, 720, CameraModelKind::BrownConrady, k, five, I, t); },
              {"camera 'left'", "image size"});
  expectError([&] { Camera::fromRodrigues("left", 1280, 720, CameraModelKind::BrownConrady, k, five,
                                          Eigen::Vector3d(nan, 0, 0), t); },
              {"camera 'left'", "Rodrigues"});
  Eigen::Matrix3d K_skew = k.matrix();
  K_skew(0, 1) = 0.5;
  expectError([&] { mmc::CameraIntrinsics::fromMatrix(K_skew, "camera 'left'"); }, {"camera 'left'", "skew"});
  Eigen::Matrix3d K_nan = k.matrix();
  K_nan(1, 2) = nan;
  expectError([&] { mmc::CameraIntrinsics::fromMatrix(K_nan, "camera 'left'"); }, {"camera 'left'", "NaN"});
  const mmc::CameraIntrinsics read_back = mmc::CameraIntrinsics::fromMatrix(k.matrix(), "x");
  EXPECT_EQ(read_back.fx, k.fx);
  EXPECT_EQ(read_back.cy, k.cy);
}

TEST(Camera, ModelKindNames) {
  EXPECT_STREQ(mmc::cameraModelName(mmc::CameraModelKind::BrownConrady), "brown_conrady");
  EXPECT_STREQ(mmc::cameraModelName(mmc::CameraModelKind::BrownConradyK1), "brown_conrady_k1");
  EXPECT_STREQ(mmc::cameraModelName(mmc::CameraModelKind::Fisheye), "fisheye");
  EXPECT_EQ(mmc::cameraModelKindFromName("fisheye"), mmc::CameraModelKind::Fisheye);
  EXPECT_EQ(mmc::cameraModelNumDistortion(mmc::CameraModelKind::BrownConrady), 5);
  expectError([] { mmc::cameraModelKindFromName("kannala"); }, {"kannala", "brown_conrady"});
}

TEST(CameraRig, LookupByNameAndErrorsNameTheCamera) {
  std::mt19937 rng(16);
  mmc::CameraRig rig({randomCamera(rng, mmc::CameraModelKind::BrownConrady, "left"),
                      randomCamera(rng, mmc::CameraModelKind::Fisheye, "right")});
  EXPECT_EQ(rig.size(), 2u);
  EXPECT_EQ(rig.camera("right").kind(), mmc::CameraModelKind::Fisheye);
  EXPECT_EQ(rig.indexOf("right"), std::optional<std::size_t>(1));
  EXPECT_EQ(rig.names(), (std::vector<std::string>{"left", "right"}));
  expectError([&] { rig.camera("centre"); }, {"no camera named 'centre'", "'left', 'right'"});
  expectError([&] { rig.add(randomCamera(rng, mmc::CameraModelKind::BrownConrady, "left")); },
              {"camera 'left' is already in the rig"});
}

}  // namespace
