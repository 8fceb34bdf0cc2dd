// `mmc convert` in-process: walking2.c3d to a .trc and a forces .mot compared with OpenSim's std files, the
// summary it prints, and what it does with inputs it cannot convert; an OpenSim model to URDF + sidecar + markers.
#include <gtest/gtest.h>

#include "tool_util.hpp"

#include <mmc/io/load_model.hpp>
#include <mmc/io/mot.hpp>
#include <mmc/io/trc.hpp>

#include "../test_util.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>

namespace mmc::tools {
namespace {

namespace fs = std::filesystem;
using tool_test::run;

const std::string kOpenSim = std::string(MMC_SOURCE_DIR) + "/../shared/data/c3d-walking/OpenSim/";
const std::string kWalking2 = kOpenSim + "Tests/shared/walking2.c3d";

TEST(ConvertTool, C3dToTrcAndForcesComparableWithOpenSim) {
  mmc::test::TemporaryFolder tmp("mmc_convert_tool_");
  const std::string trc = (tmp.path() / "walking2.trc").string(), forces = (tmp.path() / "walking2_grfs.mot").string();
  const auto r = run(runConvert, {"mmc convert", kWalking2, "--out", trc, "--forces", forces});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("44 markers, 1249 frames at 250 Hz"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("27567 of 54956 marker samples invalid (50.2 %)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("12 analog channels at 2000 Hz; 2 force platforms: 1 type 2, 2 type 2"), std::string::npos)
      << r.out;

  // The .trc: mm, the lab frame, every frame; OpenSim's std file holds every 10th.
  std::vector<double> times, std_times;
  const MarkerTrajectories ours = io::readTrc(trc, {}, &times);
  const MarkerTrajectories theirs = io::readTrc(kOpenSim + "Common/Test/std_walking2_markers.trc", {}, &std_times);
  ASSERT_EQ(ours.frames, 1249);
  ASSERT_EQ(ours.marker_names, theirs.marker_names);
  EXPECT_EQ(ours.fps, 250.0);
  double worst = 0.0;
  int compared = 0;
  for (int r = 0; r < theirs.frames; ++r) {
    const int f = static_cast<int>(std::lround(std_times[r] * 250.0));
    EXPECT_NEAR(times[f], std_times[r], 1e-12);
    for (int m = 0; m < theirs.numMarkers(); ++m) {
      ASSERT_EQ(ours.point(f, m).allFinite(), theirs.point(r, m).allFinite()) << f << " " << m;
      if (!ours.point(f, m).allFinite()) continue;
      worst = std::max(worst, (ours.point(f, m) - theirs.point(r, m)).cwiseAbs().maxCoeff());
      ++compared;
    }
  }
  EXPECT_GT(compared, 2000);
  EXPECT_LE(worst, 0.05e-3 + 1e-12);  // m: the std file's 5 significant digits

  // The forces: OpenSim's columns, N, mm and N mm, at the plate centres.
  const io::MotFile mot = io::readMot(forces);
  const io::MotFile expected = io::readMot(kOpenSim + "Common/Test/std_walking2_grfs.sto");
  ASSERT_EQ(mot.labels, expected.labels);
  ASSERT_EQ(mot.motion.frames, 9992);
  double worst_force = 0.0;
  for (int r = 0; r < expected.motion.frames; ++r) {
    const int s = static_cast<int>(std::lround(expected.time[r] * 2000.0));
    for (int c = 0; c < expected.motion.numCoordinates(); ++c)
      worst_force = std::max(worst_force, std::abs(mot.motion.at(s, c) - expected.motion.at(r, c)));
  }
  EXPECT_LT(worst_force, 1e-6);

  // At the centres of pressure, in metres: the CoP file's points / 1000.
  const auto cop = run(runConvert, {"mmc convert", kWalking2, "--out", trc, "--forces", forces, "--force-point", "cop",
                                    "--units", "m"});
  ASSERT_EQ(cop.code, 0) << cop.err;
  const io::MotFile cop_mot = io::readMot(forces);
  const io::MotFile cop_expected = io::readMot(kOpenSim + "Common/Test/std_cop_walking2_grfs.sto");
  double worst_cop = 0.0;
  for (int r = 0; r < cop_expected.motion.frames; ++r) {
    const int s = static_cast<int>(std::lround(cop_expected.time[r] * 2000.0));
    for (int k = 0; k < 2; ++k)
      for (int i = 0; i < 3; ++i)
        worst_cop = std::max(worst_cop, std::abs(cop_mot.motion.at(s, 9 * k + 3 + i) -
                                                 cop_expected.motion.at(r, 9 * k + 3 + i) / 1000.0));
  }
  EXPECT_LT(worst_cop, 1e-9);
  EXPECT_EQ(io::readTrc(trc).frames, 1249);
}

TEST(ConvertTool, UnknownInputKindsAndBadFiles) {
  mmc::test::TemporaryFolder tmp("mmc_convert_tool_");
  const std::string out = (tmp.path() / "out.trc").string();
  // An extension it does not know: usage error, the kinds it knows.
  const auto unknown = run(runConvert, {"mmc convert", "model.xyz", "--out", out});
  EXPECT_EQ(unknown.code, 2);
  EXPECT_NE(unknown.err.find("cannot convert a file of kind '.xyz' (expected .c3d, .osim)"), std::string::npos)
      << unknown.err;
  // No input: the usage, on stderr; --help: on stdout.
  EXPECT_EQ(run(runConvert, {"mmc convert"}).code, 2);
  const auto help = run(runConvert, {"mmc convert", "--help"});
  EXPECT_EQ(help.code, 0);
  EXPECT_NE(help.out.find(".c3d"), std::string::npos) << help.out;
  // Upper-case extensions are the same kind; a missing file is one line naming it, exit 1, no output.
  const std::string missing = (tmp.path() / "NONE.C3D").string();
  const auto r = run(runConvert, {"mmc convert", missing, "--out", out});
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err, "mmc convert: " + missing + ": cannot open the file\n");
  // A truncated C3D file: exit 1, one line, no .trc written.
  const std::string bytes = mmc::test::readFile(kWalking2);
  const std::string truncated = tmp.write("truncated.c3d", bytes.substr(0, 100000)).string();
  const auto t = run(runConvert, {"mmc convert", truncated, "--out", out, "--forces", (tmp.path() / "f.mot").string()});
  EXPECT_EQ(t.code, 1);
  EXPECT_EQ(std::count(t.err.begin(), t.err.end(), '\n'), 1) << t.err;
  EXPECT_NE(t.err.find(truncated + ": byte 6656: 1249 frames"), std::string::npos) << t.err;
  EXPECT_FALSE(fs::exists(out));
  // The command is in the table.
  const auto table = run(runMmc, {"mmc", "help"});
  EXPECT_NE(table.out.find("convert"), std::string::npos) << table.out;
}

TEST(ConvertTool, OsimToUrdfSidecarAndMarkers) {
  mmc::test::TemporaryFolder tmp("mmc_convert_tool_");
  const std::string osim = std::string(MMC_SOURCE_DIR) + "/../shared/data/opensim-models/Models/Rajagopal/Rajagopal2016.osim";
  const std::string folder = (tmp.path() / "model").string();  // created by the tool
  const auto r = run(runConvert, {"mmc convert", osim, "--out", folder});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << r.err;
  const std::string urdf = folder + "/Rajagopal2016.urdf", sidecar = folder + "/Rajagopal2016.toml",
                    markers = folder + "/markers_Rajagopal2016.toml";
  EXPECT_NE(r.out.find("Wrote " + urdf + " (52 links, 51 joints, 14 mimic)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Wrote " + sidecar), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Wrote " + markers + " (66 markers)"), std::string::npos) << r.out;
  // What the URDF + sidecar cannot hold: moved origins, scaling, couplers, clamped, ignored components.
  for (const char* words : {"Link origin at the joint centre", "tibia_r 8.95 mm", "Scaling:",
                            "2 CoordinateCouplerConstraints eliminated", "clamped", "Millard2012EquilibriumMuscle",
                            "0.85-1.15"})
    EXPECT_NE(r.out.find(words), std::string::npos) << words << "\n" << r.out;
  const kinematics::Model<double> model = io::loadModel(urdf, markers);
  EXPECT_EQ(model.numCoordinates(), 37);
  EXPECT_EQ(model.numMarkers(), 66);
  // --name chooses the files' names.
  const auto named = run(runConvert, {"mmc convert", osim, "--out", folder, "--name", "raj"});
  ASSERT_EQ(named.code, 0) << named.err;
  EXPECT_TRUE(fs::exists(folder + "/raj.urdf") && fs::exists(folder + "/raj.toml") &&
              fs::exists(folder + "/markers_raj.toml"));
}

TEST(ConvertTool, BrokenOsimIsOneLineNamingTheFile) {
  mmc::test::TemporaryFolder tmp("mmc_convert_tool_");
  const std::string folder = (tmp.path() / "out").string();
  const std::string broken = tmp.write("broken.osim", "<?xml version=\"1.0\"?>\n<OpenSimDocument Version=\"40000\">"
                                                      "<Model name=\"m\"><BodySet><objects>\n").string();
  const auto r = run(runConvert, {"mmc convert", broken, "--out", folder});
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_EQ(r.err.rfind("mmc convert: " + broken + ": malformed XML", 0), 0u) << r.err;
  EXPECT_FALSE(fs::exists(folder));
  // A model with an unsupported joint: the file and its line.
  const std::string joint = tmp.write("joint.osim", R"(<?xml version="1.0"?>
<OpenSimDocument Version="40000"><Model name="m"><Ground name="ground"/>
<BodySet><objects><Body name="b"><mass>1</mass></Body></objects></BodySet>
<JointSet><objects><EllipsoidJoint name="j"><socket_parent_frame>/ground</socket_parent_frame>
<socket_child_frame>/bodyset/b</socket_child_frame></EllipsoidJoint></objects></JointSet></Model></OpenSimDocument>
)").string();
  const auto j = run(runConvert, {"mmc convert", joint, "--out", folder});
  EXPECT_EQ(j.code, 1);
  EXPECT_EQ(std::count(j.err.begin(), j.err.end(), '\n'), 1) << j.err;
  EXPECT_EQ(j.err.rfind("mmc convert: " + joint + ": line 4", 0), 0u) << j.err;
  EXPECT_NE(j.err.find("EllipsoidJoint"), std::string::npos) << j.err;
  EXPECT_FALSE(fs::exists(folder));
  // A missing input.
  const auto missing = run(runConvert, {"mmc convert", (tmp.path() / "none.osim").string(), "--out", folder});
  EXPECT_EQ(missing.code, 1);
  EXPECT_EQ(missing.err, "mmc convert: " + (tmp.path() / "none.osim").string() + ": no such file\n");
}

}  // namespace
}  // namespace mmc::tools
