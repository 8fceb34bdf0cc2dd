// Degenerate input refused before solving (issue 12; triangulation/input_checks.hpp, io/trc_checks.hpp): each check
// fires on a degenerate copy of good data, with one error naming the file / camera / keypoint and what was expected,
// and does not fire on the good data itself (the synthetic gait lab's default rig and detections, the Pose2Sim
// demo, OpenSim's and Pose2Sim's .trc files read with their axes).
#include <gtest/gtest.h>

#include "../test_util.hpp"

#include <mmc/io/calibration_toml.hpp>
#include <mmc/io/load_model.hpp>
#include <mmc/io/model_files.hpp>
#include <mmc/io/session_detections.hpp>
#include <mmc/io/trc.hpp>
#include <mmc/io/trc_checks.hpp>
#include <mmc/synth/world.hpp>
#include <mmc/trajectory/reconstruct.hpp>
#include <mmc/triangulation/input_checks.hpp>
#include <mmc/triangulation/robust.hpp>

#include <cmath>
#include <filesystem>
#include <functional>
#include <iostream>
#include <limits>
#include <string>
#include <vector>

namespace {

using namespace mmc;
namespace fs = std::filesystem;
using triangulation::checkTriangulationInput;

const std::string kRoot = std::string(MMC_SOURCE_DIR) + "/";
const std::string kData = kRoot + "../shared/data/";
const std::string kPose2SimSession = kData + "pose2sim-demo/demo_dde50b4/Pose2Sim/Demo/S00_Demo_Session/";
const std::string kPose2SimCalibration = kPose2SimSession + "S00_Calibration/Calib_qualisys.toml";
const std::string kStaticTrial = kPose2SimSession + "S00_P00_Participant/S00_P00_T00_StaticTrial";
const std::string kBalancingTrial = kPose2SimSession + "S00_P00_Participant/S00_P00_T01_BalancingTrial";

/// The Y-up .trc files of the shared data: Pose2Sim's (m) and OpenSim's (mm).
const std::vector<std::string> kYUpTrcFiles = {
    kStaticTrial + "/pose-3d/S00_P00_T00_StaticTrial_0-12.trc",
    kBalancingTrial + "/pose-3d/S00_P00_T01_BalancingTrial_0-100.trc",
    kBalancingTrial + "/pose-3d/S00_P00_T01_BalancingTrial_filt_butterworth_0-100.trc",
    kData + "pose2sim-demo/session_a948c20/Pose2Sim/S00_Demo_Session/S00_P00_SingleParticipant/"
            "S00_P00_T01_BalancingTrial/pose-3d/S00_P00_T01_BalancingTrial_0-100_filt_butterworth_LSTM.trc",
    kData + "opensim-rajagopal-walk/OpenSim/Examples/Moco/example3DWalking/markers_walk.trc",
};
/// A Z-up real file: OpenSim's walking2 markers, the C3D's lab frame (read as Y-up its body's up is -Y).
const std::string kZUpTrcFile = kData + "c3d-walking/OpenSim/Common/Test/std_walking2_markers.trc";

/// The error `f` throws (fails the test when it throws none or another type).
std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not an mmc::Error: " << e.what();
    return "";
  }
  ADD_FAILURE() << "no error";
  return "";
}

/// `message` is one line, starts with `where` and holds each of `words`.
void expectMessage(const std::string& message, const std::string& where, const std::vector<std::string>& words) {
  EXPECT_EQ(message.rfind(where + ": ", 0), 0u) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  for (const auto& w : words) EXPECT_NE(message.find(w), std::string::npos) << "'" << w << "' in: " << message;
}

/// The synthetic gait lab's default session (10 cameras, MOVI-87, noisy detector), 2 s, made once.
struct Synthetic {
  CameraRig rig;
  Detections detections;
  MarkerTrajectories truth;  ///< the true keypoints (world, Z up)
  KeypointSet keypoints;
};
const Synthetic& synthetic() {
  static const Synthetic s = [] {
    synth::KeypointSetModel m;
    m.name = "movi87";
    m.model_file = "rajagopal_neck/rajagopal_neck.urdf";
    m.marker_set_file = "rajagopal_neck/markers_movi87.toml";
    m.keypoints = io::readKeypointSet(kRoot + "models/keypoints/movi87.toml");
    m.model = io::loadModel(kRoot + "models/" + m.model_file, kRoot + "models/" + m.marker_set_file);
    synth::SessionConfig config;
    config.duration = 2.0;
    const synth::SyntheticSession session = synth::generateSession(config, {m});
    return Synthetic{session.rig, session.sets[0].observations.subject, session.sets[0].observations.truth,
                     m.keypoints};
  }();
  return s;
}

const CameraRig& pose2simRig() {
  static const CameraRig rig = io::readCalibrationToml(kPose2SimCalibration);
  return rig;
}
const Detections& pose2simStatic() {
  static const Detections d = [] {
    const KeypointSet set = io::readKeypointSet(kRoot + "models/keypoints/body25b.toml");
    return io::readSubjectDetections({kStaticTrial}, set, pose2simRig(), kPose2SimCalibration, 60.0).detections;
  }();
  return d;
}

/// A rig with every camera moved by `transform` of its camera_from_world (R, t) -> (R', t').
CameraRig transformed(const CameraRig& rig, const std::function<void(const Camera&, Eigen::Matrix3d&, Eigen::Vector3d&)>& f,
                      const std::string& only = "") {
  std::vector<Camera> cameras;
  for (const Camera& c : rig) {
    Eigen::Matrix3d R = c.rotation();
    Eigen::Vector3d t = c.translation();
    if (only.empty() || c.name() == only) f(c, R, t);
    cameras.emplace_back(c.name(), c.width(), c.height(), c.kind(), c.intrinsics(), c.distortion(), R, t);
  }
  return CameraRig(std::move(cameras));
}

/// The camera of `d` with the most detections of confidence > 0.5, and whether camera `c` has any.
int busiestCamera(const Detections& d) {
  int best = 0;
  long most = -1;
  for (int c = 0; c < d.numCameras(); ++c) {
    long n = 0;
    for (int f = 0; f < d.frames; ++f)
      for (int k = 0; k < d.numKeypoints(); ++k) n += d.confidence(f, c, k) > 0.5;
    if (n > most) {
      most = n;
      best = c;
    }
  }
  return best;
}
bool detects(const Detections& d, int c) {
  for (int f = 0; f < d.frames; ++f)
    for (int k = 0; k < d.numKeypoints(); ++k)
      if (d.confidence(f, c, k) > 0.5) return true;
  return false;
}

/// The keypoint names with left and right exchanged (a detector that swaps them for a whole trial): each left
/// name trades places with the right name of the same base.
std::vector<std::string> swappedNames(const std::vector<std::string>& names) {
  std::vector<std::string> out = names;
  std::vector<std::string> base(names.size());
  std::vector<char> side(names.size());
  for (std::size_t k = 0; k < names.size(); ++k) side[k] = triangulation::detail::sideOf(names[k], names, &base[k]);
  for (std::size_t k = 0; k < names.size(); ++k)
    for (std::size_t j = 0; j < names.size(); ++j)
      if (side[k] == 'L' && side[j] == 'R' && base[k] == base[j]) std::swap(out[k], out[j]);
  return out;
}

// --- the good data passes ------------------------------------------------------------------------------------------

TEST(DegenerateInput, GoodDataPassesEveryCheck) {
  const Synthetic& s = synthetic();
  const triangulation::InputReport report = checkTriangulationInput(s.rig, s.detections);
  EXPECT_TRUE(report.undetected_keypoints.empty());
  EXPECT_NO_THROW(triangulation::checkMarkerOrientation(s.truth, "truth"));
  const triangulation::BodyOrientation o = triangulation::bodyOrientation(s.truth);
  ASSERT_TRUE(o.up && o.forward);
  EXPECT_GT(o.up->z(), 0.95);
  EXPECT_NO_THROW(checkTriangulationInput(pose2simRig(), pose2simStatic()));
  for (const std::string& file : kYUpTrcFiles) {
    io::TrcReadOptions yup;
    yup.axes = io::TrcAxes::kOpenSimYUp;
    EXPECT_NO_THROW(io::readTrcChecked(file, yup)) << file;
  }
  EXPECT_NO_THROW(io::readTrcChecked(kZUpTrcFile));
}

// --- non-finite pixels ---------------------------------------------------------------------------------------------

TEST(DegenerateInput, NonFinitePixelWithConfidenceNamesCameraKeypointAndFrame) {
  Detections d = synthetic().detections;
  d.set(7, 3, 5, std::numeric_limits<double>::quiet_NaN(), 400.0, 0.9);
  expectMessage(errorOf([&] { checkTriangulationInput(synthetic().rig, d, {"calib.toml", "keypoints.npz"}); }),
                "keypoints.npz",
                {"camera '" + d.camera_names[3] + "'", "keypoint '" + d.keypoint_names[5] + "'", "frame 7",
                 "confidence 0.9", "expected finite pixels"});
  d.set(7, 3, 5, 100.0, std::numeric_limits<double>::infinity(), 0.9);
  expectMessage(errorOf([&] { triangulation::triangulate(synthetic().rig, d); }), "triangulate: detections",
                {"inf", "expected finite pixels"});
  d.set(7, 3, 5, 100.0, 200.0, std::numeric_limits<double>::quiet_NaN());
  expectMessage(errorOf([&] { checkTriangulationInput(synthetic().rig, d); }), "detections",
                {"confidence nan", "expected a finite number >= 0"});
  d.set(7, 3, 5, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN(), 0.0);
  EXPECT_NO_THROW(checkTriangulationInput(synthetic().rig, d));  // missing, as the readers write it
}

// --- confidences ---------------------------------------------------------------------------------------------------

TEST(DegenerateInput, AllConfidencesZeroIsAnErrorAndAKeypointNeverDetectedIsReported) {
  Detections d = synthetic().detections;
  const int nose = static_cast<int>(std::find(d.keypoint_names.begin(), d.keypoint_names.end(), "head") -
                                    d.keypoint_names.begin());
  ASSERT_LT(nose, d.numKeypoints());
  for (int f = 0; f < d.frames; ++f)
    for (int c = 0; c < d.numCameras(); ++c) d.set(f, c, nose, Detections::kMissing, Detections::kMissing, 0.0);
  const triangulation::InputReport report = checkTriangulationInput(synthetic().rig, d);
  EXPECT_EQ(report.undetected_keypoints, std::vector<std::string>{"head"});
  for (std::size_t i = 2; i < d.values.size(); i += 3) d.values[i] = 0.0;
  expectMessage(errorOf([&] { checkTriangulationInput(synthetic().rig, d, {"c.toml", "k.npz"}); }), "k.npz",
                {"every confidence is 0", "60 frames x 10 cameras x 87 keypoints"});
  expectMessage(errorOf([&] { triangulation::triangulate(synthetic().rig, d); }), "triangulate: detections",
                {"every confidence is 0"});
}

// --- one camera ----------------------------------------------------------------------------------------------------

TEST(DegenerateInput, OneCameraIsRefusedSayingTwoAreNeeded) {
  const Detections& all = synthetic().detections;
  const int busiest = busiestCamera(all);
  Detections one(all.frames, {all.camera_names[busiest]}, all.keypoint_names, all.fps);
  for (int f = 0; f < all.frames; ++f) one.view(f, 0) = all.view(f, busiest);
  expectMessage(errorOf([&] { triangulation::triangulate(synthetic().rig, one); }), "triangulate: detections",
                {"1 camera ('" + all.camera_names[busiest] + "')", "needs at least two cameras"});
  // Ten cameras, but only one detected anything.
  Detections d = all;
  for (int f = 0; f < d.frames; ++f)
    for (int c = 0; c < d.numCameras(); ++c)
      if (c != busiest)
        for (int k = 0; k < d.numKeypoints(); ++k) d.set(f, c, k, Detections::kMissing, Detections::kMissing, 0.0);
  expectMessage(errorOf([&] { checkTriangulationInput(synthetic().rig, d); }), "detections",
                {"only 1 of 10 cameras ('" + d.camera_names[busiest] + "')", "at least two cameras with detections"});
  expectMessage(errorOf([&] { trajectory::reconstruct(synthetic().rig, d, synthetic().keypoints); }),
                "reconstruct: detections", {"only 1 of 10 cameras"});
}

// --- calibration scale ---------------------------------------------------------------------------------------------

TEST(DegenerateInput, CalibrationInMillimetresOrKilometresIsRefused) {
  for (const CameraRig* rig : {&synthetic().rig, &pose2simRig()}) {
    EXPECT_NO_THROW(triangulation::checkRigScale(*rig, {}, "c.toml"));
    const CameraRig mm = transformed(*rig, [](const Camera&, Eigen::Matrix3d&, Eigen::Vector3d& t) { t *= 1000.0; });
    expectMessage(errorOf([&] { triangulation::checkRigScale(mm, {}, "c.toml"); }), "c.toml",
                  {"m from the centre of the rig: a calibration in millimetres? (expected metres, within 100 m)"});
    const CameraRig km = transformed(*rig, [](const Camera&, Eigen::Matrix3d&, Eigen::Vector3d& t) { t /= 1000.0; });
    expectMessage(errorOf([&] { triangulation::checkRigScale(km, {}, "c.toml"); }), "c.toml",
                  {"cameras are within", "a calibration in kilometres", "expected metres"});
  }
  // The reader's own check (from the world origin, ">100 m") refuses the millimetre file before any of this; the
  // rig-centre check also catches a rig far from its origin in code, and the kilometre one is only here.
  const CameraRig km =
      transformed(synthetic().rig, [](const Camera&, Eigen::Matrix3d&, Eigen::Vector3d& t) { t /= 1000.0; });
  expectMessage(errorOf([&] { triangulation::triangulate(km, synthetic().detections); }), "triangulate: calibration",
                {"a calibration in kilometres"});
}

// --- cameras that do not see the volume ----------------------------------------------------------------------------

/// The camera turned by 180 degrees about its own vertical (image y) axis, at the same place: it looks away.
void turnAround(const Camera& c, Eigen::Matrix3d& R, Eigen::Vector3d& t) {
  const Eigen::Vector3d centre = c.centerInWorld();
  R = Eigen::Vector3d(-1.0, 1.0, -1.0).asDiagonal() * R;
  t = -R * centre;
}

TEST(DegenerateInput, CameraLookingAwayFromTheVolumeIsNamed) {
  const std::vector<std::pair<const CameraRig*, const Detections*>> sessions = {
      {&synthetic().rig, &synthetic().detections}, {&pose2simRig(), &pose2simStatic()}};
  int checked = 0, named_sideways = 0;
  for (const auto& session : sessions) {
    const CameraRig* rig = session.first;
    const Detections* detections = session.second;
    EXPECT_NO_THROW(triangulation::checkCamerasSeeVolume(*rig, *detections, "c.toml"));
    for (int c = 0; c < detections->numCameras(); ++c) {
      if (!detects(*detections, c)) continue;  // nothing to judge it by
      ++checked;
      const std::string name = detections->camera_names[c];
      const CameraRig turned = transformed(*rig, turnAround, name);
      expectMessage(errorOf([&] { triangulation::checkCamerasSeeVolume(turned, *detections, "c.toml"); }), "c.toml",
                    {"camera '" + name + "' looks away from the subject", "behind it"});
      // Turned by 100 degrees about its vertical axis: the subject is behind it or far outside its image. Refused,
      // but the camera named may be another one: the turned camera's views enter the other cameras' triangulations
      // (a limitation, docs/bad-input.md), so only the refusal is checked here.
      const CameraRig sideways = transformed(
          *rig,
          [](const Camera& camera, Eigen::Matrix3d& R, Eigen::Vector3d& t) {
            const Eigen::Vector3d centre = camera.centerInWorld();
            R = Eigen::AngleAxisd(1.75, Eigen::Vector3d::UnitY()).toRotationMatrix() * R;
            t = -R * centre;
          },
          name);
      const std::string message =
          errorOf([&] { triangulation::checkCamerasSeeVolume(sideways, *detections, "c.toml"); });
      named_sideways += message.find("camera '" + name + "'") != std::string::npos;
      expectMessage(message, "c.toml", {"the subject"});
    }
  }
  std::cout << checked << " cameras turned around and sideways; the sideways camera itself named in "
            << named_sideways << "\n";
  EXPECT_GE(checked, 6);
  const int busiest = busiestCamera(synthetic().detections);
  const std::string name = synthetic().detections.camera_names[busiest];
  const CameraRig turned = transformed(synthetic().rig, turnAround, name);
  expectMessage(errorOf([&] { triangulation::triangulate(turned, synthetic().detections); }),
                "triangulate: calibration", {"camera '" + name + "' looks away"});
}

// --- frame counts and rates ----------------------------------------------------------------------------------------

TEST(DegenerateInput, OpenPoseFoldersWithDifferentFrameCountsAreRefused) {
  EXPECT_NO_THROW(io::checkOpenPoseFrameCounts({fs::path(kStaticTrial)}));
  EXPECT_NO_THROW(io::checkOpenPoseFrameCounts({fs::path(kBalancingTrial)}));
  const test::TemporaryFolder folder("mmc_degenerate_");
  // The balancing trial (100 frames per camera) with camera 3 cut to 80 frames.
  for (const char* cam : {"cam1_json", "cam2_json", "cam3_json", "cam4_json"}) {
    fs::create_directories(folder.file(fs::path("pose") / cam));
    int n = 0;
    for (const auto& entry : fs::directory_iterator(fs::path(kBalancingTrial) / "pose" / cam)) {
      const bool keep = std::string(cam) != "cam3_json" || entry.path().filename().string() < "cam03.0080";
      if (keep) fs::copy_file(entry.path(), folder.file(fs::path("pose") / cam / entry.path().filename()));
      n += keep;
    }
    EXPECT_EQ(n, std::string(cam) == "cam3_json" ? 80 : 100);
  }
  const KeypointSet set = io::readKeypointSet(kRoot + "models/keypoints/body25b.toml");
  expectMessage(errorOf([&] {
                  io::readSubjectDetections({folder.path().string()}, set, pose2simRig(), kPose2SimCalibration, 60.0);
                }),
                folder.path().string(), {"camera 'cam3' has 80 frames, camera 'cam1' 100", "frame counts disagree"});
  // Two files missing inside the span: aligned by number, accepted.
  EXPECT_NO_THROW(triangulation::checkFrameCounts({"a", "b"}, {100, 98}, {0, 0}, {99, 99}, "x"));
  expectMessage(errorOf([] { triangulation::checkFrameCounts({"a", "b"}, {100, 100}, {0, 20}, {99, 139}, "x"); }),
                "x", {"frame spans disagree"});
}

TEST(DegenerateInput, CameraTimestampsAtDifferentRatesAreRefused) {
  std::vector<std::vector<double>> stamps(3);
  for (int i = 0; i < 90; ++i) {
    stamps[0].push_back(i / 30.0);
    stamps[1].push_back(0.004 + i / 30.0 + (i % 7 == 0 ? 0.003 : 0.0));  // jitter and an offset: same rate
    stamps[2].push_back(i / 30.0);
  }
  stamps[1].erase(stamps[1].begin() + 40);  // a dropped frame
  EXPECT_NEAR(triangulation::checkFrameRates({"a", "b", "c"}, stamps, "timestamps"), 30.0, 1e-9);
  for (double& t : stamps[2]) t *= 30.0 / 25.0;
  expectMessage(errorOf([&] { triangulation::checkFrameRates({"a", "b", "c"}, stamps, "timestamps"); }), "timestamps",
                {"camera 'c' runs at 25", "the others at 30", "frame rates disagree"});
}

// --- vertical axis -------------------------------------------------------------------------------------------------

TEST(DegenerateInput, YUpTrcReadAsZUpIsRefusedOnEveryRealFile) {
  for (const std::string& file : kYUpTrcFiles) {
    io::TrcReadOptions yup;
    yup.axes = io::TrcAxes::kOpenSimYUp;
    const MarkerTrajectories right = io::readTrc(file, yup), wrong = io::readTrc(file);
    const triangulation::BodyOrientation o = triangulation::bodyOrientation(right);
    ASSERT_TRUE(o.up) << file;
    std::cout << fs::path(file).filename().string() << ": up (" << o.up->transpose() << "), extents ("
              << o.extent.transpose() << ") m, forward " << o.forward_length << " m\n";
    EXPECT_GT(o.up->z(), 0.9) << file;
    expectMessage(errorOf([&] { io::checkTrcTrial(wrong, file); }), file,
                  {"along +Y, not +Z", "a Y-up (OpenSim) file read as Z-up?"});
  }
  // Z-up files read as Y-up: OpenSim's walking2 markers and the synthetic truth.
  {
    io::TrcReadOptions yup;
    yup.axes = io::TrcAxes::kOpenSimYUp;
    const triangulation::BodyOrientation o = triangulation::bodyOrientation(io::readTrc(kZUpTrcFile));
    ASSERT_TRUE(o.up);
    std::cout << fs::path(kZUpTrcFile).filename().string() << " (Z up): up (" << o.up->transpose() << "), extents ("
              << o.extent.transpose() << ") m, forward " << o.forward_length << " m\n";
    EXPECT_GT(o.up->z(), 0.9);
    expectMessage(errorOf([&] { io::readTrcChecked(kZUpTrcFile, yup); }), kZUpTrcFile,
                  {"along -Y, not +Z", "a Z-up file read as Y-up?"});
  }
  const test::TemporaryFolder folder("mmc_degenerate_");
  const fs::path truth = folder.file("truth.trc");
  io::writeTrc(truth, synthetic().truth);
  io::TrcReadOptions yup;
  yup.axes = io::TrcAxes::kOpenSimYUp;
  EXPECT_NO_THROW(io::readTrcChecked(truth));
  expectMessage(errorOf([&] { io::readTrcChecked(truth, yup); }), truth.string(),
                {"along -Y, not +Z", "a Z-up file read as Y-up?"});
  // Without head or foot names: the tallest per-frame extent.
  MarkerTrajectories unnamed = io::readTrc(kYUpTrcFiles[4]);
  for (int k = 0; k < unnamed.numMarkers(); ++k) unnamed.marker_names[k] = "m" + std::to_string(k);
  EXPECT_FALSE(triangulation::bodyOrientation(unnamed).up);
  expectMessage(errorOf([&] { triangulation::checkVerticalAxis(unnamed, "u.trc"); }), "u.trc",
                {"m tall along Y", "a Y-up (OpenSim) file read as Z-up?"});
  io::TrcReadOptions walk_yup;
  walk_yup.axes = io::TrcAxes::kOpenSimYUp;
  MarkerTrajectories unnamed_right = io::readTrc(kYUpTrcFiles[4], walk_yup);
  unnamed_right.marker_names = unnamed.marker_names;
  EXPECT_NO_THROW(triangulation::checkVerticalAxis(unnamed_right, "u.trc"));
}

// --- left and right ------------------------------------------------------------------------------------------------

TEST(DegenerateInput, LeftRightSwappedForTheWholeTrialIsRefused) {
  // The true keypoints, and the real Y-up files read correctly, with their left/right names exchanged.
  std::vector<MarkerTrajectories> trials = {synthetic().truth, io::readTrc(kZUpTrcFile)};
  for (const std::string& file : kYUpTrcFiles) {
    io::TrcReadOptions yup;
    yup.axes = io::TrcAxes::kOpenSimYUp;
    trials.push_back(io::readTrc(file, yup));
  }
  for (const MarkerTrajectories& trial : trials) {
    EXPECT_NO_THROW(triangulation::checkLeftRight(trial, "t.trc"));
    const triangulation::BodyOrientation o = triangulation::bodyOrientation(trial);
    int left = 0;
    for (const auto& p : o.pairs) left += p.lateral > triangulation::kMinPairSeparation;
    EXPECT_GE(left, 3) << trial.marker_names[0];  // decidable, and decided right
    MarkerTrajectories swapped = trial;
    swapped.marker_names = swappedNames(trial.marker_names);
    ASSERT_NE(swapped.marker_names, trial.marker_names);
    expectMessage(errorOf([&] { triangulation::checkLeftRight(swapped, "t.trc"); }), "t.trc",
                  {"left and right keypoints swapped for the whole trial?", "m to the right of", "pairs mirrored"});
  }
  // In the detections: a detector that swaps left and right in every view, before anything is solved.
  Detections d = synthetic().detections;
  d.keypoint_names = swappedNames(d.keypoint_names);
  expectMessage(errorOf([&] { triangulation::triangulate(synthetic().rig, d); }), "triangulate: detections",
                {"left and right keypoints swapped"});
  // Where it cannot decide: no heel/toe or ear/nose names.
  MarkerTrajectories no_feet = synthetic().truth;
  for (std::string& n : no_feet.marker_names)
    if (n.find("toe") != std::string::npos || n.find("hee") != std::string::npos ||
        n.find("metatarsal") != std::string::npos)
      n = "x" + n;
  no_feet.marker_names = swappedNames(no_feet.marker_names);
  EXPECT_FALSE(triangulation::bodyOrientation(no_feet).forward);
  EXPECT_NO_THROW(triangulation::checkLeftRight(no_feet, "t.trc"));
}

TEST(DegenerateInput, SideNames) {
  std::string base;
  const std::vector<std::string> names = {"LHip", "RHip", "R.ASIS", "L.ASIS", "lback", "rback", "lumbar",
                                          "left_ear", "knee_r", "knee_l", "Lone"};
  EXPECT_EQ(triangulation::detail::sideOf("LHip", names, &base), 'L');
  EXPECT_EQ(base, "hip");
  EXPECT_EQ(triangulation::detail::sideOf("R.ASIS", names, &base), 'R');
  EXPECT_EQ(base, "asis");
  EXPECT_EQ(triangulation::detail::sideOf("lback", names, &base), 'L');
  EXPECT_EQ(triangulation::detail::sideOf("lumbar", names, &base), 0);  // no "rumbar"
  EXPECT_EQ(triangulation::detail::sideOf("left_ear", names, &base), 'L');
  EXPECT_EQ(base, "ear");
  EXPECT_EQ(triangulation::detail::sideOf("knee_r", names, &base), 'R');
  EXPECT_EQ(base, "knee");
  EXPECT_EQ(triangulation::detail::sideOf("Lone", names, &base), 0);
}

}  // namespace
