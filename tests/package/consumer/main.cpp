// Consumer of an installed mmc: forward kinematics of a hand-built 2-body arm, and the installed full-body URDF.
#include <mmc/io/urdf.hpp>
#include <mmc/kinematics.hpp>

#include <cmath>
#include <cstdio>

int main() {
  using namespace mmc::kinematics;
  // Two revolute joints about Z, links 1 m apart, a marker 0.5 m along the second link. At q = (90, 90) deg the
  // second link points along -X from (0, 1, 0), so the marker is at (-0.5, 1, 0).
  Model<double> model;
  model.addCoordinate({"shoulder", 0.0, -M_PI, M_PI, false, true});
  model.addCoordinate({"elbow", 0.0, -M_PI, M_PI, false, true});
  Joint<double> shoulder = Joint<double>::revolute(Transform<double>::Identity(), Eigen::Vector3d::UnitZ(), 0);
  const int upper = model.addBody("upper_arm", shoulder);
  Transform<double> elbow_placement;
  elbow_placement.t = Eigen::Vector3d(1.0, 0.0, 0.0);
  Joint<double> elbow = Joint<double>::revolute(elbow_placement, Eigen::Vector3d::UnitZ(), 1);
  elbow.parent = upper;
  const int fore = model.addBody("forearm", elbow);
  model.addMarker({"hand", fore, Eigen::Vector3d(0.5, 0.0, 0.0), MarkerKind::Anatomical, 1.0});

  Data<double> data(model);
  const double q[2] = {M_PI / 2, M_PI / 2};
  computeMarkers(model, data, q);
  const Eigen::Vector3d expected(-0.5, 1.0, 0.0);
  const double error = (data.marker_positions.col(0) - expected).norm();
  if (!(error < 1e-12)) {
    std::printf("marker at (%g, %g, %g), expected (-0.5, 1, 0)\n", data.marker_positions(0, 0),
                data.marker_positions(1, 0), data.marker_positions(2, 0));
    return 1;
  }

  // mmc::urdf works from the install, and the models were installed where mmcConfig.cmake's mmc_MODELS_DIR says.
  Model<double> full_body;
  try {
    full_body = mmc::io::loadUrdf(std::string(MMC_MODELS_DIR) + "/rajagopal_neck/rajagopal_neck.urdf");
  } catch (const mmc::Error& e) {
    std::printf("mmc_MODELS_DIR = %s: %s\n", MMC_MODELS_DIR, e.what());
    return 1;
  }
  if (full_body.numBodies() < 2 || full_body.numCoordinates() < 1) {
    std::printf("installed rajagopal_neck.urdf: %d bodies, %d coordinates\n", full_body.numBodies(),
                full_body.numCoordinates());
    return 1;
  }
  std::printf("ok: marker error %.1e m; installed full-body URDF with %d bodies, %d coordinates\n", error,
              full_body.numBodies(), full_body.numCoordinates());
  return 0;
}
