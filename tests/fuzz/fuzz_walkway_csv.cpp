// libFuzzer target: walkway footfall CSV files (io::readWalkwayCsv), and the footfalls the metrics take from them
// (io::walkwayFootfalls, as `mmc eval --walkway` does).
#include "fuzz_util.hpp"

#include <mmc/io/walkway_csv.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path file = mmc::fuzz::writeInput("walkway.csv", data, size);
  mmc::fuzz::succeedsOrThrowsMmcError("readWalkwayCsv", [&] {
    const auto rows = mmc::io::readWalkwayCsv(file);
    const auto footfalls = mmc::io::walkwayFootfalls(rows);
    if (footfalls.size() != rows.size()) std::abort();
  });
  return 0;
}
