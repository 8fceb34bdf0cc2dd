// Board observations for calibration: the points of a calibration board (chessboard, ChArUco) one camera found in
// one image, their reprojection error, and their CSV file (caliscope's xy_<BOARD>.csv layout). Plain data (Eigen);
// the OpenCV adapter (mmc/opencv/boards.hpp) fills it and the calibration (mmc/calibration/extrinsics.hpp) consumes it.
#pragma once

#include <mmc/camera/camera.hpp>
#include <mmc/core/error.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <system_error>
#include <type_traits>
#include <utility>
#include <vector>

namespace mmc::calibration {

/// The board points one camera found in one image: their ids on the board, board coordinates (m, the board frame;
/// z = 0 on a planar board) and pixels (OpenCV convention). The three arrays have the same length.
struct BoardDetection {
  std::vector<int> point_ids;
  std::vector<Eigen::Vector3d> points_in_board;
  std::vector<Eigen::Vector2d> pixels;

  std::size_t size() const { return pixels.size(); }
  bool empty() const { return pixels.empty(); }
};

/// A board detection by camera `camera` (an index into the rig) at frame `frame` (a synchronised frame index: views
/// with the same frame saw the same board pose).
struct BoardView {
  int camera = 0;
  int frame = 0;
  BoardDetection board;
};

/// Throws mmc::Error (prefixed with `where`) unless the arrays of `detection` have one length and finite values.
inline void validateBoardDetection(const BoardDetection& detection, const std::string& where) {
  check(detection.point_ids.size() == detection.pixels.size() &&
            detection.points_in_board.size() == detection.pixels.size(),
        where, "expected as many point ids, board points and pixels, got ", detection.point_ids.size(), ", ",
        detection.points_in_board.size(), " and ", detection.pixels.size());
  for (std::size_t i = 0; i < detection.size(); ++i) {
    check(detection.pixels[i].allFinite() && detection.points_in_board[i].allFinite(), where, "point ",
          detection.point_ids[i], ": expected a finite pixel and board point, got [", detection.pixels[i].transpose(),
          "] and [", detection.points_in_board[i].transpose(), "]");
  }
}

/// Root mean square of the pixel errors of `detection` seen by `camera` with the board at camera_from_board (px).
/// Points behind the camera count as missing; NaN when none projects.
inline double boardViewRms(const Camera& camera, const Eigen::Isometry3d& camera_from_board,
                           const BoardDetection& detection) {
  const Eigen::Isometry3d world_from_board = camera.cameraFromWorld().inverse() * camera_from_board;
  double sum = 0.0;
  int count = 0;
  for (std::size_t i = 0; i < detection.size(); ++i) {
    Eigen::Vector2d uv;
    if (!camera.project(Eigen::Vector3d(world_from_board * detection.points_in_board[i]), uv)) continue;
    sum += (uv - detection.pixels[i]).squaredNorm();
    ++count;
  }
  return count > 0 ? std::sqrt(sum / count) : std::numeric_limits<double>::quiet_NaN();
}

namespace detail {

inline std::vector<std::string> splitCsvLine(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) {
    const auto first = cell.find_first_not_of(" \t\r");
    const auto last = cell.find_last_not_of(" \t\r");
    cells.push_back(first == std::string::npos ? std::string() : cell.substr(first, last - first + 1));
  }
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}

template <typename Number>
Number parseCsvNumber(const std::string& text, const std::string& where, const std::string& column) {
  Number value{};
  const char* begin = text.data();
  const char* end = text.data() + text.size();
  if (begin != end && *begin == '+') ++begin;
  const auto [ptr, ec] = std::from_chars(begin, end, value);
  check(ec == std::errc() && ptr == end && !text.empty(), where, "column '", column, "': expected ",
        std::is_integral<Number>::value ? "an integer" : "a number", ", got '", text, "'");
  return value;
}

}  // namespace detail

/// Reads board views from a CSV file with a header row, in caliscope's xy_<BOARD>.csv layout: one row per board point
/// seen by one camera in one frame, with the columns sync_index (the frame), cam_id (the camera id), keypoint_id (the
/// board point id), img_loc_x, img_loc_y (pixels) and obj_loc_x, obj_loc_y and optionally obj_loc_z (board
/// coordinates, m; caliscope's older xy.csv calls them board_loc_x, board_loc_y). Other columns are ignored. The
/// views are ordered by frame, then cam_id; their `camera` is the file's cam_id. Throws mmc::Error naming the file,
/// the line and the column.
inline std::vector<BoardView> readBoardViewsCsv(const std::filesystem::path& file) {
  const std::string name = file.string();
  std::ifstream in(file);
  check(in.good(), name, "cannot open the file");
  std::string line;
  check(static_cast<bool>(std::getline(in, line)), name, "expected a header row, the file is empty");
  const std::vector<std::string> header = detail::splitCsvLine(line);
  auto column = [&](std::initializer_list<const char*> names, bool required) -> int {
    for (const char* n : names) {
      const auto it = std::find(header.begin(), header.end(), n);
      if (it != header.end()) return static_cast<int>(it - header.begin());
    }
    check(!required, name, "line 1: expected a column '", *names.begin(), "' in the header (sync_index, cam_id, ",
          "keypoint_id, img_loc_x, img_loc_y, obj_loc_x, obj_loc_y[, obj_loc_z])");
    return -1;
  };
  const int frame_column = column({"sync_index"}, true);
  const int camera_column = column({"cam_id"}, true);
  const int id_column = column({"keypoint_id"}, true);
  const int u_column = column({"img_loc_x"}, true);
  const int v_column = column({"img_loc_y"}, true);
  const int x_column = column({"obj_loc_x", "board_loc_x"}, true);
  const int y_column = column({"obj_loc_y", "board_loc_y"}, true);
  const int z_column = column({"obj_loc_z", "board_loc_z"}, false);
  std::map<std::pair<int, int>, BoardView> views;  // (frame, camera) -> view
  for (int line_number = 2; std::getline(in, line); ++line_number) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::vector<std::string> cells = detail::splitCsvLine(line);
    const std::string where = str(name, ": line ", line_number);
    check(cells.size() >= header.size(), where, "expected ", header.size(), " columns, got ", cells.size());
    auto number = [&](int c) { return detail::parseCsvNumber<double>(cells[c], where, header[c]); };
    const int frame = detail::parseCsvNumber<int>(cells[frame_column], where, header[frame_column]);
    const int camera = detail::parseCsvNumber<int>(cells[camera_column], where, header[camera_column]);
    BoardView& view = views[{frame, camera}];
    view.frame = frame;
    view.camera = camera;
    view.board.point_ids.push_back(detail::parseCsvNumber<int>(cells[id_column], where, header[id_column]));
    view.board.pixels.emplace_back(number(u_column), number(v_column));
    view.board.points_in_board.emplace_back(number(x_column), number(y_column), z_column >= 0 ? number(z_column) : 0.0);
    check(view.board.pixels.back().allFinite() && view.board.points_in_board.back().allFinite(), where,
          "expected finite pixel and board coordinates");
  }
  std::vector<BoardView> result;
  for (auto& entry : views) result.push_back(std::move(entry.second));
  return result;
}

/// The index in `rig` of a board-view file's cam_id: the camera named "cam_<cam_id>" when the rig has one (anipose
/// and caliscope name their cameras so), else the cam_id-th camera. Throws mmc::Error naming `file` when it is
/// neither.
inline int cameraIndexOfId(const CameraRig& rig, int cam_id, const std::string& file) {
  if (const auto index = rig.indexOf("cam_" + std::to_string(cam_id))) return static_cast<int>(*index);
  check(cam_id >= 0 && cam_id < static_cast<int>(rig.size()), file, "cam_id ", cam_id,
        " is neither a camera named 'cam_", cam_id, "' nor an index into the calibration's ", rig.size(), " cameras");
  return cam_id;
}

/// readBoardViewsCsv() with each view's `camera` turned from the file's cam_id into its index in `rig`
/// (cameraIndexOfId()), ready for calibrateExtrinsics(rig, ...). Throws mmc::Error naming the file.
inline std::vector<BoardView> readBoardViewsCsv(const std::filesystem::path& file, const CameraRig& rig) {
  std::vector<BoardView> views = readBoardViewsCsv(file);
  for (BoardView& view : views) view.camera = cameraIndexOfId(rig, view.camera, file.string());
  return views;
}

/// The CSV text of `views` in the layout readBoardViewsCsv() reads (caliscope's xy_<BOARD>.csv: sync_index, cam_id,
/// object_id = 0, keypoint_id, img_loc_x, img_loc_y, obj_loc_x, obj_loc_y, obj_loc_z), with cam_id = view.camera.
inline std::string boardViewsCsvString(const std::vector<BoardView>& views) {
  std::ostringstream out;
  out.precision(17);
  out << "sync_index,cam_id,object_id,keypoint_id,img_loc_x,img_loc_y,obj_loc_x,obj_loc_y,obj_loc_z\n";
  for (const BoardView& view : views) {
    validateBoardDetection(view.board, str("board views CSV: camera ", view.camera, " frame ", view.frame));
    for (std::size_t i = 0; i < view.board.size(); ++i) {
      const Eigen::Vector2d& uv = view.board.pixels[i];
      const Eigen::Vector3d& p = view.board.points_in_board[i];
      out << view.frame << "," << view.camera << ",0," << view.board.point_ids[i] << "," << uv.x() << "," << uv.y()
          << "," << p.x() << "," << p.y() << "," << p.z() << "\n";
    }
  }
  return out.str();
}

}  // namespace mmc::calibration
