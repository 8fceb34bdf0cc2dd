// `mmc reconstruct`: 2D keypoints of a session and a calibration -> 3D keypoint trajectories fitted over the whole
// trial (B-spline or explicit, on the robust reprojection, smoothness and skeleton terms), or robust triangulation,
// as an OpenSim .trc (+ a per-point confidence CSV).
#include "commands.hpp"
#include "session_input.hpp"

#include <mmc/io/calibration_toml.hpp>
#include <mmc/io/trc.hpp>
#include <mmc/metrics/geometric_consistency.hpp>
#include <mmc/trajectory/reconstruct.hpp>

#include <CLI/CLI.hpp>

#include <cmath>
#include <filesystem>
#include <limits>

namespace mmc::tools {
namespace {

/// The keypoint set named on the command line, or, when the detections (an .npz) name other keypoints, the known set
/// that names exactly theirs; an error naming both otherwise.
KeypointSet keypointSetFor(const std::string& requested, bool explicitly_given, const Detections& detections) {
  KeypointSet set = loadKeypointSet(requested);
  if (set.names == detections.keypoint_names || explicitly_given) return set;
  for (const char* name : {"MOVI_87", "HALPE_26", "BODY_25B", "BODY_25", "COCO_17"}) {
    KeypointSet candidate = loadKeypointSet(name);
    if (candidate.names == detections.keypoint_names) return candidate;
  }
  throw Error("--keypoint-set", str("the detections' ", detections.numKeypoints(),
                                    " keypoints are not those of any known keypoint set; name one with --keypoint-set"));
}

}  // namespace

int runReconstruct(int argc, char** argv, std::ostream& out, std::ostream& err) {
  CLI::App app{"Reconstruct 3D keypoint trajectories from 2D keypoints over the whole trial (.trc)", "mmc reconstruct"};
  trajectory::ReconstructionOptions options;
  std::string calibration, keypoint_set_name = "BODY_25B", method = "spline", output, confidence_csv, loss = "default";
  std::string units = "mm", axes = "world";
  std::vector<std::string> keypoints;
  double fps = 30.0;
  bool single_person = false;
  app.add_option("--calibration,-c", calibration, "calibration TOML (anipose / Pose2Sim / caliscope)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--keypoints,-k", keypoints,
                 "OpenPose JSON: a session folder (with pose/ or per-camera *_json folders) or one folder per "
                 "camera; or a native .npz from mmc")
      ->required();
  auto* set_option = app.add_option("--keypoint-set", keypoint_set_name,
                                    "BODY_25B, BODY_25, HALPE_26, COCO_17, MOVI_87 (models/keypoints) or a keypoint-set "
                                    ".toml; with an .npz the set naming its keypoints is found when not given")
                         ->capture_default_str();
  app.add_option("--method", method,
                 "spline (cubic B-spline fit), explicit (a free point per frame, same terms), implicit (the published "
                 "MLP trained with Adam) or robust (per-frame robust triangulation)")
      ->check(CLI::IsMember({"spline", "explicit", "implicit", "robust"}))
      ->capture_default_str();
  app.add_option("--knot-spacing", options.knot_spacing, "largest B-spline knot spacing (s)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--acceleration-sigma", options.acceleration_sigma,
                 "smoothness: standard deviation of the acceleration prior (m/s^2; inf: off)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--limb-sigma", options.limb_sigma,
                 "skeleton: standard deviation of a limb's length about its constant (m; inf: off)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--loss", loss, "robust pixel loss: default (quadratic to 5 px, linear to 40 px, then flat), paper "
                                 "(quadratic to 5 px, linear to 10 px, then slope x0.1) or seed (the seed code's: "
                                 "linear to 22.5 px)")
      ->check(CLI::IsMember({"default", "paper", "seed"}))
      ->capture_default_str();
  app.add_option("--confidence-threshold", options.confidence_threshold,
                 "detections with a confidence above this enter the fit, weighted by it")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  app.add_option("--support-window", options.support_window,
                 "a point is reported when two cameras saw it at one frame within +- this (s)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--max-iterations", options.max_iterations, "solver iterations at most")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--steps", options.implicit.steps, "implicit: training steps (the published 50000)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--threads", options.num_threads, "threads for the solver")->check(CLI::PositiveNumber)->capture_default_str();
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
  return reportErrors("mmc reconstruct", err, [&] {
    const CameraRig rig = io::readCalibrationToml(calibration);
    const KeypointSet requested = loadKeypointSet(keypoint_set_name);
    const io::SubjectDetections input =
        io::readSubjectDetections(keypoints, requested, rig, calibration, fps, single_person);
    reportDetections(input, out);
    checkInput(rig, input.detections, calibration, keypoints, err);
    const KeypointSet set = keypointSetFor(keypoint_set_name, set_option->count() > 0, input.detections);
    options.method = method == "spline"     ? trajectory::ReconstructionMethod::kSpline
                     : method == "explicit" ? trajectory::ReconstructionMethod::kExplicit
                     : method == "implicit" ? trajectory::ReconstructionMethod::kImplicit
                                            : trajectory::ReconstructionMethod::kRobust;
    if (loss != "default") options.loss = loss == "seed" ? costs::RobustLoss::seed() : costs::RobustLoss::paper();
    std::string last_stage;
    int last_step = -1;
    const trajectory::ReconstructionResult result = trajectory::reconstruct(
        rig, input.detections, set, options, [&](const std::string& stage, int done, int total) {
          const bool iterative = stage == "fitting" || stage == "training";
          const int step = iterative ? done : (total ? 10 * done / total : 10);
          if (stage == last_stage && step == last_step) return;
          if (stage != last_stage && !last_stage.empty()) err << "\n";
          err << "\r" << stage << ": "
              << (iterative ? (stage == "fitting" ? "iteration " : "step ") + std::to_string(done) + " of " +
                                  std::to_string(total)
                            : std::to_string(10 * step) + " %")
              << std::flush;
          last_stage = stage;
          last_step = step;
        });
    err << "\n";
    io::TrcWriteOptions trc;
    trc.units = units == "m" ? io::TrcUnits::kMetres : io::TrcUnits::kMillimetres;
    trc.axes = axes == "opensim" ? io::TrcAxes::kOpenSimYUp : io::TrcAxes::kWorld;
    io::writeTrc(output, result.markers, trc);
    if (!confidence_csv.empty()) io::writeConfidenceCsv(confidence_csv, result.markers);
    double sum = 0.0;
    long count = 0;
    for (double e : result.reprojection_error_px)
      if (std::isfinite(e)) {
        sum += e;
        ++count;
      }
    out << "Reconstructed " << result.reported_points << " of " << result.reported_points + result.unsupported_points
        << " points (" << result.markers.frames << " frames x " << result.markers.numMarkers() << " " << set.name
        << " keypoints, " << method << "); " << result.unsupported_points
        << " without two views nearby in time are left empty\n";
    if (options.method != trajectory::ReconstructionMethod::kRobust) {
      out << "Loss: reprojection " << result.initial.reprojection << " -> " << result.final.reprojection
          << " px^2, smoothness " << result.initial.smoothness << " -> " << result.final.smoothness << ", skeleton "
          << result.initial.skeleton << " -> " << result.final.skeleton << " (" << result.iterations << " iterations"
          << (result.converged ? ", converged" : "") << ")\n";
    }
    const metrics::GeometricConsistency gc = metrics::geometricConsistency(rig, input.detections, result.markers);
    out << "Mean reprojection error " << (count ? sum / count : std::numeric_limits<double>::quiet_NaN())
        << " px; GC_5 " << (gc.valid ? gc.at(5.0) : std::numeric_limits<double>::quiet_NaN()) << ", GC_10 "
        << (gc.valid ? gc.at(10.0) : std::numeric_limits<double>::quiet_NaN()) << " of " << gc.detections
        << " detections (confidence >= 0.5); " << result.seconds << " s\nWrote " << output
        << (confidence_csv.empty() ? "" : " and " + confidence_csv) << "\n";
    return 0;
  });
}

}  // namespace mmc::tools
