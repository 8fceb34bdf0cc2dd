// mmc's IK on real marker data with OpenSim's own models and IK set-ups, against OpenSim's results: the Rajagopal
// walking trial (markers_walk.trc on subject_walk_scaled.osim with ik_tasks_walk.xml; coordinates.sto is IK
// adjusted by RRA, so only near-IK) and Pose2Sim's Balancing trial (their filtered .trc on their scaled Body25b
// model with their IK set-up; their IK's .mot). Bands are the measured figures with a margin (closing note of
// issue 11; the full table is mmc_bench_fit --table).
#include <gtest/gtest.h>

#include <mmc/fit/subject_fit.hpp>
#include <mmc/io/ik_setup.hpp>
#include <mmc/io/load_model.hpp>
#include <mmc/io/mot.hpp>
#include <mmc/io/trc.hpp>

#include <cmath>
#include <map>

namespace {

const std::string kData = std::string(MMC_SOURCE_DIR) + "/../shared/data/";
const std::string kWalk = kData + "opensim-rajagopal-walk/OpenSim/Examples/Moco/example3DWalking/";
const std::string kP2s = kData + "pose2sim-demo/";

struct IkRun {
  mmc::kinematics::Model<double> model;
  mmc::MarkerTrajectories markers;
  mmc::fit::MarkerBinding binding;
  mmc::fit::TrialFit trial;
};

/// IK of a .trc (OpenSim's Y-up axes) on an .osim model with the set-up's marker weights and coordinate tasks.
IkRun runIk(const std::string& osim, const std::string& setup_path, const std::string& trc_path) {
  IkRun run;
  run.model = mmc::io::loadModel(osim);
  const mmc::io::IkSetup setup = mmc::io::readIkSetup(setup_path);
  EXPECT_TRUE(mmc::io::applyIkMarkerWeights(run.model, setup).empty());
  mmc::fit::FitOptions options;
  for (const auto& t : mmc::io::coordinateTasks(run.model, setup))
    options.ik.tasks.push_back({t.coordinate, t.value, t.value, t.weight});
  mmc::io::TrcReadOptions trc;
  trc.axes = mmc::io::TrcAxes::kOpenSimYUp;
  run.markers = mmc::io::readTrc(trc_path, trc);
  run.binding = mmc::fit::bindMarkers(run.model, run.markers, trc_path, options.ik.min_markers);
  const Eigen::Matrix3Xd scales = Eigen::Matrix3Xd::Ones(3, run.model.numScaleGroups());
  run.trial = mmc::fit::trackTrial(run.model, scales, run.model.markerOffsets(), run.markers, run.binding, options,
                                   nullptr, "ik");
  return run;
}

/// RMS over frames and weighted markers of |model marker - measured| (m) for the frames' coordinates `q_of(f)`.
template <typename Q>
double markerRms(const IkRun& run, const std::vector<int>& frames, Q q_of) {
  mmc::kinematics::Data<double> d(run.model);
  double sum = 0.0;
  int n = 0;
  for (int f : frames) {
    mmc::kinematics::computeMarkers(run.model, d, q_of(f));
    for (int m = 0; m < run.model.numMarkers(); ++m) {
      const int j = run.binding.column[m];
      if (j < 0 || run.model.marker(m).weight <= 0.0) continue;
      const auto p = run.markers.point(f, j);
      if (!p.allFinite()) continue;
      sum += (d.marker_positions.col(m) - p).squaredNorm();
      ++n;
    }
  }
  return std::sqrt(sum / n);
}

/// Per coordinate of the model, the RMS difference (degrees or mm) between mmc's motion and the reference at the
/// reference rows `row_of(frame)` (-1: no row).
template <typename Row>
std::map<std::string, double> coordinateRms(const IkRun& run, const mmc::io::MotFile& reference, Row row_of) {
  std::map<std::string, double> out;
  for (int k = 0; k < reference.motion.numCoordinates(); ++k) {
    const int c = run.model.findCoordinate(reference.motion.coordinate_names[k]);
    if (c < 0 || run.model.coordinate(c).locked) continue;
    double sum = 0.0;
    int n = 0;
    for (int f = 0; f < run.markers.frames; ++f) {
      const int r = row_of(f);
      if (r < 0 || !run.trial.frames[f].solved) continue;
      const double e = run.trial.motion.at(f, c) - reference.motion.at(r, k);
      sum += e * e;
      ++n;
    }
    if (n == 0) continue;
    out[run.model.coordinate(c).name] =
        std::sqrt(sum / n) * (run.model.coordinate(c).rotational ? 180.0 / M_PI : 1000.0);
  }
  return out;
}

mmc::io::MotFile readReference(const IkRun& run, const std::string& path) {
  mmc::io::MotReadOptions options;
  options.is_translational = [&](const std::string& n) {
    const int c = run.model.findCoordinate(n);
    return c < 0 || !run.model.coordinate(c).rotational;
  };
  return mmc::io::readMot(path, options);
}

}  // namespace

TEST(OpenSimIk, RajagopalWalkingTrial) {
  const IkRun run = runIk(kWalk + "subject_walk_scaled.osim", kWalk + "ik_tasks_walk.xml", kWalk + "markers_walk.trc");
  ASSERT_EQ(run.markers.frames, 238);
  EXPECT_EQ(run.binding.bound, 41);
  EXPECT_EQ(run.trial.solved_frames, 238);
  const mmc::io::MotFile sto = readReference(run, kWalk + "coordinates.sto");
  ASSERT_GT(sto.motion.frames, 1000);
  // The .trc is at 100 Hz from t = 0, the .sto at 1 kHz from t = 0.45 s: 135 common frames.
  auto rowOf = [&](int f) {
    const double t = f / run.markers.fps;
    const long r = std::lround((t - sto.time[0]) * 1000.0);
    return r >= 0 && r < sto.motion.frames && std::abs(sto.time[r] - t) < 1e-6 ? static_cast<int>(r) : -1;
  };
  std::vector<int> common;
  for (int f = 0; f < run.markers.frames; ++f)
    if (rowOf(f) >= 0) common.push_back(f);
  ASSERT_EQ(common.size(), 135u);
  const double mmc_rms = markerRms(run, common, [&](int f) { return Eigen::VectorXd(run.trial.motion.row(f)); });
  const double sto_rms = markerRms(run, common, [&](int f) {
    Eigen::VectorXd q = run.model.defaultCoordinates();
    for (int k = 0; k < sto.motion.numCoordinates(); ++k) {
      const int c = run.model.findCoordinate(sto.motion.coordinate_names[k]);
      if (c >= 0) q[c] = sto.motion.at(rowOf(f), k);
    }
    return q;
  });
  EXPECT_LT(mmc_rms, 0.0135);   // measured 12.2 mm
  EXPECT_GT(sto_rms, 0.030);    // 33.2 mm: RRA moved the coordinates away from the markers
  const auto rms = coordinateRms(run, sto, rowOf);
  // Measured (deg): knee 2.7 / 1.5, ankle 3.0 / 2.3, hip adduction 2.2 / 2.4, pelvis list 1.0; pelvis tilt 6.3
  // and hip flexion 7.8 / 6.1 (RRA's pelvis tilt change, carried by both hips).
  EXPECT_LT(rms.at("knee_angle_r"), 3.5);
  EXPECT_LT(rms.at("knee_angle_l"), 2.0);
  EXPECT_LT(rms.at("ankle_angle_r"), 3.8);
  EXPECT_LT(rms.at("ankle_angle_l"), 3.0);
  EXPECT_LT(rms.at("hip_adduction_r"), 2.8);
  EXPECT_LT(rms.at("hip_adduction_l"), 3.0);
  EXPECT_LT(rms.at("pelvis_list"), 1.3);
  EXPECT_LT(rms.at("pelvis_tilt"), 7.5);
  EXPECT_LT(rms.at("hip_flexion_r"), 9.0);
  EXPECT_LT(rms.at("hip_flexion_l"), 7.5);
}

TEST(OpenSimIk, Pose2SimBalancingTrial) {
  const std::string trial = kP2s + "batch_8de51c7/Pose2Sim/S00_Demo_BatchSession/S00_P00_SingleParticipant/S00_P00_OpenSim/";
  const IkRun run = runIk(trial + "Model_Pose2Sim_body25b_scaled.osim",
                          kP2s + "batch_8de51c7/Pose2Sim/OpenSim_Setup/IK_Setup_Pose2Sim_Body25b.xml",
                          kP2s + "session_a948c20/Pose2Sim/S00_Demo_Session/S00_P00_SingleParticipant/"
                                 "S00_P00_T01_BalancingTrial/pose-3d/S00_P00_T01_BalancingTrial_0-100_filt_butterworth.trc");
  ASSERT_EQ(run.markers.frames, 100);
  EXPECT_EQ(run.binding.bound, 21);
  EXPECT_EQ(run.trial.solved_frames, 100);
  const mmc::io::MotFile mot = readReference(run, trial + "S00_P00_T01_BalancingTrial_filt_butterworth_0-100_body25b.mot");
  ASSERT_EQ(mot.motion.frames, 100);  // row f is frame f (both from t = 1/60 s at 60 Hz)
  std::vector<int> all;
  for (int f = 0; f < 100; ++f) all.push_back(f);
  const double mmc_rms = markerRms(run, all, [&](int f) { return Eigen::VectorXd(run.trial.motion.row(f)); });
  const double their_rms = markerRms(run, all, [&](int f) {
    Eigen::VectorXd q = run.model.defaultCoordinates();
    for (int k = 0; k < mot.motion.numCoordinates(); ++k) {
      const int c = run.model.findCoordinate(mot.motion.coordinate_names[k]);
      if (c >= 0) q[c] = mot.motion.at(f, k);
    }
    return q;
  });
  double mean_frame_rms = 0.0;  // OpenSim's figure: the mean over frames of each frame's marker_error_RMS
  for (int f : all)
    mean_frame_rms += markerRms(run, {f}, [&](int) { return Eigen::VectorXd(run.trial.motion.row(f)); }) / 100.0;
  // Measured: mmc 38.7 mm (mean per frame 38.3); their coordinates on the same model and markers 47.0 mm (their
  // .mot came from their batch run's own triangulation, which is not in the data; OpenSim reported 37.0 mm mean per
  // frame on the demo's data and model of that version).
  EXPECT_LT(mmc_rms, 0.041);
  EXPECT_LT(mean_frame_rms, 0.040);
  EXPECT_LT(mmc_rms, their_rms - 0.005);
  const auto rms = coordinateRms(run, mot, [](int f) { return f; });
  // Measured (deg): pelvis tilt 2.7, list 0.9, rotation 1.5; hip flexion 1.2 / 2.5, adduction 2.7 / 2.0, rotation
  // 1.5 / 3.1; knee 3.1 / 3.7; ankle 2.7 / 1.1; the arms and neck (one marker per segment) 4-23.
  EXPECT_LT(rms.at("pelvis_tilt"), 3.5);
  EXPECT_LT(rms.at("pelvis_list"), 1.2);
  EXPECT_LT(rms.at("hip_flexion_r"), 1.6);
  EXPECT_LT(rms.at("hip_flexion_l"), 3.2);
  EXPECT_LT(rms.at("knee_angle_r"), 4.0);
  EXPECT_LT(rms.at("knee_angle_l"), 4.7);
  EXPECT_LT(rms.at("ankle_angle_r"), 3.5);
  EXPECT_LT(rms.at("ankle_angle_l"), 1.5);
}
