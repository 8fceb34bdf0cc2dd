// Board detection over a camera's images or video (the views of an intrinsic calibration) and over a rig's folders
// of synchronised images or videos (the board views of an extrinsic calibration), with OpenCV.
#pragma once

#include <mmc/calibration/board.hpp>
#include <mmc/camera/camera.hpp>
#include <mmc/core/error.hpp>
#include <mmc/opencv/boards.hpp>

#include <opencv2/core.hpp>

#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace mmc::opencv {

/// A frame's label for tables: the file name, plus ":<frame index>" for a video (left01.jpg, cam_0.mp4:120).
inline std::string frameLabel(const std::string& source, int frame_index) {
  std::string label = std::filesystem::path(source).filename().string();
  if (isVideoFile(source)) label += ":" + std::to_string(frame_index);
  return label;
}

/// Options of detectBoardInFrames().
struct BoardFramesOptions {
  int frame_step = 1;  ///< videos: every frame_step-th frame (forEachFrame())
  /// The image size every frame must have (px): the camera's, when both are positive; otherwise the first frame's.
  int width = 0, height = 0;
  /// The camera's name, for messages ("" when unknown).
  std::string camera;
  /// Called after each frame with the frames read and the boards found so far (e.g. to report progress).
  std::function<void(int frames_read, int boards_found)> progress;
};

/// The boards detectBoardInFrames() found in one camera's frames.
struct BoardFrames {
  int width = 0, height = 0;  ///< the size of every frame (px)
  int frames_read = 0;
  /// One entry per frame in which the board was found, in reading order.
  std::vector<calibration::BoardDetection> detections;
  /// Per detection, its synchronised frame: the frame index in a video, the image's position among the frames read
  /// (0, 1, ...) for image files, so that the k-th image of every camera of a rig is one moment.
  std::vector<int> frames;
  std::vector<std::string> labels;  ///< per detection, frameLabel()
};

/// Detects the board `spec` (detectBoard()) in every frame of `sources` (images and videos, read with
/// forEachFrame()), the views of one camera. Every frame must have one size (options.width x height when given).
/// Throws mmc::Error naming the file and frame whose size differs, or a file that cannot be read. Finding the board
/// in no frame is not an error here (see BoardFrames::frames_read).
inline BoardFrames detectBoardInFrames(const std::vector<std::string>& sources, const BoardSpec& spec,
                                       const BoardFramesOptions& options = {}) {
  validateBoardSpec(spec);
  const bool sized = options.width > 0 && options.height > 0;
  const std::string camera = options.camera.empty() ? "" : " of camera '" + options.camera + "'";
  BoardFrames result;
  std::string first_frame;
  forEachFrame(sources, options.frame_step, [&](const std::string& source, int index, const cv::Mat& image) {
    const std::string where = isVideoFile(source) ? str(source, ": frame ", index) : source;
    if (result.frames_read == 0) {
      result.width = sized ? options.width : image.cols;
      result.height = sized ? options.height : image.rows;
      first_frame = where;
    }
    if (sized)
      check(image.cols == result.width && image.rows == result.height, where, "image size ", image.cols, " x ",
            image.rows, " differs from the size", camera, " (", result.width, " x ", result.height, ")");
    else
      check(image.cols == result.width && image.rows == result.height, where, "image size ", image.cols, " x ",
            image.rows, " differs from ", result.width, " x ", result.height, " of ", first_frame,
            " (the frames of one camera)");
    const int frame = isVideoFile(source) ? index : result.frames_read;
    ++result.frames_read;
    if (auto detection = detectBoard(image, spec)) {
      result.detections.push_back(std::move(*detection));
      result.frames.push_back(frame);
      result.labels.push_back(frameLabel(source, index));
    }
    if (options.progress) options.progress(result.frames_read, static_cast<int>(result.detections.size()));
    return true;
  });
  return result;
}

/// The images or video of camera `name` in `folder`: a subfolder `name` (its images and videos, in name order:
/// listImageSources()), or else a video file in `folder` whose name without extension is `name` (cam_0.mp4). Throws
/// mmc::Error naming the folder and the camera when there is neither.
inline std::vector<std::string> cameraSources(const std::filesystem::path& folder, const std::string& name) {
  namespace fs = std::filesystem;
  const fs::path sub = folder / name;
  if (fs::is_directory(sub)) return listImageSources(sub.string());
  if (fs::is_directory(folder)) {
    for (const auto& entry : fs::directory_iterator(folder)) {
      if (entry.is_regular_file() && entry.path().stem() == name && isVideoFile(entry.path()))
        return {entry.path().string()};
    }
  }
  throw Error(folder.string(), str("camera '", name, "': expected a folder '", name, "/' of images or a video, or a ",
                                   "video '", name, ".mp4' (or .avi, .mov, .mkv)"));
}

/// How many frames of one camera detectRigBoardViews() read and in how many it found the board.
struct CameraBoardCount {
  std::string camera;
  int frames_read = 0;
  int boards_found = 0;
};

/// Options of detectRigBoardViews().
struct RigBoardViewsOptions {
  int frame_step = 1;  ///< videos: every frame_step-th frame
  /// Called after each camera, in rig order (e.g. to report progress).
  std::function<void(const CameraBoardCount&)> camera_done;
};

/// What detectRigBoardViews() found: the board views (camera = index in the rig, frame = synchronised frame; by
/// camera, then frame) and the counts per camera, in rig order.
struct RigBoardViews {
  std::vector<calibration::BoardView> views;
  std::vector<CameraBoardCount> cameras;
};

/// The board views of an extrinsic calibration from a folder of synchronised recordings: for each camera of `rig`,
/// its images or video in `folder` (cameraSources()), the board found in each frame (detectBoardInFrames(), frames of
/// the camera's size). The k-th image of every camera, or frame k of every video, is taken to be one moment. Throws
/// mmc::Error naming the folder and camera without recordings, the file and frame of a wrong size, or a file that
/// cannot be read. A camera that never sees the board is counted, not an error (calibrateExtrinsics() reports it).
inline RigBoardViews detectRigBoardViews(const CameraRig& rig, const std::filesystem::path& folder,
                                         const BoardSpec& spec, const RigBoardViewsOptions& options = {}) {
  validateBoardSpec(spec);
  RigBoardViews result;
  for (std::size_t c = 0; c < rig.size(); ++c) {
    const Camera& camera = rig[c];
    BoardFramesOptions frame_options;
    frame_options.frame_step = options.frame_step;
    frame_options.width = camera.width();
    frame_options.height = camera.height();
    frame_options.camera = camera.name();
    BoardFrames found = detectBoardInFrames(cameraSources(folder, camera.name()), spec, frame_options);
    for (std::size_t k = 0; k < found.detections.size(); ++k)
      result.views.push_back({static_cast<int>(c), found.frames[k], std::move(found.detections[k])});
    result.cameras.push_back({camera.name(), found.frames_read, static_cast<int>(found.detections.size())});
    if (options.camera_done) options.camera_done(result.cameras.back());
  }
  return result;
}

}  // namespace mmc::opencv
