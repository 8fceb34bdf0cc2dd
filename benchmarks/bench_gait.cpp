// The synthetic gait against what a gait lab expects of a walk, over a sweep of generated subjects: for every
// impairment and speed, the walks of subjects 1..N (generateSession's subject stream), each a few strides long.
// Per row (walks pooled):
// - fail: walks generateWalk() refused (mmc::Error: steps or width not reached);
// - stance: largest |achieved - requested| stance fraction over the footfalls (percentage points);
// - HS, TO: Zeni et al. heel strikes / toe offs on the subject's true MOVI heel and toe markers (metrics/gait.hpp)
//   against the walkway's, mean and largest |error| (ms; one frame at 30 fps is 33 ms), and missed events;
// - knee IC: knee flexion at the walkway's heel strikes, min and max (deg);
// - marker, contact: the lowest true marker and the lowest foot contact point (heel, ball, toe tip) over the walks
//   (mm above the floor); lift: the highest the stance foot's lowest contact point gets in stance (mm);
// - step: the largest error of any step length or width against the request (mm);
// - ms/walk: CPU time of generateWalk().
// Then Google Benchmark times generateWalk() at 1.0 m/s.
//
// Usage: mmc_bench_gait [--seeds N] [--speeds 0.4,1.0] [--impairments none,foot_drop] [--toe-off-phase P]
// [--table-only] [Google Benchmark flags] (--toe-off-phase replaces the cycle's, to try another event mapping). Exits 1 when a goal of issue 8 is
// missed (stance within 1 %, events within 33 ms at 0.6-1.4 m/s, knee at contact 0-8 deg, nothing below the floor,
// steps within 1 mm or an error).
#include <mmc/io/load_model.hpp>
#include <mmc/synth/gait.hpp>
#include <mmc/synth/random.hpp>
#include <mmc/synth/subject.hpp>

#include <benchmark/benchmark.h>

#include "common.hpp"
#include "synth/gait_figures.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>

namespace {

using namespace mmc;

const std::string kModels = std::string(MMC_SOURCE_DIR) + "/models/";

const kinematics::Model<double>& movi87() {
  static const kinematics::Model<double> model =
      io::loadModel(kModels + "rajagopal_neck/rajagopal_neck.urdf", kModels + "rajagopal_neck/markers_movi87.toml");
  return model;
}

int g_seeds = 50;
std::vector<double> g_speeds = {0.4, 0.6, 0.8, 1.0, 1.2, 1.4};  // --speeds a,b,...
std::vector<synth::Impairment> g_impairments = {  // --impairments none,foot_drop,...
    synth::Impairment::None,           synth::Impairment::FootDrop,        synth::Impairment::StiffKnee,
    synth::Impairment::HipCircumduction, synth::Impairment::AsymmetricSteps, synth::Impairment::SlowSmallSteps};
double g_toe_off_phase = 0.0;  // --toe-off-phase: the cycle's toe-off phase (0: as measured)

/// The measured cycle, with --toe-off-phase applied.
const synth::GaitCycle& gaitCycle() {
  static const synth::GaitCycle cycle = [] {
    synth::GaitCycle c = synth::measuredGaitCycle();
    if (g_toe_off_phase > 0.0) c.toe_off_phase = g_toe_off_phase;
    return c;
  }();
  return cycle;
}

/// Where the Zeni events of the cycle itself lie (unwarped: the stance fraction that maps toe off onto itself):
/// the phases of the right heel marker's largest lead and the toe marker's largest lag behind the PSIS midpoint.
void cycleEvents() {
  const auto& model = movi87();
  synth::GaitConfig config;
  synth::GaitParameters parameters = synth::resolveGaitParameters(config, 1.70);
  parameters.stance_fraction = gaitCycle().toe_off_phase - synth::detail::kContactPhase;
  const synth::detail::GaitPattern pattern(model, gaitCycle(), parameters, config, {});
  kinematics::Data<double> data(model);
  Eigen::VectorXd q(model.numCoordinates());
  const int heel = model.findMarker("rhee"), toe = model.findMarker("rtoe"), a = model.findMarker("lpsis"),
            b = model.findMarker("rpsis");
  double best_heel = -1e9, best_toe = 1e9, heel_phase = 0.0, toe_phase = 0.0;
  for (int i = 0; i < 1000; ++i) {
    const double phase = i / 1000.0;
    pattern.coordinates(phase * pattern.period(), q.data(), false);
    kinematics::computeMarkers(model, data, q.data());
    const double pelvis = 0.5 * (data.marker_positions(0, a) + data.marker_positions(0, b));
    const double h = data.marker_positions(0, heel) - pelvis, t = data.marker_positions(0, toe) - pelvis;
    if (h > best_heel) best_heel = h, heel_phase = phase;
    if (t < best_toe) best_toe = t, toe_phase = phase;
  }
  std::printf("cycle (unwarped): heel lead largest at phase %.3f, toe lag largest at %.3f (toe_off_phase %.3f)\n",
              heel_phase > 0.5 ? heel_phase - 1.0 : heel_phase, toe_phase, gaitCycle().toe_off_phase);
}

double cpuSeconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

/// A walk of about three and a half cycles (at least 3 s), so that the Zeni windows see two strides of each foot.
double walkDuration(double speed, double stature) {
  synth::GaitConfig config;
  config.speed = speed;
  return std::max(3.0, 3.5 * synth::resolveGaitParameters(config, stature).cycleTime());
}

bool table() {
  const auto& model = movi87();
  const std::vector<synth::Impairment>& impairments = g_impairments;
  const std::vector<double>& speeds = g_speeds;
  std::vector<synth::SyntheticSubject> subjects;
  for (int seed = 1; seed <= g_seeds; ++seed)
    subjects.push_back(synth::generateSubject(model, {}, synth::streamSeed(seed, "subject")));
  cycleEvents();
  std::printf("synthetic gait, %d subjects per row, 30 fps\n", g_seeds);
  std::printf("%-18s %5s %5s %7s %7s | %6s %6s %4s | %6s %6s %4s | %5s %5s | %7s %7s %6s | %6s | %7s\n", "impairment",
              "m/s", "fail", "stance%", "mean%", "HSmean", "HSmax", "miss", "TOmean", "TOmax", "miss", "kneeL", "kneeH",
              "marker", "contact", "lift", "step", "ms/walk");
  bool ok = true;
  for (synth::Impairment impairment : impairments) {
    for (double speed : speeds) {
      int failures = 0, walks = 0, missed_hs = 0, missed_to = 0;
      double stance = 0.0, hs_sum = 0.0, hs_max = 0.0, to_sum = 0.0, to_max = 0.0, step = 0.0, cpu = 0.0;
      int hs_n = 0, to_n = 0, stance_n = 0;
      double stance_sum = 0.0;
      double lift_at = 0.0, knee_lo = 1e9, knee_hi = -1e9, marker = 1e9, contact = 1e9, lift = 0.0;
      std::string first_failure, marker_name;
      for (int i = 0; i < g_seeds; ++i) {
        const synth::SyntheticSubject& subject = subjects[i];
        synth::GaitConfig config;
        config.speed = speed;
        config.impairment = impairment;
        const double duration = walkDuration(speed, subject.stature);
        synth::Walk walk;
        const double t0 = cpuSeconds();
        try {
          walk = synth::generateWalk(model, subject.body.group_scales.data(), subject.stature, config, {}, duration,
                                     30.0, gaitCycle());
        } catch (const Error& e) {
          cpu += cpuSeconds() - t0;
          ++failures;
          if (first_failure.empty()) first_failure = std::string("seed ") + std::to_string(i + 1) + ": " + e.what();
          continue;
        }
        cpu += cpuSeconds() - t0;
        ++walks;
        const test::WalkFigures f = test::measureWalk(walk, config, model, subject);
        stance = std::max(stance, test::maxAbs(f.stance_fraction_error));
        for (double e : f.stance_fraction_error) stance_sum += e, ++stance_n;
        for (double e : f.heel_strike_error) hs_sum += e, hs_max = std::max(hs_max, std::abs(e)), ++hs_n;
        for (double e : f.toe_off_error) to_sum += e, to_max = std::max(to_max, std::abs(e)), ++to_n;
        missed_hs += f.missed_heel_strikes;
        missed_to += f.missed_toe_offs;
        for (double k : f.knee_at_contact) knee_lo = std::min(knee_lo, k), knee_hi = std::max(knee_hi, k);
        if (f.lowest_marker < marker) marker = f.lowest_marker, marker_name = f.lowest_marker_name;
        contact = std::min(contact, f.lowest_contact);
        if (f.stance_foot_lift > lift) lift = f.stance_foot_lift, lift_at = f.stance_foot_lift_at;
        step = std::max(step, f.step_error);
      }
      const double deg = 180.0 / M_PI;
      std::printf("%-18s %5.1f %5d %7.2f %+7.2f | %6.1f %6.1f %4d | %6.1f %6.1f %4d | %5.1f %5.1f | %7.1f %7.1f %6.1f | %6.2f | %7.0f\n",
                  synth::toString(impairment), speed, failures, 100.0 * stance,
                  stance_n ? 100.0 * stance_sum / stance_n : NAN, hs_n ? 1e3 * hs_sum / hs_n : NAN,
                  1e3 * hs_max, missed_hs, to_n ? 1e3 * to_sum / to_n : NAN, 1e3 * to_max, missed_to, knee_lo * deg,
                  knee_hi * deg, 1e3 * marker, 1e3 * contact, 1e3 * lift, 1e3 * step,
                  1e3 * cpu / std::max(1, walks + failures));
      if (lift > 1e-3) std::printf("    stance foot highest at %.2f of its stance\n", lift_at);
      if (marker < 0.0) std::printf("    lowest marker %s\n", marker_name.c_str());
      if (!first_failure.empty()) std::printf("    first failure: %s\n", first_failure.c_str());
      const bool events_apply = speed >= 0.6 - 1e-9;
      const bool row_ok = stance <= 0.01 && (!events_apply || (hs_max <= 1.0 / 30.0 && to_max <= 1.0 / 30.0 &&
                                                               missed_hs + missed_to == 0)) &&
                          (walks == 0 || (knee_lo >= 0.0 && knee_hi <= 8.0 / deg && marker >= 0.0 &&
                                          contact >= -1e-4 && step <= 1e-3));
      ok = ok && row_ok;
      std::fflush(stdout);
    }
  }
  return ok;
}

void BM_GenerateWalk(benchmark::State& state) {
  const auto& model = movi87();
  const synth::SyntheticSubject subject = synth::generateSubject(model, {}, synth::streamSeed(1, "subject"));
  synth::GaitConfig config;
  config.speed = 1.0;
  for (auto _ : state) {
    synth::Walk walk =
        synth::generateWalk(model, subject.body.group_scales.data(), subject.stature, config, {}, 10.0, 30.0);
    benchmark::DoNotOptimize(walk.motion.values.data());
  }
}
BENCHMARK(BM_GenerateWalk)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  bool table_only = false;
  int kept = 1;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--seeds") == 0 && i + 1 < argc) {
      g_seeds = std::max(1, std::atoi(argv[++i]));
    } else if (std::strcmp(argv[i], "--toe-off-phase") == 0 && i + 1 < argc) {
      g_toe_off_phase = std::atof(argv[++i]);
    } else if (std::strcmp(argv[i], "--speeds") == 0 && i + 1 < argc) {
      g_speeds.clear();
      for (char* p = std::strtok(argv[++i], ","); p; p = std::strtok(nullptr, ",")) g_speeds.push_back(std::atof(p));
    } else if (std::strcmp(argv[i], "--impairments") == 0 && i + 1 < argc) {
      g_impairments.clear();
      for (char* p = std::strtok(argv[++i], ","); p; p = std::strtok(nullptr, ","))
        g_impairments.push_back(synth::impairmentFromName(p));
    } else if (std::strcmp(argv[i], "--table-only") == 0) {
      table_only = true;
    } else {
      argv[kept++] = argv[i];
    }
  }
  argc = kept;
  if (table_only) {
    const bool ok = table();
    if (!ok) std::fprintf(stderr, "mmc_bench_gait: a goal of the synthetic gait is missed (see the table)\n");
    return ok ? 0 : 1;
  }
  return bench::checkThenRunBenchmarks(argc, argv, "mmc_bench_gait", table,
                                       "a goal of the synthetic gait is missed (see the table)");
}
