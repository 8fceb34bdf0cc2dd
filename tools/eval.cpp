// `mmc eval`: scores a reconstruction (motion, subject, 3D keypoints) against the detections it came from and against
// the truth of a synthetic session or a walkway file; prints a table and writes the same as JSON.
#include "commands.hpp"

#include <mmc/io/calibration_toml.hpp>
#include <mmc/io/evaluation_json.hpp>
#include <mmc/io/load_model.hpp>
#include <mmc/io/mot.hpp>
#include <mmc/io/npy.hpp>
#include <mmc/io/trc.hpp>
#include <mmc/io/session_toml.hpp>
#include <mmc/io/subject_toml.hpp>
#include <mmc/io/walkway_csv.hpp>
#include <mmc/metrics/evaluation.hpp>

#include <CLI/CLI.hpp>

#include <filesystem>
#include <optional>

namespace mmc::tools {
namespace {

namespace fs = std::filesystem;
using metrics::ErrorSummary;
using metrics::Statistic;

constexpr const char* kDefaultModel = "rajagopal_neck/rajagopal_neck.urdf";

/// A path given on the command line, or `fallback` when it is empty (and `fallback` exists, if `optional`).
std::string chosen(const std::string& given, const fs::path& fallback, bool optional = false) {
  if (!given.empty()) return given;
  if (optional && !fs::exists(fallback)) return "";
  return fallback.string();
}

std::string fraction(const Statistic& s, int decimals = 4) { return s.valid ? formatFixed(s.value, decimals) : "-"; }

/// "mean +- sigma_IQR" of signed errors in `scale` units (1000: m -> mm, s -> ms).
std::string meanSpread(const ErrorSummary& s, double scale, int decimals = 1) {
  if (!s.valid) return "-";
  return formatFixed(scale * s.mean, decimals) + " +- " + formatFixed(scale * s.sigma_iqr, decimals);
}

void printDistances(std::ostream& out, const std::string& title, const metrics::DistanceSummary& d) {
  const ErrorSummary& s = d.distance_mm;
  out << "  " << title << ": ";
  if (!s.valid) {
    out << "no point to compare\n";
    return;
  }
  out << "mean " << formatFixed(s.mean_abs, 2) << " mm, median " << formatFixed(s.median, 2) << ", RMSE "
      << formatFixed(s.rmse, 2) << ", p95 " << formatFixed(s.p95_abs, 2) << ", max " << formatFixed(s.max_abs, 1)
      << " mm over " << s.count << " points";
  if (d.marker_rmse_mean_mm.valid)
    out << "; per-marker RMSE, mean over markers " << formatFixed(d.marker_rmse_mean_mm.value, 2) << " mm";
  if (!d.worst.empty()) {
    out << "; worst:";
    for (const auto& [name, value] : d.worst) out << " " << name << " " << formatFixed(value, 1);
  }
  out << "\n";
}

void printReport(std::ostream& out, const metrics::Evaluation& ev) {
  out << "\n" << ev.frames << " frames at " << formatFixed(ev.fps, 2) << " fps\n";
  if (const auto& gc = ev.geometric_consistency) {
    out << "\nGeometric consistency: " << ev.geometric_consistency_source << " reprojected onto " << gc->detections
        << " detections with confidence >= 0.5 (" << gc->unprojectable << " without a reprojection)\n  ";
    for (std::size_t i = 0; i < gc->thresholds_px.size(); ++i)
      out << (i ? "  " : "") << "GC_" << formatFixed(gc->thresholds_px[i], 0) << " "
          << (std::isfinite(gc->fraction[i]) ? formatFixed(gc->fraction[i], 4) : "-");
    out << "\n";
  }
  if (ev.marker_error) {
    out << "\nMarker error (3D keypoints vs the model's markers)\n";
    printDistances(out, "distance", *ev.marker_error);
  }
  if (ev.limits) {
    out << "\nJoint limits (fractions of frames x coordinates; margins by the range / the seed's 1.5x, 2x bounds)\n";
    out << "  v0 " << fraction(ev.limits->v0) << "  v50 " << fraction(ev.limits->v50) << "  v100 "
        << fraction(ev.limits->v100) << "   seed: v50 " << fraction(ev.limits_seed->v50) << "  v100 "
        << fraction(ev.limits_seed->v100);
    if (ev.true_limits) out << "   truth: v0 " << fraction(ev.true_limits->v0);
    out << "\n";
  }
  if (ev.pose_noise_seed && ev.pose_noise) {
    // The seed's definition first (the paper's 0.047 is of it), then the mean-square variant.
    const auto value = [](const std::optional<metrics::PoseNoise>& p, double scale, int decimals) {
      return p && p->value.valid ? formatFixed(p->value.value * scale, decimals) : std::string("-");
    };
    out << "  pose noise " << value(ev.pose_noise_seed, 1.0, 5) << " per frame (RMS of frame-to-frame differences, "
        << "as the seed; truth " << value(ev.true_pose_noise_seed, 1.0, 5) << "); mean square "
        << value(ev.pose_noise, 1e6, 2) << " x 1e-6 rad^2/frame (truth " << value(ev.true_pose_noise, 1e6, 2) << ")\n";
  }
  const bool any_truth = ev.joint_angles || ev.model_markers_truth_distance || ev.keypoints_vs_truth || ev.subject ||
                         ev.keypoints_vs_aim || ev.model_markers_aim_distance;
  if (any_truth) out << "\nAgainst truth\n";
  if (ev.joint_angles) {
    out << "  joint angles: RMSE " << fraction(ev.joint_angles->rotational_rmse_deg, 3) << " deg over rotations, "
        << fraction(ev.joint_angles->translational_rmse_mm, 2) << " mm over translations";
    std::vector<const metrics::CoordinateError*> worst;
    for (const auto& c : ev.joint_angles->coordinates)
      if (c.rmse_reported.valid && c.rotational) worst.push_back(&c);
    std::stable_sort(worst.begin(), worst.end(), [](const auto* a, const auto* b) {
      return a->rmse_reported.value > b->rmse_reported.value;
    });
    if (!worst.empty()) {
      out << "; worst:";
      for (std::size_t i = 0; i < worst.size() && i < 5; ++i)
        out << " " << worst[i]->name << " " << formatFixed(worst[i]->rmse_reported.value, 2);
    }
    out << "\n";
  }
  if (ev.model_markers_truth_distance) printDistances(out, "model markers vs true markers", *ev.model_markers_truth_distance);
  if (ev.keypoints_vs_truth) printDistances(out, "3D keypoints vs true markers", *ev.keypoints_vs_truth);
  if (ev.model_markers_aim_distance)
    printDistances(out, "model markers vs the detector's aim points", *ev.model_markers_aim_distance);
  if (ev.keypoints_vs_aim) printDistances(out, "3D keypoints vs the detector's aim points", *ev.keypoints_vs_aim);
  if (ev.subject) {
    out << "  subject: scales " << fraction(ev.subject->scale_mean_abs_relative_error, 5)
        << " mean |relative error|, marker offsets " << fraction(ev.subject->offset_mean_error_mm, 2)
        << " mm mean error\n";
  }
  if (!ev.gait.empty()) {
    out << "\nGait (events by Zeni et al. 2008; heel = median over stance; m, mean +- sigma_IQR of errors in mm / ms)\n";
    TextTable table({"source", "footfalls", "cadence", "step", "stride", "width", "matched", "heel strike ms",
                     "toe off ms", "step err mm", "stride err mm", "width err mm"},
                    "lrrrrrrrrrrr");
    const auto meanOf = [](const std::vector<double>& values) {
      const ErrorSummary s = metrics::summarizeErrors(values);
      return s.valid ? formatFixed(s.mean, 3) : std::string("-");
    };
    // A row: the footfalls found and their parameters, then the comparison with the walkway. For the walkway-timing
    // variant the footfalls are the walkway's (kinematic heels over its stance times).
    const auto row = [&](const std::string& name, const metrics::GaitEvaluation& g,
                         const std::optional<metrics::WalkwayComparison>& c, bool walkway_timing) {
      std::vector<std::string> cells = {name};
      if (walkway_timing && c) {
        cells.insert(cells.end(), {std::to_string(c->matches.size() + c->unmatched_measured), "-",
                                   meanOf(c->measured.step_length), meanOf(c->measured.stride_length),
                                   meanOf(c->measured.step_width)});
      } else {
        cells.insert(cells.end(), {std::to_string(g.footfalls.size()), formatFixed(g.cadence_steps_per_min, 1),
                                   g.step_length_m.valid ? formatFixed(g.step_length_m.mean, 3) : "-",
                                   g.stride_length_m.valid ? formatFixed(g.stride_length_m.mean, 3) : "-",
                                   g.step_width_m.valid ? formatFixed(g.step_width_m.mean, 3) : "-"});
      }
      if (c) {
        cells.push_back(std::to_string(c->matches.size()) + "/" +
                        std::to_string(c->matches.size() + c->unmatched_reference));
        cells.push_back(walkway_timing ? "-" : meanSpread(c->heel_strike_s, 1000.0, 0));
        cells.push_back(walkway_timing ? "-" : meanSpread(c->toe_off_s, 1000.0, 0));
        cells.push_back(meanSpread(c->step_length_m, 1000.0));
        cells.push_back(meanSpread(c->stride_length_m, 1000.0));
        cells.push_back(meanSpread(c->step_width_m, 1000.0));
      }
      table.addRow(cells);
    };
    for (const auto& g : ev.gait) {
      row(g.source, g, g.walkway, false);
      if (g.walkway_timing) row(g.source + ", walkway timing", g, g.walkway_timing, true);
    }
    table.print(out);
  }
  if (!ev.cycles.empty()) {
    out << "\nGait cycles (0-100 % between heel strikes; range of the mean curve; RMSE of the mean against truth)\n";
    TextTable table({"coordinate", "cycles", "range", "truth range", "RMSE", "unit"}, "lrrrrl");
    for (const auto& c : ev.cycles) {
      const double unit = c.unit == "deg" ? metrics::kDegreesPerRadian : 1000.0;
      const auto range = [&](const metrics::GaitCycles& g) {
        if (!g.valid) return std::string("-");
        const auto [lo, hi] = std::minmax_element(g.mean.begin(), g.mean.end());
        return formatFixed(unit * (*hi - *lo), 1);
      };
      table.addRow({c.coordinate, std::to_string(c.cycles.count), range(c.cycles), c.truth ? range(*c.truth) : "-",
                    std::isfinite(c.mean_rmse_deg) ? formatFixed(c.mean_rmse_deg, 2) : "-", c.unit});
    }
    table.print(out);
  }
  if (!ev.notes.empty()) {
    out << "\nLeft out:\n";
    for (const auto& n : ev.notes) out << "  " << n << "\n";
  }
}

}  // namespace

int runEval(int argc, char** argv, std::ostream& out, std::ostream& err) {
  const std::string command = argc > 0 ? argv[0] : "mmc eval";
  CLI::App app(
      "Score a reconstruction: GC_d against the detections, marker error, joint limits, pose noise, and against the "
      "truth of a synthetic session (joint angles, markers, subject, walkway) or a walkway file. Prints a table; "
      "--json writes the same numbers.",
      command);
  std::string truth_dir, set_name, motion_path, subject_path, markers_path, walkway_path, calibration_path,
      keypoints_path, model_path, marker_set_path, json_path, axes = "world";
  bool self = false;
  app.add_option("--truth", truth_dir, "a session folder written by 'mmc synth' (its truth, detections, calibration)");
  app.add_option("--set", set_name, "the session's keypoint set to evaluate (default: its first)");
  app.add_flag("--self", self, "evaluate the session's own truth as the result (a check: it must score perfectly)");
  app.add_option("--motion", motion_path, "the result's motion (.mot / .sto, the model's coordinates)");
  app.add_option("--subject", subject_path, "the result's subject (scales, marker offsets; subject TOML)");
  app.add_option("--markers", markers_path, "the result's 3D keypoints (.trc)");
  app.add_option("--axes", axes, "axes of the --markers .trc: world (Z up, as the calibration) or opensim (Y up)")
      ->check(CLI::IsMember({"world", "opensim"}))
      ->capture_default_str();
  app.add_option("--walkway", walkway_path, "a walkway file (CSV, see 'mmc synth'); default: the session's");
  app.add_option("--calibration", calibration_path, "calibration TOML; default: the session's");
  app.add_option("--keypoints", keypoints_path, "the 2D detections as mmc's .npz; default: the session's");
  app.add_option("--model", model_path, "the model (URDF or sidecar); default: the session's, else rajagopal_neck");
  app.add_option("--marker-set", marker_set_path, "the model's marker set for the keypoints; default: the session's");
  app.add_option("--json", json_path, "also write the report as JSON");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e, out, err) == 0 ? 0 : 2;
  }

  return reportErrors(command, err, [&] {
    const bool have_truth = !truth_dir.empty();
    check(!self || have_truth, "--self", "needs --truth DIR");
    fs::path set_folder;
    if (have_truth) {
      io::SessionInfo info = io::readSessionInfo(truth_dir);
      if (info.model.empty()) info.model = kDefaultModel;
      if (set_name.empty()) set_name = info.keypoint_sets.front();
      const auto it = std::find(info.keypoint_sets.begin(), info.keypoint_sets.end(), set_name);
      check(it != info.keypoint_sets.end(), (fs::path(truth_dir) / "session.toml").string(), "no keypoint set '",
            set_name, "' in the session (it has ", info.keypoint_sets.size(), ": ", info.keypoint_sets.front(), "...)");
      const std::size_t index = static_cast<std::size_t>(it - info.keypoint_sets.begin());
      set_folder = fs::path(truth_dir) / set_name;
      if (model_path.empty()) model_path = findModelFile(info.model);
      if (marker_set_path.empty())
        marker_set_path = findModelFile(index < info.marker_sets.size() ? info.marker_sets[index]
                                                                         : "rajagopal_neck/markers_" + set_name + ".toml");
      calibration_path = chosen(calibration_path, fs::path(truth_dir) / "calibration.toml");
      keypoints_path = chosen(keypoints_path, set_folder / "keypoints.npz");
      walkway_path = chosen(walkway_path, fs::path(truth_dir) / "truth" / "walkway.csv", true);
      if (self) {
        check(motion_path.empty() && subject_path.empty() && markers_path.empty(), "--self",
              "--self takes the result from the session: do not also give --motion, --subject or --markers");
        motion_path = (fs::path(truth_dir) / "truth" / "motion.mot").string();
        subject_path = (set_folder / "truth" / "subject.toml").string();
        markers_path = (set_folder / "truth" / "markers.trc").string();
      }
    }
    check(!motion_path.empty() || !markers_path.empty(), "options",
          "nothing to evaluate: give --motion and/or --markers (or --truth DIR --self)");
    check(!calibration_path.empty() == !keypoints_path.empty(), "--calibration, --keypoints",
          "GC needs both --calibration and --keypoints (or neither)");

    metrics::EvaluationInputs in;
    std::optional<kinematics::Model<double>> model;
    const bool need_model = !motion_path.empty() || !subject_path.empty() || have_truth;
    if (need_model) {
      if (model_path.empty()) model_path = findModelFile(kDefaultModel);
      check(!marker_set_path.empty(), "--marker-set",
            "a motion needs the model's marker set for the keypoints: give --marker-set (e.g. "
            "models/rajagopal_neck/markers_movi87.toml)");
      model = io::loadModel(model_path, marker_set_path);
      in.model = &*model;
    }
    std::optional<Motion> motion, true_motion;
    std::optional<Subject> subject, true_subject;
    std::optional<MarkerTrajectories> keypoints, true_markers, aim_points;
    std::optional<Detections> detections;
    std::optional<CameraRig> rig;
    std::optional<std::vector<metrics::Footfall>> walkway;
    io::TrcReadOptions trc;
    trc.axes = axes == "opensim" ? io::TrcAxes::kOpenSimYUp : io::TrcAxes::kWorld;
    if (!motion_path.empty()) in.motion = &motion.emplace(io::readMot(motion_path).motion);
    if (!subject_path.empty()) in.subject = &subject.emplace(io::readSubjectToml(subject_path).body);
    if (!markers_path.empty()) in.keypoints = &keypoints.emplace(io::readTrc(markers_path, self ? io::TrcReadOptions{} : trc));
    if (!calibration_path.empty()) {
      in.rig = &rig.emplace(io::readCalibrationToml(calibration_path));
      in.detections = &detections.emplace(io::readDetectionsNpz(keypoints_path));
    }
    if (have_truth) {
      in.true_motion = &true_motion.emplace(io::readMot(fs::path(truth_dir) / "truth" / "motion.mot").motion);
      in.true_subject = &true_subject.emplace(io::readSubjectToml(set_folder / "truth" / "subject.toml").body);
      in.true_markers = &true_markers.emplace(io::readTrc(set_folder / "truth" / "markers.trc"));
      // Sessions written before the correlated detector have no aim points (their detector aimed at the truth).
      const fs::path aim_file = set_folder / "truth" / "aim_points.trc";
      if (fs::exists(aim_file)) in.aim_points = &aim_points.emplace(io::readTrc(aim_file));
    }
    if (!walkway_path.empty()) in.walkway = &walkway.emplace(io::walkwayFootfalls(io::readWalkwayCsv(walkway_path)));

    // Every sequence must cover the same frames at the same rate: say which file does not.
    {
      struct Sequence {
        std::string file;
        int frames;
        double fps;
      };
      std::vector<Sequence> sequences;
      if (motion) sequences.push_back({motion_path, motion->frames, motion->fps});
      if (keypoints) sequences.push_back({markers_path, keypoints->frames, keypoints->fps});
      if (detections) sequences.push_back({keypoints_path, detections->frames, detections->fps});
      if (true_motion)
        sequences.push_back({(fs::path(truth_dir) / "truth" / "motion.mot").string(), true_motion->frames, true_motion->fps});
      if (true_markers)
        sequences.push_back({(set_folder / "truth" / "markers.trc").string(), true_markers->frames, true_markers->fps});
      if (aim_points)
        sequences.push_back({(set_folder / "truth" / "aim_points.trc").string(), aim_points->frames, aim_points->fps});
      for (const Sequence& q : sequences) {
        const Sequence& first = sequences.front();
        check(q.frames == first.frames, q.file, "has ", q.frames, " frames where ", first.file, " has ", first.frames,
              ": the result and the truth must cover the same frames");
        check(metrics::sameFrameRate(q.fps, first.fps), q.file, "is at ", q.fps, " fps where ", first.file, " is at ",
              first.fps, " fps: the result and the truth must have the same frame rate");
      }
    }
    out << "Evaluating";
    if (!motion_path.empty()) out << " motion " << motion_path;
    if (!subject_path.empty()) out << ", subject " << subject_path;
    if (!markers_path.empty()) out << ", keypoints " << markers_path;
    out << "\n";
    if (in.detections) out << "Detections " << keypoints_path << " (" << detections->numCameras() << " cameras)\n";
    if (have_truth) out << "Truth      " << truth_dir << " (" << set_name << ")\n";
    if (in.walkway) out << "Walkway    " << walkway_path << " (" << walkway->size() << " footfalls)\n";

    const metrics::Evaluation ev = metrics::evaluate(in);
    printReport(out, ev);
    if (!json_path.empty()) {
      io::writeEvaluationJson(json_path, ev);
      out << "\nWrote " << json_path << "\n";
    }
    return 0;
  });
}

}  // namespace mmc::tools
