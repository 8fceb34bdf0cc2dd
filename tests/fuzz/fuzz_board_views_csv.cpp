// libFuzzer target: board observations in caliscope's xy_<BOARD>.csv layout (calibration::readBoardViewsCsv).
#include "fuzz_util.hpp"

#include <mmc/calibration/board.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path file = mmc::fuzz::writeInput("xy_CHARUCO.csv", data, size);
  mmc::fuzz::succeedsOrThrowsMmcError("readBoardViewsCsv", [&] { mmc::calibration::readBoardViewsCsv(file); });
  return 0;
}
