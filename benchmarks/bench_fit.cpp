// mmc_bench_fit: biomechanical fitting (fit/subject_fit.hpp) in the synthetic world. A check first (a 3 s session's
// true markers fitted: knee and hip flexion against the true motion), then with --table the accuracy table (inputs:
// true markers, the detector's aim points, spline reconstruction, robust triangulation; 3 seeds, 1.0 m/s) and the
// solver-settings table (linear solver, trust region, analytic vs autodiff, threads), then Google Benchmark timings
// of the whole subject fit of a 10 s trial and of one warm-started tracking IK frame.
#include "common.hpp"

#include <mmc/fit/subject_fit.hpp>
#include <mmc/io/load_model.hpp>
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

void BM_TrackingIkFrame(benchmark::State& state) {
  const synth::SyntheticSession& s = timingSession();
  const auto& model = movi87().model;
  const MarkerTrajectories& markers = s.sets.front().observations.aim;
  const fit::MarkerBinding binding = fit::bindMarkers(model, markers, "aim points");
  const Subject& truth = s.sets.front().subject.body;
  Eigen::Matrix3Xd scales = Eigen::Matrix3Xd::Ones(3, model.numScaleGroups()), offsets = model.markerOffsets();
  for (int g = 0; g < truth.numScaleGroups(); ++g) scales.col(model.findScaleGroup(truth.scale_group_names[g])) = truth.group_scales.col(g);
  fit::IkSolver solver(model, {});
  std::vector<Eigen::Matrix3Xd> targets(markers.frames);
  std::vector<Eigen::VectorXd> weights(markers.frames);
  for (int f = 0; f < markers.frames; ++f)
    fit::frameTargets(model, markers, binding, f, 0.0, targets[f], weights[f]);
  Eigen::VectorXd q;
  solver.solveCold(scales.data(), offsets.data(), targets[0], weights[0], q);
  int f = 0;
  long iterations = 0;
  for (auto _ : state) {
    f = (f + 1) % markers.frames;
    if (f == 0) solver.solveCold(scales.data(), offsets.data(), targets[0], weights[0], q);
    iterations += solver.track(scales.data(), offsets.data(), targets[f], weights[f], q, true).iterations;
  }
  state.counters["LM iterations"] = benchmark::Counter(static_cast<double>(iterations), benchmark::Counter::kAvgIterations);
  state.SetLabel("87 markers, 40 coordinates, warm start from the previous frame");
}
BENCHMARK(BM_TrackingIkFrame)->Unit(benchmark::kMicrosecond);

}  // namespace

int main(int argc, char** argv) {
  bool table = false, quick = false;
  int kept = 1;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--table") == 0)
      table = true;
    else if (std::strcmp(argv[i], "--quick") == 0)
      quick = true;
    else
      argv[kept++] = argv[i];
  }
  argc = kept;
  return mmc::bench::checkThenRunBenchmarks(
      argc, argv, "mmc_bench_fit",
      [&] {
        const bool ok = check();
        if (ok && table) tables(quick);
        return ok;
      },
      "the fit of a session's true markers is off (see the table)");
}
