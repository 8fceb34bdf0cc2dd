// libFuzzer target: calibration TOML (anipose / Pose2Sim and caliscope layouts), io::readCalibrationToml with both
// readings of the distortion. A rig that was read must also write and read back with the same cameras.
#include "fuzz_util.hpp"

#include <mmc/io/calibration_toml.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path file = mmc::fuzz::writeInput("calibration.toml", data, size);
  for (const bool k1 : {false, true}) {
    mmc::io::CalibrationTomlOptions options;
    options.brown_conrady_k1 = k1;
    mmc::CameraRig rig;
    toml::table metadata;
    if (!mmc::fuzz::succeedsOrThrowsMmcError("readCalibrationToml",
                                            [&] { rig = mmc::io::readCalibrationToml(file, options, &metadata); }))
      continue;
    const std::filesystem::path copy = mmc::fuzz::scratchFolder() / "written.toml";
    mmc::io::writeCalibrationToml(copy, rig);
    const mmc::CameraRig again = mmc::io::readCalibrationToml(copy, options);
    if (again.size() != rig.size()) std::abort();
  }
  return 0;
}
