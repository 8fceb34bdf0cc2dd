// metrics::evaluate on a synthetic session: the truth scores perfectly against itself, known perturbations give
// the errors they must; the floating base, gap filling and the JSON report.
#include <gtest/gtest.h>

#include <mmc/io/evaluation_json.hpp>
#include <mmc/io/load_model.hpp>
#include <mmc/io/model_files.hpp>
#include <mmc/metrics/evaluation.hpp>
#include <mmc/synth/session.hpp>
#include <mmc/synth/world.hpp>

#include <cmath>
#include <string>
#include <vector>

namespace {

using namespace mmc;

const std::string kRoot = std::string(MMC_SOURCE_DIR) + "/";
constexpr double kDeg = 3.14159265358979323846 / 180.0;

synth::KeypointSetModel movi87() {
  synth::KeypointSetModel m;
  m.name = "movi87";
  m.model_file = "rajagopal_neck/rajagopal_neck.urdf";
  m.marker_set_file = "rajagopal_neck/markers_movi87.toml";
  m.keypoints = io::readKeypointSet(kRoot + "models/keypoints/movi87.toml");
  m.model = io::loadModel(kRoot + "models/" + m.model_file, kRoot + "models/" + m.marker_set_file);
  return m;
}

/// A short noise-free session (one keypoint set, 4 cameras, no second person) and its walkway, shared by the tests.
struct CleanSession {
  std::vector<synth::KeypointSetModel> models = {movi87()};
  synth::SyntheticSession session;
  std::vector<metrics::Footfall> walkway;

  CleanSession() {
    synth::SessionConfig config;
    config.seed = 11;
    config.duration = 3.0;
    config.rig.cameras = 4;
    config.keypoint_sets = {"movi87"};
    config.observations.noise = false;
    config.second_person.enabled = false;
    session = synth::generateSession(config, models);
    walkway = synth::walkwayFootfalls(session.walk.footfalls);
  }

  const kinematics::Model<double>& model() const { return models.front().model; }

  /// The truth as both the result and the reference.
  metrics::EvaluationInputs selfInputs() const {
    const synth::KeypointSetSession& set = session.sets.front();
    metrics::EvaluationInputs in;
    in.model = &model();
    in.motion = &session.walk.motion;
    in.subject = &set.subject.body;
    in.keypoints = &set.markers;
    in.rig = &session.rig;
    in.detections = &set.observations.subject;
    in.true_motion = &session.walk.motion;
    in.true_markers = &set.markers;
    in.true_subject = &set.subject.body;
    in.walkway = &walkway;
    return in;
  }
};

const CleanSession& clean() {
  static const CleanSession s;
  return s;
}

/// The seed's pose noise computed here by hand: sqrt(mean of squared frame-to-frame differences) over every column
/// (no angle of a true walk jumps by pi, so unwrapping changes nothing).
double handPoseNoiseSeed(const Motion& m) {
  double sum = 0.0;
  long n = 0;
  for (int j = 0; j < m.numCoordinates(); ++j)
    for (int f = 0; f + 1 < m.frames; ++f) {
      const double d = m.at(f + 1, j) - m.at(f, j);
      sum += d * d;
      ++n;
    }
  return std::sqrt(sum / n);
}

TEST(Evaluation, TheTrueMotionsModelMarkersAreTheTrueMarkersAndReprojectOntoTheDetections) {
  // The result is the true motion and subject only: evaluate() computes the model markers itself, which must be
  // the generator's true markers (computed separately by synth) and reproject onto the noise-free detections
  // (projected by synth's observe()). The truth here is a copy of the motion 1 degree off on every rotational
  // coordinate and 1 mm off on every translation, and the true subject's first group 2 % larger: known errors.
  const CleanSession& s = clean();
  metrics::EvaluationInputs in = s.selfInputs();
  in.keypoints = nullptr;
  Motion true_motion = s.session.walk.motion;
  int rotational = 0, translational = 0;
  for (int j = 0; j < true_motion.numCoordinates(); ++j) {
    const int c = s.model().findCoordinate(true_motion.coordinate_names[j]);
    ASSERT_GE(c, 0);
    const bool rot = s.model().coordinate(c).rotational;
    (rot ? rotational : translational) += 1;
    for (int f = 0; f < true_motion.frames; ++f) true_motion.at(f, j) += rot ? 1.0 * kDeg : 0.001;
  }
  Subject true_subject = s.session.sets.front().subject.body;
  true_subject.group_scales.col(0) *= 1.02;
  in.true_motion = &true_motion;
  in.true_subject = &true_subject;
  const metrics::Evaluation ev = metrics::evaluate(in);
  ASSERT_TRUE(ev.geometric_consistency.has_value());
  EXPECT_EQ(ev.geometric_consistency_source, "model markers");
  EXPECT_GT(ev.geometric_consistency->detections, 1000u);
  EXPECT_EQ(ev.geometric_consistency->unprojectable, 0u);
  for (double f : ev.geometric_consistency->fraction) EXPECT_EQ(f, 1.0);  // GC_5 = GC_10 = ... = 1
  EXPECT_FALSE(ev.marker_error.has_value());  // no keypoints
  ASSERT_TRUE(ev.model_markers_truth_distance.has_value());
  EXPECT_EQ(ev.model_markers_truth_distance->distance_mm.count, static_cast<std::size_t>(true_motion.frames) * 87u);
  EXPECT_LT(ev.model_markers_truth_distance->distance_mm.max_abs, 1e-9);  // mm
  ASSERT_TRUE(ev.joint_angles.has_value());
  EXPECT_NEAR(ev.joint_angles->rotational_rmse_deg.value, 1.0, 1e-9);
  EXPECT_EQ(ev.joint_angles->rotational_rmse_deg.count, static_cast<std::size_t>(rotational) * true_motion.frames);
  EXPECT_NEAR(ev.joint_angles->translational_rmse_mm.value, 1.0, 1e-9);
  EXPECT_EQ(ev.joint_angles->translational_rmse_mm.count, static_cast<std::size_t>(translational) * true_motion.frames);
  ASSERT_TRUE(ev.subject.has_value());
  // |1 / 1.02 - 1| on 3 axes of one group, mean over all groups and axes.
  EXPECT_NEAR(ev.subject->scale_mean_abs_relative_error.value, (1.0 - 1.0 / 1.02) / true_subject.numScaleGroups(), 1e-12);
  EXPECT_EQ(ev.subject->offset_mean_error_mm.value, 0.0);
  // The generator keeps every joint within its limits; the pelvis's room coordinates are not joint limits.
  ASSERT_TRUE(ev.limits.has_value());
  EXPECT_EQ(ev.limits->v0.value, 0.0);
  for (const std::string& name : ev.limits->coordinate_names) EXPECT_NE(name.rfind("pelvis_", 0), 0u) << name;
  // Pose noise: the seed's definition leads, as computed by hand; a constant offset does not change it.
  ASSERT_TRUE(ev.pose_noise_seed.has_value() && ev.true_pose_noise_seed.has_value());
  EXPECT_NEAR(ev.pose_noise_seed->value.value, handPoseNoiseSeed(s.session.walk.motion), 1e-12);
  EXPECT_NEAR(ev.true_pose_noise_seed->value.value, ev.pose_noise_seed->value.value, 1e-12);
  // Gait: footfalls from the model markers, the fitted body's feet (the model's placements on the subject's bodies),
  // the true markers and the true body's feet; the walkway's are all matched by timing.
  ASSERT_EQ(ev.gait.size(), 4u);
  EXPECT_EQ(ev.gait[0].source, "model markers");
  EXPECT_EQ(ev.gait[1].source, "model feet");
  EXPECT_EQ(ev.gait[2].source, "true markers");
  EXPECT_EQ(ev.gait[3].source, "true body feet");
  // The true body's feet are the true markers without their displacements on the body: same strides within 5 mm.
  ASSERT_TRUE(ev.gait[3].walkway.has_value() && ev.gait[3].walkway->stride_length_m.valid);
  EXPECT_LT(ev.gait[3].walkway->stride_length_m.max_abs, 0.005);
  EXPECT_GE(ev.gait[0].footfalls.size(), 3u);
  ASSERT_TRUE(ev.gait[0].walkway.has_value());
  EXPECT_EQ(ev.gait[0].walkway->matches.size(), ev.gait[0].footfalls.size());
  ASSERT_TRUE(ev.gait[0].walkway_timing.has_value());
  EXPECT_EQ(ev.gait[0].walkway_timing->matches.size(), s.walkway.size());
  // Zeni's heel strike falls within one frame (30 fps) of the true contact (the synthetic walk lands at Zeni's
  // event); the stride lengths (the same heel marker at both ends) agree with the walkway's within 5 mm.
  EXPECT_LT(std::abs(ev.gait[0].walkway->heel_strike_s.mean), 1.0 / 30.0);
  ASSERT_TRUE(ev.gait[0].walkway->stride_length_m.valid);
  EXPECT_LT(ev.gait[0].walkway->stride_length_m.max_abs, 0.005);
  // Cycles between the walkway's heel strikes: the result's motion is the truth's minus 1 degree everywhere.
  ASSERT_FALSE(ev.cycles.empty());
  int compared = 0;
  for (const auto& c : ev.cycles) {
    if (!c.truth || !c.truth->valid) continue;
    ASSERT_TRUE(std::isfinite(c.mean_rmse_deg)) << c.coordinate;
    EXPECT_NEAR(c.mean_rmse_deg, 1.0, 1e-9) << c.coordinate;
    ++compared;
  }
  EXPECT_GE(compared, 4);
}

TEST(Evaluation, ZeniEventsOnTheTrueMarkersAreWithinOneFrameOfTheWalkway) {
  const CleanSession& s = clean();
  metrics::EvaluationInputs in;
  in.keypoints = &s.session.sets.front().markers;
  in.walkway = &s.walkway;
  const metrics::Evaluation ev = metrics::evaluate(in);
  ASSERT_EQ(ev.gait.size(), 1u);
  ASSERT_TRUE(ev.gait[0].walkway.has_value());
  const metrics::WalkwayComparison& c = *ev.gait[0].walkway;
  ASSERT_GE(c.matches.size(), 3u);
  const double frame = 1.0 / s.session.walk.motion.fps;
  ASSERT_TRUE(c.heel_strike_s.valid && c.toe_off_s.valid);
  EXPECT_LE(c.heel_strike_s.max_abs, frame);
  EXPECT_LE(c.toe_off_s.max_abs, frame);
}

TEST(Evaluation, KnownPerturbationsGiveTheirErrors) {
  const CleanSession& s = clean();
  metrics::EvaluationInputs in = s.selfInputs();
  // Knee of the result 2 degrees more flexed in every frame.
  Motion motion = s.session.walk.motion;
  const int knee = motion.find("knee_angle_r");
  ASSERT_GE(knee, 0);
  for (int f = 0; f < motion.frames; ++f) motion.at(f, knee) += 2.0 * kDeg;
  // Keypoints 3 mm along x and 4 mm along y from the true markers: 5 mm from truth, and from the model markers.
  MarkerTrajectories keypoints = s.session.sets.front().markers;
  for (int f = 0; f < keypoints.frames; ++f)
    for (int m = 0; m < keypoints.numMarkers(); ++m) keypoints.point(f, m) += Eigen::Vector3d(0.003, 0.004, 0.0);
  // One scale group 1 % larger along x.
  Subject subject = s.session.sets.front().subject.body;
  subject.group_scales(0, 0) *= 1.01;
  in.motion = &motion;
  in.keypoints = &keypoints;
  in.subject = &subject;
  const metrics::Evaluation ev = metrics::evaluate(in);
  bool found = false;
  int rotational = 0;
  for (const auto& c : ev.joint_angles->coordinates) {
    rotational += c.rotational;
    if (c.name == "knee_angle_r") {
      found = true;
      EXPECT_NEAR(c.rmse_reported.value, 2.0, 1e-9);
    } else {
      EXPECT_EQ(c.rmse.value, 0.0) << c.name;
    }
  }
  EXPECT_TRUE(found);
  EXPECT_NEAR(ev.joint_angles->rotational_rmse_deg.value, 2.0 / std::sqrt(static_cast<double>(rotational)), 1e-9);
  EXPECT_NEAR(ev.keypoints_vs_truth->distance_mm.mean_abs, 5.0, 1e-9);
  EXPECT_NEAR(ev.keypoints_vs_truth->distance_mm.max_abs, 5.0, 1e-9);
  EXPECT_NEAR(ev.subject->scale_mean_abs_relative_error.value, 0.01 / (3.0 * subject.numScaleGroups()), 1e-12);
  EXPECT_EQ(ev.subject->offset_mean_error_mm.value, 0.0);
  // Limits and noise see the same motion shifted: the pose noise (both definitions) does not change.
  EXPECT_NEAR(ev.pose_noise->value.value, ev.true_pose_noise->value.value, 1e-15);
  EXPECT_NEAR(ev.pose_noise_seed->value.value, ev.true_pose_noise_seed->value.value, 1e-15);
  // The model markers moved (knee, scale), so the marker error is no longer 0 but the GC still counts most.
  EXPECT_GT(ev.marker_error->distance_mm.max_abs, 5.0);
  EXPECT_LT(ev.geometric_consistency->fraction[0], 1.0);
  // The knee cycle is 2 degrees off at every sample.
  bool knee_cycle = false;
  for (const auto& c : ev.cycles)
    if (c.coordinate == "knee_angle_r") {
      knee_cycle = true;
      EXPECT_NEAR(c.mean_rmse_deg, 2.0, 1e-9);
    }
  EXPECT_TRUE(knee_cycle);
}

TEST(Evaluation, MarkerErrorAsTheSeedReportsItAndDistanceToTheAimPoints) {
  const CleanSession& s = clean();
  metrics::EvaluationInputs in = s.selfInputs();
  // Keypoints off the true markers by 3 mm (even frames) and 4 mm (odd frames) along x for the first marker, and
  // by 6 mm in every frame for the others: the first marker's mean distance is 3.5 mm, its RMSE sqrt(12.5); the
  // seed's marker error is the mean of the per-marker RMSEs (every marker the same weight), the mean distance
  // pools all points.
  const MarkerTrajectories& truth = s.session.sets.front().markers;
  MarkerTrajectories keypoints = truth;
  const int M = keypoints.numMarkers();
  for (int f = 0; f < keypoints.frames; ++f) {
    keypoints.point(f, 0).x() += f % 2 == 0 ? 0.003 : 0.004;
    for (int m = 1; m < M; ++m) keypoints.point(f, m).x() += 0.006;
  }
  in.keypoints = &keypoints;
  // Aim points: the true markers 2 mm up, so the keypoints are off them by hypot(d, 2 mm).
  MarkerTrajectories aim = truth;
  for (int f = 0; f < aim.frames; ++f)
    for (int m = 0; m < M; ++m) aim.point(f, m).z() += 0.002;
  in.aim_points = &aim;
  const metrics::Evaluation ev = metrics::evaluate(in);
  ASSERT_TRUE(ev.keypoints_vs_truth.has_value());
  const auto& d = *ev.keypoints_vs_truth;
  const double first_rmse = std::sqrt((9.0 + 16.0) / 2.0);  // frames are 90, half even
  ASSERT_EQ(s.session.walk.motion.frames % 2, 0);
  EXPECT_NEAR(d.per_marker.per_keypoint_mm[0].value, 3.5, 1e-9);
  EXPECT_NEAR(d.per_marker.per_keypoint_rmse_mm[0].value, first_rmse, 1e-9);
  EXPECT_NEAR(d.per_marker.per_keypoint_rmse_mm[1].value, 6.0, 1e-9);
  ASSERT_TRUE(d.marker_rmse_mean_mm.valid);
  EXPECT_EQ(d.marker_rmse_mean_mm.count, static_cast<std::size_t>(M));
  EXPECT_NEAR(d.marker_rmse_mean_mm.value, (first_rmse + 6.0 * (M - 1)) / M, 1e-9);
  EXPECT_NEAR(d.distance_mm.mean_abs, (3.5 + 6.0 * (M - 1)) / M, 1e-9);
  // Against the aim points.
  ASSERT_TRUE(ev.keypoints_vs_aim.has_value());
  EXPECT_NEAR(ev.keypoints_vs_aim->per_marker.per_keypoint_rmse_mm[1].value, std::hypot(6.0, 2.0), 1e-9);
  EXPECT_NEAR(ev.keypoints_vs_aim->distance_mm.max_abs, std::hypot(6.0, 2.0), 1e-9);
  // The model markers (the true motion's) are 2 mm from the aim points.
  ASSERT_TRUE(ev.model_markers_aim_distance.has_value());
  EXPECT_NEAR(ev.model_markers_aim_distance->distance_mm.mean_abs, 2.0, 1e-6);
  EXPECT_NEAR(ev.model_markers_aim_distance->distance_mm.max_abs, 2.0, 1e-6);
  // JSON: the seed's figure beside the mean, the aim points under truth.
  const nlohmann::json j = io::evaluationJson(ev);
  EXPECT_NEAR(j["truth"]["keypoints"]["marker_rmse_mean_mm"].get<double>(), d.marker_rmse_mean_mm.value, 1e-12);
  EXPECT_NEAR(j["truth"]["aim_points"]["keypoints"]["distance"]["max_abs_mm"].get<double>(), std::hypot(6.0, 2.0),
              1e-9);
}

TEST(Evaluation, GaitCyclesResampleAsAskedFrom101PointsOrTheSeeds100) {
  // A linear signal x(t) = t at 30 fps over 2 s; cycles from 0.5 s to 1.5 s: sample k of n is at
  // 0.5 + k / (n - 1) s (both heel strikes included).
  std::vector<double> signal(60);
  for (int f = 0; f < 60; ++f) signal[f] = f / 30.0;
  const auto percent = metrics::gaitCycles(signal, 30.0, {0.5, 1.5});
  ASSERT_TRUE(percent.valid);
  ASSERT_EQ(percent.mean.size(), 101u);
  EXPECT_NEAR(percent.mean[1], 0.51, 1e-12);
  EXPECT_NEAR(percent.mean[100], 1.5, 1e-12);
  const auto seed = metrics::gaitCycles(signal, 30.0, {0.5, 1.5}, metrics::GaitCycleOptions::seedResampling());
  ASSERT_TRUE(seed.valid);
  ASSERT_EQ(seed.mean.size(), 100u);
  EXPECT_NEAR(seed.mean[1], 0.5 + 1.0 / 99.0, 1e-12);
  EXPECT_NEAR(seed.mean[99], 1.5, 1e-12);
}

TEST(Evaluation, KeypointsAloneAreReprojectedForGc) {
  const CleanSession& s = clean();
  metrics::EvaluationInputs in;
  in.keypoints = &s.session.sets.front().markers;
  in.rig = &s.session.rig;
  in.detections = &s.session.sets.front().observations.subject;
  const metrics::Evaluation ev = metrics::evaluate(in);
  EXPECT_EQ(ev.geometric_consistency_source, "keypoints");
  EXPECT_EQ(ev.geometric_consistency->fraction[0], 1.0);
  EXPECT_FALSE(ev.marker_error.has_value());
  EXPECT_FALSE(ev.limits.has_value());
  ASSERT_EQ(ev.gait.size(), 1u);
  EXPECT_EQ(ev.gait[0].source, "keypoints");
  EXPECT_FALSE(ev.notes.empty());
}

TEST(Evaluation, InconsistentInputsAreErrors) {
  const CleanSession& s = clean();
  metrics::EvaluationInputs in = s.selfInputs();
  MarkerTrajectories shorter(5, s.session.sets.front().markers.marker_names, 30.0);
  in.keypoints = &shorter;
  EXPECT_THROW(metrics::evaluate(in), Error);
  // The same frames at twice the rate: a 60 fps result scored against 30 fps truth.
  MarkerTrajectories faster = s.session.sets.front().markers;
  faster.fps = 60.0;
  in.keypoints = &faster;
  try {
    metrics::evaluate(in);
    ADD_FAILURE() << "a 60 fps result against 30 fps truth was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("60 fps, expected 30"), std::string::npos) << e.what();
  }
  metrics::EvaluationInputs nothing;
  EXPECT_THROW(metrics::evaluate(nothing), Error);
  metrics::EvaluationInputs no_model = s.selfInputs();
  no_model.model = nullptr;
  EXPECT_THROW(metrics::evaluate(no_model), Error);
}

TEST(Evaluation, FloatingBaseIsThePelvisPoseInTheRoom) {
  const auto base = metrics::floatingBaseCoordinates(clean().model());
  const std::vector<std::string> expected = {"pelvis_tx",   "pelvis_ty",   "pelvis_tz",
                                             "pelvis_tilt", "pelvis_list", "pelvis_rotation"};
  std::vector<std::string> sorted_base = base, sorted_expected = expected;
  std::sort(sorted_base.begin(), sorted_base.end());
  std::sort(sorted_expected.begin(), sorted_expected.end());
  EXPECT_EQ(sorted_base, sorted_expected);
  // A pelvis far outside OpenSim's -5..5 m counts for neither definition once excluded.
  Motion motion(2, {"pelvis_tx", "knee_angle_r"}, 30.0);
  motion.at(0, 0) = 9.0;
  motion.at(1, 0) = -9.0;
  motion.at(0, 1) = motion.at(1, 1) = 0.5;
  EXPECT_EQ(metrics::limitViolations(clean().model(), motion).v0.value, 0.5);
  EXPECT_EQ(metrics::limitViolations(clean().model(), motion, base).v0.value, 0.0);
  const auto seed = metrics::limitViolationsSeed(clean().model(), motion, base);
  EXPECT_EQ(seed.v0.value, 0.0);
  EXPECT_EQ(seed.v0.count, 4u);  // the excluded coordinate stays in the seed's denominator
}

TEST(Evaluation, GaitEventsFillShortGapsOnly) {
  std::vector<Eigen::Vector3d> track(10, Eigen::Vector3d::Zero());
  for (int t = 0; t < 10; ++t) track[t] = Eigen::Vector3d(t, 2.0 * t, 0.0);
  const double nan = std::nan("");
  track[0] = track[3] = track[4] = Eigen::Vector3d::Constant(nan);  // an end and a 2-frame gap
  for (int t = 6; t < 9; ++t) track[t] = Eigen::Vector3d::Constant(nan);  // a 3-frame gap
  metrics::detail::fillGaps(track, 2);
  EXPECT_FALSE(track[0].allFinite());
  EXPECT_NEAR((track[3] - Eigen::Vector3d(3, 6, 0)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((track[4] - Eigen::Vector3d(4, 8, 0)).norm(), 0.0, 1e-12);
  for (int t = 6; t < 9; ++t) EXPECT_FALSE(track[t].allFinite());
}

TEST(Evaluation, JsonCarriesTheNumbersAndNullForUndefined) {
  const CleanSession& s = clean();
  const metrics::Evaluation ev = metrics::evaluate(s.selfInputs());
  const nlohmann::json j = io::evaluationJson(ev);
  EXPECT_EQ(j["geometric_consistency"]["fraction"]["GC_5"].get<double>(), 1.0);
  EXPECT_EQ(j["geometric_consistency"]["detections"].get<std::size_t>(), ev.geometric_consistency->detections);
  EXPECT_LT(j["marker_error"]["distance"]["max_abs_mm"].get<double>(), 1e-9);
  EXPECT_EQ(j["truth"]["joint_angles"]["per_coordinate"]["knee_angle_r"]["rmse_deg"].get<double>(), 0.0);
  EXPECT_EQ(j["gait"][0]["source"], "model markers");
  // The first footfall has no previous one: its step length is undefined, written as null.
  EXPECT_TRUE(j["gait"][0]["footfall_list"][0]["step_length_m"].is_null());
  EXPECT_EQ(j["gait_cycles"][0]["cycles"]["mean"].size(), 101u);
  // It parses back from text.
  const nlohmann::json again = nlohmann::json::parse(j.dump(2));
  EXPECT_EQ(again, j);
}

TEST(Evaluation, ShortStancesAreNotFootfallsAndFarHeelsDoNotMatch) {
  // Heels standing still at x = 1 m (left) and x = 2 m (right) for 2 s at 30 fps.
  MarkerTrajectories markers(60, {"lhee", "rhee", "ltoe", "rtoe", "lpsis", "rpsis"}, 30.0);
  for (int f = 0; f < 60; ++f) {
    markers.point(f, 0) = Eigen::Vector3d(1.0, 0.1, 0.05);
    markers.point(f, 1) = Eigen::Vector3d(2.0, -0.1, 0.05);
    for (int m = 0; m < 6; ++m) markers.pointConfidence(f, m) = 1.0;
  }
  metrics::GaitEvents events;
  events.direction.assign(60, Eigen::Vector2d::UnitX());
  events.left.heel_strikes = {0.2};
  events.left.toe_offs = {0.3};  // a 0.1 s "stance"
  events.right.heel_strikes = {0.5};
  events.right.toe_offs = {1.2};
  const auto names = metrics::GaitMarkerNames::movi87();
  EXPECT_EQ(metrics::footfallsFromEvents(markers, names, events, 0.2).size(), 1u);
  EXPECT_EQ(metrics::footfallsFromEvents(markers, names, events, 0.05).size(), 2u);

  // Matching by time alone pairs a footfall 3 m away; with a heel distance bound it stays unmatched.
  metrics::Footfall near, far, reference;
  near.side = far.side = reference.side = metrics::Side::Left;
  near.heel_strike_time = 1.0;
  far.heel_strike_time = 2.0;
  reference.heel_strike_time = 2.05;
  near.heel = Eigen::Vector2d(0.0, 0.0);
  far.heel = Eigen::Vector2d(3.0, 0.0);
  reference.heel = Eigen::Vector2d(0.1, 0.0);
  near.direction = far.direction = reference.direction = Eigen::Vector2d::UnitX();
  const std::vector<metrics::Footfall> measured = {near, far}, walkway = {reference};
  EXPECT_EQ(metrics::compareWithWalkway(measured, walkway, 0.25).matches.size(), 1u);
  EXPECT_EQ(metrics::compareWithWalkway(measured, walkway, 0.25, 0.5).matches.size(), 0u);
  EXPECT_EQ(metrics::compareWithWalkway(measured, walkway, 1.5, 0.5).matches.size(), 1u);  // near, 1.05 s off
}

}  // namespace
