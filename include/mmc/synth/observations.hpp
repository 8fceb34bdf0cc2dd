// Synthetic 2D detections: the true markers of people projected into every camera with the camera's own model,
// with the errors of a real pose estimator: a systematic per-keypoint bias on the body, pixel error that is
// correlated over time and heavy-tailed, confidences that fall as the error grows and drop where the body occludes
// itself or another person (capsules around the segments), nothing outside the image, a second person who is
// sometimes taken for the subject, and rare gross errors. Deterministic for a seed.
#pragma once

#include <mmc/camera/camera.hpp>
#include <mmc/core/error.hpp>
#include <mmc/core/keypoint_set.hpp>
#include <mmc/core/subject.hpp>
#include <mmc/core/types.hpp>
#include <mmc/kinematics.hpp>
#include <mmc/synth/random.hpp>
#include <mmc/synth/rig.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace mmc::synth {

/// Every knob of the observation model (the 2D detector). A detection of keypoint k in a view is the projection of
/// the point the detector aims at (the true marker moved by k's bias on its body), plus pixel error, in pixels:
///   uv = project(aim_k) + f_occ (e_k(t) + w),
/// where e_k(t) is a first-order autoregressive (AR(1)) Gaussian per camera, person and keypoint with stationary sd
/// `correlated_noise_px` per axis and correlation time `noise_correlation_time` (rho = exp(-1 / (fps tau)) per
/// frame), w a bivariate Student-t (scale `noise_scale`, `noise_dof` degrees of freedom) drawn afresh each frame,
/// and f_occ = `occluded_noise_factor` for occluded keypoints (1 otherwise). The confidence is a draw around the
/// visible / occluded mean, times 1 / (1 + (|f_occ (e + w)| / confidence_error_scale)^2): it falls as the random
/// error grows (the bias is the detector's belief, not a doubt, so it does not lower the confidence).
///
/// Defaults (the "correlated" preset) and why:
/// - bias 1-3 cm (uniform magnitude, uniform direction, in the keypoint's body frame, per subject and keypoint, the
///   same in every camera): dense surface keypoints of a learned detector sit a consistent 1-3 cm off where a
///   marker would be placed (the offsets the published pipeline's marker fitting absorbs; its reported marker
///   error is 18.7 mm);
/// - correlated error 2 px per axis with tau = 0.2 s (6 frames at 30 fps): consecutive frames are nearly the same
///   image, so a detector errs the same way until the limb's appearance changes, which at walking speed is a
///   fraction of a step (0.5-0.6 s); 0.1-0.3 s is the range asked of the instrument;
/// - white Student-t 1 px, nu = 4: the per-frame jitter and the heavy tail (a few per cent several px off);
///   with the correlated part the total sd per axis is sqrt(2^2 + 1^2 x 4 / 2) = 2.45 px (the "independent" preset:
///   2.83 px, all white);
/// - confidence_error_scale 8 px: a typical error (2-3 px) keeps ~90 % of the drawn confidence, an 8 px error
///   halves it, 16 px leaves a fifth (gross outliers and left/right swaps keep their confidences: a detector's
///   confident mistakes).
/// The "independent" preset (independentDetector()) is the detector of the first synthetic sessions: white
/// Student-t 2 px, no bias, no correlation, confidence independent of the error.
/// The allowed range follows each knob (validate() in world.hpp checks them); every probability is in [0, 1].
struct ObservationConfig {
  /// false: exact projections of the true markers (no bias, no noise, no outliers, swaps or dropouts; for checks).
  bool noise = true;
  double noise_scale = 1.0;            ///< px, 0-100, scale of the white Student-t of visible keypoints
  /// nu of the Student-t, > 2: finite variance (noise_scale^2 nu / (nu - 2) per axis); large nu approaches a
  /// Gaussian. (nu <= 2 has unbounded variance; nu <= 0 is no distribution and would give NaN keypoints.)
  double noise_dof = 4.0;
  double correlated_noise_px = 2.0;    ///< px, 0-100, stationary sd per axis of the AR(1) error (0: none)
  double noise_correlation_time = 0.2; ///< s, 0-10, correlation time tau of the AR(1) error (0: white)
  double keypoint_bias_min = 0.01;     ///< m, 0-0.1, smallest magnitude of a keypoint's bias on its body
  double keypoint_bias_max = 0.03;     ///< m, keypoint_bias_min-0.1, largest magnitude
  /// px, 0 (confidence independent of the error) or 0.5-1000: the error at which the confidence is halved.
  double confidence_error_scale = 8.0;
  double occluded_noise_factor = 3.0;  ///< 1-20; occluded keypoints are guessed: pixel error x this
  double visible_confidence = 0.90;    ///< 0.5-1, mean confidence of a visible keypoint (sd below, clamped to 0.5-1)
  double visible_confidence_sd = 0.05;   ///< 0-0.5
  double occluded_confidence = 0.35;   ///< 0.05-0.7, mean confidence of an occluded keypoint (clamped to 0.05-0.7)
  double occluded_confidence_sd = 0.12;  ///< 0-0.5
  /// px, from 0 to less than half the smaller image side; keypoints closer to the border count as outside.
  double image_margin = 0.0;
  double outlier_probability = 0.002;  ///< per keypoint and view: a gross error anywhere in the person's box
  double left_right_swap_probability = 0.003;  ///< per person and view: all left/right keypoints exchanged
  double dropout_probability = 0.005;  ///< per person and view: the detector misses the person
  /// (0, 1]: a person is detected only if this fraction of their keypoints is in the image.
  double min_visible_fraction = 0.3;
  double second_person_detection_probability = 0.95;  ///< per view where the second person is in the image
  /// Identity swaps in the subject's single-person detections (a tracker following the wrong person): per camera a
  /// swap starts with this probability per frame when both people are detected there, and lasts a geometric
  /// number of frames with this mean (1-1000).
  double identity_swap_start_probability = 0.01;
  double identity_swap_mean_frames = 8.0;
  double capsule_radius_scale = 1.0;   ///< 0-3, scales every body capsule's radius (0: nothing is occluded)
};

/// The default detector: biased, temporally correlated, confidence falling with the error (ObservationConfig{}).
inline ObservationConfig correlatedDetector() { return ObservationConfig{}; }

/// The detector of the first synthetic sessions: white bivariate Student-t pixel noise (scale 2 px, nu 4)
/// independent between frames, no bias (it aims at the true markers), confidence independent of the error. Its
/// sessions are the ones written before the correlated detector, draw for draw.
inline ObservationConfig independentDetector() {
  ObservationConfig c;
  c.noise_scale = 2.0;
  c.correlated_noise_px = 0.0;
  c.noise_correlation_time = 0.0;
  c.keypoint_bias_min = c.keypoint_bias_max = 0.0;
  c.confidence_error_scale = 0.0;
  return c;
}

/// The detector presets by name: "correlated" (the default) and "independent".
inline const std::vector<std::string>& detectorPresetNames() {
  static const std::vector<std::string> names = {"correlated", "independent"};
  return names;
}

/// A preset by name (detectorPresetNames()); mmc::Error for another name.
inline ObservationConfig detectorPreset(const std::string& name) {
  if (name == "correlated") return correlatedDetector();
  if (name == "independent") return independentDetector();
  throw Error("detectorPreset", str("unknown detector preset '", name, "' (expected correlated or independent)"));
}

/// One person in the scene: the model (with the markers of the keypoint set), their body and their motion.
struct ScenePerson {
  const kinematics::Model<double>* model = nullptr;
  const Subject* body = nullptr;  ///< scales and true marker offsets (model's marker order)
  const Motion* motion = nullptr;  ///< model coordinates per frame
};

/// What the cameras saw.
struct Observations {
  /// The subject as a single-person tracker delivers it (identity swaps, outliers, dropouts included).
  Detections subject;
  /// Everyone detected in each image (the subject, the second person), ordered by bounding-box area, largest first.
  PeopleDetections people;
  /// frames x cameras: 1 where `subject` holds the second person's detection.
  std::vector<std::uint8_t> identity_swapped;
  /// frames x cameras x keypoints: 1 where the subject's keypoint is occluded (by the body or the other person).
  std::vector<std::uint8_t> occluded;
  /// The subject's true keypoints (world, m): frames x keypoints; NaN for keypoints without a model marker.
  MarkerTrajectories truth;
  /// The points the detector aims at (world, m): each true keypoint moved by its bias on its body
  /// (keypoint_bias); frames x keypoints, NaN for keypoints without a model marker. Equal to `truth` without bias.
  MarkerTrajectories aim;
  /// The subject's bias per keypoint (3 x keypoints): a physical offset (m) in the frame of the body that carries
  /// the keypoint's marker, added after scaling; zero without bias or without a marker.
  Eigen::Matrix3Xd keypoint_bias;
};

/// A capsule around a body segment: the points within `radius` of the segment a-b (world, m).
struct Capsule {
  Eigen::Vector3d a, b;
  double radius = 0.0;
  int person = 0;
};

namespace detail {

/// Closest distance between segments p0-p1 and q0-q1 (Ericson, Real-Time Collision Detection, 5.1.9).
inline double segmentDistance(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& q0,
                              const Eigen::Vector3d& q1) {
  const Eigen::Vector3d d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  double s = 0.0, t = 0.0;
  if (a <= 1e-18 && e <= 1e-18) return r.norm();
  if (a <= 1e-18) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= 1e-18) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denominator = a * e - b * b;
      s = denominator > 1e-18 ? std::clamp((b * f - c * e) / denominator, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return ((p0 + s * d1) - (q0 + t * d2)).norm();
}

/// The closest point to p on segment a-b.
inline Eigen::Vector3d closestOnSegment(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d d = b - a;
  const double len2 = d.squaredNorm();
  const double t = len2 > 1e-18 ? std::clamp((p - a).dot(d) / len2, 0.0, 1.0) : 0.0;
  return a + t * d;
}

}  // namespace detail

/// The capsules of one person at one pose (call after forwardKinematics: `data` holds the poses and body scales):
/// the body's segments from joint centre (body origin) to joint centre, radii from typical segment girths (m, for
/// the unscaled 1.70 m model) times the segment's mean width scale: thigh 0.075, shank 0.05, foot 0.035, pelvis 0.11
/// (hip joint to hip joint), trunk 0.13 (lumbar joint to 8 cm below the neck joint), head 0.10 (a sphere), upper arm
/// 0.045, forearm 0.035, hand 0.03. Bodies the model lacks are skipped (names of the Rajagopal models).
inline void appendCapsules(const kinematics::Model<double>& model, const kinematics::Data<double>& data, int person,
                           double radius_scale, std::vector<Capsule>& out) {
  auto origin = [&](const std::string& name, Eigen::Vector3d& p) {
    const int b = model.findBody(name);
    if (b < 0) return false;
    p = data.world_from_body[b].t;
    return true;
  };
  auto widthScale = [&](const std::string& name) {
    const int b = model.findBody(name);
    if (b < 0) return 1.0;
    return 0.5 * (data.body_scale[b].x() + data.body_scale[b].z());
  };
  auto add = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius) {
    out.push_back({a, b, radius * radius_scale, person});
  };
  auto pointOn = [&](const std::string& name, const Eigen::Vector3d& offset, Eigen::Vector3d& p) {
    const int b = model.findBody(name);
    if (b < 0) return false;
    p = data.world_from_body[b].R * offset.cwiseProduct(data.body_scale[b]) + data.world_from_body[b].t;
    return true;
  };
  Eigen::Vector3d a, b;
  for (const std::string side : {"r", "l"}) {
    if (origin("femur_" + side, a) && origin("tibia_" + side, b)) add(a, b, 0.075 * widthScale("femur_" + side));
    if (origin("tibia_" + side, a) && origin("talus_" + side, b)) add(a, b, 0.05 * widthScale("tibia_" + side));
    // Foot: from behind the ankle down to the forefoot (calcaneus origin to toes origin, raised to the foot's
    // middle height).
    if (pointOn("calcn_" + side, Eigen::Vector3d(0.02, 0.03, 0.0), a) && pointOn("toes_" + side, Eigen::Vector3d(0.0, 0.01, 0.0), b))
      add(a, b, 0.035 * widthScale("calcn_" + side));
    if (origin("humerus_" + side, a) && origin("ulna_" + side, b)) add(a, b, 0.045 * widthScale("humerus_" + side));
    if (origin("ulna_" + side, a) && origin("hand_" + side, b)) add(a, b, 0.035 * widthScale("ulna_" + side));
    if (origin("hand_" + side, a) && pointOn("hand_" + side, Eigen::Vector3d(0.0, -0.08, 0.0), b))
      add(a, b, 0.03 * widthScale("hand_" + side));
  }
  if (origin("femur_r", a) && origin("femur_l", b)) add(a, b, 0.11 * widthScale("pelvis"));
  if (origin("torso", a) && origin("head", b)) {
    // Trunk from the lumbar joint up to 8 cm below the neck joint.
    const Eigen::Vector3d top = b + (a - b).normalized() * 0.08;
    add(a, top, 0.13 * widthScale("torso"));
  }
  if (pointOn("head", Eigen::Vector3d(0.02, 0.08, 0.0), a)) add(a, a, 0.10 * widthScale("head"));
}

/// Whether `point` (a keypoint of `person`) is hidden from a camera at `camera_center` by a capsule: a capsule whose
/// surface the point lies on hides it when the point faces away from the camera (its outward direction points away
/// by more than ~78 deg); a capsule deep inside which the point lies (a joint centre) is ignored; any other
/// capsule hides it when the line of sight passes through it.
inline bool occluded(const Eigen::Vector3d& point, const Eigen::Vector3d& camera_center,
                     const std::vector<Capsule>& capsules) {
  for (const Capsule& c : capsules) {
    const Eigen::Vector3d closest = detail::closestOnSegment(point, c.a, c.b);
    const Eigen::Vector3d n = point - closest;
    const double d = n.norm();
    if (d < c.radius + 0.03) {
      if (d < 0.5 * c.radius) continue;  // inside: a joint centre of this segment
      const Eigen::Vector3d to_camera = camera_center - point;
      if (n.dot(to_camera) < -0.2 * d * to_camera.norm()) return true;  // on the far side of this segment
      continue;
    }
    if (detail::segmentDistance(camera_center, point, c.a, c.b) < c.radius) return true;
  }
  return false;
}

namespace detail {

/// One person's keypoints in one view before noise: pixels (NaN outside the image), and per keypoint whether it
/// is occluded.
struct ViewProjection {
  Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> uv;
  std::vector<std::uint8_t> inside, hidden;
  int inside_count = 0;
  double box[4] = {0, 0, 0, 0};  ///< u_min, v_min, u_max, v_max of the inside keypoints
};

}  // namespace detail

/// Generates the observations of `subject` (and, when given, `second`) by `rig` for `keypoints` at the motions'
/// rate (both motions must have the same frames and fps). Keypoint k is the model marker of the same name (no
/// marker: never observed, NaN with confidence 0). `progress` (may be empty) is called with the fraction done.
inline Observations observe(const CameraRig& rig, const KeypointSet& keypoints, const ScenePerson& subject,
                            const ScenePerson* second, const ObservationConfig& config, std::uint64_t seed,
                            const std::function<void(double)>& progress = {}) {
  const std::string where = "observe";
  check(subject.model && subject.body && subject.motion, where, "the subject needs a model, a body and a motion");
  const int frames = subject.motion->frames;
  const double fps = subject.motion->fps;
  check(fps > 0.0, where, "the motion needs a positive fps");
  if (second) {
    check(second->model && second->body && second->motion, where, "the second person needs a model, a body and a motion");
    check(second->motion->frames == frames && second->motion->fps == fps, where,
          "the second person's motion must have the subject's frames and fps");
  }
  const int num_cameras = static_cast<int>(rig.size());
  const int K = keypoints.size();
  std::vector<std::string> camera_names = rig.names();
  Observations obs;
  obs.subject = Detections(frames, camera_names, keypoints.names, fps);
  obs.people.camera_names = camera_names;
  obs.people.keypoint_names = keypoints.names;
  obs.people.fps = fps;
  obs.people.people.assign(frames, std::vector<std::vector<PeopleDetections::Person>>(num_cameras));
  obs.identity_swapped.assign(static_cast<std::size_t>(frames) * num_cameras, 0);
  obs.occluded.assign(static_cast<std::size_t>(frames) * num_cameras * K, 0);
  obs.truth = MarkerTrajectories(frames, keypoints.names, fps);
  obs.aim = MarkerTrajectories(frames, keypoints.names, fps);

  const int num_people = second ? 2 : 1;
  const ScenePerson* persons[2] = {&subject, second};
  std::vector<std::vector<int>> marker_of(num_people, std::vector<int>(K, -1));
  std::vector<kinematics::Data<double>> data;
  for (int p = 0; p < num_people; ++p) {
    const auto& model = *persons[p]->model;
    check(persons[p]->body->numMarkers() == model.numMarkers() &&
              persons[p]->body->numScaleGroups() == model.numScaleGroups(),
          where, "person ", p, ": the body's markers and scale groups must be the model's");
    check(persons[p]->motion->numCoordinates() == model.numCoordinates(), where, "person ", p,
          ": the motion must hold the model's coordinates");
    for (int k = 0; k < K; ++k) marker_of[p][k] = model.findMarker(keypoints.names[k]);
    data.emplace_back(model);
  }
  // Each keypoint's bias on its body, per person (the same in every camera): a uniform direction and a magnitude
  // uniform in [keypoint_bias_min, keypoint_bias_max]; drawn for every keypoint whatever the settings.
  const bool biased = config.noise && config.keypoint_bias_max > 0.0;
  std::vector<Eigen::Matrix3Xd> bias(num_people, Eigen::Matrix3Xd::Zero(3, K));
  for (int p = 0; p < num_people; ++p) {
    Random rng(streamSeed(seed, str("detector/bias/", p)));
    for (int k = 0; k < K; ++k) {
      Eigen::Vector3d direction;
      rng.normals(direction.data(), 3);
      const double magnitude = rng.uniform(config.keypoint_bias_min, config.keypoint_bias_max);
      if (biased && marker_of[p][k] >= 0 && direction.norm() > 0.0) bias[p].col(k) = magnitude * direction.normalized();
    }
  }
  obs.keypoint_bias = bias[0];
  // Independent streams: white noise per camera and person, the AR(1) innovations per camera and person (their own
  // streams, so the white noise is the same whatever the correlated part), swaps per camera.
  std::vector<Random> noise, drift;
  std::vector<Random> swaps;
  for (int c = 0; c < num_cameras; ++c) {
    for (int p = 0; p < num_people; ++p) {
      noise.emplace_back(streamSeed(seed, str("observe/", camera_names[c], "/", p)));
      drift.emplace_back(streamSeed(seed, str("detector/", camera_names[c], "/", p)));
    }
    swaps.emplace_back(streamSeed(seed, str("identity/", camera_names[c])));
  }
  // The AR(1) state per camera and person: K x 2 pixel errors, stationary from the first frame.
  const double rho = config.noise_correlation_time > 0.0 ? std::exp(-1.0 / (fps * config.noise_correlation_time)) : 0.0;
  const double innovation = std::sqrt(std::max(0.0, 1.0 - rho * rho));
  const double drift_sd = config.noise ? config.correlated_noise_px : 0.0;
  std::vector<Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>> drift_state(
      static_cast<std::size_t>(num_cameras) * num_people,
      Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>::Zero(K, 2));
  std::vector<int> swap_left(num_cameras, 0);

  std::vector<Eigen::Matrix3Xd> world(num_people), aim(num_people, Eigen::Matrix3Xd::Zero(3, K));
  std::vector<Capsule> capsules;
  std::vector<detail::ViewProjection> views(num_people);
  for (int f = 0; f < frames; ++f) {
    capsules.clear();
    for (int p = 0; p < num_people; ++p) {
      const auto& model = *persons[p]->model;
      const double* q = persons[p]->motion->values.data() + static_cast<std::size_t>(f) * model.numCoordinates();
      kinematics::computeMarkers(model, data[p], q, persons[p]->body->group_scales.data(),
                                 persons[p]->body->marker_offsets.data());
      world[p] = data[p].marker_positions;
      for (int k = 0; k < K; ++k) {
        const int m = marker_of[p][k];
        if (m < 0) continue;
        aim[p].col(k) = world[p].col(m);
        if (biased) aim[p].col(k) += data[p].world_from_body[model.marker(m).body].R * bias[p].col(k);
      }
      appendCapsules(model, data[p], p, config.capsule_radius_scale, capsules);
    }
    for (int k = 0; k < K; ++k) {
      const int m = marker_of[0][k];
      if (m < 0) continue;
      obs.truth.point(f, k) = world[0].col(m);
      obs.truth.pointConfidence(f, k) = 1.0;
      obs.aim.point(f, k) = aim[0].col(k);
      obs.aim.pointConfidence(f, k) = 1.0;
    }
    for (int c = 0; c < num_cameras; ++c) {
      const Camera& camera = rig[c];
      const Eigen::Vector3d center = camera.centerInWorld();
      std::vector<PeopleDetections::Person> detected(num_people);
      std::vector<bool> is_detected(num_people, false);
      for (int p = 0; p < num_people; ++p) {
        Random& rng = noise[static_cast<std::size_t>(c) * num_people + p];
        // The correlated error advances every frame for every keypoint, seen or not.
        Random& drift_rng = drift[static_cast<std::size_t>(c) * num_people + p];
        auto& e = drift_state[static_cast<std::size_t>(c) * num_people + p];
        for (int k = 0; k < K; ++k) {
          const double z1 = drift_rng.normal(), z2 = drift_rng.normal();
          if (f == 0) {
            e(k, 0) = drift_sd * z1;
            e(k, 1) = drift_sd * z2;
          } else {
            e(k, 0) = rho * e(k, 0) + innovation * drift_sd * z1;
            e(k, 1) = rho * e(k, 1) + innovation * drift_sd * z2;
          }
        }
        detail::ViewProjection& view = views[p];
        view.uv.setConstant(K, 2, std::numeric_limits<double>::quiet_NaN());
        view.inside.assign(K, 0);
        view.hidden.assign(K, 0);
        view.inside_count = 0;
        view.box[0] = view.box[1] = std::numeric_limits<double>::infinity();
        view.box[2] = view.box[3] = -std::numeric_limits<double>::infinity();
        int with_marker = 0;
        for (int k = 0; k < K; ++k) {
          const int m = marker_of[p][k];
          if (m < 0) continue;
          ++with_marker;
          // Seen where the detector aims; hidden or not by where the marker is.
          const Eigen::Vector3d point = world[p].col(m);
          Eigen::Vector2d uv;
          if (!projectIntoImage(camera, aim[p].col(k), uv, config.image_margin)) continue;
          view.uv.row(k) = uv.transpose();
          view.inside[k] = 1;
          ++view.inside_count;
          view.box[0] = std::min(view.box[0], uv.x());
          view.box[1] = std::min(view.box[1], uv.y());
          view.box[2] = std::max(view.box[2], uv.x());
          view.box[3] = std::max(view.box[3], uv.y());
          view.hidden[k] = occluded(point, center, capsules) ? 1 : 0;
          if (p == 0) obs.occluded[(static_cast<std::size_t>(f) * num_cameras + c) * K + k] = view.hidden[k];
        }
        // The draws below happen for every person and view in the same order whatever is visible, so a change in
        // one view does not shift the random numbers of the others.
        const bool dropout = rng.bernoulli(config.dropout_probability);
        const bool second_missed = !rng.bernoulli(config.second_person_detection_probability);
        const bool flip = rng.bernoulli(config.left_right_swap_probability);
        PeopleDetections::Person person(K, 3);
        for (int k = 0; k < K; ++k) {
          const double z1 = rng.normal(), z2 = rng.normal();
          const double t_scale = rng.studentTRadialScale(config.noise_dof);
          const double conf_z = rng.normal();
          const bool outlier = rng.bernoulli(config.outlier_probability);
          const double ou = rng.uniform(), ov = rng.uniform(), oc = rng.uniform();
          if (!view.inside[k]) {
            person.row(k) << Detections::kMissing, Detections::kMissing, 0.0;
            continue;
          }
          double u = view.uv(k, 0), v = view.uv(k, 1), conf = 1.0;
          if (config.noise) {
            const bool hidden = view.hidden[k] != 0;
            const double factor = hidden ? config.occluded_noise_factor : 1.0;
            const double scale = config.noise_scale * factor * t_scale;
            // (Written so that without the correlated part the sums are the independent detector's, bit for bit.)
            const double du = scale * z1 + factor * e(k, 0), dv = scale * z2 + factor * e(k, 1);
            u += du;
            v += dv;
            conf = hidden ? std::clamp(config.occluded_confidence + config.occluded_confidence_sd * conf_z, 0.05, 0.7)
                          : std::clamp(config.visible_confidence + config.visible_confidence_sd * conf_z, 0.5, 1.0);
            if (config.confidence_error_scale > 0.0) {
              const double r = std::hypot(du, dv) / config.confidence_error_scale;
              conf /= 1.0 + r * r;
            }
            if (outlier) {
              const double w = view.box[2] - view.box[0], h = view.box[3] - view.box[1];
              u = view.box[0] - 0.25 * w + 1.5 * w * ou;
              v = view.box[1] - 0.25 * h + 1.5 * h * ov;
              conf = 0.3 + 0.5 * oc;
            }
            // A noisy keypoint pushed out of the image is not reported.
            if (u < -0.5 || v < -0.5 || u > camera.width() - 0.5 || v > camera.height() - 0.5) {
              person.row(k) << Detections::kMissing, Detections::kMissing, 0.0;
              continue;
            }
          }
          person.row(k) << u, v, conf;
        }
        if (config.noise && flip) {
          for (const auto& pair : keypoints.left_right) {
            const Eigen::RowVector3d a = person.row(pair.first);
            person.row(pair.first) = person.row(pair.second);
            person.row(pair.second) = a;
          }
        }
        const bool enough = with_marker > 0 && view.inside_count >= config.min_visible_fraction * with_marker;
        bool found = enough && !(config.noise && dropout);
        if (p == 1 && config.noise && second_missed) found = false;
        if (p == 1 && !config.noise) found = enough;
        is_detected[p] = found;
        detected[p] = std::move(person);
      }
      // The tracker's subject: usually the subject, during an identity swap the second person.
      Random& swap_rng = swaps[c];
      const double start_draw = swap_rng.uniform();
      const double length_draw = swap_rng.uniformPositive();
      if (config.noise && num_people > 1) {
        if (swap_left[c] == 0 && is_detected[0] && is_detected[1] && start_draw < config.identity_swap_start_probability) {
          const double p_end = 1.0 / std::max(1.0, config.identity_swap_mean_frames);
          swap_left[c] = p_end >= 1.0 ? 1 : 1 + static_cast<int>(std::floor(std::log(length_draw) / std::log1p(-p_end)));
        }
      } else {
        swap_left[c] = 0;
      }
      int chosen = is_detected[0] ? 0 : -1;
      if (swap_left[c] > 0) {
        --swap_left[c];
        if (is_detected[1]) chosen = 1;
      }
      if (chosen >= 0) {
        obs.subject.view(f, c) = detected[chosen];
        obs.identity_swapped[static_cast<std::size_t>(f) * num_cameras + c] = chosen == 1 ? 1 : 0;
      }
      // Everyone detected, largest box first.
      std::vector<int> order;
      for (int p = 0; p < num_people; ++p)
        if (is_detected[p]) order.push_back(p);
      std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
        auto area = [&](int p) { return (views[p].box[2] - views[p].box[0]) * (views[p].box[3] - views[p].box[1]); };
        return area(a) > area(b);
      });
      for (int p : order) obs.people.people[f][c].push_back(detected[p]);
    }
    if (progress && (f % 16 == 15 || f + 1 == frames)) progress(static_cast<double>(f + 1) / frames);
  }
  return obs;
}

}  // namespace mmc::synth
