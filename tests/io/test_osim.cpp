// OpenSim .osim import: the real models of ../shared/data load with the right counts, reproduce OpenSim's own body
// kinematics and ScaleTool, and agree with the project's own rajagopal_neck model; 3.x files; bad input.
#include <gtest/gtest.h>

#include <mmc/io/load_model.hpp>
#include <mmc/io/mot.hpp>
#include <mmc/io/osim.hpp>
#include <mmc/kinematics/forward_kinematics.hpp>

#include "../test_util.hpp"

#include <fstream>
#include <functional>
#include <random>
#include <sstream>

namespace {

const std::string kRoot = MMC_SOURCE_DIR;
const std::string kData = kRoot + "/../shared/data/";
const std::string kP2s = kData + "pose2sim-demo/batch_8de51c7/Pose2Sim/";
const std::string kP2sTrial = kP2s + "S00_Demo_BatchSession/S00_P00_SingleParticipant/S00_P00_OpenSim/";
const std::string kSeed = kData + "seed-models/Rajagopal_Neck_mbl_movi_87_rev15.osim";

using mmc::kinematics::Data;
using mmc::kinematics::Model;

/// Uniform random coordinates within each coordinate's range (clipped to +-2 for the unbounded ones).
Eigen::VectorXd randomPose(const Model<double>& m, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Eigen::VectorXd q = m.defaultCoordinates();
  for (int c = 0; c < q.size(); ++c) {
    const auto& coordinate = m.coordinate(c);
    const double lo = std::max(coordinate.lower, -2.0), hi = std::min(coordinate.upper, 2.0);
    q[c] = lo + (hi - lo) * u(rng);
  }
  return q;
}

/// Every body's scale factors as OpenSim's ScaleTool wrote them into a scaled model: the <scale_factors> of the
/// first Mesh attached to the body or to one of its offset frames.
std::map<std::string, Eigen::Vector3d> meshScaleFactors(const std::string& path) {
  tinyxml2::XMLDocument doc;
  EXPECT_EQ(doc.LoadFile(path.c_str()), tinyxml2::XML_SUCCESS) << path;
  std::map<std::string, Eigen::Vector3d> out;
  const auto* bodies = doc.FirstChildElement("OpenSimDocument")->FirstChildElement("Model")->FirstChildElement(
      "BodySet")->FirstChildElement("objects");
  for (const auto* b = bodies->FirstChildElement("Body"); b; b = b->NextSiblingElement("Body")) {
    const tinyxml2::XMLElement* found = nullptr;
    std::function<void(const tinyxml2::XMLElement*)> search = [&](const tinyxml2::XMLElement* e) {
      for (const auto* c = e->FirstChildElement(); c && !found; c = c->NextSiblingElement()) {
        if (std::string(c->Name()) == "Mesh" && c->FirstChildElement("scale_factors"))
          found = c->FirstChildElement("scale_factors");
        else
          search(c);
      }
    };
    search(b);
    if (!found) continue;
    std::istringstream in(found->GetText());
    Eigen::Vector3d s;
    in >> s[0] >> s[1] >> s[2];
    out[b->Attribute("name")] = s;
  }
  return out;
}

}  // namespace

TEST(Osim, RealModelsLoadWithTheirCounts) {
  struct Expected {
    std::string path;
    int bodies, coordinates, couplers, markers;
  };
  // Coordinates: the model's independent ones (OpenSim's total minus the dependent coordinates of its couplers).
  const std::vector<Expected> files = {
      {kData + "opensim-models/Models/Gait2354_Simbody/gait2354_simbody.osim", 12, 23, 0, 0},
      {kData + "opensim-models/Models/Rajagopal/Rajagopal2016.osim", 22, 37, 2, 66},
      {kSeed, 23, 40, 2, 85},
      {kData + "seed-models/Rajagopal2015_Halpe.osim", 22, 37, 2, 22},
      {kData + "opensim-rajagopal-walk/OpenSim/Examples/Moco/example3DWalking/subject_walk_scaled.osim", 22, 31, 2,
       65},
      {kP2s + "OpenSim_Setup/Model_Pose2Sim_Body25b.osim", 30, 42, 20, 21},
      {kP2sTrial + "Model_Pose2Sim_body25b_scaled.osim", 30, 42, 20, 21},
      {kP2sTrial + "Model_Pose2Sim_LSTM_scaled.osim", 32, 48, 20, 43},
  };
  for (const Expected& e : files) {
    SCOPED_TRACE(e.path);
    const mmc::io::OsimModel m = mmc::io::readOsim(e.path);
    EXPECT_EQ(m.model.numBodies(), e.bodies);
    EXPECT_EQ(m.model.numCoordinates(), e.coordinates);
    EXPECT_EQ(static_cast<int>(m.couplers.size()), e.couplers);
    EXPECT_EQ(m.model.numMarkers(), e.markers);
    EXPECT_EQ(static_cast<int>(m.bodies.size()), e.bodies);
    EXPECT_EQ(m.model.numScaleGroups(), e.bodies);
    EXPECT_GE(m.version, 40000);
  }
  // Details of one: gait2354's knee is a CustomJoint with SimmSpline translations, its muscles are reported.
  const mmc::io::OsimModel gait = mmc::io::readOsim(files[0].path);
  const int tibia = gait.model.findBody("tibia_r");
  ASSERT_GE(tibia, 0);
  EXPECT_EQ(gait.model.joint(tibia).type, mmc::kinematics::JointType::Custom);
  EXPECT_EQ(gait.model.joint(tibia).translations[0].function.kind,
            mmc::kinematics::AxisFunction<double>::Kind::CubicSpline);
  EXPECT_TRUE(gait.model.joint(tibia).translations[0].scales());
  ASSERT_FALSE(gait.ignored.empty());
  EXPECT_EQ(gait.ignored[0], "ForceSet: 54 Thelen2003Muscle");
  // Rajagopal: the patella's coordinate knee_angle_r_beta is eliminated into knee_angle_r.
  const mmc::io::OsimModel raj = mmc::io::readOsim(files[1].path);
  EXPECT_LT(raj.model.findCoordinate("knee_angle_r_beta"), 0);
  const int patella = raj.model.findBody("patella_r");
  ASSERT_GE(patella, 0);
  EXPECT_EQ(raj.model.coordinate(raj.model.joint(patella).rotations[0].coordinate).name, "knee_angle_r");
  // Pelvis height default 0.94 m along OpenSim's Y = mmc's world Z.
  Data<double> d(raj.model);
  mmc::kinematics::forwardKinematics(raj.model, d, raj.model.defaultCoordinates().data());
  EXPECT_NEAR(d.world_from_body[raj.model.findBody("pelvis")].t.z(), 0.94, 1e-15);
  EXPECT_NEAR(d.world_from_body[raj.model.findBody("pelvis")].t.y(), 0.0, 1e-15);
}

TEST(Osim, ReproducesOpenSimBodyKinematicsOfThePose2SimTrial) {
  // Pose2Sim's demo: OpenSim's IK .mot on the scaled LSTM model (walker knee with SimmSpline rotations and
  // MultiplierFunction(SimmSpline) translations, CustomJoint spine with 20 coordinate couplers, Pin, Universal and
  // Weld joints) and the body origins OpenSim's BodyKinematics computed from it (CSV; x = Z_osim, y = X_osim,
  // z = Y_osim). The .mot's 8 decimals limit the agreement (7.3e-7 m measured).
  mmc::io::OsimReadOptions options;
  options.z_up = false;
  const mmc::io::OsimModel m = mmc::io::readOsim(kP2sTrial + "Model_Pose2Sim_LSTM_scaled.osim", options);
  mmc::io::MotReadOptions mot_options;
  mot_options.is_translational = [&](const std::string& n) {
    const int c = m.model.findCoordinate(n);
    return c < 0 || !m.model.coordinate(c).rotational;  // dependent ones are not read
  };
  const auto mot = mmc::io::readMot(kP2sTrial + "S00_P00_T01_BalancingTrial_filt_butterworth_0-100_LSTM.mot",
                                    mot_options);
  std::ifstream csv(kP2sTrial + "S00_P00_T01_BalancingTrial_filt_butterworth_0-100_LSTM.csv");
  ASSERT_TRUE(csv.is_open());
  std::string header;
  std::getline(csv, header);
  std::vector<std::string> columns;
  {
    std::istringstream in(header.substr(2));
    for (std::string c; std::getline(in, c, ',');) columns.push_back(c.substr(c.find_first_not_of(' ')));
  }
  std::vector<int> mot_to_model;
  for (const std::string& n : mot.motion.coordinate_names) mot_to_model.push_back(m.model.findCoordinate(n));
  Data<double> d(m.model);
  double worst = 0.0;
  int frames = 0, compared = 0;
  for (std::string line; std::getline(csv, line); ++frames) {
    ASSERT_LT(frames, mot.motion.frames);
    std::vector<double> v;
    std::istringstream in(line);
    for (std::string field; std::getline(in, field, ',');) v.push_back(std::stod(field));
    ASSERT_EQ(v.size(), columns.size());
    Eigen::VectorXd q = m.model.defaultCoordinates();
    for (std::size_t k = 0; k < mot_to_model.size(); ++k)
      if (mot_to_model[k] >= 0) q[mot_to_model[k]] = mot.motion.at(frames, static_cast<int>(k));
    mmc::kinematics::forwardKinematics(m.model, d, q.data());
    for (std::size_t k = 1; k + 2 < columns.size(); ++k) {
      const std::string& c = columns[k];
      if (c.size() < 3 || c.compare(c.size() - 2, 2, "_x") != 0) continue;
      const int b = m.model.findBody(c.substr(0, c.size() - 2));
      ASSERT_GE(b, 0) << c;
      const Eigen::Vector3d p = d.world_from_body[b].t;
      worst = std::max(worst, (Eigen::Vector3d(p.z(), p.x(), p.y()) - Eigen::Vector3d(v[k], v[k + 1], v[k + 2])).norm());
      ++compared;
    }
  }
  EXPECT_EQ(frames, 100);
  EXPECT_EQ(compared, 100 * 32);  // every body of the model, every frame
  EXPECT_LT(worst, 1e-6);
}

TEST(Osim, ScalesAsOpenSimsScaleTool) {
  // Pose2Sim's generic Body25b model scaled by our kinematics with the factors OpenSim's ScaleTool used (written to
  // each body's mesh <scale_factors> in the scaled file) against OpenSim's scaled model: body origins at random
  // poses. This checks the parent offsets (parent factors), the child offsets (child factors) and the walker knee's
  // spline translations (|axis| . parent factors).
  const std::string generic_path = kP2s + "OpenSim_Setup/Model_Pose2Sim_Body25b.osim";
  const std::string scaled_path = kP2sTrial + "Model_Pose2Sim_body25b_scaled.osim";
  const mmc::io::OsimModel generic = mmc::io::readOsim(generic_path), scaled = mmc::io::readOsim(scaled_path);
  const auto generic_factors = meshScaleFactors(generic_path), scaled_factors = meshScaleFactors(scaled_path);
  Eigen::VectorXd s = Eigen::VectorXd::Ones(3 * generic.model.numScaleGroups());
  int with_factors = 0;
  for (int b = 0; b < generic.model.numBodies(); ++b) {
    const std::string& n = generic.model.bodyName(b);
    if (!scaled_factors.count(n) || !generic_factors.count(n)) continue;
    s.segment<3>(3 * generic.model.scaleGroup(b)) = scaled_factors.at(n).cwiseQuotient(generic_factors.at(n));
    ++with_factors;
  }
  EXPECT_EQ(with_factors, 29);  // all but Abdomen, which has no mesh (and no child body or marker)
  EXPECT_GT((s.array() - 1.0).abs().maxCoeff(), 0.03);  // the subject is not the generic model (3.4 %)
  Data<double> dg(generic.model), ds(scaled.model);
  std::mt19937 rng(3);
  double worst = 0.0;
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::VectorXd q = randomPose(generic.model, rng);
    Eigen::VectorXd q_scaled(scaled.model.numCoordinates());
    for (int c = 0; c < q_scaled.size(); ++c)
      q_scaled[c] = q[generic.model.findCoordinate(scaled.model.coordinate(c).name)];
    mmc::kinematics::forwardKinematics(generic.model, dg, q.data(), s.data());
    mmc::kinematics::forwardKinematics(scaled.model, ds, q_scaled.data());
    for (int b = 0; b < generic.model.numBodies(); ++b) {
      const int b2 = scaled.model.findBody(generic.model.bodyName(b));
      ASSERT_GE(b2, 0);
      worst = std::max(worst, (dg.world_from_body[b].t - ds.world_from_body[b2].t).norm());
      worst = std::max(worst, (dg.world_from_body[b].R - ds.world_from_body[b2].R).cwiseAbs().maxCoeff());
    }
  }
  EXPECT_LT(worst, 1e-9);
}

TEST(Osim, SeedModelAgreesWithTheProjectsRajagopalNeck) {
  // models/rajagopal_neck (URDF + sidecar, body origins moved to the joint centres where the child offset has a
  // translation, exact knee splines) and the seed .osim it was generated from: the 77 MOVI markers taken from the
  // seed sit where the seed's markers sit, at random poses, to 1e-9 m. Pairs are fixed at the default pose.
  const mmc::io::OsimModel seed = mmc::io::readOsim(kSeed);
  const std::string dir = kRoot + "/models/rajagopal_neck/";
  const auto urdf = mmc::io::loadModel(dir + "rajagopal_neck.urdf", dir + "markers_movi87.toml");
  ASSERT_EQ(seed.model.numCoordinates(), 40);
  std::vector<int> to_urdf(seed.model.numCoordinates());
  for (int c = 0; c < seed.model.numCoordinates(); ++c) {
    to_urdf[c] = urdf.findCoordinate(seed.model.coordinate(c).name);
    ASSERT_GE(to_urdf[c], 0) << seed.model.coordinate(c).name;
  }
  Data<double> ds(seed.model), du(urdf);
  auto evaluate = [&](const Eigen::VectorXd& q) {
    Eigen::VectorXd qu = urdf.defaultCoordinates();
    for (int c = 0; c < q.size(); ++c) qu[to_urdf[c]] = q[c];
    mmc::kinematics::computeMarkers(seed.model, ds, q);
    mmc::kinematics::computeMarkers(urdf, du, qu);
  };
  evaluate(seed.model.defaultCoordinates());
  std::vector<std::pair<int, int>> pairs;  // (urdf marker, seed marker)
  for (int i = 0; i < urdf.numMarkers(); ++i)
    for (int k = 0; k < seed.model.numMarkers(); ++k)
      if ((du.marker_positions.col(i) - ds.marker_positions.col(k)).norm() < 1e-9 &&
          urdf.bodyName(urdf.marker(i).body) == seed.model.bodyName(seed.model.marker(k).body))
        pairs.emplace_back(i, k);
  // 87 MOVI markers: 4 added by the project (lhan, lwri, rhan, rwri) and 6 toe keypoints the project attaches to
  // the toes instead of the seed's calcaneus (the same place at the default pose, see models/rajagopal_neck/README).
  EXPECT_EQ(pairs.size(), 77u);
  std::mt19937 rng(42);
  double worst_marker = 0.0, worst_rotation = 0.0;
  for (int trial = 0; trial < 20; ++trial) {
    evaluate(randomPose(seed.model, rng));
    for (const auto& [i, k] : pairs)
      worst_marker = std::max(worst_marker, (du.marker_positions.col(i) - ds.marker_positions.col(k)).norm());
    for (int b = 0; b < seed.model.numBodies(); ++b) {
      const int bu = urdf.findBody(seed.model.bodyName(b));
      if (bu < 0) continue;  // the patellae are not in the URDF
      worst_rotation = std::max(worst_rotation,
                                (du.world_from_body[bu].R - ds.world_from_body[b].R).cwiseAbs().maxCoeff());
    }
  }
  EXPECT_LT(worst_marker, 1e-9);
  EXPECT_LT(worst_rotation, 1e-9);  // every body keeps OpenSim's orientation in both
}

namespace {

// A two-body model written as OpenSim 4 and as OpenSim 3 (version 30000): a CustomJoint hip on the ground with a
// SimmSpline-coupled translation and a PinJoint knee with offset frames on both sides.
const char* kModel4 = R"(<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000">
  <Model name="two">
    <Ground name="ground"/>
    <BodySet><objects>
      <Body name="thigh"><mass>8</mass><mass_center>0 -0.2 0</mass_center><inertia>0.1 0.02 0.1 0 0 0</inertia></Body>
      <Body name="shank"><mass>3</mass><mass_center>0 -0.18 0</mass_center><inertia>0.04 0.01 0.04 0 0 0</inertia></Body>
    </objects></BodySet>
    <JointSet><objects>
      <PinJoint name="knee">
        <socket_parent_frame>thigh_offset</socket_parent_frame>
        <socket_child_frame>shank_offset</socket_child_frame>
        <coordinates><Coordinate name="knee_angle"><default_value>0</default_value><range>-2 0.2</range>
          <clamped>true</clamped><locked>false</locked></Coordinate></coordinates>
        <frames>
          <PhysicalOffsetFrame name="thigh_offset"><socket_parent>/bodyset/thigh</socket_parent>
            <translation>0.01 -0.4 0.02</translation><orientation>0.1 0.2 0.3</orientation></PhysicalOffsetFrame>
          <PhysicalOffsetFrame name="shank_offset"><socket_parent>/bodyset/shank</socket_parent>
            <translation>0 0.03 0</translation><orientation>0.1 0.2 0.3</orientation></PhysicalOffsetFrame>
        </frames>
      </PinJoint>
      <CustomJoint name="hip">
        <socket_parent_frame>/ground</socket_parent_frame>
        <socket_child_frame>/bodyset/thigh</socket_child_frame>
        <coordinates>
          <Coordinate name="hip_flexion"><default_value>0.1</default_value><range>-1 2</range></Coordinate>
          <Coordinate name="height"><default_value>0.9</default_value><range>0 2</range></Coordinate>
        </coordinates>
        <SpatialTransform>
          <TransformAxis name="rotation1"><coordinates>hip_flexion</coordinates><axis>0 0 1</axis>
            <LinearFunction name="function"><coefficients>1 0</coefficients></LinearFunction></TransformAxis>
          <TransformAxis name="rotation2"><coordinates/><axis>1 0 0</axis>
            <Constant name="function"><value>0</value></Constant></TransformAxis>
          <TransformAxis name="rotation3"><coordinates/><axis>0 1 0</axis>
            <Constant name="function"><value>0</value></Constant></TransformAxis>
          <TransformAxis name="translation1"><coordinates>hip_flexion</coordinates><axis>1 0 0</axis>
            <SimmSpline name="function"><x>-1 0 1 2</x><y>0 0.01 0.03 0.02</y></SimmSpline></TransformAxis>
          <TransformAxis name="translation2"><coordinates>height</coordinates><axis>0 1 0</axis>
            <LinearFunction name="function"><coefficients>1 0</coefficients></LinearFunction></TransformAxis>
          <TransformAxis name="translation3"><coordinates/><axis>0 0 1</axis>
            <Constant name="function"><value>0</value></Constant></TransformAxis>
        </SpatialTransform>
      </CustomJoint>
    </objects></JointSet>
    <MarkerSet><objects>
      <Marker name="ankle"><socket_parent_frame>/bodyset/shank</socket_parent_frame>
        <location>0.01 -0.4 0.03</location><fixed>true</fixed></Marker>
      <Marker name="thigh_front"><socket_parent_frame>/bodyset/thigh</socket_parent_frame>
        <location>0.08 -0.2 0</location><fixed>false</fixed></Marker>
    </objects></MarkerSet>
  </Model>
</OpenSimDocument>
)";

const char* kModel3 = R"(<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="30000">
  <Model name="two">
    <BodySet><objects>
      <Body name="ground"><mass>0</mass><Joint/></Body>
      <Body name="thigh"><mass>8</mass><mass_center>0 -0.2 0</mass_center>
        <inertia_xx>0.1</inertia_xx><inertia_yy>0.02</inertia_yy><inertia_zz>0.1</inertia_zz>
        <Joint><CustomJoint name="hip">
          <parent_body>ground</parent_body>
          <location_in_parent>0 0 0</location_in_parent><orientation_in_parent>0 0 0</orientation_in_parent>
          <location>0 0 0</location><orientation>0 0 0</orientation>
          <CoordinateSet><objects>
            <Coordinate name="hip_flexion"><default_value>0.1</default_value><range>-1 2</range></Coordinate>
            <Coordinate name="height"><default_value>0.9</default_value><range>0 2</range></Coordinate>
          </objects></CoordinateSet>
          <SpatialTransform>
            <TransformAxis name="rotation1"><function><LinearFunction><coefficients>1 0</coefficients></LinearFunction></function>
              <coordinates>hip_flexion</coordinates><axis>0 0 1</axis></TransformAxis>
            <TransformAxis name="rotation2"><function><Constant><value>0</value></Constant></function>
              <coordinates/><axis>1 0 0</axis></TransformAxis>
            <TransformAxis name="rotation3"><function><Constant><value>0</value></Constant></function>
              <coordinates/><axis>0 1 0</axis></TransformAxis>
            <TransformAxis name="translation1"><function><SimmSpline><x>-1 0 1 2</x><y>0 0.01 0.03 0.02</y></SimmSpline></function>
              <coordinates>hip_flexion</coordinates><axis>1 0 0</axis></TransformAxis>
            <TransformAxis name="translation2"><function><LinearFunction><coefficients>1 0</coefficients></LinearFunction></function>
              <coordinates>height</coordinates><axis>0 1 0</axis></TransformAxis>
            <TransformAxis name="translation3"><function><Constant><value>0</value></Constant></function>
              <coordinates/><axis>0 0 1</axis></TransformAxis>
          </SpatialTransform>
        </CustomJoint></Joint>
      </Body>
      <Body name="shank"><mass>3</mass>
        <Joint><PinJoint name="knee">
          <parent_body>thigh</parent_body>
          <location_in_parent>0.01 -0.4 0.02</location_in_parent><orientation_in_parent>0.1 0.2 0.3</orientation_in_parent>
          <location>0 0.03 0</location><orientation>0.1 0.2 0.3</orientation>
          <CoordinateSet><objects>
            <Coordinate name="knee_angle"><default_value>0</default_value><range>-2 0.2</range><clamped>true</clamped></Coordinate>
          </objects></CoordinateSet>
        </PinJoint></Joint>
      </Body>
    </objects></BodySet>
    <MarkerSet><objects>
      <Marker name="ankle"><body>shank</body><location>0.01 -0.4 0.03</location><fixed>true</fixed></Marker>
      <Marker name="thigh_front"><body>thigh</body><location>0.08 -0.2 0</location><fixed>false</fixed></Marker>
    </objects></MarkerSet>
  </Model>
</OpenSimDocument>
)";

}  // namespace

TEST(Osim, FourAndThreeFormatsAgreeWithHandKinematics) {
  mmc::test::TemporaryFolder dir("mmc_osim");
  const std::string p4 = mmc::test::writeFile(dir.path() / "two4.osim", kModel4).string();
  const std::string p3 = mmc::test::writeFile(dir.path() / "two3.osim", kModel3).string();
  mmc::io::OsimReadOptions yup;
  yup.z_up = false;
  const mmc::io::OsimModel m4 = mmc::io::readOsim(p4, yup), m3 = mmc::io::readOsim(p3, yup);
  EXPECT_EQ(m3.version, 30000);
  for (const mmc::io::OsimModel* m : {&m4, &m3}) {
    ASSERT_EQ(m->model.numBodies(), 2);
    EXPECT_EQ(m->model.bodyName(0), "thigh");  // parent first, whatever the file order
    ASSERT_EQ(m->model.numCoordinates(), 3);
    EXPECT_TRUE(m->model.coordinate(m->model.findCoordinate("knee_angle")).clamped);
    EXPECT_FALSE(m->model.coordinate(m->model.findCoordinate("height")).rotational);
    EXPECT_EQ(m->model.marker(0).kind, mmc::kinematics::MarkerKind::Anatomical);
    EXPECT_EQ(m->model.marker(1).kind, mmc::kinematics::MarkerKind::Tracking);
    EXPECT_DOUBLE_EQ(m->bodies[0].inertia[1], 0.02);
  }
  // Hand kinematics (OpenSim's semantics) at q = (hip 0.4, height 0.9, knee -0.7) with scales.
  auto xyz = [](double a, double b, double c) -> Eigen::Matrix3d {
    return mmc::kinematics::axisAngleRotation<double>(Eigen::Vector3d::UnitX(), a) *
           mmc::kinematics::axisAngleRotation<double>(Eigen::Vector3d::UnitY(), b) *
           mmc::kinematics::axisAngleRotation<double>(Eigen::Vector3d::UnitZ(), c);
  };
  const auto spline = mmc::kinematics::AxisFunction<double>::simmSpline({-1, 0, 1, 2}, {0, 0.01, 0.03, 0.02});
  const double hip = 0.4, height = 0.9, knee = -0.7;
  const Eigen::Vector3d s_thigh(1.1, 0.95, 1.05), s_shank(0.9, 1.2, 1.0);
  const Eigen::Matrix3d R_thigh = mmc::kinematics::axisAngleRotation<double>(Eigen::Vector3d::UnitZ(), hip);
  const Eigen::Vector3d t_thigh(spline.evaluate(hip), height, 0.0);  // the ground is not scaled
  const Eigen::Matrix3d R_F = xyz(0.1, 0.2, 0.3), R_M = xyz(0.1, 0.2, 0.3);
  const Eigen::Matrix3d R_shank = R_thigh * R_F *
                                  mmc::kinematics::axisAngleRotation<double>(Eigen::Vector3d::UnitZ(), knee) *
                                  R_M.transpose();
  const Eigen::Vector3d joint = t_thigh + R_thigh * Eigen::Vector3d(0.01, -0.4, 0.02).cwiseProduct(s_thigh);
  const Eigen::Vector3d t_shank = joint - R_shank * Eigen::Vector3d(0.0, 0.03, 0.0).cwiseProduct(s_shank);
  const Eigen::Vector3d ankle = t_shank + R_shank * Eigen::Vector3d(0.01, -0.4, 0.03).cwiseProduct(s_shank);
  for (const mmc::io::OsimModel* m : {&m4, &m3}) {
    Eigen::VectorXd q(3), s(6);
    q[m->model.findCoordinate("hip_flexion")] = hip;
    q[m->model.findCoordinate("height")] = height;
    q[m->model.findCoordinate("knee_angle")] = knee;
    s.segment<3>(3 * m->model.findScaleGroup("thigh")) = s_thigh;
    s.segment<3>(3 * m->model.findScaleGroup("shank")) = s_shank;
    Data<double> d(m->model);
    mmc::kinematics::computeMarkers(m->model, d, q, s);
    EXPECT_LT((d.world_from_body[1].R - R_shank).cwiseAbs().maxCoeff(), 1e-15);
    EXPECT_LT((d.world_from_body[1].t - t_shank).norm(), 1e-15);
    EXPECT_LT((d.marker_positions.col(m->model.findMarker("ankle")) - ankle).norm(), 1e-15);
  }
  // Z-up: the same model in mmc's world is Rx(+90 deg) of OpenSim's ground.
  const mmc::io::OsimModel zup = mmc::io::readOsim(p4);
  Data<double> dz(zup.model), dy(m4.model);
  const Eigen::VectorXd q0 = zup.model.defaultCoordinates();
  mmc::kinematics::computeMarkers(zup.model, dz, q0);
  mmc::kinematics::computeMarkers(m4.model, dy, q0);
  const Eigen::Vector3d a = dy.marker_positions.col(0);
  EXPECT_LT((dz.marker_positions.col(0) - Eigen::Vector3d(a.x(), -a.z(), a.y())).norm(), 1e-15);
}

TEST(Osim, BadInputIsOneErrorNamingTheFileAndElement) {
  mmc::test::TemporaryFolder dir("mmc_osim_bad");
  struct Case {
    std::string name, from, to, expected;
  };
  const std::vector<Case> cases = {
      {"missing_parent", "<socket_parent>/bodyset/thigh</socket_parent>", "<socket_parent>/bodyset/femur</socket_parent>",
       "frame '/bodyset/femur' is neither a body"},
      {"unknown_function", "<SimmSpline name=\"function\"><x>-1 0 1 2</x><y>0 0.01 0.03 0.02</y></SimmSpline>",
       "<GCVSpline name=\"function\"><x>-1 0 1 2</x><y>0 0.01 0.03 0.02</y></GCVSpline>",
       "function type <GCVSpline> is not supported"},
      {"unknown_joint", "PinJoint", "EllipsoidJoint", "joint type <EllipsoidJoint>"},
      {"wrong_count", "<translation>0.01 -0.4 0.02</translation>", "<translation>0.01 -0.4</translation>",
       "expected 3 numbers, got 2"},
      {"not_a_number", "<range>-1 2</range>", "<range>-1 two</range>", "'two' is not a finite number"},
      {"spline_counts", "<y>0 0.01 0.03 0.02</y>", "<y>0 0.01 0.03</y>", "4 x values but 3 y values"},
      {"missing_coordinate", "<coordinates>height</coordinates>", "<coordinates>heigth</coordinates>",
       "coordinate 'heigth' is not a coordinate of the joint"},
      {"two_parents", "<socket_child_frame>/bodyset/thigh</socket_child_frame>",
       "<socket_child_frame>/bodyset/shank</socket_child_frame>", "already has joint"},
      {"truncated", "</Model>", "", "malformed XML"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    std::string text = kModel4;
    ASSERT_NE(text.find(c.from), std::string::npos);
    const bool all = c.name == "unknown_joint";  // opening and closing tags
    for (auto at = text.find(c.from); at != std::string::npos; at = all ? text.find(c.from, at + c.to.size())
                                                                         : std::string::npos)
      text.replace(at, c.from.size(), c.to);
    const std::string path = mmc::test::writeFile(dir.path() / (c.name + ".osim"), text).string();
    try {
      mmc::io::readOsim(path);
      ADD_FAILURE() << "no error";
    } catch (const mmc::Error& e) {
      const std::string message = e.what();
      EXPECT_EQ(message.rfind(path, 0), 0u) << message;
      EXPECT_NE(message.find(c.expected), std::string::npos) << message;
      EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    }
  }
  EXPECT_THROW(mmc::io::readOsim((dir.path() / "none.osim").string()), mmc::Error);
}

TEST(Osim, ScaledExportReimportsAsTheFittedModel) {
  // A "fitted subject" (random scales per body, markers moved by up to 1 cm) written as a scaled .osim and read
  // back: with unit scales it is the fitted model, body frames and markers at random poses to 1e-9 m. Two models:
  // the Moco walking model (PolynomialFunction and MultiplierFunction knee translations, Weld joints) and the seed
  // (SimmSpline knee translations wrapped into new MultiplierFunctions, a 3-DOF neck).
  mmc::test::TemporaryFolder dir("mmc_osim_export");
  const std::vector<std::string> sources = {
      kData + "opensim-rajagopal-walk/OpenSim/Examples/Moco/example3DWalking/subject_walk_scaled.osim", kSeed};
  for (const std::string& source : sources) {
    SCOPED_TRACE(source);
    const mmc::io::OsimModel fitted = mmc::io::readOsim(source);
    const Model<double>& model = fitted.model;
    std::vector<std::string> groups, markers;
    for (int g = 0; g < model.numScaleGroups(); ++g) groups.push_back(model.scaleGroupName(g));
    for (int m = 0; m < model.numMarkers(); ++m) markers.push_back(model.marker(m).name);
    mmc::Subject subject(groups, markers);
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> scale(0.85, 1.15), move(-0.01, 0.01);
    for (int i = 0; i < subject.group_scales.size(); ++i) subject.group_scales.data()[i] = scale(rng);
    for (int m = 0; m < model.numMarkers(); ++m)
      subject.marker_offsets.col(m) = model.marker(m).offset + Eigen::Vector3d(move(rng), move(rng), move(rng));
    const std::string out = (dir.path() / "scaled.osim").string();
    mmc::io::writeScaledOsim(source, model, subject, out);
    const mmc::io::OsimModel back = mmc::io::readOsim(out);
    ASSERT_EQ(back.model.numBodies(), model.numBodies());
    ASSERT_EQ(back.model.numMarkers(), model.numMarkers());
    ASSERT_EQ(back.model.numCoordinates(), model.numCoordinates());
    Data<double> df(model), db(back.model);
    double worst = 0.0;
    for (int trial = 0; trial < 10; ++trial) {
      const Eigen::VectorXd q = randomPose(model, rng);
      mmc::kinematics::computeMarkers(model, df, q.data(), subject.group_scales.data(), subject.marker_offsets.data());
      mmc::kinematics::computeMarkers(back.model, db, q);  // coordinates in the same order (same file order)
      for (int b = 0; b < model.numBodies(); ++b) {
        const int b2 = back.model.findBody(model.bodyName(b));
        ASSERT_GE(b2, 0);
        worst = std::max(worst, (df.world_from_body[b].t - db.world_from_body[b2].t).norm());
        worst = std::max(worst, (df.world_from_body[b].R - db.world_from_body[b2].R).cwiseAbs().maxCoeff());
      }
      for (int m = 0; m < model.numMarkers(); ++m)
        worst = std::max(worst, (df.marker_positions.col(m) -
                                 db.marker_positions.col(back.model.findMarker(model.marker(m).name)))
                                    .norm());
    }
    EXPECT_LT(worst, 1e-9);
  }
}
