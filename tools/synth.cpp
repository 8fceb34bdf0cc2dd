// `mmc synth --out DIR [--config FILE] [--seed N] [--duration S] [--keypoints SETS] [--detector PRESET]`: a synthetic gait-lab session
// with ground truth (see include/mmc/synth/session.hpp for what it writes).
#include "commands.hpp"

#include <mmc/io/load_model.hpp>
#include <mmc/io/model_files.hpp>
#include <mmc/synth/config_toml.hpp>
#include <mmc/synth/session.hpp>
#include <mmc/synth/world.hpp>

#include <CLI/CLI.hpp>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <exception>
#include <sstream>
#include <string>

namespace mmc::tools {
namespace {

constexpr const char* kSkeleton = "rajagopal_neck/rajagopal_neck.urdf";

// findModelFile() is the tools' shared one (commands.hpp).

/// A seed as the command line gives it: decimal digits only, 0 to 2^63 - 1 (session.toml records the seed as a TOML
/// integer, a signed 64-bit number). Returns "" when valid, otherwise what is wrong (CLI11 validator convention).
std::string seedError(const std::string& text) {
  constexpr std::uint64_t kMax = 9223372036854775807ull;  // 2^63 - 1
  const std::string expected = "expected an integer from 0 to 9223372036854775807 (2^63 - 1), got '" + text + "'";
  if (text.empty() || text.size() > 19 || text.find_first_not_of("0123456789") != std::string::npos) return expected;
  const std::uint64_t value = std::stoull(text);  // <= 19 digits: fits in 64 bits
  return value <= kMax ? std::string() : expected;
}

/// A duration in seconds: a finite number >= 0 (0 = the whole walkway). "" when valid (CLI11 validator convention).
std::string durationError(const std::string& text) {
  const std::string expected = "expected 0 (the whole walkway) or a positive number of seconds, got '" + text + "'";
  try {
    std::size_t used = 0;
    const double value = std::stod(text, &used);
    return used == text.size() && std::isfinite(value) && value >= 0.0 ? std::string() : expected;
  } catch (const std::exception&) {
    return expected;
  }
}

std::vector<std::string> splitList(const std::string& text) {
  std::vector<std::string> items;
  std::stringstream s(text);
  std::string item;
  while (std::getline(s, item, ','))
    if (!item.empty()) items.push_back(item);
  return items;
}

}  // namespace

int runSynth(int argc, char** argv, std::ostream& out, std::ostream& err) {
  const std::string command = argc > 0 ? argv[0] : "mmc synth";
  CLI::App app(
      "Generate a synthetic gait-lab session with ground truth: a subject walking the diagonal of a 7.4 m x 8 m room, "
      "a second person, 10 cameras; calibration, OpenPose JSON and .npz keypoints, and the truth (.mot, .trc, "
      "subject TOML, walkway CSV).",
      command);
  std::string out_dir, config_path, keypoints, seed_text, detector;
  double duration = 0.0;
  bool quiet = false;
  app.add_option("--out", out_dir, "the session folder to write (created when missing)")->required();
  app.add_option("--config", config_path, "a TOML file of knobs (see include/mmc/synth/config_toml.hpp); defaults otherwise");
  auto* seed_option = app.add_option("--seed", seed_text, "the random seed, 0 to 2^63 - 1 (overrides the config's)")
                          ->check(CLI::Validator(seedError, "", "seed"))
                          ->type_name("INT");
  auto* duration_option =
      app.add_option("--duration", duration, "seconds to record (overrides the config's; 0 = the whole walkway)")
          ->check(CLI::Validator(durationError, "", "duration"));
  app.add_option("--keypoints", keypoints, "keypoint sets, comma-separated: movi87, halpe26, body25b, coco17");
  app.add_option("--detector", detector,
                 "the 2D detector preset (replaces the config's [observations]): correlated (the default: biased, "
                 "temporally correlated, confidence falling with the error) or independent (white noise, no bias)")
      ->check(CLI::IsMember(synth::detectorPresetNames()));
  app.add_flag("--quiet", quiet, "no progress output");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e, out, err) == 0 ? 0 : 2;
  }

  return reportErrors(command, err, [&] {
    synth::SessionConfig config = config_path.empty() ? synth::SessionConfig{} : synth::readSessionConfig(config_path);
    if (seed_option->count() > 0) config.seed = std::stoull(seed_text);  // checked by seedError()
    if (duration_option->count() > 0) config.duration = duration;
    if (!keypoints.empty()) config.keypoint_sets = splitList(keypoints);
    if (!detector.empty()) config.observations = synth::detectorPreset(detector);
    check(!config.keypoint_sets.empty(), "--keypoints", "no keypoint set given");
    // The file's knobs are checked (readSessionConfig); what the options changed is checked here, before any work.
    synth::validate(config, "options");

    const auto start = std::chrono::steady_clock::now();
    std::vector<synth::KeypointSetModel> models;
    const std::string skeleton = findModelFile(kSkeleton);
    for (const std::string& name : config.keypoint_sets) {
      synth::KeypointSetModel m;
      m.name = name;
      m.model_file = kSkeleton;
      m.marker_set_file = "rajagopal_neck/markers_" + name + ".toml";
      m.keypoints = io::readKeypointSet(findModelFile("keypoints/" + name + ".toml"));
      m.model = io::loadModel(skeleton, findModelFile(m.marker_set_file));
      models.push_back(std::move(m));
    }
    std::string last_stage;
    int last_percent = -1;
    const synth::ProgressCallback progress = [&](const std::string& stage, double fraction) {
      if (quiet) return;
      const int percent = static_cast<int>(fraction * 100.0 + 0.5);
      if (stage == last_stage && percent < 100 && percent - last_percent < 25) return;
      if (stage != last_stage) last_percent = -1;
      if (stage == last_stage && percent == last_percent) return;
      last_stage = stage;
      last_percent = percent;
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      out << "  [" << formatFixed(seconds, 1) << " s] " << stage << " " << percent << " %\n" << std::flush;
    };

    const synth::SyntheticSession session = synth::generateSession(config, models, progress);
    const synth::Walk& walk = session.walk;
    const synth::SyntheticSubject& subject = session.sets.front().subject;
    if (!quiet) {
      out << "Session      seed " << config.seed << ", " << session.rig.size() << " cameras at "
          << formatFixed(config.rig.fps, 0) << " fps, " << formatFixed(session.duration, 2) << " s ("
          << walk.motion.frames << " frames)\n";
      out << "Subject      " << synth::toString(subject.sex) << ", " << formatFixed(subject.stature, 3) << " m, "
          << formatFixed(subject.mass, 1) << " kg\n";
      out << "Gait         " << formatFixed(walk.requested.speed, 2) << " m/s, " << formatFixed(walk.requested.cadence, 1)
          << " steps/min, stride " << formatFixed(walk.achieved.stride_length, 3) << " m, steps "
          << formatFixed(walk.step_length_right, 3) << " / " << formatFixed(walk.step_length_left, 3)
          << " m (right / left), width " << formatFixed(walk.achieved.step_width, 3) << " m, impairment "
          << synth::toString(config.gait.impairment) << ", " << walk.footfalls.size() << " footfalls\n";
    }
    const synth::SessionFiles files = synth::writeSession(out_dir, session, models, progress);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    out << "Wrote        " << out_dir << " (" << files.files.size() << " files and folders) in " << formatFixed(seconds, 1)
        << " s\n";
    return 0;
  });
}

}  // namespace mmc::tools
