// `mmc fit`: 3D marker trajectories (.trc) of one subject's trials -> the subject (body scales, marker offsets) and
// every trial's joint angles (.mot), the model's markers (.trc) and a residual report. `mmc ik`: the joint angles
// of trials for a known subject (a subject TOML from `mmc fit`, or the unscaled model).
#include "commands.hpp"

#include <mmc/fit/subject_fit.hpp>
#include <mmc/io/atomic_file.hpp>
#include <mmc/io/ik_setup.hpp>
#include <mmc/io/json.hpp>
#include <mmc/io/load_model.hpp>
#include <mmc/io/mot.hpp>
#include <mmc/io/subject_toml.hpp>
#include <mmc/io/trc.hpp>
#include <mmc/io/trc_checks.hpp>
#include <mmc/metrics/model_markers.hpp>

#include <CLI/CLI.hpp>

#include <cmath>
#include <filesystem>
#include <iomanip>

namespace mmc::tools {
namespace {

namespace fs = std::filesystem;

/// The options `mmc fit` and `mmc ik` share.
struct FitCommandLine {
  std::string model = "rajagopal_neck/rajagopal_neck.urdf", markers = "rajagopal_neck/markers_movi87.toml";
  std::string out, axes = "world", solver = "dense_schur", setup;
  std::vector<std::string> trials;
  fit::FitOptions options;
  bool no_limits = false;

  void add(CLI::App& app) {
    app.add_option("--model", model,
                   "the model (URDF, sidecar or OpenSim .osim; a path, or relative to the models folder)")
        ->capture_default_str();
    markers_option = app.add_option("--markers", markers,
                                    "the model's marker set, named as the .trc's points (an .osim: its own markers "
                                    "unless given)")
                         ->capture_default_str();
    app.add_option("--setup", setup,
                   "an OpenSim IK set-up or IK tasks file (.xml): its marker weights (markers without an applied "
                   "task get weight 0) and coordinate tasks")
        ->check(CLI::ExistingFile);
    app.add_option("--out,-o", out, "output folder (created when missing)")->required();
    app.add_option("trials", trials, "the trials' 3D marker trajectories (.trc)")->required()->check(CLI::ExistingFile);
    app.add_option("--axes", axes, "axes of the .trc files: world (Z up, as mmc writes) or opensim (Y up)")
        ->check(CLI::IsMember({"world", "opensim"}))
        ->capture_default_str();
    app.add_option("--huber", options.ik.huber_m, "Huber knee of the marker distance (m)")
        ->check(CLI::PositiveNumber)
        ->capture_default_str();
    app.add_option("--limit-weight", options.ik.joint_limit_weight, "soft joint limit weight (published: 5)")
        ->check(CLI::NonNegativeNumber)
        ->capture_default_str();
    app.add_flag("--no-limits", no_limits, "no joint limit term");
    app.add_flag("--hard-limits", options.ik.hard_limits, "hold the coordinates inside their ranges (no soft term)");
    app.add_option("--min-confidence", options.min_confidence, "points at or below this confidence are not used")
        ->check(CLI::Range(0.0, 1.0))
        ->capture_default_str();
  }

  std::string resolve(const std::string& path) const { return fs::exists(path) ? path : findModelFile(path); }

  /// The model with its marker set (an .osim keeps its own markers unless --markers is given) and the IK set-up's
  /// marker weights and coordinate tasks applied (the tasks go into options.ik.tasks). Warnings go to `err`.
  kinematics::Model<double> loadModel(std::ostream& err) {
    const std::string model_path = resolve(model);
    const bool own_markers = fs::path(model_path).extension() == ".osim" && markers_option->count() == 0;
    kinematics::Model<double> m = io::loadModel(model_path, own_markers ? std::string() : resolve(markers));
    if (!setup.empty()) {
      const io::IkSetup ik_setup = io::readIkSetup(setup);
      for (const std::string& name : io::applyIkMarkerWeights(m, ik_setup))
        err << "warning: " << setup << ": marker task '" << name << "' has no marker in the model\n";
      for (const io::CoordinateTask& t : io::coordinateTasks(m, ik_setup))
        options.ik.tasks.push_back({t.coordinate, t.value, t.value, t.weight});
    }
    return m;
  }

 private:
  CLI::Option* markers_option = nullptr;
};

std::string stem(const std::string& path) { return fs::path(path).stem().string(); }

std::vector<bool> rotationalFlags(const kinematics::Model<double>& model) {
  std::vector<bool> flags;
  for (const auto& c : model.coordinates()) flags.push_back(c.rotational);
  return flags;
}

/// Writes one trial's motion (.mot, unsolved frames interpolated) and model markers (.trc); returns the number of
/// interpolated frames.
int writeTrial(const kinematics::Model<double>& model, const Subject& subject, fit::TrialFit& trial,
               const fs::path& folder, const std::string& name) {
  Motion filled = trial.motion;
  const int interpolated = fit::interpolateMissingFrames(filled);
  io::writeMot(folder / (name + ".mot"), filled, rotationalFlags(model), name);
  io::writeTrc(folder / (name + "_model_markers.trc"), metrics::modelMarkerTrajectories(model, trial.motion, &subject));
  return interpolated;
}

nlohmann::json trialReport(const fit::TrialFit& trial, const std::string& name) {
  nlohmann::json frames = nlohmann::json::array();
  for (const auto& f : trial.frames)
    frames.push_back({{"solved", f.solved}, {"markers", f.markers}, {"rms_mm", io::jsonNumber(1000.0 * f.rms_m)},
                      {"max_mm", io::jsonNumber(1000.0 * f.max_m)}, {"restarted", f.restarted}, {"outliers", f.outliers}});
  return {{"trial", name},
          {"frames", trial.motion.frames},
          {"solved_frames", trial.solved_frames},
          {"restarted_frames", trial.restarted_frames},
          {"outlier_points", trial.outlier_points},
          {"rms_mm", io::jsonNumber(1000.0 * trial.rms_m)},
          {"per_frame", frames}};
}

void printTrial(std::ostream& out, const fit::TrialFit& trial, const std::string& name, int interpolated) {
  out << "  " << name << ": " << trial.solved_frames << " of " << trial.motion.frames << " frames solved ("
      << interpolated << " interpolated in the .mot), marker RMS " << std::fixed << std::setprecision(1)
      << 1000.0 * trial.rms_m << " mm over the points kept, " << trial.outlier_points << " outlier points dropped, "
      << trial.restarted_frames << " tracking restarts\n";
}

std::vector<MarkerTrajectories> readTrials(const FitCommandLine& cl) {
  io::TrcReadOptions trc;
  trc.axes = cl.axes == "opensim" ? io::TrcAxes::kOpenSimYUp : io::TrcAxes::kWorld;
  std::vector<MarkerTrajectories> trials;
  for (const auto& path : cl.trials) trials.push_back(io::readTrcChecked(path, trc));  // vertical axis, left/right
  return trials;
}

template <typename Progress>
Progress progressPrinter(std::ostream& err, std::string& last) {
  return [&err, &last](const std::string& stage, int done, int total) {
    if (stage != last && !last.empty()) err << "\n";
    err << "\r" << stage << ": " << done << " of " << total << std::flush;
    last = stage;
  };
}

}  // namespace

int runFit(int argc, char** argv, std::ostream& out, std::ostream& err) {
  CLI::App app{"Fit a subject (body scales, marker offsets) and every trial's joint angles to 3D marker trajectories",
               "mmc fit"};
  FitCommandLine cl;
  cl.add(app);
  app.add_option("--sample-frames", cl.options.max_sample_frames, "frames of the subject fit across trials (seed: 150)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--solver", cl.solver, "linear solver of the subject fit")
      ->check(CLI::IsMember({"dense_schur", "sparse_schur", "sparse_normal_cholesky", "iterative_schur"}))
      ->capture_default_str();
  app.add_option("--max-iterations", cl.options.max_iterations, "subject fit iterations at most")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--threads", cl.options.threads, "threads of the subject fit")->check(CLI::PositiveNumber)->capture_default_str();
  app.add_option("--anatomical-offset-weight", cl.options.anatomical_offset_weight,
                 "offset prior weight of anatomical markers")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--tracking-offset-weight", cl.options.tracking_offset_weight, "offset prior weight of tracking markers")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--scale-prior-weight", cl.options.scale_prior_weight, "weight of every scale toward the overall scale")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--symmetry-weight", cl.options.symmetry_prior_weight, "weight of right scales equal to left")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_flag("--autodiff", cl.options.autodiff, "automatic instead of analytic marker Jacobians (for comparison)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e, out, err) == 0 ? 0 : 2;
  }
  return reportErrors("mmc fit", err, [&] {
    cl.options.ik.soft_limits = !cl.no_limits;
    cl.options.linear_solver = cl.solver == "sparse_schur"             ? ceres::SPARSE_SCHUR
                               : cl.solver == "sparse_normal_cholesky" ? ceres::SPARSE_NORMAL_CHOLESKY
                               : cl.solver == "iterative_schur"        ? ceres::ITERATIVE_SCHUR
                                                                       : ceres::DENSE_SCHUR;
    const std::string model_path = cl.resolve(cl.model);
    const kinematics::Model<double> model = cl.loadModel(err);
    const std::vector<MarkerTrajectories> trials = readTrials(cl);
    std::vector<std::string> names;
    for (const auto& t : cl.trials) names.push_back(stem(t));
    std::string last;
    fit::FitResult result =
        fit::fitSubject(model, trials, cl.options, progressPrinter<fit::FitProgress>(err, last), names);
    err << "\n";
    fs::create_directories(cl.out);
    io::SubjectFile subject;
    subject.model = model_path;
    subject.body = result.subject;
    io::writeSubjectToml(fs::path(cl.out) / "subject.toml", subject);
    const bool osim = fs::path(model_path).extension() == ".osim";
    if (osim) io::writeScaledOsim(model_path, model, result.subject, (fs::path(cl.out) / "subject.osim").string());
    out << "Subject fit: " << result.summary.num_successful_steps + result.summary.num_unsuccessful_steps
        << " iterations, cost " << std::scientific << std::setprecision(3) << result.summary.initial_cost << " -> "
        << result.summary.final_cost << std::fixed << std::setprecision(2) << " (" << result.seconds_subject
        << " s; sample IK " << result.seconds_sample_ik << " s, tracking " << result.seconds_tracking
        << " s); overall scale " << std::setprecision(3) << result.initial_overall_scale << " -> "
        << result.overall_scale << "\n";
    nlohmann::json report = {{"overall_scale", result.overall_scale},
                             {"subject_fit", result.summary.BriefReport()},
                             {"seconds", {{"sample_ik", result.seconds_sample_ik},
                                          {"subject", result.seconds_subject},
                                          {"tracking", result.seconds_tracking}}}};
    nlohmann::json markers = nlohmann::json::object();
    for (int m = 0; m < model.numMarkers(); ++m)
      if (result.marker_frames[m])
        markers[model.marker(m).name] = {{"rms_mm", io::jsonNumber(1000.0 * result.marker_rms_m[m])},
                                         {"frames", result.marker_frames[m]}};
    report["markers"] = markers;
    report["trials"] = nlohmann::json::array();
    for (std::size_t t = 0; t < trials.size(); ++t) {
      const int interpolated = writeTrial(model, result.subject, result.trials[t], cl.out, names[t]);
      printTrial(out, result.trials[t], names[t], interpolated);
      report["trials"].push_back(trialReport(result.trials[t], names[t]));
    }
    io::writeFileAtomically(fs::path(cl.out) / "report.json", report.dump(1) + "\n");
    out << "Wrote " << (fs::path(cl.out) / "subject.toml").string()
        << (osim ? ", the scaled model subject.osim (opens in OpenSim 4 with the .mot files)" : "")
        << ", one .mot and one _model_markers.trc per trial, and report.json\n";
    return 0;
  });
}

int runIk(int argc, char** argv, std::ostream& out, std::ostream& err) {
  CLI::App app{"Joint angles of trials for a known subject: per-frame IK, warm-started frame to frame", "mmc ik"};
  FitCommandLine cl;
  std::string subject_path;
  cl.add(app);
  app.add_option("--subject", subject_path, "the subject TOML (from mmc fit); default: the unscaled model")
      ->check(CLI::ExistingFile);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e, out, err) == 0 ? 0 : 2;
  }
  return reportErrors("mmc ik", err, [&] {
    cl.options.ik.soft_limits = !cl.no_limits;
    const kinematics::Model<double> model = cl.loadModel(err);
    Eigen::Matrix3Xd scales = Eigen::Matrix3Xd::Ones(3, model.numScaleGroups());
    Eigen::Matrix3Xd offsets = model.markerOffsets();
    std::vector<std::string> groups, marker_names;
    for (int g = 0; g < model.numScaleGroups(); ++g) groups.push_back(model.scaleGroupName(g));
    for (int m = 0; m < model.numMarkers(); ++m) marker_names.push_back(model.marker(m).name);
    Subject subject(groups, marker_names);
    if (!subject_path.empty()) {
      const Subject given = io::readSubjectToml(subject_path).body;
      for (int g = 0; g < given.numScaleGroups(); ++g) {
        const int mg = model.findScaleGroup(given.scale_group_names[g]);
        check(mg >= 0, subject_path, "scale group '", given.scale_group_names[g], "' is not in the model");
        scales.col(mg) = given.group_scales.col(g);
      }
      for (int m = 0; m < given.numMarkers(); ++m) {
        const int mm = model.findMarker(given.marker_names[m]);
        if (mm >= 0) offsets.col(mm) = given.marker_offsets.col(m);
      }
    }
    subject.group_scales = scales;
    subject.marker_offsets = offsets;
    const std::vector<MarkerTrajectories> trials = readTrials(cl);
    fs::create_directories(cl.out);
    std::string last;
    auto progress = progressPrinter<fit::FitProgress>(err, last);
    for (std::size_t t = 0; t < trials.size(); ++t) {
      const std::string name = stem(cl.trials[t]);
      const fit::MarkerBinding binding = fit::bindMarkers(model, trials[t], cl.trials[t], cl.options.ik.min_markers);
      fit::TrialFit trial = fit::trackTrial(model, scales, offsets, trials[t], binding, cl.options, progress,
                                            "ik " + name);
      err << "\n";
      const int interpolated = writeTrial(model, subject, trial, cl.out, name);
      printTrial(out, trial, name, interpolated);
    }
    return 0;
  });
}

}  // namespace mmc::tools
