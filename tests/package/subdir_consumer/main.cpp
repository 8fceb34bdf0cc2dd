// Consumer of mmc through add_subdirectory: forward kinematics of a hand-built 2-body chain.
#include <mmc/kinematics.hpp>

#include <cmath>
#include <cstdio>

int main() {
  using namespace mmc::kinematics;
  // A revolute joint about Z, then a prismatic joint along the rotated X axis: at q = (90 deg, 0.25 m) the child
  // origin is at (0, 0.25, 0) and its marker, 0.1 m further along its X, at (0, 0.35, 0).
  Model<double> model;
  model.addCoordinate({"turn", 0.0, -M_PI, M_PI, false, true});
  model.addCoordinate({"slide", 0.0, 0.0, 1.0, false, false});
  const int base = model.addBody("base", Joint<double>::revolute(Transform<double>::Identity(),
                                                                 Eigen::Vector3d::UnitZ(), 0));
  Joint<double> slide = Joint<double>::prismatic(Transform<double>::Identity(), Eigen::Vector3d::UnitX(), 1);
  slide.parent = base;
  const int carriage = model.addBody("carriage", slide);
  model.addMarker({"tip", carriage, Eigen::Vector3d(0.1, 0.0, 0.0), MarkerKind::Anatomical, 1.0});

  Data<double> data(model);
  const double q[2] = {M_PI / 2, 0.25};
  computeMarkers(model, data, q);
  const double error = (data.marker_positions.col(0) - Eigen::Vector3d(0.0, 0.35, 0.0)).norm();
  std::printf("marker at (%g, %g, %g), error %.1e m\n", data.marker_positions(0, 0), data.marker_positions(1, 0),
              data.marker_positions(2, 0), error);
  return error < 1e-12 ? 0 : 1;
}
