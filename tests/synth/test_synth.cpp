// Tests of the synthetic gait lab (include/mmc/synth/) and of the .mot writer and reader (io/mot.hpp).
#include <mmc/io/load_model.hpp>
#include <mmc/io/mot.hpp>
#include <mmc/synth/gait.hpp>
#include <mmc/synth/gait_cycle.hpp>
#include <mmc/synth/gait_cycle_data.hpp>
#include <mmc/synth/random.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using mmc::synth::Side;

const std::string kRoot = std::string(MMC_SOURCE_DIR) + "/";
const std::string kData = std::string(MMC_SOURCE_DIR) + "/../shared/data/";
const std::string kMeasuredWalk =
    kData + "opensim-rajagopal-walk/OpenSim/Examples/Moco/example3DWalking/coordinates.sto";

const mmc::kinematics::Model<double>& movi87Model() {
  static const mmc::kinematics::Model<double> model = mmc::io::loadModel(
      kRoot + "models/rajagopal_neck/rajagopal_neck.urdf", kRoot + "models/rajagopal_neck/markers_movi87.toml");
  return model;
}

fs::path freshDirectory(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("mmc_test_synth_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string readText(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// --- random ----------------------------------------------------------------------------------------------------

TEST(SynthRandom, SameSeedSameStreamAndKnownFirstValues) {
  mmc::synth::Random a(42), b(42), c(43);
  // The first output of std::mt19937_64 seeded with 42 (fixed by the standard's definition of the engine).
  std::mt19937_64 reference(42);
  EXPECT_EQ(mmc::synth::Random(42).bits(), reference());
  for (int i = 0; i < 100; ++i) {
    const double x = a.normal(), y = b.normal();
    EXPECT_EQ(x, y);
    EXPECT_NE(x, c.normal());
  }
  EXPECT_EQ(mmc::synth::streamSeed(7, "noise"), mmc::synth::streamSeed(7, "noise"));
  EXPECT_NE(mmc::synth::streamSeed(7, "noise"), mmc::synth::streamSeed(7, "noise2"));
}

TEST(SynthRandom, DistributionsHaveTheirMoments) {
  mmc::synth::Random random(1);
  const int n = 200000;
  double sum = 0, sum2 = 0, usum = 0, t_abs_over_4 = 0, gamma_sum = 0;
  for (int i = 0; i < n; ++i) {
    const double x = random.normal();
    sum += x;
    sum2 += x * x;
    usum += random.uniform();
    if (std::abs(random.studentT(4.0)) > 4.0) t_abs_over_4 += 1;
    gamma_sum += random.gamma(2.5);
  }
  EXPECT_NEAR(sum / n, 0.0, 0.01);
  EXPECT_NEAR(sum2 / n, 1.0, 0.01);
  EXPECT_NEAR(usum / n, 0.5, 0.005);
  EXPECT_NEAR(gamma_sum / n, 2.5, 0.02);
  // P(|t_4| > 4) = 0.0161 (Student's t table), P(|z| > 4) = 6e-5: heavier tails than a Gaussian.
  EXPECT_NEAR(t_abs_over_4 / n, 0.0161, 0.0015);
}

// --- .mot ------------------------------------------------------------------------------------------------------

TEST(SynthMot, WriteReadRoundTrip) {
  mmc::Motion motion(5, {"pelvis_tx", "hip_flexion_r", "knee_angle_r"}, 30.0);
  for (int f = 0; f < 5; ++f) {
    motion.at(f, 0) = 0.1 * f + 1e-3;
    motion.at(f, 1) = 0.3 * std::sin(f);
    motion.at(f, 2) = 1.2 - 0.1 * f;
  }
  const fs::path dir = freshDirectory("mot");
  const fs::path file = dir / "truth.mot";
  mmc::io::writeMot(file, motion, {false, true, true}, "truth");
  const std::string text = readText(file);
  EXPECT_EQ(text.rfind("truth\nversion=1\nnRows=5\nnColumns=4\ninDegrees=yes\nendheader\ntime\tpelvis_tx\t", 0), 0u)
      << text.substr(0, 120);
  const mmc::io::MotFile read = mmc::io::readMot(file);
  EXPECT_TRUE(read.in_degrees);
  EXPECT_EQ(read.name, "truth");
  ASSERT_EQ(read.motion.frames, 5);
  ASSERT_EQ(read.motion.coordinate_names, motion.coordinate_names);
  EXPECT_NEAR(read.motion.fps, 30.0, 1e-6);
  EXPECT_NEAR(read.time[4], 4.0 / 30.0, 1e-10);
  for (int f = 0; f < 5; ++f)
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(read.motion.at(f, c), motion.at(f, c), 1e-10) << f << " " << c;
  // The file says degrees: 0.3 sin(1) rad is written as degrees.
  EXPECT_NE(text.find(mmc::str("\t", 0.3 * std::sin(1.0) * 180.0 / 3.14159265358979323846).substr(0, 8)),
            std::string::npos);
  // NaN cannot be written; a half-written file is never left behind.
  motion.at(2, 1) = std::nan("");
  EXPECT_THROW(mmc::io::writeMot(dir / "bad.mot", motion, {false, true, true}), mmc::Error);
  EXPECT_FALSE(fs::exists(dir / "bad.mot"));
  fs::remove_all(dir);
}

TEST(SynthMot, ReadsTheOpenSimExampleWhoseHeaderMiscountsColumns) {
  const mmc::io::MotFile sto = mmc::io::readMot(kMeasuredWalk);
  EXPECT_FALSE(sto.in_degrees);
  EXPECT_EQ(sto.header_columns, 40);  // the header says 40
  EXPECT_EQ(sto.motion.numCoordinates(), 31);  // the file has time + 31
  EXPECT_EQ(sto.motion.frames, 1350);
  EXPECT_NEAR(sto.motion.fps, 1000.0, 1e-6);
  EXPECT_EQ(sto.motion.coordinate_names[0], "pelvis_tilt");  // "/jointset/ground_pelvis/pelvis_tilt/value"
  EXPECT_GE(sto.motion.find("knee_angle_r"), 0);
}

TEST(SynthMot, BadFilesNameTheLine) {
  const fs::path dir = freshDirectory("mot_bad");
  auto expectError = [&](const std::string& contents, const std::string& fragment) {
    const fs::path file = dir / "bad.mot";
    std::ofstream(file) << contents;
    try {
      mmc::io::readMot(file);
      ADD_FAILURE() << "no error for: " << contents;
    } catch (const mmc::Error& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  expectError("name\nversion=1\ntime\ta\n0\t1\n", "endheader");
  expectError("name\nendheader\ntime\ta\n0\t1\n0.1\n", "line 5");
  expectError("name\nendheader\ntime\ta\n0\tx\n", "expected a number");
  expectError("name\nendheader\nfoo\ta\n", "time");
  fs::remove_all(dir);
}

// --- gait cycle ------------------------------------------------------------------------------------------------

TEST(SynthGaitCycle, EmbeddedCoefficientsMatchTheMeasuredWalk) {
  const mmc::io::MotFile sto = mmc::io::readMot(kMeasuredWalk);
  const mmc::synth::GaitCycle& embedded = mmc::synth::measuredGaitCycle();
  const mmc::synth::GaitCycle fitted = mmc::synth::fitGaitCycle(sto.motion, sto.time, embedded.period, 1.391,
                                                                embedded.speed, embedded.toe_off_phase, 8, "");
  ASSERT_EQ(fitted.right_names, embedded.right_names);
  ASSERT_EQ(fitted.axial_names, embedded.axial_names);
  auto expectSame = [](const mmc::synth::FourierCurve& a, const mmc::synth::FourierCurve& b, const std::string& name) {
    EXPECT_NEAR(a.mean, b.mean, 1e-12) << name;
    for (int k = 0; k < a.harmonics(); ++k) {
      EXPECT_NEAR(a.a[k], b.a[k], 1e-12) << name << " a" << k + 1;
      EXPECT_NEAR(a.b[k], b.b[k], 1e-12) << name << " b" << k + 1;
    }
  };
  for (std::size_t i = 0; i < fitted.right.size(); ++i) expectSame(fitted.right[i], embedded.right[i], fitted.right_names[i]);
  for (std::size_t i = 0; i < fitted.axial.size(); ++i) expectSame(fitted.axial[i], embedded.axial[i], fitted.axial_names[i]);
  // Normative shape (Perry and Burnfield; Winter): knee peak in swing 55-75 deg near 70-75 %, hip flexion
  // 20-35 deg at heel strike, hip extension at 50-60 %.
  const auto& knee = *embedded.findRight("knee_angle_r");
  const auto& hip = *embedded.findRight("hip_flexion_r");
  double peak = 0, peak_phase = 0, hip_min = 1, hip_min_phase = 0;
  for (int i = 0; i < 1000; ++i) {
    const double p = i / 1000.0;
    if (knee.evaluate(p) > peak) peak = knee.evaluate(p), peak_phase = p;
    if (hip.evaluate(p) < hip_min) hip_min = hip.evaluate(p), hip_min_phase = p;
  }
  EXPECT_GT(peak * 180 / M_PI, 55);
  EXPECT_LT(peak * 180 / M_PI, 75);
  EXPECT_NEAR(peak_phase, 0.73, 0.05);
  EXPECT_NEAR(hip.evaluate(0.0) * 180 / M_PI, 27, 8);
  EXPECT_NEAR(hip_min_phase, 0.55, 0.06);
}

// --- gait ------------------------------------------------------------------------------------------------------

mmc::synth::WalkPath diagonal() {
  mmc::synth::WalkPath path;
  path.start = {-3.3, -3.6};
  path.end = {3.3, 3.6};
  return path;
}

/// Largest horizontal movement (m) of each planted contact point (within 1 mm of the floor during its stance)
/// away from where the walkway file puts it.
struct Skating {
  double heel = 0.0;
  double ball = 0.0;
  int heel_samples = 0;
};
Skating stanceSkating(const mmc::synth::Walk& walk, const mmc::kinematics::Model<double>& model,
                      const double* scales) {
  mmc::synth::FootContacts contacts(model);
  Skating s;
  for (const mmc::synth::Footfall& f : walk.footfalls) {
    const int side = static_cast<int>(f.side);
    for (int frame = 0; frame < walk.motion.frames; ++frame) {
      const double t = frame / walk.motion.fps;
      if (t < f.heel_strike_time || t > f.toe_off_time) continue;
      const auto c = contacts(&walk.motion.values[static_cast<std::size_t>(frame) * walk.motion.numCoordinates()], scales);
      if (c[side][0].z() < 1e-3) {
        s.heel = std::max(s.heel, (c[side][0] - f.heel).head<2>().norm());
        ++s.heel_samples;
      }
    }
  }
  return s;
}

TEST(SynthGait, StanceHeelsStayPutAndStepsMatchTheParameters) {
  const auto& model = movi87Model();
  mmc::synth::GaitConfig config;
  config.speed = 1.1;
  config.step_width = 0.12;
  const double stature = 1.70;
  const mmc::synth::Walk walk = mmc::synth::generateWalk(model, nullptr, stature, config, diagonal(), 3.0, 60.0);
  ASSERT_EQ(walk.motion.frames, 180);
  ASSERT_GE(walk.footfalls.size(), 4u);
  const Skating skating = stanceSkating(walk, model, nullptr);
  EXPECT_GT(skating.heel_samples, 20);
  EXPECT_LT(skating.heel, 0.005) << "heel skating " << skating.heel * 1e3 << " mm";
  // Step lengths along the path and widths across it, from the footfalls.
  const Eigen::Vector2d forward = (diagonal().end - diagonal().start).normalized();
  const Eigen::Vector2d left(-forward.y(), forward.x());
  for (std::size_t i = 1; i < walk.footfalls.size(); ++i) {
    const auto& a = walk.footfalls[i - 1];
    const auto& b = walk.footfalls[i];
    ASSERT_NE(a.side, b.side);
    const Eigen::Vector2d d = (b.heel - a.heel).head<2>();
    EXPECT_NEAR(d.dot(forward), walk.requested.stride_length / 2, 0.002);
    EXPECT_NEAR(std::abs(d.dot(left)), config.step_width, 0.002);
    EXPECT_NEAR(b.heel_strike_time - a.heel_strike_time, walk.requested.cycleTime() / 2, 0.002);
    EXPECT_EQ(b.heel.z(), 0.0);
  }
  // Cadence and stride length from the walk ratio (Sekiya and Nagasaki 1998).
  EXPECT_NEAR(walk.requested.stride_length / 2 / walk.requested.cadence, mmc::synth::kWalkRatioAt170, 1e-9);
  EXPECT_NEAR(walk.requested.stride_length * walk.requested.cadence / 120, 1.1, 1e-9);
  EXPECT_NEAR(walk.achieved.speed, 1.1, 0.002);
  // The pelvis starts at the path start and moves along the path at the speed.
  const int tx = model.findCoordinate("pelvis_tx"), tz = model.findCoordinate("pelvis_tz");
  const Eigen::Vector2d p0(walk.motion.at(0, tx), -walk.motion.at(0, tz));
  EXPECT_NEAR((p0 - diagonal().start).norm(), 0.0, 1e-9);
  const Eigen::Vector2d p1(walk.motion.at(179, tx), -walk.motion.at(179, tz));
  EXPECT_NEAR((p1 - p0).dot(forward), 1.1 * 179 / 60.0, 0.05);
  EXPECT_NEAR(std::abs((p1 - p0).dot(left)), 0.0, 0.05);  // lateral sway of the pelvis: a few cm
  // The swing foot clears the floor.
  EXPECT_GE(std::min(walk.min_toe_clearance[0], walk.min_toe_clearance[1]), config.min_toe_clearance - 1e-3);
}

TEST(SynthGait, PelvisAnglesRecomposeAfterTheHeadingTurn) {
  for (double tilt : {-0.2, 0.05}) {
    for (double list : {-0.1, 0.07}) {
      for (double rotation : {-0.3, 0.2}) {
        const Eigen::Vector3d a =
            mmc::synth::detail::pelvisAnglesYUp(mmc::synth::detail::pelvisRotationYUp(tilt, list, rotation));
        EXPECT_NEAR(a[0], tilt, 1e-12);
        EXPECT_NEAR(a[1], list, 1e-12);
        EXPECT_NEAR(a[2], rotation, 1e-12);
      }
    }
  }
}

TEST(SynthGait, ImpairmentsChangeWhatTheySay) {
  const auto& model = movi87Model();
  const double stature = 1.70;
  const int knee_r = model.findCoordinate("knee_angle_r"), knee_l = model.findCoordinate("knee_angle_l");
  auto walkWith = [&](mmc::synth::Impairment impairment) {
    mmc::synth::GaitConfig config;
    config.impairment = impairment;
    config.affected_side = Side::Right;
    return mmc::synth::generateWalk(model, nullptr, stature, config, diagonal(), 2.5, 30.0);
  };
  auto peakKnee = [&](const mmc::synth::Walk& walk, int c) {
    double peak = 0;
    for (int f = 0; f < walk.motion.frames; ++f) peak = std::max(peak, walk.motion.at(f, c));
    return peak;
  };
  {  // Foot drop: the affected foot lands on the forefoot, the other on its heel.
    const auto walk = walkWith(mmc::synth::Impairment::FootDrop);
    for (const auto& f : walk.footfalls) EXPECT_EQ(f.heel_first, f.side == Side::Left) << toString(f.side);
    EXPECT_LT(stanceSkating(walk, model, nullptr).heel, 0.005);
  }
  {  // Stiff knee: swing knee flexion well below the other side's, clearance kept by circumduction.
    const auto walk = walkWith(mmc::synth::Impairment::StiffKnee);
    EXPECT_LT(peakKnee(walk, knee_r), 0.7 * peakKnee(walk, knee_l));
    EXPECT_GT(walk.circumduction[0], 0.1);
    EXPECT_EQ(walk.circumduction[1], 0.0);
    EXPECT_GE(walk.min_toe_clearance[0], 0.009);
  }
  {  // Asymmetric steps: the affected step is 25 % shorter, the stride as asked.
    const auto walk = walkWith(mmc::synth::Impairment::AsymmetricSteps);
    EXPECT_NEAR(walk.step_length_right / walk.step_length_left, 0.75, 0.01);
    EXPECT_NEAR(walk.achieved.stride_length, walk.requested.stride_length, 0.003);
  }
  {  // Slow walking with small steps.
    const auto walk = walkWith(mmc::synth::Impairment::SlowSmallSteps);
    EXPECT_NEAR(walk.achieved.speed, 0.6, 0.005);
    EXPECT_LT(walk.requested.stride_length / 2 / walk.requested.cadence, 0.75 * mmc::synth::kWalkRatioAt170);
    EXPECT_NEAR(walk.achieved.step_width, 0.14, 0.003);
  }
}

}  // namespace
