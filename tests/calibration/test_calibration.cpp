// Calibration: chessboard intrinsics on OpenCV's sample images, ChArUco detection on a rendered and warped board,
// extrinsic bundle adjustment on caliscope's ChArUco observations and on a synthetic rig, and bad input.
#include <mmc/calibration/board.hpp>
#include <mmc/calibration/extrinsics.hpp>
#include <mmc/costs/reprojection.hpp>
#include <mmc/io/calibration_toml.hpp>
#include <mmc/opencv/board_views.hpp>
#include <mmc/opencv/boards.hpp>

#include <gtest/gtest.h>

#include "../test_util.hpp"

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#if __has_include("commands.hpp")  // the tool's subcommands (mmc_tool_commands), when the tools are built
#include "commands.hpp"
#define MMC_TEST_TOOL_COMMANDS 1
#endif

namespace {

using mmc::Camera;
using mmc::CameraRig;
using mmc::calibration::BoardDetection;
using mmc::calibration::BoardView;

const std::string kData = std::string(MMC_SOURCE_DIR) + "/../shared/data/";
const std::string kCaliscope = kData + "caliscope-charuco/tests/sessions/post_optimization/";
constexpr double kDegrees = 180.0 / 3.14159265358979323846;

double angleBetween(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle() * kDegrees;
}

// --- the reprojection functors --------------------------------------------------------------------------------------

TEST(CalibrationReprojection, BoardFunctorMatchesCameraProjection) {
  const Camera camera("c", 1280, 720, mmc::CameraModelKind::BrownConrady, {900.0, 905.0, 640.0, 360.0},
                      {-0.2, 0.05, 0.001, -0.002, 0.01}, mmc::rotationFromRodrigues(Eigen::Vector3d(0.1, -0.2, 0.05)),
                      Eigen::Vector3d(0.1, 0.2, 1.5));
  Eigen::Isometry3d world_from_board = Eigen::Isometry3d::Identity();
  world_from_board.linear() = mmc::rotationFromRodrigues(Eigen::Vector3d(0.3, 0.1, -0.2));
  world_from_board.translation() = Eigen::Vector3d(-0.1, 0.05, 0.2);
  const Eigen::Vector3d point_in_board(0.054, 0.108, 0.0);
  Eigen::Vector2d uv;
  ASSERT_TRUE(camera.project(Eigen::Vector3d(world_from_board * point_in_board), uv));
  const auto camera_block = mmc::costs::poseBlockFromIsometry(camera.cameraFromWorld());
  const auto board_block = mmc::costs::poseBlockFromIsometry(world_from_board);
  const std::vector<double> intrinsics = camera.parameters();
  const Eigen::Vector2d observed = uv + Eigen::Vector2d(0.5, -0.25);
  const mmc::costs::BoardReprojectionError<mmc::BrownConrady> functor(observed, point_in_board, 2.0);
  double residuals[2];
  ASSERT_TRUE(functor(camera_block.data(), intrinsics.data(), board_block.data(), residuals));
  EXPECT_NEAR(residuals[0], -1.0, 1e-9);
  EXPECT_NEAR(residuals[1], 0.5, 1e-9);
  EXPECT_THROW(mmc::costs::BoardReprojectionError<mmc::BrownConrady>(Eigen::Vector2d(NAN, 0.0), point_in_board),
               mmc::Error);
}

// --- (a) OpenCV's chessboard sample: intrinsics
// -----------------------------------------------------------------------

/// The 13 chessboard detections of left01..14.jpg (no 10), with cornerSubPix's half window `half_window` (0: auto).
std::vector<BoardDetection> detectOpenCvSample(int half_window) {
  const mmc::opencv::BoardSpec spec = mmc::opencv::BoardSpec::chessboard(9, 6, 0.025);
  std::vector<BoardDetection> views;
  for (int i = 1; i <= 14; ++i) {
    if (i == 10) continue;
    char name[32];
    std::snprintf(name, sizeof(name), "left%02d.jpg", i);
    const cv::Mat image = cv::imread(kData + "opencv-chessboard/opencv-doc_4.6.0+dfsg-12/examples/data/" + name);
    EXPECT_FALSE(image.empty()) << name;
    EXPECT_EQ(image.cols, 640);
    EXPECT_EQ(image.rows, 480);
    const auto detection = mmc::opencv::detectChessboard(image, spec, half_window);
    EXPECT_TRUE(detection) << name;
    if (!detection) continue;
    EXPECT_EQ(detection->size(), 54u);
    views.push_back(*detection);
  }
  return views;
}

TEST(CalibrationChessboard, OpenCvSampleIntrinsics) {
  const std::vector<BoardDetection> views = detectOpenCvSample(0);
  ASSERT_EQ(views.size(), 13u);
  const int width = 640, height = 480;
  mmc::opencv::IntrinsicsOptions options;
  options.camera_name = "left";
  options.fix_aspect_ratio = true;
  const mmc::opencv::IntrinsicsResult result = mmc::opencv::calibrateIntrinsics(views, width, height, options);
  const mmc::CameraIntrinsics& k = result.camera.intrinsics();
  std::printf("  chessboard: fx %.3f fy %.3f cx %.3f cy %.3f, RMS %.4f px (OpenCV %.4f), views %zu\n", k.fx, k.fy, k.cx,
              k.cy, result.rms_px, result.opencv_rms_px, result.view_rms_px.size());
  EXPECT_NEAR(k.fx, 535.9157, 0.005 * 535.9157);
  EXPECT_DOUBLE_EQ(k.fx, k.fy);
  EXPECT_LE(result.rms_px, 0.45);
  EXPECT_NEAR(result.rms_px, result.opencv_rms_px, 1e-4);  // mmc's camera model reproduces OpenCV's error
  EXPECT_EQ(result.view_rms_px.size(), 13u);
  EXPECT_EQ(result.camera.kind(), mmc::CameraModelKind::BrownConrady);

  for (double rms : result.view_rms_px) EXPECT_LE(rms, 0.3);

  // With the fixed 11 px half window of OpenCV's calibration sample, its reference comes back (fx 535.92, RMS 0.393;
  // its left02 corners are spoilt by the window: per-view 1.2 px).
  const mmc::opencv::IntrinsicsResult sample =
      mmc::opencv::calibrateIntrinsics(detectOpenCvSample(11), width, height, options);
  std::printf("  chessboard, OpenCV sample window: fx %.3f, RMS %.4f px, left02 %.3f px\n",
              sample.camera.intrinsics().fx, sample.rms_px, sample.view_rms_px[1]);
  EXPECT_NEAR(sample.camera.intrinsics().fx, 535.9157, 0.001 * 535.9157);
  EXPECT_NEAR(sample.rms_px, 0.3926, 0.03);

  // The fisheye model through cv::fisheye::calibrate, measured with mmc's Fisheye policy.
  mmc::opencv::IntrinsicsOptions fisheye_options;
  fisheye_options.fisheye = true;
  const mmc::opencv::IntrinsicsResult fisheye = mmc::opencv::calibrateIntrinsics(views, width, height, fisheye_options);
  std::printf("  chessboard, fisheye: fx %.3f, RMS %.4f px (OpenCV %.4f)\n", fisheye.camera.intrinsics().fx,
              fisheye.rms_px, fisheye.opencv_rms_px);
  EXPECT_EQ(fisheye.camera.kind(), mmc::CameraModelKind::Fisheye);
  EXPECT_LE(fisheye.rms_px, 0.45);
  EXPECT_NEAR(fisheye.rms_px, fisheye.opencv_rms_px, 1e-4);
  fisheye_options.fix_aspect_ratio = true;
  EXPECT_THROW(mmc::opencv::calibrateIntrinsics(views, width, height, fisheye_options), mmc::Error);

  options.k1_only = true;
  const mmc::opencv::IntrinsicsResult k1 = mmc::opencv::calibrateIntrinsics(views, width, height, options);
  EXPECT_EQ(k1.camera.kind(), mmc::CameraModelKind::BrownConradyK1);
  EXPECT_NEAR(k1.rms_px, k1.opencv_rms_px, 1e-4);
  EXPECT_GE(k1.rms_px, result.rms_px - 1e-9);
}

// --- (c) ChArUco detection on a rendered board warped by a known homography -----------------------------------------

TEST(CalibrationCharuco, DetectionOnWarpedRenderedBoard) {
  const mmc::opencv::BoardSpec spec = mmc::opencv::BoardSpec::charuco(5, 7, 0.04, 0.03, "DICT_4X4_50");
  const cv::Ptr<cv::aruco::CharucoBoard> board = mmc::opencv::makeCharucoBoard(spec);
  const int square_px = 100, margin_px = 50;
  cv::Mat rendered;
  board->draw(cv::Size(5 * square_px + 2 * margin_px, 7 * square_px + 2 * margin_px), rendered, margin_px, 1);
  // CharucoBoard::draw fills whole pixels: square (i, j) covers columns margin + i S .. margin + (i + 1) S - 1, so the
  // board point (x, y) lies at pixel centre coordinates margin + x / square * S - 0.5 (y likewise, rows downward).
  const cv::Matx33d H(0.9, 0.15, 120.0, -0.1, 0.8, 60.0, 0.0002, 0.0003, 1.0);
  cv::Mat warped;
  cv::warpPerspective(rendered, warped, cv::Mat(H), cv::Size(1000, 900), cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                      cv::Scalar(255));
  const auto detection = mmc::opencv::detectCharuco(warped, spec);
  ASSERT_TRUE(detection);
  EXPECT_EQ(detection->size(), 24u);  // (5 - 1) x (7 - 1) inner corners
  const std::vector<Eigen::Vector3d> points = mmc::opencv::boardPoints(spec);
  double max_error = 0.0;
  for (std::size_t i = 0; i < detection->size(); ++i) {
    const int id = detection->point_ids[i];
    ASSERT_GE(id, 0);
    ASSERT_LT(id, 24);
    EXPECT_LE((detection->points_in_board[i] - points[id]).norm(), 1e-9)
        << id << ": " << detection->points_in_board[i].transpose() << " vs " << points[id].transpose();
    const Eigen::Vector3d& p = points[id];
    const cv::Vec3d q = H * cv::Vec3d(margin_px + p.x() / spec.square * square_px - 0.5,
                                      margin_px + p.y() / spec.square * square_px - 0.5, 1.0);
    const Eigen::Vector2d truth(q[0] / q[2], q[1] / q[2]);
    max_error = std::max(max_error, (detection->pixels[i] - truth).norm());
  }
  std::printf("  ChArUco: %zu corners, max error %.3f px\n", detection->size(), max_error);
  EXPECT_LE(max_error, 0.5);

  // Blank image: no board.
  EXPECT_FALSE(mmc::opencv::detectCharuco(cv::Mat(480, 640, CV_8UC3, cv::Scalar(255, 255, 255)), spec));
}

// --- (b) caliscope's ChArUco observations: extrinsic bundle adjustment
// ------------------------------------------------

TEST(CalibrationExtrinsics, CaliscopeCharucoRecoversCameraArray) {
  const CameraRig reference = mmc::io::readCaliscopeCameraArray(kCaliscope + "camera_array.toml");
  ASSERT_EQ(reference.size(), 4u);
  const std::vector<BoardView> views =
      mmc::calibration::readBoardViewsCsv(kCaliscope + "calibration/extrinsic/CHARUCO/xy_CHARUCO.csv");
  std::size_t points = 0;
  for (const BoardView& view : views) points += view.board.size();
  EXPECT_EQ(points, 2175u);
  int progress_calls = 0;
  mmc::calibration::ExtrinsicsOptions options;
  options.progress = [&](const mmc::calibration::ExtrinsicsProgress&) { ++progress_calls; };
  const mmc::calibration::ExtrinsicsResult result = mmc::calibration::calibrateExtrinsics(reference, views, options);
  EXPECT_GT(progress_calls, 0);
  EXPECT_EQ(result.tree.size(), 3u);
  std::printf("  caliscope: RMS %.3f px, %d views, %s\n", result.rms_px, result.views_used,
              result.solver_report.c_str());
  // caliscope's own adjustment moves free 3D points, ours a rigid board, and the data (a hand-held board, frames
  // synced to a few ms) leaves ~2 px residuals either way, so the two solutions differ within the data's uncertainty
  // (caliscope's cameras cost 4 % more under our rigid-board objective). Compared after a similarity alignment:
  // Umeyama (with scale) of our camera centres onto theirs, then each camera's centre and orientation.
  Eigen::Matrix<double, 3, Eigen::Dynamic> ours(3, reference.size()), theirs(3, reference.size());
  for (std::size_t c = 0; c < reference.size(); ++c) {
    ours.col(c) = result.rig[c].centerInWorld();
    theirs.col(c) = reference[c].centerInWorld();
  }
  const Eigen::Matrix4d theirs_from_ours = Eigen::umeyama(ours, theirs, true);
  const double scale = theirs_from_ours.topLeftCorner<3, 3>().col(0).norm();
  const Eigen::Matrix3d rotation = theirs_from_ours.topLeftCorner<3, 3>() / scale;
  std::printf("  caliscope alignment scale %.5f\n", scale);
  EXPECT_NEAR(scale, 1.0, 0.01);  // the board fixes the scale
  for (std::size_t c = 0; c < reference.size(); ++c) {
    const Eigen::Vector3d centre = (theirs_from_ours * ours.col(c).homogeneous()).head<3>();
    const double distance = (centre - theirs.col(c)).norm();
    const double angle = angleBetween(result.rig[c].rotation() * rotation.transpose(), reference[c].rotation());
    // For the record: the pose relative to camera 0 (no alignment; the board fixes the scale).
    const Eigen::Isometry3d expected = reference[c].cameraFromWorld() * reference[0].cameraFromWorld().inverse();
    const Eigen::Isometry3d actual = result.rig[c].cameraFromWorld() * result.rig[0].cameraFromWorld().inverse();
    std::printf(
        "  caliscope cam_%zu: RMS %.3f px (%d points); aligned: %.3f deg, %.2f mm; relative to cam_0: %.3f deg, "
        "%.2f mm\n",
        c, result.cameras[c].rms_px, result.cameras[c].points, angle, 1000.0 * distance,
        angleBetween(expected.rotation(), actual.rotation()),
        1000.0 * (expected.translation() - actual.translation()).norm());
    EXPECT_LE(angle, 0.5) << "camera " << c;
    EXPECT_LE(distance, 0.01) << "camera " << c;
    EXPECT_LE(angleBetween(expected.rotation(), actual.rotation()), 1.0) << "camera " << c;
    EXPECT_LE((expected.translation() - actual.translation()).norm(), 0.01) << "camera " << c;
    EXPECT_LT(result.cameras[c].rms_px, 2.5);
  }
  EXPECT_LT(result.rms_px, 2.0);
}

// --- (d) a synthetic rig --------------------------------------------------------------------------------------------

/// A camera at `centre` looking at `target` (world Z up), camera_from_world.
Eigen::Isometry3d lookAt(const Eigen::Vector3d& centre, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - centre).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d world_from_camera;
  world_from_camera << x, y, z;
  Eigen::Isometry3d camera_from_world = Eigen::Isometry3d::Identity();
  camera_from_world.linear() = world_from_camera.transpose();
  camera_from_world.translation() = -world_from_camera.transpose() * centre;
  return camera_from_world;
}

struct SyntheticRig {
  CameraRig rig;
  std::vector<BoardView> views;
};

/// Four cameras 2.5 m around a volume near the world origin, a 7 x 9 board (5 cm squares: 6 x 8 inner corners) in
/// `frames` random poses;
/// frame 0 lies flat on the floor at the origin, face up (board z pointing down). Pixel noise sigma = noise_px.
SyntheticRig makeSyntheticRig(int frames, double noise_px, unsigned seed) {
  SyntheticRig synthetic;
  const Eigen::Vector3d target(0.0, 0.0, 0.6);
  const std::vector<Eigen::Vector3d> centres = {{2.5, 0.0, 2.0}, {0.0, 2.5, 1.8}, {-2.5, 0.2, 2.2}, {0.3, -2.5, 1.5}};
  for (std::size_t c = 0; c < centres.size(); ++c) {
    const Eigen::Isometry3d camera_from_world = lookAt(centres[c], target);
    synthetic.rig.add(Camera("cam_" + std::to_string(c), 1920, 1080, mmc::CameraModelKind::BrownConrady,
                             {1400.0 + 50.0 * c, 1400.0 + 50.0 * c, 960.0 + 5.0 * c, 540.0 - 4.0 * c},
                             {-0.12, 0.05, 0.0005, -0.0003, 0.0}, camera_from_world.rotation(),
                             camera_from_world.translation()));
  }
  std::mt19937 random(seed);
  std::normal_distribution<double> noise(0.0, noise_px);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  std::vector<Eigen::Vector3d> board_points;
  for (int r = 0; r < 8; ++r)
    for (int c = 0; c < 6; ++c) board_points.emplace_back(0.05 * (c + 1), 0.05 * (r + 1), 0.0);
  for (int f = 0; f < frames; ++f) {
    Eigen::Isometry3d world_from_board = Eigen::Isometry3d::Identity();
    if (f == 0) {
      world_from_board.linear() = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();  // face up: board z down
    } else {
      // Face up-ish, tilted up to ~50 degrees, turned about Z; the board's z away from the cameras' side (down).
      const Eigen::Matrix3d R = (Eigen::AngleAxisd(3.14159 * uniform(random), Eigen::Vector3d::UnitZ()) *
                                 Eigen::AngleAxisd(0.9 * uniform(random), Eigen::Vector3d::UnitX()) *
                                 Eigen::AngleAxisd(0.9 * uniform(random), Eigen::Vector3d::UnitY()))
                                    .toRotationMatrix();
      world_from_board.linear() = R * Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
      world_from_board.translation() =
          Eigen::Vector3d(0.6 * uniform(random), 0.6 * uniform(random), 0.6 + 0.4 * uniform(random));
    }
    for (std::size_t c = 0; c < synthetic.rig.size(); ++c) {
      const Camera& camera = synthetic.rig[c];
      // Only the cameras on the printed side see the board (the board's -z side).
      const Eigen::Vector3d normal_up = -world_from_board.linear().col(2);
      if (normal_up.dot(camera.centerInWorld() - world_from_board.translation()) <= 0.2) continue;
      BoardView view;
      view.camera = static_cast<int>(c);
      view.frame = f;
      for (std::size_t i = 0; i < board_points.size(); ++i) {
        Eigen::Vector2d uv;
        if (!camera.project(Eigen::Vector3d(world_from_board * board_points[i]), uv)) continue;
        if (uv.x() < 0 || uv.y() < 0 || uv.x() > camera.width() - 1 || uv.y() > camera.height() - 1) continue;
        view.board.point_ids.push_back(static_cast<int>(i));
        view.board.points_in_board.push_back(board_points[i]);
        view.board.pixels.push_back(uv + Eigen::Vector2d(noise(random), noise(random)));
      }
      if (!view.board.empty()) synthetic.views.push_back(view);
    }
  }
  return synthetic;
}

TEST(CalibrationExtrinsics, SyntheticRigRecoversPoses) {
  const SyntheticRig synthetic = makeSyntheticRig(80, 0.3, 7);
  // The input rig: right intrinsics, wrong (identity) extrinsics: they must not be used.
  std::vector<Camera> cameras;
  for (const Camera& c : synthetic.rig)
    cameras.emplace_back(c.name(), c.width(), c.height(), c.kind(), c.intrinsics(), c.distortion(),
                         Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  const CameraRig input(cameras);
  mmc::calibration::ExtrinsicsOptions options;
  options.floor_frame = 0;
  const auto result = mmc::calibration::calibrateExtrinsics(input, synthetic.views, options);
  std::printf("  synthetic: RMS %.3f px over %d views\n", result.rms_px, result.views_used);
  EXPECT_NEAR(result.rms_px, 0.3 * std::sqrt(2.0), 0.1);
  for (std::size_t c = 0; c < input.size(); ++c) {
    // Gauge-free: camera c relative to camera 0.
    const Eigen::Isometry3d expected =
        synthetic.rig[c].cameraFromWorld() * synthetic.rig[0].cameraFromWorld().inverse();
    const Eigen::Isometry3d actual = result.rig[c].cameraFromWorld() * result.rig[0].cameraFromWorld().inverse();
    const double angle = angleBetween(expected.rotation(), actual.rotation());
    const double distance = (expected.translation() - actual.translation()).norm();
    // The world: frame 0's board on the floor is the true world, known as well as one board pose is.
    const double world_angle = angleBetween(result.rig[c].rotation(), synthetic.rig[c].rotation());
    const double world_distance = (result.rig[c].centerInWorld() - synthetic.rig[c].centerInWorld()).norm();
    std::printf(
        "  synthetic cam_%zu: RMS %.3f px; relative to cam_0: %.4f deg, %.3f mm; in the floor world: %.4f deg, "
        "%.2f mm\n",
        c, result.cameras[c].rms_px, angle, 1000.0 * distance, world_angle, 1000.0 * world_distance);
    EXPECT_LE(angle, 0.1);
    EXPECT_LE(distance, 0.001);
    EXPECT_LE(world_angle, 0.3);
    EXPECT_LE(world_distance, 0.02);
  }
  // Without a floor frame the world is camera 0.
  const auto camera0 = mmc::calibration::calibrateExtrinsics(input, synthetic.views);
  EXPECT_LE(angleBetween(camera0.rig[0].rotation(), Eigen::Matrix3d::Identity()), 1e-9);
  EXPECT_LE(camera0.rig[0].translation().norm(), 1e-9);

  // With intrinsics refinement from a perturbed start, the poses still come back.
  std::vector<Camera> perturbed;
  for (const Camera& c : synthetic.rig) {
    mmc::CameraIntrinsics k = c.intrinsics();
    k.fx *= 1.01;
    k.fy *= 1.01;
    perturbed.emplace_back(c.name(), c.width(), c.height(), c.kind(), k, c.distortion(), Eigen::Matrix3d::Identity(),
                           Eigen::Vector3d::Zero());
  }
  options.refine_intrinsics = true;
  const auto refined = mmc::calibration::calibrateExtrinsics(CameraRig(perturbed), synthetic.views, options);
  for (std::size_t c = 0; c < input.size(); ++c) {
    EXPECT_NEAR(refined.rig[c].intrinsics().fx, synthetic.rig[c].intrinsics().fx, 0.005 * 1400.0);
    EXPECT_LE(angleBetween(refined.rig[c].rotation(), synthetic.rig[c].rotation()), 0.2);
  }
}

TEST(CalibrationExtrinsics, BoardPoseWithoutOpenCv) {
  const SyntheticRig synthetic = makeSyntheticRig(10, 0.0, 3);
  for (const BoardView& view : synthetic.views) {
    const Camera& camera = synthetic.rig[view.camera];
    double rms = -1.0;
    const auto pose = mmc::calibration::estimateBoardPose(camera, view.board, {}, &rms);
    if (view.board.size() < 4) continue;
    ASSERT_TRUE(pose);
    EXPECT_LE(rms, 1e-6);
  }
  // A non-planar target (the DLT path) and a tilted planar one (not in z = 0 of its frame).
  const Camera& camera = synthetic.rig[1];
  Eigen::Isometry3d world_from_object = Eigen::Isometry3d::Identity();
  world_from_object.linear() = mmc::rotationFromRodrigues(Eigen::Vector3d(0.3, -0.2, 0.4));
  world_from_object.translation() = Eigen::Vector3d(0.1, -0.1, 0.5);
  const Eigen::Isometry3d tilt(Eigen::AngleAxisd(0.5, Eigen::Vector3d(1.0, 2.0, 0.5).normalized()));
  for (const bool planar : {false, true}) {
    BoardDetection detection;
    for (int i = 0; i < 27; ++i) {
      const Eigen::Vector3d grid(0.1 * (i % 3), 0.1 * ((i / 3) % 3), 0.1 * (i / 9));
      const Eigen::Vector3d point =
          planar ? Eigen::Vector3d(tilt * Eigen::Vector3d(grid.x(), grid.y() + 0.3 * grid.z(), 0.0)) : grid;
      Eigen::Vector2d uv;
      ASSERT_TRUE(camera.project(Eigen::Vector3d(world_from_object * point), uv));
      detection.point_ids.push_back(i);
      detection.points_in_board.push_back(point);
      detection.pixels.push_back(uv);
    }
    double rms = -1.0;
    const auto pose = mmc::calibration::estimateBoardPose(camera, detection, {}, &rms);
    ASSERT_TRUE(pose) << (planar ? "planar" : "non-planar");
    EXPECT_LE(rms, 1e-6);
    const Eigen::Isometry3d expected = camera.cameraFromWorld() * world_from_object;
    EXPECT_LE(angleBetween(pose->rotation(), expected.rotation()), 1e-6);
    EXPECT_LE((pose->translation() - expected.translation()).norm(), 1e-8);
  }
  // Collinear points: no pose.
  BoardDetection line;
  for (int i = 0; i < 6; ++i) {
    line.point_ids.push_back(i);
    line.points_in_board.emplace_back(0.05 * i, 0.0, 0.0);
    line.pixels.emplace_back(100.0 + 10.0 * i, 200.0);
  }
  EXPECT_FALSE(mmc::calibration::estimateBoardPose(camera, line));
}

// --- (f) board detection over a camera's frames and over a rig's folders ----------------------------------------

/// Three pinhole cameras (cam_0..cam_2, 1280 x 720, no distortion) in front of a ChArUco board (kRenderedBoard) in 8
/// poses; each image is the board rendered by cv::aruco and warped by the homography K [r1 r2 t] of its pose, written
/// as folder/<camera>/frame_<k>.bmp, or, for the camera named `as_video`, as frames 0..7 of folder/<camera>.avi
/// (FFV1: lossless, so the video's frames are the images').
struct RenderedRig {
  std::vector<Camera> cameras;                      ///< the true cameras
  std::vector<Eigen::Isometry3d> world_from_board;  ///< per frame
};
const mmc::opencv::BoardSpec kRenderedBoard = mmc::opencv::BoardSpec::charuco(5, 7, 0.06, 0.045, "DICT_4X4_50");

RenderedRig renderCharucoRig(const std::filesystem::path& folder, const std::string& as_video = "") {
  const mmc::opencv::BoardSpec& spec = kRenderedBoard;
  const int square_px = 120, margin_px = 60;
  cv::Mat rendered;
  mmc::opencv::makeCharucoBoard(spec)->draw(cv::Size(5 * square_px + 2 * margin_px, 7 * square_px + 2 * margin_px),
                                            rendered, margin_px, 1);
  const double s = spec.square / square_px;  // board_from_rendered: x = (u + 0.5 - margin) s (see the test above)
  const Eigen::Matrix3d board_from_rendered =
      (Eigen::Matrix3d() << s, 0, (0.5 - margin_px) * s, 0, s, (0.5 - margin_px) * s, 0, 0, 1).finished();
  RenderedRig rig;
  const std::vector<Eigen::Vector3d> centres = {{-0.7, -1.3, 0.9}, {0.0, -1.5, 1.0}, {0.7, -1.2, 0.8}};
  for (std::size_t c = 0; c < centres.size(); ++c) {
    const Eigen::Isometry3d camera_from_world = lookAt(centres[c], Eigen::Vector3d(0.0, 0.0, 0.3));
    rig.cameras.emplace_back("cam_" + std::to_string(c), 1280, 720, mmc::CameraModelKind::BrownConrady,
                             mmc::CameraIntrinsics{1000.0, 1000.0, 640.0, 360.0}, std::vector<double>(5, 0.0),
                             camera_from_world.rotation(), camera_from_world.translation());
  }
  std::map<std::string, cv::VideoWriter> videos;
  for (const Camera& camera : rig.cameras) {
    if (camera.name() == as_video) {
      std::filesystem::create_directories(folder);
      videos[camera.name()].open((folder / (camera.name() + ".avi")).string(), cv::CAP_FFMPEG,
                                 cv::VideoWriter::fourcc('F', 'F', 'V', '1'), 30.0, cv::Size(1280, 720), false);
      EXPECT_TRUE(videos[camera.name()].isOpened());
    } else {
      std::filesystem::create_directories(folder / camera.name());
    }
  }
  std::mt19937 random(5);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  for (int f = 0; f < 8; ++f) {
    // Upright, facing the cameras (board z along +Y, away from them), tilted up to ~20 degrees.
    Eigen::Matrix3d upright;
    upright << 1, 0, 0, 0, 0, 1, 0, -1, 0;
    Eigen::Isometry3d world_from_board = Eigen::Isometry3d::Identity();
    world_from_board.linear() = (Eigen::AngleAxisd(0.35 * uniform(random), Eigen::Vector3d::UnitZ()) *
                                 Eigen::AngleAxisd(0.35 * uniform(random), Eigen::Vector3d::UnitX()))
                                    .toRotationMatrix() *
                                upright;
    world_from_board.translation() =
        Eigen::Vector3d(-0.15 + 0.1 * uniform(random), 0.1 * uniform(random), 0.55 + 0.1 * uniform(random));
    rig.world_from_board.push_back(world_from_board);
    for (const Camera& camera : rig.cameras) {
      const Eigen::Isometry3d camera_from_board = camera.cameraFromWorld() * world_from_board;
      Eigen::Matrix3d Rt;
      Rt << camera_from_board.linear().col(0), camera_from_board.linear().col(1), camera_from_board.translation();
      const Eigen::Matrix3d H = camera.K() * Rt * board_from_rendered;
      cv::Mat H_cv(3, 3, CV_64F);
      for (int i = 0; i < 9; ++i) H_cv.at<double>(i / 3, i % 3) = H(i / 3, i % 3);
      cv::Mat image;
      cv::warpPerspective(rendered, image, H_cv, cv::Size(1280, 720), cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                          cv::Scalar(255));
      if (videos.count(camera.name())) {
        videos[camera.name()].write(image);
        continue;
      }
      char name[32];
      std::snprintf(name, sizeof(name), "frame_%03d.bmp", f);
      EXPECT_TRUE(cv::imwrite((folder / camera.name() / name).string(), image));
    }
  }
  return rig;
}

TEST(CalibrationBoardFrames, OpenCvSampleChessboardInNameOrder) {
  const std::string folder = kData + "opencv-chessboard/opencv-doc_4.6.0+dfsg-12/examples/data/";
  const std::vector<std::string> sources = mmc::opencv::listImageSources(folder + "left*.jpg");
  ASSERT_EQ(sources.size(), 13u);
  const mmc::opencv::BoardSpec spec = mmc::opencv::BoardSpec::chessboard(9, 6, 0.025);
  std::vector<std::pair<int, int>> progress;
  mmc::opencv::BoardFramesOptions options;
  options.progress = [&](int frames, int found) { progress.emplace_back(frames, found); };
  const mmc::opencv::BoardFrames found = mmc::opencv::detectBoardInFrames(sources, spec, options);
  EXPECT_EQ(found.frames_read, 13);
  EXPECT_EQ(found.width, 640);
  EXPECT_EQ(found.height, 480);
  ASSERT_EQ(found.detections.size(), 13u);
  ASSERT_EQ(progress.size(), 13u);
  for (int k = 0; k < 13; ++k) {
    EXPECT_EQ(found.frames[k], k);  // image files: their position among the frames read
    EXPECT_EQ(progress[k], std::make_pair(k + 1, k + 1));
  }
  EXPECT_EQ(found.labels.front(), "left01.jpg");
  EXPECT_EQ(found.labels[8], "left09.jpg");
  EXPECT_EQ(found.labels[9], "left11.jpg");  // there is no left10.jpg
  // The same corners as detecting each image on its own, and OpenCV's reference focal length from them.
  const std::vector<BoardDetection> single = detectOpenCvSample(0);
  ASSERT_EQ(single.size(), 13u);
  for (std::size_t v = 0; v < single.size(); ++v) EXPECT_EQ(found.detections[v].pixels, single[v].pixels) << v;
  mmc::opencv::IntrinsicsOptions intrinsics;
  intrinsics.fix_aspect_ratio = true;
  const mmc::opencv::IntrinsicsResult result =
      mmc::opencv::calibrateIntrinsics(found.detections, found.width, found.height, intrinsics);
  EXPECT_NEAR(result.camera.intrinsics().fx, 535.9157, 0.005 * 535.9157);
}

TEST(CalibrationBoardFrames, FramesWithoutTheBoardAndFramesOfAnotherSize) {
  const std::string caliscope = kData + "caliscope-charuco/tests/sessions/chessboard_intrinsic/";
  const std::string left01 = kData + "opencv-chessboard/opencv-doc_4.6.0+dfsg-12/examples/data/left01.jpg";
  const mmc::opencv::BoardSpec spec = mmc::opencv::BoardSpec::chessboard(6, 9, 0.03);
  // cam_0_frame_000.jpg shows no board, cam_0_frame_100.jpg all 54 corners: one detection, at frame 1.
  const mmc::opencv::BoardFrames found = mmc::opencv::detectBoardInFrames(
      {caliscope + "cam_0_frame_000.jpg", caliscope + "cam_0_frame_100.jpg"}, spec);
  EXPECT_EQ(found.frames_read, 2);
  EXPECT_EQ(found.width, 1280);
  EXPECT_EQ(found.height, 720);
  ASSERT_EQ(found.detections.size(), 1u);
  EXPECT_EQ(found.detections[0].size(), 54u);
  EXPECT_EQ(found.frames, std::vector<int>{1});
  EXPECT_EQ(found.labels, std::vector<std::string>{"cam_0_frame_100.jpg"});
  // A frame whose size differs from the first frame's, or from the camera's: the error names the file.
  const auto message = [&](const std::vector<std::string>& sources, const mmc::opencv::BoardFramesOptions& options) {
    try {
      mmc::opencv::detectBoardInFrames(sources, spec, options);
    } catch (const mmc::Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message({caliscope + "cam_0_frame_100.jpg", left01}, {}),
            left01 + ": image size 640 x 480 differs from 1280 x 720 of " + caliscope +
                "cam_0_frame_100.jpg (the frames of one camera)");
  mmc::opencv::BoardFramesOptions sized;
  sized.width = 1280;
  sized.height = 720;
  sized.camera = "cam_4";
  EXPECT_EQ(message({left01}, sized),
            left01 + ": image size 640 x 480 differs from the size of camera 'cam_4' (1280 x 720)");
}

TEST(CalibrationRigBoardViews, RenderedBoardInImageFoldersAndAVideo) {
  const mmc::test::TemporaryFolder scratch("mmc_test_rig_board_views_");
  const std::filesystem::path folder = scratch.file("board");
  const RenderedRig truth = renderCharucoRig(folder, "cam_2");  // cam_0, cam_1: image folders; cam_2.avi
  const CameraRig rig(truth.cameras);
  std::vector<mmc::opencv::CameraBoardCount> counts;
  mmc::opencv::RigBoardViewsOptions options;
  options.camera_done = [&](const mmc::opencv::CameraBoardCount& count) { counts.push_back(count); };
  const mmc::opencv::RigBoardViews found = mmc::opencv::detectRigBoardViews(rig, folder, kRenderedBoard, options);
  ASSERT_EQ(counts.size(), 3u);
  ASSERT_EQ(found.cameras.size(), 3u);
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(counts[c].camera, "cam_" + std::to_string(c));
    EXPECT_EQ(counts[c].frames_read, 8);
    EXPECT_EQ(counts[c].boards_found, 8);
    EXPECT_EQ(found.cameras[c].boards_found, 8);
  }
  ASSERT_EQ(found.views.size(), 24u);
  // By camera, then frame; every corner where the true camera projects it. The board is warped from a rendering
  // three times finer without smoothing, so the corners carry aliasing noise: measured 0.33-0.37 px RMS per camera,
  // at most 1.2 px, no bias (a swapped frame or camera is off by tens of pixels).
  double max_error = 0.0;
  std::vector<double> camera_max(3, 0.0), camera_sum(3, 0.0);
  for (std::size_t i = 0; i < found.views.size(); ++i) {
    const BoardView& view = found.views[i];
    EXPECT_EQ(view.camera, static_cast<int>(i / 8));
    EXPECT_EQ(view.frame, static_cast<int>(i % 8));
    EXPECT_EQ(view.board.size(), 24u);
    const Camera& camera = truth.cameras[view.camera];
    for (std::size_t k = 0; k < view.board.size(); ++k) {
      Eigen::Vector2d uv;
      const Eigen::Vector3d point_in_world = truth.world_from_board[view.frame] * view.board.points_in_board[k];
      ASSERT_TRUE(camera.project(point_in_world, uv));
      const double error = (view.board.pixels[k] - uv).norm();
      max_error = std::max(max_error, error);
      camera_max[view.camera] = std::max(camera_max[view.camera], error);
      camera_sum[view.camera] += error * error;
    }
  }
  for (int c = 0; c < 3; ++c)
    std::printf("  rig board views, cam_%d: corner error RMS %.3f px, max %.3f px\n", c,
                std::sqrt(camera_sum[c] / (8 * 24)), camera_max[c]);
  for (int c = 0; c < 3; ++c) EXPECT_LE(std::sqrt(camera_sum[c] / (8 * 24)), 0.45) << c;
  EXPECT_LE(max_error, 1.5);

  // frame_step 2 takes every other frame of the video, numbered as in the video; image folders are not stepped.
  options.frame_step = 2;
  const mmc::opencv::RigBoardViews stepped = mmc::opencv::detectRigBoardViews(rig, folder, kRenderedBoard, options);
  EXPECT_EQ(stepped.cameras[0].frames_read, 8);
  EXPECT_EQ(stepped.cameras[2].frames_read, 4);
  std::vector<int> video_frames;
  for (const BoardView& view : stepped.views)
    if (view.camera == 2) video_frames.push_back(view.frame);
  EXPECT_EQ(video_frames, (std::vector<int>{0, 2, 4, 6}));

  // A camera without recordings, and a camera whose size is not its images': errors naming where.
  std::vector<Camera> cameras = truth.cameras;
  cameras.emplace_back("cam_9", 1280, 720, mmc::CameraModelKind::BrownConrady,
                       mmc::CameraIntrinsics{1000.0, 1000.0, 640.0, 360.0}, std::vector<double>(5, 0.0),
                       Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  try {
    mmc::opencv::detectRigBoardViews(CameraRig(cameras), folder, kRenderedBoard);
    ADD_FAILURE() << "expected mmc::Error";
  } catch (const mmc::Error& e) {
    EXPECT_EQ(std::string(e.what()).rfind(folder.string() + ": camera 'cam_9': expected a folder 'cam_9/'", 0), 0u)
        << e.what();
  }
  const Camera small("cam_1", 640, 480, mmc::CameraModelKind::BrownConrady, {500.0, 500.0, 320.0, 240.0},
                     std::vector<double>(5, 0.0), Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  try {
    mmc::opencv::detectRigBoardViews(CameraRig({truth.cameras[0], small}), folder, kRenderedBoard);
    ADD_FAILURE() << "expected mmc::Error";
  } catch (const mmc::Error& e) {
    EXPECT_EQ(std::string(e.what()), (folder / "cam_1" / "frame_000.bmp").string() +
                                         ": image size 1280 x 720 differs from the size of camera 'cam_1' (640 x 480)");
  }
}

TEST(CalibrationBoardViewsCsv, CamIdsBecomeRigIndices) {
  const std::string csv = kCaliscope + "calibration/extrinsic/CHARUCO/xy_CHARUCO.csv";
  const std::vector<BoardView> by_id = mmc::calibration::readBoardViewsCsv(csv);
  ASSERT_EQ(by_id.size(), 205u);
  const CameraRig reference = mmc::io::readCaliscopeCameraArray(kCaliscope + "camera_array.toml");
  ASSERT_EQ(reference.names(), (std::vector<std::string>{"cam_0", "cam_1", "cam_2", "cam_3"}));
  // Named cam_<id>: the camera of that name, wherever it is in the rig.
  const CameraRig reversed({reference[3], reference[2], reference[1], reference[0]});
  const std::vector<BoardView> by_name = mmc::calibration::readBoardViewsCsv(csv, reversed);
  ASSERT_EQ(by_name.size(), by_id.size());
  for (std::size_t i = 0; i < by_id.size(); ++i) {
    EXPECT_EQ(by_name[i].camera, 3 - by_id[i].camera);
    EXPECT_EQ(by_name[i].frame, by_id[i].frame);
  }
  // Otherwise the cam_id-th camera.
  std::vector<Camera> renamed;
  for (const char* name : {"a", "b", "c", "d"}) {
    const Camera& c = reference[renamed.size()];
    renamed.emplace_back(name, c.width(), c.height(), c.kind(), c.intrinsics(), c.distortion(),
                         c.cameraFromWorld().rotation(), c.cameraFromWorld().translation());
  }
  const std::vector<BoardView> by_index = mmc::calibration::readBoardViewsCsv(csv, CameraRig(renamed));
  for (std::size_t i = 0; i < by_id.size(); ++i) EXPECT_EQ(by_index[i].camera, by_id[i].camera);
  EXPECT_EQ(mmc::calibration::cameraIndexOfId(CameraRig(renamed), 3, "f.csv"), 3);
  try {
    mmc::calibration::cameraIndexOfId(CameraRig(renamed), 4, "f.csv");
    ADD_FAILURE() << "expected mmc::Error";
  } catch (const mmc::Error& e) {
    EXPECT_EQ(std::string(e.what()),
              "f.csv: cam_id 4 is neither a camera named 'cam_4' nor an index into the calibration's 4 cameras");
  }
}

// --- (e) bad input --------------------------------------------------------------------------------------------------

TEST(CalibrationBadInput, NoBoardInAnyImage) {
  const mmc::opencv::BoardSpec spec = mmc::opencv::BoardSpec::chessboard(6, 9, 0.03);
  const cv::Mat image = cv::imread(kData + "caliscope-charuco/tests/sessions/chessboard_intrinsic/cam_0_frame_000.jpg");
  ASSERT_FALSE(image.empty());
  EXPECT_FALSE(mmc::opencv::detectChessboard(image, spec));
  EXPECT_THROW(mmc::opencv::calibrateIntrinsics({}, image.cols, image.rows), mmc::Error);
  EXPECT_THROW(mmc::opencv::listImageSources(kData + "no-such-folder/*.png"), mmc::Error);
  EXPECT_THROW(mmc::opencv::boardPoints(mmc::opencv::BoardSpec::charuco(4, 5, 0.05, 0.06)),
               mmc::Error);  // the marker larger than the square
  EXPECT_THROW(mmc::opencv::dictionaryFromName("DICT_9X9_1"), mmc::Error);
}

TEST(CalibrationBadInput, ExtrinsicsNeedTwoConnectedCameras) {
  const SyntheticRig synthetic = makeSyntheticRig(20, 0.3, 11);
  // One camera only.
  std::vector<BoardView> views0;
  for (const BoardView& v : synthetic.views)
    if (v.camera == 0) views0.push_back(v);
  EXPECT_THROW(mmc::calibration::calibrateExtrinsics(CameraRig({synthetic.rig[0]}), views0), mmc::Error);
  // No views at all.
  EXPECT_THROW(mmc::calibration::calibrateExtrinsics(synthetic.rig, {}), mmc::Error);
  // A camera that never saw the board.
  std::vector<BoardView> without3;
  for (const BoardView& v : synthetic.views)
    if (v.camera != 3) without3.push_back(v);
  EXPECT_THROW(mmc::calibration::calibrateExtrinsics(synthetic.rig, without3), mmc::Error);
  // Two groups that never share a frame: cameras 0, 1 see even frames, cameras 2, 3 odd frames.
  std::vector<BoardView> split;
  for (const BoardView& v : synthetic.views)
    if ((v.camera < 2) == (v.frame % 2 == 0)) split.push_back(v);
  try {
    mmc::calibration::calibrateExtrinsics(synthetic.rig, split);
    ADD_FAILURE() << "expected mmc::Error";
  } catch (const mmc::Error& e) {
    EXPECT_NE(std::string(e.what()).find("connected"), std::string::npos) << e.what();
  }
  // A view naming a camera outside the rig, and malformed detections.
  std::vector<BoardView> bad = synthetic.views;
  bad.front().camera = 7;
  EXPECT_THROW(mmc::calibration::calibrateExtrinsics(synthetic.rig, bad), mmc::Error);
  bad = synthetic.views;
  bad.front().board.pixels.pop_back();
  EXPECT_THROW(mmc::calibration::calibrateExtrinsics(synthetic.rig, bad), mmc::Error);
}

TEST(CalibrationBadInput, BoardViewsCsv) {
  const mmc::test::TemporaryFolder folder;
  const std::string file = folder.file("board_views.csv").string();
  const SyntheticRig synthetic = makeSyntheticRig(3, 0.3, 5);
  mmc::test::writeFile(file, mmc::calibration::boardViewsCsvString(synthetic.views));
  const std::vector<BoardView> read = mmc::calibration::readBoardViewsCsv(file);
  ASSERT_EQ(read.size(), synthetic.views.size());
  EXPECT_EQ(read[0].board.pixels, synthetic.views[0].board.pixels);
  mmc::test::writeFile(file,
                       "sync_index,cam_id,keypoint_id,img_loc_x,img_loc_y,obj_loc_x,obj_loc_y\n0,0,1,10.5,abc,0.1,0.2\n");
  try {
    mmc::calibration::readBoardViewsCsv(file);
    ADD_FAILURE() << "expected mmc::Error";
  } catch (const mmc::Error& e) {
    EXPECT_NE(std::string(e.what()).find("line 2"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("img_loc_y"), std::string::npos) << e.what();
  }
}

// --- the `mmc calibrate` tool -------------------------------------------------------------------------------------

#ifdef MMC_TEST_TOOL_COMMANDS

struct ToolResult {
  int code = -1;
  std::string out, err;
};

ToolResult runTool(mmc::tools::CommandFunction command, const std::vector<std::string>& args) {
  std::ostringstream out, err;
  ToolResult r;
  r.code = mmc::tools::runWithArgs(command, args, out, err);
  r.out = out.str();
  r.err = err.str();
  return r;
}

TEST(CalibrationTool, IntrinsicsOnOpenCvSampleAddCamerasToOneFile) {
  const mmc::test::TemporaryFolder scratch("mmc_test_calibration_intrinsics_");
  const std::filesystem::path& dir = scratch.path();
  const std::string out = (dir / "intrinsics.toml").string();
  const std::string images = kData + "opencv-chessboard/opencv-doc_4.6.0+dfsg-12/examples/data/left*.jpg";
  const ToolResult r = runTool(mmc::tools::runCalibrateIntrinsics,
                               {"mmc calibrate intrinsics", "--images", images, "--board", "chessboard", "--cols", "9",
                                "--rows", "6", "--square", "0.025", "--fix-aspect", "--camera", "left", "--out", out});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("Board found in 13 of 13 images"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("left02.jpg"), std::string::npos);
  EXPECT_NE(r.out.find("Total RMS 0.18"), std::string::npos) << r.out;
  const ToolResult k1 = runTool(mmc::tools::runCalibrateIntrinsics,
                                {"mmc calibrate intrinsics", "--images", images, "--board", "chessboard", "--cols", "9",
                                 "--rows", "6", "--square", "0.025", "--k1-only", "--camera", "left_k1", "--out", out});
  ASSERT_EQ(k1.code, 0) << k1.err;
  const CameraRig rig = mmc::io::readCalibrationToml(out);
  ASSERT_EQ(rig.size(), 2u);
  EXPECT_NEAR(rig.camera("left").intrinsics().fx, 535.9157, 0.005 * 535.9157);
  EXPECT_EQ(rig.camera("left_k1").distortion()[1], 0.0);
}

TEST(CalibrationTool, ExtrinsicsFromCaliscopeCsv) {
  const mmc::test::TemporaryFolder scratch("mmc_test_calibration_extrinsics_csv_");
  const std::filesystem::path& dir = scratch.path();
  const std::string out = (dir / "calib.toml").string();
  const std::string saved = (dir / "observations.csv").string();
  const ToolResult r = runTool(
      mmc::tools::runCalibrateExtrinsics,
      {"mmc calibrate extrinsics", "--calibration", kCaliscope + "camera_array.toml", "--observations",
       kCaliscope + "calibration/extrinsic/CHARUCO/xy_CHARUCO.csv", "--save-observations", saved, "--out", out});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("Total RMS"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("cam_3"), std::string::npos);
  toml::table metadata;
  const CameraRig rig = mmc::io::readCalibrationToml(out, {}, &metadata);
  ASSERT_EQ(rig.size(), 4u);
  EXPECT_TRUE(metadata["error"].is_floating_point());
  EXPECT_EQ(mmc::calibration::readBoardViewsCsv(saved).size(), 205u);
  // Unknown option: usage error.
  EXPECT_EQ(runTool(mmc::tools::runCalibrateExtrinsics, {"mmc calibrate extrinsics", "--frobnicate"}).code, 2);
}

TEST(CalibrationTool, ExtrinsicsFromImageFoldersOfARenderedBoard) {
  const mmc::test::TemporaryFolder scratch("mmc_test_calibration_extrinsics_images_");
  const std::filesystem::path& dir = scratch.path();
  const std::vector<Camera> truth = renderCharucoRig(dir / "board").cameras;
  std::vector<Camera> intrinsics;  // the same cameras at the identity: their poses must not be used
  for (const Camera& c : truth)
    intrinsics.emplace_back(c.name(), c.width(), c.height(), c.kind(), c.intrinsics(), c.distortion(),
                            Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  mmc::io::writeCalibrationToml(dir / "intrinsics.toml", CameraRig(intrinsics));
  const std::string out = (dir / "calib.toml").string();
  const ToolResult r =
      runTool(mmc::tools::runCalibrateExtrinsics,
              {"mmc calibrate extrinsics", "--calibration", (dir / "intrinsics.toml").string(), "--observations",
               (dir / "board").string(), "--board", "charuco", "--cols", "5", "--rows", "7", "--square", "0.06",
               "--marker", "0.045", "--dictionary", "DICT_4X4_50", "--out", out});
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  EXPECT_NE(r.out.find("cam_1: board found in 8 of 8 frames"), std::string::npos) << r.out;
  const CameraRig rig = mmc::io::readCalibrationToml(out);
  ASSERT_EQ(rig.size(), 3u);
  for (std::size_t c = 0; c < rig.size(); ++c) {
    const Eigen::Isometry3d expected = truth[c].cameraFromWorld() * truth[0].cameraFromWorld().inverse();
    const Eigen::Isometry3d actual = rig[c].cameraFromWorld() * rig[0].cameraFromWorld().inverse();
    const double angle = angleBetween(expected.rotation(), actual.rotation());
    const double distance = (expected.translation() - actual.translation()).norm();
    std::printf("  rendered board, %s: relative to cam_0 %.4f deg, %.3f mm\n", rig[c].name().c_str(), angle,
                1000.0 * distance);
    EXPECT_LE(angle, 0.1);
    EXPECT_LE(distance, 0.002);
  }
}

TEST(CalibrationTool, BadInputIsOneLineAndExitOne) {
  const mmc::test::TemporaryFolder scratch("mmc_test_calibration_bad_");
  const std::filesystem::path& dir = scratch.path();
  const std::string no_board = kData + "caliscope-charuco/tests/sessions/chessboard_intrinsic/cam_0_frame_000.jpg";
  ToolResult r = runTool(mmc::tools::runCalibrateIntrinsics,
                         {"mmc calibrate intrinsics", "--images", no_board, "--board", "chessboard", "--cols", "6",
                          "--rows", "9", "--square", "0.03", "--out", (dir / "x.toml").string()});
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err.rfind("mmc calibrate intrinsics: ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find("not found in any of the 1 images"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1);
  EXPECT_FALSE(std::filesystem::exists(dir / "x.toml"));
  r = runTool(mmc::tools::runCalibrateIntrinsics,
              {"mmc calibrate intrinsics", "--images", no_board, "--cols", "6", "--rows", "9", "--square", "30",
               "--out", (dir / "x.toml").string()});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("expected metres"), std::string::npos) << r.err;
  // Observations of a camera the calibration does not have.
  const std::string csv = kCaliscope + "calibration/extrinsic/CHARUCO/xy_CHARUCO.csv";
  const CameraRig reference = mmc::io::readCaliscopeCameraArray(kCaliscope + "camera_array.toml");
  mmc::io::writeCalibrationToml(dir / "one.toml", CameraRig({reference[0]}));
  r = runTool(mmc::tools::runCalibrateExtrinsics,
              {"mmc calibrate extrinsics", "--calibration", (dir / "one.toml").string(), "--observations", csv, "--out",
               (dir / "y.toml").string()});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("is neither a camera named"), std::string::npos) << r.err;
  // One camera only.
  std::vector<BoardView> views0;
  for (const BoardView& view : mmc::calibration::readBoardViewsCsv(csv))
    if (view.camera == 0) views0.push_back(view);
  mmc::test::writeFile(dir / "cam0.csv", mmc::calibration::boardViewsCsvString(views0));
  r = runTool(mmc::tools::runCalibrateExtrinsics,
              {"mmc calibrate extrinsics", "--calibration", (dir / "one.toml").string(), "--observations",
               (dir / "cam0.csv").string(), "--out", (dir / "y.toml").string()});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("at least two cameras"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "y.toml"));
}

#endif  // MMC_TEST_TOOL_COMMANDS

}  // namespace
