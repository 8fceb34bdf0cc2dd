// The URDF writer and the .osim conversion: every real OpenSim model of ../shared/data written as URDF + sidecar +
// marker set, loaded back with io::loadModel (urdfdom parses the URDF) and compared with io::readOsim of the same
// file at random poses; a small hand-written model whose URDF is checked element by element; the sidecar's
// polynomial and piecewise-linear couplings.
#include <gtest/gtest.h>

#include <mmc/io/load_model.hpp>
#include <mmc/io/osim.hpp>
#include <mmc/io/osim_convert.hpp>
#include <mmc/io/urdf_writer.hpp>
#include <mmc/kinematics/forward_kinematics.hpp>

#include "../test_util.hpp"

#include <tinyxml2.h>

#include <algorithm>
#include <random>
#include <set>
#include <sstream>

namespace {

namespace fs = std::filesystem;
using mmc::kinematics::Data;
using mmc::kinematics::Model;

const std::string kData = std::string(MMC_SOURCE_DIR) + "/../shared/data/";
const std::string kP2s = kData + "pose2sim-demo/batch_8de51c7/Pose2Sim/";
const std::string kP2sTrial = kP2s + "S00_Demo_BatchSession/S00_P00_SingleParticipant/S00_P00_OpenSim/";

Eigen::Vector3d numbers(const std::string& text) {
  std::istringstream in(text);
  Eigen::Vector3d v = Eigen::Vector3d::Constant(NAN);
  in >> v[0] >> v[1] >> v[2];
  return v;
}

std::set<std::string> coordinateNames(const Model<double>& m) {
  std::set<std::string> out;
  for (const auto& c : m.coordinates()) out.insert(c.name);
  return out;
}

/// The largest marker distance and body-rotation difference between `osim` (readOsim) and `urdf` (the converted
/// files loaded) at `poses` random poses within the ranges (clipped to +-2), unscaled. Bodies are matched by name;
/// the OpenSim body origin is the URDF link's point `-shift` (the link origin moved by `shift` in body axes).
struct Difference {
  double marker = 0.0, origin = 0.0, rotation = 0.0;
};
Difference compare(const Model<double>& osim, const Model<double>& urdf,
                   const std::map<std::string, Eigen::Vector3d>& shift, int poses, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Data<double> d_osim(osim), d_urdf(urdf);
  Difference out;
  for (int trial = 0; trial < poses; ++trial) {
    Eigen::VectorXd q = osim.defaultCoordinates(), qu = urdf.defaultCoordinates();
    for (int c = 0; c < osim.numCoordinates(); ++c) {
      const auto& coordinate = osim.coordinate(c);
      const double lo = std::max(coordinate.lower, -2.0), hi = std::min(coordinate.upper, 2.0);
      q[c] = lo + (hi - lo) * u(rng);
      qu[urdf.findCoordinate(coordinate.name)] = q[c];
    }
    mmc::kinematics::computeMarkers(osim, d_osim, q);
    mmc::kinematics::computeMarkers(urdf, d_urdf, qu);
    for (int m = 0; m < osim.numMarkers(); ++m)
      out.marker = std::max(out.marker, (d_osim.marker_positions.col(m) -
                                         d_urdf.marker_positions.col(urdf.findMarker(osim.marker(m).name)))
                                            .norm());
    for (int b = 0; b < osim.numBodies(); ++b) {
      const int bu = urdf.findBody(osim.bodyName(b));
      const auto s = shift.find(osim.bodyName(b));
      const Eigen::Vector3d offset = s == shift.end() ? Eigen::Vector3d::Zero() : Eigen::Vector3d(-s->second);
      out.origin = std::max(out.origin, (d_osim.world_from_body[b].t - d_urdf.world_from_body[bu] * offset).norm());
      out.rotation = std::max(out.rotation,
                              (d_osim.world_from_body[b].R - d_urdf.world_from_body[bu].R).cwiseAbs().maxCoeff());
    }
  }
  return out;
}

}  // namespace

TEST(UrdfWriter, RealOsimModelsRoundTripThroughUrdfSidecarAndMarkers) {
  struct Expected {
    std::string path;
    int moved;  // bodies whose link origin is the joint centre
  };
  const std::vector<Expected> files = {
      {kData + "opensim-models/Models/Rajagopal/Rajagopal2016.osim", 2},
      {kData + "opensim-models/Models/Gait2354_Simbody/gait2354_simbody.osim", 0},
      {kData + "seed-models/Rajagopal_Neck_mbl_movi_87_rev15.osim", 3},
      {kData + "opensim-rajagopal-walk/OpenSim/Examples/Moco/example3DWalking/subject_walk_scaled.osim", -1},
      {kP2s + "OpenSim_Setup/Model_Pose2Sim_Body25b.osim", -1},
      {kP2sTrial + "Model_Pose2Sim_body25b_scaled.osim", -1},
      {kP2sTrial + "Model_Pose2Sim_LSTM_scaled.osim", -1},
  };
  mmc::test::TemporaryFolder dir("mmc_urdf_writer_");
  for (const Expected& e : files) {
    SCOPED_TRACE(e.path);
    const mmc::io::OsimModel osim = mmc::io::readOsim(e.path);
    const fs::path folder = dir.path() / mmc::io::convertedModelName(e.path);
    fs::create_directories(folder);
    const mmc::io::OsimConversion c = mmc::io::convertOsimFiles(e.path, folder.string());
    ASSERT_TRUE(fs::exists(c.paths.urdf));
    ASSERT_TRUE(fs::exists(c.paths.sidecar));
    ASSERT_EQ(c.paths.markers.empty(), osim.model.numMarkers() == 0);
    if (e.moved >= 0) {
      EXPECT_EQ(static_cast<int>(c.files.moved.size()), e.moved);
    }

    // What a user loads: the URDF (urdfdom), its sidecar beside it, the marker set.
    const Model<double> urdf = mmc::io::loadModel(c.paths.urdf, c.paths.markers);
    EXPECT_EQ(urdf.numCoordinates(), osim.model.numCoordinates());
    EXPECT_EQ(coordinateNames(urdf), coordinateNames(osim.model));
    EXPECT_EQ(urdf.numMarkers(), osim.model.numMarkers());
    // One scale group per real body, named after it; massless links and the world are in none.
    EXPECT_EQ(urdf.numScaleGroups(), osim.model.numBodies());
    for (int b = 0; b < osim.model.numBodies(); ++b) {
      const int bu = urdf.findBody(osim.model.bodyName(b));
      ASSERT_GE(bu, 0) << osim.model.bodyName(b);
      ASSERT_GE(urdf.scaleGroup(bu), 0);
      EXPECT_EQ(urdf.scaleGroupName(urdf.scaleGroup(bu)), osim.model.bodyName(b));
    }
    EXPECT_EQ(urdf.numBodies(), c.files.links);
    // Locks and defaults carried over.
    for (const auto& coordinate : osim.model.coordinates()) {
      const auto& back = urdf.coordinate(urdf.findCoordinate(coordinate.name));
      EXPECT_EQ(back.locked, coordinate.locked) << coordinate.name;
      EXPECT_EQ(back.default_value, coordinate.default_value) << coordinate.name;
      if (std::isfinite(coordinate.lower)) {
        EXPECT_EQ(back.lower, coordinate.lower) << coordinate.name;
      }
      if (std::isfinite(coordinate.upper)) {
        EXPECT_EQ(back.upper, coordinate.upper) << coordinate.name;
      }
    }
    std::map<std::string, Eigen::Vector3d> shift;
    for (const auto& o : c.files.moved) shift[o.body] = o.shift;
    const Difference d = compare(osim.model, urdf, shift, 20, 42);
    EXPECT_LT(d.marker, 1e-9);
    EXPECT_LT(d.origin, 1e-9);
    EXPECT_LT(d.rotation, 1e-9);
    // The tool's own check agrees (same semantics), and the scaling difference is what the notes say.
    EXPECT_LT(c.check.marker, 1e-9);
    EXPECT_GT(c.check.scaled_worst, 0.0);
    EXPECT_NE(c.notes.back().find("0.85-1.15"), std::string::npos);
    const std::string sidecar = mmc::test::readFile(c.paths.sidecar);
    EXPECT_NE(sidecar.find("# Scaling: OpenSim scales a child offset"), std::string::npos);
    for (const std::string& ignored : osim.ignored) EXPECT_NE(sidecar.find(ignored), std::string::npos) << ignored;
  }
}

TEST(UrdfWriter, RajagopalConventionsAsTheProjectsModel) {
  // The seed .osim as models/rajagopal_neck was made from it: the same chain joints for the knee (translations,
  // then the flexion, then the two spline rotations), the same moved origins, the knee's spline couplings, and the
  // patellae (which rajagopal_neck drops) as mimic chains of the knee angle.
  mmc::test::TemporaryFolder dir("mmc_urdf_writer_");
  const std::string seed = kData + "seed-models/Rajagopal_Neck_mbl_movi_87_rev15.osim";
  const mmc::io::OsimConversion c = mmc::io::convertOsimFiles(seed, dir.path().string(), "neck");
  EXPECT_EQ(c.paths.urdf, (dir.path() / "neck.urdf").string());
  EXPECT_EQ(c.paths.markers, (dir.path() / "markers_neck.toml").string());
  tinyxml2::XMLDocument doc;
  ASSERT_EQ(doc.LoadFile(c.paths.urdf.c_str()), tinyxml2::XML_SUCCESS);
  std::map<std::string, const tinyxml2::XMLElement*> joints;
  std::vector<std::string> order;
  for (auto* j = doc.RootElement()->FirstChildElement("joint"); j; j = j->NextSiblingElement("joint")) {
    joints[j->Attribute("name")] = j;
    order.push_back(j->Attribute("name"));
  }
  auto position = [&](const std::string& n) { return std::find(order.begin(), order.end(), n) - order.begin(); };
  for (const char* n : {"knee_angle_r_trans1", "knee_angle_r_trans2", "knee_angle_r", "knee_angle_r_rot2",
                        "knee_angle_r_rot3"})
    ASSERT_TRUE(joints.count(n)) << n;
  EXPECT_LT(position("knee_angle_r_trans1"), position("knee_angle_r_trans2"));
  EXPECT_LT(position("knee_angle_r_trans2"), position("knee_angle_r"));
  EXPECT_LT(position("knee_angle_r"), position("knee_angle_r_rot2"));
  EXPECT_LT(position("knee_angle_r_rot2"), position("knee_angle_r_rot3"));
  EXPECT_EQ(std::string(joints["knee_angle_r_rot3"]->FirstChildElement("child")->Attribute("link")), "tibia_r");
  EXPECT_EQ(std::string(joints["knee_angle_r_rot2"]->FirstChildElement("mimic")->Attribute("joint")), "knee_angle_r");
  EXPECT_EQ(joints["knee_angle_r"]->FirstChildElement("mimic"), nullptr);
  // The root: 3 prismatic + 3 revolute joints from the world link.
  EXPECT_EQ(std::string(joints["pelvis_tx"]->FirstChildElement("parent")->Attribute("link")), "ground");
  EXPECT_EQ(std::string(joints["pelvis_tx"]->Attribute("type")), "prismatic");
  EXPECT_EQ(std::string(joints["pelvis_rotation"]->FirstChildElement("child")->Attribute("link")), "pelvis");
  // Massless links carry no inertial; real bodies do.
  int massless = 0;
  for (auto* l = doc.RootElement()->FirstChildElement("link"); l; l = l->NextSiblingElement("link"))
    massless += l->FirstChildElement("inertial") == nullptr;
  EXPECT_EQ(massless, c.files.massless_links + 1);  // + the world link
  // The same moved origins as models/rajagopal_neck's README: tibiae 8.952 mm, head 541.458 mm.
  std::map<std::string, double> moved;
  for (const auto& o : c.files.moved) moved[o.body] = o.shift.norm();
  ASSERT_EQ(moved.size(), 3u);
  EXPECT_NEAR(moved["tibia_r"], 0.008952, 1e-6);
  EXPECT_NEAR(moved["head"], 0.541458, 1e-9);
  // The markers of the moved head are the .osim's minus p_BM.
  const mmc::io::OsimModel osim = mmc::io::readOsim(seed);
  const mmc::io::MarkerSet markers = mmc::io::readMarkerSet(c.paths.markers);
  for (const auto& m : markers.markers) {
    const auto& original = osim.model.marker(osim.model.findMarker(m.name));
    const Eigen::Vector3d p_BM = osim.model.joint(original.body).child_from_joint.t;
    EXPECT_LT((m.offset - (original.offset - p_BM)).norm(), 1e-15) << m.name;
    EXPECT_EQ(m.kind, original.kind) << m.name;
  }
  // The knee's exact splines in the sidecar (the knee_angle_r ones of rajagopal_neck.toml, same knots).
  const mmc::io::ModelConfig config = mmc::io::readModelConfig(c.paths.sidecar);
  const mmc::io::ModelConfig project =
      mmc::io::readModelConfig(std::string(MMC_SOURCE_DIR) + "/models/rajagopal_neck/rajagopal_neck.toml");
  int same = 0;
  for (const auto& ours : config.couplings)
    for (const auto& theirs : project.couplings)
      if (ours.joint == theirs.joint) {
        ++same;
        EXPECT_EQ(ours.function.x, theirs.function.x) << ours.joint;
        // Our translations move by the spline minus its value at 0 (= 0 here), the same function.
        for (std::size_t i = 0; i < ours.function.y.size(); ++i)
          EXPECT_NEAR(ours.function.y[i], theirs.function.y[i], 1e-15) << ours.joint;
      }
  EXPECT_EQ(same, 8);  // the 8 knee mimic joints of the README
  EXPECT_EQ(std::set<std::string>(config.locked.begin(), config.locked.end()),
            std::set<std::string>(project.locked.begin(), project.locked.end()));
  // pelvis_ty = 0.94, and the seed's neck residues (5.5e-11, 3.7e-10 rad), which rajagopal_neck rounds to 0.
  EXPECT_EQ(config.defaults.at("pelvis_ty"), 0.94);
  for (const auto& [name, value] : config.defaults)
    if (name != "pelvis_ty") {
      EXPECT_LT(std::abs(value), 1e-9) << name;
    }
}

namespace {

// A small OpenSim 4 model exercising what the writer must get right: a FreeJoint-like root (CustomJoint on the
// ground), a CustomJoint with a polynomial translation (non-zero at 0), a constant translation, a constant rotation
// offset and a negated axis (LinearFunction -1, 0.1), a PinJoint with offset frames on both sides (a moved origin
// with a rotation), a WeldJoint, and a coupler whose dependent coordinate drives a Pin.
const char* kSmall = R"(<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000">
  <Model name="small">
    <Ground name="ground"/>
    <BodySet><objects>
      <Body name="trunk"><mass>30</mass><mass_center>0 0.2 0</mass_center><inertia>1 2 3 0.1 0.2 0.3</inertia></Body>
      <Body name="thigh"><mass>8</mass><mass_center>0 -0.2 0</mass_center><inertia>0.1 0.02 0.1 0 0 0</inertia></Body>
      <Body name="shank"><mass>3</mass><mass_center>0 -0.18 0</mass_center><inertia>0.04 0.01 0.04 0 0 0</inertia></Body>
      <Body name="foot"><mass>1</mass><mass_center>0.05 0 0</mass_center><inertia>0.01 0.01 0.01 0 0 0</inertia></Body>
      <Body name="flap"><mass>0.1</mass></Body>
    </objects></BodySet>
    <JointSet><objects>
      <CustomJoint name="root">
        <socket_parent_frame>/ground</socket_parent_frame>
        <socket_child_frame>/bodyset/trunk</socket_child_frame>
        <coordinates>
          <Coordinate name="tilt"><range>-1 1</range></Coordinate>
          <Coordinate name="tx"><range>-5 5</range></Coordinate>
          <Coordinate name="ty"><default_value>1</default_value><range>-1 2</range></Coordinate>
        </coordinates>
        <SpatialTransform>
          <TransformAxis name="rotation1"><coordinates>tilt</coordinates><axis>0 0 1</axis>
            <LinearFunction name="function"><coefficients>1 0</coefficients></LinearFunction></TransformAxis>
          <TransformAxis name="rotation2"><coordinates/><axis>1 0 0</axis>
            <Constant name="function"><value>0</value></Constant></TransformAxis>
          <TransformAxis name="rotation3"><coordinates/><axis>0 1 0</axis>
            <Constant name="function"><value>0</value></Constant></TransformAxis>
          <TransformAxis name="translation1"><coordinates>tx</coordinates><axis>1 0 0</axis>
            <LinearFunction name="function"><coefficients>1 0</coefficients></LinearFunction></TransformAxis>
          <TransformAxis name="translation2"><coordinates>ty</coordinates><axis>0 1 0</axis>
            <LinearFunction name="function"><coefficients>1 0</coefficients></LinearFunction></TransformAxis>
          <TransformAxis name="translation3"><coordinates/><axis>0 0 1</axis>
            <Constant name="function"><value>0</value></Constant></TransformAxis>
        </SpatialTransform>
      </CustomJoint>
      <CustomJoint name="hip">
        <socket_parent_frame>trunk_offset</socket_parent_frame>
        <socket_child_frame>/bodyset/thigh</socket_child_frame>
        <coordinates>
          <Coordinate name="hip_flexion"><default_value>0.1</default_value><range>-1 2</range><clamped>true</clamped></Coordinate>
          <Coordinate name="hip_adduction"><range>-0.5 0.5</range><locked>true</locked></Coordinate>
        </coordinates>
        <frames>
          <PhysicalOffsetFrame name="trunk_offset"><socket_parent>/bodyset/trunk</socket_parent>
            <translation>0.02 -0.1 0.08</translation><orientation>0.1 -0.2 0.3</orientation></PhysicalOffsetFrame>
        </frames>
        <SpatialTransform>
          <TransformAxis name="rotation1"><coordinates>hip_flexion</coordinates><axis>0 0 1</axis>
            <LinearFunction name="function"><coefficients>1 0</coefficients></LinearFunction></TransformAxis>
          <TransformAxis name="rotation2"><coordinates>hip_adduction</coordinates><axis>1 0 0</axis>
            <LinearFunction name="function"><coefficients>-1 0.1</coefficients></LinearFunction></TransformAxis>
          <TransformAxis name="rotation3"><coordinates/><axis>0 1 0</axis>
            <Constant name="function"><value>0.25</value></Constant></TransformAxis>
          <TransformAxis name="translation1"><coordinates>hip_flexion</coordinates><axis>1 0 0</axis>
            <PolynomialFunction name="function"><coefficients>0.01 -0.02 0.005</coefficients></PolynomialFunction></TransformAxis>
          <TransformAxis name="translation2"><coordinates/><axis>0 1 0</axis>
            <Constant name="function"><value>-0.03</value></Constant></TransformAxis>
          <TransformAxis name="translation3"><coordinates>hip_flexion</coordinates><axis>0 0 1</axis>
            <PiecewiseLinearFunction name="function"><x>-1 0 2</x><y>0.01 0 0.02</y></PiecewiseLinearFunction></TransformAxis>
        </SpatialTransform>
      </CustomJoint>
      <PinJoint name="knee">
        <socket_parent_frame>thigh_offset</socket_parent_frame>
        <socket_child_frame>shank_offset</socket_child_frame>
        <coordinates><Coordinate name="knee_angle"><range>-2 0.2</range></Coordinate></coordinates>
        <frames>
          <PhysicalOffsetFrame name="thigh_offset"><socket_parent>/bodyset/thigh</socket_parent>
            <translation>0.01 -0.4 0.02</translation><orientation>0.1 0.2 0.3</orientation></PhysicalOffsetFrame>
          <PhysicalOffsetFrame name="shank_offset"><socket_parent>/bodyset/shank</socket_parent>
            <translation>0 0.03 0.01</translation><orientation>-0.2 0.1 0.4</orientation></PhysicalOffsetFrame>
        </frames>
      </PinJoint>
      <PinJoint name="ankle">
        <socket_parent_frame>shank_offset2</socket_parent_frame>
        <socket_child_frame>/bodyset/foot</socket_child_frame>
        <coordinates><Coordinate name="ankle_beta"><range>-1 1</range></Coordinate></coordinates>
        <frames>
          <PhysicalOffsetFrame name="shank_offset2"><socket_parent>/bodyset/shank</socket_parent>
            <translation>0 -0.4 0</translation><orientation>0 0 0</orientation></PhysicalOffsetFrame>
        </frames>
      </PinJoint>
      <WeldJoint name="flap_weld">
        <socket_parent_frame>/bodyset/foot</socket_parent_frame>
        <socket_child_frame>/bodyset/flap</socket_child_frame>
      </WeldJoint>
    </objects></JointSet>
    <ConstraintSet><objects>
      <CoordinateCouplerConstraint name="ankle_coupler">
        <isEnforced>true</isEnforced>
        <coupled_coordinates_function><LinearFunction name="f"><coefficients>0.5 0.05</coefficients></LinearFunction></coupled_coordinates_function>
        <independent_coordinate_names>knee_angle</independent_coordinate_names>
        <dependent_coordinate_name>ankle_beta</dependent_coordinate_name>
      </CoordinateCouplerConstraint>
    </objects></ConstraintSet>
    <MarkerSet><objects>
      <Marker name="ankle"><socket_parent_frame>/bodyset/shank</socket_parent_frame>
        <location>0.01 -0.4 0.03</location><fixed>true</fixed></Marker>
      <Marker name="thigh_front"><socket_parent_frame>/bodyset/thigh</socket_parent_frame>
        <location>0.08 -0.2 0</location><fixed>false</fixed></Marker>
      <Marker name="toe"><socket_parent_frame>/bodyset/flap</socket_parent_frame>
        <location>0.1 0 0</location></Marker>
    </objects></MarkerSet>
  </Model>
</OpenSimDocument>
)";

}  // namespace

TEST(UrdfWriter, SmallModelElementByElement) {
  mmc::test::TemporaryFolder dir("mmc_urdf_writer_");
  const std::string path = dir.write("small.osim", kSmall).string();
  const mmc::io::OsimModel osim = mmc::io::readOsim(path);
  ASSERT_EQ(osim.model.numCoordinates(), 6);  // ankle_beta eliminated
  const mmc::io::OsimConversion c = mmc::io::convertOsimFiles(path, dir.path().string());
  tinyxml2::XMLDocument doc;
  ASSERT_EQ(doc.LoadFile(c.paths.urdf.c_str()), tinyxml2::XML_SUCCESS);
  std::map<std::string, const tinyxml2::XMLElement*> joints;
  for (auto* j = doc.RootElement()->FirstChildElement("joint"); j; j = j->NextSiblingElement("joint"))
    joints[j->Attribute("name")] = j;
  auto attribute = [&](const std::string& joint, const char* element, const char* name) {
    const auto* e = joints.at(joint)->FirstChildElement(element);
    return e && e->Attribute(name) ? std::string(e->Attribute(name)) : std::string();
  };
  // Root: tx, ty (prismatic, constant z dropped), tilt (revolute) into the trunk.
  EXPECT_EQ(attribute("tx", "parent", "link"), "ground");
  EXPECT_EQ(attribute("tx", "child", "link"), "tx_link");
  EXPECT_EQ(attribute("ty", "child", "link"), "ty_link");
  EXPECT_EQ(attribute("tilt", "child", "link"), "trunk");
  EXPECT_EQ(attribute("tx", "limit", "lower"), "-5.0");
  // The origin of the first joint: world_from_ground (Rx(+90 deg): rpy pi/2 0 0).
  EXPECT_EQ(attribute("tx", "origin", "rpy"), "1.5707963267948966 0.0 0.0");
  // Hip: polynomial translation (mimic, its value at 0 in the placement), a constant translation, a piecewise
  // linear one, the flexion, the negated adduction (offset 0.1 folded), the constant rotation folded into the last.
  EXPECT_EQ(attribute("hip_flexion_trans1", "mimic", "joint"), "hip_flexion");
  EXPECT_EQ(attribute("hip_flexion_trans3", "mimic", "joint"), "hip_flexion");
  // Its axis: -X turned by the constant rotation about Y that follows it (Rot(Y, 0.25)^T (-X)).
  const Eigen::Vector3d adduction_axis = numbers(attribute("hip_adduction", "axis", "xyz"));
  EXPECT_LT((adduction_axis - Eigen::Vector3d(-std::cos(0.25), 0.0, -std::sin(0.25))).norm(), 1e-15);
  EXPECT_EQ(attribute("hip_adduction", "mimic", "joint"), "");
  EXPECT_EQ(attribute("hip_adduction", "child", "link"), "thigh");
  // Knee: one revolute (Pin), the child offset's rotation in the origin, the shank's origin moved to the joint
  // centre. The coupled ankle (ankle_beta = 0.5 knee_angle + 0.05) is an exact linear mimic of the knee.
  EXPECT_EQ(attribute("knee_angle", "child", "link"), "shank");
  EXPECT_EQ(attribute("ankle", "mimic", "joint"), "knee_angle");
  EXPECT_EQ(attribute("ankle", "mimic", "multiplier"), "0.5");
  EXPECT_EQ(attribute("ankle", "mimic", "offset"), "0.05");
  EXPECT_EQ(std::string(joints.at("flap_weld")->Attribute("type")), "fixed");
  ASSERT_EQ(c.files.moved.size(), 1u);
  EXPECT_EQ(c.files.moved[0].body, "shank");
  EXPECT_EQ(c.files.moved[0].shift, Eigen::Vector3d(0, 0.03, 0.01));
  // The ankle's placement on the moved shank: (0, -0.4, 0) - p_BM.
  EXPECT_LT((numbers(attribute("ankle", "origin", "xyz")) - Eigen::Vector3d(0.0, -0.43, -0.01)).norm(), 1e-15);
  // Inertia on the moved shank: its mass centre re-expressed.
  for (auto* l = doc.RootElement()->FirstChildElement("link"); l; l = l->NextSiblingElement("link"))
    if (std::string(l->Attribute("name")) == "shank") {
      EXPECT_LT((numbers(l->FirstChildElement("inertial")->FirstChildElement("origin")->Attribute("xyz")) -
                 Eigen::Vector3d(0.0, -0.21, -0.01))
                    .norm(),
                1e-15);
    }
  // Sidecar: the locked adduction, the non-zero defaults, 5 scale groups, the two non-linear couplings (minus
  // their value at 0: the polynomial 0.01 q^2 - 0.02 q + 0.005 becomes 0.01 q^2 - 0.02 q).
  const mmc::io::ModelConfig config = mmc::io::readModelConfig(c.paths.sidecar);
  EXPECT_EQ(config.locked, std::vector<std::string>{"hip_adduction"});
  EXPECT_EQ(config.defaults.size(), 2u);
  EXPECT_EQ(config.defaults.at("ty"), 1.0);
  EXPECT_EQ(config.defaults.at("hip_flexion"), 0.1);
  EXPECT_EQ(config.scale_groups.size(), 5u);
  ASSERT_EQ(config.couplings.size(), 2u);
  EXPECT_EQ(config.couplings[0].joint, "hip_flexion_trans1");
  EXPECT_EQ(config.couplings[0].function.kind, mmc::kinematics::AxisFunction<double>::Kind::Polynomial);
  EXPECT_EQ(config.couplings[0].function.c, (std::vector<double>{0.01, -0.02, 0.0}));
  EXPECT_EQ(config.couplings[1].function.kind, mmc::kinematics::AxisFunction<double>::Kind::PiecewiseLinear);
  // What it says: the coupler, the clamped flag, the moved origin.
  std::string notes;
  for (const auto& n : c.notes) notes += n + "\n";
  EXPECT_NE(notes.find("ankle_beta = linear(knee_angle)"), std::string::npos) << notes;
  EXPECT_NE(notes.find("clamped (a hard range in OpenSim) on 1 coordinates"), std::string::npos) << notes;
  EXPECT_NE(notes.find("shank 31.62 mm"), std::string::npos) << notes;
  // And the kinematics: markers, origins and orientations as readOsim's, unscaled.
  const Model<double> urdf = mmc::io::loadModel(c.paths.urdf, c.paths.markers);
  EXPECT_EQ(coordinateNames(urdf), coordinateNames(osim.model));
  std::map<std::string, Eigen::Vector3d> shift = {{"shank", Eigen::Vector3d(0, 0.03, 0.01)}};
  const Difference d = compare(osim.model, urdf, shift, 50, 5);
  EXPECT_LT(d.marker, 1e-12);
  EXPECT_LT(d.origin, 1e-12);
  EXPECT_LT(d.rotation, 1e-12);
  // urdfdom alone (no sidecar): the polynomial is its line, so away from q = 0 the thigh is off, but at the zero
  // pose (where the lines are exact) it is not.
  const Model<double> bare = mmc::io::loadUrdf(c.paths.urdf);
  Data<double> db(bare), dm(urdf);
  Eigen::VectorXd q0 = Eigen::VectorXd::Zero(bare.numCoordinates());
  mmc::kinematics::forwardKinematics(bare, db, q0.data());
  Eigen::VectorXd q0m = Eigen::VectorXd::Zero(urdf.numCoordinates());
  mmc::kinematics::forwardKinematics(urdf, dm, q0m.data());
  EXPECT_LT((db.world_from_body[bare.findBody("shank")].t - dm.world_from_body[urdf.findBody("shank")].t).norm(),
            1e-15);
}

TEST(UrdfWriter, SidecarPolynomialAndPiecewiseLinearCouplings) {
  // Two mimic joints of one revolute joint, driven through the sidecar by a polynomial and a piecewise-linear
  // function: hand values.
  mmc::test::TemporaryFolder dir("mmc_sidecar_couplings_");
  const std::string urdf = R"(<?xml version="1.0"?>
<robot name="r">
  <link name="base"/><link name="a"/><link name="b"/><link name="c"/>
  <joint name="q" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="p" type="prismatic"><parent link="a"/><child link="b"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/><mimic joint="q" multiplier="0.1"/></joint>
  <joint name="w" type="prismatic"><parent link="b"/><child link="c"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/><mimic joint="q" multiplier="0.1"/></joint>
</robot>
)";
  dir.write("r.urdf", urdf);
  const std::string sidecar = dir.write("r.toml", R"([model]
name = "r"
urdf = "r.urdf"
[couplings.p]
coordinate = "q"
function = "polynomial"
coefficients = [2.0, -1.0, 0.5]
[couplings.w]
coordinate = "q"
function = "piecewise_linear"
x = [-1.0, 0.0, 1.0]
y = [0.3, 0.0, 0.1]
)").string();
  const Model<double> model = mmc::io::loadModel(sidecar);
  Data<double> d(model);
  const double q = 0.5;
  mmc::kinematics::forwardKinematics(model, d, &q);
  const Eigen::Vector3d c = d.world_from_body[model.findBody("c")].t;
  const Eigen::Matrix3d R = mmc::kinematics::axisAngleRotation<double>(Eigen::Vector3d::UnitZ(), q);
  const Eigen::Vector3d expected = R * Eigen::Vector3d(2.0 * q * q - q + 0.5, 0.1 * q, 0.0);
  EXPECT_LT((c - expected).norm(), 1e-15);
  // An unknown kind names the accepted ones.
  const std::string bad = dir.write("bad.toml", "[model]\nname = \"r\"\nurdf = \"r.urdf\"\n[couplings.p]\n"
                                                "coordinate = \"q\"\nfunction = \"gcv_spline\"\n").string();
  try {
    mmc::io::loadModel(bad);
    ADD_FAILURE() << "accepted";
  } catch (const mmc::Error& e) {
    EXPECT_NE(std::string(e.what()).find("function must be simm_spline, natural_spline, polynomial, "
                                         "piecewise_linear or linear, got 'gcv_spline'"),
              std::string::npos)
        << e.what();
  }
}
