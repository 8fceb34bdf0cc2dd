// OpenPose JSON keypoint files: one file per frame per camera, read into PeopleDetections and written back.
//
// The format (OpenPose's `--write_json`, also written by Pose2Sim, RTMLib and others):
//   {"version": 1.3, "people": [{"person_id": [-1], "pose_keypoints_2d": [u0, v0, c0, u1, v1, c1, ...], ...}]}
// `pose_keypoints_2d` holds K (u, v, confidence) triples in pixels, K being the keypoint count of the model
// (BODY_25B: 25). OpenPose writes 0, 0, 0 for a keypoint it did not detect; mmc reads that as (NaN, NaN, 0), the
// missing value of Detections, and writes missing keypoints back as 0, 0, 0. Other keys are ignored on reading.
//
// A session is a folder per camera with a file per frame. The frame number is the last run of digits in the file
// name (after dropping ".json" and a "_keypoints" suffix): OpenPose's `cam01_000000000123_keypoints.json`, Pose2Sim's
// demo `cam01.0123.json` and `Static_cam_01.00123.json` all give 123. Frames are aligned across cameras by that
// number; a camera without a file for a frame has no people in that frame.
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/core/keypoint_set.hpp>
#include <mmc/core/types.hpp>
#include <mmc/io/atomic_file.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

namespace mmc::io {

/// One OpenPose JSON file of a camera and the frame number its name carries.
struct OpenPoseFrameFile {
  long long frame = 0;
  std::filesystem::path file;
};

namespace detail {

/// The last run of decimal digits in `name`, or -1 when there is none (or it does not fit a long long).
inline long long lastNumberIn(const std::string& name) {
  std::size_t end = name.size();
  while (end > 0 && !std::isdigit(static_cast<unsigned char>(name[end - 1]))) --end;
  if (end == 0) return -1;
  std::size_t begin = end;
  while (begin > 0 && std::isdigit(static_cast<unsigned char>(name[begin - 1]))) --begin;
  long long value = 0;
  for (std::size_t i = begin; i < end; ++i) {
    const int digit = name[i] - '0';
    if (value > (std::numeric_limits<long long>::max() - digit) / 10) return -1;
    value = value * 10 + digit;
  }
  return value;
}

/// "Natural" order of names: runs of digits compare as numbers, so "cam2" < "cam10"; otherwise byte order.
inline bool naturalLess(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    const bool digit_a = std::isdigit(static_cast<unsigned char>(a[i])) != 0;
    const bool digit_b = std::isdigit(static_cast<unsigned char>(b[j])) != 0;
    if (digit_a && digit_b) {
      std::size_t end_a = i, end_b = j;
      while (end_a < a.size() && std::isdigit(static_cast<unsigned char>(a[end_a]))) ++end_a;
      while (end_b < b.size() && std::isdigit(static_cast<unsigned char>(b[end_b]))) ++end_b;
      std::size_t start_a = i, start_b = j;  // skip leading zeros, then compare by length and digits
      while (start_a + 1 < end_a && a[start_a] == '0') ++start_a;
      while (start_b + 1 < end_b && b[start_b] == '0') ++start_b;
      if (end_a - start_a != end_b - start_b) return end_a - start_a < end_b - start_b;
      const int order = a.compare(start_a, end_a - start_a, b, start_b, end_b - start_b);
      if (order != 0) return order < 0;
      i = end_a;
      j = end_b;
    } else {
      if (a[i] != b[j]) return static_cast<unsigned char>(a[i]) < static_cast<unsigned char>(b[j]);
      ++i;
      ++j;
    }
  }
  if (a.size() - i != b.size() - j) return a.size() - i < b.size() - j;
  return a < b;
}

inline bool hasJsonFiles(const std::filesystem::path& folder) {
  std::error_code ec;
  for (std::filesystem::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->path().extension() == ".json" && it->is_regular_file(ec)) return true;
  }
  return false;
}

inline std::string readWholeFile(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  check(in.is_open(), file.string(), "cannot open the file");
  std::ostringstream contents;
  contents << in.rdbuf();
  check(!in.bad(), file.string(), "cannot read the file");
  return contents.str();
}

}  // namespace detail

/// The frame number an OpenPose file name carries: the last run of digits of the name without ".json" and a
/// "_keypoints" suffix (`cam01_000000000123_keypoints.json` -> 123, `cam01.0123.json` -> 123). Throws mmc::Error
/// naming the file when the name has no number.
inline long long openPoseFrameNumber(const std::filesystem::path& file) {
  std::string stem = file.filename().string();
  if (stem.size() > 5 && stem.compare(stem.size() - 5, 5, ".json") == 0) stem.resize(stem.size() - 5);
  const std::string suffix = "_keypoints";
  if (stem.size() > suffix.size() && stem.compare(stem.size() - suffix.size(), suffix.size(), suffix) == 0)
    stem.resize(stem.size() - suffix.size());
  const long long frame = detail::lastNumberIn(stem);
  check(frame >= 0, file.string(), "the file name carries no frame number (expected e.g. ",
        "'cam01_000000000123_keypoints.json')");
  return frame;
}

/// Orders OpenPose files by the frame number in their names (see openPoseFrameNumber()). Two files with the same
/// number are an error naming both.
inline std::vector<OpenPoseFrameFile> orderOpenPoseFiles(const std::vector<std::filesystem::path>& files) {
  std::vector<OpenPoseFrameFile> frames;
  frames.reserve(files.size());
  for (const auto& file : files) frames.push_back({openPoseFrameNumber(file), file});
  std::sort(frames.begin(), frames.end(),
            [](const OpenPoseFrameFile& a, const OpenPoseFrameFile& b) { return a.frame < b.frame; });
  for (std::size_t i = 1; i < frames.size(); ++i) {
    check(frames[i].frame != frames[i - 1].frame, frames[i].file.string(), "frame number ", frames[i].frame,
          " is also the frame of ", frames[i - 1].file.string());
  }
  return frames;
}

/// The `*.json` files of one camera folder, ordered by frame number. Throws mmc::Error naming the folder when it
/// cannot be read or holds no JSON file.
inline std::vector<OpenPoseFrameFile> listOpenPoseFiles(const std::filesystem::path& camera_folder) {
  const std::string where = camera_folder.string();
  std::error_code ec;
  check(std::filesystem::is_directory(camera_folder, ec), where, "not a folder (expected a folder of OpenPose ",
        "JSON files, one per frame)");
  std::vector<std::filesystem::path> files;
  for (std::filesystem::directory_iterator it(camera_folder, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->path().extension() == ".json" && it->is_regular_file(ec)) files.push_back(it->path());
  }
  check(!ec, where, "cannot list the folder: ", ec.message());
  check(!files.empty(), where, "no .json files (expected OpenPose JSON files, one per frame)");
  return orderOpenPoseFiles(files);
}

/// The camera folders of a session, in natural name order ("cam2" before "cam10"): `root` itself when it holds
/// JSON files; else its subfolders that hold JSON files (e.g. Pose2Sim's `pose/cam01_json`); else those of
/// `root/pose` and then `root/pose-associated` (a Pose2Sim trial folder). Throws mmc::Error naming `root` when
/// none is found.
inline std::vector<std::filesystem::path> findOpenPoseCameraFolders(const std::filesystem::path& root) {
  const std::string where = root.string();
  std::error_code ec;
  check(std::filesystem::is_directory(root, ec), where, "not a folder (expected a session folder with a folder of ",
        "OpenPose JSON files per camera)");
  if (detail::hasJsonFiles(root)) return {root};
  for (const std::filesystem::path& candidate : {root, root / "pose", root / "pose-associated"}) {
    if (!std::filesystem::is_directory(candidate, ec)) continue;
    std::vector<std::filesystem::path> cameras;
    for (std::filesystem::directory_iterator it(candidate, ec), end; !ec && it != end; it.increment(ec)) {
      if (it->is_directory(ec) && detail::hasJsonFiles(it->path())) cameras.push_back(it->path());
    }
    if (cameras.empty()) continue;
    std::sort(cameras.begin(), cameras.end(), [](const std::filesystem::path& a, const std::filesystem::path& b) {
      return detail::naturalLess(a.filename().string(), b.filename().string());
    });
    return cameras;
  }
  throw Error(where, "no camera folders of OpenPose JSON files found in it, nor in its 'pose' or "
                     "'pose-associated' folder");
}

/// A camera's name from its folder: the folder name without a trailing "_json" ("cam01_json" -> "cam01").
inline std::string openPoseCameraName(const std::filesystem::path& camera_folder) {
  std::filesystem::path folder = camera_folder;
  if (folder.filename().empty()) folder = folder.parent_path();  // "cam01_json/"
  std::string name = folder.filename().string();
  const std::string suffix = "_json";
  if (name.size() > suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
    name.resize(name.size() - suffix.size());
  return name;
}

/// Parses the text of one OpenPose JSON file: every person of `people`, each keypoints x (u, v, confidence) in
/// pixels, with OpenPose's 0, 0, 0 turned into (NaN, NaN, 0) (a JSON null reads as NaN). `where` names the file in
/// errors. Throws mmc::Error for malformed JSON (with the parser's byte position), a missing `people` array, a
/// non-number, or a keypoint count other than `keypoints.size()` (naming the person and both counts).
inline std::vector<PeopleDetections::Person> parseOpenPoseJson(const std::string& text, const KeypointSet& keypoints,
                                                               const std::string& where) {
  nlohmann::json root;
  try {
    root = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& error) {
    throw Error(where, str("malformed JSON at byte ", error.byte, " of ", text.size(), ": ", error.what()));
  } catch (const nlohmann::json::exception& error) {  // e.g. out_of_range for a number beyond a double (1e400)
    throw Error(where, str("invalid JSON: ", error.what()));
  }
  check(root.is_object(), where, "expected a JSON object with a 'people' array, got a JSON ", root.type_name());
  const auto people_it = root.find("people");
  check(people_it != root.end() && people_it->is_array(), where, "expected a 'people' array");
  const int expected = keypoints.size();
  std::vector<PeopleDetections::Person> people;
  people.reserve(people_it->size());
  for (std::size_t p = 0; p < people_it->size(); ++p) {
    const nlohmann::json& person = (*people_it)[p];
    const std::string element = str("people[", p, "]");
    check(person.is_object(), where, element, ": expected an object, got a JSON ", person.type_name());
    const auto pose_it = person.find("pose_keypoints_2d");
    check(pose_it != person.end() && pose_it->is_array(), where, element, ": expected a 'pose_keypoints_2d' array");
    const nlohmann::json& pose = *pose_it;
    check(pose.size() % 3 == 0, where, element, ".pose_keypoints_2d: ", pose.size(),
          " numbers, not a multiple of 3 (u, v, confidence triples)");
    const int found = static_cast<int>(pose.size() / 3);
    check(found == expected, where, "person ", p, ": ", found, " keypoints, but the keypoint set ", keypoints.name,
          " has ", expected);
    PeopleDetections::Person keypoints_uvc(expected, 3);
    for (int k = 0; k < expected; ++k) {
      for (int j = 0; j < 3; ++j) {
        const nlohmann::json& value = pose[static_cast<std::size_t>(3 * k + j)];
        if (value.is_null()) {
          keypoints_uvc(k, j) = std::numeric_limits<double>::quiet_NaN();
        } else {
          check(value.is_number(), where, element, ".pose_keypoints_2d[", 3 * k + j, "]: expected a number, got a JSON ",
                value.type_name());
          keypoints_uvc(k, j) = value.get<double>();
        }
      }
      const bool undetected = keypoints_uvc(k, 0) == 0.0 && keypoints_uvc(k, 1) == 0.0 && keypoints_uvc(k, 2) == 0.0;
      if (undetected || std::isnan(keypoints_uvc(k, 0)) || std::isnan(keypoints_uvc(k, 1))) {
        keypoints_uvc(k, 0) = keypoints_uvc(k, 1) = Detections::kMissing;
        keypoints_uvc(k, 2) = 0.0;
      } else if (std::isnan(keypoints_uvc(k, 2))) {
        keypoints_uvc(k, 2) = 0.0;
      }
    }
    people.push_back(std::move(keypoints_uvc));
  }
  return people;
}

/// Reads one OpenPose JSON file (see parseOpenPoseJson()). Throws mmc::Error naming the file.
inline std::vector<PeopleDetections::Person> readOpenPoseFrame(const std::filesystem::path& file,
                                                               const KeypointSet& keypoints) {
  return parseOpenPoseJson(detail::readWholeFile(file), keypoints, file.string());
}

/// Reads cameras given as lists of frame files (see orderOpenPoseFiles()) into PeopleDetections, aligning frames by
/// number: frame f of the result is frame number `first + f`, from the smallest to the largest number of any camera;
/// a camera without a file for a number has no people there. `first_frame_number`, when given, receives `first`.
inline PeopleDetections readOpenPoseCameras(const std::vector<std::string>& camera_names,
                                            const std::vector<std::vector<OpenPoseFrameFile>>& camera_files,
                                            const KeypointSet& keypoints, double fps,
                                            long long* first_frame_number = nullptr) {
  check(camera_names.size() == camera_files.size(), "readOpenPoseCameras", camera_names.size(), " camera names for ",
        camera_files.size(), " cameras");
  check(!camera_names.empty(), "readOpenPoseCameras", "no cameras");
  check(std::isfinite(fps) && fps > 0.0, "readOpenPoseCameras", "fps must be positive, got ", fps);
  long long first = std::numeric_limits<long long>::max();
  long long last = std::numeric_limits<long long>::min();
  for (const auto& files : camera_files) {
    for (const auto& frame : files) {
      first = std::min(first, frame.frame);
      last = std::max(last, frame.frame);
    }
  }
  PeopleDetections detections;
  detections.camera_names = camera_names;
  detections.keypoint_names = keypoints.names;
  detections.fps = fps;
  if (first > last) {  // no files at all
    if (first_frame_number != nullptr) *first_frame_number = 0;
    return detections;
  }
  check(last - first < (1LL << 31), "readOpenPoseCameras", "frame numbers ", first, " to ", last,
        " span too many frames");
  const std::size_t num_frames = static_cast<std::size_t>(last - first + 1);
  detections.people.assign(num_frames, std::vector<std::vector<PeopleDetections::Person>>(camera_names.size()));
  for (std::size_t c = 0; c < camera_files.size(); ++c) {
    for (const auto& frame : camera_files[c]) {
      detections.people[static_cast<std::size_t>(frame.frame - first)][c] = readOpenPoseFrame(frame.file, keypoints);
    }
  }
  if (first_frame_number != nullptr) *first_frame_number = first;
  return detections;
}

/// Reads an OpenPose session: `root_or_camera_folders` is either one folder (a session, a Pose2Sim trial or its
/// `pose` folder, or a single camera folder; see findOpenPoseCameraFolders()) or several camera folders, one per
/// camera in that order. Camera names come from the folder names (openPoseCameraName()); every person of every frame
/// is kept. Frames are aligned by the numbers in the file names (see readOpenPoseCameras()). Throws mmc::Error naming
/// the folder or file at fault.
inline PeopleDetections readOpenPoseSession(const std::vector<std::filesystem::path>& root_or_camera_folders,
                                            const KeypointSet& keypoints, double fps,
                                            long long* first_frame_number = nullptr) {
  check(!root_or_camera_folders.empty(), "readOpenPoseSession", "no folders given");
  const std::vector<std::filesystem::path> folders = root_or_camera_folders.size() == 1
                                                         ? findOpenPoseCameraFolders(root_or_camera_folders.front())
                                                         : root_or_camera_folders;
  std::vector<std::string> names;
  std::vector<std::vector<OpenPoseFrameFile>> files;
  for (const auto& folder : folders) {
    names.push_back(openPoseCameraName(folder));
    files.push_back(listOpenPoseFiles(folder));
  }
  return readOpenPoseCameras(names, files, keypoints, fps, first_frame_number);
}

inline PeopleDetections readOpenPoseSession(const std::filesystem::path& root, const KeypointSet& keypoints,
                                            double fps, long long* first_frame_number = nullptr) {
  return readOpenPoseSession(std::vector<std::filesystem::path>{root}, keypoints, fps, first_frame_number);
}

/// The OpenPose JSON text of one frame: `people`, each keypoints x (u, v, confidence) in pixels, with OpenPose's
/// keys in OpenPose's order (`version` 1.3, `person_id` [-1], the empty face, hand and 3D arrays). A keypoint whose
/// u or v is not finite is written as OpenPose's 0, 0, 0 (undetected); a non-finite confidence as 0. Numbers are
/// written in the shortest form that reads back exactly.
inline std::string openPoseJsonString(const std::vector<PeopleDetections::Person>& people) {
  nlohmann::ordered_json root;
  root["version"] = 1.3;
  root["people"] = nlohmann::ordered_json::array();
  for (const auto& person : people) {
    nlohmann::ordered_json entry;
    entry["person_id"] = {-1};
    nlohmann::ordered_json pose = nlohmann::ordered_json::array();
    for (Eigen::Index k = 0; k < person.rows(); ++k) {
      const bool missing = !std::isfinite(person(k, 0)) || !std::isfinite(person(k, 1));
      pose.push_back(missing ? 0.0 : person(k, 0));
      pose.push_back(missing ? 0.0 : person(k, 1));
      pose.push_back(missing || !std::isfinite(person(k, 2)) ? 0.0 : person(k, 2));
    }
    entry["pose_keypoints_2d"] = std::move(pose);
    for (const char* empty : {"face_keypoints_2d", "hand_left_keypoints_2d", "hand_right_keypoints_2d",
                              "pose_keypoints_3d", "face_keypoints_3d", "hand_left_keypoints_3d",
                              "hand_right_keypoints_3d"}) {
      entry[empty] = nlohmann::ordered_json::array();
    }
    root["people"].push_back(std::move(entry));
  }
  return root.dump();
}

/// Writes one OpenPose JSON file (see openPoseJsonString()) atomically (writeFileAtomically()).
inline void writeOpenPoseFrame(const std::filesystem::path& file, const std::vector<PeopleDetections::Person>& people) {
  writeFileAtomically(file, openPoseJsonString(people));
}

/// The file name OpenPose gives a frame: `<camera>_<frame number, 12 digits>_keypoints.json`.
inline std::string openPoseFileName(const std::string& camera, long long frame_number) {
  std::string digits = std::to_string(frame_number);
  if (digits.size() < 12) digits.insert(0, 12 - digits.size(), '0');
  return camera + "_" + digits + "_keypoints.json";
}

/// Writes a session as OpenPose does, one file per frame per camera: `folder/<camera>_json/<openPoseFileName()>`,
/// frame f numbered `first_frame_number + f`. Creates the folders; each file is written atomically. A frame with
/// no people gets a file with an empty `people` array. Throws mmc::Error naming the file at fault.
inline void writeOpenPoseSession(const std::filesystem::path& folder, const PeopleDetections& detections,
                                 long long first_frame_number = 0) {
  for (int c = 0; c < detections.numCameras(); ++c) {
    const std::string& camera = detections.camera_names[static_cast<std::size_t>(c)];
    const std::filesystem::path camera_folder = folder / (camera + "_json");
    std::error_code ec;
    std::filesystem::create_directories(camera_folder, ec);
    check(!ec, camera_folder.string(), "cannot create the folder: ", ec.message());
    for (int f = 0; f < detections.frames(); ++f) {
      const auto& frame = detections.people[static_cast<std::size_t>(f)];
      check(frame.size() == detections.camera_names.size(), "writeOpenPoseSession",
            str("frame ", f, " has ", frame.size(), " cameras, expected ", detections.camera_names.size()));
      writeOpenPoseFrame(camera_folder / openPoseFileName(camera, first_frame_number + f),
                         frame[static_cast<std::size_t>(c)]);
    }
  }
}

/// Writes Detections of one person as an OpenPose session (see the overload above): one person per frame and
/// camera, none where all its keypoints are missing.
inline void writeOpenPoseSession(const std::filesystem::path& folder, const Detections& detections,
                                 long long first_frame_number = 0) {
  PeopleDetections people;
  people.camera_names = detections.camera_names;
  people.keypoint_names = detections.keypoint_names;
  people.fps = detections.fps;
  people.people.resize(static_cast<std::size_t>(detections.frames));
  for (int f = 0; f < detections.frames; ++f) {
    auto& frame = people.people[static_cast<std::size_t>(f)];
    frame.resize(static_cast<std::size_t>(detections.numCameras()));
    for (int c = 0; c < detections.numCameras(); ++c) {
      const auto view = detections.view(f, c);
      bool any = false;
      for (Eigen::Index k = 0; k < view.rows(); ++k) any = any || (std::isfinite(view(k, 0)) && std::isfinite(view(k, 1)));
      if (any) frame[static_cast<std::size_t>(c)].emplace_back(view);
    }
  }
  writeOpenPoseSession(folder, people, first_frame_number);
}

}  // namespace mmc::io
