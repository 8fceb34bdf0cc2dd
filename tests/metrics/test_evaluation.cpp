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
    std::vector<synth::WalkwayRow> rows;
    for (const synth::Footfall& f : session.walk.footfalls) rows.push_back({f});
    walkway = synth::walkwayFootfalls(rows);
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

TEST(Evaluation, TheTruthScoresPerfectlyAgainstItself) {
  const CleanSession& s = clean();
  const metrics::Evaluation ev = metrics::evaluate(s.selfInputs());
  ASSERT_TRUE(ev.geometric_consistency.has_value());
  EXPECT_EQ(ev.geometric_consistency_source, "model markers");
  EXPECT_GT(ev.geometric_consistency->detections, 1000u);
  EXPECT_EQ(ev.geometric_consistency->unprojectable, 0u);
  for (double f : ev.geometric_consistency->fraction) EXPECT_EQ(f, 1.0);  // GC_5 = GC_10 = ... = 1
  ASSERT_TRUE(ev.marker_error.has_value());
  EXPECT_EQ(ev.marker_error->distance_mm.count, static_cast<std::size_t>(s.session.walk.motion.frames) * 87u);
  EXPECT_LT(ev.marker_error->distance_mm.max_abs, 1e-9);  // mm
  ASSERT_TRUE(ev.joint_angles.has_value());
  EXPECT_EQ(ev.joint_angles->rotational_rmse_deg.value, 0.0);
  EXPECT_EQ(ev.joint_angles->translational_rmse_mm.value, 0.0);
  EXPECT_LT(ev.model_markers_truth_distance->distance_mm.max_abs, 1e-9);
  EXPECT_EQ(ev.keypoints_vs_truth->distance_mm.max_abs, 0.0);
  EXPECT_EQ(ev.subject->scale_mean_abs_relative_error.value, 0.0);
  EXPECT_EQ(ev.subject->offset_mean_error_mm.value, 0.0);
  // The generator keeps every joint within its limits; the pelvis's room coordinates are not joint limits.
  EXPECT_EQ(ev.limits->v0.value, 0.0);
  for (const std::string& name : ev.limits->coordinate_names) EXPECT_NE(name.rfind("pelvis_", 0), 0u) << name;
  EXPECT_EQ(ev.pose_noise->value.value, ev.true_pose_noise->value.value);
  // Gait: the model markers and the true markers are the same, so are their gaits; the walkway matches.
  ASSERT_EQ(ev.gait.size(), 2u);
  EXPECT_EQ(ev.gait[0].source, "model markers");
  EXPECT_EQ(ev.gait[1].source, "true markers");
  EXPECT_EQ(ev.gait[0].footfalls.size(), ev.gait[1].footfalls.size());
  EXPECT_GE(ev.gait[0].footfalls.size(), 3u);
  ASSERT_TRUE(ev.gait[0].walkway.has_value());
  EXPECT_EQ(ev.gait[0].walkway->matches.size(), ev.gait[0].footfalls.size());
  EXPECT_EQ(ev.gait[0].walkway_timing->matches.size(), s.walkway.size());
  // Zeni's heel strike falls within one frame (30 fps) of the true contact (the synthetic walk lands at Zeni's
  // event); the stride lengths (same heel marker on both ends) agree with the walkway's within 5 mm.
  EXPECT_LT(std::abs(ev.gait[0].walkway->heel_strike_s.mean), 1.0 / 30.0);
  if (ev.gait[0].walkway->stride_length_m.valid) {
    EXPECT_LT(ev.gait[0].walkway->stride_length_m.max_abs, 0.005);
  }
  // Cycles: the same motion between the same heel strikes.
  ASSERT_FALSE(ev.cycles.empty());
  for (const auto& c : ev.cycles)
    if (std::isfinite(c.mean_rmse_deg)) {
      EXPECT_EQ(c.mean_rmse_deg, 0.0) << c.coordinate;
    }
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
  // Limits and noise see the same motion shifted: the pose noise does not change.
  EXPECT_NEAR(ev.pose_noise->value.value, ev.true_pose_noise->value.value, 1e-15);
  // The model markers moved (knee, scale), so the marker error is no longer 0 but the GC still counts most.
  EXPECT_GT(ev.marker_error->distance_mm.max_abs, 5.0);
  EXPECT_LT(ev.geometric_consistency->fraction[0], 1.0);
  // The knee cycle is 2 degrees off at every sample.
  for (const auto& c : ev.cycles)
    if (c.coordinate == "knee_angle_r") {
      EXPECT_NEAR(c.mean_rmse_deg, 2.0, 1e-9);
    }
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
