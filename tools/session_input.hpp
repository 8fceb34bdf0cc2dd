// What `mmc triangulate` and `mmc reconstruct` share: keypoint sets by name, and the summary of what was read.
#pragma once

#include "commands.hpp"

#include <mmc/core/keypoint_set.hpp>
#include <mmc/io/model_files.hpp>
#include <mmc/io/session_detections.hpp>
#include <mmc/triangulation/input_checks.hpp>

#include <cctype>
#include <filesystem>
#include <ostream>
#include <string>
#include <vector>

namespace mmc::tools {

/// A keypoint set by name (BODY_25B, MOVI_87, HALPE_26, COCO_17, case-insensitive, with or without '_') from
/// models/keypoints, or a path to a keypoint-set TOML.
inline KeypointSet loadKeypointSet(const std::string& name_or_path) {
  if (std::filesystem::path(name_or_path).extension() == ".toml") return io::readKeypointSet(name_or_path);
  std::string key;
  for (char c : name_or_path)
    if (c != '_' && c != '-') key += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return io::readKeypointSet(findModelFile("keypoints/" + key + ".toml"));
}

/// One line on what was read (frames, cameras, keypoints), the cameras matched by number, and the subject selection.
inline void reportDetections(const io::SubjectDetections& input, std::ostream& out) {
  const Detections& d = input.detections;
  out << "Read " << d.frames << " frames of " << d.numCameras() << " cameras, " << d.numKeypoints() << " keypoints at "
      << d.fps << " fps\n";
  if (!input.camera_notes.empty()) {
    out << "Cameras matched by number:";
    for (const auto& n : input.camera_notes) out << " " << n;
    out << "\n";
  }
  if (input.selected) out << "Several people in " << input.crowded_views << " views: selected the subject across views\n";
}

/// The pre-solve checks (triangulation::checkTriangulationInput()) with the files' names in their errors, before
/// anything is solved or written; keypoints never detected are one note on `err`.
inline void checkInput(const CameraRig& rig, const Detections& detections, const std::string& calibration,
                       const std::vector<std::string>& keypoints, std::ostream& err) {
  std::string names;
  for (const auto& k : keypoints) names += (names.empty() ? "" : ", ") + k;
  const triangulation::InputReport report = triangulation::checkTriangulationInput(rig, detections, {calibration, names});
  if (report.undetected_keypoints.empty()) return;
  err << "note: " << report.undetected_keypoints.size() << " keypoint(s) never detected (confidence 0 in every frame "
      << "and camera), left empty:";
  for (const auto& k : report.undetected_keypoints) err << " " << k;
  err << "\n";
}

}  // namespace mmc::tools
