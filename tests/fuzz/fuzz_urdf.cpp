// libFuzzer target: URDF robot descriptions (io::loadUrdf: mmc's structural checks with tinyxml2, then urdfdom).
// A model that was loaded must evaluate its forward kinematics at the default pose.
#include "fuzz_util.hpp"

#include <mmc/io/urdf.hpp>
#include <mmc/kinematics/data.hpp>
#include <mmc/kinematics/forward_kinematics.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path file = mmc::fuzz::writeInput("model.urdf", data, size);
  mmc::fuzz::succeedsOrThrowsMmcError("loadUrdf", [&] {
    const mmc::kinematics::Model<double> model = mmc::io::loadUrdf(file.string());
    mmc::kinematics::Data<double> fk(model);
    const Eigen::VectorXd q = model.defaultCoordinates();
    mmc::kinematics::forwardKinematics(model, fk, q.data());
  });
  return 0;
}
