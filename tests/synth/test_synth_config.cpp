// Tests of the synthetic session's configuration ranges: validate() (synth/world.hpp), its use by the TOML reader
// (synth/config_toml.hpp) and by generateSession(), and `mmc synth --seed`.
#include <mmc/synth/config_toml.hpp>
#include <mmc/synth/world.hpp>

#if __has_include("commands.hpp")
#include "commands.hpp"
#define MMC_SYNTH_CONFIG_TEST_TOOL 1
#endif

#include "../test_util.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using mmc::synth::SessionConfig;

/// The message of the mmc::Error that `f` throws ("" and a test failure when it throws none).
std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const mmc::Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "no mmc::Error";
  return "";
}

/// Whether `message` contains `fragment` (a test failure showing the message otherwise).
void expectContains(const std::string& message, const std::string& fragment) {
  EXPECT_NE(message.find(fragment), std::string::npos) << "'" << fragment << "' not in: " << message;
}


TEST(SynthConfigValidate, DefaultsAndTheirTomlRoundTripAreValid) {
  const SessionConfig defaults;
  EXPECT_NO_THROW(mmc::synth::validate(defaults, "defaults"));
  const std::string text = mmc::synth::sessionConfigToml(defaults);
  const SessionConfig read = mmc::synth::sessionConfigFromToml(toml::parse(text), "defaults.toml");
  EXPECT_EQ(mmc::synth::sessionConfigToml(read), text);
  EXPECT_NO_THROW(mmc::synth::validate(read, "defaults.toml"));

  // Values at the ends of their ranges are accepted, and the largest seed TOML can hold reads back.
  SessionConfig edges;
  edges.seed = 9223372036854775807ull;
  edges.gait.speed = 1.4;
  edges.second_person.gait.speed = 0.4;
  edges.subject.stature = 1.95;
  edges.subject.stature_min = edges.subject.stature_max = 1.5;
  edges.subject.mass = 35.0;
  edges.gait.severity = 1.0;
  edges.gait.step_width = 0.0;
  edges.observations.outlier_probability = 1.0;
  edges.observations.noise_dof = 2.0001;
  edges.observations.noise_scale = 0.0;
  edges.rig.cameras = 1;
  edges.start_phase = 0.0;
  edges.duration = 1.0 / 30.0;
  EXPECT_NO_THROW(mmc::synth::validate(edges, "edges"));
  const SessionConfig edges_read =
      mmc::synth::sessionConfigFromToml(toml::parse(mmc::synth::sessionConfigToml(edges)), "edges.toml");
  EXPECT_EQ(edges_read.seed, 9223372036854775807ull);
  EXPECT_EQ(mmc::synth::sessionConfigToml(edges_read), mmc::synth::sessionConfigToml(edges));
}

TEST(SynthConfigValidate, EveryKnobClassOutOfRangeNamesItsSectionAndKey) {
  struct Case {
    std::string key;  ///< "[section] key" as the message must show it
    std::function<void(SessionConfig&)> change;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Case> cases = {
      // [session]
      {"[session] seed", [](SessionConfig& c) { c.seed = 9223372036854775808ull; }},
      {"[session] seed", [](SessionConfig& c) { c.seed = static_cast<std::uint64_t>(-1); }},
      {"[session] duration", [](SessionConfig& c) { c.duration = -1.0; }},
      {"[session] duration", [](SessionConfig& c) { c.duration = 0.01; }},  // less than a frame at 30 fps
      {"[session] duration", [nan](SessionConfig& c) { c.duration = nan; }},
      {"[session] keypoint_sets", [](SessionConfig& c) { c.keypoint_sets.clear(); }},
      {"[session] keypoint_sets", [](SessionConfig& c) { c.keypoint_sets = {"movi87", "movi87"}; }},
      {"[session] keypoint_sets", [](SessionConfig& c) { c.keypoint_sets = {"../movi87"}; }},
      {"[session] start_phase", [](SessionConfig& c) { c.start_phase = 1.5; }},
      // [room]
      {"[room] width", [](SessionConfig& c) { c.room.width = 0.0; }},
      {"[room] depth", [](SessionConfig& c) { c.room.depth = -8.0; }},
      {"[room] walkway_margin", [](SessionConfig& c) { c.room.walkway_margin = -0.1; }},
      // [rig]: cameras the rig has, positive image sizes and rates
      {"[rig] cameras", [](SessionConfig& c) { c.rig.cameras = 0; }},
      {"[rig] cameras", [](SessionConfig& c) { c.rig.cameras = 12; }},
      {"[rig] image_width", [](SessionConfig& c) { c.rig.image_width = 0; }},
      {"[rig] image_height", [](SessionConfig& c) { c.rig.image_height = -1536; }},
      {"[rig] pixel_size", [](SessionConfig& c) { c.rig.pixel_size = 0.0; }},
      {"[rig] fps", [](SessionConfig& c) { c.rig.fps = 0.0; }},
      {"[rig] k1_at_4mm4", [](SessionConfig& c) { c.rig.k1_at_4mm4 = -3.0; }},
      {"[rig] principal_point_sd", [](SessionConfig& c) { c.rig.principal_point_sd = -1.0; }},
      {"[rig] mount_jitter", [](SessionConfig& c) { c.rig.mount_jitter = -0.03; }},
      // [subject]
      {"[subject] sex", [](SessionConfig& c) { c.subject.sex = "other"; }},
      {"[subject] female_fraction", [](SessionConfig& c) { c.subject.female_fraction = 1.5; }},
      {"[subject] stature", [](SessionConfig& c) { c.subject.stature = 2.2; }},
      {"[subject] stature_min", [](SessionConfig& c) { c.subject.stature_min = 1.2; }},
      {"[subject] stature_max", [](SessionConfig& c) { c.subject.stature_max = 2.1; }},
      {"[subject] stature_min, stature_max", [](SessionConfig& c) {
         c.subject.stature_min = 1.8;
         c.subject.stature_max = 1.6;
       }},
      {"[subject] mass", [](SessionConfig& c) { c.subject.mass = -5.0; }},
      {"[subject] proportion_variation", [](SessionConfig& c) { c.subject.proportion_variation = -0.7; }},
      {"[subject] max_scale_deviation", [](SessionConfig& c) { c.subject.max_scale_deviation = 1.2; }},
      {"[subject] asymmetry_sd", [](SessionConfig& c) { c.subject.asymmetry_sd = -0.004; }},
      {"[subject] asymmetry_max", [](SessionConfig& c) { c.subject.asymmetry_max = 0.5; }},
      {"[subject] marker_offset_max", [](SessionConfig& c) { c.subject.marker_offset_max = -0.02; }},
      {"[subject] surface_marker_radius", [](SessionConfig& c) { c.subject.surface_marker_radius = -0.03; }},
      // [gait]: the gait model's speeds, documented fractions
      {"[gait] speed", [](SessionConfig& c) { c.gait.speed = 3.0; }},
      {"[gait] speed", [](SessionConfig& c) { c.gait.speed = 0.2; }},
      {"[gait] speed", [nan](SessionConfig& c) { c.gait.speed = nan; }},
      {"[gait] cadence", [](SessionConfig& c) { c.gait.cadence = 300.0; }},
      {"[gait] cadence", [](SessionConfig& c) { c.gait.cadence = 60.0; }},  // 1 m/s: 2 m strides
      {"[gait] stride_length", [](SessionConfig& c) { c.gait.stride_length = -1.0; }},
      {"[gait] cadence, stride_length", [](SessionConfig& c) {
         c.gait.cadence = 140.0;
         c.gait.stride_length = 1.5;  // 1.75 m/s
       }},
      {"[gait] step_width", [](SessionConfig& c) { c.gait.step_width = -0.1; }},
      {"[gait] stance_fraction", [](SessionConfig& c) { c.gait.stance_fraction = 0.9; }},
      {"[gait] severity", [](SessionConfig& c) { c.gait.severity = 5.0; }},
      {"[gait] step_asymmetry", [](SessionConfig& c) { c.gait.step_asymmetry = 1.0; }},
      {"[gait] min_toe_clearance", [](SessionConfig& c) { c.gait.min_toe_clearance = -0.01; }},
      {"[gait] double_support_blend", [](SessionConfig& c) { c.gait.double_support_blend = 2.0; }},
      {"[gait] head_stabilisation", [](SessionConfig& c) { c.gait.head_stabilisation = -0.5; }},
      // [observations]: probabilities, scales, the Student-t's degrees of freedom
      {"[observations] noise_scale", [](SessionConfig& c) { c.observations.noise_scale = -2.0; }},
      {"[observations] noise_dof", [](SessionConfig& c) { c.observations.noise_dof = 0.0; }},
      {"[observations] noise_dof", [](SessionConfig& c) { c.observations.noise_dof = -1.0; }},
      {"[observations] noise_dof", [](SessionConfig& c) { c.observations.noise_dof = 2.0; }},
      {"[observations] noise_dof",
       [](SessionConfig& c) { c.observations.noise_dof = std::numeric_limits<double>::infinity(); }},
      {"[observations] occluded_noise_factor", [](SessionConfig& c) { c.observations.occluded_noise_factor = 0.0; }},
      {"[observations] visible_confidence", [](SessionConfig& c) { c.observations.visible_confidence = 1.2; }},
      {"[observations] visible_confidence_sd", [](SessionConfig& c) { c.observations.visible_confidence_sd = -0.05; }},
      {"[observations] occluded_confidence", [](SessionConfig& c) { c.observations.occluded_confidence = 0.0; }},
      {"[observations] occluded_confidence_sd", [](SessionConfig& c) { c.observations.occluded_confidence_sd = 1.0; }},
      {"[observations] image_margin", [](SessionConfig& c) { c.observations.image_margin = 800.0; }},
      {"[observations] outlier_probability", [](SessionConfig& c) { c.observations.outlier_probability = 2.0; }},
      {"[observations] left_right_swap_probability",
       [](SessionConfig& c) { c.observations.left_right_swap_probability = -0.1; }},
      {"[observations] dropout_probability", [](SessionConfig& c) { c.observations.dropout_probability = 1.01; }},
      {"[observations] min_visible_fraction", [](SessionConfig& c) { c.observations.min_visible_fraction = 0.0; }},
      {"[observations] second_person_detection_probability",
       [nan](SessionConfig& c) { c.observations.second_person_detection_probability = nan; }},
      {"[observations] identity_swap_start_probability",
       [](SessionConfig& c) { c.observations.identity_swap_start_probability = 3.0; }},
      {"[observations] identity_swap_mean_frames",
       [](SessionConfig& c) { c.observations.identity_swap_mean_frames = 0.0; }},
      {"[observations] capsule_radius_scale", [](SessionConfig& c) { c.observations.capsule_radius_scale = -1.0; }},
      // [second_person] and its subject and gait, checked like the subject's
      {"[second_person] speed", [](SessionConfig& c) { c.second_person.speed = 2.5; }},
      {"[second_person] start", [](SessionConfig& c) { c.second_person.start = {0.8, 0.3}; }},
      {"[second_person] end", [](SessionConfig& c) { c.second_person.end = {-0.4, -0.9}; }},
      {"[second_person] start, end", [](SessionConfig& c) { c.second_person.end = c.second_person.start; }},
      {"[second_person.subject] mass", [](SessionConfig& c) { c.second_person.subject.mass = -5.0; }},
      {"[second_person.gait] severity", [](SessionConfig& c) { c.second_person.gait.severity = 5.0; }},
  };
  for (const Case& test : cases) {
    SessionConfig config;
    test.change(config);
    const std::string message = errorOf([&] { mmc::synth::validate(config, "in code"); });
    EXPECT_EQ(message.rfind("in code: " + test.key + ": expected ", 0), 0u) << test.key << ": " << message;
    EXPECT_NE(message.find(", got "), std::string::npos) << message;
  }
}

TEST(SynthConfigValidate, MessagesGiveTheAllowedRangeAndTheValue) {
  SessionConfig config;
  config.observations.noise_dof = 0.0;
  EXPECT_EQ(errorOf([&] { mmc::synth::validate(config, "session.toml"); }),
            "session.toml: [observations] noise_dof: expected > 2 (a Student-t with finite variance; large values "
            "approach a Gaussian), got 0");
  config = SessionConfig{};
  config.gait.speed = 3.0;
  EXPECT_EQ(errorOf([&] { mmc::synth::validate(config, "x"); }),
            "x: [gait] speed: expected a speed in [0.4, 1.4] m/s (the gait model's range), got 3 m/s");
  config = SessionConfig{};
  config.observations.outlier_probability = 2.0;
  EXPECT_EQ(errorOf([&] { mmc::synth::validate(config, "x"); }),
            "x: [observations] outlier_probability: expected a probability in [0, 1], got 2");
  config = SessionConfig{};
  config.subject.mass = -5.0;
  EXPECT_EQ(errorOf([&] { mmc::synth::validate(config, "x"); }),
            "x: [subject] mass: expected 0 (from the weight-on-stature regression) or [35, 150] kg, got -5 kg");
  config = SessionConfig{};
  config.seed = static_cast<std::uint64_t>(-1);
  EXPECT_EQ(errorOf([&] { mmc::synth::validate(config, "x"); }),
            "x: [session] seed: expected 0 to 9223372036854775807 (2^63 - 1, TOML's integer range), got "
            "18446744073709551615");
}

TEST(SynthConfigValidate, AFileWithABadValueNamesTheFileSectionKeyAndLine) {
  const mmc::test::TemporaryFolder folder("mmc_test_synth_config_");
  const fs::path& dir = folder.path();
  const fs::path file = dir / "session.toml";
  std::ofstream(file) << "[session]\nseed = 3\n\n[observations]\nnoise = true\nnoise_dof = 0\n";
  EXPECT_EQ(errorOf([&] { mmc::synth::readSessionConfig(file); }),
            file.string() + ": [observations] noise_dof (line 6): expected > 2 (a Student-t with finite variance; "
                            "large values approach a Gaussian), got 0");
  // Sub-tables of [second_person] are located too; NaN from TOML is out of every range.
  const auto readError = [&] { return errorOf([&] { mmc::synth::readSessionConfig(file); }); };
  std::ofstream(file) << "[second_person.gait]\nspeed = 3.0\n";
  expectContains(readError(), file.string() + ": [second_person.gait] speed (line 2): expected");
  std::ofstream(file) << "[second_person]\nenabled = false\n[second_person.subject]\nstature = 1.2\n";
  expectContains(readError(), "[second_person.subject] stature (line 4)");
  std::ofstream(file) << "[gait]\nseverity = nan\n";
  expectContains(readError(), "[gait] severity (line 2): expected [0, 1], got nan");
  // Cross-knob errors: located at their first key, or at the knob whose range depends on another section's.
  std::ofstream(file) << "[subject]\nstature_max = 1.6\nstature_min = 1.8\n";
  expectContains(readError(), "[subject] stature_min, stature_max (line 3): expected stature_min <= stature_max");
  std::ofstream(file) << "[rig]\nimage_width = 64\nimage_height = 64\n[observations]\nimage_margin = 40\n";
  expectContains(readError(),
                 "[observations] image_margin (line 5): expected 0 to less than half the smaller image side (32 px), "
                 "got 40 px");
  std::ofstream(file) << "[session]\nduration = 0.5\n[rig]\nfps = 1\n";
  expectContains(readError(), "[session] duration (line 2): expected 0");
}

TEST(SynthConfigValidate, GenerateSessionChecksConfigsBuiltInCode) {
  SessionConfig config;
  config.observations.noise_dof = -1.0;
  // Checked before anything else (no keypoint set models needed to see it).
  const std::string message = errorOf([&] { mmc::synth::generateSession(config, {}); });
  EXPECT_EQ(message.rfind("generateSession: [observations] noise_dof: expected > 2", 0), 0u) << message;
}

#ifdef MMC_SYNTH_CONFIG_TEST_TOOL
TEST(SynthConfigValidate, ToolRejectsSeedsOutsideTomlIntegersAndBadConfigValues) {
  const mmc::test::TemporaryFolder folder("mmc_test_synth_config_");
  const fs::path& dir = folder.path();
  for (const std::string seed : {"-1", "9223372036854775808", "18446744073709551615", "99999999999999999999", "1e3",
                                 "0x10", ""}) {
    std::ostringstream out, err;
    const int code = mmc::tools::runWithArgs(mmc::tools::runSynth,
                                             {"mmc synth", "--out", (dir / "s").string(), "--seed", seed}, out, err);
    EXPECT_EQ(code, 2) << seed;
    EXPECT_NE(err.str().find("--seed"), std::string::npos) << err.str();
    EXPECT_NE(err.str().find("expected an integer from 0 to 9223372036854775807"), std::string::npos) << err.str();
  }
  {
    std::ostringstream out, err;
    EXPECT_EQ(mmc::tools::runWithArgs(mmc::tools::runSynth,
                                      {"mmc synth", "--out", (dir / "s").string(), "--duration", "-1"}, out, err),
              2);
    EXPECT_NE(err.str().find("--duration: expected 0 (the whole walkway) or a positive number of seconds, got '-1'"),
              std::string::npos)
        << err.str();
  }
  {
    // What the options change is checked before any work (the file alone is checked when it is read).
    std::ostringstream out, err;
    EXPECT_EQ(mmc::tools::runWithArgs(mmc::tools::runSynth,
                                      {"mmc synth", "--out", (dir / "s").string(), "--keypoints", "movi87,movi87"}, out,
                                      err),
              1);
    EXPECT_NE(err.str().find("options: [session] keypoint_sets: expected each keypoint set once"), std::string::npos)
        << err.str();
  }
  // The case: noise_dof = 0 used to exit 0 with NaN keypoints of positive confidence.
  const fs::path config = dir / "bad.toml";
  std::ofstream(config) << "[observations]\nnoise_dof = 0\n";
  std::ostringstream out, err;
  EXPECT_EQ(mmc::tools::runWithArgs(mmc::tools::runSynth,
                                    {"mmc synth", "--out", (dir / "s").string(), "--config", config.string(), "--seed",
                                     "9223372036854775807"},
                                    out, err),
            1);
  EXPECT_NE(err.str().find(config.string() + ": [observations] noise_dof (line 2): expected > 2"), std::string::npos)
      << err.str();
  EXPECT_FALSE(fs::exists(dir / "s"));
}
#endif

}  // namespace
