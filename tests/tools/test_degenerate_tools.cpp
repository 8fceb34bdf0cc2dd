// `mmc triangulate` and `mmc reconstruct` on degenerate input (issue 12): exit 1, one line on stderr naming the
// file and what was expected, and no output written; and both still run on the good files they were made from.
#include <gtest/gtest.h>

#include "../test_util.hpp"
#include "commands.hpp"
#include "tool_util.hpp"

#include <mmc/io/calibration_toml.hpp>
#include <mmc/io/npy.hpp>
#include <mmc/io/trc.hpp>
#include <mmc/io/trc_checks.hpp>

#include <algorithm>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

namespace mmc::tools {
namespace {

namespace fs = std::filesystem;
using tool_test::Result;
using tool_test::run;

const std::string kPose2SimSession =
    std::string(MMC_SOURCE_DIR) + "/../shared/data/pose2sim-demo/demo_dde50b4/Pose2Sim/Demo/S00_Demo_Session";

int lines(const std::string& text) { return static_cast<int>(std::count(text.begin(), text.end(), '\n')); }

/// Runs `command` with `args` + --out OUT and expects exit 1, one line on stderr starting with "<name>: <file>: " and
/// holding `words`, and no OUT.
void expectRefused(CommandFunction command, const std::string& name, std::vector<std::string> args,
                   const fs::path& out, const std::string& file, const std::vector<std::string>& words) {
  args.insert(args.begin(), name);
  args.push_back("--out");
  args.push_back(out.string());
  const Result r = run(command, args);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_EQ(r.err.rfind(name + ": " + file + ": ", 0), 0u) << r.err;
  EXPECT_EQ(lines(r.err), 1) << "one line: " << r.err;
  for (const auto& w : words) EXPECT_NE(r.err.find(w), std::string::npos) << "'" << w << "' in: " << r.err;
  EXPECT_FALSE(fs::exists(out)) << out;
}

TEST(DegenerateTools, TriangulateAndReconstructRefuseDegenerateSessionsWithOneLineNamingTheFile) {
  const test::TemporaryFolder dir("mmc_degenerate_tools_");
  const std::string session = dir.file("session").string();
  ASSERT_EQ(run(runSynth, {"mmc synth", "--out", session, "--duration", "2", "--keypoints", "movi87", "--quiet"}).code,
            0);
  const std::string calibration = session + "/calibration.toml", keypoints = session + "/movi87/keypoints.npz";
  const fs::path out = dir.file("out.trc");

  // The good session: both tools run and write.
  for (auto [command, name] : {std::pair<CommandFunction, std::string>{runTriangulate, "mmc triangulate"},
                               {runReconstruct, "mmc reconstruct"}}) {
    const Result good = run(command, {name, "--calibration", calibration, "--keypoints", keypoints, "--method",
                                      "robust", "--out", out.string()});
    ASSERT_EQ(good.code, 0) << good.err;
    EXPECT_EQ(good.err.find("note:"), std::string::npos) << good.err;
    EXPECT_TRUE(fs::exists(out));
    EXPECT_NO_THROW(io::readTrcChecked(out));  // what mmc fit would read: Z up, left on the left
    fs::remove(out);
  }

  const Detections good = io::readDetectionsNpz(keypoints);
  const CameraRig rig = io::readCalibrationToml(calibration);
  auto writeDetections = [&](const std::string& file, const Detections& d) {
    const std::string path = dir.file(file).string();
    io::writeDetectionsNpz(path, d);
    return path;
  };
  // NaN pixels with a confidence.
  Detections nan = good;
  nan.set(3, 1, 10, std::numeric_limits<double>::quiet_NaN(), 500.0, 0.8);
  const std::string nan_file = writeDetections("nan.npz", nan);
  // All confidences zero.
  Detections zero = good;
  for (std::size_t i = 2; i < zero.values.size(); i += 3) zero.values[i] = 0.0;
  const std::string zero_file = writeDetections("zero.npz", zero);
  // One camera.
  Detections one(good.frames, {good.camera_names[1]}, good.keypoint_names, good.fps);
  for (int f = 0; f < good.frames; ++f) one.view(f, 0) = good.view(f, 1);
  const std::string one_file = writeDetections("one.npz", one);
  // Left and right swapped by the detector in every view (the names of each pair exchanged).
  Detections swapped = good;
  for (std::string& n : swapped.keypoint_names) {
    if (n.size() > 1 && (n[0] == 'l' || n[0] == 'r')) {
      const std::string other = std::string(1, n[0] == 'l' ? 'r' : 'l') + n.substr(1);
      if (std::find(good.keypoint_names.begin(), good.keypoint_names.end(), other) != good.keypoint_names.end())
        n = other;
    }
  }
  const std::string swapped_file = writeDetections("swapped.npz", swapped);
  // A calibration in kilometres, and one with a camera turned around.
  // The camera turned around is the one that detected the most (a camera must see the subject to be judged).
  std::string turned_name;
  long most = -1;
  for (int c = 0; c < good.numCameras(); ++c) {
    long n = 0;
    for (int f = 0; f < good.frames; ++f)
      for (int k = 0; k < good.numKeypoints(); ++k) n += good.confidence(f, c, k) > 0.5;
    if (n > most) {
      most = n;
      turned_name = good.camera_names[c];
    }
  }
  std::vector<Camera> km_cameras, turned_cameras;
  for (const Camera& c : rig) {
    km_cameras.emplace_back(c.name(), c.width(), c.height(), c.kind(), c.intrinsics(), c.distortion(), c.rotation(),
                            c.translation() / 1000.0);
    Eigen::Matrix3d R = c.rotation();
    Eigen::Vector3d t = c.translation();
    if (c.name() == turned_name) {
      R = Eigen::Vector3d(-1.0, 1.0, -1.0).asDiagonal() * R;
      t = -R * c.centerInWorld();
    }
    turned_cameras.emplace_back(c.name(), c.width(), c.height(), c.kind(), c.intrinsics(), c.distortion(), R, t);
  }
  const std::string km = dir.file("km.toml").string(), turned = dir.file("turned.toml").string();
  io::writeCalibrationToml(km, CameraRig(km_cameras));
  io::writeCalibrationToml(turned, CameraRig(turned_cameras));

  for (auto [command, name] : {std::pair<CommandFunction, std::string>{runTriangulate, "mmc triangulate"},
                               {runReconstruct, "mmc reconstruct"}}) {
    SCOPED_TRACE(name);
    expectRefused(command, name, {"--calibration", calibration, "--keypoints", nan_file}, out, nan_file,
                  {"camera '" + good.camera_names[1] + "'", "keypoint '" + good.keypoint_names[10] + "'", "frame 3",
                   "expected finite pixels"});
    expectRefused(command, name, {"--calibration", calibration, "--keypoints", zero_file}, out, zero_file,
                  {"every confidence is 0"});
    expectRefused(command, name, {"--calibration", calibration, "--keypoints", one_file}, out, one_file,
                  {"1 camera", "needs at least two cameras"});
    expectRefused(command, name, {"--calibration", calibration, "--keypoints", swapped_file}, out, swapped_file,
                  {"left and right keypoints swapped for the whole trial?"});
    expectRefused(command, name, {"--calibration", km, "--keypoints", keypoints}, out, km,
                  {"a calibration in kilometres"});
    expectRefused(command, name, {"--calibration", turned, "--keypoints", keypoints}, out, turned,
                  {"camera '" + turned_name + "' looks away from the subject"});
  }
}

TEST(DegenerateTools, TriangulateRefusesOpenPoseCamerasWithDifferentFrameCounts) {
  const test::TemporaryFolder dir("mmc_degenerate_tools_");
  const std::string trial = kPose2SimSession + "/S00_P00_Participant/S00_P00_T01_BalancingTrial";
  const std::string calibration = kPose2SimSession + "/S00_Calibration/Calib_qualisys.toml";
  for (const char* cam : {"cam1_json", "cam2_json", "cam3_json", "cam4_json"}) {
    fs::create_directories(dir.file(fs::path("pose") / cam));
    for (const auto& entry : fs::directory_iterator(fs::path(trial) / "pose" / cam))
      if (std::string(cam) != "cam2_json" || entry.path().filename().string() < "cam02.0050")
        fs::copy_file(entry.path(), dir.file(fs::path("pose") / cam / entry.path().filename()));
  }
  const fs::path out = dir.file("out.trc");
  const Result good = run(runTriangulate, {"mmc triangulate", "--calibration", calibration, "--keypoints", trial,
                                           "--fps", "60", "--out", out.string()});
  ASSERT_EQ(good.code, 0) << good.err;
  fs::remove(out);
  expectRefused(runTriangulate, "mmc triangulate",
                {"--calibration", calibration, "--keypoints", dir.path().string(), "--fps", "60"}, out,
                dir.path().string(), {"camera 'cam2' has 50 frames, camera 'cam1' 100", "frame counts disagree"});
}

}  // namespace
}  // namespace mmc::tools
