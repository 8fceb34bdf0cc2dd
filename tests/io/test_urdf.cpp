// URDF loading: joint semantics against hand-computed poses, and one clear error for each kind of bad input.
#include <gtest/gtest.h>

#include "../test_util.hpp"

#include <mmc/io/load_model.hpp>
#include <mmc/kinematics.hpp>

#include <cmath>
#include <filesystem>
#include <string>

namespace {

namespace fs = std::filesystem;

/// Writes `text` to the file `name` in this test program's temporary folder (removed when the program ends).
std::string writeTemp(const std::string& name, const std::string& text) {
  static const mmc::test::TemporaryFolder folder("mmc_test_urdf_");
  return folder.write(name, text).string();
}

std::string robot(const std::string& body) { return "<?xml version=\"1.0\"?>\n<robot name=\"r\">\n" + body + "</robot>\n"; }

const char* kLinks = R"(
  <link name="base"/>
  <link name="arm"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <link name="hand"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
)";

// Expects loadUrdf to throw an mmc::Error whose message contains every fragment.
void expectError(const std::string& path, const std::vector<std::string>& fragments) {
  try {
    mmc::io::loadUrdf(path);
    FAIL() << "no error for " << path;
  } catch (const mmc::Error& e) {
    const std::string message = e.what();
    for (const auto& f : fragments) EXPECT_NE(message.find(f), std::string::npos) << message << " lacks " << f;
  }
}

}  // namespace

TEST(Urdf, OriginRpyAxisAndMimicSemantics) {
  const std::string path = writeTemp("good.urdf", robot(std::string(kLinks) + R"(
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="arm"/>
    <origin xyz="1 0 0" rpy="0 0 1.5707963267948966"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="2" effort="1" velocity="1"/>
  </joint>
  <joint name="wrist" type="revolute">
    <parent link="arm"/><child link="hand"/>
    <origin xyz="0.5 0 0" rpy="0.3 -0.2 0.1"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
    <mimic joint="shoulder" multiplier="-2" offset="0.1"/>
  </joint>
)"));
  const auto model = mmc::io::loadUrdf(path);
  ASSERT_EQ(model.numBodies(), 3);
  ASSERT_EQ(model.numCoordinates(), 1);  // the mimic joint has no coordinate of its own
  EXPECT_EQ(model.coordinate(0).name, "shoulder");
  EXPECT_DOUBLE_EQ(model.coordinate(0).lower, -1.0);
  EXPECT_DOUBLE_EQ(model.coordinate(0).upper, 2.0);
  EXPECT_EQ(model.scaleGroup(0), -1);  // the root (no inertial) is not scaled
  EXPECT_GE(model.scaleGroup(1), 0);

  using mmc::kinematics::axisAngleRotation;
  const double q = 0.7;
  mmc::kinematics::Data<double> data(model);
  mmc::kinematics::forwardKinematics(model, data, &q);
  // arm = T(1,0,0) Rz(pi/2) Rz(q); hand = arm T(0.5,0,0) Rz(0.1) Ry(-0.2) Rx(0.3) Ry(-2q + 0.1).
  const Eigen::Matrix3d R_arm = axisAngleRotation<double>(Eigen::Vector3d::UnitZ(), M_PI / 2 + q);
  EXPECT_LT((data.world_from_body[1].R - R_arm).norm(), 1e-14);
  EXPECT_LT((data.world_from_body[1].t - Eigen::Vector3d(1, 0, 0)).norm(), 1e-15);
  const Eigen::Matrix3d R_rpy = axisAngleRotation<double>(Eigen::Vector3d::UnitZ(), 0.1) *
                                axisAngleRotation<double>(Eigen::Vector3d::UnitY(), -0.2) *
                                axisAngleRotation<double>(Eigen::Vector3d::UnitX(), 0.3);
  const Eigen::Matrix3d R_hand = R_arm * R_rpy * axisAngleRotation<double>(Eigen::Vector3d::UnitY(), -2 * q + 0.1);
  EXPECT_LT((data.world_from_body[2].R - R_hand).norm(), 1e-14);
  EXPECT_LT((data.world_from_body[2].t - (Eigen::Vector3d(1, 0, 0) + R_arm * Eigen::Vector3d(0.5, 0, 0))).norm(),
            1e-15);
}

TEST(Urdf, FloatingPrismaticContinuousAndFixed) {
  const std::string path = writeTemp("kinds.urdf", robot(std::string(kLinks) + R"(
  <link name="tip"/>
  <joint name="free" type="floating"><parent link="base"/><child link="arm"/></joint>
  <joint name="slide" type="prismatic">
    <parent link="arm"/><child link="hand"/><axis xyz="0 0 2"/><limit lower="0" upper="0.5" effort="1" velocity="1"/>
  </joint>
  <joint name="spin" type="continuous"><parent link="hand"/><child link="tip"/><origin xyz="0 0.1 0"/></joint>
)"));
  const auto model = mmc::io::loadUrdf(path);
  ASSERT_EQ(model.numCoordinates(), 8);
  EXPECT_EQ(model.coordinate(0).name, "free_tx");
  EXPECT_EQ(model.coordinate(5).name, "free_rz");
  EXPECT_EQ(model.coordinate(6).name, "slide");
  EXPECT_FALSE(model.coordinate(6).rotational);
  EXPECT_TRUE(std::isinf(model.coordinate(7).upper));
  EXPECT_EQ(model.joint(1).type, mmc::kinematics::JointType::Floating);
  EXPECT_EQ(model.joint(2).type, mmc::kinematics::JointType::Prismatic);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(8);
  q << 0.1, 0.2, 0.3, 0.0, 0.0, M_PI / 2, 0.25, 0.4;
  mmc::kinematics::Data<double> data(model);
  mmc::kinematics::forwardKinematics(model, data, q.data());
  // Floating: translate then rotate Rz(pi/2); the prismatic axis is normalised (0 0 2 -> z).
  EXPECT_LT((data.world_from_body[2].t - Eigen::Vector3d(0.1, 0.2, 0.55)).norm(), 1e-15);
  EXPECT_LT((data.world_from_body[3].t - Eigen::Vector3d(0.1 - 0.1, 0.2, 0.55)).norm(), 1e-15);
  // The floating rotation is body-fixed X, then Y, then Z: R = Rx(a) Ry(b) Rz(c).
  q << 0.1, 0.2, 0.3, 0.4, -0.7, 1.1, 0.0, 0.0;
  mmc::kinematics::forwardKinematics(model, data, q.data());
  using mmc::kinematics::axisAngleRotation;
  const Eigen::Matrix3d R = axisAngleRotation<double>(Eigen::Vector3d::UnitX(), 0.4) *
                            axisAngleRotation<double>(Eigen::Vector3d::UnitY(), -0.7) *
                            axisAngleRotation<double>(Eigen::Vector3d::UnitZ(), 1.1);
  EXPECT_LT((data.world_from_body[1].R - R).norm(), 1e-15);
  EXPECT_LT((data.world_from_body[1].t - Eigen::Vector3d(0.1, 0.2, 0.3)).norm(), 1e-15);
}

TEST(Urdf, ChildrenInFileOrderAndRootWithMassIsScaled) {
  // urdfdom keeps children sorted by joint name; mmc keeps the file's order (zz before aa here).
  const std::string path = writeTemp("order.urdf", robot(R"(
  <link name="base"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <link name="first"/><link name="second"/>
  <joint name="zz" type="revolute"><parent link="base"/><child link="first"/><origin xyz="0.5 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="aa" type="revolute"><parent link="base"/><child link="second"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
)"));
  const auto model = mmc::io::loadUrdf(path);
  EXPECT_EQ(model.coordinate(0).name, "zz");
  EXPECT_EQ(model.coordinate(1).name, "aa");
  EXPECT_EQ(model.bodyName(1), "first");
  ASSERT_EQ(model.numScaleGroups(), 1);
  EXPECT_EQ(model.scaleGroup(0), 0);  // the root has mass: it is scaled, and so are its child joint placements
  const Eigen::Vector2d q(0.0, 0.0);
  const Eigen::Vector3d s(2.0, 1.0, 1.0);
  mmc::kinematics::Data<double> data(model);
  mmc::kinematics::forwardKinematics(model, data, q.data(), s.data());
  EXPECT_NEAR(data.world_from_body[1].t.x(), 1.0, 1e-15);
}

TEST(Urdf, NonFiniteNumbersNameTheJointAndLine) {
  const std::string origin = writeTemp("nan_origin.urdf", robot(std::string(kLinks) + R"(
  <joint name="a" type="fixed"><parent link="base"/><child link="arm"/><origin xyz="0 nan 0"/></joint>
  <joint name="b" type="fixed"><parent link="arm"/><child link="hand"/></joint>
)"));
  expectError(origin, {"nan_origin.urdf", "joint 'a' (line", "xyz", "'nan' is not a finite number"});
  const std::string axis = writeTemp("short_axis.urdf", robot(std::string(kLinks) + R"(
  <joint name="a" type="fixed"><parent link="base"/><child link="arm"/></joint>
  <joint name="b" type="revolute"><parent link="arm"/><child link="hand"/><axis xyz="1 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
)"));
  expectError(axis, {"short_axis.urdf", "joint 'b'", "expected 3 numbers, got 2"});
  const std::string limit = writeTemp("inf_limit.urdf", robot(std::string(kLinks) + R"(
  <joint name="a" type="fixed"><parent link="base"/><child link="arm"/></joint>
  <joint name="b" type="revolute"><parent link="arm"/><child link="hand"/><axis xyz="1 0 0"/>
    <limit lower="-inf" upper="1" effort="1" velocity="1"/></joint>
)"));
  expectError(limit, {"inf_limit.urdf", "joint 'b'", "lower", "not a finite number"});
  const std::string no_lower = writeTemp("no_lower.urdf", robot(std::string(kLinks) + R"(
  <joint name="a" type="fixed"><parent link="base"/><child link="arm"/></joint>
  <joint name="b" type="prismatic"><parent link="arm"/><child link="hand"/><axis xyz="1 0 0"/>
    <limit upper="1" effort="1" velocity="1"/></joint>
)"));
  expectError(no_lower, {"no_lower.urdf", "joint 'b'", "needs attribute 'lower'"});
}

TEST(Urdf, MimicOfAFloatingJointIsRejected) {
  const std::string path = writeTemp("mimic_floating.urdf", robot(std::string(kLinks) + R"(
  <joint name="free" type="floating"><parent link="base"/><child link="arm"/></joint>
  <joint name="b" type="revolute"><parent link="arm"/><child link="hand"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/><mimic joint="free"/></joint>
)"));
  expectError(path, {"mimic_floating.urdf", "joint 'b'", "mimics joint 'free'"});
}

TEST(Urdf, MissingFile) { expectError("/nonexistent/robot.urdf", {"/nonexistent/robot.urdf", "cannot open"}); }

TEST(Urdf, MalformedXmlNamesTheLine) {
  const std::string path = writeTemp("malformed.urdf", "<robot name=\"r\">\n<link name=\"a\">\n</robot>\n");
  expectError(path, {"malformed.urdf", "malformed XML", "line"});
}

TEST(Urdf, PlanarJointIsRejected) {
  const std::string path = writeTemp("planar.urdf", robot(std::string(kLinks) + R"(
  <joint name="slider" type="planar"><parent link="base"/><child link="arm"/></joint>
  <joint name="j2" type="fixed"><parent link="arm"/><child link="hand"/></joint>
)"));
  expectError(path, {"planar.urdf", "joint 'slider'", "planar joints are not supported"});
}

TEST(Urdf, LoopIsRejected) {
  const std::string path = writeTemp("loop.urdf", robot(std::string(kLinks) + R"(
  <joint name="a" type="fixed"><parent link="base"/><child link="arm"/></joint>
  <joint name="b" type="fixed"><parent link="arm"/><child link="hand"/></joint>
  <joint name="c" type="fixed"><parent link="base"/><child link="hand"/></joint>
)"));
  expectError(path, {"loop.urdf", "joint 'c'", "already has parent", "loop"});
}

TEST(Urdf, UnknownLinkIsRejected) {
  const std::string path = writeTemp("unknown.urdf", robot(std::string(kLinks) + R"(
  <joint name="a" type="fixed"><parent link="base"/><child link="arm"/></joint>
  <joint name="b" type="fixed"><parent link="arm"/><child link="finger"/></joint>
)"));
  expectError(path, {"unknown.urdf", "joint 'b'", "child link 'finger' is not defined"});
}

TEST(Urdf, MimicOfUnknownJointAndMissingLimitAreRejected) {
  const std::string mimic = writeTemp("mimic.urdf", robot(std::string(kLinks) + R"(
  <joint name="a" type="fixed"><parent link="base"/><child link="arm"/></joint>
  <joint name="b" type="revolute"><parent link="arm"/><child link="hand"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/><mimic joint="nothing"/></joint>
)"));
  expectError(mimic, {"mimic.urdf", "joint 'b'", "mimics joint 'nothing'"});
  const std::string limit = writeTemp("limit.urdf", robot(std::string(kLinks) + R"(
  <joint name="a" type="fixed"><parent link="base"/><child link="arm"/></joint>
  <joint name="b" type="revolute"><parent link="arm"/><child link="hand"/><axis xyz="1 0 0"/></joint>
)"));
  expectError(limit, {"limit.urdf", "joint 'b'", "needs a <limit>"});
}

TEST(Urdf, TwoRootsAreRejected) {
  const std::string path = writeTemp("roots.urdf", robot(std::string(kLinks) + R"(
  <joint name="a" type="fixed"><parent link="base"/><child link="arm"/></joint>
)"));
  expectError(path, {"roots.urdf", "exactly one root link, found 2"});
}

TEST(ModelFiles, MarkerSetKeypointSetAndSidecar) {
  const std::string urdf = writeTemp("arm.urdf", robot(std::string(kLinks) + R"(
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="2" effort="1" velocity="1"/></joint>
  <joint name="wrist" type="revolute"><parent link="arm"/><child link="hand"/><origin xyz="0.5 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
)"));
  writeTemp("arm.toml", R"(
[model]
name = "arm"
urdf = "arm.urdf"
[coordinates]
locked = ["wrist"]
[coordinates.default]
shoulder = 0.25
[scale_groups]
limb = ["arm", "hand"]
)");
  const std::string markers = writeTemp("markers.toml", R"(
[marker_set]
name = "TEST"
model = "arm"
[[marker]]
name = "elbow"
body = "arm"
offset = [0.5, 0.0, 0.0]
kind = "anatomical"
[[marker]]
name = "finger"
body = "hand"
offset = [0.1, 0.02, 0.0]
kind = "tracking"
weight = 0.5
)");
  const auto model = mmc::io::loadModel(urdf, markers);
  EXPECT_TRUE(model.coordinate(model.findCoordinate("wrist")).locked);
  EXPECT_DOUBLE_EQ(model.coordinate(model.findCoordinate("shoulder")).default_value, 0.25);
  ASSERT_EQ(model.numScaleGroups(), 1);
  EXPECT_EQ(model.scaleGroup(1), model.scaleGroup(2));
  ASSERT_EQ(model.numMarkers(), 2);
  EXPECT_EQ(model.marker(1).kind, mmc::kinematics::MarkerKind::Tracking);
  EXPECT_DOUBLE_EQ(model.marker(1).weight, 0.5);
  // One group scales both bodies: sx = 2 doubles the wrist distance and the finger offset along x.
  const Eigen::Vector2d q(0.0, 0.0);
  const Eigen::Vector3d s(2.0, 1.0, 1.0);
  mmc::kinematics::Data<double> data(model);
  mmc::kinematics::computeMarkers(model, data, q.data(), s.data());
  EXPECT_LT((data.marker_positions.col(1) - Eigen::Vector3d(1.2, 0.02, 0.0)).norm(), 1e-15);

  const std::string bad_body = writeTemp("bad_body.toml", R"(
[marker_set]
name = "BAD"
[[marker]]
name = "x"
body = "nose"
offset = [0.0, 0.0, 0.0]
)");
  try {
    mmc::io::loadModel(urdf, bad_body);
    FAIL();
  } catch (const mmc::Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad_body.toml: marker 'x': body 'nose'"), std::string::npos) << e.what();
  }
  const std::string bad_offset = writeTemp("bad_offset.toml", R"(
[marker_set]
name = "BAD"
[[marker]]
name = "x"
body = "arm"
offset = [0.0, 0.0]
)");
  EXPECT_THROW(mmc::io::readMarkerSet(bad_offset), mmc::Error);
  const std::string bad_toml = writeTemp("bad_syntax.toml", "[marker_set\nname = 1\n");
  try {
    mmc::io::readMarkerSet(bad_toml);
    FAIL();
  } catch (const mmc::Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad_syntax.toml: invalid TOML at line 1"), std::string::npos) << e.what();
  }

  const std::string keypoints = writeTemp("kp.toml", R"(
[keypoint_set]
name = "TINY"
keypoints = ["lsho", "lelb", "rsho", "relb"]
limbs = [["lsho", "lelb"], ["rsho", "relb"]]
left_right = [["lsho", "rsho"], ["lelb", "relb"]]
)");
  const mmc::KeypointSet set = mmc::io::readKeypointSet(keypoints);
  EXPECT_EQ(set.size(), 4);
  EXPECT_EQ(set.limbs[1], std::make_pair(2, 3));
  EXPECT_EQ(set.left_right[1], std::make_pair(1, 3));
  const std::string bad_pair = writeTemp("kp_bad.toml", R"(
[keypoint_set]
name = "TINY"
keypoints = ["lsho", "lelb"]
limbs = [["lsho", "nose"]]
)");
  try {
    mmc::io::readKeypointSet(bad_pair);
    FAIL();
  } catch (const mmc::Error& e) {
    EXPECT_NE(std::string(e.what()).find("limbs[0]: 'nose' is not a keypoint"), std::string::npos) << e.what();
  }
}
