// The full-body model in models/: loads, has the published pipeline's coordinates and markers, reproduces the
// exact OpenSim kinematics of the source .osim (generator reference), and its Jacobians are right.
#include <gtest/gtest.h>

#include <ceres/jet.h>
#include <mmc/io/load_model.hpp>
#include <mmc/kinematics.hpp>

#include <fstream>
#include <random>
#include <sstream>

namespace {

const std::string kRoot = MMC_SOURCE_DIR;
const std::string kModelDir = kRoot + "/models/rajagopal_neck/";

struct Reference {
  std::vector<std::string> coordinates, markers;
  std::vector<Eigen::VectorXd> poses;
  std::vector<Eigen::Matrix3Xd> exact;
};

std::vector<std::string> words(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> out;
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

Reference readReference() {
  Reference ref;
  std::ifstream in(kRoot + "/tests/data/rajagopal_neck_fk_reference.txt");
  EXPECT_TRUE(in.good());
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> w = words(line);
    const std::string key = w.front();
    w.erase(w.begin());
    if (key == "coordinates") ref.coordinates = w;
    if (key == "markers") ref.markers = w;
    if (key == "pose") {
      Eigen::VectorXd q(w.size());
      for (std::size_t i = 0; i < w.size(); ++i) q[i] = std::stod(w[i]);
      ref.poses.push_back(q);
    }
    if (key == "exact") {
      Eigen::Matrix3Xd p(3, w.size() / 3);
      for (std::size_t i = 0; i < w.size(); ++i) p(i % 3, i / 3) = std::stod(w[i]);
      ref.exact.push_back(p);
    }
  }
  return ref;
}

// The reference pose in the model's coordinate order.
Eigen::VectorXd toModelOrder(const mmc::kinematics::Model<double>& model, const Reference& ref, int pose) {
  Eigen::VectorXd q = Eigen::VectorXd::Zero(model.numCoordinates());
  for (std::size_t i = 0; i < ref.coordinates.size(); ++i) q[model.findCoordinate(ref.coordinates[i])] = ref.poses[pose][i];
  return q;
}

double maxMarkerDifference(const mmc::kinematics::Model<double>& model, const Reference& ref, int pose) {
  mmc::kinematics::Data<double> data(model);
  const Eigen::VectorXd q = toModelOrder(model, ref, pose);
  mmc::kinematics::computeMarkers(model, data, q.data());
  double worst = 0;
  for (std::size_t k = 0; k < ref.markers.size(); ++k) {
    const int m = model.findMarker(ref.markers[k]);
    worst = std::max(worst, (data.marker_positions.col(m) - ref.exact[pose].col(k)).norm());
  }
  return worst;
}

}  // namespace

TEST(FullBodyModel, CoordinatesMarkersAndGroups) {
  const auto model = mmc::io::loadModel(kModelDir + "rajagopal_neck.urdf", kModelDir + "markers_movi87.toml");
  EXPECT_EQ(model.numCoordinates(), 40);
  EXPECT_EQ(model.numMarkers(), 87);
  for (const char* name : {"pelvis_tilt", "pelvis_list", "pelvis_rotation", "pelvis_tx", "pelvis_ty", "pelvis_tz",
                           "hip_flexion_r", "hip_adduction_l", "hip_rotation_r", "knee_angle_l", "ankle_angle_r",
                           "subtalar_angle_l", "mtp_angle_r", "lumbar_extension", "lumbar_bending", "lumbar_rotation",
                           "neck_flexion", "neck_bending", "neck_rotation", "arm_flex_r", "arm_add_l", "arm_rot_r",
                           "elbow_flex_l", "pro_sup_r", "wrist_flex_l", "wrist_dev_r"})
    EXPECT_GE(model.findCoordinate(name), 0) << name;
  // Limits from the source model's coordinate ranges (knee 0..120 deg, hip flexion -30..120 deg).
  const auto& knee = model.coordinate(model.findCoordinate("knee_angle_r"));
  EXPECT_NEAR(knee.lower, 0.0, 1e-12);
  EXPECT_NEAR(knee.upper, 2.0944, 1e-12);
  EXPECT_NEAR(model.coordinate(model.findCoordinate("hip_flexion_l")).lower, -0.52359878, 1e-12);
  EXPECT_TRUE(model.coordinate(model.findCoordinate("wrist_flex_r")).locked);
  EXPECT_NEAR(model.coordinate(model.findCoordinate("pelvis_ty")).default_value, 0.94, 1e-12);
  // Left and right are scaled separately; the forearm bones share a group.
  EXPECT_NE(model.scaleGroup(model.findBody("femur_r")), model.scaleGroup(model.findBody("femur_l")));
  EXPECT_EQ(model.scaleGroup(model.findBody("ulna_r")), model.scaleGroup(model.findBody("radius_r")));
  // Every MOVI keypoint is a marker of the MOVI set, in order.
  const mmc::KeypointSet movi = mmc::io::readKeypointSet(kRoot + "/models/keypoints/movi87.toml");
  ASSERT_EQ(movi.size(), 87);
  for (int i = 0; i < movi.size(); ++i) EXPECT_EQ(model.marker(i).name, movi.names[i]);
  // Default pose: standing, Z up, feet on the floor (heels within a few cm of z = 0), head about 1.6 m up.
  mmc::kinematics::Data<double> data(model);
  const Eigen::VectorXd q = model.defaultCoordinates();
  mmc::kinematics::computeMarkers(model, data, q.data());
  const Eigen::Vector3d heel_r = data.marker_positions.col(model.findMarker("rhee"));
  const Eigen::Vector3d heel_l = data.marker_positions.col(model.findMarker("lhee"));
  EXPECT_NEAR(heel_r.z(), 0.05, 0.04);
  EXPECT_LT(heel_r.y(), 0.0);  // right is -Y in the Z-up world (X forward)
  EXPECT_NEAR(heel_l.y(), -heel_r.y(), 1e-9);
  EXPECT_NEAR(data.marker_positions.col(model.findMarker("head")).z(), 1.6, 0.1);
}

TEST(KeypointSets, AllDetectorSetsLoadWithTheirSizes) {
  // OpenPose BODY_25 and BODY_25B, Halpe-26, COCO-17 and MOVI-87, as models/keypoints defines them.
  const std::vector<std::pair<std::string, int>> sets = {
      {"body25", 25}, {"body25b", 25}, {"halpe26", 26}, {"coco17", 17}, {"movi87", 87}};
  for (const auto& [file, size] : sets) {
    const mmc::KeypointSet set = mmc::io::readKeypointSet(kRoot + "/models/keypoints/" + file + ".toml");
    EXPECT_EQ(set.size(), size) << file;
    EXPECT_FALSE(set.limbs.empty()) << file;
    EXPECT_FALSE(set.left_right.empty()) << file;
    for (const auto& [l, r] : set.left_right) EXPECT_NE(l, r) << file;
  }
  const mmc::KeypointSet body25 = mmc::io::readKeypointSet(kRoot + "/models/keypoints/body25.toml");
  EXPECT_EQ(body25.index("CHip"), 8);  // OpenPose's MidHip
  EXPECT_EQ(body25.index("RHeel"), 24);
  EXPECT_EQ(body25.index("LShoulder"), 5);
}

TEST(FullBodyModel, OtherMarkerSetsLoad) {
  // Halpe-26 without eyes and ears (22), BODY_25B without eyes and ears (21), COCO-17 without eyes and ears (13).
  const std::vector<std::pair<std::string, int>> sets = {{"halpe26", 22}, {"body25b", 21}, {"coco17", 13}};
  for (const auto& [set, count] : sets) {
    const auto model = mmc::io::loadModel(kModelDir + "rajagopal_neck.urdf", kModelDir + "markers_" + set + ".toml");
    const mmc::KeypointSet keypoints = mmc::io::readKeypointSet(kRoot + "/models/keypoints/" + set + ".toml");
    EXPECT_EQ(model.numMarkers(), count) << set;
    for (const auto& marker : model.markers()) EXPECT_GE(keypoints.find(marker.name), 0) << set << " " << marker.name;
  }
}

TEST(FullBodyModel, ReproducesExactOpenSimKinematicsWithSidecarCouplings) {
  // With the sidecar's [couplings] (OpenSim's SimmSplines of the walker knee) mmc reproduces the source model's
  // exact kinematics at every reference pose, knees bent included.
  const Reference ref = readReference();
  ASSERT_EQ(ref.poses.size(), 8u);
  ASSERT_EQ(ref.markers.size(), 87u);
  const auto model = mmc::io::loadModel(kModelDir + "rajagopal_neck.urdf", kModelDir + "markers_movi87.toml");
  for (int pose = 0; pose < 8; ++pose) EXPECT_LT(maxMarkerDifference(model, ref, pose), 1e-12) << "pose " << pose;
  // Coordinates come in the URDF's file order (the order of the reference file).
  for (std::size_t i = 0; i < ref.coordinates.size(); ++i) EXPECT_EQ(model.coordinate(i).name, ref.coordinates[i]);
}

TEST(FullBodyModel, PlainUrdfMatchesExactWithStraightKneesAndApproximatesBent) {
  // Without the sidecar, the URDF's linear mimic knee: exact with straight knees, within the README's bound
  // (35 mm at the toes over the full knee range) when bent.
  const Reference ref = readReference();
  auto model = mmc::io::loadUrdf(kModelDir + "rajagopal_neck.urdf");
  mmc::io::applyMarkerSet(model, mmc::io::readMarkerSet(kModelDir + "markers_movi87.toml"));
  for (int pose = 0; pose < 4; ++pose) EXPECT_LT(maxMarkerDifference(model, ref, pose), 1e-12) << "pose " << pose;
  for (int pose = 4; pose < 8; ++pose) {
    const double d = maxMarkerDifference(model, ref, pose);
    EXPECT_GT(d, 1e-4) << "pose " << pose << ": the approximation should show with bent knees";
    EXPECT_LT(d, 0.036) << "pose " << pose;
  }
}

TEST(FullBodyModel, JacobiansMatchCentralDifferencesAndAutodiff) {
  const auto model = mmc::io::loadModel(kModelDir + "rajagopal_neck.urdf", kModelDir + "markers_movi87.toml");
  std::mt19937 rng(17);
  const int n = model.numCoordinates();
  using Jet = ceres::Jet<double, 8>;
  const mmc::kinematics::Model<Jet> model_jet = model.cast<Jet>();
  for (int trial = 0; trial < 3; ++trial) {
    Eigen::VectorXd q(n);
    for (int i = 0; i < n; ++i) {
      const auto& c = model.coordinate(i);
      q[i] = std::uniform_real_distribution<double>(c.lower, c.upper)(rng);
    }
    Eigen::VectorXd s(3 * model.numScaleGroups());
    for (int i = 0; i < s.size(); ++i) s[i] = std::uniform_real_distribution<double>(0.85, 1.15)(rng);
    mmc::kinematics::Data<double> data(model), probe(model);
    mmc::kinematics::computeMarkers(model, data, q.data(), s.data());
    mmc::kinematics::computeMarkerJacobians(model, data, q.data());
    double worst_fd = 0, worst_ad = 0;
    for (int c = 0; c < n; ++c) {
      const double h = 1e-6;
      Eigen::VectorXd qp = q, qm = q;
      qp[c] += h;
      qm[c] -= h;
      mmc::kinematics::computeMarkers(model, probe, qp.data(), s.data());
      const Eigen::Matrix3Xd plus = probe.marker_positions;
      mmc::kinematics::computeMarkers(model, probe, qm.data(), s.data());
      const Eigen::Matrix3Xd numeric = (plus - probe.marker_positions) / (2 * h);
      for (int m = 0; m < model.numMarkers(); ++m) {
        const Eigen::Vector3d analytic = mmc::kinematics::denseMarkerJacobian(model, data, m).col(c);
        worst_fd = std::max(worst_fd, (analytic - numeric.col(m)).norm() / std::max(1.0, analytic.norm()));
      }
    }
    // Autodiff, 8 coordinates at a time.
    for (int first = 0; first < n; first += 8) {
      std::vector<Jet> qj(n), sj(s.size());
      for (int i = 0; i < n; ++i) qj[i] = (i >= first && i < first + 8) ? Jet(q[i], i - first) : Jet(q[i]);
      for (int i = 0; i < s.size(); ++i) sj[i] = Jet(s[i]);
      mmc::kinematics::Data<Jet> dj(model_jet);
      mmc::kinematics::computeMarkers(model_jet, dj, qj.data(), sj.data());
      for (int m = 0; m < model.numMarkers(); ++m) {
        const Eigen::Matrix3Xd J = mmc::kinematics::denseMarkerJacobian(model, data, m);
        for (int r = 0; r < 3; ++r)
          for (int k = 0; k < 8 && first + k < n; ++k)
            worst_ad = std::max(worst_ad, std::abs(dj.marker_positions(r, m).v[k] - J(r, first + k)) /
                                              std::max(1.0, std::abs(J(r, first + k))));
      }
    }
    EXPECT_LT(worst_fd, 1e-6) << "trial " << trial;
    EXPECT_LT(worst_ad, 1e-12) << "trial " << trial;
  }
}
