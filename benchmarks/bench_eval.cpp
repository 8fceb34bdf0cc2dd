// How well the current pipeline does in the synthetic gait lab: robust triangulation of the noisy MOVI-87
// detections, scored by metrics::evaluate against the session's truth and its walkway, across scenarios (speeds,
// impairments, 8 cameras, and the noise-free detections as the floor), each in both detector worlds: the
// independent detector of the first sessions (white Student-t pixel noise aimed at the true markers) and the
// correlated default (per-keypoint bias on the body, AR(1) pixel error, confidence falling with the error; see
// synth/observations.hpp), side by side.
//
// Each scenario is a 10 s walk on the walkway (at 1.4 m/s, where 10 s do not fit on its 10.1 m, the whole walkway:
// 7.2 s), 10 cameras unless said, the default subject draw and second person, for seeds 1-3 (the same subjects in
// every row). Triangulation: triangulation::triangulate() with its default options. Per row:
// - points: keypoints triangulated (finite, confidence > 0) / frames x 87; of the others, how many had fewer than
//   two confident views, and how many were rejected (degenerate, or by the reprojection gate when there is one);
// - median, p95, mean: distance of the 3D keypoints to the true markers (mm; median and p95 are the mean over
//   seeds of each seed's figure, the mean is pooled); "aim" the same against the points the detector aims at (the
//   true markers moved by the detector's bias: the reconstruction's own error without the detector's bias);
// - GC_5: detections (confidence >= 0.5) whose keypoint reprojects within 5 px, pooled over seeds;
// - footfalls: Zeni et al. footfalls on the keypoints / the walkway's, and how many of the walkway's were matched;
// - step, stride, width, HS: errors against the walkway, mean +- sigma_IQR (mm; heel strike in ms) pooled over the
//   matched footfalls of all seeds, from the keypoints and, as the method's own floor, from the true markers.
//
// Usage: mmc_bench_eval [--table-only] [--per-seed] [Google Benchmark flags]. The table comes first (30-50 s
// on one core), then the timings of triangulate() and evaluate() on a 10 s session; --table-only stops after the
// table, --per-seed adds a row per seed. Exits 1 if the noise-free floor is not exact (a broken pipeline).
#include <mmc/io/load_model.hpp>
#include <mmc/io/model_files.hpp>
#include <mmc/metrics/evaluation.hpp>
#include <mmc/synth/session.hpp>
#include <mmc/synth/world.hpp>
#include <mmc/triangulation/robust.hpp>

#include <benchmark/benchmark.h>

#include "common.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

namespace {

using namespace mmc;

const std::string kModels = std::string(MMC_SOURCE_DIR) + "/models/";
const std::vector<std::uint64_t> kSeeds = {1, 2, 3};

const std::vector<synth::KeypointSetModel>& movi87() {
  static const std::vector<synth::KeypointSetModel> models = [] {
    synth::KeypointSetModel m;
    m.name = "movi87";
    m.model_file = "rajagopal_neck/rajagopal_neck.urdf";
    m.marker_set_file = "rajagopal_neck/markers_movi87.toml";
    m.keypoints = io::readKeypointSet(kModels + "keypoints/movi87.toml");
    m.model = io::loadModel(kModels + m.model_file, kModels + m.marker_set_file);
    return std::vector<synth::KeypointSetModel>{m};
  }();
  return models;
}

/// A session and what the pipeline made of it, with the walkway it is scored against.
struct Run {
  synth::SyntheticSession session;
  std::vector<metrics::Footfall> walkway;
  MarkerTrajectories keypoints;
  std::vector<triangulation::TriangulationStatus> statuses;

  /// Generates the session and its walkway; triangulate() runs the pipeline.
  explicit Run(const synth::SessionConfig& config) : session(synth::generateSession(config, movi87())) {
    walkway = synth::walkwayFootfalls(session.walk.footfalls);
  }

  void triangulate() { keypoints = triangulation::triangulate(session.rig, detections(), {}, {}, &statuses); }

  const Detections& detections() const { return session.sets.front().observations.subject; }

  metrics::EvaluationInputs inputs() const {
    metrics::EvaluationInputs in;
    in.keypoints = &keypoints;
    in.rig = &session.rig;
    in.detections = &detections();
    in.true_markers = &session.sets.front().markers;
    in.aim_points = &session.sets.front().observations.aim;
    in.walkway = &walkway;
    return in;
  }
};

struct Scenario {
  std::string name;
  std::string world;            ///< the detector preset ("independent", "correlated"), "-" for the noise-free floor
  synth::SessionConfig config;  ///< the seed is set per run
};

std::vector<Scenario> scenarios() {
  std::vector<Scenario> s;
  auto add = [&](const std::string& name, auto&& change) {
    for (const std::string world : {"independent", "correlated"}) {
      Scenario scenario{name, world, {}};
      scenario.config.observations = synth::detectorPreset(world);
      change(scenario.config);
      // 10 s, or the whole walkway when 10 s do not fit on it (slow_small_steps only lowers the speed).
      synth::SessionConfig& c = scenario.config;
      c.duration = c.gait.speed * 10.0 <= synth::walkwayPath(c.room).length() ? 10.0 : 0.0;
      if (!c.observations.noise) {  // the floor: no detector error in either world
        scenario.world = "-";
        s.push_back(scenario);
        break;
      }
      s.push_back(scenario);
    }
  };
  for (double speed : {0.6, 1.0, 1.4}) {
    char name[64];
    std::snprintf(name, sizeof name, "normal %.1f m/s", speed);
    add(name, [&](synth::SessionConfig& c) { c.gait.speed = speed; });
  }
  for (synth::Impairment i : {synth::Impairment::FootDrop, synth::Impairment::StiffKnee,
                              synth::Impairment::HipCircumduction, synth::Impairment::AsymmetricSteps}) {
    add(std::string(synth::toString(i)) + " 1.0 m/s", [&](synth::SessionConfig& c) { c.gait.impairment = i; });
  }
  // Its own speed: min(given, 1 - 0.4 severity) = 0.6 m/s.
  add("slow_small_steps 0.6 m/s",
      [](synth::SessionConfig& c) { c.gait.impairment = synth::Impairment::SlowSmallSteps; });
  add("8 cameras 1.0 m/s", [](synth::SessionConfig& c) { c.rig.cameras = 8; });
  add("no noise 1.0 m/s (floor)", [](synth::SessionConfig& c) {
    c.observations.noise = false;
    c.second_person.enabled = false;
  });
  return s;
}

/// What one run contributes to its row.
struct RunFigures {
  std::size_t points = 0, total = 0;
  /// Points missing because fewer than two views are confident, and the other failures (degenerate, rejected by the
  /// reprojection gate).
  std::size_t too_few_views = 0, failed = 0;
  metrics::ErrorSummary distance_mm, aim_distance_mm;
  std::size_t gc_within = 0, gc_detections = 0;
  std::size_t footfalls = 0, matched = 0, walkway = 0;
  std::size_t true_footfalls = 0, true_matched = 0;
  std::vector<double> step, stride, width, heel_strike;                 // keypoints - walkway (m, s)
  std::vector<double> true_step, true_stride, true_width, true_heel_strike;  // true markers - walkway
  double seconds_generate = 0.0, seconds_triangulate = 0.0, seconds_evaluate = 0.0;
};

void append(std::vector<double>& to, const std::vector<double>& from) { to.insert(to.end(), from.begin(), from.end()); }

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

RunFigures runOnce(const synth::SessionConfig& config) {
  RunFigures r;
  auto start = std::chrono::steady_clock::now();
  Run run(config);
  r.seconds_generate = secondsSince(start);
  start = std::chrono::steady_clock::now();
  run.triangulate();
  r.seconds_triangulate = secondsSince(start);

  r.total = static_cast<std::size_t>(run.keypoints.frames) * run.keypoints.numMarkers();
  for (int f = 0; f < run.keypoints.frames; ++f)
    for (int k = 0; k < run.keypoints.numMarkers(); ++k)
      r.points += run.keypoints.point(f, k).allFinite() && run.keypoints.pointConfidence(f, k) > 0.0;
  for (triangulation::TriangulationStatus s : run.statuses) {
    r.too_few_views += s == triangulation::TriangulationStatus::kTooFewViews;
    r.failed += s != triangulation::TriangulationStatus::kOk && s != triangulation::TriangulationStatus::kTooFewViews;
  }

  start = std::chrono::steady_clock::now();
  const metrics::Evaluation ev = metrics::evaluate(run.inputs());
  r.seconds_evaluate = secondsSince(start);

  if (ev.keypoints_vs_truth) r.distance_mm = ev.keypoints_vs_truth->distance_mm;
  if (ev.keypoints_vs_aim) r.aim_distance_mm = ev.keypoints_vs_aim->distance_mm;
  if (ev.geometric_consistency) {
    const auto& gc = *ev.geometric_consistency;
    for (std::size_t i = 0; i < gc.thresholds_px.size(); ++i)
      if (gc.thresholds_px[i] == 5.0) r.gc_within = gc.within[i];
    r.gc_detections = gc.detections;
  }
  r.walkway = run.walkway.size();
  for (const metrics::GaitEvaluation& g : ev.gait) {
    if (!g.walkway) continue;
    const metrics::WalkwayComparison& c = *g.walkway;
    if (g.source == "keypoints") {
      r.footfalls = g.footfalls.size();
      r.matched = c.matches.size();
      append(r.step, c.step_length_error_m);
      append(r.stride, c.stride_length_error_m);
      append(r.width, c.step_width_error_m);
      append(r.heel_strike, c.heel_strike_error_s);
    } else if (g.source == "true markers") {
      r.true_footfalls = g.footfalls.size();
      r.true_matched = c.matches.size();
      append(r.true_step, c.step_length_error_m);
      append(r.true_stride, c.stride_length_error_m);
      append(r.true_width, c.step_width_error_m);
      append(r.true_heel_strike, c.heel_strike_error_s);
    }
  }
  return r;
}

// --- the table --------------------------------------------------------------------------------------------------

/// A plain aligned table: columns padded to their widest cell, 'l' or 'r' aligned, a rule under the header.
class Table {
 public:
  Table(std::vector<std::string> header, std::string align) : header_(std::move(header)), align_(std::move(align)) {}
  void addRow(std::vector<std::string> cells) {
    cells.resize(header_.size());
    rows_.push_back(std::move(cells));
  }
  void print() const {
    std::vector<std::size_t> width(header_.size());
    for (std::size_t c = 0; c < header_.size(); ++c) {
      width[c] = header_[c].size();
      for (const auto& row : rows_) width[c] = std::max(width[c], row[c].size());
    }
    auto line = [&](const std::vector<std::string>& cells) {
      std::string s = "  ";
      for (std::size_t c = 0; c < cells.size(); ++c) {
        const std::string pad(width[c] - cells[c].size(), ' ');
        s += c < align_.size() && align_[c] == 'r' ? pad + cells[c] : cells[c] + pad;
        if (c + 1 < cells.size()) s += "  ";
      }
      while (!s.empty() && s.back() == ' ') s.pop_back();
      std::printf("%s\n", s.c_str());
    };
    line(header_);
    std::vector<std::string> rule;
    for (std::size_t w : width) rule.push_back(std::string(w, '-'));
    line(rule);
    for (const auto& row : rows_) line(row);
  }

 private:
  std::vector<std::string> header_;
  std::string align_;
  std::vector<std::vector<std::string>> rows_;
};

std::string fixed(double value, int decimals) {
  if (!std::isfinite(value)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, value);
  return buffer;
}

/// mean +- sigma_IQR of errors, scaled (m -> mm, s -> ms).
std::string meanSpread(const std::vector<double>& errors, double scale, int decimals) {
  const metrics::ErrorSummary s = metrics::summarizeErrors(errors);
  if (!s.valid) return "-";
  return fixed(scale * s.mean, decimals) + " +- " + fixed(scale * s.sigma_iqr, decimals);
}

/// The row's figures: runs pooled (counts, errors, the mean distance), seed means of the medians and p95s.
struct Row {
  std::string name;
  std::string world;
  std::vector<RunFigures> runs;
};

std::string countOf(std::size_t part, std::size_t whole) {
  char buffer[96];
  std::snprintf(buffer, sizeof buffer, "%zu/%zu (%.1f %%)", part, whole, whole ? 100.0 * part / whole : 0.0);
  return buffer;
}

void printTables(const std::vector<Row>& rows) {
  Table reconstruction({"scenario", "detector", "seeds", "points triangulated", "< 2 views", "rejected", "median mm",
                        "p95 mm", "mean mm", "aim: median", "p95", "mean", "GC_5"},
                       "llrrrrrrrrrrr");
  Table gait({"scenario", "detector", "footfalls", "step mm", "stride mm", "width mm", "HS ms", "truth: footfalls",
              "step mm", "stride mm", "width mm", "HS ms"},
             "llrrrrrrrrrr");
  for (const Row& row : rows) {
    RunFigures sum;
    double median = 0.0, p95 = 0.0, distance_sum = 0.0, aim_median = 0.0, aim_p95 = 0.0, aim_sum = 0.0;
    std::size_t aim_count = 0;
    std::size_t distance_count = 0;
    for (const RunFigures& r : row.runs) {
      sum.points += r.points;
      sum.total += r.total;
      sum.too_few_views += r.too_few_views;
      sum.failed += r.failed;
      median += r.distance_mm.median / row.runs.size();
      p95 += r.distance_mm.p95_abs / row.runs.size();
      distance_sum += r.distance_mm.mean_abs * r.distance_mm.count;
      distance_count += r.distance_mm.count;
      aim_median += r.aim_distance_mm.median / row.runs.size();
      aim_p95 += r.aim_distance_mm.p95_abs / row.runs.size();
      aim_sum += r.aim_distance_mm.mean_abs * r.aim_distance_mm.count;
      aim_count += r.aim_distance_mm.count;
      sum.gc_within += r.gc_within;
      sum.gc_detections += r.gc_detections;
      sum.footfalls += r.footfalls;
      sum.matched += r.matched;
      sum.walkway += r.walkway;
      sum.true_footfalls += r.true_footfalls;
      sum.true_matched += r.true_matched;
      append(sum.step, r.step);
      append(sum.stride, r.stride);
      append(sum.width, r.width);
      append(sum.heel_strike, r.heel_strike);
      append(sum.true_step, r.true_step);
      append(sum.true_stride, r.true_stride);
      append(sum.true_width, r.true_width);
      append(sum.true_heel_strike, r.true_heel_strike);
    }
    reconstruction.addRow({row.name, row.world, std::to_string(row.runs.size()), countOf(sum.points, sum.total),
                           std::to_string(sum.too_few_views), std::to_string(sum.failed), fixed(median, 1),
                           fixed(p95, 1), fixed(distance_count ? distance_sum / distance_count : NAN, 1),
                           fixed(aim_median, 1), fixed(aim_p95, 1), fixed(aim_count ? aim_sum / aim_count : NAN, 1),
                           fixed(sum.gc_detections ? static_cast<double>(sum.gc_within) / sum.gc_detections : NAN, 3)});
    const auto footfalls = [&](std::size_t found, std::size_t matched) {
      return std::to_string(found) + "/" + std::to_string(sum.walkway) + " (" + std::to_string(matched) + ")";
    };
    gait.addRow({row.name, row.world, footfalls(sum.footfalls, sum.matched), meanSpread(sum.step, 1000.0, 1),
                 meanSpread(sum.stride, 1000.0, 1), meanSpread(sum.width, 1000.0, 1),
                 meanSpread(sum.heel_strike, 1000.0, 0), footfalls(sum.true_footfalls, sum.true_matched),
                 meanSpread(sum.true_step, 1000.0, 1), meanSpread(sum.true_stride, 1000.0, 1),
                 meanSpread(sum.true_width, 1000.0, 1), meanSpread(sum.true_heel_strike, 1000.0, 0)});
  }
  std::printf("3D keypoints (robust triangulation, default options) against the true markers, and against the\n"
              "detector's aim points (the true markers moved by its bias; the same as the truth without bias)\n");
  reconstruction.print();
  std::printf("\nGait against the walkway (Zeni events; error mean +- sigma_IQR; footfalls: found/walkway (matched))\n"
              "from the 3D keypoints, and from the true markers (the method's own floor)\n");
  gait.print();
}

bool printTable(bool per_seed) {
  const auto start = std::chrono::steady_clock::now();
  std::vector<Row> rows, seed_rows;
  double generate = 0.0, triangulate = 0.0, evaluate = 0.0;
  bool floor_exact = true;
  for (const Scenario& scenario : scenarios()) {
    Row row{scenario.name, scenario.world, {}};
    for (std::uint64_t seed : kSeeds) {
      synth::SessionConfig config = scenario.config;
      config.seed = seed;
      row.runs.push_back(runOnce(config));
      const RunFigures& r = row.runs.back();
      generate += r.seconds_generate;
      triangulate += r.seconds_triangulate;
      evaluate += r.seconds_evaluate;
      if (per_seed) seed_rows.push_back({scenario.name + " seed " + std::to_string(seed), scenario.world, {r}});
      if (!config.observations.noise) floor_exact = floor_exact && r.distance_mm.valid && r.distance_mm.p95_abs < 1.0;
    }
    rows.push_back(std::move(row));
  }
  std::printf("MOVI-87, 10 s walks (1.4 m/s: the whole walkway, 7.2 s), seeds 1-%zu, 10 cameras unless said\n\n",
              kSeeds.size());
  printTables(rows);
  if (per_seed) {
    std::printf("\nPer seed\n\n");
    printTables(seed_rows);
  }
  std::printf("\n%.0f s (generating %.0f s, triangulating %.1f s, evaluating %.1f s)\n\n", secondsSince(start),
              generate, triangulate, evaluate);
  std::fflush(stdout);
  return floor_exact;
}

// --- timings ----------------------------------------------------------------------------------------------------

/// A 10 s session at 1.0 m/s, 10 cameras, seed 1 (the default, correlated detector), triangulated once.
const Run& tenSeconds() {
  static const Run run = [] {
    synth::SessionConfig config;
    config.duration = 10.0;
    Run r(config);
    r.triangulate();
    return r;
  }();
  return run;
}

void BM_TriangulateSession(benchmark::State& state) {
  const Run& run = tenSeconds();
  for (auto _ : state) {
    const MarkerTrajectories keypoints = triangulation::triangulate(run.session.rig, run.detections());
    benchmark::DoNotOptimize(keypoints.xyz.data());
  }
  state.counters["frames"] = run.keypoints.frames;
}
BENCHMARK(BM_TriangulateSession)->Unit(benchmark::kMillisecond);

void BM_EvaluateSession(benchmark::State& state) {
  const Run& run = tenSeconds();
  const metrics::EvaluationInputs in = run.inputs();
  for (auto _ : state) {
    const metrics::Evaluation ev = metrics::evaluate(in);
    benchmark::DoNotOptimize(ev.frames);
  }
  state.counters["frames"] = run.keypoints.frames;
}
BENCHMARK(BM_EvaluateSession)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  // --table-only is common.hpp's --check-only (the table is the check); --per-seed is ours.
  bool per_seed = false;
  int kept = 1;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--per-seed") == 0) {
      per_seed = true;
      continue;
    }
    if (std::strcmp(argv[i], "--table-only") == 0) argv[i] = const_cast<char*>("--check-only");
    argv[kept++] = argv[i];
  }
  return mmc::bench::checkThenRunBenchmarks(
      kept, argv, "mmc_bench_eval", [&] { return printTable(per_seed); },
      "the noise-free floor is not exact (p95 distance >= 1 mm): the pipeline is broken");
}
