// The synthetic gait against what a gait lab expects of a walk (issue 8): the achieved stance fraction, Zeni et al.
// events on the true markers against the walkway, the knee at initial contact, the feet on the floor, and the steps
// as asked or an error, over generated subjects x speeds 0.4-1.4 m/s x every impairment: 50 healthy subjects at
// every speed, and 50 subjects per impairment, each at one speed in turn. The full product (50 subjects for each of
// the 36 pairs) is the table of mmc_bench_gait.
#include <mmc/io/load_model.hpp>
#include <mmc/synth/gait.hpp>
#include <mmc/synth/gait_cycle_data.hpp>
#include <mmc/synth/random.hpp>
#include <mmc/synth/subject.hpp>

#include "gait_figures.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

namespace {

using namespace mmc;

const std::string kRoot = std::string(MMC_SOURCE_DIR) + "/";
constexpr double kDeg = M_PI / 180.0;

const kinematics::Model<double>& movi87() {
  static const kinematics::Model<double> model = io::loadModel(
      kRoot + "models/rajagopal_neck/rajagopal_neck.urdf", kRoot + "models/rajagopal_neck/markers_movi87.toml");
  return model;
}

TEST(SynthGaitCycle, ToeOffPhaseIsZenisOnTheCycle) {
  // On the cycle itself (unscaled model, the stance fraction that leaves the phase unwarped), the right heel marker
  // leads the PSIS midpoint most at phase 0 (the cycle's heel strike) and the toe marker lags it most at the
  // cycle's toe-off phase: both events by Zeni et al.'s method, the one metrics::detectGaitEvents() uses.
  const auto& model = movi87();
  const synth::GaitCycle& cycle = synth::measuredGaitCycle();
  synth::GaitConfig config;
  synth::GaitParameters parameters = synth::resolveGaitParameters(config, 1.70);
  parameters.stance_fraction = cycle.toe_off_phase - synth::detail::kContactPhase;
  const synth::detail::GaitPattern pattern(model, cycle, parameters, config, {});
  for (double phase : {0.0, 0.3, cycle.toe_off_phase, 0.9}) EXPECT_NEAR(pattern.warped(phase), phase, 1e-12);
  kinematics::Data<double> data(model);
  Eigen::VectorXd q(model.numCoordinates());
  const int heel = model.findMarker("rhee"), toe = model.findMarker("rtoe"), a = model.findMarker("lpsis"),
            b = model.findMarker("rpsis");
  ASSERT_TRUE(heel >= 0 && toe >= 0 && a >= 0 && b >= 0);
  double lead = -1e9, lag = 1e9, heel_phase = -1.0, toe_phase = -1.0;
  for (int i = 0; i < 2000; ++i) {
    const double phase = i / 2000.0;
    pattern.coordinates(phase * pattern.period(), q.data(), false);
    kinematics::computeMarkers(model, data, q.data());
    const double pelvis = 0.5 * (data.marker_positions(0, a) + data.marker_positions(0, b));
    const double h = data.marker_positions(0, heel) - pelvis, t = data.marker_positions(0, toe) - pelvis;
    if (h > lead) lead = h, heel_phase = phase > 0.5 ? phase - 1.0 : phase;
    if (t < lag) lag = t, toe_phase = phase;
  }
  EXPECT_NEAR(heel_phase, 0.0, 0.003);
  EXPECT_NEAR(toe_phase, cycle.toe_off_phase, 0.003);
}

/// The bounds a walk is held to, per impairment (s, m, rad). Issue 8's goals where the walks meet them: heel
/// strikes of the healthy walk within one frame at 30 fps at 0.6-1.4 m/s, toe offs within one frame from 0.8 m/s,
/// the knee 0-8 deg at contact, no true marker below the floor. Elsewhere what they measure now over the sweeps
/// below (50 subjects, mmc_bench_gait), with a small margin, so that a regression shows:
/// - the healthy walk's toe offs come up to 41 ms after the walkway's at 0.6 m/s (the trailing foot leaves the
///   floor before its scheduled toe off);
/// - the heel contact point dips up to 6 mm under the floor at heel strike (the swing foot lands when it is
///   kEarlyContactDepth under it, and the double-support blend passes the pelvis over);
/// - the impaired walks' events are further off, and their feet go up to 5 cm into the floor (foot drop, stiff knee
///   and hip circumduction; asymmetric steps at 1.4 m/s in mmc_bench_gait): known defects of the generator.
struct Bounds {
  double heel_strike = 1.0 / 30.0, toe_off = 1.0 / 30.0, toe_off_slow = 0.045, knee_max = 8.0 * kDeg;
  double lowest_contact = -0.007, lowest_marker = 0.0;
  int max_refused = 0;  ///< of the walks of the sweep
};
Bounds boundsFor(synth::Impairment impairment) {
  // Measured over the sweeps below (worst heel strike / toe off error, lowest contact point / marker, refusals):
  // healthy 24 / 41 ms (0.6 m/s; 28 ms from 0.8), -5.7 / 0.0 mm, 2 of 300; foot drop 46 / 116 ms, -45 / -34 mm, 3;
  // stiff knee 27 / 60 ms, -43 / -15 mm, 1; hip circumduction 39 / 74 ms, -46 / -17 mm, 0; asymmetric steps
  // 23 / 41 ms, -3.7 / -0.1 mm, 0; slow small steps 19 / 30 ms, -1.3 / 0.0 mm, 0.
  Bounds b;
  switch (impairment) {
    case synth::Impairment::None:
      b.max_refused = 3;
      break;
    case synth::Impairment::FootDrop:
      b.heel_strike = 0.055, b.toe_off = b.toe_off_slow = 0.13, b.knee_max = 10.5 * kDeg;
      b.lowest_contact = -0.055, b.lowest_marker = -0.04, b.max_refused = 5;
      break;
    case synth::Impairment::StiffKnee:
      b.heel_strike = 0.035, b.toe_off = b.toe_off_slow = 0.07, b.lowest_contact = -0.05, b.lowest_marker = -0.02;
      b.max_refused = 3;
      break;
    case synth::Impairment::HipCircumduction:
      b.heel_strike = 0.045, b.toe_off = b.toe_off_slow = 0.085, b.lowest_contact = -0.055, b.lowest_marker = -0.022;
      b.max_refused = 2;
      break;
    case synth::Impairment::AsymmetricSteps:
      b.heel_strike = 0.03, b.toe_off = b.toe_off_slow = 0.05, b.lowest_contact = -0.008, b.lowest_marker = -0.003;
      b.max_refused = 2;
      break;
    case synth::Impairment::SlowSmallSteps:
      b.heel_strike = 0.025, b.toe_off = b.toe_off_slow = 0.04, b.lowest_contact = -0.004, b.max_refused = 2;
      break;
  }
  return b;
}

/// What a sweep found, for the failure messages.
struct SweepFigures {
  int walks = 0, refused = 0, events = 0;
  double worst_heel_strike = 0.0, worst_toe_off = 0.0, lowest_contact = 0.0, lowest_marker = 0.0;
};

/// One walk of subject `seed` at `speed` with `impairment`, checked against the bounds; refusals are counted.
void checkWalk(std::uint64_t seed, double speed, synth::Impairment impairment, SweepFigures& figures) {
  const auto& model = movi87();
  const std::string what = std::string(synth::toString(impairment)) + " at " + std::to_string(speed) +
                           " m/s, subject seed " + std::to_string(seed);
  const synth::SyntheticSubject subject = synth::generateSubject(model, {}, synth::streamSeed(seed, "subject"));
  synth::GaitConfig config;
  config.speed = speed;
  config.impairment = impairment;
  const double T = synth::resolveGaitParameters(config, subject.stature).cycleTime();
  synth::Walk walk;
  try {
    walk = synth::generateWalk(model, subject.body.group_scales.data(), subject.stature, config, {},
                               std::max(3.0, 3.5 * T), 30.0);
  } catch (const Error& e) {
    // A walk the solve cannot make is an error naming its knobs, never a walk with the wrong steps.
    const std::string message = e.what();
    EXPECT_NE(message.find("did not converge"), std::string::npos) << what << ": " << message;
    EXPECT_NE(message.find("impairment = " + std::string(synth::toString(impairment))), std::string::npos)
        << message;
    EXPECT_NE(message.find("speed = "), std::string::npos) << message;
    ++figures.refused;
    return;
  }
  ++figures.walks;
  // The solve's residual (stride, width, step difference) within what the accepted steps allow.
  EXPECT_LT(walk.solve.step_residual, 2.0 * synth::kMaxStepError) << what;
  EXPECT_GE(walk.solve.step_rounds, 1) << what;
  const test::WalkFigures f = test::measureWalk(walk, config, model, subject);
  ASSERT_GE(f.steps, 4) << what;
  ASSERT_GE(f.stance_fraction_error.size(), 2u) << what;
  // Stance fraction as asked (goal: 1 %; by construction it is exact up to the event times' precision).
  EXPECT_LT(test::maxAbs(f.stance_fraction_error), 0.001) << what;
  // Steps and width as asked: generateWalk refuses a walk whose mean steps or width miss by kMaxStepError (1 mm);
  // single steps scatter by a few tenths of a mm more.
  EXPECT_LT(f.step_error, 1.5 * synth::kMaxStepError) << what;
  // The knee nearly straight at initial contact.
  ASSERT_FALSE(f.knee_at_contact.empty()) << what;
  const Bounds bounds = boundsFor(impairment);
  for (double knee : f.knee_at_contact) {
    EXPECT_GE(knee, 0.0) << what;
    EXPECT_LE(knee, bounds.knee_max) << what;
  }
  // The feet's contact points (heel, ball, toe tip) and the true markers do not go through the floor.
  EXPECT_GT(f.lowest_contact, bounds.lowest_contact) << what;
  EXPECT_GE(f.lowest_marker, bounds.lowest_marker) << what << ": " << f.lowest_marker_name;
  figures.lowest_contact = std::min(figures.lowest_contact, f.lowest_contact);
  figures.lowest_marker = std::min(figures.lowest_marker, f.lowest_marker);
  // Zeni's events on the true markers where the walkway has its contacts (0.6-1.4 m/s).
  if (walk.requested.speed >= 0.6 - 1e-9) {
    EXPECT_EQ(f.missed_heel_strikes, 0) << what;
    ASSERT_GE(f.heel_strike_error.size(), 2u) << what;
    ASSERT_GE(f.toe_off_error.size() + f.missed_toe_offs, 2u) << what;
    EXPECT_LE(test::maxAbs(f.heel_strike_error), bounds.heel_strike) << what;
    EXPECT_LE(test::maxAbs(f.toe_off_error), walk.requested.speed < 0.7 ? bounds.toe_off_slow : bounds.toe_off)
        << what;
    figures.worst_heel_strike = std::max(figures.worst_heel_strike, test::maxAbs(f.heel_strike_error));
    figures.worst_toe_off = std::max(figures.worst_toe_off, test::maxAbs(f.toe_off_error));
    ++figures.events;
  }
}

void report(const char* name, const SweepFigures& f) {
  std::printf("%s: %d walks, %d refused; worst heel strike %.1f ms, toe off %.1f ms; lowest contact %.1f mm, "
              "marker %.1f mm\n",
              name, f.walks, f.refused, 1e3 * f.worst_heel_strike, 1e3 * f.worst_toe_off, 1e3 * f.lowest_contact,
              1e3 * f.lowest_marker);
}

constexpr double kSpeeds[] = {0.4, 0.6, 0.8, 1.0, 1.2, 1.4};

TEST(SynthGaitSweep, FiftyHealthySubjectsAtEverySpeed) {
  // 50 subjects x 6 speeds.
  SweepFigures figures;
  for (int i = 0; i < 50; ++i)
    for (double speed : kSpeeds) checkWalk(1 + i, speed, synth::Impairment::None, figures);
  report("healthy", figures);
  EXPECT_LE(figures.refused, boundsFor(synth::Impairment::None).max_refused);
  EXPECT_GE(figures.events, 240);
}

/// 50 subjects with `impairment`, each at one of the 6 speeds in turn (every speed by 8-9 subjects); the full
/// product is mmc_bench_gait's table.
void impairedSweep(synth::Impairment impairment) {
  SweepFigures figures;
  for (int i = 0; i < 50; ++i) checkWalk(1 + i, kSpeeds[i % 6], impairment, figures);
  report(synth::toString(impairment), figures);
  EXPECT_LE(figures.refused, boundsFor(impairment).max_refused);
  EXPECT_GE(figures.walks, 50 - boundsFor(impairment).max_refused);
}

TEST(SynthGaitSweep, FiftySubjectsWithFootDrop) { impairedSweep(synth::Impairment::FootDrop); }
TEST(SynthGaitSweep, FiftySubjectsWithStiffKnee) { impairedSweep(synth::Impairment::StiffKnee); }
TEST(SynthGaitSweep, FiftySubjectsWithHipCircumduction) { impairedSweep(synth::Impairment::HipCircumduction); }
TEST(SynthGaitSweep, FiftySubjectsWithAsymmetricSteps) { impairedSweep(synth::Impairment::AsymmetricSteps); }
TEST(SynthGaitSweep, FiftySubjectsWithSlowSmallSteps) { impairedSweep(synth::Impairment::SlowSmallSteps); }

}  // namespace
