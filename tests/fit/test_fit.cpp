// Biomechanical fitting: the marker, limit and prior functors (analytic vs autodiff vs finite differences with
// ceres::GradientChecker, hand values), per-frame IK against known poses of the full-body model, and the subject fit
// against a subject with known scales, marker offsets and motion.
#include <gtest/gtest.h>

#include <mmc/costs/marker.hpp>
#include <mmc/fit/ik.hpp>
#include <mmc/fit/subject_fit.hpp>
#include <mmc/io/load_model.hpp>

#include <ceres/gradient_checker.h>

#include <random>

namespace mmc {
namespace {

const std::string kRoot = MMC_SOURCE_DIR;

const kinematics::Model<double>& movi() {
  static const kinematics::Model<double> model = io::loadModel(
      kRoot + "/models/rajagopal_neck/rajagopal_neck.urdf", kRoot + "/models/rajagopal_neck/markers_movi87.toml");
  return model;
}

/// A pose inside the limits: the defaults plus uniform draws over +-`fraction` of each finite range (clamped),
/// pelvis translation and heading set.
Eigen::VectorXd randomPose(const kinematics::Model<double>& model, std::mt19937& rng, double fraction = 0.25) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::VectorXd q = model.defaultCoordinates();
  for (int c = 0; c < model.numCoordinates(); ++c) {
    const auto& k = model.coordinate(c);
    if (k.locked) continue;
    if (std::isfinite(k.lower) && std::isfinite(k.upper)) {
      const double mid = std::clamp(q[c], k.lower, k.upper);
      q[c] = std::clamp(mid + fraction * (k.upper - k.lower) * u(rng), k.lower, k.upper);
    }
  }
  q[model.findCoordinate("pelvis_tx")] = 0.5 * u(rng);
  q[model.findCoordinate("pelvis_tz")] = 0.5 * u(rng);
  q[model.findCoordinate("pelvis_ty")] = 0.93 + 0.02 * u(rng);
  q[model.findCoordinate("pelvis_rotation")] = 3.0 * u(rng);
  return q;
}

/// A subject with scales and offsets away from the model's: every group scaled by `overall` with per-axis
/// deviations up to 4 %, every offset moved up to 1.5 cm per axis.
Subject perturbedSubject(const kinematics::Model<double>& model, std::mt19937& rng, double overall) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<std::string> groups, markers;
  for (int g = 0; g < model.numScaleGroups(); ++g) groups.push_back(model.scaleGroupName(g));
  for (int m = 0; m < model.numMarkers(); ++m) markers.push_back(model.marker(m).name);
  Subject s(groups, markers);
  for (int g = 0; g < model.numScaleGroups(); ++g)
    for (int i = 0; i < 3; ++i) s.group_scales(i, g) = overall * (1.0 + 0.04 * u(rng));
  s.marker_offsets = model.markerOffsets();
  for (int m = 0; m < model.numMarkers(); ++m)
    for (int i = 0; i < 3; ++i) s.marker_offsets(i, m) += 0.015 * u(rng);
  return s;
}

ceres::NumericDiffOptions numericOptions() {
  ceres::NumericDiffOptions options;
  options.ridders_relative_initial_step_size = 1e-5;
  return options;
}

// --- the marker residual -----------------------------------------------------------------------------------------

struct MarkerCase {
  const kinematics::Model<double>& model = movi();
  std::mt19937 rng{7};
  Eigen::VectorXd q = randomPose(model, rng);
  Subject subject = perturbedSubject(model, rng, 1.05);
  std::vector<std::vector<double>> blocks;  // q, the path's scale groups, the offset
  std::vector<const double*> pointers;

  explicit MarkerCase(int marker) {
    blocks.emplace_back(q.data(), q.data() + q.size());
    for (int g : costs::markerScaleGroups(model, marker))
      blocks.emplace_back(subject.group_scales.col(g).data(), subject.group_scales.col(g).data() + 3);
    blocks.emplace_back(subject.marker_offsets.col(marker).data(), subject.marker_offsets.col(marker).data() + 3);
    for (auto& b : blocks) pointers.push_back(b.data());
  }
};

TEST(MarkerCost, ResidualIsTheForwardKinematicsMarkerMinusTheTarget) {
  for (const char* name : {"rtoe", "lfin", "pelv", "head"}) {
    const int m = movi().findMarker(name);
    ASSERT_GE(m, 0) << name;
    MarkerCase c(m);
    kinematics::Data<double> data(c.model);
    kinematics::computeMarkers(c.model, data, c.q.data(), c.subject.group_scales.data(),
                               c.subject.marker_offsets.data());
    const Eigen::Vector3d target(0.3, -0.2, 1.1);
    const costs::MarkerCost cost(c.model, m, target, Eigen::Matrix3Xd::Ones(3, c.model.numScaleGroups()),
                                 c.model.markerOffsets());
    Eigen::Vector3d r;
    ASSERT_TRUE(cost.Evaluate(c.pointers.data(), r.data(), nullptr));
    EXPECT_LT((r - (data.marker_positions.col(m) - target)).norm(), 1e-12) << name;
  }
}

TEST(MarkerCost, AnalyticJacobianMatchesFiniteDifferencesAndAutodiff) {
  for (const char* name : {"rtoe", "lfin", "rkne", "lfronthead"}) {
    const int m = movi().findMarker(name);
    MarkerCase c(m);
    const Eigen::Vector3d target(0.1, 0.2, 0.9);
    const Eigen::Matrix3Xd base_scales = Eigen::Matrix3Xd::Ones(3, c.model.numScaleGroups());
    const costs::MarkerCost analytic(c.model, m, target, base_scales, c.model.markerOffsets());
    const ceres::NumericDiffOptions numeric = numericOptions();
    ceres::GradientChecker checker(&analytic, static_cast<const std::vector<const ceres::Manifold*>*>(nullptr),
                                   numeric);
    ceres::GradientChecker::ProbeResults results;
    EXPECT_TRUE(checker.Probe(c.pointers.data(), 1e-6, &results)) << name << "\n" << results.error_log;

    std::unique_ptr<ceres::CostFunction> autodiff(
        costs::MarkerCostFunctor<4>::Create(c.model, m, target, base_scales, c.model.markerOffsets()));
    ASSERT_EQ(autodiff->parameter_block_sizes(), analytic.parameter_block_sizes());
    std::vector<std::vector<double>> Ja(c.blocks.size()), Jd(c.blocks.size());
    std::vector<double*> pa, pd;
    for (std::size_t k = 0; k < c.blocks.size(); ++k) {
      Ja[k].resize(3 * c.blocks[k].size());
      Jd[k].resize(3 * c.blocks[k].size());
      pa.push_back(Ja[k].data());
      pd.push_back(Jd[k].data());
    }
    Eigen::Vector3d ra, rd;
    ASSERT_TRUE(analytic.Evaluate(c.pointers.data(), ra.data(), pa.data()));
    ASSERT_TRUE(autodiff->Evaluate(c.pointers.data(), rd.data(), pd.data()));
    EXPECT_LT((ra - rd).norm(), 1e-12);
    for (std::size_t k = 0; k < c.blocks.size(); ++k)
      for (std::size_t i = 0; i < Ja[k].size(); ++i) EXPECT_NEAR(Ja[k][i], Jd[k][i], 1e-10) << name << " block " << k;
  }
}

TEST(MarkerCost, SharedFrameKinematicsGivesTheStandaloneValues) {
  const int m = movi().findMarker("lhee");
  MarkerCase c(m);
  const Eigen::Vector3d target(0.0, 0.0, 0.05);
  costs::FrameKinematics frame(c.model, c.q.data(), c.subject.group_scales.data(), c.subject.marker_offsets.data());
  costs::FrameKinematicsCallback callback({&frame});
  callback.PrepareForEvaluation(true, true);
  const costs::MarkerCost cached(c.model, m, target, &frame);
  const costs::MarkerCost standalone(c.model, m, target, Eigen::Matrix3Xd::Ones(3, c.model.numScaleGroups()),
                                     c.model.markerOffsets());
  std::vector<const double*> live{c.q.data()};
  for (int g : cached.scaleGroups()) live.push_back(c.subject.group_scales.col(g).data());
  live.push_back(c.subject.marker_offsets.col(m).data());
  std::vector<std::vector<double>> J1, J2;
  std::vector<double*> p1, p2;
  for (int size : cached.parameter_block_sizes()) {
    J1.emplace_back(3 * size);
    J2.emplace_back(3 * size);
  }
  for (std::size_t k = 0; k < J1.size(); ++k) {
    p1.push_back(J1[k].data());
    p2.push_back(J2[k].data());
  }
  Eigen::Vector3d r1, r2;
  ASSERT_TRUE(cached.Evaluate(live.data(), r1.data(), p1.data()));
  ASSERT_TRUE(standalone.Evaluate(live.data(), r2.data(), p2.data()));
  EXPECT_LT((r1 - r2).norm(), 1e-14);
  for (std::size_t k = 0; k < J1.size(); ++k)
    for (std::size_t i = 0; i < J1[k].size(); ++i) EXPECT_DOUBLE_EQ(J1[k][i], J2[k][i]);
}

TEST(MarkerCost, RefusesBadInput) {
  EXPECT_THROW(costs::MarkerCost(movi(), 999, Eigen::Vector3d::Zero(), Eigen::Matrix3Xd::Ones(3, 19),
                                 movi().markerOffsets()),
               Error);
  EXPECT_THROW(costs::MarkerCost(movi(), 0, Eigen::Vector3d(NAN, 0, 0), Eigen::Matrix3Xd::Ones(3, 19),
                                 movi().markerOffsets()),
               Error);
  EXPECT_THROW(costs::MarkerCost(movi(), 0, Eigen::Vector3d::Zero(), Eigen::Matrix3Xd::Ones(3, 2),
                                 movi().markerOffsets()),
               Error);
}

// --- limits, tasks, priors ---------------------------------------------------------------------------------------

TEST(CoordinateTermsCost, SoftLimitIsZeroInsideAndWeightedOutside) {
  const std::vector<costs::CoordinateTerm> terms = {{0, -0.5, 0.5, 5.0}, {1, -1.0, 1.0, 5.0}, {2, 0.3, 0.3, 2.0}};
  const costs::CoordinateTermsCost cost(3, terms);
  const double q[3] = {0.7, -0.2, 0.0};
  const double* p[1] = {q};
  double r[3];
  ASSERT_TRUE(cost.Evaluate(p, r, nullptr));
  EXPECT_NEAR(r[0], std::sqrt(5.0) * 0.2, 1e-15);  // 0.5 r^2 = 0.5 * 5 * 0.2^2
  EXPECT_EQ(r[1], 0.0);
  EXPECT_NEAR(r[2], std::sqrt(2.0) * -0.3, 1e-15);  // a task pulls toward 0.3
  ceres::GradientChecker checker(&cost, static_cast<const std::vector<const ceres::Manifold*>*>(nullptr),
                                 numericOptions());
  ceres::GradientChecker::ProbeResults results;
  EXPECT_TRUE(checker.Probe(p, 1e-7, &results)) << results.error_log;
  const auto limits = costs::softJointLimits(movi(), 5.0);
  EXPECT_GE(limits.size(), 30u);
  for (const auto& t : limits) EXPECT_FALSE(movi().coordinate(t.coordinate).locked);
}

TEST(SubjectPriors, HandValues) {
  const double s[3] = {1.1, 1.0, 0.9}, s0 = 1.0, left[3] = {1.0, 1.0, 1.0};
  double r[3];
  costs::ScalePrior(0.25)(s, &s0, r);
  EXPECT_NEAR(r[0], 0.05, 1e-15);
  EXPECT_NEAR(r[2], -0.05, 1e-15);
  costs::SymmetryPrior(4.0)(s, left, r);
  EXPECT_NEAR(r[0], 0.2, 1e-15);
  costs::OffsetPrior(Eigen::Vector3d(0.01, 0.0, 0.0), 100.0)(left, r);
  EXPECT_NEAR(r[0], 10.0 * 0.99, 1e-12);
}

TEST(MarkerScaleGroups, FootMarkerDependsOnTheLegAndPelvis) {
  const auto& model = movi();
  const auto groups = costs::markerScaleGroups(model, model.findMarker("rtoe"));
  std::vector<std::string> names;
  for (int g : groups) names.push_back(model.scaleGroupName(g));
  for (const char* expected : {"pelvis", "femur_r", "tibia_r", "talus_r", "calcn_r"})
    EXPECT_NE(std::find(names.begin(), names.end(), expected), names.end()) << expected;
  EXPECT_EQ(std::find(names.begin(), names.end(), "femur_l"), names.end());
}

// --- per-frame IK -------------------------------------------------------------------------------------------------

struct IkCase {
  const kinematics::Model<double>& model = movi();
  kinematics::Data<double> data{model};
  Eigen::Matrix3Xd scales = Eigen::Matrix3Xd::Ones(3, model.numScaleGroups());
  Eigen::Matrix3Xd offsets = model.markerOffsets();
  Eigen::Matrix3Xd targets;
  Eigen::VectorXd weights = Eigen::VectorXd::Ones(model.numMarkers());

  void markersAt(const Eigen::VectorXd& q) {
    kinematics::computeMarkers(model, data, q.data(), scales.data(), offsets.data());
    targets = data.marker_positions;
  }
  double maxCoordinateError(const Eigen::VectorXd& a, const Eigen::VectorXd& b, std::string* worst = nullptr) const {
    // Coordinates that move a marker (MOVI has no marker on the toes: mtp is not observable).
    std::vector<bool> observed(model.numCoordinates(), false);
    for (const auto& m : model.markers())
      for (int c : model.supportCoordinates(m.body)) observed[c] = true;
    double e = 0.0;
    for (int c = 0; c < model.numCoordinates(); ++c)
      if (!model.coordinate(c).locked && observed[c] && std::abs(a[c] - b[c]) > e) {
        e = std::abs(a[c] - b[c]);
        if (worst) *worst = model.coordinate(c).name;
      }
    return e;
  }
};

TEST(IkSolver, FindsTheHeadingAndTheRootOfTheFullBodyModel) {
  const fit::IkSolver solver(movi(), {});
  ASSERT_GE(solver.headingCoordinate(), 0);
  EXPECT_EQ(movi().coordinate(solver.headingCoordinate()).name, "pelvis_rotation");
  EXPECT_EQ(solver.rootCoordinates().size(), 6u);
}

TEST(IkSolver, RecoversKnownPosesFromExactMarkersWarmAndCold) {
  IkCase c;
  std::mt19937 rng(3);
  fit::IkOptions options;
  options.soft_limits = false;
  fit::IkSolver solver(c.model, options);
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::VectorXd truth = randomPose(c.model, rng, 0.15);
    c.markersAt(truth);
    // Warm: from a pose 0.1 rad away on every coordinate.
    Eigen::VectorXd q = truth;
    for (int k = 0; k < q.size(); ++k)
      if (!c.model.coordinate(k).locked) q[k] += (k % 2 ? 0.1 : -0.1);
    const fit::FrameIk warm = solver.solve(c.scales.data(), c.offsets.data(), c.targets, c.weights, q);
    ASSERT_TRUE(warm.solved);
    EXPECT_LT(warm.rms_m, 1e-7) << trial;
    std::string worst;
    EXPECT_LT(c.maxCoordinateError(q, truth, &worst), 1e-5) << trial << " " << worst;
    // Cold: from nothing, whatever the heading.
    Eigen::VectorXd cold;
    const fit::FrameIk r = solver.solveCold(c.scales.data(), c.offsets.data(), c.targets, c.weights, cold);
    ASSERT_TRUE(r.solved);
    EXPECT_LT(r.rms_m, 1e-6) << trial << " heading " << truth[c.model.findCoordinate("pelvis_rotation")];
  }
}

TEST(IkSolver, HuberLossResistsOneWrongMarkerAndTooFewMarkersAreRefused) {
  IkCase c;
  std::mt19937 rng(5);
  const Eigen::VectorXd truth = randomPose(c.model, rng, 0.15);
  c.markersAt(truth);
  const Eigen::Matrix3Xd clean = c.targets;
  Eigen::Matrix3Xd noisy = clean;
  const int rfin = c.model.findMarker("rfin"), rwri = c.model.findMarker("rwri");
  noisy.col(rfin) += Eigen::Vector3d(0.3, 0.0, 0.0);  // a 30 cm outlier on the hand
  auto wristError = [&](double huber) {
    fit::IkOptions o;
    o.huber_m = huber;
    fit::IkSolver solver(c.model, o);
    Eigen::VectorXd q = truth;
    EXPECT_TRUE(solver.solve(c.scales.data(), c.offsets.data(), noisy, c.weights, q).solved);
    kinematics::computeMarkers(c.model, c.data, q.data(), c.scales.data(), c.offsets.data());
    return (c.data.marker_positions.col(rwri) - clean.col(rwri)).norm();
  };
  const double robust = wristError(0.03), plain = wristError(INFINITY);
  EXPECT_GT(plain, 0.01);
  EXPECT_LT(robust, 0.5 * plain) << "robust " << robust << " m, least squares " << plain << " m";
  Eigen::VectorXd few = Eigen::VectorXd::Zero(c.model.numMarkers());
  few.head(4).setOnes();
  fit::IkSolver solver(c.model, {});
  Eigen::VectorXd q = truth;
  EXPECT_FALSE(solver.solve(c.scales.data(), c.offsets.data(), clean, few, q).solved);
}

TEST(IkSolver, HardLimitsHoldTheRangeSoftLimitsPullTowardItNoneFollowsTheMarkers) {
  IkCase c;
  std::mt19937 rng(9);
  Eigen::VectorXd truth = randomPose(c.model, rng, 0.1);
  const int knee = c.model.findCoordinate("knee_angle_r");
  const double upper = c.model.coordinate(knee).upper;
  truth[knee] = upper + 0.3;  // markers of a knee bent 0.3 rad past its range
  c.markersAt(truth);
  auto solvedKnee = [&](bool soft, bool hard) {
    fit::IkOptions o;
    o.soft_limits = soft;
    o.hard_limits = hard;
    fit::IkSolver solver(c.model, o);
    Eigen::VectorXd q = truth;
    q[knee] = upper - 0.2;
    EXPECT_TRUE(solver.solve(c.scales.data(), c.offsets.data(), c.targets, c.weights, q).solved);
    return q[knee];
  };
  EXPECT_NEAR(solvedKnee(false, false), upper + 0.3, 1e-6);
  EXPECT_LE(solvedKnee(false, true), upper + 1e-12);
  const double soft = solvedKnee(true, false);
  EXPECT_GT(soft, upper + 0.01);
  EXPECT_LT(soft, upper + 0.29);
}

// --- the subject fit ----------------------------------------------------------------------------------------------

/// A walking-like motion: sinusoids on the legs, arms, pelvis and trunk, moving forward at 1 m/s.
Motion testMotion(const kinematics::Model<double>& model, int frames, double fps) {
  std::vector<std::string> names;
  for (const auto& c : model.coordinates()) names.push_back(c.name);
  Motion motion(frames, names, fps);
  const double w = 2.0 * 3.14159265358979 * 0.9;
  auto set = [&](int f, const char* name, double value) { motion.at(f, model.findCoordinate(name)) = value; };
  for (int f = 0; f < frames; ++f) {
    const double t = f / fps;
    motion.row(f) = model.defaultCoordinates();
    set(f, "pelvis_tx", -1.0 + 1.0 * t);
    set(f, "pelvis_ty", 0.93 + 0.01 * std::sin(2 * w * t));
    set(f, "pelvis_rotation", 0.3 + 0.1 * std::sin(w * t));
    set(f, "pelvis_list", 0.05 * std::sin(w * t));
    set(f, "pelvis_tilt", 0.05 * std::sin(2 * w * t));
    for (int side = 0; side < 2; ++side) {
      const std::string s = side ? "_l" : "_r";
      const double phase = side ? 3.14159265358979 : 0.0;
      set(f, ("hip_flexion" + s).c_str(), 0.35 * std::sin(w * t + phase) + 0.1);
      set(f, ("hip_adduction" + s).c_str(), 0.08 * std::sin(w * t + phase + 1.0));
      set(f, ("hip_rotation" + s).c_str(), 0.1 * std::sin(w * t + phase + 0.5));
      set(f, ("knee_angle" + s).c_str(), 0.6 + 0.55 * std::sin(w * t + phase + 1.5));
      set(f, ("ankle_angle" + s).c_str(), 0.25 * std::sin(w * t + phase + 2.0));
      set(f, ("arm_flex" + s).c_str(), 0.4 * std::sin(w * t + phase + 3.14159));
      set(f, ("arm_add" + s).c_str(), -0.2 + 0.1 * std::sin(w * t));
      set(f, ("elbow_flex" + s).c_str(), 0.8 + 0.5 * std::sin(w * t + phase));
      set(f, ("pro_sup" + s).c_str(), 0.8 + 0.3 * std::sin(w * t));
    }
    set(f, "lumbar_extension", 0.1 * std::sin(w * t));
    set(f, "lumbar_bending", 0.05 * std::sin(w * t + 1.0));
    set(f, "lumbar_rotation", 0.1 * std::sin(w * t + 2.0));
    set(f, "neck_flexion", 0.1 * std::sin(w * t));
  }
  return motion;
}

MarkerTrajectories exactMarkers(const kinematics::Model<double>& model, const Motion& motion, const Subject& s) {
  std::vector<std::string> names;
  for (const auto& m : model.markers()) names.push_back(m.name);
  MarkerTrajectories out(motion.frames, names, motion.fps);
  kinematics::Data<double> data(model);
  for (int f = 0; f < motion.frames; ++f) {
    const Eigen::VectorXd q = motion.row(f);
    kinematics::computeMarkers(model, data, q.data(), s.group_scales.data(), s.marker_offsets.data());
    for (int m = 0; m < model.numMarkers(); ++m) {
      out.point(f, m) = data.marker_positions.col(m);
      out.pointConfidence(f, m) = 1.0;
    }
  }
  return out;
}

TEST(FitSubject, RecoversScalesOffsetsAndAnglesOfAKnownSubjectFromExactMarkers) {
  // The toes are locked at 0, where the test motion holds them: with three markers 2.4-4.7 cm ahead of the joint
  // and their offsets free (+-1.5 cm here), a constant toe angle is absorbed by the offsets; the fit then rests the
  // toes on a limit and tilts the ankle to make up for it (3.6 deg with the toes free).
  kinematics::Model<double> model = movi();
  for (const char* name : {"mtp_angle_r", "mtp_angle_l"}) model.mutableCoordinate(model.findCoordinate(name)).locked = true;
  std::mt19937 rng(11);
  const Subject truth = perturbedSubject(model, rng, 1.08);
  const Motion motion = testMotion(model, 45, 30.0);
  std::vector<MarkerTrajectories> trials{exactMarkers(model, motion, truth)};
  fit::FitOptions options;
  options.max_sample_frames = 45;
  options.anatomical_offset_weight = 1e-3;  // exact data: the priors only hold the unobservable directions
  options.tracking_offset_weight = 1e-3;
  options.scale_prior_weight = 1e-3;
  options.symmetry_prior_weight = 0.0;
  const fit::FitResult r = fit::fitSubject(model, trials, options);
  EXPECT_NEAR(r.initial_overall_scale, 1.08, 0.03);
  ASSERT_EQ(r.trials.size(), 1u);
  EXPECT_EQ(r.trials[0].solved_frames, 45);
  EXPECT_LT(r.trials[0].rms_m, 1.5e-3) << r.summary.BriefReport();
  // Hip, knee, ankle flexion to a fraction of a degree; scales of the long bones to 1 %.
  for (const char* name : {"hip_flexion_r", "knee_angle_r", "ankle_angle_l", "elbow_flex_r"}) {
    const int c = model.findCoordinate(name);
    double worst = 0.0;
    for (int f = 0; f < motion.frames; ++f) worst = std::max(worst, std::abs(r.trials[0].motion.at(f, c) - motion.at(f, c)));
    EXPECT_LT(worst * 180.0 / 3.14159265358979, 1.0) << name;
  }
  for (const char* group : {"femur_r", "tibia_l", "humerus_r", "pelvis"}) {
    const int g = model.findScaleGroup(group);
    // The long axis (y of the segment frames) is what the markers determine best.
    EXPECT_NEAR(r.subject.group_scales(1, g), truth.group_scales(1, g), 0.01) << group;
  }
}

TEST(FitSubject, OneSubjectOverTwoTrials) {
  const auto& model = movi();
  std::mt19937 rng(17);
  const Subject truth = perturbedSubject(model, rng, 1.02);
  Motion second = testMotion(model, 20, 30.0);
  for (int f = 0; f < second.frames; ++f) second.at(f, model.findCoordinate("pelvis_rotation")) += 3.0;  // walking back
  std::vector<MarkerTrajectories> trials{exactMarkers(model, testMotion(model, 25, 30.0), truth),
                                         exactMarkers(model, second, truth)};
  fit::FitOptions options;
  options.max_sample_frames = 30;
  const fit::FitResult r = fit::fitSubject(model, trials, options, {}, {"out", "back"});
  ASSERT_EQ(r.trials.size(), 2u);
  ASSERT_EQ(r.sample_frames_per_trial.size(), 2u);
  EXPECT_GT(r.sample_frames_per_trial[0], 10);
  EXPECT_GT(r.sample_frames_per_trial[1], 10);
  EXPECT_EQ(r.sample_frames_per_trial[0] + r.sample_frames_per_trial[1], 30);
  for (const auto& t : r.trials) {
    EXPECT_EQ(t.solved_frames, t.motion.frames);
    EXPECT_LT(t.rms_m, 0.012);  // exact markers displaced up to 1.5 cm per axis, held by the offset priors: 8.6 mm
  }
  const int c = model.findCoordinate("pelvis_rotation");
  EXPECT_NEAR(std::remainder(r.trials[1].motion.at(5, c) - second.at(5, c), 2.0 * 3.14159265358979), 0.0, 0.05);
}

TEST(FitSubject, AutodiffAndAnalyticGiveTheSameSubject) {
  const auto& model = movi();
  std::mt19937 rng(13);
  const Subject truth = perturbedSubject(model, rng, 0.95);
  std::vector<MarkerTrajectories> trials{exactMarkers(model, testMotion(model, 12, 30.0), truth)};
  fit::FitOptions options;
  options.max_iterations = 5;
  const fit::FitResult analytic = fit::fitSubject(model, trials, options);
  options.autodiff = true;
  const fit::FitResult autodiff = fit::fitSubject(model, trials, options);
  EXPECT_LT((analytic.subject.group_scales - autodiff.subject.group_scales).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT((analytic.subject.marker_offsets - autodiff.subject.marker_offsets).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(FitSubject, RefusesTrialsWithoutModelMarkers) {
  MarkerTrajectories other(10, {"a", "b", "c"}, 30.0);
  EXPECT_THROW(fit::fitSubject(movi(), {other}), Error);
  EXPECT_THROW(fit::fitSubject(movi(), {}), Error);
}

// --- tracking -----------------------------------------------------------------------------------------------------

/// The test motion's exact markers on the model's own subject, frame by frame as trackTrial gives them to track().
struct TrackingCase {
  const kinematics::Model<double>& model = movi();
  Motion motion = testMotion(model, 30, 30.0);
  Eigen::Matrix3Xd scales = Eigen::Matrix3Xd::Ones(3, model.numScaleGroups());
  Eigen::Matrix3Xd offsets = model.markerOffsets();
  std::vector<Eigen::Matrix3Xd> targets;
  Eigen::VectorXd weights = Eigen::VectorXd::Ones(model.numMarkers());

  TrackingCase() {
    kinematics::Data<double> data(model);
    for (int f = 0; f < motion.frames; ++f) {
      const Eigen::VectorXd q = motion.row(f);
      kinematics::computeMarkers(model, data, q.data(), scales.data(), offsets.data());
      targets.push_back(data.marker_positions);
    }
  }
};

TEST(IkSolver, TrackingFromTheTwoFramesBeforeStartsAtTheConstantVelocityPrediction) {
  TrackingCase c;
  IkCase measure;  // its maxCoordinateError over the observed coordinates
  // No iteration (and no restart, no outlier): track() returns its start.
  fit::IkOptions start_only;
  start_only.max_iterations = 0;
  start_only.restart_rms_m = INFINITY;
  start_only.outlier_m = INFINITY;
  fit::IkSolver starts(c.model, start_only);
  double previous_error = 0.0, predicted_error = 0.0;
  for (int f = 2; f < c.motion.frames; ++f) {
    const Eigen::VectorXd truth = c.motion.row(f), previous = c.motion.row(f - 1), before = c.motion.row(f - 2);
    Eigen::VectorXd q = previous;
    const fit::FrameIk r = starts.track(c.scales.data(), c.offsets.data(), c.targets[f], c.weights, q, true, &before);
    ASSERT_TRUE(r.solved) << f;
    EXPECT_LT((q - (2.0 * previous - before)).cwiseAbs().maxCoeff(), 1e-12) << f;
    previous_error = std::max(previous_error, measure.maxCoordinateError(previous, truth));
    predicted_error = std::max(predicted_error, measure.maxCoordinateError(q, truth));
  }
  // Measured on the test motion (0.9 Hz sinusoids at 30 fps): at worst the previous frame 5.9 deg from the truth,
  // the prediction 1.1 deg (a sinusoid's second difference over its first: 2 pi 0.9 / 30 = 0.19).
  EXPECT_GT(previous_error, 0.09);
  EXPECT_LT(predicted_error, 0.25 * previous_error);

  // Tracking the whole motion from its exact markers, each frame extrapolated from the two before, by hand and by
  // trackTrial (which does the same): the true poses, with the same iterations.
  fit::IkSolver solver(c.model, {});
  Eigen::VectorXd q = c.model.defaultCoordinates(), before, last;
  std::vector<int> iterations;
  for (int f = 0; f < c.motion.frames; ++f) {
    last = q;
    const fit::FrameIk r =
        solver.track(c.scales.data(), c.offsets.data(), c.targets[f], c.weights, q, f > 0, f >= 2 ? &before : nullptr);
    before.swap(last);
    ASSERT_TRUE(r.solved) << f;
    EXPECT_FALSE(f > 0 && r.restarted) << f;
    EXPECT_LT(measure.maxCoordinateError(q, c.motion.row(f)), 1e-6) << f;
    iterations.push_back(r.iterations);
  }
  const Subject subject = [&] {
    std::vector<std::string> groups, markers;
    for (int g = 0; g < c.model.numScaleGroups(); ++g) groups.push_back(c.model.scaleGroupName(g));
    for (const auto& m : c.model.markers()) markers.push_back(m.name);
    Subject s(groups, markers);
    s.marker_offsets = c.offsets;
    return s;
  }();
  const MarkerTrajectories trajectories = exactMarkers(c.model, c.motion, subject);
  const fit::TrialFit trial = fit::trackTrial(c.model, c.scales, c.offsets, trajectories,
                                              fit::bindMarkers(c.model, trajectories, "test"), {});
  ASSERT_EQ(trial.solved_frames, c.motion.frames);
  for (int f = 0; f < c.motion.frames; ++f) {
    EXPECT_EQ(trial.frames[f].iterations, iterations[f]) << f;
    EXPECT_LT(measure.maxCoordinateError(trial.motion.row(f), c.motion.row(f)), 1e-6) << f;
  }
}

TEST(IkSolver, TrackingKeepsTheStartWhenThePredictionFitsWorseOrTheFrameCannotBeSolved) {
  TrackingCase c;
  IkCase measure;
  const Eigen::VectorXd start = c.motion.row(9), truth = c.motion.row(10);
  // `before` 0.4 rad and 0.2 m away on every coordinate: the prediction is far worse than the start, which is kept,
  // so the solve is exactly the one without a prediction.
  Eigen::VectorXd misleading = start;
  for (int k = 0; k < misleading.size(); ++k) misleading[k] += c.model.coordinate(k).rotational ? 0.4 : 0.2;
  fit::IkSolver solver(c.model, {});
  Eigen::VectorXd plain = start, predicted = start;
  const fit::FrameIk a = solver.track(c.scales.data(), c.offsets.data(), c.targets[10], c.weights, plain, true);
  const fit::FrameIk b =
      solver.track(c.scales.data(), c.offsets.data(), c.targets[10], c.weights, predicted, true, &misleading);
  ASSERT_TRUE(a.solved && b.solved);
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_EQ(plain, predicted);
  EXPECT_LT(measure.maxCoordinateError(predicted, truth), 1e-6);
  // A heading a turn away in `before` is the same heading: the prediction is the one from the wrapped difference.
  Eigen::VectorXd turned = c.motion.row(8), wrapped = start;
  turned[c.model.findCoordinate("pelvis_rotation")] -= 6.283185307179586;
  const fit::FrameIk w = solver.track(c.scales.data(), c.offsets.data(), c.targets[10], c.weights, wrapped, true, &turned);
  ASSERT_TRUE(w.solved);
  EXPECT_LT(measure.maxCoordinateError(wrapped, truth), 1e-6);
  EXPECT_NEAR(wrapped[c.model.findCoordinate("pelvis_rotation")], truth[c.model.findCoordinate("pelvis_rotation")], 1e-6);
  // Too few markers: not solved, the start left as given (not the prediction).
  Eigen::VectorXd few = Eigen::VectorXd::Zero(c.model.numMarkers()), kept = start;
  few.head(4).setOnes();
  const Eigen::VectorXd before = c.motion.row(8);
  EXPECT_FALSE(solver.track(c.scales.data(), c.offsets.data(), c.targets[10], few, kept, true, &before).solved);
  EXPECT_EQ(kept, start);
}

TEST(IkSolver, RecoversKnownPosesOfAModelWithACoordinateOnTwoBranches) {
  // A floating base with two arms; "both" turns a joint on each arm, so the normal equations couple the two branches
  // (the dense factorisation, not the tree one).
  using J = kinematics::Joint<double>;
  kinematics::Model<double> model;
  for (const char* name : {"tx", "ty", "tz", "rx", "ry", "rz"}) model.addCoordinate({name, 0.0, -4.0, 4.0, false, true});
  for (const char* name : {"left", "right", "both"}) model.addCoordinate({name, 0.0, -3.0, 3.0, false, true});
  for (int c = 0; c < 3; ++c) model.mutableCoordinate(c).rotational = false;
  kinematics::Transform<double> at;
  const int base = model.addBody("base", J::floating(at, 0));
  auto child = [&](const char* name, int parent, const Eigen::Vector3d& where, const Eigen::Vector3d& axis, int c,
                   const kinematics::AxisFunction<double>& f = kinematics::AxisFunction<double>::identity()) {
    kinematics::Transform<double> placement;
    placement.t = where;
    J j = J::revolute(placement, axis, c, f);
    j.parent = parent;
    return model.addBody(name, j);
  };
  const int arm_l = child("arm_l", base, {0.3, 0.0, 0.1}, Eigen::Vector3d::UnitZ(), 6);
  const int hand_l = child("hand_l", arm_l, {0.4, 0.0, 0.0}, Eigen::Vector3d::UnitX(), 8);
  const int arm_r = child("arm_r", base, {-0.3, 0.0, 0.1}, Eigen::Vector3d::UnitZ(), 7);
  const int hand_r = child("hand_r", arm_r, {-0.4, 0.0, 0.0}, Eigen::Vector3d(0.2, 1.0, 0.1), 8,
                           kinematics::AxisFunction<double>::linear(-0.5, 0.1));
  for (int b : {base, arm_l, hand_l, arm_r, hand_r})
    for (int k = 0; k < 3; ++k)
      model.addMarker({model.bodyName(b) + "_" + std::to_string(k), b,
                       Eigen::Vector3d(0.05 * (k + 1), k == 1 ? 0.08 : -0.03, k == 2 ? 0.1 : 0.02),
                       kinematics::MarkerKind::Tracking, 1.0});
  kinematics::Data<double> data(model);
  const Eigen::Matrix3Xd offsets = model.markerOffsets();
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  fit::IkSolver solver(model, {});
  for (int trial = 0; trial < 5; ++trial) {
    Eigen::VectorXd truth(model.numCoordinates()), q(model.numCoordinates());
    for (int c = 0; c < truth.size(); ++c) truth[c] = (c < 3 ? 0.5 : 1.0) * u(rng);
    kinematics::computeMarkers<double>(model, data, truth.data(), nullptr, offsets.data());
    const Eigen::Matrix3Xd targets = data.marker_positions;
    for (int c = 0; c < q.size(); ++c) q[c] = truth[c] + (c % 2 ? 0.1 : -0.1);
    const fit::FrameIk r = solver.solve(nullptr, offsets.data(), targets, Eigen::VectorXd::Ones(model.numMarkers()), q);
    ASSERT_TRUE(r.solved) << trial;
    EXPECT_LT(r.rms_m, 1e-7) << trial;
    EXPECT_LT((q - truth).cwiseAbs().maxCoeff(), 1e-6) << trial;
  }
}

}  // namespace
}  // namespace mmc
