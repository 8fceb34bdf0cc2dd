// Synthetic subjects: sex, stature and mass, per-scale-group body scales with realistic proportions (ANSUR II
// regressions conditioned on stature and weight, correlated residuals, small left/right asymmetry) and true marker
// placements that differ from the model's by up to a couple of centimetres. Deterministic for a seed.
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/core/subject.hpp>
#include <mmc/kinematics/data.hpp>
#include <mmc/kinematics/forward_kinematics.hpp>
#include <mmc/kinematics/model.hpp>
#include <mmc/synth/anthropometry.hpp>
#include <mmc/synth/anthropometry_data.hpp>
#include <mmc/synth/random.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace mmc::synth {

/// Stature (m) of the unscaled rajagopal_neck model: the generic subject of Rajagopal et al. 2016 (IEEE TBME 63,
/// "170 cm, 75 kg"). Consistent with the model itself: in the default pose on the floor z = 0 its head-top keypoint
/// (Halpe `Head`) is at 1.672 m (the vertex under hair and scalp a few cm higher), and its C7 marker (MOVI
/// `backneck`, 1.471 m) sits at ANSUR II men's mean cervicale height / stature (0.864) of a 1.70 m man.
inline constexpr double kModelStature = 1.70;
/// Mass (kg) of the same generic subject.
inline constexpr double kModelMass = 75.0;

/// The knobs of subject generation.
struct SubjectConfig {
  std::string sex = "random";     ///< "male", "female" or "random"
  double female_fraction = 0.5;   ///< P(female) when sex is random
  double stature = 0.0;           ///< m; 0 = sampled from the sex's ANSUR II distribution within the range
  double stature_min = 1.50;      ///< m
  double stature_max = 1.95;      ///< m
  double mass = 0.0;              ///< kg; 0 = from the ANSUR II weight-on-stature regression, BMI within 17-38
  /// Scale of the individual deviations from the regression (1 = as much as in ANSUR II, whose residuals include
  /// its measurement error; the default keeps the pelvis height, a difference of two large heights, plausible).
  double proportion_variation = 0.7;
  double max_scale_deviation = 0.2;   ///< each scale factor within this fraction of the stature's overall scale
  /// Left/right difference per bilateral group: left x (1 + a), right x (1 - a), a ~ N(0, sd) within +-max. With
  /// the defaults a leg differs from the other by about 0.8 % (7 mm) on average, as leg-length differences in the
  /// general population (a few mm, rarely above 1-2 cm).
  double asymmetry_sd = 0.004;
  double asymmetry_max = 0.012;
  double marker_offset_max = 0.02;    ///< m, largest displacement of a true marker from the model's placement
  /// Markers closer than this to their body's long axis are treated as internal (joint centres): displaced in a
  /// random 3D direction. Others sit on the skin: displaced tangentially (perpendicular to the skin's outward
  /// normal, see detail::skinNormal()). Markers on the feet all sit on the skin.
  double surface_marker_radius = 0.03;
};

/// A generated subject: who (sex, stature m, mass kg) and their body (mmc::Subject: scale factors per scale group,
/// true marker offsets in the body frames before scaling, m), plus the segment measurements drawn (mm, named as
/// anthropometricMeasurements()).
struct SyntheticSubject {
  Sex sex = Sex::Male;
  double stature = kModelStature;
  double mass = kModelMass;
  Subject body;
  std::vector<double> measurements;
  /// Physical displacement of each true marker from the model's placement (m, body frame, after scaling).
  Eigen::Matrix3Xd marker_displacements;
};

namespace detail {

/// How a scale group's three factors (x depth, y along the segment, z width of OpenSim body frames) follow from the
/// measurement ratios (index into anthropometricMeasurements(); -1 = the average of the y and z ratios).
struct GroupMeasures {
  const char* group;  ///< scale group name without the _r / _l suffix
  int x, y, z;
};
inline const std::vector<GroupMeasures>& groupMeasures() {
  // 0 pelvis_height 1 pelvis_width 2 thigh 3 shank 4 ankle_height 5 foot_length 6 foot_breadth 7 trunk_height
  // 8 shoulder_width 9 chest_depth 10 head_height 11 head_length 12 head_breadth 13 upper_arm 14 forearm
  // 15 hand_length 16 hand_breadth
  static const std::vector<GroupMeasures> table = {
      {"pelvis", -1, 0, 1}, {"femur", 2, 2, 2},  {"tibia", 3, 3, 3},    {"talus", 5, 4, 6},   {"calcn", 5, 4, 6},
      {"toes", 5, 4, 6},    {"torso", 9, 7, 8},   {"head", 11, 10, 12}, {"humerus", 13, 13, 13},
      {"forearm", 14, 14, 14}, {"hand", 15, 15, 16}};
  return table;
}

/// Whether a body is part of the foot (the calcaneus and the toes: long axis X, forward, in OpenSim's foot frames;
/// the other bodies' long axis is Y, along the segment).
inline bool isFootBody(const std::string& body_name) {
  return body_name.compare(0, 5, "calcn") == 0 || body_name.compare(0, 4, "toes") == 0;
}

/// Minimum height (m) of a true foot marker above the sole in the model's default (standing) pose: a marker moved
/// along the skin stays on it, above the floor the sole stands on (the marker's radius and the skin under it).
inline constexpr double kMinFootMarkerHeight = 0.005;

/// The outward normal (unit, body frame) of the skin at a marker placed at `placed` (body frame, m, after scaling)
/// on `body`, or zero for an internal marker (a joint centre: closer than `surface_radius` to the long axis). For
/// a body along its Y axis the normal is radial from that axis. The foot is a body along X: on the calcaneus a
/// marker behind the ankle joint centre sits on the back of the heel, whose skin faces backwards (-X: the marker
/// moves up and down and sideways on the heel, not along the foot); the others sit on the top and sides of the
/// foot, radial from the line along X through the metatarsophalangeal joint (the toes' origin); on the toes,
/// radial from the toes' X axis.
inline Eigen::Vector3d skinNormal(const kinematics::Model<double>& model, int body, const Eigen::Vector3d& placed,
                                  const Eigen::Vector3d& scale, double surface_radius) {
  const std::string& name = model.bodyName(body);
  if (!isFootBody(name)) {
    const Eigen::Vector3d radial(placed.x(), 0.0, placed.z());
    return radial.norm() >= surface_radius ? Eigen::Vector3d(radial.normalized()) : Eigen::Vector3d::Zero();
  }
  Eigen::Vector3d axis_point = Eigen::Vector3d::Zero();  // a point of the long axis, body frame, after scaling
  if (name.compare(0, 5, "calcn") == 0) {
    // The ankle joint centre (the talus origin) in the calcaneus frame: the inverse of the subtalar placement.
    const kinematics::Transform<double>& talus_from_calcn = model.joint(body).parent_from_joint;
    const Eigen::Vector3d ankle = -(talus_from_calcn.R.transpose() * talus_from_calcn.t);
    if (placed.x() < ankle.cwiseProduct(scale).x()) return -Eigen::Vector3d::UnitX();
    for (int child = body + 1; child < model.numBodies(); ++child) {
      if (model.joint(child).parent == body && model.bodyName(child).compare(0, 4, "toes") == 0) {
        axis_point = model.joint(child).parent_from_joint.t.cwiseProduct(scale);
        break;
      }
    }
  }
  const Eigen::Vector3d radial(0.0, placed.y() - axis_point.y(), placed.z() - axis_point.z());
  return radial.norm() > 1e-9 ? Eigen::Vector3d(radial.normalized()) : Eigen::Vector3d::UnitY();
}

}  // namespace detail

/// Generates a subject for `model` (its scale groups and markers) from `seed`. Sex, stature and mass as configured
/// or drawn; measurements = the sex's ANSUR II regression at that stature and weight plus correlated residuals
/// (times proportion_variation); each scale factor = measurement / the same measurement predicted for the model's
/// generic man (1.70 m, 75 kg), clamped to max_scale_deviation around stature / 1.70; groups the table does not
/// know scale uniformly by stature / 1.70. Bilateral groups (names ending _r / _l) get a left/right asymmetry.
/// True marker offsets: the model's plus a displacement of uniform random length up to marker_offset_max (m,
/// physical), tangential to the skin for surface markers (detail::skinNormal()); a foot marker is drawn again until
/// it lies kMinFootMarkerHeight above the sole in the standing pose. Every part draws from its own named stream, so
/// e.g. a marker's displacement does not depend on which other markers the set has.
inline SyntheticSubject generateSubject(const kinematics::Model<double>& model, const SubjectConfig& config,
                                        std::uint64_t seed) {
  const std::string where = "generateSubject";
  check(config.stature_min > 0.0 && config.stature_max >= config.stature_min, where,
        "expected 0 < stature_min <= stature_max, got ", config.stature_min, ", ", config.stature_max);
  SyntheticSubject s;
  Random random(streamSeed(seed, "subject"));
  const bool drawn_female = random.bernoulli(config.female_fraction);  // drawn always: the later draws stay put
  if (config.sex == "male")
    s.sex = Sex::Male;
  else if (config.sex == "female")
    s.sex = Sex::Female;
  else if (config.sex == "random")
    s.sex = drawn_female ? Sex::Female : Sex::Male;
  else
    throw Error(where, str("sex: expected male, female or random, got '", config.sex, "'"));
  const AnthropometricRegression& r = ansurRegressions()[static_cast<int>(s.sex)];
  const double stature_draw = random.truncatedNormal(r.stature_mean, r.stature_sd, config.stature_min * 1000.0,
                                                     config.stature_max * 1000.0);
  s.stature = config.stature > 0.0 ? config.stature : stature_draw / 1000.0;
  check(s.stature >= 1.0 && s.stature <= 2.3, where, "stature ", s.stature, " m is outside 1.0-2.3 m");
  const double stature_mm = s.stature * 1000.0;
  const double height2 = s.stature * s.stature;
  const double weight_draw = random.truncatedNormal(r.weight_intercept + r.weight_slope * stature_mm, r.weight_sd,
                                                    17.0 * height2, 38.0 * height2);
  s.mass = config.mass > 0.0 ? config.mass : weight_draw;
  check(s.mass > 20.0 && s.mass < 250.0, where, "mass ", s.mass, " kg is outside 20-250 kg");

  const int k = static_cast<int>(anthropometricMeasurements().size());
  Eigen::VectorXd z(k);
  for (int i = 0; i < k; ++i) z[i] = random.normal();
  const Eigen::VectorXd measured =
      r.predict(stature_mm, s.mass) + config.proportion_variation * (r.residual_cholesky * z);
  const Eigen::VectorXd reference = ansurRegressions()[0].predict(kModelStature * 1000.0, kModelMass);
  s.measurements.assign(measured.data(), measured.data() + k);

  const double overall = s.stature / kModelStature;
  const double lo = overall * (1.0 - config.max_scale_deviation), hi = overall * (1.0 + config.max_scale_deviation);
  std::vector<std::string> groups;
  for (int g = 0; g < model.numScaleGroups(); ++g) groups.push_back(model.scaleGroupName(g));
  std::vector<std::string> markers;
  for (int m = 0; m < model.numMarkers(); ++m) markers.push_back(model.marker(m).name);
  s.body = Subject(groups, markers);
  for (int g = 0; g < model.numScaleGroups(); ++g) {
    std::string name = groups[g];
    double side = 0.0;  // +1 left, -1 right
    if (name.size() > 2 && name.compare(name.size() - 2, 2, "_l") == 0) side = 1.0;
    if (name.size() > 2 && name.compare(name.size() - 2, 2, "_r") == 0) side = -1.0;
    const std::string base = side != 0.0 ? name.substr(0, name.size() - 2) : name;
    Eigen::Vector3d scale = Eigen::Vector3d::Constant(overall);
    for (const detail::GroupMeasures& gm : detail::groupMeasures()) {
      if (base != gm.group) continue;
      auto ratio = [&](int i) { return measured[i] / reference[i]; };
      const double y = ratio(gm.y), zz = ratio(gm.z);
      scale = Eigen::Vector3d(gm.x >= 0 ? ratio(gm.x) : 0.5 * (y + zz), y, zz);
    }
    for (int a = 0; a < 3; ++a) scale[a] = std::clamp(scale[a], lo, hi);
    if (side != 0.0) {
      // The same draw for both sides of a pair (stream named by the base), opposite signs.
      Random pair(streamSeed(seed, "asymmetry/" + base));
      const double asymmetry = pair.truncatedNormal(0.0, config.asymmetry_sd, -config.asymmetry_max, config.asymmetry_max);
      scale *= 1.0 + side * asymmetry;
    }
    s.body.group_scales.col(g) = scale;
  }

  s.marker_displacements = Eigen::Matrix3Xd::Zero(3, model.numMarkers());
  kinematics::Data<double> standing(model);  // the default pose, on the floor z = 0 (unscaled)
  {
    const Eigen::VectorXd q = model.defaultCoordinates();
    kinematics::forwardKinematics(model, standing, q.data());
  }
  for (int m = 0; m < model.numMarkers(); ++m) {
    const kinematics::Marker<double>& marker = model.marker(m);
    Random stream(streamSeed(seed, "marker/" + marker.name));
    const int g = model.scaleGroup(marker.body);
    const Eigen::Vector3d scale = g >= 0 ? Eigen::Vector3d(s.body.group_scales.col(g)) : Eigen::Vector3d::Ones();
    const Eigen::Vector3d placed = marker.offset.cwiseProduct(scale);  // physical position in the body frame
    const Eigen::Vector3d n = detail::skinNormal(model, marker.body, placed, scale, config.surface_marker_radius);
    const auto& body_pose = standing.world_from_body[marker.body];
    auto standingHeight = [&](const Eigen::Vector3d& offset) { return (body_pose.R * offset + body_pose.t).z(); };
    // A foot marker must stay above the sole (unless the model's own placement is not).
    const bool above_sole = detail::isFootBody(model.bodyName(marker.body)) &&
                            standingHeight(marker.offset) >= detail::kMinFootMarkerHeight;
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    for (int attempt = 0; attempt < 100; ++attempt) {
      Eigen::Vector3d direction;
      stream.normals(direction.data(), 3);
      const double u = stream.uniform();
      double length;
      if (n.squaredNorm() > 0.0) {
        direction -= direction.dot(n) * n;
        length = config.marker_offset_max * std::sqrt(u);  // uniform over a disc on the skin
      } else {
        length = config.marker_offset_max * std::cbrt(u);  // uniform in a ball
      }
      const double norm = direction.norm();
      d = norm > 1e-12 ? Eigen::Vector3d(direction / norm * length) : Eigen::Vector3d::Zero();
      if (!above_sole || standingHeight(marker.offset + d.cwiseQuotient(scale)) >= detail::kMinFootMarkerHeight) break;
      d.setZero();  // no displacement if no draw stays above the sole
    }
    s.marker_displacements.col(m) = d;
    s.body.marker_offsets.col(m) = marker.offset + d.cwiseQuotient(scale);
  }
  s.body.validate();
  return s;
}

}  // namespace mmc::synth
