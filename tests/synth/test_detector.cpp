// Tests of the synthetic 2D detector (synth/observations.hpp): the keypoint bias on the body and the aim points,
// the temporally correlated (AR(1)) pixel error, the confidence that falls with the error, and the presets.
#include <mmc/camera/valid_projection.hpp>
#include <mmc/io/load_model.hpp>
#include <mmc/io/model_files.hpp>
#include <mmc/synth/config_toml.hpp>
#include <mmc/synth/observations.hpp>
#include <mmc/synth/rig.hpp>
#include <mmc/synth/world.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

namespace {

const std::string kRoot = std::string(MMC_SOURCE_DIR) + "/";

const mmc::synth::KeypointSetModel& movi87() {
  static const mmc::synth::KeypointSetModel m = [] {
    mmc::synth::KeypointSetModel set;
    set.name = "movi87";
    set.model_file = "rajagopal_neck/rajagopal_neck.urdf";
    set.marker_set_file = "rajagopal_neck/markers_movi87.toml";
    set.keypoints = mmc::io::readKeypointSet(kRoot + "models/keypoints/movi87.toml");
    set.model = mmc::io::loadModel(kRoot + "models/" + set.model_file, kRoot + "models/" + set.marker_set_file);
    return set;
  }();
  return m;
}

/// A short session whose detections hold only the detector's error: no second person, outliers, swaps or dropouts.
mmc::synth::SessionConfig plainConfig(const mmc::synth::ObservationConfig& detector, double duration = 3.0) {
  mmc::synth::SessionConfig config;
  config.seed = 11;
  config.duration = duration;
  config.second_person.enabled = false;
  config.observations = detector;
  config.observations.outlier_probability = 0.0;
  config.observations.left_right_swap_probability = 0.0;
  config.observations.dropout_probability = 0.0;
  return config;
}

/// Per camera and keypoint, the pixel error of every frame (detection minus the projection of the aim point; NaN
/// where not detected or occluded), flattened as [camera][keypoint][frame][axis].
struct PixelErrors {
  int frames = 0, cameras = 0, keypoints = 0;
  std::vector<double> e;
  double at(int c, int k, int f, int axis) const {
    return e[((static_cast<std::size_t>(c) * keypoints + k) * frames + f) * 2 + axis];
  }
};

PixelErrors pixelErrors(const mmc::synth::SyntheticSession& session) {
  const auto& o = session.sets[0].observations;
  PixelErrors r;
  r.frames = o.subject.frames;
  r.cameras = o.subject.numCameras();
  r.keypoints = o.subject.numKeypoints();
  r.e.assign(static_cast<std::size_t>(r.frames) * r.cameras * r.keypoints * 2, std::nan(""));
  for (int c = 0; c < r.cameras; ++c)
    for (int k = 0; k < r.keypoints; ++k)
      for (int f = 0; f < r.frames; ++f) {
        if (o.occluded[(static_cast<std::size_t>(f) * r.cameras + c) * r.keypoints + k]) continue;
        if (!(o.subject.confidence(f, c, k) > 0.0)) continue;
        Eigen::Vector2d uv;
        if (!mmc::synth::projectIntoImage(session.rig[c], o.aim.point(f, k), uv)) continue;
        const std::size_t i = ((static_cast<std::size_t>(c) * r.keypoints + k) * r.frames + f) * 2;
        r.e[i] = o.subject.u(f, c, k) - uv.x();
        r.e[i + 1] = o.subject.v(f, c, k) - uv.y();
      }
  return r;
}

/// The correlation of the pixel error with itself `lag` frames later, pooled over cameras, keypoints and axes
/// (pairs where both ends are detected and visible), and the error's sd.
void autocorrelation(const PixelErrors& p, int lag, double& correlation, double& sd) {
  double sxy = 0, sxx = 0, syy = 0;
  long n = 0;
  for (int c = 0; c < p.cameras; ++c)
    for (int k = 0; k < p.keypoints; ++k)
      for (int axis = 0; axis < 2; ++axis)
        for (int f = 0; f + lag < p.frames; ++f) {
          const double x = p.at(c, k, f, axis), y = p.at(c, k, f + lag, axis);
          if (!std::isfinite(x) || !std::isfinite(y)) continue;
          sxy += x * y;
          sxx += x * x;
          syy += y * y;
          ++n;
        }
  ASSERT_GT(n, 10000);
  correlation = sxy / std::sqrt(sxx * syy);
  sd = std::sqrt(0.5 * (sxx + syy) / static_cast<double>(n));
}

TEST(SynthDetector, DefaultsAreTheCorrelatedPresetAndTheIndependentOneIsTheFirstDetector) {
  const mmc::synth::ObservationConfig d;
  EXPECT_EQ(d.correlated_noise_px, 2.0);
  EXPECT_EQ(d.noise_correlation_time, 0.2);
  EXPECT_EQ(d.noise_scale, 1.0);
  EXPECT_EQ(d.keypoint_bias_min, 0.01);
  EXPECT_EQ(d.keypoint_bias_max, 0.03);
  EXPECT_EQ(d.confidence_error_scale, 8.0);
  const mmc::synth::ObservationConfig i = mmc::synth::detectorPreset("independent");
  EXPECT_EQ(i.noise_scale, 2.0);
  EXPECT_EQ(i.noise_dof, 4.0);
  EXPECT_EQ(i.correlated_noise_px, 0.0);
  EXPECT_EQ(i.keypoint_bias_max, 0.0);
  EXPECT_EQ(i.confidence_error_scale, 0.0);
  EXPECT_EQ(mmc::synth::sessionConfigToml([] {
              mmc::synth::SessionConfig c;
              c.observations = mmc::synth::detectorPreset("correlated");
              return c;
            }()),
            mmc::synth::sessionConfigToml(mmc::synth::SessionConfig{}));
  EXPECT_THROW(mmc::synth::detectorPreset("perfect"), mmc::Error);
}

TEST(SynthDetector, AimPointsAreTheTrueKeypointsMovedByAFixedBiasOnTheirBody) {
  mmc::synth::ObservationConfig exact;  // bias only: no pixel error
  exact.noise_scale = 0.0;
  exact.correlated_noise_px = 0.0;
  const auto session = mmc::synth::generateSession(plainConfig(exact, 1.0), {movi87()});
  const auto& o = session.sets[0].observations;
  const auto& model = movi87().model;
  const int K = o.subject.numKeypoints();
  ASSERT_EQ(o.keypoint_bias.cols(), K);
  double sum = 0.0;
  int with_bias = 0;
  mmc::kinematics::Data<double> data(model);
  const auto& body = session.sets[0].subject.body;
  for (int k = 0; k < K; ++k) {
    const int m = model.findMarker(o.subject.keypoint_names[k]);
    ASSERT_GE(m, 0) << o.subject.keypoint_names[k];
    const double magnitude = o.keypoint_bias.col(k).norm();
    EXPECT_GE(magnitude, 0.01 - 1e-12);
    EXPECT_LE(magnitude, 0.03 + 1e-12);
    sum += magnitude;
    ++with_bias;
  }
  // Uniform magnitudes in 1-3 cm: mean 2 cm (sd of the mean over 87: 0.06 cm).
  EXPECT_NEAR(sum / with_bias, 0.02, 0.002);
  // aim = marker + R_body * bias, recomputed here from the motion by forward kinematics; the detections are the
  // aim points' projections exactly.
  double worst_aim = 0.0, worst_pixel = 0.0;
  long projected = 0;
  for (int f = 0; f < o.subject.frames; f += 7) {
    mmc::kinematics::computeMarkers(model, data, session.walk.motion.row(f).data(), body.group_scales.data(),
                                    body.marker_offsets.data());
    for (int k = 0; k < K; ++k) {
      const int m = model.findMarker(o.subject.keypoint_names[k]);
      const Eigen::Vector3d expected =
          data.marker_positions.col(m) + data.world_from_body[model.marker(m).body].R * o.keypoint_bias.col(k);
      worst_aim = std::max(worst_aim, (o.aim.point(f, k) - expected).norm());
      EXPECT_NEAR((o.aim.point(f, k) - o.truth.point(f, k)).norm(), o.keypoint_bias.col(k).norm(), 1e-12);
      for (int c = 0; c < o.subject.numCameras(); ++c) {
        Eigen::Vector2d uv;
        if (!(o.subject.confidence(f, c, k) > 0.0) || !mmc::synth::projectIntoImage(session.rig[c], expected, uv))
          continue;
        worst_pixel = std::max(worst_pixel, (uv - Eigen::Vector2d(o.subject.u(f, c, k), o.subject.v(f, c, k))).norm());
        ++projected;
      }
    }
  }
  EXPECT_LT(worst_aim, 1e-12);
  EXPECT_GT(projected, 1000);
  EXPECT_LT(worst_pixel, 1e-6);

  // Without noise, and with the independent preset, the detector aims at the true markers.
  for (const auto& detector : {[] {
         mmc::synth::ObservationConfig c;
         c.noise = false;
         return c;
       }(),
                               mmc::synth::independentDetector()}) {
    const auto plain = mmc::synth::generateSession(plainConfig(detector, 0.5), {movi87()});
    const auto& p = plain.sets[0].observations;
    EXPECT_EQ(p.aim.xyz, p.truth.xyz);
    EXPECT_EQ(p.keypoint_bias.norm(), 0.0);
  }
}

TEST(SynthDetector, PixelErrorIsAnAr1ProcessWithTheConfiguredSdAndCorrelationTime) {
  mmc::synth::ObservationConfig correlated;  // the correlated part alone
  correlated.noise_scale = 0.0;
  correlated.keypoint_bias_max = correlated.keypoint_bias_min = 0.0;
  const auto session = mmc::synth::generateSession(plainConfig(correlated), {movi87()});
  const PixelErrors errors = pixelErrors(session);
  // rho = exp(-1 / (30 fps x 0.2 s)) = 0.8465 per frame; after 6 frames (one tau) exp(-1) = 0.368; sd 2 px. The
  // estimates over ~80 s-equivalents of independent series are good to a few hundredths.
  double r1, r6, r30, sd;
  autocorrelation(errors, 1, r1, sd);
  EXPECT_NEAR(r1, std::exp(-1.0 / 6.0), 0.03);
  EXPECT_NEAR(sd, 2.0, 0.15);
  autocorrelation(errors, 6, r6, sd);
  EXPECT_NEAR(r6, std::exp(-1.0), 0.06);
  autocorrelation(errors, 30, r30, sd);
  EXPECT_NEAR(r30, 0.0, 0.08);

  // The independent preset: no correlation between frames, total sd of the t_4 with scale 2: 2 sqrt(2) = 2.83 px
  // per axis (heavy tails make the sample sd noisy: a wide-ish band, but far from the correlated 0.85).
  const auto independent = mmc::synth::generateSession(plainConfig(mmc::synth::independentDetector()), {movi87()});
  double i1, isd;
  autocorrelation(pixelErrors(independent), 1, i1, isd);
  EXPECT_NEAR(i1, 0.0, 0.05);
  EXPECT_NEAR(isd, 2.0 * std::sqrt(2.0), 0.6);
}

TEST(SynthDetector, ConfidenceFallsAsTheErrorGrows) {
  const mmc::synth::ObservationConfig defaults;
  const auto session = mmc::synth::generateSession(plainConfig(defaults), {movi87()});
  const auto& o = session.sets[0].observations;
  const PixelErrors errors = pixelErrors(session);
  // conf = draw / (1 + (|error| / 8 px)^2) with the draw clamped to [0.5, 1] for visible keypoints: undoing the
  // coupling gives back a draw in that range, with the visible mean 0.90.
  double draw_sum = 0.0, small_sum = 0.0, large_sum = 0.0;
  long n = 0, small = 0, large = 0;
  for (int c = 0; c < errors.cameras; ++c)
    for (int k = 0; k < errors.keypoints; ++k)
      for (int f = 0; f < errors.frames; ++f) {
        const double du = errors.at(c, k, f, 0), dv = errors.at(c, k, f, 1);
        if (!std::isfinite(du)) continue;
        const double e = std::hypot(du, dv), conf = o.subject.confidence(f, c, k);
        const double draw = conf * (1.0 + (e / 8.0) * (e / 8.0));
        ASSERT_GE(draw, 0.5 - 1e-9);
        ASSERT_LE(draw, 1.0 + 1e-9);
        draw_sum += draw;
        ++n;
        if (e < 2.0) small_sum += conf, ++small;
        if (e > 8.0) large_sum += conf, ++large;
      }
  ASSERT_GT(small, 1000);
  ASSERT_GT(large, 100);
  EXPECT_NEAR(draw_sum / n, 0.90, 0.01);
  EXPECT_GT(small_sum / small, 0.85);  // 0.90 / (1 + (<2/8)^2) >= 0.847
  EXPECT_LT(large_sum / large, 0.45);  // 0.90 / (1 + (>8/8)^2) <= 0.45

  // The independent preset's confidence does not depend on the error: its draws are the confidences.
  const auto independent = mmc::synth::generateSession(plainConfig(mmc::synth::independentDetector(), 2.0), {movi87()});
  const PixelErrors ie = pixelErrors(independent);
  double s_small = 0, s_large = 0;
  long c_small = 0, c_large = 0;
  for (int c = 0; c < ie.cameras; ++c)
    for (int k = 0; k < ie.keypoints; ++k)
      for (int f = 0; f < ie.frames; ++f) {
        const double du = ie.at(c, k, f, 0), dv = ie.at(c, k, f, 1);
        if (!std::isfinite(du)) continue;
        const double e = std::hypot(du, dv), conf = independent.sets[0].observations.subject.confidence(f, c, k);
        if (e < 2.0) s_small += conf, ++c_small;
        if (e > 8.0) s_large += conf, ++c_large;
      }
  ASSERT_GT(c_large, 50);
  EXPECT_NEAR(s_small / c_small, s_large / c_large, 0.02);
}

TEST(SynthDetector, TomlPresetIsAppliedBeforeTheOtherKeysAndTheKnobsAreChecked) {
  const auto read = [](const std::string& text) {
    return mmc::synth::sessionConfigFromToml(toml::parse(text), "session.toml").observations;
  };
  const auto independent = read("[observations]\npreset = \"independent\"\n");
  EXPECT_EQ(independent.noise_scale, 2.0);
  EXPECT_EQ(independent.correlated_noise_px, 0.0);
  // Keys after (or before) the preset override it, whatever their order in the file.
  for (const std::string text : {"[observations]\npreset = \"independent\"\nnoise_scale = 3\n",
                                 "[observations]\nnoise_scale = 3\npreset = \"independent\"\n"}) {
    const auto o = read(text);
    EXPECT_EQ(o.noise_scale, 3.0) << text;
    EXPECT_EQ(o.keypoint_bias_max, 0.0) << text;
  }
  // Every new knob reads back from the written file.
  mmc::synth::SessionConfig config;
  config.observations.correlated_noise_px = 1.5;
  config.observations.noise_correlation_time = 0.1;
  config.observations.keypoint_bias_min = 0.005;
  config.observations.keypoint_bias_max = 0.02;
  config.observations.confidence_error_scale = 12.0;
  const std::string text = mmc::synth::sessionConfigToml(config);
  const auto back = mmc::synth::sessionConfigFromToml(toml::parse(text), "session.toml");
  EXPECT_EQ(mmc::synth::sessionConfigToml(back), text);
  EXPECT_EQ(back.observations.noise_correlation_time, 0.1);
  EXPECT_EQ(back.observations.confidence_error_scale, 12.0);

  const auto errorOf = [&](const std::string& text) -> std::string {
    try {
      read(text);
    } catch (const mmc::Error& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(errorOf("[observations]\npreset = \"perfect\"\n").find("[observations] preset (line 2)"), std::string::npos);
  EXPECT_NE(errorOf("[observations]\npreset = 1\n").find("expected a string"), std::string::npos);
  EXPECT_NE(errorOf("[observations]\nkeypoint_bias_min = 0.02\nkeypoint_bias_max = 0.01\n")
                .find("[observations] keypoint_bias_max (line 3)"),
            std::string::npos);
  EXPECT_NE(errorOf("[observations]\nconfidence_error_scale = 0.2\n").find("confidence_error_scale"), std::string::npos);
  EXPECT_NE(errorOf("[observations]\nnoise_correlation_time = -1\n").find("noise_correlation_time"), std::string::npos);
  EXPECT_NE(errorOf("[observations]\ncorrelated_noise_px = 200\n").find("correlated_noise_px"), std::string::npos);
}

TEST(CameraValidProjection, PointsBeyondTheFoldOfTheDistortionAreNotProjected) {
  using mmc::CameraModelKind;
  // k1 only, k1 = -0.12: r (1 + k1 r^2) turns back at 1 + 3 k1 r^2 = 0, r = 1 / sqrt(0.36) = 1.667.
  const std::vector<double> k1 = {-0.12};
  EXPECT_TRUE(mmc::inDistortionDomain(CameraModelKind::BrownConradyK1, k1, 1.6, 0.0));
  EXPECT_TRUE(mmc::inDistortionDomain(CameraModelKind::BrownConradyK1, k1, 1.1, 1.1));    // r = 1.556
  EXPECT_FALSE(mmc::inDistortionDomain(CameraModelKind::BrownConradyK1, k1, 1.2, 1.2));   // r = 1.697
  EXPECT_FALSE(mmc::inDistortionDomain(CameraModelKind::BrownConradyK1, k1, 0.0, -1.7));
  // k1 = 0.1, k2 = -0.01: g(s) = 1 + 0.3 s - 0.05 s^2 has its root at s = 8.385 (r = 2.896).
  const std::vector<double> k12 = {0.1, -0.01, 0.0, 0.0, 0.0};
  EXPECT_TRUE(mmc::inDistortionDomain(CameraModelKind::BrownConrady, k12, 2.85, 0.0));
  EXPECT_FALSE(mmc::inDistortionDomain(CameraModelKind::BrownConrady, k12, 2.95, 0.0));
  // k1 = -0.4, k3 = 0.02: g(s) = 1 - 1.2 s + 0.14 s^3 is negative around s = 1 and positive again at s = 4: a
  // point at r = 2 is beyond a fold although the map increases there.
  const std::vector<double> k13 = {-0.4, 0.0, 0.0, 0.0, 0.02};
  EXPECT_TRUE(mmc::inDistortionDomain(CameraModelKind::BrownConrady, k13, 0.5, 0.0));
  EXPECT_FALSE(mmc::inDistortionDomain(CameraModelKind::BrownConrady, k13, 2.0, 0.0));
  // No distortion: everything in front of the camera.
  EXPECT_TRUE(mmc::inDistortionDomain(CameraModelKind::BrownConrady, {0, 0, 0, 0, 0}, 50.0, 50.0));
  // Fisheye k1 = -0.5: theta (1 - 0.5 theta^2) turns back at theta^2 = 2/3 (theta = 0.816 rad, r = tan = 1.068).
  EXPECT_TRUE(mmc::inDistortionDomain(CameraModelKind::Fisheye, {-0.5, 0, 0, 0}, 1.0, 0.0));
  EXPECT_FALSE(mmc::inDistortionDomain(CameraModelKind::Fisheye, {-0.5, 0, 0, 0}, 1.15, 0.0));

  // Through a camera: a point 1.8 normalised units off-axis at k1 = -0.12 projects inside a 2048 px image
  // (the fold brings it back), and projectValid() refuses it; one at 1 unit is projected as Camera::project does.
  mmc::CameraIntrinsics K;
  K.fx = K.fy = 500.0;
  K.cx = 1023.5;
  K.cy = 767.5;
  const mmc::Camera camera = mmc::Camera::fromRodrigues("cam", 2048, 1536, CameraModelKind::BrownConradyK1, K, {-0.12},
                                                        Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  Eigen::Vector2d folded, uv, expected;
  ASSERT_TRUE(camera.project(Eigen::Vector3d(1.8, 0.0, 1.0), folded));
  EXPECT_LT(folded.x(), 2048.0);
  EXPECT_FALSE(mmc::projectValid(camera, Eigen::Vector3d(1.8, 0.0, 1.0), uv));
  ASSERT_TRUE(mmc::projectValid(camera, Eigen::Vector3d(1.0, 0.5, 2.0), uv));
  ASSERT_TRUE(camera.project(Eigen::Vector3d(1.0, 0.5, 2.0), expected));
  EXPECT_EQ(uv, expected);
  EXPECT_FALSE(mmc::projectValid(camera, Eigen::Vector3d(0.0, 0.0, -1.0), uv));  // behind
}

}  // namespace
