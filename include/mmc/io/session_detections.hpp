// The 2D detections of one subject from a session's keypoint files: mmc's .npz, or OpenPose JSON folders whose
// cameras are matched to a calibration and whose views may hold several people (the subject is selected).
#pragma once

#include <mmc/camera/camera.hpp>
#include <mmc/core/error.hpp>
#include <mmc/core/keypoint_set.hpp>
#include <mmc/core/types.hpp>
#include <mmc/io/npy.hpp>
#include <mmc/io/openpose_json.hpp>
#include <mmc/triangulation/input_checks.hpp>
#include <mmc/triangulation/subject_selection.hpp>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <string>
#include <vector>

namespace mmc::io {

/// The number in a camera name ("cam1", "cam_01", "Camera 1" -> 1), or -1.
inline long long cameraNumber(const std::string& name) {
  std::string digits;
  for (char c : name)
    if (std::isdigit(static_cast<unsigned char>(c))) digits += c;
  return digits.empty() || digits.size() > 12 ? -1 : std::stoll(digits);
}

/// The rig camera each detection camera is: by equal name, else by equal number in the name (Pose2Sim's folders
/// "cam1_json" against calibration names "cam_01"). Anything else is an mmc::Error naming `calibration` and the
/// unmatched camera. `notes`, when given, receives "detection -> rig" for each match by number.
inline std::vector<std::string> matchCameras(const std::vector<std::string>& detection_cameras, const CameraRig& rig,
                                             const std::string& calibration, std::vector<std::string>* notes = nullptr) {
  const std::vector<std::string> rig_names = rig.names();
  std::vector<std::string> matched;
  for (const std::string& name : detection_cameras) {
    if (std::find(rig_names.begin(), rig_names.end(), name) != rig_names.end()) {
      matched.push_back(name);
      continue;
    }
    std::string found;
    const long long number = cameraNumber(name);
    for (const std::string& candidate : rig_names)
      if (number >= 0 && cameraNumber(candidate) == number) {
        check(found.empty(), calibration, "camera '", name, "' matches both '", found, "' and '", candidate,
              "' by number");
        found = candidate;
      }
    check(!found.empty(), calibration, "no camera for the keypoints of '", name, "' (by name or by number)");
    if (notes) notes->push_back(name + " -> " + found);
    matched.push_back(found);
  }
  return matched;
}

/// The first person of each view (or none): Detections of everyone's first detection.
inline Detections firstPerson(const PeopleDetections& people) {
  Detections detections(people.frames(), people.camera_names, people.keypoint_names, people.fps);
  for (int f = 0; f < people.frames(); ++f)
    for (int c = 0; c < people.numCameras(); ++c)
      if (!people.people[f][c].empty()) detections.view(f, c) = people.people[f][c].front();
  return detections;
}

/// Refuses OpenPose camera folders whose frame counts disagree (triangulation::checkFrameCounts(): file counts or
/// frame-number spans more than max(2, 2 %) apart): a camera that recorded longer, or at another rate. The error
/// names the folder given (the session, or the first camera folder) and the cameras. `folders` as for
/// readOpenPoseSession().
inline void checkOpenPoseFrameCounts(const std::vector<std::filesystem::path>& folders) {
  if (folders.empty()) return;
  const std::vector<std::filesystem::path> cameras =
      folders.size() == 1 ? findOpenPoseCameraFolders(folders.front()) : folders;
  std::vector<std::string> names;
  std::vector<long long> counts, first, last;
  for (const auto& folder : cameras) {
    const std::vector<OpenPoseFrameFile> files = listOpenPoseFiles(folder);
    names.push_back(openPoseCameraName(folder));
    counts.push_back(static_cast<long long>(files.size()));
    long long lo = 0, hi = -1;
    for (std::size_t i = 0; i < files.size(); ++i) {
      lo = i == 0 ? files[i].frame : std::min(lo, files[i].frame);
      hi = i == 0 ? files[i].frame : std::max(hi, files[i].frame);
    }
    first.push_back(lo);
    last.push_back(hi);
  }
  triangulation::checkFrameCounts(names, counts, first, last, folders.front().string());
}

/// What readSubjectDetections() read, and how.
struct SubjectDetections {
  Detections detections;
  std::vector<std::string> camera_notes;  ///< cameras matched by number ("cam1_json -> cam_01")
  int crowded_views = 0;                  ///< views (frame x camera) with more than one person
  bool selected = false;                  ///< the subject was selected across views (triangulation::selectSubject)
};

/// The detections of one subject: `keypoints` is either one mmc .npz (its cameras must be the rig's names), or
/// OpenPose JSON (a session folder with per-camera folders, or one folder per camera) read with `set` at `fps`, its
/// cameras matched to `rig` (matchCameras), and, when any view holds several people and `single_person` is false,
/// the subject selected across views; otherwise each view's first person. OpenPose cameras whose frame counts
/// disagree are refused (checkOpenPoseFrameCounts()). Errors name the file or folder.
inline SubjectDetections readSubjectDetections(const std::vector<std::string>& keypoints, const KeypointSet& set,
                                               const CameraRig& rig, const std::string& calibration, double fps,
                                               bool single_person = false,
                                               const triangulation::SubjectSelectionOptions& selection = {}) {
  namespace fs = std::filesystem;
  check(!keypoints.empty(), "keypoints", "no keypoint file or folder given");
  SubjectDetections result;
  if (keypoints.size() == 1 && fs::path(keypoints.front()).extension() == ".npz") {
    result.detections = readDetectionsNpz(keypoints.front());
    for (const std::string& name : result.detections.camera_names)
      check(rig.indexOf(name).has_value(), keypoints.front(), "camera '", name, "' is not in ", calibration);
    return result;
  }
  std::vector<fs::path> folders(keypoints.begin(), keypoints.end());
  checkOpenPoseFrameCounts(folders);
  PeopleDetections people = readOpenPoseSession(folders, set, fps);
  people.camera_names = matchCameras(people.camera_names, rig, calibration, &result.camera_notes);
  for (const auto& frame : people.people)
    for (const auto& view : frame) result.crowded_views += view.size() > 1;
  if (single_person || result.crowded_views == 0) {
    result.detections = firstPerson(people);
  } else {
    result.detections = triangulation::selectSubject(rig, people, selection).detections;
    result.selected = true;
  }
  return result;
}

}  // namespace mmc::io
