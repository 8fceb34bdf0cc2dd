// A researcher's own fit composed from mmc's parts: the full-body model, mmc's marker residual and soft joint
// limits, and a loss and a prior of one's own, in a plain Ceres problem.
//
// Here: one frame's pose from markers with one marker knocked 25 cm off, with a Cauchy loss (ours, not mmc's Huber)
// on every marker and our own prior holding the trunk upright (lumbar_extension near 0 with a 10 degree sigma).
// The program checks that the pose comes back and exits non-zero if it does not, so CI runs it as a test.
//
//   examples/custom_marker_fit [MODELS_DIR]
#include <mmc/costs/marker.hpp>
#include <mmc/io/load_model.hpp>
#include <mmc/kinematics.hpp>

#include <ceres/ceres.h>

#include <cmath>
#include <cstdio>
#include <string>

namespace {

/// Our own prior: (q_c - value) / sigma on one coordinate of the frame's q block.
struct CoordinatePrior {
  CoordinatePrior(int coordinate, double value, double sigma) : c(coordinate), v(value), s(sigma) {}
  template <typename T>
  bool operator()(T const* const* q, T* residual) const {
    residual[0] = (q[0][c] - T(v)) / T(s);
    return true;
  }
  int c;
  double v, s;
};

}  // namespace

int main(int argc, char** argv) {
  const std::string models = argc > 1 ? argv[1] : MMC_EXAMPLE_MODELS_DIR;
  try {
    const mmc::kinematics::Model<double> model = mmc::io::loadModel(
        models + "/rajagopal_neck/rajagopal_neck.urdf", models + "/rajagopal_neck/markers_movi87.toml");
    const int nq = model.numCoordinates();

    // The pose to find, and its markers (one of them wrong).
    Eigen::VectorXd truth = model.defaultCoordinates();
    auto set = [&](const char* name, double value) { truth[model.findCoordinate(name)] = value; };
    set("pelvis_tx", 0.4);
    set("pelvis_rotation", 0.6);
    set("hip_flexion_r", 0.4);
    set("knee_angle_r", 0.7);
    set("hip_flexion_l", -0.2);
    set("elbow_flex_l", 1.0);
    const Eigen::Matrix3Xd scales = Eigen::Matrix3Xd::Ones(3, model.numScaleGroups());
    const Eigen::Matrix3Xd offsets = model.markerOffsets();
    mmc::kinematics::Data<double> data(model);
    mmc::kinematics::computeMarkers(model, data, truth.data(), scales.data(), offsets.data());
    Eigen::Matrix3Xd measured = data.marker_positions;
    measured.col(model.findMarker("rkne")) += Eigen::Vector3d(0.25, 0.0, 0.0);

    // The problem: q from the default pose; scales and offsets known (constant blocks).
    Eigen::VectorXd q = model.defaultCoordinates();
    q[model.findCoordinate("pelvis_tx")] = 0.3;
    q[model.findCoordinate("pelvis_rotation")] = 0.5;
    Eigen::Matrix3Xd s = scales, o = offsets;
    ceres::Problem problem;
    for (int m = 0; m < model.numMarkers(); ++m) {
      auto* cost = new mmc::costs::MarkerCost(model, m, measured.col(m), scales, offsets);
      std::vector<double*> blocks{q.data()};
      for (int g : cost->scaleGroups()) blocks.push_back(s.col(g).data());
      blocks.push_back(o.col(m).data());
      problem.AddResidualBlock(cost, new ceres::CauchyLoss(0.02), blocks);
      for (std::size_t k = 1; k < blocks.size(); ++k) problem.SetParameterBlockConstant(blocks[k]);
    }
    problem.AddResidualBlock(
        new mmc::costs::CoordinateTermsCost(nq, mmc::costs::softJointLimits(model, 5.0, {0, 1, 2, 3, 4, 5})), nullptr,
        q.data());
    auto* prior = new ceres::DynamicAutoDiffCostFunction<CoordinatePrior>(
        new CoordinatePrior(model.findCoordinate("lumbar_extension"), 0.0, 10.0 * M_PI / 180.0));
    prior->AddParameterBlock(nq);
    prior->SetNumResiduals(1);
    problem.AddResidualBlock(prior, nullptr, q.data());
    std::vector<int> locked;
    for (int c = 0; c < nq; ++c)
      if (model.coordinate(c).locked) locked.push_back(c);
    if (!locked.empty()) problem.SetManifold(q.data(), new ceres::SubsetManifold(nq, locked));

    ceres::Solver::Options options;
    options.linear_solver_type = ceres::DENSE_QR;
    options.max_num_iterations = 100;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    std::printf("%s\n", summary.BriefReport().c_str());

    double worst = 0.0;
    std::string worst_name;
    for (const char* name : {"pelvis_tx", "pelvis_rotation", "hip_flexion_r", "knee_angle_r", "hip_flexion_l",
                             "elbow_flex_l"}) {
      const int c = model.findCoordinate(name);
      const double e = std::abs(q[c] - truth[c]);
      std::printf("  %-16s found %8.4f  true %8.4f\n", name, q[c], truth[c]);
      if (e > worst) {
        worst = e;
        worst_name = name;
      }
    }
    if (!summary.IsSolutionUsable() || worst > 0.01) {
      std::fprintf(stderr, "custom_marker_fit: %s is %.4f off (expected within 0.01)\n", worst_name.c_str(), worst);
      return 1;
    }
    std::printf("recovered the pose within %.2g of the truth despite the 25 cm outlier\n", worst);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "custom_marker_fit: %s\n", e.what());
    return 1;
  }
}
