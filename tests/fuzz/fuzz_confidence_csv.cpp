// libFuzzer target: the per-point confidence CSV beside a .trc (io::readConfidenceCsv), for trajectories of two
// markers over three frames.
#include "fuzz_util.hpp"

#include <mmc/io/trc.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path file = mmc::fuzz::writeInput("confidence.csv", data, size);
  mmc::MarkerTrajectories trajectories(3, {"LHeel", "RHeel"}, 100.0);
  mmc::fuzz::succeedsOrThrowsMmcError("readConfidenceCsv", [&] {
    mmc::io::readConfidenceCsv(file, trajectories);
    if (trajectories.confidence.size() != 6) std::abort();
  });
  return 0;
}
