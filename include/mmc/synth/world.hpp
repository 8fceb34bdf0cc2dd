// The synthetic gait lab in memory: one configuration (every knob, with defaults) and the session it generates: the
// room's camera rig, a subject walking the diagonal walkway, a second person crossing the room, and what each
// keypoint set's detector would report, with the ground truth. Writing it to disk: session.hpp; reading the
// configuration from TOML: config_toml.hpp.
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/core/keypoint_set.hpp>
#include <mmc/core/types.hpp>
#include <mmc/kinematics.hpp>
#include <mmc/synth/gait.hpp>
#include <mmc/synth/observations.hpp>
#include <mmc/synth/random.hpp>
#include <mmc/synth/rig.hpp>
#include <mmc/synth/subject.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace mmc::synth {

/// The second person: another subject walking a straight line across the room (by default along y = 0.325 room
/// depths, from x = +0.42 to -0.42 room widths: they pass the walkway's far end early, long before the subject
/// gets there), at the speed that covers the line in the session (clamped to 0.5-1.3 m/s) unless `speed` is set.
struct SecondPersonConfig {
  bool enabled = true;
  SubjectConfig subject;
  GaitConfig gait;                 ///< gait.speed is ignored when `speed` is 0 (the speed then covers the line)
  double speed = 0.0;              ///< m/s; 0 = line length / session duration, clamped to 0.5-1.3
  Eigen::Vector2d start = Eigen::Vector2d(0.42, 0.325);  ///< in room widths (x) and depths (y) from the centre
  Eigen::Vector2d end = Eigen::Vector2d(-0.42, 0.325);
};

/// Every knob of a synthetic session, with its defaults.
struct SessionConfig {
  std::uint64_t seed = 1;
  /// s; 0 = the time the subject needs to walk the whole walkway (10.1 m) at its speed.
  double duration = 0.0;
  /// Keypoint sets to observe, by name: movi87, halpe26, body25b, coco17 (each needs its model marker set).
  std::vector<std::string> keypoint_sets = {"movi87"};
  /// Gait phase at t = 0 in cycles after a right heel strike; negative: drawn from the seed.
  double start_phase = -1.0;
  RoomConfig room;
  RigConfig rig;
  SubjectConfig subject;
  GaitConfig gait;
  ObservationConfig observations;
  SecondPersonConfig second_person;
};

/// A keypoint set as the session observes it: the set, the model carrying its markers (same skeleton for all sets),
/// and the model file names for the record.
struct KeypointSetModel {
  std::string name;                 ///< movi87, halpe26, ...
  KeypointSet keypoints;
  kinematics::Model<double> model;  ///< the skeleton with this set's markers (names = keypoint names)
  std::string model_file;           ///< for the record (e.g. models/rajagopal_neck/rajagopal_neck.urdf)
  std::string marker_set_file;      ///< for the record (e.g. models/rajagopal_neck/markers_movi87.toml)
};

/// One keypoint set's part of a session: the subject's body for this set's markers, what the cameras saw, the true
/// marker trajectories (model marker order, world frame).
struct KeypointSetSession {
  std::string name;
  SyntheticSubject subject;         ///< same sex, stature, mass and scales for every set; this set's markers
  SyntheticSubject second_subject;  ///< the second person's body for this set's markers (when enabled)
  Observations observations;
  MarkerTrajectories markers;       ///< the subject's true markers (this set's model markers)
};

/// A generated session.
struct SyntheticSession {
  SessionConfig config;
  CameraRig rig;
  WalkPath walkway;
  double duration = 0.0;          ///< s
  Walk walk;                      ///< the subject's motion and footfalls
  bool has_second_person = false;
  WalkPath second_path;
  Walk second_walk;
  std::vector<KeypointSetSession> sets;  ///< in the order of SessionConfig::keypoint_sets
};

/// Progress of a long run: a stage name ("subject", "gait", "observations movi87", "writing ...") and the fraction
/// of it done (0-1). The library never prints; a tool passes a callback that does.
using ProgressCallback = std::function<void(const std::string& stage, double fraction)>;

/// Generates a session in memory for the keypoint sets `models` (one per SessionConfig::keypoint_sets, in that
/// order; all with the same skeleton). Deterministic for config.seed: every random part draws from its own named
/// stream. Throws mmc::Error for inconsistent settings (e.g. a duration longer than the walkway allows).
inline SyntheticSession generateSession(const SessionConfig& config, const std::vector<KeypointSetModel>& models,
                                        const ProgressCallback& progress = {}) {
  const std::string where = "generateSession";
  check(!models.empty(), where, "expected at least one keypoint set");
  auto report = [&](const std::string& stage, double fraction) {
    if (progress) progress(stage, fraction);
  };
  SyntheticSession session;
  session.config = config;
  const std::uint64_t seed = config.seed;
  session.rig = makeRig(config.room, config.rig, seed);
  session.walkway = walkwayPath(config.room);
  const double fps = config.rig.fps;
  check(fps > 0.0, where, "expected a positive fps, got ", fps);

  // The subject: scales do not depend on the marker set (their stream is separate), so the first set's model
  // gives the scales for all.
  report("subject", 0.0);
  const kinematics::Model<double>& skeleton = models.front().model;
  const SyntheticSubject subject = generateSubject(skeleton, config.subject, streamSeed(seed, "subject"));
  const GaitParameters parameters = resolveGaitParameters(config.gait, subject.stature);
  double duration = config.duration;
  const double max_duration = session.walkway.length() / parameters.speed;
  if (duration <= 0.0) duration = std::floor(max_duration * fps) / fps;
  check(duration <= max_duration + 1e-9, where, "a ", duration, " s walk at ", parameters.speed,
        " m/s needs ", duration * parameters.speed, " m, the walkway has ", session.walkway.length(),
        " m (set a shorter duration or a lower speed)");
  session.duration = duration;
  report("subject", 1.0);

  report("gait", 0.0);
  GaitConfig gait = config.gait;
  Random phases(streamSeed(seed, "start_phase"));
  const double drawn_phase = phases.uniform();
  gait.start_phase = config.start_phase >= 0.0 ? config.start_phase : drawn_phase;
  session.walk = generateWalk(skeleton, subject.body.group_scales.data(), subject.stature, gait, session.walkway,
                              duration, fps);
  report("gait", 0.5);

  SyntheticSubject second;
  if (config.second_person.enabled) {
    const SecondPersonConfig& sp = config.second_person;
    second = generateSubject(skeleton, sp.subject, streamSeed(seed, "second_person"));
    session.second_path.start = Eigen::Vector2d(sp.start.x() * config.room.width, sp.start.y() * config.room.depth);
    session.second_path.end = Eigen::Vector2d(sp.end.x() * config.room.width, sp.end.y() * config.room.depth);
    GaitConfig second_gait = sp.gait;
    second_gait.speed =
        sp.speed > 0.0 ? sp.speed : std::clamp(session.second_path.length() / duration, 0.5, 1.3);
    second_gait.cadence = 0.0;
    second_gait.stride_length = 0.0;
    second_gait.start_phase = phases.uniform();
    // Beyond the end of the line the second person would leave it: shorten the walk there (they stop outside the
    // views' interest only if the line is too short, which the clamp above makes rare).
    const double second_parameters_speed = resolveGaitParameters(second_gait, second.stature).speed;
    const double reach = session.second_path.length() / second_parameters_speed;
    check(reach >= duration - 1e-9, where, "the second person's line (", session.second_path.length(),
          " m) is too short for a ", duration, " s walk at ", second_parameters_speed,
          " m/s; set second_person.speed lower or disable the second person");
    session.second_walk = generateWalk(skeleton, second.body.group_scales.data(), second.stature, second_gait,
                                       session.second_path, duration, fps);
    session.has_second_person = true;
  }
  report("gait", 1.0);

  for (std::size_t s = 0; s < models.size(); ++s) {
    const KeypointSetModel& m = models[s];
    check(m.model.numCoordinates() == skeleton.numCoordinates() && m.model.numScaleGroups() == skeleton.numScaleGroups(),
          where, "keypoint set '", m.name, "': its model must have the first set's skeleton");
    KeypointSetSession set;
    set.name = m.name;
    set.subject = generateSubject(m.model, config.subject, streamSeed(seed, "subject"));
    ScenePerson person{&m.model, &set.subject.body, &session.walk.motion};
    ScenePerson other;
    if (session.has_second_person) {
      set.second_subject = generateSubject(m.model, config.second_person.subject, streamSeed(seed, "second_person"));
      other = ScenePerson{&m.model, &set.second_subject.body, &session.second_walk.motion};
    }
    const std::string stage = "observations " + m.name;
    report(stage, 0.0);
    set.observations = observe(session.rig, m.keypoints, person, session.has_second_person ? &other : nullptr,
                               config.observations, streamSeed(seed, "observe/" + m.name),
                               [&](double fraction) { report(stage, fraction); });
    // True markers in the model's marker order.
    std::vector<std::string> marker_names;
    for (int k = 0; k < m.model.numMarkers(); ++k) marker_names.push_back(m.model.marker(k).name);
    set.markers = MarkerTrajectories(session.walk.motion.frames, marker_names, fps);
    kinematics::Data<double> data(m.model);
    for (int f = 0; f < session.walk.motion.frames; ++f) {
      kinematics::computeMarkers(m.model, data, session.walk.motion.row(f).data(), set.subject.body.group_scales.data(),
                                 set.subject.body.marker_offsets.data());
      for (int k = 0; k < m.model.numMarkers(); ++k) {
        set.markers.point(f, k) = data.marker_positions.col(k);
        set.markers.pointConfidence(f, k) = 1.0;
      }
    }
    session.sets.push_back(std::move(set));
  }
  return session;
}

}  // namespace mmc::synth
