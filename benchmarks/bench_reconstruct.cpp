// Trajectory reconstruction in the synthetic gait lab: every method of trajectory::reconstruct() on the same noisy
// MOVI-87 (and Halpe-26) detections, scored by metrics::evaluate against the session's truth and walkway; then
// Google Benchmark timings of the spline fit.
//
// Each row is a scenario x method over seeds 1-3 (10 s walks, 10 cameras unless said, the default subject draw and
// second person). Columns:
// - points: reported / frames x keypoints; "seen": of the points that >= 2 cameras saw (confidence > 0.5) within
//   0.5 s, the share reported (the goal: all of them);
// - median, p95, max, mean: distance of the 3D keypoints to the points the detector aims at (the true markers moved
//   by each keypoint's bias on the body; mm; median and p95 are seed means,
//   max the worst of all seeds, mean pooled);
// - jitter: RMS acceleration of the reported keypoints (second differences at the frame rate, over runs of three
//   finite frames) over the truth's on the same points (1.00 = as smooth as the truth);
// - GC_5 of the keypoints reprojected into the detections (confidence >= 0.5), pooled;
// - footfalls found / walkway, and step / stride / width errors (mean +- sigma_IQR, mm) against the walkway;
// - seconds: wall time of the reconstruction per 10 s trial on this machine (one thread).
//
// Usage: see --help (kHelp at the bottom): --table-only, --quick (the default scenario only), --diagnose (where the
// errors are), --methods=, --seeds=, --set=NAME=VALUE (change a ReconstructionOptions field), Google Benchmark flags. Exits 1 if the spline fit is not better than robust triangulation on the
// default scenario's median and p95 (a broken fit).
#include <mmc/io/load_model.hpp>
#include <mmc/io/model_files.hpp>
#include <mmc/metrics/evaluation.hpp>
#include <mmc/synth/session.hpp>
#include <mmc/synth/world.hpp>
#include <mmc/trajectory/reconstruct.hpp>

#include <benchmark/benchmark.h>

#include "common.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace {

using namespace mmc;

const std::string kModels = std::string(MMC_SOURCE_DIR) + "/models/";
std::vector<std::uint64_t> g_seeds = {1, 2, 3};
/// The options every run starts from (ReconstructionOptions{} unless --set changes them); the method is set per row.
trajectory::ReconstructionOptions g_options;
bool g_diagnose = false;
bool g_no_table = false;
std::string g_scenario_filter;  // --scenarios=: rows whose scenario name contains one of these (comma-separated)

synth::KeypointSetModel keypointSetModel(const std::string& name, const std::string& file) {
  synth::KeypointSetModel m;
  m.name = name;
  m.model_file = "rajagopal_neck/rajagopal_neck.urdf";
  m.marker_set_file = "rajagopal_neck/markers_" + file + ".toml";
  m.keypoints = io::readKeypointSet(kModels + "keypoints/" + file + ".toml");
  m.model = io::loadModel(kModels + m.model_file, kModels + m.marker_set_file);
  return m;
}

const synth::KeypointSetModel& movi87() {
  static const synth::KeypointSetModel m = keypointSetModel("movi87", "movi87");
  return m;
}
const synth::KeypointSetModel& halpe26() {
  static const synth::KeypointSetModel m = keypointSetModel("halpe26", "halpe26");
  return m;
}

struct Scenario {
  std::string name;
  synth::SessionConfig config;
  bool halpe = false;
};

std::vector<Scenario> scenarios(bool quick) {
  std::vector<Scenario> s;
  auto add = [&](const std::string& name, auto&& change, bool halpe = false) {
    Scenario scenario{name, {}, halpe};
    change(scenario.config);
    synth::SessionConfig& c = scenario.config;
    c.duration = c.gait.speed * 10.0 <= synth::walkwayPath(c.room).length() ? 10.0 : 0.0;
    s.push_back(scenario);
  };
  add("normal 1.0 m/s", [](synth::SessionConfig&) {});
  if (quick) return s;
  add("normal 0.6 m/s", [](synth::SessionConfig& c) { c.gait.speed = 0.6; });
  add("normal 1.4 m/s", [](synth::SessionConfig& c) { c.gait.speed = 1.4; });
  for (synth::Impairment i : {synth::Impairment::FootDrop, synth::Impairment::StiffKnee,
                              synth::Impairment::HipCircumduction, synth::Impairment::AsymmetricSteps}) {
    add(std::string(synth::toString(i)) + " 1.0", [&](synth::SessionConfig& c) { c.gait.impairment = i; });
  }
  add("8 cameras 1.0 m/s", [](synth::SessionConfig& c) { c.rig.cameras = 8; });
  add("no second person", [](synth::SessionConfig& c) { c.second_person.enabled = false; });
  add("Halpe-26 1.0 m/s", [](synth::SessionConfig&) {}, true);
  return s;
}

struct Figures {
  std::size_t points = 0, total = 0, seen = 0, seen_reported = 0;
  metrics::ErrorSummary distance_mm;
  double max_mm = 0.0;
  double acceleration_ss = 0.0, truth_acceleration_ss = 0.0;
  std::size_t gc_within = 0, gc_detections = 0;
  std::size_t footfalls = 0, walkway = 0;
  std::vector<double> step, stride, width;
  double seconds = 0.0;
};

void append(std::vector<double>& to, const std::vector<double>& from) { to.insert(to.end(), from.begin(), from.end()); }

/// --diagnose: where the large errors are, pooled over the seeds of the default scenario, per method.
struct Diagnosis {
  struct Bin {
    std::vector<double> errors_mm;
    std::size_t missing = 0;  // seen by >= 2 confident cameras within 0.5 s, but not reported
  };
  std::map<std::string, Bin> bins;  // "<group>: <bin>"
  std::map<std::string, Bin> keypoints;
  std::vector<std::pair<double, std::string>> worst;  // error, description
};
std::map<trajectory::ReconstructionMethod, Diagnosis> g_diagnosis;

void collectDiagnosis(const synth::SyntheticSession& session, const MarkerTrajectories& keypoints,
                      trajectory::ReconstructionMethod method) {
  Diagnosis& d = g_diagnosis[method];
  const synth::Observations& o = session.sets.front().observations;
  const Detections& det = o.subject;
  const MarkerTrajectories& aim = o.aim;
  const int F = keypoints.frames, K = keypoints.numMarkers(), C = det.numCameras();
  const std::vector<char> seen = trajectory::detail::supportMask(det, 0.5, static_cast<int>(0.5 * det.fps), 2);
  for (int f = 0; f < F; ++f) {
    int swapped = 0;
    for (int c = 0; c < C; ++c) swapped += o.identity_swapped[static_cast<std::size_t>(f) * C + c] != 0;
    for (int k = 0; k < K; ++k) {
      if (!aim.point(f, k).allFinite()) continue;
      const bool finite = keypoints.point(f, k).allFinite();
      const bool s = seen[static_cast<std::size_t>(f) * K + k];
      double accel = NAN;
      if (f >= 1 && f + 1 < F)
        accel = ((aim.point(f - 1, k) - 2.0 * aim.point(f, k) + aim.point(f + 1, k)) * det.fps * det.fps).norm();
      int confident = 0, low = 0, occluded = 0;
      for (int c = 0; c < C; ++c) {
        const double conf = det.confidence(f, c, k);
        if (!std::isfinite(det.u(f, c, k))) continue;
        confident += conf > 0.5;
        low += conf > 0.1 && conf <= 0.5;
        occluded += o.occluded[(static_cast<std::size_t>(f) * C + c) * K + k] != 0;
      }
      const std::string accel_bin = !std::isfinite(accel) ? "-" : accel < 10 ? "a<10" : accel < 30 ? "a10-30"
                                    : accel < 60 ? "a30-60" : "a>=60";
      const std::string views_bin = confident == 0 ? "c0" : confident == 1 ? "c1" : confident == 2 ? "c2"
                                    : confident <= 4 ? "c3-4" : "c5+";
      std::vector<std::string> groups = {"accel m/s2: " + accel_bin, "confident views: " + views_bin,
                                         std::string("identity swaps in frame: ") + (swapped ? "yes" : "no")};
      for (const std::string& g : groups) {
        if (finite) d.bins[g].errors_mm.push_back(1000.0 * (keypoints.point(f, k) - aim.point(f, k)).norm());
        else if (s) ++d.bins[g].missing;
      }
      const std::string& name = keypoints.marker_names[k];
      if (finite) {
        const double e = 1000.0 * (keypoints.point(f, k) - aim.point(f, k)).norm();
        d.keypoints[name].errors_mm.push_back(e);
        if (e > 40.0) {
          char text[256];
          std::snprintf(text, sizeof text, "seed %llu frame %d %s: %.0f mm, accel %.0f, %d confident %d low %d occluded, %d swapped cams",
                        static_cast<unsigned long long>(session.config.seed), f, name.c_str(), e, accel, confident, low,
                        occluded, swapped);
          d.worst.push_back({e, text});
        }
      } else if (s) {
        ++d.keypoints[name].missing;
      }
    }
  }
}

void printDiagnosis() {
  for (auto& [method, d] : g_diagnosis) {
    std::printf("\n== diagnosis: %s (errors in mm against the aim points; missing = seen but not reported)\n",
                trajectory::methodName(method));
    auto line = [](const std::string& name, Diagnosis::Bin& b) {
      std::vector<double>& e = b.errors_mm;
      std::sort(e.begin(), e.end());
      auto q = [&](double p) { return e.empty() ? NAN : e[std::min(e.size() - 1, static_cast<std::size_t>(p * e.size()))]; };
      double ss = 0.0;
      for (double x : e) ss += x * x;
      std::printf("  %-32s n %7zu  missing %6zu  median %6.1f  p95 %6.1f  p99 %7.1f  max %7.0f  rms %6.1f\n", name.c_str(),
                  e.size(), b.missing, q(0.5), q(0.95), q(0.99), e.empty() ? NAN : e.back(),
                  e.empty() ? NAN : std::sqrt(ss / e.size()));
    };
    for (auto& [name, b] : d.bins) line(name, b);
    std::vector<std::pair<double, std::string>> by_rms;
    for (auto& [name, b] : d.keypoints) {
      double ss = 0.0;
      for (double x : b.errors_mm) ss += x * x;
      by_rms.push_back({b.errors_mm.empty() ? 0.0 : std::sqrt(ss / b.errors_mm.size()), name});
    }
    std::sort(by_rms.rbegin(), by_rms.rend());
    std::printf("  worst keypoints by RMS:\n");
    for (std::size_t i = 0; i < std::min<std::size_t>(12, by_rms.size()); ++i) line(by_rms[i].second, d.keypoints[by_rms[i].second]);
    std::sort(d.worst.rbegin(), d.worst.rend());
    std::printf("  worst points (%zu above 40 mm):\n", d.worst.size());
    for (std::size_t i = 0; i < std::min<std::size_t>(25, d.worst.size()); ++i) std::printf("    %s\n", d.worst[i].second.c_str());
  }
}

/// --trace=SEED,KEYPOINT,FIRST,LAST: frame by frame, the robust triangulation, the initial spline and the fitted
/// spline against the aim point (mm), and per view the confidence and the pixel error of the aim point and the fit.
void trace(const std::string& spec) {
  char name[128] = {0};
  unsigned long long seed = 1;
  int first = 0, last = 0;
  if (std::sscanf(spec.c_str(), "%llu,%127[^,],%d,%d", &seed, name, &first, &last) != 4) {
    std::fprintf(stderr, "bad --trace\n");
    return;
  }
  synth::SessionConfig config = scenarios(true).front().config;
  config.seed = seed;
  const synth::SyntheticSession session = synth::generateSession(config, {movi87()});
  const synth::Observations& o = session.sets.front().observations;
  const Detections& d = o.subject;
  const int K = d.numKeypoints(), C = d.numCameras();
  const int k = static_cast<int>(std::find(d.keypoint_names.begin(), d.keypoint_names.end(), name) - d.keypoint_names.begin());
  if (k == K) return;
  trajectory::ReconstructionOptions options = g_options;
  options.method = trajectory::ReconstructionMethod::kRobust;
  const auto robust = trajectory::reconstruct(session.rig, d, movi87().keypoints, options);
  options.method = trajectory::ReconstructionMethod::kSpline;
  const auto fit = trajectory::reconstruct(session.rig, d, movi87().keypoints, options);
  options.max_iterations = 0;
  const auto init = trajectory::reconstruct(session.rig, d, movi87().keypoints, options);
  for (int f = std::max(0, first); f <= std::min(last, d.frames - 1); ++f) {
    const Eigen::Vector3d aim = o.aim.point(f, k);
    const double er = 1000.0 * (robust.markers.point(f, k) - aim).norm();
    const double ei = 1000.0 * (init.markers.point(f, k) - aim).norm();
    const double ef = 1000.0 * (fit.markers.point(f, k) - aim).norm();
    std::printf("frame %3d robust %7.0f init %7.0f fit %7.0f |", f, er, ei, ef);
    for (int c = 0; c < C; ++c) {
      const double conf = d.confidence(f, c, k);
      if (!(conf > 0.0) || !std::isfinite(d.u(f, c, k))) continue;
      const Camera& camera = session.rig.camera(d.camera_names[c]);
      const Eigen::Vector2d uv(d.u(f, c, k), d.v(f, c, k));
      Eigen::Vector2d p;
      const double ea = camera.project(aim, p) ? (p - uv).norm() : -1.0;
      const Eigen::Vector3d x = fit.markers.point(f, k);
      const double efit = x.allFinite() && camera.project(x, p) ? (p - uv).norm() : -1.0;
      std::printf(" c%d %.2f%s%s %.0f/%.0f", c, conf, o.occluded[(static_cast<std::size_t>(f) * C + c) * K + k] ? "o" : "",
                  o.identity_swapped[static_cast<std::size_t>(f) * C + c] ? "S" : "", ea, efit);
    }
    std::printf("\n");
  }
}

Figures runOnce(const Scenario& scenario, std::uint64_t seed, trajectory::ReconstructionMethod method,
                int aim_ceiling = 0) {
  synth::SessionConfig config = scenario.config;
  config.seed = seed;
  const synth::KeypointSetModel& set = scenario.halpe ? halpe26() : movi87();
  const synth::SyntheticSession session = synth::generateSession(config, {set});
  const std::vector<metrics::Footfall> walkway = synth::walkwayFootfalls(session.walk.footfalls);
  const Detections& detections = session.sets.front().observations.subject;
  // Scored against the points the detector aims at (the true markers moved by each keypoint's bias on the body).
  const MarkerTrajectories& truth = session.sets.front().observations.aim;

  trajectory::ReconstructionOptions options = g_options;
  options.method = method;
  trajectory::ReconstructionResult result = trajectory::reconstruct(session.rig, detections, set.keypoints, options);
  if (aim_ceiling) {  // the aim points themselves: 1 where the goal asks for a point (seen within 0.5 s), 2 all
    const std::vector<char> seen = trajectory::detail::supportMask(detections, 0.5, static_cast<int>(0.5 * detections.fps), 2);
    result.markers = truth;
    for (int f = 0; f < truth.frames; ++f)
      for (int k = 0; k < truth.numMarkers(); ++k)
        if (aim_ceiling == 1 && !seen[static_cast<std::size_t>(f) * truth.numMarkers() + k])
          result.markers.point(f, k).setConstant(NAN);
  }
  const MarkerTrajectories& keypoints = result.markers;
  if (g_diagnose && !aim_ceiling) collectDiagnosis(session, keypoints, method);

  Figures r;
  r.seconds = result.seconds;
  r.total = static_cast<std::size_t>(keypoints.frames) * keypoints.numMarkers();
  const std::vector<char> seen = trajectory::detail::supportMask(detections, 0.5, static_cast<int>(0.5 * detections.fps), 2);
  for (int f = 0; f < keypoints.frames; ++f) {
    for (int k = 0; k < keypoints.numMarkers(); ++k) {
      const bool finite = keypoints.point(f, k).allFinite();
      r.points += finite;
      const bool s = seen[static_cast<std::size_t>(f) * keypoints.numMarkers() + k];
      r.seen += s;
      r.seen_reported += s && finite;
      if (finite) r.max_mm = std::max(r.max_mm, 1000.0 * (keypoints.point(f, k) - truth.point(f, k)).norm());
      if (f >= 1 && f + 1 < keypoints.frames) {
        const Eigen::Vector3d a = keypoints.point(f - 1, k) - 2.0 * keypoints.point(f, k) + keypoints.point(f + 1, k);
        const Eigen::Vector3d b = truth.point(f - 1, k) - 2.0 * truth.point(f, k) + truth.point(f + 1, k);
        if (a.allFinite() && b.allFinite()) {
          r.acceleration_ss += a.squaredNorm();
          r.truth_acceleration_ss += b.squaredNorm();
        }
      }
    }
  }
  metrics::EvaluationInputs in;
  in.keypoints = &keypoints;
  in.rig = &session.rig;
  in.detections = &detections;
  in.true_markers = &session.sets.front().markers;
  in.aim_points = &truth;
  in.walkway = &walkway;
  const metrics::Evaluation ev = metrics::evaluate(in);
  if (ev.keypoints_vs_aim) r.distance_mm = ev.keypoints_vs_aim->distance_mm;
  if (ev.geometric_consistency) {
    const auto& gc = *ev.geometric_consistency;
    for (std::size_t i = 0; i < gc.thresholds_px.size(); ++i)
      if (gc.thresholds_px[i] == 5.0) r.gc_within = gc.within[i];
    r.gc_detections = gc.detections;
  }
  r.walkway = walkway.size();
  for (const metrics::GaitEvaluation& g : ev.gait) {
    if (!g.walkway || g.source != "keypoints") continue;
    r.footfalls = g.walkway->matches.size();
    append(r.step, g.walkway->step_length_error_m);
    append(r.stride, g.walkway->stride_length_error_m);
    append(r.width, g.walkway->step_width_error_m);
  }
  return r;
}

std::string fixed(double value, int decimals) {
  if (!std::isfinite(value)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, value);
  return buffer;
}

std::string meanSpread(const std::vector<double>& errors) {
  const metrics::ErrorSummary s = metrics::summarizeErrors(errors);
  if (!s.valid) return "-";
  return fixed(1000.0 * s.mean, 1) + "+-" + fixed(1000.0 * s.sigma_iqr, 1);
}

struct Summary {
  double median = 0.0, p95 = 0.0;
};

Summary printRow(const std::string& scenario, const std::string& method, const std::vector<Figures>& runs) {
  Figures sum;
  Summary s;
  double distance_sum = 0.0, seconds = 0.0;
  std::size_t distance_count = 0;
  for (const Figures& r : runs) {
    sum.points += r.points;
    sum.total += r.total;
    sum.seen += r.seen;
    sum.seen_reported += r.seen_reported;
    s.median += r.distance_mm.median / runs.size();
    s.p95 += r.distance_mm.p95_abs / runs.size();
    sum.max_mm = std::max(sum.max_mm, r.max_mm);
    distance_sum += r.distance_mm.mean_abs * r.distance_mm.count;
    distance_count += r.distance_mm.count;
    sum.acceleration_ss += r.acceleration_ss;
    sum.truth_acceleration_ss += r.truth_acceleration_ss;
    sum.gc_within += r.gc_within;
    sum.gc_detections += r.gc_detections;
    sum.footfalls += r.footfalls;
    sum.walkway += r.walkway;
    append(sum.step, r.step);
    append(sum.stride, r.stride);
    append(sum.width, r.width);
    seconds += r.seconds / runs.size();
  }
  std::printf("%-22s %-8s %6.1f%% %6.1f%% %7s %7s %8s %7s %6s %6s %6s %13s %13s %13s %6s\n", scenario.c_str(),
              method.c_str(), 100.0 * sum.points / std::max<std::size_t>(1, sum.total),
              100.0 * sum.seen_reported / std::max<std::size_t>(1, sum.seen), fixed(s.median, 1).c_str(),
              fixed(s.p95, 1).c_str(), fixed(sum.max_mm, 0).c_str(),
              fixed(distance_count ? distance_sum / distance_count : NAN, 1).c_str(),
              fixed(std::sqrt(sum.acceleration_ss / std::max(1e-300, sum.truth_acceleration_ss)), 2).c_str(),
              fixed(sum.gc_detections ? static_cast<double>(sum.gc_within) / sum.gc_detections : NAN, 3).c_str(),
              (std::to_string(sum.footfalls) + "/" + std::to_string(sum.walkway)).c_str(), meanSpread(sum.step).c_str(),
              meanSpread(sum.stride).c_str(), meanSpread(sum.width).c_str(), fixed(seconds, 2).c_str());
  std::fflush(stdout);
  return s;
}

std::vector<trajectory::ReconstructionMethod> g_methods = {trajectory::ReconstructionMethod::kRobust,
                                                           trajectory::ReconstructionMethod::kSpline,
                                                           trajectory::ReconstructionMethod::kExplicit};
bool g_quick = false;

bool printTable() {
  if (g_no_table) return true;
  std::printf("Trajectory reconstruction against the detector's aim points (seeds 1-3; see the top of bench_reconstruct.cpp)\n");
  std::printf("%-22s %-8s %7s %7s %7s %7s %8s %7s %6s %6s %6s %13s %13s %13s %6s\n", "scenario", "method", "points",
              "seen", "median", "p95", "max", "mean", "jitter", "GC_5", "feet", "step mm", "stride mm", "width mm", "s");
  bool ok = true;
  for (const Scenario& scenario : scenarios(g_quick)) {
    if (!g_scenario_filter.empty()) {
      bool wanted = false;
      for (std::size_t start = 0; start <= g_scenario_filter.size();) {
        const std::size_t end = std::min(g_scenario_filter.find(',', start), g_scenario_filter.size());
        wanted = wanted || scenario.name.find(g_scenario_filter.substr(start, end - start)) != std::string::npos;
        start = end + 1;
      }
      if (!wanted) continue;
    }
    std::map<trajectory::ReconstructionMethod, Summary> summaries;
    for (trajectory::ReconstructionMethod method : g_methods) {
      std::vector<Figures> runs;
      for (std::uint64_t seed : g_seeds) runs.push_back(runOnce(scenario, seed, method));
      summaries[method] = printRow(scenario.name, trajectory::methodName(method), runs);
    }
    if (scenario.name == "normal 1.0 m/s" && summaries.count(trajectory::ReconstructionMethod::kSpline) &&
        summaries.count(trajectory::ReconstructionMethod::kRobust)) {
      const Summary& spline = summaries[trajectory::ReconstructionMethod::kSpline];
      const Summary& robust = summaries[trajectory::ReconstructionMethod::kRobust];
      ok = ok && spline.median < robust.median && spline.p95 < robust.p95;
    }
  }
  if (g_diagnose) {
    for (int ceiling : {1, 2}) {
      std::vector<Figures> runs;
      for (std::uint64_t seed : g_seeds)
        runs.push_back(runOnce(scenarios(true).front(), seed, trajectory::ReconstructionMethod::kRobust, ceiling));
      printRow("normal 1.0 m/s", ceiling == 1 ? "aim:seen" : "aim:all", runs);
    }
    printDiagnosis();
  }
  return ok;
}

void BM_SplineFit(benchmark::State& state) {
  synth::SessionConfig config;
  config.seed = 1;
  config.duration = 10.0;
  const synth::SyntheticSession session = synth::generateSession(config, {movi87()});
  const Detections& detections = session.sets.front().observations.subject;
  trajectory::ReconstructionOptions options = g_options;
  options.method = trajectory::ReconstructionMethod::kSpline;
  for (auto _ : state) {
    const trajectory::ReconstructionResult result = trajectory::reconstruct(session.rig, detections, movi87().keypoints, options);
    benchmark::DoNotOptimize(result.markers.xyz.data());
    state.counters["iterations"] = result.iterations;
  }
  state.counters["frames"] = detections.frames;
}
BENCHMARK(BM_SplineFit)->Unit(benchmark::kMillisecond)->UseRealTime();

/// One keypoint of one frame seen by the default rig's 10 cameras (the session's first detections), as a cubic
/// B-spline point of four control points: residuals only, then with the Jacobians, analytic and autodiff.
struct FunctorFixture {
  synth::SyntheticSession session;
  std::vector<costs::PixelObservation> views;
  std::vector<double> basis = {1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0, 0.0};
  std::vector<Eigen::Vector3d> control;
  FunctorFixture() : session(makeSession()) {
    const Detections& d = session.sets.front().observations.subject;
    const MarkerTrajectories& truth = session.sets.front().markers;
    const int frame = 150, keypoint = d.numKeypoints() / 2;
    for (int c = 0; c < d.numCameras(); ++c)
      views.push_back({&session.rig.camera(d.camera_names[c]), Eigen::Vector2d(d.u(frame, c, keypoint), d.v(frame, c, keypoint)), 0.9});
    views.erase(std::remove_if(views.begin(), views.end(), [](const costs::PixelObservation& v) { return !v.uv.allFinite(); }),
                views.end());
    for (int k = 0; k < 4; ++k) control.push_back(truth.point(frame - 1 + k, keypoint));
  }
  static synth::SyntheticSession makeSession() {
    synth::SessionConfig config;
    config.seed = 1;
    config.duration = 10.0;
    return synth::generateSession(config, {movi87()});
  }
};

void runFunctor(benchmark::State& state, ceres::CostFunction& cost, const FunctorFixture& fx, bool jacobians) {
  std::vector<const double*> parameters;
  for (const auto& c : fx.control) parameters.push_back(c.data());
  std::vector<double> residuals(cost.num_residuals());
  std::vector<std::vector<double>> J(4, std::vector<double>(cost.num_residuals() * 3));
  std::vector<double*> j = {J[0].data(), J[1].data(), J[2].data(), J[3].data()};
  for (auto _ : state) {
    benchmark::DoNotOptimize(cost.Evaluate(parameters.data(), residuals.data(), jacobians ? j.data() : nullptr));
    benchmark::ClobberMemory();
  }
  state.counters["views"] = static_cast<double>(fx.views.size());
}

void BM_MultiViewReprojection(benchmark::State& state) {
  static const FunctorFixture fx;
  costs::MultiViewReprojection cost(fx.views, fx.basis);
  runFunctor(state, cost, fx, state.range(0) != 0);
}
BENCHMARK(BM_MultiViewReprojection)->ArgName("jacobians")->Arg(0)->Arg(1);

void BM_MultiViewReprojectionAutodiff(benchmark::State& state) {
  static const FunctorFixture fx;
  std::unique_ptr<ceres::CostFunction> cost(costs::MultiViewReprojectionFunctor::Create(fx.views, fx.basis));
  runFunctor(state, *cost, fx, state.range(0) != 0);
}
BENCHMARK(BM_MultiViewReprojectionAutodiff)->ArgName("jacobians")->Arg(0)->Arg(1);

const char* const kHelp =
    "Usage: mmc_bench_reconstruct [--table-only] [--quick] [--diagnose] [--methods=spline,robust,explicit]\n"
    "                             [--seeds=1,2,3] [--set=NAME=VALUE ...] [Google Benchmark flags]\n"
    "  --table-only  the accuracy table only (no timings)\n"
    "  --quick       the default scenario (normal 1.0 m/s) only\n"
    "  --timings-only  no table: the Google Benchmark timings only\n"
    "  --scenarios=A,B  only the scenarios whose names contain A or B (e.g. 1.4,foot_drop)\n"
    "  --diagnose    --quick, then the aim points themselves (where seen, and everywhere: the ceiling of each column),\n"
    "                errors by acceleration, confident views and identity swaps, the worst keypoints\n"
    "                and the worst points, per method\n"
    "  --set         change a ReconstructionOptions field for every run (and BM_SplineFit): confidence_threshold,\n"
    "                knot_spacing, acceleration_sigma, limb_sigma, support_window, support_confidence,\n"
    "                max_reported_error_px, initial_outlier_distance, loose_triangulation_weight,\n"
    "                confidence_power, "
    "                loose_position_sd, max_iterations, num_threads, loss_quadratic_px,\n"
    "                loss_linear_px, loss_tail_slope, linear_solver (sparse_normal_cholesky, dense_schur,\n"
    "                sparse_schur, iterative_schur, cgnr); inf turns a sigma off\n"
    "  --trace=SEED,KEYPOINT,FIRST,LAST  frame by frame: robust, initial and fitted spline errors (mm), and per view\n"
    "                its confidence (o occluded, S identity-swapped) and pixel errors aim/fit (the --set options apply)\n";

bool setOption(const std::string& assignment) {
  const std::size_t eq = assignment.find('=');
  if (eq == std::string::npos) return false;
  const std::string name = assignment.substr(0, eq), text = assignment.substr(eq + 1);
  trajectory::ReconstructionOptions& o = g_options;
  if (name == "linear_solver") return ceres::StringToLinearSolverType(text, &o.linear_solver);
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end) return false;
  const std::map<std::string, double*> doubles = {
      {"confidence_threshold", &o.confidence_threshold}, {"knot_spacing", &o.knot_spacing},
      {"acceleration_sigma", &o.acceleration_sigma},     {"limb_sigma", &o.limb_sigma},
      {"support_window", &o.support_window},             {"support_confidence", &o.support_confidence},
      {"max_reported_error_px", &o.max_reported_error_px}, {"initial_outlier_distance", &o.initial_outlier_distance},
      {"confidence_power", &o.confidence_power},
      {"loose_triangulation_weight", &o.loose_triangulation_weight}, {"loose_position_sd", &o.loose_position_sd},
      {"loss_quadratic_px", &o.loss.quadratic_px},       {"loss_linear_px", &o.loss.linear_px},
      {"loss_tail_slope", &o.loss.tail_slope}};
  const std::map<std::string, int*> ints = {{"max_iterations", &o.max_iterations}, {"num_threads", &o.num_threads}};
  if (auto it = doubles.find(name); it != doubles.end()) return *it->second = value, true;
  if (auto it = ints.find(name); it != ints.end()) return *it->second = static_cast<int>(value), true;
  return false;
}

}  // namespace

int main(int argc, char** argv) {
  bool table_only = false;
  int kept = 1;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--table-only") == 0) {
      table_only = true;
    } else if (std::strcmp(argv[i], "--quick") == 0) {
      g_quick = true;
    } else if (std::strncmp(argv[i], "--scenarios=", 12) == 0) {
      g_scenario_filter = argv[i] + 12;
    } else if (std::strcmp(argv[i], "--timings-only") == 0) {
      g_no_table = true;
    } else if (std::strcmp(argv[i], "--diagnose") == 0) {
      g_diagnose = g_quick = true;
    } else if (std::strncmp(argv[i], "--trace=", 8) == 0) {
      trace(argv[i] + 8);
      return 0;
    } else if (std::strcmp(argv[i], "--help") == 0) {
      std::printf("%s", kHelp);
      return 0;
    } else if (std::strncmp(argv[i], "--seeds=", 8) == 0) {
      g_seeds.clear();
      for (const char* p = argv[i] + 8; *p;) {
        char* end = nullptr;
        g_seeds.push_back(std::strtoull(p, &end, 10));
        if (end == p) return std::fprintf(stderr, "mmc_bench_reconstruct: bad --seeds\n"), 2;
        p = *end == ',' ? end + 1 : end;
      }
    } else if (std::strncmp(argv[i], "--set=", 6) == 0) {
      if (!setOption(argv[i] + 6)) return std::fprintf(stderr, "mmc_bench_reconstruct: unknown option in %s (see --help)\n", argv[i]), 2;
    } else if (std::strncmp(argv[i], "--methods=", 10) == 0) {
      g_methods.clear();
      std::string list = argv[i] + 10;
      for (const auto m : {trajectory::ReconstructionMethod::kRobust, trajectory::ReconstructionMethod::kSpline,
                           trajectory::ReconstructionMethod::kExplicit})
        if (list.find(trajectory::methodName(m)) != std::string::npos) g_methods.push_back(m);
    } else {
      argv[kept++] = argv[i];
    }
  }
  argc = kept;
  if (table_only) {
    argv[argc++] = const_cast<char*>("--check-only");
  }
  return mmc::bench::checkThenRunBenchmarks(argc, argv, "mmc_bench_reconstruct", printTable,
                                            "the spline fit is not better than robust triangulation");
}
