// `mmc calibrate`: board calibration. `intrinsics` calibrates one camera from images or a video of a chessboard or a
// ChArUco board (OpenCV); `extrinsics` calibrates the poses of a rig's cameras from board views seen by several of
// them (PnP, spanning tree, Ceres bundle adjustment). Both write anipose / Pose2Sim calibration TOML.
#include "commands.hpp"

#include <mmc/calibration/board.hpp>
#include <mmc/calibration/extrinsics.hpp>
#include <mmc/io/atomic_file.hpp>
#include <mmc/io/calibration_toml.hpp>
#include <mmc/opencv/board_views.hpp>
#include <mmc/opencv/boards.hpp>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace mmc::tools {
namespace {

namespace fs = std::filesystem;

/// The board options both subcommands share.
struct BoardOptions {
  std::string type = "charuco";
  int cols = 0;
  int rows = 0;
  double square = 0.0;
  double marker = 0.0;
  std::string dictionary = "DICT_4X4_1000";
  bool inverted = false;
  int frame_step = 1;
};

void addBoardOptions(CLI::App& app, BoardOptions& board, bool required) {
  app.add_option("--board", board.type, "board type: chessboard or charuco")
      ->check(CLI::IsMember({"chessboard", "charuco"}))
      ->capture_default_str();
  auto* cols = app.add_option("--cols", board.cols,
                              "chessboard: inner corners along a row (OpenCV patternSize, Pose2Sim "
                              "intrinsics_corners_nb); ChArUco: squares along x (anipose board_size, caliscope "
                              "columns)");
  auto* rows = app.add_option("--rows", board.rows,
                              "chessboard: inner corners along a column; ChArUco: squares along y (caliscope rows)");
  auto* square = app.add_option("--square", board.square, "side of a board square in metres (0.025 for 25 mm)");
  if (required) {
    cols->required();
    rows->required();
    square->required();
  }
  app.add_option("--marker", board.marker, "ChArUco: side of a marker in metres (default 0.75 x square)");
  app.add_option("--dictionary", board.dictionary, "ChArUco: OpenCV marker dictionary")->capture_default_str();
  app.add_flag("--inverted", board.inverted, "ChArUco: the board is printed inverted (white markers on black)");
  app.add_option("--frame-step", board.frame_step, "videos: use every N-th frame")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
}

opencv::BoardSpec boardSpec(const BoardOptions& board) {
  check(board.square < 1.0, "--square", "a square of ", board.square, " m: expected metres (0.025 for 25 mm)");
  opencv::BoardSpec spec =
      board.type == "chessboard"
          ? opencv::BoardSpec::chessboard(board.cols, board.rows, board.square)
          : opencv::BoardSpec::charuco(board.cols, board.rows, board.square,
                                       board.marker > 0.0 ? board.marker : 0.75 * board.square, board.dictionary);
  spec.inverted = board.inverted;
  opencv::validateBoardSpec(spec);
  return spec;
}

std::string distortionText(const Camera& camera) {
  std::string text;
  for (double d : camera.distortion()) text += (text.empty() ? "" : ", ") + formatFixed(d, 5);
  return "[" + text + "]";
}

// --- intrinsics --------------------------------------------------------------------------------------------------

}  // namespace

int runCalibrateIntrinsics(int argc, char** argv, std::ostream& out, std::ostream& err) {
  const std::string command = argc > 0 ? argv[0] : "mmc calibrate intrinsics";
  CLI::App app(
      "Calibrates one camera's intrinsics (focal lengths, principal point, distortion) from images or a video of a "
      "chessboard or ChArUco board, with OpenCV; prints the RMS reprojection error per view and in total, and writes "
      "an anipose / Pose2Sim calibration TOML (the camera is added to, or replaces its namesake in, an existing "
      "--out file, so running once per camera builds the rig's file).",
      command);
  std::string images, out_path, camera_name = "cam_0";
  BoardOptions board;
  board.type = "chessboard";
  opencv::IntrinsicsOptions options;
  app.add_option("--images", images,
                 "a folder of images or videos, a file, or a pattern such as 'calib/cam1_*.png' (quote it)")
      ->required();
  addBoardOptions(app, board, true);
  app.add_flag("--k1-only", options.k1_only,
               "only the first radial distortion coefficient (the published pipeline's "
               "model); k2, k3, p1, p2 fixed at zero");
  app.add_flag("--fix-aspect", options.fix_aspect_ratio, "fix fx / fy at 1 (OpenCV CALIB_FIX_ASPECT_RATIO)");
  app.add_flag("--fisheye", options.fisheye, "OpenCV's fisheye model (cv::fisheye), as anipose's fisheye = true");
  app.add_option("--camera", camera_name, "the camera's name in the TOML")->capture_default_str();
  app.add_option("--out", out_path, "the calibration TOML to write")->required();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e, out, err) == 0 ? 0 : 2;
  }
  return reportErrors(command, err, [&] {
    const opencv::BoardSpec spec = boardSpec(board);
    options.camera_name = camera_name;
    opencv::BoardFramesOptions frame_options;
    frame_options.frame_step = board.frame_step;
    frame_options.progress = [&](int frames, int found) {
      if (frames % 500 == 0) out << "  " << frames << " frames read, board found in " << found << "\n";
    };
    const opencv::BoardFrames found =
        opencv::detectBoardInFrames(opencv::listImageSources(images), spec, frame_options);
    const std::vector<calibration::BoardDetection>& detections = found.detections;
    const int frames = found.frames_read;
    out << "Board found in " << detections.size() << " of " << frames << " images (" << found.width << " x "
        << found.height << ")\n";
    check(!detections.empty(), images, "the board (", board.type, ", ", board.cols, " x ", board.rows,
          ") was not found in any of the ", frames, " images");
    const opencv::IntrinsicsResult result = opencv::calibrateIntrinsics(detections, found.width, found.height, options);

    out << "\nReprojection error per view (px)\n";
    TextTable table({"view", "points", "RMS"}, "lrr");
    for (std::size_t k = 0; k < result.view_indices.size(); ++k) {
      const int v = result.view_indices[k];
      table.addRow({found.labels[v], std::to_string(detections[v].size()), formatFixed(result.view_rms_px[k], 3)});
    }
    table.print(out);
    const Camera& camera = result.camera;
    const CameraIntrinsics& k = camera.intrinsics();
    out << "\nCamera '" << camera.name() << "' (" << cameraModelName(camera.kind()) << ", "
        << result.view_indices.size() << " views)\n"
        << "  fx " << formatFixed(k.fx, 3) << "  fy " << formatFixed(k.fy, 3) << "  cx " << formatFixed(k.cx, 3)
        << "  cy " << formatFixed(k.cy, 3) << "\n"
        << "  distortion " << distortionText(camera) << "\n"
        << "Total RMS " << formatFixed(result.rms_px, 4) << " px\n";

    const CameraRig rig = io::addCameraToCalibrationToml(out_path, camera);
    out << "Wrote " << out_path << " (" << rig.size() << (rig.size() == 1 ? " camera" : " cameras") << ")\n";
    return 0;
  });
}

// --- extrinsics --------------------------------------------------------------------------------------------------

int runCalibrateExtrinsics(int argc, char** argv, std::ostream& out, std::ostream& err) {
  const std::string command = argc > 0 ? argv[0] : "mmc calibrate extrinsics";
  CLI::App app(
      "Calibrates the poses of a rig's cameras from a board seen by several of them: a board pose per view (PnP with "
      "the cameras' intrinsics), initial camera poses along the cameras that share most views, then a bundle "
      "adjustment of every camera and board pose (Huber loss). Writes an anipose / Pose2Sim calibration TOML and "
      "prints the RMS reprojection error per camera.\n\n"
      "--observations is either\n"
      "  a CSV of board points in caliscope's xy_CHARUCO.csv layout (columns sync_index, cam_id, keypoint_id,\n"
      "  img_loc_x, img_loc_y, obj_loc_x, obj_loc_y[, obj_loc_z]; board coordinates in metres; cam_id N is the\n"
      "  camera named cam_N, or else the N-th camera of --calibration), or\n"
      "  a folder with, for each camera of --calibration, a subfolder named as the camera holding its images\n"
      "  (synchronised: the k-th image of every camera is one moment) or one video, or a video named as the camera\n"
      "  (CAMERA.mp4); the board is then detected (--board ...; prefer ChArUco: a chessboard's corner order is\n"
      "  ambiguous between cameras).",
      command);
  std::string calibration_path, observations, out_path, save_observations;
  BoardOptions board;
  calibration::ExtrinsicsOptions options;
  int floor_frame = -1;
  app.add_option("--calibration", calibration_path,
                 "the cameras' intrinsics: anipose / Pose2Sim TOML or caliscope camera_array.toml (their poses are "
                 "ignored)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--observations", observations, "board observations: a CSV file or a folder (see above)")
      ->required()
      ->check(CLI::ExistingPath);
  addBoardOptions(app, board, false);
  app.add_option("--floor-frame", floor_frame,
                 "put the world on the board of this frame (lying on the floor: origin at the board's origin, Z up); "
                 "default: the world is the first camera");
  app.add_flag("--refine-intrinsics", options.refine_intrinsics,
               "also refine every camera's focal lengths, principal point and distortion");
  app.add_option("--huber", options.huber_px, "Huber loss scale in pixels (0: plain least squares)")
      ->capture_default_str();
  app.add_option("--max-iterations", options.max_iterations, "of the bundle adjustment")->capture_default_str();
  app.add_option("--save-observations", save_observations,
                 "also write the detected board points as a CSV (the "
                 "layout --observations reads)");
  app.add_option("--out", out_path, "the calibration TOML to write")->required();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e, out, err) == 0 ? 0 : 2;
  }
  return reportErrors(command, err, [&] {
    const CameraRig rig = io::readCalibrationToml(calibration_path);
    std::vector<calibration::BoardView> views;
    if (fs::is_regular_file(observations)) {
      views = calibration::readBoardViewsCsv(observations, rig);
      out << "Read " << views.size() << " board views from " << observations << "\n";
    } else {
      check(board.cols > 0 && board.rows > 0 && board.square > 0.0, "--observations",
            "a folder of images or videos needs the board: --board, --cols, --rows, --square");
      const opencv::BoardSpec spec = boardSpec(board);
      if (spec.type == opencv::BoardType::Chessboard)
        out << "Note: a chessboard's corner order can flip between cameras (a half-turn symmetry); a ChArUco board "
               "avoids it\n";
      opencv::RigBoardViewsOptions detect;
      detect.frame_step = board.frame_step;
      detect.camera_done = [&](const opencv::CameraBoardCount& count) {
        out << "  " << count.camera << ": board found in " << count.boards_found << " of " << count.frames_read
            << " frames\n";
      };
      views = opencv::detectRigBoardViews(rig, observations, spec, detect).views;
    }
    if (!save_observations.empty()) {
      io::writeFileAtomically(save_observations, calibration::boardViewsCsvString(views));
      out << "Wrote " << save_observations << "\n";
    }
    if (floor_frame >= 0) options.floor_frame = floor_frame;
    options.progress = [&](const calibration::ExtrinsicsProgress& p) {
      if (p.stage == "bundle adjustment" && p.step % 10 == 0)
        out << "  bundle adjustment: iteration " << p.step << ", cost " << formatFixed(p.cost, 2) << "\n";
    };
    const calibration::ExtrinsicsResult result = calibration::calibrateExtrinsics(rig, views, options);

    out << "\nCameras placed along (camera <- parent: shared frames)\n";
    for (const calibration::CameraTreeEdge& edge : result.tree)
      out << "  " << rig[edge.child].name() << " <- " << rig[edge.parent].name() << ": " << edge.shared_frames << "\n";
    out << "\nReprojection error per camera (px)\n";
    TextTable table({"camera", "views", "points", "RMS"}, "lrrr");
    for (const calibration::CameraCalibrationStats& stats : result.cameras)
      table.addRow(
          {stats.camera, std::to_string(stats.views), std::to_string(stats.points), formatFixed(stats.rms_px, 3)});
    table.print(out);
    out << "Total RMS " << formatFixed(result.rms_px, 4) << " px over " << result.views_used << " views";
    if (result.views_without_pose > 0) out << " (" << result.views_without_pose << " without a PnP pose)";
    out << "\n" << result.solver_report << "\n";
    out << "World: "
        << (options.floor_frame ? "the board of frame " + std::to_string(*options.floor_frame) + " (Z up)"
                                : "camera '" + rig[0].name() + "'")
        << "\n";
    toml::table metadata;
    metadata.insert("adjusted", true);
    metadata.insert("error", result.rms_px);
    io::writeCalibrationToml(out_path, result.rig, metadata);
    out << "Wrote " << out_path << " (" << result.rig.size() << " cameras)\n";
    return 0;
  });
}

int runCalibrate(int argc, char** argv, std::ostream& out, std::ostream& err) {
  static const std::vector<Command> table = {
      {"intrinsics", "one camera's intrinsics from board images or a video (OpenCV)", runCalibrateIntrinsics},
      {"extrinsics", "a rig's camera poses from board views seen by several cameras (bundle adjustment)",
       runCalibrateExtrinsics},
  };
  return dispatch(argc > 0 ? argv[0] : "mmc calibrate", table, argc, argv, out, err);
}

}  // namespace mmc::tools
