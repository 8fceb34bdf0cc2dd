// Marker forward kinematics and marker Jacobians of the full-body rajagopal_neck model (MOVI-87 markers): mmc
// against DART 6.12 and Orocos KDL on the same URDF, checked to agree before anything is timed.
//
// All three read models/rajagopal_neck/rajagopal_neck.urdf with plain URDF semantics: mmc through io::loadUrdf and
// the MOVI-87 marker set (not io::loadModel, whose sidecar may swap the URDF's linear knee <mimic> couplings for
// OpenSim's splines, which DART and KDL cannot express). DART's and KDL's trees have 48 degrees of freedom (the 40
// coordinates and the 8 knee mimic joints); we set each mimic joint to multiplier * q + offset ourselves and fold
// its Jacobian column into the column of the coordinate it mimics (times the multiplier), so that every library
// computes the same thing: 87 world marker positions and their 3 x 40 Jacobians, stored in mmc's compact layout.
//
// Usage: mmc_bench_kinematics [--check-only] [Google Benchmark flags]. The agreement check always runs first (ctest
// runs it alone as bench_kinematics_check) and the program exits with status 1 when the libraries disagree
// (positions 1e-12 m, Jacobians 1e-10) or mmc's Jacobian disagrees with its own central differences.

#include <mmc/io/load_model.hpp>
#include <mmc/io/osim.hpp>
#include <mmc/io/model_files.hpp>
#include <mmc/io/urdf.hpp>
#include <mmc/kinematics.hpp>

#include <benchmark/benchmark.h>

#include "common.hpp"

#ifdef MMC_BENCH_HAVE_DART
#include <dart/dynamics/BodyNode.hpp>
#include <dart/dynamics/DegreeOfFreedom.hpp>
#include <dart/dynamics/Joint.hpp>
#include <dart/dynamics/SimpleFrame.hpp>
#include <dart/dynamics/Skeleton.hpp>
#include <dart/utils/urdf/DartLoader.hpp>
#endif

#ifdef MMC_BENCH_HAVE_KDL
#include <kdl/frames.hpp>
#include <kdl/jacobian.hpp>
#include <kdl/jntarray.hpp>
#include <kdl/tree.hpp>
#include <kdl/treefksolverpos_recursive.hpp>
#include <kdl/treejnttojacsolver.hpp>
#include <kdl_parser/kdl_parser.hpp>
#endif

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

namespace {

using Model = mmc::kinematics::Model<double>;
using Data = mmc::kinematics::Data<double>;
using Matrix3X = Eigen::Matrix<double, 3, Eigen::Dynamic>;

constexpr int kNumPoses = 64;
constexpr unsigned kSeed = 20230601;
constexpr double kPositionTolerance = 1e-12;         // metres
constexpr double kJacobianTolerance = 1e-10;         // metres per radian or per metre
constexpr double kFiniteDifferenceTolerance = 1e-6;  // mmc's Jacobian against central differences, h = 1e-6

const std::string kUrdfPath = std::string(MMC_SOURCE_DIR) + "/models/rajagopal_neck/rajagopal_neck.urdf";
const std::string kMarkerSetPath = std::string(MMC_SOURCE_DIR) + "/models/rajagopal_neck/markers_movi87.toml";

/// How the value of one moving URDF joint follows from the coordinates: multiplier * q[coordinate] + offset
/// (1 and 0 for an independent joint, the <mimic> element's numbers for a mimic joint).
struct JointDrive {
  int coordinate = -1;
  double multiplier = 1.0;
  double offset = 0.0;
  bool mimic = false;
};

/// One column of another library's marker Jacobian (over its joints) added into mmc's compact layout:
/// compact.col(to) += multiplier * native.col(from).
struct Fold {
  int from = -1;
  int to = -1;
  double multiplier = 1.0;
};

/// The model, its marker set, the URDF's joint drives and the poses every benchmark cycles through.
struct Setup {
  Model model;
  std::map<std::string, JointDrive> drives;  ///< by URDF joint name, for every revolute / prismatic joint
  std::vector<Eigen::VectorXd> poses;

  Setup() : model(mmc::io::loadUrdf(kUrdfPath)) {
    mmc::io::applyMarkerSet(model, mmc::io::readMarkerSet(kMarkerSetPath), kMarkerSetPath);
    const urdf::ModelInterfaceSharedPtr urdf = urdf::parseURDFFile(kUrdfPath);
    mmc::check(urdf != nullptr, kUrdfPath, "urdfdom could not parse the file");
    for (const auto& [name, joint] : urdf->joints_) {
      if (joint->type == urdf::Joint::FIXED) continue;
      JointDrive d;
      if (joint->mimic) {
        d.coordinate = model.findCoordinate(joint->mimic->joint_name);
        d.multiplier = joint->mimic->multiplier;
        d.offset = joint->mimic->offset;
        d.mimic = true;
      } else {
        d.coordinate = model.findCoordinate(name);
      }
      mmc::check(d.coordinate >= 0, kUrdfPath, "joint '", name, "' has no mmc coordinate");
      drives[name] = d;
    }
    std::mt19937_64 rng(kSeed);
    for (int p = 0; p < kNumPoses; ++p) {
      Eigen::VectorXd q(model.numCoordinates());
      for (int c = 0; c < model.numCoordinates(); ++c)
        q[c] = std::uniform_real_distribution<double>(model.coordinate(c).lower, model.coordinate(c).upper)(rng);
      poses.push_back(q);
    }
  }

  int numMimic() const {
    int n = 0;
    for (const auto& entry : drives) n += entry.second.mimic ? 1 : 0;
    return n;
  }

  /// Column of coordinate c in marker m's block of the compact Jacobian (Data::marker_jacobian), -1 if c does not
  /// move the marker.
  int compactColumn(int m, int c) const {
    const std::vector<int>& support = model.supportCoordinates(model.marker(m).body);
    const auto it = std::find(support.begin(), support.end(), c);
    return it == support.end() ? -1 : model.markerJacobianOffset(m) + static_cast<int>(it - support.begin());
  }
};

const Setup& setup() {
  static const Setup s;
  return s;
}

/// The model as mmc users load it (loadModel: the sidecar's exact SimmSpline knee instead of the linear mimics), for
/// the *_ExactKnee benchmarks; same coordinates and markers as Setup::model.
const Model& exactKneeModel() {
  static const Model model = mmc::io::loadModel(kUrdfPath, kMarkerSetPath);
  return model;
}

/// The seed .osim the URDF was generated from, imported directly (io::readOsim: 23 bodies, one joint per OpenSim
/// joint, custom joints with child placements, the patellae's couplers eliminated), with Setup's poses mapped by
/// coordinate name: the cost of importing instead of converting.
struct OsimSetup {
  Model model;
  std::vector<Eigen::VectorXd> poses;
  OsimSetup() : model(mmc::io::readOsim(std::string(MMC_SOURCE_DIR) +
                                        "/../shared/data/seed-models/Rajagopal_Neck_mbl_movi_87_rev15.osim")
                          .model) {
    const Setup& s = setup();
    for (const Eigen::VectorXd& p : s.poses) {
      Eigen::VectorXd q = model.defaultCoordinates();
      for (int c = 0; c < model.numCoordinates(); ++c) q[c] = p[s.model.findCoordinate(model.coordinate(c).name)];
      poses.push_back(q);
    }
  }
};

const OsimSetup& osimSetup() {
  static const OsimSetup o;
  return o;
}

// --- mmc ---------------------------------------------------------------------------------------------------------

void timeMmcFK(benchmark::State& state, const Model& model) {
  const Setup& s = setup();
  Data data(model);
  std::size_t i = 0;
  for (auto _ : state) {
    mmc::kinematics::computeMarkers(model, data, s.poses[i++ % kNumPoses].data());
    benchmark::DoNotOptimize(data.marker_positions.data());
    benchmark::ClobberMemory();
  }
}

void timeMmcJacobian(benchmark::State& state, const Model& model) {
  const Setup& s = setup();
  Data data(model);
  std::size_t i = 0;
  for (auto _ : state) {
    const double* q = s.poses[i++ % kNumPoses].data();
    mmc::kinematics::computeMarkers(model, data, q);
    mmc::kinematics::computeMarkerJacobians(model, data, q);
    benchmark::DoNotOptimize(data.marker_jacobian.data());
    benchmark::ClobberMemory();
  }
}

void BM_mmc_FK(benchmark::State& state) { timeMmcFK(state, setup().model); }
BENCHMARK(BM_mmc_FK);

void BM_mmc_FK_ExactKnee(benchmark::State& state) { timeMmcFK(state, exactKneeModel()); }
BENCHMARK(BM_mmc_FK_ExactKnee);

void BM_mmc_FK_Osim(benchmark::State& state) {
  const OsimSetup& o = osimSetup();
  Data data(o.model);
  std::size_t i = 0;
  for (auto _ : state) {
    mmc::kinematics::computeMarkers(o.model, data, o.poses[i++ % kNumPoses].data());
    benchmark::DoNotOptimize(data.marker_positions.data());
    benchmark::ClobberMemory();
  }
  state.SetLabel("seed .osim imported: 23 bodies, 85 markers");
}
BENCHMARK(BM_mmc_FK_Osim);

void BM_mmc_Jacobian_Osim(benchmark::State& state) {
  const OsimSetup& o = osimSetup();
  Data data(o.model);
  std::size_t i = 0;
  for (auto _ : state) {
    const double* q = o.poses[i++ % kNumPoses].data();
    mmc::kinematics::computeMarkers(o.model, data, q);
    mmc::kinematics::computeMarkerJacobians(o.model, data, q);
    benchmark::DoNotOptimize(data.marker_jacobian.data());
    benchmark::ClobberMemory();
  }
  state.SetLabel("seed .osim imported: 23 bodies, 85 markers");
}
BENCHMARK(BM_mmc_Jacobian_Osim);

void BM_mmc_FK_bodies(benchmark::State& state) {
  const Setup& s = setup();
  Data data(s.model);
  std::size_t i = 0;
  for (auto _ : state) {
    mmc::kinematics::forwardKinematics(s.model, data, s.poses[i++ % kNumPoses].data());
    benchmark::DoNotOptimize(data.world_from_body.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_mmc_FK_bodies);

void BM_mmc_Jacobian(benchmark::State& state) { timeMmcJacobian(state, setup().model); }
BENCHMARK(BM_mmc_Jacobian);

void BM_mmc_Jacobian_ExactKnee(benchmark::State& state) { timeMmcJacobian(state, exactKneeModel()); }
BENCHMARK(BM_mmc_Jacobian_ExactKnee);

void BM_mmc_JacobianOnly(benchmark::State& state) {
  // The Jacobian of the pose whose forward kinematics was just computed in the same Data (as in a solver), with the
  // forward kinematics kept out of the measured time by manual timing (steady_clock, some 20 ns per call).
  const Setup& s = setup();
  Data data(s.model);
  std::size_t i = 0;
  for (auto _ : state) {
    const double* q = s.poses[i++ % kNumPoses].data();
    mmc::kinematics::computeMarkers(s.model, data, q);
    benchmark::ClobberMemory();
    const auto start = std::chrono::steady_clock::now();
    mmc::kinematics::computeMarkerJacobians(s.model, data, q);
    benchmark::DoNotOptimize(data.marker_jacobian.data());
    benchmark::ClobberMemory();
    const auto stop = std::chrono::steady_clock::now();
    state.SetIterationTime(std::chrono::duration<double>(stop - start).count());
  }
}
BENCHMARK(BM_mmc_JacobianOnly)->UseManualTime();

// --- DART --------------------------------------------------------------------------------------------------------

// The timed loops of the outside libraries: set the pose, compute the 87 marker positions (and the compact
// Jacobians), the same work as BM_mmc_FK / BM_mmc_Jacobian.
template <typename Library>
void timeLibraryFK(benchmark::State& state, Library& library) {
  const Setup& s = setup();
  Matrix3X positions(3, s.model.numMarkers());
  std::size_t i = 0;
  for (auto _ : state) {
    library.setPositions(s.poses[i++ % kNumPoses].data());
    library.markerPositions(positions);
    benchmark::DoNotOptimize(positions.data());
    benchmark::ClobberMemory();
  }
}

template <typename Library>
void timeLibraryJacobian(benchmark::State& state, Library& library) {
  const Setup& s = setup();
  Matrix3X positions(3, s.model.numMarkers());
  Matrix3X jacobian(3, s.model.markerJacobianColumns());
  std::size_t i = 0;
  for (auto _ : state) {
    library.setPositions(s.poses[i++ % kNumPoses].data());
    library.markerPositions(positions);
    library.markerJacobians(jacobian);
    benchmark::DoNotOptimize(positions.data());
    benchmark::DoNotOptimize(jacobian.data());
    benchmark::ClobberMemory();
  }
}

#ifdef MMC_BENCH_HAVE_DART

/// The URDF as a DART Skeleton (fixed root) with one SimpleFrame per marker on the BodyNode of the marker's link.
struct DartModel {
  dart::dynamics::SkeletonPtr skeleton;
  std::vector<JointDrive> dof_drives;  ///< per skeleton dof
  std::vector<dart::dynamics::BodyNode*> marker_body;
  std::vector<Eigen::Vector3d> marker_offset;
  std::vector<std::shared_ptr<dart::dynamics::SimpleFrame>> marker_frames;
  std::vector<std::vector<Fold>> marker_folds;  ///< per marker: BodyNode::getLinearJacobian columns -> compact
  int mimic_actuators = 0;                      ///< joints the loader gave a MIMIC actuator with a mimic joint
  Eigen::VectorXd positions;

  explicit DartModel(const Setup& s) {
    dart::utils::DartLoader::Options options;
    options.mDefaultRootJointType = dart::utils::DartLoader::RootJointType::FIXED;
    dart::utils::DartLoader loader(options);
    skeleton = loader.parseSkeleton(dart::common::Uri::createFromPath(kUrdfPath));
    mmc::check(skeleton != nullptr, kUrdfPath, "DART could not load the file");
    dof_drives.resize(skeleton->getNumDofs());
    for (std::size_t j = 0; j < skeleton->getNumJoints(); ++j) {
      const dart::dynamics::Joint* joint = skeleton->getJoint(j);
      if (joint->getNumDofs() == 0) continue;
      const auto it = s.drives.find(joint->getName());
      mmc::check(joint->getNumDofs() == 1 && it != s.drives.end(), "DART", "unexpected joint '", joint->getName(), "'");
      dof_drives[joint->getIndexInSkeleton(0)] = it->second;
      if (joint->getActuatorType() == dart::dynamics::Joint::MIMIC && joint->getMimicJoint() != nullptr)
        ++mimic_actuators;
    }
    positions.resize(skeleton->getNumDofs());
    const Model& model = s.model;
    for (int m = 0; m < model.numMarkers(); ++m) {
      const std::string& body_name = model.bodyName(model.marker(m).body);
      dart::dynamics::BodyNode* body = skeleton->getBodyNode(body_name);
      mmc::check(body != nullptr, "DART", "no BodyNode '", body_name, "'");
      marker_body.push_back(body);
      marker_offset.push_back(model.marker(m).offset);
      Eigen::Isometry3d body_from_marker = Eigen::Isometry3d::Identity();
      body_from_marker.translation() = model.marker(m).offset;
      marker_frames.push_back(
          std::make_shared<dart::dynamics::SimpleFrame>(body, model.marker(m).name, body_from_marker));
      std::vector<Fold> folds;
      const std::vector<std::size_t>& dofs = body->getDependentGenCoordIndices();
      for (std::size_t k = 0; k < dofs.size(); ++k) {
        const JointDrive& d = dof_drives[dofs[k]];
        const int to = s.compactColumn(m, d.coordinate);
        mmc::check(to >= 0, "DART", "dof ", dofs[k], " moves marker '", model.marker(m).name,
                   "' but its coordinate is not on the marker's mmc support path");
        folds.push_back({static_cast<int>(k), to, d.multiplier});
      }
      marker_folds.push_back(folds);
    }
  }

  /// Sets all 48 dofs: coordinates as they are, mimic joints as multiplier * q + offset.
  void setPositions(const double* q) {
    for (Eigen::Index i = 0; i < positions.size(); ++i) {
      const JointDrive& d = dof_drives[i];
      positions[i] = d.multiplier * q[d.coordinate] + d.offset;
    }
    skeleton->setPositions(positions);
  }

  void markerPositions(Matrix3X& out) const {
    for (std::size_t m = 0; m < marker_frames.size(); ++m)
      out.col(m) = marker_frames[m]->getWorldTransform().translation();
  }

  /// The marker Jacobians in mmc's compact layout (after setPositions).
  void markerJacobians(Matrix3X& compact) const {
    compact.setZero();
    for (std::size_t m = 0; m < marker_body.size(); ++m) {
      const dart::math::LinearJacobian J = marker_body[m]->getLinearJacobian(marker_offset[m]);
      for (const Fold& f : marker_folds[m]) compact.col(f.to) += f.multiplier * J.col(f.from);
    }
  }

  /// Marker m's dense 3 x coordinates Jacobian through the whole-skeleton call (an independent route for the
  /// check: columns of dofs that do not move the marker must come out zero).
  Matrix3X denseMarkerJacobian(int m, int num_coordinates) const {
    const dart::math::LinearJacobian J = skeleton->getLinearJacobian(marker_body[m], marker_offset[m]);
    Matrix3X dense = Matrix3X::Zero(3, num_coordinates);
    for (Eigen::Index i = 0; i < J.cols(); ++i)
      dense.col(dof_drives[i].coordinate) += dof_drives[i].multiplier * J.col(i);
    return dense;
  }
};

DartModel& dartModel() {
  static DartModel d(setup());
  return d;
}

void BM_dart_FK(benchmark::State& state) { timeLibraryFK(state, dartModel()); }
BENCHMARK(BM_dart_FK);

void BM_dart_Jacobian(benchmark::State& state) { timeLibraryJacobian(state, dartModel()); }
BENCHMARK(BM_dart_Jacobian);

#endif  // MMC_BENCH_HAVE_DART

// --- KDL ---------------------------------------------------------------------------------------------------------

#ifdef MMC_BENCH_HAVE_KDL

/// The URDF as a KDL::Tree with one fixed segment per marker (tip = the marker) under the segment of its link.
struct KdlModel {
  KDL::Tree tree;
  std::vector<JointDrive> joint_drives;  ///< per KDL joint index (q_nr)
  std::vector<std::string> marker_segments;
  std::vector<std::vector<Fold>> marker_folds;  ///< per marker: columns of the 6 x joints Jacobian -> compact
  std::unique_ptr<KDL::TreeFkSolverPos_recursive> fk;
  std::unique_ptr<KDL::TreeJntToJacSolver> jacobian_solver;
  KDL::JntArray q;
  KDL::Jacobian jacobian;

  explicit KdlModel(const Setup& s) {
    const urdf::ModelInterfaceSharedPtr urdf = urdf::parseURDFFile(kUrdfPath);
    mmc::check(urdf != nullptr && kdl_parser::treeFromUrdfModel(*urdf, tree), kUrdfPath,
               "kdl_parser could not build the tree");
    const Model& model = s.model;
    for (int m = 0; m < model.numMarkers(); ++m) {
      const Eigen::Vector3d& o = model.marker(m).offset;
      const std::string segment = "marker:" + model.marker(m).name;
      const bool added = tree.addSegment(
          KDL::Segment(segment, KDL::Joint(segment, KDL::Joint::None), KDL::Frame(KDL::Vector(o.x(), o.y(), o.z()))),
          model.bodyName(model.marker(m).body));
      mmc::check(added, "KDL", "cannot add marker segment '", segment, "'");
      marker_segments.push_back(segment);
    }
    joint_drives.resize(tree.getNrOfJoints());
    for (const auto& [name, element] : tree.getSegments()) {
      const KDL::Joint& joint = GetTreeElementSegment(element).getJoint();
      if (joint.getType() == KDL::Joint::None) continue;
      const auto it = s.drives.find(joint.getName());
      mmc::check(it != s.drives.end(), "KDL", "unexpected joint '", joint.getName(), "'");
      joint_drives.at(GetTreeElementQNr(element)) = it->second;
    }
    for (int m = 0; m < model.numMarkers(); ++m) {
      std::vector<Fold> folds;
      auto it = tree.getSegments().find(marker_segments[m]);
      for (; it != tree.getRootSegment(); it = GetTreeElementParent(it->second)) {
        if (GetTreeElementSegment(it->second).getJoint().getType() == KDL::Joint::None) continue;
        const int from = static_cast<int>(GetTreeElementQNr(it->second));
        const int to = s.compactColumn(m, joint_drives[from].coordinate);
        mmc::check(to >= 0, "KDL", "joint ", from, " moves marker '", model.marker(m).name,
                   "' but its coordinate is not on the marker's mmc support path");
        folds.push_back({from, to, joint_drives[from].multiplier});
      }
      marker_folds.push_back(folds);
    }
    fk = std::make_unique<KDL::TreeFkSolverPos_recursive>(tree);
    jacobian_solver = std::make_unique<KDL::TreeJntToJacSolver>(tree);
    q.resize(tree.getNrOfJoints());
    jacobian.resize(tree.getNrOfJoints());
  }

  /// All 48 joints: coordinates as they are, mimic joints as multiplier * q + offset.
  void setPositions(const double* coordinates) {
    for (std::size_t i = 0; i < joint_drives.size(); ++i) {
      const JointDrive& d = joint_drives[i];
      q(i) = d.multiplier * coordinates[d.coordinate] + d.offset;
    }
  }

  bool markerPositions(Matrix3X& out) {
    bool ok = true;
    KDL::Frame frame;
    for (std::size_t m = 0; m < marker_segments.size(); ++m) {
      ok &= fk->JntToCart(q, frame, marker_segments[m]) >= 0;
      out.col(m) = Eigen::Vector3d(frame.p.x(), frame.p.y(), frame.p.z());
    }
    return ok;
  }

  /// Marker m's 6 x joints Jacobian (world frame, reference point at the marker) into `jacobian`.
  bool markerJacobian(int m) { return jacobian_solver->JntToJac(q, jacobian, marker_segments[m]) >= 0; }

  bool markerJacobians(Matrix3X& compact) {
    bool ok = true;
    compact.setZero();
    for (std::size_t m = 0; m < marker_segments.size(); ++m) {
      ok &= markerJacobian(static_cast<int>(m));
      for (const Fold& f : marker_folds[m]) compact.col(f.to) += f.multiplier * jacobian.data.block<3, 1>(0, f.from);
    }
    return ok;
  }

  /// Marker m's dense 3 x coordinates Jacobian from all columns of KDL's Jacobian (for the check).
  Matrix3X denseMarkerJacobian(int m, int num_coordinates) {
    markerJacobian(m);
    Matrix3X dense = Matrix3X::Zero(3, num_coordinates);
    for (std::size_t i = 0; i < joint_drives.size(); ++i)
      dense.col(joint_drives[i].coordinate) += joint_drives[i].multiplier * jacobian.data.block<3, 1>(0, i);
    return dense;
  }
};

KdlModel& kdlModel() {
  static KdlModel k(setup());
  return k;
}

void BM_kdl_FK(benchmark::State& state) { timeLibraryFK(state, kdlModel()); }
BENCHMARK(BM_kdl_FK);

void BM_kdl_Jacobian(benchmark::State& state) { timeLibraryJacobian(state, kdlModel()); }
BENCHMARK(BM_kdl_Jacobian);

#endif  // MMC_BENCH_HAVE_KDL

// --- the agreement check -----------------------------------------------------------------------------------------

/// Largest differences to mmc over all poses: marker positions, compact Jacobians (the timed code paths) and dense
/// 3 x 40 Jacobians (through each library's whole-tree Jacobian, which also covers the columns off the path).
struct Agreement {
  const char* library;
  double position = 0, compact = 0, dense = 0;
  bool ok = true;
  bool passed() const {
    return ok && position <= kPositionTolerance && compact <= kJacobianTolerance && dense <= kJacobianTolerance;
  }
};

template <typename Library>
Agreement compareWithMmc(const char* name, Library& library) {
  const Setup& s = setup();
  const Model& model = s.model;
  Data data(model);
  Agreement a{name};
  Matrix3X positions(3, model.numMarkers()), compact(3, model.markerJacobianColumns());
  for (const Eigen::VectorXd& q : s.poses) {
    mmc::kinematics::computeMarkers(model, data, q.data());
    mmc::kinematics::computeMarkerJacobians(model, data, q.data());
    library.setPositions(q.data());
    a.ok &= library.markerPositions(positions);
    a.ok &= library.markerJacobians(compact);
    a.ok &= positions.allFinite() && compact.allFinite();
    a.position = std::max(a.position, (positions - data.marker_positions).cwiseAbs().maxCoeff());
    a.compact = std::max(a.compact, (compact - data.marker_jacobian).cwiseAbs().maxCoeff());
    for (int m = 0; m < model.numMarkers(); ++m) {
      const Matrix3X expected = mmc::kinematics::denseMarkerJacobian(model, data, m);
      a.dense =
          std::max(a.dense, (library.denseMarkerJacobian(m, model.numCoordinates()) - expected).cwiseAbs().maxCoeff());
    }
  }
  return a;
}

#ifdef MMC_BENCH_HAVE_DART
// markerPositions / markerJacobians of DartModel return nothing; adapt them to the check's bool interface.
struct DartCheck {
  DartModel& d;
  void setPositions(const double* q) { d.setPositions(q); }
  bool markerPositions(Matrix3X& out) {
    d.markerPositions(out);
    return true;
  }
  bool markerJacobians(Matrix3X& out) {
    d.markerJacobians(out);
    return true;
  }
  Matrix3X denseMarkerJacobian(int m, int n) { return d.denseMarkerJacobian(m, n); }
};
#endif

/// Prints the model and the agreement table; returns false when a library disagrees with mmc.
bool checkAgreement() {
  const Setup& s = setup();
  const Model& model = s.model;
  std::printf("model %s + %s\n", kUrdfPath.c_str(), kMarkerSetPath.c_str());
  std::printf(
      "  bodies %d, coordinates %d, URDF moving joints %zu (%d mimic), markers %d, "
      "compact Jacobian columns %d (dense would be %d)\n",
      model.numBodies(), model.numCoordinates(), s.drives.size(), s.numMimic(), model.numMarkers(),
      model.markerJacobianColumns(), model.numMarkers() * model.numCoordinates());
  std::printf("  %d random poses, uniform within the coordinate limits (seed %u)\n", kNumPoses, kSeed);

  {  // mmc against itself (so that agreeing libraries cannot all be wrong): dense Jacobian vs central differences.
    Data data(model), shifted(model);
    double worst = 0;
    const double h = 1e-6;
    for (int p = 0; p < 4; ++p) {
      Eigen::VectorXd q = s.poses[p];
      mmc::kinematics::computeMarkers(model, data, q.data());
      mmc::kinematics::computeMarkerJacobians(model, data, q.data());
      for (int c = 0; c < model.numCoordinates(); ++c) {
        Eigen::VectorXd qp = q, qm = q;
        qp[c] += h;
        qm[c] -= h;
        mmc::kinematics::computeMarkers(model, shifted, qp.data());
        const Matrix3X plus = shifted.marker_positions;
        mmc::kinematics::computeMarkers(model, shifted, qm.data());
        const Matrix3X difference = (plus - shifted.marker_positions) / (2 * h);
        for (int m = 0; m < model.numMarkers(); ++m)
          worst = std::max(
              worst,
              (mmc::kinematics::denseMarkerJacobian(model, data, m).col(c) - difference.col(m)).cwiseAbs().maxCoeff());
      }
    }
    std::printf("  mmc Jacobian vs central differences (h = 1e-6, 4 poses): max |difference| %.1e (tolerance %.0e)\n",
                worst, kFiniteDifferenceTolerance);
    if (!(worst <= kFiniteDifferenceTolerance)) {
      std::printf("  mmc's Jacobian does not match its own finite differences\n");
      return false;
    }
  }

  std::vector<Agreement> rows;
#ifdef MMC_BENCH_HAVE_DART
  {
    DartModel& d = dartModel();
    std::printf(
        "  DART: %zu dofs; loader gave %d of %d mimic joints a MIMIC actuator (enforced only by the "
        "constraint solver when simulating; setPositions does not apply it)\n",
        d.skeleton->getNumDofs(), d.mimic_actuators, s.numMimic());
    // What happens when the mimic joints are left alone: set the 40 coordinates only, mimic dofs at 0.
    Data data(model);
    double worst = 0;
    Matrix3X positions(3, model.numMarkers());
    for (const Eigen::VectorXd& q : s.poses) {
      mmc::kinematics::computeMarkers(model, data, q.data());
      d.setPositions(q.data());
      Eigen::VectorXd raw = d.skeleton->getPositions();
      for (Eigen::Index i = 0; i < raw.size(); ++i)
        if (d.dof_drives[i].mimic) raw[i] = 0;
      d.skeleton->setPositions(raw);
      d.markerPositions(positions);
      worst = std::max(worst, (positions - data.marker_positions).cwiseAbs().maxCoeff());
    }
    std::printf("  DART with the mimic dofs left at 0: max marker difference %.3g m (so they must be set)\n", worst);
    DartCheck check{d};
    rows.push_back(compareWithMmc("DART 6.12", check));
  }
#else
  std::printf("  DART: not built (DART 6.12 with utils-urdf not found)\n");
#endif
#ifdef MMC_BENCH_HAVE_KDL
  {
    KdlModel& k = kdlModel();
    std::printf("  KDL: %u joints, %u segments (with %d marker segments); mimic is not modelled by KDL\n",
                k.tree.getNrOfJoints(), k.tree.getNrOfSegments(), model.numMarkers());
    rows.push_back(compareWithMmc("KDL", k));
  }
#else
  std::printf("  KDL: not built (orocos_kdl or kdl_parser not found)\n");
#endif

  std::printf("\nagreement with mmc over %d poses (max |difference|; tolerances %.0e m, %.0e)\n", kNumPoses,
              kPositionTolerance, kJacobianTolerance);
  std::printf("  %-10s %16s %18s %18s  %s\n", "library", "positions [m]", "Jacobian compact", "Jacobian dense",
              "result");
  bool all = true;
  for (const Agreement& a : rows) {
    std::printf("  %-10s %16.2e %18.2e %18.2e  %s\n", a.library, a.position, a.compact, a.dense,
                a.passed() ? "ok" : "DISAGREE");
    all &= a.passed();
  }
  std::printf("\n");
  return all;
}

}  // namespace

int main(int argc, char** argv) {
  return mmc::bench::checkThenRunBenchmarks(argc, argv, "mmc_bench_kinematics", checkAgreement,
                                            "the libraries disagree; not timing different computations");
}
