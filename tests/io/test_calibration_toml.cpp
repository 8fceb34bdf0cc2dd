// Calibration TOML: the Pose2Sim demo and caliscope files load exactly, round trips are bit-exact, bad files throw.
#include <gtest/gtest.h>

#include "../test_util.hpp"

#include <mmc/camera/camera.hpp>
#include <mmc/io/calibration_toml.hpp>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

namespace fs = std::filesystem;

namespace {

const std::string kData = std::string(MMC_SOURCE_DIR) + "/../shared/data/";
const std::string kPose2SimCalibration =
    kData + "pose2sim-demo/demo_dde50b4/Pose2Sim/Demo/S00_Demo_Session/S00_Calibration/Calib_qualisys.toml";
const std::string kCaliscopeSession = kData + "caliscope-charuco/tests/sessions/post_optimization/";
const std::string kCaliscopeCameraArray = kCaliscopeSession + "camera_array.toml";

using mmc::test::TemporaryFolder;

bool sameBits(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }

/// Every number of two cameras is bitwise equal (and the names, sizes and kinds match).
void expectBitwiseEqual(const mmc::Camera& a, const mmc::Camera& b) {
  EXPECT_EQ(a.name(), b.name());
  EXPECT_EQ(a.width(), b.width());
  EXPECT_EQ(a.height(), b.height());
  EXPECT_EQ(a.kind(), b.kind());
  EXPECT_TRUE(sameBits(a.intrinsics().fx, b.intrinsics().fx));
  EXPECT_TRUE(sameBits(a.intrinsics().fy, b.intrinsics().fy));
  EXPECT_TRUE(sameBits(a.intrinsics().cx, b.intrinsics().cx));
  EXPECT_TRUE(sameBits(a.intrinsics().cy, b.intrinsics().cy));
  ASSERT_EQ(a.distortion().size(), b.distortion().size());
  for (std::size_t i = 0; i < a.distortion().size(); ++i) {
    EXPECT_TRUE(sameBits(a.distortion()[i], b.distortion()[i])) << a.name() << " distortion " << i;
  }
  for (int i = 0; i < 3; ++i) {
    EXPECT_TRUE(sameBits(a.rodrigues()[i], b.rodrigues()[i])) << a.name() << " rodrigues " << i;
    EXPECT_TRUE(sameBits(a.translation()[i], b.translation()[i])) << a.name() << " translation " << i;
    for (int j = 0; j < 3; ++j) EXPECT_TRUE(sameBits(a.rotation()(i, j), b.rotation()(i, j))) << a.name();
  }
}

/// Runs `read` and expects an mmc::Error whose message contains each of `fragments`.
template <typename F>
std::string expectError(F&& read, const std::vector<std::string>& fragments) {
  try {
    read();
    ADD_FAILURE() << "expected mmc::Error containing '" << fragments.front() << "'";
  } catch (const mmc::Error& error) {
    for (const std::string& fragment : fragments) {
      EXPECT_NE(std::string(error.what()).find(fragment), std::string::npos)
          << "message: " << error.what() << "\nexpected to contain: " << fragment;
    }
    return error.what();
  }
  return "";
}

// --- real files ----------------------------------------------------------------------------------------------------

TEST(CalibrationToml, Pose2SimDemoLoadsExactly) {
  toml::table metadata;
  const mmc::CameraRig rig = mmc::io::readCalibrationToml(kPose2SimCalibration, {}, &metadata);
  ASSERT_EQ(rig.size(), 4u);
  EXPECT_EQ(rig.names(), (std::vector<std::string>{"cam_01", "cam_02", "cam_03", "cam_04"}));
  // [cam_01], copied by hand from the file.
  const mmc::Camera& cam1 = rig.camera("cam_01");
  EXPECT_EQ(cam1.kind(), mmc::CameraModelKind::BrownConrady);
  EXPECT_EQ(cam1.width(), 1088);
  EXPECT_EQ(cam1.height(), 1920);
  EXPECT_EQ(cam1.intrinsics().fx, 1681.244873046875);
  EXPECT_EQ(cam1.intrinsics().fy, 1681.075439453125);
  EXPECT_EQ(cam1.intrinsics().cx, 532.97369384375);
  EXPECT_EQ(cam1.intrinsics().cy, 948.137390140625);
  EXPECT_EQ(cam1.distortion(), (std::vector<double>{-0.000721609375, 0.002187234375, 9.5e-06, 1.078125e-05, 0.0}));
  EXPECT_EQ(cam1.rodrigues(), Eigen::Vector3d(1.6882754799999993, 1.0483220499999997, -0.41955852000000016));
  EXPECT_EQ(cam1.translation(), Eigen::Vector3d(0.3211048899999996, 0.9563320600000009, 2.8907130499999996));
  // [cam_04]
  const mmc::Camera& cam4 = rig.camera("cam_04");
  EXPECT_EQ(cam4.intrinsics().fx, 1675.234985359375);
  EXPECT_EQ(cam4.intrinsics().cy, 964.0302734375);
  EXPECT_EQ(cam4.distortion()[3], 3.109375e-06);
  EXPECT_EQ(cam4.rodrigues(), Eigen::Vector3d(1.4045571699999995, -1.3887412699999993, 0.42535743000000026));
  EXPECT_EQ(cam4.translation(), Eigen::Vector3d(0.5030217200000007, 0.04894934000000083, 4.406564460000002));
  // The rotation matrix is OpenCV's for the same Rodrigues vector.
  for (const mmc::Camera& camera : rig) {
    cv::Matx33d R_cv;
    cv::Rodrigues(cv::Vec3d(camera.rodrigues().x(), camera.rodrigues().y(), camera.rodrigues().z()), R_cv);
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) EXPECT_NEAR(camera.rotation()(i, j), R_cv(i, j), 1e-15) << camera.name();
    }
  }
  // [metadata] is preserved.
  EXPECT_EQ(metadata["adjusted"].value<bool>(), false);
  EXPECT_EQ(metadata["error"].value<double>(), 0.0);
}

TEST(CalibrationToml, ReadingAsK1RefusesNonZeroHigherCoefficients) {
  expectError([] { mmc::io::readCalibrationToml(kPose2SimCalibration, {/*brown_conrady_k1=*/true}); },
              {"Calib_qualisys.toml", "[cam_01] distortions", "brown_conrady_k1", "got k2 = 0.00218723437"});
}

TEST(CalibrationToml, CaliscopeCameraArrayLoadsExactly) {
  for (const mmc::CameraRig& rig :
       {mmc::io::readCaliscopeCameraArray(kCaliscopeCameraArray), mmc::io::readCalibrationToml(kCaliscopeCameraArray)}) {
    ASSERT_EQ(rig.size(), 4u);
    EXPECT_EQ(rig.names(), (std::vector<std::string>{"cam_0", "cam_1", "cam_2", "cam_3"}));
    const mmc::Camera& cam0 = rig.camera("cam_0");
    EXPECT_EQ(cam0.kind(), mmc::CameraModelKind::BrownConrady);
    EXPECT_EQ(cam0.width(), 1280);
    EXPECT_EQ(cam0.height(), 720);
    EXPECT_EQ(cam0.intrinsics().fx, 903.550124089999);
    EXPECT_EQ(cam0.intrinsics().fy, 907.8788668762852);
    EXPECT_EQ(cam0.intrinsics().cx, 618.3086297620227);
    EXPECT_EQ(cam0.intrinsics().cy, 394.213230569746);
    EXPECT_EQ(cam0.distortion(), (std::vector<double>{-0.3320992998866297, 0.04641968621160267, -0.004295771569519648,
                                                      0.004113240100199701, 0.0665682301495769}));
    Eigen::Matrix3d R0;
    R0 << -0.7070716153979968, 0.5639880775931625, -0.42657611165094056, 0.2085224389078015, -0.4101235314731174,
        -0.8878722213268985, -0.6756982486068828, -0.716739936981879, 0.17238253845677978;
    EXPECT_EQ(cam0.rotation(), R0);
    EXPECT_EQ(cam0.translation(), Eigen::Vector3d(0.17125994082321383, -0.03234536459937444, 1.208386461814154));
    const mmc::Camera& cam3 = rig.camera("cam_3");
    EXPECT_EQ(cam3.intrinsics().fx, 639.8834321530571);
    EXPECT_EQ(cam3.distortion()[4], 0.10610964089301607);
    EXPECT_EQ(cam3.rotation()(2, 1), -0.785356399085387);
    EXPECT_EQ(cam3.translation(), Eigen::Vector3d(0.04220586444080891, 0.18220136998970032, 1.3701267074205434));
  }
}

/// caliscope's own 3D ChArUco corners (xyz_CHARUCO.csv) reprojected through the loaded cameras land on its 2D
/// observations (xy_CHARUCO.csv): the rotation is camera_from_world and the model is OpenCV's.
TEST(CalibrationToml, CaliscopeCamerasReprojectCaliscopePointsOntoTheirObservations) {
  const mmc::CameraRig rig = mmc::io::readCaliscopeCameraArray(kCaliscopeCameraArray);
  auto rows = [](const std::string& file) {
    std::ifstream in(file);
    EXPECT_TRUE(in.is_open()) << file;
    std::string line;
    std::getline(in, line);  // header
    std::vector<std::vector<std::string>> result;
    while (std::getline(in, line)) {
      std::vector<std::string> fields;
      std::stringstream stream(line);
      std::string field;
      while (std::getline(stream, field, ',')) fields.push_back(field);
      result.push_back(fields);
    }
    return result;
  };
  // xyz: sync_index, object_id, keypoint_id, x, y, z; xy: sync_index, cam_id, object_id, keypoint_id, u, v, ...
  std::map<std::pair<int, int>, Eigen::Vector3d> points;
  for (const auto& r : rows(kCaliscopeSession + "calibration/extrinsic/CHARUCO/xyz_CHARUCO.csv")) {
    points[{std::stoi(r[0]), std::stoi(r[2])}] = {std::stod(r[3]), std::stod(r[4]), std::stod(r[5])};
  }
  const mmc::Camera& cam0 = rig.camera("cam_0");
  const mmc::Camera cam0_without_distortion(cam0.name(), cam0.width(), cam0.height(), cam0.kind(), cam0.intrinsics(),
                                            std::vector<double>(5, 0.0), cam0.rotation(), cam0.translation());
  std::vector<double> errors, cam0_errors, cam0_errors_without_distortion;
  for (const auto& r : rows(kCaliscopeSession + "calibration/extrinsic/CHARUCO/xy_CHARUCO.csv")) {
    const auto point = points.find({std::stoi(r[0]), std::stoi(r[3])});
    if (point == points.end()) continue;
    const Eigen::Vector2d observed(std::stod(r[4]), std::stod(r[5]));
    Eigen::Vector2d uv;
    ASSERT_TRUE(rig.camera("cam_" + r[1]).project(point->second, uv));
    errors.push_back((uv - observed).norm());
    if (r[1] == "0") {
      cam0_errors.push_back(errors.back());
      ASSERT_TRUE(cam0_without_distortion.project(point->second, uv));
      cam0_errors_without_distortion.push_back((uv - observed).norm());
    }
  }
  ASSERT_GT(errors.size(), 1000u);
  std::sort(errors.begin(), errors.end());
  const double median = errors[errors.size() / 2];
  std::sort(cam0_errors.begin(), cam0_errors.end());
  std::sort(cam0_errors_without_distortion.begin(), cam0_errors_without_distortion.end());
  const double cam0_median = cam0_errors[cam0_errors.size() / 2];
  const double cam0_median_without_distortion = cam0_errors_without_distortion[cam0_errors.size() / 2];
  std::printf("[ measured ] caliscope reprojection of its own 3D points: %zu observations, median %.3f px, "
              "90th percentile %.3f px; cam_0 (k1 = -0.33) median %.3f px, %.3f px without its distortion\n",
              errors.size(), median, errors[errors.size() * 9 / 10], cam0_median, cam0_median_without_distortion);
  EXPECT_LT(median, 1.5);  // caliscope's own points reproject at ~1.1 px median (0.9 to 1.5 px per camera)
  EXPECT_LT(cam0_median, 0.5 * cam0_median_without_distortion);  // the distortion model is applied, with its signs
}

// --- round trips ---------------------------------------------------------------------------------------------------

TEST(CalibrationToml, WriteReadRoundTripIsBitExact) {
  TemporaryFolder folder;
  toml::table metadata;
  const mmc::CameraRig original = mmc::io::readCalibrationToml(kPose2SimCalibration, {}, &metadata);
  const fs::path file = folder.path() / "Calib.toml";
  mmc::io::writeCalibrationToml(file, original, metadata);
  EXPECT_EQ(folder.entries(), std::vector<std::string>{"Calib.toml"});  // no temporary file left
  const std::string text = mmc::io::calibrationTomlString(original, metadata);
  for (const char* line : {"[cam_01]\nname = \"cam_01\"\nsize = [1088, 1920]\nmatrix = [[", "\nfisheye = false\n",
                           "[metadata]\n"}) {
    EXPECT_NE(text.find(line), std::string::npos) << line;
  }
  toml::table metadata_back;
  const mmc::CameraRig back = mmc::io::readCalibrationToml(file, {}, &metadata_back);
  ASSERT_EQ(back.size(), original.size());
  for (std::size_t i = 0; i < back.size(); ++i) expectBitwiseEqual(back[i], original[i]);
  EXPECT_EQ(metadata_back, metadata);
  // Writing the same rig again gives the same bytes.
  const fs::path again = folder.path() / "again.toml";
  mmc::io::writeCalibrationToml(again, back, metadata_back);
  EXPECT_EQ(mmc::test::readFile(file), mmc::test::readFile(again));
}

TEST(CalibrationToml, AddingCamerasOneAtATimeBuildsTheRigAndReplacesNamesakes) {
  TemporaryFolder folder;
  const mmc::CameraRig pose2sim = mmc::io::readCalibrationToml(kPose2SimCalibration);
  ASSERT_GE(pose2sim.size(), 3u);
  const fs::path file = folder.path() / "intrinsics.toml";
  // A missing file is created with the one camera; further cameras are appended in the order added.
  EXPECT_EQ(mmc::io::addCameraToCalibrationToml(file, pose2sim[0]).names(),
            std::vector<std::string>{pose2sim[0].name()});
  EXPECT_EQ(mmc::io::addCameraToCalibrationToml(file, pose2sim[1]).size(), 2u);
  const mmc::CameraRig three = mmc::io::addCameraToCalibrationToml(file, pose2sim[2]);
  const mmc::CameraRig read_three = mmc::io::readCalibrationToml(file);
  ASSERT_EQ(read_three.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) expectBitwiseEqual(read_three[i], pose2sim[i]);
  EXPECT_EQ(three.names(), read_three.names());
  // A namesake replaces the camera (the others keep their order, the new one comes last): here camera 0
  // recalibrated with another focal length.
  const mmc::Camera& c = pose2sim[0];
  const mmc::Camera recalibrated(c.name(), c.width(), c.height(), c.kind(),
                                 {c.intrinsics().fx + 10.0, c.intrinsics().fy, c.intrinsics().cx, c.intrinsics().cy},
                                 c.distortion(), c.rotation(), c.translation());
  mmc::io::addCameraToCalibrationToml(file, recalibrated);
  const mmc::CameraRig replaced = mmc::io::readCalibrationToml(file);
  EXPECT_EQ(replaced.names(), (std::vector<std::string>{pose2sim[1].name(), pose2sim[2].name(), c.name()}));
  EXPECT_EQ(replaced.camera(c.name()).intrinsics().fx, c.intrinsics().fx + 10.0);
  expectBitwiseEqual(replaced[0], pose2sim[1]);
  // An existing file that is not a calibration is an error naming it, and is left as it was.
  const fs::path other = folder.write("notes.toml", "title = 'not a calibration'\n");
  expectError([&] { mmc::io::addCameraToCalibrationToml(other, c); }, {other.string()});
  EXPECT_EQ(mmc::test::readFile(other), "title = 'not a calibration'\n");
}

TEST(CalibrationToml, RoundTripOfRandomCamerasOfEveryModelKeepsOrderAndBits) {
  std::mt19937 rng(21);
  // Full-precision random doubles: every bit of the mantissa matters.
  auto uniform = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); };
  auto camera = [&](const std::string& name, mmc::CameraModelKind kind) {
    std::vector<double> distortion(mmc::cameraModelNumDistortion(kind));
    for (double& d : distortion) d = uniform(-0.3, 0.3);
    return mmc::Camera::fromRodrigues(name, 1920, 1080, kind,
                                      {uniform(500, 2000), uniform(500, 2000), uniform(800, 1100), uniform(400, 600)},
                                      distortion, {uniform(-3, 3), uniform(-3, 3), uniform(-3, 3)},
                                      {uniform(-5, 5), uniform(-5, 5), uniform(1e-7, 1e-6)});
  };
  TemporaryFolder folder;
  {
    // Names out of alphabetical order: the file keeps the rig's order.
    const mmc::CameraRig rig({camera("zeta", mmc::CameraModelKind::BrownConrady),
                              camera("alpha", mmc::CameraModelKind::Fisheye),
                              camera("cam 3.left \"q\" \\ é", mmc::CameraModelKind::BrownConrady)});
    const fs::path file = folder.path() / "rig.toml";
    mmc::io::writeCalibrationToml(file, rig);
    const mmc::CameraRig back = mmc::io::readCalibrationToml(file);
    ASSERT_EQ(back.names(), rig.names());
    for (std::size_t i = 0; i < rig.size(); ++i) expectBitwiseEqual(back[i], rig[i]);
  }
  {
    // k1-only cameras are written as [k1, 0, 0, 0, 0] and read back as k1-only when asked.
    const mmc::CameraRig rig({camera("a", mmc::CameraModelKind::BrownConradyK1),
                              camera("b", mmc::CameraModelKind::Fisheye)});
    const fs::path file = folder.path() / "k1.toml";
    mmc::io::writeCalibrationToml(file, rig);
    const mmc::CameraRig as_k1 = mmc::io::readCalibrationToml(file, {/*brown_conrady_k1=*/true});
    for (std::size_t i = 0; i < rig.size(); ++i) expectBitwiseEqual(as_k1[i], rig[i]);
    const mmc::CameraRig as_full = mmc::io::readCalibrationToml(file);
    EXPECT_EQ(as_full[0].kind(), mmc::CameraModelKind::BrownConrady);
    EXPECT_EQ(as_full[0].distortion(), (std::vector<double>{rig[0].distortion()[0], 0.0, 0.0, 0.0, 0.0}));
  }
}

TEST(CalibrationToml, CaliscopeToAniposeKeepsEverythingButTheRotationMatrixBits) {
  TemporaryFolder folder;
  const mmc::CameraRig caliscope = mmc::io::readCaliscopeCameraArray(kCaliscopeCameraArray);
  const fs::path file = folder.path() / "calibration.toml";
  mmc::io::writeCalibrationToml(file, caliscope);
  const mmc::CameraRig back = mmc::io::readCalibrationToml(file);
  ASSERT_EQ(back.size(), caliscope.size());
  for (std::size_t i = 0; i < back.size(); ++i) {
    EXPECT_TRUE(sameBits(back[i].intrinsics().fx, caliscope[i].intrinsics().fx));
    EXPECT_EQ(back[i].distortion(), caliscope[i].distortion());
    EXPECT_EQ(back[i].translation(), caliscope[i].translation());
    EXPECT_EQ(back[i].rodrigues(), caliscope[i].rodrigues());  // written exactly; the matrix is recomputed from it
    EXPECT_LT((back[i].rotation() - caliscope[i].rotation()).cwiseAbs().maxCoeff(), 1e-15);
  }
}

TEST(CalibrationToml, WritingIntoAMissingFolderFailsCleanly) {
  TemporaryFolder folder;
  const mmc::CameraRig rig = mmc::io::readCalibrationToml(kPose2SimCalibration);
  const fs::path file = folder.path() / "no_such_folder" / "Calib.toml";
  expectError([&] { mmc::io::writeCalibrationToml(file, rig); }, {file.string(), "cannot write"});
  EXPECT_FALSE(fs::exists(file));
  EXPECT_TRUE(folder.entries().empty());
}

// --- malformed files -----------------------------------------------------------------------------------------------

const char* const kGoodCamera = R"([cam_01]
name = "cam_01"
size = [ 1088.0, 1920.0]
matrix = [ [ 1681.2, 0.0, 532.9], [ 0.0, 1681.0, 948.1], [ 0.0, 0.0, 1.0]]
distortions = [ -0.0007, 0.0021, 9.5e-06, 1.07e-05]
rotation = [ 1.68, 1.04, -0.41]
translation = [ 0.32, 0.95, 2.89]
fisheye = false
)";

/// Two cameras: the good one as [cam_01], then a copy as [cam_02] with the line of `key` replaced (removed if
/// `replacement` is empty), and the line of `key2` by `replacement2` if given.
std::string withLine(const std::string& key, const std::string& replacement, const std::string& key2 = "",
                     const std::string& replacement2 = "") {
  std::string second = kGoodCamera;
  second.replace(second.find("[cam_01]"), 8, "[cam_02]");
  second.replace(second.find("\"cam_01\""), 8, "\"cam_02\"");
  auto replace = [&](const std::string& k, const std::string& line) {
    const std::size_t begin = second.find("\n" + k + " = ") + 1;
    const std::size_t end = second.find('\n', begin);
    second.replace(begin, end - begin + 1, line.empty() ? "" : line + "\n");
  };
  replace(key, replacement);
  if (!key2.empty()) replace(key2, replacement2);
  return std::string(kGoodCamera) + "\n" + second;
}

TEST(CalibrationToml, TheGoodTestFileLoads) {
  TemporaryFolder folder;
  const fs::path file = folder.write("Calib.toml", withLine("fisheye", "fisheye = false"));
  EXPECT_EQ(mmc::io::readCalibrationToml(file).size(), 2u);
}

TEST(CalibrationToml, MalformedFilesNameTheFileTableKeyAndWhatWasExpected) {
  TemporaryFolder folder;
  struct Case {
    std::string key, replacement;
    std::vector<std::string> fragments;
  };
  const std::vector<Case> cases = {
      {"matrix", "", {"[cam_02] matrix", "missing key", "3x3"}},
      {"matrix", "matrix = [ [ 1681.2, 0.0, 532.9], [ 0.0, 1681.0, 948.1]]",
       {"[cam_02] matrix: expected 3x3 numbers, got 2 rows (line 13)"}},
      {"matrix", "matrix = [ [ 1681.2, 0.0], [ 0.0, 1681.0], [ 0.0, 0.0]]",
       {"[cam_02] matrix: expected 3x3 numbers, row 0 has 2 values"}},
      {"matrix", "matrix = [ [ 1681.2, 0.0, nan], [ 0.0, 1681.0, 948.1], [ 0.0, 0.0, 1.0]]",
       {"[cam_02] matrix[0][2]: expected a finite number, got nan"}},
      {"matrix", "matrix = [ [ 1681.2, 0.0, 532.9], [ 0.0, \"abc\", 948.1], [ 0.0, 0.0, 1.0]]",
       {"[cam_02] matrix[1][1]: expected a number, got a string"}},
      {"matrix", "matrix = [ [ 1681.2, 0.5, 532.9], [ 0.0, 1681.0, 948.1], [ 0.0, 0.0, 1.0]]",
       {"[cam_02]", "skew is not supported"}},
      {"matrix", "matrix = [ [ -1681.2, 0.0, 532.9], [ 0.0, 1681.0, 948.1], [ 0.0, 0.0, 1.0]]",
       {"[cam_02]", "camera 'cam_02'", "positive focal lengths"}},
      {"distortions", "distortions = [ -0.0007, 0.0021, 9.5e-06]",
       {"[cam_02] distortions: expected 4 or 5 numbers (k1, k2, p1, p2[, k3]), got 3 values"}},
      {"distortions", "distortions = [ -0.0007, 0.0021, 9.5e-06, inf]", {"[cam_02] distortions[3]", "finite"}},
      {"fisheye", "fisheye = \"no\"", {"[cam_02] fisheye: expected true or false, got a string"}},
      {"rotation", "rotation = [ 1.68, 1.04]", {"[cam_02] rotation", "got 2 values"}},
      {"rotation", "rotation = [ [ 1.0, 0.0, 0.0], [ 0.0, 1.0, 0.0], [ 0.0, 0.5, 1.0]]",
       {"[cam_02]", "camera 'cam_02'", "orthonormal"}},
      {"rotation", "", {"[cam_02] rotation", "missing key"}},
      {"translation", "translation = 0.32", {"[cam_02] translation: expected 3 numbers, got a float"}},
      {"size", "size = [ 1088.5, 1920.0]", {"[cam_02] size", "positive whole numbers"}},
      {"size", "size = [ 1088, 0]", {"[cam_02] size", "positive whole numbers"}},
      {"name", "name = 3", {"[cam_02] name: expected a string, got an integer"}},
      {"name", "name = \"cam_01\"", {"[cam_02] name: camera 'cam_01' is already in the rig"}},
  };
  for (const Case& c : cases) {
    const fs::path file = folder.write("Calib.toml", withLine(c.key, c.replacement));
    std::vector<std::string> fragments = c.fragments;
    fragments.push_back(file.string() + ": ");
    const std::string message = expectError([&] { mmc::io::readCalibrationToml(file); }, fragments);
    std::printf("[  message ] %s\n", message.c_str());
  }
  const fs::path fisheye = folder.write(
      "Fisheye.toml", withLine("fisheye", "fisheye = true", "distortions",
                               "distortions = [ -0.0007, 0.0021, 9.5e-06, 1.07e-05, 0.1]"));
  expectError([&] { mmc::io::readCalibrationToml(fisheye); },
              {fisheye.string() + ": [cam_02] distortions: expected 4 numbers (fisheye k1, k2, k3, k4), got 5 values"});
  const fs::path fisheye_ok = folder.write("FisheyeOk.toml", withLine("fisheye", "fisheye = true"));
  EXPECT_EQ(mmc::io::readCalibrationToml(fisheye_ok).camera("cam_02").kind(), mmc::CameraModelKind::Fisheye);
}

TEST(CalibrationToml, MissingFilesAndBadTomlNameTheFile) {
  TemporaryFolder folder;
  const fs::path missing = folder.path() / "Missing.toml";
  expectError([&] { mmc::io::readCalibrationToml(missing); }, {missing.string(), "no such file"});
  expectError([&] { mmc::io::readCaliscopeCameraArray(missing); }, {missing.string(), "no such file"});
  expectError([&] { mmc::io::readCalibrationToml(folder.path()); }, {folder.path().string(), "not a regular file"});
  const fs::path syntax = folder.write("Syntax.toml", "[cam_01]\nname = \"cam_01\nsize = [1, 2]\n");
  expectError([&] { mmc::io::readCalibrationToml(syntax); }, {syntax.string(), "invalid TOML at line 2"});
  const fs::path empty = folder.write("Empty.toml", "[metadata]\nadjusted = false\n");
  expectError([&] { mmc::io::readCalibrationToml(empty); }, {empty.string(), "no camera tables"});
  const fs::path stray = folder.write("Stray.toml", std::string("version = 3\n") + kGoodCamera);
  expectError([&] { mmc::io::readCalibrationToml(stray); }, {stray.string(), "version: expected a camera table"});
}

TEST(CalibrationToml, MalformedCaliscopeFilesNameTheTable) {
  TemporaryFolder folder;
  const std::string good = R"([cameras.0]
cam_id = 0
size = [1280, 720]
matrix = [[903.5, 0.0, 618.3], [0.0, 907.8, 394.2], [0.0, 0.0, 1.0]]
distortions = [-0.33, 0.046, -0.0042, 0.0041, 0.066]
translation = [0.17, -0.03, 1.2]
rotation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
)";
  EXPECT_EQ(mmc::io::readCaliscopeCameraArray(folder.write("ok.toml", good)).names(),
            std::vector<std::string>{"cam_0"});
  std::string no_translation = good;
  no_translation.erase(no_translation.find("translation"), no_translation.find("rotation") -
                                                               no_translation.find("translation"));
  const fs::path file = folder.write("camera_array.toml", no_translation);
  expectError([&] { mmc::io::readCaliscopeCameraArray(file); },
              {file.string(), "[cameras.0] translation: missing key (expected 3 numbers)"});
  const fs::path not_caliscope = folder.write("anipose.toml", kGoodCamera);
  expectError([&] { mmc::io::readCaliscopeCameraArray(not_caliscope); },
              {not_caliscope.string(), "no [cameras] table"});
}

}  // namespace
