// The feet of a synthetic walk on the floor: the three contact points of each foot (heel, ball, toe tip) on the
// model's bodies, and the corrections of the gait pattern that keep a planted foot planted: its heading (hip
// rotation), the toes flat while the heel rises (mtp extension), and the loop between the two feet closed in double
// support (trailing leg). Points come from kinematics::forwardKinematics; world frame Z up, metres.
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/kinematics.hpp>
#include <mmc/synth/gait_config.hpp>
#include <mmc/synth/gait_cycle.hpp>
#include <mmc/synth/gait_pattern.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace mmc::synth {

namespace detail {

/// Length (m, before scaling) from the metatarsophalangeal joint (the toes' origin) to the toe-tip contact point,
/// along the toes' long axis: under the pad of the hallux, which the BODY_25 / Halpe BigToe keypoint of this model
/// (0.065 m ahead of the joint) sits over.
inline constexpr double kToeTipLength = 0.06;

/// The three contact points of each foot, all on the floor in the model's default pose: the heel (under the
/// calcaneus origin) and the ball of the foot (under the metatarsophalangeal joint, the toes' origin) on the
/// calcaneus, and the toe tip (kToeTipLength ahead of the joint) on the toes. Offsets in their body's frame before
/// scaling.
struct FootGeometry {
  static constexpr int kHeel = 0, kBall = 1, kTip = 2, kPoints = 3;
  std::array<int, 2> calcn = {-1, -1};
  std::array<int, 2> toes = {-1, -1};
  std::array<std::array<Eigen::Vector3d, kPoints>, 2> offset;  ///< [side][heel, ball, tip]
  std::array<int, 2> mtp = {-1, -1};  ///< the mtp_angle coordinates
  /// Turn of the toes' long axis about the foot's transverse axis per radian of mtp_angle (the joint axis is
  /// oblique: 0.81 in the Rajagopal model).
  std::array<double, 2> toe_pitch_per_radian = {1.0, 1.0};
  /// Largest toe extension (rad): 95 % of mtp_angle's range in that sense.
  std::array<double, 2> max_toe_extension = {0.5, 0.5};

  explicit FootGeometry(const kinematics::Model<double>& model) {
    kinematics::Data<double> data(model);
    const Eigen::VectorXd q = model.defaultCoordinates();
    kinematics::forwardKinematics(model, data, q.data());
    for (int side = 0; side < 2; ++side) {
      const std::string suffix = side == 0 ? "_r" : "_l";
      calcn[side] = model.findBody("calcn" + suffix);
      toes[side] = model.findBody("toes" + suffix);
      check(calcn[side] >= 0 && toes[side] >= 0, "FootGeometry", "the model has no calcn", suffix, " or toes", suffix,
            " body");
      const auto& heel_pose = data.world_from_body[calcn[side]];
      const auto& toes_pose = data.world_from_body[toes[side]];
      Eigen::Vector3d heel = heel_pose.t, ball = toes_pose.t, tip = toes_pose.t + kToeTipLength * toes_pose.R.col(0);
      // The default pose stands on the floor z = 0 (pelvis_ty default): the lowest sole point.
      heel.z() = ball.z() = tip.z() = 0.0;
      offset[side][kHeel] = heel_pose.R.transpose() * (heel - heel_pose.t);
      offset[side][kBall] = heel_pose.R.transpose() * (ball - heel_pose.t);
      offset[side][kTip] = toes_pose.R.transpose() * (tip - toes_pose.t);
      mtp[side] = model.findCoordinate("mtp_angle" + suffix);
      const kinematics::Joint<double>& joint = model.joint(toes[side]);
      check(mtp[side] >= 0 && joint.type == kinematics::JointType::Revolute && joint.coordinate == mtp[side],
            "FootGeometry", "expected toes", suffix, " on a revolute joint driven by mtp_angle", suffix);
      toe_pitch_per_radian[side] = std::max(0.1, std::abs((joint.parent_from_joint.R * joint.axis).z()));
      const double lower = model.coordinate(mtp[side]).lower;
      max_toe_extension[side] = std::isfinite(lower) && lower < 0.0 ? -0.95 * lower : 0.5;
    }
  }
  int body(int side, int point) const { return point == kTip ? toes[side] : calcn[side]; }
  /// The contact points (world frame) after forwardKinematics() filled `data`.
  std::array<std::array<Eigen::Vector3d, kPoints>, 2> points(const kinematics::Data<double>& data) const {
    std::array<std::array<Eigen::Vector3d, kPoints>, 2> c;
    for (int side = 0; side < 2; ++side) {
      for (int k = 0; k < kPoints; ++k) {
        const int b = body(side, k);
        c[side][k] = data.world_from_body[b].R * offset[side][k].cwiseProduct(data.body_scale[b]) + data.world_from_body[b].t;
      }
    }
    return c;
  }
};
/// [side][heel, ball, tip] contact points, world frame.
using FootPoints = std::array<std::array<Eigen::Vector3d, FootGeometry::kPoints>, 2>;
/// The lowest of a foot's contact points (index).
inline int lowestPoint(const std::array<Eigen::Vector3d, FootGeometry::kPoints>& c) {
  int best = 0;
  for (int k = 1; k < FootGeometry::kPoints; ++k)
    if (c[k].z() < c[best].z()) best = k;
  return best;
}

/// The heading (yaw about +Z, rad) of each foot's calcaneus long axis at time t, for the pattern's angles.
inline std::array<double, 2> footYaw(const kinematics::Model<double>& model, kinematics::Data<double>& data,
                                     const FootGeometry& feet, const double* group_scales, const GaitPattern& pattern,
                                     double t, Eigen::VectorXd& q) {
  pattern.coordinates(t, q.data(), false);
  kinematics::forwardKinematics(model, data, q.data(), group_scales);
  std::array<double, 2> yaw;
  for (int side = 0; side < 2; ++side) {
    const Eigen::Vector3d x = data.world_from_body[feet.calcn[side]].R.col(0);
    yaw[side] = std::atan2(x.y(), x.x());
  }
  return yaw;
}

/// The hip-rotation correction that keeps a planted foot's heading constant: the measured cycle's foot turns by a
/// few degrees about the vertical during stance (a rigid model foot on curves from another body), which would spin
/// the foot about its contact point on the floor. Over each side's stance (by its phase: in from heel strike over
/// 12 % of the cycle, out from toe off over 10 %) the hip rotation is changed by (mean stance heading - heading) /
/// (d heading / d hip rotation), two fixed-point rounds on 128 phase samples.
inline std::array<PhaseTable, 2> stanceYawCorrection(const kinematics::Model<double>& model, const FootGeometry& feet,
                                                     const double* group_scales, const GaitCycle& cycle,
                                                     const GaitParameters& parameters, const GaitConfig& config,
                                                     PatternKnobs knobs) {
  constexpr int kSamples = 128;
  kinematics::Data<double> data(model);
  Eigen::VectorXd q(model.numCoordinates());
  std::array<PhaseTable, 2> correction;
  for (int side = 0; side < 2; ++side) correction[side].values.assign(kSamples, 0.0);
  for (int round = 0; round < 2; ++round) {
    knobs.hip_rotation_correction = correction;
    const GaitPattern pattern(model, cycle, parameters, config, knobs);
    const double T = pattern.period(), stance = pattern.toeOffPhase();
    PatternKnobs nudged = knobs;
    constexpr double kNudge = 0.01;
    for (int side = 0; side < 2; ++side) {
      nudged.hip_rotation_correction[side].values.assign(kSamples, 0.0);
      for (int k = 0; k < kSamples; ++k) nudged.hip_rotation_correction[side].values[k] = correction[side].values[k] + kNudge;
    }
    const GaitPattern nudged_pattern(model, cycle, parameters, config, nudged);
    for (int side = 0; side < 2; ++side) {
      std::vector<double> yaw(kSamples), gain(kSamples), weight(kSamples);
      double sum = 0.0, sum_weight = 0.0;
      for (int k = 0; k < kSamples; ++k) {
        const double phase = static_cast<double>(k) / kSamples;
        const double t = (phase + (side == 1 ? 0.5 : 0.0)) * T;
        yaw[k] = footYaw(model, data, feet, group_scales, pattern, t, q)[side];
        const double yaw_nudged = footYaw(model, data, feet, group_scales, nudged_pattern, t, q)[side];
        gain[k] = (yaw_nudged - yaw[k]) / kNudge;
        weight[k] = smoothstep(phase / 0.12) * (1.0 - smoothstep((phase - stance) / 0.10));
        if (phase >= 0.12 && phase <= stance) {
          sum += yaw[k];
          sum_weight += 1.0;
        }
      }
      const double mean = sum_weight > 0.0 ? sum / sum_weight : 0.0;
      for (int k = 0; k < kSamples; ++k) {
        const double g = std::abs(gain[k]) > 0.2 ? gain[k] : (gain[k] >= 0.0 ? 0.2 : -0.2);
        correction[side].values[k] += weight[k] * (mean - yaw[k]) / g;
      }
    }
  }
  return correction;
}

/// Early swing (cycles after toe off) over which the swing foot is kept kLiftOffMargin (m) above the floor.
inline constexpr double kLiftOffWindow = 0.12, kLiftOffMargin = 0.002;

/// Heel-rise angle (rad) of a foot after forwardKinematics(): the pitch of its calcaneus long axis below the
/// horizontal (0 standing in the default pose, > 0 with the heel up).
inline double heelRise(const kinematics::Data<double>& data, int calcn) {
  return -std::asin(std::clamp(data.world_from_body[calcn].R(2, 0), -1.0, 1.0));
}

/// Largest toe extension in stance (rad of mtp_angle; 15 deg of toe pitch with the Rajagopal model's oblique axis).
inline constexpr double kMaxStanceToeExtension = 18.0 * kTwoPi / 360.0;
/// Time after toe off (cycles) over which the toes are kept flat, then the extension is faded out.
inline constexpr double kToeExtensionHold = 0.08, kToeExtensionFade = 0.10;

/// The toe extension (rad) that keeps the toes flat on the floor for a heel rise `heel_rise` (rad) at `phase`
/// (toe off at `toe_off`): heel rise / the joint's toe pitch per radian, at most kMaxStanceToeExtension in stance,
/// rising to the joint's range over the first 0.03 cycles after toe off, and faded out after kToeExtensionHold.
inline double flatToeExtension(const FootGeometry& feet, int side, double heel_rise, double phase, double toe_off) {
  const double after = phase - toe_off;
  const double cap = kMaxStanceToeExtension +
                     (feet.max_toe_extension[side] - kMaxStanceToeExtension) * smoothstep(after / 0.03);
  const double fade = 1.0 - smoothstep((after - kToeExtensionHold) / kToeExtensionFade);
  return std::clamp(heel_rise / feet.toe_pitch_per_radian[side], 0.0, std::max(cap, 0.0)) * fade;
}

/// The toe extension over late stance and early swing that keeps the toes flat on the floor while the heel rises
/// (the foot rolls over the metatarsal heads, the ball contact point, with the metatarsophalangeal joints
/// extending), up to kMaxStanceToeExtension in stance, beyond which the foot rolls on over the toe tip; after toe
/// off the toes stay flat while the foot lifts off (flatToeExtension()), then the swing profile swingToeExtension()
/// takes over. By each side's phase from 0.2 cycles (256 samples); the double-support correction refines it from
/// the contralateral heel strike on. A rigid foot rolling over the ball instead would push the toes into the floor
/// (2-4 cm at toe off), one rolling over the toe tip from heel off would lift the pelvis in late stance.
inline std::array<PhaseTable, 2> stanceToeExtension(const kinematics::Model<double>& model, const FootGeometry& feet,
                                                    const double* group_scales, const GaitCycle& cycle,
                                                    const GaitParameters& parameters, const GaitConfig& config,
                                                    PatternKnobs knobs) {
  constexpr int kSamples = 256;
  for (int side = 0; side < 2; ++side) knobs.toe_extension[side].values.clear();
  const GaitPattern pattern(model, cycle, parameters, config, knobs);
  const double T = pattern.period(), toe_off = pattern.toeOffPhase();
  kinematics::Data<double> data(model);
  Eigen::VectorXd q(model.numCoordinates());
  std::array<PhaseTable, 2> extension;
  for (int side = 0; side < 2; ++side) {
    std::vector<double>& values = extension[side].values;
    values.assign(kSamples, 0.0);
    for (int k = 0; k < kSamples; ++k) {
      const double phase = static_cast<double>(k) / kSamples;
      if (phase < 0.2 || phase > toe_off + kToeExtensionHold + kToeExtensionFade) continue;
      pattern.coordinates((phase + (side == 1 ? 0.5 : 0.0)) * T, q.data(), false);
      kinematics::forwardKinematics(model, data, q.data(), group_scales);
      values[k] = flatToeExtension(feet, side, heelRise(data, feet.calcn[side]), phase, toe_off);
    }
  }
  return extension;
}

/// The trailing-leg correction that keeps both feet planted in double support. With the leading foot planted, the
/// trailing foot's planted point moves by how far the measured angles (from another body, with a rigid foot) fail
/// to close the loop between the two feet: a few cm forward over pre-swing. Over each side's pre-swing (by its
/// phase: from the contralateral heel strike at `contralateral_strike[side]` to toe off) its hip flexion and
/// adduction, knee and ankle angles are changed so that the vector from the leading foot's contact point to the
/// trailing foot's stays what it was at the strike (damped least squares, minimum-norm steps: the trailing leg is
/// nearly straight there, so hip and knee alone cannot lengthen it; 256 phase samples); after toe off the change
/// fades out over 10 % of the cycle.
inline void doubleSupportCorrection(const kinematics::Model<double>& model, const FootGeometry& feet,
                                    const double* group_scales, const GaitCycle& cycle,
                                    const GaitParameters& parameters, const GaitConfig& config,
                                    const std::array<double, 2>& contralateral_strike, PatternKnobs& knobs) {
  constexpr int kSamples = 256;
  kinematics::Data<double> data(model);
  Eigen::VectorXd q(model.numCoordinates());
  for (int side = 0; side < 2; ++side) {
    knobs.hip_flexion_correction[side].values.assign(kSamples, 0.0);
    knobs.knee_correction[side].values.assign(kSamples, 0.0);
    knobs.ankle_correction[side].values.assign(kSamples, 0.0);
    knobs.hip_adduction_correction[side].values.assign(kSamples, 0.0);
  }
  const GaitPattern nominal(model, cycle, parameters, config, knobs);
  const double T = nominal.period(), toe_off = nominal.toeOffPhase(), hold = 0.08, fade = 0.12;
  auto contacts = [&](const double* coordinates) {
    kinematics::forwardKinematics(model, data, coordinates, group_scales);
    return feet.points(data);
  };
  for (int side = 0; side < 2; ++side) {
    const int other = 1 - side;
    const double offset = side == 1 ? 0.5 : 0.0;
    const double a = contralateral_strike[side];
    if (!(a > 0.3 && a < toe_off)) continue;
    const std::string suffix = side == 0 ? "_r" : "_l";
    const int joints[4] = {model.findCoordinate("hip_flexion" + suffix), model.findCoordinate("knee_angle" + suffix),
                           model.findCoordinate("ankle_angle" + suffix), model.findCoordinate("hip_adduction" + suffix)};
    // Contact points at the contralateral strike: the leading foot's lowest point (where it lands), the trailing
    // foot's lower forefoot point (it rolls over the ball, then the toe tip, in pre-swing). When either foot rolls
    // onto another point, as the walker plants it, the new pair is kept where it is (on the floor).
    nominal.coordinates((a + offset) * T, q.data(), false);
    const auto c0 = contacts(q.data());
    int lead = lowestPoint(c0[other]);
    auto forefoot = [](const std::array<Eigen::Vector3d, FootGeometry::kPoints>& c) {
      return c[FootGeometry::kBall].z() <= c[FootGeometry::kTip].z() ? FootGeometry::kBall : FootGeometry::kTip;
    };
    int trail = forefoot(c0[side]);
    // Both points on the floor (as the walker plants them), the horizontal vector between them kept.
    Eigen::Vector3d target = c0[side][trail] - c0[other][lead];
    target.z() = 0.0;
    // The toe extension follows the corrected heel rise (one sample behind; see stanceToeExtension()).
    std::vector<double>& extension = knobs.toe_extension[side].values;
    if (extension.size() != static_cast<std::size_t>(kSamples)) extension.assign(kSamples, 0.0);
    double toe_extension = extension[std::min(kSamples - 1, static_cast<int>(a * kSamples))];
    Eigen::Vector4d delta = Eigen::Vector4d::Zero();  // hip flexion, knee, ankle, hip adduction
    std::array<std::vector<double>, 4> table;
    for (auto& t : table) t.assign(kSamples, 0.0);
    int last = -1;
    for (int k = 0; k < kSamples; ++k) {
      const double phase = static_cast<double>(k) / kSamples;
      if (phase <= a || phase > toe_off) continue;
      nominal.coordinates((phase + offset) * T, q.data(), false);
      q[feet.mtp[side]] = -toe_extension;
      const Eigen::VectorXd base = q;
      auto residual = [&](const Eigen::Vector4d& d) {
        for (int j = 0; j < 4; ++j) q[joints[j]] = base[joints[j]] + d[j];
        const auto c = contacts(q.data());
        return Eigen::Vector3d(c[side][trail] - c[other][lead] - target);
      };
      for (int iteration = 0; iteration < 3; ++iteration) {
        const Eigen::Vector3d r = residual(delta);
        if (r.norm() < 1e-5) break;
        constexpr double kStep = 1e-4, kDamping = 1e-4;
        Eigen::Matrix<double, 3, 4> J;
        for (int j = 0; j < 4; ++j) {
          Eigen::Vector4d d = delta;
          d[j] += kStep;
          J.col(j) = (residual(d) - r) / kStep;
        }
        const Eigen::Matrix3d JJt = J * J.transpose() + kDamping * Eigen::Matrix3d::Identity();
        delta += -J.transpose() * JJt.ldlt().solve(r);
        delta = delta.cwiseMax(-0.35).cwiseMin(0.35);
      }
      for (int j = 0; j < 4; ++j) table[j][k] = delta[j];
      last = k;
      residual(delta);  // forward kinematics at the final delta: `data` holds its contact points
      const auto c = feet.points(data);
      toe_extension = extension[k] = flatToeExtension(feet, side, heelRise(data, feet.calcn[side]), phase, toe_off);
      const int next_lead = lowestPoint(c[other]), next_trail = forefoot(c[side]);
      if (next_lead != lead || next_trail != trail) {
        lead = next_lead;
        trail = next_trail;
        target = c[side][trail] - c[other][lead];
        target.z() = 0.0;
      }
    }
    if (last < 0) continue;
    // After toe off: held while the knee flexion of early swing lifts the foot (without it the toe tip would sink
    // back into the floor), then faded out.
    // Lift-off: where the swing foot's lowest point would still come within kLiftOffMargin of the floor (the stance
    // foot's lowest point) in early swing, more knee flexion (the largest needed over early swing, in over the
    // first 0.02 cycles after toe off, out over 0.08 cycles after the last sample that needs it).
    double lift = 0.0, lift_until = toe_off;
    for (int k = last + 1; k < kSamples; ++k) {
      const double phase = static_cast<double>(k) / kSamples;
      if (phase > toe_off + std::max(hold + fade, kToeExtensionHold + kToeExtensionFade)) break;
      const double w = 1.0 - smoothstep((phase - toe_off - hold) / fade);
      for (int j = 0; j < 4; ++j) table[j][k] = w * table[j][last];
      nominal.coordinates((phase + offset) * T, q.data(), false);
      for (int j = 0; j < 4; ++j) q[joints[j]] += table[j][k];
      kinematics::forwardKinematics(model, data, q.data(), group_scales);
      extension[k] = flatToeExtension(feet, side, heelRise(data, feet.calcn[side]), phase, toe_off);
      if (phase > toe_off + kLiftOffWindow) continue;
      q[feet.mtp[side]] = -std::max(extension[k], swingToeExtension(fractional(nominal.warped(phase)),
                                                                    cycle.toe_off_phase));
      auto height = [&](double knee) {
        const double saved = q[joints[1]];
        q[joints[1]] += knee;
        const auto c = contacts(q.data());
        q[joints[1]] = saved;
        return c[side][lowestPoint(c[side])].z() - c[other][lowestPoint(c[other])].z() - kLiftOffMargin;
      };
      double knee = 0.0, h = height(knee);
      for (int iteration = 0; iteration < 4 && h < 0.0; ++iteration) {
        constexpr double kStep = 1e-3;
        const double slope = (height(knee + kStep) - h) / kStep;
        if (!(slope > 1e-3)) break;
        knee = std::min(0.5, knee - h / slope);
        h = height(knee);
      }
      if (knee > 0.0) {
        lift = std::max(lift, knee);
        lift_until = phase;
      }
    }
    if (lift > 0.0) {
      for (int k = last + 1; k < kSamples; ++k) {
        const double phase = static_cast<double>(k) / kSamples;
        if (phase > lift_until + 0.08) break;
        table[1][k] += lift * smoothstep((phase - toe_off) / 0.02) * (1.0 - smoothstep((phase - lift_until) / 0.08));
      }
    }
    knobs.hip_flexion_correction[side].values = table[0];
    knobs.knee_correction[side].values = table[1];
    knobs.ankle_correction[side].values = table[2];
    knobs.hip_adduction_correction[side].values = table[3];
  }
}

}  // namespace detail

/// The floor contact points of the feet that the walk plants (see detail::FootGeometry): heel (under the calcaneus
/// origin), ball (under the metatarsophalangeal joint) and toe tip of each foot, world frame (m), for coordinates q.
class FootContacts {
 public:
  explicit FootContacts(const kinematics::Model<double>& model) : model_(model), feet_(model), data_(model) {}
  /// [side][0 heel, 1 ball, 2 toe tip] for coordinates q (model.numCoordinates()) and group scales (nullptr:
  /// unscaled).
  detail::FootPoints operator()(const double* q, const double* group_scales = nullptr) {
    kinematics::forwardKinematics(model_, data_, q, group_scales);
    return feet_.points(data_);
  }

 private:
  const kinematics::Model<double>& model_;
  detail::FootGeometry feet_;
  kinematics::Data<double> data_;
};

}  // namespace mmc::synth
