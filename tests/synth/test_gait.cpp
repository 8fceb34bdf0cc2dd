// The synthetic gait against what a gait lab expects of a walk (issue 8): the achieved stance fraction, Zeni et al.
// events on the true markers against the walkway, the knee at initial contact, the feet on the floor, and the steps
// as asked or an error, over generated subjects x speeds 0.4-1.4 m/s x every impairment. The full product (50
// subjects each) is the table of mmc_bench_gait; here each subject walks one (speed, impairment) pair, so that 60
// subjects cover all 36 pairs.
#include <mmc/io/load_model.hpp>
#include <mmc/synth/gait.hpp>
#include <mmc/synth/gait_cycle_data.hpp>
#include <mmc/synth/random.hpp>
#include <mmc/synth/subject.hpp>

#include "gait_figures.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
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

/// The bounds a walk is held to, per impairment (s, m, rad): issue 8's goals where the walks meet them (heel
/// strikes of the healthy walk within one frame at 30 fps, the knee 0-8 deg at contact), elsewhere what they measure
/// now (mmc_bench_gait, 20 subjects) with a small margin, so that a regression shows: the healthy walk's toe offs
/// come up to 44 ms after the walkway's at 0.6 m/s (within a frame from 0.8 m/s); the impaired walks' events are
/// further off, and the feet's contact points go a few mm (healthy) to 4 cm (foot drop at 1.2 m/s, hip
/// circumduction at 1.4 m/s) into the floor.
struct Bounds {
  double heel_strike = 1.0 / 30.0, toe_off = 0.050, knee_max = 8.0 * kDeg, lowest_contact = -0.008;
};
Bounds boundsFor(synth::Impairment impairment) {
  Bounds b;
  switch (impairment) {
    case synth::Impairment::FootDrop:
      b.heel_strike = 0.055, b.toe_off = 0.13, b.knee_max = 10.5 * kDeg, b.lowest_contact = -0.045;
      break;
    case synth::Impairment::StiffKnee:
      b.heel_strike = 0.045, b.toe_off = 0.07, b.lowest_contact = -0.02;
      break;
    case synth::Impairment::HipCircumduction:
      b.heel_strike = 0.045, b.toe_off = 0.07, b.lowest_contact = -0.045;
      break;
    case synth::Impairment::AsymmetricSteps:
      b.heel_strike = 0.04, b.toe_off = 0.06, b.lowest_contact = -0.01;
      break;
    default:
      break;
  }
  return b;
}

TEST(SynthGaitSweep, SubjectsSpeedsAndImpairmentsWalkAsAGaitLabExpects) {
  const auto& model = movi87();
  const double speeds[] = {0.4, 0.6, 0.8, 1.0, 1.2, 1.4};
  const synth::Impairment impairments[] = {synth::Impairment::None,          synth::Impairment::FootDrop,
                                           synth::Impairment::StiffKnee,     synth::Impairment::HipCircumduction,
                                           synth::Impairment::AsymmetricSteps, synth::Impairment::SlowSmallSteps};
  int walks = 0, refused = 0, events = 0;
  for (int i = 0; i < 60; ++i) {
    const std::uint64_t seed = 101 + i;
    const double speed = speeds[i % 6];
    const synth::Impairment impairment = impairments[(i / 6) % 6];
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
      ++refused;
      continue;
    }
    ++walks;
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
    // The feet's contact points (heel, ball, toe tip) do not go through the floor.
    EXPECT_GT(f.lowest_contact, bounds.lowest_contact) << what;
    // Zeni's events on the true markers where the walkway has its contacts (0.6-1.4 m/s).
    if (walk.requested.speed >= 0.6 - 1e-9) {
      EXPECT_EQ(f.missed_heel_strikes, 0) << what;
      ASSERT_GE(f.heel_strike_error.size(), 2u) << what;
      ASSERT_GE(f.toe_off_error.size() + f.missed_toe_offs, 2u) << what;
      EXPECT_LE(test::maxAbs(f.heel_strike_error), bounds.heel_strike) << what;
      EXPECT_LE(test::maxAbs(f.toe_off_error), bounds.toe_off) << what;
      ++events;
    }
  }
  // Refusals are the exception (mmc_bench_gait, 20 subjects: 1 healthy walk in 120, 12 of 120 with foot drop, a few
  // of the other impairments).
  EXPECT_LE(refused, 5);
  EXPECT_GE(walks, 55);
  EXPECT_GE(events, 40);
}

}  // namespace
