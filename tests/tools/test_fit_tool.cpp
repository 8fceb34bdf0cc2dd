// `mmc fit` and `mmc ik` in-process: a short synthetic session's true markers fitted and scored against its true
// motion and subject, and bad input.
#include <gtest/gtest.h>

#include "tool_util.hpp"

#include <mmc/io/mot.hpp>
#include <mmc/io/osim.hpp>
#include <mmc/kinematics/forward_kinematics.hpp>
#include <mmc/io/subject_toml.hpp>
#include <mmc/io/trc.hpp>
#include <mmc/metrics/truth.hpp>

#include "../test_util.hpp"

#include <cmath>
#include <filesystem>

namespace mmc::tools {
namespace {

namespace fs = std::filesystem;
using tool_test::run;

/// RMSE (deg) of one coordinate of `result` against `truth` over the frames both have.
double rmseDeg(const Motion& result, const Motion& truth, const std::string& name) {
  const int a = result.find(name), b = truth.find(name);
  EXPECT_GE(a, 0) << name;
  EXPECT_GE(b, 0) << name;
  double sum = 0.0;
  int n = 0;
  for (int f = 0; f < std::min(result.frames, truth.frames); ++f) {
    const double d = result.at(f, a) - truth.at(f, b);
    sum += d * d;
    ++n;
  }
  return n ? std::sqrt(sum / n) * 180.0 / 3.14159265358979 : NAN;
}

TEST(FitTool, FitsTheTrueMarkersOfASyntheticSession) {
  mmc::test::TemporaryFolder tmp("mmc_fit_tool");
  const std::string session = (tmp.path() / "session").string(), out = (tmp.path() / "fit").string();
  ASSERT_EQ(run(runSynth, {"mmc synth", "--out", session, "--duration", "3", "--keypoints", "movi87", "--quiet"}).code,
            0);
  const std::string trc = session + "/movi87/truth/markers.trc";
  const auto r = run(runFit, {"mmc fit", "--out", out, trc});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("frames solved"), std::string::npos) << r.out;
  for (const char* file : {"subject.toml", "markers.mot", "markers_model_markers.trc", "report.json"})
    EXPECT_TRUE(fs::exists(fs::path(out) / file)) << file;
  const Motion motion = io::readMot(fs::path(out) / "markers.mot").motion;
  const Motion truth = io::readMot(fs::path(session) / "truth" / "motion.mot").motion;
  ASSERT_EQ(motion.frames, truth.frames);
  // Exact markers, but displaced on the body up to 2 cm: the fit absorbs the displacements into the offsets (the
  // 10 s demo session: 0.6-0.7 hip, 0.3-0.5 knee).
  for (const char* name : {"hip_flexion_r", "hip_flexion_l", "knee_angle_r", "knee_angle_l"})
    EXPECT_LT(rmseDeg(motion, truth, name), 2.0) << name;
  const Subject fitted = io::readSubjectToml(fs::path(out) / "subject.toml").body;
  const Subject true_subject = io::readSubjectToml(fs::path(session) / "movi87" / "truth" / "subject.toml").body;
  const metrics::SubjectErrors errors = metrics::subjectErrors(fitted, true_subject);
  ASSERT_TRUE(errors.scale_mean_abs_relative_error.valid);
  EXPECT_LT(errors.scale_mean_abs_relative_error.value, 0.06);
  // The model's markers land on the true ones.
  const MarkerTrajectories model_markers = io::readTrc(fs::path(out) / "markers_model_markers.trc");
  const MarkerTrajectories true_markers = io::readTrc(trc);
  double sum = 0.0;
  int n = 0;
  for (int f = 0; f < true_markers.frames; ++f)
    for (int k = 0; k < true_markers.numMarkers(); ++k) {
      const int m = std::find(model_markers.marker_names.begin(), model_markers.marker_names.end(),
                              true_markers.marker_names[k]) - model_markers.marker_names.begin();
      ASSERT_LT(m, model_markers.numMarkers());
      sum += (model_markers.point(f, m) - true_markers.point(f, k)).squaredNorm();
      ++n;
    }
  EXPECT_LT(std::sqrt(sum / n), 0.008);

  // mmc ik with the fitted subject gives the same angles as the fit's tracking.
  const std::string ik_out = (tmp.path() / "ik").string();
  const auto ik = run(runIk, {"mmc ik", "--subject", out + "/subject.toml", "--out", ik_out, trc});
  ASSERT_EQ(ik.code, 0) << ik.err;
  const Motion again = io::readMot(fs::path(ik_out) / "markers.mot").motion;
  EXPECT_LT(rmseDeg(again, motion, "knee_angle_r"), 1e-3);
}

TEST(FitTool, RefusesATrialWithoutTheModelsMarkers) {
  mmc::test::TemporaryFolder tmp("mmc_fit_bad");
  MarkerTrajectories other(5, {"a", "b", "c"}, 30.0);
  for (double& x : other.xyz) x = 0.1;
  for (double& c : other.confidence) c = 1.0;
  const std::string trc = (tmp.path() / "other.trc").string();
  io::writeTrc(trc, other);
  const auto r = run(runFit, {"mmc fit", "--out", (tmp.path() / "out").string(), trc});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("other"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("markers of the model"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp.path() / "out" / "subject.toml"));
}

TEST(FitTool, IkRunsOnAnOsimModelWithItsIkSetup) {
  // OpenSim's Rajagopal walking trial through the tool: the .osim's own markers, the set-up's weights, Y-up mm .trc.
  const std::string dir =
      std::string(MMC_SOURCE_DIR) + "/../shared/data/opensim-rajagopal-walk/OpenSim/Examples/Moco/example3DWalking/";
  mmc::test::TemporaryFolder tmp("mmc_ik_osim");
  const auto r = run(runIk, {"mmc ik", "--model", dir + "subject_walk_scaled.osim", "--setup", dir + "ik_tasks_walk.xml",
                             "--axes", "opensim", "--out", tmp.path().string(), dir + "markers_walk.trc"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("238 of 238 frames solved"), std::string::npos) << r.out;
  const auto mot = io::readMot(tmp.path() / "markers_walk.mot");
  ASSERT_EQ(mot.motion.frames, 238);
  EXPECT_TRUE(mot.in_degrees);
  // Frame 45 is t = 0.45 s, the first row of OpenSim's coordinates.sto (radians): knee within a few degrees.
  const auto sto = io::readMot(dir + "coordinates.sto");
  const int k = mot.motion.find("knee_angle_r"), ks = sto.motion.find("knee_angle_r");
  ASSERT_GE(k, 0);
  ASSERT_GE(ks, 0);
  EXPECT_NEAR(mot.motion.at(45, k), sto.motion.at(0, ks), 5.0 * M_PI / 180.0);
  EXPECT_GT(mot.motion.at(45, k), 0.2);  // a flexed knee (0.38 rad in the .sto), not a default pose
  // A set-up naming a coordinate the model does not have: one error naming the set-up file and its line.
  const std::string bad = mmc::test::writeFile(tmp.path() / "bad_setup.xml",
                                               "<OpenSimDocument Version=\"40000\"><IKTaskSet><objects>\n"
                                               "<IKCoordinateTask name=\"no_such\"><apply>true</apply><weight>1</weight>"
                                               "</IKCoordinateTask></objects></IKTaskSet></OpenSimDocument>\n")
                              .string();
  const auto b = run(runIk, {"mmc ik", "--model", dir + "subject_walk_scaled.osim", "--setup", bad, "--axes", "opensim",
                             "--out", (tmp.path() / "bad").string(), dir + "markers_walk.trc"});
  EXPECT_EQ(b.code, 1);
  EXPECT_NE(b.err.find(bad + ": line 2"), std::string::npos) << b.err;
  EXPECT_NE(b.err.find("no_such"), std::string::npos) << b.err;
}

TEST(FitTool, FitOfAnOsimModelWritesAScaledOsimThatPlaysTheMotion) {
  // The Moco walking model fitted to its own trial: subject.osim, read back, at the written .mot's coordinates puts
  // its markers where the fit's model markers (.trc) are: the scaled model and the motion open together in OpenSim.
  const std::string dir =
      std::string(MMC_SOURCE_DIR) + "/../shared/data/opensim-rajagopal-walk/OpenSim/Examples/Moco/example3DWalking/";
  mmc::test::TemporaryFolder tmp("mmc_fit_osim");
  const auto r = run(runFit, {"mmc fit", "--model", dir + "subject_walk_scaled.osim", "--setup",
                              dir + "ik_tasks_walk.xml", "--axes", "opensim", "--out", tmp.path().string(),
                              dir + "markers_walk.trc"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("subject.osim"), std::string::npos) << r.out;
  const io::OsimModel scaled = io::readOsim((tmp.path() / "subject.osim").string());
  const auto mot = io::readMot(tmp.path() / "markers_walk.mot");
  const MarkerTrajectories fitted = io::readTrc(tmp.path() / "markers_walk_model_markers.trc");
  ASSERT_EQ(mot.motion.frames, 238);
  ASSERT_EQ(fitted.frames, 238);
  kinematics::Data<double> d(scaled.model);
  double worst = 0.0;
  int compared = 0;
  for (int f = 0; f < 238; f += 7) {
    Eigen::VectorXd q = scaled.model.defaultCoordinates();
    for (int k = 0; k < mot.motion.numCoordinates(); ++k) {
      const int c = scaled.model.findCoordinate(mot.motion.coordinate_names[k]);
      ASSERT_GE(c, 0) << mot.motion.coordinate_names[k];
      q[c] = mot.motion.at(f, k);
    }
    kinematics::computeMarkers(scaled.model, d, q);
    for (int j = 0; j < fitted.numMarkers(); ++j) {
      const int m = scaled.model.findMarker(fitted.marker_names[j]);
      ASSERT_GE(m, 0) << fitted.marker_names[j];
      if (!fitted.point(f, j).allFinite()) continue;
      worst = std::max(worst, (d.marker_positions.col(m) - fitted.point(f, j)).norm());
      ++compared;
    }
  }
  EXPECT_GT(compared, 30 * 60);
  EXPECT_LT(worst, 1e-6);  // the .mot's 10 decimals of a degree and the .trc's round trip
}

}  // namespace
}  // namespace mmc::tools
