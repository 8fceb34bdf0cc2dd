// libFuzzer target: OpenSim .trc marker files (io::readTrc, read as Z-up and as OpenSim's Y-up). Trajectories that
// were read must hold frames x markers x 3 values.
#include "fuzz_util.hpp"

#include <mmc/io/trc.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path file = mmc::fuzz::writeInput("markers.trc", data, size);
  for (const auto axes : {mmc::io::TrcAxes::kWorld, mmc::io::TrcAxes::kOpenSimYUp}) {
    mmc::io::TrcReadOptions options;
    options.axes = axes;
    mmc::fuzz::succeedsOrThrowsMmcError("readTrc", [&] {
      std::vector<double> times;
      const mmc::MarkerTrajectories t = mmc::io::readTrc(file, options, &times);
      const std::size_t points = static_cast<std::size_t>(t.frames) * t.marker_names.size();
      if (t.xyz.size() != 3 * points || t.confidence.size() != points || times.size() != std::size_t(t.frames))
        std::abort();
    });
  }
  return 0;
}
