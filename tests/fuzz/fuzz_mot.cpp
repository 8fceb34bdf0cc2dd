// libFuzzer target: OpenSim .mot / .sto files (io::readMot). A motion that was read must hold rows x coordinates
// values.
#include "fuzz_util.hpp"

#include <mmc/io/mot.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path file = mmc::fuzz::writeInput("motion.mot", data, size);
  mmc::fuzz::succeedsOrThrowsMmcError("readMot", [&] {
    const mmc::io::MotFile mot = mmc::io::readMot(file);
    if (mot.motion.values.size() != mot.time.size() * mot.motion.coordinate_names.size()) std::abort();
  });
  return 0;
}
