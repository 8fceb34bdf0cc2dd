// `mmc triangulate`: 2D keypoints of a session (OpenPose JSON folders or the native .npz) and a calibration TOML
// -> 3D marker trajectories as an OpenSim .trc (+ a per-point confidence CSV).
#include "commands.hpp"
#include "session_input.hpp"

#include <mmc/io/calibration_toml.hpp>
#include <mmc/io/model_files.hpp>
#include <mmc/io/session_detections.hpp>
#include <mmc/io/trc.hpp>
#include <mmc/triangulation/robust.hpp>

#include <CLI/CLI.hpp>


namespace mmc::tools {

int runTriangulate(int argc, char** argv, std::ostream& out, std::ostream& err) {
  CLI::App app{"Triangulate 2D keypoints into 3D marker trajectories (.trc)", "mmc triangulate"};
  std::string calibration, keypoint_set_name = "BODY_25B", method = "robust", output, confidence_csv;
  std::string units = "mm", axes = "world";
  std::vector<std::string> keypoints;
  double fps = 30.0;
  double max_reprojection_px = triangulation::TriangulationOptions{}.max_reprojection_error_px;
  bool single_person = false;
  app.add_option("--calibration,-c", calibration, "calibration TOML (anipose / Pose2Sim / caliscope)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--keypoints,-k", keypoints,
                 "OpenPose JSON: a session folder (with pose/ or per-camera *_json folders) or one folder per "
                 "camera; or a native .npz from mmc")
      ->required();
  app.add_option("--keypoint-set", keypoint_set_name,
                 "BODY_25B, BODY_25, HALPE_26, COCO_17, MOVI_87 (models/keypoints) or a keypoint-set .toml")
      ->capture_default_str();
  app.add_option("--method", method, "dlt (confidence-weighted DLT of all views) or robust (pairwise, Roy et al.)")
      ->check(CLI::IsMember({"dlt", "robust"}))
      ->capture_default_str();
  app.add_option("--max-reprojection-px", max_reprojection_px,
                 "reprojection gate: drop views while a point's mean reprojection error is above this (px); "
                 "points that stay above are left out; 0 turns it off")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--fps", fps, "frame rate of the JSON frames (the .npz carries its own)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_flag("--single-person", single_person,
               "take the first person of each view instead of selecting the subject across views");
  app.add_option("--units", units, "units of the .trc")->check(CLI::IsMember({"mm", "m"}))->capture_default_str();
  app.add_option("--axes", axes, "world (Z up, as the calibration) or opensim (Y up)")
      ->check(CLI::IsMember({"world", "opensim"}))
      ->capture_default_str();
  app.add_option("--out,-o", output, "output .trc")->required();
  app.add_option("--confidence", confidence_csv, "also write the per-point confidence as CSV");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e, out, err) == 0 ? 0 : 2;
  }
  return reportErrors("mmc triangulate", err, [&] {
    const CameraRig rig = io::readCalibrationToml(calibration);
    const KeypointSet set = loadKeypointSet(keypoint_set_name);
    const io::SubjectDetections input = io::readSubjectDetections(keypoints, set, rig, calibration, fps, single_person);
    const Detections& detections = input.detections;
    reportDetections(input, out);
    checkInput(rig, detections, calibration, keypoints, err);
    triangulation::TriangulationOptions options;
    options.method = method == "dlt" ? triangulation::TriangulationMethod::kDlt
                                     : triangulation::TriangulationMethod::kRobust;
    options.max_reprojection_error_px = max_reprojection_px;
    std::vector<triangulation::TriangulationStatus> statuses;
    int last_percent = -1;
    const MarkerTrajectories markers = triangulation::triangulate(
        rig, detections, options,
        [&](int done, int total) {
          const int percent = total ? 100 * done / total : 100;
          if (percent / 10 != last_percent / 10) {
            err << "\rtriangulating: " << percent << " %" << std::flush;
            last_percent = percent;
          }
        },
        &statuses);
    err << "\n";
    int triangulated = 0, gated = 0;
    for (const auto& s : statuses) {
      triangulated += s == triangulation::TriangulationStatus::kOk;
      gated += s == triangulation::TriangulationStatus::kReprojectionError ||
               s == triangulation::TriangulationStatus::kBehindCamera ||
               s == triangulation::TriangulationStatus::kPoorlyDetermined;
    }
    io::TrcWriteOptions trc;
    trc.units = units == "m" ? io::TrcUnits::kMetres : io::TrcUnits::kMillimetres;
    trc.axes = axes == "opensim" ? io::TrcAxes::kOpenSimYUp : io::TrcAxes::kWorld;
    io::writeTrc(output, markers, trc);
    if (!confidence_csv.empty()) io::writeConfidenceCsv(confidence_csv, markers);
    out << "Triangulated " << triangulated << " of " << statuses.size() << " points (" << markers.frames
        << " frames x " << markers.numMarkers() << " keypoints, " << method << "; " << gated
        << " rejected by the reprojection gate or as poorly determined); missing points are empty in the "
        << ".trc\nWrote " << output << (confidence_csv.empty() ? "" : " and " + confidence_csv) << "\n";
    return 0;
  });
}

}  // namespace mmc::tools
