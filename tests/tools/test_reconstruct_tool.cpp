// `mmc reconstruct` in-process: a short noisy synthetic session reconstructed with the spline fit and scored against
// its truth beside per-frame triangulation, the Pose2Sim demo's OpenPose JSON, and bad input.
#include <gtest/gtest.h>

#include "commands.hpp"
#include "tool_util.hpp"

#include <mmc/io/trc.hpp>

#include "../test_util.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace mmc::tools {
namespace {

namespace fs = std::filesystem;

using tool_test::Result;
using tool_test::run;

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

/// Every file of a folder (relative path -> bytes).
std::map<std::string, std::string> filesOf(const fs::path& folder) {
  std::map<std::string, std::string> files;
  for (const auto& entry : fs::recursive_directory_iterator(folder))
    if (entry.is_regular_file()) files[fs::relative(entry.path(), folder).string()] = test::readFile(entry.path());
  return files;
}

/// The same inputs and seed give the same bytes: two `mmc synth` runs write identical sessions, and two spline
/// reconstructions with one solver thread write the same .trc. With 2 and 4 threads the last bits differ (2e-14 m
/// measured: Ceres sums in another order; issue 12 leaves bitwise identity across thread counts open), so across
/// thread counts the points must agree within 0.1 mm.
TEST(ReconstructTool, SameInputsGiveTheSameBytesAcrossRunsAndThreadCounts) {
  const test::TemporaryFolder dir("mmc_determinism_");
  const std::string first = dir.file("first").string(), second = dir.file("second").string();
  for (const std::string& session : {first, second}) {
    ASSERT_EQ(run(runSynth, {"mmc synth", "--out", session, "--duration", "1", "--keypoints", "movi87", "--quiet"})
                  .code,
              0);
  }
  const auto a = filesOf(first), b = filesOf(second);
  ASSERT_GT(a.size(), 5u);
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [name, bytes] : a) {
    const auto other = b.find(name);
    ASSERT_NE(other, b.end()) << name;
    EXPECT_TRUE(bytes == other->second) << name << " differs between two runs";
  }
  std::vector<std::string> outputs;
  for (const std::string threads : {"1", "1", "2", "4"}) {
    // The same file name in each run's folder: the .trc header holds it.
    const fs::path folder = dir.file("run_" + std::to_string(outputs.size()));
    fs::create_directories(folder);
    const std::string out = (folder / "spline.trc").string();
    const Result r = run(runReconstruct, {"mmc reconstruct", "--calibration", first + "/calibration.toml",
                                          "--keypoints", first + "/movi87/keypoints.npz", "--method", "spline",
                                          "--threads", threads, "--out", out});
    ASSERT_EQ(r.code, 0) << r.err;
    outputs.push_back(out);
  }
  EXPECT_TRUE(test::readFile(outputs[0]) == test::readFile(outputs[1])) << "two 1-thread runs differ";
  const MarkerTrajectories one = io::readTrc(outputs[0]);
  for (std::size_t i = 2; i < outputs.size(); ++i) {
    const MarkerTrajectories other = io::readTrc(outputs[i]);
    ASSERT_EQ(other.frames, one.frames);
    ASSERT_EQ(other.numMarkers(), one.numMarkers());
    double largest = 0.0;
    for (int f = 0; f < one.frames; ++f) {
      for (int k = 0; k < one.numMarkers(); ++k) {
        ASSERT_EQ(one.point(f, k).allFinite(), other.point(f, k).allFinite()) << "frame " << f << " marker " << k;
        if (one.point(f, k).allFinite()) largest = std::max(largest, (one.point(f, k) - other.point(f, k)).norm());
      }
    }
    std::cout << "spline fit, 1 vs " << (i == 2 ? 2 : 4) << " threads: largest point difference " << largest * 1e3
              << " mm\n";
    EXPECT_LT(largest, 1e-4);
  }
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
