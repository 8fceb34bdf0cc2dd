// The OpenCV adapter for calibration boards: chessboard and ChArUco detection (OpenCV 4.6 calib3d and aruco), the
// images and video frames they are found in, and intrinsic calibration with cv::calibrateCamera / cv::fisheye, whose
// result is an mmc::Camera and whose errors are measured with mmc's own camera model.
//
// Board frame: x along the board's columns, y along its rows, z = x cross y (into the board, away from a camera that
// faces it), origin at the first chessboard corner (chessboard) or at the outer corner of the first square (ChArUco,
// as OpenCV's CharucoBoard). Board point ids: chessboard corners row-major (id = row * cols + col); ChArUco corners
// as OpenCV numbers them (the inner chessboard corners, row-major).
#pragma once

#include <mmc/calibration/board.hpp>
#include <mmc/camera/camera.hpp>
#include <mmc/core/error.hpp>

#include <opencv2/aruco.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace mmc::opencv {

/// Which kind of calibration board.
enum class BoardType { Chessboard, Charuco };

/// A calibration board. Chessboard: cols x rows inner corners (OpenCV's patternSize, Pose2Sim's
/// intrinsics_corners_nb). ChArUco: cols x rows squares (OpenCV's squaresX x squaresY, anipose's board_size,
/// caliscope's columns x rows) with markers of `dictionary` (an OpenCV name such as "DICT_4X4_1000"). Lengths in m.
struct BoardSpec {
  BoardType type = BoardType::Chessboard;
  int cols = 0;
  int rows = 0;
  double square = 0.0;  ///< side of a square (m)
  double marker = 0.0;  ///< ChArUco: side of a marker (m), smaller than `square`
  std::string dictionary = "DICT_4X4_1000";
  bool inverted = false;  ///< ChArUco: the board is printed inverted (white markers on black); the image is inverted

  static BoardSpec chessboard(int cols, int rows, double square) {
    BoardSpec spec;
    spec.type = BoardType::Chessboard;
    spec.cols = cols;
    spec.rows = rows;
    spec.square = square;
    return spec;
  }
  static BoardSpec charuco(int cols, int rows, double square, double marker, std::string dictionary = "DICT_4X4_1000") {
    BoardSpec spec;
    spec.type = BoardType::Charuco;
    spec.cols = cols;
    spec.rows = rows;
    spec.square = square;
    spec.marker = marker;
    spec.dictionary = std::move(dictionary);
    return spec;
  }
};

/// The OpenCV dictionary named `name` ("DICT_4X4_50" ... "DICT_7X7_1000", "DICT_ARUCO_ORIGINAL",
/// "DICT_APRILTAG_16h5" ... "DICT_APRILTAG_36h11"); throws mmc::Error listing the names for an unknown one.
inline cv::aruco::PREDEFINED_DICTIONARY_NAME dictionaryFromName(const std::string& name) {
  using D = cv::aruco::PREDEFINED_DICTIONARY_NAME;
  static const std::vector<std::pair<const char*, D>> table = {
      {"DICT_4X4_50", D::DICT_4X4_50},
      {"DICT_4X4_100", D::DICT_4X4_100},
      {"DICT_4X4_250", D::DICT_4X4_250},
      {"DICT_4X4_1000", D::DICT_4X4_1000},
      {"DICT_5X5_50", D::DICT_5X5_50},
      {"DICT_5X5_100", D::DICT_5X5_100},
      {"DICT_5X5_250", D::DICT_5X5_250},
      {"DICT_5X5_1000", D::DICT_5X5_1000},
      {"DICT_6X6_50", D::DICT_6X6_50},
      {"DICT_6X6_100", D::DICT_6X6_100},
      {"DICT_6X6_250", D::DICT_6X6_250},
      {"DICT_6X6_1000", D::DICT_6X6_1000},
      {"DICT_7X7_50", D::DICT_7X7_50},
      {"DICT_7X7_100", D::DICT_7X7_100},
      {"DICT_7X7_250", D::DICT_7X7_250},
      {"DICT_7X7_1000", D::DICT_7X7_1000},
      {"DICT_ARUCO_ORIGINAL", D::DICT_ARUCO_ORIGINAL},
      {"DICT_APRILTAG_16h5", D::DICT_APRILTAG_16h5},
      {"DICT_APRILTAG_25h9", D::DICT_APRILTAG_25h9},
      {"DICT_APRILTAG_36h10", D::DICT_APRILTAG_36h10},
      {"DICT_APRILTAG_36h11", D::DICT_APRILTAG_36h11},
  };
  std::string known;
  for (const auto& [key, value] : table) {
    if (name == key) return value;
    known += (known.empty() ? "" : ", ") + std::string(key);
  }
  throw Error("ChArUco board", str("unknown dictionary '", name, "' (expected one of ", known, ")"));
}

/// Throws mmc::Error unless `spec` describes a board OpenCV can detect.
inline void validateBoardSpec(const BoardSpec& spec) {
  const std::string where = spec.type == BoardType::Chessboard ? "chessboard" : "ChArUco board";
  const int min_size = spec.type == BoardType::Chessboard ? 2 : 2;
  check(spec.cols >= min_size && spec.rows >= min_size, where, "expected at least ", min_size, " x ", min_size,
        spec.type == BoardType::Chessboard ? " inner corners" : " squares", ", got ", spec.cols, " x ", spec.rows);
  check(std::isfinite(spec.square) && spec.square > 0.0, where, "expected a positive square size (m), got ",
        spec.square);
  if (spec.type == BoardType::Charuco) {
    check(std::isfinite(spec.marker) && spec.marker > 0.0 && spec.marker < spec.square, where,
          "expected a marker size (m) between 0 and the square size ", spec.square, ", got ", spec.marker);
    dictionaryFromName(spec.dictionary);
  }
}

/// OpenCV's CharucoBoard for `spec` (a ChArUco spec; throws mmc::Error otherwise).
inline cv::Ptr<cv::aruco::CharucoBoard> makeCharucoBoard(const BoardSpec& spec) {
  check(spec.type == BoardType::Charuco, "ChArUco board", "expected a ChArUco board spec");
  validateBoardSpec(spec);
  return cv::aruco::CharucoBoard::create(spec.cols, spec.rows, static_cast<float>(spec.square),
                                         static_cast<float>(spec.marker),
                                         cv::aruco::getPredefinedDictionary(dictionaryFromName(spec.dictionary)));
}

/// Board coordinates (m) of every board point, indexed by id (chessboard: cols * rows corners; ChArUco:
/// (cols - 1) * (rows - 1) inner corners).
inline std::vector<Eigen::Vector3d> boardPoints(const BoardSpec& spec) {
  validateBoardSpec(spec);
  std::vector<Eigen::Vector3d> points;
  if (spec.type == BoardType::Chessboard) {
    for (int r = 0; r < spec.rows; ++r)
      for (int c = 0; c < spec.cols; ++c) points.emplace_back(c * spec.square, r * spec.square, 0.0);
  } else {
    const cv::Ptr<cv::aruco::CharucoBoard> board = makeCharucoBoard(spec);
    for (const cv::Point3f& p : board->chessboardCorners) points.emplace_back(p.x, p.y, p.z);
  }
  return points;
}

namespace detail {

inline cv::Mat grayImage(const cv::Mat& image) {
  check(!image.empty(), "board detection", "expected an image, got an empty one");
  cv::Mat gray;
  if (image.channels() == 3) {
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  } else if (image.channels() == 4) {
    cv::cvtColor(image, gray, cv::COLOR_BGRA2GRAY);
  } else {
    gray = image;
  }
  if (gray.depth() != CV_8U) gray.convertTo(gray, CV_8U);
  return gray;
}

}  // namespace detail

/// Chessboard corners in `image` (BGR or gray): cv::findChessboardCorners (adaptive threshold, normalised image,
/// fast check) refined by cv::cornerSubPix (30 iterations, eps 1e-4). The refinement's half window is
/// `subpix_half_window` px, or by default 40 % of the smallest corner spacing in the image, at most 11 (the default of
/// OpenCV's calibration sample) and at least 2: a fixed 11 px reaches the neighbouring corners on small boards and
/// spoils them (OpenCV's own sample result for left02.jpg has a per-view error of 1.2 px). nullopt when the whole
/// board is not found. A chessboard is symmetric under a half turn, so the corner order may flip between images:
/// fine for intrinsics; for a rig's extrinsics use a ChArUco board.
inline std::optional<calibration::BoardDetection> detectChessboard(const cv::Mat& image, const BoardSpec& spec,
                                                                   int subpix_half_window = 0) {
  check(spec.type == BoardType::Chessboard, "chessboard detection", "expected a chessboard spec");
  validateBoardSpec(spec);
  const cv::Mat gray = detail::grayImage(image);
  const cv::Size pattern(spec.cols, spec.rows);
  std::vector<cv::Point2f> corners;
  const int flags = cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK;
  if (!cv::findChessboardCorners(gray, pattern, corners, flags)) return std::nullopt;
  if (static_cast<int>(corners.size()) != spec.cols * spec.rows) return std::nullopt;
  double spacing = std::numeric_limits<double>::infinity();
  auto distance = [&](int a, int b) {
    const cv::Point2f d = corners[b] - corners[a];
    return std::hypot(double(d.x), double(d.y));
  };
  for (int r = 0; r < spec.rows; ++r) {
    for (int c = 0; c < spec.cols; ++c) {
      if (c + 1 < spec.cols) spacing = std::min(spacing, distance(r * spec.cols + c, r * spec.cols + c + 1));
      if (r + 1 < spec.rows) spacing = std::min(spacing, distance(r * spec.cols + c, (r + 1) * spec.cols + c));
    }
  }
  const int half_window =
      subpix_half_window > 0 ? subpix_half_window : std::clamp(static_cast<int>(0.4 * spacing), 2, 11);
  cv::cornerSubPix(gray, corners, cv::Size(half_window, half_window), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 1e-4));
  calibration::BoardDetection detection;
  const std::vector<Eigen::Vector3d> points = boardPoints(spec);
  for (int id = 0; id < static_cast<int>(corners.size()); ++id) {
    detection.point_ids.push_back(id);
    detection.points_in_board.push_back(points[id]);
    detection.pixels.emplace_back(corners[id].x, corners[id].y);
  }
  return detection;
}

/// ChArUco corners in `image` (BGR or gray): cv::aruco::detectMarkers, then cv::aruco::interpolateCornersCharuco
/// (local homographies from the markers, refined with cornerSubPix). Returns the corners found (a board may be seen
/// in part); nullopt when no corner is found.
inline std::optional<calibration::BoardDetection> detectCharuco(const cv::Mat& image, const BoardSpec& spec) {
  const cv::Ptr<cv::aruco::CharucoBoard> board = makeCharucoBoard(spec);
  cv::Mat gray = detail::grayImage(image);
  if (spec.inverted) {
    cv::Mat inverted;
    cv::bitwise_not(gray, inverted);
    gray = inverted;
  }
  std::vector<std::vector<cv::Point2f>> marker_corners;
  std::vector<int> marker_ids;
  const cv::Ptr<cv::aruco::DetectorParameters> parameters = cv::aruco::DetectorParameters::create();
  cv::aruco::detectMarkers(gray, board->dictionary, marker_corners, marker_ids, parameters);
  if (marker_ids.empty()) return std::nullopt;
  std::vector<cv::Point2f> corners;
  std::vector<int> ids;
  cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, gray, board, corners, ids);
  if (ids.empty()) return std::nullopt;
  // OpenCV 4.6 stops its own refinement early (cornerRefinementMinAccuracy 0.1 px) and leaves corners of sharp
  // images about half a pixel off. Refine each corner again, with a window that stays inside the white gap between
  // the corner and its four markers: a marker corner lies at (+-g, +-g) from the chessboard corner, so a half window
  // below g = (distance to the nearest marker corner) / sqrt(2) sees only the two squares that meet at the corner.
  const cv::TermCriteria criteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 0.001);
  for (cv::Point2f& corner : corners) {
    double nearest = std::numeric_limits<double>::infinity();
    for (const auto& marker : marker_corners) {
      for (const cv::Point2f& p : marker)
        nearest = std::min(nearest, std::hypot(double(p.x - corner.x), double(p.y - corner.y)));
    }
    const int half_window = std::min(10, static_cast<int>(std::floor(nearest / std::sqrt(2.0))) - 1);
    if (half_window < 2) continue;
    std::vector<cv::Point2f> refined = {corner};
    cv::cornerSubPix(gray, refined, cv::Size(half_window, half_window), cv::Size(-1, -1), criteria);
    if (std::hypot(double(refined[0].x - corner.x), double(refined[0].y - corner.y)) <= half_window)
      corner = refined[0];
  }
  calibration::BoardDetection detection;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const cv::Point3f& p = board->chessboardCorners[ids[i]];
    detection.point_ids.push_back(ids[i]);
    detection.points_in_board.emplace_back(p.x, p.y, p.z);
    detection.pixels.emplace_back(corners[i].x, corners[i].y);
  }
  return detection;
}

/// detectChessboard() or detectCharuco(), by spec.type.
inline std::optional<calibration::BoardDetection> detectBoard(const cv::Mat& image, const BoardSpec& spec) {
  return spec.type == BoardType::Chessboard ? detectChessboard(image, spec) : detectCharuco(image, spec);
}

// --- images and videos -----------------------------------------------------------------------------------------

/// Whether `path` names a video file by its extension (.mp4, .avi, .mov, .mkv, .m4v, .webm, .mpg, .mpeg).
inline bool isVideoFile(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  for (const char* e : {".mp4", ".avi", ".mov", ".mkv", ".m4v", ".webm", ".mpg", ".mpeg"})
    if (ext == e) return true;
  return false;
}

/// Whether `path` names an image file by its extension (.png, .jpg, .jpeg, .bmp, .tif, .tiff).
inline bool isImageFile(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  for (const char* e : {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff"})
    if (ext == e) return true;
  return false;
}

/// The image and video files of `glob_or_dir`, sorted by name: a folder (its image and video files), a single file,
/// or a wildcard pattern in the file name ("calib/left*.jpg", as cv::glob). Throws mmc::Error when nothing matches.
inline std::vector<std::string> listImageSources(const std::string& glob_or_dir) {
  namespace fs = std::filesystem;
  std::vector<std::string> files;
  if (fs::is_directory(glob_or_dir)) {
    for (const auto& entry : fs::directory_iterator(glob_or_dir)) {
      if (entry.is_regular_file() && (isImageFile(entry.path()) || isVideoFile(entry.path())))
        files.push_back(entry.path().string());
    }
  } else if (fs::is_regular_file(glob_or_dir)) {
    files.push_back(glob_or_dir);
  } else if (glob_or_dir.find_first_of("*?[") != std::string::npos) {
    std::vector<cv::String> matches;
    try {
      cv::glob(glob_or_dir, matches, false);
    } catch (const cv::Exception&) {
      matches.clear();  // e.g. the folder part does not exist: reported below
    }
    for (const cv::String& m : matches) {
      if (isImageFile(m) || isVideoFile(m)) files.push_back(m);
    }
  }
  std::sort(files.begin(), files.end());
  check(!files.empty(), glob_or_dir, "expected image or video files (a folder, a file or a pattern such as ",
        "'calib/*.png'), found none");
  return files;
}

/// Calls `visit(source, frame_index, image)` for every image of `sources`: an image file is one frame (index 0), a
/// video gives every `frame_step`-th frame with its index in the video. `visit` returns false to stop. Throws
/// mmc::Error naming a file that cannot be read.
inline void forEachFrame(
    const std::vector<std::string>& sources, int frame_step,
    const std::function<bool(const std::string& source, int frame_index, const cv::Mat& image)>& visit) {
  check(frame_step >= 1, "frames", "expected a frame step >= 1, got ", frame_step);
  for (const std::string& source : sources) {
    if (isVideoFile(source)) {
      cv::VideoCapture video(source);
      check(video.isOpened(), source, "cannot open the video");
      cv::Mat frame;
      for (int index = 0; video.read(frame); ++index) {
        if (index % frame_step != 0) continue;
        if (!visit(source, index, frame)) return;
      }
    } else {
      check(std::filesystem::is_regular_file(source), source, "no such image file");
      const cv::Mat image = cv::imread(source, cv::IMREAD_COLOR);
      check(!image.empty(), source, "cannot read the image");
      if (!visit(source, 0, image)) return;
    }
  }
}

// --- intrinsic calibration ---------------------------------------------------------------------------------------

/// Options of calibrateIntrinsics().
struct IntrinsicsOptions {
  std::string camera_name = "cam_0";
  /// Only k1: k2, k3 and the tangential terms fixed at zero (CALIB_FIX_K2 | CALIB_FIX_K3 | CALIB_ZERO_TANGENT_DIST;
  /// fisheye: k2..k4 fixed at zero). The camera is then a BrownConradyK1 camera.
  bool k1_only = false;
  /// fx / fy fixed at 1 (CALIB_FIX_ASPECT_RATIO). Not available with fisheye.
  bool fix_aspect_ratio = false;
  /// OpenCV's fisheye model (cv::fisheye::calibrate with CALIB_RECOMPUTE_EXTRINSIC | CALIB_FIX_SKEW).
  bool fisheye = false;
  /// Views with fewer board points are left out (a planar pose needs at least 4).
  int min_points_per_view = 6;
  /// At least this many views are needed.
  int min_views = 3;
};

/// The result of calibrateIntrinsics().
struct IntrinsicsResult {
  Camera camera;                                     ///< calibrated; camera_from_world is the identity
  double rms_px = 0.0;                               ///< total RMS over every point, with mmc's camera model
  double opencv_rms_px = 0.0;                        ///< the RMS OpenCV reports (the same up to rounding)
  std::vector<int> view_indices;                     ///< which input views were used (enough points)
  std::vector<double> view_rms_px;                   ///< per used view, with mmc's camera model
  std::vector<Eigen::Isometry3d> camera_from_board;  ///< per used view
};

/// Calibrates one camera's intrinsics from board detections in images of `width` x `height` pixels, with
/// cv::calibrateCamera (Brown-Conrady k1 k2 p1 p2 k3 or k1 only, optionally fixed aspect ratio) or
/// cv::fisheye::calibrate; the per-view and total errors are then measured with mmc's camera model. Throws mmc::Error
/// when too few views have enough points (e.g. the board was not found in any image), when options conflict, or
/// when OpenCV fails.
inline IntrinsicsResult calibrateIntrinsics(const std::vector<calibration::BoardDetection>& views, int width,
                                            int height, const IntrinsicsOptions& options = {}) {
  const std::string where = str("intrinsic calibration of '", options.camera_name, "'");
  check(width > 0 && height > 0, where, "expected a positive image size, got ", width, " x ", height);
  check(!(options.fisheye && options.fix_aspect_ratio), where,
        "the fisheye model cannot fix the aspect ratio (cv::fisheye has no such flag)");
  std::vector<int> used;
  for (std::size_t v = 0; v < views.size(); ++v) {
    calibration::validateBoardDetection(views[v], str(where, ": view ", v));
    if (static_cast<int>(views[v].size()) >= std::max(options.min_points_per_view, 4))
      used.push_back(static_cast<int>(v));
  }
  check(static_cast<int>(used.size()) >= options.min_views, where, "expected at least ", options.min_views,
        " views with ", std::max(options.min_points_per_view, 4), " or more board points, got ", used.size(), " of ",
        views.size(), views.empty() ? " (the board was not found in any image)" : "");

  const cv::Size size(width, height);
  std::vector<cv::Mat> rvecs, tvecs;
  cv::Mat K, D;
  double opencv_rms = 0.0;
  CameraModelKind kind = CameraModelKind::BrownConrady;
  try {
    if (options.fisheye) {
      std::vector<std::vector<cv::Point3d>> object_points;
      std::vector<std::vector<cv::Point2d>> image_points;
      for (int v : used) {
        object_points.emplace_back();
        image_points.emplace_back();
        for (std::size_t i = 0; i < views[v].size(); ++i) {
          const Eigen::Vector3d& p = views[v].points_in_board[i];
          object_points.back().emplace_back(p.x(), p.y(), p.z());
          image_points.back().emplace_back(views[v].pixels[i].x(), views[v].pixels[i].y());
        }
      }
      int flags = cv::fisheye::CALIB_RECOMPUTE_EXTRINSIC | cv::fisheye::CALIB_FIX_SKEW;
      if (options.k1_only) flags |= cv::fisheye::CALIB_FIX_K2 | cv::fisheye::CALIB_FIX_K3 | cv::fisheye::CALIB_FIX_K4;
      K = cv::Mat::eye(3, 3, CV_64F);
      D = cv::Mat::zeros(4, 1, CV_64F);
      opencv_rms =
          cv::fisheye::calibrate(object_points, image_points, size, K, D, rvecs, tvecs, flags,
                                 cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-12));
      kind = CameraModelKind::Fisheye;
    } else {
      std::vector<std::vector<cv::Point3f>> object_points;
      std::vector<std::vector<cv::Point2f>> image_points;
      for (int v : used) {
        object_points.emplace_back();
        image_points.emplace_back();
        for (std::size_t i = 0; i < views[v].size(); ++i) {
          const Eigen::Vector3d& p = views[v].points_in_board[i];
          object_points.back().emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()),
                                            static_cast<float>(p.z()));
          image_points.back().emplace_back(static_cast<float>(views[v].pixels[i].x()),
                                           static_cast<float>(views[v].pixels[i].y()));
        }
      }
      int flags = 0;
      if (options.fix_aspect_ratio) flags |= cv::CALIB_FIX_ASPECT_RATIO;  // ratio of the initial K: 1
      if (options.k1_only) flags |= cv::CALIB_FIX_K2 | cv::CALIB_FIX_K3 | cv::CALIB_ZERO_TANGENT_DIST;
      K = cv::Mat::eye(3, 3, CV_64F);
      D = cv::Mat::zeros(5, 1, CV_64F);
      opencv_rms = cv::calibrateCamera(object_points, image_points, size, K, D, rvecs, tvecs, flags);
      kind = options.k1_only ? CameraModelKind::BrownConradyK1 : CameraModelKind::BrownConrady;
    }
  } catch (const cv::Exception& e) {
    throw Error(where, str("OpenCV failed: ", e.what()));
  }
  check(cv::checkRange(K) && cv::checkRange(D), where, "OpenCV returned a non-finite calibration");

  std::vector<double> distortion;
  const int num_distortion = kind == CameraModelKind::BrownConradyK1 ? 1 : (kind == CameraModelKind::Fisheye ? 4 : 5);
  for (int i = 0; i < num_distortion; ++i) distortion.push_back(D.at<double>(i));
  const CameraIntrinsics intrinsics{K.at<double>(0, 0), K.at<double>(1, 1), K.at<double>(0, 2), K.at<double>(1, 2)};
  IntrinsicsResult result{Camera(options.camera_name, width, height, kind, intrinsics, distortion,
                                 Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero()),
                          0.0,
                          opencv_rms,
                          used,
                          {},
                          {}};
  double total_squared = 0.0;
  int total_points = 0;
  for (std::size_t k = 0; k < used.size(); ++k) {
    const cv::Mat r = rvecs[k].reshape(1, 3), t = tvecs[k].reshape(1, 3);
    cv::Mat r64, t64;
    r.convertTo(r64, CV_64F);
    t.convertTo(t64, CV_64F);
    Eigen::Isometry3d camera_from_board = Eigen::Isometry3d::Identity();
    camera_from_board.linear() =
        rotationFromRodrigues(Eigen::Vector3d(r64.at<double>(0), r64.at<double>(1), r64.at<double>(2)));
    camera_from_board.translation() = Eigen::Vector3d(t64.at<double>(0), t64.at<double>(1), t64.at<double>(2));
    const calibration::BoardDetection& view = views[used[k]];
    const double rms = calibration::boardViewRms(result.camera, camera_from_board, view);
    result.camera_from_board.push_back(camera_from_board);
    result.view_rms_px.push_back(rms);
    total_squared += rms * rms * static_cast<double>(view.size());
    total_points += static_cast<int>(view.size());
  }
  result.rms_px = std::sqrt(total_squared / total_points);
  return result;
}

}  // namespace mmc::opencv
