// libFuzzer target: .npz archives (io::readNpz, and the Detections / MarkerTrajectories files read from them).
#include "fuzz_util.hpp"

#include <mmc/io/npy.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path file = mmc::fuzz::writeInput("arrays.npz", data, size);
  mmc::fuzz::succeedsOrThrowsMmcError("readNpz", [&] { mmc::io::readNpz(file); });
  mmc::fuzz::succeedsOrThrowsMmcError("readDetectionsNpz", [&] {
    const mmc::Detections d = mmc::io::readDetectionsNpz(file);
    if (d.values.size() != static_cast<std::size_t>(d.frames) * d.camera_names.size() * d.keypoint_names.size() * 3)
      std::abort();
  });
  mmc::fuzz::succeedsOrThrowsMmcError("readTrajectoriesNpz", [&] {
    const mmc::MarkerTrajectories t = mmc::io::readTrajectoriesNpz(file);
    if (t.xyz.size() != static_cast<std::size_t>(t.frames) * t.marker_names.size() * 3) std::abort();
  });
  return 0;
}
