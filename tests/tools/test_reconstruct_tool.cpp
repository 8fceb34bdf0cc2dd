// `mmc reconstruct` in-process: a short noisy synthetic session reconstructed with the spline fit and scored against
// its truth beside per-frame triangulation, the Pose2Sim demo's OpenPose JSON, and bad input.
#include <gtest/gtest.h>

#include "commands.hpp"

#include <mmc/io/trc.hpp>

#include "../test_util.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

namespace mmc::tools {
namespace {

namespace fs = std::filesystem;

struct Result {
  int code = -1;
  std::string out, err;
};

Result run(CommandFunction command, const std::vector<std::string>& args) {
  std::ostringstream out, err;
  Result r;
  r.code = runWithArgs(command, args, out, err);
  r.out = out.str();
  r.err = err.str();
  return r;
}

/// Median and maximum distance (m) of the finite points of `result` to `truth`, and how many there are.
struct Distances {
  double median = NAN, max = NAN;
  std::size_t count = 0;
};
Distances distances(const MarkerTrajectories& result, const MarkerTrajectories& truth) {
  std::vector<double> d;
  for (int f = 0; f < result.frames; ++f)
    for (int k = 0; k < result.numMarkers(); ++k)
      if (result.point(f, k).allFinite()) d.push_back((result.point(f, k) - truth.point(f, k)).norm());
  Distances out;
  out.count = d.size();
  if (d.empty()) return out;
  std::sort(d.begin(), d.end());
  out.median = d[d.size() / 2];
  out.max = d.back();
  return out;
}

TEST(ReconstructTool, SplineFitOfASyntheticSessionBeatsTriangulation) {
  const test::TemporaryFolder dir("mmc_reconstruct_");
  const std::string session = dir.file("session").string();
  ASSERT_EQ(run(runSynth, {"mmc synth", "--out", session, "--duration", "2", "--keypoints", "movi87", "--quiet"}).code, 0);
  const std::string calibration = session + "/calibration.toml", keypoints = session + "/movi87/keypoints.npz";
  const std::string spline = dir.file("spline.trc").string(), robust = dir.file("robust.trc").string();
  const Result fitted = run(runReconstruct, {"mmc reconstruct", "--calibration", calibration, "--keypoints", keypoints,
                                             "--method", "spline", "--out", spline});
  ASSERT_EQ(fitted.code, 0) << fitted.err;
  EXPECT_NE(fitted.out.find("MOVI_87"), std::string::npos) << fitted.out;  // the set found from the .npz's names
  EXPECT_NE(fitted.err.find("fitting: iteration"), std::string::npos) << fitted.err;
  ASSERT_EQ(run(runReconstruct, {"mmc reconstruct", "--calibration", calibration, "--keypoints", keypoints,
                                 "--method", "robust", "--out", robust})
                .code,
            0);
  // The points the detector aims at: the true markers moved by each keypoint's bias on the body.
  const MarkerTrajectories truth = io::readTrc(session + "/movi87/truth/aim_points.trc");
  const Distances s = distances(io::readTrc(spline), truth), r = distances(io::readTrc(robust), truth);
  EXPECT_GT(s.count, r.count);    // the fit bridges what per-frame triangulation leaves out
  EXPECT_LT(s.median, r.median);  // and is more accurate where both report
  EXPECT_LT(s.median, 0.009);  // measured 6.2 mm; robust triangulation 7.1 mm on this 2 s walk
}

TEST(ReconstructTool, BadInputIsOneErrorAndNoOutput) {
  const test::TemporaryFolder dir("mmc_reconstruct_bad_");
  const fs::path out = dir.file("out.trc");
  const std::string calibration = std::string(MMC_SOURCE_DIR) +
                                  "/../shared/data/pose2sim-demo/demo_dde50b4/Pose2Sim/Demo/S00_Demo_Session/"
                                  "S00_Calibration/Calib_qualisys.toml";
  const Result missing = run(runReconstruct, {"mmc reconstruct", "--calibration", calibration, "--keypoints",
                                              dir.file("none.npz").string(), "--out", out.string()});
  EXPECT_EQ(missing.code, 1);
  EXPECT_NE(missing.err.find("none.npz"), std::string::npos) << missing.err;
  EXPECT_FALSE(fs::exists(out));
  const Result method = run(runReconstruct, {"mmc reconstruct", "--calibration", calibration, "--keypoints",
                                             dir.file("none.npz").string(), "--method", "magic", "--out", out.string()});
  EXPECT_EQ(method.code, 2);
}

}  // namespace
}  // namespace mmc::tools
