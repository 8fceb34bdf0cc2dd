// libFuzzer target: C3D files (io::parseC3d, what readC3d reads). A file that was read must hold consistent sizes
// (frames x markers x 3 coordinates, NaN exactly where the confidence is 0, samples x channels analog values, one
// wrench per analog sample for each platform that has them), and its forces must make a Storage table.
#include "fuzz_util.hpp"

#include <mmc/io/c3d.hpp>

#include <cmath>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  mmc::io::C3dFile file;
  if (!mmc::fuzz::succeedsOrThrowsMmcError("parseC3d", [&] { file = mmc::io::parseC3d(data, size, "fuzz.c3d"); }))
    return 0;
  const std::size_t points = static_cast<std::size_t>(file.frames) * file.markers.marker_names.size();
  if (file.markers.frames != file.frames || file.markers.xyz.size() != 3 * points ||
      file.markers.confidence.size() != points || file.residuals.size() != points)
    std::abort();
  for (std::size_t i = 0; i < points; ++i) {
    const bool valid = file.markers.confidence[i] == 1.0;
    if (valid != std::isfinite(file.markers.xyz[3 * i]) || valid == std::isnan(file.residuals[i])) std::abort();
  }
  const std::size_t samples = static_cast<std::size_t>(file.analog.samples);
  if (file.analog.values.size() != samples * file.analog.labels.size()) std::abort();
  bool any = false;
  for (const mmc::io::C3dForcePlatform& p : file.platforms) {
    if (!p.not_computed.empty()) continue;
    any = true;
    if (p.force.size() != samples || p.moment.size() != samples || p.cop.size() != samples ||
        p.free_moment.size() != samples)
      std::abort();
  }
  if (any) {
    mmc::fuzz::succeedsOrThrowsMmcError("forcePlatformTable", [&] {
      const mmc::io::StorageTable table = mmc::io::forcePlatformTable(file);
      if (table.time.size() != samples) std::abort();
      if (samples <= 2000) mmc::io::storageString(table, true);  // the writer's text (refuses infinities)
    });
  }
  return 0;
}
