// A synthetic session on disk: the files a capture session and its 2D pose estimation would leave (calibration,
// OpenPose JSON per frame and camera, the native .npz), plus the ground truth (joint angles .mot, markers .trc,
// the subject's scales and marker offsets, a GaitRite-like walkway file). Layout of a session folder DIR:
//
//   DIR/session.toml                     the configuration (every knob; regenerates the session) and a [result] table
//   DIR/calibration.toml                 the rig (anipose / Pose2Sim TOML, brown_conrady_k1: [k1, 0, 0, 0, 0])
//   DIR/truth/motion.mot                 the subject's model coordinates (OpenSim .mot, degrees / metres)
//   DIR/truth/walkway.csv                footfalls: side, heel strike and toe off (s), heel and toe on the floor (m)
//   DIR/truth/second_person.mot          the second person's coordinates (when there is one)
//   DIR/<set>/pose/<camera>_json/*.json  OpenPose JSON: everyone the detector saw, per frame and camera
//   DIR/<set>/keypoints.npz              the subject's track (what subject selection would give: identity swaps
//                                        included), frames x cameras x keypoints x (u, v, confidence)
//   DIR/<set>/truth/markers.trc          the subject's true markers (mm, world axes Z up as the calibration and
//                                        `mmc triangulate`; read with TrcAxes::kWorld)
//   DIR/<set>/truth/aim_points.trc       the points the detector aims at: each true keypoint moved by its bias on
//                                        its body (keypoint names; mm, world axes as markers.trc)
//   DIR/<set>/truth/subject.toml         sex, stature, mass, scale factors per group, true marker offsets
//   DIR/<set>/truth/visibility.npz       occluded (frames x cameras x keypoints) and identity_swapped
//                                        (frames x cameras), 1 or 0
// where <set> is a keypoint set name (movi87, halpe26, body25b, coco17). Times are seconds from the first frame,
// positions in the calibration's world frame (Z up). Every file is written atomically (temporary file + rename).
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/core/version.hpp>
#include <mmc/io/atomic_file.hpp>
#include <mmc/io/calibration_toml.hpp>
#include <mmc/io/mot.hpp>
#include <mmc/io/npy.hpp>
#include <mmc/io/openpose_json.hpp>
#include <mmc/io/subject_toml.hpp>
#include <mmc/io/toml.hpp>
#include <mmc/io/trc.hpp>
#include <mmc/io/walkway_csv.hpp>
#include <mmc/synth/config_toml.hpp>
#include <mmc/synth/world.hpp>

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace mmc::synth {

namespace detail {

inline void createFolder(const std::filesystem::path& folder) {
  std::error_code ec;
  std::filesystem::create_directories(folder, ec);
  check(!ec, folder.string(), "cannot create the folder: ", ec.message());
}

}  // namespace detail

// The session's file formats are io's: walkway CSV (io/walkway_csv.hpp), subject TOML (io/subject_toml.hpp); below
// are the conversions from the synthetic world's types.

/// The walkway file's footfalls of a walk (heels and toes on the floor).
inline std::vector<io::WalkwayFootfall> walkwayRecords(const std::vector<Footfall>& footfalls) {
  std::vector<io::WalkwayFootfall> out;
  for (const Footfall& f : footfalls) out.push_back({f});
  return out;
}

/// A walk's footfalls as the metrics take them (io::walkwayFootfalls() of walkwayRecords(): what `mmc eval` reads
/// from the walkway file, without the file's 6-decimal rounding).
inline std::vector<Footfall> walkwayFootfalls(const std::vector<Footfall>& footfalls) {
  return io::walkwayFootfalls(walkwayRecords(footfalls));
}

using io::readWalkwayCsv;

/// The subject file of a synthetic subject observed with `model` (named `model_name` for the record).
inline io::SubjectFile subjectFile(const SyntheticSubject& s, const kinematics::Model<double>& model,
                                   const std::string& model_name) {
  io::SubjectFile f;
  f.sex = toString(s.sex);
  f.stature = s.stature;
  f.mass = s.mass;
  f.model = model_name;
  f.body = s.body;
  for (int m = 0; m < s.body.numMarkers(); ++m) {
    const int mm = model.findMarker(s.body.marker_names[m]);
    f.marker_bodies.push_back(mm >= 0 ? model.bodyName(model.marker(mm).body) : "");
  }
  f.marker_displacements = s.marker_displacements;
  for (std::size_t i = 0; i < s.measurements.size() && i < anthropometricMeasurements().size(); ++i)
    f.measurements.emplace_back(anthropometricMeasurements()[i], s.measurements[i]);
  return f;
}

/// Reads a subject TOML (io::readSubjectToml()) as a synthetic subject: sex, stature, mass, scales and offsets,
/// displacements (zero when absent) and the measurements in anthropometricMeasurements() order (NaN when absent).
inline SyntheticSubject readSubjectToml(const std::filesystem::path& file) {
  const io::SubjectFile f = io::readSubjectToml(file);
  SyntheticSubject s;
  s.sex = f.sex == "male" ? Sex::Male : Sex::Female;
  s.stature = f.stature;
  s.mass = f.mass;
  s.body = f.body;
  s.marker_displacements = f.marker_displacements.cols() == s.body.numMarkers()
                               ? f.marker_displacements
                               : Eigen::Matrix3Xd::Zero(3, s.body.numMarkers());
  if (!f.measurements.empty()) {
    for (const std::string& name : anthropometricMeasurements()) {
      double value = std::nan("");
      for (const auto& [key, v] : f.measurements)
        if (key == name) value = v;
      s.measurements.push_back(value);
    }
  }
  return s;
}

/// What writeSession() wrote, relative to the session folder, in writing order (OpenPose folders as one entry each).
struct SessionFiles {
  std::vector<std::string> files;
};

/// Writes `session` (generated for `models`, in the same order) into `folder` (created when missing) in the layout
/// at the top of this file. An earlier session in `folder` is overwritten: its session.toml is removed first (a
/// folder without one is incomplete) and so are the OpenPose folders of the keypoint sets written; other files are
/// replaced one by one (folders of keypoint sets not written stay, unlisted in the new session.toml).
/// `progress` gets stages "writing <what>". Throws mmc::Error naming the file at fault.
inline SessionFiles writeSession(const std::filesystem::path& folder, const SyntheticSession& session,
                                 const std::vector<KeypointSetModel>& models, const ProgressCallback& progress = {}) {
  namespace fs = std::filesystem;
  check(models.size() == session.sets.size(), "writeSession", "expected one model per keypoint set (",
        session.sets.size(), "), got ", models.size());
  auto report = [&](const std::string& stage, double fraction) {
    if (progress) progress(stage, fraction);
  };
  SessionFiles written;
  detail::createFolder(folder);
  // Rewriting a session: its session.toml goes first, so that a rewrite that fails half-way leaves no session.toml
  // over the mixed files, and the OpenPose folders of the sets written are emptied, so that no frame of a longer
  // earlier session stays behind.
  const auto remove = [](const fs::path& path) {
    std::error_code ec;
    fs::remove_all(path, ec);
    check(!ec, path.string(), "cannot remove the earlier session's file: ", ec.message());
  };
  remove(folder / "session.toml");
  for (const KeypointSetSession& set : session.sets) remove(folder / set.name / "pose");
  detail::createFolder(folder / "truth");
  const kinematics::Model<double>& skeleton = models.front().model;
  std::vector<bool> rotational;
  for (int c = 0; c < skeleton.numCoordinates(); ++c) rotational.push_back(skeleton.coordinate(c).rotational);

  report("writing truth", 0.0);
  io::writeCalibrationToml(folder / "calibration.toml", session.rig);
  written.files.push_back("calibration.toml");
  io::writeMot(folder / "truth" / "motion.mot", session.walk.motion, rotational, "synthetic subject");
  written.files.push_back("truth/motion.mot");
  const Eigen::Vector2d direction = (session.walkway.end - session.walkway.start).normalized();
  io::writeWalkwayCsv(folder / "truth" / "walkway.csv", walkwayRecords(session.walk.footfalls), direction);
  written.files.push_back("truth/walkway.csv");
  if (session.has_second_person) {
    io::writeMot(folder / "truth" / "second_person.mot", session.second_walk.motion, rotational, "second person");
    written.files.push_back("truth/second_person.mot");
  }
  report("writing truth", 1.0);

  for (std::size_t s = 0; s < session.sets.size(); ++s) {
    const KeypointSetSession& set = session.sets[s];
    const KeypointSetModel& m = models[s];
    const fs::path set_folder = folder / set.name;
    detail::createFolder(set_folder / "truth");
    const std::string stage = "writing " + set.name;
    report(stage, 0.0);
    io::TrcWriteOptions trc;
    trc.units = io::TrcUnits::kMillimetres;
    trc.axes = io::TrcAxes::kWorld;
    io::writeTrc(set_folder / "truth" / "markers.trc", set.markers, trc);
    written.files.push_back(set.name + "/truth/markers.trc");
    io::writeTrc(set_folder / "truth" / "aim_points.trc", set.observations.aim, trc);
    written.files.push_back(set.name + "/truth/aim_points.trc");
    io::writeSubjectToml(set_folder / "truth" / "subject.toml", subjectFile(set.subject, m.model, m.model_file));
    written.files.push_back(set.name + "/truth/subject.toml");
    const Observations& o = set.observations;
    const std::size_t frames = static_cast<std::size_t>(o.subject.frames), cameras = session.rig.size(),
                      keypoints = static_cast<std::size_t>(o.subject.numKeypoints());
    io::writeNpz(set_folder / "truth" / "visibility.npz",
                 {{"occluded", io::NpyArray::doubles({frames, cameras, keypoints},
                                                     std::vector<double>(o.occluded.begin(), o.occluded.end()))},
                  {"identity_swapped", io::NpyArray::doubles({frames, cameras}, std::vector<double>(o.identity_swapped.begin(),
                                                                                                    o.identity_swapped.end()))},
                  {"camera_names", io::NpyArray::unicode(o.subject.camera_names)},
                  {"keypoint_names", io::NpyArray::unicode(o.subject.keypoint_names)}});
    written.files.push_back(set.name + "/truth/visibility.npz");
    io::writeDetectionsNpz(set_folder / "keypoints.npz", o.subject);
    written.files.push_back(set.name + "/keypoints.npz");
    report(stage, 0.2);
    io::writeOpenPoseSession(set_folder / "pose", o.people);
    written.files.push_back(set.name + "/pose");
    report(stage, 1.0);
  }

  // session.toml last: its presence says the session is complete.
  using io::tomlNumber;
  using io::tomlString;
  auto list = [](const std::vector<std::string>& items) {
    std::string out = "[";
    for (std::size_t i = 0; i < items.size(); ++i) out += (i ? ", " : "") + tomlString(items[i]);
    return out + "]";
  };
  auto point = [](const Eigen::Vector2d& p) { return "[" + tomlNumber(p.x()) + ", " + tomlNumber(p.y()) + "]"; };
  const Walk& w = session.walk;
  const SyntheticSubject& subject = session.sets.front().subject;
  std::string result = "\n[result]\n";
  result += "generator = " + tomlString(std::string("mmc ") + kVersion + " synth") + "\n";
  result += "duration = " + tomlNumber(session.duration) + "\nframes = " + std::to_string(w.motion.frames) +
            "\nfps = " + tomlNumber(w.motion.fps) + "\ncameras = " + list(session.rig.names()) + "\n";
  result += "walkway_start = " + point(session.walkway.start) + "\nwalkway_end = " + point(session.walkway.end) + "\n";
  result += "subject_sex = " + tomlString(toString(subject.sex)) + "\nsubject_stature = " + tomlNumber(subject.stature) +
            "\nsubject_mass = " + tomlNumber(subject.mass) + "\n";
  result += "speed = " + tomlNumber(w.requested.speed) + "\ncadence = " + tomlNumber(w.requested.cadence) +
            "\nstride_length = " + tomlNumber(w.requested.stride_length) + "\nstep_width = " +
            tomlNumber(w.requested.step_width) + "\nstance_fraction = " + tomlNumber(w.requested.stance_fraction) + "\n";
  result += "achieved_stride_length = " + tomlNumber(w.achieved.stride_length) + "\nachieved_step_width = " +
            tomlNumber(w.achieved.step_width) + "\nstep_length_right = " + tomlNumber(w.step_length_right) +
            "\nstep_length_left = " + tomlNumber(w.step_length_left) + "\nmin_toe_clearance = [" +
            tomlNumber(w.min_toe_clearance[0]) + ", " + tomlNumber(w.min_toe_clearance[1]) + "]\n";
  // The stance fraction the footfalls have (toe off - heel strike over the time to the same foot's next heel strike),
  // which the kinematic solve makes differ from the requested one.
  double stance_sum = 0.0;
  int stance_count = 0;
  for (std::size_t i = 0; i < w.footfalls.size(); ++i)
    for (std::size_t k = i + 1; k < w.footfalls.size(); ++k)
      if (w.footfalls[k].side == w.footfalls[i].side) {
        const double cycle = w.footfalls[k].heel_strike_time - w.footfalls[i].heel_strike_time;
        if (cycle > 0.0) {
          stance_sum += (w.footfalls[i].toe_off_time - w.footfalls[i].heel_strike_time) / cycle;
          ++stance_count;
        }
        break;
      }
  if (stance_count > 0) result += "achieved_stance_fraction = " + tomlNumber(stance_sum / stance_count) + "\n";
  result += "forced_heel_strikes = " + std::to_string(w.forced_heel_strikes) + "\n";
  result += "footfalls = " + std::to_string(w.footfalls.size()) + "\nsecond_person = " +
            std::string(session.has_second_person ? "true" : "false") + "\n";
  if (session.has_second_person)
    result += "second_person_path = [" + point(session.second_path.start) + ", " + point(session.second_path.end) + "]\n";
  std::vector<std::string> model_files;
  for (const KeypointSetModel& m : models) model_files.push_back(m.marker_set_file);
  result += "model = " + tomlString(models.front().model_file) + "\nmarker_sets = " + list(model_files) + "\n";
  written.files.push_back("session.toml");
  result += "files = " + list(written.files) + "\n";
  io::writeFileAtomically(folder / "session.toml", sessionConfigToml(session.config) + result);
  return written;
}

}  // namespace mmc::synth
