// Pre-solve checks of a session's input: data that no solver can turn into a correct result, refused with one
// mmc::Error naming the file, camera or keypoint and what was expected (issue 12, "degenerate data refused before
// solving"). Every check is a plain function over plain data; triangulate() and reconstruct() call
// checkTriangulationInput() before they solve, the tools call it with the file names, and the .trc checks
// (checkMarkerOrientation()) serve the fit tools' readers (io::checkTrcTrial in io/trc.hpp).
//
// What each check catches, and its threshold (docs/bad-input.md, "Degenerate data", lists them with their tests):
//  - non-finite pixels: a detection with a confidence > 0 whose u or v is NaN or infinite (missing is NaN, NaN, 0);
//    a confidence that is NaN, infinite or negative;
//  - all confidences zero: no detection of the whole trial has a confidence > 0. A keypoint that is never detected
//    (confidence 0 in every frame and camera) is not an error: detectors leave out keypoints of a set (BODY_25B's
//    feet in a cropped view, MOVI keypoints a model lacks); it is listed in InputReport::undetected_keypoints;
//  - one camera: fewer than two cameras with any detection (confidence > 0): triangulation needs two views;
//  - calibration scale: a camera more than kMaxRigRadius (100 m) from the rig's centre (a calibration in
//    millimetres read as metres: a 3 m rig becomes 3 km), or all cameras within kMinRigSpan (2 cm) of each other (a
//    calibration in metres read as kilometres, or millimetres divided twice: a 3 m rig becomes 3 mm). Real rigs are
//    0.3-30 m across, so both thresholds leave a factor of ~15 to real rigs and catch a factor of 1000 wrong;
//  - cameras that do not see the capture volume: at every sampled frame where the camera detected the subject, the
//    subject's centroid as the other cameras triangulate it is behind the camera or more than half an image outside
//    its image (e.g. a rotation inverted, or a camera_from_world written as world_from_camera). A rig-only rule (the
//    point nearest to the other cameras' optical axes) was tried first and refused the synthetic walkway rig, whose
//    cameras look at different parts of a 10 m walkway;
//  - frame counts that disagree between cameras (checkFrameCounts: OpenPose folders whose file counts or frame
//    number spans differ by more than max(2 frames, 2 %)), and rates (checkFrameRates: per-camera timestamps whose
//    median periods differ by more than 1 %);
//  - a wrong vertical axis (checkVerticalAxis, for .trc files in mmc's Z-up world): the body's up
//    direction, from the feet to the head by keypoint names, more than 60 degrees from +Z (a Y-up .trc read as
//    Z-up gives +Y; a Z-up one read as Y-up gives -Y). Without names of both: the axis of the largest per-frame body
//    extent (a standing or walking body is ~1.7 m tall and 0.3-1 m across) must be Z unless Z's extent is within
//    1/1.5 of it;
//  - left and right swapped for the whole trial (checkLeftRight): left = up x forward, with up from the feet to the
//    head and forward from the heels to the toes (or from the ears to the nose); a whole-trial swap puts every
//    "left" keypoint on the right. Fires when at least 3 left/right pairs are more than 2 cm apart sideways (median
//    over frames) and at least 80 % of them are mirrored. It cannot decide (and does not fire) without foot or head
//    names, when forward is under 3 cm (no feet, heels on toes), for fewer than 3 separated pairs, or for a subject
//    whose left/right swaps back and forth within the trial (that is a per-frame problem, not a whole-trial one).
//    A mirrored world frame (a left-handed calibration) looks the same as a swap and is refused the same way.
#pragma once

#include <mmc/camera/camera.hpp>
#include <mmc/core/error.hpp>
#include <mmc/core/types.hpp>
#include <mmc/triangulation/dlt.hpp>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace mmc::triangulation {

namespace detail {
/// A number for a message: 4 significant digits ("0.9", "25", "3303", "0.0031"; "nan", "inf").
inline std::string num(double x) {
  std::ostringstream out;
  out.precision(4);
  out << x;
  return out.str();
}
}  // namespace detail

/// A camera farther than this from the rig's centre (mean of the optical centres) is a calibration in mm (m).
inline constexpr double kMaxRigRadius = 100.0;
/// All cameras within this of each other (largest distance between optical centres) is a rig shrunk 1000x (m).
inline constexpr double kMinRigSpan = 0.02;
/// The subject may project this many image sizes outside a camera's image before the camera "does not see" it.
inline constexpr double kVolumeImageMargin = 0.5;

/// The names the checks put in their messages: the calibration file and the keypoint file or folder.
struct InputNames {
  std::string calibration = "calibration";
  std::string detections = "detections";
};

/// What the checks found that is worth saying but does not stop a run.
struct InputReport {
  std::vector<std::string> undetected_keypoints;  ///< confidence 0 in every frame and camera
};

/// NaN or infinite pixels with a confidence > 0, and confidences that are not finite numbers >= 0.
inline void checkDetectionValues(const Detections& d, const std::string& where) {
  for (int f = 0; f < d.frames; ++f)
    for (int c = 0; c < d.numCameras(); ++c)
      for (int k = 0; k < d.numKeypoints(); ++k) {
        const double u = d.u(f, c, k), v = d.v(f, c, k), w = d.confidence(f, c, k);
        check(std::isfinite(w) && w >= 0.0, where, "camera '", d.camera_names[c], "', keypoint '",
              d.keypoint_names[k], "', frame ", f, ": confidence ", detail::num(w), " (expected a finite number >= 0)");
        check(w == 0.0 || (std::isfinite(u) && std::isfinite(v)), where, "camera '", d.camera_names[c],
              "', keypoint '", d.keypoint_names[k], "', frame ", f, ": pixel (", detail::num(u), ", ", detail::num(v), ") with confidence ", detail::num(w),
              " (expected finite pixels, or NaN, NaN with confidence 0 for a missing detection)");
      }
}

/// All confidences zero (an error), and the keypoints never detected (into `report`).
inline void checkConfidences(const Detections& d, const std::string& where, InputReport* report = nullptr) {
  std::vector<char> seen(static_cast<std::size_t>(d.numKeypoints()), 0);
  for (int f = 0; f < d.frames; ++f)
    for (int c = 0; c < d.numCameras(); ++c)
      for (int k = 0; k < d.numKeypoints(); ++k) seen[k] |= d.confidence(f, c, k) > 0.0;
  const bool any = std::find(seen.begin(), seen.end(), 1) != seen.end();
  check(any, where, "every confidence is 0 (", d.frames, " frames x ", d.numCameras(), " cameras x ",
        d.numKeypoints(), " keypoints): nothing was detected (expected detections with a confidence > 0)");
  if (report)
    for (int k = 0; k < d.numKeypoints(); ++k)
      if (!seen[k]) report->undetected_keypoints.push_back(d.keypoint_names[k]);
}

/// Fewer than two cameras with any detection (confidence > 0).
inline void checkCameraCount(const Detections& d, const std::string& where) {
  std::vector<std::string> seeing;
  for (int c = 0; c < d.numCameras(); ++c) {
    bool any = false;
    for (int f = 0; f < d.frames && !any; ++f)
      for (int k = 0; k < d.numKeypoints() && !any; ++k) any = d.confidence(f, c, k) > 0.0;
    if (any) seeing.push_back(d.camera_names[c]);
  }
  if (seeing.size() >= 2) return;
  if (d.numCameras() < 2)
    throw Error(where, str(d.numCameras(), " camera", d.numCameras() == 1 ? " ('" + d.camera_names[0] + "')" : "",
                           ": triangulation needs at least two cameras"));
  throw Error(where, str("only ", seeing.size(), " of ", d.numCameras(), " cameras",
                         seeing.empty() ? "" : " ('" + seeing[0] + "')",
                         " detected anything: triangulation needs at least two cameras with detections"));
}

/// The cameras of `rig` named `names` (all of them when empty).
inline std::vector<const Camera*> camerasNamed(const CameraRig& rig, const std::vector<std::string>& names) {
  std::vector<const Camera*> cameras;
  if (names.empty())
    for (const Camera& camera : rig) cameras.push_back(&camera);
  for (const std::string& name : names) cameras.push_back(&rig.camera(name));
  return cameras;
}

/// A calibration in the wrong unit: a camera beyond kMaxRigRadius from the rig's centre, or all cameras within
/// kMinRigSpan of each other (with two cameras or more). `names` selects cameras (all when empty).
inline void checkRigScale(const CameraRig& rig, const std::vector<std::string>& names, const std::string& where) {
  const std::vector<const Camera*> cameras = camerasNamed(rig, names);
  if (cameras.empty()) return;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const Camera* camera : cameras) centre += camera->centerInWorld();
  centre /= static_cast<double>(cameras.size());
  double span = 0.0;
  for (const Camera* a : cameras) {
    const double radius = (a->centerInWorld() - centre).norm();
    check(radius <= kMaxRigRadius, where, "camera '", a->name(), "' is ", detail::num(radius),
          " m from the centre of the rig: a calibration in millimetres? (expected metres, within ", kMaxRigRadius,
          " m)");
    for (const Camera* b : cameras) span = std::max(span, (a->centerInWorld() - b->centerInWorld()).norm());
  }
  check(cameras.size() < 2 || span >= kMinRigSpan, where, "all ", cameras.size(), " cameras are within ", detail::num(span),
        " m of each other: a calibration in kilometres, or millimetres divided twice? (expected metres; camera "
        "rigs are more than ",
        kMinRigSpan, " m across)");
}

/// Frames of `d` sampled evenly for the rough pre-solve triangulations: up to `max_frames`.
inline std::vector<int> sampledFrames(const Detections& d, int max_frames = 60) {
  const int n = std::min(d.frames, max_frames);
  std::vector<int> frames;
  for (int i = 0; i < n; ++i)
    frames.push_back(n > 1 ? static_cast<int>(static_cast<long long>(i) * (d.frames - 1) / (n - 1)) : 0);
  return frames;
}

/// The views of frame `f` the rough triangulations use: confidence > 0.5, undistorted; cameras x keypoints.
inline std::vector<ViewObservation> roughViews(const std::vector<const Camera*>& cameras, const Detections& d, int f) {
  std::vector<ViewObservation> views(cameras.size() * static_cast<std::size_t>(d.numKeypoints()));
  for (std::size_t c = 0; c < cameras.size(); ++c)
    for (int k = 0; k < d.numKeypoints(); ++k) {
      const int ci = static_cast<int>(c);
      if (d.confidence(f, ci, k) > 0.5)
        views[c * d.numKeypoints() + k] =
            undistortObservation(*cameras[c], d.u(f, ci, k), d.v(f, ci, k), d.confidence(f, ci, k));
    }
  return views;
}

/// Cameras that do not see the subject where they detect it: at every sampled frame (sampledFrames()) at which
/// camera i detected the subject (a confidence > 0.5), the centroid of the subject's keypoints as the *other* cameras
/// triangulate them (DLT; all cameras when there are only two) is behind camera i or projects more than
/// kVolumeImageMargin image sizes outside its image. Catches a rotation inverted, a camera_from_world written as
/// world_from_camera, a camera's calibration swapped with another's. Frames without such a centroid do not count;
/// a camera with none passes (checkCameraCount() covers cameras that detect nothing).
inline void checkCamerasSeeVolume(const CameraRig& rig, const Detections& d, const std::string& where) {
  const std::vector<const Camera*> cameras = camerasNamed(rig, d.camera_names);
  const int n = static_cast<int>(cameras.size()), K = d.numKeypoints();
  if (n < 2) return;
  std::vector<ProjectionMatrix> projections;
  for (const Camera* camera : cameras) projections.push_back(camera->projectionMatrix());
  const std::vector<int> frames = sampledFrames(d);
  std::vector<std::vector<ViewObservation>> views;
  for (int f : frames) views.push_back(roughViews(cameras, d, f));
  std::vector<ViewObservation> point(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const Camera& camera = *cameras[i];
    int judged = 0, behind = 0, example_frame = -1;
    Eigen::Vector3d example_p = Eigen::Vector3d::Zero();
    bool seen = false;
    for (std::size_t s = 0; s < frames.size() && !seen; ++s) {
      bool detected = false;
      for (int k = 0; k < K && !detected; ++k) detected = views[s][static_cast<std::size_t>(i) * K + k].weight > 0.0;
      if (!detected) continue;
      Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
      int points = 0;
      for (int k = 0; k < K; ++k) {
        for (int c = 0; c < n; ++c)
          point[c] = c == i && n >= 3 ? ViewObservation{} : views[s][static_cast<std::size_t>(c) * K + k];
        const TriangulatedPoint p = triangulateDlt(projections.data(), point.data(), n);
        if (p.ok() && p.point_in_world.allFinite()) {
          centroid += p.point_in_world;
          ++points;
        }
      }
      if (points == 0) continue;
      centroid /= points;
      ++judged;
      const Eigen::Vector3d p = camera.rotation() * centroid + camera.translation();
      const CameraIntrinsics& K_ = camera.intrinsics();
      const double u = K_.fx * p.x() / p.z() + K_.cx, v = K_.fy * p.y() / p.z() + K_.cy;
      const double mu = kVolumeImageMargin * camera.width(), mv = kVolumeImageMargin * camera.height();
      seen = p.z() > 0.0 && u > -mu && u < camera.width() + mu && v > -mv && v < camera.height() + mv;
      behind += !(p.z() > 0.0);
      if (example_frame < 0 || (p.z() <= 0.0 && example_p.z() > 0.0)) {
        example_frame = frames[s];
        example_p = p;
      }
    }
    if (seen || judged == 0) continue;
    if (behind == judged)
      throw Error(where, str("camera '", camera.name(), "' looks away from the subject: at all ", judged,
                             " sampled frames where it detected the subject, the subject as the other cameras "
                             "triangulate it is behind it (", detail::num(-example_p.z()), " m at frame ",
                             example_frame, "; a rotation inverted, or world_from_camera written as "
                             "camera_from_world?)"));
    const CameraIntrinsics& K_ = camera.intrinsics();
    throw Error(where, str("camera '", camera.name(), "' does not see the subject: at all ", judged,
                           " sampled frames where it detected the subject, the subject as the other cameras "
                           "triangulate it is behind it or outside its ", camera.width(), " x ", camera.height(),
                           " image (at frame ", example_frame, " at (",
                           detail::num(K_.fx * example_p.x() / example_p.z() + K_.cx), ", ",
                           detail::num(K_.fy * example_p.y() / example_p.z() + K_.cy),
                           ") px; a wrong rotation, or another camera's calibration?)"));
  }
}

/// Frame counts that disagree between cameras: `counts[c]` frames (files) of camera `names[c]` numbered
/// `first[c]`..`last[c]` (pass first = 0, last = count - 1 without numbers). Refused when two counts or two spans
/// differ by more than max(2 frames, 2 % of the largest): a camera that recorded longer or at another rate (a
/// dropped file or two is aligned by its number and accepted).
inline void checkFrameCounts(const std::vector<std::string>& names, const std::vector<long long>& counts,
                             const std::vector<long long>& first, const std::vector<long long>& last,
                             const std::string& where) {
  check(names.size() == counts.size() && names.size() == first.size() && names.size() == last.size(), where,
        "checkFrameCounts: one count and span per camera");
  if (names.empty()) return;
  const auto most = std::max_element(counts.begin(), counts.end()) - counts.begin();
  const auto fewest = std::min_element(counts.begin(), counts.end()) - counts.begin();
  const long long tolerance = std::max(2LL, static_cast<long long>(std::ceil(0.02 * counts[most])));
  check(counts[most] - counts[fewest] <= tolerance, where, "camera '", names[fewest], "' has ", counts[fewest],
        " frames, camera '", names[most], "' ", counts[most],
        ": the cameras' frame counts disagree (expected the same frames from every camera, within ", tolerance, ")");
  for (std::size_t c = 0; c < names.size(); ++c) {
    const long long span = last[c] - first[c], other = last[most] - first[most];
    check(std::llabs(span - other) <= tolerance, where, "camera '", names[c], "' has frames ", first[c], " to ",
          last[c], ", camera '", names[most], "' ", first[most], " to ", last[most],
          ": the cameras' frame spans disagree (expected the same frames from every camera, within ", tolerance,
          ")");
  }
}

/// Frame rates that disagree between cameras: `timestamps[c]` (s, increasing) of camera `names[c]`; each camera's
/// rate is 1 / its median period. Refused when a camera's rate is more than 1 % from the median camera's, or when it
/// has fewer than two timestamps. Returns the median rate (fps).
inline double checkFrameRates(const std::vector<std::string>& names, const std::vector<std::vector<double>>& timestamps,
                              const std::string& where) {
  check(names.size() == timestamps.size() && !names.empty(), where, "checkFrameRates: one timestamp list per camera");
  std::vector<double> rates;
  for (std::size_t c = 0; c < names.size(); ++c) {
    check(timestamps[c].size() >= 2, where, "camera '", names[c], "': ", timestamps[c].size(),
          " timestamps (expected two or more to measure its frame rate)");
    std::vector<double> steps;
    for (std::size_t i = 1; i < timestamps[c].size(); ++i) steps.push_back(timestamps[c][i] - timestamps[c][i - 1]);
    std::nth_element(steps.begin(), steps.begin() + steps.size() / 2, steps.end());
    const double period = steps[steps.size() / 2];
    check(std::isfinite(period) && period > 0.0, where, "camera '", names[c], "': timestamps do not increase");
    rates.push_back(1.0 / period);
  }
  std::vector<double> sorted = rates;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double median = sorted[sorted.size() / 2];
  for (std::size_t c = 0; c < names.size(); ++c)
    check(std::abs(rates[c] - median) <= 0.01 * median, where, "camera '", names[c], "' runs at ", detail::num(rates[c]),
          " fps, the others at ", detail::num(median), " fps: the cameras' frame rates disagree (expected one rate, within 1 %)");
  return median;
}

// --- body orientation from named keypoints ------------------------------------------------------------------------

namespace detail {

inline std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

/// The side of a keypoint name ('L', 'R' or 0) and the name without its side ("LHip" -> "hip", "R.ASIS" -> "asis",
/// "left_ear" -> "ear", "knee_r" -> "knee"). A one-letter prefix or suffix counts only when the other side's name
/// exists in `names` ("lback" with "rback"; not "lumbar").
inline char sideOf(const std::string& name, const std::vector<std::string>& names, std::string* stripped) {
  const std::string l = lower(name);
  auto has = [&](const std::string& other) {
    for (const std::string& n : names)
      if (n == other) return true;
    return false;
  };
  auto strip = [](std::string s) {
    if (!s.empty() && (s[0] == '_' || s[0] == '.' || s[0] == ' ')) s.erase(0, 1);
    return s;
  };
  for (const auto& [word, side] : {std::pair<const char*, char>{"left", 'L'}, {"right", 'R'}}) {
    const std::string w = word;
    if (l.rfind(w, 0) == 0 && l.size() > w.size()) {
      if (stripped) *stripped = strip(l.substr(w.size()));
      return side;
    }
  }
  if (name.size() >= 2 && (l[0] == 'l' || l[0] == 'r')) {
    std::string other = name;
    other[0] = name[0] == 'l' ? 'r' : name[0] == 'r' ? 'l' : name[0] == 'L' ? 'R' : 'L';
    if (has(other)) {
      if (stripped) *stripped = strip(l.substr(1));
      return l[0] == 'l' ? 'L' : 'R';
    }
  }
  if (name.size() >= 3 && (l[l.size() - 2] == '_' || l[l.size() - 2] == '.') &&
      (l.back() == 'l' || l.back() == 'r')) {
    std::string other = name;
    char& last = other.back();
    last = last == 'l' ? 'r' : last == 'r' ? 'l' : last == 'L' ? 'R' : 'L';
    if (has(other)) {
      if (stripped) *stripped = l.substr(0, l.size() - 2);
      return l.back() == 'l' ? 'L' : 'R';
    }
  }
  if (stripped) *stripped = l;
  return 0;
}

inline bool startsWith(const std::string& s, const char* prefix) { return s.rfind(prefix, 0) == 0; }
inline bool contains(const std::string& s, const char* part) { return s.find(part) != std::string::npos; }

/// Upper body: head, face, shoulders ("nose", "LEar", "RFHD", "R.Shoulder", "C7", "lshom").
inline bool isUpper(const std::string& s) {
  return contains(s, "head") || contains(s, "nose") || contains(s, "shoulder") || contains(s, "clav") || s == "c7" ||
         s == "ear" || startsWith(s, "eye") || s == "sho" || s == "shom" || s == "fhd" || s == "bhd";
}
/// Feet: toes, heels, ankles, metatarsals, malleoli ("LBigToe", "R.Heel", "RCAL", "LMT2", "rankm", "LMMAL").
inline bool isFoot(const std::string& s) {
  return contains(s, "toe") || contains(s, "heel") || contains(s, "ankle") || contains(s, "metatarsal") ||
         contains(s, "mal") || startsWith(s, "hee") || startsWith(s, "ank") || s == "cal" || startsWith(s, "mt") ||
         startsWith(s, "foo");
}
inline bool isToe(const std::string& s) { return contains(s, "toe") || contains(s, "metatarsal") || startsWith(s, "mt"); }
inline bool isHeel(const std::string& s) { return contains(s, "heel") || startsWith(s, "hee") || s == "cal"; }

/// The mean over frames of (mean of the `a` markers - mean of the `b` markers), frames where both are seen.
inline std::optional<Eigen::Vector3d> meanDifference(const MarkerTrajectories& m, const std::vector<int>& a,
                                                     const std::vector<int>& b) {
  if (a.empty() || b.empty()) return std::nullopt;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int frames = 0;
  auto meanOf = [&](int f, const std::vector<int>& group, Eigen::Vector3d& out) {
    out.setZero();
    int n = 0;
    for (int k : group)
      if (m.point(f, k).allFinite()) {
        out += m.point(f, k);
        ++n;
      }
    if (n) out /= n;
    return n > 0;
  };
  for (int f = 0; f < m.frames; ++f) {
    Eigen::Vector3d pa, pb;
    if (meanOf(f, a, pa) && meanOf(f, b, pb)) {
      sum += pa - pb;
      ++frames;
    }
  }
  if (frames == 0) return std::nullopt;
  return Eigen::Vector3d(sum / frames);
}

inline double median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

}  // namespace detail

/// How a body is oriented in its trajectories' frame, from keypoint names (see the top of this file).
struct BodyOrientation {
  std::optional<Eigen::Vector3d> up;       ///< feet to head (or shoulders), unit; none without both kinds of names
  std::optional<Eigen::Vector3d> forward;  ///< heels to toes, else ears to nose; unit, orthogonal to up
  double forward_length = 0.0;             ///< its length before normalising (m)
  Eigen::Vector3d extent = Eigen::Vector3d::Zero();  ///< median per-frame extent along X, Y, Z (m)
  /// Left/right pairs: (left index, right index, median over frames of (left - right) . (up x forward), m).
  struct Pair {
    int left = -1, right = -1;
    double lateral = 0.0;
  };
  std::vector<Pair> pairs;
};

/// The body's up and forward directions, per-frame extents and the lateral offsets of its left/right pairs.
inline BodyOrientation bodyOrientation(const MarkerTrajectories& m) {
  BodyOrientation o;
  const int K = m.numMarkers();
  std::vector<char> side(K);
  std::vector<std::string> base(K);
  std::vector<int> upper, feet, toes, heels, nose, ears;
  for (int k = 0; k < K; ++k) {
    side[k] = detail::sideOf(m.marker_names[k], m.marker_names, &base[k]);
    if (detail::isUpper(base[k])) upper.push_back(k);
    if (detail::isFoot(base[k])) feet.push_back(k);
    if (detail::isToe(base[k])) toes.push_back(k);
    if (detail::isHeel(base[k])) heels.push_back(k);
    if (base[k] == "nose") nose.push_back(k);
    if (base[k] == "ear") ears.push_back(k);
  }
  for (int axis = 0; axis < 3; ++axis) {
    std::vector<double> extents;
    for (int f = 0; f < m.frames; ++f) {
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (int k = 0; k < K; ++k) {
        const double x = m.point(f, k)(axis);
        if (!std::isfinite(x)) continue;
        lo = std::min(lo, x);
        hi = std::max(hi, x);
      }
      if (hi > lo) extents.push_back(hi - lo);
    }
    o.extent(axis) = extents.empty() ? 0.0 : detail::median(extents);
  }
  const std::optional<Eigen::Vector3d> up = detail::meanDifference(m, upper, feet);
  if (!up || !(up->norm() > 0.1)) return o;  // head and feet less than 10 cm apart: no up direction
  o.up = up->normalized();
  std::optional<Eigen::Vector3d> forward = detail::meanDifference(m, toes, heels);
  if (!forward) forward = detail::meanDifference(m, nose, ears);
  if (forward) {
    const Eigen::Vector3d horizontal = *forward - forward->dot(*o.up) * *o.up;
    o.forward_length = horizontal.norm();
    if (o.forward_length > 0.0) o.forward = horizontal / o.forward_length;
  }
  if (!o.forward) return o;
  const Eigen::Vector3d left = o.up->cross(*o.forward);
  for (int k = 0; k < K; ++k) {
    if (side[k] != 'L') continue;
    for (int j = 0; j < K; ++j) {
      if (side[j] != 'R' || base[j] != base[k]) continue;
      std::vector<double> lateral;
      for (int f = 0; f < m.frames; ++f)
        if (m.point(f, k).allFinite() && m.point(f, j).allFinite())
          lateral.push_back((m.point(f, k) - m.point(f, j)).dot(left));
      if (!lateral.empty()) o.pairs.push_back({k, j, detail::median(lateral)});
    }
  }
  return o;
}

/// The least sideways separation of a left/right pair that counts as a vote (m), and the least forward length.
inline constexpr double kMinPairSeparation = 0.02;
inline constexpr double kMinForwardLength = 0.03;

/// A wrong vertical axis (see the top of this file): one mmc::Error naming `where`, the direction found and what was
/// expected. For trajectories in mmc's world frame (Z up), e.g. a .trc as read.
inline void checkVerticalAxis(const MarkerTrajectories& /*trajectories*/, const std::string& where,
                              const BodyOrientation& o) {
  static const char* const kAxes[3] = {"X", "Y", "Z"};
  auto hint = [](int axis, bool negative) {
    if (axis == 1 && !negative) return std::string(": a Y-up (OpenSim) file read as Z-up? (read it as OpenSim's Y-up axes)");
    if (axis == 1 && negative) return std::string(": a Z-up file read as Y-up? (read it as world Z-up axes)");
    return std::string("");
  };
  if (o.up) {
    const Eigen::Vector3d& u = *o.up;
    int axis = 0;
    u.cwiseAbs().maxCoeff(&axis);
    check(u.z() >= 0.5, where, "the body's up direction (feet to head) is (", detail::num(u.x()), ", ",
          detail::num(u.y()), ", ", detail::num(u.z()),
          "), along ", u(axis) < 0 ? "-" : "+", kAxes[axis], ", not +Z", hint(axis, u(axis) < 0),
          " (expected Z up, within 60 degrees)");
  } else {
    int axis = 0;
    o.extent.maxCoeff(&axis);
    check(axis == 2 || o.extent.z() * 1.5 >= o.extent(axis), where, "the body is ", detail::num(o.extent(axis)),
          " m tall along ", kAxes[axis], " but ", detail::num(o.extent.z()), " m along Z (median per-frame extents)", hint(axis, false),
          " (expected Z up)");
  }
}

/// Left and right swapped for the whole trial (see the top of this file): one mmc::Error naming `where`, the
/// widest mirrored pair and the rule. Independent of the frame's axes (up and forward come from the body), so it
/// also serves triangulations in a calibration's own world frame. Trajectories it cannot decide on pass.
inline void checkLeftRight(const MarkerTrajectories& m, const std::string& where, const BodyOrientation& o) {
  if (!o.up || !o.forward || o.forward_length < kMinForwardLength) return;
  int mirrored = 0, counted = 0;
  const BodyOrientation::Pair* widest = nullptr;
  for (const auto& p : o.pairs) {
    if (!(std::abs(p.lateral) > kMinPairSeparation)) continue;
    ++counted;
    if (p.lateral < 0.0) {
      ++mirrored;
      if (!widest || p.lateral < widest->lateral) widest = &p;
    }
  }
  if (counted >= 3 && mirrored >= 0.8 * counted) {
    throw Error(where, str("left and right keypoints swapped for the whole trial? '", m.marker_names[widest->left],
                           "' is ", detail::num(-widest->lateral), " m to the right of '", m.marker_names[widest->right], "' (",
                           mirrored, " of ", counted, " left/right pairs mirrored; left = up x forward, up from the "
                           "feet to the head, forward from the heels to the toes; expected left keypoints on the "
                           "left)"));
  }
}

inline void checkVerticalAxis(const MarkerTrajectories& m, const std::string& where) {
  checkVerticalAxis(m, where, bodyOrientation(m));
}
inline void checkLeftRight(const MarkerTrajectories& m, const std::string& where) {
  checkLeftRight(m, where, bodyOrientation(m));
}

/// checkVerticalAxis() then checkLeftRight(): what a .trc trial of a fit is checked for.
inline void checkMarkerOrientation(const MarkerTrajectories& m, const std::string& where) {
  const BodyOrientation o = bodyOrientation(m);
  checkVerticalAxis(m, where, o);
  checkLeftRight(m, where, o);
}

/// Triangulates (confidence-weighted DLT of the views with a confidence > 0.5, no gate) the sampled frames of `d`
/// (sampledFrames()) for the left/right check: a rough 3D body, before any solver.
inline MarkerTrajectories roughTriangulation(const CameraRig& rig, const Detections& d) {
  const std::vector<const Camera*> cameras = camerasNamed(rig, d.camera_names);
  std::vector<ProjectionMatrix> projections;
  for (const Camera* camera : cameras) projections.push_back(camera->projectionMatrix());
  const std::vector<int> frames = sampledFrames(d);
  MarkerTrajectories markers(static_cast<int>(frames.size()), d.keypoint_names, d.fps);
  std::vector<ViewObservation> point(cameras.size());
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const std::vector<ViewObservation> views = roughViews(cameras, d, frames[i]);
    for (int k = 0; k < d.numKeypoints(); ++k) {
      for (std::size_t c = 0; c < cameras.size(); ++c) point[c] = views[c * d.numKeypoints() + k];
      const TriangulatedPoint p = triangulateDlt(projections.data(), point.data(), static_cast<int>(point.size()));
      if (p.ok()) {
        markers.point(static_cast<int>(i), k) = p.point_in_world;
        markers.pointConfidence(static_cast<int>(i), k) = p.confidence;
      }
    }
  }
  return markers;
}

/// Every pre-solve check of a triangulation or reconstruction (see the top of this file), in this order: the
/// detections' cameras are in the rig, the detections' values, the confidences, the camera count, the rig's scale, the cameras' view of the volume, and the
/// body's left/right (checkLeftRight) on a rough triangulation of a few frames (the vertical axis is not checked:
/// a calibration's world frame need not be Z up). Errors name
/// `names.detections` or `names.calibration`. The rig must hold the detections' cameras (mmc::Error otherwise).
inline InputReport checkTriangulationInput(const CameraRig& rig, const Detections& d, const InputNames& names = {}) {
  InputReport report;
  check(d.values.size() == static_cast<std::size_t>(d.frames) * d.numCameras() * d.numKeypoints() * 3,
        names.detections, "expected frames x cameras x keypoints x 3 = ", d.frames, " x ", d.numCameras(), " x ",
        d.numKeypoints(), " x 3 values, got ", d.values.size());
  for (const std::string& name : d.camera_names)
    check(rig.indexOf(name).has_value(), names.calibration, "no camera '", name, "' (a camera of the detections)");
  check(d.frames >= 1, names.detections, "no frames");
  check(d.numCameras() >= 2, names.detections, d.numCameras(), " camera",
        d.numCameras() == 1 ? " ('" + d.camera_names[0] + "')" : std::string("s"),
        ": triangulation needs at least two cameras");
  checkDetectionValues(d, names.detections);
  checkConfidences(d, names.detections, &report);
  checkCameraCount(d, names.detections);
  checkRigScale(rig, d.camera_names, names.calibration);
  checkCamerasSeeVolume(rig, d, names.calibration);
  checkLeftRight(roughTriangulation(rig, d), names.detections);
  return report;
}

}  // namespace mmc::triangulation
