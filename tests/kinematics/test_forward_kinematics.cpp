// Forward kinematics and Jacobians: known geometry, splines by hand, finite differences and autodiff.
#include <gtest/gtest.h>

#include <ceres/jet.h>
#include <mmc/kinematics.hpp>

#include <random>

namespace mmc::kinematics {

// Every class template compiles for double, float and ceres::Jet, whether or not a test calls it.
using Jet4 = ceres::Jet<double, 4>;
template class Model<double>;
template class Model<float>;
template class Model<Jet4>;
template struct Data<double>;
template struct Data<float>;
template struct Data<Jet4>;
template struct AxisFunction<float>;
template struct AxisFunction<Jet4>;
template void forwardKinematics<float>(const Model<float>&, Data<float>&, const float*, const float*);
template void forwardKinematics<Jet4>(const Model<Jet4>&, Data<Jet4>&, const Jet4*, const Jet4*);
template void computeMarkerJacobians<float>(const Model<float>&, Data<float>&, const float*);
template void computeMarkerJacobians<Jet4>(const Model<Jet4>&, Data<Jet4>&, const Jet4*);

namespace {

Transform<double> randomTransform(std::mt19937& rng, double translation = 0.3) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Transform<double> T;
  T.R = axisAngleRotation<double>(Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized(), 3.0 * u(rng));
  T.t = translation * Eigen::Vector3d(u(rng), u(rng), u(rng));
  return T;
}

// A tree with every joint type: floating root, general-axis and axis-aligned revolutes, a prismatic, a custom joint
// with spline, constant and linear axes, a mimic joint, a fixed joint; child placements (OpenSim's child offset
// frames) on four of them; shared and per-body scale groups.
Model<double> makeTestModel(unsigned seed = 7) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Model<double> m;
  const char* names[] = {"fx", "fy", "fz", "frx", "fry", "frz", "r_general", "r_y", "slide", "c_main", "c_second"};
  for (const char* n : names) m.addCoordinate({n, 0.0, -3.0, 3.0, false, true});
  using J = Joint<double>;
  Joint<double> j = J::floating(randomTransform(rng), 0);
  j.parent = -1;
  const int base = m.addBody("base", j);
  j = J::revolute(randomTransform(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)), 6);
  j.parent = base;
  j.child_from_joint = randomTransform(rng);
  const int b1 = m.addBody("b1", j);
  Transform<double> T = randomTransform(rng);
  T.R.setIdentity();
  j = J::revolute(T, Eigen::Vector3d::UnitY(), 7);
  j.parent = base;
  const int b2 = m.addBody("b2", j);
  j = J::prismatic(randomTransform(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)), 8);
  j.parent = b2;
  j.child_from_joint.t = Eigen::Vector3d(0.05, -0.1, 0.02);  // translation only
  const int b3 = m.addBody("b3", j);
  using F = AxisFunction<double>;
  const F spline = F::naturalCubicSpline({-3.0, -1.0, 0.0, 0.5, 1.5, 3.0}, {0.02, -0.01, 0.0, 0.03, 0.05, 0.04});
  std::array<CustomAxis<double>, 3> rotations = {
      CustomAxis<double>{Eigen::Vector3d::UnitX(), 9, F::identity()},
      CustomAxis<double>{Eigen::Vector3d(0.1, 0.2, 1.0), 9, spline},
      CustomAxis<double>{Eigen::Vector3d::UnitY(), 10, F::linear(0.5, 0.1)}};
  std::array<CustomAxis<double>, 3> translations = {
      CustomAxis<double>{Eigen::Vector3d::UnitY(), 9, spline},
      CustomAxis<double>{Eigen::Vector3d::UnitZ(), -1, F::constant(0.01)},
      CustomAxis<double>{Eigen::Vector3d(1.0, 0.3, 0.0), 10, F::identity()}};
  j = J::custom(randomTransform(rng), rotations, translations);
  j.parent = b1;
  j.child_from_joint = randomTransform(rng);
  const int b4 = m.addBody("b4", j);
  j = J::revolute(randomTransform(rng), Eigen::Vector3d::UnitX(), 7, F::linear(-0.7, 0.2));
  j.parent = b4;
  const int b5 = m.addBody("b5", j);
  j = J::fixed(randomTransform(rng));
  j.parent = b5;
  j.child_from_joint = randomTransform(rng);  // OpenSim child offset frames: rotation and translation
  const int b6 = m.addBody("b6", j);
  m.setScaleGroup("g_base", {base});
  m.setScaleGroup("g_shared", {b1, b2});
  m.setScaleGroup("g_b4", {b4});
  m.setScaleGroup("g_tail", {b5, b6});
  for (int b = 0; b < m.numBodies(); ++b)
    for (int k = 0; k < 2; ++k)
      m.addMarker({m.bodyName(b) + "_m" + std::to_string(k), b, 0.2 * Eigen::Vector3d(u(rng), u(rng), u(rng)),
                   MarkerKind::Tracking, 1.0});
  (void)b3;
  return m;
}

Eigen::VectorXd randomCoordinates(const Model<double>& m, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.2, 1.2);
  Eigen::VectorXd q(m.numCoordinates());
  for (int i = 0; i < q.size(); ++i) q[i] = u(rng);
  return q;
}

Eigen::VectorXd randomScales(const Model<double>& m, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.8, 1.25);
  Eigen::VectorXd s(3 * m.numScaleGroups());
  for (int i = 0; i < s.size(); ++i) s[i] = u(rng);
  return s;
}

Eigen::Matrix3Xd markers(const Model<double>& m, const Eigen::VectorXd& q, const Eigen::VectorXd& s,
                         const double* offsets = nullptr) {
  Data<double> d(m);
  computeMarkers(m, d, q.data(), s.data(), offsets);
  return d.marker_positions;
}

}  // namespace

TEST(AxisFunction, NaturalCubicSplineMatchesHandValues) {
  // Through (0,0), (1,1), (2,0) the natural spline has y''(1) = -3: y(0.5) = 0.6875, y'(0.5) = 1.125.
  const auto f = AxisFunction<double>::naturalCubicSpline({0.0, 1.0, 2.0}, {0.0, 1.0, 0.0});
  EXPECT_NEAR(f.ypp[1], -3.0, 1e-15);
  double d = 0;
  EXPECT_NEAR(f.evaluate(0.5, &d), 0.6875, 1e-15);
  EXPECT_NEAR(d, 1.125, 1e-15);
  EXPECT_NEAR(f.evaluate(1.5, &d), 0.6875, 1e-15);
  EXPECT_NEAR(d, -1.125, 1e-15);
  EXPECT_NEAR(f.evaluate(1.0), 1.0, 1e-15);
  // Linear extension with the end slope y'(0) = 1 - h (2 y''0 + y''1) / 6 = 1.5.
  EXPECT_NEAR(f.evaluate(-1.0, &d), -1.5, 1e-15);
  EXPECT_NEAR(d, 1.5, 1e-15);
  // A spline through points of a line is the line.
  const auto line = AxisFunction<double>::naturalCubicSpline({0.0, 0.3, 1.0, 2.5}, {1.0, 1.6, 3.0, 6.0});
  EXPECT_NEAR(line.evaluate(1.7, &d), 4.4, 1e-14);
  EXPECT_NEAR(d, 2.0, 1e-14);
  EXPECT_THROW(AxisFunction<double>::naturalCubicSpline({0.0, 0.0}, {1.0, 2.0}), Error);
  EXPECT_THROW(AxisFunction<double>::naturalCubicSpline({0.0}, {1.0}), Error);
}

TEST(AxisFunction, SimmSplineReproducesCubicsAndParabolas) {
  // OpenSim's SimmSpline end conditions match the third derivative of the cubic through the end knots, so it
  // reproduces any cubic exactly (a natural spline does not: the cubic's second derivative is not 0 at the ends).
  auto cubic = [](double x) { return x * x * x - 2.0 * x * x + 0.5 * x + 1.0; };
  auto cubic_slope = [](double x) { return 3.0 * x * x - 4.0 * x + 0.5; };
  const std::vector<double> xs = {-1.0, -0.3, 0.4, 0.5, 1.2, 2.0, 2.9};
  std::vector<double> ys;
  for (double x : xs) ys.push_back(cubic(x));
  const auto simm = AxisFunction<double>::simmSpline(xs, ys);
  const auto natural = AxisFunction<double>::naturalCubicSpline(xs, ys);
  double worst_natural = 0;
  for (double x = -1.0; x <= 2.9; x += 0.013) {
    double d = 0;
    EXPECT_NEAR(simm.evaluate(x, &d), cubic(x), 1e-12) << x;
    EXPECT_NEAR(d, cubic_slope(x), 1e-11) << x;
    worst_natural = std::max(worst_natural, std::abs(natural.evaluate(x) - cubic(x)));
  }
  EXPECT_GT(worst_natural, 1e-3);
  // Linear extension with the end slope outside the knots.
  double d = 0;
  EXPECT_NEAR(simm.evaluate(3.4, &d), cubic(2.9) + 0.5 * cubic_slope(2.9), 1e-11);
  EXPECT_NEAR(d, cubic_slope(2.9), 1e-11);
  // Three knots: one parabola.
  const auto parabola = AxisFunction<double>::simmSpline({0.0, 1.0, 3.0}, {0.0, 1.0, 9.0});
  EXPECT_NEAR(parabola.evaluate(2.0), 4.0, 1e-14);
  EXPECT_NEAR(parabola.evaluate(0.5), 0.25, 1e-14);
}

TEST(AxisFunction, PolynomialPiecewiseLinearAndCompositions) {
  using F = AxisFunction<double>;
  // 2 q^3 - q + 0.5 (highest order first, as OpenSim's PolynomialFunction): value and slope by hand.
  const F p = F::polynomial({2.0, 0.0, -1.0, 0.5});
  double d = 0;
  EXPECT_NEAR(p.evaluate(0.7, &d), 2 * 0.343 - 0.7 + 0.5, 1e-15);
  EXPECT_NEAR(d, 6 * 0.49 - 1.0, 1e-15);
  // Straight segments, extended with the end segments' slopes (OpenSim's PiecewiseLinearFunction).
  const F pl = F::piecewiseLinear({0.0, 1.0, 3.0}, {1.0, 3.0, 2.0});
  EXPECT_NEAR(pl.evaluate(0.5, &d), 2.0, 1e-15);
  EXPECT_NEAR(d, 2.0, 1e-15);
  EXPECT_NEAR(pl.evaluate(2.0, &d), 2.5, 1e-15);
  EXPECT_NEAR(d, -0.5, 1e-15);
  EXPECT_NEAR(pl.evaluate(-1.0), -1.0, 1e-15);
  EXPECT_NEAR(pl.evaluate(5.0), 1.0, 1e-15);
  EXPECT_THROW(F::piecewiseLinear({0.0, 0.0}, {1.0, 2.0}), Error);
  EXPECT_THROW(F::polynomial({}), Error);
  // affine, ofLinear and compose against direct evaluation, for every kind, inside and outside the knots.
  const F spline = F::simmSpline({-1.0, 0.0, 0.5, 2.0, 3.0}, {0.1, 0.0, 0.2, -0.1, 0.3});
  const F natural = F::naturalCubicSpline({-1.0, 0.0, 0.5, 2.0}, {0.1, 0.0, 0.2, -0.1});
  const F inner = F::linear(-0.8, 0.3);
  for (const F& f : {p, pl, spline, natural, F::constant(0.4), F::linear(1.5, -0.2)}) {
    const F scaled = f.affine(1.7, -0.05);
    const F of_linear = f.ofLinear(-0.8, 0.3);
    const F composed_outer = F::compose(F::linear(1.7, -0.05), f);
    const F composed_inner = F::compose(f, inner);
    for (double q = -3.0; q <= 4.0; q += 0.37) {
      EXPECT_NEAR(scaled.evaluate(q), 1.7 * f.evaluate(q) - 0.05, 1e-13);
      EXPECT_NEAR(of_linear.evaluate(q), f.evaluate(-0.8 * q + 0.3), 1e-12) << F::kindName(f.kind);
      EXPECT_NEAR(composed_outer.evaluate(q), 1.7 * f.evaluate(q) - 0.05, 1e-13);
      EXPECT_NEAR(composed_inner.evaluate(q), f.evaluate(inner.evaluate(q)), 1e-12);
      double d1 = 0, d2 = 0;
      of_linear.evaluate(q, &d1);
      f.evaluate(-0.8 * q + 0.3, &d2);
      EXPECT_NEAR(d1, -0.8 * d2, 1e-12);
    }
  }
  EXPECT_THROW(F::compose(spline, p), Error);  // two curves: not one of the kinds
}

TEST(ForwardKinematics, TwoLinkArmKnownGeometryAndScaling) {
  Model<double> m;
  m.addCoordinate({"shoulder", 0.0, -3.0, 3.0, false, true});
  m.addCoordinate({"elbow", 0.0, -3.0, 3.0, false, true});
  Transform<double> at_origin;
  const int upper = m.addBody("upper", Joint<double>::revolute(at_origin, Eigen::Vector3d::UnitZ(), 0));
  Transform<double> elbow_in_upper;
  elbow_in_upper.t = Eigen::Vector3d(0.3, 0.0, 0.0);
  auto elbow = Joint<double>::revolute(elbow_in_upper, Eigen::Vector3d::UnitZ(), 1);
  elbow.parent = upper;
  const int fore = m.addBody("fore", elbow);
  m.addMarker({"hand", fore, Eigen::Vector3d(0.25, 0.0, 0.0), MarkerKind::Anatomical, 1.0});
  m.setScaleGroup("upper", {upper});
  m.setScaleGroup("fore", {fore});
  const double a = 0.4, b = -1.1;
  const Eigen::Vector2d q(a, b);
  Data<double> d(m);
  computeMarkers(m, d, q.data());
  const Eigen::Vector3d hand(0.3 * std::cos(a) + 0.25 * std::cos(a + b), 0.3 * std::sin(a) + 0.25 * std::sin(a + b),
                             0.0);
  EXPECT_LT((d.marker_positions.col(0) - hand).norm(), 1e-15);
  // Scaling the upper arm by 2 along its x doubles the elbow's distance; scaling the forearm scales the offset.
  const Eigen::Matrix<double, 6, 1> s = (Eigen::Matrix<double, 6, 1>() << 2.0, 1.0, 1.0, 0.5, 3.0, 1.0).finished();
  computeMarkers(m, d, q.data(), s.data());
  const Eigen::Vector3d scaled(0.6 * std::cos(a) + 0.125 * std::cos(a + b), 0.6 * std::sin(a) + 0.125 * std::sin(a + b),
                               0.0);
  EXPECT_LT((d.marker_positions.col(0) - scaled).norm(), 1e-15);
  // Jacobian by hand: d/da = (-y, x), d/db = forearm part.
  computeMarkers(m, d, q.data());
  computeMarkerJacobians(m, d, q.data());
  const Eigen::Matrix3Xd J = denseMarkerJacobian(m, d, 0);
  EXPECT_NEAR(J(0, 0), -hand.y(), 1e-15);
  EXPECT_NEAR(J(1, 0), hand.x(), 1e-15);
  EXPECT_NEAR(J(0, 1), -0.25 * std::sin(a + b), 1e-15);
  EXPECT_NEAR(J(1, 1), 0.25 * std::cos(a + b), 1e-15);
}

TEST(ForwardKinematics, CustomJointMatchesHandComposition) {
  // One custom joint: translate by (spline(q) along y, 0.01 along z) then rotate X(q) Z(0.5 q).
  Model<double> m;
  m.addCoordinate({"q", 0.0, -2.0, 2.0, false, true});
  using F = AxisFunction<double>;
  const F spline = F::naturalCubicSpline({0.0, 1.0, 2.0}, {0.0, 1.0, 0.0});
  std::array<CustomAxis<double>, 3> rot = {CustomAxis<double>{Eigen::Vector3d::UnitX(), 0, F::identity()},
                                           CustomAxis<double>{Eigen::Vector3d::UnitZ(), 0, F::linear(0.5, 0.0)},
                                           CustomAxis<double>{}};
  std::array<CustomAxis<double>, 3> tra = {CustomAxis<double>{Eigen::Vector3d::UnitY(), 0, spline},
                                           CustomAxis<double>{Eigen::Vector3d::UnitZ(), -1, F::constant(0.01)},
                                           CustomAxis<double>{}};
  Transform<double> placement;
  placement.t = Eigen::Vector3d(0.1, 0.0, 0.0);
  const int body = m.addBody("b", Joint<double>::custom(placement, rot, tra));
  m.addMarker({"p", body, Eigen::Vector3d(0.0, -0.4, 0.0), MarkerKind::Anatomical, 1.0});
  const double q = 0.5;
  Data<double> d(m);
  computeMarkers(m, d, &q);
  const Eigen::Vector3d origin(0.1, 0.6875, 0.01);
  const Eigen::Matrix3d R = axisAngleRotation<double>(Eigen::Vector3d::UnitX(), q) *
                            axisAngleRotation<double>(Eigen::Vector3d::UnitZ(), 0.5 * q);
  EXPECT_LT((d.marker_positions.col(0) - (origin + R * Eigen::Vector3d(0.0, -0.4, 0.0))).norm(), 1e-15);
}

TEST(ForwardKinematics, ChildPlacementAndOpenSimScalingMatchHandComposition) {
  // X_PB = X_PF X_FM(q) inv(X_BM), OpenSim's joint semantics, and its ScaleTool: p_PF scales with the parent's
  // factors, p_BM with the child's, a spline translation along unit axis a by the scalar |a| . s_parent.
  Model<double> m;
  m.addCoordinate({"q", 0.0, -2.0, 2.0, false, true});
  using F = AxisFunction<double>;
  const F spline = F::simmSpline({0.0, 1.0, 2.0, 3.0}, {0.0, 0.02, 0.01, 0.05});
  const Eigen::Vector3d a = Eigen::Vector3d(0.6, -0.8, 0.0);
  std::array<CustomAxis<double>, 3> rot = {CustomAxis<double>{Eigen::Vector3d::UnitZ(), 0, F::identity()},
                                           CustomAxis<double>{}, CustomAxis<double>{}};
  std::array<CustomAxis<double>, 3> tra = {CustomAxis<double>{a, 0, spline}, CustomAxis<double>{},
                                           CustomAxis<double>{}};
  Transform<double> parent_from_parent;  // a fixed root body "p" at the origin
  const int p = m.addBody("p", Joint<double>::fixed(parent_from_parent));
  Transform<double> X_PF, X_BM;
  X_PF.R = axisAngleRotation<double>(Eigen::Vector3d(1.0, 2.0, 0.5).normalized(), 0.7);
  X_PF.t = Eigen::Vector3d(0.1, -0.3, 0.2);
  X_BM.R = axisAngleRotation<double>(Eigen::Vector3d(-0.3, 0.2, 1.0).normalized(), -0.4);
  X_BM.t = Eigen::Vector3d(0.02, 0.25, -0.05);
  Joint<double> j = Joint<double>::custom(X_PF, rot, tra);
  j.parent = p;
  j.child_from_joint = X_BM;
  const int b = m.addBody("b", j);
  const Eigen::Vector3d o(0.05, -0.4, 0.1);
  m.addMarker({"mk", b, o, MarkerKind::Anatomical, 1.0});
  m.setScaleGroup("p", {p});
  m.setScaleGroup("b", {b});
  const double q = 1.3;
  const Eigen::Vector3d sp(1.1, 0.9, 1.2), sb(0.8, 1.15, 1.05);
  Eigen::VectorXd s(6);
  s << sp, sb;
  Data<double> d(m);
  computeMarkers(m, d, &q, s.data());
  const double sigma = 0.6 * sp.x() + 0.8 * sp.y();
  const Eigen::Matrix3d R_FM = axisAngleRotation<double>(Eigen::Vector3d::UnitZ(), q);
  const Eigen::Vector3d p_FM = a * spline.evaluate(q) * sigma;
  const Eigen::Matrix3d R_PB = X_PF.R * R_FM * X_BM.R.transpose();
  const Eigen::Vector3d p_PB = X_PF.t.cwiseProduct(sp) + X_PF.R * p_FM - R_PB * X_BM.t.cwiseProduct(sb);
  EXPECT_LT((d.world_from_body[b].R - R_PB).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((d.world_from_body[b].t - p_PB).norm(), 1e-15);
  EXPECT_LT((d.marker_positions.col(0) - (p_PB + R_PB * o.cwiseProduct(sb))).norm(), 1e-15);
  // The joint frame M sits where the child places it: world_from_body * X_BM (scaled) = world_from_joint.
  const Eigen::Vector3d joint_origin = X_PF.t.cwiseProduct(sp) + X_PF.R * p_FM;
  EXPECT_LT((d.world_from_body[b].t + d.world_from_body[b].R * X_BM.t.cwiseProduct(sb) - joint_origin).norm(),
            1e-15);
}

TEST(ForwardKinematics, MarkerJacobianMatchesCentralDifferences) {
  const Model<double> m = makeTestModel();
  std::mt19937 rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::VectorXd q = randomCoordinates(m, rng), s = randomScales(m, rng);
    Data<double> d(m);
    computeMarkers(m, d, q.data(), s.data());
    computeMarkerJacobians(m, d, q.data());
    const double h = 1e-6;
    for (int c = 0; c < m.numCoordinates(); ++c) {
      Eigen::VectorXd qp = q, qm = q;
      qp[c] += h;
      qm[c] -= h;
      const Eigen::Matrix3Xd numeric = (markers(m, qp, s) - markers(m, qm, s)) / (2 * h);
      for (int k = 0; k < m.numMarkers(); ++k) {
        const Eigen::Vector3d analytic = denseMarkerJacobian(m, d, k).col(c);
        EXPECT_LT((analytic - numeric.col(k)).norm(), 1e-6 * std::max(1.0, analytic.norm()))
            << "marker " << m.marker(k).name << " coordinate " << m.coordinate(c).name;
      }
    }
  }
}

TEST(ForwardKinematics, MarkerJacobianMatchesAutodiff) {
  const Model<double> m = makeTestModel();
  using Jet = ceres::Jet<double, 11>;
  ASSERT_EQ(m.numCoordinates(), 11);
  const Model<Jet> mj = m.cast<Jet>();
  std::mt19937 rng(5);
  double worst = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::VectorXd q = randomCoordinates(m, rng), s = randomScales(m, rng);
    Data<double> d(m);
    computeMarkers(m, d, q.data(), s.data());
    computeMarkerJacobians(m, d, q.data());
    std::vector<Jet> qj(q.size()), sj(s.size());
    for (int i = 0; i < q.size(); ++i) qj[i] = Jet(q[i], i);
    for (int i = 0; i < s.size(); ++i) sj[i] = Jet(s[i]);
    Data<Jet> dj(mj);
    computeMarkers(mj, dj, qj.data(), sj.data());
    for (int k = 0; k < m.numMarkers(); ++k) {
      const Eigen::Matrix3Xd analytic = denseMarkerJacobian(m, d, k);
      for (int r = 0; r < 3; ++r) {
        EXPECT_NEAR(dj.marker_positions(r, k).a, d.marker_positions(r, k), 1e-14);
        for (int c = 0; c < m.numCoordinates(); ++c) {
          const double ad = dj.marker_positions(r, k).v[c];
          const double err = std::abs(ad - analytic(r, c)) / std::max(1.0, std::abs(ad));
          worst = std::max(worst, err);
        }
      }
    }
  }
  EXPECT_LT(worst, 1e-12);
}

TEST(ForwardKinematics, ScaleAndOffsetJacobiansMatchCentralDifferences) {
  const Model<double> m = makeTestModel();
  std::mt19937 rng(11);
  const double h = 1e-6;
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::VectorXd q = randomCoordinates(m, rng), s = randomScales(m, rng);
    Eigen::Matrix3Xd offsets(3, m.numMarkers());
    for (int k = 0; k < m.numMarkers(); ++k) offsets.col(k) = m.marker(k).offset + 0.01 * Eigen::Vector3d::Random();
    Data<double> d(m);
    computeMarkers(m, d, q.data(), s.data(), offsets.data());
    Eigen::Matrix3Xd Js(3, s.size());
    for (int k = 0; k < m.numMarkers(); ++k) {
      markerScaleJacobian(m, d, k, Js, offsets.data());
      for (int i = 0; i < s.size(); ++i) {
        Eigen::VectorXd sp = s, sm = s;
        sp[i] += h;
        sm[i] -= h;
        const Eigen::Vector3d numeric =
            (markers(m, q, sp, offsets.data()).col(k) - markers(m, q, sm, offsets.data()).col(k)) / (2 * h);
        EXPECT_LT((Js.col(i) - numeric).norm(), 1e-8) << "marker " << m.marker(k).name << " scale " << i;
      }
      const Eigen::Matrix3d Jo = markerOffsetJacobian(m, d, k);
      for (int i = 0; i < 3; ++i) {
        Eigen::Matrix3Xd op = offsets, om = offsets;
        op(i, k) += h;
        om(i, k) -= h;
        const Eigen::Vector3d numeric =
            (markers(m, q, s, op.data()).col(k) - markers(m, q, s, om.data()).col(k)) / (2 * h);
        EXPECT_LT((Jo.col(i) - numeric).norm(), 1e-8);
      }
    }
  }
}

TEST(ForwardKinematics, ScaleJacobianMatchesAutodiffAndSplineExtrapolationIsDifferentiated) {
  // Scales as Jet variables, and coordinates beyond the spline knots (|q| > 3), where the spline extends linearly.
  const Model<double> m = makeTestModel();
  const int ns = 3 * m.numScaleGroups();
  ASSERT_EQ(ns, 12);
  using Jet = ceres::Jet<double, 12>;
  const Model<Jet> mj = m.cast<Jet>();
  std::mt19937 rng(23);
  for (int trial = 0; trial < 10; ++trial) {
    Eigen::VectorXd q = randomCoordinates(m, rng) * 3.5;  // up to +-4.2: the spline's linear extension
    const Eigen::VectorXd s = randomScales(m, rng);
    Data<double> d(m);
    computeMarkers(m, d, q.data(), s.data());
    computeMarkerJacobians(m, d, q.data());
    std::vector<Jet> qj(q.size()), sj(ns);
    for (int i = 0; i < q.size(); ++i) qj[i] = Jet(q[i]);
    for (int i = 0; i < ns; ++i) sj[i] = Jet(s[i], i);
    Data<Jet> dj(mj);
    computeMarkers(mj, dj, qj.data(), sj.data());
    Eigen::Matrix3Xd Js;
    for (int k = 0; k < m.numMarkers(); ++k) {
      markerScaleJacobian(m, d, k, Js);
      for (int r = 0; r < 3; ++r)
        for (int i = 0; i < ns; ++i) EXPECT_NEAR(Js(r, i), dj.marker_positions(r, k).v[i], 1e-13);
    }
    // The q Jacobian in the extrapolated range, against central differences.
    const double h = 1e-6;
    for (int c = 9; c < 11; ++c) {  // the custom joint's spline-driven coordinates
      Eigen::VectorXd qp = q, qm = q;
      qp[c] += h;
      qm[c] -= h;
      const Eigen::Matrix3Xd numeric = (markers(m, qp, s) - markers(m, qm, s)) / (2 * h);
      for (int k = 0; k < m.numMarkers(); ++k)
        EXPECT_LT((denseMarkerJacobian(m, d, k).col(c) - numeric.col(k)).norm(), 1e-6);
    }
  }
}

TEST(ForwardKinematics, DataOfAnotherModelIsAnErrorNotACorruption) {
  Model<double> m = makeTestModel();
  Data<double> d(m);
  m.addMarker({"extra", 0, Eigen::Vector3d::Zero(), MarkerKind::Tracking, 1.0});
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(m.numCoordinates());
  EXPECT_THROW(computeMarkers(m, d, q.data()), Error);
  Data<double> fresh(m);
  EXPECT_NO_THROW(computeMarkers(m, fresh, q));
  EXPECT_THROW(computeMarkers(m, fresh, Eigen::VectorXd(Eigen::VectorXd::Zero(3))), Error);
}

TEST(ForwardKinematics, FloatAgreesWithDouble) {
  const Model<double> m = makeTestModel();
  const Model<float> mf = m.cast<float>();
  std::mt19937 rng(2);
  const Eigen::VectorXd q = randomCoordinates(m, rng), s = randomScales(m, rng);
  const Eigen::VectorXf qf = q.cast<float>(), sf = s.cast<float>();
  Data<float> df(mf);
  computeMarkers(mf, df, qf.data(), sf.data());
  EXPECT_LT((df.marker_positions.cast<double>() - markers(m, q, s)).cwiseAbs().maxCoeff(), 1e-5);
}

TEST(Model, RejectsBadConstruction) {
  Model<double> m;
  m.addCoordinate({"q", 0.0, -1.0, 1.0, false, true});
  EXPECT_THROW(m.addCoordinate({"q", 0.0, -1.0, 1.0, false, true}), Error);
  EXPECT_THROW(m.addCoordinate({"bad", 0.0, 1.0, -1.0, false, true}), Error);
  auto j = Joint<double>::revolute(Transform<double>(), Eigen::Vector3d::UnitZ(), 3);
  EXPECT_THROW(m.addBody("b", j), Error);
  j = Joint<double>::revolute(Transform<double>(), Eigen::Vector3d::Zero(), 0);
  EXPECT_THROW(m.addBody("b", j), Error);
  j = Joint<double>::revolute(Transform<double>(), Eigen::Vector3d::UnitZ(), 0);
  j.parent = 4;
  EXPECT_THROW(m.addBody("b", j), Error);
  j.parent = -1;
  EXPECT_EQ(m.addBody("b", j), 0);
  EXPECT_THROW(m.addBody("b", j), Error);
  EXPECT_THROW(m.addMarker({"m", 2, Eigen::Vector3d::Zero(), MarkerKind::Tracking, 1.0}), Error);
  EXPECT_THROW(m.addMarker({"m", 0, Eigen::Vector3d(0.0, NAN, 0.0), MarkerKind::Tracking, 1.0}), Error);
  EXPECT_THROW(m.addMarker({"m", 0, Eigen::Vector3d::Zero(), MarkerKind::Tracking, -1.0}), Error);
  EXPECT_THROW(m.addCoordinate({"nan_limit", 0.0, NAN, 1.0, false, true}), Error);
  Transform<double> sheared;
  sheared.R(0, 1) = 0.5;
  auto bad = Joint<double>::fixed(sheared);
  bad.parent = 0;
  EXPECT_THROW(m.addBody("sheared", bad), Error);
  Transform<double> nan_placement;
  nan_placement.t.x() = NAN;
  bad = Joint<double>::fixed(nan_placement);
  bad.parent = 0;
  EXPECT_THROW(m.addBody("nan", bad), Error);
  // A body belongs to one scale group; a group needs bodies.
  m.setScaleGroup("g", {0});
  EXPECT_THROW(m.setScaleGroup("h", {0}), Error);
  EXPECT_THROW(m.setScaleGroup("empty", {}), Error);
  // A spline not built by cubicSpline() evaluates to NaN, not to a number.
  AxisFunction<double> broken;
  broken.kind = AxisFunction<double>::Kind::CubicSpline;
  EXPECT_TRUE(std::isnan(broken.evaluate(0.3)));
}

}  // namespace mmc::kinematics
