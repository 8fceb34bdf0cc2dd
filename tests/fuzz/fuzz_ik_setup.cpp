// libFuzzer target: OpenSim IK set-up files (io::readIkSetup, from a temporary file). A set-up that was read must
// hold finite, non-negative weights and known value types.
#include "fuzz_util.hpp"

#include <mmc/io/ik_setup.hpp>

#include <cmath>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path file = mmc::fuzz::writeInput("setup.xml", data, size);
  mmc::io::IkSetup setup;
  if (!mmc::fuzz::succeedsOrThrowsMmcError("readIkSetup", [&] { setup = mmc::io::readIkSetup(file.string()); }))
    return 0;
  for (const auto* tasks : {&setup.marker_tasks, &setup.coordinate_tasks})
    for (const mmc::io::IkTask& t : *tasks)
      if (!std::isfinite(t.weight) || t.weight < 0.0 || t.name.empty() || !std::isfinite(t.value)) std::abort();
  for (const mmc::io::IkTask& t : setup.coordinate_tasks)
    if (t.value_type != "default_value" && t.value_type != "manual_value" && t.value_type != "from_file") std::abort();
  return 0;
}
