// Tests of the trajectory cost functors: the robust pixel loss (hand-computed values, its three forms agreeing),
// the multi-view reprojection (analytic vs autodiff vs finite differences with ceres::GradientChecker, and its cost
// against an independent sum over views), smoothness and skeleton terms (hand values, GradientChecker, and the
// plain-math seed forms against central differences).
#include <gtest/gtest.h>

#include <mmc/costs/robust_loss.hpp>
#include <mmc/costs/skeleton.hpp>
#include <mmc/costs/smoothness.hpp>
#include <mmc/costs/trajectory_reprojection.hpp>

#include <ceres/gradient_checker.h>

#include "../rig_util.hpp"

#include <cmath>
#include <memory>
#include <random>
#include <vector>

namespace {

using namespace mmc;
using namespace mmc::costs;

// --- the robust loss ------------------------------------------------------------------------------------------------

TEST(RobustLoss, PaperPresetHandValues) {
  const RobustLoss loss = RobustLoss::paper();
  EXPECT_DOUBLE_EQ(loss.value(3.0), 4.5);                          // r^2 / 2
  EXPECT_DOUBLE_EQ(loss.value(7.0), 5.0 * (7.0 - 2.5));            // a (r - a/2) = 22.5
  EXPECT_DOUBLE_EQ(loss.value(20.0), 37.5 + 0.1 * 5.0 * 10.0);    // 42.5
  EXPECT_DOUBLE_EQ(loss.derivative(3.0), 3.0);
  EXPECT_DOUBLE_EQ(loss.derivative(7.0), 5.0);
  EXPECT_DOUBLE_EQ(loss.derivative(20.0), 0.5);
  // Continuous at both knees, C1 at the first.
  for (const double knee : {5.0, 10.0}) EXPECT_NEAR(loss.value(knee - 1e-9), loss.value(knee + 1e-9), 1e-7);
  EXPECT_NEAR((loss.value(5.0 + 1e-6) - loss.value(5.0 - 1e-6)) / 2e-6, 5.0, 1e-5);
}

TEST(RobustLoss, SeedPresetCapsAtItsValue) {
  // The seed's huber(x, delta=5, max=100, max_slope=0.1): 5 (x - 2.5) until it reaches 100 (x = 22.5 px).
  const RobustLoss loss = RobustLoss::seed(100.0);
  EXPECT_DOUBLE_EQ(loss.linear_px, 22.5);
  EXPECT_DOUBLE_EQ(loss.value(22.5), 100.0);
  EXPECT_DOUBLE_EQ(loss.value(30.0), 100.0 + 0.1 * 5.0 * 7.5);
  EXPECT_THROW((RobustLoss{5.0, 3.0, 0.1}.validate()), Error);
  EXPECT_THROW((RobustLoss{5.0, 10.0, -0.1}.validate()), Error);
}

TEST(RobustLoss, CeresLossMatchesValueAndFiniteDifferences) {
  const PixelRobustLoss ceres_loss(RobustLoss::paper());
  const RobustLoss& loss = ceres_loss.loss();
  for (const double r : {0.5, 3.0, 6.0, 9.0, 14.0, 40.0}) {
    const double s = r * r;
    double rho[3], lo[3], hi[3];
    ceres_loss.Evaluate(s, rho);
    EXPECT_NEAR(rho[0], 2.0 * loss.value(r), 1e-12 * (1.0 + rho[0])) << r;  // Ceres' 0.5 rho = our rho
    const double h = 1e-5 * s;
    ceres_loss.Evaluate(s - h, lo);
    ceres_loss.Evaluate(s + h, hi);
    EXPECT_NEAR(rho[1], (hi[0] - lo[0]) / (2.0 * h), 1e-6) << r;
    EXPECT_NEAR(rho[2], (hi[1] - lo[1]) / (2.0 * h), 1e-6) << r;
  }
}

TEST(RobustLoss, SquareRootedScaleReproducesTheLoss) {
  const RobustLoss loss = RobustLoss::paper();
  for (const double r : {0.0, 2.0, 5.0, 7.5, 12.0, 100.0}) {
    double f, df;
    robustScaleAndDerivative(loss, r, f, df);
    EXPECT_NEAR(0.5 * (f * r) * (f * r), loss.value(r), 1e-10 * (1.0 + loss.value(r))) << r;
    EXPECT_DOUBLE_EQ(robustScale(loss, r), f);
    if (r > 0.0) {
      const double h = 1e-6 * r;
      EXPECT_NEAR(df, (robustScale(loss, r + h) - robustScale(loss, r - h)) / (2.0 * h), 1e-6) << r;
    }
  }
}

/// GradientChecker differentiates with Ridders' method, whose first step (1e-2 of the parameter, or 1e-2 itself at
/// 0) spans a good part of these residuals' curvature (a 5 cm step, a few cm of a point): start it at 1e-5.
ceres::NumericDiffOptions numericOptions() {
  ceres::NumericDiffOptions options;
  options.ridders_relative_initial_step_size = 1e-5;
  return options;
}

// --- multi-view reprojection -----------------------------------------------------------------------------------------

struct ReprojectionFixture {
  CameraRig rig = test::ringRig(5);
  std::vector<Eigen::Vector3d> control = {{0.1, -0.2, 0.9}, {0.15, -0.1, 1.0}, {0.2, 0.05, 1.1}, {0.3, 0.1, 1.05}};
  std::vector<double> basis = {1.0 / 6.0 * 0.7, 0.55, 0.25, 0.2 - 0.7 / 6.0};  // any weights
  std::vector<PixelObservation> views;

  /// Detections offset from the true projection by 0.5, 4, 8, 30 and 200 px: every zone of the loss.
  ReprojectionFixture() {
    const double offsets[5] = {0.5, 4.0, 8.0, 30.0, 200.0};
    const Eigen::Vector3d x = point();
    for (int c = 0; c < static_cast<int>(rig.size()); ++c) {
      Eigen::Vector2d uv;
      EXPECT_TRUE(rig[c].project(x, uv));
      views.push_back({&rig[c], uv + offsets[c] * Eigen::Vector2d(0.6, -0.8), 0.55 + 0.1 * c});
    }
  }
  Eigen::Vector3d point() const {
    Eigen::Vector3d x = Eigen::Vector3d::Zero();
    for (std::size_t k = 0; k < basis.size(); ++k) x += basis[k] * control[k];
    return x;
  }
  std::vector<const double*> parameters() const {
    std::vector<const double*> p;
    for (const auto& c : control) p.push_back(c.data());
    return p;
  }
};

TEST(MultiViewReprojection, CostIsTheWeightedRobustSumOverViews) {
  ReprojectionFixture fx;
  const MultiViewReprojection cost(fx.views, fx.basis, RobustLoss::paper());
  ASSERT_EQ(cost.num_residuals(), 10);
  std::vector<double> residuals(10);
  ASSERT_TRUE(cost.Evaluate(fx.parameters().data(), residuals.data(), nullptr));
  double expected = 0.0;
  for (const PixelObservation& v : fx.views) {
    Eigen::Vector2d uv;
    ASSERT_TRUE(v.camera->project(fx.point(), uv));
    expected += v.weight * RobustLoss::paper().value((uv - v.uv).norm());
  }
  double half_squared = 0.0;
  for (double r : residuals) half_squared += 0.5 * r * r;
  EXPECT_NEAR(half_squared, expected, 1e-9 * expected);
}

TEST(MultiViewReprojection, AnalyticJacobianMatchesAutodiffAndFiniteDifferences) {
  ReprojectionFixture fx;
  const MultiViewReprojection analytic(fx.views, fx.basis);
  std::unique_ptr<ceres::CostFunction> autodiff(MultiViewReprojectionFunctor::Create(fx.views, fx.basis));
  const std::vector<const double*> p = fx.parameters();
  const int rows = analytic.num_residuals();
  std::vector<std::vector<double>> Ja(4, std::vector<double>(rows * 3)), Jd(4, std::vector<double>(rows * 3));
  std::vector<double*> ja, jd;
  for (int k = 0; k < 4; ++k) {
    ja.push_back(Ja[k].data());
    jd.push_back(Jd[k].data());
  }
  std::vector<double> ra(rows), rd(rows);
  ASSERT_TRUE(analytic.Evaluate(p.data(), ra.data(), ja.data()));
  ASSERT_TRUE(autodiff->Evaluate(p.data(), rd.data(), jd.data()));
  double max_jacobian = 0.0;
  for (int k = 0; k < 4; ++k)
    for (int i = 0; i < rows * 3; ++i) max_jacobian = std::max(max_jacobian, std::abs(Jd[k][i]));
  for (int i = 0; i < rows; ++i) EXPECT_NEAR(ra[i], rd[i], 1e-10 * (1.0 + std::abs(rd[i])));
  for (int k = 0; k < 4; ++k)
    for (int i = 0; i < rows * 3; ++i) EXPECT_NEAR(Ja[k][i], Jd[k][i], 1e-9 * max_jacobian) << k << " " << i;

  const ceres::NumericDiffOptions numeric = numericOptions();
  ceres::GradientChecker checker(&analytic, static_cast<const std::vector<const ceres::Manifold*>*>(nullptr), numeric);
  ceres::GradientChecker::ProbeResults results;
  EXPECT_TRUE(checker.Probe(p.data(), 1e-6, &results)) << results.error_log;
}

TEST(MultiViewReprojection, RefusesAPointBehindACameraAndBadInput) {
  ReprojectionFixture fx;
  const MultiViewReprojection cost(fx.views, {1.0});
  const Eigen::Vector3d behind = fx.rig[0].centerInWorld() + 3.0 * (fx.rig[0].centerInWorld() - Eigen::Vector3d(0, 0, 1));
  const double* p[1] = {behind.data()};
  std::vector<double> residuals(cost.num_residuals());
  EXPECT_FALSE(cost.Evaluate(p, residuals.data(), nullptr));
  EXPECT_THROW(MultiViewReprojection({}, {1.0}), Error);
  std::vector<PixelObservation> bad = fx.views;
  bad[1].uv.x() = std::nan("");
  EXPECT_THROW(MultiViewReprojection(bad, {1.0}), Error);
  bad = fx.views;
  bad[2].weight = -1.0;
  EXPECT_THROW(MultiViewReprojection(bad, {1.0}), Error);
}

// --- smoothness and skeleton -------------------------------------------------------------------------------------

void expectGradientCheck(ceres::CostFunction* cost, const std::vector<const double*>& parameters) {
  std::unique_ptr<ceres::CostFunction> owned(cost);
  const ceres::NumericDiffOptions numeric = numericOptions();
  ceres::GradientChecker checker(cost, static_cast<const std::vector<const ceres::Manifold*>*>(nullptr), numeric);
  ceres::GradientChecker::ProbeResults results;
  EXPECT_TRUE(checker.Probe(parameters.data(), 1e-6, &results)) << results.error_log;
}

TEST(Smoothness, HandValuesAndGradients) {
  const double a[3] = {0.0, 0.0, 1.0}, b[3] = {0.03, 0.04, 1.0}, c[3] = {0.1, 0.1, 1.2};
  // Step norm: |b - a| = 0.05 m; 0.5 r^2 = 0.5 w sqrt(0.05^2 + eps^2).
  double r;
  StepNormSmoothness step(4.0, 1e-4);
  ASSERT_TRUE(step(a, b, &r));
  EXPECT_NEAR(0.5 * r * r, 0.5 * 4.0 * std::sqrt(0.05 * 0.05 + 1e-8), 1e-14);
  // Acceleration: (a - 2b + c) / (h^2 sigma), h = 0.1 s, sigma = 20 m/s^2.
  double acc[3];
  AccelerationSmoothness acceleration(0.1, 20.0);
  ASSERT_TRUE(acceleration(a, b, c, acc));
  EXPECT_NEAR(acc[0], (0.0 - 0.06 + 0.1) / (0.01 * 20.0), 1e-12);
  EXPECT_NEAR(acc[1], (0.0 - 0.08 + 0.1) / (0.01 * 20.0), 1e-12);
  EXPECT_NEAR(acc[2], (1.0 - 2.0 + 1.2) / (0.01 * 20.0), 1e-12);
  expectGradientCheck(StepNormSmoothness::Create(4.0), {a, b});
  expectGradientCheck(AccelerationSmoothness::Create(0.1, 20.0), {a, b, c});
  EXPECT_THROW(AccelerationSmoothness(0.0, 1.0), Error);
  EXPECT_THROW(StepNormSmoothness(-1.0), Error);
}

TEST(Skeleton, LimbLengthFunctorsHandValuesAndGradients) {
  const double a[3] = {0.0, 0.0, 1.0}, b[3] = {0.3, 0.4, 1.0}, length = 0.45;
  double r;
  ASSERT_TRUE(LimbLengthError(0.01)(a, b, &length, &r));
  EXPECT_NEAR(r, (0.5 - 0.45) / 0.01, 1e-9);
  expectGradientCheck(LimbLengthError::Create(0.01), {a, b, &length});
  // At a knot: x = (c0 + 4 c1 + c2) / 6; with c0 = c1 = c2 the knot point is the control point.
  ASSERT_TRUE(SplineLimbLengthError(0.02)(a, a, a, b, b, b, &length, &r));
  EXPECT_NEAR(r, (0.5 - 0.45) / 0.02, 1e-9);
  const double a2[3] = {0.06, 0.0, 1.0}, b2[3] = {0.3, 0.46, 1.0};  // knot a = (0.01, 0, 1), b = (0.3, 0.41, 1)
  ASSERT_TRUE(SplineLimbLengthError(0.02)(a, a, a2, b, b, b2, &length, &r));
  EXPECT_NEAR(r, (std::hypot(0.29, 0.41) - 0.45) / 0.02, 1e-9);
  expectGradientCheck(SplineLimbLengthError::Create(0.02), {a, a, a2, b, b, b2, &length});
}

/// Central differences of a plain-math term over every coordinate of `points`.
template <typename F>
void expectGradient(F&& value, std::vector<double> points, double tolerance) {
  std::vector<double> gradient(points.size(), 0.0);
  value(points.data(), gradient.data());
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!std::isfinite(points[i])) continue;
    const double keep = points[i], h = 1e-6;
    points[i] = keep + h;
    const double hi = value(points.data(), nullptr);
    points[i] = keep - h;
    const double lo = value(points.data(), nullptr);
    points[i] = keep;
    EXPECT_NEAR(gradient[i], (hi - lo) / (2.0 * h), tolerance) << i;
  }
}

TEST(Skeleton, SeedFormsHandValuesAndGradients) {
  // Two points over three frames; point 1 moves 0.1 m per frame along x, point 0 is fixed at the origin:
  // steps |dx| = 0.1 (point 1) and 0 (point 0), mean 0.05; the limb (0, 1) has lengths 0.2, 0.3, 0.4 (variance
  // 0.02 / 3 for the population variance), spread sqrt(0.02 / 3).
  std::vector<double> points = {0, 0, 0, 0.2, 0, 0, 0, 0, 0, 0.3, 0, 0, 0, 0, 0, 0.4, 0, 0};
  EXPECT_NEAR(stepNormSmoothness(points.data(), 3, 2), 0.05, 1e-15);
  const std::vector<std::pair<int, int>> limbs = {{0, 1}};
  EXPECT_NEAR(limbLengthSpread(points.data(), 3, 2, limbs), std::sqrt(0.02 / 3.0), 1e-15);
  // NaN frames are left out (the seed's nanmean).
  std::vector<double> gap = points;
  gap[9] = std::nan("");
  EXPECT_NEAR(stepNormSmoothness(gap.data(), 3, 2), 0.0, 1e-15);  // point 1's steps both touch the gap
  EXPECT_NEAR(limbLengthSpread(gap.data(), 3, 2, limbs), 0.1, 1e-15);

  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 0.2);
  std::vector<double> random(5 * 3 * 3);
  for (double& v : random) v = n(rng);
  random[7] = std::nan("");
  expectGradient([](const double* p, double* g) { return stepNormSmoothness(p, 5, 3, g); }, random, 1e-7);
  const std::vector<std::pair<int, int>> limbs3 = {{0, 1}, {1, 2}};
  expectGradient([&](const double* p, double* g) { return limbLengthSpread(p, 5, 3, limbs3, g); }, random, 1e-7);
  EXPECT_THROW(limbLengthSpread(random.data(), 5, 3, {{0, 3}}), Error);
}

}  // namespace
