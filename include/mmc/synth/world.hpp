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
#include <locale>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace mmc::synth {

/// The second person: another subject walking a straight line across the room (by default along y = 0.325 room
/// depths, from x = +0.42 to -0.42 room widths: they pass the walkway's far end early, long before the subject
/// gets there), at the speed that covers the line in the session (clamped to 0.5-1.3 m/s) unless `speed` is set.
/// `subject` and `gait` take the ranges of SessionConfig's (see validate()), checked even when disabled.
struct SecondPersonConfig {
  bool enabled = true;
  SubjectConfig subject;
  GaitConfig gait;                 ///< gait.speed is ignored when `speed` is 0 (the speed then covers the line)
  double speed = 0.0;              ///< m/s; 0 = line length / session duration, clamped to 0.5-1.3; else 0.4-1.4
  /// In room widths (x) and depths (y) from the centre, each in [-0.5, 0.5] (inside the room); start != end.
  Eigen::Vector2d start = Eigen::Vector2d(0.42, 0.325);
  Eigen::Vector2d end = Eigen::Vector2d(-0.42, 0.325);
};

/// Every knob of a synthetic session, with its defaults. validate() gives every knob's range (here and in the
/// member structs' comments); generateSession() and the TOML reader (config_toml.hpp) call it.
struct SessionConfig {
  /// 0 to 2^63 - 1 (session.toml records it as a TOML integer, a signed 64-bit number).
  std::uint64_t seed = 1;
  /// s; 0 = the time the subject needs to walk the whole walkway (10.1 m) at its speed; otherwise at least one
  /// frame (1 / fps) and at most what the walkway allows at the gait's speed (checked by generateSession()).
  double duration = 0.0;
  /// Keypoint sets to observe, by name: movi87, halpe26, body25b, coco17 (each needs its model marker set). At
  /// least one; names of letters, digits and '_' (they name folders), each once.
  std::vector<std::string> keypoint_sets = {"movi87"};
  /// Gait phase at t = 0 in cycles after a right heel strike, in [0, 1); negative: drawn from the seed.
  double start_phase = -1.0;
  RoomConfig room;                 ///< width and depth 3-20 m, walkway_margin 0-1 m
  RigConfig rig;
  SubjectConfig subject;           ///< ranges: see validate()
  GaitConfig gait;                 ///< ranges: see validate()
  ObservationConfig observations;
  SecondPersonConfig second_person;
};

namespace detail {

/// A number as an error message shows it: a knob's value with up to 12 significant digits (0.1, not
/// 0.10000000000000001), a value computed from knobs with fewer.
inline std::string knobText(double value, int digits = 12) {
  std::ostringstream out;
  out.imbue(std::locale::classic());
  out.precision(digits);
  out << value;
  return out.str();
}

/// The range checks behind validate(). Every failure throws mmc::Error(where, "[section] key: expected ..., got
/// ..."); `locate(section, key)`, when given, adds where a file has the key (" (line 12)").
class KnobChecker {
 public:
  using Locate = std::function<std::string(const std::string& section, const std::string& key)>;
  KnobChecker(std::string where, Locate locate) : where_(std::move(where)), locate_(std::move(locate)) {}

  /// Throws for `key` (the first of a comma-separated list locates the message).
  [[noreturn]] void fail(const std::string& section, const std::string& key, const std::string& expected,
                         const std::string& got) const {
    const std::string first = key.substr(0, key.find(','));
    const std::string at = locate_ ? locate_(section, first) : std::string();
    throw Error(where_, str("[", section, "] ", key, at, ": expected ", expected, ", got ", got));
  }
  /// lo <= value <= hi (NaN fails every check).
  void range(const std::string& section, const std::string& key, double value, double lo, double hi,
             const std::string& unit = "", const std::string& what = "", const std::string& note = "") const {
    if (!(value >= lo && value <= hi))
      fail(section, key, expected(lo, hi, unit, what) + (note.empty() ? "" : " (" + note + ")"),
           knobText(value) + suffix(unit));
  }
  /// 0 (meaning `zero`) or lo <= value <= hi.
  void zeroOrRange(const std::string& section, const std::string& key, double value, double lo, double hi,
                   const std::string& unit, const std::string& zero) const {
    if (!(value == 0.0 || (value >= lo && value <= hi)))
      fail(section, key, str("0 (", zero, ") or ", expected(lo, hi, unit, "")), knobText(value) + suffix(unit));
  }
  void probability(const std::string& section, const std::string& key, double value) const {
    range(section, key, value, 0.0, 1.0, "", "a probability");
  }
  void fraction(const std::string& section, const std::string& key, double value) const {
    range(section, key, value, 0.0, 1.0, "", "a fraction");
  }

 private:
  static std::string suffix(const std::string& unit) { return unit.empty() ? "" : " " + unit; }
  static std::string expected(double lo, double hi, const std::string& unit, const std::string& what) {
    return str(what.empty() ? "" : what + " in ", "[", knobText(lo), ", ", knobText(hi), "]", suffix(unit));
  }
  std::string where_;
  Locate locate_;
};

inline void validateSubject(const KnobChecker& c, const std::string& s, const SubjectConfig& subject) {
  if (subject.sex != "male" && subject.sex != "female" && subject.sex != "random")
    c.fail(s, "sex", "\"male\", \"female\" or \"random\"", "\"" + subject.sex + "\"");
  c.probability(s, "female_fraction", subject.female_fraction);
  // The default draw range: ANSUR II men -3.7 to +2.8 sd, women -2 to +5 sd (the regressions' population).
  c.zeroOrRange(s, "stature", subject.stature, 1.50, 1.95, "m", "drawn within stature_min, stature_max");
  c.range(s, "stature_min", subject.stature_min, 1.50, 1.95, "m");
  c.range(s, "stature_max", subject.stature_max, 1.50, 1.95, "m");
  if (!(subject.stature_min <= subject.stature_max))
    c.fail(s, "stature_min, stature_max", "stature_min <= stature_max",
           str(knobText(subject.stature_min), " > ", knobText(subject.stature_max), " m"));
  // Around what the regression draws (BMI 17-38 over 1.50-1.95 m: 38-145 kg).
  c.zeroOrRange(s, "mass", subject.mass, 35.0, 150.0, "kg", "from the weight-on-stature regression");
  c.range(s, "proportion_variation", subject.proportion_variation, 0.0, 2.0, "", "a factor");
  c.range(s, "max_scale_deviation", subject.max_scale_deviation, 0.0, 0.5, "", "a fraction");
  c.range(s, "asymmetry_sd", subject.asymmetry_sd, 0.0, 0.03, "", "a fraction");
  c.range(s, "asymmetry_max", subject.asymmetry_max, 0.0, 0.03, "", "a fraction");
  c.range(s, "marker_offset_max", subject.marker_offset_max, 0.0, 0.05, "m");
  c.range(s, "surface_marker_radius", subject.surface_marker_radius, 0.0, 0.1, "m");
}

inline void validateGait(const KnobChecker& c, const std::string& s, const GaitConfig& gait) {
  // The gait model is built for 0.4-1.4 m/s (its stance fraction runs from 68 % to 61 % over it): at 2-3 m/s a
  // short subject's hips leave their limits, below 0.4 m/s the swing foot hovers (forced heel strikes).
  c.range(s, "speed", gait.speed, 0.4, 1.4, "m/s", "a speed", "the gait model's range");
  c.zeroOrRange(s, "cadence", gait.cadence, 60.0, 140.0, "steps/min", "from speed and stature");
  c.zeroOrRange(s, "stride_length", gait.stride_length, 0.5, 1.6, "m", "from speed and stature");
  c.range(s, "step_width", gait.step_width, 0.0, 0.25, "m");
  // The stance fractions the speeds give (68 % to 61 %); further from the speed's own the solved steps drift.
  c.zeroOrRange(s, "stance_fraction", gait.stance_fraction, 0.60, 0.70, "", "from the speed");
  c.range(s, "severity", gait.severity, 0.0, 1.0);
  // Beyond 0.3 the steps of short subjects no longer reach the asked stride.
  c.range(s, "step_asymmetry", gait.step_asymmetry, 0.0, 0.3, "", "a fraction");
  c.range(s, "min_toe_clearance", gait.min_toe_clearance, 0.0, 0.05, "m");
  c.fraction(s, "double_support_blend", gait.double_support_blend);
  c.fraction(s, "head_stabilisation", gait.head_stabilisation);
  // A given cadence or stride length sets the third of speed, cadence and stride length: it must be in range too.
  if (gait.cadence > 0.0 || gait.stride_length > 0.0) {
    GaitConfig from_speed = gait;
    from_speed.cadence = from_speed.stride_length = 0.0;
    const double speed = resolveGaitParameters(from_speed, kModelStature).speed;  // after the impairment's changes
    if (gait.cadence > 0.0 && gait.stride_length > 0.0) {
      const double v = gait.stride_length * gait.cadence / 120.0;
      if (!(v >= 0.4 && v <= 1.4))
        c.fail(s, "cadence, stride_length", "a speed (stride_length x cadence / 120) in [0.4, 1.4] m/s",
               str(knobText(gait.cadence), " steps/min x ", knobText(gait.stride_length), " m = ", knobText(v, 4),
                   " m/s"));
    } else if (gait.cadence > 0.0) {
      const double stride = 120.0 * speed / gait.cadence;
      if (!(stride >= 0.5 && stride <= 1.6))
        c.fail(s, "cadence", "a stride length (120 x speed / cadence) in [0.5, 1.6] m",
               str(knobText(speed), " m/s at ", knobText(gait.cadence), " steps/min = ", knobText(stride, 4), " m"));
    } else {
      const double cadence = 120.0 * speed / gait.stride_length;
      if (!(cadence >= 60.0 && cadence <= 140.0))
        c.fail(s, "stride_length", "a cadence (120 x speed / stride_length) in [60, 140] steps/min",
               str(knobText(speed), " m/s with ", knobText(gait.stride_length), " m strides = ", knobText(cadence, 4),
                   " steps/min"));
    }
  }
}

/// validate() with a locator for the messages (config_toml.hpp adds the file's line numbers).
inline void validateSessionConfig(const SessionConfig& config, const KnobChecker& c) {
  // [session]
  constexpr std::uint64_t kMaxSeed = 9223372036854775807ull;  // 2^63 - 1, TOML's largest integer
  if (config.seed > kMaxSeed)
    c.fail("session", "seed", "0 to 9223372036854775807 (2^63 - 1, TOML's integer range)", std::to_string(config.seed));
  if (!(config.duration >= 0.0 && std::isfinite(config.duration)))
    c.fail("session", "duration", "0 (the whole walkway) or a positive number of seconds",
           knobText(config.duration) + " s");
  if (config.keypoint_sets.empty()) c.fail("session", "keypoint_sets", "at least one keypoint set", "[]");
  for (std::size_t i = 0; i < config.keypoint_sets.size(); ++i) {
    const std::string& name = config.keypoint_sets[i];
    const bool plain = !name.empty() && std::all_of(name.begin(), name.end(), [](char ch) {
      return (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') || ch == '_';
    });
    if (!plain)
      c.fail("session", "keypoint_sets", "names of letters, digits and '_' (e.g. movi87)", "\"" + name + "\"");
    const auto earlier = config.keypoint_sets.begin() + static_cast<std::ptrdiff_t>(i);
    if (std::find(config.keypoint_sets.begin(), earlier, name) != earlier)
      c.fail("session", "keypoint_sets", "each keypoint set once", "\"" + name + "\" twice");
  }
  if (!(config.start_phase < 0.0 || config.start_phase < 1.0))  // NaN fails both
    c.fail("session", "start_phase", "a phase in [0, 1) cycles, or negative (drawn from the seed)",
           knobText(config.start_phase));

  // [room]
  c.range("room", "width", config.room.width, 3.0, 20.0, "m");
  c.range("room", "depth", config.room.depth, 3.0, 20.0, "m");
  c.range("room", "walkway_margin", config.room.walkway_margin, 0.0, 1.0, "m");

  // [rig]
  const RigConfig& rig = config.rig;
  const double fps = rig.fps;
  if (!(rig.cameras >= 1 && rig.cameras <= 10))
    c.fail("rig", "cameras", "1 to 10 (10: the full rig, 8: without the two wide cameras, fewer: the first ones)",
           std::to_string(rig.cameras));
  if (!(rig.image_width >= 64 && rig.image_width <= 16384))
    c.fail("rig", "image_width", "64 to 16384 px", std::to_string(rig.image_width));
  if (!(rig.image_height >= 64 && rig.image_height <= 16384))
    c.fail("rig", "image_height", "64 to 16384 px", std::to_string(rig.image_height));
  c.range("rig", "pixel_size", rig.pixel_size, 0.5e-6, 20e-6, "m");
  c.range("rig", "fps", rig.fps, 1.0, 1000.0);
  c.range("rig", "k1_at_4mm4", rig.k1_at_4mm4, -0.5, 0.5);
  c.range("rig", "principal_point_sd", rig.principal_point_sd, 0.0, 100.0, "px");
  c.range("rig", "mount_jitter", rig.mount_jitter, 0.0, 0.3, "m");
  if (config.duration > 0.0 && config.duration * fps < 1.0)
    c.fail("session", "duration", str("0 (the whole walkway) or at least one frame (", knobText(1.0 / fps, 4), " s at ",
                                      knobText(fps), " fps)"),
           knobText(config.duration) + " s");

  validateSubject(c, "subject", config.subject);
  validateGait(c, "gait", config.gait);

  // [observations]
  const ObservationConfig& o = config.observations;
  const std::string obs = "observations";
  c.range(obs, "noise_scale", o.noise_scale, 0.0, 100.0, "px");
  // nu > 2: a Student-t with a finite variance (scale^2 nu / (nu - 2)); nu <= 2 gives errors of unbounded
  // variance, nu <= 0 is no distribution at all (NaN keypoints). Large nu approaches a Gaussian.
  if (!(o.noise_dof > 2.0 && std::isfinite(o.noise_dof)))
    c.fail(obs, "noise_dof", "> 2 (a Student-t with finite variance; large values approach a Gaussian)",
           knobText(o.noise_dof));
  c.range(obs, "correlated_noise_px", o.correlated_noise_px, 0.0, 100.0, "px");
  c.range(obs, "noise_correlation_time", o.noise_correlation_time, 0.0, 10.0, "s");
  c.range(obs, "keypoint_bias_min", o.keypoint_bias_min, 0.0, 0.1, "m");
  c.range(obs, "keypoint_bias_max", o.keypoint_bias_max, o.keypoint_bias_min, 0.1, "m", "", "keypoint_bias_min to 0.1");
  c.zeroOrRange(obs, "confidence_error_scale", o.confidence_error_scale, 0.5, 1000.0, "px",
                "confidence independent of the error");
  c.range(obs, "occluded_noise_factor", o.occluded_noise_factor, 1.0, 20.0, "", "a factor");
  // The means within the ranges their draws are clamped to.
  c.range(obs, "visible_confidence", o.visible_confidence, 0.5, 1.0);
  c.range(obs, "visible_confidence_sd", o.visible_confidence_sd, 0.0, 0.5);
  c.range(obs, "occluded_confidence", o.occluded_confidence, 0.05, 0.7);
  c.range(obs, "occluded_confidence_sd", o.occluded_confidence_sd, 0.0, 0.5);
  const double half_image = 0.5 * std::min(rig.image_width, rig.image_height);
  if (!(o.image_margin >= 0.0 && o.image_margin < half_image))
    c.fail(obs, "image_margin", str("0 to less than half the smaller image side (", knobText(half_image), " px)"),
           knobText(o.image_margin) + " px");
  c.probability(obs, "outlier_probability", o.outlier_probability);
  c.probability(obs, "left_right_swap_probability", o.left_right_swap_probability);
  c.probability(obs, "dropout_probability", o.dropout_probability);
  if (!(o.min_visible_fraction > 0.0 && o.min_visible_fraction <= 1.0))
    c.fail(obs, "min_visible_fraction", "a fraction in (0, 1] (0 would report people with no keypoint in the image)",
           knobText(o.min_visible_fraction));
  c.probability(obs, "second_person_detection_probability", o.second_person_detection_probability);
  c.probability(obs, "identity_swap_start_probability", o.identity_swap_start_probability);
  c.range(obs, "identity_swap_mean_frames", o.identity_swap_mean_frames, 1.0, 1000.0, "frames");
  c.range(obs, "capsule_radius_scale", o.capsule_radius_scale, 0.0, 3.0, "", "a factor");

  // [second_person]
  const SecondPersonConfig& sp = config.second_person;
  c.zeroOrRange("second_person", "speed", sp.speed, 0.4, 1.4, "m/s", "covers the line in the session");
  auto pointText = [](const Eigen::Vector2d& p) { return str("[", knobText(p.x()), ", ", knobText(p.y()), "]"); };
  auto inRoom = [](const Eigen::Vector2d& p) { return p.x() >= -0.5 && p.x() <= 0.5 && p.y() >= -0.5 && p.y() <= 0.5; };
  if (!inRoom(sp.start))
    c.fail("second_person", "start", "room widths and depths in [-0.5, 0.5] (inside the room)", pointText(sp.start));
  if (!inRoom(sp.end))
    c.fail("second_person", "end", "room widths and depths in [-0.5, 0.5] (inside the room)", pointText(sp.end));
  if (sp.start == sp.end) c.fail("second_person", "start, end", "two different points", pointText(sp.start) + " twice");
  validateSubject(c, "second_person.subject", sp.subject);
  validateGait(c, "second_person.gait", sp.gait);
}

}  // namespace detail

/// Checks every knob of `config` against its range and throws mmc::Error naming `where` (a file, a function), the
/// section and key as the TOML file has them, the allowed range and the value, e.g. "session.toml: [observations]
/// noise_dof: expected > 2 (...), got 0". The ranges (units m, s, px unless said):
/// - [session] seed 0 to 2^63 - 1; duration 0 (the whole walkway) or >= 1 / fps; keypoint_sets one or more
///   distinct names of letters, digits and '_'; start_phase in [0, 1) or negative (drawn).
/// - [room] width, depth 3-20; walkway_margin 0-1.
/// - [rig] cameras 1-10; image_width, image_height 64-16384 px; pixel_size 0.5-20 um; fps 1-1000;
///   k1_at_4mm4 -0.5 to 0.5; principal_point_sd 0-100 px; mount_jitter 0-0.3.
/// - [subject] sex male, female or random; female_fraction 0-1; stature 0 (drawn) or 1.50-1.95, stature_min and
///   stature_max 1.50-1.95 with min <= max (the ANSUR II adults' range); mass 0 (regression) or 35-150 kg;
///   proportion_variation 0-2; max_scale_deviation 0-0.5; asymmetry_sd, asymmetry_max 0-0.03;
///   marker_offset_max 0-0.05; surface_marker_radius 0-0.1.
/// - [gait] speed 0.4-1.4 m/s (the gait model's range; below 0.6 m/s some heel strikes are forced, see
///   Walk::forced_heel_strikes); cadence 0 or 60-140 steps/min; stride_length 0 or 0.5-1.6, and when either is
///   given the third of speed, cadence and stride length within the same ranges; step_width 0-0.25;
///   stance_fraction 0 or 0.60-0.70; severity 0-1; step_asymmetry 0-0.3; min_toe_clearance 0-0.05;
///   double_support_blend, head_stabilisation 0-1.
/// - [observations] preset (optional, applied before the other keys) correlated or independent; noise_scale
///   0-100 px; noise_dof > 2 (finite variance); correlated_noise_px 0-100; noise_correlation_time 0-10 s;
///   keypoint_bias_min 0-0.1 m, keypoint_bias_max from it to 0.1 m; confidence_error_scale 0 or 0.5-1000 px;
///   occluded_noise_factor 1-20;
///   visible_confidence 0.5-1, occluded_confidence 0.05-0.7 (the ranges their draws are clamped to), their sd 0-0.5;
///   image_margin 0 to half the smaller image side; probabilities 0-1; min_visible_fraction (0, 1];
///   identity_swap_mean_frames 1-1000; capsule_radius_scale 0-3.
/// - [second_person] speed 0 (covers the line) or 0.4-1.4 m/s; start, end in [-0.5, 0.5] room widths and depths,
///   different; [second_person.subject] and [second_person.gait] as [subject] and [gait].
/// Every range rejects NaN. What depends on the generated session (a duration longer than the walkway allows at the
/// subject's speed, a second person's line too short) is checked by generateSession().
inline void validate(const SessionConfig& config, const std::string& where) {
  detail::validateSessionConfig(config, detail::KnobChecker(where, {}));
}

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
  validate(config, where);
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
  // A walk the gait solve cannot make is refused naming the session's seed (generateWalk names the gait knobs).
  auto walkOrError = [&](const std::string& who, auto&& generate) {
    try {
      return generate();
    } catch (const Error& e) {
      throw Error(where, str("[session] seed = ", seed, ", ", who, ": ", e.what()));
    }
  };
  session.walk = walkOrError("subject", [&] {
    return generateWalk(skeleton, subject.body.group_scales.data(), subject.stature, gait, session.walkway, duration,
                        fps);
  });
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
    session.second_walk = walkOrError("second person", [&] {
      return generateWalk(skeleton, second.body.group_scales.data(), second.stature, second_gait, session.second_path,
                          duration, fps);
    });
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
