// mmc_bench_fit: biomechanical fitting (fit/subject_fit.hpp) in the synthetic world and on OpenSim's data. A check first (a 3 s session's
// true markers fitted: knee and hip flexion against the true motion), then with --table the accuracy table (inputs:
// true markers, the detector's aim points, spline reconstruction, robust triangulation; 3 seeds, 1.0 m/s) and the
// solver-settings table (linear solver, trust region, analytic vs autodiff, threads), the OpenSim IK comparisons on
// real marker data (OpenSim's Rajagopal walking trial, Pose2Sim's Balancing trial: per coordinate against OpenSim's
// results; --opensim prints only these), then Google Benchmark timings of the whole subject fit of a 10 s trial, of one warm-started tracking IK
// frame (IkSolver, and for comparison the same frame as a Ceres problem with the analytic or the autodiff marker
// residual) and of IK over OpenSim's walking trial on its .osim model.
#include "common.hpp"

#include <mmc/fit/subject_fit.hpp>
#include <mmc/io/ik_setup.hpp>
#include <mmc/io/load_model.hpp>
#include <mmc/io/mot.hpp>
#include <mmc/io/trc.hpp>
#include <mmc/io/model_files.hpp>
#include <mmc/metrics/model_markers.hpp>
#include <mmc/metrics/truth.hpp>
#include <mmc/synth/world.hpp>
#include <mmc/trajectory/reconstruct.hpp>

#include <algorithm>
#include <chrono>
#include <tuple>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

namespace {

using namespace mmc;

const std::string kModels = std::string(MMC_SOURCE_DIR) + "/models/";

const synth::KeypointSetModel& movi87() {
  static const synth::KeypointSetModel m = [] {
    synth::KeypointSetModel s;
    s.name = "movi87";
    s.model_file = "rajagopal_neck/rajagopal_neck.urdf";
    s.marker_set_file = "rajagopal_neck/markers_movi87.toml";
    s.keypoints = io::readKeypointSet(kModels + "keypoints/movi87.toml");
    s.model = io::loadModel(kModels + s.model_file, kModels + s.marker_set_file);
    return s;
  }();
  return m;
}

synth::SyntheticSession session(std::uint64_t seed, double duration) {
  synth::SessionConfig config;
  config.seed = seed;
  config.duration = duration;
  return synth::generateSession(config, {movi87()});
}

/// Joint-angle figures of a fitted motion against the truth (deg): the mean RMSE of hip, knee and ankle flexion,
/// the largest of those six, and the largest RMSE of every other observed coordinate (mtp is not observed by MOVI).
struct AngleFigures {
  double flexion_mean = NAN, flexion_max = NAN, other_max = NAN;
  std::string other_worst;
};

AngleFigures angleFigures(const Motion& fitted, const Motion& truth) {
  const metrics::JointAngleErrors e = metrics::jointAngleErrors(fitted, truth, movi87().model);
  AngleFigures a;
  double sum = 0.0;
  int n = 0;
  a.flexion_max = 0.0;
  a.other_max = 0.0;
  for (const auto& c : e.coordinates) {
    if (!c.rmse.valid || !std::isfinite(c.rmse.value) || !c.rotational) continue;
    const double deg = c.rmse.value * 180.0 / 3.14159265358979;
    const bool flexion = c.name.rfind("hip_flexion", 0) == 0 || c.name.rfind("knee_angle", 0) == 0 ||
                         c.name.rfind("ankle_angle", 0) == 0;
    if (flexion) {
      sum += deg;
      ++n;
      a.flexion_max = std::max(a.flexion_max, deg);
    } else if (c.name.find("mtp") == std::string::npos && deg > a.other_max) {
      a.other_max = deg;
      a.other_worst = c.name;
    }
  }
  a.flexion_mean = n ? sum / n : NAN;
  return a;
}

/// The seed's marker error against the points the fit was given is in FitResult; here the model markers against
/// the detector's aim points (mm, mean distance).
double meanDistanceMm(const MarkerTrajectories& a, const MarkerTrajectories& b) {
  double sum = 0.0;
  long n = 0;
  for (int k = 0; k < a.numMarkers(); ++k) {
    const auto it = std::find(b.marker_names.begin(), b.marker_names.end(), a.marker_names[k]);
    if (it == b.marker_names.end()) continue;
    const int j = static_cast<int>(it - b.marker_names.begin());
    for (int f = 0; f < std::min(a.frames, b.frames); ++f) {
      const Eigen::Vector3d d = a.point(f, k) - b.point(f, j);
      if (!d.allFinite()) continue;
      sum += d.norm();
      ++n;
    }
  }
  return n ? 1000.0 * sum / n : NAN;
}

struct Row {
  AngleFigures angles;
  double scale_error = NAN, offset_vs_aim_mm = NAN, marker_rms_mm = NAN, seconds = NAN;
  int iterations = 0;
  double final_cost = NAN;
};

Row fitAndScore(const synth::SyntheticSession& s, const MarkerTrajectories& input, const fit::FitOptions& options) {
  const auto& model = movi87().model;
  const auto start = std::chrono::steady_clock::now();
  const fit::FitResult r = fit::fitSubject(model, {input}, options);
  Row row;
  row.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  row.angles = angleFigures(r.trials[0].motion, s.walk.motion);
  const metrics::SubjectErrors se = metrics::subjectErrors(r.subject, s.sets.front().subject.body);
  row.scale_error = se.scale_mean_abs_relative_error.value;
  row.offset_vs_aim_mm =
      meanDistanceMm(metrics::modelMarkerTrajectories(model, r.trials[0].motion, &r.subject), s.sets.front().observations.aim);
  row.marker_rms_mm = 1000.0 * r.trials[0].rms_m;
  row.iterations = r.summary.num_successful_steps + r.summary.num_unsuccessful_steps;
  row.final_cost = r.summary.final_cost;
  return row;
}

/// Tracking only, with the true subject's scales and marker offsets (the published ablation's "known subject").
Row trackKnownSubject(const synth::SyntheticSession& s, const MarkerTrajectories& input) {
  const auto& model = movi87().model;
  const Subject& truth = s.sets.front().subject.body;
  Eigen::Matrix3Xd scales = Eigen::Matrix3Xd::Ones(3, model.numScaleGroups()), offsets = model.markerOffsets();
  for (int g = 0; g < truth.numScaleGroups(); ++g)
    scales.col(model.findScaleGroup(truth.scale_group_names[g])) = truth.group_scales.col(g);
  for (int m = 0; m < truth.numMarkers(); ++m)
    if (model.findMarker(truth.marker_names[m]) >= 0) offsets.col(model.findMarker(truth.marker_names[m])) = truth.marker_offsets.col(m);
  const auto start = std::chrono::steady_clock::now();
  const fit::TrialFit t = fit::trackTrial(model, scales, offsets, input, fit::bindMarkers(model, input, "input"), {});
  Row row;
  row.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  row.angles = angleFigures(t.motion, s.walk.motion);
  row.scale_error = 0.0;
  Subject known = truth;
  row.offset_vs_aim_mm = meanDistanceMm(metrics::modelMarkerTrajectories(model, t.motion, &known), s.sets.front().observations.aim);
  row.marker_rms_mm = 1000.0 * t.rms_m;
  return row;
}

void printRow(const std::string& name, const Row& r) {
  std::printf("%-34s %8.2f %8.2f %8.2f %-16s %7.1f %%  %8.1f %8.1f %6d %10.4g %7.2f\n", name.c_str(),
              r.angles.flexion_mean, r.angles.flexion_max, r.angles.other_max, r.angles.other_worst.c_str(),
              100.0 * r.scale_error, r.offset_vs_aim_mm, r.marker_rms_mm, r.iterations, r.final_cost, r.seconds);
}

void printHeader(const char* title) {
  std::printf("\n%s\n", title);
  std::printf("%-34s %8s %8s %8s %-16s %9s %8s %8s %6s %10s %7s\n", "row", "flex", "flex", "other", "worst other",
              "scales", "vs aim", "marker", "iter", "final", "wall");
  std::printf("%-34s %8s %8s %8s %-16s %9s %8s %8s %6s %10s %7s\n", "", "mean deg", "max deg", "max deg", "",
              "mean err", "mm", "RMS mm", "", "cost", "s");
}

bool check() {
  const synth::SyntheticSession s = session(1, 3.0);
  const Row r = fitAndScore(s, s.sets.front().markers, {});
  printHeader("check: a 3 s session's true markers, default options");
  printRow("true markers, seed 1", r);
  return r.angles.flexion_max < 5.0 && r.marker_rms_mm < 2.0;  // measured 3.2 deg, 0.2 mm
}

void tables(bool quick) {
  const std::vector<std::uint64_t> seeds = quick ? std::vector<std::uint64_t>{1} : std::vector<std::uint64_t>{1, 2, 3};
  printHeader("accuracy: 10 s sessions at 1.0 m/s, MOVI 87, default fit options");
  for (std::uint64_t seed : seeds) {
    const synth::SyntheticSession s = session(seed, 10.0);
    const std::string tag = " seed " + std::to_string(seed);
    printRow("true markers" + tag, fitAndScore(s, s.sets.front().markers, {}));
    printRow("aim points" + tag, fitAndScore(s, s.sets.front().observations.aim, {}));
    for (auto method : {trajectory::ReconstructionMethod::kSpline, trajectory::ReconstructionMethod::kRobust}) {
      trajectory::ReconstructionOptions ro;
      ro.method = method;
      const auto rec = trajectory::reconstruct(s.rig, s.sets.front().observations.subject, movi87().keypoints, ro);
      printRow(std::string(trajectory::methodName(method)) + " reconstruction" + tag,
               fitAndScore(s, rec.markers, {}));
    }
  }
  printHeader("scaling from the dynamic trial vs a known subject (seed 1, 10 s, spline reconstruction): tracking only");
  {
    const synth::SyntheticSession s = session(1, 10.0);
    trajectory::ReconstructionOptions ro;
    const auto rec = trajectory::reconstruct(s.rig, s.sets.front().observations.subject, movi87().keypoints, ro);
    printRow("fitted subject", fitAndScore(s, rec.markers, {}));
    printRow("known subject (true scales, offsets)", trackKnownSubject(s, rec.markers));
  }
  printHeader("solver settings: seed 1, 10 s, spline reconstruction");
  const synth::SyntheticSession s = session(1, 10.0);
  trajectory::ReconstructionOptions ro;
  const auto rec = trajectory::reconstruct(s.rig, s.sets.front().observations.subject, movi87().keypoints, ro);
  struct Setting {
    const char* name;
    ceres::LinearSolverType solver;
    ceres::TrustRegionStrategyType trust;
    bool autodiff;
    int threads;
  };
  const std::vector<Setting> settings = {
      {"DENSE_SCHUR LM analytic", ceres::DENSE_SCHUR, ceres::LEVENBERG_MARQUARDT, false, 1},
      {"DENSE_SCHUR LM analytic 2 threads", ceres::DENSE_SCHUR, ceres::LEVENBERG_MARQUARDT, false, 2},
      {"SPARSE_SCHUR LM analytic", ceres::SPARSE_SCHUR, ceres::LEVENBERG_MARQUARDT, false, 1},
      {"SPARSE_NORMAL_CHOLESKY LM", ceres::SPARSE_NORMAL_CHOLESKY, ceres::LEVENBERG_MARQUARDT, false, 1},
      {"ITERATIVE_SCHUR LM", ceres::ITERATIVE_SCHUR, ceres::LEVENBERG_MARQUARDT, false, 1},
      {"DENSE_SCHUR DOGLEG analytic", ceres::DENSE_SCHUR, ceres::DOGLEG, false, 1},
      {"DENSE_SCHUR LM autodiff", ceres::DENSE_SCHUR, ceres::LEVENBERG_MARQUARDT, true, 1},
  };
  for (const Setting& st : settings) {
    if (quick && st.autodiff) continue;
    fit::FitOptions o;
    o.linear_solver = st.solver;
    o.trust_region = st.trust;
    o.autodiff = st.autodiff;
    o.threads = st.threads;
    printRow(st.name, fitAndScore(s, rec.markers, o));
  }
  printHeader("priors: seed 1, 10 s, spline reconstruction (offset weights anatomical / tracking, scale prior)");
  for (const auto& [a, t, w] : std::vector<std::tuple<double, double, double>>{
           {100.0, 10.0, 0.2}, {10.0, 1.0, 0.2}, {1.0, 0.1, 0.2}, {0.1, 0.01, 0.2}, {0.01, 0.001, 0.01}}) {
    fit::FitOptions o;
    o.anatomical_offset_weight = a;
    o.tracking_offset_weight = t;
    o.scale_prior_weight = w;
    char name[64];
    std::snprintf(name, sizeof name, "offsets %g / %g, scales %g", a, t, w);
    printRow(name, fitAndScore(s, rec.markers, o));
  }
  printHeader("joint limits: seed 1, 10 s, spline reconstruction");
  for (int mode = 0; mode < 3; ++mode) {
    fit::FitOptions o;
    o.ik.soft_limits = mode == 0;
    o.ik.hard_limits = mode == 1;
    printRow(mode == 0 ? "soft limits, weight 5" : mode == 1 ? "hard limits" : "no limits", fitAndScore(s, rec.markers, o));
  }
}

// OpenSim's data: model, IK set-up, .trc (Y-up), reference coordinates; `row_of(frame)` maps a .trc frame to a
// reference row (-1: none).
struct OpenSimTrial {
  const char* name;
  std::string osim, setup, trc, reference;
  double reference_rate;  ///< rows per second of the reference, from reference_start
  double reference_start;
};

const std::string kData = std::string(MMC_SOURCE_DIR) + "/../shared/data/";
const std::string kWalk = kData + "opensim-rajagopal-walk/OpenSim/Examples/Moco/example3DWalking/";
const std::string kP2s = kData + "pose2sim-demo/";

std::vector<OpenSimTrial> openSimTrials() {
  const std::string batch = kP2s + "batch_8de51c7/Pose2Sim/";
  const std::string trial = batch + "S00_Demo_BatchSession/S00_P00_SingleParticipant/S00_P00_OpenSim/";
  return {{"Rajagopal walk (vs RRA-adjusted IK)", kWalk + "subject_walk_scaled.osim", kWalk + "ik_tasks_walk.xml",
           kWalk + "markers_walk.trc", kWalk + "coordinates.sto", 1000.0, 0.45},
          {"Pose2Sim balancing (vs their IK)", trial + "Model_Pose2Sim_body25b_scaled.osim",
           batch + "OpenSim_Setup/IK_Setup_Pose2Sim_Body25b.xml",
           kP2s + "session_a948c20/Pose2Sim/S00_Demo_Session/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial/"
                  "pose-3d/S00_P00_T01_BalancingTrial_0-100_filt_butterworth.trc",
           trial + "S00_P00_T01_BalancingTrial_filt_butterworth_0-100_body25b.mot", 60.0, 0.0}};
}

struct LoadedTrial {
  kinematics::Model<double> model;
  MarkerTrajectories markers;
  fit::MarkerBinding binding;
  std::vector<costs::CoordinateTerm> tasks;
};

LoadedTrial loadTrial(const OpenSimTrial& t) {
  LoadedTrial l;
  l.model = io::loadModel(t.osim);
  const io::IkSetup setup = io::readIkSetup(t.setup);
  io::applyIkMarkerWeights(l.model, setup);
  for (const auto& task : io::coordinateTasks(l.model, setup))
    l.tasks.push_back({task.coordinate, task.value, task.value, task.weight});
  io::TrcReadOptions trc;
  trc.axes = io::TrcAxes::kOpenSimYUp;
  l.markers = io::readTrc(t.trc, trc);
  l.binding = fit::bindMarkers(l.model, l.markers, t.trc);
  return l;
}

fit::TrialFit ikOf(const LoadedTrial& l, fit::FitOptions options) {
  options.ik.tasks = l.tasks;
  const Eigen::Matrix3Xd scales = Eigen::Matrix3Xd::Ones(3, l.model.numScaleGroups());
  return fit::trackTrial(l.model, scales, l.model.markerOffsets(), l.markers, l.binding, options, nullptr, "ik");
}

/// RMS over frames and weighted markers of the model's markers (at q_of(f)) against the measured ones (mm).
template <typename Q>
double markerRmsMm(const LoadedTrial& l, const std::vector<int>& frames, Q q_of) {
  kinematics::Data<double> d(l.model);
  double sum = 0.0;
  int n = 0;
  for (int f : frames) {
    kinematics::computeMarkers(l.model, d, q_of(f));
    for (int m = 0; m < l.model.numMarkers(); ++m) {
      const int j = l.binding.column[m];
      if (j < 0 || l.model.marker(m).weight <= 0.0 || !l.markers.point(f, j).allFinite()) continue;
      sum += (d.marker_positions.col(m) - l.markers.point(f, j)).squaredNorm();
      ++n;
    }
  }
  return n ? 1000.0 * std::sqrt(sum / n) : NAN;
}

void openSimTables() {
  for (const OpenSimTrial& t : openSimTrials()) {
    const LoadedTrial l = loadTrial(t);
    io::MotReadOptions mo;
    mo.is_translational = [&](const std::string& n) {
      const int c = l.model.findCoordinate(n);
      return c < 0 || !l.model.coordinate(c).rotational;
    };
    const io::MotFile ref = io::readMot(t.reference, mo);
    auto rowOf = [&](int f) {
      const double time = f / l.markers.fps - t.reference_start;
      const long r = std::lround(time * t.reference_rate);
      return r >= 0 && r < ref.motion.frames ? static_cast<int>(r) : -1;
    };
    std::vector<int> common;
    for (int f = 0; f < l.markers.frames; ++f)
      if (rowOf(f) >= 0) common.push_back(f);
    fit::FitOptions opensim_like;  // OpenSim's IK: weighted least squares, no limit terms
    opensim_like.ik.huber_m = INFINITY;
    opensim_like.ik.soft_limits = false;
    opensim_like.ik.outlier_m = INFINITY;
    const auto t0 = std::chrono::steady_clock::now();
    const fit::TrialFit ours = ikOf(l, {});
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const fit::TrialFit ls = ikOf(l, opensim_like);
    auto refQ = [&](int f) {
      Eigen::VectorXd q = l.model.defaultCoordinates();
      for (int k = 0; k < ref.motion.numCoordinates(); ++k) {
        const int c = l.model.findCoordinate(ref.motion.coordinate_names[k]);
        if (c >= 0) q[c] = ref.motion.at(rowOf(f), k);
      }
      return q;
    };
    std::printf("\nOpenSim IK comparison: %s; %d frames (%zu with a reference row), %d of %d markers weighted\n",
                t.name, l.markers.frames, common.size(), l.binding.bound, l.model.numMarkers());
    std::printf("  marker RMS: mmc default %.1f mm, mmc least squares no limits %.1f mm, at the reference's "
                "coordinates %.1f mm; mmc IK %.0f frames/s\n",
                markerRmsMm(l, common, [&](int f) { return Eigen::VectorXd(ours.motion.row(f)); }),
                markerRmsMm(l, common, [&](int f) { return Eigen::VectorXd(ls.motion.row(f)); }),
                markerRmsMm(l, common, refQ), l.markers.frames / seconds);
    std::printf("  %-22s %14s %14s   (RMS difference to the reference over the common frames; deg or mm)\n",
                "coordinate", "mmc default", "least squares");
    for (int k = 0; k < ref.motion.numCoordinates(); ++k) {
      const int c = l.model.findCoordinate(ref.motion.coordinate_names[k]);
      if (c < 0 || l.model.coordinate(c).locked) continue;
      const double unit = l.model.coordinate(c).rotational ? 180.0 / M_PI : 1000.0;
      double a = 0.0, b = 0.0;
      for (int f : common) {
        a += std::pow(ours.motion.at(f, c) - ref.motion.at(rowOf(f), k), 2);
        b += std::pow(ls.motion.at(f, c) - ref.motion.at(rowOf(f), k), 2);
      }
      std::printf("  %-22s %14.2f %14.2f\n", l.model.coordinate(c).name.c_str(), unit * std::sqrt(a / common.size()),
                  unit * std::sqrt(b / common.size()));
    }
  }
}

void BM_OpenSimWalkIk(benchmark::State& state) {
  static const LoadedTrial l = loadTrial(openSimTrials()[0]);
  for (auto _ : state) benchmark::DoNotOptimize(ikOf(l, {}));
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(l.markers.frames), benchmark::Counter::kIsIterationInvariantRate);
  state.SetLabel("238 frames, 41 markers, subject_walk_scaled.osim (OpenSim: ~17 frames/s)");
}
BENCHMARK(BM_OpenSimWalkIk)->Unit(benchmark::kMillisecond);

const synth::SyntheticSession& timingSession() {
  static const synth::SyntheticSession s = session(1, 10.0);
  return s;
}

void BM_SubjectFit(benchmark::State& state) {
  const synth::SyntheticSession& s = timingSession();
  fit::FitOptions o;
  o.autodiff = state.range(0) != 0;
  for (auto _ : state) benchmark::DoNotOptimize(fit::fitSubject(movi87().model, {s.sets.front().observations.aim}, o));
  state.SetLabel(o.autodiff ? "autodiff, 10 s trial, aim points" : "analytic, 10 s trial, aim points");
}
BENCHMARK(BM_SubjectFit)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(1);

/// The tracking benchmarks' frames: the timing session's aim points with the true scales and the model's offsets.
struct TrackingFrames {
  const kinematics::Model<double>& model = movi87().model;
  Eigen::Matrix3Xd scales = Eigen::Matrix3Xd::Ones(3, model.numScaleGroups()), offsets = model.markerOffsets();
  std::vector<Eigen::Matrix3Xd> targets;
  std::vector<Eigen::VectorXd> weights;

  TrackingFrames() {
    const synth::SyntheticSession& s = timingSession();
    const MarkerTrajectories& markers = s.sets.front().observations.aim;
    const fit::MarkerBinding binding = fit::bindMarkers(model, markers, "aim points");
    const Subject& truth = s.sets.front().subject.body;
    for (int g = 0; g < truth.numScaleGroups(); ++g)
      scales.col(model.findScaleGroup(truth.scale_group_names[g])) = truth.group_scales.col(g);
    targets.resize(markers.frames);
    weights.resize(markers.frames);
    for (int f = 0; f < markers.frames; ++f) fit::frameTargets(model, markers, binding, f, 0.0, targets[f], weights[f]);
  }
  int frames() const { return static_cast<int>(targets.size()); }
};

const TrackingFrames& trackingFrames() {
  static const TrackingFrames t;
  return t;
}

void BM_TrackingIkFrame(benchmark::State& state) {
  const TrackingFrames& t = trackingFrames();
  fit::IkSolver solver(t.model, {});
  // As trackTrial: the start extrapolated from the previous two frames (the first frame after a cold one: the previous).
  Eigen::VectorXd q, before, last;
  solver.solveCold(t.scales.data(), t.offsets.data(), t.targets[0], t.weights[0], q);
  int f = 0;
  bool have_before = false;
  long iterations = 0;
  for (auto _ : state) {
    f = (f + 1) % t.frames();
    if (f == 0) {
      solver.solveCold(t.scales.data(), t.offsets.data(), t.targets[0], t.weights[0], q);
      have_before = false;
    }
    last = q;
    iterations +=
        solver.track(t.scales.data(), t.offsets.data(), t.targets[f], t.weights[f], q, true, have_before ? &before : nullptr)
            .iterations;
    before.swap(last);
    have_before = true;
  }
  state.counters["LM iterations"] = benchmark::Counter(static_cast<double>(iterations), benchmark::Counter::kAvgIterations);
  state.SetLabel("87 markers, 40 coordinates, warm start extrapolated from the previous two frames");
}
BENCHMARK(BM_TrackingIkFrame)->Unit(benchmark::kMicrosecond);

/// The same frames as a Ceres problem each, built per frame (the frame's coordinates only; the same Huber loss,
/// weights and soft limits; the locked coordinates held; Ceres' default LM and tolerances, dense normal Cholesky),
/// from the same extrapolated starts (without the check): the marker residual analytic (MarkerCost on shared frame
/// kinematics, as the subject fit) or its autodiff twin (MarkerCostFunctor, Jets of 4).
void BM_TrackingIkFrameCeres(benchmark::State& state) {
  const TrackingFrames& t = trackingFrames();
  const bool autodiff = state.range(0) != 0;
  const int nq = t.model.numCoordinates();
  Eigen::Matrix3Xd scales = t.scales, offsets = t.offsets;  // constant blocks
  const std::vector<costs::CoordinateTerm> terms = fit::IkSolver(t.model, {}).coordinateTerms();
  std::vector<int> locked;
  for (int c = 0; c < nq; ++c)
    if (t.model.coordinate(c).locked) locked.push_back(c);
  auto jets = std::make_shared<costs::JetKinematics<4>>(t.model);
  Eigen::VectorXd cold, q, previous, before;  // frame 0 from its cold IK, as BM_TrackingIkFrame
  fit::IkSolver(t.model, {}).solveCold(t.scales.data(), t.offsets.data(), t.targets[0], t.weights[0], cold);
  previous = before = cold;
  int f = 0;
  long iterations = 0;
  for (auto _ : state) {
    f = (f + 1) % t.frames();
    q = f == 0 ? cold : Eigen::VectorXd(2.0 * previous - before);
    costs::FrameKinematics frame(t.model, q.data(), scales.data(), offsets.data());
    costs::FrameKinematicsCallback callback({&frame});
    ceres::Problem::Options problem_options;
    if (!autodiff) problem_options.evaluation_callback = &callback;
    ceres::Problem problem(problem_options);
    for (int m = 0; m < t.model.numMarkers(); ++m) {
      if (!(t.weights[f][m] > 0.0)) continue;
      ceres::CostFunction* cost =
          autodiff ? costs::MarkerCostFunctor<4>::Create(t.model, m, t.targets[f].col(m), scales, offsets, jets)
                   : new costs::MarkerCost(t.model, m, t.targets[f].col(m), &frame);
      std::vector<double*> blocks{q.data()};
      for (int g : costs::markerScaleGroups(t.model, m)) blocks.push_back(scales.col(g).data());
      blocks.push_back(offsets.col(m).data());
      problem.AddResidualBlock(
          cost, new ceres::ScaledLoss(new ceres::HuberLoss(0.03), t.weights[f][m], ceres::TAKE_OWNERSHIP), blocks);
      for (std::size_t k = 1; k < blocks.size(); ++k) problem.SetParameterBlockConstant(blocks[k]);
    }
    problem.AddResidualBlock(new costs::CoordinateTermsCost(nq, terms), nullptr, q.data());
    problem.SetManifold(q.data(), new ceres::SubsetManifold(nq, locked));
    ceres::Solver::Options options;
    options.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    iterations += summary.num_successful_steps + summary.num_unsuccessful_steps;
    before = f == 0 ? q : previous;
    previous = q;
  }
  state.counters["LM iterations"] = benchmark::Counter(static_cast<double>(iterations), benchmark::Counter::kAvgIterations);
  state.SetLabel(autodiff ? "Ceres, autodiff marker residual" : "Ceres, analytic marker residual");
}
BENCHMARK(BM_TrackingIkFrameCeres)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace

int main(int argc, char** argv) {
  bool table = false, quick = false, opensim_only = false;
  int kept = 1;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--table") == 0)
      table = true;
    else if (std::strcmp(argv[i], "--quick") == 0)
      quick = true;
    else if (std::strcmp(argv[i], "--opensim") == 0)
      opensim_only = true;
    else
      argv[kept++] = argv[i];
  }
  argc = kept;
  return mmc::bench::checkThenRunBenchmarks(
      argc, argv, "mmc_bench_fit",
      [&] {
        const bool ok = check();
        if (ok && table) tables(quick);
        if (ok && (table || opensim_only)) openSimTables();
        return ok;
      },
      "the fit of a session's true markers is off (see the table)");
}
