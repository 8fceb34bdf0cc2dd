// libFuzzer target: a capture's per-camera timestamps CSV (capture::readTimestampsCsv).
#include "fuzz_util.hpp"

#include <mmc/capture/session_files.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path file = mmc::fuzz::writeInput("timestamps.csv", data, size);
  mmc::fuzz::succeedsOrThrowsMmcError("readTimestampsCsv", [&] { mmc::capture::readTimestampsCsv(file); });
  return 0;
}
