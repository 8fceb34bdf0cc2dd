// The `mmc` tool's subcommands run in-process: model info on the full-body model, errors and exit codes.
#include <gtest/gtest.h>

#include "../test_util.hpp"
#include "commands.hpp"
#include "tool_util.hpp"

#include <mmc/io/trc.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace mmc::tools {
namespace {

namespace fs = std::filesystem;

const std::string kModels = std::string(MMC_SOURCE_DIR) + "/models/rajagopal_neck/";

using tool_test::Result;
using tool_test::run;

int count(const std::string& text, const std::string& what) {
  int n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + what.size())) ++n;
  return n;
}

/// The whitespace-separated cells after the index of the table row whose second cell is `name` (the row
/// "  16  knee_angle_r  deg ..." gives {"knee_angle_r", "deg", ...}), or nothing.
std::vector<std::string> rowCells(const std::string& text, const std::string& name) {
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    std::istringstream words(line);
    std::vector<std::string> cells;
    for (std::string w; words >> w;) cells.push_back(w);
    if (cells.size() >= 2 && cells[1] == name) return {cells.begin() + 1, cells.end()};
  }
  return {};
}

using mmc::test::readFile;
using mmc::test::TemporaryFolder;

TEST(Tools, ModelInfoFullBodyReportsCoordinatesAndMarkers) {
  const TemporaryFolder folder("mmc_test_tools_");
  const fs::path json = folder.file("model.json");
  const Result r = run(runModelInfo, {"mmc model info", kModels + "rajagopal_neck.urdf", "--markers",
                                      kModels + "markers_movi87.toml", "--json", json.string()});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  EXPECT_NE(r.out.find("Model        rajagopal_neck\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("DoF          40 independent coordinates, 36 unlocked"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Markers      87 "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Marker set   MOVI_87"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Coordinates (40;"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Markers (87;"), std::string::npos) << r.out;
  // The knee row: rotational, limits shown in degrees (0 to 120); the four wrist coordinates are locked.
  EXPECT_EQ(rowCells(r.out, "knee_angle_r"),
            (std::vector<std::string>{"knee_angle_r", "deg", "0.0", "0.0", "120.0"}));
  EXPECT_EQ(rowCells(r.out, "pelvis_ty"), (std::vector<std::string>{"pelvis_ty", "m", "0.940", "-1.000", "2.000"}));
  for (const char* wrist : {"wrist_flex_r", "wrist_dev_r", "wrist_flex_l", "wrist_dev_l"})
    EXPECT_EQ(rowCells(r.out, wrist).back(), "locked") << wrist;

  ASSERT_TRUE(fs::exists(json));
  EXPECT_EQ(folder.entries(), std::vector<std::string>{"model.json"});  // no temporary file left
  const nlohmann::json j = nlohmann::json::parse(readFile(json));
  ASSERT_EQ(j["coordinates"].size(), 40u);
  EXPECT_EQ(j["coordinates"][16]["index"], 16);
  ASSERT_EQ(j["markers"].size(), 87u);
  EXPECT_EQ(j["markers"][0]["offset"].size(), 3u);
  EXPECT_EQ(j["degrees_of_freedom"]["coordinates"], 40);
  EXPECT_EQ(j["degrees_of_freedom"]["unlocked"], 36);
  // JSON is in SI units: the knee's limits in radians (the table above shows 0 to 120 degrees).
  int knees = 0;
  for (const auto& c : j["coordinates"])
    if (c["name"] == "knee_angle_r") {
      ++knees;
      EXPECT_EQ(c["lower"].get<double>(), 0.0);
      EXPECT_NEAR(c["upper"].get<double>(), 120.0 * 3.14159265358979323846 / 180.0, 1e-4);
      EXPECT_EQ(c["unit"], "rad");
    }
  EXPECT_EQ(knees, 1);
}

TEST(Tools, ModelInfoThroughTheDispatcher) {
  const Result r = run(runMmc, {"mmc", "model", "info", kModels + "rajagopal_neck.toml", "--pose", "zero"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("DoF          40 independent coordinates"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Markers      0 "), std::string::npos) << r.out;  // no marker set given
}

TEST(Tools, MissingMarkerSetFileIsAnErrorNamingIt) {
  const Result r = run(runModelInfo, {"mmc model info", kModels + "rajagopal_neck.urdf", "--markers",
                                      "no_such_markers.toml"});
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.out, "");
  EXPECT_EQ(r.err.rfind("mmc model info: ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find("no_such_markers.toml"), std::string::npos) << r.err;
  EXPECT_EQ(count(r.err, "\n"), 1) << "one line: " << r.err;
}

TEST(Tools, MissingModelFileIsAnErrorNamingIt) {
  const Result r = run(runMmc, {"mmc", "model", "info", "no_such_model.urdf"});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("no_such_model.urdf"), std::string::npos) << r.err;
}

TEST(Tools, ModelInfoOnAPlainUrdf) {
  const TemporaryFolder folder("mmc_test_tools_");
  const fs::path urdf = folder.write("two_links.urdf", R"(<robot name="two_links">
  <link name="base"/>
  <link name="arm"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="arm"/><origin xyz="0 0 1" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.5707963267948966" upper="0.7853981633974483" effort="1" velocity="1"/>
  </joint>
</robot>)");
  const Result r = run(runModelInfo, {"mmc model info", urdf.string()});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("Model        two_links\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Bodies       2 (1 scaled, 1 unscaled links)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Joints       2: 1 revolute, 1 fixed"), std::string::npos) << r.out;
  EXPECT_EQ(rowCells(r.out, "shoulder"), (std::vector<std::string>{"shoulder", "deg", "0.0", "-90.0", "45.0"}));
}

TEST(Tools, UnknownCommandExitsTwo) {
  const Result r = run(runMmc, {"mmc", "frobnicate"});
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "mmc: unknown command 'frobnicate'; run 'mmc help' for the list of commands\n");
  const Result nested = run(runMmc, {"mmc", "model", "frobnicate"});
  EXPECT_EQ(nested.code, 2);
  EXPECT_NE(nested.err.find("run 'mmc model help'"), std::string::npos) << nested.err;
}

TEST(Tools, UnknownOptionExitsTwo) {
  const Result r = run(runModelInfo, {"mmc model info", kModels + "rajagopal_neck.urdf", "--no-such-option"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--no-such-option"), std::string::npos) << r.err;
  EXPECT_EQ(run(runModelInfo, {"mmc model info", "m.urdf", "--pose", "sideways"}).code, 2);
}

TEST(Tools, HelpAndVersion) {
  for (const std::vector<std::string>& args : {std::vector<std::string>{"mmc"}, {"mmc", "help"}}) {
    const Result r = run(runMmc, args);
    EXPECT_EQ(r.code, 0);
    for (const Command& c : commands()) EXPECT_NE(r.out.find(std::string("  ") + c.name + " "), std::string::npos);
  }
  const Result help = run(runMmc, {"mmc", "help", "demo"});
  EXPECT_EQ(help.code, 0);
  EXPECT_NE(help.out.find("--markers"), std::string::npos) << help.out;
  const Result version = run(runMmc, {"mmc", "--version"});
  EXPECT_EQ(version.code, 0);
  EXPECT_EQ(version.out, std::string("mmc ") + kVersion + "\n");
}

TEST(Tools, DemoRunsOnTheFullBodyModel) {
  const Result r = run(runDemo, {"mmc demo", "--model", kModels + "rajagopal_neck.urdf", "--markers",
                                 kModels + "markers_movi87.toml", "--iterations", "50"});
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* marker : {"rhee", "lhee", "rkne", "lkne", "rhip", "lhip", "head", "rwri", "lwri"})
    EXPECT_NE(r.out.find(std::string("\n  ") + marker + " "), std::string::npos) << marker << "\n" << r.out;
  EXPECT_NE(r.out.find("Head above lowest heel: "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("us per evaluation"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace mmc::tools

// `mmc triangulate` end to end on the Pose2Sim demo's Static trial (BODY_25B OpenPose JSON, Calib_qualisys.toml):
// the DLT agrees with Pose2Sim's own .trc (Y-up: X_trc = Y_world, Y_trc = Z_world, Z_trc = X_world) to well under
// 0.5 mm (median), and bad input gives exit 1 naming the file.
namespace mmc::tools {
namespace {

const std::string kPose2SimSession =
    std::string(MMC_SOURCE_DIR) + "/../shared/data/pose2sim-demo/demo_dde50b4/Pose2Sim/Demo/S00_Demo_Session";

TEST(Tools, TriangulatePose2SimStaticMatchesPose2SimTrc) {
  const std::string trial = kPose2SimSession + "/S00_P00_Participant/S00_P00_T00_StaticTrial";
  const TemporaryFolder folder("mmc_test_tools_");
  const fs::path out = folder.file("static.trc");
  const Result r = run(runTriangulate, {"mmc triangulate", "--calibration",
                                        kPose2SimSession + "/S00_Calibration/Calib_qualisys.toml", "--keypoints",
                                        trial, "--keypoint-set", "BODY_25B", "--fps", "60", "--method", "dlt",
                                        "--out", out.string()});
  ASSERT_EQ(r.code, 0) << r.err;
  const MarkerTrajectories ours = io::readTrc(out);
  const MarkerTrajectories theirs = io::readTrc(trial + "/pose-3d/S00_P00_T00_StaticTrial_0-12.trc");
  ASSERT_EQ(ours.frames, 12);
  ASSERT_EQ(theirs.frames, 12);
  std::vector<double> differences_mm;
  for (int k = 0; k < theirs.numMarkers(); ++k) {
    const auto it = std::find(ours.marker_names.begin(), ours.marker_names.end(), theirs.marker_names[k]);
    ASSERT_NE(it, ours.marker_names.end()) << theirs.marker_names[k];
    const int m = static_cast<int>(it - ours.marker_names.begin());
    for (int f = 0; f < 12; ++f) {
      const Eigen::Vector3d t = theirs.point(f, k);
      const Eigen::Vector3d world(t.z(), t.x(), t.y());
      if (!ours.point(f, m).allFinite() || !world.allFinite()) continue;
      differences_mm.push_back(1000.0 * (ours.point(f, m) - world).norm());
    }
  }
  ASSERT_GT(differences_mm.size(), 200u);
  std::nth_element(differences_mm.begin(), differences_mm.begin() + differences_mm.size() / 2, differences_mm.end());
  EXPECT_LT(differences_mm[differences_mm.size() / 2], 0.5);
  fs::remove(out);  // the failed run below must not write it

  const Result missing = run(runTriangulate, {"mmc triangulate", "--calibration",
                                              kPose2SimSession + "/S00_Calibration/Calib_qualisys.toml",
                                              "--keypoints", "/no/such/folder", "--out", out.string()});
  EXPECT_EQ(missing.code, 1);
  EXPECT_NE(missing.err.find("/no/such/folder"), std::string::npos) << missing.err;
  EXPECT_FALSE(fs::exists(out));
}

/// `mmc synth` then `mmc eval`: a noise-free session's truth scores perfectly against itself; the noisy detections'
/// own triangulation scores with sensible figures; bad input is one error naming what is wrong.
TEST(Tools, EvalScoresASyntheticSessionsTruthPerfectlyAndItsTriangulationSensibly) {
  const TemporaryFolder folder("mmc_test_tools_");
  const fs::path& dir = folder.path();
  {
    std::ofstream config(dir / "clean.toml");
    config << "[observations]\nnoise = false\n[second_person]\nenabled = false\n";
  }
  const std::string clean = (dir / "clean").string(), noisy = (dir / "noisy").string();
  const Result synth_clean = run(runSynth, {"mmc synth", "--out", clean, "--config", (dir / "clean.toml").string(),
                                            "--duration", "2", "--keypoints", "movi87", "--quiet"});
  ASSERT_EQ(synth_clean.code, 0) << synth_clean.err;
  const fs::path json = dir / "self.json";
  const Result self = run(runEval, {"mmc eval", "--truth", clean, "--self", "--json", json.string()});
  ASSERT_EQ(self.code, 0) << self.err;
  EXPECT_NE(self.out.find("GC_5 1.0000"), std::string::npos) << self.out;
  const nlohmann::json j = nlohmann::json::parse(readFile(json));
  EXPECT_EQ(j["geometric_consistency"]["fraction"]["GC_5"].get<double>(), 1.0);
  EXPECT_GT(j["geometric_consistency"]["detections"].get<int>(), 10000);
  EXPECT_LT(j["marker_error"]["distance"]["max_abs_mm"].get<double>(), 1e-6);
  EXPECT_EQ(j["truth"]["joint_angles"]["rotational_rmse_deg"].get<double>(), 0.0);
  EXPECT_LT(j["truth"]["model_markers"]["distance"]["max_abs_mm"].get<double>(), 1e-6);
  EXPECT_EQ(j["truth"]["subject"]["scale_mean_abs_relative_error"].get<double>(), 0.0);
  EXPECT_EQ(j["joint_limits"]["v0"].get<double>(), 0.0);

  // Noisy detections (the default, correlated detector: 1-3 cm keypoint bias, AR(1) and Student-t pixel error,
  // occlusion, a second person, swaps, outliers), triangulated.
  ASSERT_EQ(run(runSynth, {"mmc synth", "--out", noisy, "--duration", "3", "--keypoints", "movi87", "--quiet"}).code, 0);
  const std::string trc = (dir / "noisy.trc").string();
  const Result triangulated = run(runTriangulate, {"mmc triangulate", "--calibration", noisy + "/calibration.toml",
                                                   "--keypoints", noisy + "/movi87/keypoints.npz", "--out", trc});
  ASSERT_EQ(triangulated.code, 0) << triangulated.err;
  const Result scored = run(runEval, {"mmc eval", "--truth", noisy, "--markers", trc, "--json", (dir / "noisy.json").string()});
  ASSERT_EQ(scored.code, 0) << scored.err;
  const nlohmann::json n = nlohmann::json::parse(readFile(dir / "noisy.json"));
  EXPECT_EQ(n["geometric_consistency"]["source"], "keypoints");
  // Measured on this session (seed 1, 3 s): GC_5 0.864, median distance 22.6 mm to the true markers (the
  // detector's bias), 6.85 mm to its aim points. Seeds 1-5 gave GC_5 0.77-0.88, medians 21.3-22.8 mm and
  // 6.84-7.27 mm (sd 0.6 and 0.2 mm): the bands hold any seed (a gait change acts like one) and fail a doubled
  // error or a doubled share of GC misses.
  const double gc5 = n["geometric_consistency"]["fraction"]["GC_5"].get<double>();
  EXPECT_GT(gc5, 0.75);
  EXPECT_LT(gc5, 0.93);
  const double median = n["truth"]["keypoints"]["distance"]["median_mm"].get<double>();
  EXPECT_GT(median, 19.0);
  EXPECT_LT(median, 26.0);
  const double aim_median = n["truth"]["aim_points"]["keypoints"]["distance"]["median_mm"].get<double>();
  EXPECT_GT(aim_median, 5.5);
  EXPECT_LT(aim_median, 8.5);
  EXPECT_TRUE(n.find("marker_error") == n.end());  // no motion: no model markers to compare the keypoints with

  // Bad input: one error naming the file or option, exit 1.
  const Result no_session = run(runEval, {"mmc eval", "--truth", (dir / "nowhere").string(), "--self"});
  EXPECT_EQ(no_session.code, 1);
  EXPECT_NE(no_session.err.find("session.toml"), std::string::npos) << no_session.err;
  const Result self_alone = run(runEval, {"mmc eval", "--self"});
  EXPECT_EQ(self_alone.code, 1);
  EXPECT_NE(self_alone.err.find("--truth"), std::string::npos) << self_alone.err;
  const Result nothing = run(runEval, {"mmc eval", "--truth", clean});
  EXPECT_EQ(nothing.code, 1);
  EXPECT_NE(nothing.err.find("nothing to evaluate"), std::string::npos) << nothing.err;
  const Result missing = run(runEval, {"mmc eval", "--truth", clean, "--markers", (dir / "none.trc").string()});
  EXPECT_EQ(missing.code, 1);
  EXPECT_NE(missing.err.find("none.trc"), std::string::npos) << missing.err;
  {
    std::ofstream bad(dir / "bad.mot");
    bad << "bad\nversion=1\ninDegrees=yes\nendheader\ntime\tknee_angle_r\n0\t1\n0.1\n";
  }
  const Result bad_motion = run(runEval, {"mmc eval", "--truth", clean, "--motion", (dir / "bad.mot").string(),
                                          "--json", (dir / "bad.json").string()});
  EXPECT_EQ(bad_motion.code, 1);
  EXPECT_NE(bad_motion.err.find("bad.mot"), std::string::npos) << bad_motion.err;
  EXPECT_FALSE(fs::exists(dir / "bad.json"));
  // A result of other frames than the truth: the error names the file.
  const Result short_markers = run(runEval, {"mmc eval", "--truth", clean, "--markers", trc});
  EXPECT_EQ(short_markers.code, 1);
  EXPECT_NE(short_markers.err.find("noisy.trc"), std::string::npos) << short_markers.err;
}

/// docs/bad-input.md, the tools' column: a bad input file is one line on stderr naming the file and what was
/// expected, exit code 1, and no output file.
TEST(Tools, BadInputFilesExitOneWithOneLineNamingTheFile) {
  const TemporaryFolder folder("mmc_test_tools_");
  const fs::path urdf = folder.write("broken.urdf", "<robot name=\"r\"><link name=\"a\"/><link name=\"a\"/></robot>");
  const Result model = run(runMmc, {"mmc", "model", "info", urdf.string()});
  EXPECT_EQ(model.code, 1);
  EXPECT_EQ(model.out, "");
  EXPECT_EQ(model.err.rfind("mmc model info: " + urdf.string() + ": ", 0), 0u) << model.err;
  EXPECT_NE(model.err.find("link 'a' is defined twice"), std::string::npos) << model.err;
  EXPECT_EQ(count(model.err, "\n"), 1) << "one line: " << model.err;

  // A calibration in millimetres, refused before anything is triangulated.
  std::string calibration = readFile(kPose2SimSession + "/S00_Calibration/Calib_qualisys.toml");
  const std::size_t at = calibration.find("translation = [");
  ASSERT_NE(at, std::string::npos);
  calibration.replace(at, calibration.find('\n', at) - at, "translation = [1500.0, -820.0, 3200.0]");
  const fs::path millimetres = folder.write("calib_mm.toml", calibration);
  const fs::path out = folder.file("static.trc");
  const Result triangulate =
      run(runTriangulate, {"mmc triangulate", "--calibration", millimetres.string(), "--keypoints",
                           kPose2SimSession + "/S00_P00_Participant/S00_P00_T00_StaticTrial", "--keypoint-set",
                           "BODY_25B", "--fps", "60", "--out", out.string()});
  EXPECT_EQ(triangulate.code, 1);
  EXPECT_EQ(triangulate.err.rfind("mmc triangulate: " + millimetres.string() + ": ", 0), 0u) << triangulate.err;
  EXPECT_NE(triangulate.err.find("millimetres"), std::string::npos) << triangulate.err;
  EXPECT_EQ(count(triangulate.err, "\n"), 1) << "one line: " << triangulate.err;
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
}  // namespace mmc::tools
