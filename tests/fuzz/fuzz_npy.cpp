// libFuzzer target: the bytes of a .npy file (io::parseNpy, what readNpy and every .npz entry use). An array that
// was read must hold as many values as its shape says, and write and read back.
#include "fuzz_util.hpp"

#include <mmc/io/npy.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  mmc::io::NpyArray array;
  if (!mmc::fuzz::succeedsOrThrowsMmcError("parseNpy", [&] { array = mmc::io::parseNpy(bytes, "fuzz.npy"); }))
    return 0;
  const std::size_t held = array.isString() ? array.strings.size() : array.numbers.size();
  if (held != array.size()) std::abort();
  const std::filesystem::path copy = mmc::fuzz::scratchFolder() / "written.npy";
  mmc::io::writeNpy(copy, array);
  const mmc::io::NpyArray again = mmc::io::readNpy(copy);
  if (again.shape != array.shape || again.isString() != array.isString()) std::abort();
  return 0;
}
