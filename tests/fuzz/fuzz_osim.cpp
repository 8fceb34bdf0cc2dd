// libFuzzer target: OpenSim models (io::readOsim, from a temporary file: the reader takes a path). A model that was
// read must evaluate its markers at the default pose, and must go through the URDF writer (io::urdfFromModel and the
// sidecar / marker-set TOML text) with success or mmc::Error.
#include "fuzz_util.hpp"

#include <mmc/io/osim.hpp>
#include <mmc/io/urdf_writer.hpp>
#include <mmc/kinematics/data.hpp>
#include <mmc/kinematics/forward_kinematics.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path file = mmc::fuzz::writeInput("model.osim", data, size);
  mmc::io::OsimModel osim;
  if (!mmc::fuzz::succeedsOrThrowsMmcError("readOsim", [&] { osim = mmc::io::readOsim(file.string()); })) return 0;
  const mmc::kinematics::Model<double>& model = osim.model;
  if (static_cast<int>(osim.bodies.size()) != model.numBodies()) std::abort();
  mmc::kinematics::Data<double> d(model);
  const Eigen::VectorXd q = model.defaultCoordinates();
  mmc::kinematics::computeMarkers(model, d, q);
  mmc::fuzz::succeedsOrThrowsMmcError("urdfFromModel", [&] {
    std::vector<mmc::io::BodyInertial> inertials;
    for (const auto& b : osim.bodies) inertials.push_back({b.mass, b.mass_center, b.inertia});
    const mmc::io::UrdfExport e = mmc::io::urdfFromModel(model, inertials, "fuzz");
    mmc::io::modelConfigToml(e.config);
    mmc::io::markerSetToml(e.markers);
  });
  return 0;
}
